"""The sonar model: specular walls, corners, edges, phantoms, noise, against the geometry."""

from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import pytest

from core.floorplan import builtin_plan
from core.geometry import Pose2
from core.sonar import (
    DEFAULT_FOV,
    SonarModel,
    SonarReading,
    SonarSpec,
    beam_points,
    p3dx_ring,
    rotating_sonar,
    simulate,
    simulate_scan,
    six_sonar_ring,
    uniform_ring,
)
from core.world import World

HALF_FOV = DEFAULT_FOV / 2
IDEAL = SonarModel.ideal()  # no noise, no rounding, no phantoms, no diffuse echoes
ONE = (SonarSpec(),)  # one transducer at the robot's centre, facing forward


def wall_at(x: float, *more: tuple[tuple[float, float], tuple[float, float]]) -> World:
    """A long wall x = const (plus any extra segments)."""
    segs = [((x, -50.0), (x, 50.0)), *more]
    return World(segments=np.array(segs, dtype=float))


def fire(
    world: World,
    pose: Pose2,
    model: SonarModel = IDEAL,
    sonars: tuple[SonarSpec, ...] = ONE,
    seed: int = 0,
) -> SonarReading:
    return simulate(world, pose, sonars, np.random.default_rng(seed), model)[0]


def test_perpendicular_wall_gives_the_perpendicular_range() -> None:
    r = fire(wall_at(2.0), Pose2())
    assert r.range == pytest.approx(2.0) and r.kind == "wall"
    assert r.point == pytest.approx((2.0, 0.0))
    noisy = fire(wall_at(2.0), Pose2(), SonarModel())
    assert noisy.range is not None and abs(noisy.range - 2.0) < 5 * 0.01 * 2.0


@pytest.mark.parametrize("off_deg", [5.0, 10.0, 14.5])
def test_oblique_wall_inside_the_beam_echoes_at_the_perpendicular_range(off_deg: float) -> None:
    a = math.radians(off_deg)
    r = fire(wall_at(2.0), Pose2(0.0, 0.0, a))
    assert r.range == pytest.approx(2.0)  # not 2 / cos(a), the distance along the axis
    # ... and the point is placed on the beam axis, inside the room: the sonar arc.
    assert r.point == pytest.approx((2.0 * math.cos(a), 2.0 * math.sin(a)))


@pytest.mark.parametrize("off_deg", [16.0, 25.0, 40.0, 70.0])
def test_oblique_wall_beyond_half_the_beam_gives_no_echo(off_deg: float) -> None:
    r = fire(wall_at(2.0), Pose2(0.0, 0.0, math.radians(off_deg)))
    assert r.range is None and r.point is None and r.kind == "none"


def test_oblique_wall_beyond_half_the_beam_may_give_a_phantom() -> None:
    a = 0.4  # 23° from the normal of x = 2; a second wall y = 3 closes the two-bounce path
    world = wall_at(2.0, ((-5.0, 3.0), (5.0, 3.0)))
    spec = (SonarSpec(max_range=10.0),)
    d1 = 2.0 / math.cos(a)
    d2 = (3.0 - 2.0 * math.tan(a)) / math.sin(a)
    phantom = fire(world, Pose2(0, 0, a), SonarModel.ideal(multipath_prob=1.0), spec)
    assert phantom.kind == "phantom"
    assert phantom.range == pytest.approx(d1 + d2)
    assert phantom.range > d1  # longer than the wall along the axis
    assert fire(world, Pose2(0, 0, a), IDEAL, spec).range is None
    # A phantom beyond the maximum range is no echo.
    assert fire(world, Pose2(0, 0, a), SonarModel.ideal(multipath_prob=1.0)).range is None


def test_concave_corner_echoes_over_the_whole_beam() -> None:
    world = World.from_plan(builtin_plan("empty_room"))
    towards = -3 * math.pi / 4  # from (1, 1) straight at the corner (0, 0)
    for off in (0.0, math.radians(10.0), -math.radians(14.0)):
        r = fire(world, Pose2(1.0, 1.0, towards + off))
        assert r.kind == "corner"
        assert r.range == pytest.approx(math.sqrt(2))
    assert fire(world, Pose2(1.0, 1.0, towards + math.radians(16.0))).range is None


