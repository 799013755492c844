"""Every candidate gain ``Kc`` of a unity-feedback loop at once (the design's gain search).

The gain search of :func:`flexjoint.design.job.design_loop` judges the loop
``Kc K P / (1 + Kc K P)`` at 25 grid gains and 8 bisection gains. Built one by
one (python-control interconnections, minimal realisations, the exact
``expm`` step metrics, margins) that is about 0.2 s a gain. Here the closed
loops of all candidate gains are stacked state-space matrices,

    A = [[Ap - Kc Dk Bp Cp, Kc Bp Ck], [-Bk Cp, Ak]],   B = [Kc Dk Bp; Bk],   C = [Cp, 0],

whose step metrics come from one call of
:func:`flexjoint.analysis.modal.batch_step_metrics` (the loop opened at the
output has the plant's and the controller's poles whatever ``Kc``: the
residues follow from eigenvalues alone), the link output in series likewise,
the stability verdict from the stacked eigenvalues, and the margins from
``control.stability_margins`` on ``Kc`` times one transfer function of the
open loop (the phase crossings, hence the gain margins, do not depend on
``Kc``: they are computed once).

These values agree with the one-gain-at-a-time path to about 1e-10 relative,
not bit for bit. :class:`GainValues` therefore says whether they are
*certain*: every stability verdict, requirement verdict and printed digit of
the search log is the same for the values scaled by ``1 ± GUARD``, and no two
crossings compete for a margin within ``GUARD``; the search falls back to the
exact path for any candidate that is not (see docs/method.md#post-processing).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from types import SimpleNamespace

import control
import numpy as np

from ..analysis.modal import batch_step_metrics
from ..errors import InputError
from ..lti import STABILITY_MARGIN, Zpk, minreal_ss, to_zpk

__all__ = ["GUARD", "GainBatch", "GainValues"]

#: Relative distance of a pole or a competing margin crossing below which the
#: batched values cannot decide a stability verdict or which crossing sets a margin.
GUARD = 1e-6
#: Per value, ``(rtol, atol)``: a verdict or printed digit is trusted only when it
#: is the same for the value moved by ``±(atol + rtol |v|)``. The batched values
#: differ from the one-gain-at-a-time path by at most ~2e-9 absolute in the
#: normalised response (overshoots, measured over the default's 33 search gains),
#: 2e-8 relative in rise times, 1.4e-7 in settling times and 2e-10 in margins:
#: the guards are 50 to 5000 times wider.
GUARDS = {
    "overshoot": (1e-6, 1e-7),
    "rise_time": (1e-6, 0.0),
    "settling_time": (1e-5, 0.0),
    "phase_margin": (1e-6, 1e-6),
    "gain_margin": (1e-6, 0.0),
}


@dataclass(frozen=True)
class GainValues:
    """The batched values of one candidate gain.

    ``metrics`` and ``link`` carry ``overshoot``, ``rise_time`` and
    ``settling_time`` (5 % band), ``margins`` ``phase_margin`` [deg] and
    ``gain_margin`` (absolute), in the form the search's verdict reads.
    ``certain`` is False where the batched values cannot decide (a pole or a
    margin crossing near a boundary, a sample the batch engine left to the
    per-sample path).
    """

    kc: float
    stable: bool
    certain: bool
    metrics: SimpleNamespace | None
    margins: SimpleNamespace | None
    link: SimpleNamespace | None

    def moved(self, sign: float) -> GainValues:
        """Every value moved by ``sign`` times its guard (:data:`GUARDS`).

        Parameters
        ----------
        sign : float
            ``-1.0`` or ``1.0``.

        Returns
        -------
        GainValues
        """

        def mv(ns: SimpleNamespace | None) -> SimpleNamespace | None:
            if ns is None:
                return None
            out = {}
            for k, v in vars(ns).items():
                rtol, atol = GUARDS[k]
                out[k] = v + sign * (atol + rtol * abs(v)) if math.isfinite(v) else v
            return SimpleNamespace(**out)

        return GainValues(
            self.kc, self.stable, self.certain, mv(self.metrics), mv(self.margins), mv(self.link)
        )


def _abcd(sys: control.StateSpace) -> tuple[np.ndarray, ...]:
    return tuple(np.asarray(m, dtype=float) for m in (sys.A, sys.B, sys.C, sys.D))


class GainBatch:
    """The loop ``Kc K P`` closed by unity feedback, for many gains ``Kc`` at once.

    Parameters
    ----------
    plant : control.StateSpace
        The loop's plant ``P`` (strictly proper SISO), e.g. the closed velocity
        loop in series with the integrator.
    K : Zpk
        The controller at ``Kc = 1``.
    link : control.StateSpace, optional
        A block in series with the closed loop whose step output is judged too
        (e.g. motor angle -> link angle times ``Kr``).

    Examples
    --------
    >>> from flexjoint.lti import zpk
    >>> b = GainBatch(control.ss(zpk(1.0, [], [0.0, -10.0])), Zpk(10.0, [], []))
    >>> v = b.evaluate([0.5, 1.0])
    >>> [x.stable for x in v], [round(x.metrics.overshoot, 6) for x in v]
    ([True, True], [0.0, 0.0])
    """

    def __init__(
        self, plant: control.StateSpace, K: Zpk, link: control.StateSpace | None = None
    ) -> None:
        Ap, Bp, Cp, Dp = _abcd(control.ss(plant))
        if Bp.shape[1] != 1 or Cp.shape[0] != 1:
            raise InputError("plant", "must be SISO")
        if np.any(Dp != 0.0):
            raise InputError("plant", "must be strictly proper (D = 0) for the batched gain search")
        Kss = K.to_ss()
        Ak, Bk, Ck, Dk = _abcd(Kss)
        self._p = (Ap, Bp[:, 0], Cp[0], Ak, Bk[:, 0], Ck[0], float(Dk[0, 0]))
        self._mu = np.concatenate(
            [np.linalg.eigvals(Ap) if Ap.size else [], np.linalg.eigvals(Ak) if Ak.size else []]
        ).astype(complex)
        self._link = None if link is None else _abcd(control.ss(link))
        self._link_poles = (
            np.linalg.eigvals(self._link[0]) if link is not None and self._link[0].size else []
        )
        # margins: the open loop at Kc = 1 as the exact path sees it (minimal, then a
        # transfer function), its frequency floor and its Kc-independent phase crossings
        L1 = minreal_ss(control.series(Kss, control.ss(Ap, Bp, Cp, Dp)))
        Lz = to_zpk(L1)
        r = np.abs(np.concatenate([Lz.zeros, Lz.poles]))
        r = r[r > 1e-9 * float(np.max(r, initial=0.0))]
        self._epsw = 1e-6 * float(np.min(r)) if r.size else 0.0
        self._L1 = control.tf(L1)
        gm, _, _, _, _, _ = control.stability_margins(self._L1, returnall=True, epsw=self._epsw)
        self._gm1 = np.atleast_1d(np.asarray(gm, dtype=float))
        # |L1(jw)|^2 numerator and denominator as polynomials in w (python-control's
        # 'poly' method of stability_margins): |Kc L1| = 1 where Kc^2 |n|^2 - |d|^2 = 0
        num, den = self._L1.num[0][0], self._L1.den[0][0]
        self._num, self._den = num, den
        n_iw = (1j) ** np.arange(len(num) - 1, -1, -1) * num
        d_iw = (1j) ** np.arange(len(den) - 1, -1, -1) * den
        self._n2 = np.real(np.polymul(n_iw, n_iw.conj()))
        self._d2 = np.real(np.polymul(d_iw, d_iw.conj()))

    def _matrices(self, kc: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        Ap, Bp, Cp, Ak, Bk, Ck, Dk = self._p
        n_p, n_k = Ap.shape[0], Ak.shape[0]
        n = n_p + n_k
        N = kc.size
        A = np.zeros((N, n, n))
        A[:, :n_p, :n_p] = Ap[None] - (kc * Dk)[:, None, None] * np.outer(Bp, Cp)[None]
        A[:, :n_p, n_p:] = kc[:, None, None] * np.outer(Bp, Ck)[None]
        A[:, n_p:, :n_p] = -np.outer(Bk, Cp)[None]
        A[:, n_p:, n_p:] = Ak[None]
        B = np.zeros((N, n))
        B[:, :n_p] = (kc * Dk)[:, None] * Bp[None]
        B[:, n_p:] = Bk[None]
        C = np.concatenate([Cp, np.zeros(n_k)])
        return A, B, C

    def _margins(self, kc: float) -> tuple[SimpleNamespace, bool]:
        """Phase and gain margins of ``kc L1`` as ``control.stability_margins``
        chooses them (the crossing of the smallest ``|PM|``, ``|log GM|``), and
        whether no other crossing comes within :data:`GUARD` of the choice."""
        # the gain crossings as control.stability_margins finds them ('poly' method)
        w = np.roots(np.polysub(kc**2 * self._n2, self._d2))
        w = np.real(w[np.isreal(w)])
        w = w[w > self._epsw]
        resp = kc * np.polyval(self._num, 1j * w) / np.polyval(self._den, 1j * w)
        pm = np.remainder(np.angle(resp, deg=True), 360.0) - 180.0
        gm = self._gm1 / kc
        certain = True
        if pm.size:
            a = np.sort(np.abs(pm))
            pm_v = float(pm[np.argmin(np.abs(pm))])
            certain &= a.size < 2 or a[1] - a[0] > GUARD * max(a[0], 1.0)
        else:
            pm_v = math.inf
        if gm.size and not np.isinf(gm).all():
            with np.errstate(divide="ignore"):
                lg = np.abs(np.log(gm))
            s = np.sort(lg)
            gm_v = float(gm[np.argmin(lg)])
            certain &= s.size < 2 or s[1] - s[0] > GUARD * max(s[0], 1.0)
        else:
            gm_v = math.inf
        return SimpleNamespace(phase_margin=pm_v, gain_margin=gm_v), bool(certain)

    def evaluate(self, gains: np.ndarray | list[float]) -> list[GainValues]:
        """Stability, step metrics (loop and link) and margins of every gain.

        Parameters
        ----------
        gains : array_like
            Candidate gains ``Kc`` (> 0).

        Returns
        -------
        list of GainValues
            One per gain, in order.
        """
        kc = np.atleast_1d(np.asarray(gains, dtype=float))
        A, B, C = self._matrices(kc)
        lam = np.linalg.eigvals(A)
        if len(self._link_poles):
            lam_all = np.concatenate(
                [lam, np.broadcast_to(self._link_poles, (kc.size, len(self._link_poles)))], axis=1
            )
        else:
            lam_all = lam
        s = lam_all.real + STABILITY_MARGIN * (1.0 + np.abs(lam_all))
        stable = np.all(s < 0.0, axis=1)
        certain = np.all(np.abs(s) > GUARD * (1.0 + np.abs(lam_all)), axis=1)
        out: list[GainValues | None] = [None] * kc.size
        idx = np.nonzero(stable)[0]
        m = lm = None
        if idx.size:
            mu = np.broadcast_to(self._mu, (idx.size, self._mu.size))
            m = batch_step_metrics(A[idx], B[idx], C, 0.0, eig=(lam[idx], None), open_loop_poles=mu)
            if self._link is not None:
                Al, Bl, Cl, Dl = self._link
                n, nl = A.shape[1], Al.shape[0]
                AL = np.zeros((idx.size, n + nl, n + nl))
                AL[:, :n, :n] = A[idx]
                AL[:, n:, :n] = np.outer(Bl[:, 0], C)[None]
                AL[:, n:, n:] = Al[None]
                BL = np.concatenate([B[idx], np.zeros((idx.size, nl))], axis=1)
                CL = np.concatenate([float(Dl[0, 0]) * C, Cl[0]])
                lm = batch_step_metrics(AL, BL, CL, 0.0)
        for i in range(kc.size):
            if not stable[i]:
                out[i] = GainValues(float(kc[i]), False, bool(certain[i]), None, None, None)
        for j, i in enumerate(idx):
            sure = bool(certain[i]) and not m.fallback[j]
            met = SimpleNamespace(
                overshoot=float(m.overshoot[j]),
                rise_time=float(m.rise_time[j]),
                settling_time=float(m.settling_times[0.05][j]),
            )
            link = None
            if lm is not None:
                sure &= not lm.fallback[j]
                link = SimpleNamespace(
                    overshoot=float(lm.overshoot[j]),
                    rise_time=float(lm.rise_time[j]),
                    settling_time=float(lm.settling_times[0.05][j]),
                )
            mg, sure_mg = self._margins(float(kc[i]))
            values = [*vars(met).values(), *vars(mg).values()]
            values += [*vars(link).values()] if link is not None else []
            sure &= sure_mg and not any(math.isnan(v) for v in values)
            out[i] = GainValues(float(kc[i]), True, sure, met, mg, link)
        return out  # type: ignore[return-value]
