"""``uavbif continue``: the one-parameter steering study, its files and figures.

Registered by :mod:`validation.cli` through :func:`add_parser`; runnable on its own as
``python -m validation.cmd_continue [options]`` (same options, same exit codes).

Writes into ``--out DIR``:

* ``branch.csv``: one row per branch point: ``steer_angle`` [rad], ``V`` [m/s], ``beta_deg``,
  the 12 reduced states (``theta`` there is the pitch angle), ``stable``, ``n_unstable``;
* ``special_points.json``: one object per special point (kind, label, parameter values by
  name, V, l1/omega/criticality/mode for Hopf points, converged), the segments L1.., the cycle
  families and the status of every stage;
* ``cycles.csv`` (when cycles were computed): one row per orbit (θ, period, ``stability`` as
  a word ``stable``/``unstable``/``unknown`` as in the JSON, ``n_unstable``, V/β/r min, max,
  mean);
* ``fig4.png/.svg`` (linear θ axis), ``fig4_log.png/.svg`` (logarithmic θ axis), with the
  final motion of ``--attractor-runs`` manoeuvres from a straight run at V0 (also listed in
  ``special_points.json`` under ``attractor_runs``: each run lasts until it has settled, at
  most ``--attractor-t-end`` s, in 2 worker processes; a run still moving then is
  ``"not settled"`` with ``settled: false``, never a segment; their wall time is
  ``attractor_wall_time_s``), and ``fig5.png/.svg`` (ground tracks of the final motions:
  turn-ins from straight runs, from reduced-model time runs).

Exit status: 0 when every stage finished normally, 1 when a stage stopped part-way or failed
(the files are still written, with the status and message), 2 on bad input (one line on stderr).
"""

from __future__ import annotations

import argparse
import csv
import math
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from reduced_model import REDUCED_STATES, default_parameter_path, load_parameters

__all__ = ["add_parser", "run_continue", "write_branch_csv", "write_cycles_csv"]

_UNITS = {
    "u": "m/s", "v": "m/s", "w": "m/s", "p": "rad/s", "q": "rad/s", "r": "rad/s",
    "phi": "rad", "theta": "rad", "Z_g": "m", "s_n": "m", "s_ml": "m", "s_mr": "m",
}  # fmt: skip


def _usage_error(message: str) -> Exception:
    # validation.cli owns the usage-error type (exit status 2); imported late because cli
    # imports this module to register the command.
    from validation.cli import UsageError

    return UsageError(message)


def _float(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"must be finite, got {text!r}")
    return value


