"""Gymnasium wrapper of the :mod:`auv_mj.envs` tasks (optional extra ``gym``).

Ids (:data:`GYM_IDS`), one per task, version 0::

    auv_mj/HoldAttitude-v0    auv_mj/TrackWaypoints-v0    auv_mj/CancelRoll-v0

Importing this module registers them, and ``pyproject.toml`` declares
:func:`register_envs` under the ``gymnasium.envs`` entry point group, so::

    import gymnasium
    import auv_mj.envs.gym_env  # noqa: F401  (registers the ids)
    env = gymnasium.make("auv_mj/HoldAttitude-v0", action_mode="low")
    # or, without the import:
    env = gymnasium.make("auv_mj.envs.gym_env:auv_mj/HoldAttitude-v0")

(Gymnasium 1.x no longer loads entry-point plugins by itself; the ``module:id`` form
is its own way to import the registering module.)

Vectorized: ``gymnasium.make_vec(id, num_envs=8)`` gives :class:`AuvVectorEnv` (the
ids' ``vector_entry_point``): the environments in this process, stepped on a thread
pool whose threads run the compiled physics with the GIL released, with Gymnasium's
default next-step autoreset; the same results, to the bit, as
``vectorization_mode="sync"`` (``tests/test_batch.py``). ``vectorization_mode="async"``
(worker processes) works too.

Spaces. The action space is the task's normalised ``Box(-1, 1)`` (float32; the action
is converted to float64 for the physics). The observation space is a ``Box`` of the
task's observations flattened in their ``OrderedDict`` order (float64; the order and
slices are :attr:`AuvGymEnv.observation_slices`). Episodes end with ``terminated``
when the task ends them (discount 0, e.g. the last waypoint reached) and with
``truncated`` at the task's time limit. ``info`` has the reward's parts
(``reward_terms``), the simulation time (``time``, s) and the reason an episode ended
early (``fault``: the task's wrist fault or physics error; None otherwise).

Seeding: ``reset(seed=s)`` reseeds the task's random state from ``s``; ``reset()``
without a seed continues the current sequence.
"""

from __future__ import annotations

import math
from typing import Any

import gymnasium
import numpy as np
from gymnasium import spaces
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from auv_mj import envs
from auv_mj.envs.batch import ThreadShares

__all__ = ["GYM_IDS", "AuvGymEnv", "AuvVectorEnv", "register_envs"]

GYM_IDS = {
    "auv_mj/HoldAttitude-v0": "hold_attitude",
    "auv_mj/TrackWaypoints-v0": "track_waypoints",
    "auv_mj/CancelRoll-v0": "cancel_roll",
}
"""Gymnasium id -> :mod:`auv_mj.envs` task name."""


