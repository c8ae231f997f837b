"""rerun recordings of a run (``recording.rrd``); rerun is imported only when used.

Entity paths (docs/conventions.md 2.4):

* ``world``: the scene, right-handed z up (``ViewCoordinates``, static);
* ``world/auv/<body>``: one per MJCF body (``hull``, ``wrist_proximal_1``, ...,
  ``wrist_platform``, ``duct``, ``screw``, ``shaft``, ``cross``, ``yoke``), its
  ``Mesh3D`` logged once (static) from :class:`auv_mj.model.geometry.VehicleGeometry`, the
  same trimesh meshes the MJCF uses, in the body frame, and its ``Transform3D`` over
  time from ``data.xpos`` / ``data.xquat`` (MuJoCo w, x, y, z -> rerun x, y, z, w);
* ``world/auv/thrust``: an arrow from the screw disc centre along
  ``Simulator.thrust_axis_world()``, ``THRUST_ARROW_M`` long at the drive's top speed
  and scaled with the shaft speed;
* ``world/current``: the water velocity at the hull, an arrow of 1 m per m/s drawn
  ``CURRENT_ARROW_LIFT_M`` above the hull origin;
* ``world/trajectory``: the hull origin's path, one line strip (static);
* ``world/plan/path`` and ``world/plan/waypoints``: a guided mission's planned path
  and its waypoints, at their depths (static; only when the run has them);
* ``plots/<group>/<signal>``: every column of the time series as scalars, grouped as
  in the runner (``pose``, ``velocity``, ``thrust``, ``wrist``, ``drive``, ``screw``,
  ``closure``, ``current``, ``forces``, ``guidance``), and the signals of
  :data:`DERIVED_PLOTS` (the shaft speed in rpm).

The default blueprint (:func:`default_blueprint`) shows the vehicle in 3D, a plan view
from above (track, planned path, waypoints), and one plot per quantity, each in one
unit: depth (m) and heading (deg) against their targets, roll and pitch (deg), speed
(m/s), thrust angles (deg), the screw speed (rpm), the actuator angles (rad) and the
loop-closure errors (rad); every other signal is in the entity tree.

One timeline, ``sim_time`` (a duration, seconds). Everything time-varying is sent
columnar with ``send_columns``, a block of samples at a time while the run goes (the
recorder copies the body poses and the row at the log rate, which is what keeps its
overhead small, and holds one block: its memory does not grow with the run); the
track, the planned path and the blueprint when it ends. The file is streamed without
its footer (the index of its chunks, which rerun's file sink would otherwise hold in
memory for the whole run) and given it when the recorder closes (:meth:`RerunRecorder.close`).
"""

from __future__ import annotations

import contextlib
import os
import tempfile
import warnings
from pathlib import Path

import numpy as np

from auv_mj.base.units import RPM
from auv_mj.model import names as N

__all__ = ["APPLICATION_ID", "CURRENT_ARROW_LIFT_M", "DERIVED_PLOTS", "PLOT_VIEWS",
           "THRUST_ARROW_M", "RerunRecorder", "default_blueprint", "entity_paths"]

APPLICATION_ID = "auv_mj"
THRUST_ARROW_M = 0.6  # m, thrust arrow length at drive.max_speed_rpm
CURRENT_ARROW_LIFT_M = 0.5  # m, the current arrow's origin above the hull origin

DERIVED_PLOTS = {"screw/shaft_rpm": ("screw_speed_rad_s", 1.0 / RPM)}
"""Plots computed from a column: entity below ``plots/`` -> (column, factor)."""

PLOT_VIEWS: tuple[tuple[str, str, tuple[str, ...]], ...] = (
    ("depth (m)", "m", ("pose/depth_m", "guidance/depth_d_m")),
    ("heading (deg)", "deg", ("pose/heading_deg", "guidance/heading_d_deg")),
    ("roll, pitch (deg)", "deg", ("pose/roll_deg", "pose/pitch_deg", "guidance/pitch_d_deg")),
    ("speed (m/s)", "m/s", ("velocity/speed_m_s", "velocity/hull_u_m_s",
                            "guidance/speed_d_m_s")),
    ("thrust angles (deg)", "deg", ("thrust/ref_delta_r_deg", "thrust/delta_r_deg",
                                    "thrust/ref_delta_d_deg", "thrust/delta_d_deg")),
    ("screw speed (rpm)", "rpm", ("screw/cmd_screw_rpm", "screw/shaft_rpm")),
    ("actuator angles (rad)", "rad", tuple(f"wrist/theta{i}_{q}" for q in ("rad", "ref_rad")
                                           for i in (1, 2, 3))),
    ("loop-closure error (rad)", "rad", tuple(f"closure/closure_{k}_rad"
                                              for k in ("leg2", "leg3", "wrist", "drive"))),
)
"""The blueprint's plots: (name, the one unit of its signals, signals below ``plots/``).
A target (``guidance/...``) shows only in guided runs."""


