"""What HTTP costs on top of the work: ``POST /fit`` and the event stream, over real loopback.

Run: ``.venv/bin/python benchmarks/bench_api.py [--requests N] [--clients K]``. Starts the
service under uvicorn in a process of its own on 127.0.0.1 (an ephemeral port, a throw-away
database) and prints:

1. ``POST /fit`` of a 400-point sonar scan of an 8.3 × 5.7 m room at 20° (cell 0.1 m, θ step
   2°, sizes 1–10 m): p50/p99 latency and requests/s with 1 and with K concurrent clients
   (httpx, keep-alive), beside the same fit called in-process, and the HTTP overhead at p50
   (target: at most 2 ms): each round trip less the search time the service reports for
   that very request in its ``Server-Timing`` header. (The same search is slower inside a
   request than in a tight in-process loop, on this kind of machine about twice: a CPU that
   idled between requests runs the first milliseconds cold. The in-process figure and the
   difference of the two p50s are printed as well.);
2. the event stream: events/s delivered to one SSE client while a session of ``large_floor``
   runs flat out, beside the explorer stepping alone.

Every loop is bounded; nothing leaves the machine.
"""

from __future__ import annotations

import argparse
import json
import math
import signal
import socket
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import httpx
import numpy as np

from core.hough import HoughGrid, fit_rectangle, warm_up
from core.scans import rectangle_scan
from server.app import create_app
from server.serve import Server, config
from server.settings import Settings

GRID = {
    "cell": 0.1,
    "theta_step_deg": 2.0,
    "width_min": 1.0,
    "width_max": 10.0,
    "height_min": 1.0,
    "height_max": 10.0,
}
SSE_PLAN = "large_floor"
SSE_SECONDS = 60.0


def room_points(n: int = 400, seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    pts = rectangle_scan(rng, 8.3, 5.7, math.radians(20), (1.0, 2.0), positions=6, step_deg=1.0)
    return np.asarray(pts[rng.choice(len(pts), n, replace=False)])


def serve_forever(db_dir: Path) -> None:
    """The service process: bind 127.0.0.1:0, print the port, serve until terminated."""
    settings = Settings(host="127.0.0.1", port=0, db=db_dir / "plans.sqlite3")
    sock = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    sock.bind(("127.0.0.1", 0))
    server = Server(config(create_app(settings), settings, log_level="warning", access_log=False))
    print(f"PORT {sock.getsockname()[1]}", flush=True)
    server.run(sockets=[sock])


@contextmanager
def running_service(db_dir: Path) -> Iterator[str]:
    """The service in a process of its own (so clients and server do not share a GIL);
    yields its base URL, stops it on the way out."""
    process = subprocess.Popen(
        [sys.executable, __file__, "--serve", str(db_dir)],
        stdout=subprocess.PIPE,
        text=True,
    )
    try:
        assert process.stdout is not None
        line = process.stdout.readline()
        if not line.startswith("PORT "):
            raise RuntimeError(f"the service did not start: {line!r}")
        base = f"http://127.0.0.1:{int(line.split()[1])}"
        deadline = time.monotonic() + 60
        while True:
            try:
                if httpx.get(f"{base}/health", timeout=1).status_code == 200:
                    break
            except httpx.TransportError:
                pass
            if time.monotonic() > deadline:
                raise RuntimeError("the service did not answer /health")
            time.sleep(0.05)
        yield base
    finally:
        process.send_signal(signal.SIGTERM)
        try:
            process.wait(10)
        except subprocess.TimeoutExpired:
            process.kill()
            process.wait()


class RawClient:
    """One keep-alive HTTP/1.1 connection over a plain socket, as a C load generator (wrk,
    ab) uses it: what a round trip costs the service and the loopback, without a client
    library's own work."""

    def __init__(self, base: str) -> None:
        host, port = base.removeprefix("http://").split(":")
        self.sock = socket.create_connection((host, int(port)))
        self.sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)

    def post(self, path: str, body: bytes) -> tuple[int, dict[str, str]]:
        """Status and headers (lower-case names) of one request; the body is read whole."""
        head = (
            f"POST {path} HTTP/1.1\r\nHost: bench\r\nContent-Type: application/json\r\n"
            f"Content-Length: {len(body)}\r\n\r\n"
        )
        self.sock.sendall(head.encode() + body)
        data = b""
        while b"\r\n\r\n" not in data:
            chunk = self.sock.recv(65536)
            if not chunk:
                raise ConnectionError("the service closed the connection")
            data += chunk
        header, _, rest = data.partition(b"\r\n\r\n")
        status, *lines = header.decode("latin-1").split("\r\n")
        fields = {k.strip().lower(): v.strip() for k, _, v in (h.partition(":") for h in lines)}
        length = int(fields["content-length"])
        while len(rest) < length:
            rest += self.sock.recv(65536)
        return int(status.split()[1]), fields

    def close(self) -> None:
        self.sock.close()


