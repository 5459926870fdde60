"""Sonar: transducer layouts and a specular beam model of ultrasonic ranging.

Model
-----
After Leonard & Durrant-Whyte [1]_: at 50 kHz smooth walls are mirrors. For each firing of a
transducer with beam axis at angle α and full beam width ``fov``:

1. **Walls** (specular planes). A wall segment echoes only if its normal through the sensor
   lies inside the beam, |∠(foot − sensor) − α| ≤ ``critical_angle`` (fov/2 by default), and
   the foot of that normal lies on the segment and can be seen. The range is the
   perpendicular distance, not the distance along the axis.
2. **Concave corners** are retro-reflectors: visible over the whole beam (``corner_fov_frac``
   of it), from inside the corner's opening, at the distance to the corner.
3. **Convex edges** (door jambs, obstacle corners) echo weakly: only within
   ``edge_fov_frac`` of the half-beam, up to ``edge_max_range``, and detected with
   probability ``edge_prob``.
4. **Rough walls** backscatter a little [3]_: with probability ``diffuse_prob`` per firing a
   wall inside the beam echoes from its point nearest the sensor within the beam, if that
   point is at most ``diffuse_max_range`` away and seen at most ``diffuse_max_incidence``
   from the wall's normal. Such a reading is shorter than the range along the axis (the
   classic sonar arc); set ``diffuse_prob = 0`` for the purely specular model.
5. The sensor reports the first echo: the minimum range over all targets in sight.
6. Gaussian noise of ``noise_frac`` times the range, quantised to ``quantum``, clamped below at
   ``min_range``; beyond ``max_range`` there is no echo.
7. Without any echo the reading is "no echo" (``None``), or with probability
   ``multipath_prob`` a phantom: the two-bounce path that mirrors the beam axis off the first
   wall it meets and follows it to the next (range d₁ + d₂), always longer than the distance
   to that wall along the axis.

As robot software does, every range becomes a point **on the beam axis** at that distance
(:attr:`SonarReading.point`): a wall seen obliquely lands on the arc of width ``fov``, not on
the wall. Every random draw comes from the ``numpy.random.Generator`` passed in, four per
sonar and firing whatever echoes, so the same seed gives the same readings bit for bit. The
geometry runs compiled (numba) and looks only at what lies within the ring's reach, nearest
first (``benchmarks/bench_sonar_speed.py``: a six-sonar firing takes 0.3 ms, a 72-beam sweep
under 1 ms, whatever the size of the floor).

Tuning against real sonar
-------------------------
``benchmarks/bench_sonar_realism.py`` follows walls clockwise (the wall 0.85 m from the robot's
centre on its left) in three built-in rooms of about the real room's size, with a 24-sonar
ring (15° apart, 5 m range, like the SCITOS G5 of the UCI wall-following data set), and
compares 9,000 simulated firings with the 5,456 real ones:

============================  =====  =======  =============
statistic                     real   default  specular only
============================  =====  =======  =============
max-range (no echo) rate      0.138  0.147    0.455
short-range (< 0.5 m) rate    0.041  0.041    0.018
median range [m]              1.54   2.11     4.17
median |jump| [m]             0.006  0.019    0.006
90th percentile |jump| [m]    0.259  0.190    0.105
============================  =====  =======  =============

A purely specular world ("specular only": no diffuse echoes, no phantoms) returns nothing for
almost half the firings, three times the real rate: real walls, skirting boards and frames
are not perfect mirrors. What was tuned: diffuse backscatter (``diffuse_prob`` 0.95,
``diffuse_max_incidence`` 30°, ``diffuse_max_range`` 3 m) brings the max-range and
short-range rates to the real ones; detection must be nearly certain (0.95, not 0.8), because
the real readings are temporally consistent — only 5 % of consecutive real readings switch
between an echo and none — and per-firing coin flips make the jump percentiles explode
(0.8 gives a 90th percentile of 2.6 m). Phantoms (``multipath_prob`` 0.15) add the occasional
long reading. The noise stays at the datasheet's 1 % (Polaroid 6500, ±1 % of the reading
[2]_), so the median jump, which noise dominates, is three times the real one: the real log
repeats readings between firings (18 % of consecutive readings are identical), which a model
of single firings should not imitate. The remaining gap in the median range is the rooms:
the real one is smaller and furnished.

References
----------
.. [1] J. J. Leonard, H. F. Durrant-Whyte, *Directed Sonar Sensing for Mobile Robot
   Navigation*, Kluwer, 1992; and IEEE Trans. Robotics and Automation 7(3), 1991.
.. [2] Polaroid 6500 Series Sonar Ranging Module, datasheet.
.. [3] R. Kuc, M. W. Siegel, "Physically based simulation model for acoustic sensor robot
   navigation", IEEE Trans. PAMI 9(6), 1987.
.. [4] A. L. Freire, G. A. Barreto, M. Veloso, A. T. Varela, "Short-term memory mechanisms in
   neural network learning of robot navigation tasks: a case study", LARS 2009 (the UCI
   "Wall-Following Robot Navigation" data).
"""

from __future__ import annotations

import functools
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt
from numba import njit

