"""Calibration toward the structure of [Y21] Fig. 4 (model_spec §7.1, §9.3, §11–§13).

The paper's Table 1 is lost, so its parameter values cannot be copied; instead the branch of
steady turns of the reduced model, continued in the steering angle θ_l ∈ [0, π/2] from the
straight trim, is compared with the structure the paper describes:

* at V0 = 77 m/s the order L1–LP1–L2–LP2–L3–HB–L4–LP3–L5–LP4–L6 (four folds and one Hopf of
  the slow speed–sideslip–yaw "steering" type), with L1, L4, L6 stable and L2, L3, L5 unstable;
  LP1 ≈ 0.15 rad with a speed on L1 near 70 m/s, LP3 ≈ 0.85 rad, LP4 ≈ 0.55–0.6 rad;
* the V0 trend: stable for every θ_l below 45 m/s, a Fig. 4-like structure for V0 in
  [60, 82] m/s, stable for every θ_l above 82 m/s.

:func:`structure_at` extracts the special points and segments of one branch as plain data;
:func:`score_structure` and :func:`score_trend` turn them into penalties (0 = the paper's
structure); :func:`evaluate` does both for a parameter set; :func:`toml_with_changes` writes a
candidate parameter file that keeps every comment of its base file and documents each change.

Conventions: speeds V = sqrt(u² + v²) [m/s], angles [rad]. No printing or file output here
(the driver ``validation/calibration/run_calibration.py`` does that).
"""

from __future__ import annotations

import math
import re
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from continuation import Event, Problem, Settings, continue_equilibria
from reduced_model import AircraftParameters, GroundModel, TrimError

__all__ = [
    "PAPER_ORDER",
    "TARGETS",
    "TREND_TARGETS",
    "Change",
    "classify_hopf",
    "classify_structure",
    "evaluate",
    "score_structure",
    "score_trend",
    "structure_at",
    "toml_with_changes",
    "trim_by_continuation",
]

# -- the paper's targets ---------------------------------------------------------------------
PAPER_ORDER: tuple[str, ...] = (
    "L1", "LP1", "L2", "LP2", "L3", "HB", "L4", "LP3", "L5", "LP4", "L6",
)  # fmt: skip
"""The order of segments and special points along the [Y21] Fig. 4 branch (model_spec §7.1)."""

_PAPER_KINDS = ("LP", "LP", "HB", "LP", "LP")
_PAPER_STABILITY = ("stable", "unstable", "unstable", "stable", "unstable", "stable")

TARGETS: Mapping[str, tuple[float, float, float]] = {
    # name: (target, half-width of the no-penalty band, penalty scale); [Y21] Fig. 4 prose
    "LP1_theta": (0.15, 0.01, 0.05),  # rad, "θ_l ≲ 0.15 ... converges to L1"
    "LP1_V": (70.0, 3.0, 10.0),  # m/s, Fig. 6: A and B reach 70 m/s on L1
    "LP3_theta": (0.85, 0.02, 0.05),  # rad, "θ_l ∈ [0.55, 0.85] ... converges to L4"
    "LP4_theta": (0.575, 0.025, 0.05),  # rad, "θ_l ≳ 0.6 ... converges to L6", LP4 ≈ 0.55-0.6
    "HB_V": (5.5, 1.0, 5.0),  # m/s, Fig. 6c: the cycle runs at 4.52-6.56 m/s
}
_L1_PENALTY = 2.0  # l1 > 0 at the HB: the cycle born there is unstable, [Y21] has a stable one
"""Quantitative targets at V0 = 77 m/s: (value, tolerance band, scale) of each penalty term."""

TREND_TARGETS: Mapping[float, tuple[str, ...]] = {
    45.0: ("stable_all",),  # "V0 < 45: stable for all θ_l"
    60.0: ("fig4",),  # "[60, 82]: similar to Fig. 4" (60 is the BT, an edge)
    72.0: ("fig4",),
    77.0: ("fig4",),
    82.0: ("fig4", "stable_all"),  # the merger LP1/LP4 at 82: either side is acceptable
    90.0: ("stable_all",),  # "V0 > 82: no bifurcation in the whole parameter space"
}
"""Accepted structure classes of the V0 trend (model_spec §7.3)."""

