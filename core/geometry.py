"""Planar poses, angle wrapping and ray casting: the one page on frames and units.

Units
-----
SI everywhere: metres for lengths and positions, radians for angles, seconds for time.
Angles are counter-clockwise from +x and normalised to (−π, π] by :func:`wrap_angle`. Arrays of
points are (N, 2) float64 [m], one point a row; wall segments are (M, 2, 2) float64 [m],
``segments[i] = [[x0, y0], [x1, y1]]``.

Frames (ROS REP-103 and REP-105)
--------------------------------
Every frame is right-handed with z up; in the robot's body frame x points forward and y left.

``world``
    Ground truth, fixed to the floor plan. Only the simulator knows it: rooms, doors, walls and
    the true robot pose are expressed in it.
``map``
    The mapper's frame. Its origin is the centre of the first space explored and it does not
    drift, but it may jump when the mapper corrects itself. ``map_to_world`` (a :class:`Pose2`)
    places it in the world for scoring and drawing.
``odom``
    Where odometry integrates. Its origin is the robot's start pose; it is continuous but
    drifts without bound. Odometry publishes ``odom → base_link``; the mapper's correction is
    ``map → odom``.
``base_link``
    Rigidly attached to the robot, origin at its centre of rotation. Sensor frames
    (``sonar_<i>``) hang below it, each at its mount pose.

A :class:`Pose2` ``T_ab`` is the pose of frame ``b`` expressed in frame ``a``: it maps points
given in ``b`` to ``a`` (:meth:`Pose2.apply`), and poses compose left to right,
``T_ac = T_ab @ T_bc``. For example the true robot pose is ``T_world_base``, the odometry pose
``T_odom_base``, and a sonar's mount ``T_base_sonar``, so the sonar in the world is
``T_world_base @ T_base_sonar``.

Ray casting
-----------
:func:`ray_segment_distances` intersects K rays with M segments at once (a (K, M) array of
distances along each ray, ``inf`` for a miss); :func:`cast_rays` keeps the nearest hit of each
ray, with the same arithmetic compiled by numba (it is the simulator's innermost loop).
Segment end points count as part of the segment, so a ray through the joint of two walls does
not slip between them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import overload

import numpy as np
import numpy.typing as npt
from numba import njit

from core.validate import finite_number as _finite_number

FloatArray = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]

TWO_PI = 2.0 * math.pi
#: Rays whose direction is this close to parallel with a segment (|sin| of the angle) miss it.
PARALLEL_EPS = 1e-12
#: Slack on the segment parameter s ∈ [0, 1] so that joints of walls are closed.
ENDPOINT_EPS = 1e-9


@overload
def wrap_angle(angle: float) -> float: ...


@overload
def wrap_angle(angle: FloatArray) -> FloatArray: ...


def wrap_angle(angle: float | FloatArray) -> float | FloatArray:
    """Normalise an angle to (−π, π].

    Angles already in range are returned unchanged (bit for bit), so wrapping never perturbs a
    value that needs no wrapping.

    Parameters
    ----------
    angle : float or ndarray of float
        Angle(s) [rad]; any finite value.

    Returns
    -------
    float or ndarray of float
        The same angle(s) in (−π, π] [rad]; an array keeps its shape. NaN stays NaN.
    """
    if isinstance(angle, np.ndarray):
        a = np.asarray(angle, dtype=np.float64)
        r = np.fmod(a, TWO_PI)
        r = np.where(r > math.pi, r - TWO_PI, r)
        r = np.where(r <= -math.pi, r + TWO_PI, r)
        keep = (a > -math.pi) & (a <= math.pi)
        return np.where(keep, a, r)
    value = float(angle)
    if -math.pi < value <= math.pi:
        return value
    rem = math.fmod(value, TWO_PI)
    if rem > math.pi:
        rem -= TWO_PI
    elif rem <= -math.pi:
        rem += TWO_PI
    return rem


@dataclass(frozen=True)
class Pose2:
    """A rigid transform of the plane: position (x, y) [m] and heading θ [rad].

    ``Pose2(x, y, theta)`` is the pose of a child frame in a parent frame; θ is wrapped to
    (−π, π] on construction. Compose with ``@`` (``parent_T_child @ child_T_grandchild``),
    invert with :meth:`inverse`, map points with :meth:`apply`.

    Parameters
    ----------
    x, y : float
        Origin of the child frame in the parent frame [m].
    theta : float
        Rotation of the child frame's x axis from the parent's, counter-clockwise [rad].

    Raises
    ------
    ValueError
        A field that is not a finite number.
    """

    x: float = 0.0
    y: float = 0.0
    theta: float = 0.0

    def __post_init__(self) -> None:
        x, y, theta = self.x, self.y, self.theta
        if type(x) is float and type(y) is float and type(theta) is float:
            # The common case (poses made by arithmetic on poses): one cheap test.
            if not math.isfinite(x + y + theta):  # a NaN or an infinity (or an overflow)
                _finite_number(x, "Pose2.x")
                _finite_number(y, "Pose2.y")
                _finite_number(theta, "Pose2.theta")
        else:
            object.__setattr__(self, "x", _finite_number(x, "Pose2.x"))
            object.__setattr__(self, "y", _finite_number(y, "Pose2.y"))
            theta = _finite_number(theta, "Pose2.theta")
        if not -math.pi < theta <= math.pi:
            theta = wrap_angle(theta)
        object.__setattr__(self, "theta", theta)

    @classmethod
    def identity(cls) -> Pose2:
        """The identity transform."""
        return cls(0.0, 0.0, 0.0)

    @property
    def xy(self) -> FloatArray:
        """(2,) float, m: the position."""
        return np.array([self.x, self.y], dtype=np.float64)

    def rotation(self) -> FloatArray:
        """(2, 2) float: the rotation matrix R(θ)."""
        c, s = math.cos(self.theta), math.sin(self.theta)
        return np.array([[c, -s], [s, c]], dtype=np.float64)

    def matrix(self) -> FloatArray:
        """(3, 3) float: the homogeneous transform [[R, t], [0, 1]]."""
        out = np.eye(3, dtype=np.float64)
        out[:2, :2] = self.rotation()
        out[:2, 2] = (self.x, self.y)
        return out

    def __matmul__(self, other: Pose2) -> Pose2:
        """Compose: ``(a @ b)`` is ``b`` expressed in ``a``'s parent frame."""
        if not isinstance(other, Pose2):
            return NotImplemented
        c, s = math.cos(self.theta), math.sin(self.theta)
        return Pose2(
            self.x + c * other.x - s * other.y,
            self.y + s * other.x + c * other.y,
            wrap_angle(self.theta + other.theta),
        )

    def inverse(self) -> Pose2:
        """The inverse transform: ``p @ p.inverse()`` is the identity (to rounding)."""
        c, s = math.cos(self.theta), math.sin(self.theta)
        return Pose2(-c * self.x - s * self.y, s * self.x - c * self.y, wrap_angle(-self.theta))

    def relative_to(self, other: Pose2) -> Pose2:
        """This pose seen from ``other`` (both in the same parent): ``other⁻¹ @ self``."""
        return other.inverse() @ self

    def apply(self, points: npt.ArrayLike) -> FloatArray:
        """Map points from the child frame to the parent frame.

        Parameters
        ----------
        points : (N, 2) or (2,) float, m
            Points in the child frame.

        Returns
        -------
        (N, 2) or (2,) float, m
            The same points in the parent frame (same shape as given).

        Raises
        ------
        ValueError
            Not an (N, 2) or (2,) numeric array.
        """
        pts = np.asarray(points, dtype=np.float64)
        if pts.shape == (2,):
            return np.asarray(pts @ self.rotation().T + self.xy, dtype=np.float64)
        if pts.ndim != 2 or pts.shape[1] != 2:
            raise ValueError(f"points must be an (N, 2) array, got shape {pts.shape}")
        return np.asarray(pts @ self.rotation().T + self.xy, dtype=np.float64)

    def distance_to(self, other: Pose2) -> float:
        """Euclidean distance between the two positions [m]."""
        return math.hypot(other.x - self.x, other.y - self.y)

    def to_dict(self) -> dict[str, float]:
        """``{"x": …, "y": …, "theta": …}`` [m, m, rad]."""
        return {"x": self.x, "y": self.y, "theta": self.theta}

    @classmethod
    def from_dict(cls, data: object) -> Pose2:
        """The pose of a ``{"x", "y", "theta"}`` mapping (``theta`` optional, default 0).

        Raises
        ------
        ValueError
            Not a mapping, a missing or unknown key, or a value that is not a finite number.
        """
        if not isinstance(data, dict):
            raise ValueError(f"a pose must be an object with x, y, theta, got {data!r}")
        unknown = sorted(set(map(str, data)) - {"x", "y", "theta"})
        if unknown:
            raise ValueError(f"unknown pose field(s): {', '.join(unknown)}")
        missing = [k for k in ("x", "y") if k not in data]
        if missing:
            raise ValueError(f"a pose needs {' and '.join(missing)}")
        return cls(data["x"], data["y"], data.get("theta", 0.0))


