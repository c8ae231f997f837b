"""Kinematics of the coaxial 3-RRR spherical parallel wrist that points the duct.

The wrist is a spherical parallel mechanism (SPM) with three RRR legs. Every joint
axis passes through the mechanism centre O, so the platform (the duct) can only
rotate about O. This layout is *coaxial*: all three actuator axes coincide
(beta1 = 0), and the distal axes lie in the platform plane 120 deg apart
(beta2 = 90 deg). The actuators can therefore turn without limit.
docs/physics.md 2 gives the derivations and the checked numbers.
This module uses numpy only and never imports mujoco.

Frames and units
----------------
All angles are in radians. Rotation matrices act on column vectors
(``v_parent = R @ v_child``), as in :mod:`auv_mj.base.frames`.

* **Hull body frame b**: x forward, y left, z up (FLU).
* **Wrist base frame W**: its z axis is the common actuator axis and points forward
  along the hull. In hull coordinates z_W = x_b, y_W = y_b and x_W = -z_b, so
  ``R_BODY_WRIST = [[0, 0, 1], [0, 1, 0], [-1, 0, 0]]``. Its columns are x_W, y_W
  and z_W.
* **Platform (duct) frame P**: R = R_WP is its orientation in W. The platform
  normal n = R z (third column of R) is the duct and thrust axis. At home, R = I and
  the duct points along the actuator axis.

Geometry (all unit vectors through O, in W)::

    u    = [0, 0, 1]                               actuator axis of every leg
    w_i  = [s1 cos(theta_i), s1 sin(theta_i), c1]  intermediate axis
    v_i  = R v_i0,  v_i0 = [cos(eta_i), sin(eta_i), 0],  eta_i = 0, 120, 240 deg
    n    = R z                                     platform normal (duct axis)
    closure:  w_i . v_i = cos(alpha2)              (i = 0, 1, 2)

with s1 = sin(alpha1) and c1 = cos(alpha1).

alpha1 is the arc of the proximal link (u to w_i) and alpha2 the arc of the distal
link (w_i to v_i).

Inverse kinematics (closed form, two roots per leg). Tursynbek, Niyetkaliyev and
Shintemirov solve the coaxial SPM this way ("Computation of unique kinematic
solutions of a spherical parallel manipulator with coaxial input shafts", IEEE
CASE 2019; venue and pages are unchecked, see docs/physics.md 2.2)::

    A_i cos(theta_i) + B_i sin(theta_i) = C_i
    A_i = s1 v_ix,   B_i = s1 v_iy,   C_i = cos(alpha2) - c1 v_iz
    theta_i = atan2(B_i, A_i) +/- acos(C_i / sqrt(A_i^2 + B_i^2))

Leg i can reach the pose iff C_i^2 <= A_i^2 + B_i^2. Equivalently, the angle
gamma_i between z and v_i satisfies
|alpha1 - alpha2| <= gamma_i <= min(alpha1 + alpha2, 2 pi - alpha1 - alpha2).

Velocities. Gosselin & Angeles, "The optimum kinematic design of a spherical
three-degree-of-freedom parallel manipulator", ASME J. Mech. Transm. Autom. Des.
111(2), 1989. Differentiate w_i . v_i = cos(alpha2) with w_i' = theta_i' (u x w_i)
and v_i' = omega x v_i::

    A omega = B thetadot,   A rows (w_i x v_i),   B = diag((u x w_i) . v_i)
    J = A^-1 B              (omega = J thetadot)

omega is the angular velocity of P relative to W, written in W (R' = [omega]x R).

det B = 0 is a serial (Type I) singularity: a leg is stretched or folded, and its two
IK roots merge. det A = 0 is a parallel (Type II) singularity. At home,
B = -mode * sqrt(s1^2 - cos^2 alpha2) * I, and cond(J) = max(r, 1/r) with
r = sqrt(2) sqrt(sin^2 alpha1 - cos^2 alpha2) / cos(alpha1). When alpha1 = 90 deg,
det A = 0 at home for any alpha2, so such designs are rejected.

Working mode. Write theta_i = atan2(B_i, A_i) + delta_i. Then
(u x w_i) . v_i = -sqrt(A_i^2 + B_i^2) sin(delta_i). The root
``theta_i = atan2(B_i, A_i) + mode * acos(...)`` therefore gives
B_ii = -mode * |B_ii|, the sign B_ii has at home. So the ``mode`` root is the one
reached continuously from home without crossing a Type I singularity.
``mode = +1`` is the "+" root of docs/physics.md 2.2 (theta_i = eta_i + 90 deg
at home when alpha2 = 90 deg).

Forward kinematics (docs/physics.md 2.3). This is Newton's method on SO(3) with a
left perturbation R <- exp([d]x) R. The residual is
f_i(R) = w_i . R v_i0 - cos(alpha2).
Its change is df_i = w_i . (d x v_i) = d . (v_i x w_i) = -(w_i x v_i) . d, so the
Newton step solves A d = f, with A as above. The starting guess selects the
assembly mode. Up to 8 assembly modes exist (Gosselin, Sefrioui & Richard, ASME J.
Mech. Des. 116, 1994).

Tilt and torsion. Bonev & Gosselin, "Singularity loci of spherical parallel
mechanisms", IEEE ICRA 2005, write R = Rz(a) Ry(psi) Rz(b). psi is the tilt of n
away from z, and a is the azimuth of the tilt. b is the spin of the platform about
its own normal. Bonev's torsion is sigma = a + b. Every u_i = z, so changing a only
shifts all theta_i by a. Rotating all actuators by the same D maps R to Rz(D) R
(:func:`precess`). That is a precession of the tilted duct axis about the actuator
axis. It is not a spin about the duct axis (:func:`spin_about_axis`), which needs
unequal actuator motion (docs/physics.md 0).

Thrust-angle convention (:func:`orientation`). This is Cavallo, Michelini &
Filaretov 2004, eq. 3.5. In the hull frame the thrust direction is
d_b = [cos(dd) cos(dr), cos(dd) sin(dr), sin(dd)]. dr = delta_r pans the thrust
about hull z. dd = delta_d tilts it, and a positive dd points the thrust towards
hull +z. The duct frame in the hull frame is
R_b = rot_z(dr) @ rot_y(-dd) @ rot_x(spin). Its x axis is d_b, and ``spin`` turns
the duct about its own axis. The platform orientation in W is
R = R_BODY_WRIST.T @ R_b @ R_BODY_WRIST. Then R @ z == R_BODY_WRIST.T @ d_b,
orientation(0, 0, 0) = I, and
orientation(dr, dd, s) = orientation(dr, dd, 0) @ rot_z(s).
"""

