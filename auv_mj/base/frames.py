"""The project's frames, and every frame flip, written once.

Frames (docs/conventions.md):

* **world**: z up; depth is ``-z`` (m).
* **hull** (body frame FLU): x forward, y left, z up, origin at mid-length on the hull
  axis. Fossen's nu = [u v w p q r] is written in it (:func:`body_velocity`). Its
  attitude is R = Rz(heading) Ry(-pitch) Rx(roll) (:func:`hull_matrix`,
  :func:`hull_euler`).
* **wrist base W**, at the mechanism centre O: z_W = hull x (the common actuator
  axis), y_W = hull y, x_W = -hull z (:data:`R_BODY_WRIST`).
* **platform** (duct): its z axis is the thrust axis. The paper's thrust angles
  (eq. 3.5: pan delta_r, tilt delta_d, spin) map to it by :func:`orientation` and back
  by :func:`thrust_angles`.

Rotation matrices act on column vectors (``v_parent = R @ v_child``); angles in rad.
Hand-written 3-vector algebra (:func:`cross`) is used on purpose in per-step code:
``np.cross`` costs about 15 us per call on 3-vectors (docs/mujoco.md section 2).
"""

from __future__ import annotations

import math

import numpy as np

_TWO_PI = 2.0 * math.pi

__all__ = [
    "skew",
    "cross3",
    "rot_x",
    "rot_y",
    "rot_z",
    "rot_axis",
    "exp_so3",
    "rotation_angle",
    "hinge_angle",
]


def skew(v) -> np.ndarray:
    """Return the 3x3 cross-product matrix S(v), with S(v) @ w == v x w."""
    x, y, z = float(v[0]), float(v[1]), float(v[2])
    return np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])


def cross3(a, b) -> np.ndarray:
    """Cross product of two 3-vectors, without the overhead of ``np.cross``."""
    return np.array(
        [
            a[1] * b[2] - a[2] * b[1],
            a[2] * b[0] - a[0] * b[2],
            a[0] * b[1] - a[1] * b[0],
        ]
    )


def rot_x(angle: float) -> np.ndarray:
    """Rotation by ``angle`` (rad) about the x axis."""
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def rot_y(angle: float) -> np.ndarray:
    """Rotation by ``angle`` (rad) about the y axis."""
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def rot_z(angle: float) -> np.ndarray:
    """Rotation by ``angle`` (rad) about the z axis."""
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def exp_so3(phi) -> np.ndarray:
    """Rodrigues' formula: the rotation exp([phi]x) by |phi| rad about phi/|phi|."""
    phi = np.asarray(phi, dtype=float)
    angle = float(np.linalg.norm(phi))
    K = skew(phi)
    if angle < 1e-8:
        # Second-order Taylor expansion; exact to rounding for such angles.
        return np.eye(3) + K + 0.5 * (K @ K)
    return (
        np.eye(3)
        + (math.sin(angle) / angle) * K
        + ((1.0 - math.cos(angle)) / angle**2) * (K @ K)
    )


def rot_axis(axis, angle: float) -> np.ndarray:
    """Rotation by ``angle`` (rad) about the unit vector ``axis``."""
    a = np.asarray(axis, dtype=float)
    return exp_so3(a / np.linalg.norm(a) * angle)


def rotation_angle(R_a: np.ndarray, R_b: np.ndarray) -> float:
    """Geodesic distance (rad) between two rotations: the angle of R_a^T R_b.

    Uses atan2 of the skew and symmetric parts, which stays accurate for tiny
    angles where ``acos((trace - 1)/2)`` loses half the digits.
    """
    E = R_a.T @ R_b
    s = 0.5 * math.sqrt(
        (E[2, 1] - E[1, 2]) ** 2 + (E[0, 2] - E[2, 0]) ** 2 + (E[1, 0] - E[0, 1]) ** 2
    )
    c = 0.5 * (E[0, 0] + E[1, 1] + E[2, 2] - 1.0)
    return math.atan2(s, c)


