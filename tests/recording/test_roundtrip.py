"""A synthetic run written by Recorder reads back topic by topic, value by value."""

from __future__ import annotations

import dataclasses
import json
import struct
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import zstandard
from mcap.opcode import Opcode
from mcap.reader import make_reader
from mcap.records import Chunk, MessageIndex
from mcap.stream_reader import StreamReader

from tmdc_console.core.frames import euler_to_quat
from tmdc_console.recording import TOPICS, Recorder, RecorderError, load_recording, specific_force_body, topics_markdown

from .synthetic import EVENTS, RUN_INFO, Run, modes_of

STEPS = 240  # 3 s at 80 Hz
PER_STEP = [t for t in TOPICS if t not in ("/tmdc/run_info", "/tmdc/events", "/rosout", "/tmdc/gains", "/tmdc/model")]

pytestmark = pytest.mark.filterwarnings("error")  # a fast-CDR fallback warning fails the test


@pytest.fixture(scope="module")
def run() -> Run:
    return Run(STEPS)


@pytest.fixture(scope="module")
def bag(run: Run, tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Recorder]:
    path = tmp_path_factory.mktemp("rec") / "run1"
    rec = run.record(path)
    return path, rec


def close(a: object, b: object) -> None:
    np.testing.assert_allclose(np.asarray(a, dtype=float), np.asarray(b, dtype=float), rtol=0, atol=1e-12)


def test_every_topic_present_with_counts(bag: tuple[Path, Recorder]) -> None:
    path, rec = bag
    r = load_recording(path)
    expected = {t: STEPS for t in PER_STEP} | {
        "/tmdc/run_info": 1,
        "/tmdc/model": 1,
        "/tmdc/events": len(EVENTS),
        "/rosout": len(EVENTS),
        "/tmdc/gains": 3,
    }
    assert r.topics == expected
    assert rec.counts == expected
    assert sorted(p.name for p in path.iterdir()) == ["metadata.yaml", "run1.mcap"]
    assert r.notes == []
    assert r.duration == pytest.approx((STEPS - 1) / 80.0)


def test_values_round_trip(run: Run, bag: tuple[Path, Recorder]) -> None:
    r = load_recording(bag[0])
    assert r.run_info == RUN_INFO
    for group in (r.truth, r.estimate, r.setpoint, r.imu, r.command, r.diagnostics):
        close(group["t"], run.t)
    tr = run.truth
    close(r.truth["p"], [s.p for s in tr])
    close(r.truth["v"], [s.v for s in tr])
    close(r.truth["a"], [s.a for s in tr])
    close(r.truth["quat"], [s.quat for s in tr])
    close(r.truth["omega"], [s.omega for s in tr])
    close(r.truth["rotor_thrust"], [s.rotor_thrust for s in tr])
    close(r.truth["mass"], [s.mass for s in tr])
    assert r.truth["contact"] == [s.contact for s in tr]
    es = run.estimate
    close(r.estimate["p"], [e.p for e in es])
    close(r.estimate["v"], [e.v for e in es])
    close(r.estimate["a"], [e.a for e in es])
    close(r.estimate["omega"], [e.omega for e in es])
    close(r.estimate["quat"], [euler_to_quat(e.roll, e.pitch, e.yaw) for e in es])
    np.testing.assert_allclose(r.estimate["rpy"], [(e.roll, e.pitch, e.yaw) for e in es], atol=1e-9)
    assert r.estimate["on_ground"].tolist() == [e.on_ground for e in es]
    assert 0 < r.estimate["on_ground"].sum() < STEPS
    sp = run.setpoint
    close(r.setpoint["p"], [s.p for s in sp])
    close(r.setpoint["v"], [s.v for s in sp])
    close(r.setpoint["yaw"], [s.yaw for s in sp])
    assert r.setpoint["modes"].tolist() == [modes_of(s) for s in sp]
    assert r.setpoint["modes"][-1].tolist() == ["position", "position", "velocity"]
    close(r.imu["accel"], [a for a, _ in run.imu])
    close(r.imu["gyro"], [g for _, g in run.imu])
    cm = run.command
    for key in ("thrust", "roll", "pitch", "yaw_rate"):
        close(r.command[key], [getattr(c, key) for c in cm])
    assert r.command["preset"] == run.preset
    for key in ("v_sp", "a_sp", "e_a", "d_gamma", "gamma"):
        close(r.diagnostics[key], [getattr(c.diag, key) for c in cm])
    assert r.diagnostics["ticked"] == [sorted(c.diag.ticked) for c in cm]


