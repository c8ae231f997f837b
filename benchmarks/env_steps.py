"""Environment steps per second of every auv_mj.envs task, high- and low-level actions.

Each run builds the environment, resets it, and times ``--steps`` agent steps under
seeded uniform random actions scaled by ``--action-scale`` (1 = the full [-1, 1]);
an episode that ends (time limit, wrist fault) is reset, and the reset is not timed.
One agent step is ``control_timestep / timestep`` physics steps (50 at the defaults:
20 Hz agent, 1 kHz physics), each with the hydrodynamics hook and, for high-level
actions, the wrist servo; with the compiled hook (the default where it builds) the
high-level command's kinematics (orientation, tilt limit, IK, rate-limit bisection) and
the substeps with the servo run compiled (``auv_mj.run.compiled.ramp``), and what is
left in Python per agent step is the action's check, the observation, the reward, the
fault checks and dm_control's own step. Prints agent steps per second, physics steps
per second, milliseconds per agent step, the real-time factor (simulated s per wall s),
which hydro hook implementation ran (``native``: the compiled one, ``python``: the
reference), and, side by side in the same run, bare ``mj_step`` of the same model (its
hooks, no controller) per physics step, the ratio of the environment's cost per
physics step to it, and the time per agent step beyond that many bare steps
(``extra us``: the command, the servo, the read-outs and the Python around them).

``--fidelity fast`` loads the tasks with ``task_kwargs={"fidelity": "fast"}`` (the
homokinetic drive with implicitfast: docs/fidelity-fast.md); ``both`` runs each task
at both fidelities, one after the other in the same process.

With ``--repeats R`` each figure (the environment's and the bare step's) is the
fastest of R timings of ``--steps`` agent steps (the episode going on between them):
on a machine shared with other work, the least disturbed.

Usage: ``python benchmarks/env_steps.py [--steps 200] [--repeats 1] [--python-hook]
[--control-timestep 0.05] [--action-scale 0.5] [--fidelity full|fast|both]``.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from auv_mj import envs


def measure(task: str, mode: str, steps: int, *, native, control_timestep: float,
            action_scale: float, fidelity: str = "full", repeats: int = 1) -> dict:
    env = envs.load(
        task,
        {"random": 0, "action_mode": mode, "time_limit": 1e9, "native": native,
         "fidelity": fidelity},
        {"control_timestep": control_timestep},
    )
    spec = env.action_spec()
    rng = np.random.RandomState(0)
    actions = action_scale * rng.uniform(-1.0, 1.0, (repeats, steps, *spec.shape))
    ts = env.reset()
    resets = 0
    wall = float("inf")
    for chunk in actions:  # the episode goes on from one repeat to the next
        elapsed = 0.0
        for a in chunk:
            if ts.last():
                ts = env.reset()
                resets += 1
            start = time.perf_counter()
            ts = env.step(a)
            elapsed += time.perf_counter() - start
        wall = min(wall, elapsed)
    n_sub = round(env.control_timestep() / env.physics.timestep())
    # Side by side: bare mj_step of the same model with its hooks, no controller, from
    # the state reached (the environment's own simulator).
    sim = env.physics.sim
    bare = float("inf")
    for _ in range(repeats):
        start = time.perf_counter()
        sim.step(steps * n_sub)
        bare = min(bare, (time.perf_counter() - start) / (steps * n_sub))
    result = {
        "bare_us": 1e6 * bare,
        "ratio": (wall / (steps * n_sub)) / bare,
        "extra_us": 1e6 * (wall / steps - n_sub * bare),
        "steps_per_s": steps / wall,
        "physics_steps_per_s": steps * n_sub / wall,
        "ms_per_step": 1e3 * wall / steps,
        "realtime": steps * env.control_timestep() / wall,
        "hook": "native" if env.physics.hook.native else "python",
        "resets": resets,
    }
    env.close()
    return result


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=200)
    ap.add_argument("--control-timestep", type=float, default=0.05)
    ap.add_argument("--action-scale", type=float, default=0.5)
    ap.add_argument("--repeats", type=int, default=1,
                    help="time each figure this many times (--steps each) and keep the"
                         " fastest: the least disturbed on a shared machine")
    ap.add_argument("--python-hook", action="store_true",
                    help="force the Python reference hydro hook (default: compiled if available)")
    ap.add_argument("--tasks", nargs="*", default=list(envs.ALL_TASKS))
    ap.add_argument("--fidelity", choices=("full", "fast", "both"), default="full",
                    help="the model (docs/fidelity-fast.md); both: one after the other")
    args = ap.parse_args()
    fidelities = ("full", "fast") if args.fidelity == "both" else (args.fidelity,)
    native = False if args.python_hook else None

    print(f"control timestep {args.control_timestep} s, {args.steps} agent steps per run"
          f" (best of {args.repeats}), random actions x {args.action_scale}")
    print(f"{'task':16s} {'fid':4s} {'mode':4s} {'steps/s':>8s} {'phys/s':>8s} {'ms/step':>8s} "
          f"{'x real':>7s} {'hook':>6s} {'resets':>6s} {'bare us':>8s} {'ratio':>6s} "
          f"{'extra us':>8s}")
    for task in args.tasks:
        for fidelity in fidelities:
            for mode in envs.ACTION_MODES:
                r = measure(task, mode, args.steps, native=native,
                            control_timestep=args.control_timestep,
                            action_scale=args.action_scale, fidelity=fidelity,
                            repeats=args.repeats)
                print(f"{task:16s} {fidelity:4s} {mode:4s} {r['steps_per_s']:8.1f} "
                      f"{r['physics_steps_per_s']:8.0f} {r['ms_per_step']:8.2f} "
                      f"{r['realtime']:7.2f} {r['hook']:>6s} {r['resets']:6d} "
                      f"{r['bare_us']:8.1f} {r['ratio']:6.2f} {r['extra_us']:8.0f}",
                      flush=True)


if __name__ == "__main__":
    main()
