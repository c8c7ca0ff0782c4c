"""GroundModel.vector_field on a batch of states: equal to the stacked single-state calls.

The reference is the single-state path (one kernel call and one trim per state). The batch
path groups the rows by parameter vector, so the cases cover one shared ``p`` (given as
``(m,)`` and as ``(k, m)``), several distinct ``p`` with repeated rows, and a free set whose
thrust is re-trimmed per distinct ``p`` (``V0``), where ``dfdp`` adds the trim sensitivity.
"""

from __future__ import annotations

import numpy as np
import pytest

from continuation import Problem
from reduced_model import GroundModel, spec_parameters
from reduced_model import _kernels as _k

MODEL = GroundModel(spec_parameters())
TRIM = MODEL.trim_straight(77.0)
K = 7


def batch_states(seed: int, n: int = 12) -> np.ndarray:
    """States near the trim (relative perturbations of a few per cent, all tyres in contact)."""
    rng = np.random.default_rng(seed)
    x = np.array(TRIM.x)[:n] if n <= TRIM.x.size else np.concatenate([TRIM.x, np.zeros(3)])
    scale = np.maximum(np.abs(x), 1e-3)
    return x + 0.02 * scale * rng.standard_normal((K, x.size))


def distinct_parameters(vf, seed: int) -> np.ndarray:
    """``(K, m)`` parameters: rows 0-3 distinct, rows 4-6 repeating rows 0-2 (shared groups)."""
    rng = np.random.default_rng(seed)
    P = np.tile(np.array(vf.p0), (K, 1))
    for j, name in enumerate(vf.names):
        if name == "steer_angle":
            P[:4, j] += rng.uniform(0.0, 0.05, 4)
        elif name == "V0":
            P[:4, j] += rng.uniform(-4.0, 4.0, 4)
        else:
            P[:4, j] *= 1.0 + rng.uniform(-0.1, 0.1, 4)
    P[4:] = P[:3]
    return P


def stacked(fn, X: np.ndarray, P: np.ndarray) -> np.ndarray:
    return np.array([fn(x, p) for x, p in zip(X, P, strict=True)])


@pytest.mark.parametrize(
    ("free", "full"),
    [
        (("steer_angle",), False),
        (("steer_angle", "V0"), False),  # re-trimmed thrust, trim sensitivity in dfdp
        (("steer_angle", "mu"), False),  # re-trimmed too (mu sets the rolling friction)
        (("steer_angle", "thrust"), False),
        (("steer_angle",), True),
    ],
)
def test_batch_equals_stacked_single_states(free: tuple[str, ...], full: bool) -> None:
    vf = MODEL.vector_field(free=free, full=full)
    X = batch_states(1, 15 if full else 12)
    P = distinct_parameters(vf, 2)
    P0 = np.tile(np.array(vf.p0), (K, 1))
    for fn in (vf.f, vf.jac, vf.dfdp):
        ref = stacked(fn, X, P)
        # the single-state path is deterministic, so the batch must reproduce it exactly
        np.testing.assert_array_equal(fn(X, P), ref, err_msg=f"{free} {fn.__name__}")
        ref0 = stacked(fn, X, P0)
        np.testing.assert_array_equal(fn(X, vf.p0), ref0, err_msg=f"{free} {fn.__name__} (m,)")
        np.testing.assert_array_equal(fn(X, P0), ref0, err_msg=f"{free} {fn.__name__} (k, m)")
        assert fn(X[:1], P[:1]).shape == (1, *ref.shape[1:])


def test_retrimmed_dfdp_differs_between_groups() -> None:
    # the trim sensitivity belongs to each distinct V0: a batch that reused one group's trim
    # for all rows would give equal V0 columns for equal states; here the states are equal
    vf = MODEL.vector_field(free=("steer_angle", "V0"))
    X = np.tile(np.array(TRIM.x), (3, 1))
    P = np.array([[0.0, 77.0], [0.0, 70.0], [0.0, 77.0]])
    D = vf.dfdp(X, P)
    np.testing.assert_array_equal(D[0], D[2])
    assert np.max(np.abs(D[0, :, 1] - D[1, :, 1])) > 1e-6 * np.max(np.abs(D[0, :, 1]))
    # and the V0 column is the derivative of f along the re-trimmed thrust (central
    # differences of the single-state f, relative error ~1e-7 with h = 1e-3 m/s)
    h = 1e-3
    fd = (vf.f(X[1], [0.0, 70.0 + h]) - vf.f(X[1], [0.0, 70.0 - h])) / (2 * h)
    np.testing.assert_allclose(D[1, :, 1], fd, rtol=0, atol=1e-6 * np.max(np.abs(fd)))


