"""Report files: metrics.json, plots (PNG) and report.html for a log, a comparison or a replay.

Files are written to a temporary folder next to ``out`` and moved in only when all are done, so
a failure never leaves a report that looks complete.
"""

from __future__ import annotations

import html
import json
import shutil
import tempfile
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from ..analysis.plots import label_empty, plot_run
from ..core import PRESETS
from ..jsonio import json_default
from .loader import grid
from .model import FlightLog
from .trace import log_metrics, to_trace

PHASE_COLOURS = {"ground": "0.85", "takeoff": "tab:green", "hover": "tab:blue", "move": "tab:orange", "land": "tab:red"}
DISTURBANCES = ("grasp", "release", "push", "touchdown")
MARKS = {  # event kind -> (colour, line style) of its mark on log.png
    "takeoff": ("tab:green", "-"),
    "touchdown": ("tab:red", "-"),
    "grasp": ("k", "--"),
    "release": ("k", "--"),
    "push": ("tab:purple", "--"),
    "param": ("tab:brown", ":"),
}


def _phase_legend(fig: Any, kinds: list[str]) -> None:
    """One legend for the phase shading and the event marks (under the plots)."""
    from matplotlib.lines import Line2D  # noqa: PLC0415
    from matplotlib.patches import Patch  # noqa: PLC0415

    handles = [Patch(color=PHASE_COLOURS[k], alpha=0.35, label=k) for k in PHASE_COLOURS if k in kinds]
    handles += [Line2D([], [], color=c, ls=ls, label=k) for k, (c, ls) in MARKS.items()]
    fig.legend(
        handles=handles,
        loc="outside lower center",
        ncols=min(len(handles), 6),
        fontsize=8,
        title="phases (shaded) and events (lines)",
    )


def plot_log(log: FlightLog, path: Path) -> Path:
    """Position, attitude, thrust and IMU over time with the phases shaded and events marked."""
    g = grid(log)
    fig, axes = plt.subplots(4, 1, figsize=(11, 10), sharex=True, constrained_layout=True)
    for k, ax_name in enumerate("xyz"):
        axes[0].plot(g.t, g.p[:, k], label=ax_name, lw=1.0)
    axes[0].set_ylabel("position (m, ENU)")
    for k, name in enumerate(("roll", "pitch")):
        axes[1].plot(g.t, np.degrees(g.rpy[:, k]), label=name, lw=0.9)
    axes[1].set_ylabel("attitude (deg)")
    axes[2].plot(g.t, g.thrust, label=f"thrust ({g.thrust_source or 'none logged'})", lw=1.0)
    axes[2].set_ylabel("thrust (%)")
    axes[3].plot(g.t, g.a[:, 2], label="a_z (IMU, world)", lw=0.6)
    axes[3].set_ylabel("a_z (m/s^2)")
    axes[3].set_xlabel(f"time (s; {log.clock})" if log.clock else "time (s)")
    for ax in axes:
        label_empty(ax)  # before the phase and event marks
        _mark_phases_and_events(ax, log, alpha=0.12)
        ax.grid(alpha=0.3)
        ax.legend(loc="upper right", fontsize=8)
    for ev in log.events:  # a parameter change is named where it happened
        if ev.kind == "param":
            axes[0].annotate(
                f"{ev.params.get('name')}={ev.params.get('value'):.4g}", (ev.t, 1.0), xycoords=("data", "axes fraction"),
                rotation=90, va="top", ha="right", fontsize=7, color=MARKS["param"][0],
            )  # fmt: skip
    _phase_legend(fig, sorted({ph.kind for ph in log.phases}))
    fig.suptitle(f"{log.path.name} ({log.format}): " + ", ".join(f"{ph.kind}" for ph in log.phases if ph.kind != "ground"))
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def _mark_phases_and_events(ax: Any, log: FlightLog, alpha: float) -> None:
    """Shade ``log``'s phases (their colours at ``alpha``) and draw its marked events as vertical lines."""
    for ph in log.phases:
        ax.axvspan(ph.start, ph.end, color=PHASE_COLOURS.get(ph.kind, "0.9"), alpha=alpha, lw=0)
    for ev in log.events:
        if ev.kind in MARKS:
            colour, ls = MARKS[ev.kind]
            ax.axvline(ev.t, color=colour, ls=ls, lw=0.9)


