"""The command channels' C twin (auv_mj/control/_c/channels.c, glue
auv_mj/run/compiled/channels.py) against the Python reference
(auv_mj/control/commands.py MissionExecutor, auv_mj/control/guidance/channels.py
GuidedChannels).

Every comparison is exact (==, and the same sign of zero): the C code performs the
same IEEE operations in the same order and calls the same libm sin and cos.
"""

from __future__ import annotations

import math
import random
from types import SimpleNamespace

import numpy as np
import pytest

from auv_mj.control.commands import CHANNELS, Command, MissionExecutor, Sine
from auv_mj.control.guidance.channels import GuidedChannels
from auv_mj.control.guidance.types import Measurement
from auv_mj.plant import native
from auv_mj.run.loader import bundled_scenarios, load_scenario

_REASON = native.unavailable_reason()
if _REASON is not None:
    pytest.skip(f"native library unavailable: {_REASON}", allow_module_level=True)

from auv_mj.run.compiled.channels import (
    CompiledGuidedChannels,
    CompiledTimedChannels,
    channel_segments,
    push_guided_ramp,
)


def same(a: float, b: float) -> bool:
    """Bit-identical floats (distinguishes -0.0 from 0.0; nan equals nan)."""
    return np.float64(a).tobytes() == np.float64(b).tobytes()


def assert_same_values(py: MissionExecutor, c: CompiledTimedChannels, times) -> int:
    n = 0
    for t in times:
        for k, name in enumerate(CHANNELS):
            want = py.value(name, t)
            got = c.value(name, t)
            assert same(got, want), (name, t, got, want)
            assert same(c.value(k, t), want)
            n += 1
    return n


def special_times(commands) -> list[float]:
    """Row starts and ramp ends, one ulp either side, and a few negative times."""
    out = [-1e9, -10.0, -1.0, -1e-12, -0.0, 0.0, 5e-324]
    for cmd in commands:
        for edge in (float(cmd.t), float(cmd.t) + float(cmd.ramp_s),
                     float(cmd.t) + 0.5 * float(cmd.ramp_s)):
            out += [edge, math.nextafter(edge, -math.inf), math.nextafter(edge, math.inf)]
    return out


def grid(duration: float, n: int = 4000) -> list[float]:
    """A dense grid from -1 s past the end, plus the control ticks k * 1 ms of the
    first seconds (the loop's own times)."""
    h = (duration + 3.0) / n
    ticks = [k * 0.001 for k in range(int(min(duration, 3.0) / 0.001) + 1)]
    return [-1.0 + k * h for k in range(n + 1)] + ticks


def spin_sequences(end: float, seed: int) -> list[list[float]]:
    """Irregular time sequences: random increments (some zero, some tiny), the loop's
    1 ms ticks, and one that starts negative and steps back now and then."""
    rng = random.Random(seed)
    seqs = [[k * 0.001 for k in range(int(min(end, 4.0) / 0.001) + 1)]]
    t, s = 0.0, []
    while t < end:
        r = rng.random()
        t += 0.0 if r < 0.05 else 1e-9 if r < 0.1 else rng.uniform(0.0, 0.05)
        s.append(t)
    seqs.append(s)
    t, s = -0.5, []
    while t < end:
        t += rng.uniform(-0.01, 0.2)
        s.append(t)
    seqs.append(s)
    return seqs


def assert_same_spin(commands, seqs) -> None:
    for seq in seqs:
        py = MissionExecutor(commands)
        with CompiledTimedChannels(MissionExecutor(commands)) as c:
            for t in seq:
                want = py.advance_spin(t)
                got = c.advance_spin(t)
                assert same(got, want), (t, got, want)


# ---------------------------------------------------------------------------------
# Timed missions
# ---------------------------------------------------------------------------------
SCENARIOS = bundled_scenarios()


def test_bundled_scenarios_found():
    assert len(SCENARIOS) >= 10
    assert any(load_scenario(p).guided is not None for p in SCENARIOS)
    assert any(load_scenario(p).mission for p in SCENARIOS)


