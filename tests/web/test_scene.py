"""The drawing layer against a real viser server (port 0): what ends up in its scene."""

from __future__ import annotations

import math

import numpy as np
import pytest
import viser

from core.geometry import Pose2
from core.world import World
from web.scene import (
    LAYERS,
    SceneDrawer,
    graph_edges,
    passage_kind,
    polyline_segments,
    rectangle_segments,
    space_color,
    wall_mesh,
    yaw_wxyz,
)
from web.source import Message
from web.state import Chunked, ViewState

from .conftest import event, passage, pose, room
from .test_state import PLAN, WORLD, snapshot_state


def node(server: viser.ViserServer, name: str) -> viser.SceneNodeHandle:
    handle = server.scene.get_handle_by_name(name)
    assert handle is not None, f"no scene node {name}"
    return handle


def names(server: viser.ViserServer) -> set[str]:
    return set(server.scene._handle_from_node_name)


def explored_state() -> ViewState:
    """Two spaces joined by one passage, another found but not explored, echoes and a path."""
    state = ViewState(WORLD)
    evs = [
        event(0, "pose", true=pose(-2, 0), odom=pose(0, 0), corrected=pose(0, 0)),
        event(1, "readings", pose=pose(0, 0), points=[[6.0, 0.0], [0.0, 1.5]], space=0),
        event(2, "room_fitted", room=room(0, 0, 0, 8, 3), final=True),
    ]
    for e in evs:
        state.apply_event(e)
    state.set_map_to_world(Pose2(0.0, 0.0, 0.0))
    for e in [
        event(3, "passage_found", passage=passage(0, 0, None, "top", 1.5, 1.5)),
        event(4, "pose", true=pose(1.5, 1.0), odom=pose(3.6, 1.1), corrected=pose(1.5, 1.05)),
        event(5, "room_fitted", room=room(1, 1, 3.6, 6, 4), final=True),
        event(6, "passage_found", passage=passage(0, 0, 1, "top", 1.5, 1.5)),
        event(7, "passage_found", passage=passage(1, 1, None, "right", 4.0, 3.6)),
        event(8, "readings", pose=pose(1.5, 3), points=[[1.5, 5.6], [4.0, 3.0]], space=1),
    ]:
        state.apply_event(e)
    return state


def test_every_layer_has_a_root_that_switches_it(viser_server: viser.ViserServer) -> None:
    drawer = SceneDrawer(viser_server.scene)
    for layer, (root, _) in LAYERS.items():
        assert node(viser_server, root) is drawer.roots[layer]
        drawer.set_visible(layer, False)
        assert node(viser_server, root).visible is False
        drawer.set_visible(layer, True)
        assert node(viser_server, root).visible is True


def test_a_session_is_drawn_layer_by_layer(viser_server: viser.ViserServer) -> None:
    drawer = SceneDrawer(viser_server.scene)
    state = explored_state()
    with viser_server.atomic():
        drawer.draw(state)
    assert state.dirty == set()
    drawn = names(viser_server)
    for name in (
        "/truth/walls/lines",
        "/truth/walls/mesh",
        "/truth/robot/body",
        "/map/robot/body",
        "/map/robot/heading",
        "/sonar/beams",
        "/sonar/hits",
        "/echoes/0/0",
        "/echoes/1/0",
        "/map/rooms/0",
        "/map/rooms/0/floor",
        "/map/rooms/0/label",
        "/map/rooms/1",
        "/map/passages/0",
        "/map/passages/1",
        "/map/graph/node/0",
        "/map/graph/node/1",
        "/map/graph/edges",
        "/trails/true/0",
        "/trails/odom/0",
        "/trails/corrected/0",
    ):
        assert name in drawn, name
    # The believed robot is drawn where the map puts it, through map_to_world.
    robot = node(viser_server, "/map/robot")
    np.testing.assert_allclose(robot.position, (1.5, 1.05, 0.0), atol=1e-6)
    ghost = node(viser_server, "/truth/robot")
    np.testing.assert_allclose(ghost.position, (1.5, 1.0, 0.0), atol=1e-6)


def test_echoes_are_float32_in_their_space_colour(viser_server: viser.ViserServer) -> None:
    drawer = SceneDrawer(viser_server.scene)
    state = ViewState(WORLD)
    far = [[123.456, -98.765]]  # float16 would be off by centimetres here
    state.apply_event(event(0, "readings", pose=pose(0, 0), points=far, space=3))
    drawer.draw(state)
    cloud = node(viser_server, "/echoes/3/0")
    assert isinstance(cloud, viser.PointCloudHandle)
    assert cloud.precision == "float32" and cloud.points.dtype == np.float32
    np.testing.assert_allclose(cloud.points[0, :2], [121.456, -98.765], atol=1e-4)
    assert tuple(cloud.colors.tolist()) == space_color(3)


def test_map_frame_objects_sit_over_the_truth(viser_server: viser.ViserServer) -> None:
    drawer = SceneDrawer(viser_server.scene)
    state = ViewState(WORLD)
    state.apply_event(event(0, "room_fitted", room=room(0, 1.0, 0.0, 2.0, 1.0), final=True))
    state.set_map_to_world(Pose2(10.0, 0.0, math.pi / 2))
    drawer.draw(state)
    floor = node(viser_server, "/map/rooms/0/floor")
    np.testing.assert_allclose(floor.position, (10.0, 1.0, 0.005), atol=1e-9)
    np.testing.assert_allclose(floor.wxyz, yaw_wxyz(math.pi / 2), atol=1e-9)
    graph = node(viser_server, "/map/graph/node/0")
    np.testing.assert_allclose(graph.position[:2], (10.0, 1.0), atol=1e-9)


