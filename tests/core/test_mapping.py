"""Passage finding, pose correction and the hybrid map, each against known geometry."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from core.correction import (
    JAMB_SHORT,
    heading_error_from_residuals,
    jamb_echoes,
    position_by_proportion,
)
from core.doors import find_openings
from core.explorer import (
    CLEAR_MARGIN,
    CUT_DEPTH,
    OPEN_MARGIN,
    _carried_offset,
    _cut_at_corner,
    _line_behind,
)
from core.geometry import Pose2
from core.mapper import (
    HybridMap,
    Passage,
    Space,
    anchor_delta,
    place_passage,
    relax,
    relax_cost,
)


def test_an_opening_is_found_where_the_wall_reads_long() -> None:
    s = np.arange(0.0, 5.0, 0.1)
    expected = np.full(len(s), 0.4)
    r = expected + np.random.default_rng(0).normal(0, 0.004, len(s))
    door = (s > 2.0) & (s < 2.9)
    r[door] = np.where(np.arange(door.sum()) % 2 == 0, np.inf, 3.5)
    (opening,) = find_openings(s, r, expected)
    assert opening.centre == pytest.approx(2.45, abs=0.06)
    assert opening.width == pytest.approx(0.9, abs=0.11)


def test_a_missed_echo_is_not_a_door_and_a_stray_jamb_echo_does_not_split_one() -> None:
    s = np.arange(0.0, 4.0, 0.1)
    e = np.full(len(s), 0.4)
    r = e.copy()
    r[10] = np.inf  # one missed echo
    r[20:29] = np.inf
    r[24] = 0.42  # a jamb echo inside the opening
    openings = find_openings(s, r, e)
    assert len(openings) == 1
    assert openings[0].width == pytest.approx(0.9, abs=0.01)


def test_a_door_in_a_thick_wall_is_an_opening_at_the_explorers_margin() -> None:
    # Side readings every 0.1 m along the top wall of office_d's start room (seed 0), 0.4 m
    # from it: the beam's edge catches the far end of the door's jambs, 0.4 m deeper (the
    # wall's thickness), on either side of four readings with no echo. At a 0.5 m margin
    # those are closed and the opening is 0.4 m: too short, and the door was never found.
    inf = np.inf
    r = np.array([0.4] * 4 + [0.8, inf, inf, inf, inf, 0.8, 0.8] + [0.4] * 6)
    s = np.arange(len(r)) * 0.1
    e = np.full(len(r), 0.4)
    assert find_openings(s, r, e, margin=0.5) == []
    (opening,) = find_openings(s, r, e, margin=OPEN_MARGIN, core_margin=CLEAR_MARGIN)
    assert opening.width == pytest.approx(0.7, abs=0.01)
    assert opening.centre == pytest.approx(0.7, abs=0.01)


def test_a_wall_the_robot_drifts_away_from_is_no_opening() -> None:
    # empty_room seed 11: a side begun 0.4 m off the wall, the range falling back from 0.8
    # to the follow distance. Past OPEN_MARGIN for six readings, but never clearly open:
    # with the clear margin it is no door (it was one, and the robot tried to drive
    # through the wall there).
    r = np.array([0.84, 0.82, 0.8, 0.78, 0.76, 0.73, 0.68, 0.6, 0.52, 0.45, 0.4, 0.4, 0.4])
    s = np.arange(len(r)) * 0.1
    e = np.full(len(r), 0.4)
    assert len(find_openings(s, r, e, margin=OPEN_MARGIN)) == 1
    assert find_openings(s, r, e, margin=OPEN_MARGIN, core_margin=CLEAR_MARGIN) == []


def test_find_openings_rejects_bad_arrays() -> None:
    with pytest.raises(ValueError, match="one length"):
        find_openings([0, 1], [1.0], [1.0, 1.0])
    with pytest.raises(ValueError, match="increasing"):
        find_openings([0, 1, 1], [1, 1, 1], [1, 1, 1])


def test_a_door_cut_off_by_the_corner_a_side_ends_at() -> None:
    # The top side of a room, driven west at 0.4 m from the wall (0.1 m steps, a 0.21 m beam
    # footprint), ends 0.6 m short of the corner. A 0.9 m door runs from the corner: the side
    # sonar saw through it for the last two readings. The door: from the first of them, less
    # half the beam, to the corner.
    along = np.arange(0.0, 4.0, 0.1)
    ranges = np.full(len(along), 0.4)
    ranges[-2:] = [2.5, np.inf]
    cut = _cut_at_corner(along, ranges, 0.4, 0.21, 0.6, 0.55)
    assert cut is not None
    first, width = cut
    assert first == pytest.approx(3.8)
    assert width == pytest.approx(0.1 + 0.105 + 0.6)
    # One reading is a missed echo, not a door; a side that did not end at a corner, or
    # saw through the wall all along, says nothing; nor does a wall just past the follow
    # distance (a wall behind the furniture followed).
    one = np.full(len(along), 0.4)
    one[-1] = np.inf
    assert _cut_at_corner(along, one, 0.4, 0.21, 0.6, 0.55) is None
    assert _cut_at_corner(along, ranges, 0.4, 0.21, None, 0.55) is None
    assert _cut_at_corner(along, np.full(len(along), np.inf), 0.4, 0.21, 0.6, 0.55) is None
    near = ranges.copy()
    near[-2:] = 0.4 + CUT_DEPTH - 0.05
    assert _cut_at_corner(along, near, 0.4, 0.21, 0.6, 0.55) is None
    # Past the end of furniture followed, a metre seen through: no door cut short.
    long = np.full(len(along), 0.4)
    long[-10:] = 2.6
    assert _cut_at_corner(along, long, 0.4, 0.21, 0.6, 0.55) is None
    # Narrower than the robot can pass: no door.
    assert _cut_at_corner(along, ranges, 0.4, 0.21, 0.2, 0.55) is None


@pytest.mark.parametrize("delta_deg", [-3.0, -0.5, 0.0, 1.0, 4.0])
def test_heading_error_from_the_drift_of_the_side_range(delta_deg: float) -> None:
    s = np.linspace(0.0, 1.0, 11)
    rng = np.random.default_rng(1)
    residual = 0.02 + s * math.sin(math.radians(delta_deg)) + rng.normal(0, 0.002, len(s))
    delta = heading_error_from_residuals(s, residual)
    assert delta is not None
    assert math.degrees(delta) == pytest.approx(delta_deg, abs=0.4)
    assert heading_error_from_residuals(s[:3], residual[:3]) is None


def test_a_drift_no_odometry_makes_gives_no_heading() -> None:
    # The side range grows 0.4 m per metre driven: 23.6°, a line of furniture set askew.
    s = np.linspace(0.0, 1.0, 11)
    assert heading_error_from_residuals(s, 0.4 * s) is None
    assert heading_error_from_residuals(s, 0.4 * s, max_error=math.radians(30)) == pytest.approx(
        math.asin(0.4), abs=1e-9
    )


def test_position_by_proportion_recovers_the_pose() -> None:
    space = Space(0, 1.0, 2.0, 0.2, 6.0, 4.0)
    true = space.pose @ Pose2(1.2, -0.7, 0.0)  # aligned with the space's u axis
    estimate = space.pose @ Pose2(1.5, -0.4, 0.0)  # 0.3 m off on both axes
    local = true.relative_to(space.pose)
    dists = {
        0.0: 3.0 - local.x,
        math.pi: 3.0 + local.x,
        math.pi / 2: 2.0 - local.y,
        -math.pi / 2: 2.0 + local.y,
    }
    beams = [(true.theta + a, d) for a, d in dists.items()]
    fix = position_by_proportion(space, estimate, beams)
    assert (fix.used_u, fix.used_v) == (2, 2)
    assert fix.pose.distance_to(true) < 1e-9
    # An obstacle in front: that reading disagrees with the rectangle and is left out.
    beams[0] = (beams[0][0], 0.8)
    fix = position_by_proportion(space, estimate, beams)
    assert fix.used_u == 1 and fix.pose.distance_to(true) < 1e-9


def test_two_opposite_walls_that_add_up_fix_a_pose_far_off() -> None:
    # In a 2 m corridor an estimate 0.8 m off across it: each reading alone is too far from
    # what the estimate expects, but together they span the corridor's width.
    space = Space(0, 0.0, 0.0, 0.0, 12.0, 2.0)
    true = space.pose @ Pose2(-2.0, -0.55, 0.0)
    estimate = space.pose @ Pose2(-2.0, 0.25, 0.0)
    beams = [(math.pi / 2, 1.0 + 0.55), (-math.pi / 2, 1.0 - 0.55), (0.0, None), (math.pi, None)]
    fix = position_by_proportion(space, estimate, beams)
    assert fix.paired == (False, True)
    assert fix.used_v == 2
    assert fix.pose.distance_to(true) == pytest.approx(0.0, abs=1e-9)
    # One of them through a door (reading 1.5 m long): they no longer add up, and alone
    # neither is near enough to be trusted.
    beams[0] = (math.pi / 2, 1.0 + 0.55 + 1.5)
    fix = position_by_proportion(space, estimate, beams)
    assert fix.paired == (False, False)
    assert fix.used_v == 0
    assert fix.pose.distance_to(estimate) == pytest.approx(0.0, abs=1e-9)


def test_a_front_echo_short_of_the_end_wall_whose_beam_meets_the_side_wall_is_a_jamb() -> None:
    # Following the bottom wall of a 20 × 2 m corridor (turned 0.3 rad), 0.5 m from it and
    # 14 m from the end wall ahead: a 30° beam meets the wall followed 1.9 m ahead.
    space = Space(0, 3.0, -1.0, 0.3, 20.0, 2.0)
    fov = math.radians(30)

    def verdicts(u: float, front: float | None, rear: float | None) -> list[bool]:
        estimate = space.pose @ Pose2(u, -0.5, 0.0)
        beams = [(space.theta, front), (space.theta + math.pi, rear)]
        return jamb_echoes(space, estimate, beams, fov)

    assert verdicts(-4.0, 14.0, 6.0) == [False, False]  # both where the rectangle says
    assert verdicts(-4.0, 14.0 - 0.37, None) == [True, False]  # a jamb 0.37 m short
    # Short by less than JAMB_SHORT: odometry's drift since the last fix, to be corrected.
    assert verdicts(-4.0, 14.0 - (JAMB_SHORT - 0.05), None) == [False, False]
    # Both readings add up to the corridor's length: the estimate is off, not the reading.
    assert verdicts(-4.0, 14.0 - 0.37, 6.0 + 0.37) == [False, False]
    # A rear reading that does not add up (through a door behind) pairs with nothing.
    assert verdicts(-4.0, 14.0 - 0.37, 6.0 + 1.5) == [True, False]
    # 1.5 m from the end wall the beam meets it before the side wall: what is short is in
    # front (an obstacle, left to the position fix's own test), not a jamb beside.
    assert verdicts(8.5, 1.5 - 0.37, None) == [False, False]
    # Nearer than where the beam's edge first meets the side wall (0.5 / tan 15° = 1.87 m),
    # the echo cannot come from beside either.
    assert verdicts(-4.0, 1.5, None) == [False, False]
    # Readings with no echo, however written, are never suspect.
    for silent in (None, math.inf, math.nan):
        assert verdicts(-4.0, silent, 6.0) == [False, False]
    # Along the other axis, the coordinates swapped. Driving up the corridor's end wall,
    # 0.4 m from it and 1.6 m below the top wall, the beam meets the end wall 1.49 m ahead:
    # an echo at 1.3 m is nearer, so it is not a jamb's.
    estimate = space.pose @ Pose2(9.6, -0.6, 0.0)
    up, down = space.theta + math.pi / 2, space.theta - math.pi / 2
    assert jamb_echoes(space, estimate, [(up, 1.6 - 0.3), (down, None)], fov) == [False, False]
    wide = Space(1, 0.0, 0.0, 0.0, 2.0, 20.0)  # the corridor stood on end: a jamb again
    estimate = wide.pose @ Pose2(0.5, -4.0, 0.0)
    beams = [(math.pi / 2, 14.0 - 0.37), (-math.pi / 2, 6.0)]
    assert jamb_echoes(wide, estimate, beams, fov) == [True, False]
    # Beams off the axes are never suspect.
    estimate = space.pose @ Pose2(-4.0, -0.5, 0.0)
    assert jamb_echoes(space, estimate, [(space.theta + 0.8, 3.0), (space.theta, None)], fov) == [
        False,
        False,
    ]


def test_anchoring_puts_the_passage_in_one_place() -> None:
    parent = Space(0, 0.0, 0.0, 0.0, 8.0, 2.0)
    door = place_passage(parent, 0, "top", 1.5, 0.9, True)
    assert (door.x, door.y) == pytest.approx((1.5, 1.0))
    # The child, placed by drifted odometry 0.3 m right and 0.2 m up of where it belongs.
    child = Space(1, 1.8, 3.8 + 0.2, 0.0, 4.0, 5.0)
    # Truly the door is at the middle of the child's bottom wall; the child sees it there.
    seen = child.wall_point("bottom", 0.0)
    delta = anchor_delta(door, seen, child, "bottom", wall_gap=0.1)
    fixed = child.moved(delta)
    assert fixed.wall_point("bottom", 0.0) == pytest.approx([1.5, 1.1])
    assert (fixed.x, fixed.y) == pytest.approx((1.5, 3.6))


def test_a_space_mostly_inside_spaces_mapped_before_is_one_of_them() -> None:
    corridor = Space(0, 0.0, 0.0, 0.0, 12.0, 2.0)
    office = Space(1, 0.0, 3.1, 0.0, 4.0, 4.0)
    # A third fit, the office seen again 0.6 m off: 3.4 × 4 of its 16 m² lie in the
    # office, none in the corridor.
    seen_again = Space(2, 0.6, 3.1, 0.0, 4.0, 4.0)
    beside = Space(3, 8.0, 3.1, 0.0, 3.9, 4.0)  # the next office: touches nothing mapped
    door = Passage(0, 0, 1, "top", 0.0, 0.9, 0.0, 1.0)
    again = Passage(1, 0, 2, "top", 0.6, 0.9, 0.6, 1.0)  # its entry: the office's door again
    onward = Passage(2, 2, None, "right", 0.0, 0.9, 2.6, 3.1)  # a door seen in its wall
    hybrid = HybridMap((corridor, office, seen_again, beside), (door, again, onward))
    assert hybrid.covering(2, 0.3) == 1
    assert hybrid.covering(2, 0.9) is None  # 85 % covered
    assert hybrid.covering(3, 0.3) is None and hybrid.covering(1, 0.3) is None
    merged, gone = hybrid.merged(2, into=1)
    assert [s.id for s in merged.spaces] == [0, 1, 3]
    # The corridor's door into it now leads into the office; the door seen in its right
    # wall stands where it was, on the office's right wall, 0.6 m out.
    assert gone == ()
    assert merged.passage(1).dest == 1
    moved = merged.passage(2)
    assert moved.origin == 1 and moved.wall == "right" and (moved.x, moved.y) == (2.6, 3.1)
    assert moved.offset == pytest.approx(0.0)


def test_a_passage_between_a_space_and_the_one_it_is_taken_for_goes() -> None:
    office = Space(0, 0.0, 0.0, 0.0, 4.0, 4.0)
    again = Space(1, 0.2, 0.1, 0.0, 4.0, 4.0)
    inner = Passage(0, 0, 1, "top", 0.0, 0.9, 0.0, 2.0)
    merged, gone = HybridMap((office, again), (inner,)).merged(1, into=0)
    assert gone == (0,) and merged.passages == () and len(merged.spaces) == 1


def _three_offices(turn: float, drift: float) -> tuple[HybridMap, dict[int, float]]:
    """A 12 × 2 m corridor and three 3.9 m offices above it, 0.1 m apart, each entered by a
    door in the corridor's top wall; the middle office anchored ``drift`` m to the right.
    Everything turned by ``turn`` about the corridor's centre. Returns the map and each
    office's true u coordinate."""
    frame = Pose2(0.0, 0.0, turn)
    corridor = Space(0, 0.0, 0.0, turn, 12.0, 2.0)
    spaces, passages, truth = [corridor], [], {}
    for k, u in enumerate((-4.0, 0.0, 4.0), start=1):
        placed = u + (drift if k == 2 else 0.0)
        centre = frame.apply(np.array([placed, 1.0 + 0.1 + 2.0]))
        spaces.append(Space(k, float(centre[0]), float(centre[1]), turn, 3.9, 4.0))
        door = place_passage(corridor, k - 1, "top", placed, 0.9, True)
        passages.append(Passage(k - 1, 0, k, "top", placed, 0.9, door.x, door.y))
        truth[k] = u
    return HybridMap(tuple(spaces), tuple(passages)), truth


