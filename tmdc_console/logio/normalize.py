"""From raw samples to the project's conventions: one clock, ENU/FLU frames, %, then a uniform grid.

Clock rule: each topic's header stamps are compared with its bag (receive) times. Topics whose
median offset (bag - header) agrees with the pose topic's within ``CLOCK_TOLERANCE`` share the
pose topic's header clock and keep their stamps; a topic stamped on another clock (e.g. an
autopilot's boot time) is moved onto it by the difference of the median offsets; topics without
stamps use bag time minus the pose topic's offset. Time 0 is the first pose sample (the earliest
sample if there is no pose): samples before it have negative times.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from typing import Any, NamedTuple

import numpy as np

from . import frames
from .extract import RawSeries
from .frames import GRAVITY
from .model import LogEvent, Series

CLOCK_TOLERANCE = 0.5  # s: header clocks closer than this to the reference are the same clock
MAX_GAP = 0.5  # s: grid samples farther than this from any source sample are NaN

# mavros_msgs/PositionTarget and AttitudeTarget type_mask bits
_PT_IGNORE_P, _PT_IGNORE_V, _PT_IGNORE_YAW = (1, 2, 4), (8, 16, 32), 1024
_AT_IGNORE_THRUST, _AT_IGNORE_ATTITUDE = 64, 128


def common_clock(raw: dict[str, RawSeries], notes: list[str], consume: bool = False) -> tuple[dict[str, np.ndarray], float]:
    """Per role: stamps (ns) on the common clock (see the module docstring), and the reference
    offset (ns): bag time - common clock (0 when the reference has no header stamps).

    ``consume``: the stamps of series that own their arrays are converted in place (their
    ``stamp_ns``/``log_ns`` are used up).
    """
    offsets: dict[str, float] = {}
    for role, rs in raw.items():
        ok = rs.stamp_ns > 0
        if len(ok) and ok.mean() >= 0.5:
            gap = rs.log_ns[ok]
            gap -= rs.stamp_ns[ok]
            offsets[role] = float(np.median(gap, overwrite_input=True))
            del gap
    if "pose" in offsets:
        ref = offsets["pose"]
    elif offsets:
        ref = float(np.median(list(offsets.values())))
    else:
        ref = 0.0
    out: dict[str, np.ndarray] = {}
    for role, rs in raw.items():
        own = consume and rs.owned
        if role in offsets:
            shift = offsets[role] - ref
            if abs(shift) <= CLOCK_TOLERANCE * 1e9:
                shift = 0.0
            else:
                notes.append(
                    f"{rs.topic}: header stamps on another clock ({shift / 1e9:+.3f} s from the pose topic's); moved onto it"
                )
            if own:
                st, log = rs.stamp_ns, rs.log_ns
                log -= int(round(offsets[role]))
                np.copyto(st, log, where=st <= 0)
                st += int(round(shift))
                out[role] = st
            else:
                st = np.where(rs.stamp_ns > 0, rs.stamp_ns, rs.log_ns - int(round(offsets[role])))
                out[role] = st + int(round(shift))
        elif own:
            log = rs.log_ns
            log -= int(round(ref))
            out[role] = log
        else:
            out[role] = rs.log_ns - int(round(ref))
        if own:
            rs.stamp_ns = rs.log_ns = _USED
    return out, ref


_USED = np.zeros(0, dtype=np.int64)  # stamps converted in place (consumed)
_BLOCK = 65536  # rows per call of the attitude conversions (their temporaries are a few times the block)


def _blockwise(fn: Any, x: np.ndarray, *args: Any) -> np.ndarray:
    """``fn(x, *args)`` for a row-wise ``fn`` whose result has x's shape, block by block into x."""
    for i in range(0, len(x), _BLOCK):
        x[i : i + _BLOCK] = fn(x[i : i + _BLOCK], *args)
    return x


def _vec(v: np.ndarray) -> np.ndarray:
    return np.asarray(v, dtype=float).reshape(-1, 3)


