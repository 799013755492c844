"""TOML design configurations: schema, validation and the built-in default.

A config names a parameter set (built-in or a file), optional parameter
overrides, the loop blocks, the solver, and for each loop either explicit
weights or ``weights = "from_specs"`` with specs and shaping frequencies. Every
problem is an :class:`~flexjoint.errors.InputError` naming the dotted field.

Schema (see ``flexjoint/configs/comau_axis1_ch4.toml`` for a full example)::

    name = "..."
    [plant]      parameter_set = "comau_axis1" | "path.toml";  [plant.parameters] overrides
    [blocks]     Kt (required), Kt_note, Gs, Kd
    [solver]     name = "central" | "lmi" | "riccati", relax
    [velocity] / [position]
        W1, lambda, W2, [W3], [WS], [WT]      transfer functions as factored strings
        or: weights = "from_specs", [.specs] overshoot, rise_time, settling_time,
            ramp_error, and omega1, omega3, lam_factor
        [.post]  cancel_rtol, remove_pairs_below, integrator, fast_pole, kc, [.post.kc_search]
        [.requirements] overshoot_max, rise_time_max, settling_time_max
    [structure] (optional, read by `flexjoint design`; see design.structure.parse_structure)
    [simulation] (optional, read by `flexjoint simulate`; see parse_simulation)
        amplitude, reference, duration, torque_limit, mode, fs, method,
        load_step, load_time, substeps, antiwindup
"""

from __future__ import annotations

import copy
import dataclasses
import math
import tomllib
from importlib import resources
from pathlib import Path
from typing import Any

import control
import numpy as np

from ..analysis.loops import LoopBlocks
from ..errors import FlexjointError, InputError, check_positive
from ..factored import parse_factored
from ..models import MotorLinkParams, load_parameter_set
from ..shaping.specs import Specs, constraints
from ..shaping.weights import weights_from_constraints
from .schema import MAX_ROOT, DesignConfig, KcSearch, LoopSpec, PostProcessing, Requirements

__all__ = [
    "DEFAULT_CONFIG",
    "apply_overrides",
    "default_config",
    "load_config",
    "parse_config",
    "parse_simulation",
    "read_toml",
]

#: Name of the built-in default config (the study's chapter-4 design).
DEFAULT_CONFIG = "comau_axis1_ch4"
SOLVERS = ("central", "lmi", "riccati")

_TOP = {
    "name",
    "description",
    "plant",
    "blocks",
    "solver",
    "velocity",
    "position",
    "simulation",
    "schedule",
    "structure",
}
_LOOP = {
    "link_requirements",
    "W1",
    "lambda",
    "W2",
    "W3",
    "WS",
    "WT",
    "weights",
    "specs",
    "omega1",
    "omega3",
    "lam_factor",
    "post",
    "requirements",
}
_POST = {"cancel_rtol", "remove_pairs_below", "integrator", "fast_pole", "kc", "kc_search"}
_KCS = {"lo", "hi", "points", "phase_margin_min", "gain_margin_min_db", "safety"}
_REQ = {"overshoot_max", "rise_time_max", "settling_time_max"}
_SPECS = {"overshoot", "rise_time", "settling_time", "settling_band", "ramp_error"}
_SIM_NUMBERS = {"amplitude", "duration", "torque_limit", "fs", "load_step", "load_time"}
_SIM_WORDS = {"reference", "mode", "method", "antiwindup"}


def _table(where: str, value: Any, allowed: set[str]) -> dict[str, Any]:
    if not isinstance(value, dict):
        raise InputError(where, f"must be a table, got {type(value).__name__}")
    unknown = sorted(set(value) - allowed)
    if unknown:
        raise InputError(
            f"{where}.{unknown[0]}" if where else unknown[0],
            f"unknown key; allowed: {sorted(allowed)}",
        )
    return value


#: Largest magnitude of a config number, and smallest non-zero one: beyond them
#: the double-precision synthesis overflows or loses the value (a W1 gain of 1e300
#: overflowed the central Riccati solver); every number is checked against them
#: when the config is read, before any work.
MAX_MAGNITUDE = 1e12
MIN_MAGNITUDE = 1e-12
#: A ``[plant.parameters]`` override stays within this factor of the parameter
#: set's own value (a different joint gets its own parameter set file): a motor
#: inertia of 1e6 times the set's made the velocity plant vanish numerically
#: and failed the synthesis's own verification instead of being refused.
OVERRIDE_FACTOR = 1e3


