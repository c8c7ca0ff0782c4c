"""The A–H suite (issue 6): every chosen point's three witnesses agree on the default set.

The steering study and the eight points are computed once per session (continuation, reduced
check runs, multibody runs in two worker processes, ~2–3 minutes); each point is then a test
with the tolerances of ``validation.harness.TOLERANCES`` (steady speed 0.5 %, yaw rate 1 %,
sideslip 0.2°; cycle extremes 3 %, period 2 %; the attractor's kind and branch); the kicked
steady turns' dominant modes (5 %) and the Hopf sign check are in the result's mode summary.
The negative test breaks the multibody witness on purpose (lateral tyre curves scaled by 0.5
through ``tyre_n_kf``/``tyre_m_kf``) and asserts that the agreement checks then fail.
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


def test_eight_points_cover_every_reachable_region(validation_result) -> None:
    """Eight points; every region of the diagram has one, or the result says why it has none.

    A region can be out of reach of the paper's manoeuvre (a straight run at V_init, then the
    steering step) within the run budget: with the calibrated defaults the fast large-angle
    branch L6 settles with a time constant of 200-500 s, and the stable cycles of HB1 live in
    a ~1e-3 rad window where every turn-in brakes the aircraft to rest. Such a region must be
    named in the notes (and the report), not silently skipped.
    """
    vr = validation_result
    assert [p.name for p in vr.points] == list(NAMES), vr.notes
    regions = {r.label for r in H._regions(vr.study)}
    covered = {p.prediction.region for p in vr.points if p.prediction is not None}
    missing = regions - covered
    for label in missing:
        assert any(f"region {label} " in n and "has no point" in n for n in vr.notes), vr.notes
    # the fast branch from the straight run (as the paper's A and B) and at least one more
    # stable steady-turn segment are always covered
    steady = {r.label for r in H._regions(vr.study) if r.kind == "steady"}
    assert len(covered & steady) >= 2, (covered, vr.notes)
    assert vr.study.segments[0].label in covered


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
