"""Log review on real flights recorded by others (``logs/fixtures/real-logs``, BSD PX4 ULogs).

The truth is what the fixtures' README measured from the files (times from the first position
sample, t = 0 of the review): take-offs and landings by PX4's own land detector, arming, the
hover thrust. Each test here failed before the review held on real logs: phases overlapped or
ran while disarmed, events were invented at take-off, a touchdown's 78 m/s^2 went unreported,
rates read 0.00 Hz, compare "passed" a crashed simulation, replay's thrust correlation was -0.49.
"""

from __future__ import annotations

import html
import json
from pathlib import Path

import numpy as np
import pytest

from tmdc_console.cli import main
from tmdc_console.logio import LogError, compare_log, fit_vehicle, load_log, log_metrics, replay_log, to_trace
from tmdc_console.logio.model import FlightLog
from tmdc_console.vehicle import load_vehicle

from .ulog_cut import cut_ulog

REAL = Path(__file__).resolve().parents[2] / "logs" / "fixtures" / "real-logs"


def real(name: str) -> Path:
    return REAL / f"{name}.ulg"


#: the fixtures' ground truth: flights (take-off, landing) by PX4's land detector, hover thrust (%)
TRUTH: dict[str, dict] = {
    "pyulog_sample": {"flights": [], "hover": None, "armed": []},
    "pyulog_sample_log_small": {"flights": [(2.4, 3.5)], "hover": None, "armed": [(None, 5.5)]},
    "pyulog_sample_logging_tagged_and_default_params": {"flights": [], "hover": None, "armed": []},
    "yuneec_parameterchange": {"flights": [(18.0, 60.4)], "hover": 56.3, "armed": [(17.6, 63.5)]},
}
TOL = 0.15  # s: the README's times are rounded to 0.1 s


def check_partition(log: FlightLog) -> None:
    """Ordered, contiguous, covering the pose span (to a grid step), each index once per kind."""
    ph = log.phases
    assert ph, "a log with a pose has phases"
    assert ph[0].start == pytest.approx(float(log["pose"].t[0]), abs=0.011)
    assert ph[-1].end == pytest.approx(float(log["pose"].t[-1]), abs=0.011)
    for a, b in zip(ph, ph[1:], strict=False):
        assert a.end == b.start and a.start < a.end, (a, b)
    for kind in {p.kind for p in ph}:
        assert [p.index for p in ph if p.kind == kind] == list(range(sum(p.kind == kind for p in ph)))
    for p in ph:
        if p.kind == "ground":
            continue
        i = ph.index(p)
        assert p.kind != "takeoff" or i == 0 or ph[i - 1].kind == "ground", "a take-off follows the ground"
        assert p.kind != "land" or i == len(ph) - 1 or ph[i + 1].kind == "ground", "a landing ends on the ground"


@pytest.fixture(scope="module")
def logs() -> dict[str, FlightLog]:
    return {name: load_log(real(name)) for name in TRUTH}


@pytest.mark.parametrize("name", list(TRUTH))
def test_phases_follow_the_logs_own_state(logs: dict[str, FlightLog], name: str) -> None:
    log, truth = logs[name], TRUTH[name]
    check_partition(log)
    flights = [(p.start, None) for p in log.phases if p.kind == "takeoff"]
    lands = [p.end for p in log.phases if p.kind == "land"]
    assert len(flights) == len(truth["flights"]) == len(lands), log.phases
    for (t_on, t_off), (to, _), ld in zip(truth["flights"], flights, lands, strict=True):
        assert abs(to - t_on) < TOL and abs(ld - t_off) < TOL, (log.phases, truth)
    if truth["flights"]:
        assert log.info["phase_source"].startswith("land detector (vehicle_land_detected)")
    arms = [e for e in log.events if e.kind in ("arm", "disarm")]
    for on, off in truth["armed"]:
        if on is not None:
            assert any(e.kind == "arm" and abs(e.t - on) < TOL for e in arms)
        assert any(e.kind == "disarm" and abs(e.t - off) < TOL for e in arms)
    for p in log.phases:  # nothing flies while disarmed
        if p.kind != "ground":
            assert not any(e.kind == "disarm" and p.start < e.t < p.end for e in arms)


@pytest.mark.parametrize("name", list(TRUTH))
def test_no_invented_events(logs: dict[str, FlightLog], name: str) -> None:
    """None of the real logs has a grasp, a release or a push: none is reported."""
    log = logs[name]
    assert not [e for e in log.events if e.kind in ("grasp", "release", "push")], log.events
    touchdowns = [e for e in log.events if e.kind == "touchdown"]
    assert len(touchdowns) == len(TRUTH[name]["flights"])
    assert log_metrics(log).thrust_saturated_s == 0.0, "zero thrust on the ground is not saturation"


