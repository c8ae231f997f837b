"""The compiled wrist planner (``auv_mj/control/_c/planner.c``, issue 13) against its
Python reference: :class:`auv_mj.control.planner.WristPlanner` (with its governor and
look-ahead), the wrist's IK and constraint matrices and the kinematics kernels.

The C code repeats the Python arithmetic operation for operation (same order, one
rounding each, the process's libm, CPython's own math.hypot; the 3x3 products of
``wrist.from_tilt_torsion`` are scalar sums in index order on both sides, not numpy's
BLAS), so it is compared bit for bit: the float64 bit patterns, which also tell -0.0
from +0.0. The sequences also report their largest difference and hold it to 1e-12
(relative to max(1, |value|)) before the bit check, so a failure says how far apart
they are.
"""

from __future__ import annotations

import ctypes
import math

import numpy as np
import pytest

from auv_mj.base.frames import wrap_closed
from auv_mj.base.params import default_params
from auv_mj.control.planner import TimeScaling, WristPlanner
from auv_mj.kinematics import kernels
from auv_mj.kinematics import wrist as wk
from auv_mj.kinematics.errors import SingularityError, UnreachableError
from auv_mj.model.geometry import VehicleGeometry
from auv_mj.plant import native

try:
    from auv_mj.run.compiled import planner as cp

    cp._library()
except native.NativeUnavailable as _exc:
    pytest.skip(f"the native library is unavailable ({_exc}): no compiled planner to test",
                allow_module_level=True)

PERIOD = 1e-3  # s, the control period (and the planner's step)
TOL = 1e-12  # normwise: |c - py| <= TOL max(1, |py|)
FIELDS = ("t", "theta", "rate", "accel", "R", "R_desired", "axis_rate", "condition",
          "mission_time", "speed")
FLAGS = ("tilt_limited", "dexterity_limited", "rate_limited", "branch_reset")


def bits(x) -> np.ndarray:
    return np.ascontiguousarray(x, dtype=np.float64).reshape(-1).view(np.int64)


def same(a, b) -> bool:
    """Bit identity where not NaN, NaN at the same places."""
    a = np.asarray(a, dtype=np.float64).reshape(-1)
    b = np.asarray(b, dtype=np.float64).reshape(-1)
    nan = np.isnan(a)
    return bool((nan == np.isnan(b)).all() and (bits(a[~nan]) == bits(b[~nan])).all())


# ------------------------------------------------------------------------------------
# Fixtures: the default wrist, planners built as auv_mj.run.loop._Loop builds them
# ------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def wrist():
    return VehicleGeometry.from_params(default_params()).wrist


@pytest.fixture(scope="module")
def limits():
    """(max_rate, max_accel) as _Loop derives them from the servo parameters: the
    no-load joint speed and the current-limited joint acceleration."""
    s = default_params().servo
    return (s.supply_voltage / (s.back_emf_constant * s.gear_ratio),
            s.current_limit * s.torque_constant / (s.rotor_inertia * s.gear_ratio))


def make_planner(wrist, limits, command, *, governor=None, **kw) -> WristPlanner:
    """A planner as _Loop.__init__ makes one: the servo's limits, the control period as
    the step, then assembled at the command for t = 0 (limit from the current angles,
    here home, and reset there)."""
    pl = WristPlanner(wrist, step=PERIOD, max_rate=limits[0], max_accel=limits[1],
                      governor=governor, **kw)
    _, theta0, *_ = pl.limit(pl.desired(*command(0.0)), wrist.home_theta())
    pl.reset(theta0)
    return pl


@pytest.fixture(scope="module")
def compiled(wrist):
    """A compiled planner for the kernel tests (its planner settings do not matter
    there, except max_condition for limit())."""
    c = cp.CompiledPlanner(WristPlanner(wrist, max_condition=3.0))
    yield c
    c.close()


def _c_from_tilt_torsion(a, psi, b):
    return cp.rotations(a, psi, b, np.eye(3))["from_tilt_torsion"]


