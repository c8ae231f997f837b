"""Guidance and control for whole missions of the finless vectored-thrust AUV (issue 6).

The vehicle has no fins: its one ducted screw is pointed by the spherical wrist, so
every manoeuvre comes from the thrust direction (pan ``delta_r``, tilt ``delta_d``,
paper eq. 3.5, :func:`auv_mj.wrist.orientation`) and the screw speed. This module turns
a mission into those commands, once per control period::

    Measurement -> mission.reference() -> heading_d (+ rate), depth_d, speed_d
      -> HeadingAutopilot -> delta_r   (PID on heading, turn-rate clip, rate f.-fwd)
      -> DepthAutopilot   -> pitch_d -> delta_d   (PD on pitch; heave law when slow)
      -> SpeedController  -> screw_rpm (self-propulsion table + PI on surge)
      -> ThrustAllocator  -> (delta_r, delta_d) roll-compensated, in the wrist's
                             cone, rate limited; saturation flags

:class:`Guidance` chains them and returns a :class:`ControlCommand`. Roll is left to
the trim controller (:mod:`auv_mj.trim`); ``duct_spin_rpm`` is passed through.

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

Conventions (as :mod:`auv_mj.scenario`): world z up, depth = -z (m); heading psi is the
yaw about world z from world +x, positive counter-clockwise seen from above; pitch theta
positive nose up; roll phi positive starboard side down; hull rates (p, q, r) in the
hull frame FLU (x forward, y left, z up). Angles in rad inside, rpm for the screw.

Everything here except :class:`SimProbe` and :func:`fly` is pure Python and numpy; the
controller classes never touch MuJoCo. :class:`SimProbe` reads a :class:`Measurement`
from an :class:`auv_mj.sim.Simulator`; :func:`fly` is the closed-loop harness of the
tests and benchmarks (inverse kinematics of the commanded thrust angles held by the
stand-in joint PD :class:`auv_mj.bench.JointPD`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, fields

import numpy as np

__all__ = [
    "RPM",
    "wrap",
    "Measurement",
    "Reference",
    "ControlCommand",
    "Waypoint",
    "LOSParams",
    "PathState",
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
    "CHANNELS",
    "GuidedChannels",
    "StepResponse",
    "step_response",
    "step_metrics",
    "energy",
    "rms",
    "MissionLog",
    "SimProbe",
    "fly",
]

RPM = 2.0 * math.pi / 60.0
"""rad/s per rpm."""

_TWO_PI = 2.0 * math.pi


def wrap(a: float) -> float:
    """Wrap an angle (rad) to [-pi, pi)."""
    return (a + math.pi) % _TWO_PI - math.pi


def _clip(x: float, lo: float, hi: float) -> float:
    return lo if x < lo else hi if x > hi else x


# --------------------------------------------------------------------------------------
# Signals
# --------------------------------------------------------------------------------------
@dataclass(frozen=True, slots=True)
class Measurement:
    """What the guidance reads each control period (the navigation solution).

    Attributes:
        t: time (s).
        x, y: world position of the hull origin (m).
        depth: depth of the hull origin (m, positive down).
        roll, pitch, heading: hull attitude (rad; module conventions).
        p, q, r: hull angular velocity in the hull frame FLU (rad/s).
        u: surge speed through the water (m/s).
        vx, vy: horizontal world velocity over ground (m/s).
        depth_rate: d(depth)/dt (m/s, positive descending).
        rel_vx, rel_vy: horizontal world velocity through the water (m/s): over ground
            minus the current (a DVL's water track). In still water, equal to vx, vy.
    """

    t: float
    x: float
    y: float
    depth: float
    roll: float
    pitch: float
    heading: float
    p: float
    q: float
    r: float
    u: float
    vx: float = 0.0
    vy: float = 0.0
    depth_rate: float = 0.0
    rel_vx: float | None = None
    rel_vy: float | None = None

    @property
    def pitch_rate(self) -> float:
        """d(pitch)/dt (rad/s, nose up positive): -(q cos phi - r sin phi)."""
        return -(self.q * math.cos(self.roll) - self.r * math.sin(self.roll))

    @property
    def heading_rate(self) -> float:
        """d(heading)/dt (rad/s): (r cos phi + q sin phi) / cos theta."""
        c = max(math.cos(self.pitch), 1e-3)
        return (self.r * math.cos(self.roll) + self.q * math.sin(self.roll)) / c

    @property
    def course(self) -> float:
        """Course over ground (rad), atan2(vy, vx)."""
        return math.atan2(self.vy, self.vx)

    @property
    def ground_speed(self) -> float:
        """Horizontal speed over ground (m/s)."""
        return math.hypot(self.vx, self.vy)

    def water_velocity(self) -> tuple[float, float]:
        """Horizontal world velocity through the water (m/s); over ground if unknown."""
        if self.rel_vx is None or self.rel_vy is None:
            return self.vx, self.vy
        return self.rel_vx, self.rel_vy


@dataclass(frozen=True, slots=True)
class Reference:
    """A mission's set-points for one control period.

    Attributes:
        heading: desired heading (rad).
        heading_rate: its rate (rad/s), fed forward to the heading loop (0: none).
        depth: desired depth (m).
        speed: desired surge speed through the water (m/s).
        course: desired course over ground (rad; nan when the mission has none).
        cross_track: signed cross-track error (m, positive left of the track; nan
            when the mission has no path).
        along_track: distance along the current segment (m; nan without a path).
        segment: index of the segment followed (-1 without a path).
        survey: that segment is a survey segment (not a turn or transit).
        done: the mission is complete.
    """

    heading: float
    depth: float
    speed: float
    heading_rate: float = 0.0
    course: float = math.nan
    cross_track: float = math.nan
    along_track: float = math.nan
    segment: int = -1
    survey: bool = False
    done: bool = False


@dataclass(frozen=True, slots=True)
class ControlCommand:
    """The guidance output for one control period, and its internals.

    Attributes:
        delta_r, delta_d: thrust pan and tilt (rad), inside the wrist's cone and the
            rate limit.
        screw_rpm: screw speed command (rpm).
        duct_spin_rpm: duct spin rate (rpm), passed through for the trim control.
        saturated: cone_limited or rate_limited.
        cone_limited: the tilt was limited to the wrist's cone.
        rate_limited: a thrust-angle rate was limited.
        speed_limited: the screw command hit its bounds.
        pitch_d: the depth autopilot's pitch demand (rad).
        reference: the mission's set-points.
    """

    delta_r: float
    delta_d: float
    screw_rpm: float
    duct_spin_rpm: float
    saturated: bool
    cone_limited: bool
    rate_limited: bool
    speed_limited: bool
    pitch_d: float
    reference: Reference


# --------------------------------------------------------------------------------------
# Line-of-sight path following
# --------------------------------------------------------------------------------------
@dataclass(frozen=True, slots=True)
class Waypoint:
    """A 3-D waypoint and the segment that ends at it.

    Attributes:
        x, y: world position (m).
        depth: depth (m).
        speed: speed through the water on the segment (m/s; None: the default).
        survey: the segment is a survey segment (True) or a transit or turn (False),
            for the metrics.
        curvature: curvature (1/m, positive turning left) of the path the segment
            approximates as a chord (1/R on a turn of radius R; 0 on a straight);
            it feeds the turn rate forward (:class:`WaypointMission`).
    """

    x: float
    y: float
    depth: float
    speed: float | None = None
    survey: bool = True
    curvature: float = 0.0


@dataclass(frozen=True, slots=True)
class LOSParams:
    """Parameters of :class:`LineOfSight`.

    Attributes:
        lookahead: lookahead distance Delta (m), along the track ahead of the
            vehicle's projection. Larger: gentler, slower convergence.
        acceptance_radius: switch to the next segment within this distance of the
            segment's end waypoint (m).
        switch_on_pass: also switch once the along-track distance passes the
            segment's length (catches a missed acceptance circle).
        integral_gain: kappa (-) of the integral LOS (ILOS), which removes the
            steady cross-track error of a current; 0 = plain LOS.
        max_integral: bound on the ILOS state (m).
        default_speed: speed (m/s) of the segments whose waypoint gives none.
    """

    lookahead: float = 3.0
    acceptance_radius: float = 1.0
    switch_on_pass: bool = True
    integral_gain: float = 0.0
    max_integral: float = 20.0
    default_speed: float = 1.0

    def __post_init__(self) -> None:
        if not self.lookahead > 0.0:
            raise ValueError(f"lookahead = {self.lookahead!r}: expected > 0")
        if not self.acceptance_radius >= 0.0:
            raise ValueError(
                f"acceptance_radius = {self.acceptance_radius!r}: expected >= 0")
        if not self.integral_gain >= 0.0:
            raise ValueError(f"integral_gain = {self.integral_gain!r}: expected >= 0")
        if not self.max_integral >= 0.0:
            raise ValueError(f"max_integral = {self.max_integral!r}: expected >= 0")
        if not self.default_speed >= 0.0:
            raise ValueError(f"default_speed = {self.default_speed!r}: expected >= 0")


@dataclass(frozen=True, slots=True)
class PathState:
    """The LOS law's output for one period.

    Attributes:
        course: desired course over ground chi_d (rad).
        course_rate: d(chi_d)/dt along the vehicle's motion within the segment
            (rad/s): -Delta dy_e/dt / (Delta^2 + (y_e + kappa y_int)^2), with
            dy_e/dt from the velocity over ground (0 without one).
        path_angle: the segment's direction pi_p (rad).
        cross_track: y_e (m), positive when the vehicle is left of the track (seen
            along the track; counter-clockwise side).
        along_track: x_e (m), distance along the segment from its start.
        segment_length: L (m).
        segment: index k of the segment (from waypoint k to k + 1).
        depth: desired depth, interpolated along the segment (m).
        speed: desired speed on the segment (m/s).
        survey: the segment is a survey segment (its end waypoint's flag).
        curvature: the segment's curvature (1/m; its end waypoint's).
        done: the last waypoint has been reached (the law keeps following the
            extension of the last segment).
        integral: the ILOS state (m).
    """

    course: float
    course_rate: float
    path_angle: float
    cross_track: float
    along_track: float
    segment_length: float
    segment: int
    depth: float
    speed: float
    survey: bool
    curvature: float
    done: bool
    integral: float


def segment_errors(x0: float, y0: float, x1: float, y1: float,
                   x: float, y: float) -> tuple[float, float, float]:
    """Along-track distance, cross-track error and path angle of (x, y) on a segment.

    With the path angle pi_p = atan2(y1 - y0, x1 - x0) (Fossen 2021, ch. 12)::

        x_e =  (x - x0) cos pi_p + (y - y0) sin pi_p
        y_e = -(x - x0) sin pi_p + (y - y0) cos pi_p

    Returns:
        (x_e, y_e, pi_p): along-track (m), cross-track (m, positive left of the
        track) and the path angle (rad).
    """
    pi_p = math.atan2(y1 - y0, x1 - x0)
    c, s = math.cos(pi_p), math.sin(pi_p)
    dx, dy = x - x0, y - y0
    return dx * c + dy * s, -dx * s + dy * c, pi_p


class LineOfSight:
    """Lookahead-based LOS over 3-D waypoints, with an optional integral term.

    Desired course, lookahead-based LOS with the integral LOS of Fossen 2021, ch. 12::

        chi_d = pi_p - atan((y_e + kappa y_int) / Delta)
        d/dt y_int = Delta y_e / (Delta^2 + (y_e + kappa y_int)^2)

    (kappa = 0: proportional LOS.) The integral's rate falls off with the error, so
    it winds up slowly while the vehicle converges from far away. The desired depth is
    interpolated linearly along the segment, clamped to its ends.

    Args:
        waypoints: at least two waypoints (a start and an end); tuples
            ``(x, y, depth[, speed, survey, curvature])`` are accepted. A waypoint at
            the same x, y as the one before is dropped (a segment needs a horizontal
            direction; change depth along a segment instead).
        params: the law's parameters.

    Raises:
        ValueError: fewer than two distinct waypoints.
    """

    def __init__(self, waypoints: Sequence[Waypoint], params: LOSParams | None = None):
        pts: list[Waypoint] = []
        for w in waypoints:
            if not isinstance(w, Waypoint):
                w = Waypoint(*w)
            if pts and math.hypot(w.x - pts[-1].x, w.y - pts[-1].y) < 1e-9:
                continue
            pts.append(w)
        if len(pts) < 2:
            raise ValueError("LineOfSight: expected at least two distinct waypoints")
        self.waypoints: tuple[Waypoint, ...] = tuple(pts)
        self.params = params or LOSParams()
        self.reset()

    def reset(self, segment: int = 0) -> None:
        """Start again on ``segment`` with a zero integral."""
        self.segment = int(segment)
        self.integral = 0.0
        self.done = False

    @property
    def segments(self) -> int:
        """Number of segments."""
        return len(self.waypoints) - 1

    def _speed(self, k: int) -> float:
        s = self.waypoints[k + 1].speed
        return self.params.default_speed if s is None else float(s)

    def _reached(self, k: int, x: float, y: float) -> bool:
        a, b = self.waypoints[k], self.waypoints[k + 1]
        if math.hypot(b.x - x, b.y - y) <= self.params.acceptance_radius:
            return True
        if self.params.switch_on_pass:
            xe, _, _ = segment_errors(a.x, a.y, b.x, b.y, x, y)
            return xe >= math.hypot(b.x - a.x, b.y - a.y)
        return False

    def update(self, x: float, y: float, dt: float = 0.0, vx: float = 0.0,
               vy: float = 0.0) -> PathState:
        """Advance the waypoint switching and return the LOS output at (x, y).

        Args:
            x, y: the vehicle's world position (m).
            dt: time since the last call (s), for the integral (0: no update).
            vx, vy: the velocity over ground (m/s), for the course rate.
        """
        P = self.params
        while not self.done and self._reached(self.segment, x, y):
            if self.segment < self.segments - 1:
                self.segment += 1
                self.integral = 0.0
            else:
                self.done = True
        k = self.segment
        a, b = self.waypoints[k], self.waypoints[k + 1]
        xe, ye, pi_p = segment_errors(a.x, a.y, b.x, b.y, x, y)
        L = math.hypot(b.x - a.x, b.y - a.y)
        kappa = P.integral_gain
        D = P.lookahead
        if kappa > 0.0 and dt > 0.0:
            e = ye + kappa * self.integral
            self.integral += dt * D * ye / (D * D + e * e)
            self.integral = _clip(self.integral, -P.max_integral, P.max_integral)
        e = ye + kappa * self.integral
        chi = wrap(pi_p - math.atan(e / D))
        ye_rate = -vx * math.sin(pi_p) + vy * math.cos(pi_p)
        chi_rate = -D * ye_rate / (D * D + e * e)
        frac = _clip(xe / L, 0.0, 1.0)
        depth = a.depth + frac * (b.depth - a.depth)
        return PathState(
            course=chi, course_rate=chi_rate, path_angle=pi_p, cross_track=ye,
            along_track=xe,
            segment_length=L, segment=k, depth=depth, speed=self._speed(k),
            survey=bool(b.survey), curvature=float(b.curvature), done=self.done,
            integral=self.integral,
        )


# --------------------------------------------------------------------------------------
# Autopilots
# --------------------------------------------------------------------------------------
@dataclass(frozen=True, slots=True)
class AutopilotGains:
    """Gains of the heading, depth, pitch and speed loops.

    The angle gains are dimensionless ratios of thrust angle to attitude (rad/rad);
    the controllers were tuned on the default vehicle at 1 m/s
    (``benchmarks/guidance_steps.py``). The thrust's moment and the hull's
    hydrodynamic moments both grow with the speed squared, so the ratios carry over
    to other speeds above about 0.5 m/s, with the closed loop's time scale going as
    1/speed; below it the righting moment (pitch) and the direct push of the thrust
    take over (:class:`DepthAutopilot`).

    Heading (``delta_r = kp e_c + kd (dpsi/dt - r_d) - ff r_d + ki int e``,
    e = wrap(psi - psi_d), r_d the reference's heading rate (fed forward),
    e_c = e clipped to +/- (kd / kp) max_turn_rate, so that a large error asks for a
    turn at ``max_turn_rate`` instead of holding the wrist at its cone with no damping
    left; a positive delta_r turns right, i.e. lowers the heading):
        heading_kp: rad of delta_r per rad of heading error.
        heading_kd: rad of delta_r per rad/s of heading rate (s).
        max_turn_rate_deg_s: the turn rate asked for by a large heading error
            (deg/s); 0 or inf: no clip. Also bounds the fed-forward rate r_d. From
            1 m/s at a fixed 346 rpm the default vehicle turns steadily at 6.5 deg/s
            with 10 deg of pan (speed falling to 0.87 m/s) and 9.9 deg/s with 20 deg
            (0.69 m/s); with the speed loop and the whole cone it peaks at 23 deg/s
            (``benchmarks/guidance_steps.py``, tight turn).
        heading_ff: rad of delta_r per rad/s of desired heading rate (s): the pan
            that holds a steady turn (about 1.5 s: 10 deg for 6.5 deg/s).
        heading_ki: rad of delta_r per rad s of integrated error (1/s).
        heading_max_integral_deg: bound on ki int e (deg of delta_r).
    Depth (``pitch_d = -clip(kp e_z + ki int e_z - kd ddepth/dt, +/- max_pitch)``,
    e_z = depth_d - depth; a nose-down pitch descends):
        depth_kp: rad of pitch per m.
        depth_ki: rad of pitch per m s (1/(m s)).
        depth_kd: rad of pitch per m/s of depth rate (s/m).
        depth_max_integral_deg: bound on ki int e_z (deg of pitch).
        max_pitch_deg: bound on the pitch demand (deg).
    Pitch (``delta_d = kp (theta - theta_d) + kd dtheta/dt``; a positive delta_d
    pitches the nose down):
        pitch_kp: rad of delta_d per rad of pitch error.
        pitch_kd: rad of delta_d per rad/s of pitch rate (s).
    Low-speed depth (:class:`DepthAutopilot`; ``delta_d = -heave_kp e_z + heave_kd
    ddepth/dt`` below ``heave_speed_m_s``, blended linearly into the pitch law up to
    ``pitch_speed_m_s``):
        heave_kp: rad of delta_d per m of depth error.
        heave_kd: rad of delta_d per m/s of depth rate (s/m).
        heave_speed_m_s, pitch_speed_m_s: the blend's speeds (m/s).
    Rates:
        rate_filter_s: time constant (s) of a first-order low-pass on the heading,
            pitch and depth rates and the reference's heading rate before the loops
            use them (:class:`Guidance`); 0: none.
    Speed (``rpm = table(u_d) + kp (u_d - u) + ki int (u_d - u)``):
        speed_kp: rpm per m/s of surge error.
        speed_ki: rpm per m of integrated surge error (rpm/(m/s)/s).
        min_rpm, max_rpm: bounds of the screw command (rpm).
    """

    heading_kp: float = 3.0
    heading_kd: float = 3.0
    heading_ki: float = 0.0
    heading_max_integral_deg: float = 10.0
    max_turn_rate_deg_s: float = 15.0
    heading_ff: float = 1.5
    rate_filter_s: float = 0.2
    depth_kp: float = 0.3
    depth_ki: float = 0.0
    depth_kd: float = 0.0
    depth_max_integral_deg: float = 10.0
    max_pitch_deg: float = 20.0
    pitch_kp: float = 3.0
    pitch_kd: float = 3.0
    heave_kp: float = 1.0
    heave_kd: float = 5.0
    heave_speed_m_s: float = 0.3
    pitch_speed_m_s: float = 0.5
    speed_kp: float = 150.0
    speed_ki: float = 20.0
    min_rpm: float = 0.0
    max_rpm: float = 1500.0

    def __post_init__(self) -> None:
        for f in fields(self):
            v = getattr(self, f.name)
            if not isinstance(v, (int, float)) or math.isnan(v) or (
                    math.isinf(v) and f.name != "max_turn_rate_deg_s"):
                raise ValueError(f"{f.name} = {v!r}: expected a finite number")
            if f.name != "min_rpm" and not v >= 0.0:
                raise ValueError(f"{f.name} = {v!r}: expected >= 0")
        if not self.max_rpm > self.min_rpm:
            raise ValueError(f"max_rpm = {self.max_rpm!r}: expected > min_rpm")
        if not self.pitch_speed_m_s > self.heave_speed_m_s:
            raise ValueError(f"pitch_speed_m_s = {self.pitch_speed_m_s!r}: expected >"
                             f" heave_speed_m_s = {self.heave_speed_m_s!r}")
        if not 0.0 < self.max_pitch_deg < 90.0:
            raise ValueError(
                f"max_pitch_deg = {self.max_pitch_deg!r}: expected in (0, 90)")


class HeadingAutopilot:
    """Heading -> thrust pan: PID with the heading rate as the derivative.

    ``delta_r = kp e_c + kd (dpsi/dt - r_d) - ff r_d + ki int e`` with
    e = wrap(psi - psi_d), e_c its clip to a turn-rate demand and r_d the desired
    heading rate (:class:`AutopilotGains`). The integral stops while the allocation
    is saturated (conditional integration).
    """

    def __init__(self, gains: AutopilotGains):
        self.gains = gains
        self.reset()

    def reset(self) -> None:
        self.integral = 0.0  # rad s

    def update(self, heading_d: float, heading: float, heading_rate: float,
               dt: float, *, heading_rate_d: float = 0.0,
               hold_integral: bool = False) -> float:
        """Return the pan demand delta_r (rad, before the allocation's limits).

        Args:
            heading_d, heading: desired and measured heading (rad).
            heading_rate: measured heading rate (rad/s).
            dt: control period (s).
            heading_rate_d: desired heading rate (rad/s), fed forward; clipped to
                the max turn rate.
            hold_integral: freeze the integral (allocation saturated).
        """
        g = self.gains
        e = wrap(heading - heading_d)
        if g.heading_ki > 0.0 and not hold_integral:
            lim = math.radians(g.heading_max_integral_deg) / g.heading_ki
            self.integral = _clip(self.integral + e * dt, -lim, lim)
        ep = e
        if g.heading_kp > 0.0 and 0.0 < g.max_turn_rate_deg_s < math.inf:
            lim = g.heading_kd / g.heading_kp * math.radians(g.max_turn_rate_deg_s)
            ep = _clip(e, -lim, lim)
        rd = heading_rate_d
        if 0.0 < g.max_turn_rate_deg_s < math.inf:
            lim = math.radians(g.max_turn_rate_deg_s)
            rd = _clip(rd, -lim, lim)
        return (g.heading_kp * ep + g.heading_kd * (heading_rate - rd)
                - g.heading_ff * rd + g.heading_ki * self.integral)


class DepthAutopilot:
    """Depth -> pitch demand (saturated) -> thrust tilt (PD on pitch, rate damping).

    Below a speed the tilt's effect on the depth reverses. The thrust tilted by dd
    at the stern both pitches the hull (a moment T l sin dd, growing with the speed
    squared like the hull's Munk moment, against the constant righting moment
    W BG sin theta) and pushes the stern up or down directly (T sin dd). At speed the
    pitch, and so the climb or descent U sin theta, wins; slowly, the pitch it gets
    is small and the direct push wins, with the opposite sign: on the default
    vehicle a steady dd = +20 deg descends at 0.060 m/s at 0.53 m/s, climbs at
    0.007 m/s at 0.36 m/s and at 0.018 m/s at 0.18 m/s (``tests/test_guidance.py``
    checks the reversal). So the law is blended on the surge speed u between the
    pitch law above ``pitch_speed_m_s`` and a direct heave law below
    ``heave_speed_m_s``: ``dd = -(heave_kp e_z) + heave_kd ddepth/dt`` (a positive
    dd pushes up).
    """

    def __init__(self, gains: AutopilotGains):
        self.gains = gains
        self.reset()

    def reset(self) -> None:
        self.integral = 0.0  # m s
        self.pitch_d = 0.0

    def update(self, depth_d: float, depth: float, depth_rate: float, pitch: float,
               pitch_rate: float, dt: float, *, speed: float = math.inf,
               hold_integral: bool = False) -> float:
        """Return the tilt demand delta_d (rad, before the allocation's limits); the
        pitch demand is left in :attr:`pitch_d` (rad).

        Args:
            depth_d, depth: desired and measured depth (m).
            depth_rate: d(depth)/dt (m/s, positive descending).
            pitch, pitch_rate: pitch (rad, nose up) and its rate (rad/s).
            dt: control period (s).
            speed: surge speed through the water (m/s), for the low-speed blend.
            hold_integral: freeze the integral (allocation saturated).
        """
        g = self.gains
        e = depth_d - depth
        max_pitch = math.radians(g.max_pitch_deg)
        lo, hi = g.heave_speed_m_s, g.pitch_speed_m_s
        w = 1.0 if speed >= hi else 0.0 if speed <= lo else (speed - lo) / (hi - lo)
        demand = g.depth_kp * e + g.depth_ki * self.integral - g.depth_kd * depth_rate
        if (g.depth_ki > 0.0 and not hold_integral and abs(demand) < max_pitch
                and w > 0.0):
            lim = math.radians(g.depth_max_integral_deg) / g.depth_ki
            self.integral = _clip(self.integral + e * dt, -lim, lim)
        self.pitch_d = -_clip(demand, -max_pitch, max_pitch) * w
        dd = g.pitch_kp * (pitch - self.pitch_d) + g.pitch_kd * pitch_rate
        if w < 1.0:
            heave = -g.heave_kp * e + g.heave_kd * depth_rate
            dd = w * dd + (1.0 - w) * heave
        return dd


class SpeedTable:
    """Feed-forward screw speed for a steady surge speed: linear interpolation in a
    table of (speed m/s, rpm), extrapolated proportionally beyond its last point.

    Args:
        speeds: increasing surge speeds (m/s), starting at or above 0.
        rpms: the screw speeds (rpm) that hold them.
    """

    def __init__(self, speeds: Sequence[float], rpms: Sequence[float]):
        s = np.asarray(speeds, dtype=float)
        r = np.asarray(rpms, dtype=float)
        if s.ndim != 1 or s.shape != r.shape or len(s) < 1:
            raise ValueError("SpeedTable: speeds and rpms must be 1-D of equal length")
        if np.any(np.diff(s) <= 0.0) or s[0] < 0.0:
            raise ValueError("SpeedTable: speeds must increase from >= 0")
        if s[0] > 0.0:
            s, r = np.concatenate([[0.0], s]), np.concatenate([[0.0], r])
        self.speeds, self.rpms = s, r

    @classmethod
    def linear(cls, rpm_per_m_s: float = 356.0) -> "SpeedTable":
        """rpm = rpm_per_m_s * u. Thrust and drag are both nearly quadratic in the
        speed: the default vehicle's table gives 356 rpm per m/s at 1 m/s and 346 at
        2.89 m/s (the drag coefficient falls with the Reynolds number)."""
        return cls([0.0, 1.0], [0.0, rpm_per_m_s])

    @classmethod
    def from_params(cls, params=None,
                    speeds: Sequence[float] | None = None) -> "SpeedTable":
        """Self-propulsion table of a vehicle: for each speed u, the screw speed at
        which the delivered thrust (1 - t) T(n, (1 - w) u) equals the hull's axial
        drag (Hoerner) plus the duct's skin drag, as ``tests/test_straight_run.py``
        solves it (the free run at 1000 rpm settles within 1 % of it).

        Args:
            params: vehicle parameters (default vehicle when None).
            speeds: table speeds (m/s); 0.1 to 3 m/s when None.
        """
        from auv_mj import hydro
        from auv_mj.hydrodynamics import PlantCoefficients
        from auv_mj.params import default_params

        p = params or default_params()
        c = PlantCoefficients.from_params(p)
        if speeds is None:
            speeds = [0.1, 0.25, 0.5, 0.75, 1.0, 1.25, 1.5, 2.0, 2.5, 3.0]
        sp = np.asarray(speeds, dtype=float)
        t = p.screw.thrust_deduction

        def surplus(n_rev: float, u: float) -> float:
            T, _ = c.screw.thrust_torque(n_rev, c.screw.advance_speed(u), c.rho)
            cd = hydro.hoerner_axial_cd(c.length, c.diameter, u, c.nu_water)
            drag = 0.5 * c.rho * cd * c.frontal_area * u * u + c.duct_drag_k * u * u
            return (1.0 - t) * T - drag

        rpms = []
        for u in sp:
            lo, hi = 1e-6, 2.0 * p.drive.max_speed_rpm / 60.0
            for _ in range(80):  # bisection on n (rev/s); the surplus grows with n
                mid = 0.5 * (lo + hi)
                if surplus(mid, float(u)) > 0.0:
                    hi = mid
                else:
                    lo = mid
            rpms.append(0.5 * (lo + hi) * 60.0)
        return cls(sp, rpms)

    def rpm(self, u: float) -> float:
        """Feed-forward screw speed (rpm) for the surge speed u (m/s); 0 for u <= 0."""
        if u <= 0.0:
            return 0.0
        s, r = self.speeds, self.rpms
        if u >= s[-1]:
            return float(r[-1] * u / s[-1]) if s[-1] > 0.0 else float(r[-1])
        return float(np.interp(u, s, r))


class SpeedController:
    """Surge speed -> screw rpm: the feed-forward table plus a PI on the surge speed,
    bounded to [min_rpm, max_rpm] with conditional integration."""

    def __init__(self, gains: AutopilotGains, table: SpeedTable | None = None):
        self.gains = gains
        self.table = table or SpeedTable.linear()
        self.saturated = False
        self.reset()

    def reset(self) -> None:
        self.integral = 0.0  # m

    def update(self, speed_d: float, u: float, dt: float) -> float:
        """Return the screw command (rpm)."""
        g = self.gains
        e = speed_d - u
        ff = self.table.rpm(speed_d)
        raw = ff + g.speed_kp * e + g.speed_ki * self.integral
        rpm = _clip(raw, g.min_rpm, g.max_rpm)
        self.saturated = rpm != raw
        if g.speed_ki > 0.0 and (not self.saturated or (raw > rpm) != (e > 0.0)):
            self.integral += e * dt
        return rpm


# --------------------------------------------------------------------------------------
# Allocation
# --------------------------------------------------------------------------------------
def thrust_tilt(delta_r: float, delta_d: float) -> float:
    """Tilt (rad) of the thrust direction d_b = [cos dd cos dr, cos dd sin dr, sin dd]
    (paper eq. 3.5) from the hull axis: acos(cos dd cos dr)."""
    cd = math.cos(delta_d)
    return math.atan2(math.hypot(cd * math.sin(delta_r), math.sin(delta_d)),
                      cd * math.cos(delta_r))


def cone_limit(delta_r: float, delta_d: float,
               max_tilt: float) -> tuple[float, float, bool]:
    """Limit the thrust's tilt acos(cos dd cos dr) to ``max_tilt``, scaling both angles.

    A demand beyond the cone is scaled, ``(k dr, k dd)`` with 0 < k < 1, to the
    largest k whose tilt is ``max_tilt`` (bisection; the tilt grows monotonically
    along the ray while both angles are below 90 deg), so that the ratio of pan to
    tilt, the direction of the demand, is kept. A demand with an angle beyond
    +/-90 deg (a large autopilot error times its gain) is first scaled back along
    the same ray, so it never wraps to the opposite side.

    Returns:
        (delta_r, delta_d, limited).
    """
    big = max(abs(delta_r), abs(delta_d))
    if big >= 0.5 * math.pi:
        k = 0.5 * math.pi * (1.0 - 1e-9) / big
        delta_r, delta_d = k * delta_r, k * delta_d
        pre = True
    else:
        pre = False
    if thrust_tilt(delta_r, delta_d) <= max_tilt:
        return delta_r, delta_d, pre
    target = max_tilt * (1.0 - 1e-12)  # strictly inside, whatever the rounding
    lo, hi = 0.0, 1.0
    for _ in range(50):
        mid = 0.5 * (lo + hi)
        if thrust_tilt(mid * delta_r, mid * delta_d) <= target:
            lo = mid
        else:
            hi = mid
    return lo * delta_r, lo * delta_d, True


def servo_rate_limit(bandwidth_rad_s: float = 12.5, lag_deg: float = 2.5) -> float:
    """A thrust-angle rate limit (deg/s) the wrist servo follows with a bounded lag.

    A type-1 servo loop of velocity constant K_v ~ its bandwidth follows a ramp of
    rate rho with a lag rho / K_v; bounding the lag to ``lag_deg`` gives
    rho = K_v lag. The default is the paper's S2 servo (12.5 rad/s bandwidth,
    :mod:`auv_mj.servo`) with 2.5 deg of lag: about 31 deg/s, far below the
    560 deg/s of tilt that the motors' no-load speed (12 rad/s at the joints,
    0.82 rad/s of tilt per rad/s at home) would allow. It bounds the servo's lag;
    the loops' stability does not rest on it (:class:`AutopilotGains`
    ``rate_filter_s``).
    """
    return bandwidth_rad_s * lag_deg


@dataclass(frozen=True, slots=True)
class Allocation:
    """The allocated thrust angles (rad, hull frame) and the limits that acted."""

    delta_r: float
    delta_d: float
    cone_limited: bool
    rate_limited: bool

    @property
    def saturated(self) -> bool:
        return self.cone_limited or self.rate_limited


class ThrustAllocator:
    """(delta_r, delta_d) demands -> thrust angles the wrist can give.

    1. Roll compensation (optional): the autopilots ask for a yaw-producing pan and a
       pitch-producing tilt in the *level* frame (the hull frame rolled back upright);
       a rolled hull gets them rotated by the roll angle phi::

           dr_b =  cos(phi) dr + sin(phi) dd
           dd_b = -sin(phi) dr + cos(phi) dd

    2. The cone: the tilt acos(cos dd cos dr) is limited to ``max_tilt``, keeping
       the demand's direction (:func:`cone_limit`; the wrist's ``max_tilt``).
    3. The rate: the step of (dr, dd) over a period is limited in length to
       ``max_rate * dt`` along the same direction (the cone is convex in (dr, dd),
       so the result stays inside it).

    Args:
        max_tilt: tilt limit (rad), e.g. ``sim.wrist.max_tilt``.
        max_rate_deg_s: rate limit of the thrust angles (deg/s); inf for none.
        roll_compensation: apply step 1.
    """

    def __init__(self, max_tilt: float, max_rate_deg_s: float = servo_rate_limit(),
                 roll_compensation: bool = True):
        if not 0.0 < max_tilt < 0.5 * math.pi:
            raise ValueError(f"max_tilt = {max_tilt!r}: expected in (0, pi/2) rad")
        if not max_rate_deg_s > 0.0:
            raise ValueError(f"max_rate_deg_s = {max_rate_deg_s!r}: expected > 0")
        self.max_tilt = float(max_tilt)
        self.max_rate = math.radians(max_rate_deg_s)
        self.roll_compensation = bool(roll_compensation)
        self.reset()

    @classmethod
    def for_wrist(cls, wrist, **kw) -> "ThrustAllocator":
        """An allocator with the wrist's tilt limit (``wrist.max_tilt``)."""
        return cls(wrist.max_tilt, **kw)

    def reset(self, delta_r: float = 0.0, delta_d: float = 0.0) -> None:
        """Continue the rate limit from these angles (rad)."""
        self.delta_r, self.delta_d = float(delta_r), float(delta_d)
        self.last: Allocation | None = None

    def allocate(self, delta_r: float, delta_d: float, dt: float,
                 roll: float = 0.0) -> Allocation:
        """Allocate one period's demand (rad); ``dt`` (s) for the rate limit."""
        if self.roll_compensation and roll != 0.0:
            c, s = math.cos(roll), math.sin(roll)
            delta_r, delta_d = c * delta_r + s * delta_d, -s * delta_r + c * delta_d
        dr, dd, cone = cone_limit(delta_r, delta_d, self.max_tilt)
        rate = False
        if dt > 0.0 and math.isfinite(self.max_rate):
            ex, ey = dr - self.delta_r, dd - self.delta_d
            step = math.hypot(ex, ey)
            lim = self.max_rate * dt
            if step > lim:
                k = lim / step
                dr, dd = self.delta_r + k * ex, self.delta_d + k * ey
                rate = True
        self.delta_r, self.delta_d = dr, dd
        self.last = Allocation(dr, dd, cone, rate)
        return self.last


