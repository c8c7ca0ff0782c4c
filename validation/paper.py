"""The reproduction table: every claim of model_spec §7.1 and §7.3–7.5 against our computation.

Two steps, so that the rules can be tested on small synthetic input:

1. :func:`paper_facts` measures, from a :class:`~validation.planes.PlaneStudy` (its base branch
   at 77 m/s, its curves, codimension-2 points and atlases), a flat mapping of plain facts:
   counts and order of the special points on the base branch, the stability of its segments,
   θ_l of LP1..LP4, the codimension-2 points of each plane, and the parameter windows of the
   atlas in which the branch has a given structure.
2. :func:`reproduction_table` turns the facts into one :class:`ReproductionRow` per claim, with
   the paper's value, ours and a verdict by :func:`verdict`:

   * **reproduced**: the feature exists and, for a number, ours is within ``rtol`` (10 %) of the
     paper's (a window: both ends within 10 % of the range's size... see :func:`verdict`);
   * **qualitative**: the feature exists (the structure is right) but the number is off, or the
     structure is only partly there (e.g. the first three special points of five);
   * **not reproduced**: the feature is absent.

The limit cycle (§7.1 "a stable limit cycle appears at HB", §7.2 Fig. 6c amplitude) is judged on
the orbits of the family from HB1 up to its first orbit known to be unstable: the speed range and
the sideslip range are each compared with the orbit nearest to it, and a separate row says
whether one orbit has both (the calibrated set meets them at different θ_l). The Fig. 5c claim
("the purple region near L3 ends in periodic motion") needs a time run:
:func:`purple_region_run` steers a straight run at V0 into the far end of the computed family
and its result is a fact like the others (``facts["purple_run"]``, added by ``uavbif paper``).

Nothing of ours is typed in: every "ours" comes from the facts. The paper's values are
those of model_spec §7 (quoting [Y21]).
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from validation.planes import Atlas, AtlasRow, Plane, PlaneStudy
from validation.study import HopfMode, SteeringStudy

__all__ = [
    "CLAIMS",
    "RTOL",
    "Claim",
    "ReproductionRow",
    "paper_facts",
    "purple_region_run",
    "reproduction_table",
    "table_markdown",
    "verdict",
]

RTOL = 0.10
"""Relative tolerance of "reproduced" for a number (10 %)."""

REPRODUCED, QUALITATIVE, NOT_REPRODUCED = "reproduced", "qualitative", "not reproduced"
EXACT, PARTIAL, ABSENT = "exact", "partial", "absent"


def verdict(
    feature: str,
    paper_value: float | tuple[float, float] | None = None,
    ours_value: float | tuple[float, float] | None = None,
    rtol: float = RTOL,
) -> str:
    """The verdict of one claim.

    Parameters
    ----------
    feature : {"exact", "partial", "absent"}
        Whether the structural feature of the claim is there in full, in part, or not at all.
    paper_value, ours_value : float or (lo, hi) or None
        The numbers compared (``None``: a purely structural claim). A number is reproduced when
        ``|ours - paper| <= rtol |paper|``; a window ``(lo, hi)`` when both ends are within
        ``rtol`` times the larger of ``|hi - lo|`` and ``|hi|`` of the paper's ends.

    Returns
    -------
    str
        ``"reproduced"``, ``"qualitative"`` or ``"not reproduced"``.
    """
    if feature not in (EXACT, PARTIAL, ABSENT):
        raise ValueError(f"feature must be 'exact', 'partial' or 'absent', got {feature!r}")
    if feature == ABSENT:
        return NOT_REPRODUCED
    if feature == PARTIAL:
        return QUALITATIVE
    if paper_value is None:
        return REPRODUCED
    if ours_value is None:
        return QUALITATIVE
    if isinstance(paper_value, tuple):
        if not isinstance(ours_value, tuple):
            return QUALITATIVE
        scale = max(abs(paper_value[1] - paper_value[0]), abs(paper_value[1]))
        ok = all(abs(o - p) <= rtol * scale for o, p in zip(ours_value, paper_value, strict=True))
        return REPRODUCED if ok else QUALITATIVE
    if isinstance(ours_value, tuple):
        return QUALITATIVE
    if not math.isfinite(ours_value):
        return QUALITATIVE
    return REPRODUCED if abs(ours_value - paper_value) <= rtol * abs(paper_value) else QUALITATIVE


# -- facts ---------------------------------------------------------------------------------------
def _base_facts(base: SteeringStudy) -> dict[str, Any]:
    pts = [p for p in base.special_points if p.kind == "LP" or p.mode == HopfMode.STEERING]
    f: dict[str, Any] = {
        "base_V0": base.V0,
        "base_ok": base.success,
        "base_n_LP": sum(p.kind == "LP" for p in pts),
        "base_n_HB": sum(p.kind == "HB" for p in pts),
        "base_order": [p.kind for p in pts],
        "base_labels": [p.label for p in pts],
        "base_segments_stable": [s.stable for s in base.segments],
    }
    for p in pts:
        f[f"{p.label}_theta"] = p.theta
        f[f"{p.label}_V"] = p.V
        f[f"{p.label}_unstable"] = (p.unstable_before, p.unstable_after)
        if p.kind == "HB":
            f[f"{p.label}_l1"] = p.l1
    hbs = [p for p in pts if p.kind == "HB"]
    f["base_HB_supercritical"] = [bool(p.l1 < 0.0) for p in hbs]
    f["base_stable_cycle"] = any(
        fam.hopf_label == p.label and bool(fam.stable.any()) for fam in base.cycles for p in hbs
    )
    f["base_cycles_computed"] = bool(base.cycles)
    f["HB1_cycle"] = _cycle_orbits(base, hbs[0].label) if hbs else []
    return f


def _cycle_orbits(base: SteeringStudy, label: str) -> list[list[float]]:
    """Orbits of the family born at ``label`` up to its first orbit known to be unstable.

    One row ``[theta, period, V_min, V_max, beta_min, beta_max, n_unstable]`` per orbit (θ_l in
    rad, period in s, V in m/s, β in deg; ``n_unstable`` -1 where the engine did not trust the
    Floquet multipliers). The family is cut at the first orbit with an unstable multiplier, so
    the rows are the stable (or not known to be unstable) part connected to the Hopf point.
    """
    fam = next((c for c in base.cycles if c.hopf_label == label), None)
    if fam is None:
        return []
    rows = []
    for k in range(len(fam)):
        if fam.n_unstable[k] > 0:
            break
        rows.append([float(fam.theta[k]), float(fam.period[k]), float(fam.V_min[k]),
                     float(fam.V_max[k]), float(fam.beta_min[k]), float(fam.beta_max[k]),
                     int(fam.n_unstable[k])])  # fmt: skip
    return rows


def _row_structure(row: AtlasRow) -> tuple[int, int]:
    return (
        sum(p.kind == "LP" for p in row.points),
        sum(p.kind == "HB" and p.mode == HopfMode.STEERING for p in row.points),
    )


def _all_stable(row: AtlasRow) -> bool:
    """A stable steady turn at every θ_l of [0, π/2] (intervals below the speed floor excused)."""
    kinds = {iv.kind for iv in row.intervals}
    return bool(row.intervals) and kinds <= {"one", "several", "stop"}


def _window(atlas: Atlas, pred: Callable[[AtlasRow], bool]) -> tuple[float, float] | None:
    """The first (lowest) contiguous run of atlas rows satisfying ``pred``: its (first, last)
    values, or None if no row does. Failed rows break a run."""
    run: list[float] = []
    for r in atlas.rows:
        if r.status != "failed" and pred(r):
            run.append(r.value)
        elif run:
            break
    return (min(run), max(run)) if run else None


def _edge(atlas: Atlas, pred: Callable[[AtlasRow], bool], below: bool) -> float | None:
    """The value bounding the run of rows satisfying ``pred`` from the low (``below``) or high end.

    The midpoint between the last row of the run and the next row; ``None`` when the end row
    does not satisfy ``pred``; the range end when every row does.
    """
    rows = [r for r in atlas.rows if r.status != "failed"]
    if not rows:
        return None
    seq = rows if below else rows[::-1]
    if not pred(seq[0]):
        return None
    for a, b in itertools.pairwise(seq):
        if not pred(b):
            return 0.5 * (a.value + b.value)
    return seq[-1].value


def _merger(atlas: Atlas, base_value: float, up: bool) -> dict[str, Any] | None:
    """Where, moving away from the base value, the branch first becomes stable for all θ_l.

    Walking the atlas rows from the one nearest ``base_value`` upward (``up``) or downward, the
    first row that is stable for all θ_l (:func:`_all_stable`) after a row with a fold: the folds
    on the fast branch (LP1 and LP4) have merged between the two rows. ``value`` is the midpoint
    between them; ``exceptions`` lists the rows beyond it that are *not* stable for all θ_l
    (the paper: stable for all θ_l beyond the merger). ``None`` when no such row is reached.
    """
    rows = sorted((r for r in atlas.rows if r.status != "failed"), key=lambda r: r.value)
    if not rows:
        return None
    k0 = min(range(len(rows)), key=lambda k: abs(rows[k].value - base_value))
    seq = rows[k0:] if up else rows[k0::-1]
    for a, b in itertools.pairwise(seq):
        if _row_structure(a)[0] >= 1 and _all_stable(b):
            beyond = seq[seq.index(b) :]
            return {
                "value": 0.5 * (a.value + b.value),
                "last_with_fold": a.value,
                "first_stable": b.value,
                "n_beyond": len(beyond),
                "exceptions": [r.value for r in beyond if not _all_stable(r)],
            }
    return None


def _plane_facts(plane: Plane, base_structure: tuple[int, int]) -> dict[str, Any]:
    name = plane.parameter
    f: dict[str, Any] = {}
    from_base = [c for c in plane.curves if any("@" not in s for s in c.starts)]
    f[f"{name}_n_fold_curves"] = sum(c.kind == "LP" for c in from_base)
    f[f"{name}_n_hopf_curves"] = sum(c.kind == "HB" for c in from_base)
    f[f"{name}_curves_ok"] = all(c.status == "ok" for c in plane.curves)
    for kind in ("CP", "BT", "GH"):
        pts = plane.points_of(kind)
        f[f"{name}_{kind}"] = [(p.theta, p.value) for p in pts]
    # the fold curve through LP1 and the Hopf curve through HB1
    lp1 = next((c for c in plane.curves if "LP1" in c.starts), None)
    f[f"{name}_LP1_curve_CP"] = [
        (p.theta, p.value) for p in plane.points_of("CP") if lp1 and lp1.label in p.curves
    ]
    f[f"{name}_LP1_curve_BT"] = [
        (p.theta, p.value) for p in plane.points_of("BT") if lp1 and lp1.label in p.curves
    ]
    # the BT where the fold curve through LP2 meets the Hopf curve through HB1 (spec §7.5:
    # "the fold on L2 meets the Hopf curve L5")
    lp2 = {c.label for c in plane.curves if "LP2" in c.starts}
    hb1 = {c.label for c in plane.curves if "HB1" in c.starts}
    f[f"{name}_LP2_HB1_BT"] = [
        (p.theta, p.value)
        for p in plane.points_of("BT")
        if lp2 & set(p.curves) or hb1 & set(p.curves)
    ]
    atlas = plane.atlas
    if atlas is None:
        return f
    f[f"{name}_atlas_values"] = [float(v) for v in atlas.values]
    f[f"{name}_atlas_spacing"] = (
        float(atlas.values[1] - atlas.values[0]) if len(atlas.values) > 1 else math.nan
    )
    f[f"{name}_stable_all_below"] = _edge(atlas, _all_stable, below=True)
    f[f"{name}_stable_all_above"] = _edge(atlas, _all_stable, below=False)
    f[f"{name}_merger_up"] = _merger(atlas, plane.base_value, up=True)
    f[f"{name}_merger_down"] = _merger(atlas, plane.base_value, up=False)
    f[f"{name}_window_two_LP_no_HB"] = _window(atlas, lambda r: _row_structure(r) == (2, 0))
    f[f"{name}_window_two_HB"] = _window(atlas, lambda r: _row_structure(r)[1] >= 2)
    f[f"{name}_window_LP_no_HB"] = _window(
        atlas, lambda r: _row_structure(r)[0] >= 1 and _row_structure(r)[1] == 0
    )
    f[f"{name}_window_base_structure"] = _window(
        atlas, lambda r: _row_structure(r) == base_structure
    )
    unstable = []
    for r in atlas.rows:
        if r.status == "failed":
            unstable.append(math.nan)
            continue
        unstable.append(
            sum(iv.theta_hi - iv.theta_lo for iv in r.intervals if iv.kind in ("none", "cycle"))
        )
    f[f"{name}_unstable_length"] = unstable
    hopf_trend = []
    for c in plane.curves_of("HB"):
        if "HB1" in c.starts and len(c):
            i = int(min(range(len(c)), key=lambda k: abs(c.value[k] - plane.base_value)))
            lo, hi = max(i - 2, 0), min(i + 2, len(c) - 1)
            if c.value[hi] != c.value[lo]:
                hopf_trend.append(float((c.theta[hi] - c.theta[lo]) / (c.value[hi] - c.value[lo])))
    f[f"{name}_HB1_dtheta_dvalue"] = hopf_trend[0] if hopf_trend else None
    return f


def purple_region_run(
    base: SteeringStudy, t_end: float = 3000.0, settle_window: float = 100.0
) -> dict[str, Any] | None:
    """A turn-in into the region of the stable cycle ([Y21] Fig. 5c: "ends in periodic motion").

    A reduced-model run from a straight run at the study's V0 (thrust of V0), steered at
    t = 1 s to the θ_l of the last orbit of HB1's family that is not known to be unstable (the
    one farthest into L3 from the Hopf point; the transient from 77 m/s is shortest there: at
    θ_l ≈ 0.53 about 1300 s on F4, at 0.56 more than 1500 s), stopped once settled for
    ``settle_window`` s or at ``t_end`` [s]. The end is classified by
    :func:`reduced_model.classify` over the last six orbit periods (at least 100 s); its speed
    range there is set beside the computed orbit's, an independent check (time integration vs
    collocation).

    Returns
    -------
    dict or None
        ``theta`` [rad], ``V_init`` [m/s], ``outcome`` ("periodic", "steady", "transient" or the
        failed run's status), ``duration`` [s], ``period`` [s] (NaN unless periodic),
        ``V_range`` [m/s] over the last period (periodic; else the final speed twice),
        ``orbit_theta``, ``orbit_V_range``, ``message``;
        ``None`` when the base study has no stable cycle family.
    """
    from reduced_model import TestPoint, classify
    from reduced_model.simulate import simulate_test_point

    hbs = [p for p in base.special_points if p.kind == "HB" and p.mode == HopfMode.STEERING]
    orbits = _cycle_orbits(base, hbs[0].label) if hbs and base.cycles else []
    if not orbits:
        return None
    o = orbits[-1]
    # the classifier needs four maxima and minima of V inside the window besides the dropped
    # last one: six orbit periods, at least 100 s (four periods missed them on F4)
    window = max(100.0, 6.0 * o[1])
    tp = TestPoint(V0=base.V0, V_init=base.V0, steer_angle=o[0], t_step=1.0)
    ts = simulate_test_point(base.params, tp, t_end=t_end, sample_period=0.1,
                             stop_when_settled=True, settle_window=settle_window)  # fmt: skip
    oc = classify(ts, window=min(window, max(ts.duration - 1.0, 1e-3)))
    period = math.nan
    V_final = float(ts.final("V"))
    V_range = [V_final, V_final]
    if str(oc.kind) == "periodic":
        outcome = "periodic"
        period = float(oc.period)
        # the classifier's extremes over the last period
        V_range = [float(oc.minimum["V"]), float(oc.maximum["V"])]
    elif not ts.success:
        outcome = ts.status.label
    else:
        outcome = str(oc.kind)
    return {
        "theta": float(o[0]),
        "V_init": float(base.V0),
        "outcome": outcome,
        "duration": float(ts.duration),
        "period": period,
        "V_range": V_range,
        "orbit_theta": float(o[0]),
        "orbit_V_range": [float(o[2]), float(o[3])],
        "message": oc.message,
    }


def paper_facts(study: PlaneStudy) -> dict[str, Any]:
    """The measured facts behind the reproduction table (plain data, see the module docstring)."""
    f = _base_facts(study.base)
    f["base_mu"] = study.params.mu
    structure = (f["base_n_LP"], f["base_n_HB"])
    for plane in study.planes:
        f.update(_plane_facts(plane, structure))
    f["planes"] = [p.parameter for p in study.planes]
    return f


# -- claims --------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Claim:
    """One claim of model_spec §7: ``evaluate(facts) -> (ours_text, ours_value, feature)``."""

    id: str
    section: str
    text: str
    paper: str
    paper_value: float | tuple[float, float] | None
    evaluate: Callable[[Mapping[str, Any]], tuple[str, Any, str]]
    needs: str = ""


@dataclass(frozen=True)
class ReproductionRow:
    """One row of the reproduction table."""

    id: str
    section: str
    claim: str
    paper: str
    ours: str
    verdict: str
    rule: str

    def to_dict(self) -> dict[str, str]:
        return {
            "id": self.id,
            "section": self.section,
            "claim": self.claim,
            "paper": self.paper,
            "ours": self.ours,
            "verdict": self.verdict,
            "rule": self.rule,
        }


def _fmt(v: Any, digits: int = 4) -> str:
    if v is None:
        return "—"
    if isinstance(v, tuple | list):  # a window (a list once the facts went through JSON)
        return f"[{_fmt(v[0], digits)}, {_fmt(v[1], digits)}]"
    return f"{v:.{digits}g}"


def _counts(f):
    n_lp, n_hb = f["base_n_LP"], f["base_n_HB"]
    feature = EXACT if (n_lp, n_hb) == (4, 1) else PARTIAL if n_lp >= 1 and n_hb >= 1 else ABSENT
    return f"{n_lp} LP + {n_hb} steering HB at V0 = {f['base_V0']:g} m/s", None, feature


def _order(f):
    ours = f["base_order"]
    target = ["LP", "LP", "HB", "LP", "LP"]
    text = " – ".join(f["base_labels"]) or "no special point"
    if ours == target:
        return text, None, EXACT
    if ours and ours == target[: len(ours)]:
        return text + f" (the first {len(ours)} of the paper's 5)", None, PARTIAL
    return text, None, ABSENT


def _stability(f):
    ours = ["S" if s else "U" for s in f["base_segments_stable"]]
    target = list("SUUSUS")
    text = "".join(ours) + " (S stable, U unstable, L1 first)"
    if ours == target:
        return text, None, EXACT
    if ours and ours == target[: len(ours)]:
        return text + f" (the first {len(ours)} segments of the paper's 6)", None, PARTIAL
    return text, None, ABSENT


def _lp2_unstable(f):
    u = f.get("LP2_unstable")
    if u is None:
        return "no LP2", None, ABSENT
    ok = u[0] > 0 and u[1] > 0
    return f"unstable eigenvalues {u[0]} → {u[1]}", None, EXACT if ok else ABSENT


def _stable_cycle(f):
    sup = f["base_HB_supercritical"]
    if not sup:
        return "no steering HB", None, ABSENT
    l1 = f.get("HB1_l1", math.nan)
    text = f"HB1 l1 = {l1:.3g} ({'supercritical' if sup[0] else 'subcritical'})"
    if not f["base_cycles_computed"]:
        return text + "; cycles not computed", None, EXACT if sup[0] else ABSENT
    orbits = f.get("HB1_cycle", [])
    trusted = [o for o in orbits if o[6] == 0]
    if not trusted:
        return text + "; no orbit with trusted stable multipliers", None, PARTIAL
    text += (
        f"; {len(orbits)} orbits not known to be unstable, θ_l {orbits[0][0]:.4g} → "
        f"{orbits[-1][0]:.4g} rad ({len(trusted)} with trusted stable Floquet multipliers, "
        "the others untrusted)"
    )
    return text, None, EXACT if sup[0] else ABSENT


_PAPER_CYCLE = {"V": (4.52, 6.56), "beta": (-22.37, 4.53)}
"""[Y21] Fig. 6c (model_spec §7.2): the periodic motion's speed [m/s] and sideslip [deg]."""


def _window_matches(paper: tuple[float, float], ours: tuple[float, float]) -> bool:
    return verdict(EXACT, paper, ours) == REPRODUCED


def _orbit_text(o) -> str:
    return (f"V {o[2]:.3g}–{o[3]:.3g} m/s, β {o[4]:.3g}° … {o[5]:+.3g}° at θ_l = {o[0]:.4g} rad "
            f"(T {o[1]:.3g} s)")  # fmt: skip


def _cycle_amplitude(which):
    cols = {"V": (2, 3), "beta": (4, 5)}[which]
    target = _PAPER_CYCLE[which]

    def ev(f):
        if not f["base_cycles_computed"]:
            return "cycles not computed", None, ABSENT
        orbits = f.get("HB1_cycle", [])
        if not orbits:
            return "no stable orbit from HB1", None, ABSENT
        best = min(orbits, key=lambda o: max(abs(o[cols[0]] - target[0]),
                                             abs(o[cols[1]] - target[1])))  # fmt: skip
        text = (
            f"{_orbit_text(best)}: the orbit nearest the paper's {which} range of the "
            f"{len(orbits)} computed (θ_l {orbits[0][0]:.4g} → {orbits[-1][0]:.4g} rad)"
        )
        return text, (float(best[cols[0]]), float(best[cols[1]])), EXACT

    return ev


def _cycle_both(f):
    if not f["base_cycles_computed"]:
        return "cycles not computed", None, ABSENT
    orbits = f.get("HB1_cycle", [])
    if not orbits:
        return "no stable orbit from HB1", None, ABSENT
    v_ok = [o for o in orbits if _window_matches(_PAPER_CYCLE["V"], (o[2], o[3]))]
    b_ok = [o for o in orbits if _window_matches(_PAPER_CYCLE["beta"], (o[4], o[5]))]
    both = [o for o in v_ok if o in b_ok]
    if both:
        return f"one orbit has both: {_orbit_text(both[0])}", None, EXACT

    def where(ok):
        if not ok:
            return "no computed orbit"
        return f"θ_l {min(o[0] for o in ok):.4g}–{max(o[0] for o in ok):.4g} rad"

    text = (f"not on one orbit: speed range within 10 % at {where(v_ok)}, sideslip range at "
            f"{where(b_ok)}")  # fmt: skip
    return text, None, PARTIAL


def _purple(f):
    run = f.get("purple_run")
    if run is None:
        return "time run not done (no stable cycle family to place it)", None, ABSENT
    head = f"turn-in at θ_l = {run['theta']:.4g} rad from a {run['V_init']:g} m/s straight run"
    if run["outcome"] != "periodic":
        return f"{head} ends {run['outcome']} after {run['duration']:.0f} s", None, ABSENT
    lo, hi = run["V_range"]
    olo, ohi = run["orbit_V_range"]
    text = (f"{head} ends periodic after {run['duration']:.0f} s: V {lo:.3g}–{hi:.3g} m/s, "
            f"period {run['period']:.3g} s; the computed orbit at θ_l {run['orbit_theta']:.4g}: "
            f"V {olo:.3g}–{ohi:.3g} m/s")  # fmt: skip
    # the run must end on the family's orbit (ends within 2 % of its speed range), not on
    # another oscillation
    same = abs(lo - olo) <= 0.02 * ohi and abs(hi - ohi) <= 0.02 * ohi
    return text + ("" if same else " (a different oscillation)"), None, EXACT if same else PARTIAL


def _theta_of(label):
    def ev(f):
        th = f.get(f"{label}_theta")
        if th is None:
            return f"no {label}", None, ABSENT
        return f"{th:.4g} rad (V = {f[f'{label}_V']:.3g} m/s)", th, EXACT

    return ev


def _curves(name, n_fold, n_hopf, want_cp):
    def ev(f):
        if f"{name}_n_fold_curves" not in f:
            return "plane not computed", None, ABSENT
        nf, nh = f[f"{name}_n_fold_curves"], f[f"{name}_n_hopf_curves"]
        cps = f[f"{name}_LP1_curve_CP"]
        # A fold curve through a cusp has two saddle-node sheets (the paper's L1 and L2).
        sheets = nf + len(cps)
        text = f"{nf} fold curve(s) ({len(cps)} cusp(s) on the LP1 curve), {nh} Hopf curve(s)"
        if sheets == n_fold and nh == n_hopf and (not want_cp or cps):
            return text, None, EXACT
        if nf >= 1 and nh >= 1:
            return text, None, PARTIAL
        return text, None, ABSENT

    return ev


def _point(name, kind, which="any"):
    def ev(f):
        key = f"{name}_LP1_curve_{kind}" if which == "LP1" else f"{name}_{kind}"
        if key not in f:
            return "plane not computed", None, ABSENT
        pts = f[key]
        if not pts:
            return f"no {kind} with θ_l ∈ [0, π/2]", None, ABSENT
        th, v = pts[0]
        extra = f" (+{len(pts) - 1} more)" if len(pts) > 1 else ""
        return f"{kind} at {v:.4g} (θ_l = {th:.4g} rad){extra}", float(v), EXACT

    return ev


def _edge_claim(name, key):
    def ev(f):
        k = f"{name}_{key}"
        if k not in f:
            return "atlas not computed", None, ABSENT
        v = f[k]
        if v is None:
            side = "low" if key.endswith("below") else "high"
            return f"not stable for all θ_l at the {side} end of the range", None, ABSENT
        half = 0.5 * f[f"{name}_atlas_spacing"]
        return f"{v:.4g} (± {half:.2g}, atlas spacing)", float(v), EXACT

    return ev


def _window_claim(name, key):
    def ev(f):
        k = f"{name}_{key}"
        if k not in f:
            return "atlas not computed", None, ABSENT
        w = f[k]
        if w is None:
            return "no such window in the atlas", None, ABSENT
        return f"{_fmt(w)} (atlas values)", (float(w[0]), float(w[1])), EXACT

    return ev


def _shrinks(name):
    def ev(f):
        k = f"{name}_unstable_length"
        if k not in f:
            return "atlas not computed", None, ABSENT
        u = [x for x in f[k] if math.isfinite(x)]
        if len(u) < 2:
            return "too few atlas rows", None, ABSENT
        text = f"θ_l length without a stable turn {u[0]:.3g} → {u[-1]:.3g} rad"
        return text, None, EXACT if u[-1] < u[0] else ABSENT

    return ev


def _merger_claim(name, direction):
    def ev(f):
        k = f"{name}_merger_{direction}"
        if k not in f:
            return "atlas not computed", None, ABSENT
        m = f[k]
        side = "above" if direction == "up" else "below"
        if m is None:
            return (f"no merger: never stable for all θ_l {side} the base value in the range",
                    None, ABSENT)  # fmt: skip
        half = 0.5 * f[f"{name}_atlas_spacing"]
        text = (f"{m['value']:.4g} (± {half:.2g}: last row with folds {m['last_with_fold']:.4g}, "
                f"first stable for all θ_l {m['first_stable']:.4g})")  # fmt: skip
        if m["exceptions"]:
            ex = ", ".join(f"{v:.4g}" for v in m["exceptions"])
            text += (f"; {side} it stable for all θ_l on {m['n_beyond'] - len(m['exceptions'])}"
                     f" of {m['n_beyond']} rows, not at {ex}")  # fmt: skip
            return text, float(m["value"]), PARTIAL
        return (
            text + f"; stable for all θ_l on all {m['n_beyond']} rows {side}",
            float(m["value"]),
            EXACT,
        )

    return ev


def _bt_l2_l5(f):
    if "mu_BT" not in f:
        return "plane not computed", None, ABSENT
    on = f.get("mu_LP2_HB1_BT", [])
    if on:
        th, v = on[0]
        return (
            f"BT at {v:.4g} (θ_l = {th:.4g} rad) on the LP2 fold or HB1 Hopf curve",
            float(v),
            EXACT,
        )
    if f["mu_BT"]:
        th, v = f["mu_BT"][0]
        return (f"no BT on the LP2 fold or HB1 Hopf curve; a BT elsewhere at {v:.4g} "
                f"(θ_l = {th:.4g} rad)"), None, PARTIAL  # fmt: skip
    return "no BT with θ_l ∈ [0, π/2]", None, ABSENT


def _mu_base(f):
    mu = f["base_mu"]
    ok = abs(mu - 0.02) <= 1e-12
    return f"the base branch has μ = {mu:g}", None, EXACT if ok else ABSENT


def _mu_like_V0(f):
    a, b = f.get("mu_HB1_dtheta_dvalue"), f.get("V0_HB1_dtheta_dvalue")
    if a is None or b is None:
        return "HB1 curves not computed in both planes", None, ABSENT
    text = f"dθ_HB/dμ = {a:.3g} rad, dθ_HB/dV0 = {b:.3g} rad/(m/s)"
    return text, None, EXACT if a * b < 0 else ABSENT


CLAIMS: tuple[Claim, ...] = (
    Claim("7.1a", "7.1", "four saddle-nodes LP1–LP4 and one Hopf point at 77 m/s",
          "4 LP + 1 HB", None, _counts),
    Claim("7.1b", "7.1", "order L1–LP1–L2–LP2–L3–HB–L4–LP3–L5–LP4–L6",
          "LP LP HB LP LP", None, _order),
    Claim("7.1c", "7.1", "L1, L4, L6 stable; L2, L3, L5 unstable", "SUUSUS", None, _stability),
    Claim("7.1d", "7.1", "LP2 joins two unstable segments", "unstable on both sides", None,
          _lp2_unstable),
    Claim("7.1e", "7.1", "a stable limit cycle appears at HB", "supercritical", None,
          _stable_cycle),
    Claim("7.1f", "7.1", "LP1 ≈ 0.15 rad", "0.15 rad", 0.15, _theta_of("LP1")),
    Claim("7.1g", "7.1", "LP4 ≈ 0.55–0.6 rad", "0.575 rad", 0.575, _theta_of("LP4")),
    Claim("7.1h", "7.1", "LP3 ≈ 0.85 rad (L4 ends near 0.85)", "0.85 rad", 0.85,
          _theta_of("LP3")),
    Claim("7.1i", "7.1", "the purple region near L3 ends in periodic motion (Fig. 5c)",
          "periodic", None, _purple),
    Claim("7.2b", "7.2", "Hopf case: the periodic motion's speed range (Fig. 6c)",
          "4.52–6.56 m/s", _PAPER_CYCLE["V"], _cycle_amplitude("V")),
    Claim("7.2c", "7.2", "Hopf case: the periodic motion's sideslip range (Fig. 6c)",
          "−22.37° … +4.53°", _PAPER_CYCLE["beta"], _cycle_amplitude("beta")),
    Claim("7.2d", "7.2", "Hopf case: both ranges on one periodic motion", "one orbit", None,
          _cycle_both),
    Claim("7.3a", "7.3", "L1, L2 saddle-node curves and L3 a Hopf curve in (θ_l, V0)",
          "2 fold sheets + 1 Hopf", None, _curves("V0", 2, 1, True), "V0"),
    Claim("7.3b", "7.3", "L1 and L2 meet at a cusp CP (V0 ≈ 45, implied by the [45, 55] window)",
          "CP at ≈ 45 m/s", 45.0, _point("V0", "CP", "LP1"), "V0"),
    Claim("7.3c", "7.3", "L1 meets the Hopf curve L3 at BT, V0 ≈ 60 m/s", "BT at 60 m/s", 60.0,
          _point("V0", "BT", "LP1"), "V0"),
    Claim("7.3d", "7.3", "V0 < 45 m/s: stable for all θ_l", "45 m/s", 45.0,
          _edge_claim("V0", "stable_all_below"), "V0"),
    Claim("7.3e", "7.3", "V0 ∈ [45, 55]: only two saddle-nodes (Fig. 8a)", "[45, 55] m/s",
          (45.0, 55.0), _window_claim("V0", "window_two_LP_no_HB"), "V0"),
    Claim("7.3f", "7.3", "V0 ∈ [55, 58]: two Hopf points HB1, HB2 (Fig. 8b)", "[55, 58] m/s",
          (55.0, 58.0), _window_claim("V0", "window_two_HB"), "V0"),
    Claim("7.3g", "7.3", "V0 ∈ [60, 82]: the structure of Fig. 4", "[60, 82] m/s", (60.0, 82.0),
          _window_claim("V0", "window_base_structure"), "V0"),
    Claim("7.3h", "7.3", "V0 > 82 m/s: LP1 and LP4 merge, stable for all θ_l", "82 m/s", 82.0,
          _merger_claim("V0", "up"), "V0"),
    Claim("7.4a", "7.4", "S_r ∈ [0, 3.3095]: the structure of Fig. 4", "[0, 3.3095] m²",
          (0.0, 3.3095), _window_claim("rudder_area", "window_base_structure"), "rudder_area"),
    Claim("7.4b", "7.4", "the unstable region shrinks as S_r grows", "shrinks", None,
          _shrinks("rudder_area"), "rudder_area"),
    Claim("7.4c", "7.4", "S_r = 3.3095 m²: LP1 and LP4 meet; stable for all θ_l above",
          "3.3095 m²", 3.3095, _merger_claim("rudder_area", "up"), "rudder_area"),
    Claim("7.5a", "7.5", "four fold curves L1–L4 and one Hopf curve L5 in (θ_l, μ)",
          "4 fold + 1 Hopf", None, _curves("mu", 4, 1, False), "mu"),
    Claim("7.5b", "7.5", "μ = 0.02 reproduces Fig. 4", "μ = 0.02", None, _mu_base),
    Claim("7.5c", "7.5", "μ < 0.008: folds on L1 and L4 merge, stable for all θ_l", "0.008",
          0.008, _merger_claim("mu", "down"), "mu"),
    Claim("7.5d", "7.5", "μ ≈ 0.04: BT (fold L2 meets the Hopf curve L5)", "BT at 0.04", 0.04,
          _bt_l2_l5, "mu"),
    Claim("7.5e", "7.5", "just above μ = 0.04: two Hopf points (like Fig. 8b)", "> 0.04",
          None, _window_claim("mu", "window_two_HB"), "mu"),
    Claim("7.5f", "7.5", "μ ∈ [0.045, 0.055]: folds only, no Hopf (like Fig. 8a)",
          "[0.045, 0.055]", (0.045, 0.055), _window_claim("mu", "window_LP_no_HB"), "mu"),
    Claim("7.5g", "7.5", "μ > 0.055: stable for all θ_l", "0.055", 0.055,
          _edge_claim("mu", "stable_all_above"), "mu"),
    Claim("7.5h", "7.5", "raising μ acts like lowering V0 (Hopf θ_l moves the other way)",
          "opposite trends", None, _mu_like_V0, "mu"),
)  # fmt: skip
"""The claims of model_spec §7.1 and §7.3–7.5, and the limit-cycle amplitude of §7.2 (the other
§7.2 time-domain checks, points A and B, are the harness's)."""


def _rule(c: Claim) -> str:
    if c.paper_value is None:
        return "structure: reproduced if exact, qualitative if partial, else not reproduced"
    return (
        f"number: reproduced within {100 * RTOL:g} % of the paper's value, qualitative if the "
        "feature exists but the number is off, not reproduced if the feature is absent"
    )


def reproduction_table(
    facts: Mapping[str, Any], claims: Sequence[Claim] = CLAIMS
) -> list[ReproductionRow]:
    """One row per claim (see the module docstring for the verdict rules).

    A claim whose plane was not computed (``needs`` not in ``facts["planes"]``) is a row with
    the verdict "not reproduced" and the reason.
    """
    rows = []
    planes = facts.get("planes", ())
    for c in claims:
        if c.needs and c.needs not in planes:
            ours, value, feature = f"the {c.needs} plane was not computed", None, ABSENT
        else:
            try:
                ours, value, feature = c.evaluate(facts)
            except KeyError as exc:
                ours, value, feature = f"fact {exc} missing", None, ABSENT
        rows.append(
            ReproductionRow(
                id=c.id,
                section=c.section,
                claim=c.text,
                paper=c.paper,
                ours=ours,
                verdict=verdict(feature, c.paper_value, value),
                rule=_rule(c),
            )
        )
    return rows


def table_markdown(rows: Sequence[ReproductionRow], title: str = "") -> str:
    """The table as GitHub markdown (with a verdict count line)."""
    lines = [f"# {title}", ""] if title else []
    counts: dict[str, int] = {}
    for r in rows:
        counts[r.verdict] = counts.get(r.verdict, 0) + 1
    order = (REPRODUCED, QUALITATIVE, NOT_REPRODUCED)
    lines.append("Verdicts: " + ", ".join(f"{counts.get(v, 0)} {v}" for v in order))
    lines += [
        "",
        "| id | claim ([Y21], spec §7) | paper | ours | verdict |",
        "|---|---|---|---|---|",
    ]
    for r in rows:
        cells = [r.id, r.claim, r.paper, r.ours, f"**{r.verdict}**"]
        lines.append("| " + " | ".join(c.replace("|", "\\|") for c in cells) + " |")
    lines += [
        "",
        "Rules: a number is *reproduced* within "
        f"{100 * RTOL:g} % of the paper's value (a window: both ends within {100 * RTOL:g} % of "
        "the paper's range), *qualitative* if the feature exists but the number is off or the "
        "structure is only partly there, *not reproduced* if the feature is absent. Atlas "
        "windows and edges are resolved to the atlas spacing.",
        "",
    ]
    return "\n".join(lines)
