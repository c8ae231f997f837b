"""The scenario's closed loop in compiled code (``auv_mj/control/_c/loop.c``).

:class:`CompiledLoop` continues a freshly built :class:`auv_mj.run.loop._Loop` (the
Python reference, whose constructor sets the initial pose, the planner's branch and the
controllers) in C: the control period of ``_Loop.control`` (channels, trim, spin lead,
planner with its governor, S_m load feed-forward, servo or joint PD, towing carriage,
screw command) and the physics steps between two Python stops run in one foreign call,
``auv_loop_run``, which calls ``mj_step`` itself. Python runs only at the stops: the
logged rows (the log period), the guidance of guided missions (their guidance period:
the mission, autopilots and allocation stay Python) and progress reports.

The logged rows are written in C too (``auv_mj/control/_c/row.c``, through
:class:`CompiledRow`: :meth:`CompiledLoop.row_reader`), from the data and the C state,
the same to the bit as :class:`auv_mj.run.telemetry._Sampler`'s Python row (the
reference; tests/test_compiled_row.py); the guidance columns stay the sampler's. The
object also answers what the sampler reads off a ``_Loop`` (``setpoint``, ``cmd``,
``spin``, ``trim_out``, ``drive.signals()``, ...), from the C state, so that the
reference row can be built on either path.

:func:`supported` says when a scenario can take this path: the native library is there,
every hook of the model is compiled (no Python hook would run inside ``mj_step``), and
the trim reads no noisy sensors (the noise generator is numpy's). Otherwise
:func:`auv_mj.run.loop.simulate` runs the Python loop, with the same results.
"""

from __future__ import annotations

import ctypes
import math
from dataclasses import dataclass

import numpy as np

from auv_mj.base import frames
from auv_mj.control.planner import Setpoint
from auv_mj.control.trim import TrimOutput
from auv_mj.kinematics.errors import SingularityError
from auv_mj.model import names as N
from auv_mj.plant import hooks, native
from auv_mj.run.compiled.channels import (
    CompiledGuidedChannels,
    CompiledTimedChannels,
    push_guided_ramp,
)
from auv_mj.run.compiled.planner import CompiledPlanner, SetpointStruct
from auv_mj.run.compiled.servo import CompiledServo, joint_pd_config
from auv_mj.run.compiled.trim import CompiledTrim, TrimOut, packed_coefficients

__all__ = ["CompiledLoop", "supported"]

MAX_GROUP = 16  # loop.h AUV_LOOP_MAX_GROUP

_i, _d = ctypes.c_int, ctypes.c_double


class LoopConfig(ctypes.Structure):
    """loop.h ``auv_loop_cfg_t``, field for field."""

    _fields_ = [
        ("hull_body", _i), ("platform_body", _i), ("centre_site", _i), ("duct_site", _i),
        ("shaft_dof", _i), ("screw_ctrl", _i), ("free_dof", _i), ("shaft_moment", _i),
        ("wrist_ctrl", _i * 3), ("wrist_qpos", _i * 3), ("wrist_dof", _i * 3),
        ("wrist_act", _i * 3),
        ("n_group", _i), ("group", _i * MAX_GROUP), ("prox", _i * 3),
        ("servo_kind", _i), ("load_ff", _i), ("trim_on", _i), ("spin_axis", _i),
        ("duct_forces", _i), ("duct_torque", _i), ("current_on", _i), ("tow_on", _i),
        ("yield_to_steering", _i), ("k_ctrl", _i),
        ("period", _d), ("home", _d * 3),
        ("group_mass", _d * MAX_GROUP), ("group_total", _d), ("prox_mass", _d * 3),
        ("gravity", _d * 3), ("body_wrist", _d * 9), ("max_lead", _d),
        ("yield_current", _d), ("current_limit", _d), ("supply_voltage", _d),
        ("pd", _d * 7),
        ("tow_speed", _d), ("tow_tau", _d), ("tow_mass", _d), ("cob", _d * 3),
        ("n_buoy", _i), ("buoy_body", _i * MAX_GROUP), ("prox_buoy", _i * 3),
        ("buoy_mass", _d * MAX_GROUP), ("buoy_centroid", _d * (3 * MAX_GROUP)),
        ("buoy_total", _d), ("prox_buoy_mass", _d * 3), ("prox_buoy_centroid", _d * 9),
    ]