@pytest.mark.parametrize("turn", [0.0, 0.4, math.pi / 2 + 0.1])
def test_relaxing_the_map_pulls_a_room_anchored_off_back_between_its_neighbours(
    turn: float,
) -> None:
    hybrid, truth = _three_offices(turn, drift=0.3)
    shifts = relax(hybrid, wall_gap=0.1)
    assert set(shifts) == {1, 2, 3}  # the corridor, the map's origin, stays
    u = np.array([math.cos(turn), math.sin(turn)])
    v = np.array([-u[1], u[0]])
    # Its two neighbours say the middle office is 0.3 m too far right; every door says its
    # office is where it is, to 0.1 m along the wall. The middle office moves most of the
    # way, its neighbours a little toward it: the shared walls come out 0.1 m thick again.
    middle = float(shifts[2] @ u)
    assert -0.25 < middle < -0.15
    for k in (1, 3):
        assert 0.0 < float(shifts[k] @ u) < 0.1
    moved = {k: hybrid.space(k).moved(shifts[k]) for k in (1, 2, 3)}
    along = {k: float(np.array([s.x, s.y]) @ u) for k, s in moved.items()}
    for a, b in ((1, 2), (2, 3)):
        assert along[b] - along[a] - 3.9 == pytest.approx(0.1, abs=0.03)  # 0.4 and -0.2 before
    # The worst office goes from 0.3 m off to under half of it, and the spread over the
    # three from 0.17 m RMS to 0.10.
    errors = np.array([along[k] - truth[k] for k in (1, 2, 3)])
    assert float(np.abs(errors).max()) < 0.15
    assert float(np.sqrt(np.mean(errors**2))) < 0.11
    # Across the corridor's wall nothing moves: the anchors put every office there.
    for delta in shifts.values():
        assert abs(float(delta @ v)) < 1e-9


