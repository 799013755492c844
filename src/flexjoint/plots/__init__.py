"""Figures: Bode, weights, Nichols with constant-|S|/|T| loci, step responses.

This is the only part of flexjoint that uses matplotlib, and it imports it
lazily inside the functions: ``import flexjoint.plots`` does not import
matplotlib. Figures are :class:`matplotlib.figure.Figure` objects built without
pyplot (no backend, no global state); save them with :func:`save_figure`.

Examples
--------
>>> import control
>>> fig = bode_plot({"G": control.tf([1.0], [1.0, 1.0])})
>>> len(fig.axes)
2
"""

from __future__ import annotations

from ._common import frequency_grid, save_figure
from .bode import bode_plot, weights_plot
from .nichols import nichols_curve, nichols_plot
from .step import step_plot

__all__ = [
    "bode_plot",
    "frequency_grid",
    "nichols_curve",
    "nichols_plot",
    "save_figure",
    "step_plot",
    "weights_plot",
]
