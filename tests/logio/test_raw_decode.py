"""The raw reader (logio.rawdecode) gives exactly what rosbags' deserialiser gives, falls back to it
for anything it has not checked, and reports damaged messages as rosbags does."""

from __future__ import annotations

import copy
from pathlib import Path

import numpy as np
import pytest
import yaml
from rosbags.rosbag2 import StoragePlugin, Writer

from tmdc_console.logio import LogError, extract, load_log, normalize, rawdecode, rosbag
from tmdc_console.logio.mapping import load_mapping

from . import writers as W
from .flights import Flight

MAPPING = {
    "name": "odd",
    "roles": {
        "rc": [{"topic": "/joy"}],
        "thrust": [
            {
                "topic": "/mavros/setpoint_raw/attitude",
                "fields": {"thrust": "orientation.w"},
                "stamp": "header.stamp.nanosec",
                "stamp_unit": "us",
                "scale": 3.0,
            }
        ],
        "attitude": [{"topic": "/mavros/imu/data", "world": "ned", "body": "frd", "fields": {"quat": "orientation"}}],
    },
}
PX4_XYZW = {  # fixed arrays, an element of one, a quaternion stored x, y, z, w
    "name": "px4x",
    "roles": {
        "pose": [
            {
                "topic": "/fmu/out/vehicle_odometry",
                "world": "ned",
                "body": "frd",
                "fields": {"p": "position", "quat": "q", "v": "velocity"},
                "stamp": "timestamp",
                "stamp_unit": "us",
                "quat_order": "xyzw",
            }
        ],
        "thrust": [{"topic": "/fmu/out/vehicle_attitude_setpoint", "fields": {"thrust": "thrust_body[2]"}, "scale": -100}],
    },
}


@pytest.fixture(scope="module")
def bags(tmp_path_factory: pytest.TempPathFactory) -> dict[str, tuple[Path, Path | None]]:
    tmp = tmp_path_factory.mktemp("raw")
    ts2, ts1 = W.typestore(), W.typestore(ros1=True)
    odd = tmp / "odd.yaml"
    odd.write_text(yaml.safe_dump(MAPPING))
    px4x = tmp / "px4x.yaml"
    px4x.write_text(yaml.safe_dump(PX4_XYZW))
    m2, m1 = W.odd_messages(ts2), W.odd_messages(ts1, ros1=True)
    px = W.px4_messages(Flight(duration=6.0), ts2)
    return {
        "mcap": (W.write_ros2(tmp / "mcap", m2, ts2, "mcap"), None),
        "mcap-mapping": (tmp / "mcap", odd),
        "sqlite3": (W.write_ros2(tmp / "db3", m2, ts2, "sqlite3"), None),
        "ros1": (W.write_ros1(tmp / "odd.bag", m1, ts1), None),
        "ros1-mapping": (tmp / "odd.bag", odd),
        "px4": (W.write_ros2(tmp / "px4", px, ts2, "mcap"), None),
        "px4-xyzw": (tmp / "px4", px4x),
    }


def _read(path: Path, mapping: Path | None, monkeypatch: pytest.MonkeyPatch, raw: bool) -> rosbag.BagContents:
    monkeypatch.setattr(extract, "RAW_DECODE", raw)
    return rosbag.read_bag(path, load_mapping(mapping) if mapping else None)


def _same(a: rosbag.BagContents, b: rosbag.BagContents) -> None:
    assert a.notes == b.notes and a.topics == b.topics and a.start_ns == b.start_ns
    assert list(a.raw) == list(b.raw)
    for role, ra in a.raw.items():
        rb = b.raw[role]
        assert np.array_equal(ra.stamp_ns, rb.stamp_ns) and np.array_equal(ra.log_ns, rb.log_ns), role
        assert list(ra.values) == list(rb.values) and ra.texts == rb.texts, role
        for s, va in ra.values.items():
            vb = rb.values[s]
            assert va.dtype == vb.dtype and va.shape == vb.shape, (role, s)
            assert np.ascontiguousarray(va).tobytes() == np.ascontiguousarray(vb).tobytes(), (role, s)


@pytest.fixture
def bulk(monkeypatch: pytest.MonkeyPatch) -> list[int]:
    """Sizes of the bulk decodes of raw messages."""
    sizes: list[int] = []
    decode = rawdecode.Group.decode

    def spy(self, data, m):
        sizes.append(m)
        return decode(self, data, m)

    monkeypatch.setattr(rawdecode.Group, "decode", spy)
    return sizes