def test_batch_shape_errors() -> None:
    vf = MODEL.vector_field(free=("steer_angle", "V0"))
    X = batch_states(3)
    with pytest.raises(
        ValueError, match=r"state must have shape \(12,\) or \(k, 12\), got \(7, 11\)"
    ):
        vf.f(X[:, :11], vf.p0)
    with pytest.raises(ValueError, match=r"p must have shape \(2,\) or \(7, 2\) .* got \(6, 2\)"):
        vf.jac(X, np.tile(np.array(vf.p0), (6, 1)))
    with pytest.raises(ValueError, match=r"got \(7, 1\)"):
        vf.dfdp(X, np.zeros((7, 1)))


def test_problem_accepts_the_batched_vector_field() -> None:
    vf = MODEL.vector_field(free=("steer_angle",))
    prob = Problem(vf.f, TRIM.x, vf.p0, jac=vf.jac, dfdp=vf.dfdp, names=vf.names,
                   vectorized=True, vectorized_derivatives=True)  # fmt: skip
    X = batch_states(4)
    P = np.tile(np.array(vf.p0), (K, 1))
    np.testing.assert_array_equal(prob.jac_x_many(X, P), stacked(vf.jac, X, P))
    np.testing.assert_array_equal(prob.jac_p_many(X, P, 0), stacked(vf.dfdp, X, P)[:, :, 0])


def reference_jacobian(x: np.ndarray, pv: np.ndarray, full: bool) -> np.ndarray:
    """Complex step of every direction through the plain kernel (no memo, complex pv)."""
    n = x.size
    J = np.empty((n, n))
    out = np.empty(n, dtype=complex)
    aux = np.empty(_k.N_AUX, dtype=complex)
    pc = pv.astype(complex)
    for j in range(n):
        xc = x.astype(complex)
        xc[j] += 1j * _k._H
        _k._eval(xc, pc, out, aux, full)
        J[:, j] = out.imag / _k._H
    return J


def varied_states(n: int) -> np.ndarray:
    """States near the trim, plus ones far from it: all tyres off the ground, struts on their
    stops, large sideslip and yaw rate, reversed motion (every branch of the stroke rate)."""
    X = batch_states(6, n)
    x = X[0].copy()
    extra = []
    for i, value in ((8, x[8] - 0.3), (9, -0.05), (10, 0.26), (1, 25.0), (5, 1.5), (0, -3.0)):
        y = x.copy()
        y[i] = value
        extra.append(y)
    return np.vstack([X, extra])


@pytest.mark.parametrize("full", [False, True])
def test_memoised_complex_step_equals_plain_complex_step(full: bool) -> None:
    # jac_batch and dfdpv_batch find the stroke-rate roots once per state for all directions;
    # the reference steps each direction through the whole kernel
    pv = MODEL.packed()
    slots = np.array([_k.INDEX["steer_angle"], _k.INDEX["mu"], _k.THRUST], dtype=np.int64)
    X = varied_states(15 if full else 12)
    J = _k.jac_batch(X, pv, full)
    D = _k.dfdpv_batch(X, pv, slots, full)
    for i, x in enumerate(X):
        ref = reference_jacobian(x, pv, full)
        assert np.all(np.isfinite(ref))
        np.testing.assert_allclose(J[i], ref, rtol=0, atol=1e-14 * np.abs(ref).max())
        refp = _k.dfdpv(x, pv, slots, full)
        np.testing.assert_allclose(D[i], refp, rtol=0, atol=1e-14 * np.abs(refp).max())
