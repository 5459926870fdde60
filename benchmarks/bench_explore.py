"""How well, and how fast, exploration maps the built-in floors.

Run: ``.venv/bin/python benchmarks/bench_explore.py [--seeds N] [--first-seed S]``. Prints
three tables:

1. every built-in plan, anchors and pose correction on, N seeds from S (default 5 from 0;
   seeds the explorer was never tuned on, such as 10-19, tell how it generalises): room and door
   precision and recall, median room centre and size errors, final pose error, CPU time.
   ``shape`` is the median centre error once the matched rooms' mean offset is taken out:
   how far the map is from the truth in its shape, apart from where it sits as a whole (the
   first space's place against the start, and everything placed through it);
2. the paper's Figures 5 and 6 as numbers, on the Figure 3 floor (``paper_floor``), 10 seeds
   at the default odometry errors and at a half and a quarter of them:
   the map with neither anchors nor correction, anchors only (the paper's own simulation),
   and both. ``centre`` is over the rooms matched to the truth (IoU ≥ 0.5), so a poor map
   scores few, good matches; ``traced`` is over every room mapped, each against the true room
   the robot was in while mapping it; ``rooms`` is how many were mapped (of 7): a robot
   lost early maps only the rooms near its start, whose errors are small;
3. pose error against distance travelled on ``large_floor``: odometry vs corrected.
"""

from __future__ import annotations

import argparse
import itertools
import statistics
import time
from typing import Any

import numpy as np

from core.explorer import ExploreOptions, Explorer
from core.floorplan import builtin_plan, builtin_plans
from core.geometry import Pose2
from core.metrics import MapScore, Truth, score_map


def run(name: str, seed: int, **options: Any) -> tuple[dict[str, Any], Any, float, int]:
    plan = builtin_plan(name)
    explorer = Explorer.from_plan(plan, ExploreOptions(seed=seed, **options))
    start = time.process_time()
    events = explorer.run()
    cpu = time.process_time() - start
    result = explorer.map_dict()
    return result, score_map(result, Truth.from_plan(plan)), cpu, events


def shape_error(result: dict[str, Any], score: MapScore, truth: Truth) -> float | None:
    """Median centre error of the matched rooms about their mean offset [m]; ``None`` for
    fewer than two matches (one room is all offset)."""
    if len(score.matched) < 2:
        return None
    to_world = Pose2.from_dict(result["map_to_world"])
    rooms = {r["id"]: r for r in result["rooms"]}
    centroids = dict(zip(truth.room_ids, truth.room_centroids(), strict=True))
    offsets = np.array(
        [
            to_world.apply((rooms[m.map_id]["x"], rooms[m.map_id]["y"])).reshape(2)
            - centroids[m.truth_id]
            for m in score.matched
        ]
    )
    return float(np.median(np.hypot(*(offsets - offsets.mean(axis=0)).T)))


def med(values: list[float | None]) -> float:
    clean = [v for v in values if v is not None]
    return statistics.median(clean) if clean else float("nan")


def mean(values: list[float | None]) -> float:
    clean = [v for v in values if v is not None]
    return statistics.fmean(clean) if clean else float("nan")


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--seeds", type=int, default=5, help="seeds per plan (5)")
    parser.add_argument("--first-seed", type=int, default=0, help="first seed of table 1 (0)")
    args = parser.parse_args()
    seeds = range(args.first_seed, args.first_seed + args.seeds)
    run("empty_room", 0)  # compile / load the cached machine code

    print(
        f"1. Built-in plans, anchors and correction on, {args.seeds} seeds "
        f"({seeds.start}-{seeds.stop - 1})"
    )
    print(
        f"{'plan':16} {'roomP':>6} {'roomR':>6} {'doorP':>6} {'doorR':>6} {'centre':>7} "
        f"{'shape':>6} {'size':>6} {'pose':>6} {'cpu s':>6} {'events/s':>9}"
    )
    for name in sorted(builtin_plans()):
        rows = [run(name, seed) for seed in seeds]
        scores = [r[1] for r in rows]
        truth = Truth.from_plan(builtin_plan(name))
        shapes = [shape_error(r[0], r[1], truth) for r in rows]
        cpu = [r[2] for r in rows]
        events = [r[3] for r in rows]
        print(
            f"{name:16} {mean([s.room_precision for s in scores]):6.2f} "
            f"{mean([s.room_recall for s in scores]):6.2f} "
            f"{mean([s.door_precision for s in scores]):6.2f} "
            f"{mean([s.door_recall for s in scores]):6.2f} "
            f"{med([s.median_centre_error for s in scores]):7.2f} "
            f"{med(shapes):6.2f} "
            f"{med([s.median_size_error for s in scores]):6.2f} "
            f"{med([s.final_pose_error_corrected for s in scores]):6.2f} "
            f"{statistics.fmean(cpu):6.2f} {sum(events) / sum(cpu):9.0f}"
        )

    print("\n2. The paper's Figures 5 and 6 on paper_floor, 10 seeds (means), at the default")
    print("   odometry errors (noise 1) and at a half and a quarter of them")
    print(
        f"{'noise':>5} {'variant':28} {'centre m':>9} {'traced m':>9} {'roomR':>6} {'doorR':>6} "
        f"{'final pose m':>13} {'odometry m':>11} {'rooms':>6}"
    )
    for noise, (label, opts) in itertools.product(
        (1.0, 0.5, 0.25),
        (
            ("neither", {"anchors": False, "pose_correction": False}),
            ("anchors only (the paper)", {"anchors": True, "pose_correction": False}),
            ("anchors and correction", {"anchors": True, "pose_correction": True}),
        ),
    ):
        runs = [run("paper_floor", seed, odometry_noise=noise, **opts) for seed in range(10)]
        scores = [r[1] for r in runs]
        print(
            f"{noise:5.2f} {label:28} {mean([s.mean_centre_error for s in scores]):9.2f} "
            f"{mean([s.mean_traced_centre_error for s in scores]):9.2f} "
            f"{mean([s.room_recall for s in scores]):6.2f} "
            f"{mean([s.door_recall for s in scores]):6.2f} "
            f"{mean([s.final_pose_error_corrected for s in scores]):13.2f} "
            f"{mean([s.final_pose_error_odom for s in scores]):11.2f} "
            f"{mean([len(r[0]['rooms']) for r in runs]):6.1f}"
        )

    print("\n3. Pose error against distance on large_floor (seed 0, 10 m bins)")
    _, score, cpu, events = run("large_floor", 0)
    bins = score.error_vs_distance(10.0)
    if bins is not None:
        print(f"{'distance m':>10} {'odometry m':>11} {'corrected m':>12}")
        for start, odom, corr in zip(bins.start, bins.mean_odom, bins.mean_corrected, strict=True):
            if np.isfinite(odom):
                print(f"{start:10.0f} {odom:11.2f} {corr:12.2f}")
    print(f"large_floor: {events} events in {cpu:.2f} s CPU ({events / cpu:.0f} events/s)")


if __name__ == "__main__":
    main()
