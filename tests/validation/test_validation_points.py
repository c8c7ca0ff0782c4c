"""The A–H suite (issue 6): every chosen point's three witnesses agree on the default set.

The steering study and the eight points are computed once per session (continuation, reduced
check runs, multibody runs in two worker processes, ~3 minutes); each point is then a test
with the tolerances of ``validation.harness.TOLERANCES`` (steady speed 0.5 %, yaw rate 1 %,
sideslip 0.2°; cycle extremes 3 %, period 2 %; the attractor's kind and branch); the kicked
steady turns' dominant modes (5 %) and the Hopf sign check are in the result's mode summary.
Every expected value comes from the study (the regions, the equilibria, V0), not from one
parameter set. The negative test breaks the multibody witness on purpose (lateral tyre
curves scaled by 0.5 through ``tyre_n_kf``/``tyre_m_kf``) and asserts that the agreement
checks then fail. A stable cycle region is exercised on the spec set by
``test_harness.py::test_cycle_region_gets_a_point_whose_runs_land_on_the_cycle`` (slow).
"""

from __future__ import annotations

import math

import pytest

from reduced_model import default_parameters
from validation import harness as H

NAMES = tuple("ABCDEFGH")


@pytest.fixture(scope="session")
def validation_result() -> H.ValidationResult:
    return H.validate(default_parameters(), workers=2)


def _result(vr: H.ValidationResult, name: str) -> H.PointResult:
    for r in vr.results:
        if r.point.name == name:
            return r
    pytest.fail(f"point {name} was not chosen: {list(vr.notes)}")


def test_eight_points_cover_every_region(validation_result) -> None:
    """Eight points; every steady-turn region of the diagram has one, the slow large-angle
    branch included; a cycle region has one, or the notes (and the report) say why not (with
    the previous default E2 the stable cycles lived in a ~1e-4 rad window where every turn-in
    braked the aircraft to rest)."""
    vr = validation_result
    assert [p.name for p in vr.points] == list(NAMES), vr.notes
    regions = H._regions(vr.study)
    covered = {p.prediction.region for p in vr.points if p.prediction is not None}
    steady = {r.label for r in regions if r.kind == "steady"}
    assert steady <= covered, (steady - covered, vr.notes)
    for r in regions:
        if r.label not in covered:
            assert any(f"region {r.label} " in n and "has no point" in n for n in vr.notes)


def test_fast_branch_holds_the_papers_A_and_B(validation_result) -> None:
    """A and B share an angle on the fast branch from the straight run, as in [Y21]: A starts
    just below the steady speed, B at the paper's 45 m/s of 77 (scaled with V0) and reaches
    the branch by accelerating for several time constants of its speed mode."""
    vr = validation_result
    first = vr.study.segments[0].label
    A, B = _result(vr, "A"), _result(vr, "B")
    for r in (A, B):
        assert r.point.prediction.region == first
    assert A.point.steer_angle == B.point.steer_angle
    V_eq = A.point.prediction.values["V"]
    assert 0.95 * V_eq <= A.point.V_init < V_eq
    assert B.point.V_init == pytest.approx(H.PAPER_B_RATIO * float(vr.study.V0))
    # B's start is far below: the run is several speed-mode time constants long
    tau = 1.0 / H.slowest_rate(B.point.prediction)
    assert B.reduced_run.t[-1] > 4.0 * tau


def test_slow_turns_are_judged_on_a_window_of_half_their_time_constant(validation_result) -> None:
    """Points whose slowest mode decays slowly (the large-angle branch, tau of 200-1000 s) are
    classified steady over at least 0.5 tau, in both runs, and the runs stopped on their own
    before the longest allowed run (nothing cut short, nothing extrapolated)."""
    slow = [
        r
        for r in validation_result.results
        if r.point.prediction.kind == "steady"
        and 0.5 / H.slowest_rate(r.point.prediction) > H.CLASSIFY_OPTIONS["window"]
    ]
    assert slow, "no point on a slow turn"
    for r in slow:
        tau = 1.0 / H.slowest_rate(r.point.prediction)
        for o, ts in ((r.reduced, r.reduced_run), (r.multibody, r.multibody_run)):
            assert str(o.kind) == "steady", o.message
            assert o.window[1] - o.window[0] >= 0.5 * tau - 1.0
            assert ts.t[-1] < H.DEFAULT_T_END


