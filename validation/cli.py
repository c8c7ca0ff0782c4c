"""The ``uavbif`` command line: parsing, dispatch, and turning bad input into exit code 2.

Commands (each takes ``--params FILE``, default the shipped set, and ``--out DIR``)::

    uavbif simulate [--v0 V] [--v-init V] [--steer RAD] [--t-step S] [--t-end S]
                    [--model reduced|multibody|both] [--stop-when-settled] ...
    uavbif params show  [FILE]
    uavbif params check [FILE]
    uavbif params trim  [FILE] [--speeds 0,45,77,110,125]

Bad input (an invalid parameter file, a bad number, a steering angle outside [-π/2, π/2], a
non-positive speed, a ``simulate`` speed without a straight-run trim, an unwritable output
directory) is reported as ONE line on stderr with exit status 2, before any long computation
starts. A run that fails numerically (a wheel lifts, the aircraft rolls over or stops, the
integrator fails) is not bad input: it is written out with its status and message and the
command exits 0, so ``make report`` keeps its files; the status is in ``summary.json``
(``status``) and on stdout. In ``params trim`` a speed without a trim is a row marked
``failed`` with the reason.
"""

from __future__ import annotations

import argparse
import importlib
import math
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any, NoReturn

import numpy as np

from reduced_model import (
    AircraftParameters,
    ParameterError,
    default_parameter_path,
    load_parameters,
)
from reduced_model.timeseries import TestPoint, TimeSeries, classify

DEFAULT_STEER = 0.005
"""Default steering step of ``simulate`` [rad]. With the shipped parameter set the fast steady
turns (L1) end near 0.0094 rad at V0 = 77 m/s, and a 0.1 rad step lifts the inner main wheel
about 1.4 s after the step; 0.005 rad gives the paper's Fig. 5a kind of run (a fast,
large-radius steady circle)."""


class UsageError(Exception):
    """Bad input from the user: reported as one line, exit status 2."""


class _Parser(argparse.ArgumentParser):
    """An argparse parser whose errors are one line (no usage dump) and exit status 2."""

    def error(self, message: str) -> NoReturn:
        raise UsageError(message)


# ---- argument types --------------------------------------------------------------------------
def _finite_float(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"must be finite, got {text!r}")
    return value


def _positive_float(text: str) -> float:
    value = _finite_float(text)
    if value <= 0.0:
        raise argparse.ArgumentTypeError(f"must be > 0, got {text!r}")
    return value


def _speed_list(text: str) -> list[float]:
    try:
        values = [float(s) for s in text.split(",") if s.strip()]
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"not a comma-separated list of numbers: {text!r}"
        ) from None
    if not values:
        raise argparse.ArgumentTypeError("empty list of speeds")
    for v in values:
        if not (math.isfinite(v) and v >= 0.0):
            raise argparse.ArgumentTypeError(f"speeds must be finite and >= 0, got {v!r}")
    return values


def _add_common(p: argparse.ArgumentParser, out_default: str | None) -> None:
    p.add_argument(
        "--params",
        metavar="FILE",
        default=None,
        help=f"parameter set (TOML); default: the shipped set ({default_parameter_path().name})",
    )
    p.add_argument(
        "--out",
        metavar="DIR",
        default=out_default,
        help="output directory" + (f" (default: {out_default})" if out_default else ""),
    )


