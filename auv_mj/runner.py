"""Run a :class:`~auv_mj.scenario.Scenario` headless and write its run folder.

The loop, per physics step of ``scenario.timestep_s``:

1. every control period (``controller.rate_hz``) :class:`_Loop` takes the mission's
   command (thrust pan ``delta_r``, tilt ``delta_d``, screw speed, and the duct spin
   angle: the integral of ``duct_spin_rpm`` plus, with ``controller.trim``, the spin
   rate of the roll controller :class:`auv_mj.trim.TrimController`), and the
   :class:`auv_mj.planner.WristPlanner` turns it into actuator set-points (inverse
   kinematics with the paper's branch rule, workspace and dexterity limits, rate and
   acceleration feed-forward by differencing, ``controller.spin_mode``); the
   :class:`WristDrive` turns those into the wrist motors' armature voltages (the
   servo of :mod:`auv_mj.servo`, or the stand-in joint PD with ``kind = "ideal"``);
   the screw speed command goes to ``data.ctrl[sim.screw_motor_id]`` in rad/s;
2. every log period (``output.log_rate_hz``) one row of the time series is sampled
   (states, commands, drive and trim signals, the paper's propeller-axis error,
   closure errors, and the simulator's ``force_terms()`` if it has them) and the
   recorder captures the body poses;
3. ``sim.step()``.

The plant: the simulator of :func:`build_simulator`, plus the Stribeck drop of the wrist
joints' dry friction (:class:`auv_mj.servo.StribeckFriction`) whenever the vehicle's
``[servo] coulomb_friction`` is below its ``static_friction``.

The run folder (``timeseries.csv``, ``summary.json``, ``scenario.resolved.toml``,
``recording.rrd``, ``report.png``) is built in a hidden ``.<name>.partial`` folder
next to the target and renamed into place at the end. A run that raises leaves
``<name>.failed/`` with ``error.txt`` (and whatever partial files there were) instead.

The controller seam: :class:`WristDrive` is the only place that writes the wrist
motors' ``ctrl``. Its option lists (:attr:`WristDrive.GAINS` for the stand-in,
:attr:`WristDrive.SERVO` for the servo, :attr:`WristDrive.TRIM` for the trim
controller) are what the scenario loader validates ``[controller.gains]``,
``[controller.servo]`` and ``[controller.trim_gains]`` against.

Metrics (:data:`METRICS`) are computed from the logged samples, so their time
resolution is the log rate.
"""

from __future__ import annotations

import bisect
import datetime as _dt
import json
import math
import os
import platform
import shutil
import time
import traceback
from collections.abc import Callable
from dataclasses import dataclass, replace as _replace
from importlib import metadata
from pathlib import Path
from typing import Any

import mujoco
import numpy as np

from auv_mj import hooks
from auv_mj import wrist as wk
from auv_mj.bench import JointPD
from auv_mj.environment import Environment
from auv_mj.hydrodynamics import PlantCoefficients, duct_fin_torque, ring_wing_force
from auv_mj.mjcf import names as N
from auv_mj.mjcf.servo import current_slots, motor_currents
from auv_mj.planner import (
    AxisPlaneError,
    Setpoint,
    TimeScaling,
    WristPlanner,
    condition_number,
    jacobian_fast,
)
from auv_mj.rotations import rot_x, rot_y, rot_z
from auv_mj import guidance as gd
from auv_mj.scenario import CHANNELS, Command, Scenario, Sine, dumps_toml, resolved_dict
from auv_mj.sensors import SensorNoise, Sensors
from auv_mj.servo import ServoGains, StribeckFriction, WristServo
from auv_mj.sim import Simulator
from auv_mj.trim import DuctTorqueModel, TrimController, TrimGains

__all__ = [
    "GainSpec",
    "OptionSpec",
    "DRIVE_KINDS",
    "WristDrive",
    "MissionExecutor",
    "Metric",
    "METRICS",
    "GUIDANCE_METRICS",
    "GUIDANCE_COLUMNS",
    "build_guidance",
    "guidance_metrics",
    "RunError",
    "RunFolderError",
    "RunResult",
    "build_simulator",
    "simulate",
    "run_scenario",
    "default_run_folder",
    "FILES",
]

FILES = ("scenario.resolved.toml", "timeseries.csv", "summary.json")
"""Files every run folder has; ``recording.rrd`` and ``report.png`` unless turned off."""

_RPM = 2.0 * math.pi / 60.0  # rad/s per rpm
_WRIST_BODY = wk.R_BODY_WRIST.T  # hull^T platform @ this = the platform in the hull frame


# --------------------------------------------------------------------------------------
# The controller seam
# --------------------------------------------------------------------------------------
@dataclass(frozen=True)
class GainSpec:
    """One entry of ``[controller.gains]``: default and allowed range (lo exclusive)."""

    default: float
    lo: float
    hi: float
    unit: str
    doc: str


@dataclass(frozen=True)
class OptionSpec:
    """One entry of ``[controller.servo]`` or ``[controller.trim_gains]``.

    Attributes:
        default: the value when the file leaves it out; None for a number taken from
            the vehicle (``vehicle_key`` of ``[servo]``).
        type: ``"number"`` (in [lo, hi], lo exclusive when ``lo_open``), ``"choice"``
            (one of ``choices``) or ``"bool"``.
        unit, doc: for the schema reference.
    """

    default: Any
    type: str
    doc: str
    unit: str = ""
    lo: float | None = None
    hi: float | None = None
    lo_open: bool = False
    choices: tuple[str, ...] = ()
    vehicle_key: str | None = None


DRIVE_KINDS = ("servo", "ideal")
"""``controller.kind``: ``"servo"`` (the paper's servo, :mod:`auv_mj.servo`) or
``"ideal"`` (the stiff stand-in joint PD of :class:`auv_mj.bench.JointPD`)."""

_G = ServoGains.__dataclass_fields__
_T = TrimGains.__dataclass_fields__


def _num(name, doc, unit, lo, hi, *, lo_open=False, fields=_G, **kw) -> OptionSpec:
    return OptionSpec(default=kw.pop("default", fields[name].default), type="number",
                      doc=doc, unit=unit, lo=lo, hi=hi, lo_open=lo_open, **kw)


