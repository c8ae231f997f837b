"""Cost of one physics step with every hydrodynamic term active (issue #3 benchmark).

Prints, measured in one run on this machine:

* the bare ``mj_step`` cost of the vehicle model (no environment, no gravity: the
  issue's baseline);
* the cost of stepping the *same state* as the hooked runs without any hook (a copy of
  the model that no hook is registered for), and with a no-op hook (the
  ``mjcb_control`` dispatcher of :mod:`auv_mj.plant.hooks` alone);
* the cost with the hydrodynamics hook in its Python (reference) and in its compiled
  implementation (:mod:`auv_mj.plant.native`): ratio to the bare step, the hook's cost
  per step against both baselines, per call (RK4 calls it 4 times per step), and the
  real-time factor at the model's step; then the native hook's speed-up;
* the no-op and the compiled hook under both ``mjcb_control`` dispatchers of
  :mod:`auv_mj.plant.hooks`: the C one (``_hydro_c/dispatch.c``: a compiled hook is called
  without entering Python; a Python hook through the ctypes trampoline) and the
  ctypes one alone (every hook from Python, as without the compiled library); then
  the per-step overhead of the compiled hook against issue #3's target (20 us).

Every hooked or same-state run starts each repetition from one saved state, and the
runs are interleaved (the dispatcher is switched between runs), so machine noise hits
them alike. Each figure is the best of many short runs (``--repeats`` runs of
``--steps`` steps each): on a shared, loaded machine a short run is more likely to go
uninterrupted, and the minimum is then stable to about a microsecond.

``--fidelity`` chooses the model: ``full`` (default: the Cardan drive, RK4), ``fast``
(the homokinetic drive, implicitfast: docs/fidelity-fast.md) or ``both``, which
measures the two models interleaved in one run, prints each one's figures and then the
two side by side (bare step, step with the compiled hook, real-time factors, ratio).
Usage: ``python benchmarks/step_cost.py [--steps 100] [--repeats 200]
[--fidelity full|fast|both]``.
"""

from __future__ import annotations

import argparse
import copy
import time

import mujoco

from auv_mj.base.params import default_params, with_overrides
from auv_mj.physics.water import Environment
from auv_mj.plant import hooks
from auv_mj.plant.simulator import Simulator


