"""The force-hook dispatcher: per model, inside every stepping path."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest
from mujoco import rollout

from auv_mj import hooks
from auv_mj.sim import Simulator

_XML = """<mujoco><worldbody><body><freejoint/><geom size="0.1"/></body></worldbody>
<option gravity="0 0 0" integrator="RK4"/></mujoco>"""


def _push(value):
    def hook(m, d):
        d.qfrc_passive[0] += value

    return hook


def test_hooks_act_per_model_inside_mj_step():
    a = mujoco.MjModel.from_xml_string(_XML)
    b = mujoco.MjModel.from_xml_string(_XML)
    c = mujoco.MjModel.from_xml_string(_XML)  # not registered
    try:
        hooks.register(a, _push(1.0))
        hooks.register(b, _push(-2.0))
        assert hooks.installed()
        out = {}
        datas = []
        for name, m in (("a", a), ("b", b), ("c", c)):
            d = mujoco.MjData(m)
            hooks.track(d)
            datas.append(d)
            mujoco.mj_step(m, d)
            out[name] = d.qacc[0] * float(m.body_mass[1])
        assert np.isclose(out["a"], 1.0) and np.isclose(out["b"], -2.0) and out["c"] == 0.0
        # An untracked MjData of a registered model gets no forces, and it is counted.
        before = hooks.untracked_calls()
        d = mujoco.MjData(a)
        mujoco.mj_step(a, d)
        assert d.qacc[0] == 0.0 and hooks.untracked_calls() > before
    finally:
        hooks.unregister(a)
        hooks.unregister(b)
        for d in datas:
            hooks.untrack(d)
    assert not hooks.installed()  # the slot is given back when no model needs it


def test_other_models_still_compile_while_hooks_are_installed():
    """A Python callable in mjcb_control breaks every later compile (mujoco#1376)."""
    a = mujoco.MjModel.from_xml_string(_XML)
    try:
        hooks.register(a, _push(1.0))
        other = mujoco.MjModel.from_xml_string(_XML)  # would raise with a Python callback
        assert other.nbody == 2
    finally:
        hooks.unregister(a)


def test_hook_exceptions_are_raised_after_the_step():
    def boom(m, d):
        raise ZeroDivisionError("inside the hook")

    with Simulator() as sim:
        sim.add_hook(boom)
        with pytest.raises(ZeroDivisionError, match="inside the hook"):
            sim.step()


def test_hooks_act_inside_mujoco_rollout():
    m = mujoco.MjModel.from_xml_string(_XML)
    d = mujoco.MjData(m)
    hooks.track(d)
    try:
        hooks.register(m, _push(1.0))
        state0 = np.zeros(mujoco.mj_stateSize(m, mujoco.mjtState.mjSTATE_FULLPHYSICS))
        mujoco.mj_getState(m, d, state0, mujoco.mjtState.mjSTATE_FULLPHYSICS)
        state, _ = rollout.rollout(m, d, state0, nstep=100)
        # constant force 1 N on mass m for 100 steps: v = t/m
        qvel0 = state[0, -1, 1 + m.nq]
        assert np.isclose(qvel0, 100 * m.opt.timestep / m.body_mass[1], rtol=1e-9)
    finally:
        hooks.unregister(m)
        hooks.untrack(d)


def test_simulator_hooks_are_removed_on_close():
    with Simulator() as a, Simulator() as b:
        calls = []
        a.add_hook(lambda m, d: calls.append("a"))
        b.add_hook(lambda m, d: calls.append("b"))
        a.step()
        b.step(2)
        # RK4 runs the control callback in each of its 4 stages.
        assert calls == ["a"] * 4 + ["b"] * 8
    assert not hooks.installed()