class WristDrive:
    """Drives the three wrist actuators towards the planner's set-points.

    ``kind = "servo"`` (default): :class:`auv_mj.servo.WristServo`, the lead-corrector
    servo of paper Table I closed on the motor-shaft angle (S2) with the feed-forwards
    and the dry-friction compensation of :class:`auv_mj.servo.ServoGains`, run at the
    control rate with the voltage held in between. Its options are
    ``[controller.servo]`` (:attr:`SERVO`); ``load_feedforward`` (on by default) adds
    the paper's S_m compensation of the disturbance torques (Fig. 10): the wrist's
    static loads at the measured state (weights, the duct's hydrodynamic force and
    torque; ``_Loop._load_torque``) carried to the joints by -J^T. Without it the S2
    loop's 100 N m/rad joint stiffness lets the duct sag about 0.7 deg under its weight
    and the tilted duct's side force (1.4 deg of propeller-axis error in the paper's
    mission on the bench, 3.4 deg free).

    ``kind = "ideal"``: the stand-in, the stiff joint PD with rate feed-forward of
    :class:`auv_mj.bench.JointPD` (natural frequency ``wrist_bandwidth_hz``, critical
    damping on the reflected rotor inertia, the reference taken at the end of the
    control period), close to ideal actuators.

    Args:
        sim: the simulator.
        kind: one of :data:`DRIVE_KINDS`.
        gains: every key of :attr:`GAINS` (the loader fills in defaults).
        servo: every key of :attr:`SERVO`.
        period: control period (s).
    """

    GAINS: dict[str, GainSpec] = {
        "wrist_bandwidth_hz": GainSpec(
            default=20.0, lo=0.0, hi=200.0, unit="Hz",
            doc="natural frequency of the stand-in joint PD (critically damped;"
                " kind = \"ideal\")",
        ),
    }

    SERVO: dict[str, OptionSpec] = {
        "amplifier_gain": _num(
            "amplifier_gain", "K_a, V per rad of feedback error; 0.2 with motor-shaft"
            " feedback is S2 (20 V/rad at the joint), 0.805 is S4 (80.5 V/rad)", "V/rad",
            0.0, 100.0, lo_open=True, default=None, vehicle_key="amplifier_gain"),
        "feedback": OptionSpec(
            "motor", "choice", "error on the motor-shaft angle (S2) or the paper's"
            " literal joint angle (S1, 100x slower)", choices=("motor", "joint")),
        "discretization": OptionSpec(
            "tustin", "choice", "discretization of the lead corrector",
            choices=("tustin", "zoh")),
        "velocity_feedforward": _num(
            "velocity_feedforward", "fraction of the back-EMF and viscous voltage fed"
            " forward from the set-point rate (0: the paper's pure error loop)", "-",
            0.0, 2.0),
        "acceleration_feedforward": _num(
            "acceleration_feedforward", "fraction of the inertia current fed forward"
            " from the set-point acceleration", "-", 0.0, 2.0),
        "inductance_feedforward": _num(
            "inductance_feedforward", "fraction of L di/dt of the feed-forward current",
            "-", 0.0, 2.0),
        "load_feedforward": OptionSpec(
            True, "bool", "feed forward the wrist's static loads (weight of the links,"
            " platform, duct and screw; the duct's side force, drag and water torque)"
            " carried to the joints by -J^T: the paper's S_m compensation of Q_c"),
        "friction_compensation": _num(
            "friction_compensation", "c_f, fraction of the Coulomb friction compensated"
            " (paper 5.2: 0.8)", "-", 0.0, 2.0),
        "friction_source": OptionSpec(
            "reference", "choice", "direction of the friction compensation: the"
            " set-point rate or the measured rate", choices=("reference", "measured")),
        "friction_velocity": _num(
            "friction_velocity", "width of the compensation's smooth sign (motor shaft)",
            "rad/s", 0.0, 1000.0, lo_open=True),
        "integral_time": _num(
            "integral_time", "T_i of an integral action (0: none, as the paper)", "s",
            0.0, 100.0),
        "tracking_time": _num(
            "tracking_time", "T_t of the integral's back-calculation anti-windup"
            " (0: sqrt(T_i (T1 - T2)))", "s", 0.0, 100.0),
        "anti_windup": OptionSpec(True, "bool", "back-calculation anti-windup of the"
                                  " integral"),
    }

    TRIM: dict[str, OptionSpec] = {
        "kp": _num("kp", "roll-angle gain, as a roll torque demand", "N m/rad", 0.0, 1e4,
                   fields=_T),
        "ki": _num("ki", "roll integral gain", "N m/(rad s)", 0.0, 1e4, fields=_T),
        "kd": _num("kd", "roll-rate gain", "N m s/rad", 0.0, 1e4, fields=_T),
        "feedforward": OptionSpec(True, "bool", "the duct-torque model's spin that"
                                  " cancels the screw torque (eq. 5.1's n term)"),
        "max_spin_rpm": _num("max_spin_rpm", "limit of the trim's duct spin", "rpm", 0.0,
                             600.0, lo_open=True, fields=_T),
        "max_accel_rpm_s": _num("max_accel_rpm_s", "limit of the rate of change of the"
                                " trim's duct spin", "rpm/s", 0.0, 1e4, lo_open=True,
                                fields=_T),
        "bandwidth": _num("bandwidth", "natural frequency of the trim's critically damped"
                          " output filter", "rad/s", 0.0, 1e3, lo_open=True, fields=_T),
        "min_flow": _num("min_flow", "floor on the duct's axial flow in the feedback's"
                         " torque sensitivity", "m/s", 0.0, 10.0, lo_open=True, fields=_T),
        "ff_range_rpm": _num("ff_range_rpm", "search range of the feed-forward's"
                             " torque balance", "rpm", 0.0, 600.0, lo_open=True,
                             fields=_T),
        "yield_to_steering": OptionSpec(True, "bool", "the trim slows its spin down"
                                        " while the servos cannot follow the steering"),
        "yield_current": _num("yield_current", "wrist motor current, as a fraction of"
                              " the limit, above which the trim yields", "-", 0.0, 1.0,
                              lo_open=True, fields=_T),
        "max_lead_deg": _num("max_lead_deg", "anti-windup: the most the commanded duct"
                             " spin angle may lead the measured one", "deg", 0.0, 180.0,
                             lo_open=True, fields=_T),
    }

    def __init__(self, sim: Simulator, *, kind: str = "servo",
                 gains: dict[str, float] | None = None, servo: dict[str, Any] | None = None,
                 period: float):
        if kind not in DRIVE_KINDS:
            raise ValueError(f"kind = {kind!r}: expected one of {', '.join(DRIVE_KINDS)}")
        self.sim = sim
        self.kind = kind
        self.period = period
        gains = {k: g.default for k, g in self.GAINS.items()} | dict(gains or {})
        opts = self.servo_options(sim.params, servo or {})
        self.load_feedforward = bool(opts.pop("load_feedforward"))
        s = sim.params.servo
        self._vs = s.supply_voltage
        self._i_max = s.current_limit
        # current_fraction's slots in data.act (the dcmotor currents)
        self._act_adr = current_slots(sim.model, sim.wrist_motor_ids).tolist()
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

    @classmethod
    def servo_options(cls, params, servo: dict[str, Any]) -> dict[str, Any]:
        """Every :attr:`SERVO` option, the vehicle's values for the unset ones."""
        out = {}
        for name, spec in cls.SERVO.items():
            if name in servo:
                out[name] = servo[name]
            elif spec.vehicle_key:
                out[name] = getattr(params.servo, spec.vehicle_key)
            else:
                out[name] = spec.default
        return out

    @staticmethod
    def check_gains(gains: dict[str, float], rate_hz: float) -> tuple[str, str] | None:
        """Cross-checks of the gains against the control rate: (key, message) or None."""
        bw = gains["wrist_bandwidth_hz"]
        if bw > rate_hz / 20.0:
            return (
                "wrist_bandwidth_hz",
                f"= {bw:g}: expected at most controller.rate_hz / 20 = {rate_hz / 20:g}"
                " (the PD is sampled at the control rate)",
            )
        return None

    def update(self, sp, rate=None, load_torque=None) -> None:
        """Write the wrist motor voltages for this control period into ``data.ctrl``.

        Args:
            sp: the planner's :class:`~auv_mj.planner.Setpoint`, or (as before the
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
        amps = motor_currents(sim.model, sim.data, ids)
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


# --------------------------------------------------------------------------------------
# Mission
# --------------------------------------------------------------------------------------
def _ease(x: float) -> float:
    """Raised cosine 0 -> 1 for x in [0, 1]."""
    if x >= 1.0:
        return 1.0
    if x <= 0.0:
        return 0.0
    return 0.5 - 0.5 * math.cos(math.pi * x)


def _eval(v, t: float) -> float:
    return v(t) if isinstance(v, Sine) else float(v)


class MissionExecutor:
    """Turns the timed command rows into channel values and the duct spin angle.

    Each channel holds the value of the last row that set it; a row with ``ramp_s``
    blends from the channel's previous value (itself possibly still ramping) to the
    new one along a raised cosine. Sine values are functions of the scenario time.
    """

    def __init__(self, commands: tuple[Command, ...]):
        self._segs: dict[str, list[tuple[float, float, Any]]] = {c: [] for c in CHANNELS}
        for cmd in commands:
            for channel, value in cmd.channels().items():
                self._segs[channel].append((cmd.t, cmd.ramp_s, value))
        self._starts = {c: [s[0] for s in segs] for c, segs in self._segs.items()}
        self.spin = 0.0  # rad, duct spin angle (integral of duct_spin_rpm)
        self._spin_t = 0.0

    def _at(self, channel: str, k: int, t: float) -> float:
        if k < 0:
            return 0.0
        t0, ramp, value = self._segs[channel][k]
        now = _eval(value, t)
        if ramp > 0.0 and t < t0 + ramp:
            s = _ease((t - t0) / ramp)
            return (1.0 - s) * self._at(channel, k - 1, t) + s * now
        return now

    def value(self, channel: str, t: float) -> float:
        """Channel value at time ``t`` (its own units: deg or rpm)."""
        k = bisect.bisect_right(self._starts[channel], t) - 1
        return self._at(channel, k, t)

    def advance_spin(self, t: float) -> float:
        """Integrate the duct spin rate up to ``t`` (midpoint rule); returns the angle (rad)."""
        if t > self._spin_t:
            mid = 0.5 * (t + self._spin_t)
            self.spin += self.value("duct_spin_rpm", mid) * _RPM * (t - self._spin_t)
            self._spin_t = t
        return self.spin


# --------------------------------------------------------------------------------------
# Metrics
# --------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Metric:
    """A scalar computed from the logged time series over a window of samples."""

    doc: str
    func: Callable[[dict[str, np.ndarray], np.ndarray], float]


def _wrap_deg(x):
    return (np.asarray(x) + 180.0) % 360.0 - 180.0


def _lateral(a, m):
    x, y = a["hull_x_m"], a["hull_y_m"]
    psi = math.radians(a["heading_deg"][0])
    off = -(x - x[0]) * math.sin(psi) + (y - y[0]) * math.cos(psi)
    return float(np.abs(off[m]).max())


def _distance(a, m):
    p = np.stack([a["hull_x_m"], a["hull_y_m"], a["hull_z_m"]], axis=1)[m]
    return float(np.linalg.norm(np.diff(p, axis=0), axis=1).sum()) if len(p) > 1 else 0.0


def _max(col):
    return lambda a, m: float(np.max(a[col][m]))


def _absmax(col):
    return lambda a, m: float(np.max(np.abs(a[col][m])))


def _final(col):
    return lambda a, m: float(a[col][m][-1])


def _rms(col):
    return lambda a, m: float(np.sqrt(np.mean(a[col][m] ** 2)))


def _mean(col):
    return lambda a, m: float(np.mean(a[col][m]))


def _motors_absmax(suffix):
    return lambda a, m: float(max(np.abs(a[f"motor{i}_{suffix}"][m]).max() for i in (1, 2, 3)))


def _tracking(a, m):
    return float(max(np.abs(a[f"theta{i}_error_rad"][m]).max() for i in (1, 2, 3)))


def _depth_change(a, m):
    return float(np.max(np.abs(a["depth_m"][m] - a["depth_m"][0])))


def _heading_change(a, m):
    return float(_wrap_deg(a["heading_deg"][m][-1] - a["heading_deg"][0]))


_M = Metric
METRICS: dict[str, Metric] = {
    "max_closure_wrist_rad": _M(
        "largest wrist loop-closure angle, legs 2 and 3 (rad)", _max("closure_wrist_rad")),
    "max_closure_drive_rad": _M(
        "largest Cardan drive closure angle (rad)", _max("closure_drive_rad")),
    "max_thrust_error_deg": _M(
        "largest angle between the (saturated) commanded and the achieved thrust axis (deg)",
        _max("thrust_error_deg")),
    "rms_thrust_error_deg": _M("rms of that angle (deg)", _rms("thrust_error_deg")),
    "max_tracking_error_rad": _M(
        "largest actuator tracking error |theta_ref - theta| (rad)", _tracking),
    "saturation_fraction": _M(
        "fraction of samples whose thrust command was tilt-saturated", _mean("saturated")),
    "final_depth_m": _M("depth at the last sample (m)", _final("depth_m")),
    "max_depth_m": _M("largest depth (m)", _max("depth_m")),
    "min_depth_m": _M("smallest depth (m)", lambda a, m: float(np.min(a["depth_m"][m]))),
    "max_depth_change_m": _M("largest |depth - initial depth| (m)", _depth_change),
    "max_abs_roll_deg": _M("largest |roll| (deg)", _absmax("roll_deg")),
    "max_abs_pitch_deg": _M("largest |pitch| (deg)", _absmax("pitch_deg")),
    "final_heading_deg": _M("heading at the last sample (deg)", _final("heading_deg")),
    "heading_change_deg": _M(
        "heading change from t = 0 to the last sample, wrapped (deg)", _heading_change),
    "final_speed_m_s": _M("speed over ground at the last sample (m/s)", _final("speed_m_s")),
    "mean_speed_m_s": _M("mean speed over ground (m/s)", _mean("speed_m_s")),
    "max_lateral_offset_m": _M(
        "largest distance from the line through the initial position along the initial"
        " heading (m)", _lateral),
    "distance_m": _M("path length travelled (m)", _distance),
    "final_screw_speed_rad_s": _M(
        "shaft speed at the last sample (rad/s)", _final("screw_speed_rad_s")),
    "max_axis_error_deg": _M(
        "largest |propeller-axis error| out of the plane of the ideal trajectory (paper"
        " sec. 6.1; deg)", _absmax("axis_error_deg")),
    "rms_axis_error_deg": _M("rms of that error (deg)", _rms("axis_error_deg")),
    "max_desired_axis_error_deg": _M(
        "largest angle between the achieved axis and the thrust direction the mission"
        " asked for, before the limits and the paper spin mode's precession (deg)",
        _max("desired_axis_error_deg")),
    "max_condition_number": _M(
        "largest condition number of the commanded wrist pose",
        _max("condition_number")),
    "max_achieved_condition_number": _M(
        "largest condition number of the wrist pose actually reached",
        _max("achieved_condition_number")),
    "rate_limited_fraction": _M(
        "fraction of samples whose rate or acceleration feed-forward was clipped (the"
        " command asked more of the joints than they can do)", _mean("rate_limited")),
    "max_mission_lag_s": _M(
        "how far the wrist's command fell behind real time (s): the time-scaling"
        " governor slowed it where the joints could not follow (0 without)",
        _max("mission_lag_s")),
    "governed_fraction": _M(
        "fraction of samples with the wrist's command slowed by the governor",
        lambda a, m: float(np.mean(a["wrist_pace"][m] < 1.0))),
    "max_servo_current_a": _M(
        "largest |armature current| of the three wrist motors (A)", _motors_absmax("current_a")),
    "max_servo_voltage_v": _M(
        "largest |armature voltage| of the three wrist motors (V)", _motors_absmax("voltage_v")),
    "servo_saturation_fraction": _M(
        "fraction of samples with a wrist motor's voltage clamped (supply or current limit)",
        lambda a, m: float(np.mean(a["servo_saturated"][m] > 0))),
    "mean_roll_deg": _M("mean roll (deg)", _mean("roll_deg")),
    "mean_duct_rate_rpm": _M(
        "mean measured duct spin relative to the hull about its axis (rpm)",
        _mean("duct_rate_rpm")),
}
"""Metric name -> definition; the names ``[[expect]]`` accepts."""


GUIDANCE_METRICS: dict[str, str] = {
    "cross_track_rms_m": "rms distance from the path, every guidance period with a path"
                         " (m; station keeping: the distance from the point)",
    "cross_track_max_m": "largest of that distance (m)",
    "step_rise_max_s": "largest 10-90 % rise time over the mission's steps (s;"
                       " depth_steps and heading_steps; none if a step never gets to"
                       " 90 %)",
    "step_overshoot_max_pct": "largest overshoot over the mission's steps (% of the step)",
    "step_settling_max_s": "longest settling time into 5 % of the step (s; none if a"
                           " step never settles before the next)",
    "line_cross_track_rms_m": "rms cross-track error on the survey lines only, turns left"
                              " out (m)",
    "line_cross_track_max_m": "largest cross-track error on the survey lines (m)",
    "depth_error_rms_m": "rms of depth - desired depth (m)",
    "depth_error_max_m": "largest |depth - desired depth| (m)",
    "heading_error_rms_deg": "rms of heading - desired heading, wrapped (deg)",
    "heading_error_max_deg": "largest |heading - desired heading| (deg)",
    "roll_rms_deg": "rms roll over the guidance periods (deg)",
    "speed_error_rms_m_s": "rms of surge through the water - desired speed (m/s)",
    "time_to_complete_s": "first time the mission is complete (s; none if never)",
    "saturated_pct": "% of guidance periods whose thrust command was cone- or rate-limited",
    "cone_limited_pct": "% of guidance periods limited to the wrist's cone",
    "rate_limited_pct": "% of guidance periods whose thrust angles were rate limited",
    "max_tilt_deg": "largest commanded thrust tilt (deg)",
    "screw_energy_j": "energy drawn by the screw motor, motor torque x shaft speed (J)",
    "servo_energy_j": "energy drawn by the three wrist motors, sum of voltage x current (J)",
}
"""Guided missions' metric name -> description (``summary.json``'s ``guidance_metrics``,
from :meth:`auv_mj.guidance.MissionLog.summary` and the logged motor powers); names
``[[expect]]`` accepts with a ``[mission] type``."""

GUIDANCE_COLUMNS = (
    "heading_d_deg", "depth_d_m", "speed_d_m_s", "pitch_d_deg", "cross_track_m",
    "segment", "survey", "guid_saturated", "guid_cone_limited", "guid_rate_limited",
    "guid_speed_limited", "mission_done",
)
"""The time-series columns of a guided run (group ``guidance``): the guidance's last
set-points and flags (cross_track_m is NaN without a path, segment -1)."""


def build_guidance(sim: Simulator, scenario: Scenario) -> gd.GuidedChannels:
    """The scenario's guided mission as command channels (:class:`GuidedChannels`)."""
    g = scenario.guided
    if g is None:
        raise ValueError("build_guidance: the scenario has no [mission] type")
    o, ini = g.options, scenario.initial
    spec = scenario.guidance
    rad = math.radians

    def los(speed: float) -> gd.LOSParams:
        return gd.LOSParams(**spec.los, default_speed=speed)
    if g.type == "waypoints":
        start = gd.Waypoint(ini.x_m, ini.y_m, ini.depth_m, o["speed_m_s"], False)
        pts = [start] + [gd.Waypoint(x, y, z, o["speed_m_s"]) for x, y, z in g.waypoints]
        mission = gd.WaypointMission(pts, los(o["speed_m_s"]))
    elif g.type == "lawnmower":
        pts = gd.lawnmower(tuple(o["origin_m"]), o["width_m"], o["length_m"], o["spacing_m"],
                           o["depth_m"], rad(o["heading_deg"]), speed=o["speed_m_s"],
                           turn_radius=o["turn_radius_m"])
        mission = gd.WaypointMission(pts, los(o["speed_m_s"]))
    elif g.type == "depth_steps":
        mission = gd.depth_steps(o["depths_m"], o["period_s"], heading=rad(o["heading_deg"]),
                                 speed=o["speed_m_s"])
    elif g.type == "heading_steps":
        mission = gd.heading_steps([rad(h) for h in o["headings_deg"]], o["period_s"],
                                   depth=o["depth_m"], speed=o["speed_m_s"])
    else:  # station_keeping
        mission = gd.StationKeeping(o["x_m"], o["y_m"], o["depth_m"])
    guidance = gd.Guidance(mission, gd.ThrustAllocator.for_wrist(sim.wrist),
                           gd.AutopilotGains(**spec.autopilot),
                           gd.SpeedTable.from_params(sim.params))
    return gd.GuidedChannels(guidance, 1.0 / scenario.guidance.rate_hz)


