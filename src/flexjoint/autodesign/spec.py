"""The automatic-design problem: the joint, the operating range, the box and specs only.

No weights, no ``Kc``, no post-processing settings: the search chooses them.
The specs use the design config's names (``[position.requirements]
rise_time_max``, ``overshoot_max``; ``[position.link_requirements]
overshoot_max``) plus the drive engineer's specs of docs/method.md#metrics:
the ramp error at the rated ramp speed, a load-torque step (peak errors and the
recovery time to 2 % of the peak), a noise limit on the controller's
high-frequency gain, and the torque limit on the rated step.

Every field is validated; an error names the field and the allowed range.
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..design.config import apply_overrides
from ..errors import InputError, check_positive, check_range
from ..models import MotorLinkParams, load_parameter_set

__all__ = [
    "DEFAULT_AUTODESIGN_TOML",
    "AutodesignSpec",
    "apply_overrides",
    "default_autodesign",
    "load_autodesign",
    "parse_autodesign",
]

#: The built-in problem: the study's chapter-4/5 position specs over the whole
#: inertia range (chapter 6) and Table 5.1's box without its wide Kt row.
DEFAULT_AUTODESIGN_TOML = """\
# flexjoint autodesign: specs and the operating range only (no weights, no Kc).
name = "comau_axis1_auto"
description = "COMAU axis 1: chapter-4/5 specs, chapter-6 inertia range, Table 5.1 box"

[plant]
parameter_set = "comau_axis1"
Kt = 1.0536                      # implied by the study's loop (4.15); never printed

[range]                          # operating range of the link inertia (kg m^2)
Jl_min = 122.082355609927
Jl_max = 1647.77302847327
points = 5                       # log-spaced inertias the search judges candidates on

[uncertainty]                    # Table 5.1 without its Jl row and its wide Kt +-30 % row
Jm = {rel = 0.05}
Kt = {rel = 0.05}
Kr = {rel = 0.10}
d = {rel = 0.30}
fm = {rel = 0.10}
f = {low = 0.05, high = 0.1}

[drive]
torque_limit = 25.0              # |um| <= torque_limit (N m)
step_amplitude = 0.1             # rated step of the motor-angle reference (rad)
ramp_speed = 1.0                 # rated ramp speed (rad/s)

[velocity.requirements]          # velocity loop, position loop open (worst plant)
phase_margin_min = 45.0          # deg (a drive engineer's usual floor)
gain_margin_min_db = 6.0         # dB, nearest phase crossover in either direction
noise_gain_max = 100.0           # max |um / speed noise| over frequency (N m s/rad)

[position.requirements]          # chapters 4-6
overshoot_max = 0.005
rise_time_max = 0.2
ramp_error_max = 1e-4            # steady-state error at the rated ramp speed (rad)
phase_margin_min = 45.0          # deg, velocity loop closed, broken at the motor angle
gain_margin_min_db = 6.0         # dB
noise_gain_max = 250.0           # max |um / motor-angle noise| over frequency (N m/rad)

[position.link_requirements]     # the link angle (x Kr)
overshoot_max = 0.01

[load]                           # 1 N m load-torque step on the link, reference at rest
recovery_time_max = 1.0          # motor-angle error stays within 2 % of its peak after (s)
peak_motor_error_max = 1e-3      # rad

