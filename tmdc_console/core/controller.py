"""The cascade: PID_p (30 Hz) -> PID_v (60 Hz) -> thrust law + attitude law (80 Hz), PID_omega.

One class runs every preset. A preset pairs a thrust law {TMAF, DA, MI, HTE} with an attitude
law {DMC, GT}; the paper's TMDC is TMAF on z + DMC; ``px4-hte`` is PX4's hover-thrust-scaled
thrust (hover_thrust.py) on z + the same DMC, its vertical loops at PX4's gains. The controller is pure: numbers in, numbers
out, time only from the caller's timestamps, no I/O.

Behaviour where the paper is silent (each covered by a test in tests/core):
- On the ground (``Estimate.on_ground``) the command is idle thrust and every state is held at
  its flight-start value, so sensor bias integrates nowhere -- until a climb demand (v*_z above
  0.05 m/s). Then the thrust law spools up from Gamma_0 (only its vertical state accumulates),
  the PID integrators staying frozen until lift-off; spool-up ends only on lift-off or on a
  descent demand (v*_z below -0.05 m/s), which is how a landing returns to idle. Under PX4-HTE,
  whose thrust law has no state of its own to spool up, PID_v's vertical integrator spools.
- Integrators stop growing into a saturation: the PID_v z integral while thrust is at a limit,
  the PID_v x/y integral while the tilt is at its limit, TMAF's accumulator at the thrust range.
- Gain changes, profile loads and preset switches are bumpless: integrators and accumulators
  take over the difference so the next command continues from the last one.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .attitude import Dmc, Gt, force_from_attitude
from .baselines import DaLaw, MiLaw
from .frames import rot_z, tilt_cosine, wrap_angle
from .gains import GRAVITY, AxisVectors, Gains
from .hover_thrust import HteLaw
from .pid import Pid
from .preset_names import PRESET_NAMES
from .schedule import LoopClock
from .tmaf import TmafLaw
from .types import AxisMode, Command, Diagnostics, Estimate, Setpoint

LOOPS = ("pos", "vel", "thrust", "yaw")
#: v*_z (m/s) beyond which a landed vehicle is asked to climb (above +) or to stay down (below -).
#: Judged on v*, not on a*, because a* carries the velocity loop's D term and sensor noise.
CLIMB_DEMAND = 0.05
A_SMOOTH_TAU = 0.3  # s, averaging of the measured acceleration used when switching thrust law


@dataclass(frozen=True)
class Preset:
    """A named pairing of thrust law and attitude law."""

    name: str
    thrust_law: str  # "tmaf" | "da" | "mi" | "hte"
    attitude_law: str  # "dmc" | "gt"
    description: str


PRESETS: dict[str, Preset] = {
    "tmdc": Preset("tmdc", "tmaf", "dmc", "TMDC: TMAF on z + decoupled motion control (the paper's controller)."),
    "tmaf-gt": Preset("tmaf-gt", "tmaf", "gt", "TMAF on three axes + geometric tracking attitude (the paper's TMAF+GT)."),
    "da": Preset("da", "da", "dmc", "Direct acceleration feedback on z + DMC: isolates the thrust law."),
    "mi": Preset("mi", "mi", "gt", "Model inversion + geometric tracking: the classic cascade."),
    "px4-hte": Preset(
        "px4-hte", "hte", "dmc", "PX4's hover thrust estimator scaling the thrust on z (PX4's z loops) + DMC: TMDC's rival."
    ),
}
if tuple(PRESETS) != PRESET_NAMES:  # the command line lists PRESET_NAMES without importing this module
    raise ImportError(f"preset_names.PRESET_NAMES {PRESET_NAMES} does not match PRESETS {tuple(PRESETS)}")


def preset_for(thrust_law: str, attitude_law: str) -> Preset:
    """Any thrust law with any attitude law; a named preset when one matches."""
    for p in PRESETS.values():
        if (p.thrust_law, p.attitude_law) == (thrust_law, attitude_law):
            return p
    if thrust_law not in ("tmaf", "da", "mi") or attitude_law not in ("dmc", "gt"):
        raise ValueError(f"unknown pairing {thrust_law!r} + {attitude_law!r}")
    return Preset(f"{thrust_law}-{attitude_law}", thrust_law, attitude_law, "custom pairing")


def _axes(attitude_law: str) -> int:
    return 1 if attitude_law == "dmc" else 3


def _make_thrust_law(name: str, axes: int, gains: Gains) -> TmafLaw | DaLaw | MiLaw | HteLaw:
    return {"tmaf": TmafLaw, "da": DaLaw, "mi": MiLaw, "hte": HteLaw}[name](axes, gains)


def loop_vectors(preset: Preset, gains: Gains) -> AxisVectors:
    """The per-axis loop gains a preset flies: PX4's vertical loops under the HTE law."""
    return gains.px4_vectors if preset.thrust_law == "hte" else gains.vectors


