"""Exploration sessions: one explorer each, stepped on request or run in the background.

Ownership
---------
Each :class:`Session` has one ``asyncio.Lock``. Every use of its explorer (a step, a snapshot,
the map) holds it, and the work itself runs in a worker thread (``asyncio.to_thread``), so the
event loop never computes and no two requests touch one explorer at once. A running session is
advanced by one background task that takes the lock for a chunk of events at a time; other
requests interleave between chunks. Sessions are independent: many step or run at once.

The event stream
----------------
Events are published, under the lock, to a bounded history (``history_length``) and to every
subscriber's bounded queue (``subscriber_queue``). A subscriber that falls behind by a full
queue is not waited for: its queue is dropped and it is resynchronised with a ``snapshot``
(the whole state, tagged with the last event it includes), then continues from there. On
``reset`` every subscriber gets a ``reset`` message carrying the new state.

Stream ids are the event ``seq`` (``"17"``); after the n-th reset of a session they read
``"n/17"``, so an id from before a reset is recognised as such. A reconnecting client sends the
last id it saw as ``Last-Event-ID`` and gets everything after it, from the history; a client
with no id starts from the first event; one too far behind, or with an id from another
generation or that cannot be read, first gets a ``snapshot``.

Stepping ``until: "space"``
---------------------------
Advances until the explorer is done with the space it is in: up to and including the first
``phase`` event that names a different space than the one current when the step began (the
robot moved on, e.g. through a passage), or the ``done`` event. The current space is read from
the ``space`` field of the latest ``phase`` event (``None`` before the first). Like any step it
advances at most ``max_step_events`` events.

Expiry
------
A session that is not running, has no stream open and received no request for
``session_idle_seconds`` is removed by a reaper task.
"""

from __future__ import annotations

import asyncio
import collections
import contextlib
import functools
import json
import logging
import math
import secrets
import time
from collections.abc import AsyncIterator, Callable, Mapping
from dataclasses import dataclass, field
from typing import Any, Literal, Protocol

from fastapi.encoders import jsonable_encoder

from core.events import Event
from core.scenario import Scenario
from server.errors import Conflict, NotFound, TooMany, Unprocessable, quoted_id
from server.settings import Settings

log = logging.getLogger(__name__)

#: Seconds of explorer work one chunk of a flat-out run takes at most before it publishes.
CHUNK_SECONDS = 0.02
#: Most events in one chunk of a run.
CHUNK_EVENTS = 512


class ExplorerLike(Protocol):
    """What the service needs of :class:`core.explorer.Explorer`."""

    @property
    def done(self) -> bool: ...

    def step(self) -> Event | None: ...

    def snapshot(self) -> dict[str, Any]: ...

    def map_dict(self) -> dict[str, Any]: ...


#: Builds an explorer for a world and the options a client asked for (``None``: the default);
#: returns it with the options in full. Raises ``ValueError`` for options it refuses.
ExplorerFactory = Callable[[Scenario, Mapping[str, Any]], tuple[ExplorerLike, dict[str, Any]]]


def core_explorer(
    scenario: Scenario, requested: Mapping[str, Any]
) -> tuple[ExplorerLike, dict[str, Any]]:
    """The real explorer, :class:`core.explorer.Explorer` with :class:`ExploreOptions`."""
    import dataclasses

    from core.explorer import ExploreOptions

    known = {f.name for f in dataclasses.fields(ExploreOptions)}
    unknown = sorted(k for k, v in requested.items() if v is not None and k not in known)
    if unknown:
        raise Unprocessable(f"options not supported by the explorer: {', '.join(unknown)}")
    options = ExploreOptions(**{k: v for k, v in requested.items() if v is not None})
    explorer: ExplorerLike = scenario.explorer(options)
    return explorer, options.to_dict()


def stream_id(generation: int, seq: int) -> str:
    """The SSE id of event ``seq`` in a session's ``generation``-th run."""
    return str(seq) if generation == 0 else f"{generation}/{seq}"


def parse_stream_id(text: str | None) -> tuple[int, int] | None:
    """(generation, seq) of an SSE id, or ``None`` if it is not one of ours."""
    if text is None:
        return None
    gen, sep, seq = text.strip().rpartition("/")
    try:
        return (int(gen) if sep else 0), int(seq)
    except ValueError:
        return None


