"""One row of the time series per log period: states, commands, drive, trim,
screw, closure, current and force terms (SI units, angles in degrees; the column
names carry the unit).

:meth:`_Sampler.row` is the readable reference; the compiled loop's rows are written by
its C twin (``auv_mj/control/_c/row.c``, :class:`auv_mj.run.compiled.loop.CompiledRow`),
the same to the bit.

The rows go into a :class:`SeriesStore` as they are sampled, which holds a bounded
number of them in memory and streams the rest to disk (and, in a run folder, to
``timeseries.csv``): a run's memory does not grow with its duration.
"""

from __future__ import annotations

import math
import os
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import mujoco
import numpy as np

from auv_mj.base import frames
from auv_mj.base.frames import angle_deg, hull_angles, wrap_deg
from auv_mj.base.units import RPM
from auv_mj.control import guidance as gd
from auv_mj.control.drive import WristDrive
from auv_mj.control.guidance.analysis import RowStore
from auv_mj.control.planner import AxisPlaneError
from auv_mj.kinematics.kernels import condition_number
from auv_mj.model import names as N
from auv_mj.plant.simulator import Simulator
from auv_mj.run.metrics import GUIDANCE_COLUMNS
from auv_mj.run.schema import Scenario


class SeriesStore(RowStore):
    """The time series' rows as they are sampled, in bounded memory (a
    :class:`auv_mj.control.guidance.analysis.RowStore` with column names).

    Args:
        columns: the column names, one per value of a row.
        csv: also write the rows to this CSV file as they leave memory (a block at a
            time; :func:`auv_mj.run.runner.write_csv`'s format: the header, then each
            value's shortest round-trip decimal form), complete once :meth:`seal`
            has run.
        directory: where the spill file goes (default: the system's temporary folder).
        spill_rows: rows held in memory before the store streams to its spill file (0:
            from the first block; default :attr:`RowStore.SPILL_ROWS`).
        block_rows: rows per block (default :attr:`RowStore.BLOCK_ROWS`).
    """

    def __init__(self, columns: list[str], *, csv: str | os.PathLike | None = None,
                 directory: str | os.PathLike | None = None, spill_rows: int | None = None,
                 block_rows: int | None = None):
        super().__init__(len(columns), directory=directory, spill_rows=spill_rows,
                         block_rows=block_rows)
        self.columns = list(columns)
        self._csv = None
        if csv is not None:
            # open while rows arrive: closed by seal() or close()
            self._csv = Path(csv).open("w", encoding="utf-8", newline="\n")  # noqa: SIM115
            self._csv.write(",".join(self.columns) + "\n")
            self._csv.flush()

    def _emit(self, block: np.ndarray) -> None:
        if self._csv is not None:
            self._csv.write("".join(",".join(map(repr, row)) + "\n" for row in block.tolist()))
            self._csv.flush()  # on disk a block at a time, also if the run dies

    def seal(self) -> np.ndarray:
        out = super().seal()
        if self._csv is not None:
            self._csv.close()
            self._csv = None
        return out

    def close(self) -> None:
        """Write out what is held (the CSV complete as far as the rows go) and let the
        files go."""
        if self._csv is not None:
            try:
                self.seal()
            finally:
                if self._csv is not None:
                    self._csv.close()
                    self._csv = None
        super().close()

    def series_chunks(self, rows: int | None = None) -> Iterator[dict[str, np.ndarray]]:
        """Column name -> 1-D array, at most ``rows`` samples at a time, in time order."""
        for a in self.chunks(rows):
            yield {c: a[:, i] for i, c in enumerate(self.columns)}

    def __getstate__(self) -> dict:
        return super().__getstate__() | {"columns": self.columns}

    def __setstate__(self, state: dict) -> None:
        super().__setstate__(state)
        self.columns = state["columns"]
        self._csv = None


