"""The force model: its coefficients and the pure force functions.

:class:`PlantCoefficients` derives every coefficient once from the vehicle parameters
and geometry; :func:`hull_wrench`, :func:`duct_fin_torque`, :func:`ring_wing_force`
and :func:`disk_axial_flow` are pure functions of them and of the state (numpy and
math only), shared by the plant's hook (:mod:`auv_mj.plant.hydro_hook`), its compiled
twin, and the controllers' models (the trim's duct torque, the guidance's speed
table). Frames: hull body frame FLU, wrenches [X Y Z K M N] about the hull origin;
SI units.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field

import numpy as np

from auv_mj.base.frames import R_BODY_WRIST
from auv_mj.base.params import VehicleParams
from auv_mj.physics import hull as hydro
from auv_mj.physics.body_of_revolution import BodyOfRevolution
from auv_mj.physics.hull import hull_profile
from auv_mj.physics.hull_coefficients import move_mass_matrix, strip_added_mass
from auv_mj.physics.propeller import BSeriesScrew

_TWO_PI = 2.0 * math.pi
VX_MIN = 0.05
"""Floor of the axial flow through the stator fins (m/s): with no through-flow the
swirl and its momentum flux are undefined; 5 cm/s regularizes them."""
CASCADE_ITERATIONS = 40
"""Most Illinois steps of the fins' cascade deflection (:func:`cascade_deflection`);
it stops earlier, at a residual of :data:`CASCADE_TOL` of the bracket's initial width."""
CASCADE_TOL = 1e-10


def weinig_factor(sigma):
    """Weinig's lift factor of an unstaggered cascade of flat plates (-).

    k = (2 / (pi sigma)) tanh(pi sigma / 2) at solidity sigma = chord / spacing: the
    lift of a plate in the cascade over that of the isolated plate, both at the angle
    of the vector-mean flow (F. Weinig, Die Stroemung um die Schaufeln von
    Turbomaschinen, 1935; from memory). k -> 1 for sigma -> 0 (isolated plate) and
    k -> 2 / (pi sigma) for sigma -> infinity, where the flow leaves along the plates
    (zero deviation); tests/test_fidelity.py checks it against a discrete-vortex
    solution of the cascade. Scalar or array.
    """
    x = 0.5 * math.pi * np.asarray(sigma, dtype=float)
    return np.where(x > 0.0, np.tanh(x) / np.where(x > 0.0, x, 1.0), 1.0)


