"""Exploration end to end: every built-in plan, determinism, the event stream, budgets."""

from __future__ import annotations

import itertools
import json
import math
import statistics
from collections.abc import Generator
from typing import Any

import numpy as np
import pytest

from core.events import EVENT_KINDS, Event
from core.explorer import MAX_STEP_DEPTH, ExploreOptions, Explorer, SideOpening, _swept_clear
from core.floorplan import FloorPlan, builtin_plan, builtin_plans
from core.geometry import Pose2, wrap_angle
from core.mapper import Passage, Space
from core.metrics import Truth, score_map


@pytest.mark.parametrize("name", sorted(builtin_plans()))
def test_every_builtin_plan_is_explored_to_the_end(name: str) -> None:
    plan = builtin_plan(name)
    explorer = Explorer.from_plan(plan, ExploreOptions(seed=1))
    kinds = []
    previous = -1
    while (event := explorer.step()) is not None:
        assert event.seq == previous + 1
        previous = event.seq
        kinds.append(event.kind)
    assert explorer.reason == "explored"
    assert kinds[-1] == "done" and set(kinds) <= set(EVENT_KINDS)
    assert {"pose", "readings", "room_fitted", "phase"} <= set(kinds)
    m = explorer.map_dict()
    json.dumps(m, allow_nan=False)  # no NaN or infinity anywhere
    assert m["format"] == "roomgraph.map/1"
    # The map origin and its axes, exactly: coordinates are written to the micrometre, so a
    # frame change's rounding (1.5e-16) does not show.
    assert (m["rooms"][0]["x"], m["rooms"][0]["y"], m["rooms"][0]["theta"]) == (0.0, 0.0, 0.0)
    for item in [*m["rooms"], *m["passages"]]:
        for key in ("x", "y", "width"):
            assert item[key] == round(item[key], 6) and str(item[key]) != "-0.0"
    score = score_map(m, Truth.from_plan(plan))
    assert score.room_recall > 0 and score.room_precision is not None
    # Every sample says which space the robot was in; every room is traced to its true room,
    # and a room that matched is traced to the room it matched, at the same centre error.
    spaces = m["trajectory"]["space"]
    assert len(spaces) == len(m["trajectory"]["distance"])
    assert {s for s in spaces if s is not None} == {r["id"] for r in m["rooms"]}
    traced = {i: (room, error) for i, room, error in score.traced}
    assert set(traced) == {r["id"] for r in m["rooms"]}
    for match in score.matched:
        assert traced[match.map_id] == (match.truth_id, pytest.approx(match.centre_error))


def test_the_same_seed_replays_bit_for_bit() -> None:
    plan = builtin_plan("paper_floor")
    runs = []
    for _ in range(2):
        explorer = Explorer.from_plan(plan, ExploreOptions(seed=5))
        events = [e.to_dict() for e in iter(explorer.step, None)]
        runs.append((events, explorer.map_dict()))
    assert runs[0] == runs[1]
    other = Explorer.from_plan(plan, ExploreOptions(seed=6))
    other.run()
    assert other.map_dict()["trajectory"] != runs[0][1]["trajectory"]


def test_payloads_read_late_report_the_moment_of_their_event() -> None:
    # Readings and pose payloads are built on first read; read at the end of the run, they
    # must say what they said when read at once (the pose, the points, the space of then).
    plan = builtin_plan("office_corridor")
    at_once = Explorer.from_plan(plan, ExploreOptions(seed=2, max_events=3000))
    now = [e.to_dict() for e in iter(at_once.step, None)]
    late_explorer = Explorer.from_plan(plan, ExploreOptions(seed=2, max_events=3000))
    late = list(iter(late_explorer.step, None))
    kinds = {e.kind for e in late}
    assert {"pose", "readings", "pose_corrected", "room_fitted"} <= kinds
    assert [e.to_dict() for e in late] == now


def test_pose_correction_keeps_the_pose_error_below_odometry() -> None:
    # Measured over four seeds on the paper's floor: the corrected pose ends within a
    # fraction of the odometry error (odometry drifts by metres over ~100 m).
    odom, corrected = [], []
    for seed in range(4):
        explorer = Explorer.from_plan(builtin_plan("paper_floor"), ExploreOptions(seed=seed))
        explorer.run()
        errors = explorer.pose_errors()
        odom.append(errors["odometry"])
        corrected.append(errors["corrected"])
    assert statistics.median(odom) > 1.0
    assert statistics.median(corrected) < 0.5 * statistics.median(odom)


def test_the_step_budget_stops_the_exploration() -> None:
    explorer = Explorer.from_plan(builtin_plan("large_floor"), ExploreOptions(max_events=50))
    assert explorer.run() == 50
    assert explorer.done and explorer.reason == "budget"
    assert explorer.step() is None


def test_snapshot_is_json_and_says_where_everything_is() -> None:
    explorer = Explorer.from_plan(builtin_plan("empty_room"), ExploreOptions(seed=2))
    for _ in range(40):
        explorer.step()
    snap = explorer.snapshot()
    json.dumps(snap, allow_nan=False)
    assert snap["seq"] == 40
    assert set(snap["poses"]) == {"true", "odom", "corrected"}
    assert snap["pose_error"]["odometry"] >= 0


