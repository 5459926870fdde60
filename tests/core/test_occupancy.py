"""Occupancy-map worlds: synthetic maps checked by hand, the twelve ipa floors, bad input."""

from __future__ import annotations

import json
import math
import os
import time
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
import pytest
from PIL import Image

from core.explorer import ExploreOptions, Explorer
from core.geometry import Pose2, wrap_angle
from core.metrics import Truth, polygon_area, polygon_centroid
from core.occupancy import (
    FREE,
    OCCUPIED,
    UNKNOWN,
    GroundTruth,
    OccupancyMap,
    OccupancyWorld,
    benchmark_truth,
    boundary_loops,
    compare_with_reference,
    label_components,
    load_occupancy,
    segment_ground_truth,
    start_pose,
    truth_from_segmentation,
    world_from_occupancy,
)
from core.scenario import Scenario
from core.world import World

DATA = Path(__file__).resolve().parents[2].parent / "shared" / "data"
IPA = DATA / "ipa"
FLOORS = (
    "Freiburg52_scan",
    "Freiburg79_scan",
    "lab_a_scan",
    "lab_b_scan",
    "lab_c_scan",
    "lab_d_scan",
    "lab_intel",
    "office_a",
    "office_b",
    "office_d",
    "office_f",
    "office_h",
)
#: Doors of ``ground-truth/<floor>.json`` matched within 0.2 m, as measured (see the module
#: docstring of core.occupancy for why the others differ).
DOORS_MATCHED = {
    "Freiburg52_scan": 11,
    "Freiburg79_scan": 15,
    "lab_a_scan": 45,
    "lab_b_scan": 21,
    "lab_c_scan": 17,
    "lab_d_scan": 21,
    "lab_intel": 24,
    "office_a": 34,
    "office_b": 37,
    "office_d": 29,
    "office_f": 28,
    "office_h": 20,
}

RES = 0.1
ORIGIN = (1.0, 2.0)
FREE_PX, WALL_PX, UNKNOWN_PX = 254, 0, 205


# --------------------------------------------------------------------------------------------
# Synthetic maps


def _write_map(
    folder: Path,
    grid: npt.NDArray[np.uint8],
    *,
    truth: npt.NDArray[np.uint8] | None = None,
    origin: tuple[float, float, float] = (*ORIGIN, 0.0),
    name: str = "m",
    extra: str = "",
) -> Path:
    """Write ``grid`` (row 0 at the bottom) as a PGM and its YAML; returns the YAML path."""
    Image.fromarray(np.ascontiguousarray(grid[::-1]), "L").save(folder / f"{name}.pgm")
    lines = [
        f"image: {name}.pgm",
        f"resolution: {RES}",
        f"origin: [{origin[0]}, {origin[1]}, {origin[2]}]",
        "negate: 0",
        "occupied_thresh: 0.65",
        "free_thresh: 0.196",
    ]
    if truth is not None:
        Image.fromarray(np.ascontiguousarray(truth[::-1]), "L").save(folder / f"{name}_gt.png")
        lines.append(f"ground_truth: {name}_gt.png")
    path = folder / f"{name}.yaml"
    path.write_text("\n".join(lines) + "\n" + extra, encoding="utf-8")
    return path


def _two_rooms() -> tuple[npt.NDArray[np.uint8], npt.NDArray[np.uint8]]:
    """Two rooms in a 50 × 30-cell map, a 0.2 m wall between them with a 0.8 m door.

    Cells (x = column, y = row from the bottom): room A x ∈ [2, 22), room B x ∈ [24, 48), both
    y ∈ [2, 28); the door x ∈ [22, 24), y ∈ [12, 20). Walls are occupied, the two outermost
    rings of cells unknown. The segmentation closes the door with a line over its cells.
    """
    grid = np.full((30, 50), WALL_PX, dtype=np.uint8)
    grid[:1, :] = grid[-1:, :] = UNKNOWN_PX
    grid[:, :1] = grid[:, -1:] = UNKNOWN_PX
    grid[2:28, 2:22] = FREE_PX
    grid[2:28, 24:48] = FREE_PX
    grid[12:20, 22:24] = FREE_PX
    truth = grid.copy()
    truth[truth == FREE_PX] = 255
    truth[12:20, 22:24] = 0
    return grid, truth


def _cells(x: float, y: float) -> tuple[float, float]:
    """Cell coordinates to world metres (origin ``ORIGIN``, yaw 0)."""
    return ORIGIN[0] + x * RES, ORIGIN[1] + y * RES


