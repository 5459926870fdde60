"""A hybrid map scored against the truth: rooms, doors, the room graph and the robot's pose.

:func:`score_map` takes a map as the SPEC §5 JSON dict the explorer writes and a :class:`Truth`
(the world's rooms as polygons and its doors as points, in the ``world`` frame) and returns a
:class:`MapScore`. Everything is scored in the ``world`` frame: map rooms and passages are
carried there by the map's ``map_to_world`` pose, odometry poses by ``odom_to_world``.

Rooms
-----
Each map room is a rectangle; each true room a simple polygon (a rectangle for a floor plan,
any shape for a segmented occupancy map). A map room and a true room may be matched when their
intersection over union (IoU) is at least ``iou_threshold``. Matching is one to one: the
assignment with the most matched pairs and, among those, the largest total IoU (an exact
Hungarian solve on each connected group of candidate pairs). For every match:

* **centre error** [m]: distance from the rectangle's centre to the polygon's area centroid;
* **size error** [m]: ``|Δwidth|`` and ``|Δheight|`` and their mean. Against a true rectangle
  the sides are paired by orientation (a rectangle at θ + 90° with its sides swapped is the same
  rectangle); against any other polygon the true sides are the extents of the polygon along
  the map rectangle's own axes (its bounding box in that orientation);
* **theta error** [deg], in [0, 45]: the angle between the two rectangles modulo 90°; ``None``
  when the true room is not a rectangle.

``room_precision`` is matched / map rooms and ``room_recall`` matched / true rooms.

A match needs overlap, so the centre error of matches leaves out the rooms a map put too far
off: a poor map scores few matches, each of them good. When the trajectory tells, per sample,
the space the robot was in (``trajectory.space``), each map room is also **traced** to the true
room the robot truly stood in for most of its samples in that space, and its **traced centre
error** is the distance between the two centres, whatever their overlap. That is the map's
error as the simulator knows it, over every room mapped.

The trajectory's true poses also tell which true rooms the robot **entered** (a sample lies
in the room). ``coverage`` is entered / true rooms and ``entered_recall`` the share of the
entered rooms a map room matched. Their product is the recall less any room matched without
being entered (which an explorer that maps spaces from inside rarely makes), so the two say
whether a poor recall comes from where the robot went or from what it made of the rooms it
went through.

Doors and edges
---------------
Every map passage (explored or not) is a door seen by the map; it matches a true door whose
centre lies within ``door_tolerance`` of its world position, one to one (most pairs, then the
smallest total distance). A passage with ``to`` not ``None`` is also an **edge** of the room
graph; it is a correct edge when it lies within ``door_tolerance`` of a true door *and* its
``from`` and ``to`` rooms are matched to that door's two rooms, in either order. Correct edges
are assigned one to one to true doors too, independently of the door matching, so
``edge_recall`` is correct edges / true doors and ``edge_precision`` correct edges / edges.
``duplicate_edges`` counts edges joining a pair of map rooms that an earlier edge already
joins; real floors do have two doors between the same rooms now and then, so it is a diagnostic,
not an error.

Ignored truth
-------------
:meth:`Truth.subset` keeps the rooms a benchmark scores (say, at least 4 m² and nearly
rectangular) and remembers the others as *ignored*, with the doors that touch them. A map room
that matches no kept room but would match an ignored one (IoU ≥ ``iou_threshold``) is neither a
hit nor a false positive: it leaves the precision's denominator. So does a map room that
matches no kept room and lies for at least :data:`PIECE_SHARE` of its area inside ignored
rooms: a *piece* of a space the benchmark leaves out, such as one leg of a ring corridor (an
explorer of rectangles maps the ring as several; ``piece_map_rooms``). ``strict_room_precision``
counts the pieces as false positives. Likewise an unmatched passage (or wrong edge) within
``door_tolerance`` of an ignored door. So mapping a small room the benchmark leaves out never
costs precision.

Empty cases
-----------
A ratio whose denominator is zero is ``None``, never NaN: no map rooms → ``room_precision`` is
``None`` and ``room_recall`` 0 (when the truth has rooms); no true doors → ``door_recall`` and
``edge_recall`` are ``None``; no passages → ``door_precision`` ``None``; no edges →
``edge_precision`` ``None``; no matches → the mean and median errors are ``None``. A map without
``trajectory`` (or with an empty one) has ``pose`` ``None`` and every pose metric ``None``,
no ``entered`` rooms and ``coverage`` and ``entered_recall`` ``None``; a track that enters no
true room has ``coverage`` 0 and ``entered_recall`` ``None``. :meth:`MapScore.to_dict` is
plain JSON with no NaN or Infinity.

Pose
----
``trajectory`` holds, per sample, the distance travelled [m], the true pose (world frame), the
odometry pose (odom frame) and the mapper's corrected pose (map frame). The position error of
odometry is ``|odom_to_world ∘ odom − true|`` and that of the corrected pose
``|map_to_world ∘ corrected − true|`` [m]; heading errors are the wrapped differences [rad].
:meth:`PoseScore.error_vs_distance` bins both by distance travelled, to see whether the error
grows with it (odometry's does; a corrected pose's should not).

Bad input (a missing key, a wrong type, NaN, a passage naming an unknown room) raises
``ValueError`` whose message starts with the JSON path of the first problem, e.g.
``rooms[2].width: must be a positive finite number, got -1.0``.

References
----------
.. [1] T. Pedrosa, A. Medeiros, P. Alsina, "Uma proposta de SLAM com determinação de
   informações geométricas do ambiente".
.. [2] I. E. Sutherland, G. W. Hodgman, "Reentrant Polygon Clipping", Communications of the
   ACM 17(1), 1974.
.. [3] J. Munkres, "Algorithms for the Assignment and Transportation Problems", Journal of the
   SIAM 5(1), 1957.
.. [4] R. Bormann, F. Jordan, W. Li, J. Hampp, M. Hägele, "Room Segmentation: Survey,
   Implementation, and Analysis", ICRA 2016 (the ipa room-segmentation benchmark).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import numpy.typing as npt

from core.floorplan import FloorPlan
from core.geometry import FloatArray, Pose2, as_points, points_in_polygon, wrap_angle
from core.validate import as_array as _array
from core.validate import as_object as _object
from core.validate import required as _key

IntArray = npt.NDArray[np.int64]

#: The map document's ``format``.
MAP_FORMAT = "roomgraph.map/1"
#: The sides a passage can lie on.
WALLS = ("top", "bottom", "left", "right")
#: Relative tolerance for "this polygon is a rectangle" (|cos| of a corner, collinearity).
RECTANGLE_TOL = 1e-6
#: A map room matched to nothing, this share of whose area lies inside ignored true rooms, is
#: a piece of a space the benchmark leaves out (a corridor's leg): no false positive.
PIECE_SHARE = 0.5


# --------------------------------------------------------------------------------------------
# Polygons


def _polygon(polygon: npt.ArrayLike, name: str = "polygon") -> FloatArray:
    """A finite (K, 2) array with K ≥ 3 (a repeated closing vertex dropped)."""
    pts = as_points(polygon, name)
    if len(pts) > 3 and np.array_equal(pts[0], pts[-1]):
        pts = pts[:-1]
    if len(pts) < 3:
        raise ValueError(f"{name} needs at least 3 vertices, got {len(pts)}")
    return pts


def _signed_area(pts: FloatArray) -> float:
    """Shoelace area of a (K, 2) ring [m²], positive counter-clockwise (no validation)."""
    if len(pts) < 3:
        return 0.0
    q = pts - pts[0]  # relative coordinates: no cancellation far from the origin
    x, y = q[:, 0], q[:, 1]
    return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(np.roll(x, -1), y))


def polygon_area(polygon: npt.ArrayLike, *, signed: bool = False) -> float:
    """Area of a simple polygon.

    Parameters
    ----------
    polygon : (K, 2) float, m
        Vertices in order, K ≥ 3; the ring closes itself (a repeated first vertex at the end
        is accepted).
    signed : bool
        Return the signed area: positive for counter-clockwise vertices, negative for
        clockwise ones.

    Returns
    -------
    float, m²
        The (signed) area by the shoelace formula.

    Raises
    ------
    ValueError
        Not a finite (K, 2) array with K ≥ 3.
    """
    area = _signed_area(_polygon(polygon))
    return area if signed else abs(area)


def polygon_centroid(polygon: npt.ArrayLike) -> FloatArray:
    """Area centroid of a simple polygon.

    Parameters
    ----------
    polygon : (K, 2) float, m
        Vertices in order (either orientation), K ≥ 3.

    Returns
    -------
    (2,) float, m
        The centre of mass of the polygon's area (not the mean of its vertices).

    Raises
    ------
    ValueError
        Not a finite (K, 2) array with K ≥ 3, or a polygon of zero area.
    """
    pts = _polygon(polygon)
    origin = pts[0]
    q = pts - origin
    x, y = q[:, 0], q[:, 1]
    xn, yn = np.roll(x, -1), np.roll(y, -1)
    cross = x * yn - xn * y
    area = 0.5 * float(cross.sum())
    scale = float(np.ptp(q, axis=0).max()) ** 2
    if abs(area) <= 1e-15 * max(scale, 1e-300):
        raise ValueError("polygon has zero area: it has no centroid")
    cx = float(((x + xn) * cross).sum()) / (6.0 * area)
    cy = float(((y + yn) * cross).sum()) / (6.0 * area)
    return np.array([origin[0] + cx, origin[1] + cy], dtype=np.float64)


def rectangle_polygon(x: float, y: float, width: float, height: float, theta: float) -> FloatArray:
    """The four corners of an oriented rectangle, counter-clockwise.

    Parameters
    ----------
    x, y : float, m
        Centre.
    width, height : float, m
        Sides along the rectangle's own x and y axes, > 0.
    theta : float, rad
        Orientation of the rectangle's x axis, counter-clockwise from the frame's x axis.

    Returns
    -------
    (4, 2) float, m
        Corners starting at the rectangle-frame (−w/2, −h/2) corner.

    Raises
    ------
    ValueError
        A non-finite value or a non-positive side.
    """
    values = {"x": x, "y": y, "width": width, "height": height, "theta": theta}
    for name, value in values.items():
        _finite(value, name)
    if not (width > 0 and height > 0):
        raise ValueError(f"width and height must be positive, got {width!r} and {height!r}")
    c, s = math.cos(theta), math.sin(theta)
    hw, hh = 0.5 * width, 0.5 * height
    local = np.array([[-hw, -hh], [hw, -hh], [hw, hh], [-hw, hh]], dtype=np.float64)
    return np.asarray(local @ np.array([[c, s], [-s, c]]) + (x, y), dtype=np.float64)


def _is_convex(pts: FloatArray) -> bool:
    """Whether a ring turns one way only (collinear vertices allowed)."""
    e = np.roll(pts, -1, axis=0) - pts
    turn = e[:, 0] * np.roll(e[:, 1], -1) - e[:, 1] * np.roll(e[:, 0], -1)
    tol = 1e-12 * float((e**2).sum(axis=1).max())
    return bool((turn >= -tol).all() or (turn <= tol).all())


def clip_polygon(subject: npt.ArrayLike, clip: npt.ArrayLike) -> FloatArray:
    """The part of a polygon inside a convex polygon (Sutherland–Hodgman).

    Parameters
    ----------
    subject : (K, 2) float, m
        Any simple polygon, convex or not, either orientation.
    clip : (L, 2) float, m
        A convex polygon, either orientation.

    Returns
    -------
    (P, 2) float, m
        The clipped ring (P may be 0). For a non-convex subject cut into several pieces the
        pieces come joined by zero-width bridges along the clip's edges: the shoelace area of
        the ring is still exactly the area of the intersection.

    Raises
    ------
    ValueError
        A polygon that is not a finite (K, 2) array with K ≥ 3, or a ``clip`` that is not convex.
    """
    ring = _polygon(subject, "subject")
    window = _polygon(clip, "clip")
    if not _is_convex(window):
        raise ValueError("clip polygon must be convex")
    return _clip(ring, window)


def _clip(ring: FloatArray, window: FloatArray) -> FloatArray:
    if _signed_area(window) < 0:
        window = window[::-1]
    for a, b in zip(window, np.roll(window, -1, axis=0), strict=True):
        if len(ring) == 0:
            break
        edge = b - a
        # > 0 left of the edge, i.e. inside a counter-clockwise window.
        side = edge[0] * (ring[:, 1] - a[1]) - edge[1] * (ring[:, 0] - a[0])
        prev, side_prev = np.roll(ring, 1, axis=0), np.roll(side, 1)
        inside, inside_prev = side >= 0.0, side_prev >= 0.0
        crossing = inside != inside_prev
        denom = np.where(crossing, side_prev - side, 1.0)  # never 0 where the sides differ
        t = np.where(crossing, side_prev / denom, 0.0)
        cut = prev + t[:, None] * (ring - prev)
        # Per vertex: the crossing into or out of the window first, then the vertex if inside.
        candidates = np.stack([cut, ring], axis=1)  # (K, 2, 2)
        keep = np.stack([crossing, inside], axis=1)  # (K, 2)
        ring = candidates[keep]
    return np.asarray(ring, dtype=np.float64).reshape(-1, 2)


def iou(poly_a: npt.ArrayLike, poly_b: npt.ArrayLike) -> float:
    """Intersection over union of two polygons, the second convex.

    Parameters
    ----------
    poly_a : (K, 2) float, m
        Any simple polygon (a true room: convex or not).
    poly_b : (L, 2) float, m
        A convex polygon (a map rectangle).

    Returns
    -------
    float
        Area(a ∩ b) / area(a ∪ b), in [0, 1]; 0 when both are degenerate.

    Raises
    ------
    ValueError
        A polygon that is not a finite (K, 2) array with K ≥ 3, or a ``poly_b`` that is not
        convex.

    Notes
    -----
    ``poly_a`` is clipped by ``poly_b`` (Sutherland–Hodgman needs only the clip polygon to be
    convex), so the intersection of an L-shaped room with a rectangle is exact.
    """
    a = _polygon(poly_a, "poly_a")
    b = _polygon(poly_b, "poly_b")
    if not _is_convex(b):
        raise ValueError("poly_b must be convex")
    return _iou(a, abs(_signed_area(a)), b, abs(_signed_area(b)))


def _iou(a: FloatArray, area_a: float, b: FloatArray, area_b: float) -> float:
    inter = min(abs(_signed_area(_clip(a, b))), area_a, area_b)
    union = area_a + area_b - inter
    return float(inter / union) if union > 0 else 0.0


def _convex_hull(pts: FloatArray) -> FloatArray:
    """Counter-clockwise convex hull (monotone chain), collinear points dropped."""
    order = np.lexsort((pts[:, 1], pts[:, 0]))
    p = [(float(pts[i, 0]), float(pts[i, 1])) for i in order]

    def half(points: list[tuple[float, float]]) -> list[tuple[float, float]]:
        out: list[tuple[float, float]] = []
        for q in points:
            while len(out) >= 2:
                (ox, oy), (ax, ay) = out[-2], out[-1]
                if (ax - ox) * (q[1] - oy) - (ay - oy) * (q[0] - ox) > 0:
                    break
                out.pop()
            out.append(q)
        return out

    lower, upper = half(p), half(p[::-1])
    return np.array(lower[:-1] + upper[:-1], dtype=np.float64).reshape(-1, 2)


def min_area_rectangle(polygon: npt.ArrayLike) -> tuple[float, float, float, float, float]:
    """The smallest-area rectangle enclosing a polygon.

    Parameters
    ----------
    polygon : (K, 2) float, m
        Any polygon (only its convex hull matters).

    Returns
    -------
    x, y, width, height, theta : float
        Centre [m], sides [m] and orientation of the width axis [rad], θ in (−π/2, π/2]. One
        side of the rectangle lies along an edge of the convex hull.

    Raises
    ------
    ValueError
        Not a finite (K, 2) array with K ≥ 3, or every point on one line.
    """
    hull = _convex_hull(_polygon(polygon))
    if len(hull) < 3:
        raise ValueError("polygon is degenerate (all points on one line)")
    best: tuple[float, float, float, float, float] | None = None
    best_area = math.inf
    for a, b in zip(hull, np.roll(hull, -1, axis=0), strict=True):
        theta = math.atan2(float(b[1] - a[1]), float(b[0] - a[0]))
        if theta <= -math.pi / 2:
            theta += math.pi
        elif theta > math.pi / 2:
            theta -= math.pi
        c, s = math.cos(theta), math.sin(theta)
        u = hull[:, 0] * c + hull[:, 1] * s
        v = -hull[:, 0] * s + hull[:, 1] * c
        w, h = float(np.ptp(u)), float(np.ptp(v))
        if w * h < best_area:
            best_area = w * h
            cu, cv = 0.5 * float(u.max() + u.min()), 0.5 * float(v.max() + v.min())
            best = (cu * c - cv * s, cu * s + cv * c, w, h, theta)
    assert best is not None
    return best


def _rectangle_of(pts: FloatArray) -> tuple[float, float, float, float, float] | None:
    """(x, y, width, height, theta) when a ring is a rectangle, else ``None``.

    ``width`` is the length of the first edge (after dropping repeated and collinear vertices)
    and ``theta`` its direction, so a room's ``corners()`` give back its own width and θ (the
    ring must be counter-clockwise).
    """
    ring = pts
    for _ in range(2):  # drop zero-length edges, then collinear middle vertices
        e_next = np.roll(ring, -1, axis=0) - ring
        e_prev = ring - np.roll(ring, 1, axis=0)
        n_next, n_prev = np.hypot(*e_next.T), np.hypot(*e_prev.T)
        scale = float(max(n_next.max(), 1e-300))
        cross = e_prev[:, 0] * e_next[:, 1] - e_prev[:, 1] * e_next[:, 0]
        dot = (e_prev * e_next).sum(axis=1)
        straight = (np.abs(cross) <= RECTANGLE_TOL * n_prev * n_next) & (dot > 0)
        keep = (n_prev > RECTANGLE_TOL * scale) & ~straight
        ring = ring[keep]
        if len(ring) < 3:
            return None
    if len(ring) != 4:
        return None
    e = np.roll(ring, -1, axis=0) - ring
    lengths = np.hypot(e[:, 0], e[:, 1])
    dots = (e * np.roll(e, -1, axis=0)).sum(axis=1)
    if (np.abs(dots) > RECTANGLE_TOL * lengths * np.roll(lengths, -1)).any():
        return None
    centre = ring.mean(axis=0)
    theta = math.atan2(float(e[0, 1]), float(e[0, 0]))
    return float(centre[0]), float(centre[1]), float(lengths[0]), float(lengths[1]), theta


# --------------------------------------------------------------------------------------------
# Assignment


def _hungarian(cost: FloatArray) -> IntArray:
    """Minimum-cost assignment of every row of an (n, m) matrix, n ≤ m, to distinct columns.

    Shortest augmenting paths with row and column potentials, O(n² m); returns the column of
    each row.
    """
    n, m = cost.shape
    u = np.zeros(n + 1)
    v = np.zeros(m + 1)
    owner = np.zeros(m + 1, dtype=np.int64)  # owner[j]: 1-based row on column j, 0 for none
    way = np.zeros(m + 1, dtype=np.int64)
    for i in range(1, n + 1):
        owner[0] = i
        j0 = 0
        slack = np.full(m + 1, np.inf)
        used = np.zeros(m + 1, dtype=bool)
        while True:
            used[j0] = True
            i0 = owner[j0]
            reduced = cost[i0 - 1] - u[i0] - v[1:]
            better = ~used[1:] & (reduced < slack[1:])
            slack[1:][better] = reduced[better]
            way[1:][better] = j0
            free = np.where(used[1:], np.inf, slack[1:])
            j1 = int(np.argmin(free)) + 1
            delta = float(free[j1 - 1])
            u[owner[used]] += delta
            v[used] -= delta
            slack[~used] -= delta
            j0 = j1
            if owner[j0] == 0:
                break
        while j0:
            j1 = int(way[j0])
            owner[j0] = owner[j1]
            j0 = j1
    out = np.full(n, -1, dtype=np.int64)
    for j in range(1, m + 1):
        if owner[j]:
            out[owner[j] - 1] = j - 1
    return out


def _match(score: FloatArray, admissible: npt.NDArray[np.bool_]) -> list[tuple[int, int]]:
    """One-to-one pairs (row, column) among admissible ones: most pairs, then most score.

    ``score`` is in [0, 1]. Each connected group of admissible pairs is solved exactly on its
    own (groups are tiny for rooms and doors), so large maps stay cheap.
    """
    rows, cols = admissible.shape
    pairs: list[tuple[int, int]] = []
    seen_r = np.zeros(rows, dtype=bool)
    seen_c = np.zeros(cols, dtype=bool)
    for start in range(rows):
        if seen_r[start] or not admissible[start].any():
            continue
        group_r, group_c = [start], []
        seen_r[start] = True
        frontier_r = [start]
        while frontier_r:
            new_c = [int(c) for r in frontier_r for c in np.flatnonzero(admissible[r])]
            new_c = [c for c in dict.fromkeys(new_c) if not seen_c[c]]
            seen_c[new_c] = True
            group_c += new_c
            new_r = [int(r) for c in new_c for r in np.flatnonzero(admissible[:, c])]
            frontier_r = [r for r in dict.fromkeys(new_r) if not seen_r[r]]
            seen_r[frontier_r] = True
            group_r += frontier_r
        sub_ok = admissible[np.ix_(group_r, group_c)]
        # Every pair is worth more than all the score a smaller matching could gain.
        bonus = min(len(group_r), len(group_c)) + 1.0
        weight = np.where(sub_ok, bonus + score[np.ix_(group_r, group_c)], 0.0)
        transpose = len(group_r) > len(group_c)
        assigned = _hungarian(-(weight.T if transpose else weight))
        for k, other in enumerate(assigned):
            r, c = (int(other), k) if transpose else (k, int(other))
            if sub_ok[r, c]:
                pairs.append((group_r[r], group_c[c]))
    return sorted(pairs)


# --------------------------------------------------------------------------------------------
# Truth


def _finite(value: object, path: str) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float | np.integer | np.floating):
        raise ValueError(f"{path}: must be a finite number, got {value!r}")
    out = float(value)
    if not math.isfinite(out):
        raise ValueError(f"{path}: must be a finite number, got {out!r}")
    return out


def _readonly(array: npt.NDArray[Any]) -> npt.NDArray[Any]:
    array.setflags(write=False)
    return array


@dataclass(frozen=True, eq=False)
class Truth:
    """The world's rooms and doors, as a map is scored against them (world frame).

    Parameters
    ----------
    room_ids : tuple of str
        Unique room names.
    room_polygons : tuple of (K, 2) float arrays, m
        One simple polygon per room (K ≥ 3, non-convex allowed, positive area); stored
        counter-clockwise.
    door_ids : tuple of str
        Unique door names.
    door_points : (D, 2) float, m
        Door centres.
    door_rooms : tuple of (str, str)
        The two rooms each door joins, ids from ``room_ids``.
    door_widths : (D,) float, m
        Door widths, > 0.
    ignored_polygons : tuple of (K, 2) float arrays, m
        Rooms left out of scoring (see :meth:`subset`): a map room matching one of them is
        not a false positive.
    ignored_door_points : (E, 2) float, m
        Doors left out of scoring: a passage at one of them is not a false positive.

    Raises
    ------
    ValueError
        Inconsistent lengths, duplicate ids, a bad polygon, a non-positive width or a door
        naming an unknown room.
    """

    room_ids: tuple[str, ...]
    room_polygons: tuple[FloatArray, ...]
    door_ids: tuple[str, ...] = ()
    door_points: FloatArray = field(default_factory=lambda: np.zeros((0, 2)))
    door_rooms: tuple[tuple[str, str], ...] = ()
    door_widths: FloatArray = field(default_factory=lambda: np.zeros(0))
    ignored_polygons: tuple[FloatArray, ...] = ()
    ignored_door_points: FloatArray = field(default_factory=lambda: np.zeros((0, 2)))
    _areas: FloatArray = field(init=False, repr=False)
    _centroids: FloatArray = field(init=False, repr=False)
    _boxes: FloatArray = field(init=False, repr=False)
    _rectangles: tuple[tuple[float, float, float, float, float] | None, ...] = field(
        init=False, repr=False
    )

    def __post_init__(self) -> None:
        ids = tuple(self.room_ids)
        if any(not isinstance(r, str) or not r for r in ids):
            raise ValueError(f"room_ids must be non-empty strings, got {ids!r}")
        if len(set(ids)) != len(ids):
            raise ValueError(f"room_ids must be unique, got {ids!r}")
        polys = tuple(
            self._ring(p, f"room_polygons[{i}]") for i, p in enumerate(self.room_polygons)
        )
        if len(polys) != len(ids):
            raise ValueError(f"{len(ids)} room_ids but {len(polys)} room_polygons")
        ignored = tuple(
            self._ring(p, f"ignored_polygons[{i}]") for i, p in enumerate(self.ignored_polygons)
        )
        door_ids = tuple(self.door_ids)
        if any(not isinstance(d, str) or not d for d in door_ids):
            raise ValueError(f"door_ids must be non-empty strings, got {door_ids!r}")
        if len(set(door_ids)) != len(door_ids):
            raise ValueError(f"door_ids must be unique, got {door_ids!r}")
        n = len(door_ids)
        points = as_points(np.asarray(self.door_points).reshape(-1, 2), "door_points")
        widths = np.asarray(self.door_widths, dtype=np.float64).reshape(-1)
        rooms = tuple(tuple(pair) for pair in self.door_rooms)
        if len(points) != n or len(widths) != n or len(rooms) != n:
            raise ValueError(
                f"{n} door_ids but {len(points)} door_points, {len(rooms)} door_rooms and "
                f"{len(widths)} door_widths"
            )
        if not (np.isfinite(widths) & (widths > 0)).all():
            raise ValueError(f"door_widths must be positive and finite, got {widths.tolist()}")
        known = set(ids)
        for k, pair in enumerate(rooms):
            if len(pair) != 2 or any(r not in known for r in pair):
                raise ValueError(f"door_rooms[{k}]: must be two ids of room_ids, got {pair!r}")
        ignored_doors = as_points(
            np.asarray(self.ignored_door_points).reshape(-1, 2), "ignored_door_points"
        )
        set_ = object.__setattr__
        set_(self, "room_ids", ids)
        set_(self, "room_polygons", polys)
        set_(self, "ignored_polygons", ignored)
        set_(self, "door_ids", door_ids)
        set_(self, "door_points", _readonly(points.copy()))
        set_(self, "door_rooms", rooms)
        set_(self, "door_widths", _readonly(widths.copy()))
        set_(self, "ignored_door_points", _readonly(ignored_doors.copy()))
        set_(self, "_areas", _readonly(np.array([_signed_area(p) for p in polys])))
        centroids = [polygon_centroid(p) for p in polys]
        set_(self, "_centroids", _readonly(np.array(centroids).reshape(-1, 2)))
        boxes = [np.concatenate([p.min(axis=0), p.max(axis=0)]) for p in polys]
        set_(self, "_boxes", _readonly(np.array(boxes).reshape(-1, 4)))
        set_(self, "_rectangles", tuple(_rectangle_of(p) for p in polys))

    @staticmethod
    def _ring(polygon: npt.ArrayLike, name: str) -> FloatArray:
        ring = _polygon(polygon, name)
        area = _signed_area(ring)
        if area == 0 or not math.isfinite(area):
            raise ValueError(f"{name}: polygon has zero area")
        ring = ring[::-1].copy() if area < 0 else ring.copy()
        return _readonly(ring)

    @classmethod
    def from_plan(cls, plan: FloorPlan) -> Truth:
        """The truth of a floor plan: its rooms as rectangles, its doors as points.

        Parameters
        ----------
        plan : FloorPlan
            A validated plan (world frame).

        Returns
        -------
        Truth
            Rooms in plan order, each the polygon of its four corners (counter-clockwise from
            the room-frame (−w/2, −h/2) corner, so its width and θ are recovered exactly);
            doors in plan order.

        Raises
        ------
        ValueError
            ``plan`` is not a FloorPlan.
        """
        if not isinstance(plan, FloorPlan):
            raise ValueError(f"plan must be a FloorPlan, got {type(plan).__name__}")
        return cls(
            room_ids=tuple(r.id for r in plan.rooms),
            room_polygons=tuple(r.corners() for r in plan.rooms),
            door_ids=tuple(d.id for d in plan.doors),
            door_points=np.array([(d.x, d.y) for d in plan.doors], dtype=np.float64).reshape(-1, 2),
            door_rooms=tuple((d.between[0], d.between[1]) for d in plan.doors),
            door_widths=np.array([d.width for d in plan.doors], dtype=np.float64),
        )

    @property
    def n_rooms(self) -> int:
        """Number of rooms scored."""
        return len(self.room_ids)

    @property
    def n_doors(self) -> int:
        """Number of doors scored."""
        return len(self.door_ids)

    def room_areas(self) -> FloatArray:
        """(R,) float, m²: the area of each room."""
        return self._areas.copy()

    def room_centroids(self) -> FloatArray:
        """(R, 2) float, m: the area centroid of each room."""
        return self._centroids.copy()

    def room_fill(self) -> FloatArray:
        """(R,) float in (0, 1]: each room's area over that of its smallest enclosing rectangle.

        1 for a rectangle; low for L shapes, corridors with alcoves and segmentation debris.
        """
        boxes = [min_area_rectangle(p) for p in self.room_polygons]
        out = np.array([b[2] * b[3] for b in boxes], dtype=np.float64).reshape(-1)
        return np.minimum(self._areas / out, 1.0)

    def is_rectangle(self, index: int) -> bool:
        """Whether room ``index``'s polygon is a rectangle (so it has a theta error)."""
        return self._rectangles[index] is not None

    def subset(self, room_mask: npt.ArrayLike) -> Truth:
        """The truth restricted to some rooms; the others (and their doors) become ignored.

        Parameters
        ----------
        room_mask : (R,) bool
            Which rooms to keep, in ``room_ids`` order; e.g.
            ``(truth.room_areas() >= 4.0) & (truth.room_fill() >= 0.9)``.

        Returns
        -------
        Truth
            The kept rooms and the doors joining two kept rooms. Dropped rooms join
            ``ignored_polygons`` and dropped doors ``ignored_door_points``: a map room or passage
            that only matches those counts neither for nor against the map.

        Raises
        ------
        ValueError
            A mask that is not R booleans.
        """
        mask = np.asarray(room_mask)
        if mask.dtype != np.bool_ or mask.shape != (self.n_rooms,):
            raise ValueError(
                f"room_mask must be {self.n_rooms} booleans, got dtype {mask.dtype} and shape "
                f"{mask.shape}"
            )
        kept = {rid for rid, keep in zip(self.room_ids, mask, strict=True) if keep}
        doors = [k for k, pair in enumerate(self.door_rooms) if set(pair) <= kept]
        dropped = sorted(set(range(self.n_doors)) - set(doors))
        return Truth(
            room_ids=tuple(r for r, keep in zip(self.room_ids, mask, strict=True) if keep),
            room_polygons=tuple(
                p for p, keep in zip(self.room_polygons, mask, strict=True) if keep
            ),
            door_ids=tuple(self.door_ids[k] for k in doors),
            door_points=self.door_points[doors].reshape(-1, 2),
            door_rooms=tuple(self.door_rooms[k] for k in doors),
            door_widths=self.door_widths[doors],
            ignored_polygons=self.ignored_polygons
            + tuple(p for p, keep in zip(self.room_polygons, mask, strict=True) if not keep),
            ignored_door_points=np.concatenate(
                [self.ignored_door_points, self.door_points[dropped].reshape(-1, 2)]
            ),
        )


