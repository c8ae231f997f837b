"""The compiled time-series row (auv_mj/control/_c/row.c) against the Python sampler.

``_Sampler.row`` (auv_mj/run/telemetry.py) is the reference; the compiled loop logs
through :class:`auv_mj.run.compiled.loop.CompiledRow`. tests/test_compiled_loop.py
compares whole runs; here both read the same random states (positions and velocities
of every joint after ``mj_forward``, random actuator states, and a random loop state:
commands, spin, set-point or none, trim output or none, drive saturation, towing
force), so that every column's branches are taken (no set-point, an axis at rest,
the plane's first normal and its flips, a force-term array before the hook's first
call, the fast model, a clamped hull, a towed and a guided run), and every column
must be the same to the bit.
"""

from __future__ import annotations

import math
from pathlib import Path

import mujoco
import numpy as np
import pytest

from auv_mj.base.params import with_overrides
from auv_mj.plant import native
from auv_mj.run.loader import load_scenario

try:
    native.library()
except native.NativeUnavailable as exc:  # pragma: no cover - no compiler here
    pytest.skip(f"native library unavailable: {exc}", allow_module_level=True)

from auv_mj.run.compiled.loop import ROW_BASE, CompiledLoop  # noqa: E402
from auv_mj.run.loop import _Loop, build_simulator  # noqa: E402
from auv_mj.run.telemetry import _Sampler  # noqa: E402

_SCENARIOS = Path(__file__).resolve().parents[1] / "scenarios"


def _rotation(rng) -> list[float]:
    q = rng.normal(size=4)
    R = np.zeros(9)
    mujoco.mju_quat2Mat(R, q / np.linalg.norm(q))
    return R.tolist()


def _randomize_data(sim, rng, scale: float) -> None:
    m, d = sim.model, sim.data
    for j in range(m.njnt):
        a, kind = int(m.jnt_qposadr[j]), m.jnt_type[j]
        if kind == mujoco.mjtJoint.mjJNT_FREE:
            d.qpos[a:a + 3] = rng.normal(size=3) * 5.0
            q = rng.normal(size=4)
            d.qpos[a + 3:a + 7] = q / np.linalg.norm(q)
        elif kind == mujoco.mjtJoint.mjJNT_BALL:
            q = rng.normal(size=4)
            d.qpos[a:a + 4] = q / np.linalg.norm(q)
        else:
            d.qpos[a] = d.qpos[a] + rng.normal() * scale
    d.qvel[:] = rng.normal(size=m.nv) * 3.0 * scale
    d.act[:] = rng.normal(size=m.na) * scale
    d.ctrl[:] = rng.normal(size=m.nu) * scale
    d.time = float(rng.uniform(0.0, 100.0))
    mujoco.mj_forward(m, d)


def _randomize_state(loop, rng, trial: int, *, setpoint: bool, moving: bool) -> None:
    st = loop.state
    st.ticks = trial + 1  # a new tick: CompiledLoop.setpoint reads the struct afresh
    st.cmd[:] = rng.normal(size=4) * 100.0
    st.spin = float(rng.normal() * 50.0)
    st.drive_sat = int(rng.integers(0, 4))
    st.tow_force = float(rng.normal() * 20.0)
    st.has_trim_out = int(rng.integers(0, 2))
    o = st.trim_out
    o.spin_rate, o.spin_accel, o.feedforward, o.feedback, o.target, o.residual = (
        rng.normal(size=6) * 3.0).tolist()
    st.has_setpoint = int(setpoint)
    sp = st.setpoint
    t = float(loop.sim.data.time)
    sp.t = t - float(rng.uniform(0.0, 1e-3))
    sp.theta[:] = rng.normal(size=3).tolist()
    sp.rate[:] = rng.normal(size=3).tolist()
    sp.accel[:] = (rng.normal(size=3) * 10.0).tolist()
    sp.R[:] = _rotation(rng)
    sp.R_desired[:] = _rotation(rng)
    sp.axis_rate[:] = (rng.normal(size=3) * (0.5 if moving else 1e-6)).tolist()
    sp.condition = float(rng.uniform(1.0, 5.0))
    sp.tilt_limited, sp.dexterity_limited, sp.rate_limited = (
        int(x) for x in rng.integers(0, 2, size=3))
    sp.mission_time = sp.t - float(rng.uniform(0.0, 0.1))
    sp.speed = float(rng.uniform(0.5, 1.0))


