"""Map scoring: truth → perturb → score → compare; polygon helpers; assignment; bad input."""

from __future__ import annotations

import copy
import itertools
import json
import math
import re
from typing import Any

import numpy as np
import pytest

from core.floorplan import FloorPlan, builtin_plans
from core.geometry import Pose2, wrap_angle
from core.metrics import (
    MAP_FORMAT,
    MapScore,
    PoseScore,
    Truth,
    _match,
    clip_polygon,
    iou,
    min_area_rectangle,
    polygon_area,
    polygon_centroid,
    rectangle_polygon,
    score_map,
)

PLANS = builtin_plans()
#: Plans with at least one door (for door and edge tests).
DOORED = sorted(name for name, plan in PLANS.items() if plan.doors)
L_SHAPE = np.array([[0, 0], [2, 0], [2, 1], [1, 1], [1, 2], [0, 2]], dtype=np.float64)


def _normalise(width: float, height: float, theta: float) -> tuple[float, float, float]:
    """The same rectangle with θ in (−45°, 45°] (sides swapped on a quarter turn)."""
    quarter = round(wrap_angle(theta) / (math.pi / 2))
    theta = wrap_angle(theta - quarter * math.pi / 2)
    if theta <= -math.pi / 4:
        theta, quarter = theta + math.pi / 2, quarter - 1
    return (height, width, theta) if quarter % 2 else (width, height, theta)


def _map_from_plan(plan: FloorPlan, map_to_world: Pose2 | None = None) -> dict[str, Any]:
    """The perfect map of a plan: room i is plan room i, one explored passage per door."""
    m2w = map_to_world or Pose2.identity()
    to_map = m2w.inverse()
    index = {room.id: i for i, room in enumerate(plan.rooms)}
    rooms = []
    for i, room in enumerate(plan.rooms):
        pose = to_map @ room.pose
        width, height, theta = _normalise(room.width, room.height, pose.theta)
        rooms.append(
            {
                "id": i,
                "x": pose.x,
                "y": pose.y,
                "width": width,
                "height": height,
                "theta": theta,
                "votes": 100,
                "points": 200,
            }
        )
    passages = []
    for k, door in enumerate(plan.doors):
        side = plan.door_sides(door)[0]
        x, y = to_map.apply((door.x, door.y))
        passages.append(
            {
                "id": k,
                "from": index[door.between[0]],
                "to": index[door.between[1]],
                "wall": side.wall,
                "offset": side.offset,
                "width": door.width,
                "x": float(x),
                "y": float(y),
            }
        )
    return {
        "format": MAP_FORMAT,
        "rooms": rooms,
        "passages": passages,
        "map_to_world": m2w.to_dict(),
        "options": {"anchors": True, "pose_correction": True, "seed": 7},
    }


def _empty_map() -> dict[str, Any]:
    """A valid map with no rooms, no passages and no trajectory."""
    return {
        "format": MAP_FORMAT,
        "rooms": [],
        "passages": [],
        "map_to_world": {"x": 0.0, "y": 0.0, "theta": 0.0},
    }


def _assert_perfect(score: MapScore, plan: FloorPlan) -> None:
    assert score.room_precision == 1.0
    assert score.room_recall == 1.0
    assert len(score.matched) == len(plan.rooms)
    for match in score.matched:
        assert plan.rooms[match.map_id].id == match.truth_id
        assert match.iou == pytest.approx(1.0, abs=1e-12)
        assert match.centre_error == pytest.approx(0.0, abs=1e-9)
        assert match.size_error == pytest.approx(0.0, abs=1e-9)
        assert match.theta_error_deg == pytest.approx(0.0, abs=1e-9)
    assert score.unmatched_map_rooms == ()
    assert score.unmatched_truth_rooms == ()
    if plan.doors:
        assert score.door_precision == score.door_recall == 1.0
        assert score.edge_precision == score.edge_recall == 1.0
        assert score.mean_door_error == pytest.approx(0.0, abs=1e-9)
        assert score.mean_door_width_error == pytest.approx(0.0, abs=1e-12)
    assert score.duplicate_edges == 0
    json.dumps(score.to_dict(), allow_nan=False)


# --------------------------------------------------------------------------------------------
# Polygon helpers


def test_iou_of_unit_squares_offset_by_half_is_one_third() -> None:
    a = rectangle_polygon(0.0, 0.0, 1.0, 1.0, 0.0)
    b = rectangle_polygon(0.5, 0.0, 1.0, 1.0, 0.0)
    assert iou(a, b) == pytest.approx(1 / 3, abs=1e-12)
    assert iou(b, a) == pytest.approx(1 / 3, abs=1e-12)


@pytest.mark.parametrize(
    ("b", "expected"),
    [
        (rectangle_polygon(0.0, 0.0, 1.0, 1.0, 0.0), 1.0),
        (rectangle_polygon(0.0, 0.0, 1.0, 1.0, math.pi / 2), 1.0),
        (rectangle_polygon(5.0, 0.0, 1.0, 1.0, 0.0), 0.0),
        (rectangle_polygon(1.0, 0.0, 1.0, 1.0, 0.0), 0.0),  # touching along an edge
        (rectangle_polygon(0.0, 0.0, 0.5, 0.5, 0.3), 0.25),  # inside
        (rectangle_polygon(0.0, 0.0, 1.0, 1.0, math.pi / 4), 1 / math.sqrt(2)),  # octagon
        (rectangle_polygon(0.0, 0.0, 1.0, 1.0, 0.0)[::-1], 1.0),  # clockwise clip
    ],
)
def test_iou_known_overlaps(b: np.ndarray, expected: float) -> None:
    a = rectangle_polygon(0.0, 0.0, 1.0, 1.0, 0.0)
    assert iou(a, b) == pytest.approx(expected, abs=1e-12)


