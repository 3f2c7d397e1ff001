"""The HTTP + rosbridge WebSocket server: a starlette app around one :class:`~mrsched.rosbridge.hub.Hub`.

``create_app(hub, static_dir=...)`` serves the WebSocket on ``/`` (where rosbridge clients connect by default,
as ``ws://host:9090``) and the files of ``static_dir`` over HTTP. The caller says which pages to serve
(``cli/serve.py`` passes the package's ``web`` directory); left out, the package's ``web`` data directory is
served, found as a resource of the ``mrsched`` distribution (no other mrsched module is imported), and
``static_dir=False`` serves no pages at all. Apps plug in with ``on_startup`` callbacks, which run on the
server's event loop after the hub is bound to it. ``ServerThread`` runs the whole thing with uvicorn in a
background thread (tests, ``mrsched study simulate``).
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
import socket
import threading
from collections.abc import Awaitable, Callable, Iterable
from importlib import resources
from pathlib import Path
from typing import Any

from starlette.applications import Starlette
from starlette.responses import RedirectResponse
from starlette.routing import Mount, Route, WebSocketRoute
from starlette.staticfiles import StaticFiles
from starlette.websockets import WebSocket, WebSocketDisconnect

from mrsched.rosbridge.hub import Hub, Refused

log = logging.getLogger(__name__)

StartupHook = Callable[[], Any | Awaitable[Any]]
PACE_STEP_S = 0.02  # a client over its frame rate is paused once it is this far behind, for as long as it is


def web_dir() -> Path:
    """The packaged static pages (``mrsched/web``, a data directory: nothing is imported from it)."""
    return Path(str(resources.files("mrsched") / "web"))


async def serve_connection(hub: Hub, websocket: WebSocket) -> None:
    """Pump one WebSocket: frames in to the hub, the connection's queue out to the socket.

    The handshake is refused (HTTP 403, logged) for a page whose ``Origin`` is not allowed and over the
    connection cap. Reader and writer each give the event loop back after every frame they handle once they
    have held it for ``Limits.slice_s``, and a client sending more than ``Limits.frame_rate`` frames a second
    is not read for a while (TCP pushes back on it), so one client's flood cannot stall the others.
    """
    try:
        conn = hub.connect(websocket.headers.get("origin"), websocket.headers.get("host"))
    except Refused as e:
        log.warning("WebSocket from %s refused: %s", websocket.client.host if websocket.client else "?", e)
        await websocket.close(code=1008)
        return
    try:
        await websocket.accept()
    except BaseException:
        hub.disconnect(conn)
        raise
    slice_s = hub.limits.slice_s
    loop = asyncio.get_running_loop()

    async def writer() -> None:
        held = loop.time()
        while True:
            frames = await conn.next_frames()
            if frames is None:
                break
            for frame in frames:  # one message, or the fragments of one message, back to back
                if isinstance(frame, bytes):
                    await websocket.send_bytes(frame)
                else:
                    await websocket.send_text(frame)
                if loop.time() - held > slice_s:
                    await asyncio.sleep(0)
                    held = loop.time()
        with contextlib.suppress(Exception):
            await websocket.close()

    wtask = asyncio.create_task(writer())
    try:
        held = loop.time()
        while True:
            event = await websocket.receive()
            if event["type"] == "websocket.disconnect":
                break
            data = event.get("text")
            if data is None:
                data = event.get("bytes")
            if data is not None:
                await hub.receive(conn, data)
            if conn.closed:
                break
            pause = conn.frame_bucket.wait()  # over its frame rate: the socket is not read for that long
            if pause > PACE_STEP_S:  # (in steps, not a timer per frame)
                await asyncio.sleep(pause)
                held = loop.time()
            elif loop.time() - held > slice_s:  # frames already buffered are read without a pause: make one
                await asyncio.sleep(0)
                held = loop.time()
    except (WebSocketDisconnect, RuntimeError):
        pass
    finally:
        hub.disconnect(conn)
        wtask.cancel()
        with contextlib.suppress(asyncio.CancelledError, Exception):
            await wtask


def create_app(
    hub: Hub, *, on_startup: Iterable[StartupHook] = (), static_dir: Path | str | None | bool = None
) -> Starlette:
    """The ASGI app: rosbridge on ``ws://HOST:PORT/``, the files of ``static_dir`` under ``/``.

    ``/`` redirects to ``/index.html``. ``static_dir=None`` serves the packaged ``web`` pages, ``False`` none.
    """
    hooks = list(on_startup)

    @contextlib.asynccontextmanager
    async def lifespan(app: Starlette):
        hub.attach_loop(asyncio.get_running_loop())
        for hook in hooks:
            res = hook()
            if asyncio.iscoroutine(res):
                await res
        yield
        if hub.cancel_all_goals():  # a goal's worker thread would otherwise hold the shutdown until it ends
            log.info("shutting down: running action goals were asked to stop")

    async def ws(websocket: WebSocket) -> None:
        await serve_connection(hub, websocket)

    async def index(request: Any) -> RedirectResponse:
        return RedirectResponse("/index.html")

    routes: list[Any] = [WebSocketRoute("/", ws)]
    if static_dir is not False:
        routes.append(Route("/", index))
        routes.append(Mount("/", StaticFiles(directory=str(static_dir or web_dir()), html=True)))
    return Starlette(routes=routes, lifespan=lifespan)


def bind_socket(host: str, port: int) -> socket.socket:
    """A listening TCP socket (``port=0`` picks a free one); raises OSError if the address is taken."""
    family = socket.AF_INET6 if ":" in host else socket.AF_INET
    sock = socket.socket(family, socket.SOCK_STREAM)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    sock.bind((host, port))
    sock.listen(128)
    sock.set_inheritable(True)
    return sock


def uvicorn_config(app: Starlette, hub: Hub, **kw: Any):
    import uvicorn

    return uvicorn.Config(
        app,
        log_config=None,
        ws_max_size=max(16 * 1024 * 1024, 2 * hub.max_message_bytes),
        ws_per_message_deflate=False,
        lifespan="on",
        **kw,
    )


class ServerThread:
    """Run an app with uvicorn on a background thread: ``start()`` returns once it accepts connections."""

    def __init__(self, app: Starlette, hub: Hub, host: str = "127.0.0.1", port: int = 0) -> None:
        import uvicorn

        self.sock = bind_socket(host, port)
        self.host = host
        self.port = self.sock.getsockname()[1]
        self.server = uvicorn.Server(uvicorn_config(app, hub))
        self.thread = threading.Thread(target=self._run, name=f"mrsched-serve-{self.port}", daemon=True)
        self.error: BaseException | None = None

    @property
    def url(self) -> str:
        return f"ws://{self.host}:{self.port}/"

    @property
    def http_url(self) -> str:
        return f"http://{self.host}:{self.port}"

    def _run(self) -> None:
        try:
            asyncio.run(self.server.serve(sockets=[self.sock]))
        except BaseException as e:  # reported by start()/stop()
            self.error = e

    def start(self, timeout: float = 10.0) -> ServerThread:
        self.thread.start()
        waited = 0.0
        while not self.server.started:
            if self.error is not None or not self.thread.is_alive():
                raise RuntimeError(f"server failed to start: {self.error!r}")
            if waited > timeout:
                raise TimeoutError("server did not start in time")
            threading.Event().wait(0.02)
            waited += 0.02
        return self

    def stop(self, timeout: float = 10.0) -> None:
        self.server.should_exit = True
        self.thread.join(timeout)
        with contextlib.suppress(OSError):
            self.sock.close()

    def __enter__(self) -> ServerThread:
        return self.start()

    def __exit__(self, *exc: Any) -> None:
        self.stop()
