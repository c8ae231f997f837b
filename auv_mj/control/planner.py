"""Path planning for the wrist: thrust direction and duct spin -> actuator set-points.

Paper section 5.1 (Cavallo, Michelini & Filaretov 2004): the desired orientation of the
thrust is turned into the motion laws of the three actuators by the inverse kinematics.
:class:`WristPlanner` does this once per control period:

1. **Desired orientation** from the thrust pan ``delta_r``, tilt ``delta_d`` (paper
   eq. 3.5, :func:`auv_mj.base.frames.orientation`) and the duct spin angle ``spin``, in one
   of two spin modes (:data:`SPIN_MODES`):

   * ``"axis"``: the duct spins about its own (tilted) axis,
     ``R = orientation(dr, dd, spin) = orientation(dr, dd, 0) @ rot_z(spin)``. This
     takes unequal actuator motions when the duct is tilted;
   * ``"paper"``: the paper's simple version, the same angle added to all three
     actuators, ``R = precess(orientation(dr, dd, 0), spin) = rot_z(spin) @ R0``. It
     is a spin only at zero tilt; a tilted duct axis then *precesses* about the
     actuator axis at the spin rate (docs/physics.md 0, item 3). The
     set-points follow the precessing orientation; :attr:`Setpoint.R_desired` keeps
     the thrust direction that was asked for, so the precession shows as an error.

2. **Workspace limits**, never singular:

   * the tilt is limited to ``wrist.max_tilt`` (44 deg for the default wrist) as
     :meth:`SphericalWrist.saturate` does (keeping the tilt azimuth and the spin), but
     smoothly: tilts above ``max_tilt - soft_zone`` are compressed by a tanh that
     approaches the limit with a continuous slope, so that a command running into the
     boundary does not put a kink (an acceleration impulse) into the actuators' path
     (``tilt_limited``);
   * the condition number kappa = cond_2(J) of the velocity Jacobian
     (:meth:`SphericalWrist.jacobian`) is guarded: if kappa > ``max_condition``, the
     tilt is reduced further, by bisection at the same azimuth and spin, to the
     largest tilt whose kappa is within the bound (``dexterity_limited``). kappa is
     computed in closed form (eigenvalues of J^T J), so a singular pose shows as
     ``inf`` and is bisected away, never commanded;
   * the inverse kinematics follows the paper's branch rule, each leg taking the root
     nearest its previous angle, unwrapped so that the actuators turn without limit
     (:meth:`SphericalWrist.ik` with ``prev``). The root is checked to be the working
     mode (the sign of B_ii = (u x w_i) . v_i it has at home); if the nearest root is
     the other one (only possible after a jump of the command across a Type I
     singularity) the working-mode root is taken instead and ``branch_reset`` is set.

3. **Feed-forward rates and accelerations by differencing the inverse kinematics** of
   the limited command at ``t - h``, ``t`` and ``t + h`` (``h`` = ``step``, default
   the control period; when the planner runs every ``h`` the point at ``t - h`` is the
   previous set-point, so each period solves two IKs)::

       theta'  = (theta(t + h) - theta(t - h)) / (2 h)
       theta'' = (theta(t + h) - 2 theta(t) + theta(t - h)) / h^2

   These are the rates of the set-points actually commanded, limits included (at the
   workspace boundary the limited path has a kink that the analytic Jacobian rate of
   the raw command would not see), and they are second-order accurate: for the
   paper's mission (1 rev/s spin, 0.2 Hz tilt) the rate error is below 1e-5 rad/s at
   h = 1 ms. ``tests/test_planner.py`` checks them against the analytic
   ``theta' = J^-1 omega`` (``omega`` from the command's derivatives).

4. **Feasibility**: the differenced rates and accelerations are compared with what the
   actuators can do (``max_rate``, ``max_accel``: the runner passes the no-load joint
   speed and the current-limited joint acceleration); ``rate_limited`` says when a
   command asks more, and the feed-forward is clipped at ``clip`` times those limits (a
   command step would otherwise feed forward an impulse). Near the tilt limit the
   demands grow quickly with kappa: coning at 0.25 Hz with 20 rpm of duct spin needs
   14 rad/s^2 at 30 deg of tilt, 39 at 40 deg and 79 at 44 deg, against the 30 rad/s^2
   that 15 A give on the 1 kg m^2 reflected rotor inertia. Such a command saturates the
   servo, whose errors then carry the real mechanism towards singular poses (measured
   without a governor: kappa 1320 and 53.5 deg of tilt, coning at 0.25 Hz at the limit
   with 20 rpm of spin; with it, kappa 5.5 and 44.1 deg).

5. **Time-scaling governor** (:class:`TimeScaling`, optional): instead of asking the
   joints for what they cannot do, the planner slows the *command's clock*. It plans
   at a mission time tau that advances at a speed sigma = dtau/dt in (0, 1] (Hollerbach
   1984, "Dynamic scaling of manipulator trajectories"), so the set-points stay on the
   commanded path (every one is an IK solution of the limited command at some tau;
   a joint-space rate limiter was tried first and made things worse: lagging
   set-points cut corners in joint space, off the IK path) and only the pace changes.
   With theta' = dtheta/dtau and theta'' from the same differences at tau (on the
   uneven spacing tau - sigma h, tau, tau + h while governed: the last set-point is
   the point behind)::

       rate  = theta' sigma,     accel = theta'' sigma^2 + theta' sigma'

   Each period the governor moves sigma towards

       sigma_cap = min(1, V / max|theta'|, sqrt(A_c / max|theta''|))

   (V = ``rate_fraction`` ``max_rate``, A_c = ``accel_fraction`` ``max_accel``) at
   |theta' sigma'| <= A_s = ``brake_fraction`` ``max_accel``, and keeps it no higher
   than it can still brake down from in time for any cap it sees in the next
   ``horizon_s`` of the command (:meth:`WristPlanner._bound`, samples every
   ``sample_s``): the rate and the acceleration stay within the fractions of what
   the motors can do, leaving the rest for the loads and the feedback
   (``rate_limited`` still reports the full limits). The command falls behind
   real time by ``lag`` = t - tau, which is kept: the mission is delayed, not
   skipped. While sigma = 1 and the lag is zero the governed planner gives the same
   set-points as the plain one, bit for bit.

Frames: orientations are in the wrist base frame W (:mod:`auv_mj.kinematics.wrist`), angles in
rad, times in s. Numpy and the wrist kinematics only; no MuJoCo.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from auv_mj.base.frames import cross
from auv_mj.base.validate import check_number
from auv_mj.kinematics import wrist as wk
from auv_mj.kinematics.errors import UnreachableError
from auv_mj.kinematics.kernels import (
    condition_number,  # re-exported, with jacobian_fast and orientation_fast
    kappa_from_matrices,
    orientation_fast,
    precess_fast,
)
from auv_mj.kinematics.wrist import SphericalWrist

__all__ = [
    "SPIN_MODES",
    "Setpoint",
    "TimeScaling",
    "WristPlanner",
    "AxisPlaneError",
]

SPIN_MODES = ("axis", "paper")
"""``"axis"``: spin about the duct's own axis (through the IK); ``"paper"``: the same
angle added to all three actuators (a precession when tilted)."""

_TWO_PI = 2.0 * math.pi
_BISECTIONS = 30  # tilt bisection steps of the dexterity guard (2^-30 of the tilt)

Command = Callable[[float], tuple[float, float, float]]
"""``command(t) -> (delta_r, delta_d, spin)`` in rad: the thrust law and spin angle."""

Preview = Callable[[float], tuple[float, float, float]]
"""``preview(t) -> (delta_r, delta_d, spin_rate)`` (rad, rad, rad/s): the thrust law and
the spin *rate*, for the governor's look-ahead (:meth:`WristPlanner.plan`)."""


