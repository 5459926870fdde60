"""Drawing a :class:`~web.state.ViewState` into a viser scene.

Every layer hangs under one root node, so switching a layer off is one ``visible`` flag:

=================  =================================  ===========================================
layer              root node                          what
=================  =================================  ===========================================
walls              ``/truth/walls``                   the plan's walls (world), drawn once a plan
ghost              ``/truth/robot``                   the true robot, faint
robot              ``/map/robot``                     the robot where the map believes it is
sonar              ``/sonar``                         the latest firing: beams and echoes
echoes             ``/echoes``                        every echo so far, in its space's colour
rooms              ``/map/rooms``                     the fitted rectangles, ``/map/rooms/<id>``
passages           ``/map/passages``                  ``/map/passages/<id>`` on their walls
graph              ``/map/graph``                     a node above each space, edges via passages
trail_true         ``/trails/true``                   the true path
trail_odom         ``/trails/odom``                   where odometry alone puts the robot
trail_corrected    ``/trails/corrected``              the corrected (map) path
=================  =================================  ===========================================

Map-frame objects are placed through ``map_to_world``, so they sit over the truth. Echo points
are float32 (viser's default float16 is off by centimetres at 10 m). Echoes and trails grow in
chunks: a frame re-sends only the chunk that changed. The caller wraps :meth:`SceneDrawer.draw`
in one ``server.atomic()`` block, so a browser applies a frame at once.
"""

from __future__ import annotations

import hashlib
import math
from collections.abc import Iterable
from typing import Any

import numpy as np
import numpy.typing as npt
import viser

from core.geometry import Pose2
from core.robot import ROBOT_RADIUS
from core.scenario import Scenario
from web.state import Chunked, ViewState

Rgb = tuple[int, int, int]

#: Colours of spaces 0, 1, 2, … (cycled).
PALETTE: tuple[Rgb, ...] = (
    (31, 119, 180),
    (255, 127, 14),
    (44, 160, 44),
    (214, 39, 40),
    (148, 103, 189),
    (140, 86, 75),
    (227, 119, 194),
    (23, 190, 207),
    (188, 189, 34),
    (127, 127, 127),
    (57, 59, 121),
    (173, 73, 74),
)
WALL_COLOR: Rgb = (70, 70, 78)
GHOST_COLOR: Rgb = (150, 150, 150)
ROBOT_COLOR: Rgb = (20, 90, 200)
BEAM_COLOR: Rgb = (250, 190, 30)
#: The latest firing's echoes: black, apart from every space's colour.
ECHO_COLOR: Rgb = (20, 20, 20)
#: Frontier passages (found, not explored) in purple, apart from the beams' yellow.
PASSAGE_COLORS: dict[str, Rgb] = {
    "explored": (30, 170, 80),
    "frontier": (150, 60, 200),
    "blocked": (200, 30, 30),
}
TRAIL_COLORS: dict[str, Rgb] = {
    "true": (110, 110, 110),
    "odom": (220, 60, 60),
    "corrected": (40, 110, 230),
}

#: Heights [m]: things drawn at one height would flicker through each other.
WALL_HEIGHT = 0.5
SONAR_Z = 0.2
ROOM_Z = 0.03
PASSAGE_Z = 0.06
GRAPH_Z = 0.8
TRAIL_Z = {"true": 0.015, "odom": 0.02, "corrected": 0.025}

LAYERS: dict[str, tuple[str, str]] = {
    # layer: (root node, label in the GUI)
    "walls": ("/truth/walls", "true walls"),
    "ghost": ("/truth/robot", "true robot (ghost)"),
    "robot": ("/map/robot", "robot (map's belief)"),
    "sonar": ("/sonar", "sonar beams and echoes"),
    "echoes": ("/echoes", "echoes per space"),
    "rooms": ("/map/rooms", "fitted rectangles"),
    "passages": ("/map/passages", "passages"),
    "graph": ("/map/graph", "room graph"),
    "trail_true": ("/trails/true", "trail: true"),
    "trail_odom": ("/trails/odom", "trail: odometry"),
    "trail_corrected": ("/trails/corrected", "trail: corrected"),
}


