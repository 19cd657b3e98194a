"""From result rows to the benchmark's numbers: cells with per-seed values, derived lines,
failures and rankings (what results.json holds, before it is written).

A *cell* is one metric of one row for one controller and one gain set: the per-seed values
(None where the metric does not exist, e.g. after a crash), which seeds crashed, and the mean
and sample standard deviation over the seeds that did not crash. Nothing is dropped silently:
crashes and errors are counted in every cell and listed in the report.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from ..flights.case import crashed, metric_value
from .experiments import CONTROLLERS, DERIVED, model_overrides


# ---- cells ------------------------------------------------------------------------------------------
def cell_stats(values: Sequence[float | None], crashes: Sequence[bool]) -> dict[str, Any]:
    """Mean and sample std over the seeds that did not crash and have a value."""
    good = [v for v, c in zip(values, crashes, strict=True) if v is not None and not c]
    n = len(good)
    return {
        "mean": float(np.mean(good)) if n else None,
        "std": float(np.std(good, ddof=1)) if n > 1 else (0.0 if n == 1 else None),
        "min": float(np.min(good)) if n else None,
        "max": float(np.max(good)) if n else None,
        "n": n,
        "n_crashed": int(sum(bool(c) for c in crashes)),
        "n_missing": int(sum(1 for v, c in zip(values, crashes, strict=True) if v is None and not c)),
    }


def build_cells(row_spec: Mapping[str, Any], jobs: Sequence[Mapping[str, Any]], rows: Sequence[Mapping[str, Any]]) -> dict:
    """``{metric_id: {controller: {gain_set: cell}}}`` for one row of the experiment table."""
    mine = [(j, r) for j, r in zip(jobs, rows, strict=True) if j["row"] == row_spec["id"]]
    out: dict[str, Any] = {}
    for met in row_spec["metrics"]:
        per: dict[str, Any] = {}
        for j, r in mine:
            c = per.setdefault(j["controller"], {}).setdefault(
                j["gain_set"], {"seeds": [], "values": [], "crashed": [], "crash_reasons": []}
            )
            c["seeds"].append(j["seed"])
            c["values"].append(metric_value(r, met["path"]))
            c["crashed"].append(crashed(r))
            reason = None
            if not r.get("ok"):
                reason = "error: " + (r.get("error") or "").splitlines()[0]
            elif (r.get("metrics") or {}).get("crash"):
                cr = r["metrics"]["crash"]
                reason = f"{cr['reason']} at {cr['t']:.1f} s"
            c["crash_reasons"].append(reason)
        for ctrl in per.values():
            for c in ctrl.values():
                c.update(cell_stats(c["values"], c["crashed"]))
        out[met["id"]] = per
    return out


def derived_lines(result_rows: Sequence[Mapping[str, Any]]) -> list[dict[str, Any]]:
    """The declared derived lines (mean of other lines' means), per controller and gain set."""
    by = {(r["id"], m["id"]): m for r in result_rows for m in r["metrics"]}
    lines = []
    for d in DERIVED:
        cells: dict[str, Any] = {}
        for ctrl in CONTROLLERS:
            for gs in ("paper", "tuned"):
                parts, crashes = [], 0
                for ref in d["mean_of"]:
                    rid, mid = ref.split(".")
                    m = by.get((rid, mid))
                    c = (m or {}).get("cells", {}).get(ctrl, {}).get(gs) if m else None
                    if c is None:
                        parts = []
                        break
                    crashes += c["n_crashed"]
                    parts.append(c["mean"])
                if parts:
                    ok = [p for p in parts if p is not None]
                    mean = float(np.mean(ok)) if len(ok) == len(parts) else None
                    cells.setdefault(ctrl, {})[gs] = {"mean": mean, "std": None, "n": len(ok), "n_crashed": crashes}
        lines.append({**d, "cells": cells})
    return lines


def assemble(
    row_specs: Sequence[Mapping[str, Any]], jobs: Sequence[Mapping[str, Any]], rows: Sequence[Mapping[str, Any]]
) -> list[dict[str, Any]]:
    """The result rows of the JSON: each row spec with its metrics' cells filled in."""
    out = []
    for spec in row_specs:
        cells = build_cells(spec, jobs, rows)
        out.append(
            {
                "section": spec["section"],
                "id": spec["id"],
                "label": spec["label"],
                "scenario": spec["scenario"],
                "overrides": dict(spec.get("overrides") or {}),
                "model_overrides": {c: model_overrides(c, spec["scenario"]) for c in spec["controllers"]},
                "group": spec.get("group"),
                "factor": spec.get("factor"),
                "lambda": spec.get("lambda"),
                "controllers": list(spec["controllers"]),
                "metrics": [{**m, "cells": cells.get(m["id"], {})} for m in spec["metrics"]],
            }
        )
    return out


def failures(jobs: Sequence[Mapping[str, Any]], rows: Sequence[Mapping[str, Any]]) -> list[dict[str, Any]]:
    """Every crashed or failed run: row, controller, gain set, seed and why."""
    out = []
    for j, r in zip(jobs, rows, strict=True):
        if not crashed(r):
            continue
        if not r.get("ok"):
            why = "error: " + (r.get("error") or "").splitlines()[0]
        else:
            cr = r["metrics"]["crash"]
            why = f"{cr['reason']} at {cr['t']:.1f} s"
        out.append({"row": j["row"], "controller": j["controller"], "gain_set": j["gain_set"], "seed": j["seed"], "why": why})
    return out


# ---- rankings ---------------------------------------------------------------------------------------
def _cell(res_rows: Sequence[Mapping[str, Any]], rid: str, mid: str, ctrl: str, gs: str = "paper") -> dict | None:
    for r in res_rows:
        if r["id"] == rid:
            for m in r["metrics"]:
                if m["id"] == mid:
                    return m["cells"].get(ctrl, {}).get(gs)
    return None


def _rank(vals: Mapping[str, float | None]) -> list[str]:
    """Controllers best (lowest) first; those without a value (all crashed) last."""
    return sorted(vals, key=lambda c: (vals[c] is None, vals[c] if vals[c] is not None else 0.0))


def rankings(res_rows: Sequence[Mapping[str, Any]]) -> dict[str, Any]:
    """Ranking of the controllers per loop-rate scale and, per DA lambda, DA against TMDC (same seeds)."""
    out: dict[str, Any] = {"rates": [], "da_lambda": []}
    for r in res_rows:
        if r["section"] == "ablation" and r["group"] in ("rates", "jitter"):
            entry = {"id": r["id"], "factor": r["factor"]}
            for mid in ("push_peak_z", "hover_rmse_z"):
                vals = {}
                for c in r["controllers"]:
                    cell = _cell(res_rows, r["id"], mid, c)
                    vals[c] = None if cell is None or cell["n_crashed"] else cell["mean"]
                entry[mid] = {"order": _rank(vals), "values": vals}
            out["rates"].append(entry)
    for r in res_rows:
        if r["section"] != "da_lambda":
            continue
        met = r["metrics"][0]
        da = met["cells"].get("da", {}).get("paper")
        ref_row = {
            "hover_gripper": ("hover_gripper", "rmse_z"),
            "hover_push": ("hover_push", "peak_z"),
            "grasp_centre": ("grasp_centre", "attach_peak_z"),
        }[r["scenario"]]
        tm = _cell(res_rows, ref_row[0], ref_row[1], "tmdc")
        tm_mean = None
        if tm is not None and da is not None:
            # TMDC on exactly the seeds of the sweep
            vals = [v for s, v, c in zip(tm["seeds"], tm["values"], tm["crashed"], strict=True) if s in da["seeds"] and not c]
            tm_mean = float(np.mean(vals)) if vals and all(v is not None for v in vals) else None
        chat = r["metrics"][1]["cells"].get("da", {}).get("paper") if len(r["metrics"]) > 1 else None
        out["da_lambda"].append(
            {
                "target": r["scenario"],
                "metric": met["id"],
                "lambda": r["lambda"],
                "da": None if da is None else da["mean"],
                "da_crashed": None if da is None else da["n_crashed"],
                "tmdc_same_seeds": tm_mean,
                "da_better": None if da is None or da["mean"] is None or tm_mean is None else da["mean"] < tm_mean,
                "da_chatter_thrust_pct": None if chat is None else chat["mean"],
            }
        )
    return out
