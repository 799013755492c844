"""The ``[uncertainty]`` table of an analyze config: schema, defaults, validation.

An analyze config is a design config (:func:`flexjoint.design.config.parse_config`)
plus an ``[uncertainty]`` table::

    [uncertainty]
    method = "lhs"        # "lhs" (default), "random", "corners" or "grid"
    samples = 1000        # lhs / random: number of samples
    seed = 0              # lhs / random
    points = 11           # grid: points per parameter (one Table 5.1 row each)
    chunk = 2000          # samples per batch chunk (bounds memory)
    threads = 1
    worst_case = true     # also search the worst overshoot over the box

    [uncertainty.parameters.Kr]      # one table per uncertain parameter:
    rel = 0.10                       #   relative range (± 10 %), or
    # low = 172.0, high = 211.0      #   an absolute range
    # distribution = "normal"        #   "uniform" (default) or truncated "normal"
    # sigma = 5.0                    #   normal only (default: range / 4)

    [uncertainty.controllers]        # optional: fixed controllers instead of a design
    velocity = "4.13"                # a printed equation of the study, or a factored
    position = "4.23"                # transfer function such as "2 (s+1) / (s (s+10))"
    # json = "out/controller.json"   # or the controller.json of `flexjoint design`

:func:`parse_uncertainty` validates the table into :class:`UncertaintySettings`
(the parameter tables are validated later, by
:meth:`flexjoint.robustness.UncertainBox.from_spec`);
:func:`load_analyze_config` reads a whole file; :meth:`UncertaintySettings.override`
applies command-line values.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

from ..errors import InputError

__all__ = [
    "LIMITS",
    "METHODS",
    "TABLE51_BOX",
    "UNCERTAINTY_KEYS",
    "UncertaintySettings",
    "load_analyze_config",
    "parse_uncertainty",
]

#: Sampling methods of the ``[uncertainty]`` table.
METHODS = ("lhs", "random", "corners", "grid")
_SETTINGS = {"method", "samples", "seed", "points", "chunk", "threads", "worst_case"}
#: Keys allowed in the ``[uncertainty]`` table.
UNCERTAINTY_KEYS = frozenset(_SETTINGS | {"parameters", "controllers"})
_DEFAULTS = {"samples": 1000, "points": 11, "chunk": 2000, "threads": 1}
#: Upper bounds of the counts: every sample is drawn before the first chunk is
#: evaluated (1e9 samples took minutes to print anything, 3e8 ran out of memory),
#: and about 1e6 samples already take tens of minutes and a ~100 MB samples.csv.
LIMITS = {
    "samples": 1_000_000,
    "points": 10_000,
    "chunk": 100_000,
    "threads": 256,
    "seed": 2**63 - 1,
}
#: The study's Table 5.1 box (chapter 5), used by ``flexjoint analyze`` when the
#: config has no ``[uncertainty]`` table: Jm, Jl, Kt +-5 %, d +-30 %, fm +-10 %,
#: 0.05 <= f <= 0.1, Kr +-10 % (its wider Kt +-30 % row is left out).
TABLE51_BOX: dict[str, dict[str, float]] = {
    "Jm": {"rel": 0.05},
    "Jl": {"rel": 0.05},
    "Kt": {"rel": 0.05},
    "d": {"rel": 0.30},
    "fm": {"rel": 0.10},
    "f": {"low": 0.05, "high": 0.1},
    "Kr": {"rel": 0.10},
}
TABLE51_NOTE = (
    "no [uncertainty] table in the config: the study's Table 5.1 box (Jm, Jl, Kt +-5 %, "
    "d +-30 %, fm +-10 %, 0.05 <= f <= 0.1, Kr +-10 %; see `flexjoint analyze --help` "
    "to set your own)"
)


def _int(where: str, v: Any, lo: int = 1) -> int:
    hi = LIMITS.get(where.rsplit(".", 1)[-1].lstrip("-"))
    if isinstance(v, bool) or not isinstance(v, int) or v < lo:
        raise InputError(where, f"must be an integer >= {lo}, got {v!r}")
    if hi is not None and v > hi:
        raise InputError(where, f"must be an integer in [{lo}, {hi:,}], got {v:,}")
    return v


def _method(where: str, v: Any) -> str:
    if v not in METHODS:
        raise InputError(where, f"must be one of {list(METHODS)}, got {v!r}")
    return v


def _check_keys(table: Any) -> None:
    if table is None:
        raise InputError("uncertainty", "missing table (see `flexjoint analyze --help`)")
    if not isinstance(table, dict):
        raise InputError("uncertainty", "must be a table")
    unknown = sorted(set(table) - UNCERTAINTY_KEYS)
    if unknown:
        raise InputError(
            f"uncertainty.{unknown[0]}", f"unknown key; allowed: {sorted(UNCERTAINTY_KEYS)}"
        )
    if "parameters" not in table:
        raise InputError("uncertainty.parameters", "missing: declare at least one parameter")


@dataclass(frozen=True)
class UncertaintySettings:
    """The validated ``[uncertainty]`` table.

    ``parameters`` is the raw per-parameter table (for
    :meth:`~flexjoint.robustness.UncertainBox.from_spec`), ``controllers`` the
    raw ``[uncertainty.controllers]`` table or ``None`` (design from the
    config); ``base_dir`` resolves a relative ``controllers.json`` path;
    ``note`` says where the box came from when the config had none.

    Examples
    --------
    >>> s = parse_uncertainty({"parameters": {"Kr": {"rel": 0.1}}})
    >>> s.method, s.samples, s.seed, s.worst_case
    ('lhs', 1000, 0, True)
    """

    parameters: Mapping[str, Any]
    method: str = "lhs"
    samples: int = 1000
    seed: int = 0
    points: int = 11
    chunk: int = 2000
    threads: int = 1
    worst_case: bool = True
    controllers: Mapping[str, Any] | None = None
    base_dir: Path = field(default=Path("."))
    note: str = ""

    def override(
        self,
        *,
        samples: int | None = None,
        seed: int | None = None,
        threads: int | None = None,
        chunk: int | None = None,
        method: str | None = None,
        field_prefix: str = "",
    ) -> UncertaintySettings:
        """A copy with the given values replaced (``None``: keep), validated; an
        error names ``<field_prefix><name>`` (e.g. ``--samples``).

        Examples
        --------
        >>> s = parse_uncertainty({"parameters": {"Kr": {"rel": 0.1}}})
        >>> s.override(samples=50, method="random").samples
        50
        >>> s.override(samples=0, field_prefix="--")
        Traceback (most recent call last):
        ...
        flexjoint.errors.InputError: --samples: must be an integer >= 1, got 0
        """
        changes: dict[str, Any] = {}
        for key, v in (
            ("samples", samples),
            ("seed", seed),
            ("threads", threads),
            ("chunk", chunk),
        ):
            if v is not None:
                changes[key] = _int(f"{field_prefix}{key}", v, 0 if key == "seed" else 1)
        if method is not None:
            changes["method"] = _method(f"{field_prefix}method", method)
        return replace(self, **changes)


def parse_uncertainty(table: Any, base_dir: str | Path = ".") -> UncertaintySettings:
    """Validate an ``[uncertainty]`` table (defaults filled in).

    Parameters
    ----------
    table : dict
        The table as read from TOML.
    base_dir : str or pathlib.Path, optional
        Directory of the config file (resolves ``controllers.json``).

    Returns
    -------
    UncertaintySettings

    Raises
    ------
    InputError
        A missing table or ``parameters``, an unknown key, a method outside
        :data:`METHODS`, a count below 1 (``seed`` below 0), a non-boolean
        ``worst_case``; the field is named (``uncertainty.samples``).

    Examples
    --------
    >>> parse_uncertainty({"parameters": {}, "method": "sobol"})
    Traceback (most recent call last):
    ...
    flexjoint.errors.InputError: uncertainty.method: must be one of ['lhs', 'random', 'corners', \
'grid'], got 'sobol'
    """
    _check_keys(table)
    method = _method("uncertainty.method", table.get("method", "lhs"))
    counts = {k: _int(f"uncertainty.{k}", table.get(k, d)) for k, d in _DEFAULTS.items()}
    seed = _int("uncertainty.seed", table.get("seed", 0), 0)
    worst = table.get("worst_case", True)
    if not isinstance(worst, bool):
        raise InputError("uncertainty.worst_case", "must be true or false")
    return UncertaintySettings(
        parameters=table["parameters"],
        method=method,
        seed=seed,
        worst_case=worst,
        controllers=table.get("controllers"),
        base_dir=Path(base_dir),
        **counts,
    )


def load_analyze_config(path: str | Path) -> tuple[Any, UncertaintySettings]:
    """Read an analyze ``CONFIG.toml``: the design config and the ``[uncertainty]`` settings.

    Parameters
    ----------
    path : str or pathlib.Path
        The TOML file.

    Returns
    -------
    (flexjoint.design.config.DesignConfig, UncertaintySettings)
        Without an ``[uncertainty]`` table (the ``flexjoint config`` template has
        its box commented out), the settings hold :data:`TABLE51_BOX` with the
        defaults and their ``note`` says so (``flexjoint analyze`` prints it).

    Examples
    --------
    >>> load_analyze_config("missing.toml")
    Traceback (most recent call last):
    ...
    flexjoint.errors.InputError: config: file not found: missing.toml
    """
    from ..design.config import parse_config, read_toml

    p = Path(path)
    data = read_toml(p)
    unc = data.pop("uncertainty", None)
    note = ""
    if unc is None:  # e.g. the `flexjoint config` template, whose box is commented out
        unc, note = {"parameters": {k: dict(v) for k, v in TABLE51_BOX.items()}}, TABLE51_NOTE
    _check_keys(unc)  # before the design config: the table's own errors first
    cfg = parse_config(data, base_dir=p.parent)
    return cfg, replace(parse_uncertainty(unc, p.parent), note=note)
