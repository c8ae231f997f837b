"""Scenario files: a frozen dataclass schema and a strict TOML loader.

A scenario is one TOML file (read with :mod:`tomllib`) that says which vehicle runs,
in which water, from which initial state, under which timed commands, for how long,
and which bounds its metrics must stay within. ``scenarios/README.md`` is the schema
reference; this module is the schema itself. Every default is filled in by
:func:`load_scenario`, and :func:`resolved_dict` / :func:`dumps_toml` write the fully
resolved scenario back out (the run folder's ``scenario.resolved.toml``), which loads
back to an equal :class:`Scenario`.

Validation happens before anything runs. Unknown keys (with the nearest known key
suggested), wrong types, values out of range and missing required keys raise
:class:`ScenarioError` with a one-line message ``FILE: key: expected ...``. Errors from
the vehicle parameters (:class:`auv_mj.base.params.ParamsError`) are reported with the
scenario file and the scenario key in front.

Units: SI, angles in degrees at this edge (``_deg`` keys), rotation rates of the duct
and screw in rpm. World frame z up; depth is ``-z`` of the hull origin (m). Heading is
the yaw of the hull about world z (0 = world +x, positive counter-clockwise seen from
above), pitch is positive nose up, roll positive starboard side down (right-handed
about the hull x axis).
"""

from __future__ import annotations

import dataclasses
import math
import re
from pathlib import Path
from typing import Any

from auv_mj.base import paths
from auv_mj.base.params import (
    FIDELITIES,
    ParamsError,
    SimulationParams,
    VehicleParams,
    field_bounds,
    load_params,
    read_toml,
    with_overrides,
)
from auv_mj.base.validate import is_number, show_toml, suggest
from auv_mj.control.commands import (
    CHANNELS,
    DUCT_SPIN_LIMIT_RPM,
    Command,
    Sine,
    Value,
)
from auv_mj.control.guidance.missions import (
    CRAB_MODE,
    CRAB_MODES,
    CRAB_TIME_CONSTANT_S,
    MAX_CRAB_DEG,
    MAX_TURN_POINTS,
    MIN_CRAB_SPEED_M_S,
    TURN_POINTS,
)
from auv_mj.physics.water import Current, HydroSwitches
from auv_mj.run.metrics import GUIDANCE_METRICS
from auv_mj.run.options import (
    DRIVE_GAINS,
    DRIVE_KINDS,
    SERVO_OPTIONS,
    TRIM_OPTIONS,
    check_gains,
)
from auv_mj.run.schema import (
    MISSION_TYPES,
    SCHEMA_VERSION,
    ControllerSpec,
    EnvironmentSpec,
    Expectation,
    GuidanceSpec,
    GuidedMission,
    InitialState,
    OutputSpec,
    Scenario,
    ScenarioError,
    TowSpec,
    VehicleSpec,
)
from auv_mj.run.validation import (
    STEP_TOL,
    FileContext,
    check_keys,
    read_bool,
    read_choice,
    read_integer,
    read_number,
    read_string,
    read_table,
    read_vec3,
    whole_steps,
)

__all__ = [
    "load_scenario",
    "resolve_scenario_path",
    "bundled_scenarios",
]


_CHANNEL_LIMITS = {  # |value| bounds (the screw's comes from the vehicle)
    "delta_r_deg": 180.0,
    "delta_d_deg": 90.0,
    "duct_spin_rpm": DUCT_SPIN_LIMIT_RPM,
}

_NAME_RE = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.-]*$")
MAX_SEED = 2**63 - 1  # the largest TOML integer: the resolved scenario writes the seed back
_MAX_NAME = 100  # characters: <name>-<timestamp>-<n>.failed stays within a file name's 255
_MAX_DURATION = 86400.0  # s
_DEFAULT_LOG_RATE = 50.0  # Hz


# --------------------------------------------------------------------------------------
# Schema
# --------------------------------------------------------------------------------------


# --------------------------------------------------------------------------------------
# Loader helpers
# --------------------------------------------------------------------------------------


# --------------------------------------------------------------------------------------
# Sections
# --------------------------------------------------------------------------------------
_TOP_KEYS = (
    "schema_version", "name", "description", "duration_s", "timestep_s", "fidelity",
    "seed", "clamped", "vehicle", "environment", "initial", "mission", "guidance",
    "controller", "output", "expect", "tow", "sensors",
)


def _flatten_overrides(ctx: FileContext, table: dict, prefix: str = "") -> dict[str, Any]:
    """``{"hull": {"mass": 1}}`` and ``{"hull.mass": 1}`` both give ``{"hull.mass": 1}``."""
    out: dict[str, Any] = {}
    for key, value in table.items():
        dotted = f"{prefix}.{key}" if prefix else key
        if isinstance(value, dict):
            out.update(_flatten_overrides(ctx, value, dotted))
        else:
            out[dotted] = value
    return out


