"""Errors a client can cause, and how each becomes an HTTP answer.

Service code raises :class:`ApiError` subclasses (or lets a ``ValueError`` from :mod:`core`
through); the handlers installed by :func:`install` turn them into ``{"detail": …}`` bodies
with a 4xx status. Anything else is a bug: it is logged and answered 500 with a generic body,
never a traceback.
"""

from __future__ import annotations

import logging
import re
from collections.abc import Sequence
from typing import Any

import pydantic
from fastapi import FastAPI, Request
from fastapi.encoders import jsonable_encoder
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse
from starlette.exceptions import HTTPException as StarletteHTTPException
from starlette.routing import Match

from server.routing import DuplicateKeyError
from server.schemas import ErrorItem, ErrorOut

log = logging.getLogger(__name__)


class ApiError(Exception):
    """A request the service refuses, with the status and the sentence that says why."""

    status = 400

    def __init__(self, message: str, items: list[ErrorItem] | None = None) -> None:
        super().__init__(message)
        self.message = message
        self.items = items

    def body(self) -> ErrorOut:
        return ErrorOut(detail=self.items if self.items is not None else self.message)


class NotFound(ApiError):
    status = 404


class Conflict(ApiError):
    status = 409


class TooLarge(ApiError):
    status = 413


class Unprocessable(ApiError):
    status = 422


class TooMany(ApiError):
    status = 429


def quoted_id(text: str, limit: int = 80) -> str:
    """``text`` quoted for an error message, cut short past ``limit`` characters (a client may
    send an id of any length; the answer need not repeat it)."""
    return repr(text) if len(text) <= limit else f"{text[:limit]!r}… ({len(text)} characters)"


_PATH_PART = re.compile(r"([^.\[\]]+)|\[(\d+)\]")


def path_to_loc(path: str) -> list[str | int]:
    """``"doors[0].x"`` as ``["doors", 0, "x"]``."""
    loc: list[str | int] = []
    for name, index in _PATH_PART.findall(path):
        loc.append(int(index) if index else name)
    return loc


def problems_error(
    problems: Sequence[str], where: Sequence[str | int], summary: str
) -> Unprocessable:
    """A 422 listing every ``"json.path: message"`` problem, located under ``where``.

    Each item keeps the problem sentence whole in ``msg`` and its path, parsed, in ``loc``
    (after ``where``, e.g. ``["body", "plan"]``), the shape of FastAPI's own 422 items.
    """
    items = []
    for problem in problems or [summary]:
        path, sep, _ = problem.partition(": ")
        loc = path_to_loc(path) if sep and " " not in path else []
        items.append(ErrorItem(loc=[*where, *loc], msg=problem, type="invalid"))
    return Unprocessable(summary, items)


def _json(status: int, body: ErrorOut, headers: dict[str, str] | None = None) -> JSONResponse:
    return JSONResponse(
        status_code=status, content=body.model_dump(exclude_none=True), headers=headers
    )


async def _api_error(request: Request, exc: Exception) -> JSONResponse:
    assert isinstance(exc, ApiError)
    return _json(exc.status, exc.body())


async def _value_error(request: Request, exc: Exception) -> JSONResponse:
    # A ValueError that reached the top came from core refusing an input the schemas let
    # through (a grid that is not a multiple of its cell, a plan that breaks a rule, …).
    if isinstance(exc, pydantic.ValidationError):  # built by our own code: a bug
        return await _unexpected(request, exc)
    problems = getattr(exc, "problems", None)
    if isinstance(problems, list) and problems:
        error = problems_error([str(p) for p in problems], ["body"], str(exc))
        return _json(error.status, error.body())
    return _json(422, ErrorOut(detail=str(exc) or type(exc).__name__))


async def _http_error(request: Request, exc: Exception) -> JSONResponse:
    assert isinstance(exc, StarletteHTTPException)
    cause = exc.__cause__
    if exc.status_code == 400 and isinstance(cause, UnicodeDecodeError):
        detail = f"the body is not UTF-8 text: {cause.reason} at byte {cause.start}"
        return _json(400, ErrorOut(detail=detail))
    if exc.status_code == 400 and isinstance(cause, RecursionError | ValueError):
        # JSON the parser gives up on: nested too deep, or an integer of thousands of digits.
        if isinstance(cause, RecursionError):
            what = "it is nested too deeply"
        elif "integer string conversion" in str(cause):
            what = "a number in it has more than 4300 digits"
        else:
            what = str(cause)
        return _json(422, ErrorOut(detail=f"the body is JSON this service cannot read: {what}"))
    headers = dict(exc.headers) if exc.headers else {}
    if exc.status_code == 405:
        # Starlette names only the methods of the first route on the path; list them all.
        headers["Allow"] = ", ".join(_allowed_methods(request))
    return _json(exc.status_code, ErrorOut(detail=str(exc.detail)), headers or None)


def _allowed_methods(request: Request) -> list[str]:
    allowed: set[str] = set()
    for route in request.app.router.routes:
        match, _ = route.matches(request.scope)
        methods = getattr(route, "methods", None)
        if match != Match.NONE and methods:
            allowed |= set(methods)
    return sorted(allowed)


async def _validation_error(request: Request, exc: Exception) -> JSONResponse:
    assert isinstance(exc, RequestValidationError)
    items: list[Any] = jsonable_encoder(exc.errors())
    for item in items:  # the input echoed back can be a whole body: keep answers small
        item.pop("input", None)
        item.pop("url", None)
    cause = exc.__cause__
    if isinstance(cause, DuplicateKeyError):  # FastAPI would name only an offset, 0
        items = [{"type": "duplicate_key", "loc": ["body", *cause.path], "msg": cause.msg}]
    kind = request.headers.get("content-type", "").split(";")[0].strip().lower()
    not_json = kind != "" and kind != "application/json" and not kind.endswith("+json")
    if not_json and any(item.get("loc", [None])[:1] == ["body"] for item in items):
        # A body that is not JSON reads as no object at all; say why (curl without -H).
        items = [
            {
                "type": "content_type",
                "loc": ["body"],
                "msg": f"expected a JSON body (Content-Type: application/json), got {kind}",
            }
        ]
    return JSONResponse(status_code=422, content={"detail": items})


async def _unexpected(request: Request, exc: Exception) -> JSONResponse:
    log.exception("unhandled error on %s %s", request.method, request.url.path)
    return _json(500, ErrorOut(detail="internal error: the service failed; this is a bug"))


def install(app: FastAPI) -> None:
    """Register the handlers on ``app``."""
    app.add_exception_handler(ApiError, _api_error)
    app.add_exception_handler(ValueError, _value_error)
    app.add_exception_handler(StarletteHTTPException, _http_error)
    app.add_exception_handler(RequestValidationError, _validation_error)
    app.add_exception_handler(Exception, _unexpected)
