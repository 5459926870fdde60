"""The app as a whole: health, OpenAPI, settings, errors and the body-size limit."""

from __future__ import annotations

import asyncio
import contextlib
import json
from collections.abc import AsyncIterator, Callable, Iterator
from contextlib import AbstractContextManager
from pathlib import Path
from typing import Any

import pytest
from fastapi import FastAPI
from fastapi.testclient import TestClient

from server.app import create_app
from server.settings import Settings

Serve = Callable[..., AbstractContextManager[TestClient]]


def test_health(client: TestClient) -> None:
    response = client.get("/health")
    assert response.status_code == 200
    assert response.json()["status"] == "ok"
    assert response.json()["sessions"] == 0


def test_openapi_operations(client: TestClient) -> None:
    doc = client.get("/openapi.json").json()
    ops = {(method, path): op for path, item in doc["paths"].items() for method, op in item.items()}
    ids = [op["operationId"] for op in ops.values()]
    assert len(ids) == len(set(ids))
    assert {"health", "fit", "list_plans", "create_plan", "create_session", "step_session"} <= set(
        ids
    )
    for (method, path), op in ops.items():
        responses = op["responses"]
        assert {"400", "413", "422"} <= set(responses), (method, path)
        assert responses["422"]["content"]["application/json"]["schema"] == {
            "$ref": "#/components/schemas/ErrorOut"
        }
        ok = [code for code in responses if code.startswith("2")]
        assert ok, (method, path)
    assert "404" in ops[("get", "/plans/{plan_id}")]["responses"]
    assert "409" in ops[("delete", "/plans/{plan_id}")]["responses"]
    assert "429" in ops[("post", "/sessions")]["responses"]
    assert (
        "text/event-stream"
        in ops[("get", "/sessions/{session_id}/events")]["responses"]["200"]["content"]
    )
    created = ops[("post", "/plans")]["responses"]["201"]["content"]["application/json"]
    assert created["schema"] == {"$ref": "#/components/schemas/PlanOut"}


