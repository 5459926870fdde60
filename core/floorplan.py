"""Floor plans: rooms, doors and obstacles people draw, validated against SPEC §2.

A plan is JSON with ``"format": "roomgraph.floorplan/1"``. :meth:`FloorPlan.from_dict` checks
every rule and raises :class:`PlanError` listing **every** problem, each as
``"<json path>: <message>"`` (``doors[0].x: door d1 is not on a wall of room lab``); a problem
with the document as a whole has the path ``$``. Nothing half-valid is accepted, and a
:class:`FloorPlan` built in code is checked by the same rules.

Geometry
--------
All coordinates are in the ``world`` frame [m, rad]. A room is the free interior of a rectangle
centred at (x, y), ``width`` along its own x axis, ``height`` along its own y axis, rotated by
``theta``. Its sides are named in its own frame, relative to its centre: ``top`` (+y),
``bottom`` (−y), ``right`` (+x), ``left`` (−x). A position along a side (the paper's ``v``) is
the room-frame x for top and bottom, the room-frame y for left and right.

A door is an opening of ``width`` centred at (x, y). It lies on a wall of a room when its centre
is on that side's line or outside it by at most :data:`MAX_WALL_GAP` (the gap between two rooms
is the wall's thickness, and a door sits anywhere across it), and its centre projects inside
the side. The two walls a door joins must face each other (parallel, opposite normals) and be
at most :data:`MAX_WALL_GAP` apart. Lengths are compared with a tolerance of :data:`EPS`.

Limits
------
At most :data:`MAX_ROOMS` rooms, :data:`MAX_DOORS` doors and :data:`MAX_OBSTACLES` obstacles;
coordinates within ±:data:`MAX_COORD` m; sides and door widths of at least
:data:`MIN_LENGTH` m; room and door ids are non-empty strings of at most :data:`MAX_ID_LENGTH`
characters.
"""

from __future__ import annotations

import contextlib
import functools
import json
import math
import os
import tempfile
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from core.geometry import BoolArray, FloatArray, Pose2, box_corners, wrap_angle
from core.validate import read_limited

FORMAT = "roomgraph.floorplan/1"
#: Widest gap between the walls of two rooms a door joins (a wall's thickness) [m].
MAX_WALL_GAP = 0.5
#: Length tolerance of every geometric check [m].
EPS = 1e-6
MAX_ROOMS = 500
MAX_DOORS = 2000
MAX_OBSTACLES = 2000
#: Largest |coordinate| accepted [m].
MAX_COORD = 10_000.0
#: Shortest side of a room, door or obstacle [m]: below a millimetre the geometry degenerates.
MIN_LENGTH = 1e-3
MAX_ID_LENGTH = 100
MAX_NAME_LENGTH = 200

SIDES = ("bottom", "right", "top", "left")
_ANGLE_TOL = 1e-6


class PlanError(ValueError):
    """A floor plan that breaks the rules of SPEC §2.

    Attributes
    ----------
    problems : list of str
        Every problem found, each ``"<json path>: <message>"``.
    source : str or None
        The file the plan came from, if any; it prefixes ``str(err)``.
    """

    def __init__(self, problems: Sequence[str] | str, source: str | None = None) -> None:
        self.problems: list[str] = [problems] if isinstance(problems, str) else list(problems)
        self.source = source
        super().__init__(str(self))

    def __str__(self) -> str:
        text = "; ".join(self.problems)
        return f"{self.source}: {text}" if self.source else text

    def __reduce__(self) -> tuple[Any, ...]:
        return (PlanError, (self.problems, self.source))


# --------------------------------------------------------------------------------------------
# Values


def _number(value: object, what: str) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float | np.integer | np.floating):
        raise ValueError(f"{what} must be a number, got {value!r}")
    out = float(value)
    if not math.isfinite(out):
        raise ValueError(f"{what} must be finite, got {out!r}")
    return out


def _length(value: object, what: str) -> float:
    out = _number(value, what)
    if not out >= MIN_LENGTH:
        raise ValueError(f"{what} must be at least {MIN_LENGTH:g} m, got {out!r}")
    return out


def _ident(value: object, what: str) -> str:
    if not isinstance(value, str) or not value:
        raise ValueError(f"{what} must be a non-empty string, got {value!r}")
    return value


@dataclass(frozen=True)
class WallPosition:
    """Where a point lies on a wall of a room.

    Attributes
    ----------
    side : str
        ``"top"``, ``"bottom"``, ``"left"`` or ``"right"``, in the room's own frame.
    offset : float
        Coordinate along the side from the room's centre [m]: room-frame x for top and
        bottom, room-frame y for left and right (the paper's ``v``).
    distance : float
        How far the point is outside the side's line, along its outward normal [m]
        (0 on the wall, negative inside the room).
    """

    side: str
    offset: float
    distance: float


