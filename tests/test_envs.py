"""The dm_control environments and their Gymnasium wrapper (issue 7).

* every task and action mode passes dm_env's ``EnvironmentTestMixin``;
* observations match their specs, are finite, share no memory between steps and
  are documented; rewards and discounts lie in [0, 1];
* the same seed gives the same episode, different seeds different initial states;
* the env's physics runs the same force path as the CLI runs: the same initial state
  and control sequence through the env and through a ``Simulator`` ``mj_step`` loop
  give bitwise the same trajectory, and the hooks are registered, tracked and released;
* the action adapters, task mechanics and fault handling do what their docs say;
* the Gymnasium ids are registered and pass ``check_env``.

Episodes are kept short (0.25 s of simulated time: 5 agent steps of 50 physics steps).
"""

from __future__ import annotations

import gc
import itertools
import math
import subprocess
import sys
import tomllib
import unittest
import warnings
from pathlib import Path

import mujoco
import numpy as np
import pytest
from dm_control.rl import control
from dm_env import test_utils

from auv_mj import envs
from auv_mj.control.servo import WristServo
from auv_mj.envs import tasks as task_module
from auv_mj.plant import hooks
from auv_mj.plant.hydro_hook import HydroHook
from auv_mj.plant.simulator import Simulator

MODES = ("high", "low")
SHORT = 0.25  # s of simulated time per episode in the contract tests


def make(task: str, mode: str = "high", seed: int = 0, time_limit: float = SHORT, **kw):
    return envs.load(task, {"random": seed, "action_mode": mode, "time_limit": time_limit, **kw})


def random_actions(env, n: int, seed: int = 0):
    spec = env.action_spec()
    rng = np.random.RandomState(seed)
    return [rng.uniform(spec.minimum, spec.maximum, spec.shape) for _ in range(n)]


@pytest.fixture(autouse=True)
def no_untracked_calls():
    """No test may step a hooked model with an untracked MjData (it would get no forces)."""
    before = hooks.untracked_calls()
    yield
    assert hooks.untracked_calls() == before


# -----------------------------------------------------------------------------------
# dm_env's conformance suite, for every task and action mode
# -----------------------------------------------------------------------------------
class _Contract(test_utils.EnvironmentTestMixin):
    task_name = ""
    mode = ""

    def make_object_under_test(self):
        return make(self.task_name, self.mode)

    def make_action_sequence(self):
        # 12 steps: more than two 5-step episodes, so LAST -> FIRST is exercised.
        yield from random_actions(self.environment, 12)


for _task in envs.ALL_TASKS:
    for _mode in MODES:
        _name = "Test" + "".join(p.title() for p in _task.split("_")) + _mode.title() + "Contract"
        globals()[_name] = type(
            _name, (_Contract, unittest.TestCase), {"task_name": _task, "mode": _mode}
        )
del _task, _mode, _name


# -----------------------------------------------------------------------------------
# suite_test-style checks
# -----------------------------------------------------------------------------------
def test_all_tasks_and_load_errors():
    assert set(envs.ALL_TASKS) == {"hold_attitude", "track_waypoints", "cancel_roll"}
    with pytest.raises(ValueError, match="unknown task"):
        envs.load("hover")
    with pytest.raises(TypeError, match="unknown task_kwargs"):
        envs.load("hold_attitude", {"randm": 0})
    with pytest.raises(ValueError, match="action_mode"):
        envs.load("hold_attitude", {"action_mode": "medium"})