# --------------------------------------------------------------------------------------
# Missions
# --------------------------------------------------------------------------------------
class Mission:
    """A source of set-points: ``reference(m, dt) -> Reference``; ``reset()``."""

    def reference(self, m: Measurement, dt: float) -> Reference:  # pragma: no cover
        raise NotImplementedError

    def reset(self) -> None:
        pass


CRAB_MODES = ("current", "course", "none")
"""How :class:`WaypointMission` turns the LOS course into a heading."""


class WaypointMission(Mission):
    """Follow waypoints with :class:`LineOfSight`.

    The LOS law gives a course over ground chi_d; the heading set-point is
    psi_d = chi_d - beta, with the crab angle beta from ``crab``:

    * ``"current"`` (default): from the current, estimated as the velocity over ground
      minus the velocity through the water (:attr:`Measurement.rel_vx`; a DVL's bottom
      and water tracks), first-order filtered: the heading at which the segment's
      speed through the water plus the current points along chi_d,
      beta = asin(c_perp / U) with c_perp the current's component to the left of
      chi_d. It does not depend on the vehicle's own heading, so it cannot feed back
      into the turns. Without a through-water velocity the estimate stays zero.
    * ``"course"``: the measured crab angle, course over ground minus heading,
      first-order filtered (Fossen 2021, ch. 12: psi_d = chi_d - beta). In turns it
      also picks up the hull's own sideslip, with the filter's lag.
    * ``"none"``: psi_d = chi_d; an integral LOS (:attr:`LOSParams.integral_gain`)
      then removes the current's steady cross-track error.

    Args:
        waypoints: the waypoints (the first is the start of the first segment).
        los: the LOS parameters.
        crab: one of :data:`CRAB_MODES`.
        crab_time_constant: time constant of the filter of the current or of the
            crab angle (s).
        min_crab_speed: below this speed (m/s, over ground for ``"course"``, of the
            segment through the water for ``"current"``) beta is not updated.
        max_crab_deg: bound on the crab angle (deg).
        rate_feedforward: feed the heading rate forward
            (:attr:`Reference.heading_rate`): the LOS course rate plus the segment's
            curvature times the speed over ground along it.
    """

    def __init__(self, waypoints: Sequence[Waypoint], los: LOSParams | None = None, *,
                 crab: str = "current", crab_time_constant: float = 5.0,
                 min_crab_speed: float = 0.2, max_crab_deg: float = 45.0,
                 rate_feedforward: bool = True):
        if crab not in CRAB_MODES:
            raise ValueError(
                f"crab = {crab!r}: expected one of {', '.join(CRAB_MODES)}")
        self.los = LineOfSight(waypoints, los)
        self.crab_mode = crab
        self.crab_time_constant = float(crab_time_constant)
        self.min_crab_speed = float(min_crab_speed)
        self.max_crab = math.radians(max_crab_deg)
        self.rate_feedforward = bool(rate_feedforward)
        self.reset()

    @property
    def waypoints(self) -> tuple[Waypoint, ...]:
        return self.los.waypoints

    def reset(self) -> None:
        self.los.reset()
        self.crab = 0.0  # rad
        self.current = (0.0, 0.0)  # m/s, world, the estimate of "current"
        self._started = False
        self.state: PathState | None = None

    def reference(self, m: Measurement, dt: float) -> Reference:
        st = self.los.update(m.x, m.y, dt, m.vx, m.vy)
        self.state = st
        a = dt / (self.crab_time_constant + dt) if dt > 0.0 else 0.0
        if self.crab_mode == "current":
            if m.rel_vx is not None and m.rel_vy is not None:
                cx, cy = m.vx - m.rel_vx, m.vy - m.rel_vy
                if not self._started:  # the first sample initializes the filter
                    self.current, self._started = (cx, cy), True
                else:
                    ox, oy = self.current
                    self.current = (ox + a * (cx - ox), oy + a * (cy - oy))
            if st.speed > self.min_crab_speed:
                cx, cy = self.current
                c_perp = -cx * math.sin(st.course) + cy * math.cos(st.course)
                lim = math.sin(self.max_crab)
                self.crab = math.asin(_clip(c_perp / st.speed, -lim, lim))
        elif self.crab_mode == "course" and m.ground_speed > self.min_crab_speed:
            beta = _clip(wrap(m.course - m.heading), -self.max_crab, self.max_crab)
            self.crab += a * wrap(beta - self.crab)
        heading = wrap(st.course - self.crab) if self.crab_mode != "none" else st.course
        rate = 0.0
        if self.rate_feedforward:
            along = m.vx * math.cos(st.path_angle) + m.vy * math.sin(st.path_angle)
            rate = st.course_rate + st.curvature * max(along, 0.0)
        return Reference(heading=heading, depth=st.depth, speed=st.speed,
                         heading_rate=rate,
                         course=st.course,
                         cross_track=st.cross_track, along_track=st.along_track,
                         segment=st.segment, survey=st.survey, done=st.done)


