"""Floor-plan validation: every rule of SPEC §2 broken once, with its JSON path."""

from __future__ import annotations

import copy
import json
import math
import pickle
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from core.floorplan import (
    FORMAT,
    MAX_ROOMS,
    Door,
    FloorPlan,
    Obstacle,
    PlanError,
    Room,
    builtin_plan,
    dumps_plan,
    load_plan,
    parse_plan_json,
    save_plan,
)
from core.geometry import Pose2

# The example of SPEC §2: hall's top wall at y = 1.5, lab's bottom wall at y = 1.6.
EXAMPLE: dict[str, Any] = {
    "format": "roomgraph.floorplan/1",
    "name": "two rooms",
    "rooms": [
        {"id": "hall", "x": 0.0, "y": 0.0, "width": 8.0, "height": 3.0},
        {"id": "lab", "x": 1.0, "y": 3.6, "width": 6.0, "height": 4.0, "theta": 0.0},
    ],
    "doors": [{"id": "d1", "between": ["hall", "lab"], "x": 1.5, "y": 1.55, "width": 0.9}],
    "obstacles": [{"x": 2.0, "y": 4.0, "width": 0.8, "height": 0.6}],
    "start": {"x": -2.0, "y": 0.0, "theta": 0.0},
}


def example() -> dict[str, Any]:
    return copy.deepcopy(EXAMPLE)


def problems_of(data: object) -> list[str]:
    with pytest.raises(PlanError) as info:
        FloorPlan.from_dict(data)
    return info.value.problems


def test_example_is_valid_and_knows_its_doors() -> None:
    plan = FloorPlan.from_dict(example())
    assert [r.id for r in plan.rooms] == ["hall", "lab"]
    hall_side, lab_side = plan.door_sides("d1")
    assert (hall_side.room, hall_side.wall) == ("hall", "top")
    assert hall_side.offset == pytest.approx(1.5)
    assert (lab_side.room, lab_side.wall) == ("lab", "bottom")
    assert lab_side.offset == pytest.approx(0.5)
    assert hall_side.distance + lab_side.distance == pytest.approx(0.1)
    assert plan.room_at(-2.0, 0.0) == plan.room("hall")
    assert plan.room_at(1.5, 1.55) is None  # in the wall gap
    assert plan.doors_of("lab") == plan.doors


def test_round_trip_is_exact() -> None:
    plan = FloorPlan.from_dict(example())
    data = plan.to_dict()
    assert data["format"] == FORMAT
    assert FloorPlan.from_dict(data) == plan
    assert FloorPlan.from_dict(json.loads(json.dumps(data))) == plan
    assert FloorPlan.from_dict(data).to_dict() == data
    # Optional fields come back explicit, and equal to the input otherwise.
    filled = example()
    filled["rooms"][0]["theta"] = 0.0
    filled["obstacles"][0]["theta"] = 0.0
    assert data == filled


def test_optional_lists_may_be_omitted() -> None:
    data = example()
    del data["doors"], data["obstacles"]
    plan = FloorPlan.from_dict(data)
    assert plan.doors == () and plan.obstacles == ()


Mutation = Callable[[dict[str, Any]], None]


def _set(path: str, value: Any) -> Mutation:
    def mutate(data: dict[str, Any]) -> None:
        target: Any = data
        keys = path.split(".")
        for key in keys[:-1]:
            target = target[int(key)] if key.isdigit() else target[key]
        last = keys[-1]
        target[int(last) if last.isdigit() else last] = value

    return mutate


def _delete(path: str) -> Mutation:
    def mutate(data: dict[str, Any]) -> None:
        target: Any = data
        keys = path.split(".")
        for key in keys[:-1]:
            target = target[int(key)] if key.isdigit() else target[key]
        del target[keys[-1]]

    return mutate


def _append(key: str, item: dict[str, Any]) -> Mutation:
    return lambda data: data[key].append(item)


def _many(*mutations: Mutation) -> Mutation:
    def mutate(data: dict[str, Any]) -> None:
        for m in mutations:
            m(data)

    return mutate


_far_lab = _many(_set("rooms.1.y", 4.3), _set("doors.0.y", 1.9))  # wall gap 0.8 m
_tilted_lab = _many(
    # lab turned by 0.3 rad about the door, its bottom wall through (1.5, 1.55)
    _set("rooms.1.x", 1.5 - 2.0 * math.sin(0.3)),
    _set("rooms.1.y", 1.55 + 2.0 * math.cos(0.3)),
    _set("rooms.1.theta", 0.3),
    _set("obstacles", []),
)

