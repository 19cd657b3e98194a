"""Attitude laws: from the velocity loop's q and the thrust law's force to {f_B, roll*, pitch*}.

- DMC (the paper's Sec. IV-B): x and y are controlled in the heading frame and q_D maps to tilt
  directly, without forces; only z uses a force (TMAF's Gamma_z), and f_B = f_z / (z_B . z_W).
- GT (Lee, Leok, McClamroch 2010): z_B* = f*/|f*|, x_C = [cos psi, sin psi, 0],
  y_B* = z_B* x x_C / |.|, x_B* = y_B* x z_B*, f_B = f* . z_B.
"""

from __future__ import annotations

import math

import numpy as np

from .frames import euler_to_matrix, matrix_to_euler, tilt_cosine
from .gains import Gains

#: Measured tilt beyond which f_B = f_z / cos(tilt) stops growing (60 deg): past it the
#: vehicle is falling over, and doubling thrust would only throw it sideways.
MIN_TILT_COSINE = 0.5


def _clamp_thrust(f: float, gains: Gains) -> float:
    return min(max(f, gains.limits.thrust_min), gains.limits.thrust_max)


class Dmc:
    """Decoupled motion control. ``q`` x/y are heading-frame accelerations (m/s^2)."""

    name = "dmc"
    heading_frame = True

    def command(
        self, q: np.ndarray, force: np.ndarray, roll: float, pitch: float, yaw: float, gains: Gains
    ) -> tuple[float, float, float]:
        """Return (f_B %, roll* rad, pitch* rad). roll/pitch/yaw: the measured attitude (rad)."""
        s, max_tilt = gains.dmc.tilt_per_accel, gains.limits.max_tilt
        # FLU: +pitch tilts z_B toward +x_B (accelerates forward), +roll toward -y_B.
        pitch_sp = min(max(s * q[0], -max_tilt), max_tilt)
        roll_sp = min(max(-s * q[1], -max_tilt), max_tilt)
        c = max(tilt_cosine(roll, pitch), MIN_TILT_COSINE)
        return _clamp_thrust(force[2] / c, gains), roll_sp, pitch_sp

    def q_for(self, roll_sp: float, pitch_sp: float, gains: Gains) -> np.ndarray:
        """Heading-frame q (x, y) that would command this tilt: for bumpless switching."""
        s = gains.dmc.tilt_per_accel
        if s <= 0:
            return np.zeros(2)
        return np.array([pitch_sp / s, -roll_sp / s])


class Gt:
    """Geometric tracking: attitude from the direction of the force vector (%, world)."""

    name = "gt"
    heading_frame = False

    def command(
        self, q: np.ndarray, force: np.ndarray, roll: float, pitch: float, yaw: float, gains: Gains
    ) -> tuple[float, float, float]:
        f = np.array(force, dtype=float)
        f[2] = max(f[2], gains.gt.min_fz)
        fxy = math.hypot(f[0], f[1])
        # The tilt limit bounds the horizontal share of the force: |f_xy| <= f_z tan(max_tilt).
        cap = min(gains.gt.max_fxy, f[2] * math.tan(gains.limits.max_tilt))
        if fxy > cap > 0:
            f[:2] *= cap / fxy
        z_des = f / np.linalg.norm(f)
        # Yaw is commanded as a rate by PID_omega, so roll*/pitch* are resolved at the current
        # heading (with psi = psi* this is exactly Lee's construction).
        x_c = np.array([math.cos(yaw), math.sin(yaw), 0.0])
        y_des = np.cross(z_des, x_c)
        y_des /= np.linalg.norm(y_des)
        x_des = np.cross(y_des, z_des)
        roll_sp, pitch_sp, _ = matrix_to_euler(np.column_stack([x_des, y_des, z_des]))
        z_body = euler_to_matrix(roll, pitch, yaw)[:, 2]
        f_b = float(f @ z_body)
        # f . z_B shrinks with the measured tilt; do not let a transient tilt cut thrust to zero.
        f_b = max(f_b, float(np.linalg.norm(f)) * MIN_TILT_COSINE)
        return _clamp_thrust(f_b, gains), roll_sp, pitch_sp


def force_from_attitude(thrust: float, roll: float, pitch: float, yaw: float) -> np.ndarray:
    """World force (%) that a thrust command along the commanded body z would produce."""
    return thrust * euler_to_matrix(roll, pitch, yaw)[:, 2]
