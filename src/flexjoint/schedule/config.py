"""The ``[schedule]`` table of a design config: the inertia grid and how it is checked.

Example (all keys optional; defaults shown)::

    [schedule]
    grid = [122.082355609927, 463.214956910686, 1647.77302847327]  # design inertias
    # range = [122.082355609927, 1647.77302847327]   # operating range (default: grid ends)
    family = "standard"            # the standard form (6.6)
    interpolation = "linear-inv"   # K(Jl): linear in 1/Jl, or linear-log, pchip-log, pchip-inv
    kc_points = 3                  # inertias judged by the position Kc search
    check_points = 500             # inertias of the frozen check
    position_remove_pairs_below = 1.0   # rad/s; overrides [position.post]
    box = true                     # also check the Table 5.1 box (without its Jl and wide Kt rows)
    box_jl_points = 9              # inertias per box corner
    moving_rate = 0.0              # |dJl/dt| [kg m^2/s] of the moving-inertia run (0: certified)
"""

from __future__ import annotations

import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..design.config import MAX_MAGNITUDE, MAX_ROOT, OVERRIDE_FACTOR
from ..design.schema import DesignConfig
from ..errors import InputError, check_positive, check_range
from .design import ScheduleSettings

__all__ = ["SCHEDULE_KEYS", "ScheduleConfig", "load_schedule_config", "parse_schedule"]

#: Keys of the ``[schedule]`` table.
SCHEDULE_KEYS = (
    "grid",
    "range",
    "family",
    "interpolation",
    "kc_points",
    "check_points",
    "position_remove_pairs_below",
    "box",
    "box_jl_points",
    "moving_rate",
)


@dataclass(frozen=True)
class ScheduleConfig:
    """A design config with its ``[schedule]`` table, validated.

    Parameters
    ----------
    design : DesignConfig
        The nominal design config.
    settings : ScheduleSettings
        Grid, range, family, interpolation, Kc-search and check inertias.
    box : bool
        Whether the frozen check also covers the uncertainty box.
    box_jl_points : int
        Inertias per box corner.
    moving_rate : float
        ``|dJl/dt|`` [kg m^2/s] of the moving-inertia time run; 0 means the
        certified rate.

    Examples
    --------
    >>> parse_schedule({}).settings.check_points
    500
    """

    design: DesignConfig | None
    settings: ScheduleSettings
    box: bool = True
    box_jl_points: int = 9
    moving_rate: float = 0.0


#: Most inertias in the design grid (each is one nested design).
MAX_GRID = 64


def _inertia(where: str, v: Any, jl: float | None) -> float:
    """A link inertia [kg m^2]: > 0, and within a factor OVERRIDE_FACTOR of the design's."""
    x = check_positive(where, v)
    if jl is not None and not jl / OVERRIDE_FACTOR <= x <= jl * OVERRIDE_FACTOR:
        raise InputError(
            where,
            f"must lie in [{jl / OVERRIDE_FACTOR:.4g}, {jl * OVERRIDE_FACTOR:.4g}] kg m^2 (within "
            f"a factor {OVERRIDE_FACTOR:g} of the design's Jl = {jl:g}), got {x:g}",
        )
    return x


def _int(name: str, v: Any) -> int:
    if isinstance(v, bool) or not isinstance(v, int):
        raise InputError(f"schedule.{name}", f"must be an integer, got {v!r}")
    return v


