"""Speed of the exact rectangle GHT against the paper's loops, in one process.

Run: ``.venv/bin/python benchmarks/bench_hough.py`` (or ``make bench``). Prints one table.

* A: 400 sonar points of an 8.3 × 5.7 m room at θ = 20°, cell 0.1 m, θ step 2°, widths and
  heights 1–10 m by 0.1 m. The brute force would take minutes to hours here, so it is timed on
  a sample of (θ, width) slices, each over every height, and scaled by the number of slices;
  its cost does not depend on θ.
* B: 1,000 sonar points of a 17.3 × 11.9 m room, cell 0.02 m, θ step 0.5°, sizes 1–20 m by
  0.02 m: median warm time, with numpy.sort of 10^6 floats as a calibrator, and peak memory of a
  fresh process running it.
* Adversarial: 400 uniform-noise points over 8 × 8 m with grid A.
* Compile: first call in a fresh process with an empty numba cache, then with the cache.
"""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

from core.hough import HoughGrid, brute_force_rectangle, fit_rectangle, fit_rectangle_stats
from core.scans import rectangle_scan

ROOT = Path(__file__).resolve().parents[1]


def median_time(fn: Callable[[], object], repeat: int) -> float:
    times = []
    for _ in range(repeat):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return float(np.median(times))


