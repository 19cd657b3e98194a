"""The few numbers the importer keeps, read straight from serialized messages (CDR or ROS 1).

rosbags turns every field of every message into Python objects; the importer keeps a handful of
numbers per message. In a message made of numbers, fixed arrays, sequences and strings, the byte
offsets of the wanted fields depend only on the strings and sequence lengths before them. So a
message's layout is worked out once by walking its type definition (:class:`Layout`), keyed by
the bytes of its strings and sequence counts and its size, and the messages that share a layout
are gathered as bytes and decoded in bulk with a numpy structured dtype (:class:`Group`).

The decoding stays rosbags': a group is used only after the first :data:`CHECKS` messages of that
layout, deserialised by rosbags, gave exactly the same numbers. A message whose strings, sequence
lengths and size equal those of a checked one takes the same path through rosbags' deserialiser
(strings are compared byte for byte, so they are valid too); anything else - a new layout,
big-endian CDR, a size rosbags would refuse - goes through rosbags (and fails there as before).
"""

from __future__ import annotations

import struct
from dataclasses import dataclass
from typing import Any

import numpy as np
from rosbags.interfaces import Nodetype

CHECKS = 2  # messages of a layout decoded by rosbags and compared before the layout is trusted
MAX_GROUPS = 512  # layouts per topic (distinct frame ids x sizes); beyond, messages go through rosbags

read_u32 = struct.Struct("<I").unpack_from  # a string length or sequence count
#: rosbags base type -> numpy dtype (as rosbags decodes it: byte is int8, char uint8)
_PRIM = {
    "bool": "?",
    "byte": "i1",
    "char": "u1",
    "int8": "i1",
    "uint8": "u1",
    "int16": "<i2",
    "uint16": "<u2",
    "int32": "<i4",
    "uint32": "<u4",
    "int64": "<i8",
    "uint64": "<u8",
    "float32": "<f4",
    "float64": "<f8",
}


class Unsupported(Exception):
    """The type holds something this reader does not lay out (float128, wide strings, ...)."""


class Malformed(Exception):
    """This message does not fit its definition (rosbags will say how)."""


@dataclass(frozen=True)
class Want:
    """One wanted field: a dotted path to a number (``width`` 0), an element of an array or
    sequence (``index``), or the first ``width`` values of one (``perm``: reorder them)."""

    path: str
    width: int = 0
    index: int | None = None
    perm: tuple[int, ...] | None = None


class Node:
    """A string or sequence count in the trie of layouts: its offset and the layouts below it."""

    __slots__ = ("off", "is_str", "kids")

    def __init__(self, off: int, is_str: bool) -> None:
        self.off, self.is_str = off, is_str
        self.kids: dict[bytes, Any] = {}


class Group:
    """Messages of one layout and size: their bytes gathered until the next bulk decode."""

    __slots__ = ("dtype", "scalars", "bools", "arrays", "raws", "idx", "checks", "hot", "slow")

    def __init__(
        self,
        dtype: np.dtype,
        scalars: list[str],
        arrays: list[tuple[str, int, tuple[int, ...] | None]],
        bools: frozenset[str] = frozenset(),
    ) -> None:
        self.dtype = dtype
        self.scalars = scalars  # field names, in the order of the scalar columns
        self.bools = bools  # scalar fields that are bools (read as bytes: any non-zero is True, as in rosbags)
        self.arrays = arrays  # (field name or "", values present, permutation) per array signal
        self.raws: list[bytes] = []
        self.idx: list[int] = []
        self.checks = 0
        self.hot = False  # checked: messages of this layout are decoded here
        self.slow = False  # did not check out: they go through rosbags

    def decode(self, data: bytes, m: int) -> tuple[np.ndarray, list[np.ndarray | None]]:
        """(m, scalars) float64 and per array signal (m, present) float64 values (None: none)."""
        arr = np.frombuffer(data, dtype=self.dtype, count=m)
        mat = np.empty((m, len(self.scalars)), dtype=np.float64)
        for j, name in enumerate(self.scalars):
            mat[:, j] = arr[name] != 0 if name in self.bools else arr[name]
        out: list[np.ndarray | None] = []
        for name, _present, perm in self.arrays:
            if not name:
                out.append(None)
                continue
            vals = arr[name].reshape(m, -1).astype(np.float64)
            out.append(vals[:, list(perm)] if perm is not None else vals)
        return mat, out


