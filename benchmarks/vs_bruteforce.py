"""The stability map at V0 = 77 m/s from the continuation diagram versus brute-force time runs.

Run: ``.venv/bin/python benchmarks/vs_bruteforce.py [--params FILE] [--grid 40x39] [--jobs 2]
[--reuse] [--summary FILE]``

Both maps cover the same grid of cells (θ_l, V_init): a straight run on the trim at ``V_init``
(thrust of the trim at V0), the nose wheel stepped to θ_l at ``t_step``. Each cell gets the
*outcome* of the manoeuvre: the label of the attractor it ends on (a stable segment ``L1``...,
a stable branch of an extra start ``B2.1``..., a stable cycle family ``cycle HB1``), or how it
leaves the model's range without reaching one: ``liftoff`` (a tyre off the ground), ``stopped``
(the speed decays to rest), ``ground-loop`` (the aircraft spins, |β| > 90°, and does not settle),
``rollover``, ``diverged``. The *final attractor* of a cell is its attractor label, or ``none``
for every outcome without one. The agreement (last line) is over final attractors, as in
issue 7; the agreement over outcomes is printed as well.

(a) **Continuation map.** Timed from scratch: the branch of steady turns from the straight trim
    (:func:`validation.study.steering_study` without the branch-point and codim-2 tests, which
    the map does not use), the cycle families of its steering Hopf points (computed by the
    study only when the branch has one), extra Newton starts at four steering angles × four
    speeds whose converged equilibria off the branch seed more branches (with the spec
    parameters this finds the "braked" branch at θ_l > 1.3 rad, not connected to the main one),
    the tyre loads of every branch point (one batched model call), and per cell the rule below.

    The rule. The speed mode is slow (thrust against drag: 10²–10³ s) and the lateral motion fast
    (seconds), so a run moves nearly vertically in the (θ_l, V) plane and does not cross the
    equilibrium curves there (the paper's claim). At θ_l the diagram gives the equilibrium speeds
    with their stability: *stable* (no unstable eigenvalue: holds the run), *saddle* (one real
    unstable eigenvalue, the speed mode: the separatrix between the basins above and below it,
    which a run cannot cross) and *unstable* (two or more: an oscillatory instability that
    throws the run off on its way; it does not hold it). Between two neighbouring equilibria the
    speed changes in one direction: towards a stable one, away from a saddle. So the direction
    at V_init is down above the fastest equilibrium (drag wins), up towards a stable neighbour
    or away from a saddle neighbour (the one above is tried first, then the one below), and,
    with only unstable neighbours, the sign of du/dt at the trimmed straight run at V_init with
    the steering applied (below the slowest equilibrium with no other information the thrust
    wins: up). The run then goes from V_init in that direction: a stable cycle whose speed band
    it enters, or the first stable equilibrium, is its attractor; a saddle blocks it; unstable
    equilibria are passed. Outcome without an attractor: ``ground-loop`` going up (the turn
    tightens with speed until it departs laterally before the blocking saddle) or going down
    through an unstable equilibrium (its oscillatory instability throws the run off), else
    ``stopped``. A cell whose V_init lies inside a stable cycle's band ends on the cycle.
    ``liftoff`` replaces the attractor when the attractor itself or an equilibrium passed on the
    way has a tyre load below the simulator's lift-off load (the steady turn is reached with a
    wheel in the air).

    Limits: the tyre loads of the transient right after the step are not in the diagram; the
    rule knows only the attractors the continuation found; below the speed floor of the study
    (0.5 m/s) the diagram is cut; where the three outcomes without an attractor alternate
    (chaotic spins that come to rest or not) the diagram does not say which one happens.

(b) **Brute-force map**: one reduced-model run per cell (``--method`` LSODA, rtol 1e-8: the
    fastest of the simulator's stiff integrators here, 1.3-3× less CPU than Radau with the same
    ends on the cells compared), each until it settles
    (steady or periodic over ``--window`` s, ``stop_when_settled``) or ``--t-end``, in a process
    pool over ``--jobs`` cores. A run is integrated in pieces of 100 s (at least the window
    + 40 s; a shorter remainder joins the piece before), each continued from the
    end of the one before, and ends after a piece in which |β| passed 90° (``ground-loop``: the
    aircraft spun; like a lift-off, which the simulator ends after 0.5 s, the motion has left the
    taxiing regime; the E2 ground loops at θ_l ≈ 0.33-0.4 rad repeat for 3000 s without
    settling, at ~230 s of CPU each). The stop floor of the runs is lowered from the
    simulator's 0.5 m/s to ``--stop-speed`` (0.05 m/s): at large θ_l a run from high speed can
    brake hard, dip below 0.5 m/s for a moment and be accelerated again by the thrust onto a
    slow branch (spec set: θ_l = 0.77 rad from 37 m/s dips to 0.08 m/s and settles on L4).
    A steady end is attributed to the stable equilibrium of the diagram at θ_l within
    2 % + 0.2 m/s of its speed (else ``steady-other``), a periodic end whose cycle spins
    (|β| > 90° on its last period: a repeating ground loop) is ``ground-loop``, any other
    periodic end whose mean speed lies in a stable cycle's band to that cycle (else
    ``periodic-other``). Periodic ends are recognised over a 150 s window (5.6 periods of the
    slowest, 27 s cycles) sampled every 0.02 s (the cycles' sharp speed minima need it for the
    periodic test's 1e-3 tolerance on the extremes); a run that did not settle by
    ``--t-end`` is attributed to a stable equilibrium when its whole last window lies within the
    same band of it (a slow speed mode, not settled to the classifier's 1e-5 tolerance), else it
    is ``transient``; a run ended
    by the simulator has its status as outcome (``liftoff``, ``stopped`` - ``ground-loop`` if it
    spun before it came to rest -, ``rollover``, ``diverged``; ``failed`` for a solver failure).

Cache: the runs are stored in ``benchmarks/results/bruteforce_<key>.json`` (key: a hash of the
parameter file's bytes, V0, the grid and the run settings; the reduced model's source hash is
recorded and checked) with the measured wall time, the number of processes and the machine
load; every 10 runs a ``.partial.json`` checkpoint is written (the cells are run in a fixed
shuffled order, so a stopped run leaves a sample of the whole grid). ``--reuse`` loads the
complete cache, else the checkpoint, instead of running (for work on the rule); the output then
says so and prints the recorded wall time instead of a speed-up line. Without ``--reuse`` every
run is fresh (and the cache is rewritten).

Grid: by default 40 steering angles (geometric in [0.001, 1.5] rad) x 39 initial speeds
(uniform in [5, 85] m/s, 2.1 m/s apart), which contains the issue's minimum 40 x 20 grid as
every other speed; the agreement on that sub-grid is printed too. The map's cost is fixed,
the brute force's grows with the cells.

Printed: both wall times with the load, their ratio, both maps as character grids, the
disagreements with the run's end, how the runs' cycles compare with the continuation's orbits
(period, speed extremes); last line ``speed-up: X, agreement: Y %``.
"""

from __future__ import annotations

import argparse
import datetime
import hashlib
import json
import math
import os
import platform
import sys
import time
from collections import Counter
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

