"""Vehicle parameters: one validated, frozen source of truth.

The default vehicle lives in ``models/auv/params.toml``; :func:`load_params` reads a
file like it into the frozen dataclasses below. Every number the MJCF, the meshes, the
wrist kinematics and the controllers use comes from here, or is derived from here by
code (see :mod:`auv_mj.model.geometry`).

Units are SI. Angles are radians inside Python; the TOML file gives them in degrees
under keys ending in ``_deg`` (``alpha1_deg`` -> :attr:`WristParams.alpha1`). Frames:
hull body frame x forward, y left, z up (FLU), origin at mid-length on the hull axis.

Validation is strict, both when loading and when a dataclass is built in code (for
example by :func:`with_overrides`): unknown keys, wrong types, missing keys and values
out of range raise :class:`ParamsError` with a one-line message naming the file, the
key and what was expected (the checks of :mod:`auv_mj.base.validate`, shared with the
scenario loader and the controllers' gains).
"""

from __future__ import annotations

import dataclasses
import errno
import math
import os
import stat
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, get_type_hints

from auv_mj.base import paths
from auv_mj.base.validate import (
    check_bool,
    check_choice,
    check_integer,
    check_number,
    check_string,
    is_number,
    suggest,
)

__all__ = [
    "ParamsError",
    "WaterParams",
    "HullParams",
    "WristParams",
    "DuctParams",
    "ScrewParams",
    "HydroParams",
    "DriveParams",
    "ServoParams",
    "SimulationParams",
    "VehicleParams",
    "FIDELITIES",
    "load_params",
    "default_params",
    "with_overrides",
    "field_bounds",
    "SCHEMA_VERSION",
]

SCHEMA_VERSION = 1


class ParamsError(ValueError):
    """A parameter file or value is invalid. The message is one line, for users."""


def _spec(
    lo: float | None = None,
    hi: float | None = None,
    *,
    lo_open: bool = True,
    hi_open: bool = False,
    deg: bool = False,
    length: int | None = None,
) -> dict[str, Any]:
    """Field metadata: an allowed interval, whether the TOML key is in degrees."""
    return {
        "lo": lo,
        "hi": hi,
        "lo_open": lo_open,
        "hi_open": hi_open,
        "deg": deg,
        "length": length,
    }


def _pos(**kw) -> Any:
    """A field that must be strictly positive."""
    return field(metadata=_spec(0.0, **kw))


def _nonneg(**kw) -> Any:
    """A field that must be >= 0."""
    return field(metadata=_spec(0.0, lo_open=False, **kw))


def _toml_key(f: dataclasses.Field) -> str:
    return f"{f.name}_deg" if f.metadata.get("deg") else f.name


def field_bounds(cls: type, name: str) -> dict[str, Any]:
    """The allowed interval of one parameter field, as keyword arguments of
    :func:`auv_mj.base.validate.check_number` (``lo``, ``hi``, ``lo_open``, ``hi_open``),
    for a check elsewhere that must accept what the parameters accept (e.g.
    ``field_bounds(SimulationParams, "timestep")`` for a scenario's ``timestep_s``)."""
    meta = cls.__dataclass_fields__[name].metadata
    return {"lo": meta.get("lo"), "hi": meta.get("hi"),
            "lo_open": meta.get("lo_open", True), "hi_open": meta.get("hi_open", False)}