def test_iou_of_l_shaped_room_against_rectangles() -> None:
    # L: [0, 2]² without the square [1, 2]², area 3.
    assert iou(L_SHAPE, rectangle_polygon(1.0, 1.0, 2.0, 2.0, 0.0)) == pytest.approx(0.75)
    assert iou(L_SHAPE, rectangle_polygon(1.5, 1.5, 1.0, 1.0, 0.0)) == pytest.approx(0.0)
    # The bottom arm [0, 2] × [0, 1]: intersection 2, union 3.
    assert iou(L_SHAPE, rectangle_polygon(1.0, 0.5, 2.0, 1.0, 0.0)) == pytest.approx(2 / 3)
    # A band across both arms: [0, 2] × [0.5, 1.5] meets the L in 1.5 (union 3.5).
    assert iou(L_SHAPE, rectangle_polygon(1.0, 1.0, 2.0, 1.0, 0.0)) == pytest.approx(1.5 / 3.5)


def test_clip_of_u_shape_into_two_pieces_keeps_the_exact_area() -> None:
    # U: [0, 3] × [0, 2] without the slot [1, 2] × [1, 2]; the band y ∈ [1.5, 2] cuts two arms.
    u_shape = np.array(
        [[0, 0], [3, 0], [3, 2], [2, 2], [2, 1], [1, 1], [1, 2], [0, 2]], dtype=np.float64
    )
    band = rectangle_polygon(1.5, 1.75, 4.0, 0.5, 0.0)
    assert polygon_area(clip_polygon(u_shape, band)) == pytest.approx(1.0)
    assert iou(u_shape, band) == pytest.approx(1.0 / (5.0 + 2.0 - 1.0))


def test_polygon_area_and_centroid() -> None:
    assert polygon_area(L_SHAPE) == pytest.approx(3.0)
    assert polygon_area(L_SHAPE, signed=True) == pytest.approx(3.0)
    assert polygon_area(L_SHAPE[::-1], signed=True) == pytest.approx(-3.0)
    # The bottom arm (area 2, centre (1, 0.5)) and the top square (area 1, centre (0.5, 1.5)).
    np.testing.assert_allclose(polygon_centroid(L_SHAPE), [5 / 6, 5 / 6], atol=1e-12)
    np.testing.assert_allclose(polygon_centroid(L_SHAPE[::-1] + 1e4), [1e4 + 5 / 6] * 2)
    closed = np.vstack([L_SHAPE, L_SHAPE[:1]])
    assert polygon_area(closed) == pytest.approx(3.0)


def test_rectangle_polygon_is_counter_clockwise_with_the_given_sides() -> None:
    rect = rectangle_polygon(1.0, 2.0, 4.0, 2.0, math.radians(30))
    assert polygon_area(rect, signed=True) == pytest.approx(8.0)
    np.testing.assert_allclose(polygon_centroid(rect), [1.0, 2.0], atol=1e-12)
    assert np.hypot(*(rect[1] - rect[0])) == pytest.approx(4.0)
    assert math.atan2(*(rect[1] - rect[0])[::-1]) == pytest.approx(math.radians(30))


def test_min_area_rectangle_and_room_fill() -> None:
    x, y, w, h, _ = min_area_rectangle(rectangle_polygon(3.0, -1.0, 2.0, 5.0, 0.4))
    assert (x, y) == pytest.approx((3.0, -1.0))
    assert sorted((w, h)) == pytest.approx([2.0, 5.0])
    assert w * h == pytest.approx(10.0)
    truth = Truth(("l", "box"), (L_SHAPE, rectangle_polygon(5.0, 0.0, 1.0, 2.0, 0.2)))
    np.testing.assert_allclose(truth.room_fill(), [0.75, 1.0])
    np.testing.assert_allclose(truth.room_areas(), [3.0, 2.0])
    assert not truth.is_rectangle(0)
    assert truth.is_rectangle(1)


@pytest.mark.parametrize(
    ("call", "message"),
    [
        (lambda: iou(L_SHAPE, L_SHAPE), "must be convex"),
        (lambda: iou([[0, 0], [1, 0]], L_SHAPE), "at least 3 vertices"),
        (lambda: iou(np.array([[0, 0], [1, 0], [np.nan, 1]]), L_SHAPE), "not finite"),
        (lambda: polygon_area([[0, 0, 0]]), "(N, 2)"),
        (lambda: polygon_centroid([[0, 0], [1, 0], [2, 0]]), "zero area"),
        (lambda: rectangle_polygon(0, 0, -1, 1, 0), "positive"),
        (lambda: rectangle_polygon(0, 0, 1, 1, math.inf), "theta"),
    ],
)
def test_polygon_helpers_reject_bad_input(call: Any, message: str) -> None:
    with pytest.raises(ValueError, match=re.escape(message)):
        call()


# --------------------------------------------------------------------------------------------
# Assignment


