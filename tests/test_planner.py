"""Path planning (issue 4 item 3): thrust direction and duct spin -> actuator set-points.

The planner's fast kernels are checked against the wrist's reference implementation,
its differenced feed-forward against the analytic Jacobian rate J^-1 omega, its limits
(tilt, dexterity, branch) on commands beyond the reachable cone, and the two spin modes
against their definitions. The sweep at the end runs the whole loop (planner, servo,
MuJoCo) through and beyond the cone.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from auv_mj.base import frames
from auv_mj.base.frames import rot_y, rot_z
from auv_mj.control.planner import AxisPlaneError, TimeScaling, WristPlanner
from auv_mj.kinematics import wrist as wk
from auv_mj.kinematics.kernels import condition_number, jacobian_fast, orientation_fast
from auv_mj.model.geometry import VehicleGeometry
from auv_mj.run.loader import scenario_from_dict
from auv_mj.run.loop import simulate
from auv_mj.run.metrics import compute_metrics


@pytest.fixture(scope="module")
def wrist(params):
    return VehicleGeometry.from_params(params).wrist


def test_fast_kernels_match_the_wrist(wrist):
    rng = np.random.default_rng(4)
    for _ in range(200):
        dr, dd, s = rng.uniform(-0.5, 0.5, 3)
        R = orientation_fast(dr, dd, s)
        assert np.abs(R - frames.orientation(dr, dd, s)).max() < 1e-14
        theta = wrist.ik(R)
        assert condition_number(wrist, theta, R) == pytest.approx(
            wrist.condition_number(theta, R), rel=1e-10)
        assert np.abs(jacobian_fast(wrist, theta, R) - wrist.jacobian(theta, R)).max() < 1e-13
    # At home kappa = sqrt(2) tan(alpha1) (docs/physics.md 2.4).
    k0 = condition_number(wrist, wrist.home_theta(), np.eye(3))
    assert k0 == pytest.approx(math.sqrt(2) * math.tan(wrist.alpha1), rel=1e-12)


def _law(t):
    """A smooth command: pan and tilt sinusoids, 1 rev/s spin (rad)."""
    return (math.radians(15) * math.sin(2 * math.pi * 0.3 * t),
            math.radians(25) * math.sin(2 * math.pi * 0.2 * t + 0.4),
            2 * math.pi * t + 0.3 * math.sin(2 * math.pi * 0.5 * t))


def _law_rates(t):
    """d/dt of _law."""
    return (math.radians(15) * 2 * math.pi * 0.3 * math.cos(2 * math.pi * 0.3 * t),
            math.radians(25) * 2 * math.pi * 0.2 * math.cos(2 * math.pi * 0.2 * t + 0.4),
            2 * math.pi + 0.3 * 2 * math.pi * 0.5 * math.cos(2 * math.pi * 0.5 * t))


def _omega_axis(dr, dd, rates):
    """Angular velocity (in W) of orientation(dr, dd, spin) = B^T Rz(dr) Ry(-dd) Rx(s) B."""
    drd, ddd, sd = rates
    z, y, x = np.eye(3)[2], np.eye(3)[1], np.eye(3)[0]
    w_b = z * drd + rot_z(dr) @ y * (-ddd) + rot_z(dr) @ rot_y(-dd) @ x * sd
    return frames.R_BODY_WRIST.T @ w_b


def test_differenced_rates_match_the_analytic_jacobian_rate(wrist):
    """theta' = J^-1 omega with omega from the command's analytic derivatives."""
    p = WristPlanner(wrist, step=1e-3)
    p.reset(wrist.ik(wrist.orientation(*_law(0.0))))
    sps, rates = [], []
    for k in range(0, 3000):
        t = k * 1e-3
        sp = p.plan(t, _law)
        dr, dd, _ = _law(t)
        w = _omega_axis(dr, dd, _law_rates(t))
        rates.append(np.linalg.solve(wrist.jacobian(sp.theta, sp.R), w))
        sps.append(sp)
        assert not (sp.saturated or sp.rate_limited or sp.branch_reset)
    rates = np.array(rates)
    worst_rate = max(float(np.abs(sp.rate - r).max()) for sp, r in zip(sps, rates))
    acc = (rates[2:] - rates[:-2]) / 2e-3  # central difference of the analytic rates
    worst_acc = max(float(np.abs(sp.accel - a).max()) for sp, a in zip(sps[1:-1], acc))
    assert worst_rate < 1e-4  # measured 3e-6 rad/s (rates up to 9 rad/s)
    assert worst_acc < 5e-3  # rad/s^2 (accelerations up to 20 rad/s^2)


def test_paper_spin_mode_adds_the_same_angle_and_precesses_the_tilted_axis(wrist):
    axis = WristPlanner(wrist, spin_mode="axis")
    paper = WristPlanner(wrist, spin_mode="paper")
    spin = math.radians(50)
    # At zero tilt the two modes coincide.
    R0 = axis.desired(0.0, 0.0, spin)
    assert np.allclose(R0, paper.desired(0.0, 0.0, spin), atol=1e-14)
    # Tilted: paper mode = the same angle on every actuator; the axis precesses.
    dr, dd = 0.0, math.radians(20)
    base = wrist.ik(frames.orientation(dr, dd, 0.0))
    theta_paper = wrist.ik(paper.desired(dr, dd, spin), prev=base)
    assert np.allclose(theta_paper - base, spin, atol=1e-12)
    n_axis = axis.desired(dr, dd, spin)[:, 2]
    n_paper = paper.desired(dr, dd, spin)[:, 2]
    assert np.allclose(n_axis, frames.orientation(dr, dd, 0.0)[:, 2], atol=1e-14)  # unmoved
    moved = math.degrees(math.acos(float(n_axis @ n_paper)))
    # a rotation by the spin about z_W of an axis 20 deg off it
    assert moved == pytest.approx(math.degrees(2 * math.asin(math.sin(dd) * math.sin(spin / 2))),
                                  rel=1e-9)
    # The planner reports the intended thrust direction beside the precessing one.
    sp = paper.plan(0.0, lambda t: (dr, dd, spin))
    assert np.allclose(sp.R_desired, frames.orientation(dr, dd, spin), atol=1e-14)


@pytest.mark.parametrize("tilt_deg", [44.5, 50.0, 70.0, 89.0, 120.0])
def test_commands_beyond_the_cone_are_limited_never_singular(wrist, tilt_deg):
    p = WristPlanner(wrist)
    for b in np.linspace(0.0, 2 * math.pi, 13):
        R = wk.from_tilt_torsion(0.7, math.radians(tilt_deg), b)
        R_lim, theta, tilt_lim, dex_lim, kappa, reset = p.limit(R, wrist.home_theta())
        assert tilt_lim and math.isfinite(kappa) and kappa <= p.max_condition
        assert wk.tilt(R_lim) <= wrist.max_tilt + 1e-12
        assert np.all(np.isfinite(theta))
        # the working mode, whichever root was nearest the start (a jump from home)
        _, bdiag = wrist.constraint_matrices(theta, R_lim)
        assert all(bi * -wrist.mode > 0 for bi in bdiag)
        assert np.abs(wrist.fk(theta, guess=R_lim) - R_lim).max() < 1e-9


def test_dexterity_guard_bisects_the_tilt_down_to_the_bound(wrist):
    p = WristPlanner(wrist, max_condition=2.3)
    R = wk.from_tilt_torsion(0.2, math.radians(40.0), 1.0)  # below the soft tilt zone
    # the pose breaks the bound, so the guard must act (2.62 there)
    assert condition_number(wrist, wrist.ik(R), R) > p.max_condition
    R_lim, theta, tilt_lim, dex_lim, kappa, _ = p.limit(R, wrist.home_theta())
    assert dex_lim and not tilt_lim
    assert kappa == pytest.approx(2.3, rel=1e-6)
    a, psi, b = wk.tilt_torsion(R_lim)
    assert (a, b) == pytest.approx((0.2, 1.0), abs=1e-12)  # same azimuth and spin
    assert psi < math.radians(40.0)
    with pytest.raises(ValueError, match="more than the condition number at home"):
        WristPlanner(wrist, max_condition=1.2)


def test_branch_rule_unwraps_and_a_command_step_is_clipped(wrist):
    p = WristPlanner(wrist, step=1e-3, max_rate=10.0, max_accel=50.0)  # clip 2x
    # Three whole turns of spin about the untilted axis: every actuator +6 pi.
    theta0 = p.theta.copy()
    for k in range(1, 3001):
        sp = p.plan(k * 1e-3, lambda t: (0.0, 0.0, 2 * math.pi * t))
    assert np.allclose(sp.theta - theta0, 6 * math.pi, atol=1e-9)
    # A step in the command feeds forward no impulse beyond the clips.
    sp = p.plan(3.001, lambda t: (0.0, math.radians(30) if t > 3.001 - 1e-9 else 0.0, 0.0))
    assert sp.rate_limited and np.abs(sp.rate).max() <= 20.0


def test_axis_plane_error_of_a_planar_swing():
    e = AxisPlaneError()
    n_ref = np.array([math.sin(0.2), 0.0, math.cos(0.2)])  # swinging in the x-z plane
    rate = np.array([math.cos(0.2), 0.0, -math.sin(0.2)])
    off = np.array([math.sin(0.2) * math.cos(0.01), math.sin(0.01), math.cos(0.2) * math.cos(0.01)])
    perp, along = e(n_ref, rate, off / np.linalg.norm(off))
    assert abs(perp) == pytest.approx(math.degrees(0.01), rel=1e-3)
    assert abs(along) < 1e-3
    # The sign is kept through a reversal (the rate flips) and while at rest.
    perp2, _ = e(n_ref, -rate, off / np.linalg.norm(off))
    perp3, _ = e(n_ref, 0 * rate, off / np.linalg.norm(off))
    assert perp2 == pytest.approx(perp) and perp3 == pytest.approx(perp)
    lag = np.array([math.sin(0.21), 0.0, math.cos(0.21)])
    assert e(n_ref, rate, lag)[1] == pytest.approx(math.degrees(0.01), rel=1e-6)


# -- the time-scaling governor ------------------------------------------------------
_MAX_RATE, _MAX_ACCEL = 12.0, 30.0  # rad/s, rad/s^2: the runner's figures for Table I


def _coning(amplitude_deg, cone_hz, spin_rpm):
    a, w, ws = math.radians(amplitude_deg), 2 * math.pi * cone_hz, spin_rpm * math.pi / 30
    return lambda t: (a * math.sin(w * t), a * math.cos(w * t), ws * t)


def test_the_governor_leaves_a_feasible_command_alone(wrist):
    """The paper's mission law (20 deg at 0.2 Hz, duct at -60 rpm) asks 8 rad/s and
    12 rad/s^2 of the joints, within the governor's fractions: its set-points are
    the plain planner's, bit for bit, on the mission clock = real time."""
    a, w = math.radians(20.0), 2 * math.pi * 0.2
    command = lambda t: (0.0, a * math.sin(w * t), -2 * math.pi * t)  # noqa: E731
    plain = WristPlanner(wrist, max_rate=_MAX_RATE, max_accel=_MAX_ACCEL)
    gov = WristPlanner(wrist, max_rate=_MAX_RATE, max_accel=_MAX_ACCEL,
                       governor=TimeScaling())
    for k in range(1, 5001):
        p, g = plain.plan(k * 1e-3, command), gov.plan(k * 1e-3, command)
        assert np.array_equal(p.theta, g.theta) and np.array_equal(p.rate, g.rate)
        assert np.array_equal(p.accel, g.accel)
        assert g.mission_time == g.t and g.speed == 1.0 and not g.governed
    assert gov.lag == 0.0


