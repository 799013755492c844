"""The robustness envelope: the nested loop over the uncertainty box and the inertia range.

The box is the study's Table 5.1 (``Jm``, ``Kt`` +-5 %, ``Kr`` +-10 %, ``d`` +-30 %,
``fm`` +-10 %, ``0.05 <= f <= 0.1``) together with the whole link-inertia range
``Jl in [Jl,min, Jl,max]`` of the poses (docs/method.md#robustness); its
Latin-hypercube samples go through the batch engine
(:func:`flexjoint.robustness.batch.evaluate`: internal stability and exact step
metrics of every sample at once) with the controllers fixed.
"""

from __future__ import annotations

import time
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..analysis.loops import LoopBlocks
from ..errors import InputError
from ..models import MotorLinkParams
from ..robustness import UncertainBox
from ..robustness.batch import evaluate
from ..robustness.sweep import latin_hypercube

__all__ = ["DEFAULT_BOX", "Envelope", "robustness_envelope"]

#: Table 5.1 without its Jl row, plus the link-inertia range of the poses (chapter 6).
DEFAULT_BOX: dict[str, dict[str, float]] = {
    "Jm": {"rel": 0.05},
    "Kt": {"rel": 0.05},
    "Kr": {"rel": 0.10},
    "d": {"rel": 0.30},
    "fm": {"rel": 0.10},
    "f": {"low": 0.05, "high": 0.1},
    "Jl": {"low": 122.082355609927, "high": 1647.77302847327},
}


@dataclass(frozen=True)
class Envelope:
    """Per-sample results (arrays of shape ``(n,)``) and the summary.

    ``passed`` is internal stability and every given requirement (overshoot,
    rise time, settling time of the motor angle, reference -> ``qm``).
    """

    values: dict[str, np.ndarray]
    stable: np.ndarray
    overshoot: np.ndarray
    rise_time: np.ndarray
    settling_time: np.ndarray
    passed: np.ndarray
    seconds: float
    box: tuple[str, ...]

    @property
    def n(self) -> int:
        """Number of samples."""
        return int(self.stable.size)

    def summary(self) -> dict[str, Any]:
        """Counts and worst values (NaN-free: unstable samples are counted, not averaged)."""
        st = self.stable
        return {
            "samples": self.n,
            "stable": int(st.sum()),
            "passed": int(self.passed.sum()),
            "overshoot_max": float(np.max(self.overshoot[st])) if st.any() else float("nan"),
            "rise_time_max": float(np.max(self.rise_time[st])) if st.any() else float("nan"),
            "seconds": self.seconds,
        }


def robustness_envelope(
    params: MotorLinkParams,
    blocks: LoopBlocks,
    Gc_v: Any,
    Gc_p: Any,
    requirements: Any = None,
    *,
    samples: int = 256,
    seed: int = 0,
    box: Mapping[str, Mapping[str, float]] | None = None,
) -> Envelope:
    """Evaluate the nested loop on Latin-hypercube samples of the box.

    Parameters
    ----------
    params : MotorLinkParams
        The nominal joint.
    blocks : LoopBlocks
        Loop blocks (``Kt`` is the nominal of the sampled ``Kt``).
    Gc_v, Gc_p : Zpk or control.LTI
        The fixed controllers (Kc included).
    requirements : flexjoint.design.schema.Requirements, optional
        What a sample must meet (besides internal stability).
    samples : int
        Number of samples, ``>= 8``.
    seed : int
        Seed of the Latin hypercube.
    box : mapping, optional
        ``name -> {rel | low, high}`` (:meth:`UncertainBox.from_spec`); default
        :data:`DEFAULT_BOX`.

    Returns
    -------
    Envelope

    Examples
    --------
    >>> from flexjoint.models import load_parameter_set
    >>> from flexjoint.study.printed import printed_tf
    >>> env = robustness_envelope(load_parameter_set("comau_axis1"), LoopBlocks(Kt=1.0536),
    ...                           printed_tf("4.13"), printed_tf("4.23"), samples=16)
    >>> env.n, int(env.stable.sum())
    (16, 16)
    """
    if isinstance(samples, bool) or not isinstance(samples, int) or samples < 8:
        raise InputError("view.samples", f"must be an integer >= 8, got {samples!r}")
    ub = UncertainBox.from_spec(params, blocks.Kt, DEFAULT_BOX if box is None else box)
    sm = latin_hypercube(ub, samples, seed)
    t0 = time.perf_counter()
    r = evaluate(sm.values, Gc_v, Gc_p, Gs=blocks.Gs, Kd=blocks.Kd, Gr=blocks.Gr)
    stable = r.stable & r.velocity_stable
    passed = stable.copy()
    if requirements is not None:
        with np.errstate(invalid="ignore"):
            for limit, value in (
                (requirements.overshoot_max, r.overshoot),
                (requirements.rise_time_max, r.rise_time),
                (requirements.settling_time_max, r.settling_time),
            ):
                if limit is not None:
                    passed &= value <= limit
    return Envelope(
        values={k: np.asarray(v) for k, v in sm.values.items()},
        stable=stable,
        overshoot=r.overshoot,
        rise_time=r.rise_time,
        settling_time=r.settling_time,
        passed=passed,
        seconds=time.perf_counter() - t0,
        box=tuple(ub.describe()),
    )
