"""Guidance and control of the free vehicle (issue 6, part 1: :mod:`auv_mj.control.guidance`).

Pure-logic checks of the LOS geometry, waypoint switching, lawnmower generator,
allocation and metrics; then the thrust-angle signs on the simulator, and closed loops
on the free vehicle: the wrist is held at the inverse kinematics of the commanded
(delta_r, delta_d) by the stand-in joint PD (:func:`auv_mj.control.guidance.fly`).

The physics runs at a 4 ms step: at 2 ms the depth and heading step responses differ by
at most 0.02 s (``benchmarks/guidance_steps.py --timestep 0.002``).
"""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest
import reference_physics as ref
from scipy.optimize import brentq

from auv_mj.base import frames
from auv_mj.base.frames import wrap
from auv_mj.base.params import default_params, with_overrides
from auv_mj.base.units import RPM
from auv_mj.control import guidance as G
from auv_mj.control.drive import JointPD
from auv_mj.kinematics.wrist import SphericalWrist
from auv_mj.model import names as N
from auv_mj.model.geometry import VehicleGeometry
from auv_mj.physics.forces import PlantCoefficients
from auv_mj.physics.water import Current, Environment
from auv_mj.run.flight import SimProbe, fly


def _default_coefficients() -> PlantCoefficients:
    """The default vehicle's force-model coefficients."""
    p = default_params()
    return PlantCoefficients.from_params(p, VehicleGeometry.from_params(p))

TIMESTEP = 0.004
MAX_TILT = math.radians(44.0)


@pytest.fixture(scope="module")
def table():
    return G.SpeedTable.self_propulsion(_default_coefficients(), default_params())


def _vehicle(speed: float, table: G.SpeedTable, *, heading: float = 0.0,
             current=(0.0, 0.0, 0.0)):
    """A free vehicle at 5 m depth moving at ``speed`` along ``heading`` with the screw
    at its self-propulsion speed."""
    from auv_mj.plant.simulator import Simulator

    p = with_overrides(default_params(), {"simulation.timestep": TIMESTEP})
    env = Environment(current=Current(velocity=tuple(current)))
    sim = Simulator(p, environment=env)
    m, d = sim.model, sim.data
    jid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, N.HULL_FREE)
    q, v = m.jnt_qposadr[jid], m.jnt_dofadr[jid]
    d.qpos[q + 3: q + 7] = [math.cos(heading / 2), 0.0, 0.0, math.sin(heading / 2)]
    d.qvel[v: v + 3] = [speed * math.cos(heading), speed * math.sin(heading), 0.0]
    rpm = table.rpm(speed)
    d.qvel[sim._vadr[N.SHAFT_JOINT]] = rpm * RPM
    d.ctrl[sim.screw_motor_id] = rpm * RPM
    mujoco.mj_forward(m, d)
    return sim


def _hold(sim, delta_r: float, delta_d: float, duration: float, ease: float = 0.5):
    """Hold fixed thrust angles (eased in) for ``duration`` s; the measurements."""
    pd = JointPD(sim)
    probe = SimProbe(sim)
    prev = sim.wrist_angles
    out = []
    t0 = sim.time
    while sim.time < t0 + duration - 1e-9:
        k = min(1.0, (sim.time - t0) / ease)
        th = sim.wrist.ik(frames.orientation(k * delta_r, k * delta_d, 0.0), prev=prev)
        pd.apply(th, (th - prev) / sim.timestep)
        prev = th
        sim.step()
        out.append(probe.measure())
    return out


# --------------------------------------------------------------------------------------
# LOS geometry and switching
# --------------------------------------------------------------------------------------
def test_cross_track_sign_and_value_on_a_known_segment():
    xe, ye, pi_p = G.segment_errors(0.0, 0.0, 10.0, 0.0, 3.0, 2.0)
    assert (xe, ye, pi_p) == pytest.approx((3.0, 2.0, 0.0))  # left of the track: +
    assert G.segment_errors(0.0, 0.0, 10.0, 0.0, 3.0, -2.0)[1] == pytest.approx(-2.0)
    # A diagonal segment: (0, 2) is sqrt(2) along and sqrt(2) to the left.
    xe, ye, pi_p = G.segment_errors(0.0, 0.0, 10.0, 10.0, 0.0, 2.0)
    assert (xe, ye, pi_p) == pytest.approx((math.sqrt(2), math.sqrt(2), math.pi / 4))
    # Heading west, a point north of the track is on its right.
    assert G.segment_errors(10.0, 0.0, 0.0, 0.0, 5.0, 1.0)[1] == pytest.approx(-1.0)


def test_los_course_steers_back_to_the_track():
    los = G.LineOfSight([G.Waypoint(0, 0, 5), G.Waypoint(100, 0, 5)],
                        G.LOSParams(lookahead=4.0))
    on = los.update(10.0, 0.0)
    assert on.course == pytest.approx(0.0) and on.cross_track == pytest.approx(0.0)
    left = los.update(10.0, 4.0)  # 4 m left: steer right by atan(4/4) = 45 deg
    assert left.cross_track == pytest.approx(4.0)
    assert left.course == pytest.approx(-math.pi / 4)
    right = los.update(10.0, -2.0)
    assert right.course == pytest.approx(math.atan(2.0 / 4.0))


def test_los_course_rate_feedforward():
    los = G.LineOfSight([G.Waypoint(0, 0, 5), G.Waypoint(100, 0, 5)],
                        G.LOSParams(lookahead=4.0))
    # Drifting left at 0.1 m/s from the track: the course turns right at 0.1/4 rad/s.
    st = los.update(10.0, 0.0, vx=1.0, vy=0.1)
    assert st.course_rate == pytest.approx(-0.1 / 4.0)


