"""Run a :class:`~auv_mj.run.schema.Scenario` headless and write its run folder.

The loop, per physics step of ``scenario.timestep_s``:

1. every control period (``controller.rate_hz``) :class:`_Loop` takes the mission's
   command (thrust pan ``delta_r``, tilt ``delta_d``, screw speed, and the duct spin
   angle: the integral of ``duct_spin_rpm`` plus, with ``controller.trim``, the spin
   rate of the roll controller :class:`auv_mj.control.trim.TrimController`), and the
   :class:`auv_mj.control.planner.WristPlanner` turns it into actuator set-points (inverse
   kinematics with the paper's branch rule, workspace and dexterity limits, rate and
   acceleration feed-forward by differencing, ``controller.spin_mode``); the
   :class:`WristDrive` turns those into the wrist motors' armature voltages (the
   servo of :mod:`auv_mj.control.servo`, or the stand-in joint PD with ``kind = "ideal"``);
   the screw speed command goes to ``data.ctrl[sim.screw_motor_id]`` in rad/s;
2. every log period (``output.log_rate_hz``) one row of the time series is sampled
   (states, commands, drive and trim signals, the paper's propeller-axis error,
   closure errors, and the simulator's ``force_terms()`` if it has them) and the
   recorder captures the body poses;
3. ``sim.step()``.

The plant: the simulator of :func:`build_simulator`, plus the Stribeck drop of the wrist
joints' dry friction (:class:`auv_mj.plant.friction.StribeckFriction`) whenever the vehicle's
``[servo] coulomb_friction`` is below its ``static_friction``.

The run folder (``timeseries.csv``, ``summary.json``, ``scenario.resolved.toml``,
``recording.rrd``, ``report.png``, with ``video=True`` ``video.mp4``: see
:mod:`auv_mj.video`) is built in a hidden ``.<name>.partial`` folder
next to the target and renamed into place at the end. A run that raises (or is
interrupted: any :class:`BaseException`, e.g. SIGINT, or SIGTERM through the CLI's
``auv_mj.cli.Terminated``) leaves ``<name>.failed/``
with ``error.txt`` (and whatever partial files there were) instead; a later successful
run into the same folder removes that marker. While a run builds its folder it holds
an exclusive lock (``flock``) on ``.<name>.lock`` beside it: a second run for the same
folder is refused (:class:`RunFolderError`), and a lock left by a killed process is
released by the kernel with it.

The vehicle is built (:func:`preflight`) before anything is written, so a vehicle that
cannot be built (e.g. a derived hull mass that is not positive) is an input error
(:class:`~auv_mj.run.schema.ScenarioError`) that leaves nothing behind, in ``check`` as
in ``run``.

The controller seam: :class:`WristDrive` is the only place that writes the wrist
motors' ``ctrl``. Its option lists (:attr:`WristDrive.GAINS` for the stand-in,
:attr:`WristDrive.SERVO` for the servo, :attr:`WristDrive.TRIM` for the trim
controller) are what the scenario loader validates ``[controller.gains]``,
``[controller.servo]`` and ``[controller.trim_gains]`` against.

Metrics (:data:`METRICS`) are computed from the logged samples, so their time
resolution is the log rate.

Memory does not grow with the run: the time series streams into the partial folder's
``timeseries.csv`` (and an unnamed spill file beside it) a block of rows at a time as
it is sampled (:class:`auv_mj.run.telemetry.SeriesStore`), the recording into its
``recording.rrd``; the metrics (:class:`auv_mj.run.metrics.SeriesMetrics`) and the
report's points (:class:`auv_mj.report.Decimator`) come from one pass over the series
read back in bounded chunks (docs/outputs.md, "Long runs").
"""

from __future__ import annotations

import contextlib
import datetime as _dt
import errno
import fcntl
import json
import math
import os
import platform
import shutil
import signal
import time
import traceback
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from importlib import metadata
from pathlib import Path
from typing import Any

import mujoco
import numpy as np

from auv_mj.base.params import ParamsError
from auv_mj.run.loop import build_guidance, build_simulator, simulate
from auv_mj.run.metrics import (
    GUIDANCE_METRICS,
    STEP_CHANNELS,
    SeriesMetrics,
    compute_metrics,
    guidance_metrics,
)
from auv_mj.run.schema import Scenario, ScenarioError
from auv_mj.run.telemetry import SeriesStore
from auv_mj.run.tomlio import dumps_toml, resolved_dict

