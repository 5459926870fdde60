"""``GET /health``."""

from __future__ import annotations

from fastapi import APIRouter

from server import __version__
from server.deps import SessionsDep
from server.routing import FastJSONRoute
from server.schemas import Health

router = APIRouter(route_class=FastJSONRoute, tags=["service"])


@router.get("/health", summary="Liveness")
async def health(sessions: SessionsDep) -> Health:
    """The service answers; with its version and the number of live sessions."""
    return Health(status="ok", version=__version__, sessions=len(sessions.sessions))
