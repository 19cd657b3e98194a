"""A finished sweep's maps and an auto-tune's profile reach the console: listed, shown, loaded."""

from __future__ import annotations

import io
import time

import pytest

from tests.server.clients import local_client
from tmdc_console.assembly import ConsoleConfig, create_app
from tmdc_console.sweep import sweep_from_mapping
from tmdc_console.sweep.autotune import TuneSpec, autotune
from tmdc_console.sweep.run import run_sweep

from .conftest import sweep_spec, tune_panel


def wait_for(predicate, timeout=30.0):
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if value := predicate():
            return value
        time.sleep(0.1)
    raise AssertionError(f"condition not met within {timeout} s")


@pytest.fixture(scope="module")
def results(short_scenario, tmp_path_factory):
    logs = tmp_path_factory.mktemp("console") / "logs"
    run_sweep(sweep_from_mapping(sweep_spec(short_scenario)), logs / "sweeps" / "t", workers=2, progress=False)
    ts = TuneSpec(
        name="quick",
        controller="da",
        suite=[short_scenario],
        space={"pid_v.kp_z": {"range": [1.0, 3.0]}},
        cost={"metrics": ["event:push:*:peak_z"], "chatter_limit": None},
        seeds={"tune": [100], "holdout": [0]},
        trials=2,
    )
    rep = autotune(ts, logs / "autotune" / "quick", workers=2, progress=False)
    return logs, rep


@pytest.fixture(scope="module")
def console(results):
    logs, _ = results
    cfg = ConsoleConfig(speed=2.0, logs_dir=logs, profiles_dir=logs.parent / "profiles", record=False)
    with local_client(create_app(cfg)) as c:
        yield c


def test_the_api_lists_the_results_and_serves_their_figures(console):
    from PIL import Image

    listing = console.get("/api/sweeps").json()
    by = {(r["kind"], r["name"]): r for r in listing}
    sweep, tune = by[("sweep", "t")], by[("autotune", "quick")]
    assert sweep["summary"].startswith("4 cases (tmdc), 0 crashed")
    assert "maps/map0_push_peak_z_tmdc.png" in sweep["images"]
    assert "held-out cost" in tune["summary"] and "autotune.png" in tune["images"]
    r = console.get("/api/sweeps/sweep/t/figure/maps/map0_push_peak_z_tmdc.png")
    assert r.status_code == 200 and r.headers["content-type"] == "image/png"
    assert Image.open(io.BytesIO(r.content)).size[0] > 200
    # only the listed figures are served: no path from the URL reaches other files
    assert console.get("/api/sweeps/sweep/t/figure/../../autotune/quick/best_profile.yaml").status_code == 404
    assert console.get("/api/sweeps/sweep/t/figure/spec.yaml").status_code == 404
    assert console.get("/api/sweeps/sweep/nope/figure/x.png").status_code == 404


def test_the_tune_tab_shows_the_newest_figure_and_loads_the_tuned_profile(console, results):
    _, rep = results
    ui = tune_panel(console)
    labels = wait_for(lambda: (ui.refresh_results(), list(ui._results))[1], 20)  # noqa: SLF001 - the panel's own index
    assert "sweep t: maps/map0_push_peak_z_tmdc.png" in labels
    ui.result_pick.value = "autotune quick: autotune.png"
    wait_for(lambda: ui.result_image.visible and ui.result_profile.visible, 10)
    assert ui.result_image.image.shape[1] > 300  # the PNG itself, decoded
    ui.result_pick.value = "sweep t: maps/map0_push_peak_z_tmdc.png"
    wait_for(lambda: not ui.result_profile.visible, 10)  # a sweep has no profile to load

    r = console.post("/api/sweeps/autotune/quick/load")
    assert r.status_code == 200, r.text
    best = rep["best"]["params"]["pid_v.kp_z"]
    assert r.json()["preset"] == "da" and r.json()["values"]["pid_v"]["kp_z"] == pytest.approx(best)
    wait_for(lambda: console.get("/api/session").json()["preset"] == "da", 10)  # the status updates on the next tick
    assert console.post("/api/sweeps/autotune/t/load").status_code == 404
