"""The written report (flexjoint.autodesign.report via write_autodesign): every figure
exists, is SVG and is linked from autodesign.md; the closest result of missed specs is
shown with its figures; the worst-case search is reported against the corners."""

import json
import re
from dataclasses import replace

import pytest

from flexjoint.autodesign import job
from flexjoint.autodesign.evaluate import evaluate_controllers
from flexjoint.autodesign.report import FIGURE_FILES, render_report
from flexjoint.autodesign.search import Candidate, SearchResult, objective, start_point, synthesize
from flexjoint.autodesign.spec import default_autodesign
from flexjoint.autodesign.worstcase import search_worst_case, with_search

# one synthesis, a small check set, the report data and six figures: about 6 s CPU
pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def written(tmp_path_factory):
    full = default_autodesign()
    spec = replace(full, box={k: full.box[k] for k in ("Kt", "d")})  # 4 corners: fast
    theta = start_point(spec)  # the start point misses specs: the closest result
    v, p, cfg = synthesize(spec, theta)
    Kv, Kp = v.controller.to_ss(), p.controller.to_ss()
    plants = job.check_set(spec, 3)
    wc = evaluate_controllers(plants, Kv, Kp, cfg.blocks)
    found = search_worst_case(spec, Kv, Kp, cfg.blocks, starts=1, max_iter=2)
    checked, wc = with_search(plants, wc, found)
    viol, binding, worst = objective(spec, wc)
    c = Candidate(0, theta, v.synthesis.gamma, p.synthesis.gamma, worst, viol, binding)
    res = SearchResult((c,), c, v, p, cfg, 1, 0.0, 0, "test", extra={"cpu_seconds": 0.0})
    d = job._nested(spec, res)
    text = job._statement(spec, viol, binding, worst)
    r = job.AutodesignResult(res, d, wc, viol, binding, worst, {}, text, found, checked)
    out = tmp_path_factory.mktemp("auto")
    paths = job.write_autodesign(spec, r, out)
    return spec, r, out, paths


def test_every_figure_is_written_and_linked(written):
    spec, r, out, paths = written
    md = (out / "autodesign.md").read_text()
    links = re.findall(r"!\[[^\]]*\]\(([^)]+)\)", md)
    assert sorted(links) == sorted(f"{s}.svg" for s in FIGURE_FILES)  # all six, once each
    for name in links:
        assert name in paths and (out / name).read_text().lstrip().startswith("<?xml")


def test_closest_result_is_shown_with_its_binding_spec(written):
    spec, r, out, _paths = written
    assert not r.met  # the start point misses the overshoot specs
    md = (out / "autodesign.md").read_text()
    assert md.splitlines()[2].startswith("INFEASIBLE")
    assert f"closest result** (binding spec: {r.binding})" in md
    for head in ("## Final weights against S and T", "## Nichols chart", "## Margins",
                 "## Rated step at the worst plants", "## Load-torque step"):  # fmt: skip
        assert head in md


def test_search_is_reported_against_the_corners(written):
    spec, r, out, _paths = written
    md = (out / "autodesign.md").read_text()
    assert "## Worst-case search inside the box and the inertia range" in md
    rec = json.loads((out / "autodesign.json").read_text())
    ws = rec["worst_case_search"]
    assert ws["evaluations"] == r.worst_case_search.evaluations
    assert ws["corners"] == 2 ** (len(spec.box) + 1)
    assert rec["check_plants"] == len(job.check_set(spec, 3)) + ws["evaluations"]
    for k, v in ws["worst"].items():
        # the search's worst over all its plants includes its corners
        if v["search"] is not None and v["corners"] is not None:
            assert (v["search"] <= v["corners"]) if "margin" in k else (v["search"] >= v["corners"])


def test_no_plots_writes_tables_only(written, tmp_path):
    spec, r, _out, _paths = written
    md, files = render_report(spec, r, figures=False)
    assert files == {} and "![" not in md and "## Candidates" in md