@pytest.mark.parametrize(
    ("field", "value", "message"),
    [
        ("seed", -1, "seed must be"),
        ("anchors", "yes", "anchors must be"),
        ("open_ends", 1, "open_ends must be true or false"),
        ("sonar_noise", 0.9, "sonar_noise must be in"),
        ("max_events", 0, "max_events must be"),
        ("cell", float("nan"), "cell must be in"),
    ],
)
def test_bad_options_are_refused(field: str, value: object, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        ExploreOptions(**{field: value})  # type: ignore[arg-type]


def test_constant_depth_runs_are_walls_seen_square_on() -> None:
    from core.explorer import constant_depth_runs

    inf = float("inf")
    ranges = np.array([2.0, 2.01, 1.99, 2.0, inf, 3.0, 1.0, 1.005, 0.995, inf, 5.0, 5.05])
    # The sweep is a circle read from its first gap on: 3.0 alone, 1.0 three times, 5.0 and
    # 5.05 (within 2 % of 5 m) only twice, then 2.0 four times (within the 2 cm floor).
    runs = [r.tolist() for r in constant_depth_runs(ranges)]
    assert runs == [[6, 7, 8], [0, 1, 2, 3]]
    assert constant_depth_runs(np.full(5, inf)) == []


@pytest.mark.parametrize("name", ["empty_room", "rotated", "paper_floor"])
def test_the_map_is_placed_through_the_start_sweep(name: str) -> None:
    # Drift while the first space is explored moves its rectangle against the start; the
    # sweep fired at the start puts it back. Measured, mean room centre error over seeds
    # 0-2: empty_room 0.43 (its rectangle fitted 0.5 m too tall), 0.01, 0.13 m; rotated
    # 0.11, 0.05, 0.08 m; paper_floor 0.16, 0.17, 0.07 m. Without the registration,
    # empty_room reached 0.48 m on seed 3 and paper_floor 0.24-0.31 m on seeds 0-4.
    plan = builtin_plan(name)
    errors = []
    for seed in range(3):
        explorer = Explorer.from_plan(plan, ExploreOptions(seed=seed))
        explorer.run()
        score = score_map(explorer.map_dict(), Truth.from_plan(plan))
        assert score.mean_centre_error is not None
        errors.append(score.mean_centre_error)
    assert statistics.median(errors) < 0.2, errors


def test_a_door_in_a_short_end_wall_places_the_space_beyond_it() -> None:
    # office_corridor's two corridors meet at a fire door, 1 m wide in the middle of the 2 m
    # end walls. From inside the east corridor, the wall following saw the door's opening
    # cut by the side's end, and anchoring on it alone put the east corridor, and the six
    # offices placed through it, 0.14 m (seed 2) and 0.23 m (seed 4) off the west one
    # across the corridors. The door's place as the first sweep past it saw it now counts
    # too. Measured on seeds 0-5: 0.04, 0.04, 0.06, 0.06, 0.13 and 0.06 m.
    plan = builtin_plan("office_corridor")
    true = Truth.from_plan(plan)
    truth = dict(zip(true.room_ids, true.room_centroids(), strict=True))
    across = []
    for seed in range(6):
        explorer = Explorer.from_plan(plan, ExploreOptions(seed=seed))
        explorer.run()
        result = explorer.map_dict()
        score = score_map(result, true)
        to_world = Pose2.from_dict(result["map_to_world"])
        rooms = {r["id"]: r for r in result["rooms"]}
        off = {}
        for m in score.matched:
            if m.truth_id in ("corridor_w", "corridor_e"):
                centre = to_world @ Pose2(rooms[m.map_id]["x"], rooms[m.map_id]["y"], 0.0)
                off[m.truth_id] = centre.y - truth[m.truth_id][1]
        assert len(off) == 2, (seed, off)
        across.append(abs(off["corridor_e"] - off["corridor_w"]))
    assert statistics.median(across) < 0.08, across
    assert max(across) < 0.15, across


def test_points_no_rectangle_stands_out_in_are_no_fit_not_a_crash(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    # office_b_furnitures seed 1 once ended in an error: a furnished room, a side set aside
    # as seen through, and the refit's accumulator too flat to search. A fit that finds no
    # rectangle is no fit, as with too few points. Here the search budget is cut so that
    # any fit gives up.
    explorer = Explorer.from_plan(builtin_plan("empty_room"), ExploreOptions(seed=0))
    room = np.random.default_rng(0).uniform(-3, 3, size=(400, 2))
    assert explorer._fit([room], 0) is not None
    monkeypatch.setattr("core.hough.SCORE_BUDGET", 10)
    assert explorer._fit([room], 0) is None


def test_furniture_in_a_row_is_not_taken_for_a_wall() -> None:
    # In the cluttered lab (8 × 6 m) a table and a cupboard along y ≈ 4-5 echo like a wall
    # nearer than the real one at y = 6: fitted to everything, the lab came out 3.75 m tall
    # on seed 0 and the strip behind the furniture became a room of its own. The side seen
    # through is set aside. Measured, seeds 0-9: both rooms matched on every seed, the lab's
    # height within 0.15 m on nine; on seed 2 the first space's rectangle turned 3° off
    # during the scans, the table's edge then lined up with no wall, and the lab came out
    # 1.65 m short.
    #
    # In the store (5 × 6 m) a 3 m cupboard stands 0.25 m before the top wall, a metre free
    # at each end: its face out-votes the stretches of wall seen past its ends, and the
    # store came out 0.75-0.8 m short on every seed. A wall close behind a side now moves
    # the side out onto it. Measured, seeds 0-5: the store's height within 0.05 m on each.
    plan = builtin_plan("cluttered")
    errors = []
    store = []
    for seed in range(6):
        explorer = Explorer.from_plan(plan, ExploreOptions(seed=seed))
        explorer.run()
        score = score_map(explorer.map_dict(), Truth.from_plan(plan))
        assert score.room_recall == 1.0 and score.room_precision == 1.0, seed
        lab = next(m for m in score.matched if m.truth_id == "lab")
        errors.append(lab.height_error)
        store.append(next(m for m in score.matched if m.truth_id == "store").height_error)
    assert sum(e < 0.4 for e in errors) >= 5, errors
    assert statistics.median(errors) < 0.1, errors
    assert max(store) < 0.15, store


def test_a_scan_target_never_lies_back_through_the_entry_wall() -> None:
    # Two rooms joined by a 2 m door in the wall y = 0; the robot has just come through it
    # into the lower room (mapper frame = where it stands, 0.6 m below the door). The top
    # wall is not yet seen, so scan targets are pushed toward it, and through a door that
    # wide a straight leg to most of them would be free: none may lie on the door's far side.
    plan = FloorPlan.from_dict(
        {
            "format": "roomgraph.floorplan/1",
            "name": "two rooms, a wide door",
            "rooms": [
                {"id": "upper", "x": 0.0, "y": 2.5, "width": 6.0, "height": 5.0, "theta": 0.0},
                {"id": "lower", "x": 0.0, "y": -2.55, "width": 6.0, "height": 5.0, "theta": 0.0},
            ],
            "doors": [
                {"id": "d", "between": ["upper", "lower"], "x": 0.0, "y": -0.025, "width": 2.0}
            ],
            "obstacles": [],
            "start": {"x": 0.0, "y": -0.65, "theta": 0.0},
        }
    )
    explorer = Explorer.from_plan(plan, ExploreOptions(seed=0))
    lower = Space(0, 0.0, -1.9, 0.0, 6.0, 5.0, supported=(True, False, True, True))
    door, into_lower = np.array([0.0, 0.6]), np.array([0.0, -1.0])
    explorer._beyond = (door, into_lower)
    targets = [explorer._scan_target(lower) for _ in range(40)]
    assert all(t is not None for t in targets)
    depth = np.array([float((t - door) @ into_lower) for t in targets if t is not None])
    assert depth.min() >= 0.7  # at least the scan margin inside the room


def test_every_anchored_space_shares_the_first_spaces_axes() -> None:
    # A space's rectangle fitted a degree or two off the shared axes is the robot's heading
    # error, which wall following then keeps: the space, what was seen in it and the robot's
    # belief are turned back together. Left turned, the doors placed on a 12 m corridor
    # were 0.15-0.45 m off along it (large_floor seed 0), and so was every room behind them.
    plan = builtin_plan("paper_floor")
    explorer = Explorer.from_plan(plan, ExploreOptions(seed=0))
    turns = []
    for event in iter(explorer.step, None):
        reason = event.data.get("reason") if event.kind == "pose_corrected" else None
        if reason == "space turned onto the shared axes":
            turns.append(event.data["after"]["theta"] - event.data["before"]["theta"])
    m = explorer.map_dict()
    assert len(m["rooms"]) == 7
    for room in m["rooms"]:
        assert abs(room["theta"]) < 1e-9, room  # the map's axes are the first space's
    assert any(abs(t) > np.radians(0.4) for t in turns)  # some space was turned back
    score = score_map(m, Truth.from_plan(plan))
    assert score.median_centre_error is not None and score.median_centre_error < 0.2


def _two_rooms_side_by_side(obstacles: list[dict[str, float]]) -> FloorPlan:
    # West (8 × 2 m) and east rooms joined by a 0.9 m door in the wall x = 8, at y = 1;
    # the robot follows the west room's bottom wall eastward, 0.4 m from it.
    return FloorPlan.from_dict(
        {
            "format": "roomgraph.floorplan/1",
            "name": "two rooms side by side",
            "rooms": [
                {"id": "west", "x": 4.0, "y": 1.0, "width": 8.0, "height": 2.0, "theta": 0.0},
                {"id": "east", "x": 10.05, "y": 1.0, "width": 4.0, "height": 2.0, "theta": 0.0},
            ],
            "doors": [{"id": "d", "between": ["west", "east"], "x": 8.05, "y": 1.0, "width": 0.9}],
            "obstacles": obstacles,
            "start": {"x": 7.4, "y": 0.4, "theta": 0.0},
        }
    )


def _run_generator(steps: Any) -> Any:
    """Drive a generator of events to its end; its return value."""
    while True:
        try:
            next(steps)
        except StopIteration as stop:
            return stop.value


def _detour_from_start(plan: FloorPlan) -> tuple[bool, float]:
    """Run the detour from the plan's start along +x in the west room: (done, true x)."""
    explorer = Explorer.from_plan(plan, ExploreOptions(seed=0))
    start = plan.start
    west = Space(0, 4.0 - start.x, 1.0 - start.y, 0.0, 8.0, 2.0)  # mapper frame: the start's
    done = _run_generator(explorer._detour(west, 0.0))
    return bool(done), explorer.state.true.x


def test_a_detour_at_the_end_of_a_space_does_not_go_through_the_door_beside_it() -> None:
    # Blocked by the end wall 0.6 m ahead with the front sonar looking through the door,
    # the way around "the obstacle" (0.6 m inward, 1 m on, back) leads through that door:
    # on large_floor seed 3 it took the robot out of a corridor into the space it came from,
    # which it then took for the corridor, and the exploration stalled there.
    done, x = _detour_from_start(_two_rooms_side_by_side([]))
    assert not done and x < 8.0 - 0.25


def test_a_detour_goes_around_an_obstacle_inside_the_space() -> None:
    # The same robot 3 m before the end wall, a box on its line: it goes around it.
    plan = FloorPlan.from_dict(
        {
            **_two_rooms_side_by_side([]).to_dict(),
            "obstacles": [{"x": 5.0, "y": 0.3, "width": 0.4, "height": 0.6, "theta": 0.0}],
            "start": {"x": 4.4, "y": 0.4, "theta": 0.0},
        }
    )
    done, x = _detour_from_start(plan)
    assert done and 5.2 < x < 8.0 - 0.25


def test_a_robot_stopped_against_a_jamb_may_drive_away_from_it_but_not_nearer() -> None:
    # 1 cm more than its radius from the wall x = 8, above the door: less than the clearance
    # a path must keep. Every way out was refused, and a wall-following loop begun there
    # ended each side at once.
    plan = FloorPlan.from_dict(
        {**_two_rooms_side_by_side([]).to_dict(), "start": {"x": 7.74, "y": 1.6, "theta": 0.0}}
    )
    explorer = Explorer.from_plan(plan, ExploreOptions(seed=0))
    here = np.zeros(2)  # the start, in the mapper frame
    assert explorer._segment_free(here, np.array([-1.0, 0.0]))  # west, away from it
    assert explorer._segment_free(here, np.array([-0.5, -0.5]))
    assert not explorer._segment_free(here, np.array([0.05, 0.0]))  # into it
    assert not explorer._segment_free(here, np.array([0.0, 0.35]))  # into the top wall


def _hall_with_a_cupboard() -> FloorPlan:
    # A 10 × 6 m hall and a side room, joined by a door in the wall x = 10 at y = 4.6; a
    # cupboard 0.7 m deep stands against that wall before the door (y 2.0 to 3.2).
    return FloorPlan.from_dict(
        {
            "format": "roomgraph.floorplan/1",
            "name": "a hall with a cupboard against the wall",
            "rooms": [
                {"id": "hall", "x": 5.0, "y": 3.0, "width": 10.0, "height": 6.0, "theta": 0.0},
                {"id": "side", "x": 12.15, "y": 3.0, "width": 4.2, "height": 6.0, "theta": 0.0},
            ],
            "doors": [{"id": "d", "between": ["hall", "side"], "x": 10.05, "y": 4.6, "width": 0.9}],
            "obstacles": [{"x": 9.65, "y": 2.6, "width": 0.7, "height": 1.2, "theta": 0.0}],
            "start": {"x": 3.0, "y": 2.0, "theta": 0.0},
        }
    )


@pytest.mark.parametrize("seed", range(4))
def test_the_wall_follower_goes_around_a_cupboard_and_finds_the_door_past_it(seed: int) -> None:
    # Its front sonar finds the cupboard at the follow distance, 4 m before the corner the
    # fit saw: a step in the wall, gone around, and the side goes on past it, back on the
    # follow line, where the door is. Taking the cupboard for the corner, the robot crossed
    # the hall instead and never found the door (0 of these 4 seeds).
    plan = _hall_with_a_cupboard()
    explorer = Explorer.from_plan(plan, ExploreOptions(seed=seed))
    explorer.run()
    score = score_map(explorer.map_dict(), Truth.from_plan(plan))
    assert score.room_recall == 1.0 and score.room_precision == 1.0
    assert score.door_recall == 1.0
    assert score.median_centre_error is not None and score.median_centre_error < 0.2


def test_a_face_longer_than_a_step_is_the_next_wall() -> None:
    # Facing the top wall of the hall 0.6 m away, the face to follow runs on for metres: no
    # step, and the robot stops within the deepest step it goes around.
    plan = FloorPlan.from_dict({**_hall_with_a_cupboard().to_dict(), "obstacles": []})
    plan = FloorPlan.from_dict({**plan.to_dict(), "start": {"x": 6.0, "y": 5.4, "theta": 1.5708}})
    explorer = Explorer.from_plan(plan, ExploreOptions(seed=0))
    start = explorer.state.true
    done = _run_generator(explorer._step_around(0.0, 0.4, []))  # ahead, in the start's frame
    assert done is False
    moved = explorer.state.true.distance_to(start)
    assert 1.0 < moved <= MAX_STEP_DEPTH + 0.15


def _corridor_ending_in_a_door() -> FloorPlan:
    # A corridor 8 × 2 m whose west end wall (x = 0) has a 1 m door into a side corridor
    # 2 × 6 m; the robot starts 1 m from that wall, level with the door.
    return FloorPlan.from_dict(
        {
            "format": "roomgraph.floorplan/1",
            "name": "a corridor ending in a door",
            "rooms": [
                {"id": "south", "x": 4.0, "y": 1.0, "width": 8.0, "height": 2.0, "theta": 0.0},
                {"id": "west", "x": -1.1, "y": 3.0, "width": 2.0, "height": 6.0, "theta": 0.0},
            ],
            "doors": [
                {"id": "d", "between": ["south", "west"], "x": -0.05, "y": 1.0, "width": 1.0}
            ],
            "obstacles": [],
            "start": {"x": 1.0, "y": 1.0, "theta": 0.0},
        }
    )


def test_a_door_the_robot_got_nowhere_near_is_tried_again_after_it_backs_out(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    # The first try at the door reaches none of its approaches (as when the robot stands
    # wedged in a doorway it believes a metre away): that is not the door's fault. The
    # robot backs out the way a sweep reads farthest, fixes its pose, and tries it again
    # later; before, the door was marked impassable at once and the room behind it lost.
    plan = _corridor_ending_in_a_door()
    explorer = Explorer.from_plan(plan, ExploreOptions(seed=0))
    real = Explorer._traverse
    tries: list[tuple[int, int]] = []  # (passage, event seq) of each queued try

    def wedged_once(
        self: Explorer, passage: Passage, forward: bool, relocalise: bool = True
    ) -> Generator[Event, None, bool]:
        if forward and relocalise:
            tries.append((passage.id, self.seq))
        if len(tries) == 1:
            self._approached = False
            return False
        return (yield from real(self, passage, forward, relocalise))

    monkeypatch.setattr(Explorer, "_traverse", wedged_once)
    events = []
    while (event := explorer.step()) is not None:
        events.append(event)
    assert len(tries) >= 2 and tries[0][0] == tries[1][0]
    between = [e for e in events if tries[0][1] <= e.seq < tries[1][1]]
    assert any(e.kind == "readings" and e.data["sonars"] == "sweep" for e in between)
    result = explorer.map_dict()
    assert [p["to"] is not None for p in result["passages"]] == [True]
    assert score_map(result, Truth.from_plan(plan)).room_recall == 1.0


def test_a_way_back_that_got_nowhere_near_its_door_is_tried_again_after_backing_out(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    # Going back through a door already mapped, to try the next one from the corridor, the
    # robot reaches none of the door's approaches once. Before the next door is tried again,
    # it backs out the way a sweep reads farthest: wedged, every later try had failed the same
    # way, and after three the doors beyond were dropped.
    plan = _two_doors_a_metre_apart()
    explorer = Explorer.from_plan(plan, ExploreOptions(seed=0))
    real = Explorer._traverse
    back: list[int] = []  # event seq of each try at a door from its far side

    def wedged_once(
        self: Explorer, passage: Passage, forward: bool, relocalise: bool = True
    ) -> Generator[Event, None, bool]:
        if not forward and relocalise:
            back.append(self.seq)
            if len(back) == 1:
                self._approached = False
                return False
        return (yield from real(self, passage, forward, relocalise))

    monkeypatch.setattr(Explorer, "_traverse", wedged_once)
    events = []
    while (event := explorer.step()) is not None:
        events.append(event)
    assert len(back) >= 2
    between = [e for e in events if back[0] <= e.seq < back[1]]
    assert any(e.kind == "readings" and e.data["sonars"] == "sweep" for e in between)
    result = explorer.map_dict()
    assert [p["to"] is not None for p in result["passages"]] == [True, True]
    assert score_map(result, Truth.from_plan(plan)).room_recall == 1.0


@pytest.mark.parametrize("seed", range(3))
def test_scans_stay_on_this_side_of_a_door_the_first_sweep_looked_through(seed: int) -> None:
    # The first sweep reads through the door to the side corridor's far wall: the west side
    # of the first rectangle is unseen but there. A scan position pushed past it, toward
    # walls out of range, would be in the other corridor, and the first space a mix of both.
    plan = _corridor_ending_in_a_door()
    explorer = Explorer.from_plan(plan, ExploreOptions(seed=seed))
    xs = []
    while (event := explorer.step()) is not None:
        if event.kind == "phase" and event.data["phase"] != "scan":
            break
        xs.append(explorer.state.true.x)
    assert len(xs) > 10 and min(xs) > 0.25  # never nearer the west wall than the radius
    explorer.run()
    score = score_map(explorer.map_dict(), Truth.from_plan(plan))
    assert score.room_recall == 1.0 and score.room_precision == 1.0
    assert score.median_centre_error is not None and score.median_centre_error < 0.2


def _plan(
    name: str,
    rooms: list[dict[str, Any]],
    doors: list[dict[str, Any]],
    start: tuple[float, float, float],
) -> FloorPlan:
    """A floor plan without obstacles from its rooms and doors, the robot at ``start``."""
    return FloorPlan.from_dict(
        {
            "format": "roomgraph.floorplan/1",
            "name": name,
            "rooms": rooms,
            "doors": doors,
            "obstacles": [],
            "start": dict(zip(("x", "y", "theta"), start, strict=True)),
        }
    )


def _two_doors_a_metre_apart() -> FloorPlan:
    # A corridor 10 × 1.6 m; above it, behind a 0.1 m wall, two rooms, each by a 0.8 m door,
    # the doors' centres 1.8 m apart (1 m of wall between them). The robot starts in the
    # corridor.
    return _plan(
        "two doors a metre apart",
        [
            {"id": "c", "x": 5.0, "y": 0.8, "width": 10.0, "height": 1.6, "theta": 0.0},
            {"id": "a", "x": 2.225, "y": 3.7, "width": 4.45, "height": 4.0, "theta": 0.0},
            {"id": "b", "x": 7.275, "y": 3.7, "width": 5.45, "height": 4.0, "theta": 0.0},
        ],
        [
            {"id": "da", "between": ["c", "a"], "x": 3.5, "y": 1.65, "width": 0.8},
            {"id": "db", "between": ["c", "b"], "x": 5.3, "y": 1.65, "width": 0.8},
        ],
        (8.0, 0.8, 0.0),
    )


def test_a_door_is_looked_for_from_beside_its_wall_not_from_a_neighbouring_door() -> None:
    # Before going through a mapped door the robot finds it again with the side sonar,
    # driving along its wall from a metre and a half before it. That start stood in front of
    # the other door: the side sonar saw no wall there, the robot drove to the wall to
    # follow, through that door, and the try failed. So seeds 0-9 went through both doors on
    # 4 of 10 seeds; the run now starts short of the other door (10 of 10).
    plan = _two_doors_a_metre_apart()
    both = 0
    for seed in range(10):
        explorer = Explorer.from_plan(plan, ExploreOptions(seed=seed))
        explorer.run()
        result = explorer.map_dict()
        score = score_map(result, Truth.from_plan(plan))
        through = sum(p["to"] is not None for p in result["passages"])
        both += through == 2 and len(score.matched) == 3
    assert both >= 9


def test_a_side_ends_where_an_open_end_leads_into_a_space_already_mapped() -> None:
    # A corridor (x 0 to 12, y 0 to 2) opens at its east end onto a mapped cross corridor
    # (x 12.1 to 14.1); a door across it, level with the follow line, leads into a room. The
    # robot follows the corridor's bottom wall east, 0.6 m from it. It stops at the mouth:
    # driving on along the line, it went through the door and round the room beyond.
    plan = _plan(
        "a corridor open onto a cross corridor",
        [
            {"id": "A", "x": 6.0, "y": 1.0, "width": 12.0, "height": 2.0, "theta": 0.0},
            {"id": "B", "x": 13.1, "y": 1.0, "width": 2.0, "height": 10.0, "theta": 0.0},
            {"id": "C", "x": 16.2, "y": 1.0, "width": 4.0, "height": 6.0, "theta": 0.0},
        ],
        [
            {"id": "ab", "between": ["A", "B"], "x": 12.05, "y": 1.0, "width": 1.9},
            {"id": "bc", "between": ["B", "C"], "x": 14.15, "y": 0.6, "width": 0.9},
        ],
        (8.0, 0.6, 0.0),
    )
    explorer = Explorer.from_plan(plan, ExploreOptions(seed=0))
    # The mapper frame is the start pose; B is mapped, A is being followed (its east end,
    # the open mouth, unseen).
    cross = Space(id=0, x=5.1, y=0.4, theta=0.0, width=2.0, height=10.0)
    explorer.map = explorer.map.with_space(cross)
    corridor = Space(
        id=1,
        x=-2.0,
        y=0.4,
        theta=0.0,
        width=12.0,
        height=2.0,
        supported=(False, True, True, True),
    )
    _run_generator(explorer._follow_side(corridor, "bottom", 0.0, [], []))
    assert 11.0 < explorer.state.true.x < 12.1


def test_a_scan_position_past_an_unseen_side_is_not_reached_through_a_door() -> None:
    # A 4 × 3 m room whose east side the fit did not see; in that wall, a 1.2 m door into
    # a second room. Scan positions are pushed 1 m past an unseen side (a corridor running
    # on out of range), but the way there through the door is too narrow to count.
    plan = FloorPlan.from_dict(
        {
            "format": "roomgraph.floorplan/1",
            "name": "a room and a door in its unseen side",
            "rooms": [
                {"id": "a", "x": 2.0, "y": 1.5, "width": 4.0, "height": 3.0, "theta": 0.0},
                {"id": "b", "x": 6.05, "y": 1.5, "width": 3.9, "height": 3.0, "theta": 0.0},
            ],
            "doors": [{"id": "d", "between": ["a", "b"], "x": 4.05, "y": 1.5, "width": 1.2}],
            "obstacles": [],
            "start": {"x": 2.0, "y": 1.5, "theta": 0.0},
        }
    )
    room = Space(
        id=0, x=0.0, y=0.0, theta=0.0, width=4.0, height=3.0, supported=(False, True, True, True)
    )
    beyond = 0
    for seed in range(10):
        explorer = Explorer.from_plan(plan, ExploreOptions(seed=seed))
        for _ in range(5):
            target = explorer._scan_target(room)
            beyond += int(target is not None and target[0] > 2.0)
    assert beyond == 0
    # Without the door's wall, the same push goes out past the side.
    plan = FloorPlan.from_dict(
        {
            **plan.to_dict(),
            "rooms": [{"id": "a", "x": 4.0, "y": 1.5, "width": 8.0, "height": 3.0, "theta": 0.0}],
            "doors": [],
        }
    )
    explorer = Explorer.from_plan(plan, ExploreOptions(seed=0))
    target = explorer._scan_target(room)
    assert target is not None and target[0] == pytest.approx(3.0)


def _box_plan(width: float, height: float, start: tuple[float, float]) -> FloorPlan:
    """One closed ``width`` × ``height`` m room, its south-west corner at the origin, the
    robot at ``start`` facing east."""
    return FloorPlan.from_dict(
        {
            "format": "roomgraph.floorplan/1",
            "name": "one room",
            "rooms": [
                {"id": "r", "x": width / 2, "y": height / 2, "width": width, "height": height}
            ],
            "doors": [],
            "obstacles": [],
            "start": {"x": start[0], "y": start[1], "theta": 0.0},
        }
    )


def _one_room() -> tuple[Explorer, Space]:
    """An explorer (seed 0) at the start of a 6 × 4 m room with no door, and the room's
    rectangle in the mapper frame (whose origin is the start, 2 m in from the west wall and
    1.5 m up from the south one)."""
    plan = _box_plan(6.0, 4.0, (2.0, 1.5))
    return Explorer.from_plan(plan, ExploreOptions(seed=0)), Space(0, 1.0, 0.5, 0.0, 6.0, 4.0)


def test_a_sweep_puts_back_a_robot_lost_by_most_of_a_metre() -> None:
    # After every try at a door failed, the robot sweeps: the walls it sees square on give
    # its heading against the space's axes, then, matched to its rectangle, its position. A
    # 6 × 4 m room, the robot really at the start (the mapper frame's origin) but believing
    # itself 0.6 m east, 0.5 m south and 3° off.
    explorer, room = _one_room()
    explorer.estimate = Pose2(0.6, -0.5, np.radians(3.0))
    assert _run_generator(explorer._relocalise(room)) is True
    assert np.hypot(explorer.estimate.x, explorer.estimate.y) < 0.06
    assert abs(np.degrees(explorer.estimate.theta)) < 0.5
    # lab_a seed 0 once turned its heading 17° off in tries at one door after another, and
    # then aimed 8 m wide of a door 20 m down a corridor: 20° off and 0.3 m out, it is put
    # back (measured: 0.2°, 0.01 m).
    explorer.estimate = Pose2(0.3, 0.1, np.radians(20.0))
    assert _run_generator(explorer._relocalise(room)) is True
    assert abs(np.degrees(explorer.estimate.theta)) < 0.5
    assert np.hypot(explorer.estimate.x, explorer.estimate.y) < 0.06
    # Walls the rectangle does not put where they are seen (a space mapped 4 m wider and
    # 2 m deeper than the room) fix no heading, however square on: on lab_d seed 0 a sweep's
    # walls, taken for the axes of the space the robot believed it stood in, once turned
    # the heading 12.8° the wrong way.
    wrong = Space(0, 1.0, 0.5, 0.0, 10.0, 6.0)
    explorer.estimate = Pose2(0.0, 0.0, np.radians(12.0))
    _run_generator(explorer._relocalise(wrong))
    assert explorer.estimate.theta == pytest.approx(np.radians(12.0))
    # 1.6 m off along the room: its side walls are where the pose puts them, the search does
    # not widen, and the end walls, 1.6 m from where the pose puts them, are not taken for
    # the room's: nothing moves.
    explorer.estimate = Pose2(1.6, 0.0, 0.0)
    assert _run_generator(explorer._relocalise(room)) is False
    assert explorer.estimate.x == 1.6
    # 1.3 m and 1.2 m off: no wall within a metre of where the pose puts one, so the search
    # widens to two, and the robot is put back (measured: 0.01 m). On office_d seed 0 a robot
    # 1.5 m off after tries at the first corridor's end door is put back to 0.35 m, and maps
    # 5 rooms, not 1: lost, it had tried door after door from the wrong place.
    explorer.estimate = Pose2(1.3, 1.2, 0.0)
    assert _run_generator(explorer._relocalise(room)) is True
    assert np.hypot(explorer.estimate.x, explorer.estimate.y) < 0.06
    # Beyond two metres (1.5 m and 1.4 m off, 2.05 m in all) it is not.
    explorer.estimate = Pose2(1.5, -1.4, 0.0)
    assert _run_generator(explorer._relocalise(room)) is False


@pytest.mark.parametrize("seed", range(5))
def test_a_door_jambs_edge_beside_the_start_is_not_taken_for_the_wall(seed: int) -> None:
    # large_floor's start is 1 m from the end wall of a 12 × 2 m corridor, and that wall
    # is mostly a 1 m door: the sweep sees through it, and each jamb's edge, 1.12 m off,
    # echoes at one depth over several beams, 27° off the wall's normal. Taken for the
    # wall seen square on, it moved the start 0.15 m along the corridor on seeds 1, 3 and
    # 4, and every room of the map with it.
    explorer = Explorer.from_plan(builtin_plan("large_floor"), ExploreOptions(seed=seed))
    ranges, _ = explorer._fire(explorer.sweep, "sweep")
    corridor = Space(0, 5.0, 0.0, 0.0, 12.0, 2.0)  # the true corridor, in the mapper frame
    shift = explorer._sweep_shift(corridor, ranges, Pose2.identity(), tolerance=0.5)
    assert shift is not None  # the side walls, seen square on, fix the cross position
    assert abs(shift[0]) < 0.02
    assert abs(shift[1]) < 0.03
    # The jambs' edges, 0.5 m either side of the door's middle, are points the sweep reads
    # the range to: with the door known, they place the start along the corridor, which
    # the side walls cannot (the start's place against the first space, and so the whole
    # map's: large_floor's rooms were all 0.02-0.08 m east of the truth before).
    door = [("left", 0.0, 1.0)]
    edges = [corridor.wall_point("left", side * 0.5) for side in (-1.0, 1.0)]
    off = explorer._sweep_shift(corridor, ranges, Pose2(0.1, 0.0, 0.0), 0.5, edges=edges)
    assert off is not None
    assert off[0] == pytest.approx(-0.1, abs=0.02)
    explorer._first_sweep = ranges  # fired at the start, as the exploration's first sweep
    moved = corridor.moved(np.array([0.1, 0.0]))  # the first space fitted 0.1 m east
    assert explorer._register_start(moved, door).x == pytest.approx(0.1, abs=0.02)
    assert explorer._register_start(moved, []).x == 0.0  # without the door, nothing
    # The same wall, a plain one, is still taken: the start 0.2 m off along the corridor
    # in a 12 × 2 m room with no door is put back.
    room = _box_plan(12.0, 2.0, (1.0, 1.0))
    explorer = Explorer.from_plan(room, ExploreOptions(seed=seed))
    ranges, _ = explorer._fire(explorer.sweep, "sweep")
    shift = explorer._sweep_shift(corridor, ranges, Pose2(0.2, 0.0, 0.0), tolerance=0.5)
    assert shift is not None
    assert shift[0] == pytest.approx(-0.2, abs=0.03)


def _leg_beside_a_wall(explorer: Explorer, room: Space, slope: float) -> list[Any]:
    """Ring readings of a 2 m leg along ``room``'s bottom wall, ending at the estimate, whose
    right range drifts by ``slope`` per metre driven; the rest read nothing."""
    spec = explorer.ring[4]  # the right sonar
    along = spec.x * np.cos(spec.yaw) + spec.y * np.sin(spec.yaw)
    end, step = explorer.estimate.xy, np.array([1.0, 0.0])
    samples = []
    for k in range(1, 9):
        driven = 0.25 * k
        _, inside = room.along("bottom", end - step * (2.0 - driven))
        ranges = np.full(len(explorer.ring), np.inf)
        ranges[4] = inside - along + slope * driven
        samples.append((driven, ranges))
    return samples


def test_a_legs_heading_fix_is_no_larger_than_odometry_can_have_turned() -> None:
    # office_b seed 0: just after a fix, one leg along a corridor wall the rectangle placed
    # slanted read as a 12.6° heading error; the heading went from 5° to 18° off, and every
    # try at a door in that corridor missed after it (its eight offices never entered).
    explorer, room = _one_room()
    explorer.estimate = Pose2(1.0, -1.0, 0.0)  # 0.5 m above the bottom wall, along it
    tilted = _leg_beside_a_wall(explorer, room, np.tan(np.radians(10.0)))
    explorer._since_heading_fix = [1.0, 0.0]
    assert explorer._heading_from_leg(room, tilted) is None
    assert explorer.estimate.theta == 0.0
    # A 2° drift right after a fix is taken; so is the 10° one after 15 m of odometry.
    small = _leg_beside_a_wall(explorer, room, np.tan(np.radians(2.0)))
    assert explorer._heading_from_leg(room, small) is not None
    assert np.degrees(explorer.estimate.theta) == pytest.approx(2.0, abs=0.2)
    assert explorer._since_heading_fix == [0.0, 0.0]  # the fix starts the count again
    explorer.estimate = Pose2(1.0, -1.0, 0.0)
    explorer._since_heading_fix = [15.0, 0.0]
    assert explorer._heading_from_leg(room, tilted) is not None
    assert np.degrees(explorer.estimate.theta) == pytest.approx(10.0, abs=0.5)


def test_an_open_side_wider_than_any_door_is_a_passage_into_the_rest_of_the_space() -> None:
    # An L of two 5 m parts joined by a 3 m opening, and a third room behind a door. A side
    # reading long for more than a door's width, with the wall seen on both sides of it, is
    # an open side: each part is mapped as a rectangle, the opening as a passage between.
    # Measured, seeds 0-3: every room matched, the opening 3.01-3.11 m wide. Taken for a
    # wall out of sight, it left only the start part mapped on all four seeds.
    plan = FloorPlan.from_dict(
        {
            "format": "roomgraph.floorplan/1",
            "name": "an L and a room",
            "rooms": [
                {"id": "a", "x": 2.5, "y": 2.5, "width": 5.0, "height": 5.0, "theta": 0.0},
                {"id": "b", "x": 8.05, "y": 2.5, "width": 6.0, "height": 5.0, "theta": 0.0},
                {"id": "c", "x": 8.05, "y": 7.55, "width": 6.0, "height": 5.0, "theta": 0.0},
            ],
            "doors": [
                {"id": "ab", "between": ["a", "b"], "x": 5.05, "y": 2.5, "width": 3.0},
                {"id": "bc", "between": ["b", "c"], "x": 8.05, "y": 5.05, "width": 0.9},
            ],
            "obstacles": [],
            "start": {"x": 2.0, "y": 2.0, "theta": 0.0},
        }
    )
    for seed in range(2):
        explorer = Explorer.from_plan(plan, ExploreOptions(seed=seed))
        explorer.run()
        m = explorer.map_dict()
        score = score_map(m, Truth.from_plan(plan))
        assert score.room_recall == 1.0 and score.room_precision == 1.0, seed
        assert score.door_recall == 1.0, seed
        widths = sorted(p["width"] for p in m["passages"])
        assert widths[-1] == pytest.approx(3.0, abs=0.2), widths


def test_an_opening_seen_beyond_a_first_space_with_no_way_on_is_a_way_out() -> None:
    # An 8 × 11.4 m rectangle fitted to part of a room that is no rectangle: the wall
    # following saw an opening 1.5 m beyond its right side, near its bottom corner, and one
    # just inside its top wall. Each becomes a passage through the side it lies beyond (the
    # nearest, from inside), a robot's width and a margin from the corner.
    ex = Explorer.from_plan(builtin_plan("empty_room"))
    space = Space(id=0, x=0.0, y=0.0, theta=0.0, width=8.0, height=11.4)
    beyond = SideOpening("bottom", np.array([5.5, -5.5]), 3.35, corner=True)
    inside = SideOpening("top", np.array([-1.0, 5.2]), 0.9, corner=False)
    found = ex._way_out(space, [beyond, inside, beyond])
    clear = ex.options.robot_radius + 0.2
    assert len(found) == 2  # the same opening twice is one way out
    (wall, offset, width), (wall2, offset2, width2) = found
    assert wall == "right" and width == pytest.approx(3.35)
    assert abs(offset) == pytest.approx(5.7 - clear)  # held off the bottom corner
    xy = space.wall_point(wall, offset)
    assert xy[0] == pytest.approx(4.0) and xy[1] == pytest.approx(-(5.7 - clear))
    assert wall2 == "top" and width2 == pytest.approx(0.9)
    assert space.wall_point(wall2, offset2) == pytest.approx(np.array([-1.0, 5.7]))


def test_the_opening_a_wall_loop_drove_out_through_is_placed_on_the_wall_it_crossed() -> None:
    # An 8 × 5 m rectangle; the loop, following the top wall west at the follow distance,
    # first stood 0.3 m out beyond the left wall. The opening is on the left wall, held a
    # follow distance off the corner, two follow distances wide.
    ex = Explorer.from_plan(builtin_plan("empty_room"))
    d = ex.options.follow_distance
    space = Space(id=0, x=0.0, y=0.0, theta=0.0, width=8.0, height=5.0)
    opening = ex._exit_opening(space, np.array([-4.3, 2.5 - d + 0.2]))
    assert opening.wall == "left" and not opening.corner and not opening.ahead
    assert opening.width == pytest.approx(2 * d)
    assert opening.xy == pytest.approx(np.array([-4.0 + d, 2.5 - d]))
    below = ex._exit_opening(space, np.array([1.0, -2.9]))
    assert below.wall == "bottom" and below.xy == pytest.approx(np.array([1.0, -2.5 + d]))


def test_a_first_space_whose_refit_left_the_start_out_keeps_the_rectangle_the_loop_began() -> None:
    # An 8 × 5 m start room whose left wall has a 1.2 m door flush with its top corner,
    # onto a 15 m corridor whose walls run on from the room's top wall, and a 0.9 m door
    # lower down (to a room beside the corridor), which weakens the left wall's votes.
    # Following the top wall, the loop drives on through the corner door and along the
    # corridor; its refit then took the corridor and the top of the room (a 23 × 1.3 m
    # strip) for the first space, leaving the start out, on each of seeds 0-3, and the run
    # ended there (1 of 3 rooms). Kept as the loop began it, the start room is mapped, and
    # the corridor behind the opening the loop drove out through. Measured, seeds 0-3: both
    # matched on seeds 0, 1 and 3 (the room below, behind the door the loop never drove
    # past, is not found); on seed 2 the rectangle the loop began with was 3.65 m of the
    # room's 8.
    plan = FloorPlan.from_dict(
        {
            "format": "roomgraph.floorplan/1",
            "name": "a start room opening at its corner onto a corridor",
            "rooms": [
                {"id": "a", "x": 4.0, "y": 2.5, "width": 8.0, "height": 5.0, "theta": 0.0},
                {"id": "c", "x": -2.05, "y": 1.5, "width": 4.0, "height": 3.0, "theta": 0.0},
                {"id": "b", "x": -7.55, "y": 4.4, "width": 15.0, "height": 1.3, "theta": 0.0},
            ],
            "doors": [
                {"id": "ab", "between": ["a", "b"], "x": -0.025, "y": 4.35, "width": 1.2},
                {"id": "ac", "between": ["a", "c"], "x": -0.025, "y": 1.5, "width": 0.9},
            ],
            "obstacles": [],
            "start": {"x": 5.0, "y": 2.5, "theta": 0.0},
        }
    )
    mapped = 0
    for seed in range(4):
        explorer = Explorer.from_plan(plan, ExploreOptions(seed=seed))
        explorer.run()
        assert explorer.counters["first_space_kept"] == 1, seed
        score = score_map(explorer.map_dict(), Truth.from_plan(plan))
        if score.room_recall >= 2 / 3 and score.room_precision == 1.0:
            mapped += 1
            first = explorer.map.spaces[0]
            assert first.width == pytest.approx(8.0, abs=0.25), seed
            assert first.height == pytest.approx(5.0, abs=0.25), seed
    assert mapped >= 3


def test_a_room_with_no_door_but_a_corridor_leaving_at_its_corner_is_left_through_it() -> None:
    # A 5 m room whose top wall is open over its first 3.5 m, onto a corridor running past
    # it. Followed into the corner, the opening has no wall beyond it on that side: wider
    # than a door, it could be a wall out of sight, but the side sonar sees deep into the
    # corridor, and the room has no other way out. The side ended a follow distance short
    # of the corner: the opening runs on to it. Measured, seeds 0-3: both spaces matched,
    # the opening 3.50-3.53 m wide. Dropping such openings mapped the room alone.
    plan = FloorPlan.from_dict(
        {
            "format": "roomgraph.floorplan/1",
            "name": "a room open at its corner onto a corridor",
            "rooms": [
                {"id": "a", "x": 2.5, "y": 2.5, "width": 5.0, "height": 5.0, "theta": 0.0},
                {"id": "b", "x": 3.0, "y": 6.35, "width": 12.0, "height": 2.5, "theta": 0.0},
            ],
            "doors": [{"id": "ab", "between": ["a", "b"], "x": 1.75, "y": 5.05, "width": 3.5}],
            "obstacles": [],
            "start": {"x": 2.0, "y": 2.0, "theta": 0.0},
        }
    )
    for seed in range(4):
        explorer = Explorer.from_plan(plan, ExploreOptions(seed=seed))
        explorer.run()
        m = explorer.map_dict()
        score = score_map(m, Truth.from_plan(plan))
        assert score.room_recall == 1.0 and score.room_precision == 1.0, seed
        assert score.door_recall == 1.0, seed
        assert [p["width"] for p in m["passages"]] == [pytest.approx(3.5, abs=0.15)], seed


def _corner_door_plan(door_x: float) -> FloorPlan:
    """A 5 × 4 m room under a 9 m corridor, a 0.9 m door between them at ``door_x``."""
    return FloorPlan.from_dict(
        {
            "format": "roomgraph.floorplan/1",
            "name": "a door at a corner",
            "rooms": [
                {"id": "a", "x": 2.5, "y": 2.0, "width": 5.0, "height": 4.0, "theta": 0.0},
                {"id": "b", "x": 2.5, "y": 5.1, "width": 9.0, "height": 2.0, "theta": 0.0},
            ],
            "doors": [{"id": "ab", "between": ["a", "b"], "x": door_x, "y": 4.05, "width": 0.9}],
            "obstacles": [],
            "start": {"x": 2.0, "y": 2.0, "theta": 0.0},
        }
    )


@pytest.mark.parametrize(
    "door_x",
    [
        # Flush with the right wall: the right side, driven up it, ends in the doorway's
        # mouth, the front sonar looking through; the top side starts beside the jamb.
        4.55,
        # Flush with the left wall: the top side ends a follow distance short of the corner,
        # its side sonar through the door for its last two readings, too few for an opening.
        0.45,
    ],
)
def test_a_door_flush_with_a_corner_is_found(door_x: float) -> None:
    # Doors beside a room's corner are common in real buildings (lab_a's start room has
    # only such a door). Neither was ever found: the room was mapped alone, on every seed.
    # Measured, seeds 0-3: both rooms and the door, on every seed.
    plan = _corner_door_plan(door_x)
    for seed in range(4):
        explorer = Explorer.from_plan(plan, ExploreOptions(seed=seed))
        explorer.run()
        score = score_map(explorer.map_dict(), Truth.from_plan(plan))
        assert score.room_recall == 1.0 and score.room_precision == 1.0, seed
        assert score.door_recall == 1.0 and score.door_precision == 1.0, seed


def _room_beside_plan(wall: float) -> FloorPlan:
    """A 9 × 2.5 m corridor (the start) and, across a ``wall`` m thick wall, a 6 × 7 m room
    whose 1 m door is flush with its west corner; west of that corner stands the wall of a
    closed room. Past the door the robot stands beside that wall, the room's far walls out
    of the sonar's 5 m reach."""
    top = 2.5 + wall
    return FloorPlan.from_dict(
        {
            "format": "roomgraph.floorplan/1",
            "name": "a room behind a door at its corner",
            "rooms": [
                {"id": "a", "x": 4.5, "y": 1.25, "width": 9.0, "height": 2.5, "theta": 0.0},
                {"id": "b", "x": 6.0, "y": top + 3.5, "width": 6.0, "height": 7.0, "theta": 0.0},
                {"id": "c", "x": 1.5, "y": top + 3.5, "width": 2.8, "height": 7.0, "theta": 0.0},
            ],
            "doors": [
                {"id": "ab", "between": ["a", "b"], "x": 3.5, "y": 2.5 + wall / 2, "width": 1.0}
            ],
            "obstacles": [],
            "start": {"x": 7.0, "y": 1.25, "theta": math.pi},
        }
    )


@pytest.mark.parametrize("wall", [0.1, 0.25])
def test_a_room_entered_by_a_door_at_its_corner_is_mapped_whole(wall: float) -> None:
    # office_h's rooms open on to its corridor by doors beside their corners. Just past
    # such a door the sweep sees the wall beside the robot and the far jamb's edge, and a
    # first rectangle 1 m square closes on them; the room came out as that box, or as a
    # 1 m strip along the wall (seeds 0-5: the room mapped on 1 of 6, for either wall).
    # The sides the sweeps looked through now stay open, and the scan positions go past
    # them into the room; a wall loop driven out of the door backs up onto the next wall's
    # follow line. Measured: 6 of 6 with the 0.1 m wall, 5 of 6 with the 0.25 m one.
    plan = _room_beside_plan(wall)
    truth = Truth.from_plan(plan)
    mapped = 0
    for seed in range(6):
        explorer = Explorer.from_plan(plan, ExploreOptions(seed=seed))
        explorer.run()
        score = score_map(explorer.map_dict(), truth)
        mapped += any(m.truth_id == "b" for m in score.matched)
    assert mapped >= 4, mapped


def test_the_odometry_scale_is_learned_from_the_position_fixes() -> None:
    # Odometry twice the default errors reads every distance 4 % long. Each position fix
    # along an axis tells the true travel since the last one there; their least squares
    # gives the gain on odometry's distances, from a prior of 1. Measured on paper_floor
    # against the true 1 / 1.04 = 0.9615: 0.975, 0.979 and 0.961 on seeds 0-2, the error
    # cut by half or more; the map reports the gain.
    explorer = Explorer.from_plan(
        builtin_plan("paper_floor"), ExploreOptions(seed=0, odometry_noise=2.0)
    )
    explorer.run()
    ideal = 1.0 / (1.0 + explorer.robot.odometry.scale_error)
    gain = explorer.map_dict()["stats"]["odometry_gain"]
    assert abs(gain - ideal) < 0.5 * abs(1.0 - ideal), (gain, ideal)
    # Without pose correction nothing is learned: odometry is all the robot has.
    blind = Explorer.from_plan(
        builtin_plan("paper_floor"),
        ExploreOptions(seed=0, odometry_noise=2.0, pose_correction=False, max_events=3000),
    )
    blind.run()
    assert blind.map_dict()["stats"]["odometry_gain"] == 1.0


def test_without_pose_correction_only_the_anchored_map_moves_the_pose() -> None:
    # The paper's own simulation: anchors only. Its pose moves only by what the anchored map
    # says: a space anchored at its door, the heading its first rectangle shows off the
    # shared axes, a space turned onto those axes, the map relaxed. Never by a fix against a
    # wall's range (also when a robot that got nowhere near a door backs out and looks
    # round: seeds 0-9 of paper_floor had 25 such fixes when it did).
    plan = builtin_plan("paper_floor")
    reasons = set()
    for seed in range(10):
        explorer = Explorer.from_plan(plan, ExploreOptions(seed=seed, pose_correction=False))
        while (event := explorer.step()) is not None:
            if event.kind == "pose_corrected":
                reasons.add(event.data["reason"])
    assert reasons <= {
        "anchor",
        "heading from parallel walls",
        "space turned onto the shared axes",
        "map relaxed",
    }
    assert {"anchor", "heading from parallel walls"} <= reasons


def test_anchors_alone_keep_the_heading_on_the_shared_axes() -> None:
    # Without pose correction, paper_floor seed 0 at the default odometry errors: the
    # heading drifted by 9° over the corridor and its turns, each room was fitted within
    # 3° of the shared axes whatever the drift and turned back by at most that much, and the
    # robot, off by half a metre at the doors, mapped 2 of the 7 rooms (centre error 0.40 m).
    # Each new space's first rectangle, fitted from one spot, now shows the heading's error
    # at once, and every fit may turn 10° off the axes: all 7 rooms, within 0.15 m.
    plan = builtin_plan("paper_floor")
    explorer = Explorer.from_plan(plan, ExploreOptions(seed=0, pose_correction=False))
    explorer.run()
    score = score_map(explorer.map_dict(), Truth.from_plan(plan))
    assert score.room_recall == 1.0 and score.room_precision == 1.0
    assert score.mean_centre_error is not None and score.mean_centre_error < 0.15


@pytest.mark.parametrize("anchors", [False, True])
def test_the_first_sweep_places_the_map_without_pose_correction_too(anchors: bool) -> None:
    # paper_floor seed 6, no pose correction: the corridor's rectangle, fitted to readings
    # taken while the heading drifted, sat 0.47 m across from where the start's sweep saw
    # its walls, and so did the whole map. The sweep fired at the start, before any
    # motion, places the map in every variant, as it did with pose correction.
    plan = builtin_plan("paper_floor")
    explorer = Explorer.from_plan(
        plan, ExploreOptions(seed=6, anchors=anchors, pose_correction=False)
    )
    explorer.run()
    score = score_map(explorer.map_dict(), Truth.from_plan(plan))
    corridor = [m for m in score.matched if m.truth_id == "corridor"]
    assert len(corridor) == 1 and corridor[0].centre_error < 0.1, corridor


def test_a_door_jamb_beside_the_corridor_is_not_taken_for_its_end_wall() -> None:
    # office_corridor seed 2: following the corridor, the front sonar's beam met a door jamb
    # in the wall followed 0.37 m before the end wall, and the position fix from that echo
    # moved the robot by as much; every office placed after it was off, and 6 of its 13
    # doors were matched. Such an echo is no longer trusted alone.
    plan = builtin_plan("office_corridor")
    explorer = Explorer.from_plan(plan, ExploreOptions(seed=2))
    explorer.run()
    score = score_map(explorer.map_dict(), Truth.from_plan(plan))
    assert score.room_recall == 1.0 and score.door_recall == 1.0 and score.door_precision == 1.0
    assert score.mean_centre_error is not None and score.mean_centre_error < 0.3


@pytest.mark.parametrize("seed", [0, 2])
def test_a_first_corridor_read_long_takes_the_learned_odometry_scale(seed: int) -> None:
    # large_floor's start corridor, 12 m, is longer than two sonar ranges: explored before
    # the odometry's scale is learned, its length was the wheels' (2 % long), 12.2 m on
    # both seeds, and its far doors 0.2 m out, with every room beyond them. Rescaled once
    # the scale is learned, because the rooms side by side along it then agree better.
    plan = builtin_plan("large_floor")
    explorer = Explorer.from_plan(plan, ExploreOptions(seed=seed))
    rooms: dict[int, dict[str, Any]] = {}
    passages: dict[int, dict[str, Any]] = {}
    reasons = []
    while (event := explorer.step()) is not None:
        if event.kind == "room_fitted":
            rooms[event.data["space"]] = event.data["room"]
        elif event.kind == "passage_found":
            passages[event.data["passage"]["id"]] = event.data["passage"]
        elif event.kind == "pose_corrected":
            reasons.append(event.data["reason"])
    m = explorer.map_dict()
    score = score_map(m, Truth.from_plan(plan))
    corridor = next(r for r in score.matched if r.truth_id == "corridor_s1")
    assert corridor.width_error < 0.075  # measured 0.036 and 0.063 (0.2 on both before)
    assert score.median_centre_error is not None
    assert score.median_centre_error < 0.18  # 0.121 and 0.068 (0.203 and 0.223 before)
    # The stream ends with the map that is written: the corridor and its doors moved.
    for room in m["rooms"]:
        for key in ("x", "y", "width", "height"):
            assert rooms[room["id"]][key] == pytest.approx(room[key], abs=2e-6)
    for passage in m["passages"]:
        for key in ("x", "y"):
            assert passages[passage["id"]][key] == pytest.approx(passage[key], abs=2e-6)


def test_the_relaxed_map_is_what_the_event_stream_ends_with() -> None:
    # With anchors, the map is relaxed once nothing is left to explore (core.mapper.relax):
    # every space it moves is announced again, so a viewer folding the stream draws the map
    # that is written.
    plan = builtin_plan("office_corridor")
    explorer = Explorer.from_plan(plan, ExploreOptions(seed=0))
    last_room: dict[int, dict[str, Any]] = {}
    phases = []
    while (event := explorer.step()) is not None:
        if event.kind == "room_fitted":
            last_room[event.data["space"]] = event.data["room"]
        elif event.kind == "phase":
            phases.append(event.data["phase"])
    assert phases[-1] == "relax"
    m = explorer.map_dict()
    assert sorted(last_room) == [r["id"] for r in m["rooms"]]
    for room in m["rooms"]:
        streamed = last_room[room["id"]]
        for key in ("x", "y", "width", "height"):
            assert streamed[key] == pytest.approx(room[key], abs=2e-6)
    score = score_map(m, Truth.from_plan(plan))
    assert score.room_recall == 1.0 and score.mean_centre_error is not None
    assert score.mean_centre_error < 0.15  # 0.11 m before the relaxation, 0.10 m after
    # Without anchors there is no anchored map to relax.
    paper = builtin_plan("paper_floor")
    plain = Explorer.from_plan(paper, ExploreOptions(seed=0, anchors=False))
    kinds = [e.data.get("phase") for e in iter(plain.step, None) if e.kind == "phase"]
    assert plain.reason == "explored" and "relax" not in kinds


def test_a_door_found_again_fixes_the_heading_and_the_distance_however_far_off_across() -> None:
    # Before a traverse the robot finds the door again with its side sonar, driving along
    # the door's wall at the follow distance. It holds that distance by the sonar, so the
    # wall reads the follow distance while the pose expects it nearer by the pose's error
    # across the wall. Those readings were taken only within 0.25 m of what the pose
    # expected: a robot 0.4 m off fixed neither its heading nor that distance, and on
    # office_a its heading drifted 8° over door after door down a corridor until it was lost.
    plan = _plan(
        "a room and a door in its top wall",
        [
            {"id": "a", "x": 3.0, "y": 2.0, "width": 6.0, "height": 4.0, "theta": 0.0},
            {"id": "b", "x": 3.0, "y": 6.1, "width": 6.0, "height": 4.0, "theta": 0.0},
        ],
        [{"id": "d", "between": ["a", "b"], "x": 3.0, "y": 4.05, "width": 0.9}],
        (3.0, 2.0, 0.0),
    )
    room = Space(0, 0.0, 0.0, 0.0, 6.0, 4.0)  # the mapper frame's origin is the start
    door, normal = np.array([0.0, 2.0]), np.array([0.0, 1.0])
    # Really at the start, facing east; believing itself 0.4 m nearer the wall, and 0° or 3°
    # off. Measured after (seeds 0-2): 0.02-0.03 m across with the heading right; with it 3°
    # off, the heading within 1.0° (as with no error at all) and 0.08-0.18 m across, the
    # median over the run of readings the heading's error drifted. Before: 0.4 m and 3°.
    for seed, (degrees, tolerance) in itertools.product(range(3), [(0.0, 0.05), (3.0, 0.2)]):
        explorer = Explorer.from_plan(plan, ExploreOptions(seed=seed))
        explorer.estimate = Pose2(0.0, 0.4, np.radians(degrees))
        shift = _run_generator(explorer._locate_door(door, normal, 0.9, room))
        assert shift is not None
        true = explorer.state.true
        error = explorer.estimate.xy - (true.xy - np.array([3.0, 2.0]))
        assert abs(float(error @ normal)) < tolerance
        assert abs(np.degrees(wrap_angle(explorer.estimate.theta - true.theta))) < 1.2


def test_a_side_along_an_open_end_backs_out_of_a_door_in_the_next_wall() -> None:
    # paper_floor seed 83: the first sweep closed the corridor 2.05 m east of the start, at
    # nothing. Its east side, followed north along no wall, ran into the mouth of a room's
    # door in the top wall. The next side, seeking its wall from there, drove through that
    # door into the room; the loop found no passage and the map was one 1.8 m box.
    plan = _plan(
        "a corridor and a room above it",
        [
            {"id": "c", "x": 6.0, "y": 1.0, "width": 12.0, "height": 2.0, "theta": 0.0},
            {"id": "r", "x": 2.0, "y": 4.6, "width": 4.0, "height": 5.0, "theta": 0.0},
        ],
        [{"id": "d", "between": ["c", "r"], "x": 2.0, "y": 2.05, "width": 0.9}],
        (1.5, 1.0, 0.0),
    )
    explorer = Explorer.from_plan(plan, ExploreOptions(seed=0))
    # Mapper frame: the start. The corridor as fitted, x -1.5 to 1.1 (world 0 to 2.6),
    # its east side barely seen; its follow line (0.6 m in) runs into the door.
    short = Space(
        0, -0.2, 0.0, 0.0, 2.6, 2.0, supported=(True, True, True, True), wall_votes=(8, 90, 60, 90)
    )
    assert _run_generator(explorer._go_to(np.array([0.5, -0.4]), short))
    _run_generator(explorer._turn(math.pi / 2 - explorer.estimate.theta))
    found = _run_generator(explorer._follow_side(short, "right", math.pi / 2, [], []))
    assert any(o.ahead for o in found)  # the door ahead, in the top wall
    # Back on the top wall's follow line (world y 1.4), not in the door's mouth (1.9).
    assert explorer.state.true.y == pytest.approx(1.4, abs=0.12)
    # And the whole exploration of that seed maps every room and door.
    floor = builtin_plan("paper_floor")
    explorer = Explorer.from_plan(floor, ExploreOptions(seed=83))
    explorer.run()
    score = score_map(explorer.map_dict(), Truth.from_plan(floor))
    assert score.room_recall == 1.0 and score.door_recall == 1.0


def _point_to_segment(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> float:
    ab = b - a
    t = 0.0 if not ab @ ab else min(1.0, max(0.0, float((p - a) @ ab / (ab @ ab))))
    return float(np.hypot(*(a + t * ab - p)))


def _crosses(a: np.ndarray, b: np.ndarray, c: np.ndarray, d: np.ndarray) -> bool:
    def side(p: np.ndarray, q: np.ndarray, r: np.ndarray) -> float:
        return float((q[0] - p[0]) * (r[1] - p[1]) - (q[1] - p[1]) * (r[0] - p[0]))

    return side(a, b, c) * side(a, b, d) < 0 and side(c, d, a) * side(c, d, b) < 0


def test_a_swept_path_is_clear_exactly_when_every_wall_keeps_the_radius() -> None:
    # Against a reference written out plainly: the path is clear when it crosses no wall
    # and every end of either segment is at least the radius from the other segment. Walls
    # lie all about the paths, many just outside a path's bounding box grown by the radius
    # (which the kernel skips without measuring), so a skip that is not exact shows here.
    rng = np.random.default_rng(7)
    agree = blocked = 0
    for _ in range(400):
        a, b = rng.uniform(0.0, 4.0, size=(2, 2))
        radius = float(rng.uniform(0.05, 0.6))
        walls = rng.uniform(-1.0, 5.0, size=(12, 2, 2))
        walls[:, 1] = walls[:, 0] + rng.uniform(-0.8, 0.8, size=(12, 2))
        want = True
        for c, d in walls:
            near = min(
                _point_to_segment(a, c, d),
                _point_to_segment(b, c, d),
                _point_to_segment(c, a, b),
                _point_to_segment(d, a, b),
            )
            if _crosses(a, b, c, d) or near < radius:
                want = False
        got = bool(_swept_clear(a, b, walls, radius))
        agree += got == want
        blocked += not want
    assert agree == 400
    assert 50 <= blocked <= 350  # both answers well represented