# --------------------------------------------------------------------------------------------
# The map document


@dataclass(frozen=True)
class _MapRoom:
    id: int
    x: float
    y: float
    width: float
    height: float
    theta: float


@dataclass(frozen=True)
class _MapPassage:
    id: int
    origin: int
    to: int | None
    x: float
    y: float
    width: float


@dataclass(frozen=True)
class _Trajectory:
    distance: FloatArray
    true: FloatArray
    odom: FloatArray
    corrected: FloatArray
    space: IntArray | None = None  # the map room the robot was in, −1 for none


@dataclass(frozen=True)
class _Map:
    rooms: tuple[_MapRoom, ...]
    passages: tuple[_MapPassage, ...]
    map_to_world: Pose2
    odom_to_world: Pose2 | None
    trajectory: _Trajectory | None


def _int(value: object, path: str) -> int:
    if isinstance(value, bool) or not isinstance(value, int | np.integer):
        raise ValueError(f"{path}: must be an integer, got {value!r}")
    return int(value)


def _positive(value: object, path: str) -> float:
    out = _finite(value, path)
    if out <= 0:
        raise ValueError(f"{path}: must be a positive finite number, got {out!r}")
    return out


def _pose(value: object, path: str) -> Pose2:
    obj = _object(value, path)
    x, y, theta = (_finite(_key(obj, k, path), f"{path}.{k}") for k in ("x", "y", "theta"))
    return Pose2(x, y, theta)