@pytest.mark.parametrize("task", envs.ALL_TASKS)
@pytest.mark.parametrize("mode", MODES)
def test_episode_observations_rewards_and_specs(task, mode):
    env = make(task, mode, seed=1)
    obs_spec = env.observation_spec()
    action_spec = env.action_spec()
    assert action_spec.shape == ((3,) if task == "cancel_roll" else (4,))
    assert np.all(action_spec.minimum == -1.0) and np.all(action_spec.maximum == 1.0)
    ts = env.reset()
    seen = [ts.observation]
    while not ts.last():
        ts = env.step(random_actions(env, 1, seed=len(seen))[0])
        seen.append(ts.observation)
        assert 0.0 <= ts.reward <= 1.0
        assert ts.discount in (0.0, 1.0)
    for obs in seen:
        assert list(obs) == list(obs_spec)
        for name, spec in obs_spec.items():
            spec.validate(obs[name])
            assert obs[name].dtype == np.float64
            assert np.all(np.isfinite(obs[name])), name
    # No memory shared between steps, nor with the physics.
    d = env.physics.data.ptr
    for a, b in itertools.pairwise(seen):
        for name in obs_spec:
            assert not np.shares_memory(a[name], b[name]), name
            for buf in (d.qpos, d.qvel, d.act, d.ctrl, d.xpos, d.xmat):
                assert not np.shares_memory(b[name], buf), name
    # Not constant (dm_control's suite_test asks the same of each element).
    for name in ("body_velocity", "roll_pitch", "wrist_rates", "screw_speed"):
        assert not all(np.array_equal(seen[0][name], o[name]) for o in seen[1:]), name
    env.close()


@pytest.mark.parametrize("cls", [envs.HoldAttitude, envs.TrackWaypoints, envs.CancelRoll])
def test_every_observation_is_documented_with_units(cls):
    doc = (task_module.__doc__ or "") + (cls.__doc__ or "")
    for name, size in task_module.VEHICLE_OBSERVATIONS + cls.TASK_OBSERVATIONS:
        lines = [ln for ln in doc.splitlines() if ln.strip().startswith(name + " ")]
        assert lines, f"{name} is not in the observation tables"
        assert f"({size},)" in lines[0], name
        assert "(" in lines[0].split(")", 1)[1], f"{name}: no unit in its docstring row"


@pytest.mark.parametrize("task", envs.ALL_TASKS)
def test_same_seed_same_episode_and_different_seeds_differ(task):
    def episode(seed):
        env = make(task, "high", seed=seed, time_limit=0.15)
        out = [env.reset().observation]
        rewards = []
        for a in random_actions(env, 3):
            ts = env.step(a)
            out.append(ts.observation)
            rewards.append(ts.reward)
        env.close()
        return out, rewards

    obs_a, rew_a = episode(7)
    obs_b, rew_b = episode(7)
    obs_c, _ = episode(8)
    assert rew_a == rew_b
    for a, b in zip(obs_a, obs_b):
        for name in a:
            np.testing.assert_array_equal(a[name], b[name])
    differs = [name for name in obs_a[0] if not np.array_equal(obs_a[0][name], obs_c[0][name])]
    assert {"roll_pitch", "body_velocity", "screw_speed"} <= set(differs)


def test_reset_randomizes_the_water_and_the_initial_state():
    env = make("hold_attitude", seed=3)
    states, currents = [], []
    for _ in range(3):
        env.reset()
        states.append((env.physics.depth(), *env.physics.euler()))
        currents.append(env.physics.water.current.velocity)
    assert len(set(states)) == 3 and len(set(currents)) == 3
    for v in currents:
        assert 0.0 <= math.hypot(v[0], v[1]) <= 0.3 and v[2] == 0.0
    env.close()


# -----------------------------------------------------------------------------------
# The same force path as the CLI runs
# -----------------------------------------------------------------------------------
def _state(model, data):
    spec = mujoco.mjtState.mjSTATE_INTEGRATION
    out = np.empty(mujoco.mj_stateSize(model, spec))
    mujoco.mj_getState(model, data, out, spec)
    return out


