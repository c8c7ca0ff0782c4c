"""Wall time of the two-parameter study: per plane (curves, atlas, sections) and in total.

Run: ``.venv/bin/python benchmarks/bench_planes.py [--params FILE] [--atlas-points 40]
[--orbits N] [--planes V0,rudder_area,mu]``

Prints, for the shipped default set (default_uav.toml) unless --params: the base branch at
77 m/s with its limit cycles (the one-parameter stage of ``uavbif paper``), then for each plane
the time of its fold/Hopf curves (with the engine's work counters), of its stability atlas (per
row) and of its sections, and the total against the issue's budget: the whole study
(one-parameter branch with cycles + three planes) in <= 5 min on the 2-core machine. The
machine is shared: the load average is printed before and after, and the process CPU time
beside the wall time (wall ≈ CPU on an idle machine; the study runs in one process).
Baseline in the same run: one atlas row with the study's fine branch settings
(``DEFAULT_BRANCH_SETTINGS``, ds_max 0.05) against the atlas's coarse ones (ds_max 0.3), the
ratio that makes a 40-value atlas affordable.
"""

from __future__ import annotations

import argparse
import os
import time

from reduced_model import default_parameters, load_parameters
from validation.planes import ATLAS_BRANCH_SETTINGS, two_parameter_study
from validation.study import (
    DEFAULT_BRANCH_SETTINGS,
    DEFAULT_CYCLE_SETTINGS,
    steering_problem,
    steering_study,
)

BUDGET_S = 300.0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--params", default=None, help="parameter file (default: default_uav.toml)")
    ap.add_argument("--atlas-points", type=int, default=40)
    ap.add_argument("--orbits", type=int, default=DEFAULT_CYCLE_SETTINGS.max_steps)
    ap.add_argument("--planes", default="V0,rudder_area,mu")
    args = ap.parse_args()
    params = default_parameters() if args.params is None else load_parameters(args.params)
    planes = tuple(s for s in args.planes.split(",") if s)

    steering_problem(params, 77.0)  # warm the compiled kernels (JIT load not timed)
    load0 = os.getloadavg()
    print(f"load average before: {load0[0]:.2f} {load0[1]:.2f} {load0[2]:.2f} "
          f"({os.cpu_count()} cores)")  # fmt: skip

    t0 = time.perf_counter()
    c0 = time.process_time()
    # as `uavbif paper`: the study's own branch steps (its Hopf point starts the cycle family)
    base = steering_study(
        params, V0=77.0, cycle_settings=DEFAULT_CYCLE_SETTINGS.replace(max_steps=args.orbits)
    )
    t_base = time.perf_counter() - t0
    c_base = time.process_time() - c0
    print(f"base branch at 77 m/s with cycles: {t_base:7.1f} s wall, {c_base:7.1f} s CPU")
    for st in base.stages:
        print(f"  {st.name:<8} {st.wall_time:7.1f} s  {st.status}: {st.message[:90]}")

    t1 = time.perf_counter()
    c1 = time.process_time()
    study = two_parameter_study(
        params, V0=77.0, planes=planes, atlas_points=args.atlas_points, base=base
    )
    t_planes = time.perf_counter() - t1
    c_planes = time.process_time() - c1
    print(f"\n{'plane':<12} {'curves [s]':>10} {'atlas [s]':>10} {'per row':>8} "
          f"{'sections':>9}  curves (points, Newton its, nfev)")  # fmt: skip
    for pl in study.planes:
        w = pl.wall_time
        n = len(pl.atlas.rows) if pl.atlas is not None else 0
        work = ", ".join(
            f"{c.label} ({len(c)}, {c.curve.counters.get('newton_iterations', 0):.0f}, "
            f"{c.curve.counters.get('nfev', 0):.0f})"
            for c in pl.curves if c.curve is not None
        )  # fmt: skip
        print(f"{pl.parameter:<12} {w['curves']:10.1f} {w['atlas']:10.1f} "
              f"{w['atlas'] / max(n, 1):8.2f} {w['sections']:9.1f}  {work}")  # fmt: skip

    # baseline: one atlas row (V0 = 77 m/s) with the fine and the coarse branch settings
    t2 = time.perf_counter()
    steering_study(params, V0=77.0, cycles=False, settings=DEFAULT_BRANCH_SETTINGS)
    t_fine = time.perf_counter() - t2
    t3 = time.perf_counter()
    steering_study(params, V0=77.0, cycles=False, settings=ATLAS_BRANCH_SETTINGS)
    t_coarse = time.perf_counter() - t3
    print(f"\natlas row: fine settings {t_fine:.2f} s, coarse {t_coarse:.2f} s, "
          f"ratio {t_fine / max(t_coarse, 1e-9):.1f}x")  # fmt: skip

    total = t_base + t_planes
    cpu = c_base + c_planes
    verdict = "within" if total <= BUDGET_S else "OVER"
    load1 = os.getloadavg()
    print(
        f"\ntotal (base with cycles + {len(study.planes)} planes): {total:.1f} s wall "
        f"({cpu:.1f} s CPU), {verdict} the {BUDGET_S:.0f} s budget in wall time; study status "
        f"{study.status}; load average after: {load1[0]:.2f} {load1[1]:.2f} {load1[2]:.2f}"
    )


if __name__ == "__main__":
    main()
