# cython: boundscheck=True, wraparound=True, annotation_typing=False
# (compiled as the Python it is: negative indices and annotations keep their Python meaning)
"""Write a run as a ROS 2 bag (rosbag2 folder, MCAP storage); see :data:`.schema.TOPICS`.

Every method takes plant time ``t`` in seconds (float, >= 0) and stores it as integer
nanoseconds, rounded, both as the bag time stamp and in the message header. Frames: world
"world" FLU/ENU (z up), body "base_link" FLU; SI units; thrust in % of max thrust. The
transform world -> base_link (``/tf``) goes with each pose of the source the recorder was
made with (``tf_from``: the ground truth, or the estimate of a run that has none), in the same
buffer as that pose's odometry.

Crash-safe: the MCAP is written in small chunks flushed as they close (half a second, see
:mod:`.mcapfile`), schemas and channels first, so a killed process loses at most the last
chunk and the calls kept for it (:meth:`Recorder.call` and :meth:`Recorder.imu` are written up
to 128 at a time, at most 0.1 s of wall time later), and ``tmdc-console logs recover`` (or
the console at its next start) closes the file.

Speed: the simulator writes ~13 messages per 80 Hz step at >= 50x real time. Each call's
messages are one :class:`~.packing.Group` (templates serialised once by rosbags, filled by one
struct call, checked against rosbags' own serializer; see :mod:`.packing`); this module chooses
the topics and the messages of each call, and keeps the frequent calls to write them in batches.
"""

from __future__ import annotations

import json
import math
import time
from collections.abc import Callable
from pathlib import Path
from types import TracebackType
from typing import Any

import numpy as np
from rosbags.typesys.store import Typestore

from .. import __version__
from ..core.frames import euler_to_quat_wxyz, quat_to_matrix
from ..core.gains import GRAVITY, Gains
from ..core.types import Command, Estimate, Setpoint
from ..jsonio import json_default
from ..plants.base import TruthState
from ..vehicle import VehicleSpec
from .bagfolder import bag_metadata, write_metadata_yaml
from .mcapfile import DEFAULT_CHUNK_BYTES, DEFAULT_FLUSH_S, MESSAGE_HEADER, ChunkedMcap, RecordSet
from .model import vehicle_model
from .packing import Group, Layout, joined
from .schema import AXIS_MODE_CODES, EVENTS_LOGGER, LATCHED, LOG_INFO, TOPICS, make_typestore, message_schema

WORLD, BODY = "world", "base_link"
#: what ``/tf`` follows: the ground truth (the simulator, a HIL world) or the estimate (a vehicle on a link)
TF_SOURCES = ("truth", "estimate")

# zstd chunk compression: tests/recording/bench_recorder.py on the 2-core dev box measured no
# difference in write time beyond noise (< 3 %: one compress call per 1 MiB chunk) and a file
# ~7x smaller (36 vs 249 B/msg), so it is on. Foxglove, PlotJuggler and ros2 bag read zstd chunks.
DEFAULT_COMPRESSION = True

_MODE_CODE = {mode: i for i, mode in enumerate(AXIS_MODE_CODES)}
_CACHE_MAX = 256  # keyed layouts (preset, ticked loops, rotor count + contact) kept per topic
# call() and imu() are kept and written this many at a time (or once the first kept has waited
# _KEEP_S of wall time): one by one, between physics steps that evict the recorder's code from
# the CPU's caches, each costs about twice as much. A simulated run's recording, paired against
# the same run unrecorded (tests/benchmarks/bench_sim_speed.py): 5.6-5.9 us per physics step
# written one by one, 4.6-7.7 at 32, 3.0-4.4 at 128 (64 controller calls and their IMU samples).
# Every other write, a flush request and close write what is kept first.
_KEEP_MAX = 128
_KEEP_S = 0.1


_TYPESTORE: Typestore | None = None


