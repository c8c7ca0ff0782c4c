"""Wall time per stage of the one-parameter steering study (trim, branch, cycles, figures).

Run: ``.venv/bin/python benchmarks/bench_study.py [--params FILE] [--v0 77] [--orbits N]``

Prints, for the study at V0 (the shipped default set, default_uav.toml, unless --params):
the time of each stage of :func:`validation.study.steering_study` (trim, branch, cycles) with
its work counters, the 8 manoeuvres of the Fig. 4 regions (:func:`attractor_map`), the figures
(Fig. 4, and Fig. 5 with its reduced-model time runs), and the
total against the issue's budget (the whole study, two-parameter sets included, in <= 5 min).
Baseline in the same run: the same branch with the engine's central-difference Jacobian
instead of the model's exact complex-step one (the ratio is machine independent). The machine
is shared: the load average is printed before and after, and the process CPU time beside the
total wall time.
"""

from __future__ import annotations

import argparse
import math
import os
import tempfile
import time
from pathlib import Path

from continuation import Problem, continue_equilibria
from reduced_model import REDUCED_STATES, default_parameters, load_parameters, state_index
from validation.cmd_continue import _attractor_thetas
from validation.figures import final_motion_runs, plot_fig4, plot_fig5
from validation.study import (
    DEFAULT_BRANCH_SETTINGS,
    DEFAULT_CYCLE_SETTINGS,
    attractor_map,
    steering_problem,
    steering_study,
)

BUDGET_S = 300.0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--params", default=None, help="parameter file (default: default_uav.toml)")
    ap.add_argument("--v0", type=float, default=77.0)
    ap.add_argument("--orbits", type=int, default=DEFAULT_CYCLE_SETTINGS.max_steps)
    args = ap.parse_args()
    params = default_parameters() if args.params is None else load_parameters(args.params)

    # warm the compiled kernels so that the first stage does not pay the JIT load
    steering_problem(params, args.v0)
    load0 = os.getloadavg()
    print(f"load average before: {load0[0]:.2f} {load0[1]:.2f} {load0[2]:.2f} "
          f"({os.cpu_count()} cores)")  # fmt: skip

    t0 = time.perf_counter()
    c0 = time.process_time()
    study = steering_study(
        params,
        V0=args.v0,
        cycle_settings=DEFAULT_CYCLE_SETTINGS.replace(max_steps=args.orbits),
    )
    t_study = time.perf_counter() - t0
    br = study.branch
    print(f"steering study at V0 = {args.v0:g} m/s ({len(study)} branch points kept)")
    print(f"{'stage':<10} {'wall [s]':>9}  status / work")
    for st in study.stages:
        work = ""
        if st.name == "branch" and br is not None:
            work = (f"{len(br)} points, nfev {br.nfev}, njev {br.njev}, "
                    f"newton {br.newton_iterations}, rejected {br.rejected_steps}")  # fmt: skip
        if st.name == "cycles":
            for fam in study.cycles:
                if fam.branch is not None:
                    c = fam.branch.counters
                    work += (f"{fam.hopf_label}: {len(fam)} orbits, newton "
                             f"{int(c.get('newton_iterations', 0))}, LU "
                             f"{int(c.get('lu_factorizations', 0))}, Floquet sweeps "
                             f"{int(c.get('floquet_sweeps', 0))}; ")  # fmt: skip
        print(f"{st.name:<10} {st.wall_time:9.2f}  {st.status}; {work or st.message[:70]}")

    t1 = time.perf_counter()
    thetas = _attractor_thetas(study, 8) if len(study) else []
    attractors = attractor_map(study, thetas) if thetas else ()
    t_att = time.perf_counter() - t1
    print(f"{'attractors':<10} {t_att:9.2f}  {len(attractors)} manoeuvres from V0: "
          + ", ".join(f"{a.theta:.3g}->{a.attractor}" for a in attractors))  # fmt: skip
    with tempfile.TemporaryDirectory() as tmp:
        t1 = time.perf_counter()
        plot_fig4(study, Path(tmp) / "fig4.png", attractors=attractors)
        plot_fig4(study, Path(tmp) / "fig4_log.png", log_theta=True, attractors=attractors)
        t_fig4 = time.perf_counter() - t1
        t1 = time.perf_counter()
        runs = final_motion_runs(study)
        t_runs = time.perf_counter() - t1
        t1 = time.perf_counter()
        plot_fig5(runs, Path(tmp) / "fig5.png")
        t_fig5 = time.perf_counter() - t1
    print(f"{'fig4':<10} {t_fig4:9.2f}  linear and log axes, PNG + SVG")
    print(f"{'fig5 runs':<10} {t_runs:9.2f}  {len(runs)} reduced-model runs: "
          + ", ".join(f"{r.kind} -> {r.outcome_kind}" for r in runs))  # fmt: skip
    print(f"{'fig5':<10} {t_fig5:9.2f}  PNG + SVG")
    total = t_study + t_att + t_fig4 + t_runs + t_fig5
    cpu = time.process_time() - c0
    load1 = os.getloadavg()
    print(f"{'total':<10} {total:9.2f}  ({100 * total / BUDGET_S:.0f} % of the {BUDGET_S:g} s "
          f"budget of the whole study, two-parameter sets not included; {cpu:.1f} s CPU; load "
          f"average after {load1[0]:.2f} {load1[1]:.2f} {load1[2]:.2f})")  # fmt: skip

    # baseline: the same branch with finite-difference Jacobians (engine default)
    prob, _, _ = steering_problem(params, args.v0)
    fd = Problem(prob.f, prob.x0, prob.p0, names=prob.names)
    t1 = time.perf_counter()
    hi = math.pi / 2
    bounds = [(-math.inf, math.inf)] * len(REDUCED_STATES)
    bounds[state_index("u")] = (0.1 * study.V_floor, math.inf)  # the study's own stop
    br_fd = continue_equilibria(
        fd, 0, (0.0, hi), DEFAULT_BRANCH_SETTINGS, direction="forward", state_bounds=bounds
    )
    t_fd = time.perf_counter() - t1
    t_ex = study.stage("branch").wall_time
    print(f"baseline: branch with central-difference Jacobians {t_fd:.2f} s ({len(br_fd)} points,"
          f" {br_fd.status.name}); exact/FD time ratio {t_ex / t_fd:.2f}")  # fmt: skip


if __name__ == "__main__":
    main()