# from_params' cache: (params, id(geometry)) -> (geometry, coefficients), oldest first
_COEFFICIENTS: dict[tuple, tuple] = {}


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
        roll_k, roll_radius: roll skin friction of the hull, K = -roll_k sqrt(u^2 +
            (p roll_radius)^2) p with roll_k = 0.5 rho Cf int r^2 dS (kg m) and
            roll_radius = int r^3 dS / int r^2 dS (m) over the lateral surface
            (docs/fidelity.md, roll damping).
        added_mass_model: ``[hydro] added_mass_model`` ("spheroid", "strip",
            "strip_uncorrected").
        screw: the B-series screw model.
        thrust_deduction: t, the added resistance t T of the hull (docs/fidelity.md).
        fin_r, fin_dr: fin radial stations and widths (m).
        fin_kw: Weinig's cascade lift factor of each station (-), (2/(pi sigma))
            tanh(pi sigma/2) at the local solidity sigma = N_f c / (2 pi r).
        fin_count, fin_chord, fin_pitch: stator fins (-, m, rad).
        fin_lift_slope, fin_stall, fin_cd0, flat_plate_cn: fin section model.
        duct_radius, hub_radius, duct_chord: nozzle inner radius, stator hub radius,
            nozzle axial length (m).
        duct_skin_k: 0.5 rho Cf 2 pi Ld (R_i^3 + R_o^3), the nozzle's skin torque per
            unit axial flow and spin (both walls, each at its own radius).
        duct_ref_area, duct_lift_slope, duct_drag_k: ring-wing reference area D c (m^2),
            lift slope per rad, and skin-drag factor 0.5 rho Cf S_wet (kg/m) with
            S_wet = pi (D_i + D_o) Ld, the inner and the outer wall.
        appendages: the buoyancy of what the wrist, duct and drive bodies displace aft
            of the stern plane: (body name, rho g V (N), centroid in the body frame
            (3,), its home position in the hull frame (3,)) each (docs/fidelity.md).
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
    roll_radius: float
    added_mass_model: str
    screw: BSeriesScrew
    thrust_deduction: float
    fin_r: np.ndarray
    fin_dr: np.ndarray
    fin_kw: np.ndarray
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
    appendages: tuple = ()
    screw_disk_area: float = field(init=False)
    fin_stations: tuple = field(init=False, repr=False)

    def __post_init__(self) -> None:
        r = self.screw.diameter / 2
        object.__setattr__(self, "screw_disk_area", math.pi * r * r)
        # (r, dr, sigma/2, Weinig's k) per fin station
        half_sigma = (self.fin_count * self.fin_chord / (4.0 * math.pi * self.fin_r)).tolist()
        object.__setattr__(
            self, "fin_stations",
            tuple(zip(self.fin_r.tolist(), self.fin_dr.tolist(), half_sigma,
                      self.fin_kw.tolist())),
        )

    @classmethod
    def from_params(cls, p: VehicleParams, geo) -> "PlantCoefficients":
        """The coefficients of ``p`` and its geometry ``geo``: a pure function of them,
        so it is derived once per process for equal parameters and the same geometry
        object (about 2 ms each time otherwise: an environment re-derives them at every
        reset, when it draws a new current) and shared, its arrays read-only. Derived
        by :meth:`derive` (see there for the arguments).
        """
        key = (p, id(geo))
        hit = _COEFFICIENTS.get(key)
        if hit is not None and hit[0] is geo:  # the geometry held there: no reused id
            return hit[1]
        c = cls.derive(p, geo)
        for f in dataclasses.fields(c):
            value = getattr(c, f.name)
            if isinstance(value, np.ndarray):
                value.flags.writeable = False
        if len(_COEFFICIENTS) >= 16:  # a study varies a few parameters: keep the recent
            _COEFFICIENTS.pop(next(iter(_COEFFICIENTS)))
        _COEFFICIENTS[key] = (geo, c)
        return c

    @classmethod
    def derive(cls, p: VehicleParams, geo) -> "PlantCoefficients":
        """Derive the coefficients (:meth:`from_params` caches them).

        Args:
            p: vehicle parameters. ``[screw] torque_model = "paper"`` uses the paper's
                constant K_Q (0.015) instead of the B-series torque polynomial (thrust
                stays B-series).
            geo: their geometry (:class:`auv_mj.model.geometry.VehicleGeometry`; its
                mesh's ``hull_volume`` (m^3) and ``centre_of_buoyancy`` (m, hull frame),
                its ``centre`` and ``appendages``).
        """
        h, hy, rho = p.hull, p.hydro, p.water.density
        volume = geo.hull_volume
        cob = geo.centre_of_buoyancy
        body = BodyOfRevolution.from_hull_params(h)  # the exact profile, hull frame
        if hy.added_mass_model == "spheroid":
            # Imlay's spheroid of the hull's length and (mesh) volume, at the CB.
            a = h.length / 2
            b = math.sqrt(volume / (4.0 / 3.0 * math.pi * a))
            MA_b = hydro.imlay_added_mass(a, b, rho * volume,
                                          roll_ratio=hy.roll_added_inertia_ratio)
            # Move from the CB to the hull origin: M_O = H^T M_B H (Fossen 2021, ch. 3).
            MA = move_mass_matrix(MA_b, cob)
        else:
            # Strip theory on the profile (Newman 1977), with Lewis's (1929) 3-D end
            # correction from the equal-volume spheroid unless "strip_uncorrected";
            # X_udot and K_pdot of that spheroid (docs/validation-remus.md, last section).
            MA = strip_added_mass(body, rho, j_factors=hy.added_mass_model == "strip",
                                  roll_ratio=hy.roll_added_inertia_ratio)
        # Crossflow strips over the hull profile, trapezoid weights.
        prof = hull_profile(p)[::-1]  # stern to nose, x increasing
        xs = np.linspace(prof[0, 0], prof[-1, 0], hy.strip_count)
        diam = 2.0 * np.interp(xs, prof[:, 0], prof[:, 1])
        wts = hydro.trapezoid_weights(xs)
        strip_k = 0.5 * rho * hy.crossflow_cd * diam * wts
        R = h.diameter / 2
        # Roll skin friction: the wall stress 0.5 rho Cf |W| W along the wall's velocity
        # relative to the water, W = (u, p r), lever arm r, over the lateral surface.
        i2, i3 = body.surface_moment(2.0), body.surface_moment(3.0)
        roll_k = 0.5 * rho * hy.roll_skin_cf * i2
        s = p.screw
        screw = BSeriesScrew(
            diameter=s.diameter,
            pitch_ratio=s.pitch_ratio,
            blade_area_ratio=s.blade_area_ratio,
            blades=s.blades,
            wake_fraction=s.wake_fraction,
            thrust_deduction=s.thrust_deduction,
            kq_constant=s.paper_torque_coefficient if s.torque_model == "paper" else None,
        )
        d = p.duct
        R_d, r_h = d.inner_diameter / 2, d.hub_diameter / 2
        edges = np.linspace(r_h, R_d, hy.fin_stations + 1)
        fin_r = 0.5 * (edges[1:] + edges[:-1])
        D_d = d.inner_diameter + 2 * d.wall_thickness
        R_o = D_d / 2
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
            roll_radius=i3 / i2,
            added_mass_model=hy.added_mass_model,
            screw=screw,
            thrust_deduction=s.thrust_deduction,
            fin_r=fin_r,
            fin_dr=np.diff(edges),
            fin_kw=weinig_factor(d.fin_count * d.fin_chord / (_TWO_PI * fin_r)),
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
            duct_skin_k=0.5 * rho * hy.duct_cf * _TWO_PI * d.chord * (R_d**3 + R_o**3),
            duct_ref_area=D_d * d.chord,
            duct_lift_slope=lift_slope,
            duct_drag_k=0.5 * rho * hy.duct_cf * math.pi * (d.inner_diameter + D_d) * d.chord,
            appendages=tuple(
                (name, rho * p.water.gravity * v, np.array(cen),
                 np.asarray(geo.centre) + R_BODY_WRIST @ np.asarray(cen))
                for name, (v, cen) in getattr(geo, "appendages", {}).items()),
        )


