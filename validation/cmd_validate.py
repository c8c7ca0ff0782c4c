"""``uavbif validate``: the A–H cross-validation and its report (the README's main command).

Registered by :mod:`validation.cli` through :func:`add_parser`; runnable on its own as
``python -m validation.cmd_validate [options]`` (same options, same exit codes).

Runs the steering study at V0, chooses the points A–H (or reads ``--points FILE``), runs the
reduced and multibody witnesses of every point (in parallel processes, or on a Dask cluster
with ``--dask``), and writes into ``--out DIR``: ``report.html`` (self-contained), ``report.md``,
``agreement.csv``, ``agreement.json`` and ``figures/``.

Exit status: 0 when every check passes, 1 when a check fails or a point failed (the report is
still written), 2 on bad input (one line on stderr, before any long run).
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from reduced_model import default_parameter_path, load_parameters

__all__ = ["add_parser", "run_validate"]


def _usage_error(message: str) -> Exception:
    from validation.cli import UsageError  # cli imports this module to register the command

    return UsageError(message)


def _positive(text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if not (math.isfinite(v) and v > 0):
        raise argparse.ArgumentTypeError(f"must be finite and > 0, got {text!r}")
    return v


def _workers(text: str) -> int:
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not an integer: {text!r}") from None
    if not 1 <= v <= 64:
        raise argparse.ArgumentTypeError(f"must be in [1, 64], got {text!r}")
    return v


def add_parser(subparsers: Any) -> argparse.ArgumentParser:
    """Add the ``validate`` subcommand to an argparse ``subparsers`` object; returns it."""
    p = subparsers.add_parser(
        "validate",
        help="A-H cross-validation: continuation vs reduced and multibody runs, with report",
        description="Compute the steering diagram at V0, choose the test points A-H (one or "
        "more in every stable region), run the reduced and the multibody model from each, "
        "compare with the predicted attractors and write report.html, report.md, "
        "agreement.csv, agreement.json and figures/.",
    )
    p.add_argument(
        "--params",
        metavar="FILE",
        default=None,
        help=f"parameter set (default: the shipped {default_parameter_path().name})",
    )
    p.add_argument(
        "--out",
        metavar="DIR",
        default="out/validate",
        help="output directory (default: out/validate)",
    )
    p.add_argument(
        "--points",
        metavar="FILE",
        default=None,
        help="own test points instead of A-H: TOML ([[point]] tables) or CSV with "
        "columns name, steer_angle, V_init [, V0, t_step]",
    )
    p.add_argument(
        "--v0",
        type=_positive,
        default=77.0,
        metavar="M/S",
        help="trim speed of the diagram (default: 77)",
    )
    p.add_argument(
        "--t-end",
        type=_positive,
        default=None,
        metavar="S",
        help="longest time run (default: 3000 s; runs stop once settled)",
    )
    p.add_argument(
        "--workers",
        type=_workers,
        default=2,
        help="parallel worker processes (default: 2; 1 = in-process)",
    )
    p.add_argument(
        "--dask",
        metavar="ADDRESS",
        default=None,
        help="run the points on a Dask cluster (scheduler address, or 'local'); "
        "needs the optional extra: pip install 'uavbif[dask]'",
    )
    p.add_argument("--quiet", action="store_true", help="no progress on stderr")
    p.set_defaults(handler=run_validate)
    return p


def run_validate(args: argparse.Namespace) -> int:
    """Handler of ``uavbif validate``: checks every input first, then the long work."""
    from validation._io import prepare_out_dir

    params_path = Path(args.params) if args.params else default_parameter_path()
    params = load_parameters(params_path)  # ParameterError -> exit 2 (cli)
    points = None
    if args.points is not None:
        from validation.harness import PointsFileError, read_points_file

        try:
            points = read_points_file(args.points, V0_default=args.v0)
        except PointsFileError as exc:
            raise _usage_error(str(exc)) from None
    if args.dask is not None:
        try:
            import dask.distributed  # noqa: F401
        except ImportError:
            raise _usage_error(
                "--dask needs the optional extra 'dask': pip install 'uavbif[dask]'"
            ) from None
    out = prepare_out_dir(args.out)  # OSError -> exit 2
    from reduced_model import GroundModel, TrimError

    try:
        GroundModel(params.replace(V0=args.v0)).trim_straight(args.v0)
    except TrimError as exc:
        raise _usage_error(f"--v0 {args.v0:g}: {exc}") from None

    from validation.harness import DEFAULT_T_END, validate
    from validation.report import write_report

    t0 = time.perf_counter()

    def say(msg: str) -> None:
        if not args.quiet:
            print(f"[{time.perf_counter() - t0:6.1f} s] {msg}", file=sys.stderr, flush=True)

    say(f"parameters {params_path}")
    result = validate(
        params,
        points=points,
        V0=args.v0,
        t_end=args.t_end or DEFAULT_T_END,
        workers=args.workers,
        dask_address=args.dask,
        progress=say,
    )
    paths = write_report(result, out)
    n_ok = sum(r.passed for r in result.results)
    print(
        f"{n_ok} of {len(result.results)} points agree; "
        f"{'all checks pass' if result.passed else 'some checks FAIL'}"
    )
    for r in result.results:
        bad = [c.name for c in r.checks if not c.passed]
        state = "ok" if r.passed else (r.reason or "failed: " + ", ".join(bad))
        print(
            f"  {r.point.name}: theta = {r.point.steer_angle:.5g} rad, "
            f"V_init = {r.point.V_init:.4g} m/s: {state}"
        )
    for name in ("report.html", "report.md", "agreement.csv", "agreement.json"):
        print(f"wrote {paths[name]}")
    return 0 if result.passed else 1


def main(argv: Sequence[str] | None = None) -> int:
    """Stand-alone entry point (``python -m validation.cmd_validate``):
    the same command through the one CLI (same messages and exit codes)."""
    from validation.cli import main as cli_main

    return cli_main(["validate", *(sys.argv[1:] if argv is None else argv)])


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
