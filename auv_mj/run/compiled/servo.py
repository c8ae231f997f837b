"""ctypes glue of the compiled wrist servo (``auv_mj/control/_c/servo.c``).

:func:`servo_config` packs a :class:`~auv_mj.control.servo.ServoController`'s derived
constants (computed by its ``__init__``, so the C twin uses the Python values to the
bit), :func:`joint_pd_config` a :class:`~auv_mj.control.drive.JointPD`'s, and
:class:`CompiledServo` holds one C servo (``auv_servo_t``) for tests and for Python
callers; the compiled loop calls the same C functions directly.
"""

from __future__ import annotations

import ctypes
import functools

import numpy as np

from auv_mj.control.drive import JointPD
from auv_mj.control.servo import ServoController
from auv_mj.plant import native

__all__ = ["SERVO_NCFG", "SERVO_NSTATE", "CompiledServo", "joint_pd",
           "joint_pd_config", "servo_config"]

SERVO_NCFG = 20
"""Length of :func:`servo_config` (``AUV_SERVO_NCFG`` in servo.c)."""

SERVO_NSTATE = 16
"""Length of ``auv_servo_state``'s output (servo.h)."""


def servo_config(controller: ServoController) -> np.ndarray:
    """The configuration ``auv_servo_new`` reads: ``controller``'s derived constants.

    Fields (float64; ``ServoController`` attribute, unit), in servo.c's order:

    ====  ==========  ===========================================================
    0     b0          ``_b0``, lead section coefficient of e (-)
    1     b1          ``_b1``, lead section coefficient of e in the state update
    2     a1          ``_a1``, lead section coefficient of y in the state update
    3     G           ``_G``, feedback gain: i_r (motor) or 1 (joint)
    4     Ka          ``_Ka``, K_a (V per rad of feedback error)
    5     kv          ``_kv``, velocity feed-forward (V per joint rad/s)
    6     ka          ``_ka``, acceleration feed-forward (A per joint rad/s^2)
    7     kload       ``_kload``, load feed-forward (A per joint N m)
    8     R           ``_R``, R_a (ohm)
    9     kL          ``_kL``, f_L L / dt (V per A of change per period)
    10    kfric       ``_kfric``, friction compensation amplitude (V); 0: off
    11    inv_weps    ``_inv_weps``, i_r / w_eps (s/rad at the joint)
    12    kemf        ``_kemf``, K_w i_r (V per joint rad/s)
    13    ri          ``_ri``, R_a i_max (V; inf: no current limit)
    14    vs          ``_vs``, supply voltage (V)
    15    use_i       ``_use_i``: 1.0 integral action on, 0.0 off
    16    ki          ``_ki``, K_a dt / T_i (V per rad of feedback error)
    17    kt          ``_kt``, dt / T_t of the back-calculation; 0: no anti-windup
    18    by_ref      1.0 when ``gains.friction_source == "reference"``, 0.0 measured
    19    dt          ``gains.dt``, the period of WristServo.apply's due rule (s)
    ====  ==========  ===========================================================

    Raises:
        ValueError: a controller of other than 3 axes (the C servo has 3).
    """
    c = controller
    if c.n != 3:
        raise ValueError(f"the compiled servo has 3 axes, the controller {c.n}")
    cfg = np.array([
        c._b0, c._b1, c._a1, c._G, c._Ka, c._kv, c._ka, c._kload, c._R, c._kL,
        c._kfric, c._inv_weps, c._kemf, c._ri, c._vs,
        1.0 if c._use_i else 0.0, c._ki, c._kt,
        1.0 if c.gains.friction_source == "reference" else 0.0,
        c.gains.dt,
    ], dtype=np.float64)
    assert cfg.size == SERVO_NCFG
    return cfg


def joint_pd_config(pd: JointPD) -> np.ndarray:
    """``auv_joint_pd``'s cfg: [kp (N m/rad), kd (N m s/rad), amps_per_nm (A per joint
    N m), current_limit (A), resistance (ohm), emf (V per joint rad/s),
    supply_voltage (V)], the attributes :meth:`JointPD.apply` reads."""
    return np.array([pd.kp, pd.kd, pd._amps_per_nm, pd.current_limit, pd._resistance,
                     pd._emf, pd.supply_voltage], dtype=np.float64)


_P = ctypes.c_void_p


