"""The floor-plan editor's model: a draft plan and the edits a user makes to it, no viser.

A :class:`Draft` is a plan being drawn: rooms, doors, obstacles and a start pose that need
not be valid yet. Edits are pure functions from draft to draft (:func:`add_room`,
:func:`add_door`, :func:`move`, :func:`delete`, :func:`set_start`); each refuses, with an
:class:`EditError` that says why, only what it cannot even represent (a room of zero size, a
door where no two rooms share a wall). Everything else SPEC §2 forbids — overlapping rooms,
doors that do not fit — stays drawable and is listed by :meth:`Draft.problems`, exactly as
the service will list it on saving.

:class:`Editor` holds the current draft, the undo history, the tool and the half-drawn room;
the viewer turns clicks on the floor into :meth:`Editor.click` calls.

Coordinates are the world frame [m]; clicks snap to a 0.1 m grid.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Any, Literal

import numpy as np
import numpy.typing as npt

from core.floorplan import (
    EPS,
    FORMAT,
    MAX_WALL_GAP,
    Door,
    FloorPlan,
    Obstacle,
    PlanError,
    Room,
)
from core.geometry import Pose2

#: Grid the clicks snap to [m].
SNAP = 0.1
#: Shortest side of a drawn room [m].
MIN_ROOM_SIDE = 0.5
#: How far from a wall a click may land and still mean that wall [m].
WALL_TOLERANCE = 0.35
DEFAULT_DOOR_WIDTH = 0.9

Tool = Literal["room", "door", "select", "move", "start"]
TOOLS: tuple[Tool, ...] = ("room", "door", "select", "move", "start")


class EditError(ValueError):
    """An edit that cannot be made; the message says why, as a sentence."""


def snap(value: float, step: float = SNAP) -> float:
    """``value`` on the nearest multiple of ``step`` (no ``-0.0``, no 0.30000000000000004)."""
    return round(round(value / step) * step, 9) + 0.0


def _clean(value: float) -> float:
    """``value`` without the float noise of sums of grid steps (-0.6000000000000001 → -0.6)."""
    return round(value, 9) + 0.0


def snap_point(x: float, y: float, step: float = SNAP) -> tuple[float, float]:
    return snap(x, step), snap(y, step)


@dataclass(frozen=True)
class Selection:
    """A picked room or door, by id."""

    kind: Literal["room", "door"]
    id: str


@dataclass(frozen=True)
class Draft:
    """A floor plan being drawn (world frame, metres); not necessarily valid."""

    name: str = "my floor"
    rooms: tuple[Room, ...] = ()
    doors: tuple[Door, ...] = ()
    obstacles: tuple[Obstacle, ...] = ()
    start: Pose2 | None = None

    @classmethod
    def from_plan(cls, plan: FloorPlan) -> Draft:
        """A draft to edit an existing plan."""
        return cls(plan.name, plan.rooms, plan.doors, plan.obstacles, plan.start)

    def room(self, room_id: str) -> Room | None:
        return next((r for r in self.rooms if r.id == room_id), None)

    def door(self, door_id: str) -> Door | None:
        return next((d for d in self.doors if d.id == door_id), None)

    def start_pose(self) -> Pose2:
        """The start pose, or the first room's centre when none was set."""
        if self.start is not None:
            return self.start
        if self.rooms:
            return Pose2(self.rooms[0].x, self.rooms[0].y, 0.0)
        return Pose2.identity()

    def to_dict(self) -> dict[str, Any]:
        """The draft as floor-plan JSON (SPEC §2)."""
        return {
            "format": FORMAT,
            "name": self.name,
            "rooms": [r.to_dict() for r in self.rooms],
            "doors": [d.to_dict() for d in self.doors],
            "obstacles": [o.to_dict() for o in self.obstacles],
            "start": self.start_pose().to_dict(),
        }

    def problems(self) -> list[str]:
        """Every rule of SPEC §2 the draft breaks, with its JSON path; empty when valid."""
        try:
            FloorPlan.from_dict(self.to_dict())
        except PlanError as exc:
            return list(exc.problems)
        return []

    def to_plan(self) -> FloorPlan:
        """The draft as a plan. Raises PlanError listing every problem."""
        return FloorPlan.from_dict(self.to_dict())


def _next_id(prefix: str, taken: set[str]) -> str:
    k = 1
    while f"{prefix}{k}" in taken:
        k += 1
    return f"{prefix}{k}"


