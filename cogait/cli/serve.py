"""``cogait serve``: the real-time loop with a simulated device, and the therapist's dashboard in the browser.

    cogait serve --device lokomat --port 8765 [--rate-hz 1000] [--record DIR] [--config FILE] [--stall-ms 30]
                 [--server-timeout 1] [--deadman S] [--estop-port N] [--inject-faults]

The first line on stdout is the dashboard's URL with its access token, the second the e-stop listener's; faults
and the server's messages go to stderr. Ctrl-C (or SIGTERM) stops the walk, closes the recording and exits.
"""

from __future__ import annotations

import argparse
import logging
import socket
import sys
from pathlib import Path

from cogait.cli.parsing import check_output_paths, choice, finite_float, int_at_least, say
from cogait.errors import ConfigError

DEVICES = ("lokomat",)


def register(subparsers) -> None:
    """Add ``serve``."""
    p = subparsers.add_parser("serve", help="run the real-time loop with a simulated device and its dashboard",
                              description="Start the 1 kHz loop in its own process with a simulated device, and "
                                          "serve the dashboard on 127.0.0.1; the first stdout line is its URL.")
    p.add_argument("--device", type=choice("--device", DEVICES), default="lokomat", metavar="{" + ",".join(DEVICES)
                   + "}", help="the simulated device (default: lokomat)")
    p.add_argument("--port", type=int_at_least("--port", 1), default=8765, metavar="N",
                   help="TCP port on 127.0.0.1 (default: 8765)")
    p.add_argument("--rate-hz", type=finite_float("--rate-hz", "Hz", positive=True), default=1000.0, metavar="HZ",
                   help="loop rate (default: 1000)")
    p.add_argument("--spin-s", type=finite_float("--spin-s", "s"), default=None, metavar="S",
                   help="how long before each deadline the loop stops sleeping and spins (default: 0.2 ms with "
                        "real-time rights, else the whole period; the README's measurements)")
    p.add_argument("--record", type=Path, default=None, metavar="DIR", help="record the session as MCAP into DIR")
    p.add_argument("--config", type=Path, default=None, metavar="FILE",
                   help="the scenario as TOML (as `cogait lokomat simulate --config`; default: the demo's)")
    p.add_argument("--stall-ms", type=finite_float("--stall-ms", "ms", positive=True), default=30.0, metavar="MS",
                   help="a loop silent for longer than this is a stall: braked, LOOP_STALL (default: 30; this host's "
                        "harmless stalls reach 13-23 ms)")
    p.add_argument("--server-timeout", type=finite_float("--server-timeout", "s", positive=True), default=1.0,
                   metavar="S", help="a server silent for longer than this while walking: a controlled stop, "
                                     "SERVER_LOST (default: 1)")
    p.add_argument("--drive-watchdog-s", type=finite_float("--drive-watchdog-s", "s", positive=True), default=None,
                   metavar="S", help="the simulated drives' watchdog: no fresh command for S seconds and they cut "
                                     "their torque and brake (default: the device's, 0.05 for the Lokomat)")
    p.add_argument("--deadman", type=finite_float("--deadman", "s", positive=True), default=None, metavar="S",
                   help="with no dashboard connected for S seconds while walking, a controlled stop (default: only "
                        "the NO_OPERATOR alarm after 5 s)")
    p.add_argument("--estop-port", type=int_at_least("--estop-port", 0), default=None, metavar="N",
                   help="the e-stop listener's own port on 127.0.0.1 (default: --port + 1; 0: any free port, which "
                        "the second stdout line names)")
    p.add_argument("--observer", action="store_true",
                   help="also print a read-only observer link (page, status, stream; no commands) on the third "
                        "stdout line")
    p.add_argument("--inject-faults", action="store_true",
                   help="allow POST /api/inject for rehearsing faults (off by default: 404)")
    p.set_defaults(handler=run_serve)


