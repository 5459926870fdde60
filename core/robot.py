"""A unicycle robot with drifting odometry, moving in a :class:`~core.world.World`.

The robot obeys two commands, turn in place by Δθ and drive straight by d, like a Pioneer
driven by its own velocity controller. Commands are closed on the wheel encoders: the
**odometry pose** (``odom`` frame) advances by exactly what was commanded, and the **true pose**
(``world`` frame) by what the wheels really did, which differs by the errors of
:class:`OdometryModel`:

* systematic: a wheel-radius mismatch makes the true distance ``d / (1 + scale_error)``, an
  asymmetry turns the true heading by ``heading_drift`` per metre driven, and the turn scale
  error makes a commanded Δθ a true ``Δθ / (1 + turn_scale_error)``;
* random: zero-mean Gaussian errors whose variance grows with the motion — ``distance_noise``
  m per √m on distance, ``heading_noise`` rad per √m on heading while driving,
  ``turn_noise`` rad per √rad on turns.

Motion runs in substeps of at most ``step`` metres (``turn_step`` radians); after each the
true disc of ``radius`` is checked against the world. At contact the robot stops at the last
free position (found by bisection to ``contact_tol``), the odometry records the distance the
encoders measured up to there, and the new state says ``collided=True``.

States are frozen values: every command returns a new :class:`RobotState`. Randomness comes
only from the ``numpy.random.Generator`` passed to each command.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from core.geometry import Pose2, wrap_angle
from core.validate import finite_number as _num
from core.world import World

#: Default robot radius [m] (a Pioneer P3-DX: RobotRadius 250 mm).
ROBOT_RADIUS = 0.25


@dataclass(frozen=True)
class OdometryModel:
    """Odometry errors: systematic biases and random noise.

    Defaults are typical of a Pioneer-class differential drive on an office floor: a 2 %
    distance scale error, about 3° of heading drift per 10 m, 1 cm/√m random distance error.

    Parameters
    ----------
    scale_error : float
        Distance scale error: the encoders read ``(1 + scale_error)`` times the true distance
        (a wheel-radius mismatch). In (−0.5, 0.5).
    heading_drift : float
        Systematic true heading change per metre driven straight [rad/m] (unequal wheels).
    turn_scale_error : float
        Turn scale error: the encoders read ``(1 + turn_scale_error)`` times the true turn.
    distance_noise : float
        Random distance error [m/√m] (standard deviation after 1 m).
    heading_noise : float
        Random heading error while driving [rad/√m].
    turn_noise : float
        Random turn error [rad/√rad].

    Raises
    ------
    ValueError
        A non-finite value, a negative noise, or a scale error outside (−0.5, 0.5).
    """

    scale_error: float = 0.02
    heading_drift: float = math.radians(3.0) / 10.0
    turn_scale_error: float = 0.01
    distance_noise: float = 0.01
    heading_noise: float = 0.005
    turn_noise: float = 0.01

    def __post_init__(self) -> None:
        for name in ("scale_error", "heading_drift", "turn_scale_error"):
            object.__setattr__(self, name, _num(getattr(self, name), name))
        for name in ("scale_error", "turn_scale_error"):
            if not -0.5 < getattr(self, name) < 0.5:
                raise ValueError(f"{name} must be in (−0.5, 0.5), got {getattr(self, name)!r}")
        for name in ("distance_noise", "heading_noise", "turn_noise"):
            value = _num(getattr(self, name), name)
            if value < 0:
                raise ValueError(f"{name} must be >= 0, got {value!r}")
            object.__setattr__(self, name, value)

    @classmethod
    def perfect(cls) -> OdometryModel:
        """No error at all: odometry equals the truth."""
        return cls(0.0, 0.0, 0.0, 0.0, 0.0, 0.0)

    def to_dict(self) -> dict[str, float]:
        """JSON-ready fields."""
        return {
            "scale_error": self.scale_error,
            "heading_drift": self.heading_drift,
            "turn_scale_error": self.turn_scale_error,
            "distance_noise": self.distance_noise,
            "heading_noise": self.heading_noise,
            "turn_noise": self.turn_noise,
        }


@dataclass(frozen=True)
class RobotState:
    """Where the robot is and where its odometry thinks it is.

    Attributes
    ----------
    true : Pose2
        ``base_link`` in the ``world`` frame (only the simulator knows it).
    odom : Pose2
        ``base_link`` in the ``odom`` frame, as the encoders integrate it.
    odom_origin : Pose2
        The ``odom`` frame in the ``world`` frame: the true start pose.
    travelled : float
        True distance driven so far [m] (absolute values summed).
    turned : float
        True rotation so far [rad] (absolute values summed).
    collided : bool
        Whether the last command was stopped by contact.
    """

    true: Pose2
    odom: Pose2
    odom_origin: Pose2
    travelled: float = 0.0
    turned: float = 0.0
    collided: bool = False

    @classmethod
    def at(cls, pose: Pose2) -> RobotState:
        """A robot standing at ``pose`` (world), with odometry starting there at the origin."""
        if not isinstance(pose, Pose2):
            raise ValueError(f"pose must be a Pose2, got {type(pose).__name__}")
        return cls(true=pose, odom=Pose2.identity(), odom_origin=pose)

    @property
    def odom_in_world(self) -> Pose2:
        """Where odometry puts the robot, expressed in the world frame."""
        return self.odom_origin @ self.odom

    @property
    def drift(self) -> Pose2:
        """The odometry error: the odometry pose seen from the true pose (``base_link``)."""
        return self.odom_in_world.relative_to(self.true)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready fields."""
        return {
            "true": self.true.to_dict(),
            "odom": self.odom.to_dict(),
            "odom_origin": self.odom_origin.to_dict(),
            "travelled": self.travelled,
            "turned": self.turned,
            "collided": self.collided,
        }


