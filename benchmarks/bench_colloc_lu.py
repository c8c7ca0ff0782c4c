"""Condensed (block-eliminated) vs SuperLU factorisation of the bordered collocation matrix.

Run: ``OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 .venv/bin/python benchmarks/bench_colloc_lu.py
[--repeat R] [--no-family]``

On the UAV's periodic-orbit family of the continuation map (the one ``vs_bruteforce.py``
computes: HB1 at V0 = 77 m/s, ntst = ``MAP_CYCLE_NTST``, ncol 4, n = 12):

1. per matrix, on orbits spread along the computed family (border: the weighted secant to the
   neighbouring orbit, as the arclength row): time of one assembly + factorisation, of the
   linear algebra alone (minus the field evaluations, timed separately) and of one solve,
   old (``Collocation.bordered_jacobian`` + ``Collocation.factorize``, SuperLU) vs new
   (``Collocation.factor``, :class:`continuation._colloc.CondensedLU`); minimum over
   ``R`` repeats; and the agreement of the two solutions (relative max-norm);
2. end to end: the family recomputed with the corrector's factorisation taken from each
   path (``_Solver._assemble`` patched to call ``Collocation.factor``), wall time and time in
   those assemblies (of the fastest of ``R`` runs), orbits, end theta, and the largest
   relative period difference on the common orbits.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import vs_bruteforce as vb

import continuation._cycles as cyc
import validation.study as study
from continuation._colloc import Collocation
from reduced_model import default_parameters

V0 = 77.0


def capture_family():
    """The map's cycle family, and the inputs of its ``continue_cycles`` call."""
    calls = []
    original = study.continue_cycles

    def capturing(prob, hb, *args, **kwargs):
        branch = original(prob, hb, *args, **kwargs)
        calls.append((prob, hb, args, kwargs, branch))
        return branch

    study.continue_cycles = capturing
    try:
        study.steering_study(
            default_parameters(),
            V0=V0,
            settings=vb.MAP_BRANCH_SETTINGS,
            cycle_settings=study.DEFAULT_CYCLE_SETTINGS.replace(max_steps=vb.MAP_CYCLE_ORBITS),
            ntst=vb.MAP_CYCLE_NTST,
        )
    finally:
        study.continue_cycles = original
    return calls[0]


def best(f, repeat: int) -> float:
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        f()
        times.append(time.perf_counter() - t0)
    return min(times)


def time_orbit(prob, branch, k: int, repeat: int, rng) -> tuple[float, ...]:
    """Timings and agreement of both paths on orbit ``k`` of the family (prints one line)."""
    col = Collocation(
        prob, branch.param, np.array(branch.p[k]), np.array(branch.mesh[k]), branch.ncol
    )
    X = np.array(branch.nodes[k])
    u = col.pack(X, branch.period[k], branch.param_values[k])
    prev = col.on_mesh(np.array(branch.mesh[k - 1]))
    u_prev = col.pack(
        prev.transfer(np.array(branch.nodes[k - 1]), col),
        branch.period[k - 1],
        branch.param_values[k - 1],
    )
    dXref = col.at_gauss(X)[1]
    border = col.weights * (u - u_prev)
    c = {"nfev": 0, "njev": 0}
    keep: dict = {}
    col.residual(u, dXref, c, keep)
    F = keep["F"]

    def old():
        M, _ = col.bordered_jacobian(u, dXref, border, c, F)
        return col.factorize(M)

    def new():
        return col.factor(u, dXref, border, c, F, method="condensed")[0]

    old()  # the first matrix of a pattern computes SuperLU's column order
    t_parts = best(lambda: col._jacobian_parts(u, c, F, True), repeat)
    t_old, t_new = best(old, repeat), best(new, repeat)
    lu_old, lu_new = old(), new()
    b = rng.standard_normal(col.size)
    s_old = best(lambda: lu_old.solve(b), 5 * repeat)
    s_new = best(lambda: lu_new.solve(b), 5 * repeat)
    x_old, x_new = lu_old.solve(b), lu_new.solve(b)
    M = col.bordered_jacobian(u, dXref, border, c, F)[0]
    scale = abs(M).max()
    res_old = np.abs(M @ x_old - b).max() / (scale * np.abs(x_old).max())
    res_new = np.abs(M @ x_new - b).max() / (scale * np.abs(x_new).max())
    agree = np.abs(x_new - x_old).max() / np.abs(x_old).max()
    print(
        f"orbit {k:4d} theta {branch.param_values[k]:.4f}: assembly+LU old {1e3 * t_old:.2f} "
        f"new {1e3 * t_new:.2f} ms (field part {1e3 * t_parts:.2f}); linear algebra old "
        f"{1e3 * (t_old - t_parts):.2f} new {1e3 * (t_new - t_parts):.2f} ms; solve old "
        f"{1e3 * s_old:.3f} new {1e3 * s_new:.3f} ms; |x_new - x_old|/|x| {agree:.1e}, "
        f"scaled residual old {res_old:.1e} new {res_new:.1e}"
    )
    return t_parts, t_old, t_new, s_old, s_new


