"""Decompression bombs: a few MB on disk, 2 GiB of zeros inflated. Each is refused with one line
naming the file, and neither the importing process's memory nor the console's other requests
depend on it. Memory is the peak resident size of this (the parent) process (ru_maxrss)."""

from __future__ import annotations

import os
import resource
import threading
import time
from pathlib import Path

import pytest

from tests.server.clients import local_client
from tests.server.conftest import wait_for
from tmdc_console.assembly import ConsoleConfig, create_app
from tmdc_console.isolated import ChildFailed, ChildLimits, run_isolated
from tmdc_console.logio import LogError, load_log
from tmdc_console.recording.catalogue import recover_at_start
from tmdc_console.recording.mcapscan import scan
from tmdc_console.recording.recovery import recover

from . import bombs as B
from . import writers as W
from .flights import Flight

BOMB = 2 * B.GIB  # bytes of zeros each bomb inflates to
GROWTH = 200 * B.MIB  # bytes: the most this process's peak memory may grow by, reading one
FLIGHT = Flight(duration=12.0, t_grasp=8.0, t_push=9.0, t_move=(9.5, 10.0), t_land=(10.0, 11.5))


def peak_bytes() -> int:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024  # Linux: KiB


@pytest.fixture(scope="module")
def payloads() -> dict[str, bytes]:
    """2 GiB of zeros per compression; checked to be that (counted in a stream)."""
    out = {c: B.zeros(c, BOMB) for c in ("zstd", "lz4", "bz2")}
    for c, data in out.items():
        assert len(data) < 10 * B.MIB and B.inflated_size(data, c) >= BOMB, c
    return out


