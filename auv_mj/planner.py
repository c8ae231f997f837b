"""Path planning for the wrist: thrust direction and duct spin -> actuator set-points.

Paper section 5.1 (Cavallo, Michelini & Filaretov 2004): the desired orientation of the
thrust is turned into the motion laws of the three actuators by the inverse kinematics.
:class:`WristPlanner` does this once per control period:

1. **Desired orientation** from the thrust pan ``delta_r``, tilt ``delta_d`` (paper
   eq. 3.5, :func:`auv_mj.wrist.orientation`) and the duct spin angle ``spin``, in one
   of two spin modes (:data:`SPIN_MODES`):

   * ``"axis"``: the duct spins about its own (tilted) axis,
     ``R = orientation(dr, dd, spin) = orientation(dr, dd, 0) @ rot_z(spin)``. This
     takes unequal actuator motions when the duct is tilted;
   * ``"paper"``: the paper's simple version, the same angle added to all three
     actuators, ``R = precess(orientation(dr, dd, 0), spin) = rot_z(spin) @ R0``. It
     is a spin only at zero tilt; a tilted duct axis then *precesses* about the
     actuator axis at the spin rate (physics-references section 0, item 3). The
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
   servo, whose errors then carry the real mechanism towards singular poses (measured:
   kappa above 2000 at 52 deg of tilt); the planner flags it but does not prevent it (a
   joint-space rate limiter made it worse: lagging set-points cut corners in joint
   space, off the IK path).

Frames: orientations are in the wrist base frame W (:mod:`auv_mj.wrist`), angles in
rad, times in s. Numpy and the wrist kinematics only; no MuJoCo.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from auv_mj import wrist as wk
from auv_mj.wrist import SphericalWrist, UnreachableError

__all__ = [
    "SPIN_MODES",
    "Setpoint",
    "WristPlanner",
    "AxisPlaneError",
    "condition_number",
    "jacobian_fast",
    "orientation_fast",
]

SPIN_MODES = ("axis", "paper")
"""``"axis"``: spin about the duct's own axis (through the IK); ``"paper"``: the same
angle added to all three actuators (a precession when tilted)."""

_TWO_PI = 2.0 * math.pi
_BISECTIONS = 30  # tilt bisection steps of the dexterity guard (2^-30 of the tilt)

Command = Callable[[float], tuple[float, float, float]]
"""``command(t) -> (delta_r, delta_d, spin)`` in rad: the thrust law and spin angle."""


# ------------------------------------------------------------------------------------
# Fast float kernels (the planner runs three IKs per control period)
# ------------------------------------------------------------------------------------
def orientation_fast(delta_r: float, delta_d: float, spin: float = 0.0) -> np.ndarray:
    """:func:`auv_mj.wrist.orientation` in plain floats (the same to 1e-15, faster).

    ``R_BODY_WRIST.T @ rot_z(dr) @ rot_y(-dd) @ rot_x(spin) @ R_BODY_WRIST``, written
    out: m = rot_z(dr) rot_y(-dd) rot_x(spin) in the hull frame, then the change of
    basis x_W = -z_b, y_W = y_b, z_W = x_b.
    """
    ca, sa = math.cos(delta_r), math.sin(delta_r)
    cd, sd = math.cos(delta_d), math.sin(delta_d)
    cs, ss = math.cos(spin), math.sin(spin)
    casd, sasd = ca * sd, sa * sd
    m00, m01, m02 = ca * cd, -sa * cs - casd * ss, sa * ss - casd * cs
    m10, m11, m12 = sa * cd, ca * cs - sasd * ss, -ca * ss - sasd * cs
    m20, m21, m22 = sd, cd * ss, cd * cs
    return np.array(
        [[m22, -m21, -m20], [-m12, m11, m10], [-m02, m01, m00]]
    )


def _precess(R: np.ndarray, D: float) -> np.ndarray:
    """rot_z(D) @ R."""
    c, s = math.cos(D), math.sin(D)
    out = R.copy()
    out[0] = c * R[0] - s * R[1]
    out[1] = s * R[0] + c * R[1]
    return out


def condition_number(wrist: SphericalWrist, theta, R) -> float:
    """kappa = cond_2(J), J = A^-1 B (as :meth:`SphericalWrist.condition_number`).

    Closed form: the eigenvalues of the symmetric J^T J by the trigonometric method,
    kappa = sqrt(lambda_max / lambda_min). ``inf`` at a serial (B_ii = 0) or parallel
    (det A = 0) singularity. Accurate where it matters (kappa below about 1e5); about
    6x cheaper than the SVD route.
    """
    A, b = wrist._A_b(theta, R)
    return _kappa(A, b)


def _jacobian(A, b):
    """J = A^-1 diag(b) as 9 floats (row-major), or None when det A ~ 0."""
    (a00, a01, a02), (a10, a11, a12), (a20, a21, a22) = A
    # adj(A) columns: a1 x a2, a2 x a0, a0 x a1 (A^-1 = adj / det)
    c00, c01, c02 = a11 * a22 - a12 * a21, a12 * a20 - a10 * a22, a10 * a21 - a11 * a20
    c10, c11, c12 = a21 * a02 - a22 * a01, a22 * a00 - a20 * a02, a20 * a01 - a21 * a00
    c20, c21, c22 = a01 * a12 - a02 * a11, a02 * a10 - a00 * a12, a00 * a11 - a01 * a10
    det = a00 * c00 + a01 * c01 + a02 * c02
    if not abs(det) > 1e-12:  # rows of A have norm <= 1: det A is scale-free here
        return None
    b0, b1, b2 = b[0] / det, b[1] / det, b[2] / det
    # Column j of J is b_j times column j of A^-1 (the j-th cross product).
    return (c00 * b0, c10 * b1, c20 * b2,
            c01 * b0, c11 * b1, c21 * b2,
            c02 * b0, c12 * b1, c22 * b2)


def jacobian_fast(wrist: SphericalWrist, theta, R) -> np.ndarray:
    """:meth:`SphericalWrist.jacobian` (omega = J thetadot) in plain floats, without
    its SVD singularity check; raises :class:`auv_mj.wrist.SingularityError` when
    det A ~ 0."""
    J = _jacobian(*wrist._A_b(theta, R))
    if J is None:
        raise wk.SingularityError("parallel (Type II) singularity: det A ~ 0")
    return np.array(J).reshape(3, 3)


def _kappa(A, b) -> float:
    """kappa from the rows of A and the diagonal of B (see :func:`condition_number`)."""
    J = _jacobian(A, b)
    if J is None:
        return math.inf
    j00, j01, j02, j10, j11, j12, j20, j21, j22 = J
    # M = J^T J (symmetric)
    m00 = j00 * j00 + j10 * j10 + j20 * j20
    m11 = j01 * j01 + j11 * j11 + j21 * j21
    m22 = j02 * j02 + j12 * j12 + j22 * j22
    m01 = j00 * j01 + j10 * j11 + j20 * j21
    m02 = j00 * j02 + j10 * j12 + j20 * j22
    m12 = j01 * j02 + j11 * j12 + j21 * j22
    q = (m00 + m11 + m22) / 3.0
    if not q > 0.0:
        return math.inf
    p1 = m01 * m01 + m02 * m02 + m12 * m12
    d0, d1, d2 = m00 - q, m11 - q, m22 - q
    p2 = d0 * d0 + d1 * d1 + d2 * d2 + 2.0 * p1
    if p2 <= (1e-15 * q) ** 2:
        return 1.0
    p = math.sqrt(p2 / 6.0)
    # det((M - q I) / p) / 2 = cos(3 phi)
    detB = (
        d0 * (d1 * d2 - m12 * m12) - m01 * (m01 * d2 - m12 * m02) + m02 * (m01 * m12 - d1 * m02)
    ) / (p * p * p)
    phi = math.acos(max(-1.0, min(1.0, 0.5 * detB))) / 3.0
    lmax = q + 2.0 * p * math.cos(phi)
    lmin = q + 2.0 * p * math.cos(phi + _TWO_PI / 3.0)
    if not lmin > 1e-12 * lmax:
        return math.inf
    return math.sqrt(lmax / lmin)


# ------------------------------------------------------------------------------------
# The planner
# ------------------------------------------------------------------------------------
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
        self._sign = -wrist.mode  # sign of B_ii in the working mode
        self.reset(home if theta0 is None else theta0)

    def reset(self, theta) -> None:
        """Continue the branch rule from the actuator angles ``theta`` (rad)."""
        self._prev = np.asarray(theta, dtype=float).reshape(3).copy()
        self._last = None  # (t, R, theta) of the last set-point

    @property
    def theta(self) -> np.ndarray:
        """The last set-point angles (rad)."""
        return self._prev.copy()

    # -- orientation ----------------------------------------------------------------
    def desired(self, delta_r: float, delta_d: float, spin: float) -> np.ndarray:
        """The orientation the actuators are asked to reach, before the limits."""
        if self.spin_mode == "axis":
            return orientation_fast(delta_r, delta_d, spin)
        return _precess(orientation_fast(delta_r, delta_d, 0.0), spin)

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
        A, b = wr._A_b(theta, R)
        reset = not all(bi * self._sign > 0.0 for bi in b)
        if reset:
            # The nearest root is not the working mode: take the working-mode root, on
            # the turn nearest the previous angle.
            root = wr.ik(R)
            theta = root + _TWO_PI * np.round((prev - root) / _TWO_PI)
            A, b = wr._A_b(theta, R)
        return theta, reset, _kappa(A, b)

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

    # -- set-points -----------------------------------------------------------------
    def plan(self, t: float, command: Command) -> Setpoint:
        """The set-points for time ``t``; advances the branch rule to them.

        Args:
            t: the control instant (s).
            command: ``command(tau) -> (delta_r, delta_d, spin)`` (rad). It is
                evaluated at ``t`` and ``t + h``, and at ``t - h`` unless the previous
                call was for ``t - h`` (then its set-point is the past point of the
                difference: the path actually commanded).
        """
        h = self.step
        prev = self._prev
        Rd = self.desired(*command(t))
        R0, th0, tilt_lim, dex_lim, kappa, reset = self.limit(Rd, prev)
        # The neighbours get the dexterity guard only near its bound (where it could
        # act within h), so that the differenced rates are those of the limited path.
        near = dex_lim or kappa > 0.9 * self.max_condition
        last = self._last
        if last is not None and abs(t - h - last[0]) <= 1e-9 * max(1.0, abs(t)):
            Rm, thm = last[1], last[2]
        else:
            Rm, thm, *_ = self.limit(self.desired(*command(t - h)), th0, guard=near)
        Rp, thp, *_ = self.limit(self.desired(*command(t + h)), th0, guard=near)
        rate = (thp - thm) / (2.0 * h)
        accel = (thp - 2.0 * th0 + thm) / (h * h)
        self._prev = th0
        self._last = (float(t), R0, th0)
        rate_lim = bool(np.abs(rate).max() > self.max_rate
                        or np.abs(accel).max() > self.max_accel)
        if rate_lim:
            c = self.clip
            rate = np.clip(rate, -c * self.max_rate, c * self.max_rate)
            accel = np.clip(accel, -c * self.max_accel, c * self.max_accel)
        if self.spin_mode == "paper":
            R_desired = orientation_fast(*command(t))
        else:
            R_desired = Rd
        return Setpoint(
            t=float(t),
            theta=th0,
            rate=rate,
            accel=accel,
            R=R0,
            R_desired=R_desired,
            axis_rate=(Rp[:, 2] - Rm[:, 2]) / (2.0 * h),
            condition=kappa,
            tilt_limited=bool(tilt_lim),
            dexterity_limited=bool(dex_lim),
            rate_limited=rate_lim,
            branch_reset=bool(reset),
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
        n_ref = np.asarray(n_ref, dtype=float)
        rate = np.asarray(n_ref_rate, dtype=float)
        n = np.asarray(n, dtype=float)
        tangent = rate - (rate @ n_ref) * n_ref
        speed = float(np.linalg.norm(tangent))
        if speed > self.rest_rate:
            m = np.cross(n_ref, tangent / speed)
            if self.normal is not None and float(m @ self.normal) < 0.0:
                m = -m
            self.normal = m
        if self.normal is None:
            c = float(np.clip(n @ n_ref, -1.0, 1.0))
            return math.degrees(math.atan2(float(np.linalg.norm(np.cross(n_ref, n))), c)), 0.0
        m = self.normal
        t = np.cross(m, n_ref)
        perp = math.degrees(math.asin(float(np.clip(n @ m, -1.0, 1.0))))
        along = math.degrees(math.atan2(float(n @ t), float(n @ n_ref)))
        return perp, along
