"""Anything that is not a complete TMDC recording gives RecordingError naming the file."""

from __future__ import annotations

import shutil
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import Stores, get_typestore

from tmdc_console.recording import RecordingError, load_recording

from .synthetic import Run


@pytest.fixture(scope="module")
def good(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("good") / "good"
    Run(40).record(path)
    return path


def _copy(good: Path, tmp: Path) -> Path:
    return Path(shutil.copytree(good, tmp / "copy"))


def _plain_bag(tmp: Path, topics: dict[str, str]) -> Path:
    """A bag written with rosbags alone, std_msgs/String on the given topics."""
    ts = get_typestore(Stores.ROS2_HUMBLE)
    path = tmp / "foreign"
    w = Writer(path, version=9, storage_plugin=StoragePlugin.MCAP)
    w.open()
    try:
        for topic, text in topics.items():
            conn = w.add_connection(topic, "std_msgs/msg/String", typestore=ts)
            w.write(conn, 1000, ts.serialize_cdr(ts.types["std_msgs/msg/String"](text), "std_msgs/msg/String"))
    finally:
        w.close()
    return path


def _file(tmp: Path, name: str, data: bytes) -> Path:
    path = tmp / name
    path.write_bytes(data)
    return path


def _cut(good: Path, tmp: Path, keep: Callable[[int], int]) -> Path:
    data = (good / "good.mcap").read_bytes()
    return _file(tmp, "cut.mcap", data[: keep(len(data))])


def _strip_yaml(good: Path, tmp: Path) -> Path:
    path = _copy(good, tmp)
    (path / "metadata.yaml").unlink()
    return path


def _garbage_yaml(good: Path, tmp: Path) -> Path:
    path = _copy(good, tmp)
    (path / "metadata.yaml").write_text("rosbag2_bagfile_information: [unclosed\n")
    return path


def _no_mcap(good: Path, tmp: Path) -> Path:
    path = _copy(good, tmp)
    (path / "good.mcap").unlink()
    return path


def _empty_dir(good: Path, tmp: Path) -> Path:
    path = tmp / "emptydir"
    path.mkdir()
    return path


CASES: dict[str, tuple[Callable[[Path, Path], Path], str]] = {
    "missing path": (lambda g, t: t / "nope", "does not exist"),
    "empty file": (lambda g, t: _file(t, "empty.mcap", b""), "empty file"),
    "random bytes": (lambda g, t: _file(t, "random.mcap", np.random.default_rng(0).bytes(5000)), "not an MCAP file"),
    "truncated half": (lambda g, t: _cut(g, t, lambda n: n // 2), "truncated or unfinished MCAP"),
    "truncated tail": (lambda g, t: _cut(g, t, lambda n: n - 40), "truncated or unfinished MCAP"),
    "header only": (lambda g, t: _cut(g, t, lambda n: 8), "truncated or unfinished MCAP"),
    "folder without metadata.yaml": (_strip_yaml, "no metadata.yaml"),
    "empty folder": (_empty_dir, "no metadata.yaml"),
    "garbage metadata.yaml": (_garbage_yaml, "cannot be read as a ROS 2 bag"),
    "metadata without its mcap": (_no_mcap, "cannot be read as a ROS 2 bag"),
    "unknown suffix": (lambda g, t: _file(t, "run.txt", b"hello"), "expected a bag folder or a .mcap"),
    "bag without project topics": (lambda g, t: _plain_bag(t, {"/chatter": "hi"}), r"not a TMDC recording.*/chatter"),
    "project topic with a foreign type": (
        lambda g, t: _plain_bag(t, {"/tmdc/run_info": "{}", "/imu": "x"}),
        "topic /imu has type std_msgs/msg/String, expected sensor_msgs/msg/Imu",
    ),
    "run_info not JSON": (lambda g, t: _plain_bag(t, {"/tmdc/run_info": "{oops"}), "/tmdc/run_info is not valid JSON"),
}


@pytest.mark.parametrize("case", list(CASES))
def test_bad_input_gives_recording_error_naming_the_file(good: Path, tmp_path: Path, case: str) -> None:
    make, problem = CASES[case]
    path = make(good, tmp_path)
    with pytest.raises(RecordingError, match=problem) as info:
        load_recording(path)
    err = info.value
    assert type(err) is RecordingError
    assert str(err).startswith(f"{path}: ")
    assert err.__cause__ is None and (err.__context__ is None or err.__suppress_context__)  # no rosbags chain
    assert all("rosbags" not in str(entry.path) for entry in info.traceback)


def test_string_path_and_good_copy_still_load(good: Path, tmp_path: Path) -> None:
    """The fixtures above break copies, not the reader: an intact copy loads, also from a str."""
    rec = load_recording(str(_copy(good, tmp_path)))
    assert rec.topics["/truth/odom"] == 40 and rec.truth["p"].shape == (40, 3)


def test_truncated_mcap_inside_a_bag_folder(good: Path, tmp_path: Path) -> None:
    path = _copy(good, tmp_path)
    mcap = path / "good.mcap"
    mcap.write_bytes(mcap.read_bytes()[:-100])
    with pytest.raises(RecordingError, match=rf"^{path}: good.mcap: truncated or unfinished MCAP"):
        load_recording(path)
