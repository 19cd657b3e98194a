"""The console's side of the link, part by part, on a fake clock: no socket, no vehicle, no
sleeps (tmdc_console.hil: rates, timesync, health, setpoints, inbox, outbox, supervisor; the
plant's I/O thread drives the same objects on real time)."""

from __future__ import annotations

import math

import pytest

from tmdc_console.hil import px4
from tmdc_console.hil.arming import MAV_CMD_ARM_DISARM, STREAM_GAP, ArmingSequence, Seen
from tmdc_console.hil.dialect import common
from tmdc_console.hil.health import Heard, link_loss, link_ok
from tmdc_console.hil.inbox import Inbox
from tmdc_console.hil.link import Received
from tmdc_console.hil.outbox import MAV_CMD_SET_MESSAGE_INTERVAL, STREAM_TRIES, Outbox, yaw_of
from tmdc_console.hil.profile import resolve_profile
from tmdc_console.hil.rates import RateMeter
from tmdc_console.hil.safety import Limited
from tmdc_console.hil.setpoints import SetpointStream
from tmdc_console.hil.state import StateDecoder
from tmdc_console.hil.status import LinkState
from tmdc_console.hil.supervisor import Supervisor
from tmdc_console.hil.timesync import PENDING_FOR, TimeSync

T0 = 1000.0  # s: a monotonic clock that has been running for a while
PROFILE = resolve_profile("udpin:127.0.0.1:14540")
SAFETY = PROFILE.safety


class FakeLink:
    """What the outbox sends on: the codec and a list instead of a socket."""

    mod = common

    def __init__(self) -> None:
        self.sent: list = []

    def send(self, msg) -> None:
        self.sent.append(msg)

    def commands(self, command: int) -> list:
        return [m for m in self.sent if m.get_type() == "COMMAND_LONG" and m.command == command]


class _Sink:
    def write(self, buf: bytes) -> None:
        pass


#: the vehicle's codec: frames decoded from it carry the vehicle's system and component ids
VEHICLE = common.MAVLink(_Sink(), srcSystem=PROFILE.target_system, srcComponent=PROFILE.target_component)


def from_vehicle(msg, t: float) -> Received:
    return Received(VEHICLE.decode(bytearray(msg.pack(VEHICLE))), t)


def heartbeat(mode: str = "AUTO.LOITER", armed: bool = False):
    main, sub = px4.MODES[mode]
    base = px4.FLAG_CUSTOM_MODE_ENABLED | (px4.FLAG_SAFETY_ARMED if armed else 0)
    return common.MAVLink_heartbeat_message(2, 12, base, (main << 16) | (sub << 24), 3, 3)


def attitude(t_boot: float):
    return common.MAVLink_attitude_message(int(t_boot * 1000), 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)


