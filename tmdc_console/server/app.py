"""The app factory: one FastAPI app = the live session + the viser UI + the REST API, on one
origin (the viser page and websocket are relayed), behind the request guard (Host and Origin
checks, an access token beyond loopback, a body limit: see :mod:`.guard`)."""

from __future__ import annotations

import contextlib
import io
import logging
import math
import threading
from collections.abc import AsyncIterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from fastapi import FastAPI, Request
from fastapi.encoders import jsonable_encoder
from fastapi.exceptions import RequestValidationError
from fastapi.responses import FileResponse, HTMLResponse, JSONResponse
from fastapi.staticfiles import StaticFiles

from .. import __version__
from ..core import Gains
from ..isolated import ChildLimits
from ..live.session import Session
from ..profiles import user_profiles_dir
from ..sweep.jobs import JobRunner
from ..vehicle import DEFAULT_VEHICLE
from . import viser_page, viser_proxy
from .credentials import Credentials
from .docs_pages import mount_docs
from .guard import GuardPolicy, RequestGuard
from .routes import access, flight, gains, link, logs, references, scenario, session, sweeps, telemetry

log = logging.getLogger(__name__)

REPO_ROOT = Path(__file__).resolve().parents[2]
WEB_DIR = REPO_ROOT / "web"


def _json_safe(obj: Any) -> Any:
    if isinstance(obj, float) and not math.isfinite(obj):
        return repr(obj)
    if isinstance(obj, dict):
        return {k: _json_safe(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [_json_safe(v) for v in obj]
    return obj


@dataclass
class ConsoleConfig:
    """How to run the console. ``token`` None means no token (loopback only); ``host`` is the
    bind address; ``allowed_hosts`` / ``allowed_origins`` widen the Host and Origin checks."""

    vehicle: str = DEFAULT_VEHICLE
    preset: str = "tmdc"
    gains: Gains | None = None
    speed: float = 1.0
    workspace: str = "open"
    logs_dir: Path = field(default_factory=lambda: REPO_ROOT / "logs")
    profiles_dir: Path = field(default_factory=user_profiles_dir)
    record: bool = True
    token: str | None = None
    host: str = "127.0.0.1"
    allowed_hosts: tuple[str, ...] = ()
    allowed_origins: tuple[str, ...] = ()
    ui: bool = True
    link: str | None = None  # fly a MAVLink vehicle (dry run) instead of the simulator
    #: memory and time a flight-log import or a recording's recovery may take (in its own process)
    import_limits: ChildLimits = field(default_factory=ChildLimits)


def create_app(config: ConsoleConfig | None = None) -> FastAPI:
    cfg = config or ConsoleConfig()
    credentials = Credentials()  # tickets and signed links of this process (token mode)

    @contextlib.asynccontextmanager
    async def lifespan(app: FastAPI) -> AsyncIterator[None]:
        from ..recording.catalogue import recover_at_start

        app.state.recovered = recover_at_start(cfg.logs_dir, cfg.import_limits)  # recordings a killed console left unfinished
        sess = Session(
            vehicle=cfg.vehicle,
            preset=cfg.preset,
            gains=cfg.gains,
            logs_dir=cfg.logs_dir,
            profiles_dir=cfg.profiles_dir,
            record=cfg.record,
            speed=cfg.speed,
            workspace=cfg.workspace,
            link=cfg.link,
            import_limits=cfg.import_limits,
        )
        app.state.session = sess
        jobs = JobRunner(cfg.logs_dir)
        app.state.jobs = jobs
        app.state.token = cfg.token
        app.state.credentials = credentials
        server = ui = None
        if cfg.ui:
            # unpack viser's page off the start-up path (about 0.1 s): the URL is printed sooner
            threading.Thread(target=viser_page.viser_page, name="viser-page", daemon=True).start()
            server, app.state.viser_secret = viser_proxy.start_internal_server()
            app.state.viser = server
            app.state.viser_port = server.get_port()
            from ..ui.panels import ConsoleUI

            ui = ConsoleUI(server, sess, jobs, sign_link=credentials.sign if cfg.token else None)
        app.state.ui = ui
        sess.start()
        if ui is not None:
            ui.start()
        try:
            yield
        finally:
            if ui is not None:
                ui.stop()
            jobs.close()
            sess.stop()
            if server is not None:
                with contextlib.redirect_stdout(io.StringIO()):  # viser says goodbye on stdout
                    server.stop()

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
        return JSONResponse(status_code=422, content={"detail": _json_safe(jsonable_encoder(exc.errors()))})

    app.mount("/web", StaticFiles(directory=WEB_DIR), name="web")
    policy = GuardPolicy.build(cfg.token, cfg.host, cfg.allowed_hosts, cfg.allowed_origins)
    app.add_middleware(RequestGuard, policy=policy, credentials=credentials)
    return app
