"""Open-loop replay: feed the logged state into a chosen controller and compare what it would have
commanded with what the log says was commanded.

The estimate at each controller call (the fastest declared loop rate) is the log on a grid at
that rate: p, v from the log, a = R f - g from the IMU (world, gravity removed), attitude and
body rates, ``on_ground`` in the detected ground phases. Set points come from the log's
set-point topic, else from the phases as the scenario engine would fly them (take-off: climb at
0.2 m/s until 0.2 m below the next hover, then hold it; hover: hold it; move: hold the next
hover's position; landing and ground: descend at 0.1 m/s). Open loop, the controller's integrators see the
real vehicle's response, not their own: differences accumulate and are part of the answer.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..core import AxisMode, Estimate, Setpoint, make_controller
from .errors import LogError
from .model import FlightLog
from .normalize import make_grid

TAKEOFF_VZ, LAND_VZ, HANDOVER = 0.2, -0.1, 0.2  # m/s, m/s, m


@dataclass
class ReplayResult:
    """t (s, log clock); logged and replayed command (thrust %, roll, pitch rad); per-signal
    differences {rmse, mean (replayed - logged), corr} over the airborne samples."""

    t: np.ndarray
    logged: dict[str, np.ndarray]
    replayed: dict[str, np.ndarray]
    stats: dict[str, dict[str, float]]
    controller: str
    notes: list[str] = field(default_factory=list)

    def as_dict(self) -> dict[str, Any]:
        return {"controller": self.controller, "stats": self.stats, "notes": self.notes, "samples": int(len(self.t))}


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


def replay_log(log: FlightLog, controller: str = "tmdc", gains: Any = None) -> ReplayResult:
    """Replay the log through ``controller`` (a preset) with ``gains`` (Gains or dotted mapping)."""
    ctrl = make_controller(controller, gains)
    r = ctrl.gains.rates
    rate = max(r.pos_hz, r.vel_hz, r.thrust_hz, r.yaw_hz)
    g = make_grid(log.series, rate)
    notes: list[str] = []
    lift = next((ph.start for ph in log.phases if ph.kind == "takeoff"), None)
    if lift is not None and "thrust" in g.have and controller in ("tmdc", "tmaf-gt"):
        # open loop the accumulator never learns the thrust level: start it where the log was
        th0 = float(np.nanmedian(g.thrust[(g.t >= lift - 0.05) & (g.t <= lift + 0.05)]))
        if np.isfinite(th0):
            ctrl.set_gains(ctrl.gains.with_updates({"tmaf.gamma0": th0}))
            notes.append(f"TMAF accumulator started at the logged lift-off thrust, {th0:.1f} %")
    if "f_body" not in g.have:
        notes.append("no IMU: acceleration differentiated from velocity")
    ground = np.zeros(len(g.t), bool)
    for ph in log.phases:
        if ph.kind == "ground":
            ground |= (g.t >= ph.start) & (g.t <= ph.end)
    use_sp = "setpoint" in g.have
    a = np.nan_to_num(g.a)
    rpy = np.nan_to_num(g.rpy)
    omega = np.nan_to_num(g.gyro)
    v = np.nan_to_num(g.v)
    out = np.full((len(g.t), 4), np.nan)
    for i, t in enumerate(g.t):
        if not np.isfinite(g.p[i]).all():
            continue
        yaw = float(rpy[i, 2])
        est = Estimate(float(t), g.p[i], v[i], a[i], float(rpy[i, 0]), float(rpy[i, 1]), yaw, omega[i], bool(ground[i]))
        if lift is not None and t < lift:  # on the ground before lift-off: idle
            sp = Setpoint.vertical_velocity(LAND_VZ, float(g.p[i, 0]), float(g.p[i, 1]), yaw)
        elif use_sp and np.isfinite(g.p_sp[i]).any():
            modes = tuple(AxisMode.POSITION if m else AxisMode.VELOCITY for m in g.pos_mode[i])
            p_sp = np.where(np.isfinite(g.p_sp[i]), g.p_sp[i], g.p[i])
            yaw_sp = float(g.yaw_sp[i]) if np.isfinite(g.yaw_sp[i]) else yaw
            sp = Setpoint(p=p_sp, v=np.nan_to_num(g.v_sp[i]), yaw=yaw_sp, modes=modes)
        else:
            sp = _phase_setpoint(log, float(t), g.p[i], yaw)
        cmd = ctrl.update(est, sp)
        out[i] = (cmd.thrust, cmd.roll, cmd.pitch, cmd.yaw_rate)
    logged = {"thrust": g.thrust}
    att = log.series.get("attitude_setpoint")
    if att is not None and "quat" in att and np.isfinite(att["quat"]).any():
        from .frames import quat_to_rpy
        from .normalize import hold

        ok = np.isfinite(att["quat"]).all(axis=1)
        rp = hold(att.t[ok], quat_to_rpy(att["quat"][ok]), g.t)
        logged["roll"], logged["pitch"] = rp[:, 0], rp[:, 1]
    replayed = {"thrust": out[:, 0], "roll": out[:, 1], "pitch": out[:, 2], "yaw_rate": out[:, 3]}
    if not any(np.isfinite(x).any() for x in logged.values()):
        raise LogError(
            log.path, "the log has no commanded thrust or attitude (e.g. mavros setpoint_raw/attitude) to compare a replay with"
        )
    airborne = ~ground
    stats = {}
    for name, lv in logged.items():
        rv = replayed[name]
        ok = np.isfinite(lv) & np.isfinite(rv) & airborne
        if ok.sum() < 3:
            continue
        d = rv[ok] - lv[ok]
        corr = float(np.corrcoef(rv[ok], lv[ok])[0, 1]) if np.std(rv[ok]) > 0 and np.std(lv[ok]) > 0 else float("nan")
        stats[name] = {"rmse": float(np.sqrt(np.mean(d**2))), "mean": float(d.mean()), "corr": corr, "samples": int(ok.sum())}
    return ReplayResult(g.t, logged, replayed, stats, controller, notes)
