"""Physical parameter sets of the joint models, validated on construction.

Parameter sets ship as TOML files in ``flexjoint/models/data``; a user can also
pass a path to their own file with the same layout. Every parameter is checked:
inertias, stiffnesses and gear ratios must be positive and finite, dampings and
frictions non-negative. Unknown or missing names are errors naming the field.
"""

from __future__ import annotations

import copy
import dataclasses
import functools
import tomllib
from dataclasses import dataclass, field, fields
from importlib import resources
from pathlib import Path
from typing import Any

from ..errors import InputError, check_positive

__all__ = [
    "FourMassParams",
    "MotorLinkParams",
    "TwoMassParams",
    "available_parameter_sets",
    "load_parameter_set",
    "params_from_dict",
]

_POSITIVE = "positive"
_NONNEG = "nonnegative"


def _validate(obj: Any, prefix: str) -> None:
    for f in fields(obj):
        kind = f.metadata.get("kind")
        if kind is None:
            continue
        value = getattr(obj, f.name)
        checked = check_positive(f"{prefix}{f.name}", value, allow_zero=kind == _NONNEG)
        object.__setattr__(obj, f.name, checked)


def _p(doc: str, kind: str = _POSITIVE) -> Any:
    return field(metadata={"kind": kind, "doc": doc})


@dataclass(frozen=True)
class TwoMassParams:
    """Reduced two-mass model (2.15-2.18): motor and one arm mass.

    Examples
    --------
    >>> TwoMassParams(Jm=5e-3, J=2e-3, k=100.0, d=0.08, fm=6e-3, f=1e-3).k
    100.0
    """

    Jm: float = _p("motor inertia [kg m^2]")
    J: float = _p("arm inertia [kg m^2]")
    k: float = _p("gear stiffness [N m/rad]")
    d: float = _p("gear damping [N m s/rad]", _NONNEG)
    fm: float = _p("motor viscous friction [N m s/rad]", _NONNEG)
    f: float = _p("arm viscous friction [N m s/rad]", _NONNEG)

    def __post_init__(self) -> None:
        _validate(self, "twomass.")

    def replace(self, **changes: float) -> TwoMassParams:
        """Copy with some parameters changed (validated again)."""
        return dataclasses.replace(self, **changes)


@dataclass(frozen=True)
class FourMassParams:
    """Four-mass benchmark model (2.1-2.4), motor-side units.

    ``k1`` is the high gear stiffness (slope beyond the break point).

    Examples
    --------
    >>> p = load_parameter_set("benchmark_nominal")
    >>> p.J2, p.k1_low
    (0.02, 16.666666666666668)
    """

    Jm: float = _p("motor inertia [kg m^2]")
    J1: float = _p("arm mass 1 inertia [kg m^2]")
    J2: float = _p("arm mass 2 inertia [kg m^2]")
    J3: float = _p("arm mass 3 inertia [kg m^2]")
    k1: float = _p("gear stiffness, high [N m/rad]")
    k2: float = _p("stiffness between masses 1 and 2 [N m/rad]")
    k3: float = _p("stiffness between masses 2 and 3 [N m/rad]")
    d1: float = _p("gear damping [N m s/rad]", _NONNEG)
    d2: float = _p("damping between masses 1 and 2 [N m s/rad]", _NONNEG)
    d3: float = _p("damping between masses 2 and 3 [N m s/rad]", _NONNEG)
    fm: float = _p("motor viscous friction [N m s/rad]", _NONNEG)
    f1: float = _p("arm mass 1 viscous friction [N m s/rad]", _NONNEG)
    f2: float = _p("arm mass 2 viscous friction [N m s/rad]", _NONNEG)
    f3: float = _p("arm mass 3 viscous friction [N m s/rad]", _NONNEG)
    k1_low_ratio: float = field(
        default=6.0, metadata={"kind": _POSITIVE, "doc": "k1 / slope at zero"}
    )
    break_point: float = field(
        default=0.064, metadata={"kind": _POSITIVE, "doc": "rad, motor side"}
    )
    segments: int = 5

    def __post_init__(self) -> None:
        _validate(self, "fourmass.")
        if self.k1_low_ratio < 1.0:
            raise InputError("fourmass.k1_low_ratio", f"must be >= 1, got {self.k1_low_ratio}")
        if not isinstance(self.segments, int) or self.segments < 1:
            raise InputError("fourmass.segments", f"must be an integer >= 1, got {self.segments!r}")

    @property
    def k1_low(self) -> float:
        """Gear stiffness at zero deflection [N m/rad]."""
        return self.k1 / self.k1_low_ratio

    def replace(self, **changes: float) -> FourMassParams:
        """Copy with some parameters changed (validated again)."""
        return dataclasses.replace(self, **changes)

    def reduced(self) -> TwoMassParams:
        """The two-mass reduction (2.15)–(2.18): masses 2 and 3 decoupled,
        the linear gear spring ``k1``, ``J = J1``, ``d = d1``, ``f = f1``."""
        return TwoMassParams(Jm=self.Jm, J=self.J1, k=self.k1, d=self.d1, fm=self.fm, f=self.f1)


