"""What every response model shares: the base class, the number type, the route decoration."""

from __future__ import annotations

from typing import Any

from ...records import Body, Number

__all__ = ["Body", "Number", "returns"]


def returns(model: Any) -> dict[str, Any]:
    """Route keyword arguments for a typed response: the model, and only the keys the handler
    set (a key it leaves out -- the optional ones -- is not added as null)."""
    return {"response_model": model, "response_model_exclude_unset": True}
