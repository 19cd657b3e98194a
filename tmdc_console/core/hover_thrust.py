"""PX4's hover thrust estimator and the thrust law PX4's position controller builds on it.

A port of PX4's ``mc_hover_thrust_estimator`` (zero_order_hover_thrust_ekf.cpp/.hpp and
MulticopterHoverThrustEstimator.cpp) and of the vertical thrust of ``PositionControl.cpp``
(``_accelerationControl`` and ``updateHoverThrust``), in this project's conventions: world z up,
thrust in % of the maximum (PX4's normalized thrust times 100), SI units.

The EKF has one state, the hover thrust h (normalized thrust that holds the vehicle), with a
constant-state model, and measures the vertical acceleration (gravity removed, up positive):

    a_z = g T_z / h - g          T_z: vertical component of the thrust last commanded
    H   = -g T_z / h^2

It gates each innovation at HTE_ACC_GATE standard deviations, bumps the state variance when
measurements are being rejected *and* its low-passed signed test ratio shows a large offset
(PX4's recovery logic), and learns the measurement noise R from the de-biased residual.
PositionControl uses h only while the estimate is valid, and shifts its vertical velocity
integrator when h changes so the thrust does not step.

Where this port differs from PX4 (docs/px4-hte.md lists the consequences):
- double precision, not float32;
- it runs at the thrust-law rate on the caller's timestamps, not at the local-position rate;
- "in the air" is the caller's land detector (``Estimate.on_ground``), not PX4's land detector
  plus ``dist_bottom > 1 m``; the estimator restarts from MPC_THR_HOVER at every ground idle
  (PX4 restarts only on disarm);
- T_z is the last command (% / 100) times the measured tilt cosine; PX4 subtracts the thrust the
  allocator could not realize, which this plant always realizes.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from .gains import GRAVITY, Gains

#: PX4's constants (zero_order_hover_thrust_ekf.hpp)
NOISE_LEARNING_TAU = 2.0  # s, the forgetting time of the measurement-noise estimate
LPF_TAU = 1.0  # s, low-pass of the residual and of the signed test ratio
ACC_VAR_INIT = 5.0  # (m/s^2)^2, resetAccelNoise()
ACC_VAR_MIN, ACC_VAR_MAX = 1.0, 400.0  # (m/s^2)^2, clamp of the learned R
STATE_VAR_MIN, STATE_VAR_MAX = 1e-10, 1.0  # clamp of P after a fusion
LARGE_OFFSET_RATIO = 0.2  # |low-passed signed test ratio| above which the variance is bumped
BUMP_FACTOR = 1e3  # the bump adds BUMP_FACTOR * Q * dt^2 to P
#: MulticopterHoverThrustEstimator.cpp: valid while P < VALID_VAR (and, to become valid, the
#: test ratio passes), after VALID_HYSTERESIS_S of that condition without a break
VALID_VAR = 0.001
VALID_HYSTERESIS_S = 2.0
#: PX4's absolute bounds on the estimate's range (setMinHoverThrust / setMaxHoverThrust)
MIN_RANGE = (0.0, 0.8)
MAX_RANGE = (0.2, 0.9)
HARD_RANGE = (0.1, 0.9)  # setHoverThrust()


def _clamp(x: float, lo: float, hi: float) -> float:
    return min(max(x, lo), hi)


def _sign(x: float) -> float:
    return 1.0 if x > 0.0 else (-1.0 if x < 0.0 else 0.0)


def hover_range(gains: Gains) -> tuple[float, float]:
    """[min, max] of the estimate: MPC_THR_HOVER -+ HTE_THR_RANGE inside PX4's own bounds."""
    p = gains.px4
    lo = _clamp(p.mpc_thr_hover - p.hte_thr_range, *MIN_RANGE)
    hi = _clamp(p.mpc_thr_hover + p.hte_thr_range, *MAX_RANGE)
    # the EKF's own setters bound the range once more ([0.1, 0.8] and [0.2, 0.9])
    return _clamp(lo, HARD_RANGE[0], MIN_RANGE[1]), _clamp(hi, *MAX_RANGE)


