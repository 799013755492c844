"""The ``flexjoint analyze`` subcommand: robustness of a nested design over an uncertainty box.

    flexjoint analyze CONFIG.toml [--samples N] [--method M] [--seed S] [--out DIR]
        [--threads T] [--processes P | --workers W | --scheduler ADDRESS]
        [--chunk C] [--no-figures] [-q]

Where the batch engine runs (:func:`flexjoint.robustness.distributed.open_executor`,
the same for the sample sweep and the worst-case search; the results are
identical whichever way): in-process (default; ``--threads T`` threads), a
pool of ``--processes P`` worker processes, a Dask ``LocalCluster`` of
``--workers W`` worker processes started for the run, or an existing Dask
cluster ``--scheduler tcp://host:port`` (its workers need the same flexjoint,
numpy, scipy and python-control). Dask is optional: ``pip install "flexjoint[dask]"``.

``CONFIG.toml`` is a design config (:func:`flexjoint.design.config.parse_config`, see
``flexjoint config``) plus an ``[uncertainty]`` table::

    [uncertainty]
    method = "lhs"        # "lhs" (default), "random", "corners" or "grid"
    samples = 1000        # lhs / random: number of samples (--samples overrides)
    seed = 0              # lhs / random
    points = 11           # grid: points per parameter (one Table 5.1 row each)
    chunk = 2000          # samples per batch chunk (bounds memory)
    threads = 1
    worst_case = true     # also search the worst overshoot over the box

    [uncertainty.parameters.Kr]      # one table per uncertain parameter:
    rel = 0.10                       #   relative range (± 10 %), or
    # low = 172.0, high = 211.0      #   an absolute range
    # distribution = "normal"        #   "uniform" (default) or truncated "normal"
    # sigma = 5.0                    #   normal only (default: range / 4)

    [uncertainty.controllers]        # optional: fixed controllers instead of a design
    velocity = "4.13"                # a printed equation of the study, or a factored
    position = "4.23"                # transfer function such as "2 (s+1) / (s (s+10))"
    # json = "out/controller.json"   # or the controller.json of `flexjoint design`

Uncertain names: ``Jm, Jl, fm, f, K, Kr, d`` (motor-link parameters) and
``Kt`` (actuator gain). Without ``[uncertainty.controllers]`` the controllers
come from :func:`flexjoint.design.job.design_nested` on the config. Every sample's
nested loop is evaluated by :func:`flexjoint.robustness.batch.evaluate`
(internal stability, exact overshoot / rise time / settling time), its position
loop margins by :func:`flexjoint.robustness.distributed.map_margins` (same chunks),
and checked against ``[position.requirements]``.

Outputs in ``--out``, written as one atomic set
(:func:`flexjoint.robustness.analysis_output.write_analysis`): ``samples.csv``
(one row per sample; a grid: ``samples_<parameter>.csv`` per row),
``summary.json`` (box, controllers, table rows with definitions, worst case,
requirement pass counts), ``table.txt`` and, unless ``--no-figures``,
``nichols.svg`` (open loops ``L_p`` of up to 40 samples), ``histograms.svg``,
``scatter.svg`` (metrics against the uncertain parameters) and ``report.html``. Exit status: 0 when
every sample is stable and meets the requirements, 1 otherwise, 2 on bad input.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import InputError

__all__ = ["add_parser", "load_analyze_config", "run"]

_UNC = {"method", "samples", "seed", "points", "chunk", "threads", "worst_case"}
_UNC_ALL = _UNC | {"parameters", "controllers"}
METHODS = ("lhs", "random", "corners", "grid")


def add_parser(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Register the ``analyze`` subcommand on ``subparsers``.

    Examples
    --------
    >>> p = argparse.ArgumentParser(prog="flexjoint")
    >>> a = add_parser(p.add_subparsers(dest="command"))
    >>> ns = p.parse_args(["analyze", "c.toml", "--samples", "500"])
    >>> ns.samples, ns.method, str(ns.out), ns.workers, ns.scheduler
    (500, None, 'flexjoint-analyze', None, None)
    """
    a = subparsers.add_parser(
        "analyze",
        help="robustness of a nested design over an uncertainty box (batch engine)",
        description="Design (or load) the nested controllers of CONFIG, sample the "
        "[uncertainty] box, evaluate every sample's nested closed loop (stability, exact "
        "step metrics) in batch and write samples.csv, summary.json, table.txt and a "
        "Nichols chart. The batch runs in-process (default), on --processes worker "
        "processes, on a local Dask cluster (--workers) or on an existing one "
        "(--scheduler); the results are identical whichever way.",
    )
    a.add_argument("config", type=Path, metavar="CONFIG.toml", help="design config + [uncertainty]")
    a.add_argument("--samples", type=int, default=None, help="number of samples (lhs / random)")
    a.add_argument("--method", choices=METHODS, default=None, help="sampling method")
    a.add_argument("--seed", type=int, default=None, help="random seed")
    a.add_argument("--threads", type=int, default=None, help="worker threads (in-process)")
    where = a.add_mutually_exclusive_group()
    where.add_argument(
        "--processes", type=int, default=None, metavar="P", help="a pool of P worker processes"
    )
    where.add_argument(
        "--workers",
        type=int,
        default=None,
        metavar="W",
        help="run on a local Dask cluster of W worker processes (needs flexjoint[dask])",
    )
    where.add_argument(
        "--scheduler",
        default=None,
        metavar="ADDRESS",
        help="run on the existing Dask cluster at ADDRESS, e.g. tcp://host:8786",
    )
    a.add_argument("--chunk", type=int, default=None, help="samples per batch chunk")
    a.add_argument("--out", type=Path, default=Path("flexjoint-analyze"), help="output directory")
    a.add_argument("--no-figures", action="store_true", help="skip the Nichols chart")
    a.add_argument("-q", "--quiet", action="store_true", help="no progress messages")
    a.set_defaults(func=run)
    return a


