"""The compiled closed loop (auv_mj/control/_c/loop.c) against the Python loop.

The Python ``_Loop`` (auv_mj/run/loop.py) is the reference. Every bundled scenario and
a few variants that take the branches the bundled ones do not (the ideal drive, the
paper's spin mode, a command fast enough for the time-scaling governor, a trim with a
duct spin) run both ways from the same initial state, and every logged column must be
the same to the bit (NaN where the other is NaN). That is achievable, and so required:
both paths step the same compiled plant, and the C controllers repeat the Python
arithmetic operation for operation (the reference forms its few 3-vector and 3x3
products, and the B-series' four-quadrant series, in scalar arithmetic rather than
through numpy's BLAS, whose rounding the C code could not repeat). The issue's bound,
1e-9 relative, would hide a wrong branch taken late in a run; a failure reports the
largest relative difference and its column.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from auv_mj.plant import native
from auv_mj.run.loader import bundled_scenarios, load_scenario
from auv_mj.run.loop import build_simulator, simulate

try:
    native.library()
except native.NativeUnavailable as exc:  # pragma: no cover - no compiler here
    pytest.skip(f"native library unavailable: {exc}", allow_module_level=True)



def _compare(sc):
    ref = simulate(sc, compiled=False)
    fast = simulate(sc, compiled=True)
    assert ref.columns == fast.columns
    a, b = np.asarray(ref.data), np.asarray(fast.data)
    assert a.shape == b.shape and a.shape[0] > 1
    worst, where = 0.0, None
    for j, name in enumerate(ref.columns):
        x, y = a[:, j], b[:, j]
        both_nan = np.isnan(x) & np.isnan(y)
        assert np.array_equal(np.isnan(x), np.isnan(y)), name
        scale = max(1.0, float(np.nanmax(np.abs(x))) if not both_nan.all() else 1.0)
        err = float(np.nanmax(np.abs(x - y))) / scale if not both_nan.all() else 0.0
        if err > worst:
            worst, where = err, name
    assert np.array_equal(a, b, equal_nan=True), (
        f"{sc.name}: column {where} differs by {worst:.3g} (relative)")
    assert fast.control_ticks == ref.control_ticks
    assert fast.saturated_ticks == ref.saturated_ticks
    assert fast.stopped_at_s == ref.stopped_at_s
    if ref.mission_log is not None:  # the guidance's own log, period by period
        logged = fast.mission_log.arrays()
        for key, value in ref.mission_log.arrays().items():
            assert np.array_equal(value, logged[key], equal_nan=True), key
    return ref, fast, worst


@pytest.mark.parametrize("path", bundled_scenarios(), ids=lambda p: p.stem)
def test_bundled_scenarios_agree(path: Path):
    # 1.2 s: past the ramps of the timed missions and into several guidance periods
    sc = load_scenario(path, duration=1.2, rerun=False, report=False)
    sim = build_simulator(sc)
    try:
        from auv_mj.run.compiled.loop import supported

        assert supported(sim, sc) is None  # every bundled scenario takes the compiled path
    finally:
        sim.close()
    _compare(sc)


_SMOKE = (Path(__file__).resolve().parents[1] / "scenarios" / "smoke.toml").read_text()


def _variant(tmp_path: Path, name: str, extra: str, mission: str | None = None):
    text = _SMOKE.replace('name = "smoke"', f'name = "{name}"')
    if mission is not None:  # the smoke test's command and expectations replaced
        head, _, _ = text.partition("[[mission.command]]")
        text = head + mission
    text += "\n" + extra
    path = tmp_path / f"{name}.toml"
    path.write_text(text)
    return load_scenario(path, duration=1.5, rerun=False, report=False)


def test_ideal_drive_agrees(tmp_path):
    _compare(_variant(tmp_path, "ideal", '[controller]\nkind = "ideal"\n'))


def test_paper_spin_mode_agrees(tmp_path):
    _compare(_variant(tmp_path, "paper", '[controller]\nspin_mode = "paper"\n'))


def test_governed_command_agrees(tmp_path):
    # a 2 Hz, 35 deg coning: more than the joints can follow, so the governor slows
    # the mission (checked: the logged lag grows)
    mission = """[[mission.command]]
t = 0.0
ramp_s = 0.2
screw_rpm = 600.0
delta_r_deg = { amplitude = 35.0, frequency_hz = 2.0 }
delta_d_deg = { amplitude = 35.0, frequency_hz = 2.0, phase_deg = 90.0 }
"""
    ref, fast, _ = _compare(_variant(tmp_path, "governed", "", mission))
    lag = np.asarray(ref.data)[:, ref.columns.index("mission_lag_s")]
    assert lag.max() > 1e-3


def test_trim_with_spin_agrees(tmp_path):
    mission = """[[mission.command]]
