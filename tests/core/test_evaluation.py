"""Batch evaluation: a process pool and a Dask cluster give the same rows; the report files;
error rows; occupancy-map worlds and their truth; bad arguments."""

from __future__ import annotations

import csv
import importlib.util
import json
import os
import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path
from typing import Any

import pytest

from core.evaluation import (
    ROW_FIELDS,
    TIMING_FIELDS,
    Report,
    RunResult,
    evaluate,
    map_svg,
    pose_svg,
    run_one,
)
from core.explorer import ExploreOptions, Explorer
from core.scenario import load_scenario

WORLDS = ["empty_room", "cluttered"]
SEEDS = 2
ROOT = Path(__file__).resolve().parents[2]
IPA = ROOT.parent / "shared" / "data" / "ipa"
SVG = "{http://www.w3.org/2000/svg}"


@pytest.fixture(scope="module")
def pooled(tmp_path_factory: pytest.TempPathFactory) -> Report:
    seen: list[tuple[int, int, str, int]] = []

    def progress(done: int, total: int, result: RunResult) -> None:
        seen.append((done, total, result.world, result.seed))

    out = tmp_path_factory.mktemp("pool")
    report = evaluate(WORLDS, seeds=SEEDS, workers=2, cluster=None, out_dir=out, progress=progress)
    assert [d for d, _, _, _ in seen] == [1, 2, 3, 4] and {t for _, t, _, _ in seen} == {4}
    assert sorted((w, s) for _, _, w, s in seen) == sorted(
        (w, s) for w in WORLDS for s in range(SEEDS)
    )
    return report


def test_pool_runs_every_world_and_seed_in_order(pooled: Report) -> None:
    assert pooled.backend == "a process pool (2 workers)"
    assert [(r.world, r.seed) for r in pooled.runs] == [
        (w, s) for w in WORLDS for s in range(SEEDS)
    ]
    assert not pooled.errors
    for run in pooled.runs:
        row = run.row
        assert tuple(row) == ROW_FIELDS
        assert row["status"] == "ok" and row["error"] is None and row["truth"] == "plan"
        assert row["finished"] is True and row["events"] > 0 and row["cpu_s"] >= 0
        assert row["map_rooms"] >= 1 and row["truth_rooms"] >= 1
        assert 0 <= row["room_recall"] <= 1 and row["all_room_recall"] == row["room_recall"]
        assert row["final_pose_error_corrected_m"] is not None
        # The robot explores every room of these small plans from inside: it came into each,
        # so the recall is all the rooms entered that the map got right.
        assert row["rooms_entered"] == row["truth_rooms"] and row["coverage"] == 1.0
        assert row["entered_matched"] == row["rooms_matched"]
        assert row["entered_recall"] == pytest.approx(row["room_recall"])
    assert [s.world for s in pooled.worlds] == WORLDS
    assert all(s.means["ok"] == SEEDS and s.means["finished"] == 1.0 for s in pooled.worlds)


def test_runs_are_deterministic_in_this_process(pooled: Report) -> None:
    again = RunResult.from_payload("cluttered", 1, run_one("cluttered", 1))
    assert again.metrics(timings=False) == pooled.runs[3].metrics(timings=False)


def _eval_cli(*args: str, timeout: float = 300) -> subprocess.CompletedProcess[str]:
    """``roomgraph eval …`` in a child process, as a user runs it.

    Dask's client and cluster leave threads and exit handlers in the process that used them;
    run here, they would share the test session's interpreter, and its exit with them.
    """
    if importlib.util.find_spec("distributed") is None:  # found, not imported here
        pytest.skip("the Dask distributed package is not installed")
    argv = [sys.executable, "-m", "server.cli", "eval", *args]
    return subprocess.run(
        argv, cwd=ROOT, capture_output=True, text=True, timeout=timeout, check=False
    )


def test_dask_local_cluster_gives_the_same_metrics(pooled: Report, tmp_path: Path) -> None:
    out = tmp_path / "dask"
    done = _eval_cli(
        *WORLDS, "--seeds", str(SEEDS), "--workers", "2", "--cluster", "local", "--out", str(out)
    )
    assert done.returncode == 0, done.stderr
    assert "on a local Dask cluster (2 workers), 0 failed" in done.stderr
    doc = json.loads((out / "metrics.json").read_text())
    assert doc["backend"] == "a local Dask cluster (2 workers)"
    fields = [f for f in ROW_FIELDS if f not in TIMING_FIELDS]
    assert [{k: r[k] for k in fields} for r in doc["runs"]] == pooled.rows(timings=False)