@dataclass(frozen=True)
class Motion:
    """One command: ``kind`` ``"rotate"`` by ``amount`` [rad] or ``"translate"`` by [m]."""

    kind: str
    amount: float

    def __post_init__(self) -> None:
        if self.kind not in ("rotate", "translate"):
            raise ValueError(f"kind must be 'rotate' or 'translate', got {self.kind!r}")
        object.__setattr__(self, "amount", _num(self.amount, "amount"))


def go_to_motions(
    pose: Pose2, x: float, y: float, min_distance: float = 1e-9
) -> tuple[Motion, ...]:
    """The turn-then-drive commands that take ``pose`` to (x, y), in the pose's own frame.

    Parameters
    ----------
    pose : Pose2
        Where the robot believes it is (e.g. its odometry pose).
    x, y : float, m
        The goal, in the same frame as ``pose``.
    min_distance : float, m
        Goals closer than this need no motion.

    Returns
    -------
    tuple of Motion
        ``(rotate, translate)``, or ``()`` when already there.
    """
    if not isinstance(pose, Pose2):
        raise ValueError(f"pose must be a Pose2, got {type(pose).__name__}")
    gx, gy = _num(x, "x"), _num(y, "y")
    dist = math.hypot(gx - pose.x, gy - pose.y)
    if dist < min_distance:
        return ()
    turn = wrap_angle(math.atan2(gy - pose.y, gx - pose.x) - pose.theta)
    return (Motion("rotate", turn), Motion("translate", dist))


