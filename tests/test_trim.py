"""Trim (roll) control by the duct spin (issue 4 item 4, paper eq. 5.1).

The feed-forward solves the steady torque balance about the duct axis with the
hydrodynamic hook's own functions; the spins it finds are checked against the same
balance solved here with scipy on the independent formulas of
``tests/reference_physics.py`` (docs/physics.md 1 and 5), at the vehicle's
self-propulsion speed computed there too. The controller's signs, limits and
anti-windup are checked open loop; the free vehicle at 1000 rpm must then hold its
roll near zero, against the heel that the torque balance gives without trim
(``tests/test_straight_run.py``).
"""

from __future__ import annotations

import math
import tomllib

import numpy as np
import pytest
import reference_physics as ref
from scipy.optimize import brentq

from auv_mj.base import paths
from auv_mj.base.params import default_params, with_overrides
from auv_mj.control.trim import DuctTorqueModel, TrimController, TrimGains
from auv_mj.model.geometry import VehicleGeometry
from auv_mj.physics.forces import PlantCoefficients, duct_fin_torque
from auv_mj.run.loader import scenario_from_dict
from auv_mj.run.loop import build_simulator, simulate

N_REV = 1000.0 / 60.0
RPM = 2 * math.pi / 60


@pytest.fixture(scope="module")
def model(params):
    return DuctTorqueModel(PlantCoefficients.from_params(params, VehicleGeometry.from_params(params)))


@pytest.fixture(scope="module")
def u_free(params):
    """The free vehicle's speed at 1000 rpm, (1 - t) T = drag (reference_physics)."""
    return ref.self_propulsion_speed(params, N_REV)


def test_feedforward_cancels_the_torque_about_the_duct_axis(model, params, u_free):
    # 2.5 m/s and the free run's speed: where a spin within 12 rad/s balances the
    # torque (at 2 m/s, with the fins as a bounded cascade, none does any more)
    for u in (2.5, u_free):
        assert ref.trim_spin(params, N_REV, u, 12.0) is not None
        om, residual, sat = model.trim_spin(N_REV, u, 12.0)
        assert not sat and abs(residual) < 1e-9
        assert om < 0.0  # against the screw: counter-rotation
        # the root nearest zero: no sign change of the balance between 0 and it
        f = [model.net_torque(N_REV, u, x) for x in np.linspace(0.0, om, 200)[:-1]]
        assert all(v * f[0] > 0 for v in f)
        # The balance solved independently (scipy's brentq on reference_physics), to
        # the feed-forward's cache grid (it solves at the nearest grid point).
        tol = ref.ff_grid_tolerance(params, N_REV, u, 12.0)
        root = brentq(lambda x, u=u: model.net_torque(N_REV, u, x), om - 0.1, om + 0.1,
                      xtol=1e-12)
        assert om == pytest.approx(root, abs=tol)
        assert om == pytest.approx(ref.trim_spin(params, N_REV, u, 12.0), abs=tol)
    # At the free-running point the root lies inside the feed-forward's default search
    # range (ff_range_rpm), which is why a mission's straight legs need no feedback.
    om = ref.trim_spin(params, N_REV, u_free, 12.0)
    assert -TrimGains().ff_range_rpm * RPM < om < 0.0


