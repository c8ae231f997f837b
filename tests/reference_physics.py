"""Independent reference formulas from which tests derive what they expect.

Every function here is written from the equations of ``docs/physics.md`` (sources
cited there) and the vehicle parameters (``models/auv/params.toml``), never through
``auv_mj``'s own force functions, so that a test comparing the model with them
compares two implementations, not the model with a copy of its own output. Only the
parameter loader (``auv_mj.base.params``), the body names and, for what the wrist,
duct and drive displace (which has no closed form), the model's meshes are shared. The check values of
``docs/physics.md`` that pin these formulas down are asserted in
``tests/test_reference_physics.py``.

Frames and signs as in docs/physics.md 5: + about the duct (thrust) axis is the
screw's rotation sense; Omega the duct's spin, + co-rotating with the screw; the roll
angle + is a positive rotation about the hull's forward x axis (starboard down).
SI units; screw speed ``n`` in rev/s, spins in rad/s.
"""

from __future__ import annotations

import functools
import math

import numpy as np
from scipy import integrate
from scipy.optimize import brentq

from auv_mj.model import names

# ------------------------------------------------------------------------------------
# Wageningen B-series open-water polynomials, docs/physics.md 1.1 (Oosterveld and van
# Oossanen 1975, table as printed by Bernitsas, Ray and Kinley 1981): (C, s, t, u, v),
# term = C J^s (P/D)^t (Ae/A0)^u Z^v. Transcribed from docs/physics.md, not from
# auv_mj.physics.propeller.
# ------------------------------------------------------------------------------------
BSERIES_KT = (
    (0.00880496, 0, 0, 0, 0), (-0.204554, 1, 0, 0, 0), (0.166351, 0, 1, 0, 0),
    (0.158114, 0, 2, 0, 0), (-0.147581, 2, 0, 1, 0), (-0.481497, 1, 1, 1, 0),
    (0.415437, 0, 2, 1, 0), (0.0144043, 0, 0, 0, 1), (-0.0530054, 2, 0, 0, 1),
    (0.0143481, 0, 1, 0, 1), (0.0606826, 1, 1, 0, 1), (-0.0125894, 0, 0, 1, 1),
    (0.0109689, 1, 0, 1, 1), (-0.133698, 0, 3, 0, 0), (0.00638407, 0, 6, 0, 0),
    (-0.00132718, 2, 6, 0, 0), (0.168496, 3, 0, 1, 0), (-0.0507214, 0, 0, 2, 0),
    (0.0854559, 2, 0, 2, 0), (-0.0504475, 3, 0, 2, 0), (0.010465, 1, 6, 2, 0),
    (-0.00648272, 2, 6, 2, 0), (-0.00841728, 0, 3, 0, 1), (0.0168424, 1, 3, 0, 1),
    (-0.00102296, 3, 3, 0, 1), (-0.0317791, 0, 3, 1, 1), (0.018604, 1, 0, 2, 1),
    (-0.00410798, 0, 2, 2, 1), (-0.000606848, 0, 0, 0, 2), (-0.0049819, 1, 0, 0, 2),
    (0.0025983, 2, 0, 0, 2), (-0.000560528, 3, 0, 0, 2), (-0.00163652, 1, 2, 0, 2),
    (-0.000328787, 1, 6, 0, 2), (0.000116502, 2, 6, 0, 2), (0.000690904, 0, 0, 1, 2),
    (0.00421749, 0, 3, 1, 2), (5.65229e-05, 3, 6, 1, 2), (-0.00146564, 0, 3, 2, 2),
)  # fmt: skip
BSERIES_KQ = (
    (0.00379368, 0, 0, 0, 0), (0.00886523, 2, 0, 0, 0), (-0.032241, 1, 1, 0, 0),
    (0.00344778, 0, 2, 0, 0), (-0.0408811, 0, 1, 1, 0), (-0.108009, 1, 1, 1, 0),
    (-0.0885381, 2, 1, 1, 0), (0.188561, 0, 2, 1, 0), (-0.00370871, 1, 0, 0, 1),
    (0.00513696, 0, 1, 0, 1), (0.0209449, 1, 1, 0, 1), (0.00474319, 2, 1, 0, 1),
    (-0.00723408, 2, 0, 1, 1), (0.00438388, 1, 1, 1, 1), (-0.0269403, 0, 2, 1, 1),
    (0.0558082, 3, 0, 1, 0), (0.0161886, 0, 3, 1, 0), (0.00318086, 1, 3, 1, 0),
    (0.015896, 0, 0, 2, 0), (0.0471729, 1, 0, 2, 0), (0.0196283, 3, 0, 2, 0),
    (-0.0502782, 0, 1, 2, 0), (-0.030055, 3, 1, 2, 0), (0.0417122, 2, 2, 2, 0),
    (-0.0397722, 0, 3, 2, 0), (-0.00350024, 0, 6, 2, 0), (-0.0106854, 3, 0, 0, 1),
    (0.00110903, 3, 3, 0, 1), (-0.000313912, 0, 6, 0, 1), (0.0035985, 3, 0, 1, 1),
    (-0.00142121, 0, 6, 1, 1), (-0.00383637, 1, 0, 2, 1), (0.0126803, 0, 2, 2, 1),
    (-0.00318278, 2, 3, 2, 1), (0.00334268, 0, 6, 2, 1), (-0.00183491, 1, 1, 0, 2),
    (0.000112451, 3, 2, 0, 2), (-2.97228e-05, 3, 6, 0, 2), (0.000269551, 1, 0, 1, 2),
    (0.00083265, 2, 0, 1, 2), (0.00155334, 0, 2, 1, 2), (0.000302683, 0, 6, 1, 2),
    (-0.0001843, 0, 0, 2, 2), (-0.000425399, 0, 3, 2, 2), (8.69243e-05, 3, 3, 2, 2),
    (-0.0004659, 0, 6, 2, 2), (5.54194e-05, 1, 6, 2, 2),
)  # fmt: skip