STEP_CHANNELS = {"depth_steps": "depth", "heading_steps": "heading"}
"""The guided mission types whose summary gets step-response figures, and the channel."""


def guidance_metrics(log: gd.MissionLog, series: dict[str, np.ndarray],
                     after_s: float = 0.0, steps: str | None = None) -> dict[str, float]:
    """Every :data:`GUIDANCE_METRICS` entry over the samples with ``t >= after_s``.

    ``steps`` (``"depth"`` or ``"heading"``, :data:`STEP_CHANNELS`): also the worst
    step response of that channel (:func:`auv_mj.guidance.step_metrics` on the guidance
    log; steps above 0.1 m or 1 deg); otherwise those entries are nan.
    """
    out = dict.fromkeys(GUIDANCE_METRICS, math.nan)
    with np.errstate(all="ignore"):
        out.update({k: v for k, v in log.summary(after_s).items() if k in out})
        if steps is not None:
            a = log.arrays()
            w = a["t"] >= after_s - 1e-12
            if steps == "depth":
                ref, y, min_step = a["depth_d"][w], a["depth"][w], 0.1
            else:
                ref = np.degrees(np.unwrap(a["heading_d"][w]))
                y = np.degrees(np.unwrap(a["heading"][w]))
                y += 360.0 * np.round((ref[:1] - y[:1]) / 360.0) if len(y) else 0.0
                min_step = 1.0
            if len(ref) > 1:
                st = gd.step_metrics(a["t"][w], ref, y, min_step=min_step)
                out["step_rise_max_s"] = st["rise_max_s"]
                out["step_overshoot_max_pct"] = st["overshoot_max_pct"]
                out["step_settling_max_s"] = st["settling_max_s"]
        k = series["t_s"] >= after_s - 1e-12
        t = series["t_s"][k]
        if "screw_motor_torque_nm" in series and "screw_speed_rad_s" in series:
            out["screw_energy_j"] = gd.energy(
                t, (series["screw_motor_torque_nm"] * series["screw_speed_rad_s"])[k])
        if all(f"motor{i}_voltage_v" in series and f"motor{i}_current_a" in series
               for i in (1, 2, 3)):
            out["servo_energy_j"] = sum(
                gd.energy(t, (series[f"motor{i}_voltage_v"]
                              * series[f"motor{i}_current_a"])[k]) for i in (1, 2, 3))
    return out


