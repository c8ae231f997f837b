"""dm_control environments of the AUV, with the full physics of the CLI runs.

>>> from auv_mj import envs
>>> env = envs.load("hold_attitude", task_kwargs={"random": 0, "action_mode": "high"})
>>> ts = env.reset()
>>> while not ts.last():
...     ts = env.step(policy(ts.observation))          # doctest: +SKIP

Tasks (:data:`ALL_TASKS`; :mod:`auv_mj.envs.tasks` documents each one's observations
and reward):

* ``hold_attitude``: keep a target depth and heading and zero roll in a random,
  slowly varying current;
* ``track_waypoints``: reach a sequence of random 3-D waypoints;
* ``cancel_roll``: hold zero roll while the task changes the screw speed.

``task_kwargs`` go to the task factory: ``random`` (seed), ``action_mode`` (``"high"``
or ``"low"``: :mod:`auv_mj.envs.actuation`), ``time_limit`` (s), ``params`` (a
:class:`~auv_mj.base.params.VehicleParams`), ``fidelity`` (``"full"`` or ``"fast"``:
replaces the parameters' ``[simulation] fidelity``; ``"fast"`` is the reduced model of
docs/fidelity-fast.md, for learning), ``native`` (hydro hook implementation) and the
task's own arguments. ``environment_kwargs`` go to :class:`Environment`
(``control_timestep``, default 0.05 s, or ``n_sub_steps``; ``flat_observation``).

The physics (:class:`~auv_mj.envs.physics.Physics`) registers the same
:class:`~auv_mj.plant.hydro_hook.HydroHook` as a CLI run for its own model, so the
added mass, drag, lift, buoyancy, screw and duct act in every physics substep, and
the wrist servo of the high-level actions runs before every substep. Close an
environment (``env.close()``) to unregister its hook at once; garbage collection does
it otherwise.

Rendering is never needed. Without a display, ``MUJOCO_GL`` defaults to ``egl`` (where
libEGL is installed) so that importing dm_control stays quiet.
"""

from __future__ import annotations

import ctypes.util
import inspect
import os
import warnings

# Headless: dm_control would try GLFW first and warn "DISPLAY missing". Only choose EGL
# where its library exists: a MUJOCO_GL backend that fails to load breaks the import.
if not os.environ.get("DISPLAY") and "MUJOCO_GL" not in os.environ and ctypes.util.find_library(
    "EGL"
):
    os.environ["MUJOCO_GL"] = "egl"

import dm_env  # noqa: E402
from dm_control.rl import control  # noqa: E402
from dm_control.utils import containers  # noqa: E402

from auv_mj.base.params import FIDELITIES, default_params, with_overrides
from auv_mj.envs.actuation import ACTION_MODES, ActionScales  # noqa: E402
from auv_mj.envs.physics import Physics, Water  # noqa: E402
from auv_mj.envs.tasks import AuvTask, CancelRoll, HoldAttitude, TrackWaypoints  # noqa: E402

__all__ = [
    "ACTION_MODES",
    "ALL_TASKS",
    "SUITE",
    "ActionScales",
    "AuvTask",
    "CancelRoll",
    "Environment",
    "HoldAttitude",
    "Physics",
    "TrackWaypoints",
    "Water",
    "load",
]

_CONTROL_TIMESTEP = 0.05  # s: 20 Hz agent steps, 50 physics substeps of 1 ms

SUITE = containers.TaggedTasks()


class Environment(control.Environment):
    """``dm_control.rl.control.Environment`` for the AUV tasks.

    It tells the task its control step, frees the physics (its hooks) on
    :meth:`close`, and turns a physics divergence inside a step into the end of the
    episode instead of an exception.

    Args:
        physics: the :class:`~auv_mj.envs.physics.Physics`.
        task: an :class:`~auv_mj.envs.tasks.AuvTask`.
        physics_errors: ``"terminate"`` (default): a ``PhysicsError`` (MuJoCo found
            NaN or huge values and reset the data) ends the episode with reward 0 and
            discount 0, sets ``task.fault`` and warns; ``"raise"``: re-raise it.
        **kwargs: ``dm_control.rl.control.Environment`` arguments (``time_limit``,
            ``control_timestep`` or ``n_sub_steps``, ``flat_observation``).
    """

    def __init__(self, physics: Physics, task: AuvTask, *, physics_errors: str = "terminate",
                 **kwargs):
        if physics_errors not in ("terminate", "raise"):
            raise ValueError(
                f"physics_errors = {physics_errors!r}: expected 'terminate' or 'raise'"
            )
        super().__init__(physics, task, **kwargs)
        self.physics_errors = physics_errors
        task.control_timestep = self.control_timestep()

    def step(self, action) -> dm_env.TimeStep:
        """One control step (see the class docstring for physics errors)."""
        start = float(self._physics.data.ptr.time)
        try:
            return super().step(action)
        except control.PhysicsError as exc:
            if self.physics_errors == "raise":
                raise
            self._reset_next_step = True
            self._task.fault = f"physics error: {exc}"
            warnings.warn(
                f"auv_mj.envs: the physics diverged in the control step from t = {start:.3f}"
                f" s; the episode ends ({exc})", RuntimeWarning, stacklevel=2,
            )
            observation = self._task.get_observation(self._physics)
            if self._flat_observation:
                observation = control.flatten_observation(observation)
            return dm_env.TimeStep(dm_env.StepType.LAST, 0.0, 0.0, observation)

    def close(self) -> None:
        """Unregister the physics' hooks and free it; the environment is unusable after."""
        if getattr(self, "_physics", None) is not None:
            self._physics.free()


