"""Post-flight log review: import ROS 1/2 bags and PX4 ULogs, normalise them to the project's
frames (world ENU, body FLU) and one clock, find flight phases and events, and compare real
flights with simulation (compare, fit, open-loop replay).

API for the console's log panel::

    from tmdc_console.logio import load_log, to_trace, log_metrics

    log = load_log("flight.bag")          # FlightLog: series per role, phases, events, notes
    log["pose"].t, log["pose"]["p"]       # s on the log clock, m ENU
    tr = to_trace(log)                    # analysis.metrics.Trace: plot_run(..., overlays={"log": tr})
    log_metrics(log).as_dict()            # the runner's metrics on the real flight

Every failure is a :class:`LogError` (a ValueError) naming the file and the problem.
"""

from importlib import import_module
from typing import TYPE_CHECKING, Any

from .errors import LogError
from .loader import grid, load_log
from .mapping import Mapping, load_mapping, mapping_from_dict
from .model import FlightLog, LogEvent, Phase, Series, TopicStat
from .normalize import Grid

if TYPE_CHECKING:
    from .compare import CompareResult, compare_log, scenario_for_log
    from .fit import FitResult, fit_vehicle, write_vehicle
    from .replay import ReplayResult, replay_log
    from .report import write_compare, write_replay, write_report
    from .trace import log_metrics, to_trace

# The review tools (simulation, plots) are imported on first use: importing the package to read
# a log does not pay for them (matplotlib, the simulator, scipy.signal).
_LAZY = {
    "CompareResult": "compare",
    "compare_log": "compare",
    "scenario_for_log": "compare",
    "FitResult": "fit",
    "fit_vehicle": "fit",
    "write_vehicle": "fit",
    "ReplayResult": "replay",
    "replay_log": "replay",
    "write_compare": "report",
    "write_replay": "report",
    "write_report": "report",
    "log_metrics": "trace",
    "to_trace": "trace",
}
_SUBMODULES = {"compare", "fit", "replay", "report", "trace", "phases", "ulog", "cli"}


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        value = getattr(import_module(f".{_LAZY[name]}", __name__), name)
    elif name in _SUBMODULES:
        value = import_module(f".{name}", __name__)
    else:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    globals()[name] = value
    return value


__all__ = [
    "CompareResult",
    "FitResult",
    "FlightLog",
    "Grid",
    "LogError",
    "LogEvent",
    "Mapping",
    "Phase",
    "ReplayResult",
    "Series",
    "TopicStat",
    "compare_log",
    "fit_vehicle",
    "grid",
    "load_log",
    "load_mapping",
    "log_metrics",
    "mapping_from_dict",
    "replay_log",
    "scenario_for_log",
    "to_trace",
    "write_compare",
    "write_replay",
    "write_report",
    "write_vehicle",
]
