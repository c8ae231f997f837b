"""The wrist servo's static-load feed-forward (the paper's S_m compensation,
``_Loop._load_torque``) with the appendages' buoyancy (``[hydro] appendage_buoyancy``,
docs/fidelity.md section 7).

With the plant's buoyancy on, the wrist, duct and drive bodies carry the buoyancy of
what they displace (1.34 L, 13.4 N: the duct is buoyant); a feed-forward that models
their weights alone leaves the held duct to sag (0.37 deg at 30 deg of tilt, 0.55 deg
at home in the open-loop straight run). Each test here fails on that feed-forward.
"""

from __future__ import annotations

import copy
import math
import types
from pathlib import Path

import mujoco
import numpy as np
import pytest

from auv_mj.kinematics import wrist as wk
from auv_mj.model import names as N
from auv_mj.run.loader import scenario_from_dict
from auv_mj.run.loop import _Loop, build_simulator, simulate

# Restoring forces only: weight and buoyancy, no flow (a clamped hull in still water).
_STILL = {"added_mass": False, "added_mass_coriolis": False, "drag": False, "lift": False,
          "propeller": False, "duct_torque": False, "duct_forces": False}


def _held(buoyancy: bool, *, tilt_deg: float = 30.0, pan_deg: float = 20.0,
          duration: float = 2.0, restoring: bool = True):
    """The hull clamped, the duct eased (1 s) to a tilt and pan and held there."""
    return scenario_from_dict({
        "schema_version": 1, "name": "held_duct", "description": "held duct",
        "duration_s": duration, "clamped": True,
        "vehicle": {"overrides": {"hydro.appendage_buoyancy": buoyancy}},
        "environment": {"hydrodynamics": True,
                        "switches": {**_STILL, "restoring": restoring}},
        "mission": {"command": [{"t": 0.0, "ramp_s": 1.0, "delta_d_deg": tilt_deg,
                                 "delta_r_deg": pan_deg}]},
        "output": {"log_rate_hz": 100.0, "rerun": False, "report": False},
    }, Path("held_duct.toml"))


def _support(sim, theta: np.ndarray, eps: float = 1e-6) -> np.ndarray:
    """S (nv x 3): the motion of every joint per unit motion of each actuated joint,
    the hull, the drive shaft and the other actuators held (central differences of
    the assembled mechanism, Simulator.set_wrist). Then a load with generalized force
    f (nv) is held by the actuator torques -S^T f (virtual work)."""
    m, d = sim.model, sim.data
    q0 = d.qpos.copy()
    S = np.zeros((m.nv, 3))
    for i in range(3):
        q = []
        for s in (1.0, -1.0):
            d.qpos[:] = q0
            th = theta.copy()
            th[i] += s * eps
            sim.set_wrist(th, guess="current")
            q.append(d.qpos.copy())
        dq = np.zeros(m.nv)
        mujoco.mj_differentiatePos(m, dq, 2.0 * eps, q[1], q[0])
        S[:, i] = dq
    d.qpos[:] = q0
    mujoco.mj_forward(m, d)
    return S


@pytest.mark.parametrize("azimuth, tilt_deg, torsion", [
    (0.0, 30.0, 0.0), (1.1, 30.0, 0.3), (-2.0, 44.0, 2.0), (0.7, 0.0, -1.0)])
