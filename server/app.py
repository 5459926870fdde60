"""The FastAPI application factory."""

from __future__ import annotations

from fastapi import FastAPI
from pydantic import BaseModel

from server.settings import Settings


class Health(BaseModel):
    status: str
    version: str


def create_app(settings: Settings | None = None) -> FastAPI:
    """Build the roomgraph service."""
    settings = settings or Settings.from_env()
    app = FastAPI(title="roomgraph", version="0.1.0")
    app.state.settings = settings

    @app.get("/health", tags=["service"])
    def health() -> Health:
        """Liveness: the service answers."""
        return Health(status="ok", version="0.1.0")

    return app