def test_events_and_gains(run: Run, bag: tuple[Path, Recorder]) -> None:
    r = load_recording(bag[0])
    assert r.events == EVENTS
    assert [(t, preset) for t, preset, _ in r.gains] == [(t, preset) for t, preset, _ in run.gains]
    for (_, _, flat), (_, _, gains) in zip(r.gains, run.gains, strict=True):
        assert flat == gains.flat()
    assert r.gains[1][2]["tmaf.alpha_z"] == 0.45 and r.gains[1][2]["options.d_on_measurement"] is False
    assert r.gains[0][2]["tmaf.alpha_z"] == 0.6


def test_each_event_is_a_log_line_too(bag: tuple[Path, Recorder]) -> None:
    """/rosout (rcl_interfaces/msg/Log): what a log panel shows, at the event's stamp."""
    from mcap.reader import make_reader

    from tmdc_console.recording import make_typestore

    ts, lines = make_typestore(), []
    with (bag[0] / "run1.mcap").open("rb") as fh:
        for _, _ch, msg in make_reader(fh).iter_messages(topics=["/rosout"]):
            log = ts.deserialize_cdr(msg.data, "rcl_interfaces/msg/Log")
            assert log.stamp.sec * 1_000_000_000 + log.stamp.nanosec == msg.log_time
            lines.append((msg.log_time / 1e9, log.level, log.name, log.msg))
    assert [(round(t, 6), level, name) for t, level, name, _ in lines] == [(round(t, 6), 20, "tmdc.events") for t, _, _ in EVENTS]
    for (_, kind, params), (_, _, _, text) in zip(EVENTS, lines, strict=True):
        assert text.startswith(kind) and all(k in text for k in params)


def test_bare_mcap_reads_the_same(bag: tuple[Path, Recorder]) -> None:
    a, b = load_recording(bag[0]), load_recording(bag[0] / "run1.mcap")
    assert a.topics == b.topics and a.run_info == b.run_info and a.events == b.events
    for group in ("truth", "estimate", "setpoint", "imu", "command", "diagnostics"):
        for key, value in getattr(a, group).items():
            other = getattr(b, group)[key]
            if isinstance(value, list):
                assert value == other
            else:
                np.testing.assert_array_equal(value, other)


FRESH_READER = r"""
import json, sys
from pathlib import Path
from rosbags.highlevel import AnyReader   # no tmdc_console import, no registration
out = {"counts": {}, "stamp_mismatch": 0, "first": {}}
with AnyReader([Path(sys.argv[1])]) as r:
    out["schemas"] = sorted({c.msgtype for c in r.connections})
    for conn, ts, raw in r.messages():
        m = r.deserialize(raw, conn.msgtype)
        out["counts"][conn.topic] = out["counts"].get(conn.topic, 0) + 1
        h = getattr(m, "header", None)
        if h is not None and h.stamp.sec * 10**9 + h.stamp.nanosec != ts:
            out["stamp_mismatch"] += 1
        if conn.topic not in out["first"]:
            out["first"][conn.topic] = repr(m)
        if conn.topic == "/tmdc/command" and "cmd" not in out:
            out["cmd"] = [m.thrust, m.roll, m.pitch, m.yaw_rate, m.preset, h.frame_id]
        if conn.topic == "/tmdc/diagnostics" and "diag" not in out:
            out["diag"] = [m.v_sp.tolist(), m.gamma, list(m.ticked)]
        if conn.topic == "/truth/rotors" and "rotors" not in out:
            out["rotors"] = [m.thrust.tolist(), m.mass, m.contact]
        if conn.topic == "/setpoint/modes":
            out["modes_last"] = [[m.x, m.y, m.z], m.VELOCITY]
        if conn.topic == "/tmdc/gains" and "gains" not in out:
            out["gains"] = [m.preset, len(m.names), len(m.values), m.switch_names, m.switch_values.tolist()]
        if conn.topic == "/tmdc/events" and "event" not in out:
            out["event"] = [m.kind, m.params_json]
        if conn.topic == "/imu" and "imu" not in out:
            out["imu"] = [m.orientation_covariance[0], h.frame_id, m.linear_acceleration.z]
        if conn.topic == "/truth/odom" and "odom" not in out:
            out["odom"] = [h.frame_id, m.child_frame_id]
print(json.dumps(out))
"""


