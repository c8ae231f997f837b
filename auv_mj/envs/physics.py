"""The vehicle as a ``dm_control`` :class:`Physics`, with the project's force hooks.

:class:`Physics` is a :class:`dm_control.mujoco.Physics` built from the compiled vehicle
model (:func:`auv_mj.model.build.build_spec`; ``dm_control.mjcf`` cannot parse the
``dcmotor`` actuators, so the model goes in through ``Physics.from_model``). It adds:

* **the same force path as the CLI runs.** The hydrodynamics (added mass in the mass
  matrix, drag, lift, buoyancy, screw thrust and torque, duct torque and forces) are a
  :class:`auv_mj.plant.hydro_hook.HydroHook`, registered for this physics' ``MjModel`` in
  the ``mjcb_control`` dispatcher of :mod:`auv_mj.plant.hooks`, and this physics' ``MjData``
  is tracked there, exactly as :class:`auv_mj.plant.simulator.Simulator` does. They therefore act
  inside every physics substep (all RK4 stages included) of ``Physics.step``,
  ``Physics.forward`` and anything else that steps the model. Each physics owns a copy
  of the compiled model, so hooks never leak between environments. :meth:`free`
  (called by :meth:`auv_mj.envs.Environment.close` and on garbage collection)
  unregisters and untracks them.
* **substep callbacks.** :meth:`Physics.step` steps the simulator once per substep and
  calls the callback set with :meth:`set_substep_callback` before each one: the wrist
  servo (:class:`auv_mj.control.servo.WristServo`) runs there at its own rate, as it does
  before every physics step of a CLI run. Without a callback it is one
  ``Simulator.step(nstep)`` (the plant steps; this module never calls MuJoCo's step
  itself). Either way the position- and velocity-dependent
  fields are brought up to date at the end (``mj_step1``), so the read-outs below
  describe the state reached.
* **the scene**: the seabed, the water's haze and a sky gradient of
  :mod:`auv_mj.model.scene` (visual only: nothing collides, the dynamics are those of
  the vehicle's model alone), so that ``physics.render`` shows the water.
* **named read-outs** in SI units and the project's frames (world z up, hull body
  frame FLU, depth positive below the surface z = 0).

Angles follow the hull convention of :mod:`auv_mj.base.frames`, R = Rz(heading) Ry(-pitch)
Rx(roll): heading anticlockwise from world +x seen from above, pitch positive nose
up, roll positive starboard (right side) down.
"""

from __future__ import annotations

import copy
import functools

import mujoco
import numpy as np
from dm_control import mujoco as dm_mujoco
from dm_control.mujoco import wrapper

from auv_mj.base.frames import (
    R_BODY_WRIST,
    hull_euler,
    hull_matrix,
    thrust_angles,
)
from auv_mj.base.params import VehicleParams, default_params
from auv_mj.model import names as N
from auv_mj.model.build import build_spec
from auv_mj.model.geometry import VehicleGeometry
from auv_mj.model.scene import RENDER_FLAGS, add_scene
from auv_mj.physics.water import Environment as Water
from auv_mj.plant import hooks
from auv_mj.plant.hydro_hook import HydroHook
from auv_mj.plant.simulator import Simulator
from auv_mj.run.closed_loop import ClosedLoop, Task

__all__ = [
    "Physics",
]

_EQUALITY = mujoco.mjtConstraint.mjCNSTR_EQUALITY


@functools.lru_cache(maxsize=4)
def _compiled(params: VehicleParams | None) -> tuple[mujoco.MjModel, VehicleGeometry, VehicleParams]:
    """Compile a vehicle once per parameter set (a template: callers copy the model).

    Building the spec and the meshes takes about 0.4 s; an environment per test or per
    worker then costs a model copy (2 ms) instead. The model carries the open-water
    scene (:func:`auv_mj.model.scene.add_scene`: seabed, haze, sky; visual only), so
    renders show the vehicle in its water.
    """
    p = params if params is not None else default_params()
    geometry = VehicleGeometry.from_params(p)
    return add_scene(build_spec(p, geometry=geometry)).compile(), geometry, p


