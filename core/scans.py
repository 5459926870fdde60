"""Synthetic sonar scans of a lone rectangular room: test and benchmark data for the fitter.

The full simulator (:mod:`core.sonar` over a :mod:`core.world`) handles whole floors; this is
the small closed-form case, quick to generate in bulk: a room with no doors, scanned by one
sonar swept in fixed steps from a few positions.
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt


def rectangle_scan(
    rng: np.random.Generator,
    width: float,
    height: float,
    theta: float = 0.0,
    centre: tuple[float, float] | npt.ArrayLike = (0.0, 0.0),
    *,
    positions: int = 4,
    step_deg: float = 2.0,
    fov: float = math.radians(30.0),
    noise: float = 0.01,
    multipath: float = 0.3,
    clutter: float = 0.03,
    missing_wall: int | None = None,
) -> npt.NDArray[np.float64]:
    """Sonar points of a ``width`` × ``height`` room [m] rotated by ``theta`` [rad].

    From each of ``positions`` random positions in the middle of the room, a sonar sweeps a
    full turn in ``step_deg`` steps. A wall echoes only when its normal lies inside the beam
    (half-angle ``fov``/2), at the perpendicular range, and the point is placed on the beam
    axis: the arcs of real sonar, which sit slightly inside the walls. Each range gets
    Gaussian noise of ``noise`` × range; a fraction ``multipath`` of readings come back 1.3–2
    times too long (points behind the walls) and ``clutter`` of them 0.2–0.8 times too short.

    Parameters
    ----------
    rng : numpy.random.Generator
    width, height : float
        Room sides [m], along and across ``theta``.
    theta : float
        Orientation of the room's width axis [rad].
    centre : (2,) float
        Room centre [m].
    missing_wall : int, optional
        Index of a wall that returns no echo (0: −u, 1: +u, 2: −v, 3: +v), as an open side.

    Returns
    -------
    (N, 2) float, m
    """
    half = np.array([width / 2, height / 2])
    walls = [((1.0, 0.0), 0, 1), ((-1.0, 0.0), 0, -1), ((0.0, 1.0), 1, 1), ((0.0, -1.0), 1, -1)]
    # walls as (outward normal, axis, sign); wall index 0 is −u, 1 is +u, 2 is −v, 3 is +v
    order = [1, 0, 3, 2]
    bearings = np.radians(np.arange(0.0, 360.0, step_deg))
    axes = np.stack([np.cos(bearings), np.sin(bearings)], axis=1)
    out = []
    for _ in range(positions):
        pos = rng.uniform(-0.3, 0.3, 2) * half * 2
        best = np.full(len(bearings), np.inf)
        for (normal, axis, sign), index in zip(walls, order, strict=True):
            if index == missing_wall:
                continue
            dist = half[axis] - sign * pos[axis]
            inside = axes @ np.asarray(normal) >= math.cos(fov / 2)
            best = np.where(inside, np.minimum(best, dist), best)
        seen = np.isfinite(best)
        r = best[seen] * (1 + rng.normal(0.0, noise, seen.sum()))
        u = rng.random(len(r))
        r = np.where(u < multipath, r * rng.uniform(1.3, 2.0, len(r)), r)
        r = np.where(
            (u >= multipath) & (u < multipath + clutter), r * rng.uniform(0.2, 0.8, len(r)), r
        )
        out.append(pos + r[:, None] * axes[seen])
    local = np.concatenate(out)
    c, s = math.cos(theta), math.sin(theta)
    rot = np.array([[c, s], [-s, c]])
    return np.asarray(local @ rot + np.asarray(centre, dtype=np.float64), dtype=np.float64)
