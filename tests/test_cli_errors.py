"""Bad input on every command (docs/errors.md): exit 2, one line naming the field,
no traceback and no folder left behind; plus the remarks that are not errors."""

from __future__ import annotations

import json
import re
import subprocess
import sys
from pathlib import Path

import pytest

from flexjoint.cli import main
from flexjoint.design.config import default_config_text
from flexjoint.fileio import lti_to_dict
from flexjoint.lti import zpk
from flexjoint.study.printed import printed_tf

DOCS = Path(__file__).resolve().parents[1] / "docs" / "errors.md"
BASE = default_config_text()
V_W1 = 'W1 = "0.73472 (s^2+2.857s+4.083) / (s (s+0.0003))"'
UNC = "\n[uncertainty]\nworst_case = false\n[uncertainty.parameters]\nKr = {rel = 0.1}\n"


def _edit(old: str, new: str) -> str:
    assert old in BASE, old
    return BASE.replace(old, new, 1)


def _override(line: str) -> str:
    return _edit("# [plant.parameters] may", f"[plant.parameters]\n{line}\n#")


def _without_velocity() -> str:
    # the default config with its [velocity] tables replaced by `velocity = 3`
    head, rest = BASE.split("[velocity]\n", 1)
    _, tail = rest.split("[position]\n", 1)
    return "velocity = 3\n" + head + "[position]\n" + tail


#: One config text per bad config input: (id, docs/errors.md row, text, field pattern).
CONFIGS = [
    ("bad-toml", "config-file", "[[[", r"config: .* is not valid TOML"),
    ("unknown-key", "unknown-key", _edit("[velocity]\n", '[velocity]\nW5 = "1"\n'),
     r"velocity\.W5: unknown key"),
    ("missing-kt", "missing-field", _edit("\nKt = 1.0536", "\n"), r"blocks\.Kt: missing"),
    ("kt-string", "wrong-type", _edit("\nKt = 1.0536", '\nKt = "x"'),
     r"blocks\.Kt: must be a number, got 'x'"),
    ("velocity-not-table", "wrong-type", _without_velocity(),
     r"velocity: must be a table \(\[velocity\]\), got int"),
    ("w1-bool", "wrong-type", _edit(V_W1, "W1 = true"), r"velocity\.W1: must be a transfer"),
    ("kt-nan", "not-finite", _edit("\nKt = 1.0536", "\nKt = nan"),
     r"blocks\.Kt: must be a number, got NaN"),
    ("kt-inf", "not-finite", _edit("\nKt = 1.0536", "\nKt = inf"),
     r"blocks\.Kt: must be finite, got inf"),
    ("fast-pole-1e300", "magnitude", _edit("fast_pole = 800.0", "fast_pole = 1e300"),
     r"velocity\.post\.fast_pole: magnitude must lie in \[1e-12, 1e\+12\]"),
    ("kt-1e-300", "magnitude", _edit("\nKt = 1.0536", "\nKt = 1e-300"),
     r"blocks\.Kt: magnitude must lie in"),
    ("kt-negative", "out-of-range", _edit("\nKt = 1.0536", "\nKt = -1.0"),
     r"blocks\.Kt: must be > 0, got -1"),
    ("overshoot-max", "out-of-range", _edit("overshoot_max = 0.1", "overshoot_max = 1.5"),
     r"velocity\.requirements\.overshoot_max: must lie in \[0, 1\)"),
    ("w1-1e300", "transfer-function",
     _edit(V_W1, 'W1 = "1e300 (s^2+2.857s+4.083) / (s (s+0.0003))"'),
     r"velocity\.W1: gain magnitude must lie in \[1e-12, 1e\+12\], got 1e\+300"),
    ("w1-fast-root", "transfer-function", _edit(V_W1, 'W1 = "0.7 (s+1e10) / (s (s+1e11))"'),
     r"velocity\.W1: roots must lie within \|s\| <= 1e\+09 rad/s"),
    ("w1-syntax", "transfer-function", _edit(V_W1, 'W1 = "0.7 (s+"'), r"velocity\.W1: "),
    ("w2-unstable", "transfer-function", _edit('W2 = "1/1.0487"', 'W2 = "1/(s-1)"'),
     r"velocity\.W2: unstable weight"),
    ("lambda-1e300", "lambda", _edit("\nlambda = 0.2439", "\nlambda = 1e300"),
     r"velocity\.lambda: magnitude must lie in"),
    ("lambda-above-zero", "lambda", _edit("\nlambda = 0.1", "\nlambda = 3.0"),
     r"position\.lambda: must lie in \(0, 0\.8249\] rad/s \(at most the lowest zero"),
    ("jm-1e300", "plant-override", _override("Jm = 1e300"),
     r"plant\.parameters\.Jm: must lie within a factor 1000 of the parameter set's 0\.0136"),
    ("jm-1e6", "plant-override", _override("Jm = 1e6"),
     r"plant\.parameters\.Jm: must lie within a factor 1000"),
]  # fmt: skip