def _number(where: str, value: Any, *, allow_inf: bool = False) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise InputError(where, f"must be a number, got {value!r}")
    x = float(value)
    if x != x:
        raise InputError(where, "must be a number, got NaN")
    if allow_inf and x == math.inf:
        return x
    if x in (math.inf, -math.inf):
        raise InputError(where, f"must be finite, got {x}")
    if abs(x) > MAX_MAGNITUDE or (x != 0 and abs(x) < MIN_MAGNITUDE):
        raise InputError(
            where,
            f"magnitude must lie in [{MIN_MAGNITUDE:g}, {MAX_MAGNITUDE:g}] (or be 0), got {x:g}",
        )
    return x


def _tf(where: str, value: Any) -> control.TransferFunction:
    if isinstance(value, bool):
        raise InputError(where, f"must be a transfer function string or a number, got {value!r}")
    if isinstance(value, (int, float)):
        return control.tf([_number(where, value)], [1.0])
    if not isinstance(value, str):
        raise InputError(where, f"must be a transfer function string, got {type(value).__name__}")
    f = parse_factored(value, field=where)
    z = f.zpk
    gain = abs(float(z.gain))
    if gain != 0 and math.isfinite(gain) and not MIN_MAGNITUDE <= gain <= MAX_MAGNITUDE:
        raise InputError(
            where,
            f"gain magnitude must lie in [{MIN_MAGNITUDE:g}, {MAX_MAGNITUDE:g}], got {gain:g}",
        )
    roots = np.concatenate([np.asarray(z.zeros, complex), np.asarray(z.poles, complex)])
    if roots.size and float(np.max(np.abs(roots))) > MAX_ROOT:
        raise InputError(
            where,
            f"roots must lie within |s| <= {MAX_ROOT:g} rad/s, got one at "
            f"{complex(roots[np.argmax(np.abs(roots))]):.4g}",
        )
    return f.tf()


def _check_weight(
    where: str, W: control.TransferFunction, *, allow_origin: bool, proper: bool = True
) -> None:
    """Positive gain, proper (synthesis weights; verification weights WS, WT may
    be improper), and stable (poles at the origin allowed for W1, WS)."""
    from ..lti import to_zpk

    Wz = to_zpk(W, cancel_rtol=0.0)
    k, z, p = Wz.gain, Wz.zeros, Wz.poles
    if not k > 0 or not np.isfinite(k):
        raise InputError(where, f"weight gain must be finite and > 0, got {k:g}")
    if proper and len(z) > len(p):
        raise InputError(
            where,
            f"improper weight ({len(z)} zeros > {len(p)} poles); "
            "weights must be proper (put derivative factors on the plant side)",
        )
    bad = [r for r in p if r.real > 0 or (r.real == 0 and not (allow_origin and abs(r) == 0))]
    if bad:
        raise InputError(
            where,
            f"unstable weight: poles {[complex(b) for b in bad]} must have "
            "negative real parts" + (" (or lie at the origin)" if allow_origin else ""),
        )


def _post(where: str, t: dict[str, Any]) -> PostProcessing:
    t = _table(where, t, _POST)
    kw: dict[str, Any] = {}
    for key in ("cancel_rtol", "remove_pairs_below", "fast_pole", "kc"):
        if key in t:
            kw[key] = _number(f"{where}.{key}", t[key])
    if "integrator" in t:
        if not isinstance(t["integrator"], bool):
            raise InputError(
                f"{where}.integrator", f"must be true or false, got {t['integrator']!r}"
            )
        kw["integrator"] = t["integrator"]
    if "kc_search" in t:
        s = _table(f"{where}.kc_search", t["kc_search"], _KCS)
        skw = {k: _number(f"{where}.kc_search.{k}", v) for k, v in s.items() if k != "points"}
        if "points" in s:
            if not isinstance(s["points"], int) or isinstance(s["points"], bool):
                raise InputError(
                    f"{where}.kc_search.points", f"must be an integer, got {s['points']!r}"
                )
            skw["points"] = s["points"]
        kw["kc_search"] = _wrap(f"{where}.kc_search", KcSearch, **skw)
    return _wrap(where, PostProcessing, **kw)


def _wrap(where: str, cls: type, **kw: Any) -> Any:
    """Construct ``cls`` and prefix the field names of its errors with ``where``."""
    try:
        return cls(**kw)
    except InputError as exc:
        field = exc.field
        for prefix in ("kc_search.", "post.", "requirements.", "blocks.", "specs."):
            if field.startswith(prefix):
                field = field[len(prefix) :]
        raise InputError(f"{where}.{field}", str(exc).split(": ", 1)[1]) from None


