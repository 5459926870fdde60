"""Issue 6's figures: exploration of the twelve ipa floors, scored like room-segmentation papers.

Run: ``.venv/bin/python benchmarks/bench_buildings.py [--seeds 3] [--max-events 60000]``.

Every floor of ``../shared/data/ipa`` (read in place: the data's licence forbids copying it),
furniture off and then on, seeds 0 … N−1, through :func:`core.evaluation.evaluate` (a process
pool, one worker per CPU). Scoring counts the true rooms of at least 4 m² filling at least 0.9
of their rectangle (:func:`core.occupancy.benchmark_truth`): room recall and precision at
IoU ≥ 0.5, door recall within 0.5 m, pooled over every run (sums of matches over sums of
rooms). A map room lying mostly in a space the benchmark does not score (a ring corridor's leg)
leaves the precision's denominator; the strict precision counts it as a false positive. A
furniture floor is scored against the plain floor's truth. Prints, per variant, a per-floor
table and the issue's targets; the full reports (markdown, CSV, JSON, figures) go to
``benchmarks/out/buildings-<variant>/``.

Targets (furniture off): room recall ≥ 0.85, room precision ≥ 0.85, door recall ≥ 0.8, every
floor finished within the step budget, the largest floor explored in ≤ 30 s of CPU.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from core.evaluation import Report, RunResult, evaluate
from server.eval_cli import settings_from

ROOT = Path(__file__).resolve().parents[1]
IPA = ROOT.parent / "shared" / "data" / "ipa"
OUT = ROOT / "benchmarks" / "out"
FLOORS = (
    "Freiburg52_scan",
    "Freiburg79_scan",
    "lab_a_scan",
    "lab_b_scan",
    "lab_c_scan",
    "lab_d_scan",
    "lab_intel",
    "office_a",
    "office_b",
    "office_d",
    "office_f",
    "office_h",
)
TARGETS = {"room_recall": 0.85, "room_precision": 0.85, "door_recall": 0.8}
CPU_TARGET_S = 30.0


def _ratio(num: float, den: float) -> float | None:
    return num / den if den else None


def _sum(runs: Sequence[RunResult], key: str) -> float:
    return float(sum(r.row[key] or 0 for r in runs if r.ok))


def _all_matched(run: RunResult, what: str) -> float:
    """Matches against every true room (door): recall times count, both exact."""
    recall, count = run.row[f"all_{what}_recall"], run.row[f"all_truth_{what}s"]
    return float(round(recall * count)) if recall is not None and count else 0.0


def pooled(runs: Sequence[RunResult]) -> dict[str, float | None]:
    """Room recall and precision, door recall and precision, the share of true rooms entered
    and the recall of those, over several runs: sums over sums."""
    ok = [r for r in runs if r.ok]
    return {
        "room_recall": _ratio(_sum(ok, "rooms_matched"), _sum(ok, "truth_rooms")),
        "room_precision": _ratio(_sum(ok, "rooms_matched"), _sum(ok, "map_rooms_scored")),
        "strict_room_precision": _ratio(
            _sum(ok, "rooms_matched"),
            _sum(ok, "map_rooms_scored") + _sum(ok, "map_room_pieces"),
        ),
        "coverage": _ratio(_sum(ok, "rooms_entered"), _sum(ok, "truth_rooms")),
        "entered_recall": _ratio(_sum(ok, "entered_matched"), _sum(ok, "rooms_entered")),
        "door_recall": _ratio(_sum(ok, "doors_matched"), _sum(ok, "truth_doors")),
        "door_precision": _ratio(_sum(ok, "doors_matched"), _sum(ok, "passages_scored")),
        "all_room_recall": _ratio(
            sum(_all_matched(r, "room") for r in ok), _sum(ok, "all_truth_rooms")
        ),
        "all_door_recall": _ratio(
            sum(_all_matched(r, "door") for r in ok), _sum(ok, "all_truth_doors")
        ),
    }


def _f(value: float | None, digits: int = 2) -> str:
    return "–" if value is None else f"{value:.{digits}f}"


def table(report: Report) -> tuple[list[str], dict[str, Any]]:
    """The per-floor lines of a report and the pooled figures."""
    lines = [
        f"| {'floor':26} | rooms | doors | map rooms | room R | room P | room P strict "
        "| entered | entered R | door R | door P | all rooms R | all doors R | finished "
        "| events | CPU s (max) | pose m |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for world in report.worlds:
        ok = [r for r in world.runs if r.ok]
        if not ok:
            errors = "; ".join(sorted({r.error or "failed" for r in world.runs}))
            lines.append(f"| {world.name:26} | error: {errors} |")
            continue
        p = pooled(ok)
        m = world.means
        finished = sum(bool(r.row["finished"]) for r in ok)
        cpu = [float(r.row["cpu_s"]) for r in ok]
        lines.append(
            f"| {world.name:26} | {ok[0].row['truth_rooms']} | {ok[0].row['truth_doors']} | "
            f"{_f(m['map_rooms'], 1)} | {_f(p['room_recall'])} | {_f(p['room_precision'])} | "
            f"{_f(p['strict_room_precision'])} | {_f(p['coverage'])} | {_f(p['entered_recall'])} | "
            f"{_f(p['door_recall'])} | {_f(p['door_precision'])} | "
            f"{_f(p['all_room_recall'])} | {_f(p['all_door_recall'])} | "
            f"{finished}/{len(world.runs)} | {_f(m['events'], 0)} | {_f(m['cpu_s'], 1)} "
            f"({_f(max(cpu), 1)}) | {_f(m['final_pose_error_corrected_m'])} |"
        )
    ok_runs = [r for r in report.runs if r.ok]
    totals: dict[str, Any] = dict(pooled(ok_runs))
    totals["finished"] = sum(bool(r.row["finished"]) for r in ok_runs)
    totals["passages_unreached"] = int(_sum(ok_runs, "passages_unreached"))
    totals["passages_failed"] = int(_sum(ok_runs, "passages_failed"))
    totals["runs"] = len(report.runs)
    totals["errors"] = len(report.errors)
    explored = [w for w in report.worlds if any(r.ok for r in w.runs)]
    if explored:
        largest = max(explored, key=lambda w: float(w.means["floor_area_m2"] or 0.0))
        totals["largest"] = largest.name
        totals["largest_area_m2"] = largest.means["floor_area_m2"]
        totals["largest_cpu_s"] = max(float(r.row["cpu_s"]) for r in largest.runs if r.ok)
        costly = max(ok_runs, key=lambda r: float(r.row["cpu_s"]))
        totals["costliest"] = f"{costly.row['name']} seed {costly.seed}"
        totals["costliest_cpu_s"] = float(costly.row["cpu_s"])
    lines.append(
        f"| {'all (pooled)':26} | | | | {_f(totals['room_recall'])} | "
        f"{_f(totals['room_precision'])} | {_f(totals['strict_room_precision'])} | "
        f"{_f(totals['coverage'])} | "
        f"{_f(totals['entered_recall'])} | {_f(totals['door_recall'])} | "
        f"{_f(totals['door_precision'])} | {_f(totals['all_room_recall'])} | "
        f"{_f(totals['all_door_recall'])} | {totals['finished']}/{totals['runs']} | | | |"
    )
    return lines, totals


def verdict(totals: dict[str, Any]) -> list[str]:
    """The issue's targets, each with what was measured."""
    out = []
    for key, target in TARGETS.items():
        value = totals.get(key)
        ok = value is not None and value >= target
        out.append(f"  {key:16} {_f(value):>6}  target >= {target:.2f}  {'PASS' if ok else 'FAIL'}")
    out.append(
        f"  {'strict room P':16} {_f(totals.get('strict_room_precision')):>6}  the map rooms "
        "lying mostly in unscored spaces (corridor legs) counted as false (no target)"
    )
    out.append(
        f"  {'split':16} rooms entered {_f(totals.get('coverage'))} of the true, "
        f"{_f(totals.get('entered_recall'))} of those matched (no target)"
    )
    out.append(
        f"  {'doors given up':16} {totals['passages_unreached']} never reached (the robot lost, "
        f"or no way back), {totals['passages_failed']} failed at the door (no target)"
    )
    done = totals["finished"] == totals["runs"]
    out.append(
        f"  {'every run done':16} {totals['finished']:>3}/{totals['runs']}  target all  "
        f"{'PASS' if done else 'FAIL'}"
    )
    if "largest" in totals:
        cpu = totals["largest_cpu_s"]
        out.append(
            f"  {'largest floor':16} {totals['largest']} "
            f"({totals['largest_area_m2']:.0f} m² free): "
            f"{cpu:.1f} s CPU (worst seed)  target <= {CPU_TARGET_S:.0f} s  "
            f"{'PASS' if cpu <= CPU_TARGET_S else 'FAIL'}"
        )
        out.append(
            f"  {'most CPU':16} {totals['costliest']}: {totals['costliest_cpu_s']:.1f} s CPU"
        )
    return out


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0] if __doc__ else None)
    parser.add_argument("--seeds", type=int, default=3)
    parser.add_argument("--max-events", type=int, default=60_000, help="step budget per run")
    parser.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    parser.add_argument("--floors", nargs="*", default=list(FLOORS), help="a subset of floors")
    parser.add_argument(
        "--variants", nargs="*", default=["plain", "furnitures"], choices=["plain", "furnitures"]
    )
    parser.add_argument(
        "--out",
        type=Path,
        default=OUT,
        help="folder of the reports, one buildings-VARIANT folder each (benchmarks/out); "
        "keep one per version of the code to compare them with `roomgraph compare`",
    )
    parser.add_argument(
        "--odometry-noise",
        type=float,
        default=None,
        metavar="K",
        help="scale on every odometry error, for an ablation (0: perfect wheels; default 1)",
    )
    parser.add_argument(
        "--no-pose-correction", action="store_true", help="odometry only, for an ablation"
    )
    parser.add_argument(
        "--no-anchors", action="store_true", help="spaces placed by odometry, for an ablation"
    )
    parser.add_argument(
        "--open-ends",
        action="store_true",
        help="take the stretches of a space's walls its sonar looked through for ways on",
    )
    parser.add_argument("--first-seed", type=int, default=0, metavar="S", help="seeds S…S+N-1 (0)")
    args = parser.parse_args()
    try:
        settings = settings_from(args)
    except ValueError as exc:
        print(exc, file=sys.stderr)
        return 2
    if not IPA.is_dir():
        print(f"no ipa data at {IPA}: the benchmark needs ../shared/data", file=sys.stderr)
        return 1
    print(
        f"ipa floors, seeds {args.first_seed}-{args.first_seed + args.seeds - 1}, "
        f"budget {args.max_events} events a run, "
        f"{args.workers} worker processes"
    )
    for variant in args.variants:
        suffix = "" if variant == "plain" else "_furnitures"
        worlds = [str(IPA / f"{floor}{suffix}.yaml") for floor in args.floors]

        def progress(done: int, total: int, result: RunResult) -> None:
            row = result.row
            state = f"{row['events']} events, {row['cpu_s']} s" if result.ok else result.error
            print(f"  [{done}/{total}] {row['name']} seed {result.seed}: {state}", flush=True)

        start = time.perf_counter()
        report = evaluate(
            worlds,
            seeds=args.seeds,
            workers=args.workers,
            out_dir=args.out / f"buildings-{variant}",
            progress=progress,
            max_events=args.max_events,
            first_seed=args.first_seed,
            settings=settings,
        )
        wall = time.perf_counter() - start
        lines, totals = table(report)
        print(f"\nFurniture {'off' if variant == 'plain' else 'on'} ({wall:.0f} s wall):\n")
        print("\n".join(lines))
        print()
        print("\n".join(verdict(totals)))
        print(f"\nreport: {report.out_dir / 'report.md'}\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
