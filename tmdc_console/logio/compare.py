"""Fly the log again in the simulator on the user's vehicle file, align the two, and compare.

The simulated flight is a scenario built as data (:func:`scenario_for_log`):
- from the log's set points where it has them (mavros setpoint_raw/local, setpoint_position,
  PX4 trajectory_setpoint): each stretch of constant set point becomes a phase -- position on
  every axis -> ``hover`` for its duration, a z-velocity climb -> ``takeoff`` ending on time,
  the final z-velocity descent -> ``land``, velocity on every axis -> ``velocity``; events at the
  log time they were detected, on a simulation clock that starts at the first set point;
- otherwise from its flown phases: ``takeoff`` to the first hover height, a ``hover`` per hover
  (moves become the next hover's step), ``land`` at the logged descent rate; events relative to
  the phase they happened in (the first hover counted from the take-off's hand-over, 0.2 m below).
Events: a grasp of (thrust ratio - 1) x the vehicle's mass at the centre, a push of mass x the
logged acceleration for its duration. Positions are relative to where the log starts, turned by
its initial heading (the simulation starts at the origin, heading 0).

Alignment (sim time + offset = log time): by matching events (median over pairs of the same
kind) or by cross-correlating z(t) (within +-``MAX_LAG`` s of a first guess, refined to a fraction
of a sample); ``auto`` uses events when both flights have them.

The simulated workspace is sized from the log's extent (a 12 m mission does not "leave" a 4 m
box). A comparison that does not hold -- the simulated flight crashed, or the residuals cover
less than :data:`MIN_COVERAGE` of the log's airborne time -- says so in ``problems`` (the CLI
exits 1), as does a log flown above the scenario model's 3 m hover ceiling or landed faster than
the simulator's 0.5 m/s touchdown limit (the simulated landing is slowed to
:data:`SIM_LAND_VZ`).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..analysis.metrics import Trace
from ..core.gains import GRAVITY
from ..scenarios.model import Scenario, scenario_from_mapping
from ..vehicle import VehicleSpec
from .errors import LogError
from .loader import grid
from .model import FlightLog, Phase
from .normalize import interp
from .rosbag import progress_bar
from .trace import log_metrics, to_trace

MAX_LAG = 10.0  # s
HANDOVER = 0.2  # m: the scenario engine's take-off hand-over below the hover height
SIGNALS = ("x", "y", "z", "vz", "thrust", "roll", "pitch")
MIN_COVERAGE = 0.8  # of the log's airborne time the residuals must cover
Z_CEILING = 3.0  # m: the scenario model's highest hover
SIM_LAND_VZ = -0.4  # m/s: the fastest simulated landing (the simulator's touchdown limit is 0.5 m/s)
WORKSPACE_MARGIN = 2.0  # m around the log's extent


@dataclass
class Frame:
    """Log world -> simulation world: p_sim = Rz(-yaw0) (p_log - origin)."""

    origin: np.ndarray
    yaw0: float

    def to_sim(self, p: np.ndarray) -> np.ndarray:
        c, s = math.cos(-self.yaw0), math.sin(-self.yaw0)
        d = np.asarray(p, dtype=float) - self.origin
        return np.stack([c * d[..., 0] - s * d[..., 1], s * d[..., 0] + c * d[..., 1], d[..., 2]], axis=-1)

    def to_log(self, p: np.ndarray) -> np.ndarray:
        c, s = math.cos(self.yaw0), math.sin(self.yaw0)
        p = np.asarray(p, dtype=float)
        return np.stack([c * p[..., 0] - s * p[..., 1], s * p[..., 0] + c * p[..., 1], p[..., 2]], axis=-1) + self.origin


@dataclass
class CompareResult:
    """offset_s: log time = sim time + offset (by ``method``); offsets: every method that worked.
    residuals: per signal {rmse, mean (log - sim), max_abs, samples}. metrics: runner-style
    metrics of the log and of the simulation. sim_trace: the simulated flight moved into the
    log's frame and clock (overlay-ready)."""

    offset_s: float
    method: str
    offsets: dict[str, float]
    residuals: dict[str, dict[str, float]]
    metrics: dict[str, Any]
    scenario: dict[str, Any]
    sim_trace: Trace
    log_trace: Trace
    sim_events: list[tuple[float, str]]
    notes: list[str] = field(default_factory=list)
    coverage: float = 0.0  # of the log's airborne time, compared
    problems: list[str] = field(default_factory=list)  # why the comparison does not hold (empty: it does)
    clock: str = ""

    @property
    def ok(self) -> bool:
        return not self.problems

    def as_dict(self) -> dict[str, Any]:
        return {
            "ok": self.ok,
            "problems": self.problems,
            "coverage": self.coverage,
            "clock": self.clock,
            "offset_s": self.offset_s,
            "method": self.method,
            "offsets": self.offsets,
            "residuals": self.residuals,
            "metrics": self.metrics,
            "scenario": self.scenario,
            "sim_events": [{"t_log_s": t + self.offset_s, "t_sim_s": t, "kind": k} for t, k in self.sim_events],
            "notes": self.notes,
        }


