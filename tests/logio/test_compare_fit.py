"""compare / fit / replay on a "real" flight: the simulator on another vehicle (mass +20 %,
motor lag 70 ms instead of 40 ms), another seed, extra IMU noise and vibration, and a log that
starts DELTA seconds before the flight's t = 0."""

from __future__ import annotations

import pytest

from tmdc_console.cli import main
from tmdc_console.logio import compare_log, fit_vehicle, load_log, replay_log, write_vehicle
from tmdc_console.vehicle import load_vehicle

from . import realflight as RF

DELTA = 7.25  # s


@pytest.fixture(scope="module")
def real(tmp_path_factory: pytest.TempPathFactory) -> dict:
    tmp = tmp_path_factory.mktemp("real")
    heavy = RF.variant_vehicle(tmp / "heavy.yaml")
    rec, result = RF.fly(tmp, heavy)
    (t_grasp,) = [t for t, ev in result.plan.fired if ev.kind == "grasp"]
    return {
        "tmp": tmp,
        "heavy": load_vehicle(heavy),
        "t_grasp": t_grasp,
        "sp_bag": RF.recording_to_mavros(rec, tmp / "with_setpoints", DELTA, setpoints=True),
        "bag": RF.recording_to_mavros(rec, tmp / "no_setpoints", DELTA, setpoints=False, storage="sqlite3"),
    }


def test_compare_recovers_the_offset_and_shows_the_residual(real: dict) -> None:
    log = load_log(real["sp_bag"])
    (grasp,) = [e for e in log.events if e.kind == "grasp"]
    assert abs(grasp.t - (real["t_grasp"] + DELTA)) < 0.1, "the grasp found where it happened"
    res = compare_log(log, load_vehicle("paper_quad"))
    assert res.method == "event"
    assert abs(res.offset_s - DELTA) < 0.05, res.offsets
    assert abs(res.offsets["xcorr"] - DELTA) < 0.5, res.offsets
    # the real vehicle is 20 % heavier: it needs about 10 % more thrust than the nominal file's 52 %
    expected = real["heavy"].hover_thrust_pct - load_vehicle("paper_quad").hover_thrust_pct
    assert abs(res.residuals["thrust"]["mean"] - expected) < 2.5, res.residuals["thrust"]
    assert res.residuals["z"]["rmse"] < 0.08 and res.residuals["x"]["rmse"] < 0.03
    assert res.metrics["log"]["events"][0]["kind"] == "grasp" and res.metrics["sim"]["events"][0]["kind"] == "grasp"


def test_compare_without_setpoints_aligns_on_the_grasp(real: dict) -> None:
    log = load_log(real["bag"])
    assert not log.has("position_setpoint")
    res = compare_log(log, load_vehicle("paper_quad"))
    (t_sim,) = [t for t, k in res.sim_events if k == "grasp"]
    assert abs(t_sim + res.offset_s - (real["t_grasp"] + DELTA)) < 0.1
    assert [next(iter(p)) for p in res.scenario["phases"]] == ["takeoff", "hover", "land"]
    assert abs(res.offsets["xcorr"] - res.offsets["event"]) < 1.0


def test_fit_moves_the_vehicle_toward_the_truth(real: dict) -> None:
    log = load_log(real["bag"])
    base, heavy = load_vehicle("paper_quad"), real["heavy"]
    fit = fit_vehicle(log, base)
    assert abs(fit.hover_thrust_pct - heavy.hover_thrust_pct) < 1.5
    assert abs(fit.hover_thrust_pct - heavy.hover_thrust_pct) < abs(base.hover_thrust_pct - heavy.hover_thrust_pct) / 5
    assert abs(fit.motor_tau - heavy.rotors.motor_tau) < abs(base.rotors.motor_tau - heavy.rotors.motor_tau)
    path = write_vehicle(fit, real["tmp"] / "fitted.yaml")
    fitted = load_vehicle(path)
    assert abs(fitted.hover_thrust_pct - heavy.hover_thrust_pct) < 1.5
    weighed = fit_vehicle(log, base, mass=heavy.mass)
    assert abs(weighed.max_thrust_per_rotor - heavy.rotors.max_thrust) / heavy.rotors.max_thrust < 0.04


def test_replay_commands_follow_the_log(real: dict) -> None:
    log = load_log(real["sp_bag"])
    res = replay_log(log, "tmdc")
    assert res.stats["thrust"]["corr"] > 0.8
    assert res.stats["roll"]["corr"] > 0.8 and res.stats["pitch"]["corr"] > 0.8
    assert res.stats["roll"]["rmse"] < 0.02


def test_cli_logs_commands(real: dict, capsys: pytest.CaptureFixture[str]) -> None:
    out = real["tmp"] / "cli"
    assert main(["logs", "info", str(real["sp_bag"])]) == 0
    text = capsys.readouterr().out
    assert "/mavros/setpoint_raw/attitude" in text and "attitude_setpoint" in text and "grasp" in text
    assert main(["logs", "report", str(real["sp_bag"]), "--out", str(out / "report")]) == 0
    assert {p.name for p in (out / "report").iterdir()} == {"metrics.json", "log.png", "run.png", "report.html"}
    assert main(["logs", "fit", str(real["bag"]), "--out", str(out / "v.yaml")]) == 0
    assert load_vehicle(out / "v.yaml").rotors.max_thrust < 16.0
    assert main(["logs", "replay", str(real["sp_bag"]), "--out", str(out / "replay")]) == 0
    assert (out / "replay" / "replay.png").stat().st_size > 10_000
    assert main(["logs", "compare", str(real["sp_bag"]), "--vehicle", "paper_quad", "--out", str(out / "cmp")]) == 0
    assert "aligned: log time = sim time + 7.2" in capsys.readouterr().out