def _requirements(where: str, value: Any) -> Requirements:
    r = _table(where, value, _REQ)
    return _wrap(where, Requirements, **{k: _number(f"{where}.{k}", v) for k, v in r.items()})


def _lambda(where: str, value: Any, W1: control.TransferFunction) -> float:
    """``lambda`` of W1mod = W1 s^k/(s+lambda)^k (1.27): > 0 and at most the modulus of
    W1's lowest zero, so that W1mod keeps W1's shape (the study's lambda lie 8x below it)."""
    from ..lti import to_zpk

    lam = check_positive(f"{where}.lambda", _number(f"{where}.lambda", value))
    zeros = np.abs(np.asarray(to_zpk(W1, cancel_rtol=0.0).zeros, complex))
    zeros = zeros[zeros > 0]
    if zeros.size and lam > float(zeros.min()):
        raise InputError(
            f"{where}.lambda",
            f"must lie in (0, {float(zeros.min()):.4g}] rad/s (at most the lowest zero of "
            f"{where}.W1, so that W1mod = W1 s/(s+lambda) of (1.27) keeps its shape), "
            f"got {lam:g}",
        )
    return lam


def _loop(where: str, t: Any) -> LoopSpec:
    t = _table(where, t, _LOOP)
    req = _requirements(f"{where}.requirements", t.get("requirements", {}))
    link_req = None
    if "link_requirements" in t:
        link_req = _requirements(f"{where}.link_requirements", t["link_requirements"])
    post = _post(f"{where}.post", t.get("post", {}))
    extra = {k: _tf(f"{where}.{k}", t[k]) for k in ("W3", "WS", "WT") if k in t}
    for key in ("WS", "WT"):
        if key in extra:
            _check_weight(f"{where}.{key}", extra[key], allow_origin=True, proper=False)
    if t.get("weights") == "from_specs":
        for key in ("W1", "W2", "lambda"):
            if key in t:
                raise InputError(f"{where}.{key}", 'must not be given with weights = "from_specs"')
        sp = _table(f"{where}.specs", t.get("specs", {}), _SPECS)
        for key in ("overshoot", "rise_time", "settling_time"):
            if key not in sp:
                raise InputError(f"{where}.specs.{key}", 'required with weights = "from_specs"')
        specs = _wrap(
            f"{where}.specs", Specs, **{k: _number(f"{where}.specs.{k}", v) for k, v in sp.items()}
        )
        for key in ("omega1", "omega3"):
            if key not in t:
                raise InputError(f"{where}.{key}", 'required with weights = "from_specs"')
        c = constraints(specs)
        omega1 = _number(f"{where}.omega1", t["omega1"])
        omega3 = _number(f"{where}.omega3", t["omega3"])
        lam_factor = _number(f"{where}.lam_factor", t.get("lam_factor", 0.1))
        try:
            w = weights_from_constraints(c, omega1, omega3, lam_factor)
        except InputError as exc:
            raise InputError(f"{where}.{exc.field}", str(exc).split(": ", 1)[1]) from None
        return LoopSpec(
            W1=w.WS,
            lam=w.lam,
            W2=w.W2mod,
            post=post,
            requirements=req,
            link_requirements=link_req,
            WS=extra.get("WS", w.WS),
            WT=extra.get("WT", w.WT),
            W3=extra.get("W3"),
        )
    if "weights" in t:
        raise InputError(
            f"{where}.weights", f'the only allowed value is "from_specs", got {t["weights"]!r}'
        )
    for key in ("W1", "W2", "lambda"):
        if key not in t:
            raise InputError(f"{where}.{key}", 'missing (or set weights = "from_specs")')
    W1 = _tf(f"{where}.W1", t["W1"])
    _check_weight(f"{where}.W1", W1, allow_origin=True)
    lam = _lambda(where, t["lambda"], W1)
    spec = LoopSpec(
        W1=W1,
        lam=lam,
        W2=_tf(f"{where}.W2", t["W2"]),
        post=post,
        requirements=req,
        link_requirements=link_req,
        **extra,
    )
    _check_weight(f"{where}.W2", control.tf(spec.W2), allow_origin=False)
    if spec.W3 is not None:
        _check_weight(f"{where}.W3", control.tf(spec.W3), allow_origin=False)
    return spec