def hull_wrench(c: PlantCoefficients, nu_r, *, drag: bool = True, lift: bool = True,
                shear: tuple[float, float] = (0.0, 0.0)) -> list:
    """Viscous wrench on the hull (drag and lift), body frame, about the hull origin.

    Args:
        c: coefficients.
        nu_r: [u v w p q r] relative to the water at the hull origin, FLU body frame
            (m/s, rad/s).
        drag: include axial, crossflow and roll drag.
        lift: include the base lift: the slender-body normal force of the blunt stern,
            -rho A_b cos(alpha_b/2) u (v_b, w_b) at the stern plane x_b, with the
            stern's own crossflow v_b = v + x_b r, w_b = w - x_b q (and its angle of
            attack alpha_b), so that its power -rho A_b cos(alpha_b/2) u (v_b^2 + w_b^2)
            is never positive (docs/fidelity.md).
        shear: (g_y, g_z), the change of the lateral and vertical relative velocity per
            metre along the hull axis that a current sheared with depth adds (1/s):
            strip x then sees v + x (r + g_y) and w - x (q - g_z). With a pitched hull
            each strip is at its own depth (:meth:`HydroHook._hull` computes them).
            The stern plane sees the same shear.

    Roll: skin friction along the wall's velocity relative to the water (u, p r),
    K = -roll_k sqrt(u^2 + (p roll_radius)^2) p: linear damping -roll_k |u| p in
    forward flight, quadratic -roll_k roll_radius |p| p at rest.

    Returns:
        [X Y Z K M N] in N and N m (a list: this runs in every physics stage).
    """
    u, v, w, p, q, r = nu_r
    X = Y = Z = K = M = Nn = 0.0
    if drag:
        speed = math.sqrt(u * u + v * v + w * w)
        cd = hydro.hoerner_axial_cd(c.length, c.diameter, speed, c.nu_water)
        X = -0.5 * c.rho * cd * c.frontal_area * abs(u) * u
        # Crossflow strips: lateral section velocity v + x r, vertical w - x q (FLU).
        sec = c.strip_x * np.array([[r + shear[0]], [shear[1] - q]])
        sec[0] += v
        sec[1] += w
        dF = np.abs(sec)
        dF *= sec
        dF *= c.strip_k  # = -(dY, dZ) per strip
        Y, Z = (-dF.sum(axis=1)).tolist()
        x_dF_lat, x_dF_vert = (dF @ c.strip_x).tolist()
        M = x_dF_vert  # M = -sum x dZ, and dZ = -dF[1]
        Nn = -x_dF_lat  # N = sum x dY, and dY = -dF[0]
        pr = p * c.roll_radius
        K = -c.roll_k * math.sqrt(u * u + pr * pr) * p
    if lift and c.base_area > 0.0 and u > 0.0:
        # the stern plane's own crossflow (the strip at x = stern_x, shear included)
        vb = v + c.stern_x * (r + shear[0])
        wb = w + c.stern_x * (shear[1] - q)
        cross2 = vb * vb + wb * wb
        if cross2 > 0.0:
            alpha = math.atan2(math.sqrt(cross2), u)
            k = -c.rho * c.base_area * math.cos(0.5 * alpha) * u
            fy, fz = k * vb, k * wb
            Y += fy
            Z += fz
            # moment of a force at (stern_x, 0, 0): (x, 0, 0) x (0, fy, fz)
            M -= c.stern_x * fz
            Nn += c.stern_x * fy
    return [X, Y, Z, K, M, Nn]