@dataclass(frozen=True, eq=False)
class Robot:
    """A disc robot of ``radius`` in a world, with an odometry error model.

    Parameters
    ----------
    world : World
    radius : float
        Body radius [m], default 0.25.
    odometry : OdometryModel
    step : float
        Longest translation substep between collision checks [m].
    turn_step : float
        Longest rotation substep [rad] (noise is drawn per substep).
    contact_tol : float
        Precision of the stopping point at contact [m].

    Raises
    ------
    ValueError
        Bad types or non-positive sizes.
    """

    world: World
    radius: float = ROBOT_RADIUS
    odometry: OdometryModel = OdometryModel()
    step: float = 0.05
    turn_step: float = math.radians(10.0)
    contact_tol: float = 1e-3

    def __post_init__(self) -> None:
        if not isinstance(self.world, World):
            raise ValueError(f"world must be a World, got {type(self.world).__name__}")
        if not isinstance(self.odometry, OdometryModel):
            raise ValueError(
                f"odometry must be an OdometryModel, got {type(self.odometry).__name__}"
            )
        for name in ("radius", "step", "turn_step", "contact_tol"):
            value = _num(getattr(self, name), name)
            if value <= 0:
                raise ValueError(f"{name} must be > 0, got {value!r}")
            object.__setattr__(self, name, value)

    def start(self, pose: Pose2) -> RobotState:
        """The state of a robot placed at ``pose`` (world).

        Raises
        ------
        ValueError
            The robot's disc at ``pose`` collides with the world.
        """
        state = RobotState.at(pose)
        if self.world.collides(pose, self.radius):
            raise ValueError(
                f"start: a robot of radius {self.radius} m at ({pose.x:.3f}, {pose.y:.3f}) "
                "collides with the world (a wall or an obstacle is nearer than its radius)"
            )
        return state

    def rotate(self, state: RobotState, dtheta: float, rng: np.random.Generator) -> RobotState:
        """Turn in place by ``dtheta`` [rad] as measured by odometry.

        A disc turning in place cannot collide. Noise is drawn per substep of at most
        ``turn_step``.

        Returns
        -------
        RobotState
            The new state, ``collided=False``.
        """
        _check(state, rng)
        total = _num(dtheta, "dtheta")
        model = self.odometry
        n = max(1, math.ceil(abs(total) / self.turn_step))
        part = total / n
        noise = rng.standard_normal(n)
        true_theta = state.true.theta
        turned = 0.0
        for k in range(n):
            actual = part / (1.0 + model.turn_scale_error)
            actual += model.turn_noise * math.sqrt(abs(part)) * float(noise[k])
            true_theta += actual
            turned += abs(actual)
        true = Pose2(state.true.x, state.true.y, wrap_angle(true_theta))
        odom = Pose2(state.odom.x, state.odom.y, wrap_angle(state.odom.theta + total))
        return replace(state, true=true, odom=odom, turned=state.turned + turned, collided=False)

    def translate(self, state: RobotState, distance: float, rng: np.random.Generator) -> RobotState:
        """Drive straight by ``distance`` [m] (negative: backwards) as measured by odometry.

        Stops at the first contact with the world.

        Returns
        -------
        RobotState
            The new state; ``collided`` says whether the robot stopped short.
        """
        _check(state, rng)
        total = _num(distance, "distance")
        model = self.odometry
        n = max(1, math.ceil(abs(total) / self.step))
        part = total / n
        draws = rng.standard_normal((n, 2))  # all draws up front: replays stay aligned
        x, y, theta = state.true.x, state.true.y, state.true.theta
        ox, oy, oth = state.odom.x, state.odom.y, state.odom.theta
        travelled = 0.0
        collided = False
        for k in range(n):
            ds = abs(part)
            true_len = part / (1.0 + model.scale_error)
            true_len += model.distance_noise * math.sqrt(ds) * float(draws[k, 0])
            dtheta = model.heading_drift * ds + model.heading_noise * math.sqrt(ds) * float(
                draws[k, 1]
            )
            # Heading changes evenly along the substep: move along the mean heading.
            mid = theta + dtheta / 2
            nx, ny = x + true_len * math.cos(mid), y + true_len * math.sin(mid)
            frac = 1.0
            if self.world.collides((nx, ny), self.radius):
                frac = self._contact(x, y, nx, ny)
                collided = True
            x, y = x + frac * (nx - x), y + frac * (ny - y)
            theta += frac * dtheta
            travelled += frac * abs(true_len)
            ox += frac * part * math.cos(oth)
            oy += frac * part * math.sin(oth)
            if collided:
                break
        return replace(
            state,
            true=Pose2(x, y, wrap_angle(theta)),
            odom=Pose2(ox, oy, oth),
            travelled=state.travelled + travelled,
            collided=collided,
        )

    def _contact(self, x0: float, y0: float, x1: float, y1: float) -> float:
        """Largest fraction of the move (x0, y0) → (x1, y1) that stays free (bisection)."""
        lo, hi = 0.0, 1.0
        length = math.hypot(x1 - x0, y1 - y0)
        while (hi - lo) * length > self.contact_tol:
            mid = (lo + hi) / 2
            if self.world.collides((x0 + mid * (x1 - x0), y0 + mid * (y1 - y0)), self.radius):
                hi = mid
            else:
                lo = mid
        return lo

    def execute(
        self, state: RobotState, motions: Iterable[Motion], rng: np.random.Generator
    ) -> RobotState:
        """Run commands in order; stop after the first one cut short by contact."""
        for motion in motions:
            if not isinstance(motion, Motion):
                raise ValueError(f"motions must be Motion values, got {type(motion).__name__}")
            if motion.kind == "rotate":
                state = self.rotate(state, motion.amount, rng)
            else:
                state = self.translate(state, motion.amount, rng)
                if state.collided:
                    break
        return state

    def go_to(self, state: RobotState, x: float, y: float, rng: np.random.Generator) -> RobotState:
        """Turn towards (x, y) and drive there, both in the ``odom`` frame (what the robot knows).

        The odometry pose ends at (x, y) unless contact stopped the robot; the true pose ends
        wherever the odometry errors took it.
        """
        return self.execute(state, go_to_motions(state.odom, x, y), rng)

    def follow(
        self, state: RobotState, waypoints: Sequence[tuple[float, float]], rng: np.random.Generator
    ) -> RobotState:
        """:meth:`go_to` each ``odom``-frame waypoint in turn, stopping at the first contact."""
        for wx, wy in waypoints:
            state = self.go_to(state, wx, wy, rng)
            if state.collided:
                break
        return state


def _check(state: RobotState, rng: np.random.Generator) -> None:
    if not isinstance(state, RobotState):
        raise ValueError(f"state must be a RobotState, got {type(state).__name__}")
    if not isinstance(rng, np.random.Generator):
        raise ValueError(f"rng must be a numpy.random.Generator, got {type(rng).__name__}")
