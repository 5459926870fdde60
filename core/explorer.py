"""Breadth-first exploration of a floor: the paper's method as a sequence of events.

The robot explores the space it is in (sonar sweeps from several positions, a rectangle fit,
then a loop along the walls that finds the passages and corrects its pose), goes through one
unexplored passage, explores the space behind it, and so on, breadth first, until no passage
is left. :class:`Explorer` runs this one :class:`~core.events.Event` at a time.

The pose is corrected (when pose correction is on) against the rectangle of the space the robot
is in: the heading from the drift of a side range along a wall (wall following, and any
straight leg beside a wall), the position by proportion from one ring firing (a fix that would
jump more than :data:`MAX_POSITION_FIX` is refused), the heading, the position along a wall and
the distance from it at a mapped door found again with the side sonar (however far the pose is
off across that wall, up to :data:`MAX_DOOR_WALL_FIX`), after every try at a door failed the
heading and the position from a sweep (:meth:`Explorer._relocalise`). With anchors (pose
correction on or off), every space shares the first one's axes, as the paper's floors do: the
heading is corrected by how far a new space's first rectangle, fitted from one spot, is turned
off them, and a space's final rectangle is turned onto them, and the robot's pose with it (left
a degree or two off, the doors placed along a long wall were off by tenths of a metre, and so
was every room behind them). With pose correction, the odometry's distance scale is learned
from the position fixes (:meth:`Explorer._learn_scale`) and every later distance scaled by it.
A space's final rectangle has no side the sonar saw through, nor one with a wall close behind
it (furniture standing before a wall: :meth:`Explorer._fit_enclosing`). With anchors, a new
space is placed so that the door it was entered by has one place from both sides; from inside,
that place is the mean of where the wall following saw the door's opening and where the first
rectangle, fitted a step past the door, put it (:func:`_carried_offset`). Passages are the
openings the side sonar sees in the wall followed, and doors flush with a corner, which it does
not: one the side runs into, seen through by the front sonar (:meth:`Explorer._door_ahead`; a
side driven along no wall, across an open end the fit closed, backs out of that door's mouth),
and one the corner the side stops at cuts short (:func:`_cut_at_corner`). An opening wider than
a door that runs on into a corner (a corridor leaving there, or a wall out of sight) is a
passage only in a space with no other way on; elsewhere it is set aside, and tried once every
passage has been, where it leads out of every space mapped by then. A try at a door that
reached none of its approaches (the robot wedged against something it believes far off) is not
the door's fault: the robot drives out the way a sweep reads farthest, fixes its pose, and
tries the door again later (:meth:`Explorer._escape`). A first space left with no way on (no
door, no open side, no corridor leaving at a corner, where the exploration would end) takes an
opening the wall following saw outside its final rectangle for one, through the side it lies
beyond (:meth:`Explorer._way_out`): the space is no rectangle, and the fit took part of it for
the whole. In every other space, a door-wide such opening beyond a corridor's end (a door in an
end wall the rectangle stops short of) is tried last of all, once the corner openings set aside
have been, where it leads out of every space mapped by then and onto no passage; it joins the
map only once the robot is through it, and the space behind is not anchored to it (it stands on
the wall, the door beyond it), nor to a first space's way out. A first space's final rectangle
that leaves out the spot the space was first swept from (the loop drove on out of a door flush
with a corner, along the wall beyond, and the refit took the space out there) gives way to the
rectangle the loop began with, and the opening the loop drove out through is a passage
(:meth:`Explorer._exit_opening`). A run about to end in its first space, every way out of it
given up, drives that space's walls once more from a pose a sweep fixed, and tries the doors
given up again from the pose the loop fixed (:meth:`Explorer._loop_again`). A wall loop that
strays out of its space's refitted rectangle comes back to the start of its next side and goes
on, until every wall has been driven along. With open ends (:attr:`ExploreOptions.open_ends`),
a stretch of a space's final rectangle that the beams fired in it looked through and nowhere
echoed at (:func:`core.frontiers.open_stretches`: the rest of a corridor or hall, out of the
sonars' reach, that the fit closed across) is a way on too, tried after the corner openings set
aside; the space beyond is not anchored to it (no door is there). Once nothing is left to
explore, the map is relaxed (:func:`core.mapper.relax`: rooms side by side share a wall,
whatever chains of doors placed them) and the robot moved with the space it is in; then a space
that spaces mapped before it cover for the most part (a robot lost, or back where it was,
fitted one of them again) is taken for the one it overlaps most
(:meth:`Explorer._merge_duplicates`). The first space is explored before the distance scale is
learned: where it is longer than the sonar reaches, its length may be the wheels' reading, and
it is rescaled by the learned scale if the map then agrees with itself better
(:meth:`Explorer._rescaled_root`). A sweep's run of readings at one depth is taken for a wall
seen square on only if the beams along that wall's normal do not see through it: a door jamb's
edge echoes at one depth too (:meth:`Explorer._sweep_shift`). The first sweep, at the start,
reads the range to the edges of the first space's doors as well: a start facing a door sees no
wall there, only the jambs (:meth:`Explorer._register_start`).

What the robot knows and what the simulator knows are kept apart: the mapper sees only
odometry and sonar ranges; the true pose (``world``) is used to simulate them, to keep the
robot from driving into walls it has not mapped (as a real robot's bumpers and local obstacle
avoidance would), and to report errors.

Frames: the mapper works in a frame that starts equal to ``odom``; the map frame of the
output is that frame moved to the first space's centre (fixed once that space is explored).
Event payloads give the true pose in ``world``, odometry in ``odom`` and everything the
mapper believes in ``map``.
"""

from __future__ import annotations

import functools
import math
from collections import deque
from collections.abc import Callable, Generator, Iterator, Sequence
from dataclasses import dataclass, field, replace
from typing import Any, NamedTuple

import numpy as np
import numpy.typing as npt
from numba import njit

from core.correction import heading_error_from_residuals, jamb_echoes, position_by_proportion
from core.doors import find_openings
from core.events import Event, EventKind
from core.floorplan import FloorPlan
from core.frontiers import Rays, open_stretches
from core.geometry import Pose2, wrap_angle
from core.hough import FlatAccumulatorError, HoughGrid, fit_rectangle
from core.mapper import (
    WALLS,
    HybridMap,
    Passage,
    Space,
    anchor_delta,
    map_number,
    place_passage,
    relax_cost,
)
from core.robot import ROBOT_RADIUS, OdometryModel, Robot, RobotState
from core.sonar import SonarModel, SonarSpec, rotating_sonar, simulate_scan, six_sonar_ring
from core.sweeps import square_on_walls, sweep_axes
from core.world import World

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]


def constant_depth_runs(ranges: FloatArray, tol: float = 0.02, min_run: int = 3) -> list[IntArray]:
    """Runs of consecutive readings of a sweep (circular) at one depth, within ``tol`` of
    it (relative, at least 2 cm): walls and corners seen square on."""
    n = len(ranges)
    finite = np.isfinite(ranges)
    if not finite.any():
        return []
    start = 0 if finite.all() else int(np.argmin(finite))
    out: list[IntArray] = []
    current: list[int] = []
    for k in [(start + i) % n for i in range(n)]:
        r = float(ranges[k])
        if (
            current
            and finite[k]
            and abs(r - float(np.median(ranges[current]))) <= max(0.02, tol * r)
        ):
            current.append(k)
            continue
        if len(current) >= min_run:
            out.append(np.array(current))
        current = [k] if finite[k] else []
    if len(current) >= min_run:
        out.append(np.array(current))
    return out


def _scaled_about(pose: Pose2, space: Space, scale: tuple[float, float]) -> Pose2:
    """``pose`` with its position scaled about ``space``'s centre by ``scale`` along the
    space's width and height (its heading kept)."""
    centre = np.array([space.x, space.y])
    u, v = space.tangent("bottom"), space.tangent("right")
    d = pose.xy - centre
    xy = centre + u * float(d @ u) * scale[0] + v * float(d @ v) * scale[1]
    return Pose2(float(xy[0]), float(xy[1]), pose.theta)


# Ring indices of the default six-sonar ring (core.sonar.six_sonar_ring).
FRONT, FRONT_LEFT, LEFT, REAR, RIGHT, FRONT_RIGHT = range(6)
#: Openings wider than this are no door: a wall out of sight, or an open side into more of
#: the space (see :data:`MAX_OPEN_WIDTH`) [m].
MAX_DOOR_WIDTH = 2.5
#: A side reading this much longer than the follow distance is open: through a door in a
#: thick wall the beam's edge still catches the jamb's far end, a wall's thickness longer [m].
OPEN_MARGIN = 0.3
#: … but only around readings this much longer, or with no echo: ranges rising slowly past
#: OPEN_MARGIN are the robot drifting off a wall, not a door [m].
CLEAR_MARGIN = 0.5
#: Widest open side taken for a passage into the rest of a space that is no rectangle [m].
MAX_OPEN_WIDTH = 5.0
#: A wall ahead at least this much beyond the follow distance, where the fit put the next
#: wall, makes what the front sonar sees at the follow distance a step in the wall followed,
#: at most MAX_STEP_DEPTH deep, gone around at most MAX_STEPS times per side [m, m, count].
STEP_CLEAR = 3.0
MAX_STEP_DEPTH = 1.5
MAX_STEPS = 3
#: Clearance [m] the way to a scan position pushed past an unseen side must keep: a door
#: leaves the robot less, a corridor running on out of range more.
SCAN_PUSH_CLEARANCE = 0.4
#: Farthest inside the refitted wall a corner opening (:attr:`SideOpening.corner`) may be
#: seen from [m]: beside a step gone around at the wall's end.
CORNER_DEPTH = 2.0
#: … and at least half of a corner opening's readings must be this much longer than the
#: follow distance (or have no echo) [m]: a corridor's far wall, not a wall behind furniture.
CORNER_CLEAR = 2.0
#: How much nearer the wall ahead than the follow distance a side must end, and how far past
#: that wall the front sonar must then read, for a door at the corner ahead [m].
DOOR_MOUTH_DEPTH = 0.15
DOOR_SEEN_PAST = 1.0
#: Farthest inside the refitted wall a door ahead (:attr:`SideOpening.ahead`) may be placed
#: [m]: the first fits of a room that is no rectangle move its walls by half a metre.
AHEAD_DEPTH = 1.0
#: How far past the robot's axis a door at the corner ahead is taken to run [m]: a jamb
#: nearer than this would have echoed into the front beam.
DOOR_JAMB_PAST = 0.15
#: Fewest and most last readings of a side, seen through the wall followed, that make a door
#: running on into the corner the side ended at (:func:`_cut_at_corner`): more are a longer
#: stretch seen through, the end of furniture followed, not a door the corner cut short.
CUT_READINGS = (2, 5)
#: … each deeper than the follow distance by this much, or without echo [m]: a room or a
#: corridor past the door, not a wall a little behind the furniture followed.
CUT_DEPTH = 1.0
#: Most sides one wall-following loop drives (four make a loop of a well-fitted rectangle).
MAX_SIDES = 8
#: How deep inside another mapped space the robot must stand for a wall-following side to
#: end there: the side went out of an open end (a corridor's) into the space it opens on [m].
OTHER_SPACE_DEPTH = 0.3
#: Nearest a fitted side may be and still go unechoed by the beams facing it, as a wall [m].
OPEN_SIDE_RANGE = 1.5
#: Most sides of a final fit set aside as seen through (furniture taken for a wall).
MAX_SEE_THROUGH = 3
#: How far behind a fitted side a line of echoes shows the wall that furniture standing in
#: front of it hides [m]: farther than the wall's echoes stray, nearer than a room's depth.
BEHIND_RANGE = (0.5, 1.0)
#: … and the least share of the side's own votes that line must hold.
BEHIND_SHARE = 0.15
#: Most the first rectangle's wall with the entry on it may differ in length from the final
#: one's for the entry's place along it to be carried from one to the other [m].
CARRY_LENGTH = 0.3
#: A run of constant depth no wall takes is a door jamb's edge read this close to its
#: range [m] (Explorer._sweep_shift).
EDGE_RANGE_TOLERANCE = 0.1
#: A run of constant depth is taken for a wall seen square on only if some beam within a
#: quarter beam of the wall's normal reads no further than this times its depth.
SWEEP_EDGE_RATIO = 1.1
#: The first space is rescaled by the learned odometry scale only when that changes its
#: length by this fraction or more (Explorer._rescaled_root).
ROOT_RESCALE_MIN = 0.005
#: A straight leg's heading fix is taken only within what odometry can have turned since
#: the heading was last fixed: a base [rad], per metre driven [rad/m], per radian turned.
LEG_GATE = (math.radians(3.0), math.radians(0.6), 0.03)
#: Share of each wall a space's wall loop drives along before the loop ends: in the first
#: space, and in a space entered by a door, where a loop that started mid-wall (its first
#: rectangle too short) drives that wall again to its corner.
LOOP_FOLLOWED = (0.6, 0.9)
#: A side whose wall the side sonar saw at the follow distance for less than this share of
#: its readings was driven along no wall: an open end the fit closed.
OPEN_SIDE_SHARE = 0.3
#: Passages this near a door's wall line, across it, are doors of the same wall [m].
DOOR_LINE_TOL = 0.5
#: How far the robot drives out into the open when every way to a door was blocked [m].
ESCAPE_DISTANCE = 1.0
#: How far outside the first space's rectangle a sweep of it may have been taken [m].
HOLD_MARGIN = 0.3
#: Widest opening seen beyond a space's walls that is tried once nothing else is left [m]
#: (a door with the beam's footprint; wider ones lead on into halls, mapped wrong).
LAST_RESORT_WIDTH = 1.3
#: A space this many times longer than wide is a corridor [-].
CORRIDOR_ASPECT = 2.5
#: Largest position correction taken from one ring firing against a rectangle [m].
MAX_POSITION_FIX = 0.4
#: … and along an axis where two opposite walls confirm it [m]
MAX_PAIRED_FIX = 1.0
#: How far off a sweep after failed tries at a door finds the robot [m]: within the first,
#: or, when no wall the sweep saw lies that near where the pose puts one, within the second.
RELOCALISE_REACH = (1.0, 2.0)
#: Largest distance fix taken from the wall beside a door found again [m]: the robot holds
#: the follow distance by its side sonar, so the wall's readings differ from what the pose
#: expects by the pose's error across it, however large.
MAX_DOOR_WALL_FIX = 0.75
#: Weight of the prior (gain 1) in the least squares of the odometry's distance scale [m²],
#: and the most the learned scale may differ from 1 (a Pioneer's wheels are a few % off).
SCALE_PRIOR = 20.0
MAX_SCALE_ERROR = 0.05
#: Largest heading fix taken from the walls one sweep sees square on [rad]
#: (:meth:`Explorer._sweep_heading`); past 45° a quarter turn is ambiguous …
MAX_SWEEP_HEADING_FIX = math.radians(30.0)
#: … how near where the rectangle puts it such a wall must be read [m] (a position a metre
#: off is what the sweep after a failed passage also fixes) …
SWEEP_WALL_TOLERANCE = 0.6
#: … and how closely [rad] the walls seen must agree on the turn.
SWEEP_HEADING_SPREAD = math.radians(4.0)
#: The reason of the position fixes made while following a wall.
WALL_FOLLOWING = "wall following"
#: How far [deg] a later space's fits may turn off the shared axes, with pose correction and
#: without it. Corrected, the heading is held within a degree or two; uncorrected, it carries
#: every turn's and every metre's drift since the last space (10-30° at the default odometry
#: errors), which the anchored map's parallel axes take out.
AXES_SPAN_DEG = (3.0, 10.0)
#: Share of a space's area that spaces mapped before it must cover for it to be taken for
#: one of them at the end of a run (Explorer._merge_duplicates).
DUPLICATE_SHARE = 0.3
#: How near where the first space's rectangle puts it the first sweep must read a wall to
#: place the start [m], with pose correction and without it.
START_WALL_TOLERANCE = (0.5, 1.0)


class SideOpening(NamedTuple):
    """An opening seen by the side sonar while following one wall of a space."""

    wall: str  # the wall followed when it was seen
    xy: FloatArray  # its centre, in the mapper's frame [m]
    width: float  # its width along the wall, with the beam's footprint [m]
    #: Wider than a door and running on to where the side began or ended: the wall was not
    #: there from one end on (a corridor leaving at the corner). Taken for a passage only
    #: in a space with no other way on.
    corner: bool
    #: A door at the corner ahead, in the next wall, that the front sonar looked through at
    #: the side's end (:meth:`Explorer._door_ahead`): ``wall`` is that next wall.
    ahead: bool = False


