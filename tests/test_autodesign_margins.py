"""Tests of flexjoint.autodesign.margins against the project's own loop margins
(python-control's stability_margins via flexjoint.analysis.metrics.loop_margins)."""

import math

import control
import numpy as np
from numpy.testing import assert_allclose

from flexjoint.analysis.loops import LoopBlocks, position_loop, velocity_loop
from flexjoint.analysis.metrics import loop_margins
from flexjoint.autodesign.evaluate import plant_set
from flexjoint.autodesign.margins import crossing_margins, loop_margin_set
from flexjoint.lti import zpk
from flexjoint.models import load_parameter_set, motorlink_ss

P = load_parameter_set("comau_axis1")
# a PI velocity controller with a roll-off and a lag position controller (crossovers
# near 60 and 8 rad/s)
KV = zpk(0.6, [-20.0], [0.0, -2000.0]) * 2000.0
KP = zpk(8.0, [-1.0], [-0.05])


def test_margins_agree_with_loop_margins_at_every_plant():
    ps = plant_set(P, 1.0536, [122.08, 463.2, 1647.77], {"Kr": (172.215, 210.485)})
    m = loop_margin_set(ps.params, ps.kt, KV, KP, LoopBlocks(Kt=1.0536))
    for i, (p, kt) in enumerate(zip(ps.params, ps.kt, strict=True)):
        vl = velocity_loop(motorlink_ss(p), KV, LoopBlocks(Kt=float(kt)))
        mv = loop_margins(vl.L)
        mp = loop_margins(position_loop(vl.T, KP).L)
        # grid of 120 points per decade, crossings interpolated: 0.05 deg, 0.05 dB
        assert_allclose(m.velocity_pm[i], mv.phase_margin, atol=0.05)
        assert_allclose(m.position_pm[i], mp.phase_margin, atol=0.05)
        for gm, ref in (
            (m.velocity_gm_db[i], mv.gain_margin),
            (m.position_gm_db[i], mp.gain_margin),
        ):
            if math.isfinite(ref):
                assert_allclose(gm, abs(20 * math.log10(ref)), atol=0.05)
            else:
                assert gm == math.inf or gm > 60.0


def test_noise_peak_reaches_the_high_frequency_controller_gain():
    ps = plant_set(P, 1.0, [463.2])
    kp = control.ss([], [], [], [[20.0]])
    m = loop_margin_set(ps.params, ps.kt, KV, kp, LoopBlocks(Kt=1.0))
    # at high frequency |um / n_q| -> |Kt Kv(jw) Kp| with Kv(inf) = 0.6 x 2000 / (jw) ... the
    # roll-off at 2000 rad/s: |Kv| peaks near 0.6 below it; D -> 1 there
    w = np.logspace(2.5, 3.0, 50)
    kv = np.abs(control.frequency_response(KV, w).magnitude).reshape(-1)
    assert m.noise_position[0] >= 0.98 * 20.0 * kv.max()


def test_crossing_margins_without_crossing_are_infinite():
    w = np.logspace(-2, 2, 401)
    pm, gm = crossing_margins((0.1 / (1j * w + 1.0))[None, :])
    assert pm[0] == math.inf and gm[0] == math.inf
