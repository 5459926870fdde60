"""The wire format: pydantic models of every request and response body.

These mirror, but are not, the domain types of :mod:`core`; :mod:`server.convert` is the one
place that turns one into the other. Units are SI (m, rad) unless a field name says otherwise
(``*_deg``); every number is finite (JSON never carries NaN or infinity).
"""

from __future__ import annotations

import math
from typing import Annotated, Any, Literal

from pydantic import BaseModel, ConfigDict, Field, model_validator

from core import floorplan
from core.events import EventKind

#: Bounds on fit coordinates and lengths a client may send [m]: 100 km, far beyond any
#: building, small enough that no arithmetic on them overflows.
COORD_LIMIT = 1e5

# Floor-plan numbers follow core's own limits, so a plan the schema accepts is refused, if at
# all, only for breaking a rule of SPEC §2 (with the rule's message).
PlanCoord = Annotated[
    float, Field(ge=-floorplan.MAX_COORD, le=floorplan.MAX_COORD, description="[m]")
]
PlanLength = Annotated[
    float, Field(ge=floorplan.MIN_LENGTH, le=floorplan.MAX_COORD, description="[m], at least 1 mm")
]
PlanAngle = Annotated[
    float,
    Field(gt=-math.pi, le=math.pi, description="[rad] in (−π, π], counter-clockwise from +x"),
]
Name = Annotated[str, Field(min_length=1, max_length=floorplan.MAX_NAME_LENGTH)]
Ident = Annotated[
    str,
    Field(
        min_length=1,
        max_length=floorplan.MAX_ID_LENGTH,
        description="an identifier, unique in its list",
    ),
]


class Wire(BaseModel):
    """Base of the request bodies: strict types (no ``"1"`` for 1, no ``false`` for 0), no
    unknown fields, no non-finite numbers."""

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False, strict=True)


class Out(BaseModel):
    """Base of the response bodies."""

    model_config = ConfigDict(allow_inf_nan=False)


# --------------------------------------------------------------------------------------------
# Errors and health


class ErrorItem(BaseModel):
    """One problem: where it is (``loc``, a JSON path as a list) and what it is (``msg``)."""

    model_config = ConfigDict(extra="allow")

    loc: list[str | int] = Field(description='path to the bad value, e.g. ["body", "rooms", 0]')
    msg: str = Field(description="what is wrong, as a sentence")
    type: str = Field(description="a machine-readable kind of problem")


class ErrorOut(BaseModel):
    """Every 4xx answer: a sentence, or a list of problems each with its location."""

    detail: str | list[ErrorItem]


class Health(Out):
    status: Literal["ok"]
    version: str
    sessions: int = Field(description="live exploration sessions")


# --------------------------------------------------------------------------------------------
# POST /fit


Coord = Annotated[float, Field(ge=-COORD_LIMIT, le=COORD_LIMIT, description="[m]")]
PointXY = Annotated[list[Coord], Field(min_length=2, max_length=2, description="[x, y] [m]")]


class GridIn(Wire):
    """The Hough discretisation (SPEC §4); sizes left out span 4 cells to the points' extent."""

    cell: float = Field(default=0.05, ge=1e-4, le=1e3, description="cell size s [m]")
    theta_step_deg: float = Field(
        default=1.0, ge=1e-3, le=360.0, description="orientation step [deg]"
    )
    theta_max_deg: float = Field(default=90.0, gt=0, le=360.0, description="orientation span [deg]")
    width_min: float | None = Field(default=None, gt=0, le=COORD_LIMIT, description="[m]")
    width_max: float | None = Field(default=None, gt=0, le=COORD_LIMIT, description="[m]")
    width_step: float | None = Field(
        default=None, gt=0, le=COORD_LIMIT, description="[m], one cell"
    )
    height_min: float | None = Field(default=None, gt=0, le=COORD_LIMIT, description="[m]")
    height_max: float | None = Field(default=None, gt=0, le=COORD_LIMIT, description="[m]")
    height_step: float | None = Field(
        default=None, gt=0, le=COORD_LIMIT, description="[m], one cell"
    )
    band: int = Field(default=0, ge=0, le=1000, description="side tolerance [cells]; 0 is exact")


