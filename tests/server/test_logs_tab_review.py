"""The Logs tab opens a flight log by its path under logs/ and shows its review: the whole
flight on its own time axis, the phases, events and parameter changes, what decided them."""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest
import viser

from tmdc_console.live.log_import import resolve_log
from tmdc_console.ui.logs_tab import LogsTab

REAL = Path(__file__).resolve().parents[2] / "logs" / "fixtures" / "real-logs"


class _Client:
    """What the tab asks of a browser tab: notifications (kept, to be read)."""

    def __init__(self) -> None:
        self.notes: list[tuple[str, str]] = []

    def add_notification(self, title: str, body: str, **_: object) -> None:
        self.notes.append((title, body))


@pytest.fixture(scope="module")
def server():
    s = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    yield s
    s.stop()


def test_a_log_opened_by_path_shows_its_phases_events_and_parameter_changes(client, server):
    session = client.app.state.session
    dest = session.logs_dir / "review" / "sitl.ulg"
    dest.parent.mkdir(parents=True, exist_ok=True)
    shutil.copy(REAL / "yuneec_parameterchange.ulg", dest)
    browser = _Client()
    tab = LogsTab(server.gui, session, lambda *a: None, browser, None)
    tab.review_path.value = "review/sitl.ulg"
    tab.open_review(None)
    page = tab.review_md.content.replace("\\", "")  # (markdown escapes)
    for phase in ("ground[0]", "takeoff[0]", "hover[0]", "land[0]", "ground[1]"):
        assert phase in page, page
    assert "decided by: land detector" in page and "touchdown HARD" in page
    assert page.count("MPC_YAW_") == 5, "the five parameter changes, each with its old and new value"
    assert "learned:" in page
    img = session.compare.overlay_image
    assert tab.review_image.visible and img.ndim == 3 and img.shape[2] == 3 and img.dtype == np.uint8
    assert len(np.unique(img.reshape(-1, 3), axis=0)) > 50, "a drawn plot, not a blank"
    assert session.compare.reference is not None and session.compare.reference.kind == "log", "it is A on the plots"
    assert browser.notes[-1][0].startswith("Opened sitl.ulg")
    tab.fly_in_sim(None)  # the log's flight flown in the simulator, beside the real one
    sim = tab.sim_md.content.replace("\\", "")
    assert "Simulated" in sim and "the comparison holds" in sim, sim
    assert "| z |" in sim and "| thrust |" in sim and tab.sim_image.visible


def test_outside_the_logs_folder_nothing_opens(client, server, tmp_path):
    session = client.app.state.session
    outside = tmp_path / "elsewhere.ulg"
    shutil.copy(REAL / "pyulog_sample.ulg", outside)
    for text in (str(outside), "../" * 6 + str(outside).lstrip("/"), "no/such.ulg", ""):
        with pytest.raises(ValueError):
            resolve_log(session.logs_dir, text)
    browser = _Client()
    tab = LogsTab(server.gui, session, lambda *a: None, browser, None)
    tab.review_path.value = str(outside)
    tab.open_review(None)
    assert browser.notes[-1][0] == "Log not opened" and "opens logs in" in browser.notes[-1][1]
    assert "Not opened" in tab.review_md.content