def _int(where: str, v: Any, lo: int = 1) -> int:
    if isinstance(v, bool) or not isinstance(v, int) or v < lo:
        raise InputError(where, f"must be an integer >= {lo}, got {v!r}")
    return v


def load_analyze_config(path: str | Path) -> tuple[Any, dict[str, Any]]:
    """Read ``CONFIG.toml``: the design config and the validated ``[uncertainty]`` table.

    Examples
    --------
    >>> load_analyze_config("missing.toml")
    Traceback (most recent call last):
    ...
    flexjoint.errors.InputError: config: file not found: missing.toml
    """
    from ..design.config import parse_config, read_toml

    p = Path(path)
    data = read_toml(p)
    unc = data.pop("uncertainty", None)
    if unc is None:
        raise InputError("uncertainty", "missing table (see `flexjoint analyze --help`)")
    if not isinstance(unc, dict):
        raise InputError("uncertainty", "must be a table")
    unknown = sorted(set(unc) - _UNC_ALL)
    if unknown:
        raise InputError(f"uncertainty.{unknown[0]}", f"unknown key; allowed: {sorted(_UNC_ALL)}")
    if "parameters" not in unc:
        raise InputError("uncertainty.parameters", "missing: declare at least one parameter")
    cfg = parse_config(data, base_dir=p.parent)
    u = dict(unc)
    u.setdefault("method", "lhs")
    if u["method"] not in METHODS:
        raise InputError(
            "uncertainty.method", f"must be one of {list(METHODS)}, got {u['method']!r}"
        )
    for key, default in (("samples", 1000), ("points", 11), ("chunk", 2000), ("threads", 1)):
        u[key] = _int(f"uncertainty.{key}", u.get(key, default))
    u["seed"] = _int("uncertainty.seed", u.get("seed", 0), 0)
    if not isinstance(u.get("worst_case", True), bool):
        raise InputError("uncertainty.worst_case", "must be true or false")
    u.setdefault("worst_case", True)
    u["base_dir"] = p.parent
    return cfg, u


