"""The threaded batch kernels reproduce the serial ones bit for bit.

References: the serial row loops (the kernels as they were before threading, kept for small
batches), stacked 1-row calls, and for the Jacobian an independent complex step of every
direction through the plain kernel (no root memo, complex parameter vector). The states
cover the trim's neighbourhood and every branch of the model: tyres off the ground, struts on
their stops, stroke rates of both signs, large sideslip and yaw rate, reversed and zero
forward speed (the two forms of the regularised atan2). A forked child must not launch the
thread pool (GNU OpenMP would kill it), and a one-thread setting must keep the serial path.
"""

from __future__ import annotations

import multiprocessing
import sys
import warnings

import numba
import numpy as np
import pytest

from reduced_model import GroundModel, spec_parameters
from reduced_model import _kernels as _k

MODEL = GroundModel(spec_parameters())
TRIM = MODEL.trim_straight(77.0)
PV = MODEL.packed(None, None)


def states(n: int, m: int, seed: int) -> np.ndarray:
    """``m`` states (``n`` = 12 or 15): perturbed trims, then one per edge case, cycled."""
    rng = np.random.default_rng(seed)
    x = np.concatenate([np.array(TRIM.x), np.zeros(3)])[:n]
    X = x + 0.05 * np.maximum(np.abs(x), 1e-2) * rng.standard_normal((m, n))
    edges = (
        (8, x[8] - 0.3),  # all tyres off the ground
        (9, -0.05),  # nose strut beyond its extended stop
        (10, 0.26),  # main strut beyond its compressed stop
        (1, 25.0),  # large sideslip
        (5, 1.5),  # large yaw rate
        (0, -3.0),  # reversed motion: the Re x <= 0 form of smooth_atan2
        (0, 0.0),  # standstill: the switch itself
        (2, 4.0),  # fast heave: large stroke rates of one sign
        (2, -4.0),  # and of the other
    )
    for row, (i, value) in zip(range(0, m, 3), edges * m, strict=False):
        X[row, i] = value
    return X


def stacked_rows(fn, X: np.ndarray, *args) -> np.ndarray:
    return np.concatenate([fn(X[i : i + 1], *args) for i in range(X.shape[0])])


@pytest.mark.parametrize("full", [False, True])
@pytest.mark.parametrize("m", [4, 33, 160])
def test_threaded_kernels_equal_serial_bit_for_bit(full: bool, m: int) -> None:
    n = 15 if full else 12
    X = states(n, m, seed=m + n)
    slots = np.array([_k.INDEX["steer_angle"], _k.INDEX["mu"], _k.THRUST], dtype=np.int64)
    cases = (
        (_k._rhs_par, _k._rhs_serial, _k.rhs_batch, (m, n), ()),
        (_k._jac_par, _k._jac_serial, _k.jac_batch, (m, n, n), ()),
        (_k._dfdpv_par, _k._dfdpv_serial, _k.dfdpv_batch, (m, n, slots.size), (slots,)),
    )
    for par, serial, public, shape, extra in cases:
        ref = serial(X, PV, *extra, full)
        assert np.all(np.isfinite(ref)), par.__name__
        out = np.full(shape, np.nan)
        par(X, PV, *extra, full, out)
        np.testing.assert_array_equal(out, ref, err_msg=par.__name__)
        np.testing.assert_array_equal(public(X, PV, *extra, full), ref, err_msg=public.__name__)
        one_by_one = stacked_rows(public, X, PV, *extra, full)
        np.testing.assert_array_equal(one_by_one, ref, err_msg=f"{public.__name__} rows")


def test_threaded_jacobian_equals_plain_complex_step() -> None:
    """Second method: every direction through the memo-free kernel with a complex ``pv``."""
    X = states(12, 40, seed=3)
    J = _k.jac_batch(X, PV, False)
    out = np.empty(12, dtype=complex)
    aux = np.empty(_k.N_AUX, dtype=complex)
    pc = PV.astype(complex)
    for i, x in enumerate(X):
        for j in range(12):
            xc = x.astype(complex)
            xc[j] += 1j * _k._H
            _k._eval(xc, pc, out, aux, False)
            scale = max(1.0, float(np.max(np.abs(J[i]))))
            # the memo's real roots differ from a per-direction solve only in round-off
            np.testing.assert_allclose(out.imag / _k._H, J[i, :, j], rtol=0, atol=1e-9 * scale)


