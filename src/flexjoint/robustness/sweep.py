"""Parameter sample sets over an uncertainty box; worst-case search (docs/method.md#robustness).

* :func:`grid` — one parameter over its range, the others nominal (a row of
  the study's Table 5.1); :func:`table_rows` gives one grid per parameter;
* :func:`corners` — every corner of the box (``2^k`` points, 5.8–5.13);
* :func:`random_samples` — independent draws from each parameter's
  distribution (seeded);
* :func:`latin_hypercube` — a Latin-hypercube design (``scipy.stats.qmc``,
  seeded), mapped through each parameter's inverse CDF;
* :func:`worst_case` — maximise (or minimise) a vectorised metric over the
  box: every corner is evaluated, then a compass (pattern) search runs from
  the best corners with all trial points of an iteration evaluated in one
  batch, so the batch engine does the work.

Sample sets are :class:`Samples`: the box, the kind, the unit-cube coordinates
of the uncertain parameters and the values of *every* parameter (nominal where
not uncertain), ready for :func:`flexjoint.robustness.batch.evaluate`.

Examples
--------
>>> from flexjoint.models import load_parameter_set
>>> box = UncertainBox.from_spec(load_parameter_set("comau_axis1"), 1.0536,
...                              {"Kt": {"rel": 0.3}, "Kr": {"rel": 0.1}})
>>> c = corners(box)
>>> c.n, sorted(set(np.round(c.values["Kr"], 3).tolist()))
(4, [172.215, 210.485])
"""

from __future__ import annotations

import itertools
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from scipy.stats import qmc

from ..errors import InputError, check_positive
from .uncertain import UncertainBox

__all__ = [
    "Samples",
    "WorstCase",
    "corners",
    "grid",
    "latin_hypercube",
    "random_samples",
    "table_rows",
    "worst_case",
]

Metric = Callable[[Mapping[str, np.ndarray]], np.ndarray]


@dataclass(frozen=True)
class Samples:
    """Parameter samples over an :class:`UncertainBox`.

    Attributes
    ----------
    box : UncertainBox
    kind : str
        ``"grid"``, ``"corners"``, ``"random"``, ``"lhs"`` or ``"points"``.
    unit : numpy.ndarray
        ``(N, k)`` unit-cube coordinates of the uncertain parameters
        (for ``grid`` only the varied column is meaningful).
    values : dict[str, numpy.ndarray]
        Every parameter name -> ``(N,)`` values.
    label : str
        Short description (e.g. ``"Kr in [172.2, 210.5]"``).
    """

    box: UncertainBox
    kind: str
    unit: np.ndarray
    values: dict[str, np.ndarray] = field(repr=False)
    label: str = ""

    @property
    def n(self) -> int:
        """Number of samples."""
        return int(self.unit.shape[0])

    @property
    def varied(self) -> dict[str, np.ndarray]:
        """Values of the uncertain parameters only."""
        return {k: self.values[k] for k in self.box.names}


def _check_n(field_name: str, n: Any, minimum: int = 1) -> int:
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < minimum:
        raise InputError(field_name, f"must be an integer >= {minimum}, got {n!r}")
    return int(n)


def _from_unit(box: UncertainBox, kind: str, u: np.ndarray, label: str) -> Samples:
    return Samples(box, kind, u, box.values(u), label)


def grid(box: UncertainBox, name: str, points: int = 11) -> Samples:
    """``points`` equally spaced values of one parameter (ends included), the
    others at their nominal values — one row of Table 5.1.

    Parameters
    ----------
    box : UncertainBox
        The uncertainty box.
    name : str
        The uncertain parameter to vary (one of ``box.names``).
    points : int
        Number of values, >= 2.

    Returns
    -------
    Samples
        ``kind = "grid"``; only the column of ``name`` of ``unit`` is set
        (the others are NaN).

    Raises
    ------
    InputError
        If ``name`` is not uncertain in ``box`` or ``points < 2``.

    Examples
    --------
    >>> from flexjoint.models import load_parameter_set
    >>> box = UncertainBox.from_spec(load_parameter_set("comau_axis1"), 1.0, {"Jm": {"rel": 0.05}})
    >>> np.round(grid(box, "Jm", 3).values["Jm"], 5).tolist()
    [0.01292, 0.0136, 0.01428]
    """
    if name not in box.names:
        raise InputError("name", f"{name!r} is not uncertain in this box; uncertain: {box.names}")
    points = _check_n("points", points, 2)
    j = box.names.index(name)
    p = box.parameters[j]
    vals = np.linspace(p.low, p.high, points)
    u = np.full((points, box.k), np.nan)
    u[:, j] = np.linspace(0.0, 1.0, points)
    values = box.fill({name: vals}, points)
    return Samples(box, "grid", u, values, f"{name} in [{p.low:.6g}, {p.high:.6g}]")


