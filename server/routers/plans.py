"""``/plans``: floor plans (SPEC §2), built-in and stored."""

from __future__ import annotations

from typing import Annotated, Any

from fastapi import APIRouter, Path, Response, status

from server.deps import PlansDep
from server.routing import FastJSONRoute
from server.schemas import ErrorOut, FloorPlanIn, PlanOut, PlanSummary

router = APIRouter(
    route_class=FastJSONRoute,
    prefix="/plans",
    tags=["plans"],
    responses={404: {"model": ErrorOut, "description": "No such plan"}},
)

PlanId = Annotated[str, Path(description="a plan id: a built-in name or plan-<hex>")]
READ_ONLY: dict[int | str, dict[str, Any]] = {
    409: {"model": ErrorOut, "description": "A built-in plan, or the store is full"}
}


@router.get("", summary="List plans")
def list_plans(plans: PlansDep) -> list[PlanSummary]:
    """Every plan: the built-in ones (read-only) first, then the stored ones, oldest first."""
    return plans.summaries()


@router.post("", status_code=status.HTTP_201_CREATED, summary="Create a plan", responses=READ_ONLY)
def create_plan(body: FloorPlanIn, plans: PlansDep, response: Response) -> PlanOut:
    """Validate and store a new plan; answered with its ``id`` (and its URL in ``Location``).

    A plan that breaks any rule of SPEC §2 gets 422 listing every problem, each with its JSON
    path in ``loc`` and its sentence in ``msg``.
    """
    created = plans.create(body)
    response.headers["Location"] = f"/plans/{created.id}"
    return created


@router.get("/{plan_id}", summary="Read a plan")
def get_plan(plan_id: PlanId, plans: PlansDep) -> PlanOut:
    return plans.get(plan_id)


@router.put("/{plan_id}", summary="Replace a plan", responses=READ_ONLY)
def replace_plan(plan_id: PlanId, body: FloorPlanIn, plans: PlansDep) -> PlanOut:
    """Replace a stored plan (validated like a new one); built-in plans are read-only (409)."""
    return plans.replace(plan_id, body)


@router.delete(
    "/{plan_id}",
    status_code=status.HTTP_204_NO_CONTENT,
    summary="Delete a plan",
    responses=READ_ONLY,
)
def delete_plan(plan_id: PlanId, plans: PlansDep) -> None:
    """Remove a stored plan; sessions already made from it keep their copy."""
    plans.delete(plan_id)
