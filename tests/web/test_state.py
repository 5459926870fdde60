"""The view state: events, snapshots and resets folded into what the viewer draws."""

from __future__ import annotations

import math

import numpy as np
import pytest

from core.floorplan import FloorPlan
from core.geometry import Pose2
from core.scenario import Scenario
from web.source import Message
from web.state import LAYERS, Chunked, Trail, ViewState

from .conftest import event, passage, pose, room

#: SPEC §2's example: a hall and a lab above it, the robot starting in the hall facing +x.
PLAN = FloorPlan.from_dict(
    {
        "format": "roomgraph.floorplan/1",
        "name": "two rooms",
        "rooms": [
            {"id": "hall", "x": 0.0, "y": 0.0, "width": 8.0, "height": 3.0},
            {"id": "lab", "x": 1.0, "y": 3.6, "width": 6.0, "height": 4.0},
        ],
        "doors": [{"id": "d1", "between": ["hall", "lab"], "x": 1.5, "y": 1.55, "width": 0.9}],
        "start": {"x": -2.0, "y": 0.0, "theta": 0.0},
    }
)
WORLD = Scenario.from_plan(PLAN)


def fresh() -> ViewState:
    state = ViewState(WORLD)
    state.dirty.clear()
    return state


# ---- buffers ------------------------------------------------------------------------------------


def test_chunks_fill_up_then_start_a_new_one() -> None:
    buf = Chunked(size=4)
    buf.extend(np.arange(10).reshape(5, 2))
    assert [len(c) for c in buf.chunks] == [4, 1]
    assert buf.chunks[0].dtype == np.float32
    v0 = list(buf.versions)
    buf.extend([(10, 11)])
    assert buf.versions[0] == v0[0]  # a full chunk never changes again
    assert buf.versions[1] != v0[1]
    assert len(buf) == 6
    np.testing.assert_array_equal(buf.all()[-1], [10, 11])


def test_trail_chunks_overlap_and_skip_tiny_moves() -> None:
    trail = Trail(size=3, step=0.01)
    for x in (0.0, 0.001, 1.0, 2.0, 3.0, 4.0):
        trail.add(x, 0.0)
    assert len(trail) == 5  # the 1 mm move was skipped
    assert sum(len(c) for c in trail.chunks) == 6  # the second chunk repeats the joint
    np.testing.assert_array_equal(trail.chunks[1][0], trail.chunks[0][-1])


# ---- events -------------------------------------------------------------------------------------


def test_a_pose_event_moves_both_robots_and_extends_the_trails() -> None:
    state = fresh()
    need = state.apply(
        Message(
            "event",
            event(0, "pose", true=pose(-1.0, 0.0), odom=pose(1.1, 0.0), corrected=pose(1.0, 0.1)),
        )
    )
    assert need is False
    assert state.true_pose == Pose2(-1.0, 0.0, 0.0)
    # Before the map frame is fixed it is the odom frame, which starts at the start pose.
    assert state.world(state.corrected_pose or Pose2()) == Pose2(-1.0, 0.1, 0.0)
    assert state.panel.pose_error == pytest.approx(0.1)
    assert state.panel.odometry_error == pytest.approx(0.1)
    assert {"ghost", "robot", "trails", "panel"} <= state.dirty
    assert len(state.trails["odom"]) == 1
    np.testing.assert_allclose(state.trails["odom"].all()[-1], [-0.9, 0.0], atol=1e-6)


def test_readings_become_echoes_of_their_space_in_the_world() -> None:
    state = fresh()
    state.apply_event(
        event(0, "readings", pose=pose(0, 0), points=[[1.0, 0.0], [0.0, 2.0]], space=0)
    )
    state.apply_event(event(1, "readings", pose=pose(0, 0), points=[[3.0, 0.0]], space=1))
    assert set(state.echoes) == {0, 1}
    np.testing.assert_allclose(state.echoes[0].all(), [[-1.0, 0.0], [-2.0, 2.0]])
    assert state.beams is not None and state.beams.origin == (-2.0, 0.0)
    assert {"sonar", "echoes"} <= state.dirty


def test_the_first_final_room_asks_for_the_map_frame() -> None:
    state = fresh()
    assert not state.apply_event(event(0, "room_fitted", room=room(0, 2.0, 0.0, 8, 3), final=False))
    assert state.panel.spaces == 0
    assert state.apply_event(event(1, "room_fitted", room=room(0, 0, 0, 8, 3), final=True))
    state.set_map_to_world(Pose2(0.0, 0.0, 0.0), corrected=Pose2(-2.0, 0.0, 0.0))
    assert state.frame_fixed and state.panel.spaces == 1
    assert state.world(state.rooms[0]) == Pose2(0.0, 0.0, 0.0)
    assert state.panel.pose_error == pytest.approx(0.0)
    # Later final rooms need nothing.
    assert not state.apply_event(event(2, "room_fitted", room=room(1, 1, 3.6, 6, 4), final=True))


def test_a_merged_room_goes_with_the_passages_it_joined() -> None:
    state = fresh()
    state.apply_event(event(0, "room_fitted", room=room(0, 0, 0, 8, 3), final=True))
    state.apply_event(event(1, "room_fitted", room=room(1, 0.3, 0.2, 7, 3), final=True))
    state.apply_event(event(2, "passage_found", passage=passage(0, 0, 1, "top", 0.0, 1.5)))
    state.apply_event(event(3, "passage_found", passage=passage(1, 1, None, "left", -3.2, 0.2)))
    state.dirty.clear()
    merged = {"room": 1, "into": 0, "passages_removed": [0]}
    assert not state.apply_event(event(4, "room_merged", **merged))
    assert set(state.rooms) == {0} and state.final_rooms == {0}
    assert set(state.passages) == {1}
    assert {"rooms", "passages", "graph"} <= state.dirty


