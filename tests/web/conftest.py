"""Fixtures of the viewer tests: a viser server on a free port, the service with the viewer,
and small hand-made events."""

from __future__ import annotations

import contextlib
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pytest
import viser
from fastapi.testclient import TestClient

from server.app import create_app
from server.settings import Settings
from web.viewer import Viewer, make_viewer_hook


@pytest.fixture
def viser_server() -> Iterator[viser.ViserServer]:
    """A viser server on a free loopback port, stopped afterwards."""
    server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    try:
        yield server
    finally:
        server.stop()


def make_settings(tmp_path: Path, **overrides: Any) -> Settings:
    values: dict[str, Any] = {
        "port": 0,
        "viewer_port": 0,
        "db": tmp_path / "plans.sqlite3",
        "session_idle_seconds": 600.0,
    }
    values.update(overrides)
    return Settings(**values)


@dataclass
class Service:
    """The service with its viewer, running (lifespan entered)."""

    client: TestClient
    viewer: Viewer

    def wait(self, predicate: Callable[[], bool], timeout: float = 15.0) -> None:
        """Wait until ``predicate()`` holds (the viewer works on the service's loop)."""
        wait_until(predicate, timeout)

    def create(self, plan: str | dict[str, Any] = "empty_room", **options: Any) -> str:
        r = self.client.post("/sessions", json={"plan": plan, **options})
        assert r.status_code == 201, r.text
        return str(r.json()["id"])


def wait_until(predicate: Callable[[], bool], timeout: float = 15.0) -> None:
    deadline = time.monotonic() + timeout
    while not predicate():
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out after {timeout} s waiting for {predicate}")
        time.sleep(0.02)


@pytest.fixture
def service(tmp_path: Path) -> Callable[..., contextlib.AbstractContextManager[Service]]:
    """``with service(**viewer_options) as s``: the service and its viewer (no demo run)."""

    @contextlib.contextmanager
    def run(settings: Settings | None = None, **options: Any) -> Iterator[Service]:
        options = {"demo": None, "fps": 60.0, "poll_seconds": 0.05, **options}
        app = create_app(settings or make_settings(tmp_path), hooks=[make_viewer_hook(**options)])
        with TestClient(app) as client:
            yield Service(client, app.state.viewer)

    return run


# ---- hand-made events ---------------------------------------------------------------------------


def pose(x: float, y: float, theta: float = 0.0) -> dict[str, float]:
    return {"x": x, "y": y, "theta": theta}


def event(seq: int, kind: str, **data: Any) -> dict[str, Any]:
    return {"seq": seq, "kind": kind, "data": data}


def room(rid: int, x: float, y: float, w: float, h: float, theta: float = 0.0) -> dict[str, Any]:
    return {
        "id": rid,
        "x": x,
        "y": y,
        "width": w,
        "height": h,
        "theta": theta,
        "votes": 100,
        "points": 50,
    }


def passage(
    pid: int, origin: int, to: int | None, wall: str, x: float, y: float, width: float = 0.9
) -> dict[str, Any]:
    return {
        "id": pid,
        "from": origin,
        "to": to,
        "wall": wall,
        "offset": 0.0,
        "width": width,
        "x": x,
        "y": y,
        "traversable": True,
    }