t = 0.0
ramp_s = 0.3
screw_rpm = 1000.0
duct_spin_rpm = 20.0
delta_d_deg = 10.0
"""
    ref, fast, _ = _compare(_variant(tmp_path, "trimmed", "[controller]\ntrim = true\n", mission))
    spin = np.asarray(ref.data)[:, ref.columns.index("trim_spin_rpm")]
    assert np.abs(spin).max() > 0.0


def test_required_compiled_loop_refuses_python_hooks(monkeypatch):
    sc = load_scenario(bundled_scenarios()[0], duration=0.05, rerun=False, report=False)
    monkeypatch.setenv(native.ENV_DISABLE, "1")
    with pytest.raises(native.NativeUnavailable, match="compiled loop"):
        simulate(sc, compiled=True)
    assert math.isfinite(simulate(sc).loop_wall_s)  # auto: falls back to Python


def test_tilt_limit_and_dexterity_guard_agree(tmp_path):
    # a 50 deg coning beyond the 44 deg cone, with a condition bound that binds inside it
    mission = """[[mission.command]]
t = 0.0
ramp_s = 0.5
screw_rpm = 600.0
delta_r_deg = { amplitude = 50.0, frequency_hz = 0.5 }
delta_d_deg = { amplitude = 50.0, frequency_hz = 0.5, phase_deg = 90.0 }
"""
    ref, _, _ = _compare(_variant(tmp_path, "cone", "[controller]\nmax_condition = 3.0\n",
                                  mission))
    data = np.asarray(ref.data)
    assert data[:, ref.columns.index("tilt_limited")].max() == 1.0
    assert data[:, ref.columns.index("dexterity_limited")].max() == 1.0


@pytest.mark.parametrize("name", ["smoke", "straight_1000rpm_trim", "survey_still"])
def test_fast_fidelity_agrees(tmp_path, name):
    # the fast model (docs/fidelity-fast.md): the motor's speed is its moment row
    # times qvel, read the same way in C
    text = (Path(__file__).resolve().parents[1] / "scenarios" / f"{name}.toml").read_text()
    text = text.replace("seed = 0\n", 'seed = 0\nfidelity = "fast"\n', 1)
    assert 'fidelity = "fast"' in text
    path = tmp_path / f"{name}.toml"
    path.write_text(text)
    ref, _, _ = _compare(load_scenario(path, duration=1.2, rerun=False, report=False))
    sim = build_simulator(load_scenario(path, duration=0.1, rerun=False, report=False))
    try:
        assert sim.fidelity == "fast"
    finally:
        sim.close()


@pytest.mark.parametrize("on", [True, False])
@pytest.mark.parametrize("name", ["straight_1000rpm", "survey_still", "paper_mission_free"])
def test_appendage_buoyancy_agrees(tmp_path, name, on):
    # the load feed-forward with the appendages' buoyancy (docs/fidelity.md 7; on by
    # default) and without it, to the bit; and it holds the duct: in the open-loop
    # straight run the wrist is held at home, where the weights-only feed-forward left
    # the buoyant duct 0.55 deg off (0.0002 deg either way now)
    text = (Path(__file__).resolve().parents[1] / "scenarios" / f"{name}.toml").read_text()
    text += f'\n[vehicle.overrides]\n"hydro.appendage_buoyancy" = {str(on).lower()}\n'
    path = tmp_path / f"{name}.toml"
    path.write_text(text)
    sc = load_scenario(path, duration=1.2, rerun=False, report=False)
    assert sc.params.hydro.appendage_buoyancy is on
    ref, _, _ = _compare(sc)
    if name == "straight_1000rpm":
        err = np.asarray(ref.data)[:, ref.columns.index("thrust_error_deg")]
        assert err.max() < 0.01


def test_compiled_runs_log_through_the_compiled_row(monkeypatch):
    # the comparisons above hold the C row (auv_mj/control/_c/row.c) to the Python
    # sampler only if the compiled run logs through it: every row, none in Python
    from auv_mj.run.compiled.loop import CompiledRow
    from auv_mj.run.telemetry import _Sampler

    calls = {"c": 0, "py": 0}
    read, row = CompiledRow.read, _Sampler.row

    def counted_read(self):
        calls["c"] += 1
        return read(self)

    monkeypatch.setattr(CompiledRow, "read", counted_read)
    sc = load_scenario(bundled_scenarios()[0], duration=0.1, rerun=False, report=False)
    fast = simulate(sc, compiled=True)
    assert calls["c"] == fast.samples > 1

    def counted_row(self, loop):  # a replaced row is what the run logs (in Python)
        calls["py"] += 1
        return row(self, loop)

    monkeypatch.setattr(_Sampler, "row", counted_row)
    again = simulate(sc, compiled=True)
    assert calls["py"] == again.samples and calls["c"] == fast.samples
    assert np.array_equal(np.asarray(again.data), np.asarray(fast.data), equal_nan=True)