def to_series(rs: RawSeries, t: np.ndarray, notes: list[str], inplace: bool = False) -> Series:
    """Convert one role's raw samples to ENU/FLU and project units (t already on the common clock, s).

    ``inplace``: the raw arrays (which the series must own) are used up one by one (``rs.values``
    is emptied; a float64 one is converted in place), and the attitude conversions run in blocks,
    so a large log is not held twice.
    """
    spec = rs.assignment.spec
    w, b = spec.world, spec.body
    v = dict(rs.values)
    if inplace:
        rs.values = {}
    out: dict = {}
    if "p" in v:
        p_src = _vec(v.pop("p") if inplace else v["p"])
        out["p"] = p_src if inplace and w == "enu" else frames.world_vectors(p_src, w)
        del p_src
    if "quat" in v:
        if inplace:
            q = _blockwise(frames.attitudes, np.asarray(v.pop("quat"), dtype=float).reshape(-1, 4), w, b)
        else:
            q = frames.attitudes(np.asarray(v["quat"], dtype=float).reshape(-1, 4), w, b)
        if rs.role == "attitude_setpoint" and "type_mask" in v:
            q[(np.asarray(v["type_mask"]).astype(int) & _AT_IGNORE_ATTITUDE) > 0] = np.nan
        out["quat"] = q
    if "v" in v:
        vel = _vec(v.pop("v") if inplace else v["v"])
        if spec.velocity_frame == "body" and "quat" in out:
            if inplace:
                vb = vel = vel if b == "flu" else frames.body_vectors(vel, b)
                for i in range(0, len(vb), _BLOCK):
                    vb[i : i + _BLOCK] = frames.rotate_body_to_world(out["quat"][i : i + _BLOCK], vb[i : i + _BLOCK])
                out["v"] = vb
            else:
                out["v"] = frames.rotate_body_to_world(out["quat"], frames.body_vectors(vel, b))
        else:
            out["v"] = vel if inplace and w == "enu" else frames.world_vectors(vel, w)
        del vel
    for name in ("accel", "gyro", "body_rate"):
        if name in v:
            x = _vec(v.pop(name) if inplace else v[name])
            out[name] = x if inplace and b == "flu" else frames.body_vectors(x, b)
            del x
    if "thrust" in v:
        if inplace:
            th = np.asarray(v.pop("thrust"), dtype=float)
            th *= spec.scale
        else:
            th = np.asarray(v["thrust"], dtype=float) * spec.scale
        if rs.role == "attitude_setpoint" and "type_mask" in v:
            th[(np.asarray(v["type_mask"]).astype(int) & _AT_IGNORE_THRUST) > 0] = np.nan
        out["thrust"] = th
    if rs.role == "position_setpoint":
        n = len(t)
        p = out.get("p", np.full((n, 3), np.nan))
        vel = out.get("v", np.zeros((n, 3)))
        if "yaw" in v:
            if w in ("enu", "ned"):
                yaw = frames.yaw_to_enu(np.asarray(v["yaw"], dtype=float), w)
            else:
                yaw = np.asarray(v["yaw"], float) if inplace else np.array(v["yaw"], dtype=float)
        elif "quat" in out:
            yaw = frames.quat_to_rpy(out["quat"])[:, 2]
        else:
            yaw = np.full(n, np.nan)
        pos_mode = np.isfinite(p)
        if not spec.feedforward:  # the velocity a position loop produced, not an input to one
            vel = np.where(pos_mode, 0.0, vel)
        if "type_mask" in v:  # mavros PositionTarget: ignored fields are not set points
            mask = np.asarray(v["type_mask"]).astype(int)
            for i in range(3):
                ign_p, ign_v = (mask & _PT_IGNORE_P[i]) > 0, (mask & _PT_IGNORE_V[i]) > 0
                pos_mode[:, i] &= ~ign_p
                p[ign_p, i] = np.nan
                vel[ign_v, i] = 0.0
            yaw[(mask & _PT_IGNORE_YAW) > 0] = np.nan
        out.update(p=p, v=np.nan_to_num(vel, copy=not inplace), yaw=yaw, pos_mode=pos_mode)
        out.pop("quat", None)
    if "arming_state" in v:  # PX4 vehicle_status: 2 = armed (1 standby, 0 init, others errors)
        out["armed"] = (np.asarray(v["arming_state"]) == PX4_ARMED).astype(float)
    if "landed_state" in v:  # MAV_LANDED_STATE: 1 on ground, 2 in air, 3 take-off, 4 landing, 0 unknown
        ls = np.asarray(v["landed_state"], dtype=float)
        out["landed"] = np.where((ls >= 1) & (ls <= 4), (ls == 1).astype(float), np.nan)
    if rs.role == "motors" and "outputs" in v:
        outputs = np.asarray(v["outputs"], dtype=float).reshape(len(t), -1)
        out["outputs"], out["level"], range_from = _motor_level(rs, outputs, notes)
        out["raw"] = _motor_raw(outputs[:, : spec.motors])
    for name in ("channels", "armed", "landed", "mode_x", "mode_y", "mode_z", "valid"):
        if name in v:
            out[name] = np.asarray(v[name], dtype=float)
    for name, texts in rs.texts.items():
        out[name] = list(texts)
    fr = f"{w}/{b}" + (" -> enu/flu" if (w, b) != ("enu", "flu") else "")
    meta = {"range": spec.range, "range_from": range_from} if rs.role == "motors" and "outputs" in v else {}
    return Series(t, out, rs.topic, rs.msgtype, fr, meta)


