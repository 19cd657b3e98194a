"""Which :class:`~tmdc_console.loop.runs.Run` flies: the factory the live session builds its runs with."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from ..core import Gains
from ..loop.runs import Run
from ..scenarios.model import Scenario
from ..vehicle import VehicleSpec
from .pilot import ManualPilot


def build_run(
    link: str | None,
    scenario: Scenario,
    manual: bool,
    vehicle: VehicleSpec,
    preset: str,
    gains: Gains,
    seed: int,
    folder: Path | None,
    run_info: dict[str, Any],
    pilot: ManualPilot,
    trace_window: float,
) -> Run:
    """The run for ``link`` (a MAVLink URL or profile name) or, with None, the simulator flying
    ``scenario`` -- with the console's ``pilot`` when ``manual``. ``folder``: where it records
    (None: no recording)."""
    if link is not None:
        from ..hil.link_run import LinkRun  # noqa: PLC0415 - pymavlink only when a link is asked for: a quick start otherwise

        return LinkRun.open(link, preset, gains, folder, run_info, pilot, trace_window=trace_window, vehicle=vehicle)
    from .sim_run import ConsoleSimRun  # noqa: PLC0415 - PyBullet only when the simulator flies

    return ConsoleSimRun.build(scenario, manual, vehicle, preset, gains, seed, folder, run_info, pilot, trace_window)
