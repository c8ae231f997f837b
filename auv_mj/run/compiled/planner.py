"""ctypes glue of the compiled wrist planner (``auv_mj/control/_c/planner.c``).

:func:`planner_config` packs every number the C planner needs from a
:class:`~auv_mj.control.planner.WristPlanner` (its wrist's geometry, its limits, its
governor and the angles its branch rule continues from), and :class:`CompiledPlanner`
holds one C planner (``auv_planner_t``) for tests and Python callers; the compiled
loop (:mod:`auv_mj.run.compiled.loop`) passes its ``_ptr`` to ``auv_loop_new`` and calls
``auv_planner_plan`` itself, every control period, with C callbacks.

Python callables given to :meth:`CompiledPlanner.plan` are wrapped as ctypes callbacks
(:data:`COMMAND_FN`); that costs a few microseconds per call into Python, fine for
tests, and is what the compiled loop avoids.
"""

from __future__ import annotations

import ctypes
import functools
import math

import numpy as np

from auv_mj.control.planner import Setpoint, WristPlanner
from auv_mj.kinematics import wrist as wk
from auv_mj.kinematics.errors import SingularityError, UnreachableError
from auv_mj.plant import native

__all__ = ["COMMAND_FN", "PLANNER_NCFG", "CompiledPlanner", "SetpointStruct",
           "planner_config", "wrist_config"]

PLANNER_NCFG = 31
"""Length of :func:`planner_config` (``AUV_PLANNER_NCFG`` in planner.c)."""

COMMAND_FN = ctypes.CFUNCTYPE(None, ctypes.c_void_p, ctypes.c_double,
                              ctypes.POINTER(ctypes.c_double))
"""``auv_command_fn`` (common.h): ``fn(ctx, tau, out[3])``."""


class SetpointStruct(ctypes.Structure):
    """``auv_setpoint_t`` (planner.h): :class:`~auv_mj.control.planner.Setpoint` field
    for field; R and R_desired row-major, the flags 0/1."""

    _fields_ = [
        ("t", ctypes.c_double),
        ("theta", ctypes.c_double * 3),
        ("rate", ctypes.c_double * 3),
        ("accel", ctypes.c_double * 3),
        ("R", ctypes.c_double * 9),
        ("R_desired", ctypes.c_double * 9),
        ("axis_rate", ctypes.c_double * 3),
        ("condition", ctypes.c_double),
        ("tilt_limited", ctypes.c_int),
        ("dexterity_limited", ctypes.c_int),
        ("rate_limited", ctypes.c_int),
        ("branch_reset", ctypes.c_int),
        ("mission_time", ctypes.c_double),
        ("speed", ctypes.c_double),
    ]


def planner_config(planner: WristPlanner) -> np.ndarray:
    """The configuration ``auv_planner_new`` reads, from ``planner`` and its wrist.

    Fields (float64), in planner.c's order (the C planner then starts as
    ``planner.reset(planner._prev)``: its lag, pace and look-ahead are not copied):

    ======  ===============  ==========================================================
    0       a1               ``wrist.alpha1`` (rad)
    1       a2               ``wrist.alpha2`` (rad)
    2       s1               sin(alpha1) as the wrist holds it (``wrist._s1``)
    3       c1               cos(alpha1) (``wrist._c1``)
    4       ca2              cos(alpha2) (``wrist._ca2``)
    5       mode             ``wrist.mode``, +1 or -1
    6       max_tilt         ``wrist.max_tilt`` (rad)
    7-9     cos_eta          ``math.cos`` of :data:`auv_mj.kinematics.wrist.ETA`
    10-12   sin_eta          ``math.sin`` of ETA
    13      reach_tol        the IK's slack on C_i^2 <= A_i^2 + B_i^2 (1e-12)
    14      spin_mode        0 ``"axis"``, 1 ``"paper"``
    15      max_condition    bound on kappa = cond_2(J)
    16      step             h (s), the differencing step
    17      max_rate         rad/s (inf allowed)
    18      max_accel        rad/s^2 (inf allowed)
    19      soft_zone        rad
    20      clip             times max_rate / max_accel
    21      governed         1 with a :class:`~auv_mj.control.planner.TimeScaling`, 0
                             without (22-27 are then 0 and unused)
    22      rate_fraction    TimeScaling
    23      accel_fraction   TimeScaling
    24      brake_fraction   TimeScaling
    25      horizon_s        TimeScaling (s of mission time)
    26      sample_s         TimeScaling (s of mission time)
    27      min_speed        TimeScaling
    28-30   theta0           ``planner._prev``, the angles to continue from (rad)
    ======  ===============  ==========================================================
    """
    w = planner.wrist
    g = planner.governor
    gov = ([1.0, g.rate_fraction, g.accel_fraction, g.brake_fraction, g.horizon_s,
            g.sample_s, g.min_speed] if g is not None else [0.0] * 7)
    cfg = np.array([
        w.alpha1, w.alpha2, w._s1, w._c1, w._ca2, float(w.mode), w.max_tilt,
        *wk._COS_ETA, *wk._SIN_ETA, wk._REACH_TOL,
        1.0 if planner.spin_mode == "paper" else 0.0,
        planner.max_condition, planner.step, planner.max_rate, planner.max_accel,
        planner.soft_zone, planner.clip, *gov, *np.asarray(planner._prev, dtype=float),
    ], dtype=np.float64)
    assert cfg.size == PLANNER_NCFG
    return cfg


