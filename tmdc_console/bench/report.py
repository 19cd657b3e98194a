"""From result rows to the benchmark's outputs: cells with per-seed values, markdown, JSON, figures.

A *cell* is one metric of one row for one controller and one gain set: the per-seed values
(None where the metric does not exist, e.g. after a crash), which seeds crashed, and the mean
and sample standard deviation over the seeds that did not crash. Nothing is dropped silently:
crashes and errors are counted in every cell and listed in the report.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ..flights.case import crashed, metric_value
from .experiments import CONTROLLERS, DERIVED, LABELS, PLOT_SEED, PLOT_WINDOW, PLOTS, model_overrides

FAIL = "crash"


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


# ---- markdown ---------------------------------------------------------------------------------------
def fmt(v: float | None, unit: str = "m") -> str:
    if v is None:
        return "-"
    if unit == "m":
        return f"{v:.3f}"
    if unit == "%":
        return f"{v:.2f}" if abs(v) < 10 else f"{v:.1f}"
    if unit in ("s", "deg"):
        return f"{v:.2f}"
    return f"{v:.3g}"


def fmt_cell(c: Mapping[str, Any] | None, unit: str, std: bool = True) -> str:
    """``mean ±std``, with ``[k crash]`` when seeds crashed and ``n=`` when values are missing."""
    if c is None:
        return "n/a"
    total = len(c.get("values", [])) or (c["n"] + c["n_crashed"])
    s = fmt(c["mean"], unit)
    if std and c.get("std") is not None and c["n"] > 1:
        s += f" ±{fmt(c['std'], unit)}"
    if c.get("n_crashed"):
        s += f" [{c['n_crashed']}/{total} {FAIL}]"
    miss = c.get("n_missing", 0)
    if miss:
        s += f" [{miss}/{total} no value]"
    return s


def _paper_ref(v: Any) -> str:
    if v is None:
        return ""
    return str(v) if isinstance(v, str) else f"{v:.2f}"


def md_section(
    res_rows: Sequence[Mapping[str, Any]], section: str, gain_sets: Sequence[str], with_paper: bool, std: bool = True
) -> str:
    """A markdown table of one section: a line per (row, metric), a column per controller and gain set."""
    head = ["experiment"]
    if with_paper:
        head += ["paper TMDC", "paper DA", "paper GT"]
    cols = [(c, gs) for c in CONTROLLERS for gs in gain_sets]
    head += [f"{LABELS[c]}{'' if len(gain_sets) == 1 else ' ' + gs}" for c, gs in cols]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for r in res_rows:
        if r["section"] != section:
            continue
        for m in r["metrics"]:
            label = m["label"] if section == "table" else f"{r['label']}: {m['label']}"
            cells = [f"{label} ({m['unit']})"]
            if with_paper:
                cells += [_paper_ref(m["paper"].get(k)) for k in ("tmdc", "da", "tmaf-gt")]
            cells += [fmt_cell(m["cells"].get(c, {}).get(gs), m["unit"], std) for c, gs in cols]
            lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def md_derived(lines_: Sequence[Mapping[str, Any]], gain_sets: Sequence[str]) -> str:
    out = []
    for d in lines_:
        cells = [f"**{d['label']}** ({d['unit']})"]
        cells += [_paper_ref(d["paper"].get(k)) for k in ("tmdc", "da", "tmaf-gt")]
        for c in CONTROLLERS:
            for gs in gain_sets:
                cc = d["cells"].get(c, {}).get(gs)
                s = "n/a" if cc is None else fmt(cc["mean"], d["unit"])
                if cc is not None and cc["n_crashed"]:
                    s += f" [{cc['n_crashed']} {FAIL}]"
                cells.append(s)
        out.append("| " + " | ".join(cells) + " |")
    return "\n".join(out)


def md_ablation(res_rows: Sequence[Mapping[str, Any]]) -> str:
    """One table per metric: a line per variant, a column per controller (paper gains)."""
    abl = [r for r in res_rows if r["section"] == "ablation"]
    if not abl:
        return "_no ablations in this run_"
    parts = []
    for mi, met in enumerate(abl[0]["metrics"]):
        head = ["variant (paper gains)", *[LABELS[c] for c in CONTROLLERS]]
        lines = [f"**{met['label']}** ({met['unit']})", "", "| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
        for r in abl:
            m = r["metrics"][mi]
            lines.append(
                "| "
                + " | ".join([r["label"], *[fmt_cell(m["cells"].get(c, {}).get("paper"), m["unit"]) for c in CONTROLLERS]])
                + " |"
            )
        parts.append("\n".join(lines))
    return "\n\n".join(parts)


def md_lambda(rank: Mapping[str, Any]) -> str:
    rows = rank.get("da_lambda", [])
    if not rows:
        return "_no lambda sweep in this run_"
    lines = [
        "| target | DA lambda_z | DA | TMDC (same seeds) | DA better? | DA thrust chatter (%) |",
        "|---|---|---|---|---|---|",
    ]
    for e in rows:
        better = "-" if e["da_better"] is None else ("yes" if e["da_better"] else "no")
        crash = f" [{e['da_crashed']} {FAIL}]" if e.get("da_crashed") else ""
        lines.append(
            f"| {e['target']} {e['metric']} | {e['lambda']:g} | {fmt(e['da'])}{crash} | {fmt(e['tmdc_same_seeds'])} | {better} | {fmt(e['da_chatter_thrust_pct'], '%')} |"
        )
    return "\n".join(lines)


def md_rates(rank: Mapping[str, Any]) -> str:
    rows = rank.get("rates", [])
    if not rows:
        return ""
    lines = ["| variant | push peak z: best -> worst | hover z RMSE: best -> worst |", "|---|---|---|"]

    def order(e: Mapping[str, Any], k: str) -> str:
        vals = e[k]["values"]
        return " < ".join(
            f"{LABELS[c]} {fmt(vals[c])}" if vals[c] is not None else f"{LABELS[c]} ({FAIL})" for c in e[k]["order"]
        )

    for e in rows:
        label = "+-5 ms jitter" if e["id"].startswith("jitter") else f"rates x{e['factor']:g}"
        lines.append(f"| {label} | {order(e, 'push_peak_z')} | {order(e, 'hover_rmse_z')} |")
    return "\n".join(lines)


def md_gains(gains_table: Sequence[Mapping[str, Any]]) -> str:
    head = ["gain", "paper", *[f"tuned {LABELS[c]}" for c in CONTROLLERS]]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for g in gains_table:
        vals = [("-" if g["tuned"].get(c) is None else f"{g['tuned'][c]:g}") for c in CONTROLLERS]
        lines.append("| " + " | ".join([f"`{g['key']}`", f"{g['paper']:g}", *vals]) + " |")
    return "\n".join(lines)


def md_tuning(tuning: Mapping[str, Any]) -> str:
    lines = [
        "| controller | trials x seeds | objective, paper gains (m) | objective, tuned (m) | tuned feasible | paper gains feasible | best trial | chatter thrust % / tilt deg (tuned) |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for c in CONTROLLERS:
        t = tuning.get(c)
        if not t:
            continue
        if "trials" not in t:
            m = t.get("meta", {})
            lines.append(
                f"| {LABELS[c]} | {m.get('budget_trials', '?')} x {len(m.get('tuning_seeds', []))} | {fmt(m.get('score_paper_gains_m'))} | "
                f"{fmt(m.get('score_tuned_m'))} | {m.get('feasible')} | {m.get('paper_gains_feasible')} | {m.get('best_trial')} | (shipped profile) |"
            )
            continue
        b, p = t["trials"][t["best"]], t["trials"][0]
        d = b["details"]
        lines.append(
            f"| {LABELS[c]} | {t['budget']} x {len(t['seeds'])} | {fmt(p['score'])} | {fmt(b['score'])} | {b['feasible']} | {p['feasible']} | "
            f"{t['best']} | {fmt(d.get('chatter_thrust_pct'), '%')} / {fmt(d.get('chatter_tilt_deg'), 'deg')} |"
        )
    return "\n".join(lines)


def write_markdown(doc: Mapping[str, Any], path: Path) -> Path:
    """results.md: every table of the run, its provenance and its cost."""
    meta, res, rank = doc["meta"], doc["rows"], doc["rankings"]
    gs = tuple(meta["gain_sets"])
    seeds = meta["seeds"]
    txt = [
        f"# TMDC Console benchmark{' (quick smoke run)' if meta['quick'] else ''}",
        "",
        f"tmdc-console {meta['version']}, commit `{meta['git_commit']}`, {meta['date_utc']}; {meta['runs']} runs "
        f"({meta['unique_runs']} distinct) on {meta['workers']} workers in {meta['wall_s'] / 60:.1f} min wall "
        f"({meta['cpu_s'] / 60:.1f} CPU-min; {meta['sim_s'] / 3600:.1f} simulated hours); "
        f"{meta['n_failures']} crashed or failed runs (listed at the end).",
        "",
        "Cells are mean ±sample std over the seeds that did not crash; `[k/N crash]` counts crashed seeds; "
        "`[k/N no value]` counts seeds that flew but never produced the metric (a hover that never came within 2 cm "
        "of z*, so its window never opened; a recovery that did not happen before the next event or the phase end); "
        "`paper` = the paper's gains (and the documented DA/MI/GT defaults), `tuned` = the equal-budget profiles in "
        f"`sim/profiles/tuned_*.yaml`. Evaluation seeds: table and payloads {seeds['main']}, take-off/hover/land "
        f"{seeds['thl']}, ablations {seeds['ablation']}; tuning seeds {seeds['tuning']} (held out). Lengths in m.",
        "",
        "## The paper's results table",
        "",
        md_section(res, "table", gs, with_paper=True),
        md_derived(doc["derived"], gs),
        "",
        "## Payloads: attach and release",
        "",
        md_section(res, "payload", gs, with_paper=False),
        "",
        "## Take-off, hover and landing per workspace",
        "",
        md_section(res, "thl", gs, with_paper=True),
        "",
        "## Ablations (hover with a 15 N push, paper gains)",
        "",
        md_ablation(res),
        "",
        "### Ranking against the loop rates",
        "",
        md_rates(rank),
        "",
        "## DA's integral gain lambda against TMDC (paper gains otherwise)",
        "",
        md_lambda(rank),
        "",
        "## Gains: the paper's and the tuned ones",
        "",
        md_gains(doc["gains"]["table"]),
        "",
        "## Tuning",
        "",
        f"Objective: {doc['gains']['objective']}.",
        "",
        md_tuning(doc["tuning"]),
        "",
        "## Crashed or failed runs",
        "",
    ]
    fl = doc["failures"]
    if not fl:
        txt.append("None.")
    else:
        txt += ["| row | controller | gains | seed | what |", "|---|---|---|---|---|"]
        txt += [
            f"| {f['row']} | {LABELS.get(f['controller'], f['controller'])} | {f['gain_set']} | {f['seed']} | {f['why']} |"
            for f in fl
        ]
    path.write_text("\n".join(txt) + "\n", encoding="utf-8")
    return path


def write_json(doc: Mapping[str, Any], path: Path) -> Path:
    path.write_text(json.dumps(doc, indent=1, default=_json_default) + "\n", encoding="utf-8")
    return path


def _json_default(o: Any) -> Any:
    if isinstance(o, np.generic):
        return o.item()
    if isinstance(o, tuple):
        return list(o)
    if isinstance(o, Path):
        return str(o)
    raise TypeError(f"not JSON serialisable: {type(o).__name__}")


# ---- figures ---------------------------------------------------------------------------------------
COLOURS = {"tmdc": "tab:blue", "da": "tab:orange", "mi": "tab:green", "tmaf-gt": "tab:red"}


def plot_traces(traces: Mapping[tuple[str, str, str], Mapping[str, Any]], out_dir: Path, gain_sets: Sequence[str]) -> list[Path]:
    """The paper-like figures: thrust and e_z (and e_x) per controller, a column per gain set.

    traces: (row id, controller, gain set) -> kept trace of seed :data:`PLOT_SEED`.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    paths = []
    for p in PLOTS:
        have = {k: v for k, v in traces.items() if k[0] == p["row"]}
        if not have:
            continue
        sets = [g for g in gain_sets if any(k[2] == g for k in have)]
        nr, nc = len(p["panels"]), len(sets)
        fig, axes = plt.subplots(nr, nc, figsize=(6.2 * nc, 2.3 * nr + 0.6), sharex=True, squeeze=False, constrained_layout=True)
        for ci, gs in enumerate(sets):
            for ctrl in CONTROLLERS:
                tr = have.get((p["row"], ctrl, gs))
                if tr is None:
                    continue
                t0 = _align_time(tr, p.get("align"))
                t = tr["t"] - t0
                sel = (t >= PLOT_WINDOW[0]) & (t <= PLOT_WINDOW[1]) if p.get("align") else slice(None)
                for ri, panel in enumerate(p["panels"]):
                    ax = axes[ri][ci]
                    ax.plot(t[sel], tr[panel][sel], lw=0.9, color=COLOURS[ctrl], label=LABELS[ctrl], alpha=0.9)
                    if p.get("align"):
                        for t_ev, _kind in tr["events"]:
                            if PLOT_WINDOW[0] <= t_ev - t0 <= PLOT_WINDOW[1]:
                                ax.axvline(t_ev - t0, color=COLOURS[ctrl], lw=0.6, ls=":", alpha=0.8)
            for ri, panel in enumerate(p["panels"]):
                ax = axes[ri][ci]
                ax.set_ylabel({"thrust": "thrust (%)", "e_z": "e_z = z - z* (m)", "e_x": "e_x = x - x* (m)"}[panel])
                ax.grid(alpha=0.3)
                if panel != "thrust":
                    ax.axhline(0.0, color="k", lw=0.6)
            axes[0][ci].set_title(f"{'paper gains' if gs == 'paper' else 'tuned gains (equal budget)'}")
            axes[-1][ci].set_xlabel(f"time after the first {p['align']} (s)" if p.get("align") else "time (s)")
        axes[0][0].legend(loc="best", fontsize=8, ncol=2)
        fig.suptitle(f"{p['title']} (seed {PLOT_SEED}; events dotted)")
        path = out_dir / p["file"]
        fig.savefig(path, dpi=72)
        plt.close(fig)
        paths.append(path)
    return paths


