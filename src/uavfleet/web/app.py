"""The live map as an ASGI application (Starlette) served by uvicorn in a background thread.

Routes: ``GET /`` the page (one self-contained HTML file shipped in the package: no
scripts, styles, fonts or map tiles from the network), ``GET /state`` a full JSON snapshot,
``GET /events`` a Server-Sent Events stream (a ``full`` message first, then a ``delta``
whenever the feed changed, at most :data:`PUSH_HZ` times a second per client), and
``GET /healthz``. The server only reads the :class:`~uavfleet.web.feed.LiveFeed`; it never
reaches back into the mission.
"""

from __future__ import annotations

import asyncio
import json
import threading
from collections.abc import AsyncIterator
from importlib import resources
from typing import Any

from uavfleet.errors import InputError, require
from uavfleet.web.feed import LiveFeed

PUSH_HZ = 10.0
"""Most messages a second sent to one page."""

KEEPALIVE_S = 15.0
"""A comment line is sent after this long without news, so proxies keep the stream open."""


def page_html() -> str:
    """The page, as shipped in the package."""
    return resources.files("uavfleet.web").joinpath("live.html").read_text(encoding="utf-8")


def create_app(feed: LiveFeed) -> Any:
    """The Starlette application serving ``feed``."""
    require("starlette", "web")
    from starlette.applications import Starlette
    from starlette.requests import Request
    from starlette.responses import HTMLResponse, JSONResponse, PlainTextResponse, StreamingResponse
    from starlette.routing import Route

    html = page_html()

    async def index(_: Request) -> HTMLResponse:
        return HTMLResponse(html, headers={"Cache-Control": "no-store"})

    async def state(_: Request) -> JSONResponse:
        msg, _cursor = feed.full()
        return JSONResponse(msg)

    async def health(_: Request) -> PlainTextResponse:
        return PlainTextResponse("ok")

    async def stream(request: Request) -> StreamingResponse:
        async def gen() -> AsyncIterator[str]:
            msg, cursor = feed.full()
            yield f"data: {json.dumps(msg, separators=(',', ':'))}\n\n"
            quiet = 0.0
            while not await request.is_disconnected():
                await asyncio.sleep(1.0 / PUSH_HZ)
                delta, cursor = feed.delta(cursor)
                if delta is None:
                    quiet += 1.0 / PUSH_HZ
                    if quiet >= KEEPALIVE_S:
                        quiet = 0.0
                        yield ": keep-alive\n\n"
                    continue
                quiet = 0.0
                yield f"data: {json.dumps(delta, separators=(',', ':'))}\n\n"

        return StreamingResponse(
            gen(),
            media_type="text/event-stream",
            headers={"Cache-Control": "no-store", "X-Accel-Buffering": "no"},
        )

    return Starlette(
        routes=[
            Route("/", index),
            Route("/state", state),
            Route("/events", stream),
            Route("/healthz", health),
        ]
    )


def parse_bind(text: str) -> tuple[str, int]:
    """``HOST:PORT`` (or ``PORT`` alone, on 127.0.0.1) for ``--web``; port 0 picks a free one."""
    host, sep, port_s = text.rpartition(":")
    if not sep:
        host, port_s = "127.0.0.1", text
    host = host.strip("[]") or "127.0.0.1"
    try:
        port = int(port_s)
    except ValueError:
        raise InputError(f"--web: expected HOST:PORT, got {text!r}") from None
    if not 0 <= port <= 65535:
        raise InputError(f"--web: port {port} is outside 0..65535")
    return host, port


class LiveServer:
    """uvicorn serving :func:`create_app` in a daemon thread: ``LiveServer(feed, host,
    port).start()`` returns once it listens (port 0: a free one, then in :attr:`port`);
    :meth:`stop` ends it."""

    def __init__(self, feed: LiveFeed, host: str = "127.0.0.1", port: int = 8080) -> None:
        uvicorn: Any = require("uvicorn", "web")
        self.feed = feed
        config = uvicorn.Config(
            create_app(feed), host=host, port=port, log_level="warning", lifespan="off"
        )
        self._server = uvicorn.Server(config)
        self._thread = threading.Thread(target=self._server.run, name="uavfleet-web", daemon=True)
        self.host = host
        self.port = port

    def start(self, timeout_s: float = 30.0) -> LiveServer:
        """Start serving; returns once the socket listens (InputError if it cannot bind)."""
        self._thread.start()
        deadline = threading.Event()
        waited = 0.0
        while not self._server.started:
            if not self._thread.is_alive():
                raise InputError(f"--web: cannot serve on {self.host}:{self.port}")
            deadline.wait(0.02)
            waited += 0.02
            if waited > timeout_s:
                raise InputError(f"--web: the server did not start within {timeout_s:g} s")
        servers = getattr(self._server, "servers", None) or []
        for srv in servers:
            for sock in srv.sockets:
                self.port = int(sock.getsockname()[1])
                break
        return self

    @property
    def url(self) -> str:
        host = f"[{self.host}]" if ":" in self.host else self.host
        return f"http://{host}:{self.port}/"

    def stop(self) -> None:
        self._server.should_exit = True
        self._thread.join(timeout=10.0)
