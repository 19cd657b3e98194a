"""Beyond loopback every request needs the token: REST, pages, and both websockets."""

import pytest
from starlette.websockets import WebSocketDisconnect

from tests.server.clients import local_client
from tmdc_console.server.app import ConsoleConfig, create_app
from tmdc_console.server.guard import is_loopback

TOKEN = "s3cret-token"


@pytest.fixture(scope="module")
def guarded(tmp_path_factory):
    root = tmp_path_factory.mktemp("guarded")
    cfg = ConsoleConfig(speed=1.0, logs_dir=root / "logs", profiles_dir=root / "p", ui=False, record=False, token=TOKEN)
    with local_client(create_app(cfg)) as c:
        yield c


def test_requests_without_the_token_are_refused(guarded):
    for path in ("/", "/api/session", "/docs", "/openapi.json", "/viser/"):
        assert guarded.get(path).status_code == 401
    assert guarded.get("/api/session", headers={"Authorization": "Bearer wrong"}).status_code == 401
    assert guarded.post("/api/flight/takeoff", json={"z": 0.5}).status_code == 401
    with pytest.raises(WebSocketDisconnect):
        with guarded.websocket_connect("/api/telemetry/ws") as ws:
            ws.receive_json()
    with pytest.raises(WebSocketDisconnect):
        with guarded.websocket_connect("/viser") as ws:
            ws.receive_bytes()


def test_the_token_works_as_header_query_and_cookie(guarded):
    assert guarded.get("/api/session", headers={"Authorization": f"Bearer {TOKEN}"}).status_code == 200
    r = guarded.get(f"/?token={TOKEN}", follow_redirects=False)
    assert r.status_code == 303 and r.headers["location"] == "/" and "tmdc_token=" in r.headers["set-cookie"]
    guarded.cookies.set("tmdc_token", TOKEN)
    assert guarded.get("/api/session").status_code == 200
    with guarded.websocket_connect("/api/telemetry/ws") as ws:
        assert "fields" in ws.receive_json()
    guarded.cookies.clear()


def test_loopback_detection():
    assert is_loopback("127.0.0.1") and is_loopback("::1") and is_loopback("localhost")
    assert not is_loopback("0.0.0.0") and not is_loopback("192.168.1.5")