def room_from_corners(a: tuple[float, float], b: tuple[float, float]) -> tuple[float, ...]:
    """(x, y, width, height) of the axis-aligned rectangle with opposite corners a and b,
    both snapped.

    Raises
    ------
    EditError
        A side shorter than :data:`MIN_ROOM_SIDE`.
    """
    (x0, y0), (x1, y1) = snap_point(*a), snap_point(*b)
    w, h = round(abs(x1 - x0), 9), round(abs(y1 - y0), 9)
    if w < MIN_ROOM_SIDE or h < MIN_ROOM_SIDE:
        raise EditError(
            f"a room needs sides of at least {MIN_ROOM_SIDE} m; "
            f"these corners give {w:.1f} m × {h:.1f} m"
        )
    return round((x0 + x1) / 2, 9) + 0.0, round((y0 + y1) / 2, 9) + 0.0, w, h


def add_room(draft: Draft, a: tuple[float, float], b: tuple[float, float]) -> Draft:
    """The draft with a new axis-aligned room whose opposite corners are a and b."""
    x, y, w, h = room_from_corners(a, b)
    rid = _next_id("room", {r.id for r in draft.rooms})
    return replace(draft, rooms=(*draft.rooms, Room(rid, x, y, w, h)))


@dataclass(frozen=True)
class WallHit:
    """A click near side ``side`` of room ``room``: ``along`` the side from the room's centre,
    ``out`` outside the side's line (negative: inside the room) [m]."""

    room: Room
    side: str
    along: float
    out: float


def _walls_near(room: Room, x: float, y: float, tolerance: float) -> list[WallHit]:
    u, v = (float(c) for c in room.local((x, y)))
    hw, hh = room.width / 2, room.height / 2
    out = []
    for side, along, dist, half in (
        ("top", u, v - hh, hw),
        ("bottom", u, -v - hh, hw),
        ("right", v, u - hw, hh),
        ("left", v, -u - hw, hh),
    ):
        if -tolerance <= dist <= MAX_WALL_GAP + tolerance and abs(along) <= half:
            out.append(WallHit(room, side, along, dist))
    return out


@dataclass(frozen=True)
class SharedWall:
    """Where a door clicked near a wall would go: between ``a`` and ``b``, centred at (x, y)."""

    a: Room
    b: Room
    x: float
    y: float
    side_a: str
    gap: float


def shared_wall(draft: Draft, x: float, y: float, tolerance: float = WALL_TOLERANCE) -> SharedWall:
    """The wall two rooms share nearest the point (x, y), and the door centre on it.

    The centre is the click projected onto the first room's side, moved to the middle of the
    gap between the two walls; on axis-aligned rooms its position along the wall snaps to
    half the grid.

    Raises
    ------
    EditError
        No two rooms have facing walls within :data:`~core.floorplan.MAX_WALL_GAP` of each
        other at that point.
    """
    hits = [h for r in draft.rooms for h in _walls_near(r, x, y, tolerance)]
    best: tuple[float, SharedWall] | None = None
    for i, ha in enumerate(hits):
        na = ha.room.outward_normal(ha.side)
        for hb in hits[i + 1 :]:
            if hb.room.id == ha.room.id:
                continue
            nb = hb.room.outward_normal(hb.side)
            if float(na @ nb) > -1 + 1e-6:
                continue  # not facing each other
            gap = ha.out + hb.out
            if not -EPS <= gap <= MAX_WALL_GAP + EPS:
                continue
            px, py = ha.room.wall_point(ha.side, ha.along)
            cx, cy = px + na[0] * gap / 2, py + na[1] * gap / 2
            if _axis_aligned(ha.room):
                if ha.side in ("top", "bottom"):
                    cx = snap(cx, SNAP / 2)
                else:
                    cy = snap(cy, SNAP / 2)
            score = abs(ha.out - gap / 2)
            if best is None or score < best[0]:
                best = (score, SharedWall(ha.room, hb.room, cx, cy, ha.side, gap))
    if best is None:
        raise EditError(
            f"no wall shared by two rooms near ({x:.1f}, {y:.1f}); click on the wall between "
            "two rooms that touch (or are at most 0.5 m apart)"
        )
    return best[1]


def _axis_aligned(room: Room) -> bool:
    return abs(math.remainder(room.theta, math.pi / 2)) < 1e-9