def test_paper_point_needs_more_spin_than_60_rpm(params):
    """At the paper's u = 1 m/s (J = 0.24) even its K_Q = 0.015 needs about -87 rpm in
    this duct model; the B-series torque cannot be cancelled within 120 rpm. Both
    against the balance solved by reference_physics."""
    pp = with_overrides(params, {"screw.torque_model": "paper"})
    paper = DuctTorqueModel(PlantCoefficients.from_params(pp, VehicleGeometry.from_params(params)))
    om, residual, sat = paper.trim_spin(N_REV, 1.0, 12.57)
    expected = ref.trim_spin(pp, N_REV, 1.0, 12.57)
    assert expected < -60 * RPM  # more than 60 rpm (the title)
    assert not sat and om == pytest.approx(expected, abs=ref.ff_grid_tolerance(pp, N_REV, 1.0, 12.57))
    bseries = DuctTorqueModel(PlantCoefficients.from_params(params, VehicleGeometry.from_params(params)))
    om, residual, sat = bseries.trim_spin(N_REV, 1.0, 12.57)
    assert ref.trim_spin(params, N_REV, 1.0, 12.57) is None  # no balance in the range
    # The best it can do still leaves the screw's sense: the largest net torque over
    # the range (its end, where the counter-rotation is largest), to the cache grid's
    # effect on the torque (central differences of the reference in n and u).
    spins = np.linspace(-12.57, 12.57, 2515)
    net = [ref.net_duct_torque(params, N_REV, 1.0, x) for x in spins]
    best = spins[int(np.argmax(net))]
    dn = (ref.net_duct_torque(params, N_REV + 1e-3, 1.0, best)
          - ref.net_duct_torque(params, N_REV - 1e-3, 1.0, best)) / 2e-3
    du = (ref.net_duct_torque(params, N_REV, 1.0 + 1e-4, best)
          - ref.net_duct_torque(params, N_REV, 1.0 - 1e-4, best)) / 2e-4
    grid = 0.5 * ref.FF_GRID[0] * abs(dn) + 0.5 * ref.FF_GRID[1] * abs(du)
    assert sat and om == pytest.approx(best, abs=1e-9)
    assert max(net) < 0.0 and residual == pytest.approx(max(net), abs=grid + 1e-12)


def test_sensitivity_is_the_slope_of_the_duct_torque(model, params, u_free):
    _, Q, vx = model.operating_point(N_REV, u_free)
    c = model.c
    om = -0.6
    h = 1e-4
    slope = (duct_fin_torque(c, Q, vx, om + h) - duct_fin_torque(c, Q, vx, om - h)) / (2 * h)
    assert model.sensitivity(vx, om) == pytest.approx(slope, rel=0.05)
    assert model.sensitivity(vx) < 0.0
    # at Omega = 0 it is the linear blade elements' damping plus the skin friction's,
    # docs/physics.md 5, written out in reference_physics.duct_damping
    assert model.sensitivity(vx) == pytest.approx(ref.duct_damping(params, vx), rel=1e-12)


def test_controller_signs_limits_and_anti_windup(model):
    c = model.c
    g = TrimGains(kp=10.0, ki=8.0, kd=3.0, feedforward=False, max_spin_rpm=60.0,
                  max_accel_rpm_s=120.0)
    tc = TrimController(c, g, period=1e-3)
    # A negative roll (the screw's reaction winning) asks for more counter-rotation.
    out = [tc.update(-0.01, 0.0, N_REV, 2.89) for _ in range(200)]
    assert out[-1].spin_rate < 0.0 and out[-1].target < 0.0
    # A large roll saturates: the rate stays within the limit and changes no faster
    # than allowed; the integral stays bounded (and unwinds quickly).
    tc.reset()
    rates = [tc.update(0.5, 0.0, N_REV, 2.89) for _ in range(6000)]
    r = np.array([o.spin_rate for o in rates])
    assert r.max() <= 60 * RPM + 1e-12 and r[-1] == pytest.approx(60 * RPM, rel=1e-3)
    assert np.abs(np.diff(r)).max() <= 120 * RPM * 1e-3 + 1e-12
    assert rates[-1].saturated
    bound = 2 * 60 * RPM * abs(model.sensitivity(2.5)) / g.ki
    assert tc.integral <= bound * 1.01
    for _ in range(3000):
        o = tc.update(-0.5, 0.0, N_REV, 2.89)
    assert o.spin_rate < 0.0  # not held at the positive limit by a wound-up integral
    # Feed-forward only, no roll: converges to the model's spin.
    tc = TrimController(c, TrimGains(), period=1e-3)
    for _ in range(3000):
        o = tc.update(0.0, 0.0, N_REV, 2.89)
    assert o.spin_rate == pytest.approx(o.feedforward, abs=1e-6)
    with pytest.raises(ValueError, match="TrimGains.ki = -1: expected a number >= 0"):
        TrimGains(ki=-1.0)


def _straight(trim: bool, duration: float):
    path = paths.scenarios_dir() / "straight_1000rpm_trim.toml"
    with path.open("rb") as fh:
        data = tomllib.load(fh)
    data["controller"]["trim"] = trim
    data["timestep_s"] = 0.002  # as tests/test_straight_run.py; control at 500 Hz
    data["output"] = {"log_rate_hz": 50.0, "rerun": False, "report": False}
    data["expect"] = []
    return scenario_from_dict(data, path, duration=duration)


