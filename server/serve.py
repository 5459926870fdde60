"""``roomgraph serve``: the service (and, through lifespan hooks, the viewer) in one process.

One uvicorn worker (sessions live in memory; the viewer binds its own port once). On Ctrl-C or
SIGTERM the open event streams are ended first, so shutdown does not wait for clients that
never hang up; ``timeout_graceful_shutdown`` bounds whatever else is still open.
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
import socket
from collections.abc import Sequence
from types import FrameType
from typing import Any

import uvicorn
from fastapi import FastAPI

from server.app import LifespanHook, create_app
from server.sessions import SessionManager
from server.settings import Settings

log = logging.getLogger(__name__)

#: Seconds uvicorn waits for open connections after a shutdown signal.
GRACEFUL_SHUTDOWN_SECONDS = 3


class Server(uvicorn.Server):
    """uvicorn's server, ending the app's event streams as soon as it is asked to stop."""

    def __init__(self, config: uvicorn.Config) -> None:
        super().__init__(config)
        self._loop: asyncio.AbstractEventLoop | None = None

    async def serve(self, sockets: list[socket.socket] | None = None) -> None:
        self._loop = asyncio.get_running_loop()
        await super().serve(sockets)

    def handle_exit(self, sig: int, frame: FrameType | None) -> None:
        super().handle_exit(sig, frame)
        app = self.config.app
        if self._loop is not None and isinstance(app, FastAPI):
            sessions = getattr(app.state, "sessions", None)
            if isinstance(sessions, SessionManager):
                self._loop.call_soon_threadsafe(sessions.end_streams)


def config(app: FastAPI, settings: Settings, **options: Any) -> uvicorn.Config:
    """The uvicorn configuration of the service; ``options`` go to :class:`uvicorn.Config`.

    uvicorn picks uvloop and httptools when they are installed ("auto").
    """
    values: dict[str, Any] = {
        "host": settings.host,
        "port": settings.port,
        "workers": 1,
        "lifespan": "on",
        "timeout_graceful_shutdown": GRACEFUL_SHUTDOWN_SECONDS,
        **options,
    }
    return uvicorn.Config(app, **values)


def serve(settings: Settings, hooks: Sequence[LifespanHook] = ()) -> int:
    """Run the service until interrupted; returns the exit status.

    ``hooks`` are handed to :func:`server.app.create_app` (the viewer attaches that way).
    """
    app = create_app(settings, hooks=hooks)
    server = Server(config(app, settings))
    with contextlib.suppress(KeyboardInterrupt):  # uvicorn re-raises Ctrl-C after shutting down
        server.run()
    return 0 if server.started else 1