def _schedule(steps: Sequence[tuple[float, float]], t: float, default: float) -> float:
    value = default
    for ts, v in steps:
        if t >= ts:
            value = v
        else:
            break
    return value


class StepMission(Mission):
    """Timed set-points: heading and depth schedules at a constant speed.

    Args:
        heading: initial heading set-point (rad).
        depth: initial depth set-point (m).
        speed: surge speed (m/s).
        heading_steps: (time s, heading rad) pairs in increasing time.
        depth_steps: (time s, depth m) pairs in increasing time.
        duration: the mission is done after this time (s; inf: never).
    """

    def __init__(self, heading: float, depth: float, speed: float = 1.0, *,
                 heading_steps: Sequence[tuple[float, float]] = (),
                 depth_steps: Sequence[tuple[float, float]] = (),
                 duration: float = math.inf):
        self.heading0, self.depth0 = float(heading), float(depth)
        self.speed = float(speed)
        self.heading_steps = tuple(
            sorted((float(a), float(b)) for a, b in heading_steps))
        self.depth_steps = tuple(sorted((float(a), float(b)) for a, b in depth_steps))
        self.duration = float(duration)

    def reference(self, m: Measurement, dt: float) -> Reference:
        return Reference(
            heading=wrap(_schedule(self.heading_steps, m.t, self.heading0)),
            depth=_schedule(self.depth_steps, m.t, self.depth0),
            speed=self.speed, done=m.t >= self.duration,
        )