def _typestore() -> Typestore:
    """One typestore per process: rosbags generates each type's serializer on its first use,
    and a recorder made later (the console's next run) reuses them."""
    global _TYPESTORE
    if _TYPESTORE is None:
        _TYPESTORE = make_typestore()
    return _TYPESTORE


#: what :meth:`Recorder.tap` hands a listener: the stamp (ns, plant time), where each message
#: record sits in the buffer ((channel id, offset) pairs) and the buffer of MCAP message records
TapSink = Callable[[int, tuple[tuple[int, int], ...], bytes], None]


class RecorderError(RuntimeError):
    """The recording cannot be created or written (path exists, recorder closed, bad time)."""


# ---- helpers ------------------------------------------------------------------------------------
def _ns(t: float) -> int:
    """Plant time (s) to integer ns, rounded half up; negative times have no place in a bag."""
    if not 0.0 <= t < 2.0**31:  # also refuses NaN; header stamps hold int32 seconds
        raise RecorderError(f"time stamps must be plant time in s, 0 <= t < 2**31, got t={t!r}")
    return int(t * 1e9 + 0.5)


def _xyz(v: Any) -> list | tuple:
    """Components of a 3-vector (or quaternion) as numbers struct packs as doubles: a tuple as
    it is (the simulator's truth and IMU samples), an array's as Python floats."""
    t = type(v)
    return v if t is tuple else v.tolist() if t is np.ndarray else [float(x) for x in v]


def to_json(obj: Any) -> str:
    """JSON text of ``obj``; numpy, sets, enums, pydantic models, dataclasses, paths are converted."""
    return json.dumps(obj, default=json_default)


def specific_force_body(a_world: Any, quat: Any) -> np.ndarray:
    """What an ideal accelerometer reads (m/s^2, body FLU): R^T (a + g z_W).

    a_world: linear acceleration without gravity (m/s^2, world); quat: (w, x, y, z) body to
    world. At rest this is (0, 0, +9.81).
    """
    f = np.asarray(a_world, dtype=float) + (0.0, 0.0, GRAVITY)
    return quat_to_matrix(quat).T @ f


# ---- the recorder -------------------------------------------------------------------------------
# The numbers of each kind of message after its stamp, in layout order (see Recorder._setup_layouts);
# with ``tf``, the pose once more for /tf (translation, rotation x y z w), whose record comes last.
def _truth_values(s: TruthState, tf: bool) -> tuple:
    qw, qx, qy, qz = _xyz(s.quat)
    p = _xyz(s.p)
    head = (*p, qx, qy, qz, qw, *_xyz(s.v), *_xyz(s.omega), *_xyz(s.a), *_xyz(s.rotor_thrust), float(s.mass))
    return (*head, *p, qx, qy, qz, qw) if tf else head


def _estimate_values(e: Estimate, tf: bool) -> tuple:
    qw, qx, qy, qz = euler_to_quat_wxyz(e.roll, e.pitch, e.yaw)
    p = _xyz(e.p)
    head = (*p, qx, qy, qz, qw, *_xyz(e.v), *_xyz(e.omega), *_xyz(e.a), bool(e.on_ground))
    return (*head, *p, qx, qy, qz, qw) if tf else head


def _setpoint_values(sp: Setpoint) -> tuple:
    half = 0.5 * sp.yaw
    mx, my, mz = sp.modes
    return (
        *_xyz(sp.p), 0.0, 0.0, math.sin(half), math.cos(half), *_xyz(sp.v),
        _MODE_CODE[mx], _MODE_CODE[my], _MODE_CODE[mz], float(sp.yaw),
    )  # fmt: skip


def _command_values(cmd: Command) -> tuple:
    d = cmd.diag
    return (
        float(cmd.thrust), float(cmd.roll), float(cmd.pitch), float(cmd.yaw_rate),
        *_xyz(d.v_sp), *_xyz(d.a_sp), *_xyz(d.e_a), float(d.d_gamma), float(d.gamma),
    )  # fmt: skip


