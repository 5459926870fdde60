"""A world to explore, whatever it was made from: walls, the robot's start, the truth to score.

Worlds come from floor plans (SPEC §2, built in or drawn) or from occupancy maps (SPEC §3,
real building floors). The explorer, the evaluation, the command line, the service and the
viewer all take a :class:`Scenario`, so each of them runs on both kinds alike.

:func:`load_scenario` reads one by name: a built-in plan, a floor-plan JSON file or a
``map_server`` YAML file. A map's truth comes from its ``ground_truth`` segmentation; a
furniture variant (``*_furnitures.yaml``) shares the segmentation of its plain floor, and
its truth is derived from the plain floor's occupancy, since furniture drawn into the map
is not a wall between rooms. :attr:`Scenario.truth` holds the rooms a benchmark scores
(:func:`core.occupancy.benchmark_truth`: at least 4 m², filled ≥ 0.9), :attr:`truth_all`
every room.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import numpy as np

from core.explorer import ExploreOptions, Explorer
from core.floorplan import FloorPlan, builtin_names, builtin_plan, load_plan
from core.geometry import Pose2, points_in_polygon
from core.metrics import Truth, min_area_rectangle
from core.occupancy import (
    OccupancyMap,
    benchmark_truth,
    load_occupancy,
    start_pose,
    truth_from_segmentation,
    world_from_occupancy,
)
from core.robot import ROBOT_RADIUS
from core.world import World

TruthKind = Literal["plan", "benchmark", "none"]


@dataclass(frozen=True, eq=False)
class Scenario:
    """A world ready to explore and to score.

    Attributes
    ----------
    name : str
        The plan's or the map's name.
    world : World
        Walls, reflectors and free space.
    start : Pose2
        The robot's true start pose (world frame).
    truth : Truth or None
        What a map of it is scored against (``None``: a map without ground truth).
    truth_all : Truth or None
        Every true room, also those a benchmark leaves out.
    truth_kind : "plan", "benchmark" or "none"
        Where the truth came from.
    floor_area : float, m²
        The free area of the floor.
    plan : FloorPlan or None
        The plan it was built from (``None`` for an occupancy map).
    occupancy : OccupancyMap or None
        The map it was built from (``None`` for a plan).
    start_axes : float or None, rad
        The true orientation of the room the robot starts in, from the truth of a map (the
        axes of the smallest rectangle about its room); ``None`` for a plan, whose world's
        labelled rooms say it, and for a map without ground truth.
    """

    name: str
    world: World
    start: Pose2
    truth: Truth | None
    truth_all: Truth | None
    truth_kind: TruthKind
    floor_area: float
    plan: FloorPlan | None = None
    occupancy: OccupancyMap | None = None
    start_axes: float | None = None

    def explorer(self, options: ExploreOptions | None = None) -> Explorer:
        """An exploration of this world from its start.

        The map it makes is laid on the world (``map_to_world``) with its first space on the
        true axes of the start room, as for every world whose truth says them.
        """
        return Explorer(self.world, self.start, options, name=self.name, start_axes=self.start_axes)

    def bounds(self) -> tuple[float, float, float, float]:
        """(x_min, y_min, x_max, y_max) of the walls [m] (of the rooms, for a plan)."""
        if self.plan is not None:
            return self.plan.bounds()
        ends = self.world.segments.reshape(-1, 2)
        if len(ends) == 0:
            x, y = self.start.x, self.start.y
            return x, y, x, y
        lo, hi = ends.min(axis=0), ends.max(axis=0)
        return float(lo[0]), float(lo[1]), float(hi[0]), float(hi[1])

    @classmethod
    def from_plan(cls, plan: FloorPlan) -> Scenario:
        truth = Truth.from_plan(plan)
        area = float(sum(r.area for r in plan.rooms))
        return cls(plan.name, World.from_plan(plan), plan.start, truth, truth, "plan", area, plan)

    @classmethod
    def from_map(cls, path: str | os.PathLike[str], robot_radius: float = ROBOT_RADIUS) -> Scenario:
        """The world of a ``map_server`` YAML file.

        Raises
        ------
        ValueError
            An unreadable or malformed map (the message names the file and the key).
        """
        path = Path(path)
        occ = load_occupancy(path)
        floor = world_from_occupancy(occ)
        area = float(floor.free_grid.sum()) * occ.resolution**2
        if occ.ground_truth is None:
            start = start_pose(occ, robot_radius)
            return cls(occ.name, floor, start, None, None, "none", area, occupancy=occ)
        source = _plain_floor(path, occ.ground_truth)
        truth_all = truth_from_segmentation(occ if source == path else load_occupancy(source))
        truth = benchmark_truth(truth_all)
        # A robot is set down in a room: the start is the most open spot of a scored room,
        # not of a hall or an outdoor patch the benchmark leaves out.
        start = start_pose(occ, robot_radius, within=truth.room_polygons)
        return cls(
            occ.name,
            floor,
            start,
            truth,
            truth_all,
            "benchmark",
            area,
            occupancy=occ,
            start_axes=_room_axes(truth_all, start),
        )


def is_map_file(world: str | os.PathLike[str]) -> bool:
    """Whether ``world`` names a ``map_server`` YAML file (by its suffix)."""
    return Path(world).suffix.lower() in (".yaml", ".yml")


def load_scenario(world: str, robot_radius: float = ROBOT_RADIUS) -> Scenario:
    """The world named by ``world``: a built-in plan, a floor-plan JSON or a map YAML.

    Raises
    ------
    ValueError
        No such plan or file, or a plan or map that breaks the rules (a
        :class:`~core.floorplan.PlanError` lists every problem of a plan).
    """
    if world in builtin_names():
        return Scenario.from_plan(builtin_plan(world))
    path = Path(world)
    if not path.exists():
        names = ", ".join(builtin_names())
        raise ValueError(f"{world}: no such file, and not a built-in plan ({names})")
    if is_map_file(path):
        return Scenario.from_map(path, robot_radius)
    return Scenario.from_plan(load_plan(path))


def _plain_floor(path: Path, ground_truth: Path) -> Path:
    """The YAML to derive a floor's truth from: the plain floor's, for a furniture variant
    whose segmentation is the plain floor's own."""
    stem = path.stem
    for suffix in ("_furnitures", "_furniture"):
        if not stem.endswith(suffix):
            continue
        plain = path.with_name(stem[: -len(suffix)] + path.suffix)
        if not plain.is_file():
            return path
        try:
            other = load_occupancy(plain)
        except ValueError:
            return path
        same = (
            other.ground_truth is not None
            and other.ground_truth.resolve() == ground_truth.resolve()
        )
        return plain if same else path
    return path


def _room_axes(truth: Truth, at: Pose2) -> float | None:
    """The orientation [rad] of the true room holding ``at``: its smallest rectangle's axes."""
    point = np.array([[at.x, at.y]], dtype=np.float64)
    for ring in truth.room_polygons:
        if points_in_polygon(point, ring)[0]:
            return min_area_rectangle(ring)[4]
    return None
