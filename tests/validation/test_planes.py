"""Tests of the two-parameter study (validation.planes) and its figures.

References: the stored structure of spec_parameters() in tests/data/planes_reference.json and
of the shipped calibrated default in tests/data/planes_reference_default.json (both produced
by validation.planes.plane_structure through ``python tests/validation/test_planes.py
--write-reference DATE [spec|default]``; tolerance, reason and date per value), the
independent prototype of model_spec §8 (one-parameter folds/Hopf points at V0 = 60 and 72 m/s),
closed forms (crossings of a parabola), and the defining properties of the located points
checked with numpy's own eigenvalues (BT: double zero eigenvalue; CP: an extremum of V0 along
the fold curve; GH: a sign change of l1 along the Hopf curve).
"""

from __future__ import annotations

import itertools
import json
import math
from pathlib import Path

import numpy as np
import pytest

from reduced_model import default_parameter_path, default_parameters, spec_parameters
from validation.planes import (
    ATLAS_BRANCH_SETTINGS,
    CURVE_SETTINGS,
    AtlasInterval,
    PlaneCurve,
    plane_problem,
    plane_structure,
    two_parameter_study,
)

DATA = Path(__file__).parents[1] / "data"
REFERENCE = json.loads((DATA / "planes_reference.json").read_text("utf-8"))
DEFAULT_REFERENCE_PATH = DATA / "planes_reference_default.json"


def _sha256(path: Path) -> str:
    import hashlib

    return hashlib.sha256(path.read_bytes()).hexdigest()


def _require_default_reference() -> dict:
    # The default reference belongs to one version of default_uav.toml: a changed default
    # must regenerate it (a deliberate act), not silently compare against another set.
    ref = json.loads(DEFAULT_REFERENCE_PATH.read_text("utf-8"))
    got = _sha256(default_parameter_path())
    assert got == ref["parameters_sha256"], (
        "reduced_model/default_uav.toml changed since tests/data/planes_reference_default.json "
        "was written: regenerate it with python tests/validation/test_planes.py "
        "--write-reference YYYY-MM-DD default (and say why)"
    )
    return ref


@pytest.fixture(scope="module")
def v0_study():
    # One plane, narrowed to the window with CP, BT and GH of the spec set; coarse atlas.
    return two_parameter_study(
        spec_parameters(), planes=("V0",), atlas_points=6, sections={}, bounds={"V0": (55.0, 80.0)}
    )


@pytest.fixture(scope="module")
def failing_study():
    # C_m0 = 0.1 lifts the nose off at straight runs above ~84 m/s (trim: 82 m/s exists, 86 m/s
    # not, with the spec set): no trim exists there, so every curve that climbs in V0 must stop
    # part-way (the model raises; the study turns it into a failed evaluation) and the atlas
    # rows up there fail.
    return two_parameter_study(
        spec_parameters().replace(C_m0=0.1), planes=("V0",), atlas_points=5, sections={},
        bounds={"V0": (70.0, 110.0)},
    )  # fmt: skip


def _assert_structure(plane, case: dict) -> None:
    s = plane_structure(plane)
    for kind in ("LP", "HB"):
        assert [c["starts"] for c in s["curves"][kind]] == [
            c["starts"] for c in case["curves"][kind]
        ], kind
        # the end statuses as stored (the spec set's curves all end normally; a curve of the
        # default set that runs into the friction-regularised low-speed region stops there)
        assert [c["status"] for c in s["curves"][kind]] == [
            c["status"] for c in case["curves"][kind]
        ], kind
    assert s["codim2_counts"] == case["codim2_counts"]
    for got, ref in zip(s["codim2"], case["codim2"], strict=True):
        assert got["kind"] == ref["kind"]
        assert got["curves"] == ref["curves"]
        # stored references without the flag hold converged points only
        assert got["converged"] == ref.get("converged", True), (got, ref.get("converged"))
        for key in ("theta", "value", "V"):
            r = ref[key]
            assert abs(got[key] - r["value"]) <= r["tol"], (got["kind"], key, got[key], r)


def test_v0_plane_structure_matches_reference(v0_study):
    plane = v0_study.plane("V0")
    _assert_structure(plane, REFERENCE["cases"]["V0_55_80"])
    # LP1 and LP2 are on one fold curve (through the cusp): one curve, both starts
    (fold,) = plane.curves_of("LP")
    assert fold.starts == ("LP1", "LP2")


