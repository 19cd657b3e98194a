"""The PX4-HTE block of the gains: PX4's hover thrust estimator and vertical loops, each field the
lower-cased PX4 parameter, at PX4's defaults (hover_thrust_estimator_params.yaml,
multicopter_position_control_params.c). Part of :class:`~tmdc_console.core.gains.Gains` as ``px4``."""

from __future__ import annotations

from pydantic import Field

from .gain_fields import _Block, gain


class Px4Hte(_Block):
    """PX4-HTE: PX4's hover thrust estimator and its vertical loops, at PX4's defaults.

    The estimator is ``mc_hover_thrust_estimator`` (zero_order_hover_thrust_ekf.cpp): one
    state, the hover thrust h (fraction of full thrust), learned from the vertical acceleration
    and the commanded thrust. The position controller (PositionControl.cpp) scales its vertical
    thrust by h: T = h (1 + a*_z / g) / (z_B . z_W). The vertical loops replace PID_p's and
    PID_v's z gains under the ``px4-hte`` preset (x and y keep theirs: the same DMC as ``tmdc``).
    Each field is the lower-cased PX4 parameter; the slider shows PX4's name.
    """

    title: str = Field("PX4-HTE  hover thrust estimator + z loops", exclude=True, repr=False)
    hte_ht_noise: float = gain(
        0.0036,
        0.0001,
        1.0,
        0.0001,
        "1/s",
        "HTE_HT_NOISE: hover thrust process noise (normalized thrust/s; PX4's default).",
        label="HTE_HT_NOISE",
    )
    hte_acc_gate: float = gain(
        3.0,
        1.0,
        10.0,
        0.1,
        "SD",
        "HTE_ACC_GATE: innovation gate, in standard deviations, for fusing an acceleration.",
        label="HTE_ACC_GATE",
    )
    hte_ht_err_init: float = gain(
        0.1,
        0.0,
        1.0,
        0.001,
        "-",
        "HTE_HT_ERR_INIT: 1-sigma initial hover thrust uncertainty (normalized thrust).",
        label="HTE_HT_ERR_INIT",
    )
    hte_thr_range: float = gain(
        0.2,
        0.01,
        0.4,
        0.01,
        "-",
        "HTE_THR_RANGE: the estimate is clamped to MPC_THR_HOVER +- this (normalized thrust).",
        label="HTE_THR_RANGE",
    )
    hte_vxy_thr: float = gain(
        10.0,
        1.0,
        20.0,
        0.1,
        "m/s",
        "HTE_VXY_THR: above this horizontal speed the measurement noise grows linearly.",
        label="HTE_VXY_THR",
    )
    hte_vz_thr: float = gain(
        2.0,
        1.0,
        10.0,
        0.1,
        "m/s",
        "HTE_VZ_THR: above this vertical speed the measurement noise grows linearly.",
        label="HTE_VZ_THR",
    )
    mpc_thr_hover: float = gain(
        0.5,
        0.1,
        0.8,
        0.01,
        "-",
        "MPC_THR_HOVER: hover thrust at flight start and centre of the estimate's range (normalized thrust).",
        label="MPC_THR_HOVER",
    )
    mpc_z_p: float = gain(1.0, 0.0, 1.5, 0.01, "1/s", "MPC_Z_P: vertical position P gain (P only).", label="MPC_Z_P")
    mpc_z_vel_p_acc: float = gain(
        4.0,
        2.0,
        15.0,
        0.01,
        "1/s",
        "MPC_Z_VEL_P_ACC: vertical velocity P gain, m/s^2 of a* per m/s of error.",
        label="MPC_Z_VEL_P_ACC",
    )
    mpc_z_vel_i_acc: float = gain(
        2.0,
        0.2,
        3.0,
        0.001,
        "1/s^2",
        "MPC_Z_VEL_I_ACC: vertical velocity I gain, m/s^2 of a* per m of integrated error.",
        label="MPC_Z_VEL_I_ACC",
    )
    mpc_z_vel_d_acc: float = gain(
        0.0,
        0.0,
        2.0,
        0.001,
        "-",
        "MPC_Z_VEL_D_ACC: vertical velocity D gain, m/s^2 of a* per m/s^2 of acceleration.",
        label="MPC_Z_VEL_D_ACC",
    )
