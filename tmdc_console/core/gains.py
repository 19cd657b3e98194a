"""Every tunable of the controller, declared once.

Each block (PID_p, PID_v, TMAF, yaw, DA, MI, GT, DMC, PX4-HTE, limits, rates, filter, options) is a
frozen pydantic model whose fields carry default, range, step, unit and description. Sliders,
the REST schema, profile files, validation and the "changed from default" diff are all
generated from these declarations -- nothing else in the project lists gains by hand. How a
field is declared is in :mod:`.gain_fields`; the PX4-HTE block lives in :mod:`.px4_gains`.

Defaults are the paper's table (Kumar & Behera, RA-L 2024, "TMDC gains") where it has one.
DA, MI and GT have no published gains; their defaults are documented on each field. The PX4-HTE
block is at PX4's parameter defaults.

Units follow the project's conventions: SI, world frame FLU/ENU, thrust in percent of the
vehicle's maximum total thrust (linear in force), angles in rad.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from functools import cached_property
from typing import Any

from pydantic import BaseModel, ConfigDict, Field, ValidationError

from .gain_fields import FieldKind, _Block, gain, switch
from .px4_gains import Px4Hte

GRAVITY = 9.81  # m/s^2, the value every gravity-compensating law (DA, MI) uses


class PidPosition(_Block):
    """PID_p: position error (m, world) to velocity set point v* (m/s, world). 30 Hz."""

    title: str = Field("PID_p  position -> velocity", exclude=True, repr=False)
    kp_x: float = gain(3.0, 0.0, 10.0, 0.05, "1/s", "Position P gain, x: m/s of v* per m of error.")
    kp_y: float = gain(3.0, 0.0, 10.0, 0.05, "1/s", "Position P gain, y: m/s of v* per m of error.")
    kp_z: float = gain(1.0, 0.0, 10.0, 0.05, "1/s", "Position P gain, z: m/s of v* per m of error.")
    ki_x: float = gain(0.1, 0.0, 5.0, 0.01, "1/s^2", "Position I gain, x: m/s of v* per m*s of error.")
    ki_y: float = gain(0.1, 0.0, 5.0, 0.01, "1/s^2", "Position I gain, y: m/s of v* per m*s of error.")
    ki_z: float = gain(0.1, 0.0, 5.0, 0.01, "1/s^2", "Position I gain, z: m/s of v* per m*s of error.")
    kd_x: float = gain(0.8, 0.0, 5.0, 0.01, "-", "Position D gain, x: m/s of v* per m/s of error rate.")
    kd_y: float = gain(0.8, 0.0, 5.0, 0.01, "-", "Position D gain, y: m/s of v* per m/s of error rate.")
    kd_z: float = gain(0.1, 0.0, 5.0, 0.01, "-", "Position D gain, z: m/s of v* per m/s of error rate.")


class PidVelocity(_Block):
    """PID_v: velocity error (m/s) to desired acceleration q = a* (m/s^2). 60 Hz.

    x and y run in the heading frame under DMC (the paper's v_D), in the world frame under GT.
    """

    title: str = Field("PID_v  velocity -> acceleration", exclude=True, repr=False)
    kp_x: float = gain(3.0, 0.0, 10.0, 0.05, "1/s", "Velocity P gain, x: m/s^2 of a* per m/s of error.")
    kp_y: float = gain(3.0, 0.0, 10.0, 0.05, "1/s", "Velocity P gain, y: m/s^2 of a* per m/s of error.")
    kp_z: float = gain(1.5, 0.0, 10.0, 0.05, "1/s", "Velocity P gain, z: m/s^2 of a* per m/s of error.")
    ki_x: float = gain(0.5, 0.0, 5.0, 0.01, "1/s^2", "Velocity I gain, x: m/s^2 of a* per m of integrated error.")
    ki_y: float = gain(0.5, 0.0, 5.0, 0.01, "1/s^2", "Velocity I gain, y: m/s^2 of a* per m of integrated error.")
    ki_z: float = gain(0.25, 0.0, 5.0, 0.01, "1/s^2", "Velocity I gain, z: m/s^2 of a* per m of integrated error.")
    kd_x: float = gain(0.5, 0.0, 5.0, 0.01, "-", "Velocity D gain, x: m/s^2 of a* per m/s^2 of error rate.")
    kd_y: float = gain(0.5, 0.0, 5.0, 0.01, "-", "Velocity D gain, y: m/s^2 of a* per m/s^2 of error rate.")
    kd_z: float = gain(0.2, 0.0, 5.0, 0.01, "-", "Velocity D gain, z: m/s^2 of a* per m/s^2 of error rate.")


class Tmaf(_Block):
    """TMAF: thrust microstepping via acceleration feedback. 80 Hz.

    Each tick adds dGamma = alpha * e_a + beta * de_a/dt to the accumulated thrust Gamma, with
    no dt in the accumulation -- so alpha is % per (m/s^2) *per tick* and its bandwidth scales
    with the loop rate (see ``options.tmaf_rate_compensation``). x and y are used only when TMAF
    runs on three axes (the ``tmaf-gt`` preset).
    """

    title: str = Field("TMAF  thrust microstepping", exclude=True, repr=False)
    alpha_x: float = gain(
        0.6, 0.0, 3.0, 0.01, "%/(m/s^2)/tick", "Microstep per tick per m/s^2 of x acceleration error (3-axis TMAF only)."
    )
    alpha_y: float = gain(
        0.6, 0.0, 3.0, 0.01, "%/(m/s^2)/tick", "Microstep per tick per m/s^2 of y acceleration error (3-axis TMAF only)."
    )
    alpha_z: float = gain(0.6, 0.0, 3.0, 0.01, "%/(m/s^2)/tick", "Microstep per tick per m/s^2 of z acceleration error.")
    beta_x: float = gain(
        0.02, 0.0, 0.5, 0.001, "%/(m/s^3)/tick", "Microstep per tick per m/s^3 of x jerk error (3-axis TMAF only)."
    )
    beta_y: float = gain(
        0.02, 0.0, 0.5, 0.001, "%/(m/s^3)/tick", "Microstep per tick per m/s^3 of y jerk error (3-axis TMAF only)."
    )
    beta_z: float = gain(0.02, 0.0, 0.5, 0.001, "%/(m/s^3)/tick", "Microstep per tick per m/s^3 of z jerk error.")
    gamma0: float = gain(
        0.0,
        0.0,
        100.0,
        0.5,
        "%",
        "Start value Gamma_0 of the z accumulator at flight start (paper: 0). A value near hover thrust shortens take-off.",
    )
    max_step: float = gain(
        5.0,
        0.1,
        20.0,
        0.1,
        "%/tick",
        "Largest single microstep |dGamma| per tick; bounds the response to one corrupt accelerometer sample.",
    )
    accel_cutoff_hz: float = gain(
        15.0,
        0.5,
        200.0,
        0.5,
        "Hz",
        "Cut-off of an optional first-order low-pass on TMAF's accelerometer input (used when options.tmaf_accel_filter "
        "is on; the paper's TMAF runs unfiltered).",
    )


class Yaw(_Block):
    """PID_omega: yaw error (rad, wrapped to [-pi, pi]) to yaw-rate command (rad/s)."""

    title: str = Field("PID_omega  yaw", exclude=True, repr=False)
    kp: float = gain(0.4, 0.0, 5.0, 0.01, "1/s", "Yaw P gain: rad/s per rad of heading error.")
    ki: float = gain(0.01, 0.0, 2.0, 0.005, "1/s^2", "Yaw I gain: rad/s per rad*s of heading error.")
    kd: float = gain(0.8, 0.0, 5.0, 0.01, "-", "Yaw D gain: rad/s per rad/s of heading error rate.")


class DirectAcceleration(_Block):
    """DA (Hamandi, Tognon, Franchi, ICRA 2020): f = mu (a* + g) + lambda * integral(e_a dt).

    The paper publishes no DA gains. Defaults: mu is the model value for the default vehicle
    with its gripper (3.4 kg over 64 N max thrust -> 5.3 % per m/s^2). lambda was tuned on the
    vertical point-mass plant (80 Hz, 40 ms motor lag, 0.08 m/s^2 accelerometer noise, the
    15 Hz filter on) to the same noise budget as TMAF: lambda = 120 gives the hover thrust
    chatter (std of tick-to-tick thrust change, about 0.09 %) that TMAF shows at the paper's
    alpha and beta. Larger lambda recovers faster and chatters more.
    """

    title: str = Field("DA  direct acceleration feedback", exclude=True, repr=False)
    mu: float = gain(
        5.3, 0.0, 20.0, 0.05, "%/(m/s^2)", "Feed-forward: % of max thrust per m/s^2 of (a* + g); absorbs mass and gravity."
    )
    lambda_x: float = gain(120.0, 0.0, 400.0, 1.0, "%/(m/s)", "Integral gain on the x acceleration error (DA with GT only).")
    lambda_y: float = gain(120.0, 0.0, 400.0, 1.0, "%/(m/s)", "Integral gain on the y acceleration error (DA with GT only).")
    lambda_z: float = gain(
        120.0, 0.0, 400.0, 1.0, "%/(m/s)", "Integral gain on the z acceleration error: % of thrust per m/s of integrated error."
    )
    accel_cutoff_hz: float = gain(
        15.0,
        0.5,
        200.0,
        0.5,
        "Hz",
        "Cut-off of DA's first-order low-lag accelerometer filter (used when options.da_accel_filter is on).",
    )
    integral_max: float = gain(
        40.0, 0.0, 100.0, 0.5, "%", "Clamp on |lambda * integral(e_a)|, the share of thrust the integral may hold."
    )


class ModelInversion(_Block):
    """MI: f = m_nominal (a* + g), the classic open-loop thrust law, with a nominal mass."""

    title: str = Field("MI  model inversion", exclude=True, repr=False)
    mass: float = gain(
        3.4, 0.1, 50.0, 0.05, "kg", "Nominal mass MI believes the vehicle has (default: airframe + gripper, no payload)."
    )
    thrust_max: float = gain(64.0, 1.0, 1000.0, 0.5, "N", "Nominal maximum total thrust that 100 % produces.")


class Geometric(_Block):
    """GT (Lee, Leok, McClamroch 2010) attitude from the force vector: z_B* = f*/|f*|."""

    title: str = Field("GT  geometric tracking attitude", exclude=True, repr=False)
    min_fz: float = gain(5.0, 0.0, 50.0, 0.5, "%", "Lower bound on the vertical force component, so z_B* always points up.")
    max_fxy: float = gain(40.0, 0.0, 100.0, 0.5, "%", "Bound on the horizontal force magnitude before the tilt limit applies.")


class Dmc(_Block):
    """DMC: heading-frame horizontal acceleration q_D (m/s^2) to roll*/pitch* (rad)."""

    title: str = Field("DMC  decoupled motion control", exclude=True, repr=False)
    tilt_per_accel: float = gain(
        1.0 / GRAVITY,
        0.0,
        0.5,
        0.001,
        "rad/(m/s^2)",
        "Tilt commanded per m/s^2 of q_D: pitch* = s q_Dx, roll* = -s q_Dy (default 1/g, the small-angle value).",
    )


class Limits(_Block):
    """Saturations shared by every preset."""

    title: str = Field("Limits", exclude=True, repr=False)
    max_tilt: float = gain(0.35, 0.05, 1.0, 0.01, "rad", "Largest roll* or pitch* command; keeps z_B . z_W > 0.")
    thrust_min: float = gain(0.0, 0.0, 50.0, 0.5, "%", "Lowest thrust command (and TMAF accumulator floor).")
    thrust_max: float = gain(95.0, 10.0, 100.0, 0.5, "%", "Highest thrust command (and TMAF accumulator ceiling).")
    max_yaw_rate: float = gain(1.0, 0.05, 6.0, 0.05, "rad/s", "Largest yaw-rate command.")
    max_vel_xy: float = gain(1.0, 0.05, 10.0, 0.05, "m/s", "Clamp on the horizontal velocity set point from PID_p.")
    max_vel_z: float = gain(0.8, 0.05, 10.0, 0.05, "m/s", "Clamp on the vertical velocity set point from PID_p.")
    max_acc_xy: float = gain(4.0, 0.1, 20.0, 0.1, "m/s^2", "Clamp on horizontal a* from PID_v.")
    max_acc_z: float = gain(4.0, 0.1, 20.0, 0.1, "m/s^2", "Clamp on vertical a* from PID_v.")
    pid_p_i_max: float = gain(0.5, 0.0, 5.0, 0.01, "m/s", "Clamp on the position integral term's share of v*.")
    pid_v_i_max: float = gain(2.0, 0.0, 10.0, 0.05, "m/s^2", "Clamp on the velocity integral term's share of a*.")
    yaw_i_max: float = gain(0.3, 0.0, 3.0, 0.01, "rad/s", "Clamp on the yaw integral term's share of the yaw-rate command.")


class Rates(_Block):
    """Loop rates. Each loop ticks when its period has elapsed on the caller's timestamps."""

    title: str = Field("Rates", exclude=True, repr=False)
    pos_hz: float = gain(30.0, 5.0, 500.0, 1.0, "Hz", "PID_p rate (paper: 30 Hz, the SLAM rate).")
    vel_hz: float = gain(60.0, 5.0, 500.0, 1.0, "Hz", "PID_v rate (paper: 60 Hz).")
    thrust_hz: float = gain(
        80.0, 5.0, 1000.0, 1.0, "Hz", "Thrust-law rate: TMAF, DA or MI, and the attitude law (paper: 80 Hz, the IMU rate)."
    )
    yaw_hz: float = gain(30.0, 5.0, 500.0, 1.0, "Hz", "PID_omega rate (the paper gives none; runs with the position loop).")
    max_dt_factor: float = gain(3.0, 1.0, 20.0, 0.5, "periods", "dt used by a loop is clamped to this many periods after a gap.")


class Filter(_Block):
    """The cosine-weighted moving average every derivative passes through."""

    title: str = Field("Derivative filter", exclude=True, repr=False)
    zeta_m_deg: float = gain(
        80.0,
        0.0,
        89.0,
        1.0,
        "deg",
        "Spread zeta_m: weights w_i = cos(i zeta_m / N), i = 0 the newest sample (0 = plain average).",
    )
    window: float = gain(4.0, 1.0, 8.0, 1.0, "samples", "Window length N of the derivative filter (paper: 4).")


class Options(_Block):
    """Switches (checkboxes), declared like the gains."""

    title: str = Field("Options", exclude=True, repr=False)
    d_on_measurement: bool = switch(
        True, "Differentiate the measurement (not the error) in PID and TMAF jerk terms, so set-point steps do not kick."
    )
    tmaf_rate_compensation: bool = switch(
        False,
        "Scale TMAF's per-tick microstep by dt * 80 Hz so its bandwidth does not change with its loop rate (off = the paper's law).",
    )
    da_accel_filter: bool = switch(True, "Low-pass the accelerometer before DA (the low-lag filtering DA's authors require).")
    tmaf_accel_filter: bool = switch(
        False,
        "Low-pass the accelerometer before TMAF (off = the paper's law; on for an airframe whose rotor vibration aliases "
        "into the IMU).",
    )


_BLOCKS: dict[str, type[_Block]] = {
    "pid_p": PidPosition,
    "pid_v": PidVelocity,
    "tmaf": Tmaf,
    "yaw": Yaw,
    "da": DirectAcceleration,
    "mi": ModelInversion,
    "gt": Geometric,
    "dmc": Dmc,
    "px4": Px4Hte,
    "limits": Limits,
    "rates": Rates,
    "filter": Filter,
    "options": Options,
}


class GainError(ValueError):
    """A gain value or name was refused. The message names the field and its range; ``key``
    is the dotted name of the (first) field refused, when there is one."""

    def __init__(self, message: str, key: str | None = None) -> None:
        super().__init__(message)
        self.key = key


@dataclass(frozen=True)
class GainSpec:
    """Metadata of one declared field: everything a slider, schema or profile needs."""

    block: str
    name: str
    kind: FieldKind
    default: float | bool
    min: float | None
    max: float | None
    step: float | None
    unit: str
    description: str
    block_title: str
    label: str  # what a slider shows: the field name, or a declared label (PX4's parameter name)

    @property
    def key(self) -> str:
        """Dotted address, e.g. ``"tmaf.alpha_z"``."""
        return f"{self.block}.{self.name}"


def _spec(block: str, cls: type[_Block], name: str) -> GainSpec:
    info = cls.model_fields[name]
    extra = info.json_schema_extra or {}
    lo = hi = None
    for m in info.metadata:
        lo = getattr(m, "ge", lo)
        hi = getattr(m, "le", hi)
    return GainSpec(
        block=block,
        name=name,
        kind=extra.get("kind", "gain"),  # type: ignore[arg-type]
        default=info.default,
        min=lo,
        max=hi,
        step=extra.get("step"),  # type: ignore[arg-type]
        unit=str(extra.get("unit", "")),
        description=info.description or "",
        block_title=cls.model_fields["title"].default,
        label=str(extra.get("label", name)),
    )


def specs() -> list[GainSpec]:
    """All declared fields in display order (block by block)."""
    out = []
    for block, cls in _BLOCKS.items():
        for name in cls.model_fields:
            if name != "title":
                out.append(_spec(block, cls, name))
    return out


def spec(key: str) -> GainSpec:
    """Metadata of one field by its dotted key; :class:`GainError` if there is no such field."""
    block, _, name = key.partition(".")
    cls = _BLOCKS.get(block)
    if cls is None or name not in cls.model_fields or name == "title":
        raise GainError(f"unknown gain {key!r}; known blocks: {', '.join(_BLOCKS)}", key)
    return _spec(block, cls, name)


def round_to_step(key: str, value: float, lo: float, hi: float) -> float:
    """``value`` on the gain's declared slider step, inside [lo, hi] (so the console can set it exactly)."""
    st = spec(key).step or 0.0
    if st > 0:
        value = round(round(value / st) * st, 10)
        lo_s, hi_s = math.ceil(lo / st - 1e-9) * st, math.floor(hi / st + 1e-9) * st
        value = min(max(value, round(lo_s, 10)), round(hi_s, 10))
    return float(value)


def _describe(exc: ValidationError, block: str) -> str:
    parts = []
    for err in exc.errors():
        name = ".".join(str(x) for x in err["loc"])
        key = f"{block}.{name}"
        try:
            s = spec(key)
            rng = f" (allowed {s.min:g} .. {s.max:g} {s.unit})" if s.kind == "gain" else ""
        except GainError:
            rng = ""
        parts.append(f"{key}: {err['msg']}, got {err.get('input')!r}{rng}")
    return "; ".join(parts)


@dataclass(frozen=True)
class AxisVectors:
    """Per-axis gains as tuples of Python floats (x, y, z), built once per Gains for the control
    loop (a float tuple indexes and multiplies faster than a 3-element numpy array)."""

    kp_p: tuple[float, ...]
    ki_p: tuple[float, ...]
    kd_p: tuple[float, ...]
    kp_v: tuple[float, ...]
    ki_v: tuple[float, ...]
    kd_v: tuple[float, ...]
    vel_max: tuple[float, ...]
    acc_max: tuple[float, ...]
    yaw_kp: tuple[float, ...]
    yaw_ki: tuple[float, ...]
    yaw_kd: tuple[float, ...]
    yaw_rate_max: tuple[float, ...]
    alpha: tuple[float, ...]
    beta: tuple[float, ...]
    lam: tuple[float, ...]


class Gains(BaseModel):
    """The complete, validated set of gains in force. Immutable: changes make a new object."""

    model_config = ConfigDict(frozen=True, extra="forbid", ignored_types=(cached_property,))

    pid_p: PidPosition = PidPosition()
    pid_v: PidVelocity = PidVelocity()
    tmaf: Tmaf = Tmaf()
    yaw: Yaw = Yaw()
    da: DirectAcceleration = DirectAcceleration()
    mi: ModelInversion = ModelInversion()
    gt: Geometric = Geometric()
    dmc: Dmc = Dmc()
    px4: Px4Hte = Px4Hte()
    limits: Limits = Limits()
    rates: Rates = Rates()
    filter: Filter = Filter()
    options: Options = Options()

    # ---- construction -------------------------------------------------------------------
    @classmethod
    def from_flat(cls, values: dict[str, Any] | None = None, base: Gains | None = None) -> Gains:
        """Build from ``{"block.field": value}``, starting at ``base`` (default: the paper's)."""
        return (base or cls()).with_updates(values or {})

    @classmethod
    def from_nested(cls, data: dict[str, Any]) -> Gains:
        """Build from ``{"block": {"field": value}}`` (the profile-file layout)."""
        if not isinstance(data, dict):
            raise GainError(f"a gain profile must be a mapping of blocks, got {type(data).__name__}")
        flat: dict[str, Any] = {}
        for block, fields in data.items():
            if block not in _BLOCKS:
                raise GainError(f"unknown gain block {block!r}; known blocks: {', '.join(_BLOCKS)}")
            if not isinstance(fields, dict):
                raise GainError(f"gain block {block!r} must be a mapping of field: value")
            for name, value in fields.items():
                flat[f"{block}.{name}"] = value
        return cls().with_updates(flat)

    def with_updates(self, values: dict[str, Any]) -> Gains:
        """A copy with some fields changed, validated field by field.

        Raises :class:`GainError` naming every refused field and its allowed range; nothing
        is changed when any value is refused.
        """
        per_block: dict[str, dict[str, Any]] = {}
        for key, value in values.items():
            s = spec(key)  # raises on unknown names
            if s.kind == "gain":
                if isinstance(value, bool) or not isinstance(value, (int, float)):
                    raise GainError(f"{key}: expected a number, got {value!r}", key)
                if not math.isfinite(float(value)):
                    raise GainError(
                        f"{key}: must be a finite number, got {value!r} (allowed {s.min:g} .. {s.max:g} {s.unit})", key
                    )
                value = float(value)
            elif not isinstance(value, bool):
                raise GainError(f"{key}: expected true or false, got {value!r}", key)
            per_block.setdefault(s.block, {})[s.name] = value
        updates = {}
        for block, fields in per_block.items():
            current = getattr(self, block)
            merged = {k: v for k, v in current.model_dump().items()} | fields
            try:
                updates[block] = _BLOCKS[block](**merged)
            except ValidationError as exc:
                first = ".".join(str(x) for x in exc.errors()[0]["loc"])
                raise GainError(_describe(exc, block), f"{block}.{first}") from None
        new = self.model_copy(update=updates)
        for view in ("vectors", "px4_vectors"):  # the copy must not inherit the cached per-axis views
            new.__dict__.pop(view, None)
        return new

    # ---- views ----------------------------------------------------------------------------
    @cached_property
    def vectors(self) -> AxisVectors:
        """The per-axis gains as float tuples (cached: a Gains never changes)."""

        def v(block: BaseModel, name: str) -> tuple[float, ...]:
            return tuple(float(getattr(block, f"{name}_{a}")) for a in "xyz")

        lim = self.limits
        return AxisVectors(
            kp_p=v(self.pid_p, "kp"),
            ki_p=v(self.pid_p, "ki"),
            kd_p=v(self.pid_p, "kd"),
            kp_v=v(self.pid_v, "kp"),
            ki_v=v(self.pid_v, "ki"),
            kd_v=v(self.pid_v, "kd"),
            vel_max=(lim.max_vel_xy, lim.max_vel_xy, lim.max_vel_z),
            acc_max=(lim.max_acc_xy, lim.max_acc_xy, lim.max_acc_z),
            yaw_kp=(self.yaw.kp,),
            yaw_ki=(self.yaw.ki,),
            yaw_kd=(self.yaw.kd,),
            yaw_rate_max=(lim.max_yaw_rate,),
            alpha=v(self.tmaf, "alpha"),
            beta=v(self.tmaf, "beta"),
            lam=v(self.da, "lambda"),
        )

    @cached_property
    def px4_vectors(self) -> AxisVectors:
        """The per-axis gains the ``px4-hte`` preset flies: x and y as :attr:`vectors`, z from
        PX4's vertical loops (MPC_Z_P alone on position; MPC_Z_VEL_{P,I,D}_ACC on velocity)."""
        v, p = self.vectors, self.px4
        z = lambda xyz, new: (xyz[0], xyz[1], float(new))  # noqa: E731
        return replace(
            v,
            kp_p=z(v.kp_p, p.mpc_z_p),
            ki_p=z(v.ki_p, 0.0),
            kd_p=z(v.kd_p, 0.0),
            kp_v=z(v.kp_v, p.mpc_z_vel_p_acc),
            ki_v=z(v.ki_v, p.mpc_z_vel_i_acc),
            kd_v=z(v.kd_v, p.mpc_z_vel_d_acc),
        )

    def get(self, key: str) -> float | bool:
        """Value of one field by dotted key."""
        s = spec(key)
        return getattr(getattr(self, s.block), s.name)

    def flat(self) -> dict[str, float | bool]:
        """``{"block.field": value}`` for every declared field."""
        return {s.key: self.get(s.key) for s in specs()}

    def nested(self) -> dict[str, dict[str, float | bool]]:
        """``{"block": {"field": value}}`` -- the profile-file layout."""
        return {block: getattr(self, block).model_dump() for block in _BLOCKS}

    def diff(self, other: Gains | None = None) -> dict[str, tuple[float | bool, float | bool]]:
        """Fields that differ from ``other`` (default: the paper's defaults): key -> (other, self)."""
        ref = (other or Gains()).flat()
        return {k: (ref[k], v) for k, v in self.flat().items() if v != ref[k]}


def block_names() -> list[str]:
    """Names of the gain blocks, in display order."""
    return list(_BLOCKS)