@pytest.mark.parametrize("mode", MODES)
@pytest.mark.parametrize("native", [None, False], ids=["default-hook", "python-hook"])
def test_same_trajectory_as_a_simulator_mj_step_loop(mode, native):
    """The env's physics and an ``auv_mj.Simulator`` stepped with ``mj_step`` from the
    same state with the same controls stay bitwise identical (current on), with the
    default (compiled when available) and with the Python hydro hook."""
    env = make("hold_attitude", mode, seed=3, time_limit=1.0, native=native)
    env.reset()
    ph = env.physics
    assert ph.water.current.velocity != (0.0, 0.0, 0.0)
    sim = Simulator(ph.params, environment=ph.water)
    if native is False:
        sim.hydro.use_native(False)
        assert not ph.hook.native
    assert type(sim.hydro) is type(ph.hook) is HydroHook
    assert sim.hydro.native == ph.hook.native
    spec = mujoco.mjtState.mjSTATE_INTEGRATION
    mujoco.mj_setState(sim.model, sim.data, _state(ph.model.ptr, ph.data.ptr), spec)
    mujoco.mj_forward(sim.model, sim.data)
    servo = WristServo(sim)  # the CLI-side servo, fed the drive's references
    n_sub = round(env.control_timestep() / ph.timestep())
    for action in random_actions(env, 6, seed=11):
        env.step(action)
        for _ in range(n_sub):
            if mode == "high":
                theta, rate = env.task.drive.reference(sim.time)
                servo.apply(theta, rate)
                sim.data.ctrl[sim.screw_motor_id] = ph.screw_command()
            else:
                sim.data.ctrl[:] = ph.data.ptr.ctrl
            sim.step()
        for name in ("qpos", "qvel", "act"):
            np.testing.assert_array_equal(getattr(sim.data, name), getattr(ph.data.ptr, name))
        assert sim.time == ph.data.ptr.time
    assert ph.hydro_terms()["screw_thrust"] != 0.0
    sim.close()
    env.close()


def test_hooks_registered_tracked_and_released():
    env = make("cancel_roll")
    ph = env.physics
    model = ph.model.ptr
    assert hooks.registered(model) == (ph.hook,)
    assert isinstance(ph.hook, HydroHook)
    env.reset()
    first = ph.hook
    env.reset()
    assert hooks.registered(model) == (ph.hook,) and ph.hook is not first  # new current
    env.step(np.zeros(3))
    # A full copy has its own model and hook; a shared copy keeps the model's hook
    # registered until the last physics using it is freed.
    full = ph.copy()
    shared = ph.copy(share_model=True)
    assert hooks.registered(full.model.ptr) and full.model.ptr is not model
    assert shared.model.ptr is model
    full.step(5)
    shared.step(5)
    np.testing.assert_array_equal(full.data.ptr.qpos, shared.data.ptr.qpos)
    hook = ph.hook
    env.close()
    assert hooks.registered(model) == (hook,)  # the shared copy still uses it
    shared.step(1)
    shared.free()
    assert hooks.registered(model) == ()
    full_model = full.model.ptr
    del full
    gc.collect()
    assert hooks.registered(full_model) == ()


def test_garbage_collection_releases_the_hooks():
    env = make("hold_attitude")
    model = env.physics.model.ptr
    assert hooks.registered(model)
    del env
    gc.collect()
    assert hooks.registered(model) == ()


# -----------------------------------------------------------------------------------
# Actions and task mechanics
# -----------------------------------------------------------------------------------
def test_high_level_action_points_the_thrust():
    env = make("hold_attitude", "high", seed=0, time_limit=2.0)
    env.reset()
    for _ in range(30):  # 1.5 s at delta_r = 15 deg, delta_d = -9 deg, no spin
        env.step(np.array([0.5, -0.3, 0.0, 0.5]))
    dr, dd, _ = env.physics.thrust_angles()
    assert math.degrees(dr) == pytest.approx(15.0, abs=1.0)
    assert math.degrees(dd) == pytest.approx(-9.0, abs=1.0)
    assert env.physics.screw_command() == pytest.approx(0.5 * 1500 * 2 * math.pi / 60)
    env.close()


