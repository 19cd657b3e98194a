"""Replay: feed the logged state into a chosen controller and compare what it would have
commanded with what the log says was commanded.

The estimate at each controller call (the fastest declared loop rate) is the log on a grid at
that rate: p, v from the log, a = R f - g from the IMU (world, gravity removed), attitude and
body rates, ``on_ground`` in the detected ground phases. Set points come from the log's
set-point topic wherever it holds a position or a velocity (PX4: NaN position = velocity
control on that axis), else from the phases as the scenario engine would fly them (take-off:
climb at 0.2 m/s until 0.2 m below the next hover, then hold it; hover: hold it; move: hold the
next hover's position; landing: descend at 0.1 m/s). Only airborne samples are compared, and of
those only where the set point is the log's or the phase is a hover: elsewhere the phases'
set point is a guess (a step at the start of a move, a climb rate), not what was flown.

Why a plain open-loop replay says little on a flight another autopilot flew (thrust correlation
-0.49 on a PX4 SITL log): TMAF's thrust accumulator adds alpha x (a* - a) at every tick, a few
hundred times a second, and open loop nothing brings a back to a*: started at the lift-off
spool-up (14 %) and fed a steady offset between the log's set point and its position (PX4 held
its hover 5 cm above its own set point), it ramped to 0 % within seconds. So the thrust loop is
closed around the log: the controller sees the log's acceleration plus what its own command
would have added, g x (F(replayed) - F(logged)) / hover thrust, F the world force of a thrust
along a commanded attitude (%) and the hover thrust the log's own (the median logged thrust in
its hovers); without a logged attitude command the measured attitude stands in. It starts from
the logged thrust and attitude command (``Controller.take_over``) at every lift-off. The outer
loops see the log's state unchanged (open loop: their integrators still add up what they see); a
steady difference left (a controller that would have corrected an offset the autopilot left)
shows as a mean difference, not a ramp.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..core import GRAVITY, AxisMode, Estimate, Setpoint, make_controller
from ..core.attitude import force_from_attitude
from .errors import LogError
from .frames import quat_to_rpy
from .model import FlightLog
from .normalize import hold, make_grid
from .phases import phase_indices

TAKEOFF_VZ, LAND_VZ, HANDOVER = 0.2, -0.1, 0.2  # m/s, m/s, m
MIN_SAMPLES = 50  # airborne samples needed to compare anything


@dataclass
class ReplayResult:
    """t (s, log clock); logged and replayed command (thrust %, roll, pitch rad); per-signal
    differences {rmse, mean (replayed - logged), corr (NaN where the logged command hardly varies:
    sd < 0.5 % or 0.2 deg)} over the compared samples; hover_thrust:
    the log's (%) the thrust loop was closed with (None: open loop)."""

    t: np.ndarray
    logged: dict[str, np.ndarray]
    replayed: dict[str, np.ndarray]
    stats: dict[str, dict[str, float]]
    controller: str
    notes: list[str] = field(default_factory=list)
    hover_thrust: float | None = None
    #: thrust estimates (%) on ``t``: ``replayed`` -- the replayed law's (TMAF's Gamma, or
    #: PX4-HTE's 100 h: the diagnostics' gamma), ``logged`` -- the autopilot's own hover thrust
    #: estimate (PX4 hover_thrust_estimate x 100, NaN where it is not valid), when the log has one
    estimates: dict[str, np.ndarray] = field(default_factory=dict)
    #: replayed - logged estimate over the compared samples where both are finite (rmse, mean, samples)
    estimate_stats: dict[str, float] = field(default_factory=dict)

    def as_dict(self) -> dict[str, Any]:
        return {
            "controller": self.controller,
            "hover_thrust_pct": self.hover_thrust,
            "stats": self.stats,
            "estimate_stats": self.estimate_stats,
            "notes": self.notes,
            "samples": int(len(self.t)),
        }


def _phase_setpoint(log: FlightLog, t: float, p: np.ndarray, yaw: float) -> Setpoint:
    """The set point the scenario engine would give in the phase at ``t``: a take-off climbs until
    0.2 m below the next hover, then holds it; a move already holds the next hover's position."""
    phases = log.phases
    for i, ph in enumerate(phases):
        if ph.start - 1e-9 <= t <= ph.end + 1e-9:
            nxt = next((q for q in phases[i:] if q.kind == "hover"), None)
            if ph.kind == "hover":
                return Setpoint.hover(*ph.target, yaw)
            if ph.kind in ("move", "takeoff") and nxt is not None:
                if ph.kind == "move" or p[2] >= nxt.target[2] - HANDOVER:
                    return Setpoint.hover(*nxt.target, yaw)
            if ph.kind == "takeoff":
                return Setpoint.vertical_velocity(TAKEOFF_VZ, ph.target[0], ph.target[1], yaw)
            break
    return Setpoint.vertical_velocity(LAND_VZ, float(p[0]), float(p[1]), yaw)


