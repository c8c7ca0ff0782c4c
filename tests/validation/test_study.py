"""The one-parameter steering study (validation.study), its export, figures and command.

References: the independent prototype of model_spec.md §8 (spec_parameters(), uncalibrated) and
the stored values of tests/data/study_reference.json (each with a tolerance and a dated reason).
Independent checks: the Jacobian at every fold has a zero eigenvalue and at the Hopf point a
pair ±iω; the sign of l1 agrees with the side and stability of the cycle family; every stable
segment and stable cycle used by the figures is confirmed by a reduced-model time run.
"""

from __future__ import annotations

import csv
import itertools
import json
import math
from pathlib import Path

import numpy as np
import pytest

from continuation import Settings, assert_branch_consistent
from reduced_model import REDUCED_STATES, GroundModel, spec_parameters, state_index
from validation.study import (
    DEFAULT_CYCLE_SETTINGS,
    HopfMode,
    confirm_cycle,
    confirm_equilibrium,
    steering_share,
    steering_study,
)

REF = json.loads(
    (Path(__file__).resolve().parents[1] / "data" / "study_reference.json").read_text("utf-8")
)
SPEC = REF["spec_uncalibrated"]


@pytest.fixture(scope="module")
def study():
    """The spec set at 77 m/s with a short cycle family (20 orbits, about 5 s)."""
    return steering_study(
        spec_parameters(), V0=77.0, cycle_settings=DEFAULT_CYCLE_SETTINGS.replace(max_steps=20)
    )


def _rel(a: float, b: float) -> float:
    return abs(a - b) / abs(b)


# -- structure against the stored reference ---------------------------------------------------
def test_branch_invariants_and_stages(study):
    assert study.success, [s.to_dict() for s in study.stages]
    assert [s.name for s in study.stages] == ["trim", "branch", "cycles"]
    assert_branch_consistent(study.branch, check_special_changes=False)
    # the diagram is cut at the first point below the speed floor, and only there
    assert study.V.min() >= study.V_floor
    assert study.V[-1] < 1.05  # the slow branch runs down toward V -> 0 (model_spec §8)
    assert "V_floor" in study.stage("branch").message
    for name in ("theta", "V", "x", "stable", "n_unstable"):
        assert not getattr(study, name).flags.writeable


def test_counts_kinds_and_segment_stability(study):
    ref = SPEC["structure"]
    assert [p.kind for p in study.special_points] == ref["kinds"]
    assert [p.label for p in study.special_points] == ref["labels"]
    assert all(p.converged for p in study.special_points)
    got = [(s.label, s.stable, s.n_unstable) for s in study.segments]
    want = [(s["label"], s["stable"], s["n_unstable"]) for s in ref["segments"]]
    assert got == want
    assert all(s.uniform for s in study.segments)
    for label, cls in ref["hopf"].items():
        hb = study.point(label)
        assert hb.mode == cls["mode"]
        assert hb.criticality == cls["criticality"]
    # each point joins the segments on its sides, with the counts changing by 1 (LP) or 2 (HB)
    for p in study.special_points:
        assert abs(p.unstable_after - p.unstable_before) == (2 if p.kind == "HB" else 1)
    # segments end at every fold, so each is monotone in theta (used by the figure regions)
    for s in study.segments:
        d = np.diff(study.theta[s.start : s.stop])
        assert np.all(d >= -1e-12) or np.all(d <= 1e-12), s.label


def test_located_points_are_what_they_claim(study):
    """Independent of the engine's test functions: eigenvalues of the exact Jacobian."""
    model = GroundModel(study.params)
    for p in study.special_points:
        lam = np.linalg.eigvals(model.jacobian(p.x, steer_angle=p.theta))
        assert np.linalg.norm(model.rhs(p.x, steer_angle=p.theta)) < 1e-8
        if p.kind == "LP":
            assert np.min(np.abs(lam)) < 1e-8 * np.max(np.abs(lam))
        else:
            k = np.argmin(np.abs(lam - 1j * p.omega))
            assert abs(lam[k].real) < 1e-8 and abs(lam[k].imag - p.omega) < 1e-8