class _Validated:
    """Mixin: validate every field against its metadata after construction."""

    _section: str = ""

    def __post_init__(self) -> None:
        hints = get_type_hints(type(self))
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            meta = f.metadata
            typ = hints[f.name]
            key = f"[{self._section}] {_toml_key(f)}"
            bounds = field_bounds(type(self), f.name)
            if typ is float:
                # the range in the TOML file's units: degrees under a _deg key
                shown = math.degrees(value) if meta.get("deg") and is_number(value) else value
                check_number(key, shown, **bounds, error=ParamsError)
                object.__setattr__(self, f.name, float(value))
            elif typ is int:
                check_integer(key, value, **bounds, error=ParamsError)
            elif typ is str:
                check_string(key, value, error=ParamsError)
            elif typ is bool:
                check_bool(key, value, error=ParamsError)
            else:  # tuple[float, ...]
                if not isinstance(value, (list, tuple)) or not all(
                    isinstance(x, (int, float)) and not isinstance(x, bool) for x in value
                ):
                    raise ParamsError(f"{key} = {value!r}: expected a list of numbers")
                if meta.get("length") is not None and len(value) != meta["length"]:
                    raise ParamsError(
                        f"{key} = {value!r}: expected a list of {meta['length']} numbers"
                    )
                object.__setattr__(self, f.name, tuple(float(x) for x in value))
        self._check()

    def _check(self) -> None:
        """Cross-field checks; overridden where needed."""


@dataclass(frozen=True, slots=True)
class WaterParams(_Validated):
    """Sea water."""

    _section = "water"
    density: float = _pos()  # kg/m^3
    kinematic_viscosity: float = _pos()  # m^2/s
    gravity: float = _pos()  # m/s^2


@dataclass(frozen=True, slots=True)
class HullParams(_Validated):
    """Body of revolution about the hull x axis, FLU frame at mid-length."""

    _section = "hull"
    length: float = _pos()  # m, nose tip to stern plane
    diameter: float = _pos()  # m, mid-body diameter
    nose_length: float = _pos()  # m
    nose_exponent: float = field(metadata=_spec(0.5, 10.0, lo_open=False))  # -
    tail_length: float = _pos()  # m
    stern_diameter: float = _pos()  # m, blunt stern ring carrying the wrist
    buoyancy_ratio: float = field(metadata=_spec(0.5, 1.5, lo_open=False))  # W/B
    cg_below_cb: float = _nonneg()  # m
    cg_forward_of_cb: float = field(metadata=_spec(-1.0, 1.0, lo_open=False))  # m

    def _check(self) -> None:
        if self.nose_length + self.tail_length >= self.length:
            raise ParamsError(
                f"[hull] nose_length + tail_length = {self.nose_length + self.tail_length:g}:"
                f" expected less than length = {self.length:g}"
            )
        if self.stern_diameter >= self.diameter:
            raise ParamsError(
                f"[hull] stern_diameter = {self.stern_diameter:g}: expected less than"
                f" diameter = {self.diameter:g}"
            )


@dataclass(frozen=True, slots=True)
class WristParams(_Validated):
    """Coaxial 3-RRR spherical parallel wrist (beta1 = 0, beta2 = 90 deg)."""

    _section = "wrist"
    # alpha1 = 90 deg makes the home pose a parallel singularity (docs/physics.md 2.4).
    alpha1: float = field(metadata=_spec(0.0, 90.0, hi_open=True, deg=True))  # rad
    alpha2: float = field(metadata=_spec(0.0, 90.0, deg=True))  # rad
    proximal_radius: float = _pos()  # m
    distal_radius: float = _pos()  # m
    link_width: float = _pos()  # m
    link_thickness: float = _pos()  # m
    proximal_mass: float = _pos()  # kg, each
    distal_mass: float = _pos()  # kg, each
    platform_mass: float = _pos()  # kg
    bearing_mass: float = _pos()  # kg, each closing bearing (legs 2, 3)
    centre_setback: float = _nonneg()  # m, O forward of the stern plane

    def _check(self) -> None:
        gap = self.distal_radius - self.proximal_radius
        if gap < self.link_thickness:
            raise ParamsError(
                f"[wrist] distal_radius = {self.distal_radius:g}: expected at least"
                f" proximal_radius + link_thickness = "
                f"{self.proximal_radius + self.link_thickness:g} (the arcs are nested)"
            )
        if self.alpha1 + self.alpha2 <= math.pi / 2:
            raise ParamsError(
                f"[wrist] alpha1_deg + alpha2_deg = "
                f"{math.degrees(self.alpha1 + self.alpha2):g}: expected more than 90"
                " (the home pose cannot be assembled)"
            )


