"""Sweeps and auto-tunes started from the console: a background job with progress that ends in
results the console shows; a cancel keeps the finished cases and a restart resumes them; bad
specs and a second job are refused with a reason."""

from __future__ import annotations

import json
import re
import time

import pytest
import yaml

from tests.server.clients import local_client
from tmdc_console.assembly import ConsoleConfig, create_app
from tmdc_console.core import Gains
from tmdc_console.flights.batch import MAX_BATCH
from tmdc_console.profiles import load_profile

from .conftest import sweep_spec, tune_panel


def wait_for(predicate, timeout=120.0):
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if value := predicate():
            return value
        time.sleep(0.2)
    raise AssertionError(f"condition not met within {timeout} s")


@pytest.fixture()
def console(tmp_path):
    cfg = ConsoleConfig(speed=1.0, logs_dir=tmp_path / "logs", profiles_dir=tmp_path / "profiles", record=False)
    with local_client(create_app(cfg)) as c:
        yield c


def spec_file(tmp_path, scenario, name, **over) -> str:
    """A spec file of the user's, in the console's logs folder (the API opens files there only)."""
    path = tmp_path / "logs" / f"{name}.yaml"
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(yaml.safe_dump(sweep_spec(scenario, name=name, **over)))
    return str(path)


def job_state(console, job_id):
    return next(j for j in console.get("/api/sweeps/jobs").json() if j["id"] == job_id)


def test_the_shipped_specs_are_listed_with_their_run_counts(console):
    specs = {s["name"]: s for s in console.get("/api/sweeps/specs").json()}
    assert specs["vibration"]["kind"] == "sweep" and specs["vibration"]["runs"] == 60
    assert specs["tune_tmdc_z"]["kind"] == "autotune" and specs["tune_tmdc_z"]["runs"] == 132
    assert specs["paper_ablation"]["runs"] == 162


def test_a_sweep_runs_in_the_background_and_its_map_reaches_the_tune_tab(console, short_scenario, tmp_path):
    r = console.post("/api/sweeps/jobs", json={"spec": spec_file(tmp_path, short_scenario, "bg")})
    assert r.status_code == 200, r.text
    job = r.json()
    assert job["state"] == "running" and job["total"] == 4
    # one job at a time: the live loop needs the other core
    busy = console.post("/api/sweeps/jobs", json={"spec": spec_file(tmp_path, short_scenario, "bg2")})
    assert busy.status_code == 409 and "still running" in busy.json()["detail"]
    seen = set()

    def finished():
        st = job_state(console, job["id"])
        seen.add(st["done"])
        return st if st["state"] != "running" else None

    st = wait_for(finished)
    assert st["state"] == "finished" and st["done"] == st["total"] == 4, st
    assert len(seen) >= 2  # progress moved while it ran, not only at the end
    listing = {(x["kind"], x["name"]): x for x in console.get("/api/sweeps").json()}
    assert listing[("sweep", "bg")]["summary"].startswith("4 cases (tmdc)")
    # the flight went on meanwhile
    assert console.get("/api/session").json()["t"] > 1.0
    panel = tune_panel(console)
    panel.refresh_job()
    assert "finished: 4 runs" in panel.job_md.content
    panel.refresh_results()
    wait_for(lambda: panel.result_image.visible and "sweep bg:" in panel.result_pick.value, 20)