class LoopState(ctypes.Structure):
    """loop.h ``auv_loop_state_t``, field for field."""

    _fields_ = [
        ("cmd", _d * 4), ("spin", _d), ("trim_angle", _d), ("trim_rate", _d),
        ("trim_accel", _d), ("reading", _d * 3), ("tow_force", _d), ("tow_integral", _d),
        ("ticks", ctypes.c_long), ("saturated_ticks", ctypes.c_long),
        ("drive_sat", _i), ("has_setpoint", _i), ("has_trim_out", _i),
        ("setpoint", SetpointStruct), ("trim_out", TrimOut), ("frozen_steps", ctypes.c_long),
    ]


def _library() -> ctypes.CDLL:
    lib = native.library()
    if not getattr(lib, "_auv_loop_bound", False):
        p = ctypes.c_void_p
        lib.auv_loop_new.restype = p
        lib.auv_loop_new.argtypes = [p, p, p, p, p, p, p]
        lib.auv_loop_free.argtypes = [p]
        lib.auv_loop_state.restype = ctypes.POINTER(LoopState)
        lib.auv_loop_state.argtypes = [p]
        lib.auv_loop_control.argtypes = [p, p, p]
        lib.nogil.auv_loop_run.restype = ctypes.c_long
        lib.nogil.auv_loop_run.argtypes = [p, p, p, ctypes.c_long, ctypes.c_long]
        lib.auv_loop_fault.argtypes = [p]
        lib.auv_loop_fault.restype = _i
        sizes = (ctypes.c_long * 2)()
        lib.auv_loop_sizes(sizes)
        if (sizes[0], sizes[1]) != (ctypes.sizeof(LoopConfig), ctypes.sizeof(LoopState)):
            raise native.NativeUnavailable(
                "auv_mj/control/_c/loop.h and auv_mj/run/compiled/loop.py disagree on the"
                f" structs' sizes: C {tuple(sizes)}, Python"
                f" {(ctypes.sizeof(LoopConfig), ctypes.sizeof(LoopState))}")
        lib._auv_loop_bound = True
    return lib


def supported(sim, scenario) -> str | None:
    """None when the scenario can run compiled on ``sim``; else why not (one line)."""
    if native.disabled():
        return f"{native.ENV_DISABLE} is set"
    try:
        native.library()
    except native.NativeUnavailable as exc:
        return f"the native library is unavailable ({exc})"
    if not hooks.all_native(sim.model):
        return "a hook of the model runs in Python"
    if any(v > 0.0 for v in scenario.sensors.values()):
        return "the trim reads noisy sensors (numpy's generator)"
    if scenario.guided is not None:
        period = 1.0 / scenario.guidance.rate_hz
        k = round(period / scenario.timestep_s)
        if abs(k * scenario.timestep_s - period) > 1e-9 * period or k % scenario.control_every:
            return "the guidance period is not a whole number of control periods"
    return None


@dataclass
class _DriveView:
    """What the sampler reads of the drive: :meth:`WristDrive.signals` with the C
    loop's count of clamped motors."""

    loop: "CompiledLoop"

    def signals(self) -> dict[str, float]:
        drive = self.loop.py.drive
        drive._sat = int(self.loop.state.drive_sat)
        return drive.signals()