def test_a_map_that_agrees_with_itself_does_not_move() -> None:
    hybrid, _ = _three_offices(0.3, drift=0.0)
    assert all(float(np.hypot(*d)) < 1e-9 for d in relax(hybrid, wall_gap=0.1).values())
    # Walls farther apart than a wall's thickness (0.1 m, +0.5 m at most) are not shared.
    assert all(float(np.hypot(*d)) < 1e-9 for d in relax(hybrid, wall_gap=-0.6).values())
    assert relax(HybridMap((hybrid.space(0),), ()), wall_gap=0.1) == {}


def _offices_along(stretch: float) -> HybridMap:
    """A corridor and three 3.9 m offices above it, 0.1 m apart, each entered by a door at
    its middle; the corridor's length and the doors' places along it read ``stretch`` times
    their true values (wheels that read long), the offices measured by sonar."""
    corridor = Space(0, 0.0, 0.0, 0.0, 12.0 * stretch, 2.0)
    spaces, passages = [corridor], []
    for k, u in enumerate((-4.0, 0.0, 4.0), start=1):
        spaces.append(Space(k, u * stretch, 3.1, 0.0, 3.9, 4.0))
        door = place_passage(corridor, k - 1, "top", u * stretch, 0.9, True)
        passages.append(Passage(k - 1, 0, k, "top", u * stretch, 0.9, door.x, door.y))
    return HybridMap(tuple(spaces), tuple(passages))