def test_report_files(pooled: Report) -> None:
    out = pooled.out_dir
    names = {p.relative_to(out).as_posix() for p in pooled.files}
    assert {"report.md", "metrics.csv", "metrics.json"} <= names
    for world in WORLDS:
        assert {f"figures/{world}_map.svg", f"figures/{world}_pose.svg"} <= names
    md = (out / "report.md").read_text()
    assert md.startswith("# roomgraph evaluation")
    assert "## Summary" in md and all(f"## {w}" in md for w in WORLDS)
    assert md.count("| **mean** |") == len(WORLDS)
    assert "(figures/empty_room_map.svg)" in md and "(figures/cluttered_pose.svg)" in md
    with (out / "metrics.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == len(WORLDS) * SEEDS and tuple(rows[0]) == ROW_FIELDS
    assert [(r["world"], int(r["seed"])) for r in rows] == [(r.world, r.seed) for r in pooled.runs]
    assert rows[0]["finished"] == "true" and float(rows[0]["room_recall"]) == pytest.approx(
        pooled.runs[0].row["room_recall"]
    )
    # Every run's rooms are traced to the rooms they were mapped in, in the CSV and the tables.
    traced = pooled.runs[0].row["mean_traced_centre_error_m"]
    assert traced is not None and float(rows[0]["mean_traced_centre_error_m"]) == traced
    assert "| traced m |" in md and f"| {traced:.2f} |" in md
    assert "| entered | entered R |" in md and float(rows[0]["coverage"]) == 1.0
    # A plan's truth leaves no room out, so no map room is a piece of one.
    assert "| room P | strict P |" in md
    assert all(r["map_room_pieces"] == "0" for r in rows)
    assert all(r["strict_room_precision"] == r["room_precision"] for r in rows)
    doc = json.loads((out / "metrics.json").read_text())
    assert doc["format"] == "roomgraph.eval/1" and doc["seeds"] == SEEDS
    assert doc["timing_fields"] == list(TIMING_FIELDS)
    assert [{k: r[k] for k in ROW_FIELDS} for r in doc["runs"]] == pooled.rows()
    assert all(r["error_vs_distance"]["bin_m"] == 5.0 for r in doc["runs"])
    assert set(doc["summary"]) == set(WORLDS)
    for path in pooled.files:
        if path.suffix == ".svg":
            root = ET.parse(path).getroot()
            assert root.tag == f"{SVG}svg" and root.get("viewBox")
            assert oct(path.stat().st_mode & 0o777) == "0o644"


def test_map_figure_draws_truth_and_map(pooled: Report) -> None:
    root = ET.parse(pooled.out_dir / "figures" / "cluttered_map.svg").getroot()
    groups = {g.get("id"): g for g in root.iter(f"{SVG}g")}
    first = pooled.runs[2]
    assert first.map is not None and first.scene is not None
    assert len(groups["truth-rooms"]) == 2  # the plan's two rooms
    assert len(groups["map-rooms"]) == len(first.map["rooms"])
    assert len(groups["passages"]) == len(first.map["passages"])
    assert root.find(f"{SVG}path[@id='walls']") is not None
    # Each map room says what it counted as; a plan's truth leaves out no room.
    scores = [room["score"] for room in first.map["rooms"]]
    assert set(scores) <= {"matched", "false"}
    assert scores.count("matched") == first.row["rooms_matched"]
    titles = [path.findtext(f"{SVG}title") or "" for path in groups["map-rooms"]]
    assert sum("matched to a true room" in t for t in titles) == scores.count("matched")


def _map_rooms(root: ET.Element) -> list[ET.Element]:
    (group,) = [g for g in root.iter(f"{SVG}g") if g.get("id") == "map-rooms"]
    return list(group)


def test_figures_of_hand_made_data_are_well_formed() -> None:
    part = {
        "rooms": [{"id": 0, "x": 0.0, "y": 0.0, "width": 2.0, "height": 1.0, "theta": 0.1}],
        "passages": [{"id": 0, "from": 0, "to": None, "x": 1.0, "y": 0.0, "width": 0.8}],
        "map_to_world": {"x": 5.0, "y": 5.0, "theta": 0.0},
    }
    scene = {"walls": [[[4.0, 4.5], [6.0, 4.5]]], "rooms": [], "doors": [[6.0, 5.0]]}
    root = ET.fromstring(map_svg(part, scene, title="a & b <c>"))
    # The one map room: without a score drawn solid, as a false room dashed.
    (room,) = _map_rooms(root)
    assert room.get("stroke-dasharray") is None
    assert room.findtext(f"{SVG}title") == "space 0: 2.00 × 1.00 m"
    part["rooms"][0]["score"] = "false"
    (room,) = _map_rooms(ET.fromstring(map_svg(part, scene)))
    assert room.get("stroke-dasharray") is not None
    assert room.findtext(f"{SVG}title") == "space 0: 2.00 × 1.00 m, matching no true room"
    x0, y0, w, h = (float(v) for v in root.get("viewBox", "").split())
    assert x0 < 4.0 and x0 + w > 6.0 and y0 < -5.5 < y0 + h  # y is drawn flipped
    chart = ET.fromstring(
        pose_svg([(0, {"distance": [0.0, 1.0, 2.0], "odometry": [0.0, 0.5, None],
                       "corrected": [0.0, 0.1, 0.2]})])
    )  # fmt: skip
    assert len(chart.findall(f"{SVG}polyline")) == 2
    empty = ET.fromstring(map_svg({"rooms": [], "passages": []}, {}))
    assert empty.tag == f"{SVG}svg"


def test_a_missing_world_is_an_error_row(tmp_path: Path) -> None:
    bad = tmp_path / "broken.json"
    bad.write_text('{"format": "roomgraph.floorplan/1", "name": "x", "rooms": []}')
    report = evaluate(
        ["no_such_world.json", str(bad), "empty_room"],
        seeds=1,
        workers=1,
        out_dir=tmp_path / "out",
    )
    assert report.backend == "this process"
    missing, broken, fine = report.runs
    assert not missing.ok and "no such file, and not a built-in plan" in (missing.error or "")
    assert not broken.ok and "a plan needs at least one room" in (broken.error or "")
    assert fine.ok and len(report.errors) == 2
    assert missing.row["world"] == "no_such_world.json" and missing.row["finished"] is None
    md = (tmp_path / "out" / "report.md").read_text()
    assert "| 0 | error: no_such_world.json: no such file" in md
    assert "(2 failed)" in md
    rows = list(csv.DictReader((tmp_path / "out" / "metrics.csv").read_text().splitlines()))
    assert [r["status"] for r in rows] == ["error", "error", "ok"]


def test_budget_is_passed_to_every_run(tmp_path: Path) -> None:
    report = evaluate(["empty_room"], seeds=1, workers=1, out_dir=tmp_path, max_events=50)
    row = report.runs[0].row
    assert row["events"] == 50 and row["finished"] is False and row["reason"] == "budget"
    assert "step budget 50 events" in (tmp_path / "report.md").read_text()
    assert json.loads((tmp_path / "metrics.json").read_text())["max_events"] == 50


def test_the_default_budget_is_written_down(tmp_path: Path) -> None:
    # No budget given: every run had the default's, and the files say which it was.
    evaluate(["empty_room"], seeds=1, workers=1, out_dir=tmp_path)
    budget = ExploreOptions().max_events
    assert json.loads((tmp_path / "metrics.json").read_text())["max_events"] == budget
    assert f"step budget {budget} events" in (tmp_path / "report.md").read_text()


def test_an_ablation_runs_the_seeds_asked_with_the_settings_given(tmp_path: Path) -> None:
    # Perfect wheels: the odometry's own pose ends where the robot truly is, which the
    # default Pioneer-like errors never leave it.
    report = evaluate(
        ["empty_room"],
        seeds=2,
        workers=1,
        out_dir=tmp_path,
        first_seed=3,
        settings={"odometry_noise": 0.0, "pose_correction": True},
    )
    assert [r.seed for r in report.runs] == [3, 4] and not report.errors
    assert report.first_seed == 3 and report.settings == {"odometry_noise": 0.0}
    for run in report.runs:
        assert run.row["final_pose_error_odom_m"] == pytest.approx(0.0, abs=1e-6)
    default = run_one("empty_room", 3)["row"]
    assert default["final_pose_error_odom_m"] > 0.05
    doc = json.loads((tmp_path / "metrics.json").read_text())
    assert doc["first_seed"] == 3 and doc["settings"] == {"odometry_noise": 0.0}
    head = (tmp_path / "report.md").read_text().splitlines()[2]
    assert "(seeds 3–4)" in head and "exploration settings: odometry_noise 0.0." in head
    # A seed's run is the same whatever seed the batch started at.
    same = run_one("empty_room", 4, settings={"odometry_noise": 0.0})["row"]
    assert RunResult.from_payload("empty_room", 4, {"row": same}).metrics(
        timings=False
    ) == report.runs[1].metrics(timings=False)


def test_the_defaults_are_written_down_as_such(tmp_path: Path) -> None:
    evaluate(["empty_room"], seeds=1, workers=1, out_dir=tmp_path, settings={"anchors": True})
    doc = json.loads((tmp_path / "metrics.json").read_text())
    assert doc["settings"] == {} and doc["first_seed"] == 0
    assert "(seed 0)" in (tmp_path / "report.md").read_text()
    assert "exploration settings: the defaults." in (tmp_path / "report.md").read_text()


def test_a_bad_setting_is_refused_before_any_run_and_is_an_error_row_in_one(
    tmp_path: Path,
) -> None:
    unknown = r"unknown exploration setting odometry_nois \(known: anchors, "
    with pytest.raises(ValueError, match=unknown):
        evaluate(
            ["empty_room"], seeds=1, workers=1, out_dir=tmp_path, settings={"odometry_nois": 0}
        )
    with pytest.raises(ValueError, match=r"odometry_noise must be in \[0.0, 10.0\], got -1"):
        evaluate(
            ["empty_room"], seeds=1, workers=1, out_dir=tmp_path, settings={"odometry_noise": -1}
        )
    with pytest.raises(ValueError, match="unknown exploration setting seed"):
        evaluate(["empty_room"], seeds=1, workers=1, out_dir=tmp_path, settings={"seed": 2})
    assert not (tmp_path / "report.md").exists()
    row = run_one("empty_room", 0, settings={"max_range": 0.5})["row"]
    assert row["status"] == "error" and "max_range must be in [1.0, 20.0]" in row["error"]


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"first_seed": -1}, "first seed"),
        ({"first_seed": 1.5}, "first seed"),
        ({"settings": [("anchors", False)]}, "settings must be a mapping"),
        ({"worlds": []}, "at least one world"),
        ({"worlds": "empty_room"}, "at least one world"),
        ({"worlds": [""]}, "non-empty"),
        ({"seeds": 0}, "seeds"),
        ({"seeds": True}, "seeds"),
        ({"workers": 0}, "workers"),
        ({"max_events": 0}, "max_events"),
        ({"cluster": " "}, "cluster"),
    ],
)
def test_bad_arguments(tmp_path: Path, kwargs: dict[str, object], message: str) -> None:
    args: dict[str, object] = {"worlds": ["empty_room"], "seeds": 1, "workers": 1}
    args.update(kwargs)
    with pytest.raises(ValueError, match=message):
        evaluate(out_dir=tmp_path / "out", **args)  # type: ignore[arg-type]
    assert not (tmp_path / "out" / "report.md").exists()


