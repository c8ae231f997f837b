"""Batched rollouts on 1 and 2 (or more) workers, side by side in one run.

Three figures:

1. scenario runs: ``--runs`` runs of one bundled scenario for ``--duration`` s through
   :class:`auv_mj.run.batch.BatchRunner` (worker processes, started and warmed up
   outside the timing);
2. environment steps: :class:`auv_mj.envs.batch.BatchEnvironment` with ``--envs``
   environments of ``hold_attitude`` (high-level actions; 4 and 8 by default),
   ``--steps`` agent steps of seeded random actions, on each backend (``threads``: one
   process, the compiled substeps with the GIL released; ``processes``: a pipe round
   trip to every worker per agent step), and through Gymnasium's ``make_vec`` (the ids'
   threaded :class:`auv_mj.envs.gym_env.AuvVectorEnv`) where Gymnasium is installed;
3. side by side with 2, the machine's own ceiling: bare ``mj_step`` of the same
   environments' model (its compiled hooks, no controller, no Python between the
   steps), the same number of physics steps per agent step, on the same threads in the
   same lockstep. Two cores shared with other work rarely give two cores' worth of
   physics: the environments' speed-up is to be read against this one.

For each, the wall time per worker count and the speed-up over one worker. With
``--repeats k`` each figure is the best of k timings, the worker counts taken in turn
within each repeat so that a change of the machine's load falls on all of them.

``--paired R`` adds the most load-proof figure: the same environments built once on 1
and on 2 threads, then R rounds of ``--span`` agent steps on each in turn, back to back,
beside the same for bare ``mj_step``: the median (and quartiles) of the rounds' ratios.

Usage: ``python benchmarks/batch_scaling.py [--workers 1 2] [--runs 4]
[--duration 3] [--envs 4 8] [--steps 100] [--repeats 1] [--scenario survey_still]
[--backends threads processes] [--paired 15 --span 40]``.
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np

from auv_mj.base import paths
from auv_mj.envs.batch import BACKENDS, BatchEnvironment, ThreadShares
from auv_mj.run.batch import BatchRunner
from auv_mj.run.loader import load_scenario

TASK_KWARGS = {"action_mode": "high"}

try:  # the optional extra "gym"
    from auv_mj.envs import gym_env as gym_vector
except ImportError:
    gym_vector = None


def scenario_runs(workers: int, runs: list, warm) -> float:
    with BatchRunner(workers=workers) as batch:
        batch.simulate([warm] * workers)  # start and import in every worker
        t0 = time.perf_counter()
        batch.simulate(runs)
        return time.perf_counter() - t0


def env_steps(workers: int, n: int, steps: int, backend: str) -> float:
    rng = np.random.default_rng(0)
    with BatchEnvironment("hold_attitude", n, task_kwargs=TASK_KWARGS, workers=workers,
                          backend=backend) as batch:
        spec, _ = batch.specs()
        batch.reset()
        t0 = time.perf_counter()
        for _ in range(steps):
            batch.step(rng.uniform(-0.5, 0.5, (n, spec.shape[0])))
        return time.perf_counter() - t0


def gym_steps(workers: int, n: int, steps: int) -> float:
    import gymnasium

    vec = gymnasium.make_vec("auv_mj/HoldAttitude-v0", num_envs=n, workers=workers,
                             **TASK_KWARGS)
    try:
        rng = np.random.default_rng(0)
        vec.reset(seed=0)
        t0 = time.perf_counter()
        for _ in range(steps):
            vec.step(rng.uniform(-0.5, 0.5, vec.action_space.shape).astype(np.float32))
        return time.perf_counter() - t0
    finally:
        vec.close()


def _bare_rounds(batch: BatchEnvironment, rounds: int) -> float:
    """Wall time of ``rounds`` lockstep rounds of one agent step's physics (``n_sub``
    bare ``mj_step``\\ s, hooks in, no controller) of a threads batch's environments,
    on as many threads as the batch has workers."""
    envs = batch.environments
    sims = [e.physics.sim for e in envs]
    n_sub = round(envs[0].control_timestep() / envs[0].physics.timestep())
    threads = ThreadShares(len(sims), batch.workers, "bare")
    try:
        t0 = time.perf_counter()
        for _ in range(rounds):
            threads.map(lambda i: sims[i].step(n_sub))  # mj_step, the GIL released
        return time.perf_counter() - t0
    finally:
        threads.close()


def bare_steps(workers: int, n: int, steps: int) -> float:
    """``steps`` rounds of bare ``mj_step`` of ``n`` environments on ``workers`` threads."""
    with BatchEnvironment("hold_attitude", n, task_kwargs=TASK_KWARGS, workers=workers,
                          backend="threads") as batch:
        batch.reset()
        return _bare_rounds(batch, steps)


def paired(n: int, rounds: int, span: int) -> tuple[list[float], list[float]]:
    """Per round, (1-thread time / 2-thread time) of ``span`` agent steps of ``n``
    environments, and of the same physics as bare ``mj_step``\\ s, back to back."""
    rng = np.random.default_rng(0)
    one = BatchEnvironment("hold_attitude", n, task_kwargs=TASK_KWARGS, workers=1,
                           backend="threads")
    two = BatchEnvironment("hold_attitude", n, task_kwargs=TASK_KWARGS, workers=2,
                           backend="threads")
    try:
        spec, _ = one.specs()
        for b in (one, two):
            b.reset()

        def agent(b) -> float:
            t0 = time.perf_counter()
            for _ in range(span):
                b.step(rng.uniform(-0.5, 0.5, (n, spec.shape[0])))
            return time.perf_counter() - t0

        envs, bares = [], []
        for _ in range(rounds):
            envs.append(agent(one) / agent(two))
            bares.append(_bare_rounds(one, span) / _bare_rounds(two, span))
        return envs, bares
    finally:
        one.close()
        two.close()


def _timed(repeats: int, workers: list[int], run) -> dict[int, float]:
    """Best wall time of ``run(w)`` for every worker count, ``repeats`` rounds in turn."""
    out: dict[int, list[float]] = {w: [] for w in workers}
    for _ in range(max(1, repeats)):
        for w in workers:
            out[w].append(run(w))
    return {w: min(t) for w, t in out.items()}


def _table(title: str, unit: str, workers: list[int], walls: dict[int, float],
           amount: float) -> None:
    print(f"\n{title}")
    print(f"{'workers':>7s} {'wall s':>8s} {unit:>14s} {'speed-up':>8s}")
    for w in workers:
        print(f"{w:7d} {walls[w]:8.2f} {amount / walls[w]:14.1f}"
              f" {walls[workers[0]] / walls[w]:8.2f}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--workers", type=int, nargs="+", default=[1, 2])
    ap.add_argument("--runs", type=int, default=4)
    ap.add_argument("--duration", type=float, default=3.0)
    ap.add_argument("--scenario", default="survey_still")
    ap.add_argument("--envs", type=int, nargs="+", default=[4, 8])
    ap.add_argument("--steps", type=int, default=100)
    ap.add_argument("--repeats", type=int, default=1)
    ap.add_argument("--backends", nargs="+", choices=BACKENDS, default=list(BACKENDS))
    ap.add_argument("--paired", type=int, default=0, metavar="ROUNDS")
    ap.add_argument("--span", type=int, default=40, help="agent steps per paired round")
    args = ap.parse_args()
    path = paths.scenarios_dir() / f"{args.scenario}.toml"
    runs = [load_scenario(path, duration=args.duration, seed=s, rerun=False, report=False)
            for s in range(args.runs)]
    warm = load_scenario(path, duration=0.05, rerun=False, report=False)
    print(f"cores available: {len(os.sched_getaffinity(0))}, load average "
          f"{os.getloadavg()[0]:.2f}")
    if args.runs > 0:
        walls = _timed(args.repeats, args.workers, lambda w: scenario_runs(w, runs, warm))
        _table(f"{args.runs} x {args.scenario} for {args.duration:g} s (processes)",
               "sim s / wall s", args.workers, walls, args.runs * args.duration)
    for n in args.envs:
        for backend in args.backends:
            walls = _timed(args.repeats, args.workers,
                           lambda w: env_steps(w, n, args.steps, backend))
            _table(f"{n} x hold_attitude (high-level actions), {args.steps} agent steps,"
                   f" {backend}", "agent steps/s", args.workers, walls, n * args.steps)
        if gym_vector is not None:
            walls = _timed(args.repeats, args.workers,
                           lambda w: gym_steps(w, n, args.steps))
            _table(f"{n} x auv_mj/HoldAttitude-v0, gymnasium.make_vec (AuvVectorEnv),"
                   f" {args.steps} agent steps", "agent steps/s", args.workers, walls,
                   n * args.steps)
        walls = _timed(args.repeats, args.workers, lambda w: bare_steps(w, n, args.steps))
        _table(f"{n} x bare mj_step of the same model, {args.steps} rounds of one agent"
               " step's physics, threads", "agent steps/s", args.workers, walls,
               n * args.steps)
        if args.paired > 0:
            envs, bares = paired(n, args.paired, args.span)
            print(f"\n{n} x hold_attitude, 2 threads against 1, {args.paired} back-to-back"
                  f" rounds of {args.span} agent steps: median (quartiles)")
            for label, r in (("environments", envs), ("bare mj_step", bares)):
                q1, med, q3 = np.percentile(r, [25, 50, 75])
                print(f"{label:>14s} {med:5.2f} ({q1:.2f}-{q3:.2f})")


if __name__ == "__main__":
    main()
