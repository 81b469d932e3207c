"""The web server of the browser tool: static page, one WebSocket per page, scenes pushed at a fixed rate.

aiohttp on its own asyncio loop in a daemon thread, so the rclpy executor keeps the
main thread. The server knows nothing of ROS: it calls ``frame()`` for each scene,
hands every message a page sends to ``on_action(client, message)``, and offers
:meth:`UiServer.send` and :meth:`UiServer.broadcast`, which any thread may call.

WebSocket protocol (JSON text frames): the server sends ``{"type": "scene", ...}``
(:meth:`swarm_ui.scene.SceneState.frame`) every ``1 / scene_rate`` s to every page,
and whatever the node broadcasts (``hello``, ``arena``, ``status``, ``reply``,
``recording``); a page sends actions ``{"type": <action>, "req": <int>, ...}``
(:mod:`swarm_ui.actions`).

Access (:mod:`swarm_ui.access`): every request whose ``Host`` or ``Origin`` is not the address
served is refused with HTTP 403, and so is a WebSocket without the run's token
(``/ws?token=...``; the page takes it from its own URL, :attr:`UiServer.page_url`). Each refusal
is logged once per client address and reason, without a traceback; the pages connected go on.
"""
from __future__ import annotations

import asyncio
import itertools
import json
import logging
import threading
from collections.abc import Callable
from pathlib import Path
from typing import Any
from urllib.parse import urlencode

from aiohttp import WSMsgType, web

from swarm_ui.access import accepted_hosts, new_token, refusal, token_refusal

STATIC_DIR = Path(__file__).resolve().parent / "static"
CONTENT_TYPES = {".html": "text/html", ".js": "text/javascript", ".css": "text/css", ".png": "image/png",
                 ".svg": "image/svg+xml", ".json": "application/json"}
"""The content type of each kind of static file, set explicitly: a browser refuses an ES module served
under any type but JavaScript, and the platform's own table (``mimetypes``) differs between systems."""
SEND_TIMEOUT = 1.0
"""Seconds a page may take to accept one scene before it is dropped from that round."""
LOGGED_REFUSALS = 1000
"""Distinct (client address, reason) refusals logged; later ones are only counted."""


