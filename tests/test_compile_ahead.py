"""The compile-ahead step (cogait.cli.compile_ahead): make runs it before the demo and the tests, it reports what
numba compiles module by module, and it leaves the demo nothing to compile."""

from __future__ import annotations

import io
import re
import shutil
import subprocess
import sys
from pathlib import Path

import numba
import pytest
from numba.core import event

from cogait.cli.compile_ahead import HEADER, Progress

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.skipif(shutil.which("make") is None, reason="needs make")
@pytest.mark.parametrize(("target", "then"), [("run", "cogait demo"), ("test", "-m pytest")])
def test_make_compiles_ahead_before_the_demo_and_the_tests(target, then):
    """`make run` and `make test` run the compile-ahead step, after installing and before the demo / pytest."""
    # -o: take the venv as installed, so that the dry run lists only what follows the install
    dry = subprocess.run(["make", "-n", "-o", ".venv/.installed", "-o", ".venv/.installed-test", target], cwd=ROOT,
                         capture_output=True, text=True, check=True).stdout.splitlines()
    steps = [i for i, line in enumerate(dry) if "-m cogait.cli.compile_ahead" in line]
    last = [i for i, line in enumerate(dry) if then in line]
    assert len(steps) == 1 and last and steps[0] < last[0], dry


def test_progress_writes_a_line_per_module_of_what_numba_compiles():
    """Progress writes the header once, then per module its compiled kernels with their seconds, and a total; a
    kernel already compiled writes nothing."""
    other = {"__name__": "elsewhere.kernels"}
    exec("def triple(x):\n    return 3 * x\n", other)  # a kernel of another module

    def double(x):
        return 2 * x

    def halve(x):
        return x / 2

    kernels = [numba.njit(double), numba.njit(halve), numba.njit(other["triple"])]
    out = io.StringIO()
    progress = Progress(out)
    with event.install_listener("numba:compile", progress):
        for kernel in kernels:
            kernel(1.0)
        kernels[0](2.0)  # compiled already: no line
    progress.finish()
    lines = out.getvalue().splitlines()
    here = re.escape(double.__module__)
    assert lines[0] == HEADER
    assert re.fullmatch(rf"  {here}: double \d+\.\d s, halve \d+\.\d s", lines[1]), lines
    assert re.fullmatch(r"  elsewhere\.kernels: triple \d+\.\d s", lines[2]), lines
    assert re.fullmatch(r"compiled 3 kernels in \d+ s", lines[3]), lines
    assert len(lines) == 4 and progress.count == 3


def test_progress_is_silent_when_nothing_compiles():
    """With every kernel compiled already (the caches warm), Progress writes nothing at all."""
    kernel = numba.njit(lambda x: x + 1.0)
    kernel(1.0)
    out = io.StringIO()
    progress = Progress(out)
    with event.install_listener("numba:compile", progress):
        kernel(2.0)
    progress.finish()
    assert out.getvalue() == "" and progress.count == 0


def test_the_demo_compiles_nothing_after_compile_ahead(tmp_path):
    """In a fresh process, once compile_ahead has run, `cogait demo` finds every kernel it needs compiled."""
    script = (
        "import sys\n"
        "from numba.core import event\n"
        "from cogait.cli.compile_ahead import Progress, compile_ahead\n"
        "from cogait.cli.main import main\n"
        "compile_ahead()\n"
        "progress = Progress(sys.stderr)\n"
        "with event.install_listener('numba:compile', progress):\n"
        f"    code = main(['demo', '--out', {str(tmp_path)!r}])\n"
        "print('compiled by the demo:', progress.count, 'exit', code)\n"
    )
    run = subprocess.run([sys.executable, "-c", script], cwd=ROOT, capture_output=True, text=True, timeout=900)
    assert run.returncode == 0, run.stderr
    assert run.stdout.splitlines()[-1] == "compiled by the demo: 0 exit 0", run.stderr[-2000:]
