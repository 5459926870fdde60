"""Where the viewer's data comes from: the service's sessions, behind a small protocol.

The viewer never runs a simulation of its own. It watches a session's ordered event stream —
the one the SSE route serves — and sends commands (new session, step, run, pause, reset, save
a plan) back to the service. :class:`EventSource` is all it needs; :class:`ServiceSource`
provides it over the service's :class:`~server.sessions.SessionManager` and
:class:`~server.plans.PlanService`, in process.

Every coroutine here runs on the service's event loop.
"""

from __future__ import annotations

import asyncio
from collections.abc import AsyncGenerator, AsyncIterator, Mapping, Sequence
from dataclasses import dataclass
from typing import Any, Literal, Protocol, cast

import pydantic

from core.floorplan import FloorPlan
from core.scenario import Scenario
from server.errors import ApiError
from server.maps import MapLibrary, resolve_world
from server.plans import PlanService
from server.schemas import ErrorItem, FloorPlanIn
from server.sessions import Session, SessionManager, StreamItem, stream_id

MessageKind = Literal["event", "snapshot", "reset"]


@dataclass(frozen=True)
class Message:
    """One item of a session's stream.

    ``kind`` is ``"event"`` (``data`` is the event, ``{"seq", "kind", "data"}``),
    ``"snapshot"`` (the whole session state: the watcher started late or fell behind) or
    ``"reset"`` (the session started over; ``data`` is its new state).
    """

    kind: MessageKind
    data: dict[str, Any]


@dataclass(frozen=True)
class PlanChoice:
    """A world the user can pick: its id, name, whether it is built in (read-only) and
    whether it is a floor plan (editable) or an occupancy map (not)."""

    id: str
    name: str
    builtin: bool
    kind: Literal["plan", "map"] = "plan"

    @property
    def label(self) -> str:
        return f"{self.name} ({self.id})"


class Rejected(Exception):
    """The service refused a command; ``problems`` lists every reason, one sentence each."""

    def __init__(self, summary: str, problems: Sequence[str] = ()) -> None:
        super().__init__(summary)
        self.summary = summary
        self.problems = list(problems) or [summary]


class EventSource(Protocol):
    """What the viewer needs of the service."""

    def plans(self) -> list[PlanChoice]:
        """Every world to explore: the plans, then the occupancy maps."""
        ...

    def plan(self, plan_id: str) -> FloorPlan:
        """A floor plan (to edit). Raises :class:`Rejected`."""
        ...

    def session_ids(self) -> list[str]:
        """Live sessions, oldest first."""
        ...

    def session_world(self, session_id: str) -> Scenario:
        """The world a session explores."""
        ...

    async def save_plan(self, data: Mapping[str, Any], plan_id: str | None = None) -> str:
        """Store a plan (new, or replacing ``plan_id``); its id. Raises :class:`Rejected`."""
        ...

    async def create_session(
        self, plan: str | Mapping[str, Any], options: Mapping[str, Any]
    ) -> str:
        """A new paused session of a plan or map id, or of an inline plan; its id."""
        ...

    async def step(self, session_id: str, events: int | None, until: str | None) -> int:
        """Advance a paused session; how many events it produced."""
        ...

    async def run(self, session_id: str, rate: float | None) -> None: ...

    async def pause(self, session_id: str) -> None: ...

    async def reset(self, session_id: str) -> None: ...

    async def status(self, session_id: str) -> str:
        """``paused``, ``running``, ``done`` or ``failed``."""
        ...

    async def state(self, session_id: str) -> dict[str, Any]:
        """The session's state: its description plus ``snapshot`` (the explorer's)."""
        ...

    async def map(self, session_id: str) -> dict[str, Any]:
        """The map so far (SPEC §5)."""
        ...

    def subscribe(self, session_id: str) -> AsyncIterator[Message]:
        """The session's stream from its first event (or a snapshot if that is gone)."""
        ...


def _problems(items: object) -> list[str]:
    if isinstance(items, list):
        out = []
        for item in items:
            if isinstance(item, ErrorItem):
                out.append(item.msg)
            elif isinstance(item, Mapping):
                loc = ".".join(str(p) for p in item.get("loc", ()) if p != "body")
                out.append(f"{loc}: {item.get('msg')}" if loc else str(item.get("msg")))
        return out
    return []


def _rejected(exc: ApiError) -> Rejected:
    return Rejected(exc.message, _problems(exc.items))