def review_image(log: FlightLog, width_in: float = 9.0) -> np.ndarray:
    """The whole flight on one time axis for the console's review: z and thrust, the phases
    shaded, take-off/touchdown/event and parameter-change marks, one legend. RGB uint8 (H, W, 3)."""
    g = grid(log)
    fig, axes = plt.subplots(2, 1, figsize=(width_in, 4.6), sharex=True, constrained_layout=True)
    axes[0].plot(g.t, g.p[:, 2], lw=1.0, label=f"z ({log.series['pose'].topic})" if "pose" in log.series else "z")
    axes[0].set_ylabel("z (m)")
    axes[1].plot(g.t, g.thrust, lw=0.9, label=f"thrust ({g.thrust_source or 'none logged'})")
    axes[1].set_ylabel("thrust (%)")
    axes[1].set_xlabel("time (s, from the log's first pose sample)")
    for ax in axes:
        label_empty(ax)
        _mark_phases_and_events(ax, log, alpha=0.15)
        ax.grid(alpha=0.3)
        ax.legend(loc="upper right", fontsize=7)
    _phase_legend(fig, sorted({ph.kind for ph in log.phases}))
    fig.suptitle(f"{log.path.name}: {log.duration:.1f} s, " + (log.info.get("phase_source") or ""), fontsize=9)
    fig.canvas.draw()
    rgb = np.asarray(fig.canvas.buffer_rgba())[:, :, :3].copy()
    plt.close(fig)
    return rgb


def compare_image(result: Any, log: FlightLog) -> np.ndarray:
    """The log and its simulated flight (``compare_log``'s result) on the log's time axis: z,
    thrust and the errors, as ``logs compare`` plots them. RGB uint8 (H, W, 3)."""
    from matplotlib.image import imread  # noqa: PLC0415

    events = [(e.t, e.kind) for e in log.events if e.kind in ("grasp", "release", "push")]
    pose = log.series.get("pose")
    with tempfile.TemporaryDirectory(prefix="tmdc-compare-") as tmp:
        png = plot_run(
            result.log_trace,
            events,
            Path(tmp) / "compare.png",
            f"{log.path.name} and the simulator (offset {result.offset_s:.2f} s by {result.method})",
            overlays={"sim": result.sim_trace},
            pose_label=f"the log's pose, {pose.topic}" if pose is not None else "the log's pose",
        )
        rgba = imread(png)
    return (np.asarray(rgba)[:, :, :3] * 255).round().astype(np.uint8)


def _evidence(e: Any) -> str:
    return ", ".join(
        f"{k} {v:.3g}" if isinstance(v, float) else f"{k} {v}" for k, v in e.params.items() if not isinstance(v, list)
    )


def _param_text(e: Any) -> str:
    was = e.params.get("was")
    return f"{e.params.get('name')}: {'?' if was is None else f'{was:.6g}'} -> {e.params.get('value'):.6g}"


def _level_lines(levels: dict[str, Any]) -> list[str]:
    """The levels the detector learned (see :mod:`.levels`), in words."""
    out = list(levels.get("notes", []))
    if levels.get("pose_floor_m") is not None:
        air = levels.get("pose_air_m")
        out.append(
            f"pose jitter floor {levels['pose_floor_m'] * 1000:.2f} mm" + (f", {air * 1000:.2f} mm in the air" if air else "")
        )
    if levels.get("vibration_rest") is not None:
        fl = levels.get("vibration_flight")
        out.append(f"vibration {levels['vibration_rest']:.2f} m/s^2 at rest" + (f", {fl:.2f} m/s^2 in flight" if fl else ""))
    return out


def _table(rows: list[dict[str, Any]], keys: list[str]) -> str:
    def cell(v: Any) -> str:
        if isinstance(v, float):
            return f"{v:.4g}"
        return html.escape(str(v if v is not None else "-"))

    head = "".join(f"<th>{html.escape(k)}</th>" for k in keys)
    body = "".join("<tr>" + "".join(f"<td>{cell(r.get(k))}</td>" for k in keys) + "</tr>" for r in rows)
    return f"<table><tr>{head}</tr>{body}</table>"


