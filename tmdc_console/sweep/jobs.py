"""Sweeps and auto-tunes started from the console: one background job at a time, with progress.

A job is the command line itself (``tmdc-console sweep|autotune SPEC --out DIR``) in its own
process group, niced below the console, so the live loop keeps its pace while the job uses the
spare core, and a cancel is one signal to the group. Both commands rewrite ``progress.json`` in
their result folder as runs finish; a cancelled sweep picks up where it stopped when it is
started again (its finished cases are in ``cases.jsonl``).
"""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..core import Gains
from ..profiles import save_profile
from .progress import BEST_SO_FAR, PROGRESS_FILE, read_progress
from .spec import RESULT_FOLDERS, SWEEP_DIR, SweepError, TuneSpec, load_spec

LOG_FILE = "job.log"
#: the console's gains when a sweep started (its maps mark them), in the sweep's folder
LIVE_GAINS_FILE = "console_gains.yaml"


@dataclass(frozen=True)
class SpecInfo:
    """A sweep or auto-tune spec as the console lists it. runs: how many flights it plans."""

    kind: str  # "sweep" or "autotune": the command that runs it
    name: str
    path: Path
    description: str
    runs: int

    @property
    def folder(self) -> str:
        """Where under the logs folder its results go (as the command line puts them)."""
        return RESULT_FOLDERS[self.kind]

    def to_dict(self) -> dict[str, Any]:
        return {"kind": self.kind, "name": self.name, "path": str(self.path), "description": self.description, "runs": self.runs}


def inspect_spec(name_or_path: str | Path) -> SpecInfo:
    """Load and validate a spec (a name in sim/sweeps/ or a file, read once); SweepError names
    what is wrong. A sweep's cases are built here too: a scenario parameter without its event is
    refused now, not in the job's log."""
    from .design import build_cases  # noqa: PLC0415 - the flights' modules load when a spec is first inspected

    spec = load_spec(name_or_path)
    if isinstance(spec, TuneSpec):
        description, runs = spec.description or f"auto-tune {spec.controller}", spec.runs
    else:
        description, runs = spec.description, len(build_cases(spec))
    return SpecInfo(spec.kind, spec.name, Path(spec.source), description, runs)


def shipped_specs() -> list[SpecInfo]:
    """Every spec in sim/sweeps/ that loads (a broken one is left out, not fatal)."""
    out = []
    for p in sorted(SWEEP_DIR.glob("*.yaml")):
        try:
            out.append(inspect_spec(p))
        except SweepError:
            continue
    return out


class JobBusy(RuntimeError):
    """A job is already running (one at a time: the console's loop needs the other core)."""


@dataclass
class Job:
    id: int
    spec: SpecInfo
    out: Path
    proc: subprocess.Popen
    started: float = field(default_factory=time.monotonic)
    cancelled: bool = False
    ended: float | None = None

    @property
    def state(self) -> str:
        code = self.proc.poll()
        if code is None:
            return "running"
        if self.ended is None:
            self.ended = time.monotonic()
        if self.cancelled:
            return "cancelled"
        return "finished" if code == 0 else "failed"

    def error(self) -> str | None:
        """The last line the job printed, when it failed (the CLI's one-line error)."""
        if self.state != "failed":
            return None
        try:
            lines = [ln for ln in (self.out / LOG_FILE).read_text(encoding="utf-8", errors="replace").splitlines() if ln.strip()]
        except OSError:
            lines = []
        return lines[-1] if lines else f"exit status {self.proc.returncode}"

    def best_so_far(self) -> Path | None:
        """An auto-tune's best gains so far (written after each better trial), if there are any."""
        path = self.out / BEST_SO_FAR
        return path if self.spec.kind == "autotune" and path.is_file() else None

    def to_dict(self) -> dict[str, Any]:
        state = self.state
        prog = read_progress(self.out) or {}
        end = self.ended if self.ended is not None else time.monotonic()
        return {
            "id": self.id,
            "kind": self.spec.kind,
            "name": self.spec.name,
            "state": state,
            "done": int(prog.get("done", 0)),
            "total": int(prog.get("total", self.spec.runs)),
            "stage": prog.get("stage", "starting"),
            "elapsed_s": round(end - self.started, 1),
            "out": str(self.out),
            "error": self.error(),
        } | ({"best": prog["best"]} if prog.get("best") is not None else {})


class JobRunner:
    """Starts, watches and cancels console jobs; results land under ``logs_dir`` like the CLI's."""

    def __init__(self, logs_dir: Path, workers: int = 1, niceness: int = 10) -> None:
        self.logs_dir = Path(logs_dir)
        self.workers = workers
        self.niceness = niceness
        self.jobs: list[Job] = []
        self._lock = threading.Lock()

    def running(self) -> Job | None:
        return next((j for j in self.jobs if j.state == "running"), None)

    def start(self, spec: str | Path, live_gains: Gains | None = None) -> Job:
        """Start ``spec`` in its own process group. ``live_gains``: the console's gains now, which a
        sweep's maps then mark (as "the console's gains") beside the paper's."""
        info = inspect_spec(spec)  # refuse a bad spec here, with its message, not in a log file
        with self._lock:
            busy = self.running()
            if busy is not None:
                raise JobBusy(f"{busy.spec.kind} {busy.spec.name!r} is still running; cancel it or wait")
            out = self.logs_dir / info.folder / info.name
            out.mkdir(parents=True, exist_ok=True)
            (out / PROGRESS_FILE).unlink(missing_ok=True)
            cmd = [sys.executable, "-m", "tmdc_console.cli", info.kind, str(info.path), "--out", str(out)]
            cmd += ["--workers", str(self.workers), "--quiet"]
            if live_gains is not None and info.kind == "sweep":
                marked = save_profile(out / LIVE_GAINS_FILE, live_gains, {"note": "the console's gains when the sweep started"})
                cmd += ["--mark", "the console's gains", str(marked)]
            if self.niceness and shutil.which("nice"):
                cmd = ["nice", "-n", str(self.niceness), *cmd]
            with (out / LOG_FILE).open("w", encoding="utf-8") as log:
                proc = subprocess.Popen(
                    cmd, stdout=log, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL, start_new_session=True
                )
            job = Job(len(self.jobs) + 1, info, out, proc)
            self.jobs.append(job)
            return job

    def get(self, job_id: int) -> Job:
        for j in self.jobs:
            if j.id == job_id:
                return j
        raise KeyError(f"no job {job_id}")

    def cancel(self, job_id: int) -> Job:
        """Stop a job and its worker processes; a sweep's finished cases stay for a resume."""
        job = self.get(job_id)
        if job.state == "running":
            job.cancelled = True
            try:
                os.killpg(job.proc.pid, signal.SIGTERM)
            except ProcessLookupError:
                pass
            try:
                job.proc.wait(timeout=10)
            except subprocess.TimeoutExpired:
                os.killpg(job.proc.pid, signal.SIGKILL)
                job.proc.wait()
        return job

    def close(self) -> None:
        """Cancel whatever still runs (the console is shutting down)."""
        for j in list(self.jobs):
            self.cancel(j.id)
