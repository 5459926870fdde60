"""The fast reader of ``POST /fit`` bodies takes what ``FitIn`` takes, and reads it alike."""

from __future__ import annotations

import json
from typing import Any

import numpy as np
import pydantic
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from server.convert import FitJob, fit_job_from_json
from server.schemas import COORD_LIMIT, FitIn

NUMBER = st.one_of(
    st.floats(-2 * COORD_LIMIT, 2 * COORD_LIMIT, allow_nan=False, allow_infinity=False),
    st.integers(-(10**6), 10**6),
)
ANYTHING = st.one_of(NUMBER, st.booleans(), st.none(), st.text(max_size=3))
POINT = st.one_of(
    st.lists(NUMBER, min_size=2, max_size=2),
    st.lists(st.one_of(NUMBER, ANYTHING), min_size=0, max_size=3),
    ANYTHING,
)
BODY = st.fixed_dictionaries(
    {"points": st.one_of(st.lists(POINT, max_size=6), ANYTHING)},
    optional={
        "grid": st.one_of(
            st.fixed_dictionaries({}, optional={"cell": st.one_of(NUMBER, ANYTHING)}), ANYTHING
        ),
        "canonical": ANYTHING,
        "colour": ANYTHING,
    },
)


def by_fitin(raw: bytes) -> FitJob | None:
    try:
        return FitJob.from_schema(FitIn.model_validate_json(raw))
    except pydantic.ValidationError:
        return None


def assert_same(fast: FitJob | None, slow: FitJob | None) -> None:
    """The fast reader may leave a body to ``FitIn``, never take one ``FitIn`` refuses."""
    if fast is None:
        return
    assert slow is not None, "the fast reader took a body FitIn refuses"
    assert np.array_equal(fast.points, slow.points)
    assert fast.points.dtype == np.float64 and fast.points.shape == slow.points.shape
    assert fast.grid == slow.grid
    assert fast.canonical is slow.canonical


@settings(max_examples=400, deadline=None)
@given(BODY)
def test_never_takes_what_fitin_refuses(body: dict[str, Any]) -> None:
    raw = json.dumps(body).encode()
    assert_same(fit_job_from_json(raw), by_fitin(raw))


@settings(max_examples=200, deadline=None)
@given(st.lists(st.lists(NUMBER, min_size=2, max_size=2), min_size=1, max_size=50))
def test_takes_every_plain_body(points: list[list[float]]) -> None:
    raw = json.dumps({"points": points, "grid": {"cell": 0.1}, "canonical": True}).encode()
    fast, slow = fit_job_from_json(raw), by_fitin(raw)
    in_range = all(abs(v) <= COORD_LIMIT for p in points for v in p)
    assert (slow is not None) == in_range
    assert (fast is not None) == in_range
    assert_same(fast, slow)


@pytest.mark.parametrize(
    "raw",
    [
        b'{"points": [[true, 1.0], [0, 0], [1, 1], [2, 2]]}',
        b'{"points": [["1.5", 1.0], [0, 0], [1, 1], [2, 2]]}',
        b'{"points": [[1e400, 1.0], [0, 0], [1, 1], [2, 2]]}',
        b'{"points": [[1, 2, 3], [0, 0], [1, 1], [2, 2]]}',
        b'{"points": [[0, 0]], "canonical": 1}',
        b'{"points": [[0, 0]], "grid": null}',
        b'{"points": [[0, 0]], "extra": 1}',
        b'{"points": []}',
        b'{"points": [[0, 0]]',
        b"[]",
        b"",
    ],
)
def test_leaves_the_doubtful_to_fitin(raw: bytes) -> None:
    assert fit_job_from_json(raw) is None
