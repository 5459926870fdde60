"""Walls seen square on in a sweep: their directions, and the room's axes, to a degree."""

from __future__ import annotations

import math

import numpy as np
import pytest

from core.geometry import Pose2, wrap_angle
from core.hough import HoughGrid, fit_rectangle
from core.sonar import DEFAULT_FOV, rotating_sonar, simulate_scan
from core.sweeps import WallSighting, square_on_walls, sweep_axes
from core.world import World

SWEEP = rotating_sonar(2.0, max_range=5.0)
YAWS = np.array([sp.yaw for sp in SWEEP])


def room(width: float, height: float, theta: float) -> World:
    """A closed rectangular room centred on the origin, turned by ``theta``."""
    c, s = math.cos(theta), math.sin(theta)
    corners = [
        (c * u - s * v, s * u + c * v)
        for u, v in (
            (-width / 2, -height / 2),
            (width / 2, -height / 2),
            (width / 2, height / 2),
            (-width / 2, height / 2),
        )
    ]
    segs = [(corners[k], corners[(k + 1) % 4]) for k in range(4)]
    return World(segments=np.array(segs, dtype=float))


def sweep_in(world: World, pose: Pose2, seed: int) -> np.ndarray:
    scan = simulate_scan(world, pose, SWEEP, np.random.default_rng(seed))
    return np.asarray(scan.ranges)


def quarter_error(a: float, b: float) -> float:
    """|a − b| modulo a quarter turn [rad]."""
    return abs(wrap_angle(4 * (a - b))) / 4


def test_each_wall_in_range_is_seen_at_its_normal() -> None:
    # 6 × 4 m room, robot 1 m right and 0.5 m up of the centre, facing 10°: the walls are
    # 4.0 m (left), 2.0 m (right), 2.5 m (bottom) and 1.5 m (top) away.
    world = room(6.0, 4.0, 0.0)
    pose = Pose2(1.0, 0.5, math.radians(10))
    walls = square_on_walls(sweep_in(world, pose, 0), YAWS, DEFAULT_FOV / 2)
    want = {0.0: 2.0, math.pi / 2: 1.5, math.pi: 4.0, -math.pi / 2: 2.5}
    assert len(walls) == 4
    for normal, depth in want.items():
        bearing = normal - pose.theta  # in the robot's frame
        got = min(walls, key=lambda w: abs(wrap_angle(w.bearing - bearing)))
        assert abs(wrap_angle(got.bearing - bearing)) < math.radians(1.5)
        assert got.depth == pytest.approx(depth, rel=0.02)
        assert got.readings >= 12  # a beam width's worth, 30° at 2° steps


def test_corners_are_crests_not_walls() -> None:
    # From near the centre of a 5 × 5 m room all four corners are within range (3.5 m).
    walls = square_on_walls(
        sweep_in(room(5.0, 5.0, 0.0), Pose2(0.2, 0.1, 0.0), 1), YAWS, DEFAULT_FOV / 2
    )
    for w in walls:
        assert quarter_error(w.bearing, 0.0) < math.radians(2), f"a corner taken: {w}"


@pytest.mark.parametrize("theta_deg", [0.0, 20.0, 37.0, -12.0])
def test_axes_within_a_degree_where_the_points_tilt(theta_deg: float) -> None:
    """Over 10 spots, the axes from the walls' normals are within 1.5° (median 0.7°) of the
    truth; the rectangle fitted to the same sweep's points is off by 3° at the median and up
    to 8°, so at least twice as far on average."""
    theta = math.radians(theta_deg)
    world = room(8.0, 5.0, theta)
    rng = np.random.default_rng(7)
    by_normals: list[float] = []
    by_points: list[float] = []
    for seed in range(10):
        pose = Pose2(*rng.uniform(-1.5, 1.5, 2), float(rng.uniform(-math.pi, math.pi)))
        ranges = sweep_in(world, pose, seed)
        axes = sweep_axes(square_on_walls(ranges, YAWS, DEFAULT_FOV / 2))
        assert axes is not None
        by_normals.append(quarter_error(pose.theta + axes, theta))
        r, yaw = ranges[np.isfinite(ranges)], YAWS[np.isfinite(ranges)]
        pts = pose.apply(np.stack([r * np.cos(yaw), r * np.sin(yaw)], axis=1))
        fit = fit_rectangle(
            pts,
            HoughGrid.for_points(
                pts, cell=0.05, theta_step_deg=0.5, band=2, min_size=1.0, max_size=12.0
            ),
        )
        by_points.append(quarter_error(fit.theta, theta))
    assert max(by_normals) < math.radians(1.5)
    assert np.median(by_normals) < math.radians(0.7)
    assert 2 * np.mean(by_normals) < np.mean(by_points)


def test_axes_need_two_walls_that_agree() -> None:
    one = [WallSighting(0.3, 2.0, 15)]
    assert sweep_axes(one) is None
    crossed = [WallSighting(0.0, 2.0, 15), WallSighting(math.radians(30), 2.0, 15)]
    assert sweep_axes(crossed) is None
    square = [
        WallSighting(math.radians(10), 2.0, 15),
        WallSighting(math.radians(100.6), 1.0, 15),
        WallSighting(math.radians(55), 3.0, 3),
    ]
    got = sweep_axes(square)
    assert got is not None and math.degrees(got) == pytest.approx(10.3, abs=0.01)


def test_a_sweep_without_echoes_sees_no_wall() -> None:
    assert square_on_walls(np.full(len(YAWS), np.inf), YAWS, DEFAULT_FOV / 2) == []
    assert square_on_walls(np.array([1.0, 2.0]), np.array([0.0, math.pi]), 0.26) == []
