"""Batched rollouts (auv_mj.run.batch, auv_mj.envs.batch, Gymnasium's vectorization of
the registered ids): the same results as one at a time, in order."""

from __future__ import annotations

import sys

import numpy as np
import pytest

from auv_mj.run.batch import BatchRunner
from auv_mj.run.loader import load_scenario
from auv_mj.run.loop import simulate


@pytest.fixture(scope="module")
def batch():
    with BatchRunner(workers=2) as runner:
        yield runner


def test_a_batch_of_scenarios_gives_each_run_exactly_as_alone(batch):
    runs = [load_scenario("scenarios/smoke.toml", duration=0.2),
            load_scenario("scenarios/turn.toml", duration=0.2),
            load_scenario("scenarios/smoke.toml", duration=0.1)]
    got = batch.simulate(runs)
    for scenario, result in zip(runs, got):
        alone = simulate(scenario)
        assert result.columns == alone.columns
        assert np.array_equal(result.data, alone.data)  # same arithmetic, in a worker
    assert got[2].data.shape[0] < got[0].data.shape[0]  # in order, not shuffled


def test_a_failing_run_is_returned_in_its_place_when_asked(batch):
    good = load_scenario("scenarios/smoke.toml", duration=0.05)
    bad = load_scenario("scenarios/smoke.toml", duration=0.05)
    object.__setattr__(bad, "controller", None)  # breaks the loop inside the worker
    out = batch.simulate([good, bad], errors="return")
    assert isinstance(out[1], BaseException) and not isinstance(out[0], BaseException)
    with pytest.raises(Exception):
        batch.simulate([bad])


@pytest.mark.parametrize("backend, mode", [("threads", "high"), ("threads", "low"),
                                           ("processes", "high")])
def test_batch_environment_matches_environments_stepped_alone(backend, mode):
    from auv_mj import envs
    from auv_mj.envs.batch import BatchEnvironment

    n, steps = 3, 4
    kw = {"action_mode": mode}
    rng = np.random.default_rng(3)
    with BatchEnvironment("hold_attitude", n, seeds=[5, 6, 7], task_kwargs=kw,
                          workers=2, backend=backend) as batch:
        assert batch.backend == backend
        spec, _ = batch.specs()
        actions = rng.uniform(-0.5, 0.5, (steps, n, spec.shape[0]))
        first = batch.reset()
        last = [batch.step(a) for a in actions][-1]
    for i, seed in enumerate([5, 6, 7]):
        env = envs.load("hold_attitude", task_kwargs=dict(kw, random=seed))
        try:
            ts = env.reset()
            for key, value in ts.observation.items():
                assert np.array_equal(first[i].observation[key], value)
            for a in actions[:, i]:
                ts = env.step(a)
            for key, value in ts.observation.items():
                assert np.array_equal(last[i].observation[key], value)
            assert last[i].reward == ts.reward
        finally:
            env.close()


def test_threads_are_the_default_where_the_physics_runs_compiled():
    from auv_mj.envs.batch import default_backend
    from auv_mj.plant import native

    if native.unavailable_reason() is not None:
        pytest.skip(f"no compiled library here: {native.unavailable_reason()}")
    assert default_backend({"action_mode": "high"}) == "threads"
    assert default_backend({"compiled": False}) == "processes"  # holds the GIL


def test_an_environments_compiled_substeps_release_the_gil():
    """While one thread is inside the compiled substeps of a long control step, another
    thread keeps running Python: its longest pause is far shorter than the call. With
    the GIL held (ctypes.PyDLL) the other thread would stall for the whole call."""
    import threading
    import time

    from auv_mj import envs
    from auv_mj.plant import native

    if native.unavailable_reason() is not None:
        pytest.skip(f"no compiled library here: {native.unavailable_reason()}")
    # one agent step of 5 s: 5000 compiled substeps of the fast model, 50-250 ms
    env = envs.load("hold_attitude", task_kwargs={"action_mode": "high", "fidelity": "fast",
                                                  "compiled": True},
                    environment_kwargs={"control_timestep": 5.0})
    try:
        env.reset()
        env.step(np.zeros(env.action_spec().shape))  # binds and warms the library
        inside = []

        def step():
            t0 = time.perf_counter()
            env.step(np.zeros(env.action_spec().shape))
            inside.append(time.perf_counter() - t0)

        worker = threading.Thread(target=step)
        gaps, last = [], time.perf_counter()
        old = sys.getswitchinterval()
        sys.setswitchinterval(1e-4)  # the holder is asked to hand over every 0.1 ms
        try:
            worker.start()
            while worker.is_alive():
                now = time.perf_counter()
                gaps.append(now - last)
                last = now
        finally:
            sys.setswitchinterval(old)
        worker.join()
    finally:
        env.close()
    # A thread holding the GIL inside a foreign call never hands it over: the loop here
    # would pause for the whole call. Released, its pauses are the scheduler's
    # (a few ms even on a loaded 2-core machine), far under half the call.
    assert inside[0] > 0.02
    assert max(gaps) < 0.5 * inside[0], (max(gaps), inside[0])


