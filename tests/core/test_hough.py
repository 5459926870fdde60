"""The rectangle GHT: the fast search against the paper's loops, properties, sonar, bad input."""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt
import pytest

from core.hough import (
    FlatAccumulatorError,
    HoughGrid,
    RectangleFit,
    brute_force_rectangle,
    fit_rectangle,
    fit_rectangle_stats,
)
from core.scans import rectangle_scan

Points = npt.NDArray[np.float64]


def _outline(
    rng: np.random.Generator, n: int, width: float, height: float, theta: float, centre: Points
) -> Points:
    """``n`` points spread over the four sides of a rectangle."""
    side = rng.integers(0, 4, n)
    f = rng.uniform(-0.5, 0.5, n)
    u = np.where(side == 0, -width / 2, np.where(side == 1, width / 2, f * width))
    v = np.where(side == 2, -height / 2, np.where(side == 3, height / 2, f * height))
    c, s = math.cos(theta), math.sin(theta)
    return np.stack([u * c - v * s, u * s + v * c], axis=1) + centre


def _random_case(seed: int) -> tuple[Points, HoughGrid, str]:
    """A small random problem the brute force can answer in milliseconds."""
    rng = np.random.default_rng(seed)
    kind = ["noise", "room", "noisy_room", "cm_room", "open_room", "clustered"][seed % 6]
    cell = float(rng.choice([0.1, 0.2, 0.25, 0.5]))
    n = int(rng.integers(4, 50))
    centre = rng.uniform(-1, 1, 2)
    if kind == "noise":
        pts = rng.uniform(-2, 2, size=(n, 2))
    elif kind == "clustered":  # few distinct points: flat accumulators, many ties
        pts = np.repeat(rng.uniform(-1, 1, size=(3, 2)), 3, axis=0)
    else:
        w, h = rng.uniform(0.6, 3.0, 2)
        pts = _outline(rng, n, w, h, rng.uniform(0, math.pi), centre)
        if kind == "noisy_room":
            pts += rng.normal(0, 0.05, pts.shape)
        if kind == "open_room":  # drop every point of one side
            keep = np.abs(((pts - centre) @ [1.0, 0.0]) - w / 2) > 0.6 * w
            pts = pts[keep] if keep.sum() >= 4 else pts
        if kind == "cm_room":  # data stored in centimetres: many points on cell boundaries
            pts = np.round(pts * 100) / 100
            pts[: n // 2] = np.round(pts[: n // 2] / cell) * cell
    theta_max = float(rng.choice([90.0, 180.0]))
    theta_step = float(rng.choice([5.0, 10.0, 15.0, 22.5, 30.0]))
    l_min, h_min = (int(v) for v in rng.integers(1, 4, 2))
    l_max, h_max = l_min + int(rng.integers(0, 9)), h_min + int(rng.integers(0, 9))
    grid = HoughGrid(
        cell=cell,
        theta_step_deg=theta_step,
        theta_max_deg=theta_max,
        width_min=l_min * cell,
        width_max=l_max * cell,
        width_step=cell * int(rng.integers(1, 3)),
        height_min=h_min * cell,
        height_max=h_max * cell,
        height_step=cell * int(rng.integers(1, 3)),
        band=int(rng.choice([0, 0, 0, 1, 2])),
    )
    return pts, grid, kind


def _key(fit: RectangleFit) -> tuple[float, float, float, float, float, int]:
    return (fit.x, fit.y, fit.theta, fit.width, fit.height, fit.votes)


@pytest.mark.parametrize("seed", range(240))
def test_fast_search_is_the_brute_force_argmax(seed: int) -> None:
    pts, grid, _ = _random_case(seed)
    fast = fit_rectangle(pts, grid)
    slow = brute_force_rectangle(pts, grid)
    assert _key(fast) == _key(slow)
    assert fast.side_votes == slow.side_votes


def test_random_cases_cover_both_parities_ranges_and_bands() -> None:
    seen = set()
    for seed in range(240):
        _, grid, kind = _random_case(seed)
        for size in (*grid.widths(), *grid.heights()):
            seen.add(("parity", int(size) % 2))
        seen.add(("theta_max", grid.theta_max_deg))
        seen.add(("band", grid.band))
        seen.add(("kind", kind))
    assert {("parity", 0), ("parity", 1), ("theta_max", 90.0), ("theta_max", 180.0)} <= seen
    assert {("band", 0), ("band", 1), ("band", 2)} <= seen
    assert {("kind", k) for k in ("noise", "cm_room", "open_room", "clustered")} <= seen


def test_ties_go_to_the_smallest_indices() -> None:
    # Four copies of one point: every orientation and size ties, so the smallest
    # (m, j, k, a, b) must win.
    pts = np.array([[0.05, 0.05], [0.05, 0.05], [0.05, 0.05], [0.05, 0.05]])
    grid = HoughGrid(
        cell=0.1, theta_step_deg=30, width_min=0.2, width_max=0.5, height_min=0.2, height_max=0.5
    )
    fit = fit_rectangle(pts, grid)
    slow = brute_force_rectangle(pts, grid)
    assert _key(fit) == _key(slow)
    # One point votes for every outline cell of every size; a corner cell gets two votes from
    # each copy, and the smallest width, height and orientation win the tie.
    assert fit.votes == 8
    assert (fit.theta, fit.width, fit.height) == (0.0, 0.2, 0.2)


def test_shifting_by_whole_cells_shifts_the_centre() -> None:
    rng = np.random.default_rng(3)
    cell = 0.1
    # Away from cell boundaries, so the shift cannot move a point across one by rounding.
    base = (rng.integers(-30, 30, size=(60, 2)) + rng.uniform(0.2, 0.8, size=(60, 2))) * cell
    grid = HoughGrid(cell=cell, theta_step_deg=90, width_min=0.5, width_max=3, height_max=3)
    fit = fit_rectangle(base, grid)
    shifted = fit_rectangle(base + [7 * cell, -4 * cell], grid)
    assert shifted.votes == fit.votes
    assert (shifted.width, shifted.height) == (fit.width, fit.height)
    assert shifted.x == pytest.approx(fit.x + 0.7, abs=1e-9)
    assert shifted.y == pytest.approx(fit.y - 0.4, abs=1e-9)


@pytest.mark.parametrize("m", [0, 1, 4, 7, 8])
@pytest.mark.parametrize(("size_l", "size_h"), [(20, 12), (21, 12), (20, 13), (31, 17)])
def test_perfect_outline_of_an_on_grid_rectangle(m: int, size_l: int, size_h: int) -> None:
    cell, step = 0.1, 10.0  # coarse enough that no neighbouring θ holds the whole outline
    theta = math.radians(m * step)
    c0, r0 = 5, -9  # columns and rows of the sides, in the θ frame (cells)
    # Sample each side at cell centres of its own cells, so no point lies on a boundary.
    u_left = (c0 + 0.5 * (1 - size_l % 2) + 0.25) * cell
    v_bottom = (r0 + 0.5 * (1 - size_h % 2) + 0.25) * cell
    u_right, v_top = u_left + size_l * cell, v_bottom + size_h * cell
    along_v = v_bottom + (np.arange(1, size_h) + 0.0) * cell
    along_u = u_left + (np.arange(1, size_l) + 0.0) * cell
    u = np.concatenate(
        [np.full(size_h - 1, u_left), np.full(size_h - 1, u_right), along_u, along_u]
    )
    v = np.concatenate(
        [along_v, along_v, np.full(size_l - 1, v_bottom), np.full(size_l - 1, v_top)]
    )
    c, s = math.cos(theta), math.sin(theta)
    pts = np.stack([u * c - v * s, u * s + v * c], axis=1)
    grid = HoughGrid(
        cell=cell, theta_step_deg=step, width_min=1.0, width_max=4.0, height_min=1.0, height_max=4.0
    )
    fit = fit_rectangle(pts, grid)
    assert fit.votes == len(pts)
    assert fit.theta == pytest.approx(theta, abs=1e-12)
    assert (round(fit.width / cell), round(fit.height / cell)) == (size_l, size_h)
    cu, cv = (u_left + u_right) / 2, (v_bottom + v_top) / 2
    assert fit.x == pytest.approx(cu * c - cv * s, abs=0.5 * cell * math.sqrt(2))
    assert fit.y == pytest.approx(cu * s + cv * c, abs=0.5 * cell * math.sqrt(2))
    assert min(fit.side_votes) == min(size_l, size_h) - 1


@pytest.mark.parametrize("band", [0, 1])
def test_sonar_rooms_are_found(band: int) -> None:
    """30 random rooms (2.5-9 m, any θ) under a 30° beam, 1 % noise, multipath and clutter.

    Oblique echoes sit inside the walls (up to 1 - cos 15° of the range), so sizes come out a
    little small; the tolerances below are the measured spread with some margin.
    """
    errors = []
    for seed in range(30):
        rng = np.random.default_rng(100 + seed)
        width, height = rng.uniform(2.5, 9.0, 2)
        theta = rng.uniform(-math.pi / 4, math.pi / 4)
        centre = rng.uniform(-5, 5, 2)
        pts = rectangle_scan(rng, width, height, theta, centre)
        grid = HoughGrid.for_points(pts, cell=0.05, theta_step_deg=1.0, band=band)
        fit = fit_rectangle(pts, grid).canonical()
        size = (fit.width, fit.height)
        if abs(math.remainder(fit.theta - theta, math.pi)) > math.pi / 4:
            size = size[::-1]
        errors.append(
            (
                math.hypot(fit.x - centre[0], fit.y - centre[1]),
                max(abs(size[0] - width), abs(size[1] - height)),
                abs(math.degrees(math.remainder(fit.theta - theta, math.pi / 2))),
            )
        )
    centre_err, size_err, theta_err = np.asarray(errors).T
    assert np.median(centre_err) < 0.04 and centre_err.max() < 0.10
    assert np.median(size_err) < 0.12 and size_err.max() < 0.25
    assert np.median(theta_err) < 0.7 and theta_err.max() < 2.0


def test_benchmark_sized_search_scores_few_outlines() -> None:
    # The 17.3 x 11.9 m room at 2 cm and 0.5°: exact over ~10^14 accumulator cells, yet the
    # bound leaves only a handful of orientations and outlines to score.
    rng = np.random.default_rng(5)
    pts = _outline(rng, 1000, 17.3, 11.9, math.radians(20), np.array([1.3, -0.7]))
    pts += rng.normal(0, 0.03, pts.shape)
    grid = HoughGrid(
        cell=0.02, theta_step_deg=0.5, width_min=1, width_max=20, height_min=1, height_max=20
    )
    fit, stats = fit_rectangle_stats(pts, grid)
    fit = fit.canonical()
    assert fit.width == pytest.approx(17.3, abs=0.06) and fit.height == pytest.approx(
        11.9, abs=0.06
    )
    assert abs(fit.theta - math.radians(20)) <= math.radians(0.5)
    assert stats.combos_opened < 60 and stats.outlines_scored < 100_000


def test_uniform_noise_finishes() -> None:
    rng = np.random.default_rng(9)
    pts = rng.uniform(-4, 4, size=(400, 2))
    grid = HoughGrid(
        cell=0.1, theta_step_deg=2, width_min=1, width_max=10, height_min=1, height_max=10
    )
    fit, stats = fit_rectangle_stats(pts, grid)
    assert fit.votes > 0
    assert stats.combos_opened <= grid.n_theta * 4


def test_canonical_keeps_the_rectangle() -> None:
    fit = RectangleFit(
        x=1, y=2, theta=math.radians(80), width=3, height=5, votes=9, side_votes=(1, 2, 3, 4)
    )
    can = fit.canonical()
    assert -math.pi / 4 < can.theta <= math.pi / 4
    assert (can.width, can.height) == (5, 3)
    assert can.side_votes == (4, 3, 1, 2)  # the +v side (top) becomes the −u′ side (left)
    corners = {tuple(np.round(p, 9)) for p in fit.corners()}
    assert corners == {tuple(np.round(p, 9)) for p in can.corners()}


def test_for_points_covers_the_extent() -> None:
    pts = _outline(np.random.default_rng(0), 200, 6.0, 4.0, 0.3, np.zeros(2))
    # θ = 0.3 rad lies between grid orientations: a one-cell band absorbs the 2 cm lean.
    grid = HoughGrid.for_points(pts, cell=0.05, band=1)
    assert grid.width_max >= 6.0 and grid.height_max >= 6.0
    assert grid.width_min == pytest.approx(0.2)
    fit = fit_rectangle(pts, grid).canonical()
    assert fit.width == pytest.approx(6.0, abs=0.1) and fit.height == pytest.approx(4.0, abs=0.1)


GOOD = {"cell": 0.1, "width_min": 0.5, "width_max": 2.0, "height_min": 0.5, "height_max": 2.0}


@pytest.mark.parametrize(
    ("changes", "message"),
    [
        ({"cell": 0.0}, "cell must be a positive"),
        ({"cell": math.nan}, "cell must be a positive"),
        ({"theta_step_deg": -1.0}, "theta_step_deg must be a positive"),
        ({"theta_max_deg": 0.4, "theta_step_deg": 1.0}, "no orientation"),
        ({"width_min": 0.55}, "width_min=0.55 m is not a multiple"),
        ({"height_max": 1.234}, "height_max=1.234 m is not a multiple"),
        ({"width_step": 0.15}, "width_step=0.15 m is not a multiple"),
        ({"width_min": 3.0}, "empty width range"),
        ({"band": -1}, "band must be"),
        ({"band": 1.5}, "band must be"),
        ({"cell": "big"}, "cell must be a number"),
    ],
)
def test_bad_grids_are_refused(changes: dict[str, object], message: str) -> None:
    with pytest.raises(ValueError, match=message):
        HoughGrid(**{**GOOD, **changes})  # type: ignore[arg-type]


@pytest.mark.parametrize(
    ("points", "message"),
    [
        ([[0, 0], [1, 0], [1, 1]], "at least 4 points"),
        ([], "at least 4 points"),
        ([[0, 0], [1, 0], [1, math.nan], [0, 1]], r"points\[2\] is not finite"),
        ([[0, 0], [1, math.inf], [1, 1], [0, 1]], r"points\[1\] is not finite"),
        ([[0, 0, 0]] * 5, "shape"),
        ([["a", "b"]] * 5, "array of numbers"),
    ],
)
def test_bad_points_are_refused(points: object, message: str) -> None:
    grid = HoughGrid(**GOOD)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match=message):
        fit_rectangle(points, grid)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match=message):
        brute_force_rectangle(points, grid)  # type: ignore[arg-type]