@pytest.mark.parametrize("amplitude_deg, cone_hz, spin_rpm", [(44.0, 0.25, 20.0),
                                                               (60.0, 0.5, 60.0)])
def test_the_governor_slows_an_infeasible_command_along_its_path(wrist, amplitude_deg,
                                                                 cone_hz, spin_rpm):
    """Coning at the tilt limit with the duct spinning asks the joints several times
    the current-limited acceleration (the plain planner flags it and clips its
    feed-forward). Governed, the set-points are still the limited command, each at
    its own mission time, but the mission clock slows: the joints' rate and
    acceleration stay within the fractions. Tolerance: the rate within
    ``rate_fraction``; the acceleration within (``accel_fraction`` +
    ``brake_fraction``) of the limit (the path's curvature plus the change of pace)
    plus 5 %, for dips of the cap between the 5 ms look-ahead samples (measured
    peaks 27.1 and 27.3 rad/s^2 against 28.5; with 10 ms samples 27.3 and 30.0)."""
    command = _coning(amplitude_deg, cone_hz, spin_rpm)
    ts = TimeScaling()
    plain = WristPlanner(wrist, max_rate=_MAX_RATE, max_accel=_MAX_ACCEL)
    gov = WristPlanner(wrist, max_rate=_MAX_RATE, max_accel=_MAX_ACCEL, governor=ts)
    flagged, rates, accels, lags, paces = 0, [], [], [], []
    for k in range(1, 8001):
        t = k * 1e-3
        flagged += plain.plan(t, command).rate_limited
        sp = gov.plan(t, command)
        R, theta, *_ = gov.limit(gov.desired(*command(sp.mission_time)), sp.theta)
        assert np.allclose(sp.R, R, atol=1e-12) and np.allclose(sp.theta, theta, atol=1e-12)
        rates.append(np.abs(sp.rate).max())
        accels.append(np.abs(sp.accel).max())
        lags.append(t - sp.mission_time)
        paces.append(sp.speed)
        assert not sp.rate_limited
    assert flagged > 1000  # the plain planner asks too much for much of the run
    assert max(rates) <= ts.rate_fraction * _MAX_RATE
    assert max(accels) <= 1.05 * (ts.accel_fraction + ts.brake_fraction) * _MAX_ACCEL
    assert np.all(np.diff(lags) >= -1e-12)  # the lag is kept, never made up
    assert min(paces) >= ts.min_speed and max(paces) <= 1.0
    assert 0.1 < np.mean(paces) < 0.9  # slowed, and still going
    with pytest.raises(ValueError, match="accel_fraction = 0: expected a number > 0 and <= 1"):
        TimeScaling(accel_fraction=0)


