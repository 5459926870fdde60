"""``/plans``: built-in and stored floor plans, validation, persistence, concurrent writers."""

from __future__ import annotations

import copy
import json
import threading
from collections.abc import Callable
from contextlib import AbstractContextManager
from pathlib import Path
from typing import Any

import pytest
from fastapi.testclient import TestClient

from core.floorplan import FloorPlan, builtin_plans
from server.convert import plan_from_schema, plan_to_schema
from server.routing import duplicate_key_path
from server.settings import Settings
from server.store import PlanStore

Serve = Callable[..., AbstractContextManager[TestClient]]

TWO_ROOMS: dict[str, Any] = {
    "format": "roomgraph.floorplan/1",
    "name": "two rooms",
    "rooms": [
        {"id": "hall", "x": 0.0, "y": 0.0, "width": 8.0, "height": 3.0},
        {"id": "lab", "x": 1.0, "y": 3.6, "width": 6.0, "height": 4.0, "theta": 0.0},
    ],
    "doors": [{"id": "d1", "between": ["hall", "lab"], "x": 1.5, "y": 1.55, "width": 0.9}],
    "obstacles": [{"x": 2.0, "y": 4.0, "width": 0.8, "height": 0.6}],
    "start": {"x": -2.0, "y": 0.0, "theta": 0.0},
}


def test_builtin_plans_are_listed_first(client: TestClient) -> None:
    response = client.get("/plans")
    assert response.status_code == 200
    listed = response.json()
    assert isinstance(listed, list)
    builtin = [p["id"] for p in listed if p["builtin"]]
    assert builtin == sorted(builtin_plans())
    assert {"empty_room", "paper_floor", "large_floor"} <= set(builtin)
    one = client.get("/plans/paper_floor").json()
    assert one["builtin"] is True
    assert FloorPlan.from_dict(one["plan"]) == builtin_plans()["paper_floor"]


def test_create_read_replace_delete(client: TestClient) -> None:
    created = client.post("/plans", json=TWO_ROOMS)
    assert created.status_code == 201, created.text
    body = created.json()
    plan_id = body["id"]
    assert plan_id.startswith("plan-")
    assert created.headers["location"] == f"/plans/{plan_id}"
    assert client.get(created.headers["location"]).json()["id"] == plan_id
    assert body["revision"] == 1 and body["builtin"] is False
    assert FloorPlan.from_dict(body["plan"]) == FloorPlan.from_dict(TWO_ROOMS)
    assert plan_id in [p["id"] for p in client.get("/plans").json()]

    changed = copy.deepcopy(TWO_ROOMS)
    changed["name"] = "two rooms, renamed"
    replaced = client.put(f"/plans/{plan_id}", json=changed)
    assert replaced.status_code == 200, replaced.text
    assert replaced.json()["revision"] == 2
    assert client.get(f"/plans/{plan_id}").json()["name"] == "two rooms, renamed"

    assert client.delete(f"/plans/{plan_id}").status_code == 204
    assert client.get(f"/plans/{plan_id}").status_code == 404
    assert client.delete(f"/plans/{plan_id}").status_code == 404
    assert client.put(f"/plans/{plan_id}", json=TWO_ROOMS).status_code == 404


def test_builtin_plans_are_read_only(client: TestClient) -> None:
    for response in (
        client.put("/plans/empty_room", json=TWO_ROOMS),
        client.delete("/plans/empty_room"),
    ):
        assert response.status_code == 409
        assert "read-only" in response.json()["detail"]
    assert client.get("/plans/empty_room").status_code == 200


def test_every_rule_broken_is_listed_with_its_path(client: TestClient) -> None:
    bad = copy.deepcopy(TWO_ROOMS)
    bad["doors"][0]["between"] = ["hall", "kitchen"]
    bad["start"] = {"x": 50.0, "y": 50.0}
    bad["obstacles"][0]["x"] = 30.0
    response = client.post("/plans", json=bad)
    assert response.status_code == 422
    items = response.json()["detail"]
    by_path = {tuple(item["loc"]): item["msg"] for item in items}
    assert "unknown room 'kitchen'" in by_path[("body", "doors", 0, "between", 1)]
    assert "not inside any room" in by_path[("body", "start")]
    assert any(loc[:3] == ("body", "obstacles", 0) for loc in by_path)
    assert all(item["msg"].split(":")[0] for item in items)
    # Nothing half-valid was stored.
    assert [p for p in client.get("/plans").json() if not p["builtin"]] == []


def test_structural_errors_name_their_fields(client: TestClient) -> None:
    bad = copy.deepcopy(TWO_ROOMS)
    bad["rooms"][0]["width"] = -1
    del bad["rooms"][1]["height"]
    bad["colour"] = "red"
    response = client.post("/plans", json=bad)
    assert response.status_code == 422
    locs = {tuple(item["loc"]) for item in response.json()["detail"]}
    assert ("body", "rooms", 0, "width") in locs
    assert ("body", "rooms", 1, "height") in locs
    assert ("body", "colour") in locs


