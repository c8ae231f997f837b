"""The scenario's control stack and run: :class:`_Loop` (the control period: command
channels, trim, planner, drive, towing carriage, guidance) and :func:`simulate`, which
steps it in a :class:`auv_mj.run.closed_loop.ClosedLoop`, in Python or compiled
(:mod:`auv_mj.run.compiled.loop`)."""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import replace as _replace

import mujoco
import numpy as np

from auv_mj.base import frames
from auv_mj.base.frames import cross, hull_euler, hull_rotation
from auv_mj.base.units import RPM
from auv_mj.control import guidance as gd
from auv_mj.control.commands import CHANNELS, MissionExecutor
from auv_mj.control.drive import WristDrive
from auv_mj.control.planner import Setpoint, TimeScaling, WristPlanner
from auv_mj.control.sensors import SensorNoise, Sensors
from auv_mj.control.trim import DuctTorqueModel, TrimController, TrimGains
from auv_mj.kinematics.kernels import jacobian_fast
from auv_mj.model import names as N
from auv_mj.physics.forces import PlantCoefficients, duct_fin_torque, ring_wing_force
from auv_mj.physics.water import Environment
from auv_mj.plant import hooks
from auv_mj.plant.friction import StribeckFriction
from auv_mj.plant.native import NativeUnavailable
from auv_mj.plant.simulator import Simulator
from auv_mj.run.closed_loop import ClosedLoop, Task
from auv_mj.run.flight import SimProbe
from auv_mj.run.health import Health
from auv_mj.run.options import DRIVE_GAINS, servo_options
from auv_mj.run.schema import Scenario
from auv_mj.run.telemetry import Simulation, _Sampler

_WRIST_BODY = frames.R_BODY_WRIST.T  # hull^T platform @ this = the platform in the hull frame
_WRIST_BODY_ROWS = _WRIST_BODY.tolist()


def build_guidance(sim: Simulator, scenario: Scenario) -> gd.GuidedChannels:
    """The scenario's guided mission as command channels (:class:`GuidedChannels`)."""
    g = scenario.guided
    if g is None:
        raise ValueError("build_guidance: the scenario has no [mission] type")
    o, ini = g.options, scenario.initial
    spec = scenario.guidance
    rad = math.radians

    def los(speed: float) -> gd.LOSParams:
        return gd.LOSParams(**spec.los, default_speed=speed)

    c = spec.crab
    crab = ({} if not c else
            {"crab": c["mode"], "crab_time_constant": c["time_constant_s"],
             "min_crab_speed": c["min_speed_m_s"], "max_crab_deg": c["max_deg"]})
    if g.type == "waypoints":
        start = gd.Waypoint(ini.x_m, ini.y_m, ini.depth_m, o["speed_m_s"], False)
        pts = [start] + [gd.Waypoint(x, y, z, o["speed_m_s"]) for x, y, z in g.waypoints]
        mission = gd.WaypointMission(pts, los(o["speed_m_s"]), **crab)
    elif g.type == "lawnmower":
        pts = gd.lawnmower(tuple(o["origin_m"]), o["width_m"], o["length_m"], o["spacing_m"],
                           o["depth_m"], rad(o["heading_deg"]), speed=o["speed_m_s"],
                           turn_radius=o["turn_radius_m"], turn_points=o["turn_points"])
        mission = gd.WaypointMission(pts, los(o["speed_m_s"]), **crab)
    elif g.type == "depth_steps":
        mission = gd.depth_steps(o["depths_m"], o["period_s"], heading=rad(o["heading_deg"]),
                                 speed=o["speed_m_s"])
    elif g.type == "heading_steps":
        mission = gd.heading_steps([rad(h) for h in o["headings_deg"]], o["period_s"],
                                   depth=o["depth_m"], speed=o["speed_m_s"])
    else:  # station_keeping
        mission = gd.StationKeeping(o["x_m"], o["y_m"], o["depth_m"])
    guidance = gd.Guidance(mission, gd.ThrustAllocator.for_wrist(sim.wrist),
                           gd.AutopilotGains(**spec.autopilot),
                           gd.SpeedTable.self_propulsion(plant_coefficients(sim), sim.params))
    return gd.GuidedChannels(guidance, 1.0 / scenario.guidance.rate_hz)


