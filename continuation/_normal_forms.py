"""Multilinear forms of a vector field and normal-form coefficients of local bifurcations.

Everything here works on a black-box field ``f(x, p)`` (and its Jacobian when the problem
has one): derivatives of order two to five along complex directions are computed by
finite differences, never symbolically.

Finite differences
------------------
The ``k``-linear form ``M_k(u1, ..., uk) = d^k/dt1...dtk f(x + t1 u1 + ... + tk uk)`` at
``t = 0`` is symmetric and real for real directions. Complex arguments are expanded by
multilinearity into real and imaginary parts. For real unit directions the mixed derivative
is the tensor product of central differences,

    T(h) = sum_{e in {-1, 1}^j} (e1 ... ej) g(x + h (e1 d1 + ... + ej dj)) / (2h)^j,

with ``g = f`` and ``j = k`` (black box) or ``g = J(.) d_k`` and ``j = k - 1`` (when the
problem has an analytic Jacobian, which saves one order of differencing and lets ``d_k`` be
complex). ``T(h) = M + c2 h^2 + c4 h^4 + ...``, so a three-level Richardson tableau on
``h, h/2, h/4`` is accurate to ``O(h^6)``. Rounding grows like ``eps |f| / h^j``; the step
``h = 2 eps^(1/(j+6)) * scale`` balances the two, for a relative accuracy of about
``eps^(6/(j+6))`` when the nonlinearity of ``f`` varies on a length ``~scale`` (state units):
~1e-13 for ``B`` from the Jacobian, ~1e-12 for ``B`` from ``f``, ~1e-11 for ``C``, ~1e-10 for
``D`` and ~1e-9 for ``E`` from ``f``. Fields with large high derivatives (short nonlinear
length scales) lose accuracy in the high orders: pass a smaller ``scale`` (the tests measure
2e-5 on ``l2`` of a strongly warped normal form at ``scale = 1``, 1e-8 at ``scale = 0.3``).
Cost of one real ``k``-form: ``3 * 2^j`` evaluations of ``f`` (or of the Jacobian).

Normalisation (MATCONT / Kuznetsov)
-----------------------------------
``<a, b> = conj(a)^T b``. Hopf: ``A q = i w q``, ``A^T p = -i w p``, ``<q, q> = 1``,
``<p, q> = 1``. With the centre-manifold coordinate ``z`` (``x = z q + conj(z q) + ...``) the
Poincaré normal form is ``z' = i w z + c1 z|z|^2 + c2 z|z|^4`` and

    l1 = Re(c1) / w,   c1 = g21 / 2,      l2 = Re(c2) / w,   c2 = g32 / 12.

For the planar normal form ``x' = mu x - w y + sigma x (x^2 + y^2) + s x (x^2 + y^2)^2``,
``y' = w x + mu y + sigma y (x^2 + y^2) + s y (x^2 + y^2)^2`` this gives ``l1 = 2 sigma / w``
and ``l2 = 4 s / w`` (the factor 2 per power of ``|z|^2`` comes from ``<q, q> = 1``, i.e.
``x + i y = sqrt(2) z``). Fold / cusp: ``A q = 0``, ``A^T p = 0``, ``<q, q> = 1``,
``<p, q> = 1``, ``c = (1/6) <p, C(q,q,q) + 3 B(q, h2)>`` with ``A h2 = -B(q, q)`` (so
``x' = b1 + b2 x - x^3`` has ``c = -1``). Bogdanov-Takens: ``A q0 = 0``, ``A q1 = q0``,
``A^T p1 = 0``, ``A^T p0 = p1``, ``<q0,q0> = 1``, ``<q0,q1> = 0``, ``<p0,q0> = <p1,q1> = 1``,
``<p0,q1> = <p1,q0> = 0``; ``a = (1/2) <p1, B(q0,q0)>``, ``b = <p0, B(q0,q0)> + <p1, B(q0,q1)>``
for the normal form ``w0' = w1``, ``w1' = a w0^2 + b w0 w1`` (only ``a b``, ``|a|``, ``|b|`` are
invariant: the sign of ``q0`` is free).
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
import scipy.sparse as sp

from ._problem import Problem
from ._status import ContinuationError

_EPS = float(np.finfo(float).eps)


_LEVELS = 3


def _step(j: int, scale: float, levels: int = _LEVELS) -> float:
    # Richardson-extrapolated central differences of order j: error ~ h^(2L) + eps / h^j.
    return 2.0 * _EPS ** (1.0 / (j + 2 * levels)) * scale


@lru_cache(maxsize=8)
def _signs(j: int) -> tuple[np.ndarray, np.ndarray]:
    """The ``2^j`` sign vectors of a ``j``-fold central difference and their products."""
    signs = np.array(list(itertools.product((1.0, -1.0), repeat=j))).reshape(-1, j)
    weights = np.prod(signs, axis=1)
    signs.setflags(write=False)
    weights.setflags(write=False)
    return signs, weights


def _canonical(d: np.ndarray) -> tuple[bytes, float]:
    """A key of the line through ``d`` and the sign taking ``d`` to its representative.

    The mixed derivative is linear in each direction, so ``M(.., -d, ..) = -M(.., d, ..)``:
    directions equal up to sign share one stencil (e.g. the imaginary parts of ``q`` and
    ``conj q``).
    """
    k = int(np.flatnonzero(d)[0])
    sign = 1.0 if d[k] > 0 else -1.0
    return (sign * d).tobytes(), sign


def _inner(a: np.ndarray, b: np.ndarray) -> complex:
    """``<a, b> = conj(a)^T b``."""
    return complex(np.vdot(a, b))


class MultilinearForms:
    """Multilinear forms ``B, C, D, E`` of ``f`` at a fixed ``(x, p)``.

    Parameters
    ----------
    prob : Problem
        The field; its analytic Jacobian is used when present (one order less to difference).
    x, p : ndarray
        State and full parameter vector.
    scale : float
        Length (in state units) on which the nonlinearity of ``f`` varies; the difference
        steps are proportional to it (default 1).
    jacobian : ndarray, optional
        ``f_x(x, p)`` when the caller already has it (dense, shape ``(n, n)``).
    levels : int
        Richardson levels ``L`` (1 to 3, default 3), each with its optimal step
        ``h = 2 eps^(1/(j+2L)) scale`` and a relative accuracy of about ``eps^(2L/(j+2L))``.
        One level (a plain central difference) is three times cheaper than three: ~4e-11
        for ``B`` and ~1.5e-8 for ``C`` from the Jacobian, but ~5e-7 for ``C`` from ``f``
        (two levels: ~1e-9); enough for the sign of a coefficient along a curve, not for
        reported values.

    Attributes
    ----------
    nfev, njev : int
        Evaluations of ``f`` and of the Jacobian so far.
    """

    def __init__(
        self,
        prob: Problem,
        x: np.ndarray,
        p: np.ndarray,
        *,
        scale: float = 1.0,
        jacobian: np.ndarray | None = None,
        levels: int = _LEVELS,
    ):
        if not (np.isfinite(scale) and scale > 0):
            raise ContinuationError(f"scale must be a positive finite number, got {scale!r}")
        if levels not in (1, 2, 3):
            raise ContinuationError(f"levels must be 1, 2 or 3, got {levels!r}")
        self.levels = int(levels)
        self.prob = prob
        self.x = np.array(x, dtype=float)
        self.p = np.array(p, dtype=float)
        self.scale = float(scale)
        self.nfev = 0
        self.njev = 0
        self._A: np.ndarray | None = None
        # Evaluations by stencil point: the forms at one (x, p) share many points (all of
        # B(q, .) and B(conj q, .) use x +- h Re q, x +- h Im q), so each is computed once.
        self._cache: dict[bytes, np.ndarray] = {}
        if jacobian is not None:
            A = np.asarray(jacobian, dtype=float)
            if A.shape != (self.x.size, self.x.size):
                raise ContinuationError(
                    f"jacobian has shape {A.shape}, expected ({self.x.size}, {self.x.size})"
                )
            self._A = A

    @property
    def A(self) -> np.ndarray:
        """The Jacobian ``f_x(x, p)`` as a dense array (computed once)."""
        if self._A is None:
            self._A = self._jac(self.x)
        else:
            self._cache.setdefault(b"J" + self.x.tobytes(), self._A)
        return self._A

    def _jac(self, x: np.ndarray) -> np.ndarray:
        key = b"J" + x.tobytes()
        J = self._cache.get(key)
        if J is None:
            self.njev += 1
            J = self.prob.jac_x(x, self.p)
            J = J.toarray() if sp.issparse(J) else np.asarray(J, dtype=float)
            self._cache[key] = J
        return J

    def _f(self, x: np.ndarray) -> np.ndarray:
        key = b"f" + x.tobytes()
        F = self._cache.get(key)
        if F is None:
            self.nfev += 1
            F = self.prob.rhs(x, self.p)
            self._cache[key] = F
        return F

    # -- real mixed derivatives -------------------------------------------------------------
    def _stencil(self, dirs: list[np.ndarray], h: float, last: np.ndarray | None) -> np.ndarray:
        j = len(dirs)
        signs, weights = _signs(j)
        points = self.x + h * (signs @ np.array(dirs))
        if last is None:
            vals = [self._f(xs) for xs in points]
        else:
            vals = [self._jac(xs) @ last for xs in points]
        return (weights @ np.array(vals)) / (2.0 * h) ** j

    def _real_mixed(self, dirs: list[np.ndarray], last: np.ndarray | None) -> np.ndarray:
        """Mixed derivative along real ``dirs`` (of ``J(.) last`` when ``last`` is given)."""
        norms = [float(np.linalg.norm(d)) for d in dirs]
        if any(nm == 0.0 for nm in norms):
            n = self.x.size
            return np.zeros(n, dtype=complex if last is not None else float)
        units = [d / nm for d, nm in zip(dirs, norms, strict=True)]
        if not units:  # order one with the Jacobian: a plain product
            assert last is not None
            return self.A @ last
        h = _step(len(units), self.scale, self.levels)
        # Richardson tableau on h, h/2, h/4 (even powers of h in the error expansion).
        col = [self._stencil(units, h / 2.0**i, last) for i in range(self.levels)]
        for level in range(1, self.levels):
            fac = 4.0**level
            col = [(fac * col[i + 1] - col[i]) / (fac - 1.0) for i in range(len(col) - 1)]
        return col[0] * float(np.prod(norms))

    def jacobian_derivative(self, *dirs: np.ndarray) -> np.ndarray:
        """The matrix ``d^j/dt1..dtj f_x(x + t1 d1 + ... + tj dj)`` along real ``dirs``.

        Needs the problem's Jacobian. ``M_(j+1)(d1, ..., dj, v)`` is this matrix times ``v``
        for every ``v`` at once (the same stencils and steps as :meth:`derivative`).
        """
        if self.prob.jac is None:
            raise ContinuationError("jacobian_derivative needs the problem's Jacobian")
        vecs = [np.asarray(d, dtype=float) for d in dirs]
        if not vecs:
            return self.A
        norms = [float(np.linalg.norm(d)) for d in vecs]
        n = self.x.size
        if any(nm == 0.0 for nm in norms):
            return np.zeros((n, n))
        units = [d / nm for d, nm in zip(vecs, norms, strict=True)]
        h = _step(len(units), self.scale, self.levels)
        signs, weights = _signs(len(units))
        col = []
        for i in range(self.levels):
            hi = h / 2.0**i
            points = self.x + hi * (signs @ np.array(units))
            stack = np.array([self._jac(xs) for xs in points])
            col.append(np.tensordot(weights, stack, axes=1) / (2.0 * hi) ** len(units))
        for level in range(1, self.levels):
            fac = 4.0**level
            col = [(fac * col[i + 1] - col[i]) / (fac - 1.0) for i in range(len(col) - 1)]
        return col[0] * float(np.prod(norms))

    def derivative(self, *vectors: np.ndarray) -> np.ndarray:
        """The symmetric ``k``-linear form ``M_k(v1, ..., vk)`` for complex or real vectors.

        ``k = len(vectors) >= 1``; ``M_1(v) = A v``. Returns a complex array when any
        argument is complex, else a real one.
        """
        vecs = [np.asarray(v) for v in vectors]
        if not vecs:
            raise ContinuationError("derivative needs at least one direction")
        n = self.x.size
        for v in vecs:
            if v.shape != (n,):
                raise ContinuationError(f"direction has shape {v.shape}, expected ({n},)")
        is_complex = any(np.iscomplexobj(v) and np.any(v.imag != 0) for v in vecs)
        use_jac = self.prob.jac is not None
        if len(vecs) == 1:
            return self.A @ vecs[0]
        if use_jac:
            tail = vecs[-1]
            last = tail.astype(complex) if is_complex else np.real(tail).astype(float)
            fd = vecs[:-1]
        else:
            fd, last = vecs, None  # type: ignore[assignment]
        # Expand the differenced arguments into real and imaginary parts. The real mixed
        # derivative is symmetric in its directions and odd in each: terms whose directions
        # agree up to order and signs (as in C(q, q, conj q)) are computed once.
        parts = [(np.real(v).astype(float), np.imag(v).astype(float)) for v in fd]
        out = np.zeros(n, dtype=complex)
        done: dict[tuple[bytes, ...], np.ndarray] = {}
        for choice in itertools.product((0, 1), repeat=len(parts)):
            dirs = [parts[i][c] for i, c in enumerate(choice)]
            if any(not np.any(d) for d in dirs):
                continue
            canon = [_canonical(d) for d in dirs]
            key = tuple(sorted(k for k, _ in canon))
            sign = float(np.prod([sg for _, sg in canon]))
            if key not in done:
                reps = [sg * d for d, (_, sg) in zip(dirs, canon, strict=True)]
                done[key] = self._real_mixed(reps, last)
            factor = 1j ** sum(choice)
            out += factor * sign * done[key]
        return out if is_complex else out.real

    def B(self, u: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Second derivative ``B(u, v)``."""
        return self.derivative(u, v)

    def C(self, u: np.ndarray, v: np.ndarray, w: np.ndarray) -> np.ndarray:
        """Third derivative ``C(u, v, w)``."""
        return self.derivative(u, v, w)

    def D(self, u: np.ndarray, v: np.ndarray, w: np.ndarray, z: np.ndarray) -> np.ndarray:
        """Fourth derivative ``D(u, v, w, z)``."""
        return self.derivative(u, v, w, z)

    def E(
        self, u: np.ndarray, v: np.ndarray, w: np.ndarray, z: np.ndarray, r: np.ndarray
    ) -> np.ndarray:
        """Fifth derivative ``E(u, v, w, z, r)``."""
        return self.derivative(u, v, w, z, r)