def test_oversized_search_is_refused_before_allocation() -> None:
    pts = np.array([[0.0, 0.0], [500.0, 0.0], [500.0, 300.0], [0.0, 300.0]])
    grid = HoughGrid(
        cell=0.0001, theta_step_deg=1, width_min=1, width_max=600, height_min=1, height_max=600
    )
    with pytest.raises(ValueError, match="MiB"):
        fit_rectangle(pts, grid)
    many = np.random.default_rng(0).uniform(0, 1, size=(100_000, 2))
    fine = HoughGrid(cell=0.1, theta_step_deg=0.01, width_min=0.2, width_max=1, height_max=1)
    with pytest.raises(ValueError, match="rotations exceeds"):
        fit_rectangle(many, fine)
    with pytest.raises(ValueError, match="brute force would cast"):
        brute_force_rectangle(pts, HoughGrid(cell=0.01, width_min=1, width_max=9, height_max=9))


def test_points_without_structure_get_a_reason_not_a_hang() -> None:
    pts = np.random.default_rng(1).uniform(-4, 4, size=(20_000, 2))
    grid = HoughGrid.for_points(pts, cell=0.1, theta_step_deg=2)
    with pytest.raises(FlatAccumulatorError, match="no rectangle stands out"):
        fit_rectangle(pts, grid)
