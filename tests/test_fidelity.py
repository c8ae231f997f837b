"""Issue 15, item 1: the force model's doubtful points, each fixed and held to
something independent (docs/fidelity.md). Each test fails on the model before the
fix (the failing figure is named in its docstring).

* the stern's base lift with the stern's own crossflow: no hull drag or lift term
  does positive work in forward flight;
* the stator fins as a cascade bounded by the swirl's angular-momentum flux, with
  Weinig's interference factor checked against a discrete-vortex cascade;
* the hull added mass as a parameter (spheroid, end-corrected or raw strip theory);
* the thrust deduction as the hull's added resistance along its own axis;
* the nozzle's skin drag on each wall at its own diameter;
* the hull's roll skin friction on the wall's velocity relative to the water;
* the wrist, duct and screw with the buoyancy of what they displace (on by default),
  and without added mass of their own: the numbers that justify it (docs/fidelity.md).
"""

from __future__ import annotations

import copy
import math

import mujoco
import numpy as np
import pytest
import reference_physics as ref
from printed import assert_printed

from auv_mj.base.params import (
    ADDED_MASS_MODELS,
    ParamsError,
    default_params,
    with_overrides,
)
from auv_mj.kinematics import wrist as wk
from auv_mj.model import names as N
from auv_mj.model.geometry import VehicleGeometry
from auv_mj.physics import hull_coefficients as hc
from auv_mj.physics.body_of_revolution import BodyOfRevolution
from auv_mj.physics.forces import (
    PlantCoefficients,
    duct_fin_torque,
    hull_wrench,
    ring_wing_force,
    weinig_factor,
)
from auv_mj.physics.water import Environment, HydroSwitches
from auv_mj.plant.hydro_hook import HydroHook
from auv_mj.plant.native import NativeUnavailable
from auv_mj.plant.simulator import Simulator


@pytest.fixture(scope="module")
def geo(params):
    return VehicleGeometry.from_params(params)


@pytest.fixture(scope="module")
def coef(params, geo):
    return PlantCoefficients.from_params(params, geo)


def _forward_flight(rng, n):
    """n random body velocities relative to the water in forward flight: u in
    (0.05, 3] m/s, v, w within +-1 m/s, p, q, r within +-1.5 rad/s."""
    nu = np.empty((n, 6))
    nu[:, 0] = rng.uniform(0.05, 3.0, n)
    nu[:, 1:3] = rng.uniform(-1.0, 1.0, (n, 2))
    nu[:, 3:6] = rng.uniform(-1.5, 1.5, (n, 3))
    return nu


# --------------------------------------------------------------------------------------
# Hull drag and lift: dissipative
# --------------------------------------------------------------------------------------
def test_no_hull_drag_or_lift_term_does_positive_work_in_forward_flight(coef):
    """On 5000 random forward-flight velocities, the power nu . tau of each term of
    hull_wrench (axial drag, crossflow strips, roll friction, base lift) is never
    positive. The base lift used the crossflow at the hull origin, (v, w), acting at
    the stern: its power was up to about +20 W on such states (issue 15); with the
    stern's own crossflow it is -rho A_b cos(alpha/2) u (v_b^2 + w_b^2) <= 0."""
    rng = np.random.default_rng(15)
    worst = {}
    for nu in _forward_flight(rng, 5000):
        u, v, w, p, q, r = nu
        drag = np.array(hull_wrench(coef, nu, drag=True, lift=False))
        lift = np.array(hull_wrench(coef, nu, drag=False, lift=True))
        parts = {
            "axial": drag[0] * u,
            "roll": drag[3] * p,
            "crossflow": drag[1] * v + drag[2] * w + drag[4] * q + drag[5] * r,
            "base_lift": float(lift @ nu),
        }
        # the base lift exactly as written: the stern plane's crossflow
        xs = coef.stern_x
        vb, wb = v + xs * r, w - xs * q
        a = math.atan2(math.hypot(vb, wb), u)
        assert parts["base_lift"] == pytest.approx(
            -coef.rho * coef.base_area * math.cos(0.5 * a) * u * (vb * vb + wb * wb),
            rel=1e-12, abs=1e-12)
        for k, val in parts.items():
            worst[k] = max(worst.get(k, -math.inf), val)
    print("\nlargest power of each hull term (W):",
          {k: f"{v:.3e}" for k, v in worst.items()})
    assert all(v <= 1e-12 for v in worst.values()), worst
    assert coef.base_area > 0.0


