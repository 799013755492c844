"""Tests of flexjoint.discrete (sections, C header, export job) and ``flexjoint export`` (SPEC §11:
second-order sections, JSON and C header export; the compiled C must match
the Python reference to 1e-9 relative)."""

from __future__ import annotations

import argparse
import json
import math
import shutil
import subprocess

import control
import numpy as np
import pytest
import scipy.signal as sg
from numpy.testing import assert_allclose

from flexjoint.cli import export as cli_export
from flexjoint.discrete.cheader import c_header_text, export_c_header
from flexjoint.discrete.discretise import DiscretisationWarning, discretize
from flexjoint.discrete.export import export_controller, export_json, load_sos_json
from flexjoint.discrete.sections import INTEGRATOR_TOL, SOS, sos_filter, to_sos
from flexjoint.errors import InputError
from flexjoint.fileio import lti_to_dict
from flexjoint.lti import frequency_response, zpk_ss

FS = 2000.0  # drive sample rate (Hz)
SAME_COEFF_RTOL = 1e-12  # same coefficients, same DF2T recursion (scipy.signal.sosfilt)
SS_TUSTIN_RTOL = 1e-12  # SOS vs the state-space recursion of the Tustin model, normwise
# ZOH: the invariant zeros near z = 1 (1 - z ~ 2e-4) carry ~1e-15 absolute error,
# amplified by the integrator over 2000 samples; measured 3.7e-12 (normwise)
SS_ZOH_RTOL = 2e-11
C_RTOL = 1e-9  # issue 4: compiled C export vs Python, sample by sample
N_SAMPLES = 2000

# (4.13): 134.22 (s+0.8279)(s+0.3794)(s^2+112.6s+2.808e4) /
#         (s (s+800)(s+0.2439)(s^2+58.18s+1.455e4))
K413 = (
    134.22,
    [-0.8279, -0.3794, *np.roots([1.0, 112.6, 2.808e4])],
    [0.0, -800.0, -0.2439, *np.roots([1.0, 58.18, 1.455e4])],
)
# (4.23): 1.4659e5 (s+786.8)(s+12.58)(s+0.8697)(s+0.3299) /
#         ((s+510.1)(s+900)(s+136.9)(s+0.8279)(s+0.2439))
K423 = (1.4659e5, [-786.8, -12.58, -0.8697, -0.3299], [-510.1, -900.0, -136.9, -0.8279, -0.2439])


def k413d(method: str = "tustin") -> control.StateSpace:
    return discretize(zpk_ss(*K413), FS, method=method)


def inputs() -> np.ndarray:
    """Deterministic test input: seeded Gaussian noise plus a 1-500 Hz chirp."""
    t = np.arange(N_SAMPLES) / FS
    noise = np.random.default_rng(20261214).standard_normal(N_SAMPLES)
    return noise + sg.chirp(t, f0=1.0, t1=t[-1], f1=500.0)


def ss_recursion(Kd: control.StateSpace, u: np.ndarray) -> np.ndarray:
    A, B, C, D = Kd.A, Kd.B[:, 0], Kd.C[0], Kd.D[0, 0]
    x, y = np.zeros(A.shape[0]), np.empty(u.size)
    for n, un in enumerate(u):
        y[n] = C @ x + D * un
        x = A @ x + B * un
    return y


def controller_file(tmp_path, **edits):
    """A controller.json like `flexjoint design` writes (lti_to_dict of the loops)."""
    rec = {
        "name": "study_ch4",
        "conventions": {"velocity": "u = Gc_v e", "position": "r_v = Gc_p e"},
        "velocity": {**lti_to_dict(zpk_ss(*K413)), "kc": 1.2},
        "position": {**lti_to_dict(zpk_ss(*K423)), "kc": 1.8},
    }
    rec.update(edits)
    p = tmp_path / "controller.json"
    p.write_text(json.dumps(rec))
    return p


