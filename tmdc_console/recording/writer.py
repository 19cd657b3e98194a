"""Write a run as a ROS 2 bag (rosbag2 folder, MCAP storage); see :data:`.schema.TOPICS`.

Every method takes plant time ``t`` in seconds (float, >= 0) and stores it as integer
nanoseconds, rounded, both as the bag time stamp and in the message header. Frames: world
"world" FLU/ENU (z up), body "base_link" FLU; SI units; thrust in % of max thrust.

Speed: the simulator writes ~12 messages per 80 Hz step at >= 30x real time. Building a
nav_msgs/Odometry with rosbags' classes and ``serialize_cdr`` costs ~8 us; most of our
messages have a fixed layout (or one that changes only with a rarely-changing string such as
the preset), so :class:`_Patch` serialises each layout once with rosbags and then only patches
the numbers in with ``struct.pack_into`` (< 1 us). Every layout is checked against rosbags'
own serializer when it is built and falls back to it on any difference.
"""

from __future__ import annotations

import copy
import dataclasses
import enum
import json
import math
import struct
import warnings
from collections.abc import Sequence
from pathlib import Path
from types import TracebackType
from typing import Any

import numpy as np
from rosbags.interfaces import Nodetype
from rosbags.rosbag2 import CompressionFormat, CompressionMode, StoragePlugin, Writer
from rosbags.typesys.store import Typestore

from ..core.frames import euler_to_quat, quat_to_matrix
from ..core.gains import GRAVITY, Gains
from ..core.types import Command, Estimate, Setpoint
from ..plants.base import TruthState
from .schema import AXIS_MODE_CODES, TOPICS, make_typestore

WORLD, BODY = "world", "base_link"

# zstd chunk compression: tests/recording/bench_recorder.py on the 2-core dev box measured no
# difference in write time beyond noise (< 3 %: one compress call per 1 MiB chunk) and a file
# ~7x smaller (36 vs 249 B/msg), so it is on. Foxglove, PlotJuggler and ros2 bag read zstd chunks.
DEFAULT_COMPRESSION = True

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
_MODE_CODE = {mode: i for i, mode in enumerate(AXIS_MODE_CODES)}
_CACHE_MAX = 256  # keyed layouts (preset, ticked loops, rotor count + contact) kept per topic


class RecorderError(RuntimeError):
    """The recording cannot be created or written (path exists, recorder closed, bad time)."""


# ---- fast CDR: template + struct.pack_into ------------------------------------------------------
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


def _set(msg: Any, path: tuple, value: Any) -> None:
    for key in path[:-1]:
        msg = msg[key] if isinstance(key, int) else getattr(msg, key)
    if isinstance(path[-1], int):
        msg[path[-1]] = value
    else:
        setattr(msg, path[-1], value)


class _Patch:
    """Serialise messages of one layout by patching numbers into a rosbags-made template.

    ``groups``: tuples of dotted field paths; each group becomes one ``pack_into`` and takes
    its primitives in message-definition order (e.g. Quaternion is x, y, z, w). Strings and
    sequence lengths are those of ``sample`` and stay constant. ``sample`` must not share
    mutable parts between fields (the rosbags fallback sets leaves on a deep copy of it).
    """

    def __init__(self, ts: Typestore, sample: Any, groups: Sequence[Sequence[str]]) -> None:
        self._ts, self._sample, self._type = ts, sample, sample.__msgtype__
        where = {tuple(path.split(".")): gi for gi, paths in enumerate(groups) for path in paths}
        leaves: list[list] = [[] for _ in groups]
        _walk(ts, sample, (), 0, where, leaves, None)
        self.template = bytes(ts.serialize_cdr(sample, self._type))
        parts, self._paths, start = [], [], 0
        for group in filter(None, leaves):
            fmt, cursor = "<", group[0][2]
            for path, char, off in group:
                fmt += f"{off - cursor}x{char}" if off > cursor else char
                cursor = off + struct.calcsize(char)
                self._paths.append(path)
            parts.append((struct.Struct(fmt).pack_into, 4 + group[0][2], start, start + len(group)))
            start += len(group)
        self._parts = tuple(parts)
        probe = [
            (k % 2 == 1) if c == "?" else (k % 100 + 1) if c in "bBhHiIqQ" else k + 0.25
            for k, (_, c, _) in enumerate(sum(leaves, []))
        ]
        self.pack = self._fast
        if bytes(self._fast(*probe)) != bytes(self._slow(*probe)):  # never seen; guards the layout walk
            warnings.warn(f"recording: fast CDR layout of {self._type} disagrees with rosbags; using rosbags", stacklevel=2)
            self.pack = self._slow

    def _fast(self, *values: Any) -> bytearray:
        buf = bytearray(self.template)
        for pack_into, offset, a, b in self._parts:
            pack_into(buf, offset, *values[a:b])
        return buf

    def _slow(self, *values: Any) -> memoryview:
        msg = copy.deepcopy(self._sample)
        for path, value in zip(self._paths, values, strict=True):
            _set(msg, path, value)
        return self._ts.serialize_cdr(msg, self._type)


