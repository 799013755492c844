"""Tests of flexjoint.autodesign.bounds: the bang-bang torque/rise-time estimate."""

import math

import numpy as np
from numpy.testing import assert_allclose

from flexjoint.autodesign.bounds import BANG_BANG, torque_bound
from flexjoint.autodesign.spec import default_autodesign, load_autodesign


def _bang_bang_rise_time(A, a):
    """10-90 % rise time of the rest-to-rest bang-bang move, sampled finely (independent
    of the closed form): accelerate ``a`` for half the distance, brake for the rest."""
    T = 2.0 * math.sqrt(A / a)
    t = np.linspace(0.0, T, 2_000_001)
    q = np.where(t <= T / 2, 0.5 * a * t**2, A - 0.5 * a * (T - t) ** 2)
    return t[np.argmax(q >= 0.9 * A)] - t[np.argmax(q >= 0.1 * A)]


def test_fastest_rise_time_matches_a_sampled_bang_bang_move():
    b = torque_bound(default_autodesign())
    a = b.kt * b.torque_limit / b.J
    # sampling step T / 2e6: the rise times agree to 1e-6 relative
    assert_allclose(b.fastest_rise_time, _bang_bang_rise_time(b.amplitude, a), rtol=1e-5)


def test_worst_plant_is_the_largest_inertia_over_gain():
    s = default_autodesign()
    b = torque_bound(s)
    # Jm + 5 %, Kr - 10 %, Kt - 5 % (Table 5.1 box) at Jl,max
    J = 0.0136 * 1.05 + s.jl_max / (191.35 * 0.9) ** 2
    assert_allclose([b.J, b.kt], [J, 1.0536 * 0.95], rtol=1e-12)


def test_torque_needed_scales_with_the_inverse_square_of_the_rise_time():
    fast = torque_bound(load_autodesign(None, ["position.requirements.rise_time_max=0.005"]))
    slow = torque_bound(default_autodesign())
    assert_allclose(fast.torque_needed / slow.torque_needed, (0.2 / 0.005) ** 2, rtol=1e-12)
    assert not fast.feasible and slow.feasible
    # at the fastest rise time the needed torque is exactly the limit
    edge = load_autodesign(
        None, [f"position.requirements.rise_time_max={slow.fastest_rise_time!r}"]
    )
    assert_allclose(torque_bound(edge).torque_needed, 25.0, rtol=1e-12)
    assert_allclose(BANG_BANG, (2 - 2 * math.sqrt(0.2)) ** 2, rtol=0)
