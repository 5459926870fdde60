"""The built-in plans: valid, round-tripping, and built the way their names promise."""

from __future__ import annotations

import json
import math
from importlib import resources

import numpy as np
import pytest

from core.floorplan import (
    FloorPlan,
    builtin_names,
    builtin_plan,
    builtin_plans,
    dumps_plan,
)
from core.robot import ROBOT_RADIUS
from core.world import World

NAMES = ["cluttered", "empty_room", "large_floor", "office_corridor", "paper_floor", "rotated"]


def test_the_set_of_builtins() -> None:
    assert sorted(builtin_plans()) == NAMES
    assert list(builtin_names()) == NAMES


def test_unknown_builtin_lists_the_available_ones() -> None:
    with pytest.raises(ValueError, match="no built-in plan named 'mars'; available: cluttered, "):
        builtin_plan("mars")


@pytest.mark.parametrize("name", NAMES)
def test_builtin_is_valid_and_round_trips(name: str) -> None:
    plan = builtin_plan(name)
    assert FloorPlan.from_dict(plan.to_dict()) == plan
    text = resources.files("core").joinpath("plans", f"{name}.json").read_text()
    assert text == dumps_plan(plan)  # stored canonically
    assert FloorPlan.from_dict(json.loads(text)) == plan


def _components(plan: FloorPlan) -> tuple[int, int]:
    """(connected components, independent cycles) of the room graph."""
    parent = {r.id: r.id for r in plan.rooms}

    def find(a: str) -> str:
        while parent[a] != a:
            parent[a] = parent[parent[a]]
            a = parent[a]
        return a

    cycles = 0
    for door in plan.doors:
        a, b = (find(r) for r in door.between)
        if a == b:
            cycles += 1
        else:
            parent[a] = b
    return len({find(r.id) for r in plan.rooms}), cycles


@pytest.mark.parametrize("name", NAMES)
def test_builtin_sizes(name: str) -> None:
    plan = builtin_plan(name)
    for room in plan.rooms:
        short, long = sorted((room.width, room.height))
        assert long <= 12.0, room
        if room.id.startswith("corridor"):
            assert short >= 1.8, room
        else:
            assert short >= 2.5, room
    for door in plan.doors:
        assert door.width >= 0.8, door
    components, _ = _components(plan)
    assert components == 1, "every room is reachable"
    world = World.from_plan(plan)
    assert not world.collides(plan.start, ROBOT_RADIUS)
    # The robot fits through every door: its centre can stand in the middle of the opening.
    for door in plan.doors:
        assert world.clearance(door.x, door.y) >= ROBOT_RADIUS, door


def test_empty_room_is_the_papers_figure_1() -> None:
    plan = builtin_plan("empty_room")
    (room,) = plan.rooms
    assert (room.x, room.y, room.width, room.height) == (5.0, 3.0, 10.0, 6.0)
    assert (plan.start.x, plan.start.y) == (3.0, 2.0)
    assert plan.doors == () and plan.obstacles == ()


def test_paper_floor_is_a_corridor_with_rooms() -> None:
    plan = builtin_plan("paper_floor")
    corridor = plan.room("corridor")
    rooms = [r for r in plan.rooms if r is not corridor]
    assert 5 <= len(rooms) <= 8
    assert all("corridor" in d.between for d in plan.doors)
    assert plan.room_at(plan.start.x, plan.start.y) == corridor


def test_office_corridor_has_offices_on_both_sides() -> None:
    plan = builtin_plan("office_corridor")
    offices = [r for r in plan.rooms if r.id.startswith("office")]
    corridor_y = plan.room("corridor_w").y
    assert sum(r.y > corridor_y for r in offices) >= 4
    assert sum(r.y < corridor_y for r in offices) >= 4
    xs = [
        x
        for r in plan.rooms
        if r.id.startswith("corridor")
        for x in (r.x - r.width / 2, r.x + r.width / 2)
    ]
    assert max(xs) - min(xs) >= 18.0  # a long corridor


def test_rotated_rooms_are_all_at_20_degrees() -> None:
    plan = builtin_plan("rotated")
    assert len(plan.rooms) >= 3
    for room in plan.rooms:
        assert room.theta == pytest.approx(math.radians(20.0))


def test_cluttered_has_obstacles() -> None:
    plan = builtin_plan("cluttered")
    assert len(plan.obstacles) >= 3
    assert len({plan.room_at(o.x, o.y) for o in plan.obstacles}) >= 1


def test_large_floor_has_a_loop() -> None:
    plan = builtin_plan("large_floor")
    assert len(plan.rooms) >= 20
    _, cycles = _components(plan)
    assert cycles >= 1
    # Some space is reachable through two doors.
    counts = {r.id: len(plan.doors_of(r.id)) for r in plan.rooms}
    assert any(n >= 2 for rid, n in counts.items() if not rid.startswith("corridor"))


@pytest.mark.parametrize("name", NAMES)
def test_builtin_world_is_closed(name: str) -> None:
    """Rays from the start always hit a wall: no gap lets the robot see out of the building."""
    plan = builtin_plan(name)
    world = World.from_plan(plan)
    angles = np.linspace(-math.pi, math.pi, 720, endpoint=False)
    origins = np.repeat([[plan.start.x, plan.start.y]], len(angles), axis=0)
    assert np.isfinite(world.raycast(origins, angles)).all()
