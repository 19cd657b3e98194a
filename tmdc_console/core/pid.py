"""A vector PID with integral clamp, conditional-integration anti-windup and output limits."""

from __future__ import annotations

from collections.abc import Sequence

from .filters import BackwardDerivative


def sign(x: float) -> float:
    """-1.0, 0.0 or +1.0 as numpy's sign gives it (NaN stays NaN)."""
    return 1.0 if x > 0.0 else (-1.0 if x < 0.0 else x * 0.0)


def clip(x: float, lo: float, hi: float) -> float:
    """min(max(x, lo), hi) with NaN passed through, as numpy's clip does."""
    return min(max(x, lo), hi)


class Pid:
    """PID on ``dim`` independent axes; gains are passed on every step.

    The integral is stored as its output share (sum of ki * e * dt), so a change of ki never
    steps the output, and :meth:`retune` absorbs a change of kp or kd into it as well (bumpless
    parameter change). The derivative differentiates whatever signal the caller passes as
    ``d_signal`` -- the negated measurement (default: no kick on set-point steps) or the error
    (as the paper writes it) -- through the cosine-weighted filter.

    Vectors (errors, gains, limits, the state) are sequences of ``dim`` floats; the state and
    the outputs are lists of Python floats, one per axis.
    """

    def __init__(self, dim: int, window: int = 4, zeta_m_deg: float = 80.0) -> None:
        self.dim = dim
        self.integral = [0.0] * dim
        self.deriv = BackwardDerivative(dim, window, zeta_m_deg)
        self.last_error = [0.0] * dim
        self.last_d = [0.0] * dim
        self.last_out = [0.0] * dim

    def reset(self, integral: Sequence[float] | None = None) -> None:
        """Clear the derivative history and set the integral (default zero)."""
        self.integral = [0.0] * self.dim if integral is None else [float(v) for v in integral]
        self.deriv.reset()
        self.last_error = [0.0] * self.dim
        self.last_d = [0.0] * self.dim

    def step(
        self,
        error: Sequence[float],
        d_signal: Sequence[float],
        dt: float,
        kp: Sequence[float],
        ki: Sequence[float],
        kd: Sequence[float],
        i_max: float,
        out_max: Sequence[float],
        integrate: bool | Sequence[bool] = True,
        hold: Sequence[float] | None = None,
    ) -> list[float]:
        """One tick; returns the clipped output.

        error: set point minus measurement. d_signal: the signal whose rate the D term uses.
        dt: seconds since the last tick. i_max: clamp on |integral share|. out_max: clamp on
        |output| per axis. integrate: False (or per-axis False) freezes the integral (e.g. on
        the ground). hold: per-axis +1/-1 when the actuator downstream is saturated upward or
        downward; integration that would push further into it is skipped.
        """
        error = [float(e) for e in error]
        d = self.deriv(d_signal, dt)
        per_axis = not isinstance(integrate, bool) and hasattr(integrate, "__len__")
        integral, out = list(self.integral), [0.0] * self.dim
        for i in range(self.dim):
            e = error[i]
            p_term = kp[i] * e
            d_term = kd[i] * d[i]
            ki_e = ki[i] * e
            candidate = clip(integral[i] + ki_e * dt, -i_max, i_max)
            unsat = p_term + candidate + d_term
            # Conditional integration: do not grow the integral while the output (or what it
            # drives) is saturated in the direction the error pushes.
            pushing_out = abs(unsat) > out_max[i] and sign(ki_e) == sign(unsat)
            if hold is not None and hold[i] != 0 and sign(e) == hold[i]:
                pushing_out = True
            if (integrate[i] if per_axis else integrate) and not pushing_out:
                integral[i] = candidate
            out[i] = clip(p_term + integral[i] + d_term, -out_max[i], out_max[i])
        self.integral = integral
        self.last_error, self.last_d, self.last_out = error, d, out
        return out

    def retune(
        self, kp_old: Sequence[float], kp_new: Sequence[float], kd_old: Sequence[float], kd_new: Sequence[float], i_max: float
    ) -> None:
        """Absorb a kp/kd change into the integral so the next output does not step."""
        self.integral = [
            clip(
                self.integral[i] + ((kp_old[i] - kp_new[i]) * self.last_error[i] + (kd_old[i] - kd_new[i]) * self.last_d[i]),
                -i_max,
                i_max,
            )
            for i in range(self.dim)
        ]