def test_low_level_action_writes_the_voltages_and_clips():
    env = make("hold_attitude", "low")
    env.reset()
    env.step(np.array([0.5, -0.25, 2.0, -1.0]))
    np.testing.assert_allclose(env.physics.motor_voltages(), [12.0, -6.0, 24.0])
    assert env.physics.screw_command() == pytest.approx(-1500 * 2 * math.pi / 60)
    with pytest.raises(ValueError, match="shape"):
        env.step(np.zeros(3))
    with pytest.raises(ValueError, match="non-finite"):
        env.step(np.array([0.0, np.nan, 0.0, 0.0]))
    env.close()


def test_cancel_roll_changes_the_screw_speed_and_the_screw_follows():
    env = make("cancel_roll", seed=2, time_limit=2.0, segment=(0.3, 0.5), ramp=0.1)
    ts = env.reset()
    commands, speeds = [], []
    while not ts.last():
        ts = env.step(np.zeros(3))
        commands.append(ts.observation["screw_command"][0])
        speeds.append(ts.observation["screw_speed"][0])
    assert len(set(np.round(commands, 6))) >= 4
    lo, hi = 0.3 * 157.08, 157.08
    assert all(lo - 1e-6 <= c <= hi + 1e-6 for c in commands)
    assert np.corrcoef(commands[2:], speeds[2:])[0, 1] > 0.8
    env.close()


@pytest.mark.parametrize("end_at_goal", [False, True])
def test_track_waypoints_advances_and_pays_for_progress(end_at_goal):
    env = make("track_waypoints", seed=4, time_limit=2.0, n_waypoints=2,
               end_at_goal=end_at_goal)
    env.reset()
    task, ph = env.task, env.physics
    assert task.waypoints.shape == (2, 3)
    legs = np.linalg.norm(np.diff(np.vstack([np.zeros(3), task.waypoints])[:, :2], axis=0), axis=1)
    assert np.all((legs >= 6.0) & (legs <= 12.0))
    ts = env.step(np.zeros(4))
    assert task.index == 0 and 0.0 < ts.reward < 0.5
    for k in range(2):
        ph.set_hull_state(task.waypoints[k], 0.0, 0.0, 0.0)
        before = task.get_reward(ph)
        ts = env.step(np.zeros(4))
        assert task.index == k + 1
        assert ts.reward >= before and ts.reward >= (k + 1) / 2  # no drop on arrival
        np.testing.assert_array_equal(ts.observation["waypoints_left"], [(1 - k) / 2])
    assert ts.reward == 1.0 and task.fault is None
    if end_at_goal:
        assert ts.last() and ts.discount == 0.0
    else:
        assert not ts.last()
        assert env.step(np.zeros(4)).reward == 1.0
    env.close()


def test_a_wrist_driven_out_of_its_workspace_ends_the_episode():
    env = make("hold_attitude", "low", time_limit=5.0)
    ts = env.reset()
    steps = 0
    while not ts.last():
        ts = env.step(np.array([1.0, -1.0, 0.0, 0.5]))
        steps += 1
    assert ts.discount == 0.0 and "workspace" in env.task.fault
    assert steps < 100
    env.close()


def test_a_physics_divergence_ends_the_episode(monkeypatch):
    env = make("hold_attitude", time_limit=1.0)
    env.reset()

    def diverge(nstep=1):
        raise control.PhysicsError("mjWARN_BADQACC")

    monkeypatch.setattr(env.physics, "step", diverge)
    with pytest.warns(RuntimeWarning, match="diverged"):
        ts = env.step(np.zeros(4))
    assert ts.last() and ts.reward == 0.0 and ts.discount == 0.0
    assert env.task.fault.startswith("physics error")
    assert env.reset().first()
    env.physics_errors = "raise"
    with pytest.raises(control.PhysicsError):
        env.step(np.zeros(4))
    monkeypatch.undo()
    env.close()


