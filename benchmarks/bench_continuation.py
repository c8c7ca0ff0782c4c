"""Speed and work counters of the continuation engine on the benchmark problems.

Run: ``.venv/bin/python benchmarks/bench_continuation.py [section ...]``

Each section is one function ``bench_<name>() -> list[Row]`` registered in ``SECTIONS``
(equilibria here; fold/Hopf curves and cycles add their own functions and registry entries
below the marked lines). Every section times a run against a baseline computed in the same
process (e.g. analytic vs finite-difference Jacobian, sparse vs dense LU) and prints the ratio,
so results are comparable across machines.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
import scipy.sparse as sp

from continuation import Problem, Settings, continue_equilibria, switch_branch

# The stiff 12-state cycle problem is the tests' (tests/continuation/benchmark_problems.py),
# shared so that the benchmark times exactly the problem the Floquet test checks.
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests" / "continuation"))
from benchmark_problems import stiff12, stiff12_hopf


@dataclass(frozen=True)
class Row:
    """One timed run."""

    problem: str
    variant: str
    wall_time: float
    points: int
    nfev: int
    njev: int
    newton_iterations: int
    rejected_steps: int
    special: str
    baseline: str = ""


def _row(problem: str, variant: str, br, t0: float, baseline: str = "") -> Row:
    return Row(
        problem,
        variant,
        time.perf_counter() - t0,
        len(br),
        br.nfev,
        br.njev,
        br.newton_iterations,
        br.rejected_steps,
        " ".join(f"{p.label}@{p.p[br.param]:.10g}" for p in br.special_points if p.kind != "EP"),
        baseline,
    )


# -- problems ---------------------------------------------------------------------------------
def _lorenz(jac: bool) -> Problem:
    def f(x, p):
        r, b, s = p
        return np.array([s * (x[1] - x[0]), r * x[0] - x[1] - x[0] * x[2], x[0] * x[1] - b * x[2]])

    def J(x, p):
        r, b, s = p
        return np.array([[-s, s, 0.0], [r - x[2], -1.0, -x[0]], [x[1], x[0], -b]])

    return Problem(f, np.zeros(3), [0.5, 8.0 / 3.0, 10.0], jac=J if jac else None)


def _bratu(N: int, mode: str) -> Problem:
    h = 1.0 / (N + 1)
    off = np.full(N - 1, 1.0 / h**2)

    def f(u, p):
        up = np.concatenate([[0.0], u, [0.0]])
        return (up[2:] - 2.0 * up[1:-1] + up[:-2]) / h**2 + p[0] * np.exp(u)

    def J(u, p):
        M = sp.diags([off, -2.0 / h**2 + p[0] * np.exp(u), off], [-1, 0, 1], format="csc")
        return M if mode == "sparse" else M.toarray()

    return Problem(f, np.zeros(N), [0.0], jac=None if mode == "fd" else J)


# -- equilibria sections ------------------------------------------------------------------------
def bench_lorenz_equilibria() -> list[Row]:
    """Trivial branch with BP at r = 1, switch to C±, two HB at r = 470/19."""
    rows = []
    for jac in (True, False):
        t0 = time.perf_counter()
        trivial = continue_equilibria(_lorenz(jac), 0, (0.0, 30.0), Settings(ds_max=0.5))
        variant = "analytic jac" if jac else "FD jac"
        rows.append(_row("lorenz trivial", variant, trivial, t0, "" if jac else "analytic jac"))
        t0 = time.perf_counter()
        cpm = switch_branch(trivial, "BP1")
        rows.append(_row("lorenz C±", variant, cpm, t0, "" if jac else "analytic jac"))
    return rows


def bench_bratu50() -> list[Row]:
    """Bratu N = 50 round the fold: sparse SuperLU vs dense LU vs finite differences."""
    rows = []
    for mode in ("dense", "sparse", "fd"):
        t0 = time.perf_counter()
        br = continue_equilibria(
            _bratu(50, mode), 0, (0.0, 4.0), Settings(ds_max=0.3), state_bounds=[(-1.0, 3.0)] * 50
        )
        rows.append(_row("bratu N=50", mode, br, t0, "" if mode == "dense" else "dense"))
    return rows


# Fold/Hopf curve and cycle sections are added below this line by their modules' authors.


# -- two-parameter fold and Hopf curves (continuation._codim2) ----------------------------------
def _curve_row(problem: str, variant: str, curve, t0: float, baseline: str = "") -> Row:
    c = curve.counters
    i, j = curve.params
    special = " ".join(
        f"{p.label}@({p.p[i]:.3g},{p.p[j]:.3g})" for p in curve.special_points if p.kind != "EP"
    )
    return Row(
        problem,
        variant,
        time.perf_counter() - t0,
        len(curve),
        int(c["nfev"]),
        int(c["njev"]),
        int(c["newton_iterations"]),
        int(c["rejected_steps"]),
        special,
        baseline,
    )


def bench_bt_curves() -> list[Row]:
    """The ab-type two-parameter fold and Hopf curves of the Bogdanov-Takens normal form.

    ``x' = y, y' = b1 + b2 x + x^2 - x y``: fold curve ``b1 = b2^2 / 4`` and Hopf curve
    ``b1 = 0`` (``b2 < 0``) through BT at (0, 0), ``b2`` in [-1, 1], analytic vs FD Jacobian.
    """
    from continuation import SpecialPoint, continue_fold, continue_hopf

    def f(x, p):
        return np.array([x[1], p[0] + p[1] * x[0] + x[0] ** 2 - x[0] * x[1]])

    def J(x, p):
        return np.array([[0.0, 1.0], [p[1] + 2 * x[0] - x[1], -x[0]]])

    rows = []
    settings = Settings(ds=0.01, ds_max=0.1)
    for jac in (True, False):
        variant = "analytic jac" if jac else "FD jac"
        base = "" if jac else "analytic jac"
        prob = Problem(f, [0.25, 0.0], [0.0625, -0.5], jac=J if jac else None)
        lp = SpecialPoint("LP", 0, [0.25, 0.0], [0.0625, -0.5], True)
        t0 = time.perf_counter()
        fold = continue_fold(prob, lp, (0, 1), [(-1.0, 1.0), (-1.0, 1.0)], settings)
        rows.append(_curve_row("BT fold curve", variant, fold, t0, base))
        hb = SpecialPoint("HB", 0, [0.0, 0.0], [0.0, -0.5], True, data={"omega": np.sqrt(0.5)})
        t0 = time.perf_counter()
        hopf = continue_hopf(prob, hb, (0, 1), [(-1.0, 1.0), (-1.0, 1.0)], settings)
        rows.append(_curve_row("BT Hopf curve", variant, hopf, t0, base))
    return rows


# -- periodic orbits (continuation._cycles) -----------------------------------------------------
def bench_cycles() -> list[Row]:
    """Cycle branches from Hopf points (40 x 4 Gauss collocation, mesh adaptation, Floquet).

    Lorenz from the subcritical Hopf at r = 470/19 to period 20 (homoclinic explosion at
    r = 13.9265574), the Brusselator (A = 1) from B = 2 to 3, and a stiff 12-state system (the
    Brusselator driving ten relaxation states with rates 1..1000, about 1934 unknowns: the size
    of the target application); each with analytic Jacobian vs finite differences.
    """
    from continuation import continue_cycles

    rows = []
    for jac in (True, False):
        variant = "analytic jac" if jac else "FD jac"
        base = "" if jac else "analytic jac"
        for name, prob, hb, param, bounds, st, pb in _cycle_cases(jac, _hopf_point):
            t0 = time.perf_counter()
            br = continue_cycles(prob, hb, param, bounds, settings=st, period_bound=pb)
            rows.append(_row(name, variant, br, t0, base))
    return rows


def _cycle_cases(jac: bool, hopf) -> list[tuple]:
    """(name, problem, HB point, parameter, bounds, settings, period_bound) of bench_cycles."""

    def brusselator(jac: bool) -> Problem:
        def f(x, p):
            return np.array(
                [p[0] - (p[1] + 1) * x[0] + x[0] ** 2 * x[1], p[1] * x[0] - x[0] ** 2 * x[1]]
            )

        def J(x, p):
            return np.array(
                [[-(p[1] + 1) + 2 * x[0] * x[1], x[0] ** 2], [p[1] - 2 * x[0] * x[1], -(x[0] ** 2)]]
            )

        return Problem(f, [1.0, 2.0], [1.0, 2.0], jac=J if jac else None)

    cases = []
    prob = _lorenz(jac)
    c = np.sqrt(8.0 / 3.0 * (470.0 / 19.0 - 1.0))
    hb = hopf(prob, [c, c, 470.0 / 19.0 - 1.0], [470.0 / 19.0, 8.0 / 3.0, 10.0])
    cases.append(("lorenz cycles", prob, hb, 0, (5.0, 30.0), Settings(ds=0.01, ds_max=0.5), 20.0))
    prob = brusselator(jac)
    hb = hopf(prob, [1.0, 2.0], [1.0, 2.0])
    cases.append(("bruss cycles", prob, hb, 1, (1.0, 3.0), Settings(ds=0.01, ds_max=0.1), None))
    prob = stiff12(jac=jac)
    # the equilibrium is x = (1, B, 1, ..., 1) for every B; Hopf where Re(lambda) = 0
    x_h, hi = stiff12_hopf(prob)
    hb = hopf(prob, x_h, [1.0, hi])
    st = Settings(ds=0.01, ds_max=0.2)
    cases.append(("stiff12 cycles", prob, hb, 1, (1.0, hi + 1.0), st, None))
    return cases


def _hopf_point(prob: Problem, x, p):
    """An HB special point from the critical pair of the Jacobian (for the cycle benches)."""
    from continuation import SpecialPoint

    ev, V = np.linalg.eig(prob.jac_x_dense(np.asarray(x, float), np.asarray(p, float)))
    up = np.flatnonzero(ev.imag > 0)
    k = up[np.argmin(np.abs(ev.real[up]))]
    q = V[:, k] / np.linalg.norm(V[:, k])
    return SpecialPoint("HB", 0, x, p, True, data={"omega": ev[k].imag, "q": q})


def bench_cycles_chord() -> list[Row]:
    """The cycle corrector: chord Newton (default) against full Newton, analytic Jacobians.

    Full Newton assembles and factorises the collocation Jacobian at every iteration; the
    chord corrector at the predictor and at the converged orbit (for the tangent and the
    Floquet multipliers), with refreshes only when the updates contract poorly. Same orbits
    (within the corrector tolerance) and the same step sequence up to borderline steps.
    """
    from continuation import continue_cycles

    rows = []
    for chord in (True, False):
        variant = "chord" if chord else "full Newton"
        base = "" if chord else "chord"
        for name, prob, hb, param, bounds, st, pb in _cycle_cases(True, _hopf_point):
            st = st.replace(chord_newton=chord)
            t0 = time.perf_counter()
            br = continue_cycles(prob, hb, param, bounds, settings=st, period_bound=pb)
            row = _row(name, variant, br, t0, base)
            work = f"LU {int(br.counters['lu_factorizations'])}, T_end {br.period[-1]:.10g}"
            rows.append(replace(row, special=work))
    return rows


SECTIONS: dict[str, Callable[[], list[Row]]] = {
    "lorenz_equilibria": bench_lorenz_equilibria,
    "bratu50": bench_bratu50,
}
SECTIONS["bt_curves"] = bench_bt_curves
SECTIONS["cycles"] = bench_cycles
SECTIONS["cycles_chord"] = bench_cycles_chord


def _print(rows: list[Row]) -> None:
    times = {(r.problem, r.variant): r.wall_time for r in rows}
    header = (
        f"{'problem':<16} {'variant':<13} {'time [s]':>9} {'ratio':>6} {'pts':>5} {'nfev':>8} "
        f"{'njev':>6} {'newton':>7} {'rej':>4}  special points"
    )
    print(header)
    print("-" * len(header))
    for r in rows:
        base = times.get((r.problem, r.baseline))
        ratio = f"{r.wall_time / base:6.2f}" if base else "  1.00"
        print(
            f"{r.problem:<16} {r.variant:<13} {r.wall_time:9.3f} {ratio} {r.points:5d} "
            f"{r.nfev:8d} {r.njev:6d} {r.newton_iterations:7d} {r.rejected_steps:4d}  {r.special}"
        )


def main(argv: list[str]) -> int:
    names = argv or list(SECTIONS)
    unknown = [n for n in names if n not in SECTIONS]
    if unknown:
        print(f"unknown sections {unknown}; known: {list(SECTIONS)}", file=sys.stderr)
        return 2
    for name in names:
        print(f"\n== {name} ==")
        _print(SECTIONS[name]())
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
