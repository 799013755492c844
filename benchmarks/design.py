"""Benchmark: the stages of ``flexjoint design`` on the default, against a baseline commit.

The baseline is the code of :data:`BASELINE` (main before the design loop was
made fast), taken from this clone's own git history with ``git archive`` into
a temporary directory; nothing is checked out. Both trees run the same child
(this file with ``--child``) in fresh interpreters, alternately: the child
imports what ``flexjoint design`` needs (the *imports* stage), then runs the
real ``flexjoint design`` command (``flexjoint.cli.main.main``) with a
time-stamping progress printer, and with wrappers that time the figures
(``design_figures`` and every SVG rendering outside the report) and the
report (the records, the report page -- the baseline re-draws every figure
there -- and the file writes). Stages::

    synthesis        both H-infinity syntheses (with their verification)
    post-processing  the study's steps on both controllers (+ the velocity metrics)
    Kc search        the position gain search and the final loop metrics
    nested loop      the full nested closed loop and the link output
    figures          every figure built and drawn to SVG (once)
    report           metrics.json / controller.json records, report.html, the writes

Then ``metrics.json`` and ``controller.json`` of the two runs are compared:
every string equal, every number within ``|a - b| <= ATOL + RTOL max(|a|, |b|)``.
The benchmark also times ``python -m flexjoint.cli --help`` for both trees.

The machine may be loaded: ratios are measured against the baseline in the
same benchmark run, best of ``--repeat`` runs each; absolute times are wall
seconds on this machine under whatever load it had.

Run: ``python benchmarks/design.py [--repeat N] [--baseline COMMIT] [--keep DIR]``
(from a clone with its history; needs ``git``).
"""

from __future__ import annotations

import argparse
import importlib
import io
import json
import math
import os
import subprocess
import sys
import tarfile
import tempfile
import time
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
#: main before the fast design loop ("today's code" of issue 12).
BASELINE = "d30bbc652c99fda014afd5a6ad0334b2ebef9a07"
#: Stages in display order.
STAGES = ("synthesis", "post-processing", "Kc search", "nested loop", "figures", "report")
#: Output comparison tolerances (numbers of metrics.json and controller.json).
RTOL, ATOL = 1e-9, 1e-12
#: Acceptance targets of issue 12 (s): after the imports, and wall with them.
TARGET_RUN, TARGET_WALL = 3.0, 8.0

_STAGE_OF = (
    ("H-infinity synthesis", "synthesis"),
    ("post-processing", "post-processing"),
    ("searching Kc", "Kc search"),
    ("nested loop", "nested loop"),
    ("writing results", "output"),
)


# --------------------------------------------------------------------------- child
def _child(out: str) -> None:
    """One instrumented ``flexjoint design`` run; prints a JSON record on stdout."""
    t_start = _now()
    import flexjoint
    import flexjoint.cli.design as cli_design
    import flexjoint.design.config  # noqa: F401  (imported by the command's run)
    import flexjoint.design.job  # noqa: F401
    import flexjoint.design.output as output
    import flexjoint.plots._common as common

    cli_main = importlib.import_module("flexjoint.cli.main")  # the module, not the function
    cli_main.build_parser()  # imports every subcommand's module, as the command does
    t_imported = _now()
    marks: list[tuple[tuple[float, float], str]] = []
    timers: dict[str, Any] = {"figures": (0.0, 0.0), "in_report": False}

    class Stamp:
        def __init__(self, quiet: bool) -> None:
            pass

        def __call__(self, msg: str) -> None:
            stage = next((s for key, s in _STAGE_OF if key in msg), None)
            if stage is not None:
                marks.append((_now(), stage))

    def timed_figures(fn: Any) -> Any:
        def wrapper(*a: Any, **k: Any) -> Any:
            t0 = _now()
            try:
                return fn(*a, **k)
            finally:
                t1 = _now()
                timers["figures"] = tuple(
                    f + b - a for f, a, b in zip(timers["figures"], t0, t1, strict=True)
                )

        return wrapper

    def svg_wrapper(fn: Any) -> Any:
        def wrapper(*a: Any, **k: Any) -> Any:
            if timers["in_report"]:  # drawn again for the report: a report cost
                return fn(*a, **k)
            return timed_figures(fn)(*a, **k)

        return wrapper

    def report_wrapper(fn: Any) -> Any:
        def wrapper(*a: Any, **k: Any) -> Any:
            timers["in_report"] = True
            try:
                return fn(*a, **k)
            finally:
                timers["in_report"] = False

        return wrapper

    cli_design.Progress = Stamp
    output.design_figures = timed_figures(output.design_figures)
    common.figure_svg = svg_wrapper(common.figure_svg)
    output._report_html = report_wrapper(output._report_html)
    sink = io.StringIO()
    stdout, sys.stdout = sys.stdout, sink
    try:
        status = cli_main.main(["design", "--out", out])
    finally:
        sys.stdout = stdout
    t_end = _now()
    rec: dict[str, Any] = {
        "package": str(Path(flexjoint.__file__).resolve().parent),
        "status": status,
        "stdout": sink.getvalue(),
    }
    for c, pre in ((0, ""), (1, "cpu_")):  # wall clock, then this process's CPU time
        stages = dict.fromkeys(STAGES, 0.0)
        bounds = [*marks, (t_end, "end")]
        for (t0, name), (t1, _) in zip(bounds, bounds[1:], strict=False):
            if name == "output":
                stages["figures"] += timers["figures"][c]
                stages["report"] += (t1[c] - t0[c]) - timers["figures"][c]
            else:
                stages[name] += t1[c] - t0[c]
        rec[pre + "imports"] = t_imported[c] - t_start[c]
        rec[pre + "setup"] = (marks[0][0] if marks else t_end)[c] - t_imported[c]
        rec[pre + "run"] = t_end[c] - t_imported[c]
        rec[pre + "stages"] = stages
    print(json.dumps(rec))


