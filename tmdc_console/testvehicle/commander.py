"""PX4's commander rules, as the test vehicle follows them: arming, mode changes, the offboard
signal and its loss, land detection, auto-disarm.

From PX4's commander source (``Commander.cpp``, ``UserModeIntention.cpp``,
``ModeUtil/mode_requirements.cpp``, ``HealthAndArmingChecks/checks/offboardCheck.cpp``):

- a mode change is always allowed while disarmed; armed, only into a mode that can run now;
- modes that prevent arming (AUTO.RTL, AUTO.LAND) are not remembered as the user's intention,
  nor is AUTO.TAKEOFF; on disarm the vehicle goes back to the last mode that was;
- the offboard signal is present while the newest set point is younger than COM_OF_LOSS_T;
  one set point is enough to switch to (and arm in) OFFBOARD; losing it for COM_OF_LOSS_T in
  OFFBOARD is the offboard-loss failsafe (COM_OBL_RC_ACT);
- arming: MAV_CMD_COMPONENT_ARM_DISARM param1 must be exactly 0 or 1; param2 = 21196 forces a
  disarm in the air; arming needs the vehicle landed and a mode that allows it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .params import Params

RES_ACCEPTED, RES_TEMP_REJECTED, RES_DENIED, RES_UNSUPPORTED, RES_FAILED = 0, 1, 2, 3, 4

#: modes the test vehicle flies (its own position controller flies every AUTO mode)
AUTO_MODES = ("AUTO.LOITER", "AUTO.TAKEOFF", "AUTO.LAND", "AUTO.RTL")
#: PX4 modes that need a manual control input (the test vehicle has no RC)
MANUAL_MODES = ("MANUAL", "ALTCTL", "POSCTL", "STABILIZED", "ACRO")
KNOWN_MODES = ("OFFBOARD", *AUTO_MODES, *MANUAL_MODES)
#: mode_req_prevent_arming (PX4 mode_requirements.cpp), of the modes above
PREVENT_ARMING = ("AUTO.RTL", "AUTO.LAND")
#: COM_OBL_RC_ACT -> the mode the offboard-loss failsafe switches to (None: disarm; "": none)
LOSS_ACTIONS = {
    0: "AUTO.LOITER",
    1: "AUTO.LOITER",
    2: "AUTO.LAND",
    3: "AUTO.RTL",
    4: "AUTO.LAND",
    5: "AUTO.LOITER",
    6: None,
    7: "",
}
LOSS_PARAM = {"AUTO.LAND": 4, "AUTO.LOITER": 5, "DISARM": 6}


@dataclass
class Result:
    """A command's outcome: MAV_RESULT and, for a refusal, the reason (sent as a STATUSTEXT)."""

    code: int
    reason: str = ""
    quiet: bool = False  #: routine refusal (MAVSDK probing what exists): its text at most every 30 s


