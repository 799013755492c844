"""Time-domain specifications and the frequency-domain constraints they imply.

The step specs (overshoot, rise time, settling time) and the ramp error are
translated (docs/method.md#specs), through the second-order prototype
``ωn² / (s² + 2ζωn s + ωn²)``, into a damping ratio ζ, the peaks ``Tp0`` and
``Sp0`` of the complementary sensitivity and sensitivity, natural frequencies
``ωn,1`` (rise time) and ``ωn,2`` (settling time), crossover frequencies
``ωc,1``, ``ωc,2`` and the system type with its bound on ``|S*(0)|``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ..errors import InputError, check_positive, check_range

__all__ = [
    "loci_peaks",
    "Constraints",
    "Specs",
    "constraints",
    "crossover_from_natural",
    "damping_from_overshoot",
    "sensitivity_peak",
    "complementary_peak",
]


@dataclass(frozen=True)
class Specs:
    """Time-domain specifications of a closed loop (docs/method.md#specs).

    Parameters
    ----------
    overshoot : float
        Maximum step overshoot as a fraction of the final value, in ``(0, 1)``.
        Exactly 0 is rejected: the damping formula needs ``ln(overshoot)``;
        use a small positive target such as ``0.001`` for "no overshoot".
    rise_time : float
        Maximum 10 %→90 % rise time (s), ``> 0``.
    settling_time : float
        Maximum settling time (s) into the band ``settling_band``; must be
        ``>= rise_time``.
    settling_band : float, optional
        Relative half-width α of the settling band, in ``(0, 0.5)`` (default 0.05).
    ramp_error : float or None, optional
        Maximum steady-state error to a ramp of slope ``R0``, ``> 0``; ``None``
        for no ramp specification.
    Kd : float, optional
        Feedback (sensor) gain ``Kd > 0`` (default 1).
    R0 : float, optional
        Ramp slope ``R0 > 0`` (default 1).
    type : int or None, optional
        Required system type ``ν + p`` (integrators in the loop), in ``{0, 1, 2, 3}``.
        ``None``: 1 if a ramp error is specified (a finite non-zero ramp error
        needs type 1), otherwise 0.

    Examples
    --------
    >>> s = Specs(overshoot=0.1, rise_time=0.5, settling_time=1.5, ramp_error=1e-4)
    >>> s.system_type
    1
    >>> Specs(overshoot=0.0, rise_time=0.2, settling_time=0.5)
    Traceback (most recent call last):
    ...
    flexjoint.errors.InputError: overshoot: must lie in (0, 1); exactly 0 gives no damping ratio \
(zeta = |ln s| / sqrt(pi^2 + ln^2 s) needs s > 0): use a small positive target such as 0.001
    """

    overshoot: float
    rise_time: float
    settling_time: float
    settling_band: float = 0.05
    ramp_error: float | None = None
    Kd: float = 1.0
    R0: float = 1.0
    type: int | None = None

    def __post_init__(self) -> None:
        if self.overshoot == 0:
            raise InputError(
                "overshoot",
                "must lie in (0, 1); exactly 0 gives no damping ratio "
                "(zeta = |ln s| / sqrt(pi^2 + ln^2 s) needs s > 0): "
                "use a small positive target such as 0.001",
            )
        check_range("overshoot", self.overshoot, 0.0, 1.0, lo_open=True, hi_open=True)
        check_positive("rise_time", self.rise_time)
        check_positive("settling_time", self.settling_time)
        if self.settling_time < self.rise_time:
            raise InputError(
                "settling_time",
                f"must be >= rise_time = {self.rise_time:g} s, got {self.settling_time:g} s",
            )
        check_range("settling_band", self.settling_band, 0.0, 0.5, lo_open=True, hi_open=True)
        if self.ramp_error is not None:
            check_positive("ramp_error", self.ramp_error)
        check_positive("Kd", self.Kd)
        check_positive("R0", self.R0)
        if self.type is not None:
            if isinstance(self.type, bool) or not isinstance(self.type, int):
                raise InputError("type", f"must be an integer in {{0, 1, 2, 3}}, got {self.type!r}")
            if not 0 <= self.type <= 3:
                raise InputError("type", f"must be an integer in {{0, 1, 2, 3}}, got {self.type}")
            if self.type == 0 and self.ramp_error is not None:
                raise InputError(
                    "type",
                    "type 0 has an infinite ramp error; a ramp_error spec needs type >= 1",
                )

    @property
    def system_type(self) -> int:
        """Required system type ``ν + p`` (explicit, or derived from the ramp spec)."""
        if self.type is not None:
            return self.type
        return 1 if self.ramp_error is not None else 0


@dataclass(frozen=True)
class Constraints:
    """Frequency-domain constraints derived from :class:`Specs` (docs/method.md#specs).

    Attributes
    ----------
    zeta : float
        Damping ratio of the prototype from the overshoot.
    Tp0, Sp0 : float
        Bounds on the peaks of ``|T|`` and ``|S|`` (absolute); ``*_dB`` in dB.
    omega_n1, omega_n2, omega_n : float
        Natural frequencies from rise time, settling time and their maximum.
    omega_c1, omega_c2, omega_c : float
        Corresponding crossover frequencies of the prototype's open loop.
    system_type : int
        Number of integrators ``ν + p`` the loop needs.
    S0_bound : float or None
        Bound on ``|S*(0)|`` with ``S(s) = s^(ν+p) S*(s)`` when the ramp error
        is specified and the type is 1 (``|e_r∞| = Kd |S*(0)| R0``); ``None``
        otherwise (no ramp spec, or type >= 2 where the ramp error is 0).
    specs : Specs
        The specifications these constraints came from.
    """

    zeta: float
    Tp0: float
    Tp0_dB: float
    Sp0: float
    Sp0_dB: float
    omega_n1: float
    omega_n2: float
    omega_n: float
    omega_c1: float
    omega_c2: float
    omega_c: float
    system_type: int
    S0_bound: float | None
    specs: Specs


def damping_from_overshoot(overshoot: float) -> float:
    """Damping ratio ``ζ = |ln ŝ| / sqrt(π² + ln² ŝ)`` of the prototype.

    (The study prints this formula with a stray factor,
    docs/inconsistencies.md#zeta-formula-factor.)

    Parameters
    ----------
    overshoot : float
        Step overshoot ``ŝ`` as a fraction of the final value, in ``(0, 1)``.

    Returns
    -------
    float
        Damping ratio ζ of the second-order prototype.

    Examples
    --------
    >>> round(damping_from_overshoot(0.1), 4)
    0.5912
    """
    s = check_range("overshoot", overshoot, 0.0, 1.0, lo_open=True, hi_open=True)
    ln = math.log(s)
    return abs(ln) / math.sqrt(math.pi**2 + ln * ln)


def complementary_peak(zeta: float) -> float:
    """Resonance peak ``Tp0 = 1 / (2ζ sqrt(1 − ζ²))`` of the prototype.

    For ``ζ >= 1/sqrt(2)`` the prototype has no resonance and the peak is 1.

    Parameters
    ----------
    zeta : float
        Damping ratio of the prototype, ``> 0``.

    Returns
    -------
    float
        ``Tp0`` (absolute, not dB).

    Examples
    --------
    >>> round(complementary_peak(damping_from_overshoot(0.1)), 4)
    1.0487
    """
    z = check_positive("zeta", zeta)
    if z >= 1.0 / math.sqrt(2.0):
        return 1.0
    return 1.0 / (2.0 * z * math.sqrt(1.0 - z * z))


def sensitivity_peak(zeta: float) -> float:
    """Peak of ``|S|`` of the prototype, (1.11).

    ``Sp0 = 2ζ sqrt(2 + 4ζ² + 2 sqrt(1 + 8ζ²)) / (sqrt(1 + 8ζ²) + 4ζ² − 1)``.

    Parameters
    ----------
    zeta : float
        Damping ratio of the prototype, ``> 0``.

    Returns
    -------
    float
        ``Sp0`` (absolute, not dB).

    Examples
    --------
    >>> round(sensitivity_peak(damping_from_overshoot(0.1)), 4)
    1.3611
    """
    z = check_positive("zeta", zeta)
    r = math.sqrt(1.0 + 8.0 * z * z)
    return 2.0 * z * math.sqrt(2.0 + 4.0 * z * z + 2.0 * r) / (r + 4.0 * z * z - 1.0)


def crossover_from_natural(omega_n: float, zeta: float) -> float:
    """Open-loop crossover ``ωc = ωn sqrt(sqrt(1 + 4ζ⁴) − 2ζ²)`` of the prototype.

    The open loop of the prototype is ``ωn² / (s (s + 2ζωn))``; solving
    ``|L(jωc)| = 1`` gives this formula. The study prints ``sqrt(1 − 4ζ⁴)``,
    a typo: only ``1 + 4ζ⁴`` reproduces its own ``ωc,1 = 1.79`` rad/s
    (docs/inconsistencies.md#wc-formula-typo).

    Parameters
    ----------
    omega_n : float
        Natural frequency of the prototype [rad/s], ``> 0``.
    zeta : float
        Damping ratio of the prototype, ``> 0``.

    Returns
    -------
    float
        Crossover frequency ``ωc`` [rad/s].

    Examples
    --------
    >>> round(crossover_from_natural(2.4797, 0.5912), 2)
    1.79
    """
    wn = check_positive("omega_n", omega_n)
    z = check_positive("zeta", zeta)
    return wn * math.sqrt(math.sqrt(1.0 + 4.0 * z**4) - 2.0 * z * z)


def _db(x: float) -> float:
    return 20.0 * math.log10(x)


def constraints(specs: Specs) -> Constraints:
    """Frequency-domain constraints implied by ``specs`` (docs/method.md#specs).

    * ``ζ`` from the overshoot, ``Tp0`` and ``Sp0`` (1.11) from ζ;
    * ``ωn,1 = 1 / (tr sqrt(1 − ζ²))`` (rise time),
      ``ωn,2 = −ln α / (ts ζ)`` (settling time, band α);
    * ``ωc,i`` from :func:`crossover_from_natural`; ``ωn``, ``ωc`` the maxima;
    * system type and ``|S*(0)| <= e_r / (Kd R0)`` for a type-1 loop.

    Parameters
    ----------
    specs : Specs
        Time-domain specifications (overshoot, rise and settling time [s],
        optional ramp error).

    Returns
    -------
    Constraints

    Examples
    --------
    >>> c = constraints(Specs(0.1, 0.5, 1.5, ramp_error=1e-4))
    >>> round(c.zeta, 4), round(c.Tp0, 4), round(c.Sp0, 4), round(c.omega_c, 4)
    (0.5912, 1.0487, 1.3611, 2.4388)
    """
    if not isinstance(specs, Specs):
        raise InputError("specs", f"must be a Specs instance, got {type(specs).__name__}")
    z = damping_from_overshoot(specs.overshoot)
    Tp0 = complementary_peak(z)
    Sp0 = sensitivity_peak(z)
    wn1 = 1.0 / (specs.rise_time * math.sqrt(1.0 - z * z))
    wn2 = -math.log(specs.settling_band) / (specs.settling_time * z)
    wc1 = crossover_from_natural(wn1, z)
    wc2 = crossover_from_natural(wn2, z)
    typ = specs.system_type
    s0 = None
    if specs.ramp_error is not None and typ == 1:
        s0 = specs.ramp_error / (specs.Kd * specs.R0)
    return Constraints(
        zeta=z,
        Tp0=Tp0,
        Tp0_dB=_db(Tp0),
        Sp0=Sp0,
        Sp0_dB=_db(Sp0),
        omega_n1=wn1,
        omega_n2=wn2,
        omega_n=max(wn1, wn2),
        omega_c1=wc1,
        omega_c2=wc2,
        omega_c=max(wc1, wc2),
        system_type=typ,
        S0_bound=s0,
        specs=specs,
    )


def loci_peaks(overshoot: float | None) -> tuple[float | None, float | None]:
    """``(Tp0, Sp0)`` of an overshoot requirement (1.11), ``(None, None)`` without one.

    The peaks of the constant-|T| and constant-|S| loci a Nichols chart draws
    for the requirement: ``Tp0`` and ``Sp0`` of the damping the overshoot implies.

    Parameters
    ----------
    overshoot : float or None
        Overshoot requirement as a fraction (0.1 = 10 %); ``None`` or a value
        outside ``(0, 1)`` gives ``(None, None)``.

    Returns
    -------
    (float or None, float or None)

    Examples
    --------
    >>> [round(x, 4) for x in loci_peaks(0.1)]
    [1.0487, 1.3611]
    >>> loci_peaks(None)
    (None, None)
    """
    if overshoot is None or not 0 < overshoot < 1:
        return None, None
    z = damping_from_overshoot(overshoot)
    return complementary_peak(z), sensitivity_peak(z)