def test_a_room_event_that_carries_the_map_frame_needs_no_fetch() -> None:
    state = fresh()
    data = {"room": room(0, 0, 0, 8, 3), "final": True, "map_to_world": pose(0.5, 0.0, 0.1)}
    assert not state.apply_event({"seq": 0, "kind": "room_fitted", "data": data})
    assert state.map_to_world == Pose2(0.5, 0.0, 0.1)


def test_map_frame_objects_go_through_map_to_world() -> None:
    state = fresh()
    state.set_map_to_world(Pose2(1.0, 2.0, math.pi / 2))
    placed = state.world({"x": 1.0, "y": 0.0, "theta": 0.0})
    assert (placed.x, placed.y) == pytest.approx((1.0, 3.0))
    assert placed.theta == pytest.approx(math.pi / 2)


def test_passages_corrections_phases_and_done() -> None:
    state = fresh()
    state.apply_event(event(0, "passage_found", passage=passage(0, 0, None, "top", 1.5, 1.5)))
    state.apply_event(event(1, "pose_corrected", after=pose(0.5, 0.0), reason="wall"))
    state.apply_event(event(2, "phase", phase="traverse", space=0))
    state.apply_event(event(3, "done", reason="explored"))
    p = state.panel
    assert (p.passages, p.corrections, p.phase, p.done, p.seq) == (1, 1, "done", True, 3)
    assert state.corrected_pose == Pose2(0.5, 0.0, 0.0)


def test_a_passage_given_up_counts_as_not_traversable_when_its_update_comes() -> None:
    state = fresh()
    state.apply_event(event(0, "passage_found", passage=passage(0, 0, None, "top", 1.5, 1.5)))
    state.apply_event(event(1, "passage_found", passage=passage(1, 0, None, "left", -4, 0.0)))
    assert (state.panel.passages, state.panel.blocked) == (2, 0)
    # The explorer gives the first up: the same passage again, no longer traversable.
    dropped = {**passage(0, 0, None, "top", 1.5, 1.5), "traversable": False}
    state.apply_event(event(2, "passage_found", passage=dropped))
    assert (state.panel.passages, state.panel.blocked) == (2, 1)


def test_unknown_or_malformed_events_are_ignored() -> None:
    state = fresh()
    state.apply_event({"seq": 0, "kind": "mystery", "data": {}})
    state.apply_event(event(1, "room_fitted", room="not a room"))
    state.apply_event(event(2, "pose", true={"x": "nope"}))
    assert state.rooms == {} and state.true_pose == PLAN.start


# ---- snapshots and resets -------------------------------------------------------------------


def snapshot_state(generation: int = 0) -> dict[str, object]:
    return {
        "generation": generation,
        "status": "paused",
        "snapshot": {
            "phase": "scan",
            "space": 1,
            "done": False,
            "seq": 40,
            "poses": {"true": pose(1, 3), "odom": pose(3, 3), "corrected": pose(1, 3.1)},
            "counters": {"corrections": 5},
            "map": {
                "rooms": [room(0, 0, 0, 8, 3)],
                "passages": [passage(0, 0, 1, "top", 1.5, 1.5)],
                "map_to_world": pose(0, 0),
                "odom_to_world": pose(-2, 0),
                "trajectory": {
                    "true": [[-2, 0, 0], [1, 3, 0]],
                    "odom": [[0, 0, 0], [3, 3, 0]],
                    "corrected": [[-2, 0, 0], [1, 3.1, 0]],
                },
            },
        },
    }


def test_a_snapshot_replaces_the_picture_but_keeps_the_echoes() -> None:
    state = fresh()
    state.apply_event(event(0, "readings", pose=pose(0, 0), points=[[1.0, 0.0]], space=0))
    state.apply(Message("snapshot", snapshot_state(generation=2)))
    assert state.generation == 2 and state.frame_fixed
    assert set(state.rooms) == {0} and set(state.passages) == {0}
    assert state.panel.seq == 39 and state.panel.corrections == 5
    assert len(state.echoes[0]) == 1
    np.testing.assert_allclose(state.trails["odom"].all()[-1], [1.0, 3.0])
    assert state.dirty == set(LAYERS)


def test_a_reset_drops_the_echoes() -> None:
    state = fresh()
    state.apply_event(event(0, "readings", pose=pose(0, 0), points=[[1.0, 0.0]], space=0))
    state.apply(Message("reset", snapshot_state(generation=1)))
    assert state.echoes == {}


# ---- the map error ----------------------------------------------------------------------------


def test_a_map_on_the_truth_has_no_error() -> None:
    state = fresh()
    state.apply_event(event(0, "room_fitted", room=room(0, 0, 0, 8, 3), final=True))
    state.apply_event(event(1, "room_fitted", room=room(1, 1, 3.6, 6, 4), final=True))
    state.set_map_to_world(Pose2())
    state.update_score()
    assert state.panel.map_error == pytest.approx(0.0, abs=1e-9)
    assert state.panel.rooms_matched == 2 and state.panel.rooms_true == 2
    doc = state.map_doc()
    assert doc["format"] == "roomgraph.map/1" and len(doc["rooms"]) == 2


def test_a_map_shifted_by_half_a_metre_is_off_by_half_a_metre() -> None:
    state = fresh()
    state.apply_event(event(0, "room_fitted", room=room(0, 0, 0, 8, 3), final=True))
    state.set_map_to_world(Pose2(0.3, 0.4, 0.0))
    state.update_score()
    assert state.panel.map_error == pytest.approx(0.5)