def test_a_cancelled_sweep_keeps_its_cases_and_resumes(console, short_scenario, tmp_path):
    # more cases than one world holds (MAX_BATCH): when the first row comes, cases are still
    # waiting to join, so the cancel lands mid-sweep however close a world's runs end
    n = 3 * 6
    path = spec_file(
        tmp_path, short_scenario, "resume", parameters={"tmaf.alpha_z": {"values": [0.3, 0.5, 0.7, 0.9, 1.1, 1.3]}},
        seeds=[0, 1, 2], maps=[],
    )  # fmt: skip
    assert n > MAX_BATCH
    job = console.post("/api/sweeps/jobs", json={"spec": path}).json()
    wait_for(lambda: job_state(console, job["id"])["done"] >= 1)
    st = console.delete(f"/api/sweeps/jobs/{job['id']}").json()
    assert st["state"] == "cancelled" and st["done"] < n
    out = tmp_path / "logs" / "sweeps" / "resume"
    kept = [json.loads(line)["key"] for line in (out / "cases.jsonl").read_text().splitlines() if line.strip()]
    again = console.post("/api/sweeps/jobs", json={"spec": path}).json()
    st = wait_for(lambda: (lambda s: s if s["state"] != "running" else None)(job_state(console, again["id"])))
    assert st["state"] == "finished" and st["done"] == n
    flown = [json.loads(line)["key"] for line in (out / "cases.jsonl").read_text().splitlines() if line.strip()]
    assert len(flown) == n and flown[: len(kept)] == kept  # the kept cases were not flown again


def test_bad_specs_and_unknown_jobs_are_refused(console, tmp_path):
    r = console.post("/api/sweeps/jobs", json={"spec": "no_such_spec"})
    assert r.status_code == 422 and r.json()["detail"][0]["loc"] == ["body", "spec"]
    bad = tmp_path / "logs" / "bad.yaml"
    bad.parent.mkdir(parents=True, exist_ok=True)
    bad.write_text(yaml.safe_dump({"name": "bad", "scenario": "hover_push", "parameters": {"tmaf.alpha_q": {"values": [1]}}}))
    r = console.post("/api/sweeps/jobs", json={"spec": str(bad)})
    assert r.status_code == 422 and "tmaf.alpha_q" in r.json()["detail"][0]["msg"]
    elsewhere = tmp_path / "elsewhere.yaml"  # a file outside the logs folder is not opened at all
    elsewhere.write_text(bad.read_text())
    r = console.post("/api/sweeps/jobs", json={"spec": str(elsewhere)})
    assert r.status_code == 422 and "elsewhere" not in r.json()["detail"][0]["msg"]
    assert console.delete("/api/sweeps/jobs/99").status_code == 404


def test_the_tune_tab_runs_and_cancels_a_shipped_spec(console):
    panel = tune_panel(console)
    label = next(k for k in panel._specs if k.startswith("sweep alpha_vs_rate"))  # noqa: SLF001
    panel.spec_pick.value = label
    panel._run(None)  # noqa: SLF001 - what the Run button calls
    job = console.get("/api/sweeps/jobs").json()[-1]
    assert job["name"] == "alpha_vs_rate" and job["state"] == "running" and job["total"] == 32
    wait_for(lambda: panel.progress.visible and "0/32" not in (panel.refresh_job() or panel.job_md.content), 120)
    panel._cancel(None)  # noqa: SLF001
    assert job_state(console, job["id"])["state"] == "cancelled"
    assert "cancelled at" in panel.job_md.content and "Run resumes" in panel.job_md.content


