"""The ``uavbif`` command line: bad input is one line on stderr and exit 2, no traceback.

Each kind of bad input goes through :func:`validation.cli.main` in-process (the console script
is ``sys.exit(main())``, so its return value is the exit status); a representative case of each
error path (bad parameter file, bad number, unwritable directory, usage) and the commands that
work also run as real subprocesses (``python -m validation.cli``), which pay the ~1.5 s start-up
of the compiled kernels each. ``params show/check/trim`` work on the shipped set, and a short
``simulate`` writes its CSV, JSON and PNG files.
"""

from __future__ import annotations

import csv
import json
import math
import re
import subprocess
import sys
import warnings
from pathlib import Path

import pytest

from reduced_model import default_parameter_path, default_parameters
from validation.cli import main

ROOT = Path(__file__).resolve().parents[2]
DEFAULT_TEXT = default_parameter_path().read_text(encoding="utf-8")


def run(*args: str, timeout: float = 120.0) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "validation.cli", *args],
        capture_output=True,
        text=True,
        cwd=ROOT,
        timeout=timeout,
    )


class Result:
    """What a CLI invocation produced (same fields as subprocess.CompletedProcess)."""

    def __init__(self, returncode: int, stdout: str, stderr: str) -> None:
        self.returncode, self.stdout, self.stderr = returncode, stdout, stderr


@pytest.fixture
def cli(capsys):
    """Run ``uavbif ARGS`` in-process through ``main``; returns a Result."""

    def call(*args: str) -> Result:
        capsys.readouterr()
        code = main(list(args))
        out, err = capsys.readouterr()
        return Result(code, out, err)

    return call


def assert_usage_error(proc, *fragments: str) -> None:
    assert proc.returncode == 2, (proc.returncode, proc.stdout, proc.stderr)
    err = proc.stderr
    assert err.endswith("\n") and err.count("\n") == 1, repr(err)  # exactly one line
    assert "Traceback" not in err and proc.stdout == ""
    assert err.startswith("uavbif")
    for frag in fragments:
        assert frag in err, (frag, err)


def with_value(key: str, value: str) -> str:
    pattern = re.compile(rf"^{re.escape(key)}\s*=\s*[^#\n]*", re.M)
    assert pattern.search(DEFAULT_TEXT)
    return pattern.sub(f"{key} = {value} ", DEFAULT_TEXT, count=1)


BAD_FILES = [
    ("unknown key", DEFAULT_TEXT + "\n[x]\nwingspan = 1.0\n", "wingspan"),
    ("missing key", re.sub(r"^Iz\s*=.*$", "", DEFAULT_TEXT, count=1, flags=re.M), "Iz"),
    ("non-numeric", with_value("mass", '"heavy"'), "mass"),
    ("bool", with_value("mu", "false"), "mu"),
    ("nan", with_value("k_zm", "nan"), "k_zm"),
    ("inf", with_value("S", "-inf"), "S"),
    ("negative mass", with_value("mass", "-1.0"), "mass"),
    ("zero inertia", with_value("Iy", "0"), "Iy"),
    ("negative stiffness", with_value("k_zn", "-1.0"), "k_zn"),
    ("zero area", with_value("A_a_m", "0.0"), "A_a_m"),
    ("stroke beyond gas column", with_value("A_a_n", "0.004"), "s_max_n"),
    ("radius", with_value("R_m", "2.5"), "R_m"),
    ("steering", with_value("steer_angle", "2.0"), "steer_angle"),
    ("CG behind mains", with_value("a_m", "-0.6"), "a_m"),
    ("pre-charge", with_value("P0_n", "5.0e4"), "P0_n"),
    ("malformed", DEFAULT_TEXT + "\n= 3\n", "not valid TOML"),
    ("duplicate", DEFAULT_TEXT + "\n[again]\nmass = 1.0\n", "given twice"),
    ("nested", DEFAULT_TEXT + "\n[aero.deeper]\nC_x = 1.0\n", "nested"),
]


@pytest.mark.parametrize(
    ("text", "fragment"), [c[1:] for c in BAD_FILES], ids=[c[0] for c in BAD_FILES]
)
def test_params_check_bad_file(cli, tmp_path, text, fragment):
    f = tmp_path / "bad.toml"
    f.write_text(text, encoding="utf-8")
    assert_usage_error(cli("params", "check", str(f)), fragment)


