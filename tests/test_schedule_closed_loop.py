"""The scheduled nested loop affine in p = 1/Jl, and its moving-inertia certificate."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose

from flexjoint.errors import InputError
from flexjoint.schedule.closed_loop import certify_schedule, demo_schedule, scheduled_loop
from flexjoint.schedule.design import JL_STUDY, ScheduledDesign
from flexjoint.schedule.standard_form import StandardForm
from flexjoint.simulate.loop import NestedControllers, linear_loop

JMIN, JMAX = JL_STUDY[0], JL_STUDY[-1]
#: Frozen inertias of the comparisons: the ends, interior points, the middle pose.
FROZEN = (JMIN, 200.0, JL_STUDY[1], 1000.0, JMAX)
#: Frequencies of the comparisons [rad/s].
W = 1j * np.logspace(-2, 5, 60)
#: Two realisations of one loop agree to round-off amplified by the loop's
#: conditioning (measured ~1e-10 on the poles, ~1e-11 on responses of order 1).
POLE_RTOL = 1e-8
FR_RTOL = 1e-8
#: Absolute floor of the response comparison, relative to the channel's peak (1):
#: above 1e4 rad/s the responses fall below 1e-10 and both realisations carry
#: rounding of ~1e-16 absolute.
FR_ATOL = 1e-12


def toy_schedule(gains=None, jl=None):
    """The default design's schedule from its printed numbers, without running the design."""
    return demo_schedule(jl, gains)


@pytest.fixture(scope="module")
def toy():
    return toy_schedule()


def _close(a, b, rtol=FR_RTOL, atol=FR_ATOL):
    err = np.abs(a - b) - rtol * np.abs(b)
    assert np.max(err) <= atol, f"largest excess {np.max(err):.3g}"


def check_against_frozen(sched, loop, jls, rtol):
    ref, load = loop.channel("reference"), loop.channel("load")
    Kr = sched.config.params.Kr
    for Jl in jls:
        nl = sched.nested_at(Jl)
        A = ref.at(1.0 / Jl)[0]
        ev = np.sort_complex(np.linalg.eigvals(A))
        ev_ref = np.sort_complex(nl.position.poles)
        assert ev.size == ev_ref.size
        # poles of nested_loop's interconnection (loops.nested_loop)
        assert_allclose(ev, ev_ref, rtol=rtol, atol=0)
        G = ref.at(1.0 / Jl, as_ss=True)(W)
        _close(G[0, 0], nl.position.T(W), rtol)  # r -> qm
        _close(G[1, 0], nl.link(W), rtol)  # r -> Kr q
        c = NestedControllers(
            sched.params_at(Jl),
            sched.config.blocks,
            sched.velocity_controller(Jl).to_ss(),
            sched.position.controller.to_ss(),
        )
        # tau_l -> q of the saturated simulator's linear loop (simulate.loop)
        _close(load.at(1.0 / Jl, as_ss=True)(W), linear_loop(c)(W)[2, 1] * Kr, rtol)


def test_affine_loop_equals_the_frozen_nested_loops(toy):
    loop = scheduled_loop(toy)
    assert loop.nstates == 12 and loop.gain_departure == 0.0
    assert loop.p_range == (1.0 / JMAX, 1.0 / JMIN)
    check_against_frozen(toy, loop, FROZEN, POLE_RTOL)


def test_closed_loop_is_the_cut_open_loop_closed(toy):
    loop = scheduled_loop(toy)
    cl = loop.closed()
    for p in (1.0 / JMAX, 1.0 / 600.0, 1.0 / JMIN):
        lm = loop.matrices_at(p)
        A, B, C, D = cl.at(p)
        # exact algebra, a few ulps of the largest entries
        assert_allclose(A, lm.A_closed, rtol=1e-12, atol=1e-9 * np.abs(lm.Ax).max())
        assert_allclose(B, lm.B_closed, rtol=1e-12, atol=1e-12)
        assert_allclose(C[:3], lm.Cy, rtol=0, atol=0)
        # the load enters the link row only, as p tau_l
        assert np.count_nonzero(B[:, 1]) == 1 and B[2, 1] == pytest.approx(p, rel=1e-12)


def test_a_three_point_table_uses_its_chord_and_says_so():
    g = (20857.268835454208, 20857.291917900904, 20857.402633628528)
    sched = toy_schedule(g, JL_STUDY)
    loop = scheduled_loop(sched)
    chord = g[2] + (g[0] - g[2]) * (1 / JL_STUDY[1] - 1 / JMAX) / (1 / JMIN - 1 / JMAX)
    # departure of the chord from the table at the middle pose (by hand)
    assert_allclose(loop.gain_departure, abs(chord - g[1]) / g[1], rtol=1e-6)
    # exact at the table's ends
    check_against_frozen(sched, loop, (JMIN, JMAX), POLE_RTOL)
    # in between: within a few times the gain departure (measured 1.1x)
    check_against_frozen(sched, loop, (JL_STUDY[1],), 5 * loop.gain_departure)


def test_bad_inputs(toy):
    loop = scheduled_loop(toy)
    with pytest.raises(InputError, match="channel"):
        loop.channel("torque")
    bad = ScheduledDesign(
        toy.config,
        toy.settings,
        (),
        StandardForm((-0.7,), (-800.0, -0.2439, 0.0), (JMIN, 400.0, JMAX), (1.0, 2.0, 3.0),
                     "pchip-log"),
        toy.position,
    )  # fmt: skip
    with pytest.raises(InputError, match="interpolation"):
        scheduled_loop(bad)


@pytest.mark.slow
def test_certificate_of_the_toy_schedule(toy):
    cert = certify_schedule(toy, curve=(0.0, 1.0))
    # the link resonance's damping and frequency move with Jl: no common P
    assert not cert.any_rate and not cert.common.certified
    assert cert.certified and cert.rate.certificate.recheck.passed
    assert_allclose(cert.inertia_rate, cert.p_rate * JMIN**2, rtol=1e-12)
    g = cert.gains
    if g is not None and np.all(np.isfinite(g.gammas)):
        assert np.all(g.gammas >= g.frozen_max * (1 - 1e-6))  # frozen norms: a lower bound
    assert any("dJl/dt" in line for line in cert.summary())


@pytest.fixture(scope="module")
def real():
    from flexjoint.schedule.design import design_schedule

    return design_schedule(None)


@pytest.mark.slow
def test_affine_loop_of_the_designed_schedule(real):
    loop = scheduled_loop(real)
    assert loop.gain_departure < 1e-5  # measured 4.0e-6
    check_against_frozen(real, loop, (JMIN, JMAX), POLE_RTOL)
    check_against_frozen(real, loop, FROZEN[1:-1], 5 * loop.gain_departure)