def test_free_vehicle_holds_its_roll_with_the_trim_on():
    """From the 1000 rpm self-propulsion speed: the steady roll (last 5 s of 15 s) is
    within 0.5 deg (issue 4), and within a fifth of the heel the torque balance gives
    without trim (reference_physics.heel, -1.09 deg; -0.46 deg with the isolated-aerofoil
    fins before issue 15). The feed-forward is the balance's
    spin at the run's screw and surge speeds (to its cache grid), and the duct
    counter-rotates at the spin that balances the remaining heel, to within the
    spinning wrist's off-axis weight and the roll's ringing (see tests/test_tow.py)."""
    sc = _straight(True, 15.0)
    sim = build_simulator(sc)
    s = simulate(sc, simulator=sim).series()
    p = sim.params
    m = s["t_s"] >= 10.0
    roll = float(np.mean(s["roll_deg"][m]))
    spin = float(np.mean(s["duct_rate_rpm"][m])) * RPM
    ff = float(np.mean(s["trim_ff_rpm"][m])) * RPM
    n = float(np.mean(s["screw_speed_rad_s"][m])) / (2 * math.pi)
    u = float(np.mean(s["hull_u_m_s"][m]))
    max_spin = sc.controller.trim_gains["ff_range_rpm"] * RPM  # its search range
    om = ref.trim_spin(p, n, u, max_spin)
    W_BG = ref.righting_stiffness(p)
    slack = (ref.wrist_weight_torque(sim.geometry, p.water.gravity)
             + W_BG * math.radians(ref.ringing_bound(s["t_s"][m], s["roll_deg"][m])))
    demand = W_BG * math.sin(math.radians(roll))
    spins = [ref.trim_spin(p, n, u, max_spin, demand=demand + k * slack) for k in (-1, 1)]
    print(f"\ntrim on: mean roll {roll:+.3f} deg (peak {np.abs(s['roll_deg'][m]).max():.3f}),"
          f" duct {spin / RPM:+.2f} rpm in [{min(spins) / RPM:+.2f}, {max(spins) / RPM:+.2f}],"
          f" feed-forward {ff / RPM:+.2f} rpm (reference {om / RPM:+.2f})")
    assert abs(roll) < 0.5
    assert abs(roll) < abs(math.degrees(ref.heel(p, n, u))) / 5
    assert np.abs(s["roll_deg"][m]).max() < 0.3
    assert ff == pytest.approx(om, abs=ref.ff_grid_tolerance(p, n, u, max_spin))
    assert min(spins) < spin < max(spins) < 0.0


def test_track_restarts_the_filter_and_undoes_the_integration(model):
    """Back-calculation: track(rate) sets the output rate, zeroes its acceleration,
    takes back this period's integration of the roll, and flags the output."""
    tc = TrimController(model.c, TrimGains(feedforward=False), period=1e-3)
    for _ in range(50):
        tc.update(0.1, 0.0, N_REV, 2.89)
    before = tc.integral
    tc.update(0.1, 0.0, N_REV, 2.89)
    assert tc.integral > before
    out = tc.track(0.7)
    assert tc.integral == before
    assert (out.spin_rate, out.spin_accel, out.saturated) == (0.7, 0.0, True)
    nxt = tc.update(0.1, 0.0, N_REV, 2.89)
    assert nxt.spin_rate == 0.7  # the filter continues from the tracked rate
    with pytest.raises(ValueError, match="TrimGains.max_lead_deg = 0: expected a number > 0"):
        TrimGains(max_lead_deg=0.0)


RELEASE_DEG = 15.0


def _roll_decay(trim_gains: dict, duration: float, overrides: dict | None = None):
    """The free vehicle at 1 m/s, at its self-propulsion screw speed there
    (reference_physics, 356 rpm), released with 15 deg of roll, the trim on
    (``overrides``: the vehicle's parameter overrides)."""
    rpm = ref.self_propulsion_rpm(default_params(), 1.0)
    data = {
        "schema_version": 1, "name": "roll_decay", "description": "roll decay",
        "duration_s": duration, "timestep_s": 0.002,
        "initial": {"depth_m": 5.0, "speed_m_s": 1.0, "roll_deg": RELEASE_DEG},
        "mission": {"command": [{"t": 0.0, "screw_rpm": rpm}]},
        "controller": {"trim": True, "trim_gains": trim_gains},
        "output": {"log_rate_hz": 50.0, "rerun": False, "report": False},
    }
    if overrides:
        data["vehicle"] = {"overrides": overrides}
    return simulate(scenario_from_dict(data, paths.scenarios_dir() / "x.toml")).series()