def per_matrix(prob, branch, repeat: int) -> None:
    rng = np.random.default_rng(0)
    ks = np.linspace(1, len(branch.period) - 1, 8).astype(int)
    t = np.median(np.array([time_orbit(prob, branch, int(k), repeat, rng) for k in ks]), axis=0)
    print(
        f"median: assembly+LU {1e3 * t[1]:.2f} -> {1e3 * t[2]:.2f} ms ({t[1] / t[2]:.2f}x); "
        f"linear algebra {1e3 * (t[1] - t[0]):.2f} -> {1e3 * (t[2] - t[0]):.2f} ms "
        f"({(t[1] - t[0]) / (t[2] - t[0]):.2f}x); solve {1e3 * t[3]:.3f} -> {1e3 * t[4]:.3f} ms "
        f"({t[3] / t[4]:.2f}x)"
    )


def family(prob, hb, args, kwargs, repeat: int) -> None:
    original = cyc._Solver._assemble
    spent = {"superlu": 0.0, "condensed": 0.0}

    def timed(name):
        def assemble(self, col, u, dXref, row, F, exact=True):
            t0 = time.perf_counter()
            lu, Jx = col.factor(u, dXref, row, self.counter, F, exact_fp=exact, method=name)
            spent[name] += time.perf_counter() - t0
            self.counter["lu_factorizations"] += 1
            return lu, Jx

        return assemble

    results = {}
    try:
        for _ in range(repeat):
            for name in ("superlu", "condensed"):
                cyc._Solver._assemble = timed(name)
                spent[name] = 0.0
                t0 = time.perf_counter()
                br = cyc.continue_cycles(prob, hb, *args, **kwargs)
                wall = time.perf_counter() - t0
                if name not in results or wall < results[name][0]:
                    results[name] = (wall, br, spent[name])
    finally:
        cyc._Solver._assemble = original
    (w_old, b_old, a_old), (w_new, b_new, a_new) = results["superlu"], results["condensed"]
    m = min(len(b_old.period), len(b_new.period))
    dT = np.max(np.abs(b_new.period[:m] - b_old.period[:m]) / b_old.period[:m])
    for name, (w, br, a) in results.items():
        n_lu = br.counters.get("lu_factorizations")
        print(
            f"family {name:9s}: {w:.2f} s, {len(br.period)} orbits, end theta "
            f"{br.param_values[-1]:.5f}, status {br.status}, LUs {n_lu}, fallbacks "
            f"{br.counters.get('lu_fallbacks', 0)}; in the corrector's assemblies (field "
            f"Jacobians included) {a:.2f} s = {1e3 * a / n_lu:.2f} ms each"
        )
    print(
        f"family: {w_old:.2f} -> {w_new:.2f} s ({w_old / w_new:.2f}x); assemblies {a_old:.2f} -> "
        f"{a_new:.2f} s; end theta difference "
        f"{abs(b_new.param_values[-1] - b_old.param_values[-1]):.1e}; max relative period "
        f"difference on the first {m} orbits {dT:.1e}"
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--no-family", action="store_true", help="skip the end-to-end runs")
    a = ap.parse_args()
    prob, hb, args, kwargs, branch = capture_family()
    print(
        f"UAV family: {len(branch.period)} orbits, ntst {branch.mesh.shape[1] - 1}, ncol "
        f"{branch.ncol}, n {prob.n}"
    )
    per_matrix(prob, branch, a.repeat)
    if not a.no_family:
        family(prob, hb, args, kwargs, a.repeat)


if __name__ == "__main__":
    main()
