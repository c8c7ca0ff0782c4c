"""Smoke tests of the comparison benchmarks (not the benchmarks themselves: no timings asserted).

``benchmarks/vs_bruteforce.py`` runs end to end on a 3 x 2 grid with a 5 s time budget and
prints its summary line in the documented format; ``benchmarks/vs_auto.py`` skips cleanly
(one line, exit 0) when bifpy or gfortran is missing, as in CI.
"""

from __future__ import annotations

import importlib.util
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


def test_vs_bruteforce_small_grid_prints_summary_line(capsys: pytest.CaptureFixture[str]) -> None:
    vs = _load("vs_bruteforce")
    # θ up to 0.1 rad: the fast branch L1 and the no-attractor band; 5 s runs (not settled)
    rc = vs.main(["--n-theta", "3", "--n-v", "2", "--theta-max", "0.1", "--t-end", "5",
                  "--orbits", "2", "--workers", "2"])  # fmt: skip
    out = capsys.readouterr().out.strip().splitlines()
    assert rc == 0
    assert "3 steering angles x 2 initial speeds = 6 cells" in out[0]
    m = re.fullmatch(r"speed-up: (\d+(?:\.\d+)?), agreement: (\d+(?:\.\d+)?) %", out[-1])
    assert m is not None, out[-1]
    assert 0.0 <= float(m.group(2)) <= 100.0
    # 5 s runs cannot settle on a steady turn whose speed mode takes ~10^3 s: all transient,
    # so no cell can agree and the printed agreement must be exactly 0
    assert float(m.group(2)) == 0.0
    assert any(line.startswith("disagreements (6)") for line in out)


def test_vs_bruteforce_rule_on_a_constructed_diagram() -> None:
    vs = _load("vs_bruteforce")
    th = vs.np.array([0.0, 1.0])
    fast = vs.StableObject(
        "F", "equilibrium", th, vs.np.array([70.0, 60.0]), vs.np.array([70.0, 60.0])
    )
    slow = vs.StableObject(
        "S", "equilibrium", th, vs.np.array([10.0, 5.0]), vs.np.array([10.0, 5.0])
    )
    cyc = vs.StableObject("C", "cycle", th, vs.np.array([20.0, 20.0]), vs.np.array([30.0, 30.0]))
    d = vs.Diagram((fast, slow, cyc), (), 0.0, 0.5)
    # at θ = 0.5: F at 65, cycle band [20, 30], S at 7.5 m/s
    assert vs.predict(d, 0.5, 80.0, -1.0) == "F"  # decelerating from above: the first is F
    assert vs.predict(d, 0.5, 40.0, -1.0) == "C"  # next one below 40 is the cycle's band
    assert vs.predict(d, 0.5, 40.0, +1.0) == "F"
    assert vs.predict(d, 0.5, 25.0, +1.0) == "C"  # inside the band
    assert vs.predict(d, 0.5, 15.0, -1.0) == "S"
    assert vs.predict(d, 0.5, 5.0, -1.0) == vs.NONE  # nothing below: no attractor
    assert vs.predict(d, 0.5, 90.0, +1.0) == vs.NONE
    # with the branches known, the sign outside the equilibria is fixed by the diagram: above
    # the fastest equilibrium the speed falls, below the slowest it rises
    branches = ((th, vs.np.array([70.0, 60.0])), (th, vs.np.array([10.0, 5.0])))
    d2 = vs.Diagram((fast, slow, cyc), (), 0.0, 0.5, branches)
    assert sorted(d2.equilibrium_speeds(0.5)) == [7.5, 65.0]
    assert vs.predict(d2, 0.5, 90.0, +1.0) == "F"
    assert vs.predict(d2, 0.5, 5.0, -1.0) == "S"
    assert vs.predict(d2, 0.5, 40.0, -1.0) == "C"  # between equilibria: the given sign
    run = {"status": "completed", "kind": "steady", "V_final": 65.5, "V_mean": 65.5}
    assert vs.brute_class(d, 0.5, run) == "F"  # within 2 % + 0.2 m/s of 65
    run["V_final"] = 50.0
    assert vs.brute_class(d, 0.5, run) == "steady-other"
    assert vs.brute_class(d, 0.5, {"status": "liftoff"}) == vs.NONE
    assert vs.brute_class(d, 0.5, {"status": "solver_failed"}) == "failed"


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
    assert last < 1e-13 and its <= 15
    np.testing.assert_allclose(R.x, [1.0, 0.0], rtol=0, atol=1e-12)
    np.testing.assert_allclose(R.params, [0.0, 0.0], rtol=0, atol=1e-12)
    # the independent residual check agrees: on the equilibrium, singular, w.B(v, v) = 0
    assert max(vs.cusp_residuals(case, R)) < 1e-12