def _fidelity_override(ctx: FileContext, data: dict, overrides: dict[str, Any]) -> dict[str, Any]:
    """The overrides with the top-level ``fidelity`` key as ``simulation.fidelity`` (so
    that the resolved scenario, which writes the overrides, keeps it); unchanged without
    the key. One of :data:`auv_mj.base.params.FIDELITIES`, and not in conflict with an
    override of the same parameter."""
    if "fidelity" not in data:
        return overrides
    fidelity = read_choice(ctx, "fidelity", data["fidelity"], FIDELITIES)
    prior = overrides.get("simulation.fidelity", fidelity)
    if prior != fidelity:
        raise ctx.fail("fidelity", f"= {show_toml(fidelity)}: expected the same as"
                                   f" vehicle.overrides simulation.fidelity ="
                                   f" {show_toml(prior)} (or only one of the two)")
    return {**overrides, "simulation.fidelity": fidelity}


def _vehicle(ctx: FileContext, data: dict, timestep: Any) -> tuple[VehicleSpec, VehicleParams]:
    raw = data.get("vehicle", "auv")
    if isinstance(raw, str):
        raw = {"params": raw}
    if not isinstance(raw, dict):
        raise ctx.fail("vehicle", f"= {show_toml(raw)}: expected \"auv\", a parameter file or a table")
    check_keys(ctx, raw, "vehicle", ("params", "overrides"))
    source = read_string(ctx, "vehicle.params", raw.get("params", "auv"))
    if source != "auv":
        p = Path(source).expanduser()
        if not p.is_absolute():
            p = ctx.path.parent / p
        try:
            p = p.resolve()
        except (OSError, RuntimeError):  # a symlink loop, a name too long: read_toml says
            p = p.absolute()
        source = str(p)
    overrides_raw = raw.get("overrides", {})
    if not isinstance(overrides_raw, dict):
        raise ctx.fail("vehicle.overrides", f"= {show_toml(overrides_raw)}: expected a table")
    overrides = _fidelity_override(ctx, data, _flatten_overrides(ctx, overrides_raw))
    spec = VehicleSpec(params=source, overrides=overrides)
    try:
        params = load_params(spec.params_path())
    except ParamsError as exc:
        raise ctx.fail("vehicle.params", str(exc)) from None
    try:
        params = with_overrides(params, overrides) if overrides else params
    except ParamsError as exc:
        raise ctx.fail("vehicle.overrides", str(exc)) from None
    if timestep is not None:
        # the range of the vehicle's [simulation] timestep, which it overrides
        dt = read_number(ctx, "timestep_s", timestep,
                         **field_bounds(SimulationParams, "timestep"))
        try:
            params = with_overrides(params, {"simulation.timestep": dt})
        except ParamsError as exc:  # pragma: no cover - the range above is the same
            raise ctx.fail("timestep_s", str(exc)) from None
    return spec, params


def _environment(ctx: FileContext, data: dict) -> EnvironmentSpec:
    env = read_table(ctx, data, "environment")
    check_keys(ctx, env, "environment", ("hydrodynamics", "switches", "current"))
    hydro = read_bool(ctx, "environment.hydrodynamics", env.get("hydrodynamics", True))
    sw = read_table(ctx, env, "switches", "environment")
    names = [f.name for f in dataclasses.fields(HydroSwitches)]
    check_keys(ctx, sw, "environment.switches", names)
    switches = HydroSwitches(
        **{k: read_bool(ctx, f"environment.switches.{k}", v) for k, v in sw.items()}
    )
    cur = read_table(ctx, env, "current", "environment")
    check_keys(ctx, cur, "environment.current", ("velocity", "shear", "amplitude", "period"))
    kw: dict[str, Any] = {}
    for key in ("velocity", "shear"):
        if key in cur:
            kw[key] = read_vec3(ctx, f"environment.current.{key}", cur[key])
    if "amplitude" in cur:
        kw["amplitude"] = read_number(ctx, "environment.current.amplitude", cur["amplitude"],
                                  lo=0.0, hi=1.0)
    if "period" in cur:
        kw["period"] = read_number(ctx, "environment.current.period", cur["period"],
                               lo=0.0, lo_open=True)
    return EnvironmentSpec(hydrodynamics=hydro, switches=switches, current=Current(**kw))


