"""Independent verification of an H-infinity controller.

The closed loop ``Tzw = Fl(P, K)`` is formed in state space with the explicit
lower-LFT formulas (controller ``u = K y``, ``D22`` allowed), internal stability
is read from the eigenvalues of its A-matrix (hidden modes count), and ``‖Tzw‖∞``
is re-measured with :func:`flexjoint.lti.hinf_norm` (python-control's SciPy
Hamiltonian method plus a frequency grid), which shares no code with any solver.
"""

from __future__ import annotations

from dataclasses import dataclass

import control
import numpy as np
import scipy.linalg as la

from ..errors import InputError, SynthesisError
from ..lti import STABILITY_MARGIN, hinf_norm, sigma_max
from .plant import GeneralizedPlant

__all__ = ["DOUBT_RTOL", "NORM_RTOL", "Verification", "closed_loop", "stability_verdict", "verify"]

#: Relative tolerance of the norm check: passed iff ``‖Tzw‖∞ ≤ (1 + NORM_RTOL)·γ``.
#: It covers the norm computation's own accuracy (1e-8) and solver round-off.
NORM_RTOL = 1e-5
#: A closed-loop pole within ``DOUBT_RTOL·max(1, ‖Acl‖₁)`` of the imaginary axis
#: (balanced ``Acl``) puts the eigenvalue verdict in doubt: it is then confirmed
#: by a Lyapunov test (:func:`stability_verdict`).
DOUBT_RTOL = 1e-7
#: Factor ``c`` of the eigenvalue error bound ``κ·c·n·u·‖A‖`` (backward error of
#: the QR algorithm, with room).
EIG_ERR_FACTOR = 10.0
#: ``Tzw`` counts as identically zero when ``D`` and every Markov parameter
#: ``C Aᵏ B`` (k < n) are below this fraction of ``‖C‖ max(1, ‖A‖)ᵏ ‖B‖``.
ZERO_RTOL = 1e-12


@dataclass(frozen=True, eq=False)
class Verification:
    """Outcome of :func:`verify`.

    Attributes
    ----------
    hinf_norm : float
        Re-measured ``‖Tzw‖∞`` (``inf`` if the loop is unstable).
    peak_frequency : float
        Frequency (rad/s) of the peak singular value (0 for ``Tzw ≡ 0``).
    stable : bool
        Closed loop internally stable.
    closed_loop_poles : numpy.ndarray
        Eigenvalues of the closed-loop A-matrix.
    gamma_bound : float
        The bound that was checked.
    passed : bool
        ``stable and hinf_norm <= (1 + NORM_RTOL) * gamma_bound``.
    message : str
        One-line human-readable verdict.
    stability_method : str
        How ``stable`` was decided: the eigenvalues alone (every pole clear of
        the axis) or, for a pole within the doubt band, the eigenvalues and a
        Lyapunov test that must agree (see :func:`stability_verdict`).
    axis_distance : float
        ``−max Re λ`` of the closed loop (rad/s): the margin to the axis.
    """

    hinf_norm: float
    peak_frequency: float
    stable: bool
    closed_loop_poles: np.ndarray
    gamma_bound: float
    passed: bool
    message: str
    stability_method: str = "eigenvalues"
    axis_distance: float = float("nan")


#: Digits of the extended-precision stability decision.
MP_DPS = 50
#: A pole whose normwise round-off sensitivity ``κ·u·‖A‖`` exceeds this multiple
#: of its distance to the axis is refused as not robustly stable (see
#: :func:`stability_verdict`).
FRAGILE_RATIO = 100.0