PX4_ARMED = 2  # vehicle_status.arming_state
DEFAULT_PWM = (1000.0, 2000.0)  # us: a motor output's range when neither the mapping nor the log gives one


def motor_range(rs: RawSeries, x: np.ndarray) -> tuple[tuple[float, float], str]:
    """The output range the motors are read over and where it came from: the mapping's or the
    log's; else outputs within -1..1 are normalised (0..1, or -1..1 where they go negative);
    else PWM 1000-2000 us, ``"assumed"``."""
    spec = rs.assignment.spec
    if spec.range is not None:
        return spec.range, "given"
    ok = np.isfinite(x)
    if ok.any() and float(np.abs(x[ok]).max()) <= 1.05:
        return ((-1.0, 1.0) if float(x[ok].min()) < -0.05 else (0.0, 1.0)), "normalised"
    return DEFAULT_PWM, "assumed"


def _motor_level(rs: RawSeries, x: np.ndarray, notes: list[str]) -> tuple[np.ndarray, np.ndarray, str]:
    """The first ``motors`` outputs, their mean level 0..1 over the output range (NaN, and
    anything below the range, such as PWM_DISARMED, count as stopped) and where the range came from."""
    spec = rs.assignment.spec
    x = x[:, : spec.motors]
    (lo, hi), how = motor_range(rs, x)
    if how == "assumed":
        notes.append(
            f"motors: {rs.topic} read as PWM {lo:g}-{hi:g} us (no range in the mapping or the log; give 'range' in a mapping file)"
        )
    elif how == "normalised":
        notes.append(f"motors: {rs.topic} within -1..1 with no range given: read as normalised {lo:g}..{hi:g}")
    level = np.clip((np.nan_to_num(x, nan=lo) - lo) / (hi - lo), 0.0, 1.0).mean(axis=1) if x.shape[1] else np.zeros(len(x))
    return x, level, how


def _motor_raw(x: np.ndarray) -> np.ndarray:
    """The mean of the motors' outputs as logged (their own units: PWM us or normalised), NaN
    where every motor is NaN (PX4's actuator_motors: stopped); no range is assumed."""
    out = np.full(len(x), np.nan)
    ok = np.isfinite(x).any(axis=1) if x.shape[1] else np.zeros(len(x), bool)
    if ok.any():
        out[ok] = np.nanmean(x[ok], axis=1)
    return out


