"""The Tune tab's step table says, per step, what changed since the step before -- not every
gain off the paper's table in every row."""

from __future__ import annotations

from tmdc_console.ui.tune_tab import gain_changes


def unescaped(md: str) -> str:
    return md.replace("\\", "")


def test_each_row_shows_what_changed_since_the_step_before():
    twelve = {f"pid_v.kp_{i}": 1.0 + i for i in range(12)}
    assert gain_changes(None, twelve).count("=") == 12  # the first row shown: everything in force
    assert gain_changes(twelve, dict(twelve)) == "same"
    one_more = twelve | {"tmaf.alpha_z": 1.2}
    assert unescaped(gain_changes(twelve, one_more)) == "tmaf.alpha_z=1.2"  # (escaped for markdown)
    assert unescaped(gain_changes(one_more, twelve)) == "tmaf.alpha_z back to the paper's"
    assert gain_changes(None, {}) == "paper"
