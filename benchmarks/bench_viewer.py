"""How fast scene updates leave the viewer for a running session, and whether it keeps up.

Run: ``.venv/bin/python benchmarks/bench_viewer.py [--plan large_floor] [--seconds 10]``.

The service runs in process with its viewer (as ``roomgraph serve`` runs them); a websocket
client speaking viser's protocol stands in for a browser tab and counts what reaches it. A
session of ``--plan`` (default ``large_floor``, 23 rooms) runs at each rate for ``--seconds``:
50 events/s (the target), 200 events/s and flat out. For each it prints

* events/s the session produced, and events/s the viewer folded in;
* the viewer's lag at the end (events produced but not yet drawn) and how many times it had
  to take a snapshot instead of events (0: it never fell behind the session's history);
* frames/s the viewer drew (at most its 30 Hz) and the mean cost of a frame on the service's
  loop [ms];
* websocket messages/s and kB/s received by the client: the rate at which scene updates
  leave the server.

Keeping up means: events/s folded in = events/s produced, a lag under one frame's worth of
events, and no snapshots. Flat out, a session publishes in bursts (one per chunk of explorer
work, which shares the machine with everything else), and the viewer draws one frame per
burst: fewer than 30 frames/s, with nothing lost.
"""

from __future__ import annotations

import argparse
import tempfile
import threading
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import viser
from fastapi.testclient import TestClient
from websockets.sync.client import connect

from server.app import create_app
from server.settings import Settings
from web.viewer import Viewer, make_viewer_hook


@dataclass
class Counter:
    messages: int = 0
    bytes: int = 0


def listen(port: int, counter: Counter, stop: threading.Event) -> None:
    """A stand-in browser tab: counts every websocket message the viewer sends it."""
    with connect(
        f"ws://127.0.0.1:{port}",
        subprotocols=[f"viser-v{viser.__version__}"],  # type: ignore[list-item]
        max_size=None,
        compression=None,
    ) as ws:
        while not stop.is_set():
            try:
                message = ws.recv(timeout=0.2)
            except TimeoutError:
                continue
            counter.messages += 1
            counter.bytes += len(message)


def measure(
    client: TestClient,
    viewer: Viewer,
    counter: Counter,
    plan: str,
    rate: float | None,
    seconds: float,
) -> dict[str, Any]:
    r = client.post("/sessions", json={"plan": plan, "seed": 1})
    sid = r.json()["id"]
    deadline = time.monotonic() + 10
    while viewer.session_id != sid:  # the viewer follows new sessions
        if time.monotonic() > deadline:
            raise RuntimeError("the viewer did not pick up the session")
        time.sleep(0.01)
    time.sleep(0.3)
    events0, frames0, cost0 = viewer.state.events, viewer.frames_sent, viewer.draw_seconds
    snaps0, msgs0, bytes0 = viewer.state.snapshots, counter.messages, counter.bytes
    body = {} if rate is None else {"rate": rate}
    start = time.monotonic()
    client.post(f"/sessions/{sid}/run", json=body)
    time.sleep(seconds)
    produced = client.get(f"/sessions/{sid}").json()["next_seq"]
    elapsed = time.monotonic() - start
    seen = viewer.state.events - events0
    lag = produced - (viewer.state.panel.seq + 1)
    frames = viewer.frames_sent - frames0
    client.post(f"/sessions/{sid}/pause")
    client.delete(f"/sessions/{sid}")
    return {
        "rate": "flat out" if rate is None else f"{rate:g}/s",
        "produced/s": produced / elapsed,
        "drawn/s": seen / elapsed,
        "lag": max(lag, 0),
        "snapshots": viewer.state.snapshots - snaps0,
        "frames/s": frames / elapsed,
        "frame ms": 1000 * (viewer.draw_seconds - cost0) / max(frames, 1),
        "msgs/s": (counter.messages - msgs0) / elapsed,
        "kB/s": (counter.bytes - bytes0) / elapsed / 1000,
        "done": produced,
    }


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--plan", default="large_floor")
    parser.add_argument("--seconds", type=float, default=10.0)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        settings = Settings(port=0, viewer_port=0, db=Path(tmp) / "plans.sqlite3")
        app = create_app(settings, hooks=[make_viewer_hook(demo=None)])
        with TestClient(app) as client:
            viewer: Viewer = app.state.viewer
            counter, stop = Counter(), threading.Event()
            tab = threading.Thread(target=listen, args=(viewer.port, counter, stop), daemon=True)
            tab.start()
            rows = [
                measure(client, viewer, counter, args.plan, rate, args.seconds)
                for rate in (50.0, 200.0, None)
            ]
            stop.set()
            tab.join(5)
    print(f"Viewer updates for a running session of {args.plan}, {args.seconds:g} s per rate")
    cols = ["rate", "produced/s", "drawn/s", "lag", "snapshots", "frames/s", "frame ms"]
    cols += ["msgs/s", "kB/s"]
    print(" ".join(f"{c:>10}" for c in cols))
    for row in rows:
        cells = [row[c] if isinstance(row[c], str | int) else f"{row[c]:.1f}" for c in cols]
        print(" ".join(f"{c:>10}" for c in cells))


if __name__ == "__main__":
    main()
