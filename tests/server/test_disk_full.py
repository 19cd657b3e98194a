"""A disk that fills during a recording: the flight goes on, the recording stops cleanly and says
so (session status and alert, the Logs tab's list, the log), and everything recorded before the
fault stays in a closed MCAP that the project's reader, the ``mcap`` library and rosbags read.

Twice: with the recorder's file made to fail as a full disk does (a write past a set size
writes what fits, then raises OSError ENOSPC; truncating the file frees the space again), and,
where this process may mount one, on a real 2 MiB tmpfs.
"""

from __future__ import annotations

import errno
import logging
import os
import subprocess
from pathlib import Path
from typing import Any

import pytest
from mcap.reader import make_reader
from rosbags.highlevel import AnyReader

from tmdc_console.assembly import ConsoleConfig, create_app
from tmdc_console.recording.catalogue import list_recordings
from tmdc_console.recording.reader import load_recording

from .clients import local_client
from .conftest import airborne, wait_for

#: bytes the recording may grow by after the fault is installed before the disk is full
ROOM = 300_000


class FullDisk:
    """A file whose disk holds ``capacity`` bytes of it: a write past that writes what fits and
    raises OSError(ENOSPC), as a full disk does; the rest is the file's own."""

    def __init__(self, fh: Any, capacity: int) -> None:
        self._fh, self.capacity, self.faults = fh, capacity, 0

    def write(self, data: bytes) -> int:
        room = self.capacity - self._fh.tell()
        if len(data) <= room:
            return self._fh.write(data)
        if room > 0:
            self._fh.write(data[:room])
            self._fh.flush()
        self.faults += 1
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    def __getattr__(self, name: str) -> Any:
        return getattr(self._fh, name)


def state(client) -> dict:
    r = client.get("/api/session")
    assert r.status_code == 200
    return r.json()


def assert_readable(folder: Path, until_t: float) -> int:
    """The recording in bag folder ``folder`` reads whole, by our reader, mcap and rosbags, up
    to within 2 s of sim time ``until_t`` (a chunk is half a second of wall time, 2 s at x4); returns its message count."""
    mcap = next(folder.glob("*.mcap"))
    rec = load_recording(folder)
    last = float(rec.truth["t"][-1])
    assert rec.duration > 1.0 and last > until_t - 2.0, (rec.duration, last, until_t)
    with mcap.open("rb") as fh:
        n_mcap = sum(1 for _ in make_reader(fh).iter_messages())
    with AnyReader([folder]) as r:
        n_bags = sum(1 for _ in r.messages())
        assert r.end_time > 1e9 * (until_t - 2.0)
    assert n_mcap == n_bags > 0
    return n_mcap


def check_stopped_cleanly(client, logs_dir: Path, caplog, st: dict) -> None:
    """What a stopped recording must look like everywhere the user looks."""
    session = client.app.state.session
    assert "No space left on device" in st["recording_error"], st
    assert "recording stopped" in st["alert"] and "No space left" in st["alert"], st["alert"]
    folder = Path(st["recording"])
    listed = {r["name"]: r for r in list_recordings(logs_dir)}[folder.parent.name]
    assert listed["complete"] and not listed["live"], listed
    assert "No space left on device" in (listed["stopped_note"] or ""), listed
    assert any("recording stopped" in r.getMessage() and "No space left" in r.getMessage() for r in caplog.records)
    # the flight goes on
    t1 = state(client)["t"]
    after = wait_for(lambda: (lambda s: s if s["t"] > t1 + 1.0 else None)(state(client)))
    assert after["flight"] == "flying" and after["armed"] and after["crash"] is None, after
    assert session.supervisor.alive
    fault_t = next(f["t"] for f in reversed(session.safety.faults) if f["stage"] == "recorder")
    assert_readable(folder, fault_t)
    # the Logs tab's download serves it too
    r = client.get(f"/api/recordings/{folder.parent.name}/download")
    assert r.status_code == 200 and r.content.startswith(b"\x89MCAP0\r\n")


@pytest.fixture(scope="module")
def recording_client(tmp_path_factory):
    root = tmp_path_factory.mktemp("diskfull")
    cfg = ConsoleConfig(speed=4.0, logs_dir=root / "logs", profiles_dir=root / "profiles", ui=False, record=True)
    with local_client(create_app(cfg)) as c:
        yield c, cfg.logs_dir


@pytest.mark.slow
def test_a_disk_that_fills_stops_the_recording_cleanly_and_keeps_what_it_holds(recording_client, caplog):
    client, logs_dir = recording_client
    caplog.set_level(logging.WARNING)
    session = client.app.state.session
    airborne(client)
    disk: list[FullDisk] = []

    def install(s) -> None:  # on the loop thread, between two ticks
        out = s.run.recorder._out  # noqa: SLF001 - the recorder's MCAP file
        disk.append(FullDisk(out._fh, out._fh.tell() + ROOM))  # noqa: SLF001 - fills the recorder's own file
        out._fh = disk[0]  # noqa: SLF001 - fills the recorder's own file

    session.submit(install)
    st = wait_for(lambda: (lambda s: s if s["recording_error"] else None)(state(client)), timeout=60)
    assert disk[0].faults >= 1
    check_stopped_cleanly(client, logs_dir, caplog, st)


def _mount_tmpfs(where: Path, size: str) -> str | None:
    """Mount a tmpfs of ``size`` on ``where``; None, or why it could not be mounted."""
    if os.geteuid() != 0:
        return "mounting a tmpfs needs root"
    r = subprocess.run(["mount", "-t", "tmpfs", "-o", f"size={size}", "tmpfs", str(where)], capture_output=True, text=True)
    return None if r.returncode == 0 else f"mount -t tmpfs refused: {r.stderr.strip() or r.returncode}"


@pytest.mark.slow
def test_a_real_tmpfs_that_fills_stops_the_recording_cleanly(tmp_path, caplog):
    mnt = tmp_path / "small_disk"
    mnt.mkdir()
    why = _mount_tmpfs(mnt, "2m")
    if why:
        pytest.skip(why)
    try:
        caplog.set_level(logging.WARNING)
        logs_dir = mnt / "logs"
        cfg = ConsoleConfig(speed=4.0, logs_dir=logs_dir, profiles_dir=tmp_path / "profiles", ui=False, record=True)
        with local_client(create_app(cfg)) as client:
            airborne(client)
            st = wait_for(lambda: (lambda s: s if s["recording_error"] else None)(state(client)), timeout=240)
            check_stopped_cleanly(client, logs_dir, caplog, st)
    finally:
        subprocess.run(["umount", "-l", str(mnt)], check=False)