def default_blueprint(plan: tuple[np.ndarray, float] | None = None):
    """The vehicle in 3D and a plan view from above on the left, the plots of
    :data:`PLOT_VIEWS` (one unit each) in a grid on the right.

    Args:
        plan: (centre (3,), extent in m) of what the plan view should frame (the track
            and the planned path); None leaves the view's camera to the viewer.
    """
    import rerun.blueprint as rrb

    eye = None
    if plan is not None:
        centre, extent = np.asarray(plan[0], dtype=float), max(float(plan[1]), 2.0)
        eye = rrb.EyeControls3D(position=centre + [0.0, 0.0, 1.5 * extent],
                                look_target=centre, eye_up=[0.0, 1.0, 0.0])
    plots = [rrb.TimeSeriesView(name=name, origin="/plots",
                                contents=[f"/plots/{c}" for c in signals])
             for name, _, signals in PLOT_VIEWS]
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Vertical(
                rrb.Spatial3DView(name="vehicle", origin="/world"),
                rrb.Spatial3DView(name="plan view (from above)", origin="/world",
                                  contents=["/world/trajectory", "/world/plan/**",
                                            "/world/auv/**"], eye_controls=eye),
            ),
            rrb.Grid(*plots, grid_columns=2),
            column_shares=[2, 3],
        ),
        collapse_panels=True,
    )


def entity_paths(bodies, columns: dict[str, str], *, planned: bool = False) -> list[str]:
    """The entity paths a recording of these bodies and time-series columns has
    (``planned``: with a guided mission's planned path)."""
    out = ["/world", "/world/auv/thrust", "/world/current", "/world/trajectory"]
    out += [f"/world/auv/{b}" for b in bodies]
    if planned:
        out += ["/world/plan/path", "/world/plan/waypoints"]
    out += [f"/plots/{g}/{c}" for c, g in columns.items() if c != "t_s"]
    out += [f"/plots/{p}" for p, (c, _) in DERIVED_PLOTS.items() if c in columns]
    return sorted(out)