def parse_schedule(table: Any, design: DesignConfig | None = None) -> ScheduleConfig:
    """Validate a ``[schedule]`` table (a mapping, possibly empty).

    Parameters
    ----------
    table : mapping
        The table's keys (:data:`SCHEDULE_KEYS`).
    design : DesignConfig, optional
        The design config it belongs to.

    Returns
    -------
    ScheduleConfig

    Raises
    ------
    InputError
        Unknown key or bad value, naming ``schedule.<key>``.

    Examples
    --------
    >>> parse_schedule({"grid": [200.0, 100.0]}).settings.grid
    (100.0, 200.0)
    >>> parse_schedule({"grid": []})
    Traceback (most recent call last):
    ...
    flexjoint.errors.InputError: schedule.grid: needs at least one inertia
    """
    if not isinstance(table, dict):
        raise InputError("schedule", "must be a table")
    unknown = sorted(set(table) - set(SCHEDULE_KEYS))
    if unknown:
        raise InputError(f"schedule.{unknown[0]}", f"unknown key; allowed: {list(SCHEDULE_KEYS)}")
    kw: dict[str, Any] = {}
    jl = float(design.params.Jl) if design is not None and design.params is not None else None
    if "grid" in table:
        if not isinstance(table["grid"], list):
            raise InputError("schedule.grid", "must be a list of inertias [kg m^2]")
        if len(table["grid"]) > MAX_GRID:
            raise InputError(
                "schedule.grid",
                f"at most {MAX_GRID} inertias (one nested design each), got {len(table['grid'])}",
            )
        for i, v in enumerate(table["grid"]):
            _inertia(f"schedule.grid[{i}]", v, jl)
        kw["grid"] = tuple(table["grid"])
    if "range" in table:
        r = table["range"]
        if not (isinstance(r, list) and len(r) == 2):
            raise InputError("schedule.range", "must be [Jl_min, Jl_max]")
        kw["jl_range"] = (
            _inertia("schedule.range[0]", r[0], jl),
            _inertia("schedule.range[1]", r[1], jl),
        )
    for key in ("family", "interpolation"):
        if key in table:
            if not isinstance(table[key], str):
                raise InputError(f"schedule.{key}", "must be a string")
            kw[key] = table[key]
    for key in ("kc_points", "check_points"):
        if key in table:
            kw[key] = _int(key, table[key])
    if "position_remove_pairs_below" in table:
        kw["position_remove_pairs_below"] = check_range(
            "schedule.position_remove_pairs_below",
            table["position_remove_pairs_below"],
            0.0,
            MAX_ROOT,
            lo_open=True,
        )
    try:
        settings = ScheduleSettings(**kw)
    except InputError as exc:  # the table's key is `range`, the settings' `jl_range`
        if exc.field == "schedule.jl_range":
            raise InputError("schedule.range", exc.message) from None
        raise
    box = table.get("box", True)
    if not isinstance(box, bool):
        raise InputError("schedule.box", "must be true or false")
    bjp = _int("box_jl_points", table.get("box_jl_points", 9))
    if not 1 <= bjp <= 1000:
        raise InputError("schedule.box_jl_points", "must be an integer in [1, 1000]")
    rate = check_range("schedule.moving_rate", table.get("moving_rate", 0.0), 0.0, MAX_MAGNITUDE)
    return ScheduleConfig(design, settings, box, bjp, rate)


def load_schedule_config(
    path: str | Path | None = None, sets: list[str] | None = None
) -> ScheduleConfig:
    """A design config with its ``[schedule]`` table (``None``: the built-in default).

    Parameters
    ----------
    path : str or pathlib.Path, optional
        A TOML design config; without ``[schedule]`` the defaults apply.
    sets : list of str, optional
        ``TABLE.KEY=VALUE`` overrides (``flexjoint.design.config.apply_overrides``),
        validated like the file, e.g. ``["schedule.box_jl_points=3"]``.

    Returns
    -------
    ScheduleConfig

    Examples
    --------
    >>> c = load_schedule_config()
    >>> c.design.params.Jl, c.settings.range
    (463.214956910686, (122.082355609927, 1647.77302847327))
    >>> load_schedule_config(None, ["schedule.box_jl_points=3"]).box_jl_points
    3
    """
    from ..design.config import apply_overrides, default_config_text, parse_config, read_toml

    if path is None:
        data = apply_overrides(tomllib.loads(default_config_text()), sets or [])
        return parse_schedule(data.get("schedule", {}), parse_config(data))
    p = Path(path)
    data = apply_overrides(read_toml(p), sets or [])
    cfg = parse_config(data, base_dir=p.parent)
    return parse_schedule(data.get("schedule", {}), cfg)