def _rows(value: object, width: int, path: str) -> FloatArray:
    """An array of ``width``-number rows (width 1: an array of numbers) as float64."""
    rows = _array(value, path)
    out = np.empty((len(rows), width), dtype=np.float64)
    for i, row in enumerate(rows):
        if width == 1:
            out[i, 0] = _finite(row, f"{path}[{i}]")
            continue
        items = _array(row, f"{path}[{i}]")
        if len(items) != width:
            raise ValueError(f"{path}[{i}]: must hold {width} numbers, got {len(items)}")
        for k, item in enumerate(items):
            out[i, k] = _finite(item, f"{path}[{i}][{k}]")
    return out


def _parse_room(value: object, path: str) -> _MapRoom:
    obj = _object(value, path)
    room = _MapRoom(
        id=_int(_key(obj, "id", path), f"{path}.id"),
        x=_finite(_key(obj, "x", path), f"{path}.x"),
        y=_finite(_key(obj, "y", path), f"{path}.y"),
        width=_positive(_key(obj, "width", path), f"{path}.width"),
        height=_positive(_key(obj, "height", path), f"{path}.height"),
        theta=_finite(_key(obj, "theta", path), f"{path}.theta"),
    )
    for name in ("votes", "points"):
        if name in obj and (_int(obj[name], f"{path}.{name}") < 0):
            raise ValueError(f"{path}.{name}: must be >= 0, got {obj[name]!r}")
    return room