class Commander:
    """Arming, modes, the offboard signal, land detection and auto-disarm. Times are the
    vehicle's monotonic clock (s); the estimate is ENU (m, m/s)."""

    def __init__(self, params: Params) -> None:
        self.params = params
        self.armed = False
        self.mode = "AUTO.LOITER"
        self.after_disarm = "AUTO.LOITER"  #: PX4's _nav_state_after_disarming
        self.failsafe = ""  #: the active failsafe ("" when none): HEARTBEAT says CRITICAL meanwhile
        self.terminated = False
        self.sp: tuple[float, float, float, float] | None = None
        self.sp_t: float | None = None
        self.landed = True
        self.took_off = False
        self.armed_at = 0.0
        self._low_since: float | None = None
        self._landed_since: float | None = None
        self.arm_count = 0
        self.texts: list[tuple[int, str]] = []
        self.mode_changed = False  #: set on every mode change; the vehicle clears it when it has reacted

    def say(self, severity: int, text: str) -> None:
        self.texts.append((severity, text))

    # ---- the offboard signal -----------------------------------------------------------------
    def on_setpoint(self, now: float, sp: tuple[float, float, float, float] | None) -> None:
        """A set point arrived (``sp`` None: a position/velocity set point flown elsewhere)."""
        if sp is not None:
            self.sp = sp
        self.sp_t = now

    def offboard_signal(self, now: float) -> bool:
        # PX4 offboardCheck.cpp: available while now < last OffboardControlMode + COM_OF_LOSS_T
        return self.sp_t is not None and now - self.sp_t < self.params["COM_OF_LOSS_T"]

    # ---- modes -------------------------------------------------------------------------------
    def can_run(self, now: float, name: str) -> str:
        """Why ``name`` cannot run now ("" when it can)."""
        if name == "OFFBOARD" and not self.offboard_signal(now):
            return "no offboard signal"
        if name in MANUAL_MODES:
            return "no manual control input"
        return ""

    def set_mode(self, now: float, name: str | None, user: bool = True) -> Result:
        """A mode change (``user``: asked for by a command, not a failsafe)."""
        if name is None or name not in KNOWN_MODES:
            return Result(RES_UNSUPPORTED, f"mode {name or 'unknown'} not supported by the test vehicle")
        if self.terminated:
            return Result(RES_TEMP_REJECTED, "flight termination active")
        if self.armed:  # PX4 UserModeIntention::change: always allowed while disarmed
            why = self.can_run(now, name)
            if why:
                return Result(RES_TEMP_REJECTED, f"Switching to {name} is currently not possible: {why}")
        if user:
            self.failsafe = ""
            if name not in PREVENT_ARMING and name != "AUTO.TAKEOFF":
                self.after_disarm = name
        if name != self.mode:
            self.mode = name
            self.mode_changed = True
        return Result(RES_ACCEPTED)

    # ---- arming ------------------------------------------------------------------------------
    def arming_blocker(self, now: float) -> str:
        """Why arming would be refused now ("" when it would not): SYS_STATUS's pre-arm bit."""
        if self.terminated:
            return "flight termination active"
        if not self.landed:
            return "vehicle not landed"
        if self.mode in PREVENT_ARMING:
            return f"not possible in {self.mode}"
        return self.can_run(now, self.mode)

    def arm(self, now: float, arm: bool, forced: bool) -> Result:
        if arm:
            if self.armed:
                return Result(RES_ACCEPTED)
            why = self.arming_blocker(now)
            if why:
                return Result(RES_TEMP_REJECTED, f"Arming denied: {why}")
            self.armed, self.armed_at, self.took_off = True, now, False
            self._landed_since = None
            self.arm_count += 1
            self.say(6, "Armed by external command")
            return Result(RES_ACCEPTED)
        if not self.armed:
            return Result(RES_ACCEPTED)
        if not self.landed and not forced:
            return Result(RES_TEMP_REJECTED, "Disarming denied: not landed")
        self.disarm("Disarmed by external command" + (" (forced)" if forced else ""))
        return Result(RES_ACCEPTED)

    def disarm(self, text: str) -> None:
        self.armed = False
        self.failsafe = ""
        self.say(6, text)
        if self.mode != self.after_disarm:  # PX4 UserModeIntention::onDisarm
            self.mode = self.after_disarm
            self.mode_changed = True

    def terminate(self) -> None:
        """MAV_CMD_DO_FLIGHTTERMINATION: motors off for good (until the process restarts)."""
        self.terminated = True
        self.say(2, "Flight termination active")
        if self.armed:
            self.disarm("Disarmed: flight termination")

    # ---- land detection, failsafes, auto-disarm ----------------------------------------------
    def update_land(self, now: float, p: np.ndarray | None, v: np.ndarray | None) -> None:
        """Landed after 0.5 s low (< 6 cm) and slow (< 0.15 m/s); airborne above 10 cm."""
        if p is None or v is None:
            return
        low = p[2] < 0.06 and float(np.linalg.norm(v)) < 0.15
        if p[2] > 0.10:
            if self.landed and self.armed:
                self.took_off = True
            self.landed = False
            self._low_since = None
        elif low:
            self._low_since = now if self._low_since is None else self._low_since
            if now - self._low_since >= 0.5 and not self.landed:
                self.landed = True
                self._landed_since = now
        else:
            self._low_since = None

    def tick(self, now: float) -> None:
        """Offboard loss (COM_OF_LOSS_T -> COM_OBL_RC_ACT), auto-disarm (COM_DISARM_PRFLT before
        take-off, COM_DISARM_LAND after landing; negative = off)."""
        if not self.armed:
            return
        if self.mode == "OFFBOARD" and not self.offboard_signal(now):
            target = LOSS_ACTIONS.get(int(self.params["COM_OBL_RC_ACT"]), "AUTO.LAND")
            if target != "":
                self.failsafe = "offboard_loss"
                self.say(2, f"Failsafe: offboard signal lost, {target or 'disarm'}")
                if target is None:
                    self.disarm("Disarmed: offboard loss failsafe")
                    return
                self.mode = target
                self.mode_changed = True
        prflt, land = self.params["COM_DISARM_PRFLT"], self.params["COM_DISARM_LAND"]
        if not self.took_off and self.landed and prflt > 0 and now - self.armed_at > prflt:
            self.disarm("Disarmed: no take-off")
        elif self.took_off and self.landed and land >= 0 and self._landed_since is not None and now - self._landed_since >= land:
            self.disarm("Disarmed: landed")
