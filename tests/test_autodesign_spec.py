"""Tests of flexjoint.autodesign.spec: the default problem and field validation."""

import tomllib

import pytest
from numpy.testing import assert_allclose

from flexjoint.autodesign.spec import DEFAULT_AUTODESIGN_TOML, default_autodesign, parse_autodesign
from flexjoint.errors import InputError


def test_default_is_the_issue_problem():
    s = default_autodesign()
    # the chapter-4/5 specs and the chapter-6 range (study, chapters 4-6)
    assert (s.overshoot_max, s.rise_time_max, s.ramp_error_max) == (0.005, 0.2, 1e-4)
    assert s.link_overshoot_max == 0.01 and s.recovery_time_max == 1.0
    assert_allclose([s.jl_min, s.jl_max], [122.082355609927, 1647.77302847327], rtol=0, atol=0)
    assert set(s.box) == {"Jm", "Kt", "Kr", "d", "fm", "f"}
    # Kr +-10 % of 191.35 (Table 5.1: 172.215 <= Kr <= 210.485)
    assert_allclose(s.box["Kr"], (172.215, 210.485), rtol=1e-12)
    assert s.box["f"] == (0.05, 0.1) and s.torque_limit == 25.0


def _data():
    return tomllib.loads(DEFAULT_AUTODESIGN_TOML)


def test_unknown_key_names_the_field():
    d = _data()
    d["position"]["requirements"]["rise_time"] = 0.2
    with pytest.raises(InputError, match=r"position\.requirements\.rise_time"):
        parse_autodesign(d)


def test_bad_value_names_the_field():
    d = _data()
    d["position"]["requirements"]["overshoot_max"] = 5.0
    with pytest.raises(InputError, match=r"position\.requirements\.overshoot_max"):
        parse_autodesign(d)


def test_weights_are_not_accepted():
    d = _data()
    d["velocity"] = {"W1": "1/s"}
    with pytest.raises(InputError, match="velocity"):
        parse_autodesign(d)


def test_inverted_range_rejected():
    d = _data()
    d["range"]["Jl_max"] = 100.0
    with pytest.raises(InputError, match=r"range\.Jl_max"):
        parse_autodesign(d)


def test_set_override_validated_like_the_file():
    from flexjoint.autodesign.spec import load_autodesign

    assert load_autodesign(None, ["drive.step_amplitude=0.5"]).step_amplitude == 0.5
    with pytest.raises(InputError, match=r"drive\.torque_limit"):
        load_autodesign(None, ["drive.torque_limit=-3"])
    with pytest.raises(InputError, match="--set"):
        load_autodesign(None, ["drive.torque_limit"])


def test_margin_and_noise_specs_are_read_and_validated():
    from flexjoint.autodesign.spec import MIN_SPECS, load_autodesign

    lim = default_autodesign().limits()
    assert lim["velocity_phase_margin"] == 45.0 and lim["position_phase_margin"] == 45.0
    assert lim["position_gain_margin"] == 6.0 and lim["position_noise_gain"] == 250.0
    assert "position_phase_margin" in MIN_SPECS and "position_noise_gain" not in MIN_SPECS
    s = load_autodesign(None, ["velocity.requirements.phase_margin_min=35"])
    assert s.limits()["velocity_phase_margin"] == 35.0
    with pytest.raises(InputError, match=r"velocity\.requirements\.phase_margin_min"):
        load_autodesign(None, ["velocity.requirements.phase_margin_min=120"])
    with pytest.raises(InputError, match=r"velocity\.requirements\.overshoot_max"):
        load_autodesign(None, ["velocity.requirements.overshoot_max=0.1"])