_COMMAND_MODULES = ("validation.cmd_continue", "validation.cmd_planes", "validation.cmd_validate")
"""Modules whose ``add_parser(subparsers)`` adds a subcommand (with its ``handler`` default)."""


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``uavbif`` (exposed for documentation and tests)."""
    parser = _Parser(
        prog="uavbif",
        description="Ground directional stability of a high-speed UAV: continuation and "
        "multibody cross-check.",
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)

    sim = sub.add_parser(
        "simulate",
        help="time-domain run (reduced and/or multibody model): straight run, then a steering step",
        description="Straight run at V_init with the constant thrust trimmed at V0, then a "
        "steering step to --steer at --t-step; writes timeseries.csv, summary.json, "
        "track.png (ground track) and history.png (V, beta, r against time).",
    )
    _add_common(sim, "out/simulate")
    sim.add_argument(
        "--v0",
        type=_positive_float,
        default=None,
        metavar="M/S",
        help="speed whose straight-run trim sets the thrust (default: params V0)",
    )
    sim.add_argument(
        "--v-init",
        type=_positive_float,
        default=None,
        metavar="M/S",
        help="initial straight-run speed (default: V0)",
    )
    sim.add_argument(
        "--steer",
        type=_finite_float,
        default=DEFAULT_STEER,
        metavar="RAD",
        help="nose-wheel steering angle after the step, in [-pi/2, pi/2] "
        f"(default: {DEFAULT_STEER:g}, a stable large-radius turn with the shipped set)",
    )
    sim.add_argument(
        "--t-step",
        type=_finite_float,
        default=2.0,
        metavar="S",
        help="time of the steering step (default: 2)",
    )
    sim.add_argument(
        "--t-end", type=_positive_float, default=400.0, metavar="S", help="end time (default: 400)"
    )
    sim.add_argument(
        "--sample",
        type=_positive_float,
        default=0.05,
        metavar="S",
        help="output sample period of the reduced model (default: 0.05)",
    )
    sim.add_argument(
        "--rtol",
        type=_positive_float,
        default=1e-8,
        help="reduced-model integrator relative tolerance (default: 1e-8)",
    )
    sim.add_argument(
        "--window",
        type=_positive_float,
        default=50.0,
        metavar="S",
        help="final window classified as steady/periodic/transient (default: 50)",
    )
    sim.add_argument(
        "--stop-when-settled",
        action="store_true",
        help="end the run early once it has been steady or periodic for --window s",
    )
    sim.add_argument(
        "--model",
        choices=("reduced", "multibody", "both"),
        default="reduced",
        help="which model runs (default: reduced); the multibody (Exudyn) run writes "
        "timeseries_multibody.csv and summary_multibody.json, and 'both' overlays the plots",
    )
    sim.add_argument("--no-plots", action="store_true", help="write the CSV and JSON only")
    sim.add_argument("--quiet", action="store_true", help="no progress on stderr")
    sim.set_defaults(handler=_cmd_simulate)

    par = sub.add_parser("params", help="show, check or trim a parameter set")
    psub = par.add_subparsers(dest="action", metavar="ACTION", required=True)
    for name, handler, text in (
        ("show", _cmd_params_show, "table of name, value, unit (and allowed range)"),
        ("check", _cmd_params_check, "validate a parameter file: OK or the error"),
        ("trim", _cmd_params_trim, "straight-run trim table (model_spec §6)"),
    ):
        p = psub.add_parser(name, help=text, description=text)
        p.add_argument(
            "file",
            nargs="?",
            default=None,
            metavar="FILE",
            help="parameter file (same as --params)",
        )
        _add_common(p, None)
        if name == "trim":
            p.add_argument(
                "--speeds",
                type=_speed_list,
                default=[0.0, 45.0, 77.0, 110.0, 125.0],
                metavar="V,V,...",
                help="trim speeds in m/s (default: 0,45,77,110,125)",
            )
        p.set_defaults(handler=handler)
    # Commands that live in their own modules register themselves through add_parser().
    for module in _COMMAND_MODULES:
        importlib.import_module(module).add_parser(sub)
    return parser


# ---- helpers ---------------------------------------------------------------------------------
def _params_path(args: argparse.Namespace) -> Path:
    file = getattr(args, "file", None)
    if file is not None and args.params is not None and Path(file) != Path(args.params):
        raise UsageError(f"two parameter files given ({file!r} and --params {args.params!r})")
    chosen = file if file is not None else args.params
    return Path(chosen) if chosen is not None else default_parameter_path()


def _load(args: argparse.Namespace) -> tuple[AircraftParameters, Path]:
    path = _params_path(args)
    return load_parameters(path), path


def _out_dir(args: argparse.Namespace) -> Path | None:
    if args.out is None:
        return None
    from validation._io import prepare_out_dir

    return prepare_out_dir(args.out)


class _Progress:
    """Progress lines on stderr, at most one per ``every`` seconds of wall time."""

    def __init__(self, command: str, every: float = 2.0) -> None:
        self.command = command
        self.every = every
        self.start = time.perf_counter()
        self.last = -math.inf

    def __call__(self, t: float, t_end: float) -> None:
        now = time.perf_counter()
        if now - self.last < self.every and t < t_end:
            return
        self.last = now
        print(
            f"uavbif {self.command}: t = {t:7.1f} / {t_end:g} s "
            f"({100.0 * t / t_end:5.1f} %, {now - self.start:6.1f} s wall)",
            file=sys.stderr,
            flush=True,
        )


# ---- commands --------------------------------------------------------------------------------
def _cmd_simulate(args: argparse.Namespace) -> int:
    # Everything that can be bad input is checked here, before the run starts.
    params, path = _load(args)
    V0 = params.V0 if args.v0 is None else args.v0
    tp = TestPoint(
        V0=V0,
        V_init=V0 if args.v_init is None else args.v_init,
        steer_angle=args.steer,
        t_step=args.t_step,
    )
    if tp.V0 != params.V0:
        params = params.replace(V0=tp.V0)
    if not args.t_end > tp.t_step:
        raise UsageError(f"--t-end {args.t_end:g} must be later than --t-step {tp.t_step:g}")
    if args.sample >= args.t_end:
        raise UsageError(f"--sample {args.sample:g} must be shorter than --t-end {args.t_end:g}")
    # Both trims (the thrust at V0, the initial state at V_init) must exist: checked here so a
    # speed without a straight-run equilibrium is bad input, reported before the run.
    from reduced_model import GroundModel, TrimError
    from reduced_model.simulate import simulate_test_point

    model = GroundModel(params)
    for flag, speed in (("--v0", tp.V0), ("--v-init", tp.V_init)):
        try:
            # A Newton path through a non-physical region may overflow before TrimError says
            # so; the error line is the message, not numpy's warning.
            with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
                model.trim_straight(speed)
        except TrimError as exc:
            raise UsageError(f"{flag} {speed:g}: {exc}") from None
    out = _out_dir(args)
    assert out is not None  # simulate always has a default --out

    runs = []
    if args.model in ("reduced", "both"):
        t0 = time.perf_counter()
        ts = simulate_test_point(
            model,
            tp,
            t_end=args.t_end,
            rtol=args.rtol,
            sample_period=args.sample,
            stop_when_settled=args.stop_when_settled,
            settle_window=args.window,
            progress=None if args.quiet else _Progress("simulate"),
        )
        runs.append((ts, time.perf_counter() - t0))
    if args.model in ("multibody", "both"):
        from multibody import simulate as simulate_multibody

        def say(text: str) -> None:
            print(f"uavbif simulate: multibody: {text}", file=sys.stderr, flush=True)

        t0 = time.perf_counter()
        ts = simulate_multibody(
            params,
            tp,
            args.t_end,
            early_stop=args.stop_when_settled,
            settle_window=args.window,
            progress=None if args.quiet else say,
        )
        runs.append((ts, time.perf_counter() - t0))

    files = []
    for ts, wall in runs:
        files += _write_run(ts, wall, out, path, tp, args)
    if not args.no_plots:
        from validation.plots import plot_history, plot_track

        series = [ts for ts, _ in runs]
        files.append(plot_track(series, out / "track.png"))
        files.append(plot_history(series, out / "history.png"))
    for f in files:
        print(f"wrote {f}")
    return 0


def _write_run(
    ts: TimeSeries, wall: float, out: Path, path: Path, tp: TestPoint, args: argparse.Namespace
) -> list[Path]:
    """CSV and JSON summary of one run (suffix ``_multibody`` for the multibody model)."""
    from validation._io import write_json, write_timeseries_csv

    suffix = "" if ts.source == "reduced" else f"_{ts.source}"
    outcome = classify(ts, window=min(args.window, max(ts.duration, 1e-9)))
    files = [write_timeseries_csv(ts, out / f"timeseries{suffix}.csv")]
    summary: dict[str, Any] = {
        "model": ts.source,
        "parameters_file": str(path),
        "test_point": tp.to_dict(),
        "t_end": args.t_end,
        "status": ts.status.label,
        "message": ts.message,
        "t_last": float(ts.t[-1]) if len(ts) else None,
        "classification": outcome.to_dict(),
        "work": dict(ts.work),
        "wall_time_s": wall,
        "final": {n: ts.final(n) for n in ("V", "beta", "r", "X", "Y", "psi")} if len(ts) else {},
    }
    files.append(write_json(summary, out / f"summary{suffix}.json"))
    t_last = f"{ts.t[-1]:.6g}" if len(ts) else "-"
    print(f"{ts.source} run: {ts.status.label} at t = {t_last} s ({wall:.1f} s wall): {ts.message}")
    print(f"{ts.source} classification: {outcome.kind}: {outcome.message}")
    if math.isfinite(outcome.turn_radius):
        print(f"{ts.source} turn radius: {outcome.turn_radius:.6g} m")
    return files


def _cmd_params_show(args: argparse.Namespace) -> int:
    params, path = _load(args)
    out = _out_dir(args)
    rows = [
        (name, getattr(params, name), params.unit(name), params.allowed_range(name))
        for name in params.names()
    ]
    # Columns are separated by at least two spaces (units such as "kg m^2" contain one).
    w = max(len(r[0]) for r in rows)
    wu = max(len(r[2]) for r in rows)
    print(f"# {path}")
    print(f"{'name':<{w}}  {'value':>14}  {'unit':<{wu}}  allowed range")
    for name, value, unit, allowed in rows:
        rng = allowed[: -len(unit)].rstrip() if allowed.endswith(unit) else allowed
        print(f"{name:<{w}}  {value:>14.6g}  {unit:<{wu}}  {rng}")
    if out is not None:
        from validation._io import write_json

        f = write_json(
            {
                "file": str(path),
                "parameters": params.to_dict(),
                "units": {n: params.unit(n) for n in params.names()},
            },
            out / "parameters.json",
        )
        print(f"wrote {f}")
    return 0


def _cmd_params_check(args: argparse.Namespace) -> int:
    params, path = _load(args)
    out = _out_dir(args)
    print(f"OK: {path} ({len(params.names())} parameters valid)")
    if out is not None:
        from validation._io import write_json

        print(f"wrote {write_json({'file': str(path), 'ok': True}, out / 'check.json')}")
    return 0


def _cmd_params_trim(args: argparse.Namespace) -> int:
    params, path = _load(args)
    for v in args.speeds:
        if v > 200.0:
            raise UsageError(f"--speeds: {v:g} m/s is outside the allowed range [0, 200] m/s")
    out = _out_dir(args)
    from validation._trim import trim_table

    rows = trim_table(params, args.speeds)
    cols = (
        ("V0", "V0 [m/s]", 1.0, "{:.1f}"),
        ("P_n", "P_n [kN]", 1e-3, "{:.3f}"),
        ("P_m", "P_m each [kN]", 1e-3, "{:.3f}"),
        ("nose_share", "nose share [%]", 1.0, "{:.2f}"),
        ("s_n", "s_n [m]", 1.0, "{:.4f}"),
        ("s_m", "s_m [m]", 1.0, "{:.4f}"),
        ("theta0_deg", "theta0 [deg]", 1.0, "{:.4f}"),
        ("thrust", "F_t [kN]", 1e-3, "{:.4f}"),
    )
    print(f"# straight-run trim (theta_l = 0), {path}")
    print("  ".join(f"{head:>14}" for _, head, _, _ in cols) + "  status")
    for row in rows:
        cells = [f"{fmt.format(row[key] * scale):>14}" for key, _, scale, fmt in cols]
        note = row["status"] + (f": {row['message']}" if row["message"] else "")
        print("  ".join(cells) + "  " + note)
    if out is not None:
        from validation._io import write_json

        print(f"wrote {write_json({'file': str(path), 'rows': rows}, out / 'trim.json')}")
    return 0


# ---- entry point -----------------------------------------------------------------------------
def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``uavbif`` console script; returns the exit status."""
    parser = build_parser()
    command = "uavbif"
    try:
        args = parser.parse_args(argv)
        command = " ".join(x for x in ("uavbif", args.command, getattr(args, "action", None)) if x)
        return int(args.handler(args))
    except (UsageError, ParameterError, OSError) as exc:
        print(f"{command}: error: {_one_line(exc)}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"{command}: interrupted", file=sys.stderr)
        return 130


def _one_line(exc: BaseException) -> str:
    return " ".join(str(exc).split())


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
