"""The stability map at V0 = 77 m/s from the continuation diagram versus brute-force time runs.

Run: ``.venv/bin/python benchmarks/vs_bruteforce.py [--params FILE] [--n-theta 40] [--n-v 20]``

Both maps cover the same grid of cells (θ_l, V_init): a straight run on the trim at ``V_init``
(thrust of the trim at V0), the nose wheel stepped to θ_l at ``t_step``. Each cell gets the
attractor the motion ends on:

(a) **Continuation map** (the diagram plus one right-hand-side evaluation per cell). The
    diagram is :func:`validation.study.steering_study` (the branch of steady turns from the
    straight trim, its LP/HB points, the cycle family of the steering Hopf point), completed
    by *extra starts*: Newton solves at a few steering angles of the grid from straight-run
    trims; every converged equilibrium that is not on a branch already found seeds one more
    branch (with the default parameters this finds the almost straight "braked" branch at
    θ_l > 1.3 rad, which is not connected to the main one). The stable objects of the diagram
    are the stable runs of points of every branch (an equilibrium speed V(θ) each) and the
    stable orbits of every cycle family (a speed band [V_min, V_max](θ) each).

    Rule: the speed changes slowly (thrust against drag, time constants of 10²–10³ s) while
    the lateral motion settles in seconds, so a run travels nearly vertically in the (θ, V)
    plane and cannot cross a *stable* equilibrium curve there (the paper's claim: the
    motion never crosses the solution curves). Unstable equilibria do not hold it: it passes
    them. The motion therefore goes from V_init in the direction of its speed change to the
    first stable object in that direction, and ends there. The direction: above the fastest
    equilibrium at that θ the speed falls, below the slowest it rises (the quasi-steady speed
    change vanishes only at equilibria); between equilibria it is the sign of du/dt at the
    trimmed straight-run state with the steering applied (one right-hand-side evaluation).
    When V_init lies inside a stable cycle's speed band, it ends on that cycle. When there is
    no stable object in that direction the diagram predicts **no attractor** (class
    ``none``): the motion leaves the diagram (it stops, lifts a wheel, rolls over or
    diverges - which of these, the diagram cannot say).

    Limits of the rule: (i) the tyre loads along the transient are not known from the
    diagram, so a wheel lift-off during the first seconds after a hard steering step at
    speed, on the way to an attractor that does exist, is not predicted (such cells are
    counted separately below); (ii) near a basin boundary (a saddle speed, or where the
    initial speed change is close to zero) the direction can be wrong; (iii) only the
    attractors found by the continuation exist for the map; (iv) below the speed floor of
    the study (0.5 m/s) the diagram is cut, so a stable branch that reaches it predicts
    ``none`` (the run stops).

(b) **Brute-force map**: one reduced-model run per cell (Radau, rtol 1e-8), each until it
    settles (steady or periodic over ``--window`` s, ``stop_when_settled``) or ``--t-end``,
    in a process pool over ``--workers`` cores. The runs' stop floor is lowered from the
    simulator's 0.5 m/s to ``--stop-speed`` (0.02 m/s): at large θ_l a run from high speed
    brakes hard, dips below 0.5 m/s for a moment and the thrust accelerates it again onto the
    slow branch (measured: θ_l = 0.77 rad from 37 m/s dips to 0.08 m/s and settles at
    4.72 m/s on L4); the default floor is a safety stop of the simulator, not an attractor.
    A settled run is attributed to the stable
    object of the diagram it ended on (a steady end within 2 % + 0.2 m/s of a stable
    equilibrium speed at that θ_l, a periodic end whose mean speed lies in a stable cycle's
    band), otherwise ``steady-other``/``periodic-other``; a run that did not settle is
    ``transient``; a run that ended by a status (``liftoff``, ``stopped``, ``rollover``,
    ``diverged``) belongs to the class ``none`` (no attractor) with its status kept, and a
    solver failure is ``failed``.

Lift-off is a status of the brute-force run, not an attractor. It agrees with a ``none``
prediction; where the diagram predicts an attractor and the run lifts a wheel on the way,
the cell disagrees. The agreement is printed over all cells and over the cells without a
lift-off, and the lift-off cells are counted separately.

Printed: both wall times, their ratio, both maps as character grids, the disagreements; last
line ``speed-up: X, agreement: Y %`` (Y over all cells).
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import time
from collections import Counter
from collections.abc import Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from typing import Any

import numpy as np

from continuation import Problem, continue_equilibria
from reduced_model import (
    REDUCED_STATES,
    AircraftParameters,
    GroundModel,
    SimulationLimits,
    TestPoint,
    classify,
    default_parameters,
    load_parameters,
    simulate_test_point,
    state_index,
)
from validation.study import DEFAULT_BRANCH_SETTINGS, DEFAULT_CYCLE_SETTINGS, steering_study

NONE = "none"
"""Class of a cell without an attractor (the run ends by a status)."""
_NONE_STATUSES = frozenset({"liftoff", "stopped", "rollover", "diverged"})


# ---------------------------------------------------------------------------------------------
# (a) the continuation map
# ---------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class StableObject:
    """A stable object of the diagram: a stable run of branch points or of stable orbits.

    ``theta`` [rad] in branch order; ``V_lo``/``V_hi`` [m/s] the equilibrium speed (equal) or a
    cycle's speed band at each point.
    """

    label: str
    kind: str  # "equilibrium" or "cycle"
    theta: np.ndarray
    V_lo: np.ndarray
    V_hi: np.ndarray

    def at(self, theta: float) -> list[tuple[float, float]]:
        """Speed bands (lo, hi) where the object passes θ_l = ``theta`` (linear interpolation;
        a fold of a run can give more than one)."""
        th = self.theta
        out = []
        if th.size == 1:
            if th[0] == theta:
                out.append((float(self.V_lo[0]), float(self.V_hi[0])))
            return out
        d = th - theta
        for i in np.flatnonzero(d[:-1] * d[1:] <= 0.0):
            if d[i] == d[i + 1]:
                continue
            a = d[i] / (d[i] - d[i + 1])
            lo = self.V_lo[i] + a * (self.V_lo[i + 1] - self.V_lo[i])
            hi = self.V_hi[i] + a * (self.V_hi[i + 1] - self.V_hi[i])
            out.append((float(lo), float(hi)))
        return out


def _runs(flags: np.ndarray) -> list[np.ndarray]:
    """Index arrays of the maximal runs of consecutive True entries."""
    idx = np.flatnonzero(flags)
    if idx.size == 0:
        return []
    breaks = np.flatnonzero(np.diff(idx) > 1)
    return np.split(idx, breaks + 1)


def _stable_runs(label: str, theta: np.ndarray, V: np.ndarray, stable: np.ndarray):
    """Stable objects from the consecutive stable points of one branch (labels label.1, ...)."""
    runs = _runs(np.asarray(stable, dtype=bool))
    return [
        StableObject(label if len(runs) == 1 else f"{label}.{k + 1}", "equilibrium",
                     theta[sel], V[sel], V[sel])
        for k, sel in enumerate(runs)
    ]  # fmt: skip


@dataclass(frozen=True)
class Diagram:
    """The continuation side: stable objects, how they were found and what it cost."""

    objects: tuple[StableObject, ...]
    description: tuple[str, ...]
    wall_time: float
    V_floor: float
    branches: tuple[tuple[np.ndarray, np.ndarray], ...] = ()
    """(θ [rad], V [m/s]) of every computed branch (stable and unstable points, cut at the
    speed floor): where the equilibria are at a given θ."""

    def equilibrium_speeds(self, theta: float) -> list[float]:
        """Speeds [m/s] of all equilibria of the diagram at θ_l = ``theta``."""
        out = []
        for th, V in self.branches:
            d = th - theta
            for i in np.flatnonzero(d[:-1] * d[1:] <= 0.0):
                if d[i] != d[i + 1]:
                    a = d[i] / (d[i] - d[i + 1])
                    out.append(float(V[i] + a * (V[i + 1] - V[i])))
        return out


def _on_branches(theta: float, V: float, branches: Sequence[tuple[np.ndarray, np.ndarray]]):
    """True when (θ, V) lies on one of the branches (speed within 1e-4 relative)."""
    for th, Vb in branches:
        d = th - theta
        for i in np.flatnonzero(d[:-1] * d[1:] <= 0.0):
            if d[i] == d[i + 1]:
                continue
            a = d[i] / (d[i] - d[i + 1])
            if abs(Vb[i] + a * (Vb[i + 1] - Vb[i]) - V) <= 1e-4 * max(V, 1.0):
                return True
    return False


def continuation_diagram(
    params: AircraftParameters,
    V0: float,
    seed_thetas: Sequence[float],
    seed_speeds: Sequence[float],
    cycle_orbits: int = DEFAULT_CYCLE_SETTINGS.max_steps,
) -> Diagram:
    """The study's diagram plus the branches through equilibria found by extra Newton starts.

    Parameters
    ----------
    params : AircraftParameters
        Parameter set (``V0`` replaced by the argument).
    V0 : float
        Straight-run speed of the thrust trim [m/s].
    seed_thetas, seed_speeds : sequences of float
        Extra starts: Newton from the straight-run trim at each speed [m/s] with the nose wheel
        at each angle [rad].
    cycle_orbits : int
        Maximum number of orbits of each cycle family (the study's ``max_steps``).
    """
    t0 = time.perf_counter()
    study = steering_study(
        params, V0=V0, cycle_settings=DEFAULT_CYCLE_SETTINGS.replace(max_steps=cycle_orbits)
    )
    desc = [f"{st.name}: {st.status}, {st.wall_time:.2f} s, {st.message}" for st in study.stages]
    objects: list[StableObject] = []
    for seg in study.segments:
        if seg.stable:
            sl = slice(seg.start, seg.stop)
            objects.append(
                StableObject(seg.label, "equilibrium", study.theta[sl], study.V[sl], study.V[sl])
            )
    for fam in study.cycles:
        runs = _runs(np.asarray(fam.stable, dtype=bool))
        for k, sel in enumerate(runs):
            tag = f"cycle {fam.hopf_label}" + ("" if len(runs) == 1 else f".{k + 1}")
            objects.append(StableObject(tag, "cycle", fam.theta[sel], fam.V_min[sel],
                                        fam.V_max[sel]))  # fmt: skip
    branches = [(np.asarray(study.theta), np.asarray(study.V))]

    # extra starts
    p = params.replace(V0=float(V0)) if params.V0 != V0 else params
    model = GroundModel(p)
    vf = model.vector_field(free=("steer_angle",))
    bounds = [(-math.inf, math.inf)] * len(REDUCED_STATES)
    bounds[state_index("u")] = (0.5 * study.V_floor, math.inf)
    n_extra = 0
    for th in seed_thetas:
        for Vs in seed_speeds:
            eq = model.equilibrium(model.trim_straight(float(Vs)).x, steer_angle=float(th))
            if not eq.converged:
                continue
            V_eq = float(math.hypot(eq.x[0], eq.x[1]))
            if V_eq < study.V_floor or _on_branches(float(th), V_eq, branches):
                continue
            prob = Problem(vf.f, eq.x, np.array([float(th)]), jac=vf.jac, dfdp=vf.dfdp,
                           names=vf.names)  # fmt: skip
            br = continue_equilibria(
                prob, 0, (0.0, math.pi / 2), DEFAULT_BRANCH_SETTINGS, state_bounds=bounds
            )
            n_extra += 1
            X = np.asarray(br.x)
            Vb = np.hypot(X[:, 0], X[:, 1])
            keep = Vb >= study.V_floor
            thb = np.asarray(br.param_values)
            tag = f"B{n_extra + 1}"
            objects += _stable_runs(tag, thb[keep], Vb[keep], np.asarray(br.stable)[keep])
            branches.append((thb, Vb))
            sps = ", ".join(
                f"{sp.kind} at theta {sp.p[0]:.6g}" for sp in br.special_points if sp.kind != "EP"
            )
            desc.append(
                f"extra branch {tag} from Newton at theta {th:.4g} rad (guess: straight trim at "
                f"{Vs:.3g} m/s), V = {V_eq:.4g} m/s: {len(br)} points, {br.status.name}; {sps}"
            )
    cut = tuple((th[V >= study.V_floor], V[V >= study.V_floor]) for th, V in branches)
    return Diagram(tuple(objects), tuple(desc), time.perf_counter() - t0, study.V_floor, cut)


def predict(diagram: Diagram, theta: float, V_init: float, direction: float) -> str:
    """The continuation map's class of one cell (the rule of the module docstring).

    ``direction`` is the initial speed change du/dt [m/s²]; its sign is used only when
    ``V_init`` lies between equilibria of the diagram at this θ. Above the fastest equilibrium
    the speed must fall and below the slowest it must rise (the quasi-steady speed change is
    continuous in V and vanishes only at equilibria; far above, drag exceeds the thrust; far
    below, the thrust wins), whatever the first instant after the step says.
    """
    bands = [(lo, hi, o.label) for o in diagram.objects for lo, hi in o.at(theta)]
    inside = [b for b in bands if b[0] <= V_init <= b[1] and b[0] < b[1]]
    if inside:
        return inside[0][2]
    speeds = diagram.equilibrium_speeds(theta)
    if speeds and V_init > max(speeds):
        direction = -1.0
    elif speeds and V_init < min(speeds):
        direction = 1.0
    if direction < 0.0:
        below = [b for b in bands if b[1] <= V_init]
        return max(below)[2] if below else NONE
    above = [b for b in bands if b[0] >= V_init]
    return min(above)[2] if above else NONE


def initial_speed_change(model: GroundModel, theta: float, V_init: float) -> float:
    """du/dt [m/s²] at the straight-run trim at ``V_init`` just after the step to θ_l."""
    return float(model.rhs(model.trim_straight(V_init).x, steer_angle=theta)[0])


# ---------------------------------------------------------------------------------------------
# (b) the brute-force map
# ---------------------------------------------------------------------------------------------
def run_cell(job: tuple[Any, ...]) -> dict[str, Any]:
    """One time run (process-pool worker): plain data of how it ended.

    ``job = (params, V0, theta, V_init, t_end, window, t_step, stop_speed)``.
    """
    params, V0, theta, V_init, t_end, window, t_step, stop_speed = job
    ts = simulate_test_point(
        params,
        TestPoint(V0=V0, V_init=V_init, steer_angle=theta, t_step=t_step),
        t_end=t_end,
        sample_period=0.1,
        stop_when_settled=True,
        settle_window=window,
        limits=SimulationLimits(stop_speed=stop_speed),
    )
    out = {"status": ts.status.label, "t_final": float(ts.t[-1]), "V_final": float(ts.final("V"))}
    if ts.success:
        oc = classify(ts, window=min(window, max(ts.duration - t_step, 1e-3)))
        out.update(kind=str(oc.kind), V_mean=float(oc.mean.get("V", math.nan)),
                   message=oc.message)  # fmt: skip
    else:
        out.update(kind="failed", V_mean=math.nan, message=ts.message)
    out["wall_time"] = float(ts.work.get("wall_time", math.nan))
    return out


def brute_class(diagram: Diagram, theta: float, run: dict) -> str:
    """The brute-force map's class of one run (see the module docstring)."""
    if run["status"] != "completed":
        return NONE if run["status"] in _NONE_STATUSES else "failed"
    bands = [(lo, hi, o.label, o.kind) for o in diagram.objects for lo, hi in o.at(theta)]
    if run["kind"] == "steady":
        V = run["V_final"]
        near = [(abs(lo - V), lab) for lo, _, lab, k in bands if k == "equilibrium"]
        near = [n for n in near if n[0] <= 0.02 * V + 0.2]
        return min(near)[1] if near else "steady-other"
    if run["kind"] == "periodic":
        V = run["V_mean"]
        cyc = [lab for lo, hi, lab, k in bands if k == "cycle" and lo - 0.2 <= V <= hi + 0.2]
        return cyc[0] if cyc else "periodic-other"
    return "transient"


# ---------------------------------------------------------------------------------------------
def _grid_text(thetas, V_inits, classes: dict[tuple[int, int], str], legend: dict[str, str]):
    lines = []
    for j in range(len(V_inits) - 1, -1, -1):
        row = "".join(legend[classes[i, j]] for i in range(len(thetas)))
        lines.append(f"  V_init {V_inits[j]:6.2f} |{row}|")
    lines.append(f"  theta {thetas[0]:.3g} .. {thetas[-1]:.3g} rad (geometric) ->")
    return lines


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--params", default=None, help="parameter TOML file (default: shipped set)")
    ap.add_argument("--v0", type=float, default=77.0, help="thrust-trim speed V0 [m/s]")
    ap.add_argument("--n-theta", type=int, default=40)
    ap.add_argument("--n-v", type=int, default=20)
    ap.add_argument("--theta-min", type=float, default=1e-3, help="[rad]")
    ap.add_argument("--theta-max", type=float, default=1.5, help="[rad]")
    ap.add_argument("--v-min", type=float, default=5.0, help="[m/s]")
    ap.add_argument("--v-max", type=float, default=85.0, help="[m/s]")
    ap.add_argument("--t-end", type=float, default=3000.0, help="longest run [s]")
    ap.add_argument("--stop-speed", type=float, default=0.02,
                    help="a run ends as 'stopped' below this speed [m/s]")  # fmt: skip
    ap.add_argument("--window", type=float, default=60.0, help="settle window [s]")
    ap.add_argument("--t-step", type=float, default=1.0, help="time of the steering step [s]")
    ap.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    ap.add_argument("--orbits", type=int, default=DEFAULT_CYCLE_SETTINGS.max_steps,
                    help="maximum orbits per cycle family")  # fmt: skip
    ap.add_argument("--progress", action="store_true", help="one line per run on stderr")
    args = ap.parse_args(argv)
    if args.n_theta < 1 or args.n_v < 1 or not 0 < args.theta_min <= args.theta_max <= math.pi / 2:
        ap.error("need n-theta, n-v >= 1 and 0 < theta-min <= theta-max <= pi/2")
    params = default_parameters() if args.params is None else load_parameters(args.params)
    V0 = float(args.v0)
    thetas = np.geomspace(args.theta_min, args.theta_max, args.n_theta)
    V_inits = np.linspace(args.v_min, args.v_max, args.n_v)
    cells = [(i, j) for i in range(thetas.size) for j in range(V_inits.size)]
    print(f"stability map at V0 = {V0:g} m/s: {thetas.size} steering angles x {V_inits.size} "
          f"initial speeds = {len(cells)} cells; parameters: "
          f"{args.params or 'shipped default'}")  # fmt: skip

    # warm the compiled kernels outside both timings (each pool worker loads them itself)
    GroundModel(params.replace(V0=V0)).trim_straight()

    # (a) continuation
    t0 = time.perf_counter()
    seeds_th = np.unique(np.geomspace(args.theta_min, args.theta_max, 4))
    seeds_V = np.linspace(args.v_min, args.v_max, 4)
    diagram = continuation_diagram(params, V0, seeds_th, seeds_V, args.orbits)
    model = GroundModel(params.replace(V0=V0) if params.V0 != V0 else params)
    cont = {
        (i, j): predict(diagram, thetas[i], V_inits[j],
                        initial_speed_change(model, thetas[i], V_inits[j]))
        for i, j in cells
    }  # fmt: skip
    t_cont = time.perf_counter() - t0
    print(f"\n(a) continuation map: {t_cont:.2f} s")
    for line in diagram.description:
        print(f"  {line}")
    for o in diagram.objects:
        print(f"  stable {o.kind} {o.label}: theta {o.theta.min():.5g}..{o.theta.max():.5g} rad, "
              f"V {o.V_lo.min():.4g}..{o.V_hi.max():.4g} m/s")  # fmt: skip

    # (b) brute force
    jobs = [(params, V0, float(thetas[i]), float(V_inits[j]), args.t_end, args.window,
             args.t_step, args.stop_speed) for i, j in cells]  # fmt: skip
    t0 = time.perf_counter()
    runs = {}
    with ProcessPoolExecutor(max_workers=max(1, args.workers)) as pool:
        for k, (c, r) in enumerate(zip(cells, pool.map(run_cell, jobs, chunksize=1), strict=True)):
            runs[c] = r
            if args.progress:
                print(f"  run {k + 1}/{len(cells)} theta {thetas[c[0]]:.4g} V_init "
                      f"{V_inits[c[1]]:.4g}: {r['status']} {r['kind']} t {r['t_final']:.5g} "
                      f"V {r['V_final']:.5g} ({time.perf_counter() - t0:.0f} s)",
                      file=sys.stderr, flush=True)  # fmt: skip
    t_brute = time.perf_counter() - t0
    brute = {c: brute_class(diagram, thetas[c[0]], r) for c, r in runs.items()}
    statuses = Counter(r["status"] if r["status"] != "completed" else r["kind"]
                       for r in runs.values())  # fmt: skip
    print(f"\n(b) brute-force map: {t_brute:.2f} s ({len(cells)} runs on {args.workers} "
          f"processes; t_end {args.t_end:g} s, settle window {args.window:g} s, stop speed "
          f"{args.stop_speed:g} m/s); run ends: "
          + ", ".join(f"{k} {v}" for k, v in sorted(statuses.items())))  # fmt: skip

    # maps and agreement
    labels = sorted(set(cont.values()) | set(brute.values()))
    symbols = iter("ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz")
    legend = {lab: ("." if lab == NONE else next(symbols)) for lab in labels}
    print("\nlegend: " + ", ".join(f"{s} = {lab}" for lab, s in legend.items()))
    print("continuation map:")
    print("\n".join(_grid_text(thetas, V_inits, cont, legend)))
    print("brute-force map:")
    print("\n".join(_grid_text(thetas, V_inits, brute, legend)))

    agree = {c: cont[c] == brute[c] for c in cells}
    lift = [c for c in cells if runs[c]["status"] == "liftoff"]
    lift_ok = sum(agree[c] for c in lift)
    rest = [c for c in cells if runs[c]["status"] != "liftoff"]
    pct_all = 100.0 * sum(agree.values()) / len(cells)
    pct_rest = 100.0 * sum(agree[c] for c in rest) / len(rest) if rest else math.nan
    bad = [c for c in cells if not agree[c]]
    print(f"\ndisagreements ({len(bad)}):")
    for i, j in bad:
        r = runs[i, j]
        print(f"  theta {thetas[i]:.5g} rad, V_init {V_inits[j]:.4g} m/s: continuation "
              f"{cont[i, j]}, time run {brute[i, j]} ({r['status']}, t = {r['t_final']:.4g} s, "
              f"V = {r['V_final']:.4g} m/s: {r['message'][:80]})")  # fmt: skip
    print(f"\nlift-off cells: {len(lift)} of {len(cells)}; the diagram predicts 'none' (no "
          f"attractor) for {lift_ok} of them, an attractor reached through a transient "
          f"lift-off for {len(lift) - lift_ok}")  # fmt: skip
    print(f"agreement over all cells: {pct_all:.1f} %; over the {len(rest)} cells without a "
          f"lift-off: {pct_rest:.1f} %")  # fmt: skip
    speedup = t_brute / t_cont
    print(f"wall time: continuation {t_cont:.2f} s, brute force {t_brute:.2f} s, ratio "
          f"{speedup:.1f}")  # fmt: skip
    print(f"speed-up: {speedup:.1f}, agreement: {pct_all:.1f} %")
    return 0


if __name__ == "__main__":
    sys.exit(main())
