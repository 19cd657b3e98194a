"""The fit checked against what the autopilot knew, and parameter changes as events.

The case is a flight recorded in the simulator written as a PX4 ULog (:mod:`.simlogs`) with
PX4's ``hover_thrust_estimate`` (synthesized with the estimator's own law), ``MPC_THR_HOVER``
and parameter changes in flight. The truth is the simulated vehicle's hover thrust, m g / (4
max thrust per rotor) from its vehicle file.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from tmdc_console.cli import main
from tmdc_console.logio import LogError, fit_vehicle, load_log
from tmdc_console.vehicle import load_vehicle

from . import simlogs as S
from .test_real_logs import real

SIM = load_vehicle("paper_quad_bare")
TRUE_HOVER = 100.0 * SIM.mass * 9.81 / (4.0 * SIM.rotors.max_thrust)  # %
CHANGES = [(12.0, "MPC_THR_HOVER", 0.42), (20.0, "MPC_XY_VEL_MAX", 8.0)]


@pytest.fixture(scope="module")
def normal() -> S.SimFlight:
    return S.fly("normal")


@pytest.fixture(scope="module")
def px4_log(normal: S.SimFlight, tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("hte") / "sitl.ulg"
    return S.to_ulog(normal, path, hte=True, params={"MPC_THR_HOVER": 0.5, "MPC_XY_VEL_MAX": 12.0}, changes=CHANGES)


def test_fit_beside_the_autopilots_estimate(px4_log: Path) -> None:
    """The fit and PX4's estimate agree with the truth, are printed side by side, and agree."""
    fit = fit_vehicle(load_log(px4_log), load_vehicle("paper_quad"))
    ap = fit.autopilot
    assert fit.hover_thrust_pct == pytest.approx(TRUE_HOVER, abs=1.5)
    assert ap.estimate_pct == pytest.approx(TRUE_HOVER, abs=1.5) and ap.estimate_where == "where the vehicle holds height"
    assert ap.param_pct == pytest.approx(50.0) and [c["value_pct"] for c in ap.param_changes] == [pytest.approx(42.0)]
    assert ap.verdict.startswith("the fit and PX4's estimate agree"), ap.verdict


@pytest.mark.parametrize("bias", [-1.2, 1.2])
def test_fit_holds_with_an_accelerometer_bias(normal: S.SimFlight, bias: float, tmp_path: Path) -> None:
    """Where the vehicle holds height its vertical acceleration is zero: a biased accelerometer
    (1.2 m/s^2 reads 57 % for a 50 % hover through g / (g + a_z)) must not move the fit."""
    log = load_log(S.to_ulog(normal, tmp_path / "b.ulg", accel_bias=bias, params={"MPC_THR_HOVER": 0.5}))
    fit = fit_vehicle(log, load_vehicle("paper_quad"))
    assert fit.hover_thrust_pct == pytest.approx(TRUE_HOVER, abs=1.5)
    assert "trust the fit" in fit.autopilot.verdict and "MPC_THR_HOVER is a setting" in fit.autopilot.verdict


def test_parameter_changes_are_events_in_info_and_report(
    px4_log: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    log = load_log(px4_log)
    changes = [(e.params["name"], e.params["was"], e.params["value"]) for e in log.events if e.kind == "param"]
    assert changes == [("MPC_THR_HOVER", 0.5, pytest.approx(0.42)), ("MPC_XY_VEL_MAX", 12.0, 8.0)]
    t_first = float(log["pose"].t[0])
    assert [round(e.t - t_first) for e in log.events if e.kind == "param"] == [
        12 - round(float(S.fly("normal").t[0])),
        20 - round(float(S.fly("normal").t[0])),
    ]
    assert main(["logs", "info", str(px4_log)]) == 0
    out = capsys.readouterr().out
    assert "param" in out and "MPC_THR_HOVER 0.5 -> 0.42" in out
    assert main(["logs", "report", str(px4_log), "--out", str(tmp_path / "r")]) == 0
    metrics = json.loads((tmp_path / "r" / "metrics.json").read_text())
    assert [e["params"]["name"] for e in metrics["log"]["events"] if e["kind"] == "param"] == ["MPC_THR_HOVER", "MPC_XY_VEL_MAX"]
    assert "MPC_THR_HOVER" in (tmp_path / "r" / "report.html").read_text()


def test_the_real_logs_five_parameter_changes() -> None:
    """The fixture named for them: five in-flight changes of MPC_YAW_MODE / MPC_YAW_EXPO."""
    log = load_log(real("yuneec_parameterchange"))
    changes = [e for e in log.events if e.kind == "param"]
    assert [e.params["name"] for e in changes] == ["MPC_YAW_MODE", "MPC_YAW_EXPO", "MPC_YAW_MODE", "MPC_YAW_MODE", "MPC_YAW_EXPO"]
    assert all(18.0 < e.t < 60.4 for e in changes), "all in flight"


def test_fit_cli_names_the_autopilots_number_and_refuses_without_flight(
    px4_log: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["logs", "fit", str(px4_log), "--out", str(tmp_path / "f.yaml")]) == 0
    out = capsys.readouterr().out
    assert "PX4 hover_thrust_estimate" in out and "MPC_THR_HOVER 50.0 %, 42.0 % from" in out and "trust:" in out
    assert main(["logs", "fit", str(real("pyulog_sample")), "--out", str(tmp_path / "g.yaml")]) == 2
    assert "no flight in the log" in capsys.readouterr().err
    assert not (tmp_path / "g.yaml").exists()
    with pytest.raises(LogError, match="nothing to fit"):
        fit_vehicle(load_log(real("pyulog_sample")), load_vehicle("paper_quad"))
