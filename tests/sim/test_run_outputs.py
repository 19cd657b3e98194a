"""A headless run's files: the recording (read back with plain rosbags), metrics.json, plots."""

import json
from pathlib import Path

from rosbags.highlevel import AnyReader

from tmdc_console.cli import main as cli
from tmdc_console.recording import TOPICS, load_recording

PER_CALL = [t for t in TOPICS if t not in ("/tmdc/run_info", "/imu", "/tmdc/events", "/rosout", "/tmdc/gains", "/tmdc/model")]


def test_a_run_records_every_topic_with_the_right_counts_and_rosbags_reads_it(tmp_path):
    out = tmp_path / "run"
    rc = cli(["run", "hover_push", "--controller", "tmdc", "--seed", "2", "--out", str(out), "--quiet"])
    assert rc == 0
    doc = json.loads((out / "metrics.json").read_text())
    assert doc["provenance"]["seed"] == 2 and doc["provenance"]["controller"] == "tmdc"
    assert doc["provenance"]["scenario"]["name"] == "hover_push" and doc["provenance"]["git_commit"]
    assert (out / "run.png").stat().st_size > 20_000
    # plain rosbags with its default typestore: the project types decode from the bag itself
    counts: dict[str, int] = {}
    with AnyReader([out / "recording"]) as reader:
        for conn, _, raw in reader.messages():
            msg = reader.deserialize(raw, conn.msgtype)
            counts[conn.topic] = counts.get(conn.topic, 0) + 1
            if conn.topic == "/tmdc/command":
                assert 0.0 <= msg.thrust <= 100.0 and msg.preset == "tmdc"
        types = {c.topic: c.msgtype for c in reader.connections}
    assert set(counts) == set(TOPICS)
    assert all(types[t] == TOPICS[t].msgtype for t in TOPICS)
    calls = counts["/tmdc/command"]
    duration = doc["metrics"]["duration_s"]
    assert calls == pure_rate(duration, 80.0)  # one sample per controller call at 80 Hz
    assert all(counts[t] == calls for t in PER_CALL)
    assert abs(counts["/imu"] - duration * 80.0) <= 2
    assert counts["/tmdc/events"] == 1 and counts["/tmdc/run_info"] == 1 and counts["/tmdc/gains"] >= 1
    assert counts["/tmdc/model"] == 1  # the vehicle drawn once, at the start
    rec = load_recording(out / "recording")
    assert rec.events[0][1] == "push"


def pure_rate(duration: float, hz: float) -> int:
    return int(round(duration * hz)) + 1


def test_cli_refuses_bad_files_with_one_line_naming_file_and_key(tmp_path, capsys):
    bad = tmp_path / "bad.yaml"
    bad.write_text("name: x\nphases:\n  - hover: {z: 0.5}\nevents:\n  - at: 1\n    explode: {}\n")
    assert cli(["run", str(bad), "--quiet"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "bad.yaml" in err[0] and "events[0]" in err[0] and "unknown event 'explode'" in err[0]
    veh = tmp_path / "v.yaml"
    veh.write_text(Path("sim/vehicles/paper_quad.yaml").read_text().replace("mass: 2.5", "mass: -2.5"))
    assert cli(["run", "hover_gripper", "--vehicle", str(veh), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "v.yaml" in err and "airframe.mass" in err and "greater than 0" in err
