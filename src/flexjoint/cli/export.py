"""The ``flexjoint export`` subcommand (thin: the work is in :mod:`flexjoint.discrete.export`).

    flexjoint export CONTROLLER.json --fs HZ --format json|c
        [--loop velocity|position|both] [--method tustin|zoh] [--prewarp RAD_S]
        [--allow-fast-poles] [--out DIR]
    flexjoint export CONTROLLER.json --fs HZ --format c --loop velocity
        --antiwindup auto|conditioning|observer|back-calculation [--torque-limit NM]
    flexjoint export SCHEDULE.json --fs HZ --format json|c [--points N] [...]

The input's ``format`` decides: a ``schedule.json`` (``flexjoint schedule``) is
exported as one scheduling table with the fixed position controller
(:func:`flexjoint.discrete.export.export_schedule`), a ``controller.json`` loop by loop.

Wired into :mod:`flexjoint.cli.main` by ``cli_export.add_parser(sub)``; errors are
reported by ``cli.main`` (exit status 2, one ``error: <field>: ...`` line).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

__all__ = ["add_parser", "run"]


def add_parser(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Register the ``export`` subcommand on ``subparsers``.

    Examples
    --------
    >>> p = argparse.ArgumentParser(prog="flexjoint")
    >>> e = add_parser(p.add_subparsers(dest="command"))
    >>> a = p.parse_args(["export", "c.json", "--fs", "2000", "--format", "c"])
    >>> a.fs, a.format, a.loop, a.method, a.prewarp
    (2000.0, 'c', 'both', 'tustin', None)
    """
    e = subparsers.add_parser(
        "export",
        help="discretise a designed controller and export it (JSON or C header)",
        description="Discretise the loop controllers of a controller.json (written by "
        "`flexjoint design`) at the sample rate FS (Tustin, optionally prewarped, or ZOH), "
        "check the discrete frequency response against the continuous one up to 0.2 x "
        "Nyquist, split into real second-order sections (direct form II transposed) and "
        "write flexjoint_<loop>.json or a self-contained C99 header flexjoint_<loop>.h. "
        "A schedule.json (a controller that follows the link inertia) is written as one "
        "scheduling table (--points rows, uniform in 1/Jl, interpolated linearly) with the "
        "fixed position controller: flexjoint_schedule.json or flexjoint_schedule.h.",
    )
    e.add_argument(
        "controller",
        type=Path,
        metavar="CONTROLLER.json",
        help="design output (controller.json, or a schedule.json)",
    )
    e.add_argument("--fs", type=float, required=True, metavar="HZ", help="sample rate (Hz)")
    e.add_argument("--format", choices=("json", "c"), required=True, help="coefficient file format")
    e.add_argument(
        "--loop",
        choices=("velocity", "position", "both"),
        default="both",
        help="which loop controller(s) to export (default: both)",
    )
    e.add_argument(
        "--method", choices=("tustin", "zoh"), default="tustin", help="discretisation method"
    )
    e.add_argument(
        "--prewarp",
        type=float,
        default=None,
        metavar="RAD_S",
        help="Tustin prewarping frequency (rad/s), in (0, pi*fs)",
    )
    e.add_argument(
        "--allow-fast-poles",
        action="store_true",
        help="discretise (with a warning) even if a controller pole lies beyond Nyquist",
    )
    e.add_argument(
        "--points",
        type=int,
        default=None,
        metavar="N",
        help="schedule.json only: rows of the scheduling table (default 17)",
    )
    e.add_argument(
        "--antiwindup",
        choices=("auto", "conditioning", "observer", "back-calculation"),
        help="C header of the velocity controller in state space with anti-windup, clipping "
        "its output at --torque-limit / Kt itself (flexjoint_velocity_aw.h; needs --format c "
        "--loop velocity; docs/controller-file.md#c-header-anti-windup)",
    )
    e.add_argument(
        "--torque-limit", type=float, default=25.0, metavar="NM", help="with --antiwindup (N m)"
    )
    e.add_argument("--out", type=Path, default=Path("flexjoint-export"), help="output directory")
    e.set_defaults(func=run)
    return e


