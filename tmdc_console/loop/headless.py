"""Headless runs: one scenario, one controller, one seed -> metrics.json, plots, a recording.

Every run writes its provenance (project version and git commit, vehicle, scenario, gains,
seed, controller) into metrics.json and into the recording's /tmdc/run_info topic.
"""

from __future__ import annotations

import hashlib
import json
import platform
import subprocess
import sys
from pathlib import Path
from typing import Any

from .. import __version__
from ..core import Gains
from ..jsonio import json_default
from ..profiles import load_profile
from ..recording import Recorder
from ..scenarios import Scenario, load_scenario
from ..vehicle import DEFAULT_VEHICLE, VehicleSpec, load_vehicle
from .runner import RunResult, SimRun

REPO_ROOT = Path(__file__).resolve().parents[2]


def git_commit() -> str:
    """The project's git commit (with '+dirty' if the tree has changes), or 'unknown'."""
    try:
        head = subprocess.run(["git", "-C", str(REPO_ROOT), "rev-parse", "HEAD"], capture_output=True, text=True, timeout=5)
        if head.returncode != 0:
            return "unknown"
        dirty = subprocess.run(
            ["git", "-C", str(REPO_ROOT), "status", "--porcelain", "--untracked-files=no"],
            capture_output=True,
            text=True,
            timeout=5,
        )
        return head.stdout.strip() + ("+dirty" if dirty.stdout.strip() else "")
    except (OSError, subprocess.SubprocessError):
        return "unknown"


def _file_digest(path: str) -> str | None:
    try:
        return hashlib.sha256(Path(path).read_bytes()).hexdigest()[:16]
    except OSError:
        return None


def provenance(
    scenario: Scenario, vehicle: VehicleSpec, preset: str, gains: Gains, seed: int, gains_source: str | None = None
) -> dict[str, Any]:
    """Everything needed to repeat a run exactly."""

    return {
        "project": "tmdc-console",
        "version": __version__,
        "git_commit": git_commit(),
        "python": sys.version.split()[0],
        "platform": platform.platform(),
        "scenario": {"name": scenario.name, "file": scenario.source, "sha256": _file_digest(scenario.source)},
        "vehicle": {"name": vehicle.name, "file": vehicle.source, "sha256": _file_digest(vehicle.source)},
        "controller": preset,
        "gains": gains.nested(),
        "gains_changed": {k: v[1] for k, v in gains.diff().items()},
        "gains_source": gains_source,
        "seed": seed,
    }


def resolve_inputs(
    scenario: str | Path, vehicle: str | Path | None = None, gains: str | Path | None = None
) -> tuple[Scenario, VehicleSpec, Gains, str | None]:
    """Load the scenario, the vehicle (CLI > scenario > default) and an optional gain profile."""
    sc = load_scenario(scenario)
    veh = load_vehicle(vehicle or sc.vehicle or DEFAULT_VEHICLE)
    if gains:
        g, _ = load_profile(gains)
        return sc, veh, g, str(gains)
    return sc, veh, Gains(), None


def run_headless(
    scenario: str | Path,
    controller: str = "tmdc",
    seed: int | None = None,
    out: str | Path | None = None,
    vehicle: str | Path | None = None,
    gains: str | Path | Gains | None = None,
    progress: bool = False,
    record: bool = True,
    plots: bool = True,
) -> RunResult:
    """Fly one scenario; with ``out``, write metrics.json, run.png and the recording there."""
    if isinstance(gains, Gains):
        sc, veh, _, _ = resolve_inputs(scenario, vehicle)
        g, g_src = gains, "<in memory>"
    else:
        sc, veh, g, g_src = resolve_inputs(scenario, vehicle, gains)
    seed = sc.seed if seed is None else seed
    info = provenance(sc, veh, controller, g, seed, g_src)
    out_dir = Path(out) if out else None
    recorder = None
    if out_dir is not None:
        out_dir.mkdir(parents=True, exist_ok=True)
        if record:
            bag = out_dir / "recording"
            if bag.exists():
                raise FileExistsError(f"{bag} already exists: choose another --out folder or remove it")
            recorder = Recorder(bag, info)
    run = SimRun(sc, veh, preset=controller, gains=g, seed=seed, recorder=recorder)
    bar = None
    try:
        if progress:
            from tqdm import tqdm  # noqa: PLC0415 - tqdm loads only when this runs

            bar = tqdm(
                total=round(run.expected_duration(), 1),
                unit="sim s",
                desc=f"{sc.name} [{controller}]",
                file=sys.stderr,
                leave=True,
            )

            def report(t: float, total: float) -> None:
                step = round(t, 1) - bar.n
                if bar.n + step > bar.total:
                    bar.total = round(t, 1)
                if step > 0:
                    bar.update(step)  # tqdm itself limits redraws to ~10 per second

            result = run.run(report)
        else:
            result = run.run()
    finally:
        if bar is not None:
            bar.close()
        run.close()
    result.out_dir = out_dir
    if out_dir is not None:
        doc = {"provenance": info, "metrics": result.metrics.as_dict()}
        mpath = out_dir / "metrics.json"
        mpath.write_text(json.dumps(doc, indent=2, default=json_default), encoding="utf-8")
        result.files["metrics"] = mpath
        if recorder is not None:
            result.files["recording"] = out_dir / "recording"
        if plots:
            events = [(t, ev.kind) for t, ev in result.plan.fired]
            crash = result.metrics.crash
            title = f"{sc.name} - {controller} - seed {seed}" + (f" - CRASH: {crash['reason']}" if crash else "")
            from ..analysis.plots import plot_run  # noqa: PLC0415 - matplotlib: after the flight, not before its first tick

            result.files["plot"] = plot_run(result.trace, events, out_dir / "run.png", title)
    return result


def summary_lines(result: RunResult) -> list[str]:
    """A short human summary of a run's metrics."""
    m = result.metrics
    out = []
    if m.crash:
        out.append(f"CRASH at {m.crash['t']:.2f} s: {m.crash['reason']}")
    for ph in m.phases:
        vals = ", ".join(f"{ax} {ph[f'rmse_{ax}'] * 100:.1f} cm" for ax in "xyz" if ph.get(f"rmse_{ax}") is not None)
        out.append(f"{ph['phase']:>8}[{ph['index']}] RMSE {vals or '-'}")
    for ev in m.events:
        if ev.get("peak_z") is None:
            out.append(f"{ev['kind']:>8} at {ev['t']:.2f} s (set-up)")
            continue
        rz = ev["recovery_z_s"]
        out.append(
            f"{ev['kind']:>8} at {ev['t']:.2f} s: peak z {ev['peak_z'] * 100:.1f} cm, xy {ev['peak_xy'] * 100:.1f} cm, "
            + (f"recovered in {rz:.2f} s" if rz is not None else "not recovered within the window")
        )
    out.append(f"max tilt {m.max_tilt_deg:.1f} deg, thrust saturated {m.thrust_saturated_s:.2f} s, {m.duration:.1f} s flown")
    return out