import reduced_model
from continuation import Problem, continue_equilibria
from reduced_model import (
    FULL_STATES,
    REDUCED_STATES,
    AircraftParameters,
    GroundModel,
    SimulationLimits,
    SteerStep,
    classify,
    default_parameter_path,
    load_parameters,
    state_index,
    straight_run_initial_state,
)
from reduced_model.simulate import simulate
from validation.study import DEFAULT_BRANCH_SETTINGS, DEFAULT_CYCLE_SETTINGS, steering_study

RESULTS = Path(__file__).resolve().parent / "results"
"""Where the cached runs and summaries go."""

NONE = "none"
"""Final attractor of a cell whose outcome has no attractor."""
NO_ATTRACTOR = frozenset({"liftoff", "stopped", "ground-loop", "rollover", "diverged"})
"""Outcomes that leave the model's range without an attractor."""
UNDECIDED = frozenset({"transient", "failed"})
"""Brute-force outcomes that say nothing about the cell (not settled by t_end; solver failure)."""
_STATUS_OUTCOMES = frozenset({"liftoff", "stopped", "rollover", "diverged", "ground-loop"})
LIFTOFF_LOAD = SimulationLimits().liftoff_load
"""A tyre load below this [N] counts as off the ground (the simulator's threshold)."""
GROUND_LOOP_BETA = math.pi / 2
"""|β| beyond this [rad] after the step: the aircraft has spun (a ground loop)."""
CACHE_VERSION = 2


def final_attractor(outcome: str) -> str:
    """The final attractor of an outcome: its label, or :data:`NONE` without an attractor."""
    return NONE if outcome in NO_ATTRACTOR else outcome


# ---------------------------------------------------------------------------------------------
# (a) the continuation map
# ---------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Curve:
    """One computed equilibrium branch, cut at the speed floor.

    ``theta`` [rad], ``V`` [m/s], ``n_unstable`` (of the segment each point belongs to: the
    segment's interior count, robust next to special points), ``label`` (segment label per
    point), ``P_min`` [N] the smallest tyre load at each point.
    """

    theta: np.ndarray
    V: np.ndarray
    n_unstable: np.ndarray
    label: tuple[str, ...]
    P_min: np.ndarray
    X: np.ndarray | None = None
    """The branch's states (k, 12), when known (for :func:`_on_curves`)."""


@dataclass(frozen=True)
class Crossing:
    """An equilibrium at a given θ_l: speed [m/s], unstable count, label, smallest tyre load [N]."""

    V: float
    n_unstable: int
    label: str
    P_min: float

    @property
    def kind(self) -> str:
        """``stable``, ``saddle`` (one unstable eigenvalue) or ``unstable``."""
        return (
            "stable" if self.n_unstable == 0 else "saddle" if self.n_unstable == 1 else "unstable"
        )


@dataclass(frozen=True)
class CycleBand:
    """Stable orbits of one cycle family: θ_l [rad] and speed band [V_lo, V_hi] [m/s]."""

    label: str
    theta: np.ndarray
    V_lo: np.ndarray
    V_hi: np.ndarray
    period: np.ndarray | None = None
    """Periods of the orbits [s] (for comparing the runs' cycles; not used by the rule)."""

    def _interpolated(self, theta: float, arrays: Sequence[np.ndarray]) -> list[tuple[float, ...]]:
        """The ``arrays`` interpolated where the stable orbits pass θ_l = ``theta``."""
        return [tuple(float(arr[i] + a * (arr[i + 1] - arr[i])) for arr in arrays)
                for i, a in _crossings(self.theta, theta)]  # fmt: skip

    def orbit_at(self, theta: float) -> list[tuple[float, ...]]:
        """(V_lo, V_hi, period) of the stable orbits passing θ_l = ``theta`` (interpolated)."""
        if self.period is None:
            return []
        return self._interpolated(theta, (self.V_lo, self.V_hi, self.period))

    def at(self, theta: float) -> list[tuple[float, ...]]:
        """Speed bands (lo, hi) where the stable orbits pass θ_l = ``theta`` (interpolated)."""
        return self._interpolated(theta, (self.V_lo, self.V_hi))


def _crossings(th: np.ndarray, theta: float) -> list[tuple[int, float]]:
    """(i, a): the polyline th passes ``theta`` at th[i] + a (th[i+1] - th[i]), 0 <= a <= 1."""
    d = th - theta
    out = []
    for i in np.flatnonzero(d[:-1] * d[1:] <= 0.0):
        if d[i] == d[i + 1]:
            continue
        if d[i + 1] == 0.0 and i + 2 < th.size:
            continue  # counted once, as the start of the next piece
        out.append((int(i), float(d[i] / (d[i] - d[i + 1]))))
    return out


def _runs(flags: np.ndarray) -> list[np.ndarray]:
    """Index arrays of the maximal runs of consecutive True entries."""
    idx = np.flatnonzero(flags)
    if idx.size == 0:
        return []
    return np.split(idx, np.flatnonzero(np.diff(idx) > 1) + 1)


def _stable_runs(n_unstable: np.ndarray) -> list[np.ndarray]:
    """Index runs of stable orbits of a family (``n_unstable`` per orbit, -1 = untrusted).

    Orbits whose multipliers were not trusted (-1) between two stable ones are bridged, as in
    the study's figures: the stability of a family changes only at a bifurcation of the
    orbits, and an untrusted orbit says nothing. A run starts and ends at a trusted stable
    orbit and never contains a trusted unstable one.
    """
    runs = []
    for sel in _runs(n_unstable <= 0):
        stable = sel[n_unstable[sel] == 0]
        if stable.size:
            runs.append(np.arange(stable[0], stable[-1] + 1))
    return runs


@dataclass(frozen=True)
class Diagram:
    """The continuation side: equilibrium branches, stable cycle bands, description, cost."""

    curves: tuple[Curve, ...]
    cycles: tuple[CycleBand, ...]
    description: tuple[str, ...]
    wall_time: float
    V_floor: float

    def equilibria(self, theta: float) -> list[Crossing]:
        """All equilibria of the diagram at θ_l = ``theta``, by increasing speed."""
        out = []
        for c in self.curves:
            for i, a in _crossings(c.theta, theta):
                j = i if a <= 0.5 else i + 1  # the nearer point gives label and stability
                V = float(c.V[i] + a * (c.V[i + 1] - c.V[i]))
                P = float(min(c.P_min[i], c.P_min[i + 1]))
                out.append(Crossing(V, int(c.n_unstable[j]), c.label[j], P))
        return sorted(out, key=lambda e: e.V)

    def stable_labels(self) -> list[str]:
        """Labels of the stable objects, in diagram order."""
        labs = []
        for c in self.curves:
            for lab, n in zip(c.label, c.n_unstable, strict=True):
                if n == 0 and lab not in labs:
                    labs.append(lab)
        return labs + [b.label for b in self.cycles]


