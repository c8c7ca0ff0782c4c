"""The UAV parameter set: one frozen, validated record, loaded from TOML.

Every value lives in a TOML file (the shipped default is ``default_uav.toml`` next to this
module); this module holds only names, units, meanings and allowed ranges. Conventions follow
``model_spec.md``: SI units, angles in radians, body axes x forward, y right, z down, strokes
positive in compression.
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import asdict, dataclass, field, fields, replace
from importlib import resources
from pathlib import Path
from typing import Any

INF = math.inf

DEFAULT_PARAMETER_FILE = "default_uav.toml"
SPEC_PARAMETER_FILE = "spec_uav.toml"


class ParameterError(ValueError):
    """An invalid parameter set; the message names the field, the value and the allowed range."""

    def __init__(self, name: str, value: object, allowed: str) -> None:
        self.field = name
        self.value = value
        self.allowed = allowed
        super().__init__(f"parameter {name!r} = {value!r}: {allowed}")


def _p(
    unit: str,
    lo: float = -INF,
    hi: float = INF,
    *,
    lo_open: bool = False,
    hi_open: bool = False,
    why: str = "",
) -> Any:
    """A required float field with its unit and allowed interval (no default: values are TOML's)."""
    return field(
        metadata={
            "unit": unit,
            "lo": lo,
            "hi": hi,
            "lo_open": lo_open,
            "hi_open": hi_open,
            "why": why,
        }
    )


def _positive(unit: str, hi: float = INF, why: str = "") -> Any:
    return _p(unit, 0.0, hi, lo_open=True, why=why)


def _nonneg(unit: str, hi: float = INF) -> Any:
    return _p(unit, 0.0, hi)


@dataclass(frozen=True)
class AircraftParameters:
    """All quantities of the reduced model (model_spec §6), SI units, angles in rad.

    Build with :func:`default_parameters`, :func:`load_parameters` or :meth:`from_dict`;
    derive variants with :meth:`replace`. Construction validates every field and raises
    :class:`ParameterError` on the first violation.
    """

    # -- operating point and study parameters --------------------------------------------------
    V0: float = _p("m/s", 0.0, 200.0, lo_open=True)
    """Straight-run speed that trims the constant thrust [m/s]."""
    steer_angle: float = _p("rad", -math.pi / 2, math.pi / 2)
    """Nose-wheel steering angle θ_l [rad], positive turns right (toward +y)."""
    mu: float = _p("-", 0.0, 1.0)
    """Tyre rolling-friction coefficient μ, nose and main [-]."""
    rudder_area: float = _nonneg("m^2", 20.0)
    """Rudder (fin) area S_r [m²]."""

    # -- mass -------------------------------------------------------------------------------
    mass: float = _positive("kg")
    """Total mass M [kg]."""
    Ix: float = _positive("kg m^2")
    """Principal roll inertia about body x [kg m²]."""
    Iy: float = _positive("kg m^2")
    """Principal pitch inertia about body y [kg m²]."""
    Iz: float = _positive("kg m^2")
    """Principal yaw inertia about body z [kg m²]."""
    g: float = _positive("m/s^2", 100.0)
    """Gravitational acceleration [m/s²]."""
    m_piston_n: float = _positive("kg", why="the multibody model needs a finite unsprung mass")
    """Nose piston + wheel (unsprung) mass, part of ``mass`` [kg]; used only by ``multibody/``
    (the reduced model's wheels are massless). Allowed (0, inf); the sum of all unsprung masses
    must stay below ``mass``."""
    m_piston_m: float = _positive("kg", why="the multibody model needs a finite unsprung mass")
    """Main piston + wheel (unsprung) mass, each, part of ``mass`` [kg]; used only by
    ``multibody/``. Allowed (0, inf)."""

    # -- geometry ---------------------------------------------------------------------------
    a_n: float = _positive("m", 50.0)
    """Distance from the CG forward to the nose gear [m]."""
    a_m: float = _positive("m", 50.0, why="the CG must lie ahead of the main gear")
    """Distance from the CG aft to the main gear [m] (> 0: the CG is ahead of the mains)."""
    b_w: float = _positive("m", 50.0)
    """Main-wheel track [m]; the mains sit at y = ∓b_w/2."""
    z_n0: float = _positive("m", 10.0)
    """Body-z of the nose axle at full strut extension, below the CG [m]."""
    z_m0: float = _positive("m", 10.0)
    """Body-z of the main axles at full strut extension, below the CG [m]."""
    R_n: float = _p("m", 0.05, 2.0)
    """Unloaded nose tyre radius [m]."""
    R_m: float = _p("m", 0.05, 2.0)
    """Unloaded main tyre radius [m]."""

    # -- tyre vertical ----------------------------------------------------------------------
    k_zn: float = _positive("N/m")
    """Nose tyre vertical stiffness [N/m]."""
    c_zn: float = _nonneg("N s/m")
    """Nose tyre vertical damping [N s/m]."""
    k_zm: float = _positive("N/m")
    """Main tyre vertical stiffness, each [N/m]."""
    c_zm: float = _nonneg("N s/m")
    """Main tyre vertical damping, each [N s/m]."""

    # -- tyre lateral (Rankin law) ----------------------------------------------------------
    tyre_n_c2: float = _p("1/N")
    """Nose peak-force quadratic coefficient: f_ymax = c2 P² + c1 P [1/N]."""
    tyre_n_c1: float = _positive("-")
    """Nose peak-force linear coefficient (peak friction at small load) [-]."""
    tyre_n_d2: float = _p("deg/N^2")
    """Nose saturation-slip quadratic coefficient: β_sat = d2 P² + d1 P + d0 [deg/N²]."""
    tyre_n_d1: float = _p("deg/N")
    """Nose saturation-slip linear coefficient [deg/N]."""
    tyre_n_d0: float = _p("deg", 0.0, 90.0, lo_open=True)
    """Nose saturation slip at zero load [deg]."""
    tyre_m_c2: float = _p("1/N")
    """Main peak-force quadratic coefficient [1/N]."""
    tyre_m_c1: float = _positive("-")
    """Main peak-force linear coefficient [-]."""
    tyre_m_d2: float = _p("deg/N^2")
    """Main saturation-slip quadratic coefficient [deg/N²]."""
    tyre_m_d1: float = _p("deg/N")
    """Main saturation-slip linear coefficient [deg/N]."""
    tyre_m_d0: float = _p("deg", 0.0, 90.0, lo_open=True)
    """Main saturation slip at zero load [deg]."""
    tyre_n_kf: float = _p("-", 0.0, 3.0, lo_open=True)
    """Nose peak-force factor k_f (spec §11): F → k_f F [-]."""
    tyre_n_kb: float = _p("-", 0.0, 3.0, lo_open=True)
    """Nose slip-at-peak factor k_b (spec §11): β_sat → k_b β_sat [-]."""
    tyre_n_nd: float = _p("-", 0.1, 5.0)
    """Nose decay exponent past the peak n_d (spec §11; 1 = Rankin) [-]."""
    tyre_n_floor: float = _p("-", 0.0, 1.0, hi_open=True)
    """Nose sliding floor past the peak, fraction of f_ymax (spec §12; 0 = none) [-]."""
    tyre_m_kf: float = _p("-", 0.0, 3.0, lo_open=True)
    """Main peak-force factor k_f [-]."""
    tyre_m_kb: float = _p("-", 0.0, 3.0, lo_open=True)
    """Main slip-at-peak factor k_b [-]."""
    tyre_m_nd: float = _p("-", 0.1, 5.0)
    """Main decay exponent past the peak n_d [-]."""
    tyre_m_floor: float = _p("-", 0.0, 1.0, hi_open=True)
    """Main sliding floor past the peak [-]."""

    # -- oleo-pneumatic struts ----------------------------------------------------------------
    n_poly: float = _p("-", 1.0, 1.67)
    """Polytropic exponent of the strut gas [-]."""
    P_atm: float = _positive("Pa")
    """Atmospheric pressure [Pa]."""
    rho_oil: float = _positive("kg/m^3")
    """Hydraulic oil density [kg/m³]."""
    A_a_n: float = _positive("m^2")
    """Nose air-chamber effective area [m²]."""
    P0_n: float = _positive("Pa")
    """Nose gas pre-charge pressure at full extension, absolute [Pa]."""
    V_gas_n: float = _positive("m^3")
    """Nose gas volume at full extension [m³]."""
    s_max_n: float = _positive("m")
    """Nose maximum stroke [m]."""
    A_a_m: float = _positive("m^2")
    """Main air-chamber effective area, each [m²]."""
    P0_m: float = _positive("Pa")
    """Main gas pre-charge pressure at full extension, absolute [Pa]."""
    V_gas_m: float = _positive("m^3")
    """Main gas volume at full extension [m³]."""
    s_max_m: float = _positive("m")
    """Main maximum stroke [m]."""
    A_h_n: float = _positive("m^2")
    """Nose oil-chamber effective area [m²]."""
    A_h_m: float = _positive("m^2")
    """Main oil-chamber effective area [m²]."""
    C_d: float = _p("-", 0.0, 1.0, lo_open=True)
    """Main-orifice contraction (discharge) coefficient [-]."""
    A_d_n: float = _positive("m^2")
    """Nose main-orifice area [m²]."""
    A_d_m: float = _positive("m^2")
    """Main-gear main-orifice area [m²]."""
    A_hs_n: float = _positive("m^2")
    """Nose oil-return chamber effective area [m²]."""
    A_hs_m: float = _positive("m^2")
    """Main oil-return chamber effective area [m²]."""
    C_ds: float = _p("-", 0.0, 1.0, lo_open=True)
    """Return-hole contraction coefficient [-]."""
    A_ret_n: float = _positive("m^2")
    """Nose return (side) hole area, the paper's A_n [m²]."""
    A_ret_m: float = _positive("m^2")
    """Main return (side) hole area [m²]."""
    c_lin_n: float = _nonneg("N s/m")
    """Nose linear strut damping (laminar flow, seals) [N s/m]."""
    c_lin_m: float = _nonneg("N s/m")
    """Main linear strut damping, each [N s/m]."""
    mu_c: float = _p("-", 0.0, 1.0)
    """Strut bearing Coulomb friction coefficient [-]."""
    l_a0_n: float = _positive("m")
    """Nose axle-to-lower-bearing distance at full extension [m]."""
    l_a0_m: float = _positive("m")
    """Main axle-to-lower-bearing distance at full extension [m]."""
    l_b0_n: float = _positive("m")
    """Nose bearing spacing at full extension [m]."""
    l_b0_m: float = _positive("m")
    """Main bearing spacing at full extension [m]."""
    K_st: float = _positive("N/m")
    """End-stop penalty stiffness [N/m]."""

    # -- aerodynamics -----------------------------------------------------------------------
    rho: float = _positive("kg/m^3", 5.0)
    """Air density [kg/m³]."""
    S: float = _positive("m^2")
    """Wing reference area [m²]."""
    b: float = _positive("m")
    """Wing span [m]."""
    c_bar: float = _positive("m")
    """Mean aerodynamic chord [m]."""
    C_L0: float = _p("-", -2.0, 3.0)
    """Lift coefficient at zero angle of attack, in ground effect [-]."""
    C_La: float = _p("1/rad", 0.0, 10.0)
    """Lift-curve slope [1/rad]."""
    C_D0: float = _p("-", 0.0, 2.0)
    """Zero-lift drag coefficient, gear down [-]."""
    K_ge: float = _p("-", 0.0, 2.0)
    """Induced-drag factor including ground effect, C_D = C_D0 + K_ge C_L² [-]."""
    C_Yb: float = _p("1/rad")
    """Wing–body side-force derivative [1/rad]."""
    C_lb: float = _p("1/rad")
    """Roll moment due to sideslip [1/rad]."""
    C_lp: float = _p("1/rad")
    """Roll damping derivative [1/rad]."""
    C_lr: float = _p("1/rad")
    """Roll moment due to yaw rate [1/rad]."""
    C_m0: float = _p("-", -1.0, 1.0)
    """Pitching-moment coefficient at zero α (positive nose up) [-]."""
    C_ma: float = _p("1/rad")
    """Pitch stiffness derivative [1/rad]."""
    C_mq: float = _p("1/rad")
    """Pitch damping derivative [1/rad]."""
    C_nb: float = _p("1/rad")
    """Wing–body yaw moment due to sideslip, fin excluded [1/rad]."""
    C_nr: float = _p("1/rad")
    """Wing–body yaw damping derivative, fin excluded [1/rad]."""
    x_a: float = _p("m", -50.0, 50.0)
    """Aerodynamic-centre offset forward of the CG [m]."""
    z_a: float = _p("m", -20.0, 20.0)
    """Aerodynamic-centre offset below the CG [m]."""

    # -- fin / rudder -----------------------------------------------------------------------
    a_v: float = _nonneg("1/rad", 10.0)
    """Fin lift-curve slope [1/rad]."""
    eta_v: float = _nonneg("-", 2.0)
    """Fin dynamic-pressure ratio [-]."""
    l_r: float = _positive("m", 50.0)
    """Fin arm aft of the CG [m]."""
    z_r: float = _p("m", -20.0, 20.0)
    """Fin centre of pressure above the CG [m]."""
    k_r: float = _nonneg("-", 20.0)
    """Fin (rudder) effectiveness factor, P_r → k_r P_r [-]."""

    # -- tail ("elevator force") ------------------------------------------------------------
    S_t: float = _nonneg("m^2")
    """Horizontal-tail area (0: lumped into the C_m derivatives) [m²]."""
    a_t: float = _nonneg("1/rad", 10.0)
    """Tail lift-curve slope [1/rad]."""
    i_t: float = _p("rad", -0.5, 0.5)
    """Tail incidence [rad]."""
    c_t: float = _nonneg("m", 50.0)
    """Tail arm aft of the CG [m]."""
    eta_t: float = _nonneg("-", 2.0)
    """Tail dynamic-pressure ratio [-]."""

    # -- drag chute and thrust --------------------------------------------------------------
    chute_CDS: float = _nonneg("m^2")
    """Drag-chute drag area (C_D S)_c; 0 = stowed [m²]."""
    chute_height: float = _p("m", -20.0, 20.0)
    """Chute attachment height above the CG [m]."""
    z_T: float = _p("m", -10.0, 10.0)
    """Thrust-line offset below the CG [m]."""

    # -- smoothing (model_spec §3.12) -------------------------------------------------------
    eps_v: float = _positive("m/s", 10.0)
    """Rolling-friction sign regularisation width, tanh(v_x/ε_v) [m/s]."""
    eps_b: float = _positive("m/s", 10.0)
    """Slip-angle regularisation, atan(v_y/sqrt(v_x² + ε_b²)) [m/s]."""
    eps_s: float = _positive("m/s", 10.0)
    """Strut-friction sign regularisation width, tanh(ṡ/ε_s) [m/s]."""
    eps_z: float = _positive("m", 0.1)
    """Width of the smooth contact switch max(0, ·) and of the end stops [m]."""

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if isinstance(value, bool) or not isinstance(value, int | float):
                raise ParameterError(f.name, value, "must be a number")
            if not math.isfinite(value):
                raise ParameterError(f.name, value, "must be finite")
            object.__setattr__(self, f.name, float(value))
            lo, hi = f.metadata["lo"], f.metadata["hi"]
            lo_ok = value > lo if f.metadata["lo_open"] else value >= lo
            hi_ok = value < hi if f.metadata["hi_open"] else value <= hi
            if not (lo_ok and hi_ok):
                why = f" ({f.metadata['why']})" if f.metadata["why"] else ""
                raise ParameterError(f.name, value, f"allowed range {_interval(f)}{why}")
        self._check_consistency()

    def _check_consistency(self) -> None:
        """Physical relations between fields (beyond single-field ranges)."""
        unsprung = self.m_piston_n + 2.0 * self.m_piston_m
        if unsprung >= 0.5 * self.mass:
            raise ParameterError(
                "m_piston_m",
                self.m_piston_m,
                f"m_piston_n + 2 m_piston_m = {unsprung:.6g} kg must be < mass/2 = "
                f"{0.5 * self.mass:.6g} kg (the pistons are a small part of the total mass)",
            )
        for gear in ("n", "m"):
            s_max = getattr(self, f"s_max_{gear}")
            full = getattr(self, f"V_gas_{gear}") / getattr(self, f"A_a_{gear}")
            if s_max >= full:
                raise ParameterError(
                    f"s_max_{gear}",
                    s_max,
                    f"must be < V_gas_{gear}/A_a_{gear} = {full:.6g} m (the gas column length)",
                )
            z0 = getattr(self, f"z_{gear}0")
            if s_max >= z0:
                raise ParameterError(
                    f"s_max_{gear}", s_max, f"must be < z_{gear}0 = {z0:.6g} m (the strut length)"
                )
            l_a0 = getattr(self, f"l_a0_{gear}")
            if l_a0 <= s_max:
                raise ParameterError(
                    f"l_a0_{gear}",
                    l_a0,
                    f"must be > s_max_{gear} = {s_max:.6g} m (bearing above the axle)",
                )
            P0 = getattr(self, f"P0_{gear}")
            if P0 <= self.P_atm:
                raise ParameterError(
                    f"P0_{gear}",
                    P0,
                    f"must exceed P_atm = {self.P_atm:.6g} Pa (absolute pre-charge)",
                )

    # -- construction and export ---------------------------------------------------------------
    @classmethod
    def from_dict(cls, values: dict[str, Any], source: str = "parameters") -> AircraftParameters:
        """Build from a flat mapping; unknown or missing keys raise :class:`ParameterError`."""
        known = {f.name for f in fields(cls)}
        for key in values:
            if key not in known:
                raise ParameterError(key, values[key], f"unknown parameter in {source}")
        for name in (f.name for f in fields(cls)):
            if name not in values:
                raise ParameterError(name, None, f"missing from {source}")
        return cls(**values)

    def replace(self, **changes: Any) -> AircraftParameters:
        """A validated copy with some fields changed (unknown names raise ParameterError)."""
        known = {f.name for f in fields(self)}
        for key, value in changes.items():
            if key not in known:
                raise ParameterError(key, value, "unknown parameter")
        return replace(self, **changes)

    def to_dict(self) -> dict[str, float]:
        """Flat ``{name: value}`` mapping, suitable for TOML/JSON export."""
        return asdict(self)

    @staticmethod
    def names() -> tuple[str, ...]:
        """All field names, in declaration order."""
        return tuple(f.name for f in fields(AircraftParameters))

    @staticmethod
    def unit(name: str) -> str:
        """Unit of field ``name``."""
        for f in fields(AircraftParameters):
            if f.name == name:
                return f.metadata["unit"]
        raise ParameterError(name, None, "unknown parameter")

    @staticmethod
    def allowed_range(name: str) -> str:
        """Allowed interval of field ``name`` as text, e.g. ``(0, inf)``."""
        for f in fields(AircraftParameters):
            if f.name == name:
                return _interval(f)
        raise ParameterError(name, None, "unknown parameter")


def _interval(f: Any) -> str:
    lo, hi = f.metadata["lo"], f.metadata["hi"]
    left = "(" if f.metadata["lo_open"] or lo == -INF else "["
    right = ")" if f.metadata["hi_open"] or hi == INF else "]"
    return f"{left}{lo:g}, {hi:g}{right} {f.metadata['unit']}"


def _flatten(doc: dict[str, Any], source: str) -> dict[str, Any]:
    """Flatten one level of TOML tables (tables only group keys) and reject duplicates."""
    flat: dict[str, Any] = {}
    for key, value in doc.items():
        items = value.items() if isinstance(value, dict) else [(key, value)]
        for name, v in items:
            if isinstance(v, dict):
                raise ParameterError(name, v, f"nested tables are not allowed in {source}")
            if name in flat:
                raise ParameterError(name, v, f"given twice in {source}")
            flat[name] = v
    return flat


def load_parameters(path: str | Path) -> AircraftParameters:
    """Load and validate a parameter set from a TOML file.

    Raises
    ------
    ParameterError
        For an unreadable or malformed file, an unknown or missing key, or a bad value.
    """
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise ParameterError("file", str(path), f"cannot be read ({exc.strerror})") from None
    return _parse(text, str(path))


def _parse(text: str, source: str) -> AircraftParameters:
    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ParameterError("file", source, f"is not valid TOML ({exc})") from None
    return AircraftParameters.from_dict(_flatten(doc, source), source)


def default_parameters() -> AircraftParameters:
    """The shipped default parameter set (``reduced_model/default_uav.toml``)."""
    text = resources.files("reduced_model").joinpath(DEFAULT_PARAMETER_FILE).read_text("utf-8")
    return _parse(text, DEFAULT_PARAMETER_FILE)


def spec_parameters() -> AircraftParameters:
    """The spec's uncalibrated defaults (``reduced_model/spec_uav.toml``, model_spec §6).

    The regression anchor for the independent prototype of model_spec §8; never calibrated.
    """
    text = resources.files("reduced_model").joinpath(SPEC_PARAMETER_FILE).read_text("utf-8")
    return _parse(text, SPEC_PARAMETER_FILE)


def default_parameter_path() -> Path:
    """Filesystem path of the shipped default TOML file."""
    return Path(str(resources.files("reduced_model").joinpath(DEFAULT_PARAMETER_FILE)))