def hinge_angle(axis, a, b) -> float:
    """Signed angle (rad) of the rotation about unit ``axis`` that takes ``a`` towards ``b``.

    Both vectors are projected onto the plane normal to ``axis``; the result is
    exact when ``b`` is ``a`` rotated about ``axis``.
    """
    axis = np.asarray(axis, dtype=float)
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    sin_part = float(axis @ cross3(a, b))
    cos_part = float(a @ b - (axis @ a) * (axis @ b))
    return math.atan2(sin_part, cos_part)


def hull_matrix(roll: float, pitch: float, heading: float) -> np.ndarray:
    """Hull orientation in the world from its angles (rad): R = Rz(heading) Ry(-pitch)
    Rx(roll), heading anticlockwise from world +x seen from above, pitch positive nose
    up, roll positive starboard side down. :func:`hull_euler` inverts it."""
    return rot_z(heading) @ rot_y(-pitch) @ rot_x(roll)


def hull_rotation(heading_deg: float, pitch_deg: float, roll_deg: float) -> np.ndarray:
    """:func:`hull_matrix` from angles in degrees (the scenario files' units)."""
    return hull_matrix(math.radians(roll_deg), math.radians(pitch_deg),
                       math.radians(heading_deg))


def hull_euler(R) -> tuple[float, float, float]:
    """Invert :func:`hull_rotation`: (roll, pitch, heading) in rad, for a 3x3 ``R``
    (hull frame FLU in the world, z up). Heading in (-pi, pi] anticlockwise from world
    +x seen from above, pitch positive nose up, roll positive starboard side down."""
    roll = math.atan2(R[2, 1], R[2, 2])
    pitch = math.asin(max(-1.0, min(1.0, R[2, 0])))
    heading = math.atan2(R[1, 0], R[0, 0])
    return roll, pitch, heading


def hull_angles(R: np.ndarray) -> tuple[float, float, float]:
    """:func:`hull_euler` in degrees."""
    roll, pitch, heading = hull_euler(R)
    return math.degrees(roll), math.degrees(pitch), math.degrees(heading)


def body_velocity(R, qvel_free) -> np.ndarray:
    """Fossen's nu = [u v w (m/s), p q r (rad/s)] in the hull frame FLU from a free
    joint's six velocities (MuJoCo: world linear velocity, then body angular
    velocity) and the hull's world orientation ``R`` (3x3)."""
    v = qvel_free
    return np.concatenate([R.T @ v[:3], v[3:]])


def quat_to_matrix(q) -> np.ndarray:
    """Rotation matrix of a quaternion (w, x, y, z), normalized on the way."""
    w, x, y, z = (float(v) for v in q)
    n = w * w + x * x + y * y + z * z
    s = 2.0 / n if n > 0.0 else 0.0
    return np.array([
        [1.0 - s * (y * y + z * z), s * (x * y - w * z), s * (x * z + w * y)],
        [s * (x * y + w * z), 1.0 - s * (x * x + z * z), s * (y * z - w * x)],
        [s * (x * z - w * y), s * (y * z + w * x), 1.0 - s * (x * x + y * y)],
    ])


def wrap(a: float) -> float:
    """Wrap an angle (rad) to [-pi, pi)."""
    return (a + math.pi) % _TWO_PI - math.pi


def wrap_deg(x):
    """Wrap angles (deg; scalars or arrays) to [-180, 180)."""
    return (np.asarray(x) + 180.0) % 360.0 - 180.0


def cross(a, b) -> list[float]:
    """a x b for 3-sequences of floats, as a list (np.cross costs ~30 us on 3-vectors)."""
    return [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]


def angle_deg(a, b) -> float:
    """Angle between two unit vectors (deg), accurate for small angles: atan2 of
    |a x b| and a . b (scalar arithmetic: a numpy cross product costs ~30 us, and the
    time series computes this twice per row)."""
    ax, ay, az = float(a[0]), float(a[1]), float(a[2])
    bx, by, bz = float(b[0]), float(b[1]), float(b[2])
    cx, cy, cz = ay * bz - az * by, az * bx - ax * bz, ax * by - ay * bx
    return math.degrees(math.atan2(math.sqrt(cx * cx + cy * cy + cz * cz),
                                   ax * bx + ay * by + az * bz))


