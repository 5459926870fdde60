"""Exports: GeoJSON structure and frames; map_server YAML + PGM written and read back."""

from __future__ import annotations

import copy
import json
import math
import os
import threading
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml

from core.explorer import ExploreOptions, Explorer
from core.exports import (
    PGM_FREE,
    PGM_OCCUPIED,
    PGM_UNKNOWN,
    map_to_geojson,
    rasterise_map,
    write_atomic,
    write_geojson,
    write_map_server,
)
from core.floorplan import builtin_plan
from core.geometry import Pose2
from core.occupancy import FREE, OCCUPIED, UNKNOWN, load_occupancy, world_from_occupancy

RES = 0.05


def _map() -> dict[str, Any]:
    """Two spaces side by side with a 0.1 m wall gap, a rotated third one, three passages."""
    return {
        "format": "roomgraph.map/1",
        "name": "hand-made",
        "rooms": [
            {"id": 0, "x": 0.0, "y": 0.0, "width": 4.0, "height": 3.0, "theta": 0.0, "votes": 9},
            {"id": 1, "x": 4.1, "y": 0.0, "width": 4.0, "height": 3.0, "theta": 0.0},
            {"id": 2, "x": 0.0, "y": 4.0, "width": 3.0, "height": 2.0, "theta": 0.3},
        ],
        "passages": [
            {"id": 0, "from": 0, "to": 1, "wall": "right", "offset": 0.5, "width": 0.9,
             "x": 2.0, "y": 0.5},
            {"id": 1, "from": 0, "to": None, "wall": "bottom", "offset": -1.0, "width": 0.8,
             "x": -1.0, "y": -1.5},
            {"id": 2, "from": 1, "to": None, "width": 1.0, "x": 6.1, "y": -0.5},
        ],
        "map_to_world": {"x": 10.0, "y": -2.0, "theta": math.pi / 2},
    }  # fmt: skip


def _signed_area(ring: list[list[float]]) -> float:
    pts = np.asarray(ring, dtype=np.float64)
    x, y = pts[:, 0], pts[:, 1]
    return 0.5 * float(np.dot(x[:-1], y[1:]) - np.dot(x[1:], y[:-1]))


@pytest.fixture(scope="module")
def explored() -> dict[str, Any]:
    explorer = Explorer.from_plan(builtin_plan("cluttered"), ExploreOptions(seed=0))
    explorer.run()
    return explorer.map_dict()


# --------------------------------------------------------------------------------------------
# GeoJSON


@pytest.mark.parametrize("source", ["hand-made", "explored"])
def test_geojson_is_a_feature_collection_of_polygons_and_points(
    source: str, explored: dict[str, Any]
) -> None:
    doc = _map() if source == "hand-made" else explored
    geo = map_to_geojson(doc)
    assert geo["type"] == "FeatureCollection"
    assert geo["roomgraph"]["units"] == "m" and geo["roomgraph"]["frame"] == "map"
    assert json.loads(json.dumps(geo, allow_nan=False)) == geo
    spaces = [f for f in geo["features"] if f["properties"]["kind"] == "space"]
    passages = [f for f in geo["features"] if f["properties"]["kind"] == "passage"]
    assert len(spaces) == len(doc["rooms"]) and len(passages) == len(doc["passages"])
    for feature, room in zip(spaces, doc["rooms"], strict=True):
        assert feature["type"] == "Feature" and feature["id"] == f"space/{room['id']}"
        geometry = feature["geometry"]
        assert geometry["type"] == "Polygon" and len(geometry["coordinates"]) == 1
        ring = geometry["coordinates"][0]
        assert len(ring) == 5 and ring[0] == ring[-1]  # closed
        assert all(len(p) == 2 and all(isinstance(c, float) for c in p) for p in ring)
        area = _signed_area(ring)
        assert area > 0  # counter-clockwise
        assert area == pytest.approx(room["width"] * room["height"], abs=1e-4)
        props = feature["properties"]
        for key in ("id", "width", "height", "theta"):
            assert props[key] == room[key]
        assert props["votes"] == room.get("votes", 0)
        centre = np.asarray(ring[:4]).mean(axis=0)
        assert centre == pytest.approx([room["x"], room["y"]], abs=1e-5)
    for feature, passage in zip(passages, doc["passages"], strict=True):
        assert feature["geometry"]["type"] == "Point"
        assert feature["geometry"]["coordinates"] == pytest.approx(
            [passage["x"], passage["y"]], abs=1e-6
        )
        props = feature["properties"]
        assert props["from"] == passage["from"] and props["to"] == passage["to"]
        assert props["width"] == passage["width"]
        assert props["wall"] == passage.get("wall") and props["offset"] == passage.get("offset")