def test_matching_is_maximum_cardinality_then_best_score() -> None:
    rng = np.random.default_rng(3)
    for _ in range(200):
        rows, cols = (int(k) for k in rng.integers(1, 5, size=2))
        admissible = rng.random((rows, cols)) < 0.5
        score = rng.random((rows, cols))
        pairs = _match(score, admissible)
        assert len({r for r, _ in pairs}) == len({c for _, c in pairs}) == len(pairs)
        assert all(admissible[r, c] for r, c in pairs)
        best = (0, 0.0)
        for perm in itertools.permutations(range(max(rows, cols)), rows):
            chosen = [(r, c) for r, c in enumerate(perm) if c < cols and admissible[r, c]]
            value = (len(chosen), sum(score[r, c] for r, c in chosen))
            best = max(best, value)
        assert len(pairs) == best[0]
        assert sum(score[r, c] for r, c in pairs) == pytest.approx(best[1])


# --------------------------------------------------------------------------------------------
# Rooms


@pytest.mark.parametrize("name", sorted(PLANS))
def test_perfect_map_of_each_builtin_plan_scores_one(name: str) -> None:
    plan = PLANS[name]
    _assert_perfect(score_map(_map_from_plan(plan), Truth.from_plan(plan)), plan)


@pytest.mark.parametrize(
    "map_to_world",
    [Pose2(0.0, 0.0, math.pi / 2), Pose2(3.0, -2.0, -math.pi / 2), Pose2(-1.5, 4.0, 2.2)],
)
@pytest.mark.parametrize("name", ["paper_floor", "rotated"])
def test_map_in_a_rotated_frame_scores_one(name: str, map_to_world: Pose2) -> None:
    plan = PLANS[name]
    doc = _map_from_plan(plan, map_to_world)
    if map_to_world.theta == math.pi / 2:
        # A quarter turn swaps the sides of every axis-aligned room in the map frame.
        assert doc["rooms"][0]["width"] == plan.rooms[0].height
    _assert_perfect(score_map(doc, Truth.from_plan(plan)), plan)


def test_swapped_sides_with_theta_plus_90_score_the_same() -> None:
    plan = PLANS["rotated"]
    truth = Truth.from_plan(plan)
    doc = _map_from_plan(plan)
    base = score_map(doc, truth)
    swapped = copy.deepcopy(doc)
    for room in swapped["rooms"]:
        room["width"], room["height"] = room["height"], room["width"]
        room["theta"] = wrap_angle(room["theta"] + math.pi / 2)
    score = score_map(swapped, truth)
    _assert_perfect(score, plan)
    for a, b in zip(base.matched, score.matched, strict=True):
        assert (a.map_id, a.truth_id) == (b.map_id, b.truth_id)
        assert b.iou == pytest.approx(a.iou, abs=1e-12)
        assert b.size_error == pytest.approx(a.size_error, abs=1e-12)
        assert b.theta_error_deg == pytest.approx(a.theta_error_deg, abs=1e-9)


@pytest.mark.parametrize("direction", [0.0, 1.0, -2.5])
def test_shifted_map_has_the_shift_as_centre_error(direction: float) -> None:
    plan = PLANS["paper_floor"]
    doc = _map_from_plan(plan)
    for room in doc["rooms"]:
        room["x"] += 0.1 * math.cos(direction)
        room["y"] += 0.1 * math.sin(direction)
    score = score_map(doc, Truth.from_plan(plan))
    assert score.room_precision == score.room_recall == 1.0
    for match in score.matched:
        assert match.centre_error == pytest.approx(0.1, abs=1e-9)
        assert match.size_error == pytest.approx(0.0, abs=1e-12)
    assert score.mean_centre_error == pytest.approx(0.1, abs=1e-9)
    assert score.median_centre_error == pytest.approx(0.1, abs=1e-9)


def test_size_and_theta_errors() -> None:
    plan = PLANS["paper_floor"]
    doc = _map_from_plan(plan)
    doc["rooms"][0]["width"] -= 0.2  # corridor, 12 × 2
    doc["rooms"][1]["height"] += 0.3
    doc["rooms"][1]["width"] += 0.1
    doc["rooms"][2]["theta"] = math.radians(-3.0)
    score = score_map(doc, Truth.from_plan(plan))
    by_id = {m.map_id: m for m in score.matched}
    assert by_id[0].width_error == pytest.approx(0.2)
    assert by_id[0].height_error == pytest.approx(0.0)
    assert by_id[0].size_error == pytest.approx(0.1)
    assert by_id[1].size_error == pytest.approx(0.2)
    assert by_id[2].theta_error_deg == pytest.approx(3.0)
    assert score.mean_size_error == pytest.approx(0.3 / len(plan.rooms))
    assert score.median_size_error == pytest.approx(0.0, abs=1e-12)
    assert score.mean_theta_error_deg == pytest.approx(3.0 / len(plan.rooms))


def test_dropped_room_lowers_recall() -> None:
    plan = PLANS["paper_floor"]
    n = len(plan.rooms)
    doc = _map_from_plan(plan)
    del doc["rooms"][3]
    doc["passages"] = [p for p in doc["passages"] if 3 not in (p["from"], p["to"])]
    score = score_map(doc, Truth.from_plan(plan))
    assert score.room_recall == pytest.approx((n - 1) / n)
    assert score.room_precision == 1.0
    assert score.unmatched_truth_rooms == (plan.rooms[3].id,)


def test_bogus_room_lowers_precision() -> None:
    plan = PLANS["paper_floor"]
    n = len(plan.rooms)
    doc = _map_from_plan(plan)
    doc["rooms"].append({"id": 99, "x": 100.0, "y": 100.0, "width": 3, "height": 3, "theta": 0})
    # Half over the corridor: IoU well below 0.5, so still no match.
    doc["rooms"].append({"id": 98, "x": 6.0, "y": 1.0, "width": 12, "height": 2, "theta": 0})
    score = score_map(doc, Truth.from_plan(plan))
    assert score.room_precision == pytest.approx(n / (n + 2))
    assert score.room_recall == 1.0
    assert score.unmatched_map_rooms == (99, 98)