def test_settings_from_the_environment(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    monkeypatch.setenv("ROOMGRAPH_MAX_SESSIONS", "3")
    monkeypatch.setenv("ROOMGRAPH_SESSION_IDLE_SECONDS", "2.5")
    monkeypatch.setenv("ROOMGRAPH_DB", str(tmp_path / "x.sqlite3"))
    settings = Settings.from_env(port=9000, db=None)
    assert settings.max_sessions == 3 and settings.session_idle_seconds == 2.5
    assert settings.db == tmp_path / "x.sqlite3" and settings.port == 9000
    monkeypatch.setenv("ROOMGRAPH_MAX_SESSIONS", "lots")
    with pytest.raises(ValueError, match="ROOMGRAPH_MAX_SESSIONS"):
        Settings.from_env()
    with pytest.raises(ValueError, match="history_length"):
        Settings(history_length=0)


def test_lifespan_hooks_run_inside_the_lifespan(settings: Settings) -> None:
    seen: list[str] = []

    @contextlib.asynccontextmanager
    async def hook(app: FastAPI) -> AsyncIterator[None]:
        assert app.state.sessions is not None and app.state.plans is not None
        asyncio.get_running_loop()
        seen.append("up")
        yield
        seen.append("down")

    with TestClient(create_app(settings, hooks=[hook])) as client:
        assert seen == ["up"]
        assert client.get("/health").status_code == 200
    assert seen == ["up", "down"]


@pytest.fixture
def small_body_client(
    settings_for: Callable[..., Settings], serve_app: Serve
) -> Iterator[TestClient]:
    with serve_app(settings_for(max_body_bytes=1000)) as client:
        yield client


def test_body_limit_by_content_length(small_body_client: TestClient) -> None:
    body = json.dumps({"points": [[0.0, 0.0]] * 200})
    assert len(body) > 1000
    response = small_body_client.post(
        "/fit", content=body, headers={"content-type": "application/json"}
    )
    assert response.status_code == 413
    assert "ROOMGRAPH_MAX_BODY_BYTES" in response.json()["detail"]


def test_body_limit_without_content_length(small_body_client: TestClient) -> None:
    def chunks() -> Iterator[bytes]:
        yield b'{"points": ['
        for _ in range(300):
            yield b"[0.0, 0.0],"
        yield b"[0.0, 0.0]]}"

    response = small_body_client.post(
        "/fit", content=chunks(), headers={"content-type": "application/json"}
    )
    assert response.status_code == 413


def test_small_chunked_bodies_pass(small_body_client: TestClient) -> None:
    def chunks() -> Iterator[bytes]:
        yield b'{"points": [[0, 0], [1, 0],'
        yield b" [1, 1], [0, 1]]}"

    response = small_body_client.post(
        "/fit", content=chunks(), headers={"content-type": "application/json"}
    )
    assert response.status_code == 200, response.text


@pytest.mark.parametrize(
    ("content", "status"),
    [
        (b'{"points": "\xff\xff"}', 400),
        (b'{"points": [[0, 0], [1, 0]', 422),
        (b'{"points": [[NaN, 0], [1, 0], [1, 1], [0, 1]]}', 422),
        (b'{"points": [[Infinity, 0], [1, 0], [1, 1], [0, 1]]}', 422),
        (b"[]", 422),
        (b"null", 422),
        (b'"points"', 422),
        (b'{"points": ' + b"9" * 5001 + b"}", 422),  # past Python's 4300-digit integer limit
        (b"[" * 100_000, 422),
    ],
)
def test_unreadable_bodies(client: TestClient, content: bytes, status: int) -> None:
    response = client.post("/fit", content=content, headers={"content-type": "application/json"})
    assert response.status_code == status, response.text
    assert response.json()["detail"]
    assert "error parsing the body" not in response.json()["detail"]  # it says what is wrong


def test_unknown_routes_and_methods(client: TestClient) -> None:
    missing = client.get("/nowhere")
    assert missing.status_code == 404 and missing.json() == {"detail": "Not Found"}
    wrong = client.patch("/plans")
    assert wrong.status_code == 405 and wrong.json()["detail"]


def test_inline_plans_with_huge_or_odd_values(client: TestClient) -> None:
    fmt = "roomgraph.floorplan/1"  # each plan is refused for what is odd in it, not this
    odd: list[dict[str, Any]] = [
        {"plan": {"format": fmt, "name": "x", "rooms": [], "start": {"x": 0, "y": 0}}},
        {
            "plan": {
                "format": fmt,
                "name": " ",
                "rooms": [{"id": "a", "x": 0, "y": 0, "width": 1, "height": 1}],
                "start": {"x": 0, "y": 0},
            }
        },
        {
            "plan": {
                "format": fmt,
                "name": "x",
                "rooms": [{"id": "a", "x": 1e9, "y": 0, "width": 1, "height": 1}],
                "start": {"x": 0, "y": 0},
            }
        },
        {
            "plan": {
                "format": fmt,
                "name": "x",
                "rooms": [{"id": "a", "x": 0, "y": 0, "width": 1, "height": 1, "theta": 4.0}],
                "start": {"x": 0, "y": 0},
            }
        },
        {"plan": 42},
        {"plan": ""},
    ]
    for body in odd:
        response = client.post("/sessions", json=body)
        assert response.status_code in (404, 422), (body, response.text)
        detail = response.json()["detail"]
        assert not any(item["loc"][-1] == "format" for item in detail if isinstance(item, dict))


def test_a_body_that_is_not_json_is_named_as_such(client: TestClient) -> None:
    for headers, content in (
        ({"content-type": "text/plain"}, b'{"plan": "empty_room"}'),
        ({"content-type": "application/x-www-form-urlencoded"}, b"plan=empty_room"),
    ):
        response = client.post("/sessions", content=content, headers=headers)
        assert response.status_code == 422
        (item,) = response.json()["detail"]
        assert item["loc"] == ["body"] and "Content-Type: application/json" in item["msg"]
        assert headers["content-type"] in item["msg"]
    ok = client.post("/sessions", json={"plan": "empty_room"})
    assert ok.status_code == 201


def test_unknown_ids_are_answered_without_repeating_a_huge_one(client: TestClient) -> None:
    huge = "x" * 5000
    for path in (f"/plans/{huge}", f"/sessions/{huge}", f"/maps/map-{huge}"):
        response = client.get(path)
        assert response.status_code == 404 and len(response.text) < 400, path
        assert "5000 characters" in response.json()["detail"] or "5004" in response.text
    missing = client.post("/sessions", json={"plan": "map-nope"})
    assert missing.status_code == 404 and "GET /maps lists them" in missing.json()["detail"]