@pytest.fixture
def two_rooms(tmp_path: Path) -> OccupancyMap:
    grid, truth = _two_rooms()
    return load_occupancy(_write_map(tmp_path, grid, truth=truth))


def test_load_two_rooms(two_rooms: OccupancyMap) -> None:
    occ = two_rooms
    assert occ.shape == (30, 50)
    assert occ.resolution == RES
    assert occ.origin == Pose2(*ORIGIN, 0.0)
    assert occ.data[0, 0] == UNKNOWN and occ.data[5, 1] == OCCUPIED
    assert occ.free.sum() == 20 * 26 + 24 * 26 + 2 * 8
    # Row 0 is the bottom of the image: the door's cells, not the top row, are free at y 12.
    assert occ.free[12, 22] and not occ.free[11, 22] and occ.free[27, 2] and not occ.free[28, 2]
    assert occ.ground_truth is not None and occ.ground_truth.name == "m_gt.png"
    np.testing.assert_allclose(occ.to_world([[2, 2]]), [_cells(2, 2)])
    np.testing.assert_allclose(occ.to_cells(occ.to_world([[3.5, 7.25]])), [[3.5, 7.25]])


def test_two_rooms_walls_and_corners(two_rooms: OccupancyMap) -> None:
    world = world_from_occupancy(two_rooms, simplify=0.0)
    assert isinstance(world, OccupancyWorld)
    outline = [(2, 2), (22, 2), (22, 12), (24, 12), (24, 2), (48, 2), (48, 28), (24, 28)]
    outline += [(24, 20), (22, 20), (22, 28), (2, 28)]
    want = {tuple(np.round(_cells(*v), 9)) for v in outline}
    ends = {tuple(p) for p in np.round(world.segments.reshape(-1, 2), 9).tolist()}
    assert len(world.segments) == 12 and ends == want
    lengths = np.hypot(*(world.segments[:, 1] - world.segments[:, 0]).T)
    assert lengths.sum() == pytest.approx(2 * (2.0 + 2.6) + 2 * (2.4 + 2.6) - 2 * 0.8 + 2 * 0.2)
    concave = {tuple(p) for p in np.round(world.concave, 9).tolist()}
    corners = [(2, 2), (22, 2), (24, 2), (48, 2), (48, 28), (24, 28), (22, 28), (2, 28)]
    assert concave == {tuple(np.round(_cells(*v), 9)) for v in corners}
    jambs = [(22, 12), (24, 12), (24, 20), (22, 20)]
    convex = {tuple(p) for p in np.round(world.convex, 9).tolist()}
    assert convex == {tuple(np.round(_cells(*v), 9)) for v in jambs}
    # Each corner opens into its room, a quarter circle wide.
    keys = map(tuple, np.round(world.concave, 9).tolist())
    bisector = dict(zip(keys, world.concave_bisector, strict=True))
    assert bisector[tuple(np.round(_cells(2, 2), 9))] == pytest.approx(math.pi / 4)
    assert bisector[tuple(np.round(_cells(22, 2), 9))] == pytest.approx(3 * math.pi / 4)
    assert bisector[tuple(np.round(_cells(48, 28), 9))] == pytest.approx(-3 * math.pi / 4)
    assert world.concave_half_angle is not None
    np.testing.assert_allclose(world.concave_half_angle, math.pi / 4)
    # Simplifying a rectilinear outline with steps wider than the tolerance changes nothing.
    same = world_from_occupancy(two_rooms)
    assert {tuple(p) for p in np.round(same.segments.reshape(-1, 2), 9).tolist()} == want


def test_two_rooms_ranges(two_rooms: OccupancyMap) -> None:
    world = world_from_occupancy(two_rooms)
    centre_a = _cells(12, 15)  # level with the door
    origins = np.repeat([centre_a], 4, axis=0)
    angles = np.array([0.0, math.pi / 2, math.pi, -math.pi / 2])
    # East runs through the door to room B's far wall; the others hit room A's walls.
    np.testing.assert_allclose(world.raycast(origins, angles), [3.6, 1.3, 1.0, 1.3], atol=1e-9)
    beside = _cells(12, 7)  # below the door: room A's right wall
    assert world.raycast([beside], [0.0])[0] == pytest.approx(1.0)
    diagonal = math.atan2(13, 10)  # to room A's top-right corner
    assert world.raycast([_cells(12, 15)], [diagonal])[0] == pytest.approx(math.hypot(1.0, 1.3))