def test_overlapping_rooms_are_refused(client: TestClient) -> None:
    bad = copy.deepcopy(TWO_ROOMS)
    bad["rooms"][1]["y"] = 1.0
    response = client.post("/plans", json=bad)
    assert response.status_code == 422
    assert any("overlaps" in item["msg"] for item in response.json()["detail"])


@pytest.mark.parametrize(
    ("start", "gap"),
    [
        ({"x": -3.9, "y": 0.0}, "0.100"),  # 0.1 m from the hall's west wall
        ({"x": 2.0, "y": 4.45}, "0.150"),  # 0.15 m above the lab's obstacle
    ],
)
def test_a_start_with_no_room_for_the_robot_is_refused_everywhere(
    client: TestClient, start: dict[str, float], gap: str
) -> None:
    # SPEC §2 only asks for a start inside a room and off the obstacles; every session's robot
    # has a radius of 0.25 m, so a plan that leaves it less could be stored but never explored.
    tight = copy.deepcopy(TWO_ROOMS)
    tight["start"] = {**start, "theta": 0.0}
    created = client.post("/plans", json=tight)
    assert created.status_code == 422
    [item] = created.json()["detail"]
    assert item["loc"] == ["body", "start"]
    assert "radius 0.25 m does not fit" in item["msg"] and f"{gap} m from it" in item["msg"]

    stored = client.post("/plans", json=TWO_ROOMS).json()
    replaced = client.put(f"/plans/{stored['id']}", json=tight)
    assert replaced.status_code == 422
    assert client.get(f"/plans/{stored['id']}").json() == stored  # the stored plan is kept

    inline = client.post("/sessions", json={"plan": tight})
    assert inline.status_code == 422
    assert [i["loc"] for i in inline.json()["detail"]] == [["body", "plan", "start"]]


def test_a_start_just_clear_of_the_wall_is_accepted(client: TestClient) -> None:
    edge = copy.deepcopy(TWO_ROOMS)
    edge["start"] = {"x": -3.75, "y": 0.0, "theta": 0.0}  # the robot's radius from the wall
    created = client.post("/plans", json=edge)
    assert created.status_code == 201, created.text
    session = client.post("/sessions", json={"plan": created.json()["id"]})
    assert session.status_code == 201, session.text


def test_room_and_plan_limits(settings_for: Callable[..., Settings], serve_app: Serve) -> None:
    with serve_app(settings_for(max_plan_rooms=1, max_plans=1)) as client:
        too_many_rooms = client.post("/plans", json=TWO_ROOMS)
        assert too_many_rooms.status_code == 422
        assert "ROOMGRAPH_MAX_PLAN_ROOMS" in too_many_rooms.json()["detail"][0]["msg"]
        one = dict(TWO_ROOMS, rooms=TWO_ROOMS["rooms"][:1], doors=[], obstacles=[])
        assert client.post("/plans", json=one).status_code == 201
        full = client.post("/plans", json=one)
        assert full.status_code == 409
        assert "ROOMGRAPH_MAX_PLANS" in full.json()["detail"]


def test_plans_survive_a_restart(settings: Settings, serve_app: Serve) -> None:
    with serve_app(settings) as client:
        plan_id = client.post("/plans", json=TWO_ROOMS).json()["id"]
    assert settings.db.exists()
    with serve_app(settings) as client:
        again = client.get(f"/plans/{plan_id}")
        assert again.status_code == 200
        assert FloorPlan.from_dict(again.json()["plan"]) == FloorPlan.from_dict(TWO_ROOMS)


