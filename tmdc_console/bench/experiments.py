"""The benchmark's experiments, declared as data: what is flown, on which seeds, what is read.

Each *row* is one scenario (a shipped file, or a variant built as a mapping) flown by every
listed controller with every listed gain set ("paper": the paper's table and the documented
DA/MI/GT defaults; "tuned": the profile the equal-budget tuner wrote) on the row's seeds.
Each row lists the *metrics* read from every run (paths of
:func:`~tmdc_console.flights.case.metric_value`) and, where the paper has one, its real-flight
number. ``quick`` rows make up the 2-minute smoke version (seed 0 only).

Seeds 0-9 are evaluation seeds; the tuner uses 100 and 101, which no row flies.
"""

from __future__ import annotations

import copy
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from ..core import Gains, spec
from ..datafiles import parse_yaml
from ..scenarios import load_scenario, scenario_from_mapping
from ..scenarios.model import resolve_scenario_path
from ..vehicle import DEFAULT_VEHICLE, load_vehicle

#: columns, in the order of the paper's table (TMDC, DA, GT) plus the project's MI and what a
#: PX4 user flies today (PX4's hover thrust estimator, at PX4's defaults)
CONTROLLERS: tuple[str, ...] = ("tmdc", "da", "mi", "tmaf-gt", "px4-hte")
LABELS: dict[str, str] = {"tmdc": "TMDC", "da": "DA", "mi": "MI", "tmaf-gt": "TMAF+GT", "px4-hte": "PX4-HTE"}


def doc_controllers(doc: Mapping[str, Any]) -> tuple[str, ...]:
    """The controllers a results document was flown with (a run before PX4-HTE has four)."""
    return tuple((doc.get("meta") or {}).get("controllers") or CONTROLLERS)


GAIN_SETS: tuple[str, ...] = ("paper", "tuned")

SEEDS: dict[str, list[int]] = {
    "main": [0, 1, 2, 3, 4],  # the results table and the payload comparisons
    "thl": list(range(10)),  # take-off/hover/land: the paper's 10 trials
    "ablation": [0, 1, 2],  # ablations and the DA lambda sweep (3 seeds x many variants)
    "quick": [0],
}
TUNING_SEEDS: list[int] = [100, 101]  # held out: no evaluation row flies these


def _m(mid: str, path: str, label: str, unit: str = "m", paper: dict[str, Any] | None = None) -> dict[str, Any]:
    return {"id": mid, "path": path, "label": label, "unit": unit, "paper": paper or {}}


def scenario_variant(name: str, suffix: str, add_events: list[dict[str, Any]]) -> dict[str, Any]:
    """A shipped scenario as a mapping with extra events (e.g. a rate change at t = 0)."""
    data = parse_yaml(Path(resolve_scenario_path(name)).read_text(encoding="utf-8"))
    data = copy.deepcopy(data)
    data["name"] = f"{data['name']}{suffix}"
    data["events"] = list(add_events) + list(data.get("events") or [])
    return data