class StationKeeping(Mission):
    """Hold a point at a depth with the screw slowed down.

    A finless vehicle cannot hover: it steers only while it moves through the water.
    So it is given a desired velocity over ground ``v_d = k (p - x)``, bounded to
    ``max_speed``, and the water velocity it needs is ``v_d - v_c``, with ``v_c``
    the current estimated as the over-ground minus the through-water velocity
    (``Measurement.rel_vx``; a DVL's bottom and water tracks), first-order filtered.
    The heading points along that water velocity and the speed set-point is its size.
    Against a steady current the vehicle ends up nose into it at the current's speed.
    Within ``hold_radius`` of the point in still water (needed water speed below
    ``min_speed``) the screw stops and the heading is held: neutral buoyancy keeps it
    where it is, and turning round with no speed would only stir it.

    Args:
        x, y, depth: the point (m) and depth (m).
        gain: k (1/s).
        max_speed: bound on |v_d| and on the speed set-point (m/s).
        min_speed: water speeds below this are not steered for (m/s).
        current_time_constant: filter of the current estimate (s).
        hold_radius: radius within which the position counts as held (m).
    """

    def __init__(self, x: float, y: float, depth: float, *, gain: float = 0.1,
                 max_speed: float = 0.6, min_speed: float = 0.05,
                 current_time_constant: float = 5.0, hold_radius: float = 2.0):
        self.x, self.y, self.depth = float(x), float(y), float(depth)
        self.gain = float(gain)
        self.max_speed, self.min_speed = float(max_speed), float(min_speed)
        self.current_time_constant = float(current_time_constant)
        self.hold_radius = float(hold_radius)
        self.reset()

    def reset(self) -> None:
        self.current = (0.0, 0.0)
        self._heading: float | None = None

    def reference(self, m: Measurement, dt: float) -> Reference:
        wx, wy = m.water_velocity()
        if self._heading is None:  # the first sample starts the filter
            self._heading = m.heading
            self.current = (m.vx - wx, m.vy - wy)
        a = dt / (self.current_time_constant + dt) if dt > 0.0 else 0.0
        cx, cy = self.current
        cx += a * ((m.vx - wx) - cx)
        cy += a * ((m.vy - wy) - cy)
        self.current = (cx, cy)
        ex, ey = self.x - m.x, self.y - m.y
        dist = math.hypot(ex, ey)
        vdx, vdy = self.gain * ex, self.gain * ey
        vd = math.hypot(vdx, vdy)
        if vd > self.max_speed:
            vdx, vdy = vdx * self.max_speed / vd, vdy * self.max_speed / vd
        nx, ny = vdx - cx, vdy - cy  # water velocity needed
        need = math.hypot(nx, ny)
        if need >= self.min_speed:
            self._heading = math.atan2(ny, nx)
            # The full speed also while still pointing off: it takes way on the
            # vehicle to turn at all.
            speed = min(need, self.max_speed)
        else:
            speed = 0.0
        return Reference(heading=self._heading, depth=self.depth, speed=speed,
                         cross_track=dist, done=dist <= self.hold_radius)


