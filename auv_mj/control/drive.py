"""The wrist drive: the only writer of the wrist motors' ``ctrl``.

``kind = "servo"`` is the paper's servo (:mod:`auv_mj.control.servo`); ``kind =
"ideal"`` the stiff stand-in joint PD (:class:`JointPD`). Voltages in V, angles in
rad at the actuated joints.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from auv_mj.control.planner import Setpoint
from auv_mj.control.servo import ServoGains, WristServo

JOINT_PD_BANDWIDTH_HZ = 20.0
"""The default natural frequency of :class:`JointPD` (Hz): the wrist bench's and the
scenario's ``controller.gains.wrist_bandwidth_hz``."""


class WristDrive:
    """Drives the three wrist actuators towards the planner's set-points.

    ``kind = "servo"`` (default): :class:`auv_mj.control.servo.WristServo`, the lead-corrector
    servo of paper Table I closed on the motor-shaft angle (S2) with the feed-forwards
    and the dry-friction compensation of :class:`auv_mj.control.servo.ServoGains`, run at the
    control rate with the voltage held in between. Its options are
    ``[controller.servo]`` (:data:`auv_mj.run.options.SERVO_OPTIONS`); ``load_feedforward`` (on by default) adds
    the paper's S_m compensation of the disturbance torques (Fig. 10): the wrist's
    static loads at the measured state (weights less the buoyancy of what the bodies
    displace, the duct's hydrodynamic force and torque; ``_Loop._load_torque``)
    carried to the joints by -J^T. Without it the S2 loop's 100 N m/rad joint
    stiffness lets the duct sag under its net weight and the tilted duct's side force
    (0.97 deg of propeller-axis error in the paper's mission on the bench, 2.3 deg
    free; docs/fidelity.md 7).

    ``kind = "ideal"``: the stand-in, the stiff joint PD with rate feed-forward of
    :class:`auv_mj.control.drive.JointPD` (natural frequency ``wrist_bandwidth_hz``, critical
    damping on the reflected rotor inertia, the reference taken at the end of the
    control period), close to ideal actuators.

    Args:
        sim: the simulator.
        kind: ``"servo"`` or ``"ideal"``.
        gains: every key of :data:`auv_mj.run.options.DRIVE_GAINS` (resolved by the loop).
        servo: every servo option, resolved (:func:`auv_mj.run.options.servo_options`).
        period: control period (s).
    """

    def __init__(self, sim, *, kind: str = "servo",
                 gains: dict[str, float] | None = None, servo: dict[str, Any] | None = None,
                 period: float):
        if kind not in ("servo", "ideal"):
            raise ValueError(f"kind = {kind!r}: expected servo or ideal")
        self.sim = sim
        self.kind = kind
        self.period = period
        gains = dict(gains or {})
        opts = dict(servo or {})
        self.load_feedforward = bool(opts.pop("load_feedforward"))
        s = sim.params.servo
        self._vs = s.supply_voltage
        self._i_max = s.current_limit
        # current_fraction's slots in data.act (the dcmotor currents)
        self._act_adr = sim.wrist_current_slots.tolist()
        self._gear = s.gear_ratio
        self._servo = None
        self._pd = None
        if kind == "servo":
            self.gains = ServoGains.from_params(s, rate_hz=1.0 / period, **opts)
            self._servo = WristServo(sim, self.gains)
        else:
            self.gains = None
            self._pd = JointPD(sim, gains["wrist_bandwidth_hz"])
        self._sat = 0

    def update(self, sp, rate=None, load_torque=None) -> None:
        """Write the wrist motor voltages for this control period into ``data.ctrl``.

        Args:
            sp: the planner's :class:`~auv_mj.control.planner.Setpoint`, or (as before the
                planner) the actuator angle references themselves (rad), with ``rate``.
            rate: the rate references (rad/s) when ``sp`` is an array of angles.
            load_torque: expected joint load torques (N m) for the servo's
                feed-forward, or None.
        """
        if isinstance(sp, Setpoint):
            theta, rate, accel = sp.theta, sp.rate, sp.accel
        else:
            theta = np.asarray(sp, dtype=float)
            rate = np.zeros(3) if rate is None else np.asarray(rate, dtype=float)
            accel = None
        if self._servo is not None:
            self._servo.apply(theta, rate, accel,
                              load_torque if self.load_feedforward else None)
            self._sat = int(self._servo.controller.saturated.sum())
        else:
            self._pd.apply(theta + rate * self.period, rate)
            ctrl = self.sim.data.ctrl[self.sim.wrist_motor_ids]
            self._sat = int((np.abs(ctrl) >= self._vs * (1 - 1e-12)).sum())

    def current_fraction(self) -> float:
        """The largest wrist motor current as a fraction of the amplifier limit (0 for
        the ideal drive, whose PD has no current)."""
        if self._servo is None:
            return 0.0
        act = self.sim.data.act
        return max(abs(float(act[a])) for a in self._act_adr) / self._i_max

    def signals(self) -> dict[str, float]:
        """Drive signals for the time series (name with unit -> value)."""
        sim = self.sim
        ids = sim.wrist_motor_ids
        ctrl = sim.data.ctrl[ids]
        amps = sim.wrist_motor_currents()
        torque = sim.data.actuator_force[ids] * self._gear
        out = {}
        for i in range(3):
            out[f"motor{i + 1}_voltage_v"] = float(ctrl[i])
        for i in range(3):
            out[f"motor{i + 1}_current_a"] = float(amps[i])
        for i in range(3):
            out[f"motor{i + 1}_torque_nm"] = float(torque[i])
        out["servo_saturated"] = float(self._sat)
        return out

    @classmethod
    def signal_names(cls) -> list[str]:
        """Names :meth:`signals` returns, in order."""
        return ([f"motor{i}_voltage_v" for i in (1, 2, 3)]
                + [f"motor{i}_current_a" for i in (1, 2, 3)]
                + [f"motor{i}_torque_nm" for i in (1, 2, 3)] + ["servo_saturated"])