def _parse_passage(value: object, path: str, rooms: set[int]) -> _MapPassage:
    obj = _object(value, path)
    origin = _int(_key(obj, "from", path), f"{path}.from")
    if origin not in rooms:
        raise ValueError(f"{path}.from: unknown room {origin}")
    to_value = _key(obj, "to", path)
    to = None if to_value is None else _int(to_value, f"{path}.to")
    if to is not None and to not in rooms:
        raise ValueError(f"{path}.to: unknown room {to}")
    if "wall" in obj and obj["wall"] not in WALLS:
        raise ValueError(f"{path}.wall: must be one of {', '.join(WALLS)}, got {obj['wall']!r}")
    if "offset" in obj:
        _finite(obj["offset"], f"{path}.offset")
    return _MapPassage(
        id=_int(_key(obj, "id", path), f"{path}.id"),
        origin=origin,
        to=to,
        x=_finite(_key(obj, "x", path), f"{path}.x"),
        y=_finite(_key(obj, "y", path), f"{path}.y"),
        width=_positive(_key(obj, "width", path), f"{path}.width"),
    )


def _parse_trajectory(value: object) -> _Trajectory:
    obj = _object(value, "trajectory")
    distance = _rows(_key(obj, "distance", "trajectory"), 1, "trajectory.distance")[:, 0]
    if (distance < 0).any():
        i = int(np.flatnonzero(distance < 0)[0])
        raise ValueError(f"trajectory.distance[{i}]: must be >= 0, got {distance[i]!r}")
    poses = {}
    for name in ("true", "odom", "corrected"):
        path = f"trajectory.{name}"
        poses[name] = _rows(_key(obj, name, "trajectory"), 3, path)
        if len(poses[name]) != len(distance):
            raise ValueError(
                f"{path}: has {len(poses[name])} samples but trajectory.distance has "
                f"{len(distance)}"
            )
    space = None
    if obj.get("space") is not None:
        raw = _array(obj["space"], "trajectory.space")
        if len(raw) != len(distance):
            raise ValueError(
                f"trajectory.space: has {len(raw)} samples but trajectory.distance has "
                f"{len(distance)}"
            )
        space = np.array(
            [-1 if v is None else _int(v, f"trajectory.space[{i}]") for i, v in enumerate(raw)],
            dtype=np.int64,
        )
    return _Trajectory(distance, poses["true"], poses["odom"], poses["corrected"], space)


