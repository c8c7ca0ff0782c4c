"""Per-call cost of the batch kernels (serial and threaded loops) and of a Floquet QR sweep.

Run: ``.venv/bin/python benchmarks/bench_kernels_batch.py`` (set ``NUMBA_NUM_THREADS`` to
compare thread counts; ``OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1`` keeps numpy serial).

Prints, for 160 states (one orbit of the map's cycle family: ntst 40 x ncol 4) near the
straight-run trim, the best time per call of the serial and of the threaded loop of
``jac_batch``, ``rhs_batch`` and ``dfdpv_batch`` (each forced, whatever the run-time chooser
would pick), the 1-row ``rhs_batch``/``jac_batch`` calls the time integrators make, and the
threading layer. Then one sweep of the periodic QR iteration over 40 factors of size 12 with
the module's direct LAPACK calls against the same sweep written with ``numpy.linalg.qr``.
Timings are the best of several repeats: on a shared machine the minimum is the estimate
least disturbed by other processes.
"""

from __future__ import annotations

import timeit

import numba
import numpy as np

from continuation._colloc_floquet import _qr_sweep
from reduced_model import GroundModel, default_parameters
from reduced_model import _kernels as _k


def _best_us(fn, number: int, repeat: int = 7) -> float:
    fn()
    return min(timeit.repeat(fn, number=number, repeat=repeat)) / number * 1e6


def _numpy_sweep(Ms: np.ndarray, Q: np.ndarray) -> np.ndarray:
    """The sweep as it was written with numpy's QR (positive diagonal of R)."""
    Rs = np.empty_like(Ms)
    for g, M in enumerate(Ms):
        Q, R = np.linalg.qr(M @ Q)
        s = np.where(np.diag(R) < 0.0, -1.0, 1.0)
        Q = Q * s[None, :]
        Rs[g] = s[:, None] * R
    return Q


def main() -> None:
    model = GroundModel(default_parameters())
    x0 = np.array(model.trim_straight().x)
    pv = model.packed(None, None)
    rng = np.random.default_rng(0)
    X = x0 + 1e-2 * np.maximum(np.abs(x0), 0.1) * rng.standard_normal((160, x0.size))
    X1 = X[:1].copy()
    slots = np.array([_k.INDEX["steer_angle"], _k.THRUST], dtype=np.int64)
    print(f"numba {numba.__version__}, threads {numba.get_num_threads()}")
    rows = (
        ("jac_batch", _k._jac_serial, _k._jac_threaded, (X, pv, False), 20),
        ("rhs_batch", _k._rhs_serial, _k._rhs_threaded, (X, pv, False), 200),
        ("dfdpv_batch (2 slots)", _k._dfdpv_serial, _k._dfdpv_threaded, (X, pv, slots, False), 50),
    )
    for name, serial, threaded, args, number in rows:
        ts = _best_us(lambda f=serial, a=args: f(*a), number)
        tp = _best_us(lambda f=threaded, a=args: f(*a), number)
        print(f"{name:24s} 160 rows: serial {ts:9.1f} us  threaded {tp:9.1f} us  x{ts / tp:.2f}")
    print(f"threading layer: {numba.threading_layer()}")
    t_rhs1 = _best_us(lambda: _k.rhs_batch(X1, pv, False), 20000)
    t_jac1 = _best_us(lambda: _k.jac_batch(X1, pv, False), 2000)
    t_raw = _best_us(lambda: _k._rhs_serial(X1, pv, False), 20000)
    print(
        f"1-row rhs_batch {t_rhs1:.2f} us (kernel alone {t_raw:.2f} us), jac_batch {t_jac1:.1f} us"
    )

    # a periodic QR sweep: 40 factors, multipliers spread over ~30 decades as on the UAV orbits
    K, n = 40, 12
    logs = np.linspace(0.0, -1.7, n)
    S = [np.eye(n) + 0.3 * rng.standard_normal((n, n)) for _ in range(K)]
    S.append(S[0])
    Ms = np.array([S[g + 1] @ np.diag(np.exp(logs)) @ np.linalg.inv(S[g]) for g in range(K)])
    Q0 = np.linalg.qr(rng.standard_normal((n, n)))[0]
    out = np.empty((K, n, n))
    t_new = _best_us(lambda: _qr_sweep(Ms, Q0, out), 200)
    t_old = _best_us(lambda: _numpy_sweep(Ms, Q0), 50)
    print(
        f"Floquet QR sweep (40 x 12x12): LAPACK direct {t_new:.0f} us, numpy.linalg.qr "
        f"{t_old:.0f} us  x{t_old / t_new:.2f}"
    )


if __name__ == "__main__":
    main()