def test_bad_input_in_a_real_process(tmp_path):
    f = tmp_path / "bad.toml"
    f.write_text(with_value("a_m", "-0.6"), encoding="utf-8")
    assert_usage_error(run("params", "check", str(f)), "'a_m'", "ahead of the main gear")
    assert_usage_error(
        run("simulate", "--steer", "2.0", "--out", str(tmp_path / "o")), "steer_angle"
    )
    assert_usage_error(run("simulate", "--v-init", "abc"), "not a number")
    assert_usage_error(run("params", "show", "--out", str(f)), "not writable")
    assert not (tmp_path / "o").exists()


def test_bad_files_in_every_command(cli, tmp_path):
    f = tmp_path / "bad.toml"
    f.write_text(with_value("mass", "-1.0"), encoding="utf-8")
    for args in (
        ("params", "show", "--params", str(f)),
        ("params", "trim", str(f)),
        ("simulate", "--params", str(f), "--out", str(tmp_path / "o")),
    ):
        assert_usage_error(cli(*args), "'mass'", "allowed range")
    assert not (tmp_path / "o").exists()  # rejected before anything was written
    assert_usage_error(cli("params", "check", str(tmp_path / "nope.toml")), "cannot be read")
    assert_usage_error(cli("params", "check", str(tmp_path)), "cannot be read")


@pytest.mark.parametrize(
    ("args", "fragment"),
    [
        (("--steer", "2.0"), "steer_angle"),
        (("--steer", "-1.6"), "steer_angle"),
        (("--steer", "abc"), "not a number"),
        (("--steer", "nan"), "must be finite"),
        (("--v-init", "0"), "must be > 0"),
        (("--v-init", "-5"), "must be > 0"),
        (("--v0", "inf"), "must be finite"),
        (("--v0", "250"), "'V0'"),
        (("--v-init", "250"), "no straight-run trim"),  # lift exceeds the weight
        (("--t-end", "-1"), "must be > 0"),
        (("--t-end", "1", "--t-step", "2"), "must be later"),
        (("--t-step", "-1"), "t_step"),
        (("--sample", "0"), "must be > 0"),
        (("--bogus",), "unrecognized arguments"),
    ],
)
def test_simulate_bad_numbers(cli, tmp_path, args, fragment):
    out = tmp_path / "sim"
    assert_usage_error(cli("simulate", "--out", str(out), *args), fragment)
    assert not out.exists()


def test_unwritable_out(cli, tmp_path):
    blocker = tmp_path / "a_file"
    blocker.write_text("x")
    for out in (blocker, blocker / "sub"):
        assert_usage_error(cli("simulate", "--t-end", "5", "--out", str(out)), "not writable")
        assert_usage_error(cli("params", "show", "--out", str(out)), "not writable")
        assert_usage_error(cli("params", "trim", "--out", str(out)), "not writable")


def test_usage_errors(cli):
    assert_usage_error(cli(), "required")
    assert_usage_error(cli("fly"), "invalid choice")
    assert_usage_error(cli("params"), "required")
    assert_usage_error(cli("params", "trim", "--speeds", "45,x"), "list of numbers")
    assert_usage_error(cli("params", "trim", "--speeds", "45,-3"), ">= 0")
    assert_usage_error(cli("params", "trim", "--speeds", "300"), "allowed range")
    p = str(default_parameter_path())
    assert_usage_error(cli("params", "show", p, "--params", "other.toml"), "two parameter files")


# ---- commands that work --------------------------------------------------------------------------
def test_params_check_and_show(cli, tmp_path):
    proc = run("params", "check")
    assert proc.returncode == 0 and proc.stdout.startswith("OK: ") and proc.stderr == ""
    proc = cli("params", "check", str(default_parameter_path()), "--out", str(tmp_path))
    assert proc.returncode == 0 and json.loads((tmp_path / "check.json").read_text())["ok"]
    proc = cli("params", "show", "--out", str(tmp_path))
    assert proc.returncode == 0, proc.stderr
    params = default_parameters()
    lines = proc.stdout.splitlines()
    assert lines[0] == f"# {default_parameter_path()}" and lines[1].startswith("name")
    rows = [re.split(r"\s{2,}", ln.strip()) for ln in lines[2:] if not ln.startswith("wrote")]
    table = {row[0]: row for row in rows}
    assert set(params.names()) <= set(table)
    for name in params.names():
        row = table[name]
        assert float(row[1]) == pytest.approx(getattr(params, name), rel=1e-5)
        assert row[2] == params.unit(name)
    dumped = json.loads((tmp_path / "parameters.json").read_text())
    assert dumped["parameters"] == params.to_dict()


