"""Link profiles and URLs: the shipped files load, bad ones are refused in one line naming the key."""

from __future__ import annotations

import hashlib

import pytest

from tmdc_console.hil.link import NOT_SERIAL, LinkError, LinkUrl, parse_url, serial_device
from tmdc_console.hil.profile import HIL_DIR, ProfileError, load_key, load_profile, profile_from_mapping, resolve_profile


def test_shipped_profiles_load():
    names = sorted(p.stem for p in HIL_DIR.glob("*.yaml"))
    assert {"udp_loopback", "serial", "tcp", "signing_example", "hil_sim_udp"} <= set(names)
    for name in names:
        prof = load_profile(name)
        assert prof.rates.setpoint >= 50 and prof.mavlink == 2
    assert load_profile("hil_sim_udp").hil.sensor_hz == 250
    assert load_profile("signing_example").signing.link_id == 1


@pytest.mark.parametrize(
    ("url", "expect"),
    [
        ("udpin:127.0.0.1:14540", LinkUrl("udpin", "127.0.0.1", 14540)),
        ("udp:0.0.0.0:14550", LinkUrl("udpin", "0.0.0.0", 14550)),
        ("udpout:localhost:14580", LinkUrl("udpout", "localhost", 14580)),
        ("tcp:127.0.0.1:5760", LinkUrl("tcp", "127.0.0.1", 5760)),
        ("tcpin:0.0.0.0:5760", LinkUrl("tcpin", "0.0.0.0", 5760)),
        ("/dev/ttyACM0", LinkUrl("serial", device="/dev/ttyACM0")),
        ("/dev/ttyUSB0,57600", LinkUrl("serial", device="/dev/ttyUSB0", baud=57600)),
        ("serial:/dev/ttyS1:115200", LinkUrl("serial", device="/dev/ttyS1", baud=115200)),
    ],
)
def test_urls(url, expect):
    assert parse_url(url) == expect


@pytest.mark.parametrize(
    "url",
    [
        "udpin:14540",
        "bogus:1.2.3.4:5",
        "tcp:host:port",
        "udpout:h:99999",
        "/dev/ttyS0,fast",
        "",
        "udpin:" + "a" * 64 + ":1",  # a label longer than 63
        "udpout:bad_host:14540",
        "udpout:999.1.1.1:14540",
        "udpin:127.0.0.1:+80",
        "/dev/ttyS0,0",
    ],
)
def test_bad_urls(url):
    with pytest.raises(LinkError):
        parse_url(url)


@pytest.mark.parametrize(
    ("data", "needle"),
    [
        ({"url": "udpin:nope"}, "url"),
        ({"url": "udpin:127.0.0.1:1", "rates": {"setpoint": 20}}, "rates.setpoint"),
        ({"url": "udpin:127.0.0.1:1", "safety": {"thrust_min": 60, "thrust_max": 50}}, "thrust_min"),
        ({"url": "udpin:127.0.0.1:1", "speed": 3}, "speed"),
        ({"url": "udpin:127.0.0.1:1", "dialect": "klingon"}, "dialect"),
        ({"url": "udpin:127.0.0.1:1", "safety": {"geofence": {"x": [1, -1]}}}, "geofence"),
        ({"name": "x"}, "url"),
        ({"url": "udpin:127.0.0.1:1", "peer": "127.0.0.1"}, "peer: peer '127.0.0.1': expected IPv4:PORT"),
        ({"url": "udpin:127.0.0.1:1", "peer": "localhost:14580"}, "expected IPv4:PORT"),
        ({"url": "udpin:127.0.0.1:1", "peer": "127.0.0.1:0"}, "the port must be 1..65535"),
        ({"url": "udpin:127.0.0.1:1", "peer": "127.0.0.1:70000"}, "the port must be 1..65535"),
        ({"url": "udpout:127.0.0.1:1", "peer": "127.0.0.1:14580"}, "only a udpin link has a peer"),
        ({"url": "/dev/ttyACM0", "peer": "127.0.0.1:14580"}, "only a udpin link has a peer"),
    ],
)
def test_bad_profiles_name_the_key(data, needle):
    with pytest.raises(ProfileError) as exc:
        profile_from_mapping(data, "prof.yaml")
    msg = str(exc.value)
    assert msg.startswith("prof.yaml: ") and needle in msg and "\n" not in msg


def test_missing_profile_lists_the_shipped_ones():
    with pytest.raises(ProfileError, match="udp_loopback"):
        load_profile("no_such_profile")


def test_signing_keys(tmp_path):
    raw = bytes(range(32))
    (tmp_path / "raw.key").write_bytes(raw)
    (tmp_path / "hex.key").write_text(raw.hex() + "\n")
    (tmp_path / "pass.key").write_text("correct horse battery staple\n")
    assert load_key(tmp_path / "raw.key") == raw
    assert load_key(tmp_path / "hex.key") == raw
    assert (
        load_key(tmp_path / "pass.key") == hashlib.sha256(b"correct horse battery staple").digest()
    )  # MAVProxy's passphrase hash
    prof_file = tmp_path / "p.yaml"
    prof_file.write_text("url: udpin:127.0.0.1:1\nsigning: {key: hex.key}\n")
    assert load_profile(prof_file).signing_key() == raw  # relative to the profile's folder
    prof_file.write_text("url: udpin:127.0.0.1:1\nsigning: {key: missing.key}\n")
    with pytest.raises(ProfileError, match="signing.key"):
        load_profile(prof_file).signing_key()


def test_url_or_profile():
    assert resolve_profile("udpout:127.0.0.1:9").url == "udpout:127.0.0.1:9"
    assert resolve_profile("udp_loopback", test_hooks=True).test_hooks
    assert resolve_profile("/dev/ttyACM0").url == "/dev/ttyACM0"


def test_a_profile_names_its_peer():
    prof = profile_from_mapping({"url": "udpin:0.0.0.0:14540", "peer": "127.0.0.1:14580"}, "prof.yaml")
    assert prof.peer_addr() == ("127.0.0.1", 14580)
    assert resolve_profile("udpin:0.0.0.0:14540").peer_addr() is None  # the first vehicle heard


def test_a_serial_path_must_be_a_serial_ports_device_under_dev(tmp_path):
    (tmp_path / "to_passwd").symlink_to("/etc/passwd")
    (tmp_path / "to_null").symlink_to("/dev/null")
    # character devices that are not ports: opening /dev/watchdog would arm a hardware reset
    not_ports = ("/dev/null", "/dev/zero", "/dev/watchdog", "/dev/mem", str(tmp_path / "to_null"))
    for dev in ("/dev/../etc/passwd", str(tmp_path / "to_passwd"), "/dev/no-such-tty", str(tmp_path), *not_ports):
        with pytest.raises(LinkError) as exc:
            serial_device(dev)
        assert str(exc.value) == NOT_SERIAL
    assert serial_device("/dev/tty") == "/dev/tty"  # a tty (the test's own terminal device)