RULES: list[tuple[str, Mutation, list[str]]] = [
    ("wrong format", _set("format", "roomgraph.floorplan/2"), ['format: expected "roomgraph']),
    ("missing format", _delete("format"), ["format: missing"]),
    ("missing name", _delete("name"), ["name: missing"]),
    ("empty name", _set("name", ""), ["name: must be a non-empty string"]),
    ("extra top field", _set("colour", "red"), ["colour: unknown field"]),
    ("rooms not a list", _set("rooms", {}), ["rooms: must be an array"]),
    ("no rooms", _set("rooms", []), ["rooms: a plan needs at least one room"]),
    ("room not an object", _set("rooms.0", 3), ["rooms[0]: must be an object"]),
    ("missing field", _delete("rooms.1.width"), ["rooms[1].width: missing"]),
    ("extra field", _set("rooms.0.colour", 1), ["rooms[0].colour: unknown field"]),
    ("string number", _set("rooms.0.x", "1.0"), ["rooms[0].x: must be a number"]),
    ("boolean number", _set("rooms.0.y", True), ["rooms[0].y: must be a number"]),
    ("null number", _set("doors.0.width", None), ["doors[0].width: must be a number"]),
    ("NaN", _set("rooms.0.x", math.nan), ["rooms[0].x: must be finite"]),
    ("infinity", _set("start.y", math.inf), ["start.y: must be finite"]),
    ("huge coordinate", _set("rooms.0.x", 1e9), ["rooms[0].x: must be within"]),
    ("zero width", _set("rooms.0.width", 0.0), ["rooms[0].width: must be at least 0.001 m"]),
    (
        "negative height",
        _set("obstacles.0.height", -1),
        ["obstacles[0].height: must be at least 0.001 m"],
    ),
    (
        "negative door width",
        _set("doors.0.width", -0.9),
        ["doors[0].width: must be at least 0.001 m"],
    ),
    # The HTTP schema's own bound: a plan the CLI takes, the API takes too.
    ("nanometre door", _set("doors.0.width", 1e-9), ["doors[0].width: must be at least 0.001 m"]),
    ("theta out of range", _set("rooms.1.theta", 4.0), ["rooms[1].theta: must be an angle"]),
    ("huge theta", _set("start.theta", 1e300), ["start.theta: must be an angle in (−π, π] rad"]),
    ("room id not a string", _set("rooms.0.id", 7), ["rooms[0].id: must be a string"]),
    ("duplicate room id", _set("rooms.1.id", "hall"), ["rooms[1].id: duplicate room id 'hall'"]),
    (
        "overlapping rooms",
        _set("rooms.1.y", 3.0),
        ["rooms[1]: room lab overlaps room hall (rooms[0])"],
    ),
    (
        "wall gap too wide",
        _far_lab,
        ["doors[0]: the walls of rooms hall and lab at door d1 are 0.8 m apart"],
    ),
    (
        "door beside the walls",
        _set("doors.0.x", 4.5),
        [
            "doors[0].x: door d1 is not on a wall of room hall",
            "doors[0].x: door d1 is not on a wall of room lab",
        ],
    ),
    (
        "door inside a room",
        _set("doors.0.y", 1.0),
        [
            "doors[0].y: door d1 is not on a wall of room hall",
            "doors[0].y: door d1 is not on a wall of room lab",
        ],
    ),
    (
        "door too wide for the wall",
        _set("doors.0.width", 5.5),
        [
            "doors[0].width: door d1 (5.5 m wide at 1.5 m from the centre) does not fit inside "
            "the top wall of room hall (8 m long)",
            "doors[0].width: door d1 (5.5 m wide at 0.5 m from the centre) does not fit inside "
            "the bottom wall of room lab (6 m long)",
        ],
    ),
    (
        "overlapping doors",
        _append(
            "doors", {"id": "d2", "between": ["lab", "hall"], "x": 2.2, "y": 1.55, "width": 0.9}
        ),
        ["doors[1]: door d2 overlaps door d1 on the"],
    ),
    (
        "unknown room",
        _set("doors.0.between", ["hall", "kitchen"]),
        ["doors[0].between[1]: unknown room 'kitchen'"],
    ),
    (
        "door to itself",
        _set("doors.0.between", ["hall", "hall"]),
        ["doors[0].between: door d1 joins room hall to itself"],
    ),
    (
        "between of three",
        _set("doors.0.between", ["hall", "lab", "hall"]),
        ["doors[0].between: must be a list of two room ids"],
    ),
    (
        "duplicate door id",
        _append(
            "doors", {"id": "d1", "between": ["hall", "lab"], "x": -2.0, "y": 1.55, "width": 0.9}
        ),
        ["doors[1].id: duplicate door id 'd1' (also doors[0])"],
    ),
    (
        "walls that do not face",
        _tilted_lab,
        ["which do not face each other", "rooms[1]: room lab overlaps room hall"],
    ),
    (
        "obstacle outside the rooms",
        _set("obstacles.0.y", 1.55),
        ["obstacles[0]: obstacle at (2, 1.55) is not inside a room"],
    ),
    (
        "obstacle across a wall",
        _set("obstacles.0.x", 3.9),
        ["obstacles[0]: obstacle at (3.9, 4) is not inside a room"],
    ),
    ("start outside", _set("start.x", -5.0), ["start: start (-5, 0) is not inside any room"]),
    (
        "start in an obstacle",
        _many(_set("start.x", 2.1), _set("start.y", 4.1)),
        ["start: start (2.1, 4.1) is inside obstacles[0]"],
    ),
    ("missing start", _delete("start"), ["start: missing"]),
    ("start not an object", _set("start", [0, 0]), ["start: must be an object"]),
    (
        "too many rooms",
        _set(
            "rooms",
            [
                {"id": f"r{i}", "x": 3.0 * i, "y": 0.0, "width": 2.0, "height": 2.0}
                for i in range(MAX_ROOMS + 1)
            ],
        ),
        [f"rooms: {MAX_ROOMS + 1} items, more than the limit of {MAX_ROOMS}"],
    ),
]


