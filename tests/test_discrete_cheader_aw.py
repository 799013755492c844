"""Tests of flexjoint.discrete.cheader_aw: the C99 header of a controller with
anti-windup, compiled, against its Python reference on a run where the torque saturates."""

from __future__ import annotations

import shutil
import subprocess

import control
import numpy as np
import pytest
import scipy.signal as sg
from numpy.testing import assert_allclose

from flexjoint.discrete.cheader_aw import (
    antiwindup_filter,
    antiwindup_header_text,
    export_antiwindup_header,
)
from flexjoint.discrete.discretise import discretize
from flexjoint.errors import InputError
from flexjoint.lti import zpk_ss
from flexjoint.simulate.antiwindup import AntiWindup, conditioning_gain, observer_gain

FS = 2000.0  # drive sample rate (Hz)
C_RTOL = 1e-9  # issue 11: compiled C export with anti-windup vs Python, sample by sample
N_SAMPLES = 2000
LIMIT = 25.0  # N m, the study's torque limit
# (4.13), the chapter-4 velocity controller (with an integrator)
K413 = (
    134.22,
    [-0.8279, -0.3794, *np.roots([1.0, 112.6, 2.808e4])],
    [0.0, -800.0, -0.2439, *np.roots([1.0, 58.18, 1.455e4])],
)

C_MAIN = r"""
#include <stdio.h>
#include "ctrl.h"

int main(int argc, char **argv)
{
    FILE *f;
    double e;
    NAME_state s, t;
    if (argc != 2 || (f = fopen(argv[1], "r")) == NULL) {
        return 2;
    }
    NAME_init(&s);
    NAME_init(&t);
    while (fscanf(f, "%lf", &e) == 1) {
        /* the clipping step, and the two-phase form fed with half the command */
        const double u = NAME_step(&s, e);
        const double v = NAME_output(&t, e);
        NAME_update(&t, e, 0.5 * v);
        printf("%.17g %.17g\n", u, v);
    }
    fclose(f);
    return 0;
}
"""


def controller() -> control.StateSpace:
    return discretize(zpk_ss(*K413), FS, method="tustin")


def errors() -> np.ndarray:
    """A +-150 rad/s speed-error square wave (0.25 s half periods) plus seeded noise
    and a 1-500 Hz chirp: the integrator drives the torque well beyond the limit."""
    t = np.arange(N_SAMPLES) / FS
    noise = np.random.default_rng(20261217).standard_normal(N_SAMPLES)
    square = np.where(np.floor(t / 0.25) % 2 == 0, 150.0, -150.0)
    return square + 20.0 * (noise + sg.chirp(t, f0=1.0, t1=t[-1], f1=500.0))


def gains(K: control.StateSpace) -> dict[str, np.ndarray]:
    A, B, C, D = K.A, K.B, K.C, K.D
    dt = float(K.dt)
    return {
        "conditioning": conditioning_gain(A, B, C, D, dt=dt)[0],
        "observer": observer_gain(A, B, C, rho=1.0, dt=dt)[0],
    }


@pytest.mark.parametrize("scheme", ["conditioning", "observer"])
def test_antiwindup_header_compiled_matches_python_when_saturated(tmp_path, scheme):
    cc = shutil.which("cc") or shutil.which("gcc") or shutil.which("clang")
    if cc is None:
        pytest.skip("no C compiler (cc, gcc or clang) on PATH")
    K = controller()
    gain = gains(K)[scheme]
    name = "fj_aw"
    export_antiwindup_header(K, gain, LIMIT, {"test": scheme}, tmp_path / "ctrl.h", name=name)
    (tmp_path / "main.c").write_text(C_MAIN.replace("NAME", name))
    e = errors()
    (tmp_path / "e.txt").write_text("".join(f"{x:.17g}\n" for x in e))
    exe = tmp_path / "aw_test"
    flags = ["-std=c99", "-O2", "-Wall", "-Wextra", "-pedantic", "-Werror", "-ffp-contract=off"]
    subprocess.run([cc, *flags, "-o", str(exe), str(tmp_path / "main.c")], check=True)
    out = subprocess.run([str(exe), str(tmp_path / "e.txt")], check=True, capture_output=True)
    cols = np.array([float(v) for v in out.stdout.split()]).reshape(-1, 2)
    assert cols.shape[0] == N_SAMPLES
    cmd, applied = antiwindup_filter(K, gain, e, LIMIT)
    # the run saturates for a good part of it, so the anti-windup term is active
    assert np.mean(np.abs(cmd) > LIMIT) > 0.1
    rel = np.abs(cols[:, 0] - applied) / np.maximum(np.abs(applied), np.finfo(float).tiny)
    print(f"C vs Python ({scheme}): max relative difference {rel.max():.3g}")
    assert_allclose(cols[:, 0], applied, rtol=C_RTOL, atol=0)
    cmd2, _ = antiwindup_filter(K, gain, e, LIMIT, applied=None)
    v_py, _ = _two_phase(K, gain, e)
    assert_allclose(cols[:, 1], v_py, rtol=C_RTOL, atol=0)
    assert_allclose(cmd2, cmd, rtol=0, atol=0)


def _two_phase(K, gain, e):
    """The reference of the two-phase form: update with half the command each sample."""
    A, B, C, D = (np.asarray(M, float) for M in (K.A, K.B, K.C, K.D))
    x = np.zeros(K.nstates)
    out = []
    for ek in e:
        u = 0.0
        for j in range(K.nstates):
            u = u + C[0, j] * x[j]
        u = u + D[0, 0] * ek
        out.append(u)
        d = 0.5 * u - u
        x = np.array([_row(B[i, 0] * ek + gain[i] * d, A[i], x) for i in range(K.nstates)])
    return np.array(out), None


def _row(acc, a, x):
    for j in range(x.size):
        acc = acc + a[j] * x[j]
    return acc


def test_antiwindup_filter_agrees_with_the_two_input_system():
    # independent formulation: AntiWindup.apply gives [e, u_applied] -> u (A - L C, ...)
    K = controller()
    gain = gains(K)["conditioning"]
    e = errors()[:400]
    cmd, applied = antiwindup_filter(K, gain, e, LIMIT)
    Kaw = AntiWindup("conditioning", gain, 1.0 / FS, "test").apply(K)
    r = control.forced_response(Kaw, U=np.vstack([e, applied]))
    # reference: python-control's state-space recursion on the same inputs (round-off only)
    assert_allclose(np.asarray(r.outputs).reshape(-1), cmd, rtol=1e-9, atol=1e-9 * LIMIT)


def test_antiwindup_header_refuses_bad_input():
    K = controller()
    with pytest.raises(InputError, match="^antiwindup.gain: must be 5 finite numbers"):
        antiwindup_header_text(K, [1.0, 2.0], LIMIT, {})
    with pytest.raises(InputError, match="^limit: must be finite"):
        antiwindup_header_text(K, None, float("inf"), {})
    with pytest.raises(InputError, match="^controller: must be a discrete-time"):
        antiwindup_header_text(zpk_ss(*K413), None, LIMIT, {})