def _one_error_line(err: str, pattern: str) -> None:
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert len(lines) == 1, err
    assert lines[0].startswith("error: "), err
    assert re.search(pattern, lines[0]), (pattern, lines[0])
    assert "Traceback" not in err


def _refused(argv: list[str], pattern: str, out: Path | None, capsys) -> None:
    try:
        rc = main(argv)
    except SystemExit as exc:  # argparse usage errors
        rc = exc.code
    assert rc == 2
    _one_error_line(capsys.readouterr().err, pattern)
    if out is not None:
        assert not out.exists(), f"{out} left behind"


@pytest.mark.parametrize(("name", "row", "text", "pattern"), CONFIGS, ids=[c[0] for c in CONFIGS])
@pytest.mark.parametrize("command", ["design", "simulate", "analyze", "schedule"])
def test_bad_config_is_refused_by_every_command(
    tmp_path, capsys, command, name, row, text, pattern
):
    cfg = tmp_path / "c.toml"
    cfg.write_text(text + (UNC if command == "analyze" and name != "bad-toml" else ""))
    out = tmp_path / "out"
    _refused([command, str(cfg), "--out", str(out), "-q"], pattern, out, capsys)


def _set_in_text(path: str, value: str) -> str:
    """The template's text with the numeric field ``path`` (``table.key``) set to ``value``."""
    table, key = path.rsplit(".", 1)
    lines = BASE.splitlines(keepends=True)
    start = next(
        i for i, ln in enumerate(lines) if re.match(rf"\[{re.escape(table)}\]\s*(#|$)", ln)
    )
    for i in range(start + 1, len(lines)):
        assert not lines[i].startswith("["), f"{path} not in its table"
        if re.match(rf"{re.escape(key)}\s*=", lines[i]):
            lines[i] = f"{key} = {value}\n"
            return "".join(lines)
    raise AssertionError(path)


def _template_numbers() -> list[str]:
    import tomllib

    def walk(node, prefix=""):
        for k, v in node.items():
            if isinstance(v, dict):
                yield from walk(v, f"{prefix}{k}.")
            elif isinstance(v, (int, float)) and not isinstance(v, bool):
                yield f"{prefix}{k}"

    return sorted(walk(tomllib.loads(BASE)))


@pytest.mark.parametrize("value", ["1e300", "-1e300", "nan", '"x"', "true", "[1.0]"])
@pytest.mark.parametrize("path", _template_numbers())
def test_every_template_number_set_wrong_is_refused_by_design(tmp_path, capsys, path, value):
    # fuzz-ish over the whole `flexjoint config` template, through the command line
    cfg = tmp_path / "c.toml"
    cfg.write_text(_set_in_text(path, value))
    out = tmp_path / "out"
    _refused(
        ["design", str(cfg), "--out", str(out), "-q"], rf"^error: {re.escape(path)}: ", out, capsys
    )


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    """Input files: a controller.json (the study's (4.13)/(4.23)), one with an unstable
    velocity controller, benchmark controllers, a regular file, an analyze config."""
    d = tmp_path_factory.mktemp("inputs")
    rec = {
        "name": "study",
        "velocity": lti_to_dict(printed_tf("4.13")),
        "position": lti_to_dict(printed_tf("4.23")),
    }
    (d / "controller.json").write_text(json.dumps(rec))
    # an unstable controller: a pole at +2 rad/s
    rhp = dict(rec, velocity=lti_to_dict(zpk(50.0, [-1.0], [2.0, -100.0])))
    (d / "unstable.json").write_text(json.dumps(rhp))
    (d / "nan.json").write_text('{"dt": 0.0005, "tf": {"num": [NaN, 1.0], "den": [1.0, -0.5]}}')
    (d / "str.json").write_text('{"dt": 0.0005, "tf": {"num": ["a", 1.0], "den": [1.0, -0.5]}}')
    big = {"dt": 0.0005, "tf": {"num": [1.0], "den": [1.0] + [0.0] * 300}}
    (d / "big.json").write_text(json.dumps(big))
    (d / "afile").write_text("x")
    (d / "analyze.toml").write_text(BASE + UNC)
    (d / "schedule.toml").write_text(BASE + "\n[schedule]\ngrid = [1e300]\n")
    return d