def test_waypoint_switching_by_acceptance_radius_and_by_passing():
    wps = [G.Waypoint(0, 0, 5), G.Waypoint(20, 0, 5), G.Waypoint(20, 20, 5)]
    los = G.LineOfSight(wps, G.LOSParams(acceptance_radius=2.0))
    assert los.update(10.0, 0.0).segment == 0
    assert los.update(18.5, 0.5).segment == 1  # within 2 m of (20, 0)
    los.reset()
    st = los.update(21.0, -5.0)  # outside the circle but past the segment's end
    assert st.segment == 1 and not st.done
    no_pass = G.LineOfSight(
        wps, G.LOSParams(acceptance_radius=2.0, switch_on_pass=False))
    assert no_pass.update(21.0, -5.0).segment == 0
    # The last waypoint: done, and the law keeps the last segment.
    st = los.update(20.0, 19.5)
    assert st.done and st.segment == 1
    assert los.update(20.0, 25.0).course == pytest.approx(math.pi / 2)


def test_depth_is_interpolated_along_the_segment_and_clamped():
    los = G.LineOfSight([G.Waypoint(0, 0, 2.0), G.Waypoint(40, 0, 6.0)],
                        G.LOSParams(acceptance_radius=0.0, switch_on_pass=False))
    assert los.update(-5.0, 0.0).depth == pytest.approx(2.0)
    assert los.update(10.0, 3.0).depth == pytest.approx(3.0)
    assert los.update(30.0, 0.0).depth == pytest.approx(5.0)
    assert los.update(50.0, 0.0).depth == pytest.approx(6.0)


def test_integral_los_builds_up_against_a_steady_offset():
    los = G.LineOfSight([G.Waypoint(0, 0, 5), G.Waypoint(1000, 0, 5)],
                        G.LOSParams(lookahead=5.0, integral_gain=0.5))
    first = los.update(10.0, 1.0, dt=0.1)
    for _ in range(200):
        st = los.update(10.0, 1.0, dt=0.1)
    assert st.integral > 0.0
    assert st.course < first.course < 0.0  # steers harder to the right
    los.reset()
    assert los.integral == 0.0


def test_equal_consecutive_waypoints_are_dropped():
    los = G.LineOfSight([(0, 0, 5), (0, 0, 5), (10, 0, 5)])
    assert los.segments == 1
    with pytest.raises(ValueError):
        G.LineOfSight([(0, 0, 5), (0, 0, 6)])


# --------------------------------------------------------------------------------------
# Mission generators
# --------------------------------------------------------------------------------------
def test_lawnmower_shape_and_spacing():
    wps = G.lawnmower((5.0, -3.0), width=20.0, length=60.0, spacing=10.0, depth=4.0)
    assert len(wps) == 6  # 3 lines: start, end, cross leg end, ...
    xy = np.array([(w.x, w.y) for w in wps])
    assert xy.tolist() == [[5, -3], [65, -3], [65, 7], [5, 7], [5, 17], [65, 17]]
    assert all(w.depth == 4.0 for w in wps)
    assert [w.survey for w in wps[1:]] == [True, False, True, False, True]
    # A rotated pattern keeps its lengths and spacing; lines stack to the left.
    h = math.radians(30.0)
    r = G.lawnmower((0.0, 0.0), 15.0, 40.0, 10.0, 5.0, heading=h)
    p = np.array([(w.x, w.y) for w in r])
    assert len(r) == 6  # ceil(15 / 10) + 1 = 3 lines, the last at 15 m
    assert np.linalg.norm(p[1] - p[0]) == pytest.approx(40.0)
    assert np.linalg.norm(p[2] - p[1]) == pytest.approx(10.0)
    assert np.linalg.norm(p[4] - p[3]) == pytest.approx(5.0)
    left = np.array([-math.sin(h), math.cos(h)])
    assert (p[2] - p[1]) @ left == pytest.approx(10.0)


def test_lawnmower_turns_are_arcs_outside_the_area():
    R = 4.0
    wps = G.lawnmower((0.0, 0.0), 10.0, 50.0, 10.0, 5.0, turn_radius=R, turn_points=3)
    # start, line end, 3 arc points, the end of a 2 m straight, 3 arc points, line end
    assert len(wps) == 10
    turn = wps[2:-1]
    centres = [np.array([50.0, R])] * 3 + [None] + [np.array([50.0, 10.0 - R])] * 3
    for w, c in zip(turn, centres):
        assert not w.survey
        assert w.x >= 50.0 - 1e-9  # beyond the line's end
        if c is not None:
            assert math.hypot(w.x - c[0], w.y - c[1]) == pytest.approx(R)
            assert w.curvature == pytest.approx(1.0 / R)  # a left turn
    assert (wps[-1].x, wps[-1].y, wps[-1].survey) == (pytest.approx(0.0), 10.0, True)
    # The second turn (end of an odd line) goes right.
    more = G.lawnmower((0.0, 0.0), 20.0, 50.0, 10.0, 5.0, turn_radius=5.0)
    assert min(w.curvature for w in more) == pytest.approx(-0.2)
    assert min(w.x for w in more) == pytest.approx(-5.0)


