"""The benchmark's figures: traces per controller, ablations and DA's lambda sweep, a summary of
the results table, and the tuning history (PNG files, drawn with matplotlib's Agg backend)."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from .experiments import CONTROLLERS, LABELS, PLOT_SEED, PLOT_WINDOW, PLOTS

COLOURS = {"tmdc": "tab:blue", "da": "tab:orange", "mi": "tab:green", "tmaf-gt": "tab:red", "px4-hte": "tab:purple"}
PANEL_LABELS = {
    "thrust": "thrust (%)",
    "gamma": "Γ / 100 h (%)",  # TMAF's accumulated thrust; PX4-HTE's hover thrust estimate
    "e_z": "e_z = z - z* (m)",
    "e_x": "e_x = x - x* (m)",
}


def plot_traces(traces: Mapping[tuple[str, str, str], Mapping[str, Any]], out_dir: Path, gain_sets: Sequence[str]) -> list[Path]:
    """The paper-like figures: thrust and e_z (and e_x) per controller, a column per gain set.

    traces: (row id, controller, gain set) -> kept trace of seed :data:`PLOT_SEED`.
    """
    import matplotlib  # noqa: PLC0415 - matplotlib loads only when this runs

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt  # noqa: PLC0415 - matplotlib loads only when this runs

    paths = []
    for p in PLOTS:
        have = {k: v for k, v in traces.items() if k[0] == p["row"]}
        if not have:
            continue
        sets = [g for g in gain_sets if any(k[2] == g for k in have)]
        nr, nc = len(p["panels"]), len(sets)
        fig, axes = plt.subplots(nr, nc, figsize=(6.2 * nc, 2.3 * nr + 0.6), sharex=True, squeeze=False, constrained_layout=True)
        for ci, gs in enumerate(sets):
            for ctrl in p.get("controllers", CONTROLLERS):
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
                ax.set_ylabel(PANEL_LABELS[panel])
                ax.grid(alpha=0.3)
                if panel not in ("thrust", "gamma"):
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
    import matplotlib  # noqa: PLC0415 - matplotlib loads only when this runs

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt  # noqa: PLC0415 - matplotlib loads only when this runs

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
    import matplotlib  # noqa: PLC0415 - matplotlib loads only when this runs

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt  # noqa: PLC0415 - matplotlib loads only when this runs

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
    import matplotlib  # noqa: PLC0415 - matplotlib loads only when this runs

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt  # noqa: PLC0415 - matplotlib loads only when this runs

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
