"""Walls, reflectors, collisions and ray casts of worlds against hand-computed values."""

from __future__ import annotations

import math
import time

import numpy as np
import pytest

from core.floorplan import FloorPlan, builtin_plan
from core.geometry import Pose2
from core.world import World


@pytest.fixture(scope="module")
def empty() -> World:
    return World.from_plan(builtin_plan("empty_room"))


@pytest.fixture(scope="module")
def paper() -> World:
    return World.from_plan(builtin_plan("paper_floor"))


def test_empty_room_geometry(empty: World) -> None:
    assert empty.segments.shape == (4, 2, 2)
    assert empty.concave.shape == (4, 2)
    assert len(empty.convex) == 0
    assert sorted(map(tuple, empty.concave.tolist())) == [(0, 0), (0, 6), (10, 0), (10, 6)]
    # Each corner opens towards the room's centre (5, 3).
    i = [tuple(c) for c in empty.concave.tolist()].index((0.0, 0.0))
    assert empty.concave_bisector[i] == pytest.approx(math.atan2(3, 5))
    assert empty.bounds() == (0.0, 0.0, 10.0, 6.0)
    assert empty.room_of(3.0, 2.0) == "room"
    assert empty.room_of(11.0, 2.0) is None


def test_raycast_by_hand(empty: World) -> None:
    origins = np.repeat([[3.0, 2.0]], 5, axis=0)
    angles = np.array([0.0, math.pi / 2, math.pi, -math.pi / 2, math.atan2(4, 7)])
    np.testing.assert_allclose(empty.raycast(origins, angles), [7, 4, 3, 2, math.hypot(7, 4)])
    ranges, index = empty.raycast_hits(origins[:1], angles[:1])
    assert ranges[0] == pytest.approx(7.0)
    seg = empty.segments[index[0]]
    assert seg[0, 0] == seg[1, 0] == 10.0  # the right wall


def test_nothing_hit_is_inf() -> None:
    world = World(segments=np.array([[[1.0, -1.0], [1.0, 1.0]]]))
    assert np.isinf(world.raycast([[0.0, 0.0]], [math.pi])).all()
    assert world.raycast([[0.0, 0.0]], [0.0])[0] == pytest.approx(1.0)


def test_door_openings_and_jambs(paper: World) -> None:
    # Door d1 joins the corridor (top wall y = 1) to room1 (bottom wall y = 1.1) at x = 2.
    up = math.pi / 2
    assert paper.raycast([[2.0, 0.0]], [up])[0] == pytest.approx(6.1)  # through, to room1's top
    assert paper.raycast([[1.0, 0.0]], [up])[0] == pytest.approx(1.0)  # beside it: the wall
    # Inside the opening, the jamb at x = 2 + 0.45 closes the wall gap.
    assert paper.raycast([[2.0, 1.05]], [0.0])[0] == pytest.approx(0.45)
    # The ends of the opening are convex edges, on both walls.
    for p in ([1.55, 1.0], [2.45, 1.0], [1.55, 1.1], [2.45, 1.1]):
        assert np.min(np.hypot(*(paper.convex - p).T)) < 1e-9, p
    assert paper.room_of(2.0, 1.05) is None
    assert paper.room_of(2.0, 1.2) == "room1"


def test_rotated_ray_through_a_door() -> None:
    plan = builtin_plan("rotated")
    world = World.from_plan(plan)
    # From the start, along the hall's axis, through door d3 to the far wall of the store:
    # local x from −3 to 4.1 + 3 = 7.1.
    start = plan.start
    assert world.raycast([[start.x, start.y]], [start.theta])[0] == pytest.approx(10.1)
    # And sideways: the hall is 3 m high, the start on its axis.
    assert world.raycast([[start.x, start.y]], [start.theta + math.pi / 2])[0] == pytest.approx(1.5)


def test_collisions(paper: World) -> None:
    r = 0.25
    assert not paper.collides((1.5, 0.0), r)
    assert paper.collides((1.5, 0.8), r)  # 0.2 m from the corridor's top wall
    assert not paper.collides((1.5, 0.75), r)  # exactly touching is not a collision
    assert paper.collides(Pose2(1.0, 1.05, 0.0), 0.0)  # in the wall gap, no door there
    assert not paper.collides((2.0, 1.05), 0.0)  # in the door opening
    assert not paper.collides((2.0, 1.05), 0.4)  # a 0.8 m disc passes a 0.9 m door
    assert paper.collides((2.0, 1.05), 0.5)
    assert paper.collides((-3.0, 0.0), r)  # outside the building
    assert paper.free(1.5, 0.0, r)
    np.testing.assert_array_equal(paper.collides_many([[1.5, 0.0], [1.5, 0.9]], r), [False, True])
    assert paper.clearance(1.5, 0.0) == pytest.approx(1.0)


