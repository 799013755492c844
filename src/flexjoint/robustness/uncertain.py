"""Uncertain parameters of the motor-link plant and ``Kt`` (docs/method.md#robustness).

An :class:`UncertainParameter` is one of the physical parameters of
:class:`~flexjoint.models.MotorLinkParams` (``Jm, Jl, fm, f, K, Kr, d``) or
the actuator gain ``Kt`` of the velocity loop, with a range given either
relative to the nominal value (``rel=0.05`` is ± 5 %) or absolute
(``low``, ``high``), and a distribution used by random sampling: ``"uniform"``
(default) or ``"normal"`` (mean at the centre of the range, standard deviation
``sigma``, default a quarter of the range, truncated to the range).

An :class:`UncertainBox` collects several of them around a nominal plant and
``Kt``; it maps points of the unit cube to parameter values and fills in the
nominal value of every parameter that is not uncertain.

Non-physical ranges are refused with an :class:`~flexjoint.errors.InputError`
naming the parameter: inertias, stiffness, gear ratio and ``Kt`` must stay
``> 0``, frictions and damping ``>= 0``; ranges must not be empty or inverted.

Examples
--------
>>> from flexjoint.models import load_parameter_set
>>> box = UncertainBox.from_spec(load_parameter_set("comau_axis1"), 1.0536,
...                              {"Kr": {"rel": 0.10}, "f": {"low": 0.05, "high": 0.1}})
>>> box.names, np.round(box.lows, 3).tolist()
(('Kr', 'f'), [172.215, 0.05])
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy import stats

from ..errors import InputError, check_finite, check_positive
from ..models import MotorLinkParams

__all__ = [
    "DISTRIBUTIONS",
    "NONNEGATIVE",
    "PARAMETERS",
    "POSITIVE",
    "UncertainBox",
    "UncertainParameter",
    "is_physical",
]

#: Names that may be uncertain: the motor-link parameters and the loop block Kt.
PARAMETERS = ("Jm", "Jl", "fm", "f", "K", "Kr", "d", "Kt")
#: Parameters that must stay strictly positive.
POSITIVE = frozenset({"Jm", "Jl", "K", "Kr", "Kt"})
#: Parameters that must stay non-negative.
NONNEGATIVE = frozenset({"fm", "f", "d"})
#: Sampling distributions.
DISTRIBUTIONS = ("uniform", "normal")


def _check_name(field: str, name: Any) -> str:
    if name not in PARAMETERS:
        raise InputError(
            field, f"unknown uncertain parameter {name!r}; allowed: {list(PARAMETERS)}"
        )
    return str(name)


@dataclass(frozen=True)
class UncertainParameter:
    """One uncertain parameter: a closed range ``[low, high]`` and a distribution.

    Parameters
    ----------
    name : str
        One of :data:`PARAMETERS`.
    low, high : float
        Range, ``low < high``, inside the physical domain of the parameter.
    nominal : float
        Nominal value (reported; need not lie inside an absolute range, e.g.
        ``f`` is 0 nominally but ``0.05 <= f <= 0.1`` in Table 5.1).
    distribution : {"uniform", "normal"}
    sigma : float, optional
        Standard deviation of the truncated normal (default ``(high - low)/4``).

    Examples
    --------
    >>> p = UncertainParameter.relative("Jm", 0.0136, 0.05)
    >>> round(p.low, 5), round(p.high, 5)
    (0.01292, 0.01428)
    >>> UncertainParameter("Jm", -1.0, 1.0, 0.0136)
    Traceback (most recent call last):
    ...
    flexjoint.errors.InputError: uncertainty.Jm.low: must be > 0 (Jm is positive), got -1
    """

    name: str
    low: float
    high: float
    nominal: float
    distribution: str = "uniform"
    sigma: float | None = None

    def __post_init__(self) -> None:
        name = _check_name("uncertainty", self.name)
        where = f"uncertainty.{name}"
        low = check_finite(f"{where}.low", self.low)
        high = check_finite(f"{where}.high", self.high)
        check_finite(f"{where}.nominal", self.nominal)
        if name in POSITIVE and low <= 0:
            raise InputError(f"{where}.low", f"must be > 0 ({name} is positive), got {low:g}")
        if name in NONNEGATIVE and low < 0:
            raise InputError(f"{where}.low", f"must be >= 0 ({name} is non-negative), got {low:g}")
        if not high > low:
            raise InputError(
                f"{where}.high",
                f"the range is empty or inverted: need low < high, got [{low:g}, {high:g}]",
            )
        if self.distribution not in DISTRIBUTIONS:
            raise InputError(
                f"{where}.distribution",
                f"must be one of {list(DISTRIBUTIONS)}, got {self.distribution!r}",
            )
        if self.sigma is not None:
            check_positive(f"{where}.sigma", self.sigma)
            if self.distribution != "normal":
                raise InputError(f"{where}.sigma", "only meaningful with distribution = 'normal'")
        object.__setattr__(self, "low", low)
        object.__setattr__(self, "high", high)
        object.__setattr__(self, "nominal", float(self.nominal))

    @classmethod
    def relative(
        cls,
        name: str,
        nominal: float,
        rel: float,
        distribution: str = "uniform",
        sigma: float | None = None,
    ) -> UncertainParameter:
        """``nominal · (1 ± rel)``; ``rel`` must lie in ``(0, 1)`` (``1`` would reach 0).

        Examples
        --------
        >>> UncertainParameter.relative("d", 26951.0, 0.3).high
        35036.3
        >>> UncertainParameter.relative("d", 26951.0, 1.5)
        Traceback (most recent call last):
        ...
        flexjoint.errors.InputError: uncertainty.d.rel: must lie in (0, 1), got 1.5
        """
        name = _check_name("uncertainty", name)
        r = check_finite(f"uncertainty.{name}.rel", rel)
        if not 0.0 < r < 1.0:
            raise InputError(f"uncertainty.{name}.rel", f"must lie in (0, 1), got {r:g}")
        nom = check_finite(f"uncertainty.{name}.nominal", nominal)
        if nom == 0.0:
            raise InputError(
                f"uncertainty.{name}.rel",
                "a relative range around a nominal value of 0 is empty; give low and high",
            )
        return cls(name, nom * (1.0 - r), nom * (1.0 + r), nom, distribution, sigma)

    @property
    def center(self) -> float:
        """Midpoint of the range."""
        return 0.5 * (self.low + self.high)

    def from_unit(self, u: np.ndarray) -> np.ndarray:
        """Map points ``u`` of ``[0, 1]`` to values through the inverse CDF.

        Examples
        --------
        >>> p = UncertainParameter("Kr", 180.0, 200.0, 191.35)
        >>> p.from_unit(np.array([0.0, 0.5, 1.0])).tolist()
        [180.0, 190.0, 200.0]
        """
        u = np.asarray(u, dtype=float)
        if self.distribution == "uniform":
            return self.low + u * (self.high - self.low)
        sd = self.sigma if self.sigma is not None else (self.high - self.low) / 4.0
        a, b = (self.low - self.center) / sd, (self.high - self.center) / sd
        v = stats.truncnorm.ppf(u, a, b, loc=self.center, scale=sd)
        return np.clip(v, self.low, self.high)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready description."""
        d: dict[str, Any] = {
            "name": self.name,
            "low": self.low,
            "high": self.high,
            "nominal": self.nominal,
            "distribution": self.distribution,
        }
        if self.sigma is not None:
            d["sigma"] = self.sigma
        return d