def lawnmower(origin: tuple[float, float], width: float, length: float, spacing: float,
              depth: float, heading: float = 0.0, *, speed: float | None = None,
              turn_radius: float | None = None, turn_points: int = 4,
              start_depth: float | None = None) -> list[Waypoint]:
    """Waypoints of a lawnmower (boustrophedon) survey of a rectangle.

    The survey lines run along ``heading`` (rad, the direction of the first line),
    ``length`` long, and are stacked to the left of the first line (counter-clockwise
    side) every ``spacing`` (the last one at ``width``), covering ``width``:
    ceil(width / spacing) + 1 lines, alternating in direction. Consecutive lines are
    joined at their ends by a cross leg (``turn_radius`` None), or by a turn outside
    the rectangle: a quarter circle of ``turn_radius``, a straight piece and a second
    quarter circle, each quarter as ``turn_points`` chords. The radius is capped at
    half the gap between the lines (a semicircle). Segments that end on a line's end
    are survey segments (``Waypoint.survey``); the turns are not.

    Args:
        origin: world (x, y) of the start of the first line (m).
        width: across-line extent (m, >= 0).
        length: line length (m, > 0).
        spacing: line spacing (m, > 0).
        depth: survey depth (m).
        heading: direction of the first line (rad).
        speed: speed of every segment (m/s; None: the mission's default).
        turn_radius: radius of the turns (m); None: straight cross legs.
        turn_points: chords per quarter circle (>= 1).
        start_depth: depth of the first waypoint (default ``depth``).

    Returns:
        The waypoints: the first line's start, then per line its end and the turn's
        points.
    """
    if not (length > 0.0 and spacing > 0.0 and width >= 0.0):
        raise ValueError("lawnmower: expected length > 0, spacing > 0, width >= 0")
    if turn_radius is not None and not turn_radius > 0.0:
        raise ValueError(f"lawnmower: turn_radius = {turn_radius!r}: expected > 0")
    if int(turn_points) < 1:
        raise ValueError(f"lawnmower: turn_points = {turn_points!r}: expected >= 1")
    n_lines = int(math.ceil(width / spacing - 1e-9)) + 1
    offsets = [min(i * spacing, width) for i in range(n_lines)]
    c, s = math.cos(heading), math.sin(heading)
    x0, y0 = origin

    def wp(along: float, across: float, survey: bool,
           curvature: float = 0.0) -> Waypoint:
        return Waypoint(x0 + along * c - across * s, y0 + along * s + across * c,
                        depth, speed, survey, curvature)

    pts = [wp(0.0, 0.0, False)]
    for i, off in enumerate(offsets):
        end = length if i % 2 == 0 else 0.0
        pts.append(wp(end, off, True))
        if i == n_lines - 1:
            break
        nxt = offsets[i + 1]
        if turn_radius is None:
            pts.append(wp(end, nxt, False))
            continue
        R = min(turn_radius, 0.5 * (nxt - off))
        out = 1.0 if i % 2 == 0 else -1.0  # the turn bulges beyond the line's end
        k = out / R  # even lines turn left (counter-clockwise), odd lines right
        n = int(turn_points)
        for j in range(1, n + 1):  # first quarter: centre (end, off + R)
            phi = -0.5 * math.pi + 0.5 * math.pi * j / n
            pts.append(wp(end + out * R * math.cos(phi), off + R + R * math.sin(phi),
                          False, k))
        if nxt - off - 2.0 * R > 1e-9:
            pts.append(wp(end + out * R, nxt - R, False))
        for j in range(1, n + 1):  # second quarter: centre (end, nxt - R)
            phi = 0.5 * math.pi * j / n
            pts.append(wp(end + out * R * math.cos(phi), nxt - R + R * math.sin(phi),
                          False, k))
    if start_depth is not None:
        pts[0] = Waypoint(pts[0].x, pts[0].y, float(start_depth), speed, False)
    return pts