@dataclass(frozen=True, slots=True)
class DuctParams(_Validated):
    """Finned nozzle fixed to the wrist platform, coaxial with the screw."""

    _section = "duct"
    inner_diameter: float = _pos()  # m
    wall_thickness: float = _pos()  # m
    chord: float = _pos()  # m, axial length
    offset: float = _pos()  # m, mid-plane aft of the mechanism centre O
    mass: float = _pos()  # kg
    fin_count: int = field(metadata=_spec(0, 12, lo_open=False))  # -
    fin_chord: float = _pos()  # m
    fin_pitch: float = field(metadata=_spec(-45.0, 45.0, deg=True, lo_open=False))  # rad
    fin_offset: float = _nonneg()  # m, fin row aft of the screw plane
    hub_diameter: float = _pos()  # m

    def _check(self) -> None:
        if self.hub_diameter >= self.inner_diameter:
            raise ParamsError(
                f"[duct] hub_diameter = {self.hub_diameter:g}: expected less than"
                f" inner_diameter = {self.inner_diameter:g}"
            )
        if self.fin_offset > self.chord / 2:
            raise ParamsError(
                f"[duct] fin_offset = {self.fin_offset:g}: expected at most chord/2 ="
                f" {self.chord / 2:g} (the fins sit inside the nozzle)"
            )


@dataclass(frozen=True, slots=True)
class HydroParams(_Validated):
    """Hydrodynamic coefficients of the hull and the finned duct."""

    _section = "hydro"
    added_mass_model: str = field(metadata=_spec())  # "spheroid", "strip", "strip_uncorrected"
    roll_added_inertia_ratio: float = field(metadata=_spec(0.0, 1.0, lo_open=False))  # -
    crossflow_cd: float = field(metadata=_spec(0.0, 3.0))  # -
    strip_count: int = field(metadata=_spec(3, 201, lo_open=False))  # -
    base_lift: bool = field(metadata=_spec())
    roll_skin_cf: float = _nonneg()  # -
    fin_lift_slope: float = field(metadata=_spec(0.0, 2 * math.pi))  # 1/rad
    fin_stall: float = field(metadata=_spec(0.0, 45.0, deg=True))  # rad
    fin_cd0: float = _nonneg()  # -
    flat_plate_cn: float = _pos()  # -
    fin_stations: int = field(metadata=_spec(2, 50, lo_open=False))  # -
    duct_cf: float = _nonneg()  # -
    duct_side_force: bool = field(metadata=_spec())
    appendage_buoyancy: bool = field(metadata=_spec())  # wrist, duct, screw buoyancy

    def _check(self) -> None:
        check_choice("[hydro] added_mass_model", self.added_mass_model, ADDED_MASS_MODELS,
                     error=ParamsError)


@dataclass(frozen=True, slots=True)
class ScrewParams(_Validated):
    """Fixed-pitch screw; Wageningen B-series validity box (Oosterveld 1975)."""

    _section = "screw"
    diameter: float = _pos()  # m
    pitch_ratio: float = field(metadata=_spec(0.5, 1.4, lo_open=False))  # P/D
    blade_area_ratio: float = field(metadata=_spec(0.30, 1.05, lo_open=False))  # Ae/A0
    blades: int = field(metadata=_spec(2, 7, lo_open=False))  # Z
    wake_fraction: float = field(metadata=_spec(0.0, 1.0, lo_open=False, hi_open=True))
    thrust_deduction: float = field(metadata=_spec(0.0, 1.0, lo_open=False, hi_open=True))
    paper_torque_coefficient: float = _pos()  # -, constant KQ option (paper: 0.015)
    torque_model: str = field(metadata=_spec())  # "b-series" or "paper"
    hub_diameter: float = _pos()  # m
    hub_length: float = _pos()  # m, axial, centred on the disc
    mass: float = _pos()  # kg

    def _check(self) -> None:
        check_choice("[screw] torque_model", self.torque_model, _TORQUE_MODELS,
                     error=ParamsError)


