"""``/maps``: the occupancy-map worlds of the service's maps folder (SPEC §3), read-only."""

from __future__ import annotations

import asyncio
from typing import Annotated

from fastapi import APIRouter, Path

from server.deps import MapsDep
from server.routing import FastJSONRoute
from server.schemas import ErrorOut, WorldMapOut, WorldMapSummary

router = APIRouter(
    route_class=FastJSONRoute,
    prefix="/maps",
    tags=["maps"],
    responses={404: {"model": ErrorOut, "description": "No such map"}},
)

MapId = Annotated[str, Path(description="a map id: map-<file stem>")]


@router.get("", summary="List occupancy-map worlds")
async def list_world_maps(maps: MapsDep) -> list[WorldMapSummary]:
    """The ``map_server`` YAML files of the folder the service was started with
    (``--maps``, ``ROOMGRAPH_MAPS``), by file name; empty without one. Explore one with
    ``POST /sessions {"plan": "<map id>"}``."""
    return maps.summaries()


@router.get(
    "/{map_id}",
    summary="One occupancy-map world",
    responses={422: {"model": ErrorOut, "description": "The map file does not load"}},
)
async def get_world_map(map_id: MapId, maps: MapsDep) -> WorldMapOut:
    """Its size, start pose, truth counts and wall segments (world frame, metres): what the
    simulator runs in. Loaded on first use (a fraction of a second for a building floor)."""
    return await asyncio.to_thread(maps.get, map_id)