[search]
max_runs = 16                    # synthesis runs (each designs both loops)
time_budget = 40.0               # CPU s of search before the closest result is kept
"""

_TOP = {
    "name", "description", "plant", "range", "uncertainty", "drive", "velocity", "position", "load",
}  # fmt: skip
#: Specs that are floors (a larger value is better); every other spec is a ceiling.
MIN_SPECS = frozenset(
    {"velocity_phase_margin", "velocity_gain_margin", "position_phase_margin",
     "position_gain_margin"}
)  # fmt: skip
_MARGIN_KEYS = {"phase_margin_min", "gain_margin_min_db", "noise_gain_max"}
_BOX = ("Jm", "Kt", "Kr", "d", "fm", "f")


@dataclass(frozen=True)
class AutodesignSpec:
    """The automatic-design problem (see :data:`DEFAULT_AUTODESIGN_TOML`).

    Parameters
    ----------
    name, description : str
        Names the outputs.
    params : MotorLinkParams
        Nominal joint parameters (``Jl`` is the range's geometric middle).
    kt : float
        Nominal actuator gain ``Kt``.
    jl_min, jl_max : float
        Inertia range [kg m²].
    points : int
        Log-spaced inertias of the search set.
    box : dict
        ``name -> (low, high)`` absolute bounds (``Jm, Kt, Kr, d, fm, f``).
    torque_limit, step_amplitude, ramp_speed : float
        Drive limits and the rated move (N m, rad, rad/s).
    overshoot_max, rise_time_max, ramp_error_max : float or None
        Position-loop specs (fraction, s, rad).
    link_overshoot_max : float or None
        Link-angle overshoot (fraction).
    recovery_time_max, peak_motor_error_max : float or None
        Load-step specs (s, rad per N m).
    margins : dict
        ``velocity_phase_margin``, ``velocity_gain_margin``, ``position_phase_margin``,
        ``position_gain_margin`` (floors, deg and dB), ``velocity_noise_gain``,
        ``position_noise_gain`` (ceilings, N m s/rad and N m/rad); only those given
        (see :mod:`flexjoint.autodesign.margins`).
    max_runs : int
        Synthesis runs of the search.
    time_budget : float
        Search time [CPU s of the process: a wall-clock budget would make the result
        depend on the machine's load].
    """

    name: str
    description: str
    params: MotorLinkParams
    kt: float
    jl_min: float
    jl_max: float
    points: int
    box: dict[str, tuple[float, float]]
    torque_limit: float
    step_amplitude: float
    ramp_speed: float
    overshoot_max: float | None
    rise_time_max: float | None
    ramp_error_max: float | None
    link_overshoot_max: float | None
    recovery_time_max: float | None
    peak_motor_error_max: float | None
    max_runs: int = 12
    time_budget: float = 45.0
    margins: dict[str, float] = field(default_factory=dict)
    source: dict[str, Any] = field(default_factory=dict, compare=False)

    def limits(self) -> dict[str, float]:
        """The specs as ``metric -> limit`` (only those given).

        Examples
        --------
        >>> sorted(default_autodesign().limits())[:3]
        ['link_overshoot', 'load_peak_motor', 'load_recovery']
        """
        pairs = {
            "overshoot": self.overshoot_max,
            "rise_time": self.rise_time_max,
            "ramp_error": self.ramp_error_max,
            "link_overshoot": self.link_overshoot_max,
            "load_recovery": self.recovery_time_max,
            "load_peak_motor": self.peak_motor_error_max,
            "peak_torque": self.torque_limit,
        }
        out = {k: float(v) for k, v in pairs.items() if v is not None}
        out.update(self.margins)
        return out


def _table(where: str, v: Any, allowed: set[str]) -> dict[str, Any]:
    if not isinstance(v, dict):
        raise InputError(where, f"must be a table, got {type(v).__name__}")
    bad = sorted(set(v) - allowed)
    if bad:
        raise InputError(f"{where}.{bad[0]}", f"unknown key; allowed: {', '.join(sorted(allowed))}")
    return v


def _num(where: str, v: Any) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        raise InputError(where, f"must be a finite number, got {v!r}")
    return float(v)


def _opt(t: dict[str, Any], where: str, key: str, lo: float, hi: float) -> float | None:
    if key not in t:
        return None
    return check_range(f"{where}.{key}", _num(f"{where}.{key}", t[key]), lo, hi, lo_open=True)


def _box(t: dict[str, Any], p: MotorLinkParams, kt: float) -> dict[str, tuple[float, float]]:
    _table("uncertainty", t, set(_BOX))
    out = {}
    for name, v in t.items():
        where = f"uncertainty.{name}"
        nominal = kt if name == "Kt" else getattr(p, name)
        e = _table(where, v, {"rel", "low", "high"})
        if "rel" in e:
            if set(e) != {"rel"}:
                raise InputError(where, "give either rel or low/high, not both")
            r = check_range(f"{where}.rel", _num(f"{where}.rel", e["rel"]), 0.0, 0.9, lo_open=True)
            out[name] = (nominal * (1 - r), nominal * (1 + r))
        else:
            if set(e) != {"low", "high"}:
                raise InputError(where, "needs rel, or both low and high")
            lo, hi = _num(f"{where}.low", e["low"]), _num(f"{where}.high", e["high"])
            if not 0 <= lo < hi:
                raise InputError(where, f"needs 0 <= low < high, got low={lo:g}, high={hi:g}")
            out[name] = (lo, hi)
    return out


def _margins(loop: str, t: dict[str, Any]) -> dict[str, float]:
    """The margin and noise specs of one loop's requirements table."""
    w = f"{loop}.requirements"
    out = {}
    for key, name, hi in (
        ("phase_margin_min", "phase_margin", 90.0),
        ("gain_margin_min_db", "gain_margin", 60.0),
        ("noise_gain_max", "noise_gain", 1e9),
    ):
        v = _opt(t, w, key, 0.0, hi)
        if v is not None:
            out[f"{loop}_{name}"] = v
    return out


def parse_autodesign(data: dict[str, Any]) -> AutodesignSpec:
    """Validate an autodesign config (a parsed TOML mapping).

    Parameters
    ----------
    data : dict
        Tables ``plant``, ``range``, ``uncertainty``, ``drive``, ``position``,
        ``load``, ``search`` (see :data:`DEFAULT_AUTODESIGN_TOML`).

    Returns
    -------
    AutodesignSpec

    Raises
    ------
    InputError
        Naming the field, e.g. ``position.requirements.rise_time_max``.

    Examples
    --------
    >>> d = tomllib.loads(DEFAULT_AUTODESIGN_TOML)
    >>> d["drive"]["torque_limit"] = -1
    >>> parse_autodesign(d)
    Traceback (most recent call last):
    ...
    flexjoint.errors.InputError: drive.torque_limit: must lie in (0, 1e+06], got -1
    """
    _table("autodesign", data, _TOP | {"search"})
    pl = _table("plant", data.get("plant", {}), {"parameter_set", "Kt"})
    p = load_parameter_set(pl.get("parameter_set", "comau_axis1"))
    if not isinstance(p, MotorLinkParams):
        raise InputError("plant.parameter_set", "must be a motor-link parameter set")
    kt = check_positive("plant.Kt", _num("plant.Kt", pl.get("Kt", 1.0536)))
    rg = _table("range", data.get("range", {}), {"Jl_min", "Jl_max", "points"})
    lo = check_positive("range.Jl_min", _num("range.Jl_min", rg.get("Jl_min", p.Jl)))
    hi = check_positive("range.Jl_max", _num("range.Jl_max", rg.get("Jl_max", p.Jl)))
    if hi < lo:
        raise InputError("range.Jl_max", f"must be >= Jl_min = {lo:g}, got {hi:g}")
    pts = rg.get("points", 5)
    if isinstance(pts, bool) or not isinstance(pts, int) or not 1 <= pts <= 50:
        raise InputError("range.points", f"must be an integer in [1, 50], got {pts!r}")
    box = _box(data.get("uncertainty", {}), p, kt)
    dr = _table("drive", data.get("drive", {}), {"torque_limit", "step_amplitude", "ramp_speed"})
    tl = check_range("drive.torque_limit", _num("drive.torque_limit", dr.get("torque_limit", 25.0)),
                     0.0, 1e6, lo_open=True)  # fmt: skip
    amp = check_range("drive.step_amplitude", _num("drive.step_amplitude",
                      dr.get("step_amplitude", 0.1)), 0.0, 1e6, lo_open=True)  # fmt: skip
    rs = check_range("drive.ramp_speed", _num("drive.ramp_speed", dr.get("ramp_speed", 1.0)),
                     0.0, 1e6, lo_open=True)  # fmt: skip
    pos = _table("position", data.get("position", {}), {"requirements", "link_requirements"})
    rq = _table(
        "position.requirements",
        pos.get("requirements", {}),
        {"overshoot_max", "rise_time_max", "ramp_error_max"} | _MARGIN_KEYS,
    )
    ve = _table("velocity", data.get("velocity", {}), {"requirements"})
    vr = _table("velocity.requirements", ve.get("requirements", {}), _MARGIN_KEYS)
    margins = _margins("velocity", vr) | _margins("position", rq)
    lr = _table("position.link_requirements", pos.get("link_requirements", {}), {"overshoot_max"})
    ld = _table("load", data.get("load", {}), {"recovery_time_max", "peak_motor_error_max"})
    se = _table("search", data.get("search", {}), {"max_runs", "time_budget"})
    runs = se.get("max_runs", 12)
    if isinstance(runs, bool) or not isinstance(runs, int) or not 1 <= runs <= 200:
        raise InputError("search.max_runs", f"must be an integer in [1, 200], got {runs!r}")
    budget = check_range("search.time_budget", _num("search.time_budget",
                         se.get("time_budget", 45.0)), 0.0, 3600.0, lo_open=True)  # fmt: skip
    W = "position.requirements"
    return AutodesignSpec(
        name=str(data.get("name", "autodesign")),
        description=str(data.get("description", "")),
        params=p.replace(Jl=math.sqrt(lo * hi)),
        kt=kt,
        jl_min=lo,
        jl_max=hi,
        points=pts,
        box=box,
        torque_limit=tl,
        step_amplitude=amp,
        ramp_speed=rs,
        overshoot_max=_opt(rq, W, "overshoot_max", 0.0, 1.0),
        rise_time_max=_opt(rq, W, "rise_time_max", 0.0, 1e3),
        ramp_error_max=_opt(rq, W, "ramp_error_max", 0.0, 1e3),
        link_overshoot_max=_opt(lr, "position.link_requirements", "overshoot_max", 0.0, 1.0),
        recovery_time_max=_opt(ld, "load", "recovery_time_max", 0.0, 1e3),
        peak_motor_error_max=_opt(ld, "load", "peak_motor_error_max", 0.0, 1e3),
        max_runs=runs,
        time_budget=budget,
        margins=margins,
        source=data,
    )


def default_autodesign() -> AutodesignSpec:
    """The built-in problem (:data:`DEFAULT_AUTODESIGN_TOML`).

    Returns
    -------
    AutodesignSpec

    Examples
    --------
    >>> s = default_autodesign()
    >>> s.rise_time_max, s.torque_limit, len(s.box)
    (0.2, 25.0, 6)
    """
    return parse_autodesign(tomllib.loads(DEFAULT_AUTODESIGN_TOML))


def load_autodesign(path: str | Path | None, sets: list[str] | None = None) -> AutodesignSpec:
    """Read and validate an autodesign TOML file.

    Parameters
    ----------
    path : str or Path or None
        The file (``None``: the built-in default).
    sets : list of str, optional
        ``TABLE.KEY=VALUE`` overrides (:func:`apply_overrides`).

    Returns
    -------
    AutodesignSpec

    Examples
    --------
    >>> load_autodesign(None, ["position.requirements.rise_time_max=0.3"]).rise_time_max
    0.3
    >>> import tempfile, os
    >>> with tempfile.TemporaryDirectory() as d:
    ...     f = os.path.join(d, "a.toml")
    ...     _ = open(f, "w").write(DEFAULT_AUTODESIGN_TOML)
    ...     load_autodesign(f).name
    'comau_axis1_auto'
    """
    if path is None:
        return parse_autodesign(apply_overrides(tomllib.loads(DEFAULT_AUTODESIGN_TOML), sets or []))
    try:
        text = Path(path).read_text(encoding="utf-8")
    except OSError as exc:
        raise InputError("CONFIG", f"cannot read {path}: {exc.strerror}") from exc
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise InputError("CONFIG", f"{path} is not valid TOML: {exc}") from exc
    return parse_autodesign(apply_overrides(data, sets or []))