def _html(title: str, sections: list[tuple[str, str]]) -> str:
    style = "body{font-family:sans-serif;max-width:1100px;margin:auto}table{border-collapse:collapse}td,th{border:1px solid #ccc;padding:2px 6px}"
    parts = [
        f"<!doctype html><html><head><meta charset='utf-8'><title>{html.escape(title)}</title><style>{style}</style></head><body><h1>{html.escape(title)}</h1>"
    ]
    parts += [f"<h2>{html.escape(h)}</h2>{body}" for h, body in sections]
    return "\n".join(parts) + "</body></html>\n"


class _Staging:
    """Write into a temporary folder beside ``out``; move the files into ``out`` on success."""

    def __init__(self, out: Path) -> None:
        self.out = out

    def __enter__(self) -> Path:
        self.out.parent.mkdir(parents=True, exist_ok=True)
        self.tmp = Path(tempfile.mkdtemp(prefix=f".{self.out.name}-", dir=self.out.parent))
        return self.tmp

    def __exit__(self, exc_type: Any, *_: Any) -> None:
        try:
            if exc_type is None:
                self.out.mkdir(parents=True, exist_ok=True)
                for f in self.tmp.iterdir():
                    f.replace(self.out / f.name)
        finally:
            shutil.rmtree(self.tmp, ignore_errors=True)


def write_report(log: FlightLog, out: Path | str) -> dict[str, Path]:
    """metrics.json, log.png (overview), run.png (the runner's plot) and report.html in ``out``."""
    out = Path(out)
    metrics = log_metrics(log).as_dict()
    doc = {"log": log.summary(), "metrics": metrics, "topics": [t.as_dict() for t in log.topics]}
    with _Staging(out) as tmp:
        (tmp / "metrics.json").write_text(json.dumps(doc, indent=2, default=json_default), encoding="utf-8")
        plot_log(log, tmp / "log.png")
        events = [(e.t, e.kind) for e in log.events if e.kind in DISTURBANCES]
        pose = log.series.get("pose")
        plot_run(
            to_trace(log),
            events,
            tmp / "run.png",
            f"{log.path.name}: runner view (set point = logged or phase target)",
            pose_label=f"the log's pose, {pose.topic}" if pose is not None else "the log's pose",
        )
        topics = [t.as_dict() for t in log.topics]
        phases = [dict(p, **{"phase": p["phase"]}) for p in metrics["phases"]]
        evs = [{k: v for k, v in e.items() if k != "params"} for e in metrics["events"]]
        found = [
            {"kind": e.kind, "t": e.t, "confidence": e.confidence, "reported": e in log.events, "evidence": _evidence(e)}
            for e in sorted(log.events + log.candidates, key=lambda e: e.t)
            if e.source == "detected"
        ]
        disagree = log.info.get("disagreements", [])
        logged = [
            {"kind": e.kind, "t": e.t, "what": _evidence(e) if e.kind != "param" else _param_text(e)}
            for e in log.events
            if e.source == "logged"
        ]
        levels = log.info.get("levels") or {}
        sections = [
            ("Clock", html.escape(log.clock)),
            ("Overview", "<img src='log.png' width='100%'><img src='run.png' width='100%'>"),
            (
                "Phases (RMSE vs set point, m)",
                html.escape(f"decided by: {log.info.get('phase_source') or '-'}")
                + _table(phases, ["phase", "index", "start_s", "end_s", "rmse_x", "rmse_y", "rmse_z"])
                + (_table(disagree, ["what", "state_s", "fallback_s"]) if disagree else ""),
            ),
            ("Detected events (with their evidence)", _table(found, ["kind", "t", "confidence", "reported", "evidence"])),
            ("Logged events (arming, modes, parameter changes)", _table(logged, ["kind", "t", "what"])),
            (
                "Levels learned from the log",
                "<ul>" + "".join(f"<li>{html.escape(n)}</li>" for n in _level_lines(levels)) + "</ul>",
            ),
            ("Disturbance metrics", _table(evs, ["kind", "t", "peak_z", "peak_xy", "recovery_z_s", "recovery_xy_s"])),
            ("Topics", _table(topics, ["topic", "type", "count", "rate_hz", "stamps", "role"])),
            ("Notes", "<ul>" + "".join(f"<li>{html.escape(n)}</li>" for n in log.notes) + "</ul>"),
            (
                "Summary",
                f"max tilt {metrics['max_tilt_deg']:.1f} deg, thrust saturated {metrics['thrust_saturated_s']:.2f} s, {metrics['duration_s']:.1f} s",
            ),
        ]
        (tmp / "report.html").write_text(_html(f"Flight log {log.path.name}", sections), encoding="utf-8")
    return {name: out / name for name in ("metrics.json", "log.png", "run.png", "report.html")}