@pytest.mark.parametrize("path", SCENARIOS, ids=lambda p: p.stem)
def test_bundled_scenario_values_and_spin(path):
    s = load_scenario(path)
    commands = s.mission  # () for a guided scenario: every channel 0
    py = MissionExecutor(commands)
    c = CompiledTimedChannels(py)
    assert channel_segments(py).shape == (sum(len(cmd.channels()) for cmd in commands), 8)
    times = special_times(commands) + grid(s.duration_s)
    assert assert_same_values(py, c, times) == 4 * len(times)
    c.close()
    assert_same_spin(commands, spin_sequences(min(s.duration_s, 12.0), seed=len(path.stem)))


HAND_MADE = {
    # three overlapping raised-cosine ramps on one channel, a sine among them
    "overlapping_ramps": (
        Command(t=0.0, ramp_s=2.0, delta_r_deg=10.0),
        Command(t=1.0, ramp_s=3.0, delta_r_deg=Sine(5.0, 0.7, phase_deg=33.0, offset=-2.0)),
        Command(t=1.5, ramp_s=0.5, delta_r_deg=-5.0, delta_d_deg=4.0),
        Command(t=1.75, ramp_s=4.0, delta_r_deg=7.5, screw_rpm=800.0),
    ),
    # sines with phase and offset on every channel, including duct spin (the spin
    # integral); screw and tilt ramp into sines. Phases 250.2 and -176.4 deg: there
    # x / 180 * pi and x * (pi / 180) give different sines, so the C code's radians
    # conversion is pinned to CPython's (math.radians is x * (pi / 180))
    "sines": (
        Command(t=0.0, duct_spin_rpm=Sine(30.0, 0.25, phase_deg=250.2, offset=12.5)),
        Command(t=0.5, ramp_s=1.3, delta_d_deg=Sine(3.0, 2.0, phase_deg=90.0, offset=1.0),
                screw_rpm=Sine(100.0, 0.1, phase_deg=-176.4, offset=900.0)),
        Command(t=3.0, ramp_s=2.0, duct_spin_rpm=Sine(-45.0, 1.1, phase_deg=359.9)),
        Command(t=6.0, delta_r_deg=Sine(1e-3, 13.0, phase_deg=1e-7, offset=0.1)),
    ),
    # delta_d and screw never set (0 throughout); a channel set only late
    "never_set": (
        Command(t=2.0, ramp_s=1.0, delta_r_deg=3),  # an int value, as a hand-made row may
        Command(t=4.5, duct_spin_rpm=-60.0),
    ),
    # rows at equal times: the last one wins (bisect_right), ramping from the one before
    "equal_times": (
        Command(t=1.0, delta_d_deg=5.0, duct_spin_rpm=20.0),
        Command(t=1.0, ramp_s=1.0, delta_d_deg=7.0),
        Command(t=1.0, ramp_s=0.25, delta_d_deg=-2.0, duct_spin_rpm=-10.0),
        Command(t=2.0, delta_d_deg=1.0),
        Command(t=2.0, ramp_s=2.0, delta_d_deg=Sine(2.0, 0.5, phase_deg=45.0)),
    ),
    # ramps shorter than an ulp of t, a ramp starting before 0, a very long one
    "odd_ramps": (
        Command(t=-1.0, ramp_s=3.0, screw_rpm=500.0),
        Command(t=1.0, ramp_s=1e-300, screw_rpm=-400.0, delta_r_deg=-1.0),
        Command(t=3.0, ramp_s=1e6, screw_rpm=1000.0, duct_spin_rpm=100.0),
        Command(t=4.0, ramp_s=0.0, delta_r_deg=2.0),
    ),
    # out of order (the loader refuses it; MissionExecutor takes it): the C bisection
    # probes as Python's, so it agrees here too
    "unsorted": (
        Command(t=3.0, delta_r_deg=1.0),
        Command(t=1.0, ramp_s=1.0, delta_r_deg=2.0),
        Command(t=2.0, ramp_s=0.5, delta_r_deg=-3.0, duct_spin_rpm=50.0),
    ),
}