def _now() -> tuple[float, float]:
    """(wall clock, this process's CPU time) in seconds."""
    return time.perf_counter(), time.process_time()


# --------------------------------------------------------------------------- parent
def _baseline_src(commit: str, dest: Path) -> Path:
    """``src/`` of ``commit`` extracted into ``dest`` with ``git archive``."""
    try:
        tar = subprocess.run(
            ["git", "-C", str(ROOT), "archive", "--format=tar", commit, "src"],
            capture_output=True,
            check=True,
        ).stdout
    except subprocess.CalledProcessError as exc:
        sys.exit(
            f"error: baseline commit {commit} is not in this clone's history "
            f"({exc.stderr.decode().strip()}); fetch it (git fetch --unshallow) or pass "
            "--baseline-src DIR"
        )
    with tarfile.open(fileobj=io.BytesIO(tar)) as tf:
        try:
            tf.extractall(dest, filter="data")
        except TypeError:  # Python < 3.11.4: no filter (the archive is this clone's own)
            tf.extractall(dest)  # noqa: S202
    return dest / "src"


def _run_child(src: Path, out: Path) -> dict[str, Any]:
    env = {**os.environ, "PYTHONPATH": str(src)}
    t0 = time.perf_counter()
    p = subprocess.run(
        [sys.executable, __file__, "--child", str(out)],
        env=env,
        capture_output=True,
        text=True,
        check=False,
    )
    wall = time.perf_counter() - t0
    if p.returncode != 0:
        sys.exit(f"error: the design run of {src} failed:\n{p.stderr[-3000:]}")
    rec = json.loads(p.stdout.strip().splitlines()[-1])
    if Path(rec["package"]) != (src / "flexjoint").resolve():
        sys.exit(f"error: the child imported {rec['package']}, not {src / 'flexjoint'}")
    rec["wall"] = wall
    return rec


def _help_time(src: Path, repeat: int) -> float:
    env = {**os.environ, "PYTHONPATH": str(src)}
    best = math.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        subprocess.run(
            [sys.executable, "-m", "flexjoint.cli", "--help"],
            env=env,
            capture_output=True,
            check=True,
        )
        best = min(best, time.perf_counter() - t0)
    return best


def compare(a: Any, b: Any, path: str = "") -> tuple[list[str], float]:
    """Differences between two JSON values (strings exact, numbers to RTOL/ATOL).

    Returns the list of differences (paths) and the largest relative difference
    of the numbers.
    """
    if isinstance(a, bool) or isinstance(b, bool):
        return ([] if a == b else [f"{path}: {a!r} != {b!r}"]), 0.0
    if isinstance(a, (int, float)) and isinstance(b, (int, float)):
        d = abs(a - b)
        rel = d / max(abs(a), abs(b)) if d else 0.0
        ok = d <= ATOL + RTOL * max(abs(a), abs(b))
        return ([] if ok else [f"{path}: {a!r} != {b!r} (rel {rel:.2e})"]), rel
    if isinstance(a, dict) and isinstance(b, dict):
        if list(a) != list(b):
            return [f"{path}: keys {sorted(set(a) ^ set(b))} differ"], 0.0
        diffs, worst = [], 0.0
        for k in a:
            d, w = compare(a[k], b[k], f"{path}.{k}")
            diffs += d
            worst = max(worst, w)
        return diffs, worst
    if isinstance(a, list) and isinstance(b, list):
        if len(a) != len(b):
            return [f"{path}: lengths {len(a)} != {len(b)}"], 0.0
        diffs, worst = [], 0.0
        for i, (x, y) in enumerate(zip(a, b, strict=True)):
            d, w = compare(x, y, f"{path}[{i}]")
            diffs += d
            worst = max(worst, w)
        return diffs, worst
    return ([] if a == b else [f"{path}: {a!r} != {b!r}"]), 0.0


