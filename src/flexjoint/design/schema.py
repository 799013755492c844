"""The design config schema: what a nested design needs, validated on construction.

:class:`DesignConfig` holds the plant parameters, the loop blocks and one
:class:`LoopSpec` per loop (weights, post-processing, requirements). The TOML
reader is :mod:`flexjoint.design.config`; the job is
:func:`flexjoint.design.job.design_nested`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import control
import numpy as np

from ..analysis.loops import LoopBlocks
from ..analysis.metrics import StepMetrics
from ..errors import InputError, check_positive, check_range
from ..lti import minreal_ss, to_zpk
from ..models import MotorLinkParams, motor_to_link_ss, motorlink_ss
from ..shaping.weights import w1mod

__all__ = ["MAX_ROOT", "DesignConfig", "KcSearch", "LoopSpec", "PostProcessing", "Requirements"]

#: Largest frequency a config may name [rad/s]: a root of a weight, a
#: post-processing pole or pair frequency (beyond it the synthesis is at round-off).
MAX_ROOT = 1e9


@dataclass(frozen=True)
class Requirements:
    """Time-domain requirements a loop is checked against (``None``: not checked).

    Examples
    --------
    >>> Requirements(overshoot_max=0.01, rise_time_max=0.2).rise_time_max
    0.2
    """

    overshoot_max: float | None = None
    rise_time_max: float | None = None
    settling_time_max: float | None = None

    def __post_init__(self) -> None:
        if self.overshoot_max is not None:
            # a fraction (0.01 = 1 %); 10 meaning "10 %" would silently allow 1000 %
            check_range("requirements.overshoot_max", self.overshoot_max, 0.0, 1.0, hi_open=True)
        for name in ("rise_time_max", "settling_time_max"):
            v = getattr(self, name)
            if v is not None:
                check_positive(f"requirements.{name}", v)

    def describe(self, scale: float = 1.0) -> str:
        """The requirements as text, e.g. ``overshoot <= 0.8 %, rise time <= 0.16 s``."""
        parts = []
        if self.overshoot_max is not None:
            parts.append(f"overshoot <= {100 * scale * self.overshoot_max:.3g} %")
        if self.rise_time_max is not None:
            parts.append(f"rise time <= {scale * self.rise_time_max:.3g} s")
        if self.settling_time_max is not None:
            parts.append(f"settling time <= {scale * self.settling_time_max:.3g} s")
        return ", ".join(parts) or "no requirements"

    def check(self, m: StepMetrics, scale: float = 1.0) -> dict[str, dict[str, Any]]:
        """Each requirement with the measured value and a pass flag against
        ``scale`` times the limit (``scale < 1``: with a safety margin)."""
        out: dict[str, dict[str, Any]] = {}
        pairs = (
            ("overshoot", self.overshoot_max, m.overshoot),
            ("rise_time", self.rise_time_max, m.rise_time),
            ("settling_time", self.settling_time_max, m.settling_time),
        )
        for name, limit, value in pairs:
            if limit is not None:
                out[name] = {"limit": limit, "value": value, "passed": bool(value <= scale * limit)}
        return out


@dataclass(frozen=True)
class KcSearch:
    """Search for the largest loop gain ``Kc`` in ``[lo, hi]`` that keeps the loop
    stable, meets :attr:`LoopSpec.requirements` (and the link requirements) with
    the safety factor applied to every limit (``safety = 0.8``: aim at 80 % of
    each limit, so the final design meets its requirements with a margin), and
    the margin floors.

    Examples
    --------
    >>> KcSearch(lo=0.1, hi=10.0).points
    25
    """

    lo: float = 0.1
    hi: float = 10.0
    points: int = 25
    phase_margin_min: float = 45.0
    gain_margin_min_db: float = 6.0
    safety: float = 0.8

    def __post_init__(self) -> None:
        check_range("kc_search.safety", self.safety, 0.0, 1.0, lo_open=True)
        check_positive("kc_search.lo", self.lo)
        check_positive("kc_search.hi", self.hi)
        if self.hi <= self.lo:
            raise InputError("kc_search.hi", f"must be > lo = {self.lo:g}, got {self.hi:g}")
        if not isinstance(self.points, int) or not 3 <= self.points <= 400:
            raise InputError(
                "kc_search.points", f"must be an integer in [3, 400], got {self.points!r}"
            )
        check_positive("kc_search.phase_margin_min", self.phase_margin_min, allow_zero=True)
        check_positive("kc_search.gain_margin_min_db", self.gain_margin_min_db, allow_zero=True)


@dataclass(frozen=True)
class PostProcessing:
    """The study's controller post-processing (docs/method.md#post-processing), in its order.

    Parameters
    ----------
    remove_pairs_below : float, optional
        Step 1: drop real pole-zero pairs below this frequency (rad/s).
    cancel_rtol : float, optional
        Cancel pole-zero pairs that coincide to this relative tolerance.
    integrator : bool
        Step 2: move the lowest pole to the origin.
    fast_pole : float, optional
        Step 3: replace the fastest real pole, if faster than this, by ``-fast_pole``.
    kc : float, optional
        Step 4: fixed gain; ignored when ``kc_search`` is given.
    kc_search : KcSearch, optional
    """

    remove_pairs_below: float | None = None
    cancel_rtol: float | None = 1e-4
    integrator: bool = False
    fast_pole: float | None = None
    kc: float = 1.0
    kc_search: KcSearch | None = None

    def __post_init__(self) -> None:
        for name in ("remove_pairs_below", "fast_pole"):  # frequencies [rad/s]
            v = getattr(self, name)
            if v is not None:
                check_range(f"post.{name}", v, 0.0, MAX_ROOT, lo_open=True)
        if self.cancel_rtol is not None:
            check_range("post.cancel_rtol", self.cancel_rtol, 0.0, 1.0, lo_open=True, hi_open=True)
        check_positive("post.kc", self.kc)


@dataclass(frozen=True)
class LoopSpec:
    """Weights, post-processing and requirements of one loop.

    ``W1`` is the sensitivity weight as designed (poles at the origin allowed);
    the synthesis uses ``W1mod = W1 s^k/(s+lam)^k`` (1.27) with ``k`` its number of
    poles at the origin. ``W2`` is the synthesis weight on ``T`` (``W2mod``,
    1.28); ``W3`` an optional weight on ``K S``. ``WS``/``WT`` are verification
    weights reported with the result.
    """

    W1: control.LTI
    lam: float
    W2: control.LTI | float
    W3: control.LTI | float | None = None
    post: PostProcessing = field(default_factory=PostProcessing)
    requirements: Requirements = field(default_factory=Requirements)
    WS: control.LTI | None = None
    WT: control.LTI | None = None
    link_requirements: Requirements | None = None

    def __post_init__(self) -> None:
        check_positive("lam", self.lam)

    def w1mod(self) -> control.TransferFunction:
        """The synthesis-ready ``W1mod`` (1.27)."""
        p = to_zpk(control.tf(self.W1), cancel_rtol=0.0).poles
        k = int(np.sum(np.abs(p) < 1e-12))
        return control.tf(self.W1) if k == 0 else w1mod(control.tf(self.W1), k, self.lam)


@dataclass(frozen=True)
class DesignConfig:
    """Everything the nested design needs (see :mod:`flexjoint.design.config` for TOML).

    The plant is either the physical joint (``params``: the motor-link model
    (4.1)-(4.2), with the link output) or a given python-control ``plant``
    (torque -> motor speed), optionally with ``link`` (motor angle -> link
    angle, in motor units unless ``link_scale`` says otherwise).

    Parameters
    ----------
    params : MotorLinkParams or None
        Physical parameters; ``None`` when ``plant`` is given.
    blocks : LoopBlocks
        Actuator, sensor and filter blocks (``Kt``, ``Gs``, ``Gf``).
    velocity, position : LoopSpec
        Weights, post-processing and requirements per loop.
    solver : str
        Synthesis solver (``"central"``, ``"lmi"``, ``"riccati"``, ``"lmi-central"``).
    relax : float
        The controller is built at ``relax`` times the optimal γ.
    name, parameter_set : str
        Labels written to the outputs.
    plant : control.LTI, optional
        Torque -> motor speed plant (overrides ``params``).
    link : control.LTI, optional
        Motor angle -> link angle, for the link-output metrics.
    link_scale : float, optional
        Gain applied to the link angle (default: ``params.Kr``, or 1 with ``plant``).

    Examples
    --------
    >>> from flexjoint.design.config import default_config
    >>> default_config().solver
    'central'
    >>> default_config().velocity_plant().nstates
    3
    """

    params: MotorLinkParams | None
    blocks: LoopBlocks
    velocity: LoopSpec
    position: LoopSpec
    solver: str = "central"
    relax: float = 1.02
    name: str = "design"
    parameter_set: str = ""
    plant: control.LTI | None = None
    link: control.LTI | None = None
    link_scale: float | None = None

    def __post_init__(self) -> None:
        if self.params is None and self.plant is None:
            raise InputError("plant", "give the physical parameters or a plant")
        if self.plant is not None and not isinstance(self.plant, control.LTI):
            raise InputError("plant", f"must be a python-control LTI object, got {self.plant!r}")
        if self.link is not None and not isinstance(self.link, control.LTI):
            raise InputError("link", f"must be a python-control LTI object, got {self.link!r}")
        if self.link_scale is not None:
            check_positive("link_scale", self.link_scale)

    def velocity_plant(self) -> control.StateSpace:
        """The velocity-loop plant (torque -> motor speed), minimal and balanced."""
        if self.plant is not None:
            return minreal_ss(control.ss(self.plant))
        return motorlink_ss(self.params, "qm_dot")

    def link_plant(self) -> control.StateSpace | None:
        """Motor angle -> link angle, or ``None`` without a link model."""
        if self.link is not None:
            return minreal_ss(control.ss(self.link))
        if self.plant is None and self.params is not None:
            return motor_to_link_ss(self.params)
        return None

    def link_gain(self) -> float:
        """Gain applied to the link angle (``Kr``: motor units)."""
        if self.link_scale is not None:
            return float(self.link_scale)
        return float(self.params.Kr) if self.plant is None and self.params is not None else 1.0