# ---- the paper's results table ---------------------------------------------------------------
TABLE_ROWS: list[dict[str, Any]] = [
    {
        "section": "table",
        "id": "hover_bare",
        "label": "hover, no gripper",
        "scenario": "hover_bare",
        "metrics": [_m("rmse_z", "phase:hover:0:rmse_z", "hover z RMSE, no gripper", paper={"tmdc": 0.03, "da": 0.16})],
    },
    {
        "section": "table",
        "id": "hover_half_battery",
        "label": "hover, 50 % battery",
        "scenario": "hover_half_battery",
        "metrics": [_m("rmse_z", "phase:hover:0:rmse_z", "hover z RMSE, 50 % battery", paper={"tmdc": 0.02, "da": 0.15})],
    },
    {
        "section": "table",
        "id": "hover_gripper",
        "label": "hover, with gripper",
        "scenario": "hover_gripper",
        "metrics": [
            _m("rmse_z", "phase:hover:0:rmse_z", "hover z RMSE, with gripper", paper={"tmdc": 0.02, "da": 0.15}),
            _m("chatter_thrust", "run:chatter_thrust_pct", "hover thrust chatter (std of per-call change)", "%"),
            _m("chatter_tilt", "run:chatter_tilt_deg", "hover tilt-command chatter", "deg"),
        ],
    },
    {
        "section": "table",
        "id": "hover_push",
        "label": "15 N push for 0.3 s",
        "scenario": "hover_push",
        "metrics": [
            _m("peak_z", "event:push:0:peak_z", "peak z offset after a 15 N push", paper={"tmdc": 0.07, "da": 0.25}),
            _m("recovery_z", "event:push:0:recovery_z_s", "push: back within 2 cm after", "s"),
        ],
    },
    {
        "section": "table",
        "id": "hover_ground_effect",
        "label": "ground effect (rotors 0.40 m up)",
        "scenario": "hover_ground_effect",
        "metrics": [
            _m("rmse_z", "phase:hover:1:rmse_z", "ground effect: z RMSE", paper={"tmdc": 0.02, "da": 0.12}),
            _m("peak_z", "phase:hover:1:peak_z", "ground effect: peak abs(e_z)", paper={"tmdc": 0.11, "da": 0.30}),
        ],
    },
]
for _r in TABLE_ROWS:
    _r.update(seeds="main", gain_sets=GAIN_SETS, controllers=CONTROLLERS, quick=True)
    if _r["id"] != "hover_push":
        _r["quick_gain_sets"] = ("paper",)  # the smoke run flies the tuned profiles on the push only

#: derived lines: the mean of other lines' means (the abstract's "overall RMSE")
DERIVED: list[dict[str, Any]] = [
    {
        "section": "table",
        "id": "overall",
        "label": "overall hover z RMSE (mean of the four hover rows)",
        "mean_of": [
            "hover_bare.rmse_z",
            "hover_half_battery.rmse_z",
            "hover_gripper.rmse_z",
            "hover_ground_effect.rmse_z",
        ],
        "unit": "m",
        "paper": {"tmdc": "< 0.04", "da": 0.15, "tmaf-gt": 0.16},
    }
]

# ---- payloads: attach and release ------------------------------------------------------------
_PAYLOADS = [
    ("grasp_centre", "centre 0.7 kg", True),
    ("grasp_offcentre_1", "off-centre 1: w1 0.10 kg in the jaw", False),
    ("grasp_offcentre_2", "off-centre 2: w2 0.15 kg in the jaw", False),
    ("grasp_offcentre_3", "off-centre 3: w1 + w2 in the jaw", False),
    ("grasp_offcentre_4", "off-centre 4: w1 in the jaw, w2 behind", False),
    ("grasp_offcentre_5", "off-centre 5: w2 to the left of the arm", False),
    ("grasp_heavy", "heavy 1.2 kg at the centre", False),
]
PAYLOAD_ROWS: list[dict[str, Any]] = [
    {
        "section": "payload",
        "id": sc,
        "label": label,
        "scenario": sc,
        "seeds": "main",
        "gain_sets": GAIN_SETS,
        "quick_gain_sets": ("paper",),
        "controllers": CONTROLLERS,
        "quick": quick,
        "metrics": [
            _m("attach_peak_z", "event:grasp:*:peak_z", "attach: peak abs(e_z)"),
            _m("attach_peak_xy", "event:grasp:*:peak_xy", "attach: peak e_xy"),
            _m("release_peak_z", "event:release:*:peak_z", "release: peak abs(e_z)"),
            _m("release_peak_xy", "event:release:*:peak_xy", "release: peak e_xy"),
            _m("hover_rmse_x", "phase:hover:0:rmse_x", "hover x RMSE (whole hover)"),
            _m("hover_rmse_z", "phase:hover:0:rmse_z", "hover z RMSE (whole hover)"),
            _m("thrust_before", "event:grasp:0:thrust_before_pct", "thrust before the grasp", "%"),
            _m(
                "thrust_held",
                "event:grasp:0:thrust_settled_pct",
                "thrust with the payload (settled)",
                "%",
                paper={"tmdc": "~70"} if sc == "grasp_heavy" else None,
            ),
        ],
    }
    for sc, label, quick in _PAYLOADS
]