class GridOut(Out):
    """The grid the fit searched, every field filled in."""

    cell: float
    theta_step_deg: float
    theta_max_deg: float
    width_min: float
    width_max: float
    width_step: float
    height_min: float
    height_max: float
    height_step: float
    band: int


class FitIn(Wire):
    points: list[PointXY] = Field(description="(x, y) pairs [m]; at least 4")
    grid: GridIn = Field(default_factory=GridIn)
    canonical: bool = Field(default=False, description="report theta in (-45°, 45°], sides swapped")


class FitOut(Out):
    """The rectangle with the most votes (SPEC §4)."""

    x: float = Field(description="centre [m]")
    y: float = Field(description="centre [m]")
    theta: float = Field(description="orientation of the width axis [rad]")
    width: float = Field(description="side along theta [m]")
    height: float = Field(description="side across theta [m]")
    votes: int
    side_votes: list[int] = Field(description="votes of the left, right, bottom and top sides")
    points: int = Field(description="points fitted")
    grid: GridOut


# --------------------------------------------------------------------------------------------
# Floor plans (SPEC §2)


class RoomIn(Wire):
    """The free interior of a rectangle: centre, sides along its own axes, orientation."""

    id: Ident
    x: PlanCoord
    y: PlanCoord
    width: PlanLength
    height: PlanLength
    theta: PlanAngle = 0.0


class DoorIn(Wire):
    """An opening of ``width`` centred at (x, y) in the walls of the two rooms it joins."""

    id: Ident
    between: list[Ident] = Field(
        min_length=2, max_length=2, description="the ids of the two rooms joined"
    )
    x: PlanCoord
    y: PlanCoord
    width: PlanLength


class ObstacleIn(Wire):
    """A solid box inside a room."""

    x: PlanCoord
    y: PlanCoord
    width: PlanLength
    height: PlanLength
    theta: PlanAngle = 0.0


class PoseIn(Wire):
    x: PlanCoord
    y: PlanCoord
    theta: PlanAngle = 0.0


class FloorPlanIn(Wire):
    """A floor plan, ``roomgraph.floorplan/1`` (SPEC §2)."""

    format: Literal["roomgraph.floorplan/1"]
    name: Name
    rooms: list[RoomIn] = Field(min_length=1, max_length=floorplan.MAX_ROOMS)
    doors: list[DoorIn] = Field(default_factory=list, max_length=floorplan.MAX_DOORS)
    obstacles: list[ObstacleIn] = Field(default_factory=list, max_length=floorplan.MAX_OBSTACLES)
    start: PoseIn


class PlanSummary(Out):
    id: str
    name: str
    builtin: bool = Field(description="shipped with roomgraph: read-only")
    rooms: int
    doors: int
    revision: int = Field(description="1 when created, +1 on each replacement")


class PlanOut(PlanSummary):
    plan: FloorPlanIn


# --------------------------------------------------------------------------------------------
# Occupancy-map worlds (SPEC §3)


class Pose(Out):
    x: float
    y: float
    theta: float


class WorldMapSummary(Out):
    id: str = Field(description="map-<file stem>")
    name: str
    file: str = Field(description="the YAML file, in the service's maps folder")


class WorldMapOut(WorldMapSummary):
    """An occupancy-map world as the simulator sees it (world frame, metres)."""

    resolution: float = Field(description="[m/pixel]")
    width: float = Field(description="extent of the image [m]")
    height: float = Field(description="extent of the image [m]")
    origin: Pose = Field(description="pose of the lower-left pixel's corner")
    start: Pose = Field(description="where a session's robot starts")
    truth: Literal["benchmark", "none"] = Field(
        description="benchmark: rooms and doors from the ground-truth segmentation"
    )
    rooms: int = Field(description="true rooms scored (at least 4 m², filled ≥ 0.9)")
    doors: int = Field(description="true doors")
    free_area: float = Field(description="[m²]")
    walls: list[list[list[float]]] = Field(description="wall segments [[x0, y0], [x1, y1]]")