@dataclass(frozen=True)
class Room:
    """The free interior of a rectangle: a room or a corridor.

    Parameters
    ----------
    id : str
        Unique name within the plan.
    x, y : float
        Centre in the world frame [m].
    width, height : float
        Sides along the room's own x and y axes [m], > 0.
    theta : float
        Orientation of the room's x axis [rad]; wrapped to (−π, π].

    Raises
    ------
    ValueError
        An empty id, a non-finite number or a non-positive size.
    """

    id: str
    x: float
    y: float
    width: float
    height: float
    theta: float = 0.0

    def __post_init__(self) -> None:
        _ident(self.id, "room id")
        what = f"room {self.id}"
        object.__setattr__(self, "x", _number(self.x, f"{what}: x"))
        object.__setattr__(self, "y", _number(self.y, f"{what}: y"))
        object.__setattr__(self, "width", _length(self.width, f"{what}: width"))
        object.__setattr__(self, "height", _length(self.height, f"{what}: height"))
        object.__setattr__(self, "theta", wrap_angle(_number(self.theta, f"{what}: theta")))

    @property
    def pose(self) -> Pose2:
        """The room's frame: origin at its centre, x along its width (world frame)."""
        return Pose2(self.x, self.y, self.theta)

    @property
    def area(self) -> float:
        """Floor area [m²]."""
        return self.width * self.height

    def side_length(self, side: str) -> float:
        """Length of a side [m]: the width for top and bottom, the height for left and right."""
        _check_side(side)
        return self.width if side in ("top", "bottom") else self.height

    def corners(self) -> FloatArray:
        """(4, 2) corners [m], counter-clockwise from the room-frame (−w/2, −h/2) corner."""
        return box_corners(self.x, self.y, self.width, self.height, self.theta)

    def walls(self) -> dict[str, FloatArray]:
        """The four sides as (2, 2) segments [m], keyed by side name.

        Each runs in the direction of increasing offset (room-frame x for top and bottom, y
        for left and right), so ``walls()[side][0]`` is at offset −length/2.
        """
        c = self.corners()  # bottom-left, bottom-right, top-right, top-left
        return {
            "bottom": np.array([c[0], c[1]]),
            "right": np.array([c[1], c[2]]),
            "top": np.array([c[3], c[2]]),
            "left": np.array([c[0], c[3]]),
        }

    def outward_normal(self, side: str) -> FloatArray:
        """(2,) unit outward normal of a side, in the world frame."""
        _check_side(side)
        local = {"top": (0.0, 1.0), "bottom": (0.0, -1.0), "right": (1.0, 0.0), "left": (-1.0, 0.0)}
        return np.asarray(self.pose.rotation() @ local[side], dtype=np.float64)

    def wall_point(self, side: str, offset: float, distance: float = 0.0) -> tuple[float, float]:
        """World position of the point at ``offset`` along ``side``, ``distance`` outside it [m]."""
        _check_side(side)
        hw, hh = self.width / 2, self.height / 2
        u, v = {
            "top": (offset, hh + distance),
            "bottom": (offset, -hh - distance),
            "right": (hw + distance, offset),
            "left": (-hw - distance, offset),
        }[side]
        p = self.pose.apply((u, v))
        return float(p[0]), float(p[1])

    def local(self, points: npt.ArrayLike) -> FloatArray:
        """Points from the world frame into the room's frame: (N, 2) or (2,) [m]."""
        return self.pose.inverse().apply(points)

    def contains(self, points: npt.ArrayLike, margin: float = 0.0) -> BoolArray:
        """Which points lie inside the room.

        Parameters
        ----------
        points : (N, 2) or (2,) float, m
            World-frame points.
        margin : float, m
            Keep this far from every wall (negative: accept points that far outside).
            Boundaries count as inside.

        Returns
        -------
        (N,) bool
            One flag a point (a single point gives a (1,) array).
        """
        loc = np.atleast_2d(self.local(points))
        inside = (np.abs(loc[:, 0]) <= self.width / 2 - margin) & (
            np.abs(loc[:, 1]) <= self.height / 2 - margin
        )
        return np.asarray(inside)

    def contains_point(self, x: float, y: float, margin: float = 0.0) -> bool:
        """Whether the world point (x, y) [m] lies inside the room, ``margin`` clear of walls."""
        c, s = math.cos(self.theta), math.sin(self.theta)
        dx, dy = x - self.x, y - self.y
        u, v = dx * c + dy * s, -dx * s + dy * c
        return abs(u) <= self.width / 2 - margin and abs(v) <= self.height / 2 - margin

    def wall_at(self, x: float, y: float, tolerance: float = MAX_WALL_GAP) -> WallPosition | None:
        """The side the world point (x, y) lies on, within ``tolerance`` outside it.

        Parameters
        ----------
        x, y : float, m
        tolerance : float, m
            How far outside the side's line the point may be (the wall thickness).

        Returns
        -------
        WallPosition or None
            The nearest side whose line the point is on or outside by at most ``tolerance``
            (never inside by more than :data:`EPS`) and within whose length it projects;
            ``None`` when there is no such side.
        """
        c, s = math.cos(self.theta), math.sin(self.theta)
        dx, dy = x - self.x, y - self.y
        u, v = dx * c + dy * s, -dx * s + dy * c
        hw, hh = self.width / 2, self.height / 2
        candidates = (
            ("top", u, v - hh, hw),
            ("bottom", u, -v - hh, hw),
            ("right", v, u - hw, hh),
            ("left", v, -u - hw, hh),
        )
        best: WallPosition | None = None
        for side, along, out, half in candidates:
            on_line = -EPS <= out <= tolerance + EPS and abs(along) <= half + EPS
            if on_line and (best is None or abs(out) < abs(best.distance)):
                best = WallPosition(side, float(along), float(out))
        return best

    def to_dict(self) -> dict[str, Any]:
        """The room as SPEC §2 JSON."""
        return {
            "id": self.id,
            "x": self.x,
            "y": self.y,
            "width": self.width,
            "height": self.height,
            "theta": self.theta,
        }