#: (id, docs/errors.md row, argv with {d} = the input folder and {out}, field pattern).
OPTIONS = [
    ("design-flag", "option-syntax", ["design", "--bogus", "--out", "{out}"],
     r"flexjoint: unrecognized arguments: --bogus"),
    ("design-missing-file", "config-file", ["design", "{d}/nope.toml", "--out", "{out}"],
     r"config: file not found"),
    ("design-out-file", "out-dir", ["design", "--out", "{d}/afile"],
     r"--out: .*afile exists and is not a directory"),
    ("design-out-under-file", "out-dir", ["design", "--out", "{d}/afile/x"],
     r"--out: .*afile exists and is not a directory"),
    ("simulate-out-under-file", "out-dir",
     ["simulate", "--controller", "{d}/controller.json", "--out", "{d}/afile/x"],
     r"--out: .*afile exists and is not a directory"),
    ("simulate-fs", "option-range",
     ["simulate", "--controller", "{d}/controller.json", "--mode", "discrete", "--fs", "1e300",
      "--out", "{out}"], r"simulation\.fs: must lie in"),
    ("simulate-duration", "option-range",
     ["simulate", "--controller", "{d}/controller.json", "--duration", "-1", "--out", "{out}"],
     r"simulation\.duration: must lie in"),
    ("simulate-missing-controller", "controller-file",
     ["simulate", "--controller", "{d}/nope.json", "--out", "{out}"], r"--controller: "),
    ("analyze-samples-1e9", "option-range",
     ["analyze", "{d}/analyze.toml", "--samples", "1000000000", "--out", "{out}"],
     r"--samples: must be an integer in \[1, 1,000,000\], got 1,000,000,000"),
    ("analyze-samples-0", "option-range",
     ["analyze", "{d}/analyze.toml", "--samples", "0", "--out", "{out}"],
     r"--samples: must be an integer >= 1, got 0"),
    ("analyze-chunk", "option-range",
     ["analyze", "{d}/analyze.toml", "--chunk", "1000000000", "--out", "{out}"],
     r"--chunk: must be an integer in \[1, 100,000\]"),
    ("analyze-processes", "option-range",
     ["analyze", "{d}/analyze.toml", "--processes", "100000", "--out", "{out}"],
     r"--processes: must be an integer in \[1, 256\], got 100,000"),
    ("analyze-scheduler-port", "option-range",
     ["analyze", "{d}/analyze.toml", "--scheduler", "bogus", "--out", "{out}"],
     r"--scheduler: needs a port, e\.g\. tcp://bogus:8786"),
    ("analyze-samples-type", "option-syntax",
     ["analyze", "{d}/analyze.toml", "--samples", "x", "--out", "{out}"],
     r"flexjoint analyze: argument --samples: invalid int value: 'x'"),
    ("analyze-table", "uncertainty-table",
     ["analyze", "{d}/bad_unc.toml", "--out", "{out}"], r"uncertainty\.method: must be one of"),
    ("analyze-out-under-file", "out-dir",
     ["analyze", "{d}/analyze.toml", "--out", "{d}/afile/x"], r"--out: "),
    ("export-fs-1e300", "sample-rate",
     ["export", "{d}/controller.json", "--fs", "1e300", "--format", "c", "--out", "{out}"],
     r"fs: must lie in \(0, 1e\+09\] Hz, got 1e\+300"),
    ("export-fs-too-fast", "sample-rate",
     ["export", "{d}/controller.json", "--fs", "1e7", "--format", "c", "--out", "{out}"],
     r"fs: 1e\+07 Hz is too fast for the controller: .* allowed fs in \(254\.6, 2\.546e\+06\] Hz"),
    ("export-fs-too-slow", "sample-rate",
     ["export", "{d}/controller.json", "--fs", "10", "--format", "c", "--out", "{out}"],
     r"fs: 10 Hz is too slow for the controller"),
    ("export-fs-nan", "not-finite",
     ["export", "{d}/controller.json", "--fs", "nan", "--format", "c", "--out", "{out}"],
     r"fs: must be a number, got NaN"),
    ("export-format", "option-syntax",
     ["export", "{d}/controller.json", "--fs", "2000", "--format", "x", "--out", "{out}"],
     r"argument --format: invalid choice"),
    ("export-out-under-file", "out-dir",
     ["export", "{d}/controller.json", "--fs", "2000", "--format", "c", "--out", "{d}/afile/x"],
     r"--out: "),
    ("benchmark-nan", "controller-file", ["benchmark", "{d}/nan.json", "--out", "{out}"],
     r"controller\.tf\.num\[0\]: must be a number, got NaN"),
    ("benchmark-string", "controller-file", ["benchmark", "{d}/str.json", "--out", "{out}"],
     r"controller\.tf\.num\[0\]: must be a real number, got 'a'"),
    ("benchmark-order", "controller-file", ["benchmark", "{d}/big.json", "--out", "{out}"],
     r"controller\.tf\.den: at most 201 coefficients, got 301"),
    ("benchmark-seed", "option-range", ["benchmark", "--pid", "--seed", "-1", "--out", "{out}"],
     r"seed: must be an integer in \[0, 4294967295\], got -1"),
    ("export-not-json", "controller-file",
     ["export", "{d}/afile", "--fs", "2000", "--format", "c", "--out", "{out}"],
     r"CONTROLLER\.json: .*afile is not valid JSON"),
    ("benchmark-out-under-file", "out-dir", ["benchmark", "--pid", "--out", "{d}/afile/x"],
     r"--out: .*afile exists and is not a directory"),
    ("schedule-grid", "schedule-table", ["schedule", "{d}/schedule.toml", "--out", "{out}"],
     r"schedule\.grid\[0\]: must lie in \[0\.4632, 4\.632e\+05\] kg m\^2"),
    ("schedule-out-under-file", "out-dir", ["schedule", "--out", "{d}/afile/x"], r"--out: "),
    ("schedule-evaluate-missing", "controller-file",
     ["schedule", "evaluate", "{d}/nope.json", "--jl", "500", "--out", "{out}"],
     r"SCHEDULE\.json: cannot read"),
    ("reproduce-out-under-file", "out-dir", ["reproduce", "--out", "{d}/afile/x"],
     r"--out: .*afile exists and is not a directory"),
    ("config-extra", "option-syntax", ["config", "extra"],
     r"flexjoint: unrecognized arguments: extra"),
    ("no-command", "option-syntax", [], r"flexjoint: the following arguments are required"),
    ("design-infeasible", "infeasible", ["design", "{d}/infeasible.toml", "--out", "{out}"],
     r"velocity loop synthesis \(central\): .*no feasible"),
]  # fmt: skip