def compute_metrics(series: dict[str, np.ndarray], after_s: float = 0.0) -> dict[str, float]:
    """Every metric over the samples with ``t >= after_s`` (NaN when there are none)."""
    mask = series["t_s"] >= after_s - 1e-12
    out = {}
    for name, metric in METRICS.items():
        if not mask.any():
            out[name] = math.nan
            continue
        with np.errstate(all="ignore"):
            out[name] = metric.func(series, mask)
    return out


# --------------------------------------------------------------------------------------
# Simulation
# --------------------------------------------------------------------------------------
class RunError(RuntimeError):
    """A run raised; ``failed_folder`` holds ``error.txt``."""

    def __init__(self, message: str, failed_folder: Path | None = None):
        super().__init__(message)
        self.failed_folder = failed_folder


class RunFolderError(ValueError):
    """The requested run folder cannot be used (a user error, exit code 2)."""


class DivergenceError(RuntimeError):
    """MuJoCo reported an unstable simulation."""


def build_simulator(scenario: Scenario) -> Simulator:
    """The :class:`Simulator` a scenario asks for, in its initial state.

    The wrist joints get the Stribeck drop of their dry friction
    (:class:`auv_mj.servo.StribeckFriction`) when ``[servo] coulomb_friction`` is below
    ``static_friction``; without it the joints slide at the breakaway level.
    """
    env = scenario.environment
    environment = (
        Environment(switches=env.switches, current=env.current) if env.hydrodynamics else None
    )
    sim = Simulator(scenario.params, clamped=scenario.clamped, environment=environment)
    s = scenario.params.servo
    if s.coulomb_friction < s.static_friction:
        sim.add_hook(StribeckFriction(s, sim.actuated_dof))
    _set_initial_pose(sim, scenario)
    return sim


def hull_rotation(heading_deg: float, pitch_deg: float, roll_deg: float) -> np.ndarray:
    """Hull orientation in the world: yaw about z, pitch (nose up +), roll about x."""
    return (
        rot_z(math.radians(heading_deg))
        @ rot_y(-math.radians(pitch_deg))
        @ rot_x(math.radians(roll_deg))
    )


def hull_angles(R: np.ndarray) -> tuple[float, float, float]:
    """Invert :func:`hull_rotation`: (roll, pitch, heading) in degrees."""
    roll = math.atan2(R[2, 1], R[2, 2])
    pitch = math.asin(max(-1.0, min(1.0, R[2, 0])))
    heading = math.atan2(R[1, 0], R[0, 0])
    return math.degrees(roll), math.degrees(pitch), math.degrees(heading)


def _set_initial_pose(sim: Simulator, scenario: Scenario) -> None:
    ini = scenario.initial
    R = hull_rotation(ini.heading_deg, ini.pitch_deg, ini.roll_deg)
    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, R.reshape(-1))
    pos = np.array([ini.x_m, ini.y_m, -ini.depth_m])
    m, d = sim.model, sim.data
    hull = sim.body_ids[N.HULL]
    if scenario.clamped:
        m.body_pos[hull] = pos
        m.body_quat[hull] = quat
    else:
        jid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, N.HULL_FREE)
        adr = int(m.jnt_qposadr[jid])
        d.qpos[adr : adr + 3] = pos
        d.qpos[adr + 3 : adr + 7] = quat
    mujoco.mj_forward(m, d)


@dataclass
class Simulation:
    """What :func:`simulate` returns."""

    columns: list[str]
    groups: dict[str, str]
    data: np.ndarray  # (samples, columns)
    warnings: list[str]
    loop_wall_s: float
    hydro_hooks: int
    control_ticks: int
    saturated_ticks: int
    mission_log: gd.MissionLog | None = None  # guided runs: one row per guidance period
    stopped_at_s: float | None = None  # the run ended with the mission (stop_when_done)

    def series(self) -> dict[str, np.ndarray]:
        """Column name -> 1-D array."""
        return {c: self.data[:, i] for i, c in enumerate(self.columns)}


def _force_columns(terms: dict[str, Any]) -> list[tuple[str, str, int]]:
    """(column, key, index) for each component of ``force_terms()``'s entries.

    The simulator's ``force_terms()`` returns name -> scalar or array, in SI units. A
    6-vector is a wrench [X Y Z K M N] (columns ``force_<name>_fx_n`` ...
    ``_mz_nm``), a 3-vector a force (``_x_n``, ``_y_n``, ``_z_n``), a scalar a force
    in N, or a torque in N m when its name contains ``torque``; other lengths get
    ``_<index>`` without a unit. The columns are fixed by the first call.
    """
    cols = []
    for key, value in terms.items():
        n = int(np.size(value))
        if n == 6:
            names = ["fx_n", "fy_n", "fz_n", "mx_nm", "my_nm", "mz_nm"]
        elif n == 3:
            names = ["x_n", "y_n", "z_n"]
        elif n == 1:
            names = ["nm" if "torque" in key else "n"]
        else:
            names = [str(i) for i in range(n)]
        for i, suffix in enumerate(names):
            cols.append((f"force_{key}_{suffix}", key, i))
    return cols


def _cross(a, b) -> list[float]:
    """a x b for 3-sequences of floats (np.cross costs ~30 us on 3-vectors)."""
    return [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]


def _angle_deg(a: np.ndarray, b: np.ndarray) -> float:
    """Angle between two unit vectors (deg), accurate for small angles."""
    return math.degrees(math.atan2(float(np.linalg.norm(np.cross(a, b))), float(a @ b)))


