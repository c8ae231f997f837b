"""The scenario schema: frozen dataclasses, one per TOML section.

``scenarios/README.md`` is the reference for users; :mod:`auv_mj.run.loader` fills
every default and validates. Units: SI, angles in degrees at this edge (``_deg``
keys), duct and screw rates in rpm. World frame z up; depth is ``-z`` of the hull
origin (m).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from auv_mj.base import paths
from auv_mj.base.params import VehicleParams
from auv_mj.control.commands import Command
from auv_mj.physics.water import Current, HydroSwitches

SCHEMA_VERSION = 1


class ScenarioError(ValueError):
    """A scenario file is invalid. The message is one line: ``FILE: key: expected ...``."""


@dataclass(frozen=True)
class VehicleSpec:
    """``[vehicle]``: the parameter file and single-parameter overrides.

    Attributes:
        params: ``"auv"`` (the bundled vehicle) or a parameter file; a relative path is
            relative to the scenario file's folder (the resolved form is absolute).
        overrides: ``{"section.key": value}`` in the parameter file's layout.
    """

    params: str = "auv"
    overrides: dict[str, Any] = field(default_factory=dict)

    def params_path(self) -> Path:
        """The parameter file this names."""
        return paths.default_params_file() if self.params == "auv" else Path(self.params)


@dataclass(frozen=True)
class EnvironmentSpec:
    """``[environment]``: whether the water acts, which terms, and the current.

    ``hydrodynamics = false`` runs the bare multibody (``Simulator(environment=None)``).
    """

    hydrodynamics: bool = True
    switches: HydroSwitches = field(default_factory=HydroSwitches)
    current: Current = field(default_factory=Current)


@dataclass(frozen=True)
class InitialState:
    """``[initial]``: the hull's pose and surge speed at t = 0 (world z up)."""

    x_m: float = 0.0
    y_m: float = 0.0
    depth_m: float = 0.0  # m; the loader fills in the vehicle's home depth by default
    heading_deg: float = 0.0
    pitch_deg: float = 0.0
    roll_deg: float = 0.0
    speed_m_s: float = 0.0  # m/s along the hull x axis


@dataclass(frozen=True)
class TowSpec:
    """``[tow]``: a towing carriage that holds the hull's surge speed through the water.

    A horizontal force along the hull's heading, through the centre of buoyancy (so it
    turns nothing: roll, pitch, yaw, heave and sway stay free), set by a PI loop on the
    measured surge speed through the water. With the screw running it is the
    dynamometer of a self-propulsion test at a speed other than the self-propulsion
    point (negative: it brakes); the force is logged (``tow_force_n``).

    Attributes:
        speed_m_s: the surge speed through the water it holds (m/s).
        time_constant_s: the speed loop's time constant (s): PI gains 2 M / tau and
            M / tau^2 on the surge mass M (rigid body plus added mass), a double pole
            at -1 / tau.
    """

    speed_m_s: float
    time_constant_s: float = 0.5