def server_timing(header: str) -> float:
    """The ``fit`` duration of a ``Server-Timing`` header [s]."""
    for metric in header.split(","):
        name, _, params = metric.strip().partition(";")
        if name == "fit":
            return float(params.removeprefix("dur=")) / 1e3
    raise ValueError(f"no fit duration in Server-Timing: {header!r}")


def percentiles(samples: list[float]) -> tuple[float, float]:
    """(p50, p99) [ms] of samples [s]."""
    ordered = sorted(samples)
    p50 = statistics.median(ordered)
    p99 = ordered[min(len(ordered) - 1, math.ceil(0.99 * len(ordered)) - 1)]
    return p50 * 1e3, p99 * 1e3


def timed(call: Callable[[], Any], n: int) -> list[float]:
    out = []
    for _ in range(n):
        start = time.perf_counter()
        call()
        out.append(time.perf_counter() - start)
    return out


def bench_fit(base: str, n_requests: int, n_clients: int) -> None:
    pts = room_points()
    grid = HoughGrid(**GRID)
    warm_up()
    fit_rectangle(pts, grid)
    local = timed(lambda: fit_rectangle(pts, grid), n_requests)
    body = json.dumps({"points": pts.tolist(), "grid": GRID}).encode()
    headers = {"content-type": "application/json"}

    def through_httpx(client: httpx.Client) -> float:
        """One fit through httpx; the search time the service reports for it [s]."""
        response = client.post("/fit", content=body, headers=headers)
        response.raise_for_status()
        return server_timing(response.headers["server-timing"])

    def through_socket(raw: RawClient) -> float:
        status, fields = raw.post("/fit", body)
        if status != 200:
            raise RuntimeError(f"POST /fit answered {status}")
        return server_timing(fields["server-timing"])

    # The two clients take turns, request by request, so that both see the machine alike.
    series: dict[str, tuple[list[float], list[float]]] = {"httpx": ([], []), "socket": ([], [])}
    with httpx.Client(base_url=base, timeout=30) as client:
        raw = RawClient(base)
        for _ in range(20):
            through_httpx(client)
            through_socket(raw)
        health = timed(lambda: client.get("/health").raise_for_status(), n_requests)
        for _ in range(n_requests):
            for name, call in (
                ("httpx", lambda: through_httpx(client)),
                ("socket", lambda: through_socket(raw)),
            ):
                t0 = time.perf_counter()
                searched = call()
                series[name][0].append(time.perf_counter() - t0)
                series[name][1].append(searched)
        raw.close()
    rows: list[tuple[str, list[float], float]] = [
        ("in-process", local, sum(local)),
        ("HTTP, 1 client", series["socket"][0], sum(series["socket"][0])),
        ("  (through httpx)", series["httpx"][0], sum(series["httpx"][0])),
    ]

    per_client = max(1, n_requests // n_clients)
    samples: list[float] = []
    lock = threading.Lock()

    def worker() -> None:
        with httpx.Client(base_url=base, timeout=30) as client:
            through_httpx(client)
            got = timed(lambda: through_httpx(client), per_client)
        with lock:
            samples.extend(got)

    threads = [threading.Thread(target=worker) for _ in range(n_clients)]
    start = time.perf_counter()
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    rows.append((f"HTTP, {n_clients} clients", samples, time.perf_counter() - start))

    print(f"POST /fit: {len(pts)} points, cell {GRID['cell']} m, θ step 2°, sizes 1–10 m")
    print(f"{'':<18}{'p50 [ms]':>10}{'p99 [ms]':>10}{'req/s':>10}{'n':>7}")
    for label, times, wall in rows:
        p50, p99 = percentiles(times)
        print(f"{label:<18}{p50:>10.2f}{p99:>10.2f}{len(times) / wall:>10.0f}{len(times):>7}")

    def overhead(name: str) -> float:
        times, searched = series[name]
        return percentiles([t - s for t, s in zip(times, searched, strict=True)])[0]

    bare, lib = overhead("socket"), overhead("httpx")
    verdict = "within" if bare <= 2.0 else "over"
    print(
        "search inside the service (Server-Timing), 1 client: p50 "
        f"{percentiles(series['socket'][1])[0]:.2f} ms"
    )
    print(
        f"HTTP overhead at p50, 1 client (round trip less its own search): {bare:.2f} ms "
        f"({verdict} the 2 ms target)"
    )
    print(f"  through httpx: {lib:.2f} ms, of which httpx's own work about {lib - bare:.2f} ms")
    print(
        "  HTTP p50 less the in-process p50: "
        f"{percentiles(series['socket'][0])[0] - percentiles(local)[0]:.2f} ms"
    )
    print(f"  for scale, GET /health through httpx at p50: {percentiles(health)[0]:.2f} ms")


def bench_sse(base: str) -> None:
    try:
        from core.explorer import ExploreOptions, Explorer
    except ImportError:
        print("SSE throughput: skipped, core.explorer is not there yet")
        return
    from core.floorplan import builtin_plan

    explorer = Explorer.from_plan(builtin_plan(SSE_PLAN), ExploreOptions(seed=0))
    start = time.perf_counter()
    n_alone = explorer.run()
    alone = time.perf_counter() - start

    with httpx.Client(base_url=base, timeout=30) as client:
        sid = client.post("/sessions", json={"plan": SSE_PLAN, "seed": 0}).json()["id"]
        received = snapshots = size = 0
        first: float | None = None
        with client.stream("GET", f"/sessions/{sid}/events") as stream:
            client.post(f"/sessions/{sid}/run")
            for line in stream.iter_lines():
                size += len(line) + 1
                if line.startswith("id:"):
                    received += 1
                    first = first or time.perf_counter()
                elif line == "event: snapshot":
                    snapshots += 1
                elif line == "event: done":
                    break
                if first is not None and time.perf_counter() - first > SSE_SECONDS:
                    break
            last = time.perf_counter()
        client.delete(f"/sessions/{sid}")
    wall = last - (first or last)
    rate = received / wall if wall > 0 else float("nan")
    print(f"\nSSE: {SSE_PLAN}, seed 0, run flat out, one client reading")
    print(f"{'explorer alone':<18}{n_alone:>8} events {n_alone / alone:>10.0f} events/s")
    print(
        f"{'delivered by SSE':<18}{received:>8} msgs   {rate:>10.0f} msgs/s "
        f"({snapshots} snapshots for a client that fell behind; {size / wall / 1e6:.1f} MB/s)"
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0] if __doc__ else None)
    parser.add_argument("--requests", type=int, default=500, help="requests per series (500)")
    parser.add_argument("--clients", type=int, default=8, help="concurrent clients (8)")
    parser.add_argument("--serve", type=Path, help=argparse.SUPPRESS)  # the service process
    args = parser.parse_args()
    if args.serve is not None:
        serve_forever(args.serve)
        return
    with (
        tempfile.TemporaryDirectory(prefix="roomgraph-bench-") as tmp,
        running_service(Path(tmp)) as base,
    ):
        bench_fit(base, max(10, args.requests), max(1, args.clients))
        bench_sse(base)


if __name__ == "__main__":
    main()