class JointPD:
    """Stiff PD on the three actuated wrist joints, delivered as motor voltage.

    Natural frequency ``bandwidth_hz`` and critical damping, sized on the reflected
    rotor inertia J_a i_r^2 (kg m^2 at the joint). The joint torque tau becomes the
    current i* = tau / (i_r K_m), clamped to the amplifier's current limit, and the
    voltage V = R_a i* + K_w i_r w, the steady-state drive law of a torque-mode
    amplifier (the one MuJoCo's ``dcmotor`` controller uses), clamped to its supply;
    the current then follows i* with the electrical time constant L/R_a = 10 ms. A
    stand-in for the paper's servo (:mod:`auv_mj.control.servo`), used by the bench and by the
    scenario runner's :class:`auv_mj.control.drive.WristDrive`.

    Args:
        sim: the simulator whose wrist motors it drives.
        bandwidth_hz: closed-loop natural frequency (Hz).
        amplifier: supply voltage (V) and current limit (A); ``[servo]``'s when None.
    """

    def __init__(
        self,
        sim,
        bandwidth_hz: float = JOINT_PD_BANDWIDTH_HZ,
        amplifier: tuple[float, float] | None = None,
    ):
        s = sim.params.servo
        inertia = s.rotor_inertia * s.gear_ratio**2  # kg m^2 at the joint
        wn = 2 * math.pi * bandwidth_hz
        self.sim = sim
        self.bandwidth_hz = float(bandwidth_hz)
        self.kp = inertia * wn**2  # N m/rad at the joint
        self.kd = 2 * inertia * wn  # N m s/rad at the joint
        self.gear_ratio = s.gear_ratio
        self.supply_voltage, self.current_limit = amplifier or (
            s.supply_voltage, s.current_limit
        )
        self._amps_per_nm = 1.0 / (s.gear_ratio * s.torque_constant)  # A per joint N m
        self._resistance = s.resistance
        self._emf = s.back_emf_constant * s.gear_ratio  # V per joint rad/s
        ctrladr = sim.model.actuator_ctrladr[sim.wrist_motor_ids]
        self._ctrl = np.asarray(ctrladr, dtype=int)

    def apply(self, theta_ref: np.ndarray, rate_ref: np.ndarray) -> np.ndarray:
        """Write the motor voltages for this reference into ``data.ctrl``.

        Args:
            theta_ref: actuator angle references (rad).
            rate_ref: actuator rate references (rad/s), the feed-forward.

        Returns:
            The tracking error ``theta_ref - theta`` (rad) the voltages came from.
        """
        sim = self.sim
        err = theta_ref - sim.wrist_angles
        rate = sim.wrist_rates
        tau = self.kp * err + self.kd * (rate_ref - rate)  # N m at the joint
        i = np.clip(tau * self._amps_per_nm, -self.current_limit, self.current_limit)
        v = self._resistance * i + self._emf * rate
        vs = self.supply_voltage
        sim.data.ctrl[self._ctrl] = np.clip(v, -vs, vs)
        return err
