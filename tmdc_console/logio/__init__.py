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

from typing import TYPE_CHECKING

from .._lazy import lazy_exports
from .errors import LogError

if TYPE_CHECKING:
    from .compare import CompareResult, compare_log, scenario_for_log
    from .fit import FitResult, fit_vehicle, write_vehicle
    from .loader import grid, load_log
    from .mapping import Mapping, load_mapping, mapping_from_dict
    from .model import FlightLog, LogEvent, Phase, Series, TopicStat
    from .normalize import Grid
    from .replay import ReplayResult, replay_log
    from .report import write_compare, write_replay, write_report
    from .trace import log_metrics, to_trace

# Everything but the error type is imported on first use: `tmdc-console logs --help` does not
# load rosbags or scipy, and reading a log does not load the review tools (matplotlib, the
# simulator, scipy.signal).
__getattr__, __dir__ = lazy_exports(
    __name__,
    {
        **dict.fromkeys(("grid", "load_log"), ".loader"),
        **dict.fromkeys(("Mapping", "load_mapping", "mapping_from_dict"), ".mapping"),
        **dict.fromkeys(("FlightLog", "LogEvent", "Phase", "Series", "TopicStat"), ".model"),
        "Grid": ".normalize",
        **dict.fromkeys(("CompareResult", "compare_log", "scenario_for_log"), ".compare"),
        **dict.fromkeys(("FitResult", "fit_vehicle", "write_vehicle"), ".fit"),
        **dict.fromkeys(("ReplayResult", "replay_log"), ".replay"),
        **dict.fromkeys(("write_compare", "write_replay", "write_report"), ".report"),
        **dict.fromkeys(("log_metrics", "to_trace"), ".trace"),
        **dict.fromkeys(("compare", "fit", "replay", "report", "trace", "phases", "ulog", "cli"), ""),
    },
)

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
