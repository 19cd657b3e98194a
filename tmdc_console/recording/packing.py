# cython: boundscheck=True, wraparound=True, annotation_typing=False
# (compiled as the Python it is: negative indices and annotations keep their Python meaning)
"""Fast CDR for fixed-layout ROS 2 messages: templates made by rosbags, numbers packed by struct.

Building a nav_msgs/Odometry with rosbags' classes and ``serialize_cdr`` costs ~8 us; most of
the recorder's messages have a fixed layout (or one that changes only with a rarely-changing
string such as the preset), so :class:`Layout` serialises each layout once with rosbags, and
:class:`Group` joins the messages one call writes -- MCAP record headers included -- into one
template whose numbers a single ``struct.pack`` call fills (~1 us for three messages). Every
group is checked against rosbags' own serializer when it is built and falls back to it on any
difference. What is recorded, and when, is :mod:`.writer`'s; the MCAP records are
:mod:`.mcapfile`'s (:data:`~.mcapfile.MESSAGE_HEADER`, :class:`~.mcapfile.RecordSet`).
"""

from __future__ import annotations

import copy
import functools
import struct
import warnings
from collections.abc import Sequence
from types import CodeType
from typing import Any

from rosbags.interfaces import Nodetype
from rosbags.typesys.store import Typestore

from .mcapfile import MESSAGE_HEADER, RecordSet

_PRIM = {
    "bool": "?",
    "byte": "B",
    "char": "B",
    "int8": "b",
    "uint8": "B",
    "int16": "h",
    "uint16": "H",
    "int32": "i",
    "uint32": "I",
    "int64": "q",
    "uint64": "Q",
    "float32": "f",
    "float64": "d",
}