def _align_time(tr: Mapping[str, Any], kind: str | None) -> float:
    """Time of the first event of ``kind`` (0 when None or absent)."""
    if not kind:
        return 0.0
    return next((float(t) for t, k in tr["events"] if k == kind), 0.0)


def plot_ablations(res_rows: Sequence[Mapping[str, Any]], rank: Mapping[str, Any], out_dir: Path) -> Path | None:
    """Push peak z against each ablated factor, per controller; DA's lambda sweep beside them."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    abl = [r for r in res_rows if r["section"] == "ablation"]
    if not abl:
        return None
    base = next((r for r in abl if r["group"] == "rates" and r["factor"] == 1.0), None)
    groups = ["rates", "alpha", "beta", "pid_p", "pid_v"]
    fig, axes = plt.subplots(2, 3, figsize=(13, 7), constrained_layout=True)
    axes = axes.ravel()
    for gi, grp in enumerate(groups):
        ax = axes[gi]
        rows = [r for r in abl if r["group"] == grp] + ([base] if base is not None and grp != "rates" else [])
        rows.sort(key=lambda r: r["factor"])
        allowed = {c for r in abl if r["group"] == grp for c in r["controllers"]}
        for ctrl in CONTROLLERS:
            if ctrl not in allowed:
                continue
            xs, ys, xc = [], [], []
            for r in rows:
                if ctrl not in r["controllers"]:
                    continue
                c = r["metrics"][1]["cells"].get(ctrl, {}).get("paper")
                if c is None:
                    continue
                if c["n_crashed"]:
                    xc.append(r["factor"])
                if c["mean"] is not None and not c["n_crashed"]:
                    xs.append(r["factor"])
                    ys.append(c["mean"])
            if xs:
                ax.plot(xs, ys, "o-", color=COLOURS[ctrl], label=LABELS[ctrl], ms=4)
            if xc:
                ax.plot(xc, [ax.get_ylim()[1]] * len(xc), "x", color=COLOURS[ctrl], ms=9, mew=2)
        if grp == "rates":
            jit = next((r for r in abl if r["group"] == "jitter"), None)
            if jit is not None:
                for ctrl in CONTROLLERS:
                    c = jit["metrics"][1]["cells"].get(ctrl, {}).get("paper")
                    if c is not None and c["mean"] is not None:
                        ax.plot([1.0], [c["mean"]], "s", mfc="none", color=COLOURS[ctrl], ms=9)
            ax.set_title("loop rates (squares: +-5 ms jitter at x1)")
        else:
            ax.set_title(f"{grp} gains scaled")
        ax.set_xlabel("factor")
        ax.set_ylabel("push peak |e_z| (m)")
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=8)
    ax = axes[5]
    for target, style in (("hover_push", "o-"), ("grasp_centre", "s-"), ("hover_gripper", "^-")):
        pts = [e for e in rank.get("da_lambda", []) if e["target"] == target]
        if not pts:
            continue
        pts.sort(key=lambda e: e["lambda"])
        xs = [e["lambda"] for e in pts if e["da"] is not None]
        ax.plot(xs, [e["da"] for e in pts if e["da"] is not None], style, color=COLOURS["da"], label=f"DA {target}", ms=4)
        tm = next((e["tmdc_same_seeds"] for e in pts if e["tmdc_same_seeds"] is not None), None)
        if tm is not None:
            ax.axhline(tm, color=COLOURS["tmdc"], lw=1, ls="--")
    ax.set_xscale("log")
    lams = sorted({e["lambda"] for e in rank.get("da_lambda", [])})
    if lams:
        ax.set_xticks(lams)
        ax.set_xticklabels([f"{v:g}" for v in lams])
        ax.minorticks_off()
    ax.set_xlabel("DA lambda_z (%/(m/s))")
    ax.set_ylabel("m (dashed: TMDC, paper gains)")
    ax.set_title("DA lambda sweep")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    path = out_dir / "ablations.png"
    fig.savefig(path, dpi=72)
    plt.close(fig)
    return path


def plot_summary(res_rows: Sequence[Mapping[str, Any]], out_dir: Path, gain_sets: Sequence[str]) -> Path | None:
    """Bars of the results table: every controller, paper gains solid, tuned hatched; the paper's flights as marks."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    lines = [(r, m) for r in res_rows if r["section"] == "table" for m in r["metrics"] if m["unit"] == "m"]
    if not lines:
        return None
    fig, ax = plt.subplots(figsize=(12, 4.6), constrained_layout=True)
    width = 0.8 / (len(CONTROLLERS) * len(gain_sets))
    for li, (_r, m) in enumerate(lines):
        k = 0
        for ctrl in CONTROLLERS:
            for gs in gain_sets:
                c = m["cells"].get(ctrl, {}).get(gs)
                x = li - 0.4 + (k + 0.5) * width
                k += 1
                if c is None or c["mean"] is None:
                    continue
                ax.bar(
                    x,
                    c["mean"],
                    width,
                    color=COLOURS[ctrl],
                    hatch="//" if gs == "tuned" else None,
                    edgecolor="k" if c["n_crashed"] else COLOURS[ctrl],
                    alpha=0.55 if gs == "tuned" else 0.95,
                    label=f"{LABELS[ctrl]} {gs}" if li == 0 else None,
                )
        for key, mk in (("tmdc", "*"), ("da", "D")):
            v = m["paper"].get(key)
            if isinstance(v, (int, float)):
                ax.plot(li, v, mk, color="k", ms=9, label=f"paper flights: {LABELS[key]}" if li == 0 else None)
    ax.set_xticks(range(len(lines)))
    ax.set_xticklabels([m["label"].replace(", ", ",\n") for _, m in lines], fontsize=8)
    ax.set_ylabel("m")
    ax.set_yscale("log")
    ax.grid(alpha=0.3, axis="y")
    ax.legend(fontsize=7, ncol=3)
    ax.set_title("Results table: simulation (bars) against the paper's real flights (black marks)")
    path = out_dir / "summary.png"
    fig.savefig(path, dpi=72)
    plt.close(fig)
    return path


