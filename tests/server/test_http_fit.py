"""``POST /fit``: the same answer as core, limits, and every bad input a 4xx."""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from contextlib import AbstractContextManager
from typing import Any

import numpy as np
import pytest
from fastapi.testclient import TestClient

from core.hough import HoughGrid, fit_rectangle
from core.scans import rectangle_scan
from server import fitting
from server.settings import Settings

Serve = Callable[..., AbstractContextManager[TestClient]]

GRID = {
    "cell": 0.1,
    "theta_step_deg": 2.0,
    "width_min": 1.0,
    "width_max": 10.0,
    "height_min": 1.0,
    "height_max": 10.0,
}


def room_points(n: int = 400, seed: int = 0) -> np.ndarray:
    """``n`` sonar points of an 8.3 × 5.7 m room at 20° (core's synthetic scan)."""
    rng = np.random.default_rng(seed)
    pts = rectangle_scan(rng, 8.3, 5.7, math.radians(20), (1.0, 2.0), positions=6, step_deg=1.0)
    return np.asarray(pts[rng.choice(len(pts), n, replace=False)])


def test_the_fit_is_core_s(client: TestClient) -> None:
    pts = room_points()
    response = client.post("/fit", json={"points": pts.tolist(), "grid": GRID})
    assert response.status_code == 200, response.text
    got = response.json()
    want = fit_rectangle(pts, HoughGrid(**GRID)).to_dict()
    assert {k: got[k] for k in want} == want
    assert got["grid"]["width_step"] == pytest.approx(0.1)
    assert got["width"] == pytest.approx(8.3, abs=0.2) or got["height"] == pytest.approx(
        8.3, abs=0.2
    )


def test_server_timing_reports_the_search(client: TestClient) -> None:
    pts = room_points()
    start = time.perf_counter()
    response = client.post("/fit", json={"points": pts.tolist(), "grid": GRID})
    round_trip_ms = (time.perf_counter() - start) * 1e3
    name, _, duration = response.headers["server-timing"].partition(";dur=")
    assert name == "fit"
    # the search is part of the request: more than nothing, less than the whole round trip
    assert 0.0 < float(duration) < round_trip_ms


def test_canonical_and_automatic_sizes(client: TestClient) -> None:
    pts = room_points(seed=1)
    body: dict[str, Any] = {
        "points": pts.tolist(),
        "grid": {"cell": 0.1, "theta_step_deg": 2.0},
        "canonical": True,
    }
    got = client.post("/fit", json=body).json()
    assert -math.pi / 4 < got["theta"] <= math.pi / 4
    assert got["grid"]["width_min"] == pytest.approx(0.4)


def test_too_many_points(settings_for: Callable[..., Settings], serve_app: Serve) -> None:
    with serve_app(settings_for(max_fit_points=100)) as client:
        response = client.post("/fit", json={"points": room_points(101).tolist(), "grid": GRID})
        assert response.status_code == 413
        assert "ROOMGRAPH_MAX_FIT_POINTS" in response.json()["detail"]


@pytest.mark.parametrize(
    ("grid", "words"),
    [
        ({"cell": 0.1, "width_min": 1.05}, "not a multiple of the cell"),
        ({"cell": 0.1, "width_min": 5.0, "width_max": 2.0}, "empty width range"),
        ({"cell": 0.1, "theta_step_deg": 80, "theta_max_deg": 30}, "no orientation"),
        # The CLI refuses this band with the same words.
        ({"cell": 0.1, "width_max": 2.0, "height_max": 2.0, "band": 10}, "band 10 cells reaches"),
    ],
)
def test_grid_errors_carry_core_s_message(
    client: TestClient, grid: dict[str, Any], words: str
) -> None:
    response = client.post("/fit", json={"points": room_points(50).tolist(), "grid": grid})
    assert response.status_code == 422
    assert words in response.json()["detail"]


@pytest.mark.parametrize(
    "body",
    [
        {"points": [[0, 0], [1, 1]]},
        {"points": []},
        {"points": [[0, 0, 0], [1, 1, 1], [2, 2, 2], [3, 3, 3]]},
        {"points": [["a", 0]] * 4},
        {"points": [[1e300, 0]] * 4},
        {"points": "everywhere"},
        {"points": room_points(10).tolist(), "grid": {"cell": 0}},
        {"points": room_points(10).tolist(), "grid": {"cell": -1}},
        {"points": room_points(10).tolist(), "grid": {"band": -1}},
        {"points": room_points(10).tolist(), "grid": {"theta_step_deg": 1e-300}},
        {"points": room_points(10).tolist(), "grid": {"colour": "red"}},
        {},
    ],
)
def test_bad_bodies_are_422(client: TestClient, body: dict[str, Any]) -> None:
    response = client.post("/fit", json=body)
    assert response.status_code == 422, response.text
    assert response.json()["detail"]


def test_a_grid_over_the_budget_is_refused(client: TestClient) -> None:
    grid = {**GRID, "theta_step_deg": 0.001, "theta_max_deg": 360.0}
    response = client.post("/fit", json={"points": room_points(600).tolist(), "grid": grid})
    assert response.status_code == 422
    assert "budget" in response.json()["detail"]


def test_slow_fits_are_cut_off_and_busy_fitters_say_so(
    settings_for: Callable[..., Settings], serve_app: Serve, monkeypatch: pytest.MonkeyPatch
) -> None:
    real = fitting.fit_rectangle

    def slow(points: Any, grid: HoughGrid) -> Any:
        time.sleep(1.5)
        return real(points, grid)

    monkeypatch.setattr(fitting, "fit_rectangle", slow)
    with serve_app(settings_for(fit_seconds=0.2, fit_concurrency=1)) as client:
        body = {"points": room_points(40).tolist(), "grid": GRID}
        cut = client.post("/fit", json=body)
        assert cut.status_code == 422
        assert "ROOMGRAPH_FIT_SECONDS" in cut.json()["detail"]
        busy = client.post("/fit", json=body)  # the slow one still holds the only slot
        assert busy.status_code == 429
        time.sleep(1.5)
        monkeypatch.setattr(fitting, "fit_rectangle", real)
        assert client.post("/fit", json=body).status_code == 200