from core.geometry import ENDPOINT_EPS, PARALLEL_EPS, FloatArray, Pose2, wrap_angle
from core.validate import finite_number as _num
from core.world import SIGHT_TOL, World

#: 30° [rad], the classic Polaroid beam width.
DEFAULT_FOV = math.radians(30.0)

#: Echo kinds, as stored in :attr:`SonarReading.kind`.
KINDS = ("none", "wall", "corner", "edge", "phantom", "diffuse")
_NONE, _PHANTOM = 0, 4


def _fov(value: object, name: str) -> float:
    out = _num(value, name)
    if not 0 < out < math.pi:
        raise ValueError(f"{name} must be in (0, π) rad, got {out!r}")
    return out


def _fraction(value: object, name: str) -> float:
    out = _num(value, name)
    if not 0 <= out <= 1:
        raise ValueError(f"{name} must be in [0, 1], got {out!r}")
    return out


def _ranges(min_range: float, max_range: float, what: str) -> None:
    if min_range < 0:
        raise ValueError(f"{what}min_range must be >= 0, got {min_range!r}")
    if max_range <= min_range:
        raise ValueError(
            f"{what}max_range ({max_range!r}) must be greater than min_range ({min_range!r})"
        )


@dataclass(frozen=True)
class SonarSpec:
    """One transducer: its mount on the robot and its beam.

    Parameters
    ----------
    x, y : float
        Position of the transducer disc in ``base_link`` [m] (ranges are measured from it).
    yaw : float
        Beam axis in ``base_link`` [rad], counter-clockwise from the robot's forward axis.
    fov : float
        Full beam width [rad], default 30°.
    min_range, max_range : float
        Shortest and longest range reported [m]; default 0.15 and 5.0.

    Raises
    ------
    ValueError
        A non-finite number, fov outside (0, π), or max_range not above min_range ≥ 0.
    """

    x: float = 0.0
    y: float = 0.0
    yaw: float = 0.0
    fov: float = DEFAULT_FOV
    min_range: float = 0.15
    max_range: float = 5.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "x", _num(self.x, "x"))
        object.__setattr__(self, "y", _num(self.y, "y"))
        object.__setattr__(self, "yaw", wrap_angle(_num(self.yaw, "yaw")))
        object.__setattr__(self, "fov", _fov(self.fov, "fov"))
        object.__setattr__(self, "min_range", _num(self.min_range, "min_range"))
        object.__setattr__(self, "max_range", _num(self.max_range, "max_range"))
        _ranges(self.min_range, self.max_range, "")

    @property
    def mount(self) -> Pose2:
        """The sensor frame ``sonar_<i>`` in ``base_link``."""
        return Pose2(self.x, self.y, self.yaw)

    def to_dict(self) -> dict[str, float]:
        """JSON-ready fields [m, rad]."""
        return {
            "x": self.x,
            "y": self.y,
            "yaw": self.yaw,
            "fov": self.fov,
            "min_range": self.min_range,
            "max_range": self.max_range,
        }


