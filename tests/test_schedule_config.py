"""The [schedule] table (flexjoint.schedule.config): bounds that name the field."""

from __future__ import annotations

import pytest

from flexjoint.design.config import default_config
from flexjoint.errors import InputError
from flexjoint.schedule.config import MAX_GRID, parse_schedule

DESIGN = default_config()  # Jl = 463.214956910686 kg m^2


@pytest.mark.parametrize(
    ("table", "match"),
    [
        ({"grid": [1e300]}, r"^schedule\.grid\[0\]: must lie in \[0\.4632, 4\.632e\+05\] kg m\^2"),
        ({"grid": [200.0, "x"]}, r"^schedule\.grid\[1\]: must be a real number"),
        ({"grid": [100.0 + i for i in range(MAX_GRID + 1)]}, r"^schedule\.grid: at most 64"),
        ({"range": [1e-300, 1000.0]}, r"^schedule\.range\[0\]: must lie in"),
        ({"range": [100.0, 200.0]}, r"^schedule\.range: must satisfy"),
        ({"moving_rate": 1e300}, r"^schedule\.moving_rate: must lie in \[0, 1e\+12\]"),
        ({"position_remove_pairs_below": 1e300}, r"^schedule\.position_remove_pairs_below: "),
        ({"check_points": 10**9}, r"^schedule\.check_points: must be an integer in"),
    ],
)
def test_bad_schedule_table_names_the_field(table, match):
    with pytest.raises(InputError, match=match):
        parse_schedule(table, DESIGN)


def test_grid_at_the_bounds_is_accepted():
    jl = DESIGN.params.Jl
    s = parse_schedule({"grid": [jl / 1000, jl * 1000]}, DESIGN).settings
    assert s.grid == (jl / 1000, jl * 1000)