def test_static_walls_and_unchanged_rooms_are_not_sent_again(
    viser_server: viser.ViserServer,
) -> None:
    drawer = SceneDrawer(viser_server.scene)
    state = explored_state()
    drawer.draw(state)
    walls = node(viser_server, "/truth/walls/mesh")
    room0 = node(viser_server, "/map/rooms/0")
    echo_chunk = node(viser_server, "/echoes/0/0")
    state.dirty = set(LAYERS)  # everything marked, nothing changed
    drawer.draw(state)
    assert node(viser_server, "/truth/walls/mesh") is walls
    assert node(viser_server, "/map/rooms/0") is room0
    assert node(viser_server, "/echoes/0/0") is echo_chunk
    assert drawer.draw_walls(WORLD) is False
    # A refit of room 0 is drawn again.
    state.apply_event(event(9, "room_fitted", room=room(0, 0.1, 0, 8, 3), final=True))
    drawer.draw(state)
    assert node(viser_server, "/map/rooms/0") is not room0


def test_only_the_growing_chunk_is_resent(viser_server: viser.ViserServer) -> None:
    drawer = SceneDrawer(viser_server.scene)
    state = ViewState(WORLD)
    size = Chunked().size
    pts = np.random.default_rng(0).uniform(-3, 3, (size, 2)).tolist()
    state.apply_event(event(0, "readings", pose=pose(0, 0), points=pts, space=0))
    drawer.draw(state)
    full = node(viser_server, "/echoes/0/0")
    state.apply_event(event(1, "readings", pose=pose(0, 0), points=[[0.5, 0.5]], space=0))
    drawer.draw(state)
    assert node(viser_server, "/echoes/0/0") is full
    assert len(node(viser_server, "/echoes/0/1").points) == 1  # type: ignore[attr-defined]


def test_clear_removes_what_a_session_drew(viser_server: viser.ViserServer) -> None:
    drawer = SceneDrawer(viser_server.scene)
    drawer.draw(explored_state())
    drawer.clear()
    left = names(viser_server)
    assert not any(
        n.startswith(("/map/rooms/", "/map/passages/", "/echoes/", "/trails/true/")) for n in left
    )
    assert "/map/graph/edges" not in left
    assert "/truth/walls/mesh" in left  # the plan stays
    assert "/map/robot/body" in left


def test_a_reset_session_leaves_no_echo_or_trail_of_its_last_run(
    viser_server: viser.ViserServer,
) -> None:
    drawer = SceneDrawer(viser_server.scene)
    state = explored_state()
    drawer.draw(state)
    drawn = names(viser_server)
    assert {"/echoes/0/0", "/echoes/1/0", "/trails/odom/0"} <= drawn
    state.apply(Message("reset", {"generation": 1, "snapshot": {}}))
    drawer.draw(state)
    left = names(viser_server)
    assert not any(n.startswith(("/echoes/", "/map/rooms/", "/map/passages/")) for n in left)
    # The run starts over: its first echo is drawn afresh, in a chunk of the old number.
    state.apply_event(event(0, "readings", pose=pose(0, 0), points=[[2.0, 0.0]], space=0))
    drawer.draw(state)
    assert len(node(viser_server, "/echoes/0/0").points) == 1  # type: ignore[attr-defined]
    assert "/echoes/1/0" not in names(viser_server)


def test_a_snapshot_redraws_the_echoes_it_keeps(viser_server: viser.ViserServer) -> None:
    drawer = SceneDrawer(viser_server.scene)
    state = explored_state()
    drawer.draw(state)
    state.apply(Message("snapshot", snapshot_state(generation=2)))
    drawer.draw(state)
    assert len(node(viser_server, "/echoes/0/0").points) == 2  # type: ignore[attr-defined]
    assert len(node(viser_server, "/echoes/1/0").points) == 2  # type: ignore[attr-defined]
    rooms = {n.split("/")[3] for n in names(viser_server) if n.startswith("/map/rooms/")}
    assert rooms == {"0"}  # the snapshot's one room; room 1 of the events is gone


def test_graph_edges_pass_through_passages() -> None:
    state = explored_state()
    centres = {rid: state.world(r).xy for rid, r in state.rooms.items()}
    segs, colors = graph_edges(state, centres)
    # passage 0 joins 0 and 1 (two segments), passage 1 is a frontier of space 1 (one).
    assert segs.shape == (3, 2, 3) and colors.shape == (3, 2, 3)
    np.testing.assert_allclose(segs[0, 1, :2], [1.5, 1.5])
    assert passage_kind(state.passages[0]) == "explored"
    assert passage_kind(state.passages[1]) == "frontier"
    assert passage_kind({"to": None, "traversable": False}) == "blocked"


def test_geometry_helpers() -> None:
    sides = rectangle_segments(Pose2(1.0, 2.0, 0.0), 4.0, 2.0, z=0.5)
    assert sides.shape == (4, 2, 3)
    np.testing.assert_allclose(sides[0], [[-1.0, 1.0, 0.5], [3.0, 1.0, 0.5]])
    assert polyline_segments(np.zeros((1, 2)), 0.0).shape == (0, 2, 3)
    segments = World.from_plan(PLAN).segments
    verts, faces = wall_mesh(segments, 0.5)
    assert verts.shape == (4 * len(segments), 3) and faces.shape == (2 * len(segments), 3)
    assert faces.max() == len(verts) - 1
    assert yaw_wxyz(math.pi) == pytest.approx((0.0, 0.0, 0.0, 1.0))
    assert space_color(0) != space_color(1) and space_color(-1) == (128, 128, 128)
