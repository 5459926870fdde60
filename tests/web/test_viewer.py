"""The viewer inside the service: it draws the sessions' own event streams and sends commands."""

from __future__ import annotations

import json
import socket
from collections.abc import Callable
from contextlib import AbstractContextManager
from pathlib import Path

import pytest

from web.scene import LAYERS
from web.viewer import ViewerPortBusy

from .conftest import Service, make_settings

ServiceFactory = Callable[..., AbstractContextManager[Service]]


def scene_names(s: Service) -> set[str]:
    return set(s.viewer.server.scene._handle_from_node_name)


def test_the_viewer_draws_a_session_stepped_through_the_api(service: ServiceFactory) -> None:
    with service() as s:
        sid = s.create("empty_room", seed=1)
        s.wait(lambda: s.viewer.session_id == sid)  # it follows new sessions
        r = s.client.post(f"/sessions/{sid}/step", json={"until": "space"})
        assert r.status_code == 200, r.text
        last = r.json()["events"][-1]["seq"]
        s.wait(lambda: s.viewer.state.panel.seq == last)
        s.wait(lambda: not s.viewer.state.dirty)  # drawn
        truth = s.client.get(f"/sessions/{sid}/map").json()
        state = s.viewer.state
        # The map writes its numbers to the micrometre; the viewer has them from the events.
        assert state.map_to_world.to_dict() == pytest.approx(truth["map_to_world"], abs=1e-6)
        assert sorted(state.final_rooms) == [r["id"] for r in truth["rooms"]]
        names = scene_names(s)
        assert {"/map/rooms/0", "/map/graph/node/0", "/map/robot", "/truth/walls/mesh"} <= names
        assert any(n.startswith("/echoes/0/") for n in names)
        assert state.panel.spaces == len(truth["rooms"])
        assert not s.viewer.errors


def test_viewer_commands_drive_the_session(service: ServiceFactory) -> None:
    with service(follow_new=False) as s:
        v = s.viewer
        message = v.call(lambda: v.new_session("empty_room", {"seed": 3})).result(10)
        sid = v.session_id
        assert sid is not None and sid in message
        assert v.call(lambda: v.step(events=5)).result(10) == "stepped 5 events"
        s.wait(lambda: v.state.panel.seq == 4)
        assert s.client.get(f"/sessions/{sid}").json()["next_seq"] == 5
        assert "running" in v.call(lambda: v.run(500.0)).result(10)
        s.wait(lambda: v.state.panel.seq > 20)
        assert v.call(v.pause).result(10) == "paused"
        assert s.client.get(f"/sessions/{sid}").json()["status"] == "paused"
        assert "starts over" in v.call(v.reset).result(10)
        s.wait(lambda: v.state.generation == 1 and v.state.panel.seq == -1)
        assert v.state.echoes == {}


def test_the_map_downloads_as_json_and_svg(service: ServiceFactory) -> None:
    with service() as s:
        v = s.viewer
        v.call(lambda: v.new_session("empty_room", {"seed": 1})).result(10)
        v.call(lambda: v.step(until="space")).result(60)
        name, content = v.call(lambda: v.map_file("json")).result(10)
        assert name.endswith(".json") and json.loads(content)["format"] == "roomgraph.map/1"
        name, content = v.call(lambda: v.map_file("svg")).result(10)
        assert name.endswith(".svg") and b"<svg" in content


def test_refusals_are_shown_not_raised(service: ServiceFactory) -> None:
    with service(follow_new=False) as s:
        v = s.viewer
        v.submit("step", lambda: v.step(events=1)).result(10)  # nothing watched yet
        assert "no session is being watched" in v.status
        v.submit("new session", lambda: v.new_session("no-such-plan", {})).result(10)
        assert "no plan 'no-such-plan'" in v.status
        assert not v.errors  # refusals are not errors


def test_exceptions_in_commands_and_callbacks_are_recorded(service: ServiceFactory) -> None:
    async def broken() -> str:
        raise RuntimeError("kaput")

    with service() as s:
        v = s.viewer
        v.submit("a command", broken).result(10)
        assert v.errors[-1] == "a command failed: RuntimeError: kaput"
        assert "kaput" in v.status
        v.edit_mode = True
        v._on_scene_click(object())  # type: ignore[arg-type]
        assert v.errors[-1].startswith("click failed: AttributeError")


