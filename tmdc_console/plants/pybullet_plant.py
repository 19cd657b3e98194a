"""The simulated vehicle: PyBullet rigid-body physics, an emulated flight controller, motors,
aerodynamic effects, payloads, disturbances and the onboard sensors + EKF.

Time line (all from one physics step counter, so runs repeat exactly):
- physics at ``spec.physics_hz`` (1 kHz default); external forces are re-applied every step
  because PyBullet clears them after each ``stepSimulation``;
- the flight controller every physics_hz / rate_hz steps (500 Hz default);
- the IMU at ``sensors.imu_hz`` (80 Hz), SLAM position at ``sensors.position_hz`` (30 Hz)
  delivered ``position_latency`` later, both into the EKF.

Frames: world ENU/FLU with its origin at the body origin's rest position (the ground plane is
at z = -gear_height); body FLU. PyBullet's base frame is the vehicle's centre of mass, so body
origin = base position - R @ cog.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..core.frames import euler_to_matrix
from ..core.gains import GRAVITY
from ..core.types import Command, Estimate
from ..estimation import LandDetector, PositionEkf, SensorSuite
from ..estimation.vibration import RotorVibration
from ..vehicle import VehicleSpec
from .base import Plant, TruthState
from .disturbances import Fan, GaussMarkov, Push
from .flight_controller import FlightController
from .quiet_pybullet import connect_direct, pb

FC_INTEGRATE_ABOVE = 10.0  # % thrust command above which the emulated FC's rate integrator runs


@dataclass(frozen=True)
class Workspace:
    """Where the vehicle flies. Distances in m, world frame.

    kind: "open" (ceiling only) or "constrained" (walls ``wall_clearance`` from the vehicle's
    widest point on either side in y; touching one is a crash). bounds: leaving the box
    |x|, |y| < bounds[0..1] or z > bounds[2] ends the run.
    """

    kind: str = "open"
    ceiling: float = 2.5
    wall_clearance: float = 0.10
    bounds: tuple[float, float, float] = (4.0, 4.0, 3.0)


@dataclass
class Payload:
    name: str
    mass: float
    offset: np.ndarray  # body coordinates of its centre (m)
    body: int
    constraint: int | None
    size: float


@dataclass
class Crash:
    t: float
    reason: str


@dataclass
class _Latched:
    """Sensor outputs held between samples (what the companion computer last received)."""

    acc_world: np.ndarray = field(default_factory=lambda: np.zeros(3))
    acc_body: np.ndarray = field(default_factory=lambda: np.array([0.0, 0.0, GRAVITY]))
    gyro: np.ndarray = field(default_factory=lambda: np.zeros(3))
    rpy: tuple[float, float, float] = (0.0, 0.0, 0.0)
    t_imu: float = 0.0


class PyBulletPlant(Plant):
    """One simulated vehicle in its own PyBullet DIRECT server."""

    kind = "pybullet"

    def __init__(self, spec: VehicleSpec, workspace: Workspace | None = None, seed: int = 0) -> None:
        self.spec = spec
        self.workspace = workspace or Workspace()
        self.seed = seed
        self.client = connect_direct()
        self.dt = 1.0 / spec.physics_hz
        self.fc_every = int(round(spec.physics_hz / spec.flight_controller.rate_hz))
        self.fc = FlightController(spec)
        self._build_world()
        self.reset(seed)

    # ---- construction ---------------------------------------------------------------------
    def _build_world(self) -> None:
        c, spec = self.client, self.spec
        pb.resetSimulation(physicsClientId=c)
        pb.setGravity(0, 0, -GRAVITY, physicsClientId=c)
        pb.setTimeStep(self.dt, physicsClientId=c)
        pb.setPhysicsEngineParameter(numSolverIterations=20, deterministicOverlappingPairs=1, physicsClientId=c)
        self.ground_z = -spec.airframe.gear_height
        plane = pb.createCollisionShape(pb.GEOM_PLANE, physicsClientId=c)
        self.ground = pb.createMultiBody(0, plane, basePosition=[0, 0, self.ground_z], physicsClientId=c)
        pb.changeDynamics(self.ground, -1, lateralFriction=0.8, restitution=0.0, physicsClientId=c)
        self.obstacles: dict[int, str] = {}  # static body -> what touching it is called
        ws = self.workspace
        if ws.ceiling:
            ceil = pb.createCollisionShape(pb.GEOM_BOX, halfExtents=[20, 20, 0.05], physicsClientId=c)
            self.obstacles[
                pb.createMultiBody(0, ceil, basePosition=[0, 0, self.ground_z + ws.ceiling + 0.05], physicsClientId=c)
            ] = "ceiling"
        if ws.kind == "constrained":
            y = spec.half_width + ws.wall_clearance
            box = pb.createCollisionShape(pb.GEOM_BOX, halfExtents=[6, 0.05, 2.0], physicsClientId=c)
            for s, side in ((1, "left"), (-1, "right")):
                body = pb.createMultiBody(0, box, basePosition=[0, s * (y + 0.05), self.ground_z + 2.0], physicsClientId=c)
                self.obstacles[body] = f"{side} wall"
        # Vehicle: one rigid body (frame + gripper arm) whose base frame is the combined CoG.
        cog = spec.cog
        sx, sy, sz = spec.airframe.size
        gear = spec.airframe.gear_height
        # frame slab in the rotor plane, and the landing gear down to the skids
        shapes = [
            (pb.GEOM_BOX, [sx / 2, sy / 2, 0.04], [0.0, 0.0, 0.0]),
            (pb.GEOM_BOX, [0.25, 0.25, gear / 2], [0.0, 0.0, -gear / 2]),
        ]
        if spec.gripper:
            g = spec.gripper
            root, jaw = np.array(g.root), np.array(g.jaw)
            mid, half = (root + jaw) / 2, np.abs(jaw - root) / 2 + g.arm_radius
            shapes.append((pb.GEOM_BOX, list(np.maximum(half, 0.02)), list(mid)))
        col = pb.createCollisionShapeArray(
            shapeTypes=[s[0] for s in shapes],
            halfExtents=[s[1] for s in shapes],
            collisionFramePositions=[list(np.array(s[2]) - cog) for s in shapes],
            physicsClientId=c,
        )
        self.body = pb.createMultiBody(
            baseMass=spec.mass,
            baseCollisionShapeIndex=col,
            basePosition=list(cog),
            physicsClientId=c,
        )
        pb.changeDynamics(
            self.body,
            -1,
            localInertiaDiagonal=list(spec.inertia),
            lateralFriction=0.8,
            restitution=0.0,
            linearDamping=0.0,
            angularDamping=0.0,
            physicsClientId=c,
        )
        self._rotor_r = [list(r - cog) for r in spec.rotor_positions]  # lever arms about the CoG
        self._cog = cog
        self._spin = tuple(float(x) for x in spec.rotor_spin)
        # constants of the per-step path
        self._motor_alpha = self.dt / (spec.rotors.motor_tau + self.dt)
        self._kq = spec.rotors.torque_coefficient
        self._ge_r16 = spec.rotors.radius**2 / 16.0
        self._ge_hmin = 0.5 * spec.rotors.radius
        self._batt = 1.0
        # contacts and crash limits every 5 ms: fine enough to catch a touch, cheap enough
        self._contact_every = max(1, int(round(spec.physics_hz * 0.005)))

    def reset(self, seed: int | None = None, start: tuple[float, float, float] | None = None) -> None:
        """Back on the ground at the origin (or at rest in the air at ``start``, m), fresh
        battery, no payload, new noise from ``seed``."""
        c = self.client
        if seed is not None:
            self.seed = seed
        ss = np.random.SeedSequence(self.seed)
        # a fifth stream for the rotors' vibration phases: spawn(n)'s first four children do not
        # depend on n, so adding it left every earlier run's noise as it was
        sensor_rng, gust_rng, fan_rng, self._misc_rng, vib_rng = (np.random.default_rng(s) for s in ss.spawn(5))
        for pl in list(getattr(self, "payloads", {}).values()):
            self._remove_payload(pl)
        self.payloads: dict[str, Payload] = {}
        self._dropped: list[int] = getattr(self, "_dropped", [])
        for b in self._dropped:
            pb.removeBody(b, physicsClientId=c)
        self._dropped = []
        origin = np.zeros(3) if start is None else np.asarray(start, dtype=float)
        pb.resetBasePositionAndOrientation(self.body, list(origin + self._cog), [0, 0, 0, 1], physicsClientId=c)
        pb.resetBaseVelocity(self.body, [0, 0, 0], [0, 0, 0], physicsClientId=c)
        self.fc.reset()
        self.step_count = 0
        self._t = 0.0
        self.motor = [0.0, 0.0, 0.0, 0.0]  # N, after the motor lag (before battery / ground effect)
        self.motor_cmd = [0.0, 0.0, 0.0, 0.0]
        self.rotor_thrust = [0.0, 0.0, 0.0, 0.0]  # N delivered
        self.battery_factor = 1.0
        self.battery_sag = self.spec.battery.sag_per_minute
        self.flight_time = 0.0
        self.sensors = SensorSuite(self.spec.sensors, sensor_rng)
        self.ekf = PositionEkf(self.spec.sensors.accel_noise, self.spec.sensors.position_noise, self.spec.sensors.attitude_noise)
        self.vibration = RotorVibration.for_vehicle(self.spec, vib_rng)
        self.land = LandDetector()
        self.land.landed = start is None or start[2] < self.land.low
        #: per-rotor thrust commands (N) that bypass the flight controller, for open-loop tests
        self.open_loop_motors: list[float] | None = None
        self.latched = _Latched()
        self._pos_queue: list[tuple[float, float, np.ndarray]] = []  # (deliver at, captured at, fix)
        self._next_imu = 0.0
        self._next_pos = 0.0
        self.gusts: GaussMarkov | None = None
        self._gust_rng = gust_rng
        self._fan_rng = fan_rng
        self.fan: Fan | None = None
        self.pushes: list[Push] = []
        self.external = np.zeros(3)
        self.crash: Crash | None = None
        self.contact = ""
        self._read_state()
        self._prev_v = self._v
        self._imu_v, self._imu_v_t = np.zeros(3), 0.0
        self._imu_log: list[tuple[float, np.ndarray, np.ndarray]] = []
        self._a_imu = np.zeros(3)
        self.ekf.reset(self.p.copy())
        if start is not None and start[2] > 0:
            # rotors already spinning at the torque-free hover split, so it does not drop at once
            self.motor = self.fc.mix(self.spec.mass * GRAVITY, [0.0, 0.0, 0.0])

    # ---- Plant interface ------------------------------------------------------------------
    @property
    def time(self) -> float:
        return self._t

    def advance(self, t: float) -> None:
        """Step physics until ``t`` (s); stops early if the vehicle crashes."""
        n = int(round((t - self._t) / self.dt))
        for _ in range(n):
            if self.crash:
                return
            self._step()

    def command(self, cmd: Command) -> None:
        self.fc.set_command(cmd.thrust, cmd.roll, cmd.pitch, cmd.yaw_rate)

    def estimate(self) -> Estimate:
        x = self.ekf.x
        la = self.latched
        a = la.acc_world - x[6:9]
        on_ground = self.land.update(self._t, float(x[2]), float(x[5]))
        roll, pitch, yaw = la.rpy
        return Estimate(t=self._t, p=x[0:3], v=x[3:6], a=a, roll=roll, pitch=pitch, yaw=yaw, omega=la.gyro, on_ground=on_ground)

    def drain_imu(self) -> list[tuple[float, np.ndarray, np.ndarray]]:
        """IMU samples (t s, specific force m/s^2 body FLU, gyro rad/s) since the last drain."""
        out, self._imu_log = self._imu_log, []
        return out

    def truth(self) -> TruthState:
        return TruthState(
            t=self._t,
            p=self.p.copy(),
            v=self.v.copy(),
            a=self._acc.copy(),
            quat=np.array([self.q[3], self.q[0], self.q[1], self.q[2]]),
            omega=self.omega_b.copy(),
            rpy=self.rpy,
            rotor_thrust=np.array(self.rotor_thrust),
            mass=self.total_mass,
            contact=self.contact,
        )

    def close(self) -> None:
        if self.client is not None and pb.isConnected(self.client):
            pb.disconnect(self.client)
        self.client = None

    # ---- scenario hooks -------------------------------------------------------------------
    @property
    def total_mass(self) -> float:
        return self.spec.mass + sum(p.mass for p in self.payloads.values())

    def grasp(self, name: str, mass: float, offset: tuple[float, float, float], size: float = 0.06) -> None:
        """Attach a payload of ``mass`` kg with its centre at ``offset`` (m, body coordinates)
        by a fixed constraint made at the current pose (no jerk): mass, CoG and inertia change."""
        if name in self.payloads:
            raise ValueError(f"payload {name!r} is already attached")
        c = self.client
        off = np.asarray(offset, dtype=float)
        r = self.R
        world = self.p + r @ off
        col = pb.createCollisionShape(pb.GEOM_BOX, halfExtents=[size / 2] * 3, physicsClientId=c)
        body = pb.createMultiBody(mass, col, basePosition=list(world), baseOrientation=list(self.q), physicsClientId=c)
        # the payload sits in (or on) the vehicle: never let it collide with the vehicle or with
        # another payload held at the same place, or the contact solver fights the constraint
        for other in [self.body] + [p.body for p in self.payloads.values()]:
            pb.setCollisionFilterPair(other, body, -1, -1, 0, physicsClientId=c)
        v, w = pb.getBaseVelocity(self.body, physicsClientId=c)
        # the payload starts moving with the jaw: v + w x r, so the attach itself adds no impulse
        lever = r @ (off - self._cog)
        pb.resetBaseVelocity(body, list(np.asarray(v) + np.cross(w, lever)), list(w), physicsClientId=c)
        cons = pb.createConstraint(
            self.body,
            -1,
            body,
            -1,
            pb.JOINT_FIXED,
            [0, 0, 0],
            parentFramePosition=list(off - self._cog),
            childFramePosition=[0, 0, 0],
            physicsClientId=c,
        )
        pb.changeConstraint(cons, maxForce=5000, physicsClientId=c)
        self.payloads[name] = Payload(name, mass, off, body, cons, size)

    def release(self, name: str | None = None) -> None:
        """Let go of a payload (the most recent one if no name); it falls away physically."""
        if not self.payloads:
            raise ValueError("no payload to release")
        name = name or list(self.payloads)[-1]
        if name not in self.payloads:
            raise ValueError(f"no payload named {name!r} (attached: {', '.join(self.payloads)})")
        pl = self.payloads.pop(name)
        pb.removeConstraint(pl.constraint, physicsClientId=self.client)
        self._dropped.append(pl.body)

    def _remove_payload(self, pl: Payload) -> None:
        if pl.constraint is not None:
            pb.removeConstraint(pl.constraint, physicsClientId=self.client)
        pb.removeBody(pl.body, physicsClientId=self.client)

    def push(self, force: tuple[float, float, float], duration: float) -> None:
        """Apply ``force`` (N, world) for ``duration`` s from now."""
        self.pushes.append(Push(np.asarray(force, dtype=float), self._t, duration))

    def set_fan(self, on: bool, strength: float = 10.0, turbulence: float = 2.0, center=(0.0, 0.0), radius: float = 0.6) -> None:
        if not on:
            if self.fan:
                self.fan.on = False
            return
        self.fan = Fan(center, radius, strength, turbulence, self._fan_rng, height=self.workspace.ceiling + self.ground_z)

    def set_gusts(self, rms: float, tau: float = 0.5) -> None:
        """Wind gusts: ``rms`` N per horizontal axis (half of it vertically); 0 stops them."""
        self.gusts = GaussMarkov(np.array([rms, rms, 0.5 * rms]), tau, self._gust_rng) if rms > 0 else None

    def set_battery(self, level: str | float) -> None:
        """ "full", "half" (50 % charge), "aged", or a thrust factor (0-1] for the same command."""
        b = self.spec.battery
        if level == "full":
            self.battery_factor, self.battery_sag = 1.0, b.sag_per_minute
        elif level == "half":
            self.battery_factor, self.battery_sag = b.half_charge_factor, b.sag_per_minute
        elif level == "aged":
            self.battery_factor, self.battery_sag = b.aged_factor, b.aged_sag_per_minute
        else:
            f = float(level)
            if not 0.0 < f <= 1.0:
                raise ValueError(f"battery factor must be in (0, 1], got {level!r}")
            self.battery_factor = f

    def set_sensor(self, latency: float | None = None, dropout: float | None = None, vibration: float | None = None) -> None:
        """Change the position latency (s), drop position fixes for ``dropout`` s from now, or set
        the rotors' vibration on the accelerometer (m/s^2 peak per rotor at hover thrust)."""
        if latency is not None:
            self.sensors.position_latency = latency
        if vibration is not None:
            self.vibration.amplitude = vibration
        if dropout is not None:
            self.sensors.dropout_until = self._t + dropout

    # ---- the physics step -----------------------------------------------------------------
    # The per-step path uses plain floats and tuples: numpy's per-call overhead on 3-vectors
    # would cost more than the physics. numpy views (p, v, R, ...) are built on demand.
    def _read_state(self) -> None:
        c = self.client
        pos, q = pb.getBasePositionAndOrientation(self.body, physicsClientId=c)
        v, w = pb.getBaseVelocity(self.body, physicsClientId=c)
        # one multiply-compare per step: x * 0 is 0 for every finite x, NaN for NaN and +-inf
        if (pos[0] + pos[1] + pos[2] + v[0] + v[1] + v[2] + w[0] + w[1] + w[2]) * 0.0 != 0.0:
            pos, q, v, w = self._diverged(pos, v, w)
        self._prev_v = getattr(self, "_v", v)
        self._pos, self.q, self._v, self._w = pos, q, v, w
        x, y, z, qw = q
        self._R = (
            (1 - 2 * (y * y + z * z), 2 * (x * y - qw * z), 2 * (x * z + qw * y)),
            (2 * (x * y + qw * z), 1 - 2 * (x * x + z * z), 2 * (y * z - qw * x)),
            (2 * (x * z - qw * y), 2 * (y * z + qw * x), 1 - 2 * (x * x + y * y)),
        )
        self._lazy: dict[str, object] = {}

    def _diverged(self, pos: tuple, v: tuple, w: tuple) -> tuple[tuple, tuple, tuple, tuple]:
        """The physics produced a non-finite state: that ends the flight as a crash, and the
        body is put back at rest where it last was, so no NaN reaches the sensors, the EKF or
        the telemetry. Returns the state to carry on from (position, quaternion, v, omega)."""
        bad = [
            name for name, x in (("position", pos), ("velocity", v), ("angular velocity", w)) if not all(map(math.isfinite, x))
        ]
        ext = tuple(float(x) for x in self.external)
        if self.crash is None:
            self.crash = Crash(self._t, f"the physics diverged: non-finite {', '.join(bad)} (external force {ext} N)")
        last_pos, last_q = getattr(self, "_pos", tuple(self._cog)), getattr(self, "q", (0.0, 0.0, 0.0, 1.0))
        c = self.client
        pb.resetBasePositionAndOrientation(self.body, list(last_pos), list(last_q), physicsClientId=c)
        pb.resetBaseVelocity(self.body, [0.0, 0.0, 0.0], [0.0, 0.0, 0.0], physicsClientId=c)
        self.pushes, self.fan, self.gusts = [], None, None
        return tuple(last_pos), tuple(last_q), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0)

    def _cached(self, key: str, make):  # noqa: ANN001, ANN202 - tiny private helper
        val = self._lazy.get(key)
        if val is None:
            val = self._lazy[key] = make()
        return val

    @property
    def R(self) -> np.ndarray:  # noqa: N802 - the rotation matrix is R everywhere in the docs
        """Body-to-world rotation (3x3)."""
        return self._cached("R", lambda: np.array(self._R))

    @property
    def com(self) -> np.ndarray:
        return self._cached("com", lambda: np.array(self._pos))

    @property
    def p(self) -> np.ndarray:
        """Body-origin position (m, world)."""
        return self._cached("p", lambda: self.com - self.R @ self._cog)

    @property
    def v(self) -> np.ndarray:
        return self._cached("v", lambda: np.array(self._v))

    @property
    def omega_b(self) -> np.ndarray:
        return self._cached("omega_b", lambda: self.R.T @ np.array(self._w))

    @property
    def _acc(self) -> np.ndarray:
        """Linear acceleration of the CoG (m/s^2, world) over the last physics step."""
        return self._cached("acc", lambda: (np.array(self._v) - np.array(self._prev_v)) / self.dt)

    @property
    def rpy(self) -> tuple[float, float, float]:
        r = self._R
        return (math.atan2(r[2][1], r[2][2]), -math.asin(max(-1.0, min(1.0, r[2][0]))), math.atan2(r[1][0], r[0][0]))

    def _step(self) -> None:
        c = self.client
        spec = self.spec
        dt = self.dt
        k = self.step_count
        r = self._R
        if k % self.fc_every == 0:
            # The rate integrator runs once the rotors carry weight: on the skids it has no error
            # to integrate, and at lift-off it must already hold the torque it will need.
            integrate = self.fc.setpoint[0] > FC_INTEGRATE_ABOVE
            w = self._w
            omega_b = (
                r[0][0] * w[0] + r[1][0] * w[1] + r[2][0] * w[2],
                r[0][1] * w[0] + r[1][1] * w[1] + r[2][1] * w[2],
                r[0][2] * w[0] + r[1][2] * w[1] + r[2][2] * w[2],
            )
            roll, pitch, _ = self.rpy
            self.motor_cmd = self.fc.step(roll, pitch, omega_b, integrate)
            if self.open_loop_motors is not None:
                self.motor_cmd = list(self.open_loop_motors)
            # battery: the thrust factor changes slowly, so once per flight-controller tick
            self._batt = self.battery_factor * max(0.3, 1.0 - self.battery_sag * self.flight_time / 60.0)
        # motors (first-order lag on thrust), then battery and ground effect per rotor; the
        # Cheeseman-Bennett factor 1 / (1 - (R / 4h)^2) is inlined (see ground_effect_factor)
        a = self._motor_alpha
        m = self.motor
        mc = self.motor_cmd
        batt = self._batt
        r16, h_min = self._ge_r16, self._ge_hmin
        thrust = self.rotor_thrust
        total = tau_x = tau_y = tau_z = 0.0
        rz0, rz1, rz2 = r[2]
        base_h = self._pos[2] - self.ground_z
        kq = self._kq
        for i in range(4):
            mi = m[i] + (mc[i] - m[i]) * a
            m[i] = mi
            rx, ry, rzz = self._rotor_r[i]
            h = base_h + rz0 * rx + rz1 * ry + rz2 * rzz
            if h < h_min:
                h = h_min
            f = mi * batt / (1.0 - r16 / (h * h))
            thrust[i] = f
            total += f
            tau_x += ry * f
            tau_y -= rx * f
            tau_z -= self._spin[i] * kq * f
        # drag: linear in body axes plus rotor (induced) drag on the horizontal body speed
        v = self._v
        vb0 = r[0][0] * v[0] + r[1][0] * v[1] + r[2][0] * v[2]
        vb1 = r[0][1] * v[0] + r[1][1] * v[1] + r[2][1] * v[2]
        vb2 = r[0][2] * v[0] + r[1][2] * v[1] + r[2][2] * v[2]
        lin = spec.drag.linear
        rd = spec.drag.rotor * total
        d0 = -(lin[0] + rd) * vb0
        d1 = -(lin[1] + rd) * vb1
        d2 = -lin[2] * vb2 + total  # body z: thrust minus drag
        fx = r[0][0] * d0 + r[0][1] * d1 + r[0][2] * d2
        fy = r[1][0] * d0 + r[1][1] * d1 + r[1][2] * d2
        fz = r[2][0] * d0 + r[2][1] * d1 + r[2][2] * d2
        t = self._t
        if self.pushes or self.fan is not None or self.gusts is not None:
            ext = np.zeros(3)
            for pu in self.pushes:
                if pu.active(t):
                    ext += pu.force
            self.pushes = [pu for pu in self.pushes if t < pu.start + pu.duration]
            if self.fan is not None:
                ext += self.fan.force(self.p, dt)
            if self.gusts is not None:
                ext += self.gusts.step(dt)
            self.external = ext
            fx, fy, fz = fx + ext[0], fy + ext[1], fz + ext[2]
        tx = r[0][0] * tau_x + r[0][1] * tau_y + r[0][2] * tau_z
        ty = r[1][0] * tau_x + r[1][1] * tau_y + r[1][2] * tau_z
        tz = r[2][0] * tau_x + r[2][1] * tau_y + r[2][2] * tau_z
        pb.applyExternalForce(self.body, -1, (fx, fy, fz), self._pos, pb.WORLD_FRAME, physicsClientId=c)
        pb.applyExternalTorque(self.body, -1, (tx, ty, tz), pb.WORLD_FRAME, physicsClientId=c)
        pb.stepSimulation(physicsClientId=c)
        self.step_count = k + 1
        self._t = self.step_count * dt
        self._read_state()
        if not self.land.landed:
            self.flight_time += dt
        self._sense()
        if k % self._contact_every == 0:
            self._check_contacts()

    def _sense(self) -> None:
        t = self._t
        s = self.spec.sensors
        if t + 1e-9 >= self._next_imu:
            self._next_imu += 1.0 / s.imu_hz
            # Like a real IMU's anti-aliasing, a sample is the mean acceleration since the last
            # one (its delta-velocity), not one physics step's: contact impulses average out.
            v_now = np.array(self._v)
            span = t - self._imu_v_t
            a_mean = (v_now - self._imu_v) / span if span > 0 else self._acc
            self._imu_v, self._imu_v_t = v_now, t
            self._a_imu = a_mean
            acc_b, gyro = self.sensors.imu(a_mean, self.omega_b, self.R)
            if self.vibration.amplitude > 0 and span > 0:
                acc_b = acc_b + self.vibration.window_mean(self.rotor_thrust, span)
            rpy = self.sensors.attitude(self.rpy)
            r_est = euler_to_matrix(*rpy)
            acc_w = r_est @ acc_b - np.array([0.0, 0.0, GRAVITY])
            la = self.latched
            la.acc_world, la.acc_body, la.gyro, la.rpy, la.t_imu = acc_w, acc_b, gyro, rpy, t
            self._imu_log.append((t, acc_b, gyro))
            self.ekf.predict(t, acc_w)
        if t + 1e-9 >= self._next_pos:
            self._next_pos += 1.0 / s.position_hz
            fix = self.sensors.position(self.p, t)
            if fix is not None:
                self._pos_queue.append((t + self.sensors.position_latency, t, fix))
        while self._pos_queue and self._pos_queue[0][0] <= t + 1e-9:
            _, captured, fix = self._pos_queue.pop(0)
            self.ekf.update(captured, fix)

    def _check_contacts(self) -> None:
        c = self.client
        self.contact = ""
        if pb.getContactPoints(self.body, self.ground, physicsClientId=c):
            self.contact = "ground"
            if self.v[2] < -0.5 and self.crash is None:
                self.crash = Crash(self._t, f"ground contact at {-self.v[2]:.2f} m/s (limit 0.5 m/s)")
        for body, label in self.obstacles.items():
            if pb.getContactPoints(self.body, body, physicsClientId=c):
                self.contact = label
                if self.crash is None:
                    self.crash = Crash(self._t, f"{self.contact} contact")
        tilt = math.degrees(math.acos(max(-1.0, min(1.0, self._R[2][2]))))
        if tilt > 60.0 and self.crash is None:
            self.crash = Crash(self._t, f"tilt {tilt:.0f} deg past 60 deg")
        bx, by, bz = self.workspace.bounds
        if (abs(self.p[0]) > bx or abs(self.p[1]) > by or self.p[2] > bz) and self.crash is None:
            self.crash = Crash(self._t, f"left the workspace at ({self.p[0]:.2f}, {self.p[1]:.2f}, {self.p[2]:.2f}) m")