def test_the_tasks_scalar_helpers_are_numpys_and_dm_controls_to_the_bit():
    """The tasks' per-step arithmetic skips the arrays but not the results: the reward
    helper is ``rewards.tolerance`` (Gaussian), the norm ``np.linalg.norm`` and the
    rate check's maximum ``np.abs(x).max()`` (NaN included), bit for bit."""
    from dm_control.utils import rewards

    rng = np.random.default_rng(0)
    xs = np.concatenate([rng.normal(0.0, 0.2, 4000), rng.uniform(-20.0, 20.0, 4000),
                         [0.0, -0.0, 0.1, -0.1, 2.0, math.nextafter(0.1, 1.0),
                          math.inf, -math.inf, math.nan]])
    for lo, hi, margin in ((-0.1, 0.1, 1.0), (-math.radians(5), math.radians(5),
                                              math.radians(30)), (0.0, 2.0, 10.0),
                           (-0.05, 0.05, 0.5)):
        for x in xs.tolist():
            want = float(rewards.tolerance(x, bounds=(lo, hi), margin=margin))
            got = task_module._tolerance(x, lo, hi, margin)
            assert np.array_equal(want, got, equal_nan=True), (x, lo, hi, margin)
    for v in rng.normal(0.0, 10.0, (2000, 3)):
        assert task_module._norm(v) == float(np.linalg.norm(v))
        assert task_module._absmax(v.tolist()) == float(np.abs(v).max())
    assert math.isnan(task_module._absmax([1.0, math.nan, 30.0]))


@pytest.mark.parametrize("fidelity", ["full", "fast"])
def test_the_loop_closures_are_the_first_constraint_rows(fidelity):
    """check_fault reads the loop closures' violation from MuJoCo's first ``ne`` rows:
    they are all the equality rows."""
    env = make("hold_attitude", "low", time_limit=1.0, fidelity=fidelity)
    env.reset()
    for action in random_actions(env, 5):
        env.step(action)
        d = env.physics.data.ptr
        rows = np.flatnonzero(d.efc_type[: d.nefc] == mujoco.mjtConstraint.mjCNSTR_EQUALITY)
        assert d.ne > 0 and np.array_equal(rows, np.arange(d.ne))
    env.close()


# -----------------------------------------------------------------------------------
# Gymnasium
# -----------------------------------------------------------------------------------
def _gym():
    gymnasium = pytest.importorskip(
        "gymnasium", reason="gymnasium not installed (the optional `gym` extra)"
    )
    from auv_mj.envs import gym_env

    return gymnasium, gym_env


def test_gym_entry_point_is_declared():
    _, gym_env = _gym()
    pyproject = tomllib.loads((Path(__file__).parents[1] / "pyproject.toml").read_text())
    target = pyproject["project"]["entry-points"]["gymnasium.envs"]["__root__"]
    module, func = target.split(":")
    assert module == gym_env.__name__ and getattr(gym_env, func) is gym_env.register_envs
    assert "gymnasium" in " ".join(pyproject["project"]["optional-dependencies"]["gym"])


@pytest.mark.parametrize("mode", MODES)
@pytest.mark.parametrize("gym_id", ["auv_mj/HoldAttitude-v0", "auv_mj/TrackWaypoints-v0",
                                    "auv_mj/CancelRoll-v0"])
def test_gym_check_env(gym_id, mode):
    gymnasium, gym_env = _gym()
    from gymnasium.utils.env_checker import check_env

    assert set(gym_env.GYM_IDS) >= {gym_id}
    env = gymnasium.make(gym_id, action_mode=mode, time_limit=SHORT)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env.unwrapped)
    unexpected = [str(w.message) for w in caught if "infinity" not in str(w.message)]
    assert not unexpected
    dm = env.unwrapped.dm_env
    assert env.action_space.shape == dm.action_spec().shape
    assert env.observation_space.shape == (sum(s.shape[0] for s in dm.observation_spec().values()),)
    env.close()


