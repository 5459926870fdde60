"""The service under real uvicorn on loopback: it serves, streams, and stops promptly."""

from __future__ import annotations

import logging
import signal
import socket
import threading
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager

import httpx
import pytest

from server.app import create_app
from server.serve import Server, config
from server.sessions import ExplorerFactory
from server.settings import Settings


def start(settings: Settings, fake: ExplorerFactory) -> tuple[Server, threading.Thread, int]:
    server = Server(config(create_app(settings, explorer_factory=fake), settings))
    thread = threading.Thread(target=server.run, daemon=True)
    thread.start()
    deadline = time.monotonic() + 20
    while not server.started:
        assert time.monotonic() < deadline and thread.is_alive(), "uvicorn did not start"
        time.sleep(0.02)
    return server, thread, server.servers[0].sockets[0].getsockname()[1]


@contextmanager
def serving(settings: Settings, fake: ExplorerFactory) -> Iterator[int]:
    server, thread, port = start(settings, fake)
    try:
        yield port
    finally:
        server.should_exit = True
        thread.join(10)


def test_a_client_hanging_up_mid_stream_is_no_error(
    settings_for: Callable[..., Settings],
    fake: ExplorerFactory,
    caplog: pytest.LogCaptureFixture,
) -> None:
    caplog.set_level(logging.WARNING)
    with serving(settings_for(port=0), fake) as port:
        base = f"http://127.0.0.1:{port}"
        sid = httpx.post(f"{base}/sessions", json={"plan": "empty_room", "max_events": 3000})
        sid = sid.json()["id"]
        httpx.post(f"{base}/sessions/{sid}/step", json={"events": 3000}, timeout=30)
        for _ in range(10):  # read a little of a long backlog, then hang up
            with socket.create_connection(("127.0.0.1", port), timeout=10) as conn:
                conn.sendall(f"GET /sessions/{sid}/events HTTP/1.1\r\nHost: t\r\n\r\n".encode())
                assert b"text/event-stream" in conn.recv(600)
            time.sleep(0.1)
        time.sleep(0.5)
        assert httpx.get(f"{base}/health").json()["status"] == "ok"
    errors = [r for r in caplog.records if r.levelno >= logging.ERROR]
    assert errors == [], [r.getMessage() for r in errors]


def test_shutdown_does_not_wait_for_open_streams(
    settings_for: Callable[..., Settings], fake: ExplorerFactory
) -> None:
    settings = settings_for(port=0)
    server, thread, port = start(settings, fake)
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
