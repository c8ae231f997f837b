"""ctypes glue of the compiled roll trim (``auv_mj/control/_c/trim.c``, ``trim.h``).

:class:`auv_mj.control.trim.TrimController` is the readable reference; its C twin runs
the same arithmetic on a flat configuration (:func:`trim_config`) and on the force
model's packed coefficients P, I (:func:`packed_coefficients`, the layout of
``auv_mj/plant/_hydro_c/layout.h``). :class:`CompiledTrim` wraps one C object with the
Python controller's interface, for the tests and for Python callers; the compiled
closed loop uses the C object directly (:attr:`CompiledTrim.address`).
"""

from __future__ import annotations

import ctypes

import numpy as np

from auv_mj.control import trim as _trim
from auv_mj.control.trim import TrimController, TrimOutput
from auv_mj.physics.forces import PlantCoefficients

__all__ = ["NCFG", "CompiledTrim", "packed_coefficients", "trim_config"]

# trim.c's configuration, in order (the enum C_* there); see trim_config.
CFG_FIELDS = (
    "kp", "ki", "kd", "feedforward", "max_spin", "ff_max", "max_accel", "bandwidth",
    "min_flow", "period", "lift_damping", "skin_k", "duct_radius", "scan_step",
    "n_quantum", "u_quantum",
)
NCFG = len(CFG_FIELDS)


class TrimOut(ctypes.Structure):
    """trim.h's auv_trim_out_t (trim.TrimOutput, field for field)."""

    _fields_ = [("spin_rate", ctypes.c_double), ("spin_accel", ctypes.c_double),
                ("feedforward", ctypes.c_double), ("feedback", ctypes.c_double),
                ("target", ctypes.c_double), ("residual", ctypes.c_double),
                ("saturated", ctypes.c_int)]


def trim_config(trim: TrimController) -> np.ndarray:
    """The flat configuration of trim.c (float64, :data:`NCFG` values), from a
    controller's gains, period and duct model, as the same doubles it uses:

    ====  ============  =====================================================================
    0     kp            ``gains.kp`` (N m/rad)
    1     ki            ``gains.ki`` (N m/(rad s))
    2     kd            ``gains.kd`` (N m s/rad)
    3     feedforward   ``gains.feedforward`` (1.0 / 0.0)
    4     max_spin      ``trim._max`` = max_spin_rpm * RPM (rad/s): the target's clamp
    5     ff_max        ``trim._ff_max`` = min(ff_range_rpm, max_spin_rpm) * RPM (rad/s):
                        the feed-forward's search range
    6     max_accel     ``trim._amax`` = max_accel_rpm_s * RPM (rad/s^2)
    7     bandwidth     ``gains.bandwidth`` (rad/s), the output filter's
    8     min_flow      ``gains.min_flow`` (m/s), V_x floor of the sensitivity
    9     period        ``trim.period`` (s)
    10    lift_damping  ``trim.model._lift_damping`` (N m s/rad per m/s of V_x)
    11    skin_k        ``coefficients.duct_skin_k`` (the nozzle's skin torque constant,
                        DuctTorqueModel.sensitivity)
    12    duct_radius   ``coefficients.duct_radius`` (m)
    13    scan_step     ``trim.model.scan_step`` (rad/s)
    14    n_quantum     ``auv_mj.control.trim._N_QUANTUM`` (rev/s), trim_spin's key grid
    15    u_quantum     ``auv_mj.control.trim._U_QUANTUM`` (m/s)
    ====  ============  =====================================================================

    ``gains.max_lead_deg``, ``yield_to_steering`` and ``yield_current`` are not here:
    they are the runner's (it decides ``hold`` and calls ``track``), not the trim's.
    """
    g, model = trim.gains, trim.model
    c = model.c
    values = {
        "kp": g.kp, "ki": g.ki, "kd": g.kd, "feedforward": 1.0 if g.feedforward else 0.0,
        "max_spin": trim._max, "ff_max": trim._ff_max, "max_accel": trim._amax,
        "bandwidth": g.bandwidth, "min_flow": g.min_flow, "period": trim.period,
        "lift_damping": model._lift_damping, "skin_k": c.duct_skin_k,
        "duct_radius": c.duct_radius, "scan_step": model.scan_step,
        "n_quantum": _trim._N_QUANTUM, "u_quantum": _trim._U_QUANTUM,
    }
    return np.array([float(values[k]) for k in CFG_FIELDS], dtype=np.float64)


