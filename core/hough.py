"""Rectangle fitting by the Generalized Hough Transform of Pedrosa, Medeiros & Alsina.

Every room of the map is the rectangle on whose outline the most sonar points lie. The paper
finds it with a 5-D accumulator over orientation θ, width l, height h and centre (x, y): each
point votes, for every (θ, l, h), for all the centres that would put it on the outline. This
module computes exactly the maximum of that accumulator, under the discretisation fixed by
SPEC §4, without filling it.

Conventions
-----------
* Points are (N, 2) arrays in metres; angles are radians in results, degrees in the grid.
* For θ_m = m·Δθ the points are rotated into that orientation's frame in cell units,
  U = (x cos θ + y sin θ)/s and V = (−x sin θ + y cos θ)/s, and accumulator cell (a, b) is the
  square [a, a+1) × [b, b+1) of that frame.
* For a size of n cells a point at W has its sides at lo = floor(W + (n mod 2)/2) − ceil(n/2)
  and hi = lo + n; sides vote separately, so a corner cell gets two votes.
* Ties go to the smallest (m, j, k, a, b): orientation index, width index, height index, centre.

``band = w > 0`` widens each side into a box reaching w cells beyond it in every direction: a
point counts for a side when its binned cell is within w cells (Chebyshev) of a cell of that
side, still once per side. It lets noisy sonar walls, a few cells thick at fine cells, vote as
one wall. The result is then the exact argmax of that widened accumulator (the same search
runs; :func:`brute_force_rectangle` implements it too).

References
----------
.. [1] T. Pedrosa, A. Medeiros, P. Alsina, "Uma proposta de SLAM com determinação de
   informações geométricas do ambiente".
.. [2] C. H. Lampert, M. B. Blaschko, T. Hofmann, "Efficient Subwindow Search: A Branch and
   Bound Framework for Object Localization", IEEE TPAMI 31(12), 2009.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field, replace
from typing import Any

import numpy as np
import numpy.typing as npt

from core import _hough_kernel

#: Memory the fast search may use before a grid is refused [bytes].
MEMORY_BUDGET = 512 * 2**20
#: Point rotations (N · number of orientations) a fit may need before it is refused.
WORK_BUDGET = 200_000_000
#: Votes the brute force may cast before it is refused: beyond this it would run for hours.
BRUTE_FORCE_BUDGET = 2_000_000_000
#: Outlines the fast search may score before it gives up on a flat accumulator (seconds).
SCORE_BUDGET = 10_000_000
#: Fewest points a rectangle can be fitted to.
MIN_POINTS = 4

_MULTIPLE_TOL = 1e-6


class FlatAccumulatorError(ValueError):
    """No rectangle stands out in the points within :data:`SCORE_BUDGET` scored outlines."""


#: Cell sizes a grid may have [m], and the largest size or step it may search [m].
CELL_RANGE = (1e-4, 1e3)
MAX_EXTENT = 1e5


def _check_cell(cell: float) -> None:
    """A ValueError unless ``cell`` is a cell size a grid may have (:data:`CELL_RANGE`)."""
    if not (isinstance(cell, int | float) and math.isfinite(cell) and cell > 0):
        raise ValueError(f"cell must be a positive finite number, got {cell!r}")
    if not CELL_RANGE[0] <= cell <= CELL_RANGE[1]:
        raise ValueError(f"cell must be in [{CELL_RANGE[0]:g}, {CELL_RANGE[1]:g}] m, got {cell!r}")


def _cells(value: float, cell: float, name: str) -> int:
    """``value`` as a whole number of cells, or a ValueError naming the field."""
    ratio = value / cell
    n = round(ratio)
    if abs(ratio - n) > _MULTIPLE_TOL * max(1.0, abs(ratio)):
        raise ValueError(f"{name}={value!r} m is not a multiple of the cell size {cell!r} m")
    return n


@dataclass(frozen=True)
class HoughGrid:
    """The discretisation of the rectangle accumulator (SPEC §4).

    Parameters
    ----------
    cell : float
        Cell size s [m], > 0.
    theta_step_deg, theta_max_deg : float
        Orientations θ_m = m·Δθ for m = 0 … n−1 with n = round(θmax/Δθ) [deg]. θmax = 90
        covers every rectangle once (θ + 90° with the sides swapped is the same one); 180
        searches both labelings.
    width_min, width_max, width_step : float
        Widths l = L·s, L from width_min/s to width_max/s by width_step/s [m]; multiples of s.
        ``width_step`` defaults to the cell.
    height_min, height_max, height_step : float
        Heights, likewise.
    band : int
        Cells of tolerance around each side; 0 is the paper's exact outline.

    Raises
    ------
    ValueError
        A non-positive or non-finite value, a size that is not a multiple of the cell, an empty
        size range or a negative band.
    """

    cell: float = 0.05
    theta_step_deg: float = 1.0
    theta_max_deg: float = 90.0
    width_min: float = 0.5
    width_max: float = 10.0
    width_step: float | None = None
    height_min: float = 0.5
    height_max: float = 10.0
    height_step: float | None = None
    band: int = 0
    _sizes: tuple[int, ...] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        numbers = {
            "cell": self.cell,
            "theta_step_deg": self.theta_step_deg,
            "theta_max_deg": self.theta_max_deg,
            "width_min": self.width_min,
            "width_max": self.width_max,
            "height_min": self.height_min,
            "height_max": self.height_max,
        }
        if self.width_step is not None:
            numbers["width_step"] = self.width_step
        if self.height_step is not None:
            numbers["height_step"] = self.height_step
        for name, value in numbers.items():
            if isinstance(value, bool) or not isinstance(value, int | float):
                raise ValueError(f"{name} must be a number, got {value!r}")
            if not math.isfinite(value) or value <= 0:
                raise ValueError(f"{name} must be a positive finite number, got {value!r}")
            if name.startswith(("width", "height")) and value > MAX_EXTENT:
                raise ValueError(f"{name} must be at most {MAX_EXTENT:g} m, got {value!r}")
        _check_cell(self.cell)
        if isinstance(self.band, bool) or not isinstance(self.band, int) or self.band < 0:
            raise ValueError(f"band must be a whole number of cells >= 0, got {self.band!r}")
        n_theta = round(self.theta_max_deg / self.theta_step_deg)
        if n_theta < 1:
            raise ValueError(
                f"theta_max_deg={self.theta_max_deg} is less than half a step of "
                f"theta_step_deg={self.theta_step_deg}: no orientation to search"
            )
        if self.theta_max_deg > 360:
            raise ValueError(f"theta_max_deg must be at most 360, got {self.theta_max_deg}")
        s = self.cell
        sizes = []
        for axis in ("width", "height"):
            lo = _cells(getattr(self, f"{axis}_min"), s, f"{axis}_min")
            hi = _cells(getattr(self, f"{axis}_max"), s, f"{axis}_max")
            step_m = getattr(self, f"{axis}_step")
            step = 1 if step_m is None else _cells(step_m, s, f"{axis}_step")
            if lo < 1 or step < 1:
                raise ValueError(f"{axis}_min and {axis}_step must be at least one cell ({s} m)")
            if lo > hi:
                raise ValueError(
                    f"empty {axis} range: {axis}_min={getattr(self, f'{axis}_min')} m is above "
                    f"{axis}_max={getattr(self, f'{axis}_max')} m"
                )
            sizes += [lo, hi, step]
        object.__setattr__(self, "_sizes", tuple(sizes))

    @property
    def n_theta(self) -> int:
        """Number of orientations searched."""
        return round(self.theta_max_deg / self.theta_step_deg)

    @property
    def thetas(self) -> npt.NDArray[np.float64]:
        """θ_m [rad], m = 0 … n−1."""
        return np.radians(np.arange(self.n_theta, dtype=np.float64) * self.theta_step_deg)

    @property
    def width_cells(self) -> tuple[int, int, int]:
        """(L_min, L_max, L_step) in cells."""
        return self._sizes[0], self._sizes[1], self._sizes[2]

    @property
    def height_cells(self) -> tuple[int, int, int]:
        """(H_min, H_max, H_step) in cells."""
        return self._sizes[3], self._sizes[4], self._sizes[5]

    def widths(self) -> npt.NDArray[np.int64]:
        """The width list L_j in cells."""
        lo, hi, step = self.width_cells
        return np.arange(lo, hi + 1, step, dtype=np.int64)

    def heights(self) -> npt.NDArray[np.int64]:
        """The height list H_k in cells."""
        lo, hi, step = self.height_cells
        return np.arange(lo, hi + 1, step, dtype=np.int64)

    def to_dict(self) -> dict[str, Any]:
        """The grid as plain JSON-ready values (steps filled in)."""
        s = self.cell
        return {
            "cell": s,
            "theta_step_deg": self.theta_step_deg,
            "theta_max_deg": self.theta_max_deg,
            "width_min": self.width_min,
            "width_max": self.width_max,
            "width_step": self.width_cells[2] * s,
            "height_min": self.height_min,
            "height_max": self.height_max,
            "height_step": self.height_cells[2] * s,
            "band": self.band,
        }

    @classmethod
    def for_points(
        cls,
        points: npt.ArrayLike,
        cell: float = 0.05,
        theta_step_deg: float = 1.0,
        band: int = 0,
        min_size: float | None = None,
        max_size: float | None = None,
        theta_max_deg: float = 90.0,
    ) -> HoughGrid:
        """A grid whose sizes run from a few cells up to the extent of ``points``.

        Parameters
        ----------
        points : (N, 2) float, m
        cell : float
            Cell size [m].
        theta_step_deg : float
            Orientation step [deg].
        band : int
            Side tolerance in cells.
        min_size, max_size : float, optional
            Size range [m]; default from 4 cells up to the points' diameter plus a cell.
        theta_max_deg : float
            Orientation span [deg] (90: every rectangle once).
        """
        _check_cell(cell)
        pts = as_points(points, minimum=1)
        extent = float(np.max(np.ptp(pts, axis=0))) if len(pts) > 1 else 0.0
        diameter = float(np.hypot(*np.ptp(pts, axis=0))) if len(pts) > 1 else 0.0
        lo = 4 * cell if min_size is None else min_size
        hi = max(diameter, extent) + cell if max_size is None else max_size
        for name, size in (("min_size", lo), ("max_size", hi)):
            if not (math.isfinite(size) and 0 < size <= MAX_EXTENT):
                what = "the points span" if max_size is None and name == "max_size" else name
                raise ValueError(f"{what} {size:.6g} m: sizes must be in (0, {MAX_EXTENT:g}] m")
        lo_c = max(1, round(lo / cell))
        hi_c = max(lo_c, math.ceil(hi / cell))
        return cls(
            cell=cell,
            theta_step_deg=theta_step_deg,
            theta_max_deg=theta_max_deg,
            width_min=lo_c * cell,
            width_max=hi_c * cell,
            height_min=lo_c * cell,
            height_max=hi_c * cell,
            band=band,
        )


def grid_for(
    points: npt.ArrayLike,
    *,
    cell: float = 0.05,
    theta_step_deg: float = 1.0,
    theta_max_deg: float = 90.0,
    width_min: float | None = None,
    width_max: float | None = None,
    width_step: float | None = None,
    height_min: float | None = None,
    height_max: float | None = None,
    height_step: float | None = None,
    band: int = 0,
) -> HoughGrid:
    """A grid with the fields given; sizes left as None come from :meth:`HoughGrid.for_points`.

    Raises
    ------
    ValueError
        Bad points (when sizes must come from them), a grid :class:`HoughGrid` refuses, or a
        band reaching across half the largest rectangle.
    """
    limits = {
        "width_min": width_min,
        "width_max": width_max,
        "height_min": height_min,
        "height_max": height_max,
    }
    if any(v is None for v in limits.values()):
        auto = HoughGrid.for_points(
            points,
            cell=cell,
            theta_step_deg=theta_step_deg,
            band=band,
            theta_max_deg=theta_max_deg,
        )
        limits = {k: getattr(auto, k) if v is None else v for k, v in limits.items()}
    grid = HoughGrid(
        cell=cell,
        theta_step_deg=theta_step_deg,
        theta_max_deg=theta_max_deg,
        width_step=width_step,
        height_step=height_step,
        band=band,
        **{k: float(v) for k, v in limits.items() if v is not None},
    )
    largest = max(grid.width_cells[1], grid.height_cells[1])
    if 2 * grid.band >= largest:
        # Exact still, but every side's box takes in the whole room, and the search is as
        # slow as the boxes are wide.
        raise ValueError(
            f"band {grid.band} cells reaches across half the largest rectangle searched "
            f"({largest} cells of {grid.cell:g} m); a band of a few cells is enough for sonar"
        )
    return grid


@dataclass(frozen=True)
class RectangleFit:
    """The best rectangle: centre (x, y) [m], orientation θ [rad], sides [m] and votes.

    ``width`` runs along the direction θ and ``height`` across it. ``side_votes`` holds the
    votes of each side (left, right, bottom, top in the θ frame): a side with none had no
    support, as when a wall was never seen.
    """

    x: float
    y: float
    theta: float
    width: float
    height: float
    votes: int
    side_votes: tuple[int, int, int, int] = (0, 0, 0, 0)
    points: int = 0

    def canonical(self) -> RectangleFit:
        """The same rectangle with θ in (−π/4, π/4], sides (and their votes) relabelled."""
        theta = math.remainder(self.theta, math.pi / 2)  # in [-π/4, π/4]
        if theta <= -math.pi / 4:
            theta += math.pi / 2
        turns = round((theta - self.theta) / (math.pi / 2)) % 4
        left, right, bottom, top = self.side_votes
        # Turning the frame by k·90° maps the sides (−u, +u, −v, +v) as follows.
        sides = [
            (left, right, bottom, top),
            (bottom, top, right, left),
            (right, left, top, bottom),
            (top, bottom, left, right),
        ][turns]
        width, height = (self.width, self.height) if turns % 2 == 0 else (self.height, self.width)
        return replace(self, theta=theta, width=width, height=height, side_votes=sides)

    def corners(self) -> npt.NDArray[np.float64]:
        """(4, 2) corners [m], counter-clockwise from the (−w/2, −h/2) corner."""
        c, s = math.cos(self.theta), math.sin(self.theta)
        half = np.array([[-1, -1], [1, -1], [1, 1], [-1, 1]]) * [self.width / 2, self.height / 2]
        rot = np.array([[c, -s], [s, c]])
        return np.asarray(half @ rot.T + [self.x, self.y], dtype=np.float64)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready fields."""
        out = asdict(self)
        out["side_votes"] = list(self.side_votes)
        return out


