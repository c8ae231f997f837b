"""The compiled roll trim (auv_mj/control/_c/trim.c) against its Python reference
(auv_mj/control/trim.py: DuctTorqueModel, TrimController).

Tolerance: the trim's own arithmetic is repeated operation for operation, and so is
the force model's in quadrant 1 of the screw (ahead, water from ahead): there the
results must be bit-identical. Outside it, BSeriesScrew._outer_star sums the
four-quadrant Fourier series by numpy's complex matmul while hydro.c loops, so T and
Q differ by a few ulps and everything downstream by as much as the trim's arithmetic
amplifies it: those comparisons are held to TOL = 1e-12, relative to max(1, |x|) (an
absolute 1e-12 for values below 1 in their SI unit: rad/s, N m, m/s, N, rad s), and to
identical flags. The largest differences seen are printed (pytest -s).
"""

from __future__ import annotations

import math
import zlib

import numpy as np
import pytest

from auv_mj.base.params import default_params
from auv_mj.base.units import RPM
from auv_mj.control.trim import DuctTorqueModel, TrimController, TrimGains, TrimOutput
from auv_mj.physics.forces import PlantCoefficients
from auv_mj.physics.water import Environment
from auv_mj.plant import native
from auv_mj.plant.simulator import Simulator
from auv_mj.run.compiled.trim import (
    NCFG,
    CompiledTrim,
    _library,
    packed_coefficients,
    trim_config,
)
from auv_mj.run.loop import plant_coefficients

_REASON = native.unavailable_reason()
pytestmark = pytest.mark.skipif(_REASON is not None,
                                reason=f"native library unavailable: {_REASON}")

TOL = 1e-12
FIELDS = ("spin_rate", "spin_accel", "feedforward", "feedback", "target", "residual")


def _diff(a: float, b: float) -> float:
    """|a - b| relative to max(1, |a|); 0 for two equal values (infinities included)."""
    if a == b:
        return 0.0
    return abs(a - b) / max(1.0, abs(a))


@pytest.fixture(scope="module")
def vehicles():
    """(coefficients, P, I) of the default vehicle: a simulator with hydrodynamics (its
    hook's coefficients and arrays) and one without (coefficients from the parameters,
    arrays from packed_coefficients), as auv_mj/run/loop.py builds them."""
    params = default_params()
    with Simulator(params, environment=Environment()) as sim:
        c_hook = plant_coefficients(sim)
        assert c_hook is sim.hydro.coefficients
        P_hook, I_hook = packed_coefficients(c_hook, hook=sim.hydro)
        P_hook, I_hook = P_hook.copy(), I_hook.copy()  # outlive the simulator
        P_pack, I_pack = sim.hydro.pack()
    with Simulator(params) as dry:
        assert dry.hydro is None
        c_dry = plant_coefficients(dry)
        P_dry, I_dry = packed_coefficients(c_dry)
    return {"hook": (c_hook, P_hook, I_hook, P_pack, I_pack), "dry": (c_dry, P_dry, I_dry)}


def _vehicle(vehicles, which):
    """(coefficients, P, I) of the "hook" or the "dry" vehicle."""
    return vehicles[which][:3]


def _quadrant1(c: PlantCoefficients, n: float, u: float) -> bool:
    s = c.screw
    va = s.advance_speed(u)
    return n > 0.0 and 0.0 <= va <= s.j_max * n * s.diameter


def _random_nu(rng, count):
    """(n_rev, u): ahead and astern up to 1200 rpm, surge -1.5 .. 3 m/s, with zeros of
    either and both, and points on the self-propulsion line (n ~ 6 u)."""
    n = rng.uniform(-20.0, 20.0, count)
    u = rng.uniform(-1.5, 3.0, count)
    k = count // 10
    n[:k] = 0.0
    u[k:2 * k] = 0.0
    n[2 * k:2 * k + 5] = 0.0
    u[2 * k:2 * k + 5] = 0.0
    u[3 * k:4 * k] = rng.uniform(0.2, 2.9, k)
    n[3 * k:4 * k] = u[3 * k:4 * k] * rng.uniform(5.5, 6.5, k)
    return n, u


