"""Tests of flexjoint.simulate.antiwindup_nested: anti-windup in the nested COMAU loop."""

from __future__ import annotations

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy.integrate import solve_ivp

from flexjoint.analysis.loops import LoopBlocks
from flexjoint.errors import InputError
from flexjoint.models import load_parameter_set
from flexjoint.simulate.antiwindup_nested import controller_part, nested_antiwindup
from flexjoint.simulate.loop import NestedControllers, loop_matrices
from flexjoint.simulate.nested import SimulationSettings, simulate_nested
from flexjoint.study.printed import printed_tf

#: Against solve_ivp (DOP853, rtol 1e-11, atol 1e-13): max |diff| / max |signal|
#: (the same bound as the simulator without anti-windup, tests/test_simulate_nested.py).
IVP_RTOL = 1e-7


@pytest.fixture(scope="module")
def ctrl():
    """The study's printed chapter-4 controllers (4.13)/(4.23) with Kt = 1.0536: the
    unit step asks for 34 N m, so the 25 N m limit acts (link overshoot 1.06 % > 1 %)."""
    return NestedControllers(
        load_parameter_set("comau_axis1"), LoopBlocks(Kt=1.0536), printed_tf("4.13"),
        printed_tf("4.23"), name="study",
    )  # fmt: skip


def _ivp(c, st, gain, t_eval):
    """Independent reference: (4.1)-(4.2) with np.clip in the right-hand side and the
    anti-windup term gain (um - u) on the controller states, no switching logic."""
    p, b, L = c.params, c.blocks, st.torque_limit
    Kp, Kv = c.position, c.velocity
    npos = Kp.nstates

    def rhs(t, x):
        qm, w, q, wl = x[:4]
        ep = st.amplitude - qm
        rv = (Kp.C @ x[4 : 4 + npos])[0] + Kp.D[0, 0] * ep
        ev = b.Gr * rv - b.Gs * b.Gf * w
        u = b.Kt * ((Kv.C @ x[4 + npos :])[0] + Kv.D[0, 0] * ev)
        um = min(max(u, -L), L)
        Tl = p.K * (qm / p.Kr - q) + p.d * (w / p.Kr - wl)
        xc = np.concatenate([Kp.A @ x[4 : 4 + npos] + Kp.B[:, 0] * ep, Kv.A @ x[4 + npos :]
                             + Kv.B[:, 0] * ev]) + gain * (um - u)  # fmt: skip
        return np.concatenate([[w, (um - p.fm * w - Tl / p.Kr) / p.Jm, wl, (-p.f * wl + Tl) / p.Jl],
                               xc])  # fmt: skip

    x0 = np.zeros(4 + npos + Kv.nstates)
    sol = solve_ivp(rhs, (0.0, st.duration), x0, "DOP853", t_eval=t_eval, rtol=1e-11, atol=1e-13)
    assert sol.success
    return sol.y


@pytest.mark.parametrize("scheme", ["conditioning", "observer", "back-calculation"])
def test_saturated_step_with_antiwindup_matches_solve_ivp(ctrl, scheme):
    st = SimulationSettings(antiwindup=scheme, duration=0.3)
    res = simulate_nested(ctrl, st)
    gain = np.asarray(res.extra["antiwindup"]["gain"])
    assert res.max_abs_torque_command > st.torque_limit  # the limit acts
    Y = _ivp(ctrl, st, gain, res.t)
    dq = np.max(np.abs(res.qm - Y[0])) / np.max(np.abs(res.qm))
    dl = np.max(np.abs(res.q - Y[2])) / np.max(np.abs(res.q))
    print(f"{scheme}: vs solve_ivp qm {dq:.2g}, q {dl:.2g}")
    assert dq <= IVP_RTOL and dl <= IVP_RTOL


def test_antiwindup_changes_nothing_without_saturation(ctrl):
    base = simulate_nested(ctrl, SimulationSettings(amplitude=0.01))
    aw = simulate_nested(ctrl, SimulationSettings(amplitude=0.01, antiwindup="auto"))
    assert base.max_abs_torque_command < 25.0
    # the output grids differ (the saturated regimes' speed sets the step); the exact
    # metrics (crossings refined on the exact solution) agree to round-off
    for m_aw, m0 in ((aw.motor_metrics, base.motor_metrics), (aw.link_metrics, base.link_metrics)):
        assert_allclose(m_aw.overshoot, m0.overshoot, rtol=1e-9, atol=1e-15)
        assert_allclose(m_aw.rise_time, m0.rise_time, rtol=1e-9)
        assert_allclose(m_aw.peak_time, m0.peak_time, rtol=1e-6)  # a bounded search


@pytest.mark.parametrize("mode", ["continuous", "discrete"])
def test_auto_antiwindup_meets_the_overshoot_the_plain_loop_misses(ctrl, mode):
    plain = simulate_nested(ctrl, SimulationSettings(mode=mode))
    auto = simulate_nested(ctrl, SimulationSettings(mode=mode, antiwindup="auto"))
    assert plain.link_metrics.overshoot > 0.01  # the requirement of the default config
    assert auto.link_metrics.overshoot < 0.01 and auto.motor_metrics.overshoot < 0.01
    assert auto.extra["antiwindup"]["scheme"] == "conditioning"
    assert math.isfinite(auto.link_metrics.settling_time)


def test_controller_part_and_bad_scheme(ctrl):
    lp = loop_matrices(ctrl)
    k = controller_part(lp)
    n = lp.Ax.shape[0] - lp.n_plant
    assert k["A"].shape == (n, n) and k["C"].shape == (1, n)
    assert nested_antiwindup(lp, "none") is None
    with pytest.raises(InputError, match="^antiwindup: must be one of"):
        nested_antiwindup(lp, "magic")
    with pytest.raises(InputError, match="^simulation.antiwindup: must be one of"):
        SimulationSettings(antiwindup="magic")
