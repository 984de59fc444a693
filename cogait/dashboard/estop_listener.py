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
scheduler runs it the moment a request arrives. A request already whole in the socket's buffer when the
connection is accepted (a browser's or a script's e-stop, a few hundred bytes in one segment) is answered at once,
since reading it cannot wait; any other connection gets a thread of its own, dropped after :data:`IDLE_S` without
a whole request. Served one at a time, a socket opened and left silent (a browser's preconnect, a stuck or hostile
client) held every e-stop behind it; a thread for every request cost the e-stop 0.4 ms at the median. The body is
never read beyond 1 kB, a wrong token is 401, a foreign Origin 403.
"""

from __future__ import annotations

import json
import multiprocessing as mp
import os
import re
import socket
import threading
import time
from http.cookies import CookieError, SimpleCookie
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from urllib.parse import parse_qs, urlsplit

#: how long the listener waits at least for the loop's confirmation before it answers [s]
CONFIRM_S = 0.05


def confirm_window_s(stall_ms: float) -> float:
    """How long the listener waits for the loop's confirmation [s]: :data:`CONFIRM_S`, or the loop's stall limit and
    two cycles where that is longer. A loop may be silent up to its stall limit before LOOP_STALL calls it faulty (a
    loaded host's sessions raise the limit), and an e-stop "not confirmed" within that would be a false alarm."""
    return max(CONFIRM_S, stall_ms / 1e3 + 0.002)
#: how long a connection may stay silent before its request is whole [s]
IDLE_S = 2.0
#: the most of a request's start the listener reads [bytes]
BODY_LIMIT = 1024
_HEAD_LIMIT = 8192
_CONTENT_LENGTH = re.compile(rb"\r\ncontent-length:[ \t]*(\d{1,9})", re.IGNORECASE)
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


def whole_request_waiting(connection: socket.socket) -> bool:
    """Whether ``connection``'s buffer already holds a whole request (its head and as much of its body as the
    listener reads), so that answering it here cannot wait on the client. Looked at without taking it out."""
    try:
        start = connection.recv(_HEAD_LIMIT, socket.MSG_PEEK | socket.MSG_DONTWAIT)
    except OSError:  # nothing yet (BlockingIOError), or the client already gone
        return False
    end = start.find(b"\r\n\r\n")
    if end < 0:
        return False
    length = _CONTENT_LENGTH.search(start[:end + 2])
    return len(start) >= end + 4 + min(int(length.group(1)) if length else 0, BODY_LIMIT)


class _Server(ThreadingHTTPServer):
    """A whole request at once, any other connection on a thread of its own (the module's docstring says why)."""

    def process_request(self, request, client_address):
        if not whole_request_waiting(request):
            return super().process_request(request, client_address)
        self.finish_request(request, client_address)  # an error is the caller's (BaseServer's handle_error)
        self.shutdown_request(request)


def serve(shm_name: str, token: str, port: int, origins: tuple[str, ...], loop_cpu, confirm_s: float,
          ready) -> None:  # its process
    from cogait.runtime.shared import LOOP_LINK, SERVER_LINK, attach_links

    _die_with_the_server()
    if os.getppid() == 1:  # the server ended before the request above
        return
    from cogait.dashboard.access import OPERATOR, Access

    shm, loop_link, server_link = attach_links(shm_name)
    access = Access(token)  # the operator's alone: an observer may not stop the session
    filing = threading.Lock()  # the counter's one writer is this process, one request's thread at a time

    class Handler(BaseHTTPRequestHandler):
        timeout = IDLE_S

        def log_message(self, *args):  # the dashboard's log says what matters: the fault
            pass

        def _answer(self, status: int, payload: dict) -> None:
            body = json.dumps(payload).encode()
            self.send_response(status)
            self.send_header("Content-Type", "application/json")
            self.send_header("Content-Length", str(len(body)))
            origin = self.headers.get("Origin")
            if origin in origins:
                self.send_header("Access-Control-Allow-Origin", origin)
                self.send_header("Access-Control-Allow-Credentials", "true")
            try:
                self.end_headers()
                self.wfile.write(body)
            except OSError:  # the client has gone: the e-stop is filed all the same
                pass

        def do_OPTIONS(self):  # noqa: N802 - the browser's preflight from the dashboard's page
            origin = self.headers.get("Origin")
            self.send_response(204 if origin in origins else 403)
            if origin in origins:
                self.send_header("Access-Control-Allow-Origin", origin)
                self.send_header("Access-Control-Allow-Methods", "POST")
                self.send_header("Access-Control-Allow-Credentials", "true")
            self.send_header("Content-Length", "0")
            self.end_headers()

        def do_POST(self):  # noqa: N802
            arrived = time.perf_counter()
            url = urlsplit(self.path)
            query_token = parse_qs(url.query).get("token", [None])[0]
            try:
                length = min(int(self.headers.get("Content-Length") or 0), BODY_LIMIT)
            except ValueError:
                length = 0
            if length > 0:
                self.rfile.read(length)
            if url.path != "/estop":
                return self._answer(404, {"error": f"no route {url.path!r}; allowed: POST /estop?token=…"})
            if access.role(query_token, _cookies(self.headers.get("Cookie"))) != OPERATOR:
                return self._answer(401, {"error": "a valid token is required: the URL printed at start-up"})
            origin = self.headers.get("Origin")
            if origin is not None and origin not in origins:
                return self._answer(403, {"error": f"Origin {origin!r} may not stop this session; allowed: "
                                                   f"{', '.join(origins) or 'none'} or no Origin (a script)"})
            with filing:
                requests = server_link[SERVER_LINK.ix.listener_estops] + 1.0
                server_link[SERVER_LINK.ix.listener_estops] = requests
            end = arrived + confirm_s
            while loop_link[LOOP_LINK.ix.listener_estops_seen] < requests and time.perf_counter() < end:
                time.sleep(0.0001)
            confirmed = bool(loop_link[LOOP_LINK.ix.listener_estops_seen] >= requests)
            safe_s = float(loop_link[LOOP_LINK.ix.estop_safe_s])
            return self._answer(200 if confirmed else 503, {
                "estop": True, "confirmed": confirmed,
                "safe_after_ms": round((safe_s - arrived) * 1e3, 3) if confirmed else None,
                "safe_at_s": safe_s if confirmed else None,
                **({} if confirmed else {"error": f"estop: filed, but the loop did not confirm it within "
                                                  f"{confirm_s * 1e3:.0f} ms: use the hardware emergency stop"})})

    try:
        server = _Server(("127.0.0.1", port), Handler)
    except OSError as error:
        ready.send(("error", f"port {port}: {error.strerror}"))
        return
    _claim_priority(loop_cpu)
    ready.send(("port", server.server_address[1]))
    ready.close()
    try:
        server.serve_forever()
    finally:
        server.server_close()
        shm.close()