def test_out_dir_that_is_a_file(tmp_path: Path) -> None:
    target = tmp_path / "file"
    target.write_text("x")
    with pytest.raises(ValueError, match="not a folder"):
        evaluate(["empty_room"], seeds=1, workers=1, out_dir=target)


def test_unreachable_scheduler(tmp_path: Path) -> None:
    out = tmp_path / "report"
    done = _eval_cli(
        "empty_room",
        "--seeds",
        "1",
        "--cluster",
        "tcp://127.0.0.1:9",
        "--out",
        str(out),
        timeout=120,
    )
    assert done.returncode == 2
    assert "cannot connect to the Dask scheduler at tcp://127.0.0.1:9" in done.stderr
    assert "Traceback" not in done.stderr
    assert not out.exists()  # nothing half-written


# --------------------------------------------------------------------------------------------
# Occupancy-map worlds (the ipa floors in ../shared/data)


@pytest.fixture(scope="module")
def ipa() -> Path:
    if not IPA.is_dir():
        if os.environ.get("CI"):
            pytest.fail(f"CI is set but the shared data folder {IPA} is missing")
        pytest.skip(f"no shared data at {IPA} (a fresh clone without ../shared/data)")
    return IPA


def test_occupancy_world_is_scored_against_the_benchmark_truth(ipa: Path) -> None:
    world = str(ipa / "Freiburg52_scan.yaml")
    payload = run_one(world, 0, max_events=300, scene=True)
    row = payload["row"]
    assert row["status"] == "ok", row["error"]
    assert row["truth"] == "benchmark" and row["name"] == "Freiburg52_scan"
    assert row["events"] == 300 and row["finished"] is False
    # 10 rooms in the segmentation, 9 of them at least 4 m² and rectangular enough.
    assert row["all_truth_rooms"] == 10 and row["truth_rooms"] == 9
    assert row["floor_area_m2"] > 100
    scene = payload["scene"]
    assert len(scene["rooms"]) == 9 and len(scene["ignored_rooms"]) == 1
    assert len(scene["walls"]) > 50


