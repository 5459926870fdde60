"""``GET /sessions/{id}/events``: order, ids, resumption, snapshots, slow clients, keep-alives."""

from __future__ import annotations

import asyncio
import contextlib
import threading
import time
from collections.abc import Callable
from contextlib import AbstractContextManager
from typing import Any

import pytest
from fastapi.testclient import TestClient

from core.floorplan import builtin_plans
from core.scenario import Scenario
from server.sessions import (
    ExplorerFactory,
    SessionManager,
    parse_stream_id,
    stream_id,
)
from server.settings import Settings

Serve = Callable[..., AbstractContextManager[TestClient]]
ReadEvents = Callable[..., list[Any]]


def new_session(client: TestClient, **body: Any) -> str:
    response = client.post("/sessions", json={"plan": "paper_floor", **body})
    assert response.status_code == 201, response.text
    session_id: str = response.json()["id"]
    return session_id


def wait_for(predicate: Callable[[], bool], seconds: float = 10.0) -> None:
    deadline = time.monotonic() + seconds
    while not predicate():
        assert time.monotonic() < deadline, "timed out"
        time.sleep(0.01)


def step(client: TestClient, sid: str, n: int) -> list[dict[str, Any]]:
    events: list[dict[str, Any]] = client.post(f"/sessions/{sid}/step", json={"events": n}).json()[
        "events"
    ]
    return events


def test_every_event_in_order(client: TestClient, sse: ReadEvents) -> None:
    sid = new_session(client)
    stepped = step(client, sid, 20)
    messages = sse(client, sid, 20)
    assert [m.id for m in messages] == [str(e["seq"]) for e in stepped]
    assert [m.event for m in messages] == [e["kind"] for e in stepped]
    assert [m.data for m in messages] == stepped


def test_live_events_reach_an_open_stream(client: TestClient, sse: ReadEvents) -> None:
    sid = new_session(client, max_events=300)
    client.post(f"/sessions/{sid}/run", json={"rate": 2000})
    messages = sse(client, sid, 300)
    assert [int(m.id) for m in messages] == list(range(300))
    assert messages[-1].event == "done"


def test_resume_with_last_event_id(client: TestClient, sse: ReadEvents) -> None:
    sid = new_session(client)
    stepped = step(client, sid, 30)
    first = sse(client, sid, 10)
    assert first[-1].id == "9"
    rest = sse(client, sid, 20, headers={"Last-Event-ID": first[-1].id})
    assert [m.data["seq"] for m in rest] == list(range(10, 30))
    assert [m.data for m in first + rest] == stepped


def test_a_client_behind_the_history_gets_a_snapshot_first(
    settings_for: Callable[..., Settings], serve_app: Serve, sse: ReadEvents
) -> None:
    with serve_app(settings_for(history_length=5)) as client:
        sid = new_session(client)
        step(client, sid, 12)
        (snap,) = sse(client, sid, 1, headers={"Last-Event-ID": "2"})
        assert snap.event == "snapshot"
        assert snap.id == "11"
        assert snap.data["id"] == sid and snap.data["next_seq"] == 12
        assert snap.data["snapshot"]["seq"] == 12
        step(client, sid, 2)
        resumed = sse(client, sid, 2, headers={"Last-Event-ID": snap.id})
        assert [m.id for m in resumed] == ["12", "13"]
        # From the start (no Last-Event-ID) when the history no longer reaches seq 0.
        assert sse(client, sid, 1)[0].event == "snapshot"
        # Still inside the history: no snapshot.
        assert [m.id for m in sse(client, sid, 2, headers={"Last-Event-ID": "10"})] == [
            "11",
            "12",
        ]


@pytest.mark.parametrize("bad", ["yesterday", "99", "3/4", ""])
def test_unknown_ids_get_a_snapshot(client: TestClient, sse: ReadEvents, bad: str) -> None:
    sid = new_session(client)
    step(client, sid, 5)
    first = sse(client, sid, 1, headers={"Last-Event-ID": bad})[0]
    assert first.event == "snapshot" and first.id == "4"


def test_reset_is_streamed_and_ids_change_generation(client: TestClient, sse: ReadEvents) -> None:
    sid = new_session(client, seed=4)
    step(client, sid, 3)
    session = client.app.state.sessions.sessions[sid]  # type: ignore[attr-defined]
    got: list[Any] = []
    reader = threading.Thread(target=lambda: got.extend(sse(client, sid, 6)))
    reader.start()
    wait_for(lambda: bool(session.subscribers))
    assert client.post(f"/sessions/{sid}/reset").status_code == 200
    again = step(client, sid, 2)
    reader.join(10)
    assert [(m.event, m.id) for m in got] == [
        ("phase", "0"),
        ("pose", "1"),
        ("pose", "2"),
        ("reset", "1/-1"),
        ("phase", "1/0"),
        ("pose", "1/1"),
    ]
    assert got[3].data["generation"] == 1 and got[3].data["next_seq"] == 0
    assert [m.data for m in got[4:]] == again
    # An id from before the reset is from another generation: a snapshot first.
    stale = sse(client, sid, 1, headers={"Last-Event-ID": "2"})[0]
    assert (stale.event, stale.id) == ("snapshot", "1/1")
    assert [m.id for m in sse(client, sid, 2)] == ["1/0", "1/1"]


