"""Affine linear parameter-varying (LPV) systems, ``M(p) = M0 + p M1``.

The motor-link model (4.1)-(4.2) is affine in ``p = 1/Jl``: only the link row is
divided by the link inertia. A controller whose matrices are affine in ``p``
closes a loop that is affine in ``p`` too::

    x' = (A0 + p A1) x + (B0 + p B1) w,    z = (C0 + p C1) x + (D0 + p D1) w,

with ``p`` in ``[p_lo, p_hi]``. Such a loop spans ten decades (stiffness ~7e6 next
to inertia ~1e-2), so :meth:`AffineLPV.balanced` gives one fixed diagonal state
scaling that serves both vertices before any LMI is set up.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace

import numpy as np
import scipy.linalg as la

from ..errors import InputError

__all__ = ["AFFINE_RTOL", "AFFINE_TEST_POINT", "AffineLPV", "from_frozen"]

#: Relative tolerance of the affinity check in :func:`from_frozen`: the third
#: evaluation may differ from the affine interpolation by this fraction of the
#: vertex matrices' norm. Far above rounding (~1e-15 relative to the largest
#: entry) and far below any genuine nonlinearity in ``p`` worth scheduling on.
AFFINE_RTOL = 1e-9
#: Where in ``[p_lo, p_hi]`` (as a fraction) :func:`from_frozen` tests affinity:
#: an irrational point, so no symmetric nonlinearity can pass unseen.
AFFINE_TEST_POINT = 0.5 * (3.0 - math.sqrt(5.0))

#: Rounding of the two-point interpolation in :func:`from_frozen` (a few ulps):
#: an entry of M0 or M1 below it (relative to the vertex entries) is set to zero.
_ROUNDOFF = 16 * np.finfo(float).eps
_FIELDS = ("A0", "A1", "B0", "B1", "C0", "C1", "D0", "D1")


def _matrix(name: str, value: object) -> np.ndarray:
    try:
        M = np.array(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise InputError(name, f"must be a real matrix ({exc})") from None
    if M.ndim != 2:
        raise InputError(name, f"must be a 2-D matrix, got {M.ndim} dimension(s)")
    if not np.all(np.isfinite(M)):
        raise InputError(name, "must have finite entries only")
    M.setflags(write=False)
    return M


@dataclass(frozen=True)
class AffineLPV:
    """An LPV system whose matrices are affine in one scalar parameter ``p``.

    Parameters
    ----------
    A0, A1 : (n, n) array_like
    B0, B1 : (n, m) array_like
    C0, C1 : (q, n) array_like
    D0, D1 : (q, m) array_like
        ``A(p) = A0 + p A1`` and so on. ``m`` or ``q`` may be 0 (a stability-only
        system; see :meth:`autonomous`).
    p_lo, p_hi : float
        The parameter range, ``p_lo < p_hi``.
    state_names : sequence of str, optional
        One name per state (kept through :meth:`balanced`).

    Examples
    --------
    >>> lpv = AffineLPV.autonomous([[0, 1], [0, -1]], [[0, 0], [-1, 0]], 1.0, 4.0)
    >>> A, B, C, D = lpv.at(2.0)
    >>> A.tolist(), B.shape
    ([[0.0, 1.0], [-2.0, -1.0]], (2, 0))
    """

    A0: np.ndarray
    A1: np.ndarray
    B0: np.ndarray
    B1: np.ndarray
    C0: np.ndarray
    C1: np.ndarray
    D0: np.ndarray
    D1: np.ndarray
    p_lo: float
    p_hi: float
    state_names: tuple[str, ...] | None = field(default=None)

    def __post_init__(self) -> None:
        mats = {k: _matrix(k, getattr(self, k)) for k in _FIELDS}
        n = mats["A0"].shape[0]
        m, q = mats["B0"].shape[1], mats["C0"].shape[0]
        want = {"A": (n, n), "B": (n, m), "C": (q, n), "D": (q, m)}
        for k in _FIELDS:
            shape = want[k[0]]
            if mats[k].shape != shape:
                raise InputError(k, f"must have shape {shape}, got {mats[k].shape}")
            object.__setattr__(self, k, mats[k])
        for k in ("p_lo", "p_hi"):
            v = getattr(self, k)
            if isinstance(v, bool) or not isinstance(v, int | float | np.floating | np.integer):
                raise InputError(k, f"must be a real number, got {v!r}")
            if not math.isfinite(float(v)):
                raise InputError(k, f"must be finite, got {v}")
            object.__setattr__(self, k, float(v))
        if not self.p_lo < self.p_hi:
            raise InputError("p_hi", f"must exceed p_lo = {self.p_lo:g}, got {self.p_hi:g}")
        if self.state_names is not None:
            names = tuple(str(s) for s in self.state_names)
            if len(names) != n:
                raise InputError("state_names", f"must have {n} entries, got {len(names)}")
            object.__setattr__(self, "state_names", names)

    @classmethod
    def autonomous(
        cls, A0: object, A1: object, p_lo: float, p_hi: float, **kw: object
    ) -> AffineLPV:
        """A system ``x' = (A0 + p A1) x`` without inputs or outputs.

        Examples
        --------
        >>> AffineLPV.autonomous([[-1.0]], [[0.0]], 0.0, 1.0).nstates
        1
        """
        n = _matrix("A0", A0).shape[0]
        z_b, z_c, z_d = np.zeros((n, 0)), np.zeros((0, n)), np.zeros((0, 0))
        return cls(A0, A1, z_b, z_b, z_c, z_c, z_d, z_d, p_lo, p_hi, **kw)

    @property
    def nstates(self) -> int:
        """Number of states ``n``."""
        return self.A0.shape[0]

    @property
    def ninputs(self) -> int:
        """Number of inputs ``m`` (of the channel ``w``)."""
        return self.B0.shape[1]

    @property
    def noutputs(self) -> int:
        """Number of outputs ``q`` (of the channel ``z``)."""
        return self.C0.shape[0]

    def at(
        self, p: float, *, as_ss: bool = False
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray] | object:
        """The frozen system at ``p``: ``(A, B, C, D)`` or a ``control.StateSpace``.

        Parameters
        ----------
        p : float
            Parameter value (it may lie outside the range: no check, so the
            affine form can be evaluated anywhere).
        as_ss : bool
            Return a python-control ``StateSpace`` (needs ``m, q > 0``).

        Returns
        -------
        tuple of ndarray or control.StateSpace

        Examples
        --------
        >>> lpv = AffineLPV([[-1.0]], [[-1.0]], [[1.0]], [[0.0]], [[1.0]], [[0.0]],
        ...                 [[0.0]], [[0.0]], 0.0, 1.0)
        >>> float(lpv.at(1.0, as_ss=True).dcgain())
        0.5
        """
        p = float(p)
        mats = tuple(getattr(self, k + "0") + p * getattr(self, k + "1") for k in "ABCD")
        if not as_ss:
            return mats
        import control

        return control.ss(*mats)

    def vertices(self) -> tuple[tuple[np.ndarray, ...], tuple[np.ndarray, ...]]:
        """``(A, B, C, D)`` at ``p_lo`` and at ``p_hi``.

        Examples
        --------
        >>> lpv = AffineLPV.autonomous([[0.0]], [[-1.0]], 1.0, 4.0)
        >>> [float(v[0][0, 0]) for v in lpv.vertices()]
        [-1.0, -4.0]
        """
        return self.at(self.p_lo), self.at(self.p_hi)

    def grid(self, num: int) -> np.ndarray:
        """``num`` evenly spaced values of ``p`` including both ends."""
        return np.linspace(self.p_lo, self.p_hi, max(int(num), 2))

    def transformed(self, t: Sequence[float] | np.ndarray) -> AffineLPV:
        """The same system in the states ``x~ = T^-1 x``, ``T = diag(t)``.

        Examples
        --------
        >>> lpv = AffineLPV.autonomous([[0.0, 1.0], [-1.0, 0.0]], np.zeros((2, 2)), 0.0, 1.0)
        >>> lpv.transformed([1.0, 2.0]).A0.tolist()
        [[0.0, 2.0], [-0.5, 0.0]]
        """
        t = np.asarray(t, dtype=float)
        if t.shape != (self.nstates,) or not np.all(np.isfinite(t)) or np.any(t <= 0):
            raise InputError("t", f"must be {self.nstates} positive finite scale factors")
        ti = 1.0 / t
        new = {}
        for k in ("A0", "A1"):
            new[k] = ti[:, None] * getattr(self, k) * t[None, :]
        for k in ("B0", "B1"):
            new[k] = ti[:, None] * getattr(self, k)
        for k in ("C0", "C1"):
            new[k] = getattr(self, k) * t[None, :]
        return replace(self, **new)

    def balanced(self, method: str = "gebal") -> tuple[AffineLPV, np.ndarray]:
        """One diagonal state scaling for the whole parameter range.

        ``"gebal"``: LAPACK ``gebal`` (``scipy.linalg.matrix_balance``) applied to
        the sum of the absolute vertex matrices, inputs and outputs folded into
        the state block as in :func:`flexjoint.lti.ssbal`. ``"lyapunov"``: then,
        if ``A`` at the mid-range ``p`` is stable, also equalise the diagonal of
        its Lyapunov solution ``A^T X + X A = -I`` -- a proxy of the Lyapunov
        matrix an LMI solver will look for, so that ``P`` comes out with a
        diagonal near one (for a 14-state loop with fast filters, gebal alone
        left ``cond(X) ~ 1e20``; this brings it to ~1e4). Every factor is a
        power of two, so the scaling is exact in floating point, and the same
        similarity serves every ``p`` (the affine structure is kept).

        Parameters
        ----------
        method : {"gebal", "lyapunov"}

        Returns
        -------
        scaled : AffineLPV
            The system in the states ``x~ = T^-1 x``.
        t : ndarray
            The diagonal of ``T``: a Lyapunov matrix ``P~`` of ``scaled`` is
            ``P = T^-1 P~ T^-1`` in the original states.

        Examples
        --------
        >>> lpv = AffineLPV.autonomous([[-1.0, 1e6], [0.0, -2.0]], np.zeros((2, 2)), 0.0, 1.0)
        >>> scaled, t = lpv.balanced()
        >>> float(abs(scaled.A0[0, 1])) < 1e4
        True
        >>> _, t = lpv.balanced("lyapunov")
        >>> bool(np.all(np.log2(t) == np.round(np.log2(t))))  # powers of two
        True
        """
        if method not in ("gebal", "lyapunov"):
            raise InputError("method", f"must be 'gebal' or 'lyapunov', got {method!r}")
        n, m, q = self.nstates, self.ninputs, self.noutputs
        S = np.zeros((n, n))
        for A, B, C, _ in self.vertices():
            S += np.abs(A)
            if m:
                S += np.abs(B) @ np.ones((m, n)) / m
            if q:
                S += np.ones((n, q)) @ np.abs(C) / q
        t = np.ones(n)
        if np.any(S):
            _, (t, _perm) = la.matrix_balance(S, permute=False, separate=True)
        t = np.asarray(t, dtype=float)
        if method == "lyapunov":
            A = self.transformed(t).at(0.5 * (self.p_lo + self.p_hi))[0]
            if np.all(np.linalg.eigvals(A).real < 0):
                X = la.solve_continuous_lyapunov(A.T, -np.eye(n))
                d = np.diag(X)
                if np.all(np.isfinite(d)) and np.all(d > 0):
                    t = t * 2.0 ** np.round(-0.5 * np.log2(d))
        return self.transformed(t), t


def from_frozen(
    fn: Callable[[float], object],
    p_lo: float,
    p_hi: float,
    *,
    rtol: float = AFFINE_RTOL,
    state_names: Sequence[str] | None = None,
) -> AffineLPV:
    """The affine form of a family of frozen systems ``p -> StateSpace``.

    ``fn`` is evaluated at ``p_lo`` and ``p_hi``, which fixes ``M0`` and ``M1``;
    a third evaluation (at ``AFFINE_TEST_POINT`` of the range) must agree with
    the interpolation within ``rtol`` of the vertex matrices' norm. ``fn`` must
    return ONE fixed realisation for every ``p``: a realisation balanced per
    ``p`` (as :func:`flexjoint.models.motorlink_ss` returns) has a
    ``p``-dependent similarity and is not affine, so it is rejected.

    Parameters
    ----------
    fn : callable
        ``fn(p)`` returns an object with ``A, B, C, D`` attributes.
    p_lo, p_hi : float
        Parameter range.
    rtol : float
        Tolerance of the affinity check.
    state_names : sequence of str, optional

    Returns
    -------
    AffineLPV

    Raises
    ------
    InputError
        ``fn`` if the family is not affine in ``p`` or the shapes change.

    Examples
    --------
    >>> import control
    >>> lpv = from_frozen(lambda p: control.ss([[-p]], [[1.0]], [[1.0]], [[0.0]]), 1.0, 2.0)
    >>> float(lpv.A1[0, 0])
    -1.0
    >>> from_frozen(lambda p: control.ss([[-p * p]], [[1.0]], [[1.0]], [[0.0]]), 1.0, 2.0)
    Traceback (most recent call last):
    ...
    flexjoint.errors.InputError: fn: is not affine in p: ...
    """
    if not (isinstance(p_lo, int | float) and isinstance(p_hi, int | float)) or not p_lo < p_hi:
        raise InputError("p_hi", f"must exceed p_lo (got p_lo={p_lo!r}, p_hi={p_hi!r})")

    def mats(p: float) -> list[np.ndarray]:
        sys = fn(float(p))
        try:
            return [np.asarray(getattr(sys, k), dtype=float) for k in "ABCD"]
        except AttributeError as exc:
            raise InputError("fn", f"must return a state-space system ({exc})") from None

    lo, hi = mats(p_lo), mats(p_hi)
    p3 = p_lo + AFFINE_TEST_POINT * (p_hi - p_lo)
    mid = mats(p3)
    parts: dict[str, np.ndarray] = {}
    for k, a, b, c in zip("ABCD", lo, hi, mid, strict=True):
        if not a.shape == b.shape == c.shape:
            raise InputError("fn", f"{k} changes shape with p: {a.shape}, {b.shape}, {c.shape}")
        M1 = (b - a) / (p_hi - p_lo)
        M0 = a - p_lo * M1
        # entries that are zero up to the interpolation's rounding are zero
        noise = _ROUNDOFF * (np.abs(a) + np.abs(b)) * (1.0 + abs(p_lo) / (p_hi - p_lo))
        M0[np.abs(M0) <= noise] = 0.0
        M1[np.abs(M1) * (p_hi - p_lo) <= _ROUNDOFF * (np.abs(a) + np.abs(b))] = 0.0
        err = np.max(np.abs(M0 + p3 * M1 - c), initial=0.0)
        scale = max(np.max(np.abs(a), initial=0.0), np.max(np.abs(b), initial=0.0), 1e-300)
        if err > rtol * scale:
            raise InputError(
                "fn",
                f"is not affine in p: {k}({p3:.6g}) departs from the interpolation by "
                f"{err / scale:.3g} of its size (allowed {rtol:g}); return one fixed "
                "realisation (no per-p balancing)",
            )
        parts[k + "0"], parts[k + "1"] = M0, M1
    names = tuple(state_names) if state_names is not None else None
    return AffineLPV(**parts, p_lo=float(p_lo), p_hi=float(p_hi), state_names=names)