def _explored_and_scored(world: Path, seed: int) -> tuple[Explorer, dict[str, Any]]:
    """The finished explorer of ``world`` (its counters) and the row of the same run, which
    replays it bit for bit and scores it."""
    ex = load_scenario(str(world)).explorer(ExploreOptions(seed=seed))
    ex.run()
    return ex, run_one(str(world), seed)["row"]


def test_a_first_space_with_no_way_on_is_left_through_an_opening_seen_beyond_it(
    ipa: Path,
) -> None:
    # On lab_a seed 2 the final fit takes the start room with the strip beside its
    # partition (7.35 × 9.85 m), and no door of it: the openings the wall loop saw lie
    # outside that rectangle, seen from walls the refit moved. Taken as the ways out (two),
    # the one on the east side leads into the room beside (measured: 2 spaces, 2 true
    # rooms matched). (On seed 10, where this was first seen, the final fit took a
    # 1.25 × 12.3 m strip beside the start room, and left the start out: that first space
    # is now kept as its loop began it. office_h seed 5 fits its start room whole.)
    ex, row = _explored_and_scored(ipa / "lab_a_scan.yaml", 2)
    assert ex.reason == "explored" and ex.counters["ways_out"] >= 1
    first = [p for p in ex.map.passages if p.origin == 0]
    assert any(p.dest is not None for p in first)  # driven through, into a space of its own
    assert len(ex.map.spaces) >= 2
    assert row["rooms_matched"] >= 1