__all__ = [
    "FILES",
    "RunError",
    "RunFolderError",
    "RunResult",
    "claimed_folder",
    "default_run_folder",
    "preflight",
    "run_scenario",
]

FILES = ("scenario.resolved.toml", "timeseries.csv", "summary.json")
"""Files every run folder has; ``recording.rrd`` and ``report.png`` unless turned off,
``video.mp4`` when asked for."""


# --------------------------------------------------------------------------------------
# The controller seam
# --------------------------------------------------------------------------------------


# --------------------------------------------------------------------------------------
# Mission
# --------------------------------------------------------------------------------------


# --------------------------------------------------------------------------------------
# Metrics
# --------------------------------------------------------------------------------------


# --------------------------------------------------------------------------------------
# Simulation
# --------------------------------------------------------------------------------------
class RunError(RuntimeError):
    """A run raised; ``failed_folder`` holds ``error.txt``."""

    def __init__(self, message: str, failed_folder: Path | None = None):
        super().__init__(message)
        self.failed_folder = failed_folder


class RunFolderError(ValueError):
    """The requested run folder cannot be used (a user error, exit code 2)."""


# --------------------------------------------------------------------------------------
# Run folder
# --------------------------------------------------------------------------------------
@dataclass
class RunResult:
    """A finished run: where it is, its summary, and whether its expectations held."""

    folder: Path
    summary: dict[str, Any]

    @property
    def passed(self) -> bool:
        """All expectations held."""
        return bool(self.summary["passed"])

    @property
    def failed_expectations(self) -> list[dict[str, Any]]:
        """The expectations that did not hold."""
        return [e for e in self.summary["expectations"] if e["passed"] is False]

    @property
    def unevaluated_expectations(self) -> list[dict[str, Any]]:
        """The expectations the run was too short to test (``needs_s`` > its duration)."""
        return [e for e in self.summary["expectations"] if not e.get("evaluated", True)]


def default_run_folder(name: str, runs_dir: str | Path = "runs", *,
                       skip: set[Path] | frozenset = frozenset()) -> Path:
    """``runs/<name>-<YYYYmmdd-HHMMSS>``, with a ``-2``, ``-3``... suffix if taken (or in
    ``skip``)."""
    stamp = _dt.datetime.now().strftime("%Y%m%d-%H%M%S")
    base = Path(runs_dir) / f"{name}-{stamp}"
    folder, i = base, 1
    try:
        while folder.exists() or _failed_path(folder).exists() or folder in skip:
            i += 1
            folder = base.with_name(f"{base.name}-{i}")
    except OSError as exc:  # e.g. a runs folder whose name is too long
        raise RunFolderError(f"{folder}: cannot be used as a run folder: {_why(exc)}") from None
    return folder


def _failed_path(folder: Path) -> Path:
    return folder.with_name(folder.name + ".failed")


def _why(exc: OSError) -> str:
    return (exc.strerror or str(exc)).lower()


_SUFFIXES = max(len(".partial") + 1, len(".failed"), len(".lock") + 1)  # beside the folder


def check_run_folder(folder: Path) -> None:
    """Raise :class:`RunFolderError` unless ``folder`` is absent or an empty folder that
    can be created where it is (its nearest existing parent a writable folder, its
    name short enough for the partial and failed folders beside it)."""
    folder = Path(folder)
    try:
        parent = folder.absolute().parent
        while not parent.exists():
            parent = parent.parent
        try:
            name_max = os.pathconf(parent, "PC_NAME_MAX")
        except (OSError, ValueError):  # pragma: no cover - no such limit reported
            name_max = 255
        if len(os.fsencode(folder.name)) + _SUFFIXES > name_max:
            raise RunFolderError(f"{folder}: a name of {len(folder.name)} characters:"
                                 f" expected at most {name_max - _SUFFIXES} (file names"
                                 f" here are limited to {name_max})")
        if folder.exists() and (not folder.is_dir() or any(folder.iterdir())):
            raise RunFolderError(f"{folder}: already exists and is not an empty folder")
    except OSError as exc:  # a name too long, a permission, a symlink loop
        raise RunFolderError(f"{folder}: cannot be used as a run folder: {_why(exc)}") from None
    if not parent.is_dir():
        raise RunFolderError(f"{folder}: {parent} is a file, not a folder (expected the run"
                             " folder inside a folder)")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise RunFolderError(f"{folder}: {parent} is not writable (expected the run folder"
                             " inside a folder you can write to)")


