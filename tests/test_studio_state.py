"""The studio's state: edits, the TOML and URL forms, the explicit-weights conversion."""

from __future__ import annotations

import math
import tomllib

import control
import numpy as np
import pytest
from numpy.testing import assert_allclose

from flexjoint.design.config import parse_config
from flexjoint.errors import InputError
from flexjoint.lti import frequency_response
from flexjoint.studio.state import (
    decode_state,
    default_state,
    design_config,
    encode_state,
    state_from_toml,
    state_to_toml,
    to_explicit,
    toml_text,
)


def test_set_returns_a_new_state_and_leaves_the_old_one():
    s = default_state()
    t = s.set("velocity.omega1", 5e-4)
    assert s.get("velocity.omega1") == 3e-4 and t.get("velocity.omega1") == 5e-4


def test_set_none_removes_an_optional_step():
    s = default_state().set("velocity.post.fast_pole", None)
    assert "fast_pole" not in s.config["velocity"]["post"]
    assert design_config(s).velocity.post.fast_pole is None


def test_set_out_of_range_names_the_field_and_the_range():
    with pytest.raises(InputError, match=r"velocity\.omega1: must lie in \[1e-07, 1000\]"):
        default_state().set("velocity.omega1", -1.0)
    with pytest.raises(InputError, match=r"view\.samples: must be an integer"):
        default_state().set("view.samples", 10.5)
    with pytest.raises(InputError, match="view.colour: unknown view setting"):
        default_state().set("view.colour", 1)


def test_toml_round_trip_is_exact():
    s = default_state().set("velocity.omega1", 0.1 + 0.2).set("view.samples", 300)
    back = state_from_toml(state_to_toml(s))
    assert back == s
    assert back.get("velocity.omega1") == 0.1 + 0.2  # repr floats round-trip bit for bit


def test_exported_toml_is_a_design_config_equal_to_the_state():
    # `flexjoint design` reads the file with parse_config: the same DesignConfig
    s = default_state().set("velocity.specs.overshoot", 0.07)
    data = tomllib.loads(state_to_toml(s))
    a, b = parse_config(data), design_config(s)
    assert a.velocity.lam == b.velocity.lam and a.position.post == b.position.post
    w = np.logspace(-3, 3, 7)
    assert_allclose(
        frequency_response(control.tf(a.velocity.W1), w),
        frequency_response(control.tf(b.velocity.W1), w),
        rtol=0,
        atol=0,
    )


def test_url_round_trip_is_exact_and_bad_text_is_an_input_error():
    s = default_state().set("position.post.kc", 2.75).set("view.focus", "position")
    assert decode_state(encode_state(s)) == s
    with pytest.raises(InputError, match="url: not a studio state"):
        decode_state("AAAA")


def test_toml_writer_handles_inf_lists_and_nested_tables():
    d = {"a": math.inf, "b": [1.0, 2.5], "t": {"u": {"x": 'q"s'}}}
    assert tomllib.loads(toml_text(d)) == d


def test_to_explicit_gives_the_same_weights():
    # the factored strings carry repr floats: the parsed weights equal the
    # from_specs ones to round-off (reference: the from_specs DesignConfig)
    s = default_state()
    e = to_explicit(s, "velocity")
    assert e.mode("velocity") == "explicit"
    a, b = design_config(s).velocity, design_config(e).velocity
    w = np.logspace(-4, 4, 41)
    for key in ("W1", "W2", "WS", "WT"):
        assert_allclose(
            np.abs(frequency_response(control.tf(getattr(b, key)), w)),
            np.abs(frequency_response(control.tf(getattr(a, key)), w)),
            rtol=1e-12,
        )
    assert a.lam == b.lam


def test_state_from_any_design_config_file():
    from flexjoint.design.config import default_config_text

    s = state_from_toml(default_config_text())
    assert s.mode("velocity") == "explicit" and s.get("view.samples") == 256
    assert design_config(s).velocity.post.kc == 1.2