# --------------------------------------------------------------------------------------
def test_packed_coefficients_without_a_hook_are_the_hooks(vehicles):
    """The stand-in packing gives a real hook's values wherever the force model's
    kernels read them (the dry vehicle's coefficients equal the hook's)."""
    lay = native.layout()
    _, P, I, P_pack, I_pack = vehicles["hook"]
    _, P_dry, I_dry = vehicles["dry"]
    assert np.array_equal(P, P_pack) and np.array_equal(I, I_pack)
    for name in ("RHO", "SCREW_D", "J_MAX", "KT_POLY", "KQ_POLY", "KT_CONST", "KQ_CONST",
                 "ONE_MINUS_W", "BETA_MAX", "S0", "D1", "FQ_RE", "FQ_IM", "DISK_AREA",
                 "FIN_COUNT", "FIN_PITCH", "FIN_TAN_PITCH", "FIN_LIFT_SLOPE", "FIN_STALL",
                 "FIN_CD0", "FLAT_PLATE_CN", "VX_MIN", "CASCADE_TOL", "DUCT_RADIUS",
                 "ANNULUS", "SKIN_K_OVER_R"):
        o, k = lay.prm[name]
        assert np.array_equal(P_dry[o:o + k], P[o:o + k]), name
    for name in ("KT_CONST_ON", "KQ_CONST_ON", "N_FINS", "CASCADE_ITERATIONS"):
        o = lay.iprm[name][0]
        assert I_dry[o] == I[o], name
    n = I[lay.iprm["N_FINS"][0]]
    for name in ("FIN_R", "FIN_DR", "FIN_HALF_SIGMA", "FIN_KW"):
        a, b = I[lay.iprm[f"OFF_{name}"][0]], I_dry[lay.iprm[f"OFF_{name}"][0]]
        assert np.array_equal(P[a:a + n], P_dry[b:b + n]), name


def test_config_and_foreign_arrays(vehicles):
    c, P, I, *_ = vehicles["hook"]
    trim = TrimController(c)
    cfg = trim_config(trim)
    assert cfg.shape == (NCFG,) and cfg.dtype == np.float64
    assert cfg[4] == 120.0 * RPM and cfg[5] == 25.0 * RPM and cfg[9] == 1e-3
    assert _library().auv_trim_new(cfg.ctypes.data, NCFG - 1, P.ctypes.data,
                                         I.ctypes.data) is None
    bad = P.copy()
    bad[native.layout().prm["RHO"][0]] *= 1.01
    with pytest.raises(ValueError, match="not the packed coefficients"):
        CompiledTrim(trim, bad, I)
    ct = CompiledTrim(trim, P, I)
    ct.close()
    ct.close()
    with pytest.raises(RuntimeError, match="closed"):
        ct.update(0.0, 0.0, 5.0, 1.0)


