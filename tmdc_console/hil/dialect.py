"""The pymavlink MAVLink 2 codec: which dialect module a link packs and parses with.

Importing this sets ``MAVLINK20=1`` first (pymavlink reads it once, at import), so every codec
here speaks MAVLink 2.
"""

from __future__ import annotations

import importlib
import os
from types import ModuleType

os.environ.setdefault("MAVLINK20", "1")  # before anything imports pymavlink.mavutil (notes: it is read at import)

from pymavlink.dialects.v20 import common

from .urls import LinkError


def load_dialect(name: str = "common") -> ModuleType:
    """The pymavlink MAVLink 2 dialect module (per link, not process-global like mavutil's)."""
    if name == "common":
        return common
    try:
        return importlib.import_module(f"pymavlink.dialects.v20.{name}")
    except ImportError:
        raise LinkError(f"unknown MAVLink dialect {name!r}") from None
