"""`tmdc-console bench`: the smoke version runs end to end, and the tables' numbers come from runs.

The quick run (seed 0, a 2-trial tuning, ~1-2 min on 2 cores) is flown once for the module.
The last test checks the committed full run (sim/bench/results.json) against the shipped
tuned profiles: if the simulator or the controller changes, rerun `tmdc-console bench`.
"""

from __future__ import annotations

import json

import pytest

from tmdc_console.bench.experiments import CONTROLLERS, LABELS, doc_controllers
from tmdc_console.cli import main as cli
from tmdc_console.flights.case import REPO_ROOT, resolve_gains
from tmdc_console.loop.headless import run_headless
from tmdc_console.profiles import load_profile

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def quick(tmp_path_factory):
    out = tmp_path_factory.mktemp("bench_quick")
    rc = cli(["bench", "--quick", "--out", str(out), "--workers", "2", "--quiet"])
    assert rc == 0
    return out, json.loads((out / "results.json").read_text())


def _metric(doc, row_id, metric_id):
    row = next(r for r in doc["rows"] if r["id"] == row_id)
    return row, next(m for m in row["metrics"] if m["id"] == metric_id)


def _rerun(row, metric, ctrl, gain_set, seed, profiles):
    """The same run through the public single-run path (`tmdc-console run`'s function)."""
    gains = resolve_gains(profiles[ctrl] if gain_set == "tuned" else None, {**row["model_overrides"][ctrl], **row["overrides"]})
    res = run_headless(row["scenario"], ctrl, seed=seed, gains=gains, record=False, plots=False)
    path = metric["path"].split(":")
    if path[0] == "event":
        return res.metrics.event(path[1], int(path[2]))[path[3]]
    return res.metrics.phase(path[1], int(path[2]))[path[3]]


def test_quick_bench_writes_a_table_with_every_controller_column(quick):
    out, doc = quick
    md = (out / "results.md").read_text()
    header = next(line for line in md.splitlines() if line.startswith("| experiment | paper TMDC"))
    for c in CONTROLLERS:
        assert f"{LABELS[c]} paper" in header and f"{LABELS[c]} tuned" in header
    table = [line for line in md.split("## Payloads")[0].splitlines() if line.startswith("| hover z RMSE")]
    # label, three paper columns, paper and tuned per controller
    assert len(table) == 3 and all(line.count("|") == 1 + 4 + 2 * len(CONTROLLERS) for line in table)
    for name in ("results.json", "readme_table.md", "push.png", "ablations.png", "summary.png", "tuning.png"):
        assert (out / name).stat().st_size > 1000, name
    # no run failed with an exception (vehicle crashes are results and are listed)
    assert not [f for f in doc["failures"] if f["why"].startswith("error")]
    assert doc["meta"]["quick"] and doc["meta"]["n_failures"] == len(doc["failures"])
    # the numbers are flight numbers: TMDC at the paper's gains dips 5-15 cm on the 15 N push
    # and holds hover z within 3 cm; DA holds the gripper hover within the same band
    _, push = _metric(doc, "hover_push", "peak_z")
    assert 0.05 < push["cells"]["tmdc"]["paper"]["mean"] < 0.15
    _, hov = _metric(doc, "hover_gripper", "rmse_z")
    assert hov["cells"]["tmdc"]["paper"]["mean"] < 0.03 and hov["cells"]["da"]["paper"]["mean"] < 0.03
    # every controller was tuned with the same budget; trial 0 is the paper's gains
    for c in CONTROLLERS:
        t = doc["tuning"][c]
        assert len(t["trials"]) == doc["meta"]["tuning_budget_trials"] == 2
        assert t["trials"][0]["round"] == 0 and t["seeds"] == [100]
        gains, meta = load_profile(out / "profiles" / f"tuned_{c}.yaml")
        assert meta["preset"] == c and meta["budget_trials"] == 2
        best = t["trials"][t["best"]]["overrides"]
        assert all(gains.get(k) == pytest.approx(v) for k, v in best.items())


