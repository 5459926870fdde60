"""Angles, poses and ray casting against hand-computed values."""

from __future__ import annotations

import math

import numpy as np
import pytest

from core.geometry import (
    Pose2,
    as_points,
    as_segments,
    box_corners,
    cast_rays,
    min_segment_distance,
    perpendicular_feet,
    point_segment_distances,
    points_in_any_box,
    points_in_boxes,
    points_in_polygon,
    ray_segment_distances,
    segment_arrays,
    wrap_angle,
)


@pytest.mark.parametrize(
    ("angle", "expected"),
    [
        (0.0, 0.0),
        (math.pi, math.pi),
        (-math.pi, math.pi),
        (3 * math.pi, math.pi),
        (-3 * math.pi, math.pi),
        (2 * math.pi, 0.0),
        (1.5 * math.pi, -0.5 * math.pi),
        (-1.5 * math.pi, 0.5 * math.pi),
        (100.0, math.remainder(100.0, 2 * math.pi)),
    ],
)
def test_wrap_angle_values(angle: float, expected: float) -> None:
    assert wrap_angle(angle) == pytest.approx(expected, abs=1e-12)
    assert -math.pi < wrap_angle(angle) <= math.pi


def test_wrap_angle_keeps_in_range_values_bit_for_bit() -> None:
    for a in (0.1, -0.1, 3.0, -3.141592653589793 + 1e-15, math.pi):
        assert wrap_angle(a) == a


def test_wrap_angle_arrays() -> None:
    a = np.linspace(-20, 20, 1001)
    w = wrap_angle(a)
    assert w.shape == a.shape
    assert np.all((w > -math.pi) & (w <= math.pi))
    np.testing.assert_allclose(np.cos(w), np.cos(a), atol=1e-12)
    np.testing.assert_allclose(np.sin(w), np.sin(a), atol=1e-12)
    assert wrap_angle(np.array([-math.pi]))[0] == math.pi


def test_pose_wraps_theta_and_rejects_bad_numbers() -> None:
    assert Pose2(0, 0, 3 * math.pi).theta == pytest.approx(math.pi)
    for bad in (math.nan, math.inf, "1", None, True):
        with pytest.raises(ValueError, match=r"Pose2\.x"):
            Pose2(bad, 0.0, 0.0)  # type: ignore[arg-type]


def test_compose_and_inverse() -> None:
    a = Pose2(1.0, 2.0, 0.5)
    b = Pose2(-0.3, 0.7, -2.0)
    c = Pose2(4.0, -1.0, 3.0)
    ident = a @ a.inverse()
    assert ident.x == pytest.approx(0, abs=1e-12)
    assert ident.y == pytest.approx(0, abs=1e-12)
    assert ident.theta == pytest.approx(0, abs=1e-12)
    left, right = (a @ b) @ c, a @ (b @ c)
    assert (left.x, left.y, left.theta) == pytest.approx((right.x, right.y, right.theta))
    np.testing.assert_allclose((a @ b).matrix(), a.matrix() @ b.matrix(), atol=1e-12)
    rel = b.relative_to(a)
    back = a @ rel
    assert (back.x, back.y, back.theta) == pytest.approx((b.x, b.y, b.theta))


def test_compose_by_hand() -> None:
    # A robot at (1, 1) facing +y; a sonar 0.2 m ahead of it, facing its left.
    robot = Pose2(1.0, 1.0, math.pi / 2)
    sonar = robot @ Pose2(0.2, 0.0, math.pi / 2)
    assert (sonar.x, sonar.y, sonar.theta) == pytest.approx((1.0, 1.2, math.pi))


def test_apply_points() -> None:
    pose = Pose2(1.0, -2.0, math.pi / 2)
    pts = np.array([[1.0, 0.0], [0.0, 1.0], [0.0, 0.0]])
    out = pose.apply(pts)
    np.testing.assert_allclose(out, [[1.0, -1.0], [0.0, -2.0], [1.0, -2.0]], atol=1e-12)
    np.testing.assert_allclose(pose.apply((1.0, 0.0)), [1.0, -1.0], atol=1e-12)
    np.testing.assert_allclose(pose.inverse().apply(out), pts, atol=1e-12)
    with pytest.raises(ValueError, match="shape"):
        pose.apply(np.zeros((3, 3)))


def test_pose_dict_round_trip() -> None:
    pose = Pose2(1.25, -3.5, 0.75)
    assert Pose2.from_dict(pose.to_dict()) == pose
    assert Pose2.from_dict({"x": 1, "y": 2}) == Pose2(1.0, 2.0, 0.0)
    with pytest.raises(ValueError, match="unknown pose field"):
        Pose2.from_dict({"x": 1, "y": 2, "z": 3})
    with pytest.raises(ValueError, match="needs y"):
        Pose2.from_dict({"x": 1})
    with pytest.raises(ValueError, match="object"):
        Pose2.from_dict([1, 2, 3])


