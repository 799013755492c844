"""The fixed-structure H-infinity problem: closed loops, peaks and exact gradients.

For a tunable controller :class:`~.tunable.Structure` and several generalised
plants ``P_i``, :class:`StructuredProblem` evaluates at optimisation variables
``x``:

* the closed loops ``Fl(P_i, K(x))`` in state space (the lower-LFT formulas of
  :func:`flexjoint.synthesis.verify.closed_loop`, written for complex
  arguments);
* their derivatives with respect to ``x``, exactly, by the complex step
  (``Im M(x + i h e_k) / h``: no subtraction, no truncation error);
* the peak of ``σ̄(T_i(jω))`` over frequency: a log grid that contains every
  closed-loop pole frequency, then a bounded refinement of the highest local
  maxima;
* the gradient of ``σ̄(T_i(jω))`` at a fixed frequency from the singular vectors
  ``u, v`` of the peak: ``∂σ̄/∂x_k = Re(uᴴ ∂T/∂x_k v)`` with
  ``∂T = ∂C X B + C X ∂A X B + C X ∂B + ∂D`` and ``X = (jωI − A)⁻¹``.  At the
  peak frequency this is the gradient of ``‖T_i‖∞`` (the peak is a maximum
  over ``ω``, so its own motion does not contribute), and of the worst case an
  element of its Clarke subdifferential;
* the spectral abscissa ``α_i = max Re λ(A_i)`` and its gradient
  ``Re(yᴴ ∂A v)/(yᴴ v)`` (left and right eigenvectors), the stability constraint.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import scipy.linalg as la
import scipy.optimize as opt

from ..errors import InputError
from .plant import GeneralizedPlant
from .tunable import Block, Mats, Structure

__all__ = ["COMPLEX_STEP", "GRID_PER_DECADE", "Peak", "StructuredProblem", "as_structure"]

#: Complex-step size; any value far below the variables' size gives exact derivatives.
COMPLEX_STEP = 1e-30
#: Frequency-grid density of the peak search (points per decade), before refinement.
GRID_PER_DECADE = 40
#: Local maxima refined per plant (the highest first).
REFINE_PEAKS = 4
#: Bracket half-widths (in log frequency) of :meth:`StructuredProblem.track`.
TRACK_STEPS = (0.3, 0.1, 0.03, 0.01, 0.003, 0.001, 0.0003)
#: Relative tolerance (in log frequency) of the peak refinement.
REFINE_XATOL = 1e-9


@dataclass(frozen=True)
class Peak:
    """A local maximum of ``σ̄(T_i(jω))``.

    Attributes
    ----------
    value : float
        ``σ̄`` at the peak.
    frequency : float
        ``ω`` (rad/s); ``inf`` for the value at infinite frequency (``σ̄(D)``).
    plant : int
        Index of the plant.

    Examples
    --------
    >>> Peak(1.5, 2.0, 0).value
    1.5
    """

    value: float
    frequency: float
    plant: int


def as_structure(structure: Structure | Block) -> Structure:
    """A :class:`~.tunable.Structure` from a structure or a bare block.

    Parameters
    ----------
    structure : Structure or Block
        The controller structure.

    Returns
    -------
    Structure

    Examples
    --------
    >>> from flexjoint.synthesis.tunable import PI
    >>> as_structure(PI()).names
    ('pi.kp', 'pi.ki')
    """
    if isinstance(structure, Structure):
        return structure
    if isinstance(structure, Block):
        return Structure(structure)
    raise InputError(
        "structure", f"must be a Structure or a tunable Block, got {type(structure).__name__}"
    )


def _closed(p: dict[str, np.ndarray], K: Mats) -> Mats:
    """Lower LFT ``Fl(P, K)`` (``u = K y``), complex-safe; states ``[x; xK]``."""
    A, B1, B2, C1, C2 = p["A"], p["B1"], p["B2"], p["C1"], p["C2"]
    D11, D12, D21, D22 = p["D11"], p["D12"], p["D21"], p["D22"]
    AK, BK, CK, DK = K
    if p["D22_zero"]:
        BKE, DKE, FCK = BK, DK, CK
        AKK = AK
    else:
        ny, nu = D22.shape
        E = np.linalg.solve(np.eye(ny) - D22 @ DK, np.eye(ny))
        F = np.linalg.solve(np.eye(nu) - DK @ D22, np.eye(nu))
        BKE, DKE, FCK = BK @ E, DK @ E, F @ CK
        AKK = AK + BKE @ D22 @ CK
    n, nk = A.shape[0], AK.shape[0]
    dt = np.result_type(A, AK)
    Acl = np.empty((n + nk, n + nk), dt)
    Acl[:n, :n] = A + B2 @ DKE @ C2
    Acl[:n, n:] = B2 @ FCK
    Acl[n:, :n] = BKE @ C2
    Acl[n:, n:] = AKK
    Bcl = np.vstack([B1 + B2 @ DKE @ D21, BKE @ D21])
    Ccl = np.hstack([C1 + D12 @ DKE @ C2, D12 @ FCK])
    return Acl, Bcl, Ccl, D11 + D12 @ DKE @ D21


def _sigma(m: Mats, w: np.ndarray) -> np.ndarray:
    """``σ̄(C (jωI − A)⁻¹ B + D)`` on a frequency array (batched solves)."""
    A, B, C, D = m
    n = A.shape[0]
    if n == 0:
        return np.full(w.size, np.linalg.norm(D, 2))
    s = 1j * w
    M = s[:, None, None] * np.eye(n)[None] - A[None]
    G = C[None] @ np.linalg.solve(M, np.broadcast_to(B, (w.size, *B.shape))) + D[None]
    return np.linalg.svd(G, compute_uv=False)[:, 0]


class StructuredProblem:
    """Worst-case H-infinity norm of ``Fl(P_i, K(x))`` over plants, with gradients.

    Parameters
    ----------
    plants : sequence of GeneralizedPlant
        The plants (same numbers of measurements and controls, matching the
        structure's inputs and outputs).
    structure : Structure or Block
        The tunable controller.

    Examples
    --------
    >>> from flexjoint.lti import zpk
    >>> from flexjoint.synthesis.plant import mixsyn_plant
    >>> from flexjoint.synthesis.tunable import PI
    >>> pr = StructuredProblem([mixsyn_plant(zpk(1.0, [], [-1.0]), 0.5, None, 0.5)], PI())
    >>> x = pr.structure.start()
    >>> round(pr.worst(x).value, 4), bool(pr.abscissa(x)[0] < 0)
    (0.5, True)
    """

    def __init__(self, plants: Sequence[GeneralizedPlant], structure: Structure | Block):
        self.structure = as_structure(structure)
        if isinstance(plants, GeneralizedPlant):
            plants = [plants]
        plants = list(plants)
        if not plants:
            raise InputError("plants", "needs at least one generalised plant")
        blk = self.structure.block
        for i, P in enumerate(plants):
            if not isinstance(P, GeneralizedPlant):
                raise InputError(
                    f"plants[{i}]",
                    f"must be a GeneralizedPlant (e.g. mixsyn_plant(...)), got {type(P).__name__}",
                )
            if P.nmeas != blk.ninputs or P.ncon != blk.noutputs:
                raise InputError(
                    f"plants[{i}]",
                    f"has {P.nmeas} measurement(s) and {P.ncon} control(s); the structure "
                    f"takes {blk.ninputs} input(s) and gives {blk.noutputs} output(s)",
                )
        self.plants = tuple(plants)
        self._parts = [P.partition() for P in plants]
        for p in self._parts:
            p["D22_zero"] = not np.any(p["D22"])
        self._cache: dict[bytes, list[Mats]] = {}
        self._dcache: dict[bytes, list[list[Mats]]] = {}
        self.evaluations = 0

    @property
    def nvars(self) -> int:
        """Number of optimisation variables (the tuned parameters)."""
        return len(self.structure.free)

    # -- closed loops and their derivatives ---------------------------------
    def closed_loops(self, x: np.ndarray) -> list[Mats]:
        """Closed-loop ``(A, B, C, D)`` of every plant at ``x`` (real arrays)."""
        x = np.asarray(x, float)
        key = x.tobytes()
        if key not in self._cache:
            self.evaluations += 1
            K = self.structure.realize(x)
            self._cache = {key: [_closed(p, K) for p in self._parts]}
        return self._cache[key]

    def derivatives(self, x: np.ndarray) -> list[list[Mats]]:
        """``∂(A, B, C, D)/∂x_k`` of every plant's closed loop (complex step, exact)."""
        x = np.asarray(x, float)
        key = x.tobytes()
        if key not in self._dcache:
            out: list[list[Mats]] = [[] for _ in self._parts]
            for k in range(x.size):
                xc = x.astype(complex)
                xc[k] += 1j * COMPLEX_STEP
                K = self.structure.realize(xc)
                for i, p in enumerate(self._parts):
                    out[i].append(tuple(np.imag(M) / COMPLEX_STEP for M in _closed(p, K)))
            self._dcache = {key: out}
        return self._dcache[key]

    # -- stability ----------------------------------------------------------
    def _eig(self, x: np.ndarray) -> list[tuple[np.ndarray, np.ndarray]]:
        """Eigenvalues and right eigenvectors of every closed loop (cached per ``x``)."""
        key = np.asarray(x, float).tobytes()
        if getattr(self, "_eig_key", None) != key:
            out = []
            for A, _, _, _ in self.closed_loops(x):
                out.append(
                    la.eig(A, right=True) if A.shape[0] else (np.array([]), np.zeros((0, 0)))
                )
            self._eig_key, self._eig_val = key, out
        return self._eig_val

    def abscissa(self, x: np.ndarray, margin: float = 0.0) -> np.ndarray:
        """Per plant ``max_k (Re λ_k + margin (1 + |λ_k|))`` of the closed-loop ``A``."""
        out = []
        for ev, _ in self._eig(x):
            if ev.size == 0:
                out.append(-np.inf)
                continue
            out.append(float(np.max(ev.real + margin * (1.0 + np.abs(ev)))))
        return np.array(out)

    def abscissa_gradient(self, x: np.ndarray, margin: float = 0.0) -> np.ndarray:
        """Gradient of :meth:`abscissa` (rows: plants): ``∂λ = (V⁻¹ ∂A V)_jj`` for the
        rightmost eigenvalue ``λ_j`` (a Clarke subgradient where it is not simple)."""
        dm = self.derivatives(x)
        G = np.zeros((len(dm), self.nvars))
        for i, (ev, V) in enumerate(self._eig(x)):
            if ev.size == 0:
                continue
            j = int(np.argmax(ev.real + margin * (1.0 + np.abs(ev))))
            v, lam = V[:, j], ev[j]
            y = np.linalg.solve(V.T, np.eye(V.shape[0])[j])  # row j of V⁻¹ (left eigenvector)
            for k in range(self.nvars):
                dl = y @ (dm[i][k][0] @ v)
                G[i, k] = dl.real + margin * np.real(np.conj(lam) * dl) / max(abs(lam), 1e-300)
        return G

    # -- peaks --------------------------------------------------------------
    def peaks(self, x: np.ndarray, i: int, count: int = REFINE_PEAKS) -> list[Peak]:
        """The highest local maxima of ``σ̄(T_i(jω))``, refined, highest first.

        The grid spans two decades beyond the closed-loop pole magnitudes with
        :data:`GRID_PER_DECADE` points per decade plus every pole's frequency;
        ``ω = 0`` and ``ω = ∞`` are included.  Meaningful for a stable loop.
        """
        m = self.closed_loops(x)[i]
        A = m[0]
        ev = la.eigvals(A) if A.shape[0] else np.array([])
        mags = np.abs(ev[np.abs(ev) > 0])
        lo = 1e-2 * float(mags.min()) if mags.size else 1e-3
        hi = 1e2 * float(mags.max()) if mags.size else 1e3
        npts = int(GRID_PER_DECADE * max(np.log10(hi / lo), 1.0))
        w = np.unique(
            np.concatenate([np.geomspace(lo, hi, npts), np.abs(ev.imag[ev.imag > 0]), mags])
        )
        sv = _sigma(m, w)
        cands: list[Peak] = [Peak(float(_sigma(m, np.zeros(1))[0]), 0.0, i)]
        cands.append(Peak(float(np.linalg.norm(m[3], 2)), float("inf"), i))
        idx = [k for k in range(1, w.size - 1) if sv[k] >= sv[k - 1] and sv[k] >= sv[k + 1]]
        for k in sorted(idx, key=lambda k: -sv[k])[:count]:
            res = opt.minimize_scalar(
                lambda lw: -float(_sigma(m, np.array([np.exp(lw)]))[0]),
                bounds=(np.log(w[k - 1]), np.log(w[k + 1])),
                method="bounded",
                options={"xatol": REFINE_XATOL},
            )
            val, wk = (-float(res.fun), float(np.exp(res.x)))
            if val < sv[k]:
                val, wk = float(sv[k]), float(w[k])
            cands.append(Peak(val, wk, i))
        if sv.size > 1 and sv[-1] > sv[-2]:  # still rising at the grid's end
            cands.append(Peak(float(sv[-1]), float(w[-1]), i))
        return sorted(cands, key=lambda p: -p.value)

    def worst(self, x: np.ndarray) -> Peak:
        """The worst peak over all plants at ``x`` (``inf`` value if a loop is unstable)."""
        if np.any(self.abscissa(x) >= 0):
            return Peak(float("inf"), float("nan"), int(np.argmax(self.abscissa(x))))
        return max(
            (self.peaks(x, i, count=REFINE_PEAKS)[0] for i in range(len(self.plants))),
            key=lambda p: p.value,
        )

    # -- values and gradients at fixed frequencies --------------------------
    def sigma(self, x: np.ndarray, i: int, w: float | np.ndarray) -> float | np.ndarray:
        """``σ̄(T_i(jω))`` at one frequency or an array of them (``inf``: the value at
        infinite frequency, ``σ̄(D)``)."""
        m = self.closed_loops(x)[i]
        ws = np.atleast_1d(np.asarray(w, float))
        fin = np.isfinite(ws)
        if fin.all():
            out = _sigma(m, ws)
        else:
            out = np.full(ws.size, np.linalg.norm(m[3], 2))
            out[fin] = _sigma(m, ws[fin])
        return float(out[0]) if np.ndim(w) == 0 else out

    def track(self, x: np.ndarray, i: int, w: np.ndarray) -> np.ndarray:
        """Local maxima of ``σ̄(T_i(jω))`` near the frequencies ``w`` (vectorised).

        Three parabolic steps in ``log ω`` on shrinking brackets
        (:data:`TRACK_STEPS`); a frequency whose value would drop, ``0`` and
        ``inf`` stay where they are.  Tracking keeps the constraint
        ``t ≥ σ̄(T_i(jω_k))`` equal to the local peak while ``x`` moves, so the
        active-frequency set converges in few outer iterations.
        """
        w = np.asarray(w, float)
        move = np.isfinite(w) & (w > 0)
        if not move.any():
            return w
        lw = np.log(w[move])
        s_best = self.sigma(x, i, np.exp(lw))
        for h in TRACK_STEPS:
            pts = lw[:, None] + h * np.array([-1.0, 0.0, 1.0])[None]
            sv = self.sigma(x, i, np.exp(pts).ravel()).reshape(-1, 3)
            den = sv[:, 0] - 2 * sv[:, 1] + sv[:, 2]
            with np.errstate(divide="ignore", invalid="ignore"):
                step = np.where(
                    den < 0, 0.5 * h * (sv[:, 0] - sv[:, 2]) / den, h * np.sign(sv[:, 2] - sv[:, 0])
                )
            cand = lw + np.clip(np.nan_to_num(step), -h, h)
            sc = self.sigma(x, i, np.exp(cand))
            better = sc >= s_best
            lw = np.where(better, cand, lw)
            s_best = np.where(better, sc, s_best)
        out = w.copy()
        out[move] = np.exp(lw)
        return out

    def sigma_gradient(
        self, x: np.ndarray, i: int, w: float | np.ndarray
    ) -> tuple[float | np.ndarray, np.ndarray]:
        """``σ̄(T_i(jω))`` and its gradient in ``x`` from the singular vectors at ``ω``.

        For an array of frequencies, the values (shape ``(nω,)``) and the
        gradients (rows, shape ``(nω, nvars)``), computed in one batch.
        """
        A, B, C, D = self.closed_loops(x)[i]
        dm = self.derivatives(x)[i]
        ws = np.atleast_1d(np.asarray(w, float))
        n, nf = A.shape[0], ws.size
        fin = np.isfinite(ws)
        # Y = (jωI − A)⁻¹ B and the adjoint solves; zero at infinite frequency
        Y = np.zeros((nf, n, B.shape[1]), complex)
        M = None
        if n and fin.any():
            M = 1j * ws[fin, None, None] * np.eye(n)[None] - A[None]
            Y[fin] = np.linalg.solve(M, np.broadcast_to(B, (int(fin.sum()), *B.shape)))
        T = C[None] @ Y + D[None]
        U, s, Vh = np.linalg.svd(T)
        u, v = U[:, :, 0], Vh[:, 0, :].conj()  # (nf, nz), (nf, nw)
        b = np.einsum("fij,fj->fi", Y, v)  # X B v
        a = np.zeros((nf, n), complex)  # uᴴ C X
        if M is not None:
            rhs = (C.T @ u[fin].conj().T).T  # (nfin, n): Cᵀ conj(u)
            a[fin] = np.linalg.solve(np.swapaxes(M, 1, 2), rhs[..., None])[..., 0]
        uc = u.conj()
        g = np.empty((nf, len(dm)))
        for k, (dA, dB, dC, dD) in enumerate(dm):
            g[:, k] = np.real(
                np.einsum("fi,ij,fj->f", uc, dC, b)
                + np.einsum("fi,ij,fj->f", a, dA, b)
                + np.einsum("fi,ij,fj->f", a, dB, v)
                + np.einsum("fi,ij,fj->f", uc, dD, v)
            )
        if np.ndim(w) == 0:
            return float(s[0, 0]), g[0]
        return s[:, 0], g

    def gradient(self, x: np.ndarray) -> tuple[Peak, np.ndarray]:
        """The worst peak and the gradient of its value at its frequency (an element
        of the Clarke subdifferential of the worst-case norm)."""
        pk = self.worst(x)
        if not np.isfinite(pk.value):
            raise InputError("x", "the closed loop is unstable at x: the norm is infinite")
        return pk, self.sigma_gradient(x, pk.plant, pk.frequency)[1]
