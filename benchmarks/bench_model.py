"""Speed of the reduced model and of the constitutive laws (not a timed test).

Run: ``.venv/bin/python benchmarks/bench_model.py``

Targets (issue 2): one ``rhs`` <= 50 µs, one ``jacobian`` <= 0.5 ms for a single state, a batch
of 1000 states <= 5 ms. Each line prints the measured time, the target where there is one, and a
ratio against a baseline measured in the same run (a loop of single calls for the batch, a
forward-difference Jacobian built from single ``rhs`` calls for the complex-step Jacobian), so the
numbers are comparable across machines. The JIT compile time is measured in a fresh subprocess
with an empty numba cache directory (cold) and with the project's cache (warm).
"""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
import timeit

import numpy as np

from reduced_model import GroundModel, default_parameters, laws


def _best(fn, number: int, repeat: int = 5) -> float:
    """Best time per call [s] over ``repeat`` runs of ``number`` calls."""
    return min(timeit.repeat(fn, number=number, repeat=repeat)) / number


def _first_call_time(cache_dir: str | None) -> float:
    code = (
        "import time; t=time.perf_counter();"
        "from reduced_model import GroundModel;"
        "m=GroundModel(); x=m.trim_straight().x; m.rhs(x); m.jacobian(x); m.outputs(x);"
        "from reduced_model import laws, default_parameters;"
        "g=laws.gear_constants(default_parameters(),'n');"
        "laws.oleo_force(0.1,0.0,0.0,g); laws.tyre_side_force(1.0,0.1,1e4,g);"
        "print(time.perf_counter()-t)"
    )
    env = dict(os.environ)
    if cache_dir is not None:
        env["NUMBA_CACHE_DIR"] = cache_dir
    out = subprocess.run(
        [sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True
    )
    return float(out.stdout.strip().splitlines()[-1])


def main() -> None:
    params = default_parameters()
    model = GroundModel(params)
    tr = model.trim_straight()
    rng = np.random.default_rng(0)
    X = tr.x + rng.normal(scale=[5, 1, 0.1, 0.05, 0.02, 0.05, 0.005, 0.001, 0.002, 0.01, 0.01,
                                 0.01], size=(1000, 12))  # fmt: skip
    x = X[0]
    model.rhs(x)
    model.jacobian(x)
    model.rhs(X)

    t_rhs = _best(lambda: model.rhs(x, 0.1), 20000)
    t_jac = _best(lambda: model.jacobian(x, 0.1), 2000)

    def fd_jac() -> np.ndarray:
        f0 = model.rhs(x, 0.1)
        J = np.empty((12, 12))
        for j in range(12):
            e = np.zeros(12)
            e[j] = 1e-7 * max(abs(x[j]), 1.0)
            J[:, j] = (model.rhs(x + e, 0.1) - f0) / e[j]
        return J

    t_fd = _best(fd_jac, 500)
    t_batch = _best(lambda: model.rhs(X, 0.1), 200)

    def loop() -> None:
        for row in X:
            model.rhs(row, 0.1)

    t_loop = _best(loop, 3)
    t_jbatch = _best(lambda: model.jacobian(X[:100], 0.1), 10) / 100
    vf = model.vector_field(("steer_angle", "V0"))
    p = np.array([0.1, 77.0])
    vf.f(x, p)
    t_vf = _best(lambda: vf.f(x, p), 20000)
    t_vfj = _best(lambda: vf.jac(x, p), 2000)

    print("reduced model (12 states), best of 5")
    print(f"  rhs, one state           {t_rhs * 1e6:8.2f} us   target <= 50 us")
    print(f"  jacobian, one state      {t_jac * 1e6:8.2f} us   target <= 500 us   "
          f"forward-difference baseline {t_fd * 1e6:.1f} us "
          f"(ratio {t_jac / t_fd:.2f})")  # fmt: skip
    print(f"  jacobian, per state in a batch of 100  {t_jbatch * 1e6:8.2f} us")
    print(f"  rhs, batch of 1000       {t_batch * 1e3:8.3f} ms   target <= 5 ms     "
          f"loop baseline {t_loop * 1e3:.2f} ms (ratio {t_batch / t_loop:.3f})")  # fmt: skip
    print(f"  vector_field f(x, p) with V0 free (cached trim)  {t_vf * 1e6:8.2f} us, "
          f"jac {t_vfj * 1e6:8.2f} us")  # fmt: skip

    gn = laws.gear_constants(params, "n")
    ac = laws.airframe_constants(params, tr.thrust)
    calls = {
        "oleo_force": lambda: laws.oleo_force(0.1, 0.01, 100.0, gn),
        "air_spring_force": lambda: laws.air_spring_force(0.1, gn),
        "tyre_vertical_force": lambda: laws.tyre_vertical_force(0.02, 0.01, gn),
        "tyre_side_force": lambda: laws.tyre_side_force(70.0, 1.0, 8000.0, gn),
        "tyre_lateral_force": lambda: laws.tyre_lateral_force(0.05, 8000.0, gn),
        "rolling_friction_force": lambda: laws.rolling_friction_force(70.0, 8000.0, gn),
        "series_stroke_rate": lambda: laws.series_stroke_rate(0.1, 9000.0, 2000.0, 100.0, gn),
        "airframe_loads": lambda: laws.airframe_loads(77.0, 0.1, 0.5, 0.0, 0.0, 0.01, ac),
    }
    print("constitutive laws, one call with Python floats (the multibody user-function path)")
    base = _best(lambda: abs(0.1), 200000)
    for name, fn in calls.items():
        t = _best(fn, 100000)
        print(f"  {name:24s} {t * 1e6:6.2f} us   (x{t / base:5.1f} a Python abs() call)")
    vx = rng.uniform(1, 80, 10000)
    vy = rng.uniform(-5, 5, 10000)
    P = rng.uniform(0, 3e4, 10000)
    t_arr = _best(lambda: laws.tyre_side_force(vx, vy, P, gn), 50)
    print(f"  tyre_side_force on 10^4 array elements: {t_arr * 1e3:.3f} ms "
          f"({t_arr / 1e4 * 1e9:.0f} ns per element)")  # fmt: skip

    with tempfile.TemporaryDirectory() as tmp:
        t_cold = _first_call_time(tmp)
    t_warm = _first_call_time(None)
    print("JIT: import + trim + first rhs/jacobian/outputs/law calls in a fresh process")
    print(f"  cold (empty numba cache) {t_cold:6.1f} s;  warm (cached) {t_warm:6.2f} s")


if __name__ == "__main__":
    main()