def _extended_verdict(
    A: np.ndarray, ev: np.ndarray, undecided: list[int], err: float
) -> tuple[bool, str]:
    """Decide poles whose sign double precision cannot, in ``MP_DPS`` digits."""
    import mpmath

    k = undecided[0]
    head = (
        f"pole within {DOUBT_RTOL:g}·‖A‖ of the axis: Re λ = {ev[k].real:.3g} has a "
        f"double-precision error bound {err:.2g}, so"
    )
    others = np.delete(ev, k)
    with mpmath.workdps(MP_DPS):
        M = mpmath.matrix(A.tolist())
        single_real = len(undecided) == 1 and ev[k].imag == 0.0
        if single_real and np.all(others.real < -STABILITY_MARGIN * (1.0 + np.abs(others))):
            # the other poles are certainly stable: conjugate pairs contribute > 0
            # to det A, real ones < 0, so the sign of det A gives that of λ
            neg = int(np.sum(others.imag == 0.0))
            ok = bool(mpmath.sign(mpmath.det(M)) * (-1) ** neg < 0)
            return ok, f"{head} its sign was taken from det A in {MP_DPS}-digit arithmetic"
        E = mpmath.eig(M, left=False, right=False)
        ok = bool(all(mpmath.re(e) < 0 for e in E))
        return ok, f"{head} the eigenvalues were recomputed in {MP_DPS}-digit arithmetic"


def stability_verdict(A: np.ndarray) -> tuple[bool, str]:
    """Internal stability of ``ẋ = A x`` decided robustly near the imaginary axis.

    The eigenvalues of the balanced ``A`` decide when every pole is clear of
    the axis by more than :data:`DOUBT_RTOL` (scaled by ``‖A‖₁``).  A pole
    inside that band gets a second test: a first-order error bound on its
    computed real part, ``κ(λ)·c·n·u·‖A‖₁`` (``κ = 1/|yᴴx|`` the eigenvalue
    condition number from the left and right eigenvectors, ``u`` the unit
    round-off, ``c`` = :data:`EIG_ERR_FACTOR`; the QR algorithm is backward
    stable).  If the pole's distance to the axis exceeds that bound its sign is
    certain.  If not, the sign is decided in :data:`MP_DPS`-digit arithmetic
    (mpmath) on the same matrix: for a single doubtful *real* pole from the
    sign of ``det A`` (LU in extended precision; the other poles' signs are
    certain), otherwise from the eigenvalues computed in extended precision.
    The method string says which was used.  A pole closer to the axis than
    ``u·|y|ᴴ|A||x|/|yᴴx|`` (how far it can move when every entry of ``A`` is
    rounded once, as in forming the loop: the componentwise condition number)
    has its sign set by round-off, and so has one closer than
    ``κ(λ)·u·‖A‖₁ / FRAGILE_RATIO`` (a normwise perturbation of one rounding,
    as a different realisation or formula of the same loop makes, moves it
    :data:`FRAGILE_RATIO` times further than the axis is): the verdict is then
    *not stable* (not robustly stable), whatever either precision says.

    Parameters
    ----------
    A : numpy.ndarray
        Closed-loop state matrix.

    Returns
    -------
    (bool, str)
        The verdict and the method used (one phrase).

    Examples
    --------
    >>> ok, how = stability_verdict(np.array([[-1e-9, 1.0], [0.0, -2.0]]))
    >>> ok, how.split(":")[0]
    (True, 'pole within 1e-07·‖A‖ of the axis')
    >>> stability_verdict(np.array([[1e-12, 0.0], [0.0, -1.0]]))[0]
    False
    """
    A = np.asarray(A, dtype=float)
    if A.size == 0:
        return True, "eigenvalues (no states)"
    Ab, _ = la.matrix_balance(A, permute=False)
    ev, W, V = la.eig(Ab, left=True, right=True)
    na = max(float(la.norm(Ab, 1)), 1e-300)
    band = DOUBT_RTOL * max(1.0, na)
    by_eig = bool(np.all(ev.real < -STABILITY_MARGIN * (1.0 + np.abs(ev))))
    doubt = np.flatnonzero(np.abs(ev.real) <= band)
    if doubt.size == 0:
        return by_eig, "eigenvalues (every pole clear of the axis)"
    n = A.shape[0]
    worst, worst_err = None, 0.0
    undecided: list[int] = []
    for k in doubt:
        x, y = V[:, k], W[:, k]
        c = abs(np.vdot(y, x)) / max(float(la.norm(x) * la.norm(y)), 1e-300)
        kappa = 1.0 / max(c, 1e-300)
        err = kappa * EIG_ERR_FACTOR * n * np.finfo(float).eps * na
        if worst is None or abs(ev[k].real) - err < abs(ev[worst].real) - worst_err:
            worst, worst_err = k, err
        if abs(ev[k].real) <= err:
            undecided.append(int(k))
        # the pole moves by up to u·|y|ᴴ|A||x|/|yᴴx| when each entry of A is
        # rounded once (relative round-off of every entry, as in forming the loop;
        # the componentwise condition number): closer to the axis than that, its
        # sign is set by round-off, and no precision of the eigensolver helps
        sens = (
            np.finfo(float).eps
            * float(np.abs(y) @ np.abs(Ab) @ np.abs(x))
            / max(abs(np.vdot(y, x)), 1e-300)
        )
        # ... and by up to κ·u·‖A‖ under a perturbation of one rounding of ‖A‖ in
        # norm (round-off of a different realisation or formula): far beyond the
        # distance, the sign depends on how the loop was formed
        sens = max(sens, kappa * np.finfo(float).eps * na / FRAGILE_RATIO)
        if abs(ev[k].real) <= sens:
            return False, (
                f"pole within {DOUBT_RTOL:g}·‖A‖ of the axis: Re λ = {ev[k].real:.3g} moves by "
                f"up to {sens:.2g} when each matrix entry is rounded once, so its sign is set "
                "by round-off: not robustly stable"
            )
    if undecided:
        return _extended_verdict(A, ev, undecided, worst_err)
    return by_eig, (
        f"pole within {DOUBT_RTOL:g}·‖A‖ of the axis: eigenvalues with condition-number "
        f"error bounds (Re λ = {ev[worst].real:.3g} ± {worst_err:.2g})"
    )