def _curve(theta, V, counts, special_idx, labels_prefix, P_min, segments=None, X=None) -> Curve:
    """A :class:`Curve` from branch arrays; segments between the special points' indices (the
    study's segments when given: (start, stop, label, n_unstable)); ``X`` the states."""
    k = theta.size
    if segments is None:
        cuts = sorted({i + 1 for i in special_idx if 0 < i + 1 < k})
        bounds = [0, *cuts, k]
        segments = []
        for j in range(len(bounds) - 1):
            a, b = bounds[j], bounds[j + 1]
            seg = counts[a:b]
            core = seg[2:-2] if seg.size >= 7 else seg[1:-1] if seg.size >= 3 else seg
            vals, freq = np.unique(core, return_counts=True)
            segments.append((a, b, f"{labels_prefix}.{j + 1}", int(vals[np.argmax(freq)])))
    nu = np.empty(k, dtype=int)
    lab = [""] * k
    for a, b, name, n in segments:
        nu[a:b] = n
        lab[a:b] = [name] * (b - a)
    return Curve(theta, V, nu, tuple(lab), P_min, None if X is None else np.asarray(X))


def _min_load(model: GroundModel, X: np.ndarray) -> np.ndarray:
    """Smallest of the three tyre loads [N] at each state (one batched call; the loads do not
    depend on the steering angle)."""
    if X.shape[0] == 0:
        return np.empty(0)
    o = model.outputs(X, ("P_n", "P_ml", "P_mr"))
    return np.minimum(np.minimum(o["P_n"], o["P_ml"]), o["P_mr"])


def _on_curves(model: GroundModel, theta: float, V: float, curves: Sequence[Curve]) -> bool:
    """True when the equilibrium of speed ``V`` [m/s] at θ_l lies on one of the curves.

    Between two branch points the speed is interpolated linearly, which on the map's coarse
    branch (points up to 0.5 m/s apart) is off by more than the equilibria's own accuracy. So a
    crossing within 5 % of ``V`` is made exact first: Newton at θ_l from the linearly
    interpolated branch state, and the equilibrium counts as on the branch when the speeds
    agree to 1e-6 relative. Curves without states are compared on the interpolated speed to
    1e-4 relative.
    """
    for c in curves:
        for i, a in _crossings(c.theta, theta):
            V_c = c.V[i] + a * (c.V[i + 1] - c.V[i])
            if c.X is None:
                if abs(V_c - V) <= 1e-4 * max(V, 1.0):
                    return True
                continue
            if abs(V_c - V) > 0.05 * max(V, 1.0):
                continue
            eq = model.equilibrium(c.X[i] + a * (c.X[i + 1] - c.X[i]), steer_angle=float(theta))
            if eq.converged and abs(math.hypot(eq.x[0], eq.x[1]) - V) <= 1e-6 * max(V, 1.0):
                return True
    return False


MAP_BRANCH_SETTINGS = DEFAULT_BRANCH_SETTINGS.replace(
    ds_max=0.5, detect_branch_points=False, detect_codim2=False
)
"""The study's step control with a 10x larger largest step and without the branch-point test
(a bordered determinant at every point) and the codim-2 tests: the map needs the stability and
the LP/HB points only. On F4 the five LP/HB points agree with the study's ds_max = 0.05 to
1e-9 rad and 1e-6 m/s and the six segments are the same, with 316 instead of 2017 points
(measured for ds_max 0.05, 0.2, 0.5, 1, 2; 0.27 s instead of 1.2 s); between points the map
interpolates the speed linearly (points at most ~0.5 m/s of speed apart)."""


DEFAULT_GRID = (40, 39)
"""Default grid: 40 steering angles x 39 initial speeds (2.1 m/s apart). It contains the
issue's minimum grid 40 x 20 (every other speed), whose agreement is printed as well. The
continuation map's cost does not depend on the grid, the brute force's grows with its cells:
on F4 the brute force takes ~200 times the map on 40 x 39 and ~120 times on 40 x 20 (session 4,
see docs/performance.md)."""

MAP_CYCLE_NTST = 40
"""Mesh intervals of the map's cycle families. With the engine's step control since session 3,
40 intervals pass F4's relaxation orbits (they failed at θ 0.5385 before) and cost ~0.65 of 60
per family (degree 4: 152 orbits in 11.6 s against 142 in 17.4 s, quiet machine, session 3);
with degree 4 the stable band at the grid columns agrees with 60 intervals to 4e-4 m/s in speed
and 1e-3 s in period (θ 0.4869:
V 2.2611-6.9603 against 2.2615-6.9603 m/s; θ 0.4037: 1.0625-7.7318 against 1.0566-7.7319 with
120 intervals). The map needs the band to ~0.05 m/s."""

MAP_CYCLE_NCOL = 3
"""Collocation points per mesh interval of the map's cycle families (the study uses 4). On
F4's family 40 intervals of degree 3 (120 collocation points instead of 160) reach the same
end (θ 0.3619 against 0.3613) in 133 orbits instead of 152, at ~0.6 of the cost, with the
stable band at the grid columns within 5e-3 m/s and 3e-3 s of degree 4 (θ 0.4037: V
1.0570-7.7320 m/s, T 24.266 s against 1.0621-7.7321 m/s, 24.268 s; 60 x 3 gives 1.0564, 120
x 4 1.0566); 30 intervals of degree 3 no longer pass (300 orbits to θ 0.374, measured
2026-12-15). The map needs the band to ~0.05 m/s."""

MAP_CYCLE_ORBITS = 300
"""Orbit cap of the map's cycle families: the whole family, to where the study's period bound
(3 Hopf periods) ends it (F4: HB1 at θ_l 0.578 rad to 0.361 rad, T = 25.7 s, ~110-140 orbits
with the study's step control); the study itself stops at 110."""