def _check_side(side: str) -> None:
    if side not in SIDES:
        raise ValueError(f"side must be one of {', '.join(SIDES)}, got {side!r}")


@dataclass(frozen=True)
class Door:
    """An opening of ``width`` [m] centred at (x, y) [m] joining two rooms.

    Parameters
    ----------
    id : str
        Unique name within the plan.
    between : tuple of two str
        The ids of the rooms it joins.
    x, y : float
        Centre of the opening in the world frame [m].
    width : float
        Width of the opening [m], > 0.

    Raises
    ------
    ValueError
        An empty id, ``between`` not two non-empty ids, a non-finite number or a non-positive
        width.
    """

    id: str
    between: tuple[str, str]
    x: float
    y: float
    width: float

    def __post_init__(self) -> None:
        _ident(self.id, "door id")
        what = f"door {self.id}"
        between = tuple(self.between) if isinstance(self.between, list | tuple) else None
        if between is None or len(between) != 2:
            raise ValueError(f"{what}: between must be two room ids, got {self.between!r}")
        for rid in between:
            _ident(rid, f"{what}: between")
        object.__setattr__(self, "between", between)
        object.__setattr__(self, "x", _number(self.x, f"{what}: x"))
        object.__setattr__(self, "y", _number(self.y, f"{what}: y"))
        object.__setattr__(self, "width", _length(self.width, f"{what}: width"))

    def to_dict(self) -> dict[str, Any]:
        """The door as SPEC §2 JSON."""
        return {
            "id": self.id,
            "between": list(self.between),
            "x": self.x,
            "y": self.y,
            "width": self.width,
        }


@dataclass(frozen=True)
class Obstacle:
    """A solid box inside a room: centre (x, y) [m], sides [m], orientation θ [rad].

    Raises
    ------
    ValueError
        A non-finite number or a non-positive size.
    """

    x: float
    y: float
    width: float
    height: float
    theta: float = 0.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "x", _number(self.x, "obstacle x"))
        object.__setattr__(self, "y", _number(self.y, "obstacle y"))
        object.__setattr__(self, "width", _length(self.width, "obstacle width"))
        object.__setattr__(self, "height", _length(self.height, "obstacle height"))
        object.__setattr__(self, "theta", wrap_angle(_number(self.theta, "obstacle theta")))

    def corners(self) -> FloatArray:
        """(4, 2) corners [m], counter-clockwise from the box-frame (−w/2, −h/2) corner."""
        return box_corners(self.x, self.y, self.width, self.height, self.theta)

    def contains_point(self, x: float, y: float) -> bool:
        """Whether the world point (x, y) [m] lies inside the box (boundary included)."""
        c, s = math.cos(self.theta), math.sin(self.theta)
        dx, dy = x - self.x, y - self.y
        u, v = dx * c + dy * s, -dx * s + dy * c
        return abs(u) <= self.width / 2 and abs(v) <= self.height / 2

    def to_dict(self) -> dict[str, Any]:
        """The obstacle as SPEC §2 JSON."""
        return {
            "x": self.x,
            "y": self.y,
            "width": self.width,
            "height": self.height,
            "theta": self.theta,
        }


@dataclass(frozen=True)
class DoorSide:
    """Where a door cuts one of the rooms it joins.

    Attributes
    ----------
    room : str
        The room's id.
    wall : str
        Its side the door is on (``top``/``bottom``/``left``/``right``, room frame).
    offset : float
        The door centre's coordinate along that side from the room's centre [m].
    distance : float
        How far the door centre is outside the side's line [m] (0 when on it).
    """

    room: str
    wall: str
    offset: float
    distance: float


