"""The route class of every router: request bodies decoded by pydantic's JSON parser.

FastAPI decodes JSON bodies with ``Request.json()``, the standard library's parser; pydantic's
(``pydantic_core.from_json``) is several times faster on number-heavy bodies such as the
points of ``POST /fit``. Anything it refuses is decoded again by the standard library, so the
errors (and the 422 or 400 answers they become) are exactly FastAPI's own.

Both parsers keep the last of two equal keys in an object; a body with one is refused
instead (:class:`DuplicateKeyError`), as the CLI refuses such a plan file.
"""

from __future__ import annotations

import json
import re
from collections.abc import Callable, Coroutine, Iterable
from typing import Any

import pydantic_core
from fastapi import Request, Response
from fastapi.routing import APIRoute

# A JSON string token, and whether a colon follows it (an object key). Scanning from the
# start, every match begins at a real string: quotes occur nowhere else in JSON.
_STRING = re.compile(rb'("(?:[^"\\]|\\.)*")(\s*:)?', re.DOTALL)


class DuplicateKeyError(json.JSONDecodeError):
    """A JSON object with a key twice; ``path`` leads to the key (``["rooms", 2, "x"]``)."""

    def __init__(self, doc: str, path: list[str | int]) -> None:
        # Keys as JSON writes them (escaped), so that a lone surrogate can be answered.
        path = [_printable(step) for step in path]
        super().__init__(f"duplicate key {json.dumps(path[-1])} in an object", doc, 0)
        self.path = path


def _printable(step: str | int) -> str | int:
    """A path step that encodes as UTF-8: a lone surrogate escaped (``\\ud800``)."""
    if isinstance(step, int):
        return step
    return step.encode("utf-8", "backslashreplace").decode("utf-8")


class _Pairs(list[tuple[str, Any]]):
    """An object decoded as its list of (key, value) pairs, duplicates kept."""


def duplicate_key_path(body: bytes, parsed: Any) -> list[str | int] | None:
    """The path to the first key given twice in one object of ``body``, or None.

    ``parsed`` is ``body`` decoded by a parser that keeps the last of two equal keys: its
    objects hold fewer keys than the body names exactly when one was given twice. Cheap
    when no key is spelt twice anywhere in the body (a ``POST /fit`` body); only a body
    with a duplicate is decoded again, every pair kept, to find where.
    """
    encoding = json.detect_encoding(body)
    if encoding != "utf-8":  # UTF-16 or 32, which the standard library's parser takes
        body = body.decode(encoding, "surrogatepass").encode("utf-8", "surrogatepass")
    keys = [token for token, colon in _STRING.findall(body) if colon]
    if len(set(keys)) == len(keys) and not any(b"\\" in k for k in keys):
        return None
    if _count_keys(parsed) == len(keys):
        return None
    tree = json.loads(body, object_pairs_hook=_Pairs)
    return _find_duplicate(tree, [])


def _count_keys(node: Any) -> int:
    """How many keys the objects in ``node`` hold, all levels down."""
    count, stack = 0, [node]
    while stack:
        item = stack.pop()
        if isinstance(item, dict):
            count += len(item)
            stack.extend(v for v in item.values() if isinstance(v, (dict, list)))
        elif isinstance(item, list):
            stack.extend(v for v in item if isinstance(v, (dict, list)))
    return count


def _find_duplicate(node: Any, path: list[str | int]) -> list[str | int] | None:
    """The path to the first duplicate key under ``node`` (decoded with :class:`_Pairs`);
    ``path`` leads to ``node`` and is extended and restored as the search goes down."""
    if isinstance(node, _Pairs):
        seen: set[str] = set()
        for key, _ in node:
            if key in seen:
                return [*path, key]
            seen.add(key)
        children: Iterable[tuple[str | int, Any]] = iter(node)
    else:
        children = enumerate(node)
    for step, child in children:
        if not isinstance(child, list):  # a number, a string, true, false or null
            continue
        path.append(step)
        found = _find_duplicate(child, path)
        path.pop()
        if found is not None:
            return found
    return None


class FastJSONRequest(Request):
    async def json(self) -> Any:
        if not hasattr(self, "_json"):
            body = await self.body()
            try:
                parsed = pydantic_core.from_json(body)
            except ValueError:
                parsed = json.loads(body)  # raises the error FastAPI expects
            path = duplicate_key_path(body, parsed)
            if path is not None:
                raise DuplicateKeyError(body.decode("utf-8", "replace"), path)
            self._json = parsed
        return self._json


class FastJSONRoute(APIRoute):
    """An :class:`APIRoute` whose requests decode JSON with pydantic."""

    def get_route_handler(self) -> Callable[[Request], Coroutine[Any, Any, Response]]:
        handler = super().get_route_handler()

        async def handle(request: Request) -> Response:
            return await handler(FastJSONRequest(request.scope, request.receive))

        return handle