def table_rows(box: UncertainBox, points: int = 11) -> list[Samples]:
    """One :func:`grid` per uncertain parameter (the rows of Table 5.1).

    Parameters
    ----------
    box : UncertainBox
        The uncertainty box.
    points : int
        Values per parameter, >= 2.

    Returns
    -------
    list of Samples
        One grid per parameter, in the order of ``box.names``.

    Examples
    --------
    >>> from flexjoint.models import load_parameter_set
    >>> box = UncertainBox.from_spec(load_parameter_set("comau_axis1"), 1.0,
    ...                              {"Kr": {"rel": 0.1}, "Kt": {"rel": 0.3}})
    >>> [(s.label.split()[0], s.n) for s in table_rows(box, 5)]
    [('Kr', 5), ('Kt', 5)]
    """
    return [grid(box, n, points) for n in box.names]


def corners(box: UncertainBox, names: tuple[str, ...] | None = None) -> Samples:
    """Every corner of the box (``2^k`` points) over ``names`` (default all);
    the other uncertain parameters stay nominal.

    Parameters
    ----------
    box : UncertainBox
        The uncertainty box.
    names : tuple of str, optional
        Uncertain parameters whose corners are taken (at most 20); ``None``:
        all of ``box.names``.

    Returns
    -------
    Samples
        ``kind = "corners"``, ``2^len(names)`` samples, each parameter at its
        ``low`` or ``high``.

    Raises
    ------
    InputError
        If a name is not uncertain in ``box`` or there are more than 20.

    Examples
    --------
    >>> from flexjoint.models import load_parameter_set
    >>> spec = {n: {"rel": 0.1} for n in ("Jm", "Jl", "Kr")}
    >>> corners(UncertainBox.from_spec(load_parameter_set("comau_axis1"), 1.0, spec)).n
    8
    """
    names = box.names if names is None else tuple(names)
    for n in names:
        if n not in box.names:
            raise InputError("names", f"{n!r} is not uncertain in this box; uncertain: {box.names}")
    if len(names) > 20:
        raise InputError("names", f"2^{len(names)} corners is too many (at most 20 parameters)")
    idx = [box.names.index(n) for n in names]
    pts = np.array(list(itertools.product((0.0, 1.0), repeat=len(names))), dtype=float)
    u = np.full((pts.shape[0], box.k), np.nan)
    u[:, idx] = pts
    cols = {}
    for j, n in zip(idx, names, strict=True):
        p = box.parameters[j]
        cols[n] = np.where(u[:, j] > 0.5, p.high, p.low)
    values = box.fill(cols, pts.shape[0])
    return Samples(box, "corners", u, values, f"corners of ({', '.join(names)})")


def random_samples(box: UncertainBox, n: int, seed: int | None = 0) -> Samples:
    """``n`` independent draws from each parameter's distribution (seeded).

    Parameters
    ----------
    box : UncertainBox
        The uncertainty box.
    n : int
        Number of samples, >= 1.
    seed : int or None
        Seed of :func:`numpy.random.default_rng` (``None``: not reproducible).

    Returns
    -------
    Samples
        ``kind = "random"``; uniform unit-cube coordinates mapped through
        each parameter's distribution.

    Examples
    --------
    >>> from flexjoint.models import load_parameter_set
    >>> box = UncertainBox.from_spec(load_parameter_set("comau_axis1"), 1.0, {"d": {"rel": 0.3}})
    >>> s = random_samples(box, 100, seed=1)
    >>> bool(np.all((s.values["d"] >= box.lows[0]) & (s.values["d"] <= box.highs[0])))
    True
    """
    n = _check_n("samples", n)
    u = np.random.default_rng(seed).random((n, box.k))
    return _from_unit(box, "random", u, f"{n} random samples (seed {seed})")


def latin_hypercube(box: UncertainBox, n: int, seed: int | None = 0) -> Samples:
    """A Latin-hypercube design of ``n`` points (``scipy.stats.qmc``, seeded).

    Parameters
    ----------
    box : UncertainBox
        The uncertainty box.
    n : int
        Number of samples, >= 1.
    seed : int or None
        Seed of :class:`scipy.stats.qmc.LatinHypercube` (``None``: not
        reproducible).

    Returns
    -------
    Samples
        ``kind = "lhs"``: every parameter's range split into ``n`` equally
        probable strata, one sample in each.

    Examples
    --------
    >>> from flexjoint.models import load_parameter_set
    >>> box = UncertainBox.from_spec(load_parameter_set("comau_axis1"), 1.0, {"Jl": {"rel": 0.05}})
    >>> u = latin_hypercube(box, 10, seed=3).unit[:, 0]
    >>> sorted(np.floor(u * 10).astype(int).tolist())   # one point in every tenth
    [0, 1, 2, 3, 4, 5, 6, 7, 8, 9]
    """
    n = _check_n("samples", n)
    u = qmc.LatinHypercube(d=box.k, seed=seed).random(n)
    return _from_unit(box, "lhs", u, f"{n} Latin-hypercube samples (seed {seed})")