def test_the_base_lift_damps_a_yawing_hull(coef):
    """Pure yaw at forward speed: the stern plane moves sideways at x_b r, and its
    normal force -rho A_b u (x_b r) at x_b yaws the hull back, N = -rho A_b u x_b^2 r
    (small angles). The old base lift, on the origin's crossflow v = 0, gave nothing."""
    u, r = 2.0, 1e-4
    f = hull_wrench(coef, [u, 0.0, 0.0, 0.0, 0.0, r], drag=False, lift=True)
    k = coef.rho * coef.base_area
    assert f[1] == pytest.approx(-k * u * coef.stern_x * r, rel=1e-6)
    assert f[5] == pytest.approx(-k * u * coef.stern_x**2 * r, rel=1e-6)
    assert f[5] * r < 0.0
    # and the same in pitch: the stern plane moves vertically at -x_b q
    f = hull_wrench(coef, [u, 0.0, 0.0, 0.0, r, 0.0], drag=False, lift=True)
    assert f[4] == pytest.approx(-k * u * coef.stern_x**2 * r, rel=1e-6)
    # hull_coefficients' small-angle derivatives carry the rotary terms too
    bl = hc.base_lift(BodyOfRevolution.from_hull_params(default_params().hull), coef.rho)
    assert bl["M_uq"] == pytest.approx(f[4] / (u * r), rel=1e-6)
    assert bl["N_ur"] == pytest.approx(-k * coef.stern_x**2, rel=1e-12)
    assert bl["Y_ur"] == pytest.approx(-k * coef.stern_x, rel=1e-12)


def test_the_ring_wing_force_of_the_nozzle_is_dissipative(coef):
    """The nozzle's side force and skin drag oppose its velocity through the water:
    F . v <= 0 for random velocities and axes."""
    rng = np.random.default_rng(3)
    for _ in range(2000):
        n = rng.standard_normal(3)
        n /= np.linalg.norm(n)
        vel = rng.uniform(-3.0, 3.0, 3)
        assert float(np.dot(ring_wing_force(coef, n, vel), vel)) <= 1e-12


# --------------------------------------------------------------------------------------
# The stator fins: a cascade, bounded by the swirl
# --------------------------------------------------------------------------------------
def _cascade_lift_factor(sigma: float, panels: int = 400) -> float:
    """Lift of a flat plate in an unstaggered cascade over the isolated plate's, both
    at the angle of the vector-mean flow: a discrete-vortex solution (lumped vortices
    at the quarter-chord of each panel, the flow tangency at its three-quarter point)
    with the periodic kernel of an infinite row of vortices spaced s = c / sigma,
    u - i v = (i Gamma / (2 s)) coth(pi z / s) (Milne-Thomson, Theoretical
    Hydrodynamics, the vortex row). The row's own field tends to -+Gamma/(2 s) far up
    and downstream, so the flow the plate sees with a unit onset is the vector mean."""
    c = 1.0
    s = c / sigma
    edges = np.linspace(0.0, c, panels + 1)
    h = np.diff(edges)
    xv, xc = edges[:-1] + 0.25 * h, edges[:-1] + 0.75 * h
    dz = (xc[:, None] - xv[None, :]).astype(complex)
    v = -((1j / (2.0 * s)) / np.tanh(math.pi * dz / s)).imag
    gamma = np.linalg.solve(v, -np.ones(panels))
    return abs(gamma.sum()) / (math.pi * c)


