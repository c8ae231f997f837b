"""Collect rollouts from a vector of environments, as a learning loop would.

Usage::

    python examples/vector_rollouts.py [--envs 8] [--steps 200] [--task HoldAttitude]
                                       [--fidelity full|fast] [--workers N]

``gymnasium.make_vec`` of an ``auv_mj`` id gives :class:`auv_mj.envs.gym_env.AuvVectorEnv`:
the environments in this process, stepped on a thread per core (their compiled physics
releases the GIL), with Gymnasium's next-step autoreset. The loop below draws random
high-level actions, keeps the batch of transitions a learner would store, and prints
the throughput and the returns of the episodes that ended. Needs the ``gym`` extra
(``pip install -e ".[gym]"``).
"""

from __future__ import annotations

import argparse
import time

import gymnasium
import numpy as np

import auv_mj.envs.gym_env  # noqa: F401  (registers the auv_mj/... ids)


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--envs", type=int, default=8)
    ap.add_argument("--steps", type=int, default=200, help="vector steps")
    ap.add_argument("--task", default="HoldAttitude",
                    choices=["HoldAttitude", "TrackWaypoints", "CancelRoll"])
    ap.add_argument("--fidelity", default="full", choices=["full", "fast"])
    ap.add_argument("--workers", type=int, default=None, help="threads (default: cores)")
    ap.add_argument("--time-limit", type=float, default=10.0, help="episode length (s)")
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args(argv)

    vec = gymnasium.make_vec(f"auv_mj/{args.task}-v0", num_envs=args.envs,
                             workers=args.workers, time_limit=args.time_limit,
                             task_kwargs={"fidelity": args.fidelity})
    rng = np.random.default_rng(args.seed)
    try:
        obs, _ = vec.reset(seed=args.seed)
        dt = vec.unwrapped.envs[0].dm_env.control_timestep()  # s per agent step
        n_obs = obs.shape[1]
        # the buffer a learner would fill: (step, env, ...)
        observations = np.zeros((args.steps, args.envs, n_obs))
        rewards = np.zeros((args.steps, args.envs))
        returns, running = [], np.zeros(args.envs)
        t0 = time.perf_counter()
        for k in range(args.steps):
            action = rng.uniform(-0.5, 0.5, vec.action_space.shape).astype(np.float32)
            observations[k] = obs
            obs, reward, terminated, truncated, info = vec.step(action)
            rewards[k] = reward
            running += reward
            for i in np.flatnonzero(terminated | truncated):
                returns.append(running[i])
                running[i] = 0.0  # the next step resets environment i (reward 0)
        wall = time.perf_counter() - t0
    finally:
        vec.close()
    steps = args.steps * args.envs
    print(f"{args.envs} x auv_mj/{args.task}-v0 ({args.fidelity}): {steps} agent steps"
          f" in {wall:.2f} s, {steps / wall:.0f} agent steps/s"
          f" ({steps * dt / wall:.0f} s simulated per s)")
    if returns:
        print(f"{len(returns)} episodes ended; return mean {np.mean(returns):.2f},"
              f" min {np.min(returns):.2f}, max {np.max(returns):.2f}")
    else:
        print("no episode ended (raise --steps or lower --time-limit)")


if __name__ == "__main__":
    main()