@pytest.mark.parametrize("name", NAMES)
def test_point_agrees(validation_result, name: str) -> None:
    r = _result(validation_result, name)
    assert r.status == "ok", r.reason
    failed = [
        f"{c.name}: predicted {c.predicted}, reduced {c.reduced}, multibody {c.multibody}, "
        f"tolerance {c.tolerance:.3g} {c.unit}, scaled error {c.scaled_error:.3g}"
        for c in r.checks
        if not c.passed
    ]
    assert not failed, "; ".join(failed)
    names = {c.name for c in r.checks}
    pred = r.point.prediction
    if pred.kind == "steady":
        assert {"attractor", "V", "r", "beta"} <= names
    else:
        assert {"attractor", "V_min", "V_max", "beta_min", "beta_max", "period"} <= names
    for c in r.checks:
        if c.name != "attractor":
            assert math.isfinite(c.scaled_error) and c.scaled_error <= 1.0


def test_dominant_mode_at_three_steady_turns(validation_result) -> None:
    """The kicked steady turns (validation.modes): >= 3, every one within 5 %."""
    mode = [c for c in validation_result.mode_summary if c.name.startswith("dominant_mode")]
    assert len(mode) >= 3
    assert all(c.passed for c in mode), [(c.name, c.predicted, c.multibody) for c in mode]


def test_broken_multibody_witness_fails(validation_result) -> None:
    """Lateral tyre curves halved in the multibody model only: the checks must fail."""
    vr = validation_result
    steady = [r for r in vr.results if r.point.prediction.kind == "steady" and r.passed]
    # the cheapest steady points (shortest reduced runs)
    steady.sort(key=lambda r: r.reduced_run.t[-1])
    for r in steady[:2]:
        broken = H.run_point(
            vr.study.params,
            r.point,
            reduced_run=r.reduced_run,
            break_tyres=0.5,
            study=vr.study,
        )
        failed = [c.name for c in broken.checks if not c.passed]
        assert broken.status != "ok" or failed, f"point {r.point.name} still agrees"
        if broken.status == "ok":
            # the reduced witness is untouched: its own scaled errors stay within tolerance
            for c in broken.checks:
                if c.name in ("V", "r", "beta"):
                    assert c.scaled_error_reduced <= 1.0


def test_hopf_growth_rate_changes_sign_at_the_hopf_point(validation_result) -> None:
    hs = [c for c in validation_result.mode_summary if c.name.startswith("hopf_sign")]
    assert hs, "no steady points next to a Hopf point with fitted modes"
    for c in hs:
        assert c.passed, c.note
        # the zero of the fitted growth rates lies within 5 % of the continuation's theta_HB
        assert abs(c.multibody - c.predicted) <= 0.05 * abs(c.predicted)


def test_report_files(validation_result, tmp_path) -> None:
    import csv
    import json

    from validation.report import write_report

    paths = write_report(validation_result, tmp_path)
    for name in ("report.html", "report.md", "agreement.csv", "agreement.json"):
        assert paths[name].is_file() and paths[name].stat().st_size > 0
    html = paths["report.html"].read_text()
    assert html.count("data:image/png;base64,") >= 1 + len(NAMES)  # self-contained
    data = json.loads(paths["agreement.json"].read_text())
    assert [p["name"] for p in data["points"]] == list(NAMES)
    for p in data["points"]:
        assert {"name", "theta", "V_init", "predicted", "reduced", "multibody", "checks"} <= set(p)
        for side in ("predicted", "reduced", "multibody"):
            assert p[side]["kind"] in ("steady", "periodic")
        for c in p["checks"]:
            assert {"tolerance", "scaled_error", "passed"} <= set(c)
    with paths["agreement.csv"].open(newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert {r["point"] for r in rows} >= set(NAMES)
    for k in ("fig4_points", "tracks", "point_A"):
        assert (tmp_path / "figures" / f"{k}.png").is_file()
        assert (tmp_path / "figures" / f"{k}.svg").is_file()
