"""The HTTP app: the REST API, the pages and the viser relay on one origin, behind the request
guard (Host and Origin checks, an access token beyond loopback, a body limit: see :mod:`.guard`).
What it serves -- the live session, the jobs, the viser UI -- is built by
:func:`tmdc_console.assembly.create_app`, which hands it in through ``app.state``."""

from __future__ import annotations

import logging
from collections.abc import Callable
from contextlib import AbstractAsyncContextManager
from pathlib import Path

from fastapi import FastAPI, Request
from fastapi.encoders import jsonable_encoder
from fastapi.exceptions import RequestValidationError
from fastapi.responses import FileResponse, HTMLResponse, JSONResponse
from fastapi.staticfiles import StaticFiles

from .. import __version__
from ..access.credentials import Credentials
from ..access.rules import GuardPolicy
from ..jsonio import plain
from . import viser_proxy
from .docs_pages import mount_docs
from .guard import RequestGuard
from .routes import access, flight, gains, link, logs, references, scenario, session, sweeps, telemetry

log = logging.getLogger(__name__)

REPO_ROOT = Path(__file__).resolve().parents[2]
WEB_DIR = REPO_ROOT / "web"


def create_api(
    lifespan: Callable[[FastAPI], AbstractAsyncContextManager[None]], policy: GuardPolicy, credentials: Credentials
) -> FastAPI:
    """The HTTP side of the console: the REST API, the pages, the viser relay, behind the
    request guard. ``lifespan`` builds and tears down what the routes serve (``app.state``:
    the session, jobs, viser): see :func:`tmdc_console.assembly.create_app`."""
    # /docs and /redoc from assets shipped in a wheel, not a CDN: labs and airfields are often offline
    app = FastAPI(
        docs_url=None,
        redoc_url=None,
        title="TMDC Console",
        version=__version__,
        summary="Tune, dry-run and review the TMDC quadrotor controller: everything the browser UI does.",
        lifespan=lifespan,
    )
    mount_docs(app)
    for r in (
        access.router,
        session.router,
        gains.router,
        flight.router,
        scenario.router,
        telemetry.router,
        logs.router,
        references.router,
        link.router,
        sweeps.router,
        viser_proxy.router,
    ):
        app.include_router(r)

    @app.get("/", include_in_schema=False)
    def landing() -> HTMLResponse:
        return HTMLResponse((WEB_DIR / "index.html").read_text(encoding="utf-8"))

    @app.get("/favicon.ico", include_in_schema=False)
    def favicon() -> FileResponse:
        return FileResponse(WEB_DIR / "favicon.svg", media_type="image/svg+xml")

    @app.exception_handler(RequestValidationError)
    async def validation_error(request: Request, exc: RequestValidationError) -> JSONResponse:
        # FastAPI echoes the refused input, and a NaN or inf input is not valid JSON itself
        return JSONResponse(status_code=422, content={"detail": plain(jsonable_encoder(exc.errors()), repr)})

    app.mount("/web", StaticFiles(directory=WEB_DIR), name="web")
    app.add_middleware(RequestGuard, policy=policy, credentials=credentials)
    return app