def test_a_rerun_of_one_row_gives_the_tables_values(quick):
    out, doc = quick
    row, metric = _metric(doc, "hover_push", "peak_z")
    for c in CONTROLLERS:
        for gs in ("paper", "tuned"):
            cell = metric["cells"][c][gs]
            assert cell["seeds"] == [0]
            again = _rerun(row, metric, c, gs, 0, doc["profiles"])
            assert again == pytest.approx(cell["values"][0], rel=1e-12, abs=1e-12), (c, gs)
    # and a row flown with an airframe-model override (MI on the bare frame)
    row, metric = _metric(doc, "hover_bare", "rmse_z")
    assert row["model_overrides"]["mi"] == {"mi.mass": 2.5}
    cell = metric["cells"]["da"]["paper"]
    assert _rerun(row, metric, "da", "paper", 0, doc["profiles"]) == pytest.approx(cell["values"][0], rel=1e-12)


def test_a_shipped_tuned_profile_gives_the_metrics_the_committed_table_reports():
    path = REPO_ROOT / "sim" / "bench" / "results.json"
    doc = json.loads(path.read_text())
    assert not doc["meta"]["quick"]
    row, metric = _metric(doc, "hover_push", "peak_z")
    for c in doc_controllers(doc):  # the committed run's (it may predate a controller)
        profile = REPO_ROOT / "sim" / "profiles" / f"tuned_{c}.yaml"
        assert doc["profiles"][c] == str(profile.relative_to(REPO_ROOT))
        _, meta = load_profile(profile)
        assert meta["preset"] == c and meta["budget_trials"] == doc["meta"]["tuning_budget_trials"]
        cell = metric["cells"][c]["tuned"]
        seed = cell["seeds"][0]
        # exactly what a user gets: the profile file, the CLI's run function, the same seed
        res = run_headless("hover_push", c, seed=seed, gains=profile, record=False, plots=False)
        assert res.metrics.event("push")["peak_z"] == pytest.approx(cell["values"][0], rel=1e-12), c


def test_the_console_lists_and_loads_the_shipped_tuned_profiles(tmp_path):
    from tmdc_console.live.session import Session

    shipped = doc_controllers(json.loads((REPO_ROOT / "sim" / "bench" / "results.json").read_text()))
    s = Session(record=False, profiles_dir=tmp_path)  # the user's folder is empty: the shipped ones are on offer
    try:
        assert {f"tuned_{c}" for c in shipped} <= set(s.book.profiles())
        for c in shipped:
            s.book.load_profile(f"tuned_{c}")
            gains, _ = load_profile(REPO_ROOT / "sim" / "profiles" / f"tuned_{c}.yaml")
            assert s.preset == c and s.gains == gains
    finally:
        s.stop()


def test_a_tuned_profile_that_kept_the_paper_gains_says_so():
    """tuned_da is the paper's table (no trial beat it): its file and the console say so."""
    from tmdc_console.bench.tuner import TuneResult
    from tmdc_console.live.session import Session

    doc = json.loads((REPO_ROOT / "sim" / "bench" / "results.json").read_text())
    s = Session(record=False, profiles_dir=REPO_ROOT / "sim" / "profiles")
    try:
        for c in doc_controllers(doc):
            gains, meta = load_profile(REPO_ROOT / "sim" / "profiles" / f"tuned_{c}.yaml")
            t = doc["tuning"][c]
            res = TuneResult(
                c, t["space"], t["budget"], t["seeds"], doc["tuning"]["_scenario"], t["objective"], t["trials"], t["best"]
            )
            assert meta["identical_to_paper"] is (gains.diff() == {}) is (t["best"] == 0), c
            assert meta["trial_outcomes"] == res.outcomes()  # what the tuner writes, from the committed trials
            preview = s.book.profile_preview(REPO_ROOT / "sim" / "profiles" / f"tuned_{c}.yaml")
            assert preview["identical_to_paper"] is meta["identical_to_paper"]
        _, meta = load_profile(REPO_ROOT / "sim" / "profiles" / "tuned_da.yaml")
        out = meta["trial_outcomes"]
        assert meta["identical_to_paper"] and "IS the paper's table" in meta["note"]
        assert out["better_than_paper"] == 0 and out["crashed"] + out["over_chatter_limit"] + out["feasible_not_better"] == 23
    finally:
        s.stop()