@dataclass(frozen=True, slots=True)
class DriveParams(_Validated):
    """Screw drive train: hull-mounted motor, shaft, universal joint at O."""

    _section = "drive"
    shaft_armature: float = _pos()  # kg m^2
    cross_armature: float = _pos()  # kg m^2
    yoke_armature: float = _pos()  # kg m^2
    shaft_mass: float = _pos()  # kg
    cross_mass: float = _pos()  # kg
    yoke_mass: float = _pos()  # kg
    shaft_radius: float = _pos()  # m
    shaft_end: float = _pos()  # m, forward end of the shaft ahead of O
    cross_arm: float = _pos()  # m, half-span of the Cardan cross
    cross_radius: float = _pos()  # m
    yoke_radius: float = _pos()  # m
    speed_loop_hz: float = field(metadata=_spec(0.0, 200.0))  # Hz
    max_torque: float = _pos()  # N m
    max_speed_rpm: float = _pos()  # rpm
    rated_speed_rpm: float = _pos()  # rpm, the screw's operating speed

    def _check(self) -> None:
        if self.shaft_end <= self.cross_arm:
            raise ParamsError(
                f"[drive] shaft_end = {self.shaft_end:g}: expected more than"
                f" cross_arm = {self.cross_arm:g} (the shaft starts at the cross)"
            )
        if self.rated_speed_rpm > self.max_speed_rpm:
            raise ParamsError(
                f"[drive] rated_speed_rpm = {self.rated_speed_rpm:g}: expected at most"
                f" max_speed_rpm = {self.max_speed_rpm:g}"
            )


@dataclass(frozen=True, slots=True)
class ServoParams(_Validated):
    """DC servo of each wrist actuator, paper Table I (motor-shaft quantities)."""

    _section = "servo"
    back_emf_constant: float = _pos()  # V s/rad
    amplifier_gain: float = _pos()  # V/V
    inductance: float = _pos()  # H
    resistance: float = _pos()  # ohm
    torque_constant: float = _pos()  # N m/A
    gear_ratio: float = _pos()  # -
    rotor_inertia: float = _pos()  # kg m^2
    viscous_friction: float = _nonneg()  # N m s/rad
    lead_T1: float = _pos()  # s
    lead_T2: float = _pos()  # s
    # Not in the paper (params.toml gives the reasons): supply, amplifier current
    # limit, dry friction at the motor shaft and the numerics of its constraint.
    supply_voltage: float = _pos()  # V, amplifier supply (|V_a| <= supply_voltage)
    current_limit: float = _pos()  # A, amplifier peak current
    static_friction: float = _nonneg()  # N m at the motor shaft, breakaway torque
    coulomb_friction: float = _nonneg()  # N m at the motor shaft, sliding level
    stribeck_velocity: float = _pos()  # rad/s at the motor shaft
    friction_solref_steps: float = field(metadata=_spec(2.0, None, lo_open=False))  # dt
    friction_solimp: tuple[float, ...] = field(metadata=_spec(length=5))

    def _check(self) -> None:
        if self.coulomb_friction > self.static_friction:
            raise ParamsError(
                f"[servo] coulomb_friction = {self.coulomb_friction:g}: expected at most"
                f" static_friction = {self.static_friction:g}"
            )
        d0, d1 = self.friction_solimp[:2]
        if not (0.0 < d0 < 1.0 and 0.0 < d1 < 1.0):
            raise ParamsError(
                f"[servo] friction_solimp = {list(self.friction_solimp)!r}: expected"
                " dmin and dmax in (0, 1)"
            )


