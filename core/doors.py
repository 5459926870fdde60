"""Passage finding: openings in a wall seen by the side sonar while following it.

Driving along a wall at a set distance, the sonar facing the wall reads about that distance;
where the wall has an opening it reads much longer (a wall in the next space), or nothing at
all. A run of such readings long enough for a door is a passage: its centre and width along
the wall follow from where the run starts and ends.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt


@dataclass(frozen=True)
class Opening:
    """An interval [start, end] along a wall where the wall was not seen [m]."""

    start: float
    end: float

    @property
    def centre(self) -> float:
        """Middle of the opening along the wall [m]."""
        return (self.start + self.end) / 2

    @property
    def width(self) -> float:
        """Length of the opening along the wall [m]."""
        return self.end - self.start


def find_openings(
    along: npt.ArrayLike,
    ranges: npt.ArrayLike,
    expected: npt.ArrayLike,
    *,
    margin: float = 0.5,
    min_width: float = 0.45,
    max_gap: int = 1,
    core_margin: float | None = None,
) -> list[Opening]:
    """Openings in a wall from side readings taken while driving along it.

    Parameters
    ----------
    along : (N,) float, m
        Coordinate along the wall of each reading, increasing.
    ranges : (N,) float, m
        Measured ranges, ``inf`` (or NaN) for no echo.
    expected : (N,) float, m
        Range the wall would give at each sample.
    margin : float, m
        A reading this much longer than expected counts as open.
    min_width : float, m
        Shorter runs (a missed echo, a gap between samples) are not openings.
    max_gap : int
        Runs separated by at most this many closed samples are merged (a stray echo from a
        door jamb inside an opening).
    core_margin : float, m, optional
        When given, a run is an opening only if some reading in it is this much longer than
        expected, or has no echo: ``margin`` then only widens a clear opening to its edges,
        and a wall the robot drifts away from (ranges rising slowly past ``margin``) is none.

    Returns
    -------
    list of Opening
        Each run of open samples, widened by half a sample spacing at both ends.

    Raises
    ------
    ValueError
        Arrays of different lengths, or ``along`` not increasing.
    """
    s = np.asarray(along, dtype=np.float64)
    r = np.asarray(ranges, dtype=np.float64)
    e = np.asarray(expected, dtype=np.float64)
    if not (s.shape == r.shape == e.shape) or s.ndim != 1:
        raise ValueError(
            f"along, ranges and expected must be 1-D of one length, got {s.shape}, {r.shape}, "
            f"{e.shape}"
        )
    if len(s) < 2:
        return []
    if np.any(np.diff(s) <= 0):
        raise ValueError("along must be strictly increasing")
    open_ = ~np.isfinite(r) | (r > e + margin)
    runs: list[list[int]] = []
    i = 0
    while i < len(s):
        if not open_[i]:
            i += 1
            continue
        j = i
        while j + 1 < len(s) and open_[j + 1]:
            j += 1
        if runs and i - runs[-1][1] - 1 <= max_gap:
            runs[-1][1] = j
        else:
            runs.append([i, j])
        i = j + 1
    spacing = float(np.median(np.diff(s)))
    out = []
    clear = ~np.isfinite(r) | (r > e + (margin if core_margin is None else core_margin))
    for i, j in runs:
        if not clear[i : j + 1].any():
            continue
        start = s[i] - spacing / 2
        end = s[j] + spacing / 2
        if end - start >= min_width:
            out.append(Opening(float(start), float(end)))
    return out