def packed_coefficients(coefficients: PlantCoefficients, *, hook=None
                        ) -> tuple[np.ndarray, np.ndarray]:
    """The packed force model (P float64, I int32; ``layout.h``) for the trim.

    With ``hook`` (a :class:`auv_mj.plant.hydro_hook.HydroHook` whose ``coefficients``
    are ``coefficients``, e.g. ``sim.hydro`` with ``plant_coefficients(sim)``): that
    hook's own arrays (the ones its compiled implementation runs on when it has one,
    else :meth:`~auv_mj.plant.hydro_hook.HydroHook.pack`).

    Without (a simulator without hydrodynamics, whose trim still believes in the
    force model of ``PlantCoefficients.from_params``): the arrays a hook would pack for
    these coefficients, made by the same code, :meth:`HydroHook.pack`, run on a stand-in
    hook that has the coefficients and neutral values for what only the hook's own
    call reads (a clamped model without bodies: ids -1, no mass-matrix slots; the
    default environment; the hull's buoyancy alone). Every entry the force-model
    kernels of ``hydro_kernels.h`` read for the trim (the screw's RHO, ONE_MINUS_W, the
    B-series and four-quadrant data, DISK_AREA, the fins, the duct, VX_MIN,
    CASCADE_TOL and CASCADE_ITERATIONS) is then the same as a real hook's for the same
    coefficients; the arrays are not for ``auv_hydro`` itself (no model behind them).
    """
    from auv_mj.physics.water import Environment
    from auv_mj.plant.hydro_hook import HydroHook

    if hook is not None:
        if hook.coefficients is not coefficients:
            raise ValueError("packed_coefficients: the hook has other coefficients")
        bound = getattr(hook, "_native", None)
        if bound is not None:
            return bound.prm, bound.iprm
        return hook.pack()
    c = coefficients
    env = Environment()
    stand_in = object.__new__(HydroHook)
    stand_in.coefficients = c
    stand_in.environment, stand_in.switches, stand_in.current = env, env.switches, env.current
    stand_in.hull = stand_in.screw = stand_in.duct = -1
    stand_in.screw_site = stand_in.duct_site = -1
    stand_in.clamped, stand_in.has_propulsor, stand_in._still = True, False, True
    stand_in._appendages = []
    stand_in._buoyancy = c.rho * c.gravity * c.volume
    stand_in._buoy_cob = np.asarray(c.cob, dtype=float)
    stand_in._displaced_mass = c.rho * c.volume
    return HydroHook.pack(stand_in)


_BOUND: set[int] = set()


def _library() -> ctypes.CDLL:
    """The native library with trim.c's functions typed (once per library object)."""
    from auv_mj.plant import native

    lib = native.library()
    if id(lib) not in _BOUND:
        p, d, i = ctypes.c_void_p, ctypes.c_double, ctypes.c_int
        out = ctypes.POINTER(TrimOut)
        for name, argtypes, restype in (
            ("auv_trim_new", [p, i, p, p], p),
            ("auv_trim_free", [p], None),
            ("auv_trim_reset", [p], None),
            ("auv_trim_update", [p, d, d, d, d, i, i, out], None),
            ("auv_trim_track", [p, d, out], None),
            ("auv_trim_state", [p, p], None),
            ("auv_duct_operating_point", [p, d, d, p], None),
            ("auv_duct_trim_spin", [p, d, d, d, p], None),
            ("auv_duct_net_torque", [p, d, d, d], d),
            ("auv_duct_sensitivity", [p, d, d], d),
        ):
            fn = getattr(lib, name)
            fn.argtypes, fn.restype = argtypes, restype
        _BOUND.add(id(lib))
    return lib


def _check_belongs(c: PlantCoefficients, P: np.ndarray, I: np.ndarray) -> None:
    """P, I must be the packed force model of the trim's own coefficients."""
    from auv_mj.plant import native

    lay = native.layout()
    if P.size != int(I[lay.iprm["NPRM"][0]]) or I.size != lay.sizes[1]:
        raise ValueError("P and I do not belong together (NPRM) or are not layout.h's")

    def at(name):
        return P[lay.prm[name][0]]

    n_fins, off_r = (int(I[lay.iprm[k][0]]) for k in ("N_FINS", "OFF_FIN_R"))
    same = (at("RHO") == c.rho and at("ONE_MINUS_W") == 1.0 - c.screw.wake_fraction
            and at("DISK_AREA") == c.screw_disk_area and at("SCREW_D") == c.screw.diameter
            and at("DUCT_RADIUS") == c.duct_radius and n_fins == c.fin_r.size
            and np.array_equal(P[off_r:off_r + n_fins], c.fin_r))
    if not same:
        raise ValueError("P, I are not the packed coefficients of this trim's vehicle")


