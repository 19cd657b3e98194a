"""Equal-effort tuning: the same search, the same trial budget and the same limits for every controller.

    result = tune("da", SPACES["da"], budget=24, seeds=TUNING_SEEDS, objective=ChatterConstrainedRmse())

The search is a declared random search in a declared box per controller (:data:`SPACES`):
the same seven cascade gains (PID_p, PID_v) for everyone, plus each controller's own thrust
law parameters (DA: lambda_z and its accelerometer filter; TMDC: alpha_z, beta_z; TMAF+GT: alpha
and beta on z and on x/y; PX4-HTE: HTE_HT_NOISE and HTE_ACC_GATE, its four z gains being PX4's
MPC_Z_* in place of PID_p's and PID_v's; MI has none -- its mass and maximum thrust are the
airframe model, weighed, not tuned, as DA's feed-forward mu is). Trial 0 is the paper's gains; then three rounds -- half the budget sampled
uniformly in the box (log-uniform for log parameters), a quarter around the best so far
(sigma = 0.3 of each log-range), a quarter closer (sigma = 0.15). Every value is rounded to
the gain's declared slider step, so a tuned profile can be set exactly in the console. The
random streams are seeded: the same call gives the same trials.

The objective (:class:`ChatterConstrainedRmse`) flies :data:`TUNE_SCENARIO` -- a hover with a
15 N push, a 0.7 kg centre grasp, 0.25 kg in the jaw and both releases -- on the tuning
seeds (100, 101: held out, no evaluation row flies them) and scores the 3-D position RMSE of
the hover window (m). A trial is *feasible* only if no seed crashed and, on every seed, the
hover chatter before the first event stays inside :data:`CHATTER_LIMITS` -- the same limits
for everyone, because a tuner that only minimises error drives gains to the edge of stability.
The best feasible trial wins; if none is feasible, the least-violating one (10 + 10/(1 + t)
per seed crashed at t s, plus the relative excess over each chatter limit), flagged as such.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..core import Gains
from ..core.gains import round_to_step
from ..flights.case import Case, crashed, metric_value
from ..flights.pool import Runner, run_cases
from .experiments import TUNING_SEEDS

#: the same limits for every controller: std of the per-call (80 Hz) change of the thrust
#: command (%) and of the roll*/pitch* commands (deg) in quiet hover. Calibrated on the paper's
#: TMDC at the paper's gains (about 0.10 % and 0.29 deg on the tuning seeds), with headroom x2.
CHATTER_LIMITS: dict[str, float] = {"thrust_pct": 0.20, "tilt_deg": 0.60}

#: the tuning flight: take-off, then 31 s of hover with one disturbance of each class the
#: benchmark flies, at its hardest: a 15 N push, the 0.7 kg centre grasp and its release, and
#: 0.25 kg in the jaw 1.0 m ahead (the load of off-centre setting 3) and its release
TUNE_SCENARIO: dict[str, Any] = {
    "name": "bench_tune_mix",
    "description": "Tuning flight: hover; 15 N push; 0.7 kg centre grasp and release; 0.25 kg jaw grasp and release.",
    "vehicle": "paper_quad",
    "workspace": "open",
    "phases": [{"takeoff": {"z": 0.5}}, {"hover": {"z": 0.5, "duration": 31}}],
    "events": [
        {"at": {"phase": "hover", "after": 9}, "push": {"force": [0, 0, -15], "duration": 0.3}},
        {"at": {"phase": "hover", "after": 13}, "grasp": {"mass": 0.7, "where": "centre", "name": "tune_centre"}},
        {"at": {"phase": "hover", "after": 18}, "release": {"name": "tune_centre"}},
        {"at": {"phase": "hover", "after": 21}, "grasp": {"mass": 0.25, "where": "jaw", "name": "tune_jaw"}},
        {"at": {"phase": "hover", "after": 27}, "release": {"name": "tune_jaw"}},
    ],
}
#: the quick smoke version: a shorter hover with the push only
TUNE_SCENARIO_QUICK: dict[str, Any] = {
    **TUNE_SCENARIO,
    "name": "bench_tune_quick",
    "description": "Quick tuning flight (smoke test only): hover with a 15 N push.",
    "phases": [{"takeoff": {"z": 0.5}}, {"hover": {"z": 0.5, "duration": 10}}],
    "events": [{"at": {"phase": "hover", "after": 6}, "push": {"force": [0, 0, -15], "duration": 0.3}}],
}


def _p(name: str, keys: Sequence[str], lo: float, hi: float, log: bool = True) -> dict[str, Any]:
    return {"name": name, "keys": list(keys), "lo": lo, "hi": hi, "log": log}


#: the cascade gains every controller gets to tune (x and y tied)
COMMON_SPACE: list[dict[str, Any]] = [
    _p("pid_p.kp_z", ["pid_p.kp_z"], 0.5, 2.5),
    _p("pid_v.kp_z", ["pid_v.kp_z"], 0.75, 4.0),
    _p("pid_v.ki_z", ["pid_v.ki_z"], 0.05, 1.25),
    _p("pid_v.kd_z", ["pid_v.kd_z"], 0.0, 0.8, log=False),
    _p("pid_p.kp_xy", ["pid_p.kp_x", "pid_p.kp_y"], 1.5, 5.0),
    _p("pid_v.kp_xy", ["pid_v.kp_x", "pid_v.kp_y"], 1.5, 6.0),
    _p("pid_v.ki_xy", ["pid_v.ki_x", "pid_v.ki_y"], 0.1, 1.5),
]
#: each controller's own thrust-law parameters
OWN_SPACE: dict[str, list[dict[str, Any]]] = {
    "tmdc": [_p("tmaf.alpha_z", ["tmaf.alpha_z"], 0.2, 1.8), _p("tmaf.beta_z", ["tmaf.beta_z"], 0.005, 0.08)],
    "tmaf-gt": [
        _p("tmaf.alpha_z", ["tmaf.alpha_z"], 0.2, 1.8),
        _p("tmaf.beta_z", ["tmaf.beta_z"], 0.005, 0.08),
        _p("tmaf.alpha_xy", ["tmaf.alpha_x", "tmaf.alpha_y"], 0.05, 1.2),
        _p("tmaf.beta_xy", ["tmaf.beta_x", "tmaf.beta_y"], 0.002, 0.06),
    ],
    "da": [_p("da.lambda_z", ["da.lambda_z"], 30.0, 400.0), _p("da.accel_cutoff_hz", ["da.accel_cutoff_hz"], 5.0, 40.0)],
    "mi": [],  # MI's only parameters are its airframe model (mass, max thrust): weighed, not tuned
    # the estimator's process noise (how fast h may move) and its innovation gate; its range
    # (MPC_THR_HOVER +- HTE_THR_RANGE) and speed thresholds are a setup, not a tuning
    "px4-hte": [
        _p("px4.hte_ht_noise", ["px4.hte_ht_noise"], 0.001, 0.05),
        _p("px4.hte_acc_gate", ["px4.hte_acc_gate"], 2.0, 6.0, log=False),
    ],
}
#: px4-hte flies PX4's vertical loops, not PID_p's and PID_v's z gains: the same four z
#: dimensions, in PX4's parameters and inside PX4's own ranges (MPC_Z_VEL_P_ACC >= 2)
PX4_Z_SPACE: list[dict[str, Any]] = [
    _p("px4.mpc_z_p", ["px4.mpc_z_p"], 0.5, 1.5),
    _p("px4.mpc_z_vel_p_acc", ["px4.mpc_z_vel_p_acc"], 2.0, 8.0),
    _p("px4.mpc_z_vel_i_acc", ["px4.mpc_z_vel_i_acc"], 0.2, 3.0),
    _p("px4.mpc_z_vel_d_acc", ["px4.mpc_z_vel_d_acc"], 0.0, 0.8, log=False),
]
SPACES: dict[str, list[dict[str, Any]]] = {c: COMMON_SPACE + own for c, own in OWN_SPACE.items()}
SPACES["px4-hte"] = PX4_Z_SPACE + [p for p in COMMON_SPACE if not p["name"].endswith("_z")] + OWN_SPACE["px4-hte"]
ROUNDS: tuple[tuple[str, float, float], ...] = (("global", 0.5, 0.0), ("local", 0.25, 0.3), ("local", 0.25, 0.15))


# ---- the objective ----------------------------------------------------------------------------
@dataclass
class Score:
    """A trial's verdict: lower ``score`` is better; ``violation`` > 0 means infeasible."""

    score: float
    feasible: bool
    violation: float
    details: dict[str, Any] = field(default_factory=dict)