def test_step_generators():
    m = G.depth_steps([5.0, 7.0, 5.0], 20.0, heading=0.3, speed=1.2)
    def at(t):
        return m.reference(G.Measurement(t, 0, 0, 5, 0, 0, 0, 0, 0, 0, 1), 0.02)
    assert at(0.0).depth == 5.0 and at(19.9).depth == 5.0 and at(20.0).depth == 7.0
    assert at(45.0).depth == 5.0 and at(45.0).heading == pytest.approx(0.3)
    assert at(45.0).speed == 1.2 and not at(59.0).done and at(60.0).done
    h = G.heading_steps([0.0, math.radians(30.0)], 15.0, depth=6.0)
    r = h.reference(G.Measurement(16.0, 0, 0, 5, 0, 0, 0, 0, 0, 0, 1), 0.02)
    assert r.heading == pytest.approx(math.radians(30.0)) and r.depth == 6.0


def test_station_keeping_points_into_the_current():
    sk = G.StationKeeping(0.0, 0.0, 5.0)
    # On the point, drifting north at 0.3 m/s with no way on: nose south, 0.3 m/s.
    m = G.Measurement(0.0, 0.0, 0.0, 5.0, 0, 0, 0.0, 0, 0, 0, 0.0, vx=0.0, vy=0.3,
                      rel_vx=0.0, rel_vy=0.0)
    r = sk.reference(m, 0.02)
    assert r.heading == pytest.approx(-math.pi / 2)
    assert r.speed == pytest.approx(0.3)
    # Still water, on the point: the screw stops.
    sk.reset()
    r = sk.reference(G.Measurement(0.0, 0.3, 0.0, 5.0, 0, 0, 1.0, 0, 0, 0, 0.0), 0.02)
    assert r.speed == 0.0 and r.heading == pytest.approx(1.0) and r.done


# --------------------------------------------------------------------------------------
# Autopilots and allocation
# --------------------------------------------------------------------------------------
def test_autopilot_signs():
    g = G.AutopilotGains()
    hp = G.HeadingAutopilot(g)
    # Heading above the set-point: turn right, i.e. delta_r > 0.
    assert hp.update(0.0, 0.1, 0.0, 0.02) > 0.0
    assert hp.update(0.0, 0.0, 0.1, 0.02) > 0.0  # turning left: damp it
    assert hp.update(0.0, -0.1, 0.0, 0.02) < 0.0
    # Wrapping: 179 deg wanted, -179 deg held: 2 deg to the right, not 358 to the left.
    assert 0.0 < hp.update(math.radians(179), math.radians(-179), 0.0, 0.02) < 0.2
    dp = G.DepthAutopilot(g)
    dd = dp.update(7.0, 5.0, 0.0, 0.0, 0.0, 0.02, speed=1.0)  # go deeper
    assert dp.pitch_d < 0.0 and dd > 0.0  # nose down: thrust towards hull +z
    assert dp.pitch_d == pytest.approx(-math.radians(g.max_pitch_deg))
    # Slowly, the direct push of the tilted thrust wins: tilt the other way.
    assert dp.update(7.0, 5.0, 0.0, 0.0, 0.0, 0.02, speed=0.1) < 0.0


def test_turn_rate_clip():
    g = G.AutopilotGains(heading_kp=3.0, heading_kd=3.0, max_turn_rate_deg_s=10.0,
                         heading_ff=0.0)
    hp = G.HeadingAutopilot(g)
    big = hp.update(0.0, math.radians(90.0), 0.0, 0.02)
    assert big == pytest.approx(3.0 * math.radians(10.0))  # asks for a 10 deg/s turn
    # Turning at that rate already: no more demand.
    turning = hp.update(0.0, math.radians(90.0), -math.radians(10.0), 0.02)
    assert turning == pytest.approx(0.0)


@pytest.mark.parametrize("dr_deg, dd_deg", [(60, 0), (30, 40), (-50, 35), (-10, -80),
                                             (-218, 0), (0, 300)])
def test_cone_limit_keeps_the_direction_and_respects_the_cone(dr_deg, dd_deg):
    dr, dd = math.radians(dr_deg), math.radians(dd_deg)
    r, d, lim = G.cone_limit(dr, dd, MAX_TILT)
    assert lim
    assert G.thrust_tilt(r, d) == pytest.approx(MAX_TILT, abs=1e-9)
    assert math.atan2(d, r) == pytest.approx(math.atan2(dd, dr), abs=1e-12)
    # The wrist accepts it as it is.
    wr = SphericalWrist(math.radians(45.0), math.radians(90.0))
    _, saturated = wr.saturate(frames.orientation(r, d, 0.0))
    assert not saturated


def test_cone_limit_leaves_reachable_demands_alone():
    assert G.cone_limit(0.3, -0.2, MAX_TILT) == (0.3, -0.2, False)
    assert G.thrust_tilt(0.3, 0.0) == pytest.approx(0.3)
    expected = math.acos(math.cos(0.3) * math.cos(0.4))
    assert G.thrust_tilt(0.3, -0.4) == pytest.approx(expected)


def test_allocator_rate_limit_and_saturation_flag():
    al = G.ThrustAllocator(MAX_TILT, max_rate_deg_s=30.0, roll_compensation=False)
    a = al.allocate(math.radians(20.0), math.radians(-10.0), 0.02)
    step = math.hypot(a.delta_r, a.delta_d)
    assert step == pytest.approx(math.radians(30.0) * 0.02)
    assert a.rate_limited and a.saturated and not a.cone_limited
    assert math.atan2(a.delta_d, a.delta_r) == pytest.approx(math.atan2(-10.0, 20.0))
    for _ in range(200):
        a = al.allocate(math.radians(20.0), math.radians(-10.0), 0.02)
    target = (math.radians(20.0), math.radians(-10.0))
    assert (a.delta_r, a.delta_d) == pytest.approx(target)
    assert not a.saturated
    big = al.allocate(math.radians(80.0), 0.0, 10.0)
    assert big.cone_limited and big.delta_r == pytest.approx(MAX_TILT)


