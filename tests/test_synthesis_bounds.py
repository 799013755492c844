"""Tests of the certified lower bounds (flexjoint.synthesis.bounds) and the γ interval."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose

from flexjoint.errors import SynthesisError
from flexjoint.lti import zpk
from flexjoint.synthesis import mixsyn, mixsyn_plant
from flexjoint.synthesis.bounds import frequency_lower_bound, gamma_lower_bound


def test_frequency_bound_biproper_plant_is_s_plus_t_limit() -> None:
    # reference: S + T = 1 with |w1| = |w3| = 1 gives min max(|S|,|T|)-norm of
    # [S; T] = 1/sqrt(2) at every frequency (|S|^2 + |T|^2 >= 1/2); a biproper
    # plant leaves j-infinity free, so the bound is exactly 1/sqrt(2)
    g, _ = frequency_lower_bound(mixsyn_plant(zpk(1.0, [-2.0], [-1.0]), 1.0, None, 1.0))
    assert_allclose(g, 1 / np.sqrt(2), rtol=1e-5)


def test_frequency_bound_strictly_proper_plant_is_feedthrough() -> None:
    # reference: S(j inf) = 1 for a strictly proper plant, so ||w1 S|| >= |w1(inf)| = 0.5
    P = mixsyn_plant(zpk(1.0, [], [-1.0]), zpk(0.5, [-1.0], [-1e-3]), None, 0.5)
    g, w = frequency_lower_bound(P)
    assert_allclose(g, 0.5, rtol=1e-5)
    assert w == np.inf


@pytest.mark.parametrize("solver", ["central", "lmi"])
def test_gamma_interval_contains_achieved_norm(solver: str) -> None:
    r = mixsyn(zpk(1.0, [], [-1.0]), zpk(0.5, [-1.0], [-1e-3]), None, 0.5, solver=solver)
    assert np.isfinite(r.gamma_lower) and r.gamma_lower_method
    # the certified bound can never exceed what a verified controller achieves
    assert r.gamma_lower <= r.gamma
    assert r.gamma_opt <= r.gamma
    assert "optimal norm in [" in r.summary()


def test_gamma_lower_bound_is_below_every_solver() -> None:
    # integrator plant with a near-integrator W1 and a PD-type w3 (the family)
    G = zpk(10.24, [], [0.0, -31.45])
    w1, w3 = zpk(1 / 1.5, [-6.9], [-6.9e-4]), zpk(100.0, [-87.4], [-8740.0])
    g, how = gamma_lower_bound(mixsyn_plant(G, w1, None, w3), lmi_dual=False)
    r = mixsyn(G, w1, None, w3, solver="central")
    assert g <= r.gamma and how


def test_central_biproper_w1_only_gives_synthesis_error_not_valueerror() -> None:
    # the crash: biproper plant, W1 only (optimum approached only with
    # unbounded gain); either a verified controller or a SynthesisError that says why
    G = zpk(2.6818915745921053, [-14.436622579410429], [0.0])
    w1 = zpk(1 / 1.582101532766925, [-10.846872617689572], [-10.846872617689572 * 5.15293e-4])
    try:
        r = mixsyn(G, w1, solver="central")
    except SynthesisError as exc:
        assert "w2" in str(exc) or "gamma" in str(exc)
    else:
        assert r.verification.passed


def test_central_shrinks_dominating_epsilon() -> None:
    # an unstable plant needing a large controller gain: with the fixed default
    # eps = 1e-3 the central controller reached 2.38 where the LMI reaches 1.18
    # (issue 13); with eps scaled to the problem it must come within 5 % of the LMI
    G = zpk(0.2, [], [1.3, -40.0])
    w1 = zpk(1 / 1.5, [-3.0], [-3e-4])
    rc = mixsyn(G, w1, None, 0.5, solver="central")
    rl = mixsyn(G, w1, None, 0.5, solver="lmi")
    assert rc.gamma <= 1.05 * rl.gamma, (rc.gamma, rl.gamma)


def test_frequency_bound_round_off_is_not_a_bound() -> None:
    # fuzz problem 815: biproper plant with an integrator, w1 only.  min_K |w1 S(jw)| = 0
    # at every frequency (S can be made as small as wanted), so the exact bound is 0;
    # before the round-off allowance the projector's rounding gave 9.7e-13 at w = 1e-5,
    # above the 3.7e-13 a verified controller reaches.  Reference: S + T = 1 analysis.
    G = zpk(0.0865155, [-0.646451, -0.710423], [0.0, -17.4473])
    w1 = zpk(0.602423, [-0.56082, -0.56082], [-0.00929096, -0.00929096])
    g, _ = frequency_lower_bound(mixsyn_plant(G, w1, None, None))
    assert g == 0.0
    _, how = gamma_lower_bound(mixsyn_plant(G, w1, None, None), lmi_dual=False)
    assert how.startswith("no positive frequency-wise bound")
