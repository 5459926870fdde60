"""``POST /fit``: the Hough rectangle fit of SPEC §4 over HTTP."""

from __future__ import annotations

from fastapi import APIRouter, Response

from server.deps import FitterDep
from server.routing import FastJSONRoute
from server.schemas import ErrorOut, FitIn, FitOut

router = APIRouter(route_class=FastJSONRoute, tags=["fit"])


@router.post(
    "/fit",
    summary="Fit a rectangle to points",
    responses={429: {"model": ErrorOut, "description": "Every fitter slot is busy"}},
)
async def fit(body: FitIn, fitter: FitterDep, response: Response) -> FitOut:
    """The rectangle with the most votes in the generalized Hough accumulator (SPEC §4).

    Exact for ``band = 0``. ``grid`` sizes left out span 4 cells up to the points' extent.
    413 beyond ``max_fit_points`` points; 422 for a grid core refuses (the message names the
    field) or a search that runs longer than ``fit_seconds``; 429 when the fitter is busy.
    The ``Server-Timing`` header gives the search's own time (``fit;dur=``, in ms), so a
    client can tell it from what the request cost around it.
    """
    out, seconds = await fitter.fit(body)
    response.headers["Server-Timing"] = f"fit;dur={seconds * 1e3:.3f}"
    return out