def depth_steps(depths: Sequence[float], period: float, *, heading: float = 0.0,
                speed: float = 1.0, start: float = 0.0) -> StepMission:
    """A :class:`StepMission` stepping the depth through ``depths`` (m), the first
    from t = 0, each next one ``period`` s after the previous (the first step at
    ``start + period``), at a constant heading (rad) and speed (m/s)."""
    steps = [(start + i * period, d) for i, d in enumerate(depths)]
    return StepMission(heading, depths[0], speed, depth_steps=steps,
                       duration=start + len(depths) * period)


def heading_steps(headings: Sequence[float], period: float, *, depth: float = 5.0,
                  speed: float = 1.0, start: float = 0.0) -> StepMission:
    """A :class:`StepMission` stepping the heading through ``headings`` (rad), as
    :func:`depth_steps` does the depth."""
    steps = [(start + i * period, h) for i, h in enumerate(headings)]
    return StepMission(headings[0], depth, speed, heading_steps=steps,
                       duration=start + len(headings) * period)


# --------------------------------------------------------------------------------------
# The controller
# --------------------------------------------------------------------------------------
class Guidance:
    """Mission -> (delta_r, delta_d, screw_rpm, duct_spin_rpm), once per control period.

    Args:
        mission: the set-point source.
        allocator: the allocation, e.g. ``ThrustAllocator.for_wrist(sim.wrist)``.
        gains: the autopilot gains.
        speed_table: the screw feed-forward (:meth:`SpeedTable.from_params` for the
            vehicle; :meth:`SpeedTable.linear` when None).
        duct_spin_rpm: duct spin passed through to the command (rpm).
    """

    def __init__(self, mission: Mission, allocator: ThrustAllocator,
                 gains: AutopilotGains | None = None,
                 speed_table: SpeedTable | None = None, duct_spin_rpm: float = 0.0):
        self.mission = mission
        self.allocator = allocator
        self.gains = gains or AutopilotGains()
        self.heading = HeadingAutopilot(self.gains)
        self.depth = DepthAutopilot(self.gains)
        self.speed = SpeedController(self.gains, speed_table)
        self.duct_spin_rpm = float(duct_spin_rpm)
        self.last: ControlCommand | None = None
        self._rates: tuple[float, float, float, float] | None = None

    def reset(self) -> None:
        self.mission.reset()
        self.heading.reset()
        self.depth.reset()
        self.speed.reset()
        self.allocator.reset()
        self.last = None
        self._rates = None

    def _filtered(self, m: Measurement, ref: Reference, dt: float):
        """The rates the loops damp with, first-order filtered (``rate_filter_s``):
        heading rate, pitch rate, depth rate and the reference's heading rate."""
        raw = (m.heading_rate, m.pitch_rate, m.depth_rate, ref.heading_rate)
        tau = self.gains.rate_filter_s
        if self._rates is None or tau <= 0.0 or dt <= 0.0:
            self._rates = raw
        else:
            a = dt / (tau + dt)
            self._rates = tuple(f + a * (x - f) for f, x in zip(self._rates, raw))
        return self._rates

    def update(self, m: Measurement, dt: float) -> ControlCommand:
        """One control period: ``m`` measured now, ``dt`` (s) the control period.

        The first call's ``dt`` also limits the first step of the thrust angles from
        where the allocator was reset (home by default): pass the period, not 0.
        """
        ref = self.mission.reference(m, dt)
        hold = self.allocator.last is not None and self.allocator.last.saturated
        psi_rate, theta_rate, z_rate, psi_rate_d = self._filtered(m, ref, dt)
        dr = self.heading.update(ref.heading, m.heading, psi_rate, dt,
                                 heading_rate_d=psi_rate_d, hold_integral=hold)
        dd = self.depth.update(ref.depth, m.depth, z_rate, m.pitch, theta_rate,
                               dt, speed=m.u, hold_integral=hold)
        al = self.allocator.allocate(dr, dd, dt, m.roll)
        rpm = self.speed.update(ref.speed, m.u, dt)
        self.last = ControlCommand(
            delta_r=al.delta_r, delta_d=al.delta_d, screw_rpm=rpm,
            duct_spin_rpm=self.duct_spin_rpm, saturated=al.saturated,
            cone_limited=al.cone_limited, rate_limited=al.rate_limited,
            speed_limited=self.speed.saturated, pitch_d=self.depth.pitch_d,
            reference=ref,
        )
        return self.last