class CompiledTrim:
    """The C twin of a :class:`TrimController`, with its interface.

    Args:
        trim: the controller whose gains, period and duct model to use. Its state is
            not copied: the C controller starts reset.
        P, I: the packed force model of ``trim.model.c`` (:func:`packed_coefficients`);
            held here as long as the C object points at them.

    Attributes:
        address: the C object (``auv_trim_t*``) for the compiled loop; valid until
            :meth:`close`, while this wrapper is alive.
    """

    def __init__(self, trim: TrimController, P: np.ndarray, I: np.ndarray):
        lib = _library()
        self._lib = lib
        self.trim = trim
        self.cfg = trim_config(trim)
        self.P = np.ascontiguousarray(P, dtype=np.float64)
        self.I = np.ascontiguousarray(I, dtype=np.int32)
        _check_belongs(trim.model.c, self.P, self.I)
        self.address = lib.auv_trim_new(self.cfg.ctypes.data, NCFG, self.P.ctypes.data,
                                        self.I.ctypes.data)
        if not self.address:
            raise RuntimeError("auv_trim_new refused the configuration")
        self._out = TrimOut()
        self._out_ref = ctypes.byref(self._out)
        self._buf = np.zeros(3, dtype=np.float64)

    def close(self) -> None:
        """Free the C object (idempotent)."""
        address, self.address = getattr(self, "address", None), None
        if address:
            self._lib.auv_trim_free(address)

    def __del__(self):
        self.close()

    def _live(self) -> int:
        if not self.address:
            raise RuntimeError("CompiledTrim is closed")
        return self.address

    def _output(self) -> TrimOutput:
        o = self._out
        return TrimOutput(o.spin_rate, o.spin_accel, o.feedforward, o.feedback, o.target,
                          o.residual, bool(o.saturated))

    def reset(self) -> None:
        """TrimController.reset."""
        self._lib.auv_trim_reset(self._live())

    def update(self, roll: float, roll_rate: float, n_rev: float, u: float, hold: bool = False,
               saturated: bool = False) -> TrimOutput:
        """TrimController.update (same arguments and units)."""
        self._lib.auv_trim_update(self._live(), roll, roll_rate, n_rev, u, bool(hold),
                                  bool(saturated), self._out_ref)
        return self._output()

    def track(self, rate: float) -> TrimOutput:
        """TrimController.track."""
        self._lib.auv_trim_track(self._live(), rate, self._out_ref)
        return self._output()

    def state(self) -> tuple[float, float, float]:
        """(integral (rad s), the integral before the last update's integration, the
        output filter's spin rate (rad/s))."""
        self._lib.auv_trim_state(self._live(), self._buf.ctypes.data)
        return tuple(float(x) for x in self._buf)

    @property
    def integral(self) -> float:
        """TrimController.integral (rad s)."""
        return self.state()[0]

    def operating_point(self, n: float, u: float) -> tuple[float, float, float]:
        """DuctTorqueModel.operating_point: (T (N), Q (N m), V_x (m/s))."""
        self._lib.auv_duct_operating_point(self._live(), n, u, self._buf.ctypes.data)
        return tuple(float(x) for x in self._buf)

    def trim_spin(self, n: float, u: float, max_spin: float) -> tuple[float, float, bool]:
        """DuctTorqueModel.trim_spin: (Omega (rad/s), residual (N m), saturated)."""
        self._lib.auv_duct_trim_spin(self._live(), n, u, max_spin, self._buf.ctypes.data)
        return float(self._buf[0]), float(self._buf[1]), bool(self._buf[2])

    def net_torque(self, n: float, u: float, spin: float) -> float:
        """DuctTorqueModel.net_torque (N m)."""
        return self._lib.auv_duct_net_torque(self._live(), n, u, spin)

    def sensitivity(self, axial_flow: float, spin: float = 0.0) -> float:
        """DuctTorqueModel.sensitivity (N m s/rad)."""
        return self._lib.auv_duct_sensitivity(self._live(), axial_flow, spin)
