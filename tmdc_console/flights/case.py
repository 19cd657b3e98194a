"""One benchmark run as plain data: a :class:`Case` in, a result row (a dict) out.

A case names everything that decides a run -- scenario (a name in ``sim/scenarios/`` or a
scenario mapping), controller preset, seed, an optional gain profile (YAML path), gain
overrides (dotted keys) and an optional vehicle -- so it can be pickled to a worker, written
to JSON and rerun later with the same result (runs are deterministic in the seed).

A result row is a JSON-ready dict::

    {"case": {...}, "ok": True, "error": None,
     "metrics": Metrics.as_dict(),          # exactly what `tmdc-console run` reports
     "extra": {...},                        # bench-only figures computed from the trace
     "cpu_s": 1.3, "wall_s": 1.4,
     "trace": {...} | None}                 # downsampled traces, only with keep_trace

``extra`` holds what the run's metrics do not: hover chatter (std of the per-call change of
the thrust command, %, and of the roll*/pitch* commands, deg) over the first quiet hover
window, the peak |e_z| and e_xy inside each hover window (m), the horizontal RMSE per phase
(m), and the mean thrust (%) before each event and at the end of its window.
"""

from __future__ import annotations

import copy
import math
import time
import traceback
from collections.abc import Mapping
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..core import Gains
from ..jsonio import plain
from ..profiles import load_profile
from ..scenarios import Scenario, load_scenario, scenario_from_mapping
from ..vehicle import DEFAULT_VEHICLE, load_vehicle

REPO_ROOT = Path(__file__).resolve().parents[2]
QUIET_MIN_SAMPLES = 40  # fewer controller calls than this in the quiet window -> no chatter figure
TRACE_STRIDE = 2  # keep every 2nd controller call in kept traces (40 Hz at the nominal 80 Hz)


@dataclass(frozen=True)
class Case:
    """Everything that decides one run. Plain data: picklable, JSON-ready via :meth:`to_dict`.

    scenario: a name in ``sim/scenarios/``, a file path, or a scenario mapping (the YAML layout).
    gains: a gain-profile path (YAML) applied over the paper's defaults, or None for the paper's.
    overrides: dotted gain keys applied on top of ``gains`` (e.g. ``{"da.lambda_z": 240.0}``).
    vehicle: a vehicle name or file; None takes the scenario's.
    tag: a free label that travels with the row (which table cell it feeds).
    keep_trace: return a downsampled trace (for plots).
    max_time: simulated seconds after which the run is stopped (s).
    """

    scenario: str | Mapping[str, Any]
    controller: str
    seed: int
    gains: str | None = None
    overrides: Mapping[str, float | bool] = field(default_factory=dict)
    vehicle: str | None = None
    tag: str = ""
    keep_trace: bool = False
    max_time: float = 600.0

    def to_dict(self) -> dict[str, Any]:
        d = asdict(self)
        d["overrides"] = dict(self.overrides)
        if isinstance(self.scenario, Mapping):
            d["scenario"] = copy.deepcopy(dict(self.scenario))
        return d

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> Case:
        return cls(**{k: d[k] for k in cls.__dataclass_fields__ if k in d})

    @property
    def scenario_name(self) -> str:
        if isinstance(self.scenario, Mapping):
            return str(self.scenario.get("name", "<mapping>"))
        return Path(str(self.scenario)).stem


def resolve_scenario(spec: str | Mapping[str, Any]) -> Scenario:
    """A Scenario from a name/path or from a mapping (validated like a file)."""
    if isinstance(spec, Mapping):
        return scenario_from_mapping(copy.deepcopy(dict(spec)), f"<bench:{spec.get('name', 'mapping')}>")
    return load_scenario(spec)


def resolve_gains(profile: str | None, overrides: Mapping[str, Any] | None = None) -> Gains:
    """The paper's gains, or a profile's (path relative to the repo root or absolute), plus overrides."""
    g = Gains()
    if profile:
        p = Path(profile)
        if not p.is_absolute() and not p.exists():
            p = REPO_ROOT / p
        g, _ = load_profile(p)
    return g.with_updates(dict(overrides)) if overrides else g