def test_geojson_world_frame_moves_everything_by_map_to_world() -> None:
    doc = _map()
    m2w = Pose2.from_dict(doc["map_to_world"])
    local = map_to_geojson(doc)
    world = map_to_geojson(doc, frame="world")
    assert world["roomgraph"]["frame"] == "world"
    for a, b in zip(local["features"], world["features"], strict=True):
        if a["geometry"]["type"] == "Polygon":
            ring_a = np.asarray(a["geometry"]["coordinates"][0])
            ring_b = np.asarray(b["geometry"]["coordinates"][0])
            assert m2w.apply(ring_a) == pytest.approx(ring_b, abs=1e-5)
            assert _signed_area(b["geometry"]["coordinates"][0]) > 0
            turned = b["properties"]["theta"] - a["properties"]["theta"]
            assert math.remainder(turned - m2w.theta, 2 * math.pi) == pytest.approx(0, abs=1e-9)
        else:
            point = m2w.apply(np.asarray(a["geometry"]["coordinates"]))
            assert point.reshape(2) == pytest.approx(b["geometry"]["coordinates"], abs=1e-5)


def test_write_geojson_replaces_the_file_atomically(tmp_path: Path) -> None:
    out = tmp_path / "map.geojson"
    out.write_text("old")
    assert write_geojson(_map(), out) == out
    assert json.loads(out.read_text())["type"] == "FeatureCollection"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["map.geojson"]  # no temporary left


def test_an_atomic_write_follows_a_link_and_keeps_the_mode(tmp_path: Path) -> None:
    target = tmp_path / "target.json"
    target.write_text("old")
    target.chmod(0o600)
    link = tmp_path / "link.json"
    link.symlink_to(target.name)
    (tmp_path / "link.json.tmp").write_text("the user's")  # not ours to touch
    write_atomic(link, b"new")
    assert link.is_symlink() and target.read_text() == "new"
    assert target.stat().st_mode & 0o777 == 0o600
    assert (tmp_path / "link.json.tmp").read_text() == "the user's"
    left = sorted(p.name for p in tmp_path.iterdir())
    assert left == ["link.json", "link.json.tmp", "target.json"]  # no temporary of ours


def test_an_atomic_write_to_a_pipe_or_device_writes_through(tmp_path: Path) -> None:
    write_atomic(Path(os.devnull), b"nothing")
    assert Path(os.devnull).is_char_device()
    fifo = tmp_path / "fifo"
    os.mkfifo(fifo)
    got: list[bytes] = []
    reader = threading.Thread(target=lambda: got.append(fifo.read_bytes()))
    reader.start()
    write_atomic(fifo, b"through the pipe")
    reader.join(10)
    assert got == [b"through the pipe"] and fifo.is_fifo()


