"""Fixed-structure H-infinity synthesis over several plants at once (``hinfstruct``).

Tunes the parameters ``x`` of a given controller structure
(:mod:`flexjoint.synthesis.tunable`: PI/PID, lead/lag, notch, low-pass, the
standard form (6.6), fixed-order state space, products, nested loops) to

    minimise  max_i ‖Fl(P_i, K(x))‖∞   subject to every closed loop stable,

the worst case over the plants ``P_i`` (an inertia grid, uncertainty corners;
``docs/method.md#structured``).  The objective is a max of max-functions:
nonsmooth wherever two plants or two frequencies are active, which is where the
optimum of a multi-plant problem usually lies.  The method is a minimax SQP on
the epigraph with an active-frequency set (a cutting-plane outer loop):

1. for each plant, the highest local maxima of ``σ̄(T_i(jω))`` at the current
   ``x`` (:meth:`.StructuredProblem.peaks`) enter the frequency set ``Ω``;
2. SciPy's SLSQP solves ``min t`` subject to ``t ≥ σ̄(T_i(jω_k, x))`` for every
   ``(i, ω_k) ∈ Ω`` and ``α_i(x) + margin ≤ 0`` (spectral abscissa: stability),
   with exact gradients (singular vectors at ``ω_k``, eigenvectors for ``α``;
   :mod:`.structured_problem`);
3. the true peaks at the new ``x`` are measured; if one exceeds ``t`` it joins
   ``Ω`` and step 2 repeats, otherwise ``x`` is a local minimax point.

Seeded random restarts (``numpy.random.SeedSequence(seed).spawn``: restart
``k`` depends only on ``seed`` and ``k``) start from each parameter's ``init``
range; an unstable start is replaced by further draws, then by minimising the
spectral abscissa.  The best restart is **re-verified** like every synthesis
(:func:`flexjoint.synthesis.verify.verify`: the closed loop formed again in
state space, stability from its eigenvalues, the norm re-measured by
:func:`flexjoint.lti.hinf_norm` on its own grid and the Hamiltonian) and
compared with the full-order optimum ``γ_opt,i`` of every plant (LMI; a lower
bound for any controller), giving the ratio ``γ / max_i γ_opt,i``.

Time-domain requirements are not constraints of this optimiser: check them on
the tuned loop (e.g. :func:`flexjoint.analysis.metrics.step_metrics`).
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import control
import numpy as np
import scipy.optimize as opt

from ..errors import FlexjointError, InputError, VerificationError, check_range
from .plant import GeneralizedPlant, mixsyn_plant
from .structured_problem import Peak, StructuredProblem, as_structure
from .tunable import Block, Structure
from .verify import Verification, verify

__all__ = [
    "PEAK_ADD_RTOL",
    "STABILITY_MARGIN",
    "RestartRecord",
    "StructuredResult",
    "hinfstruct",
    "mixsyn_struct",
]

#: Closed-loop poles must satisfy ``Re λ ≤ −STABILITY_MARGIN (1 + |λ|)`` during tuning.
STABILITY_MARGIN = 1e-7
#: A true peak above ``(1 + PEAK_ADD_RTOL) t`` joins the frequency set (outer loop).
PEAK_ADD_RTOL = 1e-6
#: A restart has converged when the true worst peak is within this of the epigraph ``t``.
CONVERGED_RTOL = 1e-6
#: Outer (frequency-set) iterations per restart.
MAX_OUTER = 25
#: Outer iterations without decrease after which a restart stops.
MAX_STALL = 4
#: SLSQP iterations per outer iteration.
SLSQP_MAXITER = 200
#: SLSQP's stopping tolerance on the epigraph variable ``t``.
SLSQP_FTOL = 1e-10
#: Smallest step of the backtracking towards the last stable point when SLSQP ends unstable.
BACKTRACK_MIN = 1e-3
#: Random draws tried for a stable start before minimising the spectral abscissa.
STABLE_DRAWS = 40
#: The re-measured norm may exceed the optimiser's by this much (its grid vs the verifier's).
VERIFY_RTOL = 1e-4
#: Frequencies kept per plant in the active set (the highest at the current point).
MAX_SET = 16
#: Frequencies closer than this (relative) to one already in the set replace it.
MERGE_RTOL = 1e-3


@dataclass(frozen=True)
class RestartRecord:
    """One restart of :func:`hinfstruct`.

    Attributes
    ----------
    index : int
        Restart number (0 starts from ``x0`` or the structure's default start).
    start : dict
        Parameter values it started from (after stabilisation).
    gamma : float
        Worst-case norm it reached (optimiser's peak search; ``inf`` if it failed).
    outer : int
        Outer (frequency-set) iterations.
    draws : int
        Random draws needed for a stable start (0 for restart 0 when stable).
    seconds : float
        Wall time.
    message : str
        How it ended.

    Examples
    --------
    >>> RestartRecord(0, {}, 1.0, 3, 0, 0.1, "converged").gamma
    1.0
    """

    index: int
    start: dict[str, float]
    gamma: float
    outer: int
    draws: int
    seconds: float
    message: str


@dataclass(frozen=True, eq=False)
class StructuredResult:
    """A verified fixed-structure H-infinity controller.

    Attributes
    ----------
    structure : Structure
        The tuned structure.
    x : numpy.ndarray
        Optimisation variables at the optimum (log of log parameters).
    values : dict
        Qualified parameter name -> value.
    controller : control.StateSpace
        ``u = K y`` at the optimum.
    gamma : float
        Worst-case ``‖Fl(P_i, K)‖∞`` over the plants, re-measured (:func:`.verify.verify`).
    gammas : tuple of float
        Re-measured norm per plant.
    gamma_optimizer : float
        The optimiser's own worst-case value (its peak search).
    gamma_opt : tuple of float
        Full-order optimum per plant (LMI; ``nan`` when not computed).
    ratio : float
        ``gamma / max(gamma_opt)`` (``nan`` without the comparison).
    plants : tuple of GeneralizedPlant
        The plants.
    verifications : tuple of Verification
        Per plant: internal stability and the re-measured norm.
    restarts : tuple of RestartRecord
        Every restart, in order.
    solve_time : float
        Wall time of the tuning (restarts), s.
    solve_cpu_time : float
        CPU time of the tuning (this process), s: on a loaded machine the wall time
        can be several times larger.
    compare_time : float
        Wall time of the full-order comparison, s.
    notes : tuple of str
        What was done.
    """

    structure: Structure
    x: np.ndarray
    values: dict[str, float]
    controller: control.StateSpace
    gamma: float
    gammas: tuple[float, ...]
    gamma_optimizer: float
    gamma_opt: tuple[float, ...]
    ratio: float
    plants: tuple[GeneralizedPlant, ...]
    verifications: tuple[Verification, ...]
    restarts: tuple[RestartRecord, ...]
    solve_time: float
    compare_time: float
    notes: tuple[str, ...] = field(default_factory=tuple)
    solve_cpu_time: float = float("nan")

    @property
    def worst_plant(self) -> int:
        """Index of the plant with the largest re-measured norm."""
        return int(np.argmax(self.gammas))

    def summary(self) -> str:
        """A few readable lines: the controller, γ per plant, the ratio, the restarts."""
        ok = sum(np.isfinite(r.gamma) for r in self.restarts)
        lines = [
            f"fixed-structure H-infinity ({len(self.plants)} plant(s)): "
            f"{self.structure.describe(self.x)}",
            f"  gamma (worst, re-measured) = {self.gamma:.6g} "
            f"(optimiser {self.gamma_optimizer:.6g}), per plant "
            + ", ".join(f"{g:.5g}" for g in self.gammas),
            f"  full-order gamma_opt per plant {', '.join(f'{g:.5g}' for g in self.gamma_opt)}; "
            f"ratio gamma / max gamma_opt = {self.ratio:.4f}",
            f"  {len(self.restarts)} restarts ({ok} finished), best "
            f"{min(r.gamma for r in self.restarts):.6g}; tuning {self.solve_time:.3g} s "
            f"(CPU {self.solve_cpu_time:.3g} s)",
        ]
        lines += [f"  note: {n}" for n in self.notes]
        return "\n".join(lines)


class _Minimax:
    """The SLSQP epigraph solve with an active-frequency set, for one restart."""

    def __init__(self, pr: StructuredProblem, margin: float):
        self.pr, self.margin = pr, margin
        self.bounds = pr.structure.x_bounds()

    def _true(self, x: np.ndarray) -> tuple[float, list[Peak]]:
        if np.any(self.pr.abscissa(x, self.margin) > 0):
            return float("inf"), []
        pk = [p for i in range(len(self.pr.plants)) for p in self.pr.peaks(x, i)]
        return max(p.value for p in pk), pk

    def _add(self, omega: list[tuple[int, float]], peaks: list[Peak], floor: float) -> int:
        added = 0
        for p in peaks:
            if p.value < floor:
                continue
            same = [
                j
                for j, (i, w) in enumerate(omega)
                if i == p.plant
                and (
                    w == p.frequency or (np.isfinite(w) and abs(w - p.frequency) <= MERGE_RTOL * w)
                )
            ]
            if same:
                omega[same[0]] = (p.plant, p.frequency)
            else:
                omega.append((p.plant, p.frequency))
                added += 1
        return added

    def _prune(
        self, omega: list[tuple[int, float]], x: np.ndarray, protect: set[tuple[int, float]]
    ) -> None:
        """Keep per plant the :data:`MAX_SET` frequencies with the highest ``σ̄`` at ``x``,
        and every frequency in ``protect`` (the peaks just learned at the trial point)."""
        keep: list[tuple[int, float]] = []
        for i, ws in enumerate(_by_plant(omega, len(self.pr.plants))):
            new = np.array([w for w in ws if (i, float(w)) in protect])
            old = np.array([w for w in ws if (i, float(w)) not in protect])
            room = max(MAX_SET - new.size, 0)
            if old.size > room:
                old = old[np.argsort(-self.pr.sigma(x, i, old))[:room]]
            keep += [(i, float(w)) for w in (*new, *old)]
        omega[:] = keep

    def solve(self, x: np.ndarray) -> tuple[np.ndarray, float, int, str]:
        pr, m = self.pr, self.margin
        g, peaks = self._true(x)
        omega: list[tuple[int, float]] = []
        self._add(omega, peaks, 0.5 * g)
        best_x, best_g = x.copy(), g
        nplants = len(pr.plants)
        msg = "outer iteration limit"
        outer = stall = 0
        while outer < MAX_OUTER:
            outer += 1
            nom = len(omega)

            groups = _by_plant(omega, nplants)

            def cons(z: np.ndarray, groups=groups) -> np.ndarray:
                xx, t = z[:-1], z[-1]
                s = [pr.sigma(xx, i, ws) for i, ws in enumerate(groups) if ws.size]
                return np.concatenate([t - np.concatenate(s), -pr.abscissa(xx, m)])

            def cons_jac(z: np.ndarray, groups=groups, nom=nom) -> np.ndarray:
                xx = z[:-1]
                J = np.zeros((nom + nplants, z.size))
                r = 0
                for i, ws in enumerate(groups):
                    if ws.size:
                        J[r : r + ws.size, :-1] = -pr.sigma_gradient(xx, i, ws)[1]
                        r += ws.size
                J[:nom, -1] = 1.0
                J[nom:, :-1] = -pr.abscissa_gradient(xx, m)
                return J

            z0 = np.append(best_x, best_g)
            with np.errstate(all="ignore"):
                res = opt.minimize(
                    lambda z: z[-1],
                    z0,
                    jac=lambda z: np.eye(z.size)[-1],
                    method="SLSQP",
                    bounds=[*self.bounds, (0.0, None)],
                    constraints=[{"type": "ineq", "fun": cons, "jac": cons_jac}],
                    options={"maxiter": SLSQP_MAXITER, "ftol": SLSQP_FTOL},
                )
            t = max(float(res.x[-1]), 0.0)
            xn = np.clip(res.x[:-1], [b[0] for b in self.bounds], [b[1] for b in self.bounds])
            gn, peaks = self._true(xn)
            step = 1.0
            while not np.isfinite(gn) and step > BACKTRACK_MIN:  # back towards the stable best
                step *= 0.5
                xn = best_x + step * (xn - best_x)
                gn, peaks = self._true(xn)
            if not np.isfinite(gn):
                msg = f"SLSQP left the stable set ({res.message}); kept the last stable point"
                break
            # cutting planes: the true peaks above the model's t join the set, the set's
            # frequencies follow their local peaks, the lowest are pruned
            before = set(omega)
            added = self._add(omega, peaks, t * (1 + PEAK_ADD_RTOL))
            learned = set(omega) - before
            moved = [
                Peak(0.0, float(w), i) for i, ws in enumerate(groups) for w in pr.track(xn, i, ws)
            ]
            self._add(omega, moved, -1.0)
            improved = gn < best_g * (1 - 1e-9)
            stall = 0 if improved else stall + 1
            if improved:
                best_x, best_g = xn, gn
            self._prune(omega, best_x, learned)
            if gn <= t * (1 + CONVERGED_RTOL) + 1e-14 or (not improved and not added):
                msg = f"converged (SLSQP: {res.message})"
                break
            if stall >= MAX_STALL:
                msg = f"stalled: {MAX_STALL} outer iterations without decrease; kept the best point"
                break
        return best_x, best_g, outer, msg


def _by_plant(omega: list[tuple[int, float]], nplants: int) -> list[np.ndarray]:
    """The frequency set grouped by plant (constraint order: plant by plant)."""
    return [np.array([w for j, w in omega if j == i], float) for i in range(nplants)]


def _stabilise(pr: StructuredProblem, x: np.ndarray, margin: float) -> np.ndarray | None:
    """Minimise the worst spectral abscissa from ``x`` until every loop is stable."""
    b = pr.structure.x_bounds()

    def cons(z: np.ndarray) -> np.ndarray:
        return z[-1] - pr.abscissa(z[:-1], margin)

    def jac(z: np.ndarray) -> np.ndarray:
        J = np.zeros((len(pr.plants), z.size))
        J[:, :-1] = -pr.abscissa_gradient(z[:-1], margin)
        J[:, -1] = 1.0
        return J

    z0 = np.append(x, np.max(pr.abscissa(x, margin)) + 1.0)
    with np.errstate(all="ignore"):
        res = opt.minimize(
            lambda z: z[-1],
            z0,
            jac=lambda z: np.eye(z.size)[-1],
            method="SLSQP",
            bounds=[*b, (None, None)],
            constraints=[{"type": "ineq", "fun": cons, "jac": jac}],
            options={"maxiter": 100},
        )
    xs = np.clip(res.x[:-1], [v[0] for v in b], [v[1] for v in b])
    return xs if np.all(pr.abscissa(xs, margin) < 0) else None


def _draw(
    pr: StructuredProblem, rng: np.random.Generator, x0: np.ndarray, spread: float | None
) -> np.ndarray:
    """A random start: from the ``init`` ranges, or log-normal around ``x0`` (``spread``)."""
    if spread is None:
        return pr.structure.sample(rng)
    st = pr.structure
    x = x0.copy()
    for j, i in enumerate(st.free):
        if st.params[i].log:
            x[j] += rng.normal(0.0, np.log(spread))
        else:
            x[j] += rng.normal(0.0, (spread - 1.0) * max(abs(x0[j]), 1e-3))
    b = np.array(st.x_bounds())
    return np.clip(x, b[:, 0], b[:, 1])


def _start(
    pr: StructuredProblem,
    k: int,
    rng: np.random.Generator,
    x0: np.ndarray,
    margin: float,
    spread: float | None = None,
) -> tuple[np.ndarray | None, int]:
    """A stable start for restart ``k`` and the number of random draws it took."""
    if k == 0 and np.all(pr.abscissa(x0, margin) < 0):
        return x0, 0
    first = None
    for d in range(1, STABLE_DRAWS + 1):
        x = x0 if (k == 0 and d == 1) else _draw(pr, rng, x0, spread)
        first = x if first is None else first
        if np.all(pr.abscissa(x, margin) < 0):
            return x, d
    assert first is not None
    return _stabilise(pr, first, margin), STABLE_DRAWS


def _x0(structure: Structure, x0: dict[str, float] | None) -> np.ndarray:
    if x0 is None:
        return structure.start()
    if not isinstance(x0, dict):
        raise InputError("x0", f"must be a dict of parameter values, got {type(x0).__name__}")
    th = np.array(
        [
            structure.fixed.get(n, p.start())
            for n, p in zip(structure.names, structure.params, strict=True)
        ]
    )
    for name, v in x0.items():
        if name not in structure.names:
            raise InputError(f"x0.{name}", f"unknown parameter; allowed: {list(structure.names)}")
        lo, hi = structure.value_bounds(structure.names.index(name))
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not lo <= v <= hi:
            raise InputError(f"x0.{name}", f"must be a number in [{lo:g}, {hi:g}], got {v!r}")
        th[structure.names.index(name)] = float(v)
    return structure.to_x(th)


def _full_order(
    plants: Sequence[GeneralizedPlant], solver: str
) -> tuple[tuple[float, ...], list[str]]:
    from . import hinfsyn

    out, notes = [], []
    for i, P in enumerate(plants):
        r, errors = None, []
        for sv in dict.fromkeys((solver, "central")):
            try:
                r = hinfsyn(P, solver=sv)
                break
            except FlexjointError as exc:
                errors.append(f"{sv}: {exc}")
        if r is None:
            out.append(float("nan"))
            notes.append(f"plant {i}: full-order synthesis failed ({'; '.join(errors)})")
            continue
        out.append(float(r.gamma_opt))
        if errors:
            notes.append(f"plant {i}: full-order gamma_opt from {r.solver} ({errors[0]})")
        lower = getattr(r, "gamma_lower", float("nan"))
        if np.isfinite(lower):
            notes.append(f"plant {i}: certified lower bound {lower:.6g}")
    return tuple(out), notes


def hinfstruct(
    plants: GeneralizedPlant | Sequence[GeneralizedPlant],
    structure: Structure | Block,
    *,
    restarts: int = 10,
    seed: int = 0,
    x0: dict[str, float] | None = None,
    compare: bool = True,
    compare_solver: str = "lmi",
    stability_margin: float = STABILITY_MARGIN,
    spread: float | None = None,
) -> StructuredResult:
    """Tune a fixed controller structure to minimise the worst H∞ norm over plants.

    Like MATLAB's ``hinfstruct`` on several models at once: ``min_x max_i
    ‖Fl(P_i, K(x))‖∞`` over internally stabilising parameter values, by a
    minimax SQP with exact gradients and seeded random restarts (see the
    module text), then verified on every plant.

    Parameters
    ----------
    plants : GeneralizedPlant or sequence of GeneralizedPlant
        Generalised plants with inputs ``[w; u]`` and outputs ``[z; y]``
        (e.g. :func:`~flexjoint.synthesis.plant.mixsyn_plant` at several
        inertias), all with the structure's numbers of inputs and outputs.
    structure : Structure or Block
        The controller (:mod:`flexjoint.synthesis.tunable`).
    restarts : int
        Number of starts, ``1 <= restarts <= 1000``; the first from ``x0``.
    seed : int
        Seed of the random starts (``>= 0``); the same seed gives the same result.
    x0 : dict, optional
        Start values (qualified names, e.g. ``{"pi.kp": 0.3}``) of restart 0;
        missing ones take the structure's default.
    compare : bool
        Also compute the full-order optimum ``γ_opt`` of every plant
        (:func:`flexjoint.synthesis.hinfsyn`) and the ratio.
    compare_solver : str
        Solver of that comparison (``"lmi"``: the optimum without regularisation;
        where it fails, ``"central"`` is tried and the note says so).
    stability_margin : float
        Closed-loop poles must satisfy ``Re λ <= -margin (1 + |λ|)`` while tuning,
        in ``[0, 0.1]``.
    spread : float, optional
        Restarts ``k >= 1`` start around ``x0`` (each positive parameter times
        ``exp(N(0, log spread))``) instead of drawing from the ``init`` ranges;
        ``spread > 1``.

    Returns
    -------
    StructuredResult

    Raises
    ------
    InputError
        Bad arguments (each names the field and the allowed range).
    FlexjointError
        No restart found a stabilising controller.
    VerificationError
        The best controller failed its re-verification (never returned).

    Examples
    --------
    A PI controller on two first-order plants, ``[0.5 S; 0.5 T]``:

    >>> from flexjoint.lti import zpk
    >>> from flexjoint.synthesis.tunable import PI
    >>> P = [mixsyn_plant(zpk(k, [], [-1.0]), 0.5, None, 0.5) for k in (1.0, 2.0)]
    >>> r = hinfstruct(P, PI(), restarts=2, seed=1, compare=False)
    >>> r.verifications[0].stable, bool(r.gamma <= 0.5 + 1e-6)
    (True, True)
    """
    st = as_structure(structure)
    if isinstance(restarts, bool) or not isinstance(restarts, (int, np.integer)):
        raise InputError("restarts", f"must be an integer in [1, 1000], got {restarts!r}")
    if not 1 <= restarts <= 1000:
        raise InputError("restarts", f"must be an integer in [1, 1000], got {restarts}")
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise InputError("seed", f"must be an integer >= 0, got {seed!r}")
    margin = check_range("stability_margin", stability_margin, 0.0, 0.1)
    if spread is not None:
        spread = check_range("spread", spread, 1.0, 1e3, lo_open=True)
    if compare_solver not in ("lmi", "central", "lmi-central", "riccati"):
        raise InputError(
            "compare_solver",
            f"must be 'lmi', 'central', 'lmi-central' or 'riccati', got {compare_solver!r}",
        )
    pr = StructuredProblem(plants if not isinstance(plants, GeneralizedPlant) else [plants], st)
    x_init = _x0(st, x0)
    t0, c0 = time.perf_counter(), time.process_time()
    rngs = [np.random.default_rng(s) for s in np.random.SeedSequence(int(seed)).spawn(restarts)]
    recs: list[RestartRecord] = []
    best: tuple[float, np.ndarray] | None = None
    for k in range(restarts):
        tk = time.perf_counter()
        xs, draws = _start(pr, k, rngs[k], x_init, margin, spread)
        if xs is None:
            recs.append(
                RestartRecord(
                    k,
                    {},
                    float("inf"),
                    0,
                    draws,
                    time.perf_counter() - tk,
                    "no stabilising start found",
                )
            )
            continue
        x, g, outer, msg = _Minimax(pr, margin).solve(xs)
        recs.append(RestartRecord(k, st.values(xs), g, outer, draws, time.perf_counter() - tk, msg))
        if np.isfinite(g) and (best is None or g < best[0]):
            best = (g, x)
    solve_time, cpu = time.perf_counter() - t0, time.process_time() - c0
    if best is None:
        raise FlexjointError(
            f"hinfstruct: none of {restarts} restarts found a stabilising {st.describe(x_init)}; "
            "widen the parameters' init ranges or give x0"
        )
    g_opt, x = best
    res = _finish(pr, x, g_opt, tuple(recs), solve_time, compare, compare_solver)
    return dataclasses.replace(res, solve_cpu_time=cpu)


def _finish(
    pr: StructuredProblem,
    x: np.ndarray,
    g_opt: float,
    recs: tuple[RestartRecord, ...],
    solve_time: float,
    compare: bool,
    compare_solver: str,
) -> StructuredResult:
    """Re-verify the best controller on every plant and compare with full order."""
    st = pr.structure
    K = st.controller(x)
    vs = tuple(verify(P, K, g_opt) for P in pr.plants)
    for i, v in enumerate(vs):
        if not v.stable:
            raise VerificationError(f"hinfstruct: plant {i}: {v.message}")
    gammas = tuple(v.hinf_norm for v in vs)
    gamma = max(gammas)
    if gamma > g_opt * (1 + VERIFY_RTOL):
        raise VerificationError(
            f"hinfstruct: the re-measured worst norm {gamma:.8g} exceeds the optimiser's "
            f"{g_opt:.8g} by more than {VERIFY_RTOL:g} (a peak the optimiser missed)"
        )
    notes = [
        f"minimax SQP (SLSQP on the epigraph, active-frequency set), {len(recs)} seeded restarts",
        "norm re-measured by flexjoint.lti.hinf_norm (grid + Hamiltonian) on the state-space "
        "closed loop of every plant; internal stability from its eigenvalues",
    ]
    tc = time.perf_counter()
    if compare:
        gopt, cnotes = _full_order(pr.plants, compare_solver)
        notes += cnotes
    else:
        gopt = tuple(float("nan") for _ in pr.plants)
    compare_time = time.perf_counter() - tc
    ref = max(gopt) if np.all(np.isfinite(gopt)) else float("nan")
    return StructuredResult(
        structure=st,
        x=np.asarray(x, float),
        values=st.values(x),
        controller=K,
        gamma=float(gamma),
        gammas=gammas,
        gamma_optimizer=float(g_opt),
        gamma_opt=gopt,
        ratio=float(gamma / ref) if np.isfinite(ref) and ref > 0 else float("nan"),
        plants=pr.plants,
        verifications=vs,
        restarts=recs,
        solve_time=solve_time,
        compare_time=compare_time,
        notes=tuple(notes),
    )


def mixsyn_struct(
    G: Any | Sequence[Any],
    structure: Structure | Block,
    w1: Any,
    w2: Any = None,
    w3: Any = None,
    **kw: Any,
) -> StructuredResult:
    """Fixed-structure mixed sensitivity ``min max_i ‖[w1 S_i; w2 K S_i; w3 T_i]‖∞``.

    Builds :func:`~flexjoint.synthesis.plant.mixsyn_plant` for each plant (the
    weights in python-control's order: ``w1`` on ``S``, ``w2`` on ``K S``,
    ``w3`` on ``T``) and calls :func:`hinfstruct`.

    Parameters
    ----------
    G : control.LTI or sequence of control.LTI
        SISO plant(s), e.g. the velocity plant at several inertias.
    structure : Structure or Block
        The controller.
    w1, w2, w3 : LTI or float
        Weights on ``S``, ``K S`` (optional) and ``T`` (optional).
    **kw
        Keywords of :func:`hinfstruct` (``restarts``, ``seed``, ``x0``, ...).

    Returns
    -------
    StructuredResult

    Examples
    --------
    >>> from flexjoint.lti import zpk
    >>> from flexjoint.synthesis.tunable import PI
    >>> r = mixsyn_struct(zpk(1.0, [], [-1.0]), PI(), 0.5, None, 0.5, restarts=1, compare=False)
    >>> round(r.gamma, 4)
    0.5
    """
    Gs = list(G) if isinstance(G, (list, tuple)) else [G]
    if not Gs:
        raise InputError("G", "needs at least one plant")
    plants = []
    for i, g in enumerate(Gs):
        try:
            plants.append(mixsyn_plant(g, w1, w2, w3))
        except InputError as exc:
            field = exc.field if len(Gs) == 1 or exc.field != "G" else f"G[{i}]"
            raise InputError(field, str(exc).split(": ", 1)[-1]) from None
    return hinfstruct(plants, structure, **kw)
