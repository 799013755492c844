"""Tunable controller structures for fixed-structure H-infinity synthesis.

A structure is a controller whose state-space realisation is an explicit
function of a few real parameters: PI, PID with a derivative filter, lead/lag,
notch, low-pass, a real zero-pole-gain block with fixed and tunable roots (the
study's standard form (6.6) is one), a fixed-order state space, a fixed LTI
factor, products of these (:func:`series`) and the nested position/velocity
controller (:class:`Nested`).  :mod:`flexjoint.synthesis.structured` tunes them
(docs/method.md#structured).

Every ``realize`` is written with NumPy operations that accept complex
parameters, so the derivative of the realisation with respect to each parameter
is obtained exactly by the complex step (``Im f(θ + i h e_k) / h``).

Positive parameters (gains, corner frequencies, damping ratios) are optimised
as their logarithm (``Param.log``), so they stay positive without constraints.
A block's parameters are named ``<block>.<param>`` in a :class:`Structure`
(``"pi.kp"``, ``"lowpass.wc"``); repeated block names get a suffix
(``"lowpass2.wc"``).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import control
import numpy as np

from ..errors import InputError
from ..lti import as_ss

__all__ = [
    "Block",
    "FixedBlock",
    "LeadLag",
    "LowPass",
    "Nested",
    "Notch",
    "PI",
    "PID",
    "Param",
    "Series",
    "StateSpaceBlock",
    "Structure",
    "ZeroPoleGain",
    "series",
    "standard_form",
]

Mats = tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]


@dataclass(frozen=True)
class Param:
    """One tunable parameter.

    Attributes
    ----------
    name : str
        Name inside its block (``"kp"``).
    init : tuple of float
        Range ``(lo, hi)`` random restarts draw from (log-uniform for a ``log``
        parameter, uniform otherwise); the midpoint (geometric for ``log``) is
        the default start.
    log : bool
        Optimised as ``log(value)``: the value stays ``> 0``.
    bounds : tuple of float
        Range the optimiser keeps the value in.

    Examples
    --------
    >>> Param("kp", (0.01, 100.0)).start()
    1.0
    """

    name: str
    init: tuple[float, float]
    log: bool = True
    bounds: tuple[float, float] = (1e-8, 1e8)

    def __post_init__(self) -> None:
        lo, hi = self.init
        if not (np.isfinite(lo) and np.isfinite(hi) and lo < hi):
            raise InputError(f"{self.name}.init", f"must be finite with lo < hi, got {self.init}")
        if self.log and lo <= 0:
            raise InputError(f"{self.name}.init", f"must be > 0 for a log parameter, got {lo}")
        blo, bhi = self.bounds
        if not blo <= lo < hi <= bhi:
            raise InputError(
                f"{self.name}.bounds", f"must contain init {self.init}, got {self.bounds}"
            )

    def start(self) -> float:
        """Default starting value (geometric midpoint of ``init`` for log parameters)."""
        lo, hi = self.init
        return float(np.sqrt(lo * hi)) if self.log else 0.5 * (lo + hi)


class Block:
    """Base class of a tunable block: ``params`` and a complex-safe ``realize``.

    Subclasses set :attr:`name`, :attr:`params`, :attr:`ninputs`,
    :attr:`noutputs` and implement :meth:`realize`.

    Examples
    --------
    >>> PI().realize(np.array([2.0, 3.0]))[3]
    array([[2.]])
    """

    name: str = "block"
    params: tuple[Param, ...] = ()
    ninputs: int = 1
    noutputs: int = 1

    def realize(self, theta: np.ndarray) -> Mats:
        """``(A, B, C, D)`` at parameter values ``theta`` (real or complex)."""
        raise NotImplementedError

    def describe(self, theta: np.ndarray) -> str:
        """The block with its parameter values, e.g. ``pi(kp=1, ki=2)``."""
        vals = ", ".join(
            f"{p.name}={np.real(v):.5g}" for p, v in zip(self.params, theta, strict=True)
        )
        return f"{self.name}({vals})"


def _dtype(theta: np.ndarray) -> type:
    return complex if np.iscomplexobj(theta) else float


def _mats(n: int, ni: int, no: int, dt: type) -> Mats:
    return (
        np.zeros((n, n), dt),
        np.zeros((n, ni), dt),
        np.zeros((no, n), dt),
        np.zeros((no, ni), dt),
    )


def _series_mats(first: Mats, second: Mats) -> Mats:
    """``second ∘ first`` (the output of ``first`` drives ``second``)."""
    A1, B1, C1, D1 = first
    A2, B2, C2, D2 = second
    n1, n2 = A1.shape[0], A2.shape[0]
    dt = np.result_type(*first, *second)
    A = np.zeros((n1 + n2, n1 + n2), dt)
    A[:n1, :n1] = A1
    A[n1:, :n1] = B2 @ C1
    A[n1:, n1:] = A2
    B = np.vstack([B1, B2 @ D1]).astype(dt)
    C = np.hstack([D2 @ C1, C2]).astype(dt)
    return A, B, C, (D2 @ D1).astype(dt)


class PI(Block):
    """``kp + ki/s`` (one state, the integrator).

    Examples
    --------
    >>> [p.name for p in PI().params]
    ['kp', 'ki']
    """

    def __init__(
        self, kp: tuple[float, float] = (1e-2, 1e2), ki: tuple[float, float] = (1e-2, 1e2)
    ):
        self.name = "pi"
        self.params = (Param("kp", kp), Param("ki", ki))

    def realize(self, theta: np.ndarray) -> Mats:
        kp, ki = theta
        A, B, C, D = _mats(1, 1, 1, _dtype(theta))
        B[0, 0], C[0, 0], D[0, 0] = 1.0, ki, kp
        return A, B, C, D


class PID(Block):
    """``kp + ki/s + kd s wd/(s + wd)``: PID with a first-order derivative filter at ``wd``.

    Examples
    --------
    >>> PID().realize(np.array([1.0, 1.0, 1.0, 10.0]))[0].shape
    (2, 2)
    """

    def __init__(
        self,
        kp: tuple[float, float] = (1e-2, 1e2),
        ki: tuple[float, float] = (1e-2, 1e2),
        kd: tuple[float, float] = (1e-4, 1e1),
        wd: tuple[float, float] = (1.0, 1e4),
    ):
        self.name = "pid"
        self.params = (Param("kp", kp), Param("ki", ki), Param("kd", kd), Param("wd", wd))

    def realize(self, theta: np.ndarray) -> Mats:
        kp, ki, kd, wd = theta
        A, B, C, D = _mats(2, 1, 1, _dtype(theta))
        A[1, 1] = -wd
        B[:, 0] = 1.0
        C[0, 0], C[0, 1] = ki, -kd * wd * wd
        D[0, 0] = kp + kd * wd
        return A, B, C, D


class LowPass(Block):
    """Unit-DC-gain low-pass: ``wc/(s + wc)`` (order 1) or
    ``wc²/(s² + 2 zeta wc s + wc²)`` (order 2, ``zeta`` tuned too).

    Examples
    --------
    >>> [p.name for p in LowPass(order=2).params]
    ['wc', 'zeta']
    """

    def __init__(
        self,
        order: int = 1,
        wc: tuple[float, float] = (1.0, 1e4),
        zeta: tuple[float, float] = (0.3, 1.0),
    ):
        if order not in (1, 2):
            raise InputError("lowpass.order", f"must be 1 or 2, got {order!r}")
        self.name, self.order = "lowpass", order
        self.params = (Param("wc", wc),) + (
            (Param("zeta", zeta, bounds=(1e-3, 10.0)),) * (order == 2)
        )

    def realize(self, theta: np.ndarray) -> Mats:
        dt = _dtype(theta)
        wc = theta[0]
        if self.order == 1:
            A, B, C, D = _mats(1, 1, 1, dt)
            A[0, 0], B[0, 0], C[0, 0] = -wc, wc, 1.0
            return A, B, C, D
        z = theta[1]
        A, B, C, D = _mats(2, 1, 1, dt)
        A[0, 1], A[1, 0], A[1, 1] = wc, -wc, -2 * z * wc
        B[1, 0], C[0, 0] = wc, 1.0
        return A, B, C, D


class LeadLag(Block):
    """``(s/wz + 1)/(s/wp + 1)`` (unit DC gain; lead if ``wp > wz``).

    Examples
    --------
    >>> A, B, C, D = LeadLag().realize(np.array([1.0, 10.0]))
    >>> float(D[0, 0] - C[0, 0] * B[0, 0] / A[0, 0])  # DC gain
    1.0
    """

    def __init__(self, wz: tuple[float, float] = (0.1, 1e3), wp: tuple[float, float] = (1.0, 1e4)):
        self.name = "leadlag"
        self.params = (Param("wz", wz), Param("wp", wp))

    def realize(self, theta: np.ndarray) -> Mats:
        wz, wp = theta
        A, B, C, D = _mats(1, 1, 1, _dtype(theta))
        A[0, 0], B[0, 0] = -wp, 1.0
        C[0, 0], D[0, 0] = (wp / wz) * (wz - wp), wp / wz
        return A, B, C, D


class Notch(Block):
    """``(s² + 2 z1 wn s + wn²)/(s² + 2 z2 wn s + wn²)`` (2.25); a notch for ``z1 < z2``.

    Examples
    --------
    >>> [p.name for p in Notch().params]
    ['wn', 'z1', 'z2']
    """

    def __init__(
        self,
        wn: tuple[float, float] = (10.0, 1e3),
        z1: tuple[float, float] = (0.01, 0.3),
        z2: tuple[float, float] = (0.3, 1.0),
    ):
        self.name = "notch"
        b = (1e-4, 10.0)
        self.params = (Param("wn", wn), Param("z1", z1, bounds=b), Param("z2", z2, bounds=b))

    def realize(self, theta: np.ndarray) -> Mats:
        wn, z1, z2 = theta
        A, B, C, D = _mats(2, 1, 1, _dtype(theta))
        A[0, 1], A[1, 0], A[1, 1] = wn, -wn, -2 * z2 * wn
        B[1, 0], C[0, 1], D[0, 0] = 1.0, 2 * (z1 - z2) * wn, 1.0
        return A, B, C, D


def _section(num: Sequence[Any], den: Sequence[Any], dt: type) -> Mats:
    """A first- or second-order section ``num(s)/den(s)`` (monic ``den``, ``deg num <=
    deg den``), realised with scaled states so fast sections stay well conditioned."""
    den = list(den)
    num = [0.0] * (len(den) - len(num)) + list(num)
    if len(den) == 2:  # (n1 s + n0)/(s + a)
        n1, n0 = num
        a = den[1]
        A, B, C, D = _mats(1, 1, 1, dt)
        A[0, 0], B[0, 0], C[0, 0], D[0, 0] = -a, 1.0, n0 - n1 * a, n1
        return A, B, C, D
    n2, n1, n0 = num
    _, b1, b0 = den
    w = np.sqrt(b0)  # natural frequency: x1' = w x2, x2' = -w x1 - b1 x2 + u
    A, B, C, D = _mats(2, 1, 1, dt)
    A[0, 1], A[1, 0], A[1, 1], B[1, 0] = w, -w, -b1, 1.0
    # y = n2 u + (n1 - n2 b1) x2 + (n0 - n2 b0) x1 / w
    C[0, 0], C[0, 1], D[0, 0] = (n0 - n2 * b0) / w, n1 - n2 * b1, n2
    return A, B, C, D


def _factors(roots: Sequence[complex]) -> list[list[Any]]:
    """Monic real polynomial factors (first or second order) of fixed roots."""
    out: list[list[Any]] = []
    r = list(roots)
    for x in r:
        if abs(np.imag(x)) == 0:
            out.append([1.0, -float(np.real(x))])
        elif np.imag(x) > 0:
            out.append([1.0, -2 * float(np.real(x)), float(abs(x) ** 2)])
    return out


class ZeroPoleGain(Block):
    """``k · Π(s + z_i) · fixed_num(s) / (s^m · Π(s + p_j) · fixed_den(s))``.

    Tunable real zeros ``-z_i`` and poles ``-p_j`` (``z_i, p_j > 0``), a tunable
    gain ``k``, ``m`` integrators, and fixed roots (complex pairs allowed) in
    ``fixed_zeros`` and ``fixed_poles``.  Must be proper.  The study's standard
    form (6.6) is ``ZeroPoleGain(1, 2, integrators=1, fixed_zeros=plant poles,
    fixed_poles=plant zeros)`` (see :func:`standard_form`).

    Examples
    --------
    >>> b = ZeroPoleGain(1, 1, integrators=1)
    >>> [p.name for p in b.params], b.realize(np.array([1.0, 0.5, 10.0]))[0].shape
    (['k', 'z1', 'p1'], (2, 2))
    """

    def __init__(
        self,
        nzeros: int,
        npoles: int,
        *,
        integrators: int = 0,
        fixed_zeros: Sequence[complex] = (),
        fixed_poles: Sequence[complex] = (),
        k: tuple[float, float] = (1e-2, 1e2),
        roots: tuple[float, float] = (0.1, 1e3),
        name: str = "zpk",
        fixed_gain: float = 1.0,
    ):
        for f, v in (("nzeros", nzeros), ("npoles", npoles), ("integrators", integrators)):
            if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < 0:
                raise InputError(f"{name}.{f}", f"must be an integer >= 0, got {v!r}")
        self.fz, self.fp = _factors(fixed_zeros), _factors(fixed_poles)
        nz = nzeros + sum(len(f) - 1 for f in self.fz)
        npl = npoles + integrators + sum(len(f) - 1 for f in self.fp)
        if nz > npl:
            raise InputError(f"{name}", f"improper: {nz} zeros > {npl} poles")
        if not np.isfinite(fixed_gain) or fixed_gain == 0:
            raise InputError(f"{name}.fixed_gain", f"must be finite and non-zero, got {fixed_gain}")
        self.name, self.nz, self.np_, self.m, self.g = name, nzeros, npoles, integrators, fixed_gain
        self.params = (
            (Param("k", k),)
            + tuple(Param(f"z{i + 1}", roots) for i in range(nzeros))
            + tuple(Param(f"p{i + 1}", roots) for i in range(npoles))
        )

    def realize(self, theta: np.ndarray) -> Mats:
        dt = _dtype(theta)
        k = theta[0] * self.g
        zs = [[1.0, z] for z in theta[1 : 1 + self.nz]] + self.fz
        ps = [[1.0, 0.0] for _ in range(self.m)]
        ps += [[1.0, p] for p in theta[1 + self.nz :]] + self.fp
        # pair numerator factors with denominator factors of the same order where possible
        zs = sorted(zs, key=len, reverse=True)
        ps = sorted(ps, key=len, reverse=True)
        mats: list[Mats] = []
        zs2 = [z for z in zs if len(z) == 3]
        zs1 = [z for z in zs if len(z) == 2]
        # a quadratic numerator needs a quadratic denominator: merge the two fastest real
        # (non-integrator) poles where too few complex pairs are left
        lin = sorted((d for d in ps if len(d) == 2), key=lambda d: -np.real(d[1]))
        ps = [d for d in ps if len(d) == 3]
        while len(zs2) > len(ps) and len(lin) >= 2 and np.real(lin[1][1]) > 0:
            ps.append(list(np.convolve(lin.pop(0), lin.pop(0))))
        ps += lin
        for den in ps:
            if len(den) == 3 and zs2:
                num = zs2.pop()
            elif len(den) == 3 and len(zs1) >= 2:
                num = list(np.convolve(zs1.pop(), zs1.pop()))
            elif zs1:
                num = zs1.pop()
            else:
                num = [1.0]
            mats.append(_section(num, den, dt))
        if zs1 or zs2:  # leftover zeros: only possible when improper (checked above)
            raise InputError(self.name, "cannot pair the zeros with poles (improper)")
        out: Mats = _mats(0, 1, 1, dt)
        out[3][0, 0] = 1.0
        for m in mats:
            out = _series_mats(out, m)
        A, B, C, D = out
        return A, B, C * k, D * k


def standard_form(plant: Any, *, k: tuple[float, float] = (1e-2, 1e4)) -> ZeroPoleGain:
    """The study's standard form (6.6): ``K (s + z)/(s (s + p1)(s + p2)) · Gp⁻¹(s)``.

    ``K``, ``z``, ``p1`` and ``p2`` are tuned; the plant inverse is fixed.

    Parameters
    ----------
    plant : control.LTI
        SISO plant ``Gp`` (relative degree at most 2, so the form is proper).
    k : tuple of float
        Restart range of the gain ``K``.

    Returns
    -------
    ZeroPoleGain

    Examples
    --------
    >>> from flexjoint.lti import zpk
    >>> b = standard_form(zpk(2.0, [], [-1.0]))
    >>> [p.name for p in b.params]
    ['k', 'z1', 'p1', 'p2']
    """
    from ..lti import to_zpk

    z = to_zpk(plant)
    if not np.isfinite(z.gain) or z.gain == 0:
        raise InputError("plant", f"must have a finite non-zero gain, got {z.gain}")
    return ZeroPoleGain(
        1,
        2,
        integrators=1,
        fixed_zeros=z.poles,
        fixed_poles=z.zeros,
        fixed_gain=1.0 / z.gain,
        k=k,
        roots=(0.05, 2e3),
        name="standard",
    )


class StateSpaceBlock(Block):
    """A fixed-order state space with every entry of ``A, B, C, D`` free.

    Restarts draw ``A`` as a random stable matrix with eigenvalue magnitudes in
    ``poles`` and ``B, C, D`` uniformly in ``[-scale, scale]``.

    Examples
    --------
    >>> len(StateSpaceBlock(2).params)
    9
    """

    def __init__(
        self,
        order: int,
        ninputs: int = 1,
        noutputs: int = 1,
        *,
        scale: float = 1.0,
        poles: tuple[float, float] = (0.1, 100.0),
    ):
        for f, v in (("order", order), ("ninputs", ninputs), ("noutputs", noutputs)):
            lo = 0 if f == "order" else 1
            if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < lo:
                raise InputError(f"ss.{f}", f"must be an integer >= {lo}, got {v!r}")
        self.name, self.n, self.ninputs, self.noutputs = "ss", order, ninputs, noutputs
        self.poles, self.scale = poles, scale
        n, ni, no = order, ninputs, noutputs
        big = 10.0 * max(poles[1], scale)
        names = (
            [f"a{i}{j}" for i in range(n) for j in range(n)]
            + [f"b{i}{j}" for i in range(n) for j in range(ni)]
            + [f"c{i}{j}" for i in range(no) for j in range(n)]
            + [f"d{i}{j}" for i in range(no) for j in range(ni)]
        )
        self.params = tuple(
            Param(nm, (-scale, scale), log=False, bounds=(-1e3 * big, 1e3 * big)) for nm in names
        )

    def realize(self, theta: np.ndarray) -> Mats:
        n, ni, no = self.n, self.ninputs, self.noutputs
        i = 0
        out = []
        for r, c in ((n, n), (n, ni), (no, n), (no, ni)):
            out.append(np.reshape(theta[i : i + r * c], (r, c)))
            i += r * c
        return out[0], out[1], out[2], out[3]

    def sample(self, rng: np.random.Generator) -> np.ndarray:
        """A random start: stable ``A`` (real poles in :attr:`poles`), random ``B, C, D``."""
        n = self.n
        lo, hi = self.poles
        p = -np.exp(rng.uniform(np.log(lo), np.log(hi), n))
        Q = np.linalg.qr(rng.normal(size=(n, n)))[0] if n else np.zeros((0, 0))
        A = Q @ np.diag(p) @ Q.T if n else np.zeros((0, 0))
        rest = rng.uniform(-self.scale, self.scale, len(self.params) - n * n)
        return np.concatenate([A.ravel(), rest])


class FixedBlock(Block):
    """A fixed LTI factor (no parameters), e.g. a known notch or a sensor filter.

    Examples
    --------
    >>> FixedBlock(2.0).realize(np.array([]))[3]
    array([[2.]])
    """

    def __init__(self, sys: Any, name: str = "fixed"):
        ss = as_ss(sys)
        self.name, self.params = name, ()
        self.ninputs, self.noutputs = ss.ninputs, ss.noutputs
        self._m = tuple(np.asarray(M, float) for M in (ss.A, ss.B, ss.C, ss.D))

    def realize(self, theta: np.ndarray) -> Mats:
        dt = _dtype(theta)
        A, B, C, D = self._m
        n = A.shape[0]
        return (
            A.astype(dt),
            B.reshape(n, self.ninputs).astype(dt),
            C.reshape(self.noutputs, n).astype(dt),
            D.astype(dt),
        )


class Series(Block):
    """Product of blocks, applied left to right: ``series(a, b)`` is ``b ∘ a``
    (for SISO blocks the product ``a · b``).

    Examples
    --------
    >>> s = Series([PI(), LowPass()])
    >>> s.realize(np.array([1.0, 1.0, 10.0]))[0].shape
    (2, 2)
    """

    def __init__(self, blocks: Sequence[Block], name: str = "series"):
        if not blocks:
            raise InputError("blocks", "needs at least one block")
        for a, b in zip(blocks[:-1], blocks[1:], strict=True):
            if a.noutputs != b.ninputs:
                raise InputError(
                    "blocks", f"{a.name} has {a.noutputs} outputs, {b.name} {b.ninputs} inputs"
                )
        self.blocks, self.name = tuple(blocks), name
        self.ninputs, self.noutputs = blocks[0].ninputs, blocks[-1].noutputs
        self.params = tuple(p for b in blocks for p in b.params)

    def realize(self, theta: np.ndarray) -> Mats:
        i, out = 0, None
        for b in self.blocks:
            m = b.realize(theta[i : i + len(b.params)])
            i += len(b.params)
            out = m if out is None else _series_mats(out, m)
        assert out is not None
        return out


class Nested(Block):
    """The nested position/velocity controller: inputs ``[e_p, v]`` (position error,
    measured speed), output ``u = inner(outer(e_p) − v)``.

    Examples
    --------
    >>> b = Nested(ZeroPoleGain(0, 1, name="pos"), PI())
    >>> b.ninputs, b.realize(np.array([1.0, 10.0, 1.0, 1.0]))[1].shape
    (2, (2, 2))
    """

    def __init__(self, outer: Block, inner: Block):
        if outer.ninputs != 1 or outer.noutputs != 1 or inner.ninputs != 1:
            raise InputError("nested", "outer and inner blocks must be SISO")
        self.outer, self.inner, self.name = outer, inner, "nested"
        self.ninputs, self.noutputs = 2, inner.noutputs
        self.params = outer.params + inner.params

    def realize(self, theta: np.ndarray) -> Mats:
        no = len(self.outer.params)
        dt = _dtype(theta)
        Ao, Bo, Co, Do = self.outer.realize(theta[:no])
        # [e_p, v] -> outer(e_p) - v
        pre = (
            Ao,
            np.hstack([Bo, np.zeros((Ao.shape[0], 1), dt)]),
            Co,
            np.hstack([Do, -np.ones((1, 1), dt)]),
        )
        return _series_mats(pre, self.inner.realize(theta[no:]))


def series(*blocks: Block) -> Series:
    """Product of tunable blocks (``series(PI(), LowPass())`` is PI times low-pass).

    Parameters
    ----------
    *blocks : Block
        Applied left to right (the output of one drives the next).

    Returns
    -------
    Series

    Examples
    --------
    >>> [p.name for p in series(PI(), LowPass()).params]
    ['kp', 'ki', 'wc']
    """
    return Series(list(blocks))


def _leaves(block: Block) -> list[Block]:
    """The elementary blocks of a (possibly nested) product, in parameter order."""
    if isinstance(block, Series):
        return [leaf for b in block.blocks for leaf in _leaves(b)]
    if isinstance(block, Nested):
        return _leaves(block.outer) + _leaves(block.inner)
    return [block]


@dataclass(frozen=True, eq=False)
class Structure:
    """A tunable controller: a block, the parameters held fixed, qualified names.

    Attributes
    ----------
    block : Block
        The controller (often a :class:`Series`).
    fixed : dict
        Qualified name -> value of parameters that are not tuned.
    bounds : dict
        Qualified name -> ``(lo, hi)``: narrower bounds than the block's (e.g. a
        low-pass corner at most the drive's filter limit); starts are clipped into them.
    names : tuple of str
        Qualified names of every parameter (``"pi.kp"``), in ``block.params`` order.

    Examples
    --------
    >>> s = Structure(series(PI(), LowPass()), fixed={"lowpass.wc": 100.0})
    >>> s.names, s.free_names
    (('pi.kp', 'pi.ki', 'lowpass.wc'), ('pi.kp', 'pi.ki'))
    """

    block: Block
    fixed: dict[str, float] = field(default_factory=dict)
    bounds: dict[str, tuple[float, float]] = field(default_factory=dict)
    names: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        if not isinstance(self.block, Block):
            raise InputError(
                "structure", f"must be a tunable Block, got {type(self.block).__name__}"
            )
        leaves = _leaves(self.block)
        names, seen = [], {}
        for b in leaves:
            seen[b.name] = seen.get(b.name, 0) + 1
            tag = b.name if seen[b.name] == 1 else f"{b.name}{seen[b.name]}"
            names += [f"{tag}.{p.name}" for p in b.params]
        object.__setattr__(self, "names", tuple(names))
        for k, v in self.fixed.items():
            if k not in names:
                raise InputError(f"fixed.{k}", f"unknown parameter; allowed: {list(names)}")
            p = self.params[names.index(k)]
            if not np.isfinite(v) or (p.log and v <= 0):
                raise InputError(
                    f"fixed.{k}", f"must be finite{' and > 0' if p.log else ''}, got {v}"
                )
        if not self.free_names:
            raise InputError("fixed", "every parameter is fixed: nothing to tune")
        for k, v in self.bounds.items():
            if k not in names:
                raise InputError(f"bounds.{k}", f"unknown parameter; allowed: {list(names)}")
            p = self.params[names.index(k)]
            ok = isinstance(v, (tuple, list)) and len(v) == 2
            lo, hi = (float(v[0]), float(v[1])) if ok else (np.nan, np.nan)
            if not (ok and p.bounds[0] <= lo < hi <= p.bounds[1]):
                raise InputError(
                    f"bounds.{k}",
                    f"must be (lo, hi) with {p.bounds[0]:g} <= lo < hi <= {p.bounds[1]:g}, "
                    f"got {v!r}",
                )

    def value_bounds(self, i: int) -> tuple[float, float]:
        """Value bounds of parameter ``i`` (the structure's override, else the block's)."""
        b = self.bounds.get(self.names[i])
        return (float(b[0]), float(b[1])) if b is not None else self.params[i].bounds

    def _clip(self, theta: np.ndarray) -> np.ndarray:
        """Parameter values clipped into their bounds."""
        lo, hi = np.array([self.value_bounds(i) for i in range(len(self.names))]).T.reshape(2, -1)
        return np.clip(theta, lo, hi)

    @property
    def params(self) -> tuple[Param, ...]:
        """Every parameter of the block."""
        return self.block.params

    @property
    def free(self) -> tuple[int, ...]:
        """Indices of the tuned parameters."""
        return tuple(i for i, n in enumerate(self.names) if n not in self.fixed)

    @property
    def free_names(self) -> tuple[str, ...]:
        """Qualified names of the tuned parameters."""
        return tuple(self.names[i] for i in self.free)

    def theta(self, x: np.ndarray) -> np.ndarray:
        """Parameter values from optimisation variables ``x`` (log for log parameters)."""
        dt = complex if np.iscomplexobj(x) else float
        th = np.array([self.fixed.get(n, 0.0) for n in self.names], dtype=dt)
        for j, i in enumerate(self.free):
            th[i] = np.exp(x[j]) if self.params[i].log else x[j]
        return th

    def to_x(self, theta: np.ndarray) -> np.ndarray:
        """Optimisation variables from parameter values (inverse of :meth:`theta`)."""
        return np.array(
            [np.log(theta[i]) if self.params[i].log else theta[i] for i in self.free], float
        )

    def x_bounds(self) -> list[tuple[float, float]]:
        """Bounds of the optimisation variables."""
        out = []
        for i in self.free:
            lo, hi = self.value_bounds(i)
            out.append((np.log(lo), np.log(hi)) if self.params[i].log else (lo, hi))
        return out

    def start(self) -> np.ndarray:
        """Default start (each parameter's :meth:`Param.start`) as optimisation variables."""
        th = [self.fixed.get(n, p.start()) for n, p in zip(self.names, self.params, strict=True)]
        return self.to_x(self._clip(np.array(th, float)))

    def sample(self, rng: np.random.Generator) -> np.ndarray:
        """A random start drawn from each parameter's ``init`` range."""
        leaves = _leaves(self.block)
        vals = []
        for b in leaves:
            if hasattr(b, "sample"):
                vals.append(b.sample(rng))
                continue
            for p in b.params:
                lo, hi = p.init
                v = np.exp(rng.uniform(np.log(lo), np.log(hi))) if p.log else rng.uniform(lo, hi)
                vals.append(np.array([v]))
        th = np.concatenate(vals) if vals else np.zeros(0)
        for k, v in self.fixed.items():
            th[self.names.index(k)] = v
        return self.to_x(self._clip(th))

    def realize(self, x: np.ndarray) -> Mats:
        """Controller matrices at optimisation variables ``x``."""
        return self.block.realize(self.theta(x))

    def controller(self, x: np.ndarray) -> control.StateSpace:
        """The controller as a python-control ``StateSpace`` at ``x``."""
        A, B, C, D = (np.real(M).astype(float) for M in self.realize(np.asarray(x, float)))
        return control.ss(A, B, C, D)

    def values(self, x: np.ndarray) -> dict[str, float]:
        """Qualified name -> value at ``x``."""
        th = self.theta(np.asarray(x, float))
        return {n: float(v) for n, v in zip(self.names, th, strict=True)}

    def describe(self, x: np.ndarray) -> str:
        """The controller's blocks with their values, e.g. ``pi(kp=..) · lowpass(wc=..)``."""
        th = self.theta(np.asarray(x, float))
        leaves = _leaves(self.block)
        parts, i = [], 0
        for b in leaves:
            parts.append(b.describe(th[i : i + len(b.params)]))
            i += len(b.params)
        return " · ".join(parts)
