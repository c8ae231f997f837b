"""Run a random and a scripted policy on every auv_mj.envs task; print episode returns.

Usage::

    python examples/run_policies.py [--episodes 2] [--time-limit S] [--tasks ...]

The random policy draws uniform actions in [-1, 1] each step, in both action modes.
The scripted policies use the high-level actions ([delta_r, delta_d, duct spin rate,
screw speed], normalised; ``auv_mj.envs.actuation``) and three decoupled loops:

* roll: spin the duct (+ spin rate rolls the hull to port, so spin = k (roll + p));
* pitch: tilt the thrust (+ delta_d lifts the stern and pitches the nose down);
* heading: pan the thrust (+ delta_r pushes the stern to port, so the heading
  decreases).

``hold_attitude`` flies a pitch set-point proportional to the depth error and pans on
the heading error; ``track_waypoints`` steers at the current waypoint's bearing and
elevation; ``cancel_roll`` keeps the thrust level and works the spin. The gains were
tuned by hand on a few seeds.
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np

from auv_mj import envs

DEG = math.pi / 180.0


def _clip(x: float, limit: float = 1.0) -> float:
    return float(np.clip(x, -limit, limit))


def roll_loop(obs) -> float:
    """Duct spin rate command from the roll (rad) and roll rate p (rad/s)."""
    return _clip(4.0 * obs["roll_pitch"][0] + 1.0 * obs["body_velocity"][3])


def pitch_loop(obs, pitch_ref: float) -> float:
    """Thrust tilt command holding the pitch at ``pitch_ref`` (rad); q > 0 is nose down."""
    pitch, q = obs["roll_pitch"][1], obs["body_velocity"][4]
    return _clip(2.0 * (pitch - pitch_ref) - 1.0 * q, 0.5)


def scripted_hold_attitude(obs) -> np.ndarray:
    pitch_ref = _clip(0.5 * obs["depth_error"][0], 15 * DEG)  # too deep: nose up
    pan = _clip(1.0 * obs["heading_error"][0] + 1.0 * obs["body_velocity"][5], 0.5)
    return np.array([pan, pitch_loop(obs, pitch_ref), roll_loop(obs), 0.5])


def scripted_track_waypoints(obs) -> np.ndarray:
    w = obs["waypoint"]  # hull frame (m)
    pitch = obs["roll_pitch"][1]
    up = -math.sin(pitch) * w[0] + math.cos(pitch) * w[2]  # ~ world vertical
    pitch_ref = _clip(math.atan2(up, max(math.hypot(w[0], w[1]), 1.0)), 20 * DEG)
    pan = _clip(-1.0 * math.atan2(w[1], w[0]) + 0.3 * obs["body_velocity"][5])
    return np.array([pan, pitch_loop(obs, pitch_ref), roll_loop(obs), 0.6])


def scripted_cancel_roll(obs) -> np.ndarray:
    return np.array([0.0, pitch_loop(obs, 0.0), roll_loop(obs)])


SCRIPTED = {
    "hold_attitude": scripted_hold_attitude,
    "track_waypoints": scripted_track_waypoints,
    "cancel_roll": scripted_cancel_roll,
}


def run_episode(task: str, mode: str, policy, seed: int, time_limit: float | None):
    kwargs = {"random": seed, "action_mode": mode}
    if time_limit is not None:
        kwargs["time_limit"] = time_limit
    env = envs.load(task, kwargs)
    ts = env.reset()
    total, steps = 0.0, 0
    while not ts.last():
        ts = env.step(policy(ts.observation))
        total += ts.reward
        steps += 1
    end = env.task.fault or "time limit"
    if isinstance(env.task, envs.TrackWaypoints):
        end += f", {env.task.index}/{env.task.n_waypoints} waypoints"
    sim_time = float(env.physics.data.ptr.time)
    env.close()
    return total, steps, sim_time, end


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--episodes", type=int, default=2)
    ap.add_argument("--time-limit", type=float, default=None,
                    help="episode length in s (each task's default if omitted)")
    ap.add_argument("--tasks", nargs="*", default=list(envs.ALL_TASKS))
    args = ap.parse_args()

    print(f"{'task':16s} {'policy':8s} {'mode':4s} {'seed':>4s} {'return':>8s} "
          f"{'steps':>5s} {'sim s':>6s} {'wall s':>6s}  end")
    for task in args.tasks:
        rng = np.random.RandomState(0)
        n = 3 if task == "cancel_roll" else 4

        def random_policy(obs, n=n, rng=rng):
            return rng.uniform(-1.0, 1.0, n)

        runs = [("random", "high", random_policy), ("random", "low", random_policy),
                ("scripted", "high", SCRIPTED[task])]
        for name, mode, policy in runs:
            for seed in range(args.episodes):
                start = time.perf_counter()
                total, steps, sim_time, end = run_episode(task, mode, policy, seed,
                                                          args.time_limit)
                wall = time.perf_counter() - start
                print(f"{task:16s} {name:8s} {mode:4s} {seed:4d} {total:8.2f} {steps:5d} "
                      f"{sim_time:6.2f} {wall:6.1f}  {end}", flush=True)


if __name__ == "__main__":
    main()