@pytest.mark.parametrize("target", ["folder", "mcap"])
def test_fresh_anyreader_decodes_custom_types(run: Run, bag: tuple[Path, Recorder], target: str) -> None:
    path = bag[0] if target == "folder" else bag[0] / "run1.mcap"
    proc = subprocess.run([sys.executable, "-c", FRESH_READER, str(path)], capture_output=True, text=True, check=True)
    out = json.loads(proc.stdout)
    assert out["counts"] == bag[1].counts
    assert out["stamp_mismatch"] == 0
    assert {"tmdc_msgs/msg/Command", "tmdc_msgs/msg/Diagnostics", "tmdc_msgs/msg/GainSet", "tmdc_msgs/msg/Event"} <= set(
        out["schemas"]
    )
    c0 = run.command[0]
    assert out["cmd"] == pytest.approx([c0.thrust, c0.roll, c0.pitch, c0.yaw_rate, "tmdc", "world"])
    assert out["diag"][0] == pytest.approx(c0.diag.v_sp.tolist()) and out["diag"][2] == sorted(c0.diag.ticked)
    assert out["rotors"] == [pytest.approx(run.truth[0].rotor_thrust.tolist()), 3.4, "ground"]
    assert out["modes_last"] == [[0, 0, 1], 1]
    switches = {k: v for k, v in run.gains[0][2].flat().items() if isinstance(v, bool)}
    assert out["gains"] == [
        "tmdc",
        len(run.gains[0][2].flat()) - len(switches),
        len(run.gains[0][2].flat()) - len(switches),
        list(switches),
        list(switches.values()),
    ]
    assert out["event"] == ["takeoff", '{"vz": 0.4}']
    assert out["imu"] == [-1.0, "base_link", pytest.approx(run.imu[0][0][2])]
    assert out["odom"] == ["world", "base_link"]


def test_zstd_chunks_and_uncompressed_both_read(run: Run, tmp_path: Path) -> None:
    Run(40).record(tmp_path / "plain", compression=False)
    Run(40).record(tmp_path / "zstd", compression=True)
    assert b"zstd" not in (tmp_path / "plain" / "plain.mcap").read_bytes()
    assert b"zstd" in (tmp_path / "zstd" / "zstd.mcap").read_bytes()
    a, b = load_recording(tmp_path / "plain"), load_recording(tmp_path / "zstd")
    assert a.topics == b.topics and a.topics["/truth/odom"] == 40
    np.testing.assert_array_equal(a.truth["p"], b.truth["p"])


def _messages(path: Path) -> dict[str, list[tuple[int, int, bytes]]]:
    out: dict[str, list[tuple[int, int, bytes]]] = {}
    with (path / f"{path.name}.mcap").open("rb") as f:
        for _, ch, m in make_reader(f).iter_messages(log_time_order=False):
            out.setdefault(ch.topic, []).append((m.log_time, m.publish_time, bytes(m.data)))
    return out


def test_one_call_per_step_writes_the_messages_of_the_four_calls(run: Run, tmp_path: Path) -> None:
    """Recorder.call (what a simulated run uses: one buffer per controller call) writes, byte
    for byte, the messages truth/estimate/setpoint/command write -- through contact changes,
    ticked loops and a preset switch -- and falls back to them when the stamps differ."""
    run.record(tmp_path / "four")
    run.record(tmp_path / "one", combined=True)
    four, one = _messages(tmp_path / "four"), _messages(tmp_path / "one")
    assert four == one and len(four["/tmdc/diagnostics"]) == run.steps
    with Recorder(tmp_path / "late", RUN_INFO) as rec:
        late = dataclasses.replace(run.estimate[3], t=run.estimate[3].t + 0.001)
        rec.call(run.truth[3], late, run.setpoint[3], run.command[3], "tmdc")
    got = _messages(tmp_path / "late")
    assert got["/estimate/odom"][0][0] == round(late.t * 1e9) and got["/truth/odom"][0][0] == round(run.truth[3].t * 1e9)