def _sweep(tmp_path, amplitude_deg, cone_hz, spin_rpm, duration, governor=None):
    data = {
        "schema_version": 1, "name": "sweep", "description": "tilt sweep",
        "duration_s": duration, "clamped": True,
        "controller": {"governor": governor or {}},
        "mission": {"command": [
            {"t": 0.0, "screw_rpm": 600.0, "duct_spin_rpm": spin_rpm,
             "delta_r_deg": {"amplitude": 0.0, "frequency_hz": cone_hz}},
            {"t": 0.01, "ramp_s": 3.0,
             "delta_r_deg": {"amplitude": amplitude_deg, "frequency_hz": cone_hz},
             "delta_d_deg": {"amplitude": amplitude_deg, "frequency_hz": cone_hz,
                             "phase_deg": 90.0}},
        ]},
        "output": {"log_rate_hz": 100.0, "rerun": False, "report": False},
    }
    sc = scenario_from_dict(data, tmp_path / "sweep.toml")
    s = simulate(sc).series()
    return sc, s, compute_metrics(s)


def test_sweep_through_and_beyond_the_reachable_cone(tmp_path):
    """The issue's sweep: the commanded tilt grows from 0 to 70 deg (beyond the 45 deg
    IK cone) in 3 s and stays there while its azimuth turns (0.1 Hz) and the duct spins
    (5 rpm), through the planner, the servo and MuJoCo (bench, water on, screw at
    600 rpm). No NaN (the runner raises on a non-finite state), no singular pose,
    commanded or reached, and the loops stay closed."""
    sc, s, m = _sweep(tmp_path, 70.0, 0.1, 5.0, 6.0)
    assert all(np.all(np.isfinite(v)) for k, v in s.items() if not k.startswith("force_"))
    assert m["saturation_fraction"] > 0.3  # it did run along the boundary
    assert m["max_condition_number"] <= sc.controller.max_condition  # commanded
    assert m["max_achieved_condition_number"] < 8.0  # reached (measured 5.5)
    assert m["rate_limited_fraction"] == 0.0 and m["servo_saturation_fraction"] == 0.0
    tilt = np.degrees(np.arccos(np.clip(s["thrust_axis_x"], -1.0, 1.0)))
    assert tilt.max() < 45.0  # the limit is 44 deg
    assert m["max_closure_wrist_rad"] < 1e-4
    assert m["max_closure_drive_rad"] < 1e-4


