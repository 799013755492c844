"""Tests of flexjoint.discrete.scheduled and cheader_scheduled: the scheduling table of a
schedule.json, its C99 header (compiled, against the Python reference sample by sample),
its JSON, the measured interpolation error and the CLI dispatch."""

from __future__ import annotations

import json
import shutil
import subprocess

import control
import numpy as np
import pytest
from numpy.testing import assert_allclose

from flexjoint.cli.main import build_parser
from flexjoint.controller_file import BlocksRecord, LoopController, PlantRecord
from flexjoint.discrete.cheader_scheduled import scheduled_header_text
from flexjoint.discrete.scheduled import (
    read_scheduled_table,
    scheduled_table,
    write_scheduled_table,
)
from flexjoint.discrete.sections import sos_filter
from flexjoint.errors import InputError
from flexjoint.lti import frequency_response
from flexjoint.models import load_parameter_set
from flexjoint.schedule.file import ScheduleFile, write_schedule_file
from flexjoint.schedule.standard_form import StandardForm
from flexjoint.zpk import Zpk

FS = 2000.0  # drive sample rate (Hz)
C_RTOL = 1e-9  # issue 4: compiled C export vs Python, sample by sample
# the study's three inertias (issue 9) and the default design's measured form (6.6)
JL = (122.082355609927, 463.214956910686, 1647.77302847327)
FORM = StandardForm((-0.689438,), (0.0, -800.0, -0.2439), JL, (20857.3,) * 3)
POSITION = Zpk(22420.0, [-28.0089, -771.534], [-150.70 + 158.52j, -150.70 - 158.52j, -778.25])
# measured with 17 rows at 2 kHz: 1.58e-3 (at Jl = 1185 kg m^2); bound with margin
INTERP_BOUND = 2e-3
# measured 2.74e-2 at Jl_min (Tustin vs continuous up to 0.2 x Nyquist)
DISC_BOUND = 0.03


def schedule() -> ScheduleFile:
    p = load_parameter_set("comau_axis1")
    pars = {k: getattr(p, k) for k in ("Jm", "Jl", "fm", "f", "K", "Kr", "d")}
    pars["Jl"] = JL[1]
    return ScheduleFile(
        "test",
        "standard",
        (JL[0], JL[-1]),
        FORM,
        LoopController("position", POSITION),
        BlocksRecord(Kt=1.0536),
        PlantRecord(parameters=pars),
    )


@pytest.fixture(scope="module")
def table():
    return scheduled_table(schedule(), FS)


def test_table_rows_and_interpolation_error(table):
    c = table.checks
    assert table.n_rows == 17 and table.n_states == 5
    assert table.p[0] == 1.0 / JL[-1] and table.p[-1] == 1.0 / JL[0]
    assert_allclose(np.diff(table.p), np.diff(table.p)[0], rtol=1e-9)  # uniform in p
    print(
        f"interpolation error {c.interpolation_error:.3g} at Jl = {c.interpolation_error_jl:.6g}; "
        f"rows vs continuous {c.discretisation_error:.3g}; position "
        f"{c.position_discretisation_error:.3g}"
    )
    assert c.interpolation_error < INTERP_BOUND
    assert c.discretisation_error < DISC_BOUND
    # 16 midpoints + the three design inertias
    assert len(c.interpolation_points) == 16 + 3
    assert {j for j, _ in c.interpolation_points} >= set(JL)


def test_rows_are_the_continuous_controller_at_their_inertia(table):
    # each row: the discrete equivalent of the frozen zpk controller (6.6) at its inertia
    sf = schedule()
    w = np.logspace(-1, np.log10(0.2 * np.pi * FS), 200)
    for k in (0, 8, 16):
        Jl = 1.0 / table.p[k]
        Kd = control.ss(table.A[k], table.B[k][:, None], table.C[k][None, :], table.D[k], 1 / FS)
        Kc = sf.form.controller(sf.params_at(Jl)).to_ss()
        gd, gc = frequency_response(Kd, w), frequency_response(Kc, w)
        assert np.max(np.abs(gd - gc) / np.abs(gc)) < DISC_BOUND