def continuation_diagram(
    params: AircraftParameters,
    V0: float,
    seed_thetas: Sequence[float],
    seed_speeds: Sequence[float],
    cycle_orbits: int = MAP_CYCLE_ORBITS,
    ntst: int = MAP_CYCLE_NTST,
    ncol: int = MAP_CYCLE_NCOL,
) -> Diagram:
    """The diagram the map needs, computed from scratch.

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
        Maximum number of orbits of each cycle family (default :data:`MAP_CYCLE_ORBITS`).
    ntst : int
        Collocation mesh intervals of the cycles (default :data:`MAP_CYCLE_NTST`; the study
        uses :data:`~validation.study.DEFAULT_CYCLE_NTST`).
    ncol : int
        Collocation points per mesh interval (default :data:`MAP_CYCLE_NCOL`; the study
        uses 4).
    """
    t0 = time.perf_counter()
    study = steering_study(
        params,
        V0=V0,
        settings=MAP_BRANCH_SETTINGS,
        cycle_settings=DEFAULT_CYCLE_SETTINGS.replace(max_steps=cycle_orbits),
        ntst=ntst,
        ncol=ncol,
    )
    desc = [f"{st.name}: {st.status}, {st.wall_time:.2f} s, {st.message}" for st in study.stages]
    p = params.replace(V0=float(V0)) if params.V0 != V0 else params
    model = GroundModel(p)
    segs = [(s.start, s.stop, s.label, s.n_unstable) for s in study.segments]
    main = _curve(np.asarray(study.theta), np.asarray(study.V), np.asarray(study.n_unstable),
                  [], "L", _min_load(model, np.asarray(study.x)), segs, X=study.x)  # fmt: skip
    curves = [main]
    for s in study.segments:
        P = main.P_min[s.start : s.stop]
        desc.append(f"segment {s.label}: {'stable' if s.stable else f'{s.n_unstable} unstable'}, "
                    f"theta {s.theta_range[0]:.5g}..{s.theta_range[1]:.5g} rad, V "
                    f"{s.V_range[0]:.4g}..{s.V_range[1]:.4g} m/s, smallest tyre load "
                    f"{P.min():.4g} N")  # fmt: skip
    bands = []
    for fam in study.cycles:
        runs = _stable_runs(np.asarray(fam.n_unstable, dtype=int))
        for k, sel in enumerate(runs):
            tag = f"cycle {fam.hopf_label}" + ("" if len(runs) == 1 else f".{k + 1}")
            bands.append(CycleBand(tag, fam.theta[sel], fam.V_min[sel], fam.V_max[sel],
                                   fam.period[sel]))  # fmt: skip
            desc.append(f"stable orbits {tag}: theta {fam.theta[sel].min():.6g}.."
                        f"{fam.theta[sel].max():.6g} rad, V {fam.V_min[sel].min():.4g}.."
                        f"{fam.V_max[sel].max():.4g} m/s")  # fmt: skip

    # extra starts
    vf = model.vector_field(free=("steer_angle",))
    bounds = [(-math.inf, math.inf)] * len(REDUCED_STATES)
    bounds[state_index("u")] = (0.1 * study.V_floor, math.inf)
    n_extra = 0
    for th in seed_thetas:
        for Vs in seed_speeds:
            eq = model.equilibrium(model.trim_straight(float(Vs)).x, steer_angle=float(th))
            if not eq.converged:
                continue
            V_eq = float(math.hypot(eq.x[0], eq.x[1]))
            if V_eq < study.V_floor or _on_curves(model, float(th), V_eq, curves):
                continue
            prob = Problem(vf.f, eq.x, np.array([float(th)]), jac=vf.jac, dfdp=vf.dfdp,
                           names=vf.names)  # fmt: skip
            br = continue_equilibria(
                prob, 0, (0.0, math.pi / 2), MAP_BRANCH_SETTINGS, state_bounds=bounds
            )
            n_extra += 1
            X = np.asarray(br.x)
            Vb = np.hypot(X[:, 0], X[:, 1])
            tag = f"B{n_extra + 1}"
            sp_idx = [sp.index for sp in br.special_points if sp.kind in ("LP", "HB")]
            # points below the floor get θ = NaN: no crossing is found through them
            thb = np.where(Vb >= study.V_floor, np.asarray(br.param_values, dtype=float), np.nan)
            c = _curve(thb, Vb, np.asarray(br.n_unstable), sp_idx, tag, _min_load(model, X),
                       X=X)  # fmt: skip
            curves.append(c)
            sps = ", ".join(f"{sp.kind} at theta {sp.p[0]:.6g}" for sp in br.special_points
                            if sp.kind in ("LP", "HB"))  # fmt: skip
            desc.append(
                f"extra branch {tag} from Newton at theta {th:.4g} rad (guess: straight trim at "
                f"{Vs:.3g} m/s), V = {V_eq:.4g} m/s: {len(br)} points, {br.status.name}; {sps}"
            )
    return Diagram(tuple(curves), tuple(bands), tuple(desc), time.perf_counter() - t0,
                   study.V_floor)  # fmt: skip


def direction(eqs: Sequence[Crossing], V_init: float, du_dt: Callable[[], float]) -> float:
    """Sign of the speed change at ``V_init`` (+1 up, -1 down) from the equilibria at this θ.

    Above the fastest: down. Otherwise towards a stable neighbour and away from a saddle one
    (above first, then below). With only unstable neighbours: ``du_dt()`` (the initial speed
    change), except below the slowest equilibrium, where the thrust wins (up).
    """
    above = [e for e in eqs if e.V > V_init]
    below = [e for e in eqs if e.V <= V_init]
    if eqs and not above:
        return -1.0
    for e, towards in ((above[0] if above else None, 1.0), (below[-1] if below else None, -1.0)):
        if e is None:
            continue
        if e.kind == "stable":
            return towards
        if e.kind == "saddle":
            return -towards
    if eqs and not below:
        return 1.0
    return 1.0 if du_dt() >= 0.0 else -1.0


def predict(
    diagram: Diagram, theta: float, V_init: float, du_dt: Callable[[], float]
) -> tuple[str, str]:
    """The continuation map's outcome of one cell and the reason (the rule of the docstring).

    ``du_dt()`` gives the initial speed change [m/s²]; it is called only when the equilibria
    at this θ do not fix the direction.
    """
    bands = [(lo, hi, b.label) for b in diagram.cycles for lo, hi in b.at(theta) if lo < hi]
    for lo, hi, lab in bands:
        if lo <= V_init <= hi:
            return lab, "inside the stable cycle's speed band"
    eqs = diagram.equilibria(theta)
    sgn = direction(eqs, V_init, du_dt)
    # objects met on the way, in order: equilibria and cycle bands (entered at their near edge)
    if sgn > 0:
        seq = [(e.V, e) for e in eqs if e.V > V_init] + [(lo, lab) for lo, _, lab in bands
                                                         if lo > V_init]  # fmt: skip
        seq.sort(key=lambda s: s[0])
    else:
        seq = [(e.V, e) for e in eqs if e.V <= V_init] + [(hi, lab) for _, hi, lab in bands
                                                          if hi < V_init]  # fmt: skip
        seq.sort(key=lambda s: -s[0])
    way = "up" if sgn > 0 else "down"
    low_load = None
    passed = None  # the first unstable (oscillatory) equilibrium passed on the way
    for _, obj in seq:
        if isinstance(obj, str):
            return (obj, f"{way} to the stable cycle band") if low_load is None else low_load
        if obj.P_min < LIFTOFF_LOAD and low_load is None:
            low_load = ("liftoff", f"{way}: {obj.label} at {obj.V:.3g} m/s has a tyre load "
                                   f"{obj.P_min:.3g} N")  # fmt: skip
        if obj.kind == "stable":
            return (obj.label, f"{way} to {obj.label} at {obj.V:.4g} m/s") if low_load is None \
                else low_load  # fmt: skip
        if obj.kind == "saddle":
            return "ground-loop" if sgn > 0 or passed else "stopped", \
                f"{way}: blocked by the saddle {obj.label} at {obj.V:.4g} m/s"  # fmt: skip
        passed = passed or obj
    if low_load is not None:
        return low_load
    if sgn > 0:
        return "ground-loop", "up: no stable object above"
    if passed is not None:
        return "ground-loop", (f"down: no stable object above the floor; passes the unstable "
                               f"{passed.label} at {passed.V:.4g} m/s")  # fmt: skip
    return "stopped", "down: no stable object above the floor"


def initial_speed_change(model: GroundModel, theta: float, V_init: float) -> float:
    """du/dt [m/s²] at the straight-run trim at ``V_init`` just after the step to θ_l."""
    return float(model.rhs(model.trim_straight(V_init).x, steer_angle=theta)[0])