def wrist_config(wrist: wk.SphericalWrist) -> np.ndarray:
    """A configuration for ``auv_planner_new`` that carries ``wrist`` alone (fields 0-13
    as :func:`planner_config`), with neutral planner settings (no governor, no limits,
    a step of 1 s, theta0 = 0): for planner.c's functions that use only the wrist's
    kinematics (``auv_planner_ik``, ``auv_planner_drive_command``)."""
    cfg = np.array([
        wrist.alpha1, wrist.alpha2, wrist._s1, wrist._c1, wrist._ca2, float(wrist.mode),
        wrist.max_tilt, *wk._COS_ETA, *wk._SIN_ETA, wk._REACH_TOL,
        0.0, math.inf, 1.0, math.inf, math.inf, 0.0, 1.0, *([0.0] * 7), 0.0, 0.0, 0.0,
    ], dtype=np.float64)
    assert cfg.size == PLANNER_NCFG
    return cfg


_P = ctypes.c_void_p
_D = ctypes.c_double
_I = ctypes.c_int


@functools.cache
def _library() -> ctypes.CDLL:
    """The native library with planner.c's signatures declared, once (raises
    :class:`auv_mj.plant.native.NativeUnavailable`, not cached)."""
    lib = native.library()
    for name, argtypes, restype in (
        ("auv_planner_new", [_P, _I], _P),
        ("auv_planner_free", [_P], None),
        ("auv_planner_reset", [_P, _P], None),
        ("auv_planner_mission_time", [_P, _D], _D),
        ("auv_planner_speed", [_P], _D),
        ("auv_planner_plan", [_P, _D, COMMAND_FN, _P, COMMAND_FN, _P,
                              ctypes.POINTER(SetpointStruct)], None),
        ("auv_planner_jacobian", [_P, _P, _P, _P], _I),
        # test hooks (planner.c, not in planner.h)
        ("auv_planner_ncfg", [], _I),
        ("auv_planner_setpoint_size", [], _I),
        ("auv_planner_state", [_P, _P], None),
        ("auv_planner_ik", [_P, _P, _P, _P], _I),
        ("auv_planner_constraint_matrices", [_P, _P, _P, _P, _P], None),
        ("auv_planner_kappa", [_P, _P], _D),
        ("auv_planner_rotations", [_D, _D, _D, _P, _P], None),
        ("auv_planner_hypot", [_D, _D], _D),
        ("auv_planner_wrap_closed", [_D], _D),
        ("auv_planner_limit", [_P, _P, _P, _I, _P, _P, _P], _I),
    ):
        try:
            fn = getattr(lib, name)
        except AttributeError:
            raise native.NativeUnavailable(
                f"the native library has no {name} (auv_mj/control/_c/planner.c)") from None
        fn.argtypes, fn.restype = argtypes, restype
    if lib.auv_planner_ncfg() != PLANNER_NCFG:
        raise native.NativeUnavailable(
            f"planner.c reads {lib.auv_planner_ncfg()} config values, the glue packs"
            f" {PLANNER_NCFG}")
    if lib.auv_planner_setpoint_size() != ctypes.sizeof(SetpointStruct):
        raise native.NativeUnavailable("auv_setpoint_t and SetpointStruct differ in size")
    return lib


