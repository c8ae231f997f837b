"""Cost of one physics step with every hydrodynamic term active (issue #3 benchmark).

Prints, measured in one run on this machine:

* the bare ``mj_step`` cost of the vehicle model (no environment, no gravity: the
  issue's baseline);
* the cost of stepping the *same state* as the hooked runs without any hook (a copy of
  the model that no hook is registered for), and with a no-op hook (the
  ``mjcb_control`` dispatcher of :mod:`auv_mj.hooks` alone);
* the cost with the hydrodynamics hook in its Python (reference) and in its compiled
  implementation (:mod:`auv_mj.hydro_native`): ratio to the bare step, the hook's cost
  per step against both baselines, per call (RK4 calls it 4 times per step), and the
  real-time factor at the model's step; then the native hook's speed-up.

Every hooked or same-state run starts each repetition from one saved state, and the
runs are interleaved, so machine noise hits them alike.
Usage: ``python benchmarks/step_cost.py [--steps 2000] [--repeats 5]``.
"""

from __future__ import annotations

import argparse
import copy
import time

import mujoco

from auv_mj import hooks
from auv_mj.environment import Environment
from auv_mj.sim import Simulator


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=2000)
    ap.add_argument("--repeats", type=int, default=5)
    args = ap.parse_args()

    bare = Simulator()
    bare.model.opt.gravity[:] = 0.0
    bare.data.ctrl[bare.screw_motor_id] = 100.0
    bare.step(200)
    native = Simulator(environment=Environment())
    if not native.hydro.native:
        native.hydro.use_native(True)  # raises, saying why it cannot be built
    python = Simulator(environment=Environment())
    python.hydro.use_native(False)
    native.data.ctrl[native.screw_motor_id] = 100.0
    native.step(200)
    start = copy.copy(native.data)  # the state every run below starts from

    # Same state, no hook: a copy of the model, which no hook is registered for
    # (gravity off: without the hook there is no buoyancy to hold it up).
    free_model = copy.copy(native.model)
    free_model.opt.gravity[:] = 0.0
    # Same state, a no-op hook: the dispatcher's own cost.
    noop_model = copy.copy(native.model)
    hooks.register(noop_model, lambda m, d: None)

    runs = {  # name -> (model, data, saved start or None)
        "bare": (bare.model, bare.data, None),
        "same state": (free_model, copy.copy(start), start),
        "noop": (noop_model, copy.copy(start), start),
        "python": (python.model, python.data, start),
        "native": (native.model, native.data, start),
    }
    for _, d, _ in runs.values():
        hooks.track(d)
    t = {k: float("inf") for k in runs}
    for _ in range(args.repeats):
        for k, (m, d, s) in runs.items():
            if s is not None:
                mujoco.mj_copyData(d, m, s)
            t0 = time.perf_counter()
            mujoco.mj_step(m, d, nstep=args.steps)
            t[k] = min(t[k], (time.perf_counter() - t0) / args.steps)
            hooks.raise_pending()

    per_call = {}
    for k, sim in (("python", python), ("native", native)):
        hook, m, d = sim.hydro, sim.model, sim.data
        mujoco.mj_copyData(d, m, start)
        mujoco.mj_forward(m, d)
        n = args.steps if k == "native" else max(args.steps // 4, 1)
        best = float("inf")
        for _ in range(args.repeats):
            t0 = time.perf_counter()
            for _ in range(n):
                hook(m, d)
            best = min(best, (time.perf_counter() - t0) / n)
        per_call[k] = best

    m = native.model
    dt = native.timestep
    integrator = mujoco.mjtIntegrator(m.opt.integrator).name
    us = 1e6
    tb, ts = t["bare"], t["same state"]
    print(f"model: nv={m.nv}, {integrator}, dt={dt * 1e3:g} ms")
    print(f"bare mj_step:                       {tb * us:8.1f} us   (real-time factor {dt / tb:.1f})")
    print(f"same state, no hook:                {ts * us:8.1f} us")
    print(f"same state, no-op hook:             {t['noop'] * us:8.1f} us   "
          f"(dispatcher {(t['noop'] - ts) * us:+.1f} us per step)")
    for k, label in (("python", "Python"), ("native", "native")):
        tk = t[k]
        print(f"mj_step with the {label + ' hydro hook:':19s}{tk * us:8.1f} us   "
              f"(ratio {tk / tb:.2f} to bare; hook {(tk - tb) * us:+.1f} us per step vs "
              f"bare, {(tk - ts) * us:+.1f} us vs the same state; {per_call[k] * us:.1f} us "
              f"per call; real-time factor {dt / tk:.1f})")
    print(f"native vs Python: step {t['python'] / t['native']:.1f}x faster, "
          f"hook per call {per_call['python'] / per_call['native']:.0f}x faster")

    for _, d, _ in runs.values():
        hooks.untrack(d)
    hooks.unregister(noop_model)
    for sim in (bare, native, python):
        sim.close()


if __name__ == "__main__":
    main()