def test_allocator_roll_compensation():
    al = G.ThrustAllocator(MAX_TILT, max_rate_deg_s=math.inf)
    # Rolled 90 deg starboard down: hull +y points up and hull +z to starboard. A pan
    # towards the level frame's left is then a tilt towards hull -z, and a tilt
    # towards up a pan towards hull +y.
    a = al.allocate(0.1, 0.0, 0.02, roll=math.pi / 2)
    assert (a.delta_r, a.delta_d) == pytest.approx((0.0, -0.1), abs=1e-12)
    a = al.allocate(0.0, 0.1, 0.02, roll=math.pi / 2)
    assert (a.delta_r, a.delta_d) == pytest.approx((0.1, 0.0), abs=1e-12)


def test_speed_table_matches_the_straight_run(table):
    """Each node of the table is the screw speed of the self-propulsion balance
    (1 - t) T = drag at its speed, solved independently by reference_physics (the
    table bisects to 2^-80, the reference uses brentq: 1e-9). At the free-running speed
    for 1000 rpm (the same balance solved for u; tests/test_straight_run.py: the free
    run settles within 1 % of it) the table returns 1000 rpm to within its linear
    interpolation's chord error, max|rpm''(u)| h^2 / 8 on the interval around it
    (rpm'' by central differences of the reference at its ends and middle, 10 % added
    for that sampling)."""
    p = default_params()
    for u, rpm in zip(table.speeds[1:], table.rpms[1:]):
        assert rpm == pytest.approx(ref.self_propulsion_rpm(p, u), rel=1e-9)
    u_free = ref.self_propulsion_speed(p, 1000.0 / 60.0)
    i = int(np.searchsorted(table.speeds, u_free))
    lo, hi = table.speeds[i - 1], table.speeds[i]
    f = lambda u: ref.self_propulsion_rpm(p, u)
    d2 = max(abs(f(x + 1e-3) - 2 * f(x) + f(x - 1e-3)) / 1e-6
             for x in (lo, 0.5 * (lo + hi), hi))
    assert table.rpm(u_free) == pytest.approx(1000.0, abs=1.1 * d2 * (hi - lo) ** 2 / 8)
    assert np.all(np.diff(table.rpms) > 0.0)
    assert table.rpm(0.0) == 0.0 and table.rpm(-1.0) == 0.0
    assert table.rpm(6.0) == pytest.approx(2.0 * table.rpm(3.0))


def test_speed_controller_feedforward_and_anti_windup():
    g = G.AutopilotGains(speed_kp=100.0, speed_ki=10.0, max_rpm=500.0)
    sc = G.SpeedController(g, G.SpeedTable.linear(350.0))
    assert sc.update(1.0, 1.0, 0.02) == pytest.approx(350.0)
    for _ in range(1000):  # far too slow: the command saturates, the integral stops
        rpm = sc.update(2.0, 0.5, 0.02)
    assert rpm == 500.0 and sc.saturated
    assert sc.integral < 1.0
    assert sc.update(1.0, 1.0, 0.02) < 500.0  # recovers at once


def test_speed_loop_stops_at_the_drives_limit(table):
    """With no ``max_rpm`` of its own the speed loop is bounded by the vehicle's
    ``[drive] max_speed_rpm`` (the table's), and a scenario resolves it from its
    vehicle."""
    import tomllib

    from auv_mj.base import paths
    from auv_mj.run.loader import scenario_from_dict

    limit = default_params().drive.max_speed_rpm
    assert G.AutopilotGains().max_rpm is None and table.max_rpm == limit
    sc = G.SpeedController(G.AutopilotGains(), table)
    assert sc.update(10.0, 0.0, 0.02) == limit and sc.saturated
    assert G.SpeedTable.linear(300.0).max_rpm is None  # no vehicle, no bound
    path = paths.scenarios_dir() / "depth_step.toml"
    data = tomllib.loads(path.read_text())
    data["vehicle"] = {"overrides": {"drive.max_speed_rpm": 1200.0}}
    assert scenario_from_dict(data, path).guidance.autopilot["max_rpm"] == 1200.0


def test_step_response_figures():
    t = np.linspace(0.0, 30.0, 3001)
    wn, z = 1.0, 0.5
    wd = wn * math.sqrt(1 - z * z)
    c = z / math.sqrt(1 - z * z)
    y = 1 - np.exp(-z * wn * t) * (np.cos(wd * t) + c * np.sin(wd * t))
    sr = G.step_response(t + 2.0, 3.0 + 2.0 * y, t_step=2.0, y0=3.0, y1=5.0)
    assert sr.overshoot == pytest.approx(100 * math.exp(-math.pi * c), abs=0.05)
    # The exact figures of the analytic response, by brentq: the 10 % and 90 % times
    # on the first rise (before the peak at pi / wd), and the last time |y - 1| = 5 %
    # (the last crossing on a fine grid, refined). step_response takes the first
    # sample at or past each, so the sampled figures lag them by less than a sample:
    # up to dt either way for the rise (a difference of two), (0, dt] for settling.
    def resp(x):
        return 1 - math.exp(-z * wn * x) * (math.cos(wd * x) + c * math.sin(wd * x))

    peak = math.pi / wd
    t10, t90 = (brentq(lambda x, lv=lv: resp(x) - lv, 0.0, peak) for lv in (0.1, 0.9))
    fine = np.linspace(0.0, 30.0, 300001)
    yf = 1 - np.exp(-z * wn * fine) * (np.cos(wd * fine) + c * np.sin(wd * fine))
    out = np.flatnonzero(np.abs(yf - 1) > 0.05)[-1]
    t_s = brentq(lambda x: abs(resp(x) - 1) - 0.05, fine[out], fine[out + 1])
    dt = t[1] - t[0]
    assert sr.rise_time == pytest.approx(t90 - t10, abs=dt + 1e-9)  # 10-90 %, zeta 0.5
    assert t_s - 1e-9 <= sr.settling_time <= t_s + dt + 1e-9  # 5 % band
    assert sr.final_error == pytest.approx(0.0, abs=1e-3)