@dataclass(frozen=True)
class FloorPlan:
    """A validated floor plan (SPEC §2).

    Parameters
    ----------
    name : str
        Human-readable name.
    rooms : tuple of Room
        At least one and at most :data:`MAX_ROOMS`; unique ids; no two overlap.
    doors : tuple of Door
    obstacles : tuple of Obstacle
    start : Pose2
        The robot's start pose in the world frame: inside a room, clear of obstacles.

    Raises
    ------
    PlanError
        Any broken rule, all of them listed with their JSON paths.
    """

    name: str
    rooms: tuple[Room, ...]
    doors: tuple[Door, ...]
    obstacles: tuple[Obstacle, ...]
    start: Pose2

    def __post_init__(self) -> None:
        problems: list[str] = []
        if not isinstance(self.name, str) or not self.name:
            problems.append(f"name: must be a non-empty string, got {self.name!r}")
        fields: list[tuple[str, type, str]] = [
            ("rooms", Room, "Room"),
            ("doors", Door, "Door"),
            ("obstacles", Obstacle, "Obstacle"),
        ]
        for attr, cls, cls_name in fields:
            items = getattr(self, attr)
            if not isinstance(items, list | tuple):
                problems.append(f"{attr}: must be a sequence of {cls_name}, got {items!r}")
                continue
            items = tuple(items)
            object.__setattr__(self, attr, items)
            for i, item in enumerate(items):
                if not isinstance(item, cls):
                    problems.append(f"{attr}[{i}]: must be a {cls_name}, got {item!r}")
        if not isinstance(self.start, Pose2):
            problems.append(f"start: must be a Pose2, got {self.start!r}")
        if problems:
            raise PlanError(problems)
        problems = _check_plan(
            list(enumerate(self.rooms)),
            list(enumerate(self.doors)),
            list(enumerate(self.obstacles)),
            self.start,
            counts=(len(self.rooms), len(self.doors), len(self.obstacles)),
        )
        if problems:
            raise PlanError(problems)

    # ---- look-ups ---------------------------------------------------------------------------

    def room(self, room_id: str) -> Room:
        """The room with this id.

        Raises
        ------
        ValueError
            No such room.
        """
        for room in self.rooms:
            if room.id == room_id:
                return room
        raise ValueError(f"plan {self.name!r} has no room {room_id!r}")

    def door(self, door_id: str) -> Door:
        """The door with this id.

        Raises
        ------
        ValueError
            No such door.
        """
        for door in self.doors:
            if door.id == door_id:
                return door
        raise ValueError(f"plan {self.name!r} has no door {door_id!r}")

    def room_at(self, x: float, y: float) -> Room | None:
        """The room containing the world point (x, y) [m] (boundary included), or ``None``."""
        for room in self.rooms:
            if room.contains_point(x, y):
                return room
        return None

    def doors_of(self, room_id: str) -> tuple[Door, ...]:
        """The doors of a room, in plan order."""
        self.room(room_id)
        return tuple(d for d in self.doors if room_id in d.between)

    def door_sides(self, door: Door | str) -> tuple[DoorSide, DoorSide]:
        """The wall and offset of a door in each room it joins, in ``between`` order.

        Parameters
        ----------
        door : Door or str
            A door of this plan, or its id.

        Raises
        ------
        ValueError
            No such door.
        """
        d = self.door(door) if isinstance(door, str) else door
        if d not in self.doors:
            raise ValueError(f"door {d.id!r} is not a door of plan {self.name!r}")
        out = []
        for rid in d.between:
            pos = self.room(rid).wall_at(d.x, d.y)
            assert pos is not None  # validated
            out.append(DoorSide(rid, pos.side, pos.offset, pos.distance))
        return out[0], out[1]

    def bounds(self) -> tuple[float, float, float, float]:
        """(x_min, y_min, x_max, y_max) of every room corner [m]."""
        pts = np.concatenate([r.corners() for r in self.rooms])
        lo, hi = pts.min(axis=0), pts.max(axis=0)
        return float(lo[0]), float(lo[1]), float(hi[0]), float(hi[1])

    # ---- JSON -------------------------------------------------------------------------------

    def to_dict(self) -> dict[str, Any]:
        """The plan as SPEC §2 JSON; ``from_dict(plan.to_dict()) == plan`` exactly."""
        return {
            "format": FORMAT,
            "name": self.name,
            "rooms": [r.to_dict() for r in self.rooms],
            "doors": [d.to_dict() for d in self.doors],
            "obstacles": [o.to_dict() for o in self.obstacles],
            "start": self.start.to_dict(),
        }

    @classmethod
    def from_dict(cls, data: object) -> FloorPlan:
        """Parse and validate SPEC §2 JSON (already decoded).

        Parameters
        ----------
        data : object
            The decoded JSON document. ``doors`` and ``obstacles`` may be omitted (no doors,
            no obstacles), as may every ``theta`` (0).

        Raises
        ------
        PlanError
            Every problem found, each with its JSON path.
        """
        return _parse_plan(data)