def _initial(ctx: FileContext, data: dict, params: VehicleParams, clamped: bool) -> InitialState:
    ini = read_table(ctx, data, "initial")
    names = [f.name for f in dataclasses.fields(InitialState)]
    check_keys(ctx, ini, "initial", names)
    kw: dict[str, float] = {}
    ranges = {
        "x_m": (None, None),
        "y_m": (None, None),
        "depth_m": (0.0, 10000.0),
        "heading_deg": (-360.0, 360.0),
        "pitch_deg": (-90.0, 90.0),
        "roll_deg": (-180.0, 180.0),
        "speed_m_s": (-10.0, 10.0),
    }
    for key, value in ini.items():
        lo, hi = ranges[key]
        kw[key] = read_number(ctx, f"initial.{key}", value, lo=lo, hi=hi)
    kw.setdefault("depth_m", params.simulation.home_depth)
    if clamped and kw.get("speed_m_s", 0.0) != 0.0:
        raise ctx.fail(
            "initial.speed_m_s", f"= {kw['speed_m_s']:g}: expected 0 with clamped = true"
        )
    return InitialState(**kw)


def _value(ctx: FileContext, key: str, value: Any, limit: float, limit_note: str) -> Value:
    if isinstance(value, dict):
        check_keys(ctx, value, key, ("amplitude", "frequency_hz", "phase_deg", "offset"),
                   required=("amplitude", "frequency_hz"))
        sine = Sine(
            amplitude=read_number(ctx, f"{key}.amplitude", value["amplitude"]),
            frequency_hz=read_number(ctx, f"{key}.frequency_hz", value["frequency_hz"],
                                 lo=0.0, hi=100.0, lo_open=True),
            phase_deg=read_number(ctx, f"{key}.phase_deg", value.get("phase_deg", 0.0)),
            offset=read_number(ctx, f"{key}.offset", value.get("offset", 0.0)),
        )
        if sine.peak > limit:
            raise ctx.fail(
                key,
                f"= a sine reaching {sine.peak:g}: expected |offset| + |amplitude| <= "
                f"{limit:g}{limit_note}",
            )
        return sine
    if not is_number(value):
        raise ctx.fail(
            key,
            f"= {show_toml(value)}: expected a number or a sine table "
            "{ amplitude, frequency_hz, phase_deg, offset }",
        )
    return read_number(ctx, key, value, lo=-limit, hi=limit)


_DEPTH_MAX = 10000.0  # m, as initial.depth_m
_SPEED_MAX = 5.0  # m/s, guided missions' speeds

# type -> {key: (kind, required, default)}; kind: "depth", "speed", "length", "pos",
# "coord", "heading", "period", "xy", "depths", "headings", "chords"; a default of None means the
# loader fills it in (see _guided).
_GUIDED_KEYS: dict[str, dict[str, tuple[str, bool, Any]]] = {
    "waypoints": {"speed_m_s": ("speed", False, 1.0)},
    "lawnmower": {
        "origin_m": ("xy", False, [0.0, 0.0]),
        "width_m": ("length0", True, None),
        "length_m": ("length", True, None),
        "spacing_m": ("length", True, None),
        "depth_m": ("depth", True, None),
        "heading_deg": ("heading", False, 0.0),
        "turn_radius_m": ("length", False, None),  # default: half the spacing
        "turn_points": ("chords", False, TURN_POINTS),
        "speed_m_s": ("speed", False, 1.0),
    },
    "depth_steps": {
        "depths_m": ("depths", True, None),
        "period_s": ("period", True, None),
        "heading_deg": ("heading", False, None),  # default: initial.heading_deg
        "speed_m_s": ("speed", False, 1.0),
    },
    "heading_steps": {
        "headings_deg": ("headings", True, None),
        "period_s": ("period", True, None),
        "depth_m": ("depth", False, None),  # default: initial.depth_m
        "speed_m_s": ("speed", False, 1.0),
    },
    "station_keeping": {
        "x_m": ("coord", True, None),
        "y_m": ("coord", True, None),
        "depth_m": ("depth", True, None),
    },
}


