"""The studio's figures and the partial updates of their data sources."""

from __future__ import annotations

import numpy as np
import pytest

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
