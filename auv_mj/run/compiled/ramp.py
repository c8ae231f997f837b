"""The environments' high-level drive, compiled (``auv_mj/control/_c/ramp.c`` and
``planner.c``'s ``auv_planner_drive_command``).

:class:`auv_mj.envs.actuation.ThrustVectorDrive` turns each agent command into a
reference ramp for the three actuators (:meth:`ThrustVectorDrive.command`: the thrust
angles' orientation, the tilt limit, the inverse kinematics and the rate limit's
bisection), then ramps the references across the control step and runs the wrist servo
before every physics substep (its ``_before_substep``); that Python is the reference.
:class:`CompiledRamp` does both in C: :meth:`CompiledRamp.command`, one foreign call
per agent step, and :meth:`CompiledRamp.run`, the substeps in one foreign call (the
ramp's reference at the end of each substep, the servo at its own rate
(:mod:`auv_mj.run.compiled.servo`), ``mj_step``). The action's check and the screw
channel stay Python.
"""

from __future__ import annotations

import ctypes

import numpy as np

from auv_mj.plant import hooks, native
from auv_mj.run.compiled.servo import CompiledServo

__all__ = ["CompiledRamp"]

_d, _i = ctypes.c_double, ctypes.c_int


class RampStruct(ctypes.Structure):
    """ramp.c ``auv_ramp_t``, field for field."""

    _fields_ = [("theta0", _d * 3), ("theta1", _d * 3), ("rate", _d * 3), ("t0", _d),
                ("period", _d), ("h", _d), ("home", _d * 3), ("wrist_qpos", _i * 3),
                ("wrist_dof", _i * 3), ("wrist_ctrl", _i * 3)]


# auv_planner_drive_command reads and writes the ramp as its first 11 doubles.
assert [getattr(RampStruct, f).offset for f in ("theta0", "theta1", "rate", "t0", "period")] \
    == [0, 24, 48, 72, 80]


class DriveStruct(ctypes.Structure):
    """planner.c ``auv_drive_t``, field for field."""

    _fields_ = [("scale", _d * 3), ("max_joint_rate", _d), ("command", _d * 3),
                ("saturated", _i), ("rate_limited", _i)]


def _library() -> ctypes.CDLL:
    lib = native.library()
    if not getattr(lib, "_auv_ramp_bound", False):
        p = ctypes.c_void_p
        lib.nogil.auv_ramp_run.restype = ctypes.c_long
        lib.nogil.auv_ramp_run.argtypes = [p, p, p, p, ctypes.c_long]
        lib.auv_ramp_size.restype = ctypes.c_long
        if lib.auv_ramp_size() != ctypes.sizeof(RampStruct):
            raise native.NativeUnavailable(
                "auv_mj/control/_c/ramp.c and auv_mj/run/compiled/ramp.py disagree on"
                " auv_ramp_t's size")
        try:
            lib.auv_planner_drive_command.restype = ctypes.c_int
            lib.auv_planner_drive_command.argtypes = [p, p, p, _d, _d, p]
            lib.auv_planner_drive_size.restype = ctypes.c_long
        except AttributeError:
            raise native.NativeUnavailable(
                "the native library has no auv_planner_drive_command"
                " (auv_mj/control/_c/planner.c)") from None
        if lib.auv_planner_drive_size() != ctypes.sizeof(DriveStruct):
            raise native.NativeUnavailable(
                "auv_mj/control/_c/planner.c and auv_mj/run/compiled/ramp.py disagree on"
                " auv_drive_t's size")
        lib._auv_ramp_bound = True
    return lib


class _Wrist:
    """A C planner holding the drive's wrist (``auv_planner_new`` of
    :func:`auv_mj.run.compiled.planner.wrist_config`), freed with this object."""

    def __init__(self, wrist):
        from auv_mj.run.compiled import planner

        self._lib = planner._library()
        self.config = planner.wrist_config(wrist)
        self.ptr = self._lib.auv_planner_new(self.config.ctypes.data, planner.PLANNER_NCFG)
        if not self.ptr:
            raise MemoryError("auv_planner_new failed")

    def __del__(self) -> None:
        ptr, self.ptr = getattr(self, "ptr", None), None
        if ptr:
            self._lib.auv_planner_free(ptr)