def preflight(scenario: Scenario):
    """Build the scenario's simulator as :func:`run_scenario` does and return it (the
    caller closes it): every check the vehicle's assembly makes, before anything runs.

    Raises:
        ScenarioError: the vehicle cannot be built (``FILE: vehicle: ...``).
    """
    try:
        return build_simulator(scenario)
    except ParamsError as exc:
        raise ScenarioError(f"{scenario.path}: vehicle: {exc}") from None


@contextlib.contextmanager
def _signals_deferred() -> Iterator[None]:
    """SIGINT and SIGTERM wait (pending) until the block ends: renames that mark a run
    complete or failed are not cut in half."""
    block = getattr(signal, "pthread_sigmask", None)
    if block is None:  # pragma: no cover - not POSIX
        yield
        return
    old = block(signal.SIG_BLOCK, {signal.SIGINT, signal.SIGTERM})
    try:
        yield
    finally:
        block(signal.SIG_SETMASK, old)


class _FolderLock:
    """An exclusive ``flock`` on ``.<name>.lock`` beside a run folder. The kernel drops
    it when the process dies; :meth:`release` removes the file while still holding it."""

    def __init__(self, folder: Path):
        self.folder = folder
        self.path = folder.with_name(f".{folder.name}.lock")
        self.fd: int | None = None

    def acquire(self) -> bool:
        """Take the lock; False if another process holds it."""
        while True:
            try:
                fd = os.open(self.path, os.O_RDWR | os.O_CREAT | os.O_CLOEXEC, 0o644)
            except OSError as exc:
                raise RunFolderError(f"{self.path}: cannot create the run folder's lock:"
                                     f" {_why(exc)}") from None
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except OSError as exc:
                os.close(fd)
                if exc.errno in (errno.EWOULDBLOCK, errno.EAGAIN, errno.EACCES):
                    return False
                raise RunFolderError(f"{self.path}: cannot lock it: {_why(exc)}") from None
            try:  # its last holder may have removed the file between our open and flock
                same = os.stat(self.path).st_ino == os.fstat(fd).st_ino
            except FileNotFoundError:
                same = False
            if same:
                os.ftruncate(fd, 0)
                os.write(fd, f"{os.getpid()}\n".encode())
                self.fd = fd
                return True
            os.close(fd)

    def release(self) -> None:
        if self.fd is not None:
            with contextlib.suppress(OSError):
                os.unlink(self.path)
            os.close(self.fd)
            self.fd = None


@contextlib.contextmanager
def claimed_folder(folder: str | Path) -> Iterator[Path]:
    """Hold the run-folder lock on ``folder`` for the block (e.g. a sweep's folder while
    its runs fill it); :class:`RunFolderError` if another process holds it."""
    lock = _claim(Path(folder), "", "")
    try:
        yield lock.folder
    finally:
        lock.release()


def _make_parent(folder: Path) -> None:
    try:
        folder.parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:  # a file on the way, a permission, a name too long
        raise RunFolderError(f"{folder}: cannot create {folder.parent}: {_why(exc)}") from None


def _claim(folder: Path | None, name: str, runs_dir: str | Path) -> _FolderLock:
    """Lock the run folder (``None``: the first free default one under ``runs_dir``);
    the folder is re-checked under the lock, since another run may have finished in it."""
    if folder is not None:
        _make_parent(folder)
        lock = _FolderLock(folder)
        if not lock.acquire():
            raise RunFolderError(f"{folder}: in use by another run (it holds {lock.path});"
                                 " expected a folder no other run is writing")
        try:
            check_run_folder(folder)
        except RunFolderError:
            lock.release()
            raise
        return lock
    tried: set[Path] = set()
    while True:  # the default name: step past one that another run took meanwhile
        folder = default_run_folder(name, runs_dir, skip=tried)
        tried.add(folder)
        _make_parent(folder)
        lock = _FolderLock(folder)
        if lock.acquire():
            if not (folder.exists() or _failed_path(folder).exists()):
                return lock
            lock.release()