class _Sampler:
    """Reads one time-series row from the simulator and the loop's state."""

    def __init__(self, sim: Simulator, scenario: Scenario):
        m = sim.model
        self.sim = sim
        self.env = sim.environment
        self.hull = sim.body_ids[N.HULL]
        self.free_dof = None
        if not scenario.clamped:
            jid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, N.HULL_FREE)
            self.free_dof = int(m.jnt_dofadr[jid])

        def dof(name):
            return int(m.jnt_dofadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, name)])

        self.shaft_dof = dof(N.SHAFT_JOINT)
        self.screw_dof = dof(N.SCREW_JOINT)
        self.force_terms = getattr(sim, "force_terms", None)
        if not callable(self.force_terms):
            self.force_terms = None
        self.force_cols = _force_columns(self.force_terms()) if self.force_terms else []
        self.plane_error = AxisPlaneError()
        self.platform = sim.body_ids[N.WRIST_PLATFORM]
        self.columns: list[tuple[str, str]] = (
            [("t_s", "time")]
            + [(c, "pose") for c in ("hull_x_m", "hull_y_m", "hull_z_m", "depth_m",
                                     "roll_deg", "pitch_deg", "heading_deg")]
            + [(c, "velocity") for c in ("hull_u_m_s", "hull_v_m_s", "hull_w_m_s",
                                         "hull_p_rad_s", "hull_q_rad_s", "hull_r_rad_s",
                                         "speed_m_s")]
            + [(c, "thrust") for c in (
                "cmd_delta_r_deg", "cmd_delta_d_deg", "cmd_duct_spin_rpm", "cmd_spin_deg",
                "ref_delta_r_deg", "ref_delta_d_deg", "saturated",
                "delta_r_deg", "delta_d_deg", "spin_deg", "thrust_error_deg",
                "axis_error_deg", "axis_lag_deg", "desired_axis_error_deg",
                "thrust_axis_x", "thrust_axis_y", "thrust_axis_z")]
            + [(c, "planner") for c in ("condition_number", "achieved_condition_number",
                                        "tilt_limited", "dexterity_limited",
                                        "rate_limited", "mission_lag_s", "wrist_pace")]
            + [(f"theta{i}_{q}", "wrist") for q in ("rad", "ref_rad", "rate_rad_s", "error_rad")
               for i in (1, 2, 3)]
            + [(c, "drive") for c in WristDrive.signal_names()]
            + [(c, "trim") for c in ("trim_spin_rpm", "trim_ff_rpm", "trim_fb_rpm",
                                     "duct_rate_rpm")]
            + [(c, "screw") for c in ("cmd_screw_rpm", "screw_cmd_rad_s", "screw_speed_rad_s",
                                      "screw_rel_speed_rad_s", "screw_motor_torque_nm")]
            + [(c, "closure") for c in ("closure_leg2_rad", "closure_leg3_rad",
                                        "closure_wrist_rad", "closure_drive_rad")]
            + [(c, "current") for c in ("current_x_m_s", "current_y_m_s", "current_z_m_s")]
            + [(c, "forces") for c, _, _ in self.force_cols]
        )
        self.guided = scenario.guided is not None
        if self.guided:  # after the force terms: cross_track_m may be NaN
            self.columns += [(c, "guidance") for c in GUIDANCE_COLUMNS]
        self.towed = scenario.tow is not None
        if self.towed:
            self.columns += [("tow_force_n", "tow")]
        self.noisy = any(v > 0.0 for v in scenario.sensors.values())
        if self.noisy:  # what the trim read (the guidance's readings are its own)
            self.columns += [(c, "sensors") for c in ("meas_roll_deg", "meas_roll_rate_deg_s",
                                                      "meas_u_m_s")]

    def current(self, t: float, depth: float) -> tuple[float, float, float]:
        env = self.env
        if env is None or not env.switches.current:
            return (0.0, 0.0, 0.0)
        return env.current.at(t, depth)

    def row(self, loop: "_Loop") -> list[float]:
        sim, d = self.sim, self.sim.data
        t = float(d.time)
        pos = d.xpos[self.hull]
        R = d.xmat[self.hull].reshape(3, 3)
        roll, pitch, heading = hull_angles(R)
        if self.free_dof is not None:
            v_world = d.qvel[self.free_dof : self.free_dof + 3]
            w_body = d.qvel[self.free_dof + 3 : self.free_dof + 6]
        else:
            v_world = w_body = np.zeros(3)
        v_body = R.T @ v_world
        Rp = sim.platform_rotation()
        dr, dd, spin = wk.thrust_angles(Rp)
        n = Rp[:, 2]
        sp = loop.setpoint
        if sp is not None:
            # the commanded axis at this instant (the set-point is at most a control
            # period old: continue it at its rate)
            rate = sp.axis_rate
            n_ref = sp.R[:, 2] + rate * (t - sp.t)
            n_ref = n_ref / np.linalg.norm(n_ref)
            n_des = sp.R_desired[:, 2]
            flags = (sp.condition, condition_number(sim.wrist, sim.wrist_angles, Rp),
                     float(sp.tilt_limited), float(sp.dexterity_limited),
                     float(sp.rate_limited), sp.t - sp.mission_time, sp.speed)
        else:
            n_ref, rate, n_des = loop.R_ref[:, 2], np.zeros(3), loop.R_ref[:, 2]
            flags = (math.nan, math.nan, 0.0, 0.0, 0.0, 0.0, 1.0)
        err = _angle_deg(n_ref, n)
        perp, along = self.plane_error(n_ref, rate, n)
        if sp is not None:  # the set-points at this instant, continued as the axis is
            dt = t - sp.t
            theta_ref = sp.theta + sp.rate * dt + 0.5 * sp.accel * dt * dt
        else:
            theta_ref = loop.theta_ref
        axis = sim.thrust_axis_world()
        duct_rate = loop.duct_rate() / _RPM
        trim = loop.trim_out
        theta = sim.wrist_angles
        rates = sim.wrist_rates
        closure = sim.closure_angles()
        depth = -float(pos[2])
        row = [
            t, float(pos[0]), float(pos[1]), float(pos[2]), depth, roll, pitch, heading,
            *v_body.tolist(), *[float(x) for x in w_body], float(np.linalg.norm(v_world)),
            loop.cmd["delta_r_deg"], loop.cmd["delta_d_deg"], loop.cmd["duct_spin_rpm"],
            float(_wrap_deg(math.degrees(loop.spin))),
            math.degrees(loop.ref_angles[0]), math.degrees(loop.ref_angles[1]),
            1.0 if loop.saturated else 0.0,
            math.degrees(dr), math.degrees(dd), math.degrees(spin), err,
            perp, along, _angle_deg(n_des, n),
            *axis.tolist(),
            *flags,
            *theta.tolist(), *theta_ref.tolist(), *rates.tolist(),
            *(theta_ref - theta).tolist(),
            *loop.drive.signals().values(),
            *((trim.spin_rate / _RPM, trim.feedforward / _RPM, trim.feedback / _RPM)
              if trim is not None else (0.0, 0.0, 0.0)),
            duct_rate,
            loop.cmd["screw_rpm"], loop.cmd["screw_rpm"] * _RPM,
            float(d.qvel[self.shaft_dof]), float(d.qvel[self.screw_dof]),
            float(d.actuator_force[sim.screw_motor_id]),
            float(closure[0]), float(closure[1]), float(max(closure[0], closure[1])),
            float(closure[2]),
            *self.current(t, depth),
        ]
        if self.force_cols:
            terms = self.force_terms()
            for _, key, i in self.force_cols:
                value = terms.get(key)
                row.append(float(np.ravel(value)[i]) if value is not None else math.nan)
        if self.guided:
            row.extend(self.guidance_row(loop))
        if self.towed:
            row.append(loop.tow_force)
        if self.noisy:
            r, p, u = loop.reading
            row += [math.degrees(r), math.degrees(p), u]
        return row

    @staticmethod
    def guidance_row(loop: "_Loop") -> list[float]:
        cmd = loop.mission.last
        if cmd is None:
            return [math.nan] * len(GUIDANCE_COLUMNS)
        r = cmd.reference
        return [math.degrees(r.heading), r.depth, r.speed, math.degrees(cmd.pitch_d),
                r.cross_track, float(r.segment), float(r.survey), float(cmd.saturated),
                float(cmd.cone_limited), float(cmd.rate_limited), float(cmd.speed_limited),
                float(r.done)]


