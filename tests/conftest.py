"""Shared fixtures and markers."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import pytest

HAS_SLYCOT = importlib.util.find_spec("slycot") is not None
SHARED = Path(__file__).resolve().parents[2] / "shared"


def pytest_collection_modifyitems(config, items):
    skip = pytest.mark.skip(reason="Slycot is not installed (optional extra flexjoint[slicot])")
    for item in items:
        if "slycot" in item.keywords and not HAS_SLYCOT:
            item.add_marker(skip)