def plant_coefficients(sim: Simulator) -> PlantCoefficients:
    """The force model's coefficients of the simulator's vehicle: its hook's when it
    has one, else derived from its parameters and geometry (the controllers' belief)."""
    if sim.hydro is not None:
        return sim.hydro.coefficients
    return PlantCoefficients.from_params(sim.params, sim.geometry)



class DivergenceError(RuntimeError):
    """MuJoCo reported an unstable simulation."""


def build_simulator(scenario: Scenario) -> Simulator:
    """The :class:`Simulator` a scenario asks for, in its initial state.

    The wrist joints get the Stribeck drop of their dry friction
    (:class:`auv_mj.plant.friction.StribeckFriction`) when ``[servo] coulomb_friction`` is below
    ``static_friction``; without it the joints slide at the breakaway level.
    """
    env = scenario.environment
    environment = (
        Environment(switches=env.switches, current=env.current) if env.hydrodynamics else None
    )
    sim = Simulator(scenario.params, clamped=scenario.clamped, environment=environment)
    s = scenario.params.servo
    if s.coulomb_friction < s.static_friction:
        sim.add_hook(StribeckFriction(s, sim.actuated_dof))
    _set_initial_pose(sim, scenario)
    return sim


def _set_initial_pose(sim: Simulator, scenario: Scenario) -> None:
    ini = scenario.initial
    R = hull_rotation(ini.heading_deg, ini.pitch_deg, ini.roll_deg)
    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, R.reshape(-1))
    pos = np.array([ini.x_m, ini.y_m, -ini.depth_m])
    m, d = sim.model, sim.data
    hull = sim.body_ids[N.HULL]
    if scenario.clamped:
        m.body_pos[hull] = pos
        m.body_quat[hull] = quat
    else:
        jid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, N.HULL_FREE)
        adr = int(m.jnt_qposadr[jid])
        d.qpos[adr : adr + 3] = pos
        d.qpos[adr + 3 : adr + 7] = quat
    mujoco.mj_forward(m, d)