def parse_config(data: dict[str, Any], *, base_dir: Path | None = None) -> DesignConfig:
    """Validate a config mapping (as read from TOML) into a :class:`DesignConfig`.

    Parameters
    ----------
    data : dict
        The config mapping, as returned by :func:`read_toml`: tables
        ``[plant]`` (``parameter_set`` name or ``.toml`` path, optional
        ``[plant.parameters]`` overrides of ``Jm``, ``Jl``, ``fm``, ``f``,
        ``K``, ``Kr``, ``d``), ``[blocks]`` (``Kt`` required), optional
        ``[solver]`` and ``[simulation]``, and the ``[velocity]`` and
        ``[position]`` loop tables; optional top-level ``name``.
    base_dir : Path, optional
        Directory against which a relative ``plant.parameter_set`` path ending
        in ``.toml`` is resolved (the config file's directory); ``None`` leaves
        it relative to the working directory.

    Returns
    -------
    DesignConfig
        The validated design configuration.

    Raises
    ------
    InputError
        Naming the first missing or invalid field (dotted, e.g.
        ``plant.parameter_set``) and what is allowed.

    Examples
    --------
    >>> parse_config({"plant": {}})
    Traceback (most recent call last):
    ...
    flexjoint.errors.InputError: plant.parameter_set: missing
    """
    data = _table("", data, _TOP)
    plant = _table("plant", data.get("plant", {}), {"parameter_set", "parameters"})
    if "parameter_set" not in plant:
        raise InputError("plant.parameter_set", "missing")
    ps = plant["parameter_set"]
    if not isinstance(ps, str):
        raise InputError("plant.parameter_set", f"must be a name or a path, got {ps!r}")
    if ps.endswith(".toml") and base_dir is not None and not Path(ps).is_absolute():
        ps = str(base_dir / ps)
    try:
        params = load_parameter_set(ps)
    except InputError as exc:
        field = exc.field if exc.field.startswith("plant.") else f"plant.{exc.field}"
        raise InputError(field, str(exc).split(": ", 1)[1]) from None
    if not isinstance(params, MotorLinkParams):
        raise InputError(
            "plant.parameter_set",
            f"the nested design needs a motor-link model, {ps!r} is a {type(params).__name__}",
        )
    for f in dataclasses.fields(params):
        v = getattr(params, f.name)
        if isinstance(v, float):
            _number(f"plant.parameter_set {ps}: {f.name}", v)
    overrides = plant.get("parameters", {})
    if not isinstance(overrides, dict):
        raise InputError("plant.parameters", "must be a table of parameter overrides")
    for key, value in overrides.items():
        if key not in ("Jm", "Jl", "fm", "f", "K", "Kr", "d"):
            raise InputError(
                f"plant.parameters.{key}", "unknown parameter; allowed: Jm, Jl, fm, f, K, Kr, d"
            )
        params = _replace(params, key, value)
    if "blocks" not in data:
        raise InputError(
            "blocks.Kt", "missing (the motor torque constant; the study's (4.15) implies 1.0536)"
        )
    bl = _table("blocks", data["blocks"], {"Kt", "Kt_note", "Gs", "Kd"})
    if "Kt" not in bl:
        raise InputError(
            "blocks.Kt", "missing (the motor torque constant; the study's (4.15) implies 1.0536)"
        )
    note = bl.get("Kt_note", "given in the config")
    if not isinstance(note, str):
        raise InputError("blocks.Kt_note", "must be a string")
    bkw = {k: _number(f"blocks.{k}", bl[k]) for k in ("Kt", "Gs", "Kd") if k in bl}
    blocks = _wrap("blocks", LoopBlocks, Kt_note=note, **bkw)
    sol = _table("solver", data.get("solver", {}), {"name", "relax"})
    solver = sol.get("name", "central")
    if solver not in SOLVERS:
        raise InputError("solver.name", f"must be one of {list(SOLVERS)}, got {solver!r}")
    relax = _number("solver.relax", sol.get("relax", 1.02))
    if not 1.0005 <= relax <= 2.0:
        raise InputError("solver.relax", f"must lie in [1.0005, 2], got {relax:g}")
    for key in ("velocity", "position"):  # each loop table: present, and a table
        if key not in data:
            raise InputError(key, "missing loop table")
        if not isinstance(data[key], dict):
            raise InputError(key, f"must be a table ([{key}]), got {type(data[key]).__name__}")
    if "simulation" in data:
        parse_simulation(data["simulation"])  # validated now; used by `flexjoint simulate`
    if "structure" in data:
        from .structure import parse_structure

        parse_structure(data["structure"])  # validated now; used by `flexjoint design`
    name = data.get("name", "design")
    if not isinstance(name, str) or not name:
        raise InputError("name", f"must be a non-empty string, got {name!r}")
    return DesignConfig(
        params=params,
        blocks=blocks,
        velocity=_loop("velocity", data["velocity"]),
        position=_loop("position", data["position"]),
        solver=solver,
        relax=relax,
        name=name,
        parameter_set=plant["parameter_set"],
    )