# -- critical eigenvectors -------------------------------------------------------------------
def _null_vector(M: np.ndarray) -> np.ndarray:
    """Unit right singular vector of the smallest singular value of ``M``."""
    _, _, vh = np.linalg.svd(M)
    return np.conj(vh[-1])


def _fix_phase(q: np.ndarray) -> np.ndarray:
    # Make the largest component real positive: a reproducible choice of the free phase.
    k = int(np.argmax(np.abs(q)))
    return q * (abs(q[k]) / q[k])


def hopf_vectors(A: np.ndarray, omega: float) -> tuple[np.ndarray, np.ndarray]:
    """Normalised Hopf eigenvectors ``q``, ``p`` of ``A`` at ``±i omega``.

    ``A q = i omega q``, ``A^T p = -i omega p``, ``<q, q> = 1``, ``<p, q> = 1``
    (``<a, b> = conj(a)^T b``); the largest component of ``q`` is real positive.
    """
    A = np.asarray(A, dtype=float)
    n = A.shape[0]
    if not (np.isfinite(omega) and omega > 0):
        raise ContinuationError(f"omega must be a positive finite number, got {omega!r}")
    eye = np.eye(n)
    q = _fix_phase(_null_vector(A - 1j * omega * eye))
    q = q / np.linalg.norm(q)
    pv = _null_vector(A.T + 1j * omega * eye)
    pv = pv / np.conj(_inner(pv, q))
    return q, pv