def _guided_value(ctx: FileContext, key: str, kind: str, value: Any) -> Any:
    if kind == "speed":
        return read_number(ctx, key, value, lo=0.0, hi=_SPEED_MAX, lo_open=True)
    if kind == "length":
        return read_number(ctx, key, value, lo=0.0, hi=1e5, lo_open=True)
    if kind == "length0":
        return read_number(ctx, key, value, lo=0.0, hi=1e5)
    if kind == "depth":
        return read_number(ctx, key, value, lo=0.0, hi=_DEPTH_MAX)
    if kind == "coord":
        return read_number(ctx, key, value, lo=-1e6, hi=1e6)
    if kind == "heading":
        return read_number(ctx, key, value, lo=-360.0, hi=360.0)
    if kind == "period":
        return read_number(ctx, key, value, lo=0.0, hi=_MAX_DURATION, lo_open=True)
    if kind == "chords":
        n = read_integer(ctx, key, value, lo=1)
        if n > MAX_TURN_POINTS:
            raise ctx.fail(key, f"= {n}: expected at most {MAX_TURN_POINTS} chords per"
                                " quarter circle")
        return n
    if kind == "xy":
        if (not isinstance(value, list) or len(value) != 2
                or not all(is_number(x) and math.isfinite(x) for x in value)):
            raise ctx.fail(key, f"= {show_toml(value)}: expected a list of 2 numbers")
        return [float(x) for x in value]
    # "depths" / "headings": a non-empty list of numbers in range
    lo, hi, what = ((0.0, _DEPTH_MAX, "depths") if kind == "depths"
                    else (-360.0, 360.0, "headings"))
    if not isinstance(value, list) or not value:
        raise ctx.fail(key, f"= {show_toml(value)}: expected a non-empty list of {what}")
    return [read_number(ctx, f"{key}[{i}]", x, lo=lo, hi=hi) for i, x in enumerate(value, 1)]


def _guided(ctx: FileContext, mission: dict, initial: InitialState, clamped: bool) -> GuidedMission:
    kind = read_choice(ctx, "mission.type", mission["type"], MISSION_TYPES)
    if clamped:
        raise ctx.fail("mission.type", f"= {show_toml(kind)}: expected no guided mission with"
                                       " clamped = true (the guidance flies the free hull)")
    if "command" in mission:
        raise ctx.fail("mission.command", f"expected no [[mission.command]] rows with"
                                          f" mission.type = {show_toml(kind)}")
    spec = _GUIDED_KEYS[kind]
    known = ("type", *spec, *(("waypoint",) if kind == "waypoints" else ()))
    required = [k for k, (_, req, _) in spec.items() if req]
    required += ["waypoint"] if kind == "waypoints" else []
    check_keys(ctx, mission, "mission", known, required=required)
    options: dict[str, Any] = {}
    for key, (vkind, _, default) in spec.items():
        if key in mission:
            options[key] = _guided_value(ctx, f"mission.{key}", vkind, mission[key])
        elif default is not None:
            options[key] = default
    if kind == "lawnmower":
        options.setdefault("turn_radius_m", 0.5 * options["spacing_m"])
    elif kind == "depth_steps":
        options.setdefault("heading_deg", initial.heading_deg)
    elif kind == "heading_steps":
        options.setdefault("depth_m", initial.depth_m)
    waypoints: list[tuple[float, float, float]] = []
    if kind == "waypoints":
        rows = mission["waypoint"]
        if not isinstance(rows, list) or not rows or not all(isinstance(r, dict) for r in rows):
            raise ctx.fail("mission.waypoint", "expected a non-empty list of"
                                               " [[mission.waypoint]] tables")
        for i, row in enumerate(rows, start=1):
            key = f"mission.waypoint[{i}]"
            check_keys(ctx, row, key, ("x_m", "y_m", "depth_m"),
                       required=("x_m", "y_m", "depth_m"))
            waypoints.append((_guided_value(ctx, f"{key}.x_m", "coord", row["x_m"]),
                              _guided_value(ctx, f"{key}.y_m", "coord", row["y_m"]),
                              _guided_value(ctx, f"{key}.depth_m", "depth", row["depth_m"])))
    return GuidedMission(type=kind, options=options, waypoints=tuple(waypoints))


def _guidance(ctx: FileContext, data: dict, guided: GuidedMission | None,
              control_period: float, params: VehicleParams) -> GuidanceSpec:
    if "guidance" in data and guided is None:
        raise ctx.fail("guidance", "expected only with a guided mission ([mission] type)")
    from auv_mj.control.guidance import AutopilotGains, LOSParams

    g = read_table(ctx, data, "guidance")
    check_keys(ctx, g, "guidance", ("rate_hz", "stop_when_done", "autopilot", "los",
                                    "crab"))
    default = min(50.0, 1.0 / control_period)
    rate = read_number(ctx, "guidance.rate_hz", g.get("rate_hz", default), lo=0.0, lo_open=True,
                   hi=1.0 / control_period * (1.0 + STEP_TOL))
    k = 1.0 / (rate * control_period)
    if abs(k - round(k)) > STEP_TOL * max(1.0, k) or round(k) < 1:
        raise ctx.fail("guidance.rate_hz", f"= {rate:g}: expected a rate whose period is a"
                       f" whole number of control periods (controller.rate_hz ="
                       f" {1.0 / control_period:g})")
    return GuidanceSpec(
        rate_hz=rate,
        stop_when_done=read_bool(ctx, "guidance.stop_when_done",
                                 g.get("stop_when_done", False)),
        autopilot=_dataclass_table(ctx, read_table(ctx, g, "autopilot", "guidance"),
                                   "guidance.autopilot", AutopilotGains,
                                   # the screw command's bound: the drive's limit
                                   fill={"max_rpm": params.drive.max_speed_rpm}),
        los=_dataclass_table(ctx, read_table(ctx, g, "los", "guidance"), "guidance.los",
                             LOSParams, exclude=("default_speed",)),
        crab=_crab(ctx, read_table(ctx, g, "crab", "guidance"), guided),
    )