def test_an_atomic_write_onto_a_folder_is_refused(tmp_path: Path) -> None:
    with pytest.raises(IsADirectoryError):
        write_atomic(tmp_path, b"x")
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize(
    ("change", "message"),
    [
        (lambda d: d.pop("rooms"), "rooms"),
        (lambda d: d.update(format="x"), "format"),
        (lambda d: d["rooms"][1].update(width=-1.0), "rooms[1]"),
        (lambda d: d["rooms"][0].update(x=float("nan")), "rooms[0].x"),
        (lambda d: d["passages"][0].update(to=7), "passages[0].to: unknown room 7"),
        (lambda d: d["passages"][1].update(wall="up"), "passages[1].wall"),
    ],
)
def test_bad_maps_are_refused_with_their_json_path(change: Any, message: str) -> None:
    doc = copy.deepcopy(_map())
    change(doc)
    with pytest.raises(ValueError, match=message.replace("[", r"\[").replace("]", r"\]")):
        map_to_geojson(doc)
    with pytest.raises(ValueError):
        rasterise_map(doc)


def test_unknown_frame_is_refused() -> None:
    with pytest.raises(ValueError, match="frame"):
        map_to_geojson(_map(), frame="odom")  # type: ignore[arg-type]


# --------------------------------------------------------------------------------------------
# map_server occupancy maps


def _outside(doc: dict[str, Any], points: np.ndarray) -> np.ndarray:
    """(N, R) how far each point lies outside each room (max of the two axis excesses) [m]."""
    out = []
    for room in doc["rooms"]:
        pose = Pose2(room["x"], room["y"], room.get("theta", 0.0))
        local = pose.inverse().apply(points)
        out.append(
            np.maximum(
                np.abs(local[:, 0]) - room["width"] / 2, np.abs(local[:, 1]) - room["height"] / 2
            )
        )
    return np.stack(out, axis=1)


def _cell_of(occ: Any, xy: tuple[float, float]) -> int:
    j, i = (int(v) for v in np.floor(occ.to_cells([xy])[0]))
    return int(occ.data[i, j])


@pytest.fixture(scope="module")
def written(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Any]:
    folder = tmp_path_factory.mktemp("export") / "new" / "dir"
    path = write_map_server(_map(), folder, name="floor")
    return path, load_occupancy(path)


def test_map_server_files_are_what_map_saver_writes(written: tuple[Path, Any]) -> None:
    path, _ = written
    assert path.name == "floor.yaml"
    meta = yaml.safe_load(path.read_text())
    assert meta["image"] == "floor.pgm" and meta["resolution"] == RES
    assert meta["negate"] == 0 and meta["mode"] == "trinary"
    assert meta["occupied_thresh"] == 0.65 and meta["free_thresh"] == 0.196
    assert len(meta["origin"]) == 3 and meta["origin"][2] == 0.0
    raw = (path.parent / "floor.pgm").read_bytes()
    assert raw.startswith(b"P5\n")
    lines = raw.split(b"\n", 4)
    width, height = (int(v) for v in lines[2].split())
    assert lines[3] == b"255"
    pixels = np.frombuffer(lines[4], dtype=np.uint8)
    assert pixels.size == width * height
    assert set(np.unique(pixels).tolist()) == {PGM_OCCUPIED, PGM_UNKNOWN, PGM_FREE}
    assert sorted(p.name for p in path.parent.iterdir()) == ["floor.pgm", "floor.yaml"]