def test_hard_touchdown_is_reported_as_a_landing(logs: dict[str, FlightLog]) -> None:
    log = logs["yuneec_parameterchange"]
    (td,) = [e for e in log.events if e.kind == "touchdown"]
    assert td.params["hard"] and td.params["peak_accel"] > 60.0, td
    assert 59.0 < td.t < 60.5, "at the impact, inside the landing"
    land = log.phase("land")
    assert land.start < td.t <= land.end


def test_the_fallback_is_shown_beside_the_state(logs: dict[str, FlightLog]) -> None:
    """Both detectors' take-offs and landings are kept; where they disagree by more than 1 s, both
    are listed (the small VTOL log: its estimate descends the whole log, the fallback sees no take-off)."""
    yuneec = logs["yuneec_parameterchange"].info["flights"]
    (fb,) = yuneec["fallback"]
    assert abs(fb[0] - 18.0) < 1.0 and abs(fb[1] - 60.4) < 1.0, "position alone agrees within 1 s"
    small = logs["pyulog_sample_log_small"]
    assert small.info["disagreements"], small.info
    assert {d["what"] for d in small.info["disagreements"]} == {"take-off", "landing"}


def test_hover_thrust_from_the_logged_thrust(logs: dict[str, FlightLog]) -> None:
    base = load_vehicle("paper_quad")
    fit = fit_vehicle(logs["yuneec_parameterchange"], base)
    assert fit.hover_thrust_pct == pytest.approx(56.3, abs=0.5)
    assert "actuator_controls_0" in fit.fitted["rotors.max_thrust"]
    lag = fit.kept["rotors.motor_tau"]  # its best lag is the grid's 5 ms edge, at an R^2 that passes
    assert "at the edge of the 5-300 ms grid" in lag and "is under" not in lag, lag
    small = fit_vehicle(logs["pyulog_sample_log_small"], base)
    assert small.hover_thrust_pct is None and "rotors.max_thrust" not in small.fitted
    assert "no hover phase" in small.kept["rotors.max_thrust"], small.kept


