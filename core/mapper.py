"""The hybrid map M = ⟨A, P⟩: open spaces as rectangles, passages as the edges between them.

A space a_i = [x, y, l, h] (plus its orientation θ) is a rectangle fitted by the Hough
transform; a passage p_j = [i_orig, i_dest, t, v, d] lies on wall t of its origin space, at
coordinate v along that wall from the space's centre, with width d (Pedrosa, Medeiros &
Alsina). Walls are named in the space's own frame (u along θ, v across): ``right`` is the +u
side, ``left`` −u, ``top`` +v, ``bottom`` −v; ``offset`` is the u coordinate on top and bottom
walls, the v coordinate on left and right walls.

Everything here is in one frame, the mapper's: the explorer keeps it aligned with odometry's
start and moves its origin to the first space's centre when the map is written (SPEC §5).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, replace
from functools import cached_property
from typing import Any

import numpy as np
import numpy.typing as npt

from core.geometry import Pose2
from core.hough import RectangleFit
from core.metrics import clip_polygon, polygon_area, rectangle_polygon

WALLS = ("right", "top", "left", "bottom")


def map_number(value: float) -> float:
    """A map coordinate as written: to the micrometre (or microradian), so a frame change's
    rounding (``1.5e-16`` for the origin, ``1.9500000000000002``) does not show; no ``-0.0``."""
    return round(float(value), 6) + 0.0


#: Outward normal of each wall in the space's frame.
_NORMALS = {"right": (1.0, 0.0), "top": (0.0, 1.0), "left": (-1.0, 0.0), "bottom": (0.0, -1.0)}


@dataclass(frozen=True)
class Space:
    """An open space: a rectangle in the map frame.

    ``theta`` is in (−π/4, π/4] [rad]; ``width`` runs along it, ``height`` across [m].
    ``supported`` tells, per wall in :data:`WALLS` order, whether the fit saw that wall.
    """

    id: int
    x: float
    y: float
    theta: float
    width: float
    height: float
    votes: int = 0
    points: int = 0
    supported: tuple[bool, bool, bool, bool] = (True, True, True, True)
    wall_votes: tuple[int, int, int, int] = (0, 0, 0, 0)

    @classmethod
    def from_fit(cls, space_id: int, fit: RectangleFit) -> Space:
        """The space of a rectangle fit (made canonical)."""
        can = fit.canonical()
        left, right, bottom, top = can.side_votes
        # A wall counts as seen when it holds a fair share of the votes, not a stray echo.
        seen = max(3, round(0.1 * can.votes / 4))
        return cls(
            id=space_id,
            x=can.x,
            y=can.y,
            theta=can.theta,
            width=can.width,
            height=can.height,
            votes=can.votes,
            points=can.points,
            supported=(right >= seen, top >= seen, left >= seen, bottom >= seen),
            wall_votes=(right, top, left, bottom),
        )

    @property
    def pose(self) -> Pose2:
        """The space's frame in the map frame."""
        return Pose2(self.x, self.y, self.theta)

    def half(self, wall: str) -> float:
        """Distance from the centre to ``wall`` [m]."""
        return self.width / 2 if wall in ("left", "right") else self.height / 2

    def wall_length(self, wall: str) -> float:
        """Length of ``wall`` [m]."""
        return self.height if wall in ("left", "right") else self.width

    def normal(self, wall: str) -> npt.NDArray[np.float64]:
        """Outward unit normal of ``wall`` in the map frame."""
        c, s = math.cos(self.theta), math.sin(self.theta)
        nx, ny = _NORMALS[wall]
        return np.array([c * nx - s * ny, s * nx + c * ny])

    def tangent(self, wall: str) -> npt.NDArray[np.float64]:
        """Unit vector along ``wall`` in the map frame, the direction of growing offset."""
        c, s = math.cos(self.theta), math.sin(self.theta)
        tx, ty = (0.0, 1.0) if wall in ("left", "right") else (1.0, 0.0)
        return np.array([c * tx - s * ty, s * tx + c * ty])

    def facing(self, direction: npt.ArrayLike) -> str:
        """The wall whose outward normal is nearest ``direction`` (a map-frame vector)."""
        d = np.asarray(direction, dtype=np.float64)
        return max(WALLS, key=lambda w: float(self.normal(w) @ d))

    def wall_point(self, wall: str, offset: float, inset: float = 0.0) -> npt.NDArray[np.float64]:
        """The point at ``offset`` along ``wall``, ``inset`` metres inside the space."""
        centre = np.array([self.x, self.y])
        return np.asarray(
            centre + self.normal(wall) * (self.half(wall) - inset) + self.tangent(wall) * offset,
            dtype=np.float64,
        )

    def local(self, points: npt.ArrayLike) -> npt.NDArray[np.float64]:
        """Points in the space's own frame (u, v) [m]."""
        return self.pose.inverse().apply(np.asarray(points, dtype=np.float64))

    def contains(self, point: npt.ArrayLike, margin: float = 0.0) -> bool:
        """Whether ``point`` lies inside the rectangle shrunk by ``margin`` [m]."""
        u, v = self.local(np.asarray(point, dtype=np.float64).reshape(1, 2))[0]
        return bool(abs(u) <= self.width / 2 - margin and abs(v) <= self.height / 2 - margin)

    def along(self, wall: str, point: npt.ArrayLike) -> tuple[float, float]:
        """``point`` seen from ``wall``: (offset along it, distance inside it) [m]."""
        p = np.asarray(point, dtype=np.float64) - np.array([self.x, self.y])
        offset = float(p @ self.tangent(wall))
        inside = self.half(wall) - float(p @ self.normal(wall))
        return offset, inside

    def nearest_wall(self, point: npt.ArrayLike) -> tuple[str, float, float]:
        """The wall nearest ``point``: (wall, offset along it, distance from it) [m]."""
        u, v = self.local(np.asarray(point, dtype=np.float64).reshape(1, 2))[0]
        options = [
            ("right", v, abs(self.width / 2 - u)),
            ("left", v, abs(self.width / 2 + u)),
            ("top", u, abs(self.height / 2 - v)),
            ("bottom", u, abs(self.height / 2 + v)),
        ]
        wall, offset, dist = min(options, key=lambda o: o[2])
        return wall, float(offset), float(dist)

    def moved(self, delta: npt.ArrayLike) -> Space:
        """The same space translated by ``delta`` [m]."""
        dx, dy = (float(d) for d in np.asarray(delta, dtype=np.float64))
        return replace(self, x=self.x + dx, y=self.y + dy)

    def pushed(self, wall: str, by: float, votes: int) -> Space:
        """The space with ``wall`` moved ``by`` [m] outward, seen with ``votes`` echoes."""
        k = WALLS.index(wall)
        across = wall in ("left", "right")
        centre = np.array([self.x, self.y]) + self.normal(wall) * by / 2
        wall_votes = list(self.wall_votes)
        wall_votes[k] = votes
        supported = list(self.supported)
        supported[k] = True
        return replace(
            self,
            x=float(centre[0]),
            y=float(centre[1]),
            width=self.width + by if across else self.width,
            height=self.height if across else self.height + by,
            wall_votes=(wall_votes[0], wall_votes[1], wall_votes[2], wall_votes[3]),
            supported=(supported[0], supported[1], supported[2], supported[3]),
        )

    def in_frame(self, frame: Pose2) -> Space:
        """The same rectangle expressed through ``frame`` (new ← this), θ kept canonical.

        When the turn takes θ out of (−π/4, π/4], the sides are relabelled: width and
        height swap, and so do the walls' support flags.
        """
        pose = frame @ self.pose
        turns = round(pose.theta / (math.pi / 2))
        theta = pose.theta - turns * (math.pi / 2)
        if theta <= -math.pi / 4:
            theta += math.pi / 2
            turns -= 1
        k = turns % 4
        # The old wall that becomes each new wall, for k quarter turns (WALLS order: r t l b).
        flags = tuple(self.supported[(i - k) % 4] for i in range(4))
        votes = tuple(self.wall_votes[(i - k) % 4] for i in range(4))
        width, height = (self.width, self.height) if k % 2 == 0 else (self.height, self.width)
        return replace(
            self,
            x=pose.x,
            y=pose.y,
            theta=theta,
            width=width,
            height=height,
            supported=(flags[0], flags[1], flags[2], flags[3]),
            wall_votes=(votes[0], votes[1], votes[2], votes[3]),
        )

    def to_dict(self) -> dict[str, Any]:
        """SPEC §5 room entry."""
        return {
            "id": self.id,
            "x": map_number(self.x),
            "y": map_number(self.y),
            "width": map_number(self.width),
            "height": map_number(self.height),
            "theta": map_number(self.theta),
            "votes": self.votes,
            "points": self.points,
            "walls_seen": {w: bool(s) for w, s in zip(WALLS, self.supported, strict=True)},
        }


