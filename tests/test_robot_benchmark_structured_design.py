"""Tests of the fixed-structure (PID) design for the four-mass benchmark."""

from __future__ import annotations

import control
import numpy as np
import pytest
from numpy.testing import assert_allclose

from flexjoint.errors import InputError
from flexjoint.lti import hinf_norm
from flexjoint.models import fourmass_linear, load_parameter_set
from flexjoint.robot_benchmark.hinf_design import DEFAULTS, loop_shaping_plant, shaping_weight
from flexjoint.robot_benchmark.structured_design import design_structured_pid, fourblock_plants
from flexjoint.synthesis import closed_loop


def test_fourblock_plants_match_the_full_order_design_plant():
    # the design's own plant at its stiffness factor: same states, same frequency response
    P, W1 = fourblock_plants((DEFAULTS["k1_factor"],))
    assert P[0].nstates == 12 and P[0].z_names == ("u", "y")
    # reference: the construction of design_benchmark_controller, written out
    p = load_parameter_set("benchmark_nominal")
    f = DEFAULTS["damping_factor"]
    pd = p.replace(d1=p.d1 * f, d2=p.d2 * f, d3=p.d3 * f)
    G = fourmass_linear(pd, k1=p.k1 * DEFAULTS["k1_factor"])[0, 0]
    num, den = control.pade(DEFAULTS["delay"], 2)
    G = control.series(G, control.ss(control.tf(num, den)))
    ref = loop_shaping_plant(control.ss(control.series(shaping_weight(DEFAULTS["gain"]), G)))
    for w in (0.5, 30.0, 400.0):
        assert_allclose(np.asarray(P[0].P(1j * w)), np.asarray(ref.P(1j * w)), rtol=1e-9)
    with pytest.raises(InputError, match=r"^k1_factors\[1\]: "):
        fourblock_plants((0.4, 2.0))


@pytest.mark.slow
def test_structured_pid_is_the_total_controller_and_verified():
    d = design_structured_pid(k1_factors=(1.0 / 6.0, 1.0), restarts=1, compare=False)
    r = d.result
    assert all(v.stable for v in r.verifications)
    per = [hinf_norm(closed_loop(P, r.controller)).value for P in r.plants]
    assert_allclose(r.gammas, per, rtol=1e-9)
    # the continuous controller is kp + ki/s + kd s wd/(s + wd) with the tuned gains
    g = d.gains
    s = 7j
    pid = g["kp"] + g["ki"] / s + g["kd"] * s * g["wd"] / (s + g["wd"])
    assert_allclose(complex(d.continuous(s)), pid, rtol=1e-10)
    # and -K_inf W1 equals it (K_inf = -W1^-1 PID)
    _, W1 = fourblock_plants((1.0,))
    total = -control.series(W1, r.controller)
    assert_allclose(complex(total(s)), pid, rtol=1e-8)
    assert d.controller.dt == 5e-4 and d.controller.nstates == 2
    assert np.isfinite(r.gamma) and r.gamma < 2.0
