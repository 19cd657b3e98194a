"""A console flight, flown again headless: the same vehicle, seed, starting gains and preset, and
the flight's script (:mod:`.script`) applied at the sim times it was applied in the console --
through the same session code, so the events' peaks and recoveries come out as the console
showed them, to the last digit.

The file is YAML (``tmdc-console replay FILE``; the console writes it: ``POST
/api/session/reproduce``, or "Reproduce headless" on the Fly tab). One thing does not repeat
exactly: a KILL pressed from another thread may land inside a controller step in the console;
here it lands between two.
"""

from __future__ import annotations

import tempfile
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

from ..core import Gains
from .script import PILOT_ACTIONS, ScriptEntry
from .session import Session

FORMAT = "tmdc-console replay 1"
EPS = 1e-9  # s: an entry applies between the ticks at or after its time


@dataclass(frozen=True)
class ReplayResult:
    """The replayed flight: its timeline (each event with its response), the sim time it ended
    at (s), and why it ended (``"done"`` or the crash reason)."""

    events: list[dict[str, Any]]
    t_end: float
    ended: str
    skipped: list[str]


def replay_doc(session: Session) -> dict[str, Any]:
    """What :func:`replay` needs to fly ``session``'s flight again, as plain data (YAML-ready).
    ValueError when the flight cannot be replayed (a vehicle on a link)."""
    run = session.run
    if not run.caps.replayable:
        raise ValueError("only a simulated flight can be replayed headless (a vehicle on a link has no simulator to replay)")
    return {
        "format": FORMAT,
        "vehicle": session.vehicle.name,
        "workspace": session.workspace,
        "scenario": session.status.scenario if not session.manual else None,
        "seed": int(run.seed),
        "preset": run.start_preset,
        "gains": {k: v for k, (_, v) in run.start_gains.diff().items()},
        "duration": float(run.time),
        "script": [e.as_dict() for e in list(run.script)],
    }


def write_replay(session: Session) -> Path:
    """Write :func:`replay_doc` of ``session`` as ``replay_<sim time>.yaml`` beside its
    recording (in ``logs/replays/`` when it records nothing). Loop thread: one instant."""
    folder = session.recording_dir.parent if session.recording_dir is not None else session.logs_dir / "replays"
    doc = replay_doc(session)
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / f"replay_t{doc['duration']:09.3f}.yaml"
    path.write_text(yaml.safe_dump(doc, sort_keys=False), encoding="utf-8")
    return path


def load_replay(path: Path | str) -> dict[str, Any]:
    """Read a replay file; ValueError naming the file when it is not one."""
    try:
        doc = yaml.safe_load(Path(path).read_text(encoding="utf-8"))
    except (OSError, yaml.YAMLError) as exc:
        raise ValueError(f"{path}: not a readable replay file ({exc})") from None
    if not isinstance(doc, dict) or doc.get("format") != FORMAT:
        raise ValueError(f"{path}: not a replay file (format {FORMAT!r} expected)")
    return doc


def replay(doc: dict[str, Any], progress: Callable[[float, float], None] | None = None) -> ReplayResult:
    """Fly ``doc`` (see :func:`replay_doc`) headless, tick by tick, and return its timeline."""
    gains = Gains().with_updates(doc.get("gains") or {})
    script = [ScriptEntry(float(e["t"]), str(e["what"]), dict(e.get("args") or {})) for e in doc.get("script") or []]
    end = float(doc["duration"])
    skipped: list[str] = []
    with tempfile.TemporaryDirectory(prefix="tmdc-replay-") as tmp:
        s = Session(
            vehicle=doc["vehicle"],
            preset=doc["preset"],
            gains=gains,
            logs_dir=tmp,
            profiles_dir=tmp,
            record=False,
            workspace=doc.get("workspace", "open"),
        )
        try:
            if doc.get("seed") or doc.get("scenario"):
                s.reset(scenario=doc.get("scenario"), seed=int(doc.get("seed") or 0), keep_reference=False)
            i = 0
            next_report = 0.0
            while s.run.time < end - EPS and not s.blocked():
                while i < len(script) and script[i].t <= s.run.time + EPS:
                    try:
                        _apply(s, script[i])
                    except ValueError as exc:  # refused in the console too: it changed nothing there either
                        skipped.append(f"t = {script[i].t:.3f} s {script[i].what}: {exc}")
                    i += 1
                s.apply_kill()
                s.tick()
                if progress is not None and s.run.time >= next_report:
                    progress(s.run.time, end)
                    next_report = s.run.time + 1.0
            crash = s.run.crash_reason
            return ReplayResult(s.timeline.as_list(), float(s.run.time), crash or "done", skipped)
        finally:
            s.run.close()


def _apply(s: Session, e: ScriptEntry) -> None:
    if e.what in PILOT_ACTIONS:
        getattr(s.pilot, e.what)(**e.args)
    elif e.what == "gains":
        s.book.set_gains(Gains().with_updates(e.args.get("off_paper") or {}), note="replay")
    elif e.what == "preset":
        s.book.set_preset(e.args["preset"])
    elif e.what == "event":
        s.inject(e.args["kind"], e.args.get("params") or {})
    elif e.what == "kill":
        s.kill("replay")
    else:
        raise ValueError(f"unknown script entry {e.what!r}")


def event_lines(events: list[dict[str, Any]]) -> list[str]:
    """The events as the console's Metrics tab lists them (flight time, label, peak z, back
    within 2 cm, peak xy, how its window closed), oldest first, to the same digits."""

    def num(x: float | None, unit: str, digits: int) -> str:
        return "-" if x is None else f"{x:.{digits}f}{unit}"

    out = [f"{'flight t':>9}  {'event':<40} {'peak z':>9} {'back in 2 cm':>12} {'peak xy':>9}  window"]
    for e in events:
        t = e["t_flight"] if e.get("t_flight") is not None else e["t"]
        rec = num(e.get("recovery_z_s"), " s", 2) if e.get("recovery_z_s") is not None else ("..." if e["open"] else "no")
        state = "open" if e["open"] else e["closed_by"]
        label = e["label"][:40]
        out.append(
            f"{t:8.1f}s  {label:<40} {num(e.get('peak_z'), ' m', 3):>9} {rec:>12} {num(e.get('peak_xy'), ' m', 3):>9}  {state}"
        )
    return out
