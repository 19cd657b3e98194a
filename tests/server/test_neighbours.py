"""Neighbours on the host: another port's web server and another local user.

- In token mode, nothing a browser sends to another port of the host works as a credential:
  the console sets no cookie (cookies go to every port), and the token lives in the console
  origin's own storage. Tested with a real server on another port, in headless Chromium.
- Without a token, on loopback, only the console's own user (and root) is answered: another
  user's process is refused, whatever it sends (a real process under another uid).
"""

from __future__ import annotations

import contextlib
import json
import os
import subprocess
import sys
import tempfile
import threading
import time
import urllib.request
from collections.abc import Iterator
from pathlib import Path

import pytest
import uvicorn

from tmdc_console.access import peer
from tmdc_console.assembly import ConsoleConfig, create_app

from .browser import ARGS, CHROMIUM
from .sites import other_site
from .test_browser import ARTIFACTS, free_port, wait_for

TOKEN = "neighbours-token-0123456789"


@contextlib.contextmanager
def console(token: str | None) -> Iterator[str]:
    root = Path(tempfile.mkdtemp())
    run = root / "logs" / "run 1" / "recording"
    run.mkdir(parents=True)
    (run / "run.mcap").write_bytes(b"\x89MCAP0\r\n")
    (run / "metadata.yaml").write_text("rosbag2_bagfile_information: {}\n")
    cfg = ConsoleConfig(logs_dir=root / "logs", profiles_dir=root / "p", record=False, token=token, ui=token is not None)
    port = free_port()
    server = uvicorn.Server(uvicorn.Config(create_app(cfg), host="127.0.0.1", port=port, log_level="warning"))
    th = threading.Thread(target=server.run, daemon=True)
    th.start()
    wait_for(lambda: server.started, 60, "the console to start")
    try:
        yield f"http://127.0.0.1:{port}"
    finally:
        server.should_exit = True
        th.join(timeout=15)


@pytest.mark.browser
def test_in_token_mode_another_port_of_the_host_receives_nothing_that_opens_the_console():
    from playwright.sync_api import sync_playwright

    with console(TOKEN) as base, other_site() as site, sync_playwright() as p:
        other, seen = site.url, site.seen
        ctx = p.chromium.launch_persistent_context(tempfile.mkdtemp(), executable_path=CHROMIUM, args=ARGS)
        try:
            page = ctx.new_page()
            page.goto(f"{base}/#token={TOKEN}")
            frame = page.frame_locator("#console")
            frame.get_by_role("button", name="KILL").first.wait_for(timeout=90_000)
            assert "token" not in page.url  # the fragment is dropped once the page keeps the token
            frame.get_by_role("tab", name="Logs").click()
            link = frame.get_by_role("link", name="run 1")
            link.wait_for(timeout=30_000)
            href = link.get_attribute("href")
            with urllib.request.urlopen(base + href, timeout=10) as r:  # a plain click's request: no header
                assert r.status == 200 and r.read().startswith(b"\x89MCAP")
            ARTIFACTS.mkdir(exist_ok=True)
            page.screenshot(path=str(ARTIFACTS / "token_mode.png"))
            # the user then visits a page on another port of the same host, which also loads an
            # image from there, as any page could
            page.goto(f"{other}/page")
            page.set_content(f'<img src="{other}/pixel.png">')
            time.sleep(1.0)
        finally:
            ctx.close()
        assert seen, "the other port was not visited"
        for req in seen:
            sent = json.dumps(req)
            assert TOKEN not in sent and "cookie" not in {k.lower() for k in req["headers"]}, req
            # and whatever it did receive opens nothing on the console
            for value in req["headers"].values():
                probe = urllib.request.Request(base + "/api/session", headers={"Authorization": f"Bearer {value}"})
                with pytest.raises(urllib.error.HTTPError) as refused:
                    urllib.request.urlopen(probe, timeout=10)
                assert refused.value.code == 401


NEIGHBOUR = """
import json, sys, urllib.request, urllib.error
out = {}
for method, path in (("GET", "/api/session"), ("POST", "/api/flight/arm"), ("GET", "/")):
    try:
        with urllib.request.urlopen(urllib.request.Request(sys.argv[1] + path, method=method), timeout=10) as r:
            out[path] = r.status
    except urllib.error.HTTPError as e:
        out[path] = e.code
print(json.dumps(out))
"""


def python_for_anyone() -> str | None:
    """A Python another user may run (this one may live under root's 0700 home)."""
    for exe in (sys.executable, "/usr/bin/python3"):
        path = Path(exe)
        if path.exists() and all(os.stat(d).st_mode & 0o001 for d in path.resolve().parents):
            return str(path)
    return None


@pytest.mark.skipif(
    os.geteuid() != 0 or not peer.available(), reason="needs root (to run a process as another user) and Linux's /proc/net/tcp"
)
def test_without_a_token_another_local_user_is_refused_and_the_own_user_answered():
    exe = python_for_anyone()
    if exe is None:
        pytest.skip("no Python that another user may run")
    with console(None) as base:
        theirs = subprocess.run(
            [exe, "-c", NEIGHBOUR, base], capture_output=True, text=True, timeout=60, user=65534, group=65534, cwd="/"
        )
        assert theirs.returncode == 0, theirs.stderr
        assert json.loads(theirs.stdout) == {"/api/session": 403, "/api/flight/arm": 403, "/": 403}
        with urllib.request.urlopen(base + "/api/session", timeout=10) as r:
            assert json.loads(r.read())["armed"] is False  # the neighbour's arm never reached the session
        mine = subprocess.run([exe, "-c", NEIGHBOUR, base], capture_output=True, text=True, timeout=60)
        assert json.loads(mine.stdout) == {"/api/session": 200, "/api/flight/arm": 200, "/": 200}, mine.stderr
