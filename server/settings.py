"""The service's one settings object, read from ``ROOMGRAPH_*`` environment variables."""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path

import platformdirs


def _default_db() -> Path:
    return Path(platformdirs.user_data_dir("roomgraph")) / "roomgraph.sqlite3"


@dataclass(frozen=True)
class Settings:
    """Everything the service can be configured with.

    Each field can be set from the environment as ``ROOMGRAPH_<FIELD>`` (upper case).
    """

    host: str = "127.0.0.1"
    port: int = 8000
    viewer_port: int = 8080
    db: Path = field(default_factory=_default_db)
    max_fit_points: int = 20_000

    @classmethod
    def from_env(cls, **overrides: object) -> Settings:
        """Settings from ``ROOMGRAPH_*`` variables, then from explicit ``overrides``."""
        values: dict[str, object] = {}
        for name, kind in (
            ("host", str),
            ("port", int),
            ("viewer_port", int),
            ("db", Path),
            ("max_fit_points", int),
        ):
            raw = os.environ.get(f"ROOMGRAPH_{name.upper()}")
            if raw is not None:
                try:
                    values[name] = kind(raw)
                except ValueError as exc:
                    raise ValueError(f"ROOMGRAPH_{name.upper()}={raw!r}: {exc}") from None
        values.update({k: v for k, v in overrides.items() if v is not None})
        return cls(**values)  # type: ignore[arg-type]