# --------------------------------------------------------------------------- sections
@pytest.mark.parametrize("method", ["tustin", "zoh"])
def test_to_sos_real_sections_reproduce_the_model(method):
    Kd = k413d(method)
    sos = to_sos(Kd)
    assert sos.sections.dtype == np.float64 and sos.sections.shape == (3, 6)
    assert np.all(np.isfinite(sos.sections)) and np.all(sos.sections[:, 3] == 1.0)
    # the integrator keeps a1 = -1, a2 = 0 exactly (its own first-order section)
    assert [1.0, -1.0, 0.0] in sos.sections[:, 3:].tolist()
    # independent evaluation: scipy.signal.sosfreqz of the coefficients
    w = np.linspace(5.0, 0.95 * math.pi * FS, 300)
    _, h = sg.sosfreqz(np.array(sos.sections), worN=w / FS, fs=2 * math.pi)
    ref = frequency_response(Kd, w)
    assert_allclose(h, ref, rtol=1e-9)


def test_to_sos_pairs_complex_conjugates_and_orders_by_pole_radius():
    sos = to_sos(k413d())
    radii = [max(abs(np.roots(row[3:]))) for row in sos.sections]
    assert radii == sorted(radii)  # poles closest to the unit circle last
    # the complex pole pair of (4.13) sits in one section with real coefficients
    cplx = [np.roots(row[3:]) for row in sos.sections if np.any(np.iscomplex(np.roots(row[3:])))]
    assert len(cplx) == 1
    assert_allclose(cplx[0][0], np.conj(cplx[0][1]), rtol=1e-15)


def test_to_sos_integrator_snapped_only_within_tolerance():
    dt = 1.0 / FS
    near = control.ss([[1.0 - INTEGRATOR_TOL / 10]], [[1.0]], [[1.0]], [[0.0]], dt)
    far = control.ss([[1.0 - 1e-6]], [[1.0]], [[1.0]], [[0.0]], dt)
    assert to_sos(near).sections[0, 4] == -1.0
    assert_allclose(to_sos(far).sections[0, 4], -(1.0 - 1e-6), rtol=1e-15)


def test_sos_filter_matches_scipy_sosfilt():
    sos, u = to_sos(k413d()), inputs()
    y = sos_filter(sos, u)
    ref = sg.sosfilt(np.array(sos.sections), u)  # independent DF2T implementation
    print(f"sos_filter vs sosfilt: max rel diff {np.max(np.abs(y - ref)) / np.max(np.abs(y)):.3g}")
    assert_allclose(y, ref, rtol=SAME_COEFF_RTOL, atol=0)


@pytest.mark.parametrize(("method", "rtol"), [("tustin", SS_TUSTIN_RTOL), ("zoh", SS_ZOH_RTOL)])
def test_sos_filter_matches_state_space_recursion(method, rtol):
    Kd, u = k413d(method), inputs()
    y = sos_filter(to_sos(Kd), u)
    ref = ss_recursion(Kd, u)  # the discrete state-space model, sample by sample
    err = float(np.max(np.abs(y - ref)) / np.max(np.abs(ref)))
    print(f"{method}: sos_filter vs state-space recursion, max |diff| / max |y| = {err:.3g}")
    assert_allclose(y, ref, rtol=0, atol=rtol * np.max(np.abs(ref)))


# --------------------------------------------------------------------------- C header
C_MAIN = r"""
#include <stdio.h>
#include "ctrl.h"

int main(int argc, char **argv)
{
    FILE *f;
    double e;
    NAME_state s;
    if (argc != 2 || (f = fopen(argv[1], "r")) == NULL) {
        return 2;
    }
    NAME_init(&s);
    while (fscanf(f, "%lf", &e) == 1) {
        printf("%.17g\n", NAME_step(&s, e));
    }
    fclose(f);
    return 0;
}
"""