def _frame(log: FlightLog) -> Frame:
    g = grid(log)
    n0 = max(1, int(0.5 * g.rate))
    ground = next((ph for ph in log.phases if ph.kind == "ground"), None)
    sel = (g.t >= ground.start) & (g.t <= ground.end) if ground is not None and ground.start <= g.t[0] + 1 else slice(0, n0)
    origin = np.nanmedian(g.p[sel], axis=0)
    if ground is None:
        origin[2] = float(np.nanpercentile(g.p[:, 2], 1))
    yaw0 = float(np.nanmedian(g.rpy[sel, 2])) if np.isfinite(g.rpy[sel, 2]).any() else 0.0
    return Frame(origin, yaw0)


def _event_entries(log: FlightLog, vehicle: VehicleSpec, at: Any) -> list[dict[str, Any]]:
    out = []
    grasped = False
    for ev in log.events:
        when = at(ev.t)
        if when is None:
            continue
        if ev.kind == "grasp" and ev.params.get("mass_ratio"):
            mass = max(0.01, (ev.params["mass_ratio"] - 1.0) * vehicle.mass)
            out.append({"at": when, "grasp": {"mass": round(mass, 3), "where": "centre"}})
            grasped = True
        elif ev.kind == "release" and grasped:
            out.append({"at": when, "release": {}})
        elif ev.kind == "push":
            force = [round(vehicle.mass * a, 3) for a in ev.params["accel"]]
            out.append({"at": when, "push": {"force": force, "duration": round(max(ev.params["duration"], 0.02), 3)}})
    return out


def _last_land_start(log: FlightLog) -> float | None:
    lands = [ph for ph in log.phases if ph.kind == "land"]
    return lands[-1].start if lands else None


def _from_setpoints(log: FlightLog, vehicle: VehicleSpec, fr: Frame, notes: list[str]) -> tuple[dict[str, Any], float]:
    sp = log["position_setpoint"]
    p = fr.to_sim(np.where(np.isfinite(sp["p"]), sp["p"], 0.0))
    v = np.asarray(sp["v"], dtype=float)
    c, s = math.cos(-fr.yaw0), math.sin(-fr.yaw0)
    v = np.stack([c * v[:, 0] - s * v[:, 1], s * v[:, 0] + c * v[:, 1], v[:, 2]], axis=1)
    yaw = np.where(np.isfinite(sp["yaw"]), sp["yaw"] - fr.yaw0, 0.0)
    modes = np.asarray(sp["pos_mode"], dtype=bool)
    key = [(tuple(m), tuple(np.round(pp, 2)), tuple(np.round(vv, 2))) for m, pp, vv in zip(modes, p, v, strict=True)]
    bounds = [0] + [i for i in range(1, len(key)) if key[i] != key[i - 1]] + [len(key)]
    segs = [(bounds[j], bounds[j + 1]) for j in range(len(bounds) - 1)]
    t = sp.t
    t0 = float(t[0])
    phases: list[dict[str, Any]] = []
    end_of_log = log.duration
    land_from = _last_land_start(log)
    for j, (a, b) in enumerate(segs):
        t_end = float(t[b]) if b < len(t) else end_of_log
        dur = max(t_end - float(t[a]), 0.05)
        m, pp, vv, yw = modes[a], p[a], v[a], float(yaw[a])
        descent = not m[2] and vv[2] < 0  # z in velocity mode, going down (x, y may be velocity too)
        if descent and (j == len(segs) - 1 or (land_from is not None and t_end > land_from)):
            phases.append({"land": {"vz": _land_vz(float(vv[2]), notes)}})
            break  # the flight ends at touchdown: what the log sets after it is not flown
        if m.all():
            phases.append(
                {"hover": {"x": float(pp[0]), "y": float(pp[1]), "z": _z(float(pp[2]), notes), "yaw": yw, "duration": dur}}
            )
        elif m[0] and m[1] and vv[2] > 0:
            phases.append(
                {
                    "takeoff": {
                        "z": 3.0,
                        "vz": float(min(vv[2], 2.0)),
                        "handover": 0.0,
                        "x": float(pp[0]),
                        "y": float(pp[1]),
                        "yaw": yw,
                        "timeout": dur,
                    }
                }
            )
        else:
            phases.append({"velocity": {"v": [float(x) for x in vv], "duration": dur}})
    events = _event_entries(log, vehicle, lambda te: round(te - t0, 3) if te >= t0 else None)
    return {"name": f"log_{log.path.stem}", "phases": phases, "events": events, "duration": round(end_of_log - t0, 3)}, t0


