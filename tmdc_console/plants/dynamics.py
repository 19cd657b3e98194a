"""The simulated vehicle's per-physics-step path: flight controller, motors, aerodynamics, the
PyBullet calls, and the sensors' time line (IMU, SLAM, EKF feed, contacts).

This is the only place these laws live. It is written in Cython's pure Python mode (see
:mod:`tmdc_console.compiled`): as Python it runs everywhere; built by ``pip install`` the same
source runs as C, about 5x faster, with the same float operations in the same order, so the
two give the same flights to the last bit (``tests/sim/test_compiled.py``).

It is one module on purpose (about 900 lines): the flight controller, the rotation helpers and
the dynamics call each other as C functions and C classes (``cython.cfunc``/``cclass``), which
only works inside one module unless every signature is declared again in a ``.pxd`` file.

Frames: world ENU/FLU, body FLU; PyBullet's base frame is the vehicle's CoG. Units SI, thrust
in N per rotor, the flight controller's thrust set point in % of the maximum total thrust.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import cython
from cython.cimports.libc import math as cm

from ..core.gains import GRAVITY as _GRAVITY

GRAVITY = cython.declare(cython.double, _GRAVITY)  # m/s^2
_PI = cython.declare(cython.double, 3.141592653589793)


@cython.cfunc
@cython.inline
def _clip(x: cython.double, lo: cython.double, hi: cython.double) -> cython.double:
    """min(max(x, lo), hi), as Python's min/max pick (NaN passes through)."""
    if lo > x:
        x = lo
    if hi < x:
        x = hi
    return x