_TORQUE_MODELS = ("b-series", "paper")
ADDED_MASS_MODELS = ("spheroid", "strip", "strip_uncorrected")
"""The hull added-mass models of ``[hydro] added_mass_model`` (docs/fidelity.md):
Imlay's equal-volume spheroid, strip theory on the profile with Lewis's end
correction, and raw strip theory (the slender-body upper bound)."""
_INTEGRATORS = ("Euler", "RK4", "implicit", "implicitfast")
FIDELITIES = ("full", "fast")
"""The model fidelities of ``[simulation] fidelity``: ``"full"`` (the default: the
screw driven from the hull through a shaft and a Cardan joint, ``integrator``, usually
RK4) and ``"fast"`` (a homokinetic screw drive with no shaft-cross-yoke loop, stepped
with implicitfast: for learning and large campaigns; docs/fidelity-fast.md says what it
drops and how far it agrees)."""


@dataclass(frozen=True, slots=True)
class SimulationParams(_Validated):
    """Numerical settings written into the MJCF <option> and the loop closures."""

    _section = "simulation"
    timestep: float = field(metadata=_spec(0.0, 0.05))  # s
    integrator: str = field(metadata=_spec())
    closure_solimp: tuple[float, ...] = field(metadata=_spec(length=5))
    closure_solref_steps: float = field(metadata=_spec(2.0, None, lo_open=False))
    home_depth: float = _nonneg()  # m
    # Optional in a file (default "full"): one of FIDELITIES. "fast" builds the reduced
    # model of auv_mj.model.build (its integrator is implicitfast, whatever
    # ``integrator`` says: that is the full model's).
    fidelity: str = field(default="full", metadata=_spec())

    def _check(self) -> None:
        check_choice("[simulation] integrator", self.integrator, _INTEGRATORS,
                     error=ParamsError)
        check_choice("[simulation] fidelity", self.fidelity, FIDELITIES, error=ParamsError)


_SECTIONS: dict[str, type] = {
    "water": WaterParams,
    "hull": HullParams,
    "wrist": WristParams,
    "duct": DuctParams,
    "hydro": HydroParams,
    "screw": ScrewParams,
    "drive": DriveParams,
    "servo": ServoParams,
    "simulation": SimulationParams,
}


@dataclass(frozen=True, slots=True)
class VehicleParams:
    """The whole vehicle. Build with :func:`load_params` or :func:`default_params`."""

    name: str
    water: WaterParams
    hull: HullParams
    wrist: WristParams
    duct: DuctParams
    hydro: HydroParams
    screw: ScrewParams
    drive: DriveParams
    servo: ServoParams
    simulation: SimulationParams

    def __post_init__(self) -> None:
        duct_r_in = self.duct.inner_diameter / 2
        if self.screw.diameter / 2 >= duct_r_in:
            raise ParamsError(
                f"[screw] diameter = {self.screw.diameter:g}: expected less than"
                f" [duct] inner_diameter = {self.duct.inner_diameter:g}"
            )
        if self.duct.offset - self.duct.chord / 2 <= self.wrist.distal_radius:
            raise ParamsError(
                f"[duct] offset = {self.duct.offset:g}: expected more than chord/2 +"
                f" [wrist] distal_radius = {self.duct.chord / 2 + self.wrist.distal_radius:g}"
                " (the nozzle must clear the wrist)"
            )
        yoke_aft = self.duct.offset - self.screw.hub_length / 2  # its end behind O
        if yoke_aft <= self.drive.cross_arm:
            raise ParamsError(
                f"[screw] hub_length = {self.screw.hub_length:g}: expected less than"
                f" 2 ([duct] offset - [drive] cross_arm) = "
                f"{2 * (self.duct.offset - self.drive.cross_arm):g} (the drive's yoke"
                " runs from the cross to the screw hub)"
            )

    def to_dict(self) -> dict[str, Any]:
        """Plain dict in the TOML layout (degrees under ``_deg`` keys)."""
        out: dict[str, Any] = {"schema_version": SCHEMA_VERSION, "name": self.name}
        for section in _SECTIONS:
            obj = getattr(self, section)
            table = {}
            for f in dataclasses.fields(obj):
                v = getattr(obj, f.name)
                table[_toml_key(f)] = math.degrees(v) if f.metadata.get("deg") else v
            out[section] = table
        return out