def test_map_server_round_trip_puts_walls_on_the_rectangles(written: tuple[Path, Any]) -> None:
    _, occ = written
    doc = _map()
    raster = rasterise_map(doc)
    assert occ.shape == raster.shape and occ.resolution == RES
    assert occ.origin.x == pytest.approx(raster.origin.x) and occ.origin.theta == 0.0
    assert np.array_equal(occ.data, raster.data)  # top row first in the file, read back
    thick = 2 * RES
    # Every occupied pixel's centre is within the 2-pixel band hugging some rectangle.
    i, j = np.nonzero(occ.data == OCCUPIED)
    centres = occ.to_world(np.stack([j + 0.5, i + 0.5], axis=1))
    excess = _outside(doc, centres)
    in_band = ((excess >= 0) & (excess < thick)).any(axis=1)
    assert in_band.all()
    # Every free pixel is inside a rectangle or a passage cut; nothing far out is known.
    i, j = np.nonzero(occ.data == FREE)
    centres = occ.to_world(np.stack([j + 0.5, i + 0.5], axis=1))
    excess = _outside(doc, centres).min(axis=1)
    assert (excess < thick + RES / 2).all()
    assert _cell_of(occ, (-3.0, 3.0)) == UNKNOWN
    # The walls are where the sides are: one pixel out from each side, away from passages.
    for room in doc["rooms"]:
        pose = Pose2(room["x"], room["y"], room["theta"])
        hw, hh = room["width"] / 2, room["height"] / 2
        for u in np.linspace(-hw + 0.2, hw - 0.2, 9):
            for v in (hh + RES, -hh - RES):
                xy = pose.apply((u, v)).reshape(2)
                if any(
                    math.dist(xy, (p["x"], p["y"])) < p["width"] / 2 + 0.1 for p in doc["passages"]
                ):
                    continue
                assert _cell_of(occ, (float(xy[0]), float(xy[1]))) == OCCUPIED
        inside = pose.apply((0.0, 0.0)).reshape(2)
        assert _cell_of(occ, (float(inside[0]), float(inside[1]))) == FREE
    # Passages are cut free: an explored one from room to room, an unexplored one through
    # its own wall only.
    for x in np.arange(1.9, 2.25, RES):
        assert _cell_of(occ, (float(x), 0.5)) == FREE
    assert _cell_of(occ, (-1.0, -1.5 - 1.5 * RES)) == FREE
    assert _cell_of(occ, (-1.0, -1.5 - 3.5 * RES)) == UNKNOWN


def test_round_trip_free_space_is_the_rectangles(written: tuple[Path, Any]) -> None:
    _, occ = written
    world = world_from_occupancy(occ, simplify=0.0)
    # The axis-aligned room 0: its free pixels span its rectangle to the pixel.
    free = np.asarray(world.free_grid)
    i, j = np.nonzero(free)
    centres = occ.to_world(np.stack([j + 0.5, i + 0.5], axis=1))
    mine = (np.abs(centres[:, 0]) < 2.0) & (np.abs(centres[:, 1]) < 1.5)
    assert mine.sum() == pytest.approx(4.0 * 3.0 / RES**2, rel=0.01)
    assert world.free(0.0, 0.0, 0.25) and not world.free(2.03, -1.0, 0.01)


def test_world_frame_raster_moves_with_map_to_world(tmp_path: Path) -> None:
    doc = _map()
    m2w = Pose2.from_dict(doc["map_to_world"])
    occ = load_occupancy(write_map_server(doc, tmp_path, frame="world"))
    centre = m2w.apply((0.0, 0.0)).reshape(2)
    assert _cell_of(occ, (float(centre[0]), float(centre[1]))) == FREE
    wall = m2w.apply((0.0, 1.5 + RES)).reshape(2)  # room 0's top wall, turned by 90°
    assert _cell_of(occ, (float(wall[0]), float(wall[1]))) == OCCUPIED


def test_explored_map_round_trip(tmp_path: Path, explored: dict[str, Any]) -> None:
    occ = load_occupancy(write_map_server(explored, tmp_path, resolution=0.1))
    assert occ.resolution == 0.1
    for room in explored["rooms"]:
        assert _cell_of(occ, (room["x"], room["y"])) == FREE
    i, j = np.nonzero(occ.data == OCCUPIED)
    centres = occ.to_world(np.stack([j + 0.5, i + 0.5], axis=1))
    assert (
        ((_outside(explored, centres) >= 0) & (_outside(explored, centres) < 0.2)).any(axis=1).all()
    )