def test_located_points_have_their_defining_property(v0_study):
    plane = v0_study.plane("V0")
    prob, _ = plane_problem(spec_parameters(), 77.0)
    (fold,) = plane.curves_of("LP")
    (hopf,) = plane.curves_of("HB")
    (bt,) = plane.points_of("BT")
    (cp,) = plane.points_of("CP")
    (gh,) = plane.points_of("GH")
    # BT: two eigenvalues of f_x vanish (numpy eigenvalues at the located point)
    sp = next(s for s in fold.curve.special_points if s.kind == "BT")
    ev = np.linalg.eigvals(prob.jac_x(np.array(sp.x), np.array(sp.p)))
    scale = float(np.max(np.abs(ev)))
    small = np.sort(np.abs(ev))[:2]
    assert np.all(small <= 1e-6 * scale), (small, scale)
    # ... and there the Hopf curve turns into a neutral-saddle curve (kappa changes sign)
    k = int(np.flatnonzero(hopf.hopf[:-1] != hopf.hopf[1:])[0])
    assert (
        min(hopf.value[k], hopf.value[k + 1]) - 0.5
        <= bt.value
        <= max(hopf.value[k], hopf.value[k + 1]) + 0.5
    )
    # CP: V0 along the fold curve has its extremum there (the two fold sheets meet)
    i = int(np.argmin(np.abs(fold.theta - cp.theta) + np.abs(fold.value - cp.value) / 100.0))
    lo, hi = max(i - 5, 0), min(i + 6, len(fold))
    assert abs(np.min(fold.value[lo:hi]) - cp.value) <= 0.05
    # GH: l1 changes sign along the Hopf curve next to it
    l1 = hopf.l1
    flips = np.flatnonzero(np.isfinite(l1[:-1]) & np.isfinite(l1[1:]) & (l1[:-1] * l1[1:] < 0))
    assert any(abs(0.5 * (hopf.value[j] + hopf.value[j + 1]) - gh.value) <= 1.0 for j in flips)


def test_atlas_agrees_with_curves(v0_study):
    plane = v0_study.plane("V0")
    check = plane.check
    tol = REFERENCE["cases"]["V0_55_80"]["atlas_max_theta_error"]["value"]
    assert check.agrees, check.to_dict()
    assert check.max_theta_error <= tol
    # every atlas row's LPs and steering HBs were matched (6 rows: 55..80 m/s)
    n_points = sum(
        1 for r in plane.atlas.rows for p in r.points if p.kind == "LP" or p.mode == "steering"
    )
    assert len(check.matched) == n_points > 0


def test_atlas_rows_match_the_section8_prototype(v0_study):
    # model_spec §8 (independent prototype): V0 = 60: no fold, Hopf at 0.0101 @ 44.2 and
    # 0.0421 @ 19.5 m/s. The prototype uses a numerical Jacobian and rounds to 3 digits; at
    # 77 m/s the two codes agree to 1e-3, at 60 m/s within 3 %: tolerance 5 %.
    row = next(r for r in v0_study.plane("V0").atlas.rows if abs(r.value - 60.0) < 1e-9)
    assert row.theta_of("LP") == []
    hb = sorted(row.theta_of("HB"))
    assert len(hb) == 2
    assert hb[0] == pytest.approx(0.0101, rel=0.05)
    assert hb[1] == pytest.approx(0.0421, rel=0.05)
    # between the two Hopf points no steady turn is stable: a cycle or none
    kinds = {row.kind_at(t) for t in np.linspace(hb[0] + 1e-4, hb[1] - 1e-4, 5)}
    assert kinds <= {"cycle", "none"}
    assert row.kind_at(0.5 * hb[0]) == "one"


def test_atlas_intervals_cover_the_steering_range(v0_study):
    for row in v0_study.plane("V0").atlas.rows:
        assert row.status in ("ok", "partial")
        iv = row.intervals
        assert iv[0].theta_lo == 0.0 and iv[-1].theta_hi == pytest.approx(math.pi / 2)
        for a, b in itertools.pairwise(iv):
            assert a.theta_hi == b.theta_lo
            assert a.kind != b.kind or a.n_stable != b.n_stable  # merged when equal
        assert all(i.n_stable >= 0 for i in iv)