# ---- take-off / hover / land per workspace ---------------------------------------------------
_THL = [
    ("thl_constrained", "Constrained", False),
    ("thl_open", "Open", True),
    ("thl_open_fan", "Open+Fan", False),
    ("thl_open_gripper", "Open+Gripper", False),
    ("thl_open_gripper_payload", "Open+Gripper+Payload", False),
]
THL_ROWS: list[dict[str, Any]] = [
    {
        "section": "thl",
        "id": sc,
        "label": label,
        "scenario": sc,
        "seeds": "thl",
        "gain_sets": GAIN_SETS,
        "quick_gain_sets": ("paper",),
        "controllers": CONTROLLERS,
        "quick": quick,
        "metrics": [
            _m("takeoff_x", "phase:takeoff:0:rmse_x", "take-off x RMSE", paper={"tmdc": "0.02-0.09"}),
            _m("takeoff_y", "phase:takeoff:0:rmse_y", "take-off y RMSE", paper={"tmdc": "0.02-0.09"}),
            _m("hover_held", "phase:hover:0:held_s", "hover window flown (0 = z* never reached)", "s"),
            _m("hover_x", "phase:hover:0:rmse_x", "hover x RMSE", paper={"tmdc": "0.02-0.07"}),
            _m("hover_y", "phase:hover:0:rmse_y", "hover y RMSE", paper={"tmdc": "0.02-0.07"}),
            _m("hover_z", "phase:hover:0:rmse_z", "hover z RMSE", paper={"tmdc": 0.02}),
            _m("land_x", "phase:land:0:rmse_x", "landing x RMSE", paper={"tmdc": "0.02-0.09"}),
            _m("land_y", "phase:land:0:rmse_y", "landing y RMSE", paper={"tmdc": "0.02-0.09"}),
            _m("land_s", "phase:land:0:duration_s", "landing duration (30 s = timed out)", "s"),
        ],
    }
    for sc, label, quick in _THL
]

# ---- ablations on the push-in-hover scenario, paper gains --------------------------------------
ABLATION_SCENARIO = "hover_push"
ABLATION_METRICS = [
    _m("hover_rmse_z", "phase:hover:0:rmse_z", "hover z RMSE (incl. the push)"),
    _m("push_peak_z", "event:push:0:peak_z", "push peak z"),
    _m("hover_rmse_xy", "phase:hover:0:rmse_xy", "hover xy RMSE"),
    _m("chatter_thrust", "run:chatter_thrust_pct", "thrust chatter", "%"),
]
RATE_SCALES = [0.33, 0.5, 0.75, 1.0, 1.25]
GAIN_SCALES = {"alpha": [0.75, 1.0, 1.25], "beta": [0.75, 1.0, 1.25], "pid_p": [0.33, 0.5, 0.75, 1.0, 1.25]}
GAIN_SCALES["pid_v"] = list(GAIN_SCALES["pid_p"])
GAIN_GROUP_KEYS: dict[str, list[str]] = {
    "alpha": [f"tmaf.alpha_{a}" for a in "xyz"],
    "beta": [f"tmaf.beta_{a}" for a in "xyz"],
    "pid_p": [f"pid_p.{k}_{a}" for k in ("kp", "ki", "kd") for a in "xyz"],
    "pid_v": [f"pid_v.{k}_{a}" for k in ("kp", "ki", "kd") for a in "xyz"],
}
GROUP_CONTROLLERS = {"alpha": ("tmdc", "tmaf-gt"), "beta": ("tmdc", "tmaf-gt")}  # TMAF gains only