def continuation_map(
    params: AircraftParameters,
    V0: float,
    thetas: np.ndarray,
    V_inits: np.ndarray,
    cycle_orbits: int = MAP_CYCLE_ORBITS,
    ntst: int = MAP_CYCLE_NTST,
    ncol: int = MAP_CYCLE_NCOL,
) -> tuple[Diagram, dict[tuple[int, int], tuple[str, str]], int]:
    """The diagram and the predicted (outcome, reason) of every cell; also the number of
    right-hand-side evaluations the rule needed."""
    seeds_th = np.unique(np.geomspace(thetas[0], thetas[-1], min(4, thetas.size)))
    seeds_V = np.linspace(V_inits[0], V_inits[-1], min(4, V_inits.size))
    diagram = continuation_diagram(params, V0, seeds_th, seeds_V, cycle_orbits, ntst, ncol)
    model = GroundModel(params.replace(V0=V0) if params.V0 != V0 else params)
    n_rhs = 0

    def du_dt_of(th: float, V: float) -> Callable[[], float]:
        def f() -> float:
            nonlocal n_rhs
            n_rhs += 1
            return initial_speed_change(model, th, V)

        return f

    cells = {
        (i, j): predict(diagram, float(thetas[i]), float(V_inits[j]),
                        du_dt_of(float(thetas[i]), float(V_inits[j])))
        for i in range(thetas.size) for j in range(V_inits.size)
    }  # fmt: skip
    return diagram, cells, n_rhs


# ---------------------------------------------------------------------------------------------
# (b) the brute-force map
# ---------------------------------------------------------------------------------------------
PIECE = 100.0
"""Length [s] of the pieces a run is integrated in; between pieces it is checked for a ground
loop. The settled test sees only the samples of its own piece, so a piece is at least the settle
window + 40 s long (:func:`run_cell`)."""


def _state_at_end(ts: Any) -> np.ndarray:
    """The full 15-state vector at the last sample of a run (to continue it)."""
    names = {"Z_g": "Z", "X_g": "X", "Y_g": "Y"}
    return np.array([ts.final(names.get(n, n)) for n in FULL_STATES])


def run_cell(job: tuple[Any, ...]) -> dict[str, Any]:
    """One time run (process-pool worker): plain data of how it ended.

    ``job = (params, V0, theta, V_init, t_end, window, t_step, stop_speed, method, dt)``
    (``dt`` the sample period [s]). The run is integrated in pieces of :data:`PIECE` seconds
    (at least the settle window + 40 s; a remainder shorter than that is added to the piece
    before it, so every piece holds a whole window to classify), each
    continued from the last state of the one before; it ends when the simulator ends a piece
    (settled, or a failure status), at
    ``t_end``, or with the status ``ground-loop`` after a piece in which |β| exceeded
    :data:`GROUND_LOOP_BETA` (the aircraft spun: like a lift-off, the motion has left the
    taxiing regime the map is about).
    """
    params, V0, theta, V_init, t_end, window, t_step, stop_speed, method, dt = job
    t0 = time.perf_counter()
    model = GroundModel(params.replace(V0=V0) if params.V0 != V0 else params)
    x = straight_run_initial_state(model, V_init)
    steer = SteerStep(theta, t_step)
    limits = SimulationLimits(stop_speed=stop_speed)
    t_a, beta_max, V_min, status = 0.0, 0.0, math.inf, None
    piece = max(PIECE, window + 40.0)
    while True:
        t_b = t_a + piece
        if t_b > t_end - piece:
            t_b = t_end
        ts = simulate(model, x, t_b, steer, t_start=t_a, method=method, sample_period=dt,
                      limits=limits, stop_when_settled=True, settle_window=window)  # fmt: skip
        after = ts.t >= t_step
        if after.any():
            beta_max = max(beta_max, float(np.abs(ts.channel("beta")[after]).max()))
            V_min = min(V_min, float(ts.channel("V")[after].min()))
        if not ts.success or ts.metadata.get("stopped_settled") or ts.t[-1] >= t_end:
            break
        if beta_max > GROUND_LOOP_BETA:
            status = "ground-loop"
            break
        t_a, x = float(ts.t[-1]), _state_at_end(ts)
    out = {
        "theta": float(theta),
        "V_init": float(V_init),
        "status": status or ts.status.label,
        "t_final": float(ts.t[-1]),
        "V_final": float(ts.final("V")),
        "beta_max": beta_max,
        "V_min": V_min,
    }
    if status is not None:
        msg = f"|beta| reached {beta_max:.3g} rad by t = {ts.t[-1]:.4g} s"
        out.update(kind="transient", V_mean=math.nan, message=msg)
    elif ts.success:
        # the piece's data after the step, less the last sample (classify drops it)
        span = ts.t[-1] - max(t_a, t_step) - 2.0 * dt
        oc = classify(ts, window=min(window, max(span, 1e-3)))
        out.update(kind=str(oc.kind), V_mean=float(oc.mean.get("V", math.nan)),
                   V_spread=float(oc.spread.get("V", math.nan)), message=oc.message,
                   period=float(oc.period), V_lo=float(oc.minimum.get("V", math.nan)),
                   V_hi=float(oc.maximum.get("V", math.nan)),
                   beta_lo=float(oc.minimum.get("beta", math.nan)),
                   beta_hi=float(oc.maximum.get("beta", math.nan)))  # fmt: skip
    else:
        out.update(kind="failed", V_mean=math.nan, message=ts.message)
    out["wall_time"] = time.perf_counter() - t0
    return out


def brute_outcome(diagram: Diagram, run: dict[str, Any]) -> str:
    """The brute-force map's outcome of one run (see the module docstring)."""
    if run["status"] == "stopped" and run.get("beta_max", 0.0) > GROUND_LOOP_BETA:
        return "ground-loop"  # it spun, then came to rest
    if run["status"] != "completed":
        return run["status"] if run["status"] in _STATUS_OUTCOMES else "failed"
    theta = run["theta"]
    if run["kind"] == "steady":
        V = run["V_final"]
        near = [(abs(e.V - V), e.label) for e in diagram.equilibria(theta) if e.kind == "stable"]
        near = [n for n in near if n[0] <= 0.02 * V + 0.2]
        return min(near)[1] if near else "steady-other"
    if run["kind"] == "periodic":
        # a cycle that itself spins (|β| > 90° on its last period) is a repeating ground loop
        # (spin, near rest, accelerate again: F4 at θ_l = 0.131 rad, period 42 s), not a
        # taxiing attractor; a transient spin before a taxiing cycle does not count
        beta_cycle = max(abs(run.get("beta_lo", 0.0)), abs(run.get("beta_hi", 0.0)))
        if beta_cycle > GROUND_LOOP_BETA:
            return "ground-loop"
        V = run["V_mean"]
        for b in diagram.cycles:
            if any(lo - 0.2 <= V <= hi + 0.2 for lo, hi in b.at(theta)):
                return b.label
        return "periodic-other"
    if run.get("beta_max", 0.0) > GROUND_LOOP_BETA:
        return "ground-loop"
    # not settled to the classifier's 1e-5 tolerance by t_end, but ending (over the whole last
    # window) within the attribution band of a stable equilibrium: the slow speed mode on L6 of
    # E2 takes longer than 3000 s to settle that far
    V, spread = run["V_final"], run.get("V_spread", 0.0)
    near = [(abs(e.V - V), e.label) for e in diagram.equilibria(theta) if e.kind == "stable"]
    near = [n for n in near if n[0] + spread <= 0.02 * V + 0.2]
    return min(near)[1] if near else "transient"


