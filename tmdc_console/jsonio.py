"""JSON of the project's own data: the one fallback for what ``json`` cannot write by itself.

    json.dumps(doc, default=json_default)    # numpy, sets, enums, pydantic models, dataclasses, paths
    plain(metrics)                           # numpy scalars as Python numbers, NaN and inf as None

Neither imports numpy: an object can only be numpy's if numpy is loaded already, so the small
commands that write JSON (``logs info --json``) stay light.
"""

from __future__ import annotations

import dataclasses
import enum
import math
import sys
from collections.abc import Callable
from typing import Any


def _numpy(*names: str) -> tuple[type, ...]:
    """numpy's types of these names, or none when numpy is not loaded (then nothing is numpy's)."""
    np = sys.modules.get("numpy")
    return tuple(getattr(np, n) for n in names) if np is not None else ()


def json_default(obj: Any) -> Any:
    """``json.dumps``' ``default``: numpy arrays and scalars as lists and Python numbers, sets as
    sorted lists, enums as their value, pydantic models and dataclasses as dicts; anything else
    (a path, a datetime) as its text."""
    if isinstance(obj, _numpy("generic", "ndarray")):
        return obj.tolist()
    if isinstance(obj, set | frozenset):
        return sorted(obj, key=str)
    if isinstance(obj, enum.Enum):
        return obj.value
    if hasattr(obj, "model_dump"):  # pydantic, e.g. Gains
        return obj.model_dump()
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        return dataclasses.asdict(obj)
    return str(obj)


def plain(obj: Any, nonfinite: Callable[[float], Any] = lambda _: None) -> Any:
    """``obj`` with its dicts, lists and tuples walked: numpy scalars become Python numbers and a
    non-finite Python float becomes ``nonfinite(value)`` (None, so the JSON is strict; ``repr``
    keeps its text). A numpy scalar becomes its Python number as it is (a numpy NaN stays NaN)."""
    if isinstance(obj, dict):
        return {k: plain(v, nonfinite) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [plain(v, nonfinite) for v in obj]
    if isinstance(obj, _numpy("generic")):
        return obj.item()
    if isinstance(obj, float) and not math.isfinite(obj):
        return nonfinite(obj)
    return obj