def points(box: UncertainBox, unit: np.ndarray, label: str = "points") -> Samples:
    """Samples at given unit-cube coordinates (uniform mapping, i.e. linear)."""
    u = np.clip(np.atleast_2d(np.asarray(unit, dtype=float)), 0.0, 1.0)
    cols = {p.name: p.low + u[:, j] * (p.high - p.low) for j, p in enumerate(box.parameters)}
    return Samples(box, "points", u, box.fill(cols, u.shape[0]), label)


@dataclass(frozen=True)
class WorstCase:
    """Result of :func:`worst_case`.

    ``point`` maps every uncertain parameter to its worst value; ``value`` is
    the metric there (``inf``/``nan`` handling: a sample where the metric is
    NaN — e.g. an unstable loop — counts as the worst possible and stops the
    search, with ``unstable=True``). ``evaluations`` counts metric evaluations.
    """

    point: dict[str, float]
    value: float
    maximize: bool
    corner_values: np.ndarray
    evaluations: int
    iterations: int
    unstable: bool
    history: tuple[float, ...]

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready form."""
        return {
            "point": self.point,
            "value": self.value,
            "maximize": self.maximize,
            "evaluations": self.evaluations,
            "iterations": self.iterations,
            "unstable": self.unstable,
            "history": list(self.history),
        }


def worst_case(
    box: UncertainBox,
    metric: Metric,
    *,
    maximize: bool = True,
    starts: int = 3,
    step: float = 0.25,
    tol: float = 1e-3,
    max_iter: int = 60,
) -> WorstCase:
    """Worst value of a vectorised metric over the box.

    Every corner (``2^k``) and the centre are evaluated; from the ``starts``
    worst of them a compass search moves in unit-cube coordinates (each
    iteration evaluates the ``2k`` neighbours of every current point at the
    current step in one call; the step halves when no neighbour is worse)
    until the step is below ``tol``.

    Parameters
    ----------
    metric : callable
        ``metric(values) -> (N,) array``, where ``values`` maps every parameter
        name to ``(N,)`` arrays (e.g. the overshoot of
        :func:`flexjoint.robustness.batch.evaluate`). NaN means "failed"
        (unstable) and is treated as the worst possible value.
    maximize : bool
        Search the maximum (default) or the minimum.

    Examples
    --------
    >>> from flexjoint.models import load_parameter_set
    >>> box = UncertainBox.from_spec(load_parameter_set("comau_axis1"), 1.0,
    ...                              {"Jm": {"rel": 0.05}, "Kr": {"rel": 0.1}})
    >>> wc = worst_case(box, lambda v: -(v["Kr"] - 200.0) ** 2)  # maximum at Kr = 200
    >>> round(wc.point["Kr"], 1)
    200.0
    """
    starts = _check_n("starts", starts)
    check_positive("step", step)
    check_positive("tol", tol)
    sign = 1.0 if maximize else -1.0
    evals = 0

    def score(u: np.ndarray) -> np.ndarray:
        nonlocal evals
        s = points(box, u)
        v = np.asarray(metric(s.values), dtype=float).reshape(-1)
        if v.size != u.shape[0]:
            raise InputError("metric", f"returned {v.size} values for {u.shape[0]} points")
        evals += u.shape[0]
        return np.where(np.isnan(v), np.inf, sign * v)

    k = box.k
    cu = np.array(list(itertools.product((0.0, 1.0), repeat=k)), dtype=float)
    cu = np.vstack([cu, np.full((1, k), 0.5)])
    cv = score(cu)
    order = np.argsort(-cv)[:starts]
    cur, curv = cu[order].copy(), cv[order].copy()
    history = [float(sign * curv.max())]
    h = np.full(cur.shape[0], float(step))
    it = 0
    eye = np.eye(k)
    while it < max_iter and np.any(h >= tol) and not np.isinf(curv).any():
        it += 1
        active = np.nonzero(h >= tol)[0]
        trial = np.concatenate(
            [np.clip(cur[i] + h[i] * np.vstack([eye, -eye]), 0.0, 1.0) for i in active]
        )
        tv = score(trial).reshape(active.size, 2 * k)
        for r, i in enumerate(active):
            j = int(np.argmax(tv[r]))
            if tv[r, j] > curv[i]:
                cur[i] = trial[r * 2 * k + j]
                curv[i] = tv[r, j]
            else:
                h[i] *= 0.5
        history.append(float(sign * curv.max()))
    best = int(np.argmax(curv))
    pt = points(box, cur[best : best + 1])
    unstable = bool(np.isinf(curv[best]))
    value = float("nan") if unstable else float(sign * curv[best])
    return WorstCase(
        point={n: float(pt.values[n][0]) for n in box.names},
        value=value,
        maximize=maximize,
        corner_values=sign * cv[:-1],
        evaluations=evals,
        iterations=it,
        unstable=unstable,
        history=tuple(history),
    )
