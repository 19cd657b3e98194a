"""The console's arming sequence and KILL repeats on a fake clock: no socket, no vehicle, no
sleeps (tmdc_console.hil.arming; the plant's I/O thread drives the same objects on real time)."""

from __future__ import annotations

from tmdc_console.hil.arming import (
    KILL_REPEAT,
    MAV_CMD_ARM_DISARM,
    MAV_CMD_DO_SET_MODE,
    MAV_RESULT_ACCEPTED,
    REQUEST_EVERY,
    ArmingSequence,
    KillRepeat,
    Seen,
)
from tmdc_console.hil.clock import SYSTEM_CLOCK, Clock

MAV_RESULT_DENIED, MAV_RESULT_TEMPORARILY_REJECTED = 2, 1
WARMUP, TIMEOUT, TICK = 1.0, 5.0, 0.01


class FakeClock:
    """A clock that moves only when told (sleep moves it at once)."""

    def __init__(self, t: float = 100.0) -> None:
        self.t = t

    def monotonic(self) -> float:
        return self.t

    def sleep(self, seconds: float) -> None:
        self.t += max(0.0, seconds)


class FakeVehicle:
    """What the plant has seen of the vehicle: the set-point stream, the HEARTBEAT, the acks."""

    def __init__(self) -> None:
        self.streaming_since: float | None = None
        self.mode = "AUTO.LOITER"
        self.armed = False
        self.acks: dict[int, tuple[int, float]] = {}

    def ack(self, command: int, since: float) -> int | None:
        a = self.acks.get(command)
        return a[0] if a is not None and a[1] >= since else None

    def seen(self) -> Seen:
        return Seen(self.streaming_since, self.mode, self.armed, self.ack)


def run(seq: ArmingSequence, clock: FakeClock, veh: FakeVehicle, until: float, react=None) -> list:
    """Step the sequence every TICK s up to ``until`` s after now; (t, Step) of every non-wait step."""
    out = []
    end = clock.monotonic() + until
    while clock.monotonic() < end:
        step = seq.update(clock.monotonic(), veh.seen())
        if step.request is not None or step.armed or step.failed:
            out.append((clock.monotonic() - 100.0, step))
            if react is not None:
                react(step, clock.monotonic())
            if step.armed or step.failed:
                break
        clock.sleep(TICK)
    return out


def test_the_system_clock_is_the_real_one():
    import time

    assert SYSTEM_CLOCK.monotonic is time.monotonic and SYSTEM_CLOCK.sleep is time.sleep
    clock: Clock = FakeClock()  # the fake satisfies the protocol
    clock.sleep(2.5)
    assert clock.monotonic() == 102.5


def test_stream_then_offboard_then_arm():
    clock, veh = FakeClock(), FakeVehicle()
    seq = ArmingSequence(clock.monotonic(), WARMUP, TIMEOUT)
    veh.streaming_since = clock.monotonic()  # the control loop streams from the start

    def vehicle(step, now):  # a vehicle that obeys each request at once
        if step.request == MAV_CMD_DO_SET_MODE:
            veh.acks[MAV_CMD_DO_SET_MODE] = (MAV_RESULT_ACCEPTED, now)
            veh.mode = "OFFBOARD"
        elif step.request == MAV_CMD_ARM_DISARM:
            veh.acks[MAV_CMD_ARM_DISARM] = (MAV_RESULT_ACCEPTED, now)
            veh.armed = True

    steps = run(seq, clock, veh, 10.0, vehicle)
    kinds = [(s.request, s.armed) for _, s in steps]
    assert kinds == [(MAV_CMD_DO_SET_MODE, False), (MAV_CMD_ARM_DISARM, False), (None, True)], steps
    t_offboard = steps[0][0]
    assert WARMUP <= t_offboard < WARMUP + 3 * TICK  # the offboard request only after the warm-up
    assert steps[-1][0] < WARMUP + 0.1


def test_requests_repeat_every_half_second_until_the_vehicle_reacts():
    clock, veh = FakeClock(), FakeVehicle()
    seq = ArmingSequence(clock.monotonic(), WARMUP, TIMEOUT)
    veh.streaming_since = clock.monotonic()
    steps = run(seq, clock, veh, WARMUP + 2.0)  # a vehicle that never answers
    times = [t for t, s in steps if s.request == MAV_CMD_DO_SET_MODE]
    assert len(times) in (4, 5), steps  # at ~1.0, 1.5, 2.0, 2.5 (and 3.0) s
    gaps = [b - a for a, b in zip(times, times[1:], strict=False)]
    assert all(abs(g - REQUEST_EVERY) < 2 * TICK for g in gaps), gaps
    assert seq.step == "offboard"