CHANNELS = ("delta_r_deg", "delta_d_deg", "duct_spin_rpm", "screw_rpm")
"""The command channels of :mod:`auv_mj.scenario` (same names, same units)."""


class GuidedChannels:
    """:class:`Guidance` as the scenario runner's command channels.

    The runner's timed missions answer ``value(channel, t)`` and ``advance_spin(t)``
    (``auv_mj.runner.MissionExecutor``); this gives the same two calls for a guided
    mission, so the planner, the drive, the trim and the logging stay as they are.
    :meth:`update` runs the guidance once per guidance period; between updates each
    channel ramps linearly from the previous command to the new one over one period
    (the new value is reached one period after it was computed), so the planner's
    differenced rate feed-forward is the ramp's slope instead of an impulse.

    Args:
        guidance: the controller.
        period: guidance period (s); a whole number of control periods.
    """

    def __init__(self, guidance: Guidance, period: float):
        if not period > 0.0:
            raise ValueError(f"period = {period!r}: expected > 0")
        self.guidance = guidance
        self.period = float(period)
        self.last: ControlCommand | None = None
        self._t = -math.inf  # time of the last update
        self._from = dict.fromkeys(CHANNELS, 0.0)
        self._to = dict.fromkeys(CHANNELS, 0.0)
        self.spin = 0.0  # rad
        self._spin_t = 0.0

    def due(self, t: float) -> bool:
        """Whether a guidance update is due at ``t`` (s)."""
        return t >= self._t + self.period - 1e-9 * max(1.0, abs(t))

    def update(self, m: Measurement) -> ControlCommand:
        """Run the guidance on ``m`` (measured at ``m.t``) and start the next ramp."""
        first = self.last is None
        cmd = self.guidance.update(m, self.period)
        new = {
            "delta_r_deg": math.degrees(cmd.delta_r),
            "delta_d_deg": math.degrees(cmd.delta_d),
            "duct_spin_rpm": cmd.duct_spin_rpm,
            "screw_rpm": cmd.screw_rpm,
        }
        self._from = dict(new) if first else {c: self.value(c, m.t) for c in CHANNELS}
        self._to = new
        self._t = float(m.t)
        if first:
            self._spin_t = float(m.t)
        self.last = cmd
        return cmd

    def value(self, channel: str, t: float) -> float:
        """The channel's command at ``t`` (s), in the scenario's units."""
        a, b = self._from[channel], self._to[channel]
        k = _clip((t - self._t) / self.period, 0.0, 1.0) if self._t > -math.inf else 1.0
        return a + k * (b - a)

    def advance_spin(self, t: float) -> float:
        """The duct spin angle (rad) at ``t``: the integral of ``duct_spin_rpm``
        (midpoint rule, as the runner's timed missions)."""
        if t > self._spin_t:
            mid = 0.5 * (t + self._spin_t)
            self.spin += self.value("duct_spin_rpm", mid) * RPM * (t - self._spin_t)
            self._spin_t = t
        return self.spin


# --------------------------------------------------------------------------------------
# Metrics
# --------------------------------------------------------------------------------------
@dataclass(frozen=True, slots=True)
class StepResponse:
    """Step-response figures (times in s from the step, overshoot in % of the step).

    Attributes:
        rise_time: 10 % to 90 % of the step (nan if 90 % is never reached).
        overshoot: peak beyond the final value, % of the step size (>= 0).
        settling_time: last time outside the band around the target (nan if it
            never settles within the record).
        final_error: target minus the last sample (same unit as the signal).
        peak: the extreme value reached in the step's direction.
    """

    rise_time: float
    overshoot: float
    settling_time: float
    final_error: float
    peak: float


def step_response(t, y, *, t_step: float, y0: float, y1: float,
                  band: float = 0.05) -> StepResponse:
    """Figures of a step from y0 to y1 at t_step, from samples (t, y) after it.

    Args:
        band: settling band, as a fraction of |y1 - y0| (default 5 %).
    """
    t = np.asarray(t, dtype=float)
    y = np.asarray(y, dtype=float)
    keep = t >= t_step
    t, y = t[keep] - t_step, y[keep]
    h = y1 - y0
    if h == 0.0 or len(t) == 0:
        raise ValueError("step_response: expected a non-zero step and samples after it")
    f = (y - y0) / h  # normalized 0 -> 1
    def first(level):
        idx = np.flatnonzero(f >= level)
        return float(t[idx[0]]) if len(idx) else math.nan
    rise = first(0.9) - first(0.1)
    peak_f = float(f.max())
    over = max(0.0, peak_f - 1.0) * 100.0
    outside = np.flatnonzero(np.abs(f - 1.0) > band)
    if len(outside) == 0:
        settle = 0.0
    elif outside[-1] == len(f) - 1:
        settle = math.nan
    else:
        settle = float(t[outside[-1] + 1])
    return StepResponse(rise_time=rise, overshoot=over, settling_time=settle,
                        final_error=float(y1 - y[-1]), peak=float(y0 + peak_f * h))


def step_metrics(t, reference, y, *, min_step: float) -> dict[str, float]:
    """The worst figures over the steps of a piecewise-constant reference.

    A step is a sample where ``reference`` jumps by more than ``min_step``; its
    response (:func:`step_response`) runs until the next step or the end of the
    record. Angles must be unwrapped by the caller.

    Returns:
        ``rise_max_s``, ``overshoot_max_pct``, ``settling_max_s`` and ``count``; the
        first three are nan when there is no step, or when a step never reaches 90 %
        (rise) or never settles (settling) within its window, so that a bound on them
        fails instead of passing on the steps that did.
    """
    t = np.asarray(t, dtype=float)
    ref = np.asarray(reference, dtype=float)
    y = np.asarray(y, dtype=float)
    jumps = np.flatnonzero(np.abs(np.diff(ref)) > min_step) + 1
    out = {"rise_max_s": math.nan, "overshoot_max_pct": math.nan,
           "settling_max_s": math.nan, "count": float(len(jumps))}
    if len(jumps) == 0:
        return out
    ends = list(jumps[1:]) + [len(t)]
    figs = [step_response(t[i:e], y[i:e], t_step=float(t[i]), y0=float(ref[i - 1]),
                          y1=float(ref[i])) for i, e in zip(jumps, ends)]
    out["rise_max_s"] = max(f.rise_time for f in figs)  # nan if any is nan
    out["overshoot_max_pct"] = max(f.overshoot for f in figs)
    out["settling_max_s"] = max(f.settling_time for f in figs)
    if any(math.isnan(f.rise_time) for f in figs):
        out["rise_max_s"] = math.nan
    if any(math.isnan(f.settling_time) for f in figs):
        out["settling_max_s"] = math.nan
    return out


def energy(t, power, *, regenerative: bool = False) -> float:
    """Energy (J) of a sampled power (W) by the trapezoid rule.

    With ``regenerative`` False (the default) only the power drawn counts (a
    negative sample, a motor braking into a supply that cannot take it back, is
    zero). For the screw: power = motor torque x shaft speed; for the wrist motors:
    the sum of armature voltage x current.
    """
    t = np.asarray(t, dtype=float)
    p = np.asarray(power, dtype=float)
    if not regenerative:
        p = np.maximum(p, 0.0)
    if len(t) < 2:
        return 0.0
    return float(np.sum(0.5 * (p[1:] + p[:-1]) * np.diff(t)))


def rms(x) -> float:
    """Root mean square, ignoring NaNs (nan if empty)."""
    x = np.asarray(x, dtype=float)
    x = x[np.isfinite(x)]
    return float(np.sqrt(np.mean(x * x))) if len(x) else math.nan