def _parse_map(data: object) -> _Map:
    doc = _object(data, "$")
    fmt = _key(doc, "format", "")
    if fmt != MAP_FORMAT:
        raise ValueError(f"format: must be {MAP_FORMAT!r}, got {fmt!r}")
    rooms = tuple(
        _parse_room(r, f"rooms[{i}]") for i, r in enumerate(_array(_key(doc, "rooms", ""), "rooms"))
    )
    seen: dict[int, int] = {}
    for i, room in enumerate(rooms):
        if room.id in seen:
            raise ValueError(
                f"rooms[{i}].id: duplicate room id {room.id} (also rooms[{seen[room.id]}])"
            )
        seen[room.id] = i
    raw = _array(_key(doc, "passages", ""), "passages")
    passages = tuple(_parse_passage(p, f"passages[{i}]", set(seen)) for i, p in enumerate(raw))
    seen = {}
    for i, passage in enumerate(passages):
        if passage.id in seen:
            raise ValueError(
                f"passages[{i}].id: duplicate passage id {passage.id} (also "
                f"passages[{seen[passage.id]}])"
            )
        seen[passage.id] = i
    map_to_world = _pose(_key(doc, "map_to_world", ""), "map_to_world")
    if "options" in doc:
        _object(doc["options"], "options")
    trajectory = None
    odom_to_world = None
    if doc.get("trajectory") is not None:
        trajectory = _parse_trajectory(doc["trajectory"])
        odom_to_world = _pose(_key(doc, "odom_to_world", ""), "odom_to_world")
    elif doc.get("odom_to_world") is not None:
        odom_to_world = _pose(doc["odom_to_world"], "odom_to_world")
    return _Map(rooms, passages, map_to_world, odom_to_world, trajectory)


# --------------------------------------------------------------------------------------------
# Results


def _json_float(value: float | None) -> float | None:
    if value is None:
        return None
    out = float(value)
    return out if math.isfinite(out) else None


def _json_floats(values: FloatArray) -> list[float | None]:
    return [_json_float(v) for v in values.tolist()]


def _mean(values: Sequence[float]) -> float | None:
    return float(np.mean(values)) if len(values) else None


def _median(values: Sequence[float]) -> float | None:
    return float(np.median(values)) if len(values) else None


def _ratio(num: int, den: int) -> float | None:
    return num / den if den > 0 else None


@dataclass(frozen=True)
class RoomMatch:
    """A map room matched to a true room.

    Attributes
    ----------
    map_id : int
        The map room's id.
    truth_id : str
        The true room's id.
    iou : float
        Intersection over union, in [``iou_threshold``, 1].
    centre_error : float, m
        Distance from the rectangle's centre to the true room's area centroid.
    width_error, height_error : float, m
        |Δ| of the map rectangle's width and height against the true room's sides paired with
        them (see the module notes).
    theta_error_deg : float or None, deg
        Angle between the two rectangles modulo 90°, in [0, 45]; ``None`` when the true room is
        not a rectangle.
    """

    map_id: int
    truth_id: str
    iou: float
    centre_error: float
    width_error: float
    height_error: float
    theta_error_deg: float | None

    @property
    def size_error(self) -> float:
        """Mean of ``width_error`` and ``height_error`` [m]."""
        return 0.5 * (self.width_error + self.height_error)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready fields (``size_error`` included)."""
        return {
            "map_id": self.map_id,
            "truth_id": self.truth_id,
            "iou": self.iou,
            "centre_error": self.centre_error,
            "width_error": self.width_error,
            "height_error": self.height_error,
            "size_error": self.size_error,
            "theta_error_deg": _json_float(self.theta_error_deg),
        }


@dataclass(frozen=True)
class DoorMatch:
    """A map passage matched to a true door.

    Attributes
    ----------
    passage_id : int
        The passage's id.
    door_id : str
        The true door's id.
    position_error : float, m
        Distance between the passage's world position and the door's centre.
    width_error : float, m
        |Δwidth| of the passage against the door.
    """

    passage_id: int
    door_id: str
    position_error: float
    width_error: float

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready fields."""
        return {
            "passage_id": self.passage_id,
            "door_id": self.door_id,
            "position_error": self.position_error,
            "width_error": self.width_error,
        }


@dataclass(frozen=True, eq=False)
class DistanceBins:
    """Mean pose errors binned by distance travelled.

    Attributes
    ----------
    bin_m : float, m
        Bin length; bin k covers [k·bin_m, (k+1)·bin_m).
    start : (B,) float, m
        Where each bin starts (B covers the whole trajectory; B = 0 for no samples).
    count : (B,) int
        Samples in each bin.
    mean_odom, mean_corrected : (B,) float, m
        Mean position error of the odometry and the corrected pose in each bin; NaN in an
        empty bin (``None`` in :meth:`to_dict`).
    """

    bin_m: float
    start: FloatArray
    count: IntArray
    mean_odom: FloatArray
    mean_corrected: FloatArray

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready lists, ``None`` for the means of empty bins."""
        return {
            "bin_m": self.bin_m,
            "start": self.start.tolist(),
            "count": self.count.tolist(),
            "mean_odom": _json_floats(self.mean_odom),
            "mean_corrected": _json_floats(self.mean_corrected),
        }


def _apply_frame(frame: Pose2, poses: FloatArray) -> FloatArray:
    """(N, 3) poses [x, y, θ] given in ``frame``'s child frame, expressed in its parent."""
    c, s = math.cos(frame.theta), math.sin(frame.theta)
    out = np.empty_like(poses)
    out[:, 0] = frame.x + c * poses[:, 0] - s * poses[:, 1]
    out[:, 1] = frame.y + s * poses[:, 0] + c * poses[:, 1]
    out[:, 2] = wrap_angle(frame.theta + poses[:, 2])
    return out


