"""Plot structure (axes, lines, loci, labels, units), not pixels; atomic saving."""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import control
import numpy as np
import pytest
from numpy.testing import assert_allclose

from flexjoint.analysis.nichols_loci import s_locus_curve, t_locus_curve
from flexjoint.errors import InputError
from flexjoint.plots import (
    _common,
    bode_plot,
    frequency_grid,
    nichols_curve,
    nichols_plot,
    save_figure,
    step_plot,
    weights_plot,
)
from flexjoint.plots._common import frequency_response, unwrapped_phase_deg
from flexjoint.plots.nichols import CRITICAL_GID, LOCUS_GID_S, LOCUS_GID_T

PLOTS_DIR = Path(_common.__file__).resolve().parent
SRC_DIR = PLOTS_DIR.parent
RTOL_RESP = 1e-10  # batched C (xI-A)^-1 B + D vs python-control's own evaluation
TP0, SP0 = 1.0487, 1.3611  # SPEC (1.11)

# motor-angle plant (2.19), and a simple type-1 loop
G_MOTOR = control.tf([200.0, 200.0 * 40.5, 200.0 * 5e4], np.polymul([1, 1, 0], [1, 56.7, 7e4]))
L1 = control.ss(control.tf([4.0], [1.0, 2.0, 0.0]))


def _labels(ax):
    return [line.get_label() for line in ax.get_lines()]


# --- lazy import -----------------------------------------------------------


