"""A recording its process never closed is recovered into a valid bag; the live one snapshots.

Real writers killed for real (``os._exit`` / SIGKILL in a child process), real files cut at
every kind of place, read back with rosbags and with the project's reader.
"""

from __future__ import annotations

import io
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from mcap.data_stream import RecordBuilder
from mcap.reader import make_reader
from mcap.records import Message
from rosbags.highlevel import AnyReader

from tmdc_console.cli import main as cli
from tmdc_console.recording import Recorder, RecoveryError, load_recording, recover
from tmdc_console.recording.catalogue import snapshot
from tmdc_console.recording.mcapfile import MESSAGE_HEADER, tail_for
from tmdc_console.recording.mcapscan import scan
from tmdc_console.recording.recovery import is_live

from .synthetic import Run

STEPS = 400  # 5 s at 80 Hz: several chunks of 0.5 s


def record_and_die(path: Path, steps: int, chunk_bytes: int = 32 * 1024) -> None:
    """A child process records ``steps`` samples and is killed (os._exit: no close, no flush)."""
    code = f"""
import os, sys
sys.path.insert(0, {str(Path(__file__).resolve().parents[2])!r})
from tests.recording.synthetic import Run
from tmdc_console.recording import Recorder
run = Run({steps})
rec = Recorder(sys.argv[1], {{"killed": True}}, chunk_bytes={chunk_bytes}, flush_s=1e9)
for i in range({steps}):
    rec.truth(run.truth[i]); rec.estimate(run.estimate[i]); rec.imu(run.t[i], *run.imu[i])
    rec.setpoint(run.t[i], run.setpoint[i]); rec.command(run.command[i], run.preset[i])
os._exit(0)
"""
    subprocess.run([sys.executable, "-c", code, str(path)], check=True)


@pytest.fixture(scope="module")
def run() -> Run:
    return Run(STEPS)


def test_message_records_are_what_the_mcap_package_writes() -> None:
    rb = RecordBuilder()
    Message(channel_id=7, sequence=0, log_time=123456789, publish_time=123456789, data=b"\x00\x01\x00\x00abc").write(rb)
    data = b"\x00\x01\x00\x00abc"
    assert rb.end() == MESSAGE_HEADER.pack(5, 22 + len(data), 7, 0, 123456789, 123456789) + data


def test_a_killed_recording_is_recovered_with_every_closed_chunk(run: Run, tmp_path: Path) -> None:
    path = tmp_path / "killed"
    record_and_die(path, STEPS)
    assert not (path / "metadata.yaml").exists()
    res = recover(path)
    assert not res.was_complete and res.dropped_bytes > 0  # the open chunk was lost, and only that
    rec = load_recording(path)
    n = rec.topics["/truth/odom"]
    assert STEPS - 60 < n < STEPS  # 32 KiB chunks: at most one chunk (~25 samples) is lost
    for topic in ("/estimate/odom", "/setpoint/modes", "/tmdc/diagnostics", "/imu"):
        assert abs(rec.topics[topic] - n) <= 1, topic  # cut at one place, not per topic
    np.testing.assert_array_equal(rec.truth["p"], [s.p for s in run.truth[: len(rec.truth["t"])]])
    assert rec.run_info == {"killed": True}
    assert "recovered" in (path / "metadata.yaml").read_text()
    # a second pass has nothing to do, and a plain MCAP reader reads it with its index
    assert recover(path).was_complete
    with (path / "killed.mcap").open("rb") as fh:
        summary = make_reader(fh).get_summary()
    assert summary is not None and summary.statistics.message_count == sum(rec.topics.values())


@pytest.mark.parametrize("cut", ["mid-chunk", "mid-index", "header-only", "at-chunk-end"])
def test_a_file_cut_anywhere_recovers_to_its_complete_chunks(run: Run, tmp_path: Path, cut: str) -> None:
    good = tmp_path / "good"
    rec = run.record(good)  # a clean recording (the synthetic run's writer)
    assert rec.closed
    data = (good / "good.mcap").read_bytes()
    with io.BytesIO(data) as fh:
        c = scan(fh)
    chunks = c.chunk_indexes
    assert len(chunks) >= 3
    mid = chunks[len(chunks) // 2]
    at = {
        "mid-chunk": mid.chunk_start_offset + mid.chunk_length // 2,
        "mid-index": mid.chunk_start_offset + mid.chunk_length + 5,
        "header-only": chunks[0].chunk_start_offset,
        "at-chunk-end": mid.chunk_start_offset + mid.chunk_length,
    }[cut]
    bad = tmp_path / "cut.mcap"
    bad.write_bytes(data[:at])
    res = recover(bad)
    kept = {
        "mid-chunk": len(chunks) // 2,
        "mid-index": len(chunks) // 2 + 1,
        "header-only": 0,
        "at-chunk-end": len(chunks) // 2 + 1,
    }[cut]
    with AnyReader([bad]) as reader:  # rosbags reads it: end magic, summary, indexes
        stamps = [t for _, t, _ in reader.messages()]
    with io.BytesIO(bad.read_bytes()) as fh:
        assert len(scan(fh).chunk_indexes) == kept
    assert len(stamps) == res.messages
    if kept:
        assert res.messages > 0 and stamps == sorted(stamps)


def test_cli_recovers_and_logs_info_lists_it(run: Run, tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    path = tmp_path / "cli"
    record_and_die(path, 200)
    assert cli(["logs", "recover", str(path)]) == 0
    assert "recovered" in capsys.readouterr().out
    assert cli(["logs", "info", str(path), "--json"]) == 0
    out = capsys.readouterr().out
    doc = json.loads(out[out.index("{") :])
    assert {r["topic"] for r in doc["topics"]} >= {"/truth/odom", "/imu", "/tmdc/command", "/tmdc/run_info"}
    assert any("recovered" in n for n in doc.get("notes", [])), doc.get("notes")
    assert cli(["logs", "recover", str(tmp_path / "nope")]) == 2


def test_a_live_recording_is_left_alone_and_snapshots_as_a_closed_file(run: Run, tmp_path: Path) -> None:
    path = tmp_path / "live"
    rec = Recorder(path, {"live": True}, flush_s=1e9)
    for i in range(200):
        rec.truth(run.truth[i])
        rec.imu(run.t[i], *run.imu[i])
    assert is_live(rec.mcap_path)
    with pytest.raises(RecoveryError, match="still being written"):
        recover(path)
    rec.request_flush()
    rec.truth(run.truth[200])  # the loop's next write closes the open chunk
    snap = snapshot(rec.mcap_path)
    out = tmp_path / "snap.mcap"
    out.write_bytes(b"".join(snap.chunks()))
    assert out.stat().st_size == snap.size
    with AnyReader([out]) as reader:
        counts = {c.topic: c.msgcount for c in reader.connections}
    assert counts["/truth/odom"] == 201 and counts["/imu"] == 200
    for i in range(201, 240):  # the recording goes on and closes normally
        rec.truth(run.truth[i])
    rec.close()
    assert load_recording(path).topics["/truth/odom"] == 240 and not is_live(rec.mcap_path)


def test_the_tail_of_a_complete_scan_closes_an_empty_data_section(tmp_path: Path) -> None:
    with Recorder(tmp_path / "empty", {"k": 1}):
        pass
    with (tmp_path / "empty" / "empty.mcap").open("rb") as fh:
        c = scan(fh)
    assert c.complete and c.message_count == 1
    assert tail_for(c, {}).endswith(b"\x89MCAP0\r\n")
