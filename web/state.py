"""What the viewer shows, built from a session's stream: plain data, no viser.

:class:`ViewState` folds the stream's messages (events, snapshots, resets) into poses, trails,
echoes, rectangles and passages, and marks which layers changed since the last frame. The
drawing layer (:mod:`web.scene`) reads it; nothing here draws.

Frames
------
Events carry the true pose in ``world``, odometry in ``odom`` and whatever the mapper believes
in ``map``. ``odom`` sits at the robot's start pose in the world. ``map`` equals ``odom`` until
the first space is explored; then it moves to that space (its centre and axes) and stays
there. Events do not say where it went, so the first ``room_fitted`` with ``final`` for
space 0 asks the caller to fetch the session's ``map_to_world`` (:meth:`ViewState.apply`
returns True) — it is constant from then on, so any later state of the same run has it
right. (A ``room_fitted`` event that carries ``map_to_world`` itself needs no fetch.)

Points (echoes, trails) are stored in ``world`` as they arrive, through the frame that was
current then; rectangles, passages and the graph are kept in ``map`` and placed at drawing
time.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import numpy.typing as npt

from core.geometry import Pose2
from core.metrics import Truth, score_map
from core.scenario import Scenario
from web.source import Message

FloatArray = npt.NDArray[np.float64]

#: Layers the state marks dirty; :mod:`web.scene` has one drawing routine per layer.
LAYERS = (
    "walls",
    "ghost",
    "robot",
    "sonar",
    "echoes",
    "rooms",
    "passages",
    "graph",
    "trails",
    "panel",
)
#: Trails: positions closer than this to the previous one are not added [m].
TRAIL_STEP = 0.01


class Chunked:
    """Rows appended in chunks of at most ``size``, so that a drawing re-sends only the newest.

    ``chunks[k]`` is an (n_k, 2) float32 array; all but the last are full. ``versions[k]``
    changes whenever chunk k does. With ``overlap`` each new chunk starts with the last row of
    the previous one (polylines stay connected across chunks).
    """

    def __init__(self, size: int = 1024, overlap: bool = False) -> None:
        if size < 2:
            raise ValueError(f"chunk size must be at least 2, got {size}")
        self.size = size
        self.overlap = overlap
        self.chunks: list[npt.NDArray[np.float32]] = []
        self.versions: list[int] = []
        self._count = 0

    def __len__(self) -> int:
        return self._count

    @property
    def last(self) -> npt.NDArray[np.float32] | None:
        """The last row added, or None."""
        return self.chunks[-1][-1] if self.chunks else None

    def extend(self, rows: npt.ArrayLike) -> None:
        """Append (N, 2) rows [m]."""
        new = np.asarray(rows, dtype=np.float32).reshape(-1, 2)
        self._count += len(new)
        while len(new):
            if not self.chunks or len(self.chunks[-1]) >= self.size:
                head = self.chunks[-1][-1:] if (self.overlap and self.chunks) else new[:0]
                self.chunks.append(head.copy())
                self.versions.append(0)
            room = self.size - len(self.chunks[-1])
            self.chunks[-1] = np.concatenate([self.chunks[-1], new[:room]])
            self.versions[-1] += 1
            new = new[room:]

    def all(self) -> npt.NDArray[np.float32]:
        """Every row, in order (overlapping rows repeated)."""
        if not self.chunks:
            return np.zeros((0, 2), dtype=np.float32)
        return np.concatenate(self.chunks)


class Trail(Chunked):
    """A path: positions [m], a new one only when it moved at least ``step``."""

    def __init__(self, size: int = 128, step: float = TRAIL_STEP) -> None:
        super().__init__(size, overlap=True)
        self.step = step

    def add(self, x: float, y: float) -> None:
        last = self.last
        if last is not None and math.hypot(x - float(last[0]), y - float(last[1])) < self.step:
            return
        self.extend([(x, y)])


@dataclass
class Beams:
    """The latest sonar firing as the mapper saw it: robot position and echoes (world) [m]."""

    origin: tuple[float, float]
    points: FloatArray
    seq: int


def _pose(data: object) -> Pose2 | None:
    if not isinstance(data, dict):
        return None
    try:
        return Pose2.from_dict({k: data[k] for k in ("x", "y", "theta") if k in data})
    except ValueError:
        return None


@dataclass
class Panel:
    """The live panel's numbers."""

    session: str | None = None
    plan: str = ""
    phase: str = "start"
    space: int | None = None
    seq: int = -1
    done: bool = False
    spaces: int = 0
    passages: int = 0
    #: Passages not traversable: too narrow for the robot, or given up by the explorer
    #: (it never got near them, or could not get through).
    blocked: int = 0
    corrections: int = 0
    pose_error: float | None = None
    odometry_error: float | None = None
    map_error: float | None = None
    rooms_matched: int | None = None
    rooms_true: int = 0