class CompiledLoop:
    """The control period of a :class:`auv_mj.run.loop._Loop`, run in C.

    Args:
        py: a ``_Loop`` just built (no control period run yet); it provides the
            settings, the initial state and the Python-side pieces (guidance, logging).
        scenario: the scenario it was built for.
    """

    def __init__(self, py, scenario):
        reason = supported(py.sim, scenario)
        if reason is not None:
            raise native.NativeUnavailable(f"the compiled loop cannot run this scenario: {reason}")
        if py.ticks:
            raise ValueError("CompiledLoop: expected a _Loop before its first control period")
        self.py = py
        self.sim = sim = py.sim
        self._lib = lib = _library()
        m = sim.model
        # The units, each from the Python controller it continues.
        self.planner = CompiledPlanner(py.planner)
        servo = py.drive._servo
        self.servo = CompiledServo(servo.controller) if servo is not None else None
        hook = sim.hydro
        self._P, self._I = packed_coefficients(py.coefficients, hook=hook)
        self.trim = CompiledTrim(py.trim, self._P, self._I) if py.trim is not None else None
        self.guided = py.guided
        if py.guided is not None:
            self.channels = CompiledGuidedChannels(py.guided.period)
            period = py.guided.period
            self.guidance_every = round(period / sim.timestep)
        else:
            self.channels = CompiledTimedChannels(py.mission)
            self.guidance_every = None
        # The loop's own settings (loop.h auv_loop_cfg_t).
        c = self._cfg = LoopConfig()
        b = sim.body_ids
        c.hull_body, c.platform_body = b[N.HULL], b[N.WRIST_PLATFORM]
        c.centre_site, c.duct_site = py._centre, py._duct_site
        c.shaft_dof = py._shaft
        c.screw_ctrl = int(sim.screw_motor_id)
        c.free_dof = -1 if sim._free_dof is None else int(sim._free_dof)
        c.shaft_moment = int(getattr(sim, "fidelity", "full") != "full")
        ctrl = servo._ctrl if servo is not None else py.drive._pd._ctrl
        c.wrist_ctrl[:] = [int(x) for x in ctrl]
        c.wrist_qpos[:] = [int(x) for x in sim.actuated_qpos]
        c.wrist_dof[:] = [int(x) for x in sim.actuated_dof]
        c.wrist_act[:] = [int(x) for x in sim.wrist_current_slots]
        group = [int(x) for x in py._group]
        if len(group) > MAX_GROUP:  # (fixed by the model's names: loop.h holds 16)
            raise ValueError(f"{len(group)} wrist bodies: loop.h holds {MAX_GROUP}")
        c.n_group = len(group)
        c.group[: len(group)] = group
        c.group_mass[: len(group)] = py._group_mass_list
        c.group_total = py._group_total
        c.prox[:] = [int(x) for x in py._prox]
        c.prox_mass[:] = py._prox_mass_list
        # the buoyancy of what those bodies displace (_Loop's, from HydroHook.appendages)
        buoy = py._buoy
        c.n_buoy = len(buoy)
        c.buoy_body[: len(buoy)] = [b for b, _, _ in buoy]
        c.buoy_mass[: len(buoy)] = [bm for _, bm, _ in buoy]
        c.buoy_centroid[: 3 * len(buoy)] = [float(x) for _, _, cen in buoy for x in cen]
        c.buoy_total = py._buoy_total
        for i, pb in enumerate(py._prox_buoy):
            if pb is not None:
                c.prox_buoy[i] = 1
                c.prox_buoy_mass[i] = pb[0]
                c.prox_buoy_centroid[3 * i : 3 * i + 3] = [float(x) for x in pb[1]]
        c.servo_kind = int(servo is not None)
        c.load_ff = int(py.drive.load_feedforward)
        c.trim_on = int(py.trim is not None)
        c.spin_axis = int(py.planner.spin_mode == "axis")
        c.duct_forces = int(py._duct_forces_on)
        c.duct_torque = int(py._duct_torque_on)
        c.current_on = int(py._current is not None)
        c.tow_on = int(py.tow is not None)
        tg = py.trim.gains if py.trim is not None else None
        c.yield_to_steering = int(bool(tg and tg.yield_to_steering))
        c.k_ctrl = int(scenario.control_every)
        c.period = py.period
        c.home[:] = [float(x) for x in sim.wrist.home_theta()]
        c.gravity[:] = py._gravity
        c.body_wrist[:] = [float(x) for x in frames.R_BODY_WRIST.reshape(-1)]
        c.max_lead = py._max_lead if py.trim is not None else 0.0
        c.yield_current = tg.yield_current if tg is not None else 0.0
        c.current_limit = py.drive._i_max
        c.supply_voltage = py.drive._vs
        if py.drive._pd is not None:
            c.pd[:] = [float(x) for x in joint_pd_config(py.drive._pd)]
        if py.tow is not None:
            c.tow_speed = py.tow.speed_m_s
            c.tow_tau = py.tow.time_constant_s
            c.tow_mass = py._tow_mass
            c.cob[:] = [float(x) for x in py._cob]
        ptr = lib.auv_loop_new(
            ctypes.byref(c), self.planner._ptr,
            self.servo._ptr if self.servo is not None else None,
            self.trim.address if self.trim is not None else None,
            self.channels.handle, self._P.ctypes.data, self._I.ctypes.data)
        if not ptr:
            raise native.NativeUnavailable("auv_loop_new refused the configuration")
        self._ptr = ptr
        self.state = lib.auv_loop_state(ptr).contents
        st = self.state
        st.spin = py.spin
        st.cmd[:] = [py.cmd[k] for k in ("delta_r_deg", "delta_d_deg", "duct_spin_rpm",
                                         "screw_rpm")]
        self._m, self._d = m._address, sim.data._address
        self.drive = _DriveView(self)
        self._sp_cache: tuple[int, Setpoint] | None = None
        self._readers: list[CompiledRow] = []

    # -- the Python side of a period ------------------------------------------------
    def guidance(self) -> None:
        """The guidance update of ``_Loop.control``, when due, and its new ramp."""
        g, py = self.guided, self.py
        t = float(self.sim.data.time)
        if g is not None and g.due(t):
            first = g.last is None
            m = py.probe.measure()
            py.mission_log.record(m, g.update(m))
            push_guided_ramp(g, self.channels, first=first)

    def control(self) -> None:
        """One control period (``_Loop.control``) at the data's time."""
        self.guidance()
        self._lib.auv_loop_control(self._ptr, self._m, self._d)
        self._check_fault()

    def run(self, k: int, stop: int) -> int:
        """Physics steps ``k`` .. ``stop - 1``, with the control periods between (not
        the one before step ``k``); the step index reached (earlier than ``stop`` when
        MuJoCo flagged the state unstable)."""
        reached = self._lib.nogil.auv_loop_run(self._ptr, self._m, self._d, k, stop)
        hooks.raise_pending()
        self._check_fault()
        return int(reached)

    def _check_fault(self) -> None:
        if self._lib.auv_loop_fault(self._ptr):
            raise SingularityError(
                f"the load feed-forward met a singular wrist Jacobian at"
                f" t = {self.sim.data.time:.6g} s")

    # -- what the sampler reads (the _Loop's names) ---------------------------------
    @property
    def done(self) -> bool:
        return self.py.done

    @property
    def mission(self):
        return self.py.mission

    @property
    def mission_log(self):
        return self.py.mission_log

    @property
    def ticks(self) -> int:
        return int(self.state.ticks)

    @property
    def saturated_ticks(self) -> int:
        return int(self.state.saturated_ticks)

    @property
    def cmd(self) -> dict[str, float]:
        c = self.state.cmd
        return {"delta_r_deg": c[0], "delta_d_deg": c[1], "duct_spin_rpm": c[2],
                "screw_rpm": c[3]}

    @property
    def spin(self) -> float:
        return float(self.state.spin)

    @property
    def setpoint(self) -> Setpoint | None:
        st = self.state
        if not st.has_setpoint:
            return None
        if self._sp_cache is not None and self._sp_cache[0] == st.ticks:
            return self._sp_cache[1]
        sp = self.planner.to_setpoint(st.setpoint)
        self._sp_cache = (int(st.ticks), sp)
        return sp

    @property
    def R_ref(self) -> np.ndarray:
        sp = self.setpoint
        return sp.R if sp is not None else self.py.R_ref

    @property
    def ref_angles(self) -> tuple[float, float, float]:
        sp = self.setpoint
        return frames.thrust_angles(sp.R) if sp is not None else self.py.ref_angles

    @property
    def saturated(self) -> bool:
        sp = self.setpoint
        return bool(sp.saturated) if sp is not None else False

    @property
    def theta_ref(self) -> np.ndarray:
        sp = self.setpoint
        return sp.theta if sp is not None else self.py.planner.theta

    @property
    def trim_out(self) -> TrimOutput | None:
        st = self.state
        if not st.has_trim_out:
            return None
        o = st.trim_out
        return TrimOutput(o.spin_rate, o.spin_accel, o.feedforward, o.feedback, o.target,
                          o.residual, bool(o.saturated))

    @property
    def reading(self) -> tuple[float, float, float]:
        r = self.state.reading
        return (r[0], r[1], r[2])

    @property
    def tow_force(self) -> float:
        return float(self.state.tow_force)

    def duct_rate(self) -> float:
        return self.py.duct_rate()

    def row_reader(self, sampler) -> "CompiledRow":
        """The logged row in C for ``sampler``'s columns (:class:`CompiledRow`), freed
        with this loop."""
        reader = CompiledRow(self, sampler)
        self._readers.append(reader)
        return reader

    def plant(self) -> "_CompiledPlant":
        """The plant :class:`auv_mj.run.closed_loop.ClosedLoop` steps for this loop, with
        the control task ``inline`` (one per run: it counts the steps from 0)."""
        return _CompiledPlant(self)

    def close(self) -> None:
        for reader in getattr(self, "_readers", ()):  # they read the state: first
            reader.close()
        ptr, self._ptr = getattr(self, "_ptr", None), None
        if ptr:
            self._lib.auv_loop_free(ptr)
        for unit in ("planner", "servo", "trim", "channels"):
            obj = getattr(self, unit, None)
            if obj is not None:
                obj.close()

    def __del__(self):
        try:
            self.close()
        except Exception:  # interpreter shutdown
            pass