from __future__ import annotations

import math

import numpy as np

from auv_mj.base.frames import (
    as_rotation,
    cross,
    orientation,
    rot_z,
    thrust_angles,
    wrap_closed,
)
from auv_mj.kinematics.errors import (
    ConvergenceError,
    SingularityError,
    UnreachableError,
)
from auv_mj.kinematics.kernels import exp_so3_fast

__all__ = [
    "ETA",
    "SphericalWrist",
    "from_tilt_torsion",
    "precess",
    "spin_about_axis",
    "tilt",
    "tilt_torsion",
]

ETA = np.deg2rad([0.0, 120.0, 240.0])
"""Azimuths eta_i (rad) of the distal joint axes v_i0 in the platform plane."""
ETA.flags.writeable = False

_COS_ETA = tuple(math.cos(e) for e in ETA)
_SIN_ETA = tuple(math.sin(e) for e in ETA)
_TWO_PI = 2.0 * math.pi
_REACH_TOL = 1e-12  # slack on C_i^2 <= A_i^2 + B_i^2
_SINGULAR_COND = 1e12  # cond_2(A) above this counts as a parallel singularity


def _as_angles(theta) -> list[float]:
    t = np.asarray(theta, dtype=float).reshape(-1)
    if t.shape != (3,):
        raise ValueError(f"expected 3 actuator angles, got shape {np.shape(theta)}")
    return t.tolist()


# ----------------------------------------------------------------------------------
# Orientation parameterizations (pure functions; also exposed on SphericalWrist)
# ----------------------------------------------------------------------------------


def tilt(R) -> float:
    """Tilt (rad, in [0, pi]): the angle between the duct axis n = R z and z_W."""
    R = as_rotation(R)
    return math.atan2(math.hypot(R[0, 2], R[1, 2]), R[2, 2])