def _versions() -> dict[str, str]:
    out = {"python": platform.python_version()}
    for key, dist in (("auv_mj", "auv_mj"), ("mujoco", "mujoco"), ("numpy", "numpy"),
                      ("rerun", "rerun-sdk"), ("matplotlib", "matplotlib")):
        try:
            out[key] = metadata.version(dist)
        except metadata.PackageNotFoundError:
            out[key] = "not installed"
    from auv_mj import __version__

    out["auv_mj"] = __version__
    out["mujoco"] = mujoco.__version__
    out["numpy"] = np.__version__
    return out


def _finite_or_none(x: float) -> float | None:
    return x if isinstance(x, float) and math.isfinite(x) else (x if isinstance(x, int) else None)


def write_csv(path: Path, columns: list[str], data: np.ndarray) -> None:
    """Header of column names (with units), then one row per sample, shortest exact
    (round-trip) decimal form of each float."""
    with path.open("w", encoding="utf-8", newline="\n") as fh:
        fh.write(",".join(columns) + "\n")
        for row in data.tolist():
            fh.write(",".join(map(repr, row)) + "\n")


def read_csv(path: str | Path) -> dict[str, np.ndarray]:
    """Read a ``timeseries.csv`` back as column name -> array."""
    with Path(path).open(encoding="utf-8") as fh:
        header = fh.readline().strip().split(",")
    data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    return {c: data[:, i] for i, c in enumerate(header)}


def run_scenario(
    scenario: Scenario,
    folder: str | Path | None = None,
    *,
    runs_dir: str | Path = "runs",
    progress: Callable[[float, float], None] | None = None,
    video: bool = False,
) -> RunResult:
    """Run a scenario and write its run folder atomically.

    Args:
        scenario: a loaded scenario.
        folder: the run folder to create (absent or empty); default
            :func:`default_run_folder` under ``runs_dir``.
        runs_dir: parent of the default run folder.
        progress: see :func:`simulate`.
        video: also write ``video.mp4`` (:class:`auv_mj.video.VideoRecorder`).

    Raises:
        VideoUnavailable: ``video`` and no encoder or no OpenGL here (nothing written).
        RunFolderError: ``folder`` exists and is not empty, cannot be created, or another
            run is writing it.
        ScenarioError: the vehicle cannot be built (see :func:`preflight`).
        RunError: the run raised; ``<folder>.failed/error.txt`` says why.
        BaseException: (KeyboardInterrupt, the CLI's Terminated) likewise marked
            failed, re-raised; the exception's
            ``failed_folder`` is that folder.
    """
    wall_start = time.perf_counter()
    started = _dt.datetime.now().astimezone().isoformat(timespec="seconds")
    if folder is not None:
        folder = Path(folder)
        check_run_folder(folder)
    else:  # where the default folder would go (its name may still step on in _claim)
        check_run_folder(default_run_folder(scenario.name, runs_dir))
    if video:
        from auv_mj.video import VideoUnavailable, unavailable

        reason = unavailable()
        if reason:
            raise VideoUnavailable(reason)
    sim = preflight(scenario)  # a vehicle that cannot be built: nothing written
    try:
        lock = _claim(folder, scenario.name, runs_dir)
        try:
            return _run_locked(scenario, lock.folder, sim, progress, wall_start, started,
                               video)
        finally:
            lock.release()
    finally:
        sim.close()


def _planned_path(sim, scenario: Scenario) -> list[tuple[float, float, float]] | None:
    """A guided mission's planned path for the report and the recording: the (x, y,
    depth) of the waypoints its guidance follows (as :func:`build_guidance` builds
    them), or the point a station is kept at; None for missions without one (steps,
    timed missions)."""
    if scenario.guided is None:
        return None
    if scenario.guided.type == "station_keeping":
        o = scenario.guided.options
        return [(float(o["x_m"]), float(o["y_m"]), float(o["depth_m"]))]
    waypoints = getattr(build_guidance(sim, scenario).guidance.mission, "waypoints", None)
    return [(w.x, w.y, w.depth) for w in waypoints] if waypoints else None