def _z(z: float, notes: list[str]) -> float:
    """A hover height the scenario model takes (0-3 m), noting a clip."""
    if z > Z_CEILING and not any(n.startswith("hover height") for n in notes):
        notes.append(f"hover height {z:.2f} m is above the scenario model's {Z_CEILING:g} m: flown at {Z_CEILING:g} m")
    return float(np.clip(z, 0.0, Z_CEILING))


def _land_vz(vz: float, notes: list[str]) -> float:
    """A landing rate the simulator survives, noting a change."""
    if vz < SIM_LAND_VZ:
        notes.append(
            f"the log lands at {-vz:.2f} m/s: simulated at {-SIM_LAND_VZ:.2f} m/s (the simulator's touchdown limit is 0.5 m/s)"
        )
    return float(np.clip(vz, SIM_LAND_VZ, -0.05))


def _handover(log: FlightLog, takeoff: Phase, hover_z: float) -> float:
    g = grid(log)
    sel = (g.t >= takeoff.start) & (g.t <= takeoff.end + 2.0) & (g.p[:, 2] >= hover_z - HANDOVER)
    return float(g.t[np.flatnonzero(sel)[0]]) if sel.any() else takeoff.end


def _from_phases(log: FlightLog, vehicle: VehicleSpec, fr: Frame, notes: list[str]) -> tuple[dict[str, Any], float]:
    flown = [ph for ph in log.phases if ph.kind != "ground"]
    if not flown or flown[0].kind != "takeoff":
        raise LogError(log.path, "no take-off found in the log and no set-point topic: cannot build the simulated flight")
    hovers = [ph for ph in flown if ph.kind == "hover"]
    if not hovers:
        raise LogError(log.path, "no hover found in the log: cannot build the simulated flight")
    tgt = [fr.to_sim(np.array(h.target)) for h in hovers]
    phases: list[dict[str, Any]] = [
        {"takeoff": {"z": float(np.clip(_z(tgt[0][2], notes), 0.05, Z_CEILING)), "x": float(tgt[0][0]), "y": float(tgt[0][1])}}
    ]
    starts: list[tuple[float, float]] = []  # (log start, log end) of each sim hover phase
    t_hand = _handover(log, flown[0], hovers[0].target[2])
    for k, h in enumerate(hovers):
        start = t_hand if k == 0 else hovers[k - 1].end  # a move flies as the next hover's step
        end = h.end
        starts.append((start, end))
        x, y, z = (float(c) for c in tgt[k])
        phases.append({"hover": {"x": x, "y": y, "z": _z(z, notes), "duration": max(end - start, 0.1)}})
    land = next((ph for ph in flown if ph.kind == "land"), None)
    if land is not None:
        g = grid(log)
        sel = (g.t >= land.start) & (g.t <= land.end)
        vz = float(np.nanmedian(g.v[sel, 2])) if sel.any() and np.isfinite(g.v[sel, 2]).any() else -0.1
        phases.append({"land": {"vz": _land_vz(vz, notes)}})

    def at(te: float) -> dict[str, Any] | None:
        for k, (a, b) in enumerate(starts):
            if a <= te <= b:
                return {"phase": "hover", "index": k, "after": round(te - a, 3)}
        return None

    events = _event_entries(log, vehicle, at)
    return {"name": f"log_{log.path.stem}", "phases": phases, "events": events}, float(flown[0].start)


