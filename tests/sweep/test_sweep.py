"""Sweeps: a table of cases with maps, resumable, the same on a Ray instance; bad specs named."""

from __future__ import annotations

import json

import pytest

from tmdc_console.sweep import SweepError, sweep_from_mapping
from tmdc_console.sweep.run import local_runner, run_sweep

from .conftest import sweep_spec


def strip(table):  # everything but the CPU time
    return [{k: v for k, v in r.items() if k != "cpu_s"} for r in table]


def test_a_grid_sweep_writes_a_table_and_a_map_and_the_values_respond(short_scenario, tmp_path):
    spec = sweep_from_mapping(sweep_spec(short_scenario))
    res = run_sweep(spec, tmp_path / "s", workers=2, progress=False)
    table = res["table"]
    assert res["total"] == 4 and res["ran"] == 4 and len(table) == 4
    assert {(r["tmaf.alpha_z"], r["rates.scale"]) for r in table} == {(0.4, 0.5), (0.4, 1.0), (0.8, 0.5), (0.8, 1.0)}
    assert all(r["push_peak_z"] is not None and not r["crash"] for r in table)
    peak = {(r["tmaf.alpha_z"], r["rates.scale"]): r["push_peak_z"] for r in table}
    assert peak[(0.8, 1.0)] < peak[(0.4, 0.5)]  # more microstep and more ticks: a smaller dip
    header = (tmp_path / "s" / "results.csv").read_text().splitlines()[0]
    assert header.startswith("controller,seed,tmaf.alpha_z,rates.scale,push_peak_z")
    assert res["files"]["map0_tmdc"].stat().st_size > 10_000
    assert len(json.loads((tmp_path / "s" / "results.json").read_text())["rows"]) == 4


def test_maps_drawn_at_once_in_forked_processes_are_those_drawn_one_by_one(short_scenario, tmp_path, monkeypatch):
    """Three maps: the second and third are drawn in forked processes. When those fail, this
    process draws them itself: the same files, byte for byte, and nothing is missing."""
    import os

    from tmdc_console.sweep import run

    maps = [{"x": "tmaf.alpha_z", "y": "rates.scale", "metric": m} for m in ("push_peak_z", "hover_rmse_z", "crash_rate")]
    spec = sweep_from_mapping(sweep_spec(short_scenario, maps=maps))
    first = run_sweep(spec, tmp_path / "m", workers=2, progress=False)["files"]
    drawn = {k: first[k].read_bytes() for k in ("map0_tmdc", "map1_tmdc", "map2_tmdc")}
    parent, draw, here = os.getpid(), run._draw_map, []  # noqa: SLF001 - wraps the map drawing to see which process runs it

    def fails_when_forked(path, *args):
        if os.getpid() != parent:
            os._exit(3)
        here.append(path.name)
        draw(path, *args)

    monkeypatch.setattr(run, "_draw_map", fails_when_forked)
    for k in drawn:
        first[k].unlink()
    again = run_sweep(spec, tmp_path / "m", workers=2, progress=False)  # resumed: nothing flies
    assert again["ran"] == 0
    assert sorted(here) == sorted(first[k].name for k in drawn)  # all three drawn here in the end
    assert {k: again["files"][k].read_bytes() for k in drawn} == drawn


def test_an_interrupted_sweep_resumes_without_rerunning_finished_cases(short_scenario, tmp_path):
    spec = sweep_from_mapping(sweep_spec(short_scenario))
    flown: list[str] = []

    def interrupted(cases, workers, progress=True, desc="", on_row=None):
        # the user hits Ctrl-C after two runs
        for i, c in enumerate(cases[:2]):
            from tmdc_console.flights.case import run_case

            on_row(i, run_case(c))
            flown.append(c.tag)
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        run_sweep(spec, tmp_path / "r", runner=interrupted, progress=False)
    assert len((tmp_path / "r" / "cases.jsonl").read_text().splitlines()) == 2

    def counting(cases, workers, progress=True, desc="", on_row=None):
        flown.extend(c.tag for c in cases)
        return local_runner(cases, workers, progress=False, on_row=on_row)

    res = run_sweep(spec, tmp_path / "r", workers=2, runner=counting, progress=False)
    assert res["skipped"] == 2 and res["ran"] == 2 and len(res["table"]) == 4
    assert len(flown) == 4 and len(set(flown)) == 4  # every case flown exactly once overall
    again = run_sweep(spec, tmp_path / "r", runner=counting, progress=False)
    assert again["ran"] == 0 and strip(again["table"]) == strip(res["table"])


def test_local_and_ray_give_identical_tables(short_scenario, tmp_path):
    ray = pytest.importorskip("ray", reason="Ray is an optional extra; the test command installs it")
    from tmdc_console.sweep.ray_runner import ray_runner

    spec = sweep_from_mapping(
        sweep_spec(short_scenario, controllers=["tmdc", "da"], parameters={"tmaf.alpha_z": {"values": [0.4, 0.8]}}, maps=[])
    )
    local = run_sweep(spec, tmp_path / "local", workers=2, progress=False)
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    try:
        on_ray = run_sweep(spec, tmp_path / "ray", runner=ray_runner(None), progress=False)
    finally:
        ray.shutdown()
    assert on_ray["total"] == local["total"] == 4
    assert strip(on_ray["table"]) == strip(local["table"])


@pytest.mark.parametrize(
    "change, words",
    [
        ({"parameters": {"tmaf.alpha_q": {"values": [1]}}}, "parameters.tmaf.alpha_q: unknown parameter"),
        ({"parameters": {"tmaf.alpha_z": {"values": []}}}, "parameters.tmaf.alpha_z: values is empty"),
        ({"parameters": {"tmaf.alpha_z": {"range": [2, 1]}}}, "low < high"),
        ({"parameters": {"pid_v.kp_*": {"values": [1]}}}, "needs scale"),
        ({"parameters": {"rates.scale": {"scale": [1]}}}, "not scale"),
        ({"parameters": {}}, "give at least one parameter"),
        ({"controllers": ["pid"]}, "unknown controller 'pid'"),
        ({"metrics": {"m": "hover:rmse"}}, "metrics.m: bad metric path"),
        ({"maps": [{"x": "tmaf.beta_z", "y": "rates.scale", "metric": "push_peak_z"}]}, "maps[0].x"),
        ({"speed": 2}, "speed: Extra inputs are not permitted"),
    ],
)
def test_bad_specs_are_refused_naming_the_key(short_scenario, change, words):
    with pytest.raises(SweepError) as exc:
        sweep_from_mapping(sweep_spec(short_scenario, **change), "my_sweep.yaml")
    assert str(exc.value).startswith("my_sweep.yaml: ") and words in str(exc.value), str(exc.value)


def test_a_scenario_parameter_needs_its_event(short_scenario, tmp_path):
    spec = sweep_from_mapping(sweep_spec(short_scenario, parameters={"payload.mass": {"values": [0.5]}}, maps=[]))
    with pytest.raises(SweepError, match="payload.mass: scenario 'short_push' has no grasp event"):
        run_sweep(spec, tmp_path / "x", progress=False)


def test_shipped_specs_load():
    from tmdc_console.sweep import load_sweep
    from tmdc_console.sweep.design import build_cases
    from tmdc_console.sweep.spec import load_tune

    assert len(build_cases(load_sweep("paper_ablation"))) > 100
    assert load_tune("tune_tmdc_z").trials >= 10