def test_more_rows_interpolate_better():
    c9 = scheduled_table(schedule(), FS, points=9).checks
    c33 = scheduled_table(schedule(), FS, points=33).checks
    assert c33.interpolation_error < c9.interpolation_error / 4


def test_step_clamps_outside_the_range(table):
    x = (0.1, -0.2, 0.3, 0.05, -0.01)
    assert table.step(x, 1.0, 5000.0) == table.step(x, 1.0, JL[-1])
    assert table.step(x, 1.0, 10.0) == table.step(x, 1.0, JL[0])
    assert table.step(x, 1.0, float("nan")) == table.step(x, 1.0, JL[-1])


C_MAIN = r"""
#include <stdio.h>
#include "sched.h"

int main(int argc, char **argv)
{
    FILE *f;
    double e, jl;
    NAME_velocity_state s;
    NAME_position_state q;
    if (argc != 2 || (f = fopen(argv[1], "r")) == NULL) {
        return 2;
    }
    NAME_velocity_init(&s);
    NAME_position_init(&q);
    while (fscanf(f, "%lf %lf", &e, &jl) == 2) {
        const double u = NAME_velocity_step(&s, e, jl);
        printf("%.17g %.17g\n", u, NAME_position_step(&q, e));
    }
    fclose(f);
    return 0;
}
"""


@pytest.mark.parametrize(
    ("method", "prewarp"), [("tustin", None), ("zoh", None), ("tustin", 900.0)]
)
def test_c_header_compiled_matches_python_sample_by_sample(tmp_path, table, method, prewarp):
    if (method, prewarp) != ("tustin", None):
        table = scheduled_table(schedule(), FS, method=method, prewarp=prewarp, points=9)
    cc = shutil.which("cc") or shutil.which("gcc") or shutil.which("clang")
    if cc is None:
        pytest.skip("no C compiler (cc, gcc or clang) on PATH")
    name = "fj_sched"
    (tmp_path / "sched.h").write_text(scheduled_header_text(table, {"test": "c"}, name))
    (tmp_path / "main.c").write_text(C_MAIN.replace("NAME", name))
    n = 3000
    t = np.arange(n) / FS
    e = np.random.default_rng(20261217).standard_normal(n) + np.sin(2 * np.pi * 7 * t)
    # Jl sweeps the range and beyond it (clamped) back and forth, log-uniformly
    jl = np.exp(np.interp(np.sin(2 * np.pi * t / t[-1]), [-1, 1], np.log([100.0, 2000.0])))
    (tmp_path / "in.txt").write_text(
        "".join(f"{a:.17g} {b:.17g}\n" for a, b in zip(e, jl, strict=True))
    )
    exe = tmp_path / "sched_test"
    flags = ["-std=c99", "-O2", "-Wall", "-Wextra", "-pedantic", "-Werror", "-ffp-contract=off"]
    subprocess.run([cc, *flags, "-o", str(exe), str(tmp_path / "main.c")], check=True)
    out = subprocess.run([str(exe), str(tmp_path / "in.txt")], check=True, capture_output=True)
    y = np.array([float(v) for v in out.stdout.split()]).reshape(-1, 2)
    assert y.shape == (n, 2)
    u_py = table.simulate(e, jl)
    rv_py = sos_filter(table.position, e)
    for got, ref in ((y[:, 0], u_py), (y[:, 1], rv_py)):
        rel = np.abs(got - ref) / np.maximum(np.abs(ref), np.finfo(float).tiny)
        print(f"C vs Python: max relative difference {rel.max():.3g}")
        assert_allclose(got, ref, rtol=C_RTOL, atol=0)


def test_header_states_the_conventions(table):
    text = scheduled_header_text(table, {}, "fj")
    assert "does not clip" in text and "interpolation\n *   error 0.00158 (largest" in text
    assert "static const double fj_A[FJ_N_ROWS][FJ_N_STATES][FJ_N_STATES]" in text
    body = text.split("fj_p[FJ_N_ROWS] = {")[1].split("};")[0]
    assert [float(v) for v in body.split(",")] == table.p.tolist()  # round-trip decimals


