"""The studio's figures and the partial updates of their data sources."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose

pytest.importorskip("bokeh", reason="the studio needs the optional extra flexjoint[studio]")

from flexjoint.studio.figures import build_figures  # noqa: E402


def test_put_sends_only_the_changed_columns():
    from bokeh.document import Document
    from bokeh.models import ColumnDataSource

    from flexjoint.studio.figures import _put

    x = np.logspace(0, 1, 5)
    src = ColumnDataSource({"x": x, "y": np.ones(5)})
    doc, events = Document(), []
    doc.add_root(src)
    doc.on_change(events.append)  # the events a session would send to the page
    _put(src, {"x": x.copy(), "y": np.full(5, np.nan)})
    assert [getattr(e, "cols", None) for e in events] == [["y"]]  # partial: the grid stays
    _put(src, {"x": x.copy(), "y": np.full(5, np.nan)})  # NaN equal to NaN: nothing sent
    assert len(events) == 1 and np.isnan(src.data["y"]).all()
    _put(src, {"x": x[:3], "y": np.zeros(3)})  # new lengths: the whole data
    assert src.data["x"].size == 3


def test_figures_hold_the_named_sources():
    S: dict = {}
    figs = build_figures(S, lambda _attr, _old, _new: None)
    assert set(figs) == {"S", "T", "nichols", "step", "load", "env_os", "env_tr"}
    assert all(src.name == name for name, src in S.items())


def test_nice_limits_log_axis_whole_decades():
    from flexjoint.studio.figures import nice_limits

    assert nice_limits([3e-9, 0.5, 7.0, np.nan, 0.0, -1.0], log=True) == (1e-9, 10.0)
    assert nice_limits([1.0], log=True) == (1.0, 10.0)  # one decade at least
    assert nice_limits([np.nan, -2.0], log=True) is None


def test_nice_limits_linear_axis_covers_the_data_with_a_pad():
    from flexjoint.studio.figures import LINEAR_PAD, nice_limits

    y = np.array([-0.013, 0.4, 1.0162])  # a step with 1.6 % overshoot
    lo, hi = nice_limits(y, log=False)
    span = y.max() - y.min()
    assert lo <= y.min() - LINEAR_PAD * span and hi >= y.max() + LINEAR_PAD * span
    assert (lo, hi) == (-0.2, 1.2)  # multiples of the 1-2-5 step 0.2 (span / 8 rounded up)
    assert nice_limits([2.0, 2.0], log=False) == (1.96, 2.04)  # a constant: around it
    assert nice_limits([0.0, 0.0], log=False) == (-0.02, 0.02)
    assert nice_limits([0.0, 0.1, 0.3], log=False, exact=True) == (0.0, 0.3)  # a time grid
    lo, hi = nice_limits([120.0, 1620.0], log=True, exact=True)
    assert_allclose([lo, hi], [120.0 / 10**0.05, 1620.0 * 10**0.05], rtol=1e-12)  # by design


def test_fit_range_grows_at_once_and_shrinks_only_by_half():
    from bokeh.document import Document
    from bokeh.models import Range1d

    from flexjoint.studio.figures import fit_range

    r = Range1d(0.0, 1.0)
    doc, events = Document(), []
    doc.add_root(r)
    doc.on_change(events.append)  # what a session would send to the page
    assert fit_range(r, [0.0, 1.5], log=False) and (r.start, r.end) == (-0.2, 1.6)
    n = len(events)
    for peak in (1.45, 1.3, 1.1, 0.9):  # data moving inside: no event, same ticks
        assert not fit_range(r, [0.0, peak], log=False)
    assert len(events) == n
    assert fit_range(r, [0.0, 0.5], log=False)  # under half of the range: refit
    assert (r.start, r.end) == (r.reset_start, r.reset_end) == (-0.1, 0.6)
    assert fit_range(r, [0.0, 3.0], log=False) and r.end >= 3.0  # outside: at once
    assert not fit_range(r, [np.nan], log=False)  # nothing to fit: unchanged


def test_nice_limits_never_gives_an_empty_or_infinite_range():
    from flexjoint.studio.figures import nice_limits

    for data in (
        [0.1234, 0.12340000000000002],  # equal to the last digit (review case)
        [1e12, 1e12 + 1e-3],
        [-3.7e-8, -3.7e-8],
        [0.0, 5e-290],
    ):
        lo, hi = nice_limits(data, log=False)
        assert lo < min(data) <= max(data) < hi, data
    assert nice_limits([-1e308, 1e308], log=False) is None  # the span overflows
    assert nice_limits([0.0, 5e-324], log=False) is None  # below what a step can be
    lo, hi = nice_limits([5e-324, 1e308], log=True)
    assert (lo, hi) == (1e-307, 1e307)  # clipped to normal doubles