@pytest.mark.parametrize("sigma", [0.02, 0.3, 1.0, 3.0])
def test_weinig_factor_against_a_discrete_vortex_cascade(sigma):
    """weinig_factor = (2/(pi sigma)) tanh(pi sigma/2) (quoted from memory) against
    the discrete-vortex cascade; the lumped-vortex rule is exact for an isolated flat
    plate and here converges to the closed form to rounding (1e-9 allows for the
    400-panel linear solve)."""
    assert float(weinig_factor(sigma)) == pytest.approx(_cascade_lift_factor(sigma), rel=1e-9)


def test_weinig_factor_limits():
    """Isolated plate at zero solidity; zero deviation at infinite solidity: with the
    lift slope 2 pi k on the mean flow, a cascade turns the flow by
    d = (pi sigma k) tm, tm = t1 - d/2, so d -> t1 as pi sigma k -> 2."""
    assert float(weinig_factor(0.0)) == 1.0
    assert float(weinig_factor(1e-6)) == pytest.approx(1.0, abs=1e-12)
    sigma = 1e4
    g = math.pi * sigma * float(weinig_factor(sigma))
    assert g == pytest.approx(2.0, rel=1e-12)
    assert g / (1.0 + g / 2.0) == pytest.approx(1.0, rel=1e-12)  # the swirl removed


def _fins(params, geo, chord, count, pitch_deg=0.0):
    p = with_overrides(params, {"duct.fin_chord": chord, "duct.fin_count": count,
                                "duct.fin_pitch_deg": pitch_deg})
    return p, PlantCoefficients.from_params(p, geo)


def _turning_bound(c, Q, vx, spin):
    """(lowest, highest) torque the fins can take from the through-flow (N m): each
    station turns the relative swirl at most to the fins' own direction (zero
    deviation, Euler's turbine equation), dq = rho V_x^2 2 pi r^2 (t1 - tan beta) dr."""
    v = max(vx, 0.05)
    K = Q / (c.rho * v * math.pi * (c.duct_radius**2 - c.hub_radius**2))
    full = [c.rho * v * v * 2 * math.pi * r * r * ((K / r - spin * r) / v - math.tan(c.fin_pitch)) * dr
            for r, dr in zip(c.fin_r, c.fin_dr)]
    return sum(min(f, 0.0) for f in full), sum(max(f, 0.0) for f in full)


CHORDS = [0.002, 0.01, 0.03, 0.045, 0.06, 0.1, 0.2, 0.5]


def test_fin_counter_torque_never_exceeds_the_swirl_for_any_fin_size(params, geo):
    """Flat fins at rest in the swirl of a screw of torque Q_p: 0 <= q_fin <= Q_p, for
    every fin chord from 2 mm to 0.5 m and 1 to 12 fins, at every flow and loading.
    The swirl's angular-momentum flux through the annulus is Q_p (K is chosen so), and
    a stator can at most remove it. The isolated-aerofoil fins recovered
    q/Q = N_f c a0 (R - r_h) / (2 pi (R^2 - r_h^2)): 0.80 with 3 cm, 1.20 with 4.5 cm,
    1.60 with 6 cm (issue 15), more than the swirl carries."""
    worst = 0.0
    for chord in CHORDS:
        for count in (1, 2, 4, 8, 12):
            _, c = _fins(params, geo, chord, count)
            for vx in (0.05, 0.3, 1.0, 1.8, 3.3, 6.0):
                for Q in (0.01, 0.5, 1.03, 2.67, 6.0):
                    q = duct_fin_torque(c, Q, vx, 0.0)  # no skin torque at rest
                    assert -1e-12 <= q <= Q * (1 + 1e-12), (chord, count, vx, Q, q)
                    worst = max(worst, q / Q)
    # where the stalled flat-plate fins would overturn the flow (a long chord at a
    # heavy loading) the zero-deviation limit takes all of the swirl and no more
    print(f"\nlargest recovered fraction over the grid: {worst:.4f}")


