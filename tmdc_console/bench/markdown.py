"""The benchmark's markdown: results.md (every table of a run, its provenance and its cost) and
the formatting the benchmark page's tables share (:mod:`.readme_table`)."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from .experiments import CONTROLLERS, LABELS

FAIL = "crash"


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


def paper_ref(v: Any) -> str:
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
                cells += [paper_ref(m["paper"].get(k)) for k in ("tmdc", "da", "tmaf-gt")]
            cells += [fmt_cell(m["cells"].get(c, {}).get(gs), m["unit"], std) for c, gs in cols]
            lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def md_derived(lines_: Sequence[Mapping[str, Any]], gain_sets: Sequence[str]) -> str:
    out = []
    for d in lines_:
        cells = [f"**{d['label']}** ({d['unit']})"]
        cells += [paper_ref(d["paper"].get(k)) for k in ("tmdc", "da", "tmaf-gt")]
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


def md_gains(gains_table: Sequence[Mapping[str, Any]], controllers: Sequence[str] = CONTROLLERS) -> str:
    head = ["gain", "paper", *[f"tuned {LABELS[c]}" for c in controllers]]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for g in gains_table:
        vals = [("-" if g["tuned"].get(c) is None else f"{g['tuned'][c]:g}") for c in controllers]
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
