"""The robustness envelope on the batch engine."""

from __future__ import annotations

import numpy as np
import pytest

from flexjoint.analysis.loops import LoopBlocks
from flexjoint.design.schema import Requirements
from flexjoint.errors import InputError
from flexjoint.models import load_parameter_set
from flexjoint.robustness.batch import evaluate
from flexjoint.studio.envelope import DEFAULT_BOX, robustness_envelope
from flexjoint.study.printed import printed_tf

P = load_parameter_set("comau_axis1")
B = LoopBlocks(Kt=1.0536)
KV, KP = printed_tf("4.13"), printed_tf("4.23")


def test_envelope_covers_the_inertia_range_and_matches_the_engine():
    env = robustness_envelope(P, B, KV, KP, samples=32, seed=3)
    jl = env.values["Jl"]
    lo, hi = DEFAULT_BOX["Jl"]["low"], DEFAULT_BOX["Jl"]["high"]
    assert (
        env.n == 32 and jl.min() >= lo and jl.max() <= hi and jl.max() - jl.min() > 0.8 * (hi - lo)
    )
    # reference: the batch engine called directly on the same samples
    r = evaluate(env.values, KV, KP, Gs=B.Gs, Kd=B.Kd, Gr=B.Gr)
    np.testing.assert_array_equal(env.overshoot, r.overshoot)
    assert np.array_equal(env.passed, env.stable)  # no requirement given


def test_requirements_select_the_passing_samples():
    req = Requirements(overshoot_max=0.01)
    env = robustness_envelope(P, B, KV, KP, req, samples=32)
    with np.errstate(invalid="ignore"):
        expected = env.stable & (env.overshoot <= 0.01)
    np.testing.assert_array_equal(env.passed, expected)
    assert env.summary()["passed"] == int(expected.sum())


def test_too_few_samples_is_an_input_error():
    with pytest.raises(InputError, match="view.samples: must be an integer >= 8"):
        robustness_envelope(P, B, KV, KP, samples=3)