def test_kept_calls_are_written_in_order_with_everything_else(run: Run, tmp_path: Path) -> None:
    """Recorder.call and Recorder.imu are kept and written up to 128 at a time; events and
    gains written meanwhile still come after the calls before them: the file's messages are in
    time order, and each kept call is on disk by close (or a flush request, or 0.1 s later)."""
    rec = run.record(tmp_path / "one", combined=True)
    times = []
    with (tmp_path / "one" / "one.mcap").open("rb") as f:
        for _, ch, m in make_reader(f).iter_messages(log_time_order=False):
            times.append((m.log_time, ch.topic))
    assert [t for t, _ in times] == sorted(t for t, _ in times)
    assert {topic for _, topic in times} >= {"/tmdc/events", "/tmdc/gains", "/imu", "/truth/odom"}
    assert rec.counts["/imu"] == rec.counts["/tmdc/command"] == run.steps


def test_message_indexes_are_those_of_the_chunk_records(run: Run, tmp_path: Path) -> None:
    """Each chunk's message indexes, as written, list every message record of the chunk once,
    per channel in file order with its log time -- also for channels that several kinds of
    buffer feed (Recorder.call's joined records and the single calls), over several chunks."""
    run.record(tmp_path / "one", combined=True, chunk_bytes=16 * 1024, flush_s=1e9)
    run.record(tmp_path / "four", chunk_bytes=16 * 1024, flush_s=1e9)
    for name in ("one", "four"):
        chunks, n = 0, 0
        with (tmp_path / name / f"{name}.mcap").open("rb") as f:
            records = list(StreamReader(f, skip_magic=False, emit_chunks=True).records)
        for k, rec in enumerate(records):
            if not isinstance(rec, Chunk):
                continue
            data = zstandard.ZstdDecompressor().decompress(rec.data, max_output_size=rec.uncompressed_size)
            want: dict[int, list[tuple[int, int]]] = {}
            pos = 0
            while pos < len(data):
                op, length = struct.unpack_from("<BQ", data, pos)
                if op == Opcode.MESSAGE:
                    cid, _, log_time = struct.unpack_from("<HIQ", data, pos + 9)
                    want.setdefault(cid, []).append((log_time, pos))
                pos += 9 + length
            got = {}
            for r in records[k + 1 :]:
                if not isinstance(r, MessageIndex):
                    break
                got[r.channel_id] = list(r.records)
            assert got == want
            chunks, n = chunks + 1, n + sum(map(len, want.values()))
        assert chunks > 3 and n > 10 * run.steps


def test_a_layout_that_disagrees_with_rosbags_is_written_by_rosbags(bag: tuple[Path, Recorder], monkeypatch) -> None:
    """The fallback: a fast layout whose self-check fails warns, and from then on every call the
    recorder makes (``stamped``) is serialised by rosbags -- the bytes rosbags makes."""
    rec = bag[1]
    for group in (rec._g_est, *rec._g_cmd.values()):  # noqa: SLF001 - checks the recorder's packers against each other
        cls = type(group)
        values = [float(v) for v in range(1, 1 + sum(len(lay.leaves) - 2 for lay in group._layouts))]  # noqa: SLF001 - checks the recorder's packers against each other
        with monkeypatch.context() as m:
            m.setattr(cls, "_slow_record", lambda self, values, i: b"not what the template makes")
            with pytest.warns(UserWarning, match="disagrees with rosbags"):
                broken = cls([(cid, lay) for (cid, _), lay in zip(group.records.records, group._layouts, strict=True)])  # noqa: SLF001 - checks the recorder's packers against each other
        assert broken.pack == broken._slow
        made_by = []
        real_slow = cls._slow
        with monkeypatch.context() as m:
            m.setattr(cls, "_slow", lambda self, *v, log=made_by, slow=real_slow: log.append(1) or slow(self, *v))
            out = broken.stamped(2_000_000_001, 2, 1, *values)
        assert made_by, "rosbags serialised the call"
        assert bytes(out) == bytes(group.stamped(2_000_000_001, 2, 1, *values))