@pytest.mark.parametrize("name", sorted(HAND_MADE))
def test_hand_made_values_and_spin(name):
    commands = HAND_MADE[name]
    py = MissionExecutor(commands)
    with CompiledTimedChannels(py) as c:
        assert_same_values(py, c, special_times(commands) + grid(8.0, n=5000))
    assert_same_spin(commands, spin_sequences(9.0, seed=7))


def test_hand_made_cases_exercise_what_they_claim():
    """The cases above do reach blends, sines and zeros (else the tests prove little)."""
    py = MissionExecutor(HAND_MADE["overlapping_ramps"])
    t = 1.8  # inside all four ramps
    blended = py.value("delta_r_deg", t)
    assert blended not in (10.0, -5.0, 7.5)
    assert py.value("delta_d_deg", -1.0) == 0.0
    never = MissionExecutor(HAND_MADE["never_set"])
    assert all(never.value(ch, 5.0) == 0.0 for ch in ("delta_d_deg", "screw_rpm"))
    eq = MissionExecutor(HAND_MADE["equal_times"])
    # at t = 1.0 both ramps of the rows at t = 1 are at ease(0) = 0: the first row's
    assert eq.value("delta_d_deg", 1.0) == 5.0
    assert eq.value("delta_d_deg", 1.1) not in (5.0, 7.0, -2.0)  # both ramping


def test_radians_is_a_multiplication_by_pi_over_180():
    """The C code takes math.radians(x) as x * (pi / 180) (CPython's degToRad)."""
    rng = random.Random(3)
    xs = [33.0, 250.2, -176.4, 90.0, 180.0, 359.9, 1e-7, 45.0, *(rng.uniform(-720, 720)
                                                        for _ in range(10000))]
    assert all(math.radians(x) == x * (math.pi / 180.0) for x in xs)


def test_segments_layout():
    cmds = (Command(t=0.5, ramp_s=0.25, screw_rpm=700.0,
                    delta_r_deg=Sine(2.0, 0.5, phase_deg=10.0, offset=-1.0)),
            Command(t=1.0, delta_r_deg=4.0))
    segs = channel_segments(MissionExecutor(cmds))
    assert segs.dtype == np.float64 and segs.flags.c_contiguous
    assert segs.tolist() == [
        [0.0, 0.5, 0.25, 1.0, 2.0, 0.5, 10.0, -1.0],
        [0.0, 1.0, 0.0, 0.0, 4.0, 0.0, 0.0, 0.0],
        [3.0, 0.5, 0.25, 0.0, 700.0, 0.0, 0.0, 0.0],
    ]
    assert channel_segments(MissionExecutor(())).shape == (0, 8)


def test_bad_input_refused_and_close():
    from auv_mj.run.compiled.channels import _library

    lib = _library()
    for row in ([4.0, 0, 0, 0, 1, 0, 0, 0], [-1.0, 0, 0, 0, 1, 0, 0, 0],
                [0.5, 0, 0, 0, 1, 0, 0, 0], [math.nan, 0, 0, 0, 1, 0, 0, 0],
                [0.0, 0, 0, 2.0, 1, 0, 0, 0]):
        a = np.array([row], dtype=np.float64)
        assert not lib.auv_channels_timed(a.ctypes.data, 1), row
    assert not lib.auv_channels_timed(None, 1)
    assert not lib.auv_channels_timed(None, -1)
    empty = lib.auv_channels_timed(None, 0)
    assert empty and lib.auv_channels_value(empty, 2, 1.0) == 0.0
    assert math.isnan(lib.auv_channels_value(empty, 4, 1.0))
    assert math.isnan(lib.auv_channels_value(empty, -1, 1.0))
    lib.auv_channels_free(empty)
    lib.auv_channels_free(None)
    for period in (0.0, -1.0, math.nan):
        with pytest.raises(ValueError):
            CompiledGuidedChannels(period)
    c = CompiledTimedChannels(MissionExecutor(HAND_MADE["sines"]))
    c.close()
    c.close()
    with pytest.raises(ValueError):
        c.value(0, 1.0)
    with pytest.raises((IndexError, ValueError)):
        CompiledTimedChannels(MissionExecutor(())).value(4, 0.0)


