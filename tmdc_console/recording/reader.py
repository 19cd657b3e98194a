"""Read a recording back as numpy arrays (one dict per topic group, plant time in s).

Frames and units are those of :data:`.schema.TOPICS`: world FLU/ENU, body FLU, SI, quaternions
(w, x, y, z), thrust in %. Messages are decoded with the definitions embedded in the bag, so
recordings made by older versions of the schema still read.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from rosbags.highlevel import AnyReader

from .chunkguard import compressed_storage, guard_mcap
from .inflate import InflateError
from .schema import AXIS_MODE_CODES, TOPICS

Arrays = dict[str, Any]  # name -> np.ndarray (or list[str] for text fields)

_SUFFIXES = (".mcap", ".db3")
_MAGIC = b"\x89MCAP0\r\n"  # at both ends of a complete MCAP file
_HINTS = {  # rosbags' wording -> what it means for a recording
    "File end magic is invalid": "truncated or unfinished MCAP (was the recorder closed?)",
    "File magic is invalid": "not an MCAP file",
    "seems to be empty": "empty file",
}


class RecordingError(ValueError):
    """The file is not a readable TMDC recording; the message names the file and the problem."""


@dataclass
class Recording:
    """A loaded recording. Every array's first axis is the sample index, ``t`` in s (plant time).

    truth: t, p (N,3 m world), v (m/s world), a (m/s^2 world, no gravity), quat (N,4 w,x,y,z),
    omega (rad/s body), rotor_thrust (N,R N; NaN-padded if R varies), mass (kg), contact.
    estimate: t, p, v, a, quat, rpy (N,3 rad ZYX), omega, on_ground (bool).
    setpoint: t, p, v, yaw (rad), modes (N,3 str, AxisMode values).
    imu: t, accel (specific force, m/s^2 body), gyro (rad/s body).
    command: t, thrust (%), roll, pitch (rad), yaw_rate (rad/s), preset (list).
    diagnostics: t, v_sp, a_sp, e_a, d_gamma, gamma, ticked (list of lists).
    events: (t, kind, params); gains: (t, preset, {"block.field": value}).
    notes: what the loader dropped (e.g. the half-written last sample of an interrupted run).
    """

    path: Path
    run_info: dict[str, Any]
    topics: dict[str, int]
    truth: Arrays
    estimate: Arrays
    setpoint: Arrays
    imu: Arrays
    command: Arrays
    diagnostics: Arrays
    events: list[tuple[float, str, dict[str, Any]]]
    gains: list[tuple[float, str, dict[str, float | bool]]]
    notes: list[str] = field(default_factory=list)

    @property
    def duration(self) -> float:
        """Plant time (s) from the first to the last stamped sample of any group."""
        ts = [g["t"] for g in (self.truth, self.estimate, self.setpoint, self.imu, self.command) if len(g["t"])]
        return float(max(t[-1] for t in ts) - min(t[0] for t in ts)) if ts else 0.0


def _fail(path: Path, problem: str) -> RecordingError:
    return RecordingError(f"{path}: {problem}")


def _check_path(path: Path) -> None:
    """Clear messages for the common failures, before rosbags sees the file."""
    if not path.exists():
        raise _fail(path, "does not exist")
    if path.is_dir():
        if not (path / "metadata.yaml").is_file():
            raise _fail(
                path,
                "folder has no metadata.yaml: not a bag folder, or the recorder was never closed (killed?"
                f" `tmdc-console logs recover {path}` closes it)",
            )
        if (mode := compressed_storage(path)) is not None:
            raise _fail(
                path, f"compressed bag storage (compression_mode: {mode}) is not read: its decompression cannot be bounded"
            )
        for mcap in sorted(path.glob("*.mcap")):
            _check_mcap(mcap, path)
    elif path.suffix not in _SUFFIXES:
        raise _fail(path, f"not a recording: expected a bag folder or a {' / '.join(_SUFFIXES)} file")
    elif path.suffix == ".mcap":
        _check_mcap(path, path)


def _check_mcap(mcap: Path, path: Path) -> None:
    size = mcap.stat().st_size
    inner = "" if mcap == path else f"{mcap.name}: "  # a file inside the bag folder ``path``
    if size == 0:
        raise _fail(path, f"{inner}empty file (a recorder killed before it wrote its header leaves this)")
    with mcap.open("rb") as fh:
        head = fh.read(len(_MAGIC))
        fh.seek(max(0, size - len(_MAGIC)))
        tail = fh.read()
    if head != _MAGIC:
        raise _fail(path, f"{inner}not an MCAP file (bad magic)")
    if tail != _MAGIC or size < 2 * len(_MAGIC):
        raise _fail(
            path,
            f"{inner}truncated or unfinished MCAP (no end magic: was the recorder closed? `tmdc-console logs recover` closes it)",
        )


def _read_raw(path: Path) -> tuple[dict[str, int], dict[str, tuple[list[int], list[Any]]]]:
    """Topic counts of the whole bag, and (stamps ns, decoded messages) of the project's topics."""
    guard_mcap()  # every chunk's declared size checked, its decompression capped by it
    try:
        with AnyReader([path]) as reader:
            counts: dict[str, int] = {}
            for conn in reader.connections:
                counts[conn.topic] = counts.get(conn.topic, 0) + conn.msgcount
                want = TOPICS.get(conn.topic)
                if want and conn.msgtype != want.msgtype:
                    raise _fail(path, f"topic {conn.topic} has type {conn.msgtype}, expected {want.msgtype}")
            ours = [c for c in reader.connections if c.topic in TOPICS]
            data: dict[str, tuple[list[int], list[Any]]] = {name: ([], []) for name in TOPICS}
            for conn, stamp, raw in reader.messages(connections=ours) if ours else ():  # [] would mean "all"
                stamps, msgs = data[conn.topic]
                stamps.append(stamp)
                msgs.append(reader.deserialize(raw, conn.msgtype))
    except RecordingError:
        raise
    except InflateError as exc:
        raise _fail(path, f"refused: {exc}") from None
    except Exception as exc:  # noqa: BLE001 - rosbags raises many types for bad files (see notes); never leak them
        hint = next((h for k, h in _HINTS.items() if k in str(exc)), "cannot be read as a ROS 2 bag")
        raise _fail(path, f"{hint} ({type(exc).__name__}: {exc})") from None
    for name, (stamps, _) in data.items():
        if name in counts and len(stamps) != counts[name]:
            raise _fail(path, f"{name}: index says {counts[name]} messages, {len(stamps)} could be read (damaged file)")
    return counts, data