def as_points(points: npt.ArrayLike, name: str = "points") -> FloatArray:
    """Validate and convert to a finite (N, 2) float64 array [m].

    Raises
    ------
    ValueError
        Not an (N, 2) numeric array, or a NaN or infinity (the first bad row is named).
    """
    try:
        pts = np.asarray(points, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} must be an (N, 2) array of numbers: {exc}") from None
    if pts.ndim != 2 or pts.shape[1] != 2:
        raise ValueError(f"{name} must be an (N, 2) array, got shape {pts.shape}")
    bad = ~np.isfinite(pts).all(axis=1)
    if bad.any():
        row = int(np.flatnonzero(bad)[0])
        raise ValueError(f"{name}[{row}] is not finite: {pts[row].tolist()}")
    return pts


def as_segments(segments: npt.ArrayLike, name: str = "segments") -> FloatArray:
    """Validate and convert to a finite (M, 2, 2) float64 array [m].

    Raises
    ------
    ValueError
        Wrong shape or a non-finite coordinate.
    """
    try:
        seg = np.asarray(segments, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} must be an (M, 2, 2) array of numbers: {exc}") from None
    if seg.size == 0:
        return np.zeros((0, 2, 2), dtype=np.float64)
    if seg.ndim != 3 or seg.shape[1:] != (2, 2):
        raise ValueError(f"{name} must be an (M, 2, 2) array, got shape {seg.shape}")
    if not np.isfinite(seg).all():
        row = int(np.flatnonzero(~np.isfinite(seg).all(axis=(1, 2)))[0])
        raise ValueError(f"{name}[{row}] is not finite: {seg[row].tolist()}")
    return np.ascontiguousarray(seg)