def _rescaled(hybrid: HybridMap, k: float) -> tuple[HybridMap, dict[int, np.ndarray]]:
    """The corridor's length and its doors' places scaled by ``k`` about its centre, and how
    far each door moved."""
    root = hybrid.space(0)
    scaled = hybrid.with_space(replace(root, width=root.width * k))
    moves = {}
    for p in hybrid.passages:
        moves[p.id] = np.array([p.x * (k - 1.0), 0.0])
        scaled = scaled.with_passage(replace(p, x=p.x * k, offset=p.offset * k))
    return scaled, moves


def test_a_first_space_read_long_is_put_right_where_the_rooms_along_it_agree() -> None:
    # Explored before the odometry's scale was learned, the corridor came out 2 % long, and
    # the doors along it too: the offices behind them, each measured by sonar, leave 0.18 m
    # between each other instead of a wall's 0.1 m.
    long = _offices_along(1.02)
    shifts, cost = relax_cost(long, wall_gap=0.1)
    # Scaled by the learned scale (0.98 / 1.00), the doors move and each office with its
    # door: the map agrees with itself, and every office is back where it truly is.
    scaled, moves = _rescaled(long, 1 / 1.02)
    fixed, fixed_cost = relax_cost(scaled, wall_gap=0.1, root_moves=moves)
    assert fixed_cost < 0.01 * cost
    for k, u in ((1, -4.0), (2, 0.0), (3, 4.0)):
        at = scaled.space(k).moved(fixed[k])
        assert at.x == pytest.approx(u, abs=0.01)
    assert scaled.space(0).width == pytest.approx(12.0)
    # Without the moves, the rescaled corridor's doors and the offices disagree instead.
    assert relax_cost(scaled, wall_gap=0.1)[1] > fixed_cost
    # A corridor whose length the sonar measured (it came out right) is not rescaled by a
    # scale the odometry learned later: the map as explored agrees with itself better.
    right = _offices_along(1.0)
    wrong, wrong_moves = _rescaled(right, 1 / 1.02)
    assert relax_cost(right, wall_gap=0.1)[1] < relax_cost(wrong, 0.1, wrong_moves)[1]
    assert set(shifts) == {1, 2, 3}