# ---- helpers ------------------------------------------------------------------------------------
def _ns(t: float) -> int:
    """Plant time (s) to integer ns, rounded half up; negative times have no place in a bag."""
    if not 0.0 <= t < 2.0**31:  # also refuses NaN; header stamps hold int32 seconds
        raise RecorderError(f"time stamps must be plant time in s, 0 <= t < 2**31, got t={t!r}")
    return int(t * 1e9 + 0.5)


def _xyz(v: Any) -> list:
    """Components of a 3-vector (or quaternion) as Python floats, cheaply for numpy arrays."""
    return v.tolist() if type(v) is np.ndarray else [float(x) for x in v]


def _jsonable(obj: Any) -> Any:
    """``json.dumps`` fallback for what provenance dicts typically hold."""
    if isinstance(obj, np.generic | np.ndarray):
        return obj.tolist()
    if isinstance(obj, set | frozenset):
        return sorted(obj, key=str)
    if isinstance(obj, enum.Enum):
        return obj.value
    if hasattr(obj, "model_dump"):  # pydantic, e.g. Gains
        return obj.model_dump()
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        return dataclasses.asdict(obj)
    return str(obj)  # Path, datetime, ...


def to_json(obj: Any) -> str:
    """JSON text of ``obj``; numpy, sets, enums, pydantic models, dataclasses, paths are converted."""
    return json.dumps(obj, default=_jsonable)


def specific_force_body(a_world: Any, quat: Any) -> np.ndarray:
    """What an ideal accelerometer reads (m/s^2, body FLU): R^T (a + g z_W).

    a_world: linear acceleration without gravity (m/s^2, world); quat: (w, x, y, z) body to
    world. At rest this is (0, 0, +9.81).
    """
    f = np.asarray(a_world, dtype=float) + (0.0, 0.0, GRAVITY)
    return quat_to_matrix(quat).T @ f