@pytest.mark.parametrize("name", ["mcap", "mcap-mapping", "sqlite3", "ros1", "ros1-mapping", "px4", "px4-xyzw"])
def test_raw_reader_equals_rosbags(bags, name: str, monkeypatch: pytest.MonkeyPatch, bulk: list[int]) -> None:
    path, mapping = bags[name]
    ref = _read(path, mapping, monkeypatch, raw=False)
    assert not bulk
    got = _read(path, mapping, monkeypatch, raw=True)
    assert sum(m for m in bulk if m > 1) > 0.8 * sum(t.count for t in got.topics if t.role), "read raw, in bulk"
    _same(ref, got)


def test_a_layout_that_does_not_check_out_is_left_to_rosbags(bags, monkeypatch: pytest.MonkeyPatch) -> None:
    path, _ = bags["mcap"]
    ref = _read(path, None, monkeypatch, raw=False)
    groups: list[rawdecode.Group] = []
    finish = extract.Extractor.finish

    def spy(self):
        groups.extend(self.layout.groups if self.layout else ())
        return finish(self)

    monkeypatch.setattr(extract.Extractor, "finish", spy)
    monkeypatch.setattr(rawdecode.Layout, "_align", lambda self, p, a: p)  # forget CDR alignment: wrong offsets
    got = _read(path, None, monkeypatch, raw=True)
    assert sum(g.slow for g in groups) >= 5 and sum(g.hot for g in groups) >= 1  # (some frame ids leave no padding)
    _same(ref, got)


def test_consumed_normalisation_equals_the_plain_one(bags, monkeypatch: pytest.MonkeyPatch) -> None:
    """In place, block by block (blocks of 7 rows here) = the plain conversion, to the bit."""
    monkeypatch.setattr(normalize, "_BLOCK", 7)
    for name in ("mcap-mapping", "px4-xyzw"):
        contents = _read(*bags[name], monkeypatch, raw=True)
        raw_a, raw_b = copy.deepcopy(contents.raw), contents.raw
        notes_a: list[str] = []
        notes_b: list[str] = []
        t0a, sa, ea, _ = normalize.normalise(raw_a, notes_a)
        t0b, sb, eb, _ = normalize.normalise(raw_b, notes_b, consume=True)
        assert not raw_b and (t0a, notes_a, ea, list(sa)) == (t0b, notes_b, eb, list(sb))
        for role, a in sa.items():
            b = sb[role]
            assert np.array_equal(a.t, b.t) and list(a.data) == list(b.data), role
            for k, x in a.data.items():
                y = b.data[k]
                assert x.dtype == y.dtype and np.ascontiguousarray(x).tobytes() == np.ascontiguousarray(y).tobytes(), (role, k)


def _damaged_bag(tmp: Path, damage: str) -> Path:
    ts = W.typestore()
    msgs = W.mavros_messages(Flight(duration=4.0), ts)
    topic, ty, items = next(m for m in msgs if m[0] == "/mavros/local_position/pose")
    w = Writer(tmp / damage, version=9, storage_plugin=StoragePlugin.MCAP)
    w.open()
    try:
        c = w.add_connection(topic, ty, typestore=ts)
        for i, (ns, m) in enumerate(items):
            data = bytes(ts.serialize_cdr(m, ty))
            if i == 57 and damage == "string":
                data = data[:12] + (10_000).to_bytes(4, "little") + data[16:]
            elif i == 57 and damage == "terminator":
                data = data[:19] + b"x" + data[20:]  # frame "map": 4 length bytes at 12, "map\0" at 16
            elif i == 57 and damage == "short":
                data = data[:-8]
            elif i == 57 and damage == "long":
                data = data + bytes(8)
            elif i % 10 == 3 and damage == "big-endian":  # valid: rosbags decodes it
                data = bytes(ts.serialize_cdr(m, ty, little_endian=False))
            w.write(c, ns, data)
    finally:
        w.close()
    return tmp / damage


@pytest.mark.parametrize("damage", ["string", "terminator", "short", "long", "big-endian"])
def test_damaged_messages_as_rosbags_reports_them(tmp_path: Path, damage: str, monkeypatch: pytest.MonkeyPatch) -> None:
    bag = _damaged_bag(tmp_path, damage)
    out = {}
    for raw in (False, True):
        monkeypatch.setattr(extract, "RAW_DECODE", raw)
        try:
            log = load_log(bag, detect=False)
            out[raw] = (log.notes, log["pose"].t.tobytes(), log["pose"]["p"].tobytes(), log["pose"]["quat"].tobytes())
        except LogError as exc:
            out[raw] = str(exc)
    assert out[True] == out[False]
    if damage == "big-endian":
        assert not isinstance(out[True], str)
    else:
        assert isinstance(out[True], str) and "message 58" in out[True], out[True]
