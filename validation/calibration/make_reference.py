"""Write tests/data/calibration_reference.json from a run of the calibrated set at 77 m/s.

The file is the stored reference of tests/validation/test_calibration.py: the order, class,
segment stabilities and special points of the 77 m/s branch, each with its tolerance and a
dated reason. Re-run only when the calibrated set (or the model) changes on purpose::

    python validation/calibration/make_reference.py reduced_model/default_uav.toml
"""

from __future__ import annotations

import datetime
import json
import sys
from pathlib import Path

from reduced_model import load_parameters
from validation.calibration import TREND_TARGETS, classify_structure, structure_at

ROOT = Path(__file__).resolve().parents[2]
OUT = ROOT / "tests" / "data" / "calibration_reference.json"


def main(argv: list[str] | None = None) -> int:
    args = sys.argv[1:] if argv is None else argv
    path = Path(args[0]).resolve()
    st = structure_at(load_parameters(path), 77.0)
    if st["status"] != "ok":
        raise SystemExit(f"the run failed: {st['message']}")
    day = datetime.date.today().isoformat()
    why = (
        f"{day}: our run of the calibrated set (issue 5 item 4), reduced model + continuation "
        "engine; located to 1e-10, the tolerance covers step-size dependent locating and "
        "engine refinements, not model or parameter changes"
    )
    pts = []
    for d in st["points"]:
        if d["artefact"]:
            continue
        r = {
            "label": d["label"], "kind": d["kind"], "theta": d["theta"], "V": d["V"],
            "unstable": d["unstable"], "tol_theta": 1e-3, "tol_V": 0.05, "reason": why,
        }  # fmt: skip
        if d["kind"] == "HB":
            r.update(mode=d["mode"], omega=d["omega"], tol_omega_rel=1e-3,
                     l1_sign=1.0 if d["l1"] > 0 else -1.0)  # fmt: skip
        pts.append(r)
    ref = {
        "parameter_file": str(path.relative_to(ROOT)),
        "V0": 77.0,
        "order": {"value": st["order"], "reason": f"{day}: [Y21] Fig. 4 order, matched"},
        "class": {"value": classify_structure(st), "reason": f"{day}: see order"},
        "segments": {
            "value": [
                {"label": s["label"], "stability": s["stability"], "n_unstable": s["n_unstable"]}
                for s in st["segments"]
            ],
            "reason": f"{day}: [Y21] Fig. 4 has L1, L4, L6 stable and L2, L3, L5 unstable; "
            "n_unstable = [min, max] count of eigenvalues with Re > 1e-9 1/s on the segment",
        },
        "points": pts,
        "trend": {
            "value": {
                f"{V0:g}": classify_structure(structure_at(load_parameters(path), V0))
                for V0 in TREND_TARGETS
            },
            "reason": f"{day}: classes of our run at the trend speeds of model_spec §7.3 "
            "(45 stable, 72-81 Fig. 4, 82 and 90 stable for the calibrated set)",
        },
        "timing_s": st["wall_time"],
    }
    OUT.parent.mkdir(parents=True, exist_ok=True)
    OUT.write_text(json.dumps(ref, indent=1) + "\n", encoding="utf-8")
    print(OUT)
    return 0


if __name__ == "__main__":
    sys.exit(main())