def as_points(points: npt.ArrayLike, minimum: int = MIN_POINTS) -> npt.NDArray[np.float64]:
    """Validate and convert ``points`` to an (N, 2) float64 array [m].

    Raises
    ------
    ValueError
        Not an (N, 2) numeric array, fewer than ``minimum`` points, or a NaN or infinity
        (the message gives the first bad row).
    """
    try:
        pts = np.asarray(points, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"points must be an (N, 2) array of numbers: {exc}") from None
    if pts.ndim != 2 or pts.shape[1] != 2:
        if pts.size == 0 and minimum > 0:
            raise ValueError(f"need at least {minimum} points to fit a rectangle, got 0")
        raise ValueError(f"points must be an (N, 2) array, got shape {pts.shape}")
    bad = ~np.isfinite(pts).all(axis=1)
    if bad.any():
        row = int(np.flatnonzero(bad)[0])
        raise ValueError(f"points[{row}] is not finite: {pts[row].tolist()}")
    if len(pts) < minimum:
        raise ValueError(f"need at least {minimum} points to fit a rectangle, got {len(pts)}")
    return np.ascontiguousarray(pts)


def _check_budget(pts: npt.NDArray[np.float64], grid: HoughGrid, memory_budget: int) -> None:
    n_theta = grid.n_theta
    work = len(pts) * n_theta
    if work > WORK_BUDGET:
        raise ValueError(
            f"{len(pts)} points x {n_theta} orientations = {work:.3g} rotations exceeds the "
            f"budget of {WORK_BUDGET:.3g}: use fewer points or a coarser theta_step_deg"
        )
    diameter = float(np.hypot(*np.ptp(pts, axis=0)))
    extent = math.ceil(diameter / grid.cell) + 2
    l_max = grid.width_cells[1]
    h_max = grid.height_cells[1]
    lines = 2 * (extent + 2 * grid.band + 2 * max(l_max, h_max))
    need = 8 * (2 * n_theta * len(pts) + 12 * len(pts) + 4 * lines + 2 * extent)
    if need > memory_budget:
        raise ValueError(
            f"this grid needs about {need / 2**20:.0f} MiB for {len(pts)} points spanning "
            f"{diameter:.3g} m at cell {grid.cell} m, over the budget of "
            f"{memory_budget / 2**20:.0f} MiB: use a larger cell or smaller sizes"
        )