class _CompiledPlant:
    """The simulator as :class:`auv_mj.run.closed_loop.ClosedLoop`'s plant, stepping
    through the compiled loop: ``step(n)`` runs the physics steps and the control
    periods strictly inside them (the loop's ``inline`` control task)."""

    def __init__(self, loop: CompiledLoop):
        self.loop = loop
        self.k = 0  # the step index reached (ClosedLoop starts at 0)

    def step(self, n: int) -> None:
        self.k = self.loop.run(self.k, self.k + n)



# -- the logged row in C (auv_mj/control/_c/row.c) --------------------------------------
ROW_BASE = 77  # row.h AUV_ROW_BASE: t_s .. current_z_m_s
ROW_MAX_FORCES = 64  # row.h AUV_ROW_MAX_FORCES


class RowConfig(ctypes.Structure):
    """row.h ``auv_row_cfg_t``, field for field."""

    _fields_ = [
        ("hull_body", _i), ("platform_body", _i), ("free_dof", _i), ("distal", _i * 2),
        ("yoke_body", _i), ("screw_body", _i),
        ("wrist_qpos", _i * 3), ("wrist_dof", _i * 3), ("wrist_motor", _i * 3),
        ("wrist_act", _i * 3),
        ("screw_motor", _i), ("screw_dof", _i), ("shaft_dof", _i), ("fast", _i),
        ("screw_actadr", _i), ("current_on", _i), ("n_force", _i), ("calls_slot", _i),
        ("force_slot", _i * ROW_MAX_FORCES), ("tow_col", _i), ("ncols", _i),
        ("home", _d * 3), ("gear", _d), ("screw_kv", _d), ("rest_rate", _d),
        ("body_wrist", _d * 9), ("v0", _d * 6),
        ("ref_angles", _d * 3), ("R_ref", _d * 9), ("theta_ref", _d * 3),
    ]