def test_the_wall_facing_a_door_is_the_one_turned_toward_it() -> None:
    # A child entered through the top wall of its parent faces it with its bottom wall,
    # whatever its corner nearest the door; turned a little, and seen a quarter turn on.
    parent = Space(0, 0.0, 0.0, 0.0, 8.0, 2.0)
    child = Space(1, 3.0, 3.5, math.radians(2.0), 4.0, 5.0)
    assert child.facing(-parent.normal("top")) == "bottom"
    assert child.facing(-parent.normal("right")) == "left"
    turned = child.in_frame(Pose2(0.0, 0.0, math.pi / 2))
    assert turned.facing((1.0, 0.0)) == "right"
    assert turned.facing((0.0, -1.0)) == "bottom"


def test_routes_go_through_explored_passages() -> None:
    m = HybridMap()
    for i in range(4):
        m = m.with_space(Space(i, 10.0 * i, 0.0, 0.0, 4.0, 4.0))
    links = [(0, 1), (1, 2), (0, 3)]
    for k, (a, b) in enumerate(links):
        m = m.with_passage(Passage(k, a, b, "right", 0.0, 0.9, 10.0 * a + 2, 0.0))
    m = m.with_passage(Passage(3, 2, None, "top", 0.0, 0.9, 20.0, 2.0))
    route = m.route(3, 2)
    assert route is not None
    assert [there for there, _ in route] == [0, 1, 2]
    assert m.route(2, 2) == []
    assert m.passage_near((20.1, 2.0), 0.5) == m.passage(3)
    assert m.passage_near((25.0, 2.0), 0.5) is None
    assert m.space_at((10.5, 0.5)) == m.space(1)
    with pytest.raises(ValueError, match="no space 9"):
        m.space(9)