@dataclass
class Simulation:
    """What :func:`simulate` returns.

    ``data`` holds every sample: an ordinary array while the run's rows stayed in
    memory (up to :attr:`RowStore.SPILL_ROWS` of them by default, and the CLI's runs
    stream from the start), else a read-only memory map of the spill file, which
    costs memory only where it is read. :meth:`chunks` reads the series back in
    bounded pieces; ``store`` is the :class:`SeriesStore` the rows went into.
    """

    columns: list[str]
    groups: dict[str, str]
    data: np.ndarray  # (samples, columns)
    warnings: list[str]
    loop_wall_s: float
    hydro_hooks: int
    control_ticks: int
    saturated_ticks: int
    mission_log: gd.MissionLog | None = None  # guided runs: one row per guidance period
    stopped_at_s: float | None = None  # the run ended with the mission (stop_when_done)
    store: SeriesStore | None = field(default=None, repr=False, compare=False)

    @property
    def samples(self) -> int:
        """The number of rows."""
        return int(self.data.shape[0])

    def series(self) -> dict[str, np.ndarray]:
        """Column name -> 1-D array (views of ``data``)."""
        return {c: self.data[:, i] for i, c in enumerate(self.columns)}

    def chunks(self, rows: int | None = None) -> Iterator[dict[str, np.ndarray]]:
        """Column name -> 1-D array, at most ``rows`` samples at a time (default
        :attr:`RowStore.CHUNK_ROWS`), in time order: fresh arrays read from the store,
        so memory stays bounded however long the run."""
        if self.store is not None and len(self.store) == self.samples:
            yield from self.store.series_chunks(rows)
            return
        size = max(1, int(rows or RowStore.CHUNK_ROWS))
        for i in range(0, self.samples, size):
            a = np.array(self.data[i:i + size])
            yield {c: a[:, j] for j, c in enumerate(self.columns)}

    def __getstate__(self) -> dict:
        # a memory map and a spill file do not travel: the rows themselves do
        state = dict(self.__dict__)
        state["data"] = np.array(self.data)
        state["store"] = None
        return state


def _force_columns(terms: dict[str, Any]) -> list[tuple[str, str, int]]:
    """(column, key, index) for each component of ``force_terms()``'s entries.

    The simulator's ``force_terms()`` returns name -> scalar or array, in SI units. A
    6-vector is a wrench [X Y Z K M N] (columns ``force_<name>_fx_n`` ...
    ``_mz_nm``), a 3-vector a force (``_x_n``, ``_y_n``, ``_z_n``), a scalar a force
    in N, or a torque in N m when its name contains ``torque``; other lengths get
    ``_<index>`` without a unit. The columns are fixed by the first call.
    """
    cols = []
    for key, value in terms.items():
        n = int(np.size(value))
        if n == 6:
            names = ["fx_n", "fy_n", "fz_n", "mx_nm", "my_nm", "mz_nm"]
        elif n == 3:
            names = ["x_n", "y_n", "z_n"]
        elif n == 1:
            names = ["nm" if "torque" in key else "n"]
        else:
            names = [str(i) for i in range(n)]
        for i, suffix in enumerate(names):
            cols.append((f"force_{key}_{suffix}", key, i))
    return cols


_BODY_WRIST = frames.R_BODY_WRIST.reshape(-1).tolist()


def _thrust_angles(R) -> tuple[float, float, float]:
    """:func:`auv_mj.base.frames.thrust_angles` of a platform orientation in W (3x3
    nested floats), with ``R_BODY_WRIST R R_BODY_WRIST^T`` in scalar sums left to right
    (the compiled row repeats them, auv_mj/control/_c/row.c)."""
    B = _BODY_WRIST
    X = [[B[3 * i] * R[0][j] + B[3 * i + 1] * R[1][j] + B[3 * i + 2] * R[2][j]
          for j in range(3)] for i in range(3)]
    Rb = [[X[i][0] * B[3 * j] + X[i][1] * B[3 * j + 1] + X[i][2] * B[3 * j + 2]
           for j in range(3)] for i in range(3)]
    return frames.thrust_angles_body(np.array(Rb))


