"""Auto-tune on a deliberately detuned profile improves the cost on held-out seeds."""

from __future__ import annotations

import yaml

from tmdc_console.profiles import load_profile
from tmdc_console.sweep.autotune import TuneSpec, autotune


def test_autotune_repairs_a_detuned_profile(short_scenario, tmp_path):
    detuned = tmp_path / "detuned.yaml"
    detuned.write_text(yaml.safe_dump({"tmaf": {"alpha_z": 0.12}, "pid_v": {"kp_z": 0.6}}))
    ts = TuneSpec(
        name="repair",
        controller="tmdc",
        base=str(detuned),
        suite=[short_scenario],
        space={"tmaf.alpha_z": {"range": [0.1, 2.0], "log": True}, "pid_v.kp_z": {"range": [0.5, 3.0], "log": True}},
        cost={"metrics": ["event:push:*:peak_z"], "chatter_limit": None},
        seeds={"tune": [100], "holdout": [0, 1]},
        trials=8,
    )
    rep = autotune(ts, tmp_path / "out", workers=2, progress=False, save_as=tmp_path / "tuned.yaml")
    before, after = rep["holdout"]["before"], rep["holdout"]["after"]
    print(f"\nheld-out push peak: detuned {before * 100:.1f} cm -> tuned {after * 100:.1f} cm; best {rep['best']['params']}")
    assert after < 0.8 * before
    gains, meta = load_profile(tmp_path / "tuned.yaml")
    assert gains.tmaf.alpha_z == rep["best"]["params"]["tmaf.alpha_z"] and meta["holdout_cost_after"] == after
    assert (tmp_path / "out" / "autotune.png").stat().st_size > 10_000