@pytest.mark.parametrize("which", ["hook", "dry"])
def test_operating_point_sensitivity_net_torque(vehicles, which):
    c, P, I = _vehicle(vehicles, which)
    model = DuctTorqueModel(c)
    ct = CompiledTrim(TrimController(c), P, I)
    rng = np.random.default_rng(13)
    n, u = _random_nu(rng, 4000)
    spins = rng.uniform(-15.0, 15.0, n.size)
    worst = {"T": 0.0, "Q": 0.0, "Vx": 0.0, "net": 0.0, "D": 0.0}
    q1 = 0
    for ni, ui, si in zip(n.tolist(), u.tolist(), spins.tolist()):
        py, cc = model.operating_point(ni, ui), ct.operating_point(ni, ui)
        net_py, net_c = model.net_torque(ni, ui, si), ct.net_torque(ni, ui, si)
        if _quadrant1(c, ni, ui):  # the same arithmetic throughout: to the bit
            q1 += 1
            assert py == cc, (ni, ui)
            assert net_py == net_c, (ni, ui, si)
        for key, a, b in zip(("T", "Q", "Vx", "net"), (*py, net_py), (*cc, net_c)):
            worst[key] = max(worst[key], _diff(a, b))
        vx = py[2]
        d_py, d_c = model.sensitivity(vx, si), ct.sensitivity(vx, si)
        assert d_py == d_c
        assert model.sensitivity(vx) == ct.sensitivity(vx)
    assert ct.sensitivity(0.0, 0.0) == model.sensitivity(0.0, 0.0) == 0.0
    assert ct.sensitivity(-1.0, 3.0) == model.sensitivity(-1.0, 3.0)
    assert 1000 < q1 < n.size  # both branches of the screw were exercised
    print(f"\n[{which}] operating point / net torque, max relative difference: {worst}")
    assert max(worst.values()) <= TOL


@pytest.mark.parametrize("which", ["hook", "dry"])
def test_trim_spin(vehicles, which):
    c, P, I = _vehicle(vehicles, which)
    trim = TrimController(c)
    ct = CompiledTrim(trim, P, I)
    rng = np.random.default_rng(7 if which == "hook" else 8)
    n, u = _random_nu(rng, 800 if which == "hook" else 400)
    ranges = [trim._ff_max, trim._max, 2.0 * RPM]
    worst_om = worst_res = 0.0
    bitwise = counted = 0
    saturated = rooted = 0
    for i, (ni, ui) in enumerate(zip(n.tolist(), u.tolist())):
        max_spin = ranges[i % 3]
        model = DuctTorqueModel(c)  # a fresh cache: each case is solved, not looked up
        om_p, res_p, sat_p = model.trim_spin(ni, ui, max_spin)
        om_c, res_c, sat_c = ct.trim_spin(ni, ui, max_spin)
        assert sat_p == sat_c, (ni, ui, max_spin)
        saturated += sat_p
        rooted += not sat_p
        counted += 1
        bitwise += om_p == om_c and res_p == res_c
        n_q, u_q = round(ni / 0.02) * 0.02, round(ui / 0.01) * 0.01
        if _quadrant1(c, n_q, u_q):
            assert (om_p, res_p) == (om_c, res_c), (ni, ui, max_spin)
        worst_om = max(worst_om, _diff(om_p, om_c))
        worst_res = max(worst_res, _diff(res_p, res_c))
    # Exact half-way points of the key's grid round half to even, like Python's round():
    # solved at the even grid point, not the odd one
    differs = 0
    for j in range(140, 160):
        for sgn in (1.0, -1.0):
            for which_q, q in (("n", 0.02), ("u", 0.01)):
                tie = sgn * (2 * j + 0.5) * q
                if tie / q != sgn * (2 * j + 0.5):
                    continue
                even, odd = sgn * 2 * j * q, sgn * (2 * j + 1) * q
                nu = (lambda x: (x, 1.0)) if which_q == "n" else (lambda x: (6.0, x))
                got = ct.trim_spin(*nu(tie), trim._ff_max)
                assert got == ct.trim_spin(*nu(even), trim._ff_max), (which_q, tie)
                differs += got != ct.trim_spin(*nu(odd), trim._ff_max)
                ref = DuctTorqueModel(c).trim_spin(*nu(tie), trim._ff_max)
                assert ref[2] == got[2] and _diff(ref[0], got[0]) <= TOL
                assert _diff(ref[1], got[1]) <= TOL
    assert differs > 10
    print(f"\n[{which}] trim_spin: {counted} cases, {saturated} saturated, "
          f"{bitwise} bit-identical; max difference Omega {worst_om:.3g} rad/s, "
          f"residual {worst_res:.3g} N m")
    assert saturated > 20 and rooted > 100
    assert worst_om <= TOL and worst_res <= TOL