def test_the_load_feedforward_holds_the_appendages_buoyancy(azimuth, tilt_deg, torsion):
    """The feed-forward's buoyancy part (the same pose with the plant's buoyancy on
    less with it off: the weights' part is the same) against the torques that hold
    the hook's own buoyancy forces (its qfrc_passive) by virtual work, -S^T f, with S
    from finite differences of the assembled mechanism.

    Bound: the feed-forward takes the distal links as carried by the platform (they
    are shared with the proximal links) and leaves the drive's cross out (its weight
    too: it sits at O); together they displace 2.1 mL of the 1.34 L, 0.16 %, nearer O
    than the duct, so their part of the torque is below that fraction of it. Measured:
    2e-5 of the largest torque. The feed-forward of the weights alone (before) is 0
    here."""
    ff, sims = {}, {}
    R = wk.from_tilt_torsion(azimuth, math.radians(tilt_deg), torsion)
    for on in (False, True):
        sc = _held(on, duration=0.1)
        sim = build_simulator(sc)
        loop = _Loop(sim, sc)
        theta = sim.wrist.ik(R)
        Rp = sim.set_wrist(theta, R=R)
        mujoco.mj_forward(sim.model, sim.data)
        sp = types.SimpleNamespace(theta=theta, R=Rp)  # the set-point = the state
        ff[on] = loop._load_torque(sp, 0.0, 0.0)
        sims[on] = sim
    sim = sims[True]
    try:
        m, d = sim.model, sim.data
        d2 = copy.copy(d)
        d2.qfrc_passive[:] = 0.0
        sim.hydro(m, d2)  # the hook: the hull's buoyancy (clamped: no dof) and the appendages'
        f = d2.qfrc_passive.copy()
        want = -_support(sim, theta).T @ f
        got = ff[True] - ff[False]
        geo = sim.geometry
        approx = sum(v for name, (v, _) in geo.appendages.items()
                     if name in (*N.WRIST_DISTAL, N.CROSS))
        share = approx / sum(v for v, _ in geo.appendages.values())
        assert 0.0 < share < 2e-3
        scale = float(np.abs(want).max())
        assert scale > 0.3  # N m: the duct's 2.5 N net buoyancy 0.17 m from O, and more
        np.testing.assert_allclose(got, want, rtol=0, atol=share * scale)
    finally:
        for s in sims.values():
            s.close()


def _axis(series) -> np.ndarray:
    a = np.array([series[f"thrust_axis_{k}"][-1] for k in "xyz"])
    return a / np.linalg.norm(a)


def test_the_held_duct_does_not_sag_with_appendage_buoyancy():
    """The duct held at 30 deg of tilt and 20 deg of pan by the servo with its load
    feed-forward (no integral action: a load it does not model is a static error):
    with the plant's buoyancy on it comes to rest where it does with it off (where the
    feed-forward models the loads: the weights), within 0.01 deg, and the static
    error of the servo is the same within that.

    The bound: 3 % of the 0.37 deg the weights-only feed-forward leaves here (the
    duct and screw 0.9 N buoyant instead of 7.8 N heavy); the runs differ by 2e-4 deg
    (the bodies the feed-forward takes approximately, 1e-5 N m, are 1e-5 deg of it; the
    rest is the joints' dry friction, which stops them at slightly different points of
    its stick band on the two paths)."""
    runs = {on: simulate(_held(on)).series() for on in (False, True)}
    for s in runs.values():  # settled: the rest position is the static one
        assert abs(s["thrust_error_deg"][-1] - s["thrust_error_deg"][-50]) < 1e-3
    off, on = _axis(runs[False]), _axis(runs[True])
    sag = math.degrees(math.acos(min(1.0, float(off @ on))))
    assert sag < 0.01
    assert abs(runs[True]["thrust_error_deg"][-1] - runs[False]["thrust_error_deg"][-1]) < 0.01
    assert runs[False]["thrust_error_deg"][-1] < 0.1  # the servo's own static error