# ---- the recorder -------------------------------------------------------------------------------
class Recorder:
    """Record one run into a new bag folder ``path`` (``<path>/<name>.mcap`` + ``metadata.yaml``).

    ``run_info`` (provenance: version, git commit, vehicle, scenario, gains, seed, controller,
    ...) is written as JSON on ``/tmdc/run_info`` at the first time stamp any method is called
    with (t = 0 if none). Use as a context manager, or call :meth:`close`: the bag is readable
    only after close, and ``__exit__`` closes it even on an exception or KeyboardInterrupt.
    Not thread-safe: call it from the loop's thread.
    """

    def __init__(self, path: Path | str, run_info: dict[str, Any], *, compression: bool = DEFAULT_COMPRESSION) -> None:
        self.path = Path(path)
        if self.path.exists():
            raise RecorderError(f"{self.path}: already exists; a recording is never overwritten, choose a new path")
        self._run_info_json = to_json(dict(run_info))  # fails before anything is created
        ts = self._ts = make_typestore()
        bag = Writer(self.path, version=9, storage_plugin=StoragePlugin.MCAP)
        if compression:
            bag.set_compression(CompressionMode.STORAGE, CompressionFormat.ZSTD)
        bag.open()
        self._bag: Writer | None = bag
        self._bag_stats = bag  # kept after close for counts
        self._write = bag.write
        self._stamp = self._first_stamp  # swapped for _ns once run_info is written
        try:
            self._conns = {name: bag.add_connection(name, info.msgtype, typestore=ts) for name, info in TOPICS.items()}
            self._setup_layouts()
        except BaseException:
            self.close()
            raise
        c = self._conns
        self._c_truth = (c["/truth/odom"], c["/truth/accel"], c["/truth/rotors"])
        self._c_est = (c["/estimate/odom"], c["/estimate/accel"], c["/estimate/extra"])
        self._c_sp = (c["/setpoint/pose"], c["/setpoint/twist"], c["/setpoint/modes"])
        self._c_cmd = (c["/tmdc/command"], c["/tmdc/diagnostics"])
        self._c_imu, self._c_event, self._c_gains = c["/imu"], c["/tmdc/events"], c["/tmdc/gains"]

    def _setup_layouts(self) -> None:
        ts, T = self._ts, self._ts.types
        self._Header, self._Time = T["std_msgs/msg/Header"], T["builtin_interfaces/msg/Time"]
        V3, Q = T["geometry_msgs/msg/Vector3"], T["geometry_msgs/msg/Quaternion"]

        def v3() -> Any:
            return V3(0.0, 0.0, 0.0)

        def patch(sample: Any, *groups: tuple[str, ...]) -> Any:
            return _Patch(ts, sample, (("header.stamp",), *groups)).pack

        pose = T["geometry_msgs/msg/Pose"](T["geometry_msgs/msg/Point"](0.0, 0.0, 0.0), Q(0.0, 0.0, 0.0, 1.0))
        twist = T["geometry_msgs/msg/Twist"](v3(), v3())
        no_orientation = np.zeros(9)
        no_orientation[0] = -1.0  # REP-145: orientation not provided
        odom = T["nav_msgs/msg/Odometry"](
            self._hdr(0, WORLD),
            BODY,
            T["geometry_msgs/msg/PoseWithCovariance"](pose, np.zeros(36)),
            T["geometry_msgs/msg/TwistWithCovariance"](twist, np.zeros(36)),
        )
        imu = T["sensor_msgs/msg/Imu"](
            self._hdr(0, BODY), Q(0.0, 0.0, 0.0, 1.0), no_orientation, v3(), np.zeros(9), v3(), np.zeros(9)
        )
        accel = T["geometry_msgs/msg/AccelStamped"](self._hdr(0, WORLD), T["geometry_msgs/msg/Accel"](v3(), v3()))
        modes = T["tmdc_msgs/msg/AxisModes"](self._hdr(0, WORLD), 0, 0, 0, 0.0)
        self._p_odom = patch(odom, ("pose.pose",), ("twist.twist",))  # truth and estimate alike
        self._p_accel = patch(accel, ("accel.linear",))
        self._p_extra = patch(T["tmdc_msgs/msg/EstimateExtra"](self._hdr(0, WORLD), False), ("on_ground",))
        self._p_imu = patch(imu, ("angular_velocity",), ("linear_acceleration",))
        self._p_pose = patch(T["geometry_msgs/msg/PoseStamped"](self._hdr(0, WORLD), pose), ("pose",))
        self._p_twist = patch(T["geometry_msgs/msg/TwistStamped"](self._hdr(0, WORLD), twist), ("twist.linear",))
        self._p_modes = patch(modes, ("x", "y", "z", "yaw"))
        # Layouts that depend on a string or a length: built on first use, cached by that key.
        self._p_cmd: dict[str, Any] = {}
        self._p_diag: dict[frozenset, Any] = {}
        self._p_rotors: dict[tuple[int, str], Any] = {}

    def _hdr(self, ns: int, frame: str) -> Any:
        return self._Header(self._Time(ns // 1_000_000_000, ns % 1_000_000_000), frame)

    def _keyed(self, cache: dict, key: Any, make: Any) -> Any:
        if len(cache) >= _CACHE_MAX:
            cache.clear()
        pack = cache[key] = make()
        return pack

    def _first_stamp(self, t: float) -> int:
        ns = _ns(t)
        self._write_run_info(ns)
        return ns

    def _write_run_info(self, ns: int) -> None:
        self._stamp = _ns
        msg = self._ts.types["std_msgs/msg/String"](self._run_info_json)
        self._write(self._conns["/tmdc/run_info"], ns, self._ts.serialize_cdr(msg, "std_msgs/msg/String"))

    @property
    def counts(self) -> dict[str, int]:
        """Messages written so far, per topic."""
        n = self._bag_stats.counts
        return {name: n[c.id] for name, c in self.__dict__.get("_conns", {}).items()}

    def _closed(self, *_: Any) -> None:
        raise RecorderError(f"{self.path}: the recording is closed")

    # ---- public API: each call packs all its messages first, then writes them -----------------
    def truth(self, s: TruthState) -> None:
        """Ground truth -> /truth/odom, /truth/accel, /truth/rotors (see TOPICS for frames)."""
        ns = self._stamp(s.t)
        sec, nsec = divmod(ns, 1_000_000_000)
        px, py, pz = _xyz(s.p)
        qw, qx, qy, qz = _xyz(s.quat)
        vx, vy, vz = _xyz(s.v)
        wx, wy, wz = _xyz(s.omega)
        ax, ay, az = _xyz(s.a)
        thrust = _xyz(s.rotor_thrust)
        key = (len(thrust), s.contact)
        rotors = self._p_rotors.get(key) or self._keyed(self._p_rotors, key, lambda: self._rotors_layout(*key))
        odom = self._p_odom(sec, nsec, px, py, pz, qx, qy, qz, qw, vx, vy, vz, wx, wy, wz)
        accel = self._p_accel(sec, nsec, ax, ay, az)
        rot = rotors(sec, nsec, *thrust, float(s.mass))
        c_odom, c_accel, c_rot = self._c_truth
        write = self._write
        write(c_odom, ns, odom)
        write(c_accel, ns, accel)
        write(c_rot, ns, rot)

    def _rotors_layout(self, n: int, contact: str) -> Any:
        msg = self._ts.types["tmdc_msgs/msg/Rotors"](self._hdr(0, WORLD), np.zeros(n), 0.0, contact)
        return _Patch(self._ts, msg, (("header.stamp",), ("thrust", "mass"))).pack

    def estimate(self, e: Estimate) -> None:
        """State estimate -> /estimate/odom (quaternion from roll/pitch/yaw ZYX), /estimate/accel, /estimate/extra."""
        ns = self._stamp(e.t)
        sec, nsec = divmod(ns, 1_000_000_000)
        px, py, pz = _xyz(e.p)
        qw, qx, qy, qz = euler_to_quat(e.roll, e.pitch, e.yaw).tolist()
        vx, vy, vz = _xyz(e.v)
        wx, wy, wz = _xyz(e.omega)
        ax, ay, az = _xyz(e.a)
        odom = self._p_odom(sec, nsec, px, py, pz, qx, qy, qz, qw, vx, vy, vz, wx, wy, wz)
        accel = self._p_accel(sec, nsec, ax, ay, az)
        extra = self._p_extra(sec, nsec, bool(e.on_ground))
        c_odom, c_accel, c_extra = self._c_est
        write = self._write
        write(c_odom, ns, odom)
        write(c_accel, ns, accel)
        write(c_extra, ns, extra)

    def imu(self, t: float, accel_body: Any, gyro_body: Any) -> None:
        """IMU sample -> /imu. accel_body: specific force incl. gravity, as an accelerometer reads
        it (m/s^2, body FLU; +9.81 z at rest, see :func:`specific_force_body`). gyro_body: rad/s."""
        ns = self._stamp(t)
        sec, nsec = divmod(ns, 1_000_000_000)
        fx, fy, fz = _xyz(accel_body)
        wx, wy, wz = _xyz(gyro_body)
        self._write(self._c_imu, ns, self._p_imu(sec, nsec, wx, wy, wz, fx, fy, fz))

    def setpoint(self, t: float, sp: Setpoint) -> None:
        """Set point -> /setpoint/pose (p*, yaw*), /setpoint/twist (v*), /setpoint/modes."""
        ns = self._stamp(t)
        sec, nsec = divmod(ns, 1_000_000_000)
        px, py, pz = _xyz(sp.p)
        vx, vy, vz = _xyz(sp.v)
        half = 0.5 * sp.yaw
        mx, my, mz = (_MODE_CODE[m] for m in sp.modes)
        pose = self._p_pose(sec, nsec, px, py, pz, 0.0, 0.0, math.sin(half), math.cos(half))
        twist = self._p_twist(sec, nsec, vx, vy, vz)
        modes = self._p_modes(sec, nsec, mx, my, mz, float(sp.yaw))
        c_pose, c_twist, c_modes = self._c_sp
        write = self._write
        write(c_pose, ns, pose)
        write(c_twist, ns, twist)
        write(c_modes, ns, modes)

    def command(self, cmd: Command, preset: str) -> None:
        """Controller output -> /tmdc/command and its internals -> /tmdc/diagnostics (stamp cmd.t)."""
        ns = self._stamp(cmd.t)
        sec, nsec = divmod(ns, 1_000_000_000)
        d = cmd.diag
        pc = self._p_cmd.get(preset) or self._keyed(self._p_cmd, preset, lambda: self._cmd_layout(preset))
        pd = self._p_diag.get(d.ticked) or self._keyed(self._p_diag, d.ticked, lambda: self._diag_layout(d.ticked))
        c = pc(sec, nsec, float(cmd.thrust), float(cmd.roll), float(cmd.pitch), float(cmd.yaw_rate))
        dg = pd(sec, nsec, *_xyz(d.v_sp), *_xyz(d.a_sp), *_xyz(d.e_a), float(d.d_gamma), float(d.gamma))
        c_cmd, c_diag = self._c_cmd
        write = self._write
        write(c_cmd, ns, c)
        write(c_diag, ns, dg)

    def _cmd_layout(self, preset: str) -> Any:
        msg = self._ts.types["tmdc_msgs/msg/Command"](self._hdr(0, WORLD), 0.0, 0.0, 0.0, 0.0, str(preset))
        return _Patch(self._ts, msg, (("header.stamp",), ("thrust", "roll", "pitch", "yaw_rate"))).pack

    def _diag_layout(self, ticked: frozenset[str]) -> Any:
        z = np.zeros
        msg = self._ts.types["tmdc_msgs/msg/Diagnostics"](self._hdr(0, WORLD), z(3), z(3), z(3), 0.0, 0.0, sorted(ticked))
        return _Patch(self._ts, msg, (("header.stamp",), ("v_sp", "a_sp", "e_a", "d_gamma", "gamma"))).pack

    def event(self, t: float, kind: str, params: dict[str, Any] | None = None) -> None:
        """An event -> /tmdc/events (params as JSON; numpy values etc. converted)."""
        ns = self._stamp(t)
        msg = self._ts.types["tmdc_msgs/msg/Event"](self._hdr(ns, WORLD), str(kind), to_json(dict(params or {})))
        self._write(self._c_event, ns, self._ts.serialize_cdr(msg, "tmdc_msgs/msg/Event"))

    def gains(self, t: float, gains: Gains, preset: str) -> None:
        """The full gain set in force from ``t`` -> /tmdc/gains. Call at start and on every change."""
        ns = self._stamp(t)
        flat = gains.flat()
        switches = {k: v for k, v in flat.items() if isinstance(v, bool)}
        numeric = {k: float(v) for k, v in flat.items() if not isinstance(v, bool)}
        msg = self._ts.types["tmdc_msgs/msg/GainSet"](
            self._hdr(ns, WORLD),
            str(preset),
            list(numeric),
            np.fromiter(numeric.values(), dtype=np.float64, count=len(numeric)),
            list(switches),
            np.fromiter(switches.values(), dtype=np.bool_, count=len(switches)),
        )
        self._write(self._c_gains, ns, self._ts.serialize_cdr(msg, "tmdc_msgs/msg/GainSet"))

    # ---- closing ----------------------------------------------------------------------------------
    @property
    def closed(self) -> bool:
        """True once :meth:`close` ran."""
        return self._bag is None

    def close(self) -> None:
        """Finish the MCAP (summary, footer) and write metadata.yaml. Idempotent."""
        bag, self._bag = self._bag, None
        if bag is None:
            return
        try:
            if self._stamp is not _ns and "_conns" in self.__dict__:
                self._write_run_info(0)  # nothing was recorded: still say what the run was
        finally:
            self._write = self._stamp = self._closed
            bag.close()

    def __enter__(self) -> Recorder:
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None) -> None:
        # Unlike rosbags' Writer (which aborts, leaving an unreadable bag), always close properly.
        self.close()
