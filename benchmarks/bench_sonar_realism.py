"""Does the simulated sonar look like real sonar? A wall-following run against the UCI data.

The UCI "Wall-Following Robot Navigation" data set (Freire et al., LARS 2009) holds 5,456
firings of a 24-sonar ring (15° apart, sensor 1 forward, then clockwise, ranges capped at
5 m) on a SCITOS G5 following the walls of a room clockwise. It has no poses and no map, so
only statistics can be compared: the max-range rate, the short-range (< 0.5 m) rate, the
median range, and the |jump| between consecutive readings of one sensor (median and 90th
percentile).

This script drives the simulated robot the same way — the wall on its left, 0.85 m from its
centre, going round rooms of built-in plans clockwise — with the same ring, and prints the two
side by side (``--variants`` adds the settings the defaults were tuned against).
The data is read from ``../shared/data/uci-sonar/`` (never copied into the repository).

Run: ``.venv/bin/python benchmarks/bench_sonar_realism.py [--samples N] [--seed S]``.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
import numpy.typing as npt

from core.floorplan import builtin_plan
from core.geometry import Pose2
from core.robot import OdometryModel, Robot, RobotState
from core.sonar import SonarModel, SonarSpec, simulate_scan, uniform_ring
from core.world import World

DATA = (
    Path(__file__).resolve().parents[2] / "shared" / "data" / "uci-sonar" / "sensor_readings_24.csv"
)
MAX_RANGE = 5.0
#: Distance from the robot's centre kept to the wall on its left [m]: the left sonar, 0.27 m
#: out, then reads about 0.6 m (the real left sonars read a median of 0.7 m).
WALL_DISTANCE = 0.85
#: Turn right when a wall ahead is this close to the robot's centre [m].
TURN_DISTANCE = 0.85
#: Distance driven between firings [m].
STEP = 0.02

#: (name, plan, start pose with a wall WALL_DISTANCE on the left, heading clockwise): rooms
#: of about the real one's size (its sideways sonars read a median of 2.5–3.2 m), each with a
#: door the follower may wander through.
RUNS = (
    ("paper_floor/room2", "paper_floor", Pose2(6.0, 1.1 + WALL_DISTANCE, math.pi)),
    ("office_corridor/n1", "office_corridor", Pose2(2.0, 1.1 + WALL_DISTANCE, math.pi)),
    ("cluttered/store", "cluttered", Pose2(10.6, WALL_DISTANCE, math.pi)),
)


def real_readings(path: Path = DATA) -> npt.NDArray[np.float64]:
    """(N, 24) real ranges [m], in ring order (sensor 1 forward, then clockwise)."""
    return np.genfromtxt(path, delimiter=",", skip_header=1, usecols=range(24))


def statistics(ranges: npt.NDArray[np.float64]) -> dict[str, float]:
    """The compared statistics of an (N, 24) array of ranges (no echo = max range)."""
    r = np.minimum(ranges, MAX_RANGE)
    jumps = np.abs(np.diff(r, axis=0)).ravel()
    return {
        "max-range rate": float(np.mean(r >= MAX_RANGE)),
        "short-range (< 0.5 m) rate": float(np.mean(r < 0.5)),
        "median range [m]": float(np.median(r)),
        "median |jump| [m]": float(np.median(jumps)),
        "90th pct |jump| [m]": float(np.percentile(jumps, 90)),
    }


def follow_walls(
    world: World,
    start: Pose2,
    ring: tuple[SonarSpec, ...],
    model: SonarModel,
    samples: int,
    rng: np.random.Generator,
) -> npt.NDArray[np.float64]:
    """Follow the wall on the left for ``samples`` firings; (samples, K) ranges, inf = none."""
    robot = Robot(world, odometry=OdometryModel.perfect(), step=STEP)
    state: RobotState = robot.start(start)
    out = np.empty((samples, len(ring)))
    for i in range(samples):
        out[i] = simulate_scan(world, state.true, ring, rng, model).ranges
        pose = state.true
        look = pose.theta + np.array([0.0, math.pi / 4, math.pi / 2])
        front, left_front, left = world.raycast(np.repeat([[pose.x, pose.y]], 3, axis=0), look)
        if front < TURN_DISTANCE:
            turn = -math.radians(8.0)  # wall ahead: turn right (an inside corner)
        elif min(left, left_front) > 2.5:
            turn = math.radians(6.0)  # lost the wall (a doorway or an outside corner)
        else:
            side = min(left, left_front * math.cos(math.pi / 4))
            turn = float(np.clip(0.6 * (side - WALL_DISTANCE), -0.12, 0.12))
        state = robot.rotate(state, turn, rng)
        moved = robot.translate(state, STEP, rng)
        if moved.collided:
            moved = robot.rotate(moved, -math.radians(15.0), rng)
        state = moved
    return out


def simulated(
    model: SonarModel, samples: int, seed: int
) -> tuple[npt.NDArray[np.float64], dict[str, npt.NDArray[np.float64]]]:
    ring = uniform_ring(24, radius=0.27, max_range=MAX_RANGE, clockwise=True)
    per_plan = {}
    for k, (name, plan, start) in enumerate(RUNS):
        world = World.from_plan(builtin_plan(plan))
        rng = np.random.default_rng([seed, k])
        per_plan[name] = follow_walls(world, start, ring, model, samples, rng)
    return np.concatenate(list(per_plan.values())), per_plan


def table(columns: dict[str, dict[str, float]]) -> str:
    names = list(next(iter(columns.values())))
    width = max(14, *(len(c) + 2 for c in columns))
    head = f"{'statistic':<28}" + "".join(f"{c:>{width}}" for c in columns)
    lines = [head, "-" * len(head)]
    for n in names:
        lines.append(f"{n:<28}" + "".join(f"{col[n]:>{width}.3f}" for col in columns.values()))
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--samples", type=int, default=3000, help="firings per plan")
    parser.add_argument("--seed", type=int, default=7)
    parser.add_argument(
        "--variants",
        action="store_true",
        help="also show the settings the defaults were tuned from",
    )
    args = parser.parse_args(argv)
    if not DATA.exists():
        print(f"real data not found at {DATA}", file=sys.stderr)
        return 2
    real = statistics(real_readings())
    t0 = time.perf_counter()
    model = SonarModel()
    sim, per_plan = simulated(model, args.samples, args.seed)
    elapsed = time.perf_counter() - t0
    columns = {"real (UCI)": real, "simulated": statistics(sim)}
    columns.update({name: statistics(r) for name, r in per_plan.items()})
    print(f"24-sonar ring, 15° apart, max range {MAX_RANGE} m; {len(sim)} simulated firings")
    print(table(columns))
    print(f"({elapsed:.1f} s, {elapsed / len(sim) * 1e3:.2f} ms per firing and step)")
    if args.variants:

        def run(variant: SonarModel) -> dict[str, float]:
            return statistics(simulated(variant, args.samples, args.seed)[0])

        variants = {
            "real (UCI)": real,
            "default": statistics(sim),
            "specular only": run(replace(model, diffuse_prob=0.0, multipath_prob=0.0)),
            "no diffuse": run(replace(model, diffuse_prob=0.0)),
            "diffuse 0.8": run(replace(model, diffuse_prob=0.8)),
            "diffuse 45°": run(replace(model, diffuse_max_incidence=math.radians(45.0))),
            "no multipath": run(replace(model, multipath_prob=0.0)),
            "noise 0.5 %": run(replace(model, noise_frac=0.005)),
        }
        print()
        print(table(variants))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
