"""Central (Glover–Doyle / DGKF) H-infinity controller on SciPy, without Slycot.

This is the controller SLICOT ``SB10AD`` returns (:mod:`.riccati`), computed
from the two H∞ Riccati equations with SciPy only, so the default pipeline does
not depend on the GPL Slycot package.  It is the *central* controller
(``Q = 0`` in the parametrisation of all sub-optimal controllers): stable in
the usual mixed-sensitivity designs, of plant order, it cancels the plant's
stable poles and zeros and contains the ``W1`` weight poles — the structure the
post-processing of :mod:`.simplify` expects.  (The LMI reconstruction of
:mod:`.lmi` picks *some* ``Θ = [AK BK; CK DK]`` satisfying a bounded-real LMI,
which need not be the central one and is often unstable.)

Formulas — Glover & Doyle (1988), "State-space formulae for all stabilizing
controllers that satisfy an H∞-norm bound and relations to risk sensitivity",
*Systems & Control Letters* 11, Theorem 3; the same in Zhou, Doyle & Glover,
*Robust and Optimal Control* (1996), ch. 17 "H∞ control: general case"
(R-matrix form), and in SLICOT ``SB10PD`` (normalisation) / ``SB10QD`` (Riccati) / ``SB10RD``
(controller).  With ``D12 = [0; I]``, ``D21 = [0 I]`` (see
:func:`_normalize`), ``D11 = [[D1111, D1112], [D1121, D1122]]`` and::

    R  = D1•ᵀ D1• − diag(γ² I_m1, 0),   D1• = [D11 D12],   B = [B1 B2]
    R̃ = D•1 D•1ᵀ − diag(γ² I_p1, 0),   D•1 = [D11; D21],   C = [C1; C2]
    H∞ = [[A, 0], [−C1ᵀC1, −Aᵀ]] − [[B], [−C1ᵀD1•]] R⁻¹ [D1•ᵀC1, Bᵀ]
    J∞ = [[Aᵀ, 0], [−B1B1ᵀ, −A]] − [[Cᵀ], [−B1D•1ᵀ]] R̃⁻¹ [D•1B1ᵀ, C]

a controller with ``‖Tzw‖∞ < γ`` exists iff (i) ``γ > max(σ̄[D1111 D1112],
σ̄[D1111ᵀ D1121ᵀ])``, (ii) ``X = Ric(H∞) ⪰ 0``, (iii) ``Y = Ric(J∞) ⪰ 0``,
(iv) ``ρ(XY) < γ²``.  ``D11 ≠ 0`` (biproper ``W1`` in mixed sensitivity) is
therefore handled by the general formulas themselves, without loop shifting.
The central controller is (:func:`_central`)::

    F = −R⁻¹(D1•ᵀC1 + BᵀX) = [F11; F12; F2],  L = −(B1D•1ᵀ + Y Cᵀ)R̃⁻¹ = [L11 L12 L2]
    D̂11 = −D1121 D1111ᵀ (γ²I − D1111 D1111ᵀ)⁻¹ D1112 − D1122
    D̂12 D̂12ᵀ = I − D1121 (γ²I − D1111ᵀD1111)⁻¹ D1121ᵀ,
    D̂21ᵀ D̂21 = I − D1112ᵀ (γ²I − D1111 D1111ᵀ)⁻¹ D1112     (Cholesky factors)
    Z = (I − γ⁻² Y X)⁻¹,  B̂2 = Z(B2 + L12)D̂12,  Ĉ2 = −D̂21(C2 + F12)
    B̂1 = −Z L2 + B̂2 D̂12⁻¹ D̂11,  Ĉ1 = F2 + D̂11 D̂21⁻¹ Ĉ2,  Â = A + B F + B̂1 D̂21⁻¹ Ĉ2
    K = [Â B̂1; Ĉ1 D̂11]

``Ric(H)`` is computed from the stable invariant subspace of the Hamiltonian by
an ordered real Schur form (``scipy.linalg.schur(..., sort='lhp')``, Laub's
method) — ``scipy.linalg.solve_continuous_are`` assumes a definite quadratic
term and is not valid for the indefinite H∞ equations.  A Hamiltonian with
eigenvalues on the imaginary axis, a singular ``X1`` block, an indefinite
solution or ``ρ(XY) ≥ γ²`` mark γ infeasible; ``γ_opt`` is found by bisection
to :data:`CENTRAL_GTOL`.  When ``D21`` is square (one disturbance per
measurement, as in the S/T problem with ``D21 = 1``) ``J∞`` has the
eigenvalues ``±λ(A − B1 D21⁻¹ C2)`` and the stabilising solution is ``Y = 0``
(disturbance feed-forward case); the Schur method returns it without special
treatment, provided ``A − B1 D21⁻¹ C2`` has no imaginary-axis eigenvalue.

Assumptions not met by the problem are made explicit, and reported in notes:

* rank-deficient ``D12`` / ``D21`` (no control weight): the ε regularisation of
  :func:`.riccati.regularize` (``z_ε = ε u`` / ``ε v`` on ``y``);
* a plant pole on the imaginary axis (a pole at 0, e.g. the position plant
  ``T_v/s``, or the chapter-2 plant): :func:`shift_marginal_modes` moves it to
  ``−δ`` in the plant *used for synthesis* (spectral projection: only that
  mode moves, its residue is kept); the controller is then verified by
  :func:`.hinfsyn` on the ORIGINAL plant.
"""

