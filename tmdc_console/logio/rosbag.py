"""ROS bag import with rosbags: ROS 1 ``.bag``, ROS 2 folders (sqlite3 or MCAP), bare ``.db3``/``.mcap``.

Streams the file once, decoding only the topics chosen for a role, straight into preallocated
numpy arrays (message counts come from the bag's index), so memory is the size of the numbers
kept, not of the file. Definitions embedded in the file are used; a type without one falls back
to :mod:`.msgdefs` (noted) or is reported by name.
"""

from __future__ import annotations

import operator
import re
import sys
from array import array
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from rosbags.highlevel import AnyReader

from .errors import LogError
from .mapping import NO_HEADER, Assignment, Mapping, assign_roles
from .model import TopicStat
from .msgdefs import fallback_typestore

CHUNK = 32768  # rows gathered as tuples before one numpy copy
MAX_CHANNELS = 32  # variable-length arrays (RC channels, joystick axes) are cut to this width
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
class RawSeries:
    """One role's samples as read: stamps (ns, source clock; 0 = none), bag times (ns), values."""

    role: str
    topic: str
    msgtype: str
    assignment: Assignment
    stamp_ns: np.ndarray
    log_ns: np.ndarray
    values: dict[str, np.ndarray]
    texts: dict[str, list[str]] = field(default_factory=dict)


@dataclass
class BagContents:
    format: str
    topics: list[TopicStat]
    raw: dict[str, RawSeries]
    notes: list[str]
    start_ns: int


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
            raise LogError(path, f"ROS 2 bag folder without metadata.yaml (never closed, or not a bag; holds: {inside})")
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
        raise LogError(path, f"{inner}truncated or unfinished MCAP file (no end magic: was the recorder closed?)")


def _check_db3(db3: Path, path: Path) -> None:
    inner = "" if db3 == path else f"{db3.name}: "
    if db3.stat().st_size == 0:
        raise LogError(path, f"{inner}empty SQLite file (0 bytes)")
    for suffix in ("-journal", "-wal"):
        if db3.with_name(db3.name + suffix).exists():
            raise LogError(path, f"{inner}half-written rosbag2 file: {db3.name}{suffix} exists (the recorder was not closed)")


# ---- extraction ---------------------------------------------------------------------------------
_INDEX = re.compile(r"^(.*)\[(\d+)\]$")


def _resolve(msg: Any, path: str) -> Any:
    m = _INDEX.match(path)
    obj = operator.attrgetter(m.group(1) if m else path)(msg)
    return obj[int(m.group(2))] if m else obj


