"""``POST /fit``: the Hough rectangle fit of SPEC §4 over HTTP.

The hot path of the service, so a body that is plainly right skips FastAPI's validation: its
route reads the points straight into numpy (:func:`server.convert.fit_job_from_json`). Any
other body takes the documented way through ``FitIn``, which answers exactly what is wrong.
Both end in the same fit and the same response.
"""

from __future__ import annotations

from collections.abc import Callable, Coroutine
from typing import Any

from fastapi import APIRouter, Request, Response
from fastapi.routing import APIRoute

from server.convert import FitJob, fit_job_from_json
from server.deps import FitterDep
from server.fitting import Fitter
from server.routing import FastJSONRequest
from server.schemas import ErrorOut, FitIn, FitOut


async def answer(fitter: Fitter, job: FitJob) -> Response:
    """The fit as JSON, with its search time in ``Server-Timing`` (``fit;dur=``, in ms)."""
    out, seconds = await fitter.fit(job)
    return Response(
        out.model_dump_json(),
        media_type="application/json",
        headers={"Server-Timing": f"fit;dur={seconds * 1e3:.3f}"},
    )


class FitRoute(APIRoute):
    """The route of ``POST /fit``: a body :func:`fit_job_from_json` takes is answered at
    once; any other goes to FastAPI's handler (validation through ``FitIn``)."""

    def get_route_handler(self) -> Callable[[Request], Coroutine[Any, Any, Response]]:
        standard = super().get_route_handler()

        async def handle(request: Request) -> Response:
            request = FastJSONRequest(request.scope, request.receive)
            job = fit_job_from_json(await request.body())
            if job is None:
                return await standard(request)
            fitter: Fitter = request.app.state.fitter
            return await answer(fitter, job)

        return handle


router = APIRouter(route_class=FitRoute, tags=["fit"])


@router.post(
    "/fit",
    summary="Fit a rectangle to points",
    response_model=FitOut,
    responses={429: {"model": ErrorOut, "description": "Every fitter slot is busy"}},
)
async def fit(body: FitIn, fitter: FitterDep) -> Response:
    """The rectangle with the most votes in the generalized Hough accumulator (SPEC §4).

    Exact for ``band = 0``. ``grid`` sizes left out span 4 cells up to the points' extent.
    413 beyond ``max_fit_points`` points; 422 for a grid core refuses (the message names the
    field) or a search that runs longer than ``fit_seconds``; 429 when the fitter is busy.
    The ``Server-Timing`` header gives the search's own time (``fit;dur=``, in ms), so a
    client can tell it from what the request cost around it.
    """
    return await answer(fitter, FitJob.from_schema(body))