def parse_simulation(value: Any = None, **overrides: Any) -> Any:
    """Validate the optional ``[simulation]`` table into
    :class:`flexjoint.simulate.nested.SimulationSettings`.

    Keys: ``amplitude`` (rad, motor-angle reference step, or ramp slope in
    rad/s), ``reference`` ("step" | "ramp"), ``duration`` (s),
    ``torque_limit`` (N m, ``inf`` allowed), ``mode`` ("continuous" |
    "discrete"), ``fs`` (Hz), ``method`` ("tustin" | "zoh"), ``load_step``
    (N m on the link), ``load_time`` (s), ``substeps`` (integer),
    ``antiwindup`` (a scheme of :data:`flexjoint.simulate.antiwindup.SCHEMES`). Missing keys
    take the defaults of ``SimulationSettings``. ``overrides`` (e.g. command
    line flags) replace table values; ``None`` means "not given".

    Parameters
    ----------
    value : dict, optional
        The ``[simulation]`` table; ``None`` (default) means an empty table.
    **overrides
        Settings (same keys as the table) that replace the table's values;
        a value of ``None`` is ignored.

    Returns
    -------
    flexjoint.simulate.nested.SimulationSettings
        The validated settings.

    Raises
    ------
    InputError
        An unknown key or an invalid value, named ``simulation.<key>``.

    Examples
    --------
    >>> parse_simulation({"amplitude": 0.5, "mode": "discrete"}, fs=4000.0).fs
    4000.0
    >>> parse_simulation({"torque_limit": -3})
    Traceback (most recent call last):
    ...
    flexjoint.errors.InputError: simulation.torque_limit: must be > 0 (N m) or inf, got -3.0
    """
    from ..simulate.nested import SimulationSettings

    t = _table(
        "simulation", {} if value is None else value, _SIM_NUMBERS | _SIM_WORDS | {"substeps"}
    )
    kw: dict[str, Any] = {
        k: _number(f"simulation.{k}", v, allow_inf=k == "torque_limit")  # inf: no limit
        for k, v in t.items()
        if k in _SIM_NUMBERS
    }
    for key in _SIM_WORDS & set(t):
        if not isinstance(t[key], str):
            raise InputError(f"simulation.{key}", f"must be a string, got {t[key]!r}")
        kw[key] = t[key]
    if "substeps" in t:
        if isinstance(t["substeps"], bool) or not isinstance(t["substeps"], int):
            raise InputError("simulation.substeps", f"must be an integer, got {t['substeps']!r}")
        kw["substeps"] = t["substeps"]
    for key, v in overrides.items():
        if key not in _SIM_NUMBERS | _SIM_WORDS | {"substeps"}:
            raise InputError(f"simulation.{key}", "unknown setting")
        if v is not None:
            kw[key] = v
    return SimulationSettings(**kw)


def _replace(params: MotorLinkParams, key: str, value: Any) -> MotorLinkParams:
    where = f"plant.parameters.{key}"
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        _number(where, value)  # the type, NaN and inf messages of every config number
    v0 = float(getattr(params, key))
    if v0 > 0 and value != 0:
        lo, hi = v0 / OVERRIDE_FACTOR, v0 * OVERRIDE_FACTOR
        if not lo <= abs(value) <= hi:
            raise InputError(
                where,
                f"must lie within a factor {OVERRIDE_FACTOR:g} of the parameter set's {v0:g}, "
                f"i.e. in [{lo:.4g}, {hi:.4g}] (another joint gets its own parameter set "
                f'file: plant.parameter_set = "my_joint.toml"), got {float(value):g}',
            )
    v = _number(where, value)
    try:
        return params.replace(**{key: v})
    except InputError as exc:
        raise InputError(f"plant.parameters.{key}", str(exc).split(": ", 1)[1]) from None