class _Extractor:
    """Pulls one connection's signals out of decoded messages into preallocated arrays.

    The layout is worked out on the first message: scalars, vectors and quaternions become leaves
    of one ``operator.attrgetter`` (one C call per message), arrays are copied separately.
    """

    def __init__(self, a: Assignment, first: Any, count: int, deserialize: Callable[[bytes, str], Any]) -> None:
        self.a, self.count, self.deserialize = a, count, deserialize
        self.n = 0
        spec = a.spec
        leaves: list[str] = []
        self.stamp_cols: tuple[int, ...] = ()
        if spec.stamp == "header" and a.msgtype not in NO_HEADER and hasattr(first, "header"):
            self.stamp_cols = (0, 1)
            leaves += ["header.stamp.sec", "header.stamp.nanosec"]
        elif spec.stamp not in ("header", "log"):
            _resolve(first, spec.stamp)
            self.stamp_cols = (0,)
            leaves.append(spec.stamp)
        self.cols: dict[str, slice] = {}
        self.arrays: list[tuple[str, Callable[[Any], Any], int]] = []
        self.text: list[tuple[str, Callable[[Any], Any]]] = []
        for signal, path in a.paths.items():
            obj = _resolve(first, path)
            start = len(leaves)
            if hasattr(obj, "w") and hasattr(obj, "x"):  # geometry_msgs/Quaternion -> (w, x, y, z)
                leaves += [f"{path}.{c}" for c in "wxyz"]
            elif hasattr(obj, "x") and hasattr(obj, "z"):  # Vector3 / Point
                leaves += [f"{path}.{c}" for c in "xyz"]
            elif isinstance(obj, np.ndarray):
                width = min(max(len(obj), 8 if signal == "channels" else 0), MAX_CHANNELS) if obj.ndim == 1 else 0
                if width == 0:
                    raise ValueError(f"field {path} is an empty or nested array")
                getter = operator.attrgetter(path)
                if signal == "quat" and spec.quat_order == "xyzw":
                    getter = _reorder(getter)
                self.arrays.append((signal, getter, max(width, 1)))
                continue
            elif isinstance(obj, str):
                self.text.append((signal, operator.attrgetter(path)))
                continue
            elif isinstance(obj, bool | int | float | np.number):
                leaves.append(path)
                if _INDEX.match(path):  # an element of an array: attrgetter cannot index
                    leaves.pop()
                    self.arrays.append((signal, _indexer(path), 1))
                    continue
            else:
                raise ValueError(f"field {path} of {a.msgtype} is a {type(obj).__name__}, not a number, vector or quaternion")
            self.cols[signal] = slice(start, len(leaves))
        self.getter = (
            operator.attrgetter(*leaves)
            if len(leaves) > 1
            else (lambda m, g=operator.attrgetter(leaves[0]): (g(m),))
            if leaves
            else (lambda m: ())
        )
        self.width = len(leaves)
        # stamps exactly (int64 ns), values as float32 (7 significant digits): memory is what a
        # large bag costs, not precision (0.1 mm at 1 km)
        self.stamp = np.zeros(count, dtype=np.int64)
        self.buf = np.empty((count, self.width - len(self.stamp_cols)), dtype=np.float32)
        self.rows: list[tuple] = []
        self.log = array("q")
        self.abuf = {s: np.full((count, w), np.nan, dtype=np.float32) for s, _, w in self.arrays}
        self.texts: dict[str, list[str]] = {s: [] for s, _ in self.text}

    def add(self, msg: Any, log_ns: int) -> None:
        if self.n >= self.count:
            raise LogError(None, f"{self.a.topic}: more messages than the index says ({self.count})")
        self.rows.append(self.getter(msg))
        self.log.append(log_ns)
        for signal, get, width in self.arrays:
            v = np.asarray(get(msg), dtype=float).ravel()[:width]
            self.abuf[signal][self.n, : len(v)] = v
        for signal, get in self.text:
            self.texts[signal].append(get(msg))
        self.n += 1
        if len(self.rows) >= CHUNK:
            self.flush()

    def flush(self) -> None:
        if self.rows:
            k = len(self.rows)
            end = self.n
            chunk = np.array(self.rows, dtype=float).reshape(k, self.width)
            if self.stamp_cols == (0, 1):
                self.stamp[end - k : end] = chunk[:, 0].astype(np.int64) * 1_000_000_000 + chunk[:, 1].astype(np.int64)
            elif self.stamp_cols == (0,):
                self.stamp[end - k : end] = np.round(chunk[:, 0] * self.a.spec.stamp_scale()).astype(np.int64)
            self.buf[end - k : end] = chunk[:, len(self.stamp_cols) :]
            self.rows = []

    def finish(self) -> RawSeries:
        self.flush()
        n = self.n
        buf = self.buf[:n]
        off = len(self.stamp_cols)
        values = {
            s: (buf[:, sl.start - off : sl.stop - off] if sl.stop - sl.start > 1 else buf[:, sl.start - off])
            for s, sl in self.cols.items()
        }
        for s, b in self.abuf.items():
            values[s] = b[:n] if b.shape[1] > 1 else b[:n, 0]
        a = self.a
        return RawSeries(
            a.role, a.topic, a.msgtype, a, self.stamp[:n], np.frombuffer(self.log, dtype=np.int64).copy(), values, self.texts
        )


def _reorder(getter: Callable[[Any], Any]) -> Callable[[Any], Any]:
    def get(msg: Any) -> Any:
        q = getter(msg)
        return (q[3], q[0], q[1], q[2])

    return get


def _indexer(path: str) -> Callable[[Any], Any]:
    m = _INDEX.match(path)
    get, i = operator.attrgetter(m.group(1)), int(m.group(2))
    return lambda msg: get(msg)[i]


# ---- reading ------------------------------------------------------------------------------------
def _hint(exc: BaseException) -> str:
    text = str(exc)
    hint = next((h for k, h in _HINTS if k in text), "cannot be read as a ROS bag")
    return f"{hint} ({type(exc).__name__}: {text[:200]})"


