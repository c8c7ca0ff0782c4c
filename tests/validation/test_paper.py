"""Tests of the reproduction table (validation.paper) on small synthetic facts.

The facts of a computation that matches [Y21] exactly (the paper's numbers as given in
model_spec §7) must give "reproduced" on every row; each rule is then checked by moving one
fact: a number 20 % off gives "qualitative", a missing feature "not reproduced", a partial
structure "qualitative". The CLI's bad-input paths exit with status 2 before any computation.
"""

from __future__ import annotations

import copy
from pathlib import Path

import pytest

from validation.paper import (
    CLAIMS,
    NOT_REPRODUCED,
    QUALITATIVE,
    REPRODUCED,
    reproduction_table,
    table_markdown,
    verdict,
)


def paper_like_facts() -> dict:
    """Facts as the paper reports them (model_spec §7.1, §7.3–7.5)."""
    f = {
        "planes": ["V0", "rudder_area", "mu"],
        "base_V0": 77.0,
        "base_mu": 0.02,
        "base_ok": True,
        "base_n_LP": 4,
        "base_n_HB": 1,
        "base_order": ["LP", "LP", "HB", "LP", "LP"],
        "base_labels": ["LP1", "LP2", "HB1", "LP3", "LP4"],
        "base_segments_stable": [True, False, False, True, False, True],
        "LP2_unstable": (1, 2),
        "base_HB_supercritical": [True],
        "HB1_l1": -0.5,
        "base_cycles_computed": True,
        "base_stable_cycle": True,
        "LP1_theta": 0.15, "LP1_V": 70.0,
        "LP3_theta": 0.85, "LP3_V": 5.0,
        "LP4_theta": 0.575, "LP4_V": 30.0,
        "V0_n_fold_curves": 1, "V0_n_hopf_curves": 1,
        "V0_LP1_curve_CP": [(0.1, 45.0)], "V0_LP1_curve_BT": [(0.12, 60.0)],
        "V0_atlas_spacing": 1.0,
        "V0_stable_all_below": 45.0, "V0_stable_all_above": 82.0,
        "V0_window_two_LP_no_HB": (45.0, 55.0), "V0_window_two_HB": (55.0, 58.0),
        "V0_window_base_structure": (60.0, 82.0),
        "V0_HB1_dtheta_dvalue": 0.01,
        "rudder_area_atlas_spacing": 0.05,
        "rudder_area_window_base_structure": (0.0, 3.3095),
        "rudder_area_unstable_length": [0.4, 0.3, 0.1],
        "rudder_area_stable_all_above": 3.3095,
        "mu_n_fold_curves": 4, "mu_n_hopf_curves": 1, "mu_LP1_curve_CP": [],
        "mu_atlas_spacing": 0.001,
        "mu_stable_all_below": 0.008, "mu_BT": [(0.1, 0.04)], "mu_LP2_HB1_BT": [(0.1, 0.04)],
        "mu_window_two_HB": (0.041, 0.044), "mu_window_LP_no_HB": (0.045, 0.055),
        "mu_stable_all_above": 0.055, "mu_HB1_dtheta_dvalue": -2.0,
        # [theta, period, V_min, V_max, beta_min, beta_max, n_unstable]: one orbit with the
        # paper's Fig. 6c ranges (a second, smaller one next to the Hopf point)
        "HB1_cycle": [[0.58, 8.0, 6.0, 6.3, -3.0, -1.0, 0],
                      [0.54, 15.0, 4.52, 6.56, -22.37, 4.53, 0]],
        "purple_run": {"theta": 0.54, "V_init": 77.0, "outcome": "periodic", "duration": 900.0,
                       "period": 15.0, "V_range": [4.53, 6.55], "orbit_theta": 0.54,
                       "orbit_V_range": [4.52, 6.56], "message": ""},
        "V0_merger_up": {"value": 82.0, "last_with_fold": 81.5, "first_stable": 82.5,
                         "n_beyond": 16, "exceptions": []},
        "rudder_area_merger_up": {"value": 3.3095, "last_with_fold": 3.28,
                                  "first_stable": 3.34, "n_beyond": 3, "exceptions": []},
        "mu_merger_down": {"value": 0.008, "last_with_fold": 0.0085, "first_stable": 0.0075,
                           "n_beyond": 4, "exceptions": []},
    }  # fmt: skip
    return f


def _by_id(rows):
    return {r.id: r for r in rows}


def test_one_row_per_claim_and_all_reproduced_on_paper_facts():
    rows = reproduction_table(paper_like_facts())
    assert [r.id for r in rows] == [c.id for c in CLAIMS]
    assert len({r.id for r in rows}) == len(rows) == 31
    assert {r.section for r in rows} == {"7.1", "7.2", "7.3", "7.4", "7.5"}
    bad = [(r.id, r.verdict, r.ours) for r in rows if r.verdict != REPRODUCED]
    assert not bad


