"""The top bar's "Open log..." in a real headless Chromium: the chosen file is streamed to the
console, kept under logs/uploads and opened for review (its phases and events in the bar, the
log as A on the plots), and a file the console does not read is refused with its reason."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest

from .test_browser import api, wait_for
from .test_kill_bar import console, tab  # noqa: F401 - the module's console and its tabs

pytestmark = pytest.mark.browser

REAL = Path(__file__).resolve().parents[2] / "logs" / "fixtures" / "real-logs"


def test_open_log_uploads_a_ulog_and_opens_it_for_review(console, tmp_path):  # noqa: F811
    base = console
    log = tmp_path / "board flight (1).ulg"  # a name with spaces and brackets: made plain for the server
    shutil.copy(REAL / "pyulog_sample.ulg", log)
    with tab(base) as page:
        page.set_input_files("#logfile", str(log))
        msg = page.locator("#logmsg")
        wait_for(lambda: "flight phases" in msg.inner_text() or "not " in msg.inner_text(), 60, "the review to open")
        assert "flight phases" in msg.inner_text() and "events" in msg.inner_text(), msg.inner_text()
        active = api(base, "/api/references")["active"]
        assert active is not None and "board_flight" in str(active), active

        bad = tmp_path / "notes.ulg"
        bad.write_bytes(b"this is not a ULog")
        page.set_input_files("#logfile", str(bad))
        wait_for(lambda: "not opened" in msg.inner_text() or "not uploaded" in msg.inner_text(), 60, "the refusal")
        assert page.locator("#logmsg.crash").count() == 1
