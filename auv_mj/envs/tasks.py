"""The tasks: what the vehicle must do, what it sees, and how it is rewarded.

Each task is a :class:`dm_control.suite.base.Task` on the :class:`~auv_mj.envs.physics.Physics`
of the AUV. Randomness (initial states, currents, targets, schedules) comes only from
the task's ``random`` (``task_kwargs={'random': seed}``). Rewards are built with
:func:`dm_control.utils.rewards.tolerance` and lie in [0, 1]; :meth:`AuvTask.reward_terms`
gives their parts (the Gymnasium wrapper puts them in ``info``).

Observations are an ``OrderedDict`` of float64 arrays. Every task has the vehicle
observations below, then its own (listed in its docstring):

==================  =====  =========================================================
name                shape  meaning (units; frames: hull body frame FLU, world z up)
==================  =====  =========================================================
body_velocity       (6,)   [u v w] over ground (m/s) and [p q r] (rad/s), hull frame
roll_pitch          (2,)   roll (rad, starboard down +) and pitch (rad, nose up +)
thrust_axis         (3,)   unit duct/thrust axis (-), hull frame; [1 0 0] at home
wrist_angles        (6,)   [sin theta_1..3, cos theta_1..3] (-) of the actuated
                           wrist angles theta_i (rad; unbounded, hence sin/cos)
wrist_rates         (3,)   actuated wrist rates (rad/s)
motor_currents      (3,)   wrist motor armature currents (A)
screw_speed         (1,)   screw drive shaft speed relative to the hull (rad/s)
==================  =====  =========================================================

Observation noise: with ``observation_noise`` (a :class:`auv_mj.control.sensors.SensorNoise`)
white Gaussian noise is added to ``body_velocity`` (its
``velocity_m_s`` on [u v w], ``rate_deg_s`` on [p q r]) and ``roll_pitch``
(``attitude_deg``), what a DVL, gyros and an AHRS would give; the wrist's encoders,
currents and the screw tachometer stay exact (``depth_m`` is not used: the tasks'
own depth observations are differences to targets). The physics, rewards and
faults use the true state. The noise has its own generator, seeded from (a copy of)
the task's ``random`` when the task is made, so a seed reproduces it and turning it on
changes nothing else about an episode.

Episode end. Besides the time limit and a task's own end (the last waypoint), an
episode ends with discount 0 on a *wrist fault* (:meth:`AuvTask.check_fault`): the
platform tilted more than ``fault_tilt`` beyond the edge of the region where every
duct spin is reachable (``wrist.reachable_tilt``; only low-level voltages can get
there, ``"high"`` actions are saturated inside it), an actuated joint turning faster
than ``fault_rate`` (the mechanism being back-driven, which precedes a divergence), or
a loop-closure violation above ``fault_closure``. :attr:`AuvTask.fault` says which.
If the physics diverges anyway within a control step, :class:`auv_mj.envs.Environment`
ends the episode the same way (``fault = "physics error: ..."``).
"""

from __future__ import annotations

import collections
import math

import numpy as np
from dm_control.suite import base
from dm_env import specs

from auv_mj.base.frames import wrap
from auv_mj.control.sensors import SensorNoise
from auv_mj.control.servo import ServoGains
from auv_mj.envs.actuation import ACTION_MODES, ActionScales, make_drive
from auv_mj.physics.water import Current, HydroSwitches
from auv_mj.physics.water import Environment as Water

__all__ = ["AuvTask", "CancelRoll", "HoldAttitude", "TrackWaypoints"]

_DEG = math.pi / 180.0

VEHICLE_OBSERVATIONS = (
    ("body_velocity", 6),
    ("roll_pitch", 2),
    ("thrust_axis", 3),
    ("wrist_angles", 6),
    ("wrist_rates", 3),
    ("motor_currents", 3),
    ("screw_speed", 1),
)


_GAUSSIAN_SCALE = np.sqrt(-2 * np.log(0.1))  # dm_control's _sigmoids, 0.1 at the margin


