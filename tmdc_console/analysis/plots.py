"""Run plots (PNG, matplotlib's Agg backend): z vs z*, thrust, dGamma, x/y error, events marked."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # the backend must be chosen first
import numpy as np

from .metrics import Trace

if TYPE_CHECKING:
    from matplotlib.axes import Axes

EVENT_COLOURS = {
    "grasp": "tab:green",
    "release": "tab:olive",
    "push": "tab:red",
    "fan": "tab:blue",
    "gusts": "tab:cyan",
    "battery": "tab:brown",
    "rates": "tab:purple",
    "sensor": "tab:gray",
}


def label_empty(ax: Axes, *twins: Axes) -> bool:
    """Write "no data" across a panel none of whose lines (nor its twins') has a finite value,
    so an empty panel never reads as a flat signal. Returns whether it was empty."""
    lines = [ln for a in (ax, *twins) for ln in a.get_lines()]
    if any(np.isfinite(np.asarray(ln.get_ydata(), dtype=float)).any() for ln in lines):
        return False
    names = ", ".join(str(ln.get_label()) for ln in lines if not str(ln.get_label()).startswith("_"))
    ax.text(0.5, 0.5, f"no data{f' ({names})' if names else ''}", transform=ax.transAxes, ha="center", va="center", color="0.45")
    return True


def _mark(ax: Axes, events: list[tuple[float, str]]) -> None:
    for t, kind in events:
        ax.axvline(t, color=EVENT_COLOURS.get(kind, "k"), lw=1.0, ls="--", alpha=0.8)


def plot_run(
    tr: Trace,
    events: list[tuple[float, str]],
    path: Path,
    title: str = "",
    overlays: dict[str, Trace] | None = None,
    pose_label: str | None = None,
) -> Path:
    """Four stacked panels over time; ``overlays`` adds other runs (label -> trace) for A/B.
    ``pose_label``: what the trace's position is when it is not a simulation's truth (a flight
    log's pose, e.g. its estimate): plotted once, under that name."""
    fig, axes = plt.subplots(4, 1, figsize=(11, 9.5), sharex=True, constrained_layout=True)
    a0, a1, a2, a3 = axes
    z_sp = np.where(tr.pos_mode[:, 2], tr.p_sp[:, 2], np.nan) if tr.t.size else tr.p_sp[:, 2]
    if pose_label is not None:
        a0.plot(tr.t, tr.p[:, 2], label=f"z ({pose_label})", lw=1.4)
    else:
        a0.plot(tr.t, tr.p[:, 2], label="z (truth)", lw=1.4)
        a0.plot(tr.t, tr.p_est[:, 2], label="z (estimate)", lw=0.8, alpha=0.7)
    a0.plot(tr.t, z_sp, "k--", label="z*", lw=1.0)
    a1.plot(tr.t, tr.thrust, label="thrust command", lw=1.2)
    a1.plot(tr.t, tr.gamma, label="Gamma / f_z", lw=0.8, alpha=0.8)
    a2.plot(tr.t, tr.d_gamma, label="dGamma per tick", lw=0.8)
    a2b = a2.twinx()
    a2b.plot(tr.t, tr.e_a, color="tab:orange", lw=0.6, alpha=0.6, label="e_a,z")
    a2b.set_ylabel("e_a,z (m/s^2)")
    err = tr.p - tr.p_sp
    a3.plot(tr.t, np.where(tr.pos_mode[:, 0], err[:, 0], np.nan), label="x - x*", lw=1.0)
    a3.plot(tr.t, np.where(tr.pos_mode[:, 1], err[:, 1], np.nan), label="y - y*", lw=1.0)
    for label, other in (overlays or {}).items():
        a0.plot(other.t, other.p[:, 2], lw=1.0, alpha=0.7, label=f"z ({label})")
        a1.plot(other.t, other.thrust, lw=0.9, alpha=0.7, label=f"thrust ({label})")
    a0.set_ylabel("z (m)")
    a1.set_ylabel("thrust (%)")
    a2.set_ylabel("dGamma (%)")
    a3.set_ylabel("error (m)")
    a3.set_xlabel("time (s)")
    for ax in axes:
        label_empty(ax, *([a2b] if ax is a2 else []))  # before the event lines, which are data too
        _mark(ax, events)
        ax.grid(alpha=0.3)
        ax.legend(loc="upper right", fontsize=8)
    if title:
        fig.suptitle(title)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