def _hover_thrust(log: FlightLog, g: Any) -> float | None:
    """The log's hover thrust (%): the median logged thrust in its hovers, else while airborne."""

    for kinds in (("hover",), ("hover", "move", "takeoff", "land")):
        sel = np.zeros(len(g.t), bool)
        for i0, i1, ph in phase_indices(g, log.phases):
            if ph.kind in kinds:
                sel[i0:i1] = True
        sel &= np.isfinite(g.thrust)
        if sel.sum() > g.rate:
            h = float(np.median(g.thrust[sel]))
            return h if h > 1.0 else None
    return None


def replay_log(log: FlightLog, controller: str = "tmdc", gains: Any = None) -> ReplayResult:
    """Replay the log through ``controller`` (a preset) with ``gains`` (Gains or dotted mapping),
    its thrust loop closed around the log (see the module docstring).

    Raises :class:`LogError` when there is nothing to compare: no commanded thrust or attitude,
    or no airborne stretch."""

    ctrl = make_controller(controller, gains)
    r = ctrl.gains.rates
    rate = max(r.pos_hz, r.vel_hz, r.thrust_hz, r.yaw_hz)
    g = make_grid(log.series, rate)
    notes: list[str] = []
    logged = {"thrust": g.thrust}
    att = log.series.get("attitude_setpoint")
    if att is not None and "quat" in att and np.isfinite(att["quat"]).any():
        ok = np.isfinite(att["quat"]).all(axis=1)
        rp = hold(att.t[ok], quat_to_rpy(att["quat"][ok]), g.t, stale=1.0)
        logged["roll"], logged["pitch"] = rp[:, 0], rp[:, 1]
    if not any(np.isfinite(x).any() for x in logged.values()):
        raise LogError(
            log.path,
            "the log has no commanded thrust or attitude (mavros setpoint_raw/attitude, PX4 vehicle_attitude_setpoint,"
            " actuator_controls_0, motor outputs) to compare a replay with",
        )
    ground = np.ones(len(g.t), bool)
    for i0, i1, ph in phase_indices(g, log.phases):
        if ph.kind != "ground":
            ground[i0:i1] = False
    if (~ground).sum() < MIN_SAMPLES:
        kinds = ", ".join(f"{p.kind}[{p.index}]" for p in log.phases) or "none"
        raise LogError(log.path, f"no airborne stretch to replay (phases: {kinds})")
    if g.thrust_source:
        notes.append(f"logged thrust: {g.thrust_source}")
    if "f_body" not in g.have:
        notes.append("no IMU: acceleration differentiated from velocity")
    use_sp = "setpoint" in g.have
    a = np.nan_to_num(g.a)
    rpy = np.nan_to_num(g.rpy)
    omega = np.nan_to_num(g.gyro)
    v = np.nan_to_num(g.v)
    l_th = logged["thrust"]
    l_roll, l_pitch = logged.get("roll", rpy[:, 0]), logged.get("pitch", rpy[:, 1])
    out = np.full((len(g.t), 4), np.nan)
    gamma = np.full(len(g.t), np.nan)  # the replayed law's thrust estimate (%)
    logged_sp = 0
    known_sp = np.zeros(len(g.t), bool)  # the set point is the log's, or a hover's held position
    for i0, i1, ph in phase_indices(g, log.phases):
        if ph.kind == "hover":
            known_sp[i0:i1] = True
    hover_thrust = _hover_thrust(log, g)
    if hover_thrust is not None:
        notes.append(
            f"command loop closed around the log: its acceleration + g x (replayed - logged force) / {hover_thrust:.1f} % (its hover thrust)"
        )
    else:
        notes.append("thrust open loop: no logged thrust in flight to close it with (an accumulating law drifts)")
    last = None
    was_ground = True
    for i, t in enumerate(g.t):
        if not np.isfinite(g.p[i]).all():
            continue
        yaw = float(rpy[i, 2])
        acc = a[i]
        if hover_thrust is not None and last is not None and np.isfinite(l_th[i]) and not ground[i]:
            l_r = float(l_roll[i]) if np.isfinite(l_roll[i]) else float(rpy[i, 0])
            l_p = float(l_pitch[i]) if np.isfinite(l_pitch[i]) else float(rpy[i, 1])
            extra = force_from_attitude(*last, yaw) - force_from_attitude(float(l_th[i]), l_r, l_p, yaw)
            acc = acc + GRAVITY * extra / hover_thrust
        est = Estimate(float(t), g.p[i], v[i], acc, float(rpy[i, 0]), float(rpy[i, 1]), yaw, omega[i], bool(ground[i]))
        if ground[i]:
            sp = Setpoint.vertical_velocity(LAND_VZ, float(g.p[i, 0]), float(g.p[i, 1]), yaw)
        elif use_sp and (np.isfinite(g.p_sp[i]).any() or np.isfinite(g.v_sp[i]).any()):
            modes = tuple(AxisMode.POSITION if m else AxisMode.VELOCITY for m in g.pos_mode[i])
            p_sp = np.where(np.isfinite(g.p_sp[i]), g.p_sp[i], g.p[i])
            yaw_sp = float(g.yaw_sp[i]) if np.isfinite(g.yaw_sp[i]) else yaw
            sp = Setpoint(p=p_sp, v=np.nan_to_num(g.v_sp[i]), yaw=yaw_sp, modes=modes)
            logged_sp += 1
            known_sp[i] = True
        else:
            sp = _phase_setpoint(log, float(t), g.p[i], yaw)
        if was_ground and not ground[i] and np.isfinite(l_th[i]):  # lift-off: start from the logged command
            roll0 = float(l_roll[i]) if np.isfinite(l_roll[i]) else float(rpy[i, 0])
            pitch0 = float(l_pitch[i]) if np.isfinite(l_pitch[i]) else float(rpy[i, 1])
            ctrl.take_over(float(l_th[i]), roll0, pitch0, yaw)
            last = (float(l_th[i]), roll0, pitch0)
        was_ground = bool(ground[i]) or (was_ground and not np.isfinite(l_th[i]))
        cmd = ctrl.update(est, sp)
        out[i] = (cmd.thrust, cmd.roll, cmd.pitch, cmd.yaw_rate)
        gamma[i] = cmd.diag.gamma
        last = (cmd.thrust, cmd.roll, cmd.pitch)
    airborne = ~ground
    n_air = int(airborne.sum())
    notes.append(
        f"set point: the log's on {100 * logged_sp / max(n_air, 1):.0f} % of the airborne samples, the phases' elsewhere"
        if use_sp
        else "set point: from the phases (the log has no set-point topic)"
    )
    compared = airborne & known_sp
    if compared.sum() < MIN_SAMPLES:
        raise LogError(
            log.path,
            f"nothing to compare: of {n_air / g.rate:.1f} s airborne, {compared.sum() / g.rate:.1f} s have a known set point"
            " (the log's own, or a hover's held position)",
        )
    if compared.sum() < n_air:
        notes.append(
            f"compared on {compared.sum() / g.rate:.1f} of {n_air / g.rate:.1f} s airborne: where the set point is the log's or a hover's"
        )
    replayed = {"thrust": out[:, 0], "roll": out[:, 1], "pitch": out[:, 2], "yaw_rate": out[:, 3]}
    stats = {}
    for name, lv in logged.items():
        rv = replayed[name]
        ok = np.isfinite(lv) & np.isfinite(rv) & compared
        if ok.sum() < 3:
            continue
        d = rv[ok] - lv[ok]
        # a logged command that hardly moves has no shape to correlate with (NaN, said in the notes)
        floor = 0.5 if name == "thrust" else np.radians(0.2)
        corr = float(np.corrcoef(rv[ok], lv[ok])[0, 1]) if np.std(rv[ok]) > 0 and np.std(lv[ok]) > floor else float("nan")
        if not np.isfinite(corr):
            notes.append(f"{name}: the logged command hardly varies where compared (sd {np.std(lv[ok]):.3g}): no correlation")
        stats[name] = {"rmse": float(np.sqrt(np.mean(d**2))), "mean": float(d.mean()), "corr": corr, "samples": int(ok.sum())}
    estimates, estimate_stats = _estimates(log, g.t, np.where(airborne, gamma, np.nan), compared, notes)
    return ReplayResult(g.t, logged, replayed, stats, controller, notes, hover_thrust, estimates, estimate_stats)