@functools.cache
def _library() -> ctypes.CDLL:
    """The native library with servo.c's signatures declared, once (raises
    :class:`auv_mj.plant.native.NativeUnavailable`, not cached)."""
    lib = native.library()
    for name, argtypes, restype in (
        ("auv_servo_new", [_P, ctypes.c_int], _P),
        ("auv_servo_free", [_P], None),
        ("auv_servo_reset", [_P], None),
        ("auv_servo_due", [_P, ctypes.c_double], ctypes.c_int),
        ("auv_servo_step", [_P] * 8, ctypes.c_int),
        ("auv_servo_state", [_P, _P], None),
        ("auv_joint_pd", [_P] * 6, None),
    ):
        fn = getattr(lib, name)
        fn.argtypes, fn.restype = argtypes, restype
    return lib


def _vec3(x) -> np.ndarray:
    a = np.ascontiguousarray(x, dtype=np.float64)
    if a.shape != (3,):
        raise ValueError(f"expected 3 values, got shape {a.shape}")
    return a


class CompiledServo:
    """One C servo of three axes from ``controller``'s constants (not its state: it
    starts reset, with no update yet, as a fresh :class:`WristServo`).

    Args:
        controller: the Python controller whose configuration it takes.
    """

    def __init__(self, controller: ServoController):
        self._lib = _library()
        self.config = servo_config(controller)
        self._ptr = self._lib.auv_servo_new(self.config.ctypes.data, SERVO_NCFG)
        if not self._ptr:
            raise MemoryError("auv_servo_new failed")
        self._out = np.zeros(3)
        self._state = np.zeros(SERVO_NSTATE)

    def close(self) -> None:
        """Free the C object (idempotent)."""
        ptr, self._ptr = getattr(self, "_ptr", None), None
        if ptr:
            self._lib.auv_servo_free(ptr)

    def __del__(self) -> None:
        self.close()

    def _handle(self) -> int:
        if not self._ptr:
            raise ValueError("CompiledServo is closed")
        return self._ptr

    def step(self, ref, rate_ref, meas, omega, acc=None, load=None):
        """``ServoController.step``: (voltages (V), a new array; number of clamped
        axes). ``acc`` (rad/s^2) and ``load`` (N m) None: no such feed-forward."""
        args = [_vec3(x) for x in (ref, rate_ref, meas, omega)]
        opt = [None if x is None else _vec3(x) for x in (acc, load)]
        n = self._lib.auv_servo_step(
            self._handle(), *(a.ctypes.data for a in args),
            *(None if a is None else a.ctypes.data for a in opt), self._out.ctypes.data)
        return self._out.copy(), int(n)

    def due(self, t: float) -> bool:
        """WristServo.apply's rule at time ``t`` (s); records ``t`` when due."""
        return bool(self._lib.auv_servo_due(self._handle(), float(t)))

    def reset(self) -> None:
        """``WristServo.reset``: state zeroed, the next :meth:`due` is True."""
        self._lib.auv_servo_reset(self._handle())

    def state(self) -> dict[str, np.ndarray | float]:
        """The C state: ``lead``, ``xi``, ``iff``, ``voltage`` (3-arrays: the
        controller's ``_s``, ``_xi``, ``_iff``, ``voltage``), ``saturated`` (bool
        3-array) and ``last`` (time of the last update, s; inf: none)."""
        self._lib.auv_servo_state(self._handle(), self._state.ctypes.data)
        s = self._state.copy()
        return {"lead": s[0:3], "xi": s[3:6], "iff": s[6:9], "voltage": s[9:12],
                "saturated": s[12:15] != 0.0, "last": float(s[15])}


def joint_pd(cfg: np.ndarray, theta_ref, rate_ref, theta, rate) -> np.ndarray:
    """``auv_joint_pd``: the voltages (V) :meth:`JointPD.apply` would write, from
    :func:`joint_pd_config`'s ``cfg`` and the joint states (rad, rad/s)."""
    lib = _library()
    cfg = np.ascontiguousarray(cfg, dtype=np.float64)
    if cfg.shape != (7,):
        raise ValueError(f"cfg: expected 7 values, got shape {cfg.shape}")
    args = [_vec3(x) for x in (theta_ref, rate_ref, theta, rate)]
    out = np.zeros(3)
    lib.auv_joint_pd(cfg.ctypes.data, *(a.ctypes.data for a in args), out.ctypes.data)
    return out
