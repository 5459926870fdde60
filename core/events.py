"""The exploration's event stream: what the service streams and the viewer draws.

The explorer is a sequence of these, stepped one at a time. Each carries a sequence number
(0, 1, 2, … within one exploration), a kind and a JSON-ready payload (SI units, map or world
frame as named in the payload; never NaN or infinity, "no echo" is ``None``).

A payload may be given as a function that builds it: the explorer fires its sonars thousands
of times per floor, and a run that only wants the map need not turn every firing into
JSON-ready lists. The function runs on the first read of :attr:`Event.data`, once; it must
capture what it reports when the event is made.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, Literal

EventKind = Literal[
    "pose",  # the robot moved: true (world), odometry (odom) and corrected (map) poses
    "readings",  # a batch of sonar readings taken at one pose
    "room_fitted",  # a space's rectangle was fitted or refitted
    "passage_found",  # a passage was found on a wall of the current space
    "pose_corrected",  # the pose was recomputed against the space's walls
    "phase",  # the exploration entered a new phase (scan, follow walls, traverse, …)
    "room_merged",  # a space was found to be one mapped before, and taken for it
    "done",  # nothing left to explore
]

EVENT_KINDS: tuple[EventKind, ...] = (
    "pose",
    "readings",
    "room_fitted",
    "passage_found",
    "pose_corrected",
    "phase",
    "room_merged",
    "done",
)


class Event:
    """One step of the exploration: a sequence number, a kind and a JSON-ready payload.

    Parameters
    ----------
    seq : int
    kind : EventKind
    data : dict, or a function of no arguments returning it (built on first read)
    """

    __slots__ = ("_data", "kind", "seq")

    def __init__(
        self, seq: int, kind: EventKind, data: dict[str, Any] | Callable[[], dict[str, Any]]
    ) -> None:
        self.seq = seq
        self.kind = kind
        self._data = data

    @property
    def data(self) -> dict[str, Any]:
        """The payload (built now if it was given as a function)."""
        data = self._data
        if not isinstance(data, dict):
            data = self._data = data()
        return data

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Event):
            return NotImplemented
        return (self.seq, self.kind, self.data) == (other.seq, other.kind, other.data)

    __hash__ = None  # type: ignore[assignment]  # a payload is a dict: unhashable, as before

    def __repr__(self) -> str:
        return f"Event(seq={self.seq!r}, kind={self.kind!r}, data={self.data!r})"

    def __reduce__(self) -> tuple[type[Event], tuple[int, EventKind, dict[str, Any]]]:
        return (Event, (self.seq, self.kind, self.data))

    def to_dict(self) -> dict[str, Any]:
        """``{"seq": …, "kind": …, "data": {…}}``, ready for JSON."""
        return {"seq": self.seq, "kind": self.kind, "data": self.data}
