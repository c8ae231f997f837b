"""The water's forces on the vehicle, applied inside every MuJoCo step.

This is the paper's equation 3.1, M nu' + C(nu) nu + D(nu) nu + g(eta) = tau + tau_E
(Cavallo et al. 2004; Fossen 2021, eq. 6.1 with currents, section 10.3), split between
MuJoCo and this module:

* MuJoCo owns the rigid-body inertia M_RB and Coriolis C_RB of every body, gravity on
  every body, the wrist constraints and the actuators. Its own fluid model is off
  (``option density = 0``), so nothing here is counted twice.
* :class:`HydroHook` adds, from the ``mjcb_control`` hook (:mod:`auv_mj.plant.hooks`), the
  terms MuJoCo lacks. Everything uses the velocity relative to the water,
  nu_r = nu - nu_c, nu_c = [R^T V_c, 0]:

  - **added mass** M_A of the hull *inside the mass matrix*: ``d.M += T^T M_A T`` with
    T = blkdiag(R^T, I), then ``mj_factorM`` (docs/mujoco.md section 3c). Never a force from
    a previous acceleration. M_A is ``[hydro] added_mass_model``'s: end-corrected strip
    theory on the hull's profile (default), or Imlay's prolate spheroid (eq. 3.4 of the
    paper; :func:`auv_mj.physics.hull.imlay_added_mass`) of the hull's length and mesh
    volume, centred on the centre of buoyancy and moved to the hull origin with Fossen's
    H(r) transform (M_O = H^T M_B H);
  - **added-mass Coriolis** -C_A(nu_r) nu_r (with the Munk moment) plus the frame terms
    of the generalized acceleration: MuJoCo's free-joint linear velocity is the world
    velocity, so M_A nu_r' = M_A T q'' - M_A[:, :3] (omega x v_r + R^T V_c'), where
    V_c' is the current's rate along the path;
  - **drag**: axial X = -1/2 rho CD(Re) A_f |u_r| u_r with Hoerner's streamlined-body
    CD (ITTC-57 friction); crossflow drag in sway/yaw and heave/pitch by strip theory
    (Fossen's crossflow integral with both planes, docs/physics.md 4.2); roll skin friction
    on the wall's velocity relative to the water (u, p r);
  - **lift**: the slender-body normal force of the blunt stern, rho A_base cos(a/2)
    u_r v_cross at the stern plane, with the stern's own crossflow (docs/physics.md 4.3,
    Jorgensen's linear term; docs/fidelity.md); the Munk moment
    comes from C_A, the nonlinear crossflow part from the strip drag;
  - **restoring**: buoyancy rho g V (mesh volume) at the centre of buoyancy, and (with
    ``[hydro] appendage_buoyancy``) on each wrist, duct and drive body the buoyancy of
    what it displaces aft of the stern plane
    (:attr:`auv_mj.model.geometry.VehicleGeometry.appendages`, on the hull at home when
    the model has no such body); weight is MuJoCo's gravity on every body;
  - **currents**: everything above uses the water velocity at the hull origin, except
    that with a current sheared with depth each crossflow strip adds the shear at its
    own depth along the (pitched) hull, and the screw and duct use the water at the
    screw's depth;
  - **Froude-Krylov**: in a current that accelerates (``Current.amplitude``, or shear
    with a vertical component), rho V times the water's acceleration at the centre of
    buoyancy, with the ``current`` switch;
  - **screw**: Wageningen B-series thrust and torque (:class:`auv_mj.physics.propeller.BSeriesScrew`,
    four quadrants) from the screw's absolute spin and the axial water speed at the
    screw, Va = (1 - w) u_a; thrust T along the duct axis at the screw disc and
    the water torque -Q on the screw body, so that the drive's reaction reaches the hull
    through the shaft motor (paper 3.6); the thrust deduction as the hull's added
    resistance t T along the hull axis, for T > 0 (docs/fidelity.md);
  - **duct**: the finned duct's counter-torque from the swirl the screw leaves, by blade
    elements on the stator fins (docs/physics.md 5), with the nozzle's skin friction; the side
    force and drag of a duct tilted to the flow (a ring wing); both act on the duct
    body, so they load the wrist and its servos.

The force computation is :func:`hull_wrench` and friends: pure functions of a
:class:`PlantCoefficients` object and the state, so a compiled version can replace
them and be checked against them.

Frames: world z up; hull body frame FLU. Body wrenches are [X Y Z K M N] about the
hull frame origin. Units SI.
"""

