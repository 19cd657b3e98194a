"""ROS bag import with rosbags: ROS 1 ``.bag``, ROS 2 folders (sqlite3 or MCAP), bare ``.db3``/``.mcap``.

Streams the file once, decoding only the topics chosen for a role, straight into preallocated
numpy arrays (message counts come from the bag's index), so memory is the size of the numbers
kept, not of the file. The wanted numbers are read from the serialized bytes where rosbags'
decoding of the same layout agrees (:mod:`.rawdecode`), by rosbags otherwise. Definitions embedded in the file are used; a type without one falls back
to :mod:`.msgdefs` (noted) or is reported by name.
"""

from __future__ import annotations

import sys
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..recording.chunkguard import compressed_storage, guard_mcap, guard_ros1
from ..recording.inflate import InflateError
from .errors import LogError
from .extract import Extractor, RawSeries
from .mapping import Mapping, assign_roles
from .model import TopicStat

_MCAP_MAGIC = b"\x89MCAP0\r\n"
_ROS1_MAGIC = b"#ROSBAG V2.0\n"
_HINTS = (  # rosbags' wording -> what it means
    ("File end magic is invalid", "truncated or unfinished MCAP file (no end magic: was the recorder closed?)"),
    ("File magic is invalid", "not a bag file (bad magic bytes)"),
    ("seems to be empty", "empty file"),
    ("not indexed", "half-written ROS 1 bag (not indexed: the recorder was not closed; `rosbag reindex` may save it)"),
    ("index looks damaged", "truncated or damaged ROS 1 bag (index unreadable)"),
    ("file is not a database", "not an SQLite rosbag2 file"),
    ("database missing tables", "empty or damaged SQLite rosbag2 file"),
    ("Could not load YAML", "metadata.yaml is not valid YAML"),
    ("metadata key is missing", "metadata.yaml is incomplete"),
    ("Could not deserialize", "a message could not be decoded (damaged data or a wrong definition)"),
    ("hash mismatch", "an embedded message definition does not match its hash"),
)


@dataclass
class BagContents:
    """What a reader found: topics (times in s from ``start_ns`` on the file's clock: bag time
    for bags, ULog timestamps), the role series, notes, and the log's parameters (ULog)."""

    format: str
    topics: list[TopicStat]
    raw: dict[str, RawSeries]
    notes: list[str]
    start_ns: int
    params: dict[str, float] = field(default_factory=dict)
    param_changes: list[tuple[int, str, float]] = field(default_factory=list)  # (ns on the file's clock, name, value)


def bag_format(path: Path) -> str:
    """'ros1', 'ros2-mcap' or 'ros2-sqlite3' from the path (no reading beyond magic bytes)."""
    if path.is_dir():
        return "ros2-mcap" if any(path.glob("*.mcap")) else "ros2-sqlite3"
    return {".bag": "ros1", ".mcap": "ros2-mcap", ".db3": "ros2-sqlite3"}.get(path.suffix, "unknown")


def check_bag_path(path: Path) -> None:
    """Clear messages for the common failures, before rosbags sees the file."""
    if not path.exists():
        raise LogError(path, "does not exist")
    if path.is_dir():
        if not (path / "metadata.yaml").is_file():
            inside = ", ".join(sorted(p.name for p in path.iterdir())[:5]) or "empty folder"
            raise LogError(
                path,
                f"ROS 2 bag folder without metadata.yaml (never closed, or not a bag; holds: {inside});"
                f" `tmdc-console logs recover {path}` closes a killed recording",
            )
        if (mode := compressed_storage(path)) is not None:
            raise LogError(
                path,
                f"ROS 2 bag with compressed storage (compression_mode: {mode}) is not imported: its decompression"
                " cannot be bounded; `ros2 bag convert` it to an uncompressed bag (MCAP's own zstd/lz4 chunks are fine)",
            )
        for f in sorted(path.glob("*.mcap")):
            _check_mcap(f, path)
        for f in sorted(path.glob("*.db3")):
            _check_db3(f, path)
        return
    size = path.stat().st_size
    if path.suffix not in (".bag", ".mcap", ".db3"):
        raise LogError(
            path, f"unknown log format '{path.suffix or path.name}': expected .bag, .mcap, .db3, .ulg or a ROS 2 bag folder"
        )
    if size == 0:
        raise LogError(path, "empty file (0 bytes)")
    if path.suffix == ".mcap":
        _check_mcap(path, path)
    elif path.suffix == ".db3":
        _check_db3(path, path)
    else:
        with path.open("rb") as fh:
            if fh.read(len(_ROS1_MAGIC)) != _ROS1_MAGIC:
                raise LogError(path, "not a ROS 1 bag (no '#ROSBAG V2.0' header)")