def _section_from_table(cls: type, section: str, table: Any) -> Any:
    if not isinstance(table, dict):
        raise ParamsError(f"[{section}]: expected a table")
    fields = {_toml_key(f): f for f in dataclasses.fields(cls)}
    for key in table:
        if key not in fields:
            raise ParamsError(f"[{section}] {key}: unknown key{suggest(key, fields)}")
    # a field with a default (a key added after files were written) may be left out
    missing = [k for k, f in fields.items()
               if k not in table and f.default is dataclasses.MISSING]
    if missing:
        raise ParamsError(f"[{section}] {missing[0]}: missing required key")
    kwargs = {}
    for key, f in fields.items():
        if key not in table:
            continue
        v = table[key]
        if f.metadata.get("deg") and isinstance(v, (int, float)) and not isinstance(v, bool):
            v = math.radians(v)
        kwargs[f.name] = v
    return cls(**kwargs)


def params_from_dict(data: dict[str, Any]) -> VehicleParams:
    """Build :class:`VehicleParams` from a dict in the TOML layout."""
    allowed = {"schema_version", "name", *_SECTIONS}
    for key in data:
        if key not in allowed:
            raise ParamsError(f"{key}: unknown key{suggest(key, allowed)}")
    version = data.get("schema_version")
    if type(version) is not int or version != SCHEMA_VERSION:  # not 1.0, not true
        raise ParamsError(f"schema_version = {version!r}: expected {SCHEMA_VERSION}")
    for section in _SECTIONS:
        if section not in data:
            raise ParamsError(f"[{section}]: missing required table")
    name = data.get("name", "")
    if not isinstance(name, str):
        raise ParamsError(f"name = {name!r}: expected a string")
    sections = {s: _section_from_table(c, s, data[s]) for s, c in _SECTIONS.items()}
    return VehicleParams(name=name, **sections)


MAX_TOML_BYTES = 4 * 2**20
"""Largest scenario or parameter file read (bytes): a hand-written file is a few kB;
tomllib takes about 0.4 s per MB, so a larger file is refused before it is parsed."""
MAX_TOML_DEPTH = 32
"""Deepest nesting of tables and arrays accepted (the schemas need fewer than 8)."""


def _toml_depth(data: Any) -> int:
    """The nesting depth of parsed TOML (iterative: no recursion limit)."""
    deepest, stack = 0, [(data, 0)]
    while stack:
        value, depth = stack.pop()
        deepest = max(deepest, depth)
        if deepest > MAX_TOML_DEPTH:
            break
        if isinstance(value, dict):
            stack += [(v, depth + 1) for v in value.values()]
        elif isinstance(value, list):
            stack += [(v, depth + 1) for v in value]
    return deepest