def _row_library() -> ctypes.CDLL:
    lib = _library()
    if not getattr(lib, "_auv_row_bound", False):
        p = ctypes.c_void_p
        lib.auv_row_new.restype = p
        lib.auv_row_new.argtypes = [p, p, p, p, p, p]
        lib.auv_row_free.argtypes = [p]
        lib.auv_row_fill.restype = _i
        lib.auv_row_fill.argtypes = [p, p, p]
        lib.auv_row_plane.argtypes = [p, _i, p, p]
        size = (ctypes.c_long * 1)()
        lib.auv_row_sizes(size)
        if size[0] != ctypes.sizeof(RowConfig):
            raise native.NativeUnavailable(
                "auv_mj/control/_c/row.h and auv_mj/run/compiled/loop.py disagree on"
                f" auv_row_cfg_t's size: C {size[0]}, Python {ctypes.sizeof(RowConfig)}")
        lib._auv_row_bound = True
    return lib


def _native_force_slots(sampler) -> tuple[list[int], int, object] | None:
    """(terms slot of each force column, the CALLS slot, the raw terms array) when the
    sampler's force terms are the simulator's compiled hook's (HydroHook.terms read
    from its raw array), else None (the row's force columns then stay Python's)."""
    from auv_mj.plant.hydro_hook import HydroHook

    from auv_mj.plant.simulator import Simulator

    hook = getattr(sampler.sim, "hydro", None)
    bound = getattr(hook, "_native", None)
    if (bound is None or type(hook).terms is not HydroHook.terms
            or getattr(sampler.force_terms, "__func__", None) is not Simulator.force_terms):
        return None
    slots = {key: (o, n) for key, o, n in hook._term_slots}
    out = []
    for _, key, i in sampler.force_cols:
        if key not in slots or i >= slots[key][1]:
            return None
        out.append(slots[key][0] + i)
    return out, int(hook._calls_slot), bound.terms