def _crab(ctx: FileContext, table: dict, guided: GuidedMission | None) -> dict[str, Any]:
    """``[guidance.crab]``: how a path mission turns its course into a heading."""
    if guided is None or guided.type not in ("waypoints", "lawnmower"):
        if table:
            raise ctx.fail("guidance.crab", "expected only with a waypoints or lawnmower"
                                            " mission (the path missions)")
        return {}
    check_keys(ctx, table, "guidance.crab",
               ("mode", "time_constant_s", "min_speed_m_s", "max_deg"))
    key = "guidance.crab."
    return {
        "mode": read_choice(ctx, key + "mode", table.get("mode", CRAB_MODE), CRAB_MODES),
        "time_constant_s": read_number(ctx, key + "time_constant_s",
                                       table.get("time_constant_s", CRAB_TIME_CONSTANT_S),
                                       lo=0.0, hi=1e4),
        "min_speed_m_s": read_number(ctx, key + "min_speed_m_s",
                                     table.get("min_speed_m_s", MIN_CRAB_SPEED_M_S),
                                     lo=0.0, hi=_SPEED_MAX),
        "max_deg": read_number(ctx, key + "max_deg", table.get("max_deg", MAX_CRAB_DEG),
                               lo=0.0, hi=89.0),
    }


def _dataclass_table(ctx: FileContext, table: dict, prefix: str, cls,
                     exclude: tuple[str, ...] = (),
                     fill: dict[str, Any] | None = None) -> dict[str, Any]:
    """A table of a dataclass's fields (booleans where the default is one, finite
    numbers otherwise), checked by the class itself; returns every field but
    ``exclude``, defaults filled in (``fill``'s values before the class's). The
    class's ``ValueError`` ("name = value: expected ...") becomes the loader's
    one-line error on ``prefix.name``."""
    names = [f.name for f in dataclasses.fields(cls) if f.name not in exclude]
    check_keys(ctx, table, prefix, names)
    defaults = cls()
    values: dict[str, Any] = dict(fill or {})
    for name, value in table.items():
        key = f"{prefix}.{name}"
        if isinstance(getattr(defaults, name), bool):
            values[name] = read_bool(ctx, key, value)
        else:
            values[name] = read_number(ctx, key, value)
    try:
        checked = cls(**values)
    except ValueError as exc:
        name, _, rest = str(exc).partition(" = ")
        raise ctx.fail(f"{prefix}.{name}", f"= {rest}") from None
    return {n: getattr(checked, n) for n in names}


def _mission(ctx: FileContext, data: dict, params: VehicleParams) -> tuple[Command, ...]:
    mission = read_table(ctx, data, "mission")
    if "type" in mission:
        return ()
    check_keys(ctx, mission, "mission", ("command", "type"))
    rows = mission.get("command", [])
    if not isinstance(rows, list) or not all(isinstance(r, dict) for r in rows):
        raise ctx.fail("mission.command", "expected a list of [[mission.command]] tables")
    limits = dict(_CHANNEL_LIMITS, screw_rpm=params.drive.max_speed_rpm)
    notes = {c: "" for c in CHANNELS}
    notes["screw_rpm"] = " (the vehicle's drive.max_speed_rpm)"
    out = []
    prev_t = -math.inf
    for i, row in enumerate(rows, start=1):
        key = f"mission.command[{i}]"
        check_keys(ctx, row, key, ("t", "ramp_s", *CHANNELS), required=("t",))
        t = read_number(ctx, f"{key}.t", row["t"], lo=0.0)
        if t <= prev_t:
            raise ctx.fail(
                f"{key}.t", f"= {t:g}: expected more than the previous row's t = {prev_t:g}"
            )
        prev_t = t
        ramp = read_number(ctx, f"{key}.ramp_s", row.get("ramp_s", 0.0), lo=0.0)
        channels = {c: _value(ctx, f"{key}.{c}", row[c], limits[c], notes[c])
                    for c in CHANNELS if c in row}
        if not channels:
            raise ctx.fail(key, f"expected at least one of {', '.join(CHANNELS)}")
        out.append(Command(t=t, ramp_s=ramp, **channels))
    return tuple(out)