@pytest.mark.parametrize(
    ("change", "row", "expected"),
    [
        ({"LP1_theta": 0.18}, "7.1f", QUALITATIVE),  # 20 % off
        ({"LP1_theta": 0.16}, "7.1f", REPRODUCED),  # 6.7 % off
        ({"LP4_theta": None}, "7.1g", NOT_REPRODUCED),
        ({"V0_LP1_curve_BT": [(0.01, 69.0)]}, "7.3c", QUALITATIVE),  # 15 % off
        ({"V0_LP1_curve_BT": []}, "7.3c", NOT_REPRODUCED),
        ({"V0_merger_up": None}, "7.3h", NOT_REPRODUCED),
        (
            {
                "V0_merger_up": {
                    "value": 81.0,
                    "last_with_fold": 80.0,
                    "first_stable": 82.0,
                    "n_beyond": 16,
                    "exceptions": [125.0],
                }
            },
            "7.3h",
            QUALITATIVE,
        ),
        (
            {
                "V0_merger_up": {
                    "value": 70.0,
                    "last_with_fold": 69.0,
                    "first_stable": 71.0,
                    "n_beyond": 16,
                    "exceptions": [],
                }
            },
            "7.3h",
            QUALITATIVE,
        ),  # 15 % off
        ({"mu_merger_down": None}, "7.5c", NOT_REPRODUCED),
        (
            {
                "rudder_area_merger_up": {
                    "value": 2.83,
                    "last_with_fold": 2.78,
                    "first_stable": 2.87,
                    "n_beyond": 8,
                    "exceptions": [],
                }
            },
            "7.4c",
            QUALITATIVE,
        ),
        # cycle amplitude: speed at one orbit, sideslip at another: 7.2b/c reproduced, 7.2d not
        (
            {
                "HB1_cycle": [
                    [0.54, 15.0, 4.52, 6.56, -12.0, 2.8, 0],
                    [0.52, 18.5, 3.4, 6.7, -22.4, 5.0, -1],
                ]
            },
            "7.2d",
            QUALITATIVE,
        ),
        ({"HB1_cycle": [[0.57, 9.0, 5.9, 6.3, -4.0, -0.5, 0]]}, "7.2b", QUALITATIVE),
        ({"HB1_cycle": []}, "7.2c", NOT_REPRODUCED),
        ({"HB1_cycle": [[0.57, 9.0, 5.9, 6.3, -4.0, -0.5, -1]]}, "7.1e", QUALITATIVE),
        ({"purple_run": None}, "7.1i", NOT_REPRODUCED),
        (
            {
                "purple_run": {
                    "theta": 0.54,
                    "V_init": 77.0,
                    "outcome": "stopped",
                    "duration": 500.0,
                    "period": float("nan"),
                    "V_range": [0.4, 0.5],
                    "orbit_theta": 0.54,
                    "orbit_V_range": [4.52, 6.56],
                    "message": "",
                }
            },
            "7.1i",
            NOT_REPRODUCED,
        ),
        (
            {
                "purple_run": {
                    "theta": 0.54,
                    "V_init": 77.0,
                    "outcome": "periodic",
                    "duration": 900.0,
                    "period": 3.0,
                    "V_range": [6.0, 6.2],
                    "orbit_theta": 0.54,
                    "orbit_V_range": [4.52, 6.56],
                    "message": "",
                }
            },
            "7.1i",
            QUALITATIVE,
        ),
        ({"V0_window_base_structure": (71.0, 117.0)}, "7.3g", QUALITATIVE),
        ({"V0_window_two_LP_no_HB": None}, "7.3e", NOT_REPRODUCED),
        ({"base_n_LP": 2, "base_order": ["LP", "LP", "HB"]}, "7.1b", QUALITATIVE),
        ({"base_order": ["HB", "LP"]}, "7.1b", NOT_REPRODUCED),
        ({"base_segments_stable": [True, False, False, True]}, "7.1c", QUALITATIVE),
        ({"base_n_LP": 2}, "7.1a", QUALITATIVE),
        ({"base_n_LP": 0}, "7.1a", NOT_REPRODUCED),
        ({"LP2_unstable": (0, 1)}, "7.1d", NOT_REPRODUCED),
        ({"base_HB_supercritical": [False]}, "7.1e", NOT_REPRODUCED),
        ({"rudder_area_unstable_length": [0.1, 0.4]}, "7.4b", NOT_REPRODUCED),
        ({"mu_HB1_dtheta_dvalue": 1.0}, "7.5h", NOT_REPRODUCED),
        ({"mu_LP2_HB1_BT": []}, "7.5d", QUALITATIVE),  # a BT, but not the paper's L2/L5 one
        ({"mu_LP2_HB1_BT": [], "mu_BT": []}, "7.5d", NOT_REPRODUCED),
        ({"base_mu": 0.03}, "7.5b", NOT_REPRODUCED),
        ({"mu_n_fold_curves": 2}, "7.5a", QUALITATIVE),
        ({"V0_LP1_curve_CP": []}, "7.3a", QUALITATIVE),
    ],
)
def test_each_rule(change, row, expected):
    f = copy.deepcopy(paper_like_facts())
    for k, v in change.items():
        if v is None and k.endswith("_theta"):
            del f[k]
        else:
            f[k] = v
    rows = _by_id(reproduction_table(f))
    assert rows[row].verdict == expected, rows[row]
    # the other rows are untouched by an unrelated change (the cycle rows share one fact: the
    # family's orbits)
    cycle_rows = {"7.1e", "7.1i", "7.2b", "7.2c", "7.2d"}
    others = [r for r in rows.values() if r.id != row and r.verdict != REPRODUCED]
    if "HB1_cycle" in change:
        others = [r for r in others if r.id not in cycle_rows]
    assert len(others) <= 2, others


