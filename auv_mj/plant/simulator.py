"""The :class:`Simulator`: owns the MuJoCo model and data of one vehicle and steps it.

One step is one ``mj_step``. Forces enter inside it, through the hooks registered in
:mod:`auv_mj.plant.hooks` for this simulator's model (``mjcb_control``, after the mass matrix
is built and before the accelerations are solved), so they act in every path that
steps the model: :meth:`Simulator.step`, ``mujoco.viewer``, ``mujoco.rollout`` and
dm_control. A simulator starts with no hooks; the physics modules add theirs with
:meth:`Simulator.add_hook`.

State conventions: the hull free joint's ``qpos`` is the world position of the hull
frame origin and its quaternion (w, x, y, z); its ``qvel`` is the world linear velocity
and the body-frame angular velocity. Wrist angles are the actuated joint angles
theta_i (rad) in the wrist base frame W (:mod:`auv_mj.kinematics.wrist`).

Fidelity (``[simulation] fidelity``, :attr:`Simulator.fidelity`): the ``"fast"`` model
has no shaft, cross or yoke joints and no drive closure (docs/fidelity-fast.md). Its
simulator keeps the names the loop reads meaningful: ``_qadr``/``_vadr`` of
``N.SHAFT_JOINT`` are the screw hinge's (the one joint of the drive), the drive's
closure angle and weld error read 0, and :meth:`Simulator.shaft_speed` and
:meth:`Simulator.screw_motor_torque` are the motor's speed and torque in both models.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np

from auv_mj.base.frames import (
    R_BODY_WRIST,
    cross3,
    hinge_angle,
    rot_axis,
    rot_x,
    rot_y,
    rot_z,
    rotation_angle,
)
from auv_mj.base.params import VehicleParams, default_params
from auv_mj.model import names as N
from auv_mj.model.actuators import current_slots
from auv_mj.model.build import build_spec
from auv_mj.model.geometry import VehicleGeometry
from auv_mj.physics.water import Environment
from auv_mj.plant import hooks

__all__ = ["Plant", "Simulator", "AssemblyError"]

_EQUALITY = mujoco.mjtConstraint.mjCNSTR_EQUALITY


class AssemblyError(RuntimeError):
    """The loop closures could not be satisfied for the requested actuator angles."""


class Plant:
    """A MuJoCo model and its data, stepped here: the project's one caller of ``mj_step``.

    The forces of the hooks registered for the model (:mod:`auv_mj.plant.hooks`) act
    inside every step; an error raised in a hook is raised here after the step.

    Args:
        model: the compiled model.
        data: its data (a new one when None).
    """

    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData | None = None):
        self.model = model
        self.data = data if data is not None else mujoco.MjData(model)

    def step(self, n: int = 1) -> None:
        """Advance ``n`` physics steps (one ``mj_step(m, d, nstep=n)``)."""
        mujoco.mj_step(self.model, self.data, nstep=n)
        hooks.raise_pending()

    def refresh(self) -> None:
        """Bring the position- and velocity-dependent fields up to date with the state
        (``mj_step1``: what an RK4 ``mj_step`` leaves from its last stage); changes no
        state."""
        mujoco.mj_step1(self.model, self.data)
        hooks.raise_pending()

    @property
    def time(self) -> float:
        """Simulation time (s)."""
        return float(self.data.time)

    @property
    def timestep(self) -> float:
        """Physics step (s)."""
        return float(self.model.opt.timestep)


class _Registration:
    """The hooks of one model in the dispatcher (:mod:`auv_mj.plant.hooks`) and the datas
    tracked for it: shared by the simulators of one model, unregistered with the last."""

    def __init__(self, model: mujoco.MjModel):
        self.model = model
        self.hooks: list[hooks.Hook] = []
        self.datas: dict[int, mujoco.MjData] = {}

    def add(self, hook: hooks.Hook) -> None:
        self.hooks.append(hook)
        hooks.register(self.model, *self.hooks)

    def replace(self, old: hooks.Hook | None, new: hooks.Hook | None) -> None:
        self.hooks = [h for h in self.hooks if h is not old] + ([new] if new else [])
        if self.hooks:
            hooks.register(self.model, *self.hooks)
        else:
            hooks.unregister(self.model)

    def track(self, data: mujoco.MjData) -> None:
        if data._address not in self.datas:
            self.datas[data._address] = data
            hooks.track(data)

    def release(self, data: mujoco.MjData) -> None:
        if self.datas.pop(data._address, None) is not None:
            hooks.untrack(data)
        if not self.datas and self.hooks:
            hooks.unregister(self.model)
            self.hooks = []


class Simulator(Plant):
    """One vehicle in MuJoCo, built from its parameters.

    Args:
        params: vehicle parameters (the bundled default when None).
        clamped: fix the hull to the world (test bench) instead of a free joint.
        environment: the water (hydrodynamic switches, current). None: no hydrodynamic
            hooks, the bare multibody under gravity.
        model, data: an already compiled model of ``params`` (e.g. a copy of a cached
            one: the environments compile once per parameter set) and a data of it;
            built here when None. An adopted data keeps its state (no reset).
        geometry: the parameters' geometry, when already built.
        native: the hydrodynamic hook's implementation (:class:`HydroHook`'s).
        share: a simulator of the same ``model`` whose hooks this one uses too (two
            datas of one model, as dm_control's ``Physics.copy(share_model=True)``);
            the model's hooks are unregistered when the last of them closes.

    Attributes:
        params: the parameters the model was built from.
        geometry: derived geometry (meshes, masses, centre of buoyancy).
        wrist: the analytic wrist kinematics of the same mechanism.
        model, data: the MuJoCo model and data.
        fidelity: ``"full"`` or ``"fast"``, the model's (it must be the parameters'
            ``[simulation] fidelity``; docs/fidelity-fast.md).
    """

    def __init__(
        self,
        params: VehicleParams | None = None,
        *,
        clamped: bool = False,
        environment: Environment | None = None,
        model: mujoco.MjModel | None = None,
        data: mujoco.MjData | None = None,
        geometry: VehicleGeometry | None = None,
        native: bool | None = None,
        share: Simulator | None = None,
    ):
        self.params = params or default_params()
        self.clamped = clamped
        self.environment = environment
        # the meshes, built once: for the model, the hydrodynamics and the controllers
        self.geometry = geometry or VehicleGeometry.from_params(self.params)
        if model is None:
            self.spec = build_spec(self.params, clamped=clamped, geometry=self.geometry)
            model = self.spec.compile()
        else:
            self.spec = None
        adopted = data is not None
        self.model = model
        self.data = data if adopted else mujoco.MjData(model)
        self.wrist = self.geometry.wrist
        self._native = native
        self._gravity = model.opt.gravity.copy()  # as compiled (configure_model may zero it)
        m = self.model

        def jid(name):
            return mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, name)

        def bid(name):
            return mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, name)

        # The fast model (build.py, fidelity = "fast") has the screw hinge alone.
        self.fidelity = "full" if jid(N.SHAFT_JOINT) >= 0 else "fast"
        if self.fidelity != self.params.simulation.fidelity:
            raise ValueError(
                f"Simulator: the model is the {self.fidelity} one, the parameters say"
                f" [simulation] fidelity = {self.params.simulation.fidelity!r}"
            )
        full = self.fidelity == "full"
        drive = (N.SHAFT_JOINT, *N.DRIVE_PASSIVE) if full else (N.SCREW_JOINT,)
        passive = (*N.WRIST_PASSIVE, *N.DRIVE_PASSIVE) if full else N.WRIST_PASSIVE
        self._qadr = {
            name: int(m.jnt_qposadr[jid(name)])
            for name in (*N.WRIST_ACTUATED, *N.WRIST_PASSIVE, *drive)
        }
        self._vadr = {name: int(m.jnt_dofadr[jid(name)]) for name in self._qadr}
        if not full:
            # The drive's one joint stands for the shaft: its rate is the screw's spin
            # relative to the duct (shaft_speed() is the motor's, relative to the hull).
            self._qadr[N.SHAFT_JOINT] = self._qadr[N.SCREW_JOINT]
            self._vadr[N.SHAFT_JOINT] = self._vadr[N.SCREW_JOINT]
        self.actuated_qpos = np.array([self._qadr[n] for n in N.WRIST_ACTUATED])
        self.actuated_dof = np.array([self._vadr[n] for n in N.WRIST_ACTUATED])
        self.passive_qpos = np.array([self._qadr[n] for n in passive])
        self.passive_dof = np.array([self._vadr[n] for n in passive])
        self.body_ids = {
            name: bid(name)
            for name in (
                N.HULL, *N.WRIST_PROXIMAL, *N.WRIST_DISTAL, N.WRIST_PLATFORM,
                *[b for b in N.WRIST_BEARING if b], N.DUCT, N.SCREW, N.SHAFT, N.CROSS, N.YOKE,
            )
        }
        self.wrist_motor_ids = np.array(
            [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_ACTUATOR, n) for n in N.WRIST_MOTORS]
        )
        self.screw_motor_id = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_ACTUATOR, N.SCREW_MOTOR)
        # the wrist motors' armature currents in data.act (dcmotor's last activation)
        self.wrist_current_slots = current_slots(m, self.wrist_motor_ids)
        self._home_key = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_KEY, N.HOME)
        free = jid(N.HULL_FREE)
        self._free_dof = int(m.jnt_dofadr[free]) if free >= 0 else None
        if share is not None:
            if share.model is not model:
                raise ValueError("share: a simulator of another model")
            self._registration = share._registration
            self.hydro = share.hydro
            self._registration.track(self.data)
        else:
            self._registration = _Registration(model)
            self.hydro = None
            if environment is not None:
                self.hydro = self._make_hydro(environment)
                self.add_hook(self.hydro)
            self._registration.track(self.data)
        if not adopted:
            self.reset()
        hooks.raise_pending()

    # ----------------------------------------------------------------------------------
    # Hooks and stepping
    # ----------------------------------------------------------------------------------
    def _make_hydro(self, environment: Environment):
        from auv_mj.plant.hydro_hook import HydroHook

        hook = HydroHook(self.model, self.params, environment, geometry=self.geometry,
                         native=self._native)
        self.model.opt.gravity[:] = self._gravity
        hook.configure_model(self.model)
        return hook

    def add_hook(self, hook: hooks.Hook) -> None:
        """Run ``hook(model, data)`` inside every physics step of this model."""
        self._registration.add(hook)
        self._registration.track(self.data)

    def set_environment(self, environment: Environment | None) -> None:
        """Replace the water (switches, current): a new hydrodynamic hook, in the old
        one's place (for every simulator sharing this model)."""
        new = self._make_hydro(environment) if environment is not None else None
        self._registration.replace(self.hydro, new)
        self.environment, self.hydro = environment, new

    def close(self) -> None:
        """Untrack this simulator's data; the model's hooks leave the dispatcher with
        the last simulator of the model."""
        reg = getattr(self, "_registration", None)
        if reg is not None:
            reg.release(self.data)

    def __enter__(self) -> "Simulator":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def __del__(self) -> None:
        try:
            self.close()
        except Exception:  # interpreter shutdown
            pass

    def force_terms(self) -> dict:
        """The hydrodynamic terms of the last hook call (empty without an environment):
        body-frame hull wrenches [X Y Z K M N] (N, N m) and screw/duct scalars."""
        return dict(self.hydro.terms) if self.hydro is not None else {}

    def reset(self) -> None:
        """Return to the assembled home pose (keyframe ``home``) at rest."""
        mujoco.mj_resetDataKeyframe(self.model, self.data, self._home_key)
        mujoco.mj_forward(self.model, self.data)
        hooks.raise_pending()

    def shaft_speed(self) -> float:
        """The screw motor's speed (rad/s): what its speed loop holds at ``ctrl``.

        Full model: the shaft's rate relative to the hull (``qvel`` of
        ``N.SHAFT_JOINT``). Fast model: the screw's spin relative to the hull about its
        axis, (w_screw - w_hull) . n = the screw hinge's rate plus the duct's own rate
        about n (the motor's velocity, its moment row at the last position stage times
        the current ``qvel``); the two differ by the duct's rotation about its axis
        (its spin) and agree when the duct does not turn.
        """
        d = self.data
        if self.fidelity == "full":
            return float(d.qvel[self._vadr[N.SHAFT_JOINT]])
        # the sparse moment row times qvel, summed in the row's order (a compiled twin
        # that sums the same way gets the same float)
        i = self.screw_motor_id
        a = int(d.moment_rowadr[i])
        w = 0.0
        for k in range(a, a + int(d.moment_rownnz[i])):
            w += float(d.actuator_moment[k]) * float(d.qvel[d.moment_colind[k]])
        return w

    def screw_motor_torque(self) -> float:
        """The screw motor's torque (N m) in the last step, on the drive (its reaction on
        the hull).

        Full model: ``actuator_force`` of the screw motor. Fast model: kv (act - w),
        the filtered command less the motor speed :meth:`shaft_speed`, both at the end
        of the step: the stiff servo's damping is integrated implicitly, so the torque
        a step applies is the force at the step's end, while ``actuator_force`` holds
        the explicit force at its start (on a speed ramp that one reads kv times the
        command's change in a step, e.g. 7 N m for 125 rad/s^2, where the screw takes
        its inertia times 125, 0.08 N m)."""
        d, i = self.data, self.screw_motor_id
        if self.fidelity == "full":
            return float(d.actuator_force[i])
        kv = float(self.model.actuator_gainprm[i, 0])
        return kv * (float(d.act[self.model.actuator_actadr[i]]) - self.shaft_speed())

    def wrist_motor_currents(self) -> np.ndarray:
        """The wrist motors' armature currents (A), a copy."""
        return self.data.act[self.wrist_current_slots].copy()

    # ----------------------------------------------------------------------------------
    # State read-outs
    # ----------------------------------------------------------------------------------
    @property
    def wrist_angles(self) -> np.ndarray:
        """Actuated joint angles theta_i (rad), offset so that home is ``wrist.home_theta()``."""
        return self.data.qpos[self.actuated_qpos] + self.wrist.home_theta()

    @property
    def wrist_rates(self) -> np.ndarray:
        """Actuated joint rates (rad/s)."""
        return self.data.qvel[self.actuated_dof].copy()

    def body_rotation(self, name: str) -> np.ndarray:
        """World orientation of a body frame (3x3)."""
        return self.data.xmat[self.body_ids[name]].reshape(3, 3).copy()

    def hull_rotation(self) -> np.ndarray:
        """World orientation of the hull frame (3x3)."""
        return self.body_rotation(N.HULL)

    def hull_state(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """The hull's pose and velocity as the data holds them, the one reader of them:
        (position of the hull origin (3,) m, world; R (3x3), the hull frame FLU in the
        world; v (3,) m/s, the world linear velocity of the hull origin; w (3,) rad/s,
        the angular velocity in the hull frame). Views into the data; on a clamped
        hull the velocities are zeros. ``frames.body_velocity`` and
        ``frames.hull_euler`` turn them into nu and the hull angles."""
        d = self.data
        hull = self.body_ids[N.HULL]
        R = d.xmat[hull].reshape(3, 3)
        if self._free_dof is None:
            return d.xpos[hull], R, np.zeros(3), np.zeros(3)
        f = self._free_dof
        return d.xpos[hull], R, d.qvel[f: f + 3], d.qvel[f + 3: f + 6]

    def platform_rotation(self) -> np.ndarray:
        """Platform orientation R in the wrist base frame W (comparable with ``wrist.fk``):
        ``R_BODY_WRIST^T hull^T platform``, in scalar sums (:func:`platform_in_w`)."""
        xmat = self.data.xmat
        return np.array(platform_in_w(xmat[self.body_ids[N.HULL]].tolist(),
                                      xmat[self.body_ids[N.WRIST_PLATFORM]].tolist()))

    def thrust_axis_world(self) -> np.ndarray:
        """Unit duct/thrust axis n in the world frame."""
        return self.body_rotation(N.WRIST_PLATFORM)[:, 2].copy()

    def closure_angles(self) -> np.ndarray:
        """Physical loop-closure errors (rad): legs 2 and 3, and the screw drive.

        For leg i, the angle between the platform-joint axis v_i carried by the distal
        link and the same axis carried by the platform; for the drive, the angle
        between the yoke's output axis and the screw's axis. All zero when closed.
        """
        # scalar sums in index order (numpy's matmul and norm would round as BLAS
        # does; the compiled row, auv_mj/control/_c/row.c, repeats these)
        xmat, ids = self.data.xmat, self.body_ids
        p = xmat[ids[N.WRIST_PLATFORM]].tolist()
        v0 = self.closure_axes()
        out = []
        for i in (1, 2):
            out.append(_small_angle(_mat_vec(xmat[ids[N.WRIST_DISTAL[i]]].tolist(), v0[i]),
                                    _mat_vec(p, v0[i])))
        if self.fidelity == "fast":  # no drive loop: the yoke is part of the screw
            out.append(0.0)
            return np.array(out)
        y, s = xmat[ids[N.YOKE]].tolist(), xmat[ids[N.SCREW]].tolist()
        out.append(_small_angle((y[2], y[5], y[8]), (s[2], s[5], s[8])))
        return np.array(out)

    def closure_axes(self) -> list[list[float]]:
        """The platform joints' axes v_i0 at the home orientation (``wrist.v(I)``, in
        the platform frame), the rows :meth:`closure_angles` carries by the distal links
        and the platform; computed once."""
        v0 = getattr(self, "_closure_axes", None)
        if v0 is None:
            v0 = self._closure_axes = self.wrist.v(np.eye(3)).tolist()
        return v0

    def closure_residual(self) -> float:
        """Largest equality-constraint violation (m for welds' position rows, rad for
        their rotation rows), from MuJoCo's own constraint rows."""
        d = self.data
        mujoco.mj_fwdPosition(self.model, d)
        rows = d.efc_type[: d.nefc] == _EQUALITY
        return float(np.abs(d.efc_pos[: d.nefc][rows]).max()) if rows.any() else 0.0

    def weld_rotation_errors(self) -> np.ndarray:
        """Full relative-rotation error (rad) of each weld (bearing 2, bearing 3, drive)."""
        Rp = self.body_rotation(N.WRIST_PLATFORM)
        errs = [rotation_angle(self.body_rotation(N.WRIST_BEARING[i]), Rp) for i in (1, 2)]
        if self.fidelity == "fast":  # no drive weld (the yoke is part of the screw)
            errs.append(0.0)
            return np.array(errs)
        errs.append(rotation_angle(self.body_rotation(N.YOKE), self.body_rotation(N.SCREW)))
        return np.array(errs)

    # ----------------------------------------------------------------------------------
    # Assembly
    # ----------------------------------------------------------------------------------
    def set_wrist(self, theta, *, shaft: float | None = None, guess: str = "kinematics",
                  R: np.ndarray | None = None, tol: float = 1e-13,
                  max_iter: int = 30) -> np.ndarray:
        """Put the actuators at ``theta`` and assemble every passive joint.

        The passive joints (three intermediate and three platform hinges, the universal
        joint and the screw hinge) start from ``guess`` and are projected onto the
        loop-closure constraints by Gauss-Newton on MuJoCo's equality residuals, with
        the actuated joints, the drive shaft and the hull fixed (docs/mujoco.md section 4).
        In the fast model the screw hinge is the drive's one joint and stays as it is
        (``shaft`` sets it).

        Args:
            theta: actuator angles (rad), as returned by ``wrist.ik``.
            shaft: drive-shaft angle (rad); unchanged if None (fast model: the screw
                hinge's angle).
            guess: ``"kinematics"`` starts from the analytic pose, ``"current"`` from
                the passive joints as they are.
            R: the platform orientation that ``theta`` reaches, if known (it selects the
                assembly mode); otherwise ``wrist.fk(theta)`` from its default guess.
            tol: residual to reach (m / rad).
            max_iter: Gauss-Newton iterations.

        Returns:
            The platform orientation R in W after assembly.

        Raises:
            AssemblyError: the residual did not fall below ``tol``.
        """
        m, d = self.model, self.data
        theta = np.asarray(theta, dtype=float)
        d.qpos[self.actuated_qpos] = theta - self.wrist.home_theta()
        if shaft is not None:
            d.qpos[self._qadr[N.SHAFT_JOINT]] = shaft
        if guess == "kinematics":
            self._kinematic_guess(theta, self.wrist.fk(theta) if R is None else R)
        elif guess != "current":
            raise ValueError(f"guess = {guess!r}: expected 'kinematics' or 'current'")
        residual = self.project(tol=tol, max_iter=max_iter)
        if residual > tol:
            raise AssemblyError(
                f"wrist assembly left a closure residual of {residual:.3e} (tolerance {tol:g})"
            )
        d.qvel[:] = 0.0
        mujoco.mj_forward(m, d)
        return self.platform_rotation()

    def project(self, tol: float = 1e-13, max_iter: int = 30) -> float:
        """Gauss-Newton projection of the passive joints onto the closures; returns the
        final residual (m / rad)."""
        m, d = self.model, self.data
        residual = math.inf
        for _ in range(max_iter):
            mujoco.mj_fwdPosition(m, d)
            rows = np.flatnonzero(d.efc_type[: d.nefc] == _EQUALITY)
            r = d.efc_pos[rows]
            residual = float(np.abs(r).max())
            if residual < tol:
                break
            J = d.efc_J[: d.nefc * m.nv].reshape(d.nefc, m.nv)[rows]
            # lstsq handles the redundant (rank-deficient) weld rows.
            step = np.linalg.lstsq(J[:, self.passive_dof], r, rcond=None)[0]
            d.qpos[self.passive_qpos] -= step
        return residual

    def _kinematic_guess(self, theta: np.ndarray, R: np.ndarray) -> None:
        """Set the passive joints from the analytic wrist and universal-joint kinematics."""
        d = self.data
        wr = self.wrist
        theta0 = wr.home_theta()
        w0 = wr.w(theta0)
        v0 = wr.v(np.eye(3))
        z = np.array([0.0, 0.0, 1.0])
        for i in range(3):
            R_prox = rot_z(theta[i] - theta0[i])
            mid = hinge_angle(w0[i], v0[i], R_prox.T @ R @ v0[i])
            R_dist = R_prox @ rot_axis(w0[i], mid)
            probe = cross3(v0[i], z)  # any vector normal to v_i0
            dist = hinge_angle(v0[i], probe, R_dist.T @ R @ probe)
            d.qpos[self._qadr[N.WRIST_MIDDLE[i]]] = mid
            d.qpos[self._qadr[N.WRIST_PLATFORM_JOINTS[i]]] = dist
        if self.fidelity == "fast":
            return  # no universal joint
        # Universal joint: Rz(shaft) Rx(cross) Ry(yoke) = R Rz(screw), an XYZ Euler
        # decomposition of M = Rz(shaft)^T R.
        s = d.qpos[self._qadr[N.SHAFT_JOINT]]
        M = rot_z(s).T @ R
        yoke = math.asin(max(-1.0, min(1.0, M[0, 2])))
        cross = math.atan2(-M[1, 2], M[2, 2])
        E = (rot_x(cross) @ rot_y(yoke)).T @ M  # = Rz(-screw) ... up to the spin of R
        screw = -math.atan2(E[1, 0], E[0, 0])
        d.qpos[self._qadr[N.CROSS_JOINT]] = cross
        d.qpos[self._qadr[N.YOKE_JOINT]] = yoke
        d.qpos[self._qadr[N.SCREW_JOINT]] = screw


def _small_angle(a, b) -> float:
    """Angle between two unit vectors (3-sequences of floats), accurate for tiny angles:
    atan2(|a x b|, a . b), each sum left to right."""
    cx, cy, cz = a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]
    return math.atan2(math.sqrt(cx * cx + cy * cy + cz * cz),
                      a[0] * b[0] + a[1] * b[1] + a[2] * b[2])


def _mat_vec(R, v) -> list[float]:
    """R @ v for a row-major 3x3 ``R`` (9 floats) and a 3-sequence, each sum left to
    right."""
    return [R[3 * i] * v[0] + R[3 * i + 1] * v[1] + R[3 * i + 2] * v[2] for i in range(3)]


_BODY_WRIST = R_BODY_WRIST.reshape(-1).tolist()


def platform_in_w(h, p) -> list[list[float]]:
    """The platform's orientation in the wrist base frame W, ``R_BODY_WRIST^T hull^T
    platform``, from the hull's and the platform's world orientations (row-major, 9
    floats each, as ``data.xmat`` holds them): M = hull^T platform, then
    R_BODY_WRIST^T M, each entry a sum of three products left to right (the compiled
    row repeats it, auv_mj/control/_c/row.c)."""
    M = [[h[i] * p[j] + h[3 + i] * p[3 + j] + h[6 + i] * p[6 + j] for j in range(3)]
         for i in range(3)]
    B = _BODY_WRIST
    return [[B[i] * M[0][j] + B[3 + i] * M[1][j] + B[6 + i] * M[2][j] for j in range(3)]
            for i in range(3)]
