"""A PX4 user's MAVSDK-Python script, end to end (``px4_user_script.py``: health, parameters,
arm, AUTO.TAKEOFF, Hold, offboard attitude, return to launch, take-off, land, kill), against
the test vehicle on its own, and against the console's own link: the console connected to the
vehicle as its companion (dry run) through a MAVLink router, the script beside it, then the
console flying the same vehicle itself."""

from __future__ import annotations

import json
import socket
import sys
import time
from pathlib import Path

import pytest

from tests.server.clients import local_client
from tmdc_console.assembly import ConsoleConfig, create_app

from .conftest import free_port

SCRIPT = Path(__file__).with_name("px4_user_script.py")


def run_script(procs, url: str, out: Path, name: str = "script"):
    pr = procs.start([sys.executable, str(SCRIPT), url, str(out), "--grpc-port", str(free_port(socket.SOCK_STREAM))], name)
    pr.p.wait(timeout=240)
    records = json.loads(out.read_text()) if out.exists() else []
    return pr, records


def table(records: list[dict]) -> str:
    return "\n".join(f"{r['t']:6.1f} s  {'ok ' if r['ok'] else 'BAD'}  {r['step']}: {r['result']}" for r in records)


def assert_script_passed(pr, records: list[dict]) -> None:
    steps = {r["step"]: r for r in records}
    assert records and all(r["ok"] for r in records), f"\n{table(records)}\n{pr.text()[-3000:]}"
    assert "action.kill" in steps and "statustext after the flights" in steps, table(records)
    assert pr.p.returncode == 0
    health = steps["telemetry.health"]["value"]
    assert all(health.values()), health
    assert steps["info.get_version"]["value"]["flight_sw_major"] == 1
    assert 0.3 < steps["param.get_param_float MPC_THR_HOVER"]["value"] < 0.7
    assert steps["action.get_takeoff_altitude"]["value"] == pytest.approx(2.5)
    assert steps["telemetry.gps_info"]["value"]["fix_type"] == "FIX_3D"
    bat = steps["telemetry.battery"]["value"]
    assert 14.0 < bat["voltage_v"] < 17.0 and bat["current_battery_a"] >= 0.0 and bat["remaining_percent"] > 90.0


def vehicle_texts(veh) -> list[str]:
    out = []
    for line in veh.text().splitlines():
        try:
            rec = json.loads(line)
        except ValueError:
            continue
        if rec.get("event") == "statustext":
            out.append(rec["text"])
    return out


def test_mavsdk_script_flies_the_test_vehicle(procs, tmp_path):
    port = free_port()
    veh = procs.vehicle(f"udpout:127.0.0.1:{port}")
    pr, records = run_script(procs, f"udpin://127.0.0.1:{port}", tmp_path / "script.json")
    print(f"\nMAVSDK script against the test vehicle:\n{table(records)}")
    assert_script_passed(pr, records)
    assert veh.alive()
    texts = vehicle_texts(veh)
    assert not [t for t in texts if t.startswith("crash")], texts  # no ceiling, no hard touchdown
    assert "Armed by external command" in texts and "Disarmed: landed" in texts, texts


def test_mavsdk_script_beside_the_console_on_its_link(procs, mavproxy, tmp_path):
    """The console's link as on a companion computer with a MAVLink router (mavlink-router,
    MAVProxy): the vehicle on the router's master port, the console (``serve --plant mavlink
    --link ...``, dry run) on one router output and the user's MAVSDK script on another."""
    a, b, c = free_port(), free_port(), free_port()
    procs.start(
        [
            str(mavproxy.parent / "python"),
            str(mavproxy),
            f"--master=udpin:127.0.0.1:{a}",
            f"--out=udpout:127.0.0.1:{b}",
            f"--out=udpout:127.0.0.1:{c}",
            "--daemon",
            "--non-interactive",
            "--no-state",
            "--default-modules=",
            "--streamrate=-1",
            "--source-system=254",
            "--nowait",
        ],
        "mavproxy",
        cwd=tmp_path,
    )
    # the console's geofence (2 m high by default) around the script's flights (2.5 m, RTL at 4 m): leaving
    # it latches the console's failsafe even in dry run
    profile = tmp_path / "companion.yaml"
    profile.write_text(
        f"name: companion\nurl: udpin:127.0.0.1:{b}\nsafety: {{geofence: {{x: [-10, 10], y: [-10, 10], z_max: 6.0}}}}\n"
    )
    cfg = ConsoleConfig(logs_dir=tmp_path / "logs", profiles_dir=tmp_path / "p", ui=False, link=str(profile))
    with local_client(create_app(cfg)) as console:
        time.sleep(1.0)
        procs.vehicle(f"udpout:127.0.0.1:{a}")
        seen: dict[str, set] = {"modes": set(), "armed": set()}
        z_max = 0.0

        def link() -> dict:
            nonlocal z_max
            st = console.get("/api/link").json()
            seen["modes"].add(st["vehicle_mode"])
            seen["armed"].add(st["vehicle_armed"])
            z_max = max(z_max, console.get("/api/session").json()["z"])
            return st

        deadline = time.monotonic() + 30
        while not (link()["vehicle_seen"] and link()["link_ok"]) and time.monotonic() < deadline:
            time.sleep(0.2)
        assert link()["link_ok"], link()
        script = procs.start(
            [
                sys.executable,
                str(SCRIPT),
                f"udpin://127.0.0.1:{c}",
                str(tmp_path / "script.json"),
                "--grpc-port",
                str(free_port(socket.SOCK_STREAM)),
            ],
            "script",
        )
        while script.p.poll() is None:  # the console watches the script fly its vehicle
            st = link()
            assert st["state"] == "connected" and st["dry_run"] and st["setpoints_sent"] == 0, st
            time.sleep(0.25)
        records = json.loads((tmp_path / "script.json").read_text())
        print(f"\nMAVSDK script beside the console:\n{table(records)}")
        assert_script_passed(script, records)
        st = link()
        assert st["state"] == "connected" and st["last_failsafe"] is None and st["link_ok"], st
        assert {"AUTO.TAKEOFF", "AUTO.LOITER", "OFFBOARD", "AUTO.RTL", "AUTO.LAND"} <= seen["modes"], seen
        assert seen["armed"] == {True, False}
        assert 2.0 < z_max < 4.5, z_max  # the console's estimate followed the script's flights
        assert not {k: v for k, v in st["rejected"].items() if k.startswith("bad") or k == "handler_error"}, st["rejected"]
        # ... and the console flies the vehicle itself afterwards, as its companion
        assert console.put("/api/link/dry_run", json={"on": False}).json()["dry_run"] is False
        assert console.post("/api/flight/arm", json={"confirm": True}).status_code == 200
        t_end = time.monotonic() + 30
        while not (link()["state"] == "armed" and link()["vehicle_mode"] == "OFFBOARD") and time.monotonic() < t_end:
            time.sleep(0.2)
        assert link()["state"] == "armed", link()
        assert console.post("/api/flight/takeoff", json={"z": 0.5}).status_code == 200
        t_end = time.monotonic() + 40
        while time.monotonic() < t_end:
            s = console.get("/api/session").json()
            if s["flight"] == "flying" and abs(s["z"] - 0.5) < 0.05:
                break
            time.sleep(0.2)
        assert abs(console.get("/api/session").json()["z"] - 0.5) < 0.05
        assert console.post("/api/flight/kill").json()["link"]["state"] == "killed"