class MissionLog:
    """Per-control-period record of a guided run and its summary metrics.

    ``record(m, cmd)`` after each :meth:`Guidance.update`; :meth:`summary` computes
    the metrics from the samples (optionally after a settling time), and
    :meth:`arrays` returns the columns.
    """

    COLUMNS = ("t", "x", "y", "depth", "roll", "pitch", "heading", "u",
               "delta_r", "delta_d", "screw_rpm", "heading_d", "depth_d", "speed_d",
               "pitch_d", "cross_track", "segment", "survey", "saturated",
               "cone_limited", "rate_limited", "speed_limited", "done")

    def __init__(self):
        self.rows: list[tuple] = []

    def record(self, m: Measurement, cmd: ControlCommand) -> None:
        r = cmd.reference
        self.rows.append((
            m.t, m.x, m.y, m.depth, m.roll, m.pitch, m.heading, m.u,
            cmd.delta_r, cmd.delta_d, cmd.screw_rpm, r.heading, r.depth, r.speed,
            cmd.pitch_d, r.cross_track, float(r.segment), float(r.survey),
            float(cmd.saturated), float(cmd.cone_limited), float(cmd.rate_limited),
            float(cmd.speed_limited), float(r.done),
        ))

    def arrays(self) -> dict[str, np.ndarray]:
        a = np.array(self.rows, dtype=float).reshape(-1, len(self.COLUMNS))
        return {c: a[:, i] for i, c in enumerate(self.COLUMNS)}

    def summary(self, after_s: float = 0.0) -> dict[str, float]:
        """Metrics over the samples at t >= after_s.

        Keys: ``cross_track_rms_m``, ``cross_track_max_m`` (every sample with a
        path), ``line_cross_track_rms_m``, ``line_cross_track_max_m`` (survey
        segments only, turns left out), ``depth_error_rms_m``,
        ``depth_error_max_m``, ``heading_error_rms_deg``, ``heading_error_max_deg``,
        ``roll_rms_deg``, ``speed_error_rms_m_s``, ``time_to_complete_s`` (first time
        ``done``, nan if never), ``saturated_pct``, ``cone_limited_pct``,
        ``rate_limited_pct``, ``max_tilt_deg`` (largest commanded thrust tilt).
        """
        a = self.arrays()
        if len(a["t"]) == 0:
            return {}
        k = a["t"] >= after_s
        s = {c: v[k] for c, v in a.items()}
        xte = np.abs(s["cross_track"])
        line = xte[s["survey"] > 0.5]
        dz = s["depth"] - s["depth_d"]
        dpsi = np.degrees((s["heading"] - s["heading_d"] + math.pi) % _TWO_PI - math.pi)
        done = np.flatnonzero(a["done"] > 0.5)
        tilt = np.degrees(np.arccos(np.clip(np.cos(s["delta_d"]) * np.cos(s["delta_r"]),
                                            -1.0, 1.0)))

        def mx(v):
            v = v[np.isfinite(v)]
            return float(v.max()) if len(v) else math.nan

        return {
            "cross_track_rms_m": rms(xte),
            "cross_track_max_m": mx(xte),
            "line_cross_track_rms_m": rms(line),
            "line_cross_track_max_m": mx(line),
            "depth_error_rms_m": rms(dz),
            "depth_error_max_m": mx(np.abs(dz)),
            "heading_error_rms_deg": rms(dpsi),
            "heading_error_max_deg": mx(np.abs(dpsi)),
            "roll_rms_deg": rms(np.degrees(s["roll"])),
            "speed_error_rms_m_s": rms(s["u"] - s["speed_d"]),
            "time_to_complete_s": float(a["t"][done[0]]) if len(done) else math.nan,
            "saturated_pct": 100.0 * float(s["saturated"].mean()),
            "cone_limited_pct": 100.0 * float(s["cone_limited"].mean()),
            "rate_limited_pct": 100.0 * float(s["rate_limited"].mean()),
            "max_tilt_deg": mx(tilt),
        }


# --------------------------------------------------------------------------------------
# Simulator adapter and closed-loop harness (these two read and drive MuJoCo data)
# --------------------------------------------------------------------------------------
def _quat_matrix(q) -> np.ndarray:
    """Rotation matrix of a unit quaternion (w, x, y, z)."""
    w, x, y, z = (float(v) for v in q)
    n = w * w + x * x + y * y + z * z
    s = 2.0 / n if n > 0.0 else 0.0
    return np.array([
        [1.0 - s * (y * y + z * z), s * (x * y - w * z), s * (x * z + w * y)],
        [s * (x * y + w * z), 1.0 - s * (x * x + z * z), s * (y * z - w * x)],
        [s * (x * z - w * y), s * (y * z + w * x), 1.0 - s * (x * x + y * y)],
    ])


class SimProbe:
    """Reads a :class:`Measurement` from a free-hull :class:`auv_mj.sim.Simulator`.

    The through-water velocities subtract the environment's current at the hull's
    depth when its ``current`` switch is on (as the runner's ``_Loop.measure``).
    """

    def __init__(self, sim):
        import mujoco

        from auv_mj.mjcf import names as N

        m = sim.model
        jid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, N.HULL_FREE)
        if jid < 0:
            raise ValueError("SimProbe: the simulator has no free hull (clamped?)")
        self.sim = sim
        self.qadr = int(m.jnt_qposadr[jid])
        self.dadr = int(m.jnt_dofadr[jid])
        env = sim.environment
        self.current = (env.current if env is not None and env.switches.current
                        else None)

    def measure(self) -> Measurement:
        """The state now, from ``qpos`` and ``qvel`` (hull frame = free joint's)."""
        d = self.sim.data
        R = _quat_matrix(d.qpos[self.qadr + 3: self.qadr + 7])
        pos = d.qpos[self.qadr: self.qadr + 3]
        v = np.array(d.qvel[self.dadr: self.dadr + 3])  # world linear velocity
        w = d.qvel[self.dadr + 3: self.dadr + 6]  # body angular velocity
        depth = -float(pos[2])
        t = float(d.time)
        vr = v if self.current is None else v - np.asarray(self.current.at(t, depth))
        return Measurement(
            t=t, x=float(pos[0]), y=float(pos[1]), depth=depth,
            roll=math.atan2(R[2, 1], R[2, 2]),
            pitch=math.asin(_clip(float(R[2, 0]), -1.0, 1.0)),
            heading=math.atan2(R[1, 0], R[0, 0]),
            p=float(w[0]), q=float(w[1]), r=float(w[2]),
            u=float(R[:, 0] @ vr), vx=float(v[0]), vy=float(v[1]),
            depth_rate=-float(v[2]), rel_vx=float(vr[0]), rel_vy=float(vr[1]),
        )


def fly(sim, guidance: Guidance, duration: float, *, control_period: float = 0.02,
        log: MissionLog | None = None, stop_when_done: bool = False,
        bandwidth_hz: float = 20.0, drive=None, callback=None) -> MissionLog:
    """Fly ``guidance`` on the free vehicle ``sim`` for ``duration`` s.

    Each control period: measure (:class:`SimProbe`), ``guidance.update``, the inverse
    kinematics of ``orientation(delta_r, delta_d, spin)`` (the branch rule from the
    previous set-point; the duct spin integrated from ``duct_spin_rpm``), and the
    screw command. Every physics step the drive (the stand-in
    :class:`auv_mj.bench.JointPD` by default) holds the wrist on the set-point ramp
    between the previous and the new IK reference (rate feed-forward = their
    difference over the period).

    Args:
        sim: a free-hull simulator with an environment.
        guidance: the controller (reset by the caller if reused).
        duration: seconds to fly (from the current simulator time).
        control_period: guidance period (s), a multiple of the physics step.
        log: a log to append to (a new one when None); returned.
        stop_when_done: stop at the first period whose reference is ``done``.
        bandwidth_hz: the default joint PD's natural frequency.
        drive: anything with ``apply(theta_ref, rate_ref)`` that writes the wrist
            motors' ``ctrl`` (e.g. :class:`auv_mj.servo.WristServo`); None: the PD.
        callback: called as ``callback(m, cmd)`` each period.
    """
    from auv_mj import wrist as wk
    from auv_mj.bench import JointPD

    log = log if log is not None else MissionLog()
    probe = SimProbe(sim)
    pd = drive if drive is not None else JointPD(sim, bandwidth_hz)
    dt = sim.timestep
    k_ctrl = max(1, int(round(control_period / dt)))
    period = k_ctrl * dt
    wr = sim.wrist
    theta = sim.wrist_angles
    spin = 0.0
    rate = np.zeros(3)
    theta_start = theta.copy()
    n = int(round(duration / dt))
    screw = sim.screw_motor_id
    for k in range(n):
        if k % k_ctrl == 0:
            m = probe.measure()
            cmd = guidance.update(m, period)
            log.record(m, cmd)
            if callback is not None:
                callback(m, cmd)
            if stop_when_done and cmd.reference.done:
                break
            spin += cmd.duct_spin_rpm * RPM * period
            new = wr.ik(wk.orientation(cmd.delta_r, cmd.delta_d, spin), prev=theta)
            theta_start = theta
            rate = (new - theta) / period
            theta = new
            sim.data.ctrl[screw] = cmd.screw_rpm * RPM
            j = 0
        j += 1
        pd.apply(theta_start + rate * (j * dt), rate)
        sim.step()
    return log
