"""Tests of flexjoint.discrete.cheader: the exported C99 header, compiled, must match
the Python reference (flexjoint.discrete.sections.sos_filter) to 1e-9 relative."""

from __future__ import annotations

import shutil
import subprocess

import control
import numpy as np
import pytest
import scipy.signal as sg
from numpy.testing import assert_allclose

from flexjoint.discrete.cheader import c_header_text, export_c_header
from flexjoint.discrete.discretise import discretize
from flexjoint.discrete.sections import sos_filter, to_sos
from flexjoint.errors import InputError
from flexjoint.lti import zpk_ss

FS = 2000.0  # drive sample rate (Hz)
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


def test_c_header_bad_name_is_refused(tmp_path):
    sos = to_sos(k413d())
    with pytest.raises(InputError, match="^name: must be a C identifier"):
        export_c_header(sos, {}, tmp_path / "a.h", name="9lives")
    with pytest.raises(InputError, match="^name: must not be a C keyword"):
        export_c_header(sos, {}, tmp_path / "a.h", name="double")
    assert not list(tmp_path.glob("*.h"))