def test_a_drawn_plan_is_saved_validated_and_explored(service: ServiceFactory) -> None:
    with service(follow_new=False) as s:
        v = s.viewer
        v.call(lambda: v.set_edit_mode(True)).result(10)
        assert v.call(lambda: v.editor_click(0.0, 0.0)).result(10).startswith("first corner")
        v.call(lambda: v.editor_click(6.0, 4.0)).result(10)
        v.call(lambda: v.editor_drag((0.0, 4.0), (6.0, 8.0))).result(10)
        v.call(lambda: v.editor_tool("door")).result(10)
        v.call(lambda: v.editor_door_width(1.2)).result(10)
        assert "door1" in v.call(lambda: v.editor_click(3.0, 4.05)).result(10)
        v.call(lambda: v.editor_rename("drawn floor")).result(10)
        assert v.editor.draft.problems() == []
        saved = v.call(v.editor_save).result(10)
        plan_id = saved.removeprefix("saved as ")
        listed = {p["id"]: p for p in s.client.get("/plans").json()}
        assert listed[plan_id]["name"] == "drawn floor" and listed[plan_id]["doors"] == 1
        # Saving again replaces the same stored plan.
        assert v.call(v.editor_save).result(10) == saved
        # The editor shows it in the top-down view; exploring turns edit mode off.
        assert v.call(lambda: v.editor_explore({"seed": 1})).result(20).startswith("new session")
        assert not v.edit_mode
        assert v.state.scenario is not None and v.state.scenario.name == "drawn floor"
        v.call(lambda: v.step(until="space")).result(60)
        s.wait(lambda: v.state.panel.spaces >= 1)


def test_an_invalid_plan_is_not_saved_and_its_problems_are_shown(service: ServiceFactory) -> None:
    with service() as s:
        v = s.viewer
        v.call(lambda: v.editor_drag((0.0, 0.0), (4.0, 4.0))).result(10)
        v.call(lambda: v.editor_drag((2.0, 2.0), (6.0, 6.0))).result(10)  # overlapping
        before = len(s.client.get("/plans").json())
        v.submit("save plan", v.editor_save).result(10)
        assert "save plan: " in v.status and "overlap" in v.status
        assert len(s.client.get("/plans").json()) == before
        assert v._controls is not None
        assert "overlap" in v._controls.problems.content
        v.call(v.editor_undo).result(10)
        assert v.editor.draft.problems() == []


def test_a_stored_plan_loads_into_the_editor(service: ServiceFactory) -> None:
    with service() as s:
        v = s.viewer
        v.call(lambda: v.editor_load("paper_floor")).result(10)
        assert v.editor.plan_id is None  # built in: saving makes a copy
        assert len(v.editor.draft.rooms) == 7


def test_edit_mode_shows_the_editor_over_the_walls(service: ServiceFactory) -> None:
    with service() as s:
        v = s.viewer
        roots = {layer: v.server.scene.get_handle_by_name(r) for layer, (r, _) in LAYERS.items()}
        v.call(lambda: v.set_edit_mode(True)).result(10)
        assert all(h is not None for h in roots.values())
        assert {layer for layer, h in roots.items() if h and h.visible} == {"walls"}
        editor = v.server.scene.get_handle_by_name("/editor")
        assert editor is not None and editor.visible
        v.call(lambda: v.set_layer("echoes", False)).result(10)
        v.call(lambda: v.set_edit_mode(False)).result(10)
        visible = {layer for layer, h in roots.items() if h and h.visible}
        assert visible == set(LAYERS) - {"echoes"}


def test_the_viewer_refuses_a_busy_port(service: ServiceFactory, tmp_path: Path) -> None:
    with socket.socket() as busy:
        busy.bind(("127.0.0.1", 0))
        busy.listen()
        port = busy.getsockname()[1]
        settings = make_settings(tmp_path, viewer_port=port, host="127.0.0.1")
        with (
            pytest.raises(ViewerPortBusy, match=f"viewer port {port} is in use"),
            service(settings),
        ):
            pass


def test_the_demo_starts_exploring_at_once(service: ServiceFactory) -> None:
    with service(demo="empty_room", demo_rate=200.0) as s:
        v = s.viewer
        assert v.session_id is not None
        s.wait(lambda: v.state.panel.seq > 10)
        assert s.client.get(f"/sessions/{v.session_id}").json()["status"] in ("running", "done")