class Recorder:
    """Record one run into a new bag folder ``path`` (``<path>/<name>.mcap`` + ``metadata.yaml``).

    ``run_info`` (provenance: version, git commit, vehicle, scenario, gains, seed, controller,
    ...) is written as JSON on ``/tmdc/run_info`` at the first time stamp any method is called
    with (t = 0 if none). Use as a context manager, or call :meth:`close`: ``metadata.yaml``
    and the MCAP's summary are written on close, and ``__exit__`` closes even on an exception
    or KeyboardInterrupt. Until then the file holds every closed chunk (see :mod:`.mcapfile`);
    a killed run's file is closed by :func:`~.recovery.recover`.
    ``tf_from`` (one of :data:`TF_SOURCES`): the poses ``/tf`` follows -- ``"truth"`` for a run
    with a ground truth, ``"estimate"`` for one without (a vehicle on a link).
    Not thread-safe: call it from one thread (:meth:`request_flush`, :meth:`tap` and
    :meth:`latest` excepted).
    """

    def __init__(
        self,
        path: Path | str,
        run_info: dict[str, Any],
        *,
        compression: bool = DEFAULT_COMPRESSION,
        chunk_bytes: int = DEFAULT_CHUNK_BYTES,
        flush_s: float = DEFAULT_FLUSH_S,
        tf_from: str = "truth",
    ) -> None:
        if tf_from not in TF_SOURCES:
            raise RecorderError(f"tf_from must be one of {', '.join(TF_SOURCES)}, got {tf_from!r}")
        self.tf_from = tf_from
        self._tf_truth, self._tf_est = tf_from == "truth", tf_from == "estimate"
        self.path = Path(path)
        if self.path.exists():
            raise RecorderError(f"{self.path}: already exists; a recording is never overwritten, choose a new path")
        self._run_info_json = to_json(dict(run_info))  # fails before anything is created
        ts = self._ts = _typestore()
        self.path.mkdir(parents=True)
        self.mcap_path = self.path / f"{self.path.name}.mcap"
        out = self._out = ChunkedMcap(
            self.mcap_path,
            "ros2",
            f"tmdc-console-{__version__}",
            compression=compression,
            chunk_bytes=chunk_bytes,
            flush_s=flush_s,
        )
        self._add = out.append  # what kept calls write with; everything else goes through _append
        self._append = self._appended
        self._kept: list[tuple[Any, tuple]] = []
        self._kept_at = 0.0
        self._flush_asked = False
        self._singles: dict[int, RecordSet] = {}
        self._latest: dict[str, tuple[int, bytes]] = {}  # LATCHED topic -> its last (log ns, CDR)
        self._stamp = self._first_stamp  # swapped for _ns once run_info is written
        try:
            schemas: dict[str, int] = {}
            self._conns: dict[str, int] = {}
            self._hashes: dict[str, str] = {}
            for name, info in TOPICS.items():
                if info.msgtype not in schemas:
                    fmt, msgdef = message_schema(ts, info.msgtype)
                    schemas[info.msgtype] = out.add_schema(info.msgtype, fmt, msgdef.encode())
                self._hashes[name] = ts.hash_rihs01(info.msgtype)
                meta = {"offered_qos_profiles": "[]", "type_description_hash": self._hashes[name]}
                self._conns[name] = out.add_channel(name, schemas[info.msgtype], "cdr", meta)
            out.start()
            self._setup_layouts()
            # the layouts keyed by a string build on first use: build the usual ones now, so their
            # types' serializers are generated here rather than in the loop
            self._keyed(self._g_truth, (4, ""), lambda: Group(self._truth_parts(4, "")))
            self._keyed(
                self._g_cmd, ("tmdc", frozenset({"thrust"})), lambda: Group(self._cmd_parts("tmdc", frozenset({"thrust"})))
            )
        except BaseException:
            out.abandon()
            raise
        self._c_imu, self._c_event, self._c_gains = (self._conns[n] for n in ("/imu", "/tmdc/events", "/tmdc/gains"))

    def _setup_layouts(self) -> None:
        ts, T = self._ts, self._ts.types
        self._Header, self._Time = T["std_msgs/msg/Header"], T["builtin_interfaces/msg/Time"]
        V3, Q = T["geometry_msgs/msg/Vector3"], T["geometry_msgs/msg/Quaternion"]
        c = self._conns

        def v3() -> Any:
            return V3(0.0, 0.0, 0.0)

        def lay(sample: Any, *groups: tuple[str, ...]) -> Layout:
            return Layout(ts, sample, (("header.stamp",), *groups))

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
        self._l_odom = lay(odom, ("pose.pose",), ("twist.twist",))  # truth and estimate alike
        self._l_accel = lay(accel, ("accel.linear",))
        transform = T["geometry_msgs/msg/Transform"](v3(), Q(0.0, 0.0, 0.0, 1.0))
        tf = T["tf2_msgs/msg/TFMessage"]([T["geometry_msgs/msg/TransformStamped"](self._hdr(0, WORLD), BODY, transform)])
        self._tf_part = (c["/tf"], Layout(ts, tf, (("transforms.0.header.stamp",), ("transforms.0.transform",))))
        extra = lay(T["tmdc_msgs/msg/EstimateExtra"](self._hdr(0, WORLD), False), ("on_ground",))
        self._g_est = Group(
            [(c["/estimate/odom"], self._l_odom), (c["/estimate/accel"], self._l_accel), (c["/estimate/extra"], extra)]
            + ([self._tf_part] if self._tf_est else [])
        )
        self._g_imu = Group([(c["/imu"], lay(imu, ("angular_velocity",), ("linear_acceleration",)))])
        self._g_sp = Group(
            [
                (c["/setpoint/pose"], lay(T["geometry_msgs/msg/PoseStamped"](self._hdr(0, WORLD), pose), ("pose",))),
                (c["/setpoint/twist"], lay(T["geometry_msgs/msg/TwistStamped"](self._hdr(0, WORLD), twist), ("twist.linear",))),
                (c["/setpoint/modes"], lay(modes, ("x", "y", "z", "yaw"))),
            ]
        )
        # Layouts that depend on a string or a length: built on first use, cached by that key.
        self._g_truth: dict[tuple[int, str], Group] = {}
        self._g_cmd: dict[tuple[str, frozenset], Group] = {}
        self._rs_call: dict[tuple[Group, Group], RecordSet] = {}  # Recorder.call's records, per pair

    def _hdr(self, ns: int, frame: str) -> Any:
        return self._Header(self._Time(ns // 1_000_000_000, ns % 1_000_000_000), frame)

    def _keyed(self, cache: dict, key: Any, make: Any) -> Any:
        if len(cache) >= _CACHE_MAX:
            cache.clear()
        group = cache[key] = make()
        return group

    def _appended(self, ns: int, records: RecordSet, buf: bytes) -> None:
        """Add a buffer to the MCAP after what is kept (the file keeps the calls' order)."""
        if self._kept:
            self._write_kept()
        self._add(ns, records, buf)
        if self._flush_asked:
            self._flush()

    def _keep(self, op: Any, args: tuple) -> None:
        kept = self._kept
        if not kept:
            self._kept_at = time.monotonic()
        kept.append((op, args))
        if len(kept) >= _KEEP_MAX or self._flush_asked or time.monotonic() - self._kept_at >= _KEEP_S:
            self._write_kept()
            if self._flush_asked:
                self._flush()

    def _write_kept(self) -> None:
        """Write the kept calls, in order. If one fails, the rest are dropped (the recording is
        in an unknown state; the caller stops it) and the error propagates."""
        kept, self._kept = self._kept, []
        for op, args in kept:
            op(*args)

    def _flush(self) -> None:
        """A flush was asked for: close the open chunk, which now ends with the latest write."""
        self._flush_asked = False
        self._out.close_chunk()

    def _first_stamp(self, t: float) -> int:
        ns = _ns(t)
        self._write_run_info(ns)
        return ns

    def _single(self, topic: str, ns: int, msg: Any) -> None:
        """One message serialised by rosbags (the rare, variable ones: run info, events, gains, the model)."""
        cdr = bytes(self._ts.serialize_cdr(msg, msg.__msgtype__))
        if topic in LATCHED:  # kept before it is written: a tap under way sees it twice at most, never not
            self._latest[topic] = (ns, cdr)
        cid = self._conns[topic]
        rs = self._singles.get(cid)
        if rs is None:
            rs = self._singles[cid] = RecordSet(((cid, 0),))
        self._append(ns, rs, MESSAGE_HEADER.pack(5, 22 + len(cdr), cid, 0, ns, ns) + cdr)

    def _write_run_info(self, ns: int) -> None:
        self._stamp = _ns
        self._single("/tmdc/run_info", ns, self._ts.types["std_msgs/msg/String"](self._run_info_json))

    @property
    def counts(self) -> dict[str, int]:
        """Messages written so far, per topic."""
        if self._kept:
            self._write_kept()
        n = self._out.counts
        return {name: n[cid] for name, cid in self._conns.items()}

    def request_flush(self) -> None:
        """Have the next write close the open chunk, so the file on disk holds everything up to
        now (any thread may call this: a download of the live recording)."""
        self._flush_asked = True

    @property
    def chunks_written(self) -> int:
        return self._out.chunks_written

    @property
    def channel_ids(self) -> dict[str, int]:
        """The MCAP channel id of each topic (the ids in :data:`TapSink`'s records)."""
        return dict(self._conns)

    def latest(self, topic: str) -> tuple[int, bytes] | None:
        """The last message written on ``topic``, one of :data:`~.schema.LATCHED` (run info,
        gains, model): its log time (ns, plant time) and CDR bytes; None if none yet. Any thread
        may call this, also once the recording is closed."""
        return self._latest.get(topic)

    def tap(self, sink: TapSink | None) -> None:
        """Hand every buffer of message records written from now on to ``sink`` too, after it
        went to the file (the same bytes: nothing is encoded twice); None stops it, and then a
        write costs what it did before. ``sink`` runs on the recording thread, so it must be
        quick and must not keep a reference it mutates. Any thread may call this; a write under
        way as the tap changes goes to the old sink or the new. No effect once closed."""
        if self._out.closed:
            return
        append = self._out.append
        if sink is None:
            self._add = append
            return

        def add(ns: int, records: RecordSet, buf: bytes) -> None:
            append(ns, records, buf)
            sink(ns, records.records, buf)

        self._add = add

    def _closed(self, *_: Any) -> None:
        raise RecorderError(f"{self.path}: the recording is closed")

    # ---- public API: each call packs all its messages into one buffer, then appends it -------
    def truth(self, s: TruthState) -> None:
        """Ground truth -> /truth/odom, /truth/accel, /truth/rotors (and /tf when the recorder
        follows the truth; see TOPICS for frames)."""
        ns = self._stamp(s.t)
        group = self._truth_group(s)
        self._append(ns, group.records, group.stamped(ns, *divmod(ns, 1_000_000_000), *_truth_values(s, self._tf_truth)))

    def _truth_group(self, s: TruthState) -> Group:
        key = (len(s.rotor_thrust), s.contact)
        return self._g_truth.get(key) or self._keyed(self._g_truth, key, lambda: Group(self._truth_parts(*key)))

    def _truth_parts(self, n: int, contact: str) -> list[tuple[int, Layout]]:
        c = self._conns
        msg = self._ts.types["tmdc_msgs/msg/Rotors"](self._hdr(0, WORLD), np.zeros(n), 0.0, contact)
        rotors = Layout(self._ts, msg, (("header.stamp",), ("thrust", "mass")))
        parts = [(c["/truth/odom"], self._l_odom), (c["/truth/accel"], self._l_accel), (c["/truth/rotors"], rotors)]
        return parts + [self._tf_part] if self._tf_truth else parts

    def estimate(self, e: Estimate) -> None:
        """State estimate -> /estimate/odom (quaternion from roll/pitch/yaw ZYX), /estimate/accel,
        /estimate/extra (and /tf when the recorder follows the estimate)."""
        ns = self._stamp(e.t)
        g = self._g_est
        self._append(ns, g.records, g.stamped(ns, *divmod(ns, 1_000_000_000), *_estimate_values(e, self._tf_est)))

    def imu(self, t: float, accel_body: Any, gyro_body: Any) -> None:
        """IMU sample -> /imu. accel_body: specific force incl. gravity, as an accelerometer reads
        it (m/s^2, body FLU; +9.81 z at rest, see :func:`specific_force_body`). gyro_body: rad/s.
        Kept and written with the next few (the vectors must not change meanwhile)."""
        self._keep(self._imu_at, (self._stamp(t), accel_body, gyro_body))

    def _imu_at(self, ns: int, accel_body: Any, gyro_body: Any) -> None:
        sec, nsec = divmod(ns, 1_000_000_000)
        g = self._g_imu
        self._add(ns, g.records, g.stamped(ns, sec, nsec, *_xyz(gyro_body), *_xyz(accel_body)))

    def setpoint(self, t: float, sp: Setpoint) -> None:
        """Set point -> /setpoint/pose (p*, yaw*), /setpoint/twist (v*), /setpoint/modes."""
        ns = self._stamp(t)
        g = self._g_sp
        self._append(ns, g.records, g.stamped(ns, *divmod(ns, 1_000_000_000), *_setpoint_values(sp)))

    def command(self, cmd: Command, preset: str) -> None:
        """Controller output -> /tmdc/command and its internals -> /tmdc/diagnostics (stamp cmd.t)."""
        ns = self._stamp(cmd.t)
        g = self._cmd_group(cmd, preset)
        self._append(ns, g.records, g.stamped(ns, *divmod(ns, 1_000_000_000), *_command_values(cmd)))

    def _cmd_group(self, cmd: Command, preset: str) -> Group:
        key = (preset, cmd.diag.ticked)
        return self._g_cmd.get(key) or self._keyed(self._g_cmd, key, lambda: Group(self._cmd_parts(*key)))

    def _cmd_parts(self, preset: str, ticked: frozenset[str]) -> list[tuple[int, Layout]]:
        T, c, z = self._ts.types, self._conns, np.zeros
        cmd = T["tmdc_msgs/msg/Command"](self._hdr(0, WORLD), 0.0, 0.0, 0.0, 0.0, str(preset))
        diag = T["tmdc_msgs/msg/Diagnostics"](self._hdr(0, WORLD), z(3), z(3), z(3), 0.0, 0.0, sorted(ticked))
        return [
            (c["/tmdc/command"], Layout(self._ts, cmd, (("header.stamp",), ("thrust", "roll", "pitch", "yaw_rate")))),
            (c["/tmdc/diagnostics"], Layout(self._ts, diag, (("header.stamp",), ("v_sp", "a_sp", "e_a", "d_gamma", "gamma")))),
        ]

    def call(self, s: TruthState, e: Estimate, sp: Setpoint, cmd: Command, preset: str) -> None:
        """One controller call of a simulated run: :meth:`truth`, :meth:`estimate`,
        :meth:`setpoint` (stamped ``s.t``) and :meth:`command` -- the same messages in the same
        order -- added to the chunk as one buffer, at about three quarters of the four calls' cost.
        The estimate and the command must carry the truth's time (else: the four calls)."""
        if not (e.t == s.t == cmd.t):
            self.truth(s)
            self.estimate(e)
            self.setpoint(s.t, sp)
            self.command(cmd, preset)
            return
        self._keep(self._call_at, (self._stamp(s.t), s, e, sp, cmd, preset))

    def _call_at(self, ns: int, s: TruthState, e: Estimate, sp: Setpoint, cmd: Command, preset: str) -> None:
        sec, nsec = divmod(ns, 1_000_000_000)
        tg, cg = self._truth_group(s), self._cmd_group(cmd, preset)
        eg, sg = self._g_est, self._g_sp
        rs = self._rs_call.get((tg, cg)) or self._keyed(self._rs_call, (tg, cg), lambda: joined(tg, eg, sg, cg))
        buf = b"".join(
            (
                tg.stamped(ns, sec, nsec, *_truth_values(s, self._tf_truth)),
                eg.stamped(ns, sec, nsec, *_estimate_values(e, self._tf_est)),
                sg.stamped(ns, sec, nsec, *_setpoint_values(sp)),
                cg.stamped(ns, sec, nsec, *_command_values(cmd)),
            )
        )
        self._add(ns, rs, buf)

    def event(self, t: float, kind: str, params: dict[str, Any] | None = None) -> None:
        """An event -> /tmdc/events (params as JSON; numpy values etc. converted), and the same as
        a log line -> /rosout (for log panels)."""
        ns = self._stamp(t)
        params_json = to_json(dict(params or {}))
        self._single("/tmdc/events", ns, self._ts.types["tmdc_msgs/msg/Event"](self._hdr(ns, WORLD), str(kind), params_json))
        line = f"{kind} {params_json}" if params else str(kind)
        log = self._ts.types["rcl_interfaces/msg/Log"](self._hdr(ns, WORLD).stamp, LOG_INFO, EVENTS_LOGGER, line, "", "", 0)
        self._single("/rosout", ns, log)

    def model(self, t: float, vehicle: VehicleSpec) -> None:
        """The vehicle drawn for 3D panels -> /tmdc/model (a MarkerArray in base_link, see
        :mod:`.model`). Call once, at the run's start."""
        ns = self._stamp(t)
        self._single("/tmdc/model", ns, vehicle_model(self._ts, vehicle, ns))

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
        self._single("/tmdc/gains", ns, msg)

    # ---- closing ----------------------------------------------------------------------------------
    @property
    def closed(self) -> bool:
        """True once :meth:`close` ran."""
        return self._out.closed

    @property
    def kept_until(self) -> float | None:
        """Plant time (s) of the last message in the file's complete chunks (None: none yet)."""
        end = self._out.time_range[1]
        return None if end is None else end / 1e9

    def close(self) -> None:
        """Finish the MCAP (summary, footer) and write metadata.yaml. Idempotent.

        After a failed write (a full disk), the file is closed after its last complete chunk and
        metadata.yaml says why the recording stopped (custom data ``stopped``); a failure that
        first happens here raises :class:`RecorderError` once the file is closed."""
        out = self._out
        if out.closed:
            return
        failed_before = out.write_error is not None
        try:
            self._write_kept()
            if self._stamp is not _ns:
                self._write_run_info(0)  # nothing was recorded: still say what the run was
            out.close_chunk()
        except OSError:
            if out.write_error is None:
                raise
        finally:
            self._kept = []
            self._append = self._add = self._stamp = self._closed
            err = out.write_error
            custom = {"stopped": f"the recording stopped: {type(err).__name__}: {err}"} if err is not None else {}
            topics = {name: (TOPICS[name].msgtype, self._hashes[name]) for name in self._conns}
            counts = self.counts
            info = bag_metadata(self.mcap_path.name, topics, counts, *out.time_range, custom)
            out.close({"rosbag2": {"serialized_metadata": info["text"]}})
            write_metadata_yaml(self.path, info["doc"])
        if err is not None and not failed_before:
            raise RecorderError(f"{self.mcap_path}: the recording stopped: {type(err).__name__}: {err}")

    def __enter__(self) -> Recorder:
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None) -> None:
        self.close()
