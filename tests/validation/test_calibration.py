"""Calibration (issue 5 item 4): the calibrated set's structure at 77 m/s, and the tools.

The reference values of the structure live in ``tests/data/calibration_reference.json``; each
carries a tolerance and a dated reason. The located folds and Hopf points are also checked
independently of the continuation run: at each located state the residual of the reduced
model vanishes and a dense eigen-decomposition (numpy, not the engine's) of its Jacobian shows
the critical eigenvalue of the kind: a real one at zero for LP, a pair ±iω for HB.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from reduced_model import GroundModel, load_parameters, spec_parameters
from reduced_model.parameters import SPEC_PARAMETER_FILE
from validation.calibration import (
    Change,
    classify_hopf,
    classify_structure,
    score_structure,
    score_trend,
    structure_at,
    toml_with_changes,
)

ROOT = Path(__file__).resolve().parents[2]
REF_FILE = ROOT / "tests" / "data" / "calibration_reference.json"
REF = json.loads(REF_FILE.read_text(encoding="utf-8"))
CALIBRATED = ROOT / REF["parameter_file"]


@pytest.fixture(scope="module")
def calibrated_77() -> dict:
    return structure_at(load_parameters(CALIBRATED), 77.0)


def _real(st: dict) -> list[dict]:
    return [d for d in st["points"] if not d["artefact"]]


# -- the calibrated set at 77 m/s -------------------------------------------------------------
def test_order_and_kinds(calibrated_77: dict) -> None:
    st = calibrated_77
    assert st["status"] == "ok", st["message"]
    assert st["order"] == REF["order"]["value"], REF["order"]["reason"]
    assert [d["label"] for d in _real(st)] == [p["label"] for p in REF["points"]]
    assert [d["kind"] for d in _real(st)] == [p["kind"] for p in REF["points"]]
    assert classify_structure(st) == REF["class"]["value"], REF["class"]["reason"]


def test_segment_stability(calibrated_77: dict) -> None:
    got = [(s["label"], s["stability"], s["n_unstable"]) for s in calibrated_77["segments"]]
    want = [(s["label"], s["stability"], s["n_unstable"]) for s in REF["segments"]["value"]]
    assert got == want, REF["segments"]["reason"]


def test_special_point_positions(calibrated_77: dict) -> None:
    for d, r in zip(_real(calibrated_77), REF["points"], strict=True):
        why = f"{d['label']}: {r['reason']}"
        assert d["converged"], why
        assert d["unstable"] == r["unstable"], why
        assert d["theta"] == pytest.approx(r["theta"], abs=r["tol_theta"]), why
        assert d["V"] == pytest.approx(r["V"], abs=r["tol_V"]), why
        if d["kind"] == "HB":
            assert d["mode"] == r["mode"], why
            assert d["omega"] == pytest.approx(r["omega"], rel=r["tol_omega_rel"]), why
            assert math.copysign(1.0, d["l1"]) == r["l1_sign"], why


def test_special_points_independently(calibrated_77: dict) -> None:
    """Residual and critical eigenvalue at each located point, by numpy's dense eig."""
    thrust = calibrated_77["thrust"]
    model = GroundModel(load_parameters(CALIBRATED).replace(V0=77.0), thrust=thrust)
    for d in _real(calibrated_77):
        x = np.asarray(d["x"])
        f = model.rhs(x, steer_angle=d["theta"], thrust=thrust)
        assert np.linalg.norm(f) < 1e-7, d["label"]
        ev = np.linalg.eigvals(model.jacobian(x, steer_angle=d["theta"], thrust=thrust))
        slow = np.sort(np.abs(ev))
        if d["kind"] == "LP":
            lam = ev[np.argmin(np.abs(ev))]
            # zero to 1e-6 of the next slowest mode (eigenvalues of this stiff Jacobian carry
            # round-off of order eps |J| ~ 1e-12 1/s; the slow modes are 1e-2..1 1/s)
            assert abs(lam) < 1e-6 * slow[1], (d["label"], lam, slow[:3])
        else:
            k = np.argmin(np.abs(ev.real) + np.where(ev.imag > 0, 0.0, np.inf))
            assert abs(ev[k].real) < 1e-6 * abs(ev[k].imag), (d["label"], ev[k])
            assert ev[k].imag == pytest.approx(d["omega"], rel=1e-6), d["label"]


