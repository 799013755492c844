"""The velocity stage's BLAS thread limit: the same bits, and kept to that stage."""

from __future__ import annotations

import threading

import numpy as np
import pytest

from flexjoint.studio import blas
from flexjoint.studio.compute import compute_velocity
from flexjoint.studio.state import default_state, design_config


def _bits(r) -> list[np.ndarray]:
    d = r.view.design
    z = d.controller
    return [
        np.array([d.synthesis.gamma, d.kc, z.gain]),
        np.sort_complex(np.asarray(z.zeros, dtype=complex)),
        np.sort_complex(np.asarray(z.poles, dtype=complex)),
        r.view.S,
        r.view.T,
        r.step_saturated.speed,
    ]


@pytest.mark.parametrize("omega1", [1e-3, 3e-4])
def test_velocity_stage_one_thread_same_bits(omega1):
    # the reference is the same computation with the default thread count:
    # equal bit for bit (the limit may change the speed only)
    pytest.importorskip("threadpoolctl")
    state = default_state().set("velocity.omega1", omega1)
    cfg = design_config(state)
    ref = compute_velocity(state, None, cfg)
    with blas.one_thread() as limited:
        one = compute_velocity(state, None, cfg)
    assert limited
    for a, b in zip(_bits(ref), _bits(one), strict=True):
        assert np.array_equal(a, b)


def test_one_thread_not_while_another_computation_runs():
    inside: list[bool] = []
    entered, release = threading.Event(), threading.Event()

    def other() -> None:
        def hold() -> None:
            entered.set()
            release.wait(5)

        blas.with_default_threads(hold)

    t = threading.Thread(target=other)
    t.start()
    entered.wait(5)
    with blas.one_thread() as limited:
        inside.append(limited)
    release.set()
    t.join(5)
    assert inside == [False]


def test_with_default_threads_nests():
    assert blas.with_default_threads(blas.with_default_threads, sum, [1, 2]) == 3