def _simulators(fidelity: str):
    """The three simulators of one model: bare (no water, no gravity), the compiled
    hook and the Python hook, the latter two at the same state (``start``)."""
    p = default_params()
    if fidelity != p.simulation.fidelity:
        p = with_overrides(p, {"simulation.fidelity": fidelity})
    bare = Simulator(p)
    bare.model.opt.gravity[:] = 0.0
    bare.data.ctrl[bare.screw_motor_id] = 100.0
    bare.step(200)
    native = Simulator(p, environment=Environment())
    if not native.hydro.native:
        native.hydro.use_native(True)  # raises, saying why it cannot be built
    python = Simulator(p, environment=Environment())
    python.hydro.use_native(False)
    native.data.ctrl[native.screw_motor_id] = 100.0
    native.step(200)
    start = copy.copy(native.data)  # the state every run below starts from
    return bare, native, python, start


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=100, help="steps per timed run")
    ap.add_argument("--repeats", type=int, default=200, help="timed runs of each case")
    ap.add_argument("--fidelity", choices=("full", "fast", "both"), default="full",
                    help="the model (docs/fidelity-fast.md); both: side by side")
    args = ap.parse_args()
    fidelities = ("full", "fast") if args.fidelity == "both" else (args.fidelity,)

    sims = {f: _simulators(f) for f in fidelities}
    runs = {}  # (fidelity, name) -> (model, data, saved start or None, dispatcher)
    extra = []  # models registered here, unregistered at the end
    for f, (bare, native, python, start) in sims.items():
        # Same state, no hook: a copy of the model, which no hook is registered for
        # (gravity off: without the hook there is no buoyancy to hold it up).
        free_model = copy.copy(native.model)
        free_model.opt.gravity[:] = 0.0
        # Same state, a no-op hook: the dispatcher's own cost.
        noop_model = copy.copy(native.model)
        hooks.register(noop_model, lambda m, d: None)
        extra.append(noop_model)
        runs.update({
            (f, "bare"): (bare.model, bare.data, None, "native"),
            (f, "same state"): (free_model, copy.copy(start), start, "native"),
            (f, "noop"): (noop_model, copy.copy(start), start, "native"),
            (f, "noop ctypes"): (noop_model, copy.copy(start), start, "python"),
            (f, "python"): (python.model, python.data, start, "native"),
            (f, "native"): (native.model, native.data, start, "native"),
            (f, "native ctypes"): (native.model, native.data, start, "python"),
        })

    c_dispatch = hooks._set_dispatcher("native") == "native"  # raises if unavailable
    for f, (_, native, _, _) in sims.items():
        assert hooks._route(native.model) == "native"
    assert all(hooks._route(model) == "python" for model in extra)
    for _, d, _, _ in runs.values():
        hooks.track(d)
    t = {k: float("inf") for k in runs}
    for rep in range(args.repeats):
        for k, (m, d, s, dispatcher) in runs.items():
            if k[1] == "python" and rep % 4:
                continue  # 10x slower and far from the noise floor: a quarter suffices
            hooks._set_dispatcher(dispatcher)
            if s is not None:
                mujoco.mj_copyData(d, m, s)
            t0 = time.perf_counter()
            mujoco.mj_step(m, d, nstep=args.steps)
            t[k] = min(t[k], (time.perf_counter() - t0) / args.steps)
            hooks.raise_pending()
    hooks._set_dispatcher(None)

    us = 1e6
    for f, (bare, native, python, start) in sims.items():
        per_call = {}
        for k, sim in (("python", python), ("native", native)):
            hook, m, d = sim.hydro, sim.model, sim.data
            mujoco.mj_copyData(d, m, start)
            mujoco.mj_forward(m, d)
            n = 200 if k == "native" else 20
            best = float("inf")
            for _ in range(max(args.repeats // 10, 5)):
                t0 = time.perf_counter()
                for _ in range(n):
                    hook(m, d)
                best = min(best, (time.perf_counter() - t0) / n)
            per_call[k] = best

        m = native.model
        dt = native.timestep
        integrator = mujoco.mjtIntegrator(m.opt.integrator).name
        tb, ts = t[(f, "bare")], t[(f, "same state")]
        if len(fidelities) > 1:
            print(f"-- fidelity {f} --")
        print(f"model: nv={m.nv}, {integrator}, dt={dt * 1e3:g} ms")
        print(f"bare mj_step:                       {tb * us:8.1f} us   (real-time factor {dt / tb:.1f})")
        print(f"same state, no hook:                {ts * us:8.1f} us")
        print("dispatcher: C (_hydro_c/dispatch.c) unless marked [ctypes]")
        for k, label in (("noop", "no-op hook:"), ("noop ctypes", "no-op hook [ctypes]:")):
            print(f"same state, {label:24s}{t[(f, k)] * us:8.1f} us   "
                  f"(dispatcher {(t[(f, k)] - ts) * us:+.1f} us per step)")
        for k, label in (("python", "Python hydro hook:"), ("native", "native hydro hook:"),
                         ("native ctypes", "native [ctypes]:")):
            tk = t[(f, k)]
            print(f"mj_step with the {label:19s}{tk * us:8.1f} us   "
                  f"(ratio {tk / tb:.2f} to bare; hook {(tk - tb) * us:+.1f} us per step vs "
                  f"bare, {(tk - ts) * us:+.1f} us vs the same state; "
                  + (f"{per_call[k] * us:.1f} us per call from Python; " if k in per_call else "")
                  + f"real-time factor {dt / tk:.1f})")
        print(f"native vs Python: step {t[(f, 'python')] / t[(f, 'native')]:.1f}x faster, "
              f"hook per call {per_call['python'] / per_call['native']:.0f}x faster")
        over = (t[(f, "native")] - ts) * us
        print(f"compiled hook, C dispatcher: {over:+.1f} us per step vs the same state "
              f"(ctypes dispatcher {(t[(f, 'native ctypes')] - ts) * us:+.1f} us), ratio "
              f"{t[(f, 'native')] / tb:.2f} to bare; issue #3 target <= 20 us per step: "
              f"{'met' if over <= 20.0 else 'NOT met'}" + ("" if c_dispatch else " (no C dispatcher)"))

    if len(fidelities) > 1:
        dt = sims["full"][1].timestep
        print("-- side by side (one run, interleaved) --")
        print(f"{'':34s}{'full':>10s}{'fast':>10s}{'full/fast':>11s}")
        for k, label in (("bare", "bare mj_step (us)"), ("native", "with the compiled hook (us)"),
                         ("python", "with the Python hook (us)")):
            a, b = t[("full", k)], t[("fast", k)]
            print(f"{label:34s}{a * us:10.1f}{b * us:10.1f}{a / b:11.2f}")
        for k, label in (("bare", "real-time factor, bare"),
                         ("native", "real-time factor, compiled hook")):
            a, b = t[("full", k)], t[("fast", k)]
            print(f"{label:34s}{dt / a:10.1f}{dt / b:10.1f}")

    for _, d, _, _ in runs.values():
        hooks.untrack(d)
    for model in extra:
        hooks.unregister(model)
    for bare, native, python, _ in sims.values():
        for sim in (bare, native, python):
            sim.close()


if __name__ == "__main__":
    main()