def _fins_only_envelope(t: float) -> float:
    """The roll amplitude (deg) at time t after the release that the vehicle's own
    damping allows, RELEASE_DEG exp(-zeta omega_0 t) with reference_physics.roll_mode
    (zeta 0.014 at 1 m/s: the stator fins' cascade and the hull's skin friction, linear
    in forward flight, docs/fidelity.md): the half peak-to-peak over [t, ...] of a roll
    damped at least as much lies below it (11.8 deg at 4 s)."""
    p = default_params()
    w0, zeta = ref.roll_mode(p, VehicleGeometry.from_params(p),
                             ref.self_propulsion_rpm(p, 1.0) / 60.0, 1.0)
    return RELEASE_DEG * math.exp(-zeta * w0 * t)


def test_the_default_trim_damps_a_roll_disturbance():
    """The roll mode is damped by the stator fins and the hull's skin friction only
    (damping ratio about 0.014, see _fins_only_envelope). The trim's rate term, at the
    default 150 rpm/s spin acceleration, must damp it more than they do; it gets the
    half peak-to-peak over 4..8 s to 3.9 deg (measured, 2 ms steps; 4.8 deg before
    issue 15), and 7.5 deg is kept as a regression bound on that measured value."""
    s = _roll_decay({}, 8.0)
    half = 0.5 * float(np.ptp(s["roll_deg"][s["t_s"] >= 4.0]))
    fins = _fins_only_envelope(4.0)
    print(f"\ndefault trim: roll half peak-to-peak over 4..8 s {half:.2f} deg"
          f" (fins alone at most {fins:.2f})")
    assert half < fins  # more damping than the fins' own
    assert half < 7.5  # regression bound (measured 3.9 deg)


def test_spin_anti_windup_keeps_the_roll_loop_stable():
    """Regression: with a 600 rpm/s spin acceleration limit the servos cannot follow
    the trim's spin (their current limit) and, before the spin-angle anti-windup and
    the yield to the steering, the commanded angle ran away and the hull rolled over
    (142 deg half peak-to-peak after 10 s, measured at 1 ms). With them the roll
    decays from the 15 deg release at least as fast as the fins alone damp it
    (_fins_only_envelope; measured 5.6 deg half peak-to-peak over 4..8 s at 2 ms steps,
    against 11.8 deg); without them (``max_lead_deg`` 180, no yield) 40 deg and growing.

    Both runs with all the buoyancy on the hull (``appendage_buoyancy`` off): the
    weight of the duct and screw is what drives the servos to their current limit
    here; with the appendages' own buoyancy (the default) the nearly neutral duct
    leaves the servos margin, and the run without the anti-windup no longer runs away
    (measured 5.1 deg), so it could not show what the anti-windup prevents."""
    heavy = {"hydro.appendage_buoyancy": False}
    s = _roll_decay({"max_accel_rpm_s": 600.0}, 8.0, heavy)
    m = s["t_s"] >= 4.0
    half = 0.5 * float(np.ptp(s["roll_deg"][m]))
    print(f"\n600 rpm/s: roll half peak-to-peak over 4..8 s {half:.2f} deg"
          f" (fins alone at most {_fins_only_envelope(4.0):.2f})")
    assert half < _fins_only_envelope(4.0)
    # and it never rolls much beyond the release (1 deg of slack: the regression bound
    # this test has always had; the run without anti-windup is compared below)
    assert np.abs(s["roll_deg"]).max() < RELEASE_DEG + 1.0
    w = _roll_decay({"max_accel_rpm_s": 600.0, "max_lead_deg": 180.0,
                     "yield_to_steering": False}, 8.0, heavy)
    assert 0.5 * float(np.ptp(w["roll_deg"][w["t_s"] >= 4.0])) > 2.0 * half