def _walk(ts: Typestore, msg: Any, path: tuple, pos: int, where: dict[tuple, int], leaves: list[list], group: int | None) -> int:
    """Advance ``pos`` (CDR offset after the 4-byte encapsulation) over ``msg``; collect the
    (path, struct char, offset) of every primitive inside the requested groups."""
    for name, (kind, detail) in ts.fielddefs[msg.__msgtype__][1]:
        p = (*path, name)
        g = group if group is not None else where.get(p)
        value = getattr(msg, name)
        if kind == Nodetype.NAME:
            pos = _walk(ts, value, p, pos, where, leaves, g)
        elif kind == Nodetype.BASE:
            pos = _base(detail[0], value, p, pos, leaves, g)
        else:  # ARRAY or SEQUENCE; a sequence has a uint32 count (kept in the template)
            (ekind, edetail), _ = detail
            if kind == Nodetype.SEQUENCE:
                pos = -(-pos // 4) * 4 + 4
            for i, item in enumerate(value):
                if ekind == Nodetype.NAME:
                    pos = _walk(ts, item, (*p, i), pos, where, leaves, g)
                else:
                    pos = _base(edetail[0], item, (*p, i), pos, leaves, g)
    return pos


def _base(typ: str, value: Any, path: tuple, pos: int, leaves: list[list], group: int | None) -> int:
    if typ == "string":
        if group is not None:
            raise ValueError(f"field {'.'.join(map(str, path))} is a string; a patch group holds only numbers")
        return -(-pos // 4) * 4 + 4 + len(value.encode()) + 1
    char = _PRIM[typ]
    size = struct.calcsize(char)
    pos = -(-pos // size) * size
    if group is not None:
        leaves[group].append((path, char, pos))
    return pos + size


def _path(dotted: str) -> tuple:
    """``"transforms.0.header.stamp"`` -> ("transforms", 0, "header", "stamp"): the keys
    :func:`_walk` builds (an item's index as a number)."""
    return tuple(int(k) if k.isdigit() else k for k in dotted.split("."))


def _set(msg: Any, path: tuple, value: Any) -> None:
    for key in path[:-1]:
        msg = msg[key] if isinstance(key, int) else getattr(msg, key)
    if isinstance(path[-1], int):
        msg[path[-1]] = value
    else:
        setattr(msg, path[-1], value)


class Layout:
    """One message layout: its CDR bytes made by rosbags from ``sample``, and where the numbers
    of ``groups`` sit in them.

    ``groups``: tuples of dotted field paths, in the order they come in the message (an item of
    a sequence or an array by its index: ``"transforms.0.transform"``); their primitives (in
    message-definition order, e.g. Quaternion is x, y, z, w) are the values :meth:`slow` and a
    :class:`Group` take. Strings and sequence lengths are those of
    ``sample`` and stay constant. ``sample`` must not share mutable parts between fields (the
    rosbags fallback sets leaves on a deep copy of it).
    """

    def __init__(self, ts: Typestore, sample: Any, groups: Sequence[Sequence[str]]) -> None:
        self._ts, self._sample, self.msgtype = ts, sample, sample.__msgtype__
        where = {_path(path): gi for gi, paths in enumerate(groups) for path in paths}
        leaves: list[list] = [[] for _ in groups]
        _walk(ts, sample, (), 0, where, leaves, None)
        self.cdr = bytes(ts.serialize_cdr(sample, self.msgtype))
        flat = sum(leaves, [])
        # offsets in the CDR bytes (after the 4-byte encapsulation header)
        self.leaves = [(char, 4 + off) for _, char, off in flat]
        self.paths = [path for path, _, _ in flat]
        if [off for _, off in self.leaves] != sorted(off for _, off in self.leaves):
            raise ValueError(f"{self.msgtype}: patch groups must come in message order")
        self._probe_cdr: bytes | None = None

    @property
    def probe(self) -> tuple:
        """Distinct numbers for the layout's values, to check a template against :meth:`slow`."""
        return tuple(
            (k % 2 == 1) if char == "?" else (k % 100 + 1) if char in "bBhHiIqQ" else k + 0.25
            for k, (char, _) in enumerate(self.leaves, 1)
        )

    def probe_cdr(self) -> bytes:
        """:meth:`slow` of :attr:`probe`, made once."""
        if self._probe_cdr is None:
            self._probe_cdr = self.slow(*self.probe)
        return self._probe_cdr

    def slow(self, *values: Any) -> bytes:
        """The CDR bytes for ``values`` made by rosbags itself (the reference)."""
        msg = copy.deepcopy(self._sample)
        for path, value in zip(self.paths, values, strict=True):
            _set(msg, path, value)
        return bytes(self._ts.serialize_cdr(msg, self.msgtype))


@functools.lru_cache(maxsize=256)
def _compiled(source: str) -> CodeType:
    """Generated code, compiled once: groups that differ only in their constants (a preset's
    name, the loops that ticked) share the text, and compiling is most of a group's set-up."""
    return compile(source, "<recording layout>", "exec")


class Group:
    """The MCAP message records one Recorder call writes, as one template and one Struct.

    Values of :meth:`pack`, per record in order: log time and publish time (ns), then the
    record's layout values. ``records`` is (channel id, offset) of each record in the bytes.
    """

    def __init__(self, parts: Sequence[tuple[int, Layout]]) -> None:
        template = bytearray()
        leaves: list[tuple[str, int]] = []
        records = []
        for cid, lay in parts:
            start = len(template)
            records.append((cid, start))
            template += MESSAGE_HEADER.pack(5, 22 + len(lay.cdr), cid, 0, 0, 0) + lay.cdr
            leaves += [(char, start + off) for char, off in [("Q", 15), ("Q", 23)] + [(c, 31 + o) for c, o in lay.leaves]]
        # One struct for all the records: numbers where the values go, pad bytes where the
        # template is zero (CDR alignment, zero covariances), and the template's own bytes as
        # constant "s" fields elsewhere (record headers, strings, lengths) -- so :meth:`pack`
        # is one C call. Its Python wrapper is generated once per layout.
        fmt, cursor, args, consts = "<", 0, [], {}
        for i, (char, off) in enumerate(leaves):
            gap = template[cursor:off]
            if gap and any(gap):
                name = f"_c{len(consts)}"
                consts[name] = bytes(gap)
                fmt += f"{len(gap)}s"
                args.append(name)
            elif gap:
                fmt += f"{len(gap)}x"
            fmt += char
            args.append(f"a{i}")
            cursor = off + struct.calcsize(char)
        rest = template[cursor:]
        if rest and any(rest):
            consts["_tail"] = bytes(rest)
            fmt += f"{len(rest)}s"
            args.append("_tail")
        elif rest:
            fmt += f"{len(rest)}x"
        params = ", ".join(f"a{i}" for i in range(len(leaves)))
        # stamped(ns, sec, nsec, *numbers): the same with each record's log time, publish time
        # and header stamp taken from one stamp (every layout here starts with header.stamp)
        stamp_of: dict[str, str] = {}
        k, plain = 0, []
        for lay in (lay for _, lay in parts):
            if [p[-2:] for p in lay.paths[:2]] != [("stamp", "sec"), ("stamp", "nanosec")]:
                raise ValueError(f"{lay.msgtype}: a recorded layout starts with header.stamp")
            stamp_of.update({f"a{k}": "ns", f"a{k + 1}": "ns", f"a{k + 2}": "sec", f"a{k + 3}": "nsec"})
            plain += [f"a{k + 4 + j}" for j in range(len(lay.leaves) - 2)]
            k += 2 + len(lay.leaves)
        stamped_args = ", ".join(stamp_of.get(a, a) for a in args)
        space: dict[str, Any] = {"_pack": struct.Struct(fmt).pack, **consts}
        exec(  # noqa: S102 - our own generated code: one call of one struct
            _compiled(
                f"def pack({params}):\n    return _pack({', '.join(args)})\n"
                f"def stamped(ns, sec, nsec, {', '.join(plain)}):\n    return _pack({stamped_args})\n"
            ),
            space,
        )
        self._fast = space["pack"]
        self.stamped = space["stamped"]
        self.template = bytes(template)
        self.records = RecordSet(records)
        self._layouts = [lay for _, lay in parts]
        self.pack = self._fast
        # The self-check: the template's bytes for distinct numbers against rosbags' -- each
        # record's CDR and header. A layout's probe numbers are its own wherever it sits, so its
        # rosbags bytes are made once (a combined call's group reuses those of its parts).
        probe = self._probe()
        fast = bytes(self._fast(*probe))
        made = []
        for i, (cid, _) in enumerate(records):
            v = self._split(probe, i)
            cdr = self._slow_record(probe, i)
            made.append(MESSAGE_HEADER.pack(5, 22 + len(cdr), cid, 0, v[0], v[1]) + cdr)
        if fast != b"".join(made):
            warnings.warn(
                f"recording: fast CDR layout of {self._layouts[0].msgtype} disagrees with rosbags; using rosbags", stacklevel=2
            )
            self.use_rosbags()

    def use_rosbags(self) -> None:
        """Serialise with rosbags from now on, :meth:`pack` and :meth:`stamped` alike (the
        recorder calls ``stamped``)."""
        self.pack = self._slow
        counts = [len(lay.leaves) - 2 for lay in self._layouts]  # each layout's numbers after its stamp

        def stamped(ns: int, sec: int, nsec: int, *plain: Any) -> bytes:
            values: list = []
            k = 0
            for n in counts:
                values += [ns, ns, sec, nsec, *plain[k : k + n]]
                k += n
            return self._slow(*values)

        self.stamped = stamped

    def _probe(self) -> list:
        values: list = []
        for r, lay in enumerate(self._layouts):
            values += [10**9 + 2 * r, 10**9 + 2 * r + 1, *lay.probe]
        return values

    def _split(self, values: Sequence[Any], i: int) -> Sequence[Any]:
        start = sum(2 + len(lay.leaves) for lay in self._layouts[:i])
        return values[start : start + 2 + len(self._layouts[i].leaves)]

    def _slow_record(self, values: Sequence[Any], i: int) -> bytes:
        """Record ``i``'s CDR bytes for ``values`` (the probe's) by rosbags."""
        v = tuple(self._split(values, i)[2:])
        lay = self._layouts[i]
        return lay.probe_cdr() if v == lay.probe else lay.slow(*v)

    def _slow(self, *values: Any) -> bytes:
        out = bytearray()
        for i, ((cid, _), lay) in enumerate(zip(self.records.records, self._layouts, strict=True)):
            v = self._split(values, i)
            cdr = lay.slow(*v[2:])
            out += MESSAGE_HEADER.pack(5, 22 + len(cdr), cid, 0, v[0], v[1]) + cdr
        return bytes(out)


def joined(*groups: Group) -> RecordSet:
    """Where the records of ``groups``' buffers sit once the buffers are joined in this order."""
    out, base = [], 0
    for g in groups:
        out += [(cid, base + off) for cid, off in g.records.records]
        base += len(g.template)
    return RecordSet(out)