def ray_segment_distances(
    origins: FloatArray, directions: FloatArray, segments: FloatArray
) -> FloatArray:
    """Distance along each ray to each segment, vectorised over rays and segments.

    Parameters
    ----------
    origins : (K, 2) float, m
        Ray origins.
    directions : (K, 2) float
        Unit direction of each ray.
    segments : (M, 2, 2) float, m
        Segments ``[[x0, y0], [x1, y1]]``.

    Returns
    -------
    (K, M) float, m
        t ≥ 0 such that ``origin + t·direction`` lies on the segment, ``inf`` where the ray
        misses it or runs parallel to it.

    Notes
    -----
    Inputs are not validated (this is the hot loop); use :func:`as_points` and
    :func:`as_segments` at the boundary.
    """
    p = segments[:, 0, :]  # (M, 2)
    e = segments[:, 1, :] - p  # (M, 2)
    ox, oy = origins[:, 0:1], origins[:, 1:2]  # (K, 1)
    ux, uy = directions[:, 0:1], directions[:, 1:2]
    wx, wy = p[:, 0] - ox, p[:, 1] - oy  # (K, M): segment start relative to the origin
    denom = ux * e[:, 1] - uy * e[:, 0]  # cross(u, e)
    length = np.hypot(e[:, 0], e[:, 1])
    ok = np.abs(denom) > PARALLEL_EPS * np.maximum(length, 1e-300)
    safe = np.where(ok, denom, 1.0)
    t = (wx * e[:, 1] - wy * e[:, 0]) / safe  # cross(w, e) / cross(u, e)
    s = (wx * uy - wy * ux) / safe  # cross(w, u) / cross(u, e)
    hit = ok & (t >= 0.0) & (s >= -ENDPOINT_EPS) & (s <= 1.0 + ENDPOINT_EPS)
    return np.where(hit, t, np.inf)


