"""Optional compiled backends, resolved in one place.

flexjoint runs on NumPy, SciPy, python-control and cvxpy alone.  Slycot (the
SLICOT wrappers, e.g. SB10AD) is optional, installed with the extra
``flexjoint[slicot]``; it enables the ``"riccati"`` synthesis solver and the
Riccati cross-checks of the study reproduction.  Every module asks here
instead of probing the import itself.
"""

from __future__ import annotations

import functools
from types import ModuleType

from .errors import FlexjointError

__all__ = ["SLYCOT_EXTRA", "have_slycot", "require_slycot"]

#: The optional extra that installs Slycot.
SLYCOT_EXTRA = "flexjoint[slicot]"


@functools.cache
def have_slycot() -> bool:
    """Whether Slycot can be imported (probed once, then cached).

    An installed but broken Slycot (its import fails) counts as absent.

    Returns
    -------
    bool
        ``True`` if ``import slycot`` succeeds.

    Examples
    --------
    >>> isinstance(have_slycot(), bool)
    True
    >>> have_slycot() is have_slycot()  # cached: the import is tried once
    True
    """
    try:
        import slycot  # noqa: F401
    except ImportError:
        return False
    return True


def require_slycot(what: str, hint: str = "") -> ModuleType:
    """Return the ``slycot`` module, or raise a clear error naming the extra.

    The import is attempted on every call (not cached), so a process that
    hides Slycot after :func:`have_slycot` was asked still gets this error
    rather than an ``ImportError``.

    Parameters
    ----------
    what : str
        What needs Slycot, e.g. ``"the Riccati H-infinity solver"``; starts
        the message.
    hint : str, optional
        Appended to the message, e.g. the Slycot-free alternative.

    Returns
    -------
    module
        The imported ``slycot`` package.

    Raises
    ------
    FlexjointError
        Slycot cannot be imported; the message names ``pip install
        flexjoint[slicot]``.

    Examples
    --------
    >>> import sys
    >>> saved = sys.modules.get("slycot")
    >>> sys.modules["slycot"] = None  # make the import fail
    >>> try:
    ...     require_slycot("Riccati", "(or use 'lmi')")
    ... except FlexjointError as exc:
    ...     print(exc)
    Riccati needs Slycot: install it with `pip install flexjoint[slicot]` (or use 'lmi')
    >>> if saved is None:
    ...     del sys.modules["slycot"]
    ... else:
    ...     sys.modules["slycot"] = saved
    """
    try:
        import slycot
    except ImportError as exc:
        tail = f" {hint}" if hint else ""
        raise FlexjointError(
            f"{what} needs Slycot: install it with `pip install {SLYCOT_EXTRA}`{tail}"
        ) from exc
    return slycot