def test_json_round_trip(tmp_path, table):
    path = write_scheduled_table(table, tmp_path / "t.json", {"src": "test"})
    back = read_scheduled_table(path)
    for k in ("p", "A", "B", "C", "D"):
        assert np.array_equal(getattr(back, k), getattr(table, k))
    assert np.array_equal(back.position.sections, table.position.sections)
    assert back.checks.interpolation_error == table.checks.interpolation_error
    rec = json.loads(path.read_text())
    assert rec["format"] == "flexjoint.scheduled-table" and rec["version"] == 1
    rec["velocity"]["A"][3] = [[0.0]]
    (tmp_path / "bad.json").write_text(json.dumps(rec))
    with pytest.raises(InputError, match="^velocity.A: "):
        read_scheduled_table(tmp_path / "bad.json")
    rec["format"] = "flexjoint-sos"
    (tmp_path / "bad.json").write_text(json.dumps(rec))
    with pytest.raises(InputError, match="^format: "):
        read_scheduled_table(tmp_path / "bad.json")


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"points": 1}, "points"),
        ({"points": 2.5}, "points"),
        ({"points": True}, "points"),
        ({"method": "euler"}, "method"),
        ({"prewarp": 1e5}, "prewarp"),
        ({"max_fraction": 1.5}, "max_fraction"),
    ],
)
def test_bad_arguments_name_their_field(kwargs, field):
    with pytest.raises(InputError, match=f"^{field}: "):
        scheduled_table(schedule(), FS, **kwargs)


def test_slow_sample_rate_and_non_affine_form_are_refused():
    # 100 Hz: Nyquist 314 rad/s, below the 800 rad/s pole (the fixed export's guard)
    with pytest.raises(InputError, match=r"^fs: .*x the Nyquist"):
        scheduled_table(schedule(), 100.0)
    sf = schedule()
    pchip = StandardForm(FORM.zeros, FORM.poles, FORM.jl, FORM.gains, "pchip-log")
    bad = ScheduleFile(sf.name, sf.family, sf.range, pchip, sf.position, sf.blocks, sf.plant)
    with pytest.raises(InputError, match="^standard_form.interpolation: "):
        scheduled_table(bad, FS)
    with pytest.raises(InputError, match="^schedule: "):
        scheduled_table({"form": FORM}, FS)


def test_cli_export_dispatches_on_the_format(tmp_path, capsys):
    src = write_schedule_file(schedule(), tmp_path / "schedule.json")
    for fmt, ext in (("c", "h"), ("json", "json")):
        argv = ["export", str(src), "--fs", "2000", "--format", fmt, "--points", "9"]
        args = build_parser().parse_args([*argv, "--out", str(tmp_path / fmt)])
        assert args.func(args) == 0
        assert [f.name for f in (tmp_path / fmt).iterdir()] == [f"flexjoint_schedule.{ext}"]
    out = capsys.readouterr().out
    assert "scheduling table, 9 rows x 5 states at 2000 Hz (tustin)" in out
    assert read_scheduled_table(tmp_path / "json" / "flexjoint_schedule.json").n_rows == 9
    base = ["export", str(src), "--fs", "2000", "--format", "c", "--out", str(tmp_path / "x")]
    for extra, field in ((["--loop", "velocity"], "--loop"), (["--points", "0"], "points")):
        args = build_parser().parse_args([*base, *extra])
        with pytest.raises(InputError, match=f"^{field}: "):
            args.func(args)
    assert not (tmp_path / "x").exists()


def test_cli_points_is_refused_for_a_controller_json(tmp_path):
    src = tmp_path / "c.json"
    src.write_text('{"velocity": {"zpk": {"gain": 5.0, "zeros": [], "poles": [[-8, 0]]}}}')
    args = build_parser().parse_args(
        ["export", str(src), "--fs", "2000", "--format", "c", "--points", "9"]
    )
    with pytest.raises(InputError, match="^--points: "):
        args.func(args)
