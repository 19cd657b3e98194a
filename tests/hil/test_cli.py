"""``tmdc-console hil``: a dry-run session end to end (recording, tlogs, summary), kill, keygen,
and one-line errors."""

from __future__ import annotations

import json

from tmdc_console.cli import main
from tmdc_console.hil.link import read_tlog
from tmdc_console.hil.profile import load_key
from tmdc_console.recording import load_recording

from .conftest import free_port


def test_fly_dry_run_records_the_session(procs, tmp_path, capsys):
    port = free_port()
    procs.vehicle(f"udpin:127.0.0.1:{port}")
    out = tmp_path / "session"
    rc = main(
        ["hil", "fly", "--link", f"udpout:127.0.0.1:{port}", "--duration", "3", "--out", str(out), "--scenario", "thl_open"]
    )
    text = capsys.readouterr()
    assert rc == 0, text
    assert "dry run" in text.err and "would send" in text.out
    summary = json.loads((out / "summary.json").read_text())
    assert summary["setpoints_sent"] == 0 and summary["would_send"] > 150
    assert summary["status"]["dry_run"] and not summary["status"]["vehicle_armed"]
    rec = load_recording(out / "recording")
    assert rec.run_info["dry_run"] and rec.run_info["kind"] == "offboard" and rec.run_info["scenario"]["name"] == "thl_open"
    assert len(rec.command["t"]) > 150 and len(rec.estimate["t"]) == len(rec.command["t"])
    kinds = {m.get_type() for _, m in read_tlog(out / "session.tlog")}
    assert "ATTITUDE" in kinds and "HEARTBEAT" in kinds and "SET_ATTITUDE_TARGET" not in kinds  # replayable, nothing sent
    assert {m.get_type() for _, m in read_tlog(out / "would_send.tlog")} == {"SET_ATTITUDE_TARGET"}


def test_kill_disarms(procs, capsys):
    port = free_port()
    procs.vehicle(f"udpin:127.0.0.1:{port}")
    assert main(["hil", "kill", "--link", f"udpout:127.0.0.1:{port}", "--timeout", "15"]) == 0
    assert "disarmed" in capsys.readouterr().out


def test_user_errors_are_one_line_exit_2(tmp_path, capsys):
    for argv in (
        ["hil", "fly", "--link", "udpin:nowhere"],
        ["hil", "fly"],
        ["hil", "fly", "--profile", "no_such_profile"],
        ["hil", "watch", "--link", "/dev/no-such-tty"],
        ["hil", "fly", "--link", "udpout:127.0.0.1:9", "--foxglove", "localhost"],  # refused before it connects
    ):
        assert main(argv) == 2, argv
        err = capsys.readouterr().err.strip()
        assert err.startswith("tmdc-console hil: ") and "\n" not in err, err


def test_keygen(tmp_path, capsys):
    key = tmp_path / "k.key"
    assert main(["hil", "keygen", str(key)]) == 0
    assert len(load_key(key)) == 32 and (key.stat().st_mode & 0o777) == 0o600
    assert main(["hil", "keygen", str(key)]) == 2  # never overwritten
    assert main(["hil", "profiles"]) == 0
    assert "udp_loopback" in capsys.readouterr().out
