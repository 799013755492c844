"""Histograms and scatter of sweep metrics (flexjoint.plots.robustness)."""

import numpy as np
import pytest

from flexjoint.errors import InputError
from flexjoint.plots.robustness import MAX_SCATTER_POINTS, metric_histograms, metric_scatter

COLS = {
    "Kr": np.linspace(172.0, 210.0, 101),
    "Jl": np.linspace(440.0, 486.0, 101),
    "overshoot": np.where(np.arange(101) == 5, np.nan, np.linspace(0.0, 0.03, 101)),
    "rise_time": np.linspace(0.06, 0.07, 101),
}


def test_histograms_count_only_finite_values():
    fig = metric_histograms(COLS, ("overshoot", "rise_time"), bins=10)
    ax = fig.axes[0]
    assert ax.get_title().startswith("100 of 101")  # the NaN sample is excluded
    heights = sum(p.get_height() for p in ax.patches)
    assert heights == 100
    assert ax.get_xlabel() == "overshoot [%]"


def test_scatter_grid_metrics_by_parameters():
    fig = metric_scatter(COLS, ("Kr", "Jl"), ("overshoot", "rise_time"))
    assert len(fig.axes) == 4
    x, y = fig.axes[0].lines[0].get_data()
    assert len(x) == 100  # NaN dropped
    np.testing.assert_allclose(y.max(), 3.0)  # overshoot in percent


def test_scatter_subsamples_large_sets():
    n = 3 * MAX_SCATTER_POINTS
    cols = {"Kr": np.arange(n, dtype=float), "overshoot": np.zeros(n)}
    fig = metric_scatter(cols, ("Kr",), ("overshoot",))
    assert len(fig.axes[0].lines[0].get_data()[0]) <= MAX_SCATTER_POINTS


def test_bad_inputs_name_the_field():
    with pytest.raises(InputError, match="columns"):
        metric_histograms(COLS, ("nope",))
    with pytest.raises(InputError, match="bins"):
        metric_histograms(COLS, ("overshoot",), bins=0)
    with pytest.raises(InputError, match="parameters"):
        metric_scatter(COLS, (), ("overshoot",))
