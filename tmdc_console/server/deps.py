"""Request-scoped access to the live session, and the one way handlers report refusals."""

from __future__ import annotations

from collections.abc import Callable
from concurrent.futures import TimeoutError as FutureTimeout
from pathlib import Path
from typing import Annotated, Any

from fastapi import Depends, HTTPException, Request
from pydantic import BaseModel, BeforeValidator, ConfigDict

from ..core import GainError
from ..live.session import Session
from ..sweep.jobs import JobRunner


class StrictBody(BaseModel):
    """A request body: strict types (JSON ``false`` or ``0`` is not a number or a bool, ``"1"`` is
    not a number) and no unknown keys."""

    model_config = ConfigDict(strict=True, extra="forbid")


def _no_bool(value: Any) -> Any:
    if isinstance(value, bool):
        raise ValueError("a number is needed, not true/false")
    return value


#: for ``Literal[<numbers>]`` fields, which accept ``true`` for 1 even when strict
NotBool = BeforeValidator(_no_bool)


def get_session(request: Request) -> Session:
    return request.app.state.session


#: the live session, as a FastAPI dependency
SessionDep = Annotated[Session, Depends(get_session)]


def get_jobs(request: Request) -> JobRunner:
    return request.app.state.jobs


#: the background sweep / auto-tune jobs started from the console
JobsDep = Annotated[JobRunner, Depends(get_jobs)]


def run_on_loop(session: Session, fn: Callable[[Session], Any]) -> Any:
    """Run ``fn`` between two ticks; a refusal (ValueError) becomes HTTP 409 with its message."""
    try:
        return session.submit(fn, wait=True, timeout=5.0)
    except GainError as exc:  # a gain refused on the loop (a rate scale that came in meanwhile)
        raise unprocessable(["body", *(exc.key or "").split(".")], str(exc)) from None
    except ValueError as exc:
        raise HTTPException(status_code=409, detail=str(exc)) from None
    except FutureTimeout:
        raise HTTPException(status_code=503, detail="the simulation loop did not answer within 5 s") from None


def confined_path(root: Path, path: str, loc: list[str | int]) -> Path:
    """``path`` (relative to ``root``, or absolute) if it lies inside ``root`` and exists; else a
    422 at ``loc`` that names only ``root`` -- paths from the API never reach the rest of the
    disk, and the API is no oracle for what exists there."""
    base = root.resolve()
    try:
        p = Path(path)
        candidate = (p if p.is_absolute() else base / p).resolve()
        inside = candidate == base or base in candidate.parents
        found = inside and candidate.exists()
    except (OSError, ValueError) as exc:  # a name too long, a NUL byte
        raise unprocessable(loc, f"not a usable path: {getattr(exc, 'strerror', None) or exc}") from None
    if not inside:
        raise unprocessable(loc, f"the API opens files in {root} only; copy the file there")
    if not found:
        raise unprocessable(loc, f"no {path!r} in {root}")
    return candidate


def unprocessable(loc: list[str | int], msg: str, kind: str = "value_error") -> HTTPException:
    """A 422 shaped like FastAPI's own validation errors."""
    return HTTPException(status_code=422, detail=[{"loc": loc, "msg": msg, "type": kind}])
