"""The environments' compiled high-level drive against the Python one: the command
(auv_mj/control/_c/planner.c auv_planner_drive_command against
ThrustVectorDrive._command_python: the thrust angles' orientation, the tilt limit, the
IK and the rate limit's bisection) and the substeps (auv_mj/control/_c/ramp.c: the
reference ramp and the wrist servo before every physics substep, against
ThrustVectorDrive._before_substep).

The C code repeats the Python arithmetic (the servo is bit-identical to
ServoController, tests/test_compiled_servo.py; the IK and the rotations to the wrist's
and kernels' Python, tests/test_compiled_planner.py; the ramp is elementwise), so
whole episodes must give the same observations, rewards and physics state to the bit.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from auv_mj import envs
from auv_mj.envs import ActionScales
from auv_mj.plant import native

try:
    native.library()
except native.NativeUnavailable as exc:  # pragma: no cover - no compiler here
    pytest.skip(f"native library unavailable: {exc}", allow_module_level=True)


def _episode(task: str, compiled: bool, steps: int = 40, **task_kwargs):
    env = envs.load(task, task_kwargs={"compiled": compiled, "random": 3, **task_kwargs})
    try:
        rng = np.random.default_rng(11)
        spec = env.action_spec()
        ts = env.reset()
        out = []
        for k in range(steps):
            if k == steps // 2:  # a reset mid-way: the servo and the ramp start afresh
                ts = env.reset()
            ts = env.step(rng.uniform(-1.0, 1.0, spec.shape))
            drive = env.task.drive
            out.append(np.concatenate([np.ravel(v) for v in ts.observation.values()]
                                      + [[ts.reward or 0.0], drive._theta0, drive._theta1,
                                         drive._rate, drive._command,
                                         [drive.saturated, drive.rate_limited]]))
            if ts.last():
                ts = env.reset()
        d = env.physics.data.ptr
        return np.array(out), np.concatenate([d.qpos, d.qvel, d.ctrl, d.act]), env.task
    finally:
        env.close()


@pytest.mark.parametrize("task", envs.ALL_TASKS)
def test_compiled_substeps_are_the_python_ones(task):
    obs_py, state_py, task_py = _episode(task, compiled=False)
    obs_c, state_c, task_c = _episode(task, compiled=True)
    if task_py.action_mode == "high":  # the compiled twin ran (it is made at first use)
        assert task_c.drive._compiled is not None and task_py.drive._compiled is None
    assert np.array_equal(obs_py, obs_c, equal_nan=True)
    assert np.array_equal(state_py, state_c, equal_nan=True)


def test_compiled_episodes_with_saturation_and_without_rate_limits():
    """Large thrust angles (the tilt limit acts) and a fast rate limit (it rarely does):
    both branches of the command, compiled and Python, still to the bit."""
    wide = ActionScales(thrust_pan=math.radians(70.0), thrust_tilt=math.radians(70.0),
                        max_joint_rate=40.0)
    obs_py, state_py, _ = _episode("hold_attitude", compiled=False, action_scales=wide)
    obs_c, state_c, _ = _episode("hold_attitude", compiled=True, action_scales=wide)
    flags = obs_py[:, -2:]
    assert flags[:, 0].any() and not flags[:, 0].all()  # saturated, sometimes
    assert flags[:, 1].any() and not flags[:, 1].all()  # rate-limited, sometimes
    assert np.array_equal(obs_py, obs_c, equal_nan=True)
    assert np.array_equal(state_py, state_c, equal_nan=True)


def _drive_state(drive):
    return (drive._theta0.copy(), drive._theta1.copy(), drive._rate.copy(), drive._t0,
            drive._period, tuple(drive._command), drive.spin, drive.saturated,
            drive.rate_limited)


def _set_drive_state(drive, state):
    (drive._theta0, drive._theta1, drive._rate, drive._t0, drive._period, command,
     drive.spin, drive.saturated, drive.rate_limited) = state
    drive._command = command


@pytest.mark.parametrize("scale_deg", [30.0, 80.0])
def test_compiled_command_is_the_python_one(scale_deg):
    """auv_planner_drive_command against _command_python from the same drive states:
    random actions, control periods and spins, within the tilt limit and beyond it,
    with and without the rate limit."""
    scales = ActionScales(thrust_pan=math.radians(scale_deg),
                          thrust_tilt=math.radians(scale_deg), spin_rate=20.0)
    env = envs.load("hold_attitude", task_kwargs={"compiled": True, "random": 0,
                                                  "action_scales": scales})
    try:
        env.reset()
        physics, drive = env.physics, env.task.drive
        ramp = drive._compiled_ramp(physics)
        rng = np.random.default_rng(5)
        seen = set()
        for _ in range(400):
            a = np.clip(rng.uniform(-1.3, 1.3, 4), -1.0, 1.0)
            period = float(rng.choice([0.01, 0.05, 0.2, 1.0]))
            t = float(rng.uniform(0.0, 100.0))
            start = _drive_state(drive)
            drive._command_python(a, period, t)
            want = _drive_state(drive)
            _set_drive_state(drive, start)
            ramp.synced = False  # take the start state
            ramp.command(drive, a, period, t)
            got = _drive_state(drive)
            for w, g in zip(want, got):
                assert np.array_equal(w, g), (w, g)
            assert ramp.synced
            seen.add((got[-2], got[-1]))
        assert {r for _, r in seen} == {False, True}
        if scale_deg > 45.0:  # beyond the tilt limit (max_tilt), and within it
            assert seen == {(s, r) for s in (False, True) for r in (False, True)}
    finally:
        env.close()


def test_required_compiled_substeps_refuse_without_the_library(monkeypatch):
    monkeypatch.setenv(native.ENV_DISABLE, "1")
    with pytest.raises(native.NativeUnavailable):
        _episode(envs.ALL_TASKS[0], compiled=True, steps=2)
