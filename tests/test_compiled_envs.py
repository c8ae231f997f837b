"""The environments' compiled substeps (auv_mj/control/_c/ramp.c) against the Python
drive: the high-level actions' reference ramp and the wrist servo before every physics
substep (auv_mj/envs/actuation.py ThrustVectorDrive._before_substep, the reference).

The C code repeats the Python arithmetic (the servo is bit-identical to
ServoController, tests/test_compiled_servo.py; the ramp is elementwise), so whole
episodes must give the same observations, rewards and physics state to the bit.
"""

from __future__ import annotations

import numpy as np
import pytest

from auv_mj import envs
from auv_mj.plant import native

try:
    native.library()
except native.NativeUnavailable as exc:  # pragma: no cover - no compiler here
    pytest.skip(f"native library unavailable: {exc}", allow_module_level=True)


def _episode(task: str, compiled: bool, steps: int = 40):
    env = envs.load(task, task_kwargs={"compiled": compiled, "random": 3})
    try:
        rng = np.random.default_rng(11)
        spec = env.action_spec()
        ts = env.reset()
        out = []
        for k in range(steps):
            if k == steps // 2:  # a reset mid-way: the servo and the ramp start afresh
                ts = env.reset()
            ts = env.step(rng.uniform(-1.0, 1.0, spec.shape))
            out.append(np.concatenate([np.ravel(v) for v in ts.observation.values()]
                                      + [[ts.reward or 0.0]]))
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


def test_required_compiled_substeps_refuse_without_the_library(monkeypatch):
    monkeypatch.setenv(native.ENV_DISABLE, "1")
    with pytest.raises(native.NativeUnavailable):
        _episode(envs.ALL_TASKS[0], compiled=True, steps=2)