def _controller(where: str, v: Any) -> Any:
    from ..factored import parse_factored
    from ..study.printed import printed_tf

    if not isinstance(v, str):
        raise InputError(where, f"must be a printed equation or a factored TF, got {v!r}")
    if "s" in v:
        return parse_factored(v, where).tf()
    return printed_tf(v)


def _from_json(where: str, path: Path) -> tuple[Any, Any]:
    from ..lti import Zpk

    try:
        rec = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, json.JSONDecodeError) as exc:
        raise InputError(where, f"cannot read controller JSON {path}: {exc}") from None
    out = []
    for loop in ("velocity", "position"):
        try:
            z = rec[loop]["zpk"]
            out.append(
                Zpk(
                    z["gain"],
                    tuple(complex(a, b) for a, b in z["zeros"]),
                    tuple(complex(a, b) for a, b in z["poles"]),
                ).canonical()
            )
        except (KeyError, TypeError, ValueError):
            raise InputError(where, f"{path} has no {loop}.zpk record") from None
    return out[0], out[1]


def _controllers(cfg: Any, u: dict[str, Any], say) -> tuple[Any, Any, str]:
    c = u.get("controllers")
    if c is None:
        from ..design.job import design_nested

        say("designing the nested controllers (flexjoint.design.job.design_nested)")
        d = design_nested(cfg, progress=say)
        return d.velocity.controller, d.position.controller, "designed from the config"
    if not isinstance(c, dict):
        raise InputError("uncertainty.controllers", "must be a table")
    unknown = sorted(set(c) - {"velocity", "position", "json"})
    if unknown:
        raise InputError(
            f"uncertainty.controllers.{unknown[0]}",
            "unknown key; allowed: velocity, position, json",
        )
    if "json" in c:
        path = Path(c["json"])
        if not path.is_absolute():
            path = u["base_dir"] / path
        Kv, Kp = _from_json("uncertainty.controllers.json", path)
        return Kv, Kp, f"loaded from {path}"
    for k in ("velocity", "position"):
        if k not in c:
            raise InputError(f"uncertainty.controllers.{k}", "missing")
    Kv = _controller("uncertainty.controllers.velocity", c["velocity"])
    Kp = _controller("uncertainty.controllers.position", c["position"])
    return Kv, Kp, f"given: velocity {c['velocity']!r}, position {c['position']!r}"


def _samples(box: Any, u: dict[str, Any]) -> list[Any]:
    from ..robustness import corners, latin_hypercube, random_samples, table_rows

    m = u["method"]
    if m == "lhs":
        return [latin_hypercube(box, u["samples"], u["seed"])]
    if m == "random":
        return [random_samples(box, u["samples"], u["seed"])]
    if m == "corners":
        return [corners(box)]
    return table_rows(box, u["points"])


def _requirements(req: Any, res: Any) -> dict[str, Any]:
    ok = res.stable & res.velocity_stable
    out: dict[str, Any] = {"stable": int(ok.sum())}
    passed = ok.copy()
    for name, arr in (
        ("overshoot_max", res.overshoot),
        ("rise_time_max", res.rise_time),
        ("settling_time_max", res.settling_time),
    ):
        lim = getattr(req, name)
        if lim is None:
            continue
        good = ok & (arr <= lim)
        out[name] = {"limit": lim, "passed": int(good.sum())}
        passed &= good
    out["all_passed"] = int(passed.sum())
    return out


