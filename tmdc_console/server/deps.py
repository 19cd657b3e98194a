"""Request-scoped access to the live session, and the one way handlers report refusals."""

from __future__ import annotations

from collections.abc import Callable
from concurrent.futures import TimeoutError as FutureTimeout
from typing import Annotated, Any

from fastapi import Depends, HTTPException, Request

from ..core import GainError
from ..sweep.jobs import JobRunner
from .session import Session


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


def unprocessable(loc: list[str | int], msg: str, kind: str = "value_error") -> HTTPException:
    """A 422 shaped like FastAPI's own validation errors."""
    return HTTPException(status_code=422, detail=[{"loc": loc, "msg": msg, "type": kind}])