# --------------------------------------------------------------------------------------------
# Parsing


_Kind = Callable[[object], Any]


def _k_finite(value: object) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise ValueError(f"must be a number, got {_show(value)}")
    out = float(value)
    if not math.isfinite(out):
        raise ValueError(f"must be finite, got {out!r}")
    return out


def _k_number(value: object) -> float:
    out = _k_finite(value)
    if abs(out) > MAX_COORD:
        raise ValueError(f"must be within ±{MAX_COORD:g} m, got {out!r}")
    return out


def _k_size(value: object) -> float:
    out = _k_number(value)
    if not out >= MIN_LENGTH:
        raise ValueError(f"must be at least {MIN_LENGTH:g} m, got {out!r}")
    return out


def _k_angle(value: object) -> float:
    out = _k_finite(value)
    if not -math.pi < out <= math.pi:
        wrapped = f" (that is {wrap_angle(out)!r})" if abs(out) < 1e6 else ""
        raise ValueError(f"must be an angle in (−π, π] rad, got {out!r}{wrapped}")
    return out


def _k_id(value: object) -> str:
    if not isinstance(value, str):
        raise ValueError(f"must be a string, got {_show(value)}")
    if not value.strip():
        raise ValueError("must be a non-empty string")
    if len(value) > MAX_ID_LENGTH:
        raise ValueError(f"must be at most {MAX_ID_LENGTH} characters, got {len(value)}")
    return value


def _k_name(value: object) -> str:
    if not isinstance(value, str):
        raise ValueError(f"must be a string, got {_show(value)}")
    if not value.strip():
        raise ValueError("must be a non-empty string")
    if len(value) > MAX_NAME_LENGTH:
        raise ValueError(f"must be at most {MAX_NAME_LENGTH} characters, got {len(value)}")
    return value


def _k_between(value: object) -> tuple[str, str]:
    if not isinstance(value, list | tuple) or len(value) != 2:
        raise ValueError(f"must be a list of two room ids, got {_show(value)}")
    return (_k_id(value[0]), _k_id(value[1]))


def _show(value: object) -> str:
    text = json.dumps(value) if _jsonable(value) else repr(value)
    kind = {dict: "object", list: "array", str: "string", bool: "boolean"}.get(type(value))
    if value is None:
        kind = "null"
    text = text if len(text) <= 40 else text[:37] + "..."
    return f"{kind} {text}" if kind and value is not None else text


def _jsonable(value: object) -> bool:
    try:
        json.dumps(value, allow_nan=False)
    except (TypeError, ValueError):
        return False
    return True


def _fields(
    obj: object,
    path: str,
    required: dict[str, _Kind],
    optional: dict[str, tuple[_Kind, Any]],
    problems: list[str],
) -> dict[str, Any] | None:
    """Check one JSON object's fields; the parsed values, or None if any was bad."""
    if not isinstance(obj, dict):
        problems.append(f"{path}: must be an object, got {_show(obj)}")
        return None
    out: dict[str, Any] = {}
    ok = True
    for key in obj:
        if key not in required and key not in optional:
            problems.append(f"{path}.{key}: unknown field")
            ok = False
    for key, kind in required.items():
        if key not in obj:
            problems.append(f"{path}.{key}: missing")
            ok = False
            continue
        try:
            out[key] = kind(obj[key])
        except ValueError as exc:
            problems.append(f"{path}.{key}: {exc}")
            ok = False
    for key, (kind, default) in optional.items():
        if key not in obj:
            out[key] = default
            continue
        try:
            out[key] = kind(obj[key])
        except ValueError as exc:
            problems.append(f"{path}.{key}: {exc}")
            ok = False
    return out if ok else None


def _list(
    data: dict[str, Any], key: str, limit: int, problems: list[str], required: bool
) -> list[Any]:
    if key not in data:
        if required:
            problems.append(f"{key}: missing")
        return []
    value = data[key]
    if not isinstance(value, list):
        problems.append(f"{key}: must be an array, got {_show(value)}")
        return []
    if len(value) > limit:
        problems.append(f"{key}: {len(value)} items, more than the limit of {limit}")
        return []
    return value


_ROOM_FIELDS: dict[str, _Kind] = {
    "id": _k_id,
    "x": _k_number,
    "y": _k_number,
    "width": _k_size,
    "height": _k_size,
}
_DOOR_FIELDS: dict[str, _Kind] = {
    "id": _k_id,
    "between": _k_between,
    "x": _k_number,
    "y": _k_number,
    "width": _k_size,
}
_OBSTACLE_FIELDS: dict[str, _Kind] = {
    "x": _k_number,
    "y": _k_number,
    "width": _k_size,
    "height": _k_size,
}
_THETA: dict[str, tuple[_Kind, Any]] = {"theta": (_k_angle, 0.0)}
_TOP_FIELDS = {"format", "name", "rooms", "doors", "obstacles", "start"}