def _with_fidelity(params, fidelity):
    """``params`` (the default vehicle when None) with ``[simulation] fidelity`` replaced
    (None: as they are). A bad value raises ``ValueError`` (one line)."""
    if fidelity is None:
        return params
    if fidelity not in FIDELITIES:  # before any model is built
        raise ValueError(f"fidelity = {fidelity!r}: expected one of "
                         + ", ".join(repr(f) for f in FIDELITIES))
    base = params if params is not None else default_params()
    if base.simulation.fidelity == fidelity:
        return base
    return with_overrides(base, {"simulation.fidelity": fidelity})


def _environment(task, time_limit, params, native, environment_kwargs,
                 fidelity=None) -> Environment:
    params = _with_fidelity(params, fidelity)
    kwargs = dict(environment_kwargs or {})
    if "n_sub_steps" not in kwargs:
        kwargs.setdefault("control_timestep", _CONTROL_TIMESTEP)
    physics = Physics.from_params(params, native=native)
    return Environment(physics, task, time_limit=time_limit, **kwargs)


@SUITE.add("benchmarking")
def hold_attitude(time_limit: float = 20.0, random=None, *, params=None, native=None,
                  fidelity=None, environment_kwargs=None, **task_options) -> Environment:
    """The ``hold_attitude`` task (:class:`~auv_mj.envs.tasks.HoldAttitude`)."""
    task = HoldAttitude(random=random, **task_options)
    return _environment(task, time_limit, params, native, environment_kwargs, fidelity)


@SUITE.add("benchmarking")
def track_waypoints(time_limit: float = 60.0, random=None, *, params=None, native=None,
                    fidelity=None, environment_kwargs=None, **task_options) -> Environment:
    """The ``track_waypoints`` task (:class:`~auv_mj.envs.tasks.TrackWaypoints`)."""
    task = TrackWaypoints(random=random, **task_options)
    return _environment(task, time_limit, params, native, environment_kwargs, fidelity)


@SUITE.add("benchmarking")
def cancel_roll(time_limit: float = 20.0, random=None, *, params=None, native=None,
                fidelity=None, environment_kwargs=None, **task_options) -> Environment:
    """The ``cancel_roll`` task (:class:`~auv_mj.envs.tasks.CancelRoll`)."""
    task = CancelRoll(random=random, **task_options)
    return _environment(task, time_limit, params, native, environment_kwargs, fidelity)


ALL_TASKS: tuple[str, ...] = tuple(SUITE)
"""Names of every task, for :func:`load`."""


def load(task_name: str, task_kwargs: dict | None = None,
         environment_kwargs: dict | None = None) -> Environment:
    """Build the environment of a task (dm_control's ``suite.load`` convention).

    Args:
        task_name: one of :data:`ALL_TASKS`.
        task_kwargs: keyword arguments of the task factory, e.g. ``{'random': 0,
            'action_mode': 'low', 'time_limit': 5.0}``.
        environment_kwargs: keyword arguments of :class:`Environment`, e.g.
            ``{'control_timestep': 0.1}``.

    Raises:
        ValueError: unknown task name.
        TypeError: unknown keyword argument.
    """
    if task_name not in SUITE:
        raise ValueError(
            f"unknown task {task_name!r}: expected one of {', '.join(ALL_TASKS)}"
        )
    factory = SUITE[task_name]
    kwargs = dict(task_kwargs or {})
    if environment_kwargs is not None:
        kwargs["environment_kwargs"] = environment_kwargs
    _check_kwargs(task_name, factory, kwargs)
    return factory(**kwargs)


def _check_kwargs(task_name, factory, kwargs) -> None:
    """Reject a misspelt keyword with the valid ones, before any model is built."""
    task_cls = {"hold_attitude": HoldAttitude, "track_waypoints": TrackWaypoints,
                "cancel_roll": CancelRoll}[task_name]
    valid = set(inspect.signature(factory).parameters) - {"task_options"}
    for cls in task_cls.__mro__:
        if cls is object or not issubclass(cls, AuvTask):
            continue
        valid |= set(inspect.signature(cls.__init__).parameters) - {"self", "kwargs"}
    unknown = sorted(set(kwargs) - valid)
    if unknown:
        raise TypeError(
            f"{task_name}: unknown task_kwargs {unknown}; valid: {', '.join(sorted(valid))}"
        )