def _side_votes(
    pts: npt.NDArray[np.float64], grid: HoughGrid, m: int, size_l: int, size_h: int, a: int, b: int
) -> tuple[int, int, int, int]:
    """Votes of each side of the winning rectangle (left, right, bottom, top)."""
    theta = float(grid.thetas[m])
    c, s = math.cos(theta), math.sin(theta)
    u = (pts[:, 0] * c + pts[:, 1] * s) / grid.cell
    v = (-pts[:, 0] * s + pts[:, 1] * c) / grid.cell
    qu = np.floor(u + (size_l % 2) / 2).astype(np.int64)
    qv = np.floor(v + (size_h % 2) / 2).astype(np.int64)
    c0 = a - size_l // 2
    r0 = b - size_h // 2
    c1, r1 = c0 + size_l, r0 + size_h
    w = grid.band
    in_rows = (qv >= r0 - w) & (qv <= r1 + w)
    in_cols = (qu >= c0 - w) & (qu <= c1 + w)
    return (
        int(np.count_nonzero((np.abs(qu - c0) <= w) & in_rows)),
        int(np.count_nonzero((np.abs(qu - c1) <= w) & in_rows)),
        int(np.count_nonzero((np.abs(qv - r0) <= w) & in_cols)),
        int(np.count_nonzero((np.abs(qv - r1) <= w) & in_cols)),
    )


