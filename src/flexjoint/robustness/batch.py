"""Batch engine: nested closed loops of many parameter samples at once (docs/method.md#robustness).

For ``N`` samples of the motor-link parameters (and ``Kt``) with *fixed*
controllers ``Gc_v`` and ``Gc_p``, the state matrices of the nested closed
loop (reference -> motor angle ``qm``) are built for all samples at once as
arrays of shape ``(N, n, n)``: the plant's matrices are explicit functions of
the parameters (the 3-state velocity plant of
:func:`flexjoint.models.motorlink_ss`), the controller parts are constant.
The states are ``[delta, qm', q', qm, x_v, x_p]`` (link-side deflection, motor
and link speed, the position integrator, then the velocity and position
controller states)::

    e_p = r - qm,   r_v = Gr (C_p x_p + D_p e_p),   e_v = r_v - Gs Gf qm',
    u = C_v x_v + D_v e_v,   torque = Kt u,

exactly the interconnection of :func:`flexjoint.analysis.loops.nested_loop`. A fixed
diagonal scaling (from balancing the first sample's matrix) conditions every
sample the same way.

Then, in batch:

* **internal stability** from the eigenvalues of every closed-loop ``A``
  (``numpy.linalg.eigvals`` on the stacked array; a pole is stable when its
  real part is below ``-STABILITY_MARGIN (1 + |λ|)``, as
  :func:`flexjoint.lti.is_stable`); the velocity loop alone is checked too;
* **exact step metrics** from the modal form of the step response,
  ``y(t) = D + Σ ρ_i (e^{λ_i t} − 1)/λ_i``, normalised by the DC gain
  ``−C A⁻¹ B + D``. The residues need no eigenvectors: the loop opened at
  ``qm`` (``A + B C``) is block triangular (position controller → velocity
  loop → integrator), so its poles ``μ`` are the position controller's, the
  velocity loop's (already computed) and 0, and by the matrix determinant
  lemma ``ρ_i = −Π_k (λ_i − μ_k) / Π_{j≠i} (λ_i − λ_j)``; each sample's
  residues are checked a posteriori (DC gain and first Markov parameter).
  The response is evaluated on a piecewise-uniform time grid chosen from the
  poles (fine where the fastest modes act, steps capped by the significant
  oscillatory and real modes, growing up to ten times the slowest time
  constant of each sample, as :func:`flexjoint.analysis.metrics.step_metrics`), and
  the first crossings, the peak and the settling exits are refined by a
  vectorised safeguarded Newton / bisection iteration on the exact modal
  formula (for the peak, on its derivative) — see :mod:`.modal`;
* samples whose residues fail the checks or amplify round-off (``Σ|ρ_i/λ_i| /
  |y_f|`` above :data:`MODAL_COND_MAX`) or with a pole near the origin fall
  back to :func:`flexjoint.analysis.metrics.step_metrics` on that sample's state space
  (exact discretisation through ``expm``); ``BatchResult.fallback`` marks them.

The definitions are those of :func:`flexjoint.analysis.metrics.step_metrics`: final
value = DC gain, overshoot relative to it, rise time 10 → 90 % of it (first
crossings), settling time = last exit from the band (``inf`` if outside at
the horizon). Work is done in chunks of ``chunk`` samples (bounded memory),
optionally on several threads (numpy's LAPACK and ufunc loops release the GIL).

Examples
--------
>>> from flexjoint.models import load_parameter_set
>>> from flexjoint.robustness import UncertainBox, corners
>>> from flexjoint.study.printed import printed_tf
>>> p = load_parameter_set("comau_axis1")
>>> box = UncertainBox.from_spec(p, 1.0536, {"Kt": {"rel": 0.3}})
>>> res = evaluate(corners(box).values, printed_tf("4.13"), printed_tf("4.23"))
>>> res.stable.tolist(), np.round(res.rise_time, 4).tolist()
([True, True], [0.0758, 0.0596])
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from concurrent.futures import ProcessPoolExecutor, ThreadPoolExecutor
from dataclasses import dataclass, field
from typing import Any

import control
import numpy as np
import scipy.linalg as la

from ..analysis.metrics import MAX_HORIZON
from ..analysis.modal import MODAL_COND_MAX, batch_step_metrics
from ..errors import InputError, check_positive
from ..lti import STABILITY_MARGIN, Zpk, ssbal
from .uncertain import PARAMETERS, is_physical

__all__ = [
    "MODAL_COND_MAX",
    "BatchResult",
    "NestedMatrices",
    "StackedController",
    "batch_step_metrics",
    "evaluate",
    "nested_matrices",
]


Progress = Callable[[int, int], None]


# --------------------------------------------------------------------------- controllers
def _controller(name: str, K: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    if isinstance(K, (int, float, np.floating)) and not isinstance(K, bool):
        if not math.isfinite(float(K)):
            raise InputError(name, f"must be finite, got {K!r}")
        return np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((1, 0)), float(K)
    if isinstance(K, Zpk):
        ss = K.to_ss()
    elif isinstance(K, control.TransferFunction):
        if K.ninputs != 1 or K.noutputs != 1:
            raise InputError(name, "must be SISO")
        ss = Zpk.from_lti(K).canonical().to_ss()
    elif isinstance(K, control.StateSpace):
        if K.ninputs != 1 or K.noutputs != 1:
            raise InputError(name, "must be SISO")
        ss = ssbal(K)
    else:
        raise InputError(name, f"must be a Zpk, a python-control LTI or a number, got {K!r}")
    if ss.isdtime(strict=True):
        raise InputError(name, "must be continuous-time")
    A, B, C, D = (np.asarray(m, dtype=float) for m in (ss.A, ss.B, ss.C, ss.D))
    return A, B, C, float(D[0, 0])


@dataclass(frozen=True)
class StackedController:
    """One SISO controller per sample, all of the same order ``n``.

    ``x' = A[i] x + B[i] e``, ``u = C[i] x + D[i] e`` for sample ``i`` (e.g.
    a velocity controller frozen at each sample's link inertia). Validated on
    construction; :meth:`from_controllers` stacks Zpk / python-control
    controllers.

    Parameters
    ----------
    A : (N, n, n) array
    B : (N, n) array
    C : (N, n) array
    D : (N,) array

    Examples
    --------
    >>> K = StackedController.from_controllers([Zpk(2.0, [], [-1.0]), Zpk(3.0, [], [-2.0])])
    >>> K.n, K.order, K.take(np.array([1])).D.tolist()
    (2, 1, [0.0])
    """

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray

    def __post_init__(self) -> None:
        arrs = {}
        for name in ("A", "B", "C", "D"):
            try:
                arrs[name] = np.array(getattr(self, name), dtype=float)
            except (TypeError, ValueError):
                raise InputError(f"Gc_v.{name}", "must be a real array") from None
        A, B, C, D = arrs["A"], arrs["B"], arrs["C"], arrs["D"]
        if A.ndim != 3 or A.shape[1] != A.shape[2] or A.shape[0] < 1:
            raise InputError("Gc_v.A", f"must have shape (N, n, n) with N >= 1, got {A.shape}")
        N, n = A.shape[:2]
        for name, arr, shape in (("B", B, (N, n)), ("C", C, (N, n)), ("D", D, (N,))):
            if arr.shape != shape:
                raise InputError(f"Gc_v.{name}", f"must have shape {shape}, got {arr.shape}")
        for name, arr in arrs.items():
            if not np.all(np.isfinite(arr)):
                raise InputError(f"Gc_v.{name}", "must be finite (NaN or inf found)")
            arr.setflags(write=False)
            object.__setattr__(self, name, arr)

    @property
    def n(self) -> int:
        """Number of samples ``N``."""
        return int(self.A.shape[0])

    @property
    def order(self) -> int:
        """Controller order (states per sample)."""
        return int(self.A.shape[1])

    def take(self, idx: Any) -> StackedController:
        """The controllers of the samples ``idx`` (an index array or a slice)."""
        return StackedController(self.A[idx], self.B[idx], self.C[idx], self.D[idx])

    @classmethod
    def from_controllers(cls, controllers: Any) -> StackedController:
        """Stack SISO controllers (Zpk, python-control LTI) of one order.

        Parameters
        ----------
        controllers : sequence
            One controller per sample.

        Returns
        -------
        StackedController

        Examples
        --------
        >>> StackedController.from_controllers([Zpk(1.0, [], [-1.0])]).order
        1
        """
        parts = [_controller(f"Gc_v[{i}]", K) for i, K in enumerate(controllers)]
        if not parts:
            raise InputError("Gc_v", "needs at least one controller")
        n = parts[0][0].shape[0]
        for i, (a, _, _, _) in enumerate(parts):
            if a.shape[0] != n:
                raise InputError(f"Gc_v[{i}]", f"has order {a.shape[0]}, expected {n} (as [0])")
        return cls(
            np.array([p[0] for p in parts]).reshape(len(parts), n, n),
            np.array([p[1][:, 0] for p in parts]).reshape(len(parts), n),
            np.array([p[2][0] for p in parts]).reshape(len(parts), n),
            np.array([p[3] for p in parts]),
        )


# --------------------------------------------------------------------------- matrices
@dataclass(frozen=True)
class NestedMatrices:
    """Stacked nested closed loops ``x' = A x + B r``, ``qm = C x + D r``.

    ``A`` has shape ``(N, n, n)``, ``B`` ``(N, n)``, ``C`` ``(n,)``; ``scale``
    is the diagonal state scaling applied (``A = S⁻¹ A_phys S``); ``Av`` the
    stacked velocity-loop matrices (plant + velocity controller only);
    ``fixed_poles`` the eigenvalues of the open position loop that do not
    depend on the sample (the position controller's and the ``qm``
    integrator's): with the velocity-loop poles they are the poles of
    ``A + B C`` (the loop opened at ``qm``), see :func:`evaluate`.
    """

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: float
    Av: np.ndarray
    scale: np.ndarray
    fixed_poles: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=complex))


def _values(values: Mapping[str, Any]) -> tuple[dict[str, np.ndarray], int]:
    if not isinstance(values, Mapping):
        raise InputError("values", "must map parameter names to arrays")
    unknown = sorted(set(values) - set(PARAMETERS))
    if unknown:
        raise InputError(f"values.{unknown[0]}", f"unknown parameter; allowed: {list(PARAMETERS)}")
    missing = [n for n in PARAMETERS if n not in values]
    if missing:
        raise InputError(f"values.{missing[0]}", "missing (give every parameter, e.g. box.fill)")
    arr = {k: np.atleast_1d(np.asarray(values[k], dtype=float)).reshape(-1) for k in PARAMETERS}
    n = arr["Jm"].size
    for k, v in arr.items():
        if v.size != n:
            raise InputError(f"values.{k}", f"expected {n} values, got {v.size}")
    bad = np.nonzero(~is_physical(arr))[0]
    if bad.size:
        i = int(bad[0])
        vals = {k: float(arr[k][i]) for k in PARAMETERS}
        raise InputError("values", f"sample {i} is not physical: {vals}")
    return arr, n


def nested_matrices(
    values: Mapping[str, Any],
    Gc_v: Any,
    Gc_p: Any,
    *,
    Gs: float = 1.0 / (2.0 * math.pi),
    Kd: float = 1.0,
    Gr: float = 1.0,
    scale: np.ndarray | None = None,
) -> NestedMatrices:
    """Nested closed-loop matrices of every sample, vectorised.

    Parameters
    ----------
    values : mapping
        Every name of :data:`~flexjoint.robustness.uncertain.PARAMETERS` ->
        ``(N,)`` values (``UncertainBox.fill`` / ``Samples.values``).
    Gc_v : Zpk, LTI, float or StackedController
        Velocity controller: fixed, or one per sample (a
        :class:`StackedController` of ``N`` controllers; the velocity-loop
        matrices ``Av`` and hence the open-loop poles used for the residues are
        then per sample).
    Gc_p : Zpk, LTI or float
        Fixed position controller.
    Gs, Kd, Gr : float
        Loop blocks of :class:`flexjoint.analysis.loops.LoopBlocks` (``Gf = 1/(Kd Gs)``).
    scale : array, optional
        Diagonal state scaling; default from balancing the first sample.

    Examples
    --------
    >>> from flexjoint.models import load_parameter_set
    >>> from flexjoint.robustness import UncertainBox
    >>> box = UncertainBox.from_spec(load_parameter_set("comau_axis1"), 1.0, {"Kt": {"rel": 0.1}})
    >>> M = nested_matrices(box.fill({}, 3), 2.0, 1.0)
    >>> M.A.shape
    (3, 4, 4)
    """
    v, N = _values(values)
    stacked = Gc_v if isinstance(Gc_v, StackedController) else None
    if stacked is not None:
        if stacked.n != N:
            raise InputError("Gc_v", f"has {stacked.n} controllers for {N} samples")
        nv = stacked.order  # the per-sample parts are added below
        Av_, Bv_, Cv_, Dv = np.zeros((nv, nv)), np.zeros((nv, 1)), np.zeros((1, nv)), 0.0
    else:
        Av_, Bv_, Cv_, Dv = _controller("Gc_v", Gc_v)
    Ac_, Bc_, Cc_, Dc = _controller("Gc_p", Gc_p)
    check_positive("blocks.Gs", Gs)
    g = 1.0 / check_positive("blocks.Kd", Kd)  # Gs Gf with Gf = 1/(Kd Gs)
    Gr = check_positive("blocks.Gr", Gr)
    nv, nc = Av_.shape[0], Ac_.shape[0]
    n = 4 + nv + nc
    iv, ic = 4, 4 + nv
    Jm, Jl, fm, f, K, Kr, d, Kt = (v[k] for k in PARAMETERS)
    Ap = np.zeros((N, 3, 3))
    Ap[:, 0, 1] = 1.0 / Kr
    Ap[:, 0, 2] = -1.0
    Ap[:, 1, 0] = -K / (Kr * Jm)
    Ap[:, 1, 1] = -(fm + d / Kr**2) / Jm
    Ap[:, 1, 2] = d / (Kr * Jm)
    Ap[:, 2, 0] = K / Jl
    Ap[:, 2, 1] = d / (Kr * Jl)
    Ap[:, 2, 2] = -(f + d) / Jl
    kk = Kt / Jm  # torque gain into the qm' row
    # constant part
    A0 = np.zeros((n, n))
    B0 = np.zeros(n)
    A0[3, 1] = 1.0  # qm' = x_p[1]
    if nv:
        A0[iv:ic, 1] = -g * Bv_[:, 0]
        A0[iv:ic, 3] = -Gr * Dc * Bv_[:, 0]
        A0[iv:ic, iv:ic] = Av_
        if nc:
            A0[iv:ic, ic:] = Gr * np.outer(Bv_[:, 0], Cc_[0])
        B0[iv:ic] = Gr * Dc * Bv_[:, 0]
    if nc:
        A0[ic:, 3] = -Bc_[:, 0]
        A0[ic:, ic:] = Ac_
        B0[ic:] = Bc_[:, 0]
    row = np.zeros(n)  # u as a function of the state (times Kt/Jm into row 1)
    row[1] = -g * Dv
    row[3] = -Gr * Dc * Dv
    if nv:
        row[iv:ic] = Cv_[0]
    if nc:
        row[ic:] = Dv * Gr * Cc_[0]
    A = np.broadcast_to(A0, (N, n, n)).copy()
    A[:, :3, :3] += Ap
    A[:, 1, :] += kk[:, None] * row[None, :]
    B = np.broadcast_to(B0, (N, n)).copy()
    B[:, 1] += kk * (Dv * Gr * Dc)
    C = np.zeros(n)
    C[3] = 1.0
    # velocity loop alone: plant + velocity controller, input r_v
    m = 3 + nv
    Avl = np.zeros((N, m, m))
    Avl[:, :3, :3] = Ap
    Avl[:, 1, 1] += -kk * g * Dv
    if nv:
        Avl[:, 1, 3:] += kk[:, None] * Cv_[0][None, :]
        Avl[:, 3:, 1] = -g * Bv_[:, 0]
        Avl[:, 3:, 3:] = Av_
    if stacked is not None:
        _add_stacked(stacked, A, B, Avl, kk, g, Gr, Dc, Cc_, iv, ic)
    if scale is None:
        _, (scale, _) = la.matrix_balance(A[0], permute=False, separate=True)
    s = np.asarray(scale, dtype=float)
    if s.shape != (n,) or np.any(s <= 0):
        raise InputError("scale", f"must be {n} positive numbers")
    A = A * (s[None, None, :] / s[None, :, None])
    B = B / s[None, :]
    C = C * s
    fixed = np.concatenate([np.linalg.eigvals(Ac_) if nc else np.zeros(0), [0.0]]).astype(complex)
    return NestedMatrices(A=A, B=B, C=C, D=Gr * Dc * 0.0, Av=Avl, scale=s, fixed_poles=fixed)


def _add_stacked(
    K: StackedController,
    A: np.ndarray,
    B: np.ndarray,
    Avl: np.ndarray,
    kk: np.ndarray,
    g: float,
    Gr: float,
    Dc: float,
    Cc_: np.ndarray,
    iv: int,
    ic: int,
) -> None:
    """Add the per-sample velocity controller to the (unscaled) nested and
    velocity-loop matrices, in place: the same entries as the fixed path."""
    Ak, Bk, Ck, Dk = K.A, K.B, K.C, K.D
    nc = A.shape[1] - ic
    if ic > iv:
        A[:, iv:ic, 1] = -g * Bk
        A[:, iv:ic, 3] = -Gr * Dc * Bk
        A[:, iv:ic, iv:ic] = Ak
        if nc:
            A[:, iv:ic, ic:] = Gr * Bk[:, :, None] * Cc_[0][None, None, :]
        B[:, iv:ic] = Gr * Dc * Bk
    row = np.zeros((A.shape[0], A.shape[1]))
    row[:, 1] = -g * Dk
    row[:, 3] = -Gr * Dc * Dk
    row[:, iv:ic] = Ck
    if nc:
        row[:, ic:] = (Dk * Gr)[:, None] * Cc_[0][None, :]
    A[:, 1, :] += kk[:, None] * row
    B[:, 1] += kk * (Dk * Gr * Dc)
    Avl[:, 1, 1] += -kk * g * Dk
    if ic > iv:
        Avl[:, 1, 3:] += kk[:, None] * Ck
        Avl[:, 3:, 1] = -g * Bk
        Avl[:, 3:, 3:] = Ak


# --------------------------------------------------------------------------- results
@dataclass(frozen=True)
class BatchResult:
    """Per-sample results of :func:`evaluate` (arrays of shape ``(N,)``).

    Metrics are NaN for samples that are not internally stable. ``fallback``
    marks samples computed by the per-sample ``expm`` path.
    """

    values: dict[str, np.ndarray] = field(repr=False)
    stable: np.ndarray
    velocity_stable: np.ndarray
    spectral_abscissa: np.ndarray
    final_value: np.ndarray
    overshoot: np.ndarray
    rise_time: np.ndarray
    settling_times: dict[float, np.ndarray]
    peak_time: np.ndarray
    horizon: np.ndarray
    fallback: np.ndarray
    poles: np.ndarray | None = field(default=None, repr=False)

    @property
    def n(self) -> int:
        """Number of samples."""
        return int(self.stable.size)

    @property
    def settling_time(self) -> np.ndarray:
        """Settling time for the first band requested (5 % by default)."""
        return next(iter(self.settling_times.values()))

    def columns(self) -> dict[str, np.ndarray]:
        """Flat columns (parameters, then results) for tables and CSV."""
        out: dict[str, np.ndarray] = dict(self.values)
        out["stable"] = self.stable & self.velocity_stable
        out["spectral_abscissa"] = self.spectral_abscissa
        out["final_value"] = self.final_value
        out["overshoot"] = self.overshoot
        out["rise_time"] = self.rise_time
        for b, v in self.settling_times.items():
            out[f"settling_time_{100 * b:g}%"] = v
        out["peak_time"] = self.peak_time
        out["fallback"] = self.fallback
        return out


# --------------------------------------------------------------------------- evaluate
def _stable(lam: np.ndarray) -> np.ndarray:
    return np.all(lam.real < -STABILITY_MARGIN * (1.0 + np.abs(lam)), axis=1)


def _chunk(
    M: NestedMatrices, bands: tuple[float, ...], max_horizon: float, keep_poles: bool
) -> dict[str, Any]:
    N = M.A.shape[0]
    lam = np.linalg.eigvals(M.A)
    st = _stable(lam)
    lam_v = np.linalg.eigvals(M.Av) if M.Av.shape[1] else np.zeros((N, 0), dtype=complex)
    vst = _stable(lam_v)
    # poles of A + B C: the position loop opened at qm is block triangular
    # (position controller -> velocity loop -> integrator)
    mu = np.concatenate([lam_v, np.broadcast_to(M.fixed_poles, (N, M.fixed_poles.size))], axis=1)
    res: dict[str, Any] = {
        "stable": st,
        "velocity_stable": vst,
        "spectral_abscissa": lam.real.max(axis=1),
        "final_value": np.full(N, np.nan),
        "overshoot": np.full(N, np.nan),
        "rise_time": np.full(N, np.nan),
        "settling_times": {b: np.full(N, np.nan) for b in bands},
        "peak_time": np.full(N, np.nan),
        "horizon": np.full(N, np.nan),
        "fallback": np.zeros(N, dtype=bool),
        "poles": lam if keep_poles else None,
    }
    ok = np.nonzero(st)[0]
    if ok.size:
        m = batch_step_metrics(
            M.A[ok],
            M.B[ok],
            M.C,
            M.D,
            settling_bands=bands,
            max_horizon=max_horizon,
            eig=(lam[ok], None),
            open_loop_poles=mu[ok],
        )
        for key in ("final_value", "overshoot", "rise_time", "peak_time", "horizon", "fallback"):
            res[key][ok] = getattr(m, key)
        for b in bands:
            res["settling_times"][b][ok] = m.settling_times[b]
    return res


def _work(
    part: dict[str, np.ndarray],
    Gc_v: Any,
    Gc_p: Any,
    Gs: float,
    Kd: float,
    Gr: float,
    scale: np.ndarray,
    bands: tuple[float, ...],
    max_horizon: float,
    keep_poles: bool,
) -> dict[str, Any]:
    M = nested_matrices(part, Gc_v, Gc_p, Gs=Gs, Kd=Kd, Gr=Gr, scale=scale)
    return _chunk(M, bands, max_horizon, keep_poles)


def _work_packed(args: tuple) -> dict[str, Any]:
    return _work(*args)


def evaluate(
    values: Mapping[str, Any],
    Gc_v: Any,
    Gc_p: Any,
    *,
    Gs: float = 1.0 / (2.0 * math.pi),
    Kd: float = 1.0,
    Gr: float = 1.0,
    chunk: int = 2000,
    threads: int = 1,
    processes: int = 1,
    settling_bands: tuple[float, ...] = (0.05, 0.02),
    max_horizon: float = MAX_HORIZON,
    keep_poles: bool = False,
    progress: Progress | None = None,
    executor: Any = None,
) -> BatchResult:
    """Stability and exact step metrics of the nested loop for every sample.

    Parameters
    ----------
    values : mapping
        Every parameter name -> ``(N,)`` values (``Samples.values``).
    Gc_v : Zpk, LTI, float or StackedController
        Velocity controller, fixed or one per sample (see :func:`nested_matrices`).
    Gc_p : Zpk, LTI or float
        Fixed position controller.
    Gs, Kd, Gr : float
        Loop blocks (see :class:`flexjoint.analysis.loops.LoopBlocks`); ``Kt`` is a
        sampled parameter.
    chunk : int
        Samples per chunk (memory is about ``chunk · n · T · 16`` bytes for a
        grid of ``T`` points; ``T`` is a few hundred).
    threads : int
        Chunks processed concurrently by threads (numpy releases the GIL in
        most of the work).
    processes : int
        Chunks processed by this many worker processes instead (takes
        precedence over ``threads``; each worker imports flexjoint once).
    progress : callable, optional
        ``progress(done, total)`` after each chunk.
    executor : concurrent.futures.Executor-like, optional
        Runs the chunks instead of ``threads``/``processes``: any object whose
        ``map(fn, iterable)`` yields results in order (a
        ``concurrent.futures`` executor, or ``dask.distributed.Client.get_executor()``).
        Chunk boundaries do not depend on it, so the results are identical.

    Returns
    -------
    BatchResult

    Examples
    --------
    >>> from flexjoint.models import load_parameter_set
    >>> from flexjoint.robustness import UncertainBox, grid
    >>> from flexjoint.study.printed import printed_tf
    >>> p = load_parameter_set("comau_axis1")
    >>> box = UncertainBox.from_spec(p, 1.0536, {"Jl": {"rel": 0.05}})
    >>> r = evaluate(grid(box, "Jl", 3).values, printed_tf("4.13"), printed_tf("4.23"))
    >>> bool(r.stable.all()), bool(np.all(r.overshoot < 0.01))
    (True, True)
    """
    v, N = _values(values)
    if isinstance(chunk, bool) or not isinstance(chunk, (int, np.integer)) or chunk < 1:
        raise InputError("chunk", f"must be an integer >= 1, got {chunk!r}")
    if isinstance(threads, bool) or not isinstance(threads, (int, np.integer)) or threads < 1:
        raise InputError("threads", f"must be an integer >= 1, got {threads!r}")
    if isinstance(processes, bool) or not isinstance(processes, (int, np.integer)) or processes < 1:
        raise InputError("processes", f"must be an integer >= 1, got {processes!r}")
    bands = tuple(float(b) for b in settling_bands)
    if not bands or any(not 0.0 < b < 1.0 for b in bands):
        raise InputError("settling_bands", "must be relative band half-widths in (0, 1)")
    stacked = isinstance(Gc_v, StackedController)
    if stacked and Gc_v.n != N:
        raise InputError("Gc_v", f"has {Gc_v.n} controllers for {N} samples")

    def kv(s: int, e: int) -> Any:
        return Gc_v.take(slice(s, e)) if stacked else Gc_v

    first = nested_matrices({k: x[:1] for k, x in v.items()}, kv(0, 1), Gc_p, Gs=Gs, Kd=Kd, Gr=Gr)
    first = first.scale
    starts = list(range(0, N, int(chunk)))

    def job(s: int) -> tuple:
        part = {k: x[s : s + chunk] for k, x in v.items()}
        return (part, kv(s, s + chunk), Gc_p, Gs, Kd, Gr, first, bands, max_horizon, keep_poles)

    parts: list[dict[str, Any]] = []
    done = 0
    if executor is not None:
        if not callable(getattr(executor, "map", None)):
            raise InputError("executor", "must have a map(fn, iterable) method, or be None")
        results = executor.map(_work_packed, [job(s) for s in starts])
    elif threads == 1 and processes == 1:
        results = (_work(*job(s)) for s in starts)
    elif processes > 1:
        ex = ProcessPoolExecutor(max_workers=int(processes))
        results = ex.map(_work_packed, (job(s) for s in starts))
    else:
        ex = ThreadPoolExecutor(max_workers=int(threads))
        results = ex.map(_work_packed, (job(s) for s in starts))
    try:
        for p in results:
            parts.append(p)
            done += p["stable"].size
            if progress:
                progress(done, N)
    finally:
        if executor is None and (threads > 1 or processes > 1):
            ex.shutdown()

    def cat(key: str) -> np.ndarray:
        return np.concatenate([p[key] for p in parts])

    return BatchResult(
        values=v,
        stable=cat("stable"),
        velocity_stable=cat("velocity_stable"),
        spectral_abscissa=cat("spectral_abscissa"),
        final_value=cat("final_value"),
        overshoot=cat("overshoot"),
        rise_time=cat("rise_time"),
        settling_times={b: np.concatenate([p["settling_times"][b] for p in parts]) for b in bands},
        peak_time=cat("peak_time"),
        horizon=cat("horizon"),
        fallback=cat("fallback"),
        poles=cat("poles") if keep_poles else None,
    )