def from_tilt_torsion(a: float, psi: float, b: float) -> np.ndarray:
    """Tilt-and-torsion rotation R = Rz(a) Ry(psi) Rz(b) (Bonev & Gosselin 2005).

    Args:
        a: Azimuth (rad) of the tilt direction, measured in the W xy plane from x_W.
        psi: Tilt (rad) of the platform normal away from z_W.
        b: Spin (rad) of the platform about its own normal.

    Returns:
        The 3x3 rotation matrix.
    """
    # rot_z(a) @ rot_y(psi) @ rot_z(b), each product summed in index order in scalar
    # arithmetic: the compiled planner (auv_mj/control/_c/planner.c) repeats it to the
    # bit, which numpy's matmul (BLAS: rounding that depends on the build and the CPU)
    # would not allow.
    ca, sa = math.cos(a), math.sin(a)
    cp, sp = math.cos(psi), math.sin(psi)
    cb, sb = math.cos(b), math.sin(b)
    za = ((ca, -sa, 0.0), (sa, ca, 0.0), (0.0, 0.0, 1.0))
    yp = ((cp, 0.0, sp), (0.0, 1.0, 0.0), (-sp, 0.0, cp))
    zb = ((cb, -sb, 0.0), (sb, cb, 0.0), (0.0, 0.0, 1.0))
    return np.array(_mat3(_mat3(za, yp), zb))


def _mat3(A, B) -> list[list[float]]:
    """A @ B for 3x3 nested sequences of floats, c_ij = a_i0 b_0j + a_i1 b_1j + a_i2 b_2j
    left to right."""
    return [[A[i][0] * B[0][j] + A[i][1] * B[1][j] + A[i][2] * B[2][j] for j in range(3)]
            for i in range(3)]


def tilt_torsion(R) -> tuple[float, float, float]:
    """Decompose R = Rz(a) Ry(psi) Rz(b).

    Args:
        R: Rotation matrix (3x3).

    Returns:
        (a, psi, b) in rad, with psi in [0, pi] and a, b in [-pi, pi]. At psi = 0
        only a + b is defined. Then a = 0 is returned and b carries the whole
        rotation about z.
    """
    R = as_rotation(R)
    s_psi = math.hypot(R[0, 2], R[1, 2])
    psi = math.atan2(s_psi, R[2, 2])
    if s_psi < 1e-14:
        if R[2, 2] > 0.0:  # Rz(a + b)
            return 0.0, psi, math.atan2(R[1, 0], R[0, 0])
        # psi = pi: Rz(a) Ry(pi) Rz(b) has [R00, R01] = [-cos(a - b), sin(b - a)].
        return 0.0, psi, math.atan2(R[0, 1], -R[0, 0])
    a = math.atan2(R[1, 2], R[0, 2])
    b = math.atan2(R[2, 1], -R[2, 0])
    return a, psi, b


def spin_about_axis(R, angle: float) -> np.ndarray:
    """Spin the platform by ``angle`` (rad) about its own normal: ``R @ rot_z(angle)``.

    The duct axis n = R z does not move. In actuator space this takes unequal motions
    of the three actuators. Rotating all of them by the same angle is :func:`precess`.
    """
    return as_rotation(R) @ rot_z(angle)


def precess(R, D: float) -> np.ndarray:
    """Rotate the platform by ``D`` (rad) about the actuator axis: ``rot_z(D) @ R``.

    Adding the same D to all three actuator angles gives exactly this motion
    (docs/physics.md 0). A tilted duct axis then precesses about z_W
    rather than spinning about itself. ``ik(precess(R, D)) = ik(R) + D`` (mod 2 pi;
    exactly with ``prev=ik(R)`` while D is smaller than the gap to the other root).
    """
    return rot_z(D) @ as_rotation(R)


# ----------------------------------------------------------------------------------
# The mechanism
# ----------------------------------------------------------------------------------


