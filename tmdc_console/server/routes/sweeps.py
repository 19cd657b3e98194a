"""/api/sweeps: finished sweeps and auto-tunes under logs/, their figures, loading a tuned profile,
and starting, watching and cancelling one in the background."""

from __future__ import annotations

from typing import Any

from fastapi import APIRouter, HTTPException
from fastapi.responses import FileResponse
from pydantic import Field

from ...sweep.jobs import JobBusy, shipped_specs
from ...sweep.results import ResultSet, list_results
from ...sweep.spec import SweepError
from ..deps import JobsDep, SessionDep, StrictBody, confined_path, run_on_loop, unprocessable
from ..schemas import Job, SweepResult, SweepSpec, TunedLoaded, returns
from .gains import gains_view

router = APIRouter(prefix="/api/sweeps", tags=["sweeps"])


def _find(session, kind: str, name: str) -> ResultSet:  # noqa: ANN001
    for rs in list_results(session.logs_dir):
        if rs.kind == kind and rs.name == name:
            return rs
    raise HTTPException(status_code=404, detail=f"no {kind} named {name!r} in {session.logs_dir}")


@router.get("", **returns(list[SweepResult]), summary="Sweeps and auto-tunes found in logs/, newest first")
def results(session: SessionDep) -> list[dict[str, Any]]:
    return [rs.to_dict() for rs in list_results(session.logs_dir)]


@router.get("/{kind}/{name}/figure/{image:path}", summary="One of a result's PNG figures (maps, ablation, tuning)")
def figure(kind: str, name: str, image: str, session: SessionDep) -> FileResponse:
    rs = _find(session, kind, name)
    for p in rs.images:  # only files the listing found: no path from the URL reaches the disk
        if str(p.relative_to(rs.folder)) == image:
            return FileResponse(p, media_type="image/png")
    raise HTTPException(status_code=404, detail=f"{kind} {name!r} has no figure {image!r}")


@router.post("/autotune/{name}/load", **returns(TunedLoaded), summary="Apply an auto-tune's best profile (and its controller)")
def load_tuned(name: str, session: SessionDep) -> dict[str, Any]:
    rs = _find(session, "autotune", name)
    path = rs.folder / "best_profile.yaml"
    if not path.exists():
        raise HTTPException(status_code=404, detail=f"auto-tune {name!r} has no best_profile.yaml (unfinished?)")
    run_on_loop(session, lambda s: s.book.load_profile_file(path, note=f"auto-tune {name}"))
    return {"preset": session.preset, **gains_view(session.gains)}


class JobRequest(StrictBody):
    spec: str = Field(
        min_length=1,
        max_length=1024,
        description="a spec name in sim/sweeps/ (e.g. 'vibration', 'tune_tmdc_z'), or a YAML file of yours in the logs folder",
    )


@router.get("/specs", **returns(list[SweepSpec]), summary="The shipped sweep and auto-tune specs, with how many runs each plans")
def specs() -> list[dict[str, Any]]:
    return [s.to_dict() for s in shipped_specs()]


@router.get("/jobs", **returns(list[Job]), summary="Jobs started from the console: state, runs done of planned, elapsed time")
def jobs(runner: JobsDep) -> list[dict[str, Any]]:
    return [j.to_dict() for j in runner.jobs]


@router.post("/jobs", **returns(Job), summary="Start a sweep or auto-tune in the background (one at a time; a sweep resumes)")
def start_job(body: JobRequest, runner: JobsDep, session: SessionDep) -> dict[str, Any]:
    names = sorted(s.path.stem for s in shipped_specs())
    # a shipped name, or a file in the logs folder: the API reaches no other file (the CLI does)
    spec = body.spec if body.spec in names else confined_path(session.logs_dir, body.spec, ["body", "spec"])
    try:
        return runner.start(spec, live_gains=session.gains).to_dict()
    except SweepError as exc:
        raise unprocessable(["body", "spec"], str(exc)) from None
    except JobBusy as exc:
        raise HTTPException(status_code=409, detail=str(exc)) from None


@router.delete("/jobs/{job_id}", **returns(Job), summary="Cancel a job (a sweep's finished cases are kept for a resume)")
def cancel_job(job_id: int, runner: JobsDep) -> dict[str, Any]:
    try:
        return runner.cancel(job_id).to_dict()
    except KeyError:
        raise HTTPException(status_code=404, detail=f"no job {job_id}") from None


@router.post(
    "/jobs/{job_id}/load-best",
    **returns(TunedLoaded),
    summary="Apply an auto-tune job's best gains so far (while it runs, or after it was cancelled)",
)
def load_best_so_far(job_id: int, runner: JobsDep, session: SessionDep) -> dict[str, Any]:
    try:
        job = runner.get(job_id)
    except KeyError:
        raise HTTPException(status_code=404, detail=f"no job {job_id}") from None
    path = job.best_so_far()
    if path is None:
        raise HTTPException(
            status_code=404, detail=f"job {job_id} has no best gains yet (an auto-tune writes them after its first trial)"
        )
    run_on_loop(session, lambda s: s.book.load_profile_file(path, note=f"auto-tune {job.spec.name}, best so far"))
    return {"preset": session.preset, **gains_view(session.gains)}
