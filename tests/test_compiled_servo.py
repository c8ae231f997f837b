"""The compiled wrist servo (``auv_mj/control/_c/servo.c``, issue 13) against its
Python reference: :class:`auv_mj.control.servo.ServoController` (every option), the due
rule of :class:`auv_mj.control.servo.WristServo` and :class:`auv_mj.control.drive.JointPD`.

The C code repeats the Python arithmetic operation for operation (same order, one
rounding each, libm's tanh), so everything is compared bit for bit: the float64 bit
patterns, which also tells -0.0 from +0.0.
"""

from __future__ import annotations

import ctypes
import itertools
import math
from types import SimpleNamespace

import numpy as np
import pytest

from auv_mj.base.params import default_params
from auv_mj.control.drive import JointPD
from auv_mj.control.servo import ServoController, ServoGains, WristServo
from auv_mj.plant import native
from auv_mj.run.compiled import servo as cservo

pytestmark = pytest.mark.skipif(native.unavailable_reason() is not None,
                                reason="the native library is unavailable (no C compiler"
                                       " or a failed build): no compiled servo to test")

RATE_HZ = 1000.0
STEPS = 2000


def bits(x) -> np.ndarray:
    """float64 bit patterns: == on them is bit identity."""
    return np.ascontiguousarray(x, dtype=np.float64).view(np.int64)


def same(a, b) -> bool:
    """Bit identity where not NaN, NaN at the same places (a NaN's payload and sign
    are whatever the FPU propagates, not part of the reference's meaning)."""
    a, b = np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64)
    nan = np.isnan(a)
    return bool((nan == np.isnan(b)).all() and (bits(a[~nan]) == bits(b[~nan])).all())


INTEGRAL = {
    "none": {},
    "tracking": {"integral_time": 0.05},  # T_t = sqrt(T_i (T1 - T2))
    "tracking_tt": {"integral_time": 0.2, "tracking_time": 0.01},
    "free": {"integral_time": 0.05, "anti_windup": False},
}
FRICTION = {
    "none": {"friction_compensation": 0.0},
    "reference": {"friction_source": "reference"},
    "measured": {"friction_source": "measured", "friction_compensation": 1.2,
                 "friction_velocity": 3.0},
}
CASES = list(itertools.product(INTEGRAL, FRICTION, (False, True), (False, True)))