def bseries(J: float, pd: float, ae: float, z: float) -> tuple[float, float]:
    """(K_T, K_Q) of the B-series polynomial (docs/physics.md 1.1), no Reynolds
    correction (docs/physics.md 1.2: it does not apply to this screw)."""
    def poly(terms):
        return sum(c * J**s * pd**t * ae**u * z**v for c, s, t, u, v in terms)
    return poly(BSERIES_KT), poly(BSERIES_KQ)


def screw(p, n_rev: float, u: float) -> tuple[float, float]:
    """(T, Q) of the screw ahead (n > 0, 0 <= J < J_max) at surge speed ``u``:
    Va = (1 - w) u, J = Va / (n D), T = K_T rho n^2 D^4, Q = K_Q rho n^2 D^5
    (docs/physics.md 1.1, 1.4). ``torque_model = "paper"`` takes the paper's constant
    K_Q (thrust stays B-series), as params.toml says."""
    s, rho = p.screw, p.water.density
    D = s.diameter
    J = (1.0 - s.wake_fraction) * u / (n_rev * D)
    kt, kq = bseries(J, s.pitch_ratio, s.blade_area_ratio, s.blades)
    if not (n_rev > 0.0 and J >= 0.0 and kt > 0.0):
        raise ValueError(f"screw: first quadrant only (n {n_rev}, J {J}, K_T {kt})")
    if s.torque_model == "paper":
        kq = s.paper_torque_coefficient
    return kt * rho * n_rev**2 * D**4, kq * rho * n_rev**2 * D**5


def actuator_disc_flow(T: float, va: float, rho: float, area: float) -> float:
    """Axial speed through the disc, Va (1 + sqrt(1 + C_T)) / 2 with
    C_T = T / (0.5 rho A Va^2) (docs/physics.md 1.4), written for Va >= 0."""
    return 0.5 * (va + math.sqrt(va * va + 2.0 * T / (rho * area)))


def duct_flow(p, n_rev: float, u: float) -> tuple[float, float, float]:
    """(T, Q, V_x): the screw's thrust and torque and the axial flow through the duct
    (the actuator-disc value, docs/physics.md 5, last paragraph but two)."""
    T, Q = screw(p, n_rev, u)
    va = (1.0 - p.screw.wake_fraction) * u
    area = math.pi * (p.screw.diameter / 2) ** 2
    return T, Q, actuator_disc_flow(T, va, p.water.density, area)


VX_MIN = 0.05
"""The floor of the fins' through-flow (m/s), as params.toml's model states it
(docs/fidelity.md): the swirl and its momentum flux need a through-flow."""


