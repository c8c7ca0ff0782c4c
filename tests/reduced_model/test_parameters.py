"""Parameter-set validation: every kind of bad input raises ParameterError naming the field.

The invalid files are made from the shipped default by changing one line, so each case tests
exactly one defect.
"""

from __future__ import annotations

import math
import re
from pathlib import Path

import pytest

from reduced_model import (
    AircraftParameters,
    ParameterError,
    default_parameter_path,
    default_parameters,
    load_parameters,
)

DEFAULT_TEXT = default_parameter_path().read_text(encoding="utf-8")


def with_value(key: str, value: str, text: str = DEFAULT_TEXT) -> str:
    """The default TOML text with the value of ``key`` replaced by the TOML literal ``value``."""
    pattern = re.compile(rf"^{re.escape(key)}\s*=\s*[^#\n]*", re.M)
    assert pattern.search(text), f"{key} not in the default file"
    return pattern.sub(f"{key} = {value} ", text, count=1)


def without(key: str, text: str = DEFAULT_TEXT) -> str:
    return re.sub(rf"^{re.escape(key)}\s*=.*$", "", text, count=1, flags=re.M)


def write(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "uav.toml"
    path.write_text(text, encoding="utf-8")
    return path


# (id, TOML text, field named in the error, a fragment of the message)
BAD_CASES = [
    ("unknown key", DEFAULT_TEXT + "\n[extra]\nwingspan = 3.0\n", "wingspan", "unknown"),
    ("missing key", without("Iz"), "Iz", "missing"),
    ("non-numeric", with_value("mass", '"heavy"'), "mass", "must be a number"),
    ("bool", with_value("mu", "true"), "mu", "must be a number"),
    ("array", with_value("b_w", "[2.4, 2.5]"), "b_w", "must be a number"),
    ("nan", with_value("k_zm", "nan"), "k_zm", "finite"),
    ("inf", with_value("S", "inf"), "S", "finite"),
    ("negative mass", with_value("mass", "-8000.0"), "mass", "allowed range"),
    ("zero inertia", with_value("Ix", "0.0"), "Ix", "allowed range (0, inf)"),
    ("negative stiffness", with_value("k_zn", "-5.0e5"), "k_zn", "allowed range"),
    ("negative damping", with_value("c_zm", "-1.0"), "c_zm", "allowed range [0, inf)"),
    ("zero area", with_value("A_a_n", "0.0"), "A_a_n", "allowed range"),
    ("zero wing area", with_value("S", "0"), "S", "allowed range"),
    # 0.20 m stroke against a gas column of V/A = 7.2e-4 / 0.004 = 0.18 m
    ("stroke beyond gas column", with_value("A_a_n", "0.004"), "s_max_n", "gas column"),
    # gas column 1.0e-2 / 0.006 = 1.67 m; stroke 1.6 m < column but >= z_m0 = 1.57 m
    (
        "stroke beyond strut",
        with_value("s_max_m", "1.6", with_value("V_gas_m", "1.0e-2", with_value("l_a0_m", "1.8"))),
        "s_max_m",
        "strut length",
    ),
    ("bearing below the stroke", with_value("l_a0_n", "0.15"), "l_a0_n", "bearing"),
    ("radius too large", with_value("R_n", "3.0"), "R_n", "allowed range [0.05, 2]"),
    ("radius too small", with_value("R_m", "0.01"), "R_m", "allowed range"),
    ("steering beyond pi/2", with_value("steer_angle", "1.6"), "steer_angle", "allowed range"),
    ("steering below -pi/2", with_value("steer_angle", "-1.58"), "steer_angle", "allowed range"),
    ("CG behind main gear", with_value("a_m", "-0.2"), "a_m", "ahead of the main gear"),
    ("CG on the main gear", with_value("a_m", "0.0"), "a_m", "allowed range"),
    ("pre-charge below atmospheric", with_value("P0_m", "9.0e4"), "P0_m", "P_atm"),
    ("zero speed", with_value("V0", "0.0"), "V0", "allowed range"),
    ("polytropic exponent", with_value("n_poly", "0.9"), "n_poly", "allowed range [1, 1.67]"),
    ("discharge coefficient", with_value("C_d", "1.2"), "C_d", "allowed range"),
    ("piston masses", with_value("m_piston_m", "3000.0"), "m_piston_m", "mass/2"),
    ("malformed TOML", DEFAULT_TEXT + "\nmass = = 3\n", "file", "not valid TOML"),
    (
        "duplicate key in one table",
        DEFAULT_TEXT.replace("g = 9.81", "g = 9.81\ng = 9.8"),
        "file",
        "not valid TOML",
    ),
    ("duplicate key across tables", DEFAULT_TEXT + "\n[again]\nmass = 8000.0\n", "mass", "twice"),
    ("nested tables", DEFAULT_TEXT + "\n[aero.more]\nC_Yr = 0.1\n", "more", "nested"),
]


@pytest.mark.parametrize(
    ("text", "name", "fragment"), [c[1:] for c in BAD_CASES], ids=[c[0] for c in BAD_CASES]
)
def test_bad_file_names_the_field(tmp_path, text, name, fragment):
    with pytest.raises(ParameterError) as err:
        load_parameters(write(tmp_path, text))
    assert err.value.field == name
    msg = str(err.value)
    assert repr(name) in msg and fragment in msg
    assert "\n" not in msg  # one line, fit for the CLI


def test_at_least_fifteen_kinds():
    assert len({c[2] + c[3] for c in BAD_CASES}) >= 15


def test_unreadable_file(tmp_path):
    with pytest.raises(ParameterError) as err:
        load_parameters(tmp_path / "missing.toml")
    assert err.value.field == "file" and "cannot be read" in str(err.value)
    with pytest.raises(ParameterError) as err:
        load_parameters(tmp_path)  # a directory
    assert err.value.field == "file"


def test_message_echoes_value_and_range():
    with pytest.raises(ParameterError) as err:
        default_parameters().replace(R_n=3.0)
    assert str(err.value) == "parameter 'R_n' = 3.0: allowed range [0.05, 2] m"
    assert err.value.value == 3.0 and err.value.allowed == "allowed range [0.05, 2] m"


def test_replace_unknown_and_invalid():
    p = default_parameters()
    with pytest.raises(ParameterError) as err:
        p.replace(wingspan=3.0)
    assert err.value.field == "wingspan"
    with pytest.raises(ParameterError) as err:
        p.replace(steer_angle=-math.pi)
    assert err.value.field == "steer_angle"
    with pytest.raises(ParameterError) as err:
        p.replace(mass=math.nan)
    assert err.value.field == "mass"


def test_from_dict_missing_and_unknown():
    d = default_parameters().to_dict()
    d.pop("rho")
    with pytest.raises(ParameterError) as err:
        AircraftParameters.from_dict(d)
    assert err.value.field == "rho"
    d = default_parameters().to_dict() | {"rho_air": 1.2}
    with pytest.raises(ParameterError) as err:
        AircraftParameters.from_dict(d)
    assert err.value.field == "rho_air"


def test_default_file_loads_and_round_trips():
    p = default_parameters()
    assert p == load_parameters(default_parameter_path())
    assert p.V0 == 77.0 and p.mu == 0.02 and p.mass == 8000.0  # spec §6
    assert AircraftParameters.from_dict(p.to_dict()) == p
    q = p.replace(steer_angle=0.3, V0=60.0)
    assert (q.steer_angle, q.V0) == (0.3, 60.0)
    assert q.replace(steer_angle=0.0, V0=77.0) == p
    assert p.steer_angle == 0.0  # the original is untouched (frozen)
    with pytest.raises(AttributeError):
        p.V0 = 3.0  # type: ignore[misc]
    # integers are accepted and stored as floats
    r = p.replace(mass=8000)
    assert isinstance(r.mass, float) and r == p


def test_units_and_ranges_documented():
    for name in AircraftParameters.names():
        assert AircraftParameters.unit(name)
        assert AircraftParameters.allowed_range(name)
    with pytest.raises(ParameterError):
        AircraftParameters.unit("nope")