@pytest.mark.parametrize(("mutate", "expected"), [r[1:] for r in RULES], ids=[r[0] for r in RULES])
def test_each_rule_broken_once(mutate: Mutation, expected: list[str]) -> None:
    data = example()
    mutate(data)
    problems = problems_of(data)
    for text in expected:
        assert any(p.startswith(text) or text in p for p in problems), (text, problems)


def test_every_problem_is_listed() -> None:
    data = example()
    data["format"] = "nope"
    data["rooms"][0]["width"] = -1
    data["doors"][0]["between"] = ["hall", "nowhere"]
    data["start"]["x"] = 100.0
    with pytest.raises(PlanError) as info:
        FloorPlan.from_dict(data)
    err = info.value
    assert len(err.problems) >= 4
    assert str(err) == "; ".join(err.problems)
    assert isinstance(err, ValueError)
    for prefix in ("format:", "rooms[0].width:", "doors[0].between[1]:", "start:"):
        assert any(p.startswith(prefix) for p in err.problems), prefix


def test_not_an_object() -> None:
    assert problems_of([1, 2]) == ["$: a floor plan must be a JSON object, got array [1, 2]"]


def test_plan_error_pickles() -> None:
    err = PlanError(["a: b", "c: d"], source="x.json")
    back = pickle.loads(pickle.dumps(err))
    assert back.problems == err.problems and str(back) == "x.json: a: b; c: d"


def test_direct_construction_is_validated() -> None:
    hall = Room("hall", 0.0, 0.0, 8.0, 3.0)
    with pytest.raises(PlanError, match=r"rooms\[1\]: room b overlaps room hall"):
        FloorPlan("p", (hall, Room("b", 1.0, 0.0, 2.0, 2.0)), (), (), Pose2(0, 0, 0))
    with pytest.raises(PlanError, match="start: start"):
        FloorPlan("p", (hall,), (), (), Pose2(10, 0, 0))
    with pytest.raises(PlanError, match=r"rooms\[0\]: must be a Room"):
        FloorPlan("p", ("hall",), (), (), Pose2(0, 0, 0))  # type: ignore[arg-type]
    plan = FloorPlan("p", [hall], [], [], Pose2(0, 0, 0))  # type: ignore[arg-type]
    assert plan.rooms == (hall,)