def run(args: argparse.Namespace) -> int:
    """Run ``flexjoint analyze``; returns the exit status (0 / 1; bad input raises)."""
    from ..lti import Zpk, to_zpk
    from ..robustness import UncertainBox, worst_case
    from ..robustness.analysis_output import write_analysis
    from ..robustness.batch import evaluate
    from ..robustness.distributed import check_executor_options, map_margins, open_executor
    from ..robustness.tables import DEFINITIONS, format_table, summary_row

    t0 = time.perf_counter()

    def say(msg: str) -> None:
        if not args.quiet:
            print(f"[{time.perf_counter() - t0:6.1f} s] {msg}", file=sys.stderr, flush=True)

    cfg, u = load_analyze_config(args.config)
    for key in ("samples", "seed", "threads", "chunk"):
        v = getattr(args, key)
        if v is not None:
            u[key] = _int(f"--{key}", v, 0 if key == "seed" else 1)
    processes = getattr(args, "processes", None)
    where = {
        "workers": getattr(args, "workers", None),
        "scheduler": getattr(args, "scheduler", None),
        "processes": 1 if processes is None else processes,
        "threads": u["threads"],
    }
    check_executor_options(**where, field_prefix="--")  # fail before a long design
    if args.method is not None:
        u["method"] = args.method
    b = cfg.blocks
    box = UncertainBox.from_spec(cfg.params, b.Kt, u["parameters"])
    for line in box.describe():
        say(f"uncertain: {line}")
    Kv, Kp, origin = _controllers(cfg, u, say)
    sets = _samples(box, u)
    total = sum(s.n for s in sets)
    done = [0]

    def progress(k: int, n: int, base: int = 0) -> None:
        say(f"evaluated {base + k}/{total} samples")

    rows, results = [], []
    wc = None
    with open_executor(**where, field_prefix="--") as ex:
        say(f"{total} samples ({u['method']}), chunks of {u['chunk']}, running {ex.description}")
        kw = dict(Gs=b.Gs, Kd=b.Kd, Gr=b.Gr, chunk=u["chunk"], executor=ex.executor)
        for s in sets:
            r = evaluate(
                s.values, Kv, Kp, progress=lambda k, n, b0=done[0]: progress(k, n, b0), **kw
            )
            done[0] += s.n
            marg = map_margins(
                s.values, Kv, Kp, Kd=b.Kd, Gr=b.Gr, chunk=u["chunk"], executor=ex.executor
            )
            rows.append(summary_row(s, r, margins=marg))
            results.append((s, r))
        if u["worst_case"]:
            say("worst-case overshoot search over the box (corners + compass search)")

            def ov(values):
                rr = evaluate(values, Kv, Kp, **kw)
                return np.where(rr.stable & rr.velocity_stable, rr.overshoot, np.nan)

            wc = worst_case(box, ov, maximize=True)
            say(
                f"worst overshoot {100 * wc.value:.4g} % at "
                + ", ".join(f"{k} = {v:.6g}" for k, v in wc.point.items())
                if not wc.unstable
                else "an unstable point exists in the box: " + str(wc.point)
            )
    ran = ex.description
    req = cfg.position.requirements
    checks = [_requirements(req, r) for _, r in results]

    def zpk_rec(K: Any) -> dict[str, Any]:
        Kz = to_zpk(K.to_tf() if isinstance(K, Zpk) else K)
        return {"gain": Kz.gain, "zeros": Kz.zeros, "poles": Kz.poles}

    table = format_table(rows)
    summary = {
        "config": str(args.config),
        "box": box.to_dict(),
        "method": u["method"],
        "controllers": {"origin": origin, "velocity": zpk_rec(Kv), "position": zpk_rec(Kp)},
        "blocks": {"Kt": b.Kt, "Kt_note": b.Kt_note, "Gs": b.Gs, "Kd": b.Kd},
        "rows": rows,
        "requirements": {"position": req.describe(), "checks": checks},
        "worst_case_overshoot": wc.to_dict() if wc is not None else None,
        "definitions": DEFINITIONS,
    }
    if not args.no_figures:
        say("figures (Nichols chart, histograms, scatter) and report.html")
    write_analysis(
        args.out, results, summary, table, figures=not args.no_figures, Gc_v=Kv, Gc_p=Kp, blocks=b
    )
    print(table)
    n_ok = sum(c["all_passed"] for c in checks)
    n_st = sum(c["stable"] for c in checks)
    print(
        f"{n_st}/{total} samples stable, {n_ok}/{total} meet the position requirements "
        f"({req.describe()}); evaluated {ran}; wrote {args.out}/"
    )
    return 0 if n_ok == total else 1