@pytest.mark.parametrize(
    ("K", "method", "prewarp"),
    [(K413, "tustin", None), (K413, "zoh", None), (K423, "tustin", 900.0)],
)
def test_c_header_compiled_matches_python_sample_by_sample(tmp_path, K, method, prewarp):
    cc = shutil.which("cc") or shutil.which("gcc") or shutil.which("clang")
    if cc is None:
        pytest.skip("no C compiler (cc, gcc or clang) on PATH")
    name = "fj_ctrl"
    sos = to_sos(discretize(zpk_ss(*K), FS, method=method, prewarp=prewarp))
    export_c_header(sos, {"test": "c vs python"}, tmp_path / "ctrl.h", name=name)
    (tmp_path / "main.c").write_text(C_MAIN.replace("NAME", name))
    u = inputs()
    (tmp_path / "u.txt").write_text("".join(f"{x:.17g}\n" for x in u))
    exe = tmp_path / "ctrl_test"
    flags = ["-std=c99", "-O2", "-Wall", "-Wextra", "-pedantic", "-Werror", "-ffp-contract=off"]
    subprocess.run([cc, *flags, "-o", str(exe), str(tmp_path / "main.c")], check=True)
    out = subprocess.run([str(exe), str(tmp_path / "u.txt")], check=True, capture_output=True)
    y_c = np.array([float(v) for v in out.stdout.split()])
    u_back = np.array([float(v) for v in (tmp_path / "u.txt").read_text().split()])
    assert np.array_equal(u_back, u)  # %.17g round-trips every double
    y_py = sos_filter(sos, u_back)
    assert y_c.size == N_SAMPLES
    rel = np.abs(y_c - y_py) / np.maximum(np.abs(y_py), np.finfo(float).tiny)
    print(f"C vs Python ({method}, prewarp={prewarp}): max relative difference {rel.max():.3g}")
    assert_allclose(y_c, y_py, rtol=C_RTOL, atol=0)


def test_c_header_text_layout():
    sos = to_sos(k413d())
    text = c_header_text(sos, {"note": "a */ inside"}, name="vel")
    assert "static const double vel_sos[VEL_N_SECTIONS][6]" in text
    assert "double vel_step(vel_state *s, double e)" in text
    assert "void vel_init(vel_state *s)" in text
    # the metadata cannot close the leading comment early
    assert "a * / inside" in text and text.index("*/") > text.index("a * / inside")
    # coefficients are written as round-trip decimals
    body = text.split("vel_sos[VEL_N_SECTIONS][6] = {")[1].split("};")[0]
    rows = [[float(v) for v in r.strip(" {},\n").split(",")] for r in body.split("},")]
    assert rows == sos.sections.tolist()


# --------------------------------------------------------------------------- JSON
def test_export_json_round_trip(tmp_path):
    sos = to_sos(k413d())
    p = export_json(sos, {"loop": "velocity", "nan": math.nan}, tmp_path / "k.json")
    rec = json.loads(p.read_text())
    assert rec["format"] == "flexjoint-sos" and rec["n_sections"] == 3
    assert rec["meta"]["nan"] is None  # strict JSON
    back = load_sos_json(p)
    assert back.sections.tolist() == sos.sections.tolist() and back.dt == sos.dt


def _bad(tmp_path, mutate):
    rec = json.loads(controller_file(tmp_path).read_text())
    mutate(rec)
    p = tmp_path / "bad.json"
    p.write_text(json.dumps(rec))
    return p