#: What each colour means, for the Layers tab.
LEGEND = """\
**Colours**

- black dots: the latest sonar echoes; yellow lines: their beams
- each space's echoes and rectangle: the space's own colour
- passages: green explored, purple found but not yet explored, red too narrow
- trails: grey the true path, red odometry, blue the corrected pose
- robot: blue disc where the map believes it is, grey ghost where it truly is
"""


def space_color(space: int) -> Rgb:
    """The colour of a space (``-1``, no space: grey)."""
    return PALETTE[space % len(PALETTE)] if space >= 0 else (128, 128, 128)


def yaw_wxyz(theta: float) -> tuple[float, float, float, float]:
    """The quaternion (w, x, y, z) of a rotation by ``theta`` [rad] about +z."""
    return (math.cos(theta / 2), 0.0, 0.0, math.sin(theta / 2))


def lift(points: npt.ArrayLike, z: float) -> npt.NDArray[np.float32]:
    """(N, 2) points [m] as (N, 3) float32 at height ``z``."""
    pts = np.asarray(points, dtype=np.float32).reshape(-1, 2)
    return np.concatenate([pts, np.full((len(pts), 1), z, dtype=np.float32)], axis=1)


def polyline_segments(points: npt.ArrayLike, z: float) -> npt.NDArray[np.float32]:
    """(N, 2) points of a path as (N − 1, 2, 3) segments at height ``z``."""
    p = lift(points, z)
    if len(p) < 2:
        return np.zeros((0, 2, 3), dtype=np.float32)
    return np.stack([p[:-1], p[1:]], axis=1)


def rectangle_segments(pose: Pose2, width: float, height: float, z: float) -> npt.NDArray[Any]:
    """The four sides of a rectangle centred at ``pose`` as (4, 2, 3) segments."""
    hw, hh = width / 2, height / 2
    corners = pose.apply(np.array([(-hw, -hh), (hw, -hh), (hw, hh), (-hw, hh)]))
    return polyline_segments(np.concatenate([corners, corners[:1]]), z)


def wall_mesh(segments: npt.ArrayLike, height: float) -> tuple[npt.NDArray[Any], npt.NDArray[Any]]:
    """Vertical quads over (M, 2, 2) wall segments: (4M, 3) vertices, (2M, 3) faces."""
    seg = np.asarray(segments, dtype=np.float32).reshape(-1, 2, 2)
    m = len(seg)
    verts = np.zeros((m, 4, 3), dtype=np.float32)
    verts[:, 0, :2], verts[:, 1, :2] = seg[:, 0], seg[:, 1]
    verts[:, 2, :2], verts[:, 3, :2] = seg[:, 1], seg[:, 0]
    verts[:, 2:, 2] = height
    base = 4 * np.arange(m, dtype=np.uint32)[:, None]
    faces = np.concatenate([base + [0, 1, 2], base + [0, 2, 3]]).reshape(-1, 3)
    return verts.reshape(-1, 3), faces.astype(np.uint32)


def walls_key(world: Scenario) -> tuple[Any, ...]:
    """What identifies a world's drawing (walls are redrawn only when they change)."""
    segments = np.ascontiguousarray(world.world.segments)
    return (world.name, segments.shape, hashlib.blake2b(segments.tobytes()).hexdigest())