class Physics(dm_mujoco.Physics):
    """The AUV in MuJoCo with its hydrodynamics, for ``dm_control`` environments.

    A dm_control view of a :class:`auv_mj.plant.simulator.Simulator` (:attr:`sim`): the
    simulator owns the model, the data and the hooks, exactly as in a CLI run; this
    class adds dm_control's interface and the named read-outs. Build with
    :meth:`from_params`. ``Physics.from_model`` and ``from_xml_string`` also work for
    a model of the *default* vehicle (``models/auv/auv.xml``): its simulator then
    takes the default parameters.

    Attributes:
        sim: the simulator whose model and data this physics wraps.
        params: the vehicle parameters the model was built from.
        geometry: their derived geometry (``geometry.wrist`` is the wrist kinematics).
        water: the :class:`auv_mj.physics.water.Environment` in force (hydrodynamic
            switches and current); change it with :meth:`set_water`.
    """

    # ---------------------------------------------------------------------------------
    # Construction, copies and clean-up
    # ---------------------------------------------------------------------------------
    @classmethod
    def from_params(
        cls,
        params: VehicleParams | None = None,
        water: Water | None = None,
        *,
        native: bool | None = None,
    ) -> Physics:
        """A physics of the vehicle built from ``params``.

        Args:
            params: vehicle parameters (the bundled default when None).
            water: hydrodynamic switches and current (every term on, still water when
                None).
            native: passed to :class:`~auv_mj.plant.hydro_hook.HydroHook`: None uses the
                compiled hook when available, False forces the Python reference.
        """
        template, geometry, p = _compiled(params)
        obj = cls.__new__(cls)
        obj._warnings_cause_exception = True
        obj._configure(p, geometry, water or Water(), native)
        obj.sim = Simulator(p, environment=obj.water, model=copy.copy(template),
                            geometry=geometry, native=native)
        obj._reload_from_data(wrapper.MjData(obj.sim.data))
        return obj

    def _configure(self, params, geometry, water, native) -> None:
        self.params = params
        self.geometry = geometry
        self.water = water
        self._native = native
        self.sim: Simulator | None = None
        self._share_of: Simulator | None = None  # another physics' simulator (copies)
        self._substep_callback = None

    def _reload_from_data(self, data) -> None:
        # Every constructor, copy, unpickling and reload_from_* comes through here: the
        # data is the simulator's, or a new one gets a simulator of its own (sharing the
        # hooks of a simulator of the same model).
        if not hasattr(self, "params"):  # built by from_model / from_xml_string
            _, geometry, p = _compiled(None)
            self._configure(p, geometry, Water(), None)
        mj_model, mj_data = data.model.ptr, data.ptr
        old = self.sim
        if old is None or old.data is not mj_data:
            share = old if old is not None and old.model is mj_model else None
            # Tracked before dm_control's first forward(): no call goes untracked.
            self.sim = Simulator(self.params, environment=None if share else self.water,
                                 model=mj_model, data=mj_data, geometry=self.geometry,
                                 native=self._native, share=share)
        try:
            super()._reload_from_data(data)
        finally:
            if old is not None and old is not self.sim and old is not self._share_of:
                old.close()  # this physics' previous simulator (not another physics')
            self._share_of = None
        self._index(mj_model)
        self._bind(mj_data)
        hooks.raise_pending()

    def copy(self, share_model: bool = False) -> Physics:
        """A copy of this physics (state, water and hooks; the substep callback is not
        copied). With ``share_model`` both share one ``MjModel`` and its hook."""
        new_data = self.data._make_copy(share_model=share_model)
        cls = type(self)
        new = cls.__new__(cls)
        new._warnings_cause_exception = True
        new._configure(self.params, self.geometry, self.water, self._native)
        if share_model:  # the copy's simulator shares this one's hooks
            new.sim = new._share_of = self.sim
        new._reload_from_data(new_data)
        return new

    def __getstate__(self):
        return (self.data, self.params, self.water, self._native)

    def __setstate__(self, state) -> None:
        import threading

        data, params, water, native = state
        self._contexts_lock = threading.Lock()
        self._warnings_cause_exception = True
        _, geometry, p = _compiled(params)
        self._configure(p, geometry, water, native)
        self._reload_from_data(data)

    def free(self) -> None:
        """Close the simulator (its hooks leave the dispatcher with the last simulator
        of the model), then free as dm_control does."""
        sim = getattr(self, "sim", None)
        if sim is not None:
            sim.close()
        self.sim = None
        self._substep_callback = None
        self._bind(None)
        super().free()

    def __del__(self) -> None:
        try:
            self.free()
        except Exception:  # interpreter shutdown
            pass

    def render(self, height=240, width=320, camera_id=-1, overlays=(), depth=False,
               segmentation=False, scene_option=None, render_flag_overrides=None,
               scene_callback=None):
        """dm_control's ``render``, by default with the scene's rendering flags
        (:data:`auv_mj.model.scene.RENDER_FLAGS`: fog on, shadows off) for colour
        images; ``render_flag_overrides`` replaces them."""
        if render_flag_overrides is None and not (depth or segmentation):
            render_flag_overrides = dict(RENDER_FLAGS)
        extra = {} if scene_callback is None else {"scene_callback": scene_callback}
        return super().render(height, width, camera_id, overlays, depth, segmentation,
                              scene_option, render_flag_overrides, **extra)

    @property
    def hook(self) -> HydroHook:
        """The :class:`~auv_mj.plant.hydro_hook.HydroHook` acting on this physics."""
        return self.sim.hydro

    def set_water(self, water: Water) -> None:
        """Replace the hydrodynamic switches and current (a new hook of the same class).

        Tasks call this at the start of each episode to draw a new current.
        """
        self.water = water
        self.sim.set_environment(water)

    # ---------------------------------------------------------------------------------
    # Stepping
    # ---------------------------------------------------------------------------------
    def set_substep_callback(self, callback) -> None:
        """Call ``callback(physics)`` before every ``mj_step`` of :meth:`step` (None: none)."""
        self._substep_callback = callback

    def step(self, nstep: int = 1) -> None:
        """Advance ``nstep`` physics steps (the substep callback before each).

        The hooks act inside every step. The state advances exactly as ``nstep`` calls
        of ``mj_step`` (the CLI runs' loop); a final ``mj_step1`` brings the derived
        position and velocity fields up to date (dm_control's ``legacy_step`` does the
        same for RK4 models); it changes no state.
        """
        sim = self.sim
        callback = self._substep_callback
        with self.check_invalid_state():
            if callback is None:
                sim.step(nstep)
            elif not (hasattr(callback, "run") and callback.run(self, nstep)):
                # (a callback with a compiled twin, run(physics, nstep), steps itself)
                ClosedLoop(sim, [Task(1, lambda k: callback(self))]).run(nstep)
            sim.refresh()

    def after_reset(self) -> None:
        super().after_reset()
        hooks.raise_pending()

    # ---------------------------------------------------------------------------------
    # Indices
    # ---------------------------------------------------------------------------------
    def _index(self, m: mujoco.MjModel) -> None:
        def jid(name):
            return mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, name)

        def bid(name):
            return mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, name)

        def aid(name):
            return mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_ACTUATOR, name)

        self._hull = bid(N.HULL)
        self._platform = bid(N.WRIST_PLATFORM)
        free = jid(N.HULL_FREE)
        if free < 0:
            raise ValueError("auv_mj.envs.Physics needs the free-hull model (not clamped)")
        self._free_q = int(m.jnt_qposadr[free])
        self._free_v = int(m.jnt_dofadr[free])
        self._act_q = np.array([m.jnt_qposadr[jid(n)] for n in N.WRIST_ACTUATED])
        self._act_v = np.array([m.jnt_dofadr[jid(n)] for n in N.WRIST_ACTUATED])
        # The simulator's indices: in the fast model (no shaft joint) N.SHAFT_JOINT's
        # are the screw hinge's, and the passive joints are the wrist's alone.
        self._shaft_q = self.sim._qadr[N.SHAFT_JOINT]
        self._shaft_v = self.sim._vadr[N.SHAFT_JOINT]
        self._passive_v = self.sim.passive_dof.copy()
        self.wrist_motor_ids = np.array([aid(n) for n in N.WRIST_MOTORS])
        self.screw_motor_id = aid(N.SCREW_MOTOR)
        self._wrist_ctrl = np.asarray(m.actuator_ctrladr[self.wrist_motor_ids], dtype=int)
        self._wrist_act = np.asarray(m.actuator_actadr[self.wrist_motor_ids], dtype=int)
        self._screw_ctrl = int(m.actuator_ctrladr[self.screw_motor_id])
        self._screw_act = int(m.actuator_actadr[self.screw_motor_id])
        self.home_keyframe = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_KEY, N.HOME)
        self._home_theta = self.geometry.wrist.home_theta()

    def _bind(self, d) -> None:
        """Views into the arrays of the data ``d`` (None: drop them) that the read-outs
        and the tasks use every step (MuJoCo never moves an ``MjData``'s buffers, so
        they stay valid while it lives): the hull's and the platform's orientations
        (3x3), the hull's position and its free joint's velocities."""
        if d is None:
            self._R = self._RT = self._P = self._pos = self._v_lin = self._v_ang = None
            return
        self._R = d.xmat[self._hull].reshape(3, 3)
        self._RT = self._R.T
        self._P = d.xmat[self._platform].reshape(3, 3)
        self._pos = d.xpos[self._hull]
        v = self._free_v
        self._v_lin = d.qvel[v:v + 3]
        self._v_ang = d.qvel[v + 3:v + 6]

    # ---------------------------------------------------------------------------------
    # Read-outs (each returns a new array or a float)
    # ---------------------------------------------------------------------------------
    def position(self) -> np.ndarray:
        """World position of the hull frame origin (m), (3,)."""
        return self._pos.copy()

    def depth(self) -> float:
        """Depth of the hull frame origin (m, positive below the surface z = 0)."""
        return -float(self._pos[2])

    def hull_rotation(self) -> np.ndarray:
        """World orientation of the hull frame (3x3, columns = hull x, y, z in world)."""
        return self._R.copy()

    def euler(self) -> tuple[float, float, float]:
        """(roll, pitch, heading) in rad: R = Rz(heading) Ry(-pitch) Rx(roll)."""
        return hull_euler(self._R)

    def roll(self) -> float:
        """Roll angle (rad, positive starboard down)."""
        return self.euler()[0]

    def pitch(self) -> float:
        """Pitch angle (rad, positive nose up)."""
        return self.euler()[1]

    def heading(self) -> float:
        """Heading (rad, in (-pi, pi], anticlockwise from world +x seen from above)."""
        return self.euler()[2]

    def body_velocity(self) -> np.ndarray:
        """nu = [u v w (m/s), p q r (rad/s)] of the hull, hull frame FLU, over ground."""
        # frames.body_velocity(R, qvel_free), on the views
        return np.concatenate([self._RT @ self._v_lin, self._v_ang])

    def current_velocity(self) -> np.ndarray:
        """Water velocity at the hull origin (m/s, world frame), (3,)."""
        if not self.water.switches.current:
            return np.zeros(3)
        d = self.data.ptr
        return np.array(self.water.current.at(float(d.time), self.depth()))

    def relative_velocity(self) -> np.ndarray:
        """nu_r = [u v w p q r] relative to the water (m/s, rad/s), hull frame FLU."""
        nu = self.body_velocity()
        nu[:3] -= self.hull_rotation().T @ self.current_velocity()
        return nu

    def screw_speed(self) -> float:
        """Speed of the screw drive shaft relative to the hull (rad/s), the quantity
        the screw motor's speed loop controls (:meth:`Simulator.shaft_speed`; in the
        fast model the screw's spin relative to the hull)."""
        return self.sim.shaft_speed()

    def screw_command(self) -> float:
        """The screw motor's speed command, ``ctrl`` (rad/s)."""
        return float(self.data.ptr.ctrl[self._screw_ctrl])

    def wrist_angles(self) -> np.ndarray:
        """Actuated wrist angles theta_i (rad, unwrapped; ``wrist.home_theta()`` at home)."""
        return self.data.ptr.qpos[self._act_q] + self._home_theta

    def wrist_rates(self) -> np.ndarray:
        """Actuated wrist rates (rad/s)."""
        return self.data.ptr.qvel[self._act_v].copy()

    def motor_voltages(self) -> np.ndarray:
        """Wrist motor armature voltages, their ``ctrl`` (V), (3,)."""
        return self.data.ptr.ctrl[self._wrist_ctrl].copy()

    def motor_currents(self) -> np.ndarray:
        """Wrist motor armature currents, the dcmotor activations (A), (3,)."""
        return self.data.ptr.act[self._wrist_act].copy()

    def platform_rotation(self) -> np.ndarray:
        """Platform (duct) orientation R in the wrist base frame W (as ``wrist.fk``)."""
        return (self._R @ R_BODY_WRIST).T @ self._P

    def thrust_axis(self) -> np.ndarray:
        """Unit duct (thrust) axis in the hull frame FLU, (3,): [1, 0, 0] at home."""
        return self._RT @ self._P[:, 2]

    def thrust_angles(self) -> tuple[float, float, float]:
        """(delta_r, delta_d, spin) of the duct (rad), paper eq. 3.5 (:mod:`auv_mj.kinematics.wrist`)."""
        return thrust_angles(self.platform_rotation())

    def hydro_terms(self) -> dict:
        """The force terms of the hook's last call (see ``HydroHook.terms``)."""
        return self.hook.terms

    # ---------------------------------------------------------------------------------
    # State set-up (used by the tasks' initialize_episode)
    # ---------------------------------------------------------------------------------
    def set_hull_state(
        self,
        position,
        roll: float,
        pitch: float,
        heading: float,
        *,
        surge: float = 0.0,
        screw_speed: float = 0.0,
    ) -> None:
        """Place the hull and set its forward speed and the screw's, at rest otherwise.

        The whole mechanism moves rigidly with the hull, so the loop closures hold. The
        screw drive's passive joints get the velocities that keep the closures' rates
        zero (least squares on MuJoCo's equality rows), and the screw speed loop's
        integrator starts at the shaft angle with ``ctrl = screw_speed``, so there is no
        start-up transient (the fast model: its screw hinge turns at ``screw_speed``, and
        its speed servo's command filter starts there).

        Args:
            position: world position of the hull origin (m), (3,).
            roll, pitch, heading: hull attitude (rad).
            surge: forward speed along hull x (m/s, over ground).
            screw_speed: drive shaft speed (rad/s).
        """
        m, d = self.model.ptr, self.data.ptr
        R = hull_matrix(roll, pitch, heading)
        quat = np.zeros(4)
        mujoco.mju_mat2Quat(quat, R.ravel())
        q, v = self._free_q, self._free_v
        d.qpos[q:q + 3] = position
        d.qpos[q + 3:q + 7] = quat
        d.qvel[:] = 0.0
        d.qvel[v:v + 3] = R[:, 0] * surge
        d.qvel[self._shaft_v] = screw_speed
        mujoco.mj_fwdPosition(m, d)
        rows = np.flatnonzero(d.efc_type[: d.nefc] == _EQUALITY)
        if rows.size:
            J = d.efc_J[: d.nefc * m.nv].reshape(d.nefc, m.nv)[rows]
            dq = np.linalg.lstsq(J[:, self._passive_v], -(J @ d.qvel), rcond=None)[0]
            d.qvel[self._passive_v] += dq
        # The speed loop's state: the full model's intvelocity set-point (the shaft's
        # angle), the fast model's filtered command (the speed itself).
        d.act[self._screw_act] = (d.qpos[self._shaft_q] if self.sim.fidelity == "full"
                                  else screw_speed)
        d.ctrl[self._screw_ctrl] = screw_speed
        mujoco.mj_forward(m, d)
        hooks.raise_pending()
