"""A vector PID with integral clamp, conditional-integration anti-windup and output limits."""

from __future__ import annotations

from collections.abc import Sequence

import cython

from .filters import BackwardDerivative


@cython.cfunc
@cython.inline
def _sign(x: cython.double) -> cython.double:
    """-1.0, 0.0 or +1.0 as numpy's sign gives it (NaN stays NaN)."""
    return 1.0 if x > 0.0 else (-1.0 if x < 0.0 else x * 0.0)


@cython.cfunc
@cython.inline
def _clip(x: cython.double, lo: cython.double, hi: cython.double) -> cython.double:
    """min(max(x, lo), hi) with NaN passed through, as numpy's clip does."""
    if lo > x:  # max(x, lo) as Python picks it
        x = lo
    if hi < x:  # then min(., hi)
        x = hi
    return x


@cython.cclass
class Pid:
    """PID on ``dim`` (1 to 3) independent axes; gains are passed on every step.

    The integral is stored as its output share (sum of ki * e * dt), so a change of ki never
    steps the output, and :meth:`retune` absorbs a change of kp or kd into it as well (bumpless
    parameter change). The derivative differentiates whatever signal the caller passes as
    ``d_signal`` -- the negated measurement (default: no kick on set-point steps) or the error
    (as the paper writes it) -- through the cosine-weighted filter.

    Vectors (errors, gains, limits) are sequences of ``dim`` floats; the state (``integral``,
    ``last_error``, ``last_d``) and the outputs are lists of Python floats, one per axis.
    """

    dim = cython.declare(cython.int, visibility="readonly")
    deriv = cython.declare(object, visibility="readonly")  # BackwardDerivative (another module)
    _i: cython.double[3]
    _e: cython.double[3]
    _d: cython.double[3]
    _out: cython.double[3]

    def __init__(self, dim: int, window: int = 4, zeta_m_deg: float = 80.0) -> None:
        self.dim = dim
        self.deriv = BackwardDerivative(dim, window, zeta_m_deg)
        self._i = [0.0, 0.0, 0.0]
        self._e = [0.0, 0.0, 0.0]
        self._d = [0.0, 0.0, 0.0]
        self._out = [0.0, 0.0, 0.0]

    @property
    def integral(self) -> list[float]:
        """The integral's output share per axis (a copy: assign a whole list to change it)."""
        return [self._i[k] for k in range(self.dim)]

    @integral.setter
    def integral(self, values: Sequence[float]) -> None:
        for k in range(self.dim):
            self._i[k] = float(values[k])

    @property
    def last_error(self) -> list[float]:
        return [self._e[k] for k in range(self.dim)]

    @property
    def last_d(self) -> list[float]:
        return [self._d[k] for k in range(self.dim)]

    @property
    def last_out(self) -> list[float]:
        return [self._out[k] for k in range(self.dim)]

    def reset(self, integral: Sequence[float] | None = None) -> None:
        """Clear the derivative history and set the integral (default zero)."""
        for k in range(3):
            self._i[k] = 0.0 if integral is None or k >= self.dim else float(integral[k])
            self._e[k] = 0.0
            self._d[k] = 0.0
        self.deriv.reset()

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
        i_max_z: float = -1.0,
    ) -> list[float]:
        """One tick; returns the clipped output.

        error: set point minus measurement. d_signal: the signal whose rate the D term uses.
        dt: seconds since the last tick. i_max: clamp on |integral share|. out_max: clamp on
        |output| per axis. integrate: False (or per-axis False) freezes the integral (e.g. on
        the ground). hold: per-axis +1/-1 when the actuator downstream is saturated upward or
        downward; integration that would push further into it is skipped. i_max_z: when >= 0,
        the clamp of the last axis' integral instead of i_max (PX4 clamps its vertical velocity
        integrator at g, whatever the horizontal clamp).
        """
        n: cython.int = self.dim
        i: cython.int
        e: cython.double
        p_term: cython.double
        d_term: cython.double
        ki_e: cython.double
        candidate: cython.double
        unsat: cython.double
        om: cython.double
        h: cython.double
        step_dt: cython.double = dt
        imax: cython.double = i_max
        imax_k: cython.double
        pushing_out: cython.bint
        per_axis: cython.bint = not isinstance(integrate, bool) and hasattr(integrate, "__len__")
        all_axes: cython.bint = False if per_axis else bool(integrate)
        dl = self.deriv(d_signal, step_dt)
        for i in range(n):
            self._d[i] = dl[i]
        for i in range(n):
            e = error[i]
            self._e[i] = e
            p_term = kp[i] * e
            d_term = kd[i] * self._d[i]
            ki_e = ki[i] * e
            imax_k = i_max_z if (i == n - 1 and i_max_z >= 0.0) else imax
            candidate = _clip(self._i[i] + ki_e * step_dt, -imax_k, imax_k)
            unsat = p_term + candidate + d_term
            om = out_max[i]
            # Conditional integration: do not grow the integral while the output (or what it
            # drives) is saturated in the direction the error pushes.
            pushing_out = abs(unsat) > om and _sign(ki_e) == _sign(unsat)
            if hold is not None:
                h = hold[i]
                if h != 0 and _sign(e) == h:
                    pushing_out = True
            if (bool(integrate[i]) if per_axis else all_axes) and not pushing_out:
                self._i[i] = candidate
            self._out[i] = _clip(p_term + self._i[i] + d_term, -om, om)
        return [self._out[i] for i in range(n)]

    def retune(
        self,
        kp_old: Sequence[float],
        kp_new: Sequence[float],
        kd_old: Sequence[float],
        kd_new: Sequence[float],
        i_max: float,
        i_max_z: float = -1.0,
    ) -> None:
        """Absorb a kp/kd change into the integral so the next output does not step (``i_max_z``
        as in :meth:`step`)."""
        lim: cython.double
        for k in range(self.dim):
            delta = (kp_old[k] - kp_new[k]) * self._e[k] + (kd_old[k] - kd_new[k]) * self._d[k]
            lim = i_max_z if (k == self.dim - 1 and i_max_z >= 0.0) else i_max
            self._i[k] = _clip(self._i[k] + delta, -lim, lim)
