"""Occupancy-map worlds as a service: the ``map_server`` YAML files of one folder (SPEC §3).

The folder (``Settings.maps``) is read once at start-up; each YAML file in it (not in its
subfolders) is a map with the id ``map-<file stem>``. A map is loaded, with its walls, start
pose and truth (:class:`core.scenario.Scenario`), the first time someone reads or explores
it, and the last few loaded are kept. The files are never written.
"""

from __future__ import annotations

import asyncio
import collections
import os
import threading
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from core.scenario import Scenario, is_map_file
from server.errors import NotFound, Unprocessable, quoted_id
from server.plans import PlanService
from server.schemas import FloorPlanIn, Pose, WorldMapOut, WorldMapSummary

MAP_PREFIX = "map-"
#: Maps kept loaded (a large floor's world is a few MB).
CACHED_MAPS = 4


class MapLibrary:
    """The maps of one folder, by id; no folder: no maps."""

    def __init__(self, folder: Path | None, cached: int = CACHED_MAPS) -> None:
        """
        Raises
        ------
        ValueError
            ``folder`` is given but is not a folder.
        """
        self.folder = folder
        self.files: dict[str, Path] = {}
        if folder is not None:
            if not folder.is_dir():
                raise ValueError(f"maps folder {folder}: not a folder (ROOMGRAPH_MAPS)")
            for path in sorted(folder.iterdir()):
                if path.is_file() and is_map_file(path):
                    self.files[MAP_PREFIX + path.stem] = path
        self._cached = cached
        self._loaded: collections.OrderedDict[str, Scenario] = collections.OrderedDict()
        self._lock = threading.Lock()

    def knows(self, map_id: str) -> bool:
        return map_id in self.files

    def summaries(self) -> list[WorldMapSummary]:
        return [WorldMapSummary(id=i, name=p.stem, file=p.name) for i, p in self.files.items()]

    def resolve(self, map_id: str) -> Scenario:
        """The world of a map, loaded on first use (blocking: call it off the event loop).

        Raises
        ------
        NotFound
            No such map.
        Unprocessable
            The file does not load (the message names the file and the problem).
        """
        path = self.files.get(map_id)
        if path is None:
            raise NotFound(f"no map {quoted_id(map_id)}; GET /maps lists them")
        with self._lock:
            scenario = self._loaded.get(map_id)
            if scenario is not None:
                self._loaded.move_to_end(map_id)
                return scenario
        try:
            scenario = Scenario.from_map(path)
        except (ValueError, OSError) as exc:
            # Named by its file in the maps folder: where that folder is on the server is
            # the server's business.
            reason = str(exc).replace(f"{path.parent}{os.sep}", "")
            raise Unprocessable(f"map {map_id!r} does not load: {reason}") from None
        with self._lock:
            self._loaded[map_id] = scenario
            while len(self._loaded) > self._cached:
                self._loaded.popitem(last=False)
        return scenario

    def get(self, map_id: str) -> WorldMapOut:
        """A map's description, walls included (blocking, as :meth:`resolve`)."""
        scenario = self.resolve(map_id)
        occ = scenario.occupancy
        assert occ is not None  # a map's scenario always has its occupancy map
        h, w = occ.shape
        truth = scenario.truth
        return WorldMapOut(
            id=map_id,
            name=self.files[map_id].stem,
            file=self.files[map_id].name,
            resolution=occ.resolution,
            width=w * occ.resolution,
            height=h * occ.resolution,
            origin=Pose(**occ.origin.to_dict()),
            start=Pose(**scenario.start.to_dict()),
            truth="benchmark" if truth is not None else "none",
            rooms=truth.n_rooms if truth is not None else 0,
            doors=truth.n_doors if truth is not None else 0,
            free_area=scenario.floor_area,
            walls=np.round(scenario.world.segments, 3).tolist(),
        )


async def resolve_world(
    plan: str | FloorPlanIn,
    plans: PlanService,
    maps: MapLibrary,
    where: Sequence[str | int],
) -> tuple[str, Scenario]:
    """The id (``"inline"`` for a plan given whole) and the world a session explores.

    ``plan`` is a map id, a plan id or a floor plan, validated with its problems located under
    ``where``. Loading a map and building a plan's walls run off the event loop.

    Raises
    ------
    NotFound, Unprocessable, ApiError
        No such map or plan, a map that does not load, an invalid plan.
    """
    if isinstance(plan, str) and maps.knows(plan):
        return plan, await asyncio.to_thread(maps.resolve, plan)
    if isinstance(plan, str) and plan.startswith(MAP_PREFIX):
        raise NotFound(f"no map {quoted_id(plan)}; GET /maps lists them")
    if isinstance(plan, str):
        plan_id, floor = plan, plans.resolve(plan)
    else:
        plan_id, floor = "inline", plans.validate(plan, where)
    return plan_id, await asyncio.to_thread(Scenario.from_plan, floor)