def _scaled(keys: list[str], factor: float) -> dict[str, float]:

    g = Gains()
    return {k: round(float(g.get(k)) * factor, 6) for k in keys}


def _ablation_rows() -> list[dict[str, Any]]:
    rows: list[dict[str, Any]] = []
    for s in RATE_SCALES:
        rows.append(
            {
                "id": f"rates_x{s:g}",
                "group": "rates",
                "factor": s,
                "label": f"all loop rates x{s:g}",
                "scenario": scenario_variant(
                    ABLATION_SCENARIO, f"+rates{s:g}", [{"at": 0, "rates": {"scale": s, "jitter_ms": 0}}]
                )
                if s != 1.0
                else ABLATION_SCENARIO,
                "quick": s == 0.5,
            }
        )
    rows.append(
        {
            "id": "jitter_5ms",
            "group": "jitter",
            "factor": 5.0,
            "label": "+-5 ms execution jitter",
            "scenario": scenario_variant(ABLATION_SCENARIO, "+jitter5", [{"at": 0, "rates": {"scale": 1.0, "jitter_ms": 5}}]),
            "quick": False,
        }
    )
    for group, factors in GAIN_SCALES.items():
        for f in factors:
            if f == 1.0:
                continue  # the baseline is rates_x1 (same scenario, same gains)
            rows.append(
                {
                    "id": f"{group}_x{f:g}",
                    "group": group,
                    "factor": f,
                    "label": f"{group} x{f:g}",
                    "scenario": ABLATION_SCENARIO,
                    "overrides": _scaled(GAIN_GROUP_KEYS[group], f),
                    "controllers": GROUP_CONTROLLERS.get(group, CONTROLLERS),
                    "quick": False,
                }
            )
    for r in rows:
        r.setdefault("controllers", CONTROLLERS)
        r.update(section="ablation", seeds="ablation", gain_sets=("paper",), metrics=ABLATION_METRICS)
    return rows


ABLATION_ROWS = _ablation_rows()

# ---- DA's integral gain lambda: does the ranking depend on it? -----------------------------------
DA_LAMBDAS = [30.0, 60.0, 120.0, 240.0, 400.0]
DA_LAMBDA_TARGETS = [
    ("hover_gripper", _m("rmse_z", "phase:hover:0:rmse_z", "hover z RMSE, with gripper")),
    ("hover_push", _m("peak_z", "event:push:0:peak_z", "push peak z")),
    ("grasp_centre", _m("attach_peak_z", "event:grasp:0:peak_z", "0.7 kg grasp: peak abs(e_z)")),
]
DA_LAMBDA_ROWS: list[dict[str, Any]] = [
    {
        "section": "da_lambda",
        "id": f"{sc}@lambda{lam:g}",
        "label": f"{metric['label']}, DA lambda_z = {lam:g}",
        "scenario": sc,
        "lambda": lam,
        "target": sc,
        "overrides": {"da.lambda_z": lam},
        "controllers": ("da",),
        "gain_sets": ("paper",),
        "seeds": "ablation",
        "quick": sc == "hover_push" and lam == 240.0,
        "metrics": [metric, _m("chatter_thrust", "run:chatter_thrust_pct", "thrust chatter", "%")],
    }
    for sc, metric in DA_LAMBDA_TARGETS
    for lam in DA_LAMBDAS
]

ALL_ROWS: list[dict[str, Any]] = TABLE_ROWS + PAYLOAD_ROWS + THL_ROWS + ABLATION_ROWS + DA_LAMBDA_ROWS