Objective = Callable[[list[dict[str, Any]]], Score]


@dataclass
class ChatterConstrainedRmse:
    """Mean 3-D hover RMSE (m) over the seeds, feasible if no crash and chatter within limits."""

    limits: Mapping[str, float] = field(default_factory=lambda: dict(CHATTER_LIMITS))
    phase: str = "phase:hover:0"

    def describe(self) -> str:
        return (
            "mean over the tuning seeds of the 3-D position RMSE of the hover window (m); feasible only without a crash "
            f"and with quiet-hover chatter <= {self.limits['thrust_pct']:g} % thrust and <= {self.limits['tilt_deg']:g} deg "
            "tilt command (std of the per-call change) on every seed"
        )

    def __call__(self, rows: list[dict[str, Any]]) -> Score:
        rmse, thr, tilt, crashes, crash_pen = [], [], [], 0, 0.0
        for r in rows:
            if crashed(r):
                crashes += 1
                # 10 per crashed seed, a little less the later it came (ranks all-crashing trials)
                t_crash = ((r.get("metrics") or {}).get("crash") or {}).get("t", 0.0)
                crash_pen += 10.0 + 10.0 / (1.0 + float(t_crash))
                continue
            parts = [metric_value(r, f"{self.phase}:rmse_{a}") for a in "xyz"]
            rmse.append(math.sqrt(sum(p * p for p in parts)) if all(p is not None for p in parts) else math.inf)
            c_thr, c_tilt = metric_value(r, "run:chatter_thrust_pct"), metric_value(r, "run:chatter_tilt_deg")
            thr.append(math.inf if c_thr is None else c_thr)
            tilt.append(math.inf if c_tilt is None else c_tilt)
        worst_thr = max(thr) if thr else 0.0
        worst_tilt = max(tilt) if tilt else 0.0
        violation = crash_pen
        violation += max(0.0, worst_thr / self.limits["thrust_pct"] - 1.0) + max(0.0, worst_tilt / self.limits["tilt_deg"] - 1.0)
        score = float(np.mean(rmse)) if rmse and crashes == 0 else math.inf
        if not math.isfinite(violation):
            violation = 1e9
        details = {
            "rmse_3d_m": score if math.isfinite(score) else None,
            "chatter_thrust_pct": worst_thr if thr and math.isfinite(worst_thr) else None,
            "chatter_tilt_deg": worst_tilt if tilt and math.isfinite(worst_tilt) else None,
            "crashes": crashes,
        }
        return Score(score=score, feasible=violation == 0.0 and math.isfinite(score), violation=violation, details=details)