def _sorted(t: np.ndarray, s: Series) -> Series:
    if len(t) < 2 or np.all(np.diff(t) >= 0):
        return s
    order = np.argsort(t, kind="stable")
    data = {k: (np.asarray(x)[order] if isinstance(x, np.ndarray) else [x[i] for i in order]) for k, x in s.data.items()}
    return Series(t[order], data, s.topic, s.msgtype, s.frames, s.meta)


class Normalised(NamedTuple):
    """What :func:`normalise` returns: t0 (ns on the common clock), series, logged events, and
    ``ref_offset_ns`` (bag time - common clock, to put bag times on the log's clock)."""

    t0_ns: int
    series: dict[str, Series]
    events: list[LogEvent]
    ref_offset_ns: float


def normalise(raw: dict[str, RawSeries], notes: list[str], consume: bool = False) -> Normalised:
    """All roles on the common clock in ENU/FLU, t = 0 at the first pose sample.

    ``consume``: ``raw`` is used up (emptied; series that own their arrays are converted in
    place), so a large log's numbers are not held twice.
    """
    stamps, ref = common_clock(raw, notes, consume)
    if "pose" in stamps and len(stamps["pose"]):
        t0 = int(stamps["pose"].min())
    else:
        firsts = [int(s.min()) for s in stamps.values() if len(s)]
        t0 = min(firsts) if firsts else 0
    series: dict[str, Series] = {}
    for role in list(raw):
        rs = raw.pop(role) if consume else raw[role]
        st = stamps.pop(role)
        if consume and rs.owned:
            st -= t0
            t = st / 1e9
        else:
            t = (st - t0) / 1e9
        del st
        series[role] = _sorted(t, to_series(rs, t, notes, inplace=consume and rs.owned))
        del rs
    _merge_setpoints(series, notes)
    events = _logged_events(series, notes)
    return Normalised(t0, series, events, ref)


def _merge_setpoints(series: dict[str, Series], notes: list[str]) -> None:
    """The console records p*, v* and the axis modes on three topics: join them into one set point."""
    sp = series.get("position_setpoint")
    vel, modes = series.pop("velocity_setpoint", None), series.pop("setpoint_modes", None)
    if sp is None:
        return
    for other, what in ((vel, "v"), (modes, "modes")):
        if other is None:
            continue
        idx = np.clip(np.searchsorted(other.t, sp.t - 1e-6), 0, len(other.t) - 1)
        if what == "v":
            sp.data["v"] = other["v"][idx]
        else:
            sp.data["pos_mode"] = np.stack([other[f"mode_{a}"][idx] == 0 for a in "xyz"], axis=1)
        notes.append(f"set point: {what} from {other.topic}")


def _logged_events(series: dict[str, Series], notes: list[str]) -> list[LogEvent]:
    out: list[LogEvent] = []
    ev = series.pop("events", None)
    if ev is not None:
        for t, kind, params in zip(ev.t, ev["kind"], ev["params"], strict=True):
            try:
                prm = json.loads(params) if params else {}
            except ValueError:
                prm = {"raw": params}
            out.append(LogEvent(kind, float(t), prm if isinstance(prm, dict) else {"value": prm}, "logged"))
    st = series.get("state")
    if st is not None and len(st):
        armed = st["armed"] if "armed" in st else None
        modes = st["mode"] if "mode" in st else None
        for i in range(len(st)):
            if armed is not None and (i == 0 or armed[i] != armed[i - 1]) and (i > 0 or armed[i]):
                out.append(LogEvent("arm" if armed[i] else "disarm", float(st.t[i]), {}, "logged"))
            if modes is not None and (i == 0 or modes[i] != modes[i - 1]):
                out.append(LogEvent("mode", float(st.t[i]), {"mode": modes[i]}, "logged"))
    return sorted(out, key=lambda e: e.t)