def test_step_metrics_take_the_worst_step_and_fail_an_unfinished_one():
    """Two first-order steps, time constants 1 s and 2 s (10-90 % rise tau ln 9,
    5 % settling tau ln 20, no overshoot), then one that cannot finish. Sampled at
    dt = 0.01 s: the figures lag the exact ones by less than a sample (rise: a
    difference of two first samples, so 2 dt)."""
    t = np.arange(0.0, 60.0, 0.01)
    ref = np.where(t < 10, 0.0, np.where(t < 30, 2.0, -1.0))
    y = np.zeros_like(t)
    a, b = (t >= 10) & (t < 30), t >= 30
    y[a] = 2.0 * (1 - np.exp(-(t[a] - 10.0) / 1.0))
    y[b] = y[a][-1] + (-1.0 - y[a][-1]) * (1 - np.exp(-(t[b] - 30.0) / 2.0))
    st = G.step_metrics(t, ref, y, min_step=0.1)
    assert st["count"] == 2
    assert st["rise_max_s"] == pytest.approx(2.0 * math.log(9.0), abs=0.02)
    assert st["settling_max_s"] == pytest.approx(2.0 * math.log(20.0), abs=0.02)
    assert st["overshoot_max_pct"] == pytest.approx(0.0, abs=1e-9)
    short = t < 31.0  # the second step has 1 s of its 6 s: neither rise nor settling
    st = G.step_metrics(t[short], ref[short], y[short], min_step=0.1)
    assert math.isnan(st["rise_max_s"]) and math.isnan(st["settling_max_s"])
    assert math.isnan(G.step_metrics(t, np.zeros_like(t), y, min_step=0.1)["rise_max_s"])


def test_energy():
    t = np.array([0.0, 1.0, 2.0, 3.0])
    assert G.energy(t, [10.0, 10.0, 10.0, 10.0]) == pytest.approx(30.0)
    assert G.energy(t, [0.0, 10.0, -10.0, 0.0]) == pytest.approx(10.0)
    assert G.energy(t, [0.0, 10.0, -10.0, 0.0], regenerative=True) == pytest.approx(0.0)


def test_mission_log_summary():
    log = G.MissionLog()
    ref = G.Reference(heading=0.0, depth=5.0, speed=1.0, cross_track=0.3, segment=0,
                      survey=True)
    ref2 = G.Reference(heading=0.0, depth=5.0, speed=1.0, cross_track=-1.0, segment=1,
                       survey=False, done=True)
    for k, r in enumerate((ref, ref, ref2)):
        m = G.Measurement(float(k), 0, 0, 5.1, 0, 0, math.radians(2.0), 0, 0, 0, 1.0)
        c = G.ControlCommand(0.1, 0.0, 350.0, 0.0, k == 2, k == 2, False, False, 0.0, r)
        log.record(m, c)
    s = log.summary()
    assert s["cross_track_max_m"] == pytest.approx(1.0)
    assert s["line_cross_track_rms_m"] == pytest.approx(0.3)
    assert s["cross_track_rms_m"] == pytest.approx(math.sqrt((0.09 * 2 + 1) / 3))
    assert s["depth_error_rms_m"] == pytest.approx(0.1)
    assert s["heading_error_rms_deg"] == pytest.approx(2.0)
    assert s["time_to_complete_s"] == 2.0
    assert s["saturated_pct"] == pytest.approx(100 / 3)
    assert s["max_tilt_deg"] == pytest.approx(math.degrees(0.1))


def test_guidance_command_is_inside_the_cone(table):
    mis = G.StepMission(0.0, 5.0, 1.0)
    g = G.Guidance(mis, G.ThrustAllocator(MAX_TILT), speed_table=table, duct_spin_rpm=12.0)
    m = G.Measurement(0.0, 0, 0, 20.0, 0, 0.5, 3.0, 0, 0, 0, 0.2)
    for _ in range(300):
        c = g.update(m, 0.02)
        assert G.thrust_tilt(c.delta_r, c.delta_d) <= MAX_TILT + 1e-12
    assert c.cone_limited and c.duct_spin_rpm == 12.0 and c.screw_rpm > 0.0