def test_without_appendage_buoyancy_the_feedforward_has_no_buoyancy_part():
    """Off (or with the restoring switch off, where gravity is off too), the
    feed-forward is the weights' alone: the same code path as before the buoyancy."""
    for on, restoring in ((False, True), (True, False)):
        sc = _held(on, duration=0.1, restoring=restoring)
        sim = build_simulator(sc)
        try:
            loop = _Loop(sim, sc)
            assert loop._buoy == [] and loop._prox_buoy == [None] * 3
            assert bool(sim.hydro.appendages) == on
        finally:
            sim.close()
    sc = _held(True, duration=0.1)
    sim = build_simulator(sc)
    try:
        loop = _Loop(sim, sc)
        names = {sim.model.body(b).name for b, _, _ in loop._buoy}
        assert {N.DUCT, N.SCREW, N.WRIST_PLATFORM, N.YOKE} <= names
        assert N.CROSS not in names  # the drive's cross: not a load of the wrist
        rho = sim.params.water.density
        assert loop._buoy_total == pytest.approx(
            rho * sum(v for b, v, _ in sim.hydro.appendages if sim.model.body(b).name
                      != N.CROSS), rel=1e-12)
    finally:
        sim.close()


# A proximal link never displaces water aft of the stern plane (alpha1 < 90 deg and the
# centre at or ahead of the plane keep it ahead), so the proximal links' part of the
# feed-forward (their buoyancy about the actuator axis, like their weight) is held here
# with a volume the geometry does not give: an injected one.
_FAKE = (0.002, (0.01, 0.06, 0.03))  # m^3, centroid in the link's frame (m)


def test_the_proximal_links_buoyancy_term_is_the_virtual_work_of_its_force():
    sc = _held(True, duration=0.1)
    sim = build_simulator(sc)
    try:
        loop = _Loop(sim, sc)
        R = wk.from_tilt_torsion(0.4, math.radians(25.0), 0.8)
        theta = sim.wrist.ik(R)
        Rp = sim.set_wrist(theta, R=R)
        mujoco.mj_forward(sim.model, sim.data)
        sp = types.SimpleNamespace(theta=theta, R=Rp)
        base = loop._load_torque(sp, 0.0, 0.0)
        rho, g = sim.params.water.density, sim.params.water.gravity
        v, c = _FAKE
        loop._prox_buoy[1] = (rho * v, c)
        got = loop._load_torque(sp, 0.0, 0.0) - base
        m, d = sim.model, sim.data
        b = int(loop._prox[1])
        point = d.xpos[b] + d.xmat[b].reshape(3, 3) @ np.asarray(c)
        f = np.zeros(m.nv)
        mujoco.mj_applyFT(m, d, np.array([0.0, 0.0, rho * g * v]), np.zeros(3), point, b, f)
        want = -_support(sim, theta).T @ f
        assert abs(want[1]) > 1e-3 and np.abs(want[[0, 2]]).max() < 1e-9 * abs(want[1])
        np.testing.assert_allclose(got, want, rtol=0, atol=1e-9 * abs(want[1]))
    finally:
        sim.close()


def test_the_compiled_proximal_links_buoyancy_term_is_the_pythons(monkeypatch):
    """The compiled loop's copy of the same term, to the bit (the injected volume)."""
    from auv_mj.plant import native
    from auv_mj.run import loop as run_loop

    try:
        native.library()
    except native.NativeUnavailable as exc:  # pragma: no cover - no compiler here
        pytest.skip(f"native library unavailable: {exc}")
    init = run_loop._Loop.__init__

    def injected(self, sim, scenario):
        init(self, sim, scenario)
        rho = sim.params.water.density
        self._prox_buoy[0] = (rho * _FAKE[0], _FAKE[1])
        self._prox_buoy[2] = (rho * 0.5 * _FAKE[0], (-0.02, 0.05, 0.01))

    monkeypatch.setattr(run_loop._Loop, "__init__", injected)
    sc = _held(True, tilt_deg=30.0, pan_deg=-15.0, duration=0.6)
    ref, fast = simulate(sc, compiled=False), simulate(sc, compiled=True)
    a, b = np.asarray(ref.data), np.asarray(fast.data)
    assert a.shape == b.shape and a.shape[0] > 10
    assert np.array_equal(a, b, equal_nan=True)
    monkeypatch.setattr(run_loop._Loop, "__init__", init)
    plain = np.asarray(simulate(sc, compiled=True).data)
    assert not np.array_equal(plain, b)  # the injected term did act