def test_a_step_larger_than_the_stream_queue_loses_no_event(
    service: ServiceFactory, tmp_path: Path
) -> None:
    with service(make_settings(tmp_path, subscriber_queue=16)) as s:
        sid = s.create("empty_room", seed=1)
        s.wait(lambda: s.viewer.session_id == sid)
        r = s.client.post(f"/sessions/{sid}/step", json={"events": 300})
        assert r.status_code == 200, r.text
        s.wait(lambda: s.viewer.state.panel.seq == 299)
        assert s.viewer.state.events == 300  # every one, in order, none skipped
        assert s.viewer.state.snapshots == 0
        assert s.viewer.state.echoes


def test_a_session_older_than_its_history_starts_from_a_snapshot(
    service: ServiceFactory, tmp_path: Path
) -> None:
    with service(make_settings(tmp_path, history_length=50), follow_new=False) as s:
        sid = s.create("empty_room", seed=1)
        assert s.client.post(f"/sessions/{sid}/step", json={"until": "space"}).status_code == 200
        truth = s.client.get(f"/sessions/{sid}").json()
        v = s.viewer
        v.call(lambda: v.watch(sid)).result(10)
        s.wait(lambda: v.state.snapshots == 1)
        s.wait(lambda: v.state.panel.seq == truth["next_seq"] - 1)
        assert sorted(v.state.rooms) == [r["id"] for r in truth["snapshot"]["map"]["rooms"]]
        assert v.state.map_to_world.to_dict() == pytest.approx(
            truth["snapshot"]["map"]["map_to_world"]
        )


def test_an_occupancy_map_is_offered_watched_and_drawn(
    service: ServiceFactory, tmp_path: Path
) -> None:
    from core.explorer import ExploreOptions, Explorer
    from core.exports import write_map_server
    from core.floorplan import builtin_plan

    explorer = Explorer.from_plan(builtin_plan("empty_room"), ExploreOptions(seed=0))
    explorer.run()
    folder = tmp_path / "maps"
    write_map_server(explorer.map_dict(), folder, name="room")
    with service(make_settings(tmp_path, maps=folder)) as s:
        choices = {c.id: c for c in s.viewer.source.plans()}
        assert choices["map-room"].kind == "map" and choices["empty_room"].kind == "plan"
        controls = s.viewer._controls
        assert controls is not None
        s.wait(lambda: any("map-room" in label for label in controls.plan.options))
        assert not any("map-room" in label for label in controls.edit_plan.options)
        sid = s.create("map-room", seed=1)
        s.wait(lambda: s.viewer.session_id == sid)
        world = s.viewer.source.session_world(sid)
        assert world.occupancy is not None and s.viewer.state.scenario is world
        s.wait(lambda: not s.viewer.state.dirty)
        assert "/truth/walls/mesh" in scene_names(s)
        # the camera looks at the map's walls
        x0, y0, x1, y1 = world.bounds()
        assert x1 - x0 == pytest.approx(10.0, abs=1.5) and y1 - y0 == pytest.approx(6.0, abs=1.5)


def test_the_editor_offers_the_plan_explored_first_then_keeps_its_choice(
    service: ServiceFactory,
) -> None:
    with service() as s:
        controls = s.viewer._controls
        assert controls is not None
        sid = s.create("paper_floor", seed=0)
        s.wait(lambda: s.viewer.session_id == sid)
        s.wait(lambda: controls.chosen_plan() == "paper_floor")
        assert controls.plan_ids.get(controls.edit_plan.value) == "paper_floor"
        # A choice made in the editor stays when another session is watched.
        label = next(k for k, v in controls.plan_ids.items() if v == "cluttered")
        controls.edit_plan.value = label  # type: ignore[misc]
        other = s.create("rotated", seed=0)
        s.wait(lambda: s.viewer.session_id == other)
        s.wait(lambda: controls.chosen_plan() == "rotated")
        assert controls.plan_ids.get(controls.edit_plan.value) == "cluttered"


def test_a_plan_chosen_in_the_editor_before_any_session_is_kept(service: ServiceFactory) -> None:
    with service() as s:
        controls = s.viewer._controls
        assert controls is not None
        v = s.viewer
        # "refresh plan list" before any session offers nothing to the editor ...
        v.call(lambda: v.refresh_plans()).result(10)
        # ... and a plan picked there by hand (the GUI calls edit_plan_chosen) stays.
        label = next(k for k, pid in controls.plan_ids.items() if pid == "cluttered")
        controls.edit_plan.value = label  # type: ignore[misc]
        controls.edit_plan_chosen()
        sid = s.create("paper_floor", seed=0)
        s.wait(lambda: s.viewer.session_id == sid)
        s.wait(lambda: controls.chosen_plan() == "paper_floor")
        assert controls.plan_ids.get(controls.edit_plan.value) == "cluttered"