def weinig(sigma: float) -> float:
    """Weinig's lift factor of an unstaggered flat-plate cascade at solidity sigma,
    (2 / (pi sigma)) tanh(pi sigma / 2) (docs/fidelity.md; checked against a
    discrete-vortex cascade in tests/test_fidelity.py)."""
    if sigma == 0.0:
        return 1.0
    return math.tanh(0.5 * math.pi * sigma) / (0.5 * math.pi * sigma)


def _section_ct(p, tm: float, k: float, stalled: bool) -> float:
    """(1 + tm^2) (C_L cos phi + C_D sin phi) on the mean flow of slope tm: thin
    aerofoil k a0 alpha, or when stalled a flat plate k C_N90 sin(alpha)
    (params.toml [hydro]); alpha = atan(tm) - beta_f."""
    hy = p.hydro
    phi = math.atan(tm)
    alpha = phi - p.duct.fin_pitch
    if not stalled:
        cl, cd = k * hy.fin_lift_slope * alpha, hy.fin_cd0
    else:
        cn = k * hy.flat_plate_cn * math.sin(alpha)
        cl, cd = cn * math.cos(alpha), hy.fin_cd0 + cn * math.sin(alpha)
    return (1.0 + tm * tm) * (cl * math.cos(phi) + cd * math.sin(phi))


def cascade_turning(p, t1: float, half_sigma: float, k: float) -> float:
    """d = (W_t1 - W_t2) / V_x of one fin station: the root of
    d = (sigma/2) (1 + tm^2) C_t(tm), tm = t1 - d/2 (momentum of the annulus = blade
    element on the vector-mean flow), by scipy's brentq on a scan for the first sign
    change from d = 0, limited to the fins' own direction (zero deviation):
    |d| <= |t1 - tan beta_f|. The cascade is stalled when its incidence, the incoming
    flow's angle to the fins, exceeds the stall angle."""
    span = t1 - math.tan(p.duct.fin_pitch)
    if span == 0.0:
        return 0.0
    stalled = abs(math.atan(t1) - p.duct.fin_pitch) > p.hydro.fin_stall
    g = lambda d: d - half_sigma * _section_ct(p, t1 - 0.5 * d, k, stalled)
    grid = np.linspace(0.0, span, 201)
    sense = math.copysign(1.0, span)
    if g(grid[0]) * sense >= 0.0:
        return 0.0
    for i in range(1, len(grid)):  # evaluated up to the first sign change only
        value = g(grid[i]) * sense
        if value >= 0.0:
            a, b = sorted((grid[i - 1], grid[i]))
            return brentq(g, a, b, xtol=1e-15, rtol=1e-14) if value > 0.0 else grid[i]
    return span  # the flow leaves along the fins


def duct_torque(p, Q: float, vx: float, omega: float, *, stations: int | None = None) -> float:
    """The water's torque on the finned duct about its axis (N m), docs/fidelity.md:
    the stator fins in the free-vortex swirl v_t = K / r, K = Q / (rho V_x pi (R^2 -
    r_h^2)); at radius r they are a cascade of solidity sigma = N_f c / (2 pi r) that
    turns the relative swirl W_t1 = K/r - Omega r by :func:`cascade_turning`, and the
    annulus takes the change of angular momentum, rho V_x 2 pi r^2 (W_t1 - W_t2) dr
    (Euler's turbine equation). V_x is floored at :data:`VX_MIN` for the fins. Plus the
    skin friction of the nozzle's two walls (inner radius R, outer R + wall), each
    0.5 rho C_f |W| W_theta on 2 pi R_w L_d at lever arm R_w with W = (V_x, Omega R_w)
    approximated by W = (V_x, Omega R) for both (exact in the linear regime).

    The radial integral is the midpoint rule on ``stations`` equal strips, by default
    the parameters' ``fin_stations`` (the vehicle's own discretization)."""
    if not vx >= 0.0:
        raise ValueError("duct_torque: needs V_x >= 0")
    d, hy, rho = p.duct, p.hydro, p.water.density
    R, r_h = d.inner_diameter / 2, d.hub_diameter / 2
    R_o = R + d.wall_thickness
    n = hy.fin_stations if stations is None else stations
    v = max(vx, VX_MIN)
    K = Q / (rho * v * math.pi * (R * R - r_h * r_h))
    dr = (R - r_h) / n
    q_fin = 0.0
    for i in range(n):
        r = r_h + (i + 0.5) * dr
        sigma = d.fin_count * d.fin_chord / (2.0 * math.pi * r)
        t1 = (K / r - omega * r) / v
        q_fin += rho * v * v * 2.0 * math.pi * r * r * cascade_turning(
            p, t1, 0.5 * sigma, weinig(sigma)) * dr
    wR = omega * R
    q_skin = -0.5 * rho * hy.duct_cf * 2 * math.pi * d.chord * (R**3 + R_o**3) * math.sqrt(
        vx * vx + wR * wR) * omega
    return q_fin + q_skin