@dataclass(frozen=True)
class ExploreOptions:
    """Settings of one exploration; the same options and seed replay it bit for bit.

    Parameters
    ----------
    seed : int
        Seed of every random draw (sonar, odometry, choice of scan positions).
    anchors : bool
        Place each new space so that the passage it was entered through has one position,
        on the first space's axes (the heading turned with it).
    pose_correction : bool
        Recompute the pose against the walls of the current space.
    open_ends : bool
        Take the stretches of a space's walls that its beams looked through for ways on,
        tried once every passage has been (:func:`~core.frontiers.open_stretches`): the
        rest of a corridor or hall the fit closed across. Off by default: with the default
        odometry errors the robot is often lost by then, and maps the rest out of place
        (``benchmarks/README.md``).
    sonar_noise : float
        Range noise as a fraction of the range.
    multipath : float
        Probability that a firing without an echo returns a phantom.
    odometry_noise : float
        Scale on every odometry error of the default Pioneer-like model (0: perfect).
    max_events : int
        Step budget: the exploration stops after this many events.
    scan_positions : int
        Sweeps per space after the first, each from a random collision-free position.
    cell, theta_step_deg, band
        The Hough grid of the space fits [m, deg, cells].
    follow_distance : float
        Distance from the walls the robot keeps while following them [m].
    wall_gap : float
        Thickness assumed for the wall between two spaces when anchoring [m].
    robot_radius : float
        The robot's radius [m]; narrower passages are not driven through.
    max_range : float
        The sonars' maximum range [m].
    """

    seed: int = 0
    anchors: bool = True
    pose_correction: bool = True
    open_ends: bool = False
    sonar_noise: float = 0.01
    multipath: float = 0.3
    odometry_noise: float = 1.0
    max_events: int = 200_000
    scan_positions: int = 3
    cell: float = 0.05
    theta_step_deg: float = 1.0
    band: int = 1
    follow_distance: float = 0.6
    wall_gap: float = 0.1
    robot_radius: float = ROBOT_RADIUS
    max_range: float = 5.0

    def __post_init__(self) -> None:
        for name in ("anchors", "pose_correction", "open_ends"):
            if not isinstance(getattr(self, name), bool):
                raise ValueError(f"{name} must be true or false, got {getattr(self, name)!r}")
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or self.seed < 0:
            raise ValueError(f"seed must be a whole number >= 0, got {self.seed!r}")
        checks = {
            "sonar_noise": (0.0, 0.5),
            "multipath": (0.0, 1.0),
            "odometry_noise": (0.0, 10.0),
            "cell": (0.005, 1.0),
            "theta_step_deg": (0.1, 45.0),
            "follow_distance": (0.35, 2.0),
            "wall_gap": (0.0, 0.5),
            "robot_radius": (0.05, 1.0),
            "max_range": (1.0, 20.0),
        }
        for name, (lo, hi) in checks.items():
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int | float):
                raise ValueError(f"{name} must be a number, got {value!r}")
            if not (math.isfinite(value) and lo <= value <= hi):
                raise ValueError(f"{name} must be in [{lo}, {hi}], got {value!r}")
        for name, lo, hi in (
            ("max_events", 1, 10_000_000),
            ("scan_positions", 0, 20),
            ("band", 0, 10),
        ):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or not lo <= value <= hi:
                raise ValueError(f"{name} must be a whole number in [{lo}, {hi}], got {value!r}")

    def odometry_model(self) -> OdometryModel:
        """The Pioneer-like odometry model with every error scaled by ``odometry_noise``."""
        base = OdometryModel()
        k = self.odometry_noise
        return OdometryModel(
            scale_error=base.scale_error * k,
            heading_drift=base.heading_drift * k,
            turn_scale_error=base.turn_scale_error * k,
            distance_noise=base.distance_noise * k,
            heading_noise=base.heading_noise * k,
            turn_noise=base.turn_noise * k,
        )

    def sonar_model(self) -> SonarModel:
        """The sonar model with this noise and multipath rate."""
        return SonarModel(noise_frac=self.sonar_noise, multipath_prob=self.multipath)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready fields."""
        return {k: getattr(self, k) for k in self.__dataclass_fields__}


@dataclass
class _Trajectory:
    distance: list[float] = field(default_factory=list)
    true: list[tuple[float, float, float]] = field(default_factory=list)
    odom: list[tuple[float, float, float]] = field(default_factory=list)
    estimate: list[tuple[float, float, float]] = field(default_factory=list)
    space: list[int | None] = field(default_factory=list)


def _off_axes(theta: float, axes: float) -> float:
    """How far the orientation ``theta`` is turned off the axes ``axes``, modulo a quarter
    turn, in (−π/4, π/4] [rad]."""
    rel = wrap_angle(theta - axes)
    return rel - round(rel / (math.pi / 2)) * (math.pi / 2)


def _line_behind(out: FloatArray, along: FloatArray, length: float, votes: int) -> float | None:
    """How far behind a fitted side a wall stands that furniture in front of it hides [m].

    ``out`` holds the echoes' distances beyond the side (outward), ``along`` their coordinates
    along it (both for echoes within its length), ``votes`` the side's own. The wall is a line
    of echoes parallel to the side, :data:`BEHIND_RANGE` behind it (too near for a room past a
    door), in a 0.2 m band holding at least :data:`BEHIND_SHARE` of the side's votes and seen
    along at least two of the side's quarter metres (five echoes each, counted from its end):
    a wall's stretches at the furniture's ends, not the blob a concave corner's echo leaves
    where the beam axes near it cross.
    ``None`` when there is no such line.
    """
    near, far = BEHIND_RANGE
    keep = (out > near) & (out < far)
    order = np.argsort(out[keep])
    close, where = out[keep][order], along[keep][order]
    if len(close) < 20:
        return None
    count = np.searchsorted(close, close + 0.2, side="right") - np.arange(len(close))
    best = int(np.argmax(count))
    if count[best] < max(20, BEHIND_SHARE * votes):
        return None
    band = slice(best, best + int(count[best]))
    bins = max(1, round(length / 0.25))
    seen = np.histogram(where[band], bins=bins, range=(-length / 2, length / 2))[0]
    if int(np.sum(seen >= 5)) < 2:
        return None
    return float(np.median(close[band]))


def _cut_at_corner(
    along: FloatArray,
    ranges: FloatArray,
    target: float,
    beam: float,
    ahead: float | None,
    narrowest: float,
) -> tuple[float, float] | None:
    """A door in the wall followed that runs on into the corner the side ended at, as
    (where along the side the side sonar began to see through it [m], its width [m]).

    ``along`` and ``ranges`` are the side sonar's readings in order along the side,
    ``target`` its reading at the follow distance, ``beam`` the beam's footprint on the wall
    there, ``ahead`` how far ahead the next wall stood when the side ended at the corner
    (None: it ended otherwise). The side stops a follow distance short of the corner, so
    the side sonar looks through such a door only for its last few readings, too few for an
    opening (:func:`~core.doors.find_openings`). Two to five of them (:data:`CUT_READINGS`),
    deeper than the follow distance by :data:`CUT_DEPTH` or without echo, make a door
    from where they began (less half the beam) to the corner. None for fewer or more, or
    for a door narrower than ``narrowest`` or wider than any door.
    """
    fewest, most = CUT_READINGS
    if ahead is None or len(ranges) <= fewest:
        return None
    deep = ~(ranges <= target + CUT_DEPTH)  # NaN, inf: no echo
    n = 0
    while n < len(deep) and deep[len(deep) - 1 - n]:
        n += 1
    if not fewest <= n <= most:
        return None
    first = float(along[len(along) - n])
    width = float(along[-1]) - first + beam / 2 + ahead
    if not narrowest <= width <= MAX_DOOR_WIDTH:
        return None
    return first, width


def _carried_offset(first: Space, final: Space, wall: str, point: FloatArray) -> float | None:
    """Where along ``final``'s ``wall`` the first rectangle ``first`` puts ``point`` [m].

    The first sweep in a space is taken a step past the door the robot came in by, so the
    first rectangle holds that door's place against the walls at its ends, before the wall
    following's drift. The place is carried by those ends: the same distance from each end
    wall both rectangles saw, averaged over the two. ``None`` when neither end was seen by
    both, or the walls' lengths differ by more than :data:`CARRY_LENGTH` (the first sweep saw
    only part of the wall, a corridor's side).
    """
    half_first = first.wall_length(wall) / 2
    half_final = final.wall_length(wall) / 2
    if abs(half_first - half_final) > CARRY_LENGTH / 2:
        return None
    offset, _ = first.along(wall, point)
    # The offset grows toward the top (left and right walls) or the right (top and bottom).
    ends = ("bottom", "top") if wall in ("left", "right") else ("left", "right")
    carried = [
        sign * half_final + offset - sign * half_first
        for end, sign in zip(ends, (-1.0, 1.0), strict=True)
        if first.supported[WALLS.index(end)] and final.supported[WALLS.index(end)]
    ]
    return float(np.mean(carried)) if carried else None


@njit(cache=True, nogil=True)
def _swept_clear(a: FloatArray, b: FloatArray, segments: FloatArray, radius: float) -> bool:
    """Whether the segment a–b keeps at least ``radius`` from every segment [m]."""
    dx, dy = b[0] - a[0], b[1] - a[1]
    dd = dx * dx + dy * dy
    # The path's bounding box, grown by the radius: a segment wholly outside it is farther
    # than the radius from the path (a furnished floor has thousands, nearly all far off).
    lo_x, hi_x = min(a[0], b[0]) - radius, max(a[0], b[0]) + radius
    lo_y, hi_y = min(a[1], b[1]) - radius, max(a[1], b[1]) + radius
    for k in range(segments.shape[0]):
        px, py = segments[k, 0, 0], segments[k, 0, 1]
        qx, qy = segments[k, 1, 0], segments[k, 1, 1]
        if max(px, qx) < lo_x or min(px, qx) > hi_x or max(py, qy) < lo_y or min(py, qy) > hi_y:
            continue
        ex, ey = qx - px, qy - py
        denom = dx * ey - dy * ex
        wx, wy = px - a[0], py - a[1]
        if abs(denom) > 1e-12:
            t = (wx * ey - wy * ex) / denom
            u = (wx * dy - wy * dx) / denom
            if 0.0 <= t <= 1.0 and 0.0 <= u <= 1.0:
                return False  # the path crosses a wall
        ee = ex * ex + ey * ey
        for cx, cy in ((a[0], a[1]), (b[0], b[1])):  # path ends to the wall
            s = 0.0 if ee == 0 else min(1.0, max(0.0, ((cx - px) * ex + (cy - py) * ey) / ee))
            if math.hypot(px + s * ex - cx, py + s * ey - cy) < radius:
                return False
        for cx, cy in ((px, py), (px + ex, py + ey)):  # wall ends to the path
            s = 0.0 if dd == 0 else min(1.0, max(0.0, ((cx - a[0]) * dx + (cy - a[1]) * dy) / dd))
            if math.hypot(a[0] + s * dx - cx, a[1] + s * dy - cy) < radius:
                return False
    return True


@functools.lru_cache(maxsize=16)
def _mounts(sonars: tuple[SonarSpec, ...]) -> tuple[FloatArray, FloatArray, FloatArray]:
    """The ring's mount x, y [m] and yaws [rad], as arrays (computed once per ring)."""
    x, y, yaw = (
        np.array([s.x for s in sonars]),
        np.array([s.y for s in sonars]),
        np.array([s.yaw for s in sonars]),
    )
    for a in (x, y, yaw):
        a.flags.writeable = False  # shared by every firing of the ring
    return x, y, yaw


def _pose_tuple(p: Pose2) -> tuple[float, float, float]:
    return (p.x, p.y, p.theta)