# ------------------------------------------------------------------------------------
# The pieces
# ------------------------------------------------------------------------------------
def test_layout_and_config(wrist, limits):
    lib = cp._library()
    assert lib.auv_planner_setpoint_size() == ctypes.sizeof(cp.SetpointStruct)
    pl = make_planner(wrist, limits, lambda t: (0.3, 0.2, 0.1), governor=TimeScaling())
    cfg = cp.planner_config(pl)
    assert cfg.shape == (cp.PLANNER_NCFG,) and lib.auv_planner_ncfg() == cp.PLANNER_NCFG
    assert same(cfg[28:31], pl.theta) and cfg[21] == 1.0 and cfg[26] == 0.005
    assert cp.planner_config(WristPlanner(wrist))[21] == 0.0
    # a wrong length, or a mode other than +/-1, is refused
    assert not lib.auv_planner_new(cfg.ctypes.data, cp.PLANNER_NCFG - 1)
    bad = cfg.copy()
    bad[5] = 0.0
    assert not lib.auv_planner_new(bad.ctypes.data, cp.PLANNER_NCFG)
    c = cp.CompiledPlanner(pl)
    assert same(c.theta, pl.theta) and c.speed == 1.0 and c.lag == 0.0
    assert c.mission_time(1.25) == 1.25
    c.close()
    c.close()  # idempotent
    with pytest.raises(ValueError, match="closed"):
        c.speed  # noqa: B018


def test_scalar_helpers_match_python():
    """math.hypot (CPython's vector_norm, not libm's hypot) and frames.wrap_closed."""
    rng = np.random.default_rng(1)
    xy = rng.uniform(-1.0, 1.0, (20000, 2)) * 10.0 ** rng.integers(-30, 4, (20000, 1))
    xy[:50, 1] = 0.0
    assert all(same(math.hypot(x, y), cp.hypot(x, y)) for x, y in xy)
    angles = np.concatenate([rng.uniform(-60.0, 60.0, 20000),
                             np.arange(-30, 31) * math.pi, np.arange(-30, 31) * 2 * math.pi,
                             np.nextafter(np.arange(-9, 10) * math.pi, 0.0), [0.0, -0.0]])
    assert all(same(wrap_closed(float(x)), cp.wrap_closed(float(x))) for x in angles)


def test_rotations_match(wrist):
    """orientation_fast, precess_fast, tilt, tilt_torsion and from_tilt_torsion bit
    for bit."""
    rng = np.random.default_rng(2)
    cases = list(rng.uniform([-4, 0, -4], [4, 1.2, 4], (5000, 3)))
    cases += [(0.0, 0.0, 0.3), (1.0, math.pi, 0.5), (-2.0, 1e-15, 1.0), (0.5, 0.0, 0.0)]
    for a, p, b in cases:
        R = wk.from_tilt_torsion(a, p, b)
        r = cp.rotations(a, p, b, R)
        assert same(r["orientation_fast"], kernels.orientation_fast(a, p, b))
        assert same(r["precess_fast"], kernels.precess_fast(R, a))
        assert same(r["tilt"], wk.tilt(R))
        assert same(r["tilt_torsion"], wk.tilt_torsion(R))
        assert same(r["from_tilt_torsion"], R)


def _random_poses(wrist, rng, n):
    """Reachable orientations: tilt up to the reachable cone, any azimuth and spin."""
    a = rng.uniform(-math.pi, math.pi, n)
    psi = wrist.reachable_tilt * np.sqrt(rng.uniform(0.0, 1.0, n))
    b = rng.uniform(-math.pi, math.pi, n)
    return [wk.from_tilt_torsion(*x) for x in zip(a, psi, b)]