class HoverThrustEkf:
    """PX4's zero-order hover thrust EKF (zero_order_hover_thrust_ekf.cpp), state by state.

    ``hover_thr`` is h (normalized thrust, 0..1), ``state_var`` its variance P, ``acc_var`` the
    learned measurement variance R ((m/s^2)^2) before the speed scale.
    """

    def __init__(self) -> None:
        self.hover_thr = 0.5
        self.hover_thr_min, self.hover_thr_max = HARD_RANGE
        self.gate_size = 3.0
        self.state_var = 0.01
        self.process_var = 12.5e-6
        self.acc_var = ACC_VAR_INIT
        self.acc_var_scale = 1.0
        self.dt = 0.02
        self.innov = 0.0
        self.innov_var = 0.0
        self.innov_test_ratio = 0.0
        self.residual_lpf = 0.0
        self.signed_innov_test_ratio_lpf = 0.0

    # ---- configuration (the setters of the .hpp) --------------------------------------------
    def configure(self, gains: Gains) -> None:
        """MulticopterHoverThrustEstimator::updateParams: Q, gate and range from the gains."""
        p = gains.px4
        self.process_var = p.hte_ht_noise * p.hte_ht_noise
        self.gate_size = p.hte_acc_gate
        self.hover_thr_min, self.hover_thr_max = hover_range(gains)

    def reset(self, gains: Gains, hover_thr: float | None = None) -> None:
        """MulticopterHoverThrustEstimator::reset: h = MPC_THR_HOVER (or ``hover_thr``),
        P = HTE_HT_ERR_INIT^2, R back to its initial value; the low-passes cleared (flight start)."""
        self.configure(gains)
        h = gains.px4.mpc_thr_hover if hover_thr is None else hover_thr
        self.hover_thr = _clamp(h, self.hover_thr_min, self.hover_thr_max)
        self.state_var = gains.px4.hte_ht_err_init**2
        self.acc_var = ACC_VAR_INIT
        self.acc_var_scale = 1.0
        self.innov = self.innov_var = self.innov_test_ratio = 0.0
        self.residual_lpf = self.signed_innov_test_ratio_lpf = 0.0

    def set_measurement_noise_scale(self, scale: float) -> None:
        self.acc_var_scale = scale * scale

    # ---- the filter ---------------------------------------------------------------------------
    def predict(self, dt: float) -> None:
        """Constant state; P grows by Q dt^2 (PX4's discretisation of HTE_HT_NOISE, per second)."""
        self.state_var += self.process_var * dt * dt
        self.dt = dt

    def _h(self, thrust: float) -> float:
        return -GRAVITY * thrust / (self.hover_thr * self.hover_thr)

    def _innov(self, acc_z: float, thrust: float) -> float:
        return acc_z - (GRAVITY * thrust / self.hover_thr - GRAVITY)

    def fuse_acc_z(self, acc_z: float, thrust: float) -> None:
        """One measurement: ``acc_z`` (m/s^2, up, gravity removed), ``thrust`` T_z (normalized, up)."""
        H = self._h(thrust)
        r = self.acc_var * self.acc_var_scale
        innov_var = max(H * self.state_var * H + r, r)
        innov = self._innov(acc_z, thrust)
        K = self.state_var * H / innov_var
        test_ratio = innov * innov / (self.gate_size * self.gate_size * innov_var)
        residual = innov
        if test_ratio < 1.0:
            self.hover_thr = _clamp(self.hover_thr + K * innov, self.hover_thr_min, self.hover_thr_max)
            self.state_var = _clamp((1.0 - K * H) * self.state_var, STATE_VAR_MIN, STATE_VAR_MAX)
            residual = self._innov(acc_z, thrust)  # after the update: h moved
        elif abs(self.signed_innov_test_ratio_lpf) > LARGE_OFFSET_RATIO:
            # every measurement rejected for a while: h changed suddenly (or the filter
            # diverged); let it move again
            self.state_var += BUMP_FACTOR * self.process_var * self.dt * self.dt
        alpha = self.dt / (LPF_TAU + self.dt)
        self.residual_lpf = (1.0 - alpha) * self.residual_lpf + alpha * residual
        signed = _clamp(_sign(innov) * test_ratio, -1.0, 1.0)
        self.signed_innov_test_ratio_lpf = (1.0 - alpha) * self.signed_innov_test_ratio_lpf + alpha * signed
        beta = self.dt / (NOISE_LEARNING_TAU + self.dt)
        res_no_bias = residual - self.residual_lpf
        self.acc_var = _clamp(
            (1.0 - beta) * self.acc_var + beta * (res_no_bias * res_no_bias + H * self.state_var * H), ACC_VAR_MIN, ACC_VAR_MAX
        )
        self.innov, self.innov_var, self.innov_test_ratio = innov, innov_var, test_ratio