def test_failing_curves_keep_their_points(failing_study):
    plane = failing_study.plane("V0")
    assert plane.status == "partial"
    assert failing_study.status == "partial"
    assert plane.curves, "curves from the base branch must still be produced"
    for c in plane.curves:
        assert c.status == "partial", c.message
        assert "NEWTON_FAILED" in c.message
        assert len(c) > 10
        # the points up to the failure are kept; the failure is at or before the speed where
        # the trim stops existing (the turning states unload the nose earlier than the trim)
        assert 78.0 < float(np.max(c.value)) < 87.0
        assert float(np.min(c.value)) == pytest.approx(70.0)  # the other end is normal
    rows = {round(r.value, 3): r for r in plane.atlas.rows}
    assert rows[70.0].status == "ok" and rows[80.0].status == "ok"
    for v in (90.0, 100.0, 110.0):
        assert rows[v].status == "failed"
        assert "no straight-run trim" in rows[v].message
    # the atlas check runs on the rows that exist
    assert plane.check.agrees, plane.check.to_dict()


def test_figures_are_written_for_a_failed_plane(failing_study, tmp_path):
    from validation.figures_planes import write_plane_figures

    files = write_plane_figures(failing_study, tmp_path)
    assert {f.suffix for f in files} == {".png", ".svg"}
    for f in files:
        assert f.stat().st_size > 1000


def test_crossings_closed_form():
    # value = t^2 along theta = t: crossings of value = 0.3 at theta = ±sqrt(0.3). Linear
    # interpolation error bound: h_v^2 max|d2theta/dv2| / 8 with h_v ≈ 2 sqrt(0.3) h ≈ 0.011
    # and |d2theta/dv2| = 1 / (4 v^1.5) ≈ 1.52: 2.3e-5.
    t = np.linspace(-1.0, 1.0, 201)
    c = PlaneCurve("F1", "LP", ("LP1",), t, t**2, 10.0 + t, np.ones(t.size, bool),
                   np.full(t.size, np.nan), "ok", "")  # fmt: skip
    got = sorted(th for th, _ in c.crossings(0.3))
    assert got == pytest.approx([-math.sqrt(0.3), math.sqrt(0.3)], abs=2.5e-5)
    # a speed floor removes the crossing below it; the Hopf mask removes masked segments
    assert len(c.crossings(0.3, V_floor=10.0)) == 1
    hopf = t > 0.0
    ch = PlaneCurve("H1", "HB", ("HB1",), t, t**2, 10.0 + t, hopf, np.full(t.size, -1.0), "ok",
                    "")  # fmt: skip
    assert [round(th, 3) for th, _ in ch.crossings(0.3)] == [round(math.sqrt(0.3), 3)]
    assert c.in_range.sum() == (t >= 0).sum()


def test_interval_kinds():
    assert AtlasInterval(0, 1, 1).kind == "one"
    assert AtlasInterval(0, 1, 2).kind == "several"
    assert AtlasInterval(0, 1, 0).kind == "none"
    assert AtlasInterval(0, 1, 0, stable_cycle=True).kind == "cycle"
    assert AtlasInterval(0, 1, 1, stable_cycle=True).kind == "one"  # a stable turn coexists
    assert AtlasInterval(0, 1, 0, stop=True).kind == "stop"


def test_bad_input_is_refused():
    p = spec_parameters()
    with pytest.raises(ValueError, match="unknown plane 'speed'"):
        two_parameter_study(p, planes=("speed",))
    with pytest.raises(ValueError, match="atlas_points"):
        two_parameter_study(p, planes=("mu",), atlas_points=1)
    with pytest.raises(ValueError, match="V0 must be"):
        two_parameter_study(p, V0=-3.0)
    with pytest.raises(ValueError, match="bounds of 'mu'"):
        two_parameter_study(p, planes=("mu",), bounds={"mu": (0.05, 0.01)})


def test_plane_outside_its_bounds_is_skipped_with_a_note():
    st = two_parameter_study(spec_parameters(), planes=("mu",), atlas_points=None, sections={},
                             bounds={"mu": (0.03, 0.07)})  # fmt: skip
    assert st.planes == ()
    assert "outside [0.03, 0.07]: skipped" in st.message


