"""Beyond loopback every request that reads or changes anything needs a credential, and none of
them is something a browser would hand to another port of the host (no cookie): the token as a
Bearer header, a ticket in viser's path, or a signed link for one download."""

import re

import pytest
from starlette.websockets import WebSocketDisconnect

from tests.server.clients import local_client
from tmdc_console.access.credentials import LINK_TTL_S, TICKET_IDLE_S, Credentials
from tmdc_console.access.rules import is_loopback
from tmdc_console.assembly import ConsoleConfig, create_app

TOKEN = "s3cret-token"
AUTH = {"Authorization": f"Bearer {TOKEN}"}


@pytest.fixture(scope="module")
def guarded(tmp_path_factory):
    root = tmp_path_factory.mktemp("guarded")
    run = root / "logs" / "run 1" / "recording"
    run.mkdir(parents=True)
    (run / "run.mcap").write_bytes(b"\x89MCAP0\r\n")
    (run / "metadata.yaml").write_text("rosbag2_bagfile_information: {}\n")
    cfg = ConsoleConfig(speed=1.0, logs_dir=root / "logs", profiles_dir=root / "p", ui=False, record=False, token=TOKEN)
    with local_client(create_app(cfg)) as c:
        yield c


def test_data_and_actions_without_a_credential_are_refused(guarded):
    for path in ("/api/session", "/api/recordings", "/api/recordings/run%201/download", "/api/gains"):
        assert guarded.get(path).status_code == 401, path
    assert guarded.get("/api/session", headers={"Authorization": "Bearer wrong"}).status_code == 401
    assert guarded.post("/api/flight/takeoff", json={"z": 0.5}).status_code == 401
    assert guarded.post("/api/session/ticket").status_code == 401
    for ws_path in ("/api/telemetry/ws", "/viser", "/viser/t/made-up", "/api/telemetry/ws?ticket=made-up"):
        with pytest.raises(WebSocketDisconnect):
            with guarded.websocket_connect(ws_path) as ws:
                ws.receive_bytes()
    assert guarded.get("/viser/t/made-up/").status_code == 401


def test_pages_and_their_files_carry_no_data_and_need_no_credential(guarded):
    for path in ("/", "/viser/", "/docs", "/redoc", "/openapi.json", "/web/console.js"):
        r = guarded.get(path)
        assert r.status_code == 200, path
        assert "set-cookie" not in r.headers
    page = guarded.get("/viser/").text
    for asset in re.findall(r'"(/viser/assets/[^"]+)"', page):
        assert guarded.get(asset).status_code == 200


def test_the_bearer_token_opens_everything_and_sets_no_cookie(guarded):
    r = guarded.get("/api/session", headers=AUTH)
    assert r.status_code == 200 and "set-cookie" not in r.headers
    with guarded.websocket_connect("/api/telemetry/ws", headers=AUTH) as ws:
        assert "fields" in ws.receive_json()
    assert guarded.post("/api/session/pause", headers=AUTH).status_code == 200
    assert guarded.post("/api/session/resume", headers=AUTH).status_code == 200


def test_a_ticket_opens_viser_and_the_telemetry_stream_only(guarded):
    t = guarded.post("/api/session/ticket", headers=AUTH).json()
    assert t["viser"] == f"/viser/t/{t['ticket']}/" and t["idle_s"] == TICKET_IDLE_S
    assert guarded.get(t["viser"]).status_code == 200
    with guarded.websocket_connect(f"/api/telemetry/ws?ticket={t['ticket']}") as ws:
        assert "fields" in ws.receive_json()
    # a ticket is not a token: no API route takes it
    assert guarded.get(f"/api/session?ticket={t['ticket']}").status_code == 401
    assert guarded.get("/api/session", headers={"Authorization": f"Bearer {t['ticket']}"}).status_code == 401
    # the signed link in the answer lists the recordings, for a plain browser link
    r = guarded.get(t["recordings"])
    assert r.status_code == 200 and r.json()[0]["name"] == "run 1"


def test_a_signed_link_opens_its_own_path_only(guarded):
    creds: Credentials = guarded.app.state.credentials
    link = creds.sign("/api/recordings/run%201/download")
    assert guarded.get(link).status_code == 200
    query = link.split("?", 1)[1]
    assert guarded.get(f"/api/recordings?{query}").status_code == 401  # another path
    assert guarded.get(f"/api/gains?{query}").status_code == 401
    assert guarded.post(link).status_code in (401, 405)  # GET only
    forged = re.sub(r"sig=(\w)", lambda m: "sig=" + ("1" if m.group(1) == "0" else "0"), link)  # one digit off
    assert guarded.get(forged).status_code == 401
    later = re.sub(r"exp=(\d+)", lambda m: f"exp={int(m.group(1)) + 3600}", link)
    assert guarded.get(later).status_code == 401  # the expiry is signed too


def test_tickets_lapse_when_idle_and_links_when_old():
    now = [1000.0]
    creds = Credentials(clock=lambda: now[0], wall=lambda: now[0])
    t = creds.new_ticket()
    now[0] += TICKET_IDLE_S - 1
    assert creds.use_ticket(t)  # a use restarts the idle time
    now[0] += TICKET_IDLE_S - 1
    assert creds.use_ticket(t)
    now[0] += TICKET_IDLE_S + 1
    assert not creds.use_ticket(t)
    link = creds.sign("/api/recordings")
    path, query = link.split("?")
    assert creds.signed(path, query)
    now[0] += 2 * LINK_TTL_S + 1
    assert not creds.signed(path, query)
    assert Credentials().signed(path, query) is False  # another process's key


def test_loopback_detection():
    assert is_loopback("127.0.0.1") and is_loopback("::1") and is_loopback("localhost")
    assert not is_loopback("0.0.0.0") and not is_loopback("192.168.1.5")