from __future__ import annotations

import time
import warnings
from dataclasses import dataclass

import control
import numpy as np
import scipy.linalg as la

from ..errors import FlexjointError, SynthesisError, check_range
from ..lti import ssbal
from .plant import GeneralizedPlant
from .result import SolverSolution
from .riccati import regularize

__all__ = [
    "CENTRAL_GTOL",
    "DEFAULT_DELTA",
    "DELTA_RANGE",
    "central_controller",
    "shift_marginal_modes",
    "solve_central",
]

#: Relative tolerance of the γ bisection.
CENTRAL_GTOL = 1e-8
#: The bisection also stops when γ falls below this fraction of the first
#: feasible γ: ``γ_opt = 0`` (a loop that rejects ``w`` perfectly, e.g.
#: python-control's one-state ``hinfsyn`` test plant) would otherwise halve γ
#: down to underflow, where ``1/γ²`` overflows to NaN.
GAMMA_ZERO_RTOL = 1e-8
#: Default shift δ (rad/s) of imaginary-axis plant poles for synthesis.
DEFAULT_DELTA = 1e-5
#: Accepted δ (rad/s): below 1e-8 the shifted pole is numerically still on the
#: axis (Hamiltonian eigenvalues ±δ are not separated reliably); above 1e-2 the
#: shift reaches the weights' low-frequency poles (1e-2 rad/s in the position
#: design, where δ = 1e-2 already fails verification on the original plant).
DELTA_RANGE = (1e-8, 1e-2)
#: A plant pole counts as on the imaginary axis if ``|Re λ| ≤ AXIS_RTOL·max(1, ‖A‖₁)``
#: (``A`` balanced; 1e-10 keeps a weight pole at 1e-6 rad/s, as in the
#: chapter-2 design, apart from a plant pole at 0) ...
AXIS_RTOL = 1e-10
#: ... and a Hamiltonian eigenvalue if ``|Re λ| ≤ HAM_RTOL·‖H‖``.
HAM_RTOL = 1e-13
#: ``X1`` of the stable subspace ``[X1; X2]`` counts as singular above this condition number.
X1_COND_MAX = 1e12
#: ``X ⪰ 0`` accepted down to ``−PSD_RTOL·max(1, ‖X‖)``. In the one-block
#: case (square ``D21``) the exact ``Y`` is 0 and the Schur solution carries
#: round-off of order 1e-8 whose sign is arbitrary (it differed between python-
#: control's Slycot and SciPy realisations of the same plant); a genuinely
#: indefinite solution fails by orders of magnitude more (e.g. −7.6).
PSD_RTOL = 1e-6
#: ``Q`` of a Hamiltonian counts as zero below this fraction of ``‖H‖₁``.
ZERO_Q_RTOL = 1e-12
#: The γ search doubles at most this many times from the feed-through bound (2⁴⁰ ≈ 1e12).
GAMMA_DOUBLINGS = 40
#: Rank threshold of the normalisation SVDs.
RANK_RTOL = 1e-10