class _Recorders:
    """Several recorders as the one :func:`simulate` takes; also the time series'
    store (:meth:`series_store`): the rows stream into ``timeseries.csv`` and an
    unnamed spill file in the run's partial folder as they are sampled."""

    def __init__(self, folder: Path, *recorders):
        self.folder = folder
        self.recorders = [r for r in recorders if r is not None]
        self.store: SeriesStore | None = None

    def series_store(self, columns: list[tuple[str, str]]) -> SeriesStore:
        """The store :func:`simulate` fills (called once, before the loop); the
        recorders that stream learn the columns and their groups here."""
        self.store = SeriesStore([c for c, _ in columns], csv=self.folder / "timeseries.csv",
                                 directory=self.folder, spill_rows=0)
        for r in self.recorders:
            start = getattr(r, "start", None)
            if callable(start):
                start(columns)
        return self.store

    def capture(self, sim, row, names) -> None:
        for r in self.recorders:
            r.capture(sim, row, names)

    def close(self) -> None:
        """Write out the rows still held (a failed run's CSV has every row sampled),
        let the store's files go and close the recorders (each close is idempotent)."""
        try:
            if self.store is not None:
                self.store.close()
        finally:
            for r in self.recorders:
                close = getattr(r, "close", None)
                if callable(close):
                    close()


