"""The ``[structure]`` table: a fixed-structure velocity controller tuned on several inertias.

A design config may carry (all keys optional except ``blocks``)::

    [structure]
    loop = "velocity"                  # the loop tuned (only the velocity loop so far)
    blocks = ["pi", "lowpass"]         # the product, in order: pi, pid, lowpass, lowpass2,
                                       # leadlag, notch, standard (the form (6.6))
    inertias = [122.082355609927, 463.214956910686, 1647.77302847327]
                                       # default: the parameter set's Jl_min, Jl_med, Jl_max
    restarts = 10                      # seeded random restarts
    seed = 0
    spread = 3.0                       # optional: restarts around [structure.start]
    [structure.fixed]                  # parameters held, e.g. "lowpass.wc" = 800.0
    [structure.bounds]                 # narrower ranges, e.g. "lowpass.wc" = [1.0, 800.0]
    [structure.start]                  # start of restart 0, e.g. "pi.kp" = 0.3

:func:`design_structured_velocity` tunes that controller on the velocity
loop's own weights (``W1mod`` of (1.27) on ``S``, the loop's ``W2`` on ``T``
and ``W3`` on ``K S``: the same problem as the full-order synthesis of the
design job) at every inertia at once with
:func:`flexjoint.synthesis.structured.hinfstruct`, re-verifies it, compares it
with the full-order optimum at each inertia, and measures the velocity loop
(the physical blocks, :func:`flexjoint.analysis.loops.velocity_loop`) at each.
No post-processing and no ``Kc``: the structured controller is used as tuned.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import control
import numpy as np

from ..analysis.loops import Loop, velocity_loop
from ..analysis.metrics import StepMetrics, step_metrics
from ..errors import FlexjointError, InputError, check_positive
from ..lti import minreal_ss
from ..synthesis.structured import StructuredResult, mixsyn_struct
from ..synthesis.tunable import (
    PI,
    PID,
    Block,
    LeadLag,
    LowPass,
    Notch,
    Structure,
    series,
    standard_form,
)
from .schema import DesignConfig

__all__ = [
    "BLOCK_NAMES",
    "STRUCTURE_KEYS",
    "StructureSpec",
    "StructuredVelocity",
    "design_structured_velocity",
    "parse_structure",
    "velocity_plants",
]

#: Keys of the ``[structure]`` table.
STRUCTURE_KEYS = (
    "loop",
    "blocks",
    "inertias",
    "restarts",
    "seed",
    "spread",
    "fixed",
    "bounds",
    "start",
)
#: Block names accepted in ``structure.blocks``.
BLOCK_NAMES = ("pi", "pid", "lowpass", "lowpass2", "leadlag", "notch", "standard")


@dataclass(frozen=True)
class StructureSpec:
    """A validated ``[structure]`` table.

    Attributes
    ----------
    blocks : tuple of str
        Block names of the product (:data:`BLOCK_NAMES`), in order.
    inertias : tuple of float or None
        Link inertias [kg m^2] tuned at once; ``None``: the parameter set's range.
    restarts, seed : int
        Seeded random restarts of the tuner.
    spread : float or None
        Restarts around ``start`` (see :func:`~flexjoint.synthesis.structured.hinfstruct`).
    fixed, bounds, start : dict
        Qualified parameter names (``"lowpass.wc"``) -> value, ``(lo, hi)``, start value.
    loop : str
        ``"velocity"``.

    Examples
    --------
    >>> parse_structure({"blocks": ["pi", "lowpass"]}).restarts
    10
    """

    blocks: tuple[str, ...]
    inertias: tuple[float, ...] | None = None
    restarts: int = 10
    seed: int = 0
    spread: float | None = None
    fixed: dict[str, float] = field(default_factory=dict)
    bounds: dict[str, tuple[float, float]] = field(default_factory=dict)
    start: dict[str, float] = field(default_factory=dict)
    loop: str = "velocity"

    def structure(self, plant: control.LTI | None = None) -> Structure:
        """The tunable :class:`~flexjoint.synthesis.tunable.Structure` (``plant``: for
        ``"standard"``, the plant whose inverse the form (6.6) contains)."""
        made: list[Block] = []
        for name in self.blocks:
            if name == "standard":
                if plant is None:
                    raise InputError("structure.blocks", "'standard' needs the nominal plant")
                made.append(standard_form(plant))
            else:
                made.append(_BLOCKS[name]())
        blk = made[0] if len(made) == 1 else series(*made)
        try:
            return Structure(blk, fixed=dict(self.fixed), bounds=dict(self.bounds))
        except InputError as exc:
            raise InputError(f"structure.{exc.field}", str(exc).split(": ", 1)[-1]) from None


_BLOCKS: dict[str, Callable[[], Block]] = {
    "pi": PI,
    "pid": PID,
    "lowpass": LowPass,
    "lowpass2": lambda: LowPass(order=2),
    "leadlag": LeadLag,
    "notch": Notch,
}


def _int(name: str, v: Any, lo: int, hi: int) -> int:
    if isinstance(v, bool) or not isinstance(v, int) or not lo <= v <= hi:
        raise InputError(f"structure.{name}", f"must be an integer in [{lo}, {hi}], got {v!r}")
    return v


def _numbers(name: str, t: Any, pair: bool = False) -> dict[str, Any]:
    if not isinstance(t, dict):
        raise InputError(f"structure.{name}", "must be a table of parameter names")
    out: dict[str, Any] = {}
    for k, v in t.items():
        where = f"structure.{name}.{k}"
        vals = v if pair else [v]
        if pair and (not isinstance(v, list) or len(v) != 2):
            raise InputError(where, f"must be [lo, hi], got {v!r}")
        for x in vals:
            if isinstance(x, bool) or not isinstance(x, (int, float)) or not np.isfinite(x):
                raise InputError(where, f"must be a finite number, got {x!r}")
        out[k] = (float(v[0]), float(v[1])) if pair else float(v)
    return out


def parse_structure(table: Any) -> StructureSpec:
    """Validate a ``[structure]`` table (keys :data:`STRUCTURE_KEYS`).

    Parameters
    ----------
    table : mapping
        The table as read from TOML.

    Returns
    -------
    StructureSpec

    Raises
    ------
    InputError
        Unknown key or bad value, naming ``structure.<key>`` and what is allowed.

    Examples
    --------
    >>> parse_structure({"blocks": ["pi", "lowpass"], "fixed": {"lowpass.wc": 800.0}}).fixed
    {'lowpass.wc': 800.0}
    >>> parse_structure({"blocks": ["p"]})
    Traceback (most recent call last):
    ...
    flexjoint.errors.InputError: structure.blocks: unknown block 'p'; allowed: ['pi', 'pid', \
'lowpass', 'lowpass2', 'leadlag', 'notch', 'standard']
    """
    if not isinstance(table, dict):
        raise InputError("structure", "must be a table")
    unknown = sorted(set(table) - set(STRUCTURE_KEYS))
    if unknown:
        raise InputError(f"structure.{unknown[0]}", f"unknown key; allowed: {list(STRUCTURE_KEYS)}")
    loop = table.get("loop", "velocity")
    if loop != "velocity":
        raise InputError("structure.loop", f"must be 'velocity' (the loop tuned), got {loop!r}")
    blocks = table.get("blocks")
    if not isinstance(blocks, list) or not blocks:
        raise InputError("structure.blocks", f"must be a non-empty list of {list(BLOCK_NAMES)}")
    for b in blocks:
        if b not in BLOCK_NAMES:
            raise InputError(
                "structure.blocks", f"unknown block {b!r}; allowed: {list(BLOCK_NAMES)}"
            )
    inertias = None
    if "inertias" in table:
        v = table["inertias"]
        if not isinstance(v, list) or not v:
            raise InputError("structure.inertias", "must be a non-empty list of inertias [kg m^2]")
        inertias = tuple(check_positive(f"structure.inertias[{i}]", x) for i, x in enumerate(v))
    spread = table.get("spread")
    if spread is not None and (
        isinstance(spread, bool) or not isinstance(spread, (int, float)) or not spread > 1.0
    ):
        raise InputError("structure.spread", f"must be a number > 1, got {spread!r}")
    spec = StructureSpec(
        blocks=tuple(blocks),
        inertias=inertias,
        restarts=_int("restarts", table.get("restarts", 10), 1, 1000),
        seed=_int("seed", table.get("seed", 0), 0, 2**63 - 1),
        spread=None if spread is None else float(spread),
        fixed=_numbers("fixed", table.get("fixed", {})),
        bounds=_numbers("bounds", table.get("bounds", {}), pair=True),
        start=_numbers("start", table.get("start", {})),
    )
    st = spec.structure(control.tf([1.0], [1.0, 1.0]) if "standard" in spec.blocks else None)
    for k in spec.start:
        if k not in st.names:
            raise InputError(
                f"structure.start.{k}", f"unknown parameter; allowed: {list(st.names)}"
            )
    return spec


def velocity_plants(
    cfg: DesignConfig, inertias: tuple[float, ...] | None = None
) -> tuple[tuple[float, ...], list[control.StateSpace], list[control.StateSpace]]:
    """The velocity synthesis plants ``Kt Gs Gf Gp`` of a config at several inertias.

    Parameters
    ----------
    cfg : DesignConfig
        A config with physical parameters.
    inertias : tuple of float, optional
        Link inertias [kg m^2]; default the parameter set's ``Jl_min, Jl_med,
        Jl_max`` (or its ``Jl`` alone when the set has no range).

    Returns
    -------
    tuple
        ``(inertias, synthesis plants, physical plants Gp)``.

    Examples
    --------
    >>> from flexjoint.design.config import default_config
    >>> jl, G, Gp = velocity_plants(default_config())
    >>> [round(j) for j in jl], G[0].nstates
    ([122, 463, 1648], 3)
    """
    if cfg.params is None:
        raise InputError("plant", "the structured velocity design needs physical parameters")
    p = cfg.params
    if inertias is None:
        rng = (p.Jl_min, p.Jl_med, p.Jl_max)
        inertias = tuple(float(j) for j in rng if j is not None) or (float(p.Jl),)
    syn, phys = [], []
    for jl in inertias:
        c = dataclasses.replace(cfg, params=dataclasses.replace(p, Jl=float(jl)))
        Gp = c.velocity_plant()
        phys.append(Gp)
        syn.append(minreal_ss(control.ss(Gp) * cfg.blocks.loop_gain))
    return tuple(float(j) for j in inertias), syn, phys


@dataclass(frozen=True, eq=False)
class StructuredVelocity:
    """A fixed-structure velocity controller tuned on several inertias, and its loops.

    Attributes
    ----------
    spec : StructureSpec
        The table it came from.
    inertias : tuple of float
        Link inertias [kg m^2].
    result : StructuredResult
        The tuner's verified result (γ per inertia, full-order ``γ_opt``, ratio).
    loops : tuple of Loop
        The velocity loop with the physical blocks at each inertia.
    metrics : tuple of StepMetrics or None
        Step metrics of each loop (``None`` where unstable).
    """

    spec: StructureSpec
    inertias: tuple[float, ...]
    result: StructuredResult
    loops: tuple[Loop, ...]
    metrics: tuple[StepMetrics | None, ...]

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready record (parameters, γ per inertia, ratio, metrics, controller)."""
        from ..lti import to_zpk

        r = self.result
        return {
            "structure": list(self.spec.blocks),
            "controller": r.structure.describe(r.x),
            "parameters": r.values,
            "zpk": to_zpk(r.controller).to_dict(),
            "inertias": list(self.inertias),
            "gamma": r.gamma,
            "gamma_per_inertia": list(r.gammas),
            "gamma_opt_full_order": list(r.gamma_opt),
            "ratio": r.ratio,
            "restarts": len(r.restarts),
            "seed": self.spec.seed,
            "tuning_seconds": r.solve_time,
            "stable": [loop.stable for loop in self.loops],
            "metrics": [
                None
                if m is None
                else {
                    "overshoot": m.overshoot,
                    "rise_time": m.rise_time,
                    "settling_time": m.settling_time,
                }
                for m in self.metrics
            ],
            "notes": list(r.notes),
        }