# ------------------------------------------------------------------------------------
# The planner
# ------------------------------------------------------------------------------------
@dataclass(frozen=True)
class TimeScaling:
    """The time-scaling governor's settings (module docstring, item 5).

    Attributes:
        enabled: plan at a governed mission time (False: the plain planner).
        rate_fraction: share of the joints' feasible rate ``max_rate`` (the no-load
            speed) the governed set-points may use: the rest of the supply voltage is
            left over the back-EMF for the current.
        accel_fraction: share of the feasible acceleration ``max_accel`` (the current
            limit on the rotor inertia) for the path's curvature; the rest is for
            the loads, the feedback and changes of pace.
        brake_fraction: share of ``max_accel`` for changes of pace,
            |theta' dsigma/dt| <= brake_fraction max_accel.
        horizon_s: how far ahead (s of mission time) the governor looks for demands
            it must slow down for in time.
        sample_s: the spacing of its look-ahead samples (s of mission time).
        min_speed: the smallest pace dtau/dt, so that a mission never stops.
    """

    enabled: bool = True
    rate_fraction: float = 0.85
    accel_fraction: float = 0.75
    brake_fraction: float = 0.2
    horizon_s: float = 1.0
    sample_s: float = 0.005
    min_speed: float = 0.02

    def __post_init__(self):
        for name in ("rate_fraction", "accel_fraction", "brake_fraction", "min_speed"):
            check_number(name, getattr(self, name), lo=0.0, hi=1.0, lo_open=True)
        check_number("horizon_s", self.horizon_s, lo=0.0, hi=10.0, lo_open=True)
        if not 0.0 < self.sample_s <= self.horizon_s:
            raise ValueError(f"sample_s = {self.sample_s!r}: expected > 0 and at most"
                             f" horizon_s = {self.horizon_s!r}")

    def cap(self, d, dd, max_rate: float, max_accel: float) -> float:
        """sigma_cap: the largest pace (<= 1) at which the path with derivatives
        ``d`` = dtheta/dtau, ``dd`` = d^2 theta/dtau^2 asks at most the rate and
        curvature fractions of the joints."""
        rate = max(abs(x) for x in d)  # (lists of floats: faster than numpy for 3)
        curv = max(abs(x) for x in dd)
        out = 1.0
        if rate * out > self.rate_fraction * max_rate:
            out = self.rate_fraction * max_rate / rate
        if curv * out * out > self.accel_fraction * max_accel:
            out = math.sqrt(self.accel_fraction * max_accel / curv)
        return out