# ---------------------------------------------------------------------------------------------
# cache
# ---------------------------------------------------------------------------------------------
def _model_source_hash() -> str:
    """Hash of the reduced model's source files (recorded with the runs, checked on reuse)."""
    h = hashlib.sha256()
    root = Path(reduced_model.__file__).parent
    for f in sorted(root.glob("*.py")) + sorted(root.glob("*.toml")):
        h.update(f.name.encode())
        h.update(f.read_bytes())
    return h.hexdigest()[:16]


def cache_key(param_bytes: bytes, V0: float, thetas, V_inits, settings: dict[str, float]) -> str:
    """Key of a set of runs: the parameter file's bytes, V0, the grid and the run settings."""
    h = hashlib.sha256(param_bytes)
    h.update(json.dumps({"V0": V0, "thetas": [float(t) for t in thetas],
                         "V_inits": [float(v) for v in V_inits], **settings,
                         "version": CACHE_VERSION}, sort_keys=True).encode())  # fmt: skip
    return h.hexdigest()[:16]


def _load() -> str:
    return "load average " + " ".join(f"{x:.2f}" for x in os.getloadavg())


def brute_force(
    params: AircraftParameters,
    V0: float,
    thetas: np.ndarray,
    V_inits: np.ndarray,
    settings: dict[str, float],
    jobs: int,
    progress: bool,
    checkpoint: Callable[[dict[tuple[int, int], dict[str, Any]], float], None] | None = None,
) -> tuple[dict[tuple[int, int], dict[str, Any]], float]:
    """All runs of the grid in a process pool; the runs by cell and the wall time [s].

    The cells are submitted in a fixed shuffled order, so that a run stopped part-way has done a
    sample of the whole grid (and the pool is not held up by one expensive region at the end);
    ``checkpoint(runs_so_far, elapsed)`` is called after every 10th finished run.
    """
    cells = [(i, j) for i in range(thetas.size) for j in range(V_inits.size)]
    order = np.random.default_rng(20261215).permutation(len(cells))
    runs: dict[tuple[int, int], dict[str, Any]] = {}
    t0 = time.perf_counter()
    with ProcessPoolExecutor(max_workers=max(1, jobs)) as pool:
        futures = {}
        for k in order:
            i, j = cells[k]
            job = (params, V0, float(thetas[i]), float(V_inits[j]), settings["t_end"],
                   settings["window"], settings["t_step"], settings["stop_speed"],
                   settings["method"], settings["sample_period"])  # fmt: skip
            futures[pool.submit(run_cell, job)] = (i, j)
        for n, fut in enumerate(as_completed(futures), start=1):
            r = runs[futures[fut]] = fut.result()
            if progress:
                print(f"  run {n}/{len(cells)} theta {r['theta']:.4g} V_init "
                      f"{r['V_init']:.4g}: {r['status']} {r['kind']} t {r['t_final']:.5g} "
                      f"V {r['V_final']:.5g} |beta|max {r['beta_max']:.3g} "
                      f"({r['wall_time']:.1f} s; {time.perf_counter() - t0:.0f} s, {_load()})",
                      file=sys.stderr, flush=True)  # fmt: skip
            if checkpoint is not None and n % 10 == 0 and n < len(cells):
                checkpoint(runs, time.perf_counter() - t0)
    return runs, time.perf_counter() - t0


# ---------------------------------------------------------------------------------------------
def _grid_text(thetas, V_inits, classes: dict[tuple[int, int], str], legend: dict[str, str]):
    lines = []
    for j in range(len(V_inits) - 1, -1, -1):
        row = "".join(legend[classes[i, j]] for i in range(len(thetas)))
        lines.append(f"  V_init {V_inits[j]:6.2f} |{row}|")
    lines.append(f"  theta {thetas[0]:.3g} .. {thetas[-1]:.3g} rad (geometric) ->")
    return lines


