"""Run a :class:`~auv_mj.scenario.Scenario` headless and write its run folder.

The loop, per physics step of ``scenario.timestep_s``:

1. every control period (``controller.rate_hz``) the :class:`MissionExecutor` turns
   the mission's current command (thrust pan ``delta_r``, tilt ``delta_d``, duct spin
   angle integrated from ``duct_spin_rpm``) into a platform orientation
   (:func:`auv_mj.wrist.orientation`), saturates its tilt (``wrist.saturate``), solves
   the inverse kinematics continuing from the previous solution, and hands the
   actuator references to the :class:`WristDrive`; the screw speed command goes to
   ``data.ctrl[sim.screw_motor_id]`` in rad/s;
2. every log period (``output.log_rate_hz``) one row of the time series is sampled
   (states, commands, drive signals, closure errors, and the simulator's
   ``force_terms()`` if it has them) and the recorder captures the body poses;
3. ``sim.step()``.

The run folder (``timeseries.csv``, ``summary.json``, ``scenario.resolved.toml``,
``recording.rrd``, ``report.png``) is built in a hidden ``.<name>.partial`` folder
next to the target and renamed into place at the end. A run that raises leaves
``<name>.failed/`` with ``error.txt`` (and whatever partial files there were) instead.

The controller seam: :class:`WristDrive` is the only place that writes the wrist
motors' ``ctrl``. Today it wraps the stiff joint PD of :mod:`auv_mj.bench`; the servo
controller (issue 4) replaces its body and its :attr:`WristDrive.GAINS`, which the
scenario loader uses to validate ``[controller.gains]``.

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
from dataclasses import dataclass
from importlib import metadata
from pathlib import Path
from typing import Any

import mujoco
import numpy as np

from auv_mj import hooks
from auv_mj import wrist as wk
from auv_mj.bench import JointPD
from auv_mj.environment import Environment
from auv_mj.mjcf import names as N
from auv_mj.rotations import rot_x, rot_y, rot_z
from auv_mj.scenario import CHANNELS, Command, Scenario, Sine, dumps_toml, resolved_dict
from auv_mj.sim import Simulator

__all__ = [
    "GainSpec",
    "WristDrive",
    "MissionExecutor",
    "Metric",
    "METRICS",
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


class WristDrive:
    """Drives the three wrist actuators towards their references.

    This is the seam for the servo controller of issue 4. Today it is the stiff joint
    PD with rate feed-forward of :class:`auv_mj.bench.JointPD` (natural frequency
    ``wrist_bandwidth_hz``, critical damping, on the reflected rotor inertia),
    evaluated once per control period and held in between. A real servo replaces
    :meth:`update` (motor voltage, current loop, lead corrector of Table I), lists its
    own :attr:`GAINS`, and reports its internal signals in :meth:`signals`; the runner
    and the scenario schema need no other change.

    Args:
        sim: the simulator.
        gains: every key of :attr:`GAINS` (the loader fills in defaults).
        period: control period (s).
    """

    GAINS: dict[str, GainSpec] = {
        "wrist_bandwidth_hz": GainSpec(
            default=20.0, lo=0.0, hi=200.0, unit="Hz",
            doc="natural frequency of the stand-in joint PD (critically damped)",
        ),
    }

    def __init__(self, sim: Simulator, *, gains: dict[str, float], period: float):
        self.sim = sim
        self.period = period
        self._pd = JointPD(sim, gains["wrist_bandwidth_hz"])
        self._err = np.zeros(3)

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

    def update(self, theta_ref: np.ndarray, rate_ref: np.ndarray) -> None:
        """Write the wrist motor voltages for this control period into ``data.ctrl``."""
        self._err = self._pd.apply(theta_ref, rate_ref)

    def signals(self) -> dict[str, float]:
        """Controller signals for the time series (name with unit -> value)."""
        ctrl = self.sim.data.ctrl[self.sim.wrist_motor_ids]
        return {f"motor{i + 1}_voltage_v": float(ctrl[i]) for i in range(3)}

    @classmethod
    def signal_names(cls) -> list[str]:
        """Names :meth:`signals` returns, in order."""
        return [f"motor{i + 1}_voltage_v" for i in range(3)]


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
}
"""Metric name -> definition; the names ``[[expect]]`` accepts."""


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
    """The :class:`Simulator` a scenario asks for, in its initial state."""
    env = scenario.environment
    environment = (
        Environment(switches=env.switches, current=env.current) if env.hydrodynamics else None
    )
    sim = Simulator(scenario.params, clamped=scenario.clamped, environment=environment)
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
                "thrust_axis_x", "thrust_axis_y", "thrust_axis_z")]
            + [(f"theta{i}_{q}", "wrist") for q in ("rad", "ref_rad", "rate_rad_s", "error_rad")
               for i in (1, 2, 3)]
            + [(c, "drive") for c in WristDrive.signal_names()]
            + [(c, "screw") for c in ("cmd_screw_rpm", "screw_cmd_rad_s", "screw_speed_rad_s",
                                      "screw_rel_speed_rad_s", "screw_motor_torque_nm")]
            + [(c, "closure") for c in ("closure_leg2_rad", "closure_leg3_rad",
                                        "closure_wrist_rad", "closure_drive_rad")]
            + [(c, "current") for c in ("current_x_m_s", "current_y_m_s", "current_z_m_s")]
            + [(c, "forces") for c, _, _ in self.force_cols]
        )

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
        n_ref = loop.R_ref[:, 2]
        err = math.degrees(math.atan2(np.linalg.norm(np.cross(n_ref, Rp[:, 2])),
                                      float(n_ref @ Rp[:, 2])))
        axis = sim.thrust_axis_world()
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
            *axis.tolist(),
            *theta.tolist(), *loop.theta_ref.tolist(), *rates.tolist(),
            *(loop.theta_ref - theta).tolist(),
            *loop.drive.signals().values(),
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
        return row


class _Loop:
    """The control state: the command in effect, the references, the drive."""

    def __init__(self, sim: Simulator, scenario: Scenario):
        self.sim = sim
        self.period = scenario.control_every * scenario.timestep_s
        self.mission = MissionExecutor(scenario.mission)
        self.drive = WristDrive(sim, gains=scenario.controller.gains, period=self.period)
        self.cmd = {c: 0.0 for c in CHANNELS}
        self.spin = 0.0
        self.saturated = False
        self.saturated_ticks = 0
        self.ticks = 0
        # Start assembled at the command for t = 0, so a non-zero first command is not
        # a step for the loops.
        R0, _ = self._reference(0.0)
        self.theta_ref = sim.wrist.ik(R0, prev=sim.wrist_angles)
        if not np.allclose(R0, np.eye(3), atol=1e-15):
            sim.set_wrist(self.theta_ref, R=R0)  # (this zeroes qvel)
        _set_initial_velocity(sim, scenario)
        self.R_ref = R0
        self.ref_angles = wk.thrust_angles(R0)

    def _reference(self, t: float) -> tuple[np.ndarray, bool]:
        ms = self.mission
        self.cmd = {c: ms.value(c, t) for c in CHANNELS}
        self.spin = ms.advance_spin(t)
        R = wk.orientation(math.radians(self.cmd["delta_r_deg"]),
                           math.radians(self.cmd["delta_d_deg"]), self.spin)
        R_sat, saturated = self.sim.wrist.saturate(R)
        self.saturated = saturated
        return R_sat, saturated

    def control(self) -> None:
        """One control period: reference for its end, IK, drive, screw command."""
        sim = self.sim
        t = float(sim.data.time) + self.period
        R, saturated = self._reference(t)
        theta = sim.wrist.ik(R, prev=self.theta_ref)
        rate = (theta - self.theta_ref) / self.period
        self.theta_ref = theta
        self.R_ref = R
        self.ref_angles = wk.thrust_angles(R)
        self.drive.update(theta, rate)
        sim.data.ctrl[sim.screw_motor_id] = self.cmd["screw_rpm"] * _RPM
        self.ticks += 1
        self.saturated_ticks += saturated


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
        n_base = len(names) - len(sampler.force_cols)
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
        if n_steps % k_log == 0:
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
        expectations = []
        for e in scenario.expect:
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