# ---- sampling -------------------------------------------------------------------------------------
def _to_unit(p: Mapping[str, Any], v: float) -> float:
    if p["log"]:
        return (math.log(max(v, 1e-12)) - math.log(p["lo"])) / (math.log(p["hi"]) - math.log(p["lo"]))
    return (v - p["lo"]) / (p["hi"] - p["lo"])


def _from_unit(p: Mapping[str, Any], u: float) -> float:
    u = min(max(u, 0.0), 1.0)
    if p["log"]:
        return math.exp(math.log(p["lo"]) + u * (math.log(p["hi"]) - math.log(p["lo"])))
    return p["lo"] + u * (p["hi"] - p["lo"])


def params_to_overrides(space: Sequence[Mapping[str, Any]], params: Mapping[str, float]) -> dict[str, float]:
    """Dotted gain keys for a trial (tied parameters set every key they list)."""
    out: dict[str, float] = {}
    for p in space:
        for k in p["keys"]:
            out[k] = params[p["name"]]
    return out


def paper_params(space: Sequence[Mapping[str, Any]], base: Gains | None = None) -> dict[str, float]:
    g = base or Gains()
    return {p["name"]: float(g.get(p["keys"][0])) for p in space}


def sample_params(
    space: Sequence[Mapping[str, Any]], rng: np.random.Generator, centre: Mapping[str, float] | None = None, sigma: float = 0.0
) -> dict[str, float]:
    """One trial: uniform in the box (``centre`` None) or Gaussian around ``centre`` in unit coordinates."""
    out = {}
    for p in space:
        if centre is None:
            u = float(rng.uniform())
        else:
            u = _to_unit(p, centre[p["name"]]) + float(rng.normal(0.0, sigma))
        out[p["name"]] = round_to_step(p["keys"][0], _from_unit(p, u), p["lo"], p["hi"])
    return out