def closed_loop(P: GeneralizedPlant, K: control.StateSpace) -> control.StateSpace:
    """Lower LFT ``Fl(P, K)`` with ``u = K y``, from explicit formulas.

    With ``E = (I − D22 DK)⁻¹`` and ``F = (I − DK D22)⁻¹``::

        Acl = [[A + B2 DK E C2, B2 F CK], [BK E C2, AK + BK E D22 CK]]
        Bcl = [[B1 + B2 DK E D21], [BK E D21]]
        Ccl = [C1 + D12 DK E C2, D12 F CK],   Dcl = D11 + D12 DK E D21

    Parameters
    ----------
    P : GeneralizedPlant
        Generalised plant with inputs ``[w; u]`` and outputs ``[z; y]``.
    K : control.StateSpace or control.LTI
        Controller with ``P.nmeas`` inputs and ``P.ncon`` outputs (any LTI
        convertible by ``control.ss``).

    Returns
    -------
    control.StateSpace
        The closed loop from ``w`` to ``z``, states ``[x; xK]``.

    Raises
    ------
    InputError
        ``K`` has the wrong number of inputs or outputs.
    SynthesisError
        The interconnection is ill-posed (``I − D22 DK`` singular).

    Examples
    --------
    >>> P = GeneralizedPlant.from_ss(control.ss([[-1.0]], [[1.0, 1.0]], [[1.0], [1.0]],
    ...                                         [[0.0, 0.0], [0.0, 0.0]]), nmeas=1, ncon=1)
    >>> T = closed_loop(P, control.ss([], [], [], [[-1.0]]))
    >>> float(T.A[0, 0])
    -2.0
    """
    K = control.ss(K)
    if K.ninputs != P.nmeas or K.noutputs != P.ncon:
        raise InputError(
            "K",
            f"must have {P.nmeas} input(s) and {P.ncon} output(s), got "
            f"{K.ninputs} and {K.noutputs}",
        )
    b = P.partition()
    A, B1, B2, C1, C2 = b["A"], b["B1"], b["B2"], b["C1"], b["C2"]
    D11, D12, D21, D22 = b["D11"], b["D12"], b["D21"], b["D22"]
    AK, BK, CK, DK = (np.asarray(M, dtype=float) for M in (K.A, K.B, K.C, K.D))
    nk = AK.shape[0]
    BK = BK.reshape(nk, P.nmeas)
    CK = CK.reshape(P.ncon, nk)
    Iy, Iu = np.eye(P.nmeas), np.eye(P.ncon)
    try:
        E = la.solve(Iy - D22 @ DK, Iy)
        F = la.solve(Iu - DK @ D22, Iu)
    except la.LinAlgError as exc:
        raise SynthesisError("closed loop is ill-posed: I - D22 DK is singular") from exc
    Acl = np.block([[A + B2 @ DK @ E @ C2, B2 @ F @ CK], [BK @ E @ C2, AK + BK @ E @ D22 @ CK]])
    Bcl = np.vstack([B1 + B2 @ DK @ E @ D21, BK @ E @ D21])
    Ccl = np.hstack([C1 + D12 @ DK @ E @ C2, D12 @ F @ CK])
    Dcl = D11 + D12 @ DK @ E @ D21
    return control.ss(Acl, Bcl, Ccl, Dcl)