@dataclass(frozen=True)
class Passage:
    """A passage on wall ``wall`` of space ``origin`` (``dest`` ``None`` until explored)."""

    id: int
    origin: int
    dest: int | None
    wall: str
    offset: float
    width: float
    x: float
    y: float
    traversable: bool = True

    @property
    def xy(self) -> npt.NDArray[np.float64]:
        """The passage's centre in the map frame [m]."""
        return np.array([self.x, self.y])

    def in_frame(self, frame: Pose2, origin: Space) -> Passage:
        """The passage through ``frame``; ``origin`` is its space, already in that frame."""
        x, y = frame.apply(self.xy)
        wall, offset, _ = origin.nearest_wall((x, y))
        return replace(self, x=float(x), y=float(y), wall=wall, offset=offset)

    def to_dict(self) -> dict[str, Any]:
        """SPEC §5 passage entry."""
        return {
            "id": self.id,
            "from": self.origin,
            "to": self.dest,
            "wall": self.wall,
            "offset": map_number(self.offset),
            "width": map_number(self.width),
            "x": map_number(self.x),
            "y": map_number(self.y),
            "traversable": self.traversable,
        }


def _polygon_of(space: Space) -> npt.NDArray[np.float64]:
    """``space``'s rectangle as a counter-clockwise polygon in the map frame."""
    return rectangle_polygon(space.x, space.y, space.width, space.height, space.theta)