def _tolerance(x: float, lower: float, upper: float, margin: float) -> float:
    """``float(rewards.tolerance(x, bounds=(lower, upper), margin=margin))`` (Gaussian
    sigmoid, 0.1 at the margin; margin > 0) for one float, the same to the bit: the
    same operations on the same types (the square a numpy scalar power, the exp
    numpy's), without the arrays: the library's version builds and tests arrays for
    one float, a large part of a fast agent step's Python (``tests/test_envs.py`` holds
    the two together)."""
    if lower <= x <= upper:
        return 1.0
    d = ((lower - x) if x < lower else (x - upper)) / margin
    return float(np.exp(-0.5 * (d * _GAUSSIAN_SCALE) ** 2))


def _absmax(values) -> float:
    """``float(np.abs(values).max())`` for a short sequence of floats (NaN if any is)."""
    m = -1.0
    for v in values:
        a = abs(v)
        if a > m or a != a:
            m = a
            if a != a:
                break
    return float(m)


def _norm(v: np.ndarray) -> float:
    """``float(np.linalg.norm(v))`` of a float vector, as numpy computes it: the square
    root of ``v.dot(v)``."""
    return math.sqrt(v.dot(v))


def _uniform(random, bounds) -> float:
    lo, hi = bounds
    return float(random.uniform(lo, hi)) if hi > lo else float(lo)