def test_ray_segment_distances_by_hand() -> None:
    segments = np.array(
        [
            [[2.0, -1.0], [2.0, 1.0]],  # a wall 2 m ahead
            [[0.0, 3.0], [5.0, 3.0]],  # a wall 3 m to the left
            [[-1.0, -1.0], [-1.0, 1.0]],  # behind
            [[0.0, 0.5], [4.0, 0.5]],  # parallel to the first ray
        ]
    )
    origins = np.zeros((3, 2))
    directions = np.array([[1.0, 0.0], [0.0, 1.0], [math.sqrt(0.5), math.sqrt(0.5)]])
    t = ray_segment_distances(origins, directions, segments)
    assert t.shape == (3, 4)
    assert t[0, 0] == pytest.approx(2.0)
    assert np.isinf(t[0, 1]) and np.isinf(t[0, 2]) and np.isinf(t[0, 3])
    assert t[1, 1] == pytest.approx(3.0)
    assert t[1, 3] == pytest.approx(0.5)
    assert np.isinf(t[2, 0])  # the diagonal crosses x = 2 at y = 2, beyond the wall's end
    assert t[2, 3] == pytest.approx(0.5 * math.sqrt(2))


def test_ray_through_a_joint_does_not_slip() -> None:
    # Two walls meeting at (1, 1); a ray straight at the joint.
    segments = np.array([[[1.0, 0.0], [1.0, 1.0]], [[1.0, 1.0], [0.0, 1.0]]])
    ranges, index = cast_rays(np.zeros((1, 2)), np.array([math.pi / 4]), segments)
    assert ranges[0] == pytest.approx(math.sqrt(2))
    assert index[0] in (0, 1)


def test_cast_rays_matches_the_vectorised_distances() -> None:
    rng = np.random.default_rng(3)
    segments = rng.uniform(-5, 5, size=(60, 2, 2))
    origins = rng.uniform(-5, 5, size=(40, 2))
    angles = rng.uniform(-math.pi, math.pi, size=40)
    ranges, index = cast_rays(origins, angles, segments)
    d = np.stack([np.cos(angles), np.sin(angles)], axis=1)
    t = ray_segment_distances(origins, d, segments)
    np.testing.assert_allclose(ranges, t.min(axis=1))
    hit = np.isfinite(ranges)
    np.testing.assert_array_equal(index[hit], t.argmin(axis=1)[hit])
    assert np.all(index[~hit] == -1)


def test_cast_rays_without_segments() -> None:
    ranges, index = cast_rays(np.zeros((2, 2)), np.zeros(2), np.zeros((0, 2, 2)))
    assert np.isinf(ranges).all() and (index == -1).all()


def test_distances_to_segments() -> None:
    segments = np.array([[[0.0, 0.0], [2.0, 0.0]]])
    pts = np.array([[1.0, 1.0], [3.0, 0.0], [-1.0, -1.0]])
    d = point_segment_distances(pts, segments)
    np.testing.assert_allclose(d[:, 0], [1.0, 1.0, math.sqrt(2)])
    p, e, _ = segment_arrays(segments)
    np.testing.assert_allclose(min_segment_distance(pts, p, e), d[:, 0])
    s, perp = perpendicular_feet(pts, segments)
    np.testing.assert_allclose(s[:, 0], [0.5, 1.5, -0.5])
    np.testing.assert_allclose(perp[:, 0], [1.0, 0.0, 1.0])


def test_boxes() -> None:
    corners = box_corners(1.0, 1.0, 2.0, 1.0, math.pi / 2)
    np.testing.assert_allclose(corners[0], [1.5, 0.0], atol=1e-12)
    boxes = np.array([[1.0, 1.0, math.pi / 2, 2.0, 1.0]])
    pts = np.array([[1.0, 1.9], [1.9, 1.0], [1.5, 2.0]])
    inside = points_in_boxes(pts, boxes)[:, 0]
    np.testing.assert_array_equal(inside, [True, False, True])
    np.testing.assert_array_equal(points_in_any_box(pts, boxes), inside)
    np.testing.assert_array_equal(points_in_boxes(pts, boxes, margin=0.2)[:, 0], [False] * 3)


def test_array_validation() -> None:
    with pytest.raises(ValueError, match=r"\(N, 2\)"):
        as_points(np.zeros((2, 3)))
    with pytest.raises(ValueError, match=r"points\[1\] is not finite"):
        as_points([[0.0, 0.0], [math.nan, 1.0]])
    with pytest.raises(ValueError, match="numbers"):
        as_points([["a", "b"]])
    with pytest.raises(ValueError, match=r"\(M, 2, 2\)"):
        as_segments(np.zeros((2, 2)))
    with pytest.raises(ValueError, match="not finite"):
        as_segments([[[0.0, 0.0], [math.inf, 0.0]]])
    assert as_segments([]).shape == (0, 2, 2)


def test_points_in_an_l_shaped_polygon_either_winding() -> None:
    ring = np.array([[0, 0], [4, 0], [4, 1], [1, 1], [1, 3], [0, 3]], dtype=np.float64)
    pts = np.array([[0.5, 0.5], [3.5, 0.5], [0.5, 2.5], [2.0, 2.0], [5.0, 0.5], [-0.1, 1.0]])
    want = [True, True, True, False, False, False]
    assert points_in_polygon(pts, ring).tolist() == want
    assert points_in_polygon(pts, ring[::-1]).tolist() == want
    assert points_in_polygon(np.zeros((0, 2)), ring).shape == (0,)
