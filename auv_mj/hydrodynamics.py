"""The water's forces on the vehicle, applied inside every MuJoCo step.

This is the paper's equation 3.1, M nu' + C(nu) nu + D(nu) nu + g(eta) = tau + tau_E
(Cavallo et al. 2004; Fossen 2021, eq. 6.1 with currents, section 10.3), split between
MuJoCo and this module:

* MuJoCo owns the rigid-body inertia M_RB and Coriolis C_RB of every body, gravity on
  every body, the wrist constraints and the actuators. Its own fluid model is off
  (``option density = 0``), so nothing here is counted twice.
* :class:`HydroHook` adds, from the ``mjcb_control`` hook (:mod:`auv_mj.hooks`), the
  terms MuJoCo lacks. Everything uses the velocity relative to the water,
  nu_r = nu - nu_c, nu_c = [R^T V_c, 0]:

  - **added mass** M_A of the hull *inside the mass matrix*: ``d.M += T^T M_A T`` with
    T = blkdiag(R^T, I), then ``mj_factorM`` (mujoco-notes.md 3c). Never a force from
    a previous acceleration. M_A is Imlay's prolate spheroid (eq. 3.4 of the paper;
    :func:`auv_mj.hydro.imlay_added_mass`) of the hull's length and mesh volume,
    centred on the centre of buoyancy and moved to the hull origin with Fossen's
    H(r) transform (M_O = H^T M_B H);
  - **added-mass Coriolis** -C_A(nu_r) nu_r (with the Munk moment) plus the frame terms
    of the generalized acceleration: MuJoCo's free-joint linear velocity is the world
    velocity, so M_A nu_r' = M_A T q'' - M_A[:, :3] (omega x v_r + R^T V_c'), where
    V_c' is the current's rate along the path;
  - **drag**: axial X = -1/2 rho CD(Re) A_f |u_r| u_r with Hoerner's streamlined-body
    CD (ITTC-57 friction); crossflow drag in sway/yaw and heave/pitch by strip theory
    (Fossen's crossflow integral with both planes, refs 4.2); roll skin friction;
  - **lift**: the slender-body normal force of the blunt stern, rho A_base cos(a/2)
    u_r v_cross at the stern plane (refs 4.3, Jorgensen's linear term); the Munk moment
    comes from C_A, the nonlinear crossflow part from the strip drag;
  - **restoring**: buoyancy rho g V (mesh volume) at the centre of buoyancy; weight is
    MuJoCo's gravity on every body;
  - **screw**: Wageningen B-series thrust and torque (:class:`auv_mj.propeller.BSeriesScrew`,
    four quadrants) from the screw's absolute spin and the axial water speed at the
    screw, Va = (1 - w) u_a; thrust (1 - t) T along the duct axis at the screw disc and
    the water torque -Q on the screw body, so that the drive's reaction reaches the hull
    through the shaft motor (paper 3.6);
  - **duct**: the finned duct's counter-torque from the swirl the screw leaves, by blade
    elements on the stator fins (refs 5), with the nozzle's skin friction; the side
    force and drag of a duct tilted to the flow (a ring wing); both act on the duct
    body, so they load the wrist and its servos.

The force computation is :func:`hull_wrench` and friends: pure functions of a
:class:`PlantCoefficients` object and the state, so a compiled version can replace
them and be checked against them.

Frames: world z up; hull body frame FLU. Body wrenches are [X Y Z K M N] about the
hull frame origin. Units SI.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import mujoco
import numpy as np

from auv_mj import hydro
from auv_mj.environment import Environment
from auv_mj.geometry import VehicleGeometry, hull_profile
from auv_mj.mjcf import names as N
from auv_mj.params import VehicleParams
from auv_mj.propeller import BSeriesScrew

__all__ = [
    "PlantCoefficients",
    "HydroHook",
    "hull_wrench",
    "duct_fin_torque",
    "disk_axial_flow",
    "ring_wing_force",
]

_TWO_PI = 2.0 * math.pi


# --------------------------------------------------------------------------------------
# Coefficients: every number the force model uses, derived once
# --------------------------------------------------------------------------------------
@dataclass(frozen=True)
class PlantCoefficients:
    """The force model's parameters, derived from the vehicle parameters and geometry.

    Attributes (SI, hull frame FLU unless said):
        rho, gravity, nu_water: water density, gravity, kinematic viscosity.
        volume: hull displaced volume (m^3), from the mesh.
        cob: centre of buoyancy (3,).
        added_mass: (6, 6) M_A about the hull origin, body axes.
        length, diameter, frontal_area: hull size (m, m^2).
        strip_x, strip_k: crossflow stations (m) and 0.5 rho Cd D(x) dx (kg/m^2 * m).
        base_area, stern_x: stern base area (m^2) for the base lift (0 disables), x of
            the stern plane (m).
        roll_k: roll skin-friction damping, K = -roll_k |p| p (N m s^2).
        screw: the B-series screw model.
        fin_r, fin_dr: fin radial stations and widths (m).
        fin_count, fin_chord, fin_pitch: stator fins (-, m, rad).
        fin_lift_slope, fin_stall, fin_cd0, flat_plate_cn: fin section model.
        duct_radius, hub_radius, duct_chord: nozzle inner radius, stator hub radius,
            nozzle axial length (m).
        duct_skin_k: 2 * 0.5 rho Cf (2 pi R Ld) R^2, for the nozzle's skin torque.
        duct_ref_area, duct_lift_slope, duct_drag_k: ring-wing reference area D c (m^2),
            lift slope per rad, and skin-drag factor 0.5 rho Cf S_wet (kg/m).
    """

    rho: float
    gravity: float
    nu_water: float
    volume: float
    cob: np.ndarray
    added_mass: np.ndarray
    length: float
    diameter: float
    frontal_area: float
    strip_x: np.ndarray
    strip_k: np.ndarray
    base_area: float
    stern_x: float
    roll_k: float
    screw: BSeriesScrew
    fin_r: np.ndarray
    fin_dr: np.ndarray
    fin_count: int
    fin_chord: float
    fin_pitch: float
    fin_lift_slope: float
    fin_stall: float
    fin_cd0: float
    flat_plate_cn: float
    duct_radius: float
    hub_radius: float
    duct_chord: float
    duct_skin_k: float
    duct_ref_area: float
    duct_lift_slope: float
    duct_drag_k: float
    screw_disk_area: float = field(init=False)

    def __post_init__(self) -> None:
        r = self.screw.diameter / 2
        object.__setattr__(self, "screw_disk_area", math.pi * r * r)

    @classmethod
    def from_params(cls, p: VehicleParams, geo: VehicleGeometry | None = None,
                    *, paper_torque: bool = False) -> "PlantCoefficients":
        """Derive the coefficients.

        Args:
            p: vehicle parameters.
            geo: their geometry (built if None).
            paper_torque: use the paper's constant K_Q (0.015) instead of the B-series
                torque polynomial (thrust stays B-series).
        """
        geo = geo or VehicleGeometry.from_params(p)
        h, hy, rho = p.hull, p.hydro, p.water.density
        volume = geo.hull_volume
        cob = geo.centre_of_buoyancy
        # Equivalent spheroid: the hull's length and displaced volume.
        a = h.length / 2
        b = math.sqrt(volume / (4.0 / 3.0 * math.pi * a))
        MA_b = hydro.imlay_added_mass(a, b, rho * volume, roll_ratio=hy.roll_added_inertia_ratio)
        # Move from the CB to the hull origin: nu_B = H nu_O, H = [[I, -S(r)], [0, I]].
        H = np.eye(6)
        rx, ry, rz = cob
        H[:3, 3:] = -np.array([[0.0, -rz, ry], [rz, 0.0, -rx], [-ry, rx, 0.0]])
        MA = H.T @ MA_b @ H
        # Crossflow strips over the hull profile, trapezoid weights.
        prof = hull_profile(p)[::-1]  # stern to nose, x increasing
        xs = np.linspace(prof[0, 0], prof[-1, 0], hy.strip_count)
        diam = 2.0 * np.interp(xs, prof[:, 0], prof[:, 1])
        wts = hydro.trapezoid_weights(xs)
        strip_k = 0.5 * rho * hy.crossflow_cd * diam * wts
        R = h.diameter / 2
        # Wetted area of a streamlined body ~ 0.75 pi D L (refs 4.1, Hoerner).
        s_wet = 0.75 * math.pi * h.diameter * h.length
        roll_k = 0.5 * rho * hy.roll_skin_cf * s_wet * R**3
        s = p.screw
        screw = BSeriesScrew(
            diameter=s.diameter,
            pitch_ratio=s.pitch_ratio,
            blade_area_ratio=s.blade_area_ratio,
            blades=s.blades,
            wake_fraction=s.wake_fraction,
            thrust_deduction=s.thrust_deduction,
            kq_constant=s.paper_torque_coefficient if paper_torque else None,
        )
        d = p.duct
        R_d, r_h = d.inner_diameter / 2, d.hub_diameter / 2
        edges = np.linspace(r_h, R_d, hy.fin_stations + 1)
        D_d = d.inner_diameter + 2 * d.wall_thickness
        aspect = 2.0 * D_d / d.chord  # ring wing ~ planar wing of twice its aspect ratio
        lift_slope = _TWO_PI * aspect / (aspect + 2.0) if hy.duct_side_force else 0.0
        return cls(
            rho=rho,
            gravity=p.water.gravity,
            nu_water=p.water.kinematic_viscosity,
            volume=volume,
            cob=np.array(cob),
            added_mass=MA,
            length=h.length,
            diameter=h.diameter,
            frontal_area=math.pi * R * R,
            strip_x=xs,
            strip_k=strip_k,
            base_area=math.pi * (h.stern_diameter / 2) ** 2 if hy.base_lift else 0.0,
            stern_x=-h.length / 2,
            roll_k=roll_k,
            screw=screw,
            fin_r=0.5 * (edges[1:] + edges[:-1]),
            fin_dr=np.diff(edges),
            fin_count=d.fin_count,
            fin_chord=d.fin_chord,
            fin_pitch=d.fin_pitch,
            fin_lift_slope=hy.fin_lift_slope,
            fin_stall=hy.fin_stall,
            fin_cd0=hy.fin_cd0,
            flat_plate_cn=hy.flat_plate_cn,
            duct_radius=R_d,
            hub_radius=r_h,
            duct_chord=d.chord,
            duct_skin_k=2 * 0.5 * rho * hy.duct_cf * (_TWO_PI * R_d * d.chord) * R_d * R_d,
            duct_ref_area=D_d * d.chord,
            duct_lift_slope=lift_slope,
            duct_drag_k=0.5 * rho * hy.duct_cf * 2.0 * math.pi * D_d * d.chord,
        )


# --------------------------------------------------------------------------------------
# Pure force functions
# --------------------------------------------------------------------------------------
def hull_wrench(c: PlantCoefficients, nu_r, *, drag: bool = True, lift: bool = True) -> np.ndarray:
    """Viscous wrench on the hull (drag and lift), body frame, about the hull origin.

    Args:
        c: coefficients.
        nu_r: [u v w p q r] relative to the water, FLU body frame (m/s, rad/s).
        drag: include axial, crossflow and roll drag.
        lift: include the base lift.

    Returns:
        (6,) [X Y Z K M N] in N and N m.
    """
    u, v, w, p, q, r = (float(x) for x in nu_r)
    X = Y = Z = K = M = Nn = 0.0
    if drag:
        speed = math.sqrt(u * u + v * v + w * w)
        cd = hydro.hoerner_axial_cd(c.length, c.diameter, speed, c.nu_water)
        X -= 0.5 * c.rho * cd * c.frontal_area * abs(u) * u
        vx = v + c.strip_x * r  # lateral section velocity (FLU)
        wx = w - c.strip_x * q  # vertical section velocity
        dY = -c.strip_k * np.abs(vx) * vx
        dZ = -c.strip_k * np.abs(wx) * wx
        Y += float(dY.sum())
        Z += float(dZ.sum())
        M -= float(c.strip_x @ dZ)
        Nn += float(c.strip_x @ dY)
        K -= c.roll_k * abs(p) * p
    if lift and c.base_area > 0.0 and u > 0.0:
        cross = math.sqrt(v * v + w * w)
        if cross > 0.0:
            alpha = math.atan2(cross, u)
            k = -c.rho * c.base_area * math.cos(0.5 * alpha) * u
            fy, fz = k * v, k * w
            Y += fy
            Z += fz
            # moment of a force at (stern_x, 0, 0): (x, 0, 0) x (0, fy, fz)
            M -= c.stern_x * fz
            Nn += c.stern_x * fy
    return np.array([X, Y, Z, K, M, Nn])


def disk_axial_flow(thrust: float, va: float, rho: float, area: float) -> float:
    """Axial water speed through the screw disc (m/s), actuator-disc theory.

    V = (Va + sqrt(Va^2 + 2 T / (rho A))) / 2, i.e. Va (1 + sqrt(1 + C_T)) / 2 for
    C_T = T / (0.5 rho A Va^2), finite at Va = 0 (refs 1.4, 5). Never negative.
    """
    t = max(thrust, 0.0)
    return max(0.5 * (va + math.sqrt(va * va + 2.0 * t / (rho * area))), 0.0)


def duct_fin_torque(c: PlantCoefficients, screw_torque: float, axial_flow: float,
                    spin: float) -> float:
    """Torque of the water on the finned duct about its axis (N m), + = screw's sense.

    Blade elements on the stator fins in the free-vortex swirl the screw leaves,
    v_t(r) = K/r with K = Q_p / (rho V_x pi (R^2 - r_h^2)) (physics-references 5):
    W_t = v_t - Omega r, phi = atan2(W_t, V_x), alpha = phi - beta_f,
    dQ = N_f r 0.5 rho W^2 c (C_L cos phi + C_D sin phi) dr; thin-airfoil lift up to the
    stall angle, flat plate beyond. Plus the nozzle's skin-friction torque.

    Args:
        c: coefficients.
        screw_torque: Q_p, the screw's torque on the water (N m, + in its sense).
        axial_flow: V_x through the duct (m/s, >= 0).
        spin: Omega, the duct's absolute spin rate about its axis (rad/s, + = screw sense).
    """
    vx = max(axial_flow, 0.0)
    # With no axial flow the swirl is undefined; 5 cm/s only regularizes K (the fins
    # then see the flat-plate drag of their own spin, as refs 5's propeller-off case).
    kvort = screw_torque / (c.rho * max(vx, 0.05) * math.pi * (c.duct_radius**2 - c.hub_radius**2))
    q = 0.0
    half_rho_c = 0.5 * c.rho * c.fin_chord
    for r, dr in zip(c.fin_r, c.fin_dr):
        wt = kvort / r - spin * r
        phi = math.atan2(wt, vx)
        alpha = phi - c.fin_pitch
        if abs(alpha) <= c.fin_stall:
            cl, cd = c.fin_lift_slope * alpha, c.fin_cd0
        else:
            cn = c.flat_plate_cn * math.sin(alpha)
            cl, cd = cn * math.cos(alpha), c.fin_cd0 + cn * math.sin(alpha)
        w2 = vx * vx + wt * wt
        q += r * half_rho_c * w2 * (cl * math.cos(phi) + cd * math.sin(phi)) * dr
    q *= c.fin_count
    omega_r = spin * c.duct_radius
    q -= c.duct_skin_k / c.duct_radius * math.sqrt(vx * vx + omega_r * omega_r) * omega_r
    return q


def ring_wing_force(c: PlantCoefficients, axis, velocity) -> np.ndarray:
    """Side force and skin drag of the nozzle moving at ``velocity`` relative to the water.

    The lateral part of the relative velocity, l = u - (u.n) n, meets a ring wing of
    lift slope C_L,a (Kuchemann & Weber: a ring lifts like a planar wing of twice its
    aspect ratio D/c) and reference area D c: F = -0.5 rho S C_L,a |u.n| l, plus skin
    drag -0.5 rho Cf S_wet |u| u. World frame in and out (N).
    """
    n = np.asarray(axis, dtype=float)
    u = np.asarray(velocity, dtype=float)
    a = float(u @ n)
    lateral = u - a * n
    speed = math.sqrt(float(u @ u))
    return (-0.5 * c.rho * c.duct_ref_area * c.duct_lift_slope * abs(a)) * lateral - (
        c.duct_drag_k * speed
    ) * u


# --------------------------------------------------------------------------------------
# The hook
# --------------------------------------------------------------------------------------
def _hull_block_csr(m: mujoco.MjModel, dof0: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Positions in ``d.M`` (CSR, lower triangle) of the 6x6 block of dofs dof0..dof0+5."""
    ks, rows, cols = [], [], []
    for i in range(6):
        row = dof0 + i
        adr, nnz = int(m.M_rowadr[row]), int(m.M_rownnz[row])
        colind = m.M_colind[adr : adr + nnz]
        for j in range(i + 1):
            hits = np.flatnonzero(colind == dof0 + j)
            if len(hits) != 1:
                raise RuntimeError("hull mass-matrix block is not dense (simple body?)")
            ks.append(adr + int(hits[0]))
            rows.append(i)
            cols.append(j)
    return np.array(ks), np.array(rows), np.array(cols)


