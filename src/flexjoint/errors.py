"""Exceptions and small input checks shared by every module.

Every user-facing error names the offending field and, where there is one, the
allowed range, so the CLI can print it as one clear line instead of a traceback.
"""

from __future__ import annotations

import math
from numbers import Real
from typing import Any

__all__ = [
    "FlexjointError",
    "InputError",
    "SynthesisError",
    "VerificationError",
    "check_finite",
    "check_positive",
    "check_range",
    "with_context",
]


class FlexjointError(Exception):
    """Base class of every error flexjoint raises on purpose."""


class InputError(FlexjointError, ValueError):
    """Bad input: a value, a config field or a model that is out of range.

    Parameters
    ----------
    field : str
        Name of the offending field (dotted path for config entries).
    message : str
        What is wrong and what would be allowed.

    Examples
    --------
    >>> raise InputError("specs.overshoot", "must lie in (0, 1), got 1.5")
    Traceback (most recent call last):
    ...
    flexjoint.errors.InputError: specs.overshoot: must lie in (0, 1), got 1.5
    """

    def __init__(self, field: str, message: str) -> None:
        self.field = field
        self.message = message
        super().__init__(f"{field}: {message}")

    def __reduce__(self) -> tuple[type, tuple[str, str]]:
        # picklable as (field, message): errors raised in worker processes
        # (benchmark scoring, batch chunks, Dask) reach the caller intact
        return (type(self), (self.field, self.message))


class SynthesisError(FlexjointError):
    """An H-infinity synthesis failed (infeasible gamma, solver failure)."""


class VerificationError(FlexjointError):
    """A computed result failed its own independent verification."""


def _as_float(field: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, Real):
        raise InputError(field, f"must be a real number, got {value!r}")
    x = float(value)
    if math.isnan(x):
        raise InputError(field, "must be a number, got NaN")
    return x


def check_finite(field: str, value: Any) -> float:
    """Return ``value`` as a float, or raise :class:`InputError` if not finite.

    Parameters
    ----------
    field : str
        Name of the input, used in the error message (e.g. ``"Jm"``).
    value : real number
        The value to check; ``bool``, non-real, NaN and ±inf are refused.

    Returns
    -------
    float
        ``value`` converted to ``float``.

    Examples
    --------
    >>> check_finite("Jm", 0.005)
    0.005
    """
    x = _as_float(field, value)
    if not math.isfinite(x):
        raise InputError(field, f"must be finite, got {x}")
    return x


def check_positive(field: str, value: Any, *, allow_zero: bool = False) -> float:
    """Return ``value`` as a float, or raise if it is not (strictly) positive.

    Parameters
    ----------
    field : str
        Name of the input, used in the error message.
    value : real number
        The value to check; must be finite.
    allow_zero : bool
        Accept ``0`` as well (the bound becomes ``>= 0`` instead of ``> 0``).

    Returns
    -------
    float
        ``value`` converted to ``float``.

    Examples
    --------
    >>> check_positive("k", 100)
    100.0
    >>> check_positive("f", 0.0, allow_zero=True)
    0.0
    """
    x = check_finite(field, value)
    if x < 0 or (x == 0 and not allow_zero):
        bound = ">= 0" if allow_zero else "> 0"
        raise InputError(field, f"must be {bound}, got {x}")
    return x


def check_range(
    field: str,
    value: Any,
    lo: float,
    hi: float,
    *,
    lo_open: bool = False,
    hi_open: bool = False,
) -> float:
    """Return ``value`` as a float if it lies in the stated interval.

    Parameters
    ----------
    field : str
        Name of the input, used in the error message.
    value : real number
        The value to check; NaN is refused.
    lo, hi : float
        Lower and upper bounds of the interval.
    lo_open, hi_open : bool
        Exclude the lower (upper) bound itself from the interval.

    Returns
    -------
    float
        ``value`` converted to ``float``.

    Examples
    --------
    >>> check_range("overshoot", 0.1, 0.0, 1.0, lo_open=True, hi_open=True)
    0.1
    """
    x = _as_float(field, value)
    below = x <= lo if lo_open else x < lo
    above = x >= hi if hi_open else x > hi
    if below or above:
        interval = f"{'(' if lo_open else '['}{lo:g}, {hi:g}{')' if hi_open else ']'}"
        raise InputError(field, f"must lie in {interval}, got {x:g}")
    return x


def with_context(exc: FlexjointError, context: str) -> FlexjointError:
    """The same kind of error as ``exc`` with ``context`` put before its message.

    An :class:`InputError` keeps its field (so the command line still names it and
    exits with status 2); every other :class:`FlexjointError` keeps its class, so
    callers can still catch a :class:`SynthesisError` or a
    :class:`VerificationError` by type. Raise the result ``from exc``.

    Parameters
    ----------
    exc : FlexjointError
        The error to re-raise.
    context : str
        What was being done, e.g. ``"reproduction of chapter 4 failed"``.

    Returns
    -------
    FlexjointError
        A new exception of the same class.

    Examples
    --------
    >>> e = with_context(InputError("Jm", "must be > 0, got -1"), "chapter 4")
    >>> type(e).__name__, e.field, str(e)
    ('InputError', 'Jm', 'Jm: chapter 4: must be > 0, got -1')
    >>> type(with_context(SynthesisError("gamma infeasible"), "velocity loop")).__name__
    'SynthesisError'
    """
    if isinstance(exc, InputError):
        return InputError(exc.field, f"{context}: {exc.message}")
    try:
        return type(exc)(f"{context}: {exc}")
    except TypeError:  # a subclass with another constructor: keep the base class
        return FlexjointError(f"{context}: {exc}")