def _scenario(tmp_path, name: str, fidelity: str | None = None):
    sc = load_scenario(_SCENARIOS / f"{name}.toml", duration=0.1, rerun=False, report=False)
    if fidelity is not None:
        sc = sc.replace(params=with_overrides(sc.params, {"simulation.fidelity": fidelity}))
    return sc


@pytest.mark.parametrize(("name", "fidelity"), [
    ("smoke", None),  # free hull, full model, timed
    ("smoke", "fast"),  # the fast model: shaft speed and motor torque, no drive loop
    ("straight_1000rpm_trim", None),  # a trim
    ("towed_1000rpm", None),  # the towing force's column
    ("cross_current", None),  # the current's columns
    ("survey_still", None),  # guided: the guidance columns stay Python's
    ("paper_mission_bench", None),  # clamped: no velocities
])
def test_compiled_row_equals_python_row(tmp_path, name, fidelity):
    sc = _scenario(tmp_path, name, fidelity)
    sim = build_simulator(sc)
    fast = None
    try:
        py = _Loop(sim, sc)
        fast = CompiledLoop(py, sc)
        sampler = _Sampler(sim, sc)
        reader = fast.row_reader(sampler)
        names = [c for c, _ in sampler.columns]
        head, tail = sampler.finite_slices()
        assert names[ROW_BASE - 1] == "current_z_m_s"
        rng = np.random.default_rng(7)
        calls = None
        if sampler.force_cols:
            hook = sim.hydro
            calls = (hook._native.terms, hook._calls_slot)
        for trial in range(40):
            if trial:  # trial 0: the state as built, the loop before its first period
                _randomize_data(sim, rng, scale=0.3 if trial % 2 else 1.0)
                _randomize_state(fast, rng, trial, setpoint=trial % 5 != 1,
                                 moving=trial % 7 not in (2, 3))
            if calls is not None and trial % 9 == 4:
                calls[0][calls[1]] = 0.0  # as before the hook's first call: no terms
            # the plane error's state: the same on both sides before the call
            normal = sampler.plane_error.normal
            reader.plane(False if normal is None else normal)
            expected = np.array(sampler.row(fast), dtype=float)
            got, finite = reader.read()
            assert got.shape == expected.shape
            diff = [c for j, c in enumerate(names)
                    if not np.array_equal(got[j:j + 1], expected[j:j + 1], equal_nan=True)]
            assert not diff, f"trial {trial}: columns {diff} differ"
            after = reader.plane()
            if sampler.plane_error.normal is None:
                assert after is None
            else:
                assert np.array_equal(after, sampler.plane_error.normal)
            want = bool(np.isfinite(expected[head]).all() and np.isfinite(expected[tail]).all())
            assert finite == want
    finally:
        if fast is not None:
            fast.close()
        sim.close()


def test_row_reads_the_guidance_and_no_setpoint_branch(tmp_path):
    # before the first control period the row holds the _Loop's reference: no
    # set-point, NaN condition numbers, the initial R_ref and planner angles
    sc = _scenario(tmp_path, "depth_step")
    sim = build_simulator(sc)
    fast = None
    try:
        py = _Loop(sim, sc)
        fast = CompiledLoop(py, sc)
        sampler = _Sampler(sim, sc)
        reader = fast.row_reader(sampler)
        got, finite = reader.read()
        names = [c for c, _ in sampler.columns]
        assert math.isnan(got[names.index("condition_number")])
        assert not finite  # the condition numbers are NaN: not a state to log
        expected = np.array(sampler.row(fast), dtype=float)
        assert np.array_equal(got, expected, equal_nan=True)
        assert math.isnan(got[names.index("heading_d_deg")])  # no guidance update yet
    finally:
        if fast is not None:
            fast.close()
        sim.close()