def test_gym_make_in_a_fresh_process_with_the_module_prefix():
    """``gymnasium.make("auv_mj.envs.gym_env:<id>")`` needs no import of auv_mj."""
    _gym()
    code = (
        "import gymnasium, sys\n"
        "env = gymnasium.make('auv_mj.envs.gym_env:auv_mj/CancelRoll-v0', time_limit=0.1)\n"
        "obs, info = env.reset(seed=0)\n"
        "assert obs.shape == env.observation_space.shape\n"
        "env.close()\n"
    )
    subprocess.run([sys.executable, "-c", code], check=True, timeout=120)


def test_gym_rollout_determinism_and_truncation():
    gymnasium, _ = _gym()
    env_a = gymnasium.make("auv_mj.envs.gym_env:auv_mj/HoldAttitude-v0", time_limit=0.15)
    env_b = gymnasium.make("auv_mj/HoldAttitude-v0", time_limit=0.15)
    obs_a, _ = env_a.reset(seed=5)
    obs_b, _ = env_b.reset(seed=5)
    np.testing.assert_array_equal(obs_a, obs_b)
    env_a.action_space.seed(0)
    for k in range(3):
        action = env_a.action_space.sample()
        out_a, out_b = env_a.step(action), env_b.step(action)
        np.testing.assert_array_equal(out_a[0], out_b[0])
        assert out_a[1:4] == out_b[1:4]
        assert 0.0 <= out_a[1] <= 1.0
        assert set(out_a[4]["reward_terms"]) == {"depth", "heading", "roll"}
    assert out_a[3] is True and out_a[2] is False  # truncated at the time limit
    slices = env_a.unwrapped.observation_slices
    assert list(slices)[-2:] == ["depth_error", "heading_error"]
    env_a.close()
    env_b.close()


def test_gym_render_rgb_array():
    gymnasium, _ = _gym()
    env = gymnasium.make("auv_mj/CancelRoll-v0", render_mode="rgb_array", render_size=(48, 64))
    env.reset(seed=0)
    try:
        frame = env.render()
    except Exception as exc:  # no OpenGL backend on this machine
        env.close()
        pytest.skip(f"no OpenGL rendering here: {exc}")
    assert frame.shape == (48, 64, 3) and frame.dtype == np.uint8 and frame.any()
    env.close()


def test_the_chase_camera_frames_the_lit_vehicle_in_its_water():
    """The model carries its own lights and a hull-tracking camera, and the scene of
    auv_mj.model.scene, so a dm_control render shows the vehicle lit in its water
    (before the lights: a black frame; before the scene: the vehicle on black).
    Measured on a 96 x 128 frame: the vehicle 19 % of it, mean brightness 150/255;
    the rest (water and seabed) mean RGB about (55, 85, 85)."""
    env = envs.load("hold_attitude", task_kwargs={"random": 0})
    try:
        env.reset()
        try:
            img = env.physics.render(96, 128, camera_id="chase")
        except Exception as exc:  # no OpenGL backend on this machine
            pytest.skip(f"no OpenGL rendering here: {exc}")
        seg = env.physics.render(96, 128, camera_id="chase", segmentation=True)
        m = env.physics.model
        geom = seg[..., 1] == int(mujoco.mjtObj.mjOBJ_GEOM)
        ids = np.where(geom, seg[..., 0], 0)
        vehicle = geom & (m.geom_bodyid[ids] != 0)  # geoms of the world body: the seabed
        share = float(vehicle.mean())
        hull = img[vehicle].astype(float).max(axis=1).mean()
        r, g, b = img[~vehicle].reshape(-1, 3).astype(float).mean(axis=0)
        print(f"\nchase camera: vehicle {share:.3f} of the frame, its brightness"
              f" {hull:.0f}; the water and seabed mean RGB ({r:.0f}, {g:.0f}, {b:.0f})")
        assert 0.01 < share < 0.5 and hull > 60
        assert (r + g + b) / 3 > 30  # not black
        assert g > r and b > r  # the water's blue-green (haze 0.05 0.25 0.35)
    finally:
        env.close()