def test_the_space_at_a_point_is_the_first_whose_shrunk_rectangle_holds_it() -> None:
    # Turned rectangles, one overlapping another: the answer is the first space (by id)
    # whose rectangle, shrunk by the margin, holds the point, as each space's own test says.
    m = HybridMap()
    m = m.with_space(Space(0, 0.0, 0.0, 0.3, 4.0, 2.0))
    m = m.with_space(Space(1, 1.5, 0.5, -0.2, 3.0, 3.0))
    m = m.with_space(Space(2, 10.0, -4.0, 0.7, 1.0, 6.0))
    assert HybridMap().space_at((0.0, 0.0)) is None
    rng = np.random.default_rng(3)
    points = np.column_stack(
        [rng.uniform(-3, 12, 400), rng.uniform(-8, 3, 400), rng.uniform(-0.5, 0.8, 400)]
    )
    for x, y, margin in points.tolist():
        first = next((s for s in m.spaces if s.contains((x, y), margin)), None)
        assert m.space_at((x, y), margin) == first
    assert m.space_at((1.0, 0.2)) == m.space(0)  # in both: the first
    assert m.space_at((2.7, 0.6)) == m.space(1)  # outside space 0's turned rectangle
    assert m.space_at((2.7, 0.6), margin=0.5) is None


