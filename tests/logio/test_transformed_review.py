"""The review on logs that differ the ways logs in the wild do, asserted by property.

Each case is a real ULog (``logs/fixtures/real-logs``) or a flight recorded in the simulator
(:mod:`.simlogs`), transformed: motor outputs in other PWM ranges, normalised, with and without
the range; pose only; starting or ending in the air; a long low flight in ground effect; the
land detector missing or late; other rates and clock offsets; a vehicle that never moves. The
truth is the simulator's contact (or the fixture README's), and what is asserted holds for any
log: a log that never moves has no flight; one lift-off gives one take-off and one touchdown,
each an event on the phases' own transition and near the truth; no ground inside the flight.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from tmdc_console.logio import LogError, fit_vehicle, load_log
from tmdc_console.logio.model import FlightLog
from tmdc_console.vehicle import load_vehicle

from . import simlogs as S
from .test_real_logs import check_partition, real
from .ulog_cut import cut_ulog

FALLBACK_TOL = 0.8  # s: the fallback finds lift-off and touchdown from the position, smoothed


def review_holds(log: FlightLog, liftoffs: list[float], touchdowns: list[float], tol: float = FALLBACK_TOL) -> None:
    """The properties every review must have, for a log whose truth (s, on the log's clock) is
    ``liftoffs`` and ``touchdowns`` inside it."""
    check_partition(log)
    ph = log.phases
    takeoffs = [p for p in ph if p.kind == "takeoff"]
    grounds_after_air = [b for a, b in zip(ph, ph[1:], strict=False) if b.kind == "ground" and a.kind != "ground"]
    ev_to = [e for e in log.events if e.kind == "takeoff"]
    ev_td = [e for e in log.events if e.kind == "touchdown"]
    assert len(takeoffs) == len(liftoffs) == len(ev_to), (ph, ev_to, liftoffs)
    assert len(grounds_after_air) == len(touchdowns) == len(ev_td), (ph, ev_td, touchdowns)
    for e, p in zip(ev_to, takeoffs, strict=True):
        assert e.t == p.start, "a take-off event is the transition out of the ground"
    for e, g in zip(ev_td, grounds_after_air, strict=True):
        assert e.t == g.start, "a touchdown event is the transition into the ground"
    for e in ev_to + ev_td:
        assert not any(p.kind != "ground" and p.start < e.t < p.end for p in ph), f"{e.kind} inside a flight phase"
    for truth, p in zip(liftoffs, takeoffs, strict=True):
        assert abs(p.start - truth) < tol, (p, truth)
    for truth, g in zip(touchdowns, grounds_after_air, strict=True):
        assert abs(g.start - truth) < tol, (g, truth)
    for p in ph:  # no invented landing: nothing on the ground between a lift-off and its touchdown
        if p.kind == "ground":
            for a, b in zip(liftoffs, touchdowns, strict=False):
                assert not (a + tol < p.start < b - tol), (p, liftoffs, touchdowns)
    pose = log["pose"]
    if ph[0].kind == "ground":  # a hover holds height: never within 0.1 m of the ground it lifted off from
        ground_z = float(np.median(pose["p"][pose.t < ph[0].end, 2]))
        for p in ph:
            assert p.kind != "hover" or p.target[2] - ground_z > 0.1, (p, ground_z)
    if not log.info["phase_source"].startswith("land detector"):  # the fallback's ground is the ground
        levels = log.info["levels"] or {}
        motors = levels.get("motors") or {}
        for p in (p for p in ph if p.kind == "ground"):
            sel = (pose.t >= p.start) & (pose.t <= p.end)
            xy = pose["p"][sel, :2]
            assert np.ptp(xy, axis=0).max() < 0.5, f"{p}: the vehicle travels {np.ptp(xy, axis=0)} m on the ground"
            if levels.get("cue") == "motors" and log.has("motors"):
                m = log["motors"]
                out = m["raw"][(m.t >= p.start) & (m.t <= p.end)]
                out = out[np.isfinite(out)]
                assert not out.size or np.median(out) < motors["threshold"], f"{p}: motors at flying output on the ground"


def _on_log_clock(log: FlightLog, f: S.SimFlight, window: tuple[float, float] | None = None) -> tuple[list[float], list[float]]:
    """The simulator's lift-off and touchdown inside the log, on the log's clock (t = 0 at its
    first pose sample: the window's start, to a pose period)."""
    lo, hi = window if window is not None else (float(f.t[0]), float(f.t[-1]))
    ups = [a - lo for a, _ in f.all_flights if lo < a < hi]
    downs = [b - lo for _, b in f.all_flights if lo < b < hi]
    return ups, downs


@pytest.fixture(scope="module")
def low() -> S.SimFlight:
    return S.fly("low")


# ---- the long low flight in ground effect, motors in every range, the fallback deciding --------
@pytest.mark.parametrize("case", list(S.PWM_CASES))
def test_low_flight_motors_in_any_range_ulog(low: S.SimFlight, case: str, tmp_path: Path) -> None:
    """No land detector, no thrust set point: the motor outputs (read against the log's own idle
    and hover, whatever their range) and the position decide. One lift-off, one touchdown."""
    motors, ranged = S.PWM_CASES[case]
    log = load_log(S.to_ulog(low, tmp_path / "a.ulg", motors=motors, pwm_params=ranged, land_detector=None, thrust_topic=False))
    assert log.info["levels"]["cue"] == "motors", log.info["levels"]
    review_holds(log, *_on_log_clock(log, low))


@pytest.mark.parametrize("case", list(S.PWM_CASES)[:3])
def test_low_flight_motors_in_any_range_without_arming(low: S.SimFlight, case: str, tmp_path: Path) -> None:
    """Neither a land detector nor an arming state: the output's idle is its lowest steady level."""
    motors, _ = S.PWM_CASES[case]
    path = S.to_ulog(
        low, tmp_path / "a.ulg", motors=motors, pwm_params=False, land_detector=None, status=False, thrust_topic=False
    )
    log = load_log(path)
    assert "lowest steady level" in log.info["levels"]["motors"]["idle_from"]
    review_holds(log, *_on_log_clock(log, low))


@pytest.mark.parametrize("case", list(S.PWM_CASES)[:3])
def test_low_flight_mavros_rc_out_under_motion_capture(low: S.SimFlight, case: str, tmp_path: Path) -> None:
    motors, _ = S.PWM_CASES[case]
    log = load_log(S.to_mavros_bag(low, tmp_path / "a.bag", motors=motors))
    review_holds(log, *_on_log_clock(log, low))


def test_low_flight_pose_only(low: S.SimFlight, tmp_path: Path) -> None:
    """Motion capture alone: a hover at 15 cm is told from the ground by the pose's own stillness
    (on the ground it moves less than a millimetre; hovering, millimetres to centimetres)."""
    log = load_log(S.to_mavros_bag(low, tmp_path / "a.bag", motors=None, imu=False), require=("pose",))
    levels = log.info["levels"]
    assert levels["cue"] == "none" and levels["pose_floor_m"] < 0.001 < levels["pose_air_m"], levels
    review_holds(log, *_on_log_clock(log, low))


@pytest.mark.parametrize("origin", [(2.0, -1.5, 0.8), (0.0, 0.0, -0.35)])
@pytest.mark.parametrize("motors", [None, S.Motors(1000, 1100, 1900)], ids=["pose only", "rc out"])
def test_low_flight_from_another_origin(low: S.SimFlight, origin: tuple, motors: S.Motors | None, tmp_path: Path) -> None:
    """The motion-capture frame elsewhere: a take-off from a table 0.8 m up, or a floor at -0.35 m."""
    log = load_log(S.to_mavros_bag(low, tmp_path / "a.bag", motors=motors, imu=motors is not None, origin=origin))
    review_holds(log, *_on_log_clock(log, low))


@pytest.mark.parametrize("rate", [20.0, 200.0])
def test_low_flight_pose_rates(low: S.SimFlight, rate: float, tmp_path: Path) -> None:
    log = load_log(S.to_mavros_bag(low, tmp_path / "a.bag", motors=S.Motors(1000, 1100, 1900), pose_rate=rate))
    review_holds(log, *_on_log_clock(log, low))


@pytest.mark.parametrize("form", ["ULog, motors", "ULog, thrust set point only", "mavros, RC out and arming", "pose only"])
def test_two_flights_in_one_log(low: S.SimFlight, form: str, tmp_path: Path) -> None:
    """Two lift-offs give two take-offs and two touchdowns, whatever decides."""
    two = S.twice(low)
    if form == "ULog, motors":
        path = S.to_ulog(two, tmp_path / "a.ulg", land_detector=None, thrust_topic=False, pwm_params=False)
    elif form == "ULog, thrust set point only":
        path = S.to_ulog(two, tmp_path / "a.ulg", motors=None, land_detector=None, status=False)
    elif form == "mavros, RC out and arming":
        path = S.to_mavros_bag(two, tmp_path / "a.bag", state=True)
    else:
        path = S.to_mavros_bag(two, tmp_path / "a.bag", motors=None, imu=False)
    log = load_log(path)
    ups, downs = _on_log_clock(log, two)
    assert len(ups) == len(downs) == 2
    review_holds(log, ups, downs)


# ---- the log's own state: it wins, the fallback is shown beside it ------------------------------
@pytest.mark.parametrize("lag", [0.3, 2.0, -1.5])
def test_land_detector_on_time_or_late(low: S.SimFlight, lag: float, tmp_path: Path) -> None:
    """The phases and events follow the land detector (late by ``lag``, or early); a fallback
    more than 1 s away is a disagreement listed beside it, never a second set of events."""
    log = load_log(S.to_ulog(low, tmp_path / "a.ulg", land_detector=lag, clock_offset_s=5000.0, pose_rate=30.0))
    assert log.info["phase_source"].startswith("land detector")
    ups, downs = _on_log_clock(log, low)
    review_holds(log, [u + lag for u in ups], [d + lag for d in downs], tol=0.6)
    fb = log.info["flights"]["fallback"]
    assert len(fb) == 1 and abs(fb[0][0] - ups[0]) < FALLBACK_TOL and abs(fb[0][1] - downs[0]) < FALLBACK_TOL
    assert bool(log.info["disagreements"]) == (abs(lag) > 1.0), log.info["disagreements"]
    assert not [e for e in log.events if e.kind in ("grasp", "release", "push")]


@pytest.mark.parametrize("window", ["starts airborne", "ends airborne"])
def test_logs_that_start_or_end_in_the_air(low: S.SimFlight, window: str, tmp_path: Path) -> None:
    win = (low.liftoff + 6.0, float(low.t[-1])) if window == "starts airborne" else (float(low.t[0]), low.touchdown - 6.0)
    for kind, path in (
        ("ulog", S.to_ulog(low, tmp_path / "a.ulg", land_detector=None, thrust_topic=False, window=win)),
        ("bag", S.to_mavros_bag(low, tmp_path / "a.bag", window=win)),
    ):
        log = load_log(path)
        review_holds(log, *_on_log_clock(log, low, win))
        edge = log.phases[0] if window == "starts airborne" else log.phases[-1]
        assert edge.kind not in ("ground", "takeoff", "land"), (kind, log.phases)


# ---- a vehicle that never moves ------------------------------------------------------------------
@pytest.mark.parametrize("form", ["rc out constant 1190 us", "rc out constant 1190 us, no IMU", "pose only"])
def test_a_log_that_never_moves_has_no_flight(low: S.SimFlight, form: str, tmp_path: Path) -> None:
    """Mocap pose constant to the millimetre at z = 0.11 m, the motors held at 1190 us (19 % on an
    assumed 1000-2000 us range): no flight, no event, and the fit refuses plainly."""
    parked = S.parked(low)
    motors = None if form == "pose only" else S.Motors(1190, 1190, 2000)
    log = load_log(S.to_mavros_bag(parked, tmp_path / "a.bag", motors=motors, imu="IMU" not in form, constant=True))
    assert [p.kind for p in log.phases] == ["ground"], log.phases
    assert not [e for e in log.events if e.source == "detected"]
    with pytest.raises(LogError, match="no flight"):
        fit_vehicle(log, load_vehicle("paper_quad"))


# ---- the real logs, transformed ----------------------------------------------------------------
REAL_FLIGHT = (18.0, 60.4)  # the land detector's take-off and landing (fixture README)


@pytest.mark.parametrize(
    "edit",
    [
        {"shift": {"*": 3600.0}},  # another clock: an hour later since boot
        {"shift": {"vehicle_land_detected": 2.0}},  # the land detector 2 s late
        {"shift": {"vehicle_land_detected": 2.0}, "drop": ("vehicle_status", "actuator_armed")},
        {"drop": ("vehicle_land_detected", "vehicle_status", "actuator_armed")},  # the fallback alone
    ],
    ids=["clock+1h", "detector-late", "detector-late-no-arming", "fallback-only"],
)
def test_real_log_transformed(edit: dict, tmp_path: Path) -> None:
    log = load_log(cut_ulog(real("yuneec_parameterchange"), tmp_path / "y.ulg", **edit))
    late = edit.get("shift", {}).get("vehicle_land_detected", 0.0)
    state = "vehicle_land_detected" not in edit.get("drop", ())
    tol = 0.3 if state else 1.0
    review_holds(log, [REAL_FLIGHT[0] + late], [REAL_FLIGHT[1] + late], tol=tol)
    if late:
        assert log.info["disagreements"], "the fallback's own times are shown beside the late state"
