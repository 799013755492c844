"""Tests of the optional-backend resolver."""

from __future__ import annotations

import importlib.util
import sys

import pytest

from flexjoint.backends import SLYCOT_EXTRA, have_slycot, require_slycot
from flexjoint.errors import FlexjointError


def test_have_slycot_matches_the_import_and_is_cached():
    assert have_slycot() is (importlib.util.find_spec("slycot") is not None)
    assert have_slycot.cache_info().currsize == 1


def test_require_slycot_names_the_extra(monkeypatch):
    monkeypatch.setitem(sys.modules, "slycot", None)  # makes `import slycot` fail
    with pytest.raises(
        FlexjointError, match=r"^the X needs Slycot: .*pip install flexjoint\[slicot\]` \(hint\)$"
    ):
        require_slycot("the X", "(hint)")
    assert SLYCOT_EXTRA == "flexjoint[slicot]"


@pytest.mark.slycot
def test_require_slycot_returns_the_module():
    assert hasattr(require_slycot("the X"), "sb10ad")