def test_a_map_seen_through_a_quarter_turn_keeps_its_walls() -> None:
    space = Space(0, 2.0, 1.0, 0.1, 6.0, 4.0, supported=(True, False, True, True))
    door = place_passage(space, 0, "right", 0.5, 0.9, True)
    m = HybridMap((space,), (door,))
    turned = m.in_frame(Pose2(1.0, -2.0, math.pi / 2 + 0.2))
    s, p = turned.spaces[0], turned.passages[0]
    assert -math.pi / 4 < s.theta <= math.pi / 4
    assert (s.width, s.height) == (4.0, 6.0)  # relabelled: the old width runs along v now
    assert s.supported == (True, True, False, True)  # the old top (unseen) is now the left
    assert (p.wall, p.offset) == ("top", pytest.approx(-0.5))
    assert np.allclose(s.wall_point(p.wall, p.offset), p.xy)


def _behind(line: float, stretches: list[tuple[float, float]], per_m: int = 40) -> tuple:
    # Echoes beyond a 5 m side: a wall ``line`` m behind it, seen along ``stretches``.
    rng = np.random.default_rng(0)
    along = np.concatenate([np.linspace(a, b, round((b - a) * per_m)) for a, b in stretches])
    out = line + rng.normal(0.0, 0.02, len(along))
    return out, along


def test_a_wall_seen_past_the_ends_of_furniture_is_found_behind_the_side() -> None:
    # The cluttered store's cupboard: the wall 0.75 m behind its face, seen along the metre
    # free at each end of it.
    out, along = _behind(0.75, [(-2.5, -1.5), (1.5, 2.5)])
    line = _line_behind(out, along, 5.0, votes=220)
    assert line is not None and abs(line - 0.75) < 0.03, line
    # Seen along one end only, it is still a wall's stretch.
    out, along = _behind(0.75, [(-2.5, -1.6)])
    assert _line_behind(out, along, 5.0, votes=220) is not None