def test_two_rooms_collisions(two_rooms: OccupancyMap) -> None:
    world = world_from_occupancy(two_rooms)
    assert not world.collides(_cells(12, 15), 0.25)
    assert world.collides(_cells(2.5, 15), 0.25)  # 0.05 m from room A's left wall
    assert world.collides(_cells(23, 5), 0.01)  # inside the wall between the rooms
    assert not world.collides(_cells(23, 16), 0.3)  # the 0.8 m door
    assert world.collides(_cells(23, 16), 0.45)
    assert world.collides((-5.0, -5.0), 0.0)  # off the map
    assert world.collides(_cells(0.5, 0.5), 0.0)  # unknown
    with pytest.raises(ValueError, match="radius"):
        world.collides_many([[2.0, 3.0]], -1.0)
    with pytest.raises(ValueError, match="points"):
        world.collides_many([[2.0, 3.0, 4.0]], 0.1)


def test_grid_collision_agrees_with_free_boxes(two_rooms: OccupancyMap) -> None:
    world = world_from_occupancy(two_rooms)
    plain = World(segments=world.segments, free_boxes=world.free_boxes)
    box_area = float((world.free_boxes[:, 3] * world.free_boxes[:, 4]).sum())
    assert box_area == pytest.approx(two_rooms.free.sum() * RES**2)
    pts = np.random.default_rng(3).uniform((0.5, 1.5), (7.0, 5.5), (4000, 2))
    for radius in (0.0, 0.1, 0.3, 1.5):
        np.testing.assert_array_equal(
            world.collides_many(pts, radius), plain.collides_many(pts, radius)
        )


def test_rotated_origin(tmp_path: Path) -> None:
    grid, _ = _two_rooms()
    yaw = math.pi / 2
    occ = load_occupancy(_write_map(tmp_path, grid, origin=(1.0, 2.0, yaw)))
    world = world_from_occupancy(occ)
    # Cell (2, 2) is 0.2 m along the map's x (the world's y) and 0.2 m along its y (−x).
    assert tuple(occ.to_world([[2, 2]])[0]) == pytest.approx((1.0 - 0.2, 2.0 + 0.2))
    np.testing.assert_allclose(world.free_boxes[:, 2], yaw)
    plain = World(segments=world.segments, free_boxes=world.free_boxes)
    pts = np.random.default_rng(4).uniform((-2.0, 1.5), (1.5, 7.5), (3000, 2))
    np.testing.assert_array_equal(world.collides_many(pts, 0.2), plain.collides_many(pts, 0.2))
    start = start_pose(occ, 0.25)
    assert start.theta == pytest.approx(yaw)
    assert not world.collides(start, 0.25)


def test_two_rooms_truth(two_rooms: OccupancyMap) -> None:
    derived = segment_ground_truth(two_rooms)
    truth = derived.truth
    assert isinstance(derived, GroundTruth)
    assert truth.room_ids == ("1", "2")  # raster order from the image's top row: A, then B
    a, b = truth.room_polygons
    assert sorted(map(tuple, np.round(a, 9).tolist())) == sorted(
        tuple(np.round(_cells(x, y), 9)) for x, y in [(2, 2), (22, 2), (22, 28), (2, 28)]
    )
    assert polygon_area(b) == pytest.approx(2.4 * 2.6)
    assert truth.is_rectangle(0) and truth.is_rectangle(1)
    assert truth.door_rooms == (("1", "2"),)
    np.testing.assert_allclose(truth.door_points, [_cells(23, 16)])
    np.testing.assert_allclose(truth.door_widths, [0.8])
    assert derived.door_along == ("y",)
    np.testing.assert_allclose(derived.room_pixel_areas, [2.0 * 2.6, 2.4 * 2.6])
    np.testing.assert_allclose(derived.room_pixel_fill, [1.0, 1.0])
    assert truth_from_segmentation(two_rooms).room_ids == truth.room_ids
    # From the YAML path too, with the door's centre at its box's centre (the same here).
    assert two_rooms.ground_truth is not None
    other = truth_from_segmentation(two_rooms.ground_truth.parent / "m.yaml", door_centre="box")
    np.testing.assert_allclose(other.door_points, truth.door_points)