def fin_euler_bound(p, Q: float, vx: float, omega: float) -> float:
    """The most torque the fins can take from the through-flow (N m): all of the
    screw's swirl and the duct's own relative swirl removed down to the fins'
    direction, Q - rho V_x int 2 pi r^2 (Omega r + V_x tan beta_f) dr over the annulus
    (Euler's turbine equation with zero deviation; docs/physics.md 5)."""
    d, rho = p.duct, p.water.density
    R, r_h = d.inner_diameter / 2, d.hub_diameter / 2
    v = max(vx, VX_MIN)
    return Q - rho * v * 2 * math.pi * (omega * (R**4 - r_h**4) / 4
                                        + v * math.tan(d.fin_pitch) * (R**3 - r_h**3) / 3)


def duct_damping(p, vx: float) -> float:
    """dq_d/dOmega of the linear (unstalled, lift-only, small-angle) cascade at Omega =
    0, -rho V_x 2 pi int r^3 g / (1 + g/2) dr with g = (sigma/2) k a0 (k Weinig's
    factor), on the parameters' midpoint stations; plus the skin friction's
    -0.5 rho C_f 2 pi L_d (R^3 + R_o^3) V_x (docs/fidelity.md; N m s/rad, negative)."""
    d, hy, rho = p.duct, p.hydro, p.water.density
    R, r_h = d.inner_diameter / 2, d.hub_diameter / 2
    n = hy.fin_stations
    dr = (R - r_h) / n
    lift = 0.0
    for i in range(n):
        r = r_h + (i + 0.5) * dr
        sigma = d.fin_count * d.fin_chord / (2.0 * math.pi * r)
        g = 0.5 * sigma * weinig(sigma) * hy.fin_lift_slope
        lift += r**3 * g / (1.0 + 0.5 * g) * dr
    lift *= -rho * max(vx, VX_MIN) * 2 * math.pi
    R_o = R + d.wall_thickness
    skin = -0.5 * rho * hy.duct_cf * 2 * math.pi * d.chord * (R**3 + R_o**3) * vx
    return lift + skin


def net_duct_torque(p, n_rev: float, u: float, omega: float) -> float:
    """q_d(Omega) - Q: the steady torque about the duct axis that the screw and the
    duct pass to the hull (N m, + = the screw's sense)."""
    _, Q, vx = duct_flow(p, n_rev, u)
    return duct_torque(p, Q, vx, omega) - Q


def trim_spin(p, n_rev: float, u: float, max_spin: float, *, demand: float = 0.0,
              step: float = 0.01) -> float | None:
    """The duct spin (rad/s) nearest 0 at which q_d(Omega) - Q = ``demand`` (N m),
    within +/- ``max_spin``: an outward scan in ``step`` to the first sign change,
    refined by scipy's brentq. None when there is none (the trim saturates)."""
    f = lambda om: net_duct_torque(p, n_rev, u, om) - demand
    f0 = f(0.0)
    if f0 == 0.0:
        return 0.0
    prev = {1: (0.0, f0), -1: (0.0, f0)}
    for k in range(1, math.ceil(max_spin / step) + 1):
        for sgn in (1, -1):
            om = sgn * min(k * step, max_spin)
            fo = f(om)
            a, fa = prev[sgn]
            if fa * fo <= 0.0:
                return brentq(f, min(a, om), max(a, om), xtol=1e-12, rtol=1e-14)
            prev[sgn] = (om, fo)
    return None


