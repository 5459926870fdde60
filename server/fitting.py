"""``POST /fit`` as a service: bounded, off the event loop, never stuck behind a slow fit.

Fits run on a pool of their own with ``fit_concurrency`` threads (the compiled search releases
the GIL, so they run in parallel and leave the event loop free). A fit that searches longer
than ``fit_seconds`` is answered 422; its thread cannot be interrupted and finishes in the
background, holding its slot until then. When every slot stays busy for ``fit_seconds`` a new
request gets 429.
"""

from __future__ import annotations

import asyncio
import time
from concurrent.futures import ThreadPoolExecutor
from typing import NamedTuple

import numpy as np
import numpy.typing as npt

from core.hough import HoughGrid, RectangleFit, fit_rectangle, warm_up
from server.convert import FitJob, fit_to_schema, grid_from_schema
from server.errors import TooLarge, TooMany, Unprocessable
from server.schemas import FitOut
from server.settings import Settings


class Timed(NamedTuple):
    """A fit and the time its search took on the worker thread [s]."""

    fit: RectangleFit
    seconds: float


def _timed_fit(points: npt.NDArray[np.float64], grid: HoughGrid) -> Timed:
    start = time.perf_counter()
    fit = fit_rectangle(points, grid)
    return Timed(fit, time.perf_counter() - start)


class Fitter:
    """The fitting pool of one app (created and closed by its lifespan)."""

    def __init__(self, settings: Settings) -> None:
        self.max_points = settings.max_fit_points
        self.seconds = settings.fit_seconds
        self.slots = settings.fit_concurrency
        self._pool = ThreadPoolExecutor(self.slots, thread_name_prefix="roomgraph-fit")
        self._free = asyncio.Semaphore(self.slots)

    async def warm_up(self) -> None:
        """Compile the search before the first request needs it."""
        await asyncio.get_running_loop().run_in_executor(self._pool, warm_up)

    def close(self) -> None:
        self._pool.shutdown(wait=False, cancel_futures=True)

    def _finished(self, search: asyncio.Future[Timed]) -> None:
        self._free.release()
        if not search.cancelled():
            search.exception()  # retrieved: a fit nobody waits for any more may still fail

    async def fit(self, job: FitJob) -> tuple[FitOut, float]:
        """The best rectangle for ``job``, and the seconds its search took.

        Raises
        ------
        TooLarge
            More points than ``max_fit_points``.
        ValueError, Unprocessable
            Points or grid refused by core, or a search longer than ``fit_seconds``.
        TooMany
            Every slot busy for ``fit_seconds``.
        """
        points = job.points
        if len(points) > self.max_points:
            raise TooLarge(
                f"points: {len(points)} points, more than the limit of {self.max_points} "
                "(ROOMGRAPH_MAX_FIT_POINTS)"
            )
        grid = grid_from_schema(job.grid, points)
        if self._free.locked():  # the common case, a free slot, costs no timer
            try:
                await asyncio.wait_for(self._free.acquire(), self.seconds)
            except TimeoutError:
                raise TooMany(
                    f"all {self.slots} fitter slots stayed busy for {self.seconds:g} s; retry later"
                ) from None
        else:
            await self._free.acquire()
        loop = asyncio.get_running_loop()
        search = loop.run_in_executor(self._pool, _timed_fit, points, grid)
        search.add_done_callback(self._finished)
        # asyncio.wait leaves the search running past the timeout (it holds its slot till done).
        done, _ = await asyncio.wait({search}, timeout=self.seconds)
        if not done:
            raise Unprocessable(
                f"the search ran for more than {self.seconds:g} s (ROOMGRAPH_FIT_SECONDS): "
                f"these {len(points)} points outline no rectangle clearly enough; use fewer "
                "points, a coarser cell or theta step, or narrower size ranges"
            )
        fit, seconds = search.result()
        if job.canonical:
            fit = fit.canonical()
        return fit_to_schema(fit, grid), seconds