@dataclass(frozen=True)
class _Normalized:
    A: np.ndarray
    B1: np.ndarray
    B2: np.ndarray
    C1: np.ndarray
    C2: np.ndarray
    D11: np.ndarray
    Tu: np.ndarray  # u = Tu ũ
    Ty: np.ndarray  # ỹ = Ty y
    w0: float  # frequency scale s = w0 s'

    @property
    def dims(self) -> tuple[int, int, int, int, int]:
        n = self.A.shape[0]
        return n, self.B1.shape[1], self.B2.shape[1], self.C1.shape[0], self.C2.shape[0]


def _normalize(P: GeneralizedPlant) -> _Normalized:
    """Balance, scale frequency, and make ``D12 = [0; I]``, ``D21 = [0 I]``, ``D22 = 0``.

    ``z̃ = Qz z`` and ``w = Vw w̃`` are orthogonal (norms unchanged); ``u = Tu ũ``
    and ``ỹ = Ty y`` are undone on the controller.  ``D22`` is dropped: the
    controller is designed for ``y − D22 u`` and closed around ``D22`` after.
    """
    b = P.partition()
    nw, nz = P.nw, P.nz
    sysb = ssbal(control.ss(P.P.A, P.P.B, P.P.C, P.P.D))
    A = np.asarray(sysb.A, dtype=float)
    B = np.asarray(sysb.B, dtype=float)
    C = np.asarray(sysb.C, dtype=float)
    ev = np.abs(la.eigvals(A)) if A.size else np.array([])
    big = float(np.max(ev)) if ev.size else 1.0
    nz_ev = ev[ev > 1e-9 * max(big, 1.0)]
    w0 = float(np.sqrt(np.min(nz_ev) * np.max(nz_ev))) if nz_ev.size else 1.0
    A, B, C = A / w0, B / np.sqrt(w0), C / np.sqrt(w0)
    B1, B2 = B[:, :nw], B[:, nw:]
    C1, C2 = C[:nz], C[nz:]
    D11, D12, D21 = b["D11"], b["D12"], b["D21"]
    m2, p2 = D12.shape[1], D21.shape[0]
    U, s, Vt = la.svd(D12)  # D12 = U [Σ; 0] Vᵀ
    if s.size < m2 or s[-1] <= RANK_RTOL * max(s[0], 1.0):
        raise SynthesisError("D12 must have full column rank (regularise first)")
    Qz = np.vstack([U[:, m2:].T, U[:, :m2].T])  # Qz D12 = [0; Σ Vᵀ]
    Tu = Vt.T / s  # u = V Σ⁻¹ ũ
    U2, s2, V2t = la.svd(D21)  # D21 = U [Σ 0] Vᵀ
    if s2.size < p2 or s2[-1] <= RANK_RTOL * max(s2[0], 1.0):
        raise SynthesisError("D21 must have full row rank (regularise first)")
    V2 = V2t.T
    Vw = np.hstack([V2[:, p2:], V2[:, :p2]])  # D21 Vw = [0, U Σ]
    Ty = (U2 / s2).T  # ỹ = Σ⁻¹ Uᵀ y
    return _Normalized(
        A=A,
        B1=B1 @ Vw,
        B2=B2 @ Tu,
        C1=Qz @ C1,
        C2=Ty @ C2,
        D11=Qz @ D11 @ Vw,
        Tu=Tu,
        Ty=Ty,
        w0=w0,
    )


