"""PX4 ULog import with pyulog: topics by uORB message name, fields per ``mappings/px4_ulog.yaml``.

ULog stamps are microseconds since boot on one clock. Some topics are logged with a constant
timestamp (0, or the boot time of the module that published them): their samples are not used
for any role, and their rate is their count over the log's span (marked "unusable" stamps). A
file cut in the middle of a message (power loss, a copy of a log still being written) is refused
unless ``allow_truncated``. Motor outputs in PWM are normalised with the log's own
PWM_MAIN_MIN/PWM_MAIN_MAX (or PWM_MIN/PWM_MAX) parameters unless the mapping gives a range.
"""

from __future__ import annotations

import contextlib
import dataclasses
import fnmatch
import io
import mmap
from pathlib import Path

import numpy as np

from .errors import LogError
from .extract import RawSeries
from .mapping import Assignment, Mapping, load_mapping
from .model import ROLE_SIGNALS, TopicStat
from .rosbag import BagContents

ULOG_MAGIC = b"ULog\x01\x12\x35"
ULOG_MAPPING = Path(__file__).resolve().parent / "mappings" / "px4_ulog.yaml"
#: PWM range parameters, newest first: (min, max)
PWM_PARAMS = (("PWM_MAIN_MIN1", "PWM_MAIN_MAX1"), ("PWM_MAIN_MIN", "PWM_MAIN_MAX"), ("PWM_MIN", "PWM_MAX"))
_ulog_mapping: Mapping | None = None


def _shipped() -> Mapping:
    global _ulog_mapping
    if _ulog_mapping is None:
        _ulog_mapping = load_mapping(ULOG_MAPPING)
    return _ulog_mapping