def test_matches_prototype_of_section_8(study):
    proto = SPEC["prototype_points"]
    rtol = proto["rtol"]
    for label in ("LP1", "LP2"):
        ref = proto[label]
        p = study.point(label)
        # our fold, rounded as the prototype printed it
        assert abs(p.theta - ref["theta"]) <= ref["theta_print_halfunit"]
        # the prototype's point lies on our branch: our theta at its speed, within 1e-3 of ours
        th = study.theta_at_speed(ref["V"], near=p.theta)
        assert _rel(th, p.theta) < rtol, (label, th, p.theta)
        assert abs(th - ref["theta"]) <= ref["theta_print_halfunit"]
    # The fold speeds themselves (ours 67.00 and 39.79 against 66.9 and 39.5) are not compared:
    # both folds are flat in theta, so a 1e-4 relative change of theta moves V by 0.1-0.3 m/s
    # (see the JSON); the point-on-branch test above is the well-conditioned comparison.
    hb = study.point("HB1")
    ref = proto["HB1"]
    # the prototype's Hopf point lies on our branch (speed at its theta), to 1e-3
    for theta in (0.1865, 0.187):
        V = study.speed_at_theta(theta, near_V=hb.V)
        assert _rel(V, ref["V"]) < rtol
    assert abs(hb.V - ref["V"]) <= ref["V_print_halfunit"]
    assert abs(hb.omega - ref["omega"]) <= ref["omega_print_halfunit"]
    # documented difference: the Hopf angle itself
    diff = SPEC["documented_differences"]["HB1_theta"]
    assert _rel(hb.theta, diff["prototype"][0]) < diff["rtol"]


def test_documented_hopf_difference_is_in_the_damping(study):
    """At the prototype's Hopf angle our slow pair is already damped by 0.5-0.7 % of ω."""
    model = GroundModel(study.params)
    hb = study.point("HB1")
    for theta, (lo, hi) in ((0.1865, (-0.003, -0.0015)), (0.187, (-0.004, -0.0025))):
        i = int(np.argmin(np.abs(study.theta - theta) + 1e3 * (study.V < 8.0)))
        res = model.equilibrium(study.x[i], steer_angle=theta)
        assert res.converged
        lam = res.eigenvalues[np.argmin(np.abs(res.eigenvalues - 1j * hb.omega))]
        assert lo < lam.real < hi, (theta, lam)


def test_own_values_regression(study):
    ours = SPEC["ours"]
    lp1, lp2, hb = study.point("LP1"), study.point("LP2"), study.point("HB1")
    assert _rel(lp1.theta, ours["LP1"]["theta"]) < ours["LP1"]["rtol"]
    assert _rel(lp1.V, ours["LP1"]["V"]) < ours["LP1"]["rtol"]
    assert _rel(lp2.theta, ours["LP2"]["theta"]) < ours["LP2"]["theta_rtol"]
    assert _rel(lp2.V, ours["LP2"]["V"]) < ours["LP2"]["V_rtol"]
    assert _rel(hb.theta, ours["HB1"]["theta"]) < ours["HB1"]["rtol"]
    assert _rel(hb.V, ours["HB1"]["V"]) < ours["HB1"]["rtol"]
    assert _rel(hb.omega, ours["HB1"]["omega"]) < ours["HB1"]["rtol"]
    assert _rel(hb.l1, ours["HB1"]["l1"]) < ours["HB1"]["l1_rtol"]


# -- cycles --------------------------------------------------------------------------------
def test_cycle_family_consistent_with_l1(study):
    hb = study.point("HB1")
    (fam,) = study.cycles
    assert fam.hopf_label == "HB1" and len(fam) == 20
    assert fam.status == "ok"
    assert np.all(fam.stability_known)
    # supercritical Hopf, equilibrium stable for theta > theta_HB: stable cycles for theta < it
    assert np.all(fam.theta < hb.theta + 1e-9)
    assert np.all(fam.stable[:10])
    # near the Hopf point the period tends to 2 pi / omega and the orbit shrinks onto the point
    assert _rel(fam.period[0], 2 * math.pi / hb.omega) < 0.01
    assert fam.V_min[0] < hb.V < fam.V_max[0]
    assert fam.V_max[0] - fam.V_min[0] < 0.3
    # the family grows: speed range and period increase along it
    assert fam.V_max[-1] - fam.V_min[-1] > 5 * (fam.V_max[0] - fam.V_min[0])
    assert fam.period[-1] > fam.period[0]
    for k in (0, len(fam) - 1):
        assert fam.V_min[k] <= fam.V_mean[k] <= fam.V_max[k]
        assert fam.beta_min[k] <= fam.beta_mean[k] <= fam.beta_max[k]
        assert fam.r_min[k] <= fam.r_mean[k] <= fam.r_max[k]
        # min/max from the uniform time samples agree with the engine's polynomial extremes
        lo, hi = fam.branch.min_max(k)
        u = state_index("u")
        assert fam.V_max[k] <= math.hypot(hi[u], max(abs(lo[1]), abs(hi[1]))) + 1e-9