# ----------------------------------------------------------------------------------
# The wrist base frame W and the paper's thrust angles (eq. 3.5)
# ----------------------------------------------------------------------------------
R_BODY_WRIST = np.array([[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]])
"""Orientation of the wrist base frame W in the hull frame (FLU): columns x_W, y_W, z_W.

z_W = x_b (forward), y_W = y_b, x_W = -z_b. A vector maps as v_b = R_BODY_WRIST @ v_W.
"""
R_BODY_WRIST.flags.writeable = False


def as_rotation(R) -> np.ndarray:
    """``R`` as a float 3x3 array; ValueError for any other shape."""
    R = np.asarray(R, dtype=float)
    if R.shape != (3, 3):
        raise ValueError(f"expected a 3x3 rotation matrix, got shape {R.shape}")
    return R


def orientation(delta_r: float, delta_d: float, spin: float = 0.0) -> np.ndarray:
    """Platform orientation in the wrist base frame for the paper's thrust angles.

    Args:
        delta_r: Pan angle (rad) of the thrust about the hull z axis (eq. 3.5).
        delta_d: Tilt angle (rad) of the thrust out of the hull xy plane. Positive
            values point the thrust towards hull +z.
        spin: Rotation (rad) of the duct about its own axis.

    Returns:
        R (3x3), the orientation of the platform in W:
        ``R_BODY_WRIST.T @ rot_z(dr) @ rot_y(-dd) @ rot_x(spin) @ R_BODY_WRIST``.
        ``R @ [0, 0, 1]`` is the thrust direction d_b written in W.
    """
    R_b = rot_z(delta_r) @ rot_y(-delta_d) @ rot_x(spin)
    return R_BODY_WRIST.T @ R_b @ R_BODY_WRIST


def thrust_angles(R) -> tuple[float, float, float]:
    """Invert :func:`orientation`.

    Args:
        R: Platform orientation (3x3) in the wrist base frame.

    Returns:
        (delta_r, delta_d, spin) in rad, with delta_r and spin in [-pi, pi] and
        delta_d in [-pi/2, pi/2]. When the tilt is below 90 deg, |delta_r| < pi/2 and
        |delta_d| < pi/2, which is the unique inverse. The decomposition is
        degenerate only when the thrust is along hull +/-z (|delta_d| = pi/2).
    """
    return thrust_angles_body(R_BODY_WRIST @ as_rotation(R) @ R_BODY_WRIST.T)


def thrust_angles_body(R_b) -> tuple[float, float, float]:
    """:func:`thrust_angles` of the platform orientation written in the hull frame,
    ``R_b = R_BODY_WRIST @ R @ R_BODY_WRIST.T`` (= hull^T platform R_BODY_WRIST^T from
    world orientations), in scalar arithmetic: the runner calls it every control
    period.
    """
    (dx, b0, _), (dy, b1, _), (dz, b2, _) = R_b.tolist()
    delta_r = math.atan2(dy, dx)
    delta_d = math.atan2(dz, math.hypot(dx, dy))
    # rot_x(spin) = rot_y(delta_d) rot_z(-delta_r) R_b; its second column gives spin.
    c, s = math.cos(delta_r), math.sin(delta_r)
    v0, v1 = c * b0 + s * b1, -s * b0 + c * b1
    spin = math.atan2(-math.sin(delta_d) * v0 + math.cos(delta_d) * b2, v1)
    return delta_r, delta_d, spin


def wrap_closed(x: float) -> float:
    """Wrap an angle (rad) to (-pi, pi]."""
    r = math.pi - (math.pi - x) % _TWO_PI
    if r <= -math.pi:  # rounding of the modulo near a multiple of 2 pi
        r += _TWO_PI
    return r
