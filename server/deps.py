"""Typed dependencies: the app's services, read from ``app.state`` (set by the lifespan).

They are ``async`` because they never block: a plain ``def`` dependency would cost each
request a trip through the thread pool."""

from __future__ import annotations

from typing import Annotated

from fastapi import Depends, Path, Request

from server.fitting import Fitter
from server.maps import MapLibrary
from server.plans import PlanService
from server.sessions import Session, SessionManager
from server.settings import Settings


async def get_settings(request: Request) -> Settings:
    settings: Settings = request.app.state.settings
    return settings


async def get_plans(request: Request) -> PlanService:
    plans: PlanService = request.app.state.plans
    return plans


async def get_maps(request: Request) -> MapLibrary:
    maps: MapLibrary = request.app.state.maps
    return maps


async def get_sessions(request: Request) -> SessionManager:
    sessions: SessionManager = request.app.state.sessions
    return sessions


async def get_fitter(request: Request) -> Fitter:
    fitter: Fitter = request.app.state.fitter
    return fitter


SettingsDep = Annotated[Settings, Depends(get_settings)]
PlansDep = Annotated[PlanService, Depends(get_plans)]
MapsDep = Annotated[MapLibrary, Depends(get_maps)]
SessionsDep = Annotated[SessionManager, Depends(get_sessions)]
FitterDep = Annotated[Fitter, Depends(get_fitter)]


async def get_session(
    sessions: SessionsDep,
    session_id: Annotated[str, Path(description="a session id from POST /sessions")],
) -> Session:
    return sessions.get(session_id)


SessionDep = Annotated[Session, Depends(get_session)]