def _vec(x, n: int) -> np.ndarray:
    a = np.ascontiguousarray(x, dtype=np.float64).reshape(-1)
    if a.shape != (n,):
        raise ValueError(f"expected {n} values, got shape {np.shape(x)}")
    return a


_NO_PREVIEW = COMMAND_FN()  # a NULL auv_command_fn (ctypes refuses None for it)


def _callback(fn, errors: list) -> COMMAND_FN:
    """``fn(tau) -> 3 floats`` as an ``auv_command_fn``. An exception cannot cross the
    C frames: it is kept in ``errors`` (raised after the C call) and the output is nan."""

    def cb(_ctx, tau, out):
        try:
            a, b, c = fn(tau)
            out[0], out[1], out[2] = float(a), float(b), float(c)
        except BaseException as exc:  # noqa: BLE001 - re-raised by the caller
            errors.append(exc)
            out[0] = out[1] = out[2] = math.nan

    return COMMAND_FN(cb)


class CompiledPlanner:
    """One C planner from ``planner``'s configuration and branch state (its
    ``_prev``; otherwise as freshly reset: no last set-point, no lag, pace 1).

    Args:
        planner: the Python planner whose settings (and wrist) it takes.
    """

    def __init__(self, planner: WristPlanner):
        self._lib = _library()
        self.config = planner_config(planner)
        self.step = planner.step
        self._ptr = self._lib.auv_planner_new(self.config.ctypes.data, PLANNER_NCFG)
        if not self._ptr:
            raise MemoryError("auv_planner_new failed")
        self._sp = SetpointStruct()
        self._state = np.zeros(6)

    def close(self) -> None:
        """Free the C object (idempotent)."""
        ptr, self._ptr = getattr(self, "_ptr", None), None
        if ptr:
            self._lib.auv_planner_free(ptr)

    def __del__(self) -> None:
        self.close()

    def _handle(self) -> int:
        if not self._ptr:
            raise ValueError("CompiledPlanner is closed")
        return self._ptr

    # -- WristPlanner's interface ----------------------------------------------------
    def reset(self, theta) -> None:
        """``WristPlanner.reset``: continue the branch rule from ``theta`` (rad)."""
        th = _vec(theta, 3)
        self._lib.auv_planner_reset(self._handle(), th.ctypes.data)

    def mission_time(self, t: float) -> float:
        """``WristPlanner.mission_time``: ``t`` less the governor's lag (s)."""
        return float(self._lib.auv_planner_mission_time(self._handle(), float(t)))

    @property
    def speed(self) -> float:
        """The pace dtau/dt to the next set-point."""
        return float(self._lib.auv_planner_speed(self._handle()))

    def _read_state(self) -> np.ndarray:
        self._lib.auv_planner_state(self._handle(), self._state.ctypes.data)
        return self._state

    @property
    def theta(self) -> np.ndarray:
        """The last set-point angles (rad), ``WristPlanner.theta``."""
        return self._read_state()[0:3].copy()

    @property
    def lag(self) -> float:
        """Real time less mission time at the next set-point (s)."""
        return float(self._read_state()[3])

    def plan(self, t: float, command, preview=None) -> Setpoint:
        """``WristPlanner.plan(t, command, preview)`` in C, with the Python callables
        ``command(tau) -> (delta_r, delta_d, spin)`` and ``preview(tau) -> (delta_r,
        delta_d, spin_rate)`` called back. If one raises, the exception is raised here
        after the C call (which went on with nan commands: :meth:`reset` before going
        on)."""
        errors: list = []
        cmd = _callback(command, errors)  # (locals: alive during the call)
        pv = _NO_PREVIEW if preview is None else _callback(preview, errors)
        self._lib.auv_planner_plan(self._handle(), float(t), cmd, None, pv, None,
                                   ctypes.byref(self._sp))
        if errors:
            raise errors[0]
        return self.to_setpoint(self._sp)

    @staticmethod
    def to_setpoint(st: SetpointStruct) -> Setpoint:
        """A :class:`Setpoint` (fresh arrays) from an ``auv_setpoint_t``."""
        return Setpoint(
            t=float(st.t),
            theta=np.array(st.theta[:]),
            rate=np.array(st.rate[:]),
            accel=np.array(st.accel[:]),
            R=np.array(st.R[:]).reshape(3, 3),
            R_desired=np.array(st.R_desired[:]).reshape(3, 3),
            axis_rate=np.array(st.axis_rate[:]),
            condition=float(st.condition),
            tilt_limited=bool(st.tilt_limited),
            dexterity_limited=bool(st.dexterity_limited),
            rate_limited=bool(st.rate_limited),
            branch_reset=bool(st.branch_reset),
            mission_time=float(st.mission_time),
            speed=float(st.speed),
        )

    def jacobian(self, theta, R) -> np.ndarray:
        """``kernels.jacobian_fast(wrist, theta, R)``: J (3x3, omega = J thetadot).

        Raises:
            SingularityError: det A ~ 0 (a parallel singularity).
        """
        th, Rf = _vec(theta, 3), _vec(R, 9)
        J = np.zeros(9)
        if self._lib.auv_planner_jacobian(self._handle(), th.ctypes.data, Rf.ctypes.data,
                                          J.ctypes.data):
            raise SingularityError("parallel (Type II) singularity: det A ~ 0")
        return J.reshape(3, 3)

    # -- the pieces, for tests (planner.c's test hooks) ------------------------------
    def ik(self, R, prev=None) -> np.ndarray:
        """``SphericalWrist.ik(R, prev)``; raises UnreachableError as it does."""
        Rf = _vec(R, 9)
        pv = None if prev is None else _vec(prev, 3)
        out = np.zeros(3)
        if self._lib.auv_planner_ik(self._handle(), Rf.ctypes.data,
                                    None if pv is None else pv.ctypes.data, out.ctypes.data):
            raise UnreachableError("orientation unreachable (compiled planner)")
        return out

    def constraint_matrices(self, theta, R) -> tuple[np.ndarray, np.ndarray]:
        """``SphericalWrist.constraint_matrices``: (A 3x3, b 3)."""
        th, Rf = _vec(theta, 3), _vec(R, 9)
        A, b = np.zeros(9), np.zeros(3)
        self._lib.auv_planner_constraint_matrices(self._handle(), th.ctypes.data,
                                                  Rf.ctypes.data, A.ctypes.data, b.ctypes.data)
        return A.reshape(3, 3), b

    def limit(self, R, prev, *, guard: bool = True):
        """``WristPlanner.limit``: (R_limited, theta, tilt_limited, dexterity_limited,
        kappa, branch_reset)."""
        Rf, pv = _vec(R, 9), _vec(prev, 3)
        Ro, th, out = np.zeros(9), np.zeros(3), np.zeros(4)
        self._lib.auv_planner_limit(self._handle(), Rf.ctypes.data, pv.ctypes.data,
                                    int(bool(guard)), Ro.ctypes.data, th.ctypes.data,
                                    out.ctypes.data)
        return (Ro.reshape(3, 3), th, bool(out[0]), bool(out[1]), float(out[2]),
                bool(out[3]))