def test_convex_edge_echoes_only_near_the_axis() -> None:
    # A box turned by 45°, one corner at (2, 0) pointing at the sensor: its faces are 45° off.
    c = np.array([[2.0, 0.0], [2.5, -0.5], [3.0, 0.0], [2.5, 0.5]])
    box = np.stack([c, np.roll(c, -1, axis=0)], axis=1)
    world = World(segments=box, convex=c[:1])  # only the near corner is a reflector here
    r = fire(world, Pose2())
    assert r.kind == "edge" and r.range == pytest.approx(2.0)
    # Narrower than the beam: half of the half-beam by default.
    assert fire(world, Pose2(0, 0, 0.6 * HALF_FOV)).range is None
    assert fire(world, Pose2(0, 0, 0.4 * HALF_FOV)).range == pytest.approx(2.0)
    assert fire(world, Pose2(), SonarModel.ideal(edge_prob=0.0)).range is None
    # Weak: beyond edge_max_range it is not heard.
    assert fire(world, Pose2(-1.5, 0, 0)).range is None


def test_diffuse_backscatter_from_the_beam_edge() -> None:
    model = SonarModel.ideal(diffuse_prob=1.0)
    a = 0.5  # the foot (0°) is outside the beam; its nearer edge is 0.5 − 15° off the normal
    r = fire(wall_at(2.0), Pose2(0, 0, a), model)
    assert r.kind == "diffuse"
    assert r.range == pytest.approx(2.0 / math.cos(a - HALF_FOV))
    # Beyond the largest incidence (30°) nothing comes back.
    assert (
        fire(wall_at(2.0), Pose2(0, 0, math.radians(30.0) + HALF_FOV + 0.01), model).range is None
    )
    # ... nor beyond its range.
    assert fire(wall_at(3.5), Pose2(0, 0, a), model).range is None


def test_nearest_target_wins() -> None:
    # A wall at 2 m in front of a wall at 3 m: the first echo is reported.
    world = World(
        segments=np.array([[[2.0, -1.0], [2.0, 1.0]], [[3.0, -5.0], [3.0, 5.0]]], dtype=float)
    )
    assert fire(world, Pose2()).range == pytest.approx(2.0)
    # A wall hidden behind another never echoes: from below, the short wall hides the far one.
    hidden = World(
        segments=np.array([[[-1.0, 1.0], [1.0, 1.0]], [[-0.2, 3.0], [0.2, 3.0]]], dtype=float)
    )
    assert fire(hidden, Pose2(0.0, 0.0, math.pi / 2)).range == pytest.approx(1.0)
    assert fire(hidden, Pose2(0.0, 2.0, math.pi / 2)).range == pytest.approx(1.0)


def test_walls_beyond_every_sonars_reach_change_no_reading() -> None:
    # The echo search only looks at what lies within the ring's reach; a copy of the whole
    # floor 200 m away (walls, corners, edges) must leave every reading bit for bit alone.
    world = World.from_plan(builtin_plan("large_floor"))
    far = np.array([200.0, 0.0])
    doubled = dataclasses.replace(
        world,
        segments=np.concatenate([world.segments, world.segments + far]),
        concave=np.concatenate([world.concave, world.concave + far]),
        concave_bisector=np.concatenate([world.concave_bisector] * 2),
        concave_half_angle=np.concatenate([world.concave_half_angle] * 2),
        convex=np.concatenate([world.convex, world.convex + far]),
    )
    rng = np.random.default_rng(3)
    x0, y0, x1, y1 = world.bounds()
    poses = [Pose2(*rng.uniform((x0, y0, -3.0), (x1, y1, 3.0))) for _ in range(60)]
    for ring in (six_sonar_ring(), p3dx_ring(), rotating_sonar()):
        for k, pose in enumerate(poses):
            a = simulate_scan(world, pose, ring, np.random.default_rng(k)).ranges
            b = simulate_scan(doubled, pose, ring, np.random.default_rng(k)).ranges
            assert a.tobytes() == b.tobytes(), (pose, a, b)
    # … and the readings there are the same as here, seen from the same place 200 m away.
    for k, pose in enumerate(poses):
        here = simulate_scan(doubled, pose, six_sonar_ring(), np.random.default_rng(k)).ranges
        there = Pose2(pose.x + 200.0, pose.y, pose.theta)
        away = simulate_scan(doubled, there, six_sonar_ring(), np.random.default_rng(k)).ranges
        np.testing.assert_allclose(away, here, atol=1e-9)