class Layout:
    """The wanted fields of one message type, per layout (see the module docstring)."""

    def __init__(self, fielddefs: dict[str, Any], msgtype: str, scalars: list[str], arrays: list[Want], ros1: bool) -> None:
        from rosbags.typesys.base import normalize_fieldname  # noqa: PLC0415 - rosbags loads only when this runs

        self.fielddefs, self.msgtype, self.ros1 = fielddefs, msgtype, ros1
        self._fields: dict[str, list[tuple[str, Any]]] = {}
        self._norm = normalize_fieldname
        self.scalars = scalars
        self.arrays = arrays
        self.base = 0 if ros1 else 4  # CDR: 4 bytes of encapsulation header before the payload
        self.root: Any = None
        self.groups: list[Group] = []
        self.enabled = True  # False: new layouts are not made (the type holds something unsupported)
        wanted = set(scalars)
        for w in arrays:
            wanted.add(w.path)
        self.wanted = wanted
        self.fields(msgtype)  # unknown type -> KeyError now, not per message

    def fields(self, typename: str) -> list[tuple[str, Any]]:
        f = self._fields.get(typename)
        if f is None:
            f = self._fields[typename] = [
                (self._norm(name), desc)
                for name, desc in self.fielddefs[typename][1]
                if not (self.ros1 and name == "structure_needs_at_least_one_member")
            ]
        return f

    # ---- walking one message ------------------------------------------------------------------
    def _align(self, p: int, a: int) -> int:
        return p if self.ros1 else (p + a - 1) & -a

    def _string(self, raw: bytes, p: int, dyn: list) -> int:
        p = self._align(p, 4)
        off = self.base + p
        if off + 4 > len(raw):
            raise Malformed("string length beyond the end")
        n = read_u32(raw, off)[0]
        end = off + 4 + n
        if end > len(raw) or (not self.ros1 and (n < 1 or raw[end - 1] != 0)):
            raise Malformed("bad string")
        try:
            raw[off + 4 : end - (0 if self.ros1 else 1)].decode()
        except UnicodeDecodeError:
            raise Malformed("string is not UTF-8") from None
        dyn.append((off, True, raw[off:end]))
        return p + 4 + n

    def _walk(self, raw: bytes, typename: str, p: int, prefix: str, dyn: list, found: dict) -> int:
        for name, desc in self.fields(typename):
            path = prefix + name
            kind = desc[0]
            if kind == Nodetype.NAME:
                p = self._walk(raw, desc[1], p, path + ".", dyn, found)
            elif kind == Nodetype.BASE:
                base = desc[1][0]
                if base == "string":
                    p = self._string(raw, p, dyn)
                    continue
                dt = _dtype(base)
                p = self._align(p, dt.itemsize)
                if path in self.wanted:
                    found[path] = (self.base + p, dt, None)
                p += dt.itemsize
            elif kind == Nodetype.ARRAY:
                sub, length = desc[1]
                if sub[0] == Nodetype.BASE and sub[1][0] == "string":
                    for _ in range(length):
                        p = self._string(raw, p, dyn)
                elif sub[0] == Nodetype.BASE:
                    dt = _dtype(sub[1][0])
                    p = self._align(p, dt.itemsize)
                    if path in self.wanted:
                        found[path] = (self.base + p, dt, length)
                    p += dt.itemsize * length
                else:
                    for i in range(length):
                        p = self._walk(raw, sub[1], p, f"{path}[{i}].", dyn, found)
            elif kind == Nodetype.SEQUENCE:
                sub = desc[1][0]
                p = self._align(p, 4)
                off = self.base + p
                if off + 4 > len(raw):
                    raise Malformed("sequence length beyond the end")
                n = read_u32(raw, off)[0]
                dyn.append((off, False, raw[off : off + 4]))
                p += 4
                if sub[0] == Nodetype.BASE and sub[1][0] == "string":
                    for _ in range(n):
                        p = self._string(raw, p, dyn)
                elif sub[0] == Nodetype.BASE:
                    dt = _dtype(sub[1][0])
                    if n:
                        p = self._align(p, dt.itemsize)
                    if self.base + p + dt.itemsize * n > len(raw):
                        raise Malformed("sequence longer than the message")
                    if path in self.wanted:
                        found[path] = (self.base + p, dt, n)
                    p += dt.itemsize * n
                else:
                    if self.base + p + n > len(raw):
                        raise Malformed("sequence longer than the message")
                    for i in range(n):
                        p = self._walk(raw, sub[1], p, f"{path}[{i}].", dyn, found)
            else:
                raise Unsupported(f"field {path}: node type {kind}")
        return p

    # ---- layouts ------------------------------------------------------------------------------
    def group(self, raw: bytes) -> Group | None:
        """The group of this message's layout (made on first sight); None if rosbags must read it."""
        if not self.enabled or len(self.groups) >= MAX_GROUPS:
            return None
        dyn: list[tuple[int, bool, bytes]] = []
        found: dict[str, tuple[int, np.dtype, int | None]] = {}
        if not self.ros1:
            if len(raw) < 4 or raw[:2] != b"\x00\x01":  # little-endian CDR only
                return None
            dyn.append((0, False, raw[:4]))
        try:
            end = self.base + self._walk(raw, self.msgtype, 0, "", dyn, found)
        except Malformed:
            return None
        if len(raw) < end or len(raw) > (end if self.ros1 else end + 3):  # rosbags' size rule
            return None
        # find or make the trie path: one node per string / sequence count, then the size
        parent: Any = None
        key: bytes | int = b""
        node = self.root
        for off, is_str, k in dyn:
            if node is None:
                node = Node(off, is_str)
                if parent is None:
                    self.root = node
                else:
                    parent.kids[key] = node
            elif not isinstance(node, Node) or node.off != off or node.is_str != is_str:
                return None  # cannot happen for a deterministic walk; be safe
            parent, key, node = node, k, node.kids.get(k)
        if node is None:
            node = {}
            if parent is None:
                self.root = node
            else:
                parent.kids[key] = node
        elif not isinstance(node, dict):
            return None
        g = node.get(len(raw))
        if g is None:
            g = node[len(raw)] = self._make_group(found, len(raw))
            self.groups.append(g)
        return g

    def _make_group(self, found: dict, size: int) -> Group:
        names: list[str] = []
        formats: list[Any] = []
        offsets: list[int] = []

        def add(off: int, dt: Any) -> str:
            names.append(f"f{len(names)}")
            formats.append(dt)
            offsets.append(off)
            return names[-1]

        scalars = []
        bools = set()
        slow = False
        for path in self.scalars:
            if path not in found or found[path][2] is not None:
                slow = True  # not a number where the first message had one
                break
            off, dt, _ = found[path]
            if dt.kind == "b":
                bools.add(add(off, np.dtype("u1")))
                scalars.append(names[-1])
            else:
                scalars.append(add(off, dt))
        arrays: list[tuple[str, int, tuple[int, ...] | None]] = []
        for w in self.arrays:
            if slow:
                break
            if w.path not in found or found[w.path][2] is None:
                slow = True
                break
            off, dt, count = found[w.path]
            if w.index is not None:
                if w.index >= count:
                    slow = True  # rosbags' path raises IndexError: let it
                    break
                arrays.append((add(off + w.index * dt.itemsize, dt), 1, None))
            elif w.perm is not None:
                need = max(w.perm) + 1
                if count < need:
                    slow = True
                    break
                arrays.append((add(off, (dt, (need,))), len(w.perm), w.perm))
            else:
                present = min(count, w.width)
                arrays.append((add(off, (dt, (present,))) if present else "", present, None))
        if slow:
            g = Group(np.dtype([("x", "u1")]), [], [])
            g.slow = True
            return g
        dtype = np.dtype({"names": names, "formats": formats, "offsets": offsets, "itemsize": size})
        return Group(dtype, scalars, arrays, frozenset(bools))


def _dtype(base: str) -> np.dtype:
    try:
        return np.dtype(_PRIM[base])
    except KeyError:
        raise Unsupported(f"base type {base}") from None