def test_ring_corridor_outline(tmp_path: Path) -> None:
    """A corridor around a central room: its polygon keeps the room out, area exact."""
    grid = np.full((40, 40), WALL_PX, dtype=np.uint8)
    grid[2:38, 2:38] = FREE_PX  # the corridor's outside
    grid[10:30, 10:30] = WALL_PX  # the central block
    grid[12:28, 12:28] = FREE_PX  # the central room
    grid[19:23, 10:12] = FREE_PX  # its door, 0.4 m
    grid[30:33, 30:33] = WALL_PX  # a pillar in the corridor
    truth = grid.copy()
    truth[truth == FREE_PX] = 255
    truth[19:23, 10:12] = 0
    occ = load_occupancy(_write_map(tmp_path, grid, truth=truth, origin=(0.0, 0.0, 0.0)))
    derived = segment_ground_truth(occ)
    truth_ = derived.truth
    assert truth_.n_rooms == 2 and truth_.n_doors == 1
    corridor = truth_.room_ids.index("1")
    room = 1 - corridor
    pixels = 36 * 36 - 20 * 20 - 9
    assert not truth_.is_rectangle(corridor) and truth_.is_rectangle(room)
    assert polygon_area(truth_.room_polygons[corridor]) == pytest.approx(pixels * RES**2)
    assert derived.room_pixel_areas[corridor] == pytest.approx(pixels * RES**2)
    labels = derived.labels == int(truth_.room_ids[corridor])
    rows, cols = np.nonzero(labels)
    centroid = np.array([(cols + 0.5).mean(), (rows + 0.5).mean()]) * RES
    np.testing.assert_allclose(polygon_centroid(truth_.room_polygons[corridor]), centroid)
    assert polygon_area(truth_.room_polygons[room]) == pytest.approx(1.6 * 1.6)
    assert truth_.door_widths[0] == pytest.approx(0.4)
    # The benchmark rule keeps the room and ignores the corridor (fill far below 0.9); the
    # room is 2.56 m², under the default 4 m².
    assert benchmark_truth(truth_).n_rooms == 0
    kept = benchmark_truth(truth_, min_area=2.0)
    assert kept.room_ids == (truth_.room_ids[room],)
    assert len(kept.ignored_polygons) == 1 and kept.n_doors == 0
    assert len(kept.ignored_door_points) == 1


def test_boundary_loops_orientation() -> None:
    mask = np.zeros((6, 6), dtype=bool)
    mask[1:5, 1:5] = True
    mask[2:4, 2:4] = False  # a hole
    mask[5, 5] = True  # touches the square at a corner only: its own loop
    loops = boundary_loops(mask)
    areas = sorted(polygon_area(q, signed=True) for q in loops)
    assert areas == [-4.0, 1.0, 16.0]
    labels, n = label_components(mask)
    assert n == 2 and labels[1, 1] == 1 and labels[5, 5] == 2
    assert label_components(mask, eight=True)[1] == 1


def test_pixel_modes(tmp_path: Path) -> None:
    row = np.array([[0, 100, 200, 205, 230, 254, 255]], dtype=np.uint8)
    base: dict[str, list[int]] = {}
    for mode in ("trinary", "scale", "raw"):
        path = _write_map(tmp_path, row, name=f"p_{mode}", extra=f"mode: {mode}\n")
        base[mode] = load_occupancy(path).data[0].tolist()
    assert base["trinary"] == [OCCUPIED, UNKNOWN, UNKNOWN, UNKNOWN, FREE, FREE, FREE]
    # p = (255 − x) / 255: 100 → 0.608, 200 → 0.216 and 205 → 0.196 lie between the
    # thresholds, 1 + 98 (p − 0.196) / (0.65 − 0.196) → 90, 5 and 1.
    assert base["scale"] == [OCCUPIED, 90, 5, 1, FREE, FREE, FREE]
    assert base["raw"] == [0, 100, UNKNOWN, UNKNOWN, UNKNOWN, UNKNOWN, UNKNOWN]
    negated = _write_map(tmp_path, row, name="neg", extra="")
    text = negated.read_text(encoding="utf-8").replace("negate: 0", "negate: 1")
    negated.write_text(text, encoding="utf-8")
    assert (
        load_occupancy(negated).data[0].tolist()
        == [FREE, UNKNOWN, OCCUPIED, OCCUPIED] + [OCCUPIED] * 3
    )
    # Colour and alpha: channels are averaged; alpha only matters in scale mode.
    rgba = np.zeros((1, 2, 4), dtype=np.uint8)
    rgba[0, 0] = (255, 255, 255, 255)
    rgba[0, 1] = (255, 255, 255, 0)
    Image.fromarray(rgba, "RGBA").save(tmp_path / "c.png")
    yaml_text = negated.read_text(encoding="utf-8").replace("neg.pgm", "c.png")
    (tmp_path / "c.yaml").write_text(yaml_text.replace("negate: 1", "negate: 0"), "utf-8")
    assert load_occupancy(tmp_path / "c.yaml").data[0].tolist() == [FREE, FREE]
    (tmp_path / "cs.yaml").write_text(
        yaml_text.replace("negate: 1", "negate: 0") + "mode: scale\n", "utf-8"
    )
    assert load_occupancy(tmp_path / "cs.yaml").data[0].tolist() == [FREE, UNKNOWN]


