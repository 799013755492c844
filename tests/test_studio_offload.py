"""The position stage in the helper process: the same result as in the worker."""

from __future__ import annotations

import numpy as np
import pytest

from flexjoint.design.job import design_velocity
from flexjoint.studio.compute import compute_position
from flexjoint.studio.offload import PositionProcess
from flexjoint.studio.state import default_state, design_config

pytestmark = pytest.mark.slow  # starts a process (imports the design code: seconds)


def test_helper_position_stage_same_bits_and_stale_job_stops():
    if not PositionProcess.available():
        pytest.skip("cloudpickle not installed")
    state = default_state().set("view.samples", 16)
    cfg = design_config(state)
    velocity = design_velocity(cfg)
    # the reference: the same stage in this process (same code, same BLAS threads)
    ref = compute_position(state, None, velocity=velocity, cfg=cfg)
    helper = PositionProcess()
    try:
        slot = helper.slot()
        got = PositionProcess.result(helper.submit(state, slot, 1, velocity))
        a, b = got.design.position, ref.design.position
        assert got.state == state and a.kc == b.kc and a.controller.gain == b.controller.gain
        assert np.array_equal(a.controller.poles, b.controller.poles)
        assert np.array_equal(got.envelope.overshoot, ref.envelope.overshoot, equal_nan=True)
        # a newer generation of the slot stops a queued or running job: None comes back
        fut = helper.submit(state, slot, 2, velocity)
        helper.cancel(slot, 3)
        assert PositionProcess.result(fut) is None
    finally:
        helper._pool.shutdown(wait=True)