def test_observation_noise_is_seeded_white_noise_on_the_navigation_readings():
    """``observation_noise``: the same episode (same seed, same actions) seen through a
    DVL, gyros and an AHRS. The physics does not change (the wrist angles, read
    exactly, are bit-identical); the noisy readings differ from the true ones by the
    stated deviations (25 steps x 3 axes = 75 samples each: 25 % is about 3 standard
    errors of a standard deviation) and are reproduced by the seed."""
    from auv_mj.control.sensors import SensorNoise

    noise = SensorNoise(attitude_deg=0.5, rate_deg_s=1.0, velocity_m_s=0.05)

    def episode(noisy, seed=3):
        env = make("hold_attitude", "high", seed=seed, time_limit=1.0,
                   observation_noise=noise if noisy else None)
        out = [env.reset().observation]
        out += [env.step(a).observation for a in random_actions(env, 25)]
        env.close()
        return out

    clean, noisy, again = episode(False), episode(True), episode(True)
    for c, n, a in zip(clean, noisy, again):
        np.testing.assert_array_equal(c["wrist_angles"], n["wrist_angles"])
        for name in n:
            np.testing.assert_array_equal(n[name], a[name])
    dv = np.array([n["body_velocity"] - c["body_velocity"] for c, n in zip(clean, noisy)])
    dr = np.array([n["roll_pitch"] - c["roll_pitch"] for c, n in zip(clean, noisy)])
    assert np.std(dv[:, :3]) == pytest.approx(0.05, rel=0.25)
    assert np.std(dv[:, 3:]) == pytest.approx(math.radians(1.0), rel=0.25)
    assert np.std(dr) == pytest.approx(math.radians(0.5), rel=0.25)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_constant_full_high_level_actions_stay_in_the_workspace(seed):
    """issue 16 item 8: constant +1 thrust pan, tilt and spin faulted every episode
    ("wrist tilt 50-55 deg beyond its workspace") within 1.3 s. By construction the
    references are IK solutions of saturated orientations approached within a rate
    the servo can track; the platform must stay within the fault bound."""
    env = envs.load("hold_attitude", task_kwargs={"random": seed, "action_mode": "high",
                                                  "time_limit": 4.0})
    try:
        ts = env.reset()
        action = np.ones(env.action_spec().shape)
        action[-1] = 0.5  # a moderate screw: the fault under test is the wrist's
        while not ts.last():
            ts = env.step(action)
        assert env.task.fault is None
        assert ts.discount == 1.0  # ended by the time limit
    finally:
        env.close()


def test_gym_info_carries_the_fault():
    gymnasium = pytest.importorskip("gymnasium")
    import auv_mj.envs.gym_env  # noqa: F401

    env = gymnasium.make("auv_mj/HoldAttitude-v0", action_mode="low", time_limit=3.0)
    try:
        _, info = env.reset(seed=0)
        assert info["fault"] is None
        terminated = False
        for _ in range(60):  # full voltage on one motor back-drives the wrist
            _, _, terminated, truncated, info = env.step(np.array([1.0, -1.0, 1.0, 0.0]))
            if terminated or truncated:
                break
        assert terminated and isinstance(info["fault"], str) and info["fault"]
    finally:
        env.close()


def test_screw_full_reverse_does_not_back_drive_the_wrist():
    """issue 16 item 8: full reverse from forward flight back-drove a wrist joint at
    27 rad/s within a second: as the duct's axial flow passed through zero the fin
    counter-torque diverged (-2523 N m at u = 0.1 m/s). The fin torque is now bounded
    by the torque the swirl carries (docs/fidelity.md section 2)."""
    env = envs.load("hold_attitude", task_kwargs={"random": 0, "action_mode": "high",
                                                  "time_limit": 3.0})
    try:
        ts = env.reset()
        while not ts.last():
            ts = env.step(np.array([0.0, 0.0, 0.0, -1.0]))
        assert env.task.fault is None
        assert env.physics.screw_speed() < -100.0  # the screw did reverse (rad/s)
    finally:
        env.close()