def test_a_run_about_to_end_in_its_first_space_drives_its_walls_again_and_retries(
    ipa: Path,
) -> None:
    # On lab_a seed 12 the start room's one door, flush with its north-east corner, was
    # tried from a pose off along the wall and given up, and the run ended in the start
    # room (1 true room matched of 45). Now the room's walls are driven once more, from a
    # pose a sweep fixed, and the door given up is tried again from the pose the loop
    # fixed: it is driven through (measured: 23 spaces, 15 true rooms matched).
    ex, row = _explored_and_scored(ipa / "lab_a_scan.yaml", 12)
    assert ex.reason == "explored" and ex.counters["second_loops"] == 1
    door = next(p for p in ex.map.passages if p.origin == 0)
    assert door.wall == "top" and door.dest is not None
    assert len(ex.map.spaces) >= 10
    assert row["rooms_matched"] >= 10


def test_a_wall_loop_that_strays_out_of_its_space_comes_back_for_the_walls_left(
    ipa: Path,
) -> None:
    # office_f seed 16: a wall loop strays out of its refitted rectangle. Ended there, as it
    # was, it left walls with doors in them never driven along, and 13 of the 26 true rooms
    # were matched. Brought back to the next side's start, the loop drives them: measured,
    # every room matched.
    ex, row = _explored_and_scored(ipa / "office_f.yaml", 16)
    assert ex.reason == "explored" and ex.counters["loop_returns"] >= 1
    assert row["truth_rooms"] == 26 and row["rooms_matched"] >= 24
    assert row["room_precision"] >= 0.9