def _square(T: control.StateSpace) -> control.StateSpace:
    """Pad ``T`` with zero inputs or outputs to a square system (same H∞ norm).

    python-control 0.10.2's SciPy Hamiltonian norm builds ``γ²I − DᵀD`` with an
    identity of the *output* size, so it fails on non-square systems."""
    p, m = T.noutputs, T.ninputs
    if p == m:
        return T
    A, B, C, D = (np.asarray(M, dtype=float) for M in (T.A, T.B, T.C, T.D))
    n = A.shape[0]
    if p > m:
        B = np.hstack([B, np.zeros((n, p - m))])
        D = np.hstack([D, np.zeros((p, p - m))])
    else:
        C = np.vstack([C, np.zeros((m - p, n))])
        D = np.vstack([D, np.zeros((m - p, m))])
    return control.ss(A, B, C, D)


#: Poles with damping ``|Re λ|/|λ|`` below this get a local frequency scan ...
LIGHT_DAMPING = 1e-2
#: ... of this many points over ``|λ|·[1/10, 10]`` plus ``Im λ ± k·|Re λ|``.
LOCAL_POINTS = 41


def _near_pole_peak(T: control.StateSpace, poles: np.ndarray) -> tuple[float, float]:
    """Largest ``σ̄(T(jω))`` on a local scan around lightly damped and slow poles.

    A global grid can step over the narrow peak of a pole at ``−7e-6 ± 263j``
    (an undamped plant mode) or the low-frequency bump next to a pole at
    ``−1e-5``; scanning around each such pole closes that gap."""
    ws: list[float] = []
    for lam in poles:
        r = abs(lam)
        if r == 0 or abs(lam.real) > LIGHT_DAMPING * r:
            continue
        ws.extend(r * np.geomspace(0.1, 10.0, LOCAL_POINTS))
        if lam.imag > 0:
            ws.extend(lam.imag + abs(lam.real) * np.linspace(-4.0, 4.0, 17))
    ws = [w for w in ws if w > 0]
    if not ws:
        return 0.0, float("nan")
    try:
        return _grid_peak(T, np.asarray(ws))
    except np.linalg.LinAlgError:
        return 0.0, float("nan")


def _grid_peak(T: control.StateSpace, w: np.ndarray) -> tuple[float, float]:
    """Largest ``σ̄(T(jω))`` over the frequencies ``w`` and where (non-finite values skipped)."""
    sv = sigma_max(T, w)
    sv = np.where(np.isfinite(sv), sv, 0.0)
    k = int(np.argmax(sv))
    return float(sv[k]), float(w[k])


def _is_zero(T: control.StateSpace) -> bool:
    """``Tzw ≡ 0`` (perfect rejection, ``γ_opt = 0``), from its Markov parameters.

    The Hamiltonian norm computation divides by the norm it is testing and
    returns NaN for such a loop, so it is recognised before."""
    A, B, C, D = (np.asarray(M, dtype=float) for M in (T.A, T.B, T.C, T.D))
    if np.any(D):
        return False
    if A.shape[0] == 0:
        return True
    na, nb, nc = (max(float(la.norm(M, 2)), 1e-300) for M in (A, B, C))
    X = B
    for k in range(A.shape[0]):
        if float(la.norm(C @ X, 2)) > ZERO_RTOL * nc * nb * max(1.0, na) ** k:
            return False
        X = A @ X
    return True