@dataclass(frozen=True)
class SonarModel:
    """How echoes form: noise, beam and reflector settings shared by every transducer.

    Parameters
    ----------
    fov, min_range, max_range : float or None
        When set, override every :class:`SonarSpec`'s beam width [rad] and range limits [m].
    noise_frac : float
        Standard deviation of the range noise as a fraction of the range (0.01 = 1 %).
    quantum : float
        Range resolution [m]; readings are rounded to multiples of it (0: no rounding).
    critical_angle : float or None
        Largest angle between the beam axis and a wall's normal that still echoes [rad];
        ``None``: half the beam width.
    corner_fov_frac : float
        Fraction of the half-beam over which concave corners echo (1: the whole beam,
        0: corners never echo).
    edge_fov_frac : float
        Fraction of the half-beam over which convex edges echo.
    edge_prob : float
        Probability that a visible convex edge is detected.
    edge_max_range : float
        Convex edges farther than this do not echo [m].
    multipath_prob : float
        Probability that a firing without any echo returns a two-bounce phantom instead.
    diffuse_prob : float
        Probability per firing that rough walls backscatter: every wall inside the beam then
        echoes from its point nearest the sensor within ``diffuse_fov_frac`` of the
        half-beam, if that point is within ``diffuse_max_range`` [m] and seen at an incidence
        (from the wall's normal) of at most ``diffuse_max_incidence`` [rad].
    diffuse_fov_frac, diffuse_max_range, diffuse_max_incidence : float
        See ``diffuse_prob``.

    Raises
    ------
    ValueError
        A value out of range (each message names the field).
    """

    fov: float | None = None
    min_range: float | None = None
    max_range: float | None = None
    noise_frac: float = 0.01
    quantum: float = 0.001
    critical_angle: float | None = None
    corner_fov_frac: float = 1.0
    edge_fov_frac: float = 0.5
    edge_prob: float = 0.6
    edge_max_range: float = 3.0
    multipath_prob: float = 0.15
    diffuse_prob: float = 0.95
    diffuse_fov_frac: float = 1.0
    diffuse_max_range: float = 3.0
    diffuse_max_incidence: float = math.radians(30.0)

    def __post_init__(self) -> None:
        if self.fov is not None:
            object.__setattr__(self, "fov", _fov(self.fov, "fov"))
        for name in ("min_range", "max_range"):
            value = getattr(self, name)
            if value is not None:
                object.__setattr__(self, name, _num(value, name))
        if self.min_range is not None and self.max_range is not None:
            _ranges(self.min_range, self.max_range, "")
        elif self.min_range is not None and self.min_range < 0:
            raise ValueError(f"min_range must be >= 0, got {self.min_range!r}")
        elif self.max_range is not None and self.max_range <= 0:
            raise ValueError(f"max_range must be > 0, got {self.max_range!r}")
        for name in ("noise_frac", "quantum", "edge_max_range", "diffuse_max_range"):
            value = _num(getattr(self, name), name)
            if value < 0:
                raise ValueError(f"{name} must be >= 0, got {value!r}")
            object.__setattr__(self, name, value)
        if self.noise_frac > 0.5:
            raise ValueError(f"noise_frac must be at most 0.5, got {self.noise_frac!r}")
        inc = _num(self.diffuse_max_incidence, "diffuse_max_incidence")
        if not 0 <= inc <= math.pi / 2:
            raise ValueError(f"diffuse_max_incidence must be in [0, π/2] rad, got {inc!r}")
        object.__setattr__(self, "diffuse_max_incidence", inc)
        if self.critical_angle is not None:
            value = _num(self.critical_angle, "critical_angle")
            if not 0 <= value <= math.pi / 2:
                raise ValueError(f"critical_angle must be in [0, π/2] rad, got {value!r}")
            object.__setattr__(self, "critical_angle", value)
        for name in (
            "corner_fov_frac",
            "edge_fov_frac",
            "edge_prob",
            "multipath_prob",
            "diffuse_prob",
            "diffuse_fov_frac",
        ):
            object.__setattr__(self, name, _fraction(getattr(self, name), name))

    @classmethod
    def ideal(cls, **overrides: Any) -> SonarModel:
        """No noise, no rounding, no phantoms, edges always detected (for tests)."""
        base: dict[str, Any] = {
            "noise_frac": 0.0,
            "quantum": 0.0,
            "multipath_prob": 0.0,
            "diffuse_prob": 0.0,
            "edge_prob": 1.0,
        }
        base.update(overrides)
        return cls(**base)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready fields (``None`` where a transducer's own value applies)."""
        return {
            "fov": self.fov,
            "min_range": self.min_range,
            "max_range": self.max_range,
            "noise_frac": self.noise_frac,
            "quantum": self.quantum,
            "critical_angle": self.critical_angle,
            "corner_fov_frac": self.corner_fov_frac,
            "edge_fov_frac": self.edge_fov_frac,
            "edge_prob": self.edge_prob,
            "edge_max_range": self.edge_max_range,
            "multipath_prob": self.multipath_prob,
            "diffuse_prob": self.diffuse_prob,
            "diffuse_fov_frac": self.diffuse_fov_frac,
            "diffuse_max_range": self.diffuse_max_range,
            "diffuse_max_incidence": self.diffuse_max_incidence,
        }


@dataclass(frozen=True)
class SonarReading:
    """One firing of one transducer.

    Attributes
    ----------
    index : int
        Which sonar of the ring (``frame_id`` ``sonar_<index>``).
    range : float or None
        Measured range [m], ``None`` for no echo (never NaN or infinity).
    point : tuple of float or None
        The reading as a point on the beam axis, in the frame of the pose given to
        :func:`simulate` (``world`` for the true pose) [m]; ``None`` without an echo.
    origin : tuple of float
        The transducer's position in that frame [m].
    angle : float
        The beam axis in that frame [rad].
    kind : str
        What echoed, as the simulator knows it: ``"wall"``, ``"corner"``, ``"edge"``,
        ``"phantom"`` or ``"none"``. Mapping code must not use it.
    """

    index: int
    range: float | None
    point: tuple[float, float] | None
    origin: tuple[float, float]
    angle: float
    kind: str

    @property
    def hit(self) -> bool:
        """Whether there was an echo."""
        return self.range is not None

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready fields (``null`` range and point for no echo)."""
        return {
            "index": self.index,
            "frame_id": f"sonar_{self.index}",
            "range": self.range,
            "hit": self.hit,
            "point": None if self.point is None else list(self.point),
            "origin": list(self.origin),
            "angle": self.angle,
            "kind": self.kind,
        }


# --------------------------------------------------------------------------------------------
# Ring layouts


def _ring(yaws_deg: Sequence[float], radius: float, **beam: Any) -> tuple[SonarSpec, ...]:
    out = []
    for deg in yaws_deg:
        a = math.radians(deg)
        out.append(SonarSpec(radius * math.cos(a), radius * math.sin(a), a, **beam))
    return tuple(out)


def six_sonar_ring(
    radius: float = 0.2, fov: float = DEFAULT_FOV, max_range: float = 5.0
) -> tuple[SonarSpec, ...]:
    """The default ring: front, front-left 45°, left, rear, right, front-right −45°.

    Indices 0–5 in that order (counter-clockwise from the front), each ``radius`` [m] from the
    centre along its axis. Front, rear and the two sides are what pose correction against a
    wall needs; the diagonals see corners.
    """
    return _ring((0, 45, 90, 180, -90, -45), radius, fov=fov, max_range=max_range)


def uniform_ring(
    n: int,
    radius: float = 0.25,
    fov: float = DEFAULT_FOV,
    max_range: float = 5.0,
    clockwise: bool = False,
) -> tuple[SonarSpec, ...]:
    """``n`` sonars evenly spaced around a circle of ``radius`` [m], sonar 0 facing forward.

    ``clockwise=True`` numbers them clockwise, as the 24-sonar SCITOS G5 ring of the UCI data.

    Raises
    ------
    ValueError
        ``n`` < 1 or a bad radius.
    """
    if isinstance(n, bool) or not isinstance(n, int) or n < 1:
        raise ValueError(f"n must be a whole number >= 1, got {n!r}")
    r = _num(radius, "radius")
    if r < 0:
        raise ValueError(f"radius must be >= 0, got {r!r}")
    sign = -1.0 if clockwise else 1.0
    return _ring([sign * 360.0 * k / n for k in range(n)], r, fov=fov, max_range=max_range)


#: Pioneer P3-DX sonar ring (ARIA ``p3dx.p``): x [mm], y [mm], heading [deg]; front 0–7.
P3DX_SONARS = (
    (69, 136, 90),
    (114, 119, 50),
    (148, 78, 30),
    (166, 27, 10),
    (166, -27, -10),
    (148, -78, -30),
    (114, -119, -50),
    (69, -136, -90),
    (-157, -136, -90),
    (-203, -119, -130),
    (-237, -78, -150),
    (-255, -27, -170),
    (-255, 27, 170),
    (-237, 78, 150),
    (-203, 119, 130),
    (-157, 136, 90),
)


def p3dx_ring(fov: float = DEFAULT_FOV, max_range: float = 5.0) -> tuple[SonarSpec, ...]:
    """The 16 sonars of a Pioneer P3-DX (front ring 0–7, rear ring 8–15), mm converted to m."""
    return tuple(
        SonarSpec(x / 1000.0, y / 1000.0, math.radians(h), fov=fov, max_range=max_range)
        for x, y, h in P3DX_SONARS
    )


def rotating_sonar(
    step_deg: float = 5.0,
    x: float = 0.0,
    y: float = 0.0,
    fov: float = DEFAULT_FOV,
    max_range: float = 5.0,
) -> tuple[SonarSpec, ...]:
    """One transducer swept through a full turn in ``step_deg`` steps, for local scans.

    Returns one :class:`SonarSpec` per step, all mounted at (x, y) [m] in ``base_link``, the
    k-th at yaw k·step (wrapped to (−π, π]); firing them all is one sweep.

    Raises
    ------
    ValueError
        A step that is not in (0, 360] or does not divide 360° into a whole number of steps.
    """
    step = _num(step_deg, "step_deg")
    if not 0 < step <= 360:
        raise ValueError(f"step_deg must be in (0, 360], got {step!r}")
    n = round(360.0 / step)
    if abs(n * step - 360.0) > 1e-9 * 360:
        raise ValueError(f"step_deg={step!r} does not divide 360° into whole steps")
    return tuple(
        SonarSpec(x, y, math.radians(k * step), fov=fov, max_range=max_range) for k in range(n)
    )


# --------------------------------------------------------------------------------------------
# Simulation


@dataclass(frozen=True, eq=False)
class Scan:
    """The readings of one firing of every sonar, as arrays (``inf`` for no echo).

    Attributes
    ----------
    ranges : (K,) float, m
        ``inf`` where there was no echo: not for JSON, see :meth:`readings`.
    kinds : (K,) int
        Index into :data:`KINDS`.
    origins : (K, 2) float, m
        Transducer positions in the frame of the pose fired from.
    angles : (K,) float, rad
        Beam axes in that frame.
    """

    ranges: FloatArray
    kinds: npt.NDArray[np.int64]
    origins: FloatArray
    angles: FloatArray

    def points(self) -> FloatArray:
        """(N, 2) points on the beam axes of the readings with an echo [m]."""
        ok = np.isfinite(self.ranges)
        r = self.ranges[ok]
        a = self.angles[ok]
        return np.asarray(self.origins[ok] + np.stack([r * np.cos(a), r * np.sin(a)], axis=1))

    def readings(self) -> tuple[SonarReading, ...]:
        """One :class:`SonarReading` per sonar, JSON-safe (``None`` for no echo)."""
        out = []
        for k in range(len(self.ranges)):
            r = float(self.ranges[k])
            ox, oy = float(self.origins[k, 0]), float(self.origins[k, 1])
            a = float(self.angles[k])
            if math.isfinite(r):
                point: tuple[float, float] | None = (ox + r * math.cos(a), oy + r * math.sin(a))
                rng: float | None = r
            else:
                point, rng = None, None
            out.append(SonarReading(k, rng, point, (ox, oy), a, KINDS[int(self.kinds[k])]))
        return tuple(out)


@dataclass(frozen=True, eq=False)
class _Ring:
    """Per-beam constants of a ring under a model, computed once."""

    mounts: FloatArray  # (K, 2) m, base_link
    yaws: FloatArray  # (K,) rad
    lo: FloatArray  # (K,) m
    hi: FloatArray
    crit: FloatArray  # (K,) rad: specular acceptance half-angle
    corner_half: FloatArray
    edge_half: FloatArray
    edge_reach: FloatArray  # (K,) m
    diffuse_half: FloatArray
    diffuse_reach: FloatArray


@functools.lru_cache(maxsize=64)
def _ring_constants(sonars: tuple[SonarSpec, ...], model: SonarModel) -> _Ring:
    fov = np.array([model.fov if model.fov is not None else s.fov for s in sonars])
    lo = np.array([model.min_range if model.min_range is not None else s.min_range for s in sonars])
    hi = np.array([model.max_range if model.max_range is not None else s.max_range for s in sonars])
    if len(sonars) and not (hi > lo).all():
        k = int(np.flatnonzero(~(hi > lo))[0])
        raise ValueError(
            f"sonars[{k}]: max_range {hi[k]!r} is not above min_range {lo[k]!r} under this model"
        )
    half = fov / 2
    crit = half if model.critical_angle is None else np.minimum(half, model.critical_angle)
    return _Ring(
        mounts=np.array([[s.x, s.y] for s in sonars], dtype=np.float64).reshape(-1, 2),
        yaws=np.array([s.yaw for s in sonars], dtype=np.float64),
        lo=lo.astype(np.float64),
        hi=hi.astype(np.float64),
        crit=np.asarray(crit, dtype=np.float64),
        corner_half=model.corner_fov_frac * half,
        edge_half=model.edge_fov_frac * half,
        edge_reach=np.minimum(hi, model.edge_max_range).astype(np.float64),
        diffuse_half=model.diffuse_fov_frac * half,
        diffuse_reach=np.minimum(hi, model.diffuse_max_range).astype(np.float64),
    )


#: The (ring, model, constants) of the last :func:`_beams` call on a tuple ring: the explorer
#: fires the same ring thousands of times in a row.
_last_ring: tuple[tuple[SonarSpec, ...], SonarModel, _Ring] | None = None


def _beams(
    pose: Pose2, sonars: Sequence[SonarSpec], model: SonarModel
) -> tuple[_Ring, FloatArray, FloatArray]:
    """The ring's constants, and the beam origins (K, 2) and axes (K,) from ``pose``."""
    if not isinstance(pose, Pose2):
        raise ValueError(f"pose must be a Pose2, got {type(pose).__name__}")
    global _last_ring
    last = _last_ring
    if last is not None and last[0] is sonars and last[1] is model:
        const = last[2]  # the ring and model fired last time: checked and computed then
    else:
        if not isinstance(model, SonarModel):
            raise ValueError(f"model must be a SonarModel, got {type(model).__name__}")
        if isinstance(sonars, SonarSpec) or not isinstance(sonars, Sequence):
            raise ValueError("sonars must be a sequence of SonarSpec")
        ring = tuple(sonars)
        for k, spec in enumerate(ring):
            if not isinstance(spec, SonarSpec):
                raise ValueError(f"sonars[{k}] must be a SonarSpec, got {type(spec).__name__}")
        const = _ring_constants(ring, model)
        if ring is sonars:  # a tuple (immutable), so the same object is the same ring
            _last_ring = (ring, model, const)
    c, s = math.cos(pose.theta), math.sin(pose.theta)
    mx, my = const.mounts[:, 0], const.mounts[:, 1]
    origins = np.stack([pose.x + c * mx - s * my, pose.y + s * mx + c * my], axis=1)
    axes = np.remainder(pose.theta + const.yaws + math.pi, 2 * math.pi) - math.pi
    axes[axes <= -math.pi] = math.pi
    return const, origins, axes


def simulate_scan(
    world: World,
    pose: Pose2,
    sonars: Sequence[SonarSpec],
    rng: np.random.Generator,
    model: SonarModel | None = None,
) -> Scan:
    """Fire every sonar once from ``pose``: the arrays behind :func:`simulate`.

    Parameters
    ----------
    world : World
    pose : Pose2
        The robot (``base_link``) in the world frame.
    sonars : sequence of SonarSpec
        The ring; sonar k's readings have index k.
    rng : numpy.random.Generator
        Source of every random draw (four per sonar, always).
    model : SonarModel, optional
        Default ``SonarModel()``.

    Returns
    -------
    Scan

    Raises
    ------
    ValueError
        Wrong argument types, or range limits that contradict each other.
    """
    if not isinstance(world, World):
        raise ValueError(f"world must be a World, got {type(world).__name__}")
    if not isinstance(rng, np.random.Generator):
        raise ValueError(f"rng must be a numpy.random.Generator, got {type(rng).__name__}")
    model = SonarModel() if model is None else model
    const, origins, axes = _beams(pose, sonars, model)
    k = len(axes)
    # Always the same draws, in the same order, whatever echoes: replays stay aligned.
    z = rng.standard_normal(k)
    u_edge = rng.random(k)
    u_multi = rng.random(k)
    u_diffuse = rng.random(k)
    best = np.full(k, np.inf)
    kind = np.zeros(k, dtype=np.int64)
    half_angle = world.concave_half_angle
    assert half_angle is not None
    if k:
        _echo_kernel(
            origins,
            axes,
            const.crit,
            const.corner_half,
            const.edge_half,
            const.hi,
            const.edge_reach,
            (u_edge < model.edge_prob) & (model.edge_fov_frac > 0),
            model.corner_fov_frac > 0,
            u_multi < model.multipath_prob,
            u_diffuse < model.diffuse_prob,
            const.diffuse_half,
            const.diffuse_reach,
            math.cos(model.diffuse_max_incidence),
            world.segments,
            world.concave,
            world.concave_bisector,
            half_angle,
            world.convex,
            best,
            kind,
        )
    # Noise, rounding, limits.
    measured = best * (1.0 + model.noise_frac * z)
    if model.quantum > 0:
        measured = np.round(measured / model.quantum) * model.quantum
    measured = np.maximum(measured, const.lo)
    gone = ~np.isfinite(best) | (measured > const.hi)
    measured[gone] = np.inf
    kind[gone] = _NONE
    return Scan(ranges=measured, kinds=kind, origins=origins, angles=axes)


def simulate(
    world: World,
    pose: Pose2,
    sonars: Sequence[SonarSpec],
    rng: np.random.Generator,
    model: SonarModel | None = None,
) -> tuple[SonarReading, ...]:
    """Fire every sonar once from ``pose`` and return what each reports.

    Parameters
    ----------
    world : World
    pose : Pose2
        The robot (``base_link``) in the world frame.
    sonars : sequence of SonarSpec
    rng : numpy.random.Generator
        Every random draw comes from it; the same generator state gives the same readings.
    model : SonarModel, optional
        Default ``SonarModel()``.

    Returns
    -------
    tuple of SonarReading
        One per sonar, in ring order; points are on the beam axes, in the world frame.

    Raises
    ------
    ValueError
        Wrong argument types, or range limits that contradict each other.
    """
    return simulate_scan(world, pose, sonars, rng, model).readings()


def beam_points(
    pose: Pose2, sonars: Sequence[SonarSpec], ranges: Sequence[float | None]
) -> FloatArray:
    """Readings as points on the beam axes, seen from ``pose`` (as robot software does).

    Parameters
    ----------
    pose : Pose2
        The robot in the frame wanted (e.g. the odometry pose, for points in ``odom``).
    sonars : sequence of SonarSpec
    ranges : sequence of float or None, m
        One per sonar; ``None`` (or a non-finite value) for no echo.

    Returns
    -------
    (N, 2) float, m
        One point per reading with an echo, in ring order.

    Raises
    ------
    ValueError
        ``ranges`` and ``sonars`` differ in length, or bad types.
    """
    if len(ranges) != len(sonars):
        raise ValueError(f"got {len(ranges)} ranges for {len(sonars)} sonars")
    _, origins, axes = _beams(pose, sonars, SonarModel())
    r = np.array([np.inf if v is None else float(v) for v in ranges], dtype=np.float64)
    ok = np.isfinite(r)
    return np.asarray(
        origins[ok] + np.stack([r[ok] * np.cos(axes[ok]), r[ok] * np.sin(axes[ok])], axis=1)
    ).reshape(-1, 2)


@njit(cache=True, nogil=True)
def _off(a: float, b: float) -> float:  # pragma: no cover - compiled
    """|a − b| wrapped into [0, π]."""
    d = (a - b + math.pi) % (2 * math.pi) - math.pi
    return abs(d)


@njit(cache=True, nogil=True)
def _visible(
    ox: float, oy: float, tx: float, ty: float, segments: FloatArray
) -> bool:  # pragma: no cover - compiled
    """No wall strictly between the origin and the target (a target on a wall is seen)."""
    vx, vy = tx - ox, ty - oy
    dist = math.hypot(vx, vy)
    dx, dy = vx / dist, vy / dist
    for m in range(segments.shape[0]):
        px, py = segments[m, 0, 0], segments[m, 0, 1]
        ex, ey = segments[m, 1, 0] - px, segments[m, 1, 1] - py
        denom = dx * ey - dy * ex
        if not abs(denom) > PARALLEL_EPS * max(math.hypot(ex, ey), 1e-300):
            continue
        wx, wy = px - ox, py - oy
        t = (wx * ey - wy * ex) / denom
        if t < 0.0 or t >= dist - SIGHT_TOL:
            continue
        s = (wx * dy - wy * dx) / denom
        if -ENDPOINT_EPS <= s <= 1.0 + ENDPOINT_EPS:
            return False
    return True


@njit(cache=True, nogil=True)
def _segment_distance(x: float, y: float, segment: FloatArray) -> float:  # pragma: no cover
    """Distance from (x, y) to the nearest point of one (2, 2) segment."""
    px, py = segment[0, 0], segment[0, 1]
    ex, ey = segment[1, 0] - px, segment[1, 1] - py
    len2 = ex * ex + ey * ey
    s = 0.0 if len2 <= 0.0 else min(1.0, max(0.0, ((x - px) * ex + (y - py) * ey) / len2))
    return math.hypot(px + s * ex - x, py + s * ey - y)


@njit(cache=True, nogil=True)
def _nearest_visible(
    ox: float,
    oy: float,
    cand_d: FloatArray,
    cand_x: FloatArray,
    cand_y: FloatArray,
    n: int,
    below: float,
    segments: FloatArray,
) -> float:  # pragma: no cover - compiled
    """The distance of the nearest of the first ``n`` candidates nearer than ``below`` that
    the origin sees (inf if none); ties go to the earlier candidate."""
    order = np.argsort(cand_d[:n], kind="mergesort")
    for i in order:
        if cand_d[i] >= below:
            break
        if _visible(ox, oy, cand_x[i], cand_y[i], segments):
            return float(cand_d[i])
    return np.inf


@njit(cache=True, nogil=True)
def _first_hit(
    ox: float, oy: float, dx: float, dy: float, segments: FloatArray
) -> tuple[float, int]:  # pragma: no cover - compiled
    """Distance to and index of the first segment along a ray (inf, −1 if none)."""
    best = np.inf
    hit = -1
    for m in range(segments.shape[0]):
        px, py = segments[m, 0, 0], segments[m, 0, 1]
        ex, ey = segments[m, 1, 0] - px, segments[m, 1, 1] - py
        denom = dx * ey - dy * ex
        if not abs(denom) > PARALLEL_EPS * max(math.hypot(ex, ey), 1e-300):
            continue
        wx, wy = px - ox, py - oy
        t = (wx * ey - wy * ex) / denom
        if t < 0.0 or t >= best:
            continue
        s = (wx * dy - wy * dx) / denom
        if -ENDPOINT_EPS <= s <= 1.0 + ENDPOINT_EPS:
            best = t
            hit = m
    return best, hit


@njit(cache=True, nogil=True)
def _two_bounce(
    ox: float, oy: float, axis: float, segments: FloatArray
) -> float:  # pragma: no cover - compiled
    """d₁ + d₂ of the beam axis mirrored off the first wall it meets (inf if either misses)."""
    dx, dy = math.cos(axis), math.sin(axis)
    d1, m = _first_hit(ox, oy, dx, dy, segments)
    if m < 0:
        return np.inf
    tx = segments[m, 1, 0] - segments[m, 0, 0]
    ty = segments[m, 1, 1] - segments[m, 0, 1]
    n = math.hypot(tx, ty)
    tx, ty = tx / n, ty / n
    along = dx * tx + dy * ty
    vx, vy = 2 * along * tx - dx, 2 * along * ty - dy
    hx, hy = ox + d1 * dx + 1e-6 * vx, oy + d1 * dy + 1e-6 * vy
    d2, _ = _first_hit(hx, hy, vx, vy, segments)
    return d1 + d2


@njit(cache=True, nogil=True)
def _keep(c0: float, c1: float, lo: float, hi: float) -> tuple[float, float]:  # pragma: no cover
    """Narrow [lo, hi] to the s with c0 + c1·s ≥ 0 (empty: lo > hi)."""
    if c1 > 0.0:
        lo = max(lo, -c0 / c1)
    elif c1 < 0.0:
        hi = min(hi, -c0 / c1)
    elif c0 < 0.0:
        return 1.0, 0.0
    return lo, hi


@njit(cache=True, nogil=True)
def _echo_kernel(
    origins: FloatArray,
    axes: FloatArray,
    crit: FloatArray,
    corner_half: FloatArray,
    edge_half: FloatArray,
    reach: FloatArray,
    edge_reach: FloatArray,
    edge_on: npt.NDArray[np.bool_],
    corners_on: bool,
    multipath_on: npt.NDArray[np.bool_],
    diffuse_on: npt.NDArray[np.bool_],
    diffuse_half: FloatArray,
    diffuse_reach: FloatArray,
    diffuse_cos: float,
    all_segments: FloatArray,
    all_concave: FloatArray,
    all_bisector: FloatArray,
    all_half_angle: FloatArray,
    all_convex: FloatArray,
    best: FloatArray,
    kind: npt.NDArray[np.int64],
) -> None:  # pragma: no cover - compiled
    """The nearest visible wall foot, concave corner or convex edge of each beam.

    A beam with none of them and ``multipath_on`` gets the two-bounce phantom range instead.
    """
    if origins.shape[0] == 0:
        return
    # Only what lies within the farthest reach of the ring's origins can echo, or stand
    # between an origin and an echo (the phantom's second leg may go farther: it takes all).
    mx, my = origins[:, 0].mean(), origins[:, 1].mean()
    spread = 0.0
    for k in range(origins.shape[0]):
        spread = max(spread, math.hypot(origins[k, 0] - mx, origins[k, 1] - my))
    far = max(reach.max(), edge_reach.max(), diffuse_reach.max()) + spread + 0.5
    keep = np.empty(all_segments.shape[0], dtype=np.bool_)
    for m in range(all_segments.shape[0]):
        keep[m] = _segment_distance(mx, my, all_segments[m]) <= far
    segments = all_segments[np.flatnonzero(keep)]
    near_c = np.flatnonzero(np.hypot(all_concave[:, 0] - mx, all_concave[:, 1] - my) <= far)
    concave, bisector, half_angle = (
        all_concave[near_c],
        all_bisector[near_c],
        all_half_angle[near_c],
    )
    convex = all_convex[
        np.flatnonzero(np.hypot(all_convex[:, 0] - mx, all_convex[:, 1] - my) <= far)
    ]
    # Candidates of one kind of target for one beam: distance and point. Only the nearest
    # visible one counts, so sight lines are checked nearest first, until one is clear.
    size = max(segments.shape[0], concave.shape[0], convex.shape[0], 1)
    cand_d = np.empty(size)
    cand_x = np.empty(size)
    cand_y = np.empty(size)
    for k in range(origins.shape[0]):
        ox, oy, axis = origins[k, 0], origins[k, 1], axes[k]
        r_best = np.inf
        what = 0
        n = 0
        for m in range(segments.shape[0]):
            px, py = segments[m, 0, 0], segments[m, 0, 1]
            ex, ey = segments[m, 1, 0] - px, segments[m, 1, 1] - py
            len2 = ex * ex + ey * ey
            if len2 <= 0.0:
                continue
            s = ((ox - px) * ex + (oy - py) * ey) / len2
            if s < 0.0 or s > 1.0:
                continue
            fx, fy = px + s * ex, py + s * ey
            d = math.hypot(fx - ox, fy - oy)
            if d <= 1e-9 or d > reach[k]:
                continue
            if _off(math.atan2(fy - oy, fx - ox), axis) > crit[k]:
                continue
            cand_d[n], cand_x[n], cand_y[n] = d, fx, fy
            n += 1
        d = _nearest_visible(ox, oy, cand_d, cand_x, cand_y, n, r_best, segments)
        if d < r_best:
            r_best, what = d, 1
        if corners_on:
            n = 0
            for c in range(concave.shape[0]):
                cx, cy = concave[c, 0], concave[c, 1]
                d = math.hypot(cx - ox, cy - oy)
                if d <= 1e-9 or d > reach[k] or d >= r_best:
                    continue
                bearing = math.atan2(cy - oy, cx - ox)
                if _off(bearing, axis) > corner_half[k]:
                    continue
                if _off(bearing + math.pi, bisector[c]) > half_angle[c] + 1e-9:
                    continue
                cand_d[n], cand_x[n], cand_y[n] = d, cx, cy
                n += 1
            d = _nearest_visible(ox, oy, cand_d, cand_x, cand_y, n, r_best, segments)
            if d < r_best:
                r_best, what = d, 2
        if edge_on[k]:
            n = 0
            for q in range(convex.shape[0]):
                cx, cy = convex[q, 0], convex[q, 1]
                d = math.hypot(cx - ox, cy - oy)
                if d <= 1e-9 or d > edge_reach[k] or d >= r_best:
                    continue
                if _off(math.atan2(cy - oy, cx - ox), axis) > edge_half[k]:
                    continue
                cand_d[n], cand_x[n], cand_y[n] = d, cx, cy
                n += 1
            d = _nearest_visible(ox, oy, cand_d, cand_x, cand_y, n, r_best, segments)
            if d < r_best:
                r_best, what = d, 3
        if diffuse_on[k]:
            h = diffuse_half[k]
            c1, s1 = math.cos(axis - h), math.sin(axis - h)
            c2, s2 = math.cos(axis + h), math.sin(axis + h)
            n = 0
            for m in range(segments.shape[0]):
                px, py = segments[m, 0, 0], segments[m, 0, 1]
                ex, ey = segments[m, 1, 0] - px, segments[m, 1, 1] - py
                len2 = ex * ex + ey * ey
                if len2 <= 0.0:
                    continue
                wx, wy = px - ox, py - oy
                # The part of the segment inside the beam: left of the right edge, right of
                # the left edge (both linear in the segment parameter).
                lo, hi = _keep(c1 * wy - s1 * wx, c1 * ey - s1 * ex, 0.0, 1.0)
                lo, hi = _keep(s2 * wx - c2 * wy, s2 * ex - c2 * ey, lo, hi)
                if lo > hi:
                    continue
                t = -(wx * ex + wy * ey) / len2
                t = min(max(t, lo), hi)
                fx, fy = px + t * ex, py + t * ey
                d = math.hypot(fx - ox, fy - oy)
                if d <= 1e-9 or d > diffuse_reach[k] or d >= r_best:
                    continue
                # Backscatter fades with incidence: cos(incidence) = perpendicular / range.
                if abs(wx * ey - wy * ex) < diffuse_cos * d * math.sqrt(len2):
                    continue
                cand_d[n], cand_x[n], cand_y[n] = d, fx, fy
                n += 1
            d = _nearest_visible(ox, oy, cand_d, cand_x, cand_y, n, r_best, segments)
            if d < r_best:
                r_best, what = d, 5
        if what == 0 and multipath_on[k]:
            r_best = _two_bounce(ox, oy, axis, all_segments)
            if r_best < np.inf:
                what = 4
        best[k] = r_best
        kind[k] = what