def test_guided_channels_ramp_between_updates(table):
    from auv_mj.control.commands import CommandChannels

    assert issubclass(G.GuidedChannels, CommandChannels)  # the runner's channels
    mis = G.StepMission(0.0, 5.0, 1.0, heading_steps=[(0.05, 0.3)])
    g = G.Guidance(mis, G.ThrustAllocator(MAX_TILT, max_rate_deg_s=math.inf),
                   speed_table=table, duct_spin_rpm=30.0)
    ch = G.GuidedChannels(g, 0.02)

    def meas(t):
        return G.Measurement(t, 0, 0, 5.0, 0, 0, 0.0, 0, 0, 0, 1.0)

    assert ch.due(0.0)
    c0 = ch.update(meas(0.0))
    # the first: no ramp; at the commanded 1 m/s the feed-forward alone
    assert ch.value("screw_rpm", 0.0) == pytest.approx(table.rpm(1.0))
    assert ch.value("delta_r_deg", 0.01) == pytest.approx(math.degrees(c0.delta_r))
    assert not ch.due(0.01) and ch.due(0.02)
    for t in (0.02, 0.04, 0.06):
        ch.update(meas(t))
    # The heading step at 0.05 s is commanded at 0.06 s and ramped in over 20 ms.
    dr = math.degrees(ch.last.delta_r)
    assert dr < 0.0  # 0.3 rad wanted, 0 held: turn left
    assert ch.value("delta_r_deg", 0.06) == pytest.approx(0.0, abs=1e-9)
    assert ch.value("delta_r_deg", 0.07) == pytest.approx(0.5 * dr)
    assert ch.value("delta_r_deg", 0.09) == pytest.approx(dr)
    # The spin angle integrates the passed-through duct spin.
    assert ch.advance_spin(0.08) == pytest.approx(30.0 * RPM * 0.08)


# --------------------------------------------------------------------------------------
# On the simulator
# --------------------------------------------------------------------------------------
def test_thrust_angle_signs_on_the_simulator(table):
    """delta_d > 0 pitches the nose down and descends; delta_r > 0 turns right."""
    five = math.radians(5.0)
    sim = _vehicle(1.0, table)
    try:
        ms = _hold(sim, 0.0, five, 3.0)
    finally:
        sim.close()
    q = np.array([m.q for m in ms[-250:]])
    print(f"\ndelta_d +5 deg: q {q.mean():+.4f} rad/s, pitch"
          f" {math.degrees(ms[-1].pitch):+.2f} deg, depth change"
          f" {ms[-1].depth - 5.0:+.3f} m after 3 s")
    assert q.mean() > 0.01  # about +y (FLU): nose down
    assert ms[-1].pitch < -math.radians(2.0)
    assert ms[-1].depth_rate > 0.0 and ms[-1].depth > 5.0
    assert abs(ms[-1].heading) < math.radians(0.5)

    sim = _vehicle(1.0, table)
    try:
        ms = _hold(sim, five, 0.0, 3.0)
    finally:
        sim.close()
    r = np.array([m.r for m in ms[-250:]])
    print(f"delta_r +5 deg: r {r.mean():+.4f} rad/s, heading "
          f"{math.degrees(ms[-1].heading):+.2f} deg after 3 s")
    assert r.mean() < -0.01  # about -z: to the right
    assert ms[-1].heading < -math.radians(2.0)
    assert abs(ms[-1].pitch) < math.radians(0.5)


def test_the_depth_effect_of_the_tilt_reverses_at_low_speed(table):
    """A steady delta_d > 0 descends at 0.6 m/s (through the pitch) but climbs at
    0.2 m/s (the direct push of the thrust at the stern): the depth autopilot's
    low-speed blend."""
    rates = {}
    for u in (0.2, 0.6):
        sim = _vehicle(u, table)
        try:
            ms = _hold(sim, 0.0, math.radians(20.0), 15.0, ease=1.0)
        finally:
            sim.close()
        rates[u] = float(np.mean([m.depth_rate for m in ms[-500:]]))
    print(f"\ndelta_d +20 deg: depth rate {rates[0.6]:+.4f} m/s at 0.6 m/s,"
          f" {rates[0.2]:+.4f} m/s at 0.2 m/s")
    assert rates[0.6] > 0.03
    assert rates[0.2] < -0.005


def _step(table, mission, duration):
    sim = _vehicle(1.0, table)
    try:
        g = G.Guidance(mission, G.ThrustAllocator.for_wrist(sim.wrist),
                       G.AutopilotGains(), table)
        log = fly(sim, g, duration)
    finally:
        sim.close()
    return log


def test_depth_step_of_2_m_is_stable(table):
    log = _step(table, G.StepMission(0.0, 5.0, 1.0, depth_steps=[(1.0, 7.0)]), 25.0)
    a = log.arrays()
    sr = G.step_response(a["t"], a["depth"], t_step=1.0, y0=5.0, y1=7.0)
    s = log.summary()
    print(f"\ndepth step 5 -> 7 m at 1 m/s: rise {sr.rise_time:.2f} s, overshoot"
          f" {sr.overshoot:.1f} %, settling (5 %) {sr.settling_time:.2f} s, final error"
          f" {sr.final_error * 100:.1f} cm, min pitch"
          f" {math.degrees(a['pitch'].min()):.1f} deg, saturated"
          f" {s['saturated_pct']:.1f} %")
    assert sr.rise_time < 12.0
    assert sr.overshoot < 10.0
    assert sr.settling_time < 18.0
    assert abs(sr.final_error) < 0.05
    assert np.abs(np.degrees(a["heading"])).max() < 1.0
    assert abs(a["speed_d"][-1] - a["u"][-1]) < 0.05


def test_heading_step_of_30_deg_is_stable(table):
    psi = math.radians(30.0)
    log = _step(table, G.StepMission(0.0, 5.0, 1.0, heading_steps=[(1.0, psi)]), 15.0)
    a = log.arrays()
    sr = G.step_response(a["t"], np.degrees(a["heading"]), t_step=1.0, y0=0.0, y1=30.0)
    s = log.summary()
    print(f"\nheading step 0 -> 30 deg at 1 m/s: rise {sr.rise_time:.2f} s, overshoot"
          f" {sr.overshoot:.1f} %, settling (5 %) {sr.settling_time:.2f} s, final error"
          f" {sr.final_error:.2f} deg, max tilt {s['max_tilt_deg']:.1f} deg, depth"
          f" change {np.abs(a['depth'] - 5.0).max() * 100:.1f} cm")
    assert sr.rise_time < 6.0
    assert sr.overshoot < 10.0
    assert sr.settling_time < 9.0
    assert abs(sr.final_error) < 0.5
    assert np.abs(a["depth"] - 5.0).max() < 0.05