def trim_spin_slopes(p, n_rev: float, u: float, max_spin: float) -> tuple[float, float]:
    """(dOmega/dn, dOmega/du) of :func:`trim_spin` by central differences (rad/s per
    rev/s, per m/s): what a rounding of the operating point moves the spin by."""
    f = lambda n, v: trim_spin(p, n, v, max_spin)
    dn, du = 1e-3, 1e-4
    return ((f(n_rev + dn, u) - f(n_rev - dn, u)) / (2 * dn),
            (f(n_rev, u + du) - f(n_rev, u - du)) / (2 * du))


FF_GRID = (0.02, 0.01)
"""The trim feed-forward's cache grid (rev/s, m/s; auv_mj/control/trim.py's docstring):
it solves at the nearest grid point, half a step at most from the operating point."""


def ff_grid_tolerance(p, n_rev: float, u: float, max_spin: float) -> float:
    """How far the feed-forward's spin may sit from :func:`trim_spin` at (n, u) because
    it solves at the nearest point of :data:`FF_GRID` (rad/s)."""
    dn, du = trim_spin_slopes(p, n_rev, u, max_spin)
    return 0.5 * FF_GRID[0] * abs(dn) + 0.5 * FF_GRID[1] * abs(du) + 1e-9


def wrist_weight_torque(geometry, gravity: float) -> float:
    """The largest roll torque of the spinning wrist's off-axis weight (N m): g times
    |sum m r_perp| over the bodies that turn with the duct (all but the hull; the
    drive's bodies on the axis add nothing), at home. The hull's centre of gravity is
    placed to balance the wrist at home only (params.toml [hull] cg_below_cb), so a
    spinning duct leaves a steady roll torque of at most this size (0.05 N m, 0.1 deg
    of heel, for the default vehicle), which the static balances here do not model.
    ``geometry`` is the model's :class:`auv_mj.model.geometry.VehicleGeometry` (body
    masses and centres in the wrist frame, whose z axis is the hull's x axis)."""
    moment = sum(b.mass * np.asarray(b.com)[:2] for name, b in geometry.bodies.items()
                 if name != names.HULL)
    return gravity * float(np.hypot(*moment))


def ringing_bound(t, x) -> float:
    """How far the window mean of a lightly damped oscillation can sit from its centre:
    for x = c + A sin(w t + a) over a window T, |mean - c| <= 2 A / (w T) = A P / (pi T),
    with A half the peak-to-peak and the period P estimated from the crossings of the
    mean. Same units as x."""
    t, x = np.asarray(t, dtype=float), np.asarray(x, dtype=float)
    T = float(t[-1] - t[0])
    crossings = int(np.count_nonzero(np.diff(np.sign(x - np.mean(x))) != 0))
    period = 2.0 * T / max(crossings, 1)
    return 0.5 * float(np.ptp(x)) * period / (math.pi * T)


# ------------------------------------------------------------------------------------
# Hull: profile, volume, weight, resistance
# ------------------------------------------------------------------------------------
def hull_radius(p):
    """r(x) of the hull in closed form, hull frame x (params.toml [hull]: Myring nose,
    parallel mid-body, cubic tail with zero slope at both ends to the stern ring)."""
    h = p.hull
    L, R, a, c = h.length, h.diameter / 2, h.nose_length, h.tail_length
    r_s = h.stern_diameter / 2

    def r(x: float) -> float:
        s = L / 2 - x  # from the nose tip
        if s <= a:
            return R * max(1 - ((s - a) / a) ** 2, 0.0) ** (1 / h.nose_exponent)
        if s <= L - c:
            return R
        t = (s - (L - c)) / c
        return R - (R - r_s) * (3 * t * t - 2 * t**3)

    return r


def _hull_quad(p, f) -> float:
    h = p.hull
    kinks = [h.length / 2 - h.nose_length, -h.length / 2 + h.tail_length]
    return integrate.quad(f, -h.length / 2, h.length / 2, points=kinks, limit=200,
                          epsabs=0.0, epsrel=1e-11)[0]


def hull_volume(p) -> float:
    """Displaced volume of the surface of revolution (m^3), by quadrature."""
    r = hull_radius(p)
    return _hull_quad(p, lambda x: math.pi * r(x) ** 2)


def hull_centre_of_buoyancy(p) -> float:
    """x of the centre of buoyancy (m, hull frame)."""
    r = hull_radius(p)
    return _hull_quad(p, lambda x: x * math.pi * r(x) ** 2) / hull_volume(p)