def test_start_pose(two_rooms: OccupancyMap) -> None:
    world = world_from_occupancy(two_rooms)
    start = start_pose(two_rooms, 0.25)
    assert start_pose(two_rooms, 0.25) == start  # deterministic
    assert not world.collides(start, 0.25)
    # The widest spot: the middle of room B (2.4 m × 2.6 m, centre at cell (36, 15)).
    assert math.dist((start.x, start.y), _cells(36, 15)) < 0.1
    assert world.clearance(start.x, start.y) >= 1.15
    with pytest.raises(ValueError, match="clearance"):
        start_pose(two_rooms, 1.5)
    with pytest.raises(ValueError, match="radius"):
        start_pose(two_rooms, -0.1)
    # Kept to room A (2.0 m × 2.6 m, cells 2-22 × 2-28), the start is A's widest spot.
    room_a = truth_from_segmentation(two_rooms).room_polygons[0]
    in_a = start_pose(two_rooms, 0.25, within=(room_a,))
    assert math.dist((in_a.x, in_a.y), _cells(12, 15)) < 0.1
    assert world.clearance(in_a.x, in_a.y) >= 0.95
    # A room too narrow for the robot to start in: the widest spot anywhere, as without it.
    assert start_pose(two_rooms, 1.1, within=(room_a,)) == start_pose(two_rooms, 1.1)


def _tilted_room(theta_deg: float) -> tuple[npt.NDArray[np.uint8], npt.NDArray[np.uint8]]:
    """One 5 m × 3 m room turned by ``theta_deg`` in an 80 × 80-cell map, walls all round."""
    rows, cols = np.mgrid[0:80, 0:80]
    t = math.radians(theta_deg)
    u = (cols - 40) * math.cos(t) + (rows - 40) * math.sin(t)
    v = -(cols - 40) * math.sin(t) + (rows - 40) * math.cos(t)
    grid = np.full((80, 80), WALL_PX, dtype=np.uint8)
    grid[(np.abs(u) < 25) & (np.abs(v) < 15)] = FREE_PX
    truth = np.where(grid == FREE_PX, 255, 0).astype(np.uint8)
    return grid, truth


@pytest.mark.parametrize("theta_deg", [0.0, 20.0, -33.0])
def test_start_axes_are_the_true_start_rooms(tmp_path: Path, theta_deg: float) -> None:
    grid, truth = _tilted_room(theta_deg)
    scenario = Scenario.from_map(_write_map(tmp_path, grid, truth=truth))
    assert scenario.start_axes is not None
    # The room's cells make a staircase outline; its smallest rectangle keeps the room's axes.
    off = (math.degrees(scenario.start_axes) - theta_deg + 45.0) % 90.0 - 45.0
    assert abs(off) < 1.0
    grid, _ = _tilted_room(theta_deg)
    assert Scenario.from_map(_write_map(tmp_path, grid, name="bare")).start_axes is None


def test_a_map_is_laid_on_its_start_rooms_true_axes(two_rooms: OccupancyMap) -> None:
    assert two_rooms.ground_truth is not None
    scenario = Scenario.from_map(two_rooms.ground_truth.parent / "m.yaml")
    assert scenario.start_axes == pytest.approx(0.0)
    options = ExploreOptions(seed=3, max_events=20_000)
    laid, own = scenario.explorer(options), Explorer(scenario.world, scenario.start, options)
    laid.run()
    own.run()
    # The same exploration: where the map is laid changes nothing the robot does.
    assert laid.seq == own.seq and laid.map_dict()["rooms"] == own.map_dict()["rooms"]
    assert laid.map_to_world.theta % (math.pi / 2) == pytest.approx(0.0, abs=1e-9)
    # Laid on its own estimate, the map is turned by the first space's error, and that error
    # is reported only where the true axes are known.
    error = laid.first_space_error()
    assert error is not None and own.first_space_error() is None
    turned = math.degrees(abs(wrap_angle(own.map_to_world.theta - laid.map_to_world.theta)))
    assert error["theta_deg"] == pytest.approx(turned, abs=1e-9)
    assert math.dist(laid.map_to_world.xy, own.map_to_world.xy) < 0.5
    with pytest.raises(ValueError, match="start_axes"):
        Explorer(scenario.world, scenario.start, options, start_axes=math.nan)