def scenario_for_log(
    log: FlightLog, vehicle: VehicleSpec, notes: list[str] | None = None
) -> tuple[Scenario, dict[str, Any], float, Frame]:
    """The scenario that flies the log again (see the module docstring), its mapping, the log time
    a first guess puts the simulation's t = 0 at, and the log-to-simulation frame. ``notes``
    collects what had to be changed to fly it (clipped heights, slowed landings)."""
    notes = [] if notes is None else notes
    fr = _frame(log)
    if log.has("position_setpoint") and np.isfinite(log["position_setpoint"]["p"]).any():
        data, guess = _from_setpoints(log, vehicle, fr, notes)
    else:
        data, guess = _from_phases(log, vehicle, fr, notes)
    data["vehicle"] = vehicle.name
    data["workspace"] = {"kind": "open", "ceiling": 50.0}
    return scenario_from_mapping(data, f"<scenario from {log.path}>"), data, guess, fr


def workspace_bounds(log: FlightLog, fr: Frame) -> tuple[float, float, float]:
    """The simulated workspace's half-extents (m, simulation frame): the log's extent plus a
    margin, never smaller than the simulator's default box."""
    g = grid(log)
    p = fr.to_sim(g.p)
    ok = np.isfinite(p).all(axis=1)
    if not ok.any():
        return (4.0, 4.0, 3.0)
    ext = np.abs(p[ok]).max(axis=0)
    return (max(4.0, ext[0] + WORKSPACE_MARGIN), max(4.0, ext[1] + WORKSPACE_MARGIN), max(3.0, ext[2] + WORKSPACE_MARGIN))


def _xcorr(t_log: np.ndarray, z_log: np.ndarray, t_sim: np.ndarray, z_sim: np.ndarray, guess: float, rate: float) -> float | None:
    """Offset (s) maximising the correlation of z_log(t) and z_sim(t - offset) near ``guess``."""
    lags = np.arange(-MAX_LAG, MAX_LAG + 1e-9, 1.0 / rate) + guess
    score = np.full(len(lags), -np.inf)
    for i, lag in enumerate(lags):
        zs = interp(t_sim + lag, z_sim, t_log)
        ok = np.isfinite(zs) & np.isfinite(z_log)
        if ok.sum() < rate * 2:
            continue
        a, b = z_log[ok] - z_log[ok].mean(), zs[ok] - zs[ok].mean()
        den = math.sqrt(float(a @ a) * float(b @ b))
        score[i] = float(a @ b) / den * ok.mean() if den > 0 else -np.inf  # favour large overlaps
    i = int(np.argmax(score))
    if not np.isfinite(score[i]):
        return None
    if 0 < i < len(lags) - 1 and np.isfinite(score[i - 1]) and np.isfinite(score[i + 1]):
        den = score[i - 1] - 2 * score[i] + score[i + 1]
        if den < 0:
            return float(lags[i] + 0.5 * (score[i - 1] - score[i + 1]) / den / rate)
    return float(lags[i])


