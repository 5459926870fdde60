"""``/sessions``: create, step, run, pause, reset, delete, maps, limits, expiry, concurrency."""

from __future__ import annotations

import time
import xml.etree.ElementTree as ET
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from contextlib import AbstractContextManager
from typing import Any

import networkx as nx
import pytest
from fastapi.testclient import TestClient

from core.explorer import ExploreOptions, Explorer
from core.floorplan import builtin_plans
from server.settings import Settings

Serve = Callable[..., AbstractContextManager[TestClient]]


def new_session(client: TestClient, **body: Any) -> dict[str, Any]:
    response = client.post("/sessions", json={"plan": "paper_floor", **body})
    assert response.status_code == 201, response.text
    state: dict[str, Any] = response.json()
    return state


def wait_for(predicate: Callable[[], bool], seconds: float = 10.0) -> None:
    deadline = time.monotonic() + seconds
    while not predicate():
        assert time.monotonic() < deadline, "timed out"
        time.sleep(0.01)


def test_create_answers_with_id_and_state(client: TestClient) -> None:
    state = new_session(client, seed=7, anchors=False)
    assert state["id"].startswith("s-")
    assert state["plan"] == "paper_floor"
    assert state["status"] == "paused" and state["next_seq"] == 0
    assert state["options"]["seed"] == 7 and state["options"]["anchors"] is False
    assert state["options"]["open_ends"] is False
    assert state["snapshot"]["phase"] == "start"
    assert client.get(f"/sessions/{state['id']}").json()["id"] == state["id"]
    assert [s["id"] for s in client.get("/sessions").json()] == [state["id"]]
    again = client.post("/sessions", json={"plan": "empty_room"})
    assert again.headers["location"] == f"/sessions/{again.json()['id']}"


def test_create_with_an_inline_plan(client: TestClient) -> None:
    plan = builtin_plans()["empty_room"].to_dict()
    response = client.post("/sessions", json={"plan": plan, "seed": 1})
    assert response.status_code == 201
    assert response.json()["plan"] == "inline"
    assert response.json()["plan_name"] == plan["name"]


def test_create_refuses_bad_plans_and_options(client: TestClient) -> None:
    unknown = client.post("/sessions", json={"plan": "nowhere"})
    assert unknown.status_code == 404 and "nowhere" in unknown.json()["detail"]
    plan = builtin_plans()["empty_room"].to_dict()
    plan["start"] = {"x": 100.0, "y": 0.0, "theta": 0.0}
    invalid = client.post("/sessions", json={"plan": plan})
    assert invalid.status_code == 422
    assert invalid.json()["detail"][0]["loc"] == ["body", "plan", "start"]
    bad_bodies = (
        {"seed": -1},
        {"sonar_noise": 2.0},
        {"wheels": 3},
        {"anchors": "maybe"},
        {"open_ends": "maybe"},
    )
    for bad in bad_bodies:
        response = client.post("/sessions", json={"plan": "empty_room", **bad})
        assert response.status_code == 422, bad


def test_step_by_events_and_until_space(client: TestClient) -> None:
    sid = new_session(client)["id"]
    one = client.post(f"/sessions/{sid}/step").json()
    assert [e["seq"] for e in one["events"]] == [0]
    assert one["events"][0]["kind"] == "phase"
    five = client.post(f"/sessions/{sid}/step", json={"events": 5}).json()
    assert [e["seq"] for e in five["events"]] == [1, 2, 3, 4, 5]
    assert five["session"]["next_seq"] == 6

    space = client.post(f"/sessions/{sid}/step", json={"until": "space"}).json()["events"]
    assert [e["kind"] for e in space[-2:]] == ["phase", "phase"]
    assert space[-2]["data"] == {"phase": "traverse", "space": 0, "passage": 0}
    assert space[-1]["data"] == {"phase": "scan", "space": 1}
    assert all(e["data"].get("space", 0) == 0 for e in space[:-1])
    assert client.get(f"/sessions/{sid}/map").json()["rooms"][0]["id"] == 0

    rest: list[dict[str, Any]] = []
    while True:
        step = client.post(f"/sessions/{sid}/step", json={"until": "space"}).json()
        rest += step["events"]
        if step["session"]["status"] == "done":
            break
    assert rest[-1]["kind"] == "done"
    over = client.post(f"/sessions/{sid}/step")
    assert over.status_code == 409 and "reset it to rerun" in over.json()["detail"]


def test_step_refuses_bad_bodies(client: TestClient, settings: Settings) -> None:
    sid = new_session(client)["id"]
    for body in (
        {"events": 0},
        {"events": 2, "until": "space"},
        {"until": "room"},
        {"events": settings.max_step_events + 1},
        {"events": "many"},
    ):
        response = client.post(f"/sessions/{sid}/step", json=body)
        assert response.status_code == 422, body
    assert client.post("/sessions/s-nothing/step").status_code == 404