def read_toml(path: Path, error: type[Exception], what: str) -> dict[str, Any]:
    """Read a TOML file; every failure becomes ``error`` with a one-line message
    that starts with the path (``what`` names the expected kind of file).

    Only a regular file is read (a FIFO, a device or a socket is refused without
    blocking), of at most :data:`MAX_TOML_BYTES`, nested at most :data:`MAX_TOML_DEPTH`
    deep."""
    try:
        # O_NONBLOCK: opening a FIFO does not wait for a writer; reads of a regular
        # file ignore the flag.
        fd = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0))
    except FileNotFoundError:
        raise error(f"{path}: file not found") from None
    except IsADirectoryError:
        raise error(f"{path}: expected {what}, not a folder") from None
    except PermissionError:
        raise error(f"{path}: permission denied (expected a readable {what})") from None
    except OSError as exc:
        why = ("a symbolic link loop" if exc.errno == errno.ELOOP
               else (exc.strerror or str(exc)).lower())
        raise error(f"{path}: cannot open it: {why} (expected {what})") from None
    try:
        info = os.fstat(fd)
        if stat.S_ISDIR(info.st_mode):
            raise error(f"{path}: expected {what}, not a folder")
        if not stat.S_ISREG(info.st_mode):
            raise error(f"{path}: expected {what}, not a special file (a pipe, a device"
                        " or a socket)")
        if info.st_size > MAX_TOML_BYTES:
            raise error(f"{path}: {info.st_size} bytes: expected {what} of at most"
                        f" {MAX_TOML_BYTES} bytes")
        with os.fdopen(fd, "rb", closefd=False) as fh:
            raw = fh.read(MAX_TOML_BYTES + 1)
    except OSError as exc:
        raise error(f"{path}: cannot read it: {(exc.strerror or str(exc)).lower()}") from None
    finally:
        os.close(fd)
    if len(raw) > MAX_TOML_BYTES:  # grew since fstat
        raise error(f"{path}: expected {what} of at most {MAX_TOML_BYTES} bytes")
    try:
        data = tomllib.loads(raw.decode("utf-8"))
    except tomllib.TOMLDecodeError as exc:
        raise error(f"{path}: not valid TOML: {exc}") from None
    except UnicodeDecodeError as exc:
        raise error(f"{path}: not valid TOML: {exc.reason}") from None
    except RecursionError:
        raise error(f"{path}: tables or arrays nested too deeply to read (expected at"
                    f" most {MAX_TOML_DEPTH} levels)") from None
    if _toml_depth(data) > MAX_TOML_DEPTH:
        raise error(f"{path}: tables or arrays nested more than {MAX_TOML_DEPTH} levels"
                    " deep (expected the schema's few levels)")
    return data


def load_params(path: str | Path) -> VehicleParams:
    """Load and validate a vehicle parameter file.

    Raises:
        ParamsError: the file is missing, not TOML, or any key is invalid; the message
            starts with the file path.
    """
    path = Path(path)
    data = read_toml(path, ParamsError, "a parameter file")
    try:
        return params_from_dict(data)
    except ParamsError as exc:
        raise ParamsError(f"{path}: {exc}") from None


def default_params() -> VehicleParams:
    """The bundled default vehicle (``models/auv/params.toml``)."""
    return load_params(paths.default_params_file())


def with_overrides(params: VehicleParams, overrides: dict[str, Any]) -> VehicleParams:
    """Return a copy with single parameters replaced, validated like a file.

    Args:
        params: the base vehicle.
        overrides: ``{"section.key": value}`` in the TOML layout, e.g.
            ``{"wrist.alpha2_deg": 80.0, "hull.buoyancy_ratio": 1.01}``.
    """
    sections = {name: getattr(params, name) for name in _SECTIONS}
    for dotted, value in overrides.items():
        section, _, key = dotted.partition(".")
        if section in _SECTIONS and not key:
            raise ParamsError(
                f"{dotted} = {value!r}: [{section}] is a section, not a value: expected"
                f" '{section}.<key> = value' (or a table of its keys)"
            )
        if section not in _SECTIONS or not key:
            raise ParamsError(
                f"{dotted}: expected 'section.key' with a section among"
                f" {', '.join(_SECTIONS)}{suggest(section, _SECTIONS)}"
            )
        obj = sections[section]
        fields = {_toml_key(f): f for f in dataclasses.fields(obj)}
        if key not in fields:
            raise ParamsError(f"[{section}] {key}: unknown key{suggest(key, fields)}")
        f = fields[key]
        if f.metadata.get("deg") and isinstance(value, (int, float)) and not isinstance(value, bool):
            value = math.radians(value)
        # Rebuilding the section re-runs its validation; untouched values stay exact.
        kwargs = {g.name: getattr(obj, g.name) for g in dataclasses.fields(obj)}
        kwargs[f.name] = value
        sections[section] = type(obj)(**kwargs)
    return VehicleParams(name=params.name, **sections)
