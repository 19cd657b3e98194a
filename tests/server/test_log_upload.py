"""Uploading a flight log: streamed to a file under logs/uploads while its bytes are counted,
refused past the route's cap with nothing left behind, never under the 1 MiB body cap of every
other route, and never held in the server's memory; the uploaded log then opens for review."""

from __future__ import annotations

import tracemalloc
from pathlib import Path

import anyio
import httpx
import pytest

from tmdc_console.server.routes import logs as routes

REAL = Path(__file__).resolve().parents[2] / "logs" / "fixtures" / "real-logs"


def _chunks(total: int, size: int = 1 << 20):
    block = b"\x5a" * size
    sent = 0
    while sent < total:
        n = min(size, total - sent)
        yield block[:n]
        sent += n


def _uploads(client) -> Path:
    return client.app.state.session.logs_dir / routes.UPLOAD_DIR


def test_an_uploaded_ulog_opens_for_review_and_flies_in_the_simulator(client):
    r = client.post("/api/logs/overlay/simulate")
    assert r.status_code == 409 and "no log under review" in r.json()["detail"]
    data = (REAL / "yuneec_parameterchange.ulg").read_bytes()
    r = client.post("/api/logs/upload?name=sitl.ulg", content=data, headers={"content-type": "application/octet-stream"})
    assert r.status_code == 200, r.text
    up = r.json()
    assert up["bytes"] == len(data) and up["path"] == f"{routes.UPLOAD_DIR}/{up['name']}"
    assert (_uploads(client) / up["name"]).read_bytes() == data
    again = client.post("/api/logs/upload?name=sitl.ulg", content=data).json()
    assert again["name"] != up["name"], "a second upload of the name does not overwrite the first"
    r = client.post("/api/logs/overlay", json={"path": up["path"]})
    assert r.status_code == 200, r.text
    summary = r.json()["summary"]
    assert [p["kind"] for p in summary["phases"]][:2] == ["ground", "takeoff"]
    kinds = [e["kind"] for e in summary["events"]]
    assert "touchdown" in kinds and kinds.count("param") == 5
    assert summary["levels"]["cue"] == "motors"
    # "Fly this in the simulator" over REST: the log's flight on the console's vehicle and preset
    session = client.app.state.session
    sim = client.post("/api/logs/overlay/simulate")
    assert sim.status_code == 200, sim.text
    sim = sim.json()
    assert (sim["vehicle"], sim["controller"]) == (session.vehicle.name, session.preset)
    assert 0.0 <= sim["coverage"] <= 1.0
    assert sim["residuals"] or sim["problems"], sim  # the residuals, or why there are none
    assert all(set(r) == {"rmse", "mean", "max_abs", "samples"} for r in sim["residuals"].values()), sim["residuals"]


def test_past_the_cap_the_upload_is_refused_and_nothing_kept(client, monkeypatch):
    monkeypatch.setattr(routes, "UPLOAD_CAP", 3 << 20)
    before = set(_uploads(client).glob("*")) if _uploads(client).exists() else set()
    r = client.post("/api/logs/upload?name=big.bag", content=_chunks(5 << 20))  # streamed: no Content-Length
    assert r.status_code == 413 and "copy it into logs/" in r.json()["detail"]
    r = client.post("/api/logs/upload?name=big.bag", content=b"x" * (4 << 20))  # announced
    assert r.status_code == 413
    assert set(_uploads(client).glob("*")) == before, "no partial file left behind"
    assert not list(_uploads(client).glob(".upload-*"))


async def _achunks(total: int):
    for c in _chunks(total):
        yield c


def _stream_upload(app, name: str, total: int) -> httpx.Response:
    """POST ``total`` bytes in 1 MiB chunks through the whole app (guard included), as a socket
    would deliver them (the test client reads a body whole before the app sees it)."""

    async def go() -> httpx.Response:
        transport = httpx.ASGITransport(app=app, client=("testclient", 50000))
        async with httpx.AsyncClient(transport=transport, base_url="http://127.0.0.1:8080") as ac:
            return await ac.post(f"/api/logs/upload?name={name}", content=_achunks(total))

    return anyio.run(go)


def test_the_upload_streams_past_the_body_cap_of_other_routes_without_holding_it(client):
    """48 MiB in 1 MiB chunks: the guard hands the stream on, the route writes it as it comes;
    Python's allocations stay far under the file's size. Every other route keeps its 1 MiB cap."""
    tracemalloc.start()
    r = _stream_upload(client.app, "long.mcap", 48 << 20)
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    assert r.status_code == 200 and r.json()["bytes"] == 48 << 20, r.text
    assert peak < 12 << 20, f"peak {peak >> 20} MiB of Python memory for a 48 MiB upload"
    (_uploads(client) / r.json()["name"]).unlink()
    r = client.post("/api/logs/overlay", content=b"{" + b" " * (2 << 20) + b"}", headers={"content-type": "application/json"})
    assert r.status_code == 413


@pytest.mark.parametrize("name", ["../escape.ulg", "notes.txt", ".hidden.ulg", "a/b.bag", "x" * 200 + ".ulg"])
def test_upload_names_are_plain_log_files(client, name):
    r = client.post("/api/logs/upload", params={"name": name}, content=b"ULog")
    assert r.status_code == 422, (name, r.text)


def test_an_empty_upload_keeps_nothing(client):
    r = client.post("/api/logs/upload?name=empty.ulg", content=b"")
    assert r.status_code == 422 and "empty" in r.text
    assert not (_uploads(client) / "empty.ulg").exists()