class AuvTask(base.Task):
    """Common machinery of the AUV tasks.

    Args:
        action_mode: ``"high"`` (thrust angles, duct spin rate, screw speed) or
            ``"low"`` (three wrist motor voltages, screw speed); see
            :mod:`auv_mj.envs.actuation`.
        random: a seed or ``numpy.random.RandomState`` (dm_control convention).
        action_scales: physical scales of the high-level action (``"high"`` only).
        servo_gains: wrist servo gains (``"high"`` only; the vehicle's Table I servo
            when None).
        hydro_switches: which hydrodynamic terms act (all by default).
        current_speed: range (m/s) of the horizontal current's speed, drawn per
            episode with a uniform direction; ``(0, 0)`` for still water.
        current_variation: range of the current's relative sinusoidal amplitude.
        current_period: range of its period (s).
        initial_depth: range of the initial depth (m).
        initial_surge: range of the initial forward speed (m/s).
        initial_roll, initial_pitch: half-ranges of the initial roll and pitch (rad).
        initial_screw: range of the initial screw shaft speed, as a fraction of the
            screw motor's maximum.
        fault_tilt: allowed platform tilt beyond ``wrist.reachable_tilt`` (rad).
        fault_rate: largest allowed actuated joint rate (rad/s); twice the motors'
            no-load speed (24 V / K_w / i_r = 12 rad/s) by default.
        fault_closure: largest allowed loop-closure violation (m or rad).
        observation_noise: noise on the vehicle observations (module docstring);
            None for exact observations.
        compiled: run the high-level drive's substeps (the reference ramp and the
            wrist servo) in compiled code, the same to the bit
            (:class:`auv_mj.run.compiled.ramp.CompiledRamp`): None (default) when
            they can run, True to require it, False for Python.

    Attributes:
        fault: why the episode ended early (None while it runs).
    """

    #: Task-specific observations after the vehicle ones: (name, size) pairs.
    TASK_OBSERVATIONS: tuple[tuple[str, int], ...] = ()
    #: Whether the action's last element commands the screw.
    SCREW_ACTION = True

    def __init__(
        self,
        *,
        action_mode: str = "high",
        random=None,
        action_scales: ActionScales | None = None,
        servo_gains: ServoGains | None = None,
        hydro_switches: HydroSwitches | None = None,
        current_speed: tuple[float, float] = (0.0, 0.3),
        current_variation: tuple[float, float] = (0.0, 0.5),
        current_period: tuple[float, float] = (10.0, 40.0),
        initial_depth: tuple[float, float] = (3.0, 8.0),
        initial_surge: tuple[float, float] = (0.5, 1.5),
        initial_roll: float = 10.0 * _DEG,
        initial_pitch: float = 5.0 * _DEG,
        initial_screw: tuple[float, float] = (0.4, 0.8),
        fault_tilt: float = 5.0 * _DEG,
        fault_rate: float = 24.0,
        fault_closure: float = 1e-3,
        observation_noise: SensorNoise | None = None,
        compiled: bool | None = None,
    ):
        if action_mode not in ACTION_MODES:
            raise ValueError(
                f"action_mode = {action_mode!r}: expected one of {', '.join(ACTION_MODES)}"
            )
        if action_mode == "low" and (action_scales is not None or servo_gains is not None):
            raise ValueError("action_mode 'low' takes no action_scales or servo_gains")
        for name, rng in (("current_speed", current_speed), ("initial_depth", initial_depth),
                          ("initial_surge", initial_surge), ("initial_screw", initial_screw),
                          ("current_variation", current_variation),
                          ("current_period", current_period)):
            if len(rng) != 2 or not rng[0] <= rng[1]:
                raise ValueError(f"{name} = {rng!r}: expected (low, high) with low <= high")
        super().__init__(random=random)
        self.action_mode = action_mode
        self.compiled = compiled
        self.action_scales = action_scales
        self.servo_gains = servo_gains
        self.hydro_switches = hydro_switches or HydroSwitches()
        self.current_speed = tuple(current_speed)
        self.current_variation = tuple(current_variation)
        self.current_period = tuple(current_period)
        self.initial_depth = tuple(initial_depth)
        self.initial_surge = tuple(initial_surge)
        self.initial_roll = float(initial_roll)
        self.initial_pitch = float(initial_pitch)
        self.initial_screw = tuple(initial_screw)
        self.fault_tilt = float(fault_tilt)
        self.fault_rate = float(fault_rate)
        self.fault_closure = float(fault_closure)
        self.observation_noise = (observation_noise if observation_noise is not None
                                  and observation_noise.any else None)
        self._noise_random = None
        if self.observation_noise is not None:
            copy = np.random.RandomState()
            copy.set_state(self.random.get_state())  # the task's own stream is untouched
            self._noise_random = np.random.RandomState(copy.randint(2**31 - 1))
        self.fault: str | None = None
        self.control_timestep: float | None = None  # set by auv_mj.envs.Environment
        self.drive = None
        self._drive_physics = None
        n = 4 if self.SCREW_ACTION else 3
        self._last_action = np.zeros(n)

    # ------------------------------------------------------------------------------
    # Specs
    # ------------------------------------------------------------------------------
    def action_spec(self, physics) -> specs.BoundedArray:
        """Normalised actions in [-1, 1]; the spec's ``name`` lists the elements."""
        return self._get_drive(physics).action_spec()

    def observation_spec(self, physics) -> collections.OrderedDict:
        """The shapes of :meth:`get_observation` (float64 throughout)."""
        return collections.OrderedDict(
            (name, specs.Array((size,), np.float64, name=name))
            for name, size in VEHICLE_OBSERVATIONS + self.TASK_OBSERVATIONS
        )

    # ------------------------------------------------------------------------------
    # Episode
    # ------------------------------------------------------------------------------
    def _get_drive(self, physics):
        if self.drive is None or self._drive_physics is not physics:
            self.drive = make_drive(
                self.action_mode, physics, scales=self.action_scales,
                gains=self.servo_gains, screw_channel=self.SCREW_ACTION,
                **({"compiled": self.compiled} if self.action_mode == "high" else {}),
            )
            self._drive_physics = physics
        return self.drive

    def draw_water(self) -> Water:
        """The water of a new episode: a horizontal current of random speed and
        direction, varying sinusoidally in time."""
        r = self.random
        speed = _uniform(r, self.current_speed)
        direction = r.uniform(-math.pi, math.pi)
        amplitude = _uniform(r, self.current_variation) if speed > 0.0 else 0.0
        period = _uniform(r, self.current_period)
        current = Current(
            velocity=(speed * math.cos(direction), speed * math.sin(direction), 0.0),
            amplitude=amplitude, period=period,
        )
        return Water(switches=self.hydro_switches, current=current)

    def draw_initial_state(self, physics) -> dict:
        """The initial hull state (see :meth:`Physics.set_hull_state`)."""
        r = self.random
        depth = _uniform(r, self.initial_depth)
        return dict(
            position=np.array([0.0, 0.0, -depth]),
            roll=r.uniform(-self.initial_roll, self.initial_roll),
            pitch=r.uniform(-self.initial_pitch, self.initial_pitch),
            heading=r.uniform(-math.pi, math.pi),
            surge=_uniform(r, self.initial_surge),
            screw_speed=_uniform(r, self.initial_screw) * self._screw_max(physics),
        )

    @staticmethod
    def _screw_max(physics) -> float:
        return float(physics.model.ptr.actuator_ctrlrange[physics.screw_motor_id][1])

    def initialize_episode(self, physics) -> None:
        """Draw the water and the initial state; start the drive holding the wrist."""
        physics.set_water(self.draw_water())
        physics.reset(keyframe_id=physics.home_keyframe)
        state = self.draw_initial_state(physics)
        physics.set_hull_state(**state)
        self._get_drive(physics).reset(physics)
        self._last_action = np.zeros_like(self._last_action)
        self.fault = None
        self.initialize_task(physics, state)
        super().initialize_episode(physics)

    def initialize_task(self, physics, state: dict) -> None:
        """Draw the task's own targets (subclasses)."""

    def before_step(self, action, physics) -> None:
        """Hand the action to the drive for the coming control step."""
        period = self.control_timestep
        if period is None:
            raise RuntimeError(
                "the task's control_timestep is not set: build the environment with "
                "auv_mj.envs.load or auv_mj.envs.Environment"
            )
        self._last_action = self._get_drive(physics).command(physics, action, period)

    def check_fault(self, physics) -> str | None:
        """The wrist fault of the current state, if any (module docstring)."""
        wrist = physics.geometry.wrist
        (_, _, r02), (_, _, r12), (_, _, r22) = physics.platform_rotation().tolist()
        tilt = math.atan2(math.hypot(r02, r12), r22)  # wk.tilt
        if tilt > wrist.reachable_tilt + self.fault_tilt:
            return f"wrist tilt {math.degrees(tilt):.1f} deg beyond its workspace"
        d = physics.data.ptr
        rate = _absmax(d.qvel[physics._act_v].tolist())  # the wrist rates
        if rate > self.fault_rate:
            return f"wrist joint rate {rate:.1f} rad/s (back-driven)"
        # The equality rows (the loop closures) are MuJoCo's first ne constraint rows.
        ne = d.ne
        if ne:
            violation = float(np.abs(d.efc_pos[:ne]).max())
            if violation > self.fault_closure:
                return f"loop-closure violation {violation:.2e}"
        return None

    def after_step(self, physics) -> None:
        """Check for a wrist fault."""
        self.fault = self.check_fault(physics)
        super().after_step(physics)

    def get_termination(self, physics):
        """0 (a terminal state) on a fault or at the task's own end, else None."""
        if self.fault is not None:
            return 0.0
        return self.task_termination(physics)

    def task_termination(self, physics):
        """The task's own end (subclasses): a discount, or None to go on."""

    # ------------------------------------------------------------------------------
    # Observations and rewards
    # ------------------------------------------------------------------------------
    def get_observation(self, physics) -> collections.OrderedDict:
        """Vehicle observations (module docstring), then the task's own."""
        obs = collections.OrderedDict()
        roll, pitch, _ = physics.euler()
        theta = physics.wrist_angles()
        obs["body_velocity"] = physics.body_velocity()
        obs["roll_pitch"] = np.array([roll, pitch])
        obs["thrust_axis"] = physics.thrust_axis()
        obs["wrist_angles"] = np.concatenate([np.sin(theta), np.cos(theta)])
        obs["wrist_rates"] = physics.wrist_rates()
        obs["motor_currents"] = physics.motor_currents()
        obs["screw_speed"] = np.array([physics.screw_speed()])
        noise = self.observation_noise
        if noise is not None:
            r = self._noise_random
            lin, ang = noise.velocity_m_s, math.radians(noise.rate_deg_s)
            att = math.radians(noise.attitude_deg)
            if lin or ang:
                obs["body_velocity"] = obs["body_velocity"] + r.normal(
                    0.0, 1.0, 6) * np.array([lin, lin, lin, ang, ang, ang])
            if att:
                obs["roll_pitch"] = obs["roll_pitch"] + r.normal(0.0, att, 2)
        self.task_observation(physics, obs)
        return obs

    def task_observation(self, physics, obs: collections.OrderedDict) -> None:
        """Add the task's own observations to ``obs`` (subclasses)."""

    def reward_terms(self, physics) -> dict[str, float]:
        """The parts of the reward, each in [0, 1] (subclasses)."""
        raise NotImplementedError

    def get_reward(self, physics) -> float:
        """Combine :meth:`reward_terms` (subclasses)."""
        raise NotImplementedError