class AuvGymEnv(gymnasium.Env):
    """A Gymnasium ``Env`` around one :mod:`auv_mj.envs` dm_control environment.

    Args:
        task_name: one of :data:`auv_mj.envs.ALL_TASKS`.
        action_mode: ``"high"`` or ``"low"`` (:mod:`auv_mj.envs.actuation`).
        time_limit: episode length (s); the task's default if None.
        control_timestep: agent step (s); 0.05 if None.
        task_kwargs: further task arguments (not ``random``: seed with ``reset``).
        render_mode: None or ``"rgb_array"`` (needs an OpenGL backend).
        render_size: (height, width) of rendered frames (pixels).

    Version history:
        v0: initial version.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 20}

    def __init__(
        self,
        task_name: str = "hold_attitude",
        *,
        action_mode: str = "high",
        time_limit: float | None = None,
        control_timestep: float | None = None,
        task_kwargs: dict[str, Any] | None = None,
        render_mode: str | None = None,
        render_size: tuple[int, int] = (240, 320),
    ):
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode = {render_mode!r}: expected None or 'rgb_array'")
        kwargs = dict(task_kwargs or {})
        if "random" in kwargs:
            raise ValueError("task_kwargs: seed with reset(seed=...), not 'random'")
        kwargs["action_mode"] = action_mode
        if time_limit is not None:
            kwargs["time_limit"] = time_limit
        env_kwargs = {} if control_timestep is None else {"control_timestep": control_timestep}
        self.task_name = task_name
        self.render_mode = render_mode
        self.render_size = tuple(render_size)
        self._env = envs.load(task_name, kwargs, env_kwargs)
        self.metadata = dict(self.metadata, render_fps=round(1.0 / self._env.control_timestep()))
        a = self._env.action_spec()
        self.action_space = spaces.Box(
            low=np.asarray(np.broadcast_to(a.minimum, a.shape), dtype=np.float32),
            high=np.asarray(np.broadcast_to(a.maximum, a.shape), dtype=np.float32),
            dtype=np.float32,
        )
        self.observation_slices: dict[str, slice] = {}
        start = 0
        for name, spec in self._env.observation_spec().items():
            size = int(np.prod(spec.shape))
            self.observation_slices[name] = slice(start, start + size)
            start += size
        self.observation_space = spaces.Box(-np.inf, np.inf, shape=(start,), dtype=np.float64)

    @property
    def dm_env(self) -> envs.Environment:
        """The wrapped dm_control environment."""
        return self._env

    def _flatten(self, observation) -> np.ndarray:
        return np.concatenate([np.ravel(v) for v in observation.values()]).astype(np.float64)

    def _info(self) -> dict[str, Any]:
        physics = self._env.physics
        return {
            "reward_terms": self._env.task.reward_terms(physics),
            "time": float(physics.data.ptr.time),
            # why the episode ended early (a wrist fault, a physics error), or None
            "fault": self._env.task.fault,
        }

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        """Start an episode (``seed`` reseeds the task's random state)."""
        super().reset(seed=seed)
        if seed is not None:
            self._env.task._random = np.random.RandomState(seed)
        ts = self._env.reset()
        return self._flatten(ts.observation), self._info()

    def step(self, action):
        """One control step: (observation, reward, terminated, truncated, info)."""
        ts = self._env.step(np.asarray(action, dtype=np.float64))
        terminated = ts.last() and ts.discount == 0.0
        truncated = ts.last() and not terminated
        return (self._flatten(ts.observation), float(ts.reward), bool(terminated),
                bool(truncated), self._info())

    def render(self):
        """An RGB frame (H, W, 3, uint8) of a camera 4 m from the hull, looking at it
        from behind its port quarter, in ``"rgb_array"`` mode (None otherwise); the
        vehicle in its water (:mod:`auv_mj.model.scene`: seabed, haze, fog)."""
        if self.render_mode != "rgb_array":
            return None
        from dm_control.mujoco.engine import MovableCamera

        from auv_mj.model.scene import RENDER_FLAGS

        physics = self._env.physics
        h, w = self.render_size
        camera = MovableCamera(physics, h, w)
        heading = math.degrees(physics.heading())
        camera.set_pose(physics.position(), 4.0, heading + 135.0, -20.0)
        try:
            return camera.render(render_flag_overrides=dict(RENDER_FLAGS))
        finally:
            camera.scene.free()  # as dm_control's Physics.render does

    def close(self) -> None:
        """Free the physics and unregister its hooks."""
        self._env.close()


class AuvVectorEnv(VectorEnv):
    """``num_envs`` :class:`AuvGymEnv` environments of one task, stepped on threads.

    Each thread steps its share of the environments in turn; an environment's physics
    (the compiled substeps, or MuJoCo's ``mj_step`` for low-level actions) releases the
    GIL, so the shares' physics runs on every core at once, while the little Python of
    an agent step (the action's check, the observation, the reward, ``info``) takes
    turns. Autoreset is Gymnasium's ``NEXT_STEP``: the step after an episode ends resets
    that environment (reward 0, not terminated). ``reset(seed=s)`` seeds environment
    ``i`` with ``s + i``, as Gymnasium's own vector environments do.

    Args:
        num_envs: number of environments.
        task_name, **kwargs: as :class:`AuvGymEnv` (each environment gets the same).
        workers: threads (default: the cores, at most ``num_envs``).
    """

    metadata = {"render_modes": ["rgb_array"], "autoreset_mode": AutoresetMode.NEXT_STEP}

    def __init__(self, num_envs: int, task_name: str = "hold_attitude", *,
                 workers: int | None = None, **kwargs: Any):
        from auv_mj.run.batch import default_workers

        if num_envs < 1:
            raise ValueError(f"num_envs = {num_envs!r}: expected at least 1")
        self.num_envs = num_envs
        self.envs: list[AuvGymEnv] = []
        self._threads = None
        try:
            self.envs = [AuvGymEnv(task_name, **kwargs) for _ in range(num_envs)]
        except BaseException:
            self.close()
            raise
        first = self.envs[0]
        self.render_mode = first.render_mode
        self.metadata = dict(self.metadata, render_fps=first.metadata["render_fps"])
        self.single_action_space = first.action_space
        self.single_observation_space = first.observation_space
        self.action_space = batch_space(self.single_action_space, num_envs)
        self.observation_space = batch_space(self.single_observation_space, num_envs)
        self._threads = ThreadShares(num_envs, min(num_envs, workers or default_workers()),
                                     "auv_mj-gym")
        self._autoreset = np.zeros(num_envs, dtype=bool)
        self._obs = np.zeros(self.observation_space.shape, dtype=np.float64)

    def reset(self, *, seed: int | list[int | None] | None = None,
              options: dict[str, Any] | None = None):
        """Reset every environment (``options['reset_mask']``: only those marked)."""
        super().reset(seed=seed)
        n = self.num_envs
        seeds = ([None] * n if seed is None else
                 [seed + i for i in range(n)] if isinstance(seed, int) else list(seed))
        if len(seeds) != n:
            raise ValueError(f"{len(seeds)} seeds for num_envs = {n}")
        options = dict(options or {})
        mask = np.asarray(options.pop("reset_mask", np.ones(n, dtype=bool)), dtype=bool)
        if mask.shape != (n,):
            raise ValueError(f"options['reset_mask'] has shape {mask.shape}: expected ({n},)")
        results = self._threads.map(lambda i: self.envs[i].reset(seed=seeds[i], options=options)
                            if mask[i] else None)
        infos: dict[str, Any] = {}
        for i, r in enumerate(results):
            if r is not None:
                self._obs[i] = r[0]
                infos = self._add_info(infos, r[1], i)
        self._autoreset[mask] = False
        return self._obs.copy(), infos

    def step(self, actions):
        """One agent step of every environment: batched (observations, rewards,
        terminations, truncations, infos)."""
        actions = np.asarray(actions)
        if actions.shape != self.action_space.shape:
            raise ValueError(f"actions of shape {actions.shape}: expected"
                             f" {self.action_space.shape}")

        def one(i: int):
            if self._autoreset[i]:
                obs, info = self.envs[i].reset()
                return obs, 0.0, False, False, info
            return self.envs[i].step(actions[i])

        results = self._threads.map(one)
        rewards = np.zeros(self.num_envs, dtype=np.float64)
        terminated = np.zeros(self.num_envs, dtype=bool)
        truncated = np.zeros(self.num_envs, dtype=bool)
        infos: dict[str, Any] = {}
        for i, (obs, reward, term, trunc, info) in enumerate(results):
            self._obs[i], rewards[i], terminated[i], truncated[i] = obs, reward, term, trunc
            infos = self._add_info(infos, info, i)
        self._autoreset = terminated | truncated
        return self._obs.copy(), rewards, terminated, truncated, infos

    def render(self):
        """Each environment's frame (``"rgb_array"`` mode), as a tuple."""
        return tuple(env.render() for env in self.envs)

    def close_extras(self, **kwargs: Any) -> None:
        """Stop the threads and close every environment."""
        if self._threads is not None:
            self._threads.close()
            self._threads = None
        for env in self.envs:
            env.close()
        self.envs = []


def register_envs() -> None:
    """Register :data:`GYM_IDS` with Gymnasium (the ``gymnasium.envs`` entry point)."""
    for gym_id, task in GYM_IDS.items():
        if gym_id not in gymnasium.registry:
            gymnasium.register(
                id=gym_id,
                entry_point="auv_mj.envs.gym_env:AuvGymEnv",
                vector_entry_point="auv_mj.envs.gym_env:AuvVectorEnv",
                kwargs={"task_name": task},
                nondeterministic=False,
            )


register_envs()