def _check_mcap(mcap: Path, path: Path) -> None:
    inner = "" if mcap == path else f"{mcap.name}: "
    size = mcap.stat().st_size
    if size == 0:
        raise LogError(path, f"{inner}empty MCAP file (0 bytes; the recorder was killed before its first chunk)")
    with mcap.open("rb") as fh:
        head = fh.read(len(_MCAP_MAGIC))
        fh.seek(max(0, size - len(_MCAP_MAGIC)))
        tail = fh.read()
    if head != _MCAP_MAGIC:
        raise LogError(path, f"{inner}not an MCAP file (bad magic bytes)")
    if tail != _MCAP_MAGIC or size < 2 * len(_MCAP_MAGIC):
        raise LogError(
            path,
            f"{inner}truncated or unfinished MCAP file (no end magic: was the recorder closed?"
            f" `tmdc-console logs recover {path}` closes a killed recording)",
        )


def _check_db3(db3: Path, path: Path) -> None:
    inner = "" if db3 == path else f"{db3.name}: "
    if db3.stat().st_size == 0:
        raise LogError(path, f"{inner}empty SQLite file (0 bytes)")
    for suffix in ("-journal", "-wal"):
        if db3.with_name(db3.name + suffix).exists():
            raise LogError(path, f"{inner}half-written rosbag2 file: {db3.name}{suffix} exists (the recorder was not closed)")


# ---- reading ------------------------------------------------------------------------------------
def _feeder(ex: Extractor, msgtype: str) -> Callable[[bytes, int], None]:
    """What to call with a connection's messages: the raw reader, or rosbags for another type."""
    if ex.layout is not None and ex.layout.enabled and msgtype == ex.msgtype:
        return ex.feed

    def slow(raw: bytes, log_ns: int) -> None:
        ex.add(ex.deserialize(raw, msgtype), log_ns)

    return slow


def _counted(messages: Any, bar: Any) -> Any:
    for k, item in enumerate(messages, 1):
        yield item
        if k % 50_000 == 0:
            bar.update(50_000)


def _hint(exc: BaseException) -> str:
    text = str(exc)
    hint = next((h for k, h in _HINTS if k in text), "cannot be read as a ROS bag")
    return f"{hint} ({type(exc).__name__}: {text[:200]})"


def read_bag(
    path: Path, mapping: Mapping | None = None, progress: bool = False, roles: set[str] | None = None, all_topics: bool = False
) -> BagContents:
    """Read a ROS bag's topics and the series of every role found (see :mod:`.mapping`).

    ``all_topics``: also iterate the topics no role reads (raw, never decoded), for their first and
    last bag times, in the same pass; otherwise only the roles' topics are read and the others
    have counts (from the index) but no times. ``progress``: a progress bar on stderr when it is
    a terminal. Raises :class:`LogError` naming the file for anything unreadable; never returns a
    partial read.
    """
    check_bag_path(path)
    fmt = bag_format(path)
    try:
        return _read(path, fmt, mapping, progress, roles, all_topics)
    except LogError as exc:
        if exc.path is None:
            raise LogError(path, exc.problem) from None
        raise
    except InflateError as exc:
        raise LogError(path, f"refused: {exc}") from None
    except (KeyboardInterrupt, MemoryError):
        raise
    except Exception as exc:  # noqa: BLE001 - rosbags raises many types for bad files (AnyReaderError, KeyError, UnicodeDecodeError, ...)
        raise LogError(path, _hint(exc)) from None


def progress_bar(total: int, desc: str, unit: str = "msg") -> Any:
    """A tqdm bar on stderr if stderr is a terminal, else None (no bar lines in a log file)."""
    if not sys.stderr.isatty():
        return None
    from tqdm import tqdm  # noqa: PLC0415 - tqdm loads only when this runs

    return tqdm(total=total, unit=unit, unit_scale=True, desc=desc, file=sys.stderr, leave=False)


