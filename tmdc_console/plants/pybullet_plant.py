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

from dataclasses import dataclass

import numpy as np

from ..core.gains import GRAVITY
from ..core.types import Command, Estimate
from ..estimation import LandDetector, PositionEkf, SensorSuite
from ..estimation.vibration import RotorVibration
from ..vehicle import VehicleSpec
from .base import Crash, Plant, TruthState
from .disturbances import Fan, GaussMarkov, Push
from .dynamics import FlightController, VehicleDynamics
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


class PyBulletPlant(Plant):
    """One simulated vehicle in its own PyBullet DIRECT server, or in a ``world`` it shares with
    other vehicles it never touches (a sweep's batch; see :class:`PyBulletWorld`). The per-step
    state and stepping live in :attr:`dyn` (:class:`~.dynamics.VehicleDynamics`)."""

    kind = "pybullet"

    def __init__(
        self, spec: VehicleSpec, workspace: Workspace | None = None, seed: int = 0, world: PyBulletWorld | None = None
    ) -> None:
        self.spec = spec
        self.workspace = workspace or Workspace()
        self.seed = seed
        self.dt = 1.0 / spec.physics_hz
        self.fc_every = int(round(spec.physics_hz / spec.flight_controller.rate_hz))
        #: the flight controller's rate integrator runs above this thrust command (%)
        self.fc_integrate_above = FC_INTEGRATE_ABOVE
        # contacts and crash limits every 5 ms: fine enough to catch a touch, cheap enough
        self.contact_every = max(1, int(round(spec.physics_hz * 0.005)))
        self.fc = FlightController(spec)
        self._owns_world = world is None
        self.world = world if world is not None else PyBulletWorld(spec, self.workspace)
        if self.world.dt != self.dt:
            raise ValueError(f"a shared world steps at {self.world.dt} s, this vehicle at {self.dt} s")
        self.client = self.world.client
        self.ground, self.ground_z, self.obstacles = self.world.ground, self.world.ground_z, self.world.obstacles
        self.slot = self.world.take_slot()
        self._build_body()
        self.reset(seed)

    # ---- construction ---------------------------------------------------------------------
    def _build_body(self) -> None:
        c, spec = self.client, self.spec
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
        self._cog = cog
        #: the collision boxes as (centre about the CoG, half extents), m, body frame
        self.collision_boxes = [(tuple(np.array(s[2]) - cog), tuple(s[1])) for s in shapes]
        self.world.filter(self.body, self.slot)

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
        sensors = SensorSuite(self.spec.sensors, sensor_rng)
        ekf = PositionEkf(self.spec.sensors.accel_noise, self.spec.sensors.position_noise, self.spec.sensors.attitude_noise)
        vibration = RotorVibration.for_vehicle(self.spec, vib_rng)
        land = LandDetector()
        land.landed = start is None or start[2] < land.low
        #: the per-step state and stepping (compiled); everything below reads it
        self.dyn = VehicleDynamics(self, self.fc, sensors, ekf, vibration, land, Crash)
        self.dyn.on_diverged = self._drop_disturbances
        self.gusts: GaussMarkov | None = None
        self._gust_rng = gust_rng
        self._fan_rng = fan_rng
        self.fan: Fan | None = None
        self.pushes: list[Push] = []
        self.external = np.zeros(3)
        ekf.reset(self.p)
        if start is not None and start[2] > 0:
            # rotors already spinning at the torque-free hover split, so it does not drop at once
            self.dyn.motor = self.fc.mix(self.spec.mass * GRAVITY, [0.0, 0.0, 0.0])

    @property
    def workspace(self) -> Workspace:
        """Where the vehicle flies; setting it moves the crash bounds (the walls and ceiling
        are the world's, built once)."""
        return self._workspace

    @workspace.setter
    def workspace(self, ws: Workspace) -> None:
        self._workspace = ws
        if "dyn" in self.__dict__:
            self.dyn.set_bounds(ws.bounds)

    # ---- the per-step state, held by the dynamics ------------------------------------------
    sensors = property(lambda self: self.dyn.sensors)
    ekf = property(lambda self: self.dyn.ekf)
    vibration = property(lambda self: self.dyn.vibration)
    land = property(lambda self: self.dyn.land)
    step_count = property(lambda self: self.dyn.step_count)
    flight_time = property(lambda self: self.dyn.flight_time)
    motor = property(lambda self: self.dyn.motor, doc="Per-rotor thrust after the motor lag (N).")
    motor_cmd = property(lambda self: self.dyn.motor_cmd, doc="Per-rotor thrust commands (N).")
    rotor_thrust = property(lambda self: self.dyn.rotor_thrust, doc="Per-rotor thrust delivered (N).")

    @property
    def crash(self) -> Crash | None:
        return self.dyn.crash

    @crash.setter
    def crash(self, value: Crash | None) -> None:
        self.dyn.crash = value

    @property
    def contact(self) -> str:
        """What the vehicle touched at the last contact check ("" = nothing)."""
        return self.dyn.contact

    @property
    def battery_factor(self) -> float:
        return self.dyn.battery_factor

    @property
    def battery_sag(self) -> float:
        return self.dyn.battery_sag

    @property
    def open_loop_motors(self) -> list[float] | None:
        """Per-rotor thrust commands (N) that bypass the flight controller (open-loop tests, the
        HIL world's own autopilot), or None."""
        return self.dyn.open_loop_cmd if self.dyn.open_loop else None

    @open_loop_motors.setter
    def open_loop_motors(self, values: list[float] | None) -> None:
        if values is None:
            self.dyn.open_loop = False
        else:
            self.dyn.open_loop_cmd = values
            self.dyn.open_loop = True

    @property
    def sense_enabled(self) -> bool:
        """IMU, SLAM and EKF on (a benchmark switches them off to weigh them)."""
        return self.dyn.sense_enabled

    @sense_enabled.setter
    def sense_enabled(self, on: bool) -> None:
        self.dyn.sense_enabled = bool(on)

    # ---- Plant interface ------------------------------------------------------------------
    @property
    def time(self) -> float:
        return self.dyn.t

    def advance(self, t: float) -> None:
        """Step physics until ``t`` (s); stops early if the vehicle crashes."""
        self.dyn.advance(self.steps_until(t))

    def advance_steps(self, n: int) -> None:
        """``n`` physics steps (fewer if the vehicle crashes)."""
        self.dyn.advance(n)

    def steps_until(self, t: float) -> int:
        """Physics steps from now to ``t`` (s)."""
        return int(round((t - self.dyn.t) / self.dt))

    def command(self, cmd: Command) -> None:
        self.dyn.land.command(cmd.thrust, cmd.diag.v_sp[2])
        self.fc.set_command(cmd.thrust, cmd.roll, cmd.pitch, cmd.yaw_rate)

    def estimate(self) -> Estimate:
        d = self.dyn
        x = d.ekf.state()
        _, acc_w, _, gyro, rpy = d.latched
        on_ground = d.land.update(d.t, x[2], x[5])
        return Estimate(
            t=d.t,
            p=x[0:3],
            v=x[3:6],
            a=(acc_w[0] - x[6], acc_w[1] - x[7], acc_w[2] - x[8]),
            roll=rpy[0],
            pitch=rpy[1],
            yaw=rpy[2],
            omega=gyro,
            on_ground=on_ground,
        )

    @property
    def latched(self) -> tuple:
        """(t_imu, acc_world, acc_body, gyro, rpy): what the companion computer last received."""
        return self.dyn.latched

    def drain_imu(self) -> list[tuple[float, tuple, tuple]]:
        """IMU samples (t s, specific force m/s^2 body FLU, gyro rad/s) since the last drain."""
        d = self.dyn
        out, d.imu_log = d.imu_log, []
        return out

    def truth_pose(self) -> tuple[tuple[float, ...], tuple[float, ...], tuple[float, float, float]]:
        """(p m, v m/s, roll/pitch/yaw rad) of :meth:`truth`, as plain tuples: what a run's trace
        keeps of every call when nothing records the whole truth (no arrays built)."""
        d = self.dyn
        x = d.truth_values()
        return x[0:3], x[3:6], d.rpy()

    def truth(self, arrays: bool = True) -> TruthState:
        """The ground truth now. arrays False: its vectors as tuples of floats (the same
        numbers; what a simulated run's recorder and trace take, without building arrays)."""
        d = self.dyn
        if arrays:
            x = np.array(d.truth_values())  # one array; the fields are read-only views of it
            x.flags.writeable = False
        else:
            x = d.truth_values()
        return TruthState(
            t=d.t,
            p=x[0:3],
            v=x[3:6],
            a=x[6:9],
            quat=x[9:13],
            omega=x[13:16],
            rpy=d.rpy(),
            rotor_thrust=x[16:20],
            mass=self.total_mass,
            contact=d.contact,
        )

    def close(self) -> None:
        """Leave the world (and shut it down if this vehicle made it)."""
        if self.client is None:
            return
        if self._owns_world:
            self.world.close()
        elif pb.isConnected(self.client):
            for p in self.payloads.values():
                if p.constraint is not None:
                    pb.removeConstraint(p.constraint, physicsClientId=self.client)
            for b in [self.body, *self._dropped, *(p.body for p in self.payloads.values())]:
                pb.removeBody(b, physicsClientId=self.client)
            self.world.release_slot(self.slot)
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
        self.world.filter(body, self.slot)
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
        self.pushes.append(Push(np.asarray(force, dtype=float), self.time, duration))
        self._disturbed()

    def set_fan(
        self,
        on: bool,
        strength: float = 10.0,
        turbulence: float = 2.0,
        center: tuple[float, float] = (0.0, 0.0),
        radius: float = 0.6,
    ) -> None:
        if not on:
            if self.fan:
                self.fan.on = False
            return
        self.fan = Fan(center, radius, strength, turbulence, self._fan_rng, height=self.workspace.ceiling + self.ground_z)
        self._disturbed()

    def set_gusts(self, rms: float, tau: float = 0.5) -> None:
        """Wind gusts: ``rms`` N per horizontal axis (half of it vertically); 0 stops them."""
        self.gusts = GaussMarkov(np.array([rms, rms, 0.5 * rms]), tau, self._gust_rng) if rms > 0 else None
        if self.gusts is not None:
            self._disturbed()

    def set_battery(self, level: str | float) -> None:
        """ "full", "half" (50 % charge), "aged", or a thrust factor (0-1] for the same command."""
        b = self.spec.battery
        d = self.dyn
        if level == "full":
            d.battery_factor, d.battery_sag = 1.0, b.sag_per_minute
        elif level == "half":
            d.battery_factor, d.battery_sag = b.half_charge_factor, b.sag_per_minute
        elif level == "aged":
            d.battery_factor, d.battery_sag = b.aged_factor, b.aged_sag_per_minute
        else:
            f = float(level)
            if not 0.0 < f <= 1.0:
                raise ValueError(f"battery factor must be in (0, 1], got {level!r}")
            d.battery_factor = f

    def set_sensor(self, latency: float | None = None, dropout: float | None = None, vibration: float | None = None) -> None:
        """Change the position latency (s), drop position fixes for ``dropout`` s from now, or set
        the rotors' vibration on the accelerometer (m/s^2 peak per rotor at hover thrust)."""
        if latency is not None:
            self.sensors.position_latency = latency
        if vibration is not None:
            self.vibration.amplitude = vibration
        if dropout is not None:
            self.sensors.dropout_until = self.time + dropout

    # ---- state as numpy, built on demand (the per-step path is in .dynamics) ---------------
    @property
    def R(self) -> np.ndarray:  # noqa: N802 - the rotation matrix is R everywhere in the docs
        """Body-to-world rotation (3x3)."""
        return np.array(self.dyn.rot).reshape(3, 3)

    @property
    def q(self) -> tuple[float, float, float, float]:
        """Attitude quaternion as PyBullet gives it (x, y, z, w)."""
        return self.dyn.quat_xyzw

    @property
    def com(self) -> np.ndarray:
        return np.array(self.dyn.com)

    @property
    def p(self) -> np.ndarray:
        """Body-origin position (m, world)."""
        return np.array(self.dyn.origin())

    @property
    def v(self) -> np.ndarray:
        return np.array(self.dyn.vel)

    @property
    def omega_b(self) -> np.ndarray:
        return np.array(self.dyn.omega_body())

    @property
    def _acc(self) -> np.ndarray:
        """Linear acceleration of the CoG (m/s^2, world) over the last physics step."""
        return np.array(self.dyn.accel())

    @property
    def rpy(self) -> tuple[float, float, float]:
        return self.dyn.rpy()

    def _external(self, t: float) -> tuple[float, float, float] | None:
        """Pushes, fan and gusts at ``t`` (N, world), once per physics step while any is set."""
        if not (self.pushes or self.fan is not None or self.gusts is not None):
            return None
        ext = np.zeros(3)
        for pu in self.pushes:
            if pu.active(t):
                ext += pu.force
        self.pushes = [pu for pu in self.pushes if t < pu.start + pu.duration]
        if self.fan is not None:
            ext += self.fan.force(self.p, self.dt)
        if self.gusts is not None:
            ext += self.gusts.step(self.dt)
        self.external = ext
        return (float(ext[0]), float(ext[1]), float(ext[2]))

    def _drop_disturbances(self) -> None:
        self.pushes, self.fan, self.gusts = [], None, None

    def _disturbed(self) -> None:
        """A push, the fan or gusts were set: the dynamics asks for them every step."""
        self.dyn.external_fn = self._external