# ---- the emulated flight controller ----------------------------------------------------------
@cython.cclass
class FlightController:
    """Attitude P + rate PID + quad-X mixer at ``spec.flight_controller.rate_hz``.

    It takes what a real attitude-setpoint interface takes -- thrust (% of max), roll* and
    pitch* (rad, ZYX at the current heading), yaw rate* (rad/s) -- and produces per-rotor
    thrust commands (N). Like a PX4 or DJI autopilot it knows the nominal inertia of the
    vehicle it was tuned on (frame + gripper) and mixes about that vehicle's CoG -- tuning with
    the arm on trims out the arm's torque -- but it is never told about payloads or the CoG
    shift they cause: its rate integrator absorbs that torque, as on the real aircraft.
    """

    dt = cython.declare(cython.double, visibility="public")  # s; the HIL vehicle sets its own
    armed = cython.declare(cython.bint, visibility="public")
    i_max = cython.declare(cython.double, visibility="public")
    f_max = cython.declare(cython.double, visibility="public")
    total_max = cython.declare(cython.double, visibility="public")
    _j: cython.double[3]
    _att_p: cython.double[2]
    _kp: cython.double[3]
    _ki: cython.double[3]
    _kd: cython.double[3]
    _max_rate: cython.double[3]
    _alloc: cython.double[16]  # row-major 4x4: rotor i <- (T, tau_x, tau_y, tau_z)
    _integral: cython.double[3]
    _prev_rate: cython.double[3]
    _rate_sp: cython.double[3]
    _sp: cython.double[4]  # thrust %, roll, pitch, yaw rate
    _out: cython.double[4]  # the last per-rotor command (N)

    def __init__(self, spec: object) -> None:
        import numpy as np  # noqa: PLC0415 - numpy loads only when this runs

        fc = spec.flight_controller
        self.dt = 1.0 / fc.rate_hz
        self._j = [float(x) for x in spec.inertia]
        self._att_p = [float(fc.attitude_p[0]), float(fc.attitude_p[1])]
        self._kp = [float(x) for x in fc.rate_p]
        self._ki = [float(x) for x in fc.rate_i]
        self._kd = [float(x) for x in fc.rate_d]
        self.i_max = fc.rate_i_max
        self._max_rate = [float(x) for x in fc.max_rate]
        self.f_max = spec.rotors.max_thrust
        self.total_max = spec.max_total_thrust
        pos = spec.rotor_positions - spec.cog
        spin = spec.rotor_spin
        k = spec.rotors.torque_coefficient
        # [T, tau_x, tau_y, tau_z] = A f ;  tau = r x (0, 0, f) = (y f, -x f, 0), yaw reaction -spin k f
        a = np.vstack([np.ones(4), pos[:, 1], -pos[:, 0], -spin * k])
        self._alloc = [float(x) for x in np.linalg.inv(a).ravel()]
        self._out = [0.0, 0.0, 0.0, 0.0]
        self.reset()

    def reset(self) -> None:
        """Zero integrators and set point; armed."""
        self._integral = [0.0, 0.0, 0.0]
        self._prev_rate = [0.0, 0.0, 0.0]
        self._sp = [0.0, 0.0, 0.0, 0.0]
        self._rate_sp = [0.0, 0.0, 0.0]
        self.armed = True

    @property
    def setpoint(self) -> tuple[float, float, float, float]:
        """(thrust %, roll rad, pitch rad, yaw rate rad/s) latched by :meth:`set_command`."""
        return (self._sp[0], self._sp[1], self._sp[2], self._sp[3])

    @property
    def rate_sp(self) -> list[float]:
        """Body-rate set points (rad/s, FLU) of the last tick, after the rate limits."""
        return [self._rate_sp[0], self._rate_sp[1], self._rate_sp[2]]

    @property
    def integral(self) -> list[float]:
        """Rate integrators (rad/s^2 before the inertia), FLU."""
        return [self._integral[0], self._integral[1], self._integral[2]]

    @property
    def allocation(self) -> list[list[float]]:
        """Mixer matrix: per-rotor thrust from (T, tau_x, tau_y, tau_z)."""
        return [[self._alloc[4 * i + c] for c in range(4)] for i in range(4)]

    def set_command(self, thrust_pct: float, roll: float, pitch: float, yaw_rate: float) -> None:
        """Latch a new attitude set point (as a MAVLink SET_ATTITUDE_TARGET would)."""
        if not (cm.isfinite(thrust_pct) and cm.isfinite(roll) and cm.isfinite(pitch) and cm.isfinite(yaw_rate)):
            return  # a real autopilot rejects non-finite set points; keep the last good one
        self._sp = [_clip(thrust_pct, 0.0, 100.0), roll, pitch, yaw_rate]

    def step(self, roll: float, pitch: float, omega: Sequence[float], integrate: bool = True) -> list[float]:
        """One control tick from the measured attitude (rad) and body rates (rad/s, FLU).

        Returns per-rotor thrust commands (N) in the vehicle's rotor order.
        integrate=False freezes the rate integrator (on the ground, as PX4 does before take-off).
        """
        self._tick(roll, pitch, omega[0], omega[1], omega[2], integrate)
        return [self._out[0], self._out[1], self._out[2], self._out[3]]

    @cython.cfunc
    def _tick(
        self,
        roll: cython.double,
        pitch: cython.double,
        w0: cython.double,
        w1: cython.double,
        w2: cython.double,
        integrate: cython.bint,
    ) -> cython.void:
        i: cython.int
        torque: cython.double[3] = [0.0, 0.0, 0.0]
        rate_sp: cython.double[3] = [0.0, 0.0, 0.0]
        omega: cython.double[3] = [w0, w1, w2]
        if not self.armed:
            self._out = [0.0, 0.0, 0.0, 0.0]
            return
        thrust_pct: cython.double = self._sp[0]
        yaw_rate_sp: cython.double = self._sp[3]
        # Attitude P on Euler errors, mapped to body rates (ZYX kinematics, yaw commanded as rate).
        e_r: cython.double = self._sp[1] - roll
        e_p: cython.double = self._sp[2] - pitch
        sr: cython.double = cm.sin(roll)
        cr: cython.double = cm.cos(roll)
        sp: cython.double = cm.sin(pitch)
        cp: cython.double = cm.cos(pitch)
        d_roll: cython.double = self._att_p[0] * e_r
        d_pitch: cython.double = self._att_p[1] * e_p
        rate_sp[0] = d_roll - sp * yaw_rate_sp
        rate_sp[1] = cr * d_pitch + sr * cp * yaw_rate_sp
        rate_sp[2] = -sr * d_pitch + cr * cp * yaw_rate_sp
        dt: cython.double = self.dt
        for i in range(3):
            m: cython.double = self._max_rate[i]
            r_sp: cython.double = _clip(rate_sp[i], -m, m)
            e: cython.double = r_sp - omega[i]
            if integrate:
                self._integral[i] = _clip(self._integral[i] + self._ki[i] * e * dt, -self.i_max, self.i_max)
            d: cython.double = -(omega[i] - self._prev_rate[i]) / dt
            self._prev_rate[i] = omega[i]
            torque[i] = self._j[i] * (self._kp[i] * e + self._integral[i] + self._kd[i] * d)
            self._rate_sp[i] = r_sp
        total: cython.double = thrust_pct * 0.01 * self.total_max
        self._mix(total, torque[0], torque[1], torque[2])

    def mix(self, total: float, torque: Sequence[float]) -> list[float]:
        """Per-rotor thrust (N) for a total thrust (N) and body torques (N m) about the nominal
        CoG, with roll/pitch priority: yaw gives way first, then collective thrust."""
        self._mix(total, torque[0], torque[1], torque[2])
        return [self._out[0], self._out[1], self._out[2], self._out[3]]

    @cython.cfunc
    def _mix(self, total: cython.double, t0: cython.double, t1: cython.double, t2: cython.double) -> cython.void:
        i: cython.int
        base: cython.double[4] = [0.0, 0.0, 0.0, 0.0]
        yaw: cython.double[4] = [0.0, 0.0, 0.0, 0.0]
        f_max: cython.double = self.f_max
        for i in range(4):
            base[i] = self._alloc[4 * i] * total + self._alloc[4 * i + 1] * t0 + self._alloc[4 * i + 2] * t1
            yaw[i] = self._alloc[4 * i + 3] * t2
        lo: cython.double = base[0]
        hi: cython.double = base[0]
        for i in range(1, 4):
            if base[i] < lo:
                lo = base[i]
            if base[i] > hi:
                hi = base[i]
        if hi - lo > f_max:  # even roll/pitch alone do not fit: shrink them about the mean
            mean: cython.double = 0.0
            for i in range(4):
                mean += base[i]
            mean = mean / 4.0
            k: cython.double = f_max / (hi - lo)
            for i in range(4):
                base[i] = mean + (base[i] - mean) * k
            lo = base[0]
            hi = base[0]
            for i in range(1, 4):
                if base[i] < lo:
                    lo = base[i]
                if base[i] > hi:
                    hi = base[i]
        # shift the collective so roll/pitch fit (thrust gives way to attitude)
        if lo < 0.0:
            for i in range(4):
                base[i] = base[i] - lo
        elif hi > f_max:
            for i in range(4):
                base[i] = base[i] - (hi - f_max)
        # as much yaw as fits
        ky: cython.double = 1.0
        for i in range(4):
            b: cython.double = base[i]
            y: cython.double = yaw[i]
            if y > 0 and b + y > f_max:
                if (f_max - b) / y < ky:
                    ky = (f_max - b) / y
            elif y < 0 and b + y < 0.0:
                if -b / y < ky:
                    ky = -b / y
        if 0.0 > ky:
            ky = 0.0
        for i in range(4):
            self._out[i] = _clip(base[i] + ky * yaw[i], 0.0, f_max)


