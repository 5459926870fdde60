"""The ``roomgraph`` command line (SPEC §6).

This module is the program's composition root: the one place allowed to reach every layer
(``serve`` starts the service and the viewer). Errors in what the user typed or gave end as one
sentence on stderr and exit status 2.
"""

from __future__ import annotations

import argparse
import csv
import importlib.metadata
import json
import math
import os
import re
import socket
import sqlite3
import sys
import time
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import numpy.typing as npt

from core.explorer import ExploreOptions
from core.exports import write_atomic
from core.hough import fit_rectangle, grid_for
from core.metrics import score_map
from core.robot import ROBOT_RADIUS
from core.scenario import Scenario, load_scenario
from core.validate import read_limited
from server.eval_cli import add_compare_parser, add_eval_parser

EXIT_BAD_INPUT = 2
#: Stopped by Ctrl-C (SIGINT), as a shell reports it: 128 + the signal's number.
EXIT_INTERRUPTED = 130


class UsageError(Exception):
    """Bad input from the user: reported as one sentence, exit status 2."""


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # type: ignore[override]
        raise UsageError(f"{self.prog}: {message}")


#: A decimal number as a CSV cell holds one (no ``1_0``, ``0x1`` or ``nan``).
_NUMBER = re.compile(r"[+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?")
#: A header cell: a column's name.
_NAME = re.compile(r"[A-Za-z_][\w .\[\]()-]*")


