"""Line-of-sight path following over 3-D waypoints (Fossen, *Handbook of Marine Craft
Hydrodynamics and Motion Control*, 2nd ed., 2021, ch. 12: lookahead-based LOS, optional
integral LOS)."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

from auv_mj.base.frames import wrap
from auv_mj.base.validate import check_number
from auv_mj.control.guidance.types import Waypoint, _clip

__all__ = [
    "LOSParams",
    "PathState",
    "segment_errors",
    "arc_errors",
    "LineOfSight",
]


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
        arcs: follow a segment whose end waypoint carries a curvature (a lawnmower's
            turn) as the arc of that curvature through its two waypoints
            (:func:`arc_errors`), instead of as the chord, and switch from it
            where the vehicle passes its end (not at the acceptance circle): the
            course then turns with the path instead of by the chords' angle at
            each waypoint. The integral LOS carries on across a turn's arcs.
    """

    lookahead: float = 3.0
    acceptance_radius: float = 1.0
    switch_on_pass: bool = True
    integral_gain: float = 0.0
    max_integral: float = 20.0
    default_speed: float = 1.0
    arcs: bool = False

    def __post_init__(self) -> None:
        check_number("lookahead", self.lookahead, lo=0.0, lo_open=True)
        for name in ("acceptance_radius", "integral_gain", "max_integral", "default_speed"):
            check_number(name, getattr(self, name), lo=0.0)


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


def arc_errors(x0: float, y0: float, x1: float, y1: float, curvature: float,
               x: float, y: float) -> tuple[float, float, float, float]:
    """Along-track distance, cross-track error and path angle of (x, y) on the arc of
    ``curvature`` (1/m, positive turning left) from (x0, y0) to (x1, y1).

    The arc is the shorter one of radius R = 1/|curvature| through both points, its
    centre c on the turning side of the chord. On it (the vehicle's radial angle
    between the ends') the along-track distance is R times the angle turned from the
    start, the cross-track error sgn(curvature) (R - |p - c|) (positive left, as for
    :func:`segment_errors`) and the path angle the tangent's direction at the
    vehicle's radial line. Before the start and beyond the end the path continues
    along the tangent lines at the ends (the straight legs a lawnmower's turn joins),
    so that the path, and with it the LOS course, is continuous in direction. A
    curvature too large for the chord (R < half its length) or zero gives the chord.

    Returns:
        (x_e, y_e, pi_p, L): along-track (m), cross-track (m), path angle (rad) and
        the arc's length (m).
    """
    dx, dy = x1 - x0, y1 - y0
    chord = math.hypot(dx, dy)
    if curvature == 0.0 or abs(curvature) * chord > 2.0:
        xe, ye, pi_p = segment_errors(x0, y0, x1, y1, x, y)
        return xe, ye, pi_p, chord
    sgn = 1.0 if curvature > 0.0 else -1.0
    R = 1.0 / abs(curvature)
    half = math.asin(0.5 * chord / R)  # half the angle the arc subtends
    h = math.sqrt(max(R * R - 0.25 * chord * chord, 0.0))
    nx, ny = -dy / chord, dx / chord  # the chord's left normal
    cx, cy = 0.5 * (x0 + x1) + sgn * h * nx, 0.5 * (y0 + y1) + sgn * h * ny
    theta0 = math.atan2(y0 - cy, x0 - cx)
    turned = sgn * wrap(math.atan2(y - cy, x - cx) - theta0)
    L = 2.0 * half * R
    if turned < 0.0 or turned > 2.0 * half:  # on a tangent line at an end
        end = turned > 2.0 * half
        theta = theta0 + sgn * (2.0 * half if end else 0.0)
        pi_p = theta + sgn * 0.5 * math.pi
        px, py = (x1, y1) if end else (x0, y0)
        c, s = math.cos(pi_p), math.sin(pi_p)
        ex, ey = x - px, y - py
        return (L if end else 0.0) + ex * c + ey * s, -ex * s + ey * c, wrap(pi_p), L
    r = math.hypot(x - cx, y - cy)
    pi_p = math.atan2(y - cy, x - cx) + sgn * 0.5 * math.pi
    return R * turned, sgn * (R - r), wrap(pi_p), L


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
        b = self.waypoints[k + 1]
        # an arc ends where the vehicle passes its end's radial line, not at the
        # acceptance circle: the next leg starts along the arc's end tangent
        arc = self.params.arcs and b.curvature != 0.0
        if not arc and math.hypot(b.x - x, b.y - y) <= self.params.acceptance_radius:
            return True
        if arc or self.params.switch_on_pass:
            xe, _, _, L = self._errors(k, x, y)
            return xe >= L
        return False

    def _same_arc(self, k: int, j: int) -> bool:
        """Segments ``k`` and ``j`` are followed as arcs of one turn (``arcs``, the same
        nonzero curvature): the integral LOS carries on across them."""
        ck, cj = self.waypoints[k + 1].curvature, self.waypoints[j + 1].curvature
        return self.params.arcs and ck != 0.0 and ck == cj

    def _errors(self, k: int, x: float, y: float) -> tuple[float, float, float, float]:
        """(x_e, y_e, pi_p, L) on segment ``k``: its chord, or its arc (``arcs``)."""
        a, b = self.waypoints[k], self.waypoints[k + 1]
        if self.params.arcs and b.curvature != 0.0:
            return arc_errors(a.x, a.y, b.x, b.y, b.curvature, x, y)
        xe, ye, pi_p = segment_errors(a.x, a.y, b.x, b.y, x, y)
        return xe, ye, pi_p, math.hypot(b.x - a.x, b.y - a.y)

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
                if not self._same_arc(self.segment - 1, self.segment):
                    self.integral = 0.0
            else:
                self.done = True
        k = self.segment
        a, b = self.waypoints[k], self.waypoints[k + 1]
        xe, ye, pi_p, L = self._errors(k, x, y)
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
