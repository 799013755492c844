"""Riccati (Glover–Doyle / DGKF) H-infinity synthesis through SLICOT ``SB10AD``.

Optional backend: importing flexjoint never needs Slycot; calling
:func:`solve_riccati` without it raises :class:`~flexjoint.errors.FlexjointError`
asking for ``pip install flexjoint[slicot]``.

The Riccati formulas need a *regular* problem: ``D12`` full column rank and
``D21`` full row rank.  A singular problem (no control weight, ``D12 = 0``) is
regularised explicitly, and the result's notes say so:

* ``D12`` rank deficient → extra outputs ``z_ε = ε u``;
* ``D21`` rank deficient → extra inputs ``v`` entering the measurement as ``ε v``.

``SB10AD`` minimises γ by bisection (``job=1``) to the relative tolerance
:data:`RICCATI_GTOL`; the controller itself is then computed sub-optimally at
``relax·γ_opt`` (``job=4``), as near-optimal Riccati controllers are badly
conditioned.  The regularised plant's norm bounds the original one's (removing
outputs or inputs cannot increase a norm), so the controller is verified on the
original plant.
"""

from __future__ import annotations

import time

import control
import numpy as np
import scipy.linalg as la

from ..backends import require_slycot
from ..errors import SynthesisError, check_range
from ..lti import ssbal
from .plant import GeneralizedPlant
from .result import SolverSolution

__all__ = [
    "DEFAULT_EPSILON",
    "EPSILON_RANGE",
    "RICCATI_GTOL",
    "regularize",
    "solve_riccati",
]

#: Default regularisation ε (control weight ``z = ε u`` and/or noise ``ε v``).
DEFAULT_EPSILON = 1e-3
#: Accepted ε: below 1e-8 the Riccati equations become numerically singular;
#: above 0.1 the added weight changes the design problem noticeably.
EPSILON_RANGE = (1e-8, 0.1)
#: Relative tolerance of SB10AD's γ bisection.
RICCATI_GTOL = 1e-8
#: Rank threshold relative to the largest singular value for D12 / D21 rank tests.
RANK_RTOL = 1e-10


def _sb10ad():
    slycot = require_slycot(
        "the Riccati H-infinity solver", "(or use solver='lmi', which needs no Slycot)"
    )
    return slycot.sb10ad


def _rank(M: np.ndarray) -> int:
    if M.size == 0:
        return 0
    s = la.svdvals(M)
    return int(np.sum(s > RANK_RTOL * max(float(s[0]), 1.0)))


def regularize(
    P: GeneralizedPlant, epsilon: float | None = None
) -> tuple[GeneralizedPlant, tuple[str, ...]]:
    """Add ``ε u`` outputs / ``ε v`` measurement-noise inputs where needed.

    Returns the (possibly unchanged) plant and notes describing what was added.

    Parameters
    ----------
    P : GeneralizedPlant
        Generalised plant; ``D12`` and ``D21`` are tested for full rank.
    epsilon : float, optional
        Weight ε of the added ``ε u`` outputs and ``ε v`` noise inputs, in
        :data:`EPSILON_RANGE` (default :data:`DEFAULT_EPSILON`).

    Returns
    -------
    tuple of (GeneralizedPlant, tuple of str)
        The regular plant (``P`` itself when nothing was needed) and one note
        per addition.

    Examples
    --------
    >>> from flexjoint.lti import zpk
    >>> from flexjoint.synthesis.plant import mixsyn_plant
    >>> Pr, notes = regularize(mixsyn_plant(zpk(1.0, [], [-1.0]), 2.0, None, 0.5))
    >>> Pr.z_names, notes[0][:20]
    (('w1 S', 'w3 T', 'eps u'), 'D12 rank deficient (')
    """
    eps = DEFAULT_EPSILON if epsilon is None else check_range("epsilon", epsilon, *EPSILON_RANGE)
    b = P.partition()
    A, B1, B2, C1, C2 = b["A"], b["B1"], b["B2"], b["C1"], b["C2"]
    D11, D12, D21, D22 = b["D11"], b["D12"], b["D21"], b["D22"]
    notes = []
    names = list(P.z_names)
    nu, ny = P.ncon, P.nmeas
    if _rank(D12) < nu:
        notes.append(
            f"D12 rank deficient (rank {_rank(D12)} < {nu} controls): added the control "
            f"weight z = ε u with ε = {eps:g} for the Riccati solver"
        )
        C1 = np.vstack([C1, np.zeros((nu, A.shape[0]))])
        D11 = np.vstack([D11, np.zeros((nu, D11.shape[1]))])
        D12 = np.vstack([D12, eps * np.eye(nu)])
        names += ["eps u"] if nu == 1 else [f"eps u{i + 1}" for i in range(nu)]
    if _rank(D21) < ny:
        notes.append(
            f"D21 rank deficient (rank {_rank(D21)} < {ny} measurements): added measurement "
            f"noise ε v with ε = {eps:g} for the Riccati solver"
        )
        B1 = np.hstack([B1, np.zeros((A.shape[0], ny))])
        D11 = np.hstack([D11, np.zeros((D11.shape[0], ny))])
        D21 = np.hstack([D21, eps * np.eye(ny)])
    if not notes:
        return P, ()
    B = np.hstack([B1, B2])
    C = np.vstack([C1, C2])
    D = np.block([[D11, D12], [D21, D22]])
    Pr = GeneralizedPlant(
        P=control.ss(A, B, C, D),
        nmeas=ny,
        ncon=nu,
        z_names=tuple(names),
        G=P.G,
        weights=dict(P.weights),
    )
    return Pr, tuple(notes)