@dataclass(frozen=True)
class ControllerSpec:
    """``[controller]``: the control rate, the wrist drive, the planner and the trim.

    The option tables are validated against the drive's own lists
    (:mod:`auv_mj.run.options`); every known
    option is filled in.

    Attributes:
        rate_hz: control rate (Hz) of the planner, the servo and the trim.
        kind: ``"servo"`` (the paper's servo) or ``"ideal"`` (the stand-in joint PD).
        spin_mode: ``"axis"`` (spin about the duct's own axis) or ``"paper"`` (the same
            angle added to all three actuators).
        max_condition: bound on the commanded pose's condition number.
        trim: the roll (trim) controller adds its duct spin to the mission's.
        gains: ``[controller.gains]``, the stand-in's.
        servo: ``[controller.servo]``, the servo's options.
        trim_gains: ``[controller.trim_gains]``.
        governor: ``[controller.governor]``, the planner's time-scaling governor
            (every :class:`auv_mj.control.planner.TimeScaling` field). It acts on timed
            missions with the servo drive; a guided mission's commands are feedback,
            rate-limited by its own allocation, and the trim yields to the steering.
    """

    rate_hz: float
    gains: dict[str, float] = field(default_factory=dict)
    kind: str = "servo"
    spin_mode: str = "axis"
    max_condition: float = 8.0
    trim: bool = False
    servo: dict[str, Any] = field(default_factory=dict)
    trim_gains: dict[str, Any] = field(default_factory=dict)
    governor: dict[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class OutputSpec:
    """``[output]``: what the run folder gets besides the time series and summary."""

    log_rate_hz: float = 50.0  # Hz, time series and recording rate (see the loader's default)
    rerun: bool = True  # write recording.rrd
    report: bool = True  # write report.png


MISSION_TYPES = ("waypoints", "lawnmower", "depth_steps", "heading_steps", "station_keeping")
"""The ``[mission] type`` values: guided missions flown by :mod:`auv_mj.control.guidance`."""


@dataclass(frozen=True)
class GuidedMission:
    """A ``[mission]`` table with a ``type``: a mission flown by the guidance.

    Attributes:
        type: one of :data:`MISSION_TYPES`.
        options: the type's keys with every default filled in (lengths in m, angles in
            deg, speeds in m/s, times in s; lists as lists of floats).
        waypoints: the ``[[mission.waypoint]]`` rows as (x_m, y_m, depth_m), for
            ``type = "waypoints"``.
    """

    type: str
    options: dict[str, Any] = field(default_factory=dict)
    waypoints: tuple[tuple[float, float, float], ...] = ()


@dataclass(frozen=True)
class GuidanceSpec:
    """``[guidance]``: the guidance rate and whether the run ends with the mission.

    Attributes:
        rate_hz: guidance rate (Hz); its period is a whole number of control periods.
        stop_when_done: end the run at the first control period after the mission
            is complete (the summary's ``duration_s`` stays the scenario's).
        autopilot: ``[guidance.autopilot]``, every field of
            :class:`auv_mj.control.guidance.AutopilotGains` (defaults filled in).
        los: ``[guidance.los]``, the fields of :class:`auv_mj.control.guidance.LOSParams`
            but ``default_speed`` (the mission's ``speed_m_s`` owns it).
        crab: ``[guidance.crab]`` of a path mission (waypoints, lawnmower): ``mode``,
            ``time_constant_s``, ``min_speed_m_s``, ``max_deg``, the arguments
            ``crab``, ``crab_time_constant``, ``min_crab_speed``, ``max_crab_deg`` of
            :class:`auv_mj.control.guidance.WaypointMission` (defaults filled in);
            empty for the other missions.
    """

    rate_hz: float = 50.0
    stop_when_done: bool = False
    autopilot: dict[str, Any] = field(default_factory=dict)
    los: dict[str, Any] = field(default_factory=dict)
    crab: dict[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class Expectation:
    """One ``[[expect]]`` block: a metric must stay within [min, max].

    The metric is computed over the samples with ``t >= after_s``. ``needs_s`` is the
    simulated time the expectation needs to mean something (default: the scenario
    file's own ``duration_s``): a run shortened below it (``--duration``) reports it
    "not evaluated" instead of passing a bound meant for the whole mission.
    """

    metric: str
    min: float | None = None
    max: float | None = None
    after_s: float = 0.0
    needs_s: float = 0.0


@dataclass(frozen=True)
class Scenario:
    """A validated scenario with every default filled in.

    Attributes:
        path: the file it was read from.
        params: the vehicle parameters after overrides, ``timestep_s`` and ``fidelity``.
    """

    path: Path
    name: str
    description: str
    duration_s: float
    timestep_s: float
    seed: int
    clamped: bool
    vehicle: VehicleSpec
    environment: EnvironmentSpec
    initial: InitialState
    mission: tuple[Command, ...]
    controller: ControllerSpec
    output: OutputSpec
    expect: tuple[Expectation, ...]
    params: VehicleParams = field(repr=False, compare=False)
    schema_version: int = SCHEMA_VERSION
    guided: GuidedMission | None = None  # a [mission] type; then ``mission`` is ()
    guidance: GuidanceSpec = field(default_factory=GuidanceSpec)
    tow: TowSpec | None = None  # [tow]: the surge speed held by a towing carriage
    sensors: dict[str, float] = field(default_factory=dict)  # [sensors]: SensorNoise

    @property
    def fidelity(self) -> str:
        """The model's fidelity, ``"full"`` or ``"fast"``: the vehicle's ``[simulation]
        fidelity``, which the file's top-level ``fidelity`` key sets (the loader writes it
        into ``vehicle.overrides``, so the resolved scenario keeps it;
        docs/fidelity-fast.md)."""
        return self.params.simulation.fidelity

    @property
    def n_steps(self) -> int:
        """Physics steps in the run."""
        return max(1, int(round(self.duration_s / self.timestep_s)))

    @property
    def control_every(self) -> int:
        """Physics steps per control period."""
        return int(round(1.0 / (self.controller.rate_hz * self.timestep_s)))

    @property
    def log_every(self) -> int:
        """Physics steps per logged sample."""
        return int(round(1.0 / (self.output.log_rate_hz * self.timestep_s)))

    def replace(self, **changes) -> "Scenario":
        """A copy with top-level fields replaced (no re-validation)."""
        return dataclasses.replace(self, **changes)