def test_ik_matches_with_and_without_prev(wrist, compiled):
    rng = np.random.default_rng(3)
    poses = _random_poses(wrist, rng, 3000)
    other = wk.SphericalWrist(wrist.alpha1, wrist.alpha2, -wrist.mode)  # the other root
    n_prev = 0
    for R in poses:
        theta = wrist.ik(R)
        assert same(compiled.ik(R), theta)
        for prev in (theta + rng.normal(0.0, 0.05, 3),  # the branch rule's usual case
                     theta + 2 * math.pi * rng.integers(-3, 4, 3) + rng.normal(0, 1.0, 3),
                     other.ik(R) + rng.normal(0.0, 0.05, 3),  # nearer the other root
                     rng.uniform(-20.0, 20.0, 3)):
            assert same(compiled.ik(R, prev), wrist.ik(R, prev=prev))
            n_prev += 1
    # beyond the reachable cone both raise
    n_out = 0
    for a, p, b in rng.uniform([-3, 0.95, -3], [3, 1.5, 3], (300, 3)):
        R = wk.from_tilt_torsion(a, p, b)
        try:
            ref = wrist.ik(R)
        except UnreachableError:
            n_out += 1
            with pytest.raises(UnreachableError):
                compiled.ik(R)
            with pytest.raises(UnreachableError):
                compiled.ik(R, np.zeros(3))
        else:
            assert same(compiled.ik(R), ref)
    assert n_prev == 12000 and n_out > 100


def test_constraint_matrices_kappa_and_jacobian_match(wrist, compiled):
    rng = np.random.default_rng(4)
    poses = _random_poses(wrist, rng, 3000)
    n_inf = 0
    for k, R in enumerate(poses):
        # assembled pairs, and (every third) arbitrary angles with R
        theta = wrist.ik(R) if k % 3 else rng.uniform(-7.0, 7.0, 3)
        A, b = wrist.constraint_matrices(theta, R)
        Ac, bc = compiled.constraint_matrices(theta, R)
        assert same(Ac, A) and same(bc, b)
        kap = kernels.kappa_from_matrices(A, b)
        assert same(cp.kappa(A, b), kap)
        n_inf += math.isinf(kap)
        try:
            J = kernels.jacobian_fast(wrist, theta, R)
        except SingularityError:
            with pytest.raises(SingularityError):
                compiled.jacobian(theta, R)
        else:
            assert same(compiled.jacobian(theta, R), J)
    # singular by construction: equal angles at R = I make the rows w x v_i dependent
    with pytest.raises(SingularityError):
        kernels.jacobian_fast(wrist, np.zeros(3), np.eye(3))
    with pytest.raises(SingularityError):
        compiled.jacobian(np.zeros(3), np.eye(3))
    A, b = wrist.constraint_matrices(wrist.home_theta(), np.eye(3))
    assert same(cp.kappa(A, [0.0, b[1], b[2]]), kernels.kappa_from_matrices(A, [0.0, b[1], b[2]]))
    assert math.isinf(cp.kappa(A, [0.0, b[1], b[2]]))  # a serial singularity
    assert same(cp.kappa(np.eye(3), [2.0, 2.0, 2.0]), 1.0)  # isotropic: p2 = 0


def test_limit_matches(wrist, compiled):
    """WristPlanner.limit (soft tilt limit, IK, the dexterity guard's bisection) on
    commands inside and beyond the cone, with and without the guard."""
    pl = WristPlanner(wrist, max_condition=3.0)
    rng = np.random.default_rng(5)
    seen = {"tilt": 0, "dex": 0, "reset": 0}
    for dr, dd, s in rng.uniform([-3, -1.2, -3], [3, 1.2, 3], (1500, 3)):
        R = kernels.orientation_fast(dr, dd, s)
        prev = wrist.ik(pl._soft_saturate(R)[0]) + rng.normal(0.0, 0.3, 3)
        if rng.uniform() < 0.2:
            prev = rng.uniform(-10.0, 10.0, 3)  # far: often the other root (a reset)
        for guard in (True, False):
            ref = pl.limit(R, prev, guard=guard)
            out = compiled.limit(R, prev, guard=guard)
            assert same(out[0], ref[0]) and same(out[1], ref[1]) and same(out[4], ref[4])
            assert out[2:4] == ref[2:4] and out[5] == ref[5]
            seen["tilt"] += ref[2]
            seen["dex"] += ref[3]
            seen["reset"] += ref[5]
    assert min(seen.values()) > 20, seen


