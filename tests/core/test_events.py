from __future__ import annotations

import pickle

import pytest

from core.events import Event


def test_a_payload_function_runs_once_on_first_read() -> None:
    calls = []

    def build() -> dict[str, object]:
        calls.append(1)
        return {"ranges": [1.5, None]}

    event = Event(3, "readings", build)
    assert calls == []
    assert event.data == {"ranges": [1.5, None]}
    assert event.data is event.data
    assert calls == [1]
    assert event.to_dict() == {"seq": 3, "kind": "readings", "data": {"ranges": [1.5, None]}}


def test_events_compare_pickle_and_print_by_their_payload() -> None:
    lazy = Event(0, "pose", lambda: {"distance": 0.5})
    eager = Event(0, "pose", {"distance": 0.5})
    assert lazy == eager
    assert lazy != Event(1, "pose", {"distance": 0.5})
    assert pickle.loads(pickle.dumps(lazy)) == eager
    assert repr(lazy) == "Event(seq=0, kind='pose', data={'distance': 0.5})"
    with pytest.raises(TypeError):
        hash(eager)