def _nominals(params: MotorLinkParams, Kt: float) -> dict[str, float]:
    out = {n: float(getattr(params, n)) for n in PARAMETERS if n != "Kt"}
    out["Kt"] = check_positive("blocks.Kt", Kt)
    return out


@dataclass(frozen=True)
class UncertainBox:
    """Uncertain parameters around a nominal plant and ``Kt``.

    Attributes
    ----------
    nominal : MotorLinkParams
    Kt : float
        Nominal actuator gain.
    parameters : tuple of UncertainParameter
        Distinct names, in the order of the sample columns.

    Examples
    --------
    >>> from flexjoint.models import load_parameter_set
    >>> p = load_parameter_set("comau_axis1")
    >>> box = UncertainBox.from_spec(p, 1.0536, {"Kt": {"rel": 0.3}})
    >>> v = box.values(np.array([[0.0], [1.0]]))
    >>> np.round(v["Kt"], 5).tolist(), float(v["Kr"][0])
    ([0.73752, 1.36968], 191.35)
    """

    nominal: MotorLinkParams
    Kt: float
    parameters: tuple[UncertainParameter, ...]

    def __post_init__(self) -> None:
        if not isinstance(self.nominal, MotorLinkParams):
            raise InputError("nominal", "must be a MotorLinkParams (the motor-link model)")
        object.__setattr__(self, "Kt", check_positive("blocks.Kt", self.Kt))
        params = tuple(self.parameters)
        seen: set[str] = set()
        for p in params:
            if not isinstance(p, UncertainParameter):
                raise InputError("uncertainty", f"expected UncertainParameter, got {p!r}")
            if p.name in seen:
                raise InputError(f"uncertainty.{p.name}", "declared twice")
            seen.add(p.name)
        object.__setattr__(self, "parameters", params)

    @classmethod
    def from_spec(
        cls, nominal: MotorLinkParams, Kt: float, spec: Mapping[str, Mapping[str, Any]]
    ) -> UncertainBox:
        """Build from a mapping ``name -> {rel | low, high, [distribution], [sigma]}``.

        This is the ``[uncertainty.<name>]`` table of an analyze config.

        Examples
        --------
        >>> from flexjoint.models import load_parameter_set
        >>> p = load_parameter_set("comau_axis1")
        >>> UncertainBox.from_spec(p, 1.0, {"Jx": {"rel": 0.1}})  # doctest: +ELLIPSIS
        Traceback (most recent call last):
        ...
        flexjoint.errors.InputError: uncertainty: unknown uncertain parameter 'Jx'; allowed: [...]
        """
        if not isinstance(spec, Mapping):
            raise InputError("uncertainty", "must be a table of parameter ranges")
        nom = _nominals(nominal, Kt)
        out = []
        for key, entry in spec.items():
            name = _check_name("uncertainty", key)
            where = f"uncertainty.{name}"
            if not isinstance(entry, Mapping):
                raise InputError(where, "must be a table with rel, or low and high")
            unknown = sorted(set(entry) - {"rel", "low", "high", "distribution", "sigma"})
            if unknown:
                raise InputError(
                    f"{where}.{unknown[0]}",
                    "unknown key; allowed: rel, low, high, distribution, sigma",
                )
            dist = entry.get("distribution", "uniform")
            sigma = entry.get("sigma")
            has_abs = "low" in entry or "high" in entry
            if "rel" in entry and has_abs:
                raise InputError(where, "give either rel or low/high, not both")
            if "rel" in entry:
                out.append(UncertainParameter.relative(name, nom[name], entry["rel"], dist, sigma))
            elif "low" in entry and "high" in entry:
                out.append(
                    UncertainParameter(name, entry["low"], entry["high"], nom[name], dist, sigma)
                )
            else:
                missing = "high" if "low" in entry else "low" if "high" in entry else "rel"
                raise InputError(f"{where}.{missing}", "missing (give rel, or low and high)")
        if not out:
            raise InputError("uncertainty", "declares no uncertain parameter")
        return cls(nominal, Kt, tuple(out))

    @property
    def names(self) -> tuple[str, ...]:
        """Names of the uncertain parameters (sample columns)."""
        return tuple(p.name for p in self.parameters)

    @property
    def lows(self) -> np.ndarray:
        """Lower bounds, in column order."""
        return np.array([p.low for p in self.parameters])

    @property
    def highs(self) -> np.ndarray:
        """Upper bounds, in column order."""
        return np.array([p.high for p in self.parameters])

    @property
    def k(self) -> int:
        """Number of uncertain parameters."""
        return len(self.parameters)

    def nominal_values(self) -> dict[str, float]:
        """Nominal value of every name in :data:`PARAMETERS`."""
        return _nominals(self.nominal, self.Kt)

    def values(self, unit: np.ndarray) -> dict[str, np.ndarray]:
        """Parameter arrays for points of the unit cube (shape ``(N, k)``).

        Every name of :data:`PARAMETERS` is present; the names that are not
        uncertain hold their nominal value.
        """
        u = np.atleast_2d(np.asarray(unit, dtype=float))
        if u.ndim != 2 or u.shape[1] != self.k:
            raise InputError("unit", f"must have shape (N, {self.k}), got {u.shape}")
        if u.size and (not np.all(np.isfinite(u)) or u.min() < 0.0 or u.max() > 1.0):
            raise InputError("unit", "points must lie in the unit cube [0, 1]^k")
        cols = {p.name: p.from_unit(u[:, j]) for j, p in enumerate(self.parameters)}
        return self.fill(cols, u.shape[0])

    def fill(self, columns: Mapping[str, np.ndarray], n: int) -> dict[str, np.ndarray]:
        """Complete ``columns`` (name -> values) with nominal values, as float arrays."""
        out: dict[str, np.ndarray] = {}
        for name, nom in self.nominal_values().items():
            if name in columns:
                v = np.asarray(columns[name], dtype=float).reshape(-1)
                if v.size != n:
                    raise InputError(name, f"expected {n} values, got {v.size}")
                out[name] = v
            else:
                out[name] = np.full(n, nom)
        return out

    def clip_unit(self, x: np.ndarray) -> np.ndarray:
        """Values (shape ``(N, k)``) to unit-cube coordinates of a uniform box."""
        x = np.atleast_2d(np.asarray(x, dtype=float))
        return np.clip((x - self.lows) / (self.highs - self.lows), 0.0, 1.0)

    def describe(self) -> list[str]:
        """One line per parameter, e.g. ``'Kr in [172.215, 210.485] (nominal 191.35)'``."""
        return [
            f"{p.name} in [{p.low:.6g}, {p.high:.6g}] (nominal {p.nominal:.6g}, {p.distribution})"
            for p in self.parameters
        ]

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready description of the box."""
        return {
            "nominal": self.nominal_values(),
            "parameters": [p.to_dict() for p in self.parameters],
        }


def is_physical(values: Mapping[str, np.ndarray]) -> np.ndarray:
    """Boolean mask of the samples whose every parameter is in its physical domain.

    :data:`POSITIVE` parameters must be ``> 0``, :data:`NONNEGATIVE` ones
    ``>= 0``, and every value finite (other names: finite only).

    Parameters
    ----------
    values : mapping
        Parameter name -> ``(N,)`` values (``Jm, Jl`` [kg m²], ``fm, f, d``
        [N m s/rad], ``K`` [N m/rad], ``Kr`` [-], ``Kt``).

    Returns
    -------
    numpy.ndarray
        ``(N,)`` booleans, True where every parameter is physical.

    Examples
    --------
    >>> bool(is_physical({"Jm": np.array([0.01]), "f": np.array([0.0])})[0])
    True
    >>> is_physical({"Jm": np.array([0.01, 0.0]), "d": np.array([-1.0, 0.5])}).tolist()
    [False, False]
    >>> is_physical({"K": np.array([1e4, np.inf])}).tolist()
    [True, False]
    """
    n = max((np.size(v) for v in values.values()), default=0)
    ok = np.ones(n, dtype=bool)
    for name, vals in values.items():
        v = np.asarray(vals, dtype=float)
        if name in POSITIVE:
            ok &= v > 0
        elif name in NONNEGATIVE:
            ok &= v >= 0
        ok &= np.isfinite(v)
    return ok