def test_range_limits() -> None:
    assert fire(wall_at(0.1), Pose2()).range == pytest.approx(0.15)  # clamped to min_range
    assert fire(wall_at(6.0), Pose2()).range is None  # beyond 5 m
    assert fire(wall_at(6.0), Pose2(), sonars=(SonarSpec(max_range=8.0),)).range == 6.0
    assert fire(wall_at(2.0), Pose2(), SonarModel.ideal(max_range=1.5)).range is None
    assert fire(wall_at(2.0), Pose2(), SonarModel.ideal(min_range=2.5, max_range=4)).range == 2.5


def test_noise_is_one_percent() -> None:
    world = wall_at(2.0)
    model = SonarModel(quantum=0.0)
    rng = np.random.default_rng(11)
    ranges = np.array(
        [simulate_scan(world, Pose2(), ONE, rng, model).ranges[0] for _ in range(4000)]
    )
    assert np.isfinite(ranges).all()
    rel = ranges / 2.0 - 1.0
    assert abs(rel.mean()) < 0.001
    assert 0.0095 < rel.std() < 0.0105


def test_quantisation() -> None:
    r = fire(wall_at(2.0), Pose2(), SonarModel(quantum=0.01), seed=3)
    assert r.range is not None
    assert abs(r.range * 100 - round(r.range * 100)) < 1e-9


def test_same_seed_same_readings() -> None:
    world = World.from_plan(builtin_plan("paper_floor"))
    ring = p3dx_ring()
    pose = Pose2(2.0, 0.2, 0.3)
    a = [simulate(world, pose, ring, np.random.default_rng(5)) for _ in range(2)]
    assert a[0] == a[1]
    rng1, rng2 = np.random.default_rng(9), np.random.default_rng(9)
    for _ in range(20):
        s1 = simulate_scan(world, pose, ring, rng1).ranges
        s2 = simulate_scan(world, pose, ring, rng2).ranges
        assert s1.tobytes() == s2.tobytes()
    other = simulate(world, pose, ring, np.random.default_rng(6))
    assert other != a[0]


def test_readings_are_json_safe_and_on_the_beam_axis() -> None:
    world = World.from_plan(builtin_plan("cluttered"))
    ring = six_sonar_ring()
    pose = Pose2(1.5, 1.5, 0.3)
    readings = simulate(world, pose, ring, np.random.default_rng(2))
    text = json.dumps([r.to_dict() for r in readings], allow_nan=False)
    assert "NaN" not in text and "Infinity" not in text
    assert [r.index for r in readings] == list(range(6))
    for r, spec in zip(readings, ring, strict=True):
        mount = pose @ spec.mount
        assert r.origin == pytest.approx((mount.x, mount.y))
        assert r.angle == pytest.approx(mount.theta)
        if r.range is None:
            assert r.point is None and not r.hit
            continue
        assert r.point == pytest.approx(
            (mount.x + r.range * math.cos(mount.theta), mount.y + r.range * math.sin(mount.theta))
        )
    # The same ranges re-projected from the pose give the same points.
    pts = beam_points(pose, ring, [r.range for r in readings])
    np.testing.assert_allclose(pts, [r.point for r in readings if r.point is not None])
    # From another pose (odometry) they move rigidly with it.
    odom = Pose2(0.0, 0.0, 0.0)
    moved = beam_points(odom, ring, [r.range for r in readings])
    np.testing.assert_allclose(odom.apply(pose.inverse().apply(pts)), moved, atol=1e-12)