def test_fin_torque_stays_inside_the_turning_bound_at_any_spin_and_pitch(params, geo):
    """For a spinning duct and pitched fins the fins may take more than Q_p (the duct
    then works on the water), but never more than turning every station's relative
    swirl to the fins' direction (_turning_bound), nor less than the opposite."""
    rng = np.random.default_rng(5)
    for _ in range(600):
        chord = float(rng.choice(CHORDS))
        _, c = _fins(params, geo, chord, int(rng.integers(1, 13)),
                     float(rng.uniform(-30.0, 30.0)))
        Q, vx, spin = rng.uniform(-1.0, 6.0), rng.uniform(0.05, 5.0), rng.uniform(-20, 20)
        # the fins' part: the duct's torque less the bare nozzle's skin torque
        q_fin = duct_fin_torque(c, Q, vx, spin) - duct_fin_torque(
            _fins_without_fins(c), Q, vx, spin)
        lo, hi = _turning_bound(c, Q, vx, spin)
        assert lo - 1e-9 <= q_fin <= hi + 1e-9, (chord, Q, vx, spin, q_fin, lo, hi)


def _fins_without_fins(c):
    """The same duct with no fins: only the nozzle's skin torque remains."""
    import dataclasses

    return dataclasses.replace(c, fin_count=0)


def test_small_swirl_recovery_is_the_linear_cascade(params, geo):
    """Small swirl, flat fins at rest: each station turns a fraction g / (1 + g/2) of
    the swirl, g = (sigma/2)(k a0 + C_D0) (the cascade equation linearized; k
    Weinig's factor), so q/Q = sum r dr g/(1 + g/2) / sum r dr. For sigma -> 0 this is
    the isolated aerofoil's sigma a0 / 2. The lift part of g tends to a0/pi (1.8 for
    a0 = 0.9 x 2 pi) at infinite solidity, where the fraction is 0.947; the profile
    drag adds (sigma/2) C_D0. Below 1 for every chord here."""
    hy = params.hydro
    for chord in CHORDS:
        _, c = _fins(params, geo, chord, 4)
        num = den = 0.0
        for r, dr, hs, kw in c.fin_stations:
            g = hs * (kw * hy.fin_lift_slope + hy.fin_cd0)
            num += r * dr * g / (1 + g / 2)
            den += r * dr
        frac = duct_fin_torque(c, 1e-5, 2.0, 0.0) / 1e-5
        assert frac == pytest.approx(num / den, rel=1e-6)
        assert frac < 1.0


def test_fin_torque_against_independent_root_finding(params, coef):
    """duct_fin_torque (Illinois on each station) against reference_physics.duct_torque
    (a scan and scipy's brentq on the unsimplified equation) on 2000 random states of
    the default duct, stalled and not, co- and counter-rotating. The model stops at a
    residual of 1e-10 of each station's bracket (forces.CASCADE_TOL), the reference at
    1e-14: 1e-8 N m."""
    rng = np.random.default_rng(7)
    for _ in range(2000):
        Q, vx, om = rng.uniform(-1.0, 4.0), rng.uniform(0.0, 4.0), rng.uniform(-15, 15)
        assert duct_fin_torque(coef, Q, vx, om) == pytest.approx(
            ref.duct_torque(params, Q, vx, om), abs=1e-8)


# --------------------------------------------------------------------------------------
# Added mass: a parameter
# --------------------------------------------------------------------------------------
@pytest.mark.parametrize("model, yv, mq", [("spheroid", "118.2", "20.1"),
                                           ("strip", "118.35", "28.3"),
                                           ("strip_uncorrected", "129.7", "36.6")])
def test_each_added_mass_model_gives_its_documented_numbers(params, geo, model, yv, mq):
    """[hydro] added_mass_model picks the hull's M_A (docs/validation-remus.md, last
    section, derives these numbers; tests/test_body_of_revolution.py checks them by
    quadrature): Y_v and M_q about the hull origin, to their printed digits; the strip
    models are hull_coefficients.strip_added_mass on the exact profile."""
    p = with_overrides(params, {"hydro.added_mass_model": model})
    MA = PlantCoefficients.from_params(p, geo).added_mass
    assert_printed(MA[1, 1], yv)
    assert_printed(MA[5, 5], mq)
    assert np.allclose(MA, MA.T) and np.linalg.eigvalsh(MA).min() >= -1e-12
    if model != "spheroid":
        body = BodyOfRevolution.from_hull_params(p.hull)
        np.testing.assert_allclose(
            MA, hc.strip_added_mass(body, p.water.density, j_factors=model == "strip"),
            rtol=1e-12, atol=1e-12)