class Controller:
    """The multi-rate cascade. Build one with :func:`tmdc_console.make_controller`.

    Call :meth:`update` with an :class:`Estimate` and a :class:`Setpoint` at whatever rate
    you run; each loop ticks when its period has elapsed on ``estimate.t``.
    """

    def __init__(self, preset: str | Preset = "tmdc", gains: Gains | None = None) -> None:
        self.gains = gains or Gains()
        self.preset = PRESETS[preset] if isinstance(preset, str) else preset
        g = self.gains
        w, z = int(g.filter.window), g.filter.zeta_m_deg
        self.pid_p = Pid(3, w, z)
        self.pid_v = Pid(3, w, z)
        self.pid_yaw = Pid(1, w, z)
        self.clocks = {
            "pos": LoopClock(g.rates.pos_hz, g.rates.max_dt_factor),
            "vel": LoopClock(g.rates.vel_hz, g.rates.max_dt_factor),
            "thrust": LoopClock(g.rates.thrust_hz, g.rates.max_dt_factor),
            "yaw": LoopClock(g.rates.yaw_hz, g.rates.max_dt_factor),
        }
        self._build_laws()
        self.reset()

    # ---- configuration ----------------------------------------------------------------------
    def _build_laws(self) -> None:
        axes = _axes(self.preset.attitude_law)
        self.thrust_law = _make_thrust_law(self.preset.thrust_law, axes, self.gains)
        self._hte = isinstance(self.thrust_law, HteLaw)
        # PositionControl clamps its vertical velocity integrator at g (m/s^2); the other laws
        # share limits.pid_v_i_max on every axis (-1: no separate clamp)
        self._vi_max_z = GRAVITY if self._hte else -1.0
        self.attitude_law = Dmc() if self.preset.attitude_law == "dmc" else Gt()

    def reset(self) -> None:
        """Back to flight start: every integrator, accumulator and clock cleared."""
        for pid in (self.pid_p, self.pid_v, self.pid_yaw):
            pid.reset()
        for clock in self.clocks.values():
            clock.reset()
        self.thrust_law.reset(self.gains)
        # The loop's vectors are lists of three Python floats: numpy's per-call overhead on
        # 3-element arrays was most of the controller's cost.
        self.v_sp = [0.0, 0.0, 0.0]
        self.q = [0.0, 0.0, 0.0]  # a*, x/y in the heading frame under DMC
        self.force = [0.0, 0.0, self.gains.limits.thrust_min]
        self.thrust = self.gains.limits.thrust_min
        self.roll_sp = 0.0
        self.pitch_sp = 0.0
        self.yaw_rate_sp = 0.0
        self._yaw_unwrapped: float | None = None
        self._yaw_raw = 0.0
        self._yaw_err_cont: float | None = None
        self._yaw_err_prev = 0.0
        self._thrust_hold = 0  # +1 at the thrust ceiling, -1 at the floor
        self._spooling = False  # on the ground and asked to climb: the thrust law spools up
        self._tilt_hold = (0.0, 0.0)
        self._last_yaw = 0.0
        self._a_smooth = [0.0, 0.0, 0.0]  # slow average of the measured a, for bumpless switching

    def set_gains(self, gains: Gains) -> None:
        """Apply new gains between ticks, bumplessly (the next command continues the last)."""
        old, new = self.gains, gains
        self._retune_loops(loop_vectors(self.preset, old), loop_vectors(self.preset, new), new)
        self.pid_yaw.retune([old.yaw.kp], [new.yaw.kp], [old.yaw.kd], [new.yaw.kd], new.limits.yaw_i_max)
        if isinstance(self.thrust_law, DaLaw):
            self.thrust_law.retune(old, new, self._world_q())
        if isinstance(self.thrust_law, MiLaw) and (old.mi != new.mi):
            self._absorb_q(self.thrust_law.seed(list(self.force), self._world_q(), new))
        if old.filter != new.filter:
            for f in (self.pid_p.deriv, self.pid_v.deriv, self.pid_yaw.deriv):
                f.avg.configure(int(new.filter.window), new.filter.zeta_m_deg)
            if hasattr(self.thrust_law, "jerk"):
                self.thrust_law.jerk.avg.configure(int(new.filter.window), new.filter.zeta_m_deg)
        r = new.rates
        for name, hz in (("pos", r.pos_hz), ("vel", r.vel_hz), ("thrust", r.thrust_hz), ("yaw", r.yaw_hz)):
            self.clocks[name].set_rate(hz, r.max_dt_factor)
        self.gains = new

    def _retune_loops(self, old: AxisVectors, new: AxisVectors, gains: Gains, switching: bool = False) -> None:
        """Absorb a change of PID_p's or PID_v's kp/kd into their integrals (no output step).

        On a preset switch (``switching``), an axis whose new position I gain is zero (PX4's
        P-only MPC_Z_P) cannot keep the integral the last preset built: it would stay forever as
        a position offset. It is handed down to PID_v, whose integral takes over the velocity
        set point's share it carried (kp_v times it)."""
        self.pid_p.retune(old.kp_p, new.kp_p, old.kd_p, new.kd_p, gains.limits.pid_p_i_max)
        self.pid_v.retune(old.kp_v, new.kp_v, old.kd_v, new.kd_v, gains.limits.pid_v_i_max, self._vi_max_z)
        if switching and old.ki_p != new.ki_p:
            i_p = self.pid_p.integral
            moved = [v if new.ki_p[k] == 0.0 else 0.0 for k, v in enumerate(i_p)]
            if any(moved):
                self.pid_p.integral = [v - m for v, m in zip(i_p, moved, strict=True)]
                self.v_sp = [v - m for v, m in zip(self.v_sp, moved, strict=True)]
                lims = self._pid_v_limits(gains)
                i_v = self.pid_v.integral
                self.pid_v.integral = [
                    min(max(i + new.kp_v[k] * m, -lims[k]), lims[k]) for k, (i, m) in enumerate(zip(i_v, moved, strict=True))
                ]

    def set_preset(self, preset: str | Preset) -> None:
        """Switch thrust/attitude law in flight without a thrust or tilt jump."""
        new = PRESETS[preset] if isinstance(preset, str) else preset
        if new == self.preset:
            return
        f_world = force_from_attitude(self.thrust, self.roll_sp, self.pitch_sp, self._last_yaw)
        q_world = self._world_q()
        was_heading = self.attitude_law.heading_frame
        old_loops = loop_vectors(self.preset, self.gains)
        self.preset = new
        self._build_laws()
        new_loops = loop_vectors(new, self.gains)
        if new_loops != old_loops:  # to or from PX4's vertical loops
            self._retune_loops(old_loops, new_loops, self.gains, switching=True)
        # PID_v's x/y state lives in the heading frame under DMC and in the world frame under GT.
        if was_heading != self.attitude_law.heading_frame:
            r = rot_z(self._last_yaw) if was_heading else rot_z(self._last_yaw).T
            integral = self.pid_v.integral  # a copy: assigned back whole
            integral[:2] = (r @ np.array(integral[:2])).tolist()
            self.pid_v.integral = integral
            self.q[:2] = (r @ np.array(self.q[:2])).tolist()
        self.thrust_law.reset(self.gains)
        if not isinstance(self.thrust_law, MiLaw):
            # An acceleration-feedback law makes a follow a*. Under MI the velocity integral may
            # hold a* far from the acceleration actually flown (it compensates MI's wrong mass);
            # carrying that over would make the new law accelerate. Start from a* = a instead.
            shift = np.array(self._a_smooth) - np.array(q_world)
            if self.thrust_law.axes == 1:
                shift[:2] = 0.0
            self._absorb_q(shift)
            q_world = (np.array(q_world) + shift).tolist()
        self._absorb_q(self.thrust_law.seed(f_world, q_world, self.gains))
        if isinstance(self.attitude_law, Dmc):
            need = self.attitude_law.q_for(self.roll_sp, self.pitch_sp, self.gains)
            self._shift_pid_v(np.array([need[0] - self.q[0], need[1] - self.q[1], 0.0]))
        self.force = f_world.tolist()

    def take_over(self, thrust: float, roll: float, pitch: float, yaw: float) -> None:
        """Continue from a thrust (%) and attitude (rad) commanded from outside -- another
        controller, or a flight log an open-loop replay is re-anchored to -- bumplessly, as a
        preset switch does: the thrust law takes the force over, the next command continues it."""
        f_world = force_from_attitude(thrust, roll, pitch, yaw)
        self._absorb_q(self.thrust_law.seed(f_world, self._world_q(), self.gains))
        if isinstance(self.attitude_law, Dmc):
            need = self.attitude_law.q_for(roll, pitch, self.gains)
            self._shift_pid_v(np.array([need[0] - self.q[0], need[1] - self.q[1], 0.0]))
        self.force = f_world.tolist()
        self.thrust, self.roll_sp, self.pitch_sp = thrust, roll, pitch
        self._last_yaw = yaw

    def _world_q(self) -> list[float]:
        """a* = q in the world frame (m/s^2): under DMC its x/y turned out of the heading frame."""
        q0, q1, q2 = self.q
        if self.attitude_law.heading_frame:
            c, s = math.cos(self._last_yaw), math.sin(self._last_yaw)
            return [c * q0 - s * q1, s * q0 + c * q1, q2]
        return [q0, q1, q2]

    def _absorb_q(self, shift_world: np.ndarray | list[float]) -> None:
        shift = np.array(shift_world, dtype=float)
        if self.attitude_law.heading_frame:
            shift[:2] = rot_z(self._last_yaw).T @ shift[:2]
        self._shift_pid_v(shift.tolist())

    def _pid_v_limits(self, gains: Gains) -> list[float]:
        """PID_v's integral clamp per axis (m/s^2)."""
        lim = gains.limits.pid_v_i_max
        return [lim, lim, self._vi_max_z if self._vi_max_z >= 0.0 else lim]

    def _shift_pid_v(self, shift: np.ndarray | list[float]) -> None:
        lims = self._pid_v_limits(self.gains)
        shift = [float(v) for v in shift]
        self.pid_v.integral = [min(max(i + d, -m), m) for i, d, m in zip(self.pid_v.integral, shift, lims, strict=True)]
        self.q = [q + d for q, d in zip(self.q, shift, strict=True)]

    # ---- the loop -----------------------------------------------------------------------------
    def update(self, est: Estimate, sp: Setpoint) -> Command:
        """Run every loop that is due at ``est.t`` and return the command in force."""
        g = self.gains
        t = est.t
        ticked = []
        yaw = est.yaw
        self._last_yaw = yaw
        on_ground = est.on_ground
        flying = not on_ground
        lim = g.limits
        gv = g.px4_vectors if self._hte else g.vectors
        dmeas = g.options.d_on_measurement

        dt = self.clocks["pos"].poll(t)
        if dt is not None:
            ticked.append("pos")
            pos_mode = [m is AxisMode.POSITION for m in sp.modes]
            p, p_sp = est.p.tolist(), sp.p.tolist()
            e_p = [p_sp[i] - p[i] if pos_mode[i] else 0.0 for i in range(3)]
            out = self.pid_p.step(
                e_p,
                [-v for v in p] if dmeas else e_p,
                dt,
                gv.kp_p,
                gv.ki_p,
                gv.kd_p,
                lim.pid_p_i_max,
                gv.vel_max,
                integrate=[m and flying for m in pos_mode],
            )
            self.pid_p.integral = [v if m else 0.0 for v, m in zip(self.pid_p.integral, pos_mode, strict=True)]
            v_ff = sp.v.tolist()
            v_sp = [(out[i] if pos_mode[i] else 0.0) + v_ff[i] for i in range(3)]
            vxy = math.hypot(v_sp[0], v_sp[1])
            if vxy > lim.max_vel_xy:
                k = lim.max_vel_xy / vxy
                v_sp[0], v_sp[1] = v_sp[0] * k, v_sp[1] * k
            v_sp[2] = min(max(v_sp[2], -lim.max_vel_z), lim.max_vel_z)
            self.v_sp = v_sp

        dt = self.clocks["vel"].poll(t)
        if dt is not None:
            ticked.append("vel")
            v = est.v.tolist()
            e_v = [self.v_sp[i] - v[i] for i in range(3)]
            if self.attitude_law.heading_frame:  # into the heading frame: R_z(yaw)^T
                c, s = math.cos(yaw), math.sin(yaw)
                e_v[0], e_v[1] = c * e_v[0] + s * e_v[1], -s * e_v[0] + c * e_v[1]
                v[0], v[1] = c * v[0] + s * v[1], -s * v[0] + c * v[1]
            self.q = self.pid_v.step(
                e_v,
                [-x for x in v] if dmeas else e_v,
                dt,
                gv.kp_v,
                gv.ki_v,
                gv.kd_v,
                lim.pid_v_i_max,
                gv.acc_max,
                # PX4 has no spool-up state: its vertical velocity integrator is what lifts a
                # vehicle heavier than MPC_THR_HOVER off the ground, so it runs while spooling
                integrate=(flying, flying, flying or self._spooling) if self._hte else flying,
                hold=(self._tilt_hold[0], self._tilt_hold[1], self._thrust_hold),
                i_max_z=self._vi_max_z,
            )

        dt = self.clocks["thrust"].poll(t)
        if dt is not None:
            ticked.append("thrust")
            self._thrust_tick(est, dt, on_ground)

        dt = self.clocks["yaw"].poll(t)
        if dt is not None:
            ticked.append("yaw")
            self._yaw_tick(est, sp, dt, flying)

        law = self.thrust_law
        diag = Diagnostics(
            v_sp=np.array(self.v_sp),
            a_sp=np.array(self.q),
            e_a=np.array(law.last_e, dtype=float),
            d_gamma=float(law.last_step[2]),
            gamma=law.gamma if self._hte else float(self.force[2]),
            ticked=frozenset(ticked),
        )
        return Command(
            t=float(t),
            thrust=float(self.thrust),
            roll=float(self.roll_sp),
            pitch=float(self.pitch_sp),
            yaw_rate=float(self.yaw_rate_sp),
            diag=diag,
        )

    def _thrust_tick(self, est: Estimate, dt: float, on_ground: bool) -> None:
        g = self.gains
        lim = g.limits
        q_world = self._world_q()
        a = est.a.tolist()
        k = dt / (A_SMOOTH_TAU + dt)
        self._a_smooth = [s + (ai - s) * k for s, ai in zip(self._a_smooth, a, strict=True)]
        # Spool-up latches on a climb demand and ends only on a descent demand, so a vehicle that
        # is lifting off slowly (v* shrinking as it nears a low set point) is never dropped.
        if not on_ground:
            self._spooling = False
        elif self.v_sp[2] > CLIMB_DEMAND:
            self._spooling = True
        elif self.v_sp[2] < -CLIMB_DEMAND:
            self._spooling = False
        if on_ground and not self._spooling:
            # Ground idle: nothing to estimate yet; hold every state at its flight-start value.
            self.thrust_law.reset(g)
            self.pid_p.reset()
            self.pid_v.reset()
            self.pid_yaw.reset()
            self.force = [0.0, 0.0, lim.thrust_min]
            self.thrust, self.roll_sp, self.pitch_sp = lim.thrust_min, 0.0, 0.0
            self._thrust_hold, self._tilt_hold = 0, (0.0, 0.0)
            self.thrust_law.last_e = [q_world[i] - a[i] for i in range(3)]
            return
        c = max(math.cos(est.roll) * math.cos(est.pitch), 0.5)
        fz_max = lim.thrust_max * c if self.attitude_law.heading_frame else lim.thrust_max
        if self._hte:
            # PX4's estimator cycle on the thrust last commanded, then the hand-over of a valid
            # h to the position controller, which shifts its vertical integrator
            t_z = self.thrust / 100.0 * tilt_cosine(est.roll, est.pitch)
            shift = self.thrust_law.observe(a[2], t_z, est.v, dt, g, not on_ground)
            if shift != 0.0:
                self._shift_pid_v([0.0, 0.0, shift])
                q_world = self._world_q()
        self.force = [float(f) for f in self.thrust_law.tick(q_world, a, dt, g, fz_max, spool=on_ground)]
        q_att = self.q if self.attitude_law.heading_frame else q_world
        thrust, roll_sp, pitch_sp = self.attitude_law.command(q_att, self.force, est.roll, est.pitch, est.yaw, g)
        if on_ground:
            roll_sp = pitch_sp = 0.0  # never tip over while still resting on the ground
        self.thrust, self.roll_sp, self.pitch_sp = thrust, roll_sp, pitch_sp
        eps = 1e-9
        self._thrust_hold = 1 if thrust >= lim.thrust_max - eps else (-1 if thrust <= lim.thrust_min + eps else 0)
        # Tilt saturation, expressed as the sign of the q axis it blocks (x -> pitch, y -> -roll).
        self._tilt_hold = (
            math.copysign(1.0, pitch_sp) if abs(pitch_sp) >= lim.max_tilt - eps else 0.0,
            -math.copysign(1.0, roll_sp) if abs(roll_sp) >= lim.max_tilt - eps else 0.0,
        )

    def _yaw_tick(self, est: Estimate, sp: Setpoint, dt: float, flying: bool) -> None:
        g = self.gains
        # Unwrap the measured yaw so its rate is continuous across +-pi.
        if self._yaw_unwrapped is None:
            self._yaw_unwrapped = est.yaw
        else:
            self._yaw_unwrapped += wrap_angle(est.yaw - self._yaw_raw)
        self._yaw_raw = est.yaw
        e = [wrap_angle(sp.yaw - est.yaw)]
        if g.options.d_on_measurement:
            d_sig = [-self._yaw_unwrapped]
        else:
            # The error, made continuous across +-pi the same way.
            self._yaw_err_cont = (
                e[0] if self._yaw_err_cont is None else self._yaw_err_cont + wrap_angle(e[0] - self._yaw_err_prev)
            )
            self._yaw_err_prev = e[0]
            d_sig = [self._yaw_err_cont]
        out = self.pid_yaw.step(
            e,
            d_sig,
            dt,
            g.vectors.yaw_kp,
            g.vectors.yaw_ki,
            g.vectors.yaw_kd,
            g.limits.yaw_i_max,
            g.vectors.yaw_rate_max,
            integrate=flying,
        )
        self.yaw_rate_sp = float(out[0]) if flying else 0.0