def test_polygon_truth_sizes_come_from_its_extent_along_the_map_axes() -> None:
    truth = Truth(("l",), (L_SHAPE + (10.0, 0.0),))
    doc = {
        "format": MAP_FORMAT,
        "rooms": [{"id": 0, "x": 11.0, "y": 1.0, "width": 2.2, "height": 2.1, "theta": 0.0}],
        "passages": [],
        "map_to_world": {"x": 0.0, "y": 0.0, "theta": 0.0},
    }
    score = score_map(doc, truth, iou_threshold=0.6)
    (match,) = score.matched
    assert match.iou == pytest.approx(3.0 / (2.2 * 2.1))
    assert match.centre_error == pytest.approx(math.hypot(1 / 6, 1 / 6))
    assert match.width_error == pytest.approx(0.2)
    assert match.height_error == pytest.approx(0.1)
    assert match.theta_error_deg is None
    assert score.mean_theta_error_deg is None


def test_iou_threshold_decides_a_match() -> None:
    truth = Truth(("a",), (rectangle_polygon(0.0, 0.0, 1.0, 1.0, 0.0),))
    doc = {
        "format": MAP_FORMAT,
        "rooms": [{"id": 0, "x": 0.5, "y": 0.0, "width": 1.0, "height": 1.0, "theta": 0.0}],
        "passages": [],
        "map_to_world": {"x": 0.0, "y": 0.0, "theta": 0.0},
    }
    assert score_map(doc, truth).room_recall == 0.0
    assert score_map(doc, truth, iou_threshold=0.3).room_recall == 1.0


# --------------------------------------------------------------------------------------------
# Doors and edges


@pytest.mark.parametrize(("offset", "matches"), [(0.4, True), (0.49, True), (0.6, False)])
@pytest.mark.parametrize("name", DOORED[:2])
def test_door_within_tolerance_matches(name: str, offset: float, matches: bool) -> None:
    plan = PLANS[name]
    doc = _map_from_plan(plan)
    doc["passages"][0]["x"] += offset * 0.6
    doc["passages"][0]["y"] -= offset * 0.8
    score = score_map(doc, Truth.from_plan(plan))
    n = len(plan.doors)
    hits = n if matches else n - 1
    assert score.door_recall == pytest.approx(hits / n)
    assert score.door_precision == pytest.approx(hits / n)
    assert score.edge_recall == pytest.approx(hits / n)
    if matches:
        assert score.door_matches[0].position_error == pytest.approx(offset)
        assert score.mean_door_error == pytest.approx(offset / n)
    else:
        assert score.unmatched_passages == (0,)
        assert score.unmatched_doors == (plan.doors[0].id,)


def test_door_width_error() -> None:
    plan = PLANS["paper_floor"]
    doc = _map_from_plan(plan)
    doc["passages"][1]["width"] += 0.15
    score = score_map(doc, Truth.from_plan(plan))
    assert score.door_matches[1].width_error == pytest.approx(0.15)
    assert score.mean_door_width_error == pytest.approx(0.15 / len(plan.doors))


def test_edges_right_and_wrong() -> None:
    plan = PLANS["paper_floor"]
    truth = Truth.from_plan(plan)
    n = len(plan.doors)
    doc = _map_from_plan(plan)
    # Passage 0 read from the other side: still the right edge.
    doc["passages"][0]["from"], doc["passages"][0]["to"] = (
        doc["passages"][0]["to"],
        doc["passages"][0]["from"],
    )
    # Passage 1 at the right place but into the wrong room: a door, not an edge.
    right = {doc["passages"][1]["from"], doc["passages"][1]["to"]}
    doc["passages"][1]["to"] = next(i for i in range(len(plan.rooms)) if i not in right)
    # Passage 2 found but not explored: a door, no edge at all.
    doc["passages"][2]["to"] = None
    score = score_map(doc, truth)
    assert score.door_precision == score.door_recall == 1.0
    assert score.n_edges == n - 1
    assert score.edge_precision == pytest.approx((n - 2) / (n - 1))
    assert score.edge_recall == pytest.approx((n - 2) / n)
    edge_ids = {pid for pid, _ in score.correct_edges}
    assert 0 in edge_ids
    assert 1 not in edge_ids
    assert 2 not in edge_ids


def test_edge_to_an_unmatched_room_is_wrong() -> None:
    plan = PLANS["paper_floor"]
    doc = _map_from_plan(plan)
    door_room = doc["passages"][0]["to"]
    doc["rooms"][door_room]["x"] += 3.0  # now matches nothing
    score = score_map(doc, Truth.from_plan(plan))
    assert door_room in score.unmatched_map_rooms
    assert 0 not in {pid for pid, _ in score.correct_edges}
    assert score.door_recall == 1.0


def test_duplicate_passages() -> None:
    plan = PLANS["paper_floor"]
    n = len(plan.doors)
    doc = _map_from_plan(plan)
    twin = dict(doc["passages"][0], id=100, x=doc["passages"][0]["x"] + 0.05)
    doc["passages"].append(twin)
    score = score_map(doc, Truth.from_plan(plan))
    assert score.duplicate_edges == 1
    # One to one: the twin matches nothing.
    assert score.door_recall == 1.0
    assert score.door_precision == pytest.approx(n / (n + 1))
    assert score.edge_precision == pytest.approx(n / (n + 1))
    assert score.unmatched_passages == (100,)