class Explorer:
    """The exploration of one world, stepped one event at a time.

    Parameters
    ----------
    world : World
        What the sonar sees and the robot bumps into.
    start : Pose2
        The robot's true start pose (world frame).
    options : ExploreOptions
    name : str
        For messages and the map's metadata.
    start_axes : float, optional
        The true orientation [rad] of the room the robot starts in, where a truth outside
        the world knows it (an occupancy map's segmentation); the map is laid on the world
        with its first space on those axes (:attr:`map_to_world`). Without it, a world's
        labelled rooms give them.

    Examples
    --------
    >>> explorer = Explorer.from_plan(builtin_plan("empty_room"), ExploreOptions(seed=1))
    >>> while explorer.step() is not None:
    ...     pass
    >>> explorer.map_dict()["rooms"][0]["width"]  # doctest: +SKIP
    9.95
    """

    def __init__(
        self,
        world: World,
        start: Pose2,
        options: ExploreOptions | None = None,
        name: str = "",
        *,
        start_axes: float | None = None,
    ) -> None:
        if not isinstance(world, World):
            raise ValueError(f"world must be a World, got {type(world).__name__}")
        if start_axes is not None and not math.isfinite(start_axes):
            raise ValueError(f"start_axes must be a finite angle in radians, got {start_axes}")
        self._start_axes = start_axes
        self.options = ExploreOptions() if options is None else options
        if not isinstance(self.options, ExploreOptions):
            raise ValueError(f"options must be ExploreOptions, got {type(options).__name__}")
        self.world = world
        self.name = name
        opts = self.options
        streams = np.random.SeedSequence(opts.seed).spawn(3)
        self._motion_rng = np.random.default_rng(streams[0])
        self._sonar_rng = np.random.default_rng(streams[1])
        self._plan_rng = np.random.default_rng(streams[2])
        self.robot = Robot(world, radius=opts.robot_radius, odometry=opts.odometry_model())
        self.state: RobotState = self.robot.start(start)
        self.ring: tuple[SonarSpec, ...] = six_sonar_ring(max_range=opts.max_range)
        self.sweep: tuple[SonarSpec, ...] = rotating_sonar(2.0, max_range=opts.max_range)
        self.sonar_model = opts.sonar_model()
        self.estimate = Pose2.identity()  # the mapper's belief, in its own frame
        # The odometry's distance scale, learned from the position fixes (see _learn_scale):
        # the gain on its translations, the travel since the last fix (scaled and raw,
        # mapper frame) and the least-squares sums, a prior of gain 1 in them.
        self._odometry_gain = 1.0
        self._travel = np.zeros(2)
        self._travel_raw = np.zeros(2)
        self._gain_sums = [SCALE_PRIOR, SCALE_PRIOR]
        self.map = HybridMap()
        self.phase = "start"
        self.current: int | None = None
        self.seq = 0
        self.done = False
        self.reason: str | None = None
        self.counters = {
            "sweeps": 0,
            "ring_firings": 0,
            "fits": 0,
            "corrections": 0,
            "collisions": 0,
            "traversals": 0,
            # Passages given up: the robot never got near the door (it could not get back
            # to the door's space, or it was lost there), or it got to the door and could
            # not get through.
            "passages_unreached": 0,
            "passages_failed": 0,
            # Passages out of a first space that had no other way on (Explorer._way_out).
            "ways_out": 0,
            # Wall loops brought back into their space after straying out of it.
            "loop_returns": 0,
            # First spaces kept as the loop began them, their refit having left the start out.
            "first_space_kept": 0,
            # Runs that would have ended in their first space, its walls driven once more.
            "second_loops": 0,
            # Corner openings set aside, then taken for passages once nothing else was left.
            "reserve_passages": 0,
            # Openings seen beyond a space's walls, tried once nothing else was left, and
            # driven through.
            "last_resort_passages": 0,
            # Stretches of a space's walls its beams looked through, taken for passages.
            "open_stretches": 0,
            # Spaces found at the end to lie mostly inside spaces mapped before them, and
            # taken for those.
            "spaces_merged": 0,
        }
        self._frame = Pose2.identity()  # the first space's frame in the mapper's frame
        self._from_mapper = self._frame.inverse()  # mapper frame -> map frame
        self._fired_points: FloatArray = np.zeros((0, 2))
        # The beams fired since the space being explored was entered (None between spaces):
        # (transducer positions, axis directions, ranges), seen from the estimate.
        self._rays: list[tuple[FloatArray, FloatArray, FloatArray]] | None = None
        # The start in the mapper's frame: identity, until the first sweep (taken there) is
        # registered against the first space's final rectangle.
        self._start = Pose2.identity()
        self._first_sweep: FloatArray | None = None
        # The travel while the first space was explored, scaled by the gain and raw [m].
        self._root_travel = [0.0, 0.0]
        # Distance driven [m] and turned [rad] since the heading was last fixed.
        self._since_heading_fix = [0.0, 0.0]
        self._last_sweep: tuple[FloatArray, Pose2] | None = None
        self._frame_fixed = False
        self._queue: deque[int] = deque()
        # Corner openings of spaces that had another way on: (space id, wall, offset along
        # it, width), tried once every passage has been.
        self._reserve: deque[tuple[int, str, float, float]] = deque()
        # Stretches of a space's walls its beams looked through (the same tuples), tried
        # after those, and openings seen beyond the walls of a space, tried last.
        self._open_ends: deque[tuple[int, str, float, float]] = deque()
        self._last_resort: deque[tuple[int, str, float, float]] = deque()
        # Passages put on a wall for an opening seen beyond it: the space behind is not
        # anchored to them (the opening is not where the passage is).
        self._off_wall: set[int] = set()
        self._tries: dict[int, int] = {}
        # Passages given up, and the counter each was counted in.
        self._given_up: dict[int, str] = {}
        self._approached = True
        self._beyond: tuple[FloatArray, FloatArray] | None = None
        self._trajectory = _Trajectory()
        self._record()
        self._events = self._run()

    @classmethod
    def from_plan(cls, plan: FloorPlan, options: ExploreOptions | None = None) -> Explorer:
        """An exploration of a floor plan, starting at its ``start`` pose."""
        return cls(World.from_plan(plan), plan.start, options, name=plan.name)

    # ---- stepping ---------------------------------------------------------------------------

    def step(self) -> Event | None:
        """The next event, or None once the exploration is done."""
        if self.done:
            return None
        if self.seq >= self.options.max_events:
            self.done = True
            self.reason = "budget"
            return None
        try:
            return next(self._events)
        except StopIteration:
            self.done = True
            return None

    def run(self) -> int:
        """Step to the end; returns the number of events."""
        while self.step() is not None:
            pass
        return self.seq

    # ---- frames and reports -----------------------------------------------------------------

    @property
    def map_frame(self) -> Pose2:
        """The map frame in the mapper's frame: the first space's centre and axes."""
        return self._frame

    @property
    def map_to_world(self) -> Pose2:
        """The map frame in the world frame: only the simulator knows it.

        The map frame's origin is the first space's centre, placed where the robot's own
        estimate puts it (through the true start pose and where the first sweep puts the start
        against that space); its axes are the first space's axes, whose orientation in the
        world no sonar can observe: they are taken as the true axes of the room the robot
        started in (the quarter turn nearest the robot's estimate), the map turned about the
        start so that the start stays where the robot knows it is. Those axes are
        ``start_axes`` where given, else the world's labelled room's; with neither (a map
        without ground truth), the robot's estimate is used for the orientation too.
        """
        believed = self._world_from_mapper() @ self._frame
        axes = self._true_start_axes()
        if axes is None:
            return believed
        turns = round(wrap_angle(believed.theta - axes) / (math.pi / 2))
        theta = axes + turns * (math.pi / 2)
        # Turned about the start, the one place whose world pose the robot knows: where the
        # map puts the start stays on the true start.
        start = (self._frame.inverse() @ self._start).xy
        c, s = math.cos(theta), math.sin(theta)
        at = self.state.odom_origin
        return Pose2(
            at.x - (c * start[0] - s * start[1]), at.y - (s * start[0] + c * start[1]), theta
        )

    def _true_start_axes(self) -> float | None:
        """The true orientation of the start room's axes [rad], if anything knows it."""
        if self._start_axes is not None:
            return self._start_axes
        start = self.state.odom_origin
        room = self.world.room_of(start.x, start.y)
        if room is None or self.world.box_rooms is None:
            return None
        for box, label in zip(self.world.free_boxes, self.world.box_rooms, strict=True):
            if label == room:
                return float(box[2])
        return None

    def first_space_error(self) -> dict[str, float] | None:
        """How far the mapper turned the first space from its true axes [deg]."""
        if not self._frame_fixed or self._true_start_axes() is None:
            return None
        believed = self._world_from_mapper() @ self._frame
        return {
            "theta_deg": math.degrees(abs(wrap_angle(believed.theta - self.map_to_world.theta)))
        }

    def _world_from_mapper(self) -> Pose2:
        """The mapper's frame in the world: the true start, less where the mapper puts it."""
        return self.state.odom_origin @ self._start.inverse()

    def _to_map(self, pose: Pose2) -> Pose2:
        return self._from_mapper @ pose

    def corrected_pose(self) -> Pose2:
        """Where the mapper believes the robot is, in the map frame."""
        return self._to_map(self.estimate)

    def pose_errors(self) -> dict[str, float]:
        """Position errors [m] of odometry and of the corrected pose against the truth."""
        true = self.state.true
        odom = self.state.odom_in_world
        corrected = self.map_to_world @ self.corrected_pose()
        return {"odometry": true.distance_to(odom), "corrected": true.distance_to(corrected)}

    def snapshot(self) -> dict[str, Any]:
        """The whole current state, JSON-ready."""
        return {
            "phase": self.phase,
            "space": self.current,
            "done": self.done,
            "reason": self.reason,
            "seq": self.seq,
            "poses": {
                "true": self.state.true.to_dict(),
                "odom": self.state.odom.to_dict(),
                "corrected": self.corrected_pose().to_dict(),
            },
            "pose_error": self.pose_errors(),
            "distance": self.state.travelled,
            "counters": {
                **self.counters,
                "spaces": len(self.map.spaces),
                "passages": len(self.map.passages),
                "events": self.seq,
            },
            "map": self.map_dict(),
        }

    def map_dict(self) -> dict[str, Any]:
        """The map of SPEC §5, with the trajectory and counters."""
        frame = self.map_frame.inverse()
        traj = self._trajectory
        return {
            "format": "roomgraph.map/1",
            "name": self.name,
            **self.map.in_frame(frame).to_dict(),
            "map_to_world": {k: map_number(v) for k, v in self.map_to_world.to_dict().items()},
            "odom_to_world": {
                k: map_number(v) for k, v in self.state.odom_origin.to_dict().items()
            },
            "options": self.options.to_dict(),
            "trajectory": {
                "distance": list(traj.distance),
                "true": [list(p) for p in traj.true],
                "odom": [list(p) for p in traj.odom],
                "corrected": [list(_pose_tuple(frame @ Pose2(*p))) for p in traj.estimate],
                "space": list(traj.space),
            },
            "stats": {
                "first_space_error": self.first_space_error(),
                "odometry_gain": self._odometry_gain,
                "events": self.seq,
                "distance": self.state.travelled,
                "done": self.done,
                "reason": self.reason,
                **self.counters,
            },
        }

    # ---- events -----------------------------------------------------------------------------

    def _event(self, kind: EventKind, data: dict[str, Any] | Callable[[], dict[str, Any]]) -> Event:
        event = Event(self.seq, kind, data)
        self.seq += 1
        return event

    def _pose_event(self) -> Event:
        state, frame, estimate, space = self.state, self._from_mapper, self.estimate, self.current
        return self._event(
            "pose",
            lambda: {
                "true": state.true.to_dict(),
                "odom": state.odom.to_dict(),
                "corrected": (frame @ estimate).to_dict(),
                "distance": state.travelled,
                "space": space,
            },
        )

    def _phase(self, phase: str, **extra: Any) -> Event:
        self.phase = phase
        return self._event("phase", {"phase": phase, "space": self.current, **extra})

    def _record(self) -> None:
        t = self._trajectory
        t.distance.append(self.state.travelled)
        t.true.append(_pose_tuple(self.state.true))
        t.odom.append(_pose_tuple(self.state.odom))
        t.estimate.append(_pose_tuple(self.estimate))
        t.space.append(self.current)

    # ---- sensing ----------------------------------------------------------------------------

    def _fire(self, sonars: tuple[SonarSpec, ...], label: str) -> tuple[FloatArray, Event]:
        """Fire ``sonars``; returns their ranges (inf: no echo) and the readings event."""
        scan = simulate_scan(self.world, self.state.true, sonars, self._sonar_rng, self.sonar_model)
        ranges = scan.ranges
        ranges.flags.writeable = False  # the event below reads it later
        hit = np.isfinite(ranges)
        est_points = self._beam_points(sonars, ranges)
        self._fired_points = est_points  # the last firing's points (mapper frame, inf kept)
        if self._rays is not None:
            self._rays.append(self._beam_origins(sonars) + (ranges,))
        frame, estimate, space = self._from_mapper, self.estimate, self.current

        def payload() -> dict[str, Any]:
            seen = est_points[hit]
            return {
                "sonars": label,
                "pose": (frame @ estimate).to_dict(),
                "ranges": [float(r) if np.isfinite(r) else None for r in ranges],
                "points": (frame.apply(seen) if len(seen) else seen).round(4).tolist(),
                "true_points": scan.points().round(4).tolist(),
                "space": space,
            }

        return ranges, self._event("readings", payload)

    def _beam_origins(self, sonars: tuple[SonarSpec, ...]) -> tuple[FloatArray, FloatArray]:
        """Where each of ``sonars`` stands and where its axis points, seen from the
        estimate: (N, 2) positions [m] and (N,) directions [rad] in the mapper's frame."""
        mx, my, yaw = _mounts(sonars)
        est = self.estimate
        c, s = math.cos(est.theta), math.sin(est.theta)
        origins = np.stack([est.x + c * mx - s * my, est.y + s * mx + c * my], axis=1)
        return origins, est.theta + yaw

    def _beam_points(self, sonars: tuple[SonarSpec, ...], ranges: FloatArray) -> FloatArray:
        """Every reading as a point on its beam axis, seen from the estimate (inf rows kept)."""
        origins, a = self._beam_origins(sonars)
        r = np.where(np.isfinite(ranges), ranges, np.nan)
        return np.stack([origins[:, 0] + r * np.cos(a), origins[:, 1] + r * np.sin(a)], axis=1)

    def _beam_dirs(
        self, sonars: tuple[SonarSpec, ...], ranges: FloatArray
    ) -> list[tuple[float, float | None]]:
        """(direction in the mapper's frame, distance from the robot's centre) per reading."""
        out: list[tuple[float, float | None]] = []
        for spec, r in zip(sonars, ranges, strict=True):
            along = spec.x * math.cos(spec.yaw) + spec.y * math.sin(spec.yaw)
            dist = float(r) + along if np.isfinite(r) else None
            out.append((self.estimate.theta + spec.yaw, dist))
        return out

    # ---- motion -----------------------------------------------------------------------------

    def _apply_odometry(self, before: RobotState) -> None:
        delta = before.odom.inverse() @ self.state.odom
        raw = np.array([delta.x, delta.y])
        if self.options.pose_correction:
            delta = Pose2(delta.x * self._odometry_gain, delta.y * self._odometry_gain, delta.theta)
        c, s = math.cos(self.estimate.theta), math.sin(self.estimate.theta)
        turn = np.array([[c, -s], [s, c]])
        self._travel += turn @ np.array([delta.x, delta.y])
        self._travel_raw += turn @ raw
        raw_length = float(np.hypot(raw[0], raw[1]))
        self._since_heading_fix[0] += raw_length
        self._since_heading_fix[1] += abs(delta.theta)
        if not self._frame_fixed:
            self._root_travel[0] += math.hypot(delta.x, delta.y)
            self._root_travel[1] += raw_length
        self.estimate = self.estimate @ delta
        if self.state.collided:
            self.counters["collisions"] += 1
        self._record()

    def _turn(self, angle: float) -> Iterator[Event]:
        if abs(angle) < 1e-9:
            return
        before = self.state
        self.state = self.robot.rotate(self.state, angle, self._motion_rng)
        self._apply_odometry(before)
        yield self._pose_event()

    def _drive(
        self,
        distance: float,
        chunk: float = 0.25,
        sense: bool = True,
        samples: list[tuple[float, FloatArray]] | None = None,
    ) -> Iterator[Event]:
        """Drive straight in chunks, firing the ring after each; stops at contact.

        With ``samples``, each firing is added to it as (distance driven so far, ranges)."""
        n = max(1, math.ceil(abs(distance) / chunk))
        for k in range(n):
            before = self.state
            self.state = self.robot.translate(self.state, distance / n, self._motion_rng)
            self._apply_odometry(before)
            yield self._pose_event()
            if sense:
                self.counters["ring_firings"] += 1
                r, event = self._fire(self.ring, "ring")
                yield event
                if samples is not None:
                    samples.append((abs(distance) * (k + 1) / n, r))
            if self.state.collided:
                return

    def _in_other_space(self, space_id: int) -> bool:
        """Whether the pose estimate stands well inside a mapped space other than
        ``space_id`` (by :data:`OTHER_SPACE_DEPTH`): spaces do not overlap, so the robot has
        left ``space_id``."""
        known = self.map.space_at(self.estimate.xy, margin=OTHER_SPACE_DEPTH)
        return known is not None and known.id != space_id

    def _ahead(self, distance: float) -> FloatArray:
        """The point ``distance`` [m] straight ahead of the pose estimate (mapper frame)."""
        heading = np.array([math.cos(self.estimate.theta), math.sin(self.estimate.theta)])
        return np.asarray(self.estimate.xy + distance * heading, dtype=np.float64)

    def _true_of(self, points: FloatArray) -> FloatArray:
        """Mapper-frame points where they truly are, given the current pose error."""
        return (self.state.true @ self.estimate.inverse()).apply(points)

    def _segment_free(self, a: FloatArray, b: FloatArray, clearance: float = 0.08) -> bool:
        """Whether the robot can drive from ``a`` to ``b`` (mapper frame) without contact.

        The simulator's stand-in for a real robot's bumpers and local obstacle avoidance: the
        disc swept along the true path must keep ``clearance`` from every wall (or, from a
        start nearer than that, the start's own), and both ends must stand in free space.
        """
        ends = self._true_of(np.stack([a, b]))
        radius = self.options.robot_radius + clearance
        if bool(self.world.collides_many(ends[1:], radius).any()):
            return False
        if _swept_clear(ends[0], ends[1], self.world.segments, radius):
            return True
        # A start already nearer a wall than that (the robot stopped against a door jamb)
        # keeps what it has: the robot may drive away or along, never nearer.
        start = float(self.world.clearance(float(ends[0, 0]), float(ends[0, 1])))
        if start >= radius or start < self.options.robot_radius:
            return False
        return bool(_swept_clear(ends[0], ends[1], self.world.segments, start - 1e-6))

    def _go_straight(
        self, target: FloatArray, samples: list[tuple[float, FloatArray]] | None = None
    ) -> Iterator[Event]:
        dx, dy = target - self.estimate.xy
        dist = math.hypot(dx, dy)
        if dist < 0.02:
            return
        yield from self._turn(wrap_angle(math.atan2(dy, dx) - self.estimate.theta))
        yield from self._drive(dist, samples=samples)

    def _go_through(self, target: FloatArray, space: Space | None) -> Iterator[Event]:
        """Drive to ``target`` in legs of at most 2.5 m, fixing the pose after each: the
        heading from the side sonars along a wall the leg runs beside, then the position."""
        correct = space is not None and self.options.pose_correction
        while True:
            offset = target - self.estimate.xy
            dist = float(np.hypot(*offset))
            last = dist <= 2.5 or not correct
            samples: list[tuple[float, FloatArray]] = []
            yield from self._go_straight(
                target if last else self.estimate.xy + offset * (2.0 / dist), samples
            )
            if self.state.collided or space is None or not correct:
                return
            fix = self._heading_from_leg(space, samples)
            if fix is not None:
                yield fix
            if last:
                return
            r, event = self._fire(self.ring, "ring")
            yield event
            fix = self._correct_position(space, r, "leg")
            if fix is not None:
                yield fix

    def _heading_from_leg(
        self, space: Space, samples: list[tuple[float, FloatArray]]
    ) -> Event | None:
        """Correct the heading from a straight leg driven beside a wall of ``space``.

        The left and right sonars read the walls the leg runs along; a heading error makes
        their ranges drift against what the rectangle expects (as in wall following). Only
        walls the fit saw, beams within 10° of their normal, and readings within 0.25 m of
        the expected range count. A wall slanted against the rectangle drifts too: the fix
        is taken only within what odometry can have turned the heading since it was last
        fixed (:data:`LEG_GATE`).
        """
        heading = self.estimate.theta
        rel = wrap_angle(heading - space.theta)
        if abs(rel - round(rel / (math.pi / 2)) * (math.pi / 2)) > 0.17:
            return None  # not along the walls
        estimates = []
        for index, sign in ((RIGHT, 1.0), (LEFT, -1.0)):
            spec = self.ring[index]
            along = spec.x * math.cos(spec.yaw) + spec.y * math.sin(spec.yaw)
            angle = heading + spec.yaw
            k = round(wrap_angle(angle - space.theta) / (math.pi / 2)) % 4
            wall = WALLS[k]
            if not space.supported[k]:
                continue
            normal = space.normal(wall)
            cos = math.cos(angle) * normal[0] + math.sin(angle) * normal[1]
            if cos < math.cos(0.17):
                continue
            s_list, e_list = [], []
            # Every sample was taken at the estimate the leg ended with, less what was driven
            # after it: the estimate moves along the heading only.
            end_xy, total = self.estimate.xy, samples[-1][0] if samples else 0.0
            step = np.array([math.cos(heading), math.sin(heading)])
            for driven, ranges in samples:
                r = float(ranges[index])
                if not math.isfinite(r):
                    continue
                xy = end_xy - step * (total - driven)
                _, inside = space.along(wall, xy)
                expected = inside / cos
                if abs(r + along - expected) < 0.25:
                    s_list.append(driven)
                    e_list.append(sign * (r + along - expected))
            delta = heading_error_from_residuals(s_list, e_list, min_span=0.8)
            if delta is not None:
                estimates.append(delta)
        if not estimates:
            return None
        turn = float(np.mean(estimates))
        driven, turned = self._since_heading_fix
        if abs(turn) > LEG_GATE[0] + LEG_GATE[1] * driven + LEG_GATE[2] * turned:
            return None
        before = self.estimate
        self.estimate = Pose2(before.x, before.y, before.theta + turn)
        return self._correction_event(before, "heading from leg")

    def _go_to(
        self, target: FloatArray, space: Space | None = None
    ) -> Generator[Event, None, bool]:
        """Drive to ``target`` (mapper frame), around obstacles through waypoints of ``space``.

        Returns (as the generator's value) whether the robot got within 0.15 m of it.
        """
        here = self.estimate.xy
        path = [target]
        if not self._segment_free(here, target) and space is not None:
            path = self._plan(here, target, space) or [target]
        for waypoint in path:
            yield from self._go_through(np.asarray(waypoint), space)
            if self.state.collided:
                yield from self._drive(-0.2, sense=False)
                return False
        return bool(np.hypot(*(self.estimate.xy - target)) < 0.15)

    def _plan(self, start: FloatArray, goal: FloatArray, space: Space) -> list[FloatArray] | None:
        """A shortest waypoint path inside ``space`` (centre, inner corners, wall midpoints)."""
        nodes = [start, goal, np.array([space.x, space.y])]
        for fu in (-1.0, -0.5, 0.0, 0.5, 1.0):
            for fv in (-1.0, -0.5, 0.0, 0.5, 1.0):
                u = fu * max(space.width / 2 - 0.7, 0.0)
                v = fv * max(space.height / 2 - 0.7, 0.0)
                nodes.append(space.pose.apply(np.array([u, v])))
        n = len(nodes)
        dist = np.full(n, np.inf)
        dist[0] = 0.0
        prev = [-1] * n
        done = [False] * n
        edges: dict[tuple[int, int], bool] = {}
        for _ in range(n):
            k = min((i for i in range(n) if not done[i]), key=lambda i: dist[i], default=-1)
            if k < 0 or not math.isfinite(dist[k]):
                break
            done[k] = True
            if k == 1:
                break
            for j in range(n):
                if done[j]:
                    continue
                key = (min(k, j), max(k, j))
                if key not in edges:
                    edges[key] = self._segment_free(nodes[k], nodes[j])
                if edges[key]:
                    d = dist[k] + float(np.hypot(*(nodes[j] - nodes[k])))
                    if d < dist[j]:
                        dist[j], prev[j] = d, k
        if not math.isfinite(dist[1]):
            return None
        path, k = [], 1
        while k > 0:
            path.append(nodes[k])
            k = prev[k]
        return path[::-1]

    # ---- fitting ----------------------------------------------------------------------------

    def _fit(
        self,
        points: list[FloatArray],
        space_id: int,
        near: float | None = None,
        band: int | None = None,
        span_deg: float = 3.0,
    ) -> Space | None:
        """Fit the space's rectangle; with ``near`` [rad], within ±``span_deg`` of that
        orientation; ``band`` [cells] in place of the options' own. ``None`` for fewer than
        8 points, or points no rectangle stands out in."""
        pts = np.concatenate(points) if points else np.zeros((0, 2))
        pts = pts[np.isfinite(pts).all(axis=1)]
        if self._beyond is not None:
            # Echoes from behind the wall the robot came through belong to the space it left.
            door, normal = self._beyond
            pts = pts[(pts - door) @ normal > 0.02]
        if len(pts) < 8:
            return None
        opts = self.options
        base = 0.0 if near is None else near - math.radians(span_deg)
        local = Pose2(0.0, 0.0, -base).apply(pts) if near is not None else pts
        grid = HoughGrid.for_points(
            local,
            cell=opts.cell,
            theta_step_deg=opts.theta_step_deg if near is None else 0.5,
            band=opts.band if band is None else band,
            min_size=1.0,
            max_size=min(40.0, float(np.hypot(*np.ptp(local, axis=0))) + opts.cell),
        )
        if near is not None:
            grid = replace(grid, theta_max_deg=2 * span_deg)
        self.counters["fits"] += 1
        try:
            fit = fit_rectangle(local, grid)
        except FlatAccumulatorError:
            # Echoes with no rectangle in them (clutter, a furnished room's points with a
            # side set aside): no fit, as with too few points.
            return None
        if near is not None:
            seen = Pose2(0.0, 0.0, base) @ Pose2(fit.x, fit.y, fit.theta)
            fit = replace(fit, x=seen.x, y=seen.y, theta=seen.theta)
        return Space.from_fit(space_id, fit)

    def _fit_enclosing(
        self,
        points: list[FloatArray],
        space_id: int,
        near: float,
        span_deg: float,
        doors_on: frozenset[str] = frozenset(),
    ) -> Space | None:
        """The space's rectangle, with no side the sonar saw through.

        Furniture in a row (a bench, cupboards along a wall) echoes like a wall, and nearer
        than the wall behind it, so a fit can take it for a side. Such a side is seen
        through: beyond it, within its length, lie at least as many echoes as on it, a fair
        share of them on one line parallel to it (the real wall), and along it runs a gap
        wider than any door with no echo on it. A true wall has echoes along its length
        between doors, and behind it only what its doors let through. The points of a side
        seen through are set aside and the rectangle fitted again, at most
        :data:`MAX_SEE_THROUGH` times; a refit that does not grow is not taken.

        Furniture standing alone before a wall (a cupboard with a metre free at each end)
        leaves no such gap, and the stretches of wall seen past its ends hold fewer echoes
        than its face. A side with a wall close behind it (:func:`_line_behind`) is set
        aside too; when the refit does not grow, the side is moved out onto that wall. Not
        on a wall ``doors_on`` names (one the wall following saw openings in): those
        openings were seen from beside the side as fitted, and a wall's echoes strayed by the
        pose error behind it are no wall hidden.
        """
        pts = np.concatenate(points) if points else np.zeros((0, 2))
        space = self._fit([pts], space_id, near=near, span_deg=span_deg)
        for _ in range(MAX_SEE_THROUGH):
            if space is None:
                return None
            local = space.local(pts)
            drop = None
            behind = None
            for k, wall in enumerate(WALLS):
                axis = 0 if wall in ("left", "right") else 1
                sign = 1.0 if wall in ("right", "top") else -1.0
                length = space.wall_length(wall)
                along = np.abs(local[:, 1 - axis]) <= length / 2
                out = sign * local[:, axis] - space.half(wall)
                beyond = out[along & (out > 0.3) & (out < 3.0)]
                votes = space.wall_votes[k]
                if wall not in doors_on:
                    line = _line_behind(out[along], local[along, 1 - axis], length, votes)
                    if line is not None:
                        drop = along & (np.abs(out) <= 0.25)
                        behind = (wall, line, int(np.sum(along & (np.abs(out - line) <= 0.1))))
                        break
                if len(beyond) < max(votes, 20):
                    continue
                peak = np.histogram(beyond, bins=np.arange(0.3, 3.05, 0.1))[0].max()
                if peak < 0.3 * votes:
                    continue
                # ... and it is not a wall with doors: somewhere along it, no echo on it for
                # more than a door's width.
                on = np.sort(local[along & (np.abs(out) <= 0.1), 1 - axis])
                stops = np.concatenate([[-length / 2], on, [length / 2]])
                if float(np.diff(stops).max()) > MAX_DOOR_WIDTH:
                    drop = along & (np.abs(out) <= 0.25)
                    break
            if drop is None:
                return space
            pts = pts[~drop]
            wider = self._fit([pts], space_id, near=near, span_deg=span_deg)
            if wider is None or wider.width * wider.height < space.width * space.height + 0.3:
                if behind is None:
                    return space
                space = space.pushed(*behind)
                continue
            space = wider
        return space

    def _room_event(self, space: Space, final: bool) -> Event:
        return self._event(
            "room_fitted",
            {
                "room": space.in_frame(self.map_frame.inverse()).to_dict(),
                "final": final,
                "space": space.id,
            },
        )

    # ---- pose correction --------------------------------------------------------------------

    def _correct_position(self, space: Space, ranges: FloatArray, reason: str) -> Event | None:
        """Recompute the position from one ring firing against ``space``.

        Readings toward a wall the fit never saw (out of range, an open side) are left out:
        the rectangle says nothing reliable about where that wall is. So, while following a
        wall, are readings that look like a door jamb in the wall followed
        (:func:`~core.correction.jamb_echoes`).
        """
        before = self.estimate
        beams: list[tuple[float, float | None]] = []
        for angle, dist in self._beam_dirs(self.ring, ranges):
            wall = round(wrap_angle(angle - space.theta) / (math.pi / 2)) % 4
            beams.append((angle, dist if space.supported[wall] else None))
        if reason == WALL_FOLLOWING:
            fov = self.sonar_model.fov or self.ring[FRONT].fov
            jambs = jamb_echoes(space, before, beams, fov)
            beams = [
                (angle, None if jamb else d) for (angle, d), jamb in zip(beams, jambs, strict=True)
            ]
        fix = position_by_proportion(space, before, beams)
        if fix.used_u == 0 and fix.used_v == 0:
            return None
        # A jump no odometry makes between fixes is readings of another wall, unless two
        # opposite walls confirm it (the space's rectangle is anchored apart from the last).
        local = before.relative_to(space.pose)
        moved = fix.pose.relative_to(space.pose).xy - local.xy
        limit = np.where(fix.paired, MAX_PAIRED_FIX, MAX_POSITION_FIX)
        moved = np.where(np.abs(moved) <= limit, moved, 0.0)  # each axis on its own
        if not moved.any():
            return None
        self.estimate = space.pose @ Pose2(local.x + moved[0], local.y + moved[1], local.theta)
        self._learn_scale(space, moved, (fix.used_u > 0, fix.used_v > 0))
        return self._correction_event(before, reason)

    def _learn_scale(self, space: Space, moved: FloatArray, used: tuple[bool, bool]) -> None:
        """Learn the odometry's distance scale from a position fix along ``space``'s axes.

        Along each axis the fix measured, the travel odometry gave since the last fix there
        plus the fix is the true travel: the gain on odometry's distances is their ratio,
        by least squares over every fix (wheels a little off their nominal radius read every
        distance a few per cent long or short, and the errors pile up along a corridor).
        """
        axes = (space.tangent("bottom"), space.tangent("right"))
        for k in range(2):
            if not used[k]:
                continue
            axis = axes[k]
            scaled, raw = float(self._travel @ axis), float(self._travel_raw @ axis)
            true = scaled + float(moved[k])
            # A fix off by more than any wheel's error is a reading of something else.
            plausible = abs(true - raw) <= MAX_SCALE_ERROR * abs(raw) + 0.05
            if abs(raw) >= 0.3 and moved[k] != 0.0 and plausible:
                self._gain_sums[0] += true * raw
                self._gain_sums[1] += raw * raw
            self._travel -= axis * scaled
            self._travel_raw -= axis * raw
        gain = self._gain_sums[0] / self._gain_sums[1]
        self._odometry_gain = min(1.0 + MAX_SCALE_ERROR, max(1.0 - MAX_SCALE_ERROR, gain))

    def _correction_event(self, before: Pose2, reason: str) -> Event:
        self.counters["corrections"] += 1
        if before.theta != self.estimate.theta:  # every heading fix restarts the leg gate's count
            self._since_heading_fix = [0.0, 0.0]
        to_world = self._world_from_mapper()
        true = self.state.true
        event = self._event(
            "pose_corrected",
            {
                "reason": reason,
                "before": self._to_map(before).to_dict(),
                "after": self.corrected_pose().to_dict(),
                "error_before": true.distance_to(to_world @ before),
                "error_after": true.distance_to(to_world @ self.estimate),
                "space": self.current,
            },
        )
        self._trajectory.estimate[-1] = _pose_tuple(self.estimate)
        return event

    def _align(self, space: Space) -> Iterator[Event]:
        """Turn to the space axis nearest the current heading."""
        rel = wrap_angle(self.estimate.theta - space.theta)
        target = round(rel / (math.pi / 2)) * (math.pi / 2)
        yield from self._turn(wrap_angle(target - rel))

    # ---- one space --------------------------------------------------------------------------

    def _sweep(self, points: list[FloatArray]) -> Iterator[Event]:
        self.counters["sweeps"] += 1
        ranges, event = self._fire(self.sweep, "sweep")
        if self._first_sweep is None:
            self._first_sweep = ranges.copy()  # taken at the start, before any motion
        self._last_sweep = (ranges.copy(), self.estimate)
        pts = self._beam_points(self.sweep, ranges)
        points.append(pts[np.isfinite(ranges)])
        yield event

    def _wander(self, distance: float) -> Iterator[Event]:
        """Drive ``distance`` in the first free direction, turning a quarter turn at a time."""
        for _ in range(4):
            ahead = self._ahead(distance)
            if self._segment_free(self.estimate.xy, ahead, clearance=0.1):
                yield from self._drive(distance)
                return
            yield from self._turn(math.pi / 2)

    def _scan_target(self, space: Space) -> FloatArray | None:
        """A random reachable position well inside ``space``, favouring unseen walls."""
        margin = 0.7
        half_u = max(space.width / 2 - margin, 0.0)
        half_v = max(space.height / 2 - margin, 0.0)
        unseen = [wall for k, wall in enumerate(WALLS) if not space.supported[k]]
        if self._beyond is not None:
            # The wall the robot came in by is known, if unseen: it is the last space's.
            door, into = self._beyond
            unseen = [w for w in unseen if float(space.normal(w) @ into) > -0.7]
        # A side the sweep looked through (echoes far beyond it: a door in it) is there, and
        # beyond it is another space; only a side out of range is worth driving toward.
        unseen = [w for w in unseen if not self._seen_through(space, w)]
        for _ in range(30):
            u, v = self._plan_rng.uniform(-1.0, 1.0, 2) * (half_u, half_v)
            for wall in unseen:  # push toward a wall the fit did not see
                nu, nv = {"right": (1, 0), "top": (0, 1), "left": (-1, 0), "bottom": (0, -1)}[wall]
                u = nu * (space.width / 2 + 1.0) if nu else u
                v = nv * (space.height / 2 + 1.0) if nv else v
            target = space.pose.apply(np.array([u, v]))
            if self._beyond is not None and float((target - door) @ into) < margin:
                continue  # never back through the wall the robot came in by
            # Pushed out past a side, the way there must be wide open: not through a door.
            clearance = SCAN_PUSH_CLEARANCE if unseen else 0.15
            if self._segment_free(self.estimate.xy, target, clearance=clearance):
                return np.asarray(target)
        return None

    def _explore_space(self, entry: Passage | None) -> Iterator[Event]:
        space_id = len(self.map.spaces)
        self.current = space_id
        yield self._phase("scan")
        # The first sweep and the wall-following readings make the final fit; sweeps from the
        # scan positions, taken after turns no wall has corrected yet, only shape the first
        # rectangle that the wall following starts from.
        points: list[FloatArray] = []
        scans: list[FloatArray] = []
        origins = [self.estimate.xy]  # where the sweeps of ``points`` were taken
        self._beyond = None
        self._rays = [] if self.options.open_ends else None
        if entry is not None:
            parent = self.map.space(entry.origin)
            self._beyond = (entry.xy, parent.normal(entry.wall))
        yield from self._sweep(points)
        # With anchors, spaces share the first one's axes (the paper's rooms are parallel).
        parallel = self.map.spaces[0].theta if self.options.anchors and self.map.spaces else None
        # Sweeps place a wall's echoes on an arc (each on its beam's axis, at the wall's
        # perpendicular range): their fits take a wider band, or the arc tilts the rectangle.
        wide = self.options.band + 1
        near, span = parallel, self._axes_span()
        if near is None:
            # No axes to share yet: the walls the sweep saw square on tell the orientation
            # to a degree; the arcs of its points alone can tilt the rectangle by several.
            near = self._sweep_axes()
            span = 0.5
        space = self._open_sides(self._fit(points, space_id, near=near, band=wide, span_deg=span))
        if space is not None and parallel is not None:
            # The sweep was taken from one spot: a rectangle turned off the shared axes is
            # the robot's heading error, seen at once. Turn the sweep and the heading back
            # (the anchored map's axes, with pose correction or without); the refit, like
            # the first fit, marks the sides the sweep looked through.
            fixed = yield from self._square_up(space, parallel, points)
            if fixed:
                refit = self._fit(points, space_id, near=parallel, band=wide)
                space = self._open_sides(refit) or space
        for _ in range(6):
            # The robot stands in the space it fits. In the middle of a large first room
            # (office_h's is 11.7 m square, the sonars reach 5 m) a sweep may see nothing,
            # or a wall or two, to which a thin rectangle beside the robot is fitted: move
            # and look again. (In a space entered by a door, a fit is kept as it is.)
            if space is not None and (entry is not None or self._holds(space, origins)):
                break
            yield from self._wander(2.0)
            origins.append(self.estimate.xy)
            yield from self._sweep(points)
            space = self._fit(points, space_id, near=parallel, band=wide) or space
        if space is None:
            return None
        yield self._room_event(space, final=False)
        first_fit = space
        # The orientation seen before any turn; with anchors, every space is parallel to the
        # first one (the paper's rooms share their axes).
        reference = space.theta
        if self.options.anchors and self.map.spaces:
            root = self.map.spaces[0].theta
            reference = root + round((space.theta - root) / (math.pi / 2)) * (math.pi / 2)
        for _ in range(self.options.scan_positions):
            target = self._scan_target(space)
            if target is None:
                continue
            yield from self._go_to(target, space)
            yield from self._sweep(scans)
            # In a space entered by a door, each refit keeps a side this sweep looked
            # through marked as not seen: the next scan position is pushed past it, not
            # kept in a box closed on the wall beside the door and the far jamb's edge.
            refit = self._fit(points + scans, space_id, near=reference, band=wide)
            space = (self._open_sides(refit) if entry is not None else refit) or space
            yield self._room_event(space, final=False)

        yield self._phase("follow_walls")
        # A space that shares no axes with earlier ones takes its orientation from the wall
        # loop's dense readings, which may turn it further than the sweeps' rectangle allowed.
        span = self._axes_span() if parallel is not None else 8.0
        looped = space
        openings, exit_xy = yield from self._follow_walls(space, points, space_id, reference, span)
        doors_on = frozenset(o.wall for o in openings if not (o.corner or o.ahead))
        space = self._fit_enclosing(points, space_id, reference, span, doors_on) or space
        if entry is None and not space.contains(origins[0], margin=0.1):
            # The first space's refit left out the spot it was first swept from: the loop
            # drove on out of a door flush with a corner, along the space beyond (lab_b's
            # start room opens on to a 36 m corridor), and the refit took that. The start
            # stands in the rectangle the loop began with; the space beyond is a space of
            # its own, and the doors seen on this one's walls stay on them.
            self.counters["first_space_kept"] += 1
            space = looped
            if exit_xy is not None:
                openings = [*openings, self._exit_opening(space, exit_xy)]
        looked = self._looked_through(space, openings, entry)
        if parallel is not None:
            # Fitted off the shared axes, the whole space is turned by the robot's heading
            # error, which the wall following kept (it corrects against this rectangle).
            space, turned = yield from self._turn_to_axes(space, parallel, openings + looked)
            openings, looked = turned[: len(openings)], turned[len(openings) :]
        # The rest of the space beyond a stretch its beams looked through: a way on, but no
        # door to anchor the space beyond to.
        open_ends = self._on_walls(space, looked)

        # Openings become passages, placed on the refitted rectangle, on the wall that was
        # being followed when the side sonar saw them.
        found = self._on_walls(space, [o for o in openings if not (o.corner or o.ahead)])
        corners = self._on_walls(space, [o for o in openings if o.corner])
        # A door ahead is placed roughly: a way on only where the side sonar saw no door.
        ahead = [
            a
            for a in self._on_walls(space, [o for o in openings if o.ahead])
            if not any(f[0] == a[0] and abs(f[1] - a[1]) < (f[2] + a[2]) / 2 for f in found)
        ]

        # Doors seen beyond a corridor's end (its rectangle stops short of the end wall),
        # not already taken: the last resort, once nothing else is left.
        beyond: list[tuple[str, float, float]] = []
        long, short = max(space.width, space.height), min(space.width, space.height)
        if long >= CORRIDOR_ASPECT * short:
            ends = ("left", "right") if space.width > space.height else ("top", "bottom")
            taken = found + corners + ahead
            beyond = [
                w
                for w in self._way_out(space, openings)
                if w[2] <= LAST_RESORT_WIDTH
                and w[0] in ends
                and not any(
                    t[0] == w[0] and abs(t[1] - w[1]) < (t[2] + w[2]) / 2 + 0.3 for t in taken
                )
            ]
        if entry is not None:
            entry_xy = entry.xy
            # The wall of this space that faces the parent's wall with the entry on it.
            facing = space.facing(-self.map.space(entry.origin).normal(entry.wall))
            # The entry passage as this space sees it: the opening nearest to it, on that wall.
            best = None
            for w, offset, width in found:
                xy = space.wall_point(w, offset)
                d = float(np.hypot(*(xy - entry_xy)))
                if w == facing and d < 1.5 and (best is None or d < best[0]):
                    best = (d, w, offset, width)
            if best is not None:
                found.remove(best[1:])
            # A corner opening or a door ahead the robot came in through leads back to the
            # parent.
            corners, ahead = (
                [
                    c
                    for c in kept
                    if c[0] != facing
                    or np.hypot(*(space.wall_point(c[0], c[1]) - entry_xy)) > max(1.5, c[2] / 2)
                ]
                for kept in (corners, ahead)
            )
            if self.options.anchors and entry.id not in self._off_wall:
                # The door's place along the wall, as the first rectangle saw it from a step
                # past it and as the wall following saw its opening: their mean, or the one
                # there is. Each goes wrong on its own: an opening on a short wall is cut
                # by the side's end (office_corridor's fire door, 1 m in a 2 m wall, came
                # out 0.2-0.4 m off), a first rectangle by the sweep's arcs.
                carried = _carried_offset(first_fit, space, facing, entry_xy)
                if carried is not None:
                    wall = facing
                    offset = carried if best is None else 0.5 * (best[2] + carried)
                    seen = space.wall_point(wall, offset)
                elif best is not None:
                    seen = space.wall_point(best[1], best[2])
                    wall = best[1]
                else:  # not seen from inside: the wall facing the parent, at the entry point
                    wall = facing
                    offset, _ = space.along(wall, entry_xy)
                    seen = space.wall_point(wall, offset)
                delta = anchor_delta(entry, seen, space, wall, self.options.wall_gap)
                space = space.moved(delta)
                before = self.estimate
                self.estimate = Pose2(
                    before.x + float(delta[0]), before.y + float(delta[1]), before.theta
                )
                yield self._correction_event(before, "anchor")

        if space_id == 0 and not self._frame_fixed:
            self._frame = space.pose
            self._from_mapper = self._frame.inverse()
            self._start = self._register_start(space, found)
            self._frame_fixed = True
        self.map = self.map.with_space(space)
        yield self._room_event(space, final=True)
        if entry is not None:
            self.map = self.map.with_passage(replace(entry, dest=space_id))
            yield self._event("passage_found", {"passage": self._passage_dict(entry.id)})

        found += ahead
        if not found:
            # No door out: a corridor leaving at a corner (its side wall simply ends) is the
            # only way on. Elsewhere such an opening is more often a wall out of sight: it
            # is set aside, to be tried once nothing else is left.
            found = corners
        else:
            self._reserve.extend((space_id, w, offset, width) for w, offset, width in corners)
        if not found and space_id == 0:
            # The first space with no way on ends the exploration. An opening the wall
            # following saw outside the final rectangle is then the way on: the space is no
            # rectangle, and the fit took part of it for the whole.
            found = self._way_out(space, openings)
            self.counters["ways_out"] += len(found)
            first_new = len(self.map.passages)
            yield from self._add_passages(space, found)
            ways = len(self.map.passages)
            yield from self._add_passages(space, open_ends)
            self.counters["open_stretches"] += len(self.map.passages) - ways
            self._off_wall.update(range(first_new, len(self.map.passages)))
            return None
        self._last_resort.extend((space_id, w, offset, width) for w, offset, width in beyond)
        self._open_ends.extend((space_id, w, offset, width) for w, offset, width in open_ends)
        yield from self._add_passages(space, found)
        return None

    def _looked_through(
        self, space: Space, openings: list[SideOpening], entry: Passage | None
    ) -> list[SideOpening]:
        """Openings for the stretches of ``space``'s walls that the beams fired in it looked
        through (:func:`~core.frontiers.open_stretches`): the rest of a space the fit
        closed across, out of the sonars' reach. Not where an opening was seen already,
        nor at the entry, nor where the space beyond is mapped."""
        rays, self._rays = self._rays or [], None
        if not rays:
            return []
        beams = Rays(
            np.concatenate([r[0] for r in rays]),
            np.concatenate([r[1] for r in rays]),
            np.concatenate([r[2] for r in rays]),
        )
        d = self.options.follow_distance
        seen = self._on_walls(space, [o for o in openings if not o.ahead])
        out: list[SideOpening] = []
        for wall, offset, width in open_stretches(space, beams, self.options.max_range):
            xy = space.wall_point(wall, offset)
            if entry is not None and float(np.hypot(*(xy - entry.xy))) < width / 2 + 1.0:
                continue
            if any(w == wall and abs(o - offset) < (width + ow) / 2 for w, o, ow in seen):
                continue
            if self.map.space_at(xy + space.normal(wall) * 0.5) is not None:
                continue
            out.append(SideOpening(wall, space.wall_point(wall, offset, inset=d), width, False))
        return out

    @staticmethod
    def _holds(space: Space, origins: list[FloatArray]) -> bool:
        """Whether every place in ``origins`` lies in ``space``, give or take
        :data:`HOLD_MARGIN`."""
        return all(space.contains(o, margin=-HOLD_MARGIN) for o in origins)

    @property
    def _narrowest_door(self) -> float:
        """The narrowest opening the robot drives through [m]: its width and 0.15 m."""
        return 2 * self.options.robot_radius + 0.15

    def _add_passages(self, space: Space, found: list[tuple[str, float, float]]) -> Iterator[Event]:
        """Make passages of ``space`` of openings (wall, offset along it, width), queued to
        explore; one at a passage another space already has there joins the two."""
        for w, offset, width in found:
            xy = space.wall_point(w, offset)
            known = self.map.passage_near(xy, 0.6, exclude_origin=space.id)
            if known is not None:
                if known.dest is None:
                    self.map = self.map.with_passage(replace(known, dest=space.id))
                    yield self._event("passage_found", {"passage": self._passage_dict(known.id)})
                continue
            traversable = width >= self._narrowest_door
            p = place_passage(space, len(self.map.passages), w, offset, width, traversable)
            self.map = self.map.with_passage(p)
            if traversable:
                self._queue.append(p.id)
            yield self._event("passage_found", {"passage": self._passage_dict(p.id)})

    def _way_out(self, space: Space, openings: list[SideOpening]) -> list[tuple[str, float, float]]:
        """Openings seen beyond the walls of ``space`` as passages through them: (wall,
        offset along it, width).

        Each goes through the side it lies farthest beyond (the nearest one, if it lies
        inside), where the robot can drive through it, a robot's width from the corners."""
        out: list[tuple[str, float, float]] = []
        clear = self.options.robot_radius + 0.2
        for o in openings:
            u, v = space.local(o.xy[None])[0]
            past = {
                "right": u - space.width / 2,
                "left": -u - space.width / 2,
                "top": v - space.height / 2,
                "bottom": -v - space.height / 2,
            }
            wall = max(past, key=lambda w: past[w])
            if past[wall] <= 0:
                wall = space.nearest_wall(o.xy)[0]
            offset, _ = space.along(wall, o.xy)
            half = space.wall_length(wall) / 2 - clear
            if half <= 0:
                continue
            offset = max(-half, min(half, offset))
            width = min(o.width, 2 * half)
            if not any(f[0] == wall and abs(f[1] - offset) < 0.5 for f in out):
                out.append((wall, offset, width))
        return out

    def _on_walls(
        self, space: Space, openings: list[SideOpening]
    ) -> list[tuple[str, float, float]]:
        """``openings`` placed on the walls of ``space``, the refitted rectangle: (wall,
        offset along it, width), one for each opening seen where the wall is."""
        found: list[tuple[str, float, float]] = []
        d = self.options.follow_distance
        for w, centre_xy, width, corner, ahead in openings:
            offset, dist = space.along(w, centre_xy)
            # A corner opening may be seen from beside a wall's end gone around, farther in;
            # a door ahead, from where the wall was fitted before the refit moved it.
            deepest = CORNER_DEPTH if corner else AHEAD_DEPTH if ahead else 0.4
            if not -0.4 < dist - d < deepest:
                continue  # not where the refitted wall is: seen from a wall that was not one
            half = space.wall_length(w) / 2
            if abs(offset) > half:
                continue
            if corner:
                # Open on to the corner: the side ended a follow distance short of it.
                lo, hi = offset - width / 2, offset + width / 2
                lo, hi = (lo, half) if half - hi < lo + half else (-half, hi)
                offset, width = (lo + hi) / 2, hi - lo
            # The same opening seen twice (a wall driven again after a detour): keep one.
            twin = next((f for f in found if f[0] == w and abs(f[1] - offset) < 0.5), None)
            if twin is None:
                found.append((w, offset, width))
            elif width > twin[2]:
                found[found.index(twin)] = (w, offset, width)
        return found

    def _sweep_axes(self) -> float | None:
        """The orientation of the walls the last sweep saw square on [rad], or None when
        fewer than two of them agree (:func:`core.sweeps.sweep_axes`)."""
        if self._last_sweep is None:
            return None
        ranges, pose = self._last_sweep
        yaws = np.array([sp.yaw for sp in self.sweep])
        half_beam = (self.sonar_model.fov or self.sweep[0].fov) / 2
        axes = sweep_axes(square_on_walls(ranges, yaws, half_beam))
        return None if axes is None else pose.theta + axes

    def _seen_through(self, space: Space, wall: str) -> bool:
        """Whether most beams of the last sweep that face ``wall`` (within 10° of its
        normal) and echoed at all read at least 0.5 m beyond it: the sweep looked through
        an opening in it, and the side is where the fit put it."""
        if self._last_sweep is None:
            return False
        readings, dist = self._facing(space, wall)
        facing = [r for r in readings if math.isfinite(r)]
        beyond = sum(1 for r in facing if r > dist + 0.5)
        return beyond >= 2 and 2 * beyond > len(facing)

    def _facing(self, space: Space, wall: str) -> tuple[list[float], float]:
        """The last sweep's ranges on beams within 10° of ``wall``'s normal (``inf`` for no
        echo), and the distance from where it was taken to that wall [m]."""
        assert self._last_sweep is not None
        ranges, pose = self._last_sweep
        n = space.normal(wall)
        _, dist = space.along(wall, pose.xy)
        facing = [
            float(r)
            for spec, r in zip(self.sweep, ranges, strict=True)
            if abs(wrap_angle(pose.theta + spec.yaw - math.atan2(n[1], n[0]))) <= 0.175
        ]
        return facing, dist

    def _open_sides(self, space: Space | None) -> Space | None:
        """``space`` with the walls the last sweep looked through marked as not seen.

        A wall seen square on echoes at its perpendicular range; where the beams that face a
        side nearer than :data:`OPEN_SIDE_RANGE` (within 10° of its normal) mostly read far
        beyond it, or nothing, that side is open (the rest of a corridor out of range): the
        few votes it got are stray echoes.
        """
        if space is None or self._last_sweep is None:
            return space
        supported = list(space.supported)
        for k, wall in enumerate(WALLS):
            facing, dist = self._facing(space, wall)
            seen = sum(1 for r in facing if abs(r - dist) < 0.3)
            beyond = sum(1 for r in facing if not r < dist + 0.5)
            if dist < OPEN_SIDE_RANGE and beyond >= 3 and beyond > 2 * seen:
                supported[k] = False
        if tuple(supported) == space.supported:
            return space
        return replace(space, supported=(supported[0], supported[1], supported[2], supported[3]))

    def _axes_span(self) -> float:
        """How far [deg] a later space's fits may turn off the shared axes (see
        :data:`AXES_SPAN_DEG`)."""
        return AXES_SPAN_DEG[0] if self.options.pose_correction else AXES_SPAN_DEG[1]

    def _register_start(self, space: Space, doors: list[tuple[str, float, float]]) -> Pose2:
        """Where the first sweep, taken at the start, puts the start against ``space``.

        Drift while the first space is explored moves its rectangle against the start; the
        sweep fired at the start, before any motion, tells where the start really was (see
        :meth:`_sweep_shift`); it is never moved more than a metre. It does so with pose
        correction or without: a wall is matched within :data:`START_WALL_TOLERANCE` of where
        the rectangle puts it, farther without correction, whose rectangle drifts farther
        (0.5-0.6 m across paper_floor's corridor on two seeds of ten). Besides the walls it saw
        square on, it reads the range to the jambs' edges of ``doors`` (wall, offset, width
        on ``space``), which place a start facing a door along that wall's normal.
        """
        ranges = self._first_sweep
        if ranges is None:
            return Pose2.identity()
        # The door jambs' edges: a start facing a door sees the edges, not the wall.
        edges = [
            space.wall_point(wall, offset + side * width / 2)
            for wall, offset, width in doors
            for side in (-1.0, 1.0)
        ]
        tolerance = START_WALL_TOLERANCE[0 if self.options.pose_correction else 1]
        shift = self._sweep_shift(space, ranges, Pose2.identity(), tolerance, edges=edges)
        if shift is None:
            return Pose2.identity()
        return Pose2(float(shift[0]), float(shift[1]), 0.0)

    def _sweep_shift(
        self,
        space: Space,
        ranges: FloatArray,
        pose: Pose2,
        tolerance: float,
        edges: Sequence[FloatArray] = (),
    ) -> FloatArray | None:
        """How far the sweep ``ranges``, fired at ``pose``, says ``pose`` is off in ``space``.

        Each run of constant depth in the sweep (three readings or more) is a wall seen
        square on, at its perpendicular range whatever the heading's error; matched by
        bearing to a wall the fit saw, within ``tolerance`` [m] of where the pose puts it, it
        fixes the distance from that wall. A door jamb's edge also echoes at one depth over
        several beams, beside the normal of the wall it stands in; the run is taken only if
        a beam within a quarter beam of that normal reads no further than
        :data:`SWEEP_EDGE_RATIO` times its depth (the wall itself, not the door). A run no
        wall takes is a jamb's edge among ``edges`` (points) when it is seen within half a
        beam of the edge's bearing and within :data:`EDGE_RANGE_TOLERANCE` of its range: it
        fixes the distance to the edge. The shift is solved by least squares along the
        directions the matched walls and edges constrain (a corridor's side walls fix only
        the cross position). None when nothing matched or the shift exceeds a metre (or
        ``tolerance``, if larger).
        """
        specs = self.sweep
        yaws = np.array([sp.yaw for sp in specs]) + pose.theta
        reach = np.array([sp.x * math.cos(sp.yaw) + sp.y * math.sin(sp.yaw) for sp in specs])
        normals = [space.normal(w) for w in WALLS]
        rows: list[FloatArray] = []
        rhs: list[float] = []
        centre = np.array([space.x, space.y])
        half_beam = (self.sonar_model.fov or specs[0].fov) / 2
        for run in constant_depth_runs(ranges):
            bearing = float(np.angle(np.exp(1j * yaws[run]).mean()))
            depth = float(np.median(ranges[run]))
            dist = float(np.median(ranges[run] + reach[run]))
            walls_seen = 0
            for k, wall in enumerate(WALLS):
                n = normals[k]
                normal = math.atan2(n[1], n[0])
                gap = abs(wrap_angle(bearing - normal))
                if not space.supported[k] or gap > 0.3:
                    continue
                # A wall square on echoes at its depth for every beam that holds its
                # normal; beams along the normal that read much further see through a
                # door, and the run is a jamb's edge beside it.
                square = np.abs(wrap_angle(yaws - normal)) <= half_beam / 2
                if not np.any(ranges[square] <= depth * SWEEP_EDGE_RATIO):
                    continue
                line = space.half(wall) + float(centre @ n)  # the wall: p·n = line
                off = line - dist - float(pose.xy @ n)
                if abs(off) > tolerance:
                    continue  # another wall along that bearing (through a door)
                rows.append(n)
                rhs.append(off)
                walls_seen += 1
            if walls_seen:
                continue
            # Not a wall: the edge of a jamb, if one is where the pose puts it.
            for edge in edges:
                to_edge = np.asarray(edge, dtype=np.float64) - pose.xy
                far = float(np.hypot(*to_edge))
                toward = math.atan2(to_edge[1], to_edge[0])
                if abs(wrap_angle(bearing - toward)) > half_beam:
                    continue
                if abs(far - dist) <= EDGE_RANGE_TOLERANCE:
                    rows.append(to_edge / far)
                    rhs.append(far - dist)
        if not rows:
            return None
        a = np.array(rows)
        b = np.array(rhs)
        values, vectors = np.linalg.eigh(a.T @ a)
        shift = np.zeros(2)
        for value, vector in zip(values, vectors.T, strict=True):
            if value >= 1.0:  # a direction at least one wall seen square on constrains
                shift += vector * float(vector @ (a.T @ b)) / value
        if float(np.hypot(*shift)) > max(1.0, tolerance):
            return None
        return shift

    def _sweep_heading(self, space: Space, ranges: FloatArray, pose: Pose2) -> float | None:
        """How far the heading of ``pose`` is turned [rad], by the walls of ``space`` the
        sweep ``ranges`` (fired at ``pose``) saw square on; None unless two or more agree.

        Each wall seen square on (:func:`core.sweeps.square_on_walls`: the centre of its
        valley in the range profile, at its perpendicular range whatever the heading's
        error) is taken for a wall of the rectangle the fit saw whose normal lies within
        :data:`MAX_SWEEP_HEADING_FIX` of its bearing and whose distance it reads to within
        :data:`SWEEP_WALL_TOLERANCE`: not a slanted wall, nor one through a door. Each gives
        the turn between its bearing and that normal; two or more must agree within
        :data:`SWEEP_HEADING_SPREAD`, and the most that do give the turn.
        """
        yaws = np.array([sp.yaw for sp in self.sweep])
        reach = float(
            np.mean([sp.x * math.cos(sp.yaw) + sp.y * math.sin(sp.yaw) for sp in self.sweep])
        )
        half_beam = (self.sonar_model.fov or self.sweep[0].fov) / 2
        centre = np.array([space.x, space.y])
        turns: list[float] = []
        for seen in square_on_walls(ranges, yaws, half_beam):
            bearing = pose.theta + seen.bearing
            dist = seen.depth + reach
            for k, wall in enumerate(WALLS):
                n = space.normal(wall)
                turn = wrap_angle(bearing - math.atan2(n[1], n[0]))
                if not space.supported[k] or abs(turn) > MAX_SWEEP_HEADING_FIX:
                    continue
                line = space.half(wall) + float(centre @ n)
                if abs(line - dist - float(pose.xy @ n)) <= SWEEP_WALL_TOLERANCE:
                    turns.append(turn)
        # The largest set that agrees (a wall's valley skewed by a door beside it is off).
        t = np.sort(turns)
        count = np.searchsorted(t, t + SWEEP_HEADING_SPREAD, side="right") - np.arange(len(t))
        best = int(np.argmax(count)) if len(t) else 0
        if len(t) == 0 or count[best] < 2:
            return None
        return float(np.mean(t[best : best + int(count[best])]))

    def _escape(self, space: Space) -> Iterator[Event]:
        """Drive out into the open, the way a sweep reads farthest, and (with pose correction)
        fix the pose there.

        A robot that reached no approach to a door has stood against something (a door
        jamb, a wall it believes metres away) for every try: every way it planned led into
        it. The sweep's longest free reading leads away from it."""
        ranges, event = self._fire(self.sweep, "sweep")
        yield event
        far = self.options.max_range
        dirs = sorted(
            self._beam_dirs(self.sweep, ranges), key=lambda b: -(far if b[1] is None else b[1])
        )
        here = self.estimate.xy
        for angle, dist in dirs[:: max(1, len(dirs) // 24)]:  # 24 tries, longest first
            reach = min(ESCAPE_DISTANCE, (far if dist is None else dist) - 0.6)
            if reach < 0.3:
                continue
            to = here + reach * np.array([math.cos(angle), math.sin(angle)])
            if self._segment_free(here, to):
                yield from self._go_straight(to)
                break
        if self.options.pose_correction:
            yield from self._relocalise(space)

    def _relocalise(self, space: Space) -> Generator[Event, None, bool]:
        """Fix the heading and the position in ``space`` from a sweep, the position however
        far off within a metre or, when no wall the sweep saw is that near where the pose
        puts one, within two (:data:`RELOCALISE_REACH`).

        The heading: the walls of the space the sweep saw square on (:meth:`_sweep_heading`).
        Tries at a door turn the robot back and forth, and each turn adds its error: after a
        few, the robot aims metres wide of a door across the space, however well its
        position is fixed. Where the position is too far off for those walls to be told
        apart from others, the heading is tried again once the position is fixed.

        Returns (as the generator's value) whether the pose was moved."""
        self.counters["sweeps"] += 1
        ranges, event = self._fire(self.sweep, "sweep")
        yield event
        turned = moved = False
        near, far = RELOCALISE_REACH
        for _ in range(2):
            delta = None if turned else self._sweep_heading(space, ranges, self.estimate)
            if delta is not None and abs(delta) > math.radians(0.5):
                before = self.estimate
                self.estimate = Pose2(before.x, before.y, before.theta - delta)
                yield self._correction_event(before, "heading from a sweep")
                turned = True
            shift = self._sweep_shift(space, ranges, self.estimate, tolerance=near)
            if shift is None and not moved:
                # No wall where the pose puts one, within a metre: lost by more, as after
                # tries at doors on a heading gone wrong. Look farther.
                shift = self._sweep_shift(space, ranges, self.estimate, tolerance=far)
            if shift is not None and float(np.hypot(*shift)) >= 0.05:
                before = self.estimate
                self.estimate = Pose2(
                    before.x + float(shift[0]), before.y + float(shift[1]), before.theta
                )
                yield self._correction_event(before, "sweep after a failed passage")
                moved = True
            if turned or not moved:
                break
        return turned or moved

    def _square_up(
        self, space: Space, parallel: float, points: list[FloatArray]
    ) -> Generator[Event, None, bool]:
        """Correct the heading by how far ``space`` is turned off the axes ``parallel`` [rad]
        (modulo a quarter turn), turning ``points`` (seen from the robot's spot) with it.

        Returns (as the generator's value) whether anything was corrected."""
        delta = _off_axes(space.theta, parallel)
        if abs(delta) < math.radians(0.25):
            return False
        before = self.estimate
        about = before.xy
        c, s = math.cos(-delta), math.sin(-delta)
        turn = np.array([[c, -s], [s, c]])
        for k, pts in enumerate(points):
            points[k] = (pts - about) @ turn.T + about
        self.estimate = Pose2(before.x, before.y, before.theta - delta)
        yield self._correction_event(before, "heading from parallel walls")
        return True

    def _turn_to_axes(
        self, space: Space, parallel: float, openings: list[SideOpening]
    ) -> Generator[Event, None, tuple[Space, list[SideOpening]]]:
        """Turn a space's final rectangle onto the shared axes ``parallel`` [rad] (modulo a
        quarter turn), and with it, about the rectangle's centre, the openings seen in it and
        the robot's pose: the anchored map's spaces are parallel, and what the robot believes
        of where it stands in this space turns with the space.

        Returns (as the generator's value) the turned space and openings."""
        delta = _off_axes(space.theta, parallel)
        if abs(delta) < 1e-9:
            return space, openings
        about = np.array([space.x, space.y])
        c, s = math.cos(-delta), math.sin(-delta)
        turn = np.array([[c, -s], [s, c]])
        before = self.estimate
        xy = turn @ (before.xy - about) + about
        self.estimate = Pose2(float(xy[0]), float(xy[1]), before.theta - delta)
        turned = [o._replace(xy=turn @ (o.xy - about) + about) for o in openings]
        yield self._correction_event(before, "space turned onto the shared axes")
        return replace(space, theta=space.theta - delta), turned

    def _passage_dict(self, passage_id: int) -> dict[str, Any]:
        p = self.map.passage(passage_id)
        frame = self.map_frame.inverse()
        return p.in_frame(frame, self.map.space(p.origin).in_frame(frame)).to_dict()

    def _follow_walls(
        self,
        space: Space,
        points: list[FloatArray],
        space_id: int,
        reference: float,
        span_deg: float = 3.0,
    ) -> Generator[Event, None, tuple[list[SideOpening], FloatArray | None]]:
        """Drive around ``space`` with the wall on the right; collect openings.

        A wall follower, not a path through the fitted rectangle: each side is driven until
        the front sonar finds the next wall at the follow distance, so a rectangle fitted too
        small (a wall out of sonar range) does not cut the loop short. The side sonar keeps
        the distance; where it reads much longer, the wall has an opening. After the first
        four sides the rectangle is refitted with everything seen, and the loop goes on,
        side after side (at most :data:`MAX_SIDES`), until every wall of it has been driven
        along: a first rectangle much smaller than the space (a corridor whose ends were out
        of range) is not taken for the whole space. A loop that strays out of the refitted
        rectangle (along a wall the fit did not take, or out through an opening) is brought
        back to the start of its next side and goes on.

        The refits turn at most ``span_deg`` from ``reference``, as the space's final fit.

        Returns (as the generator's value) every opening seen, and where the loop first
        stood 0.3 m out of the rectangle it began with (None if it never did).
        """
        d = self.options.follow_distance
        openings: list[SideOpening] = []
        sides = ["bottom", "right", "top", "left"]  # wall on the right, driving CCW
        inner = [(-1, -1), (1, -1), (1, 1), (-1, 1)]  # start corner of each side

        def start_of(rect: Space, i: int) -> FloatArray:
            """Where side ``i`` of ``rect`` starts: its inner corner, a follow distance in."""
            hu, hv = max(rect.width / 2 - d, 0.05), max(rect.height / 2 - d, 0.05)
            su, sv = inner[i]
            return rect.pose.apply(np.array([su * hu, sv * hv]))

        corners = [start_of(space, i) for i in range(4)]
        start = space  # the rectangle the loop began with
        here = self.estimate.xy
        first = int(np.argmin([np.hypot(*(c - here)) for c in corners]))
        yield from self._go_to(corners[first], space)
        track: list[tuple[str, FloatArray]] = []  # (wall followed, position) at every step
        for k in range(MAX_SIDES):
            i = (first + k) % 4
            wall = sides[i]
            heading = space.theta + i * math.pi / 2
            yield from self._turn(wrap_angle(heading - self.estimate.theta))
            # Past the first loop the refitted rectangle is the space: a side that leaves it
            # has gone through a door, and ends there.
            inside = space if k >= 4 else None
            found = yield from self._follow_side(space, wall, heading, points, track, inside)
            openings.extend(found)
            if k >= 3:
                space = self._fit(points, space_id, near=reference, span_deg=span_deg) or space
                # Not in the first space: explored before any scale is learned, its extra
                # sides read its walls again from a pose less sure than on the first loop.
                need = LOOP_FOLLOWED[0 if space_id == 0 else 1]
                if all(self._followed(space, w, track) >= need for w in sides):
                    break
                if not space.contains(self.estimate.xy, margin=-0.3):
                    # The loop strayed out of the space (along a wall the fit did not take,
                    # or through an opening): back in, at the next side's start, to drive
                    # the walls not yet driven along.
                    back = start_of(space, (first + k + 1) % 4)
                    ok = yield from self._go_to(back, space)
                    if not ok:
                        break
                    self.counters["loop_returns"] += 1
        exit_xy = next((xy for _, xy in track if not start.contains(xy, margin=-0.3)), None)
        return openings, exit_xy

    def _exit_opening(self, space: Space, xy: FloatArray) -> SideOpening:
        """The opening a wall loop drove out of ``space`` through, at ``xy`` (the first
        place it stood 0.3 m out): on the wall it crossed, a follow distance in, as wide
        as two follow distances (the side held that distance from the wall it followed
        out, which runs on past the corner)."""
        d = self.options.follow_distance
        u, v = space.local(np.asarray(xy).reshape(1, 2))[0]
        if abs(u) - space.width / 2 > abs(v) - space.height / 2:
            wall = "right" if u > 0 else "left"
        else:
            wall = "top" if v > 0 else "bottom"
        offset, _ = space.along(wall, xy)
        half = space.wall_length(wall) / 2
        offset = float(np.clip(offset, -half + d, half - d))
        return SideOpening(wall, space.wall_point(wall, offset, inset=d), 2 * d, corner=False)

    def _followed(self, space: Space, wall: str, track: list[tuple[str, FloatArray]]) -> float:
        """The share of ``wall`` (less a follow distance at each end) driven along at about
        the follow distance, the wall on the right."""
        d = self.options.follow_distance
        reach = space.wall_length(wall) / 2 - d
        if reach <= 0.2:
            return 1.0
        bins = np.zeros(max(1, math.ceil(2 * reach / 0.2)), dtype=bool)
        for followed, xy in track:
            if followed != wall:
                continue
            offset, dist = space.along(wall, xy)
            if abs(dist - d) < 0.35 and abs(offset) <= reach:
                bins[min(len(bins) - 1, int((offset + reach) / 0.2))] = True
        return float(bins.mean())

    def _follow_side(
        self,
        space: Space,
        wall: str,
        heading: float,
        points: list[FloatArray],
        track: list[tuple[str, FloatArray]],
        inside: Space | None = None,
    ) -> Generator[Event, None, list[SideOpening]]:
        """Follow one wall until the next; returns the openings seen: on ``wall`` by the side
        sonar and, for a door at the corner ahead the front sonar looked through
        (:meth:`_door_ahead`), on the next wall.

        Every position driven through is added to ``track`` with ``wall``. With
        ``inside``, the side also ends where the robot leaves that rectangle by 0.3 m. It
        ends too, backing out to the end, where it comes into a space already mapped (out of
        an open end: spaces do not overlap). A step in the wall (something met at the follow
        distance well before the next wall, the way on blocked) is gone around
        (:meth:`_step_around`), and the side goes on beside the wall past it, back on the
        follow line once the wall is in sight where the rectangle puts it
        (:meth:`_back_to_line`)."""
        opts = self.options
        d, step = opts.follow_distance, 0.1
        right, front = self.ring[RIGHT], self.ring[FRONT]
        # The wall ahead (driving along the bottom wall, the right one; and so on), and
        # whether the fit saw it as well as the best-seen wall.
        next_name = WALLS[["bottom", "right", "top", "left"].index(wall)]
        votes = space.wall_votes
        firm_ahead = votes[WALLS.index(next_name)] >= 0.5 * max(max(votes), 1)
        target = d - (right.x * math.cos(right.yaw) + right.y * math.sin(right.yaw))
        stop_front = d - front.x
        along: list[float] = []
        ranges: list[float] = []
        positions: list[FloatArray] = []
        resid_s: list[float] = []
        resid: list[float] = []
        travelled = 0.0
        direction = np.array([math.cos(heading), math.sin(heading)])
        detours = steps = 0
        beside_wall = 0  # readings of the side sonar at the follow distance
        through: SideOpening | None = None
        cornered: float | None = None  # at a corner: how far ahead the next wall stood [m]
        ahead = math.inf  # the front sonar's last reading [m]
        # Whether the side has been out of every other mapped space: only then does coming
        # into one end it (a side that starts in one, at an open end, goes on).
        out_of_others = False
        # Gone around a step, off the follow line; then along the step's side.
        stepped = beside = False
        # Where the rectangle puts the wall at the follow distance, a long side reading is an
        # opening, not a lost wall: seek the wall only when the fit says it is farther, and
        # then not much farther than it says, never through a door.
        away = self._distance_to_wall(space, wall)
        if abs(away - d) > 0.35 or not space.supported[WALLS.index(wall)]:
            yield from self._seek_wall(heading, target, stop_front, max(0.3, away - d + 0.6))
        while travelled < 40.0:
            nxt = self._ahead(step)
            if not self._segment_free(self.estimate.xy, nxt, clearance=0.02):
                if detours < 2:
                    detours += 1
                    ok = yield from self._detour(space, heading)
                    if ok:
                        continue
                # Blocked for good: this side ends here; in a door's mouth, a jamb beside
                # the way, when the front sonar looks on through the wall ahead.
                if ranges:
                    through = self._through_ahead(space, next_name, heading, ranges, target, ahead)
                break
            yield from self._drive(step, chunk=step, sense=False)
            travelled += step
            self.counters["ring_firings"] += 1
            r, event = self._fire(self.ring, "ring")
            yield event
            points.append(self._fired_points[np.isfinite(r)])
            along.append(float(self.estimate.xy @ direction))
            positions.append(self.estimate.xy.copy())
            track.append((wall, positions[-1]))
            side = float(r[RIGHT])
            ranges.append(side)
            wall_seen = math.isfinite(side) and abs(side - target) < 0.3
            beside_wall += int(wall_seen)
            if wall_seen:
                beside = stepped
                # Keep the distance: hold a heading a little toward (or away from) the wall,
                # in proportion to the range error, never more than 10° off the wall's line.
                lean = max(-0.17, min(0.17, 0.5 * (side - target)))
                yield from self._turn(wrap_angle(heading - lean - self.estimate.theta))
                expected = self._distance_to_wall(space, wall) - (d - target)
                if abs(side - expected) < 0.25:
                    resid_s.append(travelled)
                    resid.append(side - expected)
            elif beside and self._back_in_sight(space, wall, side, target):
                # Past the end of a step gone around, the side sonar sees the wall where the
                # rectangle puts it: back onto the follow line (not where it reads farther,
                # through a door, or past furniture the rectangle was fitted to).
                stepped = beside = False
                back = yield from self._back_to_line(space, wall, heading)
                if back:
                    resid_s.clear()
                    resid.clear()
            if opts.pose_correction and len(resid_s) >= 8:
                # Every ~0.8 m of clean wall: heading from the drift of the side range,
                # then the position from the ring against the rectangle.
                delta = heading_error_from_residuals(resid_s, resid, min_span=0.6)
                if delta is not None:
                    before = self.estimate
                    self.estimate = Pose2(before.x, before.y, before.theta + delta)
                    yield self._correction_event(before, "heading from wall")
                fix = self._correct_position(space, r, WALL_FOLLOWING)
                if fix is not None:
                    yield fix
                resid_s.clear()
                resid.clear()
            ahead = float(r[FRONT])
            if ahead <= stop_front + 0.05:
                # The next wall at the follow distance: a corner, unless the fit saw that
                # wall far ahead and the way on is blocked (not just an edge in the beam).
                # Then this is a step in the wall followed (a pillar, a wall jogging inward,
                # a cupboard against it): around it, the side goes on.
                far = self._distance_to_wall(space, next_name) > d + STEP_CLEAR
                seen = space.supported[WALLS.index(next_name)]
                on = self._ahead(d)
                blocked = far and seen and not self._segment_free(self.estimate.xy, on, 0.02)
                if blocked and steps < MAX_STEPS:
                    steps += 1
                    around = yield from self._step_around(heading, target, points)
                    if around:
                        stepped = True
                        resid_s.clear()
                        resid.clear()
                        continue
                cornered = ahead + front.x
                break
            if inside is not None and not inside.contains(self.estimate.xy, margin=-0.3):
                break  # out of the space (through a door)
            if self._in_other_space(space.id):
                if out_of_others:
                    # Out of an open end into a space already mapped, or out of a door
                    # flush with the corner ahead: back to the end, and back onto the next
                    # wall's follow line, where the next side starts (not in the door).
                    retreat = max(
                        OTHER_SPACE_DEPTH + 0.3, d - self._distance_to_wall(space, next_name)
                    )
                    yield from self._drive(-retreat, sense=False)
                    break
            else:
                out_of_others = True
            if firm_ahead and self._distance_to_wall(space, next_name) < d - 0.5:
                # Past a wall the fit saw well: the sonar looks through a door ahead.
                through = self._through_ahead(space, next_name, heading, ranges, target, ahead)
                mouth = d - self._distance_to_wall(space, next_name)
                if mouth > 0.05 and beside_wall < OPEN_SIDE_SHARE * len(ranges):
                    # Along a wall that is not there (the fit closed the space across an
                    # open end) into the door's mouth: back onto the next wall's follow
                    # line, where the next side starts. From the mouth, seeking its wall,
                    # the robot drove on through that door.
                    yield from self._drive(-mouth, sense=False)
                break
        if len(along) < 2:
            return []
        s = np.asarray(along)
        order = np.argsort(s, kind="stable")
        s_sorted = s[order]
        keep = np.concatenate([[True], np.diff(s_sorted) > 1e-6])
        idx = order[keep]
        out = []
        beam = (
            2
            * target
            * math.tan(self.sonar_model.fov / 2 if self.sonar_model.fov else right.fov / 2)
        )
        found = find_openings(
            s[idx],
            np.asarray(ranges)[idx],
            np.full(len(idx), target),
            margin=OPEN_MARGIN,
            core_margin=CLEAR_MARGIN,
        )
        for o in found:
            # The beam sees the jambs before and after the opening: widen by its footprint.
            start = positions[idx[np.argmin(np.abs(s[idx] - o.start))]]
            end = positions[idx[np.argmin(np.abs(s[idx] - o.end))]]
            corner = False
            if o.width > MAX_DOOR_WIDTH:
                # Wider than any door: an open side into more of the space (an L-shaped
                # room, a corridor's branch) when the wall was seen on both sides of it;
                # from one end of the side on, the wall was simply not there, or a
                # corridor leaves at the corner (kept aside for a space with no other exit).
                if o.width > MAX_OPEN_WIDTH:
                    continue
                after = o.start > s[idx][0] + 0.15
                before = o.end < s[idx][-1] - 0.15
                if not (after or before):
                    continue
                corner = not (after and before)
                if corner:
                    # A corridor leaving at the corner is seen deep; a wall a little farther
                    # than the follow distance (past furniture gone around) is no way on.
                    over = (s[idx] >= o.start) & (s[idx] <= o.end)
                    seen = np.asarray(ranges)[idx][over]
                    if np.mean(~(seen <= target + CORNER_CLEAR)) < 0.5:  # NaN, inf: deep
                        continue
            out.append(SideOpening(wall, (start + end) / 2, o.width + beam, corner))
        cut = _cut_at_corner(
            s[idx], np.asarray(ranges)[idx], target, beam, cornered, self._narrowest_door
        )
        if cut is not None and not any(o.end >= cut[0] for o in found):
            first, width = cut
            jamb = positions[idx[np.argmin(np.abs(s[idx] - first))]] - direction * beam / 2
            out.append(SideOpening(wall, jamb + direction * (width / 2), width, corner=False))
        if through is not None:
            out.append(through)
        return out

    def _through_ahead(
        self,
        space: Space,
        ahead: str,
        heading: float,
        ranges: list[float],
        target: float,
        front: float,
    ) -> SideOpening | None:
        """:meth:`_door_ahead` at a side's end, from its side readings (``target`` is the
        side sonar's reading at the follow distance) and the last ``front`` one."""
        d = self.options.follow_distance
        # How far the wall followed is: the side sonar's last readings of it (the fit may
        # put that wall off by more than a door's width, the first time).
        sides = [v for v in ranges[-5:] if abs(v - target) < 0.3]
        beside = (float(np.median(sides)) if sides else target) + d - target
        return self._door_ahead(space, ahead, heading, front, beside)

    def _door_ahead(
        self, space: Space, ahead: str, heading: float, front: float, beside: float
    ) -> SideOpening | None:
        """A door in the wall ``ahead``, at its corner with the wall followed (``beside``
        metres to the right), the front sonar reading ``front`` through it; as an opening
        of ``ahead`` (:attr:`SideOpening.ahead`), or None.

        A side whose next wall has a door at the corner ends in the doorway's mouth, the
        front sonar looking through. The next side's sonar never sees that door: it starts
        beside the jamb, whose edge echoes short. The door is taken to run from the corner
        (the wall followed) to just past the robot, where the jamb would have echoed into
        the front beam. Its place is rough (the traverse looks for it on either side); what
        counts is that the space has a way on there.
        """
        d = self.options.follow_distance
        past = self._distance_to_wall(space, ahead)
        if past > d - DOOR_MOUTH_DEPTH:
            return None  # stopped short of the wall ahead, as at any corner
        if math.isfinite(front) and front < past - self.ring[FRONT].x + DOOR_SEEN_PAST:
            return None  # a wall within a metre past the fitted one: no room beyond
        width = beside + DOOR_JAMB_PAST
        if not self._narrowest_door <= width <= MAX_DOOR_WIDTH:
            return None
        forward = np.array([math.cos(heading), math.sin(heading)])
        to_right = np.array([math.sin(heading), -math.cos(heading)])
        # The door's middle, a follow distance in front of the wall ahead (where the side
        # sonar's openings are placed, along the wall followed).
        centre = self.estimate.xy + to_right * (beside - width / 2) + forward * (past - d)
        return SideOpening(ahead, centre, width, corner=False, ahead=True)

    def _step_around(
        self, heading: float, target: float, points: list[FloatArray]
    ) -> Generator[Event, None, bool]:
        """Follow the face of a step ahead (wall on the right) to its end, clear its edge by
        the follow distance, and face ``heading`` again, beside the wall past the step.

        Returns (as the generator's value) whether the face ended within
        :data:`MAX_STEP_DEPTH`; a longer one is the next wall, and the robot stays on it.
        """
        d = self.options.follow_distance
        yield from self._turn(wrap_angle(heading + math.pi / 2 - self.estimate.theta))
        moved = 0.0
        while True:
            if moved >= MAX_STEP_DEPTH:
                return False
            ahead = self._ahead(0.1)
            if not self._segment_free(self.estimate.xy, ahead, clearance=0.02):
                return False
            yield from self._drive(0.1, chunk=0.1, sense=False)
            moved += 0.1
            r, event = self._fire(self.ring, "ring")
            yield event
            points.append(self._fired_points[np.isfinite(r)])
            side = float(r[RIGHT])
            if not (math.isfinite(side) and side < target + OPEN_MARGIN):
                break  # past the face's end
        clear = self._ahead(d - 0.1)
        if not self._segment_free(self.estimate.xy, clear, clearance=0.02):
            return False
        yield from self._drive(d - 0.1, chunk=0.1, sense=False)
        yield from self._turn(wrap_angle(heading - self.estimate.theta))
        return True

    def _back_in_sight(self, space: Space, wall: str, side: float, target: float) -> bool:
        """Whether the robot is off the follow line of ``wall`` and the side reading ``side``
        finds that wall where the rectangle puts it."""
        d = self.options.follow_distance
        away = self._distance_to_wall(space, wall)
        return away > d + 0.35 and math.isfinite(side) and abs(side - (away - (d - target))) < 0.3

    def _back_to_line(
        self, space: Space, wall: str, heading: float
    ) -> Generator[Event, None, bool]:
        """From beside a step's far end back to the follow distance from ``wall``: on past
        the step's corner by the robot's radius, then across to the line, facing ``heading``.

        Returns (as the generator's value) whether the way was free and driven."""
        d = self.options.follow_distance
        forward = np.array([math.cos(heading), math.sin(heading)])
        here = self.estimate.xy
        past = here + forward * (self.options.robot_radius + 0.2)
        on = past + space.normal(wall) * (self._distance_to_wall(space, wall) - d)
        if not (self._segment_free(here, past, 0.05) and self._segment_free(past, on, 0.05)):
            return False
        for waypoint in (past, on):
            yield from self._go_straight(waypoint)
        yield from self._turn(wrap_angle(heading - self.estimate.theta))
        return True

    def _seek_wall(
        self, heading: float, target: float, stop_front: float, reach: float = 8.0
    ) -> Iterator[Event]:
        """If the side sonar does not see the wall to follow, drive to it first.

        At most ``reach`` metres: where the side sonar sees nothing because the robot stands
        in front of a door, it must not drive through it.
        """
        r, event = self._fire(self.ring, "ring")
        yield event
        side = float(r[RIGHT])
        if math.isfinite(side) and abs(side - target) < 0.3:
            return
        yield from self._turn(-math.pi / 2)
        for _ in range(max(1, round(reach / 0.1))):
            nxt = self._ahead(0.1)
            if not self._segment_free(self.estimate.xy, nxt, clearance=0.02):
                break
            r, event = self._fire(self.ring, "ring")
            yield event
            if float(r[FRONT]) <= stop_front + 0.05:
                break
            yield from self._drive(0.1, chunk=0.1, sense=False)
        yield from self._turn(wrap_angle(heading - self.estimate.theta))

    def _detour(self, space: Space, heading: float) -> Generator[Event, None, bool]:
        """Go around an obstacle on the follow line: step inward, pass it, come back.

        Never out of ``space``: what blocks the line at the space's end is its wall, and a
        way around it there would lead through a door beside it into the next space."""
        normal_in = np.array([-math.sin(heading), math.cos(heading)])  # to the left
        forward = np.array([math.cos(heading), math.sin(heading)])
        here = self.estimate.xy
        margin = self.options.robot_radius
        for inset in (0.6, 1.0, 1.5):
            for length in (1.0, 1.5, 2.5):
                a = here + normal_in * inset
                b = a + forward * length
                c = here + forward * length
                if not (space.contains(b, margin) and space.contains(c, margin)):
                    continue
                if all(self._segment_free(p, q, 0.05) for p, q in ((here, a), (a, b), (b, c))):
                    for waypoint in (a, b, c):
                        yield from self._go_straight(waypoint)
                        if self.state.collided:
                            return False
                    yield from self._turn(wrap_angle(heading - self.estimate.theta))
                    return True
        return False

    def _distance_to_wall(self, space: Space, wall: str) -> float:
        u, v = (float(c) for c in space.local(self.estimate.xy.reshape(1, 2))[0])
        return {
            "right": space.width / 2 - u,
            "left": space.width / 2 + u,
            "top": space.height / 2 - v,
            "bottom": space.height / 2 + v,
        }[wall]

    # ---- between spaces ---------------------------------------------------------------------

    def _traverse(
        self, passage: Passage, forward: bool, relocalise: bool = True
    ) -> Generator[Event, None, bool]:
        """Go through ``passage`` from its origin side (``forward``) or its other side.

        When every try fails, the robot may be farther off than the door's width: with pose
        correction (and ``relocalise``), a sweep fixes its position and it tries once more.

        Returns (as the generator's value) whether the robot came out on the other side.
        """
        origin = self.map.space(passage.origin)
        n = origin.normal(passage.wall) * (1.0 if forward else -1.0)
        here_space = (
            origin
            if forward
            else (self.map.space(passage.dest) if passage.dest is not None else origin)
        )
        inset = 0.8 if forward else 0.8 + self.options.wall_gap
        t = origin.tangent(passage.wall)
        facing = math.atan2(n[1], n[0])
        yield self._phase("traverse", passage=passage.id)
        door = passage.xy - n * (inset - 0.8)  # the opening in the wall on this side
        # Find the door with the side sonar first. With pose correction the pose is fixed on
        # it; without, the robot only aims at where its sonar found it (its map belief stays
        # odometry's), as a reactive door-passing behaviour would.
        seen = yield from self._locate_door(door, n, passage.width, here_space)
        aim = passage.xy if seen is None or self.options.pose_correction else passage.xy - seen
        if relocalise:  # the first try: whether any approach to the door is reached
            self._approached = False
        # Where the door really is may still be off by a hand's width: on contact with a jamb,
        # back off and try again a little to either side.
        for shift in (0.0, 0.12, -0.12, 0.24, -0.24):
            approach = aim - n * inset + t * shift
            ok = yield from self._go_to(approach, here_space)
            if not ok:
                continue
            self._approached = True
            yield from self._turn(wrap_angle(facing - self.estimate.theta))
            if self.options.pose_correction:
                r, event = self._fire(self.ring, "ring")
                yield event
                fix = self._correct_position(here_space, r, "before passage")
                if fix is not None:
                    yield fix
            # Square up on the door line, then drive through.
            lateral = float((self.estimate.xy - aim) @ t) - shift
            if abs(lateral) > 0.03:
                yield from self._go_straight(self.estimate.xy - t * lateral)
            yield from self._turn(wrap_angle(facing - self.estimate.theta))
            yield from self._drive(inset + self.options.wall_gap + 0.8)
            self.counters["traversals"] += 1
            if not self.state.collided:
                return True
            yield from self._drive(-0.4, sense=False)
        if relocalise and self.options.pose_correction:
            moved = yield from self._relocalise(here_space)
            if moved:
                return (yield from self._traverse(passage, forward, relocalise=False))
        return False

    def _locate_door(
        self, door: FloatArray, n: FloatArray, width: float, space: Space
    ) -> Generator[Event, None, FloatArray | None]:
        """Find a mapped door again with the side sonar and correct the pose along its wall.

        The robot drives along the wall past the door, at the follow distance, with the wall
        on its right; where the side sonar's readings go long and come back, the opening
        starts and ends. The middle of that stretch is the door, a landmark whose place in
        the map is known: the difference is the robot's error along the wall.

        Returns (as the generator's value) that error as a vector [m] (map frame), or None
        when the door was not found; the pose is corrected only with pose correction on.
        """
        d = self.options.follow_distance
        right = self.ring[RIGHT]
        target = d - (right.x * math.cos(right.yaw) + right.y * math.sin(right.yaw))
        along = np.array([-n[1], n[0]])  # driving this way keeps the wall on the right
        # From 1.5 m before the door to 1.5 m past it, but no nearer a corner of the space
        # than the follow distance: on a short wall (the end of a corridor) the run is cut
        # short, and where it cannot take in a jamb on each side the door is not looked for.
        corners = space.pose.apply(
            np.array(
                [[sx * space.width / 2, sy * space.height / 2] for sx in (-1, 1) for sy in (-1, 1)]
            )
        )
        extent = (corners - door) @ along
        lead = min(width / 2 + 1.5, -float(extent.min()) - d, float(extent.max()) - d)
        # Nor from in front of another door of this wall: the side sonar sees no wall there,
        # and the robot, seeking the wall to follow, drove through that door.
        for other in self.map.passages:
            rel = other.xy - door
            gap = abs(float(rel @ along))
            if abs(float(rel @ n)) <= DOOR_LINE_TOL and gap > 1e-6:
                lead = min(lead, gap - other.width / 2 - 0.3)
        if lead < width / 2 + 0.3:
            return None
        start = door - n * d - along * lead
        ok = yield from self._go_to(start, space)
        if not ok:
            return None
        heading = math.atan2(along[1], along[0])
        yield from self._turn(wrap_angle(heading - self.estimate.theta))
        yield from self._seek_wall(heading, target, d - self.ring[FRONT].x, reach=0.8)
        coords: list[float] = []
        ranges: list[float] = []
        resid_s: list[float] = []
        resid: list[float] = []
        travelled = 0.0
        while travelled < 2 * lead:
            nxt = self._ahead(0.05)
            if not self._segment_free(self.estimate.xy, nxt, clearance=0.02):
                return None
            yield from self._drive(0.05, chunk=0.05, sense=False)
            travelled += 0.05
            r, event = self._fire(self.ring, "ring")
            yield event
            coords.append(float((self.estimate.xy - door) @ along))
            side = float(r[RIGHT])
            ranges.append(side)
            expected = float((door - self.estimate.xy) @ n) - (d - target)
            if math.isfinite(side) and abs(side - target) < 0.3:
                resid_s.append(travelled)
                resid.append(side - expected)
                lean = max(-0.17, min(0.17, 0.5 * (side - target)))
                yield from self._turn(wrap_angle(heading - lean - self.estimate.theta))
        # The wall beside the door, driven along, also gives the heading and the distance:
        # its readings (the side sonar's at the follow distance, which the robot holds) are
        # off what the pose expects by the pose's error across the wall. Those near their
        # median are the wall's; the rest, a jamb's or a cabinet's.
        if resid:
            across = float(np.median(resid))
            keep = (
                [k for k, e in enumerate(resid) if abs(e - across) < 0.25]
                if abs(across) <= MAX_DOOR_WALL_FIX
                else []
            )
            resid_s = [resid_s[k] for k in keep]
            resid = [resid[k] for k in keep]
        delta = heading_error_from_residuals(resid_s, resid, min_span=0.6)
        if delta is not None and self.options.pose_correction:
            before = self.estimate
            self.estimate = Pose2(before.x, before.y, before.theta + delta)
            yield self._correction_event(before, "heading from wall")
        found = find_openings(
            np.array(coords),
            np.array(ranges),
            np.full(len(coords), target),
            margin=OPEN_MARGIN,
            core_margin=CLEAR_MARGIN,
        )
        found = [o for o in found if abs(o.width - width) < 0.5]
        if not found:
            return None
        best = min(found, key=lambda o: abs(o.centre))
        if abs(best.centre) > 1.0:
            return None
        shift = -best.centre * along  # the door is where the map says; the robot is not
        if len(resid) >= 5:
            shift = shift - float(np.median(resid)) * n
        if self.options.pose_correction:
            before = self.estimate
            self.estimate = Pose2(
                before.x + float(shift[0]), before.y + float(shift[1]), before.theta
            )
            yield self._correction_event(before, "door")
        return np.asarray(shift, dtype=np.float64)

    def _relax(self) -> Iterator[Event]:
        """Make the anchored map agree with itself (:func:`~core.mapper.relax`): move every
        space, its passages with it, and the robot with the space it is in; first, if that
        makes it agree better, put the learned odometry scale into the first space's length
        (:meth:`_rescaled_root`)."""
        shifts, cost = relax_cost(self.map, self.options.wall_gap)
        best = self._rescaled_root()
        if best is not None:
            tried, tried_cost = relax_cost(best[0], self.options.wall_gap, best[1])
            if tried_cost < cost:
                shifts = tried
            else:
                best = None
        moved = {k: d for k, d in shifts.items() if float(np.hypot(*d)) > 1e-6}
        if not moved and best is None:
            return
        yield self._phase("relax")
        if best is not None:
            self.map, _, scale = best
            root = self.map.spaces[0]
            self._start = _scaled_about(self._start, root, scale)
            yield self._room_event(root, final=True)
            for p in self.map.passages:
                if p.origin == root.id:
                    yield self._event("passage_found", {"passage": self._passage_dict(p.id)})
            if self.current == root.id:
                before = self.estimate
                self.estimate = _scaled_about(before, root, scale)
                yield self._correction_event(before, "first space rescaled")
        for space_id, delta in moved.items():
            space = self.map.space(space_id).moved(delta)
            self.map = self.map.with_space(space)
            yield self._room_event(space, final=True)
        for p in self.map.passages:
            if p.origin in moved:
                dx, dy = (float(c) for c in moved[p.origin])
                self.map = self.map.with_passage(replace(p, x=p.x + dx, y=p.y + dy))
                yield self._event("passage_found", {"passage": self._passage_dict(p.id)})
        if self.current in moved:
            before = self.estimate
            dx, dy = (float(c) for c in moved[self.current])
            self.estimate = Pose2(before.x + dx, before.y + dy, before.theta)
            yield self._correction_event(before, "map relaxed")

    def _rescaled_root(self) -> tuple[HybridMap, dict[int, FloatArray], tuple[float, float]] | None:
        """The map with the odometry's learned scale put into the first space's length.

        The first space is explored before the scale is learned. Along an axis longer than
        two sonar ranges no sweep spans it: its length may be what the wheels read, a few
        per cent long or short, and so may the places of the passages along it and of the
        start; or the front sonar's readings of its end walls may have measured it, in
        part or all. The first case is put right by scaling that axis about the space's
        centre (the map's origin) by the learned gain over the gain it was explored with
        (the mean over its travel), passages and start with it. :meth:`_relax` keeps that
        map only where it agrees with itself better than the map as explored: the rooms
        side by side along a corridor, each measured by sonar, span the corridor's true
        length.

        Returns the rescaled map, how far the first space's side of each passage of it
        moved, and the scale along the space's width and height; None without anchors or
        correction, or when the scale changes the length by less than
        :data:`ROOT_RESCALE_MIN`.
        """
        if not (self.options.anchors and self.options.pose_correction) or not self.map.spaces:
            return None
        scaled, raw = self._root_travel
        k = self._odometry_gain / (scaled / raw if raw > 0 else 1.0)
        root = self.map.spaces[0]
        reach = 2 * self.options.max_range
        scale = (k if root.width > reach else 1.0), (k if root.height > reach else 1.0)
        if max(abs(scale[0] - 1.0), abs(scale[1] - 1.0)) < ROOT_RESCALE_MIN:
            return None
        hybrid = self.map.with_space(
            replace(root, width=root.width * scale[0], height=root.height * scale[1])
        )
        moves: dict[int, FloatArray] = {}
        for p in hybrid.passages:
            if root.id not in (p.origin, p.dest):
                continue
            there = _scaled_about(Pose2(p.x, p.y, 0.0), root, scale)
            moves[p.id] = np.array([there.x - p.x, there.y - p.y])
            if p.origin == root.id:
                along = scale[0] if p.wall in ("bottom", "top") else scale[1]
                hybrid = hybrid.with_passage(
                    replace(p, x=there.x, y=there.y, offset=p.offset * along)
                )
        return hybrid, moves, scale

    def _navigate(self, goal: int) -> Generator[Event, None, bool]:
        """Go from the current space to space ``goal`` through explored passages."""
        if self.current is None or self.current == goal:
            return True
        route = self.map.route(self.current, goal)
        if route is None:
            return False
        yield self._phase("navigate", goal=goal)
        self._approached = True
        for there, passage in route:
            ok = yield from self._traverse(passage, forward=passage.origin == self.current)
            if not ok:
                return False
            self.current = there
        return True

    def _try_later(self, passage: Passage) -> bool:
        """Put ``passage`` back in the queue, unless this was its third try."""
        tries = self._tries.get(passage.id, 0) + 1
        self._tries[passage.id] = tries
        if tries < 3:
            self._queue.append(passage.id)
        return tries < 3

    def _try_opening(self, space: Space, wall: str, offset: float, width: float) -> Iterator[Event]:
        """Try an opening seen beyond ``space``'s ``wall`` (at ``offset`` along it, ``width``
        wide) as a passage, and explore the space behind it; it joins the map only once the
        robot is through (a guess that fails leaves no door in the map)."""
        if width < self._narrowest_door:
            return
        passage = place_passage(space, len(self.map.passages), wall, offset, width, True)
        reached = yield from self._navigate(space.id)
        if not reached or not (yield from self._traverse(passage, forward=True)):
            return
        self.counters["last_resort_passages"] += 1
        self._off_wall.add(passage.id)
        self.map = self.map.with_passage(passage)
        yield self._event("passage_found", {"passage": self._passage_dict(passage.id)})
        yield from self._explore_space(entry=passage)

    def _space_beyond(self, space: Space, wall: str, xy: FloatArray) -> Space | None:
        """The mapped space a step through ``space``'s ``wall`` at ``xy`` leads into, if any."""
        beyond = xy + space.normal(wall) * (self.options.wall_gap + 0.6)
        return self.map.space_at(beyond, margin=0.05)

    def _run(self) -> Iterator[Event]:
        yield self._pose_event()
        yield from self._explore_space(entry=None)
        yield from self._explore_queue()
        if len(self.map.spaces) == 1 and self._given_up:
            # Every way out of the first space given up: a run that would end in the space
            # it started in drives that space's walls once more, for a door it missed.
            found = yield from self._loop_again(self.map.spaces[0])
            if found:
                yield from self._explore_queue()
        if self.options.anchors:
            yield from self._relax()
        yield from self._merge_duplicates()
        self.phase = "done"
        yield self._event(
            "done",
            {
                "reason": "explored",
                "rooms": len(self.map.spaces),
                "passages": len(self.map.passages),
            },
        )
        self.reason = "explored"

    def _merge_duplicates(self) -> Iterator[Event]:
        """Take every space that spaces mapped before it cover for the most part
        (:data:`DUPLICATE_SHARE`) for the one of them it overlaps most: spaces do not
        overlap, and such a fit is a space seen again by a robot lost or back where it was
        (:meth:`~core.mapper.HybridMap.covering`). Its passages move onto that space's
        walls where they are; those that then join the space to itself go."""
        for space in self.map.spaces[1:]:
            into = self.map.covering(space.id, DUPLICATE_SHARE)
            if into is None:
                continue
            before = {p.id: p for p in self.map.passages}
            self.map, gone = self.map.merged(space.id, into)
            self.counters["spaces_merged"] += 1
            if self.current == space.id:
                self.current = into
            data = {"room": space.id, "into": into, "passages_removed": list(gone)}
            yield self._event("room_merged", data)
            for p in self.map.passages:
                if before[p.id] != p:
                    yield self._event("passage_found", {"passage": self._passage_dict(p.id)})

    def _loop_again(self, space: Space) -> Generator[Event, None, bool]:
        """Drive the walls of ``space`` (the first space, every way out of it given up)
        once more, the pose first fixed by a sweep, make passages of the openings seen on
        them where it has none, and queue those given up again, to be tried from the pose
        the loop fixed.

        Returns (as the generator's value) whether any passage was queued."""
        self.counters["second_loops"] += 1
        yield self._phase("follow_walls")
        if self.options.pose_correction:
            yield from self._relocalise(space)
        points: list[FloatArray] = []
        span = self._axes_span()
        openings, _ = yield from self._follow_walls(space, points, space.id, space.theta, span)
        found = self._on_walls(space, [o for o in openings if not (o.corner or o.ahead)])
        had = [p for p in self.map.passages if p.origin == space.id]
        new = [
            (w, offset, width)
            for w, offset, width in found
            if not any(p.wall == w and abs(p.offset - offset) < 0.6 for p in had)
        ]
        queued = len(self._queue)
        yield from self._add_passages(space, new)
        for p in had:
            if p.dest is None and p.width >= self._narrowest_door:
                key = self._given_up.pop(p.id, None)
                if key is not None:
                    self.counters[key] -= 1  # given up again if it fails again
                self.map = self.map.with_passage(replace(p, traversable=True))
                self._tries.pop(p.id, None)
                self._queue.append(p.id)
                yield self._event("passage_found", {"passage": self._passage_dict(p.id)})
        return len(self._queue) > queued

    def _explore_queue(self) -> Iterator[Event]:
        """Try the passages queued, then the openings set aside, until none is left."""
        while self._queue or self._reserve or self._open_ends or self._last_resort:
            if not self._queue:
                # Every passage tried: the corner openings set aside, then the open ends,
                # then the openings seen beyond a space's walls, where they lead out of the
                # space (not into one mapped since, nor, for the last, onto a passage
                # already there).
                pool = self._reserve or self._open_ends or self._last_resort
                space_id, w, offset, width = pool.popleft()
                space = self.map.space(space_id)
                xy = space.wall_point(w, offset)
                if self._space_beyond(space, w, xy) is not None:
                    continue
                if pool is not self._last_resort:
                    before = len(self.map.passages)
                    yield from self._add_passages(space, [(w, offset, width)])
                    new = range(before, len(self.map.passages))
                    if pool is self._open_ends:
                        self._off_wall.update(new)  # no door there to anchor to
                    key = "open_stretches" if pool is self._open_ends else "reserve_passages"
                    self.counters[key] += len(new)
                elif self.map.passage_near(xy, 0.6) is None:
                    yield from self._try_opening(space, w, offset, width)
                continue
            passage = self.map.passage(self._queue.popleft())
            if passage.dest is not None:
                continue
            origin = self.map.space(passage.origin)
            known = self._space_beyond(origin, passage.wall, passage.xy)
            if known is not None and known.id != origin.id:
                self.map = self.map.with_passage(replace(passage, dest=known.id))
                yield self._event("passage_found", {"passage": self._passage_dict(passage.id)})
                continue
            reached = yield from self._navigate(passage.origin)
            if not reached:
                # Not this passage's fault: try it again later, from wherever the robot is;
                # out in the open first if the way back got nowhere near its door.
                if not self._approached and self.current is not None:
                    yield from self._escape(self.map.space(self.current))
                if self._try_later(passage):
                    continue
            ok = reached and (yield from self._traverse(passage, forward=True))
            if not ok and reached and not self._approached:
                # The robot got nowhere near the door (it is stuck, or lost): not this
                # passage's fault. Back out into open space, and try it again later.
                yield from self._escape(origin)
                if self._try_later(passage):
                    continue
            if not ok:
                near = reached and self._approached
                key = "passages_failed" if near else "passages_unreached"
                self.counters[key] += 1
                self._given_up[passage.id] = key
                self.map = self.map.with_passage(replace(passage, traversable=False))
                yield self._event("passage_found", {"passage": self._passage_dict(passage.id)})
                continue
            yield from self._explore_space(entry=passage)