def hull_wetted_area(p, n: int = 16000) -> float:
    """Lateral surface of the hull (m^2, the stern disc excluded): the exact area of
    the frusta between profile points, pi (r1 + r2) * slant, on n points along the nose
    (spaced as s^2 to follow r ~ sqrt(s) at the tip) and 4 n along the rest; the sum
    converges as 1/n^2 (3e-10 relative at the default n)."""
    h = p.hull
    r = hull_radius(p)
    t = np.linspace(0.0, 1.0, n)
    s = np.concatenate([h.nose_length * t * t,
                        np.linspace(h.nose_length, h.length, 4 * n)[1:]])
    x = h.length / 2 - s
    rr = np.array([r(xi) for xi in x])
    return float(np.sum(math.pi * (rr[1:] + rr[:-1]) * np.hypot(np.diff(x), np.diff(rr))))


@functools.lru_cache(maxsize=8)
def appendage_volume(p) -> float:
    """What the wrist, duct and drive displace aft of the stern plane (m^3): the
    model's meshes (auv_mj.model.geometry, ``appendages``; there is no closed form
    for them), 1.0 % of the hull's volume for the default vehicle."""
    from auv_mj.model.geometry import VehicleGeometry

    return sum(v for v, _ in VehicleGeometry.from_params(p).appendages.values())


def righting_stiffness(p) -> float:
    """W BG (N m per unit sin(roll)): the vehicle's weight, ratio * rho g V (params.toml
    [hull] buoyancy_ratio), times the CG's depth below the CB. V is the exact surface of
    revolution (the model's mesh is 0.13 % smaller, tests/test_geometry.py) plus what
    the appendages displace (:func:`appendage_volume`); they lie on the hull's axis, so
    the CB of the whole stays on it."""
    h = p.hull
    return h.buoyancy_ratio * p.water.density * p.water.gravity * (
        hull_volume(p) + appendage_volume(p)) * h.cg_below_cb


def hoerner_drag(p, u: float) -> float:
    """Hull axial drag (N, > 0 for u > 0), docs/physics.md 4.1: 0.5 rho C_D A_f u^2,
    C_D = C_f (3 f + 4.5 f^-0.5 + 21 f^-2), C_f the ITTC-1957 line at Re = u L / nu."""
    h, w = p.hull, p.water
    re = abs(u) * h.length / w.kinematic_viscosity
    cf = 0.075 / (math.log10(re) - 2.0) ** 2
    f = h.length / h.diameter
    cd = cf * (3.0 * f + 4.5 * f**-0.5 + 21.0 * f**-2)
    return 0.5 * w.density * cd * math.pi * h.diameter**2 / 4 * u * abs(u)


def duct_skin_drag(p, u: float) -> float:
    """The nozzle's skin-friction drag (N): 0.5 rho C_f S u^2 on S = pi (D_i + D_o) c,
    the inner wall at the inner diameter and the outer wall at the outer one
    (docs/physics.md 4.1, last paragraph; docs/fidelity.md)."""
    d = p.duct
    D_o = d.inner_diameter + 2 * d.wall_thickness
    S = math.pi * d.inner_diameter * d.chord + math.pi * D_o * d.chord
    return 0.5 * p.water.density * p.hydro.duct_cf * S * u * abs(u)


def self_propulsion_speed(p, n_rev: float) -> float:
    """The surge speed at which the delivered thrust (1 - t) T equals the hull's and
    the nozzle's drag (m/s)."""
    def surplus(u):
        T, _ = screw(p, n_rev, u)
        return (1.0 - p.screw.thrust_deduction) * T - hoerner_drag(p, u) - duct_skin_drag(p, u)
    # the upper end: just below zero thrust, J_max
    hi = 0.999 * _j_max(p) * n_rev * p.screw.diameter / (1.0 - p.screw.wake_fraction)
    return brentq(surplus, 1e-3, hi, xtol=1e-13)


def _j_max(p) -> float:
    s = p.screw
    return brentq(lambda J: bseries(J, s.pitch_ratio, s.blade_area_ratio, s.blades)[0],
                  0.0, 2.0, xtol=1e-14)


def heel(p, n_rev: float, u: float, omega: float = 0.0) -> float:
    """Steady roll (rad) where the righting moment balances the net torque about the
    hull axis with the duct spinning at ``omega``: W BG sin(phi) = q_d(Omega) - Q."""
    return math.asin(net_duct_torque(p, n_rev, u, omega) / righting_stiffness(p))