# -----------------------------------------------------------------------------------
# hold_attitude
# -----------------------------------------------------------------------------------
class HoldAttitude(AuvTask):
    """Keep a target depth and heading with the roll near zero, against a current.

    Each episode draws a current (``current_speed``, random direction, slowly varying),
    a random initial state, and targets near it: the target depth is the initial depth
    plus ``target_depth_offset``, the target heading the initial heading plus
    ``target_heading_offset``.

    Task observations:

    ==============  =====  =====================================================
    depth_error     (1,)   depth minus target depth (m; + = too deep)
    heading_error   (1,)   heading minus target heading (rad, in [-pi, pi))
    ==============  =====  =====================================================

    Reward: the mean of ``depth`` = tolerance(depth_error, +/- 0.1 m, margin 1 m),
    ``heading`` = tolerance(heading_error, +/- 5 deg, margin 30 deg) and ``roll`` =
    tolerance(roll, +/- 5 deg, margin 30 deg), Gaussian tails (0.1 at the margin).

    Args:
        target_depth_offset: range (m) of the target depth's offset.
        target_heading_offset: half-range (rad) of the target heading's offset.
        **kwargs: :class:`AuvTask` arguments.
    """

    TASK_OBSERVATIONS = (("depth_error", 1), ("heading_error", 1))

    def __init__(self, *, target_depth_offset: tuple[float, float] = (-1.0, 1.0),
                 target_heading_offset: float = 30.0 * _DEG, **kwargs):
        super().__init__(**kwargs)
        self.target_depth_offset = tuple(target_depth_offset)
        self.target_heading_offset = float(target_heading_offset)
        self.target_depth = 5.0
        self.target_heading = 0.0

    def initialize_task(self, physics, state) -> None:
        r = self.random
        depth = -float(state["position"][2])
        self.target_depth = max(1.0, depth + _uniform(r, self.target_depth_offset))
        self.target_heading = wrap(
            state["heading"] + r.uniform(-self.target_heading_offset, self.target_heading_offset)
        )

    def _errors(self, physics) -> tuple[float, float, float]:
        roll, _, heading = physics.euler()
        return (physics.depth() - self.target_depth,
                wrap(heading - self.target_heading), roll)

    def task_observation(self, physics, obs) -> None:
        depth_error, heading_error, _ = self._errors(physics)
        obs["depth_error"] = np.array([depth_error])
        obs["heading_error"] = np.array([heading_error])

    def reward_terms(self, physics) -> dict[str, float]:
        depth_error, heading_error, roll = self._errors(physics)
        return {
            "depth": _tolerance(depth_error, -0.1, 0.1, 1.0),
            "heading": _tolerance(heading_error, -5 * _DEG, 5 * _DEG, 30 * _DEG),
            "roll": _tolerance(roll, -5 * _DEG, 5 * _DEG, 30 * _DEG),
        }

    def get_reward(self, physics) -> float:
        terms = self.reward_terms(physics)
        return (terms["depth"] + terms["heading"] + terms["roll"]) / 3.0


