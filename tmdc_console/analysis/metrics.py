"""Run metrics, computed on ground truth (never on the estimate the controller saw).

- RMSE per axis per phase. Hover windows start 2 s after the vehicle first reached the set
  point (within 2 cm in z); take-off and landing report x/y (z is in velocity mode there).
- After each event: the peak offset from the set point (z and horizontal) and the recovery time
  -- back within 2 cm in z (and 2 cm horizontally) and staying there for 1 s.
- Max tilt, time at thrust saturation, step-response rise time / overshoot / settling.
- A crash stops the run; its time and reason are reported.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, NamedTuple

import numpy as np

HOVER_SETTLE = 2.0  # s after reaching the set point before a hover window counts
RECOVERY_BAND = 0.02  # m
RECOVERY_HOLD = 1.0  # s the error must stay inside the band to count as recovered
SAT_MARGIN = 0.5  # % from a thrust limit that counts as saturated


@dataclass
class Trace:
    """The run sampled at every controller call. Arrays of shape (N,) or (N, 3); SI units.

    p, v: truth (m, m/s, world). rpy: truth (rad). p_sp, v_sp_given: set point. modes: per-axis
    'p'/'v' codes. thrust: command (%). gamma, d_gamma: TMAF internals (%). phase: index into
    the plan's phase records, per sample.
    """

    t: np.ndarray
    p: np.ndarray
    v: np.ndarray
    rpy: np.ndarray
    p_sp: np.ndarray
    yaw_sp: np.ndarray
    pos_mode: np.ndarray  # (N, 3) bool
    thrust: np.ndarray
    gamma: np.ndarray
    d_gamma: np.ndarray
    e_a: np.ndarray
    p_est: np.ndarray
    phase: np.ndarray
    flying: np.ndarray

    @classmethod
    def concat(cls, parts: list[Trace]) -> Trace:
        """One trace of several consecutive ones (in order)."""
        if len(parts) == 1:
            return parts[0]
        return cls(*(np.concatenate([getattr(p, f) for p in parts]) for f in cls.__dataclass_fields__))

    def since(self, t0: float) -> Trace:
        """The samples at or after ``t0`` (s)."""
        keep = self.t >= t0
        return type(self)(*(getattr(self, f)[keep] for f in self.__dataclass_fields__))

    @classmethod
    def from_rows(cls, rows: list[TraceRow]) -> Trace:
        """A trace from per-call rows (what the run loops collect)."""
        if not rows:
            return cls(**{f: np.zeros((0, 3) if f in _VECTORS else 0, _DTYPES.get(f, float)) for f in TraceRow._fields})
        return cls(**{f: np.array(col, _DTYPES.get(f)) for f, col in zip(TraceRow._fields, zip(*rows, strict=True), strict=True)})


class TraceRow(NamedTuple):
    """One controller call of a run, as :class:`Trace` holds it (the same fields, one sample;
    ``pos_mode`` a tuple of three bools). A NamedTuple is a tuple at run time: the run loops pay
    nothing for the names."""

    t: float
    p: Any
    v: Any
    rpy: Any
    p_sp: Any
    yaw_sp: float
    pos_mode: tuple[bool, bool, bool]
    thrust: float
    gamma: float
    d_gamma: float
    e_a: float
    p_est: Any
    phase: int
    flying: bool


_VECTORS = {"p", "v", "rpy", "p_sp", "pos_mode", "p_est"}
_DTYPES: dict[str, Any] = {"pos_mode": bool, "phase": int, "flying": bool}


@dataclass
class Metrics:
    phases: list[dict[str, Any]] = field(default_factory=list)
    events: list[dict[str, Any]] = field(default_factory=list)
    steps: list[dict[str, Any]] = field(default_factory=list)
    max_tilt_deg: float = 0.0
    thrust_saturated_s: float = 0.0
    crash: dict[str, Any] | None = None
    duration: float = 0.0

    def as_dict(self) -> dict[str, Any]:
        return {
            "duration_s": self.duration,
            "crash": self.crash,
            "max_tilt_deg": self.max_tilt_deg,
            "thrust_saturated_s": self.thrust_saturated_s,
            "phases": self.phases,
            "events": self.events,
            "steps": self.steps,
        }

    def phase(self, kind: str, index: int = 0) -> dict[str, Any]:
        """The metrics of one phase (KeyError if the run has none)."""
        for ph in self.phases:
            if ph["phase"] == kind and ph["index"] == index:
                return ph
        raise KeyError(f"no {kind}[{index}] phase in this run")

    def event(self, kind: str, index: int = 0) -> dict[str, Any]:
        hits = [e for e in self.events if e["kind"] == kind]
        if index >= len(hits):
            raise KeyError(f"no {kind}[{index}] event in this run")
        return hits[index]


def _rmse(x: np.ndarray) -> float:
    return float(np.sqrt(np.mean(x**2))) if x.size else float("nan")


def _finite(x: float) -> float | None:
    return None if x is None or not math.isfinite(x) else float(x)


def recovery_time(
    t: np.ndarray, err: np.ndarray, t0: float, band: float = RECOVERY_BAND, hold: float = RECOVERY_HOLD
) -> float | None:
    """Seconds after t0 until |err| is back inside ``band`` and stays there for ``hold`` s
    (the first such moment); None if that never happens in the samples given."""
    idx = np.flatnonzero(t >= t0)
    if idx.size == 0:
        return None
    tt, inside = t[idx], np.abs(err[idx]) <= band
    # walk the runs of consecutive samples inside the band; the first long enough counts
    k, n = 0, len(tt)
    while k < n:
        if not inside[k]:
            k += 1
            continue
        j = k
        while j + 1 < n and inside[j + 1]:
            j += 1
        if tt[j] - tt[k] >= hold:
            return float(tt[k] - t0)
        k = j + 1
    return None


def event_response(t: np.ndarray, err: np.ndarray, t0: float) -> dict[str, Any]:
    """The response to an event at ``t0`` over the samples given (the caller picks the window:
    in flight, every axis in position mode): peak offset from the set point in z (m; and its
    sign) and horizontally, and the recovery times (s after t0) back within 2 cm for 1 s.
    ``err`` is (N, 3), truth minus set point, world frame."""
    ez, exy = err[:, 2], np.hypot(err[:, 0], err[:, 1])
    rz = recovery_time(t, ez, t0)
    rxy = recovery_time(t, exy, t0)
    return {
        "peak_z": float(np.abs(ez).max()),
        "peak_z_signed": float(ez[np.argmax(np.abs(ez))]),
        "peak_xy": float(exy.max()),
        "recovery_z_s": rz,
        "recovery_xy_s": rxy,
        "recovered": rz is not None and rxy is not None,
    }


def step_response(t: np.ndarray, y: np.ndarray, t0: float, y0: float, y1: float, band: float = 0.02) -> dict[str, float | None]:
    """Rise time 10-90 % (s), overshoot (% of the step) and settling time into +-``band`` of
    the target (or 5 % of the step if larger) for a step from y0 to y1 at t0."""
    m = t >= t0
    tt, yy = t[m], y[m]
    span = y1 - y0
    if abs(span) < 1e-9 or tt.size < 3:
        return {"rise_s": None, "overshoot_pct": None, "settling_s": None}
    frac = (yy - y0) / span
    i10 = np.flatnonzero(frac >= 0.1)
    i90 = np.flatnonzero(frac >= 0.9)
    rise = float(tt[i90[0]] - tt[i10[0]]) if i10.size and i90.size else None
    overshoot = float(max(0.0, frac.max() - 1.0) * 100.0)
    tol = max(band, 0.05 * abs(span))
    settle = recovery_time(tt, yy - y1, t0, band=tol, hold=min(RECOVERY_HOLD, (tt[-1] - t0) / 4))
    return {"rise_s": rise, "overshoot_pct": overshoot, "settling_s": settle}


def compute_metrics(
    tr: Trace, phases: list, events: list[tuple[float, Any]], crash: Any | None, thrust_limits: tuple[float, float]
) -> Metrics:
    """All metrics of one run. ``phases``: the plan's PhaseRecords; ``events``: (t, Event)."""
    m = Metrics(duration=float(tr.t[-1] - tr.t[0]) if tr.t.size else 0.0)
    err = tr.p - tr.p_sp
    tilt = np.degrees(np.arccos(np.clip(np.cos(tr.rpy[:, 0]) * np.cos(tr.rpy[:, 1]), -1, 1)))
    m.max_tilt_deg = float(tilt.max()) if tilt.size else 0.0
    if tr.t.size > 1:
        dt = np.diff(tr.t, append=tr.t[-1])
        lo, hi = thrust_limits
        sat = ((tr.thrust >= hi - SAT_MARGIN) | (tr.thrust <= lo + SAT_MARGIN)) & tr.flying
        m.thrust_saturated_s = float(np.sum(dt[sat]))
    for i, rec in enumerate(phases):
        sel = tr.phase == i
        start = rec.start
        if rec.kind == "hover":
            if rec.reached is None:
                sel &= False
            else:
                start = rec.reached + HOVER_SETTLE
                sel &= tr.t >= start
        entry: dict[str, Any] = {
            "phase": rec.kind,
            "index": rec.index,
            "start_s": rec.start,
            "end_s": rec.end,
            "window_start_s": start,
        }
        axes = "xyz" if rec.kind in ("hover", "step", "circle") else "xy"
        for k, ax in enumerate("xyz"):
            entry[f"rmse_{ax}"] = _finite(_rmse(err[sel, k])) if ax in axes and sel.any() else None
        entry["samples"] = int(sel.sum())
        m.phases.append(entry)
        if rec.kind == "step" and i > 0:
            prev = tr.p_sp[np.flatnonzero(tr.phase == i)[0] - 1] if (tr.phase == i).any() else None
            if prev is not None:
                k = int(np.argmax(np.abs(np.array(rec.target) - prev)))
                seg = tr.phase == i
                resp = step_response(tr.t[seg], tr.p[seg, k], rec.start, float(prev[k]), float(rec.target[k]))
                m.steps.append({"axis": "xyz"[k], "from": float(prev[k]), "to": float(rec.target[k]), **resp})
    event_times = [te for te, _ in events]
    end_t = float(tr.t[-1]) if tr.t.size else 0.0
    for j, (te, ev) in enumerate(events):
        # the window runs to the next event or the end of the phase the event happened in,
        # over samples where every axis holds a position set point
        phase_end = end_t
        for rec in phases:
            if rec.start <= te and (rec.end is None or te < rec.end):
                phase_end = rec.end if rec.end is not None else end_t
        t_next = min([x for x in event_times[j + 1 :] if x > te + 1e-9] + [phase_end])
        w = (tr.t >= te) & (tr.t <= t_next) & tr.flying & tr.pos_mode.all(axis=1)
        entry = {"kind": ev.kind, "t": float(te), "params": ev.params.model_dump()}
        at = np.flatnonzero(tr.t >= te)
        entry["in_flight"] = bool(at.size and tr.flying[at[0]] and tr.pos_mode[at[0]].all())
        if entry["in_flight"] and w.any():
            entry.update(event_response(tr.t[w], err[w], te))
        m.events.append(entry)
    if crash is not None:
        m.crash = {"t": float(crash.t), "reason": crash.reason}
    return m
