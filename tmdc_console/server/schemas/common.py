"""What every response model shares: the base class, the number type, the route decoration."""

from __future__ import annotations

from typing import Annotated, Any

from pydantic import BaseModel, ConfigDict, WithJsonSchema

#: A JSON number as the handler wrote it: an int stays an int, a float a float (``float`` alone
#: would turn ``2`` into ``2.0``). NaN and inf are written as null, as they always were.
Number = Annotated[float | int, WithJsonSchema({"type": "number"})]


class Body(BaseModel):
    """A response body (or a part of one). Built from the dict the handler returns, then written
    back out unchanged: the keys the handler wrote, in its order, with their values as written.
    Declared fields come first, in the handler's order; a key not declared is kept all the same
    (after them), so a key added to a dict never breaks a route -- tests/server flag it, for
    the model to follow. Open-ended parts (gains, parameters, metadata) are ``dict`` fields."""

    model_config = ConfigDict(extra="allow")


def returns(model: Any) -> dict[str, Any]:
    """Route keyword arguments for a typed response: the model, and only the keys the handler
    set (a key it leaves out -- the optional ones -- is not added as null)."""
    return {"response_model": model, "response_model_exclude_unset": True}