def compare_log(
    log: FlightLog,
    vehicle: VehicleSpec,
    controller: str = "tmdc",
    seed: int = 0,
    gains: Any = None,
    align: str = "auto",
    progress: bool = False,
) -> CompareResult:
    """Fly the log again in simulation, align and compare (see the module docstring)."""
    from ..loop.runner import SimRun  # noqa: PLC0415 - pulls in PyBullet: only when this runs

    if align not in ("auto", "event", "xcorr"):
        raise ValueError(f"align must be auto, event or xcorr, got {align!r}")
    if not any(ph.kind != "ground" for ph in log.phases):
        raise LogError(log.path, "no flight in the log (only ground phases): nothing to compare")
    notes: list[str] = []
    problems: list[str] = []
    sc, data, guess, fr = scenario_for_log(log, vehicle, notes)
    run = SimRun(sc, vehicle, preset=controller, gains=gains, seed=seed)
    bounds = workspace_bounds(log, fr)
    # the plant's box is built from the scenario's workspace kind; size it from the log instead
    run.plant.workspace = dataclasses.replace(run.plant.workspace, bounds=bounds)
    try:
        result = run.run(_progress(run, progress) if progress else None, max_time=log.duration + 120.0)
    finally:
        run.close()
    tr = result.trace
    fired = [(float(t), ev.kind) for t, ev in result.plan.fired]
    notes.append(
        f"simulated workspace +-{bounds[0]:.1f} x +-{bounds[1]:.1f} m, up to {bounds[2]:.1f} m (the log's extent + {WORKSPACE_MARGIN:g} m)"
    )
    if result.metrics.crash:
        problems.append(f"the simulated flight crashed at {result.metrics.crash['t']:.2f} s: {result.metrics.crash['reason']}")
    g = grid(log)
    p_sim_log = fr.to_log(tr.p)
    offsets: dict[str, float] = {}
    pairs = []
    for kind in ("grasp", "release", "push"):
        ls = [e.t for e in log.events if e.kind == kind]
        ss = [t for t, k in fired if k == kind]
        pairs += [(a - b) for a, b in zip(ls, ss, strict=False)]
    if pairs:
        offsets["event"] = float(np.median(pairs))
    xc = _xcorr(g.t, g.p[:, 2], tr.t, p_sim_log[:, 2], offsets.get("event", guess), g.rate)
    if xc is not None:
        offsets["xcorr"] = xc
    method = align if align != "auto" else ("event" if "event" in offsets else "xcorr")
    if method not in offsets:
        raise LogError(
            log.path,
            f"cannot align by {method}: " + ("no event in both flights" if method == "event" else "z(t) does not overlap"),
        )
    off = offsets[method]
    sim_rpy = tr.rpy.copy()
    sim_rpy[:, 2] += fr.yaw0
    v_sim = fr.to_log(tr.v) - fr.origin
    sim_log_trace = Trace(
        t=tr.t + off,
        p=p_sim_log,
        v=v_sim,
        rpy=sim_rpy,
        p_sp=fr.to_log(tr.p_sp),
        yaw_sp=tr.yaw_sp + fr.yaw0,
        pos_mode=tr.pos_mode,
        thrust=tr.thrust,
        gamma=tr.gamma,
        d_gamma=tr.d_gamma,
        e_a=tr.e_a,
        p_est=fr.to_log(tr.p_est),
        phase=tr.phase,
        flying=tr.flying,
    )

    log_trace = to_trace(log, g=g)
    residuals = _residuals(g, log_trace, sim_log_trace)
    flying = log_trace.flying
    scored = max((r["samples"] for r in residuals.values()), default=0)
    coverage = scored / max(int(flying.sum()), 1)
    if coverage < MIN_COVERAGE:
        problems.append(
            f"only {scored / g.rate:.1f} s of the log's {flying.sum() / g.rate:.1f} s airborne are compared ({100 * coverage:.0f} %)"
        )
    metrics = {"log": log_metrics(log).as_dict(), "sim": result.metrics.as_dict()}
    return CompareResult(
        off, method, offsets, residuals, metrics, data, sim_log_trace, log_trace, fired, notes, coverage, problems, log.clock
    )


def _residuals(g: Any, lt: Trace, st: Trace) -> dict[str, dict[str, float]]:
    sim = {
        "x": st.p[:, 0],
        "y": st.p[:, 1],
        "z": st.p[:, 2],
        "vz": st.v[:, 2],
        "thrust": st.thrust,
        "roll": st.rpy[:, 0],
        "pitch": st.rpy[:, 1],
    }
    real = {
        "x": lt.p[:, 0],
        "y": lt.p[:, 1],
        "z": lt.p[:, 2],
        "vz": lt.v[:, 2],
        "thrust": lt.thrust,
        "roll": lt.rpy[:, 0],
        "pitch": lt.rpy[:, 1],
    }
    flying = lt.flying
    out: dict[str, dict[str, float]] = {}
    for name in SIGNALS:
        s = interp(st.t, sim[name], lt.t, max_gap=0.2)
        d = real[name] - s
        ok = np.isfinite(d) & flying
        if not ok.any():
            continue
        out[name] = {
            "rmse": float(np.sqrt(np.mean(d[ok] ** 2))),
            "mean": float(np.mean(d[ok])),
            "max_abs": float(np.max(np.abs(d[ok]))),
            "samples": int(ok.sum()),
        }
    return out


def _progress(run: Any, on: bool) -> Any:

    bar = progress_bar(round(run.expected_duration(), 1), "simulating", "sim s")
    if bar is None:  # not a terminal: no bar lines in a log file
        return None

    def report(t: float, total: float) -> None:
        step = round(t, 1) - bar.n
        if bar.n + step > bar.total:
            bar.total = round(t, 1)
        if step > 0:
            bar.update(step)
        if t >= total:
            bar.close()

    return report


def hover_thrust_of(vehicle: VehicleSpec) -> float:
    """Hover thrust (%) of a vehicle file."""
    return 100.0 * vehicle.mass * GRAVITY / vehicle.max_total_thrust