def test_obstacles_are_solid() -> None:
    plan = builtin_plan("cluttered")
    world = World.from_plan(plan)
    table = plan.obstacles[0]  # 1.6 x 0.8 at (2.5, 4.2)
    assert world.collides((table.x, table.y), 0.0)  # inside, far from its sides
    assert world.collides((table.x, table.y - 0.6), 0.25)
    assert not world.collides((table.x, table.y - 0.7), 0.25)
    assert world.raycast([[table.x, 1.0]], [math.pi / 2])[0] == pytest.approx(4.2 - 0.4 - 1.0)
    assert len(world.solid_boxes) == len(plan.obstacles)


def test_corner_cut_by_a_door_is_not_a_corner() -> None:
    data = builtin_plan("empty_room").to_dict()
    data["rooms"].append({"id": "b", "x": 5.0, "y": 9.0, "width": 10.0, "height": 6.0})
    # A 1 m door reaching room b's and the room's left walls.
    data["doors"] = [{"id": "d", "between": ["room", "b"], "x": 0.5, "y": 6.0, "width": 1.0}]
    world = World.from_plan(FloorPlan.from_dict(data))
    corners = {tuple(c) for c in world.concave.tolist()}
    assert (0.0, 6.0) not in corners
    assert (10.0, 6.0) in corners


def test_world_from_raw_segments() -> None:
    """An occupancy-map world: only segments and corners, no free regions."""
    square = np.array(
        [
            [[0, 0], [4, 0]],
            [[4, 0], [4, 4]],
            [[4, 4], [0, 4]],
            [[0, 4], [0, 0]],
        ],
        dtype=float,
    )
    world = World(
        segments=square,
        concave=np.array([[0.0, 0.0]]),
        concave_bisector=np.array([math.pi / 4]),
        name="square",
    )
    assert world.collides((0.1, 2.0), 0.25)
    assert not world.collides((2.0, 2.0), 0.25)
    assert not world.collides((10.0, 10.0), 0.25)  # no free regions: only walls count
    assert world.room_of(2.0, 2.0) is None
    assert world.concave_half_angle is not None
    assert world.concave_half_angle[0] == pytest.approx(math.pi / 4)
    assert not world.segments.flags.writeable


def test_bad_input(empty: World) -> None:
    with pytest.raises(ValueError, match=r"\(M, 2, 2\)"):
        World(segments=np.zeros((3, 2)))
    with pytest.raises(ValueError, match="concave_bisector has 0 angles for 1"):
        World(segments=np.zeros((0, 2, 2)), concave=np.zeros((1, 2)))
    with pytest.raises(ValueError, match="box_rooms has 2 labels for 1 boxes"):
        World(segments=np.zeros((0, 2, 2)), free_boxes=np.zeros((1, 5)), box_rooms=("a", "b"))
    with pytest.raises(ValueError, match="must be a FloorPlan"):
        World.from_plan("empty_room")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match=r"angles must be a \(1,\) array"):
        empty.raycast([[0.0, 0.0]], [0.0, 1.0])
    with pytest.raises(ValueError, match="angles must be finite"):
        empty.raycast([[0.0, 0.0]], [math.nan])
    with pytest.raises(ValueError, match=r"origins\[0\] is not finite"):
        empty.raycast([[math.inf, 0.0]], [0.0])
    with pytest.raises(ValueError, match="radius must be a finite number >= 0"):
        empty.collides((1.0, 1.0), -0.1)
    with pytest.raises(ValueError, match="pose_xy must be"):
        empty.collides((1.0, 1.0, 0.0), 0.1)  # type: ignore[arg-type]


def test_raycast_is_fast() -> None:
    world = World.from_plan(builtin_plan("large_floor"))
    origins = np.repeat([[1.0, 1.0]], 6, axis=0)
    angles = np.linspace(-math.pi, math.pi, 6, endpoint=False)
    world.raycast(origins, angles)
    n = 2000
    t0 = time.perf_counter()
    for _ in range(n):
        world.raycast(origins, angles)
    per_call = (time.perf_counter() - t0) / n
    assert per_call < 500e-6, f"{per_call * 1e6:.0f} µs per 6-ray cast"  # ~20 µs typical


@pytest.mark.parametrize("name", ["paper_floor", "cluttered", "rotated"])
def test_one_disc_answers_as_many_discs(name: str) -> None:
    world = World.from_plan(builtin_plan(name))
    rng = np.random.default_rng(7)
    lo = world.segments.reshape(-1, 2).min(axis=0) - 0.5
    hi = world.segments.reshape(-1, 2).max(axis=0) + 0.5
    pts = rng.uniform(lo, hi, (2000, 2))
    for radius in (0.0, 0.25):
        many = world.collides_many(pts, radius)
        one = np.array([world.collides((float(x), float(y)), radius) for x, y in pts])
        np.testing.assert_array_equal(one, many)
        assert 0.05 < many.mean() < 0.95  # both kinds of answer are exercised