# -----------------------------------------------------------------------------------
# track_waypoints
# -----------------------------------------------------------------------------------
class TrackWaypoints(AuvTask):
    """Reach a sequence of 3-D waypoints in order.

    Each episode draws ``n_waypoints`` waypoints: each one ``leg_length`` further on,
    along a track that turns by up to ``max_turn`` per leg from the initial heading,
    with a depth change of up to ``max_depth_change`` per leg (kept within
    ``depth_limits``). A waypoint counts as reached within ``radius`` of the hull
    origin, and the next one becomes current. After the last one the episode goes on
    to the time limit with reward 1 (so finishing early pays), or ends there with
    discount 0 if ``end_at_goal``.

    Task observations:

    ================  =====  ==================================================
    waypoint          (3,)   vector (m) from the hull origin to the current
                             waypoint, hull frame (the last one when done)
    next_waypoint     (3,)   the same (m) for the waypoint after it (the current
                             one again at the last)
    waypoints_left    (1,)   fraction of the waypoints not reached yet (-)
    depth             (1,)   depth of the hull origin (m)
    ================  =====  ==================================================

    Reward: (``progress`` + ``distance``) / n_waypoints, with ``progress`` the number of
    waypoints reached and ``distance`` = tolerance(distance to the current waypoint,
    [0, radius], margin 10 m), Gaussian tail (0.1 at the margin); 1 once all are
    reached. It never drops when a waypoint is reached, so loitering next to one
    pays less than going on.

    Args:
        n_waypoints: number of waypoints.
        leg_length: range (m) of the distance between waypoints.
        max_turn: largest change of track direction per leg (rad).
        max_depth_change: largest depth change per leg (m).
        depth_limits: waypoints stay within this depth range (m).
        radius: acceptance radius (m).
        end_at_goal: end the episode (discount 0) when the last waypoint is reached.
        **kwargs: :class:`AuvTask` arguments (default current 0 to 0.2 m/s).
    """

    TASK_OBSERVATIONS = (("waypoint", 3), ("next_waypoint", 3), ("waypoints_left", 1),
                         ("depth", 1))

    def __init__(self, *, n_waypoints: int = 3, leg_length: tuple[float, float] = (6.0, 12.0),
                 max_turn: float = 45.0 * _DEG, max_depth_change: float = 1.5,
                 depth_limits: tuple[float, float] = (2.0, 10.0), radius: float = 2.0,
                 end_at_goal: bool = False, **kwargs):
        kwargs.setdefault("current_speed", (0.0, 0.2))
        super().__init__(**kwargs)
        if n_waypoints < 1:
            raise ValueError(f"n_waypoints = {n_waypoints!r}: expected >= 1")
        if not radius > 0.0:
            raise ValueError(f"radius = {radius!r}: expected > 0")
        if not 0.0 < leg_length[0] <= leg_length[1]:
            raise ValueError(f"leg_length = {leg_length!r}: expected 0 < low <= high")
        self.n_waypoints = int(n_waypoints)
        self.leg_length = tuple(leg_length)
        self.max_turn = float(max_turn)
        self.max_depth_change = float(max_depth_change)
        self.depth_limits = tuple(depth_limits)
        self.radius = float(radius)
        self.end_at_goal = bool(end_at_goal)
        self.waypoints = np.zeros((self.n_waypoints, 3))
        self.index = 0

    def initialize_task(self, physics, state) -> None:
        r = self.random
        pos = np.array(state["position"], dtype=float)
        track = state["heading"]
        lo, hi = self.depth_limits
        points = []
        for _ in range(self.n_waypoints):
            track += r.uniform(-self.max_turn, self.max_turn)
            leg = _uniform(r, self.leg_length)
            depth = min(hi, max(lo, -pos[2] + r.uniform(-self.max_depth_change,
                                                         self.max_depth_change)))
            pos = np.array([pos[0] + leg * math.cos(track), pos[1] + leg * math.sin(track),
                            -depth])
            points.append(pos)
        self.waypoints = np.array(points)
        self.index = 0

    @property
    def done(self) -> bool:
        """Whether every waypoint has been reached."""
        return self.index >= self.n_waypoints

    def after_step(self, physics) -> None:
        """Advance to the next waypoint when the current one is reached."""
        if not self.done and _norm(self.waypoints[self.index] - physics._pos) <= self.radius:
            self.index += 1
        super().after_step(physics)

    def task_termination(self, physics):
        return 0.0 if self.done and self.end_at_goal else None

    def _vector_to(self, physics, k: int) -> np.ndarray:
        k = min(k, self.n_waypoints - 1)
        return physics._RT @ (self.waypoints[k] - physics._pos)  # hull_rotation().T @ ...

    def task_observation(self, physics, obs) -> None:
        obs["waypoint"] = self._vector_to(physics, self.index)
        obs["next_waypoint"] = self._vector_to(physics, self.index + 1)
        obs["waypoints_left"] = np.array([(self.n_waypoints - self.index) / self.n_waypoints])
        obs["depth"] = np.array([physics.depth()])

    def reward_terms(self, physics) -> dict[str, float]:
        if self.done:
            return {"progress": float(self.n_waypoints), "distance": 0.0}
        distance = _norm(self._vector_to(physics, self.index))
        return {
            "progress": float(self.index),
            "distance": _tolerance(distance, 0.0, self.radius, 10.0),
        }

    def get_reward(self, physics) -> float:
        terms = self.reward_terms(physics)
        return min(1.0, (terms["progress"] + terms["distance"]) / self.n_waypoints)