class SphericalWrist:
    """Coaxial 3-RRR spherical parallel wrist (beta1 = 0, beta2 = 90 deg).

    Instances are immutable: the design parameters are read-only properties.

    Args:
        alpha1: Proximal link arc (rad), u to w_i, with 0 < alpha1 < pi/2.
        alpha2: Distal link arc (rad), w_i to v_i, with 0 < alpha2 <= pi/2 and
            alpha1 + alpha2 > pi/2 (otherwise the home pose is unreachable or
            serially singular).
        mode: +1 or -1. This is the working mode (sign of the IK root) at home.
            +1 is the "+" root of docs/physics.md 2.2.
        max_tilt: Tilt limit (rad) used by :meth:`saturate`. It must satisfy
            0 < max_tilt <= reachable_tilt. The default is reachable_tilt - 1 deg,
            or half of reachable_tilt when that is below 2 deg.

    Raises:
        ValueError: If a parameter is out of range.
    """

    __slots__ = (
        "_a1",
        "_a2",
        "_mode",
        "_s1",
        "_c1",
        "_ca2",
        "_max_tilt",
        "_psi_ik",
        "_home",
    )

    def __init__(self, alpha1: float, alpha2: float, mode: int = +1, *, max_tilt=None):
        a1 = float(alpha1)
        a2 = float(alpha2)
        if not (math.isfinite(a1) and math.isfinite(a2)):
            raise ValueError(
                f"alpha1 and alpha2 must be finite, got {alpha1!r}, {alpha2!r}"
            )
        if a1 >= 0.5 * math.pi - 1e-12:
            raise ValueError(
                f"alpha1 = {math.degrees(a1):.6g} deg is not allowed: alpha1 must be "
                "below 90 deg. At alpha1 = 90 deg every w_i and v_i lies in the base "
                "xy plane at home, so all rows of A = [w_i x v_i] are parallel to z "
                "and det A = 0. The home pose (duct axis along the actuator axis) is "
                "then a parallel (Type II) singularity, and the duct cannot be "
                "controlled there."
            )
        if a1 <= 0.0:
            raise ValueError(
                f"alpha1 must be in (0, 90) deg, got {math.degrees(a1):.6g} deg"
            )
        if not (0.0 < a2 <= 0.5 * math.pi + 1e-15):
            raise ValueError(
                f"alpha2 must be in (0, 90] deg, got {math.degrees(a2):.6g} deg"
            )
        if a1 + a2 <= 0.5 * math.pi + 1e-12:
            raise ValueError(
                f"alpha1 + alpha2 = {math.degrees(a1 + a2):.6g} deg must exceed "
                "90 deg: otherwise cos(alpha2) >= sin(alpha1), and the home pose is "
                "either unreachable or a Type I singularity (every leg stretched)"
            )
        if mode not in (1, -1):
            raise ValueError(f"mode must be +1 or -1, got {mode!r}")
        self._a1 = a1
        self._a2 = a2
        self._mode = int(mode)
        self._s1 = math.sin(a1)
        self._c1 = math.cos(a1)
        self._ca2 = math.cos(a2)
        self._psi_ik = min(0.5 * math.pi - abs(a1 - a2), a1 + a2 - 0.5 * math.pi)
        if max_tilt is None:
            one_deg = math.radians(1.0)
            mt = (
                self._psi_ik - one_deg
                if self._psi_ik > 2.0 * one_deg
                else 0.5 * self._psi_ik
            )
        else:
            mt = float(max_tilt)
            if not (0.0 < mt <= self._psi_ik):
                raise ValueError(
                    f"max_tilt = {math.degrees(mt):.6g} deg must be in "
                    f"(0, reachable_tilt = {math.degrees(self._psi_ik):.6g} deg]"
                )
        self._max_tilt = mt
        delta = self._mode * math.acos(min(1.0, self._ca2 / self._s1))
        self._home = tuple(wrap_closed(float(e) + delta) for e in ETA)

    # -- read-only parameters -------------------------------------------------------
    @property
    def alpha1(self) -> float:
        """Proximal link arc (rad)."""
        return self._a1

    @property
    def alpha2(self) -> float:
        """Distal link arc (rad)."""
        return self._a2

    @property
    def mode(self) -> int:
        """Working mode at home, +1 or -1."""
        return self._mode

    @property
    def max_tilt(self) -> float:
        """Tilt limit (rad) applied by :meth:`saturate`."""
        return self._max_tilt

    @property
    def reachable_tilt(self) -> float:
        """psi_IK (rad): the largest tilt reachable at every spin (docs/physics.md 2.6).

        psi_IK = min(pi/2 - |alpha1 - alpha2|, alpha1 + alpha2 - pi/2), which is
        alpha1 when alpha2 = 90 deg. It is a pure IK limit. For some designs, e.g.
        (75, 75) deg or (70, 90) deg, a Type II singularity lies inside this cone.
        """
        return self._psi_ik

    def __repr__(self) -> str:
        return (
            f"SphericalWrist(alpha1={self._a1!r}, alpha2={self._a2!r}, "
            f"mode={self._mode:+d}, max_tilt={self._max_tilt!r})"
        )

    def __eq__(self, other) -> bool:
        if not isinstance(other, SphericalWrist):
            return NotImplemented
        return (self._a1, self._a2, self._mode, self._max_tilt) == (
            other._a1,
            other._a2,
            other._mode,
            other._max_tilt,
        )

    def __hash__(self) -> int:
        return hash((self._a1, self._a2, self._mode, self._max_tilt))

    # -- geometry ---------------------------------------------------------------------
    def home_theta(self) -> np.ndarray:
        """Actuator angles (rad, each in (-pi, pi]) at R = I for this working mode.

        theta_i = eta_i + mode * acos(cos(alpha2) / sin(alpha1)).
        """
        return np.array(self._home)

    def w(self, theta) -> np.ndarray:
        """Intermediate joint axes w_i(theta_i) in W, as the rows of a (3, 3) array.

        Args:
            theta: Actuator angles (rad), shape (3,).
        """
        t = np.asarray(theta, dtype=float).reshape(3)
        return np.column_stack(
            [self._s1 * np.cos(t), self._s1 * np.sin(t), np.full(3, self._c1)]
        )

    @staticmethod
    def v(R) -> np.ndarray:
        """Distal joint axes v_i = R v_i0 in W, as the rows of a (3, 3) array.

        Args:
            R: Platform orientation (3x3) in W.
        """
        R = as_rotation(R)
        V0 = np.column_stack([np.cos(ETA), np.sin(ETA), np.zeros(3)])
        return V0 @ R.T

    # -- inverse kinematics -----------------------------------------------------------
    def ik(self, R, prev=None) -> np.ndarray:
        """Closed-form inverse kinematics.

        Args:
            R: Platform orientation (3x3) in W.
            prev: Previous actuator angles (rad), shape (3,), or None. If None, each
                leg takes the working-mode root (the sign of (u x w_i) . v_i it has
                at home), and the result is wrapped to (-pi, pi]. If given, each leg
                takes the root nearest prev_i (the difference wrapped to (-pi, pi])
                and returns prev_i + difference. The angles are not wrapped, so the
                actuators can turn without limit.

        Returns:
            theta (rad), shape (3,).

        Raises:
            UnreachableError: If some leg has C_i^2 > A_i^2 + B_i^2 (+1e-12). The
                message names the leg and its angle gamma_i between z and v_i.
        """
        R = as_rotation(R)
        (r00, r01, _), (r10, r11, _), (r20, r21, _) = R.tolist()
        s1, c1, ca2, mode = self._s1, self._c1, self._ca2, self._mode
        if prev is not None:
            prev_l = _as_angles(prev)
        out = [0.0, 0.0, 0.0]
        for i in range(3):
            ce, se = _COS_ETA[i], _SIN_ETA[i]
            vx = r00 * ce + r01 * se
            vy = r10 * ce + r11 * se
            vz = r20 * ce + r21 * se
            A = s1 * vx
            B = s1 * vy
            C = ca2 - c1 * vz
            rho2 = A * A + B * B
            if C * C > rho2 + _REACH_TOL:
                gamma = math.acos(max(-1.0, min(1.0, vz)))
                lo = abs(self._a1 - self._a2)
                hi = min(self._a1 + self._a2, _TWO_PI - self._a1 - self._a2)
                raise UnreachableError(
                    f"orientation unreachable by leg {i}: the angle gamma_{i} "
                    f"between z and v_{i} is {math.degrees(gamma):.4f} deg, outside "
                    f"[{math.degrees(lo):.4f}, {math.degrees(hi):.4f}] deg (tilt "
                    f"{math.degrees(tilt(R)):.4f} deg; every spin is reachable up "
                    f"to a tilt of {math.degrees(self._psi_ik):.4f} deg)"
                )
            rho = math.sqrt(rho2)
            # rho = 0 only when v_i = +/-z, which is reachable only if alpha1 = alpha2.
            # Then theta_i is undetermined and this returns an arbitrary angle.
            ratio = 1.0 if rho == 0.0 else max(-1.0, min(1.0, C / rho))
            phi = math.atan2(B, A)
            delta = math.acos(ratio)
            root = phi + mode * delta  # working-mode root
            if prev is None:
                out[i] = wrap_closed(root)
            else:
                p = prev_l[i]
                d1 = wrap_closed(root - p)
                d2 = wrap_closed(phi - mode * delta - p)
                out[i] = p + (d2 if abs(d2) < abs(d1) else d1)
        return np.array(out)

    def is_reachable(self, R) -> bool:
        """Return True if every leg has an IK solution for R (C_i^2 <= A_i^2 + B_i^2).

        This checks the pure IK workspace (boundaries included). It does not check
        for Type II singularities; use :meth:`condition_number` for that.
        """
        try:
            self.ik(R)
        except UnreachableError:
            return False
        return True

    # -- forward kinematics -----------------------------------------------------------
    def fk(
        self, theta, guess=None, tol: float = 1e-13, max_iter: int = 50
    ) -> np.ndarray:
        """Forward kinematics by Newton's method on SO(3) (docs/physics.md 2.3).

        Each iteration solves A d = f with A rows (w_i x v_i) and
        f_i = w_i . v_i - cos(alpha2), then sets R <- exp([d]x) R. The result is
        finally projected back onto SO(3) with one Newton-Schulz polar step.

        Args:
            theta: Actuator angles (rad), shape (3,).
            guess: Starting orientation (3x3), which selects the assembly mode. The
                default is the home pose precessed about z by the circular mean of
                theta - home_theta(), i.e. I when theta = home_theta(). That start
                converges to the working assembly mode at any torsion. A plain I
                start leaves it for torsions a + b beyond about 60 deg. When tracking
                a path, warm-start from the previous pose.
            tol: Convergence threshold on max_i |f_i| (dimensionless, a cosine).
            max_iter: Maximum number of Newton steps.

        Returns:
            R (3x3), the platform orientation in W.

        Raises:
            ConvergenceError: If the residual is still above ``tol`` after
                ``max_iter`` steps, or the Newton matrix A becomes singular.
        """
        th = _as_angles(theta)
        s1, c1, ca2 = self._s1, self._c1, self._ca2
        W = [(s1 * math.cos(t), s1 * math.sin(t), c1) for t in th]
        # Only the first two columns of R enter v_i = R v_i0. The Newton loop updates
        # them as float triples x = R[:, 0] and y = R[:, 1]; z = x cross y at the end.
        if guess is None:
            # Home precessed by the circular mean sigma of theta - home_theta. This is
            # exact at zero tilt (fk(home + D) = Rz(D)), and it is I when theta = home.
            # A plain R = I start converges to another assembly mode once the torsion
            # exceeds about 60 deg.
            ss = cs = 0.0
            for t, h in zip(th, self._home, strict=True):
                ss += math.sin(t - h)
                cs += math.cos(t - h)
            sig = math.atan2(ss, cs)
            cg, sg = math.cos(sig), math.sin(sig)
            x, y = (cg, sg, 0.0), (-sg, cg, 0.0)
        else:
            # Gram-Schmidt on the first two columns, so an inexact guess (e.g. a
            # rounded or interpolated matrix) is fine.
            (g0, g1, _), (g3, g4, _), (g6, g7, _) = as_rotation(guess).tolist()
            nx = math.sqrt(g0 * g0 + g3 * g3 + g6 * g6)
            x = (g0 / nx, g3 / nx, g6 / nx)
            p = g1 * x[0] + g4 * x[1] + g7 * x[2]
            y = (g1 - p * x[0], g4 - p * x[1], g7 - p * x[2])
            ny = math.sqrt(y[0] * y[0] + y[1] * y[1] + y[2] * y[2])
            y = (y[0] / ny, y[1] / ny, y[2] / ny)
        for it in range(max_iter + 1):
            f = [0.0, 0.0, 0.0]
            a = [None, None, None]
            fmax = 0.0
            for i in range(3):
                ce, se = _COS_ETA[i], _SIN_ETA[i]
                vx = x[0] * ce + y[0] * se
                vy = x[1] * ce + y[1] * se
                vz = x[2] * ce + y[2] * se
                wx, wy, wz = W[i]
                fi = wx * vx + wy * vy + wz * vz - ca2
                f[i] = fi
                fmax = max(fmax, abs(fi))
                a[i] = (
                    wy * vz - wz * vy,
                    wz * vx - wx * vz,
                    wx * vy - wy * vx,
                )  # w_i x v_i
            if fmax <= tol:
                break
            if it == max_iter:
                raise ConvergenceError(
                    f"FK did not converge in {max_iter} iterations "
                    f"(max closure residual {fmax:.3e} > tol {tol:.1e}) for "
                    f"theta = {np.degrees(th).round(4).tolist()} deg"
                )
            # Cramer's rule: A^-1 = [a1 x a2, a2 x a0, a0 x a1] / det (as columns).
            c12, c20, c01 = (cross(a[1], a[2]), cross(a[2], a[0]),
                             cross(a[0], a[1]))
            det = a[0][0] * c12[0] + a[0][1] * c12[1] + a[0][2] * c12[2]
            if abs(det) < 1e-14:
                raise ConvergenceError(
                    f"FK Newton matrix is singular (det A = {det:.3e}) at "
                    f"iteration {it}: the iterate is at a parallel (Type II) "
                    "singularity"
                )
            inv = 1.0 / det
            d = [
                (c12[k] * f[0] + c20[k] * f[1] + c01[k] * f[2]) * inv for k in range(3)
            ]
            # R <- exp([d]x) R, applied to the two tracked columns.
            (e00, e01, e02), (e10, e11, e12), (e20, e21, e22) = exp_so3_fast(d)
            x = (
                e00 * x[0] + e01 * x[1] + e02 * x[2],
                e10 * x[0] + e11 * x[1] + e12 * x[2],
                e20 * x[0] + e21 * x[1] + e22 * x[2],
            )
            y = (
                e00 * y[0] + e01 * y[1] + e02 * y[2],
                e10 * y[0] + e11 * y[1] + e12 * y[2],
                e20 * y[0] + e21 * y[1] + e22 * y[2],
            )
        # One Newton-Schulz polar step, R <- (3 R - R R^T R) / 2. It projects R onto
        # SO(3) to second order in its error. The error is rounding drift, or the
        # non-orthogonality of an inexact guess.
        x0, x1, x2 = x
        y0, y1, y2 = y
        z0, z1, z2 = cross(x, y)
        sxx = x0 * x0 + x1 * x1 + x2 * x2  # S = R^T R (symmetric)
        syy = y0 * y0 + y1 * y1 + y2 * y2
        szz = z0 * z0 + z1 * z1 + z2 * z2
        sxy = x0 * y0 + x1 * y1 + x2 * y2
        sxz = x0 * z0 + x1 * z1 + x2 * z2
        syz = y0 * z0 + y1 * z1 + y2 * z2
        # Columns of (3 R - R S) / 2; column j of R S is sum_k col_k S_kj.
        kx, ky, kz = 1.5 - 0.5 * sxx, 1.5 - 0.5 * syy, 1.5 - 0.5 * szz
        hxy, hxz, hyz = -0.5 * sxy, -0.5 * sxz, -0.5 * syz
        return np.array(
            [
                [
                    kx * x0 + hxy * y0 + hxz * z0,
                    hxy * x0 + ky * y0 + hyz * z0,
                    hxz * x0 + hyz * y0 + kz * z0,
                ],
                [
                    kx * x1 + hxy * y1 + hxz * z1,
                    hxy * x1 + ky * y1 + hyz * z1,
                    hxz * x1 + hyz * y1 + kz * z1,
                ],
                [
                    kx * x2 + hxy * y2 + hxz * z2,
                    hxy * x2 + ky * y2 + hyz * z2,
                    hxz * x2 + hyz * y2 + kz * z2,
                ],
            ]
        )

    # -- velocity kinematics --------------------------------------------------------
    def constraint_matrices(self, theta, R) -> tuple[list, list]:
        """Rows of A (w_i x v_i) and the diagonal of B ((u x w_i) . v_i), as floats.

        The matrices of ``A omega = B thetadot`` (module docstring), at the actuator
        angles ``theta`` (rad) and the platform orientation ``R`` (3x3, in W), an
        assembled pair. Rows of A in W; A and B are dimensionless (unit vectors).
        :mod:`auv_mj.kinematics.kernels` turns them into J and kappa.
        """
        th = _as_angles(theta)
        (r00, r01, _), (r10, r11, _), (r20, r21, _) = as_rotation(R).tolist()
        s1, c1 = self._s1, self._c1
        A, b = [], []
        for i in range(3):
            ce, se = _COS_ETA[i], _SIN_ETA[i]
            vx = r00 * ce + r01 * se
            vy = r10 * ce + r11 * se
            vz = r20 * ce + r21 * se
            wx, wy, wz = s1 * math.cos(th[i]), s1 * math.sin(th[i]), c1
            A.append((wy * vz - wz * vy, wz * vx - wx * vz, wx * vy - wy * vx))
            b.append(wx * vy - wy * vx)  # (z x w_i) . v_i = [-w_y, w_x, 0] . v_i
        return A, b

    def jacobian(self, theta, R) -> np.ndarray:
        """Velocity Jacobian J (3x3) with omega = J thetadot, where J = A^-1 B.

        omega (rad/s) is the angular velocity of the platform in W, and thetadot
        (rad/s) the actuator rates. (theta, R) must be an assembled pair, e.g.
        theta = ik(R) or R = fk(theta).

        Args:
            theta: Actuator angles (rad), shape (3,).
            R: Platform orientation (3x3) in W.

        Raises:
            SingularityError: If cond_2(A) > 1e12 (parallel, Type II singularity).
        """
        A, b = self.constraint_matrices(theta, R)
        sv = np.linalg.svd(np.array(A), compute_uv=False)
        if not sv[2] > sv[0] / _SINGULAR_COND:
            cond = math.inf if sv[2] == 0.0 else sv[0] / sv[2]
            raise SingularityError(
                f"parallel (Type II) singularity: cond(A) = {cond:.3e} > "
                f"{_SINGULAR_COND:.0e}; the rows w_i x v_i are linearly dependent and "
                "the duct is not controllable"
            )
        # A^-1 = [a1 x a2, a2 x a0, a0 x a1] / det (as columns); J = A^-1 diag(b).
        a0, a1, a2 = A
        cols = (cross(a1, a2), cross(a2, a0), cross(a0, a1))
        det = a0[0] * cols[0][0] + a0[1] * cols[0][1] + a0[2] * cols[0][2]
        return np.array([[cols[j][k] * b[j] / det for j in range(3)] for k in range(3)])

    def condition_number(self, theta, R) -> float:
        """Return kappa = cond_2(J), the inverse dexterity (dimensionless, >= 1).

        kappa is inf at serial (det B = 0) or parallel (cond A > 1e12) singularities.
        Like :meth:`jacobian`, it expects an assembled pair (theta, R).
        """
        try:
            J = self.jacobian(theta, R)
        except SingularityError:
            return math.inf
        sv = np.linalg.svd(J, compute_uv=False)
        if not sv[2] > 0.0:  # also catches NaN
            return math.inf
        return float(sv[0] / sv[2])

    def dexterity(self, theta, R) -> float:
        """Return the dexterity 1/kappa in [0, 1] (1: isotropic, 0: singular)."""
        return 1.0 / self.condition_number(theta, R)

    # -- workspace ------------------------------------------------------------------
    def saturate(self, R) -> tuple[np.ndarray, bool]:
        """Limit the tilt of R to :attr:`max_tilt`.

        Args:
            R: Desired platform orientation (3x3) in W.

        Returns:
            (R_sat, saturated). If tilt(R) > max_tilt, R_sat = Rz(a) Ry(max_tilt) Rz(b),
            which keeps the tilt azimuth a and the spin b of R = Rz(a) Ry(psi) Rz(b),
            and saturated is True. Otherwise (R, False). Since max_tilt <=
            reachable_tilt, R_sat is always IK-reachable.
        """
        R = as_rotation(R)
        if tilt(R) <= self._max_tilt:
            return R, False
        a, _, b = tilt_torsion(R)
        return from_tilt_torsion(a, self._max_tilt, b), True

    # The orientation helpers, also reachable from an instance.
    orientation = staticmethod(orientation)
    thrust_angles = staticmethod(thrust_angles)
    tilt = staticmethod(tilt)
    tilt_torsion = staticmethod(tilt_torsion)
    from_tilt_torsion = staticmethod(from_tilt_torsion)
    spin_about_axis = staticmethod(spin_about_axis)
    precess = staticmethod(precess)