def test_door_matching_is_optimal_not_greedy() -> None:
    # Passage 0 is nearest door X but also near Y; passage 1 is near X only. Greedy by
    # distance pairs 0–X and leaves 1 alone; the assignment pairs 0–Y and 1–X.
    truth = Truth(
        ("a", "b", "c"),
        tuple(rectangle_polygon(x, 0.0, 1.0, 1.0, 0.0) for x in (0.0, 1.0, 2.0)),
        door_ids=("X", "Y"),
        door_points=np.array([[0.0, 0.0], [0.3, 0.0]]),
        door_rooms=(("a", "b"), ("b", "c")),
        door_widths=np.array([0.9, 0.9]),
    )
    doc = _empty_map()
    doc["rooms"] = [{"id": 0, "x": 0, "y": 0, "width": 1, "height": 1, "theta": 0}]
    doc["passages"] = [
        {"id": k, "from": 0, "to": None, "wall": "top", "offset": 0, "width": 0.9, "x": x, "y": 0}
        for k, x in enumerate((0.1, -0.2))
    ]
    score = score_map(doc, truth)
    assert score.door_recall == 1.0
    assert {(m.passage_id, m.door_id) for m in score.door_matches} == {(0, "Y"), (1, "X")}


# --------------------------------------------------------------------------------------------
# Empty cases and ignored truth


def test_empty_map() -> None:
    plan = PLANS["paper_floor"]
    score = score_map(_empty_map(), Truth.from_plan(plan))
    assert score.room_precision is None
    assert score.room_recall == 0.0
    assert score.door_precision is None
    assert score.door_recall == 0.0
    assert score.edge_precision is None
    assert score.edge_recall == 0.0
    assert score.mean_centre_error is None
    assert score.median_size_error is None
    assert score.mean_door_error is None
    assert score.pose is None
    assert score.error_vs_distance() is None
    out = score.to_dict()
    json.dumps(out, allow_nan=False)
    assert out["room_precision"] is None
    assert out["final_pose_error_corrected"] is None


def test_truth_without_doors_or_rooms() -> None:
    plan = PLANS["empty_room"]
    score = score_map(_map_from_plan(plan), Truth.from_plan(plan))
    assert score.door_recall is None
    assert score.edge_recall is None
    assert score.door_precision is None
    nothing = Truth((), ())
    score = score_map(_map_from_plan(plan), nothing)
    assert score.room_recall is None
    assert score.room_precision == 0.0
    json.dumps(score.to_dict(), allow_nan=False)


def test_subset_ignores_left_out_rooms_and_their_doors() -> None:
    plan = PLANS["paper_floor"]
    truth = Truth.from_plan(plan)
    mask = truth.room_areas() >= 20.0  # keeps the corridor (24 m²), room4, room5, room6
    kept = truth.subset(mask)
    assert kept.room_ids == tuple(r for r, k in zip(truth.room_ids, mask, strict=True) if k)
    assert len(kept.ignored_polygons) == int((~mask).sum())
    assert all(set(pair) <= set(kept.room_ids) for pair in kept.door_rooms)
    assert kept.n_doors + len(kept.ignored_door_points) == truth.n_doors
    score = score_map(_map_from_plan(plan), kept)
    # Rooms and doors the benchmark left out neither help nor hurt.
    assert score.room_precision == score.room_recall == 1.0
    assert score.door_precision == score.door_recall == 1.0
    assert score.edge_precision == score.edge_recall == 1.0
    assert len(score.ignored_map_rooms) == int((~mask).sum())
    assert len(score.ignored_passages) == len(kept.ignored_door_points)
    assert score.unmatched_map_rooms == ()


def _room(i: int, x: float, y: float, width: float, height: float) -> dict[str, Any]:
    return {"id": i, "x": x, "y": y, "width": width, "height": height, "theta": 0.0}


def test_the_legs_of_an_unscored_corridor_are_pieces_not_false_rooms() -> None:
    # An office (kept) beside an L-shaped corridor, 20 m by 12 m with 2 m legs (ignored: no
    # rectangle). The map has the office, the corridor's two legs (IoU with the L 0.67 and
    # 0.33: the first matches it, the second is a piece), a rectangle half in the short leg
    # and half in the open between it and the office, and one far out in the open.
    office = rectangle_polygon(5.0, 6.0, 4.0, 4.0, 0.0)
    corridor = np.array([[0, 0], [20, 0], [20, 2], [2, 2], [2, 12], [0, 12]], dtype=np.float64)
    truth = Truth(("office", "corridor"), (office, corridor)).subset(np.array([True, False]))
    doc = _empty_map()
    doc["rooms"] = [
        _room(0, 5.0, 6.0, 4.0, 4.0),  # the office
        _room(1, 10.0, 1.0, 20.0, 2.0),  # the long leg: matches the corridor
        _room(2, 1.0, 7.0, 2.0, 10.0),  # the short leg: 20 of its 20 m² in the corridor
        _room(3, 2.0, 6.0, 2.0, 2.0),  # x 1-3: half of it in the short leg (x < 2)
        _room(4, 40.0, 40.0, 3.0, 3.0),  # nowhere: a false room
    ]
    score = score_map(doc, truth)
    assert [m.map_id for m in score.matched] == [0]
    assert score.ignored_map_rooms == (1,)
    assert score.piece_map_rooms == (2, 3)
    assert score.unmatched_map_rooms == (4,)
    assert score.room_precision == pytest.approx(1 / 2)
    assert score.strict_room_precision == pytest.approx(1 / 4)
    # Less than half inside: not a piece.
    doc["rooms"][3] = _room(3, 2.2, 6.0, 2.0, 2.0)  # 0.8 of its 2 m width in the leg
    score = score_map(doc, truth)
    assert score.piece_map_rooms == (2,)
    assert score.unmatched_map_rooms == (3, 4)
    assert score.room_precision == pytest.approx(1 / 3)
    assert score.to_dict()["piece_map_rooms"] == [2]