def _result(
    pts: npt.NDArray[np.float64],
    grid: HoughGrid,
    m: int,
    size_l: int,
    size_h: int,
    a: int,
    b: int,
    votes: int,
) -> RectangleFit:
    theta = float(grid.thetas[m])
    s = grid.cell
    cu, cv = (a + 0.5) * s, (b + 0.5) * s
    return RectangleFit(
        x=cu * math.cos(theta) - cv * math.sin(theta),
        y=cu * math.sin(theta) + cv * math.cos(theta),
        theta=theta,
        width=size_l * s,
        height=size_h * s,
        votes=int(votes),
        side_votes=_side_votes(pts, grid, m, size_l, size_h, a, b),
        points=len(pts),
    )


@dataclass(frozen=True)
class SearchStats:
    """How much of the accumulator the fast search had to look at."""

    combos_opened: int  #: (θ, parity) combinations whose projections were built
    combos_searched: int  #: of those, the ones whose pairs could still win
    outlines_scored: int  #: rectangles whose votes were counted exactly


def fit_rectangle(
    points: npt.ArrayLike, grid: HoughGrid, *, memory_budget: int = MEMORY_BUDGET
) -> RectangleFit:
    """The rectangle with the most votes in the GHT accumulator of ``grid`` (SPEC §4).

    Exact: for ``band = 0`` the result is the argmax of the paper's accumulator with the SPEC's
    tie-break, identical to :func:`brute_force_rectangle`; for ``band > 0``, of the widened
    accumulator described in the module notes.

    Parameters
    ----------
    points : (N, 2) float, m
        N ≥ 4 finite points.
    grid : HoughGrid
    memory_budget : int
        Bytes the search may use; larger searches are refused before anything is allocated.

    Returns
    -------
    RectangleFit
        ``theta`` is θ_m itself, in [0, θmax); :meth:`RectangleFit.canonical` maps it to
        (−45°, 45°].

    Raises
    ------
    ValueError
        Bad points (shape, NaN or inf, fewer than 4), a search over the memory or work budget,
        or points so unstructured that no rectangle stands out within ``SCORE_BUDGET`` scored
        outlines (a few seconds; :class:`FlatAccumulatorError`): a fit that cannot find a
        rectangle says so.

    Notes
    -----
    Branch and bound over orientations, parities and the weight-sorted column and row
    projections of the binned points, after Lampert et al. [2]_; see
    :mod:`core._hough_kernel`. Typical rooms take milliseconds; points without any structure
    make the bound loose and the search slower, but it always ends.
    """
    return fit_rectangle_stats(points, grid, memory_budget=memory_budget)[0]


