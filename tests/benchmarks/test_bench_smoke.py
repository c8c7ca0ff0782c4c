"""Smoke tests of the comparison benchmarks (not the benchmarks themselves: no timings asserted).

``benchmarks/vs_bruteforce.py`` runs end to end on a 4 x 3 grid with short runs and its map
agrees with the runs on the cells they decide; its rule is checked on a constructed diagram;
``benchmarks/vs_auto.py`` skips cleanly (one line, exit 0) when bifpy or gfortran is missing,
as in CI.
"""

from __future__ import annotations

import importlib.util
import json
import re
import sys
from pathlib import Path
from types import ModuleType

import pytest

BENCH = Path(__file__).resolve().parents[2] / "benchmarks"


def _load(name: str) -> ModuleType:
    spec = importlib.util.spec_from_file_location(f"_bench_{name}", BENCH / f"{name}.py")
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    # registered before execution: dataclasses resolve their module, and the process pool of
    # vs_bruteforce pickles its worker function by module name
    sys.modules[spec.name] = mod
    spec.loader.exec_module(mod)
    return mod


def test_vs_bruteforce_tiny_grid_map_agrees_with_runs_on_decided_cells(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """End to end on a 4 x 3 grid of the shipped set: both maps, the summary line, the cache.

    The reference is the brute-force side itself (an independent method: time runs of the
    reduced model). The runs are short (at most 1000 s simulated; near V0 the fast branch's
    speed mode settles in 450-750 s), so only the cells whose run *decided* (settled on an
    attractor of the diagram, or ended by a status such as lift-off) are compared, and on
    those the map must give the same final attractor. Not timed: the speed-up is not asserted.
    """
    vs = _load("vs_bruteforce")
    summary = tmp_path / "summary.json"
    # small steering angles and initial speeds near V0: the fast branch L1 of any calibration
    # (its folds lie at larger angles), reached in a few hundred seconds of simulated time; no
    # cycle family is needed there (3 orbits keep the run short)
    args = ["--grid", "4x3", "--theta-min", "0.001", "--theta-max", "0.003", "--v-min", "73",
            "--v-max", "81", "--t-end", "1000", "--jobs", "2", "--cache-dir", str(tmp_path),
            "--summary", str(summary), "--orbits", "3"]  # fmt: skip
    assert vs.main(args) == 0
    out = capsys.readouterr().out.strip().splitlines()
    assert "4 steering angles x 3 initial speeds = 12 cells" in out[0]
    m = re.fullmatch(r"speed-up: (\d+(?:\.\d+)?), agreement: (\d+(?:\.\d+)?) %", out[-1])
    assert m is not None, out[-1]
    data = json.loads(summary.read_text())
    assert data["brute_force_reused"] is False
    assert len(data["cells"]) == 12
    decided = [(m, r) for _, _, m, r in data["cells"] if r not in vs.UNDECIDED]
    assert len(decided) >= 9, data["cells"]
    wrong = [(m, r) for m, r in decided if vs.final_attractor(m) != vs.final_attractor(r)]
    assert wrong == []
    # the printed agreement is the fraction of agreeing cells
    n_ok = sum(vs.final_attractor(m) == vs.final_attractor(r) for _, _, m, r in data["cells"])
    assert float(m.group(2)) == pytest.approx(100.0 * n_ok / 12, abs=0.05)
    # --reuse reads the cached runs and does not claim a measured speed-up
    assert vs.main([*args, "--reuse"]) == 0
    out2 = capsys.readouterr().out.strip().splitlines()
    assert any("REUSED" in line for line in out2)
    assert not out2[-1].startswith("speed-up:")
    assert out2[-1].endswith(f"agreement: {float(m.group(2)):.1f} %")


def _crossing_diagram(vs: ModuleType) -> ModuleType:
    th = vs.np.array([0.0, 1.0])

    def curve(V0: float, V1: float, n_u: int, label: str, P: float = 1e4):
        return vs.Curve(th, vs.np.array([V0, V1]), vs.np.array([n_u, n_u]), (label, label),
                        vs.np.array([P, P]))  # fmt: skip

    # at θ = 0.5: stable F at 65, saddle S at 40, unstable U at 20, stable W at 7.5 m/s, and a
    # stable cycle band [26, 30] between U and S
    curves = (curve(70, 60, 0, "F"), curve(45, 35, 1, "S"), curve(20, 20, 2, "U"),
              curve(10, 5, 0, "W"))  # fmt: skip
    band = vs.CycleBand("C", th, vs.np.array([26.0, 26.0]), vs.np.array([30.0, 30.0]))
    return vs.Diagram(curves, (band,), (), 0.0, 0.5)


def test_vs_bruteforce_rule_on_a_constructed_diagram() -> None:
    vs = _load("vs_bruteforce")
    d = _crossing_diagram(vs)
    assert [e.V for e in d.equilibria(0.5)] == [7.5, 20.0, 40.0, 65.0]
    assert [e.kind for e in d.equilibria(0.5)] == ["stable", "unstable", "saddle", "stable"]

    def up() -> float:
        return 1.0

    def down() -> float:
        return -1.0

    def pred(V: float, du=up) -> str:
        return vs.predict(d, 0.5, V, du)[0]

    assert pred(90.0) == "F"  # above the fastest: down, whatever du/dt says
    assert pred(50.0, down) == "F"  # just above the saddle: away from it, up to F
    assert pred(35.0) == "C"  # just below the saddle: down, into the cycle band from above
    assert pred(28.0) == "C"  # inside the band
    assert pred(24.0, up) == "W"  # saddle above: down, below the band, passing U, to W
    assert pred(15.0, up) == "W"  # W below is stable: down to it (du/dt not used)
    assert pred(5.0, down) == "W"  # below the slowest, stable: up to it
    # a saddle blocks: between U and S going up there is nothing stable before S
    d2 = vs.Diagram(d.curves, (), (), 0.0, 0.5)
    assert vs.predict(d2, 0.5, 35.0, up)[0] == "W"  # saddle above: down, passing U to W
    # between two unstable equilibria only the initial speed change decides
    u2 = vs.Curve(d.curves[2].theta, vs.np.array([30.0, 30.0]), vs.np.array([2, 2]),
                  ("U2", "U2"), vs.np.array([1e4, 1e4]))  # fmt: skip
    two = (d.curves[0], d.curves[2], u2)
    d5 = vs.Diagram(two, (), (), 0.0, 0.5)
    assert vs.predict(d5, 0.5, 25.0, up)[0] == "F"
    assert vs.predict(d5, 0.5, 25.0, down)[0] == "ground-loop"  # down through U: thrown off
    calls = []
    vs.predict(d5, 0.5, 50.0, lambda: calls.append(1) or 1.0)
    assert calls == []  # with a stable neighbour the right-hand side is not evaluated
    d3 = vs.Diagram(d.curves[:3], (), (), 0.0, 0.5)  # without W
    assert vs.predict(d3, 0.5, 35.0, up)[0] == "ground-loop"  # down, through U, nothing below
    d6 = vs.Diagram(d.curves[:2], (), (), 0.0, 0.5)  # F and the saddle S only
    assert vs.predict(d6, 0.5, 30.0, up)[0] == "stopped"  # down, nothing on the way
    assert vs.predict(d3, 0.5, 5.0, down)[0] == "ground-loop"  # up, through U, blocked by S
    # lift-off: the attractor reached has a tyre load below the simulator's threshold
    low = vs.Curve(d.curves[3].theta, d.curves[3].V, d.curves[3].n_unstable, ("W", "W"),
                   vs.np.array([0.5, 0.5]))  # fmt: skip
    d4 = vs.Diagram((*d.curves[:3], low), (), (), 0.0, 0.5)
    assert vs.predict(d4, 0.5, 5.0, down)[0] == "liftoff"
    assert vs.final_attractor("liftoff") == vs.NONE and vs.final_attractor("W") == "W"
    # the brute-force side's classes
    run = {"theta": 0.5, "status": "completed", "kind": "steady", "V_final": 65.5}
    assert vs.brute_outcome(d, run) == "F"  # within 2 % + 0.2 m/s of 65
    assert vs.brute_outcome(d, {**run, "V_final": 50.0}) == "steady-other"
    assert vs.brute_outcome(d, {**run, "V_final": 40.0}) == "steady-other"  # a saddle
    per = {"theta": 0.5, "status": "completed", "kind": "periodic", "V_mean": 28.0}
    assert vs.brute_outcome(d, per) == "C"
    tr = {"theta": 0.5, "status": "completed", "kind": "transient", "beta_max": 3.0,
          "V_final": 50.0, "V_spread": 0.1}  # fmt: skip
    assert vs.brute_outcome(d, tr) == "ground-loop"
    assert vs.brute_outcome(d, {**tr, "beta_max": 0.1}) == "transient"
    # not settled, but the whole last window within 2 % + 0.2 m/s of F (65 m/s): F
    assert vs.brute_outcome(d, {**tr, "beta_max": 0.1, "V_final": 65.3}) == "F"
    assert vs.brute_outcome(d, {**tr, "beta_max": 0.1, "V_final": 65.3, "V_spread": 2.0}) == (
        "transient"
    )
    stop = {"theta": 0.5, "status": "stopped", "beta_max": 3.0}
    assert vs.brute_outcome(d, stop) == "ground-loop"  # it spun, then came to rest
    assert vs.brute_outcome(d, {**stop, "beta_max": 0.2}) == "stopped"
    assert vs.brute_outcome(d, {"theta": 0.5, "status": "liftoff"}) == "liftoff"
    assert vs.brute_outcome(d, {"theta": 0.5, "status": "solver_failed"}) == "failed"


def test_vs_auto_skips_without_bifpy(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    vs = _load("vs_auto")
    # a None entry in sys.modules makes `import bifpy.auto` raise ImportError
    monkeypatch.setitem(sys.modules, "bifpy", None)
    monkeypatch.setitem(sys.modules, "bifpy.auto", None)
    assert vs.main([]) == 0
    out = capsys.readouterr().out.strip().splitlines()
    assert len(out) == 1
    assert out[0].startswith("skipped:") and "bifpy" in out[0]


def test_vs_auto_skips_without_gfortran(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    pytest.importorskip("bifpy.auto")
    vs = _load("vs_auto")
    monkeypatch.setattr(vs.shutil, "which", lambda _name: None)
    assert vs.main([]) == 0
    out = capsys.readouterr().out.strip().splitlines()
    assert out == [out[0]] and out[0].startswith("skipped:") and "gfortran" in out[0]


def test_vs_auto_cusp_refinement_converges_to_the_closed_form() -> None:
    """The Newton refinement applied to AUTO's CP (no bifpy needed): on a cusp normal form
    with a slaved second state, f = (p0 + p1 X - X³, X² - 2y), X = x - 1, the cusp point is
    x = 1, y = 0, p = (0, 0) in closed form."""
    vs = _load("vs_auto")
    np = vs.np

    def f(z, p):
        X = z[0] - 1.0
        return np.array([p[0] + p[1] * X - X**3, X**2 - 2.0 * z[1]])

    def jac(z, p):
        X = z[0] - 1.0
        return np.array([[p[1] - 3.0 * X**2, 0.0], [2.0 * X, -2.0]])

    def dfdp(z, p):
        return np.array([[1.0, z[0] - 1.0], [0.0, 0.0]])

    case = vs.Case("cusp2", f, jac, dfdp, np.array([1.0, 0.0]), np.array([0.0, 0.0]), (0, 1),
                   (-1.0, 1.0), vs.Settings())  # fmt: skip
    # a start off the cusp by 2e-3 in the state and 1e-4 in the parameters (larger than AUTO's
    # 2e-4 on the UAV model), not on the equilibrium manifold either
    start = vs.Point("CP", np.array([1e-4, -1e-4]), np.array([1.002, 5e-4]), "curve")
    R, its, last = vs.refine_cusp(case, start)
    assert last < 1e-12 and its <= 30
    np.testing.assert_allclose(R.x, [1.0, 0.0], rtol=0, atol=1e-12)
    np.testing.assert_allclose(R.params, [0.0, 0.0], rtol=0, atol=1e-12)
    # the independent residual check agrees: on the equilibrium, singular, w.B(v, v) = 0
    assert max(vs.cusp_residuals(case, R)) < 1e-12


def test_vs_bruteforce_runner_recognises_a_relaxation_cycle() -> None:
    """A run on the shipped set's slow relaxation cycle (θ_l = 0.3347 rad, period ~27 s, sharp
    speed minima near 0.5 m/s) is classified periodic by the runner's default window and
    sample period; its period and speed range are those of an independent run of the same
    manoeuvre sampled ten times finer (dt 0.002 s, one piece), measured over its last period
    from its speed maxima: period to 0.05 s, extremes to 2e-3 m/s (the sampling error of the
    0.02 s samples at the sharp minimum is ~1e-3 m/s)."""
    vs = _load("vs_bruteforce")
    from scipy.signal import find_peaks

    from reduced_model import (
        GroundModel,
        SimulationLimits,
        SteerStep,
        default_parameters,
        straight_run_initial_state,
    )
    from reduced_model.simulate import simulate

    params = default_parameters()
    theta, V_init, t_end = 0.3347, 5.0, 400.0
    run = vs.run_cell((params, 77.0, theta, V_init, t_end, 150.0, 1.0, 0.05, "LSODA", 0.02))
    assert run["status"] == "completed" and run["kind"] == "periodic", run
    model = GroundModel(params)
    x = straight_run_initial_state(model, V_init)
    # the runner's stop floor (the cycle dips to 0.46 m/s, below the simulator's 0.5 m/s)
    ref = simulate(model, x, run["t_final"], SteerStep(theta, 1.0), method="LSODA",
                   sample_period=0.002, limits=SimulationLimits(stop_speed=0.05))  # fmt: skip
    t, V = ref.t[:-1], ref.channel("V")[:-1]
    peaks, _ = find_peaks(V, prominence=1.0)
    T_ref = float(t[peaks[-1]] - t[peaks[-2]])
    one = (t >= t[peaks[-2]]) & (t <= t[peaks[-1]])
    assert run["period"] == pytest.approx(T_ref, abs=0.05)
    assert run["V_hi"] == pytest.approx(float(V[one].max()), abs=2e-3)
    assert run["V_lo"] == pytest.approx(float(V[one].min()), abs=2e-3)


def test_vs_bruteforce_stable_runs_bridge_only_untrusted_orbits() -> None:
    """Untrusted orbits (-1) between stable ones are bridged; a trusted unstable one splits."""
    vs = _load("vs_bruteforce")
    n_u = vs.np.array([-1, 0, 0, -1, -1, 0, 1, 0, -1, 2, -1, 0, -1])
    runs = [r.tolist() for r in vs._stable_runs(n_u)]
    assert runs == [[1, 2, 3, 4, 5], [7], [11]]
