"""The studio's downloads come from the command line's own writers."""

from __future__ import annotations

import json
import tomllib

import pytest
from numpy.testing import assert_allclose

from flexjoint.errors import InputError
from flexjoint.studio.exports import c_header_bytes, config_bytes, controller_bytes
from flexjoint.studio.state import default_state


def test_config_bytes_are_the_state_config():
    s = default_state().set("velocity.omega1", 7e-4)
    assert tomllib.loads(config_bytes(s).decode()) == s.config


def test_c_header_rejects_an_unknown_loop():
    with pytest.raises(InputError, match="loop: must be 'velocity' or 'position'"):
        c_header_bytes(None, "torque", 1000.0)


@pytest.mark.slow
def test_controller_and_header_of_a_design():
    from flexjoint.studio.compute import compute_nested

    d = compute_nested(default_state().set("view.samples", 8)).design
    rec = json.loads(controller_bytes(d))
    assert rec["format"] == "flexjoint.controller"
    # reference: the designed controller itself
    assert_allclose(rec["velocity"]["zpk"]["gain"], d.velocity.controller.gain, rtol=1e-15)
    assert_allclose(rec["position"]["kc"], 3.3, rtol=0)
    h = c_header_bytes(d, "velocity", 4000.0).decode()
    assert "flexjoint_velocity" in h and "#ifndef" in h