def test_concurrent_writers_lose_nothing(client: TestClient) -> None:
    n_threads, per_thread = 8, 6
    ids: list[str] = []
    lock = threading.Lock()

    def writer(k: int) -> None:
        for i in range(per_thread):
            plan = dict(TWO_ROOMS, name=f"writer {k} plan {i}")
            response = client.post("/plans", json=plan)
            assert response.status_code == 201, response.text
            plan_id = response.json()["id"]
            renamed = dict(plan, name=f"writer {k} plan {i} v2")
            assert client.put(f"/plans/{plan_id}", json=renamed).status_code == 200
            with lock:
                ids.append(plan_id)

    threads = [threading.Thread(target=writer, args=(k,)) for k in range(n_threads)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    stored = {p["id"]: p for p in client.get("/plans").json() if not p["builtin"]}
    assert len(ids) == len(set(ids)) == n_threads * per_thread
    assert set(stored) == set(ids)
    assert all(p["revision"] == 2 and p["name"].endswith("v2") for p in stored.values())


def test_two_stores_on_one_file_serialise_their_writes(tmp_path: Path) -> None:
    """As two processes would: two connections to one WAL database, writing at once."""
    path = tmp_path / "deep" / "er" / "plans.sqlite3"
    stores = [PlanStore(path), PlanStore(path)]
    data = FloorPlan.from_dict(TWO_ROOMS).to_dict()
    created: list[str] = []
    lock = threading.Lock()

    def writer(store: PlanStore) -> None:
        for _ in range(40):
            row = store.create(data, max_plans=10_000)
            with lock:
                created.append(row.id)

    threads = [threading.Thread(target=writer, args=(s,)) for s in stores for _ in range(2)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert {row.id for row in stores[0].list()} == set(created)
    assert len(created) == 160
    for store in stores:
        store.close()


@pytest.mark.parametrize("name", sorted(builtin_plans()))
def test_plan_schema_plan_round_trip(name: str) -> None:
    plan = builtin_plans()[name]
    assert plan_from_schema(plan_to_schema(plan)) == plan


def test_a_plan_without_its_format_is_refused_as_the_cli_refuses_it(client: TestClient) -> None:
    bare = {k: v for k, v in TWO_ROOMS.items() if k != "format"}
    response = client.post("/plans", json=bare)
    assert response.status_code == 422
    assert [item["loc"] for item in response.json()["detail"]] == [["body", "format"]]
    inline = client.post("/sessions", json={"plan": bare})
    assert inline.status_code == 422
    assert ["body", "plan", "FloorPlanIn", "format"] in [i["loc"] for i in inline.json()["detail"]]


def test_a_key_given_twice_is_refused_naming_where(client: TestClient) -> None:
    text = json.dumps(TWO_ROOMS)
    # The second room's width, given twice: both parsers would keep the last silently.
    twice = text.replace('"width": 6.0,', '"width": 6.0, "width": 60.0,', 1)
    assert twice != text
    for method, path in (("POST", "/plans"), ("POST", "/sessions")):
        body = twice if path == "/plans" else '{"plan": ' + twice + "}"
        response = client.request(
            method, path, content=body, headers={"content-type": "application/json"}
        )
        assert response.status_code == 422, response.text
        (item,) = response.json()["detail"]
        where = ["rooms", 1, "width"] if path == "/plans" else ["plan", "rooms", 1, "width"]
        assert item["loc"] == ["body", *where]
        assert item["msg"] == 'duplicate key "width" in an object'
    assert (
        client.post(
            "/plans", content=text, headers={"content-type": "application/json"}
        ).status_code
        == 201
    )
    fit = '{"points": [[0,0],[1,0],[1,1],[0,1]], "points": [[0,0],[2,0],[2,2],[0,2]]}'
    response = client.post("/fit", content=fit, headers={"content-type": "application/json"})
    assert response.status_code == 422 and response.json()["detail"][0]["loc"] == ["body", "points"]


def test_a_key_twice_is_refused_in_any_encoding_and_named_even_when_unprintable(
    client: TestClient,
) -> None:
    twice = json.dumps(TWO_ROOMS).replace('"width": 6.0,', '"width": 6.0, "width": 60.0,', 1)
    # UTF-16, which the standard library's parser takes, scanned like UTF-8.
    response = client.post(
        "/plans", content=twice.encode("utf-16"), headers={"content-type": "application/json"}
    )
    assert response.status_code == 422, response.text
    assert response.json()["detail"][0]["loc"] == ["body", "rooms", 1, "width"]
    # A lone surrogate as the key: named escaped, not a failure to encode the answer.
    odd = b'{"a": {"\\ud800": 1, "\\ud800": 2}}'
    response = client.post("/plans", content=odd, headers={"content-type": "application/json"})
    assert response.status_code == 422
    (item,) = response.json()["detail"]
    assert item["loc"] == ["body", "a", "\\ud800"] and "duplicate key" in item["msg"]


@pytest.mark.parametrize(
    ("body", "path"),
    [
        (b'{"a": 1, "b": {"a": 2}}', None),  # one name in two objects
        (b'{"a": ":", "b": "\\"a\\": 1", "c": ["a", "a"]}', None),  # names only in strings
        (b'[{"k": 1}, {"k": 2, "k": 3}]', [1, "k"]),
        (b'{"x": {"y": [0, {"z\\"q": 1, "z\\"q" : 2}]}}', ["x", "y", 1, 'z"q']),
        (b'{"points": [[0, 1], [2, 3]]}', None),
        (b'{"a": 1, "\\u0061": 2}', ["a"]),  # one name, spelt two ways
    ],
)
def test_duplicate_key_paths(body: bytes, path: list[str | int] | None) -> None:
    assert duplicate_key_path(body, json.loads(body)) == path