@pytest.mark.parametrize("kind", ["sweep", "autotune"])
def test_a_spec_is_resolved_and_read_once_on_its_way_into_a_job(kind, short_scenario, tmp_path, monkeypatch):
    import subprocess
    import sys
    from pathlib import Path

    from tmdc_console import datafiles
    from tmdc_console.sweep import jobs

    path = tmp_path / f"once_{kind}.yaml"
    if kind == "sweep":
        spec = sweep_spec(short_scenario, name="once")
    else:
        spec = {"name": "once", "suite": [short_scenario], "space": {"tmaf.alpha_z": {"range": [0.2, 2.0]}}, "trials": 2}
    path.write_text(yaml.safe_dump(spec))
    reads, resolved, started = [], [], []
    real_read, real_resolve = Path.read_text, datafiles.resolve_data_file

    def read_text(self, *args, **kwargs):
        if self == path:
            reads.append(self)
        return real_read(self, *args, **kwargs)

    def resolve(name_or_path, *args, **kwargs):
        found = real_resolve(name_or_path, *args, **kwargs)
        resolved.append(found)
        return found

    class Finished:
        pid, returncode = 0, 0

        def poll(self) -> int:
            return 0

    monkeypatch.setattr(Path, "read_text", read_text)
    for mod in [m for name, m in sys.modules.items() if name.startswith("tmdc_console")]:
        if getattr(mod, "resolve_data_file", None) is real_resolve:  # wherever a module took it from
            monkeypatch.setattr(mod, "resolve_data_file", resolve)
    monkeypatch.setattr(subprocess, "Popen", lambda cmd, **kw: started.append(cmd) or Finished())
    live = Gains().with_updates({"tmaf.alpha_z": 1.25})  # the console's gains as it starts the job
    job = jobs.JobRunner(tmp_path / "logs").start(str(path), live_gains=live)
    assert reads == [path] and [p for p in resolved if p == path] == [path]
    assert job.spec.kind == kind and job.out == tmp_path / "logs" / ("sweeps" if kind == "sweep" else "autotune") / "once"
    cmd = started[0]
    assert cmd[cmd.index("tmdc_console.cli") + 1 :][:2] == [kind, str(path)]
    if kind == "sweep":  # its maps mark the console's gains, handed over as a profile
        mark = cmd[cmd.index("--mark") + 1 :][:2]
        assert mark[0] == "the console's gains" and load_profile(mark[1])[0] == live
    else:
        assert "--mark" not in cmd
    assert job.spec.runs == (4 if kind == "sweep" else 2 * 2 + 2 * 3)


def test_an_auto_tune_shows_its_best_so_far_and_a_cancelled_one_leaves_it_to_load(console, short_scenario, tmp_path):
    path = tmp_path / "logs" / "best.yaml"
    path.parent.mkdir(parents=True, exist_ok=True)
    spec = {"name": "best", "suite": [short_scenario], "space": {"tmaf.alpha_z": {"range": [0.2, 2.0]}}, "trials": 30}
    path.write_text(yaml.safe_dump(spec))
    job = console.post("/api/sweeps/jobs", json={"spec": str(path)}).json()
    assert job["state"] == "running" and "best" not in job  # no trial finished yet
    st = wait_for(lambda: (lambda s: s if s.get("best") else None)(job_state(console, job["id"])))
    best = st["best"]
    # the best of the trials finished when it was read (on a loaded machine, more than the first)
    assert 0 <= best["trial"] < st["done"] and set(best["params"]) == {"tmaf.alpha_z"} and best["cost"] > 0
    panel = tune_panel(console)
    panel.refresh_job()
    assert re.search(r"best so far: trial \d+, cost [0-9.e-]+ — alpha\\_z", panel.job_md.content), panel.job_md.content
    assert panel.best_button.visible
    # cancelled mid-search: the best so far stays in its folder, and loads
    st = console.delete(f"/api/sweeps/jobs/{job['id']}").json()
    assert st["state"] == "cancelled" and st["done"] < st["total"] and st["best"]["trial"] >= best["trial"]
    r = console.post(f"/api/sweeps/jobs/{job['id']}/load-best")
    assert r.status_code == 200, r.text
    want = st["best"]["params"]["tmaf.alpha_z"]
    assert abs(console.get("/api/gains").json()["values"]["tmaf"]["alpha_z"] - want) < 1e-9
    last = console.get("/api/scenario/events").json()[-1]
    assert last["kind"] == "profile" and last["gains"]["profile"] == "best_so_far"
    panel.refresh_job()
    assert "cancelled at" in panel.job_md.content and "best so far" in panel.job_md.content
    # a sweep has no best gains to load
    assert console.post("/api/sweeps/jobs/99/load-best").status_code == 404
    console.post("/api/gains/reset")
