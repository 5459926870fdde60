"""Fixtures of the service tests: settings on a temporary database, clients, a fake explorer."""

from __future__ import annotations

import contextlib
import functools
import json
import random
from collections.abc import Callable, Iterator, Mapping
from contextlib import AbstractContextManager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pytest
from fastapi.testclient import TestClient

from core.events import Event, EventKind
from core.scenario import Scenario
from server.app import create_app
from server.sessions import ExplorerFactory, ExplorerLike
from server.settings import Settings

FAKE_DEFAULTS: dict[str, Any] = {
    "seed": 0,
    "anchors": True,
    "pose_correction": True,
    "open_ends": False,
    "sonar_noise": 0.01,
    "multipath": 0.3,
    "odometry_noise": 1.0,
    "max_events": 200_000,
}

#: Events the fake explorer makes per space (before the seed's share).
FAKE_EVENTS_PER_SPACE = 8


class FakeExplorer:
    """A deterministic stand-in for ``core.explorer.Explorer``.

    Per room of the plan: a ``phase`` (scan) naming the space, a few ``pose`` events, a
    ``room_fitted``, a ``passage_found`` and a ``phase`` (traverse) still naming it; then
    ``done``. Numbers come from the seed. A ``max_events`` below the script's length cuts it
    short; one above (and not the default) pads the last space with ``pose`` events so that
    the run has exactly ``max_events`` events, ``done`` last.
    """

    def __init__(self, scenario: Scenario, options: Mapping[str, Any]) -> None:
        self.options = dict(options)
        self.rng = random.Random(self.options["seed"])
        script = self._script(scenario.truth.n_rooms if scenario.truth is not None else 1)
        budget = self.options["max_events"]
        if budget < len(script):
            script = script[:budget]
        elif budget != FAKE_DEFAULTS["max_events"]:  # pad the last space up to the budget
            pose = {"x": 0.0, "y": 0.0, "theta": 0.0}
            pad = ("pose", {"true": pose, "odom": pose, "corrected": pose})
            script[-1:-1] = [pad] * (budget - len(script))
        self.script: list[tuple[EventKind, dict[str, Any]]] = script
        self.seq = 0
        self.done = False
        self.rooms: list[dict[str, Any]] = []
        self.passages: list[dict[str, Any]] = []
        self.phase = "start"
        self.space: int | None = None

    def _script(self, n_spaces: int) -> list[tuple[EventKind, dict[str, Any]]]:
        out: list[tuple[EventKind, dict[str, Any]]] = []
        for space in range(n_spaces):
            out.append(("phase", {"phase": "scan", "space": space}))
            for _ in range(FAKE_EVENTS_PER_SPACE + self.options["seed"] % 3):
                pose = {"x": self.rng.uniform(-5, 5), "y": self.rng.uniform(-5, 5), "theta": 0.0}
                out.append(("pose", {"true": pose, "odom": pose, "corrected": pose}))
            room = {
                "id": space,
                "x": float(space * 6),
                "y": self.rng.uniform(-1, 1),
                "width": round(self.rng.uniform(2, 8), 2),
                "height": round(self.rng.uniform(2, 8), 2),
                "theta": 0.0,
                "votes": self.rng.randrange(100, 900),
                "points": self.rng.randrange(200, 1000),
            }
            out.append(("room_fitted", {"room": room, "final": True, "space": space}))
            if space + 1 < n_spaces:
                passage = {
                    "id": space,
                    "from": space,
                    "to": None,
                    "wall": "right",
                    "offset": 0.0,
                    "width": 0.9,
                    "x": space * 6 + room["width"] / 2,
                    "y": room["y"],
                }
                out.append(("passage_found", {"passage": passage}))
                out.append(("phase", {"phase": "traverse", "space": space, "passage": space}))
        out.append(("done", {"reason": "explored", "rooms": n_spaces}))
        return out

    def step(self) -> Event | None:
        if self.seq >= len(self.script):
            self.done = True
            return None
        kind, data = self.script[self.seq]
        event = Event(self.seq, kind, data)
        self.seq += 1
        if kind == "phase":
            self.phase, self.space = data["phase"], data["space"]
        elif kind == "room_fitted":
            self.rooms.append(data["room"])
        elif kind == "passage_found":
            self.passages.append(dict(data["passage"]))
            if len(self.passages) > 1:
                self.passages[-2]["to"] = self.passages[-2]["from"] + 1
        elif kind == "done":
            self.phase = "done"
        if self.seq >= len(self.script):
            self.done = True
        return event

    def snapshot(self) -> dict[str, Any]:
        return {
            "phase": self.phase,
            "space": self.space,
            "done": self.done,
            "seq": self.seq,
            "map": self.map_dict(),
        }

    def map_dict(self) -> dict[str, Any]:
        return {
            "format": "roomgraph.map/1",
            "rooms": [dict(r) for r in self.rooms],
            "passages": [dict(p) for p in self.passages],
            "map_to_world": {"x": 0.0, "y": 0.0, "theta": 0.0},
            "options": {k: self.options[k] for k in ("anchors", "pose_correction", "seed")},
        }