class _Loop:
    """The control state: the command in effect, the planner, the drive and the trim."""

    def __init__(self, sim: Simulator, scenario: Scenario):
        ctl = scenario.controller
        self.sim = sim
        self.period = scenario.control_every * scenario.timestep_s
        self.guided: gd.GuidedChannels | None = None
        self.mission_log: gd.MissionLog | None = None
        if scenario.guided is not None:
            self.guided = build_guidance(sim, scenario)
            self.mission_log = gd.MissionLog()
            self.mission = self.guided
        else:
            self.mission = MissionExecutor(scenario.mission)
        self.drive = WristDrive(sim, kind=ctl.kind, gains=ctl.gains, servo=ctl.servo,
                                period=self.period)
        s = sim.params.servo
        governor = None
        if ctl.kind == "servo" and scenario.guided is None:
            governor = TimeScaling(**ctl.governor)
        self.planner = WristPlanner(
            sim.wrist, spin_mode=ctl.spin_mode, max_condition=ctl.max_condition,
            step=self.period,
            # what the joints can do: the no-load speed and the current-limited
            # acceleration on the reflected rotor inertia (for rate_limited)
            max_rate=s.supply_voltage / (s.back_emf_constant * s.gear_ratio),
            max_accel=s.current_limit * s.torque_constant / (s.rotor_inertia * s.gear_ratio),
            governor=governor,
        )
        self.coefficients = (
            sim.hydro.coefficients if sim.hydro is not None
            else PlantCoefficients.from_params(sim.params, sim.geometry)
        )
        self.trim = None
        if ctl.trim:
            gains = TrimGains(**ctl.trim_gains)
            if governor is not None:
                # The trim's spin may not ask more than the governor lets the joints do
                # (at zero tilt every joint turns at the spin rate): a target beyond it
                # would be slowed by the governor while the trim winds up against it.
                top = governor.rate_fraction * self.planner.max_rate / _RPM
                if gains.max_spin_rpm > top:
                    gains = _replace(gains, max_spin_rpm=top)
            self.trim = TrimController(self.coefficients, gains, self.period)
            self._max_lead = math.radians(self.trim.gains.max_lead_deg)
        self._hull_id = sim.body_ids[N.HULL]
        self._platform_id = sim.body_ids[N.WRIST_PLATFORM]
        self.duct_model = DuctTorqueModel(self.coefficients)
        sw = sim.environment.switches if sim.environment is not None else None
        self._duct_torque_on = bool(sw and sw.duct_torque and sw.propeller)
        self._duct_forces_on = bool(sw and sw.duct_forces)
        # The static-load feed-forward's bodies (see _load_torque).
        b = sim.body_ids
        group = [N.WRIST_PLATFORM, N.DUCT, N.SCREW, N.YOKE, *N.WRIST_DISTAL,
                 *[x for x in N.WRIST_BEARING if x]]
        self._group = np.array([b[x] for x in group])
        self._group_mass = sim.model.body_mass[self._group].copy()
        self._group_total = float(self._group_mass.sum())
        self._prox = np.array([b[x] for x in N.WRIST_PROXIMAL])
        self._prox_mass = sim.model.body_mass[self._prox].copy()
        self._group_mass_list = self._group_mass.tolist()
        self._prox_mass_list = self._prox_mass.tolist()
        self._gravity = sim.model.opt.gravity.tolist()
        self._body_wrist = wk.R_BODY_WRIST.tolist()
        sid = mujoco.mjtObj.mjOBJ_SITE
        self._centre = mujoco.mj_name2id(sim.model, sid, N.WRIST_CENTRE)
        self._duct_site = mujoco.mj_name2id(sim.model, sid, N.DUCT_CENTRE)
        self._res = np.zeros(6)
        self._current = (sim.environment.current
                         if sim.environment is not None and sw.current else None)
        self.cmd = {c: 0.0 for c in CHANNELS}
        self.spin = 0.0  # rad, duct spin angle: mission integral + trim integral
        self.trim_angle = 0.0  # rad, the trim's part of it
        self.trim_rate = 0.0  # rad/s, the trim's spin rate at the last update
        self.trim_accel = 0.0  # rad/s^2, its rate of change over the current period
        self.saturated = False
        self.saturated_ticks = 0
        self.ticks = 0
        m = sim.model
        self._free = None
        if not scenario.clamped:
            jid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, N.HULL_FREE)
            self._free = int(m.jnt_dofadr[jid])
        self._shaft = sim._vadr[N.SHAFT_JOINT]
        # Start assembled at the command for t = 0, so a non-zero first command is not
        # a step for the loops.
        self.cmd = {c: self.mission.value(c, 0.0) for c in CHANNELS}
        Rd = self.planner.desired(*self._angles(0.0, 0.0))
        R0, theta0, *_ = self.planner.limit(Rd, sim.wrist_angles)
        if not np.allclose(R0, np.eye(3), atol=1e-15):
            sim.set_wrist(theta0, R=R0)  # (this zeroes qvel)
        self.planner.reset(theta0)
        _set_initial_velocity(sim, scenario)
        self.setpoint: Setpoint | None = None
        self.R_ref = R0
        self.ref_angles = wk.thrust_angles(R0)
        self.trim_out = None
        self.probe = gd.SimProbe(sim) if self.guided is not None else None
        noise = SensorNoise(**scenario.sensors)
        self.sensors = Sensors(noise, scenario.seed) if noise.any else None
        self.reading = (0.0, 0.0, 0.0)  # what the trim read last (rad, rad/s, m/s)
        self.tow = scenario.tow
        self.tow_force = 0.0  # N, along the hull's heading
        self._tow_integral = 0.0  # m, of the speed error
        if self.tow is not None:
            # surge mass: the whole free tree plus the hull's surge added mass
            self._tow_mass = (float(sim.model.body_subtreemass[self._hull_id])
                              + float(self.coefficients.added_mass[0, 0]))
            self._cob = np.asarray(self.coefficients.cob, dtype=float)

    @property
    def done(self) -> bool:
        """A guided mission is complete (False for timed missions)."""
        g = self.guided
        return g is not None and g.last is not None and bool(g.last.reference.done)

    # -- the command ----------------------------------------------------------------
    def _angles(self, t: float, spin: float) -> tuple[float, float, float]:
        ms = self.mission
        return (math.radians(ms.value("delta_r_deg", t)),
                math.radians(ms.value("delta_d_deg", t)), spin)

    def _command(self, t: float):
        """command(tau) for the planner: the channels at tau (not before 0) and the
        spin angle continued from t by the trapezoid of the spin rate.

        ``t`` and ``tau`` are mission times (the planner's :meth:`mission_time`: real
        time less the governor's lag); the trim's spin rate counts per unit of it, so
        the governor slows the trim's spin with the rest of the command."""
        ms = self.mission
        spin0 = self.spin
        rate0 = ms.value("duct_spin_rpm", t) * _RPM
        trim, trim_acc = self.trim_rate, self.trim_accel
        here = self._angles(t, spin0)

        T = self.period

        def command(tau: float) -> tuple[float, float, float]:
            if tau == t:
                return here
            tc = max(tau, 0.0)
            dt = tau - t
            rate1 = ms.value("duct_spin_rpm", tc) * _RPM
            if abs(dt) <= T:
                trim_part = trim + 0.5 * trim_acc * dt
            else:  # the governor's look-ahead: the trim's rate of change for one period
                trim_part = trim + trim_acc * math.copysign(T, dt) * (1.0 - 0.5 * T / abs(dt))
            return self._angles(tc, spin0 + dt * (0.5 * (rate0 + rate1) + trim_part))

        return command

    def _preview(self, tau: float) -> tuple[float, float, float]:
        """The governor's look-ahead (:data:`auv_mj.planner.Preview`): the thrust
        angles at mission time tau and the spin rate there, the trim's held."""
        tc = max(tau, 0.0)
        dr, dd, _ = self._angles(tc, 0.0)
        return dr, dd, self.mission.value("duct_spin_rpm", tc) * _RPM + self.trim_rate

    # -- measurements ---------------------------------------------------------------
    def measure(self) -> tuple[float, float, float, float]:
        """(roll rad, roll rate rad/s, screw speed rev/s, surge through the water m/s)."""
        sim, d = self.sim, self.sim.data
        R = d.xmat[sim.body_ids[N.HULL]].reshape(3, 3)
        roll = math.atan2(R[2, 1], R[2, 2])
        if self._free is not None:
            v = d.qvel[self._free: self._free + 3]
            p = float(d.qvel[self._free + 3])
        else:
            v, p = np.zeros(3), 0.0
        if self._current is not None:
            depth = -float(d.xpos[sim.body_ids[N.HULL]][2])
            v = v - np.asarray(self._current.at(float(d.time), depth))
        u = float(R[:, 0] @ v)
        n_rev = float(d.qvel[self._shaft]) / (2.0 * math.pi)
        return roll, p, n_rev, u

    def _load_torque(self, sp: Setpoint, n_rev: float, u: float) -> np.ndarray | None:
        """The joint torques that hold the wrist's static loads (the paper's S_m
        compensation of the disturbance torques Q_c), at the measured state.

        Loads on the platform side, as a torque about the mechanism centre O: the
        weight of the platform, the duct, the screw, the leg-2/3 bearings, the yoke and
        (approximately: they are shared with the proximal links) the distal links;
        the duct's ring-wing side force and drag at its centre; its water torque q_d
        about its axis (the trim model at the measured screw speed, surge speed and
        duct spin). They reach the joints as -J^T tau (J at the set-point). The
        proximal links' own weight acts about the actuator axis directly.
        """
        if not self.drive.load_feedforward:
            return None
        # Plain floats throughout: a handful of 3-vectors, where numpy's per-call cost
        # would be most of the time (this runs every control period).
        sim = self.sim
        m, d = sim.model, sim.data
        O = d.site_xpos[self._centre].tolist()
        g = self._gravity
        # sum of r x (m g) = (sum of m r) x g: one cross product for the whole group
        mx = my = mz = 0.0
        for mi, (x, y, z) in zip(self._group_mass_list, d.xipos[self._group].tolist()):
            mx += mi * x
            my += mi * y
            mz += mi * z
        M = self._group_total
        tau = _cross([mx - M * O[0], my - M * O[1], mz - M * O[2]], g)
        xm = d.xmat[self._platform_id]
        n = [float(xm[2]), float(xm[5]), float(xm[8])]  # the duct axis (world)
        if self._duct_forces_on:
            res = self._res
            mujoco.mj_objectVelocity(m, d, mujoco.mjtObj.mjOBJ_SITE, self._duct_site, res, 0)
            v = res[3:].tolist()
            if self._current is not None:
                c = self._current.at(float(d.time), -O[2])
                v = [v[0] - c[0], v[1] - c[1], v[2] - c[2]]
            F = ring_wing_force(self.coefficients, n, v)
            p = d.site_xpos[self._duct_site].tolist()
            t_f = _cross([p[0] - O[0], p[1] - O[1], p[2] - O[2]], F)
            tau = [tau[0] + t_f[0], tau[1] + t_f[1], tau[2] + t_f[2]]
        if self._duct_torque_on:
            _, Q, vx = self.duct_model.operating_point(n_rev, u)
            w = d.cvel[self._platform_id].tolist()
            q = duct_fin_torque(self.coefficients, Q, vx, w[0] * n[0] + w[1] * n[1] + w[2] * n[2])
            tau = [tau[0] + q * n[0], tau[1] + q * n[1], tau[2] + q * n[2]]
        # tau in the wrist base frame W: R_wW^T tau, R_wW = R_hull R_BODY_WRIST
        h = d.xmat[self._hull_id].tolist()
        tb = [h[0] * tau[0] + h[3] * tau[1] + h[6] * tau[2],  # R_hull^T tau
              h[1] * tau[0] + h[4] * tau[1] + h[7] * tau[2],
              h[2] * tau[0] + h[5] * tau[1] + h[8] * tau[2]]
        B = self._body_wrist  # R_BODY_WRIST, rows
        tw = [B[0][k] * tb[0] + B[1][k] * tb[1] + B[2][k] * tb[2] for k in range(3)]
        J = jacobian_fast(sim.wrist, sp.theta, sp.R).tolist()
        # -J^T tw, and the proximal links' weight about the actuator axis u (world)
        u_axis = [h[0] * B[0][2] + h[1] * B[1][2] + h[2] * B[2][2],
                  h[3] * B[0][2] + h[4] * B[1][2] + h[5] * B[2][2],
                  h[6] * B[0][2] + h[7] * B[1][2] + h[8] * B[2][2]]
        joint = []
        for i, (x, y, z) in enumerate(d.xipos[self._prox].tolist()):
            t_i = _cross([x - O[0], y - O[1], z - O[2]], g)
            joint.append(-(J[0][i] * tw[0] + J[1][i] * tw[1] + J[2][i] * tw[2])
                         - self._prox_mass_list[i] * (t_i[0] * u_axis[0] + t_i[1] * u_axis[1]
                                                      + t_i[2] * u_axis[2]))
        return np.array(joint)

    # -- one period -----------------------------------------------------------------
    def control(self) -> None:
        """One control period: the trim, the set-points for now, the drive, the screw."""
        sim = self.sim
        t = float(sim.data.time)
        ms = self.mission
        if self.guided is not None and self.guided.due(t):
            m = self.probe.measure()  # the truth: logged, and the metrics'
            seen = m if self.sensors is None else self.sensors.navigation(m)
            self.mission_log.record(m, self.guided.update(seen))
        # The wrist's channels at the mission time tm (the governor's, t - lag); the
        # screw's at t.
        tm = self.planner.mission_time(t)
        pace = self.planner.speed  # d(tm)/dt since the last period
        self.cmd = {c: ms.value(c, tm) for c in CHANNELS}
        self.cmd["screw_rpm"] = ms.value("screw_rpm", t)
        # Spin angle at tm: the mission's integral and the trim's (its rate was held
        # over the last period, which advanced the mission time by pace T).
        if self.ticks:
            T = self.period if pace == 1.0 else self.period * pace
            self.trim_angle += self.trim_rate * T + 0.5 * self.trim_accel * T * T
        self.spin = ms.advance_spin(tm) + self.trim_angle
        roll, p, n_rev, u = self.measure()
        if self.tow is not None:
            self._pull(u)  # the carriage knows its speed
        if self.sensors is not None:
            roll, p, u = self.sensors.trim_reading(roll, p, u)
        self.reading = (roll, p, u)
        if self.trim is not None:
            lead = self._spin_lead()
            # Steering first: while a wrist motor is near its current limit, or the
            # last set-points asked the joints for more than they can do (at the cone's
            # edge one joint races at three times the spin rate), the trim slows its
            # spin down (TrimGains.yield_to_steering).
            tg = self.trim.gains
            busy = tg.yield_to_steering and (
                self.drive.current_fraction() > tg.yield_current
                or (self.setpoint is not None and self.setpoint.rate_limited))
            self.trim_out = self.trim.update(roll, p, n_rev, u, hold=busy,
                                             saturated=pace < 1.0)
            if lead and lead * self.trim_out.spin_rate > 0.0:
                # still pushing the way the servos cannot follow: restart the trim's
                # filter from the duct's own spin (its share of it)
                duct = self.duct_rate() if pace == 1.0 else self.duct_rate() / pace
                self.trim_out = self.trim.track(duct - self.cmd["duct_spin_rpm"] * _RPM)
            self.trim_rate = self.trim_out.spin_rate
            self.trim_accel = self.trim_out.spin_accel
        sp = self.planner.plan(t, self._command(tm), self._preview)
        self.setpoint = sp
        self.R_ref = sp.R
        self.ref_angles = wk.thrust_angles(sp.R)
        self.saturated = sp.saturated
        self.drive.update(sp, load_torque=self._load_torque(sp, n_rev, u))
        sim.data.ctrl[sim.screw_motor_id] = self.cmd["screw_rpm"] * _RPM
        self.ticks += 1
        self.saturated_ticks += sp.saturated

    def _pull(self, u: float) -> None:
        """The towing carriage (:class:`auv_mj.scenario.TowSpec`): a PI loop on the
        surge speed through the water ``u`` (m/s) sets a horizontal force along the
        hull's heading, applied at the centre of buoyancy (``xfrc_applied`` is a force
        and a torque about the hull's centre of mass) and held for the period."""
        tow, T = self.tow, self.period
        tau_c = tow.time_constant_s
        e = tow.speed_m_s - u
        self._tow_integral += e * T
        M = self._tow_mass
        self.tow_force = F = 2.0 * M / tau_c * e + M / (tau_c * tau_c) * self._tow_integral
        d = self.sim.data
        hull = self._hull_id
        R = d.xmat[hull].reshape(3, 3)
        hx, hy = float(R[0, 0]), float(R[1, 0])
        norm = math.hypot(hx, hy) or 1.0
        f = [F * hx / norm, F * hy / norm, 0.0]
        cb = (d.xpos[hull] + R @ self._cob - d.xipos[hull]).tolist()
        d.xfrc_applied[hull, :3] = f
        d.xfrc_applied[hull, 3:] = _cross(cb, f)

    def _spin_lead(self) -> float:
        """Anti-windup of the trim's spin angle (``trim_gains.max_lead_deg``).

        Moves the trim's share of the commanded spin back so that the whole command
        leads the measured duct spin by at most the bound; returns the sign of the
        lead when it did (0.0 otherwise). Only in the ``axis`` spin mode, where the
        commanded spin angle and the measured one (:func:`auv_mj.wrist.thrust_angles`
        of the platform) are the same coordinate.
        """
        if self.planner.spin_mode != "axis":
            return 0.0
        xmat = self.sim.data.xmat
        R_b = xmat[self._hull_id].reshape(3, 3).T @ xmat[self._platform_id].reshape(3, 3)
        measured = wk.thrust_angles_body(R_b @ _WRIST_BODY)[2]
        e = math.remainder(self.spin - measured, 2.0 * math.pi)
        bound = self._max_lead
        if abs(e) <= bound:
            return 0.0
        excess = e - math.copysign(bound, e)
        self.trim_angle -= excess
        self.spin -= excess
        return math.copysign(1.0, e)

    def duct_rate(self) -> float:
        """The duct's measured spin rate relative to the hull about its axis (rad/s)."""
        d = self.sim.data
        w_rel = d.cvel[self._platform_id][:3] - d.cvel[self._hull_id][:3]
        return float(w_rel @ d.xmat[self._platform_id].reshape(3, 3)[:, 2])

    @property
    def theta_ref(self) -> np.ndarray:
        """The actuator set-points in effect (rad)."""
        return self.setpoint.theta if self.setpoint is not None else self.planner.theta