def test_one_thread_runs_serially() -> None:
    X = states(12, 64, seed=5)
    ref = _k._jac_serial(X, PV, False)
    before = numba.get_num_threads()
    numba.set_num_threads(1)
    try:
        assert not _k._threads_usable()
        np.testing.assert_array_equal(_k.jac_batch(X, PV, False), ref)
    finally:
        numba.set_num_threads(before)
    assert _k._threads_usable() == (before > 1)


def _child_jacobian(q) -> None:
    X = states(12, 64, seed=6)
    q.put((_k._FORKED[0], _k.jac_batch(X, PV, False)))


@pytest.mark.skipif(sys.platform != "linux", reason="fork start method")
def test_forked_child_uses_the_serial_path() -> None:
    X = states(12, 64, seed=6)
    ref = _k.jac_batch(X, PV, False)  # the parent has launched the pool (if > 1 thread)
    ctx = multiprocessing.get_context("fork")
    q = ctx.Queue()
    proc = ctx.Process(target=_child_jacobian, args=(q,))
    with warnings.catch_warnings():
        # Python >= 3.12 warns on fork() in a process with threads (numba's pool): that
        # situation is the point of this test
        warnings.simplefilter("ignore", DeprecationWarning)
        proc.start()
    forked, J = q.get(timeout=60)
    proc.join(timeout=60)
    assert proc.exitcode == 0
    assert forked and not _k._FORKED[0]
    np.testing.assert_array_equal(J, ref)


def test_path_chooser_follows_the_measured_times() -> None:
    """The faster path; the other probed, less often while probes lose; stale estimates
    replaced, recent ones averaged."""
    c = _k._PathChooser()
    w, dt = _k._EMA_WEIGHT, _k._PROBE_INTERVAL
    assert c.threaded(0.0)  # the threaded path is measured first
    c.record(True, 9.0e-6, 0.0)  # (its first call also started the pool)
    assert not c.threaded(0.0)  # then the serial one
    c.record(False, 1.0e-6, 0.0)
    assert not c.threaded(0.5 * dt)  # serial is faster
    c.record(False, 1.2e-6, 0.5 * dt)  # a recent estimate is averaged
    assert c.per_row[0] == pytest.approx(1.0e-6 + w * 0.2e-6, rel=1e-12)
    assert c.threaded(1.5 * dt)  # threaded last ran 1.5 intervals ago: probe it
    c.record(True, 0.5e-6, 1.5 * dt)  # a stale estimate is replaced: threaded wins
    assert c.per_row[1] == 0.5e-6 and c.interval == dt
    # the machine is idle now: a call every dt/4, threaded 0.5 us per row, serial 1 us
    chosen = []
    for k in range(40):
        now = (1.75 + 0.25 * k) * dt
        use = c.threaded(now)
        c.record(use, 0.5e-6 if use else 1.0e-6, now)
        chosen.append(use)
    # serial probes once it is more than the interval old, each losing one doubles the
    # interval: at 1.75 dt (age 1.25 dt > dt), 4.0 dt (> 2 dt later), 8.25 dt (> 4 dt later)
    assert [k for k, use in enumerate(chosen) if not use] == [0, 9, 26]
    assert c.interval == 8.0 * dt
    # another process takes the second core: threaded now 4 us per row
    now, slow = 11.5 * dt, 0
    for _ in range(6):
        now += 0.05 * dt
        use = c.threaded(now)
        c.record(use, 4.0e-6 if use else 1.0e-6, now)
        slow += use
    # one slow call lifts the average to 0.5 + w 3.5 = 1.375 us > 1 us: back to serial
    assert slow == 1 and c.per_row[1] == pytest.approx(0.5e-6 + w * 3.5e-6, rel=1e-12)
    assert not c.threaded(now + 0.05 * dt)
    # the next threaded probe waits for the current interval (that call was not a probe)
    assert not c.threaded(11.55 * dt + 7.9 * dt) and c.threaded(11.55 * dt + 8.1 * dt)
    c.record(True, 4.0e-6, 19.7 * dt)  # a losing probe (stale: replaced) doubles it
    assert c.interval == _k._MAX_PROBE_INTERVAL and not c.threaded(19.7 * dt + 15.9 * dt)
