"""``load_log``: any supported file -> a normalised :class:`~.model.FlightLog` with phases and events."""

from __future__ import annotations

from pathlib import Path

from .errors import LogError
from .events import MIN_CONFIDENCE, detect_events
from .mapping import Mapping, load_mapping
from .model import FlightLog, LogEvent
from .normalize import Grid, make_grid, normalise
from .phases import detect_phases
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
    all_topics: bool = False,
    min_confidence: float = MIN_CONFIDENCE,
) -> FlightLog:
    """Import a ROS 1/2 bag or a PX4 ULog, normalised to the project's frames and one clock.

    ``mapping``: a mapping file (or :class:`Mapping`) tried before the shipped ones. With
    ``detect`` the phases and events are found (see :mod:`.phases`); events below
    ``min_confidence`` go to ``log.candidates``. ``require``: roles the log must have.
    ``all_topics``: a bag's unread topics get first/last times too (one more raw pass over
    them; a ULog always has them). Raises :class:`LogError` (a ValueError) naming the file and
    the problem; a failed import never returns a partial log.
    """
    path = Path(path)
    if isinstance(mapping, str | Path):
        mapping = load_mapping(mapping)
    kind = log_kind(path)
    if kind == "ulog":
        contents = read_ulog(path, mapping, allow_truncated)
    else:
        contents = read_bag(path, mapping, progress, all_topics=all_topics)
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
    pose_header = _has_header_stamps(contents.raw.get("pose"))
    t0, series, events, ref = normalise(contents.raw, notes, consume=True)  # the raw arrays become the series
    if "pose" in series and len(series["pose"]) < 2:
        raise LogError(path, f"the pose topic {series['pose'].topic} has {len(series['pose'])} message(s): nothing to review")
    ends = [float(s.t[-1]) for s in series.values() if len(s)]
    duration = max(ends) if ends else 0.0
    shift = (contents.start_ns - ref - t0) / 1e9  # the topics' times (from the file's start) onto the log's clock
    for st in contents.topics:
        st.first_s = None if st.first_s is None else st.first_s + shift
        st.last_s = None if st.last_s is None else st.last_s + shift
        st.stamps = st.stamps if contents.format == "ulog" or st.stamps == "unusable" else "bag"
        st.span_s = duration
    log = FlightLog(path, contents.format, t0, duration, contents.topics, series, notes=notes)
    log.clock = clock_text(log, pose_header, ref)
    log.events = sorted(events + param_events(contents.params, contents.param_changes, t0 + ref), key=lambda e: e.t)
    events = log.events
    log.info["source_start_ns"] = contents.start_ns
    log.info["params"] = contents.params
    if detect and "pose" in series:
        g = grid(log)
        found = detect_phases(g, series.get("imu"))
        log.phases = found.phases
        log.info.update(phase_source=found.source, flights=found.flights, disagreements=found.disagreements)
        log.info["levels"] = found.levels.as_dict() if found.levels is not None else None
        log.info["thrust_source"] = g.thrust_source or None
        landings = [b for _, b in found.flights.get("fallback", []) if b is not None]
        detected = detect_events(g, log.phases, series.get("imu"), landings)
        log.events = sorted(events + [e for e in detected if e.confidence >= min_confidence], key=lambda e: e.t)
        log.candidates = [e for e in detected if e.confidence < min_confidence]
    return log


def param_events(initial: dict[str, float], changes: list[tuple[int, str, float]], t0_ns: float) -> list[LogEvent]:
    """A logged ``param`` event per parameter change (``t0_ns``: the log's t = 0 on the file's
    clock), with the value it had before. Changes stamped 0 (set before the logger's first
    sample) are the parameter's starting value, not a change."""
    was = dict(initial)
    out = []
    for ns, name, value in changes:
        before = was.get(name)
        was[name] = value
        if ns <= 0 or before == value:
            continue
        out.append(LogEvent("param", (ns - t0_ns) / 1e9, {"name": name, "value": value, "was": before}, "logged"))
    return out


def _has_header_stamps(rs) -> bool:  # noqa: ANN001 - RawSeries or None
    return rs is not None and len(rs.stamp_ns) > 0 and float((rs.stamp_ns > 0).mean()) >= 0.5


def clock_text(log: FlightLog, pose_header: bool, ref_ns: float) -> str:
    """Which clock the log's times are on, in words (info, report, compare and the overlay show it)."""
    pose = log.series.get("pose")
    where = f"t = 0 at the first {pose.topic} sample" if pose is not None else "t = 0 at the first sample"
    if log.format == "ulog":
        return f"ULog timestamps (the autopilot's boot clock, us); {where} ({log.t0_ns / 1e9:.3f} s after boot)"
    if pose is None:
        return f"bag (receive) time; {where}"
    if pose_header:
        lag = f"; topics without header stamps on bag time {ref_ns / 1e6:+.1f} ms" if abs(ref_ns) < 5e9 else ""
        return f"header stamps of {pose.topic} (other clocks moved onto it{lag}); {where}"
    return f"bag (receive) time ({pose.topic} has no header stamps); {where}"


def grid(log: FlightLog, rate: float = GRID_RATE) -> Grid:
    """The log resampled on a uniform grid (cached per rate on the log)."""
    key = f"_grid_{rate:g}"
    g = log.cache.get(key)
    if g is None:
        g = log.cache[key] = make_grid(log.series, rate)
    return g
