"""``flexjoint benchmark``: score a discrete controller on the four-mass
robot-axis benchmark (a thin layer over :mod:`flexjoint.robot_benchmark`).

    flexjoint benchmark CONTROLLER.json [--out DIR] [--plots] [--seed N] [--nominal-only]
    flexjoint benchmark --pid [--out DIR]
    flexjoint benchmark --hinf [--out DIR]
    flexjoint benchmark --best [--budget N] [--out DIR]
                                   (the record: searches, designs, scores, writes the controller)

Exit status: 0 when every requirement is met, 1 when one is missed (the
summary names it), 2 on bad input (printed by the main CLI as ``error: ...``).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

__all__ = ["add_parser", "run"]


def add_parser(subparsers: Any) -> argparse.ArgumentParser:
    """Register the ``benchmark`` sub-command on an argparse ``subparsers``.

    Examples
    --------
    >>> p = argparse.ArgumentParser(prog="flexjoint")
    >>> sub = p.add_subparsers(dest="command")
    >>> _ = add_parser(sub)
    >>> p.parse_args(["benchmark", "--pid"]).pid
    True
    """
    b = subparsers.add_parser(
        "benchmark",
        help="score a discrete controller on the four-mass robot-axis benchmark",
        description="Simulate the benchmark's 55 s disturbance scenario on the nominal "
        "model, the stability checks (gain x 2.5, delay x 4) and model sets 1 and 2, "
        "print the scores and write benchmark.json (and figures with --plots). The "
        "controller JSON holds dt = 0.0005 and one of ss (A, B, C, D), zpk (gain, "
        "zeros, poles as [re, im]) or tf (num, den); it maps e = -qm_measured to u.",
    )
    src = b.add_mutually_exclusive_group(required=True)
    src.add_argument("controller", nargs="?", type=Path, help="discrete controller JSON file")
    src.add_argument("--pid", action="store_true", help="the benchmark's example PID")
    src.add_argument(
        "--hinf",
        action="store_true",
        help="design flexjoint's H-infinity loop-shaping controller for the benchmark and score it",
    )
    src.add_argument(
        "--best",
        action="store_true",
        help="design flexjoint's benchmark record (H-infinity loop shaping, own torque limit "
        "with anti-windup; its constants found by a deterministic search against the "
        "benchmark score from rule-based start values, about eleven minutes), score it and "
        "the example PID in the same run, and write benchmark.json, the scored "
        "benchmark_controller.json and its C header benchmark_controller.h (default "
        "--out flexjoint-benchmark)",
    )
    b.add_argument(
        "--budget",
        type=int,
        default=None,
        help="with --best: designs the search scores at most (default 120; fewer is faster "
        "and may score worse)",
    )
    b.add_argument("--out", type=Path, default=None, help="directory for benchmark.json")
    b.add_argument("--plots", action="store_true", help="also write SVG figures (needs --out)")
    b.add_argument("--seed", type=int, default=0, help="measurement-noise seed (default 0)")
    b.add_argument(
        "--nominal-only", action="store_true", help="nominal model and stability checks only"
    )
    b.add_argument("-q", "--quiet", action="store_true", help="no progress messages")
    b.set_defaults(func=run)
    return b


def _fmt(m: dict[str, float]) -> str:
    e = " ".join(f"{m[f'e{i}']:.2f}" for i in range(1, 9))
    ts = " ".join(f"{m[f'Ts{i}']:.2f}" for i in range(1, 5))
    return (
        f"e1..e8 = [{e}] mm; Ts1..Ts4 = [{ts}] s; torque noise = {m['torque_noise']:.2f}, "
        f"max = {m['max_torque']:.2f}, rms = {m['rms_torque']:.3f} N m"
    )


def run(args: argparse.Namespace) -> int:
    """Run the benchmark for the parsed arguments; returns the exit status."""
    from ..errors import InputError
    from ..fileio import atomic_write_json
    from ..robot_benchmark.controllers import example_pid, load_controller
    from ..robot_benchmark.scoring import run_benchmark

    if args.plots and args.out is None:
        raise InputError("--plots", "needs --out DIR")
    if args.out is not None:
        from ..fileio import check_output_dir

        check_output_dir(args.out)  # before the simulations, not after them

    def say(msg: str) -> None:
        if not args.quiet:
            print(msg, file=sys.stderr, flush=True)

    aw = None
    if args.budget is not None and not args.best:
        raise InputError("--budget", "only with --best")
    if args.best:
        from ..robot_benchmark.record import BUDGET, best_record

        budget = BUDGET if args.budget is None else args.budget
        if budget < 1:
            raise InputError("--budget", f"must be an integer >= 1, got {budget}")
        say(
            "searching the benchmark record's constants (H-infinity loop shaping + torque "
            f"limit + anti-windup; at most {budget} designs scored)"
        )
        rec, search = best_record(budget=budget, seed=args.seed, progress=say)
        K, aw = rec.controller, (rec.antiwindup.gain, rec.torque_limit)
        label = (
            f"flexjoint benchmark record (gamma {rec.design.gamma:.4g}, {rec.antiwindup.scheme} "
            f"anti-windup, own limit {rec.torque_limit:.4g} N m)"
        )
        print(
            f"search: start total {search.start_total:.2f}, best {search.result.total:.2f} after "
            f"{search.evals} designs on the active set and {search.full_runs} full benchmarks "
            f"in {search.seconds:.0f} s"
        )
        print(
            "record constants: " + ", ".join(f"{k} {v:.6g}" for k, v in search.parameters.items())
        )
        if args.out is None:
            args.out = Path("flexjoint-benchmark")
    elif args.hinf:
        from ..robot_benchmark.hinf_design import design_benchmark_controller

        say("designing the H-infinity loop-shaping controller (central solver, Tustin at 0.5 ms)")
        d = design_benchmark_controller()
        K = d.controller
        label = f"flexjoint H-infinity loop shaping (gamma {d.gamma:.4g})"
    elif args.pid:
        K, label = example_pid(), "example PID"
    else:
        from ..robot_benchmark.controllers import load_antiwindup

        K, label = load_controller(args.controller), str(args.controller)
        spec = load_antiwindup(args.controller, K.nstates)
        aw = None if spec is None else (spec.gain, spec.torque_limit)

    groups = ("nominal",) if args.nominal_only else ("nominal", "set1", "set2")
    kw = {} if aw is None else {"antiwindup": aw[0], "torque_limit": aw[1]}
    r = run_benchmark(K, seed=args.seed, groups=groups, progress=say, keep_runs=args.plots, **kw)
    print(f"controller: {label} ({K.nstates} states)")
    if aw is not None:
        print(f"anti-windup gain on the states, own torque limit {aw[1]:g} N m")
    for name, g in r.groups.items():
        k = f"{g.K:.2f}" if g.K is not None else "none (requirement missed)"
        print(f"{name:8s} K = {k}; {_fmt(g.measures)}")
    for name, c in r.stability_checks.items():
        rad = ", ".join(f"{k} {v:.6f}" for k, v in c["spectral_radius"].items())
        print(f"stability {name}: {'stable' if c['stable'] else 'NOT stable'} (radius {rad})")
    if r.misses:
        for m in r.misses:
            print(f"requirement missed: {m}")
    elif r.total is not None:
        print(f"total = 0.6 K_nom + 1.0 K_set1 + 0.3 K_set2 = {r.total:.2f}")
    n_runs = len(r.stability_checks) + sum(len(g.models) for g in r.groups.values())
    print(f"{n_runs} closed-loop runs in {r.seconds:.1f} s")
    extra: dict[str, Any] = {}
    if args.best:
        say("scoring the example PID in the same run (the yardstick)")
        pid = run_benchmark(example_pid(), seed=args.seed, groups=groups, progress=say)
        ratio = r.total / pid.total if r.total is not None and pid.total else None
        print(f"example PID total = {pid.total:.2f}" if pid.total else "example PID: no total")
        if ratio is not None:
            print(f"record / example PID = {ratio:.4f} (goal <= 0.70)")
        extra = {"example_pid_total": pid.total, "ratio_to_example_pid": ratio}
    if args.out is not None:
        out = Path(args.out)
        summary = {"controller": label, "seed": args.seed, **extra, **r.to_dict()}
        atomic_write_json(out / "benchmark.json", summary)
        written = ["benchmark.json"]
        if args.best:
            from ..robot_benchmark.record import record_controller_dict

            score = {"total": r.total, "seed": args.seed, **extra, "search": search.log}
            from ..discrete.cheader_aw import export_antiwindup_header

            atomic_write_json(
                out / "benchmark_controller.json", record_controller_dict(rec, score=score)
            )
            meta = {"controller": label, "total": r.total, "seed": args.seed}
            export_antiwindup_header(
                K, aw[0], aw[1], meta, out / "benchmark_controller.h", name="fj_benchmark"
            )
            written += ["benchmark_controller.json", "benchmark_controller.h"]
        if args.plots:
            from ..plots._common import save_figure
            from ..plots.benchmark import benchmark_plot

            for group in r.groups:
                runs = {k: v for k, v in r.runs.items() if k.startswith(group)}
                if runs:
                    fig = benchmark_plot(runs, title=f"{label}: {group}")
                    save_figure(fig, out / f"benchmark_{group}.svg")
                    written.append(f"benchmark_{group}.svg")
        print(f"wrote {', '.join(str(out / w) for w in written)}")
    return 0 if r.passed else 1
