"""Which :class:`~tmdc_console.loop.runs.Run` flies, and where it records: the factory the live
session builds its runs with."""

from __future__ import annotations

import shutil
from datetime import datetime
from pathlib import Path
from typing import NamedTuple

from ..core import Gains
from ..loop.headless import provenance
from ..loop.runner import check_scenario
from ..loop.runs import Run
from ..scenarios.model import Scenario
from ..vehicle import VehicleSpec
from .pilot import ManualPilot


class OpenedRun(NamedTuple):
    """A run just built, and the folder it records into (None: not recording)."""

    run: Run
    folder: Path | None


def open_run(
    link: str | None,
    scenario: Scenario,
    manual: bool,
    vehicle: VehicleSpec,
    preset: str,
    gains: Gains,
    seed: int,
    logs_dir: Path | None,
    pilot: ManualPilot,
    trace_window: float,
) -> OpenedRun:
    """The run for ``link`` (a MAVLink URL or profile name) or, with None, the simulator flying
    ``scenario`` -- with the console's ``pilot`` when ``manual`` -- recording into a new folder
    under ``logs_dir`` (None: no recording), named for its time, scenario (or ``link``) and
    preset. A scenario the simulator cannot fly is refused before any file is made, and a run
    that fails to build leaves no empty folder behind."""
    if link is None:
        check_scenario(scenario, vehicle, gains)
    folder = None
    try:
        if logs_dir is not None:
            stamp = datetime.now().strftime("%Y%m%d-%H%M%S-%f")[:-3]
            folder = logs_dir / f"{stamp}_{'link' if link is not None else scenario.name}_{preset}"
            folder.mkdir(parents=True, exist_ok=True)
        info = provenance(scenario, vehicle, preset, gains, seed) | {"source": "console"}
        if link is not None:
            info["link"] = str(link)
            from ..hil.link_run import LinkRun  # noqa: PLC0415 - pymavlink only when a link is asked for: a quick start otherwise

            run: Run = LinkRun.open(link, preset, gains, folder, info, pilot, trace_window=trace_window, vehicle=vehicle)
        else:
            from .sim_run import ConsoleSimRun  # noqa: PLC0415 - PyBullet only when the simulator flies

            run = ConsoleSimRun.build(scenario, manual, vehicle, preset, gains, seed, folder, info, pilot, trace_window)
    except BaseException:
        if folder is not None:
            shutil.rmtree(folder, ignore_errors=True)
        raise
    return OpenedRun(run, folder)
