"""What one sonar sweep from a standing robot says about the walls around it.

A wall seen by a sonar beam echoes at its perpendicular range for every beam whose cone holds
the wall's normal, so a sweep shows each wall as a *region of constant depth* (Leonard &
Durrant-Whyte): a valley of the range profile, flat for the beam width around the wall's
normal and rising on both sides, where a rough wall still echoes from the nearest point inside
the beam. The valley is symmetric about the normal whatever the noise, so its centre of
symmetry gives the wall's direction far better than the points on the beam axes do: those lie
on arcs, and a line through an arc can tilt by several degrees. A concave corner is a plateau
too, but a crest, not a valley (the walls on either side are nearer), so it is not taken.

:func:`square_on_walls` finds the walls of a sweep; :func:`sweep_axes` the orientation of
the rectangle they bound, modulo a quarter turn.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
import numpy.typing as npt

FloatArray = npt.NDArray[np.float64]

#: How far beyond the beam's half-width a rough wall's flank is modelled [rad].
FLANK = math.radians(25.0)
#: Range noise assumed by the valley's cost, as a fraction of the depth.
NOISE_FRAC = 0.02
#: Largest spread of wall directions (modulo a quarter turn) taken as one set of axes [rad].
AXES_TOLERANCE = math.radians(3.0)


class WallSighting(NamedTuple):
    """A wall seen square on from the sweep's spot."""

    bearing: float  #: direction of the wall's normal, in the sweep's frame [rad]
    depth: float  #: perpendicular range [m]
    readings: int  #: readings on its plateau (the beam width's worth for a clear wall)


def _wrap(a: FloatArray) -> FloatArray:
    return np.asarray((a + np.pi) % (2 * np.pi) - np.pi)


def square_on_walls(ranges: FloatArray, yaws: FloatArray, half_beam: float) -> list[WallSighting]:
    """The walls a full sweep sees square on, one per valley of its range profile.

    ``ranges`` [m] (NaN or inf for no echo) at beam directions ``yaws`` [rad], evenly spaced
    over a full turn; ``half_beam`` is the beam's half-width [rad]. Each valley's centre is
    found by fitting its shape (flat within ``half_beam`` of the normal, the nearest point
    within the beam beyond) over candidate centres a quarter of a step apart.
    """
    r = np.asarray(ranges, dtype=np.float64)
    yaw = np.asarray(yaws, dtype=np.float64)
    n = len(r)
    if n < 8:
        return []
    step = 2 * math.pi / n
    reach = half_beam + FLANK
    w = max(2, round(reach / step))
    finite = np.isfinite(r)
    if finite.sum() < 3:
        return []
    ring = np.where(finite, r, np.inf)
    # a running median of five damps single noisy readings before looking for valleys
    idx = (np.arange(n)[:, None] + np.arange(-2, 3)[None, :]) % n
    smooth = np.median(ring[idx], axis=1)
    window = (np.arange(n)[:, None] + np.arange(-w, w + 1)[None, :]) % n
    lowest = smooth[window].min(axis=1)
    minima = [k for k in range(n) if np.isfinite(smooth[k]) and smooth[k] <= lowest[k]]
    # one valley per flat bottom: keep the first of minima closer than the window
    valleys: list[int] = []
    for k in minima:
        if not valleys or (k - valleys[-1]) % n > w:
            valleys.append(k)
    if len(valleys) > 1 and (valleys[0] - valleys[-1]) % n <= w:
        valleys.pop()

    out: list[WallSighting] = []
    offsets = np.arange(-w, w + 1)
    shifts = np.arange(-2 * w, 2 * w + 1) * (step / 4)  # centres a quarter step apart
    for k in valleys:
        near = (k + offsets) % n
        got, seen = r[near], finite[near]
        phi = yaw[k] + shifts
        delta = np.abs(_wrap(yaw[near][None, :] - phi[:, None]))  # (centres, readings)
        flat = (delta <= half_beam) & seen
        enough = flat.sum(axis=1) >= 2
        if not enough.any():
            continue
        depth = np.nanmedian(np.where(flat, got, np.nan)[enough], axis=1)
        delta, flat, phi = delta[enough], flat[enough], phi[enough]
        expected = depth[:, None] / np.cos(np.maximum(0.0, delta - half_beam))
        res = (np.where(seen, got, 0.0)[None, :] - expected) / (NOISE_FRAC * depth[:, None])
        cost = np.minimum(res**2, 9.0)
        # no echo on the plateau is a miss; on the flank it says nothing (smooth walls)
        cost = np.where(seen[None, :], cost, np.where(delta <= half_beam, 9.0, 0.0))
        total = np.where(delta <= reach, cost, 0.0).sum(axis=1)
        i = int(np.argmin(total))
        bearing = float(_wrap(np.array(phi[i])))
        out.append(WallSighting(bearing, float(depth[i]), int(flat[i].sum())))
    return out


def sweep_axes(walls: list[WallSighting], min_walls: int = 2) -> float | None:
    """The orientation (modulo a quarter turn, in (-π/4, π/4]) most walls agree on [rad].

    Walls agree when their directions are within :data:`AXES_TOLERANCE` of each other
    modulo a quarter turn; the largest such set, weighted by plateau readings, wins, and
    its weighted circular mean is returned. None with fewer than ``min_walls`` agreeing.
    """
    if len(walls) < min_walls:
        return None
    four = np.array([4 * s.bearing for s in walls])
    weight = np.array([float(s.readings) for s in walls])
    agree = np.abs(_wrap(four[:, None] - four[None, :])) <= 4 * AXES_TOLERANCE
    support = agree @ weight
    members = agree[int(np.argmax(support))]
    if members.sum() < min_walls:
        return None
    mean = np.angle(np.sum(weight[members] * np.exp(1j * four[members])))
    theta = float(mean) / 4
    return theta if theta > -math.pi / 4 else theta + math.pi / 2