def cast_rays(
    origins: FloatArray, angles: FloatArray, segments: FloatArray
) -> tuple[FloatArray, npt.NDArray[np.int64]]:
    """Nearest segment hit by each ray.

    Parameters
    ----------
    origins : (K, 2) float, m
    angles : (K,) float, rad
        Ray directions, counter-clockwise from +x.
    segments : (M, 2, 2) float, m

    Returns
    -------
    ranges : (K,) float, m
        Distance to the nearest hit, ``inf`` when nothing is hit.
    index : (K,) int
        Index of the segment hit (the first of equally near ones), −1 when nothing is hit.

    Notes
    -----
    Same arithmetic as :func:`ray_segment_distances`, compiled: a few microseconds for tens
    of rays against hundreds of segments. Inputs are not validated.
    """
    p, e, length = segment_arrays(segments)
    return cast_prepared(origins, angles, p, e, length)


def segment_arrays(segments: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Start points (M, 2), direction vectors (M, 2) and lengths (M,) of segments [m]."""
    p = np.ascontiguousarray(segments[:, 0, :], dtype=np.float64)
    e = np.ascontiguousarray(segments[:, 1, :] - segments[:, 0, :], dtype=np.float64)
    return p, e, np.hypot(e[:, 0], e[:, 1])


def cast_prepared(
    origins: FloatArray, angles: FloatArray, p: FloatArray, e: FloatArray, length: FloatArray
) -> tuple[FloatArray, npt.NDArray[np.int64]]:
    """:func:`cast_rays` on segments already split by :func:`segment_arrays`."""
    k = len(origins)
    ranges = np.full(k, np.inf)
    index = np.full(k, -1, dtype=np.int64)
    if k and len(p):
        org = np.ascontiguousarray(origins, dtype=np.float64)
        ang = np.ascontiguousarray(angles, dtype=np.float64)
        _cast_kernel(org, np.cos(ang), np.sin(ang), p, e, length, ranges, index)
    return ranges, index


@njit(cache=True, nogil=True)
def _cast_kernel(
    origins: FloatArray,
    ux: FloatArray,
    uy: FloatArray,
    p: FloatArray,
    e: FloatArray,
    length: FloatArray,
    ranges: FloatArray,
    index: npt.NDArray[np.int64],
) -> None:  # pragma: no cover - compiled
    for k in range(origins.shape[0]):
        ox, oy, dx, dy = origins[k, 0], origins[k, 1], ux[k], uy[k]
        best = np.inf
        hit = -1
        for m in range(p.shape[0]):
            ex, ey = e[m, 0], e[m, 1]
            denom = dx * ey - dy * ex
            if not abs(denom) > PARALLEL_EPS * max(length[m], 1e-300):
                continue
            wx, wy = p[m, 0] - ox, p[m, 1] - oy
            t = (wx * ey - wy * ex) / denom
            if t < 0.0 or t >= best:
                continue
            s = (wx * dy - wy * dx) / denom
            if s < -ENDPOINT_EPS or s > 1.0 + ENDPOINT_EPS:
                continue
            best = t
            hit = m
        ranges[k] = best
        index[k] = hit


@njit(cache=True, nogil=True)
def nearest_segment_distance(
    x: float, y: float, p: FloatArray, e: FloatArray
) -> float:  # pragma: no cover - compiled
    """Distance [m] from (x, y) to the nearest segment (``inf`` when M = 0); compiled, for
    compiled callers; ``p`` and ``e`` come from :func:`segment_arrays`."""
    best = np.inf
    for m in range(p.shape[0]):
        ex, ey = e[m, 0], e[m, 1]
        dx, dy = x - p[m, 0], y - p[m, 1]
        len2 = ex * ex + ey * ey
        s = (dx * ex + dy * ey) / len2 if len2 > 0 else 0.0
        s = min(max(s, 0.0), 1.0)
        d = math.hypot(dx - s * ex, dy - s * ey)
        best = min(best, d)
    return best


@njit(cache=True, nogil=True)
def _min_distance_kernel(
    points: FloatArray, p: FloatArray, e: FloatArray, out: FloatArray
) -> None:  # pragma: no cover - compiled
    for n in range(points.shape[0]):
        out[n] = nearest_segment_distance(points[n, 0], points[n, 1], p, e)


def min_segment_distance(points: FloatArray, p: FloatArray, e: FloatArray) -> FloatArray:
    """(N,) distance [m] from each point to the nearest segment (``inf`` when M = 0).

    Compiled; ``p`` and ``e`` come from :func:`segment_arrays`.
    """
    out = np.full(len(points), np.inf)
    if len(points) and len(p):
        _min_distance_kernel(np.ascontiguousarray(points, dtype=np.float64), p, e, out)
    return out


def point_segment_distances(points: FloatArray, segments: FloatArray) -> FloatArray:
    """Euclidean distance from each point to each segment.

    Parameters
    ----------
    points : (N, 2) float, m
    segments : (M, 2, 2) float, m

    Returns
    -------
    (N, M) float, m
    """
    p = segments[:, 0, :]
    e = segments[:, 1, :] - p
    len2 = np.einsum("ij,ij->i", e, e)
    dx = points[:, 0:1] - p[:, 0]
    dy = points[:, 1:2] - p[:, 1]
    s = (dx * e[:, 0] + dy * e[:, 1]) / np.where(len2 > 0, len2, 1.0)
    s = np.clip(s, 0.0, 1.0)
    return np.asarray(np.hypot(dx - s * e[:, 0], dy - s * e[:, 1]), dtype=np.float64)


def perpendicular_feet(points: FloatArray, segments: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Foot of the perpendicular from each point to each segment's line.

    Parameters
    ----------
    points : (N, 2) float, m
    segments : (M, 2, 2) float, m

    Returns
    -------
    s : (N, M) float
        Parameter of the foot along the segment: it lies on the segment for s ∈ [0, 1].
    distance : (N, M) float, m
        Distance from the point to the segment's line (the perpendicular range).
    """
    p = segments[:, 0, :]
    e = segments[:, 1, :] - p
    len2 = np.einsum("ij,ij->i", e, e)
    length = np.sqrt(len2)
    dx = points[:, 0:1] - p[:, 0]
    dy = points[:, 1:2] - p[:, 1]
    safe2 = np.where(len2 > 0, len2, 1.0)
    s = (dx * e[:, 0] + dy * e[:, 1]) / safe2
    dist = np.abs(dx * e[:, 1] - dy * e[:, 0]) / np.where(length > 0, length, 1.0)
    return np.asarray(s, dtype=np.float64), np.asarray(dist, dtype=np.float64)


def box_corners(x: float, y: float, width: float, height: float, theta: float) -> FloatArray:
    """(4, 2) corners [m] of a box centred at (x, y), counter-clockwise from (−w/2, −h/2).

    ``width`` runs along the box's own x axis, at θ [rad] from the frame's x axis.
    """
    c, s = math.cos(theta), math.sin(theta)
    hw, hh = width / 2.0, height / 2.0
    local = np.array([[-hw, -hh], [hw, -hh], [hw, hh], [-hw, hh]], dtype=np.float64)
    rot = np.array([[c, -s], [s, c]], dtype=np.float64)
    return np.asarray(local @ rot.T + (x, y), dtype=np.float64)


def points_in_boxes(points: FloatArray, boxes: FloatArray, margin: float = 0.0) -> BoolArray:
    """Which points lie inside which oriented boxes.

    Parameters
    ----------
    points : (N, 2) float, m
    boxes : (B, 5) float
        Rows ``[x, y, theta, width, height]`` [m, m, rad, m, m].
    margin : float, m
        Shrink each box by this much on every side (negative grows it). Boundaries count as
        inside.

    Returns
    -------
    (N, B) bool
    """
    if len(boxes) == 0:
        return np.zeros((len(points), 0), dtype=bool)
    c, s = np.cos(boxes[:, 2]), np.sin(boxes[:, 2])
    dx = points[:, 0:1] - boxes[:, 0]
    dy = points[:, 1:2] - boxes[:, 1]
    u = dx * c + dy * s
    v = -dx * s + dy * c
    inside = (np.abs(u) <= boxes[:, 3] / 2 - margin) & (np.abs(v) <= boxes[:, 4] / 2 - margin)
    return np.asarray(inside)


def points_in_polygon(points: FloatArray, ring: FloatArray) -> BoolArray:
    """(N,) whether each point lies inside the simple polygon ``ring`` ((K, 2), either
    winding; even-odd rule, points on an edge either way)."""
    x, y = points[:, 0:1], points[:, 1:2]
    a, b = ring, np.roll(ring, -1, axis=0)
    crosses = (a[:, 1] > y) != (b[:, 1] > y)
    with np.errstate(divide="ignore", invalid="ignore"):
        at = a[:, 0] + (y - a[:, 1]) * (b[:, 0] - a[:, 0]) / (b[:, 1] - a[:, 1])
    return np.asarray((crosses & (x < at)).sum(axis=1) % 2 == 1)


def points_in_any_box(points: FloatArray, boxes: FloatArray, margin: float = 0.0) -> BoolArray:
    """(N,) whether each point lies in at least one box; compiled :func:`points_in_boxes`."""
    out = np.zeros(len(points), dtype=np.bool_)
    if len(points) and len(boxes):
        _any_box_kernel(
            np.ascontiguousarray(points, dtype=np.float64),
            np.ascontiguousarray(boxes, dtype=np.float64),
            float(margin),
            out,
        )
    return out


@njit(cache=True, nogil=True)
def in_any_box(
    x: float, y: float, boxes: FloatArray, margin: float
) -> bool:  # pragma: no cover - compiled
    """Whether (x, y) lies in at least one box shrunk by ``margin``; compiled, for compiled
    callers."""
    for b in range(boxes.shape[0]):
        c, s = math.cos(boxes[b, 2]), math.sin(boxes[b, 2])
        dx, dy = x - boxes[b, 0], y - boxes[b, 1]
        u = dx * c + dy * s
        v = -dx * s + dy * c
        if abs(u) <= boxes[b, 3] / 2 - margin and abs(v) <= boxes[b, 4] / 2 - margin:
            return True
    return False


@njit(cache=True, nogil=True)
def _any_box_kernel(
    points: FloatArray, boxes: FloatArray, margin: float, out: BoolArray
) -> None:  # pragma: no cover - compiled
    for n in range(points.shape[0]):
        if in_any_box(points[n, 0], points[n, 1], boxes, margin):
            out[n] = True


def json_number(value: float) -> float | None:
    """``value`` as a JSON-safe number, or ``None`` for NaN and infinities."""
    return float(value) if math.isfinite(value) else None
