"""``roomgraph explore``: map JSON out, a summary line on stderr, status 2 for bad input."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from server.cli import main


def test_explore_writes_the_map_and_a_summary(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "map.json"
    assert main(["explore", "empty_room", "--seed", "3", "--out", str(out)]) == 0
    data = json.loads(out.read_text())
    assert data["format"] == "roomgraph.map/1" and len(data["rooms"]) >= 1
    assert data["options"]["seed"] == 3 and data["options"]["anchors"] is True
    err = capsys.readouterr().err.strip()
    assert "final pose error" in err and "\n" not in err
    rooms = len(data["rooms"])
    assert f"{rooms} room{'' if rooms == 1 else 's'} mapped" in err
    assert "of 1 true room matched (1 entered)" in err and "of 0 true doors matched" in err
    # The one room, matched, is also the room it was mapped in: both errors are the same.
    matched = err.split("mean centre error ")[1].split(" m")[0]
    assert f"the one it was mapped in: {matched} m" in err


def test_explore_to_stdout_without_correction(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["explore", "empty_room", "--no-pose-correction", "--no-anchors"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["options"]["pose_correction"] is False and data["options"]["anchors"] is False
    assert data["options"]["open_ends"] is False


def test_explore_with_open_ends(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["explore", "empty_room", "--open-ends"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["options"]["open_ends"] is True
    assert len(data["rooms"]) == 1  # a closed room: its beams looked through no wall


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["explore", "no_such_plan"], "not a built-in plan"),
        (["explore", "empty_room", "--seed", "-2"], "--seed must be"),
        (["explore", "empty_room", "--seed", "x"], "invalid int value"),
        (["explore", "BAD"], "rooms: a plan needs at least one room"),
        (["explore", "empty_room", "--out", "/nonexistent/dir/map.json"], "cannot write"),
    ],
)
def test_explore_bad_input(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], args: list[str], message: str
) -> None:
    if "BAD" in args:
        bad = tmp_path / "bad.json"
        bad.write_text('{"format": "roomgraph.floorplan/1", "name": "x", "rooms": []}')
        args = [str(bad) if a == "BAD" else a for a in args]
    assert main(args) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1


DATA = Path(__file__).resolve().parents[1].parent / "shared" / "data" / "ipa"


def test_explore_a_real_building_floor(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    floor = DATA / "office_f.yaml"
    if not floor.exists():
        if os.environ.get("CI"):
            pytest.fail(f"{floor} is missing: CI must have ../shared/data")
        pytest.skip(f"{floor} is not here (the shared data sits beside the repository)")
    out = tmp_path / "map.json"
    assert main(["explore", str(floor), "--out", str(out)]) == 0
    data = json.loads(out.read_text())
    assert len(data["rooms"]) >= 1 and data["stats"]["done"]
    err = capsys.readouterr().err
    assert "office_f" in err and "of" in err and "true" in err


def test_a_reader_that_hangs_up_gets_no_traceback() -> None:
    # The reader is gone before the map is written (``| head`` that has seen enough).
    with subprocess.Popen(
        [sys.executable, "-m", "server.cli", "explore", "empty_room"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
    ) as proc:
        assert proc.stdout is not None and proc.stderr is not None
        proc.stdout.close()
        err = proc.stderr.read().decode()
        assert proc.wait(60) == 1
    assert "Traceback" not in err and "BrokenPipe" not in err


def test_an_out_path_through_a_link_writes_the_link_target(tmp_path: Path) -> None:
    target = tmp_path / "maps" / "map.json"
    target.parent.mkdir()
    target.write_text("old")
    link = tmp_path / "latest.json"
    link.symlink_to(target)
    assert main(["explore", "empty_room", "--out", str(link)]) == 0
    assert link.is_symlink() and json.loads(target.read_text())["format"] == "roomgraph.map/1"


def test_a_start_with_no_room_for_the_robot_names_the_file_and_the_start(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    plan = {
        "format": "roomgraph.floorplan/1",
        "name": "tight",
        "rooms": [{"id": "r", "x": 0.0, "y": 0.0, "width": 8.0, "height": 6.0}],
        "start": {"x": -3.95, "y": 0.0},
    }
    path = tmp_path / "tight.json"
    path.write_text(json.dumps(plan))
    assert main(["explore", str(path)]) == 2
    err = capsys.readouterr().err
    assert f"{path}: start: a robot of radius" in err and err.count("\n") == 1