class ServiceSource:
    """:class:`EventSource` over the service's session manager and plan service."""

    def __init__(
        self, sessions: SessionManager, plans: PlanService, maps: MapLibrary | None = None
    ) -> None:
        self.sessions = sessions
        self.plan_service = plans
        self.maps = maps or MapLibrary(None)

    # ---- plans --------------------------------------------------------------------------------

    def plans(self) -> list[PlanChoice]:
        out = [PlanChoice(s.id, s.name, s.builtin) for s in self.plan_service.summaries()]
        out += [PlanChoice(m.id, m.name, True, "map") for m in self.maps.summaries()]
        return out

    def plan(self, plan_id: str) -> FloorPlan:
        try:
            return self.plan_service.resolve(plan_id)
        except ApiError as exc:
            raise _rejected(exc) from None

    def _body(self, data: Mapping[str, Any]) -> FloorPlanIn:
        try:
            return FloorPlanIn.model_validate(dict(data))
        except pydantic.ValidationError as exc:
            problems = []
            for err in exc.errors():
                loc = ".".join(str(p) for p in err["loc"])
                problems.append(f"{loc}: {err['msg']}" if loc else err["msg"])
            raise Rejected("invalid floor plan", problems) from None

    async def save_plan(self, data: Mapping[str, Any], plan_id: str | None = None) -> str:
        body = self._body(data)
        try:
            if plan_id is None:
                saved = await asyncio.to_thread(self.plan_service.create, body)
            else:
                saved = await asyncio.to_thread(self.plan_service.replace, plan_id, body)
        except ApiError as exc:
            raise _rejected(exc) from None
        return saved.id

    # ---- sessions -----------------------------------------------------------------------------

    def session_ids(self) -> list[str]:
        return list(self.sessions.sessions)

    def session_world(self, session_id: str) -> Scenario:
        return self._session(session_id).scenario

    def _session(self, session_id: str) -> Session:
        try:
            return self.sessions.get(session_id)
        except ApiError as exc:
            raise _rejected(exc) from None

    async def create_session(
        self, plan: str | Mapping[str, Any], options: Mapping[str, Any]
    ) -> str:
        try:
            wanted = plan if isinstance(plan, str) else self._body(plan)
            plan_id, world = await resolve_world(wanted, self.plan_service, self.maps, ["plan"])
            session = await self.sessions.create(plan_id, world, dict(options))
        except ApiError as exc:
            raise _rejected(exc) from None
        except ValueError as exc:  # options the explorer refuses
            raise Rejected(str(exc)) from None
        return str(session.id)

    async def step(self, session_id: str, events: int | None, until: str | None) -> int:
        try:
            batch, _ = await self.sessions.step(self._session(session_id), events, until)
        except ApiError as exc:
            raise _rejected(exc) from None
        return len(batch)

    async def run(self, session_id: str, rate: float | None) -> None:
        try:
            await self.sessions.run(self._session(session_id), rate)
        except ApiError as exc:
            raise _rejected(exc) from None

    async def pause(self, session_id: str) -> None:
        await self.sessions.pause(self._session(session_id))

    async def reset(self, session_id: str) -> None:
        try:
            await self.sessions.reset(self._session(session_id))
        except ApiError as exc:
            raise _rejected(exc) from None

    async def status(self, session_id: str) -> str:
        return str(self._session(session_id).status)

    async def state(self, session_id: str) -> dict[str, Any]:
        return await self.sessions.state(self._session(session_id))

    async def map(self, session_id: str) -> dict[str, Any]:
        return await self.sessions.map(self._session(session_id))

    async def subscribe(self, session_id: str) -> AsyncIterator[Message]:
        """The session's stream, without gaps while the history lasts.

        The session manager resynchronises a subscriber that falls a full queue behind (one
        large step does that) with a snapshot, which has no echoes. Here such a snapshot is
        not passed on: the stream is reopened after the last event seen, and the manager
        replays the rest from the session's history. Only when the history no longer has
        them does a snapshot come through.
        """
        session = self._session(session_id)
        last: str | None = None
        accept_snapshot = False  # right after reopening: a snapshot means the history is gone
        while True:
            behind: StreamItem | None = None
            stream = cast(AsyncGenerator[StreamItem | None], self.sessions.stream(session, last))
            try:
                async for item in stream:
                    if item is None:  # keep-alive
                        continue
                    if item.event == "snapshot" and not accept_snapshot:
                        behind = item
                        break
                    accept_snapshot = False
                    last = item.id
                    if item.event in ("snapshot", "reset"):
                        kind: MessageKind = "reset" if item.event == "reset" else "snapshot"
                        yield Message(kind, item.data)
                    else:
                        yield Message("event", item.data)
            finally:
                await stream.aclose()
            if behind is None:
                return
            if last is None:  # nothing seen yet: from the first event of this run
                last = stream_id(int(behind.data.get("generation", 0)), -1)
            accept_snapshot = True
