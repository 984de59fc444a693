"""The therapist's dashboard: a FastAPI app over a :class:`~cogait.runtime.host.RuntimeHost`.

- ``GET /?token=T``: sets the token as an HttpOnly, SameSite=Strict cookie and redirects (303) to ``/``, which
  serves the page (``web/``) to that cookie; its chart code is the npm package uPlot that ``make setup``
  installs (nothing third-party is in the repository);
- ``GET /api/status``: state, cycles, period jitter, overruns, faults, parameters, gains, ranges;
- ``GET /api/whoami``: ``{"role": "operator" | "observer"}``;
- ``POST /api/command``: one command (JSON), checked before it reaches the loop: 200 with the new status,
  400 with a message for anything not allowed, 413 for a body over 16 KiB, 429 when commands come faster than
  10 a second;
- ``WS /ws``: the signals at 50 Hz (every 10th cycle's row, a frame every 20 ms, the same frame to every
  client) with the status ten times a second.

Every route wants the token printed at start-up, as ``?token=`` or as the page's cookie; without it, 401 (the
WebSocket's handshake too). A POST or a WebSocket whose Origin header names another site gets 403. An observer's
token (``create_app(..., observer=True)``) opens the page, the status and the stream; its POSTs get 403.
"""

from __future__ import annotations

import asyncio
import json
import secrets
from pathlib import Path

from fastapi import FastAPI, Request, WebSocket, WebSocketDisconnect
from fastapi.responses import FileResponse, HTMLResponse, JSONResponse, RedirectResponse

from cogait.dashboard import command_fields, json_body, same_origin
from cogait.dashboard.access import OPERATOR, Access
from cogait.dashboard.body_limit import BodyLimit
from cogait.runtime.faults import LOG
from cogait.runtime.host import CommandError, RuntimeHost
from cogait.runtime.process import LoopGone
from cogait.runtime.strict_json import json_text

WEB = Path(__file__).with_name("web")
FRAME_S = 0.02


def uplot_dist() -> Path:
    """Where ``make setup`` (npm ci) put uPlot's built files."""
    return WEB / "node_modules" / "uplot" / "dist"


UNAUTHORISED = "a valid token is required: open the URL printed at start-up"
READ_ONLY = ("read-only observer link: this link shows the session; commands need the operator's link (the first URL "
             "printed at start-up)")


class Refusal(JSONResponse):
    """An error's answer, ASCII-escaped: its message may quote what the client sent, and a lone surrogate from a
    JSON escape cannot be encoded as UTF-8."""

    def render(self, content) -> bytes:
        return json.dumps(content).encode("ascii")


def refuse(message: str, status: int) -> Refusal:
    return Refusal({"error": message}, status)


async def deny(websocket: WebSocket, message: str, status: int) -> None:
    """Refuse a WebSocket's handshake with an HTTP answer where the server can send one (uvicorn can), else by
    closing it (1008), which such a server answers with 403."""
    if "websocket.http.response" in (websocket.scope.get("extensions") or {}):
        await websocket.send_denial_response(refuse(message, status))
    else:
        await websocket.close(code=1008)