@dataclass(frozen=True, eq=False)
class PoseScore:
    """The robot's pose errors along its trajectory (world frame).

    Attributes
    ----------
    distance : (N,) float, m
        Distance travelled at each sample.
    error_odom, error_corrected : (N,) float, m
        Position error of the odometry pose and of the corrected pose.
    heading_error_odom, heading_error_corrected : (N,) float, rad
        Absolute heading errors, in [0, π].
    """

    distance: FloatArray
    error_odom: FloatArray
    error_corrected: FloatArray
    heading_error_odom: FloatArray
    heading_error_corrected: FloatArray

    @classmethod
    def from_arrays(
        cls,
        distance: npt.ArrayLike,
        true: npt.ArrayLike,
        odom: npt.ArrayLike,
        corrected: npt.ArrayLike,
        *,
        odom_to_world: Pose2,
        map_to_world: Pose2,
    ) -> PoseScore:
        """Errors of odometry and corrected poses against the true ones.

        Parameters
        ----------
        distance : (N,) float, m
            Distance travelled at each sample, ≥ 0.
        true : (N, 3) float, [m, m, rad]
            True poses in the world frame.
        odom : (N, 3) float, [m, m, rad]
            Odometry poses in the odom frame.
        corrected : (N, 3) float, [m, m, rad]
            The mapper's poses in the map frame.
        odom_to_world, map_to_world : Pose2
            The odom and map frames in the world.

        Returns
        -------
        PoseScore

        Raises
        ------
        ValueError
            Arrays of the wrong shape or length, or non-finite values.
        """
        d = np.asarray(distance, dtype=np.float64).reshape(-1)
        arrays = {}
        for name, value in (("true", true), ("odom", odom), ("corrected", corrected)):
            a = np.asarray(value, dtype=np.float64)
            if a.ndim != 2 or a.shape != (len(d), 3):
                raise ValueError(f"{name} must be ({len(d)}, 3), got shape {a.shape}")
            arrays[name] = a
        if not all(np.isfinite(a).all() for a in (d, *arrays.values())):
            raise ValueError("trajectory values must be finite")
        if not (isinstance(odom_to_world, Pose2) and isinstance(map_to_world, Pose2)):
            raise ValueError("odom_to_world and map_to_world must be Pose2")
        truth = arrays["true"]
        odom_w = _apply_frame(odom_to_world, arrays["odom"])
        corr_w = _apply_frame(map_to_world, arrays["corrected"])

        def errors(est: FloatArray) -> tuple[FloatArray, FloatArray]:
            pos = np.hypot(est[:, 0] - truth[:, 0], est[:, 1] - truth[:, 1])
            head = np.abs(wrap_angle(est[:, 2] - truth[:, 2]))
            return _readonly(pos), _readonly(head)

        e_odom, h_odom = errors(odom_w)
        e_corr, h_corr = errors(corr_w)
        return cls(_readonly(d.copy()), e_odom, e_corr, h_odom, h_corr)

    @property
    def final_pose_error_odom(self) -> float | None:
        """Position error of odometry at the last sample [m]."""
        return float(self.error_odom[-1]) if len(self.distance) else None

    @property
    def final_pose_error_corrected(self) -> float | None:
        """Position error of the corrected pose at the last sample [m]."""
        return float(self.error_corrected[-1]) if len(self.distance) else None

    @property
    def max_pose_error_odom(self) -> float | None:
        """Largest position error of odometry [m]."""
        return float(self.error_odom.max()) if len(self.distance) else None

    @property
    def max_pose_error_corrected(self) -> float | None:
        """Largest position error of the corrected pose [m]."""
        return float(self.error_corrected.max()) if len(self.distance) else None

    @property
    def mean_pose_error_odom(self) -> float | None:
        """Mean position error of odometry over the samples [m]."""
        return float(self.error_odom.mean()) if len(self.distance) else None

    @property
    def mean_pose_error_corrected(self) -> float | None:
        """Mean position error of the corrected pose over the samples [m]."""
        return float(self.error_corrected.mean()) if len(self.distance) else None

    def error_vs_distance(self, bin_m: float = 5.0) -> DistanceBins:
        """Mean position errors in bins of distance travelled.

        Parameters
        ----------
        bin_m : float, m
            Bin length, > 0.

        Returns
        -------
        DistanceBins
            Bins from 0 to past the last sample's distance.

        Raises
        ------
        ValueError
            A bin length that is not positive and finite.
        """
        step = _positive(bin_m, "bin_m")
        index = np.floor(self.distance / step).astype(np.int64)
        n_bins = int(index.max()) + 1 if len(index) else 0
        count = np.bincount(index, minlength=n_bins).astype(np.int64)

        def means(values: FloatArray) -> FloatArray:
            total = np.bincount(index, weights=values, minlength=n_bins)
            out = np.full(n_bins, np.nan)
            np.divide(total, count, out=out, where=count > 0)
            return out

        start = np.arange(n_bins, dtype=np.float64) * step
        return DistanceBins(step, start, count, means(self.error_odom), means(self.error_corrected))

    def summary(self) -> dict[str, float | None]:
        """The final, largest and mean position errors of both poses [m]."""
        return {
            "final_pose_error_odom": self.final_pose_error_odom,
            "final_pose_error_corrected": self.final_pose_error_corrected,
            "max_pose_error_odom": self.max_pose_error_odom,
            "max_pose_error_corrected": self.max_pose_error_corrected,
            "mean_pose_error_odom": self.mean_pose_error_odom,
            "mean_pose_error_corrected": self.mean_pose_error_corrected,
        }

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready per-sample arrays and the summary."""
        return {
            "distance": self.distance.tolist(),
            "error_odom": self.error_odom.tolist(),
            "error_corrected": self.error_corrected.tolist(),
            "heading_error_odom": self.heading_error_odom.tolist(),
            "heading_error_corrected": self.heading_error_corrected.tolist(),
            **self.summary(),
        }


_POSE_SUMMARY = (
    "final_pose_error_odom",
    "final_pose_error_corrected",
    "max_pose_error_odom",
    "max_pose_error_corrected",
    "mean_pose_error_odom",
    "mean_pose_error_corrected",
)


@dataclass(frozen=True, eq=False)
class MapScore:
    """A map scored against the truth (see the module notes for every rule).

    Attributes
    ----------
    iou_threshold : float
        Smallest IoU for a room match.
    door_tolerance : float, m
        Largest distance for a door match.
    n_map_rooms, n_truth_rooms : int
        Rooms in the map and in the (kept) truth.
    room_precision, room_recall : float or None
        Matched / scored map rooms (ignored ones left out), matched / true rooms.
    matched : tuple of RoomMatch
        The one-to-one room matches, by map id.
    unmatched_map_rooms : tuple of int
        Map rooms matched to nothing (false positives), ignored ones excluded.
    unmatched_truth_rooms : tuple of str
        True rooms no map room matched (misses).
    ignored_map_rooms : tuple of int
        Map rooms matching only an ignored true room.
    piece_map_rooms : tuple of int
        Map rooms matched to nothing, lying for at least :data:`PIECE_SHARE` of their area
        inside ignored true rooms (and not in ``ignored_map_rooms``).
    strict_room_precision : float or None
        Matched / map rooms less ``ignored_map_rooms`` only: the pieces count as false
        positives.
    mean_centre_error, median_centre_error : float or None, m
    mean_size_error, median_size_error : float or None, m
        Over the matches, of :attr:`RoomMatch.size_error`.
    mean_theta_error_deg, median_theta_error_deg : float or None, deg
        Over the matches with a rectangular true room.
    traced : tuple of (int, str, float)
        (map id, true room, centre error [m]) of every map room traced to a kept true room
        through the trajectory's ``space`` (empty without it).
    mean_traced_centre_error, median_traced_centre_error : float or None, m
        Over :attr:`traced`.
    entered : tuple of str
        The true rooms a true trajectory sample lies in (empty without a trajectory).
    coverage : float or None
        Entered / true rooms; ``None`` without a trajectory or without true rooms.
    entered_recall : float or None
        Matched entered rooms / entered rooms; ``None`` when none was entered.
    n_passages, n_truth_doors : int
        Passages in the map (explored or not) and doors in the truth.
    door_precision, door_recall : float or None
    door_matches : tuple of DoorMatch
    unmatched_passages : tuple of int
        Passages matched to no door, ignored ones excluded.
    unmatched_doors : tuple of str
        True doors no passage matched.
    ignored_passages : tuple of int
        Passages at an ignored door only.
    mean_door_error, mean_door_width_error : float or None, m
    n_edges : int
        Passages with a destination (``to`` not null).
    edge_precision, edge_recall : float or None
    correct_edges : tuple of (int, str)
        (passage id, door id) of each correct edge.
    duplicate_edges : int
        Edges joining a pair of map rooms an earlier edge already joins.
    pose : PoseScore or None
        Pose errors; ``None`` without a trajectory.
    """

    iou_threshold: float
    door_tolerance: float
    n_map_rooms: int
    n_truth_rooms: int
    room_precision: float | None
    room_recall: float | None
    matched: tuple[RoomMatch, ...]
    unmatched_map_rooms: tuple[int, ...]
    unmatched_truth_rooms: tuple[str, ...]
    ignored_map_rooms: tuple[int, ...]
    piece_map_rooms: tuple[int, ...]
    strict_room_precision: float | None
    mean_centre_error: float | None
    median_centre_error: float | None
    mean_size_error: float | None
    median_size_error: float | None
    mean_theta_error_deg: float | None
    median_theta_error_deg: float | None
    traced: tuple[tuple[int, str, float], ...]
    mean_traced_centre_error: float | None
    median_traced_centre_error: float | None
    entered: tuple[str, ...]
    coverage: float | None
    entered_recall: float | None
    n_passages: int
    n_truth_doors: int
    door_precision: float | None
    door_recall: float | None
    door_matches: tuple[DoorMatch, ...]
    unmatched_passages: tuple[int, ...]
    unmatched_doors: tuple[str, ...]
    ignored_passages: tuple[int, ...]
    mean_door_error: float | None
    mean_door_width_error: float | None
    n_edges: int
    edge_precision: float | None
    edge_recall: float | None
    correct_edges: tuple[tuple[int, str], ...]
    duplicate_edges: int
    pose: PoseScore | None

    @property
    def final_pose_error_odom(self) -> float | None:
        """Odometry's position error at the end [m]; ``None`` without a trajectory."""
        return None if self.pose is None else self.pose.final_pose_error_odom

    @property
    def final_pose_error_corrected(self) -> float | None:
        """The corrected pose's position error at the end [m]; ``None`` without a trajectory."""
        return None if self.pose is None else self.pose.final_pose_error_corrected

    @property
    def max_pose_error_odom(self) -> float | None:
        """Odometry's largest position error [m]; ``None`` without a trajectory."""
        return None if self.pose is None else self.pose.max_pose_error_odom

    @property
    def max_pose_error_corrected(self) -> float | None:
        """The corrected pose's largest position error [m]; ``None`` without a trajectory."""
        return None if self.pose is None else self.pose.max_pose_error_corrected

    @property
    def mean_pose_error_odom(self) -> float | None:
        """Odometry's mean position error [m]; ``None`` without a trajectory."""
        return None if self.pose is None else self.pose.mean_pose_error_odom

    @property
    def mean_pose_error_corrected(self) -> float | None:
        """The corrected pose's mean position error [m]; ``None`` without a trajectory."""
        return None if self.pose is None else self.pose.mean_pose_error_corrected

    def error_vs_distance(self, bin_m: float = 5.0) -> DistanceBins | None:
        """:meth:`PoseScore.error_vs_distance`, or ``None`` without a trajectory."""
        return None if self.pose is None else self.pose.error_vs_distance(bin_m)

    def to_dict(self) -> dict[str, Any]:
        """Every field as plain JSON (no NaN or Infinity), the pose summary flattened in.

        ``pose`` holds the per-sample arrays (or ``None``).
        """
        out: dict[str, Any] = {}
        for name in self.__dataclass_fields__:
            value = getattr(self, name)
            if name == "pose":
                out[name] = None if value is None else value.to_dict()
            elif name in ("matched", "door_matches"):
                out[name] = [m.to_dict() for m in value]
            elif name in ("correct_edges", "traced"):
                out[name] = [list(row) for row in value]
            elif isinstance(value, tuple):
                out[name] = list(value)
            elif isinstance(value, float):
                out[name] = _json_float(value)
            else:
                out[name] = value
        for name in _POSE_SUMMARY:
            out[name] = _json_float(getattr(self, name))
        return out


