"""Wall time of ``uavbif validate`` on a parameter set, broken down by stage.

Run: ``.venv/bin/python benchmarks/bench_validate.py [--params FILE] [--workers N]``

Prints the stages (continuation = steering branch and cycles; reduced runs = the point
chooser's check runs, which are reused as the reduced witnesses; multibody runs) and, per
point, its region, slowest time constant, the reduced and multibody run lengths and wall
times, then the total against the issue's budget of 180 s on the 2-core machine. The load
average is printed too: the machine is shared, and wall times scale with it. As a same-run
baseline, the wall time of the multibody runs is compared with the simulated time they
covered (seconds of wall per 100 s of simulated time), so results can be compared across
machines.
"""

from __future__ import annotations

import argparse
import os
import sys
import time

from reduced_model import default_parameters, load_parameters
from validation.harness import slowest_rate, validate

BUDGET = 180.0


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--params", default=None)
    ap.add_argument("--workers", type=int, default=2)
    args = ap.parse_args(argv)
    params = load_parameters(args.params) if args.params else default_parameters()
    load0 = os.getloadavg()[0]
    t0 = time.perf_counter()
    result = validate(params, workers=args.workers)
    wall = time.perf_counter() - t0
    print(f"{'stage':<22}{'wall [s]':>10}")
    for k in ("continuation", "reduced_runs", "multibody_runs", "mode_checks", "total"):
        print(f"{k:<22}{result.timings.get(k, float('nan')):>10.1f}")
    print()
    print(
        f"{'point':<6}{'region':>8}{'theta':>9}{'V_init':>8}{'tau':>7}{'red t_end':>10}"
        f"{'mb t_end':>10}{'mb wall':>9}{'wall/100s':>10}  verdict"
    )
    sim, mbw = 0.0, 0.0
    for r in result.results:
        te_r = r.reduced_run.t[-1] if r.reduced_run is not None and len(r.reduced_run) else 0.0
        te_m = (
            r.multibody_run.t[-1] if r.multibody_run is not None and len(r.multibody_run) else 0.0
        )
        w = r.wall_time.get("multibody", float("nan"))
        sim += te_m
        mbw += w
        per = 100.0 * w / te_m if te_m > 0 else float("nan")
        pred = r.point.prediction
        region = pred.region if pred is not None else "-"
        rate = slowest_rate(pred)
        tau = 1.0 / rate if rate == rate else float("nan")  # slowest time constant [s]
        print(
            f"{r.point.name:<6}{region:>8}{r.point.steer_angle:>9.4g}{r.point.V_init:>8.4g}"
            f"{tau:>7.0f}{te_r:>10.0f}{te_m:>10.0f}{w:>9.1f}{per:>10.2f}  "
            f"{'pass' if r.passed else 'FAIL'}"
        )
    if sim > 0:
        print(
            f"\nmultibody: {mbw:.1f} s of wall for {sim:.0f} s simulated "
            f"({100 * mbw / sim:.2f} s per 100 s)"
        )
    print(f"load average (1 min) {load0:.1f} at the start, {os.getloadavg()[0]:.1f} at the end")
    print(
        f"total {wall:.1f} s against the budget of {BUDGET:.0f} s "
        f"({'within' if wall <= BUDGET else 'OVER'}); all checks "
        f"{'pass' if result.passed else 'do not pass'}"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
