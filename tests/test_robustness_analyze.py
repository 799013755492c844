"""flexjoint.robustness.analyze: the analyze job as a library call."""

import json

import pytest

from flexjoint.design.config import default_config_text
from flexjoint.errors import InputError
from flexjoint.fileio import lti_to_dict
from flexjoint.robustness.analyze import AnalysisResult, analyze
from flexjoint.study.printed import printed_tf

UNC = """
[uncertainty]
method = "corners"
worst_case = false
[uncertainty.parameters]
Kr = {rel = 0.10}
[uncertainty.controllers]
"""
PRINTED = 'velocity = "4.13"\nposition = "4.23"\n'


def _config(tmp_path, controllers=PRINTED):
    p = tmp_path / "c.toml"
    p.write_text(default_config_text() + UNC + controllers)
    return p


def test_analyze_returns_the_result_and_writes_only_with_out_dir(tmp_path):
    r = analyze(_config(tmp_path), lookup=printed_tf)
    assert isinstance(r, AnalysisResult) and r.paths == {}
    assert sorted(f.name for f in tmp_path.iterdir()) == ["c.toml"]
    assert r.n_samples == 2 and r.settings.method == "corners"
    assert r.n_stable == r.summary["requirements"]["checks"][0]["stable"] == 2
    assert r.passed == (r.n_passed == 2)
    assert r.summary["controllers"]["origin"].startswith("given: velocity '4.13'")
    out = analyze(_config(tmp_path), lookup=printed_tf, out_dir=tmp_path / "o", figures=False)
    assert sorted(out.paths) == ["samples.csv", "summary.json", "table.txt"]
    assert (tmp_path / "o" / "table.txt").read_text().rstrip("\n") == out.table.rstrip("\n")
    summ = json.loads((tmp_path / "o" / "summary.json").read_text())
    assert summ["rows"][0]["n"] == 2 and summ["requirements"]["checks"] == list(out.checks)
    assert out.table == r.table  # same config, same samples: same table


def test_overrides_name_the_field(tmp_path):
    with pytest.raises(InputError, match=r"^samples: must be an integer >= 1"):
        analyze(_config(tmp_path), lookup=printed_tf, samples=0)
    with pytest.raises(InputError, match=r"^--samples: must be an integer >= 1"):
        analyze(_config(tmp_path), lookup=printed_tf, samples=0, field_prefix="--")
    with pytest.raises(InputError, match=r"^method: must be one of"):
        analyze(_config(tmp_path), lookup=printed_tf, method="sobol")
    r = analyze(_config(tmp_path), lookup=printed_tf, method="lhs", samples=4, seed=1)
    assert r.n_samples == 4 and r.settings.seed == 1


def _controller_json(tmp_path, header):
    rec = {**header}
    for loop, eq in (("velocity", "4.13"), ("position", "4.23")):
        rec[loop] = lti_to_dict(printed_tf(eq))
    (tmp_path / "controller.json").write_text(json.dumps(rec))
    return 'json = "controller.json"\n'


def test_controller_json_legacy_and_version_1_give_the_same_result(tmp_path):
    legacy = analyze(_config(tmp_path, _controller_json(tmp_path, {})))
    v1 = analyze(
        _config(
            tmp_path,
            _controller_json(tmp_path, {"format": "flexjoint.controller", "version": 1}),
        )
    )
    assert legacy.summary["rows"] == v1.summary["rows"]
    assert legacy.origin == v1.origin == f"loaded from {tmp_path / 'controller.json'}"


def test_malformed_controller_json_names_the_config_key_and_the_field(tmp_path):
    text = _controller_json(tmp_path, {"format": "flexjoint.controller", "version": 9})
    with pytest.raises(InputError, match=r"^uncertainty\.controllers\.json: .*version: unsupp"):
        analyze(_config(tmp_path, text))
    rec = json.loads((tmp_path / "controller.json").read_text())
    rec.update(version=1)
    rec["position"]["zpk"]["poles"][2] = [0.0]
    (tmp_path / "controller.json").write_text(json.dumps(rec))
    with pytest.raises(
        InputError, match=r"^uncertainty\.controllers\.json: .*position\.zpk\.poles\[2\]: must"
    ):
        analyze(_config(tmp_path, text))


def test_analyze_controller_name_needs_a_lookup(tmp_path):
    # robustness does not import the study: printed names come through lookup=
    with pytest.raises(InputError, match=r"uncertainty.controllers.velocity: '4.13' names"):
        analyze(_config(tmp_path))