def self_propulsion_rpm(p, u: float) -> float:
    """The screw speed (rpm) at which the vehicle holds the surge speed ``u``."""
    def surplus(n):
        T, _ = screw(p, n, u)
        return (1.0 - p.screw.thrust_deduction) * T - hoerner_drag(p, u) - duct_skin_drag(p, u)
    lo = 1.001 * (1.0 - p.screw.wake_fraction) * u / (_j_max(p) * p.screw.diameter)
    return 60.0 * brentq(surplus, lo, 100.0, xtol=1e-13)


def hull_roll_damping(p, u: float, n: int = 16000) -> float:
    """The hull's linear roll damping in forward flight (N m s/rad, > 0): skin
    friction 0.5 rho C_f |W| W_theta at lever arm r on the lateral surface, W = (u, p r),
    linearized in p: 0.5 rho C_f |u| int r^2 dS (docs/fidelity.md). The surface
    integral by frusta as :func:`hull_wetted_area`, each frustum weighted by the mean
    of r^2 at its ends."""
    h = p.hull
    r = hull_radius(p)
    t = np.linspace(0.0, 1.0, n)
    s = np.concatenate([h.nose_length * t * t,
                        np.linspace(h.nose_length, h.length, 4 * n)[1:]])
    x = h.length / 2 - s
    rr = np.array([r(xi) for xi in x])
    dS = math.pi * (rr[1:] + rr[:-1]) * np.hypot(np.diff(x), np.diff(rr))
    i2 = float(np.sum(dS * 0.5 * (rr[1:] ** 2 + rr[:-1] ** 2)))
    return 0.5 * p.water.density * p.hydro.roll_skin_cf * abs(u) * i2


def roll_mode(p, geometry, n_rev: float, u: float) -> tuple[float, float]:
    """(omega_0, zeta) of the free vehicle's roll with the duct fixed to the hull:
    stiffness W BG, inertia the whole vehicle's about its centre of mass (``geometry``:
    the model's :class:`auv_mj.model.geometry.VehicleGeometry`, wrist frozen at home)
    plus the roll added inertia of params.toml, damping the fins' linear cascade
    dq/dOmega (the hull turns the fins at its roll rate) and the hull's own skin
    friction, linear in the rate in forward flight (:func:`hull_roll_damping`)."""
    m = p.water.density * hull_volume(p)
    a = p.hull.length / 2
    b2 = hull_volume(p) / (4.0 / 3.0 * math.pi * a)
    inertia = geometry.hull_alone().inertia[0, 0] + (
        p.hydro.roll_added_inertia_ratio * 0.4 * m * b2)
    k = righting_stiffness(p)
    _, _, vx = duct_flow(p, n_rev, u)
    c = abs(duct_damping(p, vx)) + hull_roll_damping(p, u)
    return math.sqrt(k / inertia), c / (2.0 * math.sqrt(k * inertia))


# ------------------------------------------------------------------------------------
# Lamb's prolate spheroid (docs/physics.md 3), from the defining integrals
# ------------------------------------------------------------------------------------
def lamb_alpha_beta(a: float, b: float) -> tuple[float, float]:
    """alpha0, beta0 of a prolate spheroid (semi-axes a >= b) by quadrature of
    Lamb's (1932, section 373) integrals, a b^2 int dl / ((a^2 + l)^p (b^2 + l)^q)."""
    f = lambda lam, e1, e2: 1.0 / ((a * a + lam) ** e1 * (b * b + lam) ** e2)
    quad = lambda e1, e2: integrate.quad(f, 0.0, np.inf, args=(e1, e2), epsabs=0,
                                         epsrel=1e-12)[0]
    return a * b * b * quad(1.5, 1.0), a * b * b * quad(0.5, 2.0)


def lamb_k(a: float, b: float) -> tuple[float, float, float]:
    """Lamb's k1, k2, k' (docs/physics.md 3) from :func:`lamb_alpha_beta`."""
    al, be = lamb_alpha_beta(a, b)
    e2 = 1.0 - (b / a) ** 2
    kp = e2 * e2 * (be - al) / ((2.0 - e2) * (2.0 * e2 - (2.0 - e2) * (be - al)))
    return al / (2.0 - al), be / (2.0 - be), kp