# ---- one vehicle in a PyBullet world ----------------------------------------------------------
@cython.cfunc
@cython.inline
def _rot_from_quat(q: cython.double[4], r: cython.double[9]) -> cython.void:
    """Body-to-world rotation (row-major) of PyBullet's (x, y, z, w) quaternion."""
    x: cython.double = q[0]
    y: cython.double = q[1]
    z: cython.double = q[2]
    qw: cython.double = q[3]
    r[0] = 1 - 2 * (y * y + z * z)
    r[1] = 2 * (x * y - qw * z)
    r[2] = 2 * (x * z + qw * y)
    r[3] = 2 * (x * y + qw * z)
    r[4] = 1 - 2 * (x * x + z * z)
    r[5] = 2 * (y * z - qw * x)
    r[6] = 2 * (x * z - qw * y)
    r[7] = 2 * (y * z + qw * x)
    r[8] = 1 - 2 * (x * x + y * y)


def euler_zyx_matrix(roll: float, pitch: float, yaw: float) -> tuple:
    """R = Rz(yaw) Ry(pitch) Rx(roll), row-major: core.frames.euler_to_matrix as 9 floats."""
    cr: cython.double = cm.cos(roll)
    sr: cython.double = cm.sin(roll)
    cp: cython.double = cm.cos(pitch)
    sp: cython.double = cm.sin(pitch)
    cy: cython.double = cm.cos(yaw)
    sy: cython.double = cm.sin(yaw)
    return (
        cy * cp,
        cy * sp * sr - sy * cr,
        cy * sp * cr + sy * sr,
        sy * cp,
        sy * sp * sr + cy * cr,
        sy * sp * cr - cy * sr,
        -sp,
        cp * sr,
        cp * cr,
    )


def _pack6(rows: list) -> list:
    """Up to four rows of six floats, one after the other, padded to 24."""
    flat = [float(x) for row in rows[:4] for x in row]
    return flat + [0.0] * (24 - len(flat))


