"""Guidance and control for whole missions of the finless vectored-thrust AUV (issue 6).

The vehicle has no fins: its one ducted screw is pointed by the spherical wrist, so
every manoeuvre comes from the thrust direction (pan ``delta_r``, tilt ``delta_d``,
paper eq. 3.5, :func:`auv_mj.base.frames.orientation`) and the screw speed. This package turns
a mission into those commands, once per control period::

    Measurement -> mission.reference() -> heading_d (+ rate), depth_d, speed_d
      -> HeadingAutopilot -> delta_r   (PID on heading, turn-rate clip, rate f.-fwd)
      -> DepthAutopilot   -> pitch_d -> delta_d   (PD on pitch; heave law when slow)
      -> SpeedController  -> screw_rpm (self-propulsion table + PI on surge)
      -> ThrustAllocator  -> (delta_r, delta_d) roll-compensated, in the wrist's
                             cone, rate limited; saturation flags

:class:`Guidance` chains them and returns a :class:`ControlCommand`. Roll is left to
the trim controller (:mod:`auv_mj.control.trim`); ``duct_spin_rpm`` is passed through.

Missions (each has ``reference(m, dt) -> Reference``):

* :class:`WaypointMission`: 3-D waypoints followed by the :class:`LineOfSight` law
  (Fossen, *Handbook of Marine Craft Hydrodynamics and Motion Control*, 2nd ed., 2021,
  ch. 12: lookahead-based LOS, optional integral LOS), with the crab angle of a
  current taken out of the heading (:data:`CRAB_MODES`) and the turn rate fed
  forward (the LOS course rate plus the path curvature that the waypoints carry).
  Generator: :func:`lawnmower`, with arc turns.
* :class:`StepMission`: timed heading and depth set-points at constant speed
  (:func:`depth_steps`, :func:`heading_steps`).
* :class:`StationKeeping`: hold a point with the screw slowed down, nose into the water
  velocity needed (a finless vehicle holds only against a current).

What the free vehicle taught the design (default vehicle, 1 m/s,
``benchmarks/guidance_steps.py``):

* Signs (``tests/test_guidance.py`` checks them; the thrust acts at the stern, about
  1.16 m behind the hull origin): ``delta_d > 0`` tilts the thrust towards hull +z,
  pushes the stern up, pitches the nose down (q > 0 about hull +y) and descends;
  ``delta_r > 0`` tilts it towards hull +y, pushes the stern left and turns right
  (r < 0 about hull +z).
* The heading and pitch rates answer a sinusoidal thrust angle with a gain that
  stops falling above about 1 Hz (0.21 rad/s per rad at 1 Hz, 0.17 at 2 Hz, 0.13 to
  0.31 at 4 Hz, phase within 40 deg of the low-frequency sign up to 2 Hz), as the
  reaction of the swung duct would. With 3 s of rate damping the loop then
  limit-cycles at 1 to 1.5 Hz against the rate limit after a large manoeuvre, unless
  the damped rates are low-passed: ``rate_filter_s`` = 0.2 s removes it for control
  periods of 10 to 100 ms.
* The depth effect of the tilt reverses below about 0.4 m/s (the direct push of the
  tilted thrust beats the pitch it gets against the righting moment), hence the
  speed-blended heave law of :class:`DepthAutopilot`.
* Pitch authority is limited by the righting moment W BG sin(theta): at 1 m/s a
  20 deg pitch demand gets about 17 deg.

Conventions (as the scenarios, :mod:`auv_mj.run.schema`): world z up, depth = -z (m); heading psi is the
yaw about world z from world +x, positive counter-clockwise seen from above; pitch theta
positive nose up; roll phi positive starboard side down; hull rates (p, q, r) in the
hull frame FLU (x forward, y left, z up). Angles in rad inside, rpm for the screw.

Everything here is pure Python and numpy; the controllers never touch MuJoCo. They
see the vehicle through :class:`Measurement` (read from the plant by
:class:`auv_mj.run.flight.SimProbe`) and answer with a :class:`ControlCommand`;
:func:`auv_mj.run.flight.fly` flies them on the simulator.

Modules (everything is re-exported here, ``from auv_mj.control import guidance``):

* ``types``: :class:`Measurement`, :class:`Reference`, :class:`ControlCommand`,
  :class:`Waypoint` (angles wrap with :func:`auv_mj.base.frames.wrap`, rpm convert with
  :data:`auv_mj.base.units.RPM`).
* ``los``: :class:`LOSParams`, :class:`PathState`, :func:`segment_errors`, :func:`arc_errors`,
  :class:`LineOfSight`.
* ``autopilots``: :class:`AutopilotGains`, :class:`HeadingAutopilot`,
  :class:`DepthAutopilot`, :class:`SpeedTable`, :class:`SpeedController`.
* ``allocation``: :func:`thrust_tilt`, :func:`cone_limit`, :func:`servo_rate_limit`,
  :class:`Allocation`, :class:`ThrustAllocator`.
* ``missions``: :class:`Mission`, :data:`CRAB_MODES`, :class:`WaypointMission`,
  :class:`StepMission`, :class:`StationKeeping`, :func:`lawnmower`,
  :func:`depth_steps`, :func:`heading_steps`.
* ``channels``: :class:`Guidance`, :class:`GuidedChannels` (the command channels of
  :mod:`auv_mj.control.commands`).
* ``analysis``: :class:`StepResponse`, :func:`step_response`, :func:`step_metrics`,
  :func:`energy`, :func:`rms`, :class:`MissionLog`.

Imports between the modules point one way: each imports only from modules listed
before it above (``types`` first, ``analysis`` last).
"""

from __future__ import annotations

from auv_mj.control.guidance.allocation import (
    Allocation,
    ThrustAllocator,
    cone_limit,
    servo_rate_limit,
    thrust_tilt,
)
from auv_mj.control.guidance.analysis import (
    MissionLog,
    StepResponse,
    energy,
    rms,
    step_metrics,
    step_response,
)
from auv_mj.control.guidance.autopilots import (
    AutopilotGains,
    DepthAutopilot,
    HeadingAutopilot,
    SpeedController,
    SpeedTable,
)
from auv_mj.control.guidance.channels import Guidance, GuidedChannels
from auv_mj.control.guidance.los import (
    LineOfSight,
    LOSParams,
    PathState,
    arc_errors,
    segment_errors,
)
from auv_mj.control.guidance.missions import (
    CRAB_MODES,
    Mission,
    StationKeeping,
    StepMission,
    WaypointMission,
    depth_steps,
    heading_steps,
    lawnmower,
)
from auv_mj.control.guidance.types import (
    ControlCommand,
    Measurement,
    Reference,
    Waypoint,
)

__all__ = [
    "Measurement",
    "Reference",
    "ControlCommand",
    "Waypoint",
    "LOSParams",
    "PathState",
    "arc_errors",
    "segment_errors",
    "LineOfSight",
    "AutopilotGains",
    "HeadingAutopilot",
    "DepthAutopilot",
    "SpeedTable",
    "SpeedController",
    "Allocation",
    "ThrustAllocator",
    "cone_limit",
    "thrust_tilt",
    "servo_rate_limit",
    "Mission",
    "WaypointMission",
    "CRAB_MODES",
    "StepMission",
    "StationKeeping",
    "lawnmower",
    "depth_steps",
    "heading_steps",
    "Guidance",
    "GuidedChannels",
    "StepResponse",
    "step_response",
    "step_metrics",
    "energy",
    "rms",
    "MissionLog",
]