_TREND_WEIGHT = {45.0: 1.0, 60.0: 0.5, 72.0: 1.0, 77.0: 0.0, 82.0: 0.5, 90.0: 1.0}
# 77 is scored in detail by score_structure; 60 and 82 sit on the paper's own boundaries.

_U, _V, _R = 0, 1, 5  # state indices of u, v, r (reduced_model.REDUCED_STATES)
_HALF_PI = 0.5 * math.pi
_ARTEFACT_DTHETA = 2e-3  # rad: a fold this close to π/2 is the ±90° slip reflection (§11)
# Absolute threshold on Re λ [1/s] for counting unstable eigenvalues. The engine's rule is
# relative to max|λ| (about 1e4 1/s here: the stiff stroke modes), which counts a real
# eigenvalue of +5e-5 1/s next to a fold as stable and makes LP1/LP4 look like (0, 0) folds;
# the round-off level of the eigenvalues is about eps·|J| ≈ 1e-12 1/s.
_UNSTABLE_TOL = 1e-9


def _settings() -> Settings:
    # the lead's check settings (2-4 s per branch at 77 m/s)
    return Settings(ds=1e-3, ds_max=0.05, max_steps=4000)


# -- Hopf classification ---------------------------------------------------------------------
def classify_hopf(q: np.ndarray, threshold: float = 0.5) -> tuple[str, float]:
    """Mode of a Hopf point from its critical eigenvector ``q`` (12 reduced states).

    Returns ``(mode, share)`` with ``share = |q_(u,v,r)|² / |q|²`` (the eigenvector normalised
    as given, i.e. in SI units of the states); ``"steering"`` when ``share >= threshold`` (the
    slow speed–sideslip–yaw oscillation of [Y21]'s limit cycle), else ``"suspension"``
    (heave/pitch/roll, model_spec §3.5 and §9.4).
    """
    q = np.asarray(q, dtype=complex).ravel()
    tot = float(np.sum(np.abs(q) ** 2))
    if q.size < 6 or tot == 0.0 or not math.isfinite(tot):
        return "unknown", math.nan
    share = float(np.sum(np.abs(q[[_U, _V, _R]]) ** 2) / tot)
    return ("steering" if share >= threshold else "suspension"), share


# -- straight-run trim with a homotopy fallback ---------------------------------------------
def trim_by_continuation(
    params: AircraftParameters, V0: float, start_speeds: Sequence[float] = (77.0, 70.0, 60.0)
) -> tuple[np.ndarray, float, str]:
    """Straight-run trim at ``V0`` [m/s] by continuation in the thrust from a lower speed.

    ``GroundModel.trim_straight`` starts Newton from a static guess that clips the strokes to
    [0, s_max]; when the nose strut is unloaded toward its extension stop at high speed (a
    nose-up C_m0) that guess does not converge. Here the symmetric straight run is continued
    in the thrust F_t from a converged trim at the first of ``start_speeds`` below ``V0`` until
    the speed V = sqrt(u² + v²) crosses ``V0``; the crossing is located as an event.

    Returns ``(x, thrust, message)``; raises :class:`TrimError` when no start trim exists,
    the continuation does not reach ``V0``, or a tyre leaves the ground there.
    """
    model = GroundModel(params.replace(steer_angle=0.0))
    start = None
    for Vs in start_speeds:
        if Vs < V0:
            try:
                start = model.trim_straight(float(Vs))
                break
            except TrimError:
                continue
    if start is None:
        raise TrimError(V0, "no start trim below V0 for the thrust continuation")
    # a model with an explicit thrust: its own trim at params.V0 (the failing one) is never run
    vf = GroundModel(params.replace(steer_angle=0.0), thrust=start.thrust).vector_field(
        free=("thrust",)
    )
    prob = Problem(vf.f, start.x, np.array([start.thrust]), jac=vf.jac, dfdp=vf.dfdp,
                   names=vf.names)  # fmt: skip
    sb = np.array([(-np.inf, np.inf)] * start.x.size)
    sb[_U] = (0.0, V0 + 2.0)
    ev = Event(lambda x, p: float(math.hypot(x[_U], x[_V]) - V0), "Vcross")
    br = continue_equilibria(
        prob, 0, (start.thrust, 10.0 * start.thrust + 1e4),
        Settings(ds=5.0, ds_max=200.0, max_steps=800), direction="forward", state_bounds=sb,
        events=(ev,),
    )  # fmt: skip
    hits = br.points("Vcross")
    if not hits or not hits[0].converged:
        raise TrimError(V0, f"thrust continuation from {start.V0:g} m/s did not reach V0 "
                            f"({br.message})")  # fmt: skip
    x, T = np.array(hits[0].x), float(hits[0].p[0])
    P = GroundModel(params.replace(steer_angle=0.0), thrust=T).outputs(x, ("P_n", "P_ml"))
    Pn, Pm = float(P["P_n"]), float(P["P_ml"])
    if min(Pn, Pm) < 1e-3 * params.mass * params.g:
        raise TrimError(V0, f"a tyre leaves the ground (P_n = {Pn:.4g} N, P_m = {Pm:.4g} N)")
    return x, T, f"trim by thrust continuation from {start.V0:g} m/s (P_n = {Pn:.4g} N)"