@dataclass(frozen=True)
class MotorLinkParams:
    """COMAU-type motor-link model (4.1-4.2) with a gear ratio.

    ``K`` and ``d`` act on the link-side deflection ``qm/Kr - q``.

    Examples
    --------
    >>> p = load_parameter_set("comau_axis1")
    >>> round(p.K / p.d, 4)
    250.0086
    """

    Jm: float = _p("motor inertia [kg m^2]")
    Jl: float = _p("link inertia [kg m^2]")
    fm: float = _p("motor viscous friction [N m s/rad]", _NONNEG)
    f: float = _p("link viscous friction [N m s/rad]", _NONNEG)
    K: float = _p("gear stiffness [N m/rad]")
    Kr: float = _p("gear ratio [-]")
    d: float = _p("gear damping [N m s/rad]", _NONNEG)
    Jl_min: float | None = None
    Jl_med: float | None = None
    Jl_max: float | None = None

    def __post_init__(self) -> None:
        _validate(self, "motorlink.")
        for name in ("Jl_min", "Jl_med", "Jl_max"):
            v = getattr(self, name)
            if v is not None:
                object.__setattr__(self, name, check_positive(f"motorlink.{name}", v))

    def replace(self, **changes: float) -> MotorLinkParams:
        """Copy with some parameters changed (validated again)."""
        return dataclasses.replace(self, **changes)


_MODELS: dict[str, type] = {
    "twomass": TwoMassParams,
    "fourmass": FourMassParams,
    "motorlink": MotorLinkParams,
}


def params_from_dict(model: str, values: dict[str, Any], *, source: str = "parameters") -> Any:
    """Build the parameter dataclass of ``model`` from a mapping.

    Parameters
    ----------
    model : {"fourmass", "twomass", "motorlink"}
        Which parameter dataclass to build.
    values : dict
        Parameter name to value, in SI units (kg m², N m/rad, N m s/rad).
    source : str
        Prefix of the field named in error messages (e.g. the file name).

    Returns
    -------
    FourMassParams or TwoMassParams or MotorLinkParams

    Raises
    ------
    InputError
        For an unknown model, unknown or missing parameter names, or
        non-physical values.

    Examples
    --------
    >>> params_from_dict("twomass", dict(Jm=1, J=2, k=3, d=0, fm=0, f=0)).J
    2.0
    >>> params_from_dict("twomass", dict(Jm=-1, J=2, k=3, d=0, fm=0, f=0))
    Traceback (most recent call last):
    ...
    flexjoint.errors.InputError: twomass.Jm: must be > 0, got -1.0
    """
    cls = _MODELS.get(model)
    if cls is None:
        raise InputError("model", f"unknown model {model!r}; allowed: {sorted(_MODELS)}")
    if not isinstance(values, dict):
        raise InputError(source, f"must be a table of parameters, got {type(values).__name__}")
    names = {f.name for f in fields(cls)}
    required = {f.name for f in fields(cls) if f.default is dataclasses.MISSING}
    unknown = sorted(set(values) - names)
    if unknown:
        raise InputError(
            f"{source}.{unknown[0]}", f"unknown parameter for {model}; allowed: {sorted(names)}"
        )
    missing = sorted(required - set(values))
    if missing:
        raise InputError(f"{source}.{missing[0]}", f"missing parameter for {model}")
    return cls(**values)


def available_parameter_sets() -> list[str]:
    """Names of the parameter sets shipped with flexjoint.

    Examples
    --------
    >>> "comau_axis1" in available_parameter_sets()
    True
    """
    return sorted(_shipped())


@functools.cache
def _shipped() -> dict[str, dict[str, Any]]:
    """The shipped parameter sets, parsed once (package data does not change in a run)."""
    root = resources.files("flexjoint.models") / "data"
    sets = {}
    for p in root.iterdir():
        if p.name.endswith(".toml"):
            # a parameter set names its model; other data files (model sets) do not
            data = tomllib.loads(p.read_text("utf-8"))
            if data.get("model") in _MODELS:
                sets[p.name[:-5]] = data
    return sets


def _read_toml(name_or_path: str | Path) -> tuple[dict[str, Any], str]:
    path = Path(name_or_path)
    if path.suffix == ".toml" and path.exists():
        label = str(path)
        try:
            text = path.read_text(encoding="utf-8")
        except (OSError, UnicodeDecodeError) as exc:
            raise InputError("parameter_set", f"cannot read {label}: {exc}") from None
    else:
        name = str(name_or_path)
        if name not in available_parameter_sets():
            raise InputError(
                "parameter_set",
                f"unknown parameter set {name!r}; built-in: {available_parameter_sets()}, "
                "or give the path of a .toml file",
            )
        return copy.deepcopy(_shipped()[name]), name
    try:
        return tomllib.loads(text), label
    except tomllib.TOMLDecodeError as exc:
        raise InputError("parameter_set", f"{label} is not valid TOML: {exc}") from None


def load_parameter_set(name_or_path: str | Path) -> Any:
    """Load a shipped parameter set by name, or a TOML file by path.

    Returns a :class:`FourMassParams`, :class:`TwoMassParams` or
    :class:`MotorLinkParams` depending on the file's ``model`` key.

    Parameters
    ----------
    name_or_path : str or pathlib.Path
        Name of a shipped set (``"comau_axis1"``, ``"benchmark_nominal"``, ...)
        or the path of a TOML file with a ``model`` key and a ``[parameters]``
        table.

    Examples
    --------
    >>> load_parameter_set("comau_axis1").Kr
    191.35
    """
    data, label = _read_toml(name_or_path)
    if "model" not in data:
        raise InputError(f"{label}.model", f"missing key; allowed values: {sorted(_MODELS)}")
    model = data["model"]
    if not isinstance(data.get("parameters", {}), dict):
        raise InputError(f"{label}.parameters", "must be a table of parameter values")
    values = dict(data.get("parameters", {}))
    if model == "fourmass":
        gear = data.get("gear", {})
        for key in ("k1_low_ratio", "break_point", "segments"):
            if key in gear:
                values[key] = gear[key]
    elif model == "motorlink":
        for key, value in data.get("link_inertia", {}).items():
            values[f"Jl_{key}"] = value
    return params_from_dict(str(model), values, source=f"{label}.parameters")