def test_with_open_ends_the_rest_of_a_corridor_the_fit_closed_across_is_explored(
    ipa: Path,
) -> None:
    # office_f seed 0 with a perfect pose (no odometry error, no correction, no anchors):
    # the corridor south of the start room is entered by a door where it turns, and its
    # rectangle is fitted 2.45 m long, closed across the 33 m leg that runs on out of the
    # sonars' reach. Its wall loop never drives along that end, and the fit's far wall has
    # no opening: measured, 12 of the 26 true rooms are matched. The beams fired in it
    # looked through that wall; with open ends it is a way on, and every room is reached.
    perfect = {"odometry_noise": 0.0, "pose_correction": False, "anchors": False}
    world = str(ipa / "office_f.yaml")
    closed = run_one(world, 0, settings=perfect)["row"]
    opened = run_one(world, 0, settings={**perfect, "open_ends": True})["row"]
    assert closed["truth_rooms"] == opened["truth_rooms"] == 26
    assert closed["rooms_matched"] <= 14
    assert opened["rooms_matched"] >= 24 and opened["room_precision"] >= 0.9


def test_spaces_fitted_again_over_spaces_mapped_before_are_taken_for_them(ipa: Path) -> None:
    # lab_intel seed 2: the robot, lost in the ring corridor, fits two spaces that lie for
    # the most part inside spaces it mapped before. At the end each is taken for the one it
    # overlaps most (measured: 8 map rooms become 6, the same 3 true rooms matched, room
    # precision 0.50 → 0.75).
    ex, row = _explored_and_scored(ipa / "lab_intel.yaml", 2)
    assert ex.counters["spaces_merged"] == 2 and len(ex.map.spaces) == 6
    assert all(ex.map.covering(s.id, 0.3) is None for s in ex.map.spaces)
    assert row["rooms_matched"] == 3 and row["room_precision"] >= 0.7


def test_a_first_rectangle_beside_the_robot_is_looked_past(ipa: Path) -> None:
    # office_h's start room is 11.7 m square: from its middle the sonars (5 m) see no wall.
    # On seed 18 the first sweep saw nothing, the robot moved 2 m and the next sweep saw one
    # wall, to which a thin rectangle was fitted beside the robot, not round it. That box
    # was the whole map (1 space, no room matched). A first fit that leaves out a place a
    # sweep was taken from is now no fit: the robot moves on and looks again (measured: 13
    # spaces, 5 true rooms matched).
    ex, row = _explored_and_scored(ipa / "office_h.yaml", 18)
    assert ex.reason == "explored"
    assert len(ex.map.spaces) >= 8
    assert row["rooms_matched"] >= 3


def test_corner_openings_set_aside_are_tried_once_every_passage_has_been(ipa: Path) -> None:
    # office_d seed 2: the fourth space's wall loop saw a 4.6 m opening run on into a corner.
    # The space had doors, so the opening was set aside, and the run ended after 5 spaces,
    # 3 true rooms matched of 24. Tried once every passage had been, it leads on into the
    # rest of the floor (measured: 20 more spaces, 11 rooms matched).
    ex, row = _explored_and_scored(ipa / "office_d.yaml", 2)
    assert ex.reason == "explored" and ex.counters["reserve_passages"] >= 1
    assert len(ex.map.spaces) >= 15
    assert row["rooms_matched"] >= 9


def test_openings_seen_beyond_a_space_are_tried_once_nothing_else_is_left(ipa: Path) -> None:
    # office_f seed 3: the 40 m corridor's rectangle ends 0.8 m short of its end wall, and
    # the door in that wall, seen while the wall loop followed it, lay off the rectangle's
    # walls. The corridor had doors of its own, so that one was dropped, and the run ended
    # with 14 of the 26 true rooms matched. Tried once every passage and every corner
    # opening set aside had been, it leads on to the rest of the floor (measured: 25 rooms
    # matched, 26 map rooms scored).
    ex, row = _explored_and_scored(ipa / "office_f.yaml", 3)
    assert ex.reason == "explored" and ex.counters["last_resort_passages"] >= 1
    assert row["truth_rooms"] == 26 and row["rooms_matched"] >= 22
    assert row["room_precision"] >= 0.85
    # A try that did not get through left no passage behind: every passage either leads
    # somewhere, or was a door seen on a wall.
    guessed = [p for p in ex.map.passages if p.id in ex._off_wall]
    assert guessed and all(p.dest is not None for p in guessed)