# --------------------------------------------------------------------------------------------
# Pose


def _trajectory_map(n: int = 21) -> tuple[dict[str, Any], np.ndarray]:
    """A straight 20 m run along x; odometry drifts 0.01 m per m sideways, the corrected pose
    sits a constant 0.05 m ahead. Both frames are offset and turned from the world."""
    distance = np.linspace(0.0, 20.0, n)
    true = np.stack([distance - 3.0, np.full(n, 1.0), np.zeros(n)], axis=1)
    odom_to_world = Pose2(-3.0, 1.0, 0.5)
    map_to_world = Pose2(2.0, -1.0, -1.2)
    odom_world = true + np.stack([np.zeros(n), 0.01 * distance, np.full(n, 0.1)], axis=1)
    corrected_world = true + np.array([0.05, 0.0, -0.02])

    def into(frame: Pose2, poses: np.ndarray) -> list[list[float]]:
        inv = frame.inverse()
        return [list((inv @ Pose2(*row)).to_dict().values()) for row in poses]

    doc = _empty_map()
    doc["map_to_world"] = map_to_world.to_dict()
    doc["odom_to_world"] = odom_to_world.to_dict()
    doc["trajectory"] = {
        "distance": distance.tolist(),
        "true": true.tolist(),
        "odom": into(odom_to_world, odom_world),
        "corrected": into(map_to_world, corrected_world),
        "space": [None] * n,
    }
    return doc, distance


def test_pose_errors_of_a_synthetic_trajectory() -> None:
    doc, distance = _trajectory_map()
    score = score_map(doc, Truth((), ()))
    assert score.pose is not None
    np.testing.assert_allclose(score.pose.error_odom, 0.01 * distance, atol=1e-12)
    np.testing.assert_allclose(score.pose.error_corrected, 0.05, atol=1e-12)
    np.testing.assert_allclose(score.pose.heading_error_odom, 0.1, atol=1e-12)
    np.testing.assert_allclose(score.pose.heading_error_corrected, 0.02, atol=1e-12)
    assert score.final_pose_error_odom == pytest.approx(0.2)
    assert score.max_pose_error_odom == pytest.approx(0.2)
    assert score.mean_pose_error_odom == pytest.approx(0.1)
    assert score.final_pose_error_corrected == pytest.approx(0.05)
    assert score.max_pose_error_corrected == pytest.approx(0.05)
    assert score.mean_pose_error_corrected == pytest.approx(0.05)
    out = score.to_dict()
    json.dumps(out, allow_nan=False)
    assert out["final_pose_error_odom"] == pytest.approx(0.2)
    assert len(out["pose"]["error_odom"]) == len(distance)


def test_error_vs_distance_bins() -> None:
    doc, _ = _trajectory_map()  # samples every 1 m from 0 to 20 m
    score = score_map(doc, Truth((), ()))
    bins = score.error_vs_distance(5.0)
    assert bins is not None
    np.testing.assert_allclose(bins.start, [0.0, 5.0, 10.0, 15.0, 20.0])
    assert bins.count.tolist() == [5, 5, 5, 5, 1]
    # Odometry's error grows 0.01 m per m: bin means at 2, 7, 12, 17 and 20 m.
    np.testing.assert_allclose(bins.mean_odom, [0.02, 0.07, 0.12, 0.17, 0.20], atol=1e-12)
    np.testing.assert_allclose(bins.mean_corrected, 0.05, atol=1e-12)
    assert np.all(np.diff(bins.mean_odom) > 0)


def test_error_vs_distance_empty_bins_and_bad_bin() -> None:
    pose = PoseScore.from_arrays(
        [0.0, 1.0, 12.0],
        [[0, 0, 0], [1, 0, 0], [12, 0, 0]],
        [[0.0, 0.0, 0.0], [1.0, 0.5, 0.0], [12.0, 1.0, 0.0]],
        [[0, 0, 0], [1, 0, 0], [12, 0, 0]],
        odom_to_world=Pose2.identity(),
        map_to_world=Pose2.identity(),
    )
    bins = pose.error_vs_distance(5.0)
    assert bins.count.tolist() == [2, 0, 1]
    out = bins.to_dict()
    json.dumps(out, allow_nan=False)
    assert out["mean_odom"] == [pytest.approx(0.25), None, pytest.approx(1.0)]
    for bad in (0.0, -1.0, math.nan, math.inf):
        with pytest.raises(ValueError, match="bin_m"):
            pose.error_vs_distance(bad)