def test_fast_layouts_match_rosbags(bag: tuple[Path, Recorder]) -> None:
    """Every message group (fixed and keyed) passed its self-check and agrees with rosbags'
    serializer, record headers included, on random values."""
    rec = bag[1]
    groups = [rec._g_est, rec._g_imu, rec._g_sp]  # noqa: SLF001 - checks the recorder's packers against each other
    for cache in (rec._g_truth, rec._g_cmd):  # noqa: SLF001 - checks the recorder's packers against each other
        assert cache, "keyed layouts were used by the run"
        groups += cache.values()
    rng = np.random.default_rng(1)
    for group in groups:
        assert group.pack == group._fast  # noqa: SLF001 - checks the recorder's packers against each other
        values = []
        for lay in group._layouts:  # noqa: SLF001 - checks the recorder's packers against each other
            ns = int(rng.integers(0, 2**62))
            values += [ns, ns]
            for char, _ in lay.leaves:
                values.append(
                    bool(rng.integers(0, 2))
                    if char == "?"
                    else int(rng.integers(0, 2))
                    if char in "bBhHiIqQ"
                    else float(rng.normal())
                )
        assert bytes(group._fast(*values)) == group._slow(*values), group._layouts[0].msgtype  # noqa: SLF001 - checks the recorder's packers against each other


def test_empty_recording_has_run_info_at_zero(tmp_path: Path) -> None:
    with Recorder(tmp_path / "empty", {"seed": np.int64(3), "path": Path("/x"), "gains": {"a": np.float64(1.5)}}):
        pass
    r = load_recording(tmp_path / "empty")
    assert r.run_info == {"seed": 3, "path": "/x", "gains": {"a": 1.5}}
    assert r.topics["/tmdc/run_info"] == 1 and sum(r.topics.values()) == 1
    assert r.truth["p"].shape == (0, 3) and r.estimate["rpy"].shape == (0, 3) and r.command["preset"] == []
    assert r.duration == 0.0


def test_run_info_at_first_stamp(run: Run, tmp_path: Path) -> None:
    with Recorder(tmp_path / "late", {"k": 1}) as rec:
        rec.estimate(run.estimate[100])
    from rosbags.highlevel import AnyReader

    with AnyReader([tmp_path / "late"]) as reader:
        stamps = {c.topic: ts for c, ts, _ in reader.messages()}
    assert stamps["/tmdc/run_info"] == stamps["/estimate/odom"] == round(run.t[100] * 1e9)


def test_recorder_refuses_existing_path_and_bad_time(tmp_path: Path) -> None:
    (tmp_path / "taken").mkdir()
    (tmp_path / "taken" / "keep.txt").write_text("x")
    with pytest.raises(RecorderError, match="taken: already exists"):
        Recorder(tmp_path / "taken", {})
    assert [p.name for p in (tmp_path / "taken").iterdir()] == ["keep.txt"]
    with pytest.raises(RecorderError, match="t=-0.5"), Recorder(tmp_path / "neg", {}) as rec:
        rec.imu(0.0, (0, 0, 9.81), (0, 0, 0))
        rec.imu(-0.5, (0, 0, 9.81), (0, 0, 0))
    assert load_recording(tmp_path / "neg").imu["t"].tolist() == [0.0]
    rec.close()  # idempotent
    with pytest.raises(RecorderError, match="closed"):
        rec.imu(1.0, (0, 0, 9.81), (0, 0, 0))


def test_specific_force_at_rest_and_tilted() -> None:
    np.testing.assert_allclose(specific_force_body((0, 0, 0), (1, 0, 0, 0)), (0, 0, 9.81))
    q = euler_to_quat(0.0, 0.0, np.pi / 2)  # yawed: gravity still along body z
    np.testing.assert_allclose(specific_force_body((1.0, 0, 0), q), (0, -1.0, 9.81), atol=1e-12)


def test_topics_table_is_complete() -> None:
    md = topics_markdown()
    assert all(f"`{name}`" in md and f"`{info.msgtype}`" in md for name, info in TOPICS.items())
    assert "WORLD" in TOPICS["/truth/odom"].description and "REP-105" in TOPICS["/estimate/odom"].description
