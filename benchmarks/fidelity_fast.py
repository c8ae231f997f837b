"""The fast fidelity against the full model on every bundled scenario (docs/fidelity-fast.md).

Runs each bundled scenario (or the ones named) twice, with ``[simulation] fidelity``
"full" and "fast" (everything else equal), for its whole ``duration_s`` unless
``--duration`` shortens it, and prints its summary metrics side by side as a markdown
table (the scenario metrics of :mod:`auv_mj.run.metrics`, and the guidance metrics of a
guided mission), with each run's wall time and, for the metrics
``tests/test_fast_fidelity.py`` holds (``TOLERANCES``, each with its reason), the
tolerance and whether the difference is within it. ``--json FILE`` also writes every
metric of both runs; ``--from-json FILE`` prints the tables of such a file without
running anything. ``--speed-nudge V`` changes every run's initial speed by V m/s (both
models): how far a figure moves under such a change is how reproducible it is
(docs/fidelity-fast.md, "How reproducible the guided figures are").

``--drive`` prints instead what the fast drive leaves out (docs/fidelity-fast.md, "What
it drops"): at a fixed tilt of the duct (0, 10, 20 deg; clamped hull in still water,
1000 rpm, the wrist held by the bench's joint PD of :mod:`auv_mj.studies.wrist_bench`),
the screw's absolute speed and the motor's torque (mean +- half their peak-to-peak over
0.3 s) and the wrist motors' mean currents; then the clamped paper mission's rms
thrust-axis error with the screw off and on, in both models.

Usage: ``python benchmarks/fidelity_fast.py [NAME ...] [--duration S] [--jobs N]
[--speed-nudge V] [--json FILE | --from-json FILE] [--all-metrics] | --drive``.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

from auv_mj.base.params import with_overrides
from auv_mj.run.loader import bundled_scenarios, load_scenario
from auv_mj.run.loop import simulate
from auv_mj.run.metrics import STEP_CHANNELS, compute_metrics, guidance_metrics


def _tolerances():
    """``TOLERANCES`` and ``within`` of tests/test_fast_fidelity.py (None where the tests
    are not there, e.g. an installed package)."""
    tests = Path(__file__).resolve().parent.parent / "tests"
    if not (tests / "test_fast_fidelity.py").is_file():
        return None, None
    sys.path.insert(0, str(tests))
    try:
        import test_fast_fidelity as t
    finally:
        sys.path.remove(str(tests))
    return t.TOLERANCES, t.within


# What the table shows (every metric goes to --json; --all-metrics shows them all).
SHOWN = (
    "final_speed_m_s", "mean_speed_m_s", "distance_m", "final_depth_m",
    "max_depth_change_m", "heading_change_deg", "max_lateral_offset_m",
    "max_abs_roll_deg", "mean_roll_deg", "max_abs_pitch_deg", "final_screw_speed_rad_s",
    "max_thrust_error_deg", "rms_thrust_error_deg", "rms_axis_error_deg",
    "max_tracking_error_rad",
    "max_servo_current_a", "servo_saturation_fraction", "mean_duct_rate_rpm",
    "max_closure_wrist_rad", "max_closure_drive_rad",
    "cross_track_rms_m", "cross_track_max_m", "depth_error_rms_m", "heading_error_rms_deg",
    "roll_rms_deg", "speed_error_rms_m_s", "time_to_complete_s", "step_rise_max_s",
    "step_overshoot_max_pct", "screw_energy_j", "servo_energy_j",
    "line_cross_track_rms_m", "heading_error_max_deg", "depth_error_max_m",
)


def run(name: str, fidelity: str, duration: float | None, speed_nudge: float = 0.0) -> dict:
    """One bundled scenario at one fidelity: its metrics, wall time and simulated time
    (``speed_nudge``: m/s added to the scenario's initial speed)."""
    path = next(p for p in bundled_scenarios() if p.stem == name)
    sc = load_scenario(path, duration=duration, rerun=False, report=False)
    sc = sc.replace(params=with_overrides(sc.params, {"simulation.fidelity": fidelity}))
    if speed_nudge:
        sc = sc.replace(initial=dataclasses.replace(
            sc.initial, speed_m_s=sc.initial.speed_m_s + speed_nudge))
    t0 = time.perf_counter()
    result = simulate(sc)
    wall = time.perf_counter() - t0
    series = result.series()
    metrics = compute_metrics(series)
    if result.mission_log is not None:
        steps = STEP_CHANNELS.get(sc.guided.type)
        metrics.update(guidance_metrics(result.mission_log, series, steps=steps))
    simulated = float(series["t_s"][-1])
    return {"metrics": metrics, "wall_s": wall, "simulated_s": simulated}


def _params(fidelity: str):
    from auv_mj.base.params import default_params

    p = default_params()
    return p if fidelity == p.simulation.fidelity else with_overrides(
        p, {"simulation.fidelity": fidelity})


def drive_at_tilt(fidelity: str, tilt_deg: float) -> dict:
    """The screw, the motor and the wrist's currents at a fixed tilt of the duct."""
    import mujoco
    import numpy as np

    from auv_mj.base.units import RPM
    from auv_mj.control.drive import JOINT_PD_BANDWIDTH_HZ, JointPD
    from auv_mj.model import names as N
    from auv_mj.physics.water import Environment
    from auv_mj.plant.simulator import Simulator
    from auv_mj.run.closed_loop import ClosedLoop, Task
    from auv_mj.studies.wrist_bench import BENCH_AMPLIFIER, ConingMotion, run_coning

    sim = Simulator(_params(fidelity), clamped=True, environment=Environment())
    try:
        motion = ConingMotion(tilt=math.radians(tilt_deg), frequency=0.0, spin_rpm=0.0,
                              screw_rpm=1000.0, ease=0.5)
        run_coning(sim, motion, 1.5, sample_every=50)  # eased in, then held
        d, m = sim.data, sim.model
        pd = JointPD(sim, JOINT_PD_BANDWIDTH_HZ, BENCH_AMPLIFIER)
        theta = sim.wrist.ik(motion.orientation(10.0), prev=sim.wrist_angles)
        screw = sim.body_ids[N.SCREW]
        res = np.zeros(6)
        rows = []

        def hold(k):
            pd.apply(theta, np.zeros(3))
            d.ctrl[sim.screw_motor_id] = 1000.0 * RPM

        def sample(k):
            n = d.xmat[screw].reshape(3, 3)[:, 2]
            mujoco.mj_objectVelocity(m, d, mujoco.mjtObj.mjOBJ_BODY, screw, res, 0)
            rows.append((float(res[:3] @ n), sim.screw_motor_torque(),
                         *sim.wrist_motor_currents()))

        ClosedLoop(sim, [Task(1, hold), Task(1, sample, after_step=True)]).run(300)
    finally:
        sim.close()
    a = np.array(rows)
    return {"speed": (a[:, 0].mean(), np.ptp(a[:, 0]) / 2),
            "torque": (a[:, 1].mean(), np.ptp(a[:, 1]) / 2), "currents": a[:, 2:].mean(0)}


def paper_mission_error(fidelity: str, screw_rpm: float) -> float:
    """rms thrust-axis error (deg) of the clamped paper mission at ``screw_rpm``."""
    import tempfile

    from auv_mj.base import paths

    text = (paths.scenarios_dir() / "paper_mission_bench.toml").read_text()
    assert "screw_rpm = 1000.0" in text
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "pm.toml"
        path.write_text(text.replace("screw_rpm = 1000.0", f"screw_rpm = {screw_rpm}"))
        sc = load_scenario(path, rerun=False, report=False)
    sc = sc.replace(params=with_overrides(sc.params, {"simulation.fidelity": fidelity}))
    return compute_metrics(simulate(sc).series())["rms_thrust_error_deg"]


def drive_report() -> None:
    print("| duct tilt | model | screw speed (rad/s) | motor torque (N m) |"
          " wrist motor currents (A) |")
    print("|---|---|---|---|---|")
    for tilt in (0.0, 10.0, 20.0):
        for f in ("full", "fast"):
            r = drive_at_tilt(f, tilt)
            cur = ", ".join(f"{c:.3f}" for c in r["currents"])
            print(f"| {tilt:g} deg | {f} | {r['speed'][0]:.3f} +- {r['speed'][1]:.2f} |"
                  f" {r['torque'][0]:.3f} +- {r['torque'][1]:.2f} | {cur} |", flush=True)
    print("\nclamped paper mission, rms thrust-axis error (deg):")
    for rpm in (0.0, 1000.0):
        e = {f: paper_mission_error(f, rpm) for f in ("full", "fast")}
        print(f"  screw {rpm:g} rpm: full {e['full']:.3f}, fast {e['fast']:.3f}", flush=True)


def _fmt(x: float) -> str:
    if x is None or (isinstance(x, float) and math.isnan(x)):
        return "-"
    return f"{x:.4g}"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("names", nargs="*", help="bundled scenario names (default: all)")
    ap.add_argument("--duration", type=float, default=None,
                    help="simulated seconds (default: each scenario's duration_s)")
    ap.add_argument("--jobs", type=int, default=1, help="worker processes")
    ap.add_argument("--speed-nudge", type=float, default=0.0,
                    help="m/s added to every run's initial speed (reproducibility)")
    ap.add_argument("--json", default=None, help="write every metric here")
    ap.add_argument("--from-json", default=None, help="print the tables of this file")
    ap.add_argument("--all-metrics", action="store_true")
    ap.add_argument("--drive", action="store_true", help="what the fast drive drops")
    args = ap.parse_args()
    if args.drive:
        drive_report()
        return
    if args.from_json:
        with open(args.from_json) as fh:
            out = json.load(fh)
        names = [n for n in out if not args.names or n in args.names]
    else:
        names = [p.stem for p in bundled_scenarios() if not args.names or p.stem in args.names]
        jobs = [(n, f) for n in names for f in ("full", "fast")]
        with ProcessPoolExecutor(max_workers=max(1, args.jobs)) as pool:
            futures = {job: pool.submit(run, *job, args.duration, args.speed_nudge)
                       for job in jobs}
            results = {job: fut.result() for job, fut in futures.items()}
        out = {n: {f: results[(n, f)] for f in ("full", "fast")} for n in names}
        if args.json:
            with open(args.json, "w") as fh:
                json.dump(out, fh, indent=1, default=lambda x: None)
    tolerances, within = _tolerances()
    checked = failed = 0
    for n in names:
        full, fast = out[n]["full"], out[n]["fast"]
        print(f"\n### {n} ({full['simulated_s']:.1f} s simulated; wall: full"
              f" {full['wall_s']:.1f} s, fast {fast['wall_s']:.1f} s)\n")
        if tolerances:
            print("| metric | full | fast | fast - full | tolerance | |")
            print("|---|---|---|---|---|---|")
        else:
            print("| metric | full | fast | fast - full |")
            print("|---|---|---|---|")
        keys = full["metrics"] if args.all_metrics else SHOWN
        for k in keys:
            a, b = full["metrics"].get(k), fast["metrics"].get(k)
            a = math.nan if a is None else a
            b = math.nan if b is None else b
            if math.isnan(a) and math.isnan(b):
                continue
            diff = b - a if math.isfinite(a) and math.isfinite(b) else math.nan
            row = f"| {k} | {_fmt(a)} | {_fmt(b)} | {_fmt(diff)} |"
            if tolerances:
                if k in tolerances:
                    at, rt, _ = tolerances[k]
                    ok = within(k, a, b)
                    checked += 1
                    failed += not ok
                    row += f" {_fmt(at + rt * abs(a))} | {'ok' if ok else 'OUT'} |"
                else:
                    row += " | |"
            print(row)
    if tolerances:
        print(f"\n{checked - failed} of {checked} held metrics within their tolerances")


if __name__ == "__main__":
    main()