def test_params_trim_table(tmp_path):
    proc = run("params", "trim", "--speeds", "0,77", "--out", str(tmp_path))
    assert proc.returncode == 0, proc.stderr
    rows = json.loads((tmp_path / "trim.json").read_text())["rows"]
    assert [r["V0"] for r in rows] == [0.0, 77.0]
    p = default_parameters()
    for r in rows:
        assert r["status"] == "converged"
        # Independent check of the trim's vertical balance: the loads carry the weight less
        # the lift, and the nose share follows from the loads.
        total = r["P_n"] + 2 * r["P_m"]
        assert r["nose_share"] == pytest.approx(100 * r["P_n"] / total, rel=1e-9)
        if r["V0"] == 0.0:
            assert total == pytest.approx(p.mass * p.g, rel=1e-3)
            assert r["thrust"] == pytest.approx(0.0, abs=1e-6)
    table = [ln.split() for ln in proc.stdout.splitlines() if ln.endswith("converged")]
    assert [float(row[0]) for row in table] == [0.0, 77.0]
    assert float(table[1][-2]) == pytest.approx(rows[1]["thrust"] / 1e3, abs=1e-4)  # kN


def test_simulate_short_run_writes_files(tmp_path):
    out = tmp_path / "sim"
    args = ("simulate", "--t-end", "5", "--steer", "0.005", "--t-step", "1", "--out", str(out))
    proc = run(*args, timeout=300)
    assert proc.returncode == 0, proc.stderr
    progress = proc.stderr.splitlines()
    assert progress and all(ln.startswith("uavbif simulate: t = ") for ln in progress)
    assert progress[-1].split("t =")[1].split("/")[0].strip() == "5.0"  # the last piece
    for name in ("timeseries.csv", "summary.json", "track.png", "history.png"):
        assert (out / name).stat().st_size > 0, name
    assert (out / "track.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "completed"
    assert summary["test_point"] == {
        "V0": 77.0,
        "V_init": 77.0,
        "steer_angle": 0.005,
        "t_step": 1.0,
        "label": "",
    }
    assert summary["classification"]["kind"] == "transient"  # 5 s is far from settled
    with (out / "timeseries.csv").open() as fh:
        rows = list(csv.reader(fh))
    header = rows[0]
    assert header[:3] == ["t [s]", "V [m/s]", "u [m/s]"]
    t = [float(r[0]) for r in rows[1:]]
    assert t[0] == 0.0 and t[-1] == pytest.approx(5.0) and len(t) == 101
    V = [float(r[1]) for r in rows[1:]]
    assert V[0] == pytest.approx(77.0, rel=1e-9)
    assert all(math.isfinite(v) for v in V)


def test_simulate_failed_run_is_written_with_status(cli, tmp_path):
    # With the spec's uncalibrated set, 0.1 rad at 77 m/s lifts the inner main wheel (see
    # test_simulate): not bad input, so the files are written, the status says why, and the exit
    # status is 0 (a result, not an error).
    from reduced_model.parameters import SPEC_PARAMETER_FILE, default_parameter_path

    spec_file = default_parameter_path().with_name(SPEC_PARAMETER_FILE)
    out = tmp_path / "fail"
    proc = cli(
        "simulate", "--params", str(spec_file), "--steer", "0.1", "--t-end", "30", "--quiet",
        "--no-plots", "--out", str(out),
    )  # fmt: skip
    assert proc.returncode == 0 and proc.stderr == ""
    assert proc.stdout.startswith("reduced run: liftoff at t = ")
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "liftoff" and "right main" in summary["message"]
    assert summary["classification"]["kind"] == "failed"
    assert summary["t_last"] < 30.0
    assert (out / "timeseries.csv").exists() and not (out / "track.png").exists()


def test_simulate_both_models_overlay(cli, tmp_path):
    out = tmp_path / "both"
    proc = cli("simulate", "--model", "both", "--t-end", "5", "--t-step", "1", "--quiet",
               "--out", str(out))  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    assert proc.stderr == ""  # --quiet
    red = json.loads((out / "summary.json").read_text())
    mb = json.loads((out / "summary_multibody.json").read_text())
    assert (red["model"], mb["model"]) == ("reduced", "multibody")
    assert red["status"] == mb["status"] == "completed"
    for name in ("timeseries_multibody.csv", "track.png", "history.png"):
        assert (out / name).stat().st_size > 0
    # Two independent models of the same aircraft: 4 s after a 0.005 rad step the speeds agree
    # to 1e-3 (the multibody tests bound the steady-state differences more tightly).
    assert mb["final"]["V"] == pytest.approx(red["final"]["V"], rel=1e-3)
    assert "reduced run: completed" in proc.stdout and "multibody run: completed" in proc.stdout


# ---------------------------------------------------------------------------------------------
# validate on a local Dask cluster: the same results as the process pool
# ---------------------------------------------------------------------------------------------
def _plain(d):
    """A validate result as JSON text and back (NaN as comparable text), without timings."""
    data = json.loads(json.dumps(d), parse_constant=lambda c: f"<{c}>")
    for p in data["points"]:
        p.pop("wall_time")
    data.pop("timings")
    return data


def _same(a, b, where: str = "") -> list[str]:
    """Paths where two JSON trees differ; numbers compared to 1e-9 relative (a Dask worker
    runs BLAS single-threaded, which changes the rounding of the reduced model's linear
    algebra in the last bits, ~1e-14 relative)."""
    if isinstance(a, dict) and isinstance(b, dict):
        if set(a) != set(b):
            return [f"{where}: keys {sorted(set(a) ^ set(b))}"]
        return [d for k in a for d in _same(a[k], b[k], f"{where}/{k}")]
    if isinstance(a, list) and isinstance(b, list):
        if len(a) != len(b):
            return [f"{where}: lengths {len(a)} != {len(b)}"]
        pairs = enumerate(zip(a, b, strict=True))
        return [d for i, (x, y) in pairs for d in _same(x, y, f"{where}[{i}]")]
    num = (int, float)
    if isinstance(a, num) and isinstance(b, num) and not isinstance(a, bool):
        return [] if math.isclose(a, b, rel_tol=1e-9, abs_tol=1e-12) else [f"{where}: {a} != {b}"]
    return [] if a == b else [f"{where}: {a!r} != {b!r}"]


@pytest.fixture
def quiet_dask_teardown():
    """Shutting a LocalCluster down can warn about worker processes or comms still closing
    (and leave sockets to the garbage collector); those are about teardown, not about the
    results compared here, so they are ignored inside the Dask tests only (function scope:
    pytest restores its own filters around every test)."""
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", module=r"distributed(\..*)?")
        warnings.filterwarnings("ignore", category=ResourceWarning)
        yield


def test_dask_executor_map_and_imap(quiet_dask_teardown):
    """The executor behind --dask keeps map's input order and yields every imap result."""
    pytest.importorskip("dask.distributed", reason="the optional extra uavbif[dask]")
    from validation.harness import _Executor

    items = [(2, k) for k in range(6)]
    with _Executor(2, "local") as ex:
        assert ex.map(pow, items) == [2**k for k in range(6)]
        assert sorted(ex.imap_unordered(pow, items)) == [2**k for k in range(6)]


def test_validate_dask_local_equals_process_pool(tmp_path, quiet_dask_teardown):
    """Two cheap user points from a points file (short runs) through a local Dask cluster and
    through the default process pool: the same outcomes, checks and numbers."""
    pytest.importorskip("dask.distributed", reason="the optional extra uavbif[dask]")
    from validation.harness import read_points_file, validate
    from validation.study import steering_study

    params = default_parameters()
    study = steering_study(params, 77.0, cycles=False)  # shared: the executors run the points
    # Two small-circle turns of the slow branch (the runs settle within ~100 s); what they
    # land on does not matter here, only that both executors give the same rows.
    pts_file = tmp_path / "points.csv"
    pts_file.write_text("name, steer_angle, V_init\nP, 0.71, 4.14\nQ, 0.76, 3.98\n")
    pts = read_points_file(pts_file)
    kw = {"study": study, "points": pts, "t_end": 150.0, "workers": 2, "mode_checks": False}
    pool = validate(params, **kw)
    dsk = validate(params, dask_address="local", **kw)
    a, b = _plain(pool.to_dict()), _plain(dsk.to_dict())
    assert [p["name"] for p in a["points"]] == ["P", "Q"]
    assert not _same(a, b), _same(a, b)
    # the runs really happened on both paths (not an empty result)
    for r in dsk.results:
        assert r.reduced_run.t[-1] > 10.0 and r.multibody_run.t[-1] > 10.0
        assert r.checks
