"""The e-stop's own listener: a socket, a thread and a route of its own, so that nothing the dashboard's server
does (a flood of requests, a 20 MB body, a busy event loop or thread pool) stands before an emergency stop.

``POST /estop?token=T`` (on ``--estop-port``, by default the dashboard's port + 1) writes the request straight into
the shared block's server link, which the loop reads every cycle (:meth:`cogait.runtime.process.LoopProcess.
emergency_stop`), then waits up to 50 ms for the loop to confirm it and answers with the latency it measured:
``{"estop": true, "confirmed": true, "safe_after_ms": …, "safe_at_s": …}``: from the request's arrival to the start
of the cycle that acted on it, and that start on the monotonic clock (``time.perf_counter``), which a client on the
same machine compares with its own send time. It shares no lock, pool or queue with the dashboard's server: one
thread per request (the standard library's threading HTTP server), the body never read beyond 1 kB, a wrong token
401, a foreign Origin 403.
"""

from __future__ import annotations

import json
import secrets
import threading
import time
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from urllib.parse import parse_qs, urlsplit

from cogait.runtime.process import LoopGone

#: how long the listener waits for the loop's confirmation before it answers [s]
CONFIRM_S = 0.05


class EstopListener:
    """Serves the e-stop on ``port`` (127.0.0.1) for ``host`` (a RuntimeHost) with ``token``; ``origins`` are the
    pages allowed to call it from a browser (the dashboard's own)."""

    def __init__(self, host, token: str, port: int, origins: tuple[str, ...] = ()):
        self.host = host
        expected = token.encode()
        listener = self

        class Handler(BaseHTTPRequestHandler):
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
                self.end_headers()
                self.wfile.write(body)

            def do_OPTIONS(self):  # noqa: N802 - the browser's preflight from the dashboard's page
                self.send_response(204 if self.headers.get("Origin") in origins else 403)
                origin = self.headers.get("Origin")
                if origin in origins:
                    self.send_header("Access-Control-Allow-Origin", origin)
                    self.send_header("Access-Control-Allow-Methods", "POST")
                    self.send_header("Access-Control-Allow-Credentials", "true")
                self.send_header("Content-Length", "0")
                self.end_headers()

            def do_POST(self):  # noqa: N802
                arrived = time.perf_counter()
                url = urlsplit(self.path)
                candidate = parse_qs(url.query).get("token", [""])[0].encode("utf-8", "replace")
                length = min(int(self.headers.get("Content-Length") or 0), 1024)
                if length > 0:
                    self.rfile.read(length)
                if url.path != "/estop":
                    return self._answer(404, {"error": f"no route {url.path!r}; allowed: POST /estop?token=…"})
                if not secrets.compare_digest(candidate, expected):
                    return self._answer(401, {"error": "a valid token is required: the URL printed at start-up"})
                origin = self.headers.get("Origin")
                if origin is not None and origin not in origins:
                    return self._answer(403, {"error": f"Origin {origin!r} may not stop this session; allowed: "
                                                       f"{', '.join(origins) or 'none'} or no Origin (a script)"})
                try:
                    listener.host.emergency_stop("e-stop listener")
                except LoopGone as error:
                    return self._answer(503, {"error": f"estop: {error}"})
                confirmed = listener.host.wait_for_estop(CONFIRM_S)
                safe_s = listener.host.loop.estop_seen()[1]
                return self._answer(200, {"estop": True, "confirmed": confirmed,
                                          "safe_after_ms": round((safe_s - arrived) * 1e3, 3) if confirmed else None,
                                          "safe_at_s": safe_s if confirmed else None})

        self.server = ThreadingHTTPServer(("127.0.0.1", port), Handler)
        self.server.daemon_threads = True
        self.port = self.server.server_address[1]
        self._thread = threading.Thread(target=self.server.serve_forever, daemon=True, name="cogait-estop")
        self._thread.start()

    def close(self) -> None:
        self.server.shutdown()
        self.server.server_close()
        self._thread.join()