# ------------------------------------------------------------------------------------
# Whole sequences of plan()
# ------------------------------------------------------------------------------------
class _Diff:
    """The largest normwise difference of each Setpoint field over a sequence, and
    whether all were bit-identical."""

    def __init__(self):
        self.worst = dict.fromkeys(FIELDS, 0.0)
        self.identical = True
        self.count = dict.fromkeys(FLAGS, 0)
        self.min_speed = 1.0
        self.max_lag = 0.0
        self.released = False  # the pace came back to 1 after the governor slowed it
        self.n = 0

    def add(self, sp, sc, py_planner, c_planner):
        for f in FIELDS:
            x = np.asarray(getattr(sp, f), dtype=float)
            y = np.asarray(getattr(sc, f), dtype=float)
            assert x.shape == y.shape, f
            with np.errstate(invalid="ignore"):
                d = np.where((x == y) | (np.isnan(x) & np.isnan(y)), 0.0,
                             np.abs(x - y) / np.maximum(1.0, np.abs(x)))
            self.worst[f] = max(self.worst[f], float(np.max(np.nan_to_num(d, nan=np.inf))))
            self.identical &= same(x, y)
        for f in FLAGS:
            assert getattr(sp, f) == getattr(sc, f), (f, self.n, sp.t)
            self.count[f] += getattr(sp, f)
        self.released |= self.min_speed < 1.0 and sp.speed == 1.0
        self.min_speed = min(self.min_speed, sp.speed)
        self.max_lag = max(self.max_lag, py_planner.lag)
        assert same(c_planner.lag, py_planner.lag) and same(c_planner.speed, py_planner.speed)
        self.n += 1

    def check(self, what):
        top = max(self.worst.values())
        print(f"\n{what}: {self.n} periods, max normwise difference {top:.1e} "
              f"(bit-identical: {self.identical}); flags {self.count}; "
              f"min speed {self.min_speed:.4g}, max lag {self.max_lag:.4g} s")
        bad = {f: v for f, v in self.worst.items() if not v <= TOL}
        assert not bad, f"{what}: differences beyond {TOL:g}: {bad}"
        assert self.identical, f"{what}: within {TOL:g} but not bit-identical: {self.worst}"


def run_pair(py, command, n, *, preview=None, times=None, on_tick=None) -> _Diff:
    """plan() of the Python planner and of a CompiledPlanner built from an identical
    one (``py`` is copied before the first step), period by period."""
    c = cp.CompiledPlanner(py)
    diff = _Diff()
    try:
        for k in range(n):
            t = k * PERIOD if times is None else times[k]
            if on_tick is not None:
                on_tick(k, py, c)
            sp = py.plan(t, command, preview)
            sc = c.plan(t, command, preview)
            diff.add(sp, sc, py, c)
    finally:
        c.close()
    return diff


def _sine_tilt(t):
    return 0.0, math.radians(30.0) * math.sin(2 * math.pi * 0.5 * t), 0.0


def test_sinusoidal_tilt(wrist, limits):
    py = make_planner(wrist, limits, _sine_tilt)
    d = run_pair(py, _sine_tilt, 3000)
    d.check("sinusoidal tilt")
    assert d.count["tilt_limited"] == 0  # the plain path: no limit, no governor


@pytest.mark.slow  # 10-25 s of Python reference; the whole loop: test_compiled_loop
def test_pan_sweep_into_the_tilt_limit_and_the_dexterity_guard(wrist, limits):
    """The tilt ramps beyond the cone (44 deg) while the pan sweeps round; kappa <= 3
    binds near the limit (kappa is 1.41 at home, 8 at about 44 deg)."""

    def sweep(t):
        return (2 * math.pi * 0.3 * t, math.radians(60.0) * min(1.0, t / 1.5),
                2 * math.pi * 0.5 * t)

    py = make_planner(wrist, limits, sweep, max_condition=3.0)
    d = run_pair(py, sweep, 3000)
    d.check("pan sweep")
    assert d.count["tilt_limited"] > 500 and d.count["dexterity_limited"] > 500
    assert d.count["dexterity_limited"] < 3000  # and it ran inside the bound first


