"""PUT /api/link opens serial devices only: a link string reaches no other file, and its errors
say nothing about other paths or whether they exist. Every string gets an answer (never a 500)."""

from __future__ import annotations

import os

import pytest

from tests.hil.conftest import procs, pty_pair  # noqa: F401 - socat's pty pair and its teardown
from tmdc_console.assembly import ConsoleConfig, create_app

from .clients import local_client


@pytest.fixture(scope="module")
def console(tmp_path_factory):
    root = tmp_path_factory.mktemp("link_paths")
    cfg = ConsoleConfig(speed=4.0, logs_dir=root / "logs", profiles_dir=root / "profiles", ui=False, record=False)
    with local_client(create_app(cfg)) as c:
        yield c


def _refused(console, link: str) -> str:
    r = console.put("/api/link", json={"link": link})
    assert r.status_code == 422, (link, r.status_code, r.text)
    detail = r.json()["detail"][0]
    assert detail["loc"] == ["body", "link"], detail
    assert console.get("/api/session").json()["plant"] == "simulation"  # nothing was switched
    return detail["msg"]


def test_a_serial_link_opens_only_character_devices_under_dev(console, tmp_path):
    (tmp_path / "to_passwd").symlink_to("/etc/passwd")
    (tmp_path / "to_nothing").symlink_to(tmp_path / "missing")
    os.mkfifo(tmp_path / "fifo")
    links = [
        "/dev/../etc/passwd",
        "/dev/../etc/no-such-file",
        "/dev/../etc",
        "/etc/passwd,921600",
        "serial:/etc/passwd",
        "serial:/dev/../etc/shadow:57600",
        "/dev/no-such-tty",
        str(tmp_path / "to_passwd"),
        str(tmp_path / "to_nothing"),
        str(tmp_path / "fifo"),
    ]
    msgs = {link: _refused(console, link) for link in links}
    assert len(set(msgs.values())) == 1, msgs  # one answer: whether a file exists is not told
    msg = next(iter(msgs.values()))
    assert "character device under /dev" in msg
    for word in ("passwd", "shadow", "etc", str(tmp_path), "missing", "No such file"):
        assert word not in msg, (word, msg)


@pytest.mark.parametrize(
    "link",
    [
        "a" * 256,
        "/" + "a" * 255,
        "/dev/" + "a" * 251,
        "serial:/dev/" + "b" * 244,
        "udpin:" + "a" * 248 + ":1",
        "udpout:" + "a.b" * 78 + "cdefghijk:14540",
        "tcp:" + "x" * 246 + ":99999",
        "udpin:127.0.0.1:" + "9" * 240,
        "/dev/tty\x00" + "a" * 247,
        "COM" + "9" * 253,
        "é" * 256,
    ],
    ids=lambda s: repr(s[:12]),
)
def test_any_link_string_gets_a_422_with_a_reason(console, link):
    assert len(link) == 256
    msg = _refused(console, link)
    assert 10 < len(msg) < 400 and "Traceback" not in msg


def test_a_serial_pty_still_opens_by_its_link_its_device_and_as_serial_url(console, pty_pair):  # noqa: F811
    a, _b = pty_pair
    dev = os.path.realpath(a)
    assert dev.startswith("/dev/pts/")
    try:
        for link in (a, f"{a},921600", dev, f"serial:{dev}:921600"):
            r = console.put("/api/link", json={"link": link})
            assert r.status_code == 200 and r.json()["plant"] == "mavlink", (link, r.text)
            assert console.put("/api/link", json={"link": None}).json()["plant"] == "simulation"
    finally:
        console.put("/api/link", json={"link": None})