def _run_locked(scenario: Scenario, folder: Path, sim, progress, wall_start: float,
                started: str, video: bool = False) -> RunResult:
    """:func:`run_scenario` once the folder is locked and the simulator built."""
    tmp = folder.with_name(f".{folder.name}.partial")
    try:
        if tmp.exists():  # left by a killed run (we hold the lock: nobody writes it)
            shutil.rmtree(tmp)
        tmp.mkdir()
    except OSError as exc:
        raise RunFolderError(f"{folder}: cannot create {tmp}: {_why(exc)}") from None
    bundle = None
    try:
        header = (
            f"{scenario.name}: resolved from {scenario.path} (every default filled in)\n"
            f"by auv_mj {_versions()['auv_mj']}; load it with auv_mj.run.loader.load_scenario."
        )
        (tmp / "scenario.resolved.toml").write_text(
            dumps_toml(resolved_dict(scenario), header), encoding="utf-8"
        )
        recorder = None
        if scenario.output.rerun:
            from auv_mj.recording import RerunRecorder

            recorder = RerunRecorder(scenario.name, tmp / "recording.rrd")
        camera = None
        try:
            if video:
                from auv_mj.video import VideoRecorder

                camera = VideoRecorder(tmp / "video.mp4", sim, scenario.output.log_rate_hz)
            bundle = _Recorders(tmp, recorder, camera)
            # the rows stream to timeseries.csv as they are sampled (the store is sealed,
            # the file complete, when simulate returns)
            result = simulate(scenario, recorder=bundle, progress=progress, simulator=sim)
            if camera is not None:
                camera.close()  # the file complete before the folder is
            path = (_planned_path(sim, scenario)
                    if scenario.output.report or recorder is not None else None)
            if recorder is not None:
                recorder.write(tmp / "recording.rrd", sim, None, result.groups,
                               waypoints=path)
        finally:
            if camera is not None:
                camera.close()
            sim.close()
        # One pass over the series, read back in bounded chunks: the metrics of every
        # window the expectations ask for, the motor energies, the report's points.
        windows = {e.after_s for e in scenario.expect}
        stats = SeriesMetrics(windows)
        points = None
        if scenario.output.report:
            from auv_mj.report import Decimator

            points = Decimator(result.samples)
        for chunk in result.chunks():
            stats.update(chunk)
            if points is not None:
                points.update(chunk)
        bundle.close()
        if points is not None:
            from auv_mj.report import write_report

            write_report(tmp / "report.png", points.series(), waypoints=path,
                         title=f"{scenario.name}: {scenario.description}")
        metrics = compute_metrics(stats)
        guided, steps = {}, None
        if result.mission_log is not None:
            steps = STEP_CHANNELS.get(scenario.guided.type)
            guided = guidance_metrics(result.mission_log, stats, steps=steps)

        def guided_window(after_s: float) -> dict[str, float]:
            return (guidance_metrics(result.mission_log, stats, after_s, steps=steps)
                    if after_s else guided)

        expectations = []
        for e in scenario.expect:
            if e.metric in GUIDANCE_METRICS:
                value = guided_window(e.after_s)[e.metric]
            else:
                window = compute_metrics(stats, e.after_s) if e.after_s else metrics
                value = window[e.metric]
            ok = math.isfinite(value) and (e.min is None or value >= e.min) and (
                e.max is None or value <= e.max
            )
            # A run shortened below what the expectation needs does not test it.
            evaluated = scenario.duration_s >= e.needs_s * (1.0 - 1e-12)
            expectations.append({
                "metric": e.metric, "min": e.min, "max": e.max, "after_s": e.after_s,
                "needs_s": e.needs_s, "value": _finite_or_none(value),
                "evaluated": evaluated, "passed": bool(ok) if evaluated else None,
            })
        passed = all(e["passed"] for e in expectations if e["evaluated"])
        not_evaluated = sum(not e["evaluated"] for e in expectations)
        wall = time.perf_counter() - wall_start
        summary = {
            "scenario": scenario.name,
            "description": scenario.description,
            "scenario_file": str(scenario.path),
            "run_folder": str(folder),
            "started": started,
            "status": "passed" if passed else "failed expectations",
            "passed": passed,
            "not_evaluated": not_evaluated,
            "expectations": expectations,
            "metrics": {k: _finite_or_none(v) for k, v in metrics.items()},
            **({"guidance_metrics": {k: _finite_or_none(v) for k, v in guided.items()},
                "mission_type": scenario.guided.type,
                "stopped_at_s": result.stopped_at_s}
               if result.mission_log is not None else {}),
            "seed": scenario.seed,
            "duration_s": scenario.duration_s,
            "timestep_s": scenario.timestep_s,
            "steps": scenario.n_steps,
            "control_rate_hz": scenario.controller.rate_hz,
            "log_rate_hz": scenario.output.log_rate_hz,
            "samples": result.samples,
            "clamped": scenario.clamped,
            "hydrodynamic_hooks": result.hydro_hooks,
            "saturated_control_fraction": result.saturated_ticks / max(1, result.control_ticks),
            "warnings": result.warnings,
            **({"video": camera.info()} if camera is not None else {}),
            "versions": _versions(),
            "wall_time_s": wall,
            "loop_wall_time_s": result.loop_wall_s,
            "real_time_factor": scenario.duration_s / result.loop_wall_s
            if result.loop_wall_s > 0 else None,
            "files": sorted(p.name for p in tmp.iterdir()) + ["summary.json"],
        }
        (tmp / "summary.json").write_text(json.dumps(summary, indent=2) + "\n", encoding="utf-8")
    except BaseException as exc:
        if bundle is not None:  # the CSV as far as the run got
            with contextlib.suppress(Exception):
                bundle.close()
        failed = _failed_path(folder)
        reason = str(exc) or ("interrupted (SIGINT)" if isinstance(exc, KeyboardInterrupt)
                              else "")
        with _signals_deferred():  # a second signal must not leave it half marked
            try:
                (tmp / "error.txt").write_text(
                    f"{type(exc).__name__}: {reason}\n\n{traceback.format_exc()}",
                    encoding="utf-8",
                )
                if failed.exists():
                    shutil.rmtree(failed)
                os.rename(tmp, failed)
            except OSError:  # pragma: no cover - best effort while failing
                failed = tmp
        if isinstance(exc, Exception):
            raise RunError(f"{type(exc).__name__}: {exc}", failed) from exc
        exc.failed_folder = failed  # KeyboardInterrupt, Terminated: the CLI says where
        raise
    with _signals_deferred():
        if folder.exists():
            folder.rmdir()  # empty (checked under the lock); rename() onto it is not portable
        os.rename(tmp, folder)
        stale = _failed_path(folder)
        if stale.exists():  # an earlier run into this folder failed; this one did not
            shutil.rmtree(stale, ignore_errors=True)
    return RunResult(folder=folder, summary=summary)
