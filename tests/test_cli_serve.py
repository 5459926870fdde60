"""``roomgraph serve``: what keeps it from starting is said in one sentence, status 2."""

from __future__ import annotations

import socket
import sqlite3
from pathlib import Path

import pytest

from server.cli import main


def serve(tmp_path: Path, *args: str) -> list[str]:
    return ["serve", "--db", str(tmp_path / "plans.sqlite3"), *args]


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--host", "999.1.1.1"], "--host '999.1.1.1' is no address to listen on"),
        (["--port", "18765", "--viewer-port", "18765"], "both 18765; give two ports"),
    ],
)
def test_bad_addresses_are_refused_before_anything_starts(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], args: list[str], message: str
) -> None:
    assert main(serve(tmp_path, *args)) == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err and err.count("\n") == 1


def test_a_port_in_use_is_named(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        port = taken.getsockname()[1]
        assert main(serve(tmp_path, "--port", "0", "--viewer-port", str(port))) == 2
    err = capsys.readouterr().err
    assert f"--viewer-port {port} on 127.0.0.1" in err and err.count("\n") == 1


def test_a_database_path_that_cannot_be_one_is_refused(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["serve", "--db", str(tmp_path)]) == 2
    assert "is a folder" in capsys.readouterr().err
    blocker = tmp_path / "file"
    blocker.write_text("")
    assert main(["serve", "--db", str(blocker / "plans.sqlite3")]) == 2
    assert "cannot make its folder" in capsys.readouterr().err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["file"]


def test_a_file_that_is_no_plan_database_is_refused_and_left_as_it_was(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    garbage = tmp_path / "garbage.db"
    garbage.write_bytes(bytes(range(256)) * 4)
    assert main(["serve", "--db", str(garbage)]) == 2
    err = capsys.readouterr().err
    assert "not a roomgraph plan database (file is not a database)" in err
    assert "Traceback" not in err and err.count("\n") == 1
    # Some other program's database, with a table of the same name.
    other = tmp_path / "other.db"
    with sqlite3.connect(other) as con:
        con.execute("CREATE TABLE plans (a INTEGER)")
    before = other.read_bytes()
    assert main(["serve", "--db", str(other)]) == 2
    err = capsys.readouterr().err
    assert "not a roomgraph plan database (no such column: id)" in err
    assert other.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["garbage.db", "other.db"]
