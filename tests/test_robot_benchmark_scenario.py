"""Tests of flexjoint.robot_benchmark.scenario (BENCHMARK.md "Disturbance sequence")."""

from __future__ import annotations

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_array_equal

from flexjoint.errors import InputError
from flexjoint.robot_benchmark.scenario import (
    chirp,
    make_scenario,
    motor_disturbance,
    rms_adjust,
    tool_disturbance,
)

EXACT = 1e-12  # same formula evaluated twice


def _chirp_ref(t: float, t1: float, t2: float) -> float:
    # BENCHMARK.md: A sin((t-T1)(2 pi 15 + pi (2-15)(t-T1)/(T2-T1))), A = 1.5
    tau = t - t1
    return 1.5 * math.sin(tau * (2 * math.pi * 15 + math.pi * (2 - 15) * tau / (t2 - t1)))


def test_tool_disturbance_pulses_steps_and_chirps():
    t = [0.0, 0.25, 0.5, 12.0, 15.5, 26.0, 27.25, 27.5, 40.0, 54.9]
    want = [5, 5, 0, _chirp_ref(12.0, 10.5, 15.5), 0, -7, -2, -7]
    want += [-7 + _chirp_ref(40.0, 37, 42), -7]
    assert_allclose(tool_disturbance(t), want, rtol=EXACT, atol=EXACT)


def test_motor_disturbance_pulses_steps_and_chirps():
    t = [4.99, 5.0, 5.5, 6.0, 10.0, 20.0, 25.0, 32.0, 32.5, 45.0]
    want = [0, 3.5, 0, 3.5, 3.5, 3.5 + _chirp_ref(20.0, 16.5, 21.5), 7, 11.5, 7]
    want += [7 + _chirp_ref(45.0, 43, 48)]
    assert_allclose(motor_disturbance(t), want, rtol=EXACT, atol=EXACT)


def test_chirp_frequency_sweeps_15_to_2_hz():
    # a linear sweep f(t) = 15 + (2 - 15)(t - T1)/(T2 - T1) Hz: the half-period
    # between consecutive zero crossings is 1 / (2 f) at its midpoint (second-order
    # accurate), independent of the phase formula
    t = np.linspace(10.5, 15.5, 2_000_001)[:-1]
    c = chirp(t, 10.5, 15.5)
    zc = t[np.nonzero(np.diff(np.signbit(c)))[0]]
    mid = 0.5 * (zc[1:] + zc[:-1])
    f_measured = 0.5 / np.diff(zc)
    f_law = 15.0 + (2.0 - 15.0) * (mid - 10.5) / 5.0
    assert_allclose(f_measured, f_law, rtol=0.01)
    assert f_law[0] > 14.5 and f_law[-1] < 3.0  # the sweep covers 15 -> 2 Hz


def test_rms_adjust_is_the_motor_step_6_to_25_s():
    assert_array_equal(rms_adjust([5.999, 6.0, 24.999, 25.0]), [0, 3.5, 3.5, 0])


def test_scenario_left_limits_at_chirp_end():
    s = make_scenario(None)
    k = int(round(15.5 / s.ts)) - 1  # the step [15.4995, 15.5)
    assert_allclose(s.wa_end[k], _chirp_ref(15.5, 10.5, 15.5), rtol=EXACT)
    assert s.wa_start[k + 1] == 0.0
    assert s.wa_end[k + 1] == 0.0
    # inside a pulse both ends equal the pulse value
    j = int(round(0.2 / s.ts))
    assert s.wa_start[j] == s.wa_end[j] == 5.0


def test_scenario_grid_and_noise_level():
    s = make_scenario(7)
    assert s.n_steps == 110_000 and s.t.shape == (110_001,)
    assert_allclose(s.duration, 55.0, rtol=EXACT)
    # sigma = sqrt(P / Ts) = sqrt(0.5e-10 / 0.5e-3) = 3.162e-4 (BENCHMARK.md); the
    # sample std of 110001 draws is within ~0.5 % (3 sigma of 1/sqrt(2N))
    assert_allclose(s.noise.std(), math.sqrt(0.5e-10 / 0.5e-3), rtol=0.007)
    assert abs(s.noise.mean()) < 5 * 3.162e-4 / math.sqrt(110_001)


def test_scenario_same_seed_identical_other_seed_differs():
    a, b, c = make_scenario(3), make_scenario(3), make_scenario(4)
    for name in ("noise", "wm_start", "wm_end", "wa_start", "wa_end", "rms_adjust"):
        assert_array_equal(getattr(a, name), getattr(b, name))
    assert not np.array_equal(a.noise, c.noise)
    assert not np.any(make_scenario(None).noise)


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"duration": 1.00025}, "duration"),
        ({"ts": 0.3e-3, "duration": 0.3}, "ts"),
        ({"ts": -1.0}, "ts"),
    ],
)
def test_scenario_bad_input_names_the_field(kwargs, field):
    with pytest.raises(InputError, match=f"^{field}:"):
        make_scenario(0, **kwargs)