def fit_rectangle_stats(
    points: npt.ArrayLike, grid: HoughGrid, *, memory_budget: int = MEMORY_BUDGET
) -> tuple[RectangleFit, SearchStats]:
    """:func:`fit_rectangle`, with the search's :class:`SearchStats` beside the fit."""
    pts = as_points(points)
    if not isinstance(grid, HoughGrid):
        raise ValueError(f"grid must be a HoughGrid, got {type(grid).__name__}")
    _check_budget(pts, grid, memory_budget)
    thetas = grid.thetas
    l_min, l_max, l_step = grid.width_cells
    h_min, h_max, h_step = grid.height_cells
    stats = np.zeros(3, dtype=np.int64)
    m, size_l, size_h, a, b, votes = (
        int(v)
        for v in _hough_kernel.search(
            np.ascontiguousarray(pts[:, 0]),
            np.ascontiguousarray(pts[:, 1]),
            np.cos(thetas),
            np.sin(thetas),
            float(grid.cell),
            l_min,
            l_max,
            l_step,
            h_min,
            h_max,
            h_step,
            int(grid.band),
            stats,
            SCORE_BUDGET,
        )
    )
    if stats[2] > SCORE_BUDGET:
        raise FlatAccumulatorError(
            f"no rectangle stands out in these {len(pts)} points: the accumulator is too flat "
            f"to search within {SCORE_BUDGET:,} scored outlines (points without structure?)"
        )
    return _result(pts, grid, m, size_l, size_h, a, b, votes), SearchStats(*(int(v) for v in stats))