def fold_vectors(A: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Real null vectors at a fold: ``A q = 0``, ``A^T p = 0``, ``<q,q> = 1``, ``<p,q> = 1``.

    Near a Bogdanov-Takens point ``<p, q> -> 0`` and ``p`` grows without bound.
    """
    A = np.asarray(A, dtype=float)
    q = np.real(_null_vector(A))
    k = int(np.argmax(np.abs(q)))
    q = q * np.sign(q[k]) / np.linalg.norm(q)
    pv = np.real(_null_vector(A.T))
    pq = float(pv @ q)
    if pq == 0.0:
        raise ContinuationError("fold_vectors: <p, q> = 0 (a Bogdanov-Takens point)")
    return q, pv / pq


def bt_vectors(A: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Generalised null vectors ``q0, q1, p0, p1`` at a Bogdanov-Takens point.

    ``A q0 = 0``, ``A q1 = q0``, ``A^T p1 = 0``, ``A^T p0 = p1`` (solved with bordered
    systems, so they exist also slightly off the exact point), with ``<q0,q0> = 1``,
    ``<q0,q1> = 0``, ``<p0,q0> = <p1,q1> = 1``, ``<p0,q1> = 0``.
    """
    A = np.asarray(A, dtype=float)
    n = A.shape[0]
    q0 = np.real(_null_vector(A))
    k = int(np.argmax(np.abs(q0)))
    q0 = q0 * np.sign(q0[k]) / np.linalg.norm(q0)
    p1 = np.real(_null_vector(A.T))
    p1 = p1 / np.linalg.norm(p1)
    M = np.zeros((n + 1, n + 1))
    M[:n, :n] = A
    M[:n, n] = p1
    M[n, :n] = q0
    q1 = np.linalg.solve(M, np.append(q0, 0.0))[:n]
    Mt = np.zeros((n + 1, n + 1))
    Mt[:n, :n] = A.T
    Mt[:n, n] = q0
    Mt[n, :n] = p1
    p0 = np.linalg.solve(Mt, np.append(p1, 0.0))[:n]
    alpha = 1.0 / float(p1 @ q1)
    p1 = alpha * p1
    p0 = alpha * p0
    p0 = p0 - float(p0 @ q1) * p1
    p0 = p0 / float(p0 @ q0)
    return q0, q1, p0, p1


# -- coefficients ----------------------------------------------------------------------------
def _forms(prob: Problem, x: np.ndarray, p: np.ndarray, forms: MultilinearForms | None):
    if forms is not None:
        return forms
    x = np.asarray(x, dtype=float)
    p = np.asarray(p, dtype=float)
    if x.shape != (prob.n,):
        raise ContinuationError(f"x has shape {x.shape}, expected ({prob.n},)")
    if p.shape != (prob.m,):
        raise ContinuationError(f"p has shape {p.shape}, expected ({prob.m},)")
    return MultilinearForms(prob, x, p)


def _hopf_setup(prob, x, p, omega, q, pvec, forms):
    F = _forms(prob, x, p, forms)
    A = F.A
    if not (np.isfinite(omega) and omega > 0):
        raise ContinuationError(f"omega must be a positive finite number, got {omega!r}")
    if q is None or pvec is None:
        q, pvec = hopf_vectors(A, omega)
    else:
        q = np.asarray(q, dtype=complex)
        pvec = np.asarray(pvec, dtype=complex)
        n = A.shape[0]
        if q.shape != (n,) or pvec.shape != (n,):
            raise ContinuationError(
                f"q and pvec must have shape ({n},), got {q.shape} and {pvec.shape}"
            )
    return F, A, q, pvec


def first_lyapunov_coefficient(
    prob: Problem,
    x: np.ndarray,
    p: np.ndarray,
    omega: float,
    q: np.ndarray | None = None,
    pvec: np.ndarray | None = None,
    *,
    forms: MultilinearForms | None = None,
) -> float:
    """First Lyapunov coefficient ``l1`` at a Hopf point (MATCONT/Kuznetsov normalisation).

    ``l1 = (1/(2 w)) Re[<p, C(q,q,conj q)> - 2 <p, B(q, A^-1 B(q, conj q))>
    + <p, B(conj q, (2 i w I - A)^-1 B(q, q))>]`` with ``A q = i w q``, ``A^T p = -i w p``,
    ``<q,q> = 1``, ``<p,q> = 1``. The planar normal form with cubic coefficient ``sigma``
    (see the module docstring) has ``l1 = 2 sigma / w``; ``l1 < 0``: supercritical.

    Parameters
    ----------
    prob : Problem
    x, p : ndarray
        The Hopf point (state, full parameter vector).
    omega : float
        Angular frequency (rad per unit time), ``> 0``.
    q, pvec : ndarray, optional
        Normalised eigenvectors as above; computed from ``A`` when not given.
    forms : MultilinearForms, optional
        Reuse an existing evaluator at the same ``(x, p)``.

    Returns
    -------
    float
        ``l1`` (units: 1 / (time · state²) for the normalised ``q``).
    """
    F, A, q, pv = _hopf_setup(prob, x, p, omega, q, pvec, forms)
    n = A.shape[0]
    qb = np.conj(q)
    if prob.jac is not None:
        # With the Jacobian: B(q, .) and C(q, q, .) as matrices, from the derivatives of f_x
        # along Re q and Im q (one set of stencils serves every product below).
        a, b = q.real, q.imag
        Bq = F.jacobian_derivative(a) + 1j * F.jacobian_derivative(b)
        Cqq = (
            F.jacobian_derivative(a, a)
            - F.jacobian_derivative(b, b)
            + 2j * F.jacobian_derivative(a, b)
        )
        h20 = np.linalg.solve(2j * omega * np.eye(n) - A, Bq @ q)
        h11 = -np.linalg.solve(A, Bq @ qb)
        g21 = _inner(pv, Cqq @ qb + 2.0 * (Bq @ h11) + np.conj(Bq) @ h20)
        return float(g21.real / (2.0 * omega))
    h20 = np.linalg.solve(2j * omega * np.eye(n) - A, F.B(q, q))
    h11 = -np.linalg.solve(A, F.B(q, qb))
    g21 = _inner(pv, F.C(q, q, qb) + 2.0 * F.B(q, h11) + F.B(qb, h20))
    return float(g21.real / (2.0 * omega))


@dataclass(frozen=True)
class HopfCoefficients:
    """Normal-form coefficients at a Hopf point: ``z' = i w z + c1 z|z|^2 + c2 z|z|^4``."""

    omega: float
    c1: complex
    c2: complex

    @property
    def l1(self) -> float:
        """First Lyapunov coefficient ``Re(c1) / w``."""
        return self.c1.real / self.omega

    @property
    def l2(self) -> float:
        """Second Lyapunov coefficient ``Re(c2) / w`` (meaningful where ``l1 = 0``)."""
        return self.c2.real / self.omega


def hopf_coefficients(
    prob: Problem,
    x: np.ndarray,
    p: np.ndarray,
    omega: float,
    q: np.ndarray | None = None,
    pvec: np.ndarray | None = None,
    *,
    forms: MultilinearForms | None = None,
) -> HopfCoefficients:
    """``c1`` and ``c2`` of the Poincaré normal form at a Hopf point (Kuznetsov's method).

    Centre-manifold expansion ``x = z q + conj(z q) + sum h_jk z^j conj(z)^k / (j! k!)``
    with only the resonant terms kept in the normal form; ``h21`` is chosen with
    ``<p, h21> = 0``. ``l2 = Re(c2) / w`` equals Kuznetsov's ``Re(g32) / (12 w)`` at a
    generalised Hopf (Bautin) point, where ``Re(c1) = 0``. Needs derivatives up to order 5
    (finite differences of accuracy ~1e-7 for the fifth, see the module docstring).
    """
    F, A, q, pv = _hopf_setup(prob, x, p, omega, q, pvec, forms)
    n = A.shape[0]
    eye = np.eye(n)
    qb = np.conj(q)
    iw = 1j * omega
    B, C, D, E = F.B, F.C, F.D, F.E
    h20 = np.linalg.solve(2 * iw * eye - A, B(q, q))
    h11 = -np.linalg.solve(A, B(q, qb))
    r21 = C(q, q, qb) + B(qb, h20) + 2.0 * B(q, h11)
    c1 = 0.5 * _inner(pv, r21)
    # (i w I - A) h21 = r21 - 2 c1 q, singular but consistent; border with <p, h21> = 0.
    M = np.zeros((n + 1, n + 1), dtype=complex)
    M[:n, :n] = iw * eye - A
    M[:n, n] = q
    M[n, :n] = np.conj(pv)
    h21 = np.linalg.solve(M, np.append(r21 - 2.0 * c1 * q, 0.0))[:n]
    h30 = np.linalg.solve(3 * iw * eye - A, C(q, q, q) + 3.0 * B(q, h20))
    h20b, h21b = np.conj(h20), np.conj(h21)
    r31 = (
        B(qb, h30)
        + 3.0 * B(q, h21)
        + 3.0 * B(h20, h11)
        + 3.0 * C(q, qb, h20)
        + 3.0 * C(q, q, h11)
        + D(q, q, q, qb)
    )
    h31 = np.linalg.solve(2 * iw * eye - A, r31 - 6.0 * c1 * h20)
    r22 = (
        2.0 * B(qb, h21)
        + 2.0 * B(q, h21b)
        + 2.0 * B(h11, h11)
        + B(h20, h20b)
        + 4.0 * C(q, qb, h11)
        + C(qb, qb, h20)
        + C(q, q, h20b)
        + D(q, q, qb, qb)
    )
    h22 = np.linalg.solve(A, 4.0 * (c1 + np.conj(c1)) * h11 - r22)
    r32 = (
        6.0 * B(h11, h21)
        + 3.0 * B(h21b, h20)
        + B(h20b, h30)
        + 3.0 * B(q, h22)
        + 2.0 * B(qb, h31)
        + 6.0 * C(qb, h20, h11)
        + 6.0 * C(q, h11, h11)
        + 3.0 * C(q, h20, h20b)
        + 6.0 * C(q, qb, h21)
        + 3.0 * C(q, q, h21b)
        + C(qb, qb, h30)
        + 6.0 * D(q, q, qb, h11)
        + 3.0 * D(q, qb, qb, h20)
        + D(q, q, q, h20b)
        + E(q, q, q, qb, qb)
    )
    c2 = _inner(pv, r32) / 12.0
    return HopfCoefficients(omega=float(omega), c1=complex(c1), c2=complex(c2))


def second_lyapunov_coefficient(
    prob: Problem,
    x: np.ndarray,
    p: np.ndarray,
    omega: float,
    q: np.ndarray | None = None,
    pvec: np.ndarray | None = None,
    *,
    forms: MultilinearForms | None = None,
) -> float:
    """Second Lyapunov coefficient ``l2 = Re(c2) / w`` (Kuznetsov), see :func:`hopf_coefficients`.

    The planar normal form with quintic coefficient ``s`` has ``l2 = 4 s / w``.
    """
    return hopf_coefficients(prob, x, p, omega, q, pvec, forms=forms).l2


def cusp_coefficient(
    prob: Problem,
    x: np.ndarray,
    p: np.ndarray,
    q: np.ndarray | None = None,
    pvec: np.ndarray | None = None,
    *,
    forms: MultilinearForms | None = None,
) -> float:
    """Cusp normal-form coefficient ``c = (1/6) <p, C(q,q,q) + 3 B(q, h2)>``.

    ``A q = 0``, ``A^T p = 0``, ``<q,q> = 1``, ``<p,q> = 1``; ``h2`` solves
    ``A h2 = -(B(q,q) - <p,B(q,q)> q)`` (bordered). Normal form ``w' = b1 + b2 w + c w^3``:
    ``x' = b1 + b2 x - x^3`` gives ``c = -1``.
    """
    F = _forms(prob, x, p, forms)
    A = F.A
    n = A.shape[0]
    if q is None or pvec is None:
        q, pvec = fold_vectors(A)
    bqq = F.B(q, q)
    rhs = -(bqq - float(pvec @ bqq) * q)
    M = np.zeros((n + 1, n + 1))
    M[:n, :n] = A
    M[:n, n] = pvec
    M[n, :n] = q
    h2 = np.linalg.solve(M, np.append(rhs, 0.0))[:n]
    return float(pvec @ (F.C(q, q, q) + 3.0 * F.B(q, h2))) / 6.0


def bogdanov_takens_coefficients(
    prob: Problem,
    x: np.ndarray,
    p: np.ndarray,
    *,
    forms: MultilinearForms | None = None,
) -> tuple[float, float]:
    """``(a, b)`` of the Bogdanov-Takens normal form ``w0' = w1, w1' = a w0^2 + b w0 w1``.

    ``a = (1/2) <p1, B(q0,q0)>``, ``b = <p0, B(q0,q0)> + <p1, B(q0,q1)>`` with the vectors
    of :func:`bt_vectors`. The common sign of ``(a, b)`` depends on the sign of ``q0``
    (largest component of ``q0`` positive here).
    """
    F = _forms(prob, x, p, forms)
    q0, q1, p0, p1 = bt_vectors(F.A)
    b00 = F.B(q0, q0)
    a = 0.5 * float(p1 @ b00)
    b = float(p0 @ b00) + float(p1 @ F.B(q0, q1))
    return a, b