def disk_axial_flow(thrust: float, va: float, rho: float, area: float) -> float:
    """Axial water speed through the screw disc (m/s), actuator-disc theory.

    V = (Va + sqrt(Va^2 + 2 T / (rho A))) / 2, i.e. Va (1 + sqrt(1 + C_T)) / 2 for
    C_T = T / (0.5 rho A Va^2), finite at Va = 0 (docs/physics.md 1.4, 5). Never negative.
    """
    t = max(thrust, 0.0)
    return max(0.5 * (va + math.sqrt(va * va + 2.0 * t / (rho * area))), 0.0)


def _fin_tangential(c: PlantCoefficients, tm: float, kw: float, stalled: bool) -> float:
    """(1 + tm^2) C_t: the fin section's tangential force coefficient on the vector-mean
    flow of slope tm = W_t,m / V_x, times W_m^2 / V_x^2. C_t = C_L cos phi + C_D sin phi
    with phi = atan(tm), alpha = phi - beta_f: thin-aerofoil lift k a0 alpha when the
    cascade is not stalled, a flat plate's normal force k C_N90 sin(alpha) when it is;
    k is Weinig's cascade factor (on the normal force only, not on the profile drag)."""
    alpha = math.atan(tm) - c.fin_pitch
    if not stalled:
        cl, cd = kw * c.fin_lift_slope * alpha, c.fin_cd0
    else:
        cn = kw * c.flat_plate_cn * math.sin(alpha)
        cl, cd = cn * math.cos(alpha), c.fin_cd0 + cn * math.sin(alpha)
    return math.sqrt(1.0 + tm * tm) * (cl + cd * tm)


def cascade_deflection(c: PlantCoefficients, t1: float, half_sigma: float,
                       kw: float) -> float:
    """How much one fin station turns the relative swirl, d = (W_t1 - W_t2) / V_x.

    The momentum balance of the annulus (the fins' tangential force is the change of
    the through-flow's angular momentum, Euler's turbine equation) and the blade
    element on the vector-mean flow tm = t1 - d/2 (cascade theory: Dixon & Hall,
    Fluid Mechanics and Thermodynamics of Turbomachinery, ch. 3, lift and drag of a
    cascade blade referred to the mean velocity):

        d = (sigma / 2) (1 + tm^2) C_t(tm)

    solved by the Illinois method on [0, t1 - tan beta_f]. Whether the cascade is
    stalled is decided by its incidence, the angle of the incoming flow to the fins,
    |atan(t1) - beta_f| > the stall angle (as cascade stall is, e.g. Lieblein's
    incidence range), so that on each branch the equation has one root. The deflection
    never turns the flow past the fins' own direction (zero deviation, the
    perfect-guidance limit): when the blade element would (stalled flow, high
    solidity), d = t1 - tan beta_f.

    Args:
        c: coefficients (fin section model, fin pitch).
        t1: incoming relative swirl slope, W_t1 / V_x (-).
        half_sigma: sigma / 2 = N_f c / (4 pi r) (-).
        kw: Weinig's factor at this station (-).
    """
    span = t1 - math.tan(c.fin_pitch)
    if span == 0.0:
        return 0.0
    sgn = 1.0 if span > 0.0 else -1.0
    top = abs(span)
    st = abs(math.atan(t1) - c.fin_pitch) > c.fin_stall  # incidence beyond stall
    # F(e) = e - sgn G(t1 - sgn e / 2), e = sgn d in [0, top]; F(0) < 0 normally.
    f_hi = top - sgn * half_sigma * _fin_tangential(c, t1 - 0.5 * sgn * top, kw, st)
    if f_hi <= 0.0:
        return sgn * top  # the flow leaves along the fins
    f_lo = -sgn * half_sigma * _fin_tangential(c, t1, kw, st)
    if f_lo >= 0.0:
        return 0.0
    # First point: the small-angle solution e = top g / (1 + g/2), g the linearized
    # (sigma/2) (k a_0 + C_D0) (C_N90 for the stalled flat plate); then Illinois.
    g = half_sigma * (kw * (c.flat_plate_cn if st else c.fin_lift_slope) + c.fin_cd0)
    e = top * g / (1.0 + 0.5 * g)
    if not e < top:
        e = 0.5 * top
    lo, hi, side = 0.0, top, 0
    for _ in range(CASCADE_ITERATIONS):
        fe = e - sgn * half_sigma * _fin_tangential(c, t1 - 0.5 * sgn * e, kw, st)
        if fe > 0.0:
            hi, f_hi = e, fe
            if side == 1:
                f_lo *= 0.5
            side = 1
        elif fe < 0.0:
            lo, f_lo = e, fe
            if side == -1:
                f_hi *= 0.5
            side = -1
        if abs(fe) <= CASCADE_TOL * top:  # |F'| >= 1 near the root: e to this too
            break
        e = (lo * f_hi - hi * f_lo) / (f_hi - f_lo)
    return sgn * e


