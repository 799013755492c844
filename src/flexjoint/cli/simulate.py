"""The ``flexjoint simulate`` subcommand (thin: the work is in :mod:`flexjoint.simulate.nested`).

    flexjoint simulate [CONFIG.toml] [--controller controller.json] [--out DIR]
        [--mode continuous|discrete] [--fs HZ] [--method tustin|zoh]
        [--reference step|ramp] [--amplitude A] [--duration S] [--torque-limit NM]
        [--load-step NM] [--load-time S] [--antiwindup SCHEME] [--no-figures] [-q]

CONFIG (default: the built-in config) supplies the ``[simulation]`` settings,
which the flags override, and the requirements checked on a simulated step
(``[position.requirements]`` on the motor angle, ``[position.link_requirements]``
on the link angle). Without ``--controller`` the nested controller is designed
from CONFIG first. Wired into :mod:`flexjoint.cli.main` by ``cli_simulate.add_parser(sub)``.
Exit status: 0 requirements met, 1 a requirement missed on the simulated
response (files are written), 2 bad input, 3 internal error.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

__all__ = ["add_parser", "run"]


def add_parser(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Register the ``simulate`` subcommand on ``subparsers``.

    Examples
    --------
    >>> p = argparse.ArgumentParser(prog="flexjoint")
    >>> s = add_parser(p.add_subparsers(dest="command"))
    >>> a = p.parse_args(["simulate", "--mode", "discrete", "--fs", "4000", "--amplitude", "0.1"])
    >>> a.config, a.mode, a.fs, a.amplitude, a.torque_limit
    (None, 'discrete', 4000.0, 0.1, None)
    """
    s = subparsers.add_parser(
        "simulate",
        help="simulate the nested loop with the torque saturation (step or ramp)",
        description="Simulate the nested velocity/position loop of the COMAU motor-link model "
        "with the motor torque saturated at +-torque_limit (default 25 N m), continuous or "
        "discretised controllers, and write simulation.json (settings, metrics, conventions), "
        "simulation.csv and simulation.svg. Without --controller the controller is designed "
        "from CONFIG (default: the built-in config) first. Exit status: 0 met, 1 a "
        "requirement missed on the simulated step, 2 bad input, 3 internal error.",
    )
    s.add_argument("config", nargs="?", type=Path, help="TOML config (see `flexjoint config`)")
    s.add_argument(
        "--controller",
        type=Path,
        metavar="controller.json",
        help="simulate this design output (its controllers, blocks and plant parameters) "
        "instead of designing; CONFIG then supplies only [simulation] and the requirements",
    )
    s.add_argument(
        "--out",
        type=Path,
        default=Path("flexjoint-simulate"),
        help="output directory (default: %(default)s)",
    )
    s.add_argument("--mode", choices=("continuous", "discrete"), help="controller mode")
    s.add_argument("--fs", type=float, metavar="HZ", help="sample rate of the discrete mode")
    s.add_argument("--method", choices=("tustin", "zoh"), help="discretisation (discrete mode)")
    s.add_argument("--reference", choices=("step", "ramp"), help="reference shape")
    s.add_argument(
        "--amplitude", type=float, metavar="A", help="step (rad, motor side) or ramp slope (rad/s)"
    )
    s.add_argument("--duration", type=float, metavar="S", help="simulated time (s)")
    s.add_argument("--torque-limit", type=float, metavar="NM", help="|um| limit (N m); inf: none")
    s.add_argument("--load-step", type=float, metavar="NM", help="load torque on the link (N m)")
    s.add_argument("--load-time", type=float, metavar="S", help="start of the load step (s)")
    s.add_argument(
        "--antiwindup",
        choices=("none", "back-calculation", "conditioning", "observer", "lmi", "auto"),
        help="anti-windup of the controllers under the torque limit (default none; auto: the "
        "recommended scheme for the controllers, docs/method.md#anti-windup)",
    )
    s.add_argument("--no-figures", action="store_true", help="skip the figure")
    s.add_argument("-q", "--quiet", action="store_true", help="no progress messages")
    s.set_defaults(func=run)
    return s


def run(args: argparse.Namespace) -> int:
    """Run ``flexjoint simulate``; bad input raises (exit 2 via ``cli.main``)."""
    from ..design.config import (
        DEFAULT_CONFIG,
        default_config_text,
        parse_config,
        parse_simulation,
        read_toml,
    )
    from ..fileio import check_output_dir
    from ..simulate.loop import controllers_from_design
    from ..simulate.nested import simulate_nested
    from ..simulate.output import load_controllers, write_simulation
    from .progress import Progress

    say = Progress(args.quiet)
    check_output_dir(args.out)  # nothing is created until the results are written
    if args.config is None:
        import tomllib

        data, base, source = (
            tomllib.loads(default_config_text()),
            None,
            f"built-in {DEFAULT_CONFIG}",
        )
    else:
        data, base, source = read_toml(args.config), args.config.parent, str(args.config)
    cfg = parse_config(data, base_dir=base)
    flags = {
        "mode": args.mode,
        "fs": args.fs,
        "method": args.method,
        "reference": args.reference,
        "amplitude": args.amplitude,
        "duration": args.duration,
        "torque_limit": args.torque_limit,
        "load_step": args.load_step,
        "load_time": args.load_time,
        "antiwindup": args.antiwindup,
    }
    settings = parse_simulation(data.get("simulation"), **flags)
    if args.controller is not None:
        say(f"controllers from {args.controller}")
        ctrl = load_controllers(args.controller)
    else:
        from ..design.job import design_nested

        say(f"no --controller: designing from {source}")
        ctrl = controllers_from_design(design_nested(cfg, progress=say))
    say(
        f"simulating ({settings.mode}, {settings.reference} {settings.amplitude:g}, "
        f"{settings.duration:g} s, torque limit {settings.torque_limit:g} N m)"
    )
    res = simulate_nested(ctrl, settings)
    checks = res.check_requirements(cfg.position.requirements, cfg.position.link_requirements)
    meta = {
        "config": source,
        "controller": str(args.controller or "designed from config"),
        "requirements": checks,
    }
    paths = write_simulation(res, args.out, figures=not args.no_figures, meta=meta)
    for label, m in (("motor", res.motor_metrics), ("link", res.link_metrics)):
        if m is not None:
            print(
                f"{label:5s}: overshoot = {100 * m.overshoot:.3f} %, rise time (10-90 %) = "
                f"{m.rise_time:.4g} s, settling (5 %) = {m.settling_time:.4g} s"
            )
    print(
        f"torque: max |um| = {res.max_abs_torque:.4g} N m (command {res.max_abs_torque_command:.4g}"
        f" N m), {1000 * res.time_in_saturation:.3g} ms in saturation"
    )
    aw = res.extra.get("antiwindup")
    print(f"anti-windup: {aw['note'] if aw else 'none'}")
    missed = [
        f"{k} = {v['value']:.4g} > {v['limit']:.4g}" for k, v in checks.items() if not v["passed"]
    ]
    verdict = "met" if not missed else "MISSED (" + "; ".join(missed) + ")"
    print(f"requirements {verdict if checks else 'none checked'}; wrote {', '.join(sorted(paths))}")
    sys.stdout.flush()
    return 1 if missed else 0
