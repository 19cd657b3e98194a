"""Bad files: one clear line naming the file and the problem, never a traceback or a partial log."""

from __future__ import annotations

import os
import shutil
import sqlite3
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

from tmdc_console.logio import LogError, load_log

from . import writers as W
from .flights import Flight

FLIGHT = Flight(duration=12.0, t_grasp=8.0, t_push=9.0, t_move=(9.5, 10.0), t_land=(10.0, 11.5))


@pytest.fixture(scope="module")
def good(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    tmp = tmp_path_factory.mktemp("good")
    ts, ts1 = W.typestore(), W.typestore(True)
    m = W.mavros_messages(FLIGHT, ts)
    return {
        "mcap": W.write_ros2(tmp / "mcap", m, ts),
        "db3": W.write_ros2(tmp / "db3", m, ts, "sqlite3"),
        "bag": W.write_ros1(tmp / "f.bag", W.mavros_messages(FLIGHT, ts1, ros1=True), ts1),
        "ulg": W.write_ulog(tmp / "f.ulg", FLIGHT)[0],
    }


def _bytes(tmp: Path, name: str, data: bytes) -> Path:
    p = tmp / name
    p.write_bytes(data)
    return p


def _cut(src: Path, tmp: Path, name: str, frac: float) -> Path:
    data = src.read_bytes()
    return _bytes(tmp, name, data[: int(len(data) * frac)])


def _expect(path: Path, *words: str) -> str:
    with pytest.raises(LogError) as err:
        load_log(path)
    msg = str(err.value)
    assert msg.startswith(str(path)), msg
    assert "\n" not in msg
    for w in words:
        assert w in msg, msg
    return msg


RANDOM = np.random.default_rng(7).bytes(4096)


@pytest.mark.parametrize(
    "name,data,words",
    [
        ("empty.bag", b"", ("empty",)),
        ("empty.mcap", b"", ("empty",)),
        ("empty.db3", b"", ("empty",)),
        ("empty.ulg", b"", ("empty",)),
        ("random.bag", RANDOM, ("not a ROS 1 bag",)),
        ("random.mcap", RANDOM, ("not an MCAP file",)),
        ("random.db3", RANDOM, ("not an SQLite",)),
        ("random.ulg", RANDOM, ("not a PX4 ULog",)),
        ("notes.txt", b"hello", ("unknown log format",)),
    ],
)
def test_empty_and_random_files(tmp_path: Path, name: str, data: bytes, words: tuple[str, ...]) -> None:
    _expect(_bytes(tmp_path, name, data), *words)


def test_missing_path(tmp_path: Path) -> None:
    _expect(tmp_path / "nope.bag", "does not exist")


def test_truncated_files(good: dict[str, Path], tmp_path: Path) -> None:
    mcap = next(good["mcap"].glob("*.mcap"))
    _expect(_cut(mcap, tmp_path, "cut.mcap", 0.5), "truncated or unfinished MCAP")
    _expect(_cut(good["bag"], tmp_path, "cut.bag", 0.5), "ROS 1 bag")
    _expect(_cut(good["ulg"], tmp_path, "cut.ulg", 0.5), "truncated ULog")
    db = next(good["db3"].glob("*.db3"))
    msg = _expect(_cut(db, tmp_path, "cut.db3", 0.5))
    assert "SQLite" in msg or "database" in msg or "damaged" in msg


def test_truncated_ulog_can_be_read_on_request(good: dict[str, Path], tmp_path: Path) -> None:
    cut = _cut(good["ulg"], tmp_path, "cut.ulg", 0.7)
    log = load_log(cut, allow_truncated=True)
    assert any("truncated" in n for n in log.notes), "the result says it is partial"


def test_folder_without_metadata(good: dict[str, Path], tmp_path: Path) -> None:
    folder = Path(shutil.copytree(good["mcap"], tmp_path / "nometa"))
    (folder / "metadata.yaml").unlink()
    _expect(folder, "without metadata.yaml")
    empty = tmp_path / "empty_dir"
    empty.mkdir()
    _expect(empty, "without metadata.yaml", "empty folder")


def test_half_written_bags(tmp_path: Path) -> None:
    """Writers killed before close(): each format's leftovers are refused, by name."""
    script = f"""
import os, sys
sys.path.insert(0, {str(Path(__file__).resolve().parents[2])!r})
from pathlib import Path
from rosbags.rosbag2 import Writer, StoragePlugin
from rosbags.rosbag1 import Writer as Writer1
from tests.logio import writers as W
from tests.logio.flights import Flight
f = Flight(duration=12.0, t_grasp=8.0, t_push=9.0, t_move=(9.5, 10.0), t_land=(10.0, 11.5))
out = Path(sys.argv[1])
for kind in ("mcap", "sqlite3"):
    ts = W.typestore()
    w = Writer(out / kind, version=9, storage_plugin=StoragePlugin.MCAP if kind == "mcap" else StoragePlugin.SQLITE3)
    w.open()
    msgs = W.mavros_messages(f, ts)
    conns = {{t: w.add_connection(t, ty, typestore=ts) for t, ty, _ in msgs}}
    for t, ty, items in msgs:
        for ns, m in items:
            w.write(conns[t], ns, ts.serialize_cdr(m, ty))
ts1 = W.typestore(True)
w1 = Writer1(out / "half.bag")
w1.open()
msgs = W.mavros_messages(f, ts1, ros1=True)
conns = {{t: w1.add_connection(t, ty, typestore=ts1) for t, ty, _ in msgs}}
for t, ty, items in msgs:
    for ns, m in items:
        w1.write(conns[t], ns, ts1.serialize_ros1(m, ty))
os._exit(0)  # killed: nothing closed
"""
    subprocess.run([sys.executable, "-c", script, str(tmp_path)], check=True)
    _expect(tmp_path / "mcap", "without metadata.yaml")
    _expect(next((tmp_path / "mcap").glob("*.mcap")), "truncated or unfinished MCAP")
    _expect(tmp_path / "sqlite3", "without metadata.yaml")
    db = next((tmp_path / "sqlite3").glob("*.db3"))
    msg = _expect(db)
    assert "half-written" in msg or "no messages" in msg
    _expect(tmp_path / "half.bag", "half-written ROS 1 bag")


def _bag_with(
    tmp: Path, name: str, topics: dict[str, tuple[str, str | None]], storage: StoragePlugin = StoragePlugin.MCAP
) -> Path:
    """A bag of zero-filled messages: topic -> (type, custom definition or None)."""
    ts = get_typestore(Stores.ROS2_HUMBLE)
    for ty, text in topics.values():
        if text:
            ts.register(get_types_from_msg(text, ty))
    w = Writer(tmp / name, version=9, storage_plugin=storage)
    w.open()
    try:
        for topic, (ty, _) in topics.items():
            c = w.add_connection(topic, ty, typestore=ts)
            msg = _zero(ts, ty)
            for k in range(5):
                w.write(c, 1_000_000_000 + k * 10_000_000, ts.serialize_cdr(msg, ty))
    finally:
        w.close()
    return tmp / name


def _zero(ts, ty: str):
    cls = ts.types[ty]
    _, fields = ts.fielddefs[ty]
    vals = []
    for _, (node, spec) in fields:
        if node == 1:
            vals.append("" if spec[0] == "string" else (False if spec[0] == "bool" else 0))
        elif node == 2:
            vals.append(_zero(ts, spec))
        else:
            vals.append(np.zeros(spec[1] if node == 3 else 0, dtype=np.float64))
    return cls(*vals)


def test_bag_without_pose_or_imu(tmp_path: Path) -> None:
    bag = _bag_with(tmp_path, "strings", {"/chatter": ("std_msgs/msg/String", None), "/battery": ("std_msgs/msg/Float32", None)})
    _expect(bag, "no pose or IMU topic", "/chatter")


def test_unknown_types_are_reported_by_name(tmp_path: Path) -> None:
    """A db3 written without definitions (older rosbag2): a type rosbags and we do not know is named."""
    text = "float64 x\nfloat64 y\n"
    bag = _bag_with(
        tmp_path,
        "old",
        {"/dji_sdk/secret": ("dji_sdk/msg/Secret", text), "/mavros/imu/data": ("sensor_msgs/msg/Imu", None)},
        StoragePlugin.SQLITE3,
    )
    db = next(bag.glob("*.db3"))
    with sqlite3.connect(db) as con:
        con.execute("DELETE FROM message_definitions")
        con.execute("UPDATE topics SET type_description_hash = ''")
    msg = _expect(bag, "no pose topic", "no definition for message type(s) dji_sdk/msg/Secret (/dji_sdk/secret)")
    log = None
    try:
        log = load_log(bag, require=())
    except LogError:
        pass
    assert log is not None
    assert any("dji_sdk/msg/Secret (/dji_sdk/secret)" in n for n in log.notes), log.notes
    assert msg


def test_cli_prints_one_line_and_exits_2(tmp_path: Path) -> None:
    bad = _bytes(tmp_path, "junk.mcap", RANDOM)
    env = dict(os.environ)
    proc = subprocess.run(
        [sys.executable, "-m", "tmdc_console.cli", "logs", "info", str(bad)], capture_output=True, text=True, env=env
    )
    assert proc.returncode == 2
    assert proc.stderr.strip().count("\n") == 0 and str(bad) in proc.stderr and "Traceback" not in proc.stderr


def test_failed_report_leaves_nothing(tmp_path: Path, good: dict[str, Path], monkeypatch: pytest.MonkeyPatch) -> None:
    from tmdc_console.logio import report

    log = load_log(good["mcap"])
    out = tmp_path / "rep"

    def boom(*_a, **_k):
        raise RuntimeError("disk full")

    monkeypatch.setattr(report, "plot_run", boom)
    with pytest.raises(RuntimeError):
        report.write_report(log, out)
    assert not out.exists() and not list(tmp_path.glob(".rep-*")), "no partial report"