def place_passage(
    space: Space, passage_id: int, wall: str, offset: float, width: float, traversable: bool
) -> Passage:
    """A passage of ``space`` at ``offset`` along ``wall``, its centre on the wall line."""
    x, y = space.wall_point(wall, offset)
    return Passage(passage_id, space.id, None, wall, offset, width, float(x), float(y), traversable)


def anchor_delta(
    parent: Passage, seen: npt.ArrayLike, child: Space, wall: str, wall_gap: float
) -> npt.NDArray[np.float64]:
    """The translation that anchors ``child`` to the passage it was entered through.

    ``parent`` is the passage as its origin space placed it; ``seen`` the same passage's centre
    as the child space placed it, on the child's ``wall``. Along the wall both must agree;
    across it the child's wall lies ``wall_gap`` beyond the parent's (a wall's thickness).

    Returns
    -------
    (2,) float, m
        Add it to the child space, its passages and the robot's pose estimate.
    """
    n = child.normal(wall)  # points out of the child, i.e. back into the parent
    t = child.tangent(wall)
    target = parent.xy - n * wall_gap
    gap = target - np.asarray(seen, dtype=np.float64)
    return np.asarray(t * float(gap @ t) + n * float(gap @ n), dtype=np.float64)


@dataclass(frozen=True)
class HybridMap:
    """M = ⟨A, P⟩: spaces and passages, in the mapper's frame."""

    spaces: tuple[Space, ...] = ()
    passages: tuple[Passage, ...] = ()

    def space(self, space_id: int) -> Space:
        """The space with id ``space_id``."""
        for s in self.spaces:
            if s.id == space_id:
                return s
        raise ValueError(f"no space {space_id} in the map")

    def passage(self, passage_id: int) -> Passage:
        """The passage with id ``passage_id``."""
        for p in self.passages:
            if p.id == passage_id:
                return p
        raise ValueError(f"no passage {passage_id} in the map")

    def with_space(self, space: Space) -> HybridMap:
        """The map with ``space`` added or replaced (by id)."""
        others = tuple(s for s in self.spaces if s.id != space.id)
        return replace(self, spaces=tuple(sorted((*others, space), key=lambda s: s.id)))

    def with_passage(self, passage: Passage) -> HybridMap:
        """The map with ``passage`` added or replaced (by id)."""
        others = tuple(p for p in self.passages if p.id != passage.id)
        return replace(self, passages=tuple(sorted((*others, passage), key=lambda p: p.id)))

    def covering(self, space_id: int, share: float) -> int | None:
        """The space mapped before ``space_id`` that overlaps it most, when the spaces
        mapped before it cover at least ``share`` of its area together; else None.

        Spaces of a map are disjoint: a fit that lies mostly inside spaces already mapped
        is one of them seen again (a robot lost, or back where it was), not a new space.
        """
        space = self.space(space_id)
        area = space.width * space.height
        own = _polygon_of(space)
        overlaps: dict[int, float] = {}
        for other in self.spaces:
            if other.id < space_id:
                clipped = clip_polygon(own, _polygon_of(other))
                if len(clipped) >= 3:
                    overlaps[other.id] = polygon_area(clipped)
        if area <= 0 or not overlaps or sum(overlaps.values()) < share * area:
            return None
        return max(overlaps, key=lambda k: overlaps[k])

    def merged(self, space_id: int, into: int) -> tuple[HybridMap, tuple[int, ...]]:
        """The map with space ``space_id`` taken for space ``into``: the space gone, its
        passages on ``into``'s nearest wall where they are, and the passages that then
        join ``into`` to itself gone too. Returns the map and the ids of those passages."""
        target = self.space(into)
        kept: list[Passage] = []
        gone: list[int] = []
        for p in self.passages:
            origin = into if p.origin == space_id else p.origin
            dest = into if p.dest == space_id else p.dest
            if origin == dest:
                gone.append(p.id)
                continue
            if origin != p.origin:
                wall, offset, _ = target.nearest_wall(p.xy)
                p = replace(p, origin=origin, wall=wall, offset=offset)
            kept.append(replace(p, dest=dest))
        spaces = tuple(s for s in self.spaces if s.id != space_id)
        return HybridMap(spaces, tuple(kept)), tuple(gone)

    @cached_property
    def _rectangles(self) -> npt.NDArray[np.float64]:
        """(N, 6) x, y, cos θ, sin θ, half width, half height of every space."""
        rows = [
            (s.x, s.y, math.cos(s.theta), math.sin(s.theta), s.width / 2, s.height / 2)
            for s in self.spaces
        ]
        return np.array(rows, dtype=np.float64).reshape(-1, 6)

    def space_at(self, point: npt.ArrayLike, margin: float = 0.0) -> Space | None:
        """The first space containing ``point`` (shrunk by ``margin``), if any."""
        x, y = np.asarray(point, dtype=np.float64).reshape(2)
        r = self._rectangles
        dx, dy = x - r[:, 0], y - r[:, 1]
        u = r[:, 2] * dx + r[:, 3] * dy
        v = r[:, 2] * dy - r[:, 3] * dx
        inside = np.flatnonzero((np.abs(u) <= r[:, 4] - margin) & (np.abs(v) <= r[:, 5] - margin))
        return self.spaces[int(inside[0])] if len(inside) else None

    def passage_near(
        self, point: npt.ArrayLike, tolerance: float, exclude_origin: int | None = None
    ) -> Passage | None:
        """The nearest passage within ``tolerance`` [m] of ``point``, if any."""
        best, best_d = None, tolerance
        for p in self.passages:
            if exclude_origin is not None and p.origin == exclude_origin:
                continue
            d = float(np.hypot(*(p.xy - np.asarray(point, dtype=np.float64))))
            if d <= best_d:
                best, best_d = p, d
        return best

    def neighbours(self, space_id: int) -> list[tuple[int, Passage]]:
        """(space, passage) pairs reachable from ``space_id`` through explored passages."""
        out = []
        for p in self.passages:
            if p.dest is None or not p.traversable:
                continue
            if p.origin == space_id:
                out.append((p.dest, p))
            elif p.dest == space_id:
                out.append((p.origin, p))
        return out

    def route(self, start: int, goal: int) -> list[tuple[int, Passage]] | None:
        """The fewest-passages route from ``start`` to ``goal``: [(next space, passage), …]."""
        if start == goal:
            return []
        previous: dict[int, tuple[int, Passage]] = {}
        frontier = [start]
        seen = {start}
        while frontier:
            nxt = []
            for here in frontier:
                for there, p in self.neighbours(here):
                    if there in seen:
                        continue
                    seen.add(there)
                    previous[there] = (here, p)
                    nxt.append(there)
            frontier = nxt
            if goal in seen:
                break
        if goal not in previous:
            return None
        path: list[tuple[int, Passage]] = []
        node = goal
        while node != start:
            here, p = previous[node]
            path.append((node, p))
            node = here
        return path[::-1]

    def in_frame(self, frame: Pose2) -> HybridMap:
        """The whole map expressed through ``frame`` (new ← this)."""
        spaces = {s.id: s.in_frame(frame) for s in self.spaces}
        passages = tuple(p.in_frame(frame, spaces[p.origin]) for p in self.passages)
        return HybridMap(tuple(spaces[s.id] for s in self.spaces), passages)

    def to_dict(self) -> dict[str, Any]:
        """The rooms and passages of SPEC §5."""
        return {
            "rooms": [s.to_dict() for s in self.spaces],
            "passages": [p.to_dict() for p in self.passages],
        }


