"""The console put together: the live session, the jobs runner, the viser UI and the HTTP app,
from one :class:`ConsoleConfig`. The one place that knows every part; no part imports it."""

from __future__ import annotations

import contextlib
import io
import threading
from collections.abc import AsyncIterator
from dataclasses import dataclass, field
from pathlib import Path

from fastapi import FastAPI

from .access.credentials import Credentials
from .access.rules import GuardPolicy
from .core import Gains
from .foxglove.address import StreamAddress
from .isolated import ChildLimits
from .live.session import Session
from .profiles import user_profiles_dir
from .server import viser_page, viser_proxy
from .server.app import REPO_ROOT, create_api
from .server.routes.telemetry import download_path
from .sweep.jobs import JobRunner
from .vehicle import DEFAULT_VEHICLE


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
    #: serve the live flight over the Foxglove WebSocket protocol here (None: not at all); it
    #: streams what the recorder writes, so it needs ``record``
    foxglove: StreamAddress | None = None


def create_app(config: ConsoleConfig | None = None) -> FastAPI:
    """The console: the live session, the jobs runner, the viser UI and the HTTP app, built
    together; the session starts (and everything stops) with the app's lifespan."""
    cfg = config or ConsoleConfig()
    if cfg.foxglove is not None and not cfg.record:
        raise ValueError("the Foxglove stream sends what the recorder writes: it needs recording on (drop --no-record)")
    credentials = Credentials()  # tickets and signed links of this process (token mode)

    @contextlib.asynccontextmanager
    async def lifespan(app: FastAPI) -> AsyncIterator[None]:
        from .recording.catalogue import recover_at_start  # noqa: PLC0415 - the MCAP reader once the app starts, not at import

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
            from .ui.panels import ConsoleUI  # noqa: PLC0415 - viser's GUI only when the console has a UI

            sign = credentials.sign if cfg.token else str
            ui = ConsoleUI(server, sess, jobs, download_link=lambda name: sign(download_path(name)))
        app.state.ui = ui
        app.state.foxglove = fox = None
        if cfg.foxglove is not None:
            from .foxglove.stream import FoxgloveStream  # noqa: PLC0415 - only when asked for

            policy = GuardPolicy.build(cfg.token, cfg.foxglove.host, cfg.allowed_hosts, cfg.allowed_origins)
            fox = FoxgloveStream(cfg.foxglove, lambda: sess.run.live_recorder(), policy, credentials)
        sess.start()
        if ui is not None:
            ui.start()
        try:
            if fox is not None:
                fox.start()  # StreamError (the port is taken): the console stops with it
                app.state.foxglove = fox
            yield
        finally:
            if fox is not None:
                fox.stop()
            if ui is not None:
                ui.stop()
            jobs.close()
            sess.stop()
            if server is not None:
                with contextlib.redirect_stdout(io.StringIO()):  # viser says goodbye on stdout
                    server.stop()

    return create_api(lifespan, GuardPolicy.build(cfg.token, cfg.host, cfg.allowed_hosts, cfg.allowed_origins), credentials)