class _Preview:
    """The governor's look-ahead: the set-points on a grid of mission times ahead.

    Samples at tau_j = j ``sample_s`` from just behind the current mission time to
    ``horizon_s`` ahead, each solved once by the branch rule from the one before (the
    first from the current set-point), with the command of the period in which it
    entered the horizon. For each inner sample it keeps (tau_j, sigma_cap_j,
    max|theta'_j|) from its neighbours' differences.

    With a ``preview`` the spin angle of each new sample is the previous sample's plus
    ``sample_s`` times the preview's spin rate at the midpoint, so that consecutive
    samples agree however the caller extrapolates its command (a closure that
    continues the spin from "now" gives samples made in different periods
    that disagree by its extrapolation error, which the second difference
    magnifies 1 / sample_s^2 times).
    """

    def __init__(self, planner: "WristPlanner", gov: TimeScaling):
        self.planner = planner
        self.gov = gov
        self.dt = gov.sample_s
        # Samples ahead in preallocated rows [lo, hi) of (tau_j, cap_j, max|theta'_j|)
        # (compacted when full) rather than arrays rebuilt every period.
        self.size = 2 * int(math.ceil(gov.horizon_s / gov.sample_s)) + 8
        self.rows = np.zeros((3, self.size))
        self.reset()

    def reset(self) -> None:
        self.j = None  # index of the last solved sample
        self.theta: list[np.ndarray] = []  # the last two solved samples
        self.spin = 0.0  # spin angle of the last sample (rad), with a preview
        self.lo = self.hi = 0
        self.short = 0  # samples in [lo, hi) with cap_j < 1

    def update(self, tau: float, theta0, command: Command,
               preview: Preview | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Extend the grid to tau + horizon and drop what is behind tau; returns the
        (tau_j, sigma_cap_j, max|theta'_j|) of the samples ahead (views)."""
        pl, dt, gov = self.planner, self.dt, self.gov
        first = math.floor(tau / dt) + 1
        last = math.ceil((tau + gov.horizon_s) / dt) + 1
        if self.j is None or self.j < first - 1:  # start, or fallen behind the grid
            self.reset()
            prev = np.asarray(theta0, dtype=float)
            for k in (first - 2, first - 1):
                cmd = command(k * dt)
                _, prev, *_ = pl.limit(pl.desired(*cmd), prev, guard=False)
                self.theta.append(prev)
                self.spin = cmd[2]
                self.j = k
        rows = self.rows
        while self.j < last:
            k = self.j + 1
            if preview is None:
                cmd = command(k * dt)
            else:
                dr, dd_, _ = preview(k * dt)
                self.spin += dt * preview((k - 0.5) * dt)[2]
                cmd = (dr, dd_, self.spin)
            _, th, *_ = pl.limit(pl.desired(*cmd), self.theta[-1], guard=False)
            a, b = self.theta
            d = ((th - a) / (2.0 * dt)).tolist()  # at sample k - 1
            dd = ((th - 2.0 * b + a) / (dt * dt)).tolist()
            if self.hi == self.size:  # compact
                n = self.hi - self.lo
                rows[:, :n] = rows[:, self.lo:self.hi]
                self.lo, self.hi = 0, n
            rows[0, self.hi] = (k - 1) * dt
            cap = rows[1, self.hi] = gov.cap(d, dd, pl.max_rate, pl.max_accel)
            self.short += cap < 1.0
            rows[2, self.hi] = max(abs(x) for x in d)
            self.hi += 1
            self.theta = [b, th]
            self.j = k
        while self.lo < self.hi and rows[0, self.lo] <= tau:
            self.short -= rows[1, self.lo] < 1.0
            self.lo += 1
        return (rows[0, self.lo:self.hi], rows[1, self.lo:self.hi],
                rows[2, self.lo:self.hi])


@dataclass(frozen=True)
class Setpoint:
    """The actuator set-points of one control instant, and how they were limited.

    Attributes:
        t: the time they are for (s).
        theta: actuator angle references (rad, unwrapped).
        rate: their rates (rad/s), the feed-forward.
        accel: their accelerations (rad/s^2).
        R: the commanded platform orientation in W (after the limits).
        R_desired: the orientation asked for before the limits; in ``"paper"`` spin
            mode the one with the spin about the duct's own axis, i.e. the intended
            thrust direction and spin.
        axis_rate: d/dt of the commanded duct axis R z (1/s, in W).
        condition: kappa = cond_2(J) at (theta, R).
        tilt_limited: the tilt was reduced to ``wrist.max_tilt``.
        dexterity_limited: the tilt was reduced further to keep kappa within bounds.
        rate_limited: the set-points ask for more rate or acceleration than
            ``max_rate`` / ``max_accel`` (the feed-forward is clipped at ``clip`` times
            those).
        branch_reset: the nearest IK root was not the working mode (see the module).
        mission_time: the command's time tau the set-points are for (s): ``t`` less
            the governor's lag (``t`` without a governor).
        speed: the pace dtau/dt the set-points move at (1 without a governor).
    """

    t: float
    theta: np.ndarray
    rate: np.ndarray
    accel: np.ndarray
    R: np.ndarray
    R_desired: np.ndarray
    axis_rate: np.ndarray
    condition: float
    tilt_limited: bool
    dexterity_limited: bool
    rate_limited: bool
    branch_reset: bool
    mission_time: float = math.nan
    speed: float = 1.0

    @property
    def governed(self) -> bool:
        """The governor has slowed the command (now or earlier: the lag is kept)."""
        return self.speed < 1.0 or self.mission_time < self.t

    @property
    def saturated(self) -> bool:
        """Limited at the workspace boundary (tilt or dexterity)."""
        return self.tilt_limited or self.dexterity_limited

    @property
    def axis(self) -> np.ndarray:
        """The commanded duct axis n = R z in W."""
        return self.R[:, 2].copy()


class WristPlanner:
    """Turns the thrust law and the duct spin into actuator set-points.

    Args:
        wrist: the mechanism's kinematics.
        spin_mode: ``"axis"`` or ``"paper"`` (:data:`SPIN_MODES`).
        max_condition: bound on kappa = cond_2(J); must exceed kappa at home
            (1.41 for the default (45, 90) deg wrist). The default 8 binds only
            within about 0.4 deg of the default 44 deg tilt limit.
        step: the differencing step h (s) of the rate and acceleration feed-forward.
        max_rate: the joints' feasible rate (rad/s), for ``rate_limited``.
        max_accel: the joints' feasible acceleration (rad/s^2), for ``rate_limited``.
        clip: the feed-forward is clipped at ``clip`` times those (>= 1).
        soft_zone: width (rad) of the smooth approach to ``wrist.max_tilt`` (0: a hard
            clip, :meth:`SphericalWrist.saturate`).
        theta0: the actuator angles to continue from (default ``wrist.home_theta()``).
        governor: the time-scaling governor (:class:`TimeScaling`; None or disabled:
            none). It needs finite ``max_rate`` and ``max_accel``, and :meth:`plan`
            called once per ``step``.
    """

    def __init__(
        self,
        wrist: SphericalWrist,
        *,
        spin_mode: str = "axis",
        max_condition: float = 8.0,
        step: float = 1e-3,
        max_rate: float = math.inf,
        max_accel: float = math.inf,
        soft_zone: float = math.radians(3.0),
        clip: float = 2.0,
        theta0=None,
        governor: TimeScaling | None = None,
    ):
        if spin_mode not in SPIN_MODES:
            raise ValueError(
                f"spin_mode = {spin_mode!r}: expected one of {', '.join(SPIN_MODES)}"
            )
        home = wrist.home_theta()
        k0 = condition_number(wrist, home, np.eye(3))
        if not max_condition > k0:
            raise ValueError(
                f"max_condition = {max_condition!r}: expected more than the condition"
                f" number at home, {k0:.4g}"
            )
        if not step > 0.0:
            raise ValueError(f"step = {step!r}: expected > 0")
        if not (max_rate > 0.0 and max_accel > 0.0):
            raise ValueError("max_rate and max_accel: expected > 0")
        self.wrist = wrist
        self.spin_mode = spin_mode
        self.max_condition = float(max_condition)
        self.step = float(step)
        self.max_rate = float(max_rate)
        self.max_accel = float(max_accel)
        if not clip >= 1.0:
            raise ValueError(f"clip = {clip!r}: expected >= 1")
        self.clip = float(clip)
        if not 0.0 <= soft_zone < wrist.max_tilt:
            raise ValueError(f"soft_zone = {soft_zone!r}: expected in [0, max_tilt)")
        self.soft_zone = float(soft_zone)
        if governor is not None and not governor.enabled:
            governor = None
        if governor is not None and not (math.isfinite(self.max_rate)
                                         and math.isfinite(self.max_accel)):
            raise ValueError("governor: expected finite max_rate and max_accel")
        self.governor = governor
        self._preview = _Preview(self, governor) if governor is not None else None
        self._sign = -wrist.mode  # sign of B_ii in the working mode
        self.reset(home if theta0 is None else theta0)

    def reset(self, theta) -> None:
        """Continue the branch rule from the actuator angles ``theta`` (rad)."""
        self._prev = np.asarray(theta, dtype=float).reshape(3).copy()
        self._last = None  # (tau, R, theta) of the last set-point
        self.lag = 0.0  # s, real time less mission time at the next set-point
        self.speed = 1.0  # the pace dtau/dt to the next set-point
        self._speed_rate = 0.0  # its rate of change over the last period (1/s)
        if getattr(self, "_preview", None) is not None:
            self._preview.reset()

    def mission_time(self, t: float) -> float:
        """The mission time the next set-points (for real time ``t``) are planned at:
        ``t`` less the governor's lag (s)."""
        return t - self.lag if self.lag else t

    @property
    def theta(self) -> np.ndarray:
        """The last set-point angles (rad)."""
        return self._prev.copy()

    # -- orientation ----------------------------------------------------------------
    def desired(self, delta_r: float, delta_d: float, spin: float) -> np.ndarray:
        """The orientation the actuators are asked to reach, before the limits."""
        if self.spin_mode == "axis":
            return orientation_fast(delta_r, delta_d, spin)
        return precess_fast(orientation_fast(delta_r, delta_d, 0.0), spin)

    def _soft_saturate(self, R) -> tuple[np.ndarray, bool]:
        """Limit the tilt to ``wrist.max_tilt`` smoothly: unchanged up to
        psi_s = max_tilt - soft_zone, then psi_s + w tanh((psi - psi_s) / w), w =
        soft_zone, which approaches max_tilt with a continuous slope (a hard clip would
        put a kink in the path, an acceleration impulse for the actuators). Azimuth and
        spin are kept, as :meth:`SphericalWrist.saturate` does."""
        psi = wk.tilt(R)
        w = self.soft_zone
        start = self.wrist.max_tilt - w
        if psi <= start:
            return R, False
        a, psi, b = wk.tilt_torsion(R)
        limited = start + w * math.tanh((psi - start) / w) if w > 0.0 else start
        return wk.from_tilt_torsion(a, limited, b), True

    def _ik(self, R, prev, kappa: bool = True) -> tuple[np.ndarray, bool, float]:
        """IK by the branch rule; with ``kappa``, the working-mode check and kappa."""
        wr = self.wrist
        theta = wr.ik(R, prev=prev)
        if not kappa:  # a neighbour of a checked set-point, within h of it
            return theta, False, math.nan
        A, b = wr.constraint_matrices(theta, R)
        reset = not all(bi * self._sign > 0.0 for bi in b)
        if reset:
            # The nearest root is not the working mode: take the working-mode root, on
            # the turn nearest the previous angle.
            root = wr.ik(R)
            theta = root + _TWO_PI * np.round((prev - root) / _TWO_PI)
            A, b = wr.constraint_matrices(theta, R)
        return theta, reset, kappa_from_matrices(A, b)

    def limit(self, R, prev, *, guard: bool = True):
        """Apply the workspace limits to ``R`` and solve the IK from ``prev``.

        Args:
            R: the desired orientation (W).
            prev: the previous actuator angles (rad), for the branch rule.
            guard: apply the dexterity guard (and compute kappa).

        Returns:
            (R_limited, theta, tilt_limited, dexterity_limited, kappa, branch_reset);
            kappa is nan without the guard.
        """
        R1, tilt_lim = self._soft_saturate(R)
        try:
            theta, reset, kappa = self._ik(R1, prev, guard)
        except UnreachableError:  # not expected after saturate(); bisect like a singularity
            theta, reset, kappa = None, False, math.inf
        if not kappa > self.max_condition:  # within the bound, or nan (no guard)
            return R1, theta, tilt_lim, False, kappa, reset
        # Dexterity guard: the largest tilt at this azimuth and spin with kappa within
        # the bound (kappa grows with the tilt; the home pose is within it).
        a, psi, b = wk.tilt_torsion(R1)
        lo, hi = 0.0, psi
        best = None
        for _ in range(_BISECTIONS):
            mid = 0.5 * (lo + hi)
            Rm = wk.from_tilt_torsion(a, mid, b)
            try:
                th, rs, k = self._ik(Rm, prev)
            except UnreachableError:
                k = math.inf
            if k <= self.max_condition:
                lo, best = mid, (Rm, th, k, rs)
            else:
                hi = mid
        if best is None:  # pragma: no cover - tilt 0 is within the bound (checked)
            Rm = wk.from_tilt_torsion(a, 0.0, b)
            th, rs, k = self._ik(Rm, prev)
            best = (Rm, th, k, rs)
        Rm, th, k, rs = best
        return Rm, th, tilt_lim, True, k, rs

    # -- the governor ---------------------------------------------------------------
    def _bound(self, tau: float, theta, d, dd, command: Command,
               preview: Preview | None) -> tuple[float, float]:
        """The governor's bound on the pace, and its braking rate (module docstring,
        item 5).

        The pace may be at most the cap here and, for each look-ahead sample j, at
        most sqrt(cap_j^2 + 2 b (tau_j - tau)): slowing down at |dsigma/dt| <= b,
        d(sigma^2)/dtau = 2 dsigma/dt, so from there the pace can still be brought
        down to cap_j by tau_j. b = brake_fraction max_accel / max|theta'| over
        the window (1/s)."""
        gov = self.governor
        pv = self._preview
        taus, caps, rates = pv.update(tau, theta, command, preview)
        d, dd = d.tolist(), dd.tolist()
        bound = gov.cap(d, dd, self.max_rate, self.max_accel)
        if bound == 1.0 and not pv.short and self.speed == 1.0:
            return 1.0, math.inf  # nothing here or ahead to slow down for
        here = max(abs(x) for x in d)
        top = max(here, float(rates.max())) if rates.size else here
        brake = gov.brake_fraction * self.max_accel / top if top > 0.0 else math.inf
        if pv.short and math.isfinite(brake):
            bound = min(bound, float(np.sqrt(caps * caps + 2.0 * brake * (taus - tau)).min()))
        return max(gov.min_speed, bound), brake

    def _advance(self, bound: float, brake: float) -> None:
        """Move the pace towards ``bound`` at no more than ``brake`` and advance the
        lag. (Braking harder when over the bound, e.g. between two look-ahead samples
        where the cap dips below their interpolation, costs more acceleration in
        theta' dsigma/dt than the few per cent of excess curvature it removes.)"""
        gov, h, speed = self.governor, self.step, self.speed
        step = brake * h
        nxt = max(gov.min_speed, min(max(bound, speed - step), speed + step, 1.0))
        self._speed_rate = (nxt - speed) / h
        self.speed = nxt
        if nxt != 1.0 or self.lag:
            self.lag += (1.0 - nxt) * h

    # -- set-points -----------------------------------------------------------------
    def plan(self, t: float, command: Command, preview: Preview | None = None) -> Setpoint:
        """The set-points for time ``t``; advances the branch rule to them.

        Args:
            t: the control instant (s).
            command: ``command(tau) -> (delta_r, delta_d, spin)`` (rad), a function of
                the mission time. It is evaluated at tau = :meth:`mission_time` (``t``
                without a governor) and ``tau + h``, and at ``tau - h`` unless the
                previous call was for ``tau - h`` (then its set-point is the past
                point of the difference: the path actually commanded).
            preview: the same law with the spin rate in place of the spin angle, for
                the governor's look-ahead (:class:`_Preview`); without one it samples
                ``command`` ahead, which suits a command that is one function of time.
        """
        h = self.step
        prev = self._prev
        tau = self.mission_time(t)
        speed = self.speed
        Rd = self.desired(*command(tau))
        R0, th0, tilt_lim, dex_lim, kappa, reset = self.limit(Rd, prev)
        # The neighbours get the dexterity guard only near its bound (where it could
        # act within h), so that the differenced rates are those of the limited path.
        near = dex_lim or kappa > 0.9 * self.max_condition
        last = self._last
        span = 2.0 * h  # mission time from the point behind to the point ahead
        Rp, thp, *_ = self.limit(self.desired(*command(tau + h)), th0, guard=near)
        if last is not None and abs(tau - h - last[0]) <= 1e-9 * max(1.0, abs(tau)):
            Rm, thm = last[1], last[2]
            d = (thp - thm) / (2.0 * h)  # dtheta/dtau
            dd = (thp - 2.0 * th0 + thm) / (h * h)
        elif self.governor is not None and last is not None and 0.0 < tau - last[0] < h:
            # Governed: the last set-point is tau - sigma h back. Three-point
            # differences on the uneven spacing (h1 behind, h ahead), one IK fewer.
            Rm, thm = last[1], last[2]
            h1 = tau - last[0]
            span = h1 + h
            den = h1 * h * span
            d = (h1 * h1 * thp - h * h * thm - (h1 * h1 - h * h) * th0) / den
            dd = 2.0 * (h1 * thp - span * th0 + h * thm) / den
        else:
            Rm, thm, *_ = self.limit(self.desired(*command(tau - h)), th0, guard=near)
            d = (thp - thm) / (2.0 * h)
            dd = (thp - 2.0 * th0 + thm) / (h * h)
        rate, accel = d, dd
        axis_rate = (Rp[:, 2] - Rm[:, 2]) / span
        self._prev = th0
        first = self._last is None
        self._last = (float(tau), R0, th0)
        if self.governor is not None:
            bound, brake = self._bound(tau, th0, d, dd, command, preview)
            if first and bound < 1.0:
                # A mission may begin with more than the joints can do; there is no
                # motion yet to slow down: start at the bound.
                speed = self.speed = bound
            if speed != 1.0 or self._speed_rate != 0.0:  # (at 1: the plain path, exactly)
                rate = d * speed
                accel = dd * (speed * speed) + d * self._speed_rate
                axis_rate = axis_rate * speed
            self._advance(bound, brake)
        rate_lim = bool(np.abs(rate).max() > self.max_rate
                        or np.abs(accel).max() > self.max_accel)
        if rate_lim:
            c = self.clip
            rate = np.clip(rate, -c * self.max_rate, c * self.max_rate)
            accel = np.clip(accel, -c * self.max_accel, c * self.max_accel)
        if self.spin_mode == "paper":
            R_desired = orientation_fast(*command(tau))
        else:
            R_desired = Rd
        return Setpoint(
            t=float(t),
            theta=th0,
            rate=rate,
            accel=accel,
            R=R0,
            R_desired=R_desired,
            axis_rate=axis_rate,
            condition=kappa,
            tilt_limited=bool(tilt_lim),
            dexterity_limited=bool(dex_lim),
            rate_limited=rate_lim,
            branch_reset=bool(reset),
            mission_time=float(tau),
            speed=float(speed),
        )


# ------------------------------------------------------------------------------------
# The propeller-axis error of the paper's section 6.1
# ------------------------------------------------------------------------------------
class AxisPlaneError:
    """The propeller-axis error of paper section 6.1, as a signed angle.

    The paper measures the error of the screw axis "as the separation from the planar
    surface on which lies the ideal trajectory and the axis of the screw". Here:

    * the ideal trajectory is the commanded duct axis n*(t) = R(t) z (a unit vector
      through the mechanism centre O; the propeller vertex, where the screw axis meets
      the hub, moves on a sphere about O along it);
    * its plane at time t is the plane through O that contains n* and its velocity
      n*' (the osculating plane of the path of n*). For a sinusoidal law in one plane,
      e.g. ``delta_d = A sin(w t)``, this is that fixed plane;
    * the error is the angle of the actual screw axis n out of that plane,
      ``e_perp = asin(n . m)``, m = n* x n*' / |n* x n*'| (deg, signed), with the
      sign of m kept continuous (m is flipped when it would turn by more than
      90 deg, as at the reversals of a sinusoid where n*' changes sign);
    * ``e_along = atan2(n . t, n . n*)``, t = n*'/|n*'|, is the lag along the path,
      the part the plane measure leaves out.

    While the ideal axis is at rest (|n*'| below ``rest_rate``) the last plane is
    kept; before the axis has ever moved there is no plane and ``e_perp`` is the whole
    angle between n and n* (unsigned), ``e_along`` zero.

    Args:
        rest_rate: |n*'| (1/s) below which the axis counts as at rest.
    """

    def __init__(self, rest_rate: float = 1e-4):
        self.rest_rate = float(rest_rate)
        self.normal: np.ndarray | None = None

    def __call__(self, n_ref, n_ref_rate, n) -> tuple[float, float]:
        """(e_perp, e_along) in deg for the commanded axis, its rate and the actual axis."""
        # Scalar arithmetic on 3-vectors (numpy's cross and norm cost tens of us each;
        # this runs once per logged row).
        r = [float(x) for x in n_ref]
        w = [float(x) for x in n_ref_rate]
        n = [float(x) for x in n]
        along_r = _dot(w, r)
        tangent = [w[i] - along_r * r[i] for i in range(3)]
        speed = math.sqrt(_dot(tangent, tangent))
        if speed > self.rest_rate:
            m = cross(r, [x / speed for x in tangent])
            if self.normal is not None and _dot(m, self.normal) < 0.0:
                m = [-x for x in m]
            self.normal = np.array(m)
        if self.normal is None:
            c = min(max(_dot(n, r), -1.0), 1.0)
            k = cross(r, n)
            return math.degrees(math.atan2(math.sqrt(_dot(k, k)), c)), 0.0
        m = self.normal.tolist()
        t = cross(m, r)
        perp = math.degrees(math.asin(min(max(_dot(n, m), -1.0), 1.0)))
        along = math.degrees(math.atan2(_dot(n, t), _dot(n, r)))
        return perp, along


def _dot(a, b) -> float:
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
