"""``roomgraph compare``: two real eval outputs compared run by run; status 2 for bad input."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from server.cli import main


@pytest.fixture(scope="module")
def evals(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path]:
    """An evaluation of empty_room, seeds 0-2, and its metrics as a changed explorer might
    leave them: seed 1's room no longer matched."""
    root = tmp_path_factory.mktemp("evals")
    before = root / "before"
    assert main(["eval", "empty_room", "--seeds", "3", "--workers", "1", "--out", str(before)]) == 0
    doc = json.loads((before / "metrics.json").read_text())
    doc["runs"][1]["rooms_matched"] = 0
    after = root / "after.json"
    after.write_text(json.dumps(doc))
    return before, after


def test_compare_prints_the_pooled_change(
    evals: tuple[Path, Path], capsys: pytest.CaptureFixture[str]
) -> None:
    before, after = evals
    assert main(["compare", str(before), str(after), "--samples", "300"]) == 0
    out = capsys.readouterr().out
    assert "| world | runs | room R | room P | door R | entered |" in out
    # 3 of 3 true rooms matched before, 2 after; the draw that leaves seed 1 out changes nothing.
    assert "| empty_room | 3 | 1.000 → 0.667 (-0.333 [-1.000, +0.000])" in out
    assert "| **all (pooled)** | 3 | 1.000 → 0.667" in out


def test_the_same_evaluation_twice_shows_no_change(
    evals: tuple[Path, Path], capsys: pytest.CaptureFixture[str]
) -> None:
    before, _ = evals
    assert main(["compare", str(before), str(before)]) == 0
    assert "1.000 → 1.000 (+0.000 [+0.000, +0.000])" in capsys.readouterr().out


def test_compare_says_what_an_ablation_changed(
    evals: tuple[Path, Path], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    before, _ = evals
    ablation = tmp_path / "perfect_wheels"
    argv = ["eval", "empty_room", "--seeds", "3", "--workers", "1", "--odometry-noise", "0"]
    assert main([*argv, "--out", str(ablation)]) == 0
    capsys.readouterr()
    assert main(["compare", str(before), str(ablation), "--samples", "200"]) == 0
    out = capsys.readouterr().out
    assert out.splitlines()[0] == (
        "Exploration settings: before the defaults; after odometry_noise 0.0."
    )
    assert "| empty_room | 3 | 1.000 → 1.000 (+0.000 [+0.000, +0.000])" in out
    # The same settings on both sides (the hand-edited copy keeps them): nothing said.
    assert main(["compare", str(before), str(before), "--samples", "200"]) == 0
    assert "Exploration settings" not in capsys.readouterr().out


@pytest.mark.parametrize(
    ("which", "message"),
    [
        ("missing", "no such file"),
        ("not_json", "not readable as JSON"),
        ("other", "no run in common"),
    ],
)
def test_compare_bad_input(
    evals: tuple[Path, Path],
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    which: str,
    message: str,
) -> None:
    before, _ = evals
    target = tmp_path / "metrics.json"
    if which == "not_json":
        target.write_text("[")
    elif which == "other":
        target.write_text(json.dumps({"format": "roomgraph.eval/1", "runs": []}))
    assert main(["compare", str(before), str(target)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("roomgraph: compare: ") and message in err and err.count("\n") == 1


def test_compare_refuses_too_few_samples(
    evals: tuple[Path, Path], capsys: pytest.CaptureFixture[str]
) -> None:
    before, after = evals
    assert main(["compare", str(before), str(after), "--samples", "5"]) == 2
    assert "samples must be a whole number from 100 to 100000" in capsys.readouterr().err