def test_straight_segment_is_followed(table):
    """Start 3 m left of a 40 m line and converge onto it."""
    wps = [G.Waypoint(0.0, -3.0, 5.0), G.Waypoint(45.0, -3.0, 5.0)]
    sim = _vehicle(1.0, table)
    try:
        g = G.Guidance(G.WaypointMission(wps), G.ThrustAllocator.for_wrist(sim.wrist),
                       G.AutopilotGains(), table)
        log = fly(sim, g, 60.0, stop_when_done=True)
    finally:
        sim.close()
    a = log.arrays()
    late = a["t"] > 20.0
    s = log.summary(after_s=20.0)
    print(f"\nline from 3 m off: |xte| {abs(a['cross_track'][0]):.1f} m at start, after"
          f" 20 s RMS {s['cross_track_rms_m'] * 100:.1f} cm, max"
          f" {s['cross_track_max_m'] * 100:.1f} cm; depth RMS"
          f" {s['depth_error_rms_m'] * 100:.1f} cm; done at"
          f" {s['time_to_complete_s']:.1f} s")
    assert a["cross_track"][0] == pytest.approx(3.0, abs=1e-6)
    assert np.abs(a["cross_track"]).max() < 3.5  # no overshoot to the other side...
    assert a["cross_track"].min() > -0.5
    assert s["cross_track_max_m"] < 0.2
    assert s["depth_error_rms_m"] < 0.05
    assert late.sum() > 0 and a["done"][-1] == 1.0


# --------------------------------------------------------------------------------------
# Long runs
# --------------------------------------------------------------------------------------
SURVEY = dict(origin=(0.0, 0.0), width=20.0, length=60.0, spacing=10.0, depth=5.0,
              heading=0.0, turn_radius=5.0)


@pytest.mark.slow
@pytest.mark.parametrize("current", [0.0, 0.3])
def test_lawnmower_survey_at_1_m_s(table, current):
    wps = G.lawnmower(**SURVEY)
    sim = _vehicle(1.0, table, current=(0.0, current, 0.0))
    try:
        g = G.Guidance(G.WaypointMission(wps), G.ThrustAllocator.for_wrist(sim.wrist),
                       G.AutopilotGains(), table)
        log = fly(sim, g, 400.0, stop_when_done=True)
    finally:
        sim.close()
    s = log.summary()
    print(f"\nsurvey 3 x 60 m lines, 10 m spacing, 5 m turns, 1 m/s, cross current"
          f" {current} m/s:")
    for k, v in s.items():
        print(f"  {k} = {v:.3f}")
    assert math.isfinite(s["time_to_complete_s"])  # completes
    assert s["cross_track_rms_m"] < 0.5
    assert s["depth_error_rms_m"] < 0.2
    if current == 0.0:
        assert s["cross_track_max_m"] < 1.0


@pytest.mark.slow
def test_heading_step_with_the_paper_servo(table):
    """The same 30 deg step with the wrist on the paper's servo (S2, 1 kHz) instead of
    the stiff stand-in: the figures hardly change."""
    from auv_mj.control.servo import ServoGains, WristServo
    from auv_mj.plant.simulator import Simulator

    p = with_overrides(default_params(), {"simulation.timestep": 0.001})
    with Simulator(p, environment=Environment()) as sim:
        m, d = sim.model, sim.data
        jid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, N.HULL_FREE)
        d.qvel[m.jnt_dofadr[jid]] = 1.0
        d.qvel[sim._vadr[N.SHAFT_JOINT]] = d.ctrl[sim.screw_motor_id] = (
            table.rpm(1.0) * RPM)
        mujoco.mj_forward(m, d)
        servo = WristServo(sim, ServoGains.from_params(p.servo, rate_hz=1000.0))
        mission = G.StepMission(0.0, 5.0, 1.0, heading_steps=[(1.0, math.radians(30))])
        g = G.Guidance(mission, G.ThrustAllocator.for_wrist(sim.wrist),
                       G.AutopilotGains(), table)
        log = fly(sim, g, 15.0, drive=servo)
    a = log.arrays()
    sr = G.step_response(a["t"], np.degrees(a["heading"]), t_step=1.0, y0=0.0, y1=30.0)
    print(f"\nheading step with the S2 servo: rise {sr.rise_time:.2f} s, overshoot"
          f" {sr.overshoot:.1f} %, settling {sr.settling_time:.2f} s")
    assert sr.rise_time < 6.0 and sr.overshoot < 10.0 and sr.settling_time < 9.0


