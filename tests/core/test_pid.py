"""PID: limits, anti-windup, integral clamp and where the derivative looks."""

import numpy as np

from tmdc_console.core.pid import Pid

ONE = np.array([1.0])


def run(pid, errors, d_signals=None, **kw):
    out = []
    for k, e in enumerate(errors):
        ds = np.array([e]) if d_signals is None else np.array([d_signals[k]])
        out.append(
            float(
                pid.step(
                    np.array([e]),
                    ds,
                    0.01,
                    kw.get("kp", ONE),
                    kw.get("ki", ONE * 0),
                    kw.get("kd", ONE * 0),
                    kw.get("i_max", 10.0),
                    kw.get("out_max", ONE * 100),
                )[0]
            )
        )
    return out


def test_output_is_limited():
    assert max(run(Pid(1), [50.0] * 5, kp=ONE * 2, out_max=ONE * 3)) == 3.0


def test_integral_is_clamped_to_its_share():
    pid = Pid(1)
    run(pid, [1.0] * 1000, kp=ONE * 0, ki=ONE * 5, i_max=0.7)
    assert float(pid.integral[0]) == 0.7


def test_antiwindup_stops_integrating_while_saturated_so_recovery_is_immediate():
    wound = Pid(1)
    # 5 s pinned at the output limit, then the error reverses
    kw = dict(kp=ONE, ki=ONE * 2, i_max=50.0, out_max=ONE * 1.0)
    run(wound, [10.0] * 500, **kw)
    assert float(wound.integral[0]) < 1.1  # it stopped once the output saturated
    after = run(wound, [-0.5] * 3, **kw)
    assert after[-1] < 0.0  # the output follows the reversed error at once


def test_hold_flag_freezes_integration_into_a_downstream_saturation():
    pid = Pid(1)
    for _ in range(100):
        pid.step(np.array([1.0]), np.array([0.0]), 0.01, ONE, ONE, ONE * 0, 10.0, ONE * 100, hold=np.array([1.0]))
    assert float(pid.integral[0]) == 0.0
    for _ in range(100):  # the opposite direction still integrates
        pid.step(np.array([-1.0]), np.array([0.0]), 0.01, ONE, ONE, ONE * 0, 10.0, ONE * 100, hold=np.array([1.0]))
    assert float(pid.integral[0]) < -0.9


def test_derivative_on_measurement_does_not_kick_on_a_setpoint_step():
    # measurement constant at 0, set point steps 0 -> 1 at k = 5
    errors = [0.0] * 5 + [1.0] * 10
    on_error = run(Pid(1), errors, kp=ONE * 0, kd=ONE)
    on_meas = run(Pid(1), errors, d_signals=[-0.0] * 15, kp=ONE * 0, kd=ONE)
    assert max(on_error) > 30.0  # the kick: 1 / 0.01 s through the filter's newest weight
    assert max(abs(v) for v in on_meas) == 0.0


def test_retune_absorbs_a_kp_change_without_a_step():
    pid = Pid(1)
    kw = dict(kp=ONE * 2, ki=ONE * 0.5)
    before = run(pid, [0.3] * 20, **kw)[-1]
    pid.retune(ONE * 2, ONE * 4, ONE * 0, ONE * 0, 10.0)
    after = run(pid, [0.3], kp=ONE * 4, ki=ONE * 0.5)[0]
    assert abs(after - before) < 0.01