# ---- the search -----------------------------------------------------------------------------------
@dataclass
class TuneResult:
    """Every trial of one controller's search and the winner. Plain data via :meth:`to_dict`."""

    controller: str
    space: list[dict[str, Any]]
    budget: int
    seeds: list[int]
    scenario: dict[str, Any]
    objective: str
    trials: list[dict[str, Any]] = field(default_factory=list)
    best: int = 0

    @property
    def best_trial(self) -> dict[str, Any]:
        return self.trials[self.best]

    @property
    def overrides(self) -> dict[str, float]:
        return dict(self.best_trial["overrides"])

    def gains(self, base: Gains | None = None) -> Gains:
        return (base or Gains()).with_updates(self.overrides)

    def to_dict(self) -> dict[str, Any]:
        return {
            "controller": self.controller,
            "space": self.space,
            "budget": self.budget,
            "seeds": self.seeds,
            "scenario": self.scenario,
            "objective": self.objective,
            "trials": self.trials,
            "best": self.best,
        }

    def outcomes(self) -> dict[str, Any]:
        """How the trials after trial 0 (the paper's gains) ended: crashed, over a chatter
        limit (flew, but infeasible), feasible but not better, and better than trial 0."""
        p = self.trials[0]
        rest = self.trials[1:]
        crashed_n = sum(1 for t in rest if (t.get("details") or {}).get("crashes"))
        over = sum(1 for t in rest if not t["feasible"] and not (t.get("details") or {}).get("crashes"))
        feasible = [t for t in rest if t["feasible"]]
        better = [t for t in feasible if not p["feasible"] or (t["score"] is not None and t["score"] < p["score"])]
        best_other = min((t["score"] for t in feasible if t["score"] is not None), default=None)
        return {
            "crashed": crashed_n,
            "over_chatter_limit": over,
            "feasible_not_better": len(feasible) - len(better),
            "better_than_paper": len(better),
            "best_feasible_other_m": best_other,
        }

    def meta(self) -> dict[str, Any]:
        """The ``meta`` block of the tuned profile: how it was tuned, and -- when no trial beat
        the paper's gains -- that the profile is the paper's table, and why."""
        b, p = self.best_trial, self.trials[0]
        out = self.outcomes()
        note = "Equal-effort tuning by `tmdc-console bench`; load it with the matching preset."
        if self.best == 0:
            worse = (
                f" (the best of them {out['best_feasible_other_m']:.4f} m)" if out["best_feasible_other_m"] is not None else ""
            )
            note = (
                f"No trial of the equal-effort search beat the paper's gains, so this profile IS the paper's table "
                f"(loading it sets the preset and the defaults). Of the other {len(self.trials) - 1} trials "
                f"{out['crashed']} crashed, {out['over_chatter_limit']} broke the chatter limit and "
                f"{out['feasible_not_better']} flew but scored worse{worse} than the paper's {p['score']:.4f} m."
            )
        return {
            "name": f"tuned_{self.controller}",
            "preset": self.controller,
            "note": note,
            "identical_to_paper": self.best == 0,
            "trial_outcomes": out,
            "method": "seeded random search: trial 0 = paper gains, 1/2 uniform in the box, 1/4 local sigma 0.3, 1/4 local sigma 0.15 (unit box)",
            "budget_trials": self.budget,
            "runs": self.budget * len(self.seeds),
            "tuning_seeds": self.seeds,
            "tuning_scenario": self.scenario["name"],
            "tuning_flight": self.scenario.get("description", ""),
            "objective": self.objective,
            "space": {s["name"]: [s["lo"], s["hi"], "log" if s["log"] else "lin"] for s in self.space},
            "best_trial": self.best,
            "feasible": bool(b["feasible"]),
            "score_tuned_m": b["score"],
            "score_paper_gains_m": p["score"],
            "paper_gains_feasible": bool(p["feasible"]),
        }


def _better(a: Mapping[str, Any], b: Mapping[str, Any]) -> bool:
    """Is trial a better than trial b? Feasible beats infeasible; then score; else violation."""
    if a["feasible"] != b["feasible"]:
        return bool(a["feasible"])
    if a["feasible"]:
        return a["score"] < b["score"]
    return a["violation"] < b["violation"]