def _positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not an integer: {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be >= 1, got {text!r}")
    return value


def add_parser(subparsers: Any) -> argparse.ArgumentParser:
    """Add the ``continue`` subcommand to an argparse ``subparsers`` object; returns it."""
    p = subparsers.add_parser(
        "continue",
        help="one-parameter branch of steady turns in the steering angle, with cycles",
        description="Continue the steady turns in the nose-wheel steering angle from the "
        "straight-run trim at V0 to the end of the branch; locate folds and Hopf points, "
        "classify them, continue the limit cycles; write branch.csv, special_points.json, "
        "cycles.csv and Figs. 4 and 5.",
    )
    p.add_argument(
        "--params",
        metavar="FILE",
        default=None,
        help=f"parameter set (TOML); default: the shipped set ({default_parameter_path().name})",
    )
    p.add_argument("--out", metavar="DIR", default="out/continue", help="output directory")
    p.add_argument(
        "--v0",
        type=_float,
        default=None,
        metavar="M/S",
        help="straight-run speed whose trim sets the thrust (default: params V0)",
    )
    p.add_argument(
        "--theta-max",
        type=_float,
        default=math.pi / 2,
        metavar="RAD",
        help="upper bound of the steering angle (default: pi/2)",
    )
    p.add_argument(
        "--v-floor",
        type=_float,
        default=0.5,
        metavar="M/S",
        help="cut the branch where V drops below this speed (default: 0.5)",
    )
    p.add_argument("--no-cycles", action="store_true", help="skip the limit cycles")
    p.add_argument(
        "--max-orbits",
        type=_positive_int,
        default=None,
        metavar="N",
        help="orbits per cycle family (default: the library's setting, 110)",
    )
    p.add_argument("--no-plots", action="store_true", help="write the CSV and JSON only")
    p.add_argument(
        "--no-runs",
        action="store_true",
        help="skip the time runs of Fig. 5 (Fig. 4 is still drawn)",
    )
    p.add_argument(
        "--attractor-runs",
        type=int,
        default=8,
        metavar="N",
        help="time runs from a straight run at V0 to N steering angles, drawn on "
        "Fig. 4 (default 8; 0: none)",
    )
    p.add_argument(
        "--attractor-t-end",
        type=_float,
        default=3000.0,
        metavar="S",
        help="longest time of each of those runs; a run stops earlier once settled, and one "
        "still moving at this time is drawn as 'not settled' (default 3000)",
    )
    p.add_argument("--quiet", action="store_true", help="no progress on stderr")
    p.set_defaults(handler=run_continue)  # fmt: skip
    return p


class _Progress:
    """Progress lines on stderr, at most one per ``every`` seconds per stage."""

    def __init__(self, every: float = 2.0) -> None:
        self.every = every
        self.start = time.perf_counter()
        self.last: dict[str, float] = {}

    def __call__(self, stage: str, points: int, theta: float, V: float) -> None:
        now = time.perf_counter()
        if now - self.last.get(stage, -math.inf) < self.every:
            return
        self.last[stage] = now
        speed = f", V = {V:.4g} m/s" if math.isfinite(V) else ""
        print(
            f"uavbif continue: {stage}: {points} points, theta = {theta:.6g} rad{speed} "
            f"({now - self.start:.1f} s)",
            file=sys.stderr,
            flush=True,
        )


def write_branch_csv(rows: Sequence[dict[str, Any]], path: Path) -> Path:
    """``branch.csv`` from :meth:`SteeringStudy.to_rows` (header ``name [unit]``)."""
    names = ["steer_angle", "V", "beta_deg", *REDUCED_STATES, "stable", "n_unstable"]
    units = {"steer_angle": "rad", "V": "m/s", "beta_deg": "deg", **_UNITS}
    header = [f"{n} [{units[n]}]" if n in units else n for n in names]
    with path.open("w", newline="", encoding="utf-8") as fh:
        w = csv.writer(fh)
        w.writerow(header)
        for row in rows:
            w.writerow(
                [f"{row[n]:.12g}" if isinstance(row[n], float) else int(row[n]) for n in names]
            )
    return path


def write_cycles_csv(rows: Sequence[dict[str, Any]], path: Path) -> Path:
    """``cycles.csv`` from :meth:`CycleFamily.to_rows` of every family.

    The ``stability`` column is a word, as in ``special_points.json``: ``stable``,
    ``unstable`` or ``unknown`` (the Floquet multipliers were not trusted, ``n_unstable`` -1):
    an untrusted orbit must not read as unstable.
    """
    names = ["hopf", "theta", "period", "stability", "n_unstable", "V_min", "V_max", "V_mean",
             "beta_min", "beta_max", "beta_mean", "r_min", "r_max", "r_mean"]  # fmt: skip
    units = {"theta": "rad", "period": "s", "V_min": "m/s", "V_max": "m/s", "V_mean": "m/s",
             "beta_min": "deg", "beta_max": "deg", "beta_mean": "deg", "r_min": "rad/s",
             "r_max": "rad/s", "r_mean": "rad/s"}  # fmt: skip
    header = [f"{n} [{units[n]}]" if n in units else n for n in names]
    with path.open("w", newline="", encoding="utf-8") as fh:
        w = csv.writer(fh)
        w.writerow(header)
        for row in rows:
            out = []
            for n in names:
                v = row[n]
                out.append(f"{v:.10g}" if isinstance(v, float) else v)
            w.writerow(out)
    return path


def _attractor_thetas(study: Any, n: int) -> list[float]:
    """``n`` steering angles for the Fig. 4 runs: geometric from 1e-3 rad to the branch end
    (the folds of the spec's defaults sit below 0.01 rad), plus the middle of every stable
    segment's θ range."""
    import numpy as np

    top = float(study.theta.max())
    grid = set(np.geomspace(min(1e-3, top / 2), top * 0.98, n).round(6).tolist())
    for seg in study.segments:
        if seg.stable and seg.theta_range[1] > 0:
            grid.add(round(0.5 * (seg.theta_range[0] + seg.theta_range[1]), 6))
    return sorted(grid)


def run_continue(args: argparse.Namespace) -> int:
    """Handler of ``uavbif continue`` (returns the exit status; see the module docstring)."""
    from validation._io import prepare_out_dir, write_json
    from validation.study import steering_study

    path = Path(args.params) if args.params is not None else default_parameter_path()
    params = load_parameters(path)
    V0 = params.V0 if args.v0 is None else args.v0
    if not 0.0 < V0 <= 200.0:
        raise _usage_error(f"--v0 {V0:g} m/s is outside the allowed range (0, 200] m/s")
    if not 0.0 < args.theta_max <= math.pi / 2:
        raise _usage_error(f"--theta-max {args.theta_max:g} rad is outside (0, pi/2]")
    if not 0.0 <= args.v_floor < V0:
        raise _usage_error(f"--v-floor {args.v_floor:g} m/s must be in [0, V0 = {V0:g})")
    if not 10.0 <= args.attractor_t_end <= 20000.0:
        raise _usage_error(
            f"--attractor-t-end {args.attractor_t_end:g} s is outside the allowed range "
            "[10, 20000] s"
        )
    if args.attractor_runs < 0:
        raise _usage_error(f"--attractor-runs must be >= 0, got {args.attractor_runs}")
    out = prepare_out_dir(args.out)

    from validation.study import DEFAULT_CYCLE_SETTINGS

    cyc_settings = (
        DEFAULT_CYCLE_SETTINGS
        if args.max_orbits is None
        else DEFAULT_CYCLE_SETTINGS.replace(max_steps=args.max_orbits)
    )
    t0 = time.perf_counter()
    study = steering_study(
        params,
        V0=V0,
        theta_bounds=(0.0, args.theta_max),
        V_floor=args.v_floor,
        cycles=not args.no_cycles,
        progress=None if args.quiet else _Progress(),
        cycle_settings=cyc_settings,
    )
    wall = time.perf_counter() - t0
    files = [write_branch_csv(study.to_rows(), out / "branch.csv")]
    doc = study.special_points_json()
    doc["parameters_file"] = str(path)
    doc["wall_time_s"] = wall
    files.append(write_json(doc, out / "special_points.json"))
    cyc_rows = [row for fam in study.cycles for row in fam.to_rows()]
    if cyc_rows:
        files.append(write_cycles_csv(cyc_rows, out / "cycles.csv"))
    if not args.no_plots:
        from validation.figures import final_motion_runs, plot_fig4, plot_fig5

        runs = ()
        if args.attractor_runs > 0 and len(study) and not args.no_runs:
            from validation.study import attractor_map

            if not args.quiet:
                print("uavbif continue: time runs for the Fig. 4 regions", file=sys.stderr,
                      flush=True)  # fmt: skip
            t_att = time.perf_counter()
            runs = attractor_map(study, _attractor_thetas(study, args.attractor_runs),
                                 t_end=args.attractor_t_end, workers=2,
                                 progress=None if args.quiet else _Progress())  # fmt: skip
            doc["attractor_wall_time_s"] = time.perf_counter() - t_att
            doc["attractor_runs"] = [r.to_dict() for r in runs]
            write_json(doc, out / "special_points.json")  # rewritten with the runs
        files += plot_fig4(study, out / "fig4.png", attractors=runs)
        files += plot_fig4(study, out / "fig4_log.png", log_theta=True, attractors=runs)
        if not args.no_runs and len(study):
            if not args.quiet:
                print("uavbif continue: time runs for Fig. 5", file=sys.stderr, flush=True)
            files += plot_fig5(final_motion_runs(study), out / "fig5.png")
    for st in study.stages:
        print(f"{st.name}: {st.status} ({st.wall_time:.1f} s): {st.message}")
    for sp in study.special_points:
        extra = ""
        if sp.kind == "HB":
            extra = (f", omega {sp.omega:.4g} rad/s, l1 {sp.l1:.3g} ({sp.criticality}), "
                     f"{sp.mode} mode (share {sp.steering_share:.2f})")  # fmt: skip
        flag = "" if sp.converged else " [not converged]"
        print(f"{sp.label}: theta = {sp.theta:.6g} rad, V = {sp.V:.5g} m/s{extra}{flag}")
    for seg in study.segments:
        state = "stable" if seg.stable else f"unstable ({seg.n_unstable})"
        print(
            f"{seg.label}: {state}, theta {seg.theta_range[0]:.5g}..{seg.theta_range[1]:.5g} rad,"
            f" V {seg.V_range[0]:.4g}..{seg.V_range[1]:.4g} m/s ({seg.left} -> {seg.right})"
        )
    for f in files:
        print(f"wrote {f}")
    return 0 if study.success else 1


def main(argv: Sequence[str] | None = None) -> int:
    """Stand-alone entry point (``python -m validation.cmd_continue``):
    the same command through the one CLI (same messages and exit codes)."""
    from validation.cli import main as cli_main

    return cli_main(["continue", *(sys.argv[1:] if argv is None else argv)])


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
