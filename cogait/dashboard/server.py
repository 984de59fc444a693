"""The therapist's dashboard: a FastAPI app over a :class:`~cogait.runtime.host.RuntimeHost`.

- ``GET /?token=T``: the page (``web/``), its chart code from the npm package uPlot that
  ``make setup`` installs (nothing third-party is in the repository);
- ``GET /api/status?token=T``: state, cycles, period jitter, overruns, faults, parameters, gains, ranges;
- ``POST /api/command?token=T``: one command (JSON), checked before it reaches the loop: 200 with the new status,
  400 with a message for anything not allowed, 429 when commands come faster than 10 a second;
- ``WS /ws?token=T``: the signals at 50 Hz (every 10th cycle's row, a frame every 20 ms, the same frame to every
  client) with the status ten times a second.

Every route wants the token printed at start-up; without it, 401 (the WebSocket closes with 1008).
"""

from __future__ import annotations

import asyncio
import json
import secrets
from pathlib import Path

from fastapi import FastAPI, Request, WebSocket, WebSocketDisconnect
from fastapi.responses import FileResponse, HTMLResponse, JSONResponse

from cogait.runtime.faults import LOG
from cogait.runtime.host import CommandError, RuntimeHost
from cogait.runtime.process import LoopGone
from cogait.runtime.strict_json import json_text

WEB = Path(__file__).with_name("web")
FRAME_S = 0.02


def uplot_dist() -> Path:
    """Where ``make setup`` (npm ci) put uPlot's built files."""
    return WEB / "node_modules" / "uplot" / "dist"


def create_app(host: RuntimeHost, token: str | None = None) -> tuple[FastAPI, str]:
    """The app and its access token (a fresh random one unless given)."""
    token = token or secrets.token_urlsafe(18)
    app = FastAPI(title="cogait", docs_url=None, redoc_url=None, openapi_url=None)

    def allowed(candidate: str | None) -> bool:
        return candidate is not None and secrets.compare_digest(candidate, token)

    def unauthorised() -> JSONResponse:
        return JSONResponse({"error": "a valid token is required: open the URL printed at start-up"}, 401)

    @app.get("/")
    def page(token: str | None = None):
        if not allowed(token):
            return unauthorised()
        return HTMLResponse((WEB / "index.html").read_text().replace("__TOKEN__", token))

    @app.get("/static/{name}")
    def static(name: str, token: str | None = None):
        if not allowed(token):
            return unauthorised()
        files = {"dashboard.js": WEB / "dashboard.js", "dashboard.css": WEB / "dashboard.css",
                 "uPlot.iife.min.js": uplot_dist() / "uPlot.iife.min.js",
                 "uPlot.min.css": uplot_dist() / "uPlot.min.css"}
        path = files.get(name)
        if path is None or not path.exists():
            return JSONResponse({"error": f"no static file {name!r} (uPlot missing? run make setup)"}, 404)
        return FileResponse(path)

    @app.get("/api/status")
    def status(token: str | None = None):
        if not allowed(token):
            return unauthorised()
        return JSONResponse(json.loads(json_text(host.status())))

    @app.post("/api/command")
    async def command(request: Request, token: str | None = None):
        if not allowed(token):
            return unauthorised()
        try:
            body = json.loads(await request.body() or b"null")
        except (json.JSONDecodeError, UnicodeDecodeError) as error:
            return JSONResponse({"error": f"the body is not JSON: {error}"}, 400)
        if isinstance(body, dict) and body.get("cmd") == "estop":
            try:
                host.emergency_stop()  # from the event loop itself, before any thread hop
            except LoopGone as error:
                return JSONResponse({"error": f"estop: {error}"}, 503)
            body = {"cmd": "estop", "sent": True}
        try:
            return JSONResponse(json.loads(json_text(await asyncio.to_thread(host.command, body))))
        except CommandError as error:
            return JSONResponse({"error": str(error)}, error.status)

    broadcast = Broadcast(host)

    @app.websocket("/ws")
    async def signals(websocket: WebSocket, token: str | None = None):
        if not allowed(token):
            await websocket.close(code=1008)
            return
        await websocket.accept()
        await websocket.send_text(json_text({"channels": list(host.signals.names),
                                              "params": list(host.device.param_names)}))
        frames = broadcast.join()
        try:
            while True:
                await websocket.send_text(await frames.get())
        except (WebSocketDisconnect, RuntimeError, ConnectionError):
            return
        finally:
            broadcast.leave(frames)

    return app, token


class Broadcast:
    """One frame every 20 ms, encoded once and queued to every client: a client too slow for the stream loses its
    oldest frames, never the others' (each queue holds 8)."""

    def __init__(self, host: RuntimeHost):
        self.host = host
        self.clients: set[asyncio.Queue] = set()
        self._task: asyncio.Task | None = None

    def join(self) -> asyncio.Queue:
        if self._task is None:
            self._task = asyncio.get_running_loop().create_task(self._run())
        frames: asyncio.Queue = asyncio.Queue(maxsize=8)
        self.clients.add(frames)
        return frames

    def leave(self, frames: asyncio.Queue) -> None:
        self.clients.discard(frames)

    async def _run(self) -> None:
        loop = asyncio.get_running_loop()
        _, since = self.host.signal_frame(1 << 62)
        tick = 0
        deadline = loop.time()
        while True:
            deadline = max(deadline + FRAME_S, loop.time() - FRAME_S)  # after a stall, no burst of frames
            await asyncio.sleep(max(0.0, deadline - loop.time()))
            try:
                if not self.clients:
                    _, since = self.host.signal_frame(1 << 62)
                    continue
                rows, since = self.host.signal_frame(since)
                frame = {"rows": rows}
                tick += 1
                if tick % 5 == 0:  # the status ten times a second
                    frame["status"] = await asyncio.to_thread(self.host.status)
                text = json_text(frame)
            except Exception:  # one bad frame must not end the stream for every dashboard
                LOG.exception("dashboard frame")
                continue
            for frames in list(self.clients):
                if frames.full():
                    frames.get_nowait()
                frames.put_nowait(text)
