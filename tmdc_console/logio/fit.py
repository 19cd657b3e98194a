"""Estimate what a vehicle file needs from a log: hover thrust (hence max thrust), the motor /
thrust response lag, horizontal drag -- and write the vehicle file.

- Hover thrust (%): median over hover phases before any grasp (and after a release) of the
  commanded thrust x cos(tilt) x g / (g + a_z); a log that never hovers uses its level flight.
  Max thrust per rotor = m g / (4 hover), with m the given mass or the base file's (only
  m / max thrust is observable without a known mass).
- Thrust lag tau (s): the body-z specific force f_z(t) is fitted as k * lag_tau(u)(t) + c, u the
  thrust command, over a grid of tau in [5, 300] ms, both signals high-passed (2 s median) so only
  the fast dynamics count; the tau with the least residual wins (it includes the IMU's and the
  link's delays); a best tau at the grid's edge, or one explaining under 2 % of the fast specific
  force, is not an estimate and the base file's stays.
- The vehicle file says, on each of these values, whether it was fitted (from what) or is the
  base file's (and which input was missing).
- Drag: body-frame horizontal specific force against body-frame velocity (a rotor's thrust has
  no horizontal body component): slope = -(linear / m + rotor x f_z); needs flight above 0.3 m/s,
  otherwise the base file's values are kept.
- Rotor vibration (``sensors.vibration``): the mean square of the body x/y accelerometer in hover,
  at the log's own IMU rate, above the motion (a 0.25 s running mean taken off) and less the
  file's white noise, is what the rotors' imbalance leaves after the IMU's sample-window
  averaging: sum_i (A r_i att_i)^2 / 2 per axis, r_i each rotor's share of hover thrust (from
  the file's mixer), att_i = |sinc| of its rate (the file's ``vibration_hz`` x sqrt(r_i)) over
  the log's sample window. Solved for the per-rotor amplitude A; any other shaking above ~3 Hz
  (an oscillating attitude loop, a loose mount) counts as vibration too.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml
from scipy.ndimage import median_filter
from scipy.signal import lfilter

from ..core.gains import GRAVITY
from ..plants.flight_controller import FlightController
from ..vehicle import VehicleSpec, vehicle_from_mapping
from .errors import LogError
from .frames import rotate_world_to_body
from .loader import grid
from .mapping import shipped_mappings
from .model import FlightLog
from .normalize import Grid
from .ulog import _shipped

TAU_GRID = np.geomspace(0.005, 0.3, 60)
MIN_SPEED = 0.3  # m/s of horizontal speed needed to fit drag
MIN_LAG_R2 = 0.02  # a thrust-lag fit explaining less of the fast specific force is noise (IMU vibration dominates R^2)


@dataclass
class FitResult:
    """Estimates (None = not identifiable from this log) and the vehicle file built from them."""

    hover_thrust_pct: float | None
    max_thrust_per_rotor: float | None
    mass: float
    motor_tau: float | None
    drag_linear_xy: tuple[float, float] | None
    vibration: float | None
    vehicle: dict[str, Any]
    base: VehicleSpec
    samples: dict[str, int] = field(default_factory=dict)
    notes: list[str] = field(default_factory=list)
    fitted: dict[str, str] = field(default_factory=dict)  # vehicle-file key -> what it was fitted from
    kept: dict[str, str] = field(default_factory=dict)  # vehicle-file key -> why the base file's value stays
    autopilot: AutopilotHover | None = None  # what the autopilot knew of its hover thrust

    def as_dict(self) -> dict[str, Any]:
        return {
            "hover_thrust_pct": self.hover_thrust_pct,
            "max_thrust_per_rotor_N": self.max_thrust_per_rotor,
            "mass_kg": self.mass,
            "motor_tau_s": self.motor_tau,
            "drag_linear_xy": list(self.drag_linear_xy) if self.drag_linear_xy else None,
            "vibration_m_s2": self.vibration,
            "base": self.base.name,
            "samples": self.samples,
            "fitted": self.fitted,
            "kept": self.kept,
            "autopilot": self.autopilot.as_dict() if self.autopilot is not None else None,
            "notes": self.notes,
        }


def _loaded(log: FlightLog, g: Grid) -> np.ndarray:
    """Where a payload is on: from each grasp until the next release."""
    mask = np.zeros(len(g.t), bool)
    loads = sorted((e.t, e.kind) for e in log.events if e.kind in ("grasp", "release"))
    for t, kind in loads:
        if kind == "grasp":
            nxt = next((t2 for t2, k2 in loads if t2 > t and k2 == "release"), np.inf)
            mask |= (g.t >= t - 0.2) & (g.t < nxt + 1.0)
    return mask


def _unloaded_hover(log: FlightLog, g: Grid) -> np.ndarray:
    mask = np.zeros(len(g.t), bool)
    for ph in log.phases:
        if ph.kind == "hover":
            mask |= (g.t >= ph.start + 0.5) & (g.t <= ph.end)
    return mask & ~_loaded(log, g)


def thrust_missing(log: FlightLog) -> str:
    """Why a log has no thrust, naming what was looked for."""

    maps = [_shipped()] if log.format == "ulog" else shipped_mappings()
    looked = []
    for m in maps:
        for role in ("attitude_setpoint", "thrust", "motors"):
            looked += [s.topic for s in m.roles.get(role, []) if s.topic not in looked and s.topic != "*"]
    present = [f"{r} {log[r].topic} has no finite thrust" for r in ("attitude_setpoint", "thrust", "motors") if log.has(r)]
    return "no thrust in the log (" + ("; ".join(present) + "; " if present else "") + "looked for " + ", ".join(looked) + ")"


def hover_missing(log: FlightLog, g: Grid) -> str:
    """Why no unloaded hover thrust sample was found: no thrust, no hover, or no thrust in the hovers."""
    if "thrust" not in g.have:
        return thrust_missing(log)
    hovers = [p for p in log.phases if p.kind == "hover"]
    if not hovers:
        kinds = ", ".join(f"{p.kind}[{p.index}] {p.start:.1f}-{p.end:.1f} s" for p in log.phases) or "none"
        return f"no hover phase in the log and under 1 s of level flight (phases: {kinds})"
    sel = _unloaded_hover(log, g)
    if sel.sum() < g.rate:
        return "every hover is loaded (after a grasp) or shorter than 1.5 s, and no level flight either"
    return f"the thrust ({g.thrust_source}) is not logged during the hovers ({int(np.isfinite(g.thrust[sel]).sum())} samples)"


LEVEL_AZ, LEVEL_TILT = 1.0, np.radians(20.0)  # m/s^2, rad: "level flight" for a log with no hover


def fit_hover(log: FlightLog, g: Grid) -> tuple[float | None, int, str]:
    """Hover thrust (%) with the vehicle's own mass, the samples it rests on, and where from:
    "hover" -- thrust x cos(tilt) where the vehicle holds height (a hover phase: its vertical
    acceleration is zero there by definition, and an accelerometer's bias must not move it) --
    or "level flight" (|a_z| < 1 m/s^2, tilt < 20 deg in hover or move) for a log that never
    hovers, where thrust x cos(tilt) x g / (g + a_z) is the hover thrust."""
    if "thrust" not in g.have:
        return None, 0, ""
    tilt = np.cos(g.rpy[:, 0]) * np.cos(g.rpy[:, 1]) if "quat" in g.have else np.ones(len(g.t))
    az = np.where(np.isfinite(g.a[:, 2]), g.a[:, 2], 0.0) if "a" in g.have else np.zeros(len(g.t))
    az = median_filter(az, size=int(g.rate) | 1, mode="nearest")  # the slow part: a climb, not noise
    eff = g.thrust * tilt
    sel = _unloaded_hover(log, g) & np.isfinite(g.thrust)
    where = "hover"
    if sel.sum() < g.rate:
        eff = eff * GRAVITY / (GRAVITY + az)
        level = (np.abs(az) < LEVEL_AZ) & (tilt > np.cos(LEVEL_TILT)) & ("a" in g.have)
        sel = _flight_mask(log, g) & level & np.isfinite(g.thrust) & ~_loaded(log, g)
        where = "level flight"
    if sel.sum() < g.rate:
        return None, int(sel.sum()), ""
    return float(np.median(eff[sel])), int(sel.sum()), where


def _unranged_motors(log: FlightLog, g: Grid) -> str:
    """Why a thrust from motor outputs with no known range is no hover thrust ("" if it is not one):
    their hover level is the log's own, in us, but a percentage needs the range."""
    if "mean motor output" not in g.thrust_source or not log.has("motors"):
        return ""
    if log["motors"].meta.get("range_from") != "assumed":
        return ""
    lv = (log.info.get("levels") or {}).get("motors") or {}
    level = f"; the log's own hover output is {lv['hover']:.0f} us over an idle of {lv['idle']:.0f} us" if lv.get("hover") else ""
    return (
        f"the thrust is the motor outputs ({log['motors'].topic}) and their range is not known (1000-2000 us would be"
        f" an assumption){level}: give 'range' in a mapping file"
    )


def _flight_mask(log: FlightLog, g: Grid) -> np.ndarray:
    mask = np.zeros(len(g.t), bool)
    for ph in log.phases:
        if ph.kind in ("hover", "move"):
            mask |= (g.t >= ph.start + 0.5) & (g.t <= ph.end - 0.5)
    return mask


def fit_lag(log: FlightLog, g: Grid) -> tuple[float | None, int, float]:
    """Thrust response lag (s), the samples used and the fit's R^2."""
    if "thrust" not in g.have or "f_body" not in g.have:
        return None, 0, 0.0
    sel = _flight_mask(log, g) & np.isfinite(g.thrust) & np.isfinite(g.f_body[:, 2])
    if sel.sum() < 5 * g.rate:
        return None, int(sel.sum()), 0.0
    u = np.nan_to_num(g.thrust)
    f = np.nan_to_num(g.f_body[:, 2])
    size = int(2 * g.rate) | 1
    hp = lambda x: x - median_filter(x, size=size, mode="nearest")  # noqa: E731
    fh = hp(f)[sel]
    dt = 1.0 / g.rate
    best = (np.inf, None, 0.0)
    for tau in TAU_GRID:
        a = math.exp(-dt / tau)
        y = lfilter([0.0, 1.0 - a], [1.0, -a], u)  # first-order lag of a held command
        yh = hp(y)[sel]
        den = float(yh @ yh)
        if den <= 0:
            continue
        k = float(yh @ fh) / den
        res = float(np.sum((fh - k * yh) ** 2))
        if res < best[0] and k > 0:
            best = (res, float(tau), 1.0 - res / max(float(fh @ fh), 1e-12))
    return best[1], int(sel.sum()), best[2]


def fit_drag(log: FlightLog, g: Grid, mass: float, rotor: float) -> tuple[tuple[float, float] | None, int]:
    """Linear drag (N per m/s, body x and y) from body-frame specific force against velocity."""
    if "f_body" not in g.have or "quat" not in g.have:
        return None, 0

    sel = (
        _flight_mask(log, g) & np.isfinite(g.quat).all(axis=1) & np.isfinite(g.v).all(axis=1) & np.isfinite(g.f_body).all(axis=1)
    )
    if not sel.any():
        return None, 0
    v_b = rotate_world_to_body(g.quat[sel], g.v[sel])
    f = g.f_body[sel]
    out = []
    for k in (0, 1):
        if np.percentile(np.abs(v_b[:, k]), 95) < MIN_SPEED:
            return None, int(sel.sum())
        A = np.column_stack([v_b[:, k], np.ones(len(v_b))])
        slope = float(np.linalg.lstsq(A, f[:, k], rcond=None)[0][0])
        out.append(max(0.0, -slope * mass - rotor * float(np.median(f[:, 2])) * mass))
    return (out[0], out[1]), int(sel.sum())


def fit_vibration(log: FlightLog, base: VehicleSpec) -> tuple[float | None, int, str]:
    """Rotor vibration amplitude (m/s^2 peak per rotor at hover thrust), samples used, and a note."""
    from scipy.ndimage import uniform_filter1d  # noqa: PLC0415 - scipy loads only when this runs

    if not log.has("imu") or len(log["imu"]) < 20:
        return None, 0, "no IMU in the log"
    imu = log["imu"]
    t, acc = np.asarray(imu.t, float), np.asarray(imu["accel"], float)
    dt = np.diff(t)
    dt = dt[(dt > 0) & (dt < 3 * np.median(dt))]  # the mean sample period, gaps left out: an 80 Hz IMU
    fs = 1.0 / float(np.mean(dt))  # on a 1 kHz clock has 12 and 13 ms steps, median 12
    win = max(3, int(round(0.25 * fs)))
    pieces = []
    for ph in log.phases:
        sel = (t >= ph.start + 0.5) & (t <= ph.end) & np.isfinite(acc[:, :2]).all(axis=1)
        if ph.kind != "hover" or sel.sum() < 4 * win:
            continue
        a = acc[sel, :2]
        pieces.append(a - uniform_filter1d(a, win, axis=0, mode="nearest"))
    if not pieces:
        return None, 0, "no hover with IMU samples"
    hf = np.concatenate(pieces)
    # white noise loses 1/win of its variance to the running mean; the rest is vibration
    noise = base.sensors.accel_noise**2 * (1.0 - 1.0 / win)
    ms = float(np.mean(hf**2)) - noise
    s = base.sensors
    hover = FlightController(base).mix(base.mass * GRAVITY, [0.0, 0.0, 0.0])
    r = np.asarray(hover) / (base.mass * GRAVITY / 4.0)
    x = np.pi * s.vibration_hz * np.sqrt(r) / fs
    att = np.abs(np.sinc(x / np.pi))  # numpy's sinc is sin(pi u) / (pi u)
    gain = float(np.sum((r * att) ** 2) / 2.0)
    if gain < 1e-4:
        return None, len(hf), f"a {s.vibration_hz:g} Hz rotor sampled at {fs:.0f} Hz leaves nothing to measure"
    amp = math.sqrt(max(ms, 0.0) / gain)
    return (
        amp,
        len(hf),
        f"vibration from {len(hf)} hover IMU samples at {fs:.0f} Hz (in-band RMS {math.sqrt(max(ms, 0)):.3f} m/s^2)",
    )


AGREE_PCT = 3.0  # %: a fit and the autopilot's own number this close agree
MIN_HOLD_S = 5.0  # s: a fit resting on less held height than this yields to the autopilot's estimate


@dataclass
class AutopilotHover:
    """What the autopilot knew of its hover thrust (%), beside the fit: PX4's own estimate
    (``hover_thrust_estimate``, median of its valid samples where the vehicle holds height, else
    over the flight), its ``MPC_THR_HOVER`` setting (and changes), and which to trust, why."""

    estimate_pct: float | None = None
    estimate_where: str = ""
    param_pct: float | None = None
    param_changes: list[dict[str, Any]] = field(default_factory=list)
    verdict: str = ""

    def as_dict(self) -> dict[str, Any]:
        return {
            "estimate_pct": self.estimate_pct,
            "estimate_where": self.estimate_where,
            "param_pct": self.param_pct,
            "param_changes": self.param_changes,
            "verdict": self.verdict,
        }


def autopilot_hover(log: FlightLog, g: Grid, fit_pct: float | None, n_fit: int) -> AutopilotHover:
    """The autopilot's hover thrust beside ``fit_pct`` (on ``n_fit`` grid samples) and the verdict."""
    out = AutopilotHover()
    params = log.info.get("params") or {}
    if "MPC_THR_HOVER" in params:
        out.param_pct = 100.0 * float(params["MPC_THR_HOVER"])
    out.param_changes = [
        {"t_s": e.t, "value_pct": 100.0 * e.params["value"]}
        for e in log.events
        if e.kind == "param" and e.params.get("name") == "MPC_THR_HOVER"
    ]
    if log.has("hover_estimate"):
        he = log["hover_estimate"]
        ok = np.isfinite(he["thrust"]) & (np.asarray(he["valid"], float) > 0.5 if "valid" in he else True)
        hold = np.zeros(len(he.t), bool)
        for ph in log.phases:
            if ph.kind == "hover":
                hold |= (he.t >= ph.start) & (he.t <= ph.end)
        air = np.zeros(len(he.t), bool)
        for ph in log.phases:
            if ph.kind != "ground":
                air |= (he.t >= ph.start) & (he.t <= ph.end)
        for mask, where in ((ok & hold, "where the vehicle holds height"), (ok & air, "over the flight")):
            if mask.sum() >= 3:
                out.estimate_pct, out.estimate_where = float(np.median(he["thrust"][mask])), where
                break
    held_s = n_fit / g.rate
    if fit_pct is None:
        ref = out.estimate_pct if out.estimate_pct is not None else out.param_pct
        out.verdict = (
            f"no fit: trust the autopilot's {'estimate' if out.estimate_pct is not None else 'MPC_THR_HOVER setting'} ({ref:.1f} %)"
            if ref is not None
            else ""
        )
        return out
    if out.estimate_pct is not None:
        d = fit_pct - out.estimate_pct
        if abs(d) <= AGREE_PCT:
            out.verdict = f"the fit and PX4's estimate agree ({d:+.1f} %)"
        elif held_s >= MIN_HOLD_S:
            out.verdict = (
                f"the fit differs from PX4's estimate by {d:+.1f} %: trust the fit, it rests on {held_s:.0f} s where the "
                "vehicle holds height; the estimate follows every climb, ground effect and payload it flew through"
            )
        else:
            out.verdict = (
                f"the fit differs from PX4's estimate by {d:+.1f} %: trust the estimate, the fit rests on only "
                f"{held_s:.1f} s of held height (under {MIN_HOLD_S:g} s)"
            )
    elif out.param_pct is not None:
        d = fit_pct - out.param_pct
        out.verdict = (
            f"the fit and MPC_THR_HOVER agree ({d:+.1f} %)"
            if abs(d) <= AGREE_PCT
            else f"the fit differs from MPC_THR_HOVER by {d:+.1f} %: trust the fit, MPC_THR_HOVER is a setting "
            f"(where PX4 starts its estimate), the fit what the vehicle needed to hold height for {held_s:.0f} s"
        )
    return out


def _plain(obj: Any) -> Any:
    if isinstance(obj, dict):
        return {k: _plain(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [_plain(v) for v in obj]
    if isinstance(obj, float):
        return round(obj, 6)
    return obj


def fit_vehicle(log: FlightLog, base: VehicleSpec, mass: float | None = None, name: str | None = None) -> FitResult:
    """Fit ``base`` (a vehicle file) to the log; see the module docstring. A log with no flight
    (every phase on the ground) is refused (:class:`LogError`): nothing in it can be fitted."""
    if not any(ph.kind != "ground" for ph in log.phases):
        src = log.info.get("phase_source") or "the phase detector"
        raise LogError(log.path, f"no flight in the log (only the ground, decided by {src}): nothing to fit")
    g = grid(log)
    notes: list[str] = []
    m = float(mass) if mass is not None else base.mass
    if mass is None:
        notes.append(
            f"mass kept at the base file's {base.mass:.3f} kg: the fitted max thrust is relative to it (pass a mass to fit it)"
        )
    hover, n_h, hover_from = fit_hover(log, g)
    unranged = _unranged_motors(log, g)
    if hover is not None and unranged:
        notes.append(unranged)
        hover, hover_from = None, ""
    tau, n_l, r2 = fit_lag(log, g)
    drag, n_d = fit_drag(log, g, m, base.drag.rotor)
    vib, n_v, vib_note = fit_vibration(log, base)
    data = base.model_dump(mode="json")
    data["name"] = name or f"{base.name}_fit"
    data["description"] = f"fitted from {log.path.name} on {base.name}"
    per_rotor = None
    fitted: dict[str, str] = {}
    kept: dict[str, str] = {}
    if hover is not None and 1.0 < hover < 100.0:
        per_rotor = m * GRAVITY / (hover / 100.0) / 4.0
        data["rotors"]["max_thrust"] = per_rotor
        fitted["rotors.max_thrust"] = (
            f"hover thrust {hover:.1f} % ({g.thrust_source}) on {n_h} {hover_from} samples, mass {m:.3f} kg"
        )
    else:
        why = unranged or (hover_missing(log, g) if hover is None else f"hover thrust {hover:.1f} % is not a hover")
        kept["rotors.max_thrust"] = f"hover thrust not identifiable: {why}"
    if mass is not None:
        gripper = base.gripper.mass if base.gripper else 0.0
        if m <= gripper:
            raise LogError(log.path, f"mass {m} kg is not more than the gripper's {gripper} kg")
        data["airframe"]["mass"] = m - gripper
        fitted["airframe.mass"] = f"the given mass {m:.3f} kg less the gripper's {gripper:g} kg"
    else:
        kept["airframe.mass"] = "no mass given (--mass)"
    if tau is not None and (r2 < MIN_LAG_R2 or tau <= TAU_GRID[0] or tau >= TAU_GRID[-1]):
        failed = []
        if r2 < MIN_LAG_R2:
            failed.append(f"R^2 = {r2:.3f} is under {MIN_LAG_R2}")
        if tau <= TAU_GRID[0] or tau >= TAU_GRID[-1]:
            failed.append(
                f"tau {tau * 1000:.0f} ms is at the edge of the {TAU_GRID[0] * 1000:.0f}-{TAU_GRID[-1] * 1000:.0f} ms grid"
                " (the best fit lies outside it: not an estimate)"
            )
        kept["rotors.motor_tau"] = f"thrust lag not fitted: {' and '.join(failed)} ({n_l} samples, R^2 = {r2:.3f})"
        tau = None
    elif tau is not None:
        data["rotors"]["motor_tau"] = min(max(tau, 0.001), 1.0)
        fitted["rotors.motor_tau"] = f"thrust lag fit R^2 = {r2:.2f} on {n_l} samples"
    else:
        missing = (
            thrust_missing(log)
            if "thrust" not in g.have
            else "no IMU"
            if "f_body" not in g.have
            else "under 5 s of hover or move"
        )
        kept["rotors.motor_tau"] = f"thrust lag not identifiable ({missing})"
    if drag is not None:
        data["drag"]["linear"][0], data["drag"]["linear"][1] = drag
        fitted["drag.linear"] = f"body-frame force against speed on {n_d} samples"
    else:
        need = (
            "an IMU and an attitude"
            if "f_body" not in g.have or "quat" not in g.have
            else f"horizontal speed above {MIN_SPEED} m/s in hover or move"
        )
        kept["drag.linear"] = f"drag not identifiable (needs {need})"
    if vib is not None:
        data["sensors"]["vibration"] = min(vib, 50.0)
        fitted["sensors.vibration"] = vib_note
    else:
        kept["sensors.vibration"] = f"rotor vibration not identifiable ({vib_note})"
    notes += [f"{k}: fitted from {v}" for k, v in fitted.items()] + [f"{k}: base file's value kept, {v}" for k, v in kept.items()]
    data = _plain(data)
    vehicle_from_mapping(dict(data), "<fitted vehicle>")  # must validate before anyone writes it
    samples = {"hover": n_h, "lag": n_l, "drag": n_d, "vibration": n_v}
    ap = autopilot_hover(log, g, hover, n_h if hover_from == "hover" else 0)
    return FitResult(hover, per_rotor, m, tau, drag, vib, data, base, samples, notes, fitted, kept, ap)


def _annotate(text: str, marks: dict[str, str]) -> str:
    """Append ``# comment`` to the lines of a block-style YAML ``text`` whose dotted key is in ``marks``."""
    out, path = [], []
    for line in text.splitlines():
        stripped = line.lstrip(" ")
        if stripped and not stripped.startswith(("- ", "#")) and ":" in stripped:
            depth = (len(line) - len(stripped)) // 2
            path = path[:depth] + [stripped.split(":", 1)[0]]
            key = ".".join(path)
            if key in marks:
                line = f"{line}  # {marks[key]}"
        out.append(line)
    return "\n".join(out) + "\n"


def write_vehicle(result: FitResult, path: Path | str, source: str = "") -> Path:
    """Write the fitted vehicle file (YAML): the estimates in a header comment, and on each
    fittable value whether it was fitted from the log or is the base file's (and why)."""
    path = Path(path)
    est = result.as_dict()
    head = [f"# Fitted by `tmdc-console logs fit` from {source or 'a log'} on the base {result.base.name}."]
    head.append("# Only the values marked 'fitted' come from the log; those marked 'base' are the base file's.")
    for k in ("hover_thrust_pct", "max_thrust_per_rotor_N", "mass_kg", "motor_tau_s", "drag_linear_xy", "vibration_m_s2"):
        head.append(f"#   {k}: {est[k]}")
    head += [f"#   note: {n}" for n in result.notes if not n.startswith(tuple(result.fitted) + tuple(result.kept))]
    marks = {k: f"fitted: {v}" for k, v in result.fitted.items()}
    marks |= {k: f"base {result.base.name}: {v}" for k, v in result.kept.items()}
    body = _annotate(yaml.safe_dump(result.vehicle, sort_keys=False), marks)
    text = "\n".join(head) + "\n" + body
    tmp = path.with_name(path.name + ".partial")
    tmp.write_text(text, encoding="utf-8")
    tmp.replace(path)
    return path