def test_no_wall_behind_a_side_from_a_corner_arc_a_stray_wall_or_a_room_past_a_door() -> None:
    # A concave corner's echoes, put on the beam axes near it: many within a few centimetres
    # along the side (empty_room seed 2 had 42 in one of its quarter metres, 0.63 m behind).
    out, along = _behind(0.63, [(-2.45, -2.37)], per_m=500)
    assert len(out) >= 40
    assert _line_behind(out, along, 5.0, votes=100) is None
    # A wall's echoes strayed by a pose error, nearer than half a metre behind it.
    out, along = _behind(0.4, [(-2.5, 2.5)])
    assert _line_behind(out, along, 5.0, votes=200) is None
    # A room past a door, its far wall more than a metre behind the side.
    out, along = _behind(2.5, [(-0.5, 0.5)])
    assert _line_behind(out, along, 5.0, votes=200) is None
    # Too few echoes for the side's votes.
    out, along = _behind(0.75, [(-2.5, -2.2)])
    assert _line_behind(out, along, 5.0, votes=220) is None


def test_a_side_pushed_out_grows_the_rectangle_on_that_side_only() -> None:
    space = Space(id=1, x=1.0, y=2.0, theta=0.3, width=5.0, height=5.25, wall_votes=(10, 9, 8, 7))
    pushed = space.pushed("top", 0.75, votes=60)
    assert pushed.height == pytest.approx(6.0) and pushed.width == space.width
    assert pushed.wall_votes == (10, 60, 8, 7)
    # The bottom wall stays where it was; the top one moves 0.75 m along its normal.
    bottom = space.wall_point("bottom", 0.0)
    assert np.allclose(pushed.wall_point("bottom", 0.0), bottom)
    top = space.wall_point("top", 0.0) + 0.75 * space.normal("top")
    assert np.allclose(pushed.wall_point("top", 0.0), top)


def test_the_entry_is_carried_from_the_first_rectangle_by_the_walls_at_its_ends() -> None:
    # office_corridor's fire door: a corridor's 2 m end wall, its sides seen from the start.
    # The first sweep saw 4 m of the corridor, the final fit all 10 m, moved by drift.
    first = Space(id=4, x=1.8, y=0.05, theta=0.0, width=4.0, height=2.0)
    door = np.array([-0.2, 0.25])  # on the first rectangle's left wall, 0.2 m above its middle
    final = Space(id=4, x=5.3, y=-0.1, theta=0.0, width=10.0, height=2.0)
    assert _carried_offset(first, final, "left", door) == pytest.approx(0.2)
    # A final wall 0.2 m longer: the same distance from each end, averaged …
    longer = replace(final, height=2.2)
    assert _carried_offset(first, longer, "left", door) == pytest.approx(0.2)
    # … or from the one end both rectangles saw.
    seen_bottom = replace(longer, supported=(True, False, True, True))
    assert _carried_offset(first, seen_bottom, "left", door) == pytest.approx(0.1)
    seen_top = replace(longer, supported=(True, True, True, False))
    assert _carried_offset(first, seen_top, "left", door) == pytest.approx(0.3)


def test_no_entry_is_carried_from_a_first_rectangle_that_saw_part_of_the_wall() -> None:
    # A corridor entered by a door in its side: the first sweep saw 4 m of a 12 m wall.
    first = Space(id=1, x=0.0, y=0.0, theta=0.0, width=4.0, height=2.0)
    final = Space(id=1, x=4.0, y=0.0, theta=0.0, width=12.0, height=2.0)
    assert _carried_offset(first, final, "bottom", np.array([0.5, -1.0])) is None
    # Neither end wall seen by both.
    blind = replace(first, supported=(False, True, False, True))
    same = replace(final, width=4.0)
    assert _carried_offset(blind, same, "bottom", np.array([0.5, -1.0])) is None
    assert _carried_offset(first, same, "bottom", np.array([0.5, -1.0])) == pytest.approx(0.5)
