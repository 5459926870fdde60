"""``roomgraph eval``: explore worlds with several seeds, score the maps, write a report.

::

    roomgraph eval WORLD... [--seeds N] [--first-seed S] [--workers K] [--cluster ADDRESS]
                   [--out DIR] [--max-events E] [--odometry-noise K] [--sonar-noise F]
                   [--no-pose-correction] [--no-anchors] [--open-ends]

WORLD is a built-in plan's name, a floor-plan JSON or a ``map_server`` YAML. The runs go to a
local process pool of K workers (default: one per CPU), or with ``--cluster`` to a Dask
scheduler (``tcp://host:8786``; ``local`` starts a local Dask cluster of K workers). DIR
(default ``roomgraph-eval``) receives ``report.md``, ``metrics.csv``, ``metrics.json`` and
``figures/`` (:mod:`core.evaluation`). Progress goes to stderr: a bar redrawn in place when
stderr is a terminal, otherwise one line per finished run; then one summary line. A WORLD
that is neither a file nor a built-in plan is refused before anything runs (status 2); a
file that does not load is an error row in the report, not a failure of the command.

The runs use seeds S … S+N−1 (S default 0). The last five options change how every run
explores, for an ablation: ``--odometry-noise 0`` gives perfect wheels, ``2`` twice the default
Pioneer-like errors; ``--sonar-noise`` is the range noise as a fraction of the range (0.01);
``--open-ends`` takes the stretches of a space's walls its beams looked through for ways on
(:attr:`core.explorer.ExploreOptions.open_ends`); the report says what was changed, and
``roomgraph compare`` weighs it against a run of the defaults.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import IO, Any

from core.compare import SAMPLES, compare, comparison_markdown, load_eval, load_settings
from core.evaluation import MAX_FIRST_SEED, MAX_SEEDS, RunResult, check_settings, evaluate
from core.floorplan import builtin_names
from core.validate import whole_number

#: Width of the progress bar, in characters between the brackets.
BAR_WIDTH = 30


def progress_printer(stream: IO[str] | None = None) -> Callable[[int, int, RunResult], None]:
    """A progress callback for :func:`core.evaluation.evaluate` that writes to ``stream``.

    Parameters
    ----------
    stream : text stream, optional
        Default ``sys.stderr`` (looked up on each call).

    Returns
    -------
    callable
        ``(done, total, result)``: on a terminal, redraws ``\\r[#####     ] 12/36`` and ends
        the line after the last run; otherwise writes ``[12/36] WORLD seed S: ok`` (or the
        error) on a line of its own.
    """

    def report(done: int, total: int, result: RunResult) -> None:
        out = sys.stderr if stream is None else stream
        tty = bool(getattr(out, "isatty", lambda: False)())
        if tty:
            filled = BAR_WIDTH * done // max(total, 1)
            bar = "#" * filled + " " * (BAR_WIDTH - filled)
            out.write(f"\r[{bar}] {done}/{total}")
            if done == total:
                out.write("\n")
        else:
            row = result.row
            if result.ok:
                what = f"ok, {row['events']} events, {'finished' if row['finished'] else 'budget'}"
            else:
                what = f"error: {result.error}"
            out.write(f"[{done}/{total}] {row['name']} seed {result.seed}: {what}\n")
        out.flush()

    return report


#: The exploration settings the command line takes a number for, and their flags.
_SETTING_FLAGS = {"odometry_noise": "--odometry-noise", "sonar_noise": "--sonar-noise"}


def settings_from(args: argparse.Namespace) -> dict[str, Any]:
    """The exploration settings the command line changes (:data:`core.evaluation.SETTINGS`).

    Raises
    ------
    ValueError
        A value out of its range (:func:`core.evaluation.check_settings`), naming the flag.
    """
    settings: dict[str, Any] = {
        name: float(getattr(args, name))
        for name in _SETTING_FLAGS
        if getattr(args, name, None) is not None
    }
    if args.no_pose_correction:
        settings["pose_correction"] = False
    if args.no_anchors:
        settings["anchors"] = False
    if args.open_ends:
        settings["open_ends"] = True
    try:
        check_settings(settings)
    except ValueError as exc:
        message = str(exc)
        for name, flag in _SETTING_FLAGS.items():
            message = message.replace(name, flag)
        raise ValueError(message) from None
    return settings


def run_eval(args: argparse.Namespace) -> int:
    """Run ``roomgraph eval`` with parsed arguments; returns the exit status: 0, or 1 when
    every run failed (the report says why).

    Raises
    ------
    ValueError
        Bad arguments (one sentence: what is wrong), a cluster that cannot be reached, or a
        report that cannot be written.
    """
    whole_number(args.seeds, "--seeds", 1, MAX_SEEDS)
    if args.workers is not None and args.workers < 1:
        raise ValueError(f"--workers must be a whole number >= 1, got {args.workers}")
    if args.max_events is not None and args.max_events < 1:
        raise ValueError(f"--max-events must be a whole number >= 1, got {args.max_events}")
    whole_number(args.first_seed, "--first-seed", 0, MAX_FIRST_SEED)
    settings = settings_from(args)
    if args.cluster is not None and not args.cluster.strip():
        raise ValueError("--cluster needs a scheduler address (tcp://host:8786) or 'local'")
    out = Path(args.out)
    if out.exists() and not out.is_dir():
        raise ValueError(f"--out {out} exists and is not a folder")
    worlds = list(dict.fromkeys(args.world))  # a world named twice is run once
    # A name that is no world at all is a mistyped argument: said now, nothing run. A world
    # that is there but does not load is a row of the report, and the batch goes on.
    missing = [w for w in worlds if w not in builtin_names() and not Path(w).is_file()]
    if missing:
        raise ValueError(
            f"no such world: {', '.join(missing)} (neither a file nor a built-in plan: "
            f"{', '.join(builtin_names())})"
        )
    if len(worlds) < len(args.world):
        sys.stderr.write("roomgraph: eval: a world named more than once is run once\n")
    # The report's folder is made (and shown writable) before the runs, not after them.
    made = not out.exists()
    try:
        out.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryFile(dir=out):
            pass
    except OSError as exc:
        raise ValueError(f"cannot write the report to {out}: {exc.strerror or exc}") from None
    try:
        report = evaluate(
            worlds,
            seeds=args.seeds,
            workers=args.workers,
            cluster=args.cluster,
            out_dir=out,
            progress=progress_printer(),
            max_events=args.max_events,
            first_seed=args.first_seed,
            settings=settings,
        )
    except BaseException as exc:
        if made and out.is_dir() and not any(out.iterdir()):
            out.rmdir()
        if isinstance(exc, OSError):
            raise ValueError(f"cannot write the report to {out}: {exc}") from None
        raise
    failed = len(report.errors)
    sys.stderr.write(
        f"{len(report.runs)} runs of {len(report.worlds)} world(s) on {report.backend}, "
        f"{failed} failed; report in {out / 'report.md'}\n"
    )
    return 1 if failed and failed == len(report.runs) else 0


def add_eval_parser(
    subparsers: Any, error: Callable[[str], Exception] | None = None
) -> argparse.ArgumentParser:
    """Register ``eval`` on a ``roomgraph`` command line.

    Parameters
    ----------
    subparsers
        What ``ArgumentParser.add_subparsers`` returned.
    error : callable, optional
        Turns the message of a bad-input ``ValueError`` into the exception the command line
        reports (e.g. ``server.cli.UsageError``); default: let the ``ValueError`` through.

    Returns
    -------
    argparse.ArgumentParser
        The ``eval`` parser; its ``run`` default is the handler.
    """
    parser: argparse.ArgumentParser = subparsers.add_parser(
        "eval", help="explore worlds with several seeds and write a report with metrics"
    )
    parser.add_argument(
        "world", nargs="+", help="built-in plan names, floor-plan JSON or map YAML files"
    )
    parser.add_argument("--seeds", type=int, default=3, help="runs per world (3)")
    parser.add_argument(
        "--first-seed",
        type=int,
        default=0,
        metavar="S",
        help="the runs' seeds are S…S+N-1 (0)",
    )
    parser.add_argument(
        "--workers", type=int, default=None, help="local worker processes (one per CPU)"
    )
    parser.add_argument(
        "--cluster",
        default=None,
        metavar="ADDRESS",
        help="run on this Dask scheduler (tcp://host:8786), or 'local' for a local Dask cluster",
    )
    parser.add_argument("--out", default="roomgraph-eval", help="report folder (roomgraph-eval)")
    parser.add_argument(
        "--max-events", type=int, default=None, help="step budget of each run (the default's)"
    )
    ablation = parser.add_argument_group(
        "exploration settings", "change how every run explores (an ablation; default: none)"
    )
    ablation.add_argument(
        "--odometry-noise",
        type=float,
        default=None,
        metavar="K",
        help="scale on every odometry error (0: perfect wheels; 1 is the default)",
    )
    ablation.add_argument(
        "--sonar-noise",
        type=float,
        default=None,
        metavar="F",
        help="range noise as a fraction of the range (0.01)",
    )
    ablation.add_argument(
        "--no-pose-correction", action="store_true", help="odometry only, no correction"
    )
    ablation.add_argument("--no-anchors", action="store_true", help="place spaces by odometry")
    ablation.add_argument(
        "--open-ends",
        action="store_true",
        help="take the stretches of a space's walls its sonar looked through for ways on",
    )

    def handler(args: argparse.Namespace) -> int:
        try:
            return run_eval(args)
        except ValueError as exc:
            if error is None:
                raise
            raise error(str(exc)) from None

    parser.set_defaults(run=handler)
    return parser


def run_compare(args: argparse.Namespace) -> int:
    """Run ``roomgraph compare``: the table on stdout, status 0.

    Raises
    ------
    ValueError
        An evaluation that does not load, or two with no run in common (one sentence).
    """
    before, after = load_eval(args.before), load_eval(args.after)
    result = compare(before, after, samples=args.samples, seed=args.seed)
    settings = (load_settings(args.before), load_settings(args.after))
    sys.stdout.write(comparison_markdown(result, settings))
    return 0


def add_compare_parser(
    subparsers: Any, error: Callable[[str], Exception] | None = None
) -> argparse.ArgumentParser:
    """Register ``compare`` on a ``roomgraph`` command line (``error`` as for
    :func:`add_eval_parser`)."""
    parser: argparse.ArgumentParser = subparsers.add_parser(
        "compare",
        help="compare two eval outputs run by run, with bootstrap intervals over seeds",
    )
    parser.add_argument("before", help="an eval output folder, or its metrics.json")
    parser.add_argument("after", help="another, with runs of the same worlds and seeds")
    parser.add_argument("--samples", type=int, default=SAMPLES, help=f"bootstrap draws ({SAMPLES})")
    parser.add_argument("--seed", type=int, default=0, help="seed of the draws (0)")

    def handler(args: argparse.Namespace) -> int:
        try:
            return run_compare(args)
        except ValueError as exc:
            if error is None:
                raise
            raise error(f"compare: {exc}") from None

    parser.set_defaults(run=handler)
    return parser
