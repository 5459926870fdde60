"""Motion, odometry drift and collisions of the simulated robot."""

from __future__ import annotations

import math

import numpy as np
import pytest

from core.floorplan import builtin_plan
from core.geometry import Pose2
from core.robot import Motion, OdometryModel, Robot, RobotState, go_to_motions
from core.world import World

WORLD = World.from_plan(builtin_plan("empty_room"))  # 10 x 6 m, corner at the origin


def rng(seed: int = 0) -> np.random.Generator:
    return np.random.default_rng(seed)


def close(a: Pose2, b: Pose2, tol: float = 1e-9) -> bool:
    return (
        abs(a.x - b.x) < tol
        and abs(a.y - b.y) < tol
        and abs(math.remainder(a.theta - b.theta, 2 * math.pi)) < tol
    )


def test_perfect_odometry_equals_the_truth() -> None:
    robot = Robot(WORLD, odometry=OdometryModel.perfect())
    state = robot.start(Pose2(3.0, 2.0, 0.0))
    g = rng(1)
    for motion in [
        Motion("translate", 2.0),
        Motion("rotate", 1.0),
        Motion("translate", 1.5),
        Motion("rotate", -2.5),
        Motion("translate", -0.7),
    ]:
        state = robot.execute(state, [motion], g)
        assert close(state.odom_in_world, state.true), state
        assert not state.collided
    assert state.travelled == pytest.approx(2.0 + 1.5 + 0.7)
    assert state.turned == pytest.approx(1.0 + 2.5)
    assert close(state.drift, Pose2.identity())


def test_distance_scale_error() -> None:
    model = OdometryModel(0.02, 0.0, 0.0, 0.0, 0.0, 0.0)
    robot = Robot(WORLD, odometry=model)
    state = robot.translate(robot.start(Pose2(1.0, 3.0, 0.0)), 8.0, rng())
    assert state.odom.x == pytest.approx(8.0)  # the encoders say 8 m ...
    assert state.true.x - 1.0 == pytest.approx(8.0 / 1.02)  # ... the wheels drove 7.84 m
    assert state.true.y == pytest.approx(3.0)


def test_heading_drift() -> None:
    drift = math.radians(3.0) / 10.0  # 3° per 10 m
    robot = Robot(WORLD, odometry=OdometryModel(0.0, drift, 0.0, 0.0, 0.0, 0.0))
    state = robot.translate(robot.start(Pose2(1.0, 1.0, 0.0)), 8.0, rng())
    assert state.odom == Pose2(8.0, 0.0, 0.0) or close(state.odom, Pose2(8.0, 0.0, 0.0))
    assert state.true.theta == pytest.approx(drift * 8.0)
    # A constant curvature: the robot ends on an arc, lateral error ≈ drift·d²/2.
    assert state.true.y - 1.0 == pytest.approx(drift * 8.0**2 / 2, rel=0.01)


def test_turn_scale_error() -> None:
    robot = Robot(WORLD, odometry=OdometryModel(0.0, 0.0, 0.05, 0.0, 0.0, 0.0))
    state = robot.rotate(robot.start(Pose2(3.0, 3.0, 0.0)), math.pi / 2, rng())
    assert state.odom.theta == pytest.approx(math.pi / 2)
    assert state.true.theta == pytest.approx(math.pi / 2 / 1.05)


def test_random_errors_grow_with_the_square_root_of_distance() -> None:
    model = OdometryModel(0.0, 0.0, 0.0, 0.02, 0.0, 0.0)
    robot = Robot(WORLD, odometry=model)
    start = robot.start(Pose2(1.0, 3.0, 0.0))
    g = rng(4)
    ends = np.array([robot.translate(start, 4.0, g).true.x - 1.0 for _ in range(400)])
    assert ends.mean() == pytest.approx(4.0, abs=0.01)
    assert ends.std() == pytest.approx(0.02 * math.sqrt(4.0), rel=0.15)


def test_default_drift_is_pioneer_like() -> None:
    """A few % of distance and a few degrees per 10 m: a 10 m loop of odometry drifts visibly."""
    model = OdometryModel()
    assert 0.01 <= abs(model.scale_error) <= 0.05
    assert math.radians(1) <= abs(model.heading_drift) * 10 <= math.radians(6)
    robot = Robot(World.from_plan(builtin_plan("large_floor")))
    state = robot.start(Pose2(1.0, 1.0, 0.0))
    state = robot.follow(state, [(5.0, 0.0), (10.0, 0.0)], rng(2))
    assert not state.collided
    error = state.odom_in_world.distance_to(state.true)
    assert 0.1 < error < 1.0  # 2 % of 10 m along, ≈ 0.26 m across