def plot_tuning(tuning: Mapping[str, Any], out_dir: Path) -> Path | None:
    """The objective of every trial per controller: filled = feasible, hollow = infeasible."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    have = {c: t for c, t in tuning.items() if t and "trials" in t}
    if not have:
        return None
    fig, ax = plt.subplots(figsize=(9, 4), constrained_layout=True)
    for c, t in have.items():
        xs = [tr["index"] for tr in t["trials"]]
        ys = [tr["score"] if tr["score"] is not None else math.nan for tr in t["trials"]]
        feas = [tr["feasible"] for tr in t["trials"]]
        ax.scatter(
            [x for x, f in zip(xs, feas, strict=True) if f],
            [y for y, f in zip(ys, feas, strict=True) if f],
            color=COLOURS[c],
            s=22,
        )
        ax.scatter(
            [x for x, f in zip(xs, feas, strict=True) if not f],
            [y for y, f in zip(ys, feas, strict=True) if not f],
            facecolors="none",
            edgecolors=COLOURS[c],
            s=22,
        )
        best, run = [], math.inf
        for tr in t["trials"]:
            if tr["feasible"] and tr["score"] is not None:
                run = min(run, tr["score"])
            best.append(run if math.isfinite(run) else math.nan)
        ax.plot(xs, best, color=COLOURS[c], label=LABELS[c])
    ax.set_yscale("log")
    ax.set_xlabel("trial (0 = paper gains)")
    ax.set_ylabel("3-D hover RMSE on the tuning flight (m)")
    ax.set_title("Tuning: every trial (hollow = chatter limit broken or crashed), line = best feasible so far")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    path = out_dir / "tuning.png"
    fig.savefig(path, dpi=72)
    plt.close(fig)
    return path
