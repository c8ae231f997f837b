"""Missions: sources of set-points, ``reference(m, dt) -> Reference``.

:class:`WaypointMission` (LOS over waypoints, crab angle, turn-rate feed-forward;
generator :func:`lawnmower`), :class:`StepMission` (timed heading and depth
set-points; :func:`depth_steps`, :func:`heading_steps`) and :class:`StationKeeping`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from auv_mj.base.frames import wrap
from auv_mj.control.guidance.los import LineOfSight, LOSParams, PathState
from auv_mj.control.guidance.types import Measurement, Reference, Waypoint, _clip

__all__ = [
    "Mission",
    "CRAB_MODES",
    "WaypointMission",
    "StepMission",
    "StationKeeping",
    "lawnmower",
    "depth_steps",
    "heading_steps",
]


class Mission:
    """A source of set-points: ``reference(m, dt) -> Reference``; ``reset()``."""

    def reference(self, m: Measurement, dt: float) -> Reference:  # pragma: no cover
        raise NotImplementedError

    def reset(self) -> None:
        pass


CRAB_MODES = ("current", "course", "none")
"""How :class:`WaypointMission` turns the LOS course into a heading."""

CRAB_MODE = "current"
""":class:`WaypointMission`'s default ``crab`` (one of :data:`CRAB_MODES`)."""
CRAB_TIME_CONSTANT_S = 5.0
""":class:`WaypointMission`'s default ``crab_time_constant`` (s)."""
MIN_CRAB_SPEED_M_S = 0.2
""":class:`WaypointMission`'s default ``min_crab_speed`` (m/s)."""
MAX_CRAB_DEG = 45.0
""":class:`WaypointMission`'s default ``max_crab_deg`` (deg)."""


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
                 crab: str = CRAB_MODE, crab_time_constant: float = CRAB_TIME_CONSTANT_S,
                 min_crab_speed: float = MIN_CRAB_SPEED_M_S,
                 max_crab_deg: float = MAX_CRAB_DEG,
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


TURN_POINTS = 4
"""Chords per quarter circle of a lawnmower's turns, by default. Each chord's end turns
the line-of-sight course by 90 / TURN_POINTS deg at once: with 4, the pan pulses to the
wrist's cone once per chord in a 5 m turn at 1 m/s (docs/guidance.md, "Turns in a
lawnmower survey")."""

MAX_TURN_POINTS = 64
"""The most chords per quarter circle a scenario may ask for."""


def lawnmower(origin: tuple[float, float], width: float, length: float, spacing: float,
              depth: float, heading: float = 0.0, *, speed: float | None = None,
              turn_radius: float | None = None, turn_points: int = TURN_POINTS,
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
        turn_points: chords per quarter circle (1 to :data:`MAX_TURN_POINTS`).
        start_depth: depth of the first waypoint (default ``depth``).

    Returns:
        The waypoints: the first line's start, then per line its end and the turn's
        points.
    """
    if not (length > 0.0 and spacing > 0.0 and width >= 0.0):
        raise ValueError("lawnmower: expected length > 0, spacing > 0, width >= 0")
    if turn_radius is not None and not turn_radius > 0.0:
        raise ValueError(f"lawnmower: turn_radius = {turn_radius!r}: expected > 0")
    if not 1 <= int(turn_points) <= MAX_TURN_POINTS:
        raise ValueError(f"lawnmower: turn_points = {turn_points!r}: expected 1 to"
                         f" {MAX_TURN_POINTS}")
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