# -- one branch ------------------------------------------------------------------------------
def structure_at(
    params: AircraftParameters,
    V0: float = 77.0,
    *,
    v_floor: float = 0.5,
    settings: Settings | None = None,
    progress: Callable[[int, float], None] | None = None,
) -> dict[str, Any]:
    """Special points and segments of the steady-turn branch at one trim speed.

    The thrust is trimmed for a straight run at ``V0`` [m/s] and frozen; the equilibria are
    continued in θ_l from 0 toward π/2 (forward only, the mirror image covers θ_l < 0) until
    θ_l reaches a bound or the forward speed u drops below ``v_floor`` [m/s] (model_spec §9.4:
    near V → 0 the friction regularisation decides the solution).

    Returns
    -------
    dict
        ``V0``, ``status`` (``"ok"``, ``"trim_failed"`` or ``"partial"`` when the continuation
        failed part-way; the data up to the failure are kept), ``message``, ``thrust`` [N],
        ``branch_status``, ``n_points``, ``wall_time`` [s], ``theta_end``, ``V_end``,
        ``V_min``, ``trim_loads`` ([P_n, P_m each] [N]), ``nose_share`` (of the total
        tyre load), ``trim_strokes`` ([s_n, s_m] [m]), ``points`` (one dict per LP/HB in
        branch order: ``label``, ``kind``, ``theta``, ``V``, ``unstable`` = [before, after]
        unstable eigenvalue counts, ``converged``, ``artefact``, ``x`` (the located reduced
        state), ``index`` (branch point before it), and for HB ``omega``
        [rad/s], ``l1``, ``mode``, ``share_uvr``), ``segments`` (``label``,
        ``theta`` and ``V`` at both ends, ``stability`` ``"stable"``/``"unstable"``/
        ``"mixed"``, ``n_unstable`` = [min, max], ``theta_mid`` and ``x_mid``: a branch point
        in its middle) and ``order`` (e.g. ``"L1-LP1-L2"``).
        Folds within 2e-3 rad of π/2 are flagged ``artefact`` (the ±90° slip reflection of
        model_spec §11) and take no part in segments, labels or order. ``curve`` holds the
        branch itself: ``theta``, ``V``, ``beta`` (sideslip atan2(v, u) [rad]) and
        ``n_unstable`` per point, as lists.
    """
    t0 = time.perf_counter()
    out: dict[str, Any] = {
        "V0": float(V0), "status": "ok", "message": "", "thrust": math.nan,
        "branch_status": "", "n_points": 0, "wall_time": 0.0, "theta_end": math.nan,
        "V_end": math.nan, "V_min": math.nan, "points": [], "segments": [], "order": "",
        "curve": {"theta": [], "V": [], "n_unstable": [], "beta": []},
    }  # fmt: skip
    pV = params.replace(V0=float(V0), steer_angle=0.0)
    trim_note = ""
    try:
        trim = GroundModel(pV).trim_straight(float(V0))
        x0, thrust = np.array(trim.x), float(trim.thrust)
    except TrimError as exc:
        try:
            x0, thrust, trim_note = trim_by_continuation(pV, float(V0))
        except TrimError as exc2:
            out.update(status="trim_failed", message=f"{exc}; fallback: {exc2}")
            out["wall_time"] = time.perf_counter() - t0
            return out
    # the thrust is given explicitly (retrim is irrelevant: only the steering angle is free)
    model = GroundModel(pV, thrust=thrust)
    loads = model.outputs(x0, ("P_n", "P_ml", "P_mr"))
    Pn, Pm = float(loads["P_n"]), 0.5 * float(loads["P_ml"] + loads["P_mr"])
    out["trim_loads"] = [Pn, Pm]
    out["nose_share"] = Pn / (Pn + 2.0 * Pm)
    out["trim_strokes"] = [float(x0[9]), float(x0[10])]
    vf = model.vector_field(free=("steer_angle",))
    prob = Problem(vf.f, x0, vf.p0, jac=vf.jac, dfdp=vf.dfdp, names=vf.names)
    sb = np.array([(-np.inf, np.inf)] * x0.size)
    sb[_U] = (v_floor, np.inf)
    br = continue_equilibria(
        prob, 0, (0.0, _HALF_PI), settings or _settings(), direction="forward",
        state_bounds=sb, progress=progress,
    )  # fmt: skip
    out["thrust"] = thrust
    out["branch_status"] = br.status.name
    out["n_points"] = len(br)
    if not br.success:
        out["status"] = "partial"
    out["message"] = "; ".join(m for m in (trim_note, br.message) if m)
    theta = br.param_values
    V = np.hypot(br.x[:, _U], br.x[:, _V])
    out["theta_end"], out["V_end"] = float(theta[-1]), float(V[-1])
    out["V_min"] = float(V.min())
    n_unst = np.sum(br.eigenvalues.real > _UNSTABLE_TOL, axis=1)
    stable = n_unst == 0
    out["curve"] = {
        "theta": theta.tolist(), "V": V.tolist(), "n_unstable": n_unst.tolist(),
        "beta": np.arctan2(br.x[:, _V], br.x[:, _U]).tolist(),
    }  # fmt: skip

    pts: list[dict[str, Any]] = []
    for sp in br.special_points:
        if sp.kind not in ("LP", "HB"):
            continue
        th = float(sp.p[0])
        d: dict[str, Any] = {
            "kind": sp.kind, "theta": th, "V": float(math.hypot(sp.x[_U], sp.x[_V])),
            "unstable": [int(n_unst[sp.index]), int(n_unst[min(sp.index + 1, len(br) - 1)])],
            "converged": bool(sp.converged), "index": int(sp.index),
            "artefact": bool(sp.kind == "LP" and th > _HALF_PI - _ARTEFACT_DTHETA),
            "x": [float(v) for v in sp.x],
        }  # fmt: skip
        if sp.kind == "HB":
            d["omega"] = float(sp.data.get("omega", math.nan))
            l1 = sp.data.get("l1", math.nan)
            d["l1"] = float(np.real(l1)) if l1 is not None else math.nan
            q = sp.data.get("q")
            d["mode"], d["share_uvr"] = (
                classify_hopf(np.asarray(q)) if q is not None else ("unknown", math.nan)
            )
        pts.append(d)
    counters = {"LP": 0, "HB": 0}
    real = [d for d in pts if not d["artefact"]]
    for d in real:
        counters[d["kind"]] += 1
        d["label"] = f"{d['kind']}{counters[d['kind']]}"
    for d in pts:
        d.setdefault("label", f"{d['kind']}-artefact")

    # segments between consecutive (real) special points; point i of the branch belongs to
    # the segment after special point sp when i > sp.index
    cuts = [d["index"] for d in real]
    bounds_idx = [0, *[c + 1 for c in cuts], len(br)]
    segs: list[dict[str, Any]] = []
    for k in range(len(bounds_idx) - 1):
        lo, hi = bounds_idx[k], bounds_idx[k + 1]
        if hi <= lo:  # two points located in one step: an empty segment
            stab, nu = "empty", [0, 0]
            th_a = th_b = float(theta[min(lo, len(br) - 1)])
            v_a = v_b = float(V[min(lo, len(br) - 1)])
        else:
            st = stable[lo:hi]
            stab = "stable" if st.all() else ("unstable" if not st.any() else "mixed")
            nu = [int(n_unst[lo:hi].min()), int(n_unst[lo:hi].max())]
            th_a, th_b = float(theta[lo]), float(theta[hi - 1])
            v_a, v_b = float(V[lo]), float(V[hi - 1])
        mid = min((lo + hi) // 2, len(br) - 1)
        segs.append(
            {"label": f"L{k + 1}", "theta": [th_a, th_b], "V": [v_a, v_b], "stability": stab,
             "n_unstable": nu, "theta_mid": float(theta[mid]),
             "x_mid": [float(v) for v in br.x[mid]]}
        )  # fmt: skip
    order: list[str] = []
    for k, s in enumerate(segs):
        order.append(s["label"])
        if k < len(real):
            order.append(real[k]["label"])
    out["points"] = pts
    out["segments"] = segs
    out["order"] = "-".join(order)
    out["wall_time"] = time.perf_counter() - t0
    return out


# -- classification and scores ---------------------------------------------------------------
def _real_points(st: Mapping[str, Any]) -> list[Mapping[str, Any]]:
    return [d for d in st["points"] if not d["artefact"]]


def classify_structure(st: Mapping[str, Any]) -> str:
    """Class of a branch: ``"stable_all"``, ``"fig4"``, ``"failed"`` or a signature.

    ``"stable_all"``: no fold or Hopf and every point stable (a stable steady turn for every
    θ_l reached). ``"fig4"``: the [Y21] Fig. 4 pattern LP, LP, HB (steering), LP, LP with
    segments stable, unstable, unstable, stable, unstable, stable. Otherwise the kinds in
    branch order with the stability of each segment, e.g. ``"S|LP|U|LP|U|HB|S"``.
    """
    if st["status"] == "trim_failed":
        return "failed"
    real = _real_points(st)
    segs = st["segments"]
    if not real and segs and all(s["stability"] == "stable" for s in segs):
        return "stable_all"
    kinds = tuple(d["kind"] for d in real)
    stab = tuple(s["stability"] for s in segs)
    hb_ok = all(d.get("mode") == "steering" for d in real if d["kind"] == "HB")
    if kinds == _PAPER_KINDS and stab == _PAPER_STABILITY and hb_ok:
        return "fig4"
    sig = []
    for k, s in enumerate(segs):
        sig.append({"stable": "S", "unstable": "U"}.get(s["stability"], "M"))
        if k < len(real):
            d = real[k]
            sig.append("HBs" if d["kind"] == "HB" and d.get("mode") != "steering" else d["kind"])
    return "|".join(sig)


def _band(value: float, name: str) -> float:
    target, tol, scale = TARGETS[name]
    if not math.isfinite(value):
        return 10.0
    return max(0.0, abs(value - target) - tol) / scale


def _levenshtein(a: Sequence[str], b: Sequence[str]) -> int:
    prev = list(range(len(b) + 1))
    for i, ca in enumerate(a, 1):
        cur = [i]
        for j, cb in enumerate(b, 1):
            cur.append(min(prev[j] + 1, cur[j - 1] + 1, prev[j - 1] + (ca != cb)))
        prev = cur
    return prev[-1]


def score_structure(st: Mapping[str, Any]) -> dict[str, float]:
    """Penalties of a V0 = 77 m/s branch against [Y21] Fig. 4 (0 = the paper's structure).

    Terms: ``order`` = 10 × edit distance between the kinds of the special points and
    (LP, LP, HB, LP, LP) (a suspension Hopf counts as a different kind); ``stability`` = 5 per
    segment whose stability differs from (S, U, U, S, U, S) (only when the kinds match);
    ``LP1_theta``, ``LP1_V``, ``LP3_theta``, ``LP4_theta``, ``HB_V``: distance outside the
    tolerance band of :data:`TARGETS` over its scale (only when the kinds match); ``HB_l1`` =
    2 when the first Lyapunov coefficient is positive (a subcritical Hopf: [Y21] reports a
    stable cycle born at HB); ``total``.
    """
    if st["status"] == "trim_failed":
        return {"order": 100.0, "total": 100.0}
    real = _real_points(st)
    kinds = [
        "HBs" if d["kind"] == "HB" and d.get("mode") != "steering" else d["kind"] for d in real
    ]
    s: dict[str, float] = {"order": 10.0 * _levenshtein(kinds, _PAPER_KINDS)}
    if tuple(kinds) == _PAPER_KINDS:
        stab = [g["stability"] for g in st["segments"]]
        s["stability"] = 5.0 * sum(a != b for a, b in zip(stab, _PAPER_STABILITY, strict=True))
        lp = [d for d in real if d["kind"] == "LP"]
        hb = next(d for d in real if d["kind"] == "HB")
        s["LP1_theta"] = _band(lp[0]["theta"], "LP1_theta")
        s["LP1_V"] = _band(lp[0]["V"], "LP1_V")
        s["LP3_theta"] = _band(lp[2]["theta"], "LP3_theta")
        s["LP4_theta"] = _band(lp[3]["theta"], "LP4_theta")
        s["HB_V"] = _band(hb["V"], "HB_V")
        s["HB_l1"] = _L1_PENALTY if not hb.get("l1", math.nan) < 0.0 else 0.0
    if st["status"] == "partial":
        s["partial"] = 5.0
    s["total"] = float(sum(s.values()))
    return s


def score_trend(structures: Mapping[float, Mapping[str, Any]]) -> dict[str, Any]:
    """Penalty of the V0 trend: 5 × weight for each V0 whose class is not accepted.

    ``structures`` maps V0 [m/s] to :func:`structure_at` results (keys of
    :data:`TREND_TARGETS`; missing speeds are skipped). Returns ``classes`` (V0 -> class),
    ``matched`` (V0 -> bool) and ``total``.
    """
    classes: dict[float, str] = {}
    matched: dict[float, bool] = {}
    total = 0.0
    for V0, ok in TREND_TARGETS.items():
        if V0 not in structures:
            continue
        c = classify_structure(structures[V0])
        classes[V0] = c
        matched[V0] = c in ok
        if not matched[V0]:
            total += 5.0 * _TREND_WEIGHT[V0]
    return {"classes": classes, "matched": matched, "total": total}


def evaluate(
    params: AircraftParameters, speeds: Sequence[float] = tuple(TREND_TARGETS)
) -> dict[str, Any]:
    """Structure at each speed of ``speeds`` [m/s] (77 always included) and both scores.

    Returns ``structures`` (V0 -> :func:`structure_at` dict), ``score77``
    (:func:`score_structure` of the 77 m/s branch), ``trend`` (:func:`score_trend`),
    ``total`` (sum of both totals) and ``wall_time`` [s].
    """
    t0 = time.perf_counter()
    vs = sorted({77.0, *map(float, speeds)})
    structures = {V0: structure_at(params, V0) for V0 in vs}
    s77 = score_structure(structures[77.0])
    tr = score_trend(structures)
    return {
        "structures": structures,
        "score77": s77,
        "trend": tr,
        "total": s77["total"] + tr["total"],
        "wall_time": time.perf_counter() - t0,
    }


# -- candidate files -------------------------------------------------------------------------
@dataclass(frozen=True)
class Change:
    """One calibrated value: the new ``value`` and why (``reason``, ``plausible`` range)."""

    value: float
    reason: str
    plausible: str


_LINE = re.compile(r"^(?P<name>[A-Za-z_][A-Za-z0-9_]*)(?P<eq>\s*=\s*)(?P<val>[^#\s]+)(?P<rest>.*)$")


def toml_with_changes(text: str, changes: Mapping[str, Change], header: str = "") -> str:
    """The parameter file ``text`` with the values in ``changes`` replaced and documented.

    Each changed line becomes ``name = new  # CALIBRATED: old -> new; reason; plausible
    range`` followed by the original comment on the next line. ``header`` (lines without the
    leading ``#``) is prepended as a comment block. Raises ``KeyError`` naming a field of
    ``changes`` that is not in ``text``.
    """
    seen: set[str] = set()
    lines = []
    for line in text.splitlines():
        m = _LINE.match(line)
        if m and m.group("name") in changes:
            name = m.group("name")
            c = changes[name]
            seen.add(name)
            old = m.group("val")
            lines.append(
                f"{name}{m.group('eq')}{c.value!r}  # CALIBRATED: {old} -> {c.value!r}; "
                f"{c.reason}; plausible {c.plausible}"
            )
            rest = m.group("rest").strip()
            if rest:
                lines.append(f"    {rest}  (original comment)")
            continue
        lines.append(line)
    missing = set(changes) - seen
    if missing:
        raise KeyError(f"fields not found in the parameter file: {sorted(missing)}")
    head = "".join(f"# {h}\n" if h else "#\n" for h in header.splitlines())
    return head + "\n".join(lines) + "\n"