def test_run_pause_and_conflicts(client: TestClient) -> None:
    sid = new_session(client, max_events=50)["id"]
    running = client.post(f"/sessions/{sid}/run", json={"rate": 200})
    assert running.status_code == 200 and running.json()["status"] == "running"
    assert running.json()["rate"] == 200
    busy = client.post(f"/sessions/{sid}/step")
    assert busy.status_code == 409 and "pause" in busy.json()["detail"]
    paused = client.post(f"/sessions/{sid}/pause").json()
    assert paused["status"] == "paused"
    seq = paused["next_seq"]
    time.sleep(0.05)
    assert client.get(f"/sessions/{sid}").json()["next_seq"] == seq  # really paused
    client.post(f"/sessions/{sid}/run")  # flat out, to the end
    wait_for(lambda: client.get(f"/sessions/{sid}").json()["status"] == "done")
    assert client.get(f"/sessions/{sid}").json()["next_seq"] == 50
    finished = client.post(f"/sessions/{sid}/run")
    assert finished.status_code == 409 and "reset" in finished.json()["detail"]
    stepped = client.post(f"/sessions/{sid}/step", json={"events": 1})
    assert stepped.status_code == 409 and "finished" in stepped.json()["detail"]
    assert client.get(f"/sessions/{sid}").json()["next_seq"] == 50
    too_fast = client.post(f"/sessions/{sid}/run", json={"rate": 1e9})
    assert too_fast.status_code == 422


def test_a_rate_is_kept(client: TestClient) -> None:
    sid = new_session(client, max_events=10_000)["id"]
    started = time.monotonic()
    client.post(f"/sessions/{sid}/run", json={"rate": 100})
    time.sleep(0.5)
    n = client.post(f"/sessions/{sid}/pause").json()["next_seq"]
    elapsed = time.monotonic() - started
    assert 20 <= n <= 100 * elapsed + 1  # never ahead of the rate; catches up when late


def test_reset_starts_over(client: TestClient) -> None:
    sid = new_session(client, seed=3)["id"]
    first = client.post(f"/sessions/{sid}/step", json={"events": 30}).json()["events"]
    reset = client.post(f"/sessions/{sid}/reset")
    assert reset.status_code == 200
    assert reset.json()["generation"] == 1 and reset.json()["next_seq"] == 0
    again = client.post(f"/sessions/{sid}/step", json={"events": 30}).json()["events"]
    assert again == first


def test_delete(client: TestClient) -> None:
    sid = new_session(client)["id"]
    client.post(f"/sessions/{sid}/run", json={"rate": 50})
    assert client.delete(f"/sessions/{sid}").status_code == 204
    for method, path in (
        ("GET", ""),
        ("POST", "/step"),
        ("GET", "/map"),
        ("POST", "/reset"),
        ("DELETE", ""),
    ):
        assert client.request(method, f"/sessions/{sid}{path}").status_code == 404


def test_session_limit(settings_for: Callable[..., Settings], serve_app: Serve) -> None:
    with serve_app(settings_for(max_sessions=2)) as client:
        new_session(client)
        second = new_session(client)["id"]
        refused = client.post("/sessions", json={"plan": "empty_room"})
        assert refused.status_code == 429
        assert "ROOMGRAPH_MAX_SESSIONS" in refused.json()["detail"]
        client.delete(f"/sessions/{second}")
        new_session(client)


def test_idle_sessions_expire(settings_for: Callable[..., Settings], serve_app: Serve) -> None:
    with serve_app(settings_for(session_idle_seconds=0.2)) as client:
        manager = client.app.state.sessions  # type: ignore[attr-defined]
        idle = new_session(client)["id"]
        wait_for(lambda: idle not in manager.sessions, 10)  # the reaper removed it
        assert client.get(f"/sessions/{idle}").status_code == 404


def test_only_idle_sessions_expire(settings_for: Callable[..., Settings], serve_app: Serve) -> None:
    with serve_app(settings_for(session_idle_seconds=1000)) as client:
        manager = client.app.state.sessions  # type: ignore[attr-defined]
        idle, used, running = (new_session(client, max_events=10_000)["id"] for _ in range(3))
        client.post(f"/sessions/{running}/run", json={"rate": 10})
        for sid in (idle, running):
            manager.sessions[sid].last_used -= 2000
        assert client.portal.call(manager.reap) == 1  # type: ignore[union-attr]
        assert client.get(f"/sessions/{idle}").status_code == 404
        assert client.get(f"/sessions/{used}").status_code == 200
        assert client.get(f"/sessions/{running}").json()["status"] == "running"


