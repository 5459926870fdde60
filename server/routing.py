"""The route class of every router: request bodies decoded by pydantic's JSON parser.

FastAPI decodes JSON bodies with ``Request.json()``, the standard library's parser; pydantic's
(``pydantic_core.from_json``) is several times faster on number-heavy bodies such as the
points of ``POST /fit``. Anything it refuses is decoded again by the standard library, so the
errors (and the 422 or 400 answers they become) are exactly FastAPI's own.
"""

from __future__ import annotations

import json
from collections.abc import Callable, Coroutine
from typing import Any

import pydantic_core
from fastapi import Request, Response
from fastapi.routing import APIRoute


class FastJSONRequest(Request):
    async def json(self) -> Any:
        if not hasattr(self, "_json"):
            body = await self.body()
            try:
                self._json = pydantic_core.from_json(body)
            except ValueError:
                self._json = json.loads(body)  # raises the error FastAPI expects
        return self._json


class FastJSONRoute(APIRoute):
    """An :class:`APIRoute` whose requests decode JSON with pydantic."""

    def get_route_handler(self) -> Callable[[Request], Coroutine[Any, Any, Response]]:
        handler = super().get_route_handler()

        async def handle(request: Request) -> Response:
            return await handler(FastJSONRequest(request.scope, request.receive))

        return handle