# --------------------------------------------------------------------------------------------
# Bad input


def _yaml(tmp_path: Path, text: str) -> Path:
    grid, truth = _two_rooms()
    _write_map(tmp_path, grid, truth=truth)
    Image.fromarray(np.zeros((3, 3), dtype=np.uint8), "L").save(tmp_path / "small.png")
    (tmp_path / "junk.pgm").write_text("not an image", encoding="utf-8")
    # A header claiming 10^10 pixels over a few bytes of data.
    (tmp_path / "huge.pgm").write_bytes(b"P5\n100000 100000\n255\n" + bytes(20))
    (tmp_path / "big.pgm").write_bytes(b"P5\n8000 8000\n255\n" + bytes(20))
    path = tmp_path / "bad.yaml"
    path.write_text(text, encoding="utf-8")
    return path


GOOD = "image: m.pgm\nresolution: 0.1\norigin: [0, 0, 0]\nnegate: 0\n"
GOOD += "occupied_thresh: 0.65\nfree_thresh: 0.196\n"


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("image: [unclosed\n", "not a readable YAML"),
        ("- a\n- list\n", "YAML mapping"),
        (GOOD.replace("resolution: 0.1\n", ""), "missing key.*resolution"),
        (GOOD.replace("0.1", "fine"), "resolution must be a number"),
        (GOOD.replace("0.1", "0"), "resolution must be > 0"),
        (GOOD.replace("0.1", "-0.05"), "resolution must be > 0"),
        (GOOD.replace("0.1", "100"), r"resolution must be in \[0.005, 1.0\] m per pixel"),
        (GOOD.replace("0.1", "1e300"), "resolution must be in"),
        (GOOD.replace("0.1", "0.001"), "resolution must be in"),
        (GOOD.replace("[0, 0, 0]", "[1e300, 1e300, 0]"), "origin must lie within"),
        (GOOD.replace("[0, 0, 0]", "[0, 0, 1e300]"), "origin must lie within"),
        (GOOD.replace("[0, 0, 0]", "[0, 0]"), "origin must be"),
        (GOOD.replace("[0, 0, 0]", "[0, .nan, 0]"), "origin must be"),
        (GOOD.replace("negate: 0", "negate: 2"), "negate"),
        (GOOD.replace("0.65", "1.5"), "occupied_thresh must be in"),
        (GOOD.replace("0.196", "0.9"), "free_thresh .* must not exceed"),
        (GOOD + "mode: fancy\n", "mode must be one of"),
        (GOOD + "resolution: 0.05\n", "not a readable YAML.*the key 'resolution' is given twice"),
        (GOOD.replace("m.pgm", "missing.pgm"), "image: no such image"),
        (GOOD.replace("m.pgm", "junk.pgm"), "image: cannot read image"),
        (GOOD.replace("m.pgm", "huge.pgm"), "image: cannot read image|more than"),
        (GOOD.replace("m.pgm", "big.pgm"), "is 8000×8000 pixels, more than 50,000,000"),
        (GOOD.replace("m.pgm", "[1, 2]"), "image must be a file name"),
        (GOOD + "ground_truth: nothing.png\n", "ground_truth: no such image"),
        (GOOD + "ground_truth: small.png\n", "ground_truth: small.png is 3×3 pixels"),
    ],
)
def test_bad_yaml(tmp_path: Path, text: str, message: str) -> None:
    path = _yaml(tmp_path, text)
    with pytest.raises(ValueError, match=message) as info:
        load_occupancy(path)
    assert str(info.value).startswith(str(path))


def test_numbers_with_an_exponent_and_no_dot_are_numbers(tmp_path: Path) -> None:
    # YAML 1.1 reads 5e-2 as a string; map_server reads it as 0.05, and so must we.
    text = GOOD.replace("0.1", "5e-2").replace("[0, 0, 0]", "[-1e1, 2E0, 0]")
    loaded = load_occupancy(_yaml(tmp_path, text))
    assert loaded.resolution == 0.05
    assert (loaded.origin.x, loaded.origin.y) == (-10.0, 2.0)


