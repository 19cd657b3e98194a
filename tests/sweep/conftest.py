"""A short scenario (take-off, 4 s hover, a push) so sweep tests fly seconds, not minutes."""

from __future__ import annotations

import pytest
import yaml

SHORT = {
    "name": "short_push",
    "vehicle": "paper_quad",
    "workspace": "open",
    "phases": [{"takeoff": {"z": 0.5, "vz": 0.4}}, {"hover": {"z": 0.5, "duration": 6}}],
    "events": [{"at": {"phase": "hover", "after": 3.0}, "push": {"force": [0, 0, -15], "duration": 0.3}}],
}


@pytest.fixture(scope="session")
def short_scenario(tmp_path_factory):
    path = tmp_path_factory.mktemp("scn") / "short_push.yaml"
    path.write_text(yaml.safe_dump(SHORT))
    return str(path)


def sweep_spec(scenario: str, **over) -> dict:
    spec = {
        "name": "t",
        "scenario": scenario,
        "controllers": ["tmdc"],
        "seeds": [0],
        "design": "grid",
        "parameters": {"tmaf.alpha_z": {"values": [0.4, 0.8]}, "rates.scale": {"values": [0.5, 1.0]}},
        "metrics": {"push_peak_z": "event:push:*:peak_z", "hover_rmse_z": "phase:hover:0:rmse_z"},
        "maps": [{"x": "tmaf.alpha_z", "y": "rates.scale", "metric": "push_peak_z"}],
    }
    spec.update(over)
    return spec


def tune_panel(console):
    """The Tune tab's "Sweeps and auto-tunes" section of a console app, as a browser tab builds it
    (here on the server's own GUI, no browser needed); refresh it the way a tab's pump does."""
    from tmdc_console.ui.sweeps_panel import SweepsPanel

    st = console.app.state
    return SweepsPanel(st.viser, st.session, st.jobs, lambda ev, fn, done=None: st.session.submit(fn, wait=False))