def test_the_legs_of_office_b_s_ring_corridor_are_pieces_not_false_rooms(ipa: Path) -> None:
    # office_b's rooms stand around a corridor that rings a block: the benchmark leaves it
    # out (no rectangle), and the explorer maps its legs as rectangles of their own.
    payload = run_one(str(ipa / "office_b.yaml"), 0)
    row = payload["row"]
    assert row["status"] == "ok" and row["finished"], row["error"]
    pieces, matched, scored = row["map_room_pieces"], row["rooms_matched"], row["map_rooms_scored"]
    assert pieces >= 3  # 6 measured, four of them the legs round the block
    assert row["room_precision"] == pytest.approx(matched / scored)
    assert row["strict_room_precision"] == pytest.approx(matched / (scored + pieces))
    assert row["room_precision"] - row["strict_room_precision"] >= 0.2  # 1.00 and 0.57 measured
    # The map figure's rooms say so, one by one.
    scores = [room["score"] for room in payload["map"]["rooms"]]
    assert scores.count("piece") == pieces and scores.count("matched") == matched


def test_the_passages_given_up_are_counted_by_why(ipa: Path) -> None:
    # On office_d seed 0 the robot loses its way back to some spaces (their doors are
    # dropped unreached) and fails at doors it did get to.
    payload = run_one(str(ipa / "office_d.yaml"), 0)
    row = payload["row"]
    assert row["status"] == "ok" and row["finished"], row["error"]
    unreached, failed = row["passages_unreached"], row["passages_failed"]
    assert unreached >= 2 and failed >= 2  # 4 and 5 measured
    # A finished run leaves no passage in its queue: every one still leading nowhere was
    # given up, for one reason or the other. One given up may still be joined later to the
    # space behind it, entered another way (here one: passage 6, into space 20).
    open_ = [p for p in payload["map"]["passages"] if p["to"] is None]
    assert 0 <= unreached + failed - len(open_) <= 1


def test_furniture_floor_takes_its_truth_from_the_plain_floor(ipa: Path) -> None:
    plain = run_one(str(ipa / "lab_b_scan.yaml"), 0, max_events=50)["row"]
    furnished = run_one(str(ipa / "lab_b_scan_furnitures.yaml"), 0, max_events=50)["row"]
    assert furnished["status"] == "ok", furnished["error"]
    assert furnished["name"] == "lab_b_scan_furnitures"
    for key in ("truth_rooms", "truth_doors", "all_truth_rooms", "all_truth_doors"):
        assert furnished[key] == plain[key]


def test_occupancy_world_without_ground_truth_scores_the_pose_only(tmp_path: Path) -> None:
    from core.explorer import ExploreOptions, Explorer
    from core.exports import write_map_server
    from core.floorplan import builtin_plan

    explorer = Explorer.from_plan(builtin_plan("empty_room"), ExploreOptions(seed=0))
    explorer.run()
    yaml_path = write_map_server(explorer.map_dict(), tmp_path, name="room")
    row = run_one(str(yaml_path), 0, max_events=200)["row"]
    assert row["status"] == "ok", row["error"]
    assert row["truth"] == "none" and row["truth_rooms"] is None and row["room_recall"] is None
    assert row["final_pose_error_corrected_m"] is not None


def _contents(folder: Path) -> dict[str, bytes]:
    return {
        str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()
    }


def test_a_report_that_cannot_be_written_whole_leaves_the_last_one_as_it_was(
    tmp_path: Path,
) -> None:
    out = tmp_path / "out"
    evaluate(["empty_room"], seeds=1, workers=1, out_dir=out)
    last = _contents(out)
    assert "figures/empty_room_pose.svg" in last
    # metrics.json turned into a folder: the next report fails at its last file.
    (out / "metrics.json").unlink()
    (out / "metrics.json").mkdir()
    del last["metrics.json"]
    with pytest.raises(OSError):
        evaluate(["cluttered"], seeds=1, workers=1, out_dir=out)
    assert _contents(out) == last  # no new figure, report.md and metrics.csv as they were


def test_a_report_replaces_the_figures_of_the_last(tmp_path: Path) -> None:
    evaluate(["empty_room"], seeds=1, workers=1, out_dir=tmp_path)
    (tmp_path / "notes.txt").write_text("mine")
    evaluate(["cluttered"], seeds=1, workers=1, out_dir=tmp_path)
    figures = sorted(p.name for p in (tmp_path / "figures").iterdir())
    assert figures == ["cluttered_map.svg", "cluttered_pose.svg"]
    assert (tmp_path / "notes.txt").read_text() == "mine"  # not the report's: left alone
