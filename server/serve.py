"""``roomgraph serve``: the service (and, once built, the viewer) in one process."""

from __future__ import annotations

from pathlib import Path

import uvicorn

from server.app import create_app
from server.settings import Settings


def serve(host: str, port: int, viewer_port: int, db: Path | None) -> int:
    """Run uvicorn with one worker until interrupted; returns the exit status."""
    settings = Settings.from_env(host=host, port=port, viewer_port=viewer_port, db=db)
    app = create_app(settings)
    uvicorn.run(app, host=settings.host, port=settings.port, workers=1, timeout_graceful_shutdown=3)
    return 0