# ---- figures like the paper's: thrust and e_z per controller ---------------------------------
PLOTS: list[dict[str, Any]] = [
    {
        "file": "push.png",
        "row": "hover_push",
        "title": "15 N push for 0.3 s in hover",
        "panels": ["thrust", "e_z"],
        "align": "push",
    },
    {
        "file": "fan.png",
        "row": "thl_open_fan",
        "title": "Take-off, hover and landing under the fan",
        "panels": ["thrust", "e_z", "e_x"],
        "align": None,
    },
    {
        "file": "grasp_centre.png",
        "row": "grasp_centre",
        "title": "0.7 kg grasp at the centre",
        "panels": ["thrust", "e_z"],
        "align": "grasp",
    },
    {
        "file": "grasp_heavy.png",
        "row": "grasp_heavy",
        "title": "1.2 kg grasp at the centre",
        "panels": ["thrust", "e_z"],
        "align": "grasp",
    },
    {
        "file": "grasp_offcentre.png",
        "row": "grasp_offcentre_3",
        "title": "Off-centre setting 3 (0.25 kg in the jaw, 1.0 m ahead)",
        "panels": ["thrust", "e_z", "e_x"],
        "align": "grasp",
    },
]
#: the two estimators through a grasp: TMAF's Gamma against PX4's hover thrust estimate 100 h
#: (both in the diagnostics' gamma), the thrust that flew, and e_z
PLOTS += [
    {
        "file": f"hte_{row}.png",
        "row": row,
        "title": f"{title}: TMAF's Gamma against PX4's hover thrust estimate",
        "panels": ["gamma", "thrust", "e_z"],
        "align": "grasp",
        "controllers": ("tmdc", "px4-hte"),
    }
    for row, title in (("grasp_centre", "0.7 kg grasp at the centre"), ("grasp_heavy", "1.2 kg grasp at the centre"))
]
PLOT_WINDOW = (-4.0, 16.0)  # s around the aligning event
PLOT_SEED = 0


# ---- what a user configures from the vehicle file: the model-based laws' airframe model --------
def model_overrides(controller: str, scenario: str | dict[str, Any]) -> dict[str, float]:
    """DA's mu and MI's mass / max thrust for the airframe a row flies (payloads stay unknown).

    The defaults describe the vehicle with its gripper (3.4 kg, 64 N); a user flying the bare
    frame would weigh it and set 2.5 kg (MI) and mu = 2.5 kg / 64 N (DA). PX4-HTE gets what a
    PX4 user sets for the airframe, MPC_THR_HOVER = its hover thrust (the estimator's start and
    the centre of its range; 0.38 on the bare frame, PX4's default 0.5 is the gripper vehicle's
    0.52 rounded). TMDC and TMAF+GT need no model, so they get nothing. Values are rounded to the gains' slider steps; only
    values that differ from the defaults are returned.
    """
    if controller not in ("da", "mi", "px4-hte"):
        return {}

    sc = scenario_from_mapping(copy.deepcopy(scenario), "<model>") if isinstance(scenario, dict) else load_scenario(scenario)
    veh = load_vehicle(sc.vehicle or DEFAULT_VEHICLE)
    if controller == "mi":
        want = {"mi.mass": veh.mass, "mi.thrust_max": veh.max_total_thrust}
    elif controller == "da":
        want = {"da.mu": 100.0 * veh.mass / veh.max_total_thrust}
    else:
        want = {"px4.mpc_thr_hover": veh.hover_thrust_pct / 100.0}
    g = Gains()
    out = {}
    for k, v in want.items():
        step = spec(k).step or 0.0
        v = round(round(v / step) * step, 10) if step else float(v)
        if v != g.get(k):
            out[k] = v
    return out


def rows_for(quick: bool) -> list[dict[str, Any]]:
    """The rows a run flies (quick: only the rows marked quick)."""
    return [r for r in ALL_ROWS if r.get("quick")] if quick else list(ALL_ROWS)


def row_seeds(row: dict[str, Any], quick: bool) -> list[int]:
    return SEEDS["quick"] if quick else SEEDS[row["seeds"]]


def row_gain_sets(row: dict[str, Any], quick: bool) -> tuple[str, ...]:
    return tuple(row.get("quick_gain_sets", row["gain_sets"])) if quick else tuple(row["gain_sets"])