def test_ring_presets() -> None:
    six = six_sonar_ring()
    assert [round(math.degrees(s.yaw)) for s in six] == [0, 45, 90, 180, -90, -45]
    assert all(s.fov == pytest.approx(0.5236, abs=1e-4) for s in six)
    assert all(s.min_range == 0.15 and s.max_range == 5.0 for s in six)
    p3 = p3dx_ring()
    assert len(p3) == 16
    assert (p3[0].x, p3[0].y, p3[0].yaw) == pytest.approx((0.069, 0.136, math.pi / 2))
    assert (p3[11].x, p3[11].y) == pytest.approx((-0.255, -0.027))
    assert p3[11].yaw == pytest.approx(math.radians(-170))
    sweep = rotating_sonar(5.0)
    assert len(sweep) == 72
    assert all(-math.pi < s.yaw <= math.pi for s in sweep)
    assert sweep[1].yaw == pytest.approx(math.radians(5.0))
    scitos = uniform_ring(24, clockwise=True)
    assert scitos[1].yaw == pytest.approx(math.radians(-15.0))
    assert len(rotating_sonar(90.0, x=0.1)) == 4


def test_rotating_sweep_sees_the_four_walls() -> None:
    world = World.from_plan(builtin_plan("empty_room"))
    readings = simulate(world, Pose2(3.0, 2.0, 0.0), rotating_sonar(5.0), np.random.default_rng(0))
    ranges = {round(math.degrees(r.angle)): r.range for r in readings if r.range is not None}
    assert ranges[90] == pytest.approx(4.0, rel=0.05)
    assert ranges[180] == pytest.approx(3.0, rel=0.05)
    assert ranges[-90] == pytest.approx(2.0, rel=0.05)


def test_bad_input() -> None:
    world = wall_at(2.0)
    rng = np.random.default_rng(0)
    with pytest.raises(ValueError, match="fov must be in"):
        SonarSpec(fov=0.0)
    with pytest.raises(ValueError, match=r"max_range .* must be greater than min_range"):
        SonarSpec(min_range=2.0, max_range=1.0)
    with pytest.raises(ValueError, match="x must be finite"):
        SonarSpec(x=math.nan)
    with pytest.raises(ValueError, match="noise_frac must be >= 0"):
        SonarModel(noise_frac=-0.1)
    with pytest.raises(ValueError, match="multipath_prob must be in"):
        SonarModel(multipath_prob=1.5)
    with pytest.raises(ValueError, match="is not above min_range"):
        simulate(world, Pose2(), (SonarSpec(max_range=1.0),), rng, SonarModel(min_range=2.0))
    with pytest.raises(ValueError, match=r"rng must be a numpy\.random\.Generator"):
        simulate(world, Pose2(), ONE, 42, IDEAL)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="pose must be a Pose2"):
        simulate(world, (0, 0, 0), ONE, rng, IDEAL)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="world must be a World"):
        simulate("world", Pose2(), ONE, rng, IDEAL)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="sonars must be a sequence"):
        simulate(world, Pose2(), SonarSpec(), rng, IDEAL)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match=r"sonars\[0\] must be a SonarSpec"):
        simulate(world, Pose2(), [1.0], rng, IDEAL)  # type: ignore[list-item]
    with pytest.raises(ValueError, match="model must be a SonarModel"):
        simulate(world, Pose2(), ONE, rng, {"noise_frac": 0})  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="does not divide 360"):
        rotating_sonar(7.0)
    with pytest.raises(ValueError, match="n must be a whole number"):
        uniform_ring(0)
    with pytest.raises(ValueError, match="got 1 ranges for 6 sonars"):
        beam_points(Pose2(), six_sonar_ring(), [1.0])


def test_empty_ring() -> None:
    assert simulate(wall_at(2.0), Pose2(), (), np.random.default_rng(0)) == ()