class _Loop:
    """The control state: the command in effect, the planner, the drive and the trim."""

    def __init__(self, sim: Simulator, scenario: Scenario):
        ctl = scenario.controller
        self.sim = sim
        self.period = scenario.control_every * scenario.timestep_s
        self.guided: gd.GuidedChannels | None = None
        self.mission_log: gd.MissionLog | None = None
        if scenario.guided is not None:
            self.guided = build_guidance(sim, scenario)
            self.mission_log = gd.MissionLog()
            self.mission = self.guided
        else:
            self.mission = MissionExecutor(scenario.mission)
        self.drive = WristDrive(
            sim, kind=ctl.kind,
            gains={k: g.default for k, g in DRIVE_GAINS.items()} | dict(ctl.gains),
            servo=servo_options(sim.params, ctl.servo), period=self.period)
        s = sim.params.servo
        governor = None
        if ctl.kind == "servo" and scenario.guided is None:
            governor = TimeScaling(**ctl.governor)
        self.planner = WristPlanner(
            sim.wrist, spin_mode=ctl.spin_mode, max_condition=ctl.max_condition,
            step=self.period,
            # what the joints can do: the no-load speed and the current-limited
            # acceleration on the reflected rotor inertia (for rate_limited)
            max_rate=s.supply_voltage / (s.back_emf_constant * s.gear_ratio),
            max_accel=s.current_limit * s.torque_constant / (s.rotor_inertia * s.gear_ratio),
            governor=governor,
        )
        self.coefficients = plant_coefficients(sim)
        self.trim = None
        if ctl.trim:
            gains = TrimGains(**ctl.trim_gains)
            if governor is not None:
                # The trim's spin may not ask more than the governor lets the joints do
                # (at zero tilt every joint turns at the spin rate): a target beyond it
                # would be slowed by the governor while the trim winds up against it.
                top = governor.rate_fraction * self.planner.max_rate / RPM
                if gains.max_spin_rpm > top:
                    gains = _replace(gains, max_spin_rpm=top)
            self.trim = TrimController(self.coefficients, gains, self.period)
            self._max_lead = math.radians(self.trim.gains.max_lead_deg)
        self._hull_id = sim.body_ids[N.HULL]
        self._platform_id = sim.body_ids[N.WRIST_PLATFORM]
        self.duct_model = DuctTorqueModel(self.coefficients)
        sw = sim.environment.switches if sim.environment is not None else None
        self._duct_torque_on = bool(sw and sw.duct_torque and sw.propeller)
        self._duct_forces_on = bool(sw and sw.duct_forces)
        # The static-load feed-forward's bodies (see _load_torque).
        b = sim.body_ids
        group = [N.WRIST_PLATFORM, N.DUCT, N.SCREW, N.YOKE, *N.WRIST_DISTAL,
                 *[x for x in N.WRIST_BEARING if x]]
        self._group = np.array([b[x] for x in group])
        self._group_mass = sim.model.body_mass[self._group].copy()
        self._group_total = float(self._group_mass.sum())
        self._prox = np.array([b[x] for x in N.WRIST_PROXIMAL])
        self._prox_mass = sim.model.body_mass[self._prox].copy()
        self._group_mass_list = self._group_mass.tolist()
        self._prox_mass_list = self._prox_mass.tolist()
        # ... and the buoyancy of what they displace ([hydro] appendage_buoyancy): the
        # mass of water rho V_i at its centroid c_i (body frame), as the hook applies
        # it (HydroHook.appendages; none with the restoring switch off, where gravity
        # is off too). The drive's cross is not a load of the wrist (nor is its weight).
        hook = sim.hydro
        app = hook.appendages if hook is not None and hook.switches.restoring else ()
        rho = float(sim.params.water.density)
        members = set(self._group.tolist())
        self._buoy = [(int(bid), rho * v, c) for bid, v, c in app if bid in members]
        self._buoy_ids = np.array([b for b, _, _ in self._buoy], dtype=int)
        self._buoy_mc = [(bm, c) for _, bm, c in self._buoy]
        total = 0.0
        for _, bm, _ in self._buoy:
            total += bm
        self._buoy_total = total  # kg
        prox = self._prox.tolist()
        self._prox_buoy: list = [None] * len(prox)  # per proximal link: (rho V, centroid)
        for bid, v, c in app:
            if bid in prox:
                self._prox_buoy[prox.index(bid)] = (rho * v, c)
        self._gravity = sim.model.opt.gravity.tolist()
        self._body_wrist = frames.R_BODY_WRIST.tolist()
        sid = mujoco.mjtObj.mjOBJ_SITE
        self._centre = mujoco.mj_name2id(sim.model, sid, N.WRIST_CENTRE)
        self._duct_site = mujoco.mj_name2id(sim.model, sid, N.DUCT_CENTRE)
        self._res = np.zeros(6)
        self._current = (sim.environment.current
                         if sim.environment is not None and sw.current else None)
        self.cmd = {c: 0.0 for c in CHANNELS}
        self.spin = 0.0  # rad, duct spin angle: mission integral + trim integral
        self.trim_angle = 0.0  # rad, the trim's part of it
        self.trim_rate = 0.0  # rad/s, the trim's spin rate at the last update
        self.trim_accel = 0.0  # rad/s^2, its rate of change over the current period
        self.saturated = False
        self.saturated_ticks = 0
        self.ticks = 0
        self._shaft = sim._vadr[N.SHAFT_JOINT]
        # Start assembled at the command for t = 0, so a non-zero first command is not
        # a step for the loops.
        self.cmd = {c: self.mission.value(c, 0.0) for c in CHANNELS}
        Rd = self.planner.desired(*self._angles(0.0, 0.0))
        R0, theta0, *_ = self.planner.limit(Rd, sim.wrist_angles)
        if not np.allclose(R0, np.eye(3), atol=1e-15):
            sim.set_wrist(theta0, R=R0)  # (this zeroes qvel)
        self.planner.reset(theta0)
        _set_initial_velocity(sim, scenario)
        self.setpoint: Setpoint | None = None
        self.R_ref = R0
        self.ref_angles = frames.thrust_angles(R0)
        self.trim_out = None
        self.probe = SimProbe(sim) if self.guided is not None else None
        noise = SensorNoise(**scenario.sensors)
        self.sensors = Sensors(noise, scenario.seed) if noise.any else None
        self.reading = (0.0, 0.0, 0.0)  # what the trim read last (rad, rad/s, m/s)
        self.tow = scenario.tow
        self.tow_force = 0.0  # N, along the hull's heading
        self._tow_integral = 0.0  # m, of the speed error
        if self.tow is not None:
            # surge mass: the whole free tree plus the hull's surge added mass
            self._tow_mass = (float(sim.model.body_subtreemass[self._hull_id])
                              + float(self.coefficients.added_mass[0, 0]))
            self._cob = np.asarray(self.coefficients.cob, dtype=float)

    @property
    def done(self) -> bool:
        """A guided mission is complete (False for timed missions)."""
        g = self.guided
        return g is not None and g.last is not None and bool(g.last.reference.done)

    # -- the command ----------------------------------------------------------------
    def _angles(self, t: float, spin: float) -> tuple[float, float, float]:
        ms = self.mission
        return (math.radians(ms.value("delta_r_deg", t)),
                math.radians(ms.value("delta_d_deg", t)), spin)

    def _command(self, t: float):
        """command(tau) for the planner: the channels at tau (not before 0) and the
        spin angle continued from t by the trapezoid of the spin rate.

        ``t`` and ``tau`` are mission times (the planner's :meth:`mission_time`: real
        time less the governor's lag); the trim's spin rate counts per unit of it, so
        the governor slows the trim's spin with the rest of the command."""
        ms = self.mission
        spin0 = self.spin
        rate0 = ms.value("duct_spin_rpm", t) * RPM
        trim, trim_acc = self.trim_rate, self.trim_accel
        here = self._angles(t, spin0)

        T = self.period

        def command(tau: float) -> tuple[float, float, float]:
            if tau == t:
                return here
            tc = max(tau, 0.0)
            dt = tau - t
            rate1 = ms.value("duct_spin_rpm", tc) * RPM
            if abs(dt) <= T:
                trim_part = trim + 0.5 * trim_acc * dt
            else:  # the governor's look-ahead: the trim's rate of change for one period
                trim_part = trim + trim_acc * math.copysign(T, dt) * (1.0 - 0.5 * T / abs(dt))
            return self._angles(tc, spin0 + dt * (0.5 * (rate0 + rate1) + trim_part))

        return command

    def _preview(self, tau: float) -> tuple[float, float, float]:
        """The governor's look-ahead (:data:`auv_mj.control.planner.Preview`): the thrust
        angles at mission time tau and the spin rate there, the trim's held."""
        tc = max(tau, 0.0)
        dr, dd, _ = self._angles(tc, 0.0)
        return dr, dd, self.mission.value("duct_spin_rpm", tc) * RPM + self.trim_rate

    # -- measurements ---------------------------------------------------------------
    def measure(self) -> tuple[float, float, float, float]:
        """(roll rad, roll rate rad/s, screw speed rev/s, surge through the water m/s)."""
        sim, d = self.sim, self.sim.data
        _, R, v, w = sim.hull_state()
        roll = hull_euler(R)[0]
        p = float(w[0])
        if self._current is not None:
            depth = -float(d.xpos[sim.body_ids[N.HULL]][2])
            v = v - np.asarray(self._current.at(float(d.time), depth))
        u = float(R[0, 0] * v[0] + R[1, 0] * v[1] + R[2, 0] * v[2])  # R[:, 0] @ v
        n_rev = sim.shaft_speed() / (2.0 * math.pi)
        return roll, p, n_rev, u

    def _load_torque(self, sp: Setpoint, n_rev: float, u: float) -> np.ndarray | None:
        """The joint torques that hold the wrist's static loads (the paper's S_m
        compensation of the disturbance torques Q_c), at the measured state.

        Loads on the platform side, as a torque about the mechanism centre O: the
        weight of the platform, the duct, the screw, the leg-2/3 bearings, the yoke and
        (approximately: they are shared with the proximal links) the distal links, less
        the buoyancy of what they displace when the plant gives them one (``[hydro]
        appendage_buoyancy``: rho V_i up at the centroid c_i, HydroHook.appendages);
        the duct's ring-wing side force and drag at its centre; its water torque q_d
        about its axis (the trim model at the measured screw speed, surge speed and
        duct spin). They reach the joints as -J^T tau (J at the set-point). The
        proximal links' own weight acts about the actuator axis directly.
        """
        if not self.drive.load_feedforward:
            return None
        # Plain floats throughout: a handful of 3-vectors, where numpy's per-call cost
        # would be most of the time (this runs every control period).
        sim = self.sim
        m, d = sim.model, sim.data
        O = d.site_xpos[self._centre].tolist()
        g = self._gravity
        # sum of r x (m g) = (sum of m r) x g: one cross product for the whole group
        mx = my = mz = 0.0
        for mi, (x, y, z) in zip(self._group_mass_list, d.xipos[self._group].tolist()):
            mx += mi * x
            my += mi * y
            mz += mi * z
        M = self._group_total
        r = [mx - M * O[0], my - M * O[1], mz - M * O[2]]
        if self._buoy:
            # less the water's: sum of (c_i - O) x (rho V_i g), c_i in the world (the
            # hook's arithmetic: body position + body rotation x centroid)
            ids = self._buoy_ids
            bx = by = bz = 0.0
            for (bm, (c0, c1, c2)), R, (x, y, z) in zip(
                    self._buoy_mc, d.xmat[ids].tolist(), d.xpos[ids].tolist()):
                bx += bm * (x + R[0] * c0 + R[1] * c1 + R[2] * c2)
                by += bm * (y + R[3] * c0 + R[4] * c1 + R[5] * c2)
                bz += bm * (z + R[6] * c0 + R[7] * c1 + R[8] * c2)
            B = self._buoy_total
            r = [r[0] - (bx - B * O[0]), r[1] - (by - B * O[1]), r[2] - (bz - B * O[2])]
        tau = cross(r, g)
        xm = d.xmat[self._platform_id]
        n = [float(xm[2]), float(xm[5]), float(xm[8])]  # the duct axis (world)
        if self._duct_forces_on:
            res = self._res
            mujoco.mj_objectVelocity(m, d, mujoco.mjtObj.mjOBJ_SITE, self._duct_site, res, 0)
            v = res[3:].tolist()
            if self._current is not None:
                c = self._current.at(float(d.time), -O[2])
                v = [v[0] - c[0], v[1] - c[1], v[2] - c[2]]
            F = ring_wing_force(self.coefficients, n, v)
            p = d.site_xpos[self._duct_site].tolist()
            t_f = cross([p[0] - O[0], p[1] - O[1], p[2] - O[2]], F)
            tau = [tau[0] + t_f[0], tau[1] + t_f[1], tau[2] + t_f[2]]
        if self._duct_torque_on:
            _, Q, vx = self.duct_model.operating_point(n_rev, u)
            w = d.cvel[self._platform_id].tolist()
            q = duct_fin_torque(self.coefficients, Q, vx, w[0] * n[0] + w[1] * n[1] + w[2] * n[2])
            tau = [tau[0] + q * n[0], tau[1] + q * n[1], tau[2] + q * n[2]]
        # tau in the wrist base frame W: R_wW^T tau, R_wW = R_hull R_BODY_WRIST
        h = d.xmat[self._hull_id].tolist()
        tb = [h[0] * tau[0] + h[3] * tau[1] + h[6] * tau[2],  # R_hull^T tau
              h[1] * tau[0] + h[4] * tau[1] + h[7] * tau[2],
              h[2] * tau[0] + h[5] * tau[1] + h[8] * tau[2]]
        B = self._body_wrist  # R_BODY_WRIST, rows
        tw = [B[0][k] * tb[0] + B[1][k] * tb[1] + B[2][k] * tb[2] for k in range(3)]
        J = jacobian_fast(sim.wrist, sp.theta, sp.R).tolist()
        # -J^T tw, and the proximal links' weight about the actuator axis u (world)
        u_axis = [h[0] * B[0][2] + h[1] * B[1][2] + h[2] * B[2][2],
                  h[3] * B[0][2] + h[4] * B[1][2] + h[5] * B[2][2],
                  h[6] * B[0][2] + h[7] * B[1][2] + h[8] * B[2][2]]
        joint = []
        for i, (x, y, z) in enumerate(d.xipos[self._prox].tolist()):
            t_i = cross([x - O[0], y - O[1], z - O[2]], g)
            q = (-(J[0][i] * tw[0] + J[1][i] * tw[1] + J[2][i] * tw[2])
                 - self._prox_mass_list[i] * (t_i[0] * u_axis[0] + t_i[1] * u_axis[1]
                                              + t_i[2] * u_axis[2]))
            pb = self._prox_buoy[i]
            if pb is not None:  # (none in the bundled vehicle: ahead of the stern plane)
                bm, (c0, c1, c2) = pb
                b = int(self._prox[i])
                R = d.xmat[b].tolist()
                x, y, z = d.xpos[b].tolist()
                t_c = cross([x + R[0] * c0 + R[1] * c1 + R[2] * c2 - O[0],
                             y + R[3] * c0 + R[4] * c1 + R[5] * c2 - O[1],
                             z + R[6] * c0 + R[7] * c1 + R[8] * c2 - O[2]], g)
                q = q + bm * (t_c[0] * u_axis[0] + t_c[1] * u_axis[1] + t_c[2] * u_axis[2])
            joint.append(q)
        return np.array(joint)

    # -- one period -----------------------------------------------------------------
    def control(self) -> None:
        """One control period: the trim, the set-points for now, the drive, the screw."""
        sim = self.sim
        t = float(sim.data.time)
        ms = self.mission
        if self.guided is not None and self.guided.due(t):
            m = self.probe.measure()  # the truth: logged, and the metrics'
            seen = m if self.sensors is None else self.sensors.navigation(m)
            self.mission_log.record(m, self.guided.update(seen))
        # The wrist's channels at the mission time tm (the governor's, t - lag); the
        # screw's at t.
        tm = self.planner.mission_time(t)
        pace = self.planner.speed  # d(tm)/dt since the last period
        self.cmd = {c: ms.value(c, tm) for c in CHANNELS}
        self.cmd["screw_rpm"] = ms.value("screw_rpm", t)
        # Spin angle at tm: the mission's integral and the trim's (its rate was held
        # over the last period, which advanced the mission time by pace T).
        if self.ticks:
            T = self.period if pace == 1.0 else self.period * pace
            self.trim_angle += self.trim_rate * T + 0.5 * self.trim_accel * T * T
        self.spin = ms.advance_spin(tm) + self.trim_angle
        roll, p, n_rev, u = self.measure()
        if self.tow is not None:
            self._pull(u)  # the carriage knows its speed
        if self.sensors is not None:
            roll, p, u = self.sensors.trim_reading(roll, p, u)
        self.reading = (roll, p, u)
        if self.trim is not None:
            lead = self._spin_lead()
            # Steering first: while a wrist motor is near its current limit, or the
            # last set-points asked the joints for more than they can do (at the cone's
            # edge one joint races at three times the spin rate), the trim slows its
            # spin down (TrimGains.yield_to_steering).
            tg = self.trim.gains
            busy = tg.yield_to_steering and (
                self.drive.current_fraction() > tg.yield_current
                or (self.setpoint is not None and self.setpoint.rate_limited))
            self.trim_out = self.trim.update(roll, p, n_rev, u, hold=busy,
                                             saturated=pace < 1.0)
            if lead and lead * self.trim_out.spin_rate > 0.0:
                # still pushing the way the servos cannot follow: restart the trim's
                # filter from the duct's own spin (its share of it)
                duct = self.duct_rate() if pace == 1.0 else self.duct_rate() / pace
                self.trim_out = self.trim.track(duct - self.cmd["duct_spin_rpm"] * RPM)
            self.trim_rate = self.trim_out.spin_rate
            self.trim_accel = self.trim_out.spin_accel
        sp = self.planner.plan(t, self._command(tm), self._preview)
        self.setpoint = sp
        self.R_ref = sp.R
        self.ref_angles = frames.thrust_angles(sp.R)
        self.saturated = sp.saturated
        self.drive.update(sp, load_torque=self._load_torque(sp, n_rev, u))
        sim.data.ctrl[sim.screw_motor_id] = self.cmd["screw_rpm"] * RPM
        self.ticks += 1
        self.saturated_ticks += sp.saturated

    def _pull(self, u: float) -> None:
        """The towing carriage (:class:`auv_mj.run.schema.TowSpec`): a PI loop on the
        surge speed through the water ``u`` (m/s) sets a horizontal force along the
        hull's heading, applied at the centre of buoyancy (``xfrc_applied`` is a force
        and a torque about the hull's centre of mass) and held for the period."""
        tow, T = self.tow, self.period
        tau_c = tow.time_constant_s
        e = tow.speed_m_s - u
        self._tow_integral += e * T
        M = self._tow_mass
        self.tow_force = F = 2.0 * M / tau_c * e + M / (tau_c * tau_c) * self._tow_integral
        d = self.sim.data
        hull = self._hull_id
        R = d.xmat[hull].reshape(3, 3)
        hx, hy = float(R[0, 0]), float(R[1, 0])
        norm = math.hypot(hx, hy) or 1.0
        f = [F * hx / norm, F * hy / norm, 0.0]
        # d.xpos + R @ cob - d.xipos, summed in index order (as the compiled loop)
        cob, pos, com = self._cob, d.xpos[hull], d.xipos[hull]
        cb = [float(pos[i] + (R[i, 0] * cob[0] + R[i, 1] * cob[1] + R[i, 2] * cob[2]) - com[i])
              for i in range(3)]
        d.xfrc_applied[hull, :3] = f
        d.xfrc_applied[hull, 3:] = cross(cb, f)

    def _spin_lead(self) -> float:
        """Anti-windup of the trim's spin angle (``trim_gains.max_lead_deg``).

        Moves the trim's share of the commanded spin back so that the whole command
        leads the measured duct spin by at most the bound; returns the sign of the
        lead when it did (0.0 otherwise). Only in the ``axis`` spin mode, where the
        commanded spin angle and the measured one (:func:`auv_mj.base.frames.thrust_angles`
        of the platform) are the same coordinate.
        """
        if self.planner.spin_mode != "axis":
            return 0.0
        xmat = self.sim.data.xmat
        # hull^T platform _WRIST_BODY, each product summed in index order (numpy's 3x3
        # matmul goes through BLAS, whose rounding the compiled loop could not repeat)
        h, p = xmat[self._hull_id].tolist(), xmat[self._platform_id].tolist()
        R_b = [[h[i] * p[j] + h[3 + i] * p[3 + j] + h[6 + i] * p[6 + j] for j in range(3)]
               for i in range(3)]
        W = _WRIST_BODY_ROWS
        M = [[R_b[i][0] * W[0][j] + R_b[i][1] * W[1][j] + R_b[i][2] * W[2][j]
              for j in range(3)] for i in range(3)]
        measured = frames.thrust_angles_body(np.array(M))[2]
        e = math.remainder(self.spin - measured, 2.0 * math.pi)
        bound = self._max_lead
        if abs(e) <= bound:
            return 0.0
        excess = e - math.copysign(bound, e)
        self.trim_angle -= excess
        self.spin -= excess
        return math.copysign(1.0, e)

    def duct_rate(self) -> float:
        """The duct's measured spin rate relative to the hull about its axis (rad/s)."""
        d = self.sim.data
        wp, wh = d.cvel[self._platform_id], d.cvel[self._hull_id]
        x = d.xmat[self._platform_id]
        return float((wp[0] - wh[0]) * x[2] + (wp[1] - wh[1]) * x[5] + (wp[2] - wh[2]) * x[8])

    @property
    def theta_ref(self) -> np.ndarray:
        """The actuator set-points in effect (rad)."""
        return self.setpoint.theta if self.setpoint is not None else self.planner.theta