def test_a_room_mapped_too_far_off_to_match_is_still_traced_through_the_trajectory() -> None:
    # Two 4 m rooms side by side; the map puts the second one 3 m off, where it overlaps
    # nothing: no match, but the robot's true track says which room it was.
    truth = Truth(
        ("a", "b"),
        (
            np.array([[0.0, 0.0], [4.0, 0.0], [4.0, 4.0], [0.0, 4.0]]),
            np.array([[4.0, 0.0], [8.0, 0.0], [8.0, 4.0], [4.0, 4.0]]),
        ),
    )
    doc = _empty_map()
    doc["rooms"] = [
        {"id": 0, "x": 2.1, "y": 2.0, "width": 4.0, "height": 4.0, "theta": 0.0},
        {"id": 1, "x": 6.0, "y": 5.0, "width": 4.0, "height": 4.0, "theta": 0.0},
    ]
    # In room a as space 0, in room b as space 1, and one sample outside both rooms.
    true = [[1.0, 1.0, 0.0], [3.0, 2.0, 0.0], [4.0, 6.0, 0.0], [5.0, 2.0, 0.0], [7.0, 3.0, 0.0]]
    doc["trajectory"] = {
        "distance": [0.0, 2.0, 4.0, 6.0, 8.0],
        "true": true,
        "odom": true,
        "corrected": true,
        "space": [0, 0, 1, 1, None],
    }
    doc["odom_to_world"] = {"x": 0.0, "y": 0.0, "theta": 0.0}
    score = score_map(doc, truth)
    assert [m.map_id for m in score.matched] == [0]
    assert score.mean_centre_error == pytest.approx(0.1)
    assert [(i, r) for i, r, _ in score.traced] == [(0, "a"), (1, "b")]
    assert [e for _, _, e in score.traced] == [pytest.approx(0.1), pytest.approx(3.0)]
    assert score.mean_traced_centre_error == pytest.approx(1.55)
    assert score.to_dict()["traced"][1] == [1, "b", pytest.approx(3.0)]
    # The most samples decide: a space seen mostly from room b is traced to b.
    doc["trajectory"]["space"] = [1, 0, 1, 1, 1]
    assert [(i, r) for i, r, _ in score_map(doc, truth).traced] == [(0, "a"), (1, "b")]
    doc["trajectory"]["space"] = [1, 1, 1, 0, 0]
    assert [(i, r) for i, r, _ in score_map(doc, truth).traced] == [(0, "b"), (1, "a")]
    # Without the trajectory's spaces, nothing is traced.
    del doc["trajectory"]["space"]
    score = score_map(doc, truth)
    assert score.traced == ()
    assert score.mean_traced_centre_error is None


def test_coverage_and_recall_of_the_rooms_entered_split_the_recall() -> None:
    # Three 4 m rooms in a row. The robot truly goes through a and b only; the map matches a
    # (entered) and c (seen, never entered) and puts b 3 m off.
    square = np.array([[0.0, 0.0], [4.0, 0.0], [4.0, 4.0], [0.0, 4.0]])
    truth = Truth(("a", "b", "c"), (square, square + [4.0, 0.0], square + [8.0, 0.0]))
    doc = _empty_map()
    doc["rooms"] = [
        {"id": 0, "x": 2.0, "y": 2.0, "width": 4.0, "height": 4.0, "theta": 0.0},
        {"id": 1, "x": 6.0, "y": 5.0, "width": 4.0, "height": 4.0, "theta": 0.0},
        {"id": 2, "x": 10.0, "y": 2.0, "width": 4.0, "height": 4.0, "theta": 0.0},
    ]
    true = [[1.0, 1.0, 0.0], [3.0, 2.0, 0.0], [5.0, 2.0, 0.0], [6.0, 9.0, 0.0]]
    doc["trajectory"] = {
        "distance": [0.0, 2.0, 4.0, 11.0],
        "true": true,
        "odom": true,
        "corrected": true,
    }
    doc["odom_to_world"] = {"x": 0.0, "y": 0.0, "theta": 0.0}
    score = score_map(doc, truth)
    assert sorted(m.truth_id for m in score.matched) == ["a", "c"]
    assert score.room_recall == pytest.approx(2 / 3)
    assert score.entered == ("a", "b")
    assert score.coverage == pytest.approx(2 / 3)
    assert score.entered_recall == pytest.approx(1 / 2)
    out = score.to_dict()
    assert out["entered"] == ["a", "b"] and out["entered_recall"] == pytest.approx(0.5)
    # A track that never comes into a room covers nothing, and says nothing of the rest.
    doc["trajectory"]["true"] = [[20.0, 20.0, 0.0]] * 4
    score = score_map(doc, truth)
    assert score.entered == () and score.coverage == 0.0 and score.entered_recall is None
    # Without a trajectory, neither is known.
    del doc["trajectory"]
    score = score_map(doc, truth)
    assert score.entered == () and score.coverage is None and score.entered_recall is None


def test_missing_or_empty_trajectory_gives_no_pose_metrics() -> None:
    doc = _empty_map()
    assert score_map(doc, Truth((), ())).final_pose_error_odom is None
    doc["trajectory"] = {"distance": [], "true": [], "odom": [], "corrected": []}
    doc["odom_to_world"] = {"x": 0.0, "y": 0.0, "theta": 0.0}
    score = score_map(doc, Truth((), ()))
    assert score.pose is None
    assert score.mean_pose_error_corrected is None


# --------------------------------------------------------------------------------------------
# Bad input


def _set(path: tuple[Any, ...], value: Any) -> Any:
    def mutate(doc: dict[str, Any]) -> None:
        target: Any = doc
        for key in path[:-1]:
            target = target[key]
        if value is KeyError:
            del target[path[-1]]
        else:
            target[path[-1]] = value

    return mutate


