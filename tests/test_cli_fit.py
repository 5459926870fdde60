"""``roomgraph fit``: a CSV in, the fit as JSON out; bad input is one sentence and status 2."""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pytest

from server.cli import main, read_points_csv


def _write_square(path: Path) -> None:
    t = np.linspace(0.0, 1.0, 11)[:-1]
    sides = [
        (2 + 3 * t, np.full_like(t, 1.0)),
        (np.full_like(t, 5.0), 1 + 2 * t),
        (5 - 3 * t, np.full_like(t, 3.0)),
        (np.full_like(t, 2.0), 3 - 2 * t),
    ]
    rows = ["x,y"] + [
        f"{x + 0.012:.3f},{y + 0.013:.3f}" for xs, ys in sides for x, y in zip(xs, ys, strict=True)
    ]
    path.write_text("\n".join(rows) + "\n")


def test_fit_prints_the_rectangle(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    csv = tmp_path / "room.csv"
    _write_square(csv)
    assert main(["fit", str(csv), "--cell", "0.05", "--theta-step", "5", "--canonical"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["width"] == pytest.approx(3.0, abs=0.051)
    assert out["height"] == pytest.approx(2.0, abs=0.051)
    assert out["x"] == pytest.approx(3.512, abs=0.05) and out["y"] == pytest.approx(2.013, abs=0.05)
    assert out["theta"] == 0.0 and out["votes"] >= 40
    assert out["grid"]["cell"] == 0.05


@pytest.mark.parametrize(
    ("content", "args", "message"),
    [
        (None, [], "cannot read"),
        ("x,y\n", [], "no points"),
        ("x,y\n1,2\n3\n", [], ":3: expected two columns"),
        ("x,y\n1,2\n3,abc\n", [], ":3: x,y must be numbers"),
        ("0,0\n1,0\n1,1\n", [], "at least 4 points"),
        ("0,0\n1,0\n1,1\n0,1\n", ["--cell", "0"], "cell must be a positive"),
        ("0,0\n1,0\n1,1\n0,1\n", ["--cell", "0.03", "--width-min", "0.5"], "not a multiple"),
        ("0,0\n1,0\n1,1\n0,1\n", ["--cell", "abc"], "invalid float value"),
        ("0,0\n1,0\n1,nan\n0,1\n", [], r":3: x,y must be finite"),
        ("0,0\n2,0\n2,2\n0,2\n", ["--cell", "0.1", "--band", "30"], "band 30 cells reaches"),
        # Nothing is read other than it is written: no column dropped, no digit grouping, no
        # first row taken for a header unless it is names.
        ("0,0\n1,0,7\n1,1\n0,1\n", [], ":2: expected two columns"),
        ("0,0\n1_0,0\n1,1\n0,1\n", [], ":2: x,y must be numbers"),
        ("0x1,2\n1,0\n1,1\n0,1\n", [], ":1: x,y must be numbers"),
        ("0\x00,2\n1,0\n1,1\n0,1\n", [], ":1: x,y must be numbers"),
        # Values the search could not size or allocate: refused, as the HTTP API refuses them.
        ("0,0\n1,0\n1,1\n0,1\n", ["--cell", "5e-324"], r"cell must be in \[0.0001, 1000\]"),
        ("0,0\n1,0\n1,1\n0,1\n", ["--cell", "1e308"], "cell must be in"),
        ("0,0\n1,0\n1,1\n0,1\n", ["--width-max", "1e308"], "width_max must be at most"),
        ("0,0\n1,0\n1,1\n0,1\n", ["--width-step", "1e308"], "width_step must be at most"),
        ("0,0\n1,0\n1,1\n0,1\n", ["--height-step", "1e20"], "height_step must be at most"),
        ("0,0\n1e300,0\n1,1\n0,1\n", [], "the points span 1e[+]300 m"),
        # The span given is the one named.
        (
            "0,0\n1,0\n1,1\n0,1\n",
            ["--theta-max", "0.001", "--theta-step", "360"],
            "theta_max_deg=0.001 is less than half a step",
        ),
    ],
)
def test_bad_input_is_one_sentence_and_status_2(
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    content: str | None,
    args: list[str],
    message: str,
) -> None:
    csv = tmp_path / "points.csv"
    if content is not None:
        csv.write_text(content)
    assert main(["fit", str(csv), *args]) == 2
    captured = capsys.readouterr()
    assert captured.out == ""
    err = captured.err.strip()
    assert err.startswith("roomgraph") and "\n" not in err
    assert re.search(message, err)


def test_version_and_help_speak_plainly(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as info:
        main(["--version"])
    assert info.value.code == 0
    assert re.fullmatch(r"roomgraph \d+\.\d+\.\d+\n", capsys.readouterr().out)
    with pytest.raises(SystemExit):
        main(["--help"])
    out = capsys.readouterr().out
    assert "SLAM with sonar" in out and "``" not in out and "SPEC" not in out


@pytest.mark.skipif(not Path("/dev/zero").exists(), reason="no /dev/zero here")
@pytest.mark.parametrize("command", ["fit", "explore"])
def test_a_device_that_never_ends_is_refused_not_read_forever(
    capsys: pytest.CaptureFixture[str], command: str
) -> None:
    assert main([command, "/dev/zero"]) == 2
    err = capsys.readouterr().err
    assert "cannot read" in err and "more than 256 MiB" in err and "Traceback" not in err


def test_points_are_read_as_written(tmp_path: Path) -> None:
    path = tmp_path / "p.csv"
    path.write_text("X [m],Y [m]\n# a comment\n\n1.5,-2\n+.5,3e-1,\n-1E2, 7 \n")
    points = read_points_csv(path)
    assert points.tolist() == [[1.5, -2.0], [0.5, 0.3], [-100.0, 7.0]]