def _gains(index: int, integral: str, friction: str) -> ServoGains:
    """Gains of one case: the structural options of the case, and the remaining
    options (feedback, discretization, feed-forward fractions, gain, current limit)
    cycled over the cases so that each value meets many combinations."""
    overrides = {**INTEGRAL[integral], **FRICTION[friction]}
    overrides["feedback"] = ("motor", "joint")[index % 2]
    overrides["discretization"] = ("tustin", "zoh")[index // 2 % 2]
    overrides["velocity_feedforward"] = (1.0, 0.0, 0.7)[index % 3]
    overrides["acceleration_feedforward"] = (1.0, 1.5, 0.0)[index % 3]
    overrides["inductance_feedforward"] = (1.0, 0.0, 0.5, 2.0)[index // 3 % 4]
    overrides["amplifier_gain"] = (0.2, 0.805, 5.0)[index // 4 % 3]
    if index % 7 == 3:
        overrides["current_limit"] = math.inf  # the supply clamp alone
    return ServoGains.from_params(default_params().servo, rate_hz=RATE_HZ, **overrides)


def _inputs(rng: np.random.Generator, n: int, dt: float):
    """n steps of (ref, rate_ref, meas, omega, acc, load), 3 axes each.

    A reference of slow random walks with jumps of up to 3 rad, followed by a lagging
    "measurement" (errors from a milliradian, in the linear range, to radians, into
    the supply clamp), measured rates with bursts large enough that the back EMF
    moves the current-limit window against the supply, and piecewise-constant
    accelerations and loads (steps of the feed-forward current through L di/dt)."""
    ref = np.zeros((n, 3))
    meas = np.zeros((n, 3))
    omega = np.zeros((n, 3))
    r = rng.uniform(-1.0, 1.0, 3)
    m = r.copy()
    for k in range(n):
        r = r + rng.normal(0.0, 2e-4, 3)
        if rng.random() < 0.004:
            r = r + rng.uniform(-3.0, 3.0, 3)
        m_new = m + 0.01 * (r - m) + rng.normal(0.0, 1e-5, 3)
        w = (m_new - m) / dt
        if rng.random() < 0.05:
            w = w + rng.normal(0.0, 15.0, 3)  # rate bursts: emf +/- R i_max vs supply
        m = m_new
        ref[k], meas[k], omega[k] = r, m, w
    rate_ref = np.gradient(ref, dt, axis=0) * rng.choice([0.0, 1.0], (n, 1), p=[0.2, 0.8])
    hold = np.repeat(np.arange(n // 50 + 1), 50)[:n]
    acc = rng.normal(0.0, 30.0, (n // 50 + 1, 3))[hold] + rng.normal(0.0, 1.0, (n, 3))
    load = rng.normal(0.0, 10.0, (n // 50 + 1, 3))[hold] + rng.normal(0.0, 0.3, (n, 3))
    return ref, rate_ref, meas, omega, acc, load


def _python_state(c: ServoController) -> dict:
    return {"lead": np.array(c._s), "xi": np.array(c._xi), "iff": np.array(c._iff),
            "voltage": c.voltage.copy(), "saturated": c.saturated.copy()}


@pytest.mark.parametrize("integral,friction,with_acc,with_load", CASES)
def test_servo_step_is_bit_identical_to_servo_controller(integral, friction, with_acc,
                                                          with_load):
    index = CASES.index((integral, friction, with_acc, with_load))
    gains = _gains(index, integral, friction)
    py = ServoController(gains, 3)
    c = cservo.CompiledServo(py)
    rng = np.random.default_rng(1000 + index)
    ref, rate_ref, meas, omega, acc, load = _inputs(rng, STEPS, gains.dt)
    vs = gains.supply_voltage
    linear = supply = current = 0
    try:
        for k in range(STEPS):
            if k == STEPS // 2:  # a reset mid-way: both start over from zero state
                py.reset()
                c.reset()
            a = acc[k] if with_acc else None
            q = load[k] if with_load else None
            v_py = py.step(ref[k], rate_ref[k], meas[k], omega[k],
                           theta_ref_accel=a, load_torque=q)
            v_c, nsat = c.step(ref[k], rate_ref[k], meas[k], omega[k], a, q)
            assert (bits(v_c) == bits(v_py)).all(), (k, v_c, v_py)
            assert nsat == int(py.saturated.sum()), k
            sc, sp = c.state(), _python_state(py)
            for name in ("lead", "xi", "iff", "voltage"):
                assert (bits(sc[name]) == bits(sp[name])).all(), (k, name, sc[name],
                                                                 sp[name])
            assert (sc["saturated"] == sp["saturated"]).all(), k
            assert sc["last"] == math.inf  # step alone never records a time
            sat = py.saturated
            linear += int((~sat).sum())
            supply += int((sat & (np.abs(v_py) == vs)).sum())
            current += int((sat & (np.abs(v_py) < vs)).sum())
    finally:
        c.close()
    # The sequence went through the linear range and both clamps.
    assert linear > 20 and supply > 20, (linear, supply, current)
    if math.isfinite(gains.current_limit):
        assert current > 20, (linear, supply, current)
    else:
        assert current == 0
    if gains.integral_time > 0.0:
        assert np.any(sp["xi"] != 0.0)  # the integrator took part


@pytest.mark.parametrize("integral", list(INTEGRAL))
def test_servo_step_propagates_nan_as_servo_controller(integral):
    """A NaN measurement (a diverged simulation) goes through the lead state, the
    clamps (Python's min/max and conditional expression) and the integrator as in
    Python, until a reset clears it."""
    gains = ServoGains.from_params(default_params().servo, rate_hz=RATE_HZ,
                                   friction_source="measured", **INTEGRAL[integral])
    py = ServoController(gains, 3)
    c = cservo.CompiledServo(py)
    rng = np.random.default_rng(3)
    try:
        for k in range(60):
            if k == 40:
                py.reset()
                c.reset()
            ref, rate_ref, acc, load = rng.normal(0.0, 0.01, (4, 3))
            meas, omega = rng.normal(0.0, 0.01, 3), rng.normal(0.0, 1.0, 3)
            if k == 10:
                meas[1] = math.nan
            if k == 20:
                omega[2] = math.nan
            if k == 25:
                load[0] = math.nan
            v_py = py.step(ref, rate_ref, meas, omega, theta_ref_accel=acc,
                           load_torque=load)
            v_c, nsat = c.step(ref, rate_ref, meas, omega, acc, load)
            assert same(v_c, v_py), (k, v_c, v_py)
            assert nsat == int(py.saturated.sum()), k
            sc, sp = c.state(), _python_state(py)
            for name in ("lead", "xi", "iff", "voltage"):
                assert same(sc[name], sp[name]), (k, name)
            assert (sc["saturated"] == sp["saturated"]).all(), k
            assert np.isnan(v_c).any() == (10 <= k < 40), k
    finally:
        c.close()


def test_due_rule_matches_wrist_servo():
    """auv_servo_due against WristServo.apply on physics steps of a third of the
    control period with jitter, times going back (a reset simulator), repeated
    times, the boundary dt - 1e-9, a NaN and an infinite time, and a reset."""
    p = default_params()
    gains = ServoGains.from_params(p.servo, rate_hz=RATE_HZ)
    dt = gains.dt
    rng = np.random.default_rng(5)
    sim = SimpleNamespace(
        params=p, model=SimpleNamespace(actuator_ctrladr=np.arange(3)),
        wrist_motor_ids=np.arange(3), data=SimpleNamespace(time=0.0, ctrl=np.zeros(3)),
        wrist_angles=np.zeros(3), wrist_rates=np.zeros(3))
    ws = WristServo(sim, gains)
    calls = []
    step = ws.controller.step
    ws.controller.step = lambda *a, **kw: calls.append(1) or step(*a, **kw)
    c = cservo.CompiledServo(ws.controller)

    times = list(np.cumsum(np.full(60, dt / 3) + rng.normal(0.0, 1e-7, 60)))
    times += [0.01, 0.01, 0.01 + dt - 2e-9, 0.01 + dt - 5e-10, 0.005]  # back in time
    times += [0.005 + dt - 1e-9, 0.005 + dt - 1e-9 + dt - 1e-9 * 0.5, 3.0, 2.9999999]
    # the boundary exactly (last = 0, t - last = dt - 1e-9: due), then within a period
    times += [0.0, dt - 1e-9, 1.5 * dt]
    times += [math.nan, 1.0, math.inf, math.inf, 1.0, 1.0 + dt]
    times += list(1.0 + dt + np.cumsum(rng.uniform(0.0, 2.0 * dt, 40)))
    due_count = 0
    try:
        for k, t in enumerate(times):
            if k == len(times) - 20:
                ws.reset()
                c.reset()
                assert c.state()["last"] == math.inf
            sim.data.time = t
            sim.wrist_angles = rng.normal(0.0, 0.01, 3)
            sim.wrist_rates = rng.normal(0.0, 0.1, 3)
            theta_ref, rate_ref = rng.normal(0.0, 0.01, 3), rng.normal(0.0, 0.1, 3)
            before = len(calls)
            ws.apply(theta_ref, rate_ref)
            due_py = len(calls) > before
            due_c = c.due(t)
            assert due_c == due_py, (k, t)
            if due_c:
                due_count += 1
                v, _ = c.step(theta_ref, rate_ref, sim.wrist_angles, sim.wrist_rates)
                assert (bits(v) == bits(sim.data.ctrl)).all(), k
            last = c.state()["last"]
            assert last == ws._last or (math.isnan(last) and math.isnan(ws._last)), k
    finally:
        c.close()
    assert 30 < due_count < len(times) - 30  # both outcomes occurred, many times


@pytest.mark.parametrize("bandwidth_hz,amplifier", [
    (20.0, None), (1.0, None), (50.0, (12.0, 3.0)), (5.0, (30.0, math.inf))])
def test_joint_pd_is_bit_identical_to_joint_pd_apply(bandwidth_hz, amplifier):
    p = default_params()
    sim = SimpleNamespace(
        params=p, model=SimpleNamespace(actuator_ctrladr=np.arange(3)),
        wrist_motor_ids=np.arange(3), data=SimpleNamespace(ctrl=np.zeros(3)),
        wrist_angles=np.zeros(3), wrist_rates=np.zeros(3))
    pd = JointPD(sim, bandwidth_hz, amplifier)
    cfg = cservo.joint_pd_config(pd)
    rng = np.random.default_rng(int(bandwidth_hz * 10))
    clip_i = clip_v = free = 0
    for k in range(3000):
        scale = 10.0 ** rng.uniform(-5.0, 0.5)
        theta = rng.uniform(-1.0, 1.0, 3)
        theta_ref = theta + rng.normal(0.0, scale, 3)
        rate = rng.normal(0.0, 10.0 ** rng.uniform(-4.0, 1.3), 3)
        rate_ref = rate + rng.normal(0.0, scale, 3)
        if k % 100 == 7:  # a NaN in one input (a diverged state): NaN voltages
            (theta, theta_ref, rate, rate_ref)[k // 100 % 4][k % 3] = math.nan
        sim.wrist_angles, sim.wrist_rates = theta, rate
        pd.apply(theta_ref, rate_ref)
        v = cservo.joint_pd(cfg, theta_ref, rate_ref, theta, rate)
        assert same(v, sim.data.ctrl), (k, v, sim.data.ctrl)
        assert np.isnan(v).any() == (k % 100 == 7), k
        tau = pd.kp * (theta_ref - theta) + pd.kd * (rate_ref - rate)
        i_clipped = np.abs(tau * pd._amps_per_nm) > pd.current_limit
        v_clipped = np.abs(v) == pd.supply_voltage
        clip_i += int((i_clipped & ~v_clipped).sum())
        clip_v += int(v_clipped.sum())
        free += int((~i_clipped & ~v_clipped).sum())
    assert free > 100 and clip_v > 100, (free, clip_i, clip_v)
    if math.isfinite(pd.current_limit):
        assert clip_i > 100, (free, clip_i, clip_v)


def test_servo_new_refuses_a_wrong_configuration_and_close_is_idempotent():
    lib = cservo._library()
    cfg = cservo.servo_config(ServoController(
        ServoGains.from_params(default_params().servo, rate_hz=RATE_HZ), 3))
    assert cfg.size == cservo.SERVO_NCFG
    assert not lib.auv_servo_new(cfg.ctypes.data, cservo.SERVO_NCFG - 1)
    assert not lib.auv_servo_new(None, cservo.SERVO_NCFG)
    ptr = lib.auv_servo_new(cfg.ctypes.data, cservo.SERVO_NCFG)
    assert ptr
    state = (ctypes.c_double * cservo.SERVO_NSTATE)()
    lib.auv_servo_state(ptr, state)
    assert list(state[:15]) == [0.0] * 15 and state[15] == math.inf  # starts reset
    lib.auv_servo_free(ptr)
    with pytest.raises(ValueError, match="3 axes"):
        cservo.servo_config(ServoController(
            ServoGains.from_params(default_params().servo), 2))
    c = cservo.CompiledServo(ServoController(
        ServoGains.from_params(default_params().servo), 3))
    c.close()
    c.close()
    with pytest.raises(ValueError, match="closed"):
        c.due(0.0)