def duct_fin_torque(c: PlantCoefficients, screw_torque: float, axial_flow: float,
                    spin: float) -> float:
    """Torque of the water on the finned duct about its axis (N m), + = screw's sense.

    The stator fins in the free-vortex swirl the screw leaves, v_t(r) = K/r with
    K = Q_p / (rho V_x pi (R^2 - r_h^2)), so that the swirl's angular-momentum flux
    is Q_p (docs/physics.md 5). At each radius the fins form a cascade of solidity
    sigma = N_f c / (2 pi r) that turns the incoming relative swirl
    W_t1 = v_t - Omega r by :func:`cascade_deflection`; the annulus then takes the
    torque of that change of angular momentum, dQ = rho V_x 2 pi r^2 (W_t1 - W_t2) dr
    (Euler's turbine equation). Since the exit flow never passes the fins' direction,
    Q_fin <= Q_p - rho V_x pi Omega (R^4 - r_h^4)/2 - (beta_f term): at rest and with
    flat fins never more than the swirl carries, for any fin size (docs/fidelity.md).
    Plus the nozzle's skin-friction torque.

    Args:
        c: coefficients.
        screw_torque: Q_p, the screw's torque on the water (N m, + in its sense).
        axial_flow: V_x through the duct (m/s, >= 0; floored at :data:`VX_MIN` for the
            fins, where the swirl and its momentum flux need a through-flow).
        spin: Omega, the duct's absolute spin rate about its axis (rad/s, + = screw sense).
    """
    vx = max(axial_flow, VX_MIN)
    kvort = screw_torque / (c.rho * vx * math.pi * (c.duct_radius**2 - c.hub_radius**2))
    q = 0.0
    for r, dr, hs, kw in c.fin_stations:
        t1 = (kvort / r - spin * r) / vx
        q += r * r * cascade_deflection(c, t1, hs, kw) * dr
    q *= _TWO_PI * c.rho * vx * vx
    vs = max(axial_flow, 0.0)
    omega_r = spin * c.duct_radius
    q -= c.duct_skin_k / c.duct_radius * math.sqrt(vs * vs + omega_r * omega_r) * omega_r
    return q


def ring_wing_force(c: PlantCoefficients, axis, velocity) -> list:
    """Side force and skin drag of the nozzle moving at ``velocity`` relative to the water.

    The lateral part of the relative velocity, l = u - (u.n) n, meets a ring wing of
    lift slope C_L,a (Kuchemann & Weber: a ring lifts like a planar wing of twice its
    aspect ratio D/c) and reference area D c: F = -0.5 rho S C_L,a |u.n| l, plus skin
    drag -0.5 rho Cf S_wet |u| u. Any frame in and out (N); 3-sequences of floats.
    """
    n0, n1, n2 = axis
    u0, u1, u2 = velocity
    a = u0 * n0 + u1 * n1 + u2 * n2
    k_lift = -0.5 * c.rho * c.duct_ref_area * c.duct_lift_slope * abs(a)
    k_drag = -c.duct_drag_k * math.sqrt(u0 * u0 + u1 * u1 + u2 * u2)
    return [
        k_lift * (u0 - a * n0) + k_drag * u0,
        k_lift * (u1 - a * n1) + k_drag * u1,
        k_lift * (u2 - a * n2) + k_drag * u2,
    ]