class PyBulletWorld:
    """A PyBullet DIRECT server with the ground and the workspace's walls and ceiling, for one
    vehicle or -- in a sweep's batch -- several that never touch each other.

    Each vehicle takes a slot; its body and payloads are in a collision group of their own that
    meets only the static world (ground, ceiling, walls) and itself, so vehicles share the
    physics step and nothing else. Static bodies keep PyBullet's default filter.
    """

    MAX_SLOTS = 16

    def __init__(self, spec: VehicleSpec, workspace: Workspace) -> None:
        self.spec, self.workspace = spec, workspace
        self.dt = 1.0 / spec.physics_hz
        self.client = connect_direct()
        self._slots: set[int] = set()  # taken; a vehicle that leaves frees its slot for the next
        c = self.client
        pb.resetSimulation(physicsClientId=c)
        pb.setGravity(0, 0, -GRAVITY, physicsClientId=c)
        pb.setTimeStep(self.dt, physicsClientId=c)
        pb.setPhysicsEngineParameter(numSolverIterations=20, deterministicOverlappingPairs=1, physicsClientId=c)
        self.ground_z = -spec.airframe.gear_height
        plane = pb.createCollisionShape(pb.GEOM_PLANE, physicsClientId=c)
        self.ground = pb.createMultiBody(0, plane, basePosition=[0, 0, self.ground_z], physicsClientId=c)
        pb.changeDynamics(self.ground, -1, lateralFriction=0.8, restitution=0.0, physicsClientId=c)
        self.obstacles: dict[int, str] = {}  # static body -> what touching it is called
        ws = workspace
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

    def take_slot(self) -> int:
        """The lowest free slot (each slot is a collision group)."""
        free = next((s for s in range(self.MAX_SLOTS) if s not in self._slots), None)
        if free is None:
            raise ValueError(f"a world holds at most {self.MAX_SLOTS} vehicles at once")
        self._slots.add(free)
        return free

    def release_slot(self, slot: int) -> None:
        """A vehicle (and its payloads) left the world: its collision group is free again."""
        self._slots.discard(slot)

    def filter(self, body: int, slot: int) -> None:
        """Put ``body`` (a vehicle or its payload) in the collision group of vehicle ``slot``:
        it meets the static world (PyBullet's static filter group, bit 1) and its own group."""
        group = 1 << (slot + 2)
        pb.setCollisionFilterGroupMask(body, -1, group, group | 2, physicsClientId=self.client)

    def step(self) -> None:
        pb.stepSimulation(self.client)

    def close(self) -> None:
        if self.client is not None and pb.isConnected(self.client):
            pb.disconnect(self.client)
        self.client = None