class SceneDrawer:
    """Draws view states into ``scene`` (a ``ViserServer.scene``)."""

    def __init__(self, scene: viser.SceneApi) -> None:
        self.scene = scene
        self.roots: dict[str, viser.SceneNodeHandle] = {}
        self._walls_key: tuple[Any, ...] | None = None
        self._chunks_sent: dict[str, int] = {}  # node name -> chunk version drawn
        # What each room, passage and graph node was last drawn from: unchanged ones are
        # not sent again.
        self._rooms: dict[int, tuple[Any, ...]] = {}
        self._passages: dict[int, tuple[Any, ...]] = {}
        self._graph_nodes: dict[int, tuple[Any, ...]] = {}
        self.frames = 0
        self._clears: int | None = None  # ViewState.clears when last drawn
        for layer, (name, _) in LAYERS.items():
            self.roots[layer] = scene.add_frame(name, show_axes=False)
        self._build_robots()
        self._beams = scene.add_line_segments(
            "/sonar/beams", np.zeros((0, 2, 3), np.float32), BEAM_COLOR, thickness=0.015
        )
        self._hits = scene.add_point_cloud(
            "/sonar/hits",
            np.zeros((0, 3), np.float32),
            ECHO_COLOR,
            point_size=0.09,
            point_shape="circle",
            precision="float32",
        )

    def _build_robots(self) -> None:
        s = self.scene
        s.add_cylinder(
            "/truth/robot/body",
            radius=ROBOT_RADIUS,
            height=0.2,
            color=GHOST_COLOR,
            opacity=0.35,
            position=(0.0, 0.0, 0.1),
            cast_shadow=False,
        )
        s.add_line_segments(
            "/truth/robot/heading",
            np.array([[[0, 0, 0.22], [0.4, 0, 0.22]]], np.float32),
            GHOST_COLOR,
            thickness=0.04,
        )
        s.add_cylinder(
            "/map/robot/body",
            radius=ROBOT_RADIUS,
            height=0.22,
            color=ROBOT_COLOR,
            position=(0.0, 0.0, 0.11),
        )
        s.add_line_segments(
            "/map/robot/heading",
            np.array([[[0, 0, 0.24], [0.45, 0, 0.24]]], np.float32),
            (255, 255, 255),
            thickness=0.06,
        )

    # ---- layers -------------------------------------------------------------------------------

    def set_visible(self, layer: str, visible: bool) -> None:
        """Switch a layer (a key of :data:`LAYERS`) on or off."""
        self.roots[layer].visible = visible

    def draw(self, state: ViewState) -> None:
        """Draw what changed in ``state`` since the last call; clears its dirty marks.

        A state cleared since the last call (a reset) has everything drawn from it removed
        first: its echoes and trails start over with the same chunk numbers."""
        if state.clears != self._clears:
            if self._clears is not None:
                self.clear()
            self._clears = state.clears
        dirty = state.dirty
        if "walls" in dirty and state.scenario is not None:
            self.draw_walls(state.scenario)
        if dirty & {"ghost", "robot"}:
            self._draw_robots(state)
        if "sonar" in dirty:
            self._draw_sonar(state)
        if "echoes" in dirty:
            self._draw_echoes(state.echoes)
        if "rooms" in dirty:
            self._draw_rooms(state)
        if "passages" in dirty:
            self._draw_passages(state)
        if "graph" in dirty:
            self._draw_graph(state)
        if "trails" in dirty:
            for name, trail in state.trails.items():
                self._draw_chunks(
                    f"/trails/{name}", trail, TRAIL_COLORS[name], lines=True, z=TRAIL_Z[name]
                )
        state.dirty = set()
        self.frames += 1

    def clear(self) -> None:
        """Remove everything a session drew (rooms, passages, graph, echoes, trails)."""
        for rid in self._rooms:
            self.scene.remove_by_name(f"/map/rooms/{rid}")
        for pid in self._passages:
            self.scene.remove_by_name(f"/map/passages/{pid}")
        for nid in self._graph_nodes:
            self.scene.remove_by_name(f"/map/graph/node/{nid}")
        self.scene.remove_by_name("/map/graph/edges")
        roots = {name for name, _ in LAYERS.values()}
        parents = {name.rsplit("/", 1)[0] for name in self._chunks_sent}
        for name in [*self._chunks_sent, *(parents - roots)]:
            self.scene.remove_by_name(name)
        self._rooms, self._passages, self._graph_nodes = {}, {}, {}
        self._chunks_sent = {}
        self._beams.points = np.zeros((0, 2, 3), np.float32)
        self._hits.points = np.zeros((0, 3), np.float32)

    def draw_walls(self, world: Scenario) -> bool:
        """Draw the world's true walls, unless they are already drawn; whether it drew."""
        key = walls_key(world)
        if key == self._walls_key:
            return False
        self._walls_key = key
        segments = world.world.segments
        seg3 = np.concatenate(
            [lift(segments[:, 0], 0.0)[:, None], lift(segments[:, 1], 0.0)[:, None]], axis=1
        )
        self.scene.add_line_segments("/truth/walls/lines", seg3, WALL_COLOR, thickness=0.06)
        verts, faces = wall_mesh(segments, WALL_HEIGHT)
        self.scene.add_mesh_simple(
            "/truth/walls/mesh",
            verts,
            faces,
            color=(185, 185, 195),
            opacity=0.45,
            side="double",
            cast_shadow=False,
            receive_shadow=False,
        )
        return True

    def _draw_robots(self, state: ViewState) -> None:
        if state.true_pose is not None:
            ghost = self.roots["ghost"]
            ghost.position = (state.true_pose.x, state.true_pose.y, 0.0)
            ghost.wxyz = yaw_wxyz(state.true_pose.theta)
        if state.corrected_pose is not None:
            w = state.world(state.corrected_pose)
            robot = self.roots["robot"]
            robot.position = (w.x, w.y, 0.0)
            robot.wxyz = yaw_wxyz(w.theta)

    def _draw_sonar(self, state: ViewState) -> None:
        beams = state.beams
        if beams is None or len(beams.points) == 0:
            self._beams.points = np.zeros((0, 2, 3), np.float32)
            self._hits.points = np.zeros((0, 3), np.float32)
            return
        hits = lift(beams.points, SONAR_Z)
        origin = np.broadcast_to(
            np.array([beams.origin[0], beams.origin[1], SONAR_Z], np.float32), hits.shape
        )
        self._beams.points = np.stack([origin, hits], axis=1)
        self._hits.points = hits

    def _draw_echoes(self, echoes: dict[int, Chunked]) -> None:
        for space, buf in echoes.items():
            self._draw_chunks(f"/echoes/{space}", buf, space_color(space), lines=False, z=SONAR_Z)

    def _draw_chunks(self, prefix: str, buf: Chunked, color: Rgb, lines: bool, z: float) -> None:
        for k, (chunk, version) in enumerate(zip(buf.chunks, buf.versions, strict=True)):
            name = f"{prefix}/{k}"
            if self._chunks_sent.get(name) == version:
                continue
            if lines:
                self.scene.add_line_segments(
                    name, polyline_segments(chunk, z), color, thickness=0.03
                )
            else:
                self.scene.add_point_cloud(
                    name,
                    lift(chunk, z),
                    color,
                    point_size=0.045,
                    point_shape="circle",
                    precision="float32",
                )
            self._chunks_sent[name] = version
        # Chunks the buffer no longer has (a reset made it shorter).
        stale = [
            n
            for n in self._chunks_sent
            if n.startswith(prefix + "/") and int(n.rsplit("/", 1)[1]) >= len(buf.chunks)
        ]
        for name in stale:
            self.scene.remove_by_name(name)
            del self._chunks_sent[name]

    def _draw_rooms(self, state: ViewState) -> None:
        for rid in set(self._rooms) - set(state.rooms):
            self.scene.remove_by_name(f"/map/rooms/{rid}")
            del self._rooms[rid]
        for rid, room in state.rooms.items():
            pose = state.world(room)
            w, h = float(room["width"]), float(room["height"])
            final = rid in state.final_rooms
            sig = (pose, w, h, final)
            if self._rooms.get(rid) == sig:
                continue
            self._rooms[rid] = sig
            color = space_color(rid)
            name = f"/map/rooms/{rid}"
            self.scene.add_line_segments(
                name,
                rectangle_segments(pose, w, h, ROOM_Z),
                color,
                thickness=0.07 if final else 0.03,
            )
            self.scene.add_box(
                f"{name}/floor",
                color=color,
                dimensions=(w, h, 0.01),
                opacity=0.22 if final else 0.08,
                position=(pose.x, pose.y, 0.005),
                wxyz=yaw_wxyz(pose.theta),
                cast_shadow=False,
                receive_shadow=False,
            )
            self.scene.add_label(
                f"{name}/label",
                f"space {rid}" if final else f"space {rid} (fitting)",
                position=(pose.x, pose.y, ROOM_Z),
                font_screen_scale=0.8,
            )

    def _draw_passages(self, state: ViewState) -> None:
        for pid in set(self._passages) - set(state.passages):
            self.scene.remove_by_name(f"/map/passages/{pid}")
            del self._passages[pid]
        for pid, passage in state.passages.items():
            seg = self._passage_segment(state, passage)
            kind = passage_kind(passage)
            sig = (seg.tobytes(), kind)
            if self._passages.get(pid) == sig:
                continue
            self._passages[pid] = sig
            self.scene.add_line_segments(
                f"/map/passages/{pid}", seg, PASSAGE_COLORS[kind], thickness=0.14
            )

    @staticmethod
    def _passage_segment(state: ViewState, passage: dict[str, Any]) -> npt.NDArray[Any]:
        origin = state.rooms.get(int(passage.get("from", -1)))
        centre = state.world({"x": passage["x"], "y": passage["y"], "theta": 0.0})
        theta = state.world(origin).theta if origin is not None else state.map_to_world.theta
        if passage.get("wall") in ("left", "right"):
            theta += math.pi / 2
        half = float(passage.get("width", 0.8)) / 2
        d = np.array([math.cos(theta), math.sin(theta)]) * half
        return polyline_segments(np.array([centre.xy - d, centre.xy + d]), PASSAGE_Z)

    def _draw_graph(self, state: ViewState) -> None:
        centres = {rid: state.world(room).xy for rid, room in state.rooms.items()}
        for nid in set(self._graph_nodes) - set(centres):
            self.scene.remove_by_name(f"/map/graph/node/{nid}")
            del self._graph_nodes[nid]
        for rid, xy in centres.items():
            sig = (float(xy[0]), float(xy[1]))
            if self._graph_nodes.get(rid) == sig:
                continue
            self._graph_nodes[rid] = sig
            self.scene.add_icosphere(
                f"/map/graph/node/{rid}",
                radius=0.18,
                color=space_color(rid),
                position=(float(xy[0]), float(xy[1]), GRAPH_Z),
                cast_shadow=False,
            )
        segs, colors = graph_edges(state, centres)
        if len(segs):
            self.scene.add_line_segments("/map/graph/edges", segs, colors, thickness=0.05)
        else:
            self.scene.remove_by_name("/map/graph/edges")


