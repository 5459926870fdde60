"""Small checks for JSON-like input, each naming the JSON path of what is wrong."""

from __future__ import annotations

import math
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