def _step(t):
    return 0.0, (math.radians(15.0) if t >= 0.3 else 0.0), 2 * math.pi * 0.5 * t


def _fast_sine(t):
    return (math.radians(20.0) * math.sin(2 * math.pi * 1.5 * t),
            math.radians(40.0) * math.sin(2 * math.pi * 2.0 * t), 0.0)


@pytest.mark.slow  # 10-25 s of Python reference; the whole loop: test_compiled_loop
@pytest.mark.parametrize("law", [_step, _fast_sine], ids=["step", "fast sine"])
def test_the_governor_slows_the_mission(wrist, limits, law):
    py = make_planner(wrist, limits, law, governor=TimeScaling())
    d = run_pair(py, law, 3000)
    d.check(f"governed {law.__name__}")
    assert d.min_speed < 0.5 and d.max_lag > 0.1  # it did slow the mission down
    if law is _step:  # and, past the step, let it go again (speed back to 1, lag kept)
        assert d.released and d.max_lag > 0.1


@pytest.mark.slow  # 10-25 s of Python reference; the whole loop: test_compiled_loop
@pytest.mark.parametrize("spin_mode", ["axis", "paper"])
def test_spin_in_both_modes(wrist, limits, spin_mode):
    """A tilted duct spinning up to 150 rpm: the joints' rates pass the governor's
    0.85 max_rate, in both spin modes; and the same law without the governor."""

    def law(t):
        rate = 2 * math.pi * 2.5 * min(1.0, t / 2.0)  # rad/s, ramped up
        return (math.radians(10.0) * math.sin(t), math.radians(25.0),
                0.5 * rate * t if t < 2.0 else rate * (t - 1.0))

    py = make_planner(wrist, limits, law, governor=TimeScaling(), spin_mode=spin_mode)
    d = run_pair(py, law, 3000)
    d.check(f"spin, {spin_mode} mode, governed")
    assert d.min_speed < 1.0
    py = make_planner(wrist, limits, law, spin_mode=spin_mode)
    d = run_pair(py, law, 3000)
    d.check(f"spin, {spin_mode} mode")
    assert d.count["rate_limited"] > 0


def test_branch_reset(wrist, limits):
    """reset() onto the other IK root mid-sequence: the first set-point after it takes
    the working-mode root (branch_reset), then the branch rule goes on."""
    other = wk.SphericalWrist(wrist.alpha1, wrist.alpha2, -wrist.mode)

    def jump(k, py, c):
        if k in (1000, 2200):
            theta = other.ik(py.desired(*_sine_tilt(k * PERIOD))) + 2 * math.pi
            py.reset(theta)
            c.reset(theta)

    py = make_planner(wrist, limits, _sine_tilt, governor=TimeScaling())
    d = run_pair(py, _sine_tilt, 3000, on_tick=jump)
    d.check("branch reset")
    assert d.count["branch_reset"] >= 2


@pytest.mark.parametrize("governed", [False, True])
def test_irregular_calls(wrist, limits, governed):
    """Calls off the step grid: the point behind is solved afresh (or, governed, taken
    at uneven spacing), and the governor's look-ahead restarts when it falls behind."""
    rng = np.random.default_rng(6)
    times = np.cumsum(rng.choice([0.4, 1.0, 1.0, 1.7, 30.0], 1500) * PERIOD)

    def law(t):
        return math.radians(15.0) * math.sin(3 * t), math.radians(35) * math.cos(5 * t), 4 * t

    py = make_planner(wrist, limits, law,
                      governor=TimeScaling(horizon_s=0.02) if governed else None)
    d = run_pair(py, law, 1500, times=times)
    d.check(f"irregular calls, governed={governed}")