def solve_riccati(
    P: GeneralizedPlant,
    *,
    relax: float = 1.02,
    epsilon: float | None = None,
    gamma: float | None = None,
) -> SolverSolution:
    """Glover–Doyle H-infinity controller via SLICOT ``SB10AD``.

    Parameters
    ----------
    P : GeneralizedPlant
    relax : float
        Controller computed at ``relax·γ_opt``.
    epsilon : float, optional
        Regularisation for singular problems, in :data:`EPSILON_RANGE`
        (default :data:`DEFAULT_EPSILON`).
    gamma : float, optional
        User bound: skip the minimisation and compute a controller at ``gamma``.

    Returns
    -------
    SolverSolution
        ``synthesis_plant`` is the ε-regularised plant SB10AD solved.

    Raises
    ------
    FlexjointError
        Slycot missing.
    SynthesisError
        SB10AD failure (e.g. γ too small, or an assumption such as no
        imaginary-axis zeros violated).

    Examples
    --------
    Needs Slycot (skipped in the doctest run; ``tests/test_synthesis_riccati.py``
    runs the same check when Slycot is installed):

    >>> from flexjoint.lti import zpk
    >>> from flexjoint.synthesis.plant import mixsyn_plant
    >>> P = mixsyn_plant(zpk(1.0, [], [-1.0]), zpk(0.5, [-1.0], [-1e-3]), None, 0.5)
    >>> sol = solve_riccati(P)  # doctest: +SKIP
    >>> bool(0.4 < sol.gamma_opt < 1.0)  # doctest: +SKIP
    True
    """
    sb10ad = _sb10ad()
    Pr, notes = regularize(P, epsilon)
    sysb = ssbal(Pr.P)
    A, B, C, D = (np.asarray(M, dtype=float) for M in (sysb.A, sysb.B, sysb.C, sysb.D))
    n, m = B.shape
    p = C.shape[0]
    ncon, nmeas = Pr.ncon, Pr.nmeas
    t0 = time.perf_counter()
    try:
        if gamma is None:
            out = sb10ad(n, m, p, ncon, nmeas, 1e6, A, B, C, D, job=1, gtol=RICCATI_GTOL)
            g_opt = float(out[0])
            g_des = g_opt * float(relax)
        else:
            g_opt = g_des = float(gamma)
        out = sb10ad(n, m, p, ncon, nmeas, g_des, A, B, C, D, job=4)
    except Exception as exc:  # slycot raises SlycotArithmeticError / ValueError
        detail = " ".join(str(exc).replace("::", " ").split())  # SLICOT text on one line
        hint = (
            " SB10AD needs a regular problem without imaginary-axis plant poles or zeros "
            "in P12/P21 (integrators, undamped modes): use solver='central' (it shifts "
            "imaginary-axis poles by δ for synthesis and verifies on the original plant) "
            "or solver='lmi' (no such assumption)"
        )
        raise SynthesisError(f"Riccati solver (SLICOT SB10AD) failed: {detail}.{hint}") from exc
    solver_time = time.perf_counter() - t0
    K = control.ss(out[1], out[2], out[3], out[4])
    notes = (
        *notes,
        f"Riccati: γ_opt = {g_opt:.6g} (bisection, rtol {RICCATI_GTOL:g}), controller at "
        f"{g_des:.6g}",
    )
    return SolverSolution(
        controller=ssbal(K),
        gamma_opt=g_opt,
        gamma_design=g_des,
        solver_time=solver_time,
        notes=notes,
        synthesis_plant=Pr,
    )