def test_keep_alives_while_idle(settings_for: Callable[..., Settings], serve_app: Serve) -> None:
    with serve_app(settings_for(sse_keepalive_seconds=0.05)) as client:
        sid = new_session(client)
        comments: list[str] = []
        with client.stream("GET", f"/sessions/{sid}/events") as response:
            for line in response.iter_lines():
                if line.startswith(":"):
                    comments.append(line)
                if len(comments) == 2:
                    break
        assert comments == [": keep-alive", ": keep-alive"]


def test_unknown_session_is_404_before_streaming(client: TestClient) -> None:
    response = client.get("/sessions/s-none/events")
    assert response.status_code == 404
    assert response.headers["content-type"].startswith("application/json")


def test_deleting_a_session_ends_its_streams(client: TestClient) -> None:
    sid = new_session(client)
    step(client, sid, 2)
    with client.stream("GET", f"/sessions/{sid}/events") as response:
        lines = response.iter_lines()
        assert next(lines) == "event: phase"
        assert client.delete(f"/sessions/{sid}").status_code == 204
        rest = list(lines)  # ends: the server closed the stream
    assert "id: 1" in rest


def test_stream_ids_round_trip() -> None:
    for gen, seq in ((0, 0), (0, 17), (3, 5), (2, -1)):
        assert parse_stream_id(stream_id(gen, seq)) == (gen, seq)
    assert stream_id(0, 17) == "17"
    assert parse_stream_id("x") is None and parse_stream_id(None) is None


# --------------------------------------------------------------------------------------------
# The session layer directly: slow subscribers never stall the simulation, nor leak.


def test_a_slow_subscriber_is_resynchronised_not_waited_for(
    settings_for: Callable[..., Settings], fake: ExplorerFactory
) -> None:
    async def scenario() -> None:
        manager = SessionManager(settings_for(subscriber_queue=4), fake)
        plan = Scenario.from_plan(builtin_plans()["paper_floor"])
        session = await manager.create("paper_floor", plan, {"max_events": 3000})
        await manager.step(session, 1, None)
        stream = manager.stream(session, None)
        first = await anext(stream)
        assert first is not None and first.id == "0"
        # The subscriber stops reading; stepping goes on regardless.
        await manager.step(session, 10, None)
        await manager.step(session, 3, None)
        snapshot = await anext(stream)
        assert snapshot is not None and snapshot.event == "snapshot"
        assert snapshot.id == "13" and snapshot.data["next_seq"] == 14
        await manager.step(session, 4, None)
        ids = [item.id for item in [await anext(stream) for _ in range(4)] if item]
        assert ids == ["14", "15", "16", "17"]  # no gap after the snapshot

        # Flat out with a subscriber that never reads: the run is not slowed down.
        started = time.perf_counter()
        await manager.run(session, None)
        while session.status == "running":
            await asyncio.sleep(0.005)
        assert session.next_seq == 3000
        assert time.perf_counter() - started < 5
        assert len(session.subscribers) == 1
        last = await anext(stream)
        assert last is not None and (last.event, last.id) == ("snapshot", "2999")
        await stream.aclose()
        assert session.subscribers == set()
        await manager.close()

    asyncio.run(scenario())


def test_streams_leave_no_tasks_or_subscribers(
    settings_for: Callable[..., Settings], fake: ExplorerFactory
) -> None:
    async def scenario() -> None:
        manager = SessionManager(settings_for(), fake)
        manager.start()
        session = await manager.create(
            "empty_room", Scenario.from_plan(builtin_plans()["empty_room"]), {}
        )
        before = len(asyncio.all_tasks())
        streams = [manager.stream(session, None) for _ in range(20)]
        waiting = [asyncio.ensure_future(anext(s)) for s in streams]
        await asyncio.sleep(0.05)
        assert len(session.subscribers) == len(streams)
        for pending in waiting:  # clients that vanished mid-wait
            pending.cancel()
        for pending, s in zip(waiting, streams, strict=True):
            with contextlib.suppress(asyncio.CancelledError, StopAsyncIteration):
                await pending
            await s.aclose()
        await asyncio.sleep(0.05)
        assert session.subscribers == set()
        assert len(asyncio.all_tasks()) == before
        await manager.close()
        assert len(asyncio.all_tasks()) == 1  # only this one

    asyncio.run(scenario())


def test_pausing_mid_chunk_loses_no_event(
    settings_for: Callable[..., Settings], fake: ExplorerFactory
) -> None:
    """A pause lands while a chunk runs in its thread: the chunk still ends and is published,
    and the lock is not handed on while the explorer is busy."""

    def slow(plan: Any, requested: Any) -> Any:
        explorer, options = fake(plan, requested)
        step = explorer.step

        def slow_step() -> Any:
            time.sleep(0.001)
            return step()

        explorer.step = slow_step  # type: ignore[method-assign]
        return explorer, options

    async def scenario() -> None:
        manager = SessionManager(settings_for(history_length=100_000), slow)
        session = await manager.create(
            "paper_floor",
            Scenario.from_plan(builtin_plans()["paper_floor"]),
            {"max_events": 100_000},
        )
        for _ in range(5):
            await manager.run(session, None)
            await asyncio.sleep(0.03)
            await manager.pause(session)
            explorer: Any = session.explorer
            assert session.next_seq == explorer.seq  # everything stepped was published
            seqs = [item.seq for item in session.history]
            assert seqs == list(range(len(seqs)))
        await manager.close()

    asyncio.run(scenario())