@pytest.mark.slow
def test_full_study_structure_matches_reference():
    st = two_parameter_study(spec_parameters(), atlas_points=40)
    for name in ("V0", "rudder_area", "mu"):
        plane = st.plane(name)
        _assert_structure(plane, REFERENCE["cases"][f"{name}_full"])
        check = plane.check
        assert not check.atlas_only, (name, check.atlas_only)
        # crossings absent from the atlas branch may only lie on curves seeded inside the
        # plane (solution branches not connected to the straight trim at those values)
        seeded = {c.label for c in plane.curves if all("@" in s for s in c.starts)}
        assert {c[4] for c in check.curve_only} <= seeded, (name, check.curve_only)
        assert check.max_theta_error <= 2e-4 + 0.02 * 0.04  # rtol 2 % of θ ≲ 0.04 near folds


def test_dedupe_merges_a_curve_covered_later():
    # F1 stopped short (a piece of the parabola), F2 covers it and passes F1's start: one
    # curve remains, the longer, with both starts. H1 (other kind) is never merged with them.
    from validation.planes import _dedupe

    t = np.linspace(-1.0, 1.0, 201)
    mask = np.ones(t.size, bool)
    nan = np.full(t.size, np.nan)
    long = PlaneCurve("F2", "LP", ("LP2",), t, t**2, 10.0 + t, mask, nan, "ok", "")
    k = slice(120, 160)
    short = PlaneCurve("F1", "LP", ("LP1",), t[k], t[k] ** 2, 10.0 + t[k], mask[k], nan[k],
                       "partial", "")  # fmt: skip
    hopf = PlaneCurve("H1", "HB", ("HB1",), t, t**2, 10.0 + t, mask, nan, "ok", "")
    s = 0.35
    origin = {"F1": (s, s**2, 10.0 + s), "F2": (-0.8, 0.64, 9.2), "H1": (s, s**2, 10.0 + s)}
    out = _dedupe([short, long, hopf], origin)
    assert [c.label for c in out] == ["F2", "H1"]
    assert out[0].starts == ("LP2", "LP1")
    # a start off the curve (V differs) is not merged
    origin["F1"] = (s, s**2, 50.0)
    assert [c.label for c in _dedupe([short, long], origin)] == ["F1", "F2"]


# -- the shipped calibrated default (reference: planes_reference_default.json) ------------------
def _fd_jacobian(prob, x: np.ndarray, p: np.ndarray) -> np.ndarray:
    """Central differences of f in x (independent of the model's complex-step Jacobian)."""
    J = np.empty((x.size, x.size))
    for i in range(x.size):
        e = np.zeros(x.size)
        e[i] = 1e-6 * max(1.0, abs(x[i]))
        J[:, i] = (prob.rhs(x + e, p) - prob.rhs(x - e, p)) / (2.0 * e[i])
    return J