def create_app(host: RuntimeHost, token: str | None = None, observer: str | bool | None = None) -> tuple[FastAPI, str]:
    """The app and its operator's access token (a fresh random one unless given). ``observer``: True for a fresh
    read-only token, or that token; ``app.state.observer_token`` holds it (None without one)."""
    operator_token = token or secrets.token_urlsafe(18)
    observer_token = secrets.token_urlsafe(18) if observer is True else (observer or None)
    access = Access(operator_token, observer_token)
    app = FastAPI(title="cogait", docs_url=None, redoc_url=None, openapi_url=None)
    app.add_middleware(BodyLimit)
    app.state.observer_token = observer_token

    def who(connection: Request | WebSocket, token: str | None) -> str | None:
        return access.role(token, connection.cookies)

    @app.get("/")
    def page(request: Request, token: str | None = None):
        role = who(request, token)
        if role is None:
            return refuse(UNAUTHORISED, 401)
        if token is not None:
            # the token leaves the address bar (the history, a screenshot, a shared screen) for a cookie that no
            # script can read and no other site's request carries
            response = RedirectResponse("./", 303)
            name, value = access.cookie(role)
            response.set_cookie(name, value, httponly=True, samesite="strict", path="/")
            return response
        return HTMLResponse((WEB / "index.html").read_text().replace("__ROLE__", role),
                            headers={"Cache-Control": "no-store"})

    @app.get("/static/{name}")
    def static(request: Request, name: str, token: str | None = None):
        if who(request, token) is None:
            return refuse(UNAUTHORISED, 401)
        files = {"dashboard.js": WEB / "dashboard.js", "dashboard.css": WEB / "dashboard.css",
                 "uPlot.iife.min.js": uplot_dist() / "uPlot.iife.min.js",
                 "uPlot.min.css": uplot_dist() / "uPlot.min.css"}
        path = files.get(name)
        if path is None or not path.exists():
            return refuse(f"no static file {name!r} (uPlot missing? run make setup)", 404)
        return FileResponse(path)

    @app.get("/api/status")
    def status(request: Request, token: str | None = None):
        if who(request, token) is None:
            return refuse(UNAUTHORISED, 401)
        return JSONResponse(json.loads(json_text(host.status())))

    @app.get("/api/whoami")
    def whoami(request: Request, token: str | None = None):
        role = who(request, token)
        if role is None:
            return refuse(UNAUTHORISED, 401)
        return JSONResponse({"role": role})

    def operator_only(request: Request, token: str | None):
        """The refusal of a POST that is not the operator's, from no other site (None: it may go on)."""
        refused = same_origin.refusal(request.scope)
        if refused is not None:
            return refuse(refused, 403)
        role = who(request, token)
        if role is None:
            return refuse(UNAUTHORISED, 401)
        if role != OPERATOR:
            return refuse(READ_ONLY, 403)
        return None

    @app.get("/api/strides")
    def strides(request: Request, token: str | None = None):
        if who(request, token) is None:
            return refuse(UNAUTHORISED, 401)
        return JSONResponse(json.loads(json_text({"strides": host.stride_history()})))

    @app.post("/api/inject")
    async def inject(request: Request, token: str | None = None):
        if not host.options.inject_faults:  # the route does not exist unless the session was started for it
            return refuse("no route /api/inject: start cogait serve --inject-faults to rehearse faults", 404)
        refused = operator_only(request, token)
        if refused is not None:
            return refused
        try:
            body = json_body.parse(await request.body())
        except json_body.BadRequest as error:
            return refuse(str(error), error.status)
        try:
            return JSONResponse(json.loads(json_text(await asyncio.to_thread(host.inject, body))))
        except CommandError as error:
            return refuse(str(error), error.status)

    @app.post("/api/command")
    async def command(request: Request, token: str | None = None):
        refused = operator_only(request, token)
        if refused is not None:
            return refused
        try:
            # on the event loop: BodyLimit keeps the body to 16 KiB (well under a millisecond to parse), and the
            # e-stop below must not wait for a thread
            body = json_body.parse(await request.body())
        except json_body.BadRequest as error:
            return refuse(str(error), error.status)
        try:
            if isinstance(body, dict) and body.get("cmd") == "estop":
                # strictly parsed, so this is the body's only "cmd": the robot stops before the other fields are
                # looked at, since an e-stop must not be refused for a stray field
                try:  # from the event loop itself, before any thread hop; the page's cookie says it is the page
                    host.emergency_stop("api" if token is not None else "dashboard")
                except LoopGone as error:
                    return refuse(f"estop: {error}", 503)
                try:
                    command_fields.check(body)
                except json_body.BadRequest as error:
                    return refuse(f"{error} (the e-stop was sent all the same)", error.status)
                body = {"cmd": "estop", "sent": True}
            else:
                command_fields.check(body)
        except json_body.BadRequest as error:
            return refuse(str(error), error.status)
        try:
            return JSONResponse(json.loads(json_text(await asyncio.to_thread(host.command, body))))
        except CommandError as error:
            return refuse(str(error), error.status)

    broadcast = Broadcast(host)

    @app.websocket("/ws")
    async def signals(websocket: WebSocket, token: str | None = None):
        refused = same_origin.refusal(websocket.scope)
        if refused is not None:
            await deny(websocket, refused, 403)
            return
        if who(websocket, token) is None:
            await deny(websocket, UNAUTHORISED, 401)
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

    return app, operator_token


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
        self.host.clients = len(self.clients)  # the NO_OPERATOR alarm and the deadman watch it
        return frames

    def leave(self, frames: asyncio.Queue) -> None:
        self.clients.discard(frames)
        self.host.clients = len(self.clients)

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