class UiServer:
    """Serves ``static_dir`` and the WebSocket ``/ws`` on ``host:port`` (port 0: any free port).

    Args:
        frame: returns the next scene (a JSON-able dict); called on the server thread.
        on_action: ``(client id, message dict)`` for every message a page sends.
        on_connect: ``(client id)`` -> messages to send a new page first (hello, arena).
        scene_rate: scenes per second pushed to every page.
        token: what a WebSocket must give as ``?token=`` (None: a new random one, :attr:`token`).
        log: called with the line that reports a refused request (default: this module's logger).
    """

    def __init__(self, *, host: str, port: int, frame: Callable[[], dict[str, Any]],
                 on_action: Callable[[int, dict[str, Any]], None],
                 on_connect: Callable[[int], list[dict[str, Any]]], scene_rate: float,
                 static_dir: Path = STATIC_DIR, token: str | None = None,
                 log: Callable[[str], None] | None = None):
        if not scene_rate > 0:
            raise ValueError(f"scene_rate must be positive, got {scene_rate}")
        if token is not None and not token:
            raise ValueError("the token must not be empty")
        self._frame, self._on_action, self._on_connect = frame, on_action, on_connect
        self.token = new_token() if token is None else token
        self._log = log if log is not None else logging.getLogger(__name__).warning
        self._refused: set[tuple[str, str]] = set()
        self.refusals = 0
        """Requests refused so far (the page or a file, or a WebSocket)."""
        self._hosts: frozenset[str] = frozenset()
        self._period = 1.0 / scene_rate
        self._static = static_dir
        self._clients: dict[int, web.WebSocketResponse] = {}
        self._ids = itertools.count(1)
        self.frames_sent = 0
        self._loop = asyncio.new_event_loop()
        self._started = threading.Event()
        self._error: BaseException | None = None
        self._runner: web.AppRunner | None = None
        self.port: int | None = None
        self.host = host
        self._thread = threading.Thread(target=self._run, args=(host, port), name="swarm_ui_web", daemon=True)
        self._thread.start()
        self._started.wait()
        if self._error is not None:
            self._thread.join(timeout=5.0)
            raise ValueError(f"cannot serve the page on {host}:{port}: {self._error}") from None

    @property
    def url(self) -> str:
        """The address served (the page is there; it connects only with :attr:`page_url`'s token)."""
        host = f"[{self.host}]" if ":" in self.host else self.host
        return f"http://{host}:{self.port}/"

    @property
    def page_url(self) -> str:
        """The URL to open: :attr:`url` with ``?token=``."""
        return f"{self.url}?{urlencode({'token': self.token})}"

    # ------------------------------------------------------------ thread

    def _run(self, host: str, port: int) -> None:
        asyncio.set_event_loop(self._loop)
        try:
            self._loop.run_until_complete(self._start(host, port))
        except BaseException as exc:  # reported to the constructor
            self._error = exc
            try:
                if self._runner is not None:
                    self._loop.run_until_complete(self._runner.cleanup())
            finally:
                self._loop.close()  # here, not at exit: a loop collected then reports an invalid descriptor
                self._started.set()
            return
        self._started.set()
        pusher = self._loop.create_task(self._push())
        try:
            self._loop.run_forever()
        finally:
            pusher.cancel()
            self._loop.run_until_complete(self._shutdown())
            self._loop.close()

    async def _start(self, host: str, port: int) -> None:
        app = web.Application(middlewares=[self._guard])
        app.router.add_get("/", self._index)
        app.router.add_get("/ws", self._websocket)
        app.router.add_get("/static/{name}", self._static_file)
        self._runner = web.AppRunner(app, access_log=None, handle_signals=False)
        await self._runner.setup()
        await web.TCPSite(self._runner, host, port).start()
        self.port = self._runner.addresses[0][1]
        self._hosts = accepted_hosts(host, self.port)

    async def _shutdown(self) -> None:
        for ws in list(self._clients.values()):
            await ws.close()
        if self._runner is not None:
            await self._runner.cleanup()

    def close(self) -> None:
        """Close every page's socket and stop the server thread."""
        if self._loop.is_running():
            self._loop.call_soon_threadsafe(self._loop.stop)
        self._thread.join(timeout=3.0)

    # ------------------------------------------------------------ handlers

    @web.middleware
    async def _guard(self, request: web.Request, handler) -> web.StreamResponse:
        """Every request names our address as its Host, and as its Origin if it has one; else 403."""
        reason = refusal(request.headers, self._hosts)
        if reason is not None:
            return self._refuse(request, reason)
        return await handler(request)

    def _refuse(self, request: web.Request, reason: str) -> web.Response:
        """HTTP 403 saying ``reason``; logged the first time this client address is refused for it."""
        self.refusals += 1
        peer = request.remote or "?"
        key = (peer, reason)
        if key not in self._refused and len(self._refused) < LOGGED_REFUSALS:
            self._refused.add(key)
            more = "" if len(self._refused) < LOGGED_REFUSALS else "; further refusals are not logged"
            self._log(f"refused {request.method} {request.path} from {peer}: {reason} "
                      f"(this server is {self.url}){more}")
        return web.Response(status=403, text=f"refused: {reason}\n",
                            headers={"Cache-Control": "no-store", "Referrer-Policy": "no-referrer"})

    async def _index(self, request: web.Request) -> web.FileResponse:
        return self._file(self._static / "index.html")

    async def _static_file(self, request: web.Request) -> web.FileResponse:
        """A file of the static directory itself (no subdirectories, nothing outside it)."""
        path = self._static / request.match_info["name"]
        if path.suffix not in CONTENT_TYPES or path.resolve().parent != self._static.resolve() or not path.is_file():
            raise web.HTTPNotFound()
        return self._file(path)

    @staticmethod
    def _file(path: Path) -> web.FileResponse:
        """``path`` with its content type; revalidated on every load, so a page never runs stale modules."""
        kind = CONTENT_TYPES[path.suffix]
        if kind.startswith("text/") or kind == "application/json":
            kind += "; charset=utf-8"
        return web.FileResponse(path, headers={"Content-Type": kind, "Cache-Control": "no-cache",
                                               "Referrer-Policy": "no-referrer"})

    async def _websocket(self, request: web.Request) -> web.StreamResponse:
        reason = token_refusal(request.query.get("token"), self.token)
        if reason is not None:
            return self._refuse(request, reason)
        ws = web.WebSocketResponse(heartbeat=10.0, max_msg_size=1 << 20)
        if not ws.can_prepare(request).ok:  # a plain request asking whether its token would do (the page's)
            return web.Response(status=204, headers={"Cache-Control": "no-store"})
        await ws.prepare(request)
        client = next(self._ids)
        for message in self._on_connect(client):
            await ws.send_str(json.dumps(message))
        self._clients[client] = ws
        try:
            async for msg in ws:
                if msg.type != WSMsgType.TEXT:
                    continue
                try:
                    data = json.loads(msg.data)
                except json.JSONDecodeError as exc:
                    await ws.send_str(json.dumps({"type": "reply", "ok": False, "message": f"not JSON: {exc}"}))
                    continue
                if isinstance(data, dict):
                    self._on_action(client, data)
        finally:
            self._clients.pop(client, None)
        return ws

    async def _push(self) -> None:
        """Send one scene to every page every period (the same text to all)."""
        loop = self._loop
        next_time = loop.time()
        while True:
            next_time += self._period
            if self._clients:
                text = json.dumps({"type": "scene", **self._frame()})
                await self._send_all(text)
                self.frames_sent += 1
            await asyncio.sleep(max(0.0, next_time - loop.time()))
            if loop.time() - next_time > self._period:  # fell behind: do not burst to catch up
                next_time = loop.time()

    async def _send_all(self, text: str, clients=None) -> None:
        targets = list(self._clients.items()) if clients is None else clients
        async def one(ws: web.WebSocketResponse) -> None:
            try:
                await asyncio.wait_for(ws.send_str(text), SEND_TIMEOUT)
            except (TimeoutError, ConnectionError, RuntimeError):
                pass
        await asyncio.gather(*(one(ws) for _, ws in targets))

    # ------------------------------------------------------------ any thread

    def broadcast(self, message: dict[str, Any]) -> None:
        """Send ``message`` to every page (thread-safe)."""
        text = json.dumps(message)
        asyncio.run_coroutine_threadsafe(self._send_all(text), self._loop)

    def send(self, client: int, message: dict[str, Any]) -> None:
        """Send ``message`` to one page, if it is still connected (thread-safe)."""
        text = json.dumps(message)

        async def to_client() -> None:
            ws = self._clients.get(client)
            if ws is not None:
                await self._send_all(text, [(client, ws)])
        asyncio.run_coroutine_threadsafe(to_client(), self._loop)

    @property
    def clients(self) -> int:
        return len(self._clients)
