"""Open stretches of a fitted rectangle's walls: where the sonar looked through them.

A rectangle fitted to a space that is no rectangle closes it across its open ends: a
corridor that runs on out of the sonars' reach has no far wall to echo, and the fit puts
one where a few stray echoes or a jamb's edge lie. The wall loop's side sonar cannot tell
such a side (it never drives along it), but the beams that crossed the side's line can.
A beam square on to a wall (within the half beam of its normal) echoes from it at the
wall's range, specularly; one that reads much farther, or nothing though the wall is well
within range, crossed the line where no wall is. Along each wall, the beams are binned by
where their axes crossed the line; a run of bins that beams looked through and none
echoed at is an open stretch: a way on into the rest of the space (a frontier).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
import numpy.typing as npt

from core.mapper import WALLS, Space

FloatArray = npt.NDArray[np.float64]

#: Width of the bins along a wall that beams are counted in [m].
BIN = 0.2
#: A beam counts only within this angle of the wall's normal [rad]: inside the 15° half
#: beam, where a wall that is there always echoes.
SQUARE_ON = math.radians(12.0)
#: A beam looked through the wall when it read at least this much beyond its line [m] …
THROUGH = 0.5
#: … and echoed at it when it read within this of the line [m].
AT_WALL = 0.3
#: Bins left out at each end of a wall (its corners, where the next wall echoes) [m].
CORNER = 0.3
#: Narrowest open stretch kept [m]: wider than a door's jambs leave of a beam's footprint.
MIN_WIDTH = 1.0
#: Share of an open stretch's bins that beams looked through (no beam crossed the others).
MIN_THROUGH_SHARE = 0.5


class Rays(NamedTuple):
    """Sonar beams in the mapper's frame: where each left its transducer, its axis's
    direction and its range (``inf``: no echo)."""

    origins: FloatArray  # (N, 2) [m]
    angles: FloatArray  # (N,) [rad]
    ranges: FloatArray  # (N,) [m]


def open_stretches(space: Space, rays: Rays, max_range: float) -> list[tuple[str, float, float]]:
    """The stretches of ``space``'s walls that beams from inside it looked through.

    Parameters
    ----------
    space : Space
        The fitted rectangle.
    rays : Rays
        The beams fired in the space, seen from the pose estimate of their firing.
    max_range : float, m
        The sonars' reach: a beam that read nothing looked through a wall only if the wall
        lies at least :data:`THROUGH` nearer.

    Returns
    -------
    list of (wall, offset along it, width)
        One per run of bins, at least :data:`MIN_WIDTH` wide, in which no beam echoed at the
        wall and beams looked through at least :data:`MIN_THROUGH_SHARE` of the bins (the
        others none crossed).
    """
    if len(rays.ranges) == 0:
        return []
    local = space.local(rays.origins)
    half = (space.width / 2, space.height / 2)
    inside = (np.abs(local[:, 0]) < half[0]) & (np.abs(local[:, 1]) < half[1])
    turn = rays.angles - space.theta
    dirs = np.stack([np.cos(turn), np.sin(turn)], axis=1)
    reach = np.where(np.isfinite(rays.ranges), rays.ranges, max_range)
    echoed = np.isfinite(rays.ranges)
    out: list[tuple[str, float, float]] = []
    for wall in WALLS:
        axis = 0 if wall in ("left", "right") else 1
        sign = 1.0 if wall in ("right", "top") else -1.0
        line = sign * half[axis]
        along_axis = 1 - axis
        length = 2 * half[along_axis]
        usable = length - 2 * CORNER
        if usable < MIN_WIDTH:
            continue
        toward = sign * dirs[:, axis]
        square = toward >= math.cos(SQUARE_ON)
        t = np.zeros(len(reach))
        t[square] = (line - local[square, axis]) / dirs[square, axis]
        ok = inside & square & (t > 0) & (t < max_range - THROUGH)
        cross = np.where(ok, local[:, along_axis] + t * dirs[:, along_axis], 0.0)
        ok &= np.abs(cross) < half[along_axis] - CORNER
        through = ok & (reach > t + THROUGH)
        at_wall = ok & echoed & (np.abs(reach - t) < AT_WALL)
        n_bins = int(usable // BIN)
        if n_bins < 1:
            continue
        start = -usable / 2
        bins_of = np.clip(((cross - start) / BIN).astype(np.int64, copy=False), 0, n_bins - 1)
        seen_through = np.bincount(bins_of[through], minlength=n_bins) > 0
        hit = np.bincount(bins_of[at_wall], minlength=n_bins) > 0
        k = 0
        while k < n_bins:
            if hit[k]:
                k += 1
                continue
            j = k
            while j < n_bins and not hit[j]:
                j += 1
            width = (j - k) * BIN
            if width >= MIN_WIDTH and seen_through[k:j].mean() >= MIN_THROUGH_SHARE:
                out.append((wall, float(start + (k + j) * BIN / 2), float(width)))
            k = j
    return out
