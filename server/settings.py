"""The service's one settings object, read from ``ROOMGRAPH_*`` environment variables."""

from __future__ import annotations

import dataclasses
import math
import os
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import platformdirs


def _default_db() -> Path:
    return Path(platformdirs.user_data_dir("roomgraph")) / "roomgraph.sqlite3"


@dataclass(frozen=True)
class Settings:
    """Everything the service can be configured with.

    Each field can be set from the environment as ``ROOMGRAPH_<FIELD>`` (upper case), e.g.
    ``ROOMGRAPH_MAX_SESSIONS=8``. Limits are what a client can ask for at most; requests over a
    limit are answered 4xx with a message naming the setting.

    Attributes
    ----------
    host, port : str, int
        Where the HTTP service listens (127.0.0.1 by default: loopback only).
    viewer_port : int
        Port of the 3-D viewer, started beside the service.
    db : Path
        SQLite file of the stored floor plans; its parent folders are created.
    maps : Path or None
        A folder of occupancy-map worlds (``map_server`` YAML files, SPEC §3) to list and
        explore beside the plans (``GET /maps``); none by default.
    max_body_bytes : int
        Largest request body [bytes]; larger ones get 413 before anything is parsed.
    max_fit_points : int
        Most points one ``POST /fit`` may carry (413 beyond).
    fit_seconds : float
        Longest a fit may search [s] before the request is answered 422 (the points hold no
        rectangle the exact search can isolate quickly).
    fit_concurrency : int
        Fits running at once; further requests wait, then get 429 after ``fit_seconds``.
    max_plan_rooms : int
        Most rooms a stored or inline floor plan may have (422 beyond).
    max_plans : int
        Most user plans the database holds (409 beyond).
    max_sessions : int
        Most live exploration sessions (429 beyond).
    session_idle_seconds : float
        A session nobody touched (no request, no event stream, not running) for this long is
        removed [s].
    max_step_events : int
        Most events one ``POST /sessions/{id}/step`` may ask for, and the most any step
        (``until: space`` included) advances.
    history_length : int
        Events each session keeps for ``Last-Event-ID`` resumption of its event stream.
    subscriber_queue : int
        Events buffered per event-stream client; a client further behind is resynchronised
        with a snapshot instead of slowing the simulation.
    sse_keepalive_seconds : float
        Idle time after which an event stream sends a keep-alive comment [s].
    max_run_rate : float
        Highest ``rate`` [events/s] ``POST /sessions/{id}/run`` accepts; no rate means as fast
        as the machine allows.
    """

    host: str = "127.0.0.1"
    port: int = 8000
    viewer_port: int = 8080
    db: Path = field(default_factory=_default_db)
    maps: Path | None = None
    max_body_bytes: int = 4 * 2**20
    max_fit_points: int = 20_000
    fit_seconds: float = 10.0
    fit_concurrency: int = field(default_factory=lambda: max(1, os.cpu_count() or 1))
    max_plan_rooms: int = 200
    max_plans: int = 1000
    max_sessions: int = 32
    session_idle_seconds: float = 1800.0
    max_step_events: int = 10_000
    history_length: int = 10_000
    subscriber_queue: int = 1024
    sse_keepalive_seconds: float = 15.0
    max_run_rate: float = 100_000.0

    def __post_init__(self) -> None:
        if not 0 <= self.port <= 65535 or not 0 <= self.viewer_port <= 65535:
            raise ValueError(f"ports must be in 0..65535, got {self.port}, {self.viewer_port}")
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            if f.name in ("host", "db", "maps", "port", "viewer_port"):
                continue
            if not isinstance(value, int | float) or not math.isfinite(value) or value <= 0:
                raise ValueError(f"{f.name} must be a positive number, got {value!r}")

    @classmethod
    def from_env(cls, **overrides: object) -> Settings:
        """Settings from ``ROOMGRAPH_*`` variables, then from explicit ``overrides``.

        ``None`` overrides are ignored (a command-line option left unset).

        Raises
        ------
        ValueError
            A variable that does not parse as its field's type, or a value out of range.
        """
        values: dict[str, object] = {}
        for f in dataclasses.fields(cls):
            raw = os.environ.get(f"ROOMGRAPH_{f.name.upper()}")
            if raw is None:
                continue
            parse = _PARSERS[str(f.type)]
            try:
                values[f.name] = parse(raw)
            except ValueError as exc:
                raise ValueError(f"ROOMGRAPH_{f.name.upper()}={raw!r}: {exc}") from None
        values.update({k: v for k, v in overrides.items() if v is not None})
        return cls(**values)  # type: ignore[arg-type]


_PARSERS: dict[str, Callable[[str], object]] = {
    "str": str,
    "int": int,
    "float": float,
    "Path": Path,
    "Path | None": lambda raw: Path(raw) if raw else None,
}