# ---- the uniform grid ---------------------------------------------------------------------------
@dataclass
class Grid:
    """A log on a uniform time grid (``rate`` Hz), every array's first axis the sample.

    p (m, world), v (m/s, world), quat (w,x,y,z body->world), rpy (rad, ZYX), f_body (specific
    force, m/s^2 body FLU, bin-averaged), gyro (rad/s body), a (world acceleration without
    gravity, m/s^2, from the IMU less its mean offset from dv/dt: the accelerometer bias),
    thrust (%, from ``thrust_source``), p_sp/v_sp (m, m/s world), yaw_sp (rad), pos_mode (bool,
    per axis), armed / landed (1, 0, NaN unknown: the log's own state, held), motor (mean motor
    output 0..1). Missing signals are NaN; ``have`` names the ones the log provides.
    """

    t: np.ndarray
    rate: float
    p: np.ndarray
    v: np.ndarray
    quat: np.ndarray
    rpy: np.ndarray
    f_body: np.ndarray
    gyro: np.ndarray
    a: np.ndarray
    thrust: np.ndarray
    p_sp: np.ndarray
    v_sp: np.ndarray
    yaw_sp: np.ndarray
    pos_mode: np.ndarray
    armed: np.ndarray
    landed: np.ndarray
    motor: np.ndarray
    have: set[str] = field(default_factory=set)
    thrust_source: str = ""
    topics: dict[str, str] = field(default_factory=dict)  # role -> the topic it came from
    motor_raw: np.ndarray | None = None  # (N,) mean motor output as logged; None without motors
    motor_range: tuple[float, float] | None = None  # the range the mapping or the log gave (None: none given)


def _gapmask(src_t: np.ndarray, t: np.ndarray, max_gap: float) -> np.ndarray:
    """True where a grid time lies between two source samples at most ``max_gap`` apart."""
    if len(src_t) < 2:
        return np.zeros(len(t), bool) if len(src_t) == 0 else np.abs(t - src_t[0]) < 1e-9
    i = np.clip(np.searchsorted(src_t, t), 1, len(src_t) - 1)
    inside = (t >= src_t[0] - 1e-9) & (t <= src_t[-1] + 1e-9)
    return inside & ((src_t[i] - src_t[i - 1]) <= max_gap)


def interp(src_t: np.ndarray, x: np.ndarray, t: np.ndarray, max_gap: float = MAX_GAP) -> np.ndarray:
    """Linear interpolation of (N,) or (N,k) samples onto ``t``; NaN outside and across gaps."""
    x = np.asarray(x, dtype=float)
    two = x.reshape(len(x), -1)
    out = np.full((len(t), two.shape[1]), np.nan)
    ok = _gapmask(src_t, t, max_gap)
    for k in range(two.shape[1]):
        good = np.isfinite(two[:, k])
        if good.sum() >= 2:
            out[ok, k] = np.interp(t[ok], src_t[good], two[good, k])
    return out if x.ndim > 1 else out[:, 0]


def hold(src_t: np.ndarray, x: Any, t: np.ndarray, stale: float | None = None) -> np.ndarray:
    """Zero-order hold (the last sample at or before each time); NaN before the first and, with
    ``stale`` (s), more than that after the last sample held (a command topic that stopped)."""
    x = np.asarray(x)
    idx = np.searchsorted(src_t, t + 1e-9, side="right") - 1
    out = x[np.clip(idx, 0, len(x) - 1)].astype(float)
    bad = idx < 0
    if stale is not None and len(src_t):
        bad |= (t - src_t[np.clip(idx, 0, len(src_t) - 1)]) > stale
    out[bad] = np.nan
    return out


