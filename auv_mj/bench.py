"""A kinematic test bench for the wrist: reference motions and a stiff joint-space drive.

This is the exercise used by the closure tests and ``benchmarks/closure.py``: the duct
axis cones at a given tilt and frequency while the duct spins about its own axis and
the screw turns, everything eased in over the first second (a step start excites the
loops; ``mujoco-notes.md`` section 4). The actuators follow the inverse kinematics
through a stiff PD on the motor torque with rate feed-forward. It is not the paper's
servo (that is the servo-control work, with Table I's motor and lead corrector); it
only has to move the mechanism hard enough to load its loop closures.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from auv_mj import wrist as wk
from auv_mj.sim import Simulator

__all__ = ["ConingMotion", "ClosureRun", "run_coning"]


def _ease(t: float, duration: float) -> float:
    """0 -> 1 raised-cosine ramp over ``duration`` seconds."""
    if t >= duration:
        return 1.0
    return 0.5 - 0.5 * math.cos(math.pi * t / duration)


@dataclass(frozen=True)
class ConingMotion:
    """The duct axis cones about the hull axis while the duct spins.

    Attributes:
        tilt: cone half-angle (rad).
        frequency: coning frequency (Hz).
        spin_rpm: duct spin about its own axis (rpm).
        screw_rpm: screw speed command (rpm).
        ease: ramp-in time (s).
    """

    tilt: float = math.radians(20.0)
    frequency: float = 1.0
    spin_rpm: float = 60.0
    screw_rpm: float = 1000.0
    ease: float = 1.0

    def spin_angle(self, t: float) -> float:
        """Duct spin angle (rad) at time t: the integral of the eased spin rate."""
        rate = self.spin_rpm * 2 * math.pi / 60
        T = self.ease
        if t < T:
            # integral of 0.5 - 0.5 cos(pi s / T) from 0 to t
            return rate * (0.5 * t - 0.5 * T / math.pi * math.sin(math.pi * t / T))
        return rate * (t - 0.5 * T)

    def orientation(self, t: float) -> np.ndarray:
        """Platform orientation in the wrist base frame at time t."""
        tilt = self.tilt * _ease(t, self.ease)
        phase = 2 * math.pi * self.frequency * t
        return wk.orientation(tilt * math.sin(phase), tilt * math.cos(phase), self.spin_angle(t))

    def screw_speed(self, t: float) -> float:
        """Screw speed command (rad/s) at time t."""
        return self.screw_rpm * 2 * math.pi / 60 * _ease(t, self.ease)


@dataclass
class ClosureRun:
    """Worst values seen during a run (rad)."""

    wrist_closure: float
    drive_closure: float
    tracking_error: float
    steps: int


def run_coning(
    sim: Simulator,
    motion: ConingMotion,
    duration: float,
    *,
    bandwidth_hz: float = 20.0,
    sample_every: int = 5,
) -> ClosureRun:
    """Drive ``sim`` along ``motion`` for ``duration`` s and record the closure errors.

    The drive is a PD on the actuated joints with natural frequency ``bandwidth_hz``
    and critical damping, sized on the reflected rotor inertia J_a i_r^2, applied as
    motor torque (ctrl = joint torque / i_r).
    """
    s = sim.params.servo
    inertia = s.rotor_inertia * s.gear_ratio**2  # kg m^2 at the joint
    wn = 2 * math.pi * bandwidth_hz
    kp, kd = inertia * wn**2, 2 * inertia * wn
    dt = sim.timestep
    d = sim.data
    prev = sim.wrist.ik(motion.orientation(d.time), prev=sim.wrist_angles)
    worst = np.zeros(3)
    track = 0.0
    n = int(round(duration / dt))
    for k in range(n):
        t = d.time + dt  # target for the end of this step
        theta = sim.wrist.ik(motion.orientation(t), prev=prev)
        rate = (theta - prev) / dt
        prev = theta
        err = theta - sim.wrist_angles
        d.ctrl[sim.wrist_motor_ids] = (kp * err + kd * (rate - sim.wrist_rates)) / s.gear_ratio
        d.ctrl[sim.screw_motor_id] = motion.screw_speed(t)
        sim.step()
        if k % sample_every == 0:
            worst = np.maximum(worst, sim.closure_angles())
            track = max(track, float(np.abs(err).max()))
    return ClosureRun(
        wrist_closure=float(worst[:2].max()),
        drive_closure=float(worst[2]),
        tracking_error=track,
        steps=n,
    )