# --------------------------------------------------------------------------------------------
# Sessions


class SessionIn(Wire):
    """A new exploration. Options left out (``null``) take the explorer's defaults."""

    plan: Annotated[str, Field(min_length=1, max_length=100)] | FloorPlanIn = Field(
        description="a plan id from /plans, a map id from /maps, or a whole floor plan inline"
    )
    seed: int = Field(default=0, ge=0, le=2**63 - 1)
    anchors: bool = Field(default=True, description="anchor each new space at its entry passage")
    pose_correction: bool = Field(default=True, description="correct the pose against known walls")
    open_ends: bool = Field(
        default=False,
        description="take the stretches of a space's walls its sonar looked through for ways on",
    )
    sonar_noise: float | None = Field(default=None, ge=0, le=0.5, description="range noise, σ/r")
    multipath: float | None = Field(
        default=None, ge=0, le=1, description="phantom-echo probability"
    )
    odometry_noise: float | None = Field(
        default=None, ge=0, le=10, description="scale on the odometry error model (0: perfect)"
    )
    max_events: int | None = Field(default=None, ge=1, le=10_000_000, description="stop after this")


Status = Literal["paused", "running", "done", "failed"]


class SessionOut(Out):
    id: str
    plan: str = Field(description='the plan id, or "inline"')
    plan_name: str
    status: Status
    rate: float | None = Field(description="events/s while running; null: flat out")
    next_seq: int = Field(description="sequence number of the next event")
    generation: int = Field(description="resets so far")
    options: dict[str, Any] = Field(description="the explorer's options, defaults filled in")
    error: str | None = Field(description="why the explorer failed (status failed), else null")


class SessionState(SessionOut):
    snapshot: dict[str, Any] = Field(
        description="the explorer's state: phase, true/odometry/corrected poses, counters, map"
    )


class EventOut(Out):
    seq: int
    kind: EventKind
    data: dict[str, Any]


class StepIn(Wire):
    """Advance by ``events`` (default 1) or ``until`` the end of the current space."""

    events: int | None = Field(default=None, ge=1)
    until: Literal["space"] | None = Field(
        default=None,
        description="space: step until the explorer moves on from the space it is in (the "
        "next phase event naming another space) or finishes; bounded by max_step_events",
    )

    @model_validator(mode="after")
    def _one_of(self) -> StepIn:
        if self.events is not None and self.until is not None:
            raise ValueError("give either events or until, not both")
        return self


class StepOut(Out):
    session: SessionOut
    events: list[EventOut] = Field(description="the events produced, in order")


class RunIn(Wire):
    rate: float | None = Field(default=None, gt=0, description="events per second; null: flat out")


# --------------------------------------------------------------------------------------------
# Maps (SPEC §5)


class MapRoom(Out):
    model_config = ConfigDict(extra="allow", allow_inf_nan=False)

    id: int
    x: float
    y: float
    width: float
    height: float
    theta: float
    votes: int
    points: int


class MapPassage(Out):
    model_config = ConfigDict(extra="allow", allow_inf_nan=False, populate_by_name=True)

    id: int
    from_: int = Field(alias="from")
    to: int | None = Field(description="null: found but not explored yet")
    wall: Literal["top", "bottom", "left", "right"]
    offset: float
    width: float
    x: float
    y: float


class MapOut(Out):
    """The hybrid map M = <A, P> (SPEC §5), in the map frame."""

    model_config = ConfigDict(extra="allow", allow_inf_nan=False)

    format: Literal["roomgraph.map/1"]
    rooms: list[MapRoom]
    passages: list[MapPassage]
    map_to_world: Pose
    options: dict[str, Any]


class NodeLinkOut(Out):
    """networkx node-link JSON of the room graph (``?format=node-link``)."""

    directed: bool
    multigraph: bool
    graph: dict[str, Any]
    nodes: list[dict[str, Any]]
    edges: list[dict[str, Any]]