#: Standard deviations of what :func:`relax` holds the spaces to [m]: a wall's place across
#: it (an anchor's gap, two rooms' shared wall), a door's place along its wall, and how far
#: the relaxation may move a space from where the anchors put it.
RELAX_WALL_SIGMA = 0.05
RELAX_ALONG_SIGMA = 0.1
RELAX_PRIOR_SIGMA = 2.0
#: Two parallel walls of two spaces facing each other are one wall between them when the
#: gap between them is within this of the wall's thickness [m] …
RELAX_GAP_WINDOW = (-0.4, 0.5)
#: … and they face each other over at least this length [m].
RELAX_MIN_OVERLAP = 1.0


def _extents(
    space: Space, u: npt.NDArray[np.float64], v: npt.NDArray[np.float64]
) -> tuple[float, ...]:
    """``space``'s bounds (u_min, u_max, v_min, v_max) along the map's axes ``u`` and ``v``
    (every anchored space is parallel to them, a quarter turn apart at most)."""
    centre = np.array([space.x, space.y])
    cu, cv = float(centre @ u), float(centre @ v)
    along_u = abs(math.cos(space.theta - math.atan2(u[1], u[0]))) > 0.5
    hu, hv = (space.width / 2, space.height / 2) if along_u else (space.height / 2, space.width / 2)
    return cu - hu, cu + hu, cv - hv, cv + hv