def test_info_rates_agree_with_the_report(logs: dict[str, FlightLog], tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """info and metrics.json show the same rates, and no topic with messages reads 0 Hz
    (PX4 logs some with a constant timestamp: their rate is the count over the log's span)."""
    path = real("yuneec_parameterchange")
    assert main(["logs", "info", str(path), "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    assert main(["logs", "report", str(path), "--out", str(tmp_path / "r")]) == 0
    report = json.loads((tmp_path / "r" / "metrics.json").read_text())
    rates = {t["topic"]: t["rate_hz"] for t in info["topics"]}
    assert rates == {t["topic"]: t["rate_hz"] for t in report["topics"]}
    assert info["roles"]["pose"]["rate_hz"] == report["log"]["roles"]["pose"]["rate_hz"] == rates["vehicle_local_position"]
    assert all(t["rate_hz"] > 0 for t in info["topics"] if t["count"] > 1), info["topics"]
    assert next(t for t in info["topics"] if t["topic"] == "commander_state")["stamps"] == "unusable"
    assert info["clock"].startswith("ULog timestamps") and "vehicle_local_position" in info["clock"]
    assert report["log"]["clock"] == info["clock"]
    page = (tmp_path / "r" / "report.html").read_text()
    assert html.escape(info["clock"]) in page and "land detector" in page


def test_replay_on_a_px4_flight_follows_its_thrust(logs: dict[str, FlightLog]) -> None:
    """Before: correlation -0.49 (TMAF's accumulator ramped to 0 % open loop)."""
    res = replay_log(logs["yuneec_parameterchange"], "tmdc")
    assert res.stats["thrust"]["corr"] > 0.5, res.stats
    assert abs(res.stats["thrust"]["mean"]) < 6.0 and res.hover_thrust == pytest.approx(56.3, abs=0.5)
    with pytest.raises(LogError, match="no airborne stretch"):
        replay_log(logs["pyulog_sample"])


def test_compare_on_a_px4_flight_holds(logs: dict[str, FlightLog]) -> None:
    """Before: the simulated landing hit the ground at 0.7 m/s (a crash) and compare said nothing."""
    res = compare_log(logs["yuneec_parameterchange"], load_vehicle("paper_quad"))
    assert res.ok, res.problems
    assert res.coverage > 0.9 and not res.metrics["sim"]["crash"]
    assert res.residuals["z"]["rmse"] < 0.2 and abs(res.residuals["thrust"]["mean"] - (56.3 - 52.1)) < 2.0
    with pytest.raises(LogError, match="no flight"):
        compare_log(logs["pyulog_sample"], load_vehicle("paper_quad"))


# ---- truncations: every boundary at the first and last sample, single-message and empty topics
YUNEEC_CUTS = [
    {"end": 18.0},  # ends at the land detector's take-off
    {"end": 18.4},  # during the climb
    {"end": 40.0},  # in the hover: ends airborne, no landing in it
    {"end": 58.1},  # at the start of the descent
    {"end": 59.46},  # at the touchdown impact
    {"end": 60.45},  # touchdown is the last position sample (the IndexError)
    {"end": 63.47},  # at the disarm
    {"start": 17.6},  # at the arm
    {"start": 18.0},  # at the take-off
    {"start": 19.1},  # after the climb: starts airborne, no take-off in it
    {"start": 40.0, "end": 45.0},  # airborne throughout
    {"start": 58.1},  # in the descent
    {"start": 60.45},  # at the landing
    {"drop": ("vehicle_land_detected",)},  # empty topic: arming + fallback
    {"drop": ("vehicle_land_detected", "vehicle_status", "actuator_armed")},  # the fallback alone
    {"drop": ("sensor_combined",)},  # no IMU
    {"drop": ("actuator_controls_0", "vehicle_attitude_setpoint", "vehicle_rates_setpoint", "actuator_outputs")},  # no thrust
    {"single": ("vehicle_land_detected",)},  # one message: landed at the start
    {"single": ("vehicle_status", "actuator_armed")},
]
SMALL_CUTS = [{"end": 2.36}, {"start": 2.36}, {"end": 3.5}, {"start": 3.5}, {"single": ("vehicle_attitude_setpoint",)}]
CASES = [("yuneec_parameterchange", c) for c in YUNEEC_CUTS] + [("pyulog_sample_log_small", c) for c in SMALL_CUTS]


def _case_id(case: tuple[str, dict]) -> str:
    name, cut = case
    return name.split("_")[0] + "-" + "-".join(f"{k}={v if not isinstance(v, tuple) else '+'.join(v)}" for k, v in cut.items())


@pytest.mark.parametrize("case", CASES, ids=[_case_id(c) for c in CASES])
def test_truncated_real_logs_review_cleanly(case: tuple[str, dict], tmp_path: Path) -> None:
    """Every cut reads, partitions, fits and scores without a traceback, and what is detected
    is the truth inside the cut: a take-off or landing the cut left out is not invented."""
    name, cut = case
    path = cut_ulog(real(name), tmp_path / f"{name}.ulg", **cut)
    log = load_log(path)
    check_partition(log)
    shift = _pose_start(real(name), cut.get("start"))
    window = (cut.get("start", -np.inf), cut.get("end", np.inf))
    key = "state" if "state" in log.info["flights"] else "fallback"
    tol = TOL if key == "state" else 1.0
    truth = [(a, b) for a, b in TRUTH[name]["flights"] if b > window[0] and a < window[1]]
    found = log.info["flights"][key]
    if "single" in cut and "vehicle_land_detected" in cut["single"]:
        tol = 1.0  # its one message is held 5 s, the fallback decides after that
    assert len(found) <= max(len(truth), 1), (found, truth)
    for (a, b), (fa, fb) in zip(truth, found, strict=False):
        if fa is not None:
            assert a > window[0] - tol and abs(fa + shift - a) < tol, (found, truth, shift)
        if fb is not None:
            assert b < window[1] + tol and abs(fb + shift - b) < tol, (found, truth, shift)
    assert not [e for e in log.events if e.kind in ("grasp", "release", "push")]
    if any(p.kind != "ground" for p in log.phases):
        fit_vehicle(log, load_vehicle("paper_quad"))
    else:  # a cut with no flight in it: the fit refuses, plainly
        with pytest.raises(LogError, match="no flight in the log"):
            fit_vehicle(log, load_vehicle("paper_quad"))
    log_metrics(log)
    to_trace(log)


def _pose_start(path: Path, start: float | None) -> float:
    """Where a cut starting at ``start`` puts its t = 0, on the uncut log's clock."""
    if start is None:
        return 0.0
    t = load_log(path, detect=False)["pose"].t
    return float(t[np.searchsorted(t, start - 1e-6)])


def test_a_single_pose_sample_is_refused_clearly(tmp_path: Path) -> None:
    path = cut_ulog(real("yuneec_parameterchange"), tmp_path / "one.ulg", single=("vehicle_local_position",))
    with pytest.raises(LogError, match="vehicle_local_position has 1 message"):
        load_log(path)


def test_cli_on_a_cut_log_never_tracebacks(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """The reported crash: ``logs info|report|fit`` on a flight whose touchdown is the last sample.
    The land detector's "landed" comes 0.06 s after the last position sample: the log's state
    ends airborne, and the fallback's landing is shown beside it, not emitted as an event."""
    path = cut_ulog(real("yuneec_parameterchange"), tmp_path / "cut.ulg", end=60.45)
    assert main(["logs", "info", str(path)]) == 0
    assert main(["logs", "report", str(path), "--out", str(tmp_path / "rep")]) == 0
    assert main(["logs", "fit", str(path), "--out", str(tmp_path / "fit.yaml")]) == 0
    out = capsys.readouterr().out
    assert "decided by: land detector" in out and "landing at none (log's state) vs 59.6" in out
    assert "touchdown" not in out.split("events:")[1].split("\n")[0], "no event inside an airborne phase"
    assert "# fitted: hover thrust" in (tmp_path / "fit.yaml").read_text()
