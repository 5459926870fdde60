"""Floor plans as a service: the built-in plans (read-only) beside the user's, in the store.

Every write is validated with :meth:`core.floorplan.FloorPlan.from_dict` first; what is stored
is the plan's canonical JSON (``FloorPlan.to_dict``), so what comes back is what core accepted.
Built-in ids are the file stems of ``core/plans`` (``empty_room``, ``paper_floor``, …); user
plans get ids ``plan-<12 hex digits>``, so the two never collide.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from core.floorplan import FloorPlan, builtin_plans
from core.robot import ROBOT_RADIUS
from core.world import World
from server.convert import plan_from_schema, plan_from_stored, plan_to_schema
from server.errors import Conflict, NotFound, problems_error, quoted_id
from server.schemas import FloorPlanIn, PlanOut, PlanSummary
from server.settings import Settings
from server.store import PlanStore, StoredPlan, StoreFull


class PlanService:
    """Plans by id: list, read, create, replace, delete."""

    def __init__(self, store: PlanStore, settings: Settings) -> None:
        self.store = store
        self.max_rooms = settings.max_plan_rooms
        self.max_plans = settings.max_plans
        self.builtins: dict[str, FloorPlan] = builtin_plans()

    # ---- reading ----------------------------------------------------------------------------

    def summaries(self) -> list[PlanSummary]:
        """Built-in plans first (by id), then the user's (oldest first)."""
        out = [_summary(pid, plan, builtin=True) for pid, plan in self.builtins.items()]
        for row in self.store.list():
            out.append(_summary(row.id, plan_from_stored(row.data), revision=row.revision))
        return out

    def get(self, plan_id: str) -> PlanOut:
        if plan_id in self.builtins:
            return _record(plan_id, self.builtins[plan_id], builtin=True)
        row = self._row(plan_id)
        return _record(row.id, plan_from_stored(row.data), revision=row.revision)

    def resolve(self, plan_id: str) -> FloorPlan:
        """The plan behind an id (for a new session)."""
        if plan_id in self.builtins:
            return self.builtins[plan_id]
        return plan_from_stored(self._row(plan_id).data)

    def validate(self, body: FloorPlanIn, where: Sequence[str | int] | None = None) -> FloorPlan:
        """The plan of a request body, or a 422 listing every problem.

        Plans over ``max_plan_rooms`` rooms are refused too (this service's limit, below
        core's), and so is a start where the robot does not fit: every session explores with
        a robot of radius :data:`~core.robot.ROBOT_RADIUS`, so no session could start there.
        """
        where = list(where or ["body"])
        if len(body.rooms) > self.max_rooms:
            raise problems_error(
                [
                    f"rooms: {len(body.rooms)} rooms, more than this service's limit of "
                    f"{self.max_rooms} (ROOMGRAPH_MAX_PLAN_ROOMS)"
                ],
                where,
                "invalid floor plan: too many rooms",
            )
        plan = plan_from_schema(body, where)
        problem = start_problem(plan)
        if problem is not None:
            raise problems_error([problem], where, "invalid floor plan: no room for the robot")
        return plan

    def _row(self, plan_id: str) -> StoredPlan:
        row = self.store.get(plan_id)
        if row is None:
            raise NotFound(f"no plan {quoted_id(plan_id)}; GET /plans lists them")
        return row

    # ---- writing ----------------------------------------------------------------------------

    def create(self, body: FloorPlanIn) -> PlanOut:
        plan = self.validate(body)
        try:
            row = self.store.create(plan.to_dict(), self.max_plans)
        except StoreFull as exc:
            raise Conflict(f"{exc} (ROOMGRAPH_MAX_PLANS); delete some first") from None
        return _record(row.id, plan, revision=row.revision)

    def replace(self, plan_id: str, body: FloorPlanIn) -> PlanOut:
        self._writable(plan_id)
        plan = self.validate(body)
        row = self.store.replace(plan_id, plan.to_dict())
        if row is None:
            raise NotFound(f"no plan {quoted_id(plan_id)}; POST /plans creates one")
        return _record(row.id, plan, revision=row.revision)

    def delete(self, plan_id: str) -> None:
        self._writable(plan_id)
        if not self.store.delete(plan_id):
            raise NotFound(f"no plan {quoted_id(plan_id)}")

    def _writable(self, plan_id: str) -> None:
        if plan_id in self.builtins:
            raise Conflict(
                f"plan {plan_id!r} is built in and read-only; POST /plans a copy to change it"
            )


def start_problem(plan: FloorPlan, radius: float = ROBOT_RADIUS) -> str | None:
    """Why a robot of ``radius`` [m] cannot stand at ``plan``'s start, or None if it can.

    A valid plan's start lies inside a room and off the obstacles (SPEC §2), so what stops the
    robot is a wall or an obstacle's edge nearer than its radius.
    """
    start = plan.start
    world = World.from_plan(plan)
    if not world.collides(start, radius):
        return None
    gap = math.floor(world.clearance(start.x, start.y) * 1000) / 1000  # never rounded up
    return (
        f"start: a robot of radius {radius} m does not fit at ({start.x:g}, {start.y:g}): "
        f"the nearest wall or obstacle edge is {gap:.3f} m from it; move the start at least "
        f"{radius} m from every wall and obstacle"
    )


def _summary(
    plan_id: str, plan: FloorPlan, builtin: bool = False, revision: int = 1
) -> PlanSummary:
    return PlanSummary(
        id=plan_id,
        name=plan.name,
        builtin=builtin,
        rooms=len(plan.rooms),
        doors=len(plan.doors),
        revision=revision,
    )


def _record(plan_id: str, plan: FloorPlan, builtin: bool = False, revision: int = 1) -> PlanOut:
    summary = _summary(plan_id, plan, builtin, revision)
    return PlanOut(**summary.model_dump(), plan=plan_to_schema(plan))