@cython.cclass
class VehicleDynamics:
    """The per-step state of one vehicle body in a PyBullet world, and its stepping.

    A :class:`~tmdc_console.plants.pybullet_plant.PyBulletPlant` owns one (a fresh one per
    reset) and keeps everything that is not per-step (world building, payloads, events). The
    sensors' noise and biases come from ``sensors`` (a :class:`~tmdc_console.estimation.SensorSuite`),
    the estimate from ``ekf``; ``land`` (the land detector) decides when flight time runs.

    Stepping is split in :meth:`pre_step` (flight controller, motors, forces applied),
    PyBullet's ``stepSimulation``, and :meth:`post_step` (state read, sensors, contacts), so
    several vehicles can share one world and one ``stepSimulation`` per step (a sweep's
    batch); :meth:`advance` does all three for a vehicle alone in its world.
    """

    fc = cython.declare(FlightController, visibility="public")
    sensors = cython.declare(object, visibility="public")
    ekf = cython.declare(object, visibility="public")
    vibration = cython.declare(object, visibility="public")
    land = cython.declare(object, visibility="public")
    #: called every step while set: (t s) -> external force (N, world) as 3 floats, or None to stop
    external_fn = cython.declare(object, visibility="public")
    crash = cython.declare(object, visibility="public")  # a Crash, or None
    #: called once if the physics diverges (the plant drops its pushes, fan and gusts)
    on_diverged = cython.declare(object, visibility="public")
    contact = cython.declare(str, visibility="public")
    step_count = cython.declare(cython.long, visibility="public")
    t = cython.declare(cython.double, visibility="public")
    flight_time = cython.declare(cython.double, visibility="public")
    battery_factor = cython.declare(cython.double, visibility="public")
    battery_sag = cython.declare(cython.double, visibility="public")
    open_loop = cython.declare(cython.bint, visibility="public")
    sense_enabled = cython.declare(cython.bint, visibility="public")
    imu_log = cython.declare(list, visibility="public")
    # what the companion computer last received from the IMU (held between samples)
    t_imu = cython.declare(cython.double, visibility="public")
    _pb: object
    # PyBullet's functions, looked up once (each step calls them several times per vehicle)
    _apply_force: object
    _apply_torque: object
    _get_pose: object
    _get_velocity: object
    _get_contacts: object
    _crash_cls: object
    _client: cython.int
    _body: cython.int
    _ground: cython.int
    _obstacles: dict
    _world_frame: cython.int
    _dt: cython.double
    _fc_every: cython.long
    _contact_every: cython.long
    _integrate_above: cython.double
    _motor_alpha: cython.double
    _kq: cython.double
    _ge_r16: cython.double
    _ge_hmin: cython.double
    _ground_z: cython.double
    _drag_lin: cython.double[3]
    _drag_rotor: cython.double
    _bounds: cython.double[3]
    # the collision boxes (m, body frame about the CoG): centre x, y, z, then half extents
    _n_boxes: cython.int  # -1: more than 4, and the contact check always asks PyBullet
    _boxes: cython.double[24]
    _n_static: cython.int  # obstacles with a box in _static (-1: more than 4, as above)
    _static: cython.double[24]  # their AABBs (m, world): x, y, z low, then x, y, z high, each
    _rotor_r: cython.double[12]
    _spin: cython.double[4]
    _cog: cython.double[3]
    _imu_period: cython.double
    _pos_period: cython.double
    _batt: cython.double
    _motor: cython.double[4]
    _motor_cmd: cython.double[4]
    _thrust: cython.double[4]
    _open_cmd: cython.double[4]
    _pos_obj: object  # the position tuple PyBullet returned (the force's point of application)
    _pos: cython.double[3]
    _q: cython.double[4]
    _v: cython.double[3]
    _w: cython.double[3]
    _prev_v: cython.double[3]
    _r: cython.double[9]
    _ext: cython.double[3]
    _next_imu: cython.double
    _next_pos: cython.double
    _imu_v: cython.double[3]
    _imu_v_t: cython.double
    _a_imu: cython.double[3]
    _acc_world: cython.double[3]
    _acc_body: cython.double[3]
    _gyro: cython.double[3]
    _rpy_meas: cython.double[3]
    _pos_queue: list

    def __init__(
        self,
        plant: object,
        fc: FlightController,
        sensors: object,
        ekf: object,
        vibration: object,
        land: object,
        crash_cls: object,
    ) -> None:
        from .quiet_pybullet import pb  # noqa: PLC0415 - pulls in PyBullet: only when this runs

        spec = plant.spec
        self._pb = pb
        self._apply_force, self._apply_torque = pb.applyExternalForce, pb.applyExternalTorque
        self._get_pose, self._get_velocity = pb.getBasePositionAndOrientation, pb.getBaseVelocity
        self._get_contacts = pb.getContactPoints
        self._crash_cls = crash_cls
        self._client = plant.client
        self._body = plant.body
        self._ground = plant.ground
        self._obstacles = dict(plant.obstacles)
        self._world_frame = pb.WORLD_FRAME
        self.fc, self.sensors, self.ekf, self.vibration, self.land = fc, sensors, ekf, vibration, land
        self.external_fn = None
        self.on_diverged = None
        self.crash = None
        self.contact = ""
        self._dt = plant.dt
        self._fc_every = plant.fc_every
        self._contact_every = plant.contact_every
        self._integrate_above = plant.fc_integrate_above
        self._motor_alpha = self._dt / (spec.rotors.motor_tau + self._dt)
        self._kq = spec.rotors.torque_coefficient
        self._ge_r16 = spec.rotors.radius**2 / 16.0
        self._ge_hmin = 0.5 * spec.rotors.radius
        self._ground_z = plant.ground_z
        self._drag_lin = [float(x) for x in spec.drag.linear]
        self._drag_rotor = spec.drag.rotor
        self._bounds = [float(x) for x in plant.workspace.bounds]
        shapes = plant.collision_boxes
        self._n_boxes = len(shapes) if len(shapes) <= 4 else -1
        self._boxes = _pack6([(*centre, *half) for centre, half in shapes])
        boxes = [pb.getAABB(b, -1, physicsClientId=self._client) for b in self._obstacles]
        self._n_static = len(boxes) if len(boxes) <= 4 else -1
        self._static = _pack6([(*lo, *hi) for lo, hi in boxes])
        self._cog = [float(x) for x in spec.cog]
        self._rotor_r = [float(r[i] - spec.cog[i]) for r in spec.rotor_positions for i in range(3)]  # lever arms about the CoG
        self._spin = [float(x) for x in spec.rotor_spin]
        self._imu_period = 1.0 / spec.sensors.imu_hz
        self._pos_period = 1.0 / spec.sensors.position_hz
        self.step_count = 0
        self.t = 0.0
        self.flight_time = 0.0
        self.battery_factor = 1.0
        self.battery_sag = spec.battery.sag_per_minute
        self._batt = 1.0
        self._motor = [0.0, 0.0, 0.0, 0.0]
        self._motor_cmd = [0.0, 0.0, 0.0, 0.0]
        self._thrust = [0.0, 0.0, 0.0, 0.0]
        self._open_cmd = [0.0, 0.0, 0.0, 0.0]
        self.open_loop = False
        self.sense_enabled = True
        self._ext = [0.0, 0.0, 0.0]
        self._next_imu = 0.0
        self._next_pos = 0.0
        self._imu_v = [0.0, 0.0, 0.0]
        self._imu_v_t = 0.0
        self._a_imu = [0.0, 0.0, 0.0]
        self._acc_world = [0.0, 0.0, 0.0]
        self._acc_body = [0.0, 0.0, GRAVITY]
        self._gyro = [0.0, 0.0, 0.0]
        self._rpy_meas = [0.0, 0.0, 0.0]
        self.t_imu = 0.0
        self.imu_log = []
        self._pos_queue = []  # (deliver at, captured at, fix)
        self._prev_v = [0.0, 0.0, 0.0]
        self._v = [0.0, 0.0, 0.0]
        self._w = [0.0, 0.0, 0.0]
        self._pos = [0.0, 0.0, 0.0]
        self._q = [0.0, 0.0, 0.0, 1.0]
        self._r = [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]
        self.read_state()
        self._prev_v = [self._v[0], self._v[1], self._v[2]]

    def set_bounds(self, bounds: Sequence[float]) -> None:
        """The workspace box (|x|, |y| half-extents and the top z, m) whose leaving is a crash."""
        self._bounds = [float(bounds[0]), float(bounds[1]), float(bounds[2])]

    # ---- state, as Python sees it ---------------------------------------------------------
    def read_state(self) -> None:
        """Read the body's pose and velocity from PyBullet (after a step, or after a reset)."""
        pos, q = self._get_pose(self._body, self._client)
        v, w = self._get_velocity(self._body, self._client)
        self._set_state(pos, q, v, w)

    @cython.cfunc
    def _set_state(self, pos: tuple, q: tuple, v: tuple, w: tuple) -> cython.void:
        self._prev_v = [self._v[0], self._v[1], self._v[2]]
        self._pos_obj = pos
        self._pos = [pos[0], pos[1], pos[2]]
        self._q = [q[0], q[1], q[2], q[3]]
        self._v = [v[0], v[1], v[2]]
        self._w = [w[0], w[1], w[2]]
        _rot_from_quat(self._q, self._r)

    @property
    def com(self) -> tuple[float, float, float]:
        """CoG position (m, world)."""
        return (self._pos[0], self._pos[1], self._pos[2])

    @property
    def quat_xyzw(self) -> tuple[float, float, float, float]:
        return (self._q[0], self._q[1], self._q[2], self._q[3])

    @property
    def rot(self) -> tuple:
        """Body-to-world rotation, 9 floats row-major."""
        r = self._r
        return (r[0], r[1], r[2], r[3], r[4], r[5], r[6], r[7], r[8])

    @property
    def vel(self) -> tuple[float, float, float]:
        """CoG velocity (m/s, world)."""
        return (self._v[0], self._v[1], self._v[2])

    @property
    def prev_vel(self) -> tuple[float, float, float]:
        return (self._prev_v[0], self._prev_v[1], self._prev_v[2])

    @property
    def angvel(self) -> tuple[float, float, float]:
        """Angular velocity (rad/s, world)."""
        return (self._w[0], self._w[1], self._w[2])

    def origin(self) -> tuple[float, float, float]:
        """Body-origin position (m, world): CoG - R cog."""
        o: cython.double[3] = [0.0, 0.0, 0.0]
        self._origin(o)
        return (o[0], o[1], o[2])

    @cython.cfunc
    def _origin(self, o: cython.double[3]) -> cython.void:
        i: cython.int
        r = self._r
        for i in range(3):
            o[i] = self._pos[i] - (r[3 * i] * self._cog[0] + r[3 * i + 1] * self._cog[1] + r[3 * i + 2] * self._cog[2])

    def omega_body(self) -> tuple[float, float, float]:
        """Body rates (rad/s, FLU): R^T w."""
        r = self._r
        w = self._w
        return (
            r[0] * w[0] + r[3] * w[1] + r[6] * w[2],
            r[1] * w[0] + r[4] * w[1] + r[7] * w[2],
            r[2] * w[0] + r[5] * w[1] + r[8] * w[2],
        )

    def accel(self) -> tuple[float, float, float]:
        """Linear acceleration of the CoG over the last physics step (m/s^2, world)."""
        dt = self._dt
        return ((self._v[0] - self._prev_v[0]) / dt, (self._v[1] - self._prev_v[1]) / dt, (self._v[2] - self._prev_v[2]) / dt)

    def rpy(self) -> tuple[float, float, float]:
        """True attitude, ZYX Euler (rad)."""
        r = self._r
        return (cm.atan2(r[7], r[8]), -cm.asin(_clip(r[6], -1.0, 1.0)), cm.atan2(r[3], r[0]))

    @property
    def motor(self) -> list[float]:
        """Per-rotor thrust after the motor lag (N), before battery and ground effect."""
        return [self._motor[0], self._motor[1], self._motor[2], self._motor[3]]

    @motor.setter
    def motor(self, values: Sequence[float]) -> None:
        self._motor = [float(values[0]), float(values[1]), float(values[2]), float(values[3])]

    @property
    def motor_cmd(self) -> list[float]:
        return [self._motor_cmd[0], self._motor_cmd[1], self._motor_cmd[2], self._motor_cmd[3]]

    @property
    def rotor_thrust(self) -> list[float]:
        """Per-rotor thrust delivered in the last step (N)."""
        return [self._thrust[0], self._thrust[1], self._thrust[2], self._thrust[3]]

    @property
    def open_loop_cmd(self) -> list[float]:
        return [self._open_cmd[0], self._open_cmd[1], self._open_cmd[2], self._open_cmd[3]]

    @open_loop_cmd.setter
    def open_loop_cmd(self, values: Sequence[float]) -> None:
        self._open_cmd = [float(values[0]), float(values[1]), float(values[2]), float(values[3])]

    @property
    def external(self) -> tuple[float, float, float]:
        """The last external force applied (N, world): pushes, fan, gusts."""
        return (self._ext[0], self._ext[1], self._ext[2])

    @property
    def latched(self) -> tuple:
        """What the companion computer last received: (t_imu, acc_world gravity removed with
        the FC's attitude (m/s^2), acc_body specific force (m/s^2, FLU), gyro (rad/s), rpy)."""
        return (
            self.t_imu,
            (self._acc_world[0], self._acc_world[1], self._acc_world[2]),
            (self._acc_body[0], self._acc_body[1], self._acc_body[2]),
            (self._gyro[0], self._gyro[1], self._gyro[2]),
            (self._rpy_meas[0], self._rpy_meas[1], self._rpy_meas[2]),
        )

    def truth_values(self) -> tuple:
        """Ground truth as 19 floats: body origin (m), velocity (m/s), acceleration over the
        last step (m/s^2), all world; quaternion (w, x, y, z); body rates (rad/s, FLU); thrust
        per rotor (N)."""
        o: cython.double[3] = [0.0, 0.0, 0.0]
        self._origin(o)
        r = self._r
        w = self._w
        v = self._v
        pv = self._prev_v
        dt: cython.double = self._dt
        th = self._thrust
        return (
            o[0], o[1], o[2], v[0], v[1], v[2],
            (v[0] - pv[0]) / dt, (v[1] - pv[1]) / dt, (v[2] - pv[2]) / dt,
            self._q[3], self._q[0], self._q[1], self._q[2],
            r[0] * w[0] + r[3] * w[1] + r[6] * w[2], r[1] * w[0] + r[4] * w[1] + r[7] * w[2], r[2] * w[0] + r[5] * w[1] + r[8] * w[2],
            th[0], th[1], th[2], th[3],
        )  # fmt: skip

    # ---- stepping -----------------------------------------------------------------------
    def advance(self, n: cython.long) -> None:
        """``n`` physics steps of this vehicle alone in its world; stops early on a crash."""
        _k: cython.long
        pb = self._pb
        for _k in range(n):
            if self.crash is not None:
                return
            self.pre_step()
            pb.stepSimulation(self._client)
            self.post_step()

    @cython.ccall
    def pre_step(self) -> cython.void:
        """Flight controller (every fc_every steps), motors, battery, ground effect, drag and
        external forces; applies the force and torque for the coming physics step."""
        i: cython.int
        k: cython.long = self.step_count
        r = self._r
        if k % self._fc_every == 0:
            # The rate integrator runs once the rotors carry weight: on the skids it has no error
            # to integrate, and at lift-off it must already hold the torque it will need.
            integrate: cython.bint = self.fc._sp[0] > self._integrate_above  # noqa: SLF001 - a cdef member of a class in this compiled module, read directly in C
            w = self._w
            ob0: cython.double = r[0] * w[0] + r[3] * w[1] + r[6] * w[2]
            ob1: cython.double = r[1] * w[0] + r[4] * w[1] + r[7] * w[2]
            ob2: cython.double = r[2] * w[0] + r[5] * w[1] + r[8] * w[2]
            roll: cython.double = cm.atan2(r[7], r[8])
            pitch: cython.double = -cm.asin(_clip(r[6], -1.0, 1.0))
            self.fc._tick(roll, pitch, ob0, ob1, ob2, integrate)  # noqa: SLF001 - a cdef member of a class in this compiled module, read directly in C
            for i in range(4):
                self._motor_cmd[i] = self._open_cmd[i] if self.open_loop else self.fc._out[i]  # noqa: SLF001 - a cdef member of a class in this compiled module, read directly in C
            # battery: the thrust factor changes slowly, so once per flight-controller tick
            sag: cython.double = 1.0 - self.battery_sag * self.flight_time / 60.0
            self._batt = self.battery_factor * (sag if sag > 0.3 else 0.3)
        # motors (first-order lag on thrust), then battery and ground effect per rotor; the
        # Cheeseman-Bennett factor 1 / (1 - (R / 4h)^2) is inlined (see ground_effect_factor)
        a: cython.double = self._motor_alpha
        batt: cython.double = self._batt
        r16: cython.double = self._ge_r16
        h_min: cython.double = self._ge_hmin
        total: cython.double = 0.0
        tau_x: cython.double = 0.0
        tau_y: cython.double = 0.0
        tau_z: cython.double = 0.0
        rz0: cython.double = r[6]
        rz1: cython.double = r[7]
        rz2: cython.double = r[8]
        base_h: cython.double = self._pos[2] - self._ground_z
        kq: cython.double = self._kq
        for i in range(4):
            mi: cython.double = self._motor[i] + (self._motor_cmd[i] - self._motor[i]) * a
            self._motor[i] = mi
            rx: cython.double = self._rotor_r[3 * i]
            ry: cython.double = self._rotor_r[3 * i + 1]
            rzz: cython.double = self._rotor_r[3 * i + 2]
            h: cython.double = base_h + rz0 * rx + rz1 * ry + rz2 * rzz
            if h < h_min:
                h = h_min
            f: cython.double = mi * batt / (1.0 - r16 / (h * h))
            self._thrust[i] = f
            total += f
            tau_x += ry * f
            tau_y -= rx * f
            tau_z -= self._spin[i] * kq * f
        # drag: linear in body axes plus rotor (induced) drag on the horizontal body speed
        v = self._v
        vb0: cython.double = r[0] * v[0] + r[3] * v[1] + r[6] * v[2]
        vb1: cython.double = r[1] * v[0] + r[4] * v[1] + r[7] * v[2]
        vb2: cython.double = r[2] * v[0] + r[5] * v[1] + r[8] * v[2]
        rd: cython.double = self._drag_rotor * total
        d0: cython.double = -(self._drag_lin[0] + rd) * vb0
        d1: cython.double = -(self._drag_lin[1] + rd) * vb1
        d2: cython.double = -self._drag_lin[2] * vb2 + total  # body z: thrust minus drag
        fx: cython.double = r[0] * d0 + r[1] * d1 + r[2] * d2
        fy: cython.double = r[3] * d0 + r[4] * d1 + r[5] * d2
        fz: cython.double = r[6] * d0 + r[7] * d1 + r[8] * d2
        if self.external_fn is not None:
            ext = self.external_fn(self.t)
            if ext is None:
                self.external_fn = None
            else:
                self._ext = [ext[0], ext[1], ext[2]]
                fx, fy, fz = fx + self._ext[0], fy + self._ext[1], fz + self._ext[2]
        tx: cython.double = r[0] * tau_x + r[1] * tau_y + r[2] * tau_z
        ty: cython.double = r[3] * tau_x + r[4] * tau_y + r[5] * tau_z
        tz: cython.double = r[6] * tau_x + r[7] * tau_y + r[8] * tau_z
        self._apply_force(self._body, -1, (fx, fy, fz), self._pos_obj, self._world_frame, self._client)
        self._apply_torque(self._body, -1, (tx, ty, tz), self._world_frame, self._client)

    @cython.ccall
    def post_step(self) -> cython.void:
        """After ``stepSimulation``: the new state, flight time, sensors, contacts (every 5 ms)."""
        k: cython.long = self.step_count
        self.step_count = k + 1
        self.t = self.step_count * self._dt
        pos, q = self._get_pose(self._body, self._client)
        v, w = self._get_velocity(self._body, self._client)
        # one multiply-compare per step: x * 0 is 0 for every finite x, NaN for NaN and +-inf
        if (pos[0] + pos[1] + pos[2] + v[0] + v[1] + v[2] + w[0] + w[1] + w[2]) * 0.0 != 0.0:
            pos, q, v, w = self._diverged(pos, v, w)
        self._set_state(pos, q, v, w)
        if not self.land.landed:
            self.flight_time += self._dt
        if self.sense_enabled:
            self._sense()
        if k % self._contact_every == 0:
            self._check_contacts()

    def _diverged(self, pos: tuple, v: tuple, w: tuple) -> tuple:
        """The physics produced a non-finite state: that ends the flight as a crash, and the
        body is put back at rest where it last was, so no NaN reaches the sensors, the EKF or
        the telemetry; pushes, fan and gusts stop. Returns the state to carry on from."""
        bad = [
            name for name, x in (("position", pos), ("velocity", v), ("angular velocity", w)) if not all(map(math.isfinite, x))
        ]
        if self.crash is None:
            self.crash = self._crash_cls(
                self.t, f"the physics diverged: non-finite {', '.join(bad)} (external force {self.external} N)"
            )
        last_pos, last_q = self.com, self.quat_xyzw
        pb = self._pb
        pb.resetBasePositionAndOrientation(self._body, list(last_pos), list(last_q), physicsClientId=self._client)
        pb.resetBaseVelocity(self._body, [0.0, 0.0, 0.0], [0.0, 0.0, 0.0], physicsClientId=self._client)
        self.external_fn = None
        if self.on_diverged is not None:
            self.on_diverged()
        return last_pos, last_q, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0)

    @cython.cfunc
    def _sense(self) -> cython.void:
        i: cython.int
        t: cython.double = self.t
        if t + 1e-9 >= self._next_imu:
            self._next_imu += self._imu_period
            # Like a real IMU's anti-aliasing, a sample is the mean acceleration since the last
            # one (its delta-velocity), not one physics step's: contact impulses average out.
            span: cython.double = t - self._imu_v_t
            for i in range(3):
                if span > 0:
                    self._a_imu[i] = (self._v[i] - self._imu_v[i]) / span
                else:
                    self._a_imu[i] = (self._v[i] - self._prev_v[i]) / self._dt
                self._imu_v[i] = self._v[i]
            self._imu_v_t = t
            r = self._r
            acc_b, gyro = self.sensors.imu(
                (self._a_imu[0], self._a_imu[1], self._a_imu[2]),
                self.omega_body(),
                (r[0], r[1], r[2], r[3], r[4], r[5], r[6], r[7], r[8]),
            )
            ax: cython.double = acc_b[0]
            ay: cython.double = acc_b[1]
            az: cython.double = acc_b[2]
            if self.vibration.amplitude > 0 and span > 0:
                vib = self.vibration.window_mean(self.rotor_thrust, span)
                ax, ay, az = ax + vib[0], ay + vib[1], az + vib[2]
            rpy = self.sensors.attitude(self.rpy())
            re = euler_zyx_matrix(rpy[0], rpy[1], rpy[2])
            self._acc_body = [ax, ay, az]
            for i in range(3):
                self._acc_world[i] = re[3 * i] * ax + re[3 * i + 1] * ay + re[3 * i + 2] * az
            self._acc_world[2] = self._acc_world[2] - GRAVITY
            self._gyro = [gyro[0], gyro[1], gyro[2]]
            self._rpy_meas = [rpy[0], rpy[1], rpy[2]]
            self.t_imu = t
            self.imu_log.append((t, (ax, ay, az), (self._gyro[0], self._gyro[1], self._gyro[2])))
            self.ekf.predict(t, (self._acc_world[0], self._acc_world[1], self._acc_world[2]))
        if t + 1e-9 >= self._next_pos:
            self._next_pos += self._pos_period
            fix = self.sensors.position(self.origin(), t)
            if fix is not None:
                self._pos_queue.append((t + self.sensors.position_latency, t, fix))
        while self._pos_queue and self._pos_queue[0][0] <= t + 1e-9:
            item = self._pos_queue.pop(0)
            self.ekf.update(item[1], item[2])

    @cython.cfunc
    def _touch_possible(self) -> cython.bint:
        """False only when the vehicle is too far from the ground and from every obstacle for
        PyBullet to hold a contact point between them: the gap between the box around its
        collision boxes (as they are turned now) and each of theirs exceeds a margin. PyBullet
        keeps a point up to its contact breaking threshold (0.02 m) and finds points before a
        step moves the bodies, hence the margin: 0.05 m plus two steps of travel."""
        i: cython.int
        j: cython.int
        k: cython.int
        if self._n_static < 0 or self._n_boxes < 0:
            return True
        p = self._pos
        v = self._v
        r = self._r
        lo: cython.double[3] = [1e300, 1e300, 1e300]
        hi: cython.double[3] = [-1e300, -1e300, -1e300]
        for i in range(self._n_boxes):
            for k in range(3):
                c: cython.double = p[k]
                e: cython.double = 0.0
                for j in range(3):
                    c += r[3 * k + j] * self._boxes[6 * i + j]
                    e += abs(r[3 * k + j]) * self._boxes[6 * i + 3 + j]
                if c - e < lo[k]:
                    lo[k] = c - e
                if c + e > hi[k]:
                    hi[k] = c + e
        near: cython.double = 0.05 + 2.0 * self._dt * (abs(v[0]) + abs(v[1]) + abs(v[2]))
        if lo[2] - self._ground_z <= near:
            return True
        for i in range(self._n_static):
            gap: cython.double = -1e300  # the largest per-axis gap between the boxes: <= their distance
            for k in range(3):
                below: cython.double = self._static[6 * i + k] - hi[k]
                above: cython.double = lo[k] - self._static[6 * i + 3 + k]
                if below > gap:
                    gap = below
                if above > gap:
                    gap = above
            if gap <= near:
                return True
        return False

    def touch_possible(self) -> bool:
        """Whether the contact check asks PyBullet for contact points now (see
        :meth:`_touch_possible`); when it does not, PyBullet has none to give."""
        return self._touch_possible()

    @cython.cfunc
    def _check_contacts(self) -> cython.void:
        o: cython.double[3] = [0.0, 0.0, 0.0]
        self.contact = ""
        touching: set = set()
        if self._touch_possible():  # far from the ground and every obstacle, PyBullet has none
            for c in self._get_contacts(bodyA=self._body, physicsClientId=self._client):
                touching.add(c[1])
                touching.add(c[2])
        if self._ground in touching:
            self.contact = "ground"
            if self._v[2] < -0.5 and self.crash is None:
                self.crash = self._crash_cls(self.t, f"ground contact at {-self._v[2]:.2f} m/s (limit 0.5 m/s)")
        for body, label in self._obstacles.items():
            if body in touching:
                self.contact = label
                if self.crash is None:
                    self.crash = self._crash_cls(self.t, f"{self.contact} contact")
        tilt: cython.double = cm.acos(_clip(self._r[8], -1.0, 1.0)) * (180.0 / _PI)
        if tilt > 60.0 and self.crash is None:
            self.crash = self._crash_cls(self.t, f"tilt {tilt:.0f} deg past 60 deg")
        self._origin(o)
        if (abs(o[0]) > self._bounds[0] or abs(o[1]) > self._bounds[1] or o[2] > self._bounds[2]) and self.crash is None:
            self.crash = self._crash_cls(self.t, f"left the workspace at ({o[0]:.2f}, {o[1]:.2f}, {o[2]:.2f}) m")


def lockstep(dyns: list, client: cython.int, remaining: list) -> cython.long:
    """Step several vehicles of one PyBullet world together -- each one's forces, one
    ``stepSimulation``, each one's state and sensors -- until the first of them is due for its
    controller (``remaining`` physics steps each) or crashes. Returns the steps taken."""
    d: VehicleDynamics
    k: cython.long
    n: cython.long = min(remaining)
    first: VehicleDynamics = dyns[0]
    stepsim = first._pb.stepSimulation  # noqa: SLF001 - a cdef member of a class in this compiled module, read directly in C
    for k in range(n):
        for d in dyns:
            d.pre_step()
        stepsim(client)
        crashed: cython.bint = False
        for d in dyns:
            d.post_step()
            if d.crash is not None:
                crashed = True
        if crashed:
            return k + 1
    return n