def _options(ctx: FileContext, table: dict, prefix: str, specs: dict, params: VehicleParams) -> dict:
    """Validate an option table against :class:`auv_mj.run.options.OptionSpec` entries and
    fill in every default (the vehicle's value for ``vehicle_key`` options)."""
    check_keys(ctx, table, prefix, specs)
    out: dict[str, Any] = {}
    for name, spec in specs.items():
        key = f"{prefix}.{name}"
        if name not in table:
            out[name] = (getattr(params.servo, spec.vehicle_key) if spec.vehicle_key
                         else spec.default)
            continue
        value = table[name]
        if spec.type == "bool":
            out[name] = read_bool(ctx, key, value)
        elif spec.type == "choice":
            out[name] = read_choice(ctx, key, value, spec.choices)
        else:
            out[name] = read_number(ctx, key, value, lo=spec.lo, hi=spec.hi,
                                lo_open=spec.lo_open)
    return out


def _controller(ctx: FileContext, data: dict, dt: float, params: VehicleParams,
                guided: bool = False) -> ControllerSpec:
    from auv_mj.control.planner import SPIN_MODES, TimeScaling, WristPlanner

    ctl = read_table(ctx, data, "controller")
    check_keys(ctx, ctl, "controller", ("rate_hz", "kind", "spin_mode", "max_condition",
                                         "trim", "gains", "servo", "trim_gains",
                                         "governor"))
    rate = read_number(ctx, "controller.rate_hz", ctl.get("rate_hz", 1.0 / dt), lo=0.0, lo_open=True)
    if not whole_steps(rate, dt):
        raise ctx.fail(
            "controller.rate_hz",
            f"= {rate:g}: expected a rate whose period is a whole number of physics"
            f" steps (timestep_s = {dt:g})",
        )
    choices = {}
    for key, options, default in (("kind", DRIVE_KINDS, "servo"),
                                  ("spin_mode", SPIN_MODES, "axis")):
        choices[key] = read_choice(ctx, f"controller.{key}", ctl.get(key, default), options)
    max_condition = read_number(ctx, "controller.max_condition", ctl.get("max_condition", 8.0),
                            lo=1.0, hi=1e6, lo_open=True)
    from auv_mj.kinematics.wrist import SphericalWrist

    try:  # the same wrist as geometry.VehicleGeometry builds
        WristPlanner(SphericalWrist(params.wrist.alpha1, params.wrist.alpha2),
                     max_condition=max_condition)
    except ValueError as exc:
        raise ctx.fail("controller.max_condition", f"= {max_condition:g}: "
                       + str(exc).split(": ", 1)[1]) from None
    trim = read_bool(ctx, "controller.trim", ctl.get("trim", False))
    gains_raw = read_table(ctx, ctl, "gains", "controller")
    spec = DRIVE_GAINS
    check_keys(ctx, gains_raw, "controller.gains", spec)
    gains = {}
    for name, g in spec.items():
        value = gains_raw.get(name, g.default)
        gains[name] = read_number(ctx, f"controller.gains.{name}", value, lo=g.lo, hi=g.hi,
                              lo_open=True)
    problem = check_gains(gains, rate)
    if problem:
        key, message = problem
        raise ctx.fail(f"controller.gains.{key}", message)
    servo = _options(ctx, read_table(ctx, ctl, "servo", "controller"), "controller.servo",
                     SERVO_OPTIONS, params)
    trim_gains = _options(ctx, read_table(ctx, ctl, "trim_gains", "controller"),
                          "controller.trim_gains", TRIM_OPTIONS, params)
    gov_raw = read_table(ctx, ctl, "governor", "controller")
    governor = _dataclass_table(ctx, gov_raw, "controller.governor", TimeScaling)
    if guided or choices["kind"] != "servo":
        if governor["enabled"] and "enabled" in gov_raw:
            raise ctx.fail("controller.governor.enabled", "= true: expected false here (the"
                           " governor time-scales timed missions driven by the servo)")
        governor["enabled"] = False  # the resolved scenario says what runs
    return ControllerSpec(rate_hz=rate, gains=gains, kind=choices["kind"],
                          spin_mode=choices["spin_mode"], max_condition=max_condition,
                          trim=trim, servo=servo, trim_gains=trim_gains, governor=governor)


