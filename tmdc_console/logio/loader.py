"""``load_log``: any supported file -> a normalised :class:`~.model.FlightLog` with phases and events."""

from __future__ import annotations

from pathlib import Path

from .errors import LogError
from .mapping import Mapping, load_mapping
from .model import FlightLog
from .normalize import Grid, make_grid, normalise
from .phases import detect_events, detect_phases
from .rosbag import read_bag
from .ulog import read_ulog

GRID_RATE = 100.0  # Hz: the grid phases and events are found on


def log_kind(path: Path) -> str:
    """'ulog' or 'rosbag' from the path; anything else is refused."""
    if path.suffix == ".ulg":
        return "ulog"
    if path.is_dir() or path.suffix in (".bag", ".mcap", ".db3"):
        return "rosbag"
    if not path.exists():
        raise LogError(path, "does not exist")
    raise LogError(
        path, f"unknown log format '{path.suffix or path.name}': expected .bag, .mcap, .db3, .ulg or a ROS 2 bag folder"
    )


def load_log(
    path: Path | str,
    mapping: Mapping | Path | str | None = None,
    *,
    detect: bool = True,
    allow_truncated: bool = False,
    progress: bool = False,
    require: tuple[str, ...] = ("pose",),
) -> FlightLog:
    """Import a ROS 1/2 bag or a PX4 ULog, normalised to the project's frames and one clock.

    ``mapping``: a mapping file (or :class:`Mapping`) tried before the shipped ones. With
    ``detect`` the phases and events are found (see :mod:`.phases`). ``require``: roles the log
    must have. Raises :class:`LogError` (a ValueError) naming the file and the problem; a failed
    import never returns a partial log.
    """
    path = Path(path)
    if isinstance(mapping, str | Path):
        mapping = load_mapping(mapping)
    kind = log_kind(path)
    contents = read_ulog(path, mapping, allow_truncated) if kind == "ulog" else read_bag(path, mapping, progress)
    notes = list(contents.notes)
    if not sum(t.count for t in contents.topics):
        raise LogError(path, f"the log holds no messages ({len(contents.topics)} topics, all empty)")
    missing = [r for r in require if r not in contents.raw or not len(contents.raw[r].log_ns)]
    if missing:
        found = ", ".join(f"{t.topic} [{t.msgtype}]" for t in contents.topics[:12]) or "none"
        what = " or ".join(missing)
        if "pose" in missing and "imu" not in contents.raw:
            what = "pose or IMU"
        undecodable = next((n for n in notes if n.startswith("no definition for")), "")
        extra = f"; {undecodable}" if undecodable else ""
        raise LogError(path, f"no {what} topic found (topics: {found}){extra}; name one with a mapping file (--mapping)")
    t0, series, events = normalise(contents.raw, notes, consume=True)  # the raw arrays become the series
    if "pose" in series and len(series["pose"]) < 2:
        raise LogError(path, f"the pose topic {series['pose'].topic} has {len(series['pose'])} message(s): nothing to review")
    ends = [float(s.t[-1]) for s in series.values() if len(s)]
    log = FlightLog(path, contents.format, t0, max(ends) if ends else 0.0, contents.topics, series, notes=notes)
    log.events = events
    log.info["source_start_ns"] = contents.start_ns
    if detect and "pose" in series:
        g = grid(log)
        log.phases = detect_phases(g)
        log.events = sorted(events + detect_events(g, log.phases), key=lambda e: e.t)
    return log


def grid(log: FlightLog, rate: float = GRID_RATE) -> Grid:
    """The log resampled on a uniform grid (cached per rate on the log)."""
    key = f"_grid_{rate:g}"
    g = log.cache.get(key)
    if g is None:
        g = log.cache[key] = make_grid(log.series, rate)
    return g
