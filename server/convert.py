"""Conversions between the wire schemas (:mod:`server.schemas`) and the domain (:mod:`core`).

The one place where a request body becomes a core value and a core value becomes a response
body. Core refuses what breaks its rules with ``ValueError`` (``PlanError`` for plans); these
functions let it through for the error handlers, adding where in the body it happened.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from typing import Any, NamedTuple

import numpy as np
import numpy.typing as npt
import pydantic
import pydantic_core

from core.events import Event
from core.floorplan import FloorPlan, PlanError
from core.hough import HoughGrid, RectangleFit, grid_for
from server.errors import Unprocessable, problems_error
from server.routing import duplicate_key_path
from server.schemas import COORD_LIMIT, EventOut, FitIn, FitOut, FloorPlanIn, GridIn, GridOut

# --------------------------------------------------------------------------------------------
# Floor plans


def plan_from_schema(body: FloorPlanIn, where: Sequence[str | int] | None = None) -> FloorPlan:
    """Validate a plan body against SPEC §2.

    Raises
    ------
    Unprocessable
        Every rule the plan breaks, each located at ``where`` + its JSON path.
    """
    try:
        return FloorPlan.from_dict(body.model_dump(mode="json"))
    except PlanError as exc:
        n = len(exc.problems)
        summary = f"invalid floor plan: {n} problem{'s' if n != 1 else ''}"
        raise problems_error(exc.problems, where or ["body"], summary) from None


def plan_to_schema(plan: FloorPlan) -> FloorPlanIn:
    """The wire form of a plan; ``plan_from_schema(plan_to_schema(p)) == p``."""
    return FloorPlanIn.model_validate(plan.to_dict())


def plan_from_stored(data: dict[str, Any]) -> FloorPlan:
    """A plan read back from the database (written by this service, so valid)."""
    return FloorPlan.from_dict(data)


# --------------------------------------------------------------------------------------------
# The rectangle fit


class FitJob(NamedTuple):
    """A ``POST /fit`` body, read: the points as an (N, 2) array [m], the grid, ``canonical``."""

    points: npt.NDArray[np.float64]
    grid: GridIn
    canonical: bool

    @classmethod
    def from_schema(cls, body: FitIn) -> FitJob:
        return cls(points_from_schema(body.points), body.grid, body.canonical)


_FIT_KEYS = frozenset(FitIn.model_fields)
_NUMBERS = frozenset((float, int))


def fit_job_from_json(raw: bytes) -> FitJob | None:
    """A ``POST /fit`` body read straight into numpy, or None for any body it does not take.

    A body that is plainly right (a JSON object of known keys, none twice; points a list of
    pairs of numbers, finite and within ``COORD_LIMIT``; a grid ``GridIn`` takes;
    ``canonical`` a boolean) gives what ``FitIn`` would give, in a third of the time: the
    points never become pydantic values. Everything else is None, for ``FitIn`` to validate
    and to say precisely what is wrong and where.
    """
    try:
        data = pydantic_core.from_json(raw)
    except ValueError:
        return None
    if (
        type(data) is not dict
        or not data.keys() <= _FIT_KEYS
        or duplicate_key_path(raw, data) is not None
    ):
        return None
    points = data.get("points")
    canonical = data.get("canonical", False)
    if type(points) is not list or type(canonical) is not bool:
        return None
    # strict as FitIn: lists of exactly two numbers, no booleans (``type(True) is bool``)
    if set(map(type, points)) != {list} or set(map(len, points)) != {2}:
        return None
    flat = list(itertools.chain.from_iterable(points))
    if not set(map(type, flat)) <= _NUMBERS:
        return None
    try:
        xy = np.array(flat, dtype=np.float64).reshape(-1, 2)
        grid = GridIn.model_validate(data.get("grid", {}))
    except (OverflowError, pydantic.ValidationError):
        return None
    if not np.all(np.abs(xy) <= COORD_LIMIT):  # also false for NaN
        return None
    return FitJob(xy, grid, canonical)


def points_from_schema(points: list[list[float]]) -> npt.NDArray[np.float64]:
    """(N, 2) float64 [m]; an empty list stays (0, 2) so core names the problem.

    The pairs are already validated as two numbers each, so they are read as one flat stream
    (half the time of ``np.asarray`` on a list of lists).
    """
    flat = np.fromiter(itertools.chain.from_iterable(points), np.float64, 2 * len(points))
    return flat.reshape(-1, 2)


def grid_from_schema(body: GridIn, points: npt.NDArray[np.float64]) -> HoughGrid:
    """The :class:`HoughGrid` of a request; sizes left out span 4 cells to the extent.

    Raises
    ------
    ValueError
        A grid core refuses (sizes not multiples of the cell, an empty range, …).
    """
    sizes = (body.width_min, body.width_max, body.height_min, body.height_max)
    if any(v is None for v in sizes) and len(points) == 0:
        raise ValueError("need at least 4 points to fit a rectangle, got 0")
    try:
        return grid_for(
            points,
            cell=body.cell,
            theta_step_deg=body.theta_step_deg,
            theta_max_deg=body.theta_max_deg,
            width_min=body.width_min,
            width_max=body.width_max,
            width_step=body.width_step,
            height_min=body.height_min,
            height_max=body.height_max,
            height_step=body.height_step,
            band=body.band,
        )
    except (OverflowError, ArithmeticError) as exc:
        raise Unprocessable(f"grid: numbers out of range: {exc}") from None


def fit_to_schema(fit: RectangleFit, grid: HoughGrid) -> FitOut:
    numbers = (fit.x, fit.y, fit.theta, fit.width, fit.height)
    if not all(math.isfinite(v) for v in numbers):
        raise Unprocessable("the fit produced a non-finite number: the points are degenerate")
    return FitOut(
        x=fit.x,
        y=fit.y,
        theta=fit.theta,
        width=fit.width,
        height=fit.height,
        votes=fit.votes,
        side_votes=list(fit.side_votes),
        points=fit.points,
        grid=GridOut(**grid.to_dict()),
    )


# --------------------------------------------------------------------------------------------
# Events


def event_to_schema(event: Event) -> EventOut:
    return EventOut(seq=event.seq, kind=event.kind, data=event.data)


def event_to_dict(event: Event) -> dict[str, Any]:
    """``{"seq", "kind", "data"}``: the SSE ``data`` of an event."""
    return event.to_dict()
