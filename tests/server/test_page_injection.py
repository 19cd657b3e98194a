"""No page may run its own code on the console's origin, in a real headless Chromium.

The attack this file was written for armed the simulated vehicle from any web site: a page
navigates the user's browser to ``/viser/?websocket=ws://attacker/``, viser's stock client
connects to the attacker's viser server, which sends a ``GuiHtml`` element with
``<img src=x onerror=...>``; that handler runs on the console's origin and its POSTs to
``/api/flight/arm`` and ``/takeoff`` carry the console's own Origin. Three walls stand now, and
each is tested on its own:

1. the page is never served with a query that names another server (stripped by a redirect);
2. the pages' Content-Security-Policy runs no inline code and connects nowhere but the console,
   so HTML that reaches the page anyway (here: sent by the console's own viser server) runs
   nothing;
3. text from outside (a recording's folder name) is shown as text, not as HTML.
"""

from __future__ import annotations

import contextlib
import tempfile
import threading
import time
from collections.abc import Iterator
from pathlib import Path
from urllib.parse import parse_qs, urlsplit

import pytest
import uvicorn
import viser

from tmdc_console.assembly import ConsoleConfig, create_app

from .browser import ARGS, CHROMIUM
from .sites import other_site
from .test_browser import ARTIFACTS, api, free_port, wait_for

pytestmark = pytest.mark.browser

#: a folder name can hold anything but "/" and NUL
HOSTILE = '<img src=x id=injected onerror="document.body.dataset.pwned=1"> *bold* [link](javascript:void(0))'


def payload(base: str) -> str:
    """What the attacker's elements run: arm and take off through the console's own API."""
    return (
        f"fetch('{base}/api/flight/arm',{{method:'POST'}}).then(()=>fetch('{base}/api/flight/takeoff',"
        "{method:'POST',headers:{'content-type':'application/json'},body:JSON.stringify({z:1.0})}))"
    )


@pytest.fixture(scope="module")
def console() -> Iterator[tuple[str, object]]:
    """The console with its UI, in this process (the test reaches its viser server); yields (base, app)."""
    root = Path(tempfile.mkdtemp())
    hostile_run = root / "logs" / f"run {HOSTILE}" / "recording"
    hostile_run.mkdir(parents=True)  # a folder name from outside, shown in the Logs tab
    cfg = ConsoleConfig(logs_dir=root / "logs", profiles_dir=root / "p", record=False, speed=2.0)
    app = create_app(cfg)
    port = free_port()
    server = uvicorn.Server(uvicorn.Config(app, host="127.0.0.1", port=port, log_level="warning"))
    th = threading.Thread(target=server.run, daemon=True)
    th.start()
    wait_for(lambda: server.started, 60, "the console to start")
    yield f"http://127.0.0.1:{port}", app
    server.should_exit = True
    th.join(timeout=15)


@contextlib.contextmanager
def browser() -> Iterator[object]:
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        ctx = p.chromium.launch_persistent_context(
            tempfile.mkdtemp(), executable_path=CHROMIUM, args=ARGS, viewport={"width": 1400, "height": 900}
        )
        try:
            yield ctx
        finally:
            ctx.close()


def disarmed(base: str) -> bool:
    return api(base, "/api/session")["armed"] is False


def test_a_link_to_the_viser_page_with_another_websocket_connects_only_to_the_console(console):
    base, _ = console
    assert api(base, "/api/session")["armed"] is False
    attacker = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    reached: list[int] = []

    @attacker.on_client_connect
    def _(client: viser.ClientHandle) -> None:
        reached.append(client.client_id)
        client.gui.add_html(f'<img src=x onerror="{payload(base)}">')
        client.gui.add_markdown(f'<img src=x onerror="{payload(base)}">')

    target = f"{base}/viser/?websocket=ws://127.0.0.1:{attacker.get_port()}/"
    try:
        with other_site(f"<script>location = {target!r};</script>") as site, browser() as ctx:
            page = ctx.new_page()
            page.goto(site.url)
            kill = page.get_by_role("button", name="KILL").first  # the console's own panel
            wait_for(lambda: reached or kill.is_visible(), 90, "the page to connect somewhere")
            time.sleep(3.0)  # room for a connection elsewhere and the requests it would make
            assert reached == [], "the console's page connected to another viser server"
            # the query was stripped before the page ran (the client then writes its own server into it)
            own = base.replace("http://", "ws://") + "/viser"
            assert set(parse_qs(urlsplit(page.url).query).get("websocket", [own])) == {own}, page.url
        assert disarmed(base)
    finally:
        attacker.stop()


def test_html_that_reaches_the_page_runs_nothing(console):
    """The second wall on its own: the console's own viser server sends the attacker's elements
    (as a compromised or buggy data path would), and the Content-Security-Policy runs none of it."""
    base, app = console
    server: viser.ViserServer = app.state.viser
    with browser() as ctx:
        page = ctx.new_page()
        refused: list[str] = []
        page.on("console", lambda m: refused.append(m.text) if "Content Security Policy" in m.text else None)
        page.goto(base + "/viser/")
        page.get_by_role("button", name="KILL").first.wait_for(timeout=90_000)
        handles = [
            server.gui.add_html(f'<img id=injected src=x onerror="{payload(base)}">'),
            server.gui.add_html(f'<a id=jslink href="javascript:{payload(base)}">open</a>'),
        ]
        try:
            page.locator("#injected").wait_for(state="attached", timeout=30_000)  # it is on the page ...
            page.locator("#jslink").click()
            time.sleep(3.0)
            assert disarmed(base)  # ... and ran nothing
            assert any("inline event handler" in r or "script-src" in r for r in refused), refused
        finally:
            for h in handles:
                h.remove()


def test_every_page_forbids_inline_code_and_foreign_connections(console):
    base, _ = console
    with browser() as ctx:
        page = ctx.new_page()
        for path in ("/", "/viser/", "/docs", "/redoc"):
            resp = page.goto(base + path)
            csp = resp.headers["content-security-policy"]
            assert "connect-src 'self'" in csp and "script-src 'self' 'wasm-unsafe-eval'" in csp, (path, csp)
            assert "unsafe-inline" not in csp.split("script-src")[1].split(";")[0], csp
            inline = page.evaluate("() => [...document.scripts].filter(s => !s.src).length")
            assert inline == 0, f"{path} has {inline} inline scripts"


def test_a_folder_name_from_outside_is_shown_as_text(console):
    base, _ = console
    with browser() as ctx:
        page = ctx.new_page()
        page.goto(base + "/viser/")
        page.get_by_role("button", name="KILL").first.wait_for(timeout=90_000)
        page.get_by_role("tab", name="Logs").click()
        page.get_by_text("run <img", exact=False).first.wait_for(timeout=30_000)
        ARTIFACTS.mkdir(exist_ok=True)
        page.screenshot(path=str(ARTIFACTS / "hostile_name.png"))
        assert page.locator("img#injected").count() == 0  # text, not an element
        assert page.get_by_text("*bold* [link](javascript:void(0))", exact=False).count() == 1  # nor markdown
        assert page.evaluate("() => document.body.dataset.pwned") is None
        assert disarmed(base)