def test_added_mass_model_is_validated(params):
    assert params.hydro.added_mass_model == "strip"  # the default (params.toml says why)
    assert set(ADDED_MASS_MODELS) == {"spheroid", "strip", "strip_uncorrected"}
    with pytest.raises(ParamsError, match=r"\[hydro\] added_mass_model"):
        with_overrides(params, {"hydro.added_mass_model": "panel"})


# --------------------------------------------------------------------------------------
# Thrust deduction: the hull's added resistance
# --------------------------------------------------------------------------------------
def test_thrust_deduction_is_added_resistance_along_the_hull_axis(params):
    """With the duct tilted 25 deg: the screw body takes its whole thrust T along the
    duct axis (and the water torque), the hull the added resistance -t T along its own
    axis at its origin: the generalized forces of those two wrenches, built
    separately with mj_applyFT, are the hook's. Before, the screw took (1 - t) T along
    the tilted duct axis, which is neither the force's direction nor its point."""
    env = Environment(switches=HydroSwitches(
        added_mass=False, added_mass_coriolis=False, drag=False, lift=False,
        restoring=False, duct_torque=False, duct_forces=False))
    with Simulator(params) as sim:
        m, d = sim.model, sim.data
        sim.set_wrist(sim.wrist.ik(wk.from_tilt_torsion(0.4, math.radians(25.0), 0.0)))
        d.qvel[:3] = sim.hull_rotation() @ np.array([1.2, 0.1, 0.0])
        d.qvel[sim._vadr[N.SCREW_JOINT]] = 100.0
        mujoco.mj_fwdPosition(m, d)
        mujoco.mj_fwdVelocity(m, d)
        for native in (False, True):
            try:
                hook = HydroHook(m, params, env, geometry=sim.geometry, native=native)
            except NativeUnavailable:
                continue  # no compiler: the Python path only
            d1 = copy.copy(d)
            hook(m, d1)
            T, Q = hook.terms["screw_thrust"], hook.terms["screw_torque"]
            assert T > 0.0
            hull = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, N.HULL)
            screw = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, N.SCREW)
            site = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, N.SCREW_CENTRE)
            duct = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, N.DUCT)
            n = d.xmat[duct].reshape(3, 3)[:, 2]
            x_hull = d.xmat[hull].reshape(3, 3)[:, 0]
            assert math.degrees(math.acos(float(n @ x_hull))) == pytest.approx(25.0, abs=0.5)
            want = np.zeros(m.nv)
            mujoco.mj_applyFT(m, d, T * n, -Q * n, d.site_xpos[site], screw, want)
            t = params.screw.thrust_deduction
            mujoco.mj_applyFT(m, d, -t * T * x_hull, np.zeros(3), d.xpos[hull], hull, want)
            got = d1.qfrc_passive - d.qfrc_passive
            np.testing.assert_allclose(got, want, rtol=0, atol=1e-12 * np.abs(want).max())


def test_no_thrust_deduction_when_the_screw_pulls_astern(params):
    """The deduction is the afterbody's suction of a screw drawing water from past the
    hull (T > 0); astern (T < 0) the hull takes nothing."""
    env = Environment(switches=HydroSwitches(
        added_mass=False, added_mass_coriolis=False, drag=False, lift=False,
        restoring=False, duct_torque=False, duct_forces=False))
    with Simulator(params) as sim:
        m, d = sim.model, sim.data
        d.qvel[sim._vadr[N.SCREW_JOINT]] = -100.0
        mujoco.mj_fwdPosition(m, d)
        mujoco.mj_fwdVelocity(m, d)
        hook = HydroHook(m, params, env, geometry=sim.geometry, native=False)
        d1 = copy.copy(d)
        hook(m, d1)
        T = hook.terms["screw_thrust"]
        assert T < 0.0
        hull = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, N.HULL)
        # the hull's own translational dofs take the screw's thrust through the
        # joints only: the sum of the forces on the free joint is T n
        assert float(np.linalg.norm((d1.qfrc_passive - d.qfrc_passive)[:3])) == pytest.approx(
            abs(T), rel=1e-9)
        assert hull >= 0


