"""Tests of flexjoint.simulate.antiwindup_export and `flexjoint export --antiwindup`."""

from __future__ import annotations

import json

import numpy as np
import pytest
from numpy.testing import assert_allclose

from flexjoint.cli import main
from flexjoint.discrete.cheader_aw import antiwindup_filter
from flexjoint.simulate.antiwindup import stable_matrix
from flexjoint.simulate.antiwindup_export import export_velocity_antiwindup, siso_antiwindup

KT = 1.0536  # the default config's actuator gain (docs/method.md#kt)


@pytest.fixture
def controller_json(tmp_path):
    # (4.13)-like velocity controller with an integrator, and the blocks of a design
    zeros = [[-0.8279, 0], [-56.3, 157.8], [-56.3, -157.8]]
    poles = [[0, 0], [-800, 0], [-29.09, 117.05], [-29.09, -117.05]]
    rec = {
        "velocity": {"zpk": {"gain": 134.22, "zeros": zeros, "poles": poles}},
        "blocks": {"Kt": KT, "Gs": 1.0, "Gf": 1.0, "Gr": 1.0, "Kd": 1.0},
    }
    path = tmp_path / "controller.json"
    path.write_text(json.dumps(rec))
    return path


def test_export_clips_at_the_torque_limit_over_kt(controller_json, tmp_path):
    r = export_velocity_antiwindup(controller_json, 2000.0, torque_limit=25.0, out=tmp_path)
    assert_allclose(r.limit, 25.0 / KT, rtol=1e-15)
    text = r.path.read_text()
    assert f"#define FLEXJOINT_VELOCITY_AW_U_MAX {r.limit!r}" in text
    K = r.controller
    A = np.asarray(K.A) - np.outer(r.antiwindup.gain, np.asarray(K.C)[0])
    assert r.antiwindup.scheme == "conditioning" and stable_matrix(A, dt=float(K.dt))
    # on a long saturating error the clipped output never exceeds the limit
    _, applied = antiwindup_filter(K, r.antiwindup.gain, np.full(400, 200.0), r.limit)
    assert np.max(np.abs(applied)) == pytest.approx(r.limit, rel=1e-15)


@pytest.mark.parametrize("scheme", ["observer", "back-calculation"])
def test_other_schemes(controller_json, scheme):
    r = export_velocity_antiwindup(
        controller_json, 2000.0, scheme=scheme, out=controller_json.parent
    )
    assert r.antiwindup.scheme == scheme
    assert siso_antiwindup(r.controller, scheme).gain.shape == (r.controller.nstates,)


def test_cli_export_antiwindup(controller_json, tmp_path, capsys):
    out = tmp_path / "out"
    argv = ["export", str(controller_json), "--fs", "2000", "--format", "c", "--out", str(out)]
    assert main([*argv, "--loop", "velocity", "--antiwindup", "auto"]) == 0
    assert (out / "flexjoint_velocity_aw.h").is_file()
    assert "clips u_c at" in capsys.readouterr().out
    assert main([*argv, "--antiwindup", "auto"]) == 2  # --loop both
    assert "--antiwindup: needs --format c --loop velocity" in capsys.readouterr().err