class CompiledRamp:
    """The commands and substeps of a :class:`ThrustVectorDrive` in C.

    Between a reset and the next command or substeps the drive's state is the
    reference (:meth:`sync` takes it); after :meth:`command` this object's ramp is, and
    the drive's attributes are copies of it.

    Args:
        drive: the drive (its servo's gains, its wrist, scales and ramp are read from it).
        sim: the :class:`auv_mj.plant.simulator.Simulator` it drives.

    Attributes:
        synced: whether the ramp holds the drive's state (False after :meth:`reset`:
            the next :meth:`command` or substeps take it first).

    Raises:
        NativeUnavailable: no native library, or a hook of the model runs in Python.
    """

    def __init__(self, drive, sim):
        if not hooks.all_native(sim.model):
            raise native.NativeUnavailable("a hook of the model runs in Python")
        self._lib = _library()
        self.sim = sim
        self.servo = CompiledServo(drive.servo.controller)
        r = self._ramp = RampStruct()
        r.h = float(sim.model.opt.timestep)
        r.home[:] = [float(x) for x in sim.wrist.home_theta()]
        r.wrist_qpos[:] = [int(x) for x in sim.actuated_qpos]
        r.wrist_dof[:] = [int(x) for x in sim.actuated_dof]
        r.wrist_ctrl[:] = [int(x) for x in drive.servo._ctrl]
        self._ref = ctypes.byref(r)
        self._ramp_address = ctypes.addressof(r)
        # theta0, theta1, rate: the drive's state after a compiled command
        self._view = np.frombuffer(r, dtype=np.float64, count=9)
        self._wrist = _Wrist(drive.wrist)
        self._drive = DriveStruct()
        self._drive_ref = ctypes.byref(self._drive)
        self._action = np.zeros(3)
        self._action_address = self._action.ctypes.data
        self.synced = False
        self.sync(drive)

    def reset(self) -> None:
        """A fresh servo (``WristServo.reset``): the next substep updates. The ramp
        takes the drive's state again at the next :meth:`command` or substeps."""
        self.servo.reset()
        self.synced = False

    def sync(self, drive) -> None:
        """Take the drive's ramp and command (after its reset or a Python command)."""
        r = self._ramp
        r.theta0[:] = [float(x) for x in drive._theta0]
        r.theta1[:] = [float(x) for x in drive._theta1]
        r.rate[:] = [float(x) for x in drive._rate]
        r.t0 = float(drive._t0)
        r.period = float(drive._period)  # inf until the first command: hold theta1
        dr = self._drive
        s = drive.scales
        dr.scale[:] = [float(s.thrust_pan), float(s.thrust_tilt), float(s.spin_rate)]
        dr.command[:] = [float(x) for x in drive._command]
        self.synced = True

    def command(self, drive, a, period: float, t: float) -> None:
        """:meth:`ThrustVectorDrive.command`'s kinematics for the control step [t, t +
        period] from the checked action ``a`` in C; the drive's state (its ramp, its
        command, ``saturated``, ``rate_limited``) is updated as the Python would.

        Raises:
            UnreachableError: as the Python (which then runs, for its message).
        """
        if not self.synced:
            self.sync(drive)
        buf, dr = self._action, self._drive
        buf[0], buf[1], buf[2] = a[0], a[1], a[2]
        dr.max_joint_rate = drive.max_joint_rate
        if self._lib.auv_planner_drive_command(self._wrist.ptr, self._drive_ref,
                                               self._action_address, period, t,
                                               self._ramp_address):
            self.synced = False
            drive._command_python(a, period, t)  # raises as the Python does
            return
        v = self._view
        drive._theta0 = v[0:3].copy()
        drive._theta1 = v[3:6].copy()
        drive._rate = v[6:9].copy()
        drive._t0 = t
        drive._period = period
        c = dr.command
        drive._command = (c[0], c[1], c[2])
        drive.spin = c[2]
        drive.saturated = bool(dr.saturated)
        drive.rate_limited = bool(dr.rate_limited)

    def run(self, n: int) -> int:
        """``n`` substeps; the number taken (fewer when MuJoCo flagged the state
        unstable)."""
        sim = self.sim
        # GIL released: other threads' environments step meanwhile (envs.batch)
        taken = self._lib.nogil.auv_ramp_run(self.servo._ptr, sim.model._address,
                                       sim.data._address, self._ref, int(n))
        hooks.raise_pending()
        return int(taken)

    def close(self) -> None:
        self.servo.close()