@pytest.mark.parametrize(
    ("mutate", "message"),
    [
        (_set(("format",), "roomgraph.floorplan/1"), "format: must be 'roomgraph.map/1'"),
        (_set(("format",), KeyError), "format: required"),
        (_set(("rooms",), KeyError), "rooms: required"),
        (_set(("rooms",), {}), "rooms: must be an array"),
        (_set(("rooms", 0), 3), "rooms[0]: must be an object"),
        (_set(("rooms", 1, "width"), KeyError), "rooms[1].width: required but missing"),
        (_set(("rooms", 1, "width"), -1.0), "rooms[1].width: must be a positive"),
        (_set(("rooms", 0, "x"), math.nan), "rooms[0].x: must be a finite number, got nan"),
        (_set(("rooms", 0, "theta"), "0"), "rooms[0].theta: must be a finite number"),
        (_set(("rooms", 0, "id"), True), "rooms[0].id: must be an integer"),
        (_set(("rooms", 1, "id"), 0), "rooms[1].id: duplicate room id 0"),
        (_set(("rooms", 0, "votes"), -3), "rooms[0].votes: must be >= 0"),
        (_set(("passages",), KeyError), "passages: required"),
        (_set(("passages", 0, "to"), 77), "passages[0].to: unknown room 77"),
        (_set(("passages", 0, "from"), None), "passages[0].from: must be an integer"),
        (_set(("passages", 0, "to"), KeyError), "passages[0].to: required but missing"),
        (_set(("passages", 0, "wall"), "up"), "passages[0].wall: must be one of"),
        (_set(("passages", 0, "y"), math.inf), "passages[0].y: must be a finite number"),
        (_set(("passages", 1, "id"), 0), "passages[1].id: duplicate passage id 0"),
        (_set(("map_to_world",), KeyError), "map_to_world: required"),
        (_set(("map_to_world", "theta"), KeyError), "map_to_world.theta: required"),
        (_set(("map_to_world", "x"), None), "map_to_world.x: must be a finite number"),
        (_set(("options",), []), "options: must be an object"),
        (_set(("odom_to_world",), KeyError), "odom_to_world: required"),
        (_set(("trajectory", "odom"), KeyError), "trajectory.odom: required but missing"),
        (_set(("trajectory", "true", 3), [1.0, 2.0]), "trajectory.true[3]: must hold 3 numbers"),
        (_set(("trajectory", "odom", 2, 1), math.nan), "trajectory.odom[2][1]: must be a finite"),
        (_set(("trajectory", "distance", 4), -1.0), "trajectory.distance[4]: must be >= 0"),
        (_set(("trajectory", "corrected"), [[0, 0, 0]]), "trajectory.corrected: has 1 samples"),
        (_set(("trajectory", "space"), [0, 1]), "trajectory.space: has 2 samples"),
        (_set(("trajectory", "space"), {}), "trajectory.space: must be an array"),
        (_set(("trajectory", "space", 3), 1.5), "trajectory.space[3]: must be an integer"),
    ],
)
def test_bad_map_names_the_path(mutate: Any, message: str) -> None:
    plan = PLANS["paper_floor"]
    doc = _map_from_plan(plan)
    traj, _ = _trajectory_map()
    doc["trajectory"] = traj["trajectory"]
    doc["odom_to_world"] = traj["odom_to_world"]
    score_map(doc, Truth.from_plan(plan))  # valid before the change
    mutate(doc)
    with pytest.raises(ValueError, match=re.escape(message)):
        score_map(doc, Truth.from_plan(plan))


def test_bad_arguments() -> None:
    plan = PLANS["empty_room"]
    truth = Truth.from_plan(plan)
    doc = _map_from_plan(plan)
    with pytest.raises(ValueError, match=r"\$: must be an object"):
        score_map([], truth)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="truth must be a Truth"):
        score_map(doc, plan)  # type: ignore[arg-type]
    for bad in (0.0, 1.5, math.nan):
        with pytest.raises(ValueError, match="iou_threshold"):
            score_map(doc, truth, iou_threshold=bad)
    with pytest.raises(ValueError, match="door_tolerance"):
        score_map(doc, truth, door_tolerance=-0.1)


def test_truth_validation() -> None:
    square = rectangle_polygon(0.0, 0.0, 1.0, 1.0, 0.0)
    with pytest.raises(ValueError, match="room_ids must be unique"):
        Truth(("a", "a"), (square, square))
    with pytest.raises(ValueError, match="1 room_ids but 2 room_polygons"):
        Truth(("a",), (square, square))
    with pytest.raises(ValueError, match=r"room_polygons\[0\]: polygon has zero area"):
        Truth(("a",), (np.zeros((3, 2)),))
    with pytest.raises(ValueError, match=r"door_rooms\[0\]: must be two ids"):
        Truth(("a",), (square,), ("d",), np.zeros((1, 2)), (("a", "b"),), np.ones(1))
    with pytest.raises(ValueError, match="door_widths must be positive"):
        Truth(
            ("a", "b"), (square, square + 1), ("d",), np.zeros((1, 2)), (("a", "b"),), np.zeros(1)
        )
    with pytest.raises(ValueError, match="room_mask must be 1 booleans"):
        Truth(("a",), (square,)).subset([1])
    with pytest.raises(ValueError, match="plan must be a FloorPlan"):
        Truth.from_plan({"rooms": []})  # type: ignore[arg-type]
    clockwise = Truth(("a",), (square[::-1],))
    assert polygon_area(clockwise.room_polygons[0], signed=True) == pytest.approx(1.0)
    assert clockwise.is_rectangle(0)
    with pytest.raises(ValueError):
        clockwise.room_polygons[0][0, 0] = 5.0  # read-only