@dataclass
class ViewState:
    """The viewer's picture of one session, folded from its stream."""

    scenario: Scenario | None = None
    odom_to_world: Pose2 = field(default_factory=Pose2.identity)
    map_to_world: Pose2 = field(default_factory=Pose2.identity)
    frame_fixed: bool = False
    generation: int = 0
    true_pose: Pose2 | None = None
    odom_pose: Pose2 | None = None
    corrected_pose: Pose2 | None = None
    beams: Beams | None = None
    echoes: dict[int, Chunked] = field(default_factory=dict)
    rooms: dict[int, dict[str, Any]] = field(default_factory=dict)
    final_rooms: set[int] = field(default_factory=set)
    passages: dict[int, dict[str, Any]] = field(default_factory=dict)
    trails: dict[str, Trail] = field(default_factory=dict)
    panel: Panel = field(default_factory=Panel)
    dirty: set[str] = field(default_factory=lambda: set(LAYERS))
    events: int = 0
    #: How many times the state was cleared (a reset, a snapshot, another session): a drawer
    #: that saw another count must clear its scene before drawing.
    clears: int = 0
    #: Snapshots taken in place of events (the stream's history no longer had them).
    snapshots: int = 0
    _truth: Truth | None = None
    _score_due: bool = False

    def __post_init__(self) -> None:
        self.clear(self.scenario)

    # ---- whole-state changes ------------------------------------------------------------------

    def clear(self, world: Scenario | None, session: str | None = None) -> None:
        """Forget everything; start over in ``world`` (the robot at its start pose)."""
        changed_world = world is not self.scenario
        self.scenario = world
        start = world.start if world is not None else Pose2.identity()
        self.odom_to_world = start
        self.map_to_world = start
        self.frame_fixed = False
        self.true_pose = start if world is not None else None
        self.odom_pose = Pose2.identity() if world is not None else None
        self.corrected_pose = Pose2.identity() if world is not None else None
        self.beams = None
        self.echoes = {}
        self.rooms = {}
        self.final_rooms = set()
        self.passages = {}
        self.trails = {"true": Trail(), "odom": Trail(), "corrected": Trail()}
        truth = world.truth if world is not None else None
        self.panel = Panel(
            session=session,
            plan=world.name if world is not None else "",
            rooms_true=truth.n_rooms if truth is not None else 0,
        )
        self.events = 0
        if changed_world or (self._truth is None and truth is not None):
            self._truth = truth
        self._score_due = False
        self.clears += 1
        self.dirty = set(LAYERS)

    def load(self, state: dict[str, Any], keep_echoes: bool) -> None:
        """Take a session state (``{..., "snapshot": {...}}``) as the whole picture.

        Echoes are not in a state: with ``keep_echoes`` those already gathered stay (the
        stream skipped some events), otherwise they are dropped (the session was reset).
        """
        echoes = self.echoes if keep_echoes else {}
        self.clear(self.scenario, self.panel.session)
        self.echoes = echoes
        self.generation = int(state.get("generation", 0))
        snap = state.get("snapshot") or {}
        mp = snap.get("map") or {}
        self.odom_to_world = _pose(mp.get("odom_to_world")) or self.odom_to_world
        self.map_to_world = _pose(mp.get("map_to_world")) or self.map_to_world
        self.rooms = {int(r["id"]): dict(r) for r in mp.get("rooms", [])}
        self.final_rooms = set(self.rooms)
        self.frame_fixed = bool(self.rooms)
        self.passages = {int(p["id"]): dict(p) for p in mp.get("passages", [])}
        poses = snap.get("poses") or {}
        self.true_pose = _pose(poses.get("true")) or self.true_pose
        self.odom_pose = _pose(poses.get("odom")) or self.odom_pose
        self.corrected_pose = _pose(poses.get("corrected")) or self.corrected_pose
        traj = mp.get("trajectory") or {}
        for name, frame in (
            ("true", Pose2.identity()),
            ("odom", self.odom_to_world),
            ("corrected", self.map_to_world),
        ):
            rows = np.asarray(traj.get(name) or [], dtype=np.float64).reshape(-1, 3)
            for x, y in frame.apply(rows[:, :2]) if len(rows) else ():
                self.trails[name].add(float(x), float(y))
        p = self.panel
        p.phase = str(snap.get("phase", p.phase))
        p.space = snap.get("space")
        p.done = bool(snap.get("done", False))
        p.seq = int(snap.get("seq", 0)) - 1
        counters = snap.get("counters") or {}
        p.corrections = int(counters.get("corrections", 0))
        self._count()
        self._update_pose_error()
        self._score_due = True
        self.dirty = set(LAYERS)

    def set_map_to_world(self, pose: Pose2, corrected: Pose2 | None = None) -> None:
        """The map frame's final place in the world (see the module notes).

        ``corrected`` is the robot's believed pose in the new map frame (from the same state),
        until the next event says where it is.
        """
        self.map_to_world = pose
        if corrected is not None:
            self.corrected_pose = corrected
        self.frame_fixed = True
        self._update_pose_error()
        self._score_due = True
        self.dirty |= {"robot", "rooms", "passages", "graph", "panel"}

    # ---- the stream ---------------------------------------------------------------------------

    def apply(self, message: Message) -> bool:
        """Fold one message in; True when the caller must fetch ``map_to_world`` now."""
        if message.kind == "event":
            return self.apply_event(message.data)
        self.load(message.data, keep_echoes=message.kind == "snapshot")
        if message.kind == "snapshot":
            self.snapshots += 1
        return False

    def apply_event(self, event: dict[str, Any]) -> bool:
        """Fold one event (``{"seq", "kind", "data"}``) in; see :meth:`apply`."""
        kind = event.get("kind")
        data = event.get("data") or {}
        self.events += 1
        self.panel.seq = int(event.get("seq", self.panel.seq + 1))
        handler = _HANDLERS.get(str(kind))
        need = handler(self, data) if handler is not None else False
        self.dirty.add("panel")
        return need

    def _on_pose(self, data: dict[str, Any]) -> bool:
        true, odom, corrected = (_pose(data.get(k)) for k in ("true", "odom", "corrected"))
        if true is not None:
            self.true_pose = true
            self.trails["true"].add(true.x, true.y)
        if odom is not None:
            self.odom_pose = odom
            w = self.odom_to_world @ odom
            self.trails["odom"].add(w.x, w.y)
        if corrected is not None:
            self._set_corrected(corrected)
        self.dirty |= {"ghost", "robot", "trails"}
        return False

    def _set_corrected(self, corrected: Pose2) -> None:
        self.corrected_pose = corrected
        w = self.map_to_world @ corrected
        self.trails["corrected"].add(w.x, w.y)
        self._update_pose_error()

    def _on_readings(self, data: dict[str, Any]) -> bool:
        pose = _pose(data.get("pose"))
        pts = np.asarray(data.get("points") or [], dtype=np.float64).reshape(-1, 2)
        world = self.map_to_world.apply(pts) if len(pts) else pts
        if pose is not None:
            origin = self.map_to_world @ pose
            self.beams = Beams((origin.x, origin.y), world, self.panel.seq)
        if len(world):
            space = data.get("space")
            key = int(space) if isinstance(space, int) else -1
            self.echoes.setdefault(key, Chunked()).extend(world)
            self.dirty.add("echoes")
        self.dirty.add("sonar")
        return False

    def _on_room(self, data: dict[str, Any]) -> bool:
        room = data.get("room")
        if not isinstance(room, dict) or "id" not in room:
            return False
        rid = int(room["id"])
        self.rooms[rid] = dict(room)
        final = bool(data.get("final"))
        if final:
            self.final_rooms.add(rid)
        self._count()
        self._score_due = True
        self.dirty |= {"rooms", "graph"}
        if final and rid == 0 and not self.frame_fixed:
            known = _pose(data.get("map_to_world"))
            if known is not None:
                self.set_map_to_world(known)
                return False
            return True
        return False

    def _on_passage(self, data: dict[str, Any]) -> bool:
        passage = data.get("passage")
        if not isinstance(passage, dict) or "id" not in passage:
            return False
        self.passages[int(passage["id"])] = dict(passage)
        self._count()
        self._score_due = True
        self.dirty |= {"passages", "graph"}
        return False

    def _on_merged(self, data: dict[str, Any]) -> bool:
        """A space taken for one mapped before it: gone, with the passages it joined to
        that one (the others come again as ``passage_found``)."""
        room = data.get("room")
        if not isinstance(room, int):
            return False
        self.rooms.pop(room, None)
        self.final_rooms.discard(room)
        for pid in data.get("passages_removed") or ():
            if isinstance(pid, int):
                self.passages.pop(pid, None)
        self._count()
        self._score_due = True
        self.dirty |= {"rooms", "passages", "graph"}
        return False

    def _on_correction(self, data: dict[str, Any]) -> bool:
        after = _pose(data.get("after"))
        if after is not None:
            self._set_corrected(after)
        self.panel.corrections += 1
        self.dirty |= {"robot", "trails"}
        return False

    def _on_phase(self, data: dict[str, Any]) -> bool:
        self.panel.phase = str(data.get("phase", self.panel.phase))
        if "space" in data:
            self.panel.space = data["space"]
        return False

    def _on_done(self, data: dict[str, Any]) -> bool:
        self.panel.phase = "done"
        self.panel.done = True
        return False

    # ---- derived numbers ----------------------------------------------------------------------

    def _count(self) -> None:
        self.panel.spaces = len(self.final_rooms)
        self.panel.passages = len(self.passages)
        self.panel.blocked = sum(not p.get("traversable", True) for p in self.passages.values())

    def _update_pose_error(self) -> None:
        p = self.panel
        if self.true_pose is None:
            return
        if self.corrected_pose is not None:
            p.pose_error = self.true_pose.distance_to(self.map_to_world @ self.corrected_pose)
        if self.odom_pose is not None:
            p.odometry_error = self.true_pose.distance_to(self.odom_to_world @ self.odom_pose)

    def map_doc(self) -> dict[str, Any]:
        """The rooms and passages so far as a SPEC §5 map (for scoring and downloads)."""
        return {
            "format": "roomgraph.map/1",
            "rooms": [self.rooms[k] for k in sorted(self.rooms)],
            "passages": [self.passages[k] for k in sorted(self.passages)],
            "map_to_world": self.map_to_world.to_dict(),
            "odom_to_world": self.odom_to_world.to_dict(),
            "options": {},
        }

    def update_score(self) -> None:
        """Score the map so far against the plan, if it changed (the map error)."""
        if not self._score_due or self._truth is None:
            return
        self._score_due = False
        if not self.rooms:
            self.panel.map_error, self.panel.rooms_matched = None, 0
            return
        try:
            score = score_map(self.map_doc(), self._truth)
        except ValueError:
            self.panel.map_error, self.panel.rooms_matched = None, None
            return
        self.panel.map_error = score.mean_centre_error
        self.panel.rooms_matched = len(score.matched)

    def world(self, pose: dict[str, Any] | Pose2) -> Pose2:
        """A map-frame pose (or ``{"x", "y", "theta"}``) in the world."""
        p = pose if isinstance(pose, Pose2) else _pose(pose)
        return self.map_to_world @ (p or Pose2.identity())


_HANDLERS = {
    "pose": ViewState._on_pose,
    "readings": ViewState._on_readings,
    "room_fitted": ViewState._on_room,
    "passage_found": ViewState._on_passage,
    "pose_corrected": ViewState._on_correction,
    "phase": ViewState._on_phase,
    "room_merged": ViewState._on_merged,
    "done": ViewState._on_done,
}