class HydroHook:
    """Applies the hydrodynamic, restoring and propulsive forces of one simulator.

    Register it with :meth:`auv_mj.sim.Simulator.add_hook`; the simulator does so when
    it is given an :class:`~auv_mj.environment.Environment`.

    Attributes:
        coefficients: the :class:`PlantCoefficients`.
        environment: switches and current.
        terms: the last computed terms, for logging: name -> array (body-frame hull
            wrenches [X Y Z K M N]; screw thrust/torque and duct torque as scalars).
    """

    def __init__(self, sim, environment: Environment, *, paper_torque: bool = False):
        m = sim.model
        self.environment = environment
        self.switches = environment.switches
        self.current = environment.current
        self.coefficients = PlantCoefficients.from_params(
            sim.params, sim.geometry, paper_torque=paper_torque
        )
        self.clamped = sim.clamped
        self.hull = sim.body_ids[N.HULL]
        self.screw = sim.body_ids[N.SCREW]
        self.duct = sim.body_ids[N.DUCT]
        self.screw_site = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, N.SCREW_CENTRE)
        self.duct_site = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, N.DUCT_CENTRE)
        self._csr = None if self.clamped else _hull_block_csr(m, 0)
        self._res = np.zeros(6)
        self.terms: dict[str, np.ndarray | float] = {}
        if not self.switches.restoring:
            m.opt.gravity[:] = 0.0  # this simulator's own model; weight and buoyancy off

    # The current's velocity and rate at the hull origin, world frame.
    def _current(self, d: mujoco.MjData) -> tuple[np.ndarray, np.ndarray]:
        if not self.switches.current:
            return np.zeros(3), np.zeros(3)
        depth = -float(d.xpos[self.hull][2])
        depth_rate = 0.0 if self.clamped else -float(d.qvel[2])
        vc = np.array(self.current.at(d.time, depth))
        dvc = np.array(self.current.rate(d.time, depth, depth_rate))
        return vc, dvc

    def __call__(self, m: mujoco.MjModel, d: mujoco.MjData) -> None:
        vc, dvc = self._current(d)
        if not self.clamped:
            self._hull(m, d, vc, dvc)
        self._propulsion(m, d, vc)

    def _hull(self, m, d, vc, dvc) -> None:
        c, sw = self.coefficients, self.switches
        R = d.xmat[self.hull].reshape(3, 3)
        v_b = R.T @ d.qvel[0:3]
        w_b = d.qvel[3:6].copy()
        vc_b = R.T @ vc
        v_r = v_b - vc_b
        nu_r = np.concatenate([v_r, w_b])
        MA = c.added_mass
        f = np.zeros(6)
        if sw.added_mass:
            # M += T^T M_A T, T = blkdiag(R^T, I) (mujoco-notes.md 3c).
            A = np.empty((6, 6))
            A[:3, :3] = R @ MA[:3, :3] @ R.T
            A[:3, 3:] = R @ MA[:3, 3:]
            A[3:, :3] = A[:3, 3:].T
            A[3:, 3:] = MA[3:, 3:]
            k, i, j = self._csr
            d.M[k] += A[i, j]
            mujoco.mj_factorM(m, d)
            # Frame terms of the generalized acceleration and of the current's rate.
            wxv = np.array([
                w_b[1] * v_r[2] - w_b[2] * v_r[1],
                w_b[2] * v_r[0] - w_b[0] * v_r[2],
                w_b[0] * v_r[1] - w_b[1] * v_r[0],
            ])
            f_frame = MA[:, :3] @ (wxv + R.T @ dvc)
            f += f_frame
            self.terms["added_mass_frame"] = f_frame
        if sw.added_mass_coriolis:
            f_ca = hydro.added_mass_coriolis_force(MA, nu_r)
            f += f_ca
            self.terms["added_mass_coriolis"] = f_ca
        if sw.drag or sw.lift:
            f_v = hull_wrench(c, nu_r, drag=sw.drag, lift=sw.lift)
            f += f_v
            self.terms["hull_viscous"] = f_v
        if sw.restoring:
            # Buoyancy rho g V up (world) at the centre of buoyancy.
            fb = R.T @ np.array([0.0, 0.0, c.rho * c.gravity * c.volume])
            r = c.cob
            tb = np.array([r[1] * fb[2] - r[2] * fb[1], r[2] * fb[0] - r[0] * fb[2],
                           r[0] * fb[1] - r[1] * fb[0]])
            f_b = np.concatenate([fb, tb])
            f += f_b
            self.terms["buoyancy"] = f_b
        # Free joint: linear dofs take world forces, angular dofs body torques.
        d.qfrc_passive[0:3] += R @ f[:3]
        d.qfrc_passive[3:6] += f[3:]

    def _propulsion(self, m, d, vc) -> None:
        c, sw = self.coefficients, self.switches
        if not (sw.propeller or sw.duct_torque or sw.duct_forces):
            return
        axis = d.xmat[self.duct].reshape(3, 3)[:, 2].copy()  # duct axis n (world)
        res = self._res
        mujoco.mj_objectVelocity(m, d, mujoco.mjtObj.mjOBJ_SITE, self.screw_site, res, 0)
        u_screw = res[3:6] - vc  # screw centre relative to the water (world)
        screw_spin = float(d.cvel[self.screw][0:3] @ axis)  # absolute, about n
        ua = float(u_screw @ axis)
        va = c.screw.advance_speed(ua)
        thrust, torque = c.screw.thrust_torque(screw_spin / _TWO_PI, va, c.rho)
        if sw.propeller:
            force = c.screw.effective_thrust(thrust) * axis
            mujoco.mj_applyFT(m, d, force, -torque * axis, d.site_xpos[self.screw_site],
                              self.screw, d.qfrc_passive)
        self.terms["screw_thrust"] = thrust
        self.terms["screw_torque"] = torque
        mujoco.mj_objectVelocity(m, d, mujoco.mjtObj.mjOBJ_SITE, self.duct_site, res, 0)
        duct_spin = float(res[0:3] @ axis)
        u_duct = res[3:6] - vc
        q_duct = 0.0
        if sw.duct_torque:
            vx = disk_axial_flow(thrust if sw.propeller else 0.0, va, c.rho, c.screw_disk_area)
            q_duct = duct_fin_torque(c, torque if sw.propeller else 0.0, vx, duct_spin)
        f_duct = ring_wing_force(c, axis, u_duct) if sw.duct_forces else np.zeros(3)
        if sw.duct_torque or sw.duct_forces:
            mujoco.mj_applyFT(m, d, f_duct, q_duct * axis, d.site_xpos[self.duct_site],
                              self.duct, d.qfrc_passive)
        self.terms["duct_torque"] = q_duct
        self.terms["duct_force"] = f_duct


def hull_velocity_body(d: mujoco.MjData, hull: int) -> np.ndarray:
    """Hull body-frame velocity nu = [u v w p q r] (FLU) from a free-joint state."""
    R = d.xmat[hull].reshape(3, 3)
    return np.concatenate([R.T @ d.qvel[0:3], d.qvel[3:6]])