@pytest.mark.parametrize(("name", "row", "argv", "pattern"), OPTIONS, ids=[o[0] for o in OPTIONS])
def test_bad_option_or_file_is_refused(files, tmp_path, capsys, name, row, argv, pattern):
    bad_unc = '\n[uncertainty]\nmethod = "sobol"\n[uncertainty.parameters]\nKr = {rel = 0.1}\n'
    (files / "bad_unc.toml").write_text(BASE + bad_unc)
    (files / "infeasible.toml").write_text(
        _edit(V_W1, 'W1 = "1e6 (s^2+2.857s+4.083) / (s (s+0.0003))"')
    )
    out = tmp_path / "out"
    args = [a.format(d=files, out=out) for a in argv]
    quiet = ["-q"] if args and args[0] in ("design", "simulate", "analyze", "schedule") else []
    if args[:1] == ["benchmark"] or args[:1] == ["reproduce"]:
        quiet = ["-q"]
    _refused(args + quiet, pattern, out, capsys)


def test_docs_table_rows_are_all_tested():
    # every row of docs/errors.md#table is exercised above (or in the tests named here)
    rows = re.findall(r"^\| `([a-z-]+)` \|", DOCS.read_text(encoding="utf-8"), re.M)
    assert len(rows) >= 20
    tested = {c[1] for c in CONFIGS} | {o[1] for o in OPTIONS}
    elsewhere = {"memory", "requirement", "internal"}  # the tests below / tests/test_cli.py
    assert set(rows) - tested - elsewhere == set()
    assert tested | elsewhere <= set(rows)