# --------------------------------------------------------------------------------------
# The nozzle's skin friction, each wall at its own diameter
# --------------------------------------------------------------------------------------
def test_nozzle_skin_drag_and_torque_use_each_walls_diameter(params, coef):
    """S_wet = pi (D_i + D_o) L_d, the inner wall at the inner diameter (before: 2 pi D_o
    L_d, the outer diameter for both); the skin torque's linear coefficient is
    0.5 rho C_f 2 pi L_d (R_i^3 + R_o^3) V_x (before 2 R_i^3)."""
    d, rho, cf = params.duct, params.water.density, params.hydro.duct_cf
    D_o = d.inner_diameter + 2 * d.wall_thickness
    assert coef.duct_drag_k == pytest.approx(
        0.5 * rho * cf * (math.pi * d.inner_diameter + math.pi * D_o) * d.chord, rel=1e-14)
    u = 2.0
    f = ring_wing_force(coef, (1.0, 0.0, 0.0), (u, 0.0, 0.0))
    assert -f[0] == pytest.approx(ref.duct_skin_drag(params, u), rel=1e-12)
    vx, om = 2.5, 1e-4
    bare = _fins_without_fins(coef)
    slope = (duct_fin_torque(bare, 0.0, vx, om) - duct_fin_torque(bare, 0.0, vx, -om)) / (2 * om)
    R_i, R_o = d.inner_diameter / 2, D_o / 2
    assert slope == pytest.approx(
        -0.5 * rho * cf * 2 * math.pi * d.chord * (R_i**3 + R_o**3) * vx, rel=1e-6)


# --------------------------------------------------------------------------------------
# Roll damping
# --------------------------------------------------------------------------------------
def test_hull_roll_skin_friction_is_linear_in_forward_flight(params, coef):
    """The wall stress follows the wall's velocity relative to the water, (u, p r), so
    in forward flight the roll moment is linear in p: K/p -> -0.5 rho C_f |u| int r^2
    dS (reference_physics.hull_roll_damping, by frusta). Before, K = -k |p| p ignored
    u: no damping at small roll rates (the roll mode then rang for tens of seconds)."""
    for u in (0.5, 1.0, 2.89):
        p = 1e-5
        K = hull_wrench(coef, [u, 0, 0, p, 0, 0], drag=True, lift=False)[3]
        assert K / p == pytest.approx(-ref.hull_roll_damping(params, u), rel=1e-6)
    # at rest the quadratic limit, -0.5 rho C_f int r^3 dS |p| p
    body = BodyOfRevolution.from_hull_params(params.hull)
    K = hull_wrench(coef, [0, 0, 0, 0.5, 0, 0], drag=True, lift=False)[3]
    assert K == pytest.approx(
        -0.5 * params.water.density * params.hydro.roll_skin_cf * body.surface_moment(3.0)
        * 0.25, rel=1e-9)