def relax(hybrid: HybridMap, wall_gap: float) -> dict[int, npt.NDArray[np.float64]]:
    """The translations of :func:`relax_cost`, without its cost."""
    return relax_cost(hybrid, wall_gap)[0]


def relax_cost(
    hybrid: HybridMap,
    wall_gap: float,
    root_moves: Mapping[int, npt.NDArray[np.float64]] | None = None,
) -> tuple[dict[int, npt.NDArray[np.float64]], float]:
    """Translations that make an anchored map agree with itself, by weighted least squares.

    Anchoring places each space through the passage it was entered by, so each space
    carries every error of the chain of passages back to the first space: a door's place
    along a long corridor wall, read off odometry a percent or two long, moves every room
    behind it. But spaces side by side share walls: two offices along a corridor face each
    other across one wall, ``wall_gap`` thick, whatever the chains that placed them. The
    relaxation holds every explored passage where its anchor put it (across its wall to
    :data:`RELAX_WALL_SIGMA`, along it to :data:`RELAX_ALONG_SIGMA`) and every pair of
    parallel walls of two spaces that face each other over :data:`RELAX_MIN_OVERLAP` or more
    with a gap within :data:`RELAX_GAP_WINDOW` of ``wall_gap`` to that gap (to
    :data:`RELAX_WALL_SIGMA`); the first space stays where it is (the map's origin), the
    others within :data:`RELAX_PRIOR_SIGMA` of where they are.

    Parameters
    ----------
    hybrid : HybridMap
    wall_gap : float, m
        The walls' thickness.
    root_moves : mapping, optional
        Passage id → (2,) vector [m]: how far the first space's side of that passage moved
        since the space beyond it was placed (the first space's length was rescaled); the
        passage then holds the space beyond moved by as much.

    Returns
    -------
    dict
        Space id → (2,) translation [m], for every space but the first (which does not move).
    float
        The weighted sum of squared residuals at the solution: how far the map, so relaxed,
        still disagrees with itself.
    """
    spaces = list(hybrid.spaces)
    if len(spaces) < 2:
        return {}, 0.0
    index = {s.id: k for k, s in enumerate(spaces)}
    root = spaces[0]
    u = np.array([math.cos(root.theta), math.sin(root.theta)])
    v = np.array([-u[1], u[0]])
    n = len(spaces) - 1  # unknowns: a translation for every space but the root
    rows: list[npt.NDArray[np.float64]] = []
    rhs: list[float] = []
    weights: list[float] = []

    def constrain(
        a: int, b: int, direction: npt.NDArray[np.float64], value: float, sigma: float
    ) -> None:
        """(t_b − t_a) · direction = value."""
        row = np.zeros(2 * n)
        if a > 0:
            row[2 * (a - 1) : 2 * a] -= direction
        if b > 0:
            row[2 * (b - 1) : 2 * b] += direction
        rows.append(row)
        rhs.append(value)
        weights.append(1.0 / sigma**2)

    for p in hybrid.passages:
        if p.dest is None or p.dest == p.origin:
            continue
        origin = hybrid.space(p.origin)
        a, b = index[p.origin], index[p.dest]
        # The first space's side of a passage moved (its length rescaled): the other follows.
        move = np.zeros(2) if root_moves is None else root_moves.get(p.id, np.zeros(2))
        sign = 1.0 if p.origin == root.id else -1.0
        normal, tangent = origin.normal(p.wall), origin.tangent(p.wall)
        constrain(a, b, normal, sign * float(move @ normal), RELAX_WALL_SIGMA)
        constrain(a, b, tangent, sign * float(move @ tangent), RELAX_ALONG_SIGMA)
    bounds = [_extents(s, u, v) for s in spaces]
    lo_gap, hi_gap = wall_gap + RELAX_GAP_WINDOW[0], wall_gap + RELAX_GAP_WINDOW[1]
    for a in range(len(spaces)):
        for b in range(a + 1, len(spaces)):
            for axis, direction in ((0, u), (1, v)):
                lo, hi = 2 * axis, 2 * axis + 1
                across = 2 - 2 * axis  # the other axis' bounds
                overlap = min(bounds[a][across + 1], bounds[b][across + 1]) - max(
                    bounds[a][across], bounds[b][across]
                )
                if overlap < RELAX_MIN_OVERLAP:
                    continue
                beyond = bounds[b][lo] - bounds[a][hi]  # b past a along +direction
                before = bounds[a][lo] - bounds[b][hi]  # a past b
                if lo_gap < beyond < hi_gap:
                    constrain(a, b, direction, wall_gap - beyond, RELAX_WALL_SIGMA)
                elif lo_gap < before < hi_gap:
                    constrain(a, b, -direction, wall_gap - before, RELAX_WALL_SIGMA)
    for k in range(2 * n):
        row = np.zeros(2 * n)
        row[k] = 1.0
        rows.append(row)
        rhs.append(0.0)
        weights.append(1.0 / RELAX_PRIOR_SIGMA**2)
    a_mat = np.array(rows)
    w = np.array(weights)
    b_vec = np.array(rhs)
    t = np.linalg.solve(a_mat.T @ (a_mat * w[:, None]), a_mat.T @ (w * b_vec))
    cost = float(w @ (a_mat @ t - b_vec) ** 2)
    shifts = {s.id: t[2 * (k - 1) : 2 * k].copy() for k, s in enumerate(spaces) if k > 0}
    return shifts, cost