# --------------------------------------------------------------------------------------------
# Streams


@dataclass(eq=False)
class StreamItem:
    """One message of an event stream: ``event`` name, ``id`` and JSON-ready ``data``.

    An event's item is made once, when it is published, and shared by the history and every
    subscriber, so its JSON ``text`` is encoded once however many clients read it.
    """

    event: str
    id: str | None
    data: dict[str, Any]
    seq: int | None = None  #: the event's sequence number (``None``: a snapshot)

    @functools.cached_property
    def text(self) -> str:
        """``data`` as compact JSON (non-finite numbers as ``null``)."""
        return encode_json(self.data)


def encode_json(data: Any) -> str:
    """Compact JSON of JSON-ready ``data``; NaN and infinities become ``null``."""
    try:
        return json.dumps(data, allow_nan=False, separators=(",", ":"))
    except ValueError:
        return json.dumps(_finite(data), allow_nan=False, separators=(",", ":"))
    except TypeError:  # numpy scalars and the like: the slow, general encoder
        return json.dumps(_finite(jsonable_encoder(data)), allow_nan=False, separators=(",", ":"))


def _finite(value: Any) -> Any:
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {k: _finite(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_finite(v) for v in value]
    return value


class _Marker:
    def __init__(self, name: str) -> None:
        self.name = name

    def __repr__(self) -> str:
        return f"<{self.name}>"


_RESYNC = _Marker("resync")  # the queue overflowed: send a snapshot
_RESET = _Marker("reset")  # the session was reset: send its new state
_CLOSED = _Marker("closed")  # the session is gone or the service stops: end the stream

_QueueItem = StreamItem | _Marker


@dataclass(eq=False)
class Subscriber:
    queue: asyncio.Queue[_QueueItem]
    #: A snapshot is owed: events are not queued until the subscriber has taken it.
    behind: bool = False


# --------------------------------------------------------------------------------------------
# Sessions

Status = Literal["paused", "running", "done", "failed"]


@dataclass(eq=False)
class Session:
    """One exploration: its explorer, its event history and its subscribers."""

    id: str
    plan_id: str
    plan_name: str
    scenario: Scenario
    requested: dict[str, Any]
    options: dict[str, Any]
    explorer: ExplorerLike
    history: collections.deque[StreamItem]
    lock: asyncio.Lock = field(default_factory=asyncio.Lock)
    subscribers: set[Subscriber] = field(default_factory=set)
    generation: int = 0
    next_seq: int = 0
    space: Any = None
    rate: float | None = None
    runner: asyncio.Task[None] | None = None
    error: str | None = None
    closed: bool = False
    last_used: float = field(default_factory=time.monotonic)

    @property
    def status(self) -> Status:
        if self.error is not None:
            return "failed"
        if self.runner is not None and not self.runner.done():
            return "running"
        return "done" if self.explorer.done else "paused"

    def touch(self) -> None:
        self.last_used = time.monotonic()

    def describe(self) -> dict[str, Any]:
        """The session without the explorer's state (``SessionOut``)."""
        return {
            "id": self.id,
            "plan": self.plan_id,
            "plan_name": self.plan_name,
            "status": self.status,
            "rate": self.rate,
            "next_seq": self.next_seq,
            "generation": self.generation,
            "options": self.options,
            "error": self.error,
        }

    # Everything below runs with ``lock`` held.

    def _publish(self, events: list[Event]) -> None:
        for event in events:
            if event.kind == "phase" and "space" in event.data:
                self.space = event.data["space"]
        items = [_event_item(self.generation, e) for e in events]
        self.history.extend(items)
        if events:
            self.next_seq = events[-1].seq + 1
        for sub in self.subscribers:
            if sub.behind:
                continue
            for item in items:
                try:
                    sub.queue.put_nowait(item)
                except asyncio.QueueFull:
                    _drain(sub.queue)
                    sub.queue.put_nowait(_RESYNC)
                    sub.behind = True
                    break

    async def _state(self) -> dict[str, Any]:
        snapshot = await _in_thread(self.explorer.snapshot)
        return {**self.describe(), "snapshot": snapshot}

    async def _snapshot_item(self, event: str) -> StreamItem:
        return StreamItem(event, stream_id(self.generation, self.next_seq - 1), await self._state())


async def _in_thread(fn: Callable[..., Any], *args: Any) -> Any:
    """``fn(*args)`` in a worker thread, to the end even if the caller is cancelled.

    A cancellation waits for the thread to finish before it propagates, so a caller holding a
    session's lock keeps it until the explorer is free again (a thread cannot be stopped).
    """
    job = asyncio.ensure_future(asyncio.to_thread(fn, *args))
    try:
        return await asyncio.shield(job)
    except asyncio.CancelledError:
        await asyncio.wait({job})
        if not job.cancelled():
            job.exception()  # retrieved: the caller is gone
        raise


def _event_item(generation: int, event: Event) -> StreamItem:
    return StreamItem(event.kind, stream_id(generation, event.seq), event.to_dict(), event.seq)


def _drain(queue: asyncio.Queue[_QueueItem]) -> None:
    while True:
        try:
            queue.get_nowait()
        except asyncio.QueueEmpty:
            return


def _advance(
    explorer: ExplorerLike,
    limit: int,
    stop: Callable[[Event], bool] | None = None,
    seconds: float | None = None,
) -> list[Event]:
    """Step ``explorer`` up to ``limit`` times, until ``stop(event)`` or ``seconds`` pass."""
    out: list[Event] = []
    deadline = None if seconds is None else time.perf_counter() + seconds
    while len(out) < limit:
        event = explorer.step()
        if event is None:
            break
        out.append(event)
        if stop is not None and stop(event):
            break
        if deadline is not None and time.perf_counter() >= deadline:
            break
    return out


def _leaves_space(start: Any) -> Callable[[Event], bool]:
    """A stop condition: ``done``, or a ``phase`` event naming another space than the
    current one (the first ``phase`` event names it if there is none yet)."""
    current = start

    def stop(event: Event) -> bool:
        nonlocal current
        if event.kind == "done":
            return True
        if event.kind != "phase" or "space" not in event.data:
            return False
        if current is None:
            current = event.data["space"]
            return False
        return bool(event.data["space"] != current)

    return stop


class SessionManager:
    """The live sessions of one app."""

    def __init__(self, settings: Settings, factory: ExplorerFactory) -> None:
        self.settings = settings
        self.factory = factory
        self.sessions: dict[str, Session] = {}
        self._reaper: asyncio.Task[None] | None = None

    # ---- lifecycle ----------------------------------------------------------------------------

    def start(self) -> None:
        """Start the idle reaper (on the running loop)."""
        self._reaper = asyncio.create_task(self._reap_forever(), name="roomgraph-reaper")

    def end_streams(self) -> None:
        """End every open event stream (the service is stopping); sessions stay."""
        for session in self.sessions.values():
            for sub in session.subscribers:
                _drain(sub.queue)
                sub.queue.put_nowait(_CLOSED)

    async def close(self) -> None:
        """Stop every runner and stream, and the reaper."""
        if self._reaper is not None:
            self._reaper.cancel()
            with contextlib.suppress(asyncio.CancelledError):
                await self._reaper
        for session in list(self.sessions.values()):
            await self._discard(session)

    async def _reap_forever(self) -> None:
        period = min(60.0, max(0.05, self.settings.session_idle_seconds / 4))
        while True:
            await asyncio.sleep(period)
            await self.reap()

    async def reap(self) -> int:
        """Remove the sessions idle for ``session_idle_seconds``; how many were."""
        now = time.monotonic()
        idle = [
            s
            for s in self.sessions.values()
            if s.status != "running"
            and not s.subscribers
            and now - s.last_used > self.settings.session_idle_seconds
        ]
        for session in idle:
            log.info("session %s expired after %.0f s idle", session.id, now - session.last_used)
            await self._discard(session)
        return len(idle)

    # ---- sessions -----------------------------------------------------------------------------

    def get(self, session_id: str) -> Session:
        session = self.sessions.get(session_id)
        if session is None:
            raise NotFound(
                f"no session {quoted_id(session_id)}; it was deleted, expired or never made"
            )
        session.touch()
        return session

    async def create(
        self, plan_id: str, scenario: Scenario, requested: Mapping[str, Any]
    ) -> Session:
        limit = self.settings.max_sessions
        if len(self.sessions) >= limit:
            await self.reap()
        if len(self.sessions) >= limit:
            raise TooMany(
                f"{limit} sessions are live, the limit (ROOMGRAPH_MAX_SESSIONS); delete one "
                "or wait for idle ones to expire"
            )
        explorer, options = await _in_thread(self.factory, scenario, requested)
        session = Session(
            id=f"s-{secrets.token_hex(6)}",
            plan_id=plan_id,
            plan_name=scenario.name,
            scenario=scenario,
            requested=dict(requested),
            options=options,
            explorer=explorer,
            history=collections.deque(maxlen=self.settings.history_length),
        )
        if len(self.sessions) >= limit:  # others were made while this one was built
            raise TooMany(f"{limit} sessions are live, the limit (ROOMGRAPH_MAX_SESSIONS)")
        self.sessions[session.id] = session
        return session

    async def delete(self, session: Session) -> None:
        await self._discard(session)

    async def _discard(self, session: Session) -> None:
        self.sessions.pop(session.id, None)
        session.closed = True
        await self._stop_runner(session)
        for sub in session.subscribers:
            _drain(sub.queue)
            sub.queue.put_nowait(_CLOSED)

    async def state(self, session: Session) -> dict[str, Any]:
        async with session.lock:
            return await session._state()

    async def map(self, session: Session) -> dict[str, Any]:
        async with session.lock:
            data: dict[str, Any] = await _in_thread(session.explorer.map_dict)
            return data

    # ---- stepping -----------------------------------------------------------------------------

    def _check_steppable(self, session: Session) -> None:
        if session.closed:
            raise NotFound(f"session {session.id!r} was deleted")
        if session.error is not None:
            raise Conflict(f"session {session.id!r} failed ({session.error}); reset it")

    async def step(
        self, session: Session, events: int | None, until: str | None
    ) -> tuple[list[Event], dict[str, Any]]:
        """Advance a paused session; the events produced and the session's description.

        Raises
        ------
        Conflict
            The session is running (pause it first), finished (reset it) or failed.
        Unprocessable
            More events than ``max_step_events``.
        """
        limit = self.settings.max_step_events
        if events is not None and events > limit:
            raise Unprocessable(
                f"events: {events} is more than the {limit} one step may advance "
                "(ROOMGRAPH_MAX_STEP_EVENTS)"
            )
        self._check_steppable(session)
        if session.status == "running":
            raise Conflict(f"session {session.id!r} is running; pause it before stepping")
        async with session.lock:
            self._check_steppable(session)
            if session.explorer.done:
                raise Conflict(f"session {session.id!r} has finished exploring; reset it to rerun")
            stop = _leaves_space(session.space) if until == "space" else None
            count = limit if until == "space" else (events or 1)
            batch = await self._advance(session, count, stop)
            return batch, session.describe()

    async def _advance(
        self,
        session: Session,
        count: int,
        stop: Callable[[Event], bool] | None = None,
        seconds: float | None = None,
    ) -> list[Event]:
        """Step the explorer in a thread and publish what it made; the lock is held.

        The events are published even if the caller is cancelled meanwhile (the explorer has
        moved on: its stream must not have a gap). An exception from the explorer marks the
        session failed, then propagates.
        """
        job = asyncio.ensure_future(
            asyncio.to_thread(_advance, session.explorer, count, stop, seconds)
        )
        try:
            batch: list[Event] = await asyncio.shield(job)
        except asyncio.CancelledError:
            await asyncio.wait({job})
            if not job.cancelled() and job.exception() is None:
                session._publish(job.result())
            raise
        except Exception as exc:
            session.error = f"{type(exc).__name__}: {exc}"
            log.exception("session %s failed", session.id)
            raise
        session._publish(batch)
        return batch

    async def run(self, session: Session, rate: float | None) -> dict[str, Any]:
        """Run in the background at ``rate`` events/s (``None``: flat out)."""
        self._check_steppable(session)
        if rate is not None and rate > self.settings.max_run_rate:
            raise Unprocessable(
                f"rate: {rate:g} events/s is above the limit of {self.settings.max_run_rate:g} "
                "(ROOMGRAPH_MAX_RUN_RATE); leave it out to run flat out"
            )
        if session.explorer.done:
            raise Conflict(f"session {session.id!r} has finished exploring; reset it to rerun")
        session.rate = rate
        if session.status != "running":
            session.runner = asyncio.create_task(
                self._run_loop(session), name=f"roomgraph-run-{session.id}"
            )
        return session.describe()

    async def pause(self, session: Session) -> dict[str, Any]:
        await self._stop_runner(session)
        return session.describe()

    async def _stop_runner(self, session: Session) -> None:
        runner, session.runner = session.runner, None
        if runner is not None and not runner.done():
            runner.cancel()
            with contextlib.suppress(asyncio.CancelledError):
                await runner

    async def _run_loop(self, session: Session) -> None:
        started = time.perf_counter()
        stepped = 0
        rate = session.rate
        while not session.explorer.done and not session.closed:
            if session.rate != rate:  # changed by another run request: restart the clock
                rate, started, stepped = session.rate, time.perf_counter(), 0
            if rate is None:
                count, seconds = CHUNK_EVENTS, CHUNK_SECONDS
            else:
                due = int((time.perf_counter() - started) * rate) - stepped
                if due < 1:
                    await asyncio.sleep((stepped + 1) / rate - (time.perf_counter() - started))
                    continue
                count, seconds = min(due, CHUNK_EVENTS), CHUNK_SECONDS
            async with session.lock:
                try:
                    batch = await self._advance(session, count, None, seconds)
                except Exception:  # recorded in session.error
                    return
            session.touch()
            stepped += len(batch)
            if not batch:
                break
            await asyncio.sleep(0)

    async def reset(self, session: Session) -> dict[str, Any]:
        """Start the exploration over (same plan and options), as generation + 1."""
        if session.closed:
            raise NotFound(f"session {session.id!r} was deleted")
        await self._stop_runner(session)
        async with session.lock:
            explorer, options = await _in_thread(self.factory, session.scenario, session.requested)
            session.explorer, session.options = explorer, options
            session.generation += 1
            session.next_seq = 0
            session.space = None
            session.rate = None
            session.error = None
            session.history.clear()
            for sub in session.subscribers:
                _drain(sub.queue)
                sub.queue.put_nowait(_RESET)
                sub.behind = True
            return await session._state()

    # ---- streaming ----------------------------------------------------------------------------

    async def stream(
        self, session: Session, last_event_id: str | None, limit: int | None = None
    ) -> AsyncIterator[StreamItem | None]:
        """The session's events from after ``last_event_id``; ``None`` is a keep-alive.

        Ends after ``limit`` messages (events and snapshots), when the session is deleted, or
        when the service stops.
        """
        sub = Subscriber(asyncio.Queue(maxsize=self.settings.subscriber_queue))
        sent = 0
        async with session.lock:
            first = self._replay(session, last_event_id)
            session.subscribers.add(sub)
            pending = [await session._snapshot_item("snapshot")] if first is None else first
        try:
            if session.closed:
                return
            while True:
                for item in pending:
                    if limit is not None and sent >= limit:
                        return
                    yield item
                    sent += 1
                    session.touch()
                pending = []
                if limit is not None and sent >= limit:
                    return
                try:
                    queued = await asyncio.wait_for(
                        sub.queue.get(), self.settings.sse_keepalive_seconds
                    )
                except TimeoutError:
                    yield None
                    continue
                if queued is _CLOSED:
                    return
                if isinstance(queued, _Marker):
                    async with session.lock:
                        _drain(sub.queue)  # older than the snapshot about to be taken
                        sub.behind = False
                        name = "reset" if queued is _RESET else "snapshot"
                        pending = [await session._snapshot_item(name)]
                else:
                    pending = [queued]
        finally:
            session.subscribers.discard(sub)

    def _replay(self, session: Session, last_event_id: str | None) -> list[StreamItem] | None:
        """The events after ``last_event_id`` still in the history; ``None``: a snapshot."""
        if last_event_id is None:
            after = -1
        else:
            parsed = parse_stream_id(last_event_id)
            if parsed is None or parsed[0] != session.generation:
                return None
            after = parsed[1]
        if after >= session.next_seq:
            return None
        oldest = session.history[0].seq if session.history else session.next_seq
        if oldest is None or after + 1 < oldest:
            return None
        return [item for item in session.history if item.seq is not None and item.seq > after]