# --------------------------------------------------------------------------- bad inputs
def test_export_bad_inputs_name_the_field(tmp_path):
    sos = to_sos(k413d())
    with pytest.raises(InputError, match="^name: must be a C identifier"):
        export_c_header(sos, {}, tmp_path / "a.h", name="9lives")
    with pytest.raises(InputError, match="^name: must not be a C keyword"):
        export_c_header(sos, {}, tmp_path / "a.h", name="double")
    with pytest.raises(InputError, match="^sections: a0"):
        SOS(np.array([[1.0, 0.0, 0.0, 2.0, 0.0, 0.0]]), 0.001)
    with pytest.raises(InputError, match="^sections: must contain finite"):
        SOS(np.array([[np.nan, 0.0, 0.0, 1.0, 0.0, 0.0]]), 0.001)
    with pytest.raises(InputError, match="^dt: "):
        SOS(np.array([[1.0, 0.0, 0.0, 1.0, 0.0, 0.0]]), 0.0)
    with pytest.raises(InputError, match="^Kd: must be a discrete"):
        to_sos(zpk_ss(*K413))
    with pytest.raises(InputError, match="^u: must contain finite"):
        sos_filter(sos, [1.0, math.inf])
    with pytest.raises(InputError, match="^format: must be one of json, c"):
        export_controller(controller_file(tmp_path), FS, "xml", out=tmp_path)
    assert not list(tmp_path.glob("*.h")) and not list(tmp_path.glob("flexjoint_*"))


# --------------------------------------------------------------------------- job and CLI
def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="flexjoint")
    cli_export.add_parser(p.add_subparsers(dest="command", required=True))
    return p


def test_cli_export_writes_both_loops(tmp_path, capsys):
    src = controller_file(tmp_path)
    for fmt, ext in (("json", "json"), ("c", "h")):
        args = _parser().parse_args(
            ["export", str(src), "--fs", "2000", "--format", fmt, "--out", str(tmp_path / fmt)]
        )
        assert args.func(args) == 0
        files = sorted(f.name for f in (tmp_path / fmt).iterdir())
        assert files == [f"flexjoint_position.{ext}", f"flexjoint_velocity.{ext}"]
    out = capsys.readouterr().out
    assert "velocity  controller: 3 sections at 2000 Hz (tustin)" in out
    rec = json.loads((tmp_path / "json" / "flexjoint_velocity.json").read_text())
    assert (
        rec["meta"]["loop"] == "velocity" and rec["meta"]["frequency_check"]["max_rel_diff"] < 0.03
    )
    assert_allclose(rec["meta"]["nyquist_ratio"], 800.0 / (math.pi * FS), rtol=1e-9)


def test_cli_export_help_and_bad_prewarp(tmp_path, capsys):
    with pytest.raises(SystemExit) as exc:
        _parser().parse_args(["export", "--help"])
    assert exc.value.code == 0
    assert "--fs HZ" in capsys.readouterr().out
    args = _parser().parse_args(
        ["export", str(controller_file(tmp_path)), "--fs", "2000", "--format", "c"]
        + ["--method", "tustin", "--prewarp", "1e5", "--out", str(tmp_path / "o")]
    )
    with pytest.raises(InputError, match="^prewarp: must lie in"):
        args.func(args)
    assert not (tmp_path / "o").exists()
    # 100 Hz: the 800 rad/s pole is beyond Nyquist (314 rad/s): refused unless allowed
    base = ["export", str(controller_file(tmp_path)), "--fs", "100", "--format", "json"]
    args = _parser().parse_args([*base, "--loop", "velocity", "--out", str(tmp_path / "o")])
    with pytest.raises(InputError, match=r"^fs: .*2\.55 x the Nyquist"):
        args.func(args)
    args = _parser().parse_args(
        [*base, "--loop", "velocity", "--allow-fast-poles", "--out", str(tmp_path / "o")]
    )
    with pytest.warns(DiscretisationWarning):
        assert args.func(args) == 0
    assert (tmp_path / "o" / "flexjoint_velocity.json").is_file()


def test_export_controller_writes_nothing_if_one_loop_fails(tmp_path):
    src = _bad(tmp_path, lambda r: r["position"]["zpk"].update(gain=math.inf))
    with pytest.raises(InputError, match=r"^position\.zpk\.gain"):
        export_controller(src, FS, "c", out=tmp_path / "o")
    assert not (tmp_path / "o").exists()
