"""``/sessions``: explorations, stepped or run, with their maps and event streams."""

from __future__ import annotations

from collections.abc import AsyncIterable, AsyncIterator
from typing import Annotated, Any, Literal

from fastapi import APIRouter, Header, Query, Response, status
from fastapi.responses import JSONResponse, StreamingResponse
from fastapi.sse import format_sse_event

from core.exports import map_to_geojson
from server import export
from server.convert import event_to_schema
from server.deps import MapsDep, PlansDep, SessionDep, SessionsDep
from server.maps import resolve_world
from server.routing import FastJSONRoute
from server.schemas import (
    ErrorOut,
    MapOut,
    NodeLinkOut,
    RunIn,
    SessionIn,
    SessionOut,
    SessionState,
    StepIn,
    StepOut,
)
from server.sessions import StreamItem

router = APIRouter(
    route_class=FastJSONRoute,
    prefix="/sessions",
    tags=["sessions"],
    responses={404: {"model": ErrorOut, "description": "No such session"}},
)


class EventStream(StreamingResponse):
    """A ``text/event-stream`` response of frames made by :func:`_sse_frames`."""

    media_type = "text/event-stream"


BUSY: dict[int | str, dict[str, Any]] = {
    409: {"model": ErrorOut, "description": "Running, finished or failed"}
}
FULL: dict[int | str, dict[str, Any]] = {
    429: {"model": ErrorOut, "description": "Too many live sessions"}
}
MapFormat = Literal["json", "graphml", "node-link", "svg", "geojson"]


def _json_error(description: str) -> dict[str, Any]:
    """An error answer of a route whose own media type is not JSON (the event stream)."""
    ref = {"$ref": "#/components/schemas/ErrorOut"}
    return {"description": description, "content": {"application/json": {"schema": ref}}}


STREAM_ERRORS: dict[int | str, dict[str, Any]] = {
    400: _json_error("The request cannot be read"),
    404: _json_error("No such session"),
    413: _json_error("The body is too large"),
    422: _json_error("Invalid parameters"),
}


@router.get("", summary="List sessions")
async def list_sessions(sessions: SessionsDep) -> list[SessionOut]:
    return [SessionOut(**s.describe()) for s in sessions.sessions.values()]


@router.post(
    "",
    status_code=status.HTTP_201_CREATED,
    summary="Start a session",
    responses={**FULL, 404: {"model": ErrorOut, "description": "No such plan or map"}},
)
async def create_session(
    body: SessionIn, plans: PlansDep, maps: MapsDep, sessions: SessionsDep, response: Response
) -> SessionState:
    """A new exploration of a plan (by id, or inline) or of an occupancy-map world (by id),
    paused before its first event.

    Answered with its ``id`` and state. The same world, options and seed always give the same
    events and map.
    """
    plan_id, scenario = await resolve_world(body.plan, plans, maps, ["body", "plan"])
    requested = body.model_dump(exclude={"plan"})
    session = await sessions.create(plan_id, scenario, requested)
    response.headers["Location"] = f"/sessions/{session.id}"
    return SessionState(**await sessions.state(session))


@router.get("/{session_id}", summary="Session state")
async def get_session(session: SessionDep, sessions: SessionsDep) -> SessionState:
    """Status, counters, and the explorer's snapshot: phase, true (world), odometry (odom) and
    corrected (map) poses, and the map so far."""
    return SessionState(**await sessions.state(session))


@router.delete("/{session_id}", status_code=status.HTTP_204_NO_CONTENT, summary="End a session")
async def delete_session(session: SessionDep, sessions: SessionsDep) -> None:
    """Stop and forget the session; its open event streams end."""
    await sessions.delete(session)


@router.post("/{session_id}/step", summary="Step", responses=BUSY)
async def step_session(
    session: SessionDep, sessions: SessionsDep, body: StepIn | None = None
) -> StepOut:
    """Advance a paused session by ``events`` (default 1, at most ``max_step_events``) or
    ``until: "space"``: up to and including the first ``phase`` event naming another space
    than the current one, or ``done``. Answered with the events produced."""
    body = body or StepIn()
    events, described = await sessions.step(session, body.events, body.until)
    return StepOut(session=SessionOut(**described), events=[event_to_schema(e) for e in events])


