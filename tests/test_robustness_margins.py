"""Batched loop margins (flexjoint.robustness.margins) vs
flexjoint.analysis.metrics.loop_margins."""

import numpy as np
import pytest
from numpy.testing import assert_allclose

from flexjoint.analysis.loops import LoopBlocks, nested_loop
from flexjoint.analysis.metrics import loop_margins
from flexjoint.errors import InputError
from flexjoint.lti import Zpk, frequency_response
from flexjoint.models import load_parameter_set, motorlink_ss
from flexjoint.robustness import UncertainBox, random_samples
from flexjoint.robustness.margins import batch_loop_margins, position_open_loop_response
from flexjoint.study.printed import printed_tf

P = load_parameter_set("comau_axis1")
#: margins agree with control.stability_margins on the state-space loop to this
MARGIN_RTOL = 1e-6
SPEC = {
    "Jm": {"rel": 0.05},
    "Jl": {"rel": 0.3},
    "Kr": {"rel": 0.1},
    "d": {"rel": 0.3},
    "Kt": {"rel": 0.3},
}


def _ref_loop(values, i, Kv, Kp):
    q = P.replace(**{k: float(values[k][i]) for k in ("Jm", "Jl", "fm", "f", "K", "Kr", "d")})
    return nested_loop(motorlink_ss(q), Kv, Kp, LoopBlocks(Kt=float(values["Kt"][i]))).position.L


@pytest.mark.parametrize(("kv", "kp"), [("4.13", "4.23"), ("5.2", "5.3")])
def test_batch_margins_equal_loop_margins(kv, kp):
    Kv, Kp = printed_tf(kv), printed_tf(kp)
    s = random_samples(UncertainBox.from_spec(P, 1.0536, SPEC), 6, seed=4)
    m = batch_loop_margins(s.values, Kv, Kp)
    for i in range(s.n):
        r = loop_margins(_ref_loop(s.values, i, Kv, Kp))
        assert_allclose(m["omega_c"][i], r.omega_c, rtol=MARGIN_RTOL)
        assert_allclose(m["phase_margin"][i], r.phase_margin, rtol=MARGIN_RTOL)
        assert_allclose(m["gain_margin"][i], r.gain_margin, rtol=MARGIN_RTOL)
        assert_allclose(m["stability_margin"][i], r.stability_margin, rtol=MARGIN_RTOL)


def test_closed_form_open_loop_equals_state_space_loop():
    # the closed-form plant of the module vs the state-space interconnection
    Kv, Kp = printed_tf("4.13"), printed_tf("4.23")
    s = random_samples(UncertainBox.from_spec(P, 1.0536, SPEC), 3, seed=9)
    w = np.logspace(-2, 4, 50)
    for i in range(s.n):
        got = position_open_loop_response(
            {k: v[i] for k, v in s.values.items()}, Zpk.from_lti(Kv), Zpk.from_lti(Kp), w
        )
        ref = frequency_response(_ref_loop(s.values, i, Kv, Kp), w)
        assert_allclose(got, ref, rtol=1e-8)


def test_bad_omega_range():
    box = UncertainBox.from_spec(P, 1.0536, {"Kt": {"rel": 0.1}})
    with pytest.raises(InputError, match="omega_range: must be"):
        batch_loop_margins(box.fill({}, 1), 2.0, 1.0, omega_range=(10.0, 1.0))