def write_compare(result: Any, log: FlightLog, out: Path | str) -> dict[str, Path]:
    """compare.json, compare.png (log vs simulation, aligned) and compare.html in ``out``."""
    out = Path(out)
    with _Staging(out) as tmp:
        (tmp / "compare.json").write_text(json.dumps(result.as_dict(), indent=2, default=json_default), encoding="utf-8")
        events = [(e.t, e.kind) for e in log.events if e.kind in ("grasp", "release", "push")]
        plot_run(
            result.log_trace,
            events,
            tmp / "compare.png",
            f"{log.path.name} vs simulation (offset {result.offset_s:.3f} s by {result.method})",
            overlays={"sim": result.sim_trace},
        )
        rows = [{"signal": k, **v} for k, v in result.residuals.items()]
        sections = [
            ("Alignment", html.escape(f"log time = sim time + {result.offset_s:.3f} s ({result.method}); all: {result.offsets}")),
            ("Overlay", "<img src='compare.png' width='100%'>"),
            ("Residuals (log - sim, flying)", _table(rows, ["signal", "rmse", "mean", "max_abs", "samples"])),
            ("Notes", "<ul>" + "".join(f"<li>{html.escape(n)}</li>" for n in result.notes) + "</ul>"),
        ]
        (tmp / "compare.html").write_text(_html(f"Log vs simulation: {log.path.name}", sections), encoding="utf-8")
    return {name: out / name for name in ("compare.json", "compare.png", "compare.html")}


def write_replay(result: Any, log: FlightLog, out: Path | str) -> dict[str, Path]:
    """replay.json and replay.png (logged vs replayed command) in ``out``; with the log's own
    hover thrust estimate, a last panel sets the replayed law's estimate beside it."""
    out = Path(out)
    with _Staging(out) as tmp:
        (tmp / "replay.json").write_text(json.dumps(result.as_dict(), indent=2, default=json_default), encoding="utf-8")
        names = [n for n in ("thrust", "roll", "pitch") if n in result.logged]
        est = result.estimates
        rows = len(names) + (1 if "logged" in est else 0)
        fig, axes = plt.subplots(rows, 1, figsize=(11, 3 * rows), sharex=True, constrained_layout=True, squeeze=False)
        if "logged" in est:
            ax = axes[-1, 0]
            ax.plot(result.t, est["logged"], label="the autopilot's hover thrust estimate (x 100)", lw=1.2)
            what = "100 h" if PRESETS[result.controller].thrust_law == "hte" else "Γ"
            ax.plot(result.t, est["replayed"], label=f"{result.controller} (replay): {what}", lw=0.9, alpha=0.8)
            ax.set_ylabel("%")
            ax.legend(loc="upper right", fontsize=8)
            ax.grid(alpha=0.3)
        for ax, name in zip(axes[: len(names), 0], names, strict=True):
            scale = 1.0 if name == "thrust" else 180 / np.pi
            ax.plot(result.t, result.logged[name] * scale, label=f"{name} logged", lw=1.0)
            ax.plot(result.t, result.replayed[name] * scale, label=f"{name} {result.controller} (replay)", lw=0.9, alpha=0.8)
            ax.set_ylabel("%" if name == "thrust" else "deg")
            ax.legend(loc="upper right", fontsize=8)
            ax.grid(alpha=0.3)
        axes[-1, 0].set_xlabel("time (s, from the log start)")
        fig.savefig(tmp / "replay.png", dpi=100)
        plt.close(fig)
    return {name: out / name for name in ("replay.json", "replay.png")}
