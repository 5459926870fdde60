"""``/maps`` and sessions on occupancy-map worlds: listed, described, explored like a plan."""

from __future__ import annotations

import shutil
from collections.abc import Callable, Iterator
from contextlib import AbstractContextManager
from pathlib import Path

import numpy as np
import pytest
from fastapi.testclient import TestClient

from core.explorer import ExploreOptions, Explorer
from core.exports import write_map_server
from core.floorplan import builtin_plan
from core.scenario import Scenario
from server.settings import Settings

Serve = Callable[..., AbstractContextManager[TestClient]]
IPA = Path(__file__).resolve().parents[2].parent / "shared" / "data" / "ipa"


@pytest.fixture(scope="module")
def room_map(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A folder with one occupancy map (the explored empty room, as map_server files) and one
    YAML file that is not a map."""
    folder = tmp_path_factory.mktemp("maps")
    explorer = Explorer.from_plan(builtin_plan("empty_room"), ExploreOptions(seed=0))
    explorer.run()
    write_map_server(explorer.map_dict(), folder, name="room")
    (folder / "broken.yaml").write_text("image: nowhere.pgm\nresolution: 0.05\n")
    (folder / "notes.txt").write_text("not a map")
    return folder


@pytest.fixture
def maps_client(
    room_map: Path, settings_for: Callable[..., Settings], serve_app: Serve
) -> Iterator[TestClient]:
    with serve_app(settings_for(maps=room_map), real=True) as client:
        yield client


def test_without_a_folder_there_are_no_maps(client: TestClient) -> None:
    assert client.get("/maps").json() == []
    response = client.get("/maps/map-room")
    assert response.status_code == 404 and "GET /maps" in response.json()["detail"]


def test_the_folder_s_yaml_files_are_listed(maps_client: TestClient) -> None:
    got = maps_client.get("/maps").json()
    assert got == [
        {"id": "map-broken", "name": "broken", "file": "broken.yaml"},
        {"id": "map-room", "name": "room", "file": "room.yaml"},
    ]


def test_a_map_is_described_with_its_walls(maps_client: TestClient, room_map: Path) -> None:
    got = maps_client.get("/maps/map-room").json()
    want = Scenario.from_map(room_map / "room.yaml")
    assert got["resolution"] == pytest.approx(0.05)
    assert got["truth"] == "none" and got["rooms"] == 0
    walls = np.asarray(got["walls"])
    assert walls.shape == want.world.segments.shape
    np.testing.assert_allclose(walls, want.world.segments, atol=5e-4)
    # the map holds the explored room's free area, close to the true room's
    assert got["free_area"] == pytest.approx(builtin_plan("empty_room").rooms[0].area, rel=0.1)
    assert got["start"] == pytest.approx(want.start.to_dict())


def test_a_map_that_does_not_load_is_a_422_naming_it(
    maps_client: TestClient, room_map: Path
) -> None:
    response = maps_client.get("/maps/map-broken")
    assert response.status_code == 422
    detail = response.json()["detail"]
    assert "map-broken" in detail and "broken.yaml" in detail
    assert str(room_map) not in detail  # where the maps folder is stays the server's business
    response = maps_client.post("/sessions", json={"plan": "map-broken"})
    assert response.status_code == 422 and "map-broken" in response.json()["detail"]


def test_a_map_is_explored_like_a_plan(maps_client: TestClient, room_map: Path) -> None:
    created = maps_client.post("/sessions", json={"plan": "map-room", "seed": 3})
    assert created.status_code == 201, created.text
    session = created.json()
    assert session["plan"] == "map-room" and session["status"] == "paused"
    sid = session["id"]
    stepped = maps_client.post(f"/sessions/{sid}/step", json={"events": 5000})
    assert stepped.status_code == 200, stepped.text
    # the same world and seed explored in process give the same map
    scenario = Scenario.from_map(room_map / "room.yaml")
    options = ExploreOptions(seed=3)
    explorer = Explorer(scenario.world, scenario.start, options, name=scenario.name)
    for _ in range(5000):
        if explorer.step() is None:
            break
    got = maps_client.get(f"/sessions/{sid}/map").json()
    want = explorer.map_dict()
    assert len(got["rooms"]) == len(want["rooms"]) >= 1
    assert got["rooms"][0]["width"] == pytest.approx(want["rooms"][0]["width"])
    assert maps_client.delete(f"/sessions/{sid}").status_code == 204


def test_a_missing_maps_folder_is_refused_at_start(
    tmp_path: Path, settings_for: Callable[..., Settings], serve_app: Serve
) -> None:
    with (
        pytest.raises(ValueError, match="not a folder"),
        serve_app(settings_for(maps=tmp_path / "nowhere")),
    ):
        pass


def test_maps_from_the_environment(monkeypatch: pytest.MonkeyPatch, room_map: Path) -> None:
    monkeypatch.setenv("ROOMGRAPH_MAPS", str(room_map))
    assert Settings.from_env().maps == room_map
    monkeypatch.setenv("ROOMGRAPH_MAPS", "")
    assert Settings.from_env().maps is None


@pytest.fixture
def ipa_client(
    tmp_path: Path, settings_for: Callable[..., Settings], serve_app: Serve
) -> Iterator[TestClient]:
    if not IPA.is_dir():
        pytest.skip(f"no shared data at {IPA} (a fresh clone without ../shared/data)")
    folder = tmp_path / "ipa"
    folder.mkdir()
    for name in ("Freiburg52_scan", "Freiburg52_scan_furnitures"):
        shutil.copy(IPA / f"{name}.yaml", folder)
        shutil.copy(IPA / f"{name}.png", folder)
    shutil.copy(IPA / "Freiburg52_scan_gt_segmentation.png", folder)
    with serve_app(settings_for(maps=folder), real=True) as client:
        yield client


def test_a_building_floor_is_served_with_its_truth(ipa_client: TestClient) -> None:
    ids = [m["id"] for m in ipa_client.get("/maps").json()]
    assert ids == ["map-Freiburg52_scan", "map-Freiburg52_scan_furnitures"]
    plain = ipa_client.get("/maps/map-Freiburg52_scan").json()
    furnished = ipa_client.get("/maps/map-Freiburg52_scan_furnitures").json()
    # 9 of the floor's 10 rooms are at least 4 m² and rectangular enough to score; the
    # furniture variant is scored against the plain floor's rooms
    assert plain["truth"] == "benchmark" and plain["rooms"] == 9
    assert furnished["rooms"] == plain["rooms"] and furnished["doors"] == plain["doors"]
    assert len(furnished["walls"]) > len(plain["walls"])  # furniture adds outlines
    sid = ipa_client.post("/sessions", json={"plan": "map-Freiburg52_scan"}).json()["id"]
    stepped = ipa_client.post(f"/sessions/{sid}/step", json={"until": "space"}).json()
    assert stepped["events"], stepped
    state = ipa_client.get(f"/sessions/{sid}").json()
    assert state["plan_name"] == "Freiburg52_scan" and len(state["snapshot"]["map"]["rooms"]) == 1