def brute_force_rectangle(points: npt.ArrayLike, grid: HoughGrid) -> RectangleFit:
    """The paper's algorithm, literally: fill the accumulator for every (θ, l, h), take the max.

    Vectorised over points only. Hopeless beyond small grids; it is the oracle the fast search
    is tested against. Same parameters, result and tie-break as :func:`fit_rectangle`.

    Raises
    ------
    ValueError
        Bad points, or a grid that would cast more than ``BRUTE_FORCE_BUDGET`` votes.
    """
    pts = as_points(points)
    widths, heights = grid.widths(), grid.heights()
    w = grid.band
    outline = 2 * (heights.sum() + len(heights)) * len(widths) + 2 * (
        widths.sum() + len(widths)
    ) * len(heights)
    votes_needed = len(pts) * grid.n_theta * int(outline) * (2 * w + 1) ** 2
    if votes_needed > BRUTE_FORCE_BUDGET:
        raise ValueError(
            f"the brute force would cast {votes_needed:.3g} votes, over its budget of "
            f"{BRUTE_FORCE_BUDGET:.3g}: use fit_rectangle"
        )
    thetas = grid.thetas
    cos_t, sin_t = np.cos(thetas), np.sin(thetas)
    best: tuple[int, int, int, int, int, int] | None = None  # votes, m, L, H, a, b
    for m in range(grid.n_theta):
        u = (pts[:, 0] * cos_t[m] + pts[:, 1] * sin_t[m]) / grid.cell
        v = (-pts[:, 0] * sin_t[m] + pts[:, 1] * cos_t[m]) / grid.cell
        for size_l in widths:
            lo_u = np.floor(u + (size_l % 2) / 2).astype(np.int64) - (size_l + 1) // 2
            hi_u = lo_u + size_l
            for size_h in heights:
                lo_v = np.floor(v + (size_h % 2) / 2).astype(np.int64) - (size_h + 1) // 2
                hi_v = lo_v + size_h
                a0, b0 = int(lo_u.min()) - w, int(lo_v.min()) - w
                acc = np.zeros(
                    (int(hi_u.max()) + w - a0 + 1, int(hi_v.max()) + w - b0 + 1), dtype=np.int64
                )
                # Each side is a box of centre cells (a thin line when w = 0); each point adds
                # one vote to every cell of each of its four sides.
                sides = (
                    (lo_u - w, lo_u + w, lo_v - w, hi_v + w),
                    (hi_u - w, hi_u + w, lo_v - w, hi_v + w),
                    (lo_u - w, hi_u + w, lo_v - w, lo_v + w),
                    (lo_u - w, hi_u + w, hi_v - w, hi_v + w),
                )
                for ua, ub, va, vb in sides:
                    for du in range(int((ub - ua).max()) + 1):
                        for dv in range(int((vb - va).max()) + 1):
                            np.add.at(acc, (ua + du - a0, va + dv - b0), 1)
                flat = int(np.argmax(acc))  # first maximum: smallest a, then smallest b
                count = int(acc.flat[flat])
                if best is None or count > best[0]:
                    ia, ib = divmod(flat, acc.shape[1])
                    best = (count, m, int(size_l), int(size_h), ia + a0, ib + b0)
    assert best is not None
    count, m, size_l, size_h, a, b = best
    return _result(pts, grid, m, size_l, size_h, a, b, count)


def warm_up() -> None:
    """Compile (or load from the cache) the fast search, so no request pays for it."""
    pts = np.random.default_rng(0).uniform(-1.0, 1.0, size=(16, 2))
    for band in (0, 1):
        grid = HoughGrid(cell=0.25, theta_step_deg=45, width_max=1.0, height_max=1.0, band=band)
        fit_rectangle(pts, grid)
