"""/docs and /redoc work with no internet: headless Chromium with every request that does not go
to loopback refused still renders every operation of the REST API (its assets ship in a wheel)."""

from __future__ import annotations

import json
import tempfile
import threading
import time
import urllib.request
from urllib.parse import urlparse

import pytest
import uvicorn

from tmdc_console.assembly import ConsoleConfig, create_app

from .browser import ARGS, CHROMIUM
from .test_browser import ARTIFACTS, free_port

pytestmark = pytest.mark.browser

LOOPBACK = {"127.0.0.1", "localhost", "::1", "[::1]"}


@pytest.fixture(scope="module")
def docs_server(tmp_path_factory):
    root = tmp_path_factory.mktemp("docs")
    cfg = ConsoleConfig(ui=False, record=False, logs_dir=root / "logs", profiles_dir=root / "profiles")
    port = free_port()
    server = uvicorn.Server(uvicorn.Config(create_app(cfg), host="127.0.0.1", port=port, log_level="warning"))
    th = threading.Thread(target=server.run, daemon=True)
    th.start()
    base = f"http://127.0.0.1:{port}"
    end = time.monotonic() + 60
    while not server.started and time.monotonic() < end:
        time.sleep(0.05)
    assert server.started, "the console did not start"
    yield base
    server.should_exit = True
    th.join(timeout=15)


def test_docs_render_every_operation_with_the_internet_cut_off(docs_server):
    from playwright.sync_api import sync_playwright

    base = docs_server
    spec = urllib.request.urlopen(base + "/openapi.json", timeout=10)
    paths = json.loads(spec.read())["paths"]
    operations = {(m.upper(), p) for p, ops in paths.items() for m in ops}
    assert ("PATCH", "/api/gains") in operations and len(operations) > 30
    refused: list[str] = []

    def only_loopback(route) -> None:
        if urlparse(route.request.url).hostname in LOOPBACK:
            route.continue_()
        else:
            refused.append(f"{route.request.resource_type} {route.request.url}")
            route.abort("internetdisconnected")

    with sync_playwright() as p:
        ctx = p.chromium.launch_persistent_context(tempfile.mkdtemp(), executable_path=CHROMIUM, args=ARGS)
        try:
            ctx.route("**/*", only_loopback)
            page = ctx.new_page()
            errors: list[str] = []
            page.on("pageerror", lambda e: errors.append(str(e)))
            page.goto(base + "/docs")
            page.locator(".opblock").first.wait_for(timeout=60_000)
            shown = page.evaluate(
                """() => [...document.querySelectorAll('.opblock-summary')].map(s => [
                    s.querySelector('.opblock-summary-method').textContent.trim(),
                    s.querySelector('.opblock-summary-path').getAttribute('data-path')])"""
            )
            assert {(m, pth) for m, pth in shown} == operations
            ARTIFACTS.mkdir(exist_ok=True)
            page.screenshot(path=str(ARTIFACTS / "docs_offline.png"))
            assert not errors, errors  # "SwaggerUIBundle is not defined" when its script came from a CDN
            assert not refused, f"/docs asked the internet for {refused}"
            # ReDoc too renders every operation; it only fails to fetch its own "by Redocly" logo
            page.goto(base + "/redoc")
            page.get_by_text("/api/gains/profiles/load").first.wait_for(timeout=60_000)
            assert not errors, errors
            assert all(r.startswith("image ") for r in refused), refused
        finally:
            ctx.close()
