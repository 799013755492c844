"""flexjoint.robustness.config: the [uncertainty] table of an analyze config."""

from pathlib import Path

import pytest

from flexjoint.design.config import default_config_text
from flexjoint.errors import InputError
from flexjoint.robustness.config import (
    METHODS,
    UncertaintySettings,
    load_analyze_config,
    parse_uncertainty,
)

PARS = {"Kr": {"rel": 0.1}}


def test_defaults_and_values():
    s = parse_uncertainty({"parameters": PARS}, "/cfg")
    assert s == UncertaintySettings(parameters=PARS, base_dir=Path("/cfg"))
    assert (s.method, s.samples, s.seed, s.points, s.chunk, s.threads, s.worst_case) == (
        "lhs", 1000, 0, 11, 2000, 1, True
    )  # fmt: skip
    t = parse_uncertainty(
        {"parameters": PARS, "method": "grid", "points": 3, "seed": 4, "worst_case": False,
         "controllers": {"velocity": "4.13"}}
    )  # fmt: skip
    assert (t.method, t.points, t.seed, t.worst_case) == ("grid", 3, 4, False)
    assert t.controllers == {"velocity": "4.13"}
    assert set(METHODS) == {"lhs", "random", "corners", "grid"}


@pytest.mark.parametrize(
    ("table", "match"),
    [
        (None, r"^uncertainty: missing table"),
        ([], r"^uncertainty: must be a table"),
        ({}, r"^uncertainty\.parameters: missing"),
        ({"parameters": PARS, "pts": 3}, r"^uncertainty\.pts: unknown key; allowed: \["),
        ({"parameters": PARS, "method": "sobol"}, r"^uncertainty\.method: must be one of"),
        ({"parameters": PARS, "samples": 0}, r"^uncertainty\.samples: must be an integer >= 1"),
        ({"parameters": PARS, "samples": 2.5}, r"^uncertainty\.samples: must be an integer"),
        ({"parameters": PARS, "points": True}, r"^uncertainty\.points: must be an integer"),
        ({"parameters": PARS, "chunk": -1}, r"^uncertainty\.chunk: must be an integer >= 1"),
        ({"parameters": PARS, "threads": 0}, r"^uncertainty\.threads: must be an integer >= 1"),
        ({"parameters": PARS, "seed": -1}, r"^uncertainty\.seed: must be an integer >= 0"),
        ({"parameters": PARS, "worst_case": 1}, r"^uncertainty\.worst_case: must be true or"),
    ],
)
def test_bad_table_names_the_field(table, match):
    with pytest.raises(InputError, match=match):
        parse_uncertainty(table)


def test_override_validates_and_names_the_option():
    s = parse_uncertainty({"parameters": PARS})
    o = s.override(samples=5, seed=0, threads=2, chunk=3, method="corners")
    assert (o.samples, o.seed, o.threads, o.chunk, o.method) == (5, 0, 2, 3, "corners")
    assert s.override() == s
    with pytest.raises(InputError, match=r"^--seed: must be an integer >= 0"):
        s.override(seed=-1, field_prefix="--")
    with pytest.raises(InputError, match=r"^chunk: must be an integer >= 1"):
        s.override(chunk=0)
    with pytest.raises(InputError, match=r"^method: must be one of"):
        s.override(method="sobol")


def test_load_checks_the_table_before_the_design_config(tmp_path):
    p = tmp_path / "c.toml"
    p.write_text(default_config_text() + "\n[uncertainty]\nmethod = 'lhs'\n")
    with pytest.raises(InputError, match=r"^uncertainty\.parameters: missing"):
        load_analyze_config(p)
    p.write_text(default_config_text() + "\n[uncertainty]\nsamples = 3\n[uncertainty.parameters]\n")
    cfg, s = load_analyze_config(p)
    assert s.samples == 3 and s.base_dir == tmp_path and cfg.blocks.Kt > 0


def test_counts_are_bounded_and_named():
    s = parse_uncertainty({"parameters": {"Kr": {"rel": 0.1}}})
    with pytest.raises(InputError, match=r"^--samples: must be an integer in \[1, 1,000,000\]"):
        s.override(samples=10**9, field_prefix="--")
    with pytest.raises(
        InputError, match=r"^uncertainty\.chunk: must be an integer in \[1, 100,000\]"
    ):
        parse_uncertainty({"parameters": {}, "chunk": 10**6})
    assert s.override(samples=1_000_000).samples == 1_000_000  # the bound itself is allowed


def test_config_without_uncertainty_uses_the_table_5_1_box(tmp_path):
    from flexjoint.robustness.config import TABLE51_BOX

    p = tmp_path / "c.toml"
    p.write_text(default_config_text())  # the template: its [uncertainty] is commented out
    _, s = load_analyze_config(p)
    assert dict(s.parameters) == TABLE51_BOX and "Table 5.1" in s.note
    # the study's Table 5.1 rows (chapter 5), without the wide Kt +-30 % row
    assert TABLE51_BOX["Kr"] == {"rel": 0.10} and TABLE51_BOX["f"] == {"low": 0.05, "high": 0.1}
    p.write_text(
        default_config_text() + "\n[uncertainty]\n[uncertainty.parameters]\nKr = {rel = 0.1}\n"
    )
    assert load_analyze_config(p)[1].note == ""