def _reachable(free: np.ndarray, start: tuple[int, int]) -> np.ndarray:
    """The free pixels 4-connected to ``start`` (row, column)."""
    seen = np.zeros_like(free)
    seen[start] = True
    while True:
        grown = seen.copy()
        grown[1:] |= seen[:-1]
        grown[:-1] |= seen[1:]
        grown[:, 1:] |= seen[:, :-1]
        grown[:, :-1] |= seen[:, 1:]
        grown &= free
        if np.array_equal(grown, seen):
            return seen
        seen = grown


@pytest.mark.parametrize("gap", [0.1, 0.06, 0.0, -0.05])
def test_an_explored_door_is_open_however_close_its_two_rooms_stand(
    tmp_path: Path, gap: float
) -> None:
    # Fitted rooms stand a wall's thickness apart, or closer, or overlap a little; each
    # one's wall band then reaches into the other. The door between them stays open.
    doc = {
        "format": "roomgraph.map/1",
        "rooms": [
            {"id": 0, "x": 0.0, "y": 0.0, "width": 4.0, "height": 2.0, "theta": 0.0},
            {"id": 1, "x": 0.0, "y": 2.5 + gap, "width": 4.0, "height": 3.0, "theta": 0.0},
        ],
        "passages": [
            {"id": 0, "from": 0, "to": 1, "wall": "top", "offset": 0.5, "width": 0.9,
             "x": 0.5, "y": 1.0},
        ],
    }  # fmt: skip
    raster = rasterise_map(doc)
    occ = load_occupancy(write_map_server(doc, tmp_path, name="door"))
    assert np.array_equal(occ.data, raster.data)
    # Straight through the door, from one room into the other: free all the way ...
    for y in np.arange(0.5, 1.6 + gap, RES / 2):
        for x in (0.2, 0.5, 0.8):
            assert _cell_of(occ, (x, float(y))) == FREE, (x, y)
    # ... and the wall either side of it still a wall.
    assert _cell_of(occ, (-0.5, 1.0 + RES / 2)) == OCCUPIED
    assert _cell_of(occ, (1.5, 1.0 + RES / 2)) == OCCUPIED
    # One free region: each room's centre reaches the other's.
    free = occ.data == FREE
    j, i = (int(v) for v in np.floor(occ.to_cells([(0.0, 0.0)])[0]))
    reach = _reachable(free, (i, j))
    j, i = (int(v) for v in np.floor(occ.to_cells([(0.0, 2.5 + gap)])[0]))
    assert reach[i, j]


def test_empty_map_gives_one_unknown_pixel() -> None:
    doc = {**_map(), "rooms": [], "passages": []}
    raster = rasterise_map(doc)
    assert raster.shape == (1, 1) and raster.data[0, 0] == UNKNOWN


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"resolution": 0.0}, "resolution"),
        ({"resolution": 2.0}, "resolution"),
        ({"wall_px": 0}, "wall_px"),
        ({"margin": -1.0}, "margin"),
        ({"name": "../up"}, "name"),
        ({"name": ""}, "name"),
        ({"name": ".hidden"}, "name"),
    ],
)
def test_bad_export_settings(tmp_path: Path, kwargs: dict[str, Any], message: str) -> None:
    with pytest.raises(ValueError, match=message):
        write_map_server(_map(), tmp_path, **kwargs)
    assert list(tmp_path.iterdir()) == []


def test_huge_grid_is_refused() -> None:
    doc = _map()
    doc["rooms"][0].update(width=9000.0, height=9000.0)
    with pytest.raises(ValueError, match="coarser resolution"):
        rasterise_map(doc, resolution=0.005)
    # A room 1e300 m out is said in metres, not as a 300-digit count of pixels.
    doc = _map()
    doc["rooms"][0]["x"] = 1e300
    with pytest.raises(ValueError) as refused:
        rasterise_map(doc)
    assert "spans 1e+300 × " in str(refused.value) and len(str(refused.value)) < 200