def _parse_plan(data: object) -> FloorPlan:
    problems: list[str] = []
    if not isinstance(data, dict):
        raise PlanError([f"$: a floor plan must be a JSON object, got {_show(data)}"])
    for key in data:
        if key not in _TOP_FIELDS:
            problems.append(f"{key}: unknown field")
    if "format" not in data:
        problems.append(f'format: missing (expected "{FORMAT}")')
    elif data["format"] != FORMAT:
        problems.append(f'format: expected "{FORMAT}", got {_show(data["format"])}')
    name = None
    if "name" not in data:
        problems.append("name: missing")
    else:
        try:
            name = _k_name(data["name"])
        except ValueError as exc:
            problems.append(f"name: {exc}")

    room_list = _list(data, "rooms", MAX_ROOMS, problems, required=True)
    door_list = _list(data, "doors", MAX_DOORS, problems, required=False)
    obstacle_list = _list(data, "obstacles", MAX_OBSTACLES, problems, required=False)
    if "rooms" in data and isinstance(data["rooms"], list) and not data["rooms"]:
        problems.append("rooms: a plan needs at least one room")

    rooms: list[tuple[int, Room]] = []
    for i, item in enumerate(room_list):
        f = _fields(item, f"rooms[{i}]", _ROOM_FIELDS, _THETA, problems)
        if f is not None:
            rooms.append((i, Room(**f)))
    doors: list[tuple[int, Door]] = []
    for i, item in enumerate(door_list):
        f = _fields(item, f"doors[{i}]", _DOOR_FIELDS, {}, problems)
        if f is not None:
            doors.append((i, Door(**f)))
    obstacles: list[tuple[int, Obstacle]] = []
    for i, item in enumerate(obstacle_list):
        f = _fields(item, f"obstacles[{i}]", _OBSTACLE_FIELDS, _THETA, problems)
        if f is not None:
            obstacles.append((i, Obstacle(**f)))
    start = None
    if "start" not in data:
        problems.append("start: missing")
    else:
        f = _fields(data["start"], "start", {"x": _k_number, "y": _k_number}, _THETA, problems)
        if f is not None:
            start = Pose2(f["x"], f["y"], f["theta"])

    problems += _check_plan(
        rooms,
        doors,
        obstacles,
        start,
        counts=(len(room_list), len(door_list), len(obstacle_list)),
    )
    if problems:
        raise PlanError(problems)
    assert name is not None and start is not None
    return FloorPlan(
        name=name,
        rooms=tuple(r for _, r in rooms),
        doors=tuple(d for _, d in doors),
        obstacles=tuple(o for _, o in obstacles),
        start=start,
    )


# --------------------------------------------------------------------------------------------
# The rules of SPEC §2


def _fmt(value: float) -> str:
    return f"{value:.6g}"


def _check_plan(
    rooms: list[tuple[int, Room]],
    doors: list[tuple[int, Door]],
    obstacles: list[tuple[int, Obstacle]],
    start: Pose2 | None,
    counts: tuple[int, int, int],
) -> list[str]:
    """Every rule broken by the (well-formed) items; each item keeps its original index."""
    problems: list[str] = []
    n_rooms, n_doors, n_obstacles = counts
    for key, n, limit in (
        ("rooms", n_rooms, MAX_ROOMS),
        ("doors", n_doors, MAX_DOORS),
        ("obstacles", n_obstacles, MAX_OBSTACLES),
    ):
        if n > limit:
            problems.append(f"{key}: {n} items, more than the limit of {limit}")
    if problems:
        return problems

    for i, room in rooms:
        for key, value in (("x", room.x), ("y", room.y)):
            if abs(value) > MAX_COORD:
                problems.append(f"rooms[{i}].{key}: must be within ±{MAX_COORD:g} m")

    by_id: dict[str, tuple[int, Room]] = {}
    for i, room in rooms:
        if room.id in by_id:
            problems.append(
                f"rooms[{i}].id: duplicate room id {room.id!r} (also rooms[{by_id[room.id][0]}])"
            )
        else:
            by_id[room.id] = (i, room)

    problems += _overlapping_rooms(rooms)
    problems += _check_doors(doors, by_id)

    for i, obstacle in obstacles:
        corners = obstacle.corners()
        if not any(room.contains(corners, margin=-EPS).all() for _, room in rooms):
            problems.append(
                f"obstacles[{i}]: obstacle at ({_fmt(obstacle.x)}, {_fmt(obstacle.y)}) is not "
                "inside a room (all four corners must lie in one room)"
            )

    if start is not None:
        if not any(room.contains_point(start.x, start.y) for _, room in rooms):
            problems.append(
                f"start: start ({_fmt(start.x)}, {_fmt(start.y)}) is not inside any room"
            )
        for i, obstacle in obstacles:
            if obstacle.contains_point(start.x, start.y):
                problems.append(
                    f"start: start ({_fmt(start.x)}, {_fmt(start.y)}) is inside obstacles[{i}]"
                )
    return problems


