"""TMDC against PX4-HTE on the grasps, where the two thrust estimators differ most.

    python -m tmdc_console.bench.hte_grasp [--seeds 0 1 2] [--out sim/bench/hte] [--workers 2]

Flies the benchmark's payload scenarios (the 0.7 kg centre grasp, the 1.2 kg heavy one and the
0.25 kg off-centre load in the jaw) with both controllers at the paper's gains / PX4's defaults
(MPC_THR_HOVER set to the airframe's hover thrust, as the benchmark sets it),
on the evaluation seeds given, and reports for each grasp and release the peak |e_z| (m) and
the time until e_z stays within 2 cm (s) -- the benchmark's own metrics -- and, for each
estimator, how far it has come 1, 3 and 10 s after the grasp: (estimate - before) / (thrust the
payload needs - before), where the estimate is TMAF's Gamma for TMDC and PX4's hover thrust
estimate 100 h for PX4-HTE (both are the diagnostics' gamma). Writes ``hte_grasp.json``,
``hte_grasp.md`` and ``hte_grasp_<row>.png`` (Gamma and h through the grasp and the release,
seed 0) to ``--out``.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ..flights.case import Case, crashed, metric_value
from ..flights.pool import run_cases
from .experiments import LABELS, model_overrides

ROWS: tuple[tuple[str, str], ...] = (
    ("grasp_centre", "0.7 kg at the centre"),
    ("grasp_heavy", "1.2 kg at the centre"),
    ("grasp_offcentre_3", "0.25 kg in the jaw, 1.0 m ahead"),
)
CONTROLLERS: tuple[str, str] = ("tmdc", "px4-hte")
METRICS: tuple[tuple[str, str, str], ...] = (
    ("grasp_peak_z", "event:grasp:0:peak_z", "m"),
    ("grasp_recovery_s", "event:grasp:0:recovery_z_s", "s"),
    ("release_peak_z", "event:release:0:peak_z", "m"),
    ("release_recovery_s", "event:release:0:recovery_z_s", "s"),
)
#: seconds after the grasp at which each estimator's progress is read
PROGRESS_AT: tuple[float, ...] = (1.0, 3.0, 10.0)
MIN_SPAN_PCT = 3.0  # %, the smallest change of hover thrust whose progress is reported
DEFAULT_OUT = Path(__file__).resolve().parents[2] / "sim" / "bench" / "hte"


def estimator_progress(trace: Mapping[str, Any], settled_pct: float | None) -> dict[str, float | None]:
    """How far the estimate (trace ``gamma``, %) has moved from its value 0.5 s before the first
    grasp toward ``settled_pct`` (the thrust that holds the payload, %), at each of
    :data:`PROGRESS_AT` seconds after it: 0 = not at all, 1 = all the way."""
    grasps = [t for t, kind in trace["events"] if kind == "grasp"]
    out: dict[str, float | None] = {f"progress_{s:g}s": None for s in PROGRESS_AT}
    if not grasps or settled_pct is None:
        return out
    t, g = np.asarray(trace["t"], dtype=float), np.asarray(trace["gamma"], dtype=float)
    t0 = grasps[0]
    before = float(g[min(np.searchsorted(t, t0 - 0.5), len(g) - 1)])
    span = settled_pct - before
    for s in PROGRESS_AT:
        k = int(np.searchsorted(t, t0 + s))
        # a load that barely changes the hover thrust (under MIN_SPAN_PCT) makes the ratio noise
        out[f"progress_{s:g}s"] = float((g[k] - before) / span) if k < len(g) and abs(span) >= MIN_SPAN_PCT else None
    return out


def summarise(values: Sequence[float | None]) -> dict[str, Any]:
    good = [v for v in values if v is not None and math.isfinite(v)]
    return {
        "mean": float(np.mean(good)) if good else None,
        "max": float(np.max(good)) if good else None,
        "n": len(values),
        "n_missing": len(values) - len(good),
    }


def run(seeds: Sequence[int], workers: int = 2, progress: bool = True) -> dict[str, Any]:
    """Fly every (row, controller, seed); return the results document."""
    cases = [
        Case(
            scenario=row,
            controller=c,
            seed=s,
            overrides=model_overrides(c, row),  # the bench's: MPC_THR_HOVER = the airframe's hover thrust
            keep_trace=(s == seeds[0]),
            tag=f"hte|{row}|{c}",
        )
        for row, _ in ROWS
        for c in CONTROLLERS
        for s in seeds
    ]
    t0 = time.perf_counter()
    rows = run_cases(cases, workers, progress=progress, desc=f"hte grasp ({len(cases)} runs)")
    wall = time.perf_counter() - t0
    doc: dict[str, Any] = {"seeds": list(seeds), "wall_s": wall, "runs": len(cases), "rows": {}, "traces": {}}
    for row, label in ROWS:
        entry: dict[str, Any] = {"label": label}
        for c in CONTROLLERS:
            mine = [(case, r) for case, r in zip(cases, rows, strict=True) if case.scenario == row and case.controller == c]
            cell: dict[str, Any] = {"crashed": sum(crashed(r) for _, r in mine)}
            for mid, path, _unit in METRICS:
                cell[mid] = summarise([metric_value(r, path) for _, r in mine])
            settled = [metric_value(r, "event:grasp:0:thrust_settled_pct") for _, r in mine]
            cell["thrust_settled_pct"] = summarise(settled)
            prog = [estimator_progress(r["trace"], st) for (case, r), st in zip(mine, settled, strict=True) if r.get("trace")]
            cell["estimator_seed0"] = prog[0] if prog else {}
            entry[c] = cell
            for _, r in mine:
                if r.get("trace"):
                    doc["traces"][f"{row}|{c}"] = {
                        k: (np.asarray(v).tolist() if k != "events" else v) for k, v in r["trace"].items()
                    }
        doc["rows"][row] = entry
    return doc


def _fmt(cell: Mapping[str, Any], unit: str) -> str:
    if cell["mean"] is None:
        return "n/a"
    s = f"{cell['mean']:.3f}" if unit == "m" else f"{cell['mean']:.2f}"
    return s + (f" [{cell['n_missing']}/{cell['n']} none]" if cell["n_missing"] else "")


def markdown(doc: Mapping[str, Any]) -> str:
    """The tables of docs/px4-hte.md: metrics per row and controller, and each estimator's progress."""
    head = ["payload", "controller", *[m[0] + f" ({m[2]})" for m in METRICS], "crashed"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for e in doc["rows"].values():
        for c in CONTROLLERS:
            cell = e[c]
            lines.append(
                "| "
                + " | ".join(
                    [e["label"], LABELS[c], *[_fmt(cell[m[0]], m[2]) for m in METRICS], f"{cell['crashed']}/{len(doc['seeds'])}"]
                )
                + " |"
            )
    lines += ["", "| payload | estimator | " + " | ".join(f"after {s:g} s" for s in PROGRESS_AT) + " |", "|---|---|---|---|---|"]
    for e in doc["rows"].values():
        for c, name in zip(CONTROLLERS, ("TMAF Gamma", "PX4 100 h"), strict=True):
            p = e[c]["estimator_seed0"]
            vals = [p.get(f"progress_{s:g}s") for s in PROGRESS_AT]
            lines.append(
                f"| {e['label']} | {name} | " + " | ".join("n/a" if v is None else f"{v * 100:.0f} %" for v in vals) + " |"
            )
    return "\n".join(lines)


def plot(doc: Mapping[str, Any], out_dir: Path) -> list[Path]:
    """Gamma against h through the grasp and the release (seed 0), with the thrust flown and e_z."""
    import matplotlib  # noqa: PLC0415 - matplotlib loads only when this runs

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt  # noqa: PLC0415

    colours = {"tmdc": "tab:blue", "px4-hte": "tab:purple"}
    paths = []
    for row, label in ROWS:
        trs = {c: doc["traces"].get(f"{row}|{c}") for c in CONTROLLERS}
        if not all(trs.values()):
            continue
        fig, axes = plt.subplots(3, 1, figsize=(8.0, 7.0), sharex=True, constrained_layout=True)
        for c, tr in trs.items():
            grasps = [t for t, kind in tr["events"] if kind == "grasp"]
            t0 = grasps[0] if grasps else 0.0
            t = np.asarray(tr["t"]) - t0
            sel = (t > -4.0) & (t < 22.0)
            name = "TMDC: TMAF's Gamma" if c == "tmdc" else "PX4-HTE: 100 h (hover thrust estimate)"
            axes[0].plot(t[sel], np.asarray(tr["gamma"])[sel], color=colours[c], lw=1.2, label=name)
            axes[1].plot(t[sel], np.asarray(tr["thrust"])[sel], color=colours[c], lw=0.9, label=LABELS[c])
            axes[2].plot(t[sel], np.asarray(tr["e_z"])[sel], color=colours[c], lw=0.9, label=LABELS[c])
            for te, kind in tr["events"]:
                if -4.0 < te - t0 < 22.0:
                    for ax in axes:
                        ax.axvline(te - t0, color="k" if kind == "grasp" else "grey", lw=0.6, ls=":")
        axes[0].set_ylabel("Γ / 100 h (%)")
        axes[1].set_ylabel("thrust (%)")
        axes[2].set_ylabel("e_z = z - z* (m)")
        axes[2].axhline(0.0, color="k", lw=0.5)
        axes[2].set_xlabel("time after the grasp (s); dotted: grasp, release")
        for ax in axes:
            ax.grid(alpha=0.3)
            ax.legend(loc="best", fontsize=8)
        fig.suptitle(f"{label}: the two estimators through a grasp (seed {doc['seeds'][0]})")
        path = out_dir / f"hte_grasp_{row}.png"
        fig.savefig(path, dpi=80)
        plt.close(fig)
        paths.append(path)
    return paths


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m tmdc_console.bench.hte_grasp", description=__doc__.split("\n\n")[0])
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2], help="evaluation seeds (default: 0 1 2)")
    ap.add_argument("--out", default=str(DEFAULT_OUT), help="output folder (default: sim/bench/hte/)")
    ap.add_argument("--workers", "-j", type=int, default=2)
    ap.add_argument("--quiet", "-q", action="store_true")
    args = ap.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    doc = run(args.seeds, args.workers, progress=not args.quiet)
    md = markdown(doc)
    figs = plot(doc, out)
    (out / "hte_grasp.md").write_text(md + "\n", encoding="utf-8")
    slim = {k: v for k, v in doc.items() if k != "traces"}
    (out / "hte_grasp.json").write_text(json.dumps(slim, indent=1) + "\n", encoding="utf-8")
    sys.stdout.write(md + "\n")
    print(
        f"{doc['runs']} runs in {doc['wall_s']:.0f} s on {args.workers} workers; wrote {out / 'hte_grasp.md'}, "
        + ", ".join(map(str, figs))
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