def test_roll_damping_ratio_at_the_self_propulsion_speed(params, geo):
    """The free vehicle's roll mode at 1000 rpm: the fins' cascade and the hull's skin
    friction together (reference_physics.roll_mode). docs/fidelity.md prints the
    ratios; the hull's part is about half of the whole there."""
    u = ref.self_propulsion_speed(params, 1000.0 / 60.0)
    w0, zeta = ref.roll_mode(params, geo, 1000.0 / 60.0, u)
    _, _, vx = ref.duct_flow(params, 1000.0 / 60.0, u)
    fins = abs(ref.duct_damping(params, vx))
    hull = ref.hull_roll_damping(params, u)
    print(f"\nroll mode at {u:.4f} m/s: omega_0 {w0:.3f} rad/s, zeta {zeta:.4f}"
          f" (fins {fins:.3f}, hull {hull:.3f} N m s/rad)")
    assert 0.2 < hull / (hull + fins) < 0.6
    assert hull == pytest.approx(0.5 * params.water.density * params.hydro.roll_skin_cf * u
                                 * BodyOfRevolution.from_hull_params(params.hull)
                                 .surface_moment(2.0), rel=1e-6)


# --------------------------------------------------------------------------------------
# Wrist, duct and screw: their own buoyancy (added); their added mass (justified)
# --------------------------------------------------------------------------------------
def _restoring_only():
    return Environment(switches=HydroSwitches(
        added_mass=False, added_mass_coriolis=False, drag=False, lift=False,
        propeller=False, duct_torque=False, duct_forces=False))


@pytest.fixture(scope="module")
def buoyant(params):
    """The vehicle with [hydro] appendage_buoyancy on (the default: params.toml)."""
    return with_overrides(params, {"hydro.appendage_buoyancy": True})


@pytest.fixture(scope="module")
def hull_buoyant(params):
    """The vehicle with it off: all the buoyancy on the hull (the model before)."""
    return with_overrides(params, {"hydro.appendage_buoyancy": False})


def test_appendage_buoyancy_is_on_by_default(params, geo, hull_buoyant):
    """On by default since the wrist servo's load feed-forward models it too
    (tests/test_appendage_feedforward.py); off, the hull displaces all the volume."""
    assert params.hydro.appendage_buoyancy is True
    assert len(geo.appendages) >= 6 and geo.displaced_volume > geo.hull_volume
    off = VehicleGeometry.from_params(hull_buoyant)
    assert off.appendages == {} and off.displaced_volume == off.hull_volume


def test_each_appendage_carries_the_buoyancy_of_what_it_displaces(buoyant):
    """With the wrist tilted and panned, the restoring forces are: the hull's buoyancy
    rho g V_hull at its CB, and on each wrist, duct and drive body rho g V_i up at the
    centroid of its displacement aft of the stern plane (geometry.appendages), built
    here with mj_applyFT. Before, the hull carried all the buoyancy: the duct (0.8 kg,
    1.03 L: buoyant) and the screw weighed in full as they swung out, a roll or pitch
    moment of 11.3 N x 0.16 m x sin(tilt) where the water leaves 0.9 N x 0.16 m."""
    params = buoyant
    with Simulator(params) as sim:
        m, d = sim.model, sim.data
        sim.set_wrist(sim.wrist.ik(wk.from_tilt_torsion(1.1, math.radians(30.0), 0.3)))
        mujoco.mj_fwdPosition(m, d)
        mujoco.mj_fwdVelocity(m, d)
        geo = sim.geometry
        rho, g = params.water.density, params.water.gravity
        for native in (False, True):
            try:
                hook = HydroHook(m, params, _restoring_only(), geometry=geo, native=native)
            except NativeUnavailable:
                continue
            d1 = copy.copy(d)
            hook(m, d1)
            want = np.zeros(m.nv)
            hull = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, N.HULL)
            R = d.xmat[hull].reshape(3, 3)
            mujoco.mj_applyFT(m, d, np.array([0, 0, rho * g * geo.hull_volume]), np.zeros(3),
                              d.xpos[hull] + R @ geo.centre_of_buoyancy, hull, want)
            assert len(geo.appendages) >= 6
            for name, (v, c) in geo.appendages.items():
                b = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, name)
                point = d.xpos[b] + d.xmat[b].reshape(3, 3) @ c
                mujoco.mj_applyFT(m, d, np.array([0, 0, rho * g * v]), np.zeros(3), point,
                                  b, want)
            got = d1.qfrc_passive - d.qfrc_passive
            np.testing.assert_allclose(got, want, rtol=0, atol=1e-12 * np.abs(want).max())


