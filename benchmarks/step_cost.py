"""Cost of one physics step with every hydrodynamic term active (issue #3 benchmark).

Prints, measured in one run on this machine: the bare ``mj_step`` cost of the vehicle
model, the cost with the hydrodynamics hook, their ratio, the hook's own cost per call
(RK4 calls it 4 times per step) and the real-time factor at the model's step.
Usage: ``python benchmarks/step_cost.py [--steps 2000] [--repeats 5]``.
"""

from __future__ import annotations

import argparse
import time

import mujoco

from auv_mj.environment import Environment
from auv_mj.sim import Simulator


def _best(fn, n: int, repeats: int) -> float:
    best = float("inf")
    for _ in range(repeats):
        t = time.perf_counter()
        fn(n)
        best = min(best, (time.perf_counter() - t) / n)
    return best


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=2000)
    ap.add_argument("--repeats", type=int, default=5)
    args = ap.parse_args()
    bare = Simulator()
    wet = Simulator(environment=Environment())
    for sim in (bare, wet):
        sim.model.opt.gravity[:] = 0.0 if sim is bare else sim.model.opt.gravity
        sim.data.ctrl[sim.screw_motor_id] = 100.0
        sim.step(200)
    # Interleave the two measurements so machine noise hits both alike.
    t_bare = t_wet = float("inf")
    for _ in range(args.repeats):
        t_bare = min(t_bare, _best(bare.step, args.steps, 1))
        t_wet = min(t_wet, _best(wet.step, args.steps, 1))
    hook, m, d = wet.hydro, wet.model, wet.data
    mujoco.mj_forward(m, d)
    t_call = _best(lambda n: [hook(m, d) for _ in range(n)], args.steps, args.repeats)
    dt = wet.timestep
    integrator = mujoco.mjtIntegrator(m.opt.integrator).name
    print(f"model: nv={m.nv}, {integrator}, dt={dt * 1e3:g} ms")
    print(f"bare mj_step:             {t_bare * 1e6:8.1f} us")
    print(f"mj_step with hydro hook:  {t_wet * 1e6:8.1f} us   (ratio {t_wet / t_bare:.2f})")
    print(f"hook cost per step:       {(t_wet - t_bare) * 1e6:8.1f} us")
    print(f"hook cost per call:       {t_call * 1e6:8.1f} us")
    print(f"real-time factor:         {dt / t_wet:8.1f} (bare {dt / t_bare:.1f})")


if __name__ == "__main__":
    main()