def _set_initial_velocity(sim: Simulator, scenario: Scenario) -> None:
    if scenario.clamped or scenario.initial.speed_m_s == 0.0:
        return
    m, d = sim.model, sim.data
    jid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, N.HULL_FREE)
    adr = int(m.jnt_dofadr[jid])
    R = d.xmat[sim.body_ids[N.HULL]].reshape(3, 3)
    d.qvel[adr : adr + 3] = R[:, 0] * scenario.initial.speed_m_s
    mujoco.mj_forward(m, d)


_UNSTABLE = tuple(
    int(w) for w in (mujoco.mjtWarning.mjWARN_BADQPOS, mujoco.mjtWarning.mjWARN_BADQVEL,
                     mujoco.mjtWarning.mjWARN_BADQACC)
)  # MuJoCo resets the data and carries on when it sees these; a run must stop instead


def simulate(
    scenario: Scenario,
    *,
    recorder=None,
    progress: Callable[[float, float], None] | None = None,
    simulator: Simulator | None = None,
    compiled: bool | None = None,
) -> Simulation:
    """Run the scenario's loop and return the logged time series.

    Args:
        scenario: a loaded scenario.
        recorder: a :class:`auv_mj.recording.RerunRecorder` (or anything with
            ``capture(sim, row, columns)``); None records nothing.
        progress: called as ``progress(fraction, t)`` now and then.
        simulator: a simulator from :func:`build_simulator` (one is built if None).
        compiled: run the control period in compiled code
            (:class:`auv_mj.run.compiled.loop.CompiledLoop`, the same results as the
            Python loop to 1e-9): None (default) when the scenario allows it
            (:func:`auv_mj.run.compiled.loop.supported`), True to require it (raises
            :class:`auv_mj.plant.native.NativeUnavailable` when it cannot), False for
            the Python loop.
    """
    sim = simulator or build_simulator(scenario)
    fast = None
    try:
        loop = _Loop(sim, scenario)
        fast = _compiled_loop(loop, scenario, compiled)
        if fast is not None:
            loop = fast
        sampler = _Sampler(sim, scenario)
        names = [c for c, _ in sampler.columns]
        n_steps = scenario.n_steps
        k_ctrl, k_log = scenario.control_every, scenario.log_every
        rows = sampler.store(recorder)  # a SeriesStore: bounded memory, streams to disk
        report_every = max(1, n_steps // 200)
        unstable = [sim.data.warning[w] for w in _UNSTABLE]
        head, tail = sampler.finite_slices()  # the force terms and the guidance may be NaN
        stop = scenario.guided is not None and scenario.guidance.stop_when_done
        stopped_at = None
        warnings = []
        n_hooks = len(hooks.registered(sim.model))
        if (not scenario.clamped and scenario.environment.hydrodynamics and n_hooks == 0):
            warnings.append(
                "the simulator attached no hydrodynamic hooks: the free hull moves under"
                " gravity and the mechanism's own forces only"
            )

        health = Health(sim, names, free=not scenario.clamped)

        # the compiled loop's rows are written in C (the same to the bit as
        # sampler.row, the reference), into one array the store copies
        reader = (fast.row_reader(sampler) if fast is not None and sampler.compiled_twin
                  else None)

        def sample() -> None:
            if reader is not None:
                row, finite = reader.read()
            else:
                row = sampler.row(loop)
                finite = all(math.isfinite(x) for x in row[head]) and all(
                    math.isfinite(x) for x in row[tail])
            if not finite:
                raise DivergenceError(f"non-finite state at t = {sim.data.time:.6g} s")
            health.check_row(row)
            rows.append(row)
            if recorder is not None:
                recorder.capture(sim, row, names)

        def control(k: int) -> bool:
            nonlocal stopped_at
            loop.control()
            if stop and loop.done:
                stopped_at = float(sim.data.time)
                sample()  # the final state
                return True
            return False

        reached = 0

        def check(k: int) -> None:
            nonlocal reached
            if any(w.number for w in unstable):
                raise DivergenceError(
                    f"MuJoCo found the simulation unstable (NaN, Inf or huge values in"
                    f" qpos/qvel/qacc) by step {k} (t = {k * sim.timestep:.6g} s)"
                )
            health.after_steps(k - reached,
                               None if fast is None else int(fast.state.frozen_steps))
            reached = k

        tasks = [Task(k_ctrl, control, inline=fast is not None), Task(k_log, lambda k: sample())]
        if fast is not None and fast.guidance_every is not None:
            # stop for the guidance (Python), which runs first in the control period
            tasks.insert(0, Task(fast.guidance_every, lambda k: None))
        if progress is not None:
            tasks.append(Task(report_every, lambda k: progress((k + 1) / n_steps, sim.time),
                              after_step=True))
        start = time.perf_counter()
        plant = sim if fast is None else fast.plant()
        ClosedLoop(plant, tasks, on_batch=check).run(n_steps)
        if stopped_at is None and n_steps % k_log == 0:
            sample()  # the final state, at t = duration
        loop_wall = time.perf_counter() - start
        if progress is not None:
            progress(1.0, sim.time)
        return Simulation(
            columns=names,
            groups=dict(sampler.columns),
            data=rows.seal(),  # in memory, or a read-only map of the streamed rows
            store=rows,
            warnings=warnings,
            loop_wall_s=loop_wall,
            hydro_hooks=n_hooks,
            control_ticks=loop.ticks,
            saturated_ticks=loop.saturated_ticks,
            mission_log=loop.mission_log,
            stopped_at_s=stopped_at,
        )
    finally:
        if fast is not None:
            fast.close()
        if simulator is None:
            sim.close()


def _compiled_loop(loop: _Loop, scenario: Scenario, compiled: bool | None):
    """The compiled twin of ``loop`` (:mod:`auv_mj.run.compiled.loop`), or None for the
    Python loop (``compiled`` False, or None and the scenario does not allow it)."""
    if compiled is False:
        return None
    from auv_mj.run.compiled.loop import CompiledLoop, supported

    reason = supported(loop.sim, scenario)
    if reason is not None:
        if compiled:
            raise NativeUnavailable(f"the compiled loop cannot run this scenario: {reason}")
        return None
    return CompiledLoop(loop, scenario)