@pytest.mark.parametrize("on", [False, True])
def test_the_vehicle_at_home_is_neutral_and_in_equilibrium(hull_buoyant, buoyant, on):
    """At home, level, at rest: the weight (MuJoCo's gravity on every body, in
    qfrc_bias) and all the buoyancy (the hook's qfrc_passive) cancel on the hull's
    free joint, force and moment about the hull origin: the CG sits under the centre
    of the whole displaced volume (geometry.vehicle_centre_of_buoyancy), with the
    appendages' buoyancy or without."""
    params = buoyant if on else hull_buoyant
    with Simulator(params, environment=_restoring_only()) as sim:
        mujoco.mj_forward(sim.model, sim.data)
        d = sim.data
        W = sim.geometry.total_mass * params.water.gravity
        net = d.qfrc_passive[:6] - d.qfrc_bias[:6]
        assert np.abs(net).max() < 1e-9 * W


def test_the_hull_alone_carries_the_appendages_buoyancy_at_home(buoyant):
    """A model without the wrist bodies (the hull alone, one rigid body with the whole
    vehicle's mass) gets their buoyancy on the hull at their home positions: the total
    rho g (V_hull + V_app) at the vehicle's centre of buoyancy."""
    from auv_mj.model.build import build_spec

    params = buoyant
    geo = VehicleGeometry.from_params(params)
    assert geo.displaced_volume > geo.hull_volume
    model = build_spec(params, hull_only=True).compile()
    hook = HydroHook(model, params, _restoring_only(), geometry=geo, native=False)
    rho, g = params.water.density, params.water.gravity
    assert hook.buoyancy == pytest.approx(rho * g * geo.displaced_volume, rel=1e-12)
    np.testing.assert_allclose(hook.centre_of_buoyancy, geo.vehicle_centre_of_buoyancy,
                               atol=1e-12)


def test_appendage_added_mass_is_small_against_the_hull_and_the_servo_loads(params, geo):
    """The numbers behind keeping all added mass on the hull (docs/fidelity.md): the
    water in the nozzle, rho pi R^2 L_d, is 3 % of the hull's lateral added mass; about
    the wrist centre O (0.16 m ahead of the duct) it is 0.09 kg m^2, and at the paper
    mission's tilt acceleration (20 deg at 0.2 Hz: 0.55 rad/s^2) it needs 0.05 N m,
    7.5 % of the actuators' mean load there. That load, averaged over a duct revolution
    (the weights' and buoyancy's parts average out), is derived here as the paper's
    eq. 5.2, -Q_d/3 (the duct's water torque at 1000 rpm, u = 1 m/s and -60 rpm of
    spin: 1.22 N m), plus each gearmotor's Coulomb and viscous friction at the spin
    rate: 0.67 N m (measured 0.69 N m by benchmarks/paper_mission.py, case (c) of
    docs/wrist-control.md; 0.80 N m before the cascade fins of docs/fidelity.md 2)."""
    from auv_mj.control.trim import DuctTorqueModel

    rho, d = params.water.density, params.duct
    water_in_nozzle = rho * math.pi * (d.inner_diameter / 2) ** 2 * d.chord
    c = PlantCoefficients.from_params(params, geo)
    MA = c.added_mass
    assert water_in_nozzle / MA[1, 1] < 0.035
    about_o = water_in_nozzle * d.offset**2
    accel = math.radians(20.0) * (2 * math.pi * 0.2) ** 2
    spin = -60.0 * 2 * math.pi / 60
    _, Q, vx = DuctTorqueModel(c).operating_point(1000.0 / 60, 1.0)
    s = params.servo
    load = (abs(duct_fin_torque(c, Q, vx, spin)) / 3 + s.gear_ratio * s.coulomb_friction
            + s.gear_ratio**2 * s.viscous_friction * abs(spin))
    assert load == pytest.approx(0.69, rel=0.05)  # the measured mean load
    assert about_o * accel < 0.08 * load
