"""Speed of the Exudyn multibody model: one 400-s run, then eight in parallel processes.

Usage: ``python benchmarks/bench_multibody.py [--python] [--step H]``. Each run is a full
``multibody.simulate`` (settling and thrust trim, then 400 s of the steering manoeuvre, early stop
off so that every run covers the whole 400 s). The figure of merit counts the simulated seconds
of the manoeuvre plus those of the settling passes, divided by the wall time of the whole call.
Targets (issue 4): >= 100 simulated seconds per wall second for one run; eight runs <= 60 s wall.
Numbers depend on the load of the (shared) machine: the load average is printed, and so is
the speed per CPU second of the run's own process, which contention does not dilute.
``--python`` runs every user function in Python (default: the ``"auto"`` symbolic mix).
"""

from __future__ import annotations

import argparse
import os
import time
from concurrent.futures import ProcessPoolExecutor

T_END = 400.0
# Eight fast-branch manoeuvres (small steering keeps every run alive for the full 400 s).
POINTS = [(V0, 0.003 + 0.0005 * i) for i, V0 in enumerate((45, 55, 60, 68, 72, 77, 82, 90))]


def _run(args: tuple[float, float, str, float]) -> tuple[float, float, float, str]:
    V0, steer, mode, step = args
    from multibody import SolverSettings, simulate
    from reduced_model import default_parameters
    from reduced_model.timeseries import TestPoint

    symbolic = False if mode == "python" else "auto"
    t0, c0 = time.perf_counter(), time.process_time()
    ts = simulate(
        default_parameters(),
        TestPoint(V0, V0, steer, 2.0),
        T_END,
        early_stop=False,
        symbolic=symbolic,
        solver=SolverSettings(step=step, sample_period=2 * step),
    )
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    simulated = float(ts.t[-1]) + float(ts.metadata.get("settle_time", 0.0))
    return simulated, wall, cpu, ts.status.label


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--python", action="store_true", help="all user functions in Python")
    parser.add_argument("--step", type=float, default=0.04, help="integrator step [s]")
    parser.add_argument("--workers", type=int, default=os.cpu_count() or 2)
    args = parser.parse_args()
    mode = "python" if args.python else "auto"
    print(f"load average: {os.getloadavg()}; mode {mode}, step {args.step} s")
    _run((20.0, 0.0, mode, args.step))  # warm-up: imports and numba caches
    sim, wall, cpu, status = _run((77.0, 0.005, mode, args.step))
    print(
        f"one run: {sim:.1f} simulated s in {wall:.2f} s wall, {cpu:.2f} s CPU ({status}): "
        f"{sim / wall:.1f} sim-s per wall-s, {sim / cpu:.1f} sim-s per CPU-s"
    )
    t0 = time.perf_counter()
    jobs = [(V0, th, mode, args.step) for V0, th in POINTS]
    with ProcessPoolExecutor(max_workers=args.workers) as pool:
        results = list(pool.map(_run, jobs))
    total_wall = time.perf_counter() - t0
    for (V0, th), (s, w, c, st) in zip(POINTS, results, strict=True):
        print(f"  V0 = {V0:5.1f} m/s, steer {th:.4f} rad: {s:6.1f} sim-s, {w:5.2f} s wall, "
              f"{c:5.2f} s CPU, {st}")  # fmt: skip
    total_sim = sum(r[0] for r in results)
    print(
        f"eight runs on {args.workers} processes: {total_wall:.2f} s wall "
        f"({total_sim / total_wall:.1f} sim-s per wall-s overall)"
    )
    print(f"simulated seconds per wall second: {sim / wall:.1f}")


if __name__ == "__main__":
    main()