def kappa(A, b) -> float:
    """``kernels.kappa_from_matrices(A, b)`` in C (test hook)."""
    Af, bf = _vec(A, 9), _vec(b, 3)
    return float(_library().auv_planner_kappa(Af.ctypes.data, bf.ctypes.data))


def rotations(a: float, psi: float, b: float, R) -> dict[str, np.ndarray | float]:
    """The C rotation helpers (test hook): ``from_tilt_torsion(a, psi, b)``,
    ``tilt_torsion(R)``, ``tilt(R)``, ``orientation_fast(a, psi, b)`` and
    ``precess_fast(R, a)``."""
    Rf = _vec(R, 9)
    out = np.zeros(31)
    _library().auv_planner_rotations(float(a), float(psi), float(b), Rf.ctypes.data,
                                     out.ctypes.data)
    return {"from_tilt_torsion": out[0:9].reshape(3, 3), "tilt_torsion": tuple(out[9:12]),
            "tilt": float(out[12]), "orientation_fast": out[13:22].reshape(3, 3),
            "precess_fast": out[22:31].reshape(3, 3)}


def hypot(x: float, y: float) -> float:
    """``math.hypot(x, y)`` as planner.c computes it (test hook)."""
    return float(_library().auv_planner_hypot(float(x), float(y)))


def wrap_closed(x: float) -> float:
    """``frames.wrap_closed(x)`` as planner.c computes it (test hook)."""
    return float(_library().auv_planner_wrap_closed(float(x)))