# ---- the run ----------------------------------------------------------------------------------
def error_row(case: Case, error: str) -> dict[str, Any]:
    """The row of a case that could not be flown; ``error`` says why."""
    return {
        "case": case.to_dict(), "ok": False, "error": error, "metrics": None, "extra": None, "trace": None,
        "cpu_s": 0.0, "wall_s": 0.0,
    }  # fmt: skip


class CaseFlight:
    """One case being flown: its run, the commanded tilt it keeps, and its result row.

    :func:`run_case` flies one alone; a batch (:mod:`.batch`) flies
    several in one PyBullet ``world``, stepping them together -- the same runs either way.
    """

    def __init__(self, case: Case | Mapping[str, Any], world: Any | None = None) -> None:
        from ..loop.runner import SimRun  # noqa: PLC0415 - imported here: workers import lazily

        self.case = case if isinstance(case, Case) else Case.from_dict(case)
        self.row: dict[str, Any] = {
            "case": self.case.to_dict(), "ok": False, "error": None, "metrics": None, "extra": None, "trace": None
        }  # fmt: skip
        self.run: Any | None = None
        self.roll: list[float] = []
        self.pitch: list[float] = []
        try:
            sc = resolve_scenario(self.case.scenario)
            veh = load_vehicle(self.case.vehicle or sc.vehicle or DEFAULT_VEHICLE)
            gains = resolve_gains(self.case.gains, self.case.overrides)
            self.run = SimRun(sc, veh, preset=self.case.controller, gains=gains, seed=self.case.seed, world=world)
        except Exception as exc:  # noqa: BLE001 - reported as a result, never swallowed silently
            self.fail(exc)

    @property
    def flying(self) -> bool:
        """Not failed, not finished, not past its max_time: the same test as SimRun.run's."""
        run = self.run
        return run is not None and self.row["error"] is None and not run.finished and run.plant.time < self.case.max_time

    def commanded(self, cmd: Any) -> None:
        """Keep the commanded tilt of one call (the chatter figure)."""
        self.roll.append(cmd.roll)
        self.pitch.append(cmd.pitch)

    def fail(self, exc: BaseException) -> None:
        self.row["error"] = f"{type(exc).__name__}: {exc}\n{traceback.format_exc(limit=4)}"

    def finish(self) -> dict[str, Any]:
        """Metrics, extras and trace into the row (the caller adds cpu_s and wall_s); the run's
        plant leaves its world."""
        from ..loop.runner import RunResult  # noqa: PLC0415 - pulls in PyBullet: only when this runs

        run, case, row = self.run, self.case, self.row
        if run is not None:
            try:
                if row["error"] is None:
                    if run.plan.phases and run.plan.phases[-1].end is None:
                        run.plan.phases[-1].end = run.plant.time
                    trace = run.trace()
                    result = RunResult(run.metrics(trace), trace, run.plan)
                    metrics = result.metrics.as_dict()
                    row["metrics"] = plain(metrics)
                    row["extra"] = trace_extras(result.trace, metrics, np.array(self.roll), np.array(self.pitch))
                    if case.keep_trace:
                        row["trace"] = _small_trace(result.trace, result.plan.fired)
                    row["ok"] = True
            except Exception as exc:  # noqa: BLE001
                row["metrics"] = row["extra"] = row["trace"] = None
                row["ok"] = False
                self.fail(exc)
            finally:
                run.close()
        return row


def run_case(case: Case | Mapping[str, Any]) -> dict[str, Any]:
    """Fly one case headless (no recording, no plots) and return its result row.

    Any exception becomes a row with ``ok=False`` and the error text: a failure is a result.
    A crash of the vehicle is *not* an error: it is in ``metrics["crash"]``.
    """
    t0, c0 = time.perf_counter(), time.process_time()
    flight = CaseFlight(case)
    try:
        # the same loop as SimRun.run, keeping the commanded tilt for the chatter figure
        while flight.flying:
            flight.commanded(flight.run.step())
    except Exception as exc:  # noqa: BLE001 - reported as a result, never swallowed silently
        flight.fail(exc)
    row = flight.finish()
    row["cpu_s"] = time.process_time() - c0
    row["wall_s"] = time.perf_counter() - t0
    return row