@pytest.mark.slow  # a fresh interpreter importing python-control takes a few seconds
def test_plots_import_adds_no_matplotlib_module():
    # python-control 0.10 imports matplotlib.pyplot itself, so the check is that
    # importing flexjoint.plots (and the rest of flexjoint) loads no further
    # matplotlib module beyond what `import control` already loaded.
    code = (
        "import sys, control\n"
        "before = {m for m in sys.modules if m.startswith('matplotlib')}\n"
        "import flexjoint.plots, flexjoint.analysis.nichols_loci\n"
        "after = {m for m in sys.modules if m.startswith('matplotlib')}\n"
        "print(sorted(after - before))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"


def _module_level_imports(path):
    """Modules imported outside function bodies (TYPE_CHECKING blocks excluded)."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    # only statements outside function bodies: walk top-level and class bodies
    top = []
    stack = list(tree.body)
    while stack:
        node = stack.pop()
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
            continue
        if isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test):
            continue
        if isinstance(node, ast.Import):
            top += [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom) and node.module:
            top.append(node.module)
        for field in ("body", "orelse", "handlers", "finalbody"):
            stack.extend(getattr(node, field, []) or [])
    return top


def test_no_module_level_matplotlib_import_anywhere_in_flexjoint():
    offenders = []
    for path in sorted(SRC_DIR.rglob("*.py")):
        mods = _module_level_imports(path)
        if any(m == "matplotlib" or m.startswith("matplotlib.") for m in mods):
            offenders.append(str(path.relative_to(SRC_DIR)))
    assert offenders == []


def test_matplotlib_imported_only_under_plots():
    offenders = []
    for path in sorted(SRC_DIR.rglob("*.py")):
        if PLOTS_DIR in path.parents:
            continue
        tree = ast.parse(path.read_text(encoding="utf-8"))
        for node in ast.walk(tree):
            names = (
                [a.name for a in node.names]
                if isinstance(node, ast.Import)
                else [node.module or ""]
                if isinstance(node, ast.ImportFrom)
                else []
            )
            if any(n.split(".")[0] == "matplotlib" for n in names):
                offenders.append(str(path.relative_to(SRC_DIR)))
    assert offenders == []


# --- frequency helpers -----------------------------------------------------


def test_frequency_grid_covers_roots_and_resonance():
    w = frequency_grid([G_MOTOR])
    # roots: 1, |-28.35 +- 263.05j| = 264.58 (2.20-2.24), zeros |.| = 223.6
    assert w[0] <= 0.1 and w[-1] >= 2645.0
    assert np.all(np.diff(w) > 0)
    wn = 264.5751
    near = w[np.abs(w - wn) < 0.1072 * wn]
    assert near.size > 50  # dense grid across the half-power band of the resonance


def test_frequency_grid_discrete_stops_at_nyquist():
    Gd = control.c2d(control.tf([1.0], [1.0, 1.0]), 0.01)
    w = frequency_grid([Gd])
    assert_allclose(w[-1], np.pi / 0.01, rtol=1e-12)


def test_frequency_response_batched_matches_python_control():
    w = np.logspace(-2, 4, 400)
    ss = control.ss(G_MOTOR)
    # independent computation: python-control's per-frequency evaluation
    assert_allclose(frequency_response(ss, w), np.asarray(ss(1j * w)).ravel(), rtol=RTOL_RESP)
    assert_allclose(
        frequency_response(G_MOTOR, w), np.asarray(G_MOTOR(1j * w)).ravel(), rtol=RTOL_RESP
    )


def test_frequency_response_discrete_matches_python_control():
    Gd = control.c2d(control.ss(G_MOTOR), 1e-3, method="tustin")
    w = np.logspace(-1, np.log10(np.pi / 1e-3), 300)
    ref = control.frequency_response(Gd, w).complex.ravel()  # independent evaluation
    # Tustin puts zeros at z = -1: the response at Nyquist is a numerical zero
    atol = 1e-12 * np.max(np.abs(ref))
    assert_allclose(frequency_response(Gd, w), ref, rtol=RTOL_RESP, atol=atol)


def test_unwrapped_phase_is_continuous_and_anchored():
    # type-2 loop with a PI zero: starts at -180 deg, never jumps by ~360
    L = control.ss(control.tf([0.02, 0.04], [1.0, 0.0]) * G_MOTOR)
    w = frequency_grid([L])
    ph = unwrapped_phase_deg(frequency_response(L, w))
    assert abs(ph[0] + 180.0) < 5.0
    assert np.max(np.abs(np.diff(ph))) < 90.0


# --- Bode ------------------------------------------------------------------


def test_bode_plot_structure_and_units():
    fig = bode_plot({"G": G_MOTOR, "L": L1}, title="plant")
    mag, ph = fig.axes
    assert len(fig.axes) == 2
    assert _labels(mag) == ["G", "L"] and _labels(ph) == ["G", "L"]
    assert mag.get_ylabel() == "Magnitude [dB]" and ph.get_ylabel() == "Phase [deg]"
    assert "rad/s" in ph.get_xlabel() and mag.get_xscale() == "log"
    assert [t.get_text() for t in mag.get_legend().get_texts()] == ["G", "L"]
    # the drawn magnitude is 20 log10 |G(jw)| (independent: python-control evaluation)
    x, y = mag.get_lines()[0].get_data()
    assert_allclose(y, 20 * np.log10(np.abs(np.asarray(G_MOTOR(1j * x)).ravel())), rtol=1e-10)


def test_bode_plot_user_omega_and_bad_input():
    w = np.logspace(-1, 2, 50)
    fig = bode_plot({"L": L1}, w)
    assert_allclose(fig.axes[0].get_lines()[0].get_xdata(), w, rtol=0)
    with pytest.raises(InputError, match="omega"):
        bode_plot({"L": L1}, [1.0, -1.0])
    with pytest.raises(InputError, match="systems"):
        bode_plot({})
    with pytest.raises(InputError, match="SISO"):
        bode_plot({"M": control.ss(np.eye(2) * -1, np.eye(2), np.eye(2), np.zeros((2, 2)))})


def test_weights_plot_draws_each_closed_loop_against_its_bound():
    S, T = control.feedback(1, L1), control.feedback(L1, 1)
    # SPEC (2.30) and (2.31)
    WS_inv = control.tf([1.3611, 1.3611 * 0.0003, 0.0], [1.0, 2.857, 4.083])
    WT_inv = control.tf([1.0487], [0.01, 0.2, 1.0])
    fig = weights_plot(S, T, WS_inv, WT_inv, Sp0=SP0, Tp0=TP0)
    ax_s, ax_t = fig.axes
    assert _labels(ax_s)[:2] == ["|S|", "$|W_S^{-1}|$"]
    assert _labels(ax_t)[:2] == ["|T|", "$|W_T^{-1}|$"]
    assert "2.68 dB" in _labels(ax_s)[2] and "0.41 dB" in _labels(ax_t)[2]
    assert ax_s.get_ylabel() == "|S| [dB]" and ax_t.get_ylabel() == "|T| [dB]"
    x, y = ax_s.get_lines()[1].get_data()
    assert_allclose(y, 20 * np.log10(np.abs(np.asarray(WS_inv(1j * x)).ravel())), rtol=1e-10)


def test_weights_plot_overlays_several_designs():
    L2 = control.ss(control.tf([2.0], [1.0, 2.0, 0.0]))
    S = {"a": control.feedback(1, L1), "b": control.feedback(1, L2)}
    T = {"a": control.feedback(L1, 1), "b": control.feedback(L2, 1)}
    fig = weights_plot(S, T, control.tf([1.0, 0.0], [1.0, 1.0]), control.tf([10.0], [1.0, 10.0]))
    assert _labels(fig.axes[0]) == ["|S| a", "|S| b", "$|W_S^{-1}|$"]
    with pytest.raises(InputError, match="Sp0"):
        weights_plot(S, T, control.tf([1.0], [1.0]), control.tf([1.0], [1.0]), Sp0=-1.0)


# --- Nichols ---------------------------------------------------------------


def test_nichols_plot_draws_loops_both_loci_and_critical_point():
    fig = nichols_plot({"L": L1}, Tp0=TP0, Sp0=SP0)
    (ax,) = fig.axes
    labels = _labels(ax)
    assert "L" in labels
    assert "|T| = 0.41 dB" in labels and "|S| = 2.68 dB" in labels  # 20 log10 of (1.11)
    assert ax.get_xlabel() == "Open-loop phase [deg]"
    assert ax.get_ylabel() == "Open-loop gain [dB]"
    gids = [line.get_gid() for line in ax.get_lines()]
    assert LOCUS_GID_T in gids and LOCUS_GID_S in gids and CRITICAL_GID in gids
    crit = [line for line in ax.get_lines() if line.get_gid() == CRITICAL_GID][0]
    assert_allclose(np.asarray(crit.get_data(), dtype=float).ravel(), [-180.0, 0.0], atol=0)
    # the drawn loci are the computed ones (nichols_loci)
    tl = [line for line in ax.get_lines() if line.get_gid() == LOCUS_GID_T][0]
    ph, g = t_locus_curve(TP0)
    assert_allclose(tl.get_ydata(), g, rtol=0)
    sl = [line for line in ax.get_lines() if line.get_gid() == LOCUS_GID_S][0]
    assert_allclose(sl.get_ydata(), s_locus_curve(SP0)[1], rtol=0)
    legend = [t.get_text() for t in ax.get_legend().get_texts()]
    assert legend.count("|T| = 0.41 dB") == 1 and legend.count("|S| = 2.68 dB") == 1


def test_nichols_plot_loop_curve_is_the_open_loop_response():
    fig = nichols_plot({"L": L1})
    line = [ln for ln in fig.axes[0].get_lines() if ln.get_label() == "L"][0]
    x, y = line.get_data()
    ph, g = nichols_curve(L1, frequency_grid([L1]))
    assert_allclose(x, ph, rtol=0)
    assert_allclose(y, g, rtol=0)
    # independent: 1 + L = 0 never; phase of 4/(jw(jw+2)) = -90 - atan(w/2)
    w = frequency_grid([L1])
    assert_allclose(x, -90.0 - np.rad2deg(np.arctan(w / 2.0)), atol=1e-9)


def test_nichols_plot_family_uses_one_collection_per_label():
    rng = np.random.default_rng(1)
    fam = [
        control.ss(control.tf([k], [1.0, a, 0.0]))
        for k, a in zip(rng.uniform(2, 8, 200), rng.uniform(0.5, 2, 200), strict=True)
    ]
    fig = nichols_plot({"samples": fam, "nominal": L1}, Tp0=TP0, Sp0=SP0)
    ax = fig.axes[0]
    assert len(ax.collections) == 1
    lc = ax.collections[0]
    assert lc.get_label() == "samples" and len(lc.get_segments()) == 200
    legend = [t.get_text() for t in ax.get_legend().get_texts()]
    assert "samples" in legend and "nominal" in legend


def test_nichols_plot_repeats_loci_over_wide_phase_range():
    # 1/(s (s+1)^4) heads for -450 deg: loci and critical point repeat every 360 deg
    L = control.ss(control.tf([0.3], np.polymul([1.0, 0.0], np.poly([-1.0] * 4))))
    ax = nichols_plot({"L": L}, Tp0=TP0, Sp0=SP0).axes[0]
    assert ax.get_xlim()[0] < -360.0  # data beyond -360 within the default gain window
    ax = nichols_plot({"L": L}, Tp0=TP0, Sp0=SP0, phase_lim=(-720.0, 0.0)).axes[0]
    crit = [line for line in ax.get_lines() if line.get_gid() == CRITICAL_GID]
    assert sorted(float(line.get_xdata()[0]) for line in crit) == [-540.0, -180.0]
    tl = [line for line in ax.get_lines() if line.get_gid() == LOCUS_GID_T]
    assert len(tl) == 2
    assert_allclose(tl[0].get_xdata() - tl[1].get_xdata(), -360.0, rtol=0, atol=1e-12)
    legend = [t.get_text() for t in ax.get_legend().get_texts()]
    assert legend.count("|T| = 0.41 dB") == 1 and legend.count("|S| = 2.68 dB") == 1
    assert ax.get_xlim() == (-720.0, 0.0)


def test_nichols_plot_bad_input():
    with pytest.raises(InputError, match="Tp0"):
        nichols_plot({"L": L1}, Tp0=0.0)
    with pytest.raises(InputError, match="Sp0"):
        nichols_plot({"L": L1}, Sp0=float("nan"))
    with pytest.raises(InputError, match="loops"):
        nichols_plot({"L": []})
    with pytest.raises(InputError, match="loops"):
        nichols_plot({"L": 3.0})
    with pytest.raises(InputError, match="phase_lim: must be finite with low < high"):
        nichols_plot({"L": L1}, phase_lim=(0.0, -360.0))


def test_nichols_plot_default_limits_ignore_extreme_gains():
    # type-2 loop: gain > 200 dB at the lowest grid frequency; the automatic
    # y-range only uses points within GAIN_WINDOW_DB, and the critical point is in view
    L = control.ss(control.tf([0.02, 0.04], [1.0, 0.0]) * G_MOTOR)
    ax = nichols_plot({"L": L}, Tp0=TP0, Sp0=SP0).axes[0]
    lo, hi = ax.get_ylim()
    assert -90.0 <= lo < 0.0 < hi <= 90.0
    assert ax.get_xlim()[0] < -180.0 < ax.get_xlim()[1]
    ax = nichols_plot({"L": L}, gain_lim=(-300.0, 300.0)).axes[0]
    assert ax.get_ylim() == (-300.0, 300.0)


# --- step ------------------------------------------------------------------


def test_step_plot_lti_and_arrays_with_specs():
    T = control.feedback(L1, 1)
    t = np.linspace(0.0, 5.0, 200)
    y = 1.0 - np.exp(-t)
    fig = step_plot(
        {"T": T, "first order": (t, y)},
        spec_overshoot=0.1,
        spec_rise_time=0.5,
        spec_settling_time=1.5,
        t_final=5.0,
    )
    (ax,) = fig.axes
    labels = _labels(ax)
    assert labels[:2] == ["T", "first order"]
    # final values differ (DC gain 1 vs last sample 1-e^-5) -> one line each
    finals = [ln for ln in ax.get_lines() if ln.get_label().startswith("final value")]
    assert len(finals) == 2
    assert_allclose(finals[0].get_ydata()[0], 1.0, rtol=1e-12)  # DC gain of T (type 1)
    assert_allclose(finals[1].get_ydata()[0], 1.0 - np.exp(-5.0), rtol=1e-12)
    assert any(lab.startswith("overshoot limit 10 %") for lab in labels)
    assert "rise-time limit 0.5 s" in labels and "settling-time limit 1.5 s" in labels
    assert ax.get_xlabel() == "Time t [s]" and ax.get_ylabel() == "Output [rad]"


def test_step_plot_common_final_value_and_overshoot_line():
    T = control.feedback(L1, 1)
    fig = step_plot({"T": T}, spec_overshoot=0.1, t_final=6.0)
    ax = fig.axes[0]
    over = [ln for ln in ax.get_lines() if ln.get_label().startswith("overshoot")][0]
    assert_allclose(over.get_ydata()[0], 1.1, rtol=1e-12)  # (1 + 0.1) x DC gain 1
    x, y = ax.get_lines()[0].get_data()
    assert_allclose(x[-1], 6.0, rtol=1e-12)  # the requested t_final
    # T = 4/(s^2 + 2 s + 4): zeta = 0.5, wn = 2, so |y(6) - 1| <= exp(-6)/sqrt(0.75) < 3e-3
    assert_allclose(y[-1], 1.0, atol=3e-3)


def test_step_plot_bad_input():
    with pytest.raises(InputError, match="spec_overshoot"):
        step_plot({"T": control.feedback(L1, 1)}, spec_overshoot=1.5)
    with pytest.raises(InputError, match=r"responses\['x'\]"):
        step_plot({"x": (np.arange(3.0), np.arange(4.0))})
    with pytest.raises(InputError, match="final_value"):
        step_plot({"T": control.feedback(L1, 1)}, final_value=float("inf"))


# --- saving ----------------------------------------------------------------


def _small_figure():
    fig, axes = _common.new_figure(figsize=(3.0, 2.0))
    axes[0, 0].plot([0.0, 1.0], [0.0, 1.0], label="x")
    return fig


@pytest.mark.parametrize(
    "suffix,magic", [(".svg", b"<?xml"), (".png", b"\x89PNG"), (".SVG", b"<?xml")]
)
def test_save_figure_by_suffix(tmp_path, suffix, magic):
    fig = _small_figure()
    p = save_figure(fig, tmp_path / f"bode{suffix}")
    assert p.read_bytes().startswith(magic)
    assert [f.name for f in tmp_path.iterdir()] == [f"bode{suffix}"]


def test_save_figure_svg_is_reproducible(tmp_path):
    # two identically built figures give byte-identical SVG (fixed id salt, no date)
    a = save_figure(nichols_plot({"L": L1}, Tp0=TP0), tmp_path / "a.svg").read_bytes()
    b = save_figure(nichols_plot({"L": L1}, Tp0=TP0), tmp_path / "b.svg").read_bytes()
    assert a == b and b"<dc:date>" not in a


def test_save_figure_unknown_suffix_and_missing_dir(tmp_path):
    fig = _small_figure()
    with pytest.raises(InputError, match=r"path: suffix must be one of \['.png', '.svg'\]"):
        save_figure(fig, tmp_path / "x.pdf")
    with pytest.raises(InputError, match="directory does not exist"):
        save_figure(fig, tmp_path / "nope" / "x.svg")


def test_save_figure_failure_leaves_no_partial_file(tmp_path, monkeypatch):
    fig = _small_figure()
    target = tmp_path / "fig.svg"
    target.write_text("old")

    def boom(self, fh, **kw):
        fh.write(b"<?xml partial")
        raise RuntimeError("disk full")

    monkeypatch.setattr(type(fig), "savefig", boom)
    with pytest.raises(RuntimeError, match="disk full"):
        save_figure(fig, target)
    assert [f.name for f in tmp_path.iterdir()] == ["fig.svg"]
    assert target.read_text() == "old"  # previous content untouched
