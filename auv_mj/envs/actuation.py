"""Turn agent actions into actuator inputs: the two action modes of the tasks.

Every action is normalised to [-1, 1] per element (values outside are clipped; a
non-finite value raises ``ValueError``).

``"high"`` (:class:`ThrustVectorDrive`)
    ``[delta_r, delta_d, duct_spin_rate, screw_speed]``:

    ========  ===================  ===========================================
    element   physical quantity    scale (value at +1)
    ========  ===================  ===========================================
    0         thrust pan delta_r   :attr:`ActionScales.thrust_pan` (30 deg)
    1         thrust tilt delta_d  :attr:`ActionScales.thrust_tilt` (30 deg)
    2         duct spin rate       :attr:`ActionScales.spin_rate` (2 pi rad/s,
                                   the paper's 60 rpm)
    3         screw speed command  the screw motor's ``ctrlrange`` (1500 rpm)
    ========  ===================  ===========================================

    delta_r and delta_d are the thrust angles of the paper's eq. 3.5
    (:func:`auv_mj.base.frames.orientation`: delta_r pans the thrust about hull z, positive
    delta_d points it towards hull +z). The duct spin angle integrates the spin rate.
    Each control step the drive builds the platform orientation for the end of the
    step (:func:`auv_mj.kinematics.kernels.orientation_fast`, ``frames.orientation``
    in scalar arithmetic), limits its tilt (``wrist.saturate``), solves the inverse
    kinematics on the branch of the previous solution (``wrist.ik(R, prev=...)``) and
    ramps the three actuator references linearly across the step (at most
    :attr:`ActionScales.max_joint_rate`), with the ramp's slope as rate feed-forward,
    into a :class:`auv_mj.control.servo.WristServo`. The servo runs before every
    physics substep at its own rate (1 kHz by default) and writes the armature
    voltages, as in a CLI run. By default (``compiled``) the command's kinematics and
    the substeps run in C (:class:`auv_mj.run.compiled.ramp.CompiledRamp`), the same
    to the bit as the Python here (``tests/test_compiled_envs.py``). This adapter is
    deliberately small: issue 4's planner (:mod:`auv_mj.control.planner`,
    :mod:`auv_mj.control.trim`) may replace :meth:`ThrustVectorDrive.command` with its
    reference generator; the servo and the physics stay as they are.

``"low"`` (:class:`VoltageDrive`)
    ``[V_1, V_2, V_3, screw_speed]``: the three wrist motor armature voltages, scaled
    by the motors' ``ctrlrange`` (the 24 V supply), held for the control step; and the
    screw speed command as above. The agent is the wrist servo.

Tasks that set the screw speed themselves (``cancel_roll``) drop the last element.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from dm_env import specs

from auv_mj.control.servo import ServoGains, WristServo
from auv_mj.kinematics.kernels import orientation_fast

__all__ = ["ACTION_MODES", "ActionScales", "ThrustVectorDrive", "VoltageDrive", "make_drive"]

ACTION_MODES = ("high", "low")

_HIGH_NAMES = ("delta_r", "delta_d", "duct_spin_rate", "screw_speed")

TRACKABLE_RATE_FRACTION = 1.0 / 3.0
"""The default reference rate limit as a fraction of the motors' no-load speed. At the
cone's edge a duct spinning at full rate drives the joints at up to three times the
spin rate, while the current limit caps their acceleration (i_max K_t / (J_r i_r), 30
rad/s^2 here) and the duct's loads take part of the torque: a faster reference leaves
the servo current-limited and the tracking error carries the platform out of the
workspace. Measured with constant +1 actions on ``hold_attitude`` (20 s episodes,
seeds 0-2): 8 rad/s faulted 3 of 3 within 1.3 s (tilt 50-55 deg), 4 rad/s none
(``tests/test_envs.py``)."""
_LOW_NAMES = ("motor_1_voltage", "motor_2_voltage", "motor_3_voltage", "screw_speed")


@dataclass(frozen=True, slots=True)
class ActionScales:
    """Physical value of a high-level action element at +1.

    Attributes:
        thrust_pan: delta_r at +1 (rad).
        thrust_tilt: delta_d at +1 (rad). Pan and tilt together may exceed the wrist's
            tilt limit; ``wrist.saturate`` then keeps their direction.
        spin_rate: duct spin rate at +1 (rad/s).
        max_joint_rate: rate limit of the actuator references (rad/s): a command that
            would move an actuator faster is approached along the thrust angles, inside
            the workspace, as far as this rate allows. None (default):
            :data:`TRACKABLE_RATE_FRACTION` of the motors' no-load speed at the joint,
            V_s / (K_w i_r) (12 rad/s for the default vehicle, so 4 rad/s).
    """

    thrust_pan: float = math.radians(30.0)
    thrust_tilt: float = math.radians(30.0)
    spin_rate: float = 2.0 * math.pi
    max_joint_rate: float | None = None

    def __post_init__(self) -> None:
        for name in ("thrust_pan", "thrust_tilt", "spin_rate", "max_joint_rate"):
            value = getattr(self, name)
            if value is None and name == "max_joint_rate":
                continue
            if not (math.isfinite(value) and value > 0.0):
                raise ValueError(f"ActionScales.{name} = {value!r}: expected > 0")


def _check_action(action, n: int) -> np.ndarray:
    a = np.asarray(action, dtype=float)
    if a.shape != (n,):
        raise ValueError(f"expected an action of shape ({n},), got {a.shape}")
    if not np.isfinite(a).all():
        raise ValueError(f"action has non-finite elements: {a}")
    return a.clip(-1.0, 1.0)  # a new array (np.clip's arithmetic)


class _Drive:
    """Shared parts: the action spec and the screw channel."""

    names: tuple[str, ...] = ()

    def __init__(self, physics, *, screw_channel: bool = True):
        self.screw_channel = screw_channel
        m = physics.model.ptr
        self.screw_max = float(m.actuator_ctrlrange[physics.screw_motor_id][1])
        self.n = len(self.names) if screw_channel else len(self.names) - 1

    def action_spec(self) -> specs.BoundedArray:
        names = self.names if self.screw_channel else self.names[:-1]
        return specs.BoundedArray(
            shape=(self.n,), dtype=np.float64, minimum=-1.0, maximum=1.0,
            name=",".join(names),
        )

    def reset(self, physics) -> None:
        raise NotImplementedError

    def command(self, physics, action, period: float) -> np.ndarray:
        raise NotImplementedError

    def _screw(self, physics, a: np.ndarray) -> None:
        if self.screw_channel:
            physics.data.ptr.ctrl[physics._screw_ctrl] = a[-1] * self.screw_max


class VoltageDrive(_Drive):
    """``"low"`` actions: wrist armature voltages and the screw speed command."""

    names = _LOW_NAMES

    def __init__(self, physics, *, screw_channel: bool = True):
        super().__init__(physics, screw_channel=screw_channel)
        m = physics.model.ptr
        self.volt_max = np.asarray(m.actuator_ctrlrange[physics.wrist_motor_ids][:, 1])

    def reset(self, physics) -> None:
        physics.set_substep_callback(None)
        physics.data.ptr.ctrl[physics._wrist_ctrl] = 0.0

    def command(self, physics, action, period: float) -> np.ndarray:
        """Write the voltages (and screw command) for the coming control step."""
        a = _check_action(action, self.n)
        physics.data.ptr.ctrl[physics._wrist_ctrl] = a[:3] * self.volt_max
        self._screw(physics, a)
        return a


_RATE_BISECTIONS = 12  # fraction of the approach resolved to 2^-12


class ThrustVectorDrive(_Drive):
    """``"high"`` actions: thrust angles, duct spin rate and screw speed.

    Args:
        physics: the :class:`~auv_mj.envs.physics.Physics`.
        scales: physical value of each action element at +1.
        gains: wrist servo gains (``ServoGains.from_params`` of the vehicle if None).
        screw_channel: whether the action's last element commands the screw.

    Attributes:
        servo: the :class:`~auv_mj.control.servo.WristServo`.
        saturated: whether the last command's tilt was limited by ``wrist.saturate``.
        rate_limited: whether the last command was limited by ``max_joint_rate``.
        max_joint_rate: the reference rate limit in force (rad/s).
    """

    names = _HIGH_NAMES

    def __init__(self, physics, *, scales: ActionScales | None = None,
                 gains: ServoGains | None = None, screw_channel: bool = True,
                 compiled: bool | None = None):
        super().__init__(physics, screw_channel=screw_channel)
        self.compiled = compiled
        self._compiled = None  # the CompiledRamp, made at the first command
        self.scales = scales or ActionScales()
        self.wrist = physics.geometry.wrist
        sp = physics.params.servo
        self.max_joint_rate = (self.scales.max_joint_rate or TRACKABLE_RATE_FRACTION
                               * sp.supply_voltage / (sp.back_emf_constant * sp.gear_ratio))
        self.servo = WristServo(physics.sim, gains)
        self._h = float(physics.model.ptr.opt.timestep)
        self.saturated = False
        self.rate_limited = False
        self.reset(physics)

    def reset(self, physics) -> None:
        """Hold the current wrist pose; zero the servo. Call after the state is set."""
        self.servo = WristServo(physics.sim, self.servo.gains)
        theta = physics.wrist_angles()
        self._theta0 = theta
        self._theta1 = theta
        self._rate = np.zeros(3)
        self._t0 = float(physics.data.ptr.time)
        self._period = math.inf
        self.spin = float(physics.thrust_angles()[2])
        pan, tilt, _ = physics.thrust_angles()
        self._command = (float(pan), float(tilt), self.spin)  # thrust angles reached (rad)
        self.saturated = False
        if self._compiled is not None:
            self._compiled.reset()
        physics.set_substep_callback(_Substeps(self))

    def command(self, physics, action, period: float) -> np.ndarray:
        """Set the references for the control step [t, t + period] from ``action``
        (in C when the drive's substeps are: :meth:`_command_python` is the reference)."""
        a = _check_action(action, self.n)
        t = float(physics.data.ptr.time)
        ramp = self._compiled_ramp(physics) if self.compiled is not False else None
        if ramp is not None:
            ramp.command(self, a, period, t)
        else:
            self._command_python(a, period, t)
        self._screw(physics, a)
        return a

    def _command_python(self, a: np.ndarray, period: float, t: float) -> None:
        """:meth:`command` after the action's check, in Python (the compiled twin is
        ``auv_planner_drive_command``, auv_mj/control/_c/planner.c). The orientations
        are ``kernels.orientation_fast`` (scalar arithmetic, which the C repeats to the
        bit; ``frames.orientation``'s matrix products go through BLAS)."""
        s = self.scales
        target = (a[0] * s.thrust_pan, a[1] * s.thrust_tilt,
                  self.spin + a[2] * s.spin_rate * period)
        R, self.saturated = self.wrist.saturate(orientation_fast(*target))
        theta = self.wrist.ik(R, prev=self._theta1)
        limit = self.max_joint_rate * period
        self.rate_limited = float(np.abs(theta - self._theta1).max()) > limit
        if self.rate_limited:
            # Approach the target along the thrust angles from the last command, each
            # point saturated into the workspace, as far as the joints' rate limit
            # allows (bisection): every reference is an IK solution of an orientation
            # inside the workspace. (Scaling the joint step instead leaves the
            # workspace: a straight line in joint space is not one in orientation.)
            start = self._command
            lo, theta_lo, cmd_lo = 0.0, self._theta1, start
            hi = 1.0
            for _ in range(_RATE_BISECTIONS):
                mid = 0.5 * (lo + hi)
                cmd = tuple(c0 + mid * (c1 - c0) for c0, c1 in zip(start, target))
                Rm, _ = self.wrist.saturate(orientation_fast(*cmd))
                th = self.wrist.ik(Rm, prev=self._theta1)
                if float(np.abs(th - self._theta1).max()) <= limit:
                    lo, theta_lo, cmd_lo = mid, th, cmd
                else:
                    hi = mid
            theta, target = theta_lo, cmd_lo
        self._command = target
        self.spin = target[2]
        self._theta0, self._theta1 = self._theta1, theta
        self._rate = (theta - self._theta0) / period
        self._t0 = t
        self._period = period
        if self._compiled is not None:
            self._compiled.synced = False  # its ramp is behind: it takes this one

    def reference(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """Actuator angle and rate references (rad, rad/s) for the substep starting at
        time ``t`` (s): the ramp's value at the end of that substep."""
        tau = t + self._h - self._t0
        if tau >= self._period - 1e-12:
            return self._theta1, (self._rate if tau <= self._period + 1e-12 else np.zeros(3))
        return self._theta0 + self._rate * max(tau, 0.0), self._rate

    def _before_substep(self, physics) -> None:
        theta, rate = self.reference(float(physics.data.ptr.time))
        self.servo.apply(theta, rate)

    def _compiled_ramp(self, physics):
        """The compiled command and substeps
        (:class:`auv_mj.run.compiled.ramp.CompiledRamp`), made once; None when
        ``compiled`` is False or (``compiled`` None) they cannot run."""
        if self._compiled is None and self.compiled is not False:
            from auv_mj.plant.native import NativeUnavailable, disabled
            from auv_mj.run.compiled.ramp import CompiledRamp

            try:
                if disabled():
                    raise NativeUnavailable("AUV_MJ_NO_NATIVE is set")
                self._compiled = CompiledRamp(self, physics.sim)
            except NativeUnavailable:
                if self.compiled:
                    raise
                self.compiled = False
        return self._compiled


class _Substeps:
    """:class:`ThrustVectorDrive`'s substep callback for :meth:`Physics.step`: the
    Python reference (``__call__``, before each substep) and its compiled twin
    (:meth:`run`, all the substeps of a control step in one foreign call, the same to
    the bit: ``tests/test_compiled_envs.py``)."""

    def __init__(self, drive: ThrustVectorDrive):
        self.drive = drive

    def __call__(self, physics) -> None:
        self.drive._before_substep(physics)

    def run(self, physics, nstep: int) -> bool:
        """Advance ``nstep`` substeps compiled; False (nothing done) when the drive has
        no compiled twin, and the caller steps with :meth:`__call__`."""
        ramp = self.drive._compiled_ramp(physics)
        if ramp is None:
            return False
        if not ramp.synced:  # a reset (or a Python command) since its last command
            ramp.sync(self.drive)
        ramp.run(nstep)
        return True


def make_drive(mode: str, physics, *, scales: ActionScales | None = None,
               gains: ServoGains | None = None, screw_channel: bool = True,
               compiled: bool | None = None) -> _Drive:
    """The drive of action mode ``mode`` (``"high"`` or ``"low"``); ``compiled``: the
    high-level drive's substeps in C (None: when they can run; True: required; False:
    Python)."""
    if mode == "high":
        return ThrustVectorDrive(physics, scales=scales, gains=gains,
                                 screw_channel=screw_channel, compiled=compiled)
    if mode == "low":
        if scales is not None or gains is not None:
            raise ValueError("action_mode 'low' takes no action scales or servo gains")
        return VoltageDrive(physics, screw_channel=screw_channel)
    raise ValueError(f"action_mode = {mode!r}: expected one of {', '.join(ACTION_MODES)}")
