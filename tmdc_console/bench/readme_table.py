"""The benchmark page's tables (``docs/benchmark.md``), generated from a results document (``results.json``).

    python -m tmdc_console.bench.readme_table sim/bench/results.json

prints the tables the page quotes -- the paper's results table beside the simulation's
(paper gains / tuned gains per controller), the payload and take-off/hover/land summaries,
the gains side by side, DA's lambda sweep, the ranking against the loop rates and the run's
cost -- so a reader can regenerate them from the committed JSON, or from a rerun, and compare.
"""

from __future__ import annotations

import json
import sys
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from .experiments import LABELS, doc_controllers
from .markdown import FAIL, fmt, md_gains, md_lambda, md_rates, md_tuning, paper_ref


def _pair(cells: Mapping[str, Any], ctrl: str, unit: str) -> str:
    """``paper-gains / tuned`` means, with the counts of crashed seeds and of seeds without a value."""
    parts = []
    for gs in ("paper", "tuned"):
        c = cells.get(ctrl, {}).get(gs)
        if c is None:
            continue
        # one bracket for both counts: "[7 crash] [3 no value]" would be a Markdown reference link
        counts = []
        if c.get("n_crashed"):
            counts.append(f"{c['n_crashed']} {FAIL}")
        if c.get("n_missing"):
            counts.append(f"{c['n_missing']} no value")
        parts.append(fmt(c["mean"], unit) + (f" [{', '.join(counts)}]" if counts else ""))
    return " / ".join(parts) if parts else "n/a"


def headline_table(doc: Mapping[str, Any]) -> str:
    """The paper's results table beside the simulation's: each cell is paper gains / tuned gains."""
    ctrls = doc_controllers(doc)
    head = [
        "experiment",
        "paper: TMDC",
        "DA",
        "GT",
        *[f"sim: {LABELS[c]}" if i == 0 else LABELS[c] for i, c in enumerate(ctrls)],
    ]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for r in doc["rows"]:
        if r["section"] != "table":
            continue
        for m in r["metrics"]:
            if not m["paper"] and m["unit"] == "m":
                continue
            if m["unit"] != "m" and m["id"] != "chatter_thrust":
                continue
            cells = [f"{m['label']} ({m['unit']})", *[paper_ref(m["paper"].get(k)) for k in ("tmdc", "da", "tmaf-gt")]]
            cells += [_pair(m["cells"], c, m["unit"]) for c in ctrls]
            lines.append("| " + " | ".join(cells) + " |")
    for d in doc.get("derived", []):
        cells = [f"{d['label']} ({d['unit']})", *[paper_ref(d["paper"].get(k)) for k in ("tmdc", "da", "tmaf-gt")]]
        cells += [_pair(d["cells"], c, d["unit"]) for c in ctrls]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def section_summary(doc: Mapping[str, Any], section: str, metric_ids: list[str]) -> str:
    """Chosen metrics of a section (payload, thl) as paper-gains / tuned per controller."""
    ctrls = doc_controllers(doc)
    head = ["row", "metric", *[LABELS[c] for c in ctrls]]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for r in doc["rows"]:
        if r["section"] != section:
            continue
        for m in r["metrics"]:
            if m["id"] not in metric_ids:
                continue
            lines.append(
                "| "
                + " | ".join([r["label"], f"{m['label']} ({m['unit']})", *[_pair(m["cells"], c, m["unit"]) for c in ctrls]])
                + " |"
            )
    return "\n".join(lines)


def wide_table(doc: Mapping[str, Any], section: str, metric_ids: list[str], first: str) -> str:
    """One line per row of a section, one column per (metric, controller): paper / tuned."""
    rows = [r for r in doc["rows"] if r["section"] == section]
    labels = {m["id"]: m["label"] for r in rows for m in r["metrics"]}
    ctrls = doc_controllers(doc)
    head = [first, *[f"{LABELS[c]} {labels.get(mid, mid)}" for mid in metric_ids for c in ctrls]]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for r in rows:
        by = {m["id"]: m for m in r["metrics"]}
        cells = [r["label"]]
        for mid in metric_ids:
            m = by.get(mid)
            cells += [_pair(m["cells"], c, m["unit"]) if m else "n/a" for c in ctrls]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def cost_line(doc: Mapping[str, Any]) -> str:
    m = doc["meta"]
    return (
        f"{'Quick' if m['quick'] else 'Full'} run: {m['runs']} evaluation runs ({m['unique_runs']} distinct) + "
        f"{m.get('tuning_runs', 0)} tuning runs, {(m['sim_s'] + m.get('tuning_sim_s', 0.0)) / 3600:.1f} simulated hours, "
        f"{m['wall_s'] / 60:.1f} min wall on {m['workers']} worker processes ({m['cpu_s'] / 60:.1f} CPU-min; tuning "
        f"{m.get('tuning_wall_s', 0.0) / 60:.1f} min wall), commit `{m['git_commit']}`, {m['date_utc']} UTC."
    )


def readme_tables(doc: Mapping[str, Any]) -> str:
    """Every generated table of the benchmark page, in order (``docs/benchmark.md`` quotes this verbatim;
    every other metric is in ``results.md``)."""
    parts = [
        "### The paper's table beside the simulation",
        "",
        "Cells: mean over seeds 0-4, **paper gains / tuned gains**; lengths in m.",
        "",
        headline_table(doc),
        "",
        "### Payloads: the peak after each grasp (paper gains / tuned, m, seeds 0-4)",
        "",
        wide_table(doc, "payload", ["attach_peak_z", "attach_peak_xy"], "payload"),
        "",
        "### Take-off, hover and landing per workspace (paper gains / tuned, RMSE in m, seeds 0-9)",
        "",
        wide_table(doc, "thl", ["hover_z", "hover_x", "land_x"], "workspace"),
        "",
        "### Gains: the paper's and the tuned ones",
        "",
        md_gains(doc["gains"]["table"], doc_controllers(doc)),
        "",
        md_tuning(doc["tuning"]),
        "",
        "### DA's lambda_z against TMDC (paper gains otherwise, 3 seeds)",
        "",
        md_lambda(doc["rankings"]),
        "",
        "### Ranking against the loop rates (paper gains, hover with a 15 N push, 3 seeds)",
        "",
        md_rates(doc["rankings"]),
        "",
        cost_line(doc),
        "",
    ]
    return "\n".join(parts)


def main(argv: list[str] | None = None) -> int:
    args = sys.argv[1:] if argv is None else argv
    path = Path(args[0]) if args else Path(__file__).resolve().parents[2] / "sim" / "bench" / "results.json"
    sys.stdout.write(readme_tables(json.loads(path.read_text(encoding="utf-8"))))
    return 0


if __name__ == "__main__":
    sys.exit(main())