def _best(runs: list[dict[str, Any]]) -> dict[str, Any]:
    """Per stage, the fastest of the runs (load only ever adds time)."""
    best = dict(min(runs, key=lambda r: r["run"]))
    for pre in ("", "cpu_"):
        best[pre + "stages"] = {s: min(r[pre + "stages"][s] for r in runs) for s in STAGES}
        for key in ("imports", "setup", "run"):  # each its own best
            best[pre + key] = min(r[pre + key] for r in runs)
    best["wall"] = min(r["wall"] for r in runs)
    return best


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--child", metavar="OUT", help=argparse.SUPPRESS)
    ap.add_argument("--repeat", type=int, default=1, help="runs of each tree (best is shown)")
    ap.add_argument("--baseline", default=BASELINE, help="baseline commit (default: %(default)s)")
    ap.add_argument("--baseline-src", type=Path, help="use this src/ tree as the baseline")
    ap.add_argument("--keep", type=Path, help="keep the outputs of the last runs in this directory")
    args = ap.parse_args()
    if args.child:
        _child(args.child)
        return 0
    with tempfile.TemporaryDirectory(prefix="flexjoint-bench-") as tmp:
        work = args.keep or Path(tmp)
        base_src = args.baseline_src or _baseline_src(args.baseline, Path(tmp) / "baseline")
        new_src = ROOT / "src"
        runs: dict[str, list[dict[str, Any]]] = {"baseline": [], "new": []}
        for i in range(args.repeat):
            for name, src in (("baseline", base_src), ("new", new_src)):
                out = work / f"out-{name}"
                runs[name].append(_run_child(src.resolve(), out))
                print(
                    f"run {i + 1}/{args.repeat} {name}: {runs[name][-1]['run']:.2f} s",
                    file=sys.stderr,
                )
        diffs, worst = [], 0.0
        for fname in ("metrics.json", "controller.json"):
            a = json.loads((work / "out-baseline" / fname).read_text())
            b = json.loads((work / "out-new" / fname).read_text())
            d, w = compare(a, b, fname)
            diffs += d
            worst = max(worst, w)
        help_b, help_n = _help_time(base_src, 3), _help_time(new_src, 3)
    b, n = _best(runs["baseline"]), _best(runs["new"])
    label = args.baseline_src or args.baseline[:12]
    print(f"flexjoint design on the default: baseline {label} vs this tree")
    print(
        f"(seconds, best of {args.repeat} runs each, measured under the machine's load; "
        "CPU: the run's own process time, less sensitive to the load than the wall clock)"
    )
    print(
        f"{'stage':20s} {'baseline':>9s} {'new':>9s} {'ratio':>7s}   "
        f"{'CPU base':>9s} {'CPU new':>9s}"
    )
    rows = [("setup (config)", "setup")]
    rows += [(s, s) for s in STAGES]
    rows += [("total after imports", "run"), ("imports", "imports")]

    def val(rec: dict[str, Any], key: str, pre: str) -> float:
        return rec[pre + "stages"][key] if key in STAGES else rec[pre + key]

    for name, key in rows:
        tb, tn = val(b, key, ""), val(n, key, "")
        cb, cn = val(b, key, "cpu_"), val(n, key, "cpu_")
        ratio = tb / tn if tn > 0 else math.inf
        print(f"{name:20s} {tb:9.3f} {tn:9.3f} {ratio:6.1f}x   {cb:9.3f} {cn:9.3f}")
    for name, tb, tn in (
        ("wall with imports", b["wall"], n["wall"]),
        ("flexjoint --help", help_b, help_n),
    ):
        print(f"{name:20s} {tb:9.3f} {tn:9.3f} {tb / tn if tn > 0 else math.inf:6.1f}x")
    ok_out = not diffs and b["stdout"] == n["stdout"]
    print(
        "outputs (metrics.json, controller.json): "
        + ("equal" if not diffs else f"{len(diffs)} DIFFERENCES")
        + f" (rtol {RTOL:g}, atol {ATOL:g}; largest relative difference {worst:.2e}); "
        + f"command output {'equal' if b['stdout'] == n['stdout'] else 'DIFFERS'}"
    )
    for d in diffs[:20]:
        print(f"  {d}")
    met = n["run"] <= TARGET_RUN and n["wall"] <= TARGET_WALL
    print(
        f"targets: <= {TARGET_RUN:g} s after the imports ({n['run']:.2f} s), <= {TARGET_WALL:g} s "
        f"wall ({n['wall']:.2f} s): {'met' if met else 'NOT met'} (under load)"
    )
    return 0 if ok_out else 1


if __name__ == "__main__":
    sys.exit(main())
