"""The service under real uvicorn on loopback: it serves, streams, and stops promptly."""

from __future__ import annotations

import signal
import threading
import time
from collections.abc import Callable

import httpx

from server.app import create_app
from server.serve import Server, config
from server.sessions import ExplorerFactory
from server.settings import Settings


def test_shutdown_does_not_wait_for_open_streams(
    settings_for: Callable[..., Settings], fake: ExplorerFactory
) -> None:
    settings = settings_for(port=0)
    server = Server(config(create_app(settings, explorer_factory=fake), settings))
    thread = threading.Thread(target=server.run, daemon=True)
    thread.start()
    deadline = time.monotonic() + 20
    while not server.started:
        assert time.monotonic() < deadline and thread.is_alive(), "uvicorn did not start"
        time.sleep(0.02)
    port = server.servers[0].sockets[0].getsockname()[1]
    base = f"http://127.0.0.1:{port}"
    with httpx.Client(base_url=base, timeout=10) as client:
        assert client.get("/health").json()["status"] == "ok"
        sid = client.post("/sessions", json={"plan": "empty_room"}).json()["id"]
        client.post(f"/sessions/{sid}/step", json={"events": 3})
        with client.stream("GET", f"/sessions/{sid}/events") as stream:
            lines = stream.iter_lines()
            assert next(lines) == "event: phase"
            started = time.monotonic()
            server.handle_exit(signal.SIGTERM, None)
            rest = list(lines)  # the server ends the stream
        assert "id: 2" in rest
    thread.join(10)
    assert not thread.is_alive()
    assert time.monotonic() - started < 2.5