# --------------------------------------------------------------------------------------------
# Scoring


def _sides_against(truth: Truth, index: int, theta: float) -> tuple[float, float, float | None]:
    """The true room's (width, height) paired with a map rectangle at ``theta``, and the
    angle between them [deg] (``None`` when the room is not a rectangle)."""
    rect = truth._rectangles[index]
    if rect is not None:
        _, _, width, height, rect_theta = rect
        diff = wrap_angle(theta - rect_theta)
        quarter = round(diff / (math.pi / 2))
        residual = diff - quarter * (math.pi / 2)
        if quarter % 2:
            width, height = height, width
        return width, height, abs(math.degrees(residual))
    poly = truth.room_polygons[index]
    c, s = math.cos(theta), math.sin(theta)
    u = poly[:, 0] * c + poly[:, 1] * s
    v = -poly[:, 0] * s + poly[:, 1] * c
    return float(np.ptp(u)), float(np.ptp(v)), None


def _traced(doc: _Map, truth: Truth, poses: Sequence[Pose2]) -> tuple[tuple[int, str, float], ...]:
    """Each map room (world ``poses``) against the true room the robot stood in for most of
    its trajectory samples in that space: (map id, true room, centre error [m])."""
    traj = doc.trajectory
    if traj is None or traj.space is None or not len(traj.space):
        return ()
    xy = traj.true[:, :2]
    room = np.full(len(xy), -1, dtype=np.int64)
    for j, poly in enumerate(truth.room_polygons):
        lo, hi = truth._boxes[j, :2], truth._boxes[j, 2:]
        near = np.flatnonzero(((xy >= lo) & (xy <= hi)).all(axis=1) & (room < 0))
        if len(near):
            room[near[points_in_polygon(xy[near], poly)]] = j
    out = []
    for room_doc, pose in zip(doc.rooms, poses, strict=True):
        seen = room[(traj.space == room_doc.id) & (room >= 0)]
        if not len(seen):
            continue
        j = int(np.bincount(seen).argmax())
        centre = truth._centroids[j]
        error = math.hypot(pose.x - centre[0], pose.y - centre[1])
        out.append((room_doc.id, truth.room_ids[j], error))
    return tuple(out)


def _entered(doc: _Map, truth: Truth) -> tuple[str, ...] | None:
    """The true rooms a true trajectory sample lies in; ``None`` without a trajectory."""
    traj = doc.trajectory
    if traj is None or not len(traj.distance):
        return None
    xy = traj.true[:, :2]
    out = []
    for j, poly in enumerate(truth.room_polygons):
        lo, hi = truth._boxes[j, :2], truth._boxes[j, 2:]
        near = ((xy >= lo) & (xy <= hi)).all(axis=1)
        if near.any() and points_in_polygon(xy[near], poly).any():
            out.append(truth.room_ids[j])
    return tuple(out)


def _share_inside(rect: FloatArray, polygons: Sequence[FloatArray]) -> float:
    """The share of a (convex) map rectangle's area inside ``polygons`` (disjoint rooms)."""
    area = abs(_signed_area(rect))
    if area <= 0 or not polygons:
        return 0.0
    lo, hi = rect.min(axis=0), rect.max(axis=0)
    inside = 0.0
    for poly in polygons:
        if (poly.max(axis=0) < lo).any() or (poly.min(axis=0) > hi).any():
            continue
        part = _clip(poly, rect)
        inside += abs(_signed_area(part)) if len(part) >= 3 else 0.0
    return inside / area


def _iou_matrix(
    polygons: Sequence[FloatArray], rects: Sequence[FloatArray], boxes: FloatArray
) -> FloatArray:
    """(M, T) IoU of each map rectangle with each polygon (bounding boxes prefilter)."""
    out = np.zeros((len(rects), len(polygons)))
    if not len(rects) or not len(polygons):
        return out
    areas = [abs(_signed_area(p)) for p in polygons]
    for i, rect in enumerate(rects):
        lo, hi = rect.min(axis=0), rect.max(axis=0)
        near = (
            (boxes[:, 0] < hi[0])
            & (boxes[:, 2] > lo[0])
            & (boxes[:, 1] < hi[1])
            & (boxes[:, 3] > lo[1])
        )
        area = abs(_signed_area(rect))
        for j in np.flatnonzero(near).tolist():
            out[i, j] = _iou(polygons[j], areas[j], rect, area)
    return out


def _bounding_boxes(polygons: Sequence[FloatArray]) -> FloatArray:
    boxes = [np.concatenate([p.min(axis=0), p.max(axis=0)]) for p in polygons]
    return np.array(boxes, dtype=np.float64).reshape(-1, 4)


def _distances(a: FloatArray, b: FloatArray) -> FloatArray:
    """(len(a), len(b)) Euclidean distances between two point sets [m]."""
    diff = a[:, None, :] - b[None, :, :]
    return np.asarray(np.hypot(diff[..., 0], diff[..., 1]), dtype=np.float64).reshape(
        len(a), len(b)
    )