def read_points_csv(path: Path) -> npt.NDArray[np.float64]:
    """Points from a CSV of ``x,y`` rows [m]; a first row of column names is skipped, and
    so are blank rows and rows starting with ``#``.

    Raises
    ------
    UsageError
        The file cannot be read, a row does not hold two decimal numbers (and nothing
        more), or it holds no point.
    """
    try:
        text = read_limited(path).decode("utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise UsageError(f"cannot read {path}: {exc}") from None
    rows: list[tuple[float, float]] = []
    for number, row in enumerate(csv.reader(text.splitlines()), start=1):
        cells = [c.strip() for c in row]
        if not any(cells) or cells[0].startswith("#"):
            continue
        while cells and not cells[-1]:
            cells.pop()  # a trailing comma
        if len(cells) != 2:
            raise UsageError(f"{path}:{number}: expected two columns x,y, got {row!r}")
        if number == 1 and not rows and all(_NAME.fullmatch(c) for c in cells):
            continue  # a header
        if not all(_NUMBER.fullmatch(c) for c in cells):
            if any(c.lower() in ("nan", "inf", "-inf", "+inf", "infinity") for c in cells):
                raise UsageError(f"{path}:{number}: x,y must be finite, got {row!r}")
            raise UsageError(f"{path}:{number}: x,y must be numbers, got {row!r}")
        x, y = float(cells[0]), float(cells[1])
        if not (math.isfinite(x) and math.isfinite(y)):
            raise UsageError(f"{path}:{number}: x,y must be finite, got {row!r}")
        rows.append((x, y))
    if not rows:
        raise UsageError(f"{path}: no points in the file")
    return np.asarray(rows, dtype=np.float64)


def _fit(args: argparse.Namespace) -> int:
    points = read_points_csv(Path(args.points))
    try:
        grid = grid_for(
            points,
            cell=args.cell,
            theta_step_deg=args.theta_step,
            theta_max_deg=args.theta_max,
            width_min=args.width_min,
            width_max=args.width_max,
            width_step=args.width_step,
            height_min=args.height_min,
            height_max=args.height_max,
            height_step=args.height_step,
            band=args.band,
        )
        fit = fit_rectangle(points, grid)
    except ValueError as exc:
        raise UsageError(str(exc)) from None
    if args.canonical:
        fit = fit.canonical()
    json.dump({**fit.to_dict(), "grid": grid.to_dict()}, sys.stdout, indent=2)
    sys.stdout.write("\n")
    return 0


def load_world(world: str, robot_radius: float = ROBOT_RADIUS) -> Scenario:
    """The world named by ``world``: a built-in plan, a floor-plan JSON or a map YAML.

    Raises
    ------
    UsageError
        No such plan or file, or a plan or map that breaks the rules (every problem listed).
    """
    try:
        return load_scenario(world, robot_radius)
    except ValueError as exc:  # PlanError among them: its message lists every problem
        raise UsageError(str(exc)) from None


def _explore(args: argparse.Namespace) -> int:
    if args.seed < 0:
        raise UsageError(f"--seed must be a whole number >= 0, got {args.seed}")
    loaded = load_world(args.world)
    try:
        options = ExploreOptions(
            seed=args.seed,
            anchors=not args.no_anchors,
            pose_correction=not args.no_pose_correction,
            open_ends=args.open_ends,
        )
        explorer = loaded.explorer(options)
    except ValueError as exc:
        raise UsageError(f"{args.world}: {exc}") from None
    start = time.process_time()
    events = explorer.run()
    cpu = time.process_time() - start
    result = explorer.map_dict()
    text = json.dumps(result, allow_nan=False, separators=(",", ":"))
    if args.out:
        out = Path(args.out)
        try:
            write_atomic(out, (text + "\n").encode("utf-8"))
        except OSError as exc:
            raise UsageError(f"cannot write {out}: {exc.strerror or exc}") from None
    else:
        sys.stdout.write(text + "\n")
    errors = explorer.pose_errors()
    if loaded.truth is not None:
        score = score_map(result, loaded.truth)
        centre, traced = score.mean_centre_error, score.mean_traced_centre_error
        found = (
            f"{_count(len(result['rooms']), 'room')} mapped, {len(score.matched)} of "
            f"{_count(loaded.truth.n_rooms, 'true room')} matched ({len(score.entered)} "
            "entered); "
            f"{_count(len(result['passages']), 'passage')}, {len(score.door_matches)} of "
            f"{_count(loaded.truth.n_doors, 'true door')} matched; mean "
            f"centre error {'n/a' if centre is None else f'{centre:.2f} m'} (every room against "
            f"the one it was mapped in: {'n/a' if traced is None else f'{traced:.2f} m'})"
        )
    else:
        found = (
            f"{_count(len(result['rooms']), 'room')} mapped, "
            f"{_count(len(result['passages']), 'passage')} (no truth)"
        )
    sys.stderr.write(
        f"{loaded.name}: {found}, final pose error {errors['corrected']:.2f} m (odometry "
        f"{errors['odometry']:.2f} m), {events} events in {cpu:.1f} s CPU ({explorer.reason})\n"
    )
    return 0


def _count(n: int, what: str) -> str:
    """``1 room``, ``2 rooms``."""
    return f"{n} {what}{'' if n == 1 else 's'}"


def _serve(args: argparse.Namespace) -> int:
    from server.serve import serve
    from server.settings import Settings
    from web.viewer import viewer_hook

    try:  # options left out come from ROOMGRAPH_* variables, then from the defaults
        settings = Settings.from_env(
            host=args.host, port=args.port, viewer_port=args.viewer_port, db=args.db, maps=args.maps
        )
    except ValueError as exc:
        raise UsageError(f"serve: {exc}") from None
    if settings.maps is not None and not settings.maps.is_dir():
        raise UsageError(f"serve: --maps {settings.maps}: no such folder")
    _check_db(settings.db)
    _check_ports(settings.host, settings.port, settings.viewer_port)
    return serve(settings, hooks=[viewer_hook])


def _check_db(db: Path) -> None:
    """The plan database can be made or opened at ``db`` (said now, not as a traceback)."""
    if db.is_dir():
        raise UsageError(f"serve: --db {db} is a folder; give the database file's path")
    try:
        db.parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise UsageError(f"serve: --db {db}: cannot make its folder: {exc.strerror}") from None
    if not os.access(db.parent, os.W_OK | os.X_OK) or (db.exists() and not os.access(db, os.W_OK)):
        raise UsageError(f"serve: --db {db}: not writable")
    if db.exists():
        # Read only, so that a file that is some other database is left as it was.
        try:
            con = sqlite3.connect(f"{db.resolve().as_uri()}?mode=ro", uri=True)
            try:
                names = "SELECT name FROM sqlite_master WHERE type = 'table'"
                if "plans" in {row[0] for row in con.execute(names)}:
                    con.execute(
                        "SELECT id, name, body, revision, created, updated FROM plans LIMIT 1"
                    ).fetchall()
            finally:
                con.close()
        except sqlite3.Error as exc:
            raise UsageError(f"serve: --db {db}: not a roomgraph plan database ({exc})") from None


def _check_ports(host: str, port: int, viewer_port: int) -> None:
    """Both ports can be listened on at ``host``, and are not one port."""
    if port == viewer_port and port != 0:
        raise UsageError(f"serve: --port and --viewer-port are both {port}; give two ports")
    try:
        infos = socket.getaddrinfo(host, None, type=socket.SOCK_STREAM)
    except (socket.gaierror, UnicodeError) as exc:
        raise UsageError(f"serve: --host {host!r} is no address to listen on ({exc})") from None
    family, *_, address = infos[0]
    for flag, number in (("--port", port), ("--viewer-port", viewer_port)):
        with socket.socket(family, socket.SOCK_STREAM) as probe:
            probe.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
            try:
                probe.bind((address[0], number, *address[2:]))
            except OSError as exc:
                raise UsageError(
                    f"serve: {flag} {number} on {host}: {exc.strerror or exc}"
                ) from None


def _version() -> str:
    try:
        return importlib.metadata.version("roomgraph")
    except importlib.metadata.PackageNotFoundError:  # run from a source tree, not installed
        return "(not installed)"


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of every subcommand."""
    parser = _Parser(
        prog="roomgraph",
        description="Hybrid metric-topological SLAM with sonar: fit rooms, explore floors, "
        "evaluate maps, serve the API and the 3-D viewer.",
    )
    parser.add_argument("--version", action="version", version=f"roomgraph {_version()}")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)

    fit = sub.add_parser("fit", help="fit a rectangle to a CSV of x,y points [m]")
    fit.add_argument("points", help="CSV file of x,y rows in metres")
    fit.add_argument("--cell", type=float, default=0.05, help="cell size s [m] (0.05)")
    fit.add_argument("--theta-step", type=float, default=1.0, help="orientation step [deg] (1)")
    fit.add_argument("--theta-max", type=float, default=90.0, help="orientation span [deg] (90)")
    for axis in ("width", "height"):
        fit.add_argument(f"--{axis}-min", type=float, help=f"smallest {axis} [m] (4 cells)")
        fit.add_argument(f"--{axis}-max", type=float, help=f"largest {axis} [m] (the extent)")
        fit.add_argument(f"--{axis}-step", type=float, help=f"{axis} step [m] (one cell)")
    fit.add_argument("--band", type=int, default=0, help="side tolerance [cells] (0: exact)")
    fit.add_argument(
        "--canonical", action="store_true", help="report theta in (-45, 45] deg, sides swapped"
    )
    fit.set_defaults(run=_fit)

    explore = sub.add_parser("explore", help="explore a world and write its map JSON")
    explore.add_argument(
        "world", help="a built-in plan's name, a floor-plan JSON file or a map_server YAML"
    )
    explore.add_argument("--seed", type=int, default=0, help="random seed (0)")
    explore.add_argument("--no-anchors", action="store_true", help="place spaces by odometry")
    explore.add_argument("--no-pose-correction", action="store_true", help="odometry only")
    explore.add_argument(
        "--open-ends",
        action="store_true",
        help="take the stretches of a space's walls its sonar looked through for ways on",
    )
    explore.add_argument("--out", help="write the map here instead of stdout")
    explore.set_defaults(run=_explore)

    serve = sub.add_parser("serve", help="start the HTTP service and the 3-D viewer")
    serve.add_argument("--host", help="address to bind (127.0.0.1; ROOMGRAPH_HOST)")
    serve.add_argument("--port", type=int, help="HTTP port (8000; ROOMGRAPH_PORT)")
    serve.add_argument(
        "--viewer-port", type=int, help="3-D viewer port (8080; ROOMGRAPH_VIEWER_PORT)"
    )
    serve.add_argument("--db", type=Path, default=None, help="plan database (SQLite) path")
    serve.add_argument(
        "--maps",
        type=Path,
        default=None,
        help="folder of occupancy-map worlds (map_server YAML) to offer beside the plans "
        "(ROOMGRAPH_MAPS)",
    )
    serve.set_defaults(run=_serve)

    add_eval_parser(sub, UsageError)
    add_compare_parser(sub, UsageError)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; returns the exit status."""
    try:
        args = build_parser().parse_args(argv)
        status: int = args.run(args)
    except UsageError as exc:
        message = str(exc)
        prefix = "" if message.startswith("roomgraph") else "roomgraph: "
        sys.stderr.write(f"{prefix}{message}\n")
        return EXIT_BAD_INPUT
    except BrokenPipeError:
        # The reader went away (``| head``): nothing more to say, and nothing to flush at exit.
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 1
    except KeyboardInterrupt:
        sys.stderr.write("roomgraph: interrupted\n")
        return EXIT_INTERRUPTED
    return status


if __name__ == "__main__":
    raise SystemExit(main())