def test_missing_plane_gives_not_reproduced_with_reason():
    f = paper_like_facts()
    f["planes"] = ["V0"]
    rows = _by_id(reproduction_table(f))
    for rid in ("7.4a", "7.4b", "7.4c", "7.5a", "7.5c"):
        assert rows[rid].verdict == NOT_REPRODUCED
        assert "not computed" in rows[rid].ours
    assert rows["7.3c"].verdict == REPRODUCED
    assert rows["7.5b"].verdict == REPRODUCED  # needs only the base branch


def test_verdict_rule_closed_cases():
    assert verdict("exact", 0.15, 0.1649) == REPRODUCED  # just inside 10 %
    assert verdict("exact", 0.15, 0.1651) == QUALITATIVE
    assert verdict("exact", 60.0, 54.0) == REPRODUCED
    assert verdict("exact", None, None) == REPRODUCED
    assert verdict("partial", 60.0, 60.0) == QUALITATIVE
    assert verdict("absent", 60.0, 60.0) == NOT_REPRODUCED
    # windows: both ends within 10 % of max(|hi - lo|, |hi|) = 82
    assert verdict("exact", (60.0, 82.0), (52.0, 85.0)) == REPRODUCED
    assert verdict("exact", (60.0, 82.0), (71.0, 117.0)) == QUALITATIVE
    with pytest.raises(ValueError, match="feature"):
        verdict("maybe")


def test_markdown_table():
    rows = reproduction_table(paper_like_facts())
    md = table_markdown(rows, "T")
    assert md.startswith("# T")
    assert "Verdicts: 31 reproduced, 0 qualitative, 0 not reproduced" in md
    assert md.count("\n| 7.") == 31


@pytest.mark.parametrize(
    "argv",
    [
        ["planes", "--v0", "10"],
        ["planes", "--planes", "speed"],
        ["paper", "--atlas-points", "1"],
        ["paper", "--params", "/nonexistent/uav.toml"],
    ],
)
def test_cli_bad_input_exits_2(argv, capsys, tmp_path):
    from validation.cmd_planes import main

    assert main([*argv, "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "error" in err[0]


def test_cli_planes_writes_its_files(tmp_path, capsys):
    import json

    from validation.cmd_planes import main

    spec = Path(__file__).parents[2] / "reduced_model" / "spec_uav.toml"
    argv = ["planes", "--params", str(spec), "--planes", "mu", "--atlas-points", "3",
            "--no-sections", "--no-plots", "--quiet", "--out", str(tmp_path)]  # fmt: skip
    assert main(argv) == 0
    doc = json.loads((tmp_path / "planes.json").read_text("utf-8"))
    (plane,) = doc["planes"]
    assert plane["parameter"] == "mu" and plane["status"] == "ok"
    assert [c["kind"] for c in plane["curves"]] == ["LP", "LP", "HB"]
    assert len(plane["atlas"]["rows"]) == 3
    assert plane["check"]["agrees"]
    header = (tmp_path / "curves_mu.csv").read_text("utf-8").splitlines()[0]
    assert header == "curve,kind,theta,mu,V,hopf,l1"
    assert (tmp_path / "atlas_mu.csv").exists()
    assert "plane (theta_l, mu): ok" in capsys.readouterr().out


@pytest.mark.slow
def test_fig5c_turn_in_ends_on_the_computed_cycle_of_the_default():
    # ~20 s of CPU: the 77 m/s branch with its cycle family and one 1000-3000 s turn-in run.
    # Time integration (Radau) against collocation: the run from the straight 77 m/s trim
    # must end periodic on the family's orbit at the same steering angle (speed extremes
    # within 2 % of the orbit's maximum, period within 2 %).
    from reduced_model import default_parameters
    from validation.paper import _cycle_orbits, purple_region_run
    from validation.study import steering_study

    base = steering_study(default_parameters(), 77.0)  # as `uavbif paper`
    orbits = _cycle_orbits(base, "HB1")
    assert orbits, "the default set has a stable cycle family at HB1"
    run = purple_region_run(base)
    assert run is not None and run["outcome"] == "periodic", run
    theta, period, v_lo, v_hi = orbits[-1][:4]
    assert run["theta"] == theta
    assert abs(run["period"] - period) <= 0.02 * period, (run, period)
    assert abs(run["V_range"][0] - v_lo) <= 0.02 * v_hi, (run, v_lo)
    assert abs(run["V_range"][1] - v_hi) <= 0.02 * v_hi, (run, v_hi)