def score_map(
    map: Mapping[str, Any],
    truth: Truth,
    *,
    iou_threshold: float = 0.5,
    door_tolerance: float = 0.5,
) -> MapScore:
    """Score a map against the truth.

    Parameters
    ----------
    map : dict
        The SPEC §5 map document (``"format": "roomgraph.map/1"``), optionally with
        ``trajectory`` (``distance``, ``true``, ``odom``, ``corrected``) and ``odom_to_world``.
    truth : Truth
        The world's rooms and doors.
    iou_threshold : float
        Smallest intersection over union for a room match, in (0, 1].
    door_tolerance : float, m
        Largest distance between a passage and a door centre for a match, > 0.

    Returns
    -------
    MapScore
        Rooms, doors, edges and pose errors; see the module notes for the rules and for what
        each empty case gives.

    Raises
    ------
    ValueError
        A malformed map (the message starts with the JSON path of the first problem), a
        ``truth`` that is not a :class:`Truth`, or a threshold out of range.
    """
    thr = _finite(iou_threshold, "iou_threshold")
    if not 0 < thr <= 1:
        raise ValueError(f"iou_threshold: must be in (0, 1], got {thr!r}")
    tol = _positive(door_tolerance, "door_tolerance")
    if not isinstance(truth, Truth):
        raise ValueError(f"truth must be a Truth, got {type(truth).__name__}")
    doc = _parse_map(map)
    m2w = doc.map_to_world

    # ---- rooms -------------------------------------------------------------------------------
    poses = [m2w @ Pose2(r.x, r.y, r.theta) for r in doc.rooms]
    rects = [
        rectangle_polygon(p.x, p.y, r.width, r.height, p.theta)
        for p, r in zip(poses, doc.rooms, strict=True)
    ]
    overlap = _iou_matrix(truth.room_polygons, rects, truth._boxes)
    pairs = _match(overlap, overlap >= thr)
    matches = []
    for i, j in pairs:
        room, pose = doc.rooms[i], poses[i]
        width, height, theta_err = _sides_against(truth, j, pose.theta)
        centre = truth._centroids[j]
        matches.append(
            RoomMatch(
                map_id=room.id,
                truth_id=truth.room_ids[j],
                iou=float(overlap[i, j]),
                centre_error=math.hypot(pose.x - centre[0], pose.y - centre[1]),
                width_error=abs(room.width - width),
                height_error=abs(room.height - height),
                theta_error_deg=theta_err,
            )
        )
    matched_rows = {i for i, _ in pairs}
    matched_cols = {j for _, j in pairs}
    ignored_iou = _iou_matrix(
        truth.ignored_polygons, rects, _bounding_boxes(truth.ignored_polygons)
    )
    ignored_rooms = tuple(
        doc.rooms[i].id
        for i in range(len(rects))
        if i not in matched_rows and (ignored_iou[i] >= thr).any()
    )
    pieces = tuple(
        doc.rooms[i].id
        for i in range(len(rects))
        if i not in matched_rows
        and doc.rooms[i].id not in ignored_rooms
        and _share_inside(rects[i], truth.ignored_polygons) >= PIECE_SHARE
    )
    left_out = set(ignored_rooms) | set(pieces)
    unmatched_rooms = tuple(
        doc.rooms[i].id
        for i in range(len(rects))
        if i not in matched_rows and doc.rooms[i].id not in left_out
    )
    truth_of = {doc.rooms[i].id: truth.room_ids[j] for i, j in pairs}

    # ---- doors -------------------------------------------------------------------------------
    world = np.array([m2w.apply((p.x, p.y)) for p in doc.passages]).reshape(-1, 2)
    dist = _distances(world, truth.door_points)
    near = dist <= tol
    door_pairs = _match(1.0 - dist / tol, near)
    door_matches = tuple(
        DoorMatch(
            passage_id=doc.passages[i].id,
            door_id=truth.door_ids[j],
            position_error=float(dist[i, j]),
            width_error=abs(doc.passages[i].width - float(truth.door_widths[j])),
        )
        for i, j in door_pairs
    )
    near_ignored = _distances(world, truth.ignored_door_points) <= tol
    at_ignored = [bool(row.any()) for row in near_ignored]
    hit_rows = {i for i, _ in door_pairs}
    ignored_passages = tuple(
        p.id for i, p in enumerate(doc.passages) if i not in hit_rows and at_ignored[i]
    )
    unmatched_passages = tuple(
        p.id for i, p in enumerate(doc.passages) if i not in hit_rows and not at_ignored[i]
    )
    hit_cols = {j for _, j in door_pairs}
    unmatched_doors = tuple(d for j, d in enumerate(truth.door_ids) if j not in hit_cols)

    # ---- edges -------------------------------------------------------------------------------
    edges = [i for i, p in enumerate(doc.passages) if p.to is not None]
    linked = np.zeros((len(edges), truth.n_doors), dtype=bool)
    for k, i in enumerate(edges):
        p = doc.passages[i]
        ends = {truth_of.get(p.origin), truth_of.get(p.to) if p.to is not None else None}
        if None in ends:
            continue
        for j in np.flatnonzero(near[i]).tolist():
            linked[k, j] = ends == set(truth.door_rooms[j])
    edge_dist = dist[edges].reshape(len(edges), truth.n_doors)
    edge_pairs = _match(1.0 - edge_dist / tol, linked)
    correct = tuple((doc.passages[edges[k]].id, truth.door_ids[j]) for k, j in edge_pairs)
    correct_rows = {k for k, _ in edge_pairs}
    ignored_edges = sum(1 for k, i in enumerate(edges) if k not in correct_rows and at_ignored[i])
    seen_links: set[frozenset[int]] = set()
    duplicates = 0
    for i in edges:
        p = doc.passages[i]
        assert p.to is not None
        link = frozenset((p.origin, p.to))
        duplicates += int(link in seen_links)
        seen_links.add(link)

    # ---- pose --------------------------------------------------------------------------------
    pose_score = None
    traj = doc.trajectory
    if traj is not None and len(traj.distance) and doc.odom_to_world is not None:
        pose_score = PoseScore.from_arrays(
            traj.distance,
            traj.true,
            traj.odom,
            traj.corrected,
            odom_to_world=doc.odom_to_world,
            map_to_world=m2w,
        )

    traced = _traced(doc, truth, poses)
    entered = _entered(doc, truth)
    matched_ids = {truth.room_ids[j] for j in matched_cols}
    centre = [m.centre_error for m in matches]
    size = [m.size_error for m in matches]
    theta = [m.theta_error_deg for m in matches if m.theta_error_deg is not None]
    return MapScore(
        iou_threshold=thr,
        door_tolerance=tol,
        n_map_rooms=len(doc.rooms),
        n_truth_rooms=truth.n_rooms,
        room_precision=_ratio(len(pairs), len(doc.rooms) - len(ignored_rooms) - len(pieces)),
        room_recall=_ratio(len(pairs), truth.n_rooms),
        matched=tuple(sorted(matches, key=lambda m: m.map_id)),
        unmatched_map_rooms=unmatched_rooms,
        unmatched_truth_rooms=tuple(
            r for j, r in enumerate(truth.room_ids) if j not in matched_cols
        ),
        ignored_map_rooms=ignored_rooms,
        piece_map_rooms=pieces,
        strict_room_precision=_ratio(len(pairs), len(doc.rooms) - len(ignored_rooms)),
        mean_centre_error=_mean(centre),
        median_centre_error=_median(centre),
        mean_size_error=_mean(size),
        median_size_error=_median(size),
        mean_theta_error_deg=_mean(theta),
        median_theta_error_deg=_median(theta),
        traced=traced,
        mean_traced_centre_error=_mean([t[2] for t in traced]),
        median_traced_centre_error=_median([t[2] for t in traced]),
        entered=entered or (),
        coverage=None if entered is None else _ratio(len(entered), truth.n_rooms),
        entered_recall=None
        if entered is None
        else _ratio(sum(r in matched_ids for r in entered), len(entered)),
        n_passages=len(doc.passages),
        n_truth_doors=truth.n_doors,
        door_precision=_ratio(len(door_pairs), len(doc.passages) - len(ignored_passages)),
        door_recall=_ratio(len(door_pairs), truth.n_doors),
        door_matches=tuple(sorted(door_matches, key=lambda m: m.passage_id)),
        unmatched_passages=unmatched_passages,
        unmatched_doors=unmatched_doors,
        ignored_passages=ignored_passages,
        mean_door_error=_mean([m.position_error for m in door_matches]),
        mean_door_width_error=_mean([m.width_error for m in door_matches]),
        n_edges=len(edges),
        edge_precision=_ratio(len(correct), len(edges) - ignored_edges),
        edge_recall=_ratio(len(correct), truth.n_doors),
        correct_edges=tuple(sorted(correct)),
        duplicate_edges=duplicates,
        pose=pose_score,
    )