def test_map_formats(client: TestClient) -> None:
    sid = new_session(client)["id"]
    client.post(f"/sessions/{sid}/step", json={"events": 1000})
    as_json = client.get(f"/sessions/{sid}/map").json()
    assert as_json["format"] == "roomgraph.map/1"
    n = len(builtin_plans()["paper_floor"].rooms)  # the fake explorer finds every room
    assert [r["id"] for r in as_json["rooms"]] == list(range(n))

    graphml = client.get(f"/sessions/{sid}/map", params={"format": "graphml"})
    assert graphml.headers["content-type"].startswith("application/graphml+xml")
    graph = nx.parse_graphml(graphml.text)
    rooms_in_graph = {v for v, kind in graph.nodes(data="kind") if kind == "room"}
    assert rooms_in_graph == {f"r{i}" for i in range(n)}
    frontier = [p for p in as_json["passages"] if p["to"] is None]
    assert {v for v, kind in graph.nodes(data="kind") if kind == "frontier"} == {
        f"p{p['id']}" for p in frontier
    }
    assert graph.nodes["r1"]["w"] == as_json["rooms"][1]["width"]

    node_link = client.get(f"/sessions/{sid}/map", params={"format": "node-link"}).json()
    back = nx.node_link_graph(node_link, edges="edges")
    assert back.number_of_edges() == len(as_json["passages"])
    assert back.is_multigraph() and not back.is_directed()

    svg = client.get(f"/sessions/{sid}/map", params={"format": "svg"})
    assert svg.headers["content-type"].startswith("image/svg+xml")
    root = ET.fromstring(svg.text)
    _, _, w, h = (float(v) for v in root.attrib["viewBox"].split())
    assert w > 0 and h > 0
    ns = {"s": "http://www.w3.org/2000/svg"}
    rooms = root.findall(".//s:polygon", ns)
    assert len(rooms) == n
    room = as_json["rooms"][0]
    first = [tuple(map(float, p.split(","))) for p in rooms[0].attrib["points"].split()]
    assert min(p[1] for p in first) == pytest.approx(-(room["y"] + room["height"] / 2), abs=1e-3)

    geo = client.get(f"/sessions/{sid}/map", params={"format": "geojson"})
    assert geo.headers["content-type"].startswith("application/geo+json")
    features = geo.json()["features"]
    spaces = [f for f in features if f["properties"]["kind"] == "space"]
    assert len(spaces) == n and all(f["geometry"]["type"] == "Polygon" for f in spaces)
    ring = spaces[0]["geometry"]["coordinates"][0]
    assert ring[0] == ring[-1]  # closed
    passages = [f for f in features if f["properties"]["kind"] == "passage"]
    assert len(passages) == len(as_json["passages"])

    assert client.get(f"/sessions/{sid}/map", params={"format": "pdf"}).status_code == 422


# --------------------------------------------------------------------------------------------
# With the real explorer


def test_ten_concurrent_sessions_match_sequential_runs(real_client: TestClient) -> None:
    seeds = list(range(10))

    def explore(seed: int) -> dict[str, Any]:
        sid = new_session(real_client, plan="empty_room", seed=seed, max_events=400)["id"]
        while True:
            step = real_client.post(f"/sessions/{sid}/step", json={"events": 100})
            assert step.status_code == 200, step.text
            if step.json()["session"]["status"] == "done":
                break
        result: dict[str, Any] = real_client.get(f"/sessions/{sid}/map").json()
        real_client.delete(f"/sessions/{sid}")
        return result

    with ThreadPoolExecutor(len(seeds)) as pool:
        concurrent = list(pool.map(explore, seeds))
    plan = builtin_plans()["empty_room"]
    for seed, got in zip(seeds, concurrent, strict=True):
        explorer = Explorer.from_plan(plan, ExploreOptions(seed=seed, max_events=400))
        explorer.run()
        alone = explorer.map_dict()
        assert got["rooms"] == alone["rooms"] and got["passages"] == alone["passages"]
        assert got == alone
    assert len({str(m["trajectory"]) for m in concurrent}) == len(seeds)  # the seeds differ


def test_real_run_to_the_end_and_export(real_client: TestClient) -> None:
    # A step budget keeps the run short: the session ends when the explorer stops.
    sid = new_session(real_client, plan="paper_floor", seed=2, max_events=500)["id"]
    assert real_client.post(f"/sessions/{sid}/run").status_code == 200
    wait_for(lambda: real_client.get(f"/sessions/{sid}").json()["status"] == "done", 60)
    state = real_client.get(f"/sessions/{sid}").json()
    assert state["snapshot"]["done"] is True and state["next_seq"] == 500
    assert {"true", "odom", "corrected"} <= set(state["snapshot"]["poses"])
    map_json = real_client.get(f"/sessions/{sid}/map").json()
    options = ExploreOptions(seed=2, max_events=500)
    alone = Explorer.from_plan(builtin_plans()["paper_floor"], options)
    alone.run()
    assert map_json == alone.map_dict()  # a background run is the same exploration
    graph = nx.parse_graphml(real_client.get(f"/sessions/{sid}/map?format=graphml").text)
    assert graph.number_of_nodes() >= len(map_json["rooms"])
    assert real_client.get(f"/sessions/{sid}/map?format=svg").status_code == 200


def test_real_until_space_stops_at_the_next_space(real_client: TestClient) -> None:
    sid = new_session(real_client, plan="paper_floor", seed=1)["id"]
    events = real_client.post(f"/sessions/{sid}/step", json={"until": "space"}).json()["events"]
    last = events[-1]
    assert last["kind"] in ("phase", "done")
    if last["kind"] == "phase":
        assert last["data"]["space"] != 0
    kinds = {e["kind"] for e in events}
    assert {"pose", "readings", "room_fitted", "phase"} <= kinds