@pytest.fixture(scope="module")
def good(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A good MCAP bag, read once so that the readers' own imports are in the baseline."""
    ts = W.typestore()
    path = W.write_ros2(tmp_path_factory.mktemp("good") / "flight", W.mavros_messages(FLIGHT, ts), ts)
    load_log(path)
    return path


def _refused(path: Path, *words: str) -> str:
    before = peak_bytes()
    with pytest.raises(LogError) as err:
        load_log(path)
    grew = peak_bytes() - before
    msg = str(err.value)
    assert msg.startswith(str(path)) and "\n" not in msg, msg
    for w in words:
        assert w in msg, msg
    assert grew < GROWTH, f"peak memory grew by {grew / B.MIB:.0f} MiB reading a {BOMB / B.GIB:.0f} GiB bomb"
    return msg


@pytest.mark.parametrize("compression", ["zstd", "lz4"])
@pytest.mark.parametrize("declared,words", [(1000, ("inflates past the 1,000 bytes",)), (4 * B.GIB, ("declares", "limit"))])
def test_mcap_bomb_is_refused_by_name(
    tmp_path: Path, payloads: dict[str, bytes], good: Path, compression: str, declared: int, words: tuple[str, ...]
) -> None:
    bomb = B.mcap_with_chunks(tmp_path / f"{compression}.mcap", compression, [(payloads[compression], declared)])
    assert bomb.stat().st_size < 10 * B.MIB
    _refused(bomb, compression, *words)


@pytest.mark.parametrize(
    "compression,declared,words",
    [
        ("bz2", None, ("inflates past",)),
        ("lz4", None, ("inflates past",)),
        ("bz2", 0xFFFF_FFF0, ("declares", "limit")),
    ],
)
def test_ros1_bomb_is_refused_by_name(
    tmp_path: Path, payloads: dict[str, bytes], good: Path, compression: str, declared: int | None, words: tuple[str, ...]
) -> None:
    bomb = B.ros1_bomb(tmp_path / f"{compression}.bag", compression, payloads[compression], declared)
    _refused(bomb, compression, *words)


def test_unfinished_recording_with_a_bomb_chunk_recovers_without_it(tmp_path: Path, payloads: dict[str, bytes]) -> None:
    """Recovery inflates the last chunk of an unfinished MCAP: a bomb there is dropped, not inflated;
    at console start it runs in a child process."""
    rec = tmp_path / "logs" / "run1" / "recording"
    rec.mkdir(parents=True)
    whole = B.mcap_with_chunks(tmp_path / "whole.mcap", "zstd", [(payloads["zstd"], 1000)])
    with whole.open("rb") as fh:
        end = scan(fh).valid_end  # the data section: a recorder killed before its summary
    (rec / "recording.mcap").write_bytes(whole.read_bytes()[:end])
    before = peak_bytes()
    done = recover_at_start(tmp_path / "logs", ChildLimits(memory_bytes=1024 * B.MIB, wall_s=120))
    assert [r.messages for r in done] == [0], "the bomb chunk is dropped as one that does not check out"
    again = B.mcap_with_chunks(tmp_path / "again.mcap", "lz4", [(payloads["lz4"], 1000)])
    with again.open("rb") as fh:
        end = scan(fh).valid_end
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(again.read_bytes()[:end])
    assert recover(cut).messages == 0  # in this process: bounded all the same
    assert peak_bytes() - before < GROWTH


def _eat(n: int) -> int:
    return len(bytearray(n))


def test_child_limits_name_the_file_and_the_limit() -> None:
    with pytest.raises(ChildFailed, match=r"^a.bag: not read within the 0.5 s time limit"):
        run_isolated(time.sleep, 600, what="a.bag", limits=ChildLimits(wall_s=0.5))
    with pytest.raises(ChildFailed, match=r"^b.bag: needs more than the 512 MiB memory limit"):
        run_isolated(_eat, 4 * B.GIB, what="b.bag", limits=ChildLimits(memory_bytes=512 * B.MIB))
    with pytest.raises(ChildFailed, match=r"^c.bag: its reader died \(exit status 3\) under the 512 MiB memory limit"):
        run_isolated(os._exit, 3, what="c.bag", limits=ChildLimits(memory_bytes=512 * B.MIB))
    assert run_isolated(_eat, 1000, what="d.bag") == 1000, "and the next child works"


def test_console_answers_kill_while_a_bomb_is_imported(tmp_path: Path, payloads: dict[str, bytes], good: Path) -> None:
    """A log that takes long to read (legal-sized chunks of zeros rosbags walks byte by byte) and
    a memory bomb, through the REST API: KILL answers while the first is read, each import fails
    naming the file (and the time limit), memory stays, and a good log imports afterwards."""
    logs = tmp_path / "logs"
    logs.mkdir()
    chunk = 128 * B.MIB
    slow = B.mcap_with_chunks(logs / "slow.mcap", "zstd", [(B.zeros("zstd", chunk), chunk)] * 8)
    B.mcap_with_chunks(logs / "bomb.mcap", "zstd", [(payloads["zstd"], 1000)])
    W.write_ros2(logs / "good", W.mavros_messages(FLIGHT, W.typestore()), W.typestore())
    limits = ChildLimits(memory_bytes=2048 * B.MIB, wall_s=5.0)
    cfg = ConsoleConfig(speed=4.0, logs_dir=logs, profiles_dir=tmp_path / "profiles", ui=False, import_limits=limits)
    with local_client(create_app(cfg)) as client:
        session = client.app.state.session
        before = peak_bytes()  # the console running
        answers: dict[str, object] = {}
        reader = threading.Thread(
            target=lambda: answers.setdefault("slow", client.post("/api/logs/overlay", json={"path": "slow.mcap"}))
        )
        reader.start()
        try:
            wait_for(lambda: session.compare.importing == str(slow))
            kill = client.post("/api/flight/kill")
            still_reading = session.compare.importing == str(slow)
        finally:
            reader.join(300)
        assert kill.status_code == 200 and kill.json()["motors"] == "off"
        assert still_reading, "KILL answered while the import was running"
        r = answers["slow"]
        assert r.status_code == 422 and "slow.mcap" in r.text and "5 s time limit" in r.text, r.text
        r = client.post("/api/logs/overlay", json={"path": "bomb.mcap"})
        assert r.status_code == 422 and "bomb.mcap" in r.text and "inflates past" in r.text, r.text
        r = client.post("/api/logs/overlay", json={"path": "good"})
        assert r.status_code == 200, r.text
        assert client.get("/api/logs/overlay").json()["name"] == "good"
        assert peak_bytes() - before < GROWTH


def test_kept_reference_bomb_is_refused_by_name(tmp_path: Path) -> None:
    """A kept A/B reference (what the Logs tab and /api/references/active load) is a zip of
    arrays: one that declares more than the limit uncompressed is refused before it is inflated."""
    import json
    import zipfile

    import numpy as np

    from tmdc_console.live.references import MAX_REFERENCE_BYTES, ReferenceStore

    folder = tmp_path / "references"
    folder.mkdir()
    n = 4 * MAX_REFERENCE_BYTES
    with zipfile.ZipFile(folder / "bomb.npz", "w", zipfile.ZIP_DEFLATED) as zf, zf.open("t.npy", "w", force_zip64=True) as fh:
        np.lib.format.write_array_header_1_0(fh, {"descr": "<f8", "fortran_order": False, "shape": (n // 8,)})
        for _ in range(n // (16 * B.MIB)):
            fh.write(bytes(16 * B.MIB))
    (folder / "bomb.json").write_text(json.dumps({"name": "bomb", "kind": "flight", "meta": {}, "metrics": {}}))
    assert (folder / "bomb.npz").stat().st_size < B.MIB
    before = peak_bytes()
    with pytest.raises(ValueError, match=r"bomb\.npz: its arrays declare .* over the .* byte limit"):
        ReferenceStore(folder).load("bomb")
    assert peak_bytes() - before < GROWTH