def test_no_set_points_fails_after_warmup_and_timeout():
    clock, veh = FakeClock(), FakeVehicle()
    seq = ArmingSequence(clock.monotonic(), WARMUP, TIMEOUT)
    steps = run(seq, clock, veh, 20.0)
    assert len(steps) == 1 and "no set points streamed" in steps[0][1].failed
    assert WARMUP + TIMEOUT - 1e-9 < steps[0][0] < WARMUP + TIMEOUT + 2 * TICK


def test_a_stream_younger_than_the_warmup_is_not_enough():
    clock, veh = FakeClock(), FakeVehicle()
    seq = ArmingSequence(clock.monotonic(), WARMUP, TIMEOUT)
    veh.streaming_since = clock.monotonic() + 3.0  # streaming starts 3 s late
    steps = run(seq, clock, veh, 10.0)
    assert steps[0][1].request == MAV_CMD_DO_SET_MODE and 4.0 <= steps[0][0] < 4.0 + 2 * TICK


def test_offboard_refused_or_never_reached():
    clock, veh = FakeClock(), FakeVehicle()
    seq = ArmingSequence(clock.monotonic(), WARMUP, TIMEOUT)
    veh.streaming_since = clock.monotonic()

    def refuse(step, now):
        veh.acks[MAV_CMD_DO_SET_MODE] = (MAV_RESULT_DENIED, now)

    steps = run(seq, clock, veh, 10.0, refuse)
    assert steps[-1][1].failed == f"offboard refused (MAV_RESULT {MAV_RESULT_DENIED})"

    clock, veh = FakeClock(), FakeVehicle()
    seq = ArmingSequence(clock.monotonic(), WARMUP, TIMEOUT)
    veh.streaming_since = clock.monotonic()
    steps = run(seq, clock, veh, 20.0)  # a vehicle that never answers
    assert steps[-1][1].failed == "the vehicle did not switch to offboard"
    assert WARMUP + TIMEOUT - 1e-9 < steps[-1][0] < WARMUP + TIMEOUT + 3 * TICK


def test_arm_refused_timed_out_or_offboard_lost():
    def arming_seq():
        clock, veh = FakeClock(), FakeVehicle()
        seq = ArmingSequence(clock.monotonic(), WARMUP, TIMEOUT)
        veh.streaming_since = clock.monotonic()
        veh.mode = "OFFBOARD"  # already in offboard: the arm step comes right after the warm-up
        return clock, veh, seq

    clock, veh, seq = arming_seq()

    def refuse(step, now):
        if step.request == MAV_CMD_ARM_DISARM:
            veh.acks[MAV_CMD_ARM_DISARM] = (MAV_RESULT_TEMPORARILY_REJECTED, now)

    steps = run(seq, clock, veh, 10.0, refuse)
    assert steps[-1][1].failed == f"arming refused (MAV_RESULT {MAV_RESULT_TEMPORARILY_REJECTED})"

    clock, veh, seq = arming_seq()
    steps = run(seq, clock, veh, 20.0)
    assert steps[-1][1].failed == "the vehicle did not arm"
    assert sum(1 for _, s in steps if s.request == MAV_CMD_ARM_DISARM) in (10, 11)  # every 0.5 s for 5 s
    assert WARMUP + TIMEOUT - 1e-9 < steps[-1][0] < WARMUP + TIMEOUT + 3 * TICK

    clock, veh, seq = arming_seq()

    def leave(step, now):
        veh.mode = "AUTO.LAND"

    steps = run(seq, clock, veh, 10.0, leave)
    assert steps[-1][1].failed == "the vehicle left offboard while arming (now AUTO.LAND)"


def test_kill_repeats_on_schedule_then_stop():
    clock = FakeClock()
    kills = KillRepeat()
    assert not kills.due(clock.monotonic())  # nothing before a kill
    kills.start(clock.monotonic())
    sent = []
    for _ in range(300):  # 3 s at 10 ms
        if kills.due(clock.monotonic()):
            sent.append(clock.monotonic() - 100.0)
            kills.sent_one()
        clock.sleep(TICK)
    assert len(sent) == len(KILL_REPEAT) == 5
    assert all(abs(s - k) < TICK + 1e-9 for s, k in zip(sent, KILL_REPEAT, strict=True)), sent
    kills.start(clock.monotonic())  # a new kill starts a new schedule
    assert kills.due(clock.monotonic())
    kills.stop()  # reconnect()
    assert not kills.due(clock.monotonic() + 10.0)
