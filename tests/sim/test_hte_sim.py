"""px4-hte on the full simulated vehicle (PyBullet + flight controller + sensors + EKF), at PX4's
defaults, beside TMDC. Numbers print with ``pytest -s``; docs/px4-hte.md quotes them."""

import numpy as np

from tmdc_console.loop.headless import run_headless

RUNS: dict[tuple[str, str], object] = {}


def run(scenario, controller):
    if (scenario, controller) not in RUNS:
        RUNS[scenario, controller] = run_headless(scenario, controller, seed=0)
    return RUNS[scenario, controller]


def at(trace, t):
    return int(np.searchsorted(trace.t, t))


def test_px4_hte_hovers_with_the_gripper_and_its_h_is_the_thrust_that_holds_it():
    r = run("hover_gripper", "px4-hte")
    hover = r.metrics.phase("hover")
    tr = r.trace
    window = (tr.t > hover["window_start_s"]) & (tr.t < hover["end_s"])
    h, thrust = tr.gamma[window], tr.thrust[window]
    print(
        f"\nhover_gripper px4-hte: z RMSE {hover['rmse_z'] * 100:.2f} cm, h {h.mean():.2f} % vs mean thrust {thrust.mean():.2f} %"
    )
    assert r.metrics.crash is None
    assert hover["rmse_z"] < 0.03
    assert abs(h.mean() - thrust.mean()) < 1.0  # learned in flight from MPC_THR_HOVER = 50 %
    assert np.ptp(h) < 1.0  # and steady


def test_px4_hte_recovers_from_the_07kg_grasp_its_h_following_in_seconds_where_gamma_jumps():
    hte, tm = run("grasp_centre", "px4-hte"), run("grasp_centre", "tmdc")
    g_hte, g_tm = hte.metrics.event("grasp"), tm.metrics.event("grasp")
    tr, tt = hte.trace, tm.trace
    t_grasp = g_hte["t"]
    h_before, h_1s, h_10s = (tr.gamma[at(tr, t_grasp + s)] for s in (-0.5, 1.0, 10.0))
    need = float(np.mean(tr.thrust[(tr.t > t_grasp + 8.0) & (tr.t < t_grasp + 11.0)]))  # the thrust that holds it
    gm_before, gm_1s = (tt.gamma[at(tt, g_tm["t"] + s)] for s in (-0.5, 1.0))
    print(
        f"\ngrasp_centre: px4-hte peak {g_hte['peak_z'] * 100:.1f} cm, within 2 cm after {g_hte['recovery_z_s']:.2f} s, "
        f"h {h_before:.1f} -> {h_1s:.1f} (1 s) -> {h_10s:.1f} % (10 s), thrust needed {need:.1f} %; "
        f"tmdc peak {g_tm['peak_z'] * 100:.1f} cm, within 2 cm after {g_tm['recovery_z_s']:.2f} s, Gamma {gm_before:.1f} -> {gm_1s:.1f} % (1 s)"
    )
    assert hte.metrics.crash is None and g_hte["recovery_z_s"] is not None
    assert g_hte["peak_z"] < 0.40
    assert need - h_10s < 0.5 * (need - h_before)  # more than half-way in 10 s ...
    assert need - h_1s > 0.5 * (need - h_before)  # ... but not in 1 s
    assert gm_1s - gm_before > 0.5 * (need - gm_before)  # TMAF's Gamma is more than half-way in 1 s
    assert g_tm["peak_z"] < g_hte["peak_z"]
    assert 30.0 <= tr.gamma.min() and tr.gamma.max() <= 70.0  # MPC_THR_HOVER +- HTE_THR_RANGE


def test_px4_hte_gates_the_15N_push_out_of_its_estimate():
    r = run("hover_push", "px4-hte")
    ev = r.metrics.event("push")
    tr = r.trace
    h0 = tr.gamma[at(tr, ev["t"] - 0.1)]
    moved = float(np.abs(tr.gamma[(tr.t > ev["t"]) & (tr.t < ev["t"] + 3.0)] - h0).max())
    print(f"\nhover_push px4-hte: peak {ev['peak_z'] * 100:.1f} cm, h moved at most {moved:.2f} % in the 3 s after the push")
    assert ev["recovery_z_s"] is not None
    assert moved < 0.5