def test_fast_coning_at_the_limit_is_slowed_down_instead_of_saturating(tmp_path):
    """The sweep's command, four times faster on a four-times-faster spin (0.25 Hz,
    20 rpm) through the whole loop: without the governor the current-limited servo
    cannot follow, and its errors carry the mechanism 9 deg past the tilt limit
    towards a singular pose (measured: kappa 920, 53.4 deg, servo saturated 66 % of
    the time; kappa 1300 without the appendages' buoyancy, docs/fidelity.md 7). With
    it (the default) the mission runs later (lag 2.8 s after 8 s) and the reached pose
    stays within the dexterity bound (kappa 5.5, 44.1 deg)."""
    bounds = dict(kappa=8.0, tilt=45.0, saturated=0.02)
    sc, s, m = _sweep(tmp_path, 70.0, 0.25, 20.0, 8.0)
    tilt = np.degrees(np.arccos(np.clip(s["thrust_axis_x"], -1.0, 1.0)))
    assert m["max_achieved_condition_number"] < bounds["kappa"]
    assert tilt.max() < bounds["tilt"]
    assert m["servo_saturation_fraction"] < bounds["saturated"]  # measured 0.0025
    assert m["rate_limited_fraction"] == 0.0
    assert 1.0 < m["max_mission_lag_s"] < 6.0 and m["governed_fraction"] > 0.5
    assert m["max_closure_wrist_rad"] < 1e-4
    # The same run on the real-time clock: what the governor prevents.
    sc, s, m = _sweep(tmp_path, 70.0, 0.25, 20.0, 8.0, governor={"enabled": False})
    tilt = np.degrees(np.arccos(np.clip(s["thrust_axis_x"], -1.0, 1.0)))
    assert m["max_achieved_condition_number"] > 10 * bounds["kappa"]
    assert tilt.max() > bounds["tilt"] + 5.0
    assert m["servo_saturation_fraction"] > 0.3
    assert m["max_mission_lag_s"] == 0.0 and m["governed_fraction"] == 0.0