class RerunRecorder:
    """Streams a run into a rerun recording (``.rrd``) as it goes, in bounded memory.

    The recorder keeps :attr:`BLOCK` samples (the body poses and the time-series row
    of each, about 7 MB) and sends them, columnar, a block at a time (one chunk per
    entity: 136 for a guided run), waiting for the file's writer every
    :attr:`CHUNKS_IN_FLIGHT` chunks, so that no more are queued: the file grows with the
    run and the recorder does not. The track (``world/trajectory``, static) keeps at
    most :attr:`TRACK_POINTS` points: every sample while there are fewer, else every
    k-th (k doubling as needed) and the last.

    rerun's file sink, when it writes the file's footer (the manifest of every chunk,
    which ``RrdReader(path).store()`` and the viewer's random access read), keeps each
    chunk's entry in memory until it closes: the one part of a run's memory that grew
    with its duration (1.7 to 3.6 kB per chunk, some 20 MB per simulated hour at 50 Hz:
    docs/outputs.md, "Long runs"). So the stream is written without the footer and
    :meth:`close` copies it, chunk for chunk, into a file with one (about 1 s per
    100 MB), which replaces it: the same chunks, recording id and blueprint.
    :attr:`INDEX_WHILE_STREAMING` (True) streams with the footer as before, for
    comparison (``benchmarks/memory_flat.py --index-while-streaming``).

    Args:
        name: the scenario name (the recording's name in the viewer).
        path: the ``.rrd`` to stream to; without it (or before :meth:`start` names the
            columns' groups) the blocks wait in memory until :meth:`write`.
    """

    BLOCK = 4096
    TRACK_POINTS = 20000
    CHUNKS_IN_FLIGHT = 32
    INDEX_WHILE_STREAMING = False

    def __init__(self, name: str, path: str | Path | None = None):
        self.name = name
        self.path = Path(path) if path is not None else None
        self.samples = 0
        self.chunks_sent = 0  # send_columns calls: one chunk per entity and block
        self._groups: dict[str, str] | None = None
        self._rec = None
        self._done = False
        self._bodies: list[str] | None = None
        self._ids: np.ndarray | None = None
        self._site = -1
        self._names: list[str] | None = None
        self._n = 0
        self._waiting: list[tuple] = []  # blocks not sent yet (no stream open)
        self._lo = self._hi = None  # the track's extent (m)
        self._track = np.empty((0, 3))
        self._stride = 1
        self._last = None  # the last hull position
        self._blueprint = None  # sent at the end (write)

    def start(self, columns) -> None:
        """The time series' (column, group) pairs, before the first sample: from here
        on (with a path) the recording streams."""
        self._groups = dict(columns)

    def capture(self, sim, row, names) -> None:
        """Copy the body poses and the row at this sample (``row[0]`` is the time)."""
        if self._bodies is None:
            import mujoco

            self._bodies = [b for b in sim.geometry.bodies if b in sim.body_ids]
            self._ids = np.array([sim.body_ids[b] for b in self._bodies])
            self._site = mujoco.mj_name2id(sim.model, mujoco.mjtObj.mjOBJ_SITE, N.SCREW_CENTRE)
            self._names = list(names)
            self._max_speed = sim.params.drive.max_speed_rpm * RPM
            self._sim = sim
            self._new_block()
        d, i = sim.data, self._n
        self._rows[i] = row
        self._pos[i] = d.xpos[self._ids]
        self._quat[i] = d.xquat[self._ids]
        self._screw_at[i] = d.site_xpos[self._site]
        self._n += 1
        self.samples += 1
        if self._n == self.BLOCK:
            self._end_block()

    def _new_block(self) -> None:
        k, b = self.BLOCK, len(self._bodies)
        self._rows = np.empty((k, len(self._names)))
        self._pos = np.empty((k, b, 3))
        self._quat = np.empty((k, b, 4))
        self._screw_at = np.empty((k, 3))
        self._n = 0

    def _end_block(self) -> None:
        n = self._n
        if n == 0:
            return
        block = (self._rows[:n], self._pos[:n], self._quat[:n], self._screw_at[:n])
        self._keep_track(block[0])
        if self._rec is None and self.path is not None and self._groups is not None:
            self._open(self._sim)
        if self._rec is not None:
            self._send(*block)
        else:
            self._waiting.append(tuple(x.copy() for x in block))
        self._new_block()

    def flush(self) -> None:
        """Block until what was sent so far is written to the file."""
        if self._rec is not None:
            self._rec.flush()

    def held_bytes(self) -> int:
        """The bytes of the arrays the recorder holds (its block, the track, the blocks
        waiting for the stream)."""
        arrays = [getattr(self, k, None) for k in ("_rows", "_pos", "_quat", "_screw_at")]
        arrays += [self._track] + [x for block in self._waiting for x in block]
        return sum(a.nbytes for a in arrays if a is not None)

    def _column(self, rows: np.ndarray, name: str) -> np.ndarray:
        return rows[:, self._names.index(name)]

    def _keep_track(self, rows: np.ndarray) -> None:
        """The track's extent (exact) and its points (every k-th, bounded)."""
        hull = np.stack([self._column(rows, f"hull_{c}_m") for c in "xyz"], axis=1)
        lo, hi = hull.min(axis=0), hull.max(axis=0)
        self._lo = lo if self._lo is None else np.minimum(self._lo, lo)
        self._hi = hi if self._hi is None else np.maximum(self._hi, hi)
        first = self.samples - self._n  # the block's first sample index
        index = np.arange(first, first + len(hull))
        self._track = np.vstack([self._track, hull[index % self._stride == 0]])
        while len(self._track) > self.TRACK_POINTS:
            self._track = self._track[::2]  # the kept samples are multiples of the stride
            self._stride *= 2
        self._last = (self.samples - 1, hull[-1])

    def _open(self, sim) -> None:
        """Open the stream: the recording, the scene's coordinates, the static meshes."""
        import rerun as rr

        rec = rr.RecordingStream(APPLICATION_ID)
        if self.INDEX_WHILE_STREAMING:  # the sink indexes every chunk, in memory
            rec.save(str(self.path))
        else:  # no footer while streaming; close() adds it
            with _without_footer_warning():
                rec.save(str(self.path), write_footer=False)
        rec.send_recording_name(self.name)
        rec.log("world", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
        geometry = sim.geometry.bodies
        for b in self._bodies or []:
            g = geometry[b]
            mesh = g.mesh
            rec.log(
                f"world/auv/{b}",
                rr.Mesh3D(
                    vertex_positions=np.asarray(mesh.vertices, dtype=np.float32),
                    triangle_indices=np.asarray(mesh.faces, dtype=np.uint32),
                    vertex_normals=np.asarray(mesh.vertex_normals, dtype=np.float32),
                    albedo_factor=np.asarray(g.rgba, dtype=np.float32),
                ),
                static=True,
            )
        self._rec = rec
        for block in self._waiting:
            self._send(*block)
        self._waiting = []

    def _send(self, rows, pos, quat, screw_at) -> None:
        """One block of samples, columnar: the bodies, the arrows, every signal."""
        import rerun as rr

        rec = self._rec
        index = [rr.TimeColumn("sim_time", duration=rows[:, 0])]

        def send(entity: str, columns) -> None:  # one chunk
            if self.chunks_sent % self.CHUNKS_IN_FLIGHT == 0:
                rec.flush()  # the chunks sent before it written
            rec.send_columns(entity, indexes=index, columns=columns)
            self.chunks_sent += 1

        quat = quat[:, :, [1, 2, 3, 0]]  # wxyz -> xyzw
        for j, b in enumerate(self._bodies):
            send(f"world/auv/{b}",
                 rr.Transform3D.columns(translation=pos[:, j], quaternion=quat[:, j]))
        col = self._names.index
        axis = rows[:, [col(f"thrust_axis_{c}") for c in "xyz"]]
        scale = THRUST_ARROW_M * rows[:, col("screw_speed_rad_s")] / self._max_speed
        send("world/auv/thrust",
             rr.Arrows3D.columns(origins=screw_at, vectors=axis * scale[:, None]))
        hull = rows[:, [col(f"hull_{c}_m") for c in "xyz"]]
        current = rows[:, [col(f"current_{c}_m_s") for c in "xyz"]]
        send("world/current",
             rr.Arrows3D.columns(origins=hull + [0.0, 0.0, CURRENT_ARROW_LIFT_M],
                                 vectors=current))
        for entity, (column, factor) in DERIVED_PLOTS.items():
            if column in self._names:
                send(f"plots/{entity}",
                     rr.Scalars.columns(scalars=rows[:, col(column)] * factor))
        for j, column in enumerate(self._names):
            if column == "t_s":
                continue
            send(f"plots/{self._groups.get(column, 'other')}/{column}",
                 rr.Scalars.columns(scalars=np.ascontiguousarray(rows[:, j])))

    def write(self, path: str | Path, sim, series: dict[str, np.ndarray] | None = None,
              groups: dict[str, str] | None = None, *, waypoints=None) -> None:
        """Finish the recording: the samples still held, the track, the planned path and
        the default blueprint (framed on the track and the path).

        ``path``: where the recording goes when it was not streaming already (else the
        stream's own). ``series``: not needed (the recorder has every sample it
        captured); kept for the callers that pass it. ``groups``: the columns' groups,
        where :meth:`start` was not told them. ``waypoints``: a guided mission's
        planned path, (x, y, depth) in m (world x, y; depth positive down), or None."""
        import rerun as rr

        if self._groups is None:
            self._groups = dict(groups or {})
        if self.path is None:
            self.path = Path(path)
        if self._bodies is not None:
            self._end_block()  # the last samples (this opens the stream if it was not)
        if self._rec is None:  # nothing captured
            self._bodies, self._names = self._bodies or [], self._names or []
            self._open(sim)
        rec = self._rec
        planned = None
        if waypoints is not None and len(waypoints):
            w = np.asarray(waypoints, dtype=float).reshape(-1, 3)
            planned = np.column_stack([w[:, 0], w[:, 1], -w[:, 2]])
        if self.samples:
            track = self._track
            last, point = self._last
            if last % self._stride:  # the end of the track, always
                track = np.vstack([track, point])
            rec.log("world/trajectory", rr.LineStrips3D([track], radii=0.01), static=True)
        else:
            rec.log("world/trajectory", rr.LineStrips3D([np.zeros((0, 3))]), static=True)
        if planned is not None:
            rec.log("world/plan/path", rr.LineStrips3D([planned], radii=0.02,
                                                       colors=[[150, 150, 150]]), static=True)
            rec.log("world/plan/waypoints", rr.Points3D(planned, radii=0.12,
                                                        colors=[[120, 120, 120]]), static=True)
        self._blueprint = default_blueprint(_plan_frame(self._lo, self._hi, planned))
        rec.send_blueprint(self._blueprint, make_active=False, make_default=True)
        self.close()

    def close(self) -> None:
        """Flush and close the stream, then give the file its footer (idempotent; a run
        that failed keeps what was sent)."""
        rec, self._rec = self._rec, None
        if rec is not None:
            rec.flush()
            recording_id = rec.get_recording_id()
            rec.disconnect()
            if not self.INDEX_WHILE_STREAMING:
                self._add_footer(recording_id)

    def _add_footer(self, recording_id: str) -> None:
        """Rewrite the streamed file (no footer) with its footer, the index of its
        chunks that random access in rerun needs (``RrdReader(path).store()``, the
        viewer's lazy loading): the same chunks, recording id and blueprint, copied
        :attr:`CHUNKS_IN_FLIGHT` at a time, so that the copy holds a few chunks and the
        index exists only now. Where that fails the file stays as streamed (a valid
        recording, which rerun reads sequentially) and a warning says why."""
        import rerun as rr
        from rerun.chunk import RrdReader

        tmp = self.path.with_name(f".{self.path.name}.indexing")
        out = None
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")  # "the file has no footer": what this adds
                reader = RrdReader(self.path)
                out = rr.RecordingStream(APPLICATION_ID, recording_id=recording_id,
                                         send_properties=False)  # copied with the chunks
                out.save(str(tmp))
                for k, chunk in enumerate(reader.stream(), 1):
                    rr.send_chunks(chunk, recording=out)
                    if k % self.CHUNKS_IN_FLIGHT == 0:
                        out.flush()  # the copy goes no faster than the file is written
                if self._blueprint is not None:
                    out.send_blueprint(self._blueprint, make_active=False, make_default=True)
                out.flush()
                out.disconnect()  # the footer
                out = reader = None
            os.replace(tmp, self.path)
        except Exception as exc:  # noqa: BLE001 - the streamed file is kept
            if out is not None:
                with contextlib.suppress(Exception):
                    out.disconnect()
            tmp.unlink(missing_ok=True)
            warnings.warn(f"{self.path}: kept as streamed, without its footer (index): {exc}",
                          RuntimeWarning, stacklevel=3)


@contextlib.contextmanager
def _without_footer_warning():
    """Around opening a file sink without a footer: rerun warns on stderr (from its
    native side, once per sink) that such a file reads slowly, which the recorder's
    close() makes moot; that line is dropped, anything else written meanwhile passed on."""
    import sys

    with contextlib.suppress(Exception):
        sys.stderr.flush()
    saved = os.dup(2)
    with tempfile.TemporaryFile() as held:
        os.dup2(held.fileno(), 2)
        try:
            yield
        finally:
            os.dup2(saved, 2)
            os.close(saved)
            held.seek(0)
            rest = [line for line in held.read().splitlines(keepends=True)
                    if b"write_footer=false" not in line]
            if rest:
                os.write(2, b"".join(rest))


def _plan_frame(lo: np.ndarray | None, hi: np.ndarray | None, planned: np.ndarray | None):
    """(centre, extent) of the track (its extent ``lo``..``hi``) and the planned path,
    for the plan view."""
    if lo is None:
        return None
    if planned is not None:
        lo, hi = np.minimum(lo, planned.min(axis=0)), np.maximum(hi, planned.max(axis=0))
    return 0.5 * (lo + hi), float(np.max(hi[:2] - lo[:2]))
