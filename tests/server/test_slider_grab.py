"""Grabbing a gain's slider changes nothing until the pointer moves, in a real headless Chromium:
the slider takes the value under the pointer on a press, and its thumb is ~7 px wide over 300
steps, so a grab on it or just beside it used to move alpha_z (0.6 -> 0.59, 0.53, 0.65). A drag
still moves it, and a press far along the track still jumps there."""

from __future__ import annotations

import pytest

from .test_browser import api, text_input, wait_for
from .test_kill_bar import console, tab  # noqa: F401 - the module's console and its tabs

pytestmark = pytest.mark.browser

KEY = ("tmaf", "alpha_z")


def alpha(base: str) -> float:
    return api(base, "/api/gains")["values"][KEY[0]][KEY[1]]


def test_a_grab_off_the_thumbs_centre_changes_nothing_and_a_drag_does(console):  # noqa: F811
    base = console
    with tab(base) as page:
        frame = page.frame_locator("#console")
        frame.get_by_role("tab", name="Gains").click()
        sliders = frame.locator('[role="slider"]')
        sliders.first.wait_for()
        text_input(frame, "Filter").fill("alpha_z")
        wait_for(lambda: sliders.count() == 1, 30, "the filter to leave alpha_z")
        thumb = sliders.first
        before = alpha(base)
        box = thumb.bounding_box()
        centre = box["x"] + box["width"] / 2
        for dx in (0.0, -0.45 * box["width"], 0.45 * box["width"], 6.0):  # on the thumb, or on the track beside it
            page.mouse.move(centre + dx, box["y"] + box["height"] / 2)
            page.mouse.down()
            page.mouse.up()
            page.wait_for_timeout(600)  # longer than a gesture's burst: anything sent has landed
            assert alpha(base) == before
        page.mouse.move(box["x"] + box["width"] / 2, box["y"] + box["height"] / 2)
        page.mouse.down()
        page.mouse.move(box["x"] + box["width"] / 2 + 60, box["y"] + box["height"] / 2, steps=6)
        page.mouse.up()
        wait_for(lambda: alpha(base) > before, 10, "the drag to raise alpha_z")
        dragged = alpha(base)
        track = frame.locator(".mantine-Slider-track").first.bounding_box()
        page.mouse.click(track["x"] + 4, track["y"] + track["height"] / 2)  # far to the left: a jump
        wait_for(lambda: alpha(base) < dragged - 0.3, 10, "a press far along the track to jump there")
