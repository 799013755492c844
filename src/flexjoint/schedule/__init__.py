"""Controllers that follow the link inertia: affine LPV loops in p = 1/Jl and their
Lyapunov certificates (any rate, a bounded rate of variation, L2 gain).

* :mod:`.lpv` — :class:`AffineLPV` (``M(p) = M0 + p M1``), one fixed balancing
  for both vertices, :func:`from_frozen` with an affinity check;
* :mod:`.certificate` — quadratic stability, parameter-dependent Lyapunov
  functions under ``|p'| <= rate`` (multi-convexity), the largest certified
  rate, bounded-real L2 gains;
* :mod:`.lmi` — the normalised problem and its cvxpy + Clarabel LMIs;
* :mod:`.recheck` — every certificate re-checked with numpy in the original states.
"""

from .certificate import (
    GainCertificate,
    GainCurve,
    RateResult,
    StabilityCertificate,
    l2_gain,
    l2_gain_curve,
    max_certified_rate,
    quadratic_stability,
    rate_certificate,
)
from .lpv import AffineLPV, from_frozen
from .recheck import Recheck, lmi_blocks, recheck

__all__ = [
    "AffineLPV",
    "GainCertificate",
    "GainCurve",
    "RateResult",
    "Recheck",
    "StabilityCertificate",
    "from_frozen",
    "l2_gain",
    "l2_gain_curve",
    "lmi_blocks",
    "max_certified_rate",
    "quadratic_stability",
    "rate_certificate",
    "recheck",
]