def read_bag(path: Path, mapping: Mapping | None = None, progress: bool = False, roles: set[str] | None = None) -> BagContents:
    """Read a ROS bag's topics and the series of every role found (see :mod:`.mapping`).

    Raises :class:`LogError` naming the file for anything unreadable; never returns a partial read.
    """
    check_bag_path(path)
    fmt = bag_format(path)
    try:
        return _read(path, fmt, mapping, progress, roles)
    except LogError as exc:
        if exc.path is None:
            raise LogError(path, exc.problem) from None
        raise
    except (KeyboardInterrupt, MemoryError):
        raise
    except Exception as exc:  # rosbags raises many types for bad files (AnyReaderError, KeyError, UnicodeDecodeError, ...)
        raise LogError(path, _hint(exc)) from None


def _read(path: Path, fmt: str, mapping: Mapping | None, progress: bool, roles: set[str] | None) -> BagContents:
    notes: list[str] = []
    ros1 = fmt == "ros1"
    with AnyReader([path], default_typestore=fallback_typestore(ros1)) as reader:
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
        for a in assigned.values():
            ts = reader.typestore if a.msgtype in own else fallback
            if a.msgtype not in own:
                notes.append(f"{a.topic}: the file has no definition of {a.msgtype}; decoded with the shipped one")
            deser[a.topic] = ts.deserialize_ros1 if ros1 else ts.deserialize_cdr
        if missing:
            used = {a.msgtype for a in assigned.values()}
            names = ", ".join(f"{ty} ({', '.join(t for t, x in topics.items() if x == ty)})" for ty in missing if ty not in used)
            if names:
                notes.append(f"no definition for message type(s) {names}: those topics were skipped")
        by_topic = {a.topic: a for a in assigned.values()}
        conns = [c for c in reader.connections if c.topic in by_topic]
        extractors: dict[str, _Extractor] = {}
        total = sum(counts[t] for t in by_topic)
        bar = None
        if progress and total > 200_000:
            from tqdm import tqdm

            bar = tqdm(total=total, unit="msg", unit_scale=True, desc=path.name, file=sys.stderr, leave=False)
        topic = ""
        k = 0
        try:
            for conn, log_ns, raw in reader.messages(connections=conns) if conns else ():
                topic = conn.topic
                ex = extractors.get(topic)
                if ex is None:
                    a = by_topic[topic]
                    msg = deser[topic](raw, conn.msgtype)
                    try:
                        ex = extractors[topic] = _Extractor(a, msg, counts[topic], deser[topic])
                    except (AttributeError, ValueError) as exc:
                        raise LogError(
                            path, f"{topic} ({conn.msgtype}): cannot read the {a.role} fields {a.paths} ({exc})"
                        ) from None
                    ex.add(msg, log_ns)
                else:
                    ex.add(ex.deserialize(raw, conn.msgtype), log_ns)
                k += 1
                if bar is not None and k % 50_000 == 0:
                    bar.update(50_000)
        except LogError:
            raise
        except (KeyboardInterrupt, MemoryError):
            raise
        except Exception as exc:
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
            stats.append(TopicStat(t, topics[t], counts[t], first, last, role_of.get(t)))
        start = int(reader.start_time) if reader.message_count else 0
    return BagContents(fmt, stats, raw_series, notes, start)


def topic_times(path: Path, progress: bool = False) -> dict[str, tuple[int, float, float]]:
    """Per topic: (count, first, last bag time in s from the bag start), reading raw messages only."""
    check_bag_path(path)
    try:
        with AnyReader([path], default_typestore=fallback_typestore(bag_format(path) == "ros1")) as reader:
            start = reader.start_time if reader.message_count else 0
            first: dict[str, int] = {}
            last: dict[str, int] = {}
            n: dict[str, int] = {}
            bar = None
            if progress and reader.message_count > 200_000:
                from tqdm import tqdm

                bar = tqdm(total=reader.message_count, unit="msg", unit_scale=True, desc=path.name, file=sys.stderr, leave=False)
            for k, (conn, t, _) in enumerate(reader.messages()):
                topic = conn.topic
                if topic not in first:
                    first[topic] = t
                    n[topic] = 0
                last[topic] = t
                n[topic] += 1
                if bar is not None and k % 50_000 == 0:
                    bar.update(50_000)
            if bar is not None:
                bar.close()
            return {tp: (n[tp], (first[tp] - start) / 1e9, (last[tp] - start) / 1e9) for tp in first}
    except LogError:
        raise
    except (KeyboardInterrupt, MemoryError):
        raise
    except Exception as exc:
        raise LogError(path, _hint(exc)) from None
