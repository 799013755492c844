"""Tests of flexjoint.study.causes: every rule explains or gives a cause, never relabels."""

from __future__ import annotations

import dataclasses

import pytest

from flexjoint.errors import InputError
from flexjoint.study.causes import ALT_DEFINITION_RTOL, CAUSES, apply_causes
from flexjoint.study.claims import compare
from flexjoint.study.printed import inconsistency

ALT = "; (another definition: 0→100 % rise time {:.4g} s)"


def _rise(thesis, ten_ninety, zero_hundred, eq="3.10"):
    c = compare(eq, "rise_time", thesis, ten_ninety, "s", 0.01)
    return dataclasses.replace(c, note=c.note + ALT.format(zero_hundred))


def test_rise_time_explained_by_the_other_definition_within_tolerance():
    # (3.10): 0.0597 printed, 0.0291 s 10-90 %, 0.05825 s 0->100 % (docs table)
    c = apply_causes([_rise(0.0597, 0.0291, 0.05825)])[0]
    assert c.status == "explained" and c.cause.startswith("rise-time-definition")
    assert "0.05825" in c.cause and "0.0291" in c.cause


def test_rise_time_not_explained_outside_the_definition_tolerance():
    far = 0.0597 * (1 + 2 * ALT_DEFINITION_RTOL)
    c = apply_causes([_rise(0.0597, 0.0291, far, eq="9.9")])[0]
    assert c.status == "differs" and c.cause == ""


def test_rules_leave_reproduced_and_caused_claims_alone():
    ok = compare("5.7", "nested_loop_stable", 1.0, 1.0, "", 0.0)
    caused = compare("5.7", "nested_loop_stable", 1.0, 0.0, "", 0.0, cause="known")
    assert apply_causes([ok, caused]) == [ok, caused]


def test_rule_gives_cause_and_keeps_differs():
    c = apply_causes([compare("5.7", "nested_loop_stable", 1.0, 0.0, "", 0.0)])[0]
    assert c.status == "differs"
    assert c.cause.startswith("5.7-unstable-nested-loop (docs/inconsistencies.md#")


def test_every_rule_cites_a_known_id_and_formats():
    for rule in CAUSES:
        if rule.explains:
            inconsistency(rule.iid)  # raises for an unknown id
        rule.text.format(thesis=1.0, computed=2.0)


def test_apply_causes_rejects_non_claims():
    with pytest.raises(InputError, match="claims"):
        apply_causes([1.0])  # type: ignore[list-item]


# ------------------------------------------------------------ the evidence the causes state
# Independent re-computations (state-space loops, exact step responses) of the
# numbers written into the cause sentences, so that a cause cannot go stale.


def test_evidence_4_24_doublet_kept_by_the_rebuilt_loop():
    import numpy as np

    from flexjoint.analysis.loops import LoopBlocks, nested_loop
    from flexjoint.study.chapter4 import implied_kt
    from flexjoint.study.common import reduced_factored
    from flexjoint.study.printed import printed_tf

    blocks = LoopBlocks(Kt=implied_kt())
    for scale in (1.0, blocks.loop_gain):  # as built, and Kt·Gs·Gf counted twice
        n = nested_loop(printed_tf("4.3"), printed_tf("4.13"), printed_tf("4.23") * scale, blocks)
        f = reduced_factored(n.position.T)
        z = f.zpk.zeros
        slow = [p for p in f.zpk.poles if abs(p) < 1.0]
        assert len(z) == 1 and len(slow) == 1
        np.testing.assert_allclose(z[0].real, -0.3299, rtol=1e-4)  # the zero of (4.23), printed
        np.testing.assert_allclose(slow[0].real, -0.331, rtol=2e-3)  # cause text, 3 digits


def test_evidence_2_38_first_crossing_after_the_rise():
    import numpy as np

    from flexjoint.analysis.loops import LoopBlocks, velocity_loop
    from flexjoint.analysis.metrics import step_response_exact
    from flexjoint.study.chapter2 import physics_plants
    from flexjoint.study.printed import printed_tf

    loop = velocity_loop(physics_plants()["Gp"], printed_tf("2.36"), LoopBlocks(Kt=1.0, Gs=1.0))
    t, y = step_response_exact(loop.T, t_final=5.0)
    final = float(np.real(np.squeeze(loop.T.dcgain())))
    first = t[int(np.argmax(y >= final))]
    np.testing.assert_allclose(first, 0.49, atol=0.01)  # cause text, 2 digits
    peak = t[int(np.argmax(y))]
    np.testing.assert_allclose(peak, 3.57, atol=0.01)  # cause text, 3 digits