def _signals(rng, count, period):
    """Roll, roll rate, screw speed and surge speed over ``count`` periods: a screw
    ramp through zero into reverse and back up, the speed following with a lag, roll
    oscillations with bursts of noise."""
    t = np.arange(count) * period
    frac = t / t[-1]
    n = np.interp(frac, [0.0, 0.25, 0.35, 0.5, 0.6, 0.8, 1.0],
                  [6.0, 16.0, 0.0, -8.0, 0.0, 12.0, 3.0])
    n = n + 0.3 * rng.standard_normal(count)
    u = np.interp(frac, [0.0, 0.3, 0.45, 0.6, 0.7, 1.0], [1.0, 2.5, 0.0, -0.6, 0.0, 1.8])
    u = u + 0.02 * rng.standard_normal(count)
    roll = 0.15 * np.sin(2 * np.pi * 0.8 * t) + 0.02 * rng.standard_normal(count)
    roll[count // 3:count // 3 + 200] += 0.6  # a large heel: the clamp
    rate = 0.15 * 2 * np.pi * 0.8 * np.cos(2 * np.pi * 0.8 * t) + 0.05 * rng.standard_normal(count)
    return roll, rate, n, u


GAINS = {
    "default": TrimGains(),
    "no_feedforward": TrimGains(feedforward=False),
    "stiff_clamped": TrimGains(kp=40.0, ki=20.0, kd=6.0, max_spin_rpm=30.0,
                               max_accel_rpm_s=2000.0, ff_range_rpm=30.0),
    "accel_limited": TrimGains(kp=10.0, ki=2.0, max_accel_rpm_s=20.0, bandwidth=30.0),
    "no_integral": TrimGains(ki=0.0, max_spin_rpm=10.0, min_flow=0.2),
}


# every gain set on the hook's arrays; two on the dry vehicle's (the same coefficients)
@pytest.mark.parametrize("which, gains", [*(("hook", k) for k in sorted(GAINS)),
                                          ("dry", "default"), ("dry", "stiff_clamped")])
def test_update_and_track_sequences(vehicles, which, gains):
    c, P, I = _vehicle(vehicles, which)
    g = GAINS[gains]
    period = 2e-3 if gains == "accel_limited" else 1e-3
    py = TrimController(c, g, period)
    ct = CompiledTrim(py, P, I)
    rng = np.random.default_rng(zlib.crc32(f"{which}/{gains}".encode()))
    count = 3000  # 3 s of periods: every branch below is reached (asserted)
    roll, rate, n, u = _signals(rng, count, period)
    hold = np.zeros(count, dtype=bool)
    sat = np.zeros(count, dtype=bool)
    for start in rng.integers(0, count - 60, 12):
        hold[start:start + rng.integers(5, 60)] = True
    for start in rng.integers(0, count - 200, 10):
        sat[start:start + rng.integers(20, 200)] = True
    track = rng.random(count) < 0.01
    worst = dict.fromkeys((*FIELDS, "integral"), 0.0)
    seen = {"clamp": 0, "limit": 0, "hold": 0, "held_integral": 0, "further": 0,
            "integrating_while_saturated": 0, "ff_sat": 0, "track": 0}
    for k in range(count):
        args = (float(roll[k]), float(rate[k]), float(n[k]), float(u[k]))
        before = py.integral
        a = py.update(*args, hold=bool(hold[k]), saturated=bool(sat[k]))
        b = ct.update(*args, hold=bool(hold[k]), saturated=bool(sat[k]))
        assert isinstance(b, TrimOutput)
        if track[k]:
            measured = a.spin_rate * 0.7 + 0.05 * float(rng.standard_normal())
            a, b = py.track(measured), ct.track(measured)
            seen["track"] += 1
        assert a.saturated == b.saturated, k
        for f in FIELDS:
            worst[f] = max(worst[f], _diff(getattr(a, f), getattr(b, f)))
        integral, _, spin_rate = ct.state()
        worst["integral"] = max(worst["integral"], _diff(py.integral, integral))
        worst["spin_rate"] = max(worst["spin_rate"], _diff(py.spin_rate, spin_rate))
        assert max(worst.values()) <= TOL, (k, worst)
        seen["clamp"] += abs(a.target) == py._max
        seen["limit"] += abs(a.spin_accel) == py._amax and not hold[k]
        seen["hold"] += bool(hold[k])
        seen["held_integral"] += bool(sat[k]) and py.integral == before and not hold[k]
        if sat[k] and not hold[k] and abs(a.target) < py._max:  # the conditional branch
            vx = py.model.operating_point(args[2], args[3])[2]
            D = py.model.sensitivity(max(vx, g.min_flow))
            further = -g.ki * args[0] / D * a.target > 0.0
            seen["further"] += further
            seen["integrating_while_saturated"] += not further
        seen["ff_sat"] += g.feedforward and py.model.trim_spin(
            float(n[k]), float(u[k]), py._ff_max)[2]
    bitwise = all(v == 0.0 for v in worst.values())
    print(f"\n[{which}/{gains}] {count} periods, max difference {worst}, "
          f"bit-identical: {bitwise}, exercised: {seen}")
    assert seen["hold"] > 0 and seen["track"] > 0 and seen["held_integral"] > 0
    assert seen["integrating_while_saturated"] > 0
    if g.ki > 0.0:
        assert seen["further"] > 0
    if gains == "stiff_clamped":
        assert seen["clamp"] > 50
    if gains == "accel_limited":
        assert seen["limit"] > 50
    if g.feedforward:
        assert seen["ff_sat"] > 0
    # reset: both back to rest, and the next periods agree again
    py.reset()
    ct.reset()
    assert ct.state() == (0.0, 0.0, 0.0)
    for k in range(50):
        args = (float(roll[k]), float(rate[k]), float(n[k]), float(u[k]))
        a, b = py.update(*args), ct.update(*args)
        assert all(_diff(getattr(a, f), getattr(b, f)) <= TOL for f in FIELDS)
        assert a.saturated == b.saturated
    assert math.isfinite(ct.integral)


@pytest.mark.parametrize("gains", ["default", "stiff_clamped", "accel_limited"])
def test_ahead_sequence_is_bit_identical(vehicles, gains):
    """Ahead with the water from ahead (the screw's quadrant 1 at every (n, u) and
    every grid point of the key), the C trim repeats the Python arithmetic exactly."""
    c, P, I = _vehicle(vehicles, "hook")
    py = TrimController(c, GAINS[gains])
    ct = CompiledTrim(py, P, I)
    rng = np.random.default_rng(zlib.crc32(gains.encode()))
    count = 1500
    roll, rate, _, _ = _signals(rng, count, py.period)
    n = np.linspace(4.0, 16.0, count) + 0.2 * rng.standard_normal(count)
    u = n / 6.0 + 0.05 * rng.standard_normal(count)
    hold = rng.random(count) < 0.02
    sat = rng.random(count) < 0.2
    for k in range(count):
        assert _quadrant1(c, n[k], u[k])
        assert _quadrant1(c, round(n[k] / 0.02) * 0.02, round(u[k] / 0.01) * 0.01)
        args = (float(roll[k]), float(rate[k]), float(n[k]), float(u[k]))
        a = py.update(*args, hold=bool(hold[k]), saturated=bool(sat[k]))
        b = ct.update(*args, hold=bool(hold[k]), saturated=bool(sat[k]))
        if k % 97 == 0:
            a, b = py.track(0.5 * a.spin_rate), ct.track(0.5 * a.spin_rate)
        assert a == b, k
        assert ct.state() == (py.integral, py._integral_before, py.spin_rate), k