def test_memory_error_is_one_line_exit_2(monkeypatch, tmp_path, capsys):
    import flexjoint.design.config

    def huge(*_a, **_k):
        raise MemoryError

    monkeypatch.setattr(flexjoint.design.config, "default_config", huge)
    out = tmp_path / "out"
    _refused(["design", "--out", str(out), "-q"], r"design: ran out of memory", out, capsys)


def test_export_unstable_controller_has_a_remark(files, tmp_path, capsys):
    out = tmp_path / "out"
    rc = main(["export", str(files / "unstable.json"), "--fs", "2000", "--format", "c",
               "--loop", "velocity", "--out", str(out)])  # fmt: skip
    assert rc == 0
    err = capsys.readouterr().err
    assert (
        "remark: velocity controller: unstable controller: 1 right-half-plane pole(s) at [2]" in err
    )
    header = (out / "flexjoint_velocity.h").read_text()
    assert "unstable controller" in header and "right-half-plane" in header
    # a stable controller gets no remark
    assert main(["export", str(files / "controller.json"), "--fs", "2000", "--format", "json",
                 "--out", str(out)]) == 0  # fmt: skip
    assert "remark" not in capsys.readouterr().err
    assert "remark" not in json.loads((out / "flexjoint_velocity.json").read_text())["meta"]


@pytest.mark.parametrize(
    ("case", "pattern"),
    [
        ("w1-1e300", r"velocity\.W1: gain magnitude"),  # was an OverflowError in the Riccati
        pytest.param("benchmark-nan", r"controller\.tf\.num\[0\]", marks=pytest.mark.slow),
        pytest.param("usage", r"flexjoint analyze: the following", marks=pytest.mark.slow),
    ],
)
def test_entry_point_errors_have_no_traceback(files, tmp_path, case, pattern):
    # the real entry point (a subprocess): exit 2, one line, no folder
    cfg = tmp_path / "c.toml"
    cfg.write_text(_edit(V_W1, 'W1 = "1e300 (s^2+2.857s+4.083) / (s (s+0.0003))"'))
    argv = {
        "w1-1e300": ["design", str(cfg)],
        "benchmark-nan": ["benchmark", str(files / "nan.json")],
        "usage": ["analyze", "--samples", "1"],
    }[case]
    out = tmp_path / "out"
    proc = subprocess.run(
        [sys.executable, "-m", "flexjoint.cli", *argv, "--out", str(out)],
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )
    assert proc.returncode == 2, proc.stderr
    _one_error_line(proc.stderr, pattern)
    assert not out.exists()


@pytest.mark.slow
def test_readme_analyze_on_the_config_template(tmp_path, capsys):
    # README: `flexjoint config > my_joint.toml`, then `flexjoint analyze my_joint.toml ...`
    # (the template's [uncertainty] box is commented out: the Table 5.1 box is used)
    assert main(["config"]) == 0
    cfg = tmp_path / "my_joint.toml"
    cfg.write_text(capsys.readouterr().out)
    out = tmp_path / "robust"
    rc = main(["analyze", str(cfg), "--samples", "200", "--no-figures", "--out", str(out)])
    captured = capsys.readouterr()
    assert "200/200 samples stable" in captured.out
    summary = json.loads((out / "summary.json").read_text())
    assert rc == (0 if summary["requirements"]["checks"][0]["all_passed"] == 200 else 1)
    assert "the study's Table 5.1 box" in captured.err
