"""Two evaluations compared run by run: what a change did, beside the spread from seed to seed.

An exploration is chaotic: a degree of heading or a few centimetres early in a run move every
later choice, and one floor's recall moves by tenths from one seed to the next. A change to
the explorer is then told from chance only over many runs, and best by pairs: the same world
and seed explored before and after the change.

:func:`compare` pairs the runs of two ``roomgraph eval`` outputs (``metrics.json``) by world
name and seed, and pools each metric as the evaluation does, sums over sums:

* room recall: rooms matched / true rooms;
* room precision: rooms matched / map rooms scored;
* door recall: doors matched / true doors;
* entered: true rooms the robot entered / true rooms.

Beside each pooled change stands a 95 % interval from a paired bootstrap: the seeds of each
world are drawn again with replacement (the same draw for both evaluations), and the change is
pooled over the draw, :data:`SAMPLES` times. An interval that holds zero is a change the seeds
at hand cannot tell from chance; one that leaves zero out still does so by chance once in
twenty, and a table of many worlds and metrics holds several intervals.

Runs that are in one evaluation only, or failed in either, are left out and counted.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from core.evaluation import EVAL_FORMAT, settings_text
from core.validate import whole_number

#: The pooled metrics: (name, numerator field, denominator field) of the rows.
METRICS = (
    ("room R", "rooms_matched", "truth_rooms"),
    ("room P", "rooms_matched", "map_rooms_scored"),
    ("door R", "doors_matched", "truth_doors"),
    ("entered", "rooms_entered", "truth_rooms"),
)
#: Bootstrap draws behind each interval, and the most a comparison takes.
SAMPLES = 2000
MAX_SAMPLES = 100_000
#: Share of the draws the interval leaves out, half at either end.
ALPHA = 0.05

Run = tuple[str, int]


@dataclass(frozen=True)
class Change:
    """One metric before and after, pooled over the paired runs.

    ``low`` and ``high`` bound the 95 % paired-bootstrap interval of ``after − before``;
    every field is ``None`` where the runs hold nothing to pool (no true door, say).
    """

    metric: str
    before: float | None
    after: float | None
    low: float | None
    high: float | None
    #: The 95 % intervals of ``before`` and of ``after`` themselves, from the same draws.
    before_interval: tuple[float, float] | None = None
    after_interval: tuple[float, float] | None = None

    @property
    def change(self) -> float | None:
        if self.before is None or self.after is None:
            return None
        return self.after - self.before


@dataclass(frozen=True)
class Comparison:
    """Per world (in the first evaluation's order) and pooled over every paired run."""

    worlds: tuple[tuple[str, int, tuple[Change, ...]], ...]
    pooled: tuple[Change, ...]
    runs: int
    left_out: int


def _eval_doc(path: str | Path) -> tuple[Path, dict[str, Any]]:
    """The ``metrics.json`` of an evaluation (a folder or the file) and its parsed content."""
    p = Path(path)
    file = p / "metrics.json" if p.is_dir() else p
    if not file.is_file():
        where = f"no metrics.json in {p}" if p.is_dir() else f"no such file: {p}"
        raise ValueError(f"{where} (give a roomgraph eval folder or its metrics.json)")
    try:
        doc = json.loads(file.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise ValueError(f"{file}: not readable as JSON ({exc})") from None
    if not isinstance(doc, dict) or doc.get("format") != EVAL_FORMAT:
        raise ValueError(f"{file}: not the metrics of a roomgraph eval (format {EVAL_FORMAT})")
    return file, doc


def load_settings(path: str | Path) -> dict[str, Any]:
    """The exploration settings an evaluation changed from the defaults (``{}`` for none, and
    for an evaluation written before they were recorded).

    Raises
    ------
    ValueError
        As :func:`load_eval`, or ``settings`` not an object.
    """
    file, doc = _eval_doc(path)
    settings = doc.get("settings", {})
    if not isinstance(settings, dict):
        raise ValueError(f"{file}: settings must be an object")
    return settings


def load_eval(path: str | Path) -> dict[Run, dict[str, Any]]:
    """The runs of an evaluation: (world name, seed) → its row.

    Parameters
    ----------
    path : str or Path
        A ``roomgraph eval`` output folder, or its ``metrics.json``.

    Raises
    ------
    ValueError
        No such file, not JSON, not an evaluation's metrics, or a run named twice.
    """
    file, doc = _eval_doc(path)
    runs = doc.get("runs")
    if not isinstance(runs, list):
        raise ValueError(f"{file}: runs must be a list")
    out: dict[Run, dict[str, Any]] = {}
    for k, row in enumerate(runs):
        if not isinstance(row, dict):
            raise ValueError(f"{file}: runs[{k}] must be an object")
        name, seed = row.get("name"), row.get("seed")
        if not isinstance(name, str) or not isinstance(seed, int) or isinstance(seed, bool):
            raise ValueError(f"{file}: runs[{k}] needs a name (string) and a seed (integer)")
        if (name, seed) in out:
            raise ValueError(f"{file}: runs[{k}]: {name} seed {seed} is there twice")
        out[(name, seed)] = row
    return out


def _counts(row: Mapping[str, Any]) -> list[float]:
    """Numerator and denominator of every metric, in :data:`METRICS` order (0 for None)."""
    values: list[float] = []
    for _, num, den in METRICS:
        for field in (num, den):
            value = row.get(field)
            values.append(float(value) if isinstance(value, int | float) else 0.0)
    return values


def _ratios(sums: np.ndarray) -> np.ndarray:
    """Ratios from summed counts: (..., 2·len(METRICS)) → (..., len(METRICS)), NaN for 0/0."""
    num, den = sums[..., 0::2], sums[..., 1::2]
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(den > 0, num / np.where(den > 0, den, 1.0), np.nan)


def _changes(before: np.ndarray, after: np.ndarray, draws: np.ndarray) -> tuple[Change, ...]:
    """Pooled changes of runs (rows of counts); ``draws``: (samples, runs) resampled indices."""
    b, a = _ratios(before.sum(axis=0)), _ratios(after.sum(axis=0))
    drawn_b, drawn_a = _ratios(before[draws].sum(axis=1)), _ratios(after[draws].sum(axis=1))
    out = []
    for k, (name, _, _) in enumerate(METRICS):
        lo = hi = None
        if math.isfinite(b[k]) and math.isfinite(a[k]):
            lo, hi = _interval(drawn_a[:, k] - drawn_b[:, k]) or (None, None)
        levels = [_interval(drawn[:, k]) for drawn in (drawn_b, drawn_a)]
        out.append(
            Change(
                name,
                float(b[k]) if math.isfinite(b[k]) else None,
                float(a[k]) if math.isfinite(a[k]) else None,
                lo,
                hi,
                *levels,
            )
        )
    return tuple(out)


def _interval(values: np.ndarray) -> tuple[float, float] | None:
    """The central 1 − :data:`ALPHA` of the finite ``values``; None if there are none."""
    finite = values[np.isfinite(values)]
    if not len(finite):
        return None
    lo, hi = np.quantile(finite, [ALPHA / 2, 1 - ALPHA / 2])
    return float(lo), float(hi)


def compare(
    before: Mapping[Run, Mapping[str, Any]],
    after: Mapping[Run, Mapping[str, Any]],
    *,
    samples: int = SAMPLES,
    seed: int = 0,
) -> Comparison:
    """Pair the runs of two evaluations (:func:`load_eval`) and pool each metric's change.

    Parameters
    ----------
    before, after : mapping
        (world name, seed) → row, as :func:`load_eval` returns.
    samples : int
        Bootstrap draws, 100 to :data:`MAX_SAMPLES`.
    seed : int
        Seed of the draws: the same inputs give the same intervals.

    Raises
    ------
    ValueError
        ``samples`` out of range, or no run explored without error in both.
    """
    whole_number(samples, "samples", 100, MAX_SAMPLES)
    ok = {
        run
        for run in before
        if run in after and before[run].get("status") == "ok" and after[run].get("status") == "ok"
    }
    if not ok:
        raise ValueError(
            "the two evaluations have no run in common that went without error (runs pair "
            "by world name and seed)"
        )
    left_out = len(set(before) | set(after)) - len(ok)
    paired = {name for name, _ in ok}
    names = list(dict.fromkeys(name for name, _ in before if name in paired))
    rng = np.random.default_rng(seed)
    worlds = []
    all_b, all_a, all_draws, offset = [], [], [], 0
    for name in names:
        seeds = sorted(s for n, s in ok if n == name)
        b = np.array([_counts(before[(name, s)]) for s in seeds])
        a = np.array([_counts(after[(name, s)]) for s in seeds])
        draws = rng.integers(0, len(seeds), size=(samples, len(seeds)))
        worlds.append((name, len(seeds), _changes(b, a, draws)))
        all_b.append(b)
        all_a.append(a)
        all_draws.append(draws + offset)
        offset += len(seeds)
    pooled = _changes(np.concatenate(all_b), np.concatenate(all_a), np.hstack(all_draws))
    return Comparison(tuple(worlds), pooled, len(ok), left_out)


def _cell(value: float | None, signed: bool = False) -> str:
    if value is None:
        return "–"
    return f"{value:+.3f}" if signed else f"{value:.3f}"


def _row(label: str, runs: int, changes: Sequence[Change]) -> str:
    cells = []
    for c in changes:
        interval = (
            ""
            if c.low is None or c.high is None
            else f" [{_cell(c.low, True)}, {_cell(c.high, True)}]"
        )
        told = "" if c.low is None or c.high is None or c.low <= 0 <= c.high else " *"
        cells.append(
            f"{_cell(c.before)} → {_cell(c.after)} ({_cell(c.change, True)}{interval}){told}"
        )
    return f"| {label} | {runs} | " + " | ".join(cells) + " |"


def comparison_markdown(
    comparison: Comparison,
    settings: tuple[Mapping[str, Any], Mapping[str, Any]] | None = None,
) -> str:
    """The comparison as a markdown table: a row per world, then the pooled row.

    ``settings``, the exploration settings each evaluation changed (:func:`load_settings`),
    are said first when they differ."""
    head = "| world | runs | " + " | ".join(name for name, _, _ in METRICS) + " |"
    lines = []
    if settings is not None and dict(settings[0]) != dict(settings[1]):
        lines += [
            f"Exploration settings: before {settings_text(settings[0])}; "
            f"after {settings_text(settings[1])}.",
            "",
        ]
    lines += [
        "Before → after (change [95 % interval of the change, paired bootstrap over seeds]); "
        "* where the interval leaves zero out.",
        "",
        head,
        "|" + "---|" * (len(METRICS) + 2),
    ]
    lines += [_row(name, runs, changes) for name, runs, changes in comparison.worlds]
    lines.append(_row("**all (pooled)**", comparison.runs, comparison.pooled))
    lines += [
        "",
        "Pooled, each evaluation on its own, with its 95 % interval (its seeds drawn again):",
        "",
        "| metric | before | after |",
        "|---|---|---|",
    ]
    for c in comparison.pooled:
        cells = [
            _cell(value) + ("" if span is None else f" [{_cell(span[0])}, {_cell(span[1])}]")
            for value, span in ((c.before, c.before_interval), (c.after, c.after_interval))
        ]
        lines.append(f"| {c.metric} | " + " | ".join(cells) + " |")
    if comparison.left_out:
        lines += [
            "",
            f"{comparison.left_out} run(s) left out: in one evaluation only, or failed in either.",
        ]
    return "\n".join(lines) + "\n"