def add_door(draft: Draft, x: float, y: float, width: float = DEFAULT_DOOR_WIDTH) -> Draft:
    """The draft with a door of ``width`` [m] in the wall two rooms share near (x, y).

    Raises
    ------
    EditError
        No shared wall there, or a width that is not a positive number.
    """
    if not (isinstance(width, int | float) and math.isfinite(width) and width > 0):
        raise EditError(f"door width must be a positive number of metres, got {width!r}")
    wall = shared_wall(draft, x, y)
    did = _next_id("door", {d.id for d in draft.doors})
    door = Door(did, (wall.a.id, wall.b.id), _clean(wall.x), _clean(wall.y), float(width))
    return replace(draft, doors=(*draft.doors, door))


def pick(draft: Draft, x: float, y: float) -> Selection | None:
    """The door nearest (x, y) within its half width (or 0.3 m), else the room containing it."""
    best: tuple[float, Door] | None = None
    for door in draft.doors:
        d = math.hypot(door.x - x, door.y - y)
        if d <= max(door.width / 2, 0.3) and (best is None or d < best[0]):
            best = (d, door)
    if best is not None:
        return Selection("door", best[1].id)
    for room in draft.rooms:
        if room.contains_point(x, y):
            return Selection("room", room.id)
    return None


def move(draft: Draft, selection: Selection, dx: float, dy: float) -> Draft:
    """The draft with the selected room (and its doors) or door moved by (dx, dy), snapped."""
    dx, dy = snap(dx), snap(dy)
    if selection.kind == "room":
        room = draft.room(selection.id)
        if room is None:
            raise EditError(f"there is no room {selection.id!r} to move")
        rooms = tuple(
            replace(r, x=_clean(r.x + dx), y=_clean(r.y + dy)) if r.id == room.id else r
            for r in draft.rooms
        )
        doors = tuple(
            replace(d, x=_clean(d.x + dx), y=_clean(d.y + dy)) if room.id in d.between else d
            for d in draft.doors
        )
        return replace(draft, rooms=rooms, doors=doors)
    door = draft.door(selection.id)
    if door is None:
        raise EditError(f"there is no door {selection.id!r} to move")
    doors = tuple(
        replace(d, x=_clean(d.x + dx), y=_clean(d.y + dy)) if d.id == door.id else d
        for d in draft.doors
    )
    return replace(draft, doors=doors)


def delete(draft: Draft, selection: Selection) -> Draft:
    """The draft without the selected door, or without the selected room and its doors."""
    if selection.kind == "door":
        if draft.door(selection.id) is None:
            raise EditError(f"there is no door {selection.id!r} to delete")
        return replace(draft, doors=tuple(d for d in draft.doors if d.id != selection.id))
    if draft.room(selection.id) is None:
        raise EditError(f"there is no room {selection.id!r} to delete")
    return replace(
        draft,
        rooms=tuple(r for r in draft.rooms if r.id != selection.id),
        doors=tuple(d for d in draft.doors if selection.id not in d.between),
    )


def set_start(draft: Draft, x: float, y: float, theta: float = 0.0) -> Draft:
    """The draft with the robot starting at (x, y) [m], heading ``theta`` [rad]."""
    sx, sy = snap_point(x, y)
    return replace(draft, start=Pose2(sx, sy, theta))


def floor_point(
    origin: npt.ArrayLike, direction: npt.ArrayLike, height: float = 0.0
) -> tuple[float, float] | None:
    """Where the ray ``origin + t·direction`` (t ≥ 0) meets the plane z = ``height``."""
    o = np.asarray(origin, dtype=np.float64)
    d = np.asarray(direction, dtype=np.float64)
    if abs(d[2]) < 1e-9:
        return None
    t = (height - o[2]) / d[2]
    if t < 0:
        return None
    p = o + t * d
    return float(p[0]), float(p[1])


def screen_ray(
    wxyz: npt.ArrayLike, fov: float, aspect: float, u: float, v: float
) -> npt.NDArray[np.float64]:
    """The world direction through screen point (u, v) ∈ [0, 1]² (OpenCV: (0, 0) top left)
    of a camera with orientation ``wxyz`` (camera +z forward, +y down), vertical field of view
    ``fov`` [rad] and ``aspect`` = width / height."""
    w, x, y, z = (float(c) for c in np.asarray(wxyz, dtype=np.float64))
    rot = np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )
    t = math.tan(fov / 2)
    d = rot @ np.array([(2 * u - 1) * t * aspect, (2 * v - 1) * t, 1.0])
    return np.asarray(d / np.linalg.norm(d), dtype=np.float64)


