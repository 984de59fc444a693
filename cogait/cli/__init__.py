"""The cogait command line: ``cogait <device> <verb>``, ``cogait reproduce <paper>``, ``cogait demo``.

Entry point :func:`cogait.cli.main.main`. Bad input is one line on stderr and exit code 2.
"""