def _zero_loop_norm(T: control.StateSpace) -> tuple[float, float]:
    """The norm of a loop that :func:`_is_zero` calls zero: measured, not assumed.

    A loop can be zero to :data:`ZERO_RTOL` relative to ``‖C‖ ‖B‖`` and still
    have a norm of 1e-13 (a controller gain of 1e17 on a biproper plant makes
    ``S`` that small), and reporting 0 would be a bound below the true norm.
    The Hamiltonian norm is used where it returns a finite value; where it
    cannot (it divides by the norm it tests), the largest singular value on a
    grid over the poles' decades and at every pole's frequency stands in
    (exactly 0 for an exactly zero loop)."""
    try:
        h = hinf_norm(_square(T))
        if np.isfinite(h.value) and h.value >= 0:
            return float(h.value), float(h.peak_frequency)
    except (ValueError, ArithmeticError, np.linalg.LinAlgError):
        pass
    ev = la.eigvals(np.asarray(T.A, dtype=float)) if T.nstates else np.array([])
    mags = np.abs(ev)
    mags = mags[mags > 0]
    lo, hi = (mags.min(), mags.max()) if mags.size else (1.0, 1.0)
    w = np.unique(np.concatenate([np.geomspace(lo / 100, hi * 100, 400), mags]))
    return _grid_peak(T, w)


def verify(P: GeneralizedPlant, K: control.StateSpace, gamma_bound: float) -> Verification:
    """Check internal stability and ``‖Fl(P, K)‖∞ ≤ gamma_bound`` independently.

    Parameters
    ----------
    P : GeneralizedPlant
    K : control.StateSpace
        Controller with ``u = K y``.
    gamma_bound : float
        Bound to check (within :data:`NORM_RTOL`).

    Returns
    -------
    Verification

    Examples
    --------
    >>> P = GeneralizedPlant.from_ss(control.ss([[-1.0]], [[1.0, 1.0]], [[1.0], [1.0]],
    ...                                         [[0.0, 0.0], [0.0, 0.0]]), nmeas=1, ncon=1)
    >>> v = verify(P, control.ss([], [], [], [[-1.0]]), 0.6)
    >>> v.stable, round(v.hinf_norm, 6), v.passed
    (True, 0.5, True)
    """
    g = float(gamma_bound)
    if not np.isfinite(g) or g <= 0:
        raise InputError("gamma_bound", f"must be a finite number > 0, got {gamma_bound!r}")
    T = closed_loop(P, K)
    poles = la.eigvals(T.A) if T.nstates else np.array([], dtype=complex)
    stable, how = stability_verdict(np.asarray(T.A, dtype=float))
    if stable and _is_zero(T):
        nrm, wpk = _zero_loop_norm(T)
    elif stable:
        h = hinf_norm(_square(T))
        nrm, wpk = h.value, h.peak_frequency
        loc, wloc = _near_pole_peak(T, poles)
        if loc > nrm:
            nrm, wpk = loc, wloc
    else:
        nrm, wpk = float("inf"), float("nan")
    passed = bool(stable and nrm <= (1.0 + NORM_RTOL) * g)
    if not stable:
        worst = poles[np.argmax(poles.real)]
        msg = f"closed loop NOT internally stable (pole at {worst:.4g}; {how})"
    elif passed:
        msg = f"stable; ‖Tzw‖∞ = {nrm:.6g} ≤ bound {g:.6g} (peak at {wpk:.4g} rad/s)"
    else:
        msg = f"stable but ‖Tzw‖∞ = {nrm:.6g} > bound {g:.6g} (peak at {wpk:.4g} rad/s)"
    return Verification(
        hinf_norm=float(nrm),
        peak_frequency=float(wpk),
        stable=bool(stable),
        closed_loop_poles=poles,
        gamma_bound=g,
        passed=passed,
        message=msg,
        stability_method=how,
        axis_distance=float(-np.max(poles.real)) if poles.size else float("inf"),
    )