def _null_vectors(J: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Singular values (descending), right and left singular vectors of the smallest one."""
    u, sv, vh = np.linalg.svd(J)
    return sv, vh[-1], u[:, -1]


def _fold_coefficient(prob, x, p, v_ref) -> float:
    """Quadratic coefficient a = w'B(v,v)/2 of the fold normal form at a fold point (x, p).

    v, w: right and left null vectors of f_x (central differences), |v| = 1 oriented along
    ``v_ref``, w'v = 1; B(v,v) by a central second difference of f with step 1e-3 (rounding
    ~1e-8, truncation O(h^2)).
    """
    _, v, w = _null_vectors(_fd_jacobian(prob, x, p))
    v = v if v @ v_ref >= 0.0 else -v
    w = w / (w @ v)
    h = 1e-3
    B = (prob.rhs(x + h * v, p) + prob.rhs(x - h * v, p) - 2.0 * prob.rhs(x, p)) / h**2
    return 0.5 * float(w @ B)


@pytest.fixture(scope="module")
def default_lp1_fold():
    """The LP1 fold curve of the default set in a narrow V0 window, located afresh."""
    from continuation import continue_fold
    from validation.planes import _full_point

    local = _require_default_reference()["lp1_fold_local"]
    params = default_parameters()
    prob, _ = plane_problem(params, 77.0)
    from validation.study import steering_study

    base = steering_study(params, 77.0, cycles=False, settings=ATLAS_BRANCH_SETTINGS)
    sp = next(s for s in base.branch.special_points if s.label == "LP1")
    curve = continue_fold(
        prob, _full_point(sp, prob.p0), params=(0, 1),
        bounds=((-0.3, math.pi / 2), tuple(local["window"])), settings=CURVE_SETTINGS["V0"],
        direction="both",
    )  # fmt: skip
    return prob, curve, local


def _located(curve, kind: str):
    pts = [s for s in curve.special_points if s.kind == kind]
    assert len(pts) == 1, [(s.kind, s.p[:2]) for s in curve.special_points]
    return pts[0]


def test_default_bt_of_the_v0_plane_is_a_double_zero_with_one_jordan_block(default_lp1_fold):
    prob, curve, local = default_lp1_fold
    bt = _located(curve, "BT")
    ref = local["BT"]
    got = {"theta": float(bt.p[0]), "value": float(bt.p[1]), "V": float(np.hypot(*bt.x[:2]))}
    for key in ("theta", "value", "V"):
        assert abs(got[key] - ref[key]["value"]) <= ref[key]["tol"], (key, got[key], ref[key])
    x, p = np.array(bt.x), np.array(bt.p)
    J = _fd_jacobian(prob, x, p)
    sv, v, w = _null_vectors(J)
    # a fold: f_x singular (smallest singular value at the difference-quotient level 1e-10)
    assert sv[-1] <= 1e-10 * sv[0], sv[-3:] / sv[0]
    # geometric multiplicity 1: the next singular value is far from zero (measured 2e-5)
    assert sv[-2] >= 1e-6 * sv[0], sv[-3:] / sv[0]
    # the null vector is orthogonal to the left null vector: zero is a double eigenvalue with
    # a single Jordan block (a generalised eigenvector exists: J v1 = v solvable iff w'v = 0);
    # measured 6e-8, against 0.15 at the cusp of the same curve
    assert abs(w @ v) <= 1e-5
    # algebraic multiplicity 2: two eigenvalues at zero (a perturbed Jordan block splits them
    # by sqrt(perturbation): 1e-8 measured), the third well away (2e-4)
    ev = np.sort(np.abs(np.linalg.eigvals(J))) / np.max(np.abs(np.linalg.eigvals(J)))
    assert ev[1] <= 1e-6 and ev[2] >= 1e-5, ev[:3]
    # rank(J^2) = n - 2
    s2 = np.linalg.svd(J @ J, compute_uv=False)
    assert s2[-2] <= 1e-12 * s2[0] and s2[-3] >= 1e-9 * s2[0], s2[-3:] / s2[0]


def test_default_cp_of_the_v0_plane_is_a_fold_with_vanishing_quadratic_coefficient(
    default_lp1_fold,
):
    prob, curve, local = default_lp1_fold
    cp = _located(curve, "CP")
    ref = local["CP"]
    got = {"theta": float(cp.p[0]), "value": float(cp.p[1]), "V": float(np.hypot(*cp.x[:2]))}
    for key in ("theta", "value", "V"):
        assert abs(got[key] - ref[key]["value"]) <= ref[key]["tol"], (key, got[key], ref[key])
    x, p = np.array(cp.x), np.array(cp.p)
    sv, v_cp, w = _null_vectors(_fd_jacobian(prob, x, p))
    assert sv[-1] <= 1e-10 * sv[0]  # a fold
    assert abs(w @ v_cp) >= 1e-2  # not a BT (measured 0.15)
    a_cp = _fold_coefficient(prob, x, p, v_cp)
    k = cp.index
    a_lo = _fold_coefficient(prob, np.array(curve.x[k - 2]), np.array(curve.p[k - 2]), v_cp)
    a_hi = _fold_coefficient(prob, np.array(curve.x[k + 2]), np.array(curve.p[k + 2]), v_cp)
    # a changes sign across the cusp and vanishes there (measured |a_cp| 4e-8 against 1e-4
    # two curve points away on either side)
    assert a_lo * a_hi < 0.0, (a_lo, a_hi)
    assert abs(a_cp) <= 1e-2 * min(abs(a_lo), abs(a_hi)), (a_cp, a_lo, a_hi)
    # and V0 has its extremum along the fold there (the two fold sheets meet)
    v0 = np.asarray(curve.p)[:, 1]
    assert cp.p[1] <= min(v0[k - 2], v0[k + 2])


@pytest.mark.slow
def test_default_full_study_matches_its_reference():
    # ~150 s of CPU: the three planes of the shipped default with a 40-value atlas
    ref = _require_default_reference()
    from validation.paper import paper_facts

    st = two_parameter_study(default_parameters(), atlas_points=40)
    for name in ("V0", "rudder_area", "mu"):
        plane = st.plane(name)
        _assert_structure(plane, ref["cases"][f"{name}_full"])
        check = plane.check
        assert not check.atlas_only, (name, check.atlas_only)
        # every LP and steering HB of every atlas row lies on a curve, within the bound
        bound = ref["cases"][f"{name}_full"]["atlas_max_theta_error"]["value"]
        assert check.max_theta_error <= bound, (name, check.max_theta_error)
    facts = paper_facts(st)
    for key, mark in ref["landmarks"].items():
        got = _landmark(facts, key)
        if mark["value"] is None:
            assert got is None, (key, got)
            continue
        assert got is not None, key
        assert np.all(np.abs(np.subtract(got, mark["value"])) <= mark["tol"]), (key, got, mark)


def _landmark(facts: dict, key: str):
    """A landmark of the atlas from the paper facts: a number, a window (lo, hi) or None."""
    v = facts[key]
    if isinstance(v, dict):
        return v["value"]
    return None if v is None else (list(v) if isinstance(v, list | tuple) else v)


# -- regenerating the references (only for a deliberate model or engine change; say why) --------
def _write_reference(which: str, date: str) -> Path:  # pragma: no cover
    """Write planes_reference.json (``which="spec"``) or planes_reference_default.json."""

    def entry(v: float | None, tol: float, reason: str) -> dict:
        return {"value": v, "tol": tol, "reason": reason, "date": date}

    why_theta = (
        "located by Newton on the engine's defining system (residual 1e-10); 1e-5 rad allows "
        "engine changes of the secant start or of the curve discretisation"
    )

    def point(p: dict) -> dict:
        if not p["converged"]:
            # the engine's refinement stopped at its iteration cap: the value is the last
            # iterate inside the detecting step's bracket, reproducible only to its size
            why = (
                "not converged (the engine's refinement hit locate_max_iter): the last iterate"
                " inside the detecting bracket; 1e-3 rad / relative 1e-2 cover the bracket"
            )
            return {
                "kind": p["kind"], "curves": p["curves"], "converged": False,
                "theta": entry(p["theta"], 1e-3, why),
                "value": entry(p["value"], 1e-2 * abs(p["value"]), why),
                "V": entry(p["V"], 1e-2 * p["V"], why),
            }  # fmt: skip
        return {
            "kind": p["kind"],
            "curves": p["curves"],
            "converged": True,
            "theta": entry(p["theta"], 1e-5, why_theta),
            "value": entry(p["value"], 1e-4 * abs(p["value"]),
                           "as theta; relative 1e-4 of the parameter value"),
            "V": entry(p["V"], 1e-3 * p["V"], "speed at the point; relative 1e-3"),
        }  # fmt: skip

    def case(study, name: str, call: str, measured_bound: bool) -> dict:
        plane = study.plane(name)
        s = plane_structure(plane)
        if measured_bound:
            err = plane.check.max_theta_error
            bound = entry(max(2e-4, 2.0 * err), 0.0, "upper bound, not a value: twice the "
                          f"largest theta difference measured on {date} ({err:.2g} rad) between "
                          "an atlas row's Newton-located LP/HB and the linear interpolation of "
                          "the curve crossing, at least the check's own 2e-4")  # fmt: skip
        else:
            bound = entry(2e-4, 0.0, "upper bound, not a value: linear interpolation of a "
                          "curve crossing between curve points (ds_max 1) differs from the "
                          "Newton-located branch point by less than this (measured 3.6e-5 on "
                          "V0_55_80)")  # fmt: skip
        return {
            "call": call,
            "curves": s["curves"],
            "codim2_counts": s["codim2_counts"],
            "codim2": [point(p) for p in s["codim2"]],
            "atlas_max_theta_error": bound,
        }

    about = (
        "produced by validation.planes.plane_structure (python tests/validation/test_planes.py "
        "--write-reference DATE {which}); each number with its tolerance, reason and date. "
        "Codimension-2 points with theta in [0, pi/2] and V >= 0.5 m/s (the speed floor). "
        "Regenerate only for a deliberate model, parameter or engine change, and say why."
    )
    if which == "spec":
        path = DATA / "planes_reference.json"
        ref = {
            "_about": "Structure of the two-parameter planes of spec_parameters() (reduced_model/"
            "spec_uav.toml, never calibrated), " + about.format(which="spec"),
            "parameter_set": "spec_parameters()",
            "cases": {},
        }
        narrow = two_parameter_study(spec_parameters(), planes=("V0",), atlas_points=6,
                                     sections={}, bounds={"V0": (55.0, 80.0)})  # fmt: skip
        ref["cases"]["V0_55_80"] = case(
            narrow, "V0", "two_parameter_study(spec_parameters(), planes=('V0',), "
            "atlas_points=6, sections={}, bounds={'V0': (55.0, 80.0)})", False,
        )  # fmt: skip
        full = two_parameter_study(spec_parameters(), atlas_points=40)
        for name in ("V0", "rudder_area", "mu"):
            ref["cases"][f"{name}_full"] = case(
                full, name, "two_parameter_study(spec_parameters(), atlas_points=40)", False
            )
    elif which == "default":
        from validation.paper import paper_facts

        path = DATA / "planes_reference_default.json"
        ref = {
            "_about": "Structure of the two-parameter planes of the shipped calibrated default "
            "(reduced_model/default_uav.toml, identified by its SHA-256; the tests refuse a "
            "changed file), " + about.format(which="default") + " 'landmarks' are atlas "
            "facts of validation.paper.paper_facts (windows and merger values in the second "
            "parameter); 'lp1_fold_local' the BT and CP of the fold curve through LP1 for the "
            "fast local test.",
            "parameter_set": "default_parameters()",
            "parameters_file": default_parameter_path().name,
            "parameters_sha256": _sha256(default_parameter_path()),
            "cases": {},
        }
        full = two_parameter_study(default_parameters(), atlas_points=40)
        call = "two_parameter_study(default_parameters(), atlas_points=40)"
        for name in ("V0", "rudder_area", "mu"):
            ref["cases"][f"{name}_full"] = case(full, name, call, True)
        facts = paper_facts(full)
        marks = {}
        for key in ("V0_window_base_structure", "V0_window_two_HB", "V0_stable_all_below",
                    "V0_merger_up", "rudder_area_window_base_structure", "rudder_area_merger_up",
                    "mu_window_base_structure", "mu_merger_down", "mu_merger_up"):  # fmt: skip
            name = key.split("_window")[0].split("_stable")[0].split("_merger")[0]
            spacing = facts[f"{name}_atlas_spacing"]
            got = _landmark(facts, key)
            if got is None:
                marks[key] = entry(None, 0.0, f"absent in the atlas of {call} ({name} over its "
                                   "whole range): must stay absent")  # fmt: skip
            else:
                marks[key] = entry(got, spacing * (1.0 + 1e-9), "atlas landmark (edge between "
                                   f"rows {spacing:.4g} apart): a shift of the true edge across "
                                   "a row moves it by one spacing")  # fmt: skip
        ref["landmarks"] = marks
        # the BT and CP on the fast part of the LP1 fold curve (largest speed of each kind)
        plane = full.plane("V0")
        lp1 = next(c for c in plane.curves if "LP1" in c.starts)
        local = {}
        for kind in ("BT", "CP"):
            pts = [p for p in plane_structure(plane)["codim2"]
                   if p["kind"] == kind and lp1.label in p["curves"]]  # fmt: skip
            local[kind] = point(max(pts, key=lambda p: p["V"]))
        lo = min(local[k]["value"]["value"] for k in ("BT", "CP"))
        local["window"] = [math.floor(lo) - 2.5, 77.0]
        local["about"] = (
            "the fold curve from LP1 of the 77 m/s branch, continued in (theta, V0) over "
            "'window' only, must locate this BT and CP again (defining conditions checked "
            "with numpy in the default suite)"
        )
        ref["lp1_fold_local"] = local
    else:
        raise ValueError(f"which must be 'spec' or 'default', got {which!r}")
    path.write_text(json.dumps(ref, indent=1) + "\n", "utf-8")
    return path


if __name__ == "__main__":  # pragma: no cover
    import sys

    if len(sys.argv) in (3, 4) and sys.argv[1] == "--write-reference":
        print(_write_reference(sys.argv[3] if len(sys.argv) == 4 else "spec", sys.argv[2]))
    else:
        print("usage: python tests/validation/test_planes.py --write-reference YYYY-MM-DD "
              "[spec|default]")  # fmt: skip