def _xyz(vectors: list[Any]) -> np.ndarray:
    return np.array([(v.x, v.y, v.z) for v in vectors], dtype=float).reshape(-1, 3)


def _wxyz(quats: list[Any]) -> np.ndarray:
    return np.array([(q.w, q.x, q.y, q.z) for q in quats], dtype=float).reshape(-1, 4)


def quat_to_rpy(q: np.ndarray) -> np.ndarray:
    """ZYX Euler angles (N,3: roll, pitch, yaw, rad) of quaternions (N,4: w, x, y, z)."""
    q = q / np.linalg.norm(q, axis=1, keepdims=True) if len(q) else q
    w, x, y, z = q.T
    roll = np.arctan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    pitch = np.arcsin(np.clip(2 * (w * y - z * x), -1.0, 1.0))
    yaw = np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    return np.stack([roll, pitch, yaw], axis=1).reshape(-1, 3)


def _group(path: Path, data: dict, topics: tuple[str, ...], notes: list[str]) -> tuple[np.ndarray, list[list[Any]]]:
    """Stamps and messages of topics written together by one Recorder call, sample-aligned.

    An interrupted run may miss the last sample on some of them; that sample is dropped (and
    noted). Any other disagreement means the file is not what the Recorder wrote.
    """
    stamps = [np.asarray(data[t][0], dtype=np.int64) for t in topics]
    n = min(len(s) for s in stamps)
    for topic, s in zip(topics, stamps, strict=True):
        if len(s) > n + 1 or not np.array_equal(s[:n], stamps[0][:n]):
            raise _fail(path, f"{topic} is not sample-aligned with {topics[0]} (not written by this project's Recorder?)")
        if len(s) > n:
            notes.append(f"{topic}: dropped the last message (t={s[-1] / 1e9:.6f} s), its group was cut short")
    return stamps[0][:n] / 1e9, [data[t][1][:n] for t in topics]


def _modes(path: Path, codes: list[tuple[int, int, int]]) -> np.ndarray:
    arr = np.array(codes, dtype=int).reshape(-1, 3)
    if arr.size and (arr.min() < 0 or arr.max() >= len(AXIS_MODE_CODES)):
        raise _fail(path, f"/setpoint/modes holds an unknown axis-mode code {arr.max()}")
    return np.array([m.value for m in AXIS_MODE_CODES])[arr].reshape(-1, 3)


def _rotors(msgs: list[Any]) -> np.ndarray:
    width = max((len(m.thrust) for m in msgs), default=0)
    out = np.full((len(msgs), width), np.nan)
    for i, m in enumerate(msgs):
        out[i, : len(m.thrust)] = m.thrust
    return out


def _json(path: Path, text: str, what: str) -> Any:
    try:
        return json.loads(text)
    except ValueError as exc:
        raise _fail(path, f"{what} is not valid JSON ({exc})") from None


