"""Generalised plants for H-infinity synthesis (mixed sensitivity (1.26), docs/method.md#synthesis).

Weights are positional as in python-control's ``control.mixsyn(g, w1, w2, w3)``
and MATLAB's ``mixsyn(G, W1, W2, W3)``: ``w1`` on ``S``, ``w2`` on ``K S``,
``w3`` on ``T``.  The study writes the problem as ``‖[W1 S; W2 T; W3 K S]‖∞``
(1.8–1.9), so its ``W2`` (on ``T``) goes to the ``w3`` slot here and its ``W3``
(on ``K S``) to the ``w2`` slot; ``docs/method.md`` (section "Weight naming")
gives the full mapping.  :func:`mixsyn_plant` builds
the generalised plant ``M`` of (1.26) in state space with the ``augw``
structure, outputs in python-control's order::

    z1 = w1 (w - G u)        (weighted error  -> w1 S w)
    z2 = w2 u                (weighted effort -> w2 K S w, optional)
    z3 = w3 G u              (weighted output -> w3 T w, optional)
    y  = w - G u             (measured error, controller u = K y)

The weights must be proper and stable: an unstable weight mode is driven by the
loop but never fed back to ``y``, so no controller can stabilise it.  The study
therefore replaces its ``W1`` (pole at 0) by ``W1mod = W1 s/(s+λ)`` and its
improper ``W2 = (s+a)²/Tp0`` by ``W2mod = 1/Tp0`` (1.27–1.28).  :func:`pd_weight`
puts PD factors back (Matlab's ``sderiv`` step) with one fast pole per factor,
which is what keeps the weighted channel proper.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import control
import numpy as np

from ..errors import InputError, check_positive
from ..lti import as_ss, is_stable, ssbal

__all__ = ["PD_POLE_RATIO", "GeneralizedPlant", "mixsyn_plant", "pd_weight"]

#: A fast pole of :func:`pd_weight` must lie more than this factor above every
#: PD zero, so it does not distort the weight inside the bandwidth.
PD_POLE_RATIO = 10.0


@dataclass(frozen=True, eq=False)
class GeneralizedPlant:
    """A generalised plant ``P`` with inputs ``[w; u]`` and outputs ``[z; y]``.

    Attributes
    ----------
    P : control.StateSpace
        The realisation; the last ``ncon`` inputs are controls ``u`` and the
        last ``nmeas`` outputs are measurements ``y``.
    nmeas, ncon : int
        Numbers of measurements and controls.
    z_names : tuple of str
        Names of the performance outputs, e.g. ``("w1 S", "w3 T")``.
    G : control.LTI or None
        The plant the weights were wrapped around (``None`` for a raw plant).
    weights : dict
        Weight name -> LTI object actually used (e.g. ``{"w1": ..., "w3": ...}``).

    Examples
    --------
    >>> P = GeneralizedPlant.from_ss(control.ss([[-1.0]], [[1.0, 1.0]], [[1.0], [1.0]],
    ...                                         [[0.0, 1.0], [1.0, 0.0]]), nmeas=1, ncon=1)
    >>> P.nw, P.nz, P.nstates
    (1, 1, 1)
    """

    P: control.StateSpace
    nmeas: int
    ncon: int
    z_names: tuple[str, ...]
    G: Any = None
    weights: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        P = self.P
        if not isinstance(P, control.StateSpace):
            raise InputError("P", f"must be a control.StateSpace, got {type(P).__name__}")
        if P.isdtime(strict=True):
            raise InputError("P", "must be a continuous-time system")
        if not 1 <= self.ncon < P.ninputs:
            raise InputError("ncon", f"must lie in [1, {P.ninputs - 1}], got {self.ncon}")
        if not 1 <= self.nmeas < P.noutputs:
            raise InputError("nmeas", f"must lie in [1, {P.noutputs - 1}], got {self.nmeas}")
        if len(self.z_names) != P.noutputs - self.nmeas:
            raise InputError(
                "z_names", f"needs {P.noutputs - self.nmeas} names, got {len(self.z_names)}"
            )

    @classmethod
    def from_ss(
        cls, P: control.StateSpace, nmeas: int, ncon: int, z_names: tuple[str, ...] | None = None
    ) -> GeneralizedPlant:
        """Wrap a raw state-space generalised plant (no weights recorded)."""
        P = control.ss(P)
        nz = P.noutputs - nmeas
        names = tuple(z_names) if z_names is not None else tuple(f"z{i + 1}" for i in range(nz))
        return cls(P=P, nmeas=int(nmeas), ncon=int(ncon), z_names=names)

    @property
    def nstates(self) -> int:
        """Number of states of ``P``."""
        return self.P.nstates

    @property
    def nw(self) -> int:
        """Number of exogenous inputs ``w``."""
        return self.P.ninputs - self.ncon

    @property
    def nz(self) -> int:
        """Number of performance outputs ``z``."""
        return self.P.noutputs - self.nmeas

    def partition(self) -> dict[str, np.ndarray]:
        """Blocks ``A, B1, B2, C1, C2, D11, D12, D21, D22`` as a dict."""
        P, nw, nz = self.P, self.nw, self.nz
        A, B, C, D = (np.asarray(M, dtype=float) for M in (P.A, P.B, P.C, P.D))
        return {
            "A": A,
            "B1": B[:, :nw],
            "B2": B[:, nw:],
            "C1": C[:nz, :],
            "C2": C[nz:, :],
            "D11": D[:nz, :nw],
            "D12": D[:nz, nw:],
            "D21": D[nz:, :nw],
            "D22": D[nz:, nw:],
        }


def _degrees(tf: control.TransferFunction) -> tuple[int, int]:
    num = np.trim_zeros(np.atleast_1d(np.squeeze(tf.num[0][0])), "f")
    den = np.trim_zeros(np.atleast_1d(np.squeeze(tf.den[0][0])), "f")
    return max(num.size - 1, 0), max(den.size - 1, 0)


def _weight_ss(name: str, W: Any) -> control.StateSpace:
    """Validate a SISO weight and return a balanced minimal realisation."""
    if isinstance(W, bool):
        raise InputError(name, f"must be an LTI weight or a number, got {W!r}")
    if isinstance(W, (int, float, np.floating, np.integer)):
        g = float(W)
        if not np.isfinite(g) or g == 0.0:
            raise InputError(name, f"a constant weight must be finite and non-zero, got {g}")
        return control.ss([], [], [], [[g]])
    if not isinstance(W, (control.TransferFunction, control.StateSpace)):
        raise InputError(name, f"must be a TransferFunction, StateSpace or number, got {W!r}")
    if W.ninputs != 1 or W.noutputs != 1:
        raise InputError(name, f"must be SISO, got {W.noutputs}x{W.ninputs}")
    if W.isdtime(strict=True):
        raise InputError(name, "must be a continuous-time weight")
    if isinstance(W, control.TransferFunction):
        nd, dd = _degrees(W)
        if nd > dd:
            raise InputError(
                name,
                f"improper weight (numerator degree {nd} > denominator degree {dd}); "
                "make it proper, e.g. with pd_weight(..., fast_pole=...) (docs/method.md#w1mod)",
            )
    ss = as_ss(W)
    if not np.any(ss.D) and (ss.nstates == 0 or not np.any(ss.C) or not np.any(ss.B)):
        raise InputError(name, "is identically zero; drop the weight (None) instead")
    if ss.nstates and not is_stable(ss):
        p = np.linalg.eigvals(ss.A)
        worst = p[np.argmax(p.real)]
        raise InputError(
            name,
            f"weight pole at {worst:.4g} is not in the open left half-plane; no controller can "
            "stabilise a weight mode (use W1mod = W1·s/(s+λ) of (1.27))",
        )
    return ss


def _check_hidden_unstable_modes(G: control.StateSpace) -> None:
    """Refuse a realisation with a right-half-plane mode that ``u`` cannot reach
    or ``y`` cannot see (PBH test): no controller stabilises it, and the minimal
    realisation made next would silently drop it.  Hidden modes on the axis (the
    rigid-body position of a velocity model) are dropped as before."""
    A = np.asarray(G.A, dtype=float)
    n = A.shape[0]
    if n == 0 or not np.all(np.isfinite(A)):
        return  # as_ss reports non-finite data
    B = np.asarray(G.B, dtype=float)
    C = np.asarray(G.C, dtype=float)
    scale = max(1.0, float(np.linalg.norm(A, 1)))
    tol = 1e-9 * scale
    for lam in np.linalg.eigvals(A):
        if lam.real <= 1e-9 * (1.0 + abs(lam)):
            continue
        M = A - lam * np.eye(n)
        for what, X in (
            ("uncontrollable from u", np.hstack([M, B])),
            ("unobservable from y", np.vstack([M, C])),
        ):
            sv = np.linalg.svd(X, compute_uv=False)
            if sv[-1] <= tol * max(1.0, float(np.linalg.norm(X, 2))):
                raise InputError(
                    "G",
                    f"the realisation has a mode at {lam:.4g} (in the right half-plane) "
                    f"that is {what}: no controller can stabilise it",
                )


def _static(D: np.ndarray) -> control.StateSpace:
    return control.ss(np.zeros((0, 0)), np.zeros((0, D.shape[1])), np.zeros((D.shape[0], 0)), D)


def mixsyn_plant(G: Any, w1: Any, w2: Any = None, w3: Any = None) -> GeneralizedPlant:
    """Mixed-sensitivity generalised plant for ``z = [w1 S; w2 K S; w3 T] w``.

    The weights are positional exactly as in python-control's
    ``control.augw(g, w1, w2, w3)`` / ``control.mixsyn``: ``w1`` weights the
    sensitivity ``S``, ``w2`` the control effort ``K S`` and ``w3`` the
    complementary sensitivity ``T``.  The study's ``W2`` (on ``T``, e.g.
    ``W2mod = 1/Tp0``) is therefore passed as ``w3``:
    ``mixsyn_plant(G, W1mod, None, W2mod)``; see ``docs/method.md``, section
    "Weight naming".

    Parameters
    ----------
    G : control.TransferFunction or control.StateSpace
        SISO plant (may have poles on or right of the imaginary axis, as long as
        a minimal realisation is used; it is made minimal here).
    w1 : LTI or float
        Proper, stable weight on ``S`` (e.g. the study's ``W1mod``).
    w2 : LTI or float, optional
        Proper, stable weight on ``K S`` (control effort).  Without it ``D12``
        is rank deficient (a *singular* problem), which the LMI solver handles
        directly.
    w3 : LTI or float, optional
        Proper, stable weight on ``T`` (e.g. the study's ``W2mod = 1/Tp0``).

    Returns
    -------
    GeneralizedPlant
        Inputs ``[w, u]``, outputs ``[z1, (z2), (z3), y]`` named
        ``"w1 S"``, ``"w2 KS"``, ``"w3 T"``, states ordered ``[G, w1, w2, w3]``
        and balanced with :func:`flexjoint.lti.ssbal`.

    Raises
    ------
    InputError
        A weight that is improper, unstable, MIMO, or zero; a non-SISO plant.

    Examples
    --------
    >>> from flexjoint.lti import zpk
    >>> P = mixsyn_plant(zpk(1.0, [], [-1.0]), zpk(0.5, [-1.0], [-1e-3]), None, 0.5)
    >>> P.z_names, P.nstates, P.P.ninputs, P.P.noutputs
    (('w1 S', 'w3 T'), 2, 2, 3)
    """
    if not isinstance(G, (control.TransferFunction, control.StateSpace)):
        raise InputError("G", f"must be a TransferFunction or StateSpace, got {G!r}")
    if G.ninputs != 1 or G.noutputs != 1:
        raise InputError("G", f"must be SISO, got {G.noutputs}x{G.ninputs}")
    if G.isdtime(strict=True):
        raise InputError("G", "must be a continuous-time plant")
    if isinstance(G, control.TransferFunction):
        nd, dd = _degrees(G)
        if nd > dd:
            raise InputError("G", f"improper plant (numerator degree {nd} > denominator {dd})")
    if isinstance(G, control.StateSpace):
        _check_hidden_unstable_modes(G)
    Gs = as_ss(G)
    weights: dict[str, Any] = {}
    ws = []
    names = []
    for name, W, label in (("w1", w1, "w1 S"), ("w2", w2, "w2 KS"), ("w3", w3, "w3 T")):
        if W is None and name != "w1":
            continue
        weights[name] = W
        ws.append((name, _weight_ss(name, W)))
        names.append(label)

    ng = Gs.nstates
    Ag, Bg, Cg, Dg = (np.asarray(M, dtype=float) for M in (Gs.A, Gs.B, Gs.C, Gs.D))
    nws = [w.nstates for _, w in ws]
    n = ng + sum(nws)
    nz = len(ws)
    A = np.zeros((n, n))
    B = np.zeros((n, 2))  # inputs [w, u]
    C = np.zeros((nz + 1, n))
    D = np.zeros((nz + 1, 2))
    A[:ng, :ng] = Ag
    B[:ng, 1:] = Bg
    # signals as rows over [x; w; u]: e = w - G u, Gu = Cg xg + Dg u, u
    e_x = np.zeros((1, n))
    e_x[:, :ng] = -Cg
    e_wu = np.array([[1.0, -Dg[0, 0]]])
    gu_x = -e_x
    gu_wu = np.array([[0.0, Dg[0, 0]]])
    u_x = np.zeros((1, n))
    u_wu = np.array([[0.0, 1.0]])
    drive = {"w1": (e_x, e_wu), "w2": (u_x, u_wu), "w3": (gu_x, gu_wu)}
    off = ng
    for k, ((name, Wk), nk) in enumerate(zip(ws, nws, strict=True)):
        sx, swu = drive[name]
        Aw, Bw, Cw, Dw = (np.asarray(M, dtype=float) for M in (Wk.A, Wk.B, Wk.C, Wk.D))
        sl = slice(off, off + nk)
        if nk:
            A[sl, sl] = Aw
            A[sl, :] += Bw @ sx
            B[sl, :] = Bw @ swu
            C[k, sl] = Cw[0]
        C[k, :] += (Dw @ sx)[0]
        D[k, :] = (Dw @ swu)[0]
        off += nk
    C[nz, :] = e_x[0]
    D[nz, :] = e_wu[0]
    P = ssbal(control.ss(A, B, C, D))
    return GeneralizedPlant(P=P, nmeas=1, ncon=1, z_names=tuple(names), G=G, weights=weights)


def pd_weight(w2mod: Any, pd_zeros: Any, fast_pole: float) -> control.TransferFunction:
    """Put PD factors back on a weight, kept proper by fast poles (``sderiv``).

    Returns ``w2mod · prod(s/z_i + 1) / (s/fast_pole + 1)^m`` with one fast pole
    per PD factor (``m = len(pd_zeros)``).  The PD factors alone would make the
    weighted channel ``W2 T`` (the study's naming; the ``w3`` slot of
    :func:`mixsyn_plant`) improper on a relative-degree-1 plant; the fast
    poles, far above the bandwidth, keep it proper without changing the weight
    where it matters (docs/method.md#w1mod).  Solver outputs then contain a
    correspondingly fast pole, e.g. ``s + 9474`` in (4.10).

    Parameters
    ----------
    w2mod : LTI or float
        The proper base weight (e.g. ``1/Tp0``).
    pd_zeros : sequence of float
        Corner frequencies ``z_i > 0`` (rad/s) of the PD factors ``s/z_i + 1``.
    fast_pole : float
        Corner frequency (rad/s) of the fast poles; must exceed
        ``PD_POLE_RATIO`` (10) times every PD zero.

    Examples
    --------
    >>> W = pd_weight(1 / 1.0487, [32.0, 32.0], 1e4)
    >>> round(abs(complex(W(0.0))), 4), round(abs(complex(W(32j))) * 1.0487, 3)
    (0.9536, 2.0)
    """
    zs = np.atleast_1d(np.asarray(pd_zeros, dtype=float))
    if zs.ndim != 1 or zs.size == 0:
        raise InputError("pd_zeros", "must be a non-empty 1-D list of corner frequencies")
    for i, z in enumerate(zs):
        check_positive(f"pd_zeros[{i}]", float(z))
    wf = check_positive("fast_pole", fast_pole)
    if wf <= PD_POLE_RATIO * float(np.max(zs)):
        raise InputError(
            "fast_pole",
            f"must be > {PD_POLE_RATIO:g} x every PD zero (> {PD_POLE_RATIO * np.max(zs):g}), "
            f"got {wf:g}",
        )
    if isinstance(w2mod, (int, float, np.floating)):
        base = control.tf([float(w2mod)], [1.0])
    else:
        _weight_ss("w2mod", w2mod)
        base = control.tf(w2mod)
    num = np.array([1.0])
    den = np.array([1.0])
    for z in zs:
        num = np.polymul(num, [1.0 / z, 1.0])
        den = np.polymul(den, [1.0 / wf, 1.0])
    return base * control.tf(num, den)
