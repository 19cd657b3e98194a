"""A sweep's heat map says what it shows: its colour bar carries the metric's unit, and it marks
where the paper's gains (a base profile's, the console's live gains) lie among the cells -- or nothing, when they
lie outside the swept ranges."""

from __future__ import annotations

import pytest

from tmdc_console.core import Gains
from tmdc_console.flights.case import metric_unit
from tmdc_console.sweep.run import _marks


@pytest.mark.parametrize(
    ("path", "unit"),
    [
        ("event:push:*:peak_z", "m"),
        ("phase:hover:0:rmse_z", "m"),
        ("event:grasp:0:recovery_z_s", "s"),
        ("phase:hover:0:held_s", "s"),
        ("run:max_tilt_deg", "deg"),
        ("run:chatter_thrust_pct", "%"),
        ("crash_rate", "share of runs"),
    ],
)
def test_every_kind_of_metric_has_its_unit(path, unit):
    assert metric_unit(path) == unit


def test_the_papers_gains_are_marked_in_cell_coordinates_and_only_inside_the_map():
    alpha = float(Gains().get("tmaf.alpha_z"))
    paper = {"the paper's gains": Gains()}
    xs = [alpha - 0.25, alpha + 0.25]  # the paper's value halfway between two columns (exact in binary)
    ys = [0.5, 0.75, 1.0]  # rates.scale: the paper flies x1, the top row
    assert _marks("tmaf.alpha_z", "rates.scale", xs, ys, paper) == [("the paper's gains", 0.5, 2.0)]
    assert _marks("tmaf.alpha_z", "rates.scale", [alpha + 0.125, alpha + 0.5], ys, paper) == []
    # a base profile and the console's live gains off the paper's: marked too; on the paper's spot, once
    base = Gains().with_updates({"tmaf.alpha_z": alpha + 0.25})
    live = Gains().with_updates({"tmaf.alpha_z": alpha - 0.25})
    assert _marks("tmaf.alpha_z", "rates.scale", xs, ys, paper | {"base profile": base, "the console's gains": live}) == [
        ("the paper's gains", 0.5, 2.0),
        ("base profile", 1.0, 2.0),
        ("the console's gains", 0.0, 2.0),
    ]
    assert _marks("tmaf.alpha_z", "rates.scale", xs, ys, paper | {"base profile": Gains()}) == [("the paper's gains", 0.5, 2.0)]
    # a parameter with no nominal value (a payload mass) marks nothing
    assert _marks("payload.mass", "rates.scale", [0.1, 0.5], ys, paper) == []
