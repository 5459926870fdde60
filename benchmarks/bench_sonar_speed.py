"""How long one sonar firing takes: the explorer fires the ring after every step it drives.

Times :func:`core.sonar.simulate_scan` for the default six-sonar ring, the P3-DX 16-sonar
ring and the rotating sonar's 72-beam sweep, from 300 random free poses, on ``large_floor``
(the largest built-in plan) and, where ``../shared/data/ipa`` is there, on ``office_b`` (an
occupancy-map floor). The time of ``numpy.sort`` of 10^6 floats, measured in the same process,
is the calibrator: each time is also given in sorts, comparable across machines.

Run: ``.venv/bin/python benchmarks/bench_sonar_speed.py [--poses N]``.
"""

from __future__ import annotations

import argparse
import statistics
import time
from pathlib import Path

import numpy as np

from core.floorplan import builtin_plan
from core.geometry import Pose2
from core.scenario import load_scenario
from core.sonar import SonarModel, p3dx_ring, rotating_sonar, simulate_scan, six_sonar_ring
from core.world import World

IPA = Path(__file__).resolve().parents[2] / "shared" / "data" / "ipa"


def sort_time() -> float:
    values = np.random.default_rng(0).random(1_000_000)
    runs = []
    for _ in range(21):
        start = time.perf_counter()
        np.sort(values)
        runs.append(time.perf_counter() - start)
    return statistics.median(runs)


def free_poses(world: World, n: int) -> list[Pose2]:
    rng = np.random.default_rng(1)
    x0, y0, x1, y1 = world.bounds()
    poses: list[Pose2] = []
    while len(poses) < n:
        x, y = rng.uniform(x0, x1), rng.uniform(y0, y1)
        if world.free(x, y, 0.3):
            poses.append(Pose2(x, y, rng.uniform(-np.pi, np.pi)))
    return poses


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--poses", type=int, default=300, help="random free poses (300)")
    args = parser.parse_args()
    worlds = {"large_floor": World.from_plan(builtin_plan("large_floor"))}
    if (IPA / "office_b.yaml").exists():
        worlds["office_b"] = load_scenario(str(IPA / "office_b.yaml")).world
    rings = {"six-sonar ring": six_sonar_ring(), "P3-DX ring": p3dx_ring()}
    rings["72-beam sweep"] = rotating_sonar()
    model = SonarModel()
    sort_s = sort_time()
    print(f"calibrator: numpy.sort of 10^6 floats {sort_s * 1e3:.1f} ms")
    print(f"{'world':12} {'walls':>6} {'sonars':16} {'µs/firing':>10} {'sorts':>8}")
    for name, world in worlds.items():
        poses = free_poses(world, args.poses)
        for label, ring in rings.items():
            rng = np.random.default_rng(5)
            simulate_scan(world, poses[0], ring, rng, model)  # compiled code loaded
            start = time.perf_counter()
            for pose in poses:
                simulate_scan(world, pose, ring, rng, model)
            each = (time.perf_counter() - start) / len(poses)
            print(
                f"{name:12} {len(world.segments):6d} {label:16} {each * 1e6:10.0f} "
                f"{each / sort_s:8.3f}"
            )


if __name__ == "__main__":
    main()