def test_gymnasium_async_vectorization_of_a_registered_id():
    gymnasium = pytest.importorskip("gymnasium")
    import auv_mj.envs.gym_env  # noqa: F401  (registers the ids)

    vec = gymnasium.make_vec("auv_mj/HoldAttitude-v0", num_envs=2,
                             vectorization_mode="async")
    try:
        first, _ = vec.reset(seed=11)  # env i is seeded 11 + i
        assert first.shape[0] == 2 and np.all(np.isfinite(first))
        for _ in range(3):
            obs, reward, term, trunc, info = vec.step(vec.action_space.sample() * 0.2)
        assert reward.shape == (2,) and np.all(np.isfinite(obs))
    finally:
        vec.close()
    for i in range(2):
        single = gymnasium.make("auv_mj/HoldAttitude-v0")
        try:
            alone, _ = single.reset(seed=11 + i)
            assert np.array_equal(first[i], alone)  # a worker's env is the env alone
        finally:
            single.close()
    assert not np.array_equal(first[0], first[1])  # differently seeded


@pytest.mark.parametrize("mode", ["high", "low"])
def test_gymnasium_vector_entry_point_is_the_sync_vectorization_to_the_bit(mode):
    """make_vec's default for the ids (the threaded AuvVectorEnv) against Gymnasium's
    own SyncVectorEnv of the same id: observations, rewards, flags and infos equal to
    the bit, through an episode's end and the next-step autoreset (time limit 0.3 s:
    the 6th agent step truncates, the 7th resets)."""
    gymnasium = pytest.importorskip("gymnasium")
    from auv_mj.envs.gym_env import AuvVectorEnv

    kw = {"action_mode": mode, "time_limit": 0.3}
    ours = gymnasium.make_vec("auv_mj/HoldAttitude-v0", num_envs=3, workers=2, **kw)
    sync = gymnasium.make_vec("auv_mj/HoldAttitude-v0", num_envs=3,
                              vectorization_mode="sync", **kw)
    try:
        assert isinstance(ours.unwrapped, AuvVectorEnv)
        assert ours.observation_space == sync.observation_space
        assert ours.action_space == sync.action_space
        a, _ = ours.reset(seed=21)
        b, _ = sync.reset(seed=21)
        assert np.array_equal(a, b) and not np.array_equal(a[0], a[1])
        rng = np.random.default_rng(4)
        truncs = []
        for _ in range(9):
            act = rng.uniform(-0.5, 0.5, ours.action_space.shape).astype(np.float32)
            got, want = ours.step(act), sync.step(act)
            for x, y in zip(got[:4], want[:4]):
                assert np.array_equal(x, y)
            assert np.array_equal(got[4]["time"], want[4]["time"])
            assert list(got[4]["fault"]) == list(want[4]["fault"])
            truncs.append(bool(got[3].any()))
        assert truncs[5] and not truncs[6]  # the episode ended, then reset
    finally:
        ours.close()
        sync.close()


def test_a_lost_environment_worker_is_one_clear_error_and_the_batch_refuses_after():
    import os
    import signal

    from auv_mj.envs.batch import BatchEnvironment, WorkerLost

    with BatchEnvironment("hold_attitude", 2, task_kwargs={"action_mode": "high"},
                          workers=2, backend="processes") as batch:
        spec, _ = batch.specs()
        batch.reset()
        procs = list(batch._procs)
        os.kill(batch._procs[1].pid, signal.SIGKILL)
        batch._procs[1].join(timeout=10)
        with pytest.raises(WorkerLost, match=r"worker 1 \(pid \d+\) ended, exit code -9:"
                                             r" environments 1\.\.1 of 2 are lost"):
            batch.step(np.zeros((2, spec.shape[0])))
        with pytest.raises(WorkerLost, match="make a new BatchEnvironment"):
            batch.reset()
    assert not any(p.is_alive() for p in procs)  # the other worker stopped at close


def test_an_environments_error_in_a_worker_is_raised_here_and_the_batch_goes_on():
    from auv_mj.envs.batch import BatchEnvironment

    with BatchEnvironment("hold_attitude", 2, task_kwargs={"action_mode": "high"},
                          workers=2, backend="processes") as batch:
        spec, _ = batch.specs()
        batch.reset()
        with pytest.raises(ValueError):  # dm_control's check of the action's shape
            batch.step(np.zeros((2, spec.shape[0] + 1)))
        steps = batch.step(np.zeros((2, spec.shape[0])))  # both workers still serve
        assert len(steps) == 2


@pytest.mark.parametrize("backend", ["threads", "processes"])
def test_a_misspelt_task_argument_fails_the_batch_at_once(backend):
    from auv_mj.envs.batch import BatchEnvironment

    with pytest.raises(TypeError, match="action_mod"):
        BatchEnvironment("hold_attitude", 2, task_kwargs={"action_mod": "high"},
                         workers=2, backend=backend)


def test_the_vector_rollouts_example_runs_and_counts_its_episodes(capsys):
    """examples/vector_rollouts.py, small: 2 environments, 0.1 s episodes (2 agent
    steps, then the autoreset step), 7 vector steps: each environment ends 2 episodes."""
    pytest.importorskip("gymnasium")
    import importlib.util
    from pathlib import Path

    path = Path(__file__).parents[1] / "examples" / "vector_rollouts.py"
    spec = importlib.util.spec_from_file_location("vector_rollouts", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    module.main(["--envs", "2", "--steps", "7", "--time-limit", "0.1", "--fidelity", "fast"])
    out = capsys.readouterr().out
    assert "14 agent steps" in out
    assert "4 episodes ended" in out
