"""Tests of flexjoint.simulate.switched: metrics on exact piecewise-LTI trajectories."""

from __future__ import annotations

import math

import numpy as np
import scipy.linalg as la
from numpy.testing import assert_allclose
from scipy.optimize import minimize_scalar

from flexjoint.simulate.switched import Trajectory, trajectory_step_metrics

#: y(t) = 1 - exp(-MU t) + A sin t + C exp(-LAM t): two humps near pi/2 and 5 pi/2,
#: the first higher by C (exp(-LAM pi/2) - exp(-5 LAM pi/2)) = 4e-7
MU, A, C, LAM = 20.0, 0.2, 1e-6, 0.1


def _y(t: float) -> float:
    return 1.0 - math.exp(-MU * t) + A * math.sin(t) + C * math.exp(-LAM * t)


def test_trajectory_step_metrics_two_nearly_equal_humps_takes_the_higher():
    # regression of the near-equal-humps fix (commit "metrics.refine_on_grid"): the
    # switched simulation's metrics refined only the grid maximum. On this grid the
    # sample nearest the first (higher) hump is 0.021 s off its peak, the one nearest
    # the second 0.004 s: the grid maximum sits on the lower hump.
    M = la.block_diag([[0.0]], [[-MU]], [[0.0, 1.0], [-1.0, 0.0]], [[-LAM]])
    z0 = np.array([1.0, 1.0, 0.0, 1.0, 1.0])  # [1, exp(-MU t), sin t, cos t, exp(-LAM t)]
    Cy = np.array([[1.0, -1.0, A, 0.0, C]])
    t = np.linspace(0.0, 10.0, 201)
    Z = np.array([la.expm(M * tk) @ z0 for tk in t])
    tr = Trajectory(t, Z, np.zeros(t.size - 1, dtype=int), (M,), Cy)
    r = tr.outputs()[:, 0]
    assert t[int(np.argmax(r))] > 5.0  # the grid's maximum is the second hump
    # reference: the closed-form y maximised around each hump
    peaks = [
        -minimize_scalar(
            lambda x: -_y(x), bounds=(t0 - 0.3, t0 + 0.3), method="bounded",
            options={"xatol": 1e-12},
        ).fun
        for t0 in (math.pi / 2, 5 * math.pi / 2)
    ]  # fmt: skip
    assert peaks[0] - peaks[1] > 3e-7  # the first hump is the higher one
    m = trajectory_step_metrics(tr, 0, 1.0, 10.0, bands=(0.5,))
    # exact maximum to round-off (the humps differ by 2e-6 relative to the overshoot)
    assert_allclose(m.overshoot, peaks[0] - 1.0, rtol=1e-9)
    assert_allclose(m.peak_time, math.pi / 2, atol=1e-3)
