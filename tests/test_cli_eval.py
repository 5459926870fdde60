"""``roomgraph eval``: the report files, progress on stderr, error rows, status 2 for bad input."""

from __future__ import annotations

import argparse
import csv
import io
import json
import signal
import subprocess
import sys
from collections.abc import Sequence
from pathlib import Path

import pytest

from core.evaluation import RunResult
from server.cli import UsageError
from server.eval_cli import BAR_WIDTH, add_eval_parser, progress_printer


def main(argv: Sequence[str]) -> int:
    """``roomgraph`` with only ``eval`` registered, reporting errors as ``server.cli.main``."""
    parser = argparse.ArgumentParser(prog="roomgraph", exit_on_error=False)
    add_eval_parser(parser.add_subparsers(dest="command", required=True), UsageError)
    try:
        args = parser.parse_args(argv)
        status: int = args.run(args)
    except (UsageError, argparse.ArgumentError) as exc:
        sys.stderr.write(f"roomgraph: {exc}\n")
        return 2
    return status


def test_eval_writes_the_report(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "report"
    broken = tmp_path / "broken.json"  # there, but no plan: its runs are error rows
    broken.write_text("{")
    status = main(
        ["eval", "empty_room", str(broken), "--seeds", "2", "--workers", "1", "--out", str(out)]
    )
    assert status == 0
    assert {p.name for p in out.iterdir()} == {
        "report.md",
        "metrics.csv",
        "metrics.json",
        "figures",
    }
    assert {p.name for p in (out / "figures").iterdir()} == {
        "empty_room_map.svg",
        "empty_room_pose.svg",
    }
    rows = list(csv.DictReader((out / "metrics.csv").read_text().splitlines()))
    assert [(r["world"], r["seed"], r["status"]) for r in rows] == [
        ("empty_room", "0", "ok"),
        ("empty_room", "1", "ok"),
        (str(broken), "0", "error"),
        (str(broken), "1", "error"),
    ]
    assert json.loads((out / "metrics.json").read_text())["seeds"] == 2
    err = capsys.readouterr().err.splitlines()
    # Not a terminal: one line per finished run, then the summary.
    assert len(err) == 5
    assert err[0].startswith("[1/4] empty_room seed 0: ok, ")
    refused = f"error: {broken}"
    assert any("broken seed" in line and refused in line for line in err)
    assert err[-1].startswith("4 runs of 2 world(s) on this process, 2 failed; report in ")


def test_eval_through_a_process_pool(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "pool"
    assert main(["eval", "empty_room", "--seeds", "2", "--workers", "2", "--out", str(out)]) == 0
    assert "on a process pool (2 workers)" in capsys.readouterr().err
    assert (out / "report.md").read_text().count("| **mean** |") == 1


class _Terminal(io.StringIO):
    def isatty(self) -> bool:
        return True


def test_progress_bar_on_a_terminal() -> None:
    stream = _Terminal()
    show = progress_printer(stream)
    result = RunResult("w", 0, {"status": "ok", "name": "w", "events": 1, "finished": True})
    for done in range(1, 5):
        show(done, 4, result)
    text = stream.getvalue()
    half = "#" * (BAR_WIDTH // 2) + " " * (BAR_WIDTH - BAR_WIDTH // 2)
    assert text.startswith("\r[" + "#" * (BAR_WIDTH // 4) + " " * (BAR_WIDTH - BAR_WIDTH // 4))
    assert f"\r[{half}] 2/4" in text
    assert text.endswith(f"\r[{'#' * BAR_WIDTH}] 4/4\n") and text.count("\n") == 1


def test_progress_lines_elsewhere() -> None:
    stream = io.StringIO()
    failed = RunResult("x.yaml", 1, {"status": "error", "name": "x", "error": "ValueError: no"})
    progress_printer(stream)(3, 7, failed)
    assert stream.getvalue() == "[3/7] x seed 1: error: ValueError: no\n"


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["eval", "empty_room", "--seeds", "0"], "--seeds must be"),
        (["eval", "empty_room", "--workers", "0"], "--workers must be"),
        (["eval", "empty_room", "--max-events", "0"], "--max-events must be"),
        (["eval", "empty_room", "--cluster", ""], "--cluster needs"),
        (["eval", "empty_room", "--out", "FILE"], "exists and is not a folder"),
        (["eval", "empty_room", "--first-seed", "-2"], "--first-seed must be"),
        (["eval", "empty_room", "--odometry-noise", "-0.5"], "--odometry-noise must be"),
        (["eval", "empty_room", "--odometry-noise", "inf"], "--odometry-noise must be"),
        (["eval", "empty_room", "--sonar-noise", "0.6"], "--sonar-noise must be"),
    ],
)
def test_eval_bad_input(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], args: list[str], message: str
) -> None:
    target = tmp_path / "file"
    target.write_text("x")
    args = [str(target) if a == "FILE" else a for a in args]
    if "--out" not in args:
        args += ["--out", str(tmp_path / "out")]
    assert main(args) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1
    assert not (tmp_path / "out").exists()


def test_eval_runs_an_ablation_on_the_seeds_asked(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "ablation"
    argv = ["eval", "empty_room", "--seeds", "2", "--first-seed", "7", "--workers", "1"]
    argv += ["--odometry-noise", "0", "--no-pose-correction", "--out", str(out)]
    assert main(argv) == 0
    doc = json.loads((out / "metrics.json").read_text())
    assert doc["settings"] == {"odometry_noise": 0.0, "pose_correction": False}
    assert [r["seed"] for r in doc["runs"]] == [7, 8] and doc["first_seed"] == 7
    # Perfect wheels and nothing to correct them: the map's pose is the true one.
    for row in doc["runs"]:
        assert row["final_pose_error_odom_m"] == pytest.approx(0.0, abs=1e-6)
        assert row["final_pose_error_corrected_m"] < 0.05
    head = (out / "report.md").read_text()
    assert "exploration settings: pose_correction off, odometry_noise 0.0." in head
    assert capsys.readouterr().err.splitlines()[0].startswith("[1/2] empty_room seed 7: ok")


def test_eval_with_open_ends_says_so(tmp_path: Path) -> None:
    out = tmp_path / "open"
    argv = ["eval", "empty_room", "--seeds", "1", "--workers", "1", "--open-ends"]
    assert main([*argv, "--out", str(out)]) == 0
    doc = json.loads((out / "metrics.json").read_text())
    assert doc["settings"] == {"open_ends": True}
    assert doc["runs"][0]["status"] == "ok"
    assert "open_ends" in (out / "report.md").read_text()


def test_roomgraph_main_runs_eval(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """The real console script, once ``server.cli`` registers the subcommand."""
    from server.cli import main as roomgraph

    out = tmp_path / "r"
    assert (
        roomgraph(["eval", "empty_room", "--seeds", "1", "--workers", "1", "--out", str(out)]) == 0
    )
    assert (out / "report.md").is_file()
    assert roomgraph(["eval", "empty_room", "--seeds", "0", "--out", str(out)]) == 2
    assert "--seeds must be" in capsys.readouterr().err


def test_eval_checks_its_report_folder_before_the_runs(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    blocker = tmp_path / "file"
    blocker.write_text("x")
    assert main(["eval", "empty_room", "--out", str(blocker / "report")]) == 2
    err = capsys.readouterr().err
    assert "cannot write the report" in err and "seed 0" not in err  # no run was made
    assert sorted(p.name for p in tmp_path.iterdir()) == ["file"]


def test_eval_runs_a_world_named_twice_once_and_fails_when_every_run_fails(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "r"
    args = ["--seeds", "1", "--workers", "1", "--out", str(out)]
    assert main(["eval", "empty_room", "empty_room", *args]) == 0
    err = capsys.readouterr().err
    assert "run once" in err and "1 runs of 1 world(s)" in err
    broken = tmp_path / "broken.json"
    broken.write_text("{")
    assert main(["eval", str(broken), *args]) == 1
    err = capsys.readouterr().err
    assert "1 failed" in err and (out / "report.md").is_file()


def test_eval_refuses_a_world_that_is_not_there_before_running_anything(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "r"
    absent = str(tmp_path / "absent.json")
    argv = ["eval", "empty_room", absent, "nosuch", "--seeds", "1", "--out", str(out)]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert f"no such world: {absent}, nosuch (neither a file nor a built-in plan" in err
    assert err.count("\n") == 1 and not out.exists()


def test_ctrl_c_stops_a_batch_at_once_without_a_traceback_or_a_report(tmp_path: Path) -> None:
    # SIGINT to the command alone (a terminal's Ctrl-C reaches its workers too): the runs
    # not started are dropped, the running ones finish, nothing is written, status 130.
    out = tmp_path / "report"
    command = [sys.executable, "-m", "server.cli", "eval", "large_floor", "--seeds", "6"]
    proc = subprocess.Popen(
        [*command, "--workers", "2", "--out", str(out)],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
        cwd=Path(__file__).resolve().parents[1],
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )
    assert proc.stderr is not None
    first = proc.stderr.readline()  # the first run done: the pool is up and busy
    assert first.startswith("[1/6]"), first
    proc.send_signal(signal.SIGINT)
    _, rest = proc.communicate(timeout=120)
    assert proc.returncode == 130
    assert rest.strip().splitlines()[-1] == "roomgraph: interrupted"
    assert "Traceback" not in rest
    done = [line for line in rest.splitlines() if line.startswith("[")]
    assert len(done) < 5  # of the six runs, at most the two running ones finished
    assert not out.exists()