@pytest.mark.slow
def test_trend_classes() -> None:
    """The structure class at each trend speed of model_spec §7.3 (six branches, ~30 s)."""
    params = load_parameters(CALIBRATED)
    for V0, cls in REF["trend"]["value"].items():
        assert classify_structure(structure_at(params, float(V0))) == cls, (V0, REF["trend"])


# -- the tools ---------------------------------------------------------------------------------
def test_classify_hopf_share() -> None:
    q = np.zeros(12, complex)
    q[[0, 1, 5]] = [1.0, 0.5j, 0.1]
    q[2] = 0.1
    mode, share = classify_hopf(q)
    assert mode == "steering"
    assert share == pytest.approx((1 + 0.25 + 0.01) / (1 + 0.25 + 0.01 + 0.01), rel=1e-12)
    q2 = np.zeros(12, complex)
    q2[[2, 4, 7]] = 1.0
    q2[0] = 0.2
    assert classify_hopf(q2) == ("suspension", pytest.approx(0.04 / 3.04, rel=1e-12))


def _fake(kinds: list[str], stab: list[str], modes: dict[int, str] | None = None) -> dict:
    pts = []
    for i, k in enumerate(kinds):
        d = {"kind": k, "label": k, "theta": 0.1 * (i + 1), "V": 10.0, "artefact": False,
             "unstable": [0, 1], "converged": True}  # fmt: skip
        if k == "HB":
            d["mode"] = (modes or {}).get(i, "steering")
            d["l1"] = -1.0
        pts.append(d)
    segs = [{"label": f"L{i + 1}", "stability": s} for i, s in enumerate(stab)]
    return {"status": "ok", "points": pts, "segments": segs}


def test_classes_and_scores_of_synthetic_structures() -> None:
    fig4 = _fake(["LP", "LP", "HB", "LP", "LP"], ["stable", "unstable", "unstable", "stable",
                                                  "unstable", "stable"])  # fmt: skip
    assert classify_structure(fig4) == "fig4"
    s = score_structure(fig4)
    assert s["order"] == 0.0 and s["stability"] == 0.0
    susp = _fake(["LP", "LP", "HB", "LP", "LP"], ["stable"] * 6, {2: "suspension"})
    assert classify_structure(susp) == "S|LP|S|LP|S|HBs|S|LP|S|LP|S"
    assert score_structure(susp)["order"] == 10.0  # one substitution
    spec_like = _fake(["LP", "LP", "HB"], ["stable", "unstable", "unstable", "stable"])
    assert score_structure(spec_like)["order"] == 20.0  # two deletions
    flat = _fake([], ["stable"])
    assert classify_structure(flat) == "stable_all"
    tr = score_trend({45.0: flat, 77.0: fig4, 90.0: spec_like})
    assert tr["matched"] == {45.0: True, 77.0: True, 90.0: False}
    assert tr["total"] == 5.0


def test_toml_with_changes_round_trip(tmp_path: Path) -> None:
    spec_file = Path(__file__).resolve().parents[2] / "reduced_model" / SPEC_PARAMETER_FILE
    changes = {
        "k_r": Change(1.75, "fin effectiveness", "1-2.5"),
        "C_m0": Change(0.06, "nose-up elevator", "0-0.15"),
    }
    text = toml_with_changes(spec_file.read_text(encoding="utf-8"), changes, "header line")
    assert text.startswith("# header line\n")
    assert "k_r = 1.75  # CALIBRATED: 1.0 -> 1.75; fin effectiveness; plausible 1-2.5" in text
    path = tmp_path / "c.toml"
    path.write_text(text, encoding="utf-8")
    assert load_parameters(path) == spec_parameters().replace(k_r=1.75, C_m0=0.06)
    with pytest.raises(KeyError, match="no_such_field"):
        toml_with_changes(text, {"no_such_field": Change(1.0, "", "")})