def _overlap_depth(a: FloatArray, b: FloatArray) -> float:
    """Smallest penetration of two convex quadrilaterals over their edge normals [m]."""
    depth = math.inf
    for poly in (a, b):
        for k in range(4):
            edge = poly[(k + 1) % 4] - poly[k]
            n = np.array([-edge[1], edge[0]]) / math.hypot(edge[0], edge[1])
            pa, pb = a @ n, b @ n
            depth = min(depth, min(pa.max(), pb.max()) - max(pa.min(), pb.min()))
    return float(depth)


def _overlapping_rooms(rooms: list[tuple[int, Room]]) -> list[str]:
    if len(rooms) < 2:
        return []
    corners = np.stack([room.corners() for _, room in rooms])  # (R, 4, 2)
    lo, hi = corners.min(axis=1), corners.max(axis=1)
    # Candidate pairs: bounding boxes that overlap by more than EPS on both axes.
    over = np.minimum(hi[:, None, :], hi[None, :, :]) - np.maximum(lo[:, None, :], lo[None, :, :])
    cand = np.argwhere(np.triu((over > EPS).all(axis=2), k=1))
    problems = []
    for a, b in cand:
        if _overlap_depth(corners[a], corners[b]) > EPS:
            (i, ra), (j, rb) = rooms[a], rooms[b]
            problems.append(f"rooms[{j}]: room {rb.id} overlaps room {ra.id} (rooms[{i}])")
    return problems


def _check_doors(doors: list[tuple[int, Door]], by_id: dict[str, tuple[int, Room]]) -> list[str]:
    problems: list[str] = []
    seen: dict[str, int] = {}
    # (room id, side) -> [(offset lo, offset hi, door index, door id)]
    openings: dict[tuple[str, str], list[tuple[float, float, int, str]]] = {}
    for i, door in doors:
        path = f"doors[{i}]"
        if door.id in seen:
            problems.append(
                f"{path}.id: duplicate door id {door.id!r} (also doors[{seen[door.id]}])"
            )
        else:
            seen[door.id] = i
        a, b = door.between
        if a == b:
            problems.append(f"{path}.between: door {door.id} joins room {a} to itself")
            continue
        known = True
        for k, rid in enumerate(door.between):
            if rid not in by_id:
                problems.append(f"{path}.between[{k}]: unknown room {rid!r}")
                known = False
        if not known:
            continue
        sides: list[tuple[Room, WallPosition]] = []
        for rid in door.between:
            room = by_id[rid][1]
            pos = room.wall_at(door.x, door.y)
            if pos is None:
                problems.append(
                    f"{path}.{_blame_axis(room, door)}: door {door.id} is not on a wall of "
                    f"room {rid}"
                )
                continue
            length = room.side_length(pos.side)
            if abs(pos.offset) + door.width / 2 > length / 2 + EPS:
                problems.append(
                    f"{path}.width: door {door.id} ({_fmt(door.width)} m wide at "
                    f"{_fmt(pos.offset)} m from the centre) does not fit inside the {pos.side} "
                    f"wall of room {rid} ({_fmt(length)} m long)"
                )
            sides.append((room, pos))
        if len(sides) != 2:
            continue
        (ra, pa), (rb, pb) = sides
        na, nb = ra.outward_normal(pa.side), rb.outward_normal(pb.side)
        if float(na @ nb) > -1 + _ANGLE_TOL:
            problems.append(
                f"{path}: door {door.id} joins the {pa.side} wall of room {ra.id} and the "
                f"{pb.side} wall of room {rb.id}, which do not face each other"
            )
            continue
        gap = pa.distance + pb.distance
        if gap > MAX_WALL_GAP + EPS:
            problems.append(
                f"{path}: the walls of rooms {ra.id} and {rb.id} at door {door.id} are "
                f"{_fmt(gap)} m apart, more than the {MAX_WALL_GAP} m a wall may be thick"
            )
        for room, pos in sides:
            key = (room.id, pos.side)
            half = door.width / 2
            openings.setdefault(key, []).append((pos.offset - half, pos.offset + half, i, door.id))
    reported: set[tuple[int, int]] = set()
    for (rid, side), spans in openings.items():
        spans.sort()
        for k in range(1, len(spans)):
            for m in range(k):
                lo1, hi1, i1, id1 = spans[m]
                lo2, hi2, i2, id2 = spans[k]
                if min(hi1, hi2) - max(lo1, lo2) > EPS:
                    pair = (min(i1, i2), max(i1, i2))
                    if pair in reported:
                        continue
                    reported.add(pair)
                    first, second = (id1, id2) if i1 < i2 else (id2, id1)
                    problems.append(
                        f"doors[{pair[1]}]: door {second} overlaps door {first} on the {side} "
                        f"wall of room {rid}"
                    )
    return problems