@router.post("/{session_id}/run", summary="Run", responses=BUSY)
async def run_session(
    session: SessionDep, sessions: SessionsDep, body: RunIn | None = None
) -> SessionOut:
    """Run in the background at ``rate`` events/s, or flat out; again to change the rate."""
    body = body or RunIn()
    return SessionOut(**await sessions.run(session, body.rate))


@router.post("/{session_id}/pause", summary="Pause")
async def pause_session(session: SessionDep, sessions: SessionsDep) -> SessionOut:
    return SessionOut(**await sessions.pause(session))


@router.post("/{session_id}/reset", summary="Reset")
async def reset_session(session: SessionDep, sessions: SessionsDep) -> SessionState:
    """Start over with the same plan and options (paused). Open streams get a ``reset``
    message with the new state; event ids then read ``<resets>/<seq>``."""
    return SessionState(**await sessions.reset(session))


@router.get(
    "/{session_id}/map",
    summary="The map",
    response_model=MapOut | NodeLinkOut,
    responses={
        200: {
            "description": "The map (SPEC §5) or the room graph in the format asked for",
            "content": {
                "application/graphml+xml": {"schema": {"type": "string"}},
                "image/svg+xml": {"schema": {"type": "string"}},
                "application/geo+json": {"schema": {"type": "object"}},
            },
        }
    },
)
async def get_map(
    session: SessionDep,
    sessions: SessionsDep,
    format: Annotated[
        MapFormat,
        Query(
            description="json: the map (SPEC §5); graphml or node-link: the room graph "
            "(networkx); svg: a drawing, viewBox in metres, y up; geojson: spaces as "
            "polygons and passages as points, local metres in the map frame"
        ),
    ] = "json",
) -> MapOut | NodeLinkOut | Response:
    data = await sessions.map(session)
    if format == "graphml":
        return Response(export.to_graphml(data), media_type="application/graphml+xml")
    if format == "svg":
        return Response(export.to_svg(data), media_type="image/svg+xml")
    if format == "node-link":
        return JSONResponse(export.to_node_link(data))
    if format == "geojson":
        return JSONResponse(map_to_geojson(data), media_type="application/geo+json")
    return MapOut.model_validate(data)


@router.get(
    "/{session_id}/events",
    response_class=EventStream,
    summary="Event stream (SSE)",
    responses=STREAM_ERRORS,
)
async def session_events(
    session: SessionDep,
    sessions: SessionsDep,
    last_event_id: Annotated[
        str | None,
        Header(description="resume after this id (what the browser sends on reconnection)"),
    ] = None,
    max_events: Annotated[
        int | None,
        Query(ge=1, description="end the stream after this many messages (for tests)"),
    ] = None,
) -> EventStream:
    """Server-Sent Events, in order: ``event`` = the kind (``pose``, ``readings``,
    ``room_fitted``, ``passage_found``, ``pose_corrected``, ``phase``, ``done``), ``id`` = the
    seq (``<resets>/<seq>`` after a reset), ``data`` = the event ``{seq, kind, data}``.

    Also ``snapshot`` (a client starting too far behind, or that fell behind: the whole
    session state, ``id`` = the last event it includes) and ``reset``; keep-alive comments
    when idle. Without ``Last-Event-ID`` the stream starts at the first event.
    """
    # The stream is framed here and returned as a response, not yielded to FastAPI: its own
    # keep-alive task raises an error into the log when a client hangs up mid-stream, and
    # the session stream already says when to send a keep-alive.
    frames = _sse_frames(sessions.stream(session, last_event_id, max_events))
    return EventStream(frames, headers={"Cache-Control": "no-cache", "X-Accel-Buffering": "no"})


async def _sse_frames(items: AsyncIterable[StreamItem | None]) -> AsyncIterator[bytes]:
    async for item in items:
        if item is None:
            yield format_sse_event(comment="keep-alive")
        else:
            yield format_sse_event(data_str=item.text, event=item.event, id=item.id)