@pytest.mark.slow
def test_station_keeping_against_a_current(table):
    sim = _vehicle(0.0, table, current=(0.0, 0.3, 0.0))
    try:
        g = G.Guidance(G.StationKeeping(10.0, 0.0, 5.0),
                       G.ThrustAllocator.for_wrist(sim.wrist), G.AutopilotGains(),
                       table)
        log = fly(sim, g, 150.0)
    finally:
        sim.close()
    a = log.arrays()
    late = a["t"] > 60.0
    dist = a["cross_track"][late]
    print(f"\nstation keeping in 0.3 m/s: after 60 s distance mean {dist.mean():.2f} m,"
          f" max {dist.max():.2f} m, heading {math.degrees(a['heading'][-1]):.0f} deg,"
          f" speed {a['u'][-1]:.2f} m/s at {a['screw_rpm'][-1]:.0f} rpm, depth"
          f" error max {np.abs(a['depth'][late] - 5.0).max():.3f} m")
    assert dist.max() < 1.0
    assert abs(wrap(a["heading"][-1] + math.pi / 2)) < math.radians(5.0)
    assert np.abs(a["depth"][late] - 5.0).max() < 0.1


@pytest.mark.parametrize("sgn", [1.0, -1.0])
def test_arc_errors_against_the_circle(sgn):
    """On a quarter circle of radius 5 m (left or right turn, from (0, 0) heading +x):
    the along-track distance is R times the angle turned, the cross-track error
    sgn (R - r) and the path angle the tangent; before the start and beyond the end
    the tangent lines at the ends carry on."""
    R = 5.0
    c = (0.0, sgn * R)  # the centre, on the turning side
    end = (R, sgn * R)  # a quarter turn later
    for turned in (0.1, 0.7, 1.2):
        for r in (4.0, 5.0, 6.5):
            x = c[0] + r * math.sin(turned)
            y = c[1] - sgn * r * math.cos(turned)
            xe, ye, pi_p, L = G.arc_errors(0.0, 0.0, *end, sgn / R, x, y)
            assert L == pytest.approx(0.5 * math.pi * R, rel=1e-12)
            assert xe == pytest.approx(R * turned, rel=1e-12)
            assert ye == pytest.approx(sgn * (R - r), abs=1e-12)
            assert pi_p == pytest.approx(sgn * turned, abs=1e-12)
    # before the start: the line y = 0 heading +x; beyond the end: the line x = R
    xe, ye, pi_p, _ = G.arc_errors(0.0, 0.0, *end, sgn / R, -2.0, 0.3)
    assert (xe, ye, pi_p) == pytest.approx((-2.0, 0.3, 0.0), abs=1e-12)
    xe, ye, pi_p, L = G.arc_errors(0.0, 0.0, *end, sgn / R, R + 0.4, sgn * (R + 3.0))
    assert xe == pytest.approx(L + 3.0, abs=1e-12)
    assert ye == pytest.approx(-0.4 * sgn, abs=1e-12)
    assert pi_p == pytest.approx(sgn * 0.5 * math.pi, abs=1e-12)


def test_following_the_arcs_removes_the_course_steps_of_a_polyline_turn():
    """A lawnmower turn flown point by point along its true circle: with the chords
    the LOS course steps by several degrees at each waypoint switch (the chord's
    angle, 22.5 deg, less what the lookahead smooths), with ``arcs`` it turns with
    the path (no step between 2 cm samples beyond the circle's own turn over 2 cm,
    0.23 deg, plus 5 %), and on the first line both give the same course to the bit."""
    R = 5.0
    wps = G.lawnmower((0.0, 0.0), 10.0, 20.0, 10.0, 5.0, turn_radius=R)
    path = [(x, 0.0) for x in np.arange(10.0, 20.0, 0.02)]
    path += [(20.0 + R * math.sin(t), R - R * math.cos(t))
             for t in np.arange(0.0, math.pi, 0.02 / R)]
    path += [(x, 10.0) for x in np.arange(20.0, 10.0, -0.02)]
    steps, courses = {}, {}
    for arcs in (False, True):
        los = G.LineOfSight(wps, G.LOSParams(arcs=arcs))
        chi = [los.update(x, y).course for x, y in path]
        courses[arcs] = chi
        steps[arcs] = max(abs(wrap(b - a)) for a, b in zip(chi, chi[1:]))
    assert math.degrees(steps[False]) > 5.0
    assert steps[True] < 1.05 * 0.02 / R
    first_line = int(8.0 / 0.02)  # before the first turn's switch
    assert courses[True][:first_line] == courses[False][:first_line]


def test_the_integral_los_carries_on_across_a_turns_arcs_only():
    """With ``arcs`` the ILOS state survives a switch between two arcs of one turn (one
    path, no new error to integrate from zero) and restarts where a line begins; with
    chords it restarts at every waypoint, as before."""
    R = 5.0
    wps = G.lawnmower((0.0, 0.0), 10.0, 20.0, 10.0, 5.0, turn_radius=R)
    for arcs in (True, False):
        los = G.LineOfSight(wps, G.LOSParams(arcs=arcs, integral_gain=0.5))
        kept, lost = [], []
        for t in np.arange(0.0, math.pi, 0.01):  # 0.3 m outside the turn's circle
            x, y = 20.0 + (R + 0.3) * math.sin(t), R - (R + 0.3) * math.cos(t)
            before, seg = los.integral, los.segment
            los.update(x, y, dt=0.05)
            if los.segment != seg and seg >= 1:
                (kept if los.integral != 0.0 and abs(los.integral) >= abs(before) * 0.9
                 else lost).append(los.segment)
        last_arc = len(wps) - 2  # the segment that ends the turn at the next line
        if arcs:
            assert kept and all(k < last_arc for k in kept)
        else:
            assert not kept
    los = G.LineOfSight(wps, G.LOSParams(arcs=True, integral_gain=0.5))
    los.segment, los.integral = 8, 1.0  # the turn's last arc, then the next line
    los.update(20.0 - 0.5, 10.3, dt=0.05)
    assert los.segment == 9 and abs(los.integral) < 0.1  # restarted on the line