class _Sampler:
    """Reads one time-series row from the simulator and the loop's state."""

    def __init__(self, sim: Simulator, scenario: Scenario):
        m = sim.model
        self.sim = sim
        self.env = sim.environment
        self.hull = sim.body_ids[N.HULL]

        def dof(name):
            return int(m.jnt_dofadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, name)])

        self.screw_dof = sim._vadr[N.SCREW_JOINT]
        self.force_terms = getattr(sim, "force_terms", None)
        if not callable(self.force_terms):
            self.force_terms = None
        self.force_cols = _force_columns(self.force_terms()) if self.force_terms else []
        self.plane_error = AxisPlaneError()
        self.platform = sim.body_ids[N.WRIST_PLATFORM]
        self.columns: list[tuple[str, str]] = (
            [("t_s", "time")]
            + [(c, "pose") for c in ("hull_x_m", "hull_y_m", "hull_z_m", "depth_m",
                                     "roll_deg", "pitch_deg", "heading_deg")]
            + [(c, "velocity") for c in ("hull_u_m_s", "hull_v_m_s", "hull_w_m_s",
                                         "hull_p_rad_s", "hull_q_rad_s", "hull_r_rad_s",
                                         "speed_m_s")]
            + [(c, "thrust") for c in (
                "cmd_delta_r_deg", "cmd_delta_d_deg", "cmd_duct_spin_rpm", "cmd_spin_deg",
                "ref_delta_r_deg", "ref_delta_d_deg", "saturated",
                "delta_r_deg", "delta_d_deg", "spin_deg", "thrust_error_deg",
                "axis_error_deg", "axis_lag_deg", "desired_axis_error_deg",
                "thrust_axis_x", "thrust_axis_y", "thrust_axis_z")]
            + [(c, "planner") for c in ("condition_number", "achieved_condition_number",
                                        "tilt_limited", "dexterity_limited",
                                        "rate_limited", "mission_lag_s", "wrist_pace")]
            + [(f"theta{i}_{q}", "wrist") for q in ("rad", "ref_rad", "rate_rad_s", "error_rad")
               for i in (1, 2, 3)]
            + [(c, "drive") for c in WristDrive.signal_names()]
            + [(c, "trim") for c in ("trim_spin_rpm", "trim_ff_rpm", "trim_fb_rpm",
                                     "duct_rate_rpm")]
            + [(c, "screw") for c in ("cmd_screw_rpm", "screw_cmd_rad_s", "screw_speed_rad_s",
                                      "screw_rel_speed_rad_s", "screw_motor_torque_nm")]
            + [(c, "closure") for c in ("closure_leg2_rad", "closure_leg3_rad",
                                        "closure_wrist_rad", "closure_drive_rad")]
            + [(c, "current") for c in ("current_x_m_s", "current_y_m_s", "current_z_m_s")]
            + [(c, "forces") for c, _, _ in self.force_cols]
        )
        self.guided = scenario.guided is not None
        if self.guided:  # after the force terms: cross_track_m may be NaN
            self.columns += [(c, "guidance") for c in GUIDANCE_COLUMNS]
        self.towed = scenario.tow is not None
        if self.towed:
            self.columns += [("tow_force_n", "tow")]
        self.noisy = any(v > 0.0 for v in scenario.sensors.values())
        if self.noisy:  # what the trim read (the guidance's readings are its own)
            self.columns += [(c, "sensors") for c in ("meas_roll_deg", "meas_roll_rate_deg_s",
                                                      "meas_u_m_s")]

    def store(self, recorder=None) -> SeriesStore:
        """The store the rows go into: ``recorder.series_store(columns)`` where the
        recorder offers one (the runner's, which streams into the run folder), else a
        :class:`SeriesStore` of the default size."""
        make = getattr(recorder, "series_store", None)
        if callable(make):
            return make(self.columns)
        return SeriesStore([c for c, _ in self.columns])

    def current(self, t: float, depth: float) -> tuple[float, float, float]:
        env = self.env
        if env is None or not env.switches.current:
            return (0.0, 0.0, 0.0)
        return env.current.at(t, depth)

    def row(self, loop) -> list[float]:
        """The row of the data's state and the loop's (a :class:`auv_mj.run.loop._Loop`,
        or anything that answers the same names: the compiled loop's rows come from
        its C twin, :class:`auv_mj.run.compiled.loop.CompiledRow`, the same to the bit).

        The 3-vector and 3x3 products are scalar sums in index order, as the C row
        forms them (numpy's matmul, dot and norm round as BLAS does)."""
        sim, d = self.sim, self.sim.data
        t = float(d.time)
        pos, R, v_world, w_body = sim.hull_state()
        roll, pitch, heading = hull_angles(R)
        h = R.reshape(-1).tolist()
        v = v_world.tolist()
        v_body = [h[i] * v[0] + h[3 + i] * v[1] + h[6 + i] * v[2] for i in range(3)]
        Rp = sim.platform_rotation()
        Rl = Rp.tolist()
        dr, dd, spin = _thrust_angles(Rl)
        n = (Rl[0][2], Rl[1][2], Rl[2][2])
        sp = loop.setpoint
        if sp is not None:
            # the commanded axis at this instant (the set-point is at most a control
            # period old: continue it at its rate)
            rate = sp.axis_rate
            x = (sp.R[:, 2] + rate * (t - sp.t)).tolist()
            norm = math.sqrt(x[0] * x[0] + x[1] * x[1] + x[2] * x[2])
            n_ref = [x[0] / norm, x[1] / norm, x[2] / norm]
            n_des = sp.R_desired[:, 2]
            ref_angles = _thrust_angles(sp.R.tolist())
            flags = (sp.condition, condition_number(sim.wrist, sim.wrist_angles, Rp),
                     float(sp.tilt_limited), float(sp.dexterity_limited),
                     float(sp.rate_limited), sp.t - sp.mission_time, sp.speed)
        else:
            n_ref, rate, n_des = loop.R_ref[:, 2], (0.0, 0.0, 0.0), loop.R_ref[:, 2]
            ref_angles = loop.ref_angles
            flags = (math.nan, math.nan, 0.0, 0.0, 0.0, 0.0, 1.0)
        err = angle_deg(n_ref, n)
        perp, along = self.plane_error(n_ref, rate, n)
        if sp is not None:  # the set-points at this instant, continued as the axis is
            dt = t - sp.t
            theta_ref = sp.theta + sp.rate * dt + 0.5 * sp.accel * dt * dt
        else:
            theta_ref = loop.theta_ref
        axis = sim.thrust_axis_world()
        duct_rate = loop.duct_rate() / RPM
        trim = loop.trim_out
        theta = sim.wrist_angles
        rates = sim.wrist_rates
        closure = sim.closure_angles()
        depth = -float(pos[2])
        row = [
            t, float(pos[0]), float(pos[1]), float(pos[2]), depth, roll, pitch, heading,
            *v_body, *[float(x) for x in w_body],
            math.sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]),
            loop.cmd["delta_r_deg"], loop.cmd["delta_d_deg"], loop.cmd["duct_spin_rpm"],
            float(wrap_deg(math.degrees(loop.spin))),
            math.degrees(ref_angles[0]), math.degrees(ref_angles[1]),
            1.0 if loop.saturated else 0.0,
            math.degrees(dr), math.degrees(dd), math.degrees(spin), err,
            perp, along, angle_deg(n_des, n),
            *axis.tolist(),
            *flags,
            *theta.tolist(), *theta_ref.tolist(), *rates.tolist(),
            *(theta_ref - theta).tolist(),
            *loop.drive.signals().values(),
            *((trim.spin_rate / RPM, trim.feedforward / RPM, trim.feedback / RPM)
              if trim is not None else (0.0, 0.0, 0.0)),
            duct_rate,
            loop.cmd["screw_rpm"], loop.cmd["screw_rpm"] * RPM,
            sim.shaft_speed(), float(d.qvel[self.screw_dof]),
            sim.screw_motor_torque(),
            float(closure[0]), float(closure[1]), float(max(closure[0], closure[1])),
            float(closure[2]),
            *self.current(t, depth),
        ]
        if self.force_cols:
            row += self.force_values()
        if self.guided:
            row.extend(self.guidance_row(loop))
        if self.towed:
            row.append(loop.tow_force)
        if self.noisy:
            row += self.sensor_row(loop)
        return row

    def force_values(self) -> list[float]:
        """The force-term columns of the hook's last call (NaN where a term is missing)."""
        terms = self.force_terms()
        flat: dict[str, list | None] = {}  # each term flattened once per row
        out = []
        for _, key, i in self.force_cols:
            if key not in flat:
                value = terms.get(key)
                flat[key] = np.ravel(value).tolist() if value is not None else None
            values = flat[key]
            out.append(float(values[i]) if values is not None else math.nan)
        return out

    @staticmethod
    def sensor_row(loop) -> list[float]:
        """What the trim read (deg, deg/s, m/s)."""
        r, p, u = loop.reading
        return [math.degrees(r), math.degrees(p), u]

    @property
    def compiled_twin(self) -> bool:
        """Whether the compiled row (:class:`auv_mj.run.compiled.loop.CompiledRow`) may
        stand for :meth:`row`: it repeats this class's own, so not where a subclass
        overrides it or it was replaced (a test's stand-in, which the run then logs)."""
        return type(self).row is _REFERENCE_ROW

    def finite_slices(self) -> tuple[slice, slice]:
        """The columns that must be finite in a meaningful state, as two slices: all
        but the force terms (NaN before the hook's first call) and the guidance (a
        cross-track error may be NaN)."""
        n, nf = len(self.columns), len(self.force_cols)
        ng = len(GUIDANCE_COLUMNS) if self.guided else 0
        head = n - nf - ng - int(self.towed) - 3 * int(self.noisy)
        return slice(0, head), slice(head + nf + ng, n)

    @staticmethod
    def guidance_row(loop) -> list[float]:
        cmd = loop.mission.last
        if cmd is None:
            return [math.nan] * len(GUIDANCE_COLUMNS)
        r = cmd.reference
        return [math.degrees(r.heading), r.depth, r.speed, math.degrees(cmd.pitch_d),
                r.cross_track, float(r.segment), float(r.survey), float(cmd.saturated),
                float(cmd.cone_limited), float(cmd.rate_limited), float(cmd.speed_limited),
                float(r.done)]


_REFERENCE_ROW = _Sampler.row  # what the compiled row repeats
