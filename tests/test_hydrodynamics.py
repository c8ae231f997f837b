"""Hydrodynamics in the step (issue #3), each against something independent.

Most checks use the hull alone (``build_spec(hull_only=True)``: one rigid body with the
whole vehicle's mass) with the centre of gravity moved onto the centre of buoyancy, so
that rigid-body and added-mass inertia share a centre and the analytic results are
exact.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from auv_mj.base.frames import rot_x, rot_z
from auv_mj.base.params import default_params, with_overrides
from auv_mj.model.build import build_spec
from auv_mj.model.geometry import VehicleGeometry
from auv_mj.physics.forces import PlantCoefficients
from auv_mj.physics.water import Current, Environment, HydroSwitches
from auv_mj.plant import hooks
from auv_mj.plant.hydro_hook import HydroHook

IDEAL = Environment(switches=HydroSwitches.ideal_fluid())


class HullAlone:
    """A hull-only model with the hydro hook registered; G on B unless told (without
    restoring forces: on the hull's own CB, where the spheroid sits). Its added
    mass is Imlay's spheroid (``[hydro] added_mass_model = "spheroid"``): diagonal about
    the CB, so the analytic results below are exact (the default strip model couples
    sway and yaw about the CB; tests/test_fidelity.py holds it)."""

    def __init__(self, env=IDEAL, overrides=None, added_mass=None):
        base = {"hull.cg_below_cb": 0.0, "hydro.added_mass_model": "spheroid"}
        base.update(overrides or {})
        if not env.switches.restoring:
            # G on the hull's own CB (where the spheroid is centred), not on the centre
            # of the whole displaced volume that the wrist and duct pull 1.2 cm aft
            # (with restoring forces G stays under that centre, where they balance)
            geo = VehicleGeometry.from_params(with_overrides(default_params(), base))
            base.setdefault("hull.cg_forward_of_cb", float(
                geo.centre_of_buoyancy[0] - geo.vehicle_centre_of_buoyancy[0]))
        self.params = with_overrides(default_params(), base)
        self.model = build_spec(self.params, hull_only=True).compile()
        self.data = mujoco.MjData(self.model)
        self.hook = HydroHook(self.model, self.params, env, added_mass=added_mass)
        self.hook.configure_model(self.model)
        hooks.register(self.model, self.hook)
        hooks.track(self.data)
        mujoco.mj_forward(self.model, self.data)

    def close(self):
        hooks.unregister(self.model)
        hooks.untrack(self.data)

    @property
    def R(self):
        return self.data.xmat[1].reshape(3, 3).copy()

    def nu(self):
        """Body-frame velocity of the hull origin [u v w p q r]."""
        return np.concatenate([self.R.T @ self.data.qvel[:3], self.data.qvel[3:6]])

    def set_pose(self, R, nu=None):
        q = np.zeros(4)
        mujoco.mju_mat2Quat(q, R.ravel())
        self.data.qpos[3:7] = q
        if nu is not None:
            self.data.qvel[:3] = R @ nu[:3]
            self.data.qvel[3:6] = nu[3:]
        mujoco.mj_forward(self.model, self.data)

    def rigid_mass_matrix(self):
        """M_RB about the hull origin, body axes, from the model's mass properties."""
        m, c = self.model.body_mass[1], self.model.body_ipos[1]
        Rq = np.zeros(9)
        mujoco.mju_quat2Mat(Rq, self.model.body_iquat[1])
        Rq = Rq.reshape(3, 3)
        I_G = Rq @ np.diag(self.model.body_inertia[1]) @ Rq.T
        S = np.array([[0, -c[2], c[1]], [c[2], 0, -c[0]], [-c[1], c[0], 0]])
        M = np.zeros((6, 6))
        M[:3, :3] = m * np.eye(3)
        M[:3, 3:] = -m * S
        M[3:, :3] = m * S
        M[3:, 3:] = I_G - m * S @ S
        return M


@pytest.fixture
def hull_alone():
    made = []

    def make(**kw):
        h = HullAlone(**kw)
        made.append(h)
        return h

    yield make
    for h in made:
        h.close()


# ---------------------------------------------------------------------------------------
# Added mass inside the mass matrix
# ---------------------------------------------------------------------------------------
@pytest.mark.parametrize("dt", [1e-3, 5e-3])
@pytest.mark.parametrize("attitude", ["level", "yaw30_roll30"])
@pytest.mark.parametrize("axis", [0, 1, 2])
def test_body_force_gives_F_over_m_plus_added_mass(hull_alone, dt, attitude, axis):
    h = hull_alone(overrides={"simulation.timestep": dt})
    R = np.eye(3) if attitude == "level" else rot_z(math.radians(30)) @ rot_x(math.radians(30))
    h.set_pose(R)
    F = 20.0
    e = np.zeros(3)
    e[axis] = 1.0
    # Force at the centre of mass (= centre of buoyancy here), along a body axis.
    h.data.xfrc_applied[1, :3] = R @ (F * e)
    m = h.model.body_mass[1]
    # Imlay's spheroid about the CB: diag entries are the added masses along each axis.
    geo = VehicleGeometry.from_params(h.params)
    a = h.params.hull.length / 2
    b = math.sqrt(geo.hull_volume / (4 / 3 * math.pi * a))
    from auv_mj.physics.hull import imlay_added_mass

    ma = imlay_added_mass(a, b, h.params.water.density * geo.hull_volume)[axis, axis]
    T = 0.5
    for _ in range(int(round(T / dt))):
        mujoco.mj_step(h.model, h.data)
    v = h.nu()
    expected = F * T / (m + ma)
    assert v[axis] == pytest.approx(expected, rel=1e-3)  # issue #3: within 0.1 %
    others = np.delete(v, axis)
    assert np.all(np.abs(others) < 1e-6 * expected)
    assert ma > 0.25 * m if axis else ma < 0.05 * m  # slender: sway/heave added mass large


def test_any_symmetric_added_mass_enters_the_mass_matrix(hull_alone):
    """With an arbitrary SPD 6x6 M_A, the first-step acceleration solves
    (M_RB + M_A) nu' = f, assembled independently."""
    rng = np.random.default_rng(3)
    A = rng.normal(size=(6, 6))
    MA = A @ A.T + np.diag([5, 190, 190, 1, 30, 30])  # sway/heave 1.5x the body mass
    h = hull_alone(added_mass=MA, env=Environment(switches=HydroSwitches(
        added_mass_coriolis=False, drag=False, lift=False, restoring=False,
        propeller=False, duct_torque=False, duct_forces=False)))
    f = np.array([3.0, -5.0, 2.0, 0.4, -0.7, 0.2])  # body-frame wrench about the origin
    h.data.qfrc_applied[:6] = f  # level pose: world = body axes
    mujoco.mj_forward(h.model, h.data)
    expected = np.linalg.solve(h.rigid_mass_matrix() + MA, f)
    assert np.allclose(h.data.qacc[:6], expected, rtol=1e-10, atol=1e-12)


def test_added_mass_one_and_a_half_times_the_body_mass_is_stable(hull_alone):
    h0 = hull_alone()
    mass = h0.model.body_mass[1]
    # 1.5 m in sway, centred on the CB (= CoM): move to the origin with H(r).
    cob = h0.hook.coefficients.cob
    MA_b = np.diag([1.0, 1.5 * mass, 1.5 * mass, 0.0, 40.0, 40.0])
    H = np.eye(6)
    H[:3, 3:] = -np.array([[0, -cob[2], cob[1]], [cob[2], 0, -cob[0]], [-cob[1], cob[0], 0]])
    h = hull_alone(added_mass=H.T @ MA_b @ H)
    h.data.xfrc_applied[1, :3] = [0.0, 10.0, 0.0]
    accel = []
    for _ in range(2000):
        mujoco.mj_step(h.model, h.data)
        accel.append(h.data.qacc[1])
    accel = np.array(accel)
    # A lagged added-mass force oscillates with period 2 and diverges at this ratio
    # (docs/mujoco.md section 3c); in the mass matrix the acceleration is constant.
    assert np.allclose(accel, 10.0 / (2.5 * mass), rtol=1e-9)


# ---------------------------------------------------------------------------------------
# Ideal fluid: Kirchhoff's equations conserve energy and impulse; the Munk moment
# ---------------------------------------------------------------------------------------
def test_ideal_fluid_tumbling_conserves_energy_and_impulse(hull_alone):
    h = hull_alone(overrides={"simulation.timestep": 2e-3})
    M = h.rigid_mass_matrix() + h.hook.coefficients.added_mass
    h.set_pose(np.eye(3), np.array([1.0, 0.3, 0.2, 0.2, 0.1, 0.5]))

    def invariants():
        nu = h.nu()
        impulse = M @ nu
        return 0.5 * nu @ impulse, h.R @ impulse[:3]

    E0, P0 = invariants()
    worst_E = worst_P = 0.0
    for k in range(int(30.0 / h.model.opt.timestep)):
        mujoco.mj_step(h.model, h.data)
        if k % 50 == 0:
            E, P = invariants()
            worst_E = max(worst_E, abs(E - E0) / E0)
            worst_P = max(worst_P, np.linalg.norm(P - P0) / np.linalg.norm(P0))
    # Issue #3: within 1e-3 over 30 s (RK4 at 2 ms keeps both near 1e-8).
    assert worst_E < 1e-3 and worst_P < 1e-3
    assert np.abs(h.data.qvel[3:6]).max() > 0.1  # it really tumbled


def test_munk_moment_turns_the_hull_broadside_at_the_analytic_rate(hull_alone):
    h = hull_alone()
    u, w = 1.0, 0.1
    h.set_pose(np.eye(3), np.array([u, 0.0, w, 0.0, 0.0, 0.0]))
    c = h.hook.coefficients
    geo = VehicleGeometry.from_params(h.params)
    a = h.params.hull.length / 2
    b = math.sqrt(geo.hull_volume / (4 / 3 * math.pi * a))
    from auv_mj.physics.hull import imlay_added_mass

    MA_cb = imlay_added_mass(a, b, h.params.water.density * geo.hull_volume)
    munk = (MA_cb[2, 2] - MA_cb[0, 0]) * u * w  # N m about +y (FLU), Fossen 2021 eq. 6.55
    # About the CoM (= CB) rotation and translation decouple; the frozen wrist leaves
    # small products of inertia, so solve with the full 3x3 rotational inertia.
    m, com = h.model.body_mass[1], h.model.body_ipos[1]
    S = np.array([[0, -com[2], com[1]], [com[2], 0, -com[0]], [-com[1], com[0], 0]])
    I_G = h.rigid_mass_matrix()[3:, 3:] + m * S @ S
    expected = np.linalg.solve(I_G + MA_cb[3:, 3:], [0.0, munk, 0.0])
    assert np.allclose(h.data.qacc[3:6], expected, rtol=1e-9, atol=1e-12)
    assert expected[1] > 0  # nose down while the flow comes from below: |alpha| grows
    assert c.added_mass[2, 2] > c.added_mass[0, 0]
    # Destabilizing: the angle of attack grows.
    alpha0 = math.atan2(w, u)
    for _ in range(500):
        mujoco.mj_step(h.model, h.data)
    nu = h.nu()
    assert math.atan2(nu[2], nu[0]) > alpha0 + 0.01


# ---------------------------------------------------------------------------------------
# Currents: everything sees the relative velocity
# ---------------------------------------------------------------------------------------
def test_vehicle_at_the_current_velocity_feels_no_force(hull_alone):
    current = Current(velocity=(0.4, -0.3, 0.0))
    h = hull_alone(env=Environment(current=current), overrides={"hull.cg_below_cb": 0.02})
    h.data.qvel[:3] = current.velocity
    mujoco.mj_forward(h.model, h.data)
    for _ in range(200):
        mujoco.mj_step(h.model, h.data)
    assert np.allclose(h.data.qvel[:3], current.velocity, atol=1e-9)
    assert np.allclose(h.data.qvel[3:6], 0.0, atol=1e-9)


def test_drag_depends_only_on_the_relative_velocity(hull_alone):
    still = hull_alone(env=Environment())
    flowing = hull_alone(env=Environment(current=Current(velocity=(-0.8, 0.2, 0.1))))
    nu_rel = np.array([1.2, -0.15, 0.05, 0.1, 0.05, -0.08])
    still.set_pose(np.eye(3), nu_rel)
    flowing.set_pose(np.eye(3), nu_rel + np.r_[-0.8, 0.2, 0.1, 0, 0, 0])
    assert np.allclose(still.hook.terms["hull_viscous"], flowing.hook.terms["hull_viscous"],
                       rtol=1e-12, atol=1e-12)


def test_drifting_vehicle_approaches_the_current_speed(hull_alone):
    current = Current(velocity=(0.0, 0.5, 0.0))  # broadside current
    h = hull_alone(env=Environment(current=current), overrides={"simulation.timestep": 4e-3})
    rel = []
    for k in range(int(60 / 4e-3)):
        mujoco.mj_step(h.model, h.data)
        if k % 250 == 0:
            rel.append(np.linalg.norm(h.data.qvel[:3] - current.velocity))
    rel = np.array(rel)
    assert np.all(np.diff(rel) <= 1e-9)  # the relative speed only falls
    # Quadratic crossflow drag: the lag decays like 1/t; after 60 s under 3 % remains.
    assert rel[-1] < 0.03 * 0.5


# ---------------------------------------------------------------------------------------
# Restoring forces
# ---------------------------------------------------------------------------------------
def test_neutral_vehicle_hovers_and_b_above_g_rights_it(hull_alone):
    h = hull_alone(env=Environment(), overrides={"hull.cg_below_cb": 0.02})
    phi = math.radians(10)
    h.set_pose(rot_x(phi))
    m = h.model.body_mass[1]
    W = m * h.params.water.gravity
    r_G = h.model.body_ipos[1]
    r_B = h.hook.centre_of_buoyancy  # the hull's and, lumped on it, the appendages'
    up = np.array([0.0, math.sin(phi), math.cos(phi)])  # world z in body axes
    # Weight at G and buoyancy (mesh volumes) at B: a pure couple when neutral.
    geo = VehicleGeometry.from_params(h.params)
    B = h.params.water.density * h.params.water.gravity * geo.displaced_volume
    assert h.hook.buoyancy == pytest.approx(B, rel=1e-12)
    assert B == pytest.approx(W, rel=1e-12)
    f = np.concatenate([(B - W) * up, np.cross(r_G, -W * up) + np.cross(r_B, B * up)])
    expected = np.linalg.solve(h.rigid_mass_matrix() + h.hook.coefficients.added_mass, f)
    nu_dot = np.concatenate([h.R.T @ h.data.qacc[:3], h.data.qacc[3:6]])
    assert np.allclose(nu_dot, expected, rtol=1e-9, atol=1e-12)
    assert nu_dot[3] < 0  # B above G rights the hull: the roll acceleration opposes phi


def test_plant_coefficients_are_derived_from_the_parameters(params):
    c = PlantCoefficients.from_params(params, VehicleGeometry.from_params(params))
    geo = VehicleGeometry.from_params(params)
    assert c.volume == geo.hull_volume
    assert np.allclose(c.cob, geo.centre_of_buoyancy)
    assert np.allclose(c.added_mass, c.added_mass.T)
    assert c.strip_x[0] == pytest.approx(-params.hull.length / 2)
    assert c.strip_x[-1] == pytest.approx(params.hull.length / 2)


def test_accelerating_current_carries_the_hull_with_rho_v_plus_added_mass(hull_alone):
    """Froude-Krylov plus added mass: in an ideal fluid a body in a uniform stream that
    accelerates, U'(t), feels (rho V + M_A) U' (Newman 1977, ch. 4), so from rest
    relative to the water its surge obeys (m + X) u' = (rho V + X) U', X = M_A[0, 0]:
    u(t) - u(0) = k (U(t) - U(0)), k = (rho V + X) / (m + X). Without the
    Froude-Krylov term k would be X / (m + X), about a tenth of it. Tolerance: 1e-4
    of the change, RK4 at 1 ms on a smooth 4 s period (measured error ~1e-9)."""
    current = Current(velocity=(0.5, 0.0, 0.0), amplitude=0.8, period=4.0)
    h = hull_alone(env=Environment(switches=HydroSwitches.ideal_fluid(), current=current))
    h.data.qvel[:3] = current.at(0.0, 0.0)
    mujoco.mj_forward(h.model, h.data)
    c = h.hook.coefficients
    X = float(c.added_mass[0, 0])
    m = float(h.model.body_mass[1])
    k = (c.rho * c.volume + X) / (m + X)
    u0 = current.at(0.0, 0.0)[0]
    worst, swing = 0.0, 0.0
    for _ in range(1500):  # 1.5 s: the current's velocity changes by up to 0.4 m/s
        mujoco.mj_step(h.model, h.data)
        depth = -float(h.data.xpos[1][2])
        du_water = current.at(h.data.time, depth)[0] - u0
        worst = max(worst, abs((h.data.qvel[0] - u0) - k * du_water))
        swing = max(swing, abs(du_water))
    print(f"\nk = {k:.4f} (without Froude-Krylov {X / (m + X):.4f}); worst error"
          f" {worst:.2e} m/s over a {swing:.3f} m/s swing")
    assert swing > 0.3
    assert worst < 1e-4 * swing
    assert abs(h.hook.terms["froude_krylov"][0]) > 0.0
    assert np.allclose(h.data.qvel[1:6], 0.0, atol=1e-9)  # pure surge


def test_a_sheared_current_acts_on_each_strip_at_its_own_depth(hull_alone):
    """The crossflow strips of a pitched, yawed hull in a sheared, pulsing current: the
    hook's viscous wrench equals the strip sum with each strip's relative velocity
    computed from scratch at its own depth (the hull point's velocity v + omega x r
    minus the current there, in body axes), to 1e-12. The shear's share is
    checked to matter (it moves the wrench by more than 1 %)."""
    current = Current(velocity=(0.3, -0.4, 0.0), shear=(0.08, 0.12, 0.0),
                      amplitude=0.5, period=9.0)
    h = hull_alone(env=Environment(switches=HydroSwitches(added_mass=False,
                                                          added_mass_coriolis=False,
                                                          lift=False, restoring=False),
                                   current=current))
    R = rot_z(0.6) @ np.array([[math.cos(0.5), 0, math.sin(0.5)], [0, 1, 0],
                               [-math.sin(0.5), 0, math.cos(0.5)]])  # pitched 29 deg
    nu = np.array([0.9, 0.25, -0.1, 0.05, 0.15, -0.2])
    h.data.time = 2.3
    h.set_pose(R, nu)
    c = h.hook.coefficients
    got = np.array(h.hook.terms["hull_viscous"])
    p0 = h.data.xpos[1].copy()
    v_w, w_b = h.data.qvel[:3].copy(), h.data.qvel[3:6].copy()
    Y = Z = M = N = 0.0
    for x, k in zip(c.strip_x, c.strip_k):
        r_b = np.array([x, 0.0, 0.0])
        point = p0 + R @ r_b
        v_point = R.T @ (v_w - np.array(current.at(h.data.time, -point[2]))) + np.cross(w_b, r_b)
        lat, vert = v_point[1], v_point[2]
        dY, dZ = -k * abs(lat) * lat, -k * abs(vert) * vert
        Y, Z, M, N = Y + dY, Z + dZ, M - x * dZ, N + x * dY
    assert got[1:3] == pytest.approx([Y, Z], rel=1e-12, abs=1e-12)
    assert got[4:6] == pytest.approx([M, N], rel=1e-12, abs=1e-12)
    flat = hull_alone(env=Environment(switches=h.hook.switches, current=Current(
        velocity=current.at(h.data.time, -p0[2]))))  # same current at the origin, unsheared
    flat.data.time = 2.3
    flat.set_pose(R, nu)
    assert np.abs(np.array(flat.hook.terms["hull_viscous"]) - got).max() > 0.01 * np.abs(got).max()


def test_plant_coefficients_are_derived_once_per_parameters_and_geometry():
    """from_params caches: equal parameters and the same geometry give the same object,
    equal field by field to a fresh derivation and read-only (no holder can change
    what another sees); other parameters or another geometry object derive anew."""
    import dataclasses

    p = default_params()
    geo = VehicleGeometry.from_params(p)
    a = PlantCoefficients.from_params(p, geo)
    assert PlantCoefficients.from_params(with_overrides(p, {}), geo) is a
    fresh = PlantCoefficients.derive(p, geo)
    for f in dataclasses.fields(a):
        x, y = getattr(a, f.name), getattr(fresh, f.name)
        if isinstance(x, np.ndarray):
            assert np.array_equal(x, y) and not x.flags.writeable
        elif isinstance(x, float):
            assert x == y or (math.isnan(x) and math.isnan(y))
    with pytest.raises(ValueError, match="read-only"):
        a.added_mass[0, 0] = 1.0
    q = with_overrides(p, {"water.density": 1000.0})
    b = PlantCoefficients.from_params(q, VehicleGeometry.from_params(q))
    assert b is not a and b.rho == 1000.0
    assert PlantCoefficients.from_params(p, VehicleGeometry._build(p)) is not a