def _std_diff(x: np.ndarray) -> float | None:
    return float(np.std(np.diff(x))) if x.size >= QUIET_MIN_SAMPLES else None


def trace_extras(tr: Any, metrics: Mapping[str, Any], roll_cmd: np.ndarray, pitch_cmd: np.ndarray) -> dict[str, Any]:
    """Bench figures from the trace (see the module docstring). Units: %, deg, m, s."""
    err = tr.p - tr.p_sp
    phases = metrics["phases"]
    events = metrics["events"]
    out: dict[str, Any] = {"phases": {}, "events": {}}
    # quiet hover window: the first hover window, up to the first event inside it
    quiet = None
    for ph in phases:
        if ph["phase"] == "hover" and ph["samples"] > 0:
            t_a, t_b = ph["window_start_s"], ph["end_s"]
            inside = [e["t"] for e in events if t_a <= e["t"] < t_b]
            quiet = (t_a, min([t_b, *inside]))
            break
    if quiet is not None and tr.t.size:
        sel = (tr.t >= quiet[0]) & (tr.t < quiet[1]) & tr.flying
        out["quiet_window_s"] = [float(quiet[0]), float(quiet[1])]
        out["chatter_thrust_pct"] = _std_diff(tr.thrust[sel])
        cr, cp = _std_diff(roll_cmd[sel]), _std_diff(pitch_cmd[sel])
        out["chatter_tilt_deg"] = None if cr is None or cp is None else math.degrees(max(cr, cp))
        out["hover_thrust_pct"] = float(np.mean(tr.thrust[sel])) if sel.any() else None
    else:
        out["quiet_window_s"] = None
        out["chatter_thrust_pct"] = out["chatter_tilt_deg"] = out["hover_thrust_pct"] = None
    for ph in phases:
        key = f"{ph['phase']}:{ph['index']}"
        sel = (tr.t >= ph["window_start_s"]) & (tr.t <= (ph["end_s"] if ph["end_s"] is not None else np.inf))
        if ph["phase"] == "hover" and ph["samples"] == 0:
            sel &= False
        entry: dict[str, Any] = {"duration_s": None if ph["end_s"] is None else float(ph["end_s"] - ph["start_s"])}
        rx, ry = ph.get("rmse_x"), ph.get("rmse_y")
        entry["rmse_xy"] = math.hypot(rx, ry) if rx is not None and ry is not None else None
        if ph["phase"] in ("hover", "step", "circle") and sel.any():
            entry["peak_z"] = float(np.max(np.abs(err[sel, 2])))
            entry["peak_xy"] = float(np.max(np.hypot(err[sel, 0], err[sel, 1])))
        else:
            entry["peak_z"] = entry["peak_xy"] = None
        out["phases"][key] = entry
    # thrust levels around events: 2 s before it, and the last 2 s of its window
    counts: dict[str, int] = {}
    ends = [(ph["start_s"], ph["end_s"]) for ph in phases]
    times = [e["t"] for e in events]
    t_last = float(tr.t[-1]) if tr.t.size else 0.0
    for j, ev in enumerate(events):
        k = counts.get(ev["kind"], 0)
        counts[ev["kind"]] = k + 1
        te = ev["t"]
        phase_end = t_last
        for a, b in ends:
            if a <= te and (b is None or te < b):
                phase_end = b if b is not None else t_last
        t_next = min([x for x in times[j + 1 :] if x > te + 1e-9] + [phase_end])
        before = (tr.t >= te - 2.0) & (tr.t < te) & tr.flying
        settled = (tr.t >= t_next - 2.0) & (tr.t < t_next) & tr.flying
        out["events"][f"{ev['kind']}:{k}"] = {
            "thrust_before_pct": float(np.mean(tr.thrust[before])) if before.any() else None,
            "thrust_settled_pct": float(np.mean(tr.thrust[settled])) if settled.any() else None,
            "window_end_s": float(t_next),
        }
    return out