def _parse_grid(text: str) -> tuple[int, int]:
    try:
        a, b = (int(s) for s in text.lower().split("x"))
    except ValueError as exc:
        raise argparse.ArgumentTypeError(f"--grid must be N_THETAxN_V, got {text!r}") from exc
    if a < 1 or b < 1:
        raise argparse.ArgumentTypeError(f"--grid sizes must be >= 1, got {text!r}")
    return a, b


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--params", default=None,
                    help="parameter TOML file (default: the shipped default set)")  # fmt: skip
    ap.add_argument("--v0", type=float, default=77.0, help="thrust-trim speed V0 [m/s]")
    ap.add_argument("--grid", type=_parse_grid, default=DEFAULT_GRID,
                    help="N_THETAxN_V cells (default 40x39)")  # fmt: skip
    ap.add_argument("--theta-min", type=float, default=1e-3, help="[rad]")
    ap.add_argument("--theta-max", type=float, default=1.5, help="[rad]")
    ap.add_argument("--v-min", type=float, default=5.0, help="[m/s]")
    ap.add_argument("--v-max", type=float, default=85.0, help="[m/s]")
    ap.add_argument("--t-end", type=float, default=3000.0, help="longest run [s]")
    ap.add_argument("--stop-speed", type=float, default=0.05,
                    help="a run ends as 'stopped' below this speed [m/s]")  # fmt: skip
    ap.add_argument("--window", type=float, default=150.0,
                    help="settle window [s] (5.6 periods of the slowest cycle, 27 s)")  # fmt: skip
    ap.add_argument("--sample-period", type=float, default=0.02,
                    help="sample period of the runs [s] (the periodic test compares sampled "
                         "extremes: 0.1 s misses the sharp speed minima of the relaxation cycles "
                         "by more than its 1e-3 tolerance)")  # fmt: skip
    ap.add_argument("--method", default="LSODA", choices=("LSODA", "Radau", "BDF"),
                    help="stiff integrator of the runs")  # fmt: skip
    ap.add_argument("--t-step", type=float, default=1.0, help="time of the steering step [s]")
    ap.add_argument("--jobs", type=int, default=os.cpu_count() or 1,
                    help="processes of the brute-force pool")  # fmt: skip
    ap.add_argument("--orbits", type=int, default=MAP_CYCLE_ORBITS,
                    help="maximum orbits per cycle family")  # fmt: skip
    ap.add_argument("--ntst", type=int, default=MAP_CYCLE_NTST,
                    help="mesh intervals of the cycles")  # fmt: skip
    ap.add_argument("--ncol", type=int, default=MAP_CYCLE_NCOL,
                    help="collocation points per mesh interval of the cycles")  # fmt: skip
    ap.add_argument(
        "--reuse",
        action="store_true",
        help="load the brute-force runs from the cache instead of running them",
    )
    ap.add_argument("--cache-dir", type=Path, default=RESULTS)
    ap.add_argument("--no-cache", action="store_true", help="do not write the cache")
    ap.add_argument("--summary", type=Path, default=None, help="write a JSON summary here")
    ap.add_argument("--progress", action="store_true", help="one line per run on stderr")
    args = ap.parse_args(argv)
    n_theta, n_v = args.grid
    if not 0 < args.theta_min <= args.theta_max <= math.pi / 2:
        ap.error("need 0 < theta-min <= theta-max <= pi/2")
    if args.jobs < 1:
        ap.error(f"--jobs must be >= 1, got {args.jobs}")
    param_path = Path(args.params) if args.params else default_parameter_path()
    params = load_parameters(param_path)
    V0 = float(args.v0)
    thetas = np.geomspace(args.theta_min, args.theta_max, n_theta)
    V_inits = np.linspace(args.v_min, args.v_max, n_v)
    cells = [(i, j) for i in range(n_theta) for j in range(n_v)]
    settings = {"t_end": args.t_end, "window": args.window, "t_step": args.t_step,
                "stop_speed": args.stop_speed, "method": args.method,
                "sample_period": args.sample_period}  # fmt: skip
    key = cache_key(param_path.read_bytes(), V0, thetas, V_inits, settings)
    cache = args.cache_dir / f"bruteforce_{key}.json"
    src = _model_source_hash()
    print(f"stability map at V0 = {V0:g} m/s: {n_theta} steering angles x {n_v} initial speeds "
          f"= {len(cells)} cells; parameters: {param_path}")  # fmt: skip
    print(f"machine: {platform.node()}, {os.cpu_count()} cores, {_load()}, "
          f"{datetime.datetime.now(datetime.UTC):%Y-%m-%d %H:%M} UTC")  # fmt: skip

    # warm the compiled kernels outside both timings (each pool worker loads them itself)
    GroundModel(params.replace(V0=V0)).trim_straight()

    # (a) continuation
    load_a0 = os.getloadavg()[0]
    t0 = time.perf_counter()
    diagram, cont_r, n_rhs = continuation_map(
        params, V0, thetas, V_inits, args.orbits, args.ntst, args.ncol
    )
    t_cont = time.perf_counter() - t0
    load_a = (load_a0, os.getloadavg()[0])
    cont = {c: v[0] for c, v in cont_r.items()}
    print(f"\n(a) continuation map: {t_cont:.2f} s (diagram {diagram.wall_time:.2f} s, rule "
          f"{t_cont - diagram.wall_time:.2f} s with {n_rhs} right-hand-side evaluations; "
          f"load average {load_a[0]:.2f} -> {load_a[1]:.2f})")  # fmt: skip
    for line in diagram.description:
        print(f"  {line}")

    # (b) brute force
    def cache_data(runs_done: dict, wall: float, load: Sequence[float]) -> dict[str, Any]:
        return {"version": CACHE_VERSION, "key": key, "params": str(param_path),
                "model_source": src, "V0": V0, "thetas": thetas.tolist(),
                "V_inits": V_inits.tolist(), "settings": settings, "jobs": args.jobs,
                "wall_time": wall, "load": list(load), "host": platform.node(),
                "date": f"{datetime.datetime.now(datetime.UTC):%Y-%m-%d %H:%M} UTC",
                "n_cells": len(cells), "complete": len(runs_done) == len(cells),
                "runs": [{"i": i, "j": j, **runs_done[i, j]} for i, j in cells
                         if (i, j) in runs_done]}  # fmt: skip

    partial = cache.with_suffix(".partial.json")
    reused = None
    if args.reuse:
        for f in (cache, partial):
            if f.exists():
                reused, cache = json.loads(f.read_text()), f
                break
        else:
            print(f"\n--reuse: no cache {cache.name}; running the grid")
    if reused is not None:
        runs = {(r["i"], r["j"]): r for r in reused["runs"]}
        t_brute = float(reused["wall_time"])
        load_b = tuple(reused["load"])
        note = (f"REUSED from {cache.name} (measured {reused['date']} on {reused['jobs']} "
                f"processes, load average {load_b[0]:.2f} -> {load_b[1]:.2f})")  # fmt: skip
        if not reused.get("complete", True):
            note += f"; PARTIAL: {len(runs)} of {len(cells)} cells (a run stopped part-way)"
        if reused.get("model_source") != src:
            note += "; WARNING: the reduced model's source changed since"
    else:
        load_b0 = os.getloadavg()[0]

        def checkpoint(done: dict, wall: float) -> None:
            if not args.no_cache:
                partial.write_text(
                    json.dumps(cache_data(done, wall, (load_b0, os.getloadavg()[0])))
                )

        if not args.no_cache:
            args.cache_dir.mkdir(parents=True, exist_ok=True)
        runs, t_brute = brute_force(params, V0, thetas, V_inits, settings, args.jobs,
                                    args.progress, checkpoint)  # fmt: skip
        load_b = (load_b0, os.getloadavg()[0])
        note = (f"{len(cells)} fresh runs on {args.jobs} processes, load average "
                f"{load_b[0]:.2f} -> {load_b[1]:.2f}")  # fmt: skip
        if not args.no_cache:
            cache.write_text(json.dumps(cache_data(runs, t_brute, load_b)))
            partial.unlink(missing_ok=True)
    done = [c for c in cells if c in runs]
    brute = {c: brute_outcome(diagram, runs[c]) for c in done}
    ends = Counter(r["status"] if r["status"] != "completed" else r["kind"]
                   for r in runs.values())  # fmt: skip
    print(f"\n(b) brute-force map: {t_brute:.2f} s ({note}; t_end {args.t_end:g} s, settle "
          f"window {args.window:g} s, samples every {args.sample_period:g} s, stop speed "
          f"{args.stop_speed:g} m/s, {args.method}); "
          "run ends: "
          + ", ".join(f"{k} {v}" for k, v in sorted(ends.items())))  # fmt: skip
    sims = sorted(r["t_final"] for r in runs.values())
    walls = sorted(r["wall_time"] for r in runs.values())
    print(f"  simulated time per run: median {sims[len(sims) // 2]:.0f} s, max {sims[-1]:.0f} s; "
          f"wall time per run: median {walls[len(walls) // 2]:.1f} s, max {walls[-1]:.1f} s, "
          f"sum {sum(walls):.0f} s; cache {cache}")  # fmt: skip

    # maps and agreement (over the cells with a run: all of them unless a partial cache is reused)
    labels = sorted(set(cont.values()) | set(brute.values()))
    symbols = iter("ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789")
    fixed = {"stopped": ".", "liftoff": "^", "ground-loop": "@", "transient": "?",
             "rollover": "r", "diverged": "d", "failed": "!", "(not run)": " "}  # fmt: skip
    legend = {lab: fixed.get(lab) or next(symbols) for lab in labels}
    print("\nlegend: " + ", ".join(f"{s} = {lab}" for lab, s in legend.items()))
    print("continuation map (outcomes):")
    print("\n".join(_grid_text(thetas, V_inits, cont, legend)))
    print("brute-force map (outcomes):")
    legend["(not run)"] = " "
    shown = {c: brute.get(c, "(not run)") for c in cells}
    print("\n".join(_grid_text(thetas, V_inits, shown, legend)))

    fa = {c: final_attractor(cont[c]) == final_attractor(brute[c]) for c in done}
    fo = {c: cont[c] == brute[c] for c in done}
    pct = 100.0 * sum(fa.values()) / len(done)
    pct_out = 100.0 * sum(fo.values()) / len(done)
    bad = [c for c in done if not fa[c]]
    print(f"\ndisagreements on the final attractor ({len(bad)}):")
    for i, j in bad:
        r = runs[i, j]
        print(f"  theta {thetas[i]:.5g} rad, V_init {V_inits[j]:.4g} m/s: continuation "
              f"{cont[i, j]} ({cont_r[i, j][1]}); time run {brute[i, j]} ({r['status']} "
              f"{r['kind']}, t = {r['t_final']:.4g} s, V = {r['V_final']:.4g} m/s, min V "
              f"{r['V_min']:.3g} m/s, max |beta| {r['beta_max']:.3g} rad)")  # fmt: skip
    pairs = Counter((cont[c], brute[c]) for c in done if fa[c] and not fo[c])
    print(f"same final attractor, other outcome ({sum(pairs.values())} cells): "
          + (", ".join(f"map {a} / run {b}: {n}" for (a, b), n in sorted(pairs.items()))
             or "none"))  # fmt: skip
    # cells both maps put on a cycle: the run's cycle against the continuation's orbit there
    cyc = []
    for c in done:
        r = runs[c]
        if not (fa[c] and r.get("kind") == "periodic" and "period" in r):
            continue
        for b in diagram.cycles:
            if b.label == brute[c]:
                for lo, hi, T in b.orbit_at(r["theta"]):
                    cyc.append((abs(r["period"] - T) / T, abs(r["V_lo"] - lo), abs(r["V_hi"] - hi)))
    if cyc:
        e = np.array(cyc)
        print(f"cycle cells ({len(cyc)}): run against the continuation's orbit at its theta: "
              f"period within {100 * e[:, 0].max():.2g} %, speed minimum within "
              f"{e[:, 1].max():.2g} m/s, maximum within {e[:, 2].max():.2g} m/s")  # fmt: skip
    conf = Counter((final_attractor(cont[c]), final_attractor(brute[c])) for c in done)
    print("final attractors, map / run: "
          + ", ".join(f"{a} / {b}: {n}" for (a, b), n in sorted(conf.items())))  # fmt: skip
    print(f"agreement on the final attractor: {pct:.1f} % ({sum(fa.values())} of {len(done)}); "
          f"on the outcome: {pct_out:.1f} %")  # fmt: skip
    # the minimum grid (40 x 20) when it is contained in this one (e.g. 40 x 39: every
    # other initial speed): its agreement, and its brute-force cost estimated from its runs'
    # own wall times (not a separate measurement)
    sub_V = np.linspace(args.v_min, args.v_max, 20)
    sub_j = [j for j, V in enumerate(V_inits) if np.any(np.isclose(V, sub_V, rtol=0, atol=1e-9))]
    sub = None
    if n_v > 20 and len(sub_j) == 20:
        sub_cells = [c for c in done if c[1] in sub_j]
        n_ok = sum(fa[c] for c in sub_cells)
        est = sum(runs[c]["wall_time"] for c in sub_cells) / args.jobs
        sub = {"grid": [n_theta, 20], "cells": len(sub_cells), "agreeing": n_ok,
               "agreement_pct": 100.0 * n_ok / len(sub_cells), "brute_force_estimate_s": est}
        every = "other" if (n_v - 1) // 19 == 2 else f"{(n_v - 1) // 19}th"
        print(f"sub-grid {n_theta} x 20 (every {every} initial speed): agreement "
              f"{sub['agreement_pct']:.1f} % ({n_ok} of {len(sub_cells)}); its runs' wall "
              f"times sum to {est * args.jobs:.0f} s, {est:.0f} s on {args.jobs} processes "
              f"(an estimate, not measured alone): {est / t_cont:.1f} x the map")  # fmt: skip
    speedup = t_brute / t_cont
    summary = {
        "subgrid_40x20": sub,
        "params": str(param_path), "key": key, "grid": [n_theta, n_v], "V0": V0,
        "thetas": thetas.tolist(), "V_inits": V_inits.tolist(), "settings": settings,
        "machine": {"host": platform.node(), "cores": os.cpu_count()},
        "continuation_s": t_cont, "continuation_load": list(load_a),
        "map_cycles": {"ntst": args.ntst, "ncol": args.ncol, "max_orbits": args.orbits},
        "brute_force_s": t_brute, "brute_force_load": list(load_b), "jobs": args.jobs,
        "brute_force_reused": reused is not None, "cells_run": len(done),
        "model_source": src,
        "agreement_final_attractor_pct": pct, "agreement_outcome_pct": pct_out,
        "final_attractors_map_run": [[a, b, n] for (a, b), n in sorted(conf.items())],
        "cycle_cells_max_error": ({"period_rel": float(np.max([c[0] for c in cyc])),
                                   "V_min_m_s": float(np.max([c[1] for c in cyc])),
                                   "V_max_m_s": float(np.max([c[2] for c in cyc]))}
                                  if cyc else None),
        "disagreements": [{"theta": float(thetas[i]), "V_init": float(V_inits[j]),
                           "map": cont[i, j], "reason": cont_r[i, j][1], "run": brute[i, j],
                           "status": runs[i, j]["status"], "kind": runs[i, j]["kind"],
                           "t_final": runs[i, j]["t_final"], "V_final": runs[i, j]["V_final"],
                           "beta_max": runs[i, j]["beta_max"]} for i, j in bad],
        "cells": [[i, j, cont[i, j], brute[i, j]] for i, j in done],
    }  # fmt: skip
    if reused is not None:
        summary["speed_up_recorded"] = speedup
        if args.summary:
            args.summary.write_text(json.dumps(summary, separators=(",", ":")) + "\n")
        print(f"wall time: continuation {t_cont:.2f} s now; brute force {t_brute:.2f} s RECORDED "
              f"{reused['date']} for {len(done)} of {len(cells)} cells (not measured in this "
              f"run)")  # fmt: skip
        print(f"reused runs: recorded brute-force time {t_brute:.1f} s / continuation {t_cont:.2f} "
              f"s = {speedup:.1f} (not a measured speed-up), agreement: {pct:.1f} %")  # fmt: skip
        return 0
    summary["speed_up"] = speedup
    if args.summary:
        args.summary.write_text(json.dumps(summary, separators=(",", ":")) + "\n")
    print(f"wall time: continuation {t_cont:.2f} s, brute force {t_brute:.2f} s, ratio "
          f"{speedup:.1f}")  # fmt: skip
    print(f"speed-up: {speedup:.1f}, agreement: {pct:.1f} %")
    return 0


if __name__ == "__main__":
    sys.exit(main())
