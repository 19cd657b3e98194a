"""/api/sweeps: finished sweeps and auto-tunes under logs/, their figures, and loading a tuned profile."""

from __future__ import annotations

from typing import Any

from fastapi import APIRouter, HTTPException
from fastapi.responses import FileResponse

from ...sweep.results import ResultSet, list_results
from ..deps import SessionDep, run_on_loop
from .gains import gains_view

router = APIRouter(prefix="/api/sweeps", tags=["sweeps"])


def _find(session, kind: str, name: str) -> ResultSet:  # noqa: ANN001
    for rs in list_results(session.logs_dir):
        if rs.kind == kind and rs.name == name:
            return rs
    raise HTTPException(status_code=404, detail=f"no {kind} named {name!r} in {session.logs_dir}")


@router.get("", summary="Sweeps and auto-tunes found in logs/, newest first")
def results(session: SessionDep) -> list[dict[str, Any]]:
    return [rs.to_dict() for rs in list_results(session.logs_dir)]


@router.get("/{kind}/{name}/figure/{image:path}", summary="One of a result's PNG figures (maps, ablation, tuning)")
def figure(kind: str, name: str, image: str, session: SessionDep) -> FileResponse:
    rs = _find(session, kind, name)
    for p in rs.images:  # only files the listing found: no path from the URL reaches the disk
        if str(p.relative_to(rs.folder)) == image:
            return FileResponse(p, media_type="image/png")
    raise HTTPException(status_code=404, detail=f"{kind} {name!r} has no figure {image!r}")


@router.post("/autotune/{name}/load", summary="Apply an auto-tune's best profile (and its controller)")
def load_tuned(name: str, session: SessionDep) -> dict[str, Any]:
    rs = _find(session, "autotune", name)
    path = rs.folder / "best_profile.yaml"
    if not path.exists():
        raise HTTPException(status_code=404, detail=f"auto-tune {name!r} has no best_profile.yaml (unfinished?)")
    run_on_loop(session, lambda s: s.load_profile_file(path, note=f"auto-tune {name}"))
    return {"preset": session.preset, **gains_view(session.gains)}
