"""Design configs: the built-in default and a list of bad inputs with clear errors."""

from __future__ import annotations

import copy
import tomllib

import pytest

from flexjoint.design.config import default_config, default_config_text, load_config, parse_config
from flexjoint.errors import InputError

BASE = tomllib.loads(default_config_text())


def _with(path: str, value):
    """The default config with one dotted key set (``None`` deletes it)."""
    data = copy.deepcopy(BASE)
    *parents, last = path.split(".")
    node = data
    for key in parents:
        node = node.setdefault(key, {})
    if value is None:
        node.pop(last, None)
    else:
        node[last] = value
    return data


def _from_specs(**specs):
    data = _with("velocity.weights", "from_specs")
    for key in ("W1", "W2", "lambda"):
        del data["velocity"][key]
    data["velocity"]["specs"] = {
        "overshoot": 0.1,
        "rise_time": 0.5,
        "settling_time": 1.5,
        "ramp_error": 1e-4,
        **specs,
    }
    data["velocity"]["omega1"] = 3e-4
    data["velocity"]["omega3"] = 15.0
    return data


# (config mapping, regex the error must match: field name and what is allowed)
BAD_CONFIGS = [
    (_with("colour", "red"), r"^colour: unknown key"),
    (_with("plant.parameter_set", "nope"), r"plant\.parameter_set: unknown parameter set 'nope'"),
    (_with("plant.parameter_set", None), r"plant\.parameter_set: missing"),
    (
        _with("plant.parameter_set", "benchmark_nominal"),
        r"plant\.parameter_set: the nested design needs a motor-link",
    ),
    (_with("plant.parameters", {"Jl": -5.0}), r"plant\.parameters\.Jl: must be > 0, got -5"),
    (
        _with("plant.parameters", {"Jm": float("nan")}),
        r"plant\.parameters\.Jm: must be a number, got NaN",
    ),
    (_with("plant.parameters", {"K": float("inf")}), r"plant\.parameters\.K: must be finite"),
    (_with("plant.parameters", {"Jx": 1.0}), r"plant\.parameters\.Jx: unknown parameter; allowed"),
    (_with("blocks", None), r"blocks\.Kt: missing"),
    (_with("blocks.Kt", 0.0), r"blocks\.Kt: must be > 0, got 0"),
    (_with("blocks.Kt", "abc"), r"blocks\.Kt: must be a number"),
    (
        _with("solver.name", "magic"),
        r"solver\.name: must be one of \['central', 'lmi', 'riccati'\]",
    ),
    (_with("solver.relax", 0.5), r"solver\.relax: must lie in \[1\.0005, 2\]"),
    (_with("velocity", None), r"^velocity: missing loop table"),
    (_with("velocity.W1", "0.7 (s^2+"), r"velocity\.W1: .*position"),
    (_with("velocity.W1", True), r"velocity\.W1: must be a transfer function"),
    (_with("velocity.W2", "(s+15)^2/235.95"), r"velocity\.W2: improper weight"),
    (_with("velocity.W2", "1/(s-1)"), r"velocity\.W2: unstable weight"),
    (_with("velocity.lambda", -0.2), r"velocity\.lambda: must be > 0"),
    (_with("velocity.post.kc", -1.0), r"velocity\.post\.kc: must be > 0"),
    (
        _with("velocity.post.integrator", "yes"),
        r"velocity\.post\.integrator: must be true or false",
    ),
    (_with("velocity.post.colour", 1), r"velocity\.post\.colour: unknown key"),
    (_with("position.post.kc_search.hi", 0.01), r"position\.post\.kc_search\.hi: must be > lo"),
    (
        _with("position.post.kc_search.points", 1000),
        r"position\.post\.kc_search\.points: must be an integer in \[3, 400\]",
    ),
    (
        _with("velocity.requirements.rise_time_max", -0.1),
        r"velocity\.requirements\.rise_time_max: must be > 0",
    ),
    (
        _with("velocity.weights", "auto"),
        r"velocity\.weights: the only allowed value is \"from_specs\"",
    ),
    (_from_specs(overshoot=1.5), r"velocity\.specs\.overshoot: must lie in \(0, 1\)"),
    (_from_specs(overshoot=0.0), r"velocity\.specs\.overshoot"),
    (_from_specs(settling_time=0.2), r"velocity\.specs\.settling_time"),
    (_from_specs(rise_time=-1.0), r"velocity\.specs\.rise_time"),
    (_with("name", ""), r"^name: must be a non-empty string"),
    (_with("velocity.W1", 0), r"velocity\.W1: weight gain must be finite and > 0"),
    (_with("velocity.WS", "0"), r"velocity\.WS: weight gain must be finite and > 0"),
    (_with("velocity.lambda", float("inf")), r"velocity\.lambda: must be finite"),
    (
        _with("velocity.requirements.overshoot_max", 10.0),
        r"velocity\.requirements\.overshoot_max: must lie in \[0, 1\)",
    ),
    (
        {**_from_specs(), "velocity": {**_from_specs()["velocity"], "lam_factor": "a"}},
        r"^velocity\.lam_factor: must be a number",
    ),
]