def _set_initial_velocity(sim: Simulator, scenario: Scenario) -> None:
    if scenario.clamped or scenario.initial.speed_m_s == 0.0:
        return
    m, d = sim.model, sim.data
    jid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, N.HULL_FREE)
    adr = int(m.jnt_dofadr[jid])
    R = d.xmat[sim.body_ids[N.HULL]].reshape(3, 3)
    d.qvel[adr : adr + 3] = R[:, 0] * scenario.initial.speed_m_s
    mujoco.mj_forward(m, d)


_UNSTABLE = tuple(
    int(w) for w in (mujoco.mjtWarning.mjWARN_BADQPOS, mujoco.mjtWarning.mjWARN_BADQVEL,
                     mujoco.mjtWarning.mjWARN_BADQACC)
)  # MuJoCo resets the data and carries on when it sees these; a run must stop instead


def simulate(
    scenario: Scenario,
    *,
    recorder=None,
    progress: Callable[[float, float], None] | None = None,
    simulator: Simulator | None = None,
) -> Simulation:
    """Run the scenario's loop and return the logged time series.

    Args:
        scenario: a loaded scenario.
        recorder: a :class:`auv_mj.recording.RerunRecorder` (or anything with
            ``capture(sim, row, columns)``); None records nothing.
        progress: called as ``progress(fraction, t)`` now and then.
        simulator: a simulator from :func:`build_simulator` (one is built if None).
    """
    sim = simulator or build_simulator(scenario)
    try:
        loop = _Loop(sim, scenario)
        sampler = _Sampler(sim, scenario)
        names = [c for c, _ in sampler.columns]
        n_steps = scenario.n_steps
        k_ctrl, k_log = scenario.control_every, scenario.log_every
        rows: list[list[float]] = []
        report_every = max(1, n_steps // 200)
        unstable = [sim.data.warning[w] for w in _UNSTABLE]
        n_base = len(names) - len(sampler.force_cols) - (
            len(GUIDANCE_COLUMNS) if sampler.guided else 0)
        stop = scenario.guided is not None and scenario.guidance.stop_when_done
        stopped_at = None
        warnings = []
        n_hooks = len(hooks.registered(sim.model))
        if (not scenario.clamped and scenario.environment.hydrodynamics and n_hooks == 0):
            warnings.append(
                "the simulator attached no hydrodynamic hooks: the free hull moves under"
                " gravity and the mechanism's own forces only"
            )

        def sample() -> None:
            row = sampler.row(loop)
            if not all(math.isfinite(x) for x in row[:n_base]):  # force terms may be NaN
                raise DivergenceError(f"non-finite state at t = {sim.data.time:.6g} s")
            rows.append(row)
            if recorder is not None:
                recorder.capture(sim, row, names)

        start = time.perf_counter()
        for k in range(n_steps):
            if k % k_ctrl == 0:
                loop.control()
                if stop and loop.done:
                    stopped_at = float(sim.data.time)
                    sample()  # the final state
                    break
            if k % k_log == 0:
                sample()
            sim.step()
            if any(w.number for w in unstable):
                raise DivergenceError(
                    f"MuJoCo found the simulation unstable (NaN, Inf or huge values in"
                    f" qpos/qvel/qacc) after step {k + 1} (t = {(k + 1) * sim.timestep:.6g} s)"
                )
            if progress is not None and k % report_every == 0:
                progress((k + 1) / n_steps, sim.time)
        if stopped_at is None and n_steps % k_log == 0:
            sample()  # the final state, at t = duration
        loop_wall = time.perf_counter() - start
        if progress is not None:
            progress(1.0, sim.time)
        return Simulation(
            columns=names,
            groups=dict(sampler.columns),
            data=np.array(rows, dtype=float),
            warnings=warnings,
            loop_wall_s=loop_wall,
            hydro_hooks=n_hooks,
            control_ticks=loop.ticks,
            saturated_ticks=loop.saturated_ticks,
            mission_log=loop.mission_log,
            stopped_at_s=stopped_at,
        )
    finally:
        if simulator is None:
            sim.close()


# --------------------------------------------------------------------------------------
# Run folder
# --------------------------------------------------------------------------------------
@dataclass
class RunResult:
    """A finished run: where it is, its summary, and whether its expectations held."""

    folder: Path
    summary: dict[str, Any]

    @property
    def passed(self) -> bool:
        """All expectations held."""
        return bool(self.summary["passed"])

    @property
    def failed_expectations(self) -> list[dict[str, Any]]:
        """The expectations that did not hold."""
        return [e for e in self.summary["expectations"] if not e["passed"]]


def default_run_folder(name: str, runs_dir: str | Path = "runs") -> Path:
    """``runs/<name>-<YYYYmmdd-HHMMSS>``, with a ``-2``, ``-3``... suffix if taken."""
    stamp = _dt.datetime.now().strftime("%Y%m%d-%H%M%S")
    base = Path(runs_dir) / f"{name}-{stamp}"
    folder, i = base, 1
    while folder.exists() or _failed_path(folder).exists():
        i += 1
        folder = base.with_name(f"{base.name}-{i}")
    return folder


def _failed_path(folder: Path) -> Path:
    return folder.with_name(folder.name + ".failed")


def check_run_folder(folder: Path) -> None:
    """Raise :class:`RunFolderError` unless ``folder`` is absent or an empty folder."""
    if folder.exists() and (not folder.is_dir() or any(folder.iterdir())):
        raise RunFolderError(f"{folder}: already exists and is not an empty folder")


def _versions() -> dict[str, str]:
    out = {"python": platform.python_version()}
    for key, dist in (("auv_mj", "auv_mj"), ("mujoco", "mujoco"), ("numpy", "numpy"),
                      ("rerun", "rerun-sdk"), ("matplotlib", "matplotlib")):
        try:
            out[key] = metadata.version(dist)
        except metadata.PackageNotFoundError:
            out[key] = "not installed"
    from auv_mj import __version__

    out["auv_mj"] = __version__
    out["mujoco"] = mujoco.__version__
    out["numpy"] = np.__version__
    return out


def _finite_or_none(x: float) -> float | None:
    return x if isinstance(x, float) and math.isfinite(x) else (x if isinstance(x, int) else None)


def write_csv(path: Path, columns: list[str], data: np.ndarray) -> None:
    """Header of column names (with units), then one row per sample, shortest exact
    (round-trip) decimal form of each float."""
    with path.open("w", encoding="utf-8", newline="\n") as fh:
        fh.write(",".join(columns) + "\n")
        for row in data.tolist():
            fh.write(",".join(map(repr, row)) + "\n")


def read_csv(path: str | Path) -> dict[str, np.ndarray]:
    """Read a ``timeseries.csv`` back as column name -> array."""
    with Path(path).open(encoding="utf-8") as fh:
        header = fh.readline().strip().split(",")
    data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    return {c: data[:, i] for i, c in enumerate(header)}


def run_scenario(
    scenario: Scenario,
    folder: str | Path | None = None,
    *,
    runs_dir: str | Path = "runs",
    progress: Callable[[float, float], None] | None = None,
) -> RunResult:
    """Run a scenario and write its run folder atomically.

    Args:
        scenario: a loaded scenario.
        folder: the run folder to create (absent or empty); default
            :func:`default_run_folder` under ``runs_dir``.
        runs_dir: parent of the default run folder.
        progress: see :func:`simulate`.

    Raises:
        RunFolderError: ``folder`` exists and is not empty.
        RunError: the run raised; ``<folder>.failed/error.txt`` says why.
    """
    wall_start = time.perf_counter()
    started = _dt.datetime.now().astimezone().isoformat(timespec="seconds")
    folder = Path(folder) if folder is not None else default_run_folder(scenario.name, runs_dir)
    check_run_folder(folder)
    folder.parent.mkdir(parents=True, exist_ok=True)
    tmp = folder.with_name(f".{folder.name}.partial")
    if tmp.exists():
        shutil.rmtree(tmp)
    tmp.mkdir()
    try:
        header = (
            f"{scenario.name}: resolved from {scenario.path} (every default filled in)\n"
            f"by auv_mj {_versions()['auv_mj']}; load it with auv_mj.scenario.load_scenario."
        )
        (tmp / "scenario.resolved.toml").write_text(
            dumps_toml(resolved_dict(scenario), header), encoding="utf-8"
        )
        recorder = None
        if scenario.output.rerun:
            from auv_mj.recording import RerunRecorder

            recorder = RerunRecorder(scenario.name)
        sim = build_simulator(scenario)
        try:
            result = simulate(scenario, recorder=recorder, progress=progress, simulator=sim)
            write_csv(tmp / "timeseries.csv", result.columns, result.data)
            series = result.series()
            if recorder is not None:
                recorder.write(tmp / "recording.rrd", sim, series, result.groups)
        finally:
            sim.close()
        if scenario.output.report:
            from auv_mj.report import write_report

            write_report(tmp / "report.png", series,
                         title=f"{scenario.name}: {scenario.description}")
        metrics = compute_metrics(series)
        guided, steps = {}, None
        if result.mission_log is not None:
            steps = STEP_CHANNELS.get(scenario.guided.type)
            guided = guidance_metrics(result.mission_log, series, steps=steps)

        def guided_window(after_s: float) -> dict[str, float]:
            return (guidance_metrics(result.mission_log, series, after_s, steps=steps)
                    if after_s else guided)

        expectations = []
        for e in scenario.expect:
            if e.metric in GUIDANCE_METRICS:
                value = guided_window(e.after_s)[e.metric]
            else:
                window = compute_metrics(series, e.after_s) if e.after_s else metrics
                value = window[e.metric]
            ok = math.isfinite(value) and (e.min is None or value >= e.min) and (
                e.max is None or value <= e.max
            )
            expectations.append({
                "metric": e.metric, "min": e.min, "max": e.max, "after_s": e.after_s,
                "value": _finite_or_none(value), "passed": bool(ok),
            })
        passed = all(e["passed"] for e in expectations)
        wall = time.perf_counter() - wall_start
        summary = {
            "scenario": scenario.name,
            "description": scenario.description,
            "scenario_file": str(scenario.path),
            "run_folder": str(folder),
            "started": started,
            "status": "passed" if passed else "failed expectations",
            "passed": passed,
            "expectations": expectations,
            "metrics": {k: _finite_or_none(v) for k, v in metrics.items()},
            **({"guidance_metrics": {k: _finite_or_none(v) for k, v in guided.items()},
                "mission_type": scenario.guided.type,
                "stopped_at_s": result.stopped_at_s}
               if result.mission_log is not None else {}),
            "seed": scenario.seed,
            "duration_s": scenario.duration_s,
            "timestep_s": scenario.timestep_s,
            "steps": scenario.n_steps,
            "control_rate_hz": scenario.controller.rate_hz,
            "log_rate_hz": scenario.output.log_rate_hz,
            "samples": int(result.data.shape[0]),
            "clamped": scenario.clamped,
            "hydrodynamic_hooks": result.hydro_hooks,
            "saturated_control_fraction": result.saturated_ticks / max(1, result.control_ticks),
            "warnings": result.warnings,
            "versions": _versions(),
            "wall_time_s": wall,
            "loop_wall_time_s": result.loop_wall_s,
            "real_time_factor": scenario.duration_s / result.loop_wall_s
            if result.loop_wall_s > 0 else None,
            "files": sorted(p.name for p in tmp.iterdir()) + ["summary.json"],
        }
        (tmp / "summary.json").write_text(json.dumps(summary, indent=2) + "\n", encoding="utf-8")
    except BaseException as exc:
        failed = _failed_path(folder)
        try:
            (tmp / "error.txt").write_text(
                f"{type(exc).__name__}: {exc}\n\n{traceback.format_exc()}", encoding="utf-8"
            )
            if failed.exists():
                shutil.rmtree(failed)
            os.rename(tmp, failed)
        except OSError:  # pragma: no cover - best effort while failing
            failed = tmp
        if isinstance(exc, Exception):
            raise RunError(f"{type(exc).__name__}: {exc}", failed) from exc
        raise
    if folder.exists():
        folder.rmdir()  # empty (checked above); rename() onto it is not portable
    os.rename(tmp, folder)
    return RunResult(folder=folder, summary=summary)
