"""Property tests over the whole OpenAPI document (schemathesis): no 5xx, no response that
breaks its schema, no undocumented status. The event stream is left out: it never ends."""

from __future__ import annotations

import shutil
import tempfile
from collections.abc import Iterator
from pathlib import Path

import pytest
import schemathesis
from hypothesis import HealthCheck, settings
from schemathesis.specs.openapi.checks import positive_data_acceptance

from server.app import create_app
from server.settings import Settings

# The schema is loaded when the module is collected, before any fixture can make a folder:
# its database lives in a temporary folder of its own, removed after the module's tests. Few
# points per fit: random clouds are the exact search's worst case.
_DB_DIR = Path(tempfile.mkdtemp(prefix="roomgraph-schema-"))
_APP = create_app(
    Settings(db=_DB_DIR / "plans.sqlite3", max_sessions=8, max_fit_points=200, fit_seconds=2.0)
)

schema = schemathesis.openapi.from_asgi("/openapi.json", _APP).exclude(
    path="/sessions/{session_id}/events"
)


@pytest.fixture(scope="module", autouse=True)
def _remove_the_database() -> Iterator[None]:
    yield
    shutil.rmtree(_DB_DIR, ignore_errors=True)


@schema.parametrize()
@settings(max_examples=15, deadline=None, database=None, suppress_health_check=list(HealthCheck))
def test_api(case: schemathesis.Case) -> None:
    # Schema-valid is not always valid: a grid must be whole cells, a plan must obey SPEC §2's
    # geometry; such requests are answered 422 by design, so that one check is left out.
    case.call_and_validate(excluded_checks=[positive_data_acceptance])