@pytest.mark.parametrize(("data", "pattern"), BAD_CONFIGS, ids=[p for _, p in BAD_CONFIGS])
def test_parse_config_bad_input_raises_clear_error(data, pattern):
    with pytest.raises(InputError, match=pattern):
        parse_config(data)


def test_bad_config_list_is_long_enough():
    # the foundation issue asks for at least 20 bad inputs with clear errors
    assert len(BAD_CONFIGS) >= 20


def test_from_specs_missing_specs_key_is_named():
    data = _from_specs()
    del data["velocity"]["specs"]["rise_time"]
    with pytest.raises(InputError, match=r"velocity\.specs\.rise_time: required"):
        parse_config(data)


def test_parameter_file_errors_name_the_file(tmp_path):
    bad = tmp_path / "p.toml"
    bad.write_text("[parameters]\nJm = 1.0\n")
    text = default_config_text().replace(
        'parameter_set = "comau_axis1"', f'parameter_set = "{bad}"'
    )
    (tmp_path / "c.toml").write_text(text)
    with pytest.raises(InputError, match=r"p\.toml\.model: missing key"):
        load_config(tmp_path / "c.toml")
    bad.write_text('model = "motorlink"\nparameters = "x"\n')
    with pytest.raises(InputError, match=r"p\.toml\.parameters: must be a table"):
        load_config(tmp_path / "c.toml")
    bad.write_bytes(b"\xff\xfe not utf-8")
    with pytest.raises(InputError, match=r"cannot read"):
        load_config(tmp_path / "c.toml")


def test_from_specs_missing_omega_is_named():
    data = _from_specs()
    del data["velocity"]["omega1"]
    with pytest.raises(InputError, match=r"velocity\.omega1: required"):
        parse_config(data)


def test_from_specs_builds_the_study_weights():
    cfg = parse_config(_from_specs())
    # (4.9): W1mod pole at 0.2439 = 0.1 * omega_c (SPEC §3-4)
    assert cfg.velocity.lam == pytest.approx(0.24388, rel=1e-4)


def test_default_config_is_the_chapter4_design():
    cfg = default_config()
    assert cfg.params.Kr == 191.35
    assert cfg.blocks.Kt == 1.0536
    assert "4.15" in cfg.blocks.Kt_note
    assert cfg.position.requirements.rise_time_max == 0.2


def test_load_config_invalid_toml(tmp_path):
    p = tmp_path / "bad.toml"
    p.write_text("name = [unterminated\n")
    with pytest.raises(InputError, match=r"config: .*not valid TOML"):
        load_config(p)


def test_load_config_relative_parameter_set(tmp_path):
    (tmp_path / "axis.toml").write_text(
        (tmp_path / "axis.toml").parent.joinpath("x").name
        and 'model = "motorlink"\n[parameters]\nJm = 0.01\nJl = 100.0\nfm = 0.001\nf = 0.0\n'
        "K = 1e6\nKr = 100.0\nd = 1e4\n"
    )
    text = default_config_text().replace(
        'parameter_set = "comau_axis1"', 'parameter_set = "axis.toml"'
    )
    (tmp_path / "cfg.toml").write_text(text)
    cfg = load_config(tmp_path / "cfg.toml")
    assert cfg.params.Kr == 100.0


def test_template_optional_tables_are_valid_toml_when_uncommented():
    # `flexjoint config` prints commented [uncertainty] and [schedule] tables; once
    # uncommented they parse and validate (the analyze and schedule readers)
    import tomllib

    from flexjoint.design.config import default_config_text
    from flexjoint.models import load_parameter_set
    from flexjoint.robustness.config import parse_uncertainty
    from flexjoint.schedule.config import parse_schedule

    text = default_config_text()
    tail = text.split("# Optional tables (uncomment to use):")[1].splitlines()
    body = "\n".join(ln[2:] if ln.startswith("# ") else "" for ln in tail)
    data = tomllib.loads(body)
    u = parse_uncertainty(data["uncertainty"])
    assert u.method == "lhs" and sorted(u.parameters) == ["Jm", "Kr", "Kt", "d", "f", "fm"]
    assert parse_schedule(data["schedule"]).settings.check_points == 500
    assert load_parameter_set("comau_axis1").Jl > 0


def _numeric_leaves(node, prefix=""):
    for key, v in node.items():
        path = f"{prefix}{key}"
        if isinstance(v, dict):
            yield from _numeric_leaves(v, f"{path}.")
        elif isinstance(v, (int, float)) and not isinstance(v, bool):
            yield path


LEAVES = sorted(_numeric_leaves(BASE))


