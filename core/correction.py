"""Pose correction by geometry: the robot's pose recomputed from sonar ranges to known walls.

No filter: the robot aligns with a wall of the space it is in, measures how the distance to
that wall changes as it drives along it (which gives its heading relative to the wall), then
reads its front, rear and side sonars against the space's rectangle and recomputes its
position by proportion between opposite walls (Pedrosa, Medeiros & Alsina). Readings that
disagree with the rectangle by much (an obstacle, a door, a phantom) are left out.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from core.geometry import Pose2, wrap_angle
from core.mapper import Space

#: A reading is trusted when within this much of the expected range [m] …
TOLERANCE = 0.35
#: … plus this fraction of the expected range.
TOLERANCE_FRAC = 0.10
#: Two opposite readings whose sum is the space's size to within this [m] are trusted
#: together, however far the estimate is off: no door or obstacle makes them add up.
PAIR_TOLERANCE = 0.15
#: Largest heading error [rad] a drift of the side range is taken to show.
MAX_HEADING_ERROR = math.radians(15.0)
#: A front or rear reading this much shorter than the wall ahead [m], whose beam meets a side
#: wall before that wall, is taken for the echo of a door jamb in the side wall
#: (:func:`jamb_echoes`).
JAMB_SHORT = 0.25
#: Beams within this of a wall's normal [rad] read that wall (as in the position fix).
_AXIS_BEAM = math.radians(20)


def heading_error_from_residuals(
    along: npt.ArrayLike,
    residuals: npt.ArrayLike,
    *,
    min_samples: int = 5,
    min_span: float = 0.8,
    max_error: float = MAX_HEADING_ERROR,
) -> float | None:
    """The heading error implied by a drift of the side range while driving along a wall.

    With the wall on the robot's right, a heading error δ (true minus estimated, CCW)
    makes the measured range grow by sin δ per metre driven, while the range expected from the
    estimated pose stays constant.

    Parameters
    ----------
    along : (N,) float, m
        Distance driven, as odometry measures it.
    residuals : (N,) float, m
        Measured minus expected right-side range at each sample.
    min_samples, min_span
        Fewer samples, or a shorter stretch [m], give no estimate.
    max_error
        A larger error [rad] gives no estimate either: no odometry turns that far between
        two stretches of wall, so the line the side sonar followed was not the wall (a row of
        furniture set askew, a cupboard's end).

    Returns
    -------
    float or None
        δ [rad], or None when there is too little data.
    """
    s = np.asarray(along, dtype=np.float64)
    e = np.asarray(residuals, dtype=np.float64)
    if len(s) < min_samples or float(np.ptp(s)) < min_span:
        return None
    # Robust line: least squares, then again without the worst residuals.
    keep = np.ones(len(s), dtype=bool)
    slope = 0.0
    for _ in range(2):
        a = np.vstack([s[keep], np.ones(keep.sum())]).T
        (slope, offset), *_ = np.linalg.lstsq(a, e[keep], rcond=None)
        dev = np.abs(e - (slope * s + offset))
        keep = dev <= max(0.03, float(np.quantile(dev, 0.8)))
        if keep.sum() < min_samples:
            break
    delta = math.asin(float(np.clip(slope, -0.5, 0.5)))
    return None if abs(delta) > max_error else float(delta)


@dataclass(frozen=True)
class Fix:
    """A recomputed pose and what went into it."""

    pose: Pose2
    used_u: int  #: readings used along the space's u axis (0, 1 or 2)
    used_v: int  #: readings used along v
    #: per axis (u, v): whether the fix rests on two opposite readings that add up to the
    #: space's size, trusted however far they put the robot from the estimate
    paired: tuple[bool, bool] = (False, False)


def _trusted(measured: float | None, expected: float) -> bool:
    if measured is None or not math.isfinite(measured):
        return False
    return abs(measured - expected) <= TOLERANCE + TOLERANCE_FRAC * expected


def position_by_proportion(
    space: Space,
    estimate: Pose2,
    beams: Sequence[tuple[float, float | None]],
) -> Fix:
    """Recompute the position from ranges to the walls of ``space``.

    Parameters
    ----------
    space : Space
        The rectangle the robot is in (map frame).
    estimate : Pose2
        The robot's estimated pose (map frame), heading already corrected.
    beams : sequence of (angle, distance)
        For each sonar: its beam direction in the map frame [rad] and the distance from the
        robot's centre to the echo along it [m] (range plus the mount offset), or None.

    Returns
    -------
    Fix
        Along each of the space's axes: with both opposite walls seen, the position that
        splits the space's size in the ratio of the two distances; with one, the distance to
        it; with none, the estimate as it was. A reading counts when it is near what the
        estimate expects, or when it and the opposite reading add up to the space's size
        (:data:`PAIR_TOLERANCE`): then the estimate may be far off, as after a long leg
        through a space whose rectangle is anchored apart from the last one's.
    """
    local = estimate.relative_to(space.pose)
    half = {0: space.width / 2, 1: space.height / 2}
    coord = [local.x, local.y]
    new = list(coord)
    used = [0, 0]
    paired = [False, False]
    for axis in (0, 1):
        plus = minus = None
        near_plus = near_minus = math.inf  # the nearest reading each way, trusted or not
        for angle, dist in beams:
            rel = wrap_angle(angle - space.theta - (math.pi / 2 if axis else 0.0))
            if abs(rel) < _AXIS_BEAM:
                sign = 1
            elif abs(abs(rel) - math.pi) < _AXIS_BEAM:
                sign = -1
            else:
                continue
            if dist is None:
                continue
            d = dist * math.cos(rel if sign > 0 else rel - math.copysign(math.pi, rel))
            expected = half[axis] - sign * coord[axis]
            if sign > 0 and math.isfinite(d):
                near_plus = min(near_plus, d)
            elif math.isfinite(d):
                near_minus = min(near_minus, d)
            if not _trusted(d, expected):
                continue
            if sign > 0:
                plus = d
            else:
                minus = d
        if abs(near_plus + near_minus - 2 * half[axis]) <= PAIR_TOLERANCE:
            plus, minus = near_plus, near_minus
            paired[axis] = True
        if plus is not None and minus is not None:
            new[axis] = -half[axis] + 2 * half[axis] * minus / (plus + minus)
            used[axis] = 2
        elif plus is not None:
            new[axis] = half[axis] - plus
            used[axis] = 1
        elif minus is not None:
            new[axis] = -half[axis] + minus
            used[axis] = 1
    pose = space.pose @ Pose2(new[0], new[1], local.theta)
    return Fix(pose=pose, used_u=used[0], used_v=used[1], paired=(paired[0], paired[1]))


def _facing(space: Space, angle: float) -> tuple[int, float] | None:
    """The wall a beam at ``angle`` [rad] reads, as (index into ``WALLS``, angle off its
    normal), or None for a beam more than 20° off every wall's normal."""
    k = round(wrap_angle(angle - space.theta) / (math.pi / 2)) % 4
    rel = wrap_angle(angle - space.theta - k * math.pi / 2)
    return (k, rel) if abs(rel) < _AXIS_BEAM else None


def jamb_echoes(
    space: Space,
    estimate: Pose2,
    beams: Sequence[tuple[float, float | None]],
    fov: float,
) -> list[bool]:
    """Per beam, whether its reading is better taken for a door jamb than for the wall ahead.

    A sonar's beam is ``fov`` wide: driving along a wall at the follow distance, the front
    beam's edge meets that side wall a few metres ahead, where a door's jamb (its face across
    the wall's thickness, a rough surface) backscatters an echo. The reading is then short
    of the wall ahead by however far the jamb stands from it, and a position fix from it
    alone moves the robot by as much. A reading along one of the space's axes is suspect
    when it is

    * more than :data:`JAMB_SHORT` short of the wall ahead (at the ``estimate``, map frame),
    * no nearer than where the beam's edge meets a side wall, which it does before it meets
      the wall ahead (nearer, what echoed stands in front of the robot, not beside), and
    * not paired: the nearest reading the opposite way does not add up with it to the
      space's size (a pair is trusted however far the estimate is off; see
      :func:`position_by_proportion`).

    The price: an estimate that drifted more than :data:`JAMB_SHORT` away from the wall ahead
    takes no fix from that wall alone until the drift is taken out some other way (a pair,
    the other end's wall, a fix on the way to a door). ``beams`` are as for
    :func:`position_by_proportion`; give it the readings the fix will use.
    """
    local = estimate.relative_to(space.pose)
    half = (space.width / 2, space.height / 2)
    along = [_facing(space, angle) for angle, _ in beams]
    ahead_of = [
        None if f is None or d is None or not math.isfinite(d) else d * math.cos(f[1])
        for f, (_, d) in zip(along, beams, strict=True)
    ]
    nearest: dict[int, float] = {}  # the nearest reading toward each wall
    for f, d in zip(along, ahead_of, strict=True):
        if f is not None and d is not None:
            nearest[f[0]] = min(d, nearest.get(f[0], math.inf))
    reach = math.tan(fov / 2)
    out = []
    for f, d in zip(along, ahead_of, strict=True):
        if f is None or d is None:
            out.append(False)
            continue
        wall = f[0]
        axis = wall % 2  # WALLS: right, top, left, bottom
        sign = 1.0 if wall < 2 else -1.0
        coord, across = (local.x, local.y) if axis == 0 else (local.y, local.x)
        ahead = half[axis] - sign * coord
        side = half[1 - axis] - abs(across)
        beside = side < ahead * reach and d >= side / reach
        opposite = nearest.get((wall + 2) % 4)
        paired = opposite is not None and abs(d + opposite - 2 * half[axis]) <= PAIR_TOLERANCE
        out.append(d < ahead - JAMB_SHORT and beside and not paired)
    return out