def _estimates(
    log: FlightLog, t: np.ndarray, gamma: np.ndarray, compared: np.ndarray, notes: list[str]
) -> tuple[dict[str, np.ndarray], dict[str, float]]:
    """The replayed law's estimate beside the autopilot's hover thrust estimate, where the log
    has one (PX4: hover_thrust_estimate, held where valid; a stopped topic goes stale after 1 s)."""
    estimates = {"replayed": gamma}
    if not log.has("hover_estimate"):
        return estimates, {}
    hs = log["hover_estimate"]
    th = np.asarray(hs["thrust"], dtype=float)
    ok = np.isfinite(th)
    if "valid" in hs.data:
        ok &= np.asarray(hs["valid"], dtype=float) > 0.5
    if not ok.any():
        notes.append(f"hover thrust estimate: {hs.topic} is never valid")
        return estimates, {}
    # an invalid sample ends the hold, so the estimate shows only where the autopilot used it
    held = hold(hs.t, np.where(ok, th, np.nan), t, stale=1.0)
    estimates["logged"] = held
    both = compared & np.isfinite(held) & np.isfinite(gamma)
    if both.sum() < 3:
        return estimates, {}
    d = gamma[both] - held[both]
    notes.append(f"hover thrust estimate: the log's {hs.topic}, valid on {100 * ok.mean():.0f} % of its samples")
    return estimates, {"rmse": float(np.sqrt(np.mean(d**2))), "mean": float(d.mean()), "samples": int(both.sum())}
