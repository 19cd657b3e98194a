"""Every gain is declared once, completely, and validated on the way in."""

import math

import pytest
import yaml

from tmdc_console.core import GainError, Gains, block_names, spec, specs
from tmdc_console.profiles import ProfileError, dump_profile, load_profile, save_profile


def test_every_field_has_complete_metadata_and_a_default_in_range():
    all_specs = specs()
    assert len(all_specs) > 60
    for s in all_specs:
        assert s.description and len(s.description) > 10, s.key
        assert s.block_title, s.key
        if s.kind == "gain":
            assert s.unit, s.key
            assert s.min is not None and s.max is not None and s.step, s.key
            assert s.min < s.max and 0 < s.step <= (s.max - s.min), s.key
            assert s.min <= s.default <= s.max, s.key
        else:
            assert isinstance(s.default, bool), s.key


def test_defaults_are_the_papers_table():
    g = Gains()
    assert (g.pid_p.kp_x, g.pid_p.kp_y, g.pid_p.kp_z) == (3.0, 3.0, 1.0)
    assert (g.pid_p.ki_x, g.pid_p.kd_x, g.pid_p.kd_z) == (0.1, 0.8, 0.1)
    assert (g.pid_v.kp_z, g.pid_v.ki_z, g.pid_v.kd_z, g.pid_v.ki_x) == (1.5, 0.25, 0.2, 0.5)
    assert (g.tmaf.alpha_z, g.tmaf.beta_z, g.tmaf.gamma0) == (0.6, 0.02, 0.0)
    assert (g.yaw.kp, g.yaw.ki, g.yaw.kd) == (0.4, 0.01, 0.8)
    assert (g.rates.pos_hz, g.rates.vel_hz, g.rates.thrust_hz) == (30.0, 60.0, 80.0)
    assert g.filter.zeta_m_deg == 80.0 and g.filter.window == 4
    assert g.dmc.tilt_per_accel == pytest.approx(1 / 9.81)


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_nan_and_inf_are_refused_naming_the_field_and_range(bad):
    with pytest.raises(GainError) as exc:
        Gains().with_updates({"tmaf.alpha_z": bad})
    msg = str(exc.value)
    assert "tmaf.alpha_z" in msg and "0 .. 3" in msg


def test_out_of_range_and_unknown_and_wrong_type_are_refused():
    with pytest.raises(GainError, match=r"pid_v\.kp_z.*less than or equal to 10.*0 \.\. 10"):
        Gains().with_updates({"pid_v.kp_z": 11})
    with pytest.raises(GainError, match="unknown gain 'tmaf.gamma'"):
        Gains().with_updates({"tmaf.gamma": 1})
    with pytest.raises(GainError, match="expected a number"):
        Gains().with_updates({"yaw.kp": "fast"})
    with pytest.raises(GainError, match="expected true or false"):
        Gains().with_updates({"options.d_on_measurement": 1})


def test_a_refused_update_changes_nothing():
    g = Gains()
    with pytest.raises(GainError):
        g.with_updates({"yaw.kp": 0.5, "yaw.kd": -1})
    assert g.yaw.kp == 0.4
    assert g.with_updates({"yaw.kp": 0.5}).yaw.kp == 0.5 and g.yaw.kp == 0.4


def test_diff_against_defaults_is_one_call():
    g = Gains().with_updates({"tmaf.alpha_z": 0.7, "rates.thrust_hz": 100})
    assert g.diff() == {"tmaf.alpha_z": (0.6, 0.7), "rates.thrust_hz": (80.0, 100.0)}
    assert Gains().diff() == {}


def test_yaml_profile_round_trips(tmp_path):
    g = Gains().with_updates({"tmaf.alpha_z": 0.75, "pid_v.ki_z": 0.3, "options.da_accel_filter": False})
    path = save_profile(tmp_path / "p.yaml", g, {"name": "tuned"})
    back, meta = load_profile(path)
    assert back == g and meta == {"name": "tuned"}
    partial = yaml.safe_load(dump_profile(g, only_changes=True))
    assert partial == {"tmaf": {"alpha_z": 0.75}, "pid_v": {"ki_z": 0.3}, "options": {"da_accel_filter": False}}


def test_bad_profile_files_name_the_file_and_key(tmp_path):
    p = tmp_path / "bad.yaml"
    p.write_text("tmaf:\n  alpha_z: .nan\n")
    with pytest.raises(ProfileError, match=r"bad\.yaml: tmaf\.alpha_z"):
        load_profile(p)
    p.write_text("nonsense_block: {a: 1}\n")
    with pytest.raises(ProfileError, match="unknown gain block 'nonsense_block'"):
        load_profile(p)
    p.write_text("tmaf: [1, 2\n")
    with pytest.raises(ProfileError, match="not valid YAML"):
        load_profile(p)
    with pytest.raises(ProfileError, match="cannot read"):
        load_profile(tmp_path / "missing.yaml")


def test_json_schema_carries_the_declarations():
    schema = Gains.model_json_schema()
    alpha = schema["$defs"]["Tmaf"]["properties"]["alpha_z"]
    assert alpha["minimum"] == 0.0 and alpha["maximum"] == 3.0 and alpha["unit"] == "%/(m/s^2)/tick"
    assert set(block_names()) == {k for k in schema["properties"]}
    assert spec("tmaf.alpha_z").step == 0.01


def test_a_changed_copy_never_reuses_the_cached_per_axis_vectors():
    g = Gains()
    assert g.vectors.kp_p[0] == 3.0  # computed and cached on g
    changed = g.with_updates({"pid_p.kp_x": 5.0})
    assert changed.vectors.kp_p[0] == 5.0 and g.vectors.kp_p[0] == 3.0
    assert g == Gains()  # the cache is not part of equality
