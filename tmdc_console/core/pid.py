"""A vector PID with integral clamp, conditional-integration anti-windup and output limits."""

from __future__ import annotations

import numpy as np

from .filters import BackwardDerivative


class Pid:
    """PID on ``dim`` independent axes; gains are passed on every step.

    The integral is stored as its output share (sum of ki * e * dt), so a change of ki never
    steps the output, and :meth:`retune` absorbs a change of kp or kd into it as well (bumpless
    parameter change). The derivative differentiates whatever signal the caller passes as
    ``d_signal`` -- the negated measurement (default: no kick on set-point steps) or the error
    (as the paper writes it) -- through the cosine-weighted filter.
    """

    def __init__(self, dim: int, window: int = 4, zeta_m_deg: float = 80.0) -> None:
        self.dim = dim
        self.integral = np.zeros(dim)
        self.deriv = BackwardDerivative(dim, window, zeta_m_deg)
        self.last_error = np.zeros(dim)
        self.last_d = np.zeros(dim)
        self.last_out = np.zeros(dim)

    def reset(self, integral: np.ndarray | None = None) -> None:
        """Clear the derivative history and set the integral (default zero)."""
        self.integral = np.zeros(self.dim) if integral is None else np.asarray(integral, dtype=float).copy()
        self.deriv.reset()
        self.last_error = np.zeros(self.dim)
        self.last_d = np.zeros(self.dim)

    def step(
        self,
        error: np.ndarray,
        d_signal: np.ndarray,
        dt: float,
        kp: np.ndarray,
        ki: np.ndarray,
        kd: np.ndarray,
        i_max: float,
        out_max: np.ndarray,
        integrate: bool | np.ndarray = True,
        hold: np.ndarray | None = None,
    ) -> np.ndarray:
        """One tick; returns the clipped output.

        error: set point minus measurement. d_signal: the signal whose rate the D term uses.
        dt: seconds since the last tick. i_max: clamp on |integral share|. out_max: clamp on
        |output| per axis. integrate: False (or per-axis False) freezes the integral (e.g. on
        the ground). hold: per-axis +1/-1 when the actuator downstream is saturated upward or
        downward; integration that would push further into it is skipped.
        """
        error = np.asarray(error, dtype=float)
        d = self.deriv(d_signal, dt)
        p_term = kp * error
        d_term = kd * d
        candidate = np.minimum(np.maximum(self.integral + ki * error * dt, -i_max), i_max)
        unsat = p_term + candidate + d_term
        # Conditional integration: do not grow the integral while the output (or what it
        # drives) is saturated in the direction the error pushes.
        pushing_out = (np.abs(unsat) > out_max) & (np.sign(ki * error) == np.sign(unsat))
        if hold is not None:
            pushing_out |= (hold != 0) & (np.sign(error) == hold)
        allow = np.asarray(integrate, dtype=bool) & ~pushing_out
        self.integral = np.where(allow, candidate, self.integral)
        out = np.minimum(np.maximum(p_term + self.integral + d_term, -out_max), out_max)
        self.last_error, self.last_d, self.last_out = error, d, out
        return out

    def retune(self, kp_old: np.ndarray, kp_new: np.ndarray, kd_old: np.ndarray, kd_new: np.ndarray, i_max: float) -> None:
        """Absorb a kp/kd change into the integral so the next output does not step."""
        delta = (kp_old - kp_new) * self.last_error + (kd_old - kd_new) * self.last_d
        self.integral = np.clip(self.integral + delta, -i_max, i_max)
