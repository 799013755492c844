"""Tests of the [structure] table and the structured velocity design."""

from __future__ import annotations

import pytest
from numpy.testing import assert_allclose

from flexjoint.design.config import default_config, parse_config, read_toml
from flexjoint.design.structure import (
    design_structured_velocity,
    parse_structure,
    velocity_plants,
)
from flexjoint.errors import InputError
from flexjoint.lti import hinf_norm
from flexjoint.synthesis import closed_loop


def test_parse_structure_defaults_and_values():
    s = parse_structure(
        {
            "blocks": ["pi", "lowpass"],
            "inertias": [200.0, 100.0],
            "restarts": 3,
            "seed": 5,
            "spread": 2.0,
            "fixed": {"lowpass.wc": 800.0},
            "bounds": {"pi.kp": [0.01, 10.0]},
            "start": {"pi.kp": 0.3},
        }
    )
    assert s.blocks == ("pi", "lowpass") and s.inertias == (200.0, 100.0)
    assert (s.restarts, s.seed, s.spread) == (3, 5, 2.0)
    st = s.structure()
    assert st.free_names == ("pi.kp", "pi.ki") and st.value_bounds(0) == (0.01, 10.0)


@pytest.mark.parametrize(
    ("table", "field"),
    [
        ([], "structure"),
        ({"blocks": ["pi"], "colour": 1}, "structure.colour"),
        ({}, "structure.blocks"),
        ({"blocks": ["p"]}, "structure.blocks"),
        ({"blocks": ["pi"], "loop": "position"}, "structure.loop"),
        ({"blocks": ["pi"], "restarts": 0}, "structure.restarts"),
        ({"blocks": ["pi"], "seed": -2}, "structure.seed"),
        ({"blocks": ["pi"], "spread": 1.0}, "structure.spread"),
        ({"blocks": ["pi"], "inertias": [-1.0]}, r"structure.inertias\[0\]"),
        ({"blocks": ["pi"], "fixed": {"pi.kq": 1.0}}, r"structure.fixed.pi.kq"),
        ({"blocks": ["pi"], "bounds": {"pi.kp": [1.0]}}, r"structure.bounds.pi.kp"),
        ({"blocks": ["pi"], "start": {"pi.kq": 1.0}}, r"structure.start.pi.kq"),
    ],
)
def test_bad_structure_table_names_the_field(table, field):
    with pytest.raises(InputError, match=f"^{field}: "):
        parse_structure(table)


def test_config_reader_validates_the_structure_table(tmp_path):
    from flexjoint.design.config import default_config_text

    path = tmp_path / "c.toml"
    path.write_text(default_config_text() + '\n[structure]\nblocks = ["pi", "notch"]\n')
    parse_config(read_toml(path))  # accepted
    path.write_text(default_config_text() + '\n[structure]\nblocks = ["pid", "bogus"]\n')
    with pytest.raises(InputError, match="^structure.blocks: unknown block 'bogus'"):
        parse_config(read_toml(path))


def test_velocity_plants_follow_the_inertia():
    jl, G, Gp = velocity_plants(default_config(), (150.0, 1500.0))
    assert jl == (150.0, 1500.0) and len(G) == len(Gp) == 2
    # the resonance moves down with the inertia: the plants differ
    assert abs(complex(G[0](30j)) - complex(G[1](30j))) > 1e-3


def test_structured_velocity_design_is_verified_on_every_inertia():
    spec = parse_structure(
        {
            "blocks": ["pi", "lowpass"],
            "inertias": [122.082355609927, 1647.77302847327],
            "restarts": 1,
            "fixed": {"lowpass.wc": 800.0},
        }
    )
    sv = design_structured_velocity(default_config(), spec)
    r = sv.result
    per = [hinf_norm(closed_loop(P, r.controller)).value for P in r.plants]
    assert_allclose(r.gammas, per, rtol=1e-9)  # independent re-measurement per inertia
    assert all(loop.stable for loop in sv.loops) and all(m is not None for m in sv.metrics)
    d = sv.to_dict()
    assert d["parameters"]["lowpass.wc"] == 800.0 and len(d["gamma_per_inertia"]) == 2
    assert r.ratio < 1.25