def bin_mean(src_t: np.ndarray, x: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Mean of the samples in each grid interval [t_k - dt/2, t_k + dt/2) (an anti-aliasing
    decimation for fast signals such as a vibrating IMU); empty bins are interpolated."""
    x = np.asarray(x, dtype=float).reshape(len(src_t), -1)
    dt = t[1] - t[0] if len(t) > 1 else 1.0
    k = np.floor((src_t - t[0]) / dt + 0.5).astype(np.int64)
    inside = (k >= 0) & (k < len(t))
    k, xs = k[inside], x[inside]
    out = np.full((len(t), x.shape[1]), np.nan)
    counts = np.bincount(k, minlength=len(t)).astype(float)
    for j in range(x.shape[1]):
        s = np.bincount(k, weights=xs[:, j], minlength=len(t))
        with np.errstate(invalid="ignore", divide="ignore"):
            out[:, j] = s / counts
    empty = counts == 0
    if empty.any() and (~empty).sum() >= 2:
        fill = interp(t[~empty], out[~empty], t, max_gap=MAX_GAP)
        out[empty] = fill[empty]
    return out


def _nlerp(src_t: np.ndarray, q: np.ndarray, t: np.ndarray) -> np.ndarray:
    q = np.asarray(q, dtype=float).copy()
    good = np.isfinite(q).all(axis=1)
    q, src_t = q[good], src_t[good]
    if len(q) < 2:
        return np.full((len(t), 4), np.nan)
    flip = np.cumsum(np.r_[False, np.einsum("ij,ij->i", q[1:], q[:-1]) < 0]) % 2 == 1  # hemisphere continuity
    q[flip] *= -1
    out = interp(src_t, q, t)
    n = np.linalg.norm(out, axis=1, keepdims=True)
    return out / np.where(n > 0, n, np.nan)


def make_grid(series: dict[str, Series], rate: float = 100.0, span: tuple[float, float] | None = None) -> Grid:
    """Resample a log's series onto a uniform grid at ``rate`` Hz over the pose topic's span."""
    pose = series["pose"]
    if span is None:
        span = (float(pose.t[0]), float(pose.t[-1]))
    n = max(int(np.floor((span[1] - span[0]) * rate + 1e-9)) + 1, 1)
    t = span[0] + np.arange(n) / rate
    have: set[str] = {"p"}
    p = interp(pose.t, pose["p"], t)
    quat = np.full((n, 4), np.nan)
    for role in ("pose", "attitude", "imu"):
        s = series.get(role)
        if s is not None and "quat" in s and np.isfinite(s["quat"]).all(axis=1).mean() > 0.5:
            quat = _nlerp(s.t, s["quat"], t)
            have.add("quat")
            break
    rpy = frames.quat_to_rpy(quat)
    if "velocity" in series:
        v = interp(series["velocity"].t, series["velocity"]["v"], t)
        have.add("v")
    elif "v" in pose:
        v = interp(pose.t, pose["v"], t)
        have.add("v")
    else:
        v = np.gradient(p, t, axis=0) if n > 2 else np.zeros_like(p)
    imu = series.get("imu")
    f_body = gyro = np.full((n, 3), np.nan)
    if imu is not None and len(imu) > 2:
        fast = imu.rate_hz > 1.5 * rate
        f_body = bin_mean(imu.t, imu["accel"], t) if fast else interp(imu.t, imu["accel"], t)
        gyro = bin_mean(imu.t, imu["gyro"], t) if fast else interp(imu.t, imu["gyro"], t)
        have |= {"f_body", "gyro"}
    if "f_body" in have and "quat" in have:
        a = frames.rotate_body_to_world(quat, f_body) - (0.0, 0.0, GRAVITY)
        # accelerometer bias: the mean gap between the IMU's acceleration and the velocity's
        # derivative (integrated over the log, that gap is the bias)
        dv = np.gradient(v, t, axis=0) if n > 2 else np.zeros_like(v)
        ok = np.isfinite(a).all(axis=1) & np.isfinite(dv).all(axis=1)
        if ok.sum() > rate:
            a = a - np.mean(a[ok] - dv[ok], axis=0)
        have.add("a")
    else:
        a = np.gradient(v, t, axis=0) if n > 2 else np.zeros_like(v)
    thrust, source = _thrust(series, t)
    if source:
        have.add("thrust")
    state = {}
    for role, signal in (("state", "armed"), ("landed", "landed")):
        s = series.get(role)
        if s is not None and signal in s and np.isfinite(s[signal]).any():
            ok = np.isfinite(s[signal])
            state[signal] = hold(s.t[ok], s[signal][ok], t, stale=state_stale(s.t[ok]))
            have.add(signal)
        else:
            state[signal] = np.full(n, np.nan)
    mot = series.get("motors")
    motor = np.full(n, np.nan)
    motor_raw = None
    if mot is not None and len(mot) and "level" in mot:
        motor = hold(mot.t, mot["level"], t, stale=COMMAND_STALE)
        have.add("motor")
        if "raw" in mot:
            motor_raw = hold(mot.t, mot["raw"], t, stale=COMMAND_STALE)
    sp = series.get("position_setpoint")
    if sp is not None and len(sp):
        p_sp, v_sp = hold(sp.t, sp["p"], t), hold(sp.t, sp["v"], t)
        yaw_sp, pos_mode = hold(sp.t, sp["yaw"], t), hold(sp.t, sp["pos_mode"], t) == 1.0
        have.add("setpoint")
    else:
        p_sp, v_sp = np.full((n, 3), np.nan), np.full((n, 3), np.nan)
        yaw_sp, pos_mode = np.full(n, np.nan), np.ones((n, 3), bool)
    return Grid(
        t, rate, p, v, quat, rpy, f_body, gyro, a, thrust, p_sp, v_sp, yaw_sp, pos_mode,
        state["armed"], state["landed"], motor, have, source, {r: s.topic for r, s in series.items()},
        motor_raw, mot.meta.get("range") if mot is not None else None,
    )  # fmt: skip


COMMAND_STALE = 1.0  # s: a command held longer than this after its topic stopped is unknown
STATE_STALE = 5.0  # s: the least a state (armed, landed) is held after its last message


def state_stale(t: np.ndarray) -> float:
    """How long a state sample stays true (s): 5 s, or 5 of the topic's periods if it is slower
    (state topics come at about 1 Hz; a log cut after one message must not hold it forever)."""
    return max(STATE_STALE, 5.0 * float(np.median(np.diff(t)))) if len(t) > 1 else STATE_STALE


THRUST_ROLES = (("attitude_setpoint", "thrust"), ("thrust", "thrust"), ("motors", "level"))  # in order of preference


def thrust_sources(series: dict[str, Series]) -> list[tuple[str, Series, str]]:
    """Every thrust the log carries, in order of preference: (role, series, signal)."""
    out = []
    for role, signal in THRUST_ROLES:
        s = series.get(role)
        if s is not None and signal in s and np.isfinite(s[signal]).any():
            out.append((role, s, signal))
    return out


def _thrust(series: dict[str, Series], t: np.ndarray) -> tuple[np.ndarray, str]:
    """The thrust (%) on the grid from the preferred source that covers the log about as well as
    the best one (a set point logged only in offboard loses to the mixer input logged always),
    and the source's name; motor outputs count as thrust (PX4's mixer is linear in thrust)."""
    best: list[tuple[float, np.ndarray, str]] = []
    for role, s, signal in thrust_sources(series):
        ok = np.isfinite(s[signal])
        x = hold(s.t[ok], s[signal][ok] * (100.0 if signal == "level" else 1.0), t, stale=COMMAND_STALE)
        name = f"{s.topic} ({role}{'' if signal == 'thrust' else ', mean motor output'})"
        best.append((float(np.isfinite(x).mean()) if len(x) else 0.0, x, name))
    if not best:
        return np.full(len(t), np.nan), ""
    top = max(c for c, _, _ in best)
    cover, x, name = next(b for b in best if b[0] >= 0.9 * top)
    return x, name