# -----------------------------------------------------------------------------------
# cancel_roll
# -----------------------------------------------------------------------------------
class CancelRoll(AuvTask):
    """Hold the roll near zero while the task changes the screw speed.

    The screw's reaction torque rolls the hull; the finned duct's counter-torque
    depends on its spin, so the agent cancels the roll with the duct spin rate (and,
    if it likes, the thrust direction). The task owns the screw: its speed command
    steps every ``segment`` seconds to a new level drawn from ``screw_levels``
    (fractions of the screw motor's maximum), along a raised-cosine ramp of
    ``ramp`` seconds. So the action has no screw element: ``"high"`` is
    ``[delta_r, delta_d, duct_spin_rate]`` and ``"low"`` the three motor voltages.

    Task observations:

    ==============  =====  =====================================================
    screw_command   (1,)   the task's screw speed command now (rad/s)
    ==============  =====  =====================================================

    Reward: ``roll`` = tolerance(roll, +/- 2 deg, margin 10 deg) times
    (3 + ``roll_rate``) / 4, with ``roll_rate`` = tolerance(p, +/- 0.05 rad/s,
    margin 0.5 rad/s); Gaussian tails (0.1 at the margin).

    Args:
        screw_levels: range of the screw speed levels (fraction of the maximum).
        segment: range of the time (s) between level changes.
        ramp: ramp duration (s).
        **kwargs: :class:`AuvTask` arguments (default: still water).
    """

    TASK_OBSERVATIONS = (("screw_command", 1),)
    SCREW_ACTION = False

    def __init__(self, *, screw_levels: tuple[float, float] = (0.3, 1.0),
                 segment: tuple[float, float] = (1.5, 4.0), ramp: float = 0.5, **kwargs):
        kwargs.setdefault("current_speed", (0.0, 0.0))
        super().__init__(**kwargs)
        if not (0.0 <= screw_levels[0] <= screw_levels[1] <= 1.0):
            raise ValueError(f"screw_levels = {screw_levels!r}: expected 0 <= low <= high <= 1")
        if not (0.0 < segment[0] <= segment[1]):
            raise ValueError(f"segment = {segment!r}: expected 0 < low <= high")
        if not ramp >= 0.0:
            raise ValueError(f"ramp = {ramp!r}: expected >= 0")
        self.screw_levels = tuple(screw_levels)
        self.segment = tuple(segment)
        self.ramp = float(ramp)
        self._changes: list[tuple[float, float, float]] = []  # (t, from, to), rad/s
        self._start_time = 0.0

    def initialize_task(self, physics, state) -> None:
        self._start_time = float(physics.data.ptr.time)
        self._changes = [(-math.inf, state["screw_speed"], state["screw_speed"])]
        self._max = self._screw_max(physics)
        self._extend(self._start_time)

    def _extend(self, t: float) -> None:
        """Draw level changes (lazily, from ``random``) until past time ``t``."""
        while True:
            last_t, _, level = self._changes[-1]
            start = self._start_time if last_t == -math.inf else last_t
            if start > t:
                return
            nxt = start + _uniform(self.random, self.segment)
            self._changes.append(
                (nxt, level, _uniform(self.random, self.screw_levels) * self._max)
            )

    def screw_command(self, t: float) -> float:
        """The schedule's screw speed command (rad/s) at time ``t`` (s)."""
        self._extend(t)
        for t0, before, after in reversed(self._changes):
            if t >= t0:
                if self.ramp > 0.0 and t < t0 + self.ramp:
                    s = 0.5 - 0.5 * math.cos(math.pi * (t - t0) / self.ramp)
                    return before + s * (after - before)
                return after
        return self._changes[0][2]

    def before_step(self, action, physics) -> None:
        super().before_step(action, physics)
        # The command for the middle of the coming control step.
        t = float(physics.data.ptr.time) + 0.5 * self.control_timestep
        physics.data.ptr.ctrl[physics._screw_ctrl] = self.screw_command(t)

    def task_observation(self, physics, obs) -> None:
        obs["screw_command"] = np.array([physics.screw_command()])

    def reward_terms(self, physics) -> dict[str, float]:
        roll = physics.roll()
        p = float(physics._v_ang[0])  # body_velocity()[3]
        return {
            "roll": _tolerance(roll, -2 * _DEG, 2 * _DEG, 10 * _DEG),
            "roll_rate": _tolerance(p, -0.05, 0.05, 0.5),
        }

    def get_reward(self, physics) -> float:
        terms = self.reward_terms(physics)
        return terms["roll"] * (3.0 + terms["roll_rate"]) / 4.0