class HteLaw:
    """The ``px4-hte`` thrust law: T_z = h (1 + a*_z / g), with h from :class:`HoverThrustEkf`.

    Same interface as :class:`~tmdc_console.core.tmaf.TmafLaw` (z only: its attitude law is
    DMC), plus :meth:`observe`, which the controller calls before :meth:`tick` to run the
    estimator and hand a valid h to the position controller.

    ``hover_thrust`` is the h the thrust is scaled by (PositionControl's ``_hover_thrust``),
    ``ekf.hover_thr`` the estimator's; they agree while the estimate is valid.
    """

    name = "hte"

    def __init__(self, axes: int, gains: Gains) -> None:
        if axes != 1:
            raise ValueError("the PX4-HTE law runs on z only (with DMC)")
        self.axes = 1
        self.ekf = HoverThrustEkf()
        self.reset(gains)

    def reset(self, gains: Gains) -> None:
        """Flight start: h = MPC_THR_HOVER, not valid."""
        self.ekf.reset(gains)
        self.hover_thrust = self.ekf.hover_thr
        self.valid = False
        self._valid_for: float | None = None  # s the validity condition has held (None: it does not)
        self.last_e = [0.0, 0.0, 0.0]
        self.last_step = [0.0, 0.0, 0.0]

    @property
    def gamma(self) -> float:
        """The estimate in % of max thrust: where TMAF reports Gamma, this law reports 100 h."""
        return 100.0 * self.hover_thrust

    def seed(self, force: Sequence[float], q: Sequence[float], gains: Gains) -> list[float]:
        """Bumpless start from ``force`` (%, world) under a* = ``q``: the estimator starts from the
        h that gives this force (as PX4 starts from MPC_THR_HOVER), not yet valid; the returned
        change of a*_z (m/s^2) makes h (1 + a*_z / g) equal the force if h had to be clamped."""
        fz = float(force[2]) / 100.0
        qz = float(q[2])
        h = fz / (1.0 + qz / GRAVITY) if (1.0 + qz / GRAVITY) > 0.1 else fz
        self.ekf.reset(gains, h)
        self.hover_thrust = self.ekf.hover_thr
        self.valid, self._valid_for = False, None
        need = GRAVITY * (fz / self.hover_thrust - 1.0)
        return [0.0, 0.0, need - qz]

    def observe(self, acc_z: float, thrust_z: float, v: Sequence[float], dt: float, gains: Gains, in_air: bool) -> float:
        """One estimator cycle (MulticopterHoverThrustEstimator::Run) and the hand-over to the
        position controller (PositionControl::updateHoverThrust).

        acc_z: measured vertical acceleration (m/s^2, up, gravity removed). thrust_z: vertical
        component of the thrust last commanded (normalized, up). v: velocity (m/s, world).
        Returns the change of a*_z (m/s^2) the vertical velocity integrator takes so the thrust
        does not step when h changes; 0.0 when h is not handed over.
        """
        ekf = self.ekf
        ekf.configure(gains)
        if not (in_air and 0.001 < dt < 1.0 and math.isfinite(acc_z)):
            self.valid, self._valid_for = False, None
            self.last_step = [0.0, 0.0, 0.0]
            return 0.0
        p = gains.px4
        ekf.predict(dt)
        # fast vertical or horizontal motion: drag and prop wash bias a_z; PX4 trusts it less
        coeff_z = max(abs(float(v[2])) - p.hte_vz_thr + 1.0, 1.0)
        coeff_xy = max(math.hypot(float(v[0]), float(v[1])) - p.hte_vxy_thr + 1.0, 1.0)
        ekf.set_measurement_noise_scale(max(coeff_xy, coeff_z))
        ekf.fuse_acc_z(acc_z, thrust_z)
        ok = ekf.state_var < VALID_VAR
        if not self.valid:
            ok = ok and ekf.innov_test_ratio < 1.0  # to become valid the test ratio must pass too
        # systemlib::Hysteresis with 2 s from false to true (timed from the first tick the
        # condition holds), none from true to false
        self._valid_for = None if not ok else (0.0 if self._valid_for is None else self._valid_for + dt)
        self.valid = ok and (self.valid or self._valid_for >= VALID_HYSTERESIS_S)
        if not self.valid:
            self.last_step = [0.0, 0.0, 0.0]
            return 0.0
        new = ekf.hover_thr
        old = self.hover_thrust
        self.hover_thrust = new
        self.last_step = [0.0, 0.0, 100.0 * (new - old)]
        # PX4 (NED) adds (new - old) g / new to the integrator; up positive, a*_z loses it
        return -(new - old) * (GRAVITY / new)

    def tick(self, q: Sequence[float], a: Sequence[float], dt: float, gains: Gains, fz_max: float, spool: bool) -> list[float]:
        """PositionControl::_accelerationControl on z: T_z = h (1 + a*_z / g) (% of max, world;
        the attitude law divides by the tilt cosine). q: a* (m/s^2, world). a: measured (m/s^2)."""
        fz = 100.0 * self.hover_thrust * (1.0 + float(q[2]) / GRAVITY)
        fz = min(max(fz, gains.limits.thrust_min), fz_max)
        self.last_e = [float(q[i]) - float(a[i]) for i in range(3)]
        return [0.0, 0.0, fz]
