"""``uavbif planes`` and ``uavbif paper``: the two-parameter study and the reproduction table.

Registered by :mod:`validation.cli` through :func:`add_parser` (adds both subcommands); runnable
on its own as ``python -m validation.cmd_planes planes|paper [options]``.

``uavbif planes --out DIR`` writes

* ``planes.json``: per plane the curves (points, starting labels, status, message), the
  codimension-2 points (kind, θ_l, value, V, curves, converged), the atlas rows (special points
  and θ_l intervals with their region kind) and the atlas-vs-curves check;
* ``curves_<plane>.csv``: one row per curve point (curve, kind, θ_l, value, V, hopf, l1);
* ``atlas_<plane>.csv``: one row per atlas interval (value, θ_lo, θ_hi, n_stable, kind);
* Figs. 7–11 (``fig7_theta_V0``, ``fig8_sections_V0``, ``fig9_theta_Sr``, ``fig9_sections_Sr``,
  ``fig10_theta_mu``, ``fig11_sections_mu``; PNG and SVG).

``uavbif paper --out DIR`` runs the same study (plus the one-parameter branch at 77 m/s with
its limit cycles) and writes ``reproduction.md``, ``reproduction.csv`` and
``reproduction.json`` (one row per claim of model_spec §7.1, §7.3–7.5 and the cycle amplitude of
§7.2; the Fig. 5c claim with one reduced-model turn-in run into the cycle region), and
``planes.json``.

Exit status: 0 when every curve and atlas row ended normally, 1 when some stopped part-way
(the files are still written with the status and message), 2 on bad input.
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

from reduced_model import default_parameter_path, load_parameters

__all__ = ["add_parser", "run_paper", "run_planes"]

_PLANES = ("V0", "rudder_area", "mu")


def _usage_error(message: str) -> Exception:
    # validation.cli owns the usage-error type (exit status 2); imported late because cli
    # imports this module to register the commands.
    from validation.cli import UsageError

    return UsageError(message)


def _plane_list(text: str) -> list[str]:
    names = [s.strip() for s in text.split(",") if s.strip()]
    for n in names:
        if n not in _PLANES:
            raise argparse.ArgumentTypeError(f"unknown plane {n!r}; choose from {_PLANES}")
    if not names:
        raise argparse.ArgumentTypeError("empty list of planes")
    return names


def _int_at_least_2(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not an integer: {text!r}") from None
    if value < 2:
        raise argparse.ArgumentTypeError(f"must be >= 2, got {text!r}")
    return value


def _common(p: argparse.ArgumentParser, out: str) -> None:
    p.add_argument(
        "--params",
        metavar="FILE",
        default=None,
        help=f"parameter set (TOML); default: the shipped set ({default_parameter_path().name})",
    )
    p.add_argument("--out", metavar="DIR", default=out, help=f"output directory (default {out})")
    p.add_argument(
        "--v0",
        type=float,
        default=77.0,
        metavar="M/S",
        help="speed of the base branch the curves start from (default 77)",
    )
    p.add_argument(
        "--planes",
        type=_plane_list,
        default=list(_PLANES),
        metavar="P,P",
        help="second parameters, from V0,rudder_area,mu (default: all three)",
    )
    p.add_argument(
        "--atlas-points",
        type=_int_at_least_2,
        default=40,
        metavar="N",
        help="second-parameter values of the stability atlas per plane (default 40)",
    )
    p.add_argument(
        "--no-sections", action="store_true", help="skip the one-parameter sections (Figs. 8, 11)"
    )
    p.add_argument("--no-plots", action="store_true", help="write the data files only")
    p.add_argument("--quiet", action="store_true", help="no progress on stderr")


def add_parser(subparsers: Any) -> tuple[argparse.ArgumentParser, argparse.ArgumentParser]:
    """Add the ``planes`` and ``paper`` subcommands to an argparse ``subparsers`` object."""
    pl = subparsers.add_parser(
        "planes",
        help="two-parameter fold/Hopf curves in (theta, V0/S_r/mu), atlas, Figs. 7-11",
        description="Continue the fold and Hopf curves from every LP and steering HB of the "
        "branch at V0 in the planes (theta_l, V0), (theta_l, S_r), (theta_l, mu); locate CP, "
        "BT, GH; compute the stability atlas; write planes.json, CSV files and Figs. 7-11.",
    )
    _common(pl, "out/planes")
    pl.set_defaults(handler=run_planes)
    pa = subparsers.add_parser(
        "paper",
        help="reproduction table of the paper's claims (model_spec section 7)",
        description="Run the one-parameter study at V0 (with limit cycles) and the "
        "two-parameter study, and write reproduction.md/.csv/.json: one row per claim of "
        "model_spec section 7 with the paper's value, ours and the verdict.",
    )
    _common(pa, "out/paper")
    pa.add_argument("--no-cycles", action="store_true", help="skip the limit cycles at V0")
    pa.set_defaults(handler=run_paper)
    return pl, pa


class _Progress:
    """Progress lines on stderr, at most one per ``every`` seconds."""

    def __init__(self, command: str, every: float = 2.0) -> None:
        self.command = command
        self.every = every
        self.start = time.perf_counter()
        self.last = -math.inf

    def __call__(self, stage: str, done: int, total: int) -> None:
        now = time.perf_counter()
        if now - self.last < self.every and done < total:
            return
        self.last = now
        print(f"uavbif {self.command}: {stage} {done}/{total} ({now - self.start:6.1f} s wall)",
              file=sys.stderr, flush=True)  # fmt: skip


def _check(args: argparse.Namespace):
    path = Path(args.params) if args.params is not None else default_parameter_path()
    params = load_parameters(path)
    if not (math.isfinite(args.v0) and 20.0 <= args.v0 <= 125.0):
        raise _usage_error(f"--v0 {args.v0:g} m/s is outside the plane range [20, 125] m/s")
    from validation._io import prepare_out_dir

    return params, path, prepare_out_dir(args.out)


def _write_csv(rows: Sequence[dict[str, Any]], path: Path) -> Path:
    with path.open("w", newline="", encoding="utf-8") as fh:
        if rows:
            w = csv.DictWriter(fh, fieldnames=list(rows[0]))
            w.writeheader()
            w.writerows(rows)
    return path


def _write_study(study, out: Path, path: Path, plots: bool) -> list[Path]:
    from validation._io import write_json

    doc = study.to_dict()
    doc["parameters_file"] = str(path)
    files = [write_json(doc, out / "planes.json")]
    for plane in study.planes:
        rows = [
            {"curve": c.label, "kind": c.kind, "theta": float(c.theta[i]),
             plane.parameter: float(c.value[i]), "V": float(c.V[i]), "hopf": bool(c.hopf[i]),
             "l1": float(c.l1[i])}
            for c in plane.curves for i in range(len(c))
        ]  # fmt: skip
        files.append(_write_csv(rows, out / f"curves_{plane.parameter}.csv"))
        if plane.atlas is not None:
            rows = [
                {plane.parameter: r.value, "status": r.status, "theta_lo": iv.theta_lo,
                 "theta_hi": iv.theta_hi, "n_stable": iv.n_stable, "kind": iv.kind}
                for r in plane.atlas.rows for iv in r.intervals
            ]  # fmt: skip
            files.append(_write_csv(rows, out / f"atlas_{plane.parameter}.csv"))
    if plots:
        from validation.figures_planes import write_plane_figures

        files += write_plane_figures(study, out)
    return files


def _summary(study) -> None:
    for plane in study.planes:
        t = plane.wall_time
        print(f"plane (theta_l, {plane.parameter}): {plane.status}; curves {t['curves']:.1f} s, "
              f"atlas {t['atlas']:.1f} s, sections {t['sections']:.1f} s")  # fmt: skip
        for c in plane.curves:
            print(f"  {c.label} ({c.kind}) from {', '.join(c.starts)}: {len(c)} points, "
                  f"{c.status}: {c.message}")  # fmt: skip
        for p in plane.points:
            where = "" if p.in_range else " [theta_l < 0]"
            flag = "" if p.converged else " [not converged]"
            print(f"  {p.label}: theta_l = {p.theta:.6g} rad, {plane.parameter} = {p.value:.6g},"
                  f" V = {p.V:.4g} m/s on {', '.join(p.curves)}{where}{flag}")  # fmt: skip
        if plane.check is not None:
            ch = plane.check
            print(f"  atlas vs curves: {len(ch.matched)} matched (max dtheta "
                  f"{ch.max_theta_error:.2g} rad), {len(ch.atlas_only)} atlas-only, "
                  f"{len(ch.curve_only)} curve-only")  # fmt: skip


def run_planes(args: argparse.Namespace) -> int:
    """Handler of ``uavbif planes`` (exit status as in the module docstring)."""
    params, path, out = _check(args)
    from validation.planes import two_parameter_study

    t0 = time.perf_counter()
    study = two_parameter_study(
        params, V0=args.v0, planes=args.planes, atlas_points=args.atlas_points,
        sections={} if args.no_sections else None,
        progress=None if args.quiet else _Progress("planes"),
    )  # fmt: skip
    files = _write_study(study, out, path, not args.no_plots)
    _summary(study)
    print(f"total {time.perf_counter() - t0:.1f} s; {study.message or 'all curves ended normally'}")
    for f in files:
        print(f"wrote {f}")
    return 0 if study.status == "ok" else 1


def run_paper(args: argparse.Namespace) -> int:
    """Handler of ``uavbif paper`` (exit status as in the module docstring)."""
    params, path, out = _check(args)
    from validation._io import write_json
    from validation.paper import (
        paper_facts,
        purple_region_run,
        reproduction_table,
        table_markdown,
    )
    from validation.planes import two_parameter_study
    from validation.study import steering_study

    t0 = time.perf_counter()
    if not args.quiet:
        print(f"uavbif paper: one-parameter branch at V0 = {args.v0:g} m/s", file=sys.stderr)
    # The base branch with the study's own (fine) steps, as `uavbif continue`: its Hopf point
    # starts the cycle family, which from the coarse atlas branch's start crawled (F4: 110
    # orbits reached theta 0.535 instead of 0.519; the branch costs ~1 s more).
    base = steering_study(params, V0=args.v0, cycles=not args.no_cycles)
    study = two_parameter_study(
        params, V0=args.v0, planes=args.planes, atlas_points=args.atlas_points, base=base,
        sections={} if args.no_sections else None,
        progress=None if args.quiet else _Progress("paper"),
    )  # fmt: skip
    facts = paper_facts(study)
    if not args.no_cycles:
        if not args.quiet:
            print("uavbif paper: turn-in time run into the cycle region (Fig. 5c)", file=sys.stderr)
        facts["purple_run"] = purple_region_run(base)
    rows = reproduction_table(facts)
    title = f"Reproduction of [Y21] (model_spec §7) with {path.name}, V0 = {args.v0:g} m/s"
    files = _write_study(study, out, path, not args.no_plots)
    md = out / "reproduction.md"
    md.write_text(table_markdown(rows, title), encoding="utf-8")
    files.append(md)
    files.append(_write_csv([r.to_dict() for r in rows], out / "reproduction.csv"))
    files.append(
        write_json(
            {"parameters_file": str(path), "V0": args.v0, "rows": [r.to_dict() for r in rows],
             "facts": facts, "wall_time_s": time.perf_counter() - t0},
            out / "reproduction.json",
        )
    )  # fmt: skip
    for r in rows:
        print(f"{r.id:6s} {r.verdict:15s} {r.claim}: paper {r.paper}; ours {r.ours}")
    print(f"total {time.perf_counter() - t0:.1f} s")
    for f in files:
        print(f"wrote {f}")
    return 0 if study.status == "ok" else 1


def main(argv: Sequence[str] | None = None) -> int:
    """Stand-alone entry point (``python -m validation.cmd_planes planes|paper ...``), through the
    one CLI (same messages and exit codes)."""
    from validation.cli import main as cli_main

    return cli_main(list(sys.argv[1:] if argv is None else argv))


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
