"""A run that dies in the loop still leaves a readable bag holding everything written before."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from tmdc_console.recording import Recorder, RecordingError, load_recording

from .synthetic import Run

STOP = 120  # t = 1.5 s: events at 0.5 and 1.25 s and gains at 0 and 1 s are in


@pytest.fixture(scope="module")
def run() -> Run:
    return Run(200)


@pytest.mark.parametrize("exc", [RuntimeError, KeyboardInterrupt])
def test_exception_in_with_block_keeps_everything_written(run: Run, tmp_path: Path, exc: type[BaseException]) -> None:
    path = tmp_path / "crashed"
    with pytest.raises(exc, match="simulated crash"):
        run.record(path, stop_after=STOP, exc=exc)
    assert (path / "metadata.yaml").is_file()
    r = load_recording(path)
    assert r.topics["/truth/odom"] == r.topics["/tmdc/command"] == r.topics["/setpoint/modes"] == STOP
    assert r.topics["/tmdc/events"] == 2 and r.topics["/tmdc/gains"] == 2
    np.testing.assert_array_equal(r.truth["p"], [s.p for s in run.truth[:STOP]])
    np.testing.assert_array_equal(r.command["thrust"], [c.thrust for c in run.command[:STOP]])
    assert r.estimate["t"][-1] == pytest.approx(run.t[STOP - 1])
    assert r.notes == []


def test_interrupt_inside_a_call_keeps_whole_samples(run: Run, tmp_path: Path) -> None:
    """Ctrl-C can land inside truth(): its three messages are one buffer, so a sample is all in or
    all out, and the reader has nothing to drop."""
    path = tmp_path / "half"
    with pytest.raises(KeyboardInterrupt), Recorder(path, {"k": 1}) as rec:
        for i in range(10):
            rec.truth(run.truth[i])
        append = rec._append  # noqa: SLF001 - interrupts the recorder's own append

        def interrupted(ns: int, records: object, buf: object) -> None:
            raise KeyboardInterrupt  # before the 11th sample is added

        rec._append = interrupted  # noqa: SLF001 - interrupts the recorder's own append
        rec.truth(run.truth[10])
        rec._append = append  # noqa: SLF001 - interrupts the recorder's own append
    r = load_recording(path)
    assert r.topics["/truth/odom"] == r.topics["/truth/accel"] == r.topics["/truth/rotors"] == 10
    np.testing.assert_array_equal(r.truth["p"], [s.p for s in run.truth[:10]])
    assert r.notes == []


KILLED = r"""
import os, sys
import numpy as np
from tmdc_console.recording import Recorder
rec = Recorder(sys.argv[1], {"k": 1})
for i in range(20000):  # many chunks reach the disk
    rec.imu(i / 80, np.array([0.0, 0.0, 9.81]), np.zeros(3))
os._exit(0)  # killed: no close
"""


def test_killed_writer_gives_a_clear_error_naming_the_recovery(tmp_path: Path) -> None:
    path = tmp_path / "killed"
    subprocess.run([sys.executable, "-c", KILLED, str(path)], check=True)
    with pytest.raises(RecordingError, match=r"killed: folder has no metadata.yaml.*never closed.*logs recover"):
        load_recording(path)
    with pytest.raises(RecordingError, match=r"killed.mcap: truncated or unfinished MCAP.*logs recover"):
        load_recording(path / "killed.mcap")
