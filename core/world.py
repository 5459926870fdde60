"""The simulated world: wall segments, sonar reflectors and collision queries.

A :class:`World` is geometry only, whatever it was made from: wall segments, the concave
corners and convex edges that echo sonar, the free regions a robot may stand in, and solid
boxes. :meth:`World.from_plan` builds one from a :class:`~core.floorplan.FloorPlan`; an
occupancy map (walls traced from image pixels) can build the same fields and call the
constructor directly.

Conventions
-----------
* Everything is in the ``world`` frame [m, rad].
* ``segments`` is (M, 2, 2): ``segments[i] = [[x0, y0], [x1, y1]]``, one wall piece each.
* Concave corners (P, 2) come with the direction of their opening (``concave_bisector``, the
  angle [rad] of the bisector pointing into the free space) and its half-width
  (``concave_half_angle`` [rad], π/4 for a right-angled room corner): a corner echoes only
  towards sensors inside that wedge.
* Convex edges (Q, 2): door jambs and obstacle corners, echoing weakly in every direction they
  can be seen from.
* Boxes are (B, 5) rows ``[x, y, theta, width, height]``. ``free_boxes`` are the rooms and door
  openings: a point outside all of them is in a wall. ``solid_boxes`` are obstacles. With no
  free boxes at all (an occupancy map) only distances to walls count.

A plan's walls are every room side minus its door openings, the jambs across the wall gap
(the wall's thickness) at each door, and the four sides of each obstacle.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt
from numba import njit

from core.floorplan import EPS, SIDES, Door, DoorSide, FloorPlan, Room
from core.geometry import (
    BoolArray,
    FloatArray,
    Pose2,
    as_points,
    as_segments,
    cast_prepared,
    in_any_box,
    min_segment_distance,
    nearest_segment_distance,
    points_in_any_box,
    points_in_boxes,
    segment_arrays,
)

#: Tolerance of line-of-sight tests [m]: a target this much beyond the first wall still counts.
SIGHT_TOL = 1e-6


def _frozen(array: npt.ArrayLike, shape_tail: tuple[int, ...], name: str) -> FloatArray:
    out = np.array(array, dtype=np.float64)
    if out.size == 0:
        out = out.reshape((0, *shape_tail))
    if out.ndim != 1 + len(shape_tail) or out.shape[1:] != shape_tail:
        want = ", ".join(["N", *map(str, shape_tail)])
        raise ValueError(f"{name} must be an ({want}) array, got shape {out.shape}")
    if not np.isfinite(out).all():
        raise ValueError(f"{name} must be finite")
    out.setflags(write=False)
    return out


@dataclass(frozen=True, eq=False)
class World:
    """Walls and reflectors of a floor, with collision and ray queries.

    Parameters
    ----------
    segments : (M, 2, 2) float, m
        Wall segments.
    concave : (P, 2) float, m, optional
        Concave corners (retro-reflectors for sonar).
    concave_bisector : (P,) float, rad, optional
        Direction of each corner's opening into free space.
    concave_half_angle : (P,) float, rad, optional
        Half-width of each opening; default π/4.
    convex : (Q, 2) float, m, optional
        Convex edges (weak diffuse reflectors).
    free_boxes : (R, 5) float, optional
        ``[x, y, theta, width, height]`` of every region a robot may stand in.
    box_rooms : sequence of str or None, optional
        The room id of each free box, ``None`` for door openings; default all ``None``.
    solid_boxes : (S, 5) float, optional
        Obstacles.
    name : str
        For messages.

    Raises
    ------
    ValueError
        A wrongly shaped or non-finite array, or lengths that do not match.
    """

    segments: FloatArray
    concave: FloatArray = field(default_factory=lambda: np.zeros((0, 2)))
    concave_bisector: FloatArray = field(default_factory=lambda: np.zeros(0))
    concave_half_angle: FloatArray | None = None
    convex: FloatArray = field(default_factory=lambda: np.zeros((0, 2)))
    free_boxes: FloatArray = field(default_factory=lambda: np.zeros((0, 5)))
    box_rooms: tuple[str | None, ...] | None = None
    solid_boxes: FloatArray = field(default_factory=lambda: np.zeros((0, 5)))
    name: str = "world"
    _p: FloatArray = field(init=False, repr=False)
    _e: FloatArray = field(init=False, repr=False)
    _length: FloatArray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        seg = as_segments(self.segments).copy()
        seg.setflags(write=False)
        set_ = object.__setattr__
        set_(self, "segments", seg)
        p, e, length = segment_arrays(seg)
        set_(self, "_p", p)
        set_(self, "_e", e)
        set_(self, "_length", length)
        set_(self, "concave", _frozen(self.concave, (2,), "concave"))
        set_(self, "concave_bisector", _frozen(self.concave_bisector, (), "concave_bisector"))
        n_concave = len(self.concave)
        if len(self.concave_bisector) != n_concave:
            raise ValueError(
                f"concave_bisector has {len(self.concave_bisector)} angles for {n_concave} "
                "concave corners"
            )
        half = (
            np.full(n_concave, math.pi / 4)
            if self.concave_half_angle is None
            else self.concave_half_angle
        )
        set_(self, "concave_half_angle", _frozen(half, (), "concave_half_angle"))
        if len(half) != n_concave:
            raise ValueError(
                f"concave_half_angle has {len(half)} angles for {n_concave} concave corners"
            )
        set_(self, "convex", _frozen(self.convex, (2,), "convex"))
        set_(self, "free_boxes", _frozen(self.free_boxes, (5,), "free_boxes"))
        set_(self, "solid_boxes", _frozen(self.solid_boxes, (5,), "solid_boxes"))
        labels = (None,) * len(self.free_boxes) if self.box_rooms is None else self.box_rooms
        labels = tuple(labels)
        if len(labels) != len(self.free_boxes):
            raise ValueError(f"box_rooms has {len(labels)} labels for {len(self.free_boxes)} boxes")
        set_(self, "box_rooms", labels)

    # ---- construction ----------------------------------------------------------------------

    @classmethod
    def from_plan(cls, plan: FloorPlan) -> World:
        """The walls, reflectors and free regions of a floor plan.

        Parameters
        ----------
        plan : FloorPlan

        Returns
        -------
        World
            Segments: room sides minus door openings, door jambs across wall gaps, obstacle
            sides. Concave corners: room corners not cut by a door. Convex edges: the ends of
            every door opening and obstacle corners.

        Raises
        ------
        ValueError
            ``plan`` is not a FloorPlan.
        """
        if not isinstance(plan, FloorPlan):
            raise ValueError(f"plan must be a FloorPlan, got {type(plan).__name__}")
        rooms = {room.id: room for room in plan.rooms}
        openings: dict[tuple[str, str], list[tuple[float, float]]] = {}
        segments: list[FloatArray] = []
        convex: list[FloatArray] = []
        door_boxes: list[list[float]] = []
        for door in plan.doors:
            sa, sb = (_door_side(rooms[rid], door) for rid in door.between)
            for s in (sa, sb):
                openings.setdefault((s.room, s.wall), []).append(
                    (s.offset - door.width / 2, s.offset + door.width / 2)
                )
            ra = rooms[sa.room]
            normal = ra.outward_normal(sa.wall)
            gap = sa.distance + sb.distance
            for end in (-door.width / 2, door.width / 2):
                pa = np.array(ra.wall_point(sa.wall, sa.offset + end))
                pb = pa + gap * normal
                convex.append(pa)
                if gap > EPS:
                    convex.append(pb)
                    segments.append(np.array([pa, pb]))
            centre = np.array(ra.wall_point(sa.wall, sa.offset)) + gap / 2 * normal
            tangent_angle = math.atan2(
                normal[0], -normal[1]
            )  # the wall direction: normal turned by +90°
            door_boxes.append([centre[0], centre[1], tangent_angle, door.width, gap + 2 * EPS])

        concave: list[FloatArray] = []
        bisector: list[float] = []
        for room in plan.rooms:
            for side in SIDES:
                segments += _wall_pieces(room, side, openings.get((room.id, side), []))
            for corner, sides in zip(room.corners(), _CORNER_SIDES, strict=True):
                if _corner_cut(room, sides, openings):
                    continue
                concave.append(corner)
                bisector.append(math.atan2(room.y - corner[1], room.x - corner[0]))

        solid = []
        for obstacle in plan.obstacles:
            c = obstacle.corners()
            for k in range(4):
                segments.append(np.array([c[k], c[(k + 1) % 4]]))
            convex += list(c)
            solid.append([obstacle.x, obstacle.y, obstacle.theta, obstacle.width, obstacle.height])

        room_boxes = [[r.x, r.y, r.theta, r.width, r.height] for r in plan.rooms]
        return cls(
            segments=np.array(segments).reshape(-1, 2, 2),
            concave=np.array(concave).reshape(-1, 2),
            concave_bisector=np.array(bisector),
            convex=_dedupe(np.array(convex).reshape(-1, 2)),
            free_boxes=np.array(room_boxes + door_boxes).reshape(-1, 5),
            box_rooms=tuple(r.id for r in plan.rooms) + (None,) * len(door_boxes),
            solid_boxes=np.array(solid).reshape(-1, 5),
            name=plan.name,
        )

    # ---- queries ---------------------------------------------------------------------------

    def bounds(self) -> tuple[float, float, float, float]:
        """(x_min, y_min, x_max, y_max) of all wall segments [m]."""
        if len(self.segments) == 0:
            return (0.0, 0.0, 0.0, 0.0)
        pts = self.segments.reshape(-1, 2)
        lo, hi = pts.min(axis=0), pts.max(axis=0)
        return float(lo[0]), float(lo[1]), float(hi[0]), float(hi[1])

    def clearance_many(self, points: npt.ArrayLike) -> FloatArray:
        """(N,) distance [m] from each (N, 2) point to the nearest wall (``inf`` if none)."""
        return min_segment_distance(as_points(points), self._p, self._e)

    def clearance(self, x: float, y: float) -> float:
        """Distance [m] from (x, y) to the nearest wall segment (``inf`` if there are none)."""
        return float(self.clearance_many(np.array([[x, y]], dtype=np.float64))[0])

    def collides_many(self, points: npt.ArrayLike, radius: float) -> BoolArray:
        """Whether a disc of ``radius`` [m] at each (N, 2) point [m] hits the world.

        A disc collides when a wall segment is closer than ``radius`` to its centre, when the
        centre is inside a solid box, or when it lies outside every free box (inside a wall).

        Raises
        ------
        ValueError
            Bad points or a negative or non-finite radius.
        """
        pts = as_points(points)
        r = _radius(radius)
        hit = min_segment_distance(pts, self._p, self._e) < r
        if len(self.free_boxes):
            hit |= ~points_in_any_box(pts, self.free_boxes, margin=-1e-9)
        if len(self.solid_boxes):
            hit |= points_in_any_box(pts, self.solid_boxes)
        return np.asarray(hit)

    def collides(self, pose_xy: Pose2 | Sequence[float] | FloatArray, radius: float) -> bool:
        """Whether a disc of ``radius`` [m] centred at ``pose_xy`` [m] hits the world.

        Parameters
        ----------
        pose_xy : Pose2 or (2,) float, m
            The disc's centre (a pose's heading is ignored).
        radius : float, m

        Raises
        ------
        ValueError
            A bad point or radius.
        """
        xy = (pose_xy.x, pose_xy.y) if isinstance(pose_xy, Pose2) else pose_xy
        if (
            type(self).collides_many is World.collides_many
            and isinstance(xy, tuple)
            and len(xy) == 2
            and type(xy[0]) is float
            and type(xy[1]) is float
            and math.isfinite(xy[0] + xy[1])
        ):
            # The robot's every substep asks this of a plain world: one compiled test.
            return bool(
                _disc_hits(
                    xy[0],
                    xy[1],
                    _radius(radius),
                    self._p,
                    self._e,
                    self.free_boxes,
                    self.solid_boxes,
                )
            )
        pts = np.asarray(xy, dtype=np.float64)
        if pts.shape != (2,):
            raise ValueError(f"pose_xy must be a Pose2 or an (x, y) pair, got shape {pts.shape}")
        return bool(self.collides_many(pts[None, :], radius)[0])

    def free(self, x: float, y: float, radius: float) -> bool:
        """Whether a disc of ``radius`` [m] at (x, y) [m] touches nothing."""
        return not self.collides((x, y), radius)

    def raycast_hits(
        self, origins: npt.ArrayLike, angles: npt.ArrayLike
    ) -> tuple[FloatArray, npt.NDArray[np.int64]]:
        """Nearest wall along each ray, and which segment it is.

        Parameters
        ----------
        origins : (K, 2) float, m
        angles : (K,) float, rad

        Returns
        -------
        ranges : (K,) float, m
            ``inf`` when nothing is hit.
        index : (K,) int
            Segment index, −1 when nothing is hit.

        Raises
        ------
        ValueError
            Bad shapes or non-finite values.
        """
        org = as_points(origins, "origins")
        ang = np.asarray(angles, dtype=np.float64)
        if ang.shape != (len(org),):
            raise ValueError(f"angles must be a ({len(org)},) array, got shape {ang.shape}")
        if not np.isfinite(ang).all():
            raise ValueError("angles must be finite")
        return cast_prepared(org, ang, self._p, self._e, self._length)

    def raycast(self, origins: npt.ArrayLike, angles: npt.ArrayLike) -> FloatArray:
        """(K,) distance [m] to the nearest wall along each ray, ``inf`` when nothing is hit.

        See :meth:`raycast_hits` for the parameters.
        """
        return self.raycast_hits(origins, angles)[0]

    def line_of_sight(self, origins: FloatArray, targets: FloatArray) -> BoolArray:
        """Whether each target is visible from its origin (no wall strictly between).

        Parameters
        ----------
        origins, targets : (N, 2) float, m
            Paired rows. A target lying on a wall (a corner, a foot point) is visible.

        Returns
        -------
        (N,) bool
        """
        if len(origins) == 0:
            return np.zeros(0, dtype=bool)
        delta = targets - origins
        dist = np.hypot(delta[:, 0], delta[:, 1])
        angles = np.arctan2(delta[:, 1], delta[:, 0])
        ranges, _ = cast_prepared(origins, angles, self._p, self._e, self._length)
        return np.asarray(ranges >= dist - SIGHT_TOL)

    def room_of(self, x: float, y: float) -> str | None:
        """The id of the room containing (x, y) [m], ``None`` in doorways, walls or outside."""
        labels = self.box_rooms
        assert labels is not None
        if not any(label is not None for label in labels):
            return None
        inside = points_in_boxes(np.array([[x, y]], dtype=np.float64), self.free_boxes)[0]
        for k in np.flatnonzero(inside):
            if labels[k] is not None:
                return labels[k]
        return None


# Sides meeting at each corner of Room.corners(), with the offset sign of the corner on each.
_CORNER_SIDES = (
    (("bottom", -1), ("left", -1)),
    (("bottom", 1), ("right", -1)),
    (("top", 1), ("right", 1)),
    (("top", -1), ("left", 1)),
)


def _door_side(room: Room, door: Door) -> DoorSide:
    pos = room.wall_at(door.x, door.y)
    assert pos is not None  # the plan was validated
    return DoorSide(room.id, pos.side, pos.offset, pos.distance)


def _corner_cut(
    room: Room,
    sides: tuple[tuple[str, int], ...],
    openings: dict[tuple[str, str], list[tuple[float, float]]],
) -> bool:
    """Whether a door opening reaches this corner of the room."""
    for side, sign in sides:
        end = sign * room.side_length(side) / 2
        for lo, hi in openings.get((room.id, side), []):
            if lo - EPS <= end <= hi + EPS:
                return True
    return False


def _wall_pieces(room: Room, side: str, cuts: list[tuple[float, float]]) -> list[FloatArray]:
    """The side of a room as segments, minus the openings ``cuts`` (offset intervals)."""
    half = room.side_length(side) / 2
    pieces = []
    at = -half
    for lo, hi in sorted(cuts):
        if lo > at + EPS:
            pieces.append((at, min(lo, half)))
        at = max(at, hi)
    if half > at + EPS:
        pieces.append((at, half))
    return [np.array([room.wall_point(side, a), room.wall_point(side, b)]) for a, b in pieces]


def _dedupe(points: FloatArray) -> FloatArray:
    """Points with near-duplicates (closer than 1 µm) removed, first occurrence kept."""
    if len(points) < 2:
        return points
    keys = np.round(points / 1e-6).astype(np.int64)
    _, first = np.unique(keys, axis=0, return_index=True)
    return np.asarray(points[np.sort(first)])


@njit(cache=True, nogil=True)
def _disc_hits(
    x: float,
    y: float,
    r: float,
    p: FloatArray,
    e: FloatArray,
    free_boxes: FloatArray,
    solid_boxes: FloatArray,
) -> bool:  # pragma: no cover - compiled
    """:meth:`World.collides_many` for one disc, with the same arithmetic."""
    if nearest_segment_distance(x, y, p, e) < r:
        return True
    if free_boxes.shape[0] > 0 and not in_any_box(x, y, free_boxes, -1e-9):
        return True
    return in_any_box(x, y, solid_boxes, 0.0)


def _radius(radius: float) -> float:
    if isinstance(radius, bool) or not isinstance(radius, int | float | np.floating):
        raise ValueError(f"radius must be a number, got {radius!r}")
    r = float(radius)
    if not math.isfinite(r) or r < 0:
        raise ValueError(f"radius must be a finite number >= 0, got {r!r}")
    return r
