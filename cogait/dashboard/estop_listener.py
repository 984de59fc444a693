"""The e-stop's own listener: a process, a socket and a route of its own, so that nothing the dashboard's server
does (a flood of requests, a 20 MB body, 100 clients' frames, a hung thread) stands before an emergency stop.

``POST /estop?token=T`` (on ``--estop-port``, by default the dashboard's port + 1; the operator's cookie stands for the
token, as on every route of the dashboard's, so the page's button comes here first) adds one to the listener's own
counter in the shared block's server link, which the loop reads every cycle, then waits for the loop to confirm it
(50 ms, or the loop's own stall limit where that is longer: a loop silent for less is not faulty) and answers
``{"estop": true, "confirmed": true, "safe_after_ms": …, "safe_at_s": …}``: from the
request's arrival to the start of the cycle that acted on it, and that start on the monotonic clock
(``time.perf_counter``), which a client on the same machine compares with its own send time.

Why a process: in the server's process the listener's thread had to take the GIL from whichever thread held it (the
event loop draining a 20 MB body, encoding frames for 100 clients), up to the 5 ms switch interval each time:
measured p99 7.4 ms under that load. Its own process shares no GIL, lock, pool or queue with the server; it takes
the real-time FIFO class just under the loop's where it may (else a raised nice level), off the loop's CPU, so the
scheduler runs it the moment a request arrives. Its HTTP is :mod:`cogait.dashboard.small_http`'s: one thread and
sockets that never block, a request handled only once it is whole, each connection given :data:`IDLE_S` from its
accept, at most :data:`MAX_CONNECTIONS` open (served one at a time, a socket opened and left silent, a browser's
preconnect or a stuck or hostile client, held every e-stop behind it). An e-stop is filed the moment its request
is whole, and its confirmation is polled between the other connections' events. The body is never read beyond
1 kB, a wrong token is 401, a foreign Origin 403.
"""

from __future__ import annotations

import multiprocessing as mp
import os
from http.cookies import CookieError, SimpleCookie
from urllib.parse import parse_qs, urlsplit

from cogait.dashboard.small_http import Reply, Request, SmallServer, Waiting

#: how long the listener waits at least for the loop's confirmation before it answers [s]
CONFIRM_S = 0.05


def confirm_window_s(stall_ms: float) -> float:
    """How long the listener waits for the loop's confirmation [s]: :data:`CONFIRM_S`, or the loop's stall limit and
    two cycles where that is longer. A loop may be silent up to its stall limit before LOOP_STALL calls it faulty (a
    loaded host's sessions raise the limit), and an e-stop "not confirmed" within that would be a false alarm."""
    return max(CONFIRM_S, stall_ms / 1e3 + 0.002)
#: how long a connection may take from its accept to its whole request [s]
IDLE_S = 2.0
#: the most of a request's body the listener reads [bytes]
BODY_LIMIT = 1024
#: connections open at once; a new one drops the oldest that has sent nothing, else the oldest unanswered
MAX_CONNECTIONS = 64
#: the listener's real-time priority, under the loop's (cogait.runtime.process.REALTIME_PRIORITY)
LISTENER_PRIORITY = 40


class EstopListener:
    """Serves the e-stop on ``port`` (127.0.0.1; 0: any free port, then :attr:`port`) for the session whose shared
    block is ``host``'s, with ``token``; ``origins`` are the pages allowed to call it from a browser (the
    dashboard's own). Raises OSError when the port cannot be had."""

    def __init__(self, host, token: str, port: int, origins: tuple[str, ...] = ()):
        context = mp.get_context("spawn")
        ready, child = context.Pipe(duplex=False)
        cpu = host.loop.cpu
        self.confirm_s = confirm_window_s(host.options.stall_ms)
        self.process = context.Process(target=serve, args=(host.loop.shared.name, token, port, origins, cpu,
                                                           self.confirm_s, child),
                                       daemon=True, name="cogait-estop")
        self.process.start()
        child.close()
        message = ready.recv() if ready.poll(30.0) else ("error", "the e-stop listener did not start")
        ready.close()
        if message[0] != "port":
            self.process.kill()
            raise OSError(98, message[1])
        self.port = message[1]

    def close(self) -> None:
        self.process.terminate()
        self.process.join(5.0)


def _die_with_the_server() -> None:
    """Ask the kernel to end this process when the server's ends, however it ends (Linux's PR_SET_PDEATHSIG): a
    listener left behind would hold the port and answer for a session that is gone."""
    try:
        import ctypes
        import signal

        ctypes.CDLL(None, use_errno=True).prctl(1, signal.SIGKILL)  # PR_SET_PDEATHSIG
    except (OSError, AttributeError):
        pass