def test_collision_stops_the_robot() -> None:
    robot = Robot(WORLD, odometry=OdometryModel.perfect())
    state = robot.start(Pose2(8.0, 3.0, 0.0))
    state = robot.translate(state, 5.0, rng())
    assert state.collided
    assert state.true.x == pytest.approx(10.0 - robot.radius, abs=robot.contact_tol + 1e-9)
    assert state.true.x <= 10.0 - robot.radius  # never inside the wall
    assert not WORLD.collides(state.true, robot.radius)
    assert state.odom.x == pytest.approx(state.true.x - 8.0)  # the encoders saw the short move
    # Turning away and driving on works, and says so.
    state = robot.rotate(state, math.pi, rng())
    state = robot.translate(state, 1.0, rng())
    assert not state.collided
    assert state.true.x == pytest.approx(10.0 - robot.radius - 1.0, abs=2e-3)


def test_collision_with_an_obstacle_and_through_a_door() -> None:
    plan = builtin_plan("cluttered")
    robot = Robot(World.from_plan(plan), odometry=OdometryModel.perfect())
    # Towards the table (x 1.7…3.3, y 3.8…4.6) from below.
    state = robot.translate(robot.start(Pose2(2.5, 2.0, math.pi / 2)), 3.0, rng())
    assert state.collided
    assert state.true.y == pytest.approx(3.8 - robot.radius, abs=2e-3)
    # Through the 1 m door from the lab into the store.
    state = robot.translate(robot.start(Pose2(7.0, 1.5, 0.0)), 2.5, rng())
    assert not state.collided
    assert robot.world.room_of(state.true.x, state.true.y) == "store"


def test_go_to_reaches_the_odometry_goal() -> None:
    robot = Robot(WORLD)
    state = robot.start(Pose2(3.0, 2.0, 0.0))
    motions = go_to_motions(state.odom, 2.0, 1.0)
    assert [m.kind for m in motions] == ["rotate", "translate"]
    assert motions[0].amount == pytest.approx(math.atan2(1.0, 2.0))
    assert motions[1].amount == pytest.approx(math.sqrt(5.0))
    state = robot.go_to(state, 2.0, 1.0, rng(3))
    assert (state.odom.x, state.odom.y) == pytest.approx((2.0, 1.0))
    assert state.true.distance_to(Pose2(5.0, 3.0)) < 0.2  # where odometry errors took it
    assert go_to_motions(state.odom, state.odom.x, state.odom.y) == ()


def test_same_seed_same_motion() -> None:
    robot = Robot(WORLD)
    start = robot.start(Pose2(3.0, 2.0, 0.0))
    plan = [Motion("translate", 2.0), Motion("rotate", 1.2), Motion("translate", 1.0)]
    a = robot.execute(start, plan, rng(8))
    b = robot.execute(start, plan, rng(8))
    c = robot.execute(start, plan, rng(9))
    assert a == b
    assert a != c
    assert a.odom == c.odom  # odometry follows the commands; only the truth differs


def test_states_are_values() -> None:
    robot = Robot(WORLD)
    start = robot.start(Pose2(3.0, 2.0, 0.0))
    moved = robot.translate(start, 1.0, rng())
    assert start == RobotState.at(Pose2(3.0, 2.0, 0.0))  # unchanged
    assert moved is not start
    with pytest.raises(AttributeError):
        moved.collided = True  # type: ignore[misc]
    data = moved.to_dict()
    assert set(data) == {"true", "odom", "odom_origin", "travelled", "turned", "collided"}


def test_bad_input() -> None:
    with pytest.raises(ValueError, match="world must be a World"):
        Robot("world")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="radius must be > 0"):
        Robot(WORLD, radius=0.0)
    with pytest.raises(ValueError, match="odometry must be an OdometryModel"):
        Robot(WORLD, odometry={})  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="scale_error must be in"):
        OdometryModel(scale_error=0.7)
    with pytest.raises(ValueError, match="distance_noise must be >= 0"):
        OdometryModel(distance_noise=-0.1)
    with pytest.raises(ValueError, match="heading_drift must be finite"):
        OdometryModel(heading_drift=math.nan)
    robot = Robot(WORLD)
    with pytest.raises(ValueError, match="collides with the world"):
        robot.start(Pose2(0.1, 3.0, 0.0))
    state = robot.start(Pose2(3.0, 2.0, 0.0))
    with pytest.raises(ValueError, match=r"rng must be a numpy\.random\.Generator"):
        robot.translate(state, 1.0, None)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="state must be a RobotState"):
        robot.rotate(Pose2(), 1.0, rng())  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="distance must be finite"):
        robot.translate(state, math.inf, rng())
    with pytest.raises(ValueError, match="kind must be 'rotate' or 'translate'"):
        Motion("jump", 1.0)
    with pytest.raises(ValueError, match="motions must be Motion values"):
        robot.execute(state, [("rotate", 1.0)], rng())  # type: ignore[list-item]
