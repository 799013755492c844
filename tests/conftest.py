"""Shared fixtures and markers."""

from __future__ import annotations

from pathlib import Path

import control
import numpy as np
import pytest

from flexjoint.backends import have_slycot

HAS_SLYCOT = have_slycot()
SHARED = Path(__file__).resolve().parents[2] / "shared"


def pytest_collection_modifyitems(config, items):
    skip = pytest.mark.skip(reason="Slycot is not installed (optional extra flexjoint[slicot])")
    for item in items:
        if "slycot" in item.keywords and not HAS_SLYCOT:
            item.add_marker(skip)


@pytest.fixture
def ch4_problem():
    """The chapter-4 velocity problem of SPEC §5: G = 1.0536·Gp(4.3) (the printed
    plant), W1mod of (4.9), W2mod = 1/1.0487, no control weight (singular, D12 = 0)."""
    Gp = control.tf(
        73.529 * np.array([1.0, 58.18, 1.455e4]), np.polymul([1.0, 0.3794], [1.0, 112.7, 2.808e4])
    )
    W1 = 0.73472 * control.tf([1.0, 2.857, 4.083], np.polymul([1.0, 0.0003], [1.0, 0.2439]))
    return 1.0536 * Gp, W1, 1 / 1.0487