def load_recording(path: Path | str) -> Recording:
    """Load a bag folder (or its bare .mcap) written by :class:`~.writer.Recorder`.

    Raises :class:`RecordingError` naming the file for anything that is not a complete,
    readable TMDC recording (missing, empty, not MCAP, truncated, no metadata.yaml, no
    project topics, topic with a foreign type).
    """
    path = Path(path)
    _check_path(path)
    counts, data = _read_raw(path)
    try:
        return _build(path, counts, data)
    except RecordingError:
        raise
    except (AttributeError, TypeError, ValueError, IndexError) as exc:  # e.g. a foreign definition of our type name
        raise _fail(path, f"unexpected message content ({type(exc).__name__}: {exc})") from None


def _build(path: Path, counts: dict[str, int], data: dict[str, tuple[list[int], list[Any]]]) -> Recording:
    if not data["/tmdc/run_info"][1]:
        found = ", ".join(sorted(counts)) or "none"
        raise _fail(path, f"not a TMDC recording: no /tmdc/run_info message (topics: {found})")
    run_info = _json(path, data["/tmdc/run_info"][1][0].data, "/tmdc/run_info")
    notes: list[str] = []

    t, (odom, accel, rot) = _group(path, data, ("/truth/odom", "/truth/accel", "/truth/rotors"), notes)
    truth = {
        "t": t,
        "p": _xyz([m.pose.pose.position for m in odom]),
        "v": _xyz([m.twist.twist.linear for m in odom]),
        "a": _xyz([m.accel.linear for m in accel]),
        "quat": _wxyz([m.pose.pose.orientation for m in odom]),
        "omega": _xyz([m.twist.twist.angular for m in odom]),
        "rotor_thrust": _rotors(rot),
        "mass": np.array([m.mass for m in rot], dtype=float),
        "contact": [m.contact for m in rot],
    }
    t, (odom, accel, extra) = _group(path, data, ("/estimate/odom", "/estimate/accel", "/estimate/extra"), notes)
    quat = _wxyz([m.pose.pose.orientation for m in odom])
    estimate = {
        "t": t,
        "p": _xyz([m.pose.pose.position for m in odom]),
        "v": _xyz([m.twist.twist.linear for m in odom]),
        "a": _xyz([m.accel.linear for m in accel]),
        "quat": quat,
        "rpy": quat_to_rpy(quat),
        "omega": _xyz([m.twist.twist.angular for m in odom]),
        "on_ground": np.array([m.on_ground for m in extra], dtype=bool),
    }
    t, (pose, twist, modes) = _group(path, data, ("/setpoint/pose", "/setpoint/twist", "/setpoint/modes"), notes)
    setpoint = {
        "t": t,
        "p": _xyz([m.pose.position for m in pose]),
        "v": _xyz([m.twist.linear for m in twist]),
        "yaw": np.array([m.yaw for m in modes], dtype=float),
        "modes": _modes(path, [(m.x, m.y, m.z) for m in modes]),
    }
    stamps, msgs = data["/imu"]
    imu = {
        "t": np.array(stamps, dtype=float) / 1e9,
        "accel": _xyz([m.linear_acceleration for m in msgs]),
        "gyro": _xyz([m.angular_velocity for m in msgs]),
    }
    stamps, msgs = data["/tmdc/command"]
    command = {
        "t": np.array(stamps, dtype=float) / 1e9,
        "thrust": np.array([m.thrust for m in msgs], dtype=float),
        "roll": np.array([m.roll for m in msgs], dtype=float),
        "pitch": np.array([m.pitch for m in msgs], dtype=float),
        "yaw_rate": np.array([m.yaw_rate for m in msgs], dtype=float),
        "preset": [m.preset for m in msgs],
    }
    stamps, msgs = data["/tmdc/diagnostics"]
    diagnostics = {
        "t": np.array(stamps, dtype=float) / 1e9,
        "v_sp": np.array([m.v_sp for m in msgs], dtype=float).reshape(-1, 3),
        "a_sp": np.array([m.a_sp for m in msgs], dtype=float).reshape(-1, 3),
        "e_a": np.array([m.e_a for m in msgs], dtype=float).reshape(-1, 3),
        "d_gamma": np.array([m.d_gamma for m in msgs], dtype=float),
        "gamma": np.array([m.gamma for m in msgs], dtype=float),
        "ticked": [list(m.ticked) for m in msgs],
    }
    stamps, msgs = data["/tmdc/events"]
    events = [
        (ns / 1e9, m.kind, _json(path, m.params_json, f"event {m.kind!r} params")) for ns, m in zip(stamps, msgs, strict=True)
    ]
    stamps, msgs = data["/tmdc/gains"]
    gains = [
        (
            ns / 1e9,
            m.preset,
            dict(zip(m.names, m.values.tolist(), strict=True)) | dict(zip(m.switch_names, m.switch_values.tolist(), strict=True)),
        )
        for ns, m in zip(stamps, msgs, strict=True)
    ]
    return Recording(path, run_info, counts, truth, estimate, setpoint, imu, command, diagnostics, events, gains, notes)