def usable_stamps(ts: np.ndarray) -> bool:
    """False for a topic logged with (nearly) constant timestamps: its time changes between
    fewer than a tenth of its samples (PX4 logs a few topics with timestamp 0 or a stale one)."""
    return len(ts) < 2 or int(np.count_nonzero(np.diff(ts))) >= max(1, len(ts) // 10)


def pwm_range(params: dict[str, float]) -> tuple[tuple[float, float], str] | None:
    """The motors' PWM range from a ULog's parameters and the parameter names, or None."""
    for lo, hi in PWM_PARAMS:
        if lo in params and hi in params and float(params[hi]) > float(params[lo]) > 0:
            return (float(params[lo]), float(params[hi])), f"{lo}/{hi}"
    return None


def check_ulog(path: Path) -> int | None:
    """Check the ULog header and walk the message headers; return the byte offset where the file
    is cut in the middle of a message, or None if it ends on a message boundary."""
    if not path.exists():
        raise LogError(path, "does not exist")
    size = path.stat().st_size
    if size == 0:
        raise LogError(path, "empty file (0 bytes)")
    with path.open("rb") as fh:
        if size < 16 or fh.read(7) != ULOG_MAGIC:
            raise LogError(path, "not a PX4 ULog file (bad magic bytes)")
        data = fh.read() if size < 1 << 30 else None
    if data is None:  # past 1 GB, walk a map of the file instead of a copy
        with path.open("rb") as fh, mmap.mmap(fh.fileno(), 0, access=mmap.ACCESS_READ) as mm:
            return _walk(mm, 0)
    return _walk(data, 7)  # ``data`` starts after the 7 magic bytes


def _walk(data: bytes | mmap.mmap, base: int) -> int | None:
    """Walk the message headers (uint16 size, uint8 type) after the 16-byte file header; ``data``
    holds the file from byte ``base``. The file offset of a message cut short, or None."""
    pos, size = 16 - base, len(data)
    while pos + 3 <= size:
        end = pos + 3 + (data[pos] | (data[pos + 1] << 8))
        if end > size:
            return pos + base
        pos = end
    return pos + base if pos != size else None


def _columns(fields: dict[str, np.ndarray], spec: str) -> list[str] | None:
    """Field names a spec entry refers to: ``a``, ``a[0..k]`` (an array), ``a,b,c`` or ``a[2]``."""
    if "," in spec:
        names = [s.strip() for s in spec.split(",")]
        return names if all(n in fields for n in names) else None
    if spec in fields:
        return [spec]
    names = []
    while f"{spec}[{len(names)}]" in fields:
        names.append(f"{spec}[{len(names)}]")
    return names or None


def read_ulog(path: Path, mapping: Mapping | None = None, allow_truncated: bool = False) -> BagContents:
    """Read a ULog's topics and the role series. Raises :class:`LogError` naming the file."""
    from pyulog import ULog  # noqa: PLC0415 - pyulog loads only when this runs

    cut = check_ulog(path)
    notes: list[str] = []
    if cut is not None:
        if not allow_truncated:
            raise LogError(
                path,
                f"truncated ULog: the last message is cut at byte {cut} of {path.stat().st_size} (half-written? pass allow_truncated to read what is there)",
            )
        notes.append(f"truncated at byte {cut}: the last message was dropped")
    printed = io.StringIO()
    try:
        with contextlib.redirect_stdout(printed):
            ulog = ULog(str(path))
    except (KeyboardInterrupt, MemoryError):
        raise
    except Exception as exc:  # noqa: BLE001 - pyulog raises ULogException, struct.error, ValueError, IndexError ...
        raise LogError(path, f"cannot be read as a ULog ({type(exc).__name__}: {exc})") from None
    said = " ".join(printed.getvalue().split())
    if ulog.file_corruption or "corrupt" in said.lower():
        raise LogError(path, f"corrupt ULog ({said or 'pyulog detected a corruption'})")
    datasets = {}
    for d in ulog.data_list:
        if d.multi_id == 0 or d.name not in datasets:
            datasets[d.name] = d
    if not datasets:
        raise LogError(path, "ULog holds no logged data (only a header and definitions)")
    usable = {name: usable_stamps(d.data["timestamp"]) for name, d in datasets.items()}
    firsts = [_first_valid(d.data["timestamp"]) for n, d in datasets.items() if usable[n]]
    t_start = min((f for f in firsts if f is not None), default=0)
    params = dict(ulog.initial_parameters)
    mappings = ([mapping] if mapping else []) + [_shipped()]
    raw: dict[str, RawSeries] = {}
    role_of: dict[str, str] = {}
    for role in ROLE_SIGNALS:
        for m in mappings:
            for spec in m.roles.get(role, []):
                for name in sorted(n for n in datasets if fnmatch.fnmatchcase(n, spec.topic)):
                    fields = datasets[name].data
                    cols = {sig: _columns(fields, f) for sig, f in (spec.fields or {}).items()}
                    if not cols or any(c is None for c in cols.values()):
                        continue
                    if not usable[name]:
                        notes.append(f"{role}: {name} skipped, its timestamps are constant (logged without a time)")
                        continue
                    us = fields["timestamp"].astype(np.int64)
                    ok = us > 0  # timestamp 0: never stamped
                    if not ok.all():
                        notes.append(f"{name}: {int((~ok).sum())} sample(s) with timestamp 0 dropped")
                    us = us[ok]
                    if not len(us):
                        continue
                    values = {s: np.column_stack([fields[c][ok].astype(float) for c in cs]) for s, cs in cols.items()}
                    values = {s: (v[:, 0] if v.shape[1] == 1 else v) for s, v in values.items()}
                    if "quat" in values and spec.quat_order == "xyzw":
                        values["quat"] = values["quat"][:, [3, 0, 1, 2]]
                    if role == "motors" and spec.range is None:
                        found = pwm_range(params)
                        if found is not None:
                            spec = dataclasses.replace(spec, range=found[0])
                            notes.append(f"motors: {name} PWM range {found[0][0]:g}-{found[0][1]:g} us from the log's {found[1]}")
                    a = Assignment(role, name, f"ulog/{name}", spec, dict(spec.fields or {}))
                    raw[role] = RawSeries(role, name, a.msgtype, a, us * 1000, us * 1000, values)
                    role_of[name] = role
                    break
                if role in raw:
                    break
            if role in raw:
                break
            if m is mapping and role in mapping.roles:
                raise LogError(
                    path,
                    f"mapping {mapping.source} asks for {role} from {', '.join(s.topic for s in mapping.roles[role])}, which the ULog does not have (with those fields)",
                )
    stats = []
    for name in sorted(datasets):
        ts = datasets[name].data["timestamp"].astype(np.int64)
        valid = ts[ts > 0] if usable[name] else ts[:0]
        first = (int(valid.min()) - t_start) / 1e6 if len(valid) else None
        last = (int(valid.max()) - t_start) / 1e6 if len(valid) else None
        kind = "ulog" if usable[name] else "unusable"
        stats.append(TopicStat(name, f"ulog/{name}", len(ts), first, last, role_of.get(name), kind))
    changes = [(int(ts) * 1000, str(name), float(value)) for ts, name, value in ulog.changed_parameters]
    return BagContents("ulog", stats, raw, notes, t_start * 1000, params, changes)


def _first_valid(ts: np.ndarray) -> int | None:
    pos = ts[ts > 0]
    return int(pos.min()) if len(pos) else None