# ---------------------------------------------------------------------------------
# Guided missions: the ramps GuidedChannels.update sets, driven by a fake guidance
# ---------------------------------------------------------------------------------
class FakeGuidance:
    """Stands in for Guidance: update(m, dt) returns a ControlCommand-like object with
    pseudo-random thrust angles (rad), screw and duct spin (rpm)."""

    def __init__(self, seed: int):
        self.rng = random.Random(seed)
        self.calls: list[tuple[float, float]] = []

    def update(self, m, dt):
        self.calls.append((m.t, dt))
        r = self.rng
        return SimpleNamespace(delta_r=r.uniform(-0.4, 0.4), delta_d=r.uniform(-0.3, 0.3),
                               screw_rpm=r.uniform(0.0, 1200.0),
                               duct_spin_rpm=r.choice([0.0, -0.0, r.uniform(-90, 90)]))


def _measurement(t: float) -> Measurement:
    return Measurement(t=t, x=0.0, y=0.0, depth=1.0, roll=0.0, pitch=0.0, heading=0.0,
                       p=0.0, q=0.0, r=0.0, u=1.0)


@pytest.mark.parametrize(("period", "start", "seed"),
                         [(0.05, 0.0, 1), (0.1, 0.37, 2), (0.02, 1.0, 3)])
def test_guided_ramps(period, start, seed):
    fake = FakeGuidance(seed)
    py = GuidedChannels(fake, period)
    c = CompiledGuidedChannels(period)
    dt = 0.001
    updates = 0
    # Before any update: every channel 0, k = 1; the spin integral runs on zeros.
    for t in (-1.0, 0.0, 0.25 * start, start):
        for name in CHANNELS:
            assert same(c.value(name, t), py.value(name, t))
    for k in range(round(start / dt) + round(8 * period / dt) + 50):
        t = k * dt
        if t >= start and py.due(t):
            py.update(_measurement(t))
            push_guided_ramp(py, c)
            updates += 1
            # inside, at the ends of and past the ramp, and before its start
            probes = [t - period, t, math.nextafter(t, math.inf), t + 0.3 * period,
                      t + period, math.nextafter(t + period, -math.inf), t + 3 * period]
            for tp in probes:
                for j, name in enumerate(CHANNELS):
                    assert same(c.value(j, tp), py.value(name, tp)), (name, tp)
        for name in CHANNELS:
            assert same(c.value(name, t), py.value(name, t)), (name, t)
        tm = t + 0.5 * dt  # the loop integrates the spin to mid-period times too
        assert same(c.advance_spin(tm), py.advance_spin(tm)), t
    assert updates >= 5 and len(fake.calls) == updates
    assert c.ramps == updates
    c.close()


def test_guided_set_ramp_direct():
    """set_ramp as GuidedChannels.update sets _from, _to, _t; `first` starts the spin."""
    c = CompiledGuidedChannels(0.5)
    c.set_ramp(2.0, [1.0, 2.0, 60.0, 4.0], [3.0, 2.0, 0.0, -4.0], first=True)
    assert c.value("delta_r_deg", 1.0) == 1.0  # before the ramp: k clipped to 0
    assert c.value("delta_r_deg", 2.25) == 1.0 + 0.5 * (3.0 - 1.0)
    assert c.value("screw_rpm", 9.0) == -4.0
    # spin integrated from t = 2 (first), not from 0: 60 rpm ramping to 0 over 0.5 s
    spin = c.advance_spin(2.5)
    assert spin == 30.0 * (2.0 * math.pi / 60.0) * 0.5