class CompiledRow:
    """One time-series row per call, written by ``row.c`` from the data and the
    compiled loop's state: :class:`auv_mj.run.telemetry._Sampler`'s row (its Python
    ``row`` is the reference, the same to the bit), the guidance columns (and the force
    terms, when the hook's are not the compiled hook's) filled in by the sampler.

    Args:
        loop: the compiled loop (its state, planner and force model are read; it frees
            this reader when it closes).
        sampler: the run's sampler (its columns and the Python-side columns).
    """

    def __init__(self, loop: "CompiledLoop", sampler):
        self._lib = lib = _row_library()
        self.loop, self.sampler = loop, sampler
        sim, py = loop.sim, loop.py
        m = sim.model
        names = [c for c, _ in sampler.columns]
        if names[ROW_BASE - 1] != "current_z_m_s":
            raise ValueError("CompiledRow: the sampler's base columns are not row.h's")
        c = self._cfg = RowConfig()
        b = sim.body_ids
        c.hull_body, c.platform_body = b[N.HULL], b[N.WRIST_PLATFORM]
        c.free_dof = -1 if sim._free_dof is None else int(sim._free_dof)
        c.distal[:] = [b[N.WRIST_DISTAL[1]], b[N.WRIST_DISTAL[2]]]
        fast = sim.fidelity == "fast"
        c.yoke_body, c.screw_body = (-1, -1) if fast else (b[N.YOKE], b[N.SCREW])
        c.wrist_qpos[:] = [int(x) for x in sim.actuated_qpos]
        c.wrist_dof[:] = [int(x) for x in sim.actuated_dof]
        c.wrist_motor[:] = [int(x) for x in sim.wrist_motor_ids]
        c.wrist_act[:] = [int(x) for x in sim.wrist_current_slots]
        i = int(sim.screw_motor_id)
        c.screw_motor, c.screw_dof = i, int(sampler.screw_dof)
        c.shaft_dof = int(sim._vadr[N.SHAFT_JOINT])
        c.fast = int(fast)
        c.screw_actadr = int(m.actuator_actadr[i])
        c.screw_kv = float(m.actuator_gainprm[i, 0])
        env = sampler.env
        c.current_on = int(env is not None and bool(env.switches.current))
        terms = None
        n_force = len(sampler.force_cols)
        native_forces = _native_force_slots(sampler) if n_force else None
        if native_forces is not None and n_force <= ROW_MAX_FORCES:
            slots, c.calls_slot, terms = native_forces
            c.n_force = n_force
            c.force_slot[:n_force] = slots
        self._forces = None if c.n_force or not n_force else slice(ROW_BASE, ROW_BASE + n_force)
        c.tow_col = names.index("tow_force_n") if sampler.towed else -1
        c.ncols = len(names)
        c.home[:] = [float(x) for x in sim.wrist.home_theta()]
        c.gear = float(py.drive._gear)
        c.rest_rate = float(sampler.plane_error.rest_rate)
        c.body_wrist[:] = [float(x) for x in frames.R_BODY_WRIST.reshape(-1)]
        v0 = sim.closure_axes()
        c.v0[:] = [float(x) for x in (*v0[1], *v0[2])]
        c.ref_angles[:] = [float(x) for x in py.ref_angles]
        c.R_ref[:] = [float(x) for x in np.asarray(py.R_ref).reshape(-1)]
        c.theta_ref[:] = [float(x) for x in py.theta_ref]
        self._terms = terms  # kept alive with the reader
        P, I = loop._P, loop._I
        ptr = lib.auv_row_new(ctypes.byref(c), ctypes.addressof(loop.state),
                              loop.planner._ptr, P.ctypes.data, I.ctypes.data,
                              terms.ctypes.data if terms is not None else None)
        if not ptr:
            raise native.NativeUnavailable("auv_row_new refused the configuration")
        self._ptr = ptr
        self.buffer = np.zeros(len(names))
        self._args = (ptr, sim.data._address, self.buffer.ctypes.data)
        self._fill = lib.auv_row_fill
        nf = n_force
        ng = len(sampler.columns) - ROW_BASE - nf - int(sampler.towed) - 3 * int(sampler.noisy)
        self._guidance = slice(ROW_BASE + nf, ROW_BASE + nf + ng) if sampler.guided else None
        self._sensors = slice(len(names) - 3, len(names)) if sampler.noisy else None

    def read(self) -> tuple[np.ndarray, bool]:
        """(the row of the state now, whether every column that must be finite is:
        all but the force terms and the guidance). The array is this reader's buffer,
        overwritten by the next call: copy what is kept."""
        bad = self._fill(*self._args)
        buf, s = self.buffer, self.sampler
        if self._forces is not None:
            buf[self._forces] = s.force_values()
        if self._guidance is not None:
            buf[self._guidance] = s.guidance_row(self.loop)
        if self._sensors is not None:
            values = s.sensor_row(self.loop)
            buf[self._sensors] = values
            bad += not all(math.isfinite(x) for x in values)
        return buf, bad == 0

    def plane(self, normal=None) -> np.ndarray | None:
        """The axis error's plane normal (AxisPlaneError.normal) the reader holds, or,
        with ``normal`` (None for no plane: pass ``False``), set it; for tests."""
        n = (ctypes.c_double * 3)()
        has = _i(0)
        if normal is not None:
            if normal is not False:
                n[:] = [float(x) for x in normal]
                has.value = 1
            self._lib.auv_row_plane(self._ptr, 1, n, ctypes.byref(has))
            return None
        self._lib.auv_row_plane(self._ptr, 0, n, ctypes.byref(has))
        return np.array(n[:]) if has.value else None

    def close(self) -> None:
        ptr, self._ptr = getattr(self, "_ptr", None), None
        if ptr:
            self._lib.auv_row_free(ptr)

    def __del__(self):
        try:
            self.close()
        except Exception:  # interpreter shutdown
            pass