def _config(args):
    if args.config is None:
        from cogait.cli.demo import demo_config

        return demo_config(0)
    from cogait.cli.scenario import lokomat_config, read_toml

    return lokomat_config(read_toml(args.config))


def run_serve(args: argparse.Namespace) -> int:
    from cogait.errors import check_range
    from cogait.runtime.process import LoopOptions

    if args.port > 65535:
        raise ConfigError("--port", args.port, "1 .. 65535")
    check_range("--rate-hz", args.rate_hz, 50.0, 5000.0, "Hz")
    if args.spin_s is not None:
        check_range("--spin-s", args.spin_s, 0.0, 1.0 / args.rate_hz, "s")
    if args.record is not None:
        check_output_paths(figures_dir=args.record, figures_option="--record")
    check_range("--stall-ms", args.stall_ms, 5.0, 10_000.0, "ms")
    check_range("--server-timeout", args.server_timeout, 0.05, 60.0, "s")
    if args.deadman is not None:
        check_range("--deadman", args.deadman, 1.0, 3600.0, "s")
    if args.drive_watchdog_s is not None:
        check_range("--drive-watchdog-s", args.drive_watchdog_s, 0.005, 5.0, "s")
    estop_port = args.estop_port if args.estop_port is not None else args.port + 1
    if estop_port > 65535 or estop_port == args.port:
        raise ConfigError("--estop-port", estop_port, f"0 .. 65535, not --port {args.port}")
    config = _config(args)
    sock = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    try:
        sock.bind(("127.0.0.1", args.port))
    except OSError as error:
        sock.close()
        raise ConfigError("--port", args.port, f"a free port on 127.0.0.1 ({error.strerror})") from None

    import uvicorn

    from cogait.dashboard.server import create_app
    from cogait.runtime.host import RuntimeHost

    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(name)s %(levelname)s %(message)s",
                        stream=sys.stderr)
    options = LoopOptions(rate_hz=args.rate_hz, spin_s=args.spin_s, stall_ms=args.stall_ms,
                          server_timeout_s=args.server_timeout, inject_faults=args.inject_faults,
                          drive_watchdog_s=args.drive_watchdog_s)
    host = RuntimeHost(args.device, config, options, record_dir=args.record, deadman_s=args.deadman)
    listener = None
    try:
        app, token = create_app(host, observer=args.observer or None)
        from cogait.dashboard.estop_listener import EstopListener

        try:
            listener = EstopListener(host, token, estop_port, origins=(f"http://127.0.0.1:{args.port}",))
        except OSError as error:
            raise ConfigError("--estop-port", estop_port, f"a free port on 127.0.0.1 ({error.strerror})") from None
        host.estop_port = listener.port
        sock.listen(128)  # a client that comes as soon as the URL is printed waits in the backlog
        say(f"http://127.0.0.1:{args.port}/?token={token}")
        say(f"e-stop: POST http://127.0.0.1:{listener.port}/estop?token={token}")
        if app.state.observer_token is not None:
            say(f"observer: http://127.0.0.1:{args.port}/?token={app.state.observer_token}")
        # a dashboard left open must not hold the shutdown: its WebSocket is closed after 2 s. Frames go
        # uncompressed: permessage-deflate compressed each frame once per client, the server's largest cost under
        # many dashboards (a third of its time with 100 clients, measured), for frames of a few kB
        # a WebSocket message is capped as a POST's body is (the dashboard sends none; uvicorn's default is 16 MiB)
        server = uvicorn.Server(uvicorn.Config(app, log_level="warning", lifespan="off", timeout_graceful_shutdown=2,
                                               ws_per_message_deflate=False, ws_max_size=65536))
        try:
            server.run(sockets=[sock])
        except KeyboardInterrupt:  # uvicorn shuts down on Ctrl-C or SIGTERM, then raises the signal again
            pass
    finally:
        if listener is not None:
            listener.close()
        host.close()
        sock.close()
        if host.recorder is not None:
            print(f"recorded {host.recorder.path}", file=sys.stderr)
    return 0