def _blame_axis(room: Room, door: Door) -> str:
    """``x`` or ``y``: the door coordinate that puts it off the room's nearest wall."""
    u, v = room.local((door.x, door.y))
    hw, hh = room.width / 2, room.height / 2
    # Room-frame direction in which the door is misplaced.
    if abs(u) <= hw and abs(v) <= hh:  # inside: off along the nearest wall's normal
        local = (1.0, 0.0) if hw - abs(u) < hh - abs(v) else (0.0, 1.0)
    else:
        du, dv = max(abs(u) - hw, 0.0), max(abs(v) - hh, 0.0)
        local = (1.0, 0.0) if du >= dv else (0.0, 1.0)
    world = room.pose.rotation() @ local
    return "x" if abs(world[0]) >= abs(world[1]) else "y"


# --------------------------------------------------------------------------------------------
# Files


def _no_constants(name: str) -> Any:
    raise ValueError(f"{name} is not allowed in a floor plan (JSON has no NaN or Infinity)")


def _unique_keys(pairs: list[tuple[str, Any]]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for key, value in pairs:
        if key in out:
            raise ValueError(f"duplicate key {key!r} in a JSON object")
        out[key] = value
    return out


def parse_plan_json(text: str | bytes, source: str | None = None) -> FloorPlan:
    """Decode and validate a floor plan from JSON text.

    Parameters
    ----------
    text : str or bytes
        The JSON document (UTF-8 if bytes).
    source : str, optional
        A name for messages (a file name).

    Raises
    ------
    PlanError
        Invalid JSON (position given), NaN or Infinity, duplicate keys, or any rule broken.
    """
    try:
        data = json.loads(text, parse_constant=_no_constants, object_pairs_hook=_unique_keys)
    except json.JSONDecodeError as exc:
        raise PlanError(
            [f"$: invalid JSON at line {exc.lineno} column {exc.colno}: {exc.msg}"], source
        ) from None
    except (ValueError, UnicodeDecodeError, RecursionError) as exc:
        raise PlanError([f"$: invalid JSON: {exc}"], source) from None
    try:
        return FloorPlan.from_dict(data)
    except PlanError as exc:
        raise PlanError(exc.problems, source) from None


def load_plan(path: str | os.PathLike[str]) -> FloorPlan:
    """Read and validate a floor-plan JSON file.

    Raises
    ------
    PlanError
        The file cannot be read, is not valid JSON, or breaks a rule; ``source`` (and the
        message) name the file.
    """
    p = Path(path)
    try:
        raw = read_limited(p)
    except OSError as exc:
        raise PlanError([f"$: cannot read the file: {exc.strerror or exc}"], str(p)) from None
    return parse_plan_json(raw, source=str(p))


def dumps_plan(plan: FloorPlan) -> str:
    """The plan as indented SPEC §2 JSON text (ending in a newline)."""
    return json.dumps(plan.to_dict(), indent=2, allow_nan=False) + "\n"


def save_plan(plan: FloorPlan, path: str | os.PathLike[str]) -> None:
    """Write a plan as JSON, atomically (a temporary file in the same folder, then a rename).

    Raises
    ------
    ValueError
        ``plan`` is not a FloorPlan.
    OSError
        The folder cannot be written.
    """
    if not isinstance(plan, FloorPlan):
        raise ValueError(f"plan must be a FloorPlan, got {type(plan).__name__}")
    p = Path(path)
    text = dumps_plan(plan)
    fd, tmp = tempfile.mkstemp(prefix=f".{p.name}.", suffix=".tmp", dir=p.parent or ".")
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as fh:
            fh.write(text)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, p)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise


# --------------------------------------------------------------------------------------------
# Built-in plans


@functools.lru_cache(maxsize=1)
def _builtins() -> tuple[tuple[str, FloorPlan], ...]:
    folder = resources.files("core").joinpath("plans")
    out = []
    for entry in sorted(folder.iterdir(), key=lambda e: e.name):
        if entry.is_file() and entry.name.endswith(".json"):
            stem = entry.name[: -len(".json")]
            out.append(
                (stem, parse_plan_json(entry.read_bytes(), source=f"core/plans/{entry.name}"))
            )
    return tuple(out)


def builtin_plans() -> dict[str, FloorPlan]:
    """The built-in plans of ``core/plans/*.json``, keyed by file stem, sorted by name."""
    return dict(_builtins())


def builtin_names() -> tuple[str, ...]:
    """Names of the built-in plans, sorted."""
    return tuple(name for name, _ in _builtins())


def builtin_plan(name: str) -> FloorPlan:
    """One built-in plan by name.

    Raises
    ------
    ValueError
        No built-in plan of that name (the message lists the available ones).
    """
    plans = dict(_builtins())
    if name not in plans:
        raise ValueError(f"no built-in plan named {name!r}; available: {', '.join(sorted(plans))}")
    return plans[name]
