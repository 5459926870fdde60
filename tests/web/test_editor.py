"""The floor-plan editor's model: snapping, rooms, doors, selection, undo, validation."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from core.floorplan import builtin_names, builtin_plan
from web.editor import (
    MIN_ROOM_SIDE,
    Draft,
    EditError,
    Editor,
    Selection,
    add_door,
    add_room,
    delete,
    floor_point,
    move,
    pick,
    room_from_corners,
    screen_ray,
    set_start,
    shared_wall,
    snap,
)


def two_rooms(gap: float = 0.0) -> Draft:
    """A 4 × 3 m hall and, above it (``gap`` m of wall between), a 4 × 2 m lab."""
    d = add_room(Draft(name="two"), (0.0, 0.0), (4.0, 3.0))
    return add_room(d, (0.0, 3.0 + gap), (4.0, 5.0 + gap))


# ---- snapping ---------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("value", "expected"),
    [(0.0, 0.0), (0.04, 0.0), (0.06, 0.1), (0.3, 0.3), (1.25, 1.2), (-0.04, 0.0), (-2.37, -2.4)],
)
def test_snap_to_the_grid(value: float, expected: float) -> None:
    assert snap(value) == expected


def test_snap_gives_clean_decimals() -> None:
    assert snap(0.1 + 0.2) == 0.3  # not 0.30000000000000004
    assert str(snap(-0.01)) == "0.0"  # no -0.0
    assert snap(0.26, 0.05) == 0.25


# ---- rooms ------------------------------------------------------------------------------------


def test_room_from_corners_in_any_order() -> None:
    assert room_from_corners((0.02, 0.01), (3.98, 2.04)) == (2.0, 1.0, 4.0, 2.0)
    assert room_from_corners((4.0, 2.0), (0.0, 0.0)) == (2.0, 1.0, 4.0, 2.0)


def test_too_small_a_room_is_refused_with_a_reason() -> None:
    with pytest.raises(EditError, match=f"at least {MIN_ROOM_SIDE} m"):
        room_from_corners((0.0, 0.0), (3.0, 0.2))


def test_add_room_gives_unique_ids() -> None:
    d = two_rooms()
    assert [r.id for r in d.rooms] == ["room1", "room2"]
    d = delete(d, Selection("room", "room1"))
    d = add_room(d, (10.0, 0.0), (12.0, 2.0))
    assert [r.id for r in d.rooms] == ["room2", "room1"]


def test_a_single_room_is_a_valid_plan_starting_at_its_centre() -> None:
    d = add_room(Draft(), (0.0, 0.0), (5.0, 4.0))
    assert d.problems() == []
    plan = d.to_plan()
    assert (plan.start.x, plan.start.y) == (2.5, 2.0)


def test_overlapping_rooms_are_drawn_but_listed_as_problems() -> None:
    d = add_room(add_room(Draft(), (0, 0), (4, 4)), (2, 2), (6, 6))
    problems = d.problems()
    assert problems and all(": " in p for p in problems)
    assert any("overlap" in p for p in problems)


# ---- doors ------------------------------------------------------------------------------------


def test_a_door_on_the_shared_wall_of_touching_rooms() -> None:
    d = add_door(two_rooms(), 1.23, 3.1, width=0.9)
    (door,) = d.doors
    assert door.between == ("room1", "room2") or door.between == ("room2", "room1")
    assert door.y == pytest.approx(3.0)
    assert door.x == pytest.approx(1.25)  # snapped along the wall to half the grid
    assert door.width == 0.9
    assert d.problems() == []


def test_a_door_goes_in_the_middle_of_the_wall_gap() -> None:
    d = add_door(two_rooms(gap=0.2), 2.0, 3.05)
    (door,) = d.doors
    assert door.y == pytest.approx(3.1)
    assert d.problems() == []


def test_doors_and_moved_rooms_keep_clean_decimals() -> None:
    d = add_room(Draft(name="odd"), (-3.1, -0.7), (-0.1, 1.9))
    d = add_room(d, (-0.1, -0.7), (2.3, 1.9))
    d = add_door(d, -0.1, 0.6)
    (door,) = d.doors
    assert (door.x, door.y) == (-0.1, 0.6)  # exactly, as the JSON will show them
    moved = move(d, Selection("room", d.rooms[0].id), 0.3, -0.7)
    assert (moved.rooms[0].x, moved.rooms[0].y) == (-1.3, -0.1)
    assert json.dumps(moved.doors[0].x) == "0.2"


def test_no_door_where_no_two_rooms_share_a_wall() -> None:
    d = two_rooms()
    with pytest.raises(EditError, match="no wall shared by two rooms"):
        add_door(d, 2.0, 1.5)  # the middle of the hall
    with pytest.raises(EditError, match="no wall shared"):
        add_door(d, 0.0, 1.5)  # an outer wall
    far = add_room(Draft(), (0, 0), (4, 3))
    far = add_room(far, (0, 4), (4, 6))  # 1 m apart: too thick a wall
    with pytest.raises(EditError):
        shared_wall(far, 2.0, 3.5)


def test_a_door_too_wide_for_its_wall_is_a_validation_problem_with_its_path() -> None:
    d = add_door(two_rooms(), 2.0, 3.0, width=5.0)
    problems = d.problems()
    assert problems
    assert any(p.startswith("doors[0]") for p in problems)


@pytest.mark.parametrize("width", [0.0, -1.0, math.nan])
def test_a_door_width_must_be_positive(width: float) -> None:
    with pytest.raises(EditError, match="positive"):
        add_door(two_rooms(), 2.0, 3.0, width=width)


# ---- select, move, delete, start ---------------------------------------------------------------


def test_pick_prefers_a_door_to_the_room_around_it() -> None:
    d = add_door(two_rooms(), 2.0, 3.0)
    assert pick(d, 2.1, 3.0) == Selection("door", "door1")
    assert pick(d, 2.0, 1.0) == Selection("room", "room1")
    assert pick(d, 2.0, 4.5) == Selection("room", "room2")
    assert pick(d, 20.0, 20.0) is None


def test_moving_a_room_takes_its_doors_along() -> None:
    d = add_door(two_rooms(), 2.0, 3.0)
    moved = move(d, Selection("room", "room2"), 1.04, 0.0)
    room = moved.room("room2")
    assert room is not None and (room.x, room.y) == (3.0, 4.0)
    assert moved.doors[0].x == pytest.approx(3.0)
    assert moved.problems() == []  # still on the shared wall


def test_deleting_a_room_deletes_its_doors() -> None:
    d = delete(add_door(two_rooms(), 2.0, 3.0), Selection("room", "room1"))
    assert [r.id for r in d.rooms] == ["room2"] and d.doors == ()
    with pytest.raises(EditError, match="no room"):
        delete(d, Selection("room", "room1"))


def test_start_pose_snaps_and_must_lie_in_a_room() -> None:
    d = set_start(two_rooms(), 1.02, 1.49)
    assert d.start is not None and (d.start.x, d.start.y) == (1.0, 1.5)
    outside = set_start(two_rooms(), 9.0, 9.0)
    assert any(p.startswith("start") for p in outside.problems())


# ---- the editor (history, tools) ----------------------------------------------------------------


def test_two_clicks_draw_a_room_and_undo_removes_it() -> None:
    ed = Editor()
    assert "first corner" in ed.click(0.01, 0.02)
    assert ed.pending == (0.0, 0.0)
    assert "added room1" in ed.click(3.96, 2.97)
    assert ed.pending is None
    assert len(ed.draft.rooms) == 1
    ed.undo()
    assert ed.draft.rooms == ()
    assert ed.undo() == "nothing to undo"


def test_editor_tools_door_select_move_delete_start() -> None:
    ed = Editor()
    ed.drag((0, 0), (4, 3))
    ed.drag((0, 3), (4, 5))
    ed.set_tool("door")
    ed.door_width = 1.0
    assert "door1" in ed.click(2.0, 3.0)
    ed.set_tool("select")
    ed.click(2.0, 4.0)
    assert ed.selection == Selection("room", "room2")
    ed.set_tool("move")
    ed.click(3.0, 4.0)
    moved = ed.draft.room("room2")
    assert moved is not None and moved.x == 3.0
    ed.set_tool("start")
    ed.click(1.0, 1.0)
    assert ed.draft.start is not None and ed.draft.start.x == 1.0
    assert ed.draft.problems() == []
    assert "deleted room room2" in ed.delete_selected()
    assert ed.draft.doors == ()
    for _ in range(3):
        ed.undo()
    assert len(ed.draft.rooms) == 2 and len(ed.draft.doors) == 1


def test_editor_refusals() -> None:
    ed = Editor()
    with pytest.raises(EditError, match="tool must be"):
        ed.set_tool("lasso")
    with pytest.raises(EditError, match="nothing is selected"):
        ed.delete_selected()
    ed.set_tool("move")
    with pytest.raises(EditError, match="select a room or door first"):
        ed.click(1.0, 1.0)
    ed.set_tool("door")
    with pytest.raises(EditError):
        ed.click(1.0, 1.0)
    assert ed.history == []  # nothing was committed


@pytest.mark.parametrize("name", builtin_names())
def test_every_builtin_plan_round_trips_through_a_draft(name: str) -> None:
    plan = builtin_plan(name)
    draft = Draft.from_plan(plan)
    assert draft.problems() == []
    assert draft.to_plan() == plan


# ---- clicks on the floor ------------------------------------------------------------------------


def test_a_ray_meets_the_floor() -> None:
    assert floor_point((1.0, 2.0, 10.0), (0.0, 0.0, -1.0)) == (1.0, 2.0)
    assert floor_point((0.0, 0.0, 2.0), (1.0, 0.0, -1.0)) == pytest.approx((2.0, 0.0))
    assert floor_point((0.0, 0.0, 2.0), (1.0, 0.0, 0.0)) is None  # parallel
    assert floor_point((0.0, 0.0, 2.0), (0.0, 0.0, 1.0)) is None  # away from it


def test_screen_centre_of_a_top_down_camera_is_below_it() -> None:
    # Looking straight down (+z of the camera along world −z), +y of the image along world −y.
    wxyz = (0.0, 1.0, 0.0, 0.0)  # a half turn about x
    d = screen_ray(wxyz, fov=1.0, aspect=1.5, u=0.5, v=0.5)
    np.testing.assert_allclose(d, [0.0, 0.0, -1.0], atol=1e-12)
    right = screen_ray(wxyz, fov=1.0, aspect=1.5, u=1.0, v=0.5)
    assert right[0] > 0  # the right edge of the image is +x
    top = screen_ray(wxyz, fov=1.0, aspect=1.5, u=0.5, v=0.0)
    assert top[1] > 0  # the top of the image is +y (north up)
    p = floor_point((0.0, 0.0, 10.0), right)
    assert p is not None and p[0] == pytest.approx(10 * math.tan(0.5) * 1.5)
