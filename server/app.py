"""The FastAPI application factory.

``create_app(settings)`` builds the service: plans, sessions, the fit and health routers, the
error handlers and the body-size limit. Its lifespan opens the plan database, loads the
built-in plans, compiles the fitter (in a thread) and starts the session reaper; on the way
out it stops every session and stream and closes the database.

Extending the lifespan (the viewer)
-----------------------------------
``hooks`` are run inside the lifespan, after the services are up and before the first request,
and closed, in reverse order, before the services go down. Each is a function of the app that
returns an async context manager::

    @contextlib.asynccontextmanager
    async def viewer(app: FastAPI) -> AsyncIterator[None]:
        sessions: SessionManager = app.state.sessions  # also app.state.plans, .settings
        ...start...
        yield
        ...stop...

    app = create_app(settings, hooks=[viewer])

From inside a hook, ``app.state.sessions`` gives the sessions (``SessionManager.stream`` is
the same ordered event stream the SSE route serves) and ``asyncio.get_running_loop()`` the
service's loop, to which other threads post with ``asyncio.run_coroutine_threadsafe``.
"""

from __future__ import annotations

import asyncio
import contextlib
from collections.abc import AsyncIterator, Callable, Sequence
from contextlib import AbstractAsyncContextManager

from fastapi import FastAPI
from fastapi.routing import APIRoute

from server import __version__, errors
from server.fitting import Fitter
from server.maps import MapLibrary
from server.middleware import BodyLimit
from server.plans import PlanService
from server.routers import fit, health, maps, plans, sessions
from server.schemas import ErrorOut
from server.sessions import ExplorerFactory, SessionManager, core_explorer
from server.settings import Settings
from server.store import PlanStore

LifespanHook = Callable[[FastAPI], AbstractAsyncContextManager[None]]

#: Answers any route can give: a body that is not UTF-8 (400), too large (413) or invalid (422).
COMMON_RESPONSES: dict[int | str, dict[str, object]] = {
    400: {"model": ErrorOut, "description": "The body cannot be read"},
    413: {"model": ErrorOut, "description": "The body or a list in it is too large"},
    422: {"model": ErrorOut, "description": "Invalid input; every problem with its location"},
}


def _operation_id(route: APIRoute) -> str:
    """Stable operation ids: the endpoint function's name (``create_plan``, ``step_session``)."""
    return route.name


def create_app(
    settings: Settings | None = None,
    *,
    hooks: Sequence[LifespanHook] = (),
    explorer_factory: ExplorerFactory | None = None,
) -> FastAPI:
    """Build the roomgraph service.

    Parameters
    ----------
    settings : Settings, optional
        Default: :meth:`Settings.from_env`.
    hooks : sequence of LifespanHook
        Run inside the lifespan once the services are up (see the module notes).
    explorer_factory : ExplorerFactory, optional
        Builds each session's explorer; default :func:`server.sessions.core_explorer`.
    """
    settings = settings or Settings.from_env()
    factory = explorer_factory or core_explorer

    @contextlib.asynccontextmanager
    async def lifespan(app: FastAPI) -> AsyncIterator[None]:
        store = await asyncio.to_thread(PlanStore, settings.db)
        fitter: Fitter | None = None
        manager: SessionManager | None = None
        try:
            app.state.plans = await asyncio.to_thread(PlanService, store, settings)
            app.state.maps = await asyncio.to_thread(MapLibrary, settings.maps)
            fitter = Fitter(settings)
            await fitter.warm_up()
            manager = SessionManager(settings, factory)
            manager.start()
            app.state.fitter = fitter
            app.state.sessions = manager
            async with contextlib.AsyncExitStack() as stack:
                for hook in hooks:
                    await stack.enter_async_context(hook(app))
                yield
        finally:
            if manager is not None:
                await manager.close()
            if fitter is not None:
                fitter.close()
            store.close()

    app = FastAPI(
        title="roomgraph",
        version=__version__,
        summary="Hybrid metric-topological SLAM with sonar: rooms, doors, maps.",
        description="Floor plans (SPEC §2), occupancy-map worlds (SPEC §3), exploration "
        "sessions with their maps (SPEC §5) and event streams, and the exact Hough rectangle "
        "fit (SPEC §4). SI units: m, rad, s.",
        lifespan=lifespan,
        responses=COMMON_RESPONSES,
        generate_unique_id_function=_operation_id,
    )
    app.state.settings = settings
    errors.install(app)
    # Not FastAPI's own max_body_size: it answers a too-long Content-Length in text/plain,
    # without saying what the limit is; this one answers JSON naming the limit.
    app.add_middleware(BodyLimit, max_bytes=settings.max_body_bytes)
    for router in (health.router, fit.router, plans.router, maps.router, sessions.router):
        app.include_router(router)
    return app