def passage_kind(passage: dict[str, Any]) -> str:
    """``explored`` (leads to a known space), ``frontier`` or ``blocked`` (not traversable)."""
    if passage.get("to") is not None:
        return "explored"
    return "frontier" if passage.get("traversable", True) else "blocked"


def graph_edges(
    state: ViewState, centres: dict[int, npt.NDArray[np.float64]]
) -> tuple[npt.NDArray[np.float32], npt.NDArray[np.uint8]]:
    """Edges of the room graph: from a space's node down through each of its passages' centre
    (at the graph's height) to the other space's node; a frontier passage ends at its centre.

    Returns (E, 2, 3) segments and (E, 2, 3) colours.
    """
    segs: list[npt.NDArray[np.float32]] = []
    cols: list[Rgb] = []
    for passage in state.passages.values():
        ends: Iterable[Any] = (passage.get("from"), passage.get("to"))
        mid = state.world({"x": passage["x"], "y": passage["y"], "theta": 0.0}).xy
        color = PASSAGE_COLORS[passage_kind(passage)]
        for end in ends:
            if end is None or int(end) not in centres:
                continue
            segs.append(polyline_segments(np.array([centres[int(end)], mid]), GRAPH_Z))
            cols.append(color)
    if not segs:
        return np.zeros((0, 2, 3), np.float32), np.zeros((0, 2, 3), np.uint8)
    colors = np.repeat(np.asarray(cols, dtype=np.uint8)[:, None, :], 2, axis=1)
    return np.concatenate(segs), colors