def sample(points: int, width: float, height: float, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    pts = rectangle_scan(
        rng, width, height, math.radians(20), (1.3, -0.7), positions=12, step_deg=1.0
    )
    return pts[rng.choice(len(pts), size=points, replace=False)]


GRID_A = HoughGrid(
    cell=0.1, theta_step_deg=2, width_min=1, width_max=10, height_min=1, height_max=10
)
GRID_B = HoughGrid(
    cell=0.02, theta_step_deg=0.5, width_min=1, width_max=20, height_min=1, height_max=20
)


def brute_force_estimate(pts: np.ndarray, grid: HoughGrid, slices: int) -> tuple[float, int]:
    """Seconds the brute force would take on ``grid``, from ``slices`` (θ, width) slices."""
    widths = grid.widths()
    picks = np.linspace(0, len(widths) - 1, slices).round().astype(int)
    spent = 0.0
    for j in picks:
        size = widths[j] * grid.cell
        one = HoughGrid(
            cell=grid.cell,
            theta_step_deg=grid.theta_step_deg,
            theta_max_deg=grid.theta_step_deg,  # a single orientation
            width_min=size,
            width_max=size,
            height_min=grid.height_min,
            height_max=grid.height_max,
        )
        start = time.perf_counter()
        brute_force_rectangle(pts, one)
        spent += time.perf_counter() - start
    total_slices = grid.n_theta * len(widths)
    return spent / slices * total_slices, total_slices


_CHILD = """
import json, resource, sys, time
import numpy as np
t0 = time.perf_counter()
from core.hough import HoughGrid, fit_rectangle
from core.scans import rectangle_scan
t_import = time.perf_counter() - t0
pts = np.asarray(json.loads(sys.argv[1]))
grid = HoughGrid(cell=0.02, theta_step_deg=0.5, width_min=1, width_max=20, height_min=1,
                 height_max=20)
small = HoughGrid(cell=0.25, theta_step_deg=45, width_max=1.0, height_max=1.0)
rss0 = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
t0 = time.perf_counter()
fit_rectangle(pts[:16], small)
t_first = time.perf_counter() - t0
rss1 = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
fit_rectangle(pts, grid)
rss2 = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
print(json.dumps({"import": t_import, "first_call": t_first, "rss_before": rss0 * 1024,
                  "rss_warm": rss1 * 1024, "rss_peak": rss2 * 1024}))
"""


def child(pts: np.ndarray, cache_dir: str) -> dict[str, float]:
    env = {**os.environ, "NUMBA_CACHE_DIR": cache_dir, "NUMBA_NUM_THREADS": "1"}
    out = subprocess.run(
        [sys.executable, "-c", _CHILD, json.dumps(pts.tolist())],
        capture_output=True,
        text=True,
        check=True,
        env=env,
        cwd=ROOT,
    )
    result: dict[str, float] = json.loads(out.stdout.strip().splitlines()[-1])
    return result


def main() -> None:
    pts_a = sample(400, 8.3, 5.7, seed=1)
    pts_b = sample(1000, 17.3, 11.9, seed=2)
    noise = np.random.default_rng(3).uniform(-4, 4, size=(400, 2))
    fit_rectangle(pts_a, GRID_A)  # warm

    rows: list[tuple[str, str, str]] = []
    fit_a, stats_a = fit_rectangle_stats(pts_a, GRID_A)
    t_a = median_time(lambda: fit_rectangle(pts_a, GRID_A), 50)
    brute_a, n_slices = brute_force_estimate(pts_a, GRID_A, slices=3)
    can_a = fit_a.canonical()
    rows.append(
        (
            "A fast fit, 400 pts, 0.1 m, 2°",
            f"{t_a * 1e3:.2f} ms",
            f"{can_a.width:.1f} x {can_a.height:.1f} m at "
            f"{math.degrees(can_a.theta):.0f}°, {stats_a.outlines_scored} outlines scored",
        )
    )
    rows.append(
        (
            f"A brute force (3 of {n_slices} slices, scaled)",
            f"{brute_a:.0f} s",
            "the paper's loops, vectorised over points",
        )
    )
    rows.append(("A speed-up", f"{brute_a / t_a:,.0f}x", "target >= 10,000x"))

    fit_rectangle(pts_b, GRID_B)
    fit_b, stats_b = fit_rectangle_stats(pts_b, GRID_B)
    t_b = median_time(lambda: fit_rectangle(pts_b, GRID_B), 21)
    floats = np.random.default_rng(4).random(1_000_000)
    t_sort = median_time(lambda: np.sort(floats), 11)
    can_b = fit_b.canonical()
    rows.append(
        (
            "B fast fit, 1000 pts, 0.02 m, 0.5°",
            f"{t_b * 1e3:.1f} ms",
            f"{can_b.width:.2f} x {can_b.height:.2f} m, {stats_b.combos_opened} (θ, parity)"
            f" opened, {stats_b.outlines_scored} outlines; target <= 20 ms",
        )
    )
    rows.append(
        (
            "numpy.sort of 10^6 floats",
            f"{t_sort * 1e3:.1f} ms",
            f"calibrator: B = {t_b / t_sort:.2f} sorts",
        )
    )

    t_n = median_time(lambda: fit_rectangle(noise, GRID_A), 5)
    _, stats_n = fit_rectangle_stats(noise, GRID_A)
    rows.append(
        (
            "adversarial: 400 uniform points, grid A",
            f"{t_n * 1e3:.0f} ms",
            f"{stats_n.outlines_scored} outlines scored; target <= 500 ms",
        )
    )

    with tempfile.TemporaryDirectory() as cache:
        cold = child(pts_b, cache)
        warm = child(pts_b, cache)
    rows.append(("first call, empty numba cache", f"{cold['first_call']:.1f} s", "compile"))
    rows.append(
        (
            "first call, cache filled",
            f"{warm['first_call']:.2f} s",
            "a new process loads the cached machine code",
        )
    )
    rows.append(
        (
            "B peak memory (fresh process)",
            f"{warm['rss_peak'] / 2**20:.0f} MiB",
            f"{(warm['rss_peak'] - warm['rss_warm']) / 2**20:.1f} MiB above the warm "
            "process; target <= 500 MB",
        )
    )

    width = max(len(r[0]) for r in rows)
    print(f"{'case':<{width}}  {'result':>12}  notes")
    print("-" * (width + 60))
    for name, value, note in rows:
        print(f"{name:<{width}}  {value:>12}  {note}")


if __name__ == "__main__":
    main()