def _ric(H: np.ndarray, n: int) -> tuple[np.ndarray | None, str]:
    """Stabilising solution of the Riccati equation with Hamiltonian ``H``.

    Returns ``(X, "")`` or ``(None, reason)`` when ``H ∉ dom(Ric)``.

    With ``H = [[A, R], [-Q, -Aᵀ]]``, ``Q = 0`` and ``A`` stable the stabilising
    solution is exactly ``X = 0`` (the one-block, "disturbance feed-forward" case
    of a square ``D21``); it is returned as such, because the Schur route gives
    it only up to round-off of either sign."""
    hn = max(float(la.norm(H, 1)), 1e-300)
    H11, H21 = H[:n, :n], H[n:, :n]
    if float(la.norm(H21, 1)) <= ZERO_Q_RTOL * hn and np.all(la.eigvals(H11).real < 0):
        return np.zeros((n, n)), ""
    ev = la.eigvals(H)
    if np.any(np.abs(ev.real) <= HAM_RTOL * hn):
        return None, "Hamiltonian has eigenvalues on the imaginary axis"
    T, Z, sdim = la.schur(H, output="real", sort="lhp")
    if sdim != n:
        return None, f"Hamiltonian has {sdim} stable eigenvalues, not {n}"
    X1, X2 = Z[:n, :n], Z[n:, :n]
    if np.linalg.cond(X1) > X1_COND_MAX:
        return None, "stable subspace not a graph (X1 singular)"
    X = la.solve(X1.T, X2.T).T
    return 0.5 * (X + X.T), ""


@dataclass(frozen=True)
class _Ric:
    X: np.ndarray
    Y: np.ndarray
    R: np.ndarray
    Rt: np.ndarray


def _dblocks(nm: _Normalized) -> tuple[np.ndarray, ...]:
    n, m1, m2, p1, p2 = nm.dims
    D = nm.D11
    return (
        D[: p1 - m2, : m1 - p2],
        D[: p1 - m2, m1 - p2 :],
        D[p1 - m2 :, : m1 - p2],
        D[p1 - m2 :, m1 - p2 :],
    )


def _gamma_floor(nm: _Normalized) -> float:
    """Condition (i): ``max(σ̄[D1111 D1112], σ̄[D1111ᵀ D1121ᵀ])``."""
    d1111, d1112, d1121, _ = _dblocks(nm)
    a = np.hstack([d1111, d1112])
    c = np.vstack([d1111, d1121])
    sa = float(la.norm(a, 2)) if a.size else 0.0
    sc = float(la.norm(c, 2)) if c.size else 0.0
    return max(sa, sc)