def _claim_priority(loop_cpu: int | None) -> None:
    cpus = os.sched_getaffinity(0)
    if loop_cpu is not None and len(cpus) > 1:
        os.sched_setaffinity(0, cpus - {loop_cpu})
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(LISTENER_PRIORITY))
    except (OSError, AttributeError):
        try:
            os.setpriority(os.PRIO_PROCESS, 0, -5)
        except OSError:
            pass


def _cookies(header: str | None) -> dict[str, str]:
    """A request's cookies by name (none where the header does not parse)."""
    jar = SimpleCookie()
    try:
        jar.load(header or "")
    except CookieError:
        return {}
    return {name: morsel.value for name, morsel in jar.items()}


def serve(shm_name: str, token: str, port: int, origins: tuple[str, ...], loop_cpu, confirm_s: float,
          ready) -> None:  # its process
    from cogait.runtime.shared import LOOP_LINK, SERVER_LINK, attach_links

    _die_with_the_server()
    if os.getppid() == 1:  # the server ended before the request above
        return
    from cogait.dashboard.access import OPERATOR, Access

    shm, loop_link, server_link = attach_links(shm_name)
    access = Access(token)  # the operator's alone: an observer may not stop the session

    def cors(request: Request) -> dict[str, str]:
        origin = request.headers.get("Origin")
        if origin not in origins:
            return {"Vary": "Origin"}
        return {"Access-Control-Allow-Origin": origin, "Access-Control-Allow-Credentials": "true", "Vary": "Origin"}

    def handle(request: Request) -> Reply | Waiting:
        try:
            url = urlsplit(request.target)
        except ValueError:
            return Reply(400, {"error": "a target of the form /estop?token=…"}, cors(request))
        origin = request.headers.get("Origin")
        if request.method == "OPTIONS":  # a browser's preflight (the page's button sends a simple request: none)
            allowed = {"Access-Control-Allow-Methods": "POST", "Access-Control-Allow-Headers": "Content-Type"}
            return Reply(204 if origin in origins else 403, None, {**cors(request),
                                                                    **(allowed if origin in origins else {})})
        if request.method != "POST":
            return Reply(405, {"error": f"method {request.method!r}; allowed: POST /estop?token=…"},
                         {"Allow": "POST", **cors(request)})
        if url.path != "/estop":
            return Reply(404, {"error": f"no route {url.path!r}; allowed: POST /estop?token=…"}, cors(request))
        query_token = parse_qs(url.query).get("token", [None])[0]
        if access.role(query_token, _cookies(request.headers.get("Cookie"))) != OPERATOR:
            return Reply(401, {"error": "a valid token is required: the URL printed at start-up"}, cors(request))
        if origin is not None and origin not in origins:
            return Reply(403, {"error": f"Origin {origin!r} may not stop this session; allowed: "
                                        f"{', '.join(origins) or 'none'} or no Origin (a script)"})
        requests = server_link[SERVER_LINK.ix.listener_estops] + 1.0
        server_link[SERVER_LINK.ix.listener_estops] = requests  # this process is its only writer, on one thread
        arrived = request.arrived_s

        def answer(confirmed: bool) -> Reply:
            safe_s = float(loop_link[LOOP_LINK.ix.estop_safe_s])
            return Reply(200 if confirmed else 503, {
                "estop": True, "confirmed": confirmed,
                "safe_after_ms": round((safe_s - arrived) * 1e3, 3) if confirmed else None,
                "safe_at_s": safe_s if confirmed else None,
                **({} if confirmed else {"error": f"estop: filed, but the loop did not confirm it within "
                                                  f"{confirm_s * 1e3:.0f} ms: use the hardware emergency stop"})},
                cors(request))

        def poll() -> Reply | None:
            return answer(True) if loop_link[LOOP_LINK.ix.listener_estops_seen] >= requests else None

        return poll() or Waiting(poll, arrived + confirm_s, lambda: poll() or answer(False))

    try:
        server = SmallServer(("127.0.0.1", port), handle, idle_s=IDLE_S, body_limit=BODY_LIMIT,
                             max_connections=MAX_CONNECTIONS)
    except OSError as error:
        ready.send(("error", f"port {port}: {error.strerror}"))
        return
    _claim_priority(loop_cpu)
    ready.send(("port", server.port))
    ready.close()
    try:
        server.serve_forever()
    finally:
        server.close()
        shm.close()