def test_bad_arguments(tmp_path: Path, two_rooms: OccupancyMap) -> None:
    with pytest.raises(ValueError, match="no such map file"):
        load_occupancy(tmp_path / "absent.yaml")
    with pytest.raises(ValueError, match="OccupancyMap"):
        world_from_occupancy("office_a.yaml")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="simplify"):
        world_from_occupancy(two_rooms, simplify=-0.1)
    with pytest.raises(ValueError, match="corner_angle"):
        world_from_occupancy(two_rooms, corner_angle=4.0)
    with pytest.raises(ValueError, match="free_thresh"):
        world_from_occupancy(two_rooms, free_thresh=2.0)
    with pytest.raises(ValueError, match="no free cells"):
        world_from_occupancy(two_rooms, min_free_area=100.0)
    grid, _ = _two_rooms()
    plain = load_occupancy(_write_map(tmp_path, grid, name="plain"))
    with pytest.raises(ValueError, match="no ground_truth"):
        truth_from_segmentation(plain)
    Image.fromarray(np.zeros((4, 4), dtype=np.uint8), "L").save(tmp_path / "tiny.png")
    with pytest.raises(ValueError, match="segmentation is 4×4"):
        truth_from_segmentation(plain, segmentation=tmp_path / "tiny.png")
    with pytest.raises(ValueError, match="door_centre"):
        truth_from_segmentation(two_rooms, door_centre="middle")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="rectangle_fill"):
        truth_from_segmentation(two_rooms, rectangle_fill=1.5)
    truth = truth_from_segmentation(two_rooms)
    (tmp_path / "ref.json").write_text("{not json", encoding="utf-8")
    with pytest.raises(ValueError, match="not a readable JSON"):
        compare_with_reference(truth, tmp_path / "ref.json")
    with pytest.raises(ValueError, match=r"rooms\[0\] needs numbers"):
        compare_with_reference(truth, {"rooms": [{"x": 0}], "doors": []})
    with pytest.raises(ValueError, match="truth must be a Truth"):
        benchmark_truth("truth")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="resolution"):
        OccupancyMap(
            data=np.zeros((2, 2), dtype=np.int8),
            occupancy=np.zeros((2, 2), dtype=np.float32),
            resolution=0.0,
            origin=Pose2(),
            occupied_thresh=0.65,
            free_thresh=0.2,
        )


def test_compare_with_itself(two_rooms: OccupancyMap) -> None:
    derived = segment_ground_truth(two_rooms)
    truth = derived.truth
    boxes = derived.room_boxes
    ref: dict[str, Any] = {
        "rooms": [
            {"id": int(r), "x": b[0], "y": b[1], "w": b[2] - b[0], "h": b[3] - b[1]}
            for r, b in zip(truth.room_ids, boxes, strict=True)
        ],
        "doors": [
            {
                "rooms": [int(a), int(b)],
                "cx": p[0] - ORIGIN[0],
                "cy": p[1] - ORIGIN[1],
                "width_m": w,
            }
            for (a, b), p, w in zip(
                truth.door_rooms, truth.door_points, truth.door_widths, strict=True
            )
        ],
    }
    result = compare_with_reference(truth, ref, origin=two_rooms.origin)
    assert result["rooms_matched"] == result["reference_rooms"] == 2
    assert result["doors_matched"] == result["door_rooms_agree"] == 1
    assert result["door_offset_max"] == pytest.approx(0.0, abs=1e-9)
    assert json.loads(json.dumps(result)) == result
    moved = compare_with_reference(truth, ref)  # without the origin everything is 1–2 m off
    assert moved["rooms_matched"] == 0 and moved["doors_matched"] == 0


# --------------------------------------------------------------------------------------------
# The twelve ipa floors


@pytest.fixture(scope="module")
def ipa() -> Path:
    if not IPA.is_dir():
        if os.environ.get("CI"):
            pytest.fail(f"CI is set but the shared data folder {IPA} is missing")
        pytest.skip(f"no shared data at {IPA} (a fresh clone without ../shared/data)")
    return IPA


@pytest.fixture(scope="module")
def floors(ipa: Path) -> dict[str, tuple[OccupancyMap, OccupancyWorld, Truth]]:
    out = {}
    for floor in FLOORS:
        occ = load_occupancy(ipa / f"{floor}.yaml")
        out[floor] = (occ, world_from_occupancy(occ), truth_from_segmentation(occ))
    return out