@pytest.mark.parametrize("bad", [1e300, -1e300, float("nan"), "x", True, [1.0]])
@pytest.mark.parametrize("path", LEAVES)
def test_every_number_of_the_default_config_refuses_bad_values_naming_it(path, bad):
    # fuzz-ish: each numeric field of the template, set to a value no field allows
    with pytest.raises(InputError) as exc:
        parse_config(_with(path, bad))
    assert exc.value.field == path, (exc.value.field, str(exc.value))


def test_default_config_has_numbers_in_every_table():
    # the fuzz above reaches every table of the template that holds numbers
    assert len(LEAVES) >= 20
    assert {p.split(".")[0] for p in LEAVES} >= {"blocks", "solver", "velocity", "position"}


@pytest.mark.parametrize(
    ("path", "value", "match"),
    [
        ("velocity.W1", "1e300 (s^2+2.857s+4.083) / (s (s+0.0003))",
         r"^velocity\.W1: gain magnitude must lie in \[1e-12, 1e\+12\], got 1e\+300$"),
        ("velocity.W1", "0.7 (s+2e9) / (s (s+1))", r"^velocity\.W1: roots must lie within"),
        ("velocity.lambda", 1e300, r"^velocity\.lambda: magnitude must lie in"),
        # lambda at most W1's lowest zero |(-1.4285 +- 1.4292j)| = 2.0207 rad/s
        ("velocity.lambda", 2.1, r"^velocity\.lambda: must lie in \(0, 2\.021\] rad/s"),
        ("plant.parameters", {"Jm": 1e300}, r"^plant\.parameters\.Jm: must lie within a factor "
         r"1000 of the parameter set's 0\.0136, i\.e\. in \[1\.36e-05, 13\.6\]"),
        ("plant.parameters", {"K": 1e12}, r"^plant\.parameters\.K: must lie within a factor"),
        ("velocity", 3, r"^velocity: must be a table \(\[velocity\]\), got int$"),
        ("velocity", [1], r"^velocity: must be a table"),
    ],
)  # fmt: skip
def test_magnitudes_and_types_are_refused_naming_the_field(path, value, match):
    with pytest.raises(InputError, match=match):
        parse_config(_with(path, value))


def test_wrong_type_velocity_is_named_before_a_missing_position():
    # a wrong-type [velocity] used to be reported as "position: missing loop table"
    data = _with("velocity", "x")
    del data["position"]
    with pytest.raises(InputError, match=r"^velocity: must be a table"):
        parse_config(data)


def test_lambda_and_overrides_at_their_bounds_are_accepted():
    # W1's lowest zero: |roots of s^2 + 2.857 s + 4.083| = sqrt(4.083) = 2.02064 rad/s
    with pytest.raises(InputError, match="lambda"):
        parse_config(_with("velocity.lambda", 2.0207))
    assert parse_config(_with("velocity.lambda", 2.02)).velocity.lam == 2.02
    jm = 0.0136 * 1000
    assert parse_config(_with("plant.parameters", {"Jm": jm})).params.Jm == jm


@pytest.mark.parametrize(
    ("path", "value", "match"),
    [
        ("velocity.post.fast_pole", 1e11, r"^velocity\.post\.fast_pole: must lie in \(0, 1e\+09\]"),
        ("position.post.remove_pairs_below", 2e9, r"^position\.post\.remove_pairs_below: must lie"),
        ("position.post.cancel_rtol", 1.0, r"^position\.post\.cancel_rtol: must lie in \(0, 1\)"),
    ],
)
def test_post_processing_frequencies_and_tolerance_are_bounded(path, value, match):
    with pytest.raises(InputError, match=match):
        parse_config(_with(path, value))


def test_apply_overrides_sets_nested_fields_without_touching_the_input():
    from flexjoint.design.config import apply_overrides

    data = apply_overrides(BASE, ["solver.relax=1.05", 'name="x y"', "position.post.kc=1.5"])
    cfg = parse_config(data)
    assert (cfg.relax, cfg.name, cfg.position.post.kc) == (1.05, "x y", 1.5)
    assert BASE["solver"].get("relax") != 1.05  # a copy: the input is unchanged


@pytest.mark.parametrize(
    ("sets", "pattern"),
    [
        (["solver.relax"], r"--set: must be TABLE\.KEY=VALUE"),
        (["=3"], r"--set: must be TABLE\.KEY=VALUE"),
        (["solver.bogus=1"], r"solver\.bogus"),
        (["solver.relax=-1"], r"solver\.relax"),
        (["position.post.kc=abc"], r"position\.post\.kc"),
        (["name.x=1"], r"--set name\.x: name is not a table"),
    ],
)
def test_load_config_overrides_are_validated_like_the_file(sets, pattern):
    with pytest.raises(InputError, match=pattern):
        load_config(None, sets)


def test_load_config_file_with_overrides(tmp_path):
    p = tmp_path / "c.toml"
    p.write_text(default_config_text())
    assert load_config(p, ["position.post.kc=0.75"]).position.post.kc == 0.75
    assert load_config(p).position.post.kc == default_config().position.post.kc
