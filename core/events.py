"""The exploration's event stream: what the service streams and the viewer draws.

The explorer is a sequence of these, stepped one at a time. Each carries a sequence number
(0, 1, 2, … within one exploration), a kind and a JSON-ready payload (SI units, map or world
frame as named in the payload; never NaN or infinity, "no echo" is ``None``).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Literal

EventKind = Literal[
    "pose",  # the robot moved: true (world), odometry (odom) and corrected (map) poses
    "readings",  # a batch of sonar readings taken at one pose
    "room_fitted",  # a space's rectangle was fitted or refitted
    "passage_found",  # a passage was found on a wall of the current space
    "pose_corrected",  # the pose was recomputed against the space's walls
    "phase",  # the exploration entered a new phase (scan, follow walls, traverse, …)
    "done",  # nothing left to explore
]

EVENT_KINDS: tuple[EventKind, ...] = (
    "pose",
    "readings",
    "room_fitted",
    "passage_found",
    "pose_corrected",
    "phase",
    "done",
)


@dataclass(frozen=True)
class Event:
    """One step of the exploration."""

    seq: int
    kind: EventKind
    data: dict[str, Any]

    def to_dict(self) -> dict[str, Any]:
        """``{"seq": …, "kind": …, "data": {…}}``, ready for JSON."""
        return {"seq": self.seq, "kind": self.kind, "data": self.data}
