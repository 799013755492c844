"""Figures of the automatic design (flexjoint.plots.autodesign): axes layout, what is
drawn, and refused input."""

import numpy as np
import pytest

from flexjoint.errors import InputError
from flexjoint.plots.autodesign import (
    load_step_plot,
    loop_shapes_plot,
    margins_plot,
    nichols_family_plot,
    path_plot,
    rated_step_plot,
)

W = np.logspace(-1, 3, 50)


def test_path_plot_marks_failed_runs_and_met_runs():
    fig = path_plot({"run": [0, 1, 2], "violation": [np.inf, 0.4, -0.1],
                     "gamma_v": [np.nan, 1.0, 1.0], "gamma_p": [np.nan, 1.1, 1.2],
                     "binding": ["synthesis", "rise_time", "overshoot"]})  # fmt: skip
    labels = [ln.get_label() for ln in fig.axes[0].lines]
    assert "every spec met (search set)" in labels and "no controller (synthesis failed)" in labels
    assert len(fig.axes[0].texts) == 3  # one binding name per run


def test_path_plot_refuses_mismatched_lengths():
    with pytest.raises(InputError, match="path.binding"):
        path_plot({"run": [0, 1], "violation": [1.0, 0.5], "gamma_v": [1, 1],
                   "gamma_p": [1, 1], "binding": ["overshoot"]})  # fmt: skip


def test_loop_shapes_grid_is_loops_by_three():
    one = {"curves": {"S": {"nominal": W / (1 + W)}, "T": {"nominal": 1 / (1 + W)}},
           "bounds": {"S": {"|W1|^-1": 2 * W}}}  # fmt: skip
    loops = {"velocity": one, "position": one}
    fig = loop_shapes_plot(W, loops)
    assert len(fig.axes) == 6
    assert fig.axes[2].texts[0].get_text() == "no weight on |K S|"
    with pytest.raises(InputError, match="omega|values"):
        loop_shapes_plot(W[:3], loops)


def test_nichols_family_repeats_loci_and_marks_critical_point():
    ph = np.linspace(-90.0, -400.0, 30)
    g = np.linspace(40.0, -40.0, 30)
    lph = np.linspace(-360.0, 0.0, 20)
    fig = nichols_family_plot({"position": {"family": (np.vstack([ph, ph]), np.vstack([g, g])),
                                            "curves": {"nominal": (ph, g)},
                                            "loci": {"|T| = 0.4 dB": (lph, 0 * lph)}}})  # fmt: skip
    ax = fig.axes[0]
    assert len(ax.collections) >= 1  # the family is one LineCollection
    crit = [ln for ln in ax.lines if ln.get_marker() == "+"]
    assert len(crit) == 2  # -180 and -540 deg are both in the phase range


def test_rated_step_draws_the_torque_limit_and_skips_failed_runs():
    t = np.linspace(0, 1, 11)
    steps = {"a": {"t": t, "qm": t, "link": t, "torque": 5 * t}, "b": {"error": "unstable"}}
    fig = rated_step_plot(steps, 25.0)
    ys = sorted(ln.get_ydata()[0] for ln in fig.axes[1].lines if len(ln.get_ydata()) == 2)
    assert ys == [-25.0, 25.0]
    assert "not simulated: 1" in fig.axes[0].get_title()


def test_load_step_band_is_two_percent_of_the_first_peak():
    t = np.linspace(0, 3, 31)
    fig = load_step_plot({"w": {"t": t, "error": -t * np.exp(-4 * t), "peak": 0.09,
                                "recovery": 1.5}})  # fmt: skip
    levels = sorted(ln.get_ydata()[0] for ln in fig.axes[0].lines if len(ln.get_ydata()) == 2)
    np.testing.assert_allclose(levels[0], -0.02 * 0.09, rtol=1e-12)
    with pytest.raises(InputError, match="load"):
        load_step_plot({})


def test_margins_plot_groups_and_floor():
    m = {"Jl": [122.0, 500.0, 1647.0], "group": ["nominal box", "box corners",
                                                 "worst-case search"],
         "velocity_phase_margin": [50.0, 48.0, 47.0], "velocity_gain_margin": [20, np.inf, 9],
         "position_phase_margin": None, "position_gain_margin": [30.0, 30.0, 30.0],
         "limits": {"velocity_phase_margin": 45.0}}  # fmt: skip
    fig = margins_plot(m)
    assert len(fig.axes) == 4 and fig.axes[0].get_xscale() == "log"
    assert any(ln.get_label() == "floor 45" for ln in fig.axes[0].lines)
    assert "1 plants without a crossing" in fig.axes[1].texts[0].get_text()
    with pytest.raises(InputError, match="margins.group"):
        margins_plot({**m, "group": ["nominal box"]})
