"""Small checks for JSON-like input, each naming the JSON path of what is wrong."""

from __future__ import annotations

import math
import os
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np


def required(obj: Mapping[str, Any], key: str, path: str) -> Any:
    """``obj[key]``, or a ValueError saying ``path.key`` is missing."""
    if key not in obj:
        raise ValueError(f"{f'{path}.{key}' if path else key}: required but missing")
    return obj[key]


def as_object(value: object, path: str) -> Mapping[str, Any]:
    """``value`` if it is a JSON object (a mapping), else a ValueError naming ``path``."""
    if not isinstance(value, Mapping):
        raise ValueError(f"{path}: must be an object, got {type(value).__name__}")
    return value


def as_array(value: object, path: str) -> Sequence[Any]:
    """``value`` if it is a JSON array (a list or tuple), else a ValueError naming ``path``."""
    if not isinstance(value, list | tuple):
        raise ValueError(f"{path}: must be an array, got {type(value).__name__}")
    return value


def finite_number(value: object, name: str) -> float:
    """``value`` as a float if it is a finite real number (not a bool), else a ValueError."""
    if isinstance(value, bool) or not isinstance(value, int | float | np.integer | np.floating):
        raise ValueError(f"{name} must be a number, got {value!r}")
    out = float(value)
    if not math.isfinite(out):
        raise ValueError(f"{name} must be finite, got {out!r}")
    return out


def whole_number(value: object, name: str, lo: int, hi: int) -> int:
    """``value`` if it is an int (not a bool) from ``lo`` to ``hi``, else a ValueError saying
    so in the words ``{name} must be a whole number from {lo} to {hi}``."""
    if isinstance(value, bool) or not isinstance(value, int) or not lo <= value <= hi:
        raise ValueError(f"{name} must be a whole number from {lo} to {hi}, got {value!r}")
    return value


#: Largest input file read whole [bytes]: plans and point lists are far smaller, and a device
#: such as ``/dev/zero`` never ends.
MAX_INPUT_BYTES = 256 * 2**20


class TooLargeError(OSError):
    """An input file holds more than :data:`MAX_INPUT_BYTES`."""


def read_limited(path: str | os.PathLike[str], limit: int = MAX_INPUT_BYTES) -> bytes:
    """The bytes of ``path``, read up to ``limit`` of them.

    Raises
    ------
    TooLargeError
        The file (or the device or pipe it is) holds more than ``limit`` bytes.
    OSError
        It cannot be opened or read.
    """
    with open(path, "rb") as fh:
        data = fh.read(limit + 1)
    if len(data) > limit:
        raise TooLargeError(f"more than {limit // 2**20} MiB: not a file roomgraph reads")
    return data