@dataclass
class Editor:
    """The editor's state: the draft, its undo history, the tool, a half-drawn room."""

    draft: Draft = field(default_factory=Draft)
    tool: Tool = "room"
    door_width: float = DEFAULT_DOOR_WIDTH
    pending: tuple[float, float] | None = None
    selection: Selection | None = None
    plan_id: str | None = None  # the stored plan being edited (None: a new one)
    history: list[Draft] = field(default_factory=list)
    max_history: int = 200

    def commit(self, draft: Draft) -> None:
        """Make ``draft`` current; the previous one can be restored with :meth:`undo`."""
        if draft == self.draft:
            return
        self.history.append(self.draft)
        del self.history[: -self.max_history]
        self.draft = draft
        if self.selection is not None and not self._exists(self.selection):
            self.selection = None

    def _exists(self, sel: Selection) -> bool:
        found = self.draft.room(sel.id) if sel.kind == "room" else self.draft.door(sel.id)
        return found is not None

    def undo(self) -> str:
        if not self.history:
            return "nothing to undo"
        self.draft = self.history.pop()
        self.pending = None
        if self.selection is not None and not self._exists(self.selection):
            self.selection = None
        return "undone"

    def load(self, draft: Draft, plan_id: str | None) -> None:
        """Start editing ``draft`` (undo goes back to what was there before)."""
        self.commit(draft)
        self.plan_id = plan_id
        self.pending = None
        self.selection = None

    def set_tool(self, tool: str) -> None:
        if tool not in TOOLS:
            raise EditError(f"tool must be one of {', '.join(TOOLS)}, got {tool!r}")
        self.tool = tool
        self.pending = None

    def rename(self, name: str) -> None:
        self.commit(replace(self.draft, name=name))

    def drag(self, a: tuple[float, float], b: tuple[float, float]) -> str:
        """A room from a drag on the floor from a to b."""
        self.pending = None
        self.commit(add_room(self.draft, a, b))
        room = self.draft.rooms[-1]
        return f"added {room.id}: {room.width:.1f} m × {room.height:.1f} m"

    def click(self, x: float, y: float) -> str:
        """A click on the floor at (x, y) with the current tool; a sentence saying what it did.

        Raises
        ------
        EditError
            The click cannot do what the tool does there (the draft is unchanged).
        """
        if self.tool == "room":
            if self.pending is None:
                self.pending = snap_point(x, y)
                px, py = self.pending
                return f"first corner at ({px:.1f}, {py:.1f}); click the opposite corner"
            corner, self.pending = self.pending, None
            return self.drag(corner, (x, y))
        if self.tool == "door":
            self.commit(add_door(self.draft, x, y, self.door_width))
            door = self.draft.doors[-1]
            return f"added {door.id} between {door.between[0]} and {door.between[1]}"
        if self.tool == "select":
            self.selection = pick(self.draft, x, y)
            if self.selection is None:
                return "nothing there"
            return f"selected {self.selection.kind} {self.selection.id}"
        if self.tool == "move":
            if self.selection is None:
                raise EditError("select a room or door first (tool: select), then click where")
            anchor = self._anchor(self.selection)
            self.commit(move(self.draft, self.selection, x - anchor[0], y - anchor[1]))
            return f"moved {self.selection.kind} {self.selection.id}"
        self.commit(set_start(self.draft, x, y))
        return f"the robot starts at ({snap(x):.1f}, {snap(y):.1f})"

    def _anchor(self, sel: Selection) -> tuple[float, float]:
        item = self.draft.room(sel.id) if sel.kind == "room" else self.draft.door(sel.id)
        assert item is not None
        return item.x, item.y

    def delete_selected(self) -> str:
        if self.selection is None:
            raise EditError("nothing is selected (tool: select, then click a room or door)")
        sel = self.selection
        self.commit(delete(self.draft, sel))
        self.selection = None
        return f"deleted {sel.kind} {sel.id}"

    def clear(self) -> str:
        self.commit(Draft(name=self.draft.name))
        self.plan_id = None
        self.pending = None
        return "cleared"
