"""The base of every typed record the console hands out -- its session status and every REST
response body -- and the number type they share. Pydantic only: the live session builds these
records and the web server writes them, so neither needs the other."""

from __future__ import annotations

from typing import Annotated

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
