"""Tests of flexjoint.simulate.antiwindup_lmi: the LMI-certified static gain."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg as la

from flexjoint.analysis.loops import LoopBlocks
from flexjoint.errors import InputError
from flexjoint.models import load_parameter_set
from flexjoint.simulate.antiwindup_lmi import BETA_MAX, certify, nested_lmi_gain
from flexjoint.simulate.loop import NestedControllers, loop_matrices
from flexjoint.simulate.nested import SimulationSettings, simulate_nested
from flexjoint.study.printed import printed_tf


@pytest.fixture(scope="module")
def lp():
    c = NestedControllers(
        load_parameter_set("comau_axis1"), LoopBlocks(Kt=1.0536), printed_tf("4.13"),
        printed_tf("4.23"),
    )  # fmt: skip
    return c, loop_matrices(c)


def test_certify_a_stable_plant_certifies_everything():
    # plant x1' = -x1 + sat(u), integrating controller x2' = -x1, u = -2 x1 + x2
    A = np.array([[-3.0, 1.0], [-1.0, 0.0]])
    r = certify(A, np.array([1.0, 0.0]), np.array([[0.0], [1.0]]), np.array([-2.0, 1.0]),
                np.array([1.0, 0.0]), 1.0)  # fmt: skip
    assert r["beta"] == pytest.approx(BETA_MAX, rel=1e-3)
    # the certificate: P > 0 (re-checked inside; here only its shape and sign)
    assert r["P"].shape == (2, 2) and np.min(la.eigvalsh(r["P"])) > 0


@pytest.mark.slow
def test_nested_gain_is_certified_for_the_step_and_not_globally(lp):
    c, _ = lp
    # the simulator computes the gain for its unit step and reports the certificate
    res = simulate_nested(c, SimulationSettings(antiwindup="lmi", duration=1.0))
    d = res.extra["antiwindup"]["details"]
    assert d["global"] == "infeasible"  # the motor angle integrates
    assert d["certified_amplitude"] >= 1.0
    assert res.motor_metrics.final_value == pytest.approx(1.0, rel=1e-9)
    assert abs(res.qm[-1] - 1.0) < 0.02


def test_nested_gain_refuses_an_uncertified_amplitude(lp):
    _, loop = lp
    with pytest.raises(InputError, match="^antiwindup.lmi: no static gain is certified"):
        nested_lmi_gain(loop, limit=25.0, amplitude=1e4)
    with pytest.raises(InputError, match="^antiwindup.lmi: no globally certified"):
        nested_lmi_gain(loop, limit=25.0, amplitude=None)
    with pytest.raises(InputError, match="^antiwindup.lmi: the certified gain is computed"):
        nested_lmi_gain(loop, limit=25.0, amplitude=1.0, dt=5e-4)
