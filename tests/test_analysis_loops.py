"""Nested loops formed in state space from the blocks."""

from __future__ import annotations

import control
import numpy as np
import pytest
from numpy.testing import assert_allclose

from flexjoint.analysis.loops import LoopBlocks, nested_loop, position_loop, velocity_loop
from flexjoint.errors import InputError
from flexjoint.lti import dcgain, frequency_response, zpk
from flexjoint.models import load_parameter_set, motor_to_link_ss, motorlink_ss

W = np.logspace(-2, 3, 50)


def test_velocity_loop_equals_l_over_one_plus_l_with_unit_measurement():
    Gp = motorlink_ss(load_parameter_set("comau_axis1"))
    K = zpk(200.0, [-1.0], [0.0, -800.0])
    loop = velocity_loop(Gp, K, LoopBlocks(Kt=1.0536))
    L = frequency_response(loop.L, W)
    # Gs*Gf = 1 and Gr = 1: T = L/(1+L) (SPEC §7), computed pointwise as a reference
    assert_allclose(frequency_response(loop.T, W), L / (1 + L), rtol=1e-9)
    assert_allclose(frequency_response(loop.S, W), 1 / (1 + L), rtol=1e-9)
    assert loop.stable


def test_loop_with_unstable_cancellation_is_not_internally_stable():
    G = zpk(1.0, [], [1.0, -5.0])  # unstable plant pole at +1
    K = zpk(10.0, [1.0], [-20.0])  # cancels it with a zero at +1
    loop = position_loop(G, K)  # plant G/s
    assert not loop.stable
    with pytest.raises(InputError, match="not internally stable"):
        loop.require_stable()


def test_nested_loop_link_output_has_unit_dc_gain():
    p = load_parameter_set("comau_axis1")
    nl = nested_loop(
        motorlink_ss(p),
        zpk(200.0, [-1.0], [0.0, -800.0]),
        zpk(5.0, [], [-100.0]) * 100.0,
        LoopBlocks(Kt=1.0536),
        Gpl=motor_to_link_ss(p),
        link_scale=p.Kr,
    )
    assert nl.stable
    assert_allclose(dcgain(nl.position.T), 1.0, rtol=1e-9)  # type-1 outer loop
    assert_allclose(dcgain(nl.link), 1.0, rtol=1e-9)  # q = qm / Kr at rest, scaled by Kr


def test_loop_blocks_reject_bad_values():
    with pytest.raises(InputError, match=r"blocks\.Kt: must be > 0"):
        LoopBlocks(Kt=0.0)
    with pytest.raises(InputError, match=r"blocks\.Gs: must be a number, got NaN"):
        LoopBlocks(Kt=1.0, Gs=float("nan"))


def test_improper_controller_is_rejected():
    with pytest.raises(InputError, match="Gc_v: improper transfer function"):
        velocity_loop(zpk(1.0, [], [-1.0]), control.tf([1.0, 1.0, 1.0], [1.0]), LoopBlocks(Kt=1.0))