def _output(ctx: FileContext, data: dict, dt: float, control_rate: float,
            duration_s: float) -> OutputSpec:
    out = read_table(ctx, data, "output")
    check_keys(ctx, out, "output", ("log_rate_hz", "rerun", "report"))
    # Default: 50 Hz, or the nearest rate whose period is a whole number of steps.
    default = 1.0 / (max(1, round(1.0 / (_DEFAULT_LOG_RATE * dt))) * dt)
    rate = read_number(ctx, "output.log_rate_hz", out.get("log_rate_hz", default), lo=0.0,
                   hi=1.0 / dt, lo_open=True)
    if not whole_steps(rate, dt):
        raise ctx.fail(
            "output.log_rate_hz",
            f"= {rate:g}: expected a rate whose period is a whole number of physics"
            f" steps (timestep_s = {dt:g})",
        )
    if rate * duration_s < 1.0 - STEP_TOL:  # the metrics need a sample after t = 0
        raise ctx.fail(
            "output.log_rate_hz",
            f"= {rate:g}: expected at least 1/duration_s = {1.0 / duration_s:g} Hz (a sample"
            " every 1/log_rate_hz s; the metrics need more than the one at t = 0)",
        )
    return OutputSpec(
        log_rate_hz=rate,
        rerun=read_bool(ctx, "output.rerun", out.get("rerun", True)),
        report=read_bool(ctx, "output.report", out.get("report", True)),
    )


def _expectations(ctx: FileContext, data: dict, guided: bool = False,
                  file_duration: float = 0.0) -> tuple[Expectation, ...]:
    from auv_mj.run.metrics import METRICS

    rows = data.get("expect", [])
    if not isinstance(rows, list) or not all(isinstance(r, dict) for r in rows):
        raise ctx.fail("expect", "expected a list of [[expect]] tables")
    out = []
    for i, row in enumerate(rows, start=1):
        key = f"expect[{i}]"
        check_keys(ctx, row, key, ("metric", "min", "max", "after_s", "needs_s"),
                   required=("metric",))
        metric = read_string(ctx, f"{key}.metric", row["metric"])
        if metric in GUIDANCE_METRICS and not guided:
            raise ctx.fail(f"{key}.metric", f"= {show_toml(metric)}: expected a guided mission"
                                            " ([mission] type) for this metric")
        if metric not in METRICS and metric not in GUIDANCE_METRICS:
            known = [*METRICS, *GUIDANCE_METRICS]
            raise ctx.fail(
                f"{key}.metric", f"= {show_toml(metric)}: unknown metric{suggest(metric, known)}"
            )
        lo = read_number(ctx, f"{key}.min", row["min"]) if "min" in row else None
        hi = read_number(ctx, f"{key}.max", row["max"]) if "max" in row else None
        if lo is None and hi is None:
            raise ctx.fail(key, "expected 'min' and/or 'max'")
        if lo is not None and hi is not None and lo > hi:
            raise ctx.fail(f"{key}.min", f"= {lo:g}: expected at most max = {hi:g}")
        after = read_number(ctx, f"{key}.after_s", row.get("after_s", 0.0), lo=0.0)
        needs = read_number(ctx, f"{key}.needs_s", row.get("needs_s", file_duration), lo=0.0)
        out.append(Expectation(metric=metric, min=lo, max=hi, after_s=after, needs_s=needs))
    return tuple(out)