@pytest.mark.parametrize("floor", FLOORS)
def test_ipa_floor_world(
    floor: str, floors: dict[str, tuple[OccupancyMap, OccupancyWorld, Truth]]
) -> None:
    occ, world, truth = floors[floor]
    assert occ.resolution == 0.05 and occ.ground_truth is not None
    assert 50 <= len(world.segments) <= 1000  # measured 81–567
    # Measured: 3.1–6.9 concave corners a room, 3.7–23 convex edges a door (two jambs on
    # either side of each door; the scans' clutter adds more).
    assert len(world.concave) >= 3 * truth.n_rooms
    assert len(world.convex) >= 3 * truth.n_doors
    start = start_pose(occ, 0.25)
    assert not world.collides(start, 0.25)
    assert world.clearance(start.x, start.y) >= 1.0
    angles = np.linspace(-math.pi, math.pi, 36, endpoint=False)
    ranges = world.raycast(np.repeat([[start.x, start.y]], 36, axis=0), angles)
    assert np.isfinite(ranges).all() and ranges.max() <= 30.0  # measured at most 21.7 m
    # The grid test answers as the free boxes do.
    plain = World(segments=world.segments, free_boxes=world.free_boxes)
    h, w = occ.shape
    pts = np.random.default_rng(5).uniform((0, 0), (w * 0.05, h * 0.05), (500, 2))
    np.testing.assert_array_equal(world.collides_many(pts, 0.25), plain.collides_many(pts, 0.25))


@pytest.mark.parametrize("floor", FLOORS)
def test_ipa_truth_agrees_with_reference(
    floor: str, ipa: Path, floors: dict[str, tuple[OccupancyMap, OccupancyWorld, Truth]]
) -> None:
    _, _, truth = floors[floor]
    result = compare_with_reference(truth, ipa / "ground-truth" / f"{floor}.json")
    # Every room is the same (measured: all, bounding-box IoU 1 but for one slanted scan room
    # made its minimum-area rectangle, IoU 0.96).
    assert result["rooms"] == result["reference_rooms"] == result["rooms_matched"]
    assert result["room_iou_min"] >= 0.95
    assert result["doors_matched"] >= DOORS_MATCHED[floor]
    assert result["door_offset_max"] <= 0.12  # measured at most 0.091 m
    assert result["door_width_error_max"] <= 0.15  # measured at most 0.1 m
    assert result["doors_matched"] >= 0.8 * result["reference_doors"]
    assert result["door_rooms_agree"] >= result["doors_matched"] - 3  # lab_c: 3 of 17 apart
    assert abs(result["benchmark_rooms"] - result["reference_benchmark_rooms"]) <= 1


def test_ipa_totals(
    ipa: Path, floors: dict[str, tuple[OccupancyMap, OccupancyWorld, Truth]]
) -> None:
    totals = {"reference_doors": 0, "doors_matched": 0, "doors": 0}
    for floor, (_, _, truth) in floors.items():
        result = compare_with_reference(truth, ipa / "ground-truth" / f"{floor}.json")
        for key in totals:
            totals[key] += result[key]
    # Measured: 302 of 311 reference doors, 302 of 305 derived ones.
    assert totals["doors_matched"] >= 0.96 * totals["reference_doors"]
    assert totals["doors_matched"] >= 0.98 * totals["doors"]
    # With the reference's box centres, lab_b's bent corridor splits agree too (24 of 24).
    occ = floors["lab_b_scan"][0]
    boxed = truth_from_segmentation(occ, door_centre="box")
    result = compare_with_reference(boxed, ipa / "ground-truth" / "lab_b_scan.json")
    assert result["doors_matched"] == result["doors"] == 24


def test_ipa_furniture_variants(ipa: Path) -> None:
    for floor in FLOORS:
        occ = load_occupancy(ipa / f"{floor}_furnitures.yaml")
        world = world_from_occupancy(occ)
        assert len(world.segments) <= 4000  # measured at most 3175 (office_a)
        start = start_pose(occ, 0.25)
        assert not world.collides(start, 0.25)


def test_ipa_largest_floor_is_fast(ipa: Path) -> None:
    sizes = {}
    for f in FLOORS:
        with Image.open(ipa / f"{f}.png") as im:
            sizes[f] = im.size
    largest = max(sizes, key=lambda f: sizes[f][0] * sizes[f][1])
    assert largest == "office_h"  # 1030 × 1028 pixels
    world_from_occupancy(load_occupancy(ipa / "office_h_furnitures.yaml"))  # compiled by now
    began = time.perf_counter()
    occ = load_occupancy(ipa / "office_h_furnitures.yaml")
    world = world_from_occupancy(occ)
    built = time.perf_counter() - began
    assert built < 3.0  # measured about 0.2 s
    start = start_pose(occ, 0.25)
    pts = start.xy + np.random.default_rng(6).normal(0.0, 2.0, (1000, 2))
    began = time.perf_counter()
    for _ in range(10):
        world.collides_many(pts, 0.25)
    assert (time.perf_counter() - began) / 10 < 0.05  # measured about 0.3 ms