def tune_many(
    controllers: Sequence[str],
    budget: int,
    seeds: Sequence[int] = TUNING_SEEDS,
    objective: Objective | None = None,
    spaces: Mapping[str, Sequence[Mapping[str, Any]]] | None = None,
    scenario: Mapping[str, Any] = TUNE_SCENARIO,
    workers: int = 2,
    runner: Runner | None = None,
    rng_seed: int = 0,
    progress: bool = True,
    niceness: int = 0,
) -> dict[str, TuneResult]:
    """:func:`tune` for several controllers at once, round by round, so the pool stays busy.

    Each controller draws from its own random stream (``rng_seed`` and its name), so adding a
    controller does not change another's trials.
    """
    objective = objective or ChatterConstrainedRmse()
    spaces = spaces or SPACES
    desc = objective.describe() if hasattr(objective, "describe") else getattr(objective, "__name__", "custom objective")
    results = {c: TuneResult(c, [dict(p) for p in spaces[c]], budget, list(seeds), dict(scenario), desc) for c in controllers}
    rngs = {c: np.random.default_rng(np.random.SeedSequence([rng_seed, *c.encode()])) for c in controllers}
    sizes = _round_sizes(budget)
    for r_i, ((kind, _, sigma), n) in enumerate(zip(ROUNDS, sizes, strict=True)):
        if n == 0:
            continue
        batch: list[tuple[str, dict[str, float]]] = []
        for c in controllers:
            space, res = spaces[c], results[c]
            for k in range(n):
                if r_i == 0 and k == 0:
                    params = paper_params(space)
                elif kind == "global":
                    params = sample_params(space, rngs[c])
                else:
                    params = sample_params(space, rngs[c], res.best_trial["params"], sigma)
                batch.append((c, params))
        cases = [
            Case(scenario=dict(scenario), controller=c, seed=s, overrides=params_to_overrides(spaces[c], params), tag=f"tune|{c}")
            for c, params in batch
            for s in seeds
        ]
        if runner is not None:
            rows = runner(cases, workers)
        else:
            rows = run_cases(cases, workers, progress=progress, desc=f"tuning round {r_i + 1}", niceness=niceness)
        ns = len(seeds)
        for j, (c, params) in enumerate(batch):
            trial_rows = rows[j * ns : (j + 1) * ns]
            sc = objective(trial_rows)
            res = results[c]
            trial = {
                "index": len(res.trials),
                "round": r_i,
                "params": params,
                "overrides": params_to_overrides(spaces[c], params),
                "score": sc.score if math.isfinite(sc.score) else None,
                "feasible": sc.feasible,
                "violation": sc.violation,
                "details": sc.details,
                "errors": [r["error"] for r in trial_rows if r.get("error")],
            }
            res.trials.append(trial)
            if len(res.trials) == 1 or _better(_cmp(trial), _cmp(res.best_trial)):
                res.best = trial["index"]
    return results


def _cmp(t: Mapping[str, Any]) -> dict[str, Any]:
    return {"feasible": t["feasible"], "score": t["score"] if t["score"] is not None else math.inf, "violation": t["violation"]}


def _round_sizes(budget: int) -> list[int]:
    if budget < 1:
        raise ValueError("the tuning budget must be at least 1 trial")
    sizes = [max(1, int(budget * f)) if i == 0 else int(budget * f) for i, (_, f, _) in enumerate(ROUNDS)]
    sizes[0] += budget - sum(sizes)
    return sizes


def tune(
    controller: str,
    space: Sequence[Mapping[str, Any]] | None = None,
    budget: int = 24,
    seeds: Sequence[int] = TUNING_SEEDS,
    objective: Objective | None = None,
    **kwargs: Any,
) -> TuneResult:
    """Tune one controller: ``budget`` trials, each flown on every seed in ``seeds``.

    space: parameter list like :data:`SPACES` (default: the controller's). objective: rows of one
    trial -> :class:`Score` (default :class:`ChatterConstrainedRmse`). Other keywords go to
    :func:`tune_many` (scenario, workers, runner, rng_seed, progress).
    """
    spaces = {controller: list(space) if space is not None else SPACES[controller]}
    return tune_many([controller], budget, seeds, objective, spaces=spaces, **kwargs)[controller]
