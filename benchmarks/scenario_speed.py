"""How fast each bundled scenario runs: simulated seconds per wall second.

Runs every bundled scenario (or the ones named) for ``--duration`` simulated seconds
with no recording and no report (the time series and summary are still computed, as
in a run), best of ``--repeats``, and prints the real-time factor (simulated time over
wall time; > 1 is faster than real time), the physics step and the control rate.

Each scenario runs twice: with the compiled closed loop (``simulate(compiled=True)``,
``auv_mj/control/_c/loop.c``; the default where the scenario allows it) and with the
Python loop (``compiled=False``, the reference). Side by side, in the same process:
bare ``mj_step`` of the scenario's plant (its model with its force hooks, no
controllers, no logging), as ``mj_step(m, d, nstep)`` from the scenario's initial
state, best of ``--repeats``; then each loop's cost per physics step and its ratio to
the bare step.

``--fidelity fast`` runs every scenario with ``[simulation] fidelity = "fast"`` (the
homokinetic drive with implicitfast: docs/fidelity-fast.md), the bare step likewise.

Usage: ``python benchmarks/scenario_speed.py [NAME ...] [--duration 5] [--repeats 2]
[--fidelity full|fast]``.
"""

from __future__ import annotations

import argparse
import time

from auv_mj.base.params import with_overrides
from auv_mj.run.loader import bundled_scenarios, load_scenario
from auv_mj.run.loop import build_simulator, simulate


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("names", nargs="*", help="bundled scenario names (default: all)")
    ap.add_argument("--duration", type=float, default=5.0)
    ap.add_argument("--repeats", type=int, default=2)
    ap.add_argument("--fidelity", choices=("full", "fast"), default=None,
                    help="override [simulation] fidelity (default: each scenario's own)")
    args = ap.parse_args()
    files = [p for p in bundled_scenarios() if not args.names or p.stem in args.names]
    print(f"{'scenario':24s} {'kind':7s} {'step ms':>7s} {'ctl Hz':>6s}"
          f" {'x RT (C)':>9s} {'x RT (py)':>9s} {'C us/step':>9s} {'py us/step':>10s}"
          f" {'bare us':>8s} {'C/bare':>6s} {'py/bare':>7s}")
    for path in files:
        sc = load_scenario(path, duration=args.duration, rerun=False, report=False)
        if args.fidelity is not None:
            sc = sc.replace(params=with_overrides(
                sc.params, {"simulation.fidelity": args.fidelity}))
        best = {True: float("inf"), False: float("inf")}
        bare = float("inf")
        for _ in range(args.repeats):
            for compiled in (True, False):
                sim = build_simulator(sc)
                try:
                    t0 = time.perf_counter()
                    simulate(sc, simulator=sim, compiled=compiled)
                    best[compiled] = min(best[compiled], time.perf_counter() - t0)
                finally:
                    sim.close()
            sim = build_simulator(sc)
            try:
                t0 = time.perf_counter()
                sim.step(sc.n_steps)
                bare = min(bare, time.perf_counter() - t0)
            finally:
                sim.close()
        kind = "guided" if sc.guided is not None else ("bench" if sc.clamped else "timed")
        c_us, py_us = (best[k] / sc.n_steps * 1e6 for k in (True, False))
        bare_us = bare / sc.n_steps * 1e6
        print(f"{path.stem:24s} {kind:7s} {sc.timestep_s * 1e3:7.2f}"
              f" {sc.controller.rate_hz:6.0f} {sc.duration_s / best[True]:9.2f}"
              f" {sc.duration_s / best[False]:9.2f} {c_us:9.1f} {py_us:10.1f}"
              f" {bare_us:8.1f} {c_us / bare_us:6.2f} {py_us / bare_us:7.2f}")

if __name__ == "__main__":
    main()
