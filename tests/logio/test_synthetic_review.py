"""The review on bags in the shapes other teams record -- mavros ROS 1, mavros ROS 2 (sqlite3 and
MCAP), PX4's uXRCE-DDS bridge (px4_msgs) -- written with rosbags, and the manual's log-review table.

Synthetic, so they check the readers (every state, thrust and motor topic, both storages,
empty and single-message topics), not the detectors; the real logs do that
(``test_real_logs.py``).
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest
import yaml

from tmdc_console.logio import fit_vehicle, load_log
from tmdc_console.vehicle import load_vehicle

from . import missions as M
from . import review_table as RT
from . import writers as W

PAGE = Path(__file__).resolve().parents[2] / "docs" / "flight-logs.md"


@pytest.fixture(scope="module")
def written(tmp_path_factory: pytest.TempPathFactory) -> dict[str, tuple[Path, M.Mission]]:
    return RT.write_all(tmp_path_factory.mktemp("synthetic"))


def test_log_review_page_table_is_generated_from_the_fixtures(written: dict, tmp_path: Path) -> None:
    """The flight-log page (``docs/flight-logs.md``) quotes, verbatim, the truth-vs-detected tables
    built from every fixture and transformed case (``python -m tests.logio.review_table`` prints them)."""
    assert RT.tables(written, tmp_path).strip() in PAGE.read_text()


@pytest.mark.parametrize("name", list(RT.SYNTHETIC))
def test_synthetic_bags_read_every_state_and_thrust_topic(written: dict, name: str) -> None:
    path, m = written[name]
    log = load_log(path)
    fmt = RT.SYNTHETIC[name][1]
    assert log.format == {"ros1": "ros1", "mcap": "ros2-mcap", "sqlite3": "ros2-sqlite3"}[fmt]
    for role in ("state", "landed", "motors"):
        assert log.has(role), (role, log.series.keys())
    assert not [n for n in log.notes if "shipped" in n or "no definition" in n], "types decoded from the file's definitions"
    assert log.info["phase_source"].startswith("land detector")
    found = log.info["flights"]["state"]
    assert len(found) == len(m.detector_flights())
    for (a, b), (fa, fb) in zip(m.detector_flights(), found, strict=True):
        assert (a is None) == (fa is None) and (b is None) == (fb is None)
        assert a is None or abs(fa - a) < 0.15
        assert b is None or abs(fb - b) < 0.15
    for series in log.series.values():  # no message lost
        assert len(series) == next(t.count for t in log.topics if t.topic == series.topic)
    assert fit_vehicle(log, load_vehicle("paper_quad")).hover_thrust_pct == pytest.approx(m.hover_pct, abs=0.5)


def _without(msgs: W.Msgs, *topics: str) -> W.Msgs:
    return [x for x in msgs if x[0] not in topics]


def test_px4_motor_outputs_are_a_thrust_source(tmp_path: Path) -> None:
    """Without vehicle_thrust_setpoint the thrust is the mean of actuator_motors (NaN = stopped)."""
    m = M.missions()["px4-grasp"]
    ts = W.typestore()
    bag = W.write_ros2(tmp_path / "px4", _without(M.px4_messages(m, ts), "/fmu/in/vehicle_thrust_setpoint"), ts, "mcap")
    log = load_log(bag)
    assert "actuator_motors" in log.info["thrust_source"]
    assert fit_vehicle(log, load_vehicle("paper_quad")).hover_thrust_pct == pytest.approx(m.hover_pct, abs=0.5)


def test_mavros_rc_out_with_the_pwm_range_of_a_mapping_file(tmp_path: Path) -> None:
    """Without AttitudeTarget the thrust is the RC out PWM, over the range a mapping file gives;
    without one, the phases read the outputs against their own idle and hover, and the fit
    refuses a hover thrust that would rest on an assumed 1000-2000 us range (said, with the
    log's own levels)."""
    m = M.missions()["mavros-one-flight"]
    ts = W.typestore(ros1=True)
    bag = W.write_ros1(tmp_path / "rc.bag", _without(M.mavros_messages(m, ts, ros1=True), "/mavros/setpoint_raw/attitude"), ts)
    plain = load_log(bag)
    assert "/mavros/rc/out" in plain.info["thrust_source"] and any("1000-2000 us" in n for n in plain.notes)
    base = load_vehicle("paper_quad")
    unranged = fit_vehicle(plain, base)
    assert unranged.hover_thrust_pct is None and "range is not known" in unranged.kept["rotors.max_thrust"]
    assert f"hover output is {1000 + 10 * m.hover_pct:.0f} us" in unranged.kept["rotors.max_thrust"]
    mapping = tmp_path / "rig.yaml"
    mapping.write_text(yaml.safe_dump({"roles": {"motors": [{"topic": "/mavros/rc/out", "range": [1100, 1900], "motors": 4}]}}))
    ranged = load_log(bag, mapping)
    expected = 100 * (1000 + 10 * m.hover_pct - 1100) / 800  # the same PWM read over 1100-1900 us
    assert fit_vehicle(ranged, base).hover_thrust_pct == pytest.approx(expected, abs=0.6)


def test_empty_and_single_message_state_topics(tmp_path: Path) -> None:
    """An extended_state topic with no message and a state topic with one: the review falls back
    to the arming state and the position, and says so."""
    m = M.missions()["mavros-one-flight"]
    ts = W.typestore()
    msgs = M.mavros_messages(m, ts, ros1=False)
    msgs = [
        (t, ty, [] if t == "/mavros/extended_state" else items[:1] if t == "/mavros/state" else items) for t, ty, items in msgs
    ]
    bag = W.write_ros2(tmp_path / "cut", msgs, ts, "mcap")
    log = load_log(bag)
    assert not log.has("landed") and len(log["state"]) == 1
    # its one "disarmed" is held 5 s, not for the whole flight: the fallback decides after that
    assert log.info["phase_source"].startswith("arming (/mavros/state) + fallback detector")
    (fl,) = log.info["flights"]["fallback"]
    (truth,) = m.flights()
    assert abs(fl[0] - truth[0]) < 0.6 and abs(fl[1] - truth[1]) < 0.6
    assert any("/mavros/extended_state has no messages" in n for n in log.notes)


def test_a_log_airborne_throughout_has_no_takeoff_or_landing(written: dict) -> None:
    """The vision-pose flight (z 0.43-2.54 m, never on the ground): neither the log's state nor
    the fallback (thrust 57 % throughout: no rest on the ground) finds a take-off or landing."""
    path, _ = written["mavros ROS 1: vision pose, airborne throughout"]
    log = load_log(path)
    assert log.info["flights"] == {"fallback": [(None, None)], "state": [(None, None)]}
    assert {p.kind for p in log.phases} <= {"hover", "move"}
    assert not [e for e in log.events if e.source == "detected"]
    z = log["pose"]["p"][:, 2]
    assert 0.4 < np.min(z) and np.max(z) < 2.6


def test_compare_fails_loudly_when_the_simulation_does_not_hold(
    written: dict, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """A vehicle file with a 250 ms motor lag tips over 2.7 s into the log's 20 s flight: compare
    says the simulated flight crashed and how little was compared, and exits 1 (it said nothing
    and exited 0)."""
    from tmdc_console.cli import main
    from tmdc_console.vehicle import VEHICLE_DIR

    path, _ = written["mavros ROS 2 sqlite3: one flight, set points"]
    data = yaml.safe_load((VEHICLE_DIR / "paper_quad.yaml").read_text())
    data["rotors"]["motor_tau"], data["name"] = 0.25, "laggy"
    laggy = tmp_path / "laggy.yaml"
    laggy.write_text(yaml.safe_dump(data))
    assert main(["logs", "compare", str(path), "--vehicle", str(laggy)]) == 1
    err = capsys.readouterr().err
    assert "the simulated flight crashed" in err and "airborne are compared" in err
    assert "simulating" not in err and "sim s/s" not in err, "no progress bar when stderr is not a terminal"
    assert main(["logs", "compare", str(path), "--vehicle", "paper_quad"]) == 0


def test_compare_sizes_the_workspace_from_the_log(tmp_path: Path) -> None:
    """A flight 6 m out (the simulator's default box is 4 m): flown, not "left the workspace"."""
    from tmdc_console.logio import compare_log

    far = M.Mission(
        [(0.0, 0, 0, 0.0), (3.0, 0, 0, 0.0), (6.0, 0, 0, 1.0), (14.0, 6.0, 0, 1.0), (18.0, 6.0, 0, 1.0), (21.0, 6.0, 0, 0.0)],
        24.0,
        armed=(1.0, 23.0),
    )
    ts = W.typestore()
    bag = W.write_ros2(tmp_path / "far", M.mavros_messages(far, ts, setpoints=True), ts, "mcap")
    res = compare_log(load_log(bag), load_vehicle("paper_quad"))
    assert res.ok, res.problems
    assert np.nanmax(res.sim_trace.p[:, 0]) > 5.5, "the simulated vehicle got there too"
    (note,) = [n for n in res.notes if n.startswith("simulated workspace")]
    assert float(re.search(r"\+-([\d.]+) x", note).group(1)) > 6.0, note
    assert res.residuals["x"]["rmse"] < 0.5