# -- time-run confirmations ---------------------------------------------------------------------
def test_stable_segments_confirmed_by_time_runs(study):
    for label in ("L1", "L4"):
        seg = study.segment(label)
        i = seg.start + (seg.stop - seg.start) // 3
        c = confirm_equilibrium(study, i, t_end=200.0)
        assert c.confirmed, c.message


def test_unstable_segment_departs(study):
    """Negative control of the confirmation: a point of L3 (two unstable eigenvalues)."""
    seg = study.segment("L3")
    c = confirm_equilibrium(study, (seg.start + seg.stop) // 2, t_end=200.0)
    assert not c.confirmed, c.message


def test_stable_cycle_confirmed_by_time_run(study):
    (fam,) = study.cycles
    k = len(fam) - 1
    assert fam.stable[k]
    c = confirm_cycle(study, fam, k, n_periods=5.0)
    assert c.confirmed, c.message


# -- robustness -------------------------------------------------------------------------------
def test_failure_part_way_keeps_the_diagram(tmp_path):
    """Near-discontinuous friction and slip (eps 1e-6 m/s) without a speed floor: the corrector
    fails near V ~ 1 m/s on the slow branch, after LP1, LP2 and HB1."""
    params = spec_parameters().replace(eps_v=1e-6, eps_b=1e-6)
    s = steering_study(params, V_floor=0.0, cycles=False)
    assert not s.success
    st = s.stage("branch")
    assert st.status == "partial"
    assert "NEWTON_FAILED" in st.message and "theta =" in st.message and "points kept" in st.message
    assert [p.label for p in s.special_points] == ["LP1", "LP2", "HB1"]
    assert s.theta[-1] < math.pi / 2 and len(s) > 1000
    assert f"{s.theta[-1]:.6g}" in st.message
    doc = s.special_points_json()
    assert doc["stages"][1]["status"] == "partial"
    from validation.figures import plot_fig4

    files = plot_fig4(s, tmp_path / "fig4.png")
    assert all(f.stat().st_size > 1000 for f in files)


def test_trim_failure_is_a_result():
    s = steering_study(spec_parameters().replace(C_m0=0.5), cycles=False)
    assert s.stage("trim").status == "failed"
    assert "V0 = 77" in s.stage("trim").message
    assert s.stage("branch").status == "skipped"
    assert len(s) == 0 and s.special_points == ()


@pytest.mark.parametrize(
    "kw, field",
    [
        ({"V0": -1.0}, "V0"),
        ({"theta_bounds": (0.1, 0.5)}, "theta_bounds"),
        ({"theta_bounds": (0.0, 2.0)}, "theta_bounds"),
        ({"V_floor": 100.0}, "V_floor"),
    ],
)
def test_bad_input_names_the_field(kw, field):
    with pytest.raises(ValueError, match=field):
        steering_study(spec_parameters(), **kw)


# -- Hopf classification ------------------------------------------------------------------------
def test_steering_share_measure():
    params = spec_parameters()
    n = len(REDUCED_STATES)
    for name, expect in (("u", 1.0), ("r", 1.0), ("w", 0.0), ("s_n", 0.0), ("phi", 0.0)):
        q = np.zeros(n, complex)
        q[state_index(name)] = 1.0
        assert steering_share(q, params, 0.5) == expect
    rng = np.random.default_rng(3)
    q = rng.normal(size=n) + 1j * rng.normal(size=n)
    share = steering_share(q, params, 2.0)
    assert 0.0 < share < 1.0
    # invariant to the complex scaling of the eigenvector
    assert steering_share((0.3 - 2j) * q, params, 2.0) == pytest.approx(share, rel=1e-12)
    assert math.isnan(steering_share(np.zeros(n), params, 1.0))


def test_suspension_hopfs_without_linear_strut_damping():
    ref = REF["spec_no_linear_strut_damping"]
    params = spec_parameters().replace(**ref["changes"])
    s = steering_study(params, cycles=False, theta_bounds=(0.0, 1.0))
    hbs = s.points("HB")
    susp = [p for p in hbs if p.mode == HopfMode.SUSPENSION]
    steer = [p for p in hbs if p.mode == HopfMode.STEERING]
    for theta in ref["suspension_hopf_thetas"]:
        near = [p for p in susp if abs(p.theta - theta) < ref["theta_abs_tol"]]
        assert len(near) == 1, (theta, [(p.theta, p.mode) for p in hbs])
        assert near[0].steering_share < 0.2
        assert near[0].omega > 3.0  # a fast heave/pitch/roll mode, not the 0.47 rad/s one
    (sh,) = steer
    assert abs(sh.theta - ref["steering_hopf_theta"]) < 1e-3
    assert sh.steering_share > 0.9


# -- export, command ----------------------------------------------------------------------------
def test_rows_and_json_export(study):
    rows = study.to_rows()
    assert len(rows) == len(study)
    assert list(rows[0])[:3] == ["steer_angle", "V", "beta_deg"]
    assert set(REDUCED_STATES) <= set(rows[0])
    i = study.point("LP2").index
    assert rows[i]["theta"] == study.x[i, state_index("theta")]  # pitch, not steering
    assert rows[i]["steer_angle"] == study.theta[i]
    doc = json.loads(json.dumps(study.special_points_json()))
    hb = next(p for p in doc["points"] if p["label"] == "HB1")
    assert hb["kind"] == "HB" and hb["parameters"]["steer_angle"] == study.point("HB1").theta
    assert hb["l1"] < 0 and hb["mode"] == "steering" and hb["converged"] is True
    assert [s["label"] for s in doc["segments"]] == ["L1", "L2", "L3", "L4"]


def test_continue_command_writes_files(tmp_path, capsys):
    from validation.cmd_continue import main

    out = tmp_path / "run"
    spec_file = Path(__file__).resolve().parents[2] / "reduced_model" / "spec_uav.toml"
    rc = main(["--params", str(spec_file), "--out", str(out), "--no-cycles", "--no-runs",
               "--theta-max", "0.3"])  # fmt: skip
    assert rc == 0
    captured = capsys.readouterr()
    assert "uavbif continue: branch:" in captured.err and "V =" in captured.err
    assert "HB1" in captured.out
    with (out / "branch.csv").open() as fh:
        table = list(csv.reader(fh))
    assert table[0][:3] == ["steer_angle [rad]", "V [m/s]", "beta_deg [deg]"]
    assert float(table[1][1]) == pytest.approx(77.0, rel=1e-12)
    doc = json.loads((out / "special_points.json").read_text())
    assert [p["label"] for p in doc["points"]] == ["LP1", "LP2", "HB1"]
    for name in ("fig4.png", "fig4.svg", "fig4_log.png", "fig4_log.svg"):
        assert (out / name).stat().st_size > 1000
    assert not (out / "fig5.png").exists()


def test_continue_command_bad_input(tmp_path, capsys):
    from validation.cmd_continue import main

    assert main(["--v-floor", "-1", "--out", str(tmp_path)]) == 2
    assert "--v-floor" in capsys.readouterr().err
    assert main(["--theta-max", "3", "--out", str(tmp_path)]) == 2
    assert main(["--params", str(tmp_path / "missing.toml"), "--out", str(tmp_path)]) == 2


@pytest.mark.slow
def test_full_study_with_figures(tmp_path):
    """Default settings (110 orbits), Fig. 4 and the Fig. 5 runs, each run's kind checked."""
    from validation.figures import final_motion_runs, plot_fig4, plot_fig5

    s = steering_study(spec_parameters(), settings=Settings(ds=1e-3, ds_max=0.05, max_steps=4000))
    assert s.success
    (fam,) = s.cycles
    assert len(fam) >= 60
    # the long near-canard orbits carry untrusted multipliers (n_unstable -1): a time run
    # decides their stability
    if not fam.stability_known[-1]:
        c = confirm_cycle(s, fam, len(fam) - 1, n_periods=6.0)
        assert c.confirmed, c.message
    runs = final_motion_runs(s)
    kinds = {r.kind: r for r in runs}
    assert set(kinds) == {"fast large circle", "slow small circle", "periodic"}
    assert kinds["slow small circle"].outcome_kind == "steady"
    assert kinds["periodic"].outcome_kind == "periodic"
    assert kinds["fast large circle"].turn_radius > 1000.0
    assert kinds["slow small circle"].turn_radius < 20.0
    assert plot_fig4(s, tmp_path / "f4.png") and plot_fig5(runs, tmp_path / "f5.png")


def test_attractor_labels_only_settled_runs_land_on_a_segment(study):
    """The classes of a finished run: a run still moving at its last time is 'not settled'
    even when its speed happens to match a stable segment there; only a steady run gets a
    segment, and a steady run off every stable segment is 'steady off branch'."""
    from validation.study import NOT_SETTLED, OFF_BRANCH, _attractor_label

    theta = 0.003
    V_l1 = study.speed_at_theta(theta, near_V=76.0)
    assert _attractor_label(study, theta, (True, "completed", "steady", "", V_l1, 900.0)) == "L1"
    moving = (True, "completed", "transient", "not settled by t = 500 s", V_l1, 500.0)
    assert _attractor_label(study, theta, moving) == NOT_SETTLED
    off = (True, "completed", "steady", "", 0.5 * V_l1, 900.0)
    assert _attractor_label(study, theta, off) == OFF_BRANCH
    assert _attractor_label(study, theta, (False, "liftoff", "failed", "", 60.0, 3.0)) == "liftoff"
    per = (True, "completed", "periodic", "", V_l1, 900.0)
    assert _attractor_label(study, theta, per) == "periodic"


@pytest.mark.slow
def test_attractor_runs_for_fig4(study, tmp_path):
    """Two manoeuvres from a straight run at V0: a small step ends on the fast stable branch
    L1 (at the branch's speed for that angle); a 0.1 rad step lifts the inner main wheel (the
    spec set's short track and high CG, model_spec §8)."""
    from validation.figures import plot_fig4
    from validation.study import attractor_map

    runs = attractor_map(study, [0.003, 0.1])
    fast, big = runs
    assert fast.settled and fast.attractor == "L1", fast.message
    assert fast.t_final < 3000.0  # stopped once settled
    V_branch = study.speed_at_theta(0.003, near_V=76.0)
    assert abs(fast.V_final - V_branch) < 0.02 * V_branch
    assert big.attractor == "liftoff", big.message
    files = plot_fig4(study, tmp_path / "f4.png", attractors=runs)
    assert all(f.stat().st_size > 1000 for f in files)


def test_registered_in_the_uavbif_cli(tmp_path, capsys):
    from validation.cli import main

    assert main(["continue", "--theta-max", "-1", "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("uavbif continue: error:") and "--theta-max" in err
    assert len(err.strip().splitlines()) == 1


def test_segment_ranges_and_regions_meet_at_the_special_points(study):
    """Segments' θ ranges include their bounding special points (which lie between branch
    points), so the Fig. 4 regions start and end exactly at LP/HB and at the cycle window."""
    from validation.figures import stability_regions, stable_cycle_window

    at = {p.label: p.theta for p in study.special_points}
    for seg in study.segments:
        for lab in (seg.left, seg.right):
            if lab in at:
                assert min(abs(at[lab] - e) for e in seg.theta_range) <= 1e-12, (seg, lab)
    for a, b in zip(study.segments[:-1], study.segments[1:], strict=True):
        assert a.right == b.left
        assert set(a.theta_range) & set(b.theta_range) == {at[a.right]}
    (fam,) = study.cycles
    window = stable_cycle_window(study, fam)
    assert window is not None and window[1] == at["HB1"]  # the family starts stable at HB1
    regions = stability_regions(study)
    for (_, b, _), (c, _, _) in itertools.pairwise(regions):
        assert b == c  # contiguous
    edges = {b for _, b, _ in regions[:-1]}
    assert edges <= set(at.values()) | set(window), (edges, at, window)
    # right of HB1 the steady turn L4 is stable, left of it (down to the window) the cycle
    kinds = {k for a, b, k in regions if a < at["HB1"] < b}
    assert not kinds  # HB1 is an edge, not inside a region
    right = next(k for a, b, k in regions if a == at["HB1"])
    left = next(k for a, b, k in regions if b == at["HB1"])
    assert right == "one stable turn" and left == "stable limit cycle"


def test_cycles_csv_stability_is_a_word_consistent_with_the_json(tmp_path):
    """An orbit with untrusted multipliers is 'unknown' in cycles.csv and the JSON, never 0."""
    from validation.cmd_continue import write_cycles_csv
    from validation.study import CycleFamily

    n_u = np.array([0, 2, -1])
    z = np.array([1.0, 2.0, 3.0])
    fam = CycleFamily(
        hopf_label="HB1", branch=None, theta=np.array([0.5, 0.51, 0.52]), period=z,
        n_unstable=n_u, stable=n_u == 0, V_min=z, V_max=z, V_mean=z, beta_min=z, beta_max=z,
        beta_mean=z, r_min=z, r_max=z, r_mean=z, status="ok", message="",
    )  # fmt: skip
    doc = json.loads(json.dumps(fam.to_dict()))
    assert [o["stability"] for o in doc["orbits"]] == ["stable", "unstable", "unknown"]
    assert [o["stable"] for o in doc["orbits"]] == [True, False, None]
    write_cycles_csv(fam.to_rows(), tmp_path / "cycles.csv")
    with (tmp_path / "cycles.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    assert [r["stability"] for r in rows] == [o["stability"] for o in doc["orbits"]]
    assert [int(r["n_unstable"]) for r in rows] == [0, 2, -1]
    assert "stable" not in rows[0]


@pytest.mark.slow
def test_shipped_set_cycle_family_continues_to_its_end():
    """Shipped set at 77 m/s with the default cycle settings: the family from the steering
    Hopf point is continued to max_steps or the period bound (no corrector failure on the
    relaxation orbits, which 40 mesh intervals hit), it starts stable, and its last trusted
    stable orbit is confirmed by a time run (independent of the Floquet multipliers)."""
    from reduced_model import default_parameter_path, load_parameters

    s = steering_study(load_parameters(default_parameter_path()), V0=77.0)
    hbs = [p for p in s.points("HB") if p.mode == HopfMode.STEERING]
    assert len(s.cycles) == len(hbs) >= 1
    fam = s.cycles[0]
    assert fam.status == "ok", fam.message
    assert "NEWTON_FAILED" not in s.stage("cycles").message
    assert len(fam) == DEFAULT_CYCLE_SETTINGS.max_steps or "period" in fam.message
    assert fam.stable[0]
    k = int(np.flatnonzero(fam.stable)[-1])
    assert k > len(fam) // 2
    c = confirm_cycle(s, fam, k, n_periods=6.0)
    assert c.confirmed, c.message
    # Fig. 5's periodic panel is a real turn-in from a straight run, and it ends on the
    # computed cycle at its θ (speed range interpolated along the family)
    from reduced_model import classify
    from validation.figures import final_motion_runs, stable_cycle_window

    (per,) = [r for r in final_motion_runs(s) if r.kind == "periodic"]
    assert per.test_point is not None and per.outcome_kind == "periodic", per.outcome_message
    lo, hi = stable_cycle_window(s, fam)
    assert lo < per.theta < hi
    oc = classify(per.run, window=per.final_window[1] - per.final_window[0])
    order = np.argsort(fam.theta)
    for got, ref in ((oc.minimum["V"], fam.V_min), (oc.maximum["V"], fam.V_max)):
        want = float(np.interp(per.theta, fam.theta[order], ref[order]))
        assert abs(got - want) < 0.05, (got, want)


def test_fig4_labels_do_not_overlap():
    """Crowded special points (as HB1, LP3, LP4 and their segments on the shipped set): the
    placement gives every label its own box."""
    from matplotlib.figure import Figure

    from validation.figures import _place_labels

    fig = Figure(figsize=(6, 4), layout="constrained")
    ax = fig.add_subplot()
    x = np.linspace(0.5, 0.9, 200)
    y = 6.0 + 8.0 * np.exp(-(((x - 0.64) / 0.02) ** 2))
    ax.plot(x, y)
    ax.set_xlim(0, 1.6)
    ax.set_ylim(0, 80)
    pts = [("HB1", 0.578, 6.2, "b"), ("LP4", 0.6365, 12.9, "r"), ("LP3", 0.836, 5.2, "r")]
    segs = [("L4", x[:100], y[:100]), ("L5", x[100:], y[100:])]
    _place_labels(fig, ax, pts, segs, [np.column_stack([x, y])])
    r = fig.canvas.get_renderer()
    boxes = [t.get_window_extent(r) for t in ax.texts]
    assert len(boxes) == 5
    for i, a in enumerate(boxes):
        for b in boxes[i + 1 :]:
            assert not a.overlaps(b), (a, b)