def read_toml(path: str | Path) -> dict[str, Any]:
    """Read a TOML file; unreadable or invalid files are an ``InputError`` on ``config``.

    Parameters
    ----------
    path : str or Path
        The TOML file to read (UTF-8).

    Returns
    -------
    dict
        The parsed TOML document (not validated: see :func:`parse_config`).

    Raises
    ------
    InputError
        On field ``config``: file missing, unreadable or not valid TOML.

    Examples
    --------
    >>> import pathlib, tempfile
    >>> with tempfile.TemporaryDirectory() as d:
    ...     p = pathlib.Path(d) / "c.toml"
    ...     _ = p.write_text('name = "demo"\\n[solver]\\nrelax = 1.05\\n')
    ...     read_toml(p)
    {'name': 'demo', 'solver': {'relax': 1.05}}
    """
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise InputError("config", f"file not found: {path}") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError("config", f"cannot read {path}: {exc}") from None
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise InputError("config", f"{path} is not valid TOML: {exc}") from None


def apply_overrides(data: dict[str, Any], sets: list[str]) -> dict[str, Any]:
    """A copy of ``data`` with ``TABLE.KEY=VALUE`` overrides (``VALUE`` in TOML syntax;
    a bare word is a string). The command lines' ``--set`` (``design``,
    ``schedule``, ``autodesign``); the caller validates the result exactly like a
    file (:func:`parse_config`, ``parse_schedule``, ``parse_autodesign``).

    Parameters
    ----------
    data : dict
        A parsed config.
    sets : list of str
        Overrides, e.g. ``["position.requirements.rise_time_max=0.3"]``.

    Returns
    -------
    dict

    Raises
    ------
    InputError
        ``--set`` when an override has no ``=`` or no key.

    Examples
    --------
    >>> d = apply_overrides(tomllib.loads(default_config_text()), ["solver.relax=1.05"])
    >>> parse_config(d).relax
    1.05
    >>> apply_overrides({}, ["solver"])
    Traceback (most recent call last):
    ...
    flexjoint.errors.InputError: --set: must be TABLE.KEY=VALUE, got 'solver'
    """
    out = copy.deepcopy(data)
    for item in sets:
        key, sep, text = item.partition("=")
        parts = [k.strip() for k in key.split(".")]
        if not sep or not all(parts):
            raise InputError("--set", f"must be TABLE.KEY=VALUE, got {item!r}")
        try:
            value = tomllib.loads(f"v = {text.strip()}")["v"]
        except tomllib.TOMLDecodeError:
            value = text.strip()
        node = out
        for k in parts[:-1]:
            nxt = node.setdefault(k, {})
            if not isinstance(nxt, dict):
                raise InputError(f"--set {key}", f"{k} is not a table")
            node = nxt
        node[parts[-1]] = value
    return out


def load_config(path: str | Path | None, sets: list[str] | None = None) -> DesignConfig:
    """Read and validate a TOML design config.

    Parameters
    ----------
    path : str or Path or None
        The TOML design config; a relative ``plant.parameter_set`` path in it is
        resolved against the file's directory (``None``: the built-in default).
    sets : list of str, optional
        ``TABLE.KEY=VALUE`` overrides (:func:`apply_overrides`), validated like the file.

    Returns
    -------
    DesignConfig
        The validated configuration (see :func:`parse_config`).

    Examples
    --------
    >>> load_config("missing.toml")
    Traceback (most recent call last):
    ...
    flexjoint.errors.InputError: config: file not found: missing.toml
    >>> load_config(None, ["position.post.kc=1.5"]).position.post.kc
    1.5
    """
    if path is None:
        return parse_config(apply_overrides(tomllib.loads(default_config_text()), sets or []))
    p = Path(path)
    return parse_config(apply_overrides(read_toml(p), sets or []), base_dir=p.parent)


def default_config_text() -> str:
    """The built-in default config as TOML text (a template for users)."""
    return (resources.files("flexjoint.configs") / f"{DEFAULT_CONFIG}.toml").read_text("utf-8")


def default_config() -> DesignConfig:
    """The built-in default: the study's chapter-4 COMAU axis-1 nested design.

    Examples
    --------
    >>> default_config().blocks.Kt
    1.0536
    """
    try:
        return parse_config(tomllib.loads(default_config_text()))
    except FlexjointError as exc:  # pragma: no cover - shipped data is tested
        raise FlexjointError(f"built-in config is invalid: {exc}") from exc