class _LoopLike:
    """The structure of auv_mj.run.loop._Loop's command for the planner: every period
    a new ``command`` closure that continues the spin angle from "now" (the mission
    integral plus a trim's, by the trapezoid), and a ``preview`` that gives the spin
    rate (the trim's held), both in mission time; the trim's spin angle advances by
    the pace the planner reports."""

    def __init__(self, planner):
        self.planner = planner
        self.T = PERIOD
        self.trim_angle = 0.0
        self.trim_rate = 0.0
        self.trim_accel = 0.0
        self.ticks = 0

    @staticmethod
    def angles(t):
        return (math.radians(12.0) * math.sin(2 * math.pi * 0.4 * t),
                math.radians(30.0) + math.radians(10.0) * math.sin(2 * math.pi * 0.7 * t))

    @staticmethod
    def spin_rate(t):  # rad/s: ramps to 150 rpm
        return 2 * math.pi * 2.5 * min(1.0, max(t, 0.0) / 1.5)

    @staticmethod
    def spin_integral(t):  # rad, of spin_rate from 0
        w = 2 * math.pi * 2.5
        return 0.5 * w * t * t / 1.5 if t < 1.5 else w * (t - 0.75)

    def tick(self, t):
        """One period of _Loop.update as far as the planner goes: (t, command,
        preview) for planner.plan."""
        pl, T = self.planner, self.T
        tm = pl.mission_time(t)
        pace = pl.speed
        if self.ticks:
            Tm = T if pace == 1.0 else T * pace
            self.trim_angle += self.trim_rate * Tm + 0.5 * self.trim_accel * Tm * Tm
        spin0 = self.spin_integral(tm) + self.trim_angle
        # a trim whose spin rate wanders (rad/s), updated every period
        self.trim_rate = 0.8 * math.sin(2 * math.pi * 0.3 * t)
        self.trim_accel = 0.8 * 2 * math.pi * 0.3 * math.cos(2 * math.pi * 0.3 * t)
        self.ticks += 1
        rate0 = self.spin_rate(tm)
        trim, trim_acc = self.trim_rate, self.trim_accel
        here = (*self.angles(tm), spin0)

        def command(tau):
            if tau == tm:
                return here
            tc = max(tau, 0.0)
            dt = tau - tm
            rate1 = self.spin_rate(tc)
            if abs(dt) <= T:
                trim_part = trim + 0.5 * trim_acc * dt
            else:
                trim_part = trim + trim_acc * math.copysign(T, dt) * (1.0 - 0.5 * T / abs(dt))
            return (*self.angles(tc), spin0 + dt * (0.5 * (rate0 + rate1) + trim_part))

        return command, self.preview

    def preview(self, tau):
        tc = max(tau, 0.0)
        return (*self.angles(tc), self.spin_rate(tc) + self.trim_rate)


@pytest.mark.slow  # 10-25 s of Python reference; the whole loop: test_compiled_loop
def test_loop_structured_command_and_preview(wrist, limits):
    """_Loop's closures, each planner driving its own copy of the loop's state (a
    divergence would feed back through the mission time and the pace)."""
    law = _LoopLike.angles
    py = make_planner(wrist, limits, lambda t: (*law(t), 0.0), governor=TimeScaling())
    c = cp.CompiledPlanner(py)
    lp, lc = _LoopLike(py), _LoopLike(c)
    diff = _Diff()
    try:
        for k in range(4000):
            t = k * PERIOD
            sp = py.plan(t, *lp.tick(t))
            sc = c.plan(t, *lc.tick(t))
            diff.add(sp, sc, py, c)
    finally:
        c.close()
    diff.check("_Loop-structured command and preview")
    assert diff.min_speed < 1.0 and diff.max_lag > 0.0


def test_a_callback_exception_is_raised(wrist):
    c = cp.CompiledPlanner(WristPlanner(wrist))

    def broken(tau):
        raise RuntimeError("no command")

    with pytest.raises(RuntimeError, match="no command"):
        c.plan(0.0, broken)
    c.close()
