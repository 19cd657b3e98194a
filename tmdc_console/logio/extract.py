"""Pulling one topic's signals out of its messages into preallocated numpy arrays (the
rosbag reader's extraction step, :mod:`.rosbag`): the layout worked out on the first message,
the wanted numbers read from the serialized bytes where :mod:`.rawdecode` agrees with rosbags.
"""

from __future__ import annotations

import operator
import re
import struct
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .errors import LogError
from .mapping import NO_HEADER, Assignment
from .rawdecode import CHECKS, Group, Layout, Node, Unsupported, Want, read_u32

CHUNK = 8192  # messages gathered (as bytes, or as tuples of numbers) before one numpy copy
RAW_DECODE = True  # read the wanted numbers from the serialized bytes (see rawdecode); False: rosbags decodes all
MAX_CHANNELS = 32  # variable-length arrays (RC channels, joystick axes) are cut to this width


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
    owned: bool = False  # the arrays belong to this series alone: normalisation may convert them in place


_INDEX = re.compile(r"^(.*)\[(\d+)\]$")


def _resolve(msg: Any, path: str) -> Any:
    m = _INDEX.match(path)
    obj = operator.attrgetter(m.group(1) if m else path)(msg)
    return obj[int(m.group(2))] if m else obj


class Extractor:
    """Pulls one topic's signals out of its messages into preallocated arrays.

    The layout is worked out on the first message (decoded by rosbags): scalars, vectors and
    quaternions become leaves of one ``operator.attrgetter``, arrays are copied separately. When
    every signal is a number, the wanted fields are then read from the serialized bytes instead
    (:mod:`.rawdecode`, checked against rosbags' decoding per layout); rows are gathered per
    :data:`CHUNK` and converted with one numpy copy.

    Values are kept as float32 (7 significant digits: memory is what a large bag costs, not
    precision, 0.1 mm at 1 km), one array per signal so that normalisation can free each as it
    converts it; stamps exactly (int64 ns).
    """

    def __init__(
        self,
        a: Assignment,
        first: Any,
        count: int,
        deserialize: Callable[[bytes, str], Any],
        msgtype: str = "",
        fielddefs: dict[str, Any] | None = None,
        ros1: bool = False,
    ) -> None:
        self.a, self.count, self.deserialize = a, count, deserialize
        self.msgtype = msgtype or a.msgtype
        self.n = 0  # messages added
        self.k = 0  # of which in the current chunk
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
        wants: list[Want] = []
        self.text: list[tuple[str, Callable[[Any], Any]]] = []
        for signal, path in a.paths.items():
            obj = _resolve(first, path)
            start = len(leaves)
            if hasattr(obj, "w") and hasattr(obj, "x"):  # geometry_msgs/Quaternion -> (w, x, y, z)
                leaves += [f"{path}.{c}" for c in "wxyz"]
            elif hasattr(obj, "x") and hasattr(obj, "z"):  # Vector3 / Point
                leaves += [f"{path}.{c}" for c in "xyz"]
            elif isinstance(obj, np.ndarray):
                width = min(max(len(obj), 8 if signal in ("channels", "outputs") else 0), MAX_CHANNELS) if obj.ndim == 1 else 0
                if width == 0:
                    raise ValueError(f"field {path} is an empty or nested array")
                getter = operator.attrgetter(path)
                perm = None
                if signal == "quat" and spec.quat_order == "xyzw":
                    getter, perm = _reorder(getter), (3, 0, 1, 2)
                self.arrays.append((signal, getter, max(width, 1)))
                wants.append(Want(path, width=max(width, 1), perm=perm))
                continue
            elif isinstance(obj, str):
                self.text.append((signal, operator.attrgetter(path)))
                continue
            elif isinstance(obj, bool | int | float | np.number):
                leaves.append(path)
                m = _INDEX.match(path)
                if m:  # an element of an array: attrgetter cannot index
                    leaves.pop()
                    self.arrays.append((signal, _indexer(path), 1))
                    wants.append(Want(m.group(1), width=1, index=int(m.group(2))))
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
        self.stamp = np.zeros(count, dtype=np.int64)
        self.log = np.zeros(count, dtype=np.int64)
        self.out = {s: np.empty((count, sl.stop - sl.start), dtype=np.float32) for s, sl in self.cols.items()}
        self.aout = {s: np.full((count, w), np.nan, dtype=np.float32) for s, _, w in self.arrays}
        self.texts: dict[str, list[str]] = {s: [] for s, _ in self.text}
        self.rows: list[tuple] = []  # rows decoded by rosbags in this chunk, and their places in it
        self.row_idx: list[int] = []
        self.logs: list[int] = []
        self.finished = 0
        self.layout: Layout | None = None
        if fielddefs is not None and not self.text and RAW_DECODE:
            try:
                self.layout = Layout(fielddefs, self.msgtype, leaves[:], wants, ros1)
            except (KeyError, Unsupported):
                self.layout = None

    # ---- one message --------------------------------------------------------------------------
    def add(self, msg: Any, log_ns: int) -> None:
        """A message decoded by rosbags."""
        if self.n >= self.count:
            raise LogError(None, f"{self.a.topic}: more messages than the index says ({self.count})")
        self.rows.append(self.getter(msg))
        self.row_idx.append(self.k)
        n = self.n
        for signal, get, width in self.arrays:
            v = np.asarray(get(msg), dtype=float).ravel()[:width]
            self.aout[signal][n, : len(v)] = v
        for signal, get in self.text:
            self.texts[signal].append(get(msg))
        self.logs.append(log_ns)
        self.n = n + 1
        self.k += 1
        if self.k >= CHUNK:
            self.flush()

    def feed(self, raw: bytes, log_ns: int) -> None:
        """A serialized message: gathered with its layout's group when that layout is checked."""
        node = self.layout.root  # type: ignore[union-attr]
        try:
            while type(node) is Node:
                off = node.off
                node = node.kids[raw[off : off + 4 + read_u32(raw, off)[0]] if node.is_str else raw[off : off + 4]]
            g = node[len(raw)]
        except (KeyError, TypeError, struct.error):
            g = None
        if g is None or not g.hot:
            self.first(raw, log_ns, g)
            return
        if self.n >= self.count:
            raise LogError(None, f"{self.a.topic}: more messages than the index says ({self.count})")
        g.raws.append(raw)
        g.idx.append(self.k)
        self.logs.append(log_ns)
        self.n += 1
        self.k += 1
        if self.k >= CHUNK:
            self.flush()

    def first(self, raw: bytes, log_ns: int, g: Group | None = None, msg: Any = None) -> None:
        """A message of a layout not (yet) trusted: decoded by rosbags (which raises for a damaged
        one, as without the raw reader) and compared with the raw reading of its layout."""
        if msg is None:
            msg = self.deserialize(raw, self.msgtype)
        if g is None and self.layout is not None and self.layout.enabled:
            try:
                g = self.layout.group(raw)
            except MemoryError:
                raise
            except Exception:  # noqa: BLE001 - Unsupported, or a definition this reader gets wrong: rosbags reads the topic
                self.layout.enabled = False
        if g is not None and not g.hot and not g.slow:
            try:
                mat, arrs = g.decode(raw, 1)
            except MemoryError:
                raise
            except Exception:  # noqa: BLE001 - the fast decoder gave up: rosbags decodes this message
                g.slow = True
                self.add(msg, log_ns)
                return
            fast = [mat[0]]
            slow = [np.asarray(self.getter(msg), dtype=float).reshape(-1)]
            for (_, get, width), vals in zip(self.arrays, arrs, strict=True):
                row = np.full(width, np.nan)
                if vals is not None:
                    row[: vals.shape[1]] = vals[0]
                fast.append(row)
                v = np.asarray(get(msg), dtype=float).ravel()[:width]
                row = np.full(width, np.nan)
                row[: len(v)] = v
                slow.append(row)
            if np.array_equal(np.concatenate(fast), np.concatenate(slow), equal_nan=True):
                g.checks += 1
                g.hot = g.checks >= CHECKS
            else:
                g.slow = True
        self.add(msg, log_ns)

    # ---- chunks -------------------------------------------------------------------------------
    def flush(self) -> None:
        k = self.k
        if not k:
            return
        end = self.n
        start = end - k
        mat = np.empty((k, self.width), dtype=np.float64)
        if self.rows:
            mat[self.row_idx] = np.array(self.rows, dtype=float).reshape(len(self.rows), self.width)
            self.rows, self.row_idx = [], []
        for g in self.layout.groups if self.layout is not None else ():
            m = len(g.raws)
            if not m:
                continue
            gm, arrs = g.decode(b"".join(g.raws), m)
            if m == k:  # the whole chunk
                idx: Any = slice(None)
                rows: Any = slice(start, end)
            else:
                idx = np.array(g.idx)
                rows = idx + start
            mat[idx] = gm
            for (signal, _, _), vals in zip(self.arrays, arrs, strict=True):
                if vals is not None:
                    self.aout[signal][rows, : vals.shape[1]] = vals
            g.raws, g.idx = [], []
        if self.stamp_cols == (0, 1):
            self.stamp[start:end] = mat[:, 0].astype(np.int64) * 1_000_000_000 + mat[:, 1].astype(np.int64)
        elif self.stamp_cols == (0,):
            self.stamp[start:end] = np.round(mat[:, 0] * self.a.spec.stamp_scale()).astype(np.int64)
        for s, sl in self.cols.items():
            self.out[s][start:end] = mat[:, sl]
        self.log[start:end] = self.logs
        self.logs = []
        self.k = 0

    def finish(self) -> RawSeries:
        """The role's raw series; a topic read for several roles gives each its own arrays."""
        self.flush()
        self.finished += 1
        copy = self.finished > 1
        values: dict[str, np.ndarray] = {}
        for s, b in (*self.out.items(), *self.aout.items()):
            v = b if b.shape[1] > 1 else b[:, 0]
            values[s] = v.copy() if copy else v
        a = self.a
        texts = self.texts if not copy else {s: list(t) for s, t in self.texts.items()}
        stamp, log = (self.stamp.copy(), self.log.copy()) if copy else (self.stamp, self.log)
        return RawSeries(a.role, a.topic, a.msgtype, a, stamp, log, values, texts, owned=True)


def _reorder(getter: Callable[[Any], Any]) -> Callable[[Any], Any]:
    def get(msg: Any) -> Any:
        q = getter(msg)
        return (q[3], q[0], q[1], q[2])

    return get


def _indexer(path: str) -> Callable[[Any], Any]:
    m = _INDEX.match(path)
    get, i = operator.attrgetter(m.group(1)), int(m.group(2))
    return lambda msg: get(msg)[i]
