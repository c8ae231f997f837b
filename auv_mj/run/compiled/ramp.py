"""The environments' high-level drive between two agent commands, compiled
(``auv_mj/control/_c/ramp.c``).

:class:`auv_mj.envs.actuation.ThrustVectorDrive` ramps the three actuator references
across each control step and runs the wrist servo before every physics substep (its
``_before_substep``, the Python reference). :class:`CompiledRamp` runs the same substeps
in one foreign call: the ramp's reference at the end of each substep, the servo at its
own rate (:mod:`auv_mj.run.compiled.servo`), ``mj_step``. The agent's command (the
inverse kinematics, the tilt and rate limits) stays Python, once per control step.
"""

from __future__ import annotations

import ctypes

from auv_mj.plant import hooks, native
from auv_mj.run.compiled.servo import CompiledServo

__all__ = ["CompiledRamp"]

_d, _i = ctypes.c_double, ctypes.c_int


class RampStruct(ctypes.Structure):
    """ramp.c ``auv_ramp_t``, field for field."""

    _fields_ = [("theta0", _d * 3), ("theta1", _d * 3), ("rate", _d * 3), ("t0", _d),
                ("period", _d), ("h", _d), ("home", _d * 3), ("wrist_qpos", _i * 3),
                ("wrist_dof", _i * 3), ("wrist_ctrl", _i * 3)]


def _library() -> ctypes.CDLL:
    lib = native.library()
    if not getattr(lib, "_auv_ramp_bound", False):
        p = ctypes.c_void_p
        lib.auv_ramp_run.restype = ctypes.c_long
        lib.auv_ramp_run.argtypes = [p, p, p, p, ctypes.c_long]
        lib.auv_ramp_size.restype = ctypes.c_long
        if lib.auv_ramp_size() != ctypes.sizeof(RampStruct):
            raise native.NativeUnavailable(
                "auv_mj/control/_c/ramp.c and auv_mj/run/compiled/ramp.py disagree on"
                " auv_ramp_t's size")
        lib._auv_ramp_bound = True
    return lib


class CompiledRamp:
    """The substeps of a :class:`ThrustVectorDrive` in C.

    Args:
        drive: the drive (its servo's gains and its ramp are read from it).
        sim: the :class:`auv_mj.plant.simulator.Simulator` it drives.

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
        self.sync(drive)

    def reset(self) -> None:
        """A fresh servo (``WristServo.reset``): the next substep updates."""
        self.servo.reset()

    def sync(self, drive) -> None:
        """Take the drive's ramp (after its :meth:`command` or reset)."""
        r = self._ramp
        r.theta0[:] = [float(x) for x in drive._theta0]
        r.theta1[:] = [float(x) for x in drive._theta1]
        r.rate[:] = [float(x) for x in drive._rate]
        r.t0 = float(drive._t0)
        r.period = float(drive._period)  # inf until the first command: hold theta1

    def run(self, n: int) -> int:
        """``n`` substeps; the number taken (fewer when MuJoCo flagged the state
        unstable)."""
        sim = self.sim
        taken = self._lib.auv_ramp_run(self.servo._ptr, sim.model._address,
                                       sim.data._address, self._ref, int(n))
        hooks.raise_pending()
        return int(taken)

    def close(self) -> None:
        self.servo.close()