def run(args: argparse.Namespace) -> int:
    """Run ``flexjoint export``; prints one line per exported loop.

    Returns 0 on success; bad input raises :class:`flexjoint.errors.InputError`
    (turned into exit status 2 by ``cli.main``).
    """
    from ..discrete.export import LOOPS, export_controller, file_format
    from ..errors import InputError
    from ..fileio import check_output_dir

    check_output_dir(args.out)
    try:
        kind = file_format(args.controller)
    except InputError:  # unreadable: reported by the controller.json reader as before
        kind = ""
    if kind == "flexjoint.schedule":
        return _run_schedule(args)
    if args.points is not None:
        raise InputError("--points", "only applies to a schedule.json")
    if args.antiwindup is not None:
        return _run_antiwindup(args)
    loops = LOOPS if args.loop == "both" else (args.loop,)
    try:
        results = export_controller(
            args.controller,
            args.fs,
            args.format,
            loops=loops,
            method=args.method,
            prewarp=args.prewarp,
            out=args.out,
            allow_fast_poles=args.allow_fast_poles,
        )
    except InputError as exc:  # the library's `path` is the command's CONTROLLER.json
        if exc.field == "path":
            raise InputError("CONTROLLER.json", exc.message) from None
        raise
    for r in results:
        if r.meta.get("remark"):  # also in the file's header / record
            print(f"remark: {r.loop} controller: {r.meta['remark']}", file=sys.stderr)
        c = r.comparison
        print(
            f"{r.loop:9s} controller: {r.sos.n_sections} sections at {r.sos.fs:g} Hz "
            f"({args.method}), fastest pole {r.nyquist_ratio:.3g} x Nyquist, "
            f"max |Kd - K|/|K| = {c.max_rel_diff:.3g} at {c.omega_at_max:.4g} rad/s "
            f"(up to {c.max_fraction:g} x Nyquist); wrote {r.path}"
        )
    sys.stdout.flush()
    return 0


def _run_antiwindup(args: argparse.Namespace) -> int:
    """``--antiwindup``: the velocity controller's state-space header."""
    from ..errors import InputError
    from ..simulate.antiwindup_export import export_velocity_antiwindup

    if args.format != "c" or args.loop != "velocity":
        raise InputError("--antiwindup", "needs --format c --loop velocity (the torque loop)")
    r = export_velocity_antiwindup(
        args.controller,
        args.fs,
        scheme=args.antiwindup,
        torque_limit=args.torque_limit,
        method=args.method,
        prewarp=args.prewarp,
        out=args.out,
    )
    print(
        f"velocity  controller: {r.controller.nstates} states at {args.fs:g} Hz ({args.method}), "
        f"{r.antiwindup.note}, clips u_c at {r.limit:.6g}; wrote {r.path}"
    )
    sys.stdout.flush()
    return 0


def _run_schedule(args: argparse.Namespace) -> int:
    from ..discrete.export import export_schedule
    from ..errors import InputError
    from ..schedule.file import read_schedule_file

    if args.loop != "both":
        raise InputError("--loop", "a schedule.json is exported whole (both loops)")
    sf = read_schedule_file(args.controller, field="controller")
    r = export_schedule(
        sf,
        args.fs,
        args.format,
        points=17 if args.points is None else args.points,
        method=args.method,
        prewarp=args.prewarp,
        out=args.out,
        allow_fast_poles=args.allow_fast_poles,
        source=str(args.controller),
    )
    t, c = r.table, r.table.checks
    print(
        f"velocity  controller: scheduling table, {t.n_rows} rows x {t.n_states} states at "
        f"{t.fs:g} Hz ({t.method}), Jl in [{t.jl_range[0]:.6g}, {t.jl_range[1]:.6g}] kg m^2; "
        f"interpolation error {c.interpolation_error:.3g} (at Jl = "
        f"{c.interpolation_error_jl:.5g}), max |Kd - K|/|K| = {c.discretisation_error:.3g} "
        f"at the rows (up to {c.max_fraction:g} x Nyquist)"
    )
    print(
        f"position  controller: {t.position.n_sections} sections, max |Kd - K|/|K| = "
        f"{c.position_discretisation_error:.3g}; fastest pole {c.nyquist_ratio:.3g} x Nyquist; "
        f"wrote {r.path}"
    )
    sys.stdout.flush()
    return 0
