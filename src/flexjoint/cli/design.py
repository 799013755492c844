"""The ``flexjoint design`` subcommand (thin: the job is :func:`flexjoint.design_nested`)."""

from __future__ import annotations

import argparse
from pathlib import Path

from .progress import Progress

__all__ = ["add_parser", "run"]


def add_parser(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Register the subcommand on ``subparsers`` and return its parser."""
    d = subparsers.add_parser(
        "design",
        help="design a verified nested velocity/position controller",
        description="Design a nested velocity/position H-infinity controller from a TOML "
        "config (default: the built-in COMAU axis-1 design of the study's chapter 4) and "
        "write controller.json, metrics.json, figures and report.html. Exit status: 0 met, "
        "1 a requirement missed, 2 bad input or infeasible design, 3 internal error.",
    )
    d.add_argument(
        "config", nargs="?", type=Path, help="TOML design config (see `flexjoint config`)"
    )
    d.add_argument(
        "--out",
        type=Path,
        default=Path("flexjoint-out"),
        help="output directory (default: %(default)s)",
    )
    d.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="TABLE.KEY=VALUE",
        help="override a config field (repeatable; VALUE in TOML syntax), validated like the "
        "file, e.g. position.post.kc=1.2",
    )
    d.add_argument("--no-figures", action="store_true", help="skip figures (faster)")
    d.add_argument("-q", "--quiet", action="store_true", help="no progress messages")
    d.set_defaults(func=run)
    return d


def run(args: argparse.Namespace) -> int:
    """Run ``flexjoint design``: load or build the config, design, write the outputs.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line of the subcommand.

    Returns
    -------
    int
        The exit status (bad input raises; :func:`flexjoint.cli.main` maps it to 2).
    """
    from ..design.config import default_config, load_config
    from ..design.job import design_nested
    from ..design.output import write_design
    from ..fileio import check_output_dir

    say = Progress(args.quiet)
    check_output_dir(args.out)  # fail now, not after the design; nothing created yet
    structure = None
    if args.config is None:
        say("no config given: the built-in default (COMAU axis 1, chapter-4 nested design)")
        cfg = load_config(None, args.set) if args.set else default_config()
    else:
        cfg = load_config(args.config, args.set)
        structure = _structure_table(args.config, args.set)
    say(f"Kt = {cfg.blocks.Kt:g}: {cfg.blocks.Kt_note}")
    d = design_nested(cfg, progress=say)
    say(f"writing results to {args.out}")
    paths = write_design(d, args.out, figures=not args.no_figures)
    for ld in (d.velocity, d.position):
        m = ld.metrics
        print(
            f"{ld.name:9s} loop: gamma = {ld.synthesis.gamma:.5g}, Kc = {ld.kc:.4g}, "
            f"overshoot = {100 * m.overshoot:.3f} %, rise time (10-90 %) = {m.rise_time:.4g} s, "
            f"settling (5 %) = {m.settling_time:.4g} s, PM = {ld.margins.phase_margin:.1f} deg"
        )
    missed = [
        f"{ld.name} {name} = {r['value']:.4g} > {r['limit']:.4g}"
        for ld in (d.velocity, d.position)
        for name, r in ld.requirements.items()
        if not r["passed"]
    ]
    verdict = (
        "met" if d.passed else "MISSED (" + "; ".join(missed or ["nested loop unstable"]) + ")"
    )
    print(f"requirements {verdict}; wrote {', '.join(sorted(paths))}")
    if structure is not None:
        _run_structure(cfg, structure, args.out, say)
    return 0 if d.passed else 1


def _structure_table(path: Path, sets: list[str]):
    """The validated ``[structure]`` table of a config file (after ``--set``), or ``None``."""
    from ..design.config import apply_overrides, read_toml
    from ..design.structure import parse_structure

    data = apply_overrides(read_toml(path), sets)
    return parse_structure(data["structure"]) if "structure" in data else None


def _run_structure(cfg, spec, out: Path, say: Progress) -> None:
    """Tune the ``[structure]`` velocity controller, print it, write structured.json."""
    from ..design.structure import design_structured_velocity
    from ..fileio import atomic_write_json

    sv = design_structured_velocity(cfg, spec, progress=say)
    r = sv.result
    print(f"structured velocity controller: {r.structure.describe(r.x)}")
    print(
        f"  worst gamma over {len(sv.inertias)} inertia(s) = {r.gamma:.5g} (re-measured), "
        f"full-order gamma_opt max = {max(r.gamma_opt):.5g}, ratio = {r.ratio:.4f}, "
        f"tuning {r.solve_time:.3g} s ({len(r.restarts)} restarts, seed {spec.seed})"
    )
    for jl, loop, m in zip(sv.inertias, sv.loops, sv.metrics, strict=True):
        what = (
            f"overshoot = {100 * m.overshoot:.3f} %, rise time (10-90 %) = {m.rise_time:.4g} s"
            if m is not None
            else "metrics unavailable"
        )
        print(f"  Jl = {jl:.6g}: {'stable' if loop.stable else 'UNSTABLE'}, {what}")
    path = atomic_write_json(out / "structured.json", sv.to_dict())
    print(f"wrote {path.name}")