def _riccati(nm: _Normalized, g: float) -> tuple[_Ric | None, str]:
    """Solve both Riccati equations at γ and test conditions (i)–(iv).

    Returns ``(solution, "")`` or ``(None, reason)``.  LinAlgWarnings about an
    ill-conditioned ``R`` near the bound (i) are silenced: the conditions are
    all checked explicitly."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", la.LinAlgWarning)
        return _riccati_impl(nm, g)


def _riccati_impl(nm: _Normalized, g: float) -> tuple[_Ric | None, str]:
    n, m1, m2, p1, p2 = nm.dims
    A, B1, B2, C1, C2, D11 = nm.A, nm.B1, nm.B2, nm.C1, nm.C2, nm.D11
    if g <= _gamma_floor(nm) * (1 + 1e-12):
        return None, "γ below the feedthrough bound (condition (i))"
    D12 = np.vstack([np.zeros((p1 - m2, m2)), np.eye(m2)])
    D21 = np.hstack([np.zeros((p2, m1 - p2)), np.eye(p2)])
    B = np.hstack([B1, B2])
    C = np.vstack([C1, C2])
    D1d = np.hstack([D11, D12])
    Dd1 = np.vstack([D11, D21])
    R = D1d.T @ D1d - la.block_diag(g**2 * np.eye(m1), np.zeros((m2, m2)))
    Rt = Dd1 @ Dd1.T - la.block_diag(g**2 * np.eye(p1), np.zeros((p2, p2)))
    try:
        H = np.block([[A, np.zeros((n, n))], [-C1.T @ C1, -A.T]]) - np.vstack(
            [B, -C1.T @ D1d]
        ) @ la.solve(R, np.hstack([D1d.T @ C1, B.T]))
        J = np.block([[A.T, np.zeros((n, n))], [-B1 @ B1.T, -A]]) - np.vstack(
            [C.T, -B1 @ Dd1.T]
        ) @ la.solve(Rt, np.hstack([Dd1 @ B1.T, C]))
    except la.LinAlgError:
        return None, "R or R̃ singular"
    X, why = _ric(H, n)
    if X is None:
        return None, f"X Riccati: {why}"
    Y, why = _ric(J, n)
    if Y is None:
        return None, f"Y Riccati: {why}"
    for name, M in (("X", X), ("Y", Y)):
        lo = float(np.min(la.eigvalsh(M))) if n else 0.0
        if lo < -PSD_RTOL * max(1.0, float(la.norm(M, 2))):
            return None, f"{name} not positive semidefinite (min eigenvalue {lo:.3g})"
    rho = float(np.max(np.abs(la.eigvals(X @ Y)))) if n else 0.0
    if rho >= g**2:
        return None, f"ρ(XY) = {rho:.6g} ≥ γ² = {g**2:.6g}"
    return _Ric(X=X, Y=Y, R=R, Rt=Rt), ""


def _central(nm: _Normalized, ric: _Ric, g: float) -> tuple[np.ndarray, ...]:
    """Central controller ``(Â, B̂1, Ĉ1, D̂11)`` of Glover & Doyle (1988), Theorem 3."""
    n, m1, m2, p1, p2 = nm.dims
    A, B1, B2, C1, C2, D11 = nm.A, nm.B1, nm.B2, nm.C1, nm.C2, nm.D11
    X, Y = ric.X, ric.Y
    D12 = np.vstack([np.zeros((p1 - m2, m2)), np.eye(m2)])
    D21 = np.hstack([np.zeros((p2, m1 - p2)), np.eye(p2)])
    B = np.hstack([B1, B2])
    C = np.vstack([C1, C2])
    D1d = np.hstack([D11, D12])
    Dd1 = np.vstack([D11, D21])
    F = -la.solve(ric.R, D1d.T @ C1 + B.T @ X)
    L = -la.solve(ric.Rt.T, (B1 @ Dd1.T + Y @ C.T).T).T
    F12, F2 = F[m1 - p2 : m1], F[m1:]
    L12, L2 = L[:, p1 - m2 : p1], L[:, p1:]
    d1111, d1112, d1121, d1122 = _dblocks(nm)
    g2 = g**2
    Ga = g2 * np.eye(p1 - m2) - d1111 @ d1111.T
    Gb = g2 * np.eye(m1 - p2) - d1111.T @ d1111
    Dh11 = -d1121 @ d1111.T @ la.solve(Ga, d1112) - d1122
    Dh12 = la.cholesky(np.eye(m2) - d1121 @ la.solve(Gb, d1121.T), lower=True)
    Dh21 = la.cholesky(np.eye(p2) - d1112.T @ la.solve(Ga, d1112), lower=False)
    Zi = np.eye(n) - Y @ X / g2
    Bh2 = la.solve(Zi, B2 + L12) @ Dh12
    Ch2 = -Dh21 @ (C2 + F12)
    Bh1 = -la.solve(Zi, L2) + Bh2 @ la.solve(Dh12, Dh11)
    Ch1 = F2 + Dh11 @ la.solve(Dh21, Ch2)
    Ah = A + B @ F + Bh1 @ la.solve(Dh21, Ch2)
    return Ah, Bh1, Ch1, Dh11


def shift_marginal_modes(
    P: GeneralizedPlant, delta: float | None = None
) -> tuple[GeneralizedPlant, tuple[str, ...]]:
    """Move the plant's imaginary-axis poles to ``Re = −δ`` (synthesis plant only).

    The Riccati approach needs ``A − B1 D21⁻¹ C2`` (and the Hamiltonians) free of
    imaginary-axis eigenvalues; a plant pole at 0 that ``w`` cannot reach (the
    chapter-2 plant, the position plant ``T_v/s``) violates it — SB10AD refuses
    such plants (the mode at 0 is not reached by ``w``, so it stays an
    eigenvalue of ``A − B1 D21⁻¹ C2`` and of the ``Y`` Hamiltonian).

    The shift uses the *left* invariant subspace of the marginal eigenvalues:
    with the ordered real Schur form ``Aᵀ = U T Uᵀ`` (marginal block first) and
    ``U1`` its leading columns, ``A' = A − δ U1 U1ᵀ = U (Tᵀ − δ diag(I, 0)) Uᵀ``
    moves exactly those eigenvalues by ``−δ`` and keeps every other one (``Tᵀ``
    stays block triangular).  Because ``U1ᵀ B1 = 0`` for a mode that ``w`` does
    not reach, ``U1`` is also a left invariant subspace of ``A − B1 D21⁻¹ C2``,
    whose marginal eigenvalues move by ``−δ`` as well — the right-subspace
    Schur shift would not guarantee this.  In a mixed-sensitivity plant the
    weights' states do not feed the plant's, so ``U1`` lives in the plant's
    states and the weights are untouched.  Written as ``x̃1' = λ x̃1 + b1 u``
    (the coordinate along ``U1``), the plant's ``1/s`` becomes ``1/(s + δ)``;
    the perturbation has norm ``δ``.

    Parameters
    ----------
    P : GeneralizedPlant
    delta : float, optional
        Shift (rad/s) in :data:`DELTA_RANGE`, default :data:`DEFAULT_DELTA`;
        keep it far below the crossover (e.g. ``1e-4·ωc``) and below the
        lowest weight pole that matters.

    Returns
    -------
    (GeneralizedPlant, notes)
        ``P`` itself and ``()`` when no pole is on the axis.

    Examples
    --------
    >>> from flexjoint.lti import zpk
    >>> from flexjoint.synthesis.plant import mixsyn_plant
    >>> P = mixsyn_plant(zpk(1.0, [], [0.0, -1.0]), zpk(0.5, [-1.0], [-1e-3]), None, 0.5)
    >>> Ps, notes = shift_marginal_modes(P, 1e-4)
    >>> sorted(np.round(np.linalg.eigvals(Ps.P.A).real, 6).tolist())
    [-1.0, -0.001, -0.0001]
    """
    d = DEFAULT_DELTA if delta is None else check_range("delta", delta, *DELTA_RANGE)
    A = np.asarray(P.P.A, dtype=float)
    if A.size == 0:
        return P, ()
    # balance first (LAPACK gees does not): unbalanced, a pole at 0 next to a
    # weight pole at 5e-5 rad/s comes out of the Schur form at ~1e-8
    Ab, (t, _) = la.matrix_balance(A, permute=False, separate=True)
    tol = AXIS_RTOL * max(1.0, float(la.norm(Ab, 1)))
    ev = la.eigvals(Ab)
    count = int(np.sum(np.abs(ev.real) <= tol))
    if count == 0:
        return P, ()
    _, U, k = la.schur(Ab.T, output="real", sort=lambda x, y: abs(x) <= tol)
    if k != count:
        raise SynthesisError(
            "central: cannot separate the imaginary-axis plant poles from nearby stable ones"
        )
    U1 = U[:, :k]
    # A = T Ab T⁻¹ with T = diag(t): shift Ab along its left invariant subspace
    As = A - d * ((t[:, None] * U1) @ (U1.T / t[None, :]))
    Pshift = GeneralizedPlant(
        P=control.ss(As, P.P.B, P.P.C, P.P.D),
        nmeas=P.nmeas,
        ncon=P.ncon,
        z_names=P.z_names,
        G=P.G,
        weights=dict(P.weights),
    )
    poles = ", ".join(f"{complex(p.real, p.imag):.3g}" for p in ev[np.abs(ev.real) <= tol])
    note = (
        f"central: plant pole(s) on the imaginary axis ({poles}) shifted by −δ = {-d:g} rad/s "
        "for synthesis only (Riccati jω-axis assumption); the controller is verified on the "
        "original plant"
    )
    return Pshift, (note,)


def _build(nm: _Normalized, ric: _Ric, g: float, D22: np.ndarray) -> control.StateSpace:
    with warnings.catch_warnings():
        # an ill-conditioned R at a tiny γ (γ_opt = 0 problems) is not an
        # error here: the controller is verified independently afterwards
        warnings.simplefilter("ignore", la.LinAlgWarning)
        Ah, Bh, Ch, Dh = _central(nm, ric, g)
    w0 = nm.w0
    K = control.ss(Ah * w0, Bh @ nm.Ty * np.sqrt(w0), nm.Tu @ Ch * np.sqrt(w0), nm.Tu @ Dh @ nm.Ty)
    if np.any(D22):
        try:
            K = control.feedback(K, control.ss([], [], [], D22), sign=-1)
        except ValueError as exc:  # python-control: I - D22 DK singular
            raise SynthesisError(
                f"central: at γ = {g:.6g} the controller's feed-through cancels the plant's "
                "(I − D22·DK singular: the loop is ill-posed); this happens when the optimum "
                "is approached only with unbounded controller gain (γ_opt → 0, e.g. a biproper "
                "plant with w1 on S alone): add a w2 control weight or a w3 weight on T, or "
                "pass a larger gamma"
            ) from exc
    return ssbal(K)


def central_controller(P: GeneralizedPlant, gamma: float) -> control.StateSpace:
    """Central controller of a *regular* plant at a feasible bound ``gamma``.

    No regularisation or shift is applied (see :func:`solve_central`).

    Parameters
    ----------
    P : GeneralizedPlant
        Regular generalised plant (``D12`` full column rank, ``D21`` full row
        rank, no imaginary-axis zeros in ``P12``/``P21``).
    gamma : float
        H-infinity bound γ (dimensionless, > 0) at which the Glover–Doyle
        Riccati conditions must hold.

    Returns
    -------
    control.StateSpace
        The central controller ``u = K y``, balanced, of the plant's order.

    Raises
    ------
    SynthesisError
        ``gamma`` infeasible (the failed condition is named) or singular ``D12``/``D21``.

    Examples
    --------
    >>> from flexjoint.lti import zpk
    >>> from flexjoint.synthesis.plant import mixsyn_plant
    >>> P = mixsyn_plant(zpk(1.0, [], [-1.0]), zpk(0.5, [-1.0], [-1e-3]), 0.1, 0.5)
    >>> central_controller(P, 1.0).nstates
    2
    """
    nm = _normalize(P)
    g = float(gamma)
    ric, why = _riccati(nm, g)
    if ric is None:
        raise SynthesisError(f"central: γ = {g:.6g} infeasible ({why})")
    return _build(nm, ric, g, P.partition()["D22"])


def _bisect(nm: _Normalized) -> float:
    """Smallest feasible γ to :data:`CENTRAL_GTOL`: doubling from the
    feed-through bound (i) until feasible, then bisection (down to
    :data:`GAMMA_ZERO_RTOL` times the first feasible γ)."""
    lo = _gamma_floor(nm)
    hi = max(2.0 * lo, 1.0)
    why = ""
    for _ in range(GAMMA_DOUBLINGS):
        ric, why = _riccati(nm, hi)
        if ric is not None:
            break
        lo, hi = hi, 2.0 * hi
    else:
        raise SynthesisError(
            f"central: no feasible γ up to {lo:.3g} (last failure: {why}); check that the "
            "plant is stabilisable/detectable and has no imaginary-axis zeros in P12/P21"
        )
    floor = GAMMA_ZERO_RTOL * hi
    while hi - lo > CENTRAL_GTOL * hi and hi > floor:
        mid = 0.5 * (lo + hi)
        if _riccati(nm, mid)[0] is not None:
            hi = mid
        else:
            lo = mid
    return hi


#: A γ_opt = 0 controller is refused when the loop gain ``‖P22 K‖∞`` exceeds this
#: (the optimum is then approached only with unbounded gain, not attained).
ZERO_GAIN_MAX = 1e8


def _check_zero_optimum(P: GeneralizedPlant, K: control.StateSpace, g_opt: float) -> None:
    """Refuse a "γ_opt = 0" controller whose gain is unbounded (infimum not attained).

    ``γ_opt = 0`` is genuine when a finite controller rejects ``w`` exactly
    (python-control's one-state plant).  When the bisection ran down to its floor
    because smaller γ is always feasible with ever larger gain (a biproper,
    minimum-phase plant with ``w1`` on ``S`` alone), the controller at the floor
    has a gain of ~1e15 and its verification is meaningless in double
    precision."""
    from ..lti import hinf_norm

    b = P.partition()
    P22 = control.ss(b["A"], b["B2"], b["C2"], b["D22"])
    try:
        gain = float(hinf_norm(control.series(K, P22)).value)
    except (FlexjointError, ValueError, np.linalg.LinAlgError):
        gain = float("inf")
    if not gain <= ZERO_GAIN_MAX:
        raise SynthesisError(
            f"central: γ_opt → 0 (bisection floor {g_opt:.3g}) is approached only with unbounded "
            f"controller gain (loop gain {gain:.3g}): the problem has no attained optimum, e.g. a "
            "biproper minimum-phase plant with w1 on S alone; add a w2 control weight or a w3 "
            "weight on T, or pass gamma="
        )


def solve_central(
    P: GeneralizedPlant,
    *,
    relax: float = 1.02,
    epsilon: float | None = None,
    gamma: float | None = None,
    delta: float | None = None,
) -> SolverSolution:
    """Central H-infinity controller by γ-bisection on the Glover–Doyle conditions.

    Parameters
    ----------
    P : GeneralizedPlant
    relax : float
        Controller computed at ``relax·γ_opt`` (near-optimal central
        controllers are badly conditioned: ``I − γ⁻²YX`` becomes singular).
    epsilon : float, optional
        ε of :func:`.riccati.regularize` for singular ``D12``/``D21``.
    gamma : float, optional
        User bound: no bisection; controller at ``gamma``.
    delta : float, optional
        Shift of imaginary-axis plant poles, see :func:`shift_marginal_modes`.

    Returns
    -------
    SolverSolution
        ``synthesis_plant`` is the plant the Riccati equations were solved for
        (after ε regularisation and δ shift).

    Raises
    ------
    SynthesisError
        Infeasible γ bound or no feasible γ.
    InputError
        ``epsilon`` or ``delta`` out of range.

    Examples
    --------
    >>> from flexjoint.lti import zpk
    >>> from flexjoint.synthesis.plant import mixsyn_plant
    >>> P = mixsyn_plant(zpk(1.0, [], [-1.0]), zpk(0.5, [-1.0], [-1e-3]), None, 0.5)
    >>> sol = solve_central(P)
    >>> bool(0.4 < sol.gamma_opt < 1.0), sol.controller.nstates
    (True, 2)
    """
    Pr, notes = regularize(P, epsilon)
    notes = tuple(n.replace("Riccati solver", "central Riccati solver") for n in notes)
    Ps, shift_notes = shift_marginal_modes(Pr, delta)
    notes = (*notes, *shift_notes)
    t0 = time.perf_counter()
    nm = _normalize(Ps)
    if gamma is None:
        g_opt = _bisect(nm)
        g_des = g_opt * float(relax)
    else:
        g_opt = g_des = float(gamma)
    ric, why = _riccati(nm, g_des)
    if ric is None:
        raise SynthesisError(f"central Riccati: γ = {g_des:.6g} infeasible ({why})")
    K = _build(nm, ric, g_des, Ps.partition()["D22"])
    if gamma is None and g_opt <= 2.0 * GAMMA_ZERO_RTOL * max(1.0, _gamma_floor(nm)):
        _check_zero_optimum(P, K, g_opt)
    solver_time = time.perf_counter() - t0
    if gamma is None:
        what = (
            f"central: γ_opt = {g_opt:.6g} (Riccati bisection, rtol {CENTRAL_GTOL:g}), "
            f"controller at {g_des:.6g}"
        )
    else:
        what = f"central: controller at the given bound γ = {g_des:.6g} (no bisection)"
    notes = (*notes, what)
    return SolverSolution(
        controller=K,
        gamma_opt=g_opt,
        gamma_design=g_des,
        solver_time=solver_time,
        synthesis_plant=Ps,
        notes=notes,
    )