from __future__ import annotations

import dataclasses
import math

import mujoco
import numpy as np

from auv_mj.base.params import VehicleParams
from auv_mj.model import names as N
from auv_mj.model.geometry import VehicleGeometry
from auv_mj.physics import hull as hydro
from auv_mj.physics.forces import (
    CASCADE_ITERATIONS,
    CASCADE_TOL,
    VX_MIN,
    PlantCoefficients,
    disk_axial_flow,
    duct_fin_torque,
    hull_wrench,
    ring_wing_force,
)
from auv_mj.physics.water import Environment

__all__ = [
    "HydroHook",
]


# --------------------------------------------------------------------------------------
# Coefficients: every number the force model uses, derived once
# --------------------------------------------------------------------------------------


# --------------------------------------------------------------------------------------
# Pure force functions
# --------------------------------------------------------------------------------------


# --------------------------------------------------------------------------------------
# The hook
# --------------------------------------------------------------------------------------
def _hull_block_csr(m: mujoco.MjModel, dof0: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Positions in ``d.M`` (CSR, lower triangle) of the 6x6 block of dofs dof0..dof0+5."""
    ks, rows, cols = [], [], []
    for i in range(6):
        row = dof0 + i
        adr, nnz = int(m.M_rowadr[row]), int(m.M_rownnz[row])
        colind = m.M_colind[adr : adr + nnz]
        for j in range(i + 1):
            hits = np.flatnonzero(colind == dof0 + j)
            if len(hits) != 1:
                raise RuntimeError("hull mass-matrix block is not dense (simple body?)")
            ks.append(adr + int(hits[0]))
            rows.append(i)
            cols.append(j)
    return np.array(ks), np.array(rows), np.array(cols)


_TWO_PI = 2.0 * math.pi


class HydroHook:
    """Applies the hydrodynamic, restoring and propulsive forces of one simulator.

    Register it with :meth:`auv_mj.plant.simulator.Simulator.add_hook` (the simulator does so when
    it is given an :class:`~auv_mj.physics.water.Environment`), or with
    :func:`auv_mj.plant.hooks.register` for a model built elsewhere (``build_spec``).

    Args:
        model: the compiled vehicle model (full, clamped or hull-only).
        params: the vehicle parameters it was built from.
        environment: switches and current.
        geometry: the vehicle geometry (built from ``params`` if None).
        added_mass: a symmetric (6, 6) body-frame added-mass matrix about the hull
            origin, replacing Imlay's spheroid.
        native: run the compiled implementation (:mod:`auv_mj.plant.native`) of the
            same computation: None (default) when it is available, True always (raise
            if it cannot be built), False never (this module's Python, the reference).

    Attributes:
        coefficients: the :class:`PlantCoefficients`.
        environment: switches and current.
        terms: the last computed terms, for logging: name -> array (body-frame hull
            wrenches [X Y Z K M N]; screw thrust/torque and duct torque as scalars).
    """

    def __init__(
        self,
        model: mujoco.MjModel,
        params: VehicleParams,
        environment: Environment,
        *,
        geometry: VehicleGeometry | None = None,
        added_mass: np.ndarray | None = None,
        native: bool | None = None,
    ):
        m = model
        self.environment = environment
        self.switches = environment.switches
        self.current = environment.current
        geo = geometry or VehicleGeometry.from_params(params)
        c = PlantCoefficients.from_params(params, geo)
        if added_mass is not None:
            MA = np.asarray(added_mass, dtype=float)
            if MA.shape != (6, 6) or not np.allclose(MA, MA.T, atol=1e-12 * np.abs(MA).max()):
                raise ValueError("added_mass: expected a symmetric 6x6 matrix")
            if np.linalg.eigvalsh(MA).min() < -1e-12 * np.abs(MA).max():
                raise ValueError("added_mass: expected a positive semi-definite matrix")
            c = dataclasses.replace(c, added_mass=0.5 * (MA + MA.T))
        self.coefficients = c

        def body(name):
            return mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, name)

        def site(name):
            return mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, name)

        self.hull = body(N.HULL)
        self.clamped = not any(
            m.jnt_type[j] == mujoco.mjtJoint.mjJNT_FREE and m.jnt_bodyid[j] == self.hull
            for j in range(m.njnt)
        )
        self.screw, self.duct = body(N.SCREW), body(N.DUCT)
        self.screw_site, self.duct_site = site(N.SCREW_CENTRE), site(N.DUCT_CENTRE)
        self.has_propulsor = self.screw >= 0 and self.duct >= 0
        if not self.clamped:
            k, i, j = _hull_block_csr(m, 0)
            self._M_slots, self._M_flat = k, i * 6 + j
        self._MA11, self._MA12 = c.added_mass[:3, :3].copy(), c.added_mass[:3, 3:].copy()
        self._MA22 = c.added_mass[3:, 3:].copy()
        self._MA_lin = c.added_mass[:, :3].copy()
        self._still = not self.switches.current or self.current == type(self.current)()
        self._sheared = not self._still and any(self.current.shear)
        # The appendages' own buoyancy on their bodies; in a model without them (the
        # hull alone) it joins the hull's, at their home positions.
        b_hull = c.rho * c.gravity * c.volume
        self._appendages, lump, lump_moment = [], 0.0, np.zeros(3)
        volumes = {name: float(v) for name, (v, _) in getattr(geo, "appendages", {}).items()}
        placed = []  # (body id, volume, centroid): the `appendages` property
        for name, b_app, centroid, home in c.appendages:
            bid = body(name)
            if bid >= 0:
                self._appendages.append((bid, float(b_app), tuple(float(x) for x in centroid)))
                placed.append((bid, volumes[name], self._appendages[-1][2]))
            else:
                lump += b_app
                lump_moment += b_app * np.asarray(home)
        self._placed = tuple(placed)
        self._buoyancy = b_hull + lump
        self._buoy_cob = (b_hull * np.asarray(c.cob) + lump_moment) / self._buoyancy
        self._displaced_mass = c.rho * c.volume  # kg, for the Froude-Krylov force
        self._terms: dict[str, object] = {}  # [native] behind the `terms` property
        self._native, self._native_model = None, m  # [native]
        self.use_native(native)

    @property
    def buoyancy(self) -> float:
        """The buoyancy the hook applies on the hull (N): rho g V of the hull's mesh,
        plus the appendages' when the model has no bodies of their own for them."""
        return self._buoyancy

    @property
    def centre_of_buoyancy(self) -> np.ndarray:
        """Where that buoyancy acts, hull frame (m)."""
        return self._buoy_cob.copy()

    @property
    def appendages(self) -> tuple[tuple[int, float, tuple[float, float, float]], ...]:
        """The bodies that carry buoyancy of their own (``[hydro] appendage_buoyancy``;
        empty with it off, or in a model without the wrist bodies): (body id, displaced
        volume V (m^3), the centroid of that volume in the body's frame (m)) each. With
        the ``restoring`` switch on the hook applies rho g V up (world) at that centroid;
        the wrist servo's load feed-forward (``_Loop._load_torque``) models the same."""
        return self._placed

    def configure_model(self, model: mujoco.MjModel) -> None:
        """Set what the switches decide inside the model itself: with ``restoring``
        off, MuJoCo's gravity too (weight and buoyancy go together). The owner of the
        model calls this once (:class:`~auv_mj.plant.simulator.Simulator` does); the hook never
        edits a model behind its owner's back."""
        if not self.switches.restoring:
            model.opt.gravity[:] = 0.0

    # ---- [native] the compiled implementation (auv_mj/_hydro_c/hydro.c) --------------
    @property
    def native(self) -> bool:
        """[native] Whether ``__call__`` runs the compiled implementation."""
        return self._native is not None

    def use_native(self, native: bool | None = True) -> bool:
        """[native] Switch ``__call__`` to the compiled implementation, or back.

        Args:
            native: True: compiled (raises :class:`auv_mj.plant.native.NativeUnavailable`
                if it cannot be built or ``AUV_MJ_NO_NATIVE`` is set); None: compiled if
                available (one warning per process if it is not); False: Python.

        Returns:
            Whether the compiled implementation is now in use. It runs on the
            parameters packed now (:meth:`pack`). The switch is one assignment (a step
            running meanwhile, e.g. a ``mujoco.rollout`` thread, uses the old or the new
            implementation, never neither); when it raises, nothing changed.
        """
        from auv_mj.plant import native as hydro_native

        new = None
        if native is not False:
            prm, iprm = self.pack()
            new = hydro_native.native_for(
                prm, iprm, required=native is True, model=self._native_model
            )
            if new is not None:
                lay = hydro_native.layout().terms
                self._calls_slot = lay["CALLS"][0]
                self._term_slots = tuple(
                    (key, *lay[key.upper()]) for key in self._term_keys()
                )
        self._native = new
        from auv_mj.plant import hooks

        hooks._hook_changed(self)  # the C dispatcher's table follows the switch
        return self._native is not None

    def native_entry(self):
        """[native] The compiled hook as :mod:`auv_mj.plant.hooks`' C dispatcher calls it (a
        :class:`auv_mj.plant.native.NativeEntry`), or None when ``__call__`` runs Python
        (or a subclass overrides it): then the dispatcher calls this hook from Python."""
        if self._native is None or type(self).__call__ is not HydroHook.__call__:
            return None
        return self._native.entry

    def _term_keys(self) -> list[str]:
        """[native] The keys the Python path fills in ``terms`` (fixed by the switches)."""
        sw, keys = self.switches, []
        if not self.clamped:
            keys += [k for k, on in (
                ("added_mass_frame", sw.added_mass),
                ("added_mass_coriolis", sw.added_mass_coriolis),
                ("hull_viscous", sw.drag or sw.lift),
                ("buoyancy", sw.restoring),
                ("froude_krylov", not self._still),
            ) if on]
        if self.has_propulsor and (sw.propeller or sw.duct_torque or sw.duct_forces):
            keys += ["screw_thrust", "screw_torque"]
            if sw.duct_torque or sw.duct_forces:
                keys += ["duct_torque", "duct_force"]
        return keys

    @property
    def terms(self) -> dict:
        """The last computed terms (see the class docstring). [native]: built from the
        compiled hook's raw array on access, so that a call stays cheap."""
        if self._native is None:
            return self._terms
        raw = self._native.terms
        if raw[self._calls_slot] == 0.0:
            return {}
        return {
            key: float(raw[o]) if n == 1 else raw[o:o + n].tolist()
            for key, o, n in self._term_slots
        }

    def pack(self) -> tuple[np.ndarray, np.ndarray]:
        """[native] This hook's parameters as the flat arrays of the compiled hook:
        ``prm`` (float64) and ``iprm`` (int32), laid out as ``_hydro_c/layout.h`` says."""
        import inspect

        from auv_mj.plant import native as hydro_native

        c, sw, cur, s = self.coefficients, self.switches, self.current, self.coefficients.screw
        f = c.length / c.diameter
        re_min = inspect.signature(hydro.hoerner_axial_cd).parameters["re_min"].default
        MA = c.added_mass
        values = {
            "RHO": c.rho, "NU_WATER": c.nu_water, "BUOYANCY": self._buoyancy, "COB": c.cob,
            "BUOY_COB": self._buoy_cob,
            "MA": MA, "MA_SYM": MA + MA.T,
            # hydro.hoerner_axial_cd: Cf(Re) times this form factor (same expression)
            "LENGTH": c.length, "RE_MIN": re_min,
            "HOERNER_FORM": 3.0 * f + 4.5 / math.sqrt(f) + 21.0 / (f * f),
            "FRONTAL_AREA": c.frontal_area, "ROLL_K": c.roll_k, "ROLL_RADIUS": c.roll_radius,
            "BASE_AREA": c.base_area, "STERN_X": c.stern_x,
            # BSeriesScrew.thrust_torque and its precomputed four-quadrant join
            "SCREW_D": s.diameter, "J_MAX": s.j_max,
            "KT_POLY": s._kt_poly, "KQ_POLY": s._kq_poly,
            "KT_CONST": 0.0 if s.kt_constant is None else float(s.kt_constant),
            "KQ_CONST": 0.0 if s.kq_constant is None else float(s.kq_constant),
            "ONE_MINUS_W": 1.0 - s.wake_fraction, "THRUST_DEDUCTION": c.thrust_deduction,
            "BETA_MAX": s._beta_max, "S0": s._s0, "D1": s._d1,
            "FQ_RE": s._fq_matrix.real, "FQ_IM": s._fq_matrix.imag,
            # duct_fin_torque, disk_axial_flow, ring_wing_force
            "DISK_AREA": c.screw_disk_area, "FIN_COUNT": c.fin_count,
            "FIN_PITCH": c.fin_pitch, "FIN_TAN_PITCH": math.tan(c.fin_pitch),
            "FIN_LIFT_SLOPE": c.fin_lift_slope,
            "FIN_STALL": c.fin_stall, "FIN_CD0": c.fin_cd0, "FLAT_PLATE_CN": c.flat_plate_cn,
            "VX_MIN": VX_MIN, "CASCADE_TOL": CASCADE_TOL, "DUCT_RADIUS": c.duct_radius,
            "ANNULUS": c.duct_radius**2 - c.hub_radius**2,
            "SKIN_K_OVER_R": c.duct_skin_k / c.duct_radius,
            "DUCT_REF_AREA": c.duct_ref_area, "DUCT_LIFT_SLOPE": c.duct_lift_slope,
            "DUCT_DRAG_K": c.duct_drag_k,
            # environment.Current
            "CUR_VEL": cur.velocity, "CUR_SHEAR": cur.shear,
            "CUR_AMP": cur.amplitude, "CUR_PERIOD": cur.period,
            "DISPLACED_MASS": self._displaced_mass,
        }
        if not self.clamped:
            ii, jj = np.tril_indices(6)  # rows 0..5, columns 0..row, as hydro.c walks
            if not np.array_equal(self._M_flat, ii * 6 + jj):
                raise RuntimeError("unexpected order of the hull's CSR slots")
            slots = self._M_slots
        else:
            slots = np.zeros(21, dtype=int)
        ints = {
            "HULL": self.hull, "SCREW": self.screw, "DUCT": self.duct,
            "SCREW_SITE": self.screw_site, "DUCT_SITE": self.duct_site,
            "CLAMPED": self.clamped, "HAS_PROPULSOR": self.has_propulsor, "STILL": self._still,
            "SW_ADDED_MASS": sw.added_mass, "SW_ADDED_MASS_CORIOLIS": sw.added_mass_coriolis,
            "SW_DRAG": sw.drag, "SW_LIFT": sw.lift, "SW_RESTORING": sw.restoring,
            "SW_PROPELLER": sw.propeller, "SW_DUCT_TORQUE": sw.duct_torque,
            "SW_DUCT_FORCES": sw.duct_forces,
            "KT_CONST_ON": s.kt_constant is not None, "KQ_CONST_ON": s.kq_constant is not None,
            "N_STRIPS": c.strip_x.size, "N_FINS": c.fin_r.size,
            "CASCADE_ITERATIONS": CASCADE_ITERATIONS, "N_APP": len(self._appendages),
            "M_SLOTS": slots,
        }
        half_sigma = np.array([hs for _, _, hs, _ in c.fin_stations])
        tail = {"STRIP_X": c.strip_x, "STRIP_K": c.strip_k, "FIN_R": c.fin_r, "FIN_DR": c.fin_dr,
                "FIN_HALF_SIGMA": half_sigma, "FIN_KW": c.fin_kw,
                "APP_ID": [float(a[0]) for a in self._appendages],
                "APP_B": [a[1] for a in self._appendages],
                "APP_C": [x for a in self._appendages for x in a[2]]}
        return hydro_native.flatten(values, ints, tail)
    # ---- [native] end --------------------------------------------------------------------

    def current_at(self, d: mujoco.MjData) -> tuple[tuple, tuple]:
        """The current's velocity and its rate along the hull's path, world frame."""
        if self._still:
            return (0.0, 0.0, 0.0), (0.0, 0.0, 0.0)
        depth = -float(d.xpos[self.hull][2])
        depth_rate = 0.0 if self.clamped else -float(d.qvel[2])
        return self.current.at(d.time, depth), self.current.rate(d.time, depth, depth_rate)

    def __call__(self, m: mujoco.MjModel, d: mujoco.MjData) -> None:
        if self._native is not None:  # [native] the compiled implementation
            self._native(m, d)
            return
        # Re-entrant: every scratch array and the terms dict belong to this call (a
        # multi-threaded rollout may call one hook for several MjData at once; the
        # dispatcher's Python calls interleave between bytecodes). The dict is
        # published at the end, one reference assignment.
        terms: dict[str, object] = {}
        vc, dvc = self.current_at(d)
        if not self.clamped:
            self._hull(m, d, vc, dvc, terms)
        if self.switches.restoring:
            # buoyancy rho g V up (world) at the centroid of each appendage's displacement
            for bid, b_app, (c0, c1, c2) in self._appendages:
                R = d.xmat[bid]
                x, y, z = d.xpos[bid].tolist()
                point = np.array([x + R[0] * c0 + R[1] * c1 + R[2] * c2,
                                  y + R[3] * c0 + R[4] * c1 + R[5] * c2,
                                  z + R[6] * c0 + R[7] * c1 + R[8] * c2])
                mujoco.mj_applyFT(m, d, np.array([0.0, 0.0, b_app]), np.zeros(3), point,
                                  bid, d.qfrc_passive)
        if self._sheared and self.has_propulsor:  # the water at the screw's own depth
            vc = self.current.at(d.time, -float(d.site_xpos[self.screw_site][2]))
        self._propulsion(m, d, vc, terms)
        self._terms = terms

    def _hull(self, m, d, vc, dvc, terms: dict) -> None:
        c, sw = self.coefficients, self.switches
        Rm = d.xmat[self.hull].reshape(3, 3)
        R0, R1, R2, R3, R4, R5, R6, R7, R8 = d.xmat[self.hull].tolist()
        x, y, z, p, q, r = d.qvel[0:6].tolist()
        # Body-frame velocity relative to the water: v_r = R^T (v_world - V_c).
        x -= vc[0]
        y -= vc[1]
        z -= vc[2]
        u = R0 * x + R3 * y + R6 * z
        v = R1 * x + R4 * y + R7 * z
        w = R2 * x + R5 * y + R8 * z
        nu_r = (u, v, w, p, q, r)
        f = [0.0] * 6
        if sw.added_mass:
            # M += T^T M_A T, T = blkdiag(R^T, I) (docs/mujoco.md section 3c).
            A = np.zeros((6, 6))
            A[:3, :3] = Rm @ self._MA11 @ Rm.T
            A[:3, 3:] = Rm @ self._MA12
            A[3:, :3] = A[:3, 3:].T
            A[3:, 3:] = self._MA22
            d.M[self._M_slots] += A.ravel()[self._M_flat]
            mujoco.mj_factorM(m, d)
            # M_A nu_r' = M_A T q'' - M_A[:, :3] (omega x v_r + R^T V_c'): move the known
            # part to the right-hand side.
            s0 = q * w - r * v + R0 * dvc[0] + R3 * dvc[1] + R6 * dvc[2]
            s1 = r * u - p * w + R1 * dvc[0] + R4 * dvc[1] + R7 * dvc[2]
            s2 = p * v - q * u + R2 * dvc[0] + R5 * dvc[1] + R8 * dvc[2]
            f_frame = (self._MA_lin @ (s0, s1, s2)).tolist()
            f = [a + b for a, b in zip(f, f_frame)]
            terms["added_mass_frame"] = f_frame
        if sw.added_mass_coriolis:
            f_ca = hydro.added_mass_coriolis_force(c.added_mass, nu_r).tolist()
            f = [a + b for a, b in zip(f, f_ca)]
            terms["added_mass_coriolis"] = f_ca
        if sw.drag or sw.lift:
            g = (0.0, 0.0)
            if self._sheared:
                # The strip at x along the hull is R6 x higher (R6 = z of the hull's
                # x axis), so it sees the current at depth - R6 x: the relative
                # velocity changes by R6 R^T dVc/ddepth per metre along the hull.
                s0, s1, s2 = self.current.depth_gradient(d.time)
                g = (R6 * (R1 * s0 + R4 * s1 + R7 * s2), R6 * (R2 * s0 + R5 * s1 + R8 * s2))
            f_v = hull_wrench(c, nu_r, drag=sw.drag, lift=sw.lift, shear=g)
            f = [a + b for a, b in zip(f, f_v)]
            terms["hull_viscous"] = f_v
        if sw.restoring:
            # Buoyancy rho g V up (world) at the centre of buoyancy: R^T e_z B.
            B = self._buoyancy
            fb0, fb1, fb2 = B * R6, B * R7, B * R8
            r0, r1, r2 = self._buoy_cob.tolist()
            f_b = [fb0, fb1, fb2, r1 * fb2 - r2 * fb1, r2 * fb0 - r0 * fb2, r0 * fb1 - r1 * fb0]
            f = [a + b for a, b in zip(f, f_b)]
            terms["buoyancy"] = f_b
        if not self._still:
            # Froude-Krylov: the pressure gradient that accelerates the water pushes the
            # displaced volume with it, rho V a_w at the centre of buoyancy, a_w the
            # water's own acceleration dVc/dt + (Vc . grad) Vc: Current.rate along the
            # water's (not the hull's) depth rate, -Vc_z. The force on a body in an
            # accelerating uniform stream is (rho V + M_A) dU/dt (Newman, Marine
            # Hydrodynamics, 1977, ch. 4; cited from memory); the M_A part is the
            # added-mass term above. Fossen's relative-velocity model assumes a constant
            # current and has no such term. With both, a neutrally buoyant body drifts
            # with an accelerating current (tests/test_hydrodynamics.py).
            depth = -float(d.xpos[self.hull][2])
            a0, a1, a2 = self.current.rate(d.time, depth, -vc[2])
            mv = self._displaced_mass
            g0 = mv * (R0 * a0 + R3 * a1 + R6 * a2)
            g1 = mv * (R1 * a0 + R4 * a1 + R7 * a2)
            g2 = mv * (R2 * a0 + R5 * a1 + R8 * a2)
            r0, r1, r2 = c.cob
            f_fk = [g0, g1, g2, r1 * g2 - r2 * g1, r2 * g0 - r0 * g2, r0 * g1 - r1 * g0]
            f = [a + b for a, b in zip(f, f_fk)]
            terms["froude_krylov"] = f_fk
        # Free joint: linear dofs take world forces, angular dofs body torques.
        X, Y, Z, K, M, Nn = f
        qf = d.qfrc_passive
        qf[0] += R0 * X + R1 * Y + R2 * Z
        qf[1] += R3 * X + R4 * Y + R5 * Z
        qf[2] += R6 * X + R7 * Y + R8 * Z
        qf[3] += K
        qf[4] += M
        qf[5] += Nn

    def _propulsion(self, m, d, vc, terms: dict) -> None:
        c, sw = self.coefficients, self.switches
        if not self.has_propulsor or not (sw.propeller or sw.duct_torque or sw.duct_forces):
            return
        xm = d.xmat[self.duct]
        n0, n1, n2 = float(xm[2]), float(xm[5]), float(xm[8])  # duct axis n (world)
        res = np.zeros(6)
        mujoco.mj_objectVelocity(m, d, mujoco.mjtObj.mjOBJ_SITE, self.screw_site, res, 0)
        _, _, _, a0, a1, a2 = res.tolist()
        w0, w1, w2 = d.cvel[self.screw][0:3].tolist()
        screw_spin = w0 * n0 + w1 * n1 + w2 * n2  # absolute, about n
        ua = (a0 - vc[0]) * n0 + (a1 - vc[1]) * n1 + (a2 - vc[2]) * n2
        va = c.screw.advance_speed(ua)
        thrust, torque = c.screw.thrust_torque(screw_spin / _TWO_PI, va, c.rho)
        terms["screw_thrust"] = thrust
        terms["screw_torque"] = torque
        if sw.propeller:
            # The screw's whole thrust along the duct axis, at the disc; the thrust
            # deduction is the hull's added resistance t T along the hull's own axis
            # (the screw's suction on the afterbody), ahead only (T > 0).
            mujoco.mj_applyFT(
                m, d, np.array([thrust * n0, thrust * n1, thrust * n2]),
                np.array([-torque * n0, -torque * n1, -torque * n2]),
                d.site_xpos[self.screw_site], self.screw, d.qfrc_passive,
            )
            if thrust > 0.0:
                hx = d.xmat[self.hull]
                k = -c.thrust_deduction * thrust
                mujoco.mj_applyFT(
                    m, d, np.array([k * float(hx[0]), k * float(hx[3]), k * float(hx[6])]),
                    np.zeros(3), d.xpos[self.hull], self.hull, d.qfrc_passive,
                )
        if not (sw.duct_torque or sw.duct_forces):
            return
        mujoco.mj_objectVelocity(m, d, mujoco.mjtObj.mjOBJ_SITE, self.duct_site, res, 0)
        o0, o1, o2, b0, b1, b2 = res.tolist()
        q_duct = 0.0
        if sw.duct_torque:
            thrust_in = thrust if sw.propeller else 0.0
            vx = disk_axial_flow(thrust_in, va, c.rho, c.screw_disk_area)
            q_duct = duct_fin_torque(
                c, torque if sw.propeller else 0.0, vx, o0 * n0 + o1 * n1 + o2 * n2
            )
        if sw.duct_forces:
            f_duct = ring_wing_force(c, (n0, n1, n2), (b0 - vc[0], b1 - vc[1], b2 - vc[2]))
        else:
            f_duct = [0.0, 0.0, 0.0]
        mujoco.mj_applyFT(
            m, d, np.array(f_duct), np.array([q_duct * n0, q_duct * n1, q_duct * n2]),
            d.site_xpos[self.duct_site], self.duct, d.qfrc_passive,
        )
        terms["duct_torque"] = q_duct
        terms["duct_force"] = f_duct