def scenario_from_dict(
    data: dict[str, Any],
    path: str | Path,
    *,
    duration: float | None = None,
    seed: int | None = None,
    rerun: bool | None = None,
    report: bool | None = None,
) -> Scenario:
    """Validate a parsed scenario table (see :func:`load_scenario`)."""
    path = Path(path)
    ctx = FileContext(path)
    check_keys(ctx, data, "", _TOP_KEYS,
               required=("schema_version", "name", "description", "duration_s"))
    version = data["schema_version"]
    if type(version) is not int or version != SCHEMA_VERSION:  # 1.0 and true are not 1
        shown = repr(version) if isinstance(version, float) else show_toml(version)
        raise ctx.fail("schema_version", f"= {shown}: expected {SCHEMA_VERSION} (an integer)")
    name = read_string(ctx, "name", data["name"])
    if not _NAME_RE.match(name):
        raise ctx.fail(
            "name",
            f"= {show_toml(name)}: expected letters, digits, '_', '-' or '.', starting with a"
            " letter or digit (it names the run folder)",
        )
    if len(name) > _MAX_NAME:
        raise ctx.fail("name", f"= a name of {len(name)} characters: expected at most"
                               f" {_MAX_NAME} (it names the run folder)")
    description = read_string(ctx, "description", data["description"]).strip()
    if not description or "\n" in description:
        raise ctx.fail("description", "expected a non-empty one-line string")
    clamped = read_bool(ctx, "clamped", data.get("clamped", False))
    vehicle, params = _vehicle(ctx, data, data.get("timestep_s"))
    dt = params.simulation.timestep
    duration_s = read_number(ctx, "duration_s", data["duration_s"], lo=0.0,
                         hi=_MAX_DURATION, lo_open=True)
    file_duration = duration_s  # what the file's expectations were written for
    if duration is not None:  # --duration
        if not (is_number(duration) and 0.0 < duration <= _MAX_DURATION):
            raise ScenarioError(
                f"--duration {duration!r}: expected a number > 0 and <= {_MAX_DURATION:g}"
            )
        duration_s = float(duration)
    if duration_s < dt:
        raise ctx.fail("duration_s", f"= {duration_s:g}: expected at least timestep_s = {dt:g}")
    seed_value = read_integer(ctx, "seed", data.get("seed", 0))
    if seed_value > MAX_SEED:
        raise ctx.fail("seed", f"= {seed_value}: expected an integer >= 0 and <= {MAX_SEED}"
                               " (a 64-bit TOML integer)")
    if seed is not None:  # --seed
        if isinstance(seed, bool) or not isinstance(seed, int) or not 0 <= seed <= MAX_SEED:
            raise ScenarioError(f"--seed {seed!r}: expected an integer >= 0 and <= {MAX_SEED}")
        seed_value = seed
    environment = _environment(ctx, data)
    initial = _initial(ctx, data, params, clamped)
    mission = _mission(ctx, data, params)
    raw_mission = read_table(ctx, data, "mission")
    guided = _guided(ctx, raw_mission, initial, clamped) if "type" in raw_mission else None
    controller = _controller(ctx, data, dt, params, guided=guided is not None)
    guidance = _guidance(ctx, data, guided, 1.0 / controller.rate_hz, params)
    output = _output(ctx, data, dt, controller.rate_hz, duration_s)
    if rerun is not None:
        output = dataclasses.replace(output, rerun=rerun)
    if report is not None:
        output = dataclasses.replace(output, report=report)
    expect = _expectations(ctx, data, guided is not None, file_duration)
    tow = _tow(ctx, data, clamped, guided is not None)
    from auv_mj.control.sensors import SensorNoise

    sensors = _dataclass_table(ctx, read_table(ctx, data, "sensors"), "sensors", SensorNoise)
    return Scenario(
        path=path,
        name=name,
        description=description,
        duration_s=duration_s,
        timestep_s=dt,
        seed=seed_value,
        clamped=clamped,
        vehicle=vehicle,
        environment=environment,
        initial=initial,
        mission=mission,
        controller=controller,
        output=output,
        expect=expect,
        params=params,
        guided=guided,
        guidance=guidance,
        tow=tow,
        sensors=sensors,
    )


def _tow(ctx: FileContext, data: dict, clamped: bool, guided: bool) -> TowSpec | None:
    if "tow" not in data:
        return None
    tow = read_table(ctx, data, "tow")
    check_keys(ctx, tow, "tow", ("speed_m_s", "time_constant_s"), required=("speed_m_s",))
    if clamped:
        raise ctx.fail("tow", "expected no [tow] with clamped = true (the hull is held)")
    if guided:
        raise ctx.fail("tow", "expected no [tow] on a guided mission (its speed"
                              " autopilot sets the speed)")
    return TowSpec(
        speed_m_s=read_number(ctx, "tow.speed_m_s", tow["speed_m_s"], lo=-10.0, hi=10.0),
        time_constant_s=read_number(ctx, "tow.time_constant_s", tow.get("time_constant_s", 0.5),
                                lo=0.0, hi=100.0, lo_open=True),
    )


def load_scenario(
    path: str | Path,
    *,
    duration: float | None = None,
    seed: int | None = None,
    rerun: bool | None = None,
    report: bool | None = None,
) -> Scenario:
    """Read and validate a scenario file; nothing runs.

    Args:
        path: the TOML file.
        duration: replaces ``duration_s`` (s), e.g. from ``auv-mj run --duration``.
        seed: replaces ``seed``.
        rerun: replaces ``output.rerun`` (``--no-rerun`` gives False).
        report: replaces ``output.report`` (``--no-report`` gives False).

    Raises:
        ScenarioError: one line, ``FILE: key: expected ...``.
    """
    path = Path(path)
    data = read_toml(path, ScenarioError, "a scenario file")
    return scenario_from_dict(data, path, duration=duration, seed=seed, rerun=rerun,
                              report=report)


def bundled_scenarios() -> list[Path]:
    """The scenario files shipped in ``scenarios/``, sorted by name."""
    return sorted(paths.scenarios_dir().glob("*.toml"))


def resolve_scenario_path(arg: str) -> Path:
    """A scenario argument: a file path, or the stem of a bundled scenario (``smoke``)."""
    p = Path(arg)
    try:
        exists = p.exists()
    except OSError:  # e.g. a name too long: read_toml reports it
        exists = True
    if exists or p.suffix == ".toml" or "/" in arg:
        return p
    bundled = paths.scenarios_dir() / f"{arg}.toml"
    return bundled if bundled.is_file() else p


# --------------------------------------------------------------------------------------
# Writing the resolved scenario
# --------------------------------------------------------------------------------------