def design_structured_velocity(
    cfg: DesignConfig, spec: StructureSpec, progress: Callable[[str], None] | None = None
) -> StructuredVelocity:
    """Tune ``spec``'s structure on the velocity loop at every inertia at once.

    Parameters
    ----------
    cfg : DesignConfig
        The design config (plant parameters, blocks, velocity weights).
    spec : StructureSpec
        The ``[structure]`` table (:func:`parse_structure`).
    progress : callable, optional
        Called with a short message before each stage.

    Returns
    -------
    StructuredVelocity

    Examples
    --------
    >>> from flexjoint.design.config import default_config
    >>> spec = parse_structure({"blocks": ["pi", "lowpass"], "inertias": [463.214956910686],
    ...                         "restarts": 1, "fixed": {"lowpass.wc": 800.0}})
    >>> sv = design_structured_velocity(default_config(), spec)
    >>> sv.loops[0].stable, bool(sv.result.ratio < 1.25)
    (True, True)
    """
    say = progress or (lambda _msg: None)
    jl, syn, phys = velocity_plants(cfg, spec.inertias)
    nominal = minreal_ss(control.ss(cfg.velocity_plant()) * cfg.blocks.loop_gain)
    st = spec.structure(nominal)
    v = cfg.velocity
    say(
        f"structured velocity loop: {' x '.join(spec.blocks)} on {len(jl)} inertia(s), "
        f"{spec.restarts} restarts (seed {spec.seed})"
    )
    try:
        res = mixsyn_struct(
            syn,
            st,
            v.w1mod(),
            v.W3,
            v.W2,
            restarts=spec.restarts,
            seed=spec.seed,
            x0=dict(spec.start) or None,
            spread=spec.spread,
        )
    except InputError as exc:
        raise InputError(f"structure.{exc.field}", str(exc).split(": ", 1)[-1]) from None
    except FlexjointError as exc:
        raise FlexjointError(f"structured velocity loop: {exc}") from exc
    loops = tuple(velocity_loop(Gp, res.controller, cfg.blocks) for Gp in phys)
    metrics = []
    for loop in loops:
        try:
            metrics.append(step_metrics(minreal_ss(loop.T)) if loop.stable else None)
        except FlexjointError:
            metrics.append(None)
    return StructuredVelocity(
        spec=spec, inertias=jl, result=res, loops=loops, metrics=tuple(metrics)
    )