# ---- rates ---------------------------------------------------------------------------------------
def test_rates_are_per_second_over_whole_windows_and_a_stopped_stream_drops_out():
    meter = RateMeter()
    meter.update(T0, {}, {})
    rx = {"ATTITUDE": 0, "HEARTBEAT": 0}
    for i in range(1, 101):  # 1 s of ATTITUDE at 100 Hz, HEARTBEAT at 1 Hz
        rx = {"ATTITUDE": i, "HEARTBEAT": 1}
        assert not meter.update(T0 + i * 0.01 - 1e-9, rx, {"SET_ATTITUDE_TARGET": i // 2})  # the window is still open
    meter.update(T0 + 1.0, rx, {"SET_ATTITUDE_TARGET": 50})
    assert meter.rates_in == pytest.approx({"ATTITUDE": 100.0, "HEARTBEAT": 1.0})
    assert meter.rates_out == pytest.approx({"SET_ATTITUDE_TARGET": 50.0})
    # the attitude stream stops: half a window later the rate still reads the last full window...
    assert not meter.update(T0 + 1.5, rx, {})
    assert meter.rates_in["ATTITUDE"] == pytest.approx(100.0)
    # ...and once the window closes it is gone, not lingering at its old rate
    assert meter.update(T0 + 2.0, {"ATTITUDE": 100, "HEARTBEAT": 2}, {"SET_ATTITUDE_TARGET": 50})
    assert meter.rates_in == pytest.approx({"HEARTBEAT": 1.0})
    assert meter.rates_out == {}


# ---- timesync ------------------------------------------------------------------------------------
def test_timesync_measures_the_round_trip_and_answers_the_vehicle():
    ts = TimeSync(rate=2.0)
    assert ts.rtt_ms is None
    ts1 = ts.request(T0)
    assert ts1 == int(T0 * 1e9)
    assert ts.request(T0 + 0.1) is None  # 2 Hz: the next one is 0.5 s later
    assert ts.receive(tc1=123, ts1=ts1, t=T0 + 0.012) is None
    assert ts.rtt_ms == pytest.approx(12.0)
    assert ts.receive(tc1=123, ts1=ts1, t=T0 + 0.5) is None  # the same answer twice counts once
    assert ts.rtt_ms == pytest.approx(12.0)
    assert ts.receive(tc1=5, ts1=42, t=T0 + 0.5) is None  # someone else's answer: ignored
    assert ts.rtt_ms == pytest.approx(12.0)
    reply = ts.receive(tc1=0, ts1=777, t=T0 + 0.25)  # the vehicle's request: our time, theirs echoed
    assert (reply.tc1, reply.ts1) == (int((T0 + 0.25) * 1e9), 777)
    assert ts.request(T0 + 0.5) is not None


def test_timesync_forgets_unanswered_requests_and_a_session_restart():
    ts = TimeSync(rate=1.0)
    lost = ts.request(T0)
    t = T0
    while t < T0 + PENDING_FOR + 1:  # the vehicle never answers
        t += 1.0
        ts.request(t)
    assert ts.receive(tc1=1, ts1=lost, t=t) is None
    assert ts.rtt_ms is None  # a 6 s "round trip" is not one
    pending = ts.request(t + 1.0)
    ts.restart()  # reconnect
    ts.receive(tc1=1, ts1=pending, t=t + 1.01)
    assert ts.rtt_ms is None
    assert ts.request(t + 1.01) is not None  # due at once in the new session
    assert TimeSync(rate=0.0).request(T0) is None  # timesync off: never asks


# ---- link health ---------------------------------------------------------------------------------
def test_a_stale_state_stream_is_a_link_loss_within_its_timeout():
    heard = Heard(heartbeat=T0, state=T0, connected=T0 - 10)
    limit = SAFETY.link_timeout
    assert link_ok(T0 + limit * 0.99, heard, SAFETY)
    assert link_loss(T0 + limit * 0.99, heard, SAFETY) is None
    loss = link_loss(T0 + limit + 0.004, heard, SAFETY)  # the next I/O pass after the limit
    assert loss.kind == "link_loss" and "no vehicle state" in loss.reason
    assert not link_ok(T0 + limit + 0.004, heard, SAFETY)


def test_lost_heartbeats_are_a_link_loss_even_while_state_arrives():
    limit = SAFETY.heartbeat_timeout
    fresh_state = Heard(heartbeat=T0, state=T0 + limit, connected=T0)
    assert link_loss(T0 + limit, fresh_state, SAFETY) is None
    later = Heard(heartbeat=T0, state=T0 + limit + 0.01, connected=T0)
    loss = link_loss(T0 + limit + 0.01, later, SAFETY)
    assert loss.kind == "link_loss" and "HEARTBEAT" in loss.reason
    assert not link_ok(T0 + limit + 0.01, later, SAFETY)


def test_heartbeats_without_any_state_are_said_to_be_unflyable_not_waited_on_forever():
    wait = max(3.0, 4 * SAFETY.link_timeout)
    for t in (T0 + 1.0, T0 + 2.0, T0 + wait):
        assert link_loss(t, Heard(heartbeat=t, state=None, connected=T0), SAFETY) is None
    loss = link_loss(T0 + wait + 0.01, Heard(heartbeat=T0 + wait, state=None, connected=T0), SAFETY)
    assert loss.kind == "stale_state"
    assert link_loss(T0 + 100, Heard(None, None, None), SAFETY) is None  # no vehicle yet: nothing lost


# ---- the set-point stream ------------------------------------------------------------------------
def test_a_pause_in_the_set_points_restarts_the_proof_of_life():
    """PX4 wants an unbroken stream before offboard: after a pause, the warm-up starts over."""
    sp = SetpointStream()
    seq = ArmingSequence(T0, warmup=1.0, timeout=5.0)
    t = T0
    asked = []
    never_acked = lambda *_: None  # noqa: E731
    for _ in range(80):  # 0.8 s at 100 Hz, then a pause longer than the stream gap
        t += 0.01
        sp.went_out(t)
        step = seq.update(t, Seen(sp.streaming_since(t), "AUTO.LOITER", False, never_acked))
        asked.append(step.request)
    t += STREAM_GAP + 0.05
    assert sp.streaming_since(t) is None
    restart = t
    while seq.step == "stream" and t < T0 + 5:
        t += 0.01
        sp.went_out(t)
        seq.update(t, Seen(sp.streaming_since(t), "AUTO.LOITER", False, never_acked))
    assert not any(asked)
    assert seq.step == "offboard"
    assert 1.0 <= t - (restart + 0.01) < 1.02  # a full warm-up from the first set point after the pause, not 0.2 s
    assert sp.sent == 80 + round((t - restart) / 0.01)
    sp.restart()  # a new session: the stream is gone, the counters stay
    assert sp.streaming_since(t) is None and sp.sent > 0


# ---- what goes out -------------------------------------------------------------------------------
def test_streams_are_requested_a_few_times_not_flooded():
    link = FakeLink()
    out = Outbox(PROFILE, lambda: link)
    for i in range(40):  # 4 s of I/O passes
        out.request_streams(T0 + i * 0.1)
    reqs = link.commands(MAV_CMD_SET_MESSAGE_INTERVAL)
    assert len(reqs) == STREAM_TRIES * len(PROFILE.rates.streams)
    imu = [m for m in reqs if m.param1 == common.MAVLINK_MSG_ID_HIGHRES_IMU]
    assert [m.param2 for m in imu] == [1e6 / PROFILE.rates.streams["HIGHRES_IMU"]] * STREAM_TRIES  # interval, us
    out.restart()
    out.request_streams(T0 + 5)
    assert len(link.commands(MAV_CMD_SET_MESSAGE_INTERVAL)) == len(reqs) + len(PROFILE.rates.streams)


def test_the_kill_is_a_force_disarm_and_the_set_point_leaves_in_ned_frd():
    link = FakeLink()
    out = Outbox(PROFILE, lambda: link)
    out.force_disarm()
    (kill,) = link.commands(MAV_CMD_ARM_DISARM)
    assert (kill.param1, kill.param2) == (0.0, px4.FORCE_DISARM_MAGIC)
    msg = out.attitude_target(Limited(thrust=55.0, roll=0.0, pitch=0.0, yaw_rate=0.3), yaw=math.pi / 2, t_ms=2**32 + 5)
    assert msg.thrust == pytest.approx(0.55)  # % -> 0..1
    assert msg.body_yaw_rate == pytest.approx(-0.3)  # FLU z up, FRD z down
    assert yaw_of(msg.q) == pytest.approx(math.pi / 2)  # ENU north-facing comes back as it went
    assert msg.time_boot_ms == 5
    out.push((1.0, 2.0, 3.0), 0.5)  # ENU east, north, up -> NED north, east, down
    (push,) = link.commands(px4.CMD_TEST_PUSH)
    assert (push.param1, push.param2, push.param3, push.param4) == (2.0, 1.0, -3.0, 0.5)


# ---- what comes in, and what the console makes of it ---------------------------------------------
def make_session():
    link = FakeLink()
    out = Outbox(PROFILE, lambda: link)
    sp = SetpointStream()
    now = [T0]
    sup = Supervisor(PROFILE, out, sp, lambda: now[0] - T0, dry_run=True)
    inbox = Inbox(PROFILE, StateDecoder(PROFILE), TimeSync(2.0), out, event=sup.event, on_heartbeat=sup.on_heartbeat)
    return link, sup, inbox, now


def test_the_vehicle_connects_then_a_stale_link_is_a_failsafe_within_its_timeout():
    link, sup, inbox, now = make_session()
    inbox.handle(from_vehicle(heartbeat(), T0))
    assert sup.state == LinkState.CONNECTED and inbox.mode == "AUTO.LOITER" and not inbox.armed
    t = T0
    for i in range(50):  # 0.5 s of state at 100 Hz, the vehicle's clock 5 s after its boot
        t = T0 + i * 0.01
        inbox.handle(from_vehicle(attitude(5.0 + i * 0.01), t))
        heard = Heard(inbox.last_hb_t, inbox.dec.last_state_t, sup.connected_at)
        sup.tick(t, inbox, heard)
    assert sup.state == LinkState.CONNECTED and inbox.rejected == {}
    last = t
    while sup.state == LinkState.CONNECTED:  # the state stops; the I/O thread keeps checking
        t += 0.004
        now[0] = t
        sup.tick(t, inbox, Heard(inbox.last_hb_t, inbox.dec.last_state_t, sup.connected_at))
    assert sup.state == LinkState.FAILSAFE
    assert SAFETY.link_timeout < t - last <= SAFETY.link_timeout + 0.004
    assert sup.last_failsafe.kind == "link_loss"
    assert [e[1] for e in sup.events] == ["connected", "vehicle_mode", "failsafe"]
    assert link.sent == []  # dry run, never armed: nothing asked of the vehicle


def test_other_systems_are_dropped_and_a_timesync_request_is_answered():
    link, sup, inbox, _ = make_session()
    stranger = common.MAVLink(_Sink(), srcSystem=77, srcComponent=1)
    inbox.handle(Received(stranger.decode(bytearray(heartbeat().pack(stranger))), T0))
    assert sup.state == LinkState.CONNECTING and inbox.rejected["other_system"] == 1
    inbox.handle(from_vehicle(common.MAVLink_timesync_message(0, 4242), T0 + 1))
    (reply,) = link.sent
    assert (reply.tc1, reply.ts1) == (int((T0 + 1) * 1e9), 4242)
    inbox.handle(from_vehicle(common.MAVLink_command_ack_message(MAV_CMD_ARM_DISARM, 4), T0 + 2))
    assert inbox.ack_after(MAV_CMD_ARM_DISARM, T0 + 1) == 4 and inbox.ack_after(MAV_CMD_ARM_DISARM, T0 + 3) is None