@pytest.mark.parametrize(
    ("make", "match"),
    [
        (lambda: Room("", 0, 0, 1, 1), "room id must be a non-empty string"),
        (lambda: Room("a", 0, 0, 0, 1), "room a: width must be at least 0.001 m"),
        (lambda: Room("a", math.nan, 0, 1, 1), "room a: x must be finite"),
        (lambda: Door("d", ("a",), 0, 0, 1), "between must be two room ids"),  # type: ignore[arg-type]
        (lambda: Door("d", ("a", "b"), 0, 0, -1), "door d: width must be at least 0.001 m"),
        (lambda: Obstacle(0, 0, 1, "2"), "obstacle height must be a number"),  # type: ignore[arg-type]
    ],
)
def test_bad_values(make: Callable[[], object], match: str) -> None:
    with pytest.raises(ValueError, match=match):
        make()


def test_room_geometry() -> None:
    room = Room("r", 1.0, 2.0, 4.0, 2.0, math.pi / 2)  # 4 m along +y, 2 m along x
    assert room.pose == Pose2(1.0, 2.0, math.pi / 2)
    assert room.area == 8.0
    corners = room.corners()
    np.testing.assert_allclose(corners[0], [2.0, 0.0], atol=1e-12)
    walls = room.walls()
    assert set(walls) == {"top", "bottom", "left", "right"}
    np.testing.assert_allclose(walls["top"], [[0.0, 0.0], [0.0, 4.0]], atol=1e-12)
    np.testing.assert_allclose(room.outward_normal("top"), [-1.0, 0.0], atol=1e-12)
    np.testing.assert_array_equal(room.contains([[1.0, 3.9], [1.0, 4.1], [1.9, 2.0]]), [1, 0, 1])
    assert not room.contains_point(1.9, 2.0, margin=0.2)
    pos = room.wall_at(0.0, 3.0)  # on the top wall, offset +1
    assert pos is not None and pos.side == "top"
    assert pos.offset == pytest.approx(1.0) and pos.distance == pytest.approx(0.0)
    assert room.wall_point("top", 1.0) == pytest.approx((0.0, 3.0))
    assert room.wall_at(1.0, 2.0) is None  # the centre is on no wall
    assert room.wall_at(-1.0, 3.0) is None  # 1 m outside the top wall, more than a wall gap
    assert room.side_length("left") == 2.0
    assert room.side_length("top") == 4.0
    with pytest.raises(ValueError, match="side must be one of"):
        room.side_length("north")


def test_lookups_fail_clearly() -> None:
    plan = FloorPlan.from_dict(example())
    with pytest.raises(ValueError, match="has no room 'attic'"):
        plan.room("attic")
    with pytest.raises(ValueError, match="has no door 'd9'"):
        plan.door_sides("d9")


def test_load_and_save(tmp_path: Path) -> None:
    plan = FloorPlan.from_dict(example())
    path = tmp_path / "plan.json"
    save_plan(plan, path)
    assert load_plan(path) == plan
    assert path.read_text() == dumps_plan(plan)
    save_plan(builtin_plan("empty_room"), path)  # replaces the file
    assert load_plan(path).name == "empty room"
    assert [p.name for p in tmp_path.iterdir()] == ["plan.json"]  # no temporary left
    with pytest.raises(ValueError, match="must be a FloorPlan"):
        save_plan(example(), path)  # type: ignore[arg-type]


def test_load_reports_the_file(tmp_path: Path) -> None:
    bad = tmp_path / "bad.json"
    bad.write_text('{"format": "roomgraph.floorplan/1", "rooms": [}')
    with pytest.raises(PlanError, match=r"bad\.json: \$: invalid JSON at line 1 column") as info:
        load_plan(bad)
    assert info.value.source == str(bad)
    bad.write_text(json.dumps(example()).replace("1.55", "NaN"))
    with pytest.raises(PlanError, match="NaN is not allowed"):
        load_plan(bad)
    bad.write_text('{"name": "a", "name": "b"}')
    with pytest.raises(PlanError, match="duplicate key 'name'"):
        load_plan(bad)
    data = example()
    data["start"]["x"] = 99.0
    bad.write_text(json.dumps(data))
    with pytest.raises(PlanError, match=r"bad\.json: start: start \(99, 0\)"):
        load_plan(bad)
    with pytest.raises(PlanError, match="cannot read the file"):
        load_plan(tmp_path / "missing.json")


def test_parse_plan_json_text() -> None:
    assert parse_plan_json(json.dumps(example())) == FloorPlan.from_dict(example())
    with pytest.raises(PlanError, match="invalid JSON"):
        parse_plan_json(b"\xff\xfe")
