"""The fast fidelity (``[simulation] fidelity = "fast"``, docs/fidelity-fast.md): its model,
its simulator read-outs, the switches that select it, and its agreement with the full model.

The full-length comparison of every bundled scenario is marked ``slow`` (about 2 CPU
minutes for both models with the compiled control loop on the 2-core development
machine: ``pytest -m slow tests/test_fast_fidelity.py``); the default suite compares two
short runs against the same tolerances. ``python benchmarks/fidelity_fast.py`` prints the
tables of docs/fidelity-fast.md.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from auv_mj.base import paths
from auv_mj.base.params import (
    FIDELITIES,
    ParamsError,
    default_params,
    load_params,
    with_overrides,
)
from auv_mj.model import names as N
from auv_mj.model.build import (
    build_spec,
    fast_drive_gain,
    fast_drive_lag,
)
from auv_mj.physics.water import Environment
from auv_mj.plant.simulator import Simulator


@pytest.fixture(scope="module")
def fast_params():
    return with_overrides(default_params(), {"simulation.fidelity": "fast"})


@pytest.fixture(scope="module")
def fast_model(fast_params):
    return build_spec(fast_params).compile()


def _id(m, kind, name):
    return mujoco.mj_name2id(m, kind, name)


# --------------------------------------------------------------------------------------
# The parameter
# --------------------------------------------------------------------------------------
def test_the_bundled_vehicle_is_full_and_a_bad_fidelity_is_one_clear_error(tmp_path):
    assert default_params().simulation.fidelity == "full"
    assert FIDELITIES == ("full", "fast")
    text = paths.default_params_file().read_text()
    bad = tmp_path / "p.toml"
    bad.write_text(text.replace('fidelity = "full"', 'fidelity = "quick"'))
    with pytest.raises(ParamsError) as err:
        load_params(bad)
    msg = str(err.value)
    assert "\n" not in msg and str(bad) in msg
    assert "[simulation] fidelity = 'quick': expected one of full, fast" in msg
    with pytest.raises(ParamsError, match="expected a string"):
        with_overrides(default_params(), {"simulation.fidelity": 1})
    # Optional: a parameter file written before the key existed loads as "full".
    old = tmp_path / "old.toml"
    old.write_text("\n".join(line for line in text.splitlines()
                             if not line.startswith("fidelity =")))
    assert load_params(old).simulation.fidelity == "full"
    assert load_params(old) == default_params()


# --------------------------------------------------------------------------------------
# The model
# --------------------------------------------------------------------------------------
def test_the_fast_model_drops_the_drive_chain_and_keeps_everything_else(fast_model):
    full = build_spec(default_params()).compile()
    m = fast_model
    assert (full.nv, m.nv) == (19, 16) and m.nq == full.nq - 3
    assert m.opt.integrator == mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    assert full.opt.integrator == mujoco.mjtIntegrator.mjINT_RK4
    for name in (N.SHAFT_JOINT, N.CROSS_JOINT, N.YOKE_JOINT):
        assert _id(m, mujoco.mjtObj.mjOBJ_JOINT, name) == -1
    assert _id(m, mujoco.mjtObj.mjOBJ_EQUALITY, N.DRIVE_CLOSURE) == -1
    for name in N.WRIST_CLOSURES:
        assert _id(m, mujoco.mjtObj.mjOBJ_EQUALITY, name) >= 0
    # Every body is there with its mass, so the vehicle weighs and balances the same.
    assert m.nbody == full.nbody
    for b in range(full.nbody):
        name = mujoco.mj_id2name(full, mujoco.mjtObj.mjOBJ_BODY, b)
        assert m.body_mass[_id(m, mujoco.mjtObj.mjOBJ_BODY, name)] == full.body_mass[b]
    d, df = mujoco.MjData(m), mujoco.MjData(full)
    mujoco.mj_forward(m, d)
    mujoco.mj_forward(full, df)
    hull = _id(m, mujoco.mjtObj.mjOBJ_BODY, N.HULL)
    assert m.body_subtreemass[hull] == pytest.approx(full.body_subtreemass[hull], rel=1e-14)
    # The centre of mass at home: the same bodies at the same places (1e-15 m: sums in
    # another order).
    assert np.allclose(d.subtree_com[hull], df.subtree_com[hull], atol=1e-15)
    # The same wrist motors and the same screw command range.
    for name in (*N.WRIST_MOTORS, N.SCREW_MOTOR):
        a, af = _id(m, mujoco.mjtObj.mjOBJ_ACTUATOR, name), _id(full, mujoco.mjtObj.mjOBJ_ACTUATOR, name)
        assert np.array_equal(m.actuator_ctrlrange[a], full.actuator_ctrlrange[af])
    for name in N.WRIST_MOTORS:
        a, af = _id(m, mujoco.mjtObj.mjOBJ_ACTUATOR, name), _id(full, mujoco.mjtObj.mjOBJ_ACTUATOR, name)
        for field in ("actuator_gainprm", "actuator_biasprm", "actuator_dynprm",
                      "actuator_gear", "actuator_forcerange"):
            assert np.array_equal(getattr(m, field)[a], getattr(full, field)[af]), field


def test_the_screw_motor_is_an_exact_torque_pair_between_screw_and_hull(fast_model):
    """Its moment is (J_screw - J_hull)^T n on any state: a torque tau n on the screw and
    -tau n on the hull, nothing on the duct or the wrist; its velocity is the screw's spin
    relative to the hull, (w_screw - w_hull) . n."""
    m = fast_model
    d = mujoco.MjData(m)
    rng = np.random.default_rng(5)
    hull = _id(m, mujoco.mjtObj.mjOBJ_BODY, N.HULL)
    screw = _id(m, mujoco.mjtObj.mjOBJ_BODY, N.SCREW)
    site = _id(m, mujoco.mjtObj.mjOBJ_SITE, N.SCREW_CENTRE)
    motor = _id(m, mujoco.mjtObj.mjOBJ_ACTUATOR, N.SCREW_MOTOR)
    Jh, Js = np.zeros((3, m.nv)), np.zeros((3, m.nv))
    for _ in range(20):
        d.qpos[:] = m.qpos0 + rng.normal(0.0, 0.3, m.nq)
        mujoco.mj_normalizeQuat(m, d.qpos)
        d.qvel[:] = rng.normal(0.0, 1.0, m.nv)
        mujoco.mj_forward(m, d)
        n = d.site_xmat[site].reshape(3, 3)[:, 2]
        mujoco.mj_jacBody(m, d, None, Jh, hull)
        mujoco.mj_jacBody(m, d, None, Js, screw)
        want = (Js - Jh).T @ n
        moment = np.zeros(m.nv)
        a, k = d.moment_rowadr[motor], d.moment_rownnz[motor]
        moment[d.moment_colind[a:a + k]] = d.actuator_moment[a:a + k]
        assert np.allclose(moment, want, atol=1e-12)
        assert d.actuator_velocity[motor] == pytest.approx(want @ d.qvel, abs=1e-12)
        # The hull's free joint gets nothing: the pair is internal.
        assert np.allclose(moment[:6], 0.0, atol=1e-15)


def test_the_speed_servo_gain_and_filter_come_from_the_drive_parameters(fast_params, fast_model):
    p = fast_params.drive
    m = fast_model
    a = _id(m, mujoco.mjtObj.mjOBJ_ACTUATOR, N.SCREW_MOTOR)
    kv = fast_drive_gain(fast_params)
    # droop 1e-3 of the rated speed at the torque limit
    assert kv == pytest.approx(p.max_torque / (1e-3 * p.rated_speed_rpm * 2 * math.pi / 60))
    assert m.actuator_gainprm[a, 0] == kv and list(m.actuator_biasprm[a, :3]) == [0, 0, -kv]
    assert m.actuator_dyntype[a] == mujoco.mjtDyn.mjDYN_FILTEREXACT
    assert m.actuator_dynprm[a, 0] == fast_drive_lag(fast_params)
    assert fast_drive_lag(fast_params) == pytest.approx(2 / (2 * math.pi * p.speed_loop_hz))
    assert not m.actuator_forcelimited[a]  # see _fast_drive: a clamp would limit-cycle


# --------------------------------------------------------------------------------------
# The simulator's read-outs
# --------------------------------------------------------------------------------------
def test_the_simulator_keeps_the_names_the_loop_reads(fast_params):
    with Simulator(fast_params) as sim:
        assert sim.fidelity == "fast" and sim.model.nv == 16
        assert sim._vadr[N.SHAFT_JOINT] == sim._vadr[N.SCREW_JOINT]
        assert sim._qadr[N.SHAFT_JOINT] == sim._qadr[N.SCREW_JOINT]
        assert N.CROSS_JOINT not in sim._vadr and len(sim.passive_dof) == 6
        for name in (N.SHAFT, N.CROSS, N.YOKE):
            assert sim.body_ids[name] >= 0
        R = sim.set_wrist(sim.wrist.ik(_tilted(0.3, 0.2)), shaft=1.0)
        assert np.allclose(R, _tilted(0.3, 0.2), atol=1e-9)
        assert sim.data.qpos[sim._qadr[N.SCREW_JOINT]] == 1.0
        angles = sim.closure_angles()
        assert angles[2] == 0.0 and angles[:2].max() < 1e-10
        assert sim.weld_rotation_errors()[2] == 0.0
    full = Simulator()
    with pytest.raises(ValueError, match="fidelity"):
        Simulator(fast_params, model=full.model)
    full.close()


def _tilted(a, b):
    from auv_mj.base.frames import rot_x, rot_y

    return rot_x(a) @ rot_y(b)


def test_shaft_speed_and_motor_torque_read_the_motor_in_both_models(fast_params):
    rng = np.random.default_rng(3)
    with Simulator() as full:  # bit-identical to the data in the full model
        full.data.ctrl[full.screw_motor_id] = 80.0
        full.step(50)
        assert full.shaft_speed() == float(full.data.qvel[full._vadr[N.SHAFT_JOINT]])
        assert full.screw_motor_torque() == float(full.data.actuator_force[full.screw_motor_id])
    with Simulator(fast_params) as sim:
        m, d = sim.model, sim.data
        hull, screw = sim.body_ids[N.HULL], sim.body_ids[N.SCREW]
        d.qvel[:] = rng.normal(0.0, 1.0, m.nv)
        mujoco.mj_forward(m, d)
        w = np.zeros(6)
        mujoco.mj_objectVelocity(m, d, mujoco.mjtObj.mjOBJ_BODY, screw, w, 0)
        ws = w[:3].copy()
        mujoco.mj_objectVelocity(m, d, mujoco.mjtObj.mjOBJ_BODY, hull, w, 0)
        n = d.xmat[screw].reshape(3, 3)[:, 2]
        assert sim.shaft_speed() == pytest.approx(float((ws - w[:3]) @ n), abs=1e-12)


def test_the_fast_drive_holds_its_speed_with_the_droop_it_is_built_for(fast_params):
    """Clamped hull in the paper's 1 m/s stream: from rest to 1000 rpm and back through
    zero to -1000 rpm. The speed settles at the command less Q / kv (no limit cycle: the
    torque is not clamped), and the motor's torque then equals the water's torque on the
    screw (the hull holds the reaction)."""
    from auv_mj.physics.water import Current

    env = Environment(current=Current(velocity=(-1.0, 0.0, 0.0)))
    with Simulator(fast_params, clamped=True, environment=env) as sim:
        kv = fast_drive_gain(fast_params)
        i = sim.screw_motor_id
        for target in (104.72, -104.72):
            sim.data.ctrl[i] = target
            sim.step(400)
            speeds = []
            for _ in range(100):
                sim.step(1)
                speeds.append(sim.shaft_speed())
            q = float(sim.force_terms()["screw_torque"])  # the water's torque on the screw
            tau = sim.screw_motor_torque()
            # steady: the servo's torque is the load, to 1e-6 of it (the hook's torque
            # is the step's start state's, the motor's the step's end's: measured 7e-9
            # apart); B-series at the paper's operating point: 2.67 N m ahead
            assert tau == pytest.approx(q, rel=1e-6)
            assert 2.0 < abs(q) < fast_params.drive.max_torque
            # the droop Q / kv (the full model's PI has none: docs) and no ripple: the
            # speed only settles on, by about 1.5e-8 rad/s a step
            assert np.ptp(speeds) < 1e-5
            assert speeds[-1] == pytest.approx(target - q / kv, abs=1e-6)  # measured 3e-10


def test_spinning_up_conserves_the_vehicles_angular_momentum(fast_params):
    """The motor's torque and its reaction are an internal pair: with no water and no
    gravity the free vehicle's angular momentum stays zero while the screw spins up and
    the hull rolls the other way. Bound: 1e-4 of the screw's momentum (implicitfast is
    first order and leaves the Coriolis terms out of its implicit part, so momentum is
    kept to O(dt), not exactly; measured 1.2e-5 after 0.3 s). A torque with its
    reaction anywhere outside the vehicle would leave all of it, 1e4 times the bound."""
    with Simulator(fast_params) as sim:
        sim.model.opt.gravity[:] = 0.0
        sim.data.ctrl[sim.screw_motor_id] = 100.0
        sim.step(300)
        assert sim.data.qvel[3] < -1e-3  # the hull rolls against the screw
        mujoco.mj_subtreeVel(sim.model, sim.data)
        L = sim.data.subtree_angmom[sim.body_ids[N.HULL]]
        J = 6e-4  # kg m^2, the screw's own spin inertia: its momentum is J * 100
        assert np.abs(L).max() < 1e-4 * J * 100.0


# --------------------------------------------------------------------------------------
# Scenarios and environments select it
# --------------------------------------------------------------------------------------
def _scenario_file(tmp_path, extra: str):
    text = (paths.scenarios_dir() / "smoke.toml").read_text()
    head, rest = text.split("\n[", 1)
    path = tmp_path / "s.toml"
    path.write_text(head + "\n" + extra + "\n\n[" + rest)
    return path


def test_a_scenario_selects_the_fast_fidelity_and_keeps_it_when_resolved(tmp_path):
    from auv_mj.run.loader import load_scenario, scenario_from_dict
    from auv_mj.run.tomlio import resolved_dict

    sc = load_scenario(_scenario_file(tmp_path, 'fidelity = "fast"'))
    assert sc.fidelity == "fast" and sc.params.simulation.fidelity == "fast"
    assert sc.vehicle.overrides["simulation.fidelity"] == "fast"
    again = scenario_from_dict(resolved_dict(sc), sc.path)
    assert again == sc and again.fidelity == "fast"
    assert load_scenario(paths.scenarios_dir() / "smoke.toml").fidelity == "full"


@pytest.mark.parametrize("extra,message", [
    ('fidelity = "quick"', 'fidelity = "quick": expected one of "full", "fast"'),
    ("fidelity = 2", "fidelity = 2: expected a string"),
    ('fidelity = "fast"\n[vehicle.overrides]\n"simulation.fidelity" = "full"',
     'fidelity = "fast": expected the same as vehicle.overrides simulation.fidelity = "full"'),
])
def test_auv_mj_check_refuses_a_bad_fidelity_with_one_line_and_exit_2(tmp_path, capsys,
                                                                       extra, message):
    from auv_mj.cli import main

    path = _scenario_file(tmp_path, extra)
    assert main(["check", str(path)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and str(path) in err and message in err


def test_an_environment_loads_the_fast_model_from_task_kwargs():
    from auv_mj import envs

    env = envs.load("cancel_roll", task_kwargs={"random": 1, "time_limit": 0.5,
                                                "fidelity": "fast"})
    try:
        ph = env.physics
        assert ph.sim.fidelity == "fast" and ph.model.ptr.nv == 16
        ts = env.reset()
        # the episode's initial screw speed is the motor's, with no start-up transient
        assert ph.screw_speed() == pytest.approx(ts.observation["screw_speed"][0])
        assert ph.screw_speed() == pytest.approx(ph.screw_command(), abs=1e-9)
        start = ph.screw_speed()
        ph.step(20)  # the same command: the speed holds (less the droop, Q / kv)
        assert abs(ph.screw_speed() - start) < 0.05
        while not ts.last():
            ts = env.step(np.zeros(3))
        assert env.task.fault is None
        assert abs(ph.screw_speed() - ph.screw_command()) < 0.05 * abs(ph.screw_command())
    finally:
        env.close()
    with pytest.raises(ValueError, match="fidelity = 'quick': expected one of 'full', 'fast'"):
        envs.load("hold_attitude", task_kwargs={"fidelity": "quick"})


# --------------------------------------------------------------------------------------
# Agreement with the full model (docs/fidelity-fast.md, "Validation")
# --------------------------------------------------------------------------------------
# metric -> (absolute, relative tolerance, reason): the fast model agrees where
# |fast - full| <= absolute + relative * |full|. The figures quoted are the largest
# differences over the bundled scenarios at full length (benchmarks/fidelity_fast.py,
# re-measured at a991404 with the appendages' buoyancy on; docs/fidelity-fast.md). "Within
# a model" figures: the same guided mission run again with the initial speed changed by
# 1e-9 and 1e-6 m/s (docs/fidelity-fast.md, "How reproducible the guided figures are"),
# which bounds how closely two models can agree on a figure set by the turns.
# Not here, because the fast model leaves out what sets them: the total thrust-axis
# error (rms_thrust_error_deg, max_thrust_error_deg: the Cardan's 2/rev torque and
# bending moment on the duct nearly triple the full paper mission's, 0.073 deg with the
# screw off and 0.196 with it on, where the fast model gives 0.067), the peak tracking
# error and condition number (extremes of the saturated wrist in the guided turns), the
# closures (bounded below on their own).
TOLERANCES: dict[str, tuple[float, float, str]] = {
    "mean_speed_m_s": (0.0, 0.005,
        ("the droop Q / kv slows the screw by 0.05 %; implicitfast and the dropped 2/rev"
        " ripple do the rest: at most 0.19 % (tight_turn)")),
    "final_speed_m_s": (0.01, 0.005,
        ("as the mean, at one instant of a guided mission's speed loop: at most 0.38 %"
        " (tight_turn)")),
    "distance_m": (0.0, 0.005, "follows the speed: at most 0.20 % (tight_turn)"),
    "max_depth_change_m": (0.05, 0.05,
        ("the timed runs have no depth control and drift with the hull's trim;"
        " implicitfast's first-order error shifts the drift (straight_1000rpm: 0.616 m"
        " at 1 ms, 0.633 m at 0.5 ms, full 0.640 m): 0.069 m of 0.743 (cross_current),"
        " 0.25 m of 6.26 (turn)")),
    "heading_change_deg": (1.0, 0.05,
        ("wrapped to +-180 deg: the turn's -90 deg is -450 deg unwrapped, and its 3.4 deg"
        " difference 0.8 % of the turn; the others within 0.12 deg")),
    "max_lateral_offset_m": (0.05, 0.02,
        "0.20 m of 23.3 (turn, 0.85 %), 0.06 m of 19.1 (tight_turn)"),
    "max_abs_roll_deg": (0.2, 0.1,
        ("the guided missions' peak roll, in the turns where the wrist saturates: 0.37 deg"
        " of 2.16 (survey_still); the timed runs within 0.014 deg")),
    "mean_roll_deg": (0.05, 0.0,
        ("the screw torque's heel, the same torque pair about the roll axis: at most"
        " 0.014 deg (paper_mission_free)")),
    "max_abs_pitch_deg": (0.4, 0.05,
        ("in a guided mission the peak is one transient of a turn, where the wrist works"
        " at the cone's edge with its motors clamped and the thrust axis swings by"
        " degrees (max_thrust_error_deg 12.0 full, 16.6 fast in survey_still, not held);"
        " with the duct's buoyancy the pitch the duct's weight gave is gone and the peak,"
        " 0.2-0.9 deg, is that transient: within a model it moves by 0.30 deg (full,"
        " survey_still: 0.56 to 0.86) and 0.39 (fast: 0.48 to 0.88), so the floor is the"
        " peak's own reproducibility, 0.4 deg. Measured: 0.32 deg of 0.56"
        " (survey_still), 0.14 of 0.54 (survey_cross_current); the timed runs 0.22 deg"
        " of 5.2 (turn, 4.2 %)")),
    "final_screw_speed_rad_s": (0.1, 0.005,
        ("the full model's shaft swings with the Cardan's 2/rev ripple (+-0.46 rad/s at 10"
        " deg of tilt), which the last sample catches anywhere, and the droop: 0.38 rad/s"
        " of 104.3 (turn)")),
    "rms_axis_error_deg": (0.01, 0.35,
        ("the same error's part out of the ideal plane: 45 % less (turn, 0.010 of 0.022"
        " deg), 34 % less (survey_cross_current) to 0.7 % more (depth_step)")),
    "max_servo_current_a": (0.5, 0.0,
        ("the wrist motors' peak current, both at the 15 A limit in the guided missions:"
        " at most 0.26 A apart (paper_mission_free)")),
    "servo_saturation_fraction": (0.03, 0.25,
        ("the wrist clamps in the guided turns; the fast one clamps less in each mission:"
        " the Cardan's bending moment on the duct (Q tan(beta/2), 0.14 N m at the cone's"
        " edge at the turns' 0.35 N m of screw torque) and its 2/rev ripple load the full"
        " model's motors, a small part of their load while they held the duct's weight"
        " (0.87 N m at the edge) and most of it now that its buoyancy leaves 0.10 N m"
        " (fidelity_fast.py --drive: the held wrist's currents 0.2 A apart at 20 deg, of"
        " 0.3 A), so the difference grows with the clamping: 0.032 of 0.151 (tight_turn,"
        " 21 %), 0.020 of 0.127 (survey_cross_current); within the fast model the"
        " tight turn's fraction moves by 0.025 (0.094 to 0.119); the floor, 0.03, is the"
        " surveys' before the buoyancy (0.019 apart)")),
    "mean_duct_rate_rpm": (1.0, 0.1,
        "the trim's duct spin: 0.49 rpm of 18.1 (survey_cross_current)"),
    # guided missions
    "cross_track_rms_m": (0.01, 0.05, "0.0072 m of 0.25 (survey_cross_current)"),
    "cross_track_max_m": (0.05, 0.1, "0.014 m of 0.76 (survey_cross_current)"),
    "depth_error_rms_m": (0.002, 0.05, "0.0005 m of 0.005 (survey_still)"),
    "heading_error_rms_deg": (0.1, 0.03,
        "0.20 deg of 39.0 (tight_turn), 0.090 deg of 5.93 (survey_cross_current)"),
    "roll_rms_deg": (0.05, 0.03, "0.038 deg of 0.52 (survey_cross_current)"),
    "speed_error_rms_m_s": (0.005, 0.05, "0.0045 m/s of 0.168 (tight_turn)"),
    "time_to_complete_s": (0.5, 0.0, "at most 0.06 s (survey_still)"),
    "step_rise_max_s": (0.2, 0.03, "0.10 s of 6.22 (tight_turn)"),
    "step_overshoot_max_pct": (0.2, 0.0, "0.0007 points (depth_step)"),
    "screw_energy_j": (0.0, 0.15,
        ("the full model's Cardan bending moment does work on the moving wrist, and its"
        " 2/rev torque ripple drives the motor's power below zero at low load, which the"
        " metric (power drawn only) does not credit back: 11.2 % less (tight_turn), 0.25 %"
        " in depth_step (little steering)")),
    "servo_energy_j": (0.0, 0.15,
        ("the wrist motors' side of the same exchange, and their clamping in the turns"
        " (servo_saturation_fraction): 8.6 % less (survey_cross_current; within the fast"
        " model 2021 to 2270 J) to 4.2 % more (tight_turn)")),
}

MAX_FAST_WRIST_CLOSURE = 2e-4
"""rad: the fast model's own bound on its wrist closures (it has no drive closure):
implicitfast's first-order closures, and the stiff speed servo's explicit force on a step
of the screw command, 1.1e-4 rad at the start of the guided missions (the full model
holds 4e-6; the run's health check stops at 0.019)."""


def within(metric: str, full: float, fast: float) -> bool:
    """The fast value agrees with the full one to :data:`TOLERANCES`' bound."""
    a, r, _ = TOLERANCES[metric]
    if math.isnan(full) and math.isnan(fast):
        return True  # undefined in both (e.g. a step metric without a step)
    return abs(fast - full) <= a + r * abs(full)


def _metrics(name: str, fidelity: str, duration: float | None) -> dict[str, float]:
    """A bundled scenario's summary metrics at one fidelity (as benchmarks/fidelity_fast.py
    and a run folder's summary compute them)."""
    from auv_mj.run.loader import bundled_scenarios, load_scenario
    from auv_mj.run.loop import simulate
    from auv_mj.run.metrics import STEP_CHANNELS, compute_metrics, guidance_metrics

    path = next(p for p in bundled_scenarios() if p.stem == name)
    sc = load_scenario(path, duration=duration, rerun=False, report=False)
    sc = sc.replace(params=with_overrides(sc.params, {"simulation.fidelity": fidelity}))
    result = simulate(sc)
    series = result.series()
    out = compute_metrics(series)
    if result.mission_log is not None:
        out.update(guidance_metrics(result.mission_log, series,
                                    steps=STEP_CHANNELS.get(sc.guided.type)))
    return out


def _assert_agree(name: str, duration: float | None) -> None:
    full, fast = _metrics(name, "full", duration), _metrics(name, "fast", duration)
    bad = [f"{k}: full {full[k]:.6g}, fast {fast[k]:.6g} (tolerance {TOLERANCES[k][0]:g}"
           f" + {TOLERANCES[k][1]:g} x |full|: {TOLERANCES[k][2]})"
           for k in TOLERANCES if k in full and not within(k, full[k], fast[k])]
    assert not bad, f"{name}: " + "; ".join(bad)
    assert fast["max_closure_drive_rad"] == 0.0  # there is no drive loop
    assert fast["max_closure_wrist_rad"] <= MAX_FAST_WRIST_CLOSURE


def test_every_tolerance_has_a_reason_and_names_a_metric():
    from auv_mj.run.metrics import GUIDANCE_METRICS, METRICS

    for k, (a, r, why) in TOLERANCES.items():
        assert k in METRICS or k in GUIDANCE_METRICS, k
        assert a >= 0.0 and 0.0 <= r < 1.0 and len(why) > 15, k
    assert within("mean_speed_m_s", 2.0, 2.0099) and not within("mean_speed_m_s", 2.0, 2.011)


@pytest.mark.parametrize("name,duration", [("smoke", None), ("paper_mission_free", 3.0)])
def test_the_fast_fidelity_agrees_with_the_full_model_on_short_runs(name, duration):
    """The smoke scenario whole (2 s: everything at once, coning thrust, duct spin, the
    screw's spin-up) and 3 s of the free paper mission (20 deg of tilt at 0.2 Hz, -60 rpm
    of duct spin, 1000 rpm): both models, every tolerance above."""
    _assert_agree(name, duration)


def _bundled_names():
    from auv_mj.run.loader import bundled_scenarios

    return [p.stem for p in bundled_scenarios()]


@pytest.mark.slow
@pytest.mark.parametrize("name", _bundled_names())
def test_the_fast_fidelity_agrees_with_the_full_model_on_every_bundled_scenario(name):
    """Each bundled scenario at its full length in both models (about 2 CPU minutes in
    all on the 2-core machine with the compiled loop)."""
    _assert_agree(name, None)