def _small_trace(tr: Any, fired: list) -> dict[str, Any]:
    s = slice(None, None, TRACE_STRIDE)
    err = tr.p - tr.p_sp
    pos = tr.pos_mode
    return {
        "t": tr.t[s].astype(np.float32),
        "thrust": tr.thrust[s].astype(np.float32),
        "gamma": tr.gamma[s].astype(np.float32),  # TMAF's Gamma, PX4-HTE's 100 h, DA/MI's f_z
        "e_x": np.where(pos[:, 0], err[:, 0], np.nan)[s].astype(np.float32),
        "e_y": np.where(pos[:, 1], err[:, 1], np.nan)[s].astype(np.float32),
        "e_z": np.where(pos[:, 2], err[:, 2], np.nan)[s].astype(np.float32),
        "events": [(float(t), ev.kind) for t, ev in fired],
    }


# ---- reading a metric out of a row --------------------------------------------------------------
def metric_unit(path: str) -> str:
    """The unit of a metric path (see :func:`metric_value`), from its field's name: ``m`` for
    positions, errors and peaks, ``s`` for times, ``deg``, ``%``; ``share`` for crash_rate."""
    field = path.rsplit(":", 1)[-1]
    if field == "crash_rate":
        return "share of runs"
    for suffix, unit in (("_s", "s"), ("_deg", "deg"), ("_pct", "%")):
        if field.endswith(suffix):
            return unit
    if field.startswith(("rmse", "peak", "max_err", "err")):
        return "m"
    return "-"


def metric_value(row: Mapping[str, Any], path: str) -> float | None:
    """One number from a result row, by a path (None when absent, e.g. after a crash).

    - ``phase:KIND:INDEX:FIELD`` -- a phase's metric (``phase:hover:0:rmse_z``), a bench
      extra of that phase (``phase:hover:1:peak_z``, ``phase:takeoff:0:rmse_xy``), or
      ``held_s``: the length of its metric window (s; 0 when the hover never reached z*).
    - ``event:KIND:INDEX:FIELD`` -- an event's metric or extra; INDEX ``*`` takes the largest
      over every event of that kind (``event:grasp:*:peak_z``).
    - ``run:FIELD`` -- a run-level metric (``run:max_tilt_deg``) or extra
      (``run:chatter_thrust_pct``).
    """
    if not row.get("ok") or row.get("metrics") is None:
        return None
    m, x = row["metrics"], row.get("extra") or {}
    parts = path.split(":")
    kind = parts[0]
    if kind == "run" and len(parts) == 2:
        v = m.get(parts[1], x.get(parts[1]))
        return _num(v)
    if kind in ("phase", "event") and len(parts) == 4:
        what, idx, fld = parts[1], parts[2], parts[3]
        if kind == "phase":
            for ph in m["phases"]:
                if ph["phase"] == what and str(ph["index"]) == idx:
                    if fld in ph:
                        return _num(ph[fld])
                    if fld == "held_s":  # seconds in the metric window; 0 = never reached the set point
                        if not ph["samples"] or ph["end_s"] is None:
                            return 0.0
                        return float(ph["end_s"] - ph["window_start_s"])
                    return _num(x.get("phases", {}).get(f"{what}:{idx}", {}).get(fld))
            return None
        hits = [e for e in m["events"] if e["kind"] == what]
        vals = []
        for k, ev in enumerate(hits):
            if idx != "*" and str(k) != idx:
                continue
            v = ev[fld] if fld in ev else x.get("events", {}).get(f"{what}:{k}", {}).get(fld)
            vals.append(_num(v))
        if idx == "*":
            good = [v for v in vals if v is not None]
            return max(good) if good and len(good) == len(vals) else None
        return vals[0] if vals else None
    raise ValueError(f"bad metric path {path!r} (phase:KIND:INDEX:FIELD, event:KIND:INDEX|*:FIELD, run:FIELD)")


def _num(v: Any) -> float | None:
    if v is None or isinstance(v, (bool, dict, list)):
        return None
    f = float(v)
    return f if math.isfinite(f) else None


def crashed(row: Mapping[str, Any]) -> bool:
    """True when the vehicle crashed (or the run itself failed)."""
    return not row.get("ok") or bool((row.get("metrics") or {}).get("crash"))