def fake_factory(
    scenario: Scenario, requested: Mapping[str, Any]
) -> tuple[ExplorerLike, dict[str, Any]]:
    options = {**FAKE_DEFAULTS, **{k: v for k, v in requested.items() if v is not None}}
    return FakeExplorer(scenario, options), options


def make_settings(tmp_path: Path, **overrides: Any) -> Settings:
    values: dict[str, Any] = {"db": tmp_path / "data" / "plans.sqlite3", "fit_concurrency": 2}
    values.update(overrides)
    return Settings(**values)


@pytest.fixture
def settings(tmp_path: Path) -> Settings:
    return make_settings(tmp_path)


@pytest.fixture
def settings_for(tmp_path: Path) -> Callable[..., Settings]:
    """Settings on this test's database with some fields changed."""
    return functools.partial(make_settings, tmp_path)


@pytest.fixture
def fake() -> ExplorerFactory:
    return fake_factory


@pytest.fixture
def serve_app() -> Callable[..., AbstractContextManager[TestClient]]:
    """``with serve_app(settings, real=False) as client``: the app (fake explorer unless
    ``real``) with its lifespan running."""

    @contextlib.contextmanager
    def run(settings: Settings, real: bool = False) -> Iterator[TestClient]:
        app = create_app(settings, explorer_factory=None if real else fake_factory)
        with TestClient(app) as c:
            yield c

    return run


@pytest.fixture
def client(settings: Settings) -> Iterator[TestClient]:
    """The service with the fake explorer."""
    with TestClient(create_app(settings, explorer_factory=fake_factory)) as c:
        yield c


@pytest.fixture
def real_client(settings: Settings) -> Iterator[TestClient]:
    """The service with the real explorer (``core.explorer``)."""
    with TestClient(create_app(settings)) as c:
        yield c


# --------------------------------------------------------------------------------------------
# Server-Sent Events


@dataclass
class SSEMessage:
    event: str | None = None
    id: str | None = None
    data: Any = None
    comments: list[str] = field(default_factory=list)


def sse_messages(lines: Iterator[str]) -> Iterator[SSEMessage]:
    """Parse a ``text/event-stream`` line by line; comment-only blocks are yielded too."""
    message = SSEMessage()
    data_lines: list[str] = []
    seen = False
    for line in lines:
        if line == "":
            if seen:
                if data_lines:
                    message.data = json.loads("\n".join(data_lines))
                yield message
            message, data_lines, seen = SSEMessage(), [], False
            continue
        seen = True
        name, _, value = line.partition(":")
        value = value[1:] if value.startswith(" ") else value
        if name == "":
            message.comments.append(value)
        elif name == "event":
            message.event = value
        elif name == "id":
            message.id = value
        elif name == "data":
            data_lines.append(value)


@pytest.fixture
def sse() -> Callable[..., list[SSEMessage]]:
    """``sse(client, session_id, n, headers=None)``: the first n messages of a stream."""
    return _read_events


def _read_events(
    client: TestClient, session_id: str, n: int, headers: dict[str, str] | None = None
) -> list[SSEMessage]:
    """The first ``n`` messages of a session's stream (keep-alives skipped)."""
    out: list[SSEMessage] = []
    with client.stream(
        "GET", f"/sessions/{session_id}/events", params={"max_events": n}, headers=headers
    ) as response:
        assert response.status_code == 200, response.read()
        assert response.headers["content-type"].startswith("text/event-stream")
        for message in sse_messages(response.iter_lines()):
            if message.event is not None:
                out.append(message)
    return out
