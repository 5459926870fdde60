"""Open stretches of a rectangle's walls: where sweeps from inside looked through them."""

from __future__ import annotations

import math

import numpy as np
import pytest

from core.frontiers import MIN_WIDTH, Rays, open_stretches
from core.geometry import Pose2
from core.mapper import Space
from core.sonar import SonarModel, rotating_sonar, simulate_scan
from core.world import World

SWEEP = rotating_sonar(2.0, max_range=5.0)


def box(x0: float, y0: float, x1: float, y1: float, theta: float = 0.0) -> np.ndarray:
    """The four walls of the rectangle [x0, x1] × [y0, y1], turned by ``theta`` about 0."""
    c, s = math.cos(theta), math.sin(theta)
    corners = [(x0, y0), (x1, y0), (x1, y1), (x0, y1)]
    turned = [(c * u - s * v, s * u + c * v) for u, v in corners]
    return np.array([(turned[k], turned[(k + 1) % 4]) for k in range(4)], dtype=float)


def swept(world: World, spots: list[Pose2], seed: int = 0) -> Rays:
    """The beams of a full sweep from each of ``spots``, as the explorer keeps them."""
    rng = np.random.default_rng(seed)
    origins, angles, ranges = [], [], []
    yaws = np.array([sp.yaw for sp in SWEEP])
    for pose in spots:
        scan = simulate_scan(world, pose, SWEEP, rng, SonarModel())
        origins.append(np.tile([pose.x, pose.y], (len(SWEEP), 1)))
        angles.append(pose.theta + yaws)
        ranges.append(np.asarray(scan.ranges))
    return Rays(np.concatenate(origins), np.concatenate(angles), np.concatenate(ranges))


def spots_in(theta: float) -> list[Pose2]:
    c, s = math.cos(theta), math.sin(theta)
    return [
        Pose2(c * u - s * v, s * u + c * v, 0.0) for u, v in ((0.5, 0.0), (1.5, 0.3), (2.2, -0.3))
    ]


@pytest.mark.parametrize("theta", [0.0, math.radians(20.0)])
def test_the_end_a_fit_closed_across_a_corridor_is_open_and_the_walls_are_not(theta: float) -> None:
    # A corridor 2 m wide and 20 m long; the fit closed it 3 m from its end wall.
    world = World(segments=box(-0.5, -1.0, 19.5, 1.0, theta))
    space = Space(0, 1.0 * math.cos(theta), 1.0 * math.sin(theta), theta, 3.0, 2.0)
    found = open_stretches(space, swept(world, spots_in(theta)), max_range=5.0)
    assert [w for w, _, _ in found] == ["right"]
    _, offset, width = found[0]
    # The usable wall is 2 m less 0.3 m at each corner: nearly all of it is open.
    assert width == pytest.approx(1.4, abs=0.2)
    assert abs(offset) <= 0.2


def test_a_closed_room_has_no_open_stretch() -> None:
    world = World(segments=box(-0.5, -1.0, 2.5, 1.0))
    space = Space(0, 1.0, 0.0, 0.0, 3.0, 2.0)
    assert open_stretches(space, swept(world, spots_in(0.0)), max_range=5.0) == []


def test_a_door_is_narrower_than_a_stretch_kept() -> None:
    # The far wall has a 0.8 m door at its middle: beams look through it, too few of them
    # over too narrow a stretch to be more than the door the side sonar finds.
    walls = [
        ((-0.5, -1.0), (2.5, -1.0)),
        ((2.5, -1.0), (2.5, -0.4)),
        ((2.5, 0.4), (2.5, 1.0)),
        ((2.5, 1.0), (-0.5, 1.0)),
        ((-0.5, 1.0), (-0.5, -1.0)),
    ]
    world = World(segments=np.array(walls, dtype=float))
    space = Space(0, 1.0, 0.0, 0.0, 3.0, 2.0)
    found = open_stretches(space, swept(world, spots_in(0.0)), max_range=5.0)
    assert all(width < MIN_WIDTH or wall != "right" for wall, _, width in found)
    assert found == []


def test_a_wall_out_of_reach_is_no_evidence() -> None:
    # Beams that read nothing say nothing of a wall farther than the sonars reach.
    world = World(segments=box(-0.5, -1.0, 19.5, 1.0))
    space = Space(0, 4.5, 0.0, 0.0, 10.0, 2.0)
    found = open_stretches(space, swept(world, spots_in(0.0)), max_range=5.0)
    assert [w for w, _, _ in found] == []


def test_no_beams_no_stretches() -> None:
    empty = Rays(np.zeros((0, 2)), np.zeros(0), np.zeros(0))
    assert open_stretches(Space(0, 0.0, 0.0, 0.0, 3.0, 2.0), empty, 5.0) == []