def _read(path: Path, fmt: str, mapping: Mapping | None, progress: bool, roles: set[str] | None, all_topics: bool) -> BagContents:
    from rosbags.highlevel import AnyReader  # noqa: PLC0415 - here: reading a ULog does not pay for rosbags' import

    from .msgdefs import fallback_typestore  # noqa: PLC0415 - pulls in rosbags: only when this runs

    notes: list[str] = []
    if path.is_dir():
        from ..recording.recovery import recovered_note  # noqa: PLC0415 - pulls in mcap: only when this runs

        if (note := recovered_note(path)) is not None:
            notes.append(f"recovered: {note}")
    ros1 = fmt == "ros1"
    guard_mcap()
    with AnyReader([path], default_typestore=fallback_typestore(ros1)) as reader:
        guard_ros1(reader)  # every chunk's declared size checked, its decompression capped by it
        topics = {c.topic: c.msgtype for c in reader.connections}
        counts: dict[str, int] = {}
        for c in reader.connections:
            counts[c.topic] = counts.get(c.topic, 0) + c.msgcount
        own = reader.typestore.fielddefs
        fallback = fallback_typestore(ros1)
        known = set(own) | set(fallback.fielddefs)
        missing = sorted({ty for ty in topics.values() if ty not in known})
        assigned, more = assign_roles(path, topics, mapping, known)
        notes += more
        if roles is not None:
            assigned = {r: a for r, a in assigned.items() if r in roles}
        deser: dict[str, Callable[[bytes, str], Any]] = {}
        defs: dict[str, dict[str, Any]] = {}
        for a in assigned.values():
            ts = reader.typestore if a.msgtype in own else fallback
            if a.msgtype not in own:
                notes.append(f"{a.topic}: the file has no definition of {a.msgtype}; decoded with the shipped one")
            deser[a.topic] = ts.deserialize_ros1 if ros1 else ts.deserialize_cdr
            defs[a.topic] = ts.fielddefs
        if missing:
            used = {a.msgtype for a in assigned.values()}
            names = ", ".join(f"{ty} ({', '.join(t for t, x in topics.items() if x == ty)})" for ty in missing if ty not in used)
            if names:
                notes.append(f"no definition for message type(s) {names}: those topics were skipped")
        by_topic = {a.topic: a for a in assigned.values()}
        conns = [c for c in reader.connections if c.topic in by_topic]
        by_id = len({c.id for c in reader.connections}) == len(reader.connections)  # dispatch on the connection id
        extractors: dict[str, Extractor] = {}
        feeders: dict[int, Callable[[bytes, int], None]] = {}
        seen: dict[str, list[int]] = {}  # topic -> [first, last] bag time (ns) of the topics no role reads
        if all_topics:
            for c in reader.connections:
                if c.topic not in by_topic:
                    feeders[c.id] = _timer(seen.setdefault(c.topic, [0, 0, 0]))
            conns = list(reader.connections)
        total = sum(counts[t] for t in {c.topic for c in conns})
        bar = progress_bar(total, path.name) if progress and total > 200_000 else None
        conn = None
        try:
            messages = reader.messages(connections=conns) if conns else iter(())
            for conn, log_ns, raw in _counted(messages, bar) if bar is not None else messages:
                feed = feeders.get(conn.id) if by_id else None
                if feed is None:
                    topic = conn.topic
                    if topic not in by_topic:  # all_topics without usable connection ids
                        _timer(seen.setdefault(topic, [0, 0, 0]))(raw, log_ns)
                        continue
                    ex = extractors.get(topic)
                    if ex is None:
                        a = by_topic[topic]
                        msg = deser[topic](raw, conn.msgtype)
                        try:
                            ex = extractors[topic] = Extractor(
                                a, msg, counts[topic], deser[topic], conn.msgtype, defs[topic], ros1
                            )
                        except (AttributeError, ValueError) as exc:
                            raise LogError(
                                path, f"{topic} ({conn.msgtype}): cannot read the {a.role} fields {a.paths} ({exc})"
                            ) from None
                        ex.first(raw, log_ns, msg=msg)
                        if by_id:
                            feeders[conn.id] = _feeder(ex, conn.msgtype)
                        continue
                    if not by_id:
                        ex.add(ex.deserialize(raw, conn.msgtype), log_ns)
                        continue
                    feed = feeders[conn.id] = _feeder(ex, conn.msgtype)
                feed(raw, log_ns)
        except (LogError, InflateError):
            raise
        except (KeyboardInterrupt, MemoryError):
            raise
        except Exception as exc:  # noqa: BLE001 - rosbags raises many types for bad messages: a LogError names the one
            topic = conn.topic if conn is not None else ""
            k = sum(ex.n for ex in extractors.values())
            raise LogError(path, f"{topic}: message {k + 1}: {_hint(exc)}") from None
        finally:
            if bar is not None:
                bar.close()
        raw_series: dict[str, RawSeries] = {}
        for a in assigned.values():
            ex = extractors.get(a.topic)
            if ex is None:
                if counts[a.topic]:
                    raise LogError(
                        path, f"{a.topic}: the index says {counts[a.topic]} messages, none could be read (damaged file)"
                    )
                notes.append(f"{a.role}: {a.topic} has no messages")
                continue
            if ex.n != counts[a.topic]:
                raise LogError(path, f"{a.topic}: the index says {counts[a.topic]} messages, {ex.n} could be read (damaged file)")
            raw_series[a.role] = ex.finish()
        stats = []
        role_of = {a.topic: r for r, a in assigned.items()}
        for t in sorted(topics):
            rs = raw_series.get(role_of.get(t, ""))
            first = last = None
            if rs is not None and len(rs.log_ns):
                first, last = float(rs.log_ns.min() - reader.start_time) / 1e9, float(rs.log_ns.max() - reader.start_time) / 1e9
            elif seen.get(t, [0, 0, 0])[2]:
                first, last = (seen[t][0] - reader.start_time) / 1e9, (seen[t][1] - reader.start_time) / 1e9
            stats.append(TopicStat(t, topics[t], counts[t], first, last, role_of.get(t)))
        start = int(reader.start_time) if reader.message_count else 0
    return BagContents(fmt, stats, raw_series, notes, start)


def _timer(slot: list[int]) -> Callable[[bytes, int], None]:
    """A feeder that only keeps a topic's first and last bag time and its count (``slot``)."""

    def feed(_raw: bytes, log_ns: int) -> None:
        if not slot[2]:
            slot[0] = log_ns
        slot[1] = log_ns
        slot[2] += 1

    return feed
