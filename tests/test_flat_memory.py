"""A run's memory does not grow with its duration (issue 16 item 7).

The time series streams to ``timeseries.csv`` and a spill file as it is sampled
(:class:`auv_mj.run.telemetry.SeriesStore`), the guidance log likewise
(:class:`auv_mj.control.guidance.analysis.RowStore`), the recorder sends its samples to
the ``.rrd`` a block at a time (without the footer's index of chunks, which rerun's
file sink would hold in memory for the whole run, and adds it when it closes), the
metrics read the series back in bounded chunks
(:class:`auv_mj.run.metrics.SeriesMetrics`) and the report is drawn from a decimated
series (:class:`auv_mj.report.Decimator`). The first test holds the whole CLI path to
that: the peak RSS of a run ten times longer is the same. The others hold the pieces to
the arrays they replace: the same CSV bytes, the same metrics, the same recording.
"""

from __future__ import annotations

import json
import math
import os
import pickle
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from auv_mj.base import paths
from auv_mj.control import guidance as G
from auv_mj.control.guidance.analysis import RowStore, StepTracker
from auv_mj.run.metrics import (
    METRICS,
    SeriesMetrics,
    _Unwrap,
    compute_metrics,
    guidance_metrics,
)
from auv_mj.run.runner import read_csv, write_csv
from auv_mj.run.telemetry import SeriesStore

ROOT = Path(__file__).resolve().parents[1]

# A run in a fresh interpreter, its blocks made small so that a few seconds are many
# blocks; prints the process's peak RSS (kB) at the end. On a tree without the stores
# the patching is skipped and the run is measured as it is.
_CHILD = """
import sys
try:
    from auv_mj.control.guidance.analysis import RowStore
    from auv_mj.recording import RerunRecorder
    import auv_mj.report as report
    RowStore.BLOCK_ROWS, RowStore.SPILL_ROWS, RowStore.CHUNK_ROWS = 64, 64, 256
    RerunRecorder.BLOCK, RerunRecorder.TRACK_POINTS, report.MAX_POINTS = 64, 64, 100
except ImportError:
    pass
from auv_mj.cli import main
code = main(sys.argv[1:])
with open("/proc/self/status") as fh:
    hwm = next(int(line.split()[1]) for line in fh if line.startswith("VmHWM:"))
print("HWM", hwm, code)
"""


def _peak_rss_mb(scenario: Path, duration: float, out: Path) -> tuple[float, dict]:
    r = subprocess.run(
        [sys.executable, "-c", _CHILD, "run", str(scenario), "--duration", str(duration),
         "-q", "--out", str(out)],
        check=False, capture_output=True, text=True, cwd=ROOT, timeout=900,
        env=dict(os.environ, PYTHONPATH=str(ROOT)))
    line = [x for x in r.stdout.splitlines() if x.startswith("HWM")]
    assert r.returncode == 0 and line, r.stderr[-2000:]
    _, hwm, code = line[0].split()
    assert code == "0", r.stderr[-2000:]
    return int(hwm) / 1024.0, json.loads((out / "summary.json").read_text())


@pytest.mark.skipif(not Path("/proc/self/status").exists(), reason="needs /proc (Linux)")
@pytest.mark.slow  # process RSS on a shared machine: once 11 MB of noise in a clean-clone
# CI run (the other runs: -3 MB); the bounded row store is held deterministically below
def test_a_run_ten_times_longer_peaks_at_the_same_memory(tmp_path):
    """The bundled guided survey, logged at 1 kHz so that a short run has many rows,
    with the report: 300 samples against 3000. Holding the rows in memory costs about
    7 kB each in peak RSS (20 MB here; measured on the tree before the stores);
    streamed, the peaks differ by allocator noise. Without the rerun recording: its
    file gets its footer when it closes, an index of about 1-2 kB per chunk sent that
    lives for that copy only, so its peak grows with the chunks by design (10.8 MB for
    the 5712 more chunks here, at the test's 64-sample blocks; docs/outputs.md "Long
    runs"); the recorder's memory during the run is
    test_the_recorders_memory_does_not_grow_with_the_chunks_it_sends."""
    scenario = tmp_path / "survey_1khz.toml"
    scenario.write_text((paths.scenarios_dir() / "survey_still.toml").read_text()
                        + "\n[output]\nlog_rate_hz = 1000.0\nrerun = false\n")
    short, s_short = _peak_rss_mb(scenario, 0.3, tmp_path / "short")
    long, s_long = _peak_rss_mb(scenario, 3.0, tmp_path / "long")
    assert (s_short["samples"], s_long["samples"]) == (301, 3001)
    assert {"report.png", "timeseries.csv"} <= set(s_long["files"])
    rows = len((tmp_path / "long" / "timeseries.csv").read_text().splitlines()) - 1
    assert rows == 3001
    print(f"\npeak RSS: {short:.1f} MB for 301 samples, {long:.1f} MB for 3001")
    assert long - short < 5.0, f"peak RSS grew by {long - short:.1f} MB with 2700 more rows"


def _smoke(duration: float, rerun: bool = False, **patch):
    import copy

    from auv_mj.base.params import read_toml
    from auv_mj.run.loader import scenario_from_dict

    path = paths.scenarios_dir() / "smoke.toml"
    data = copy.deepcopy(read_toml(path, ValueError, "scenario"))
    for section, values in patch.items():
        data.setdefault(section, {}).update(values)
    return scenario_from_dict(data, path, duration=duration, rerun=rerun, report=False)


def test_the_time_series_is_on_disk_while_the_run_goes(tmp_path, monkeypatch):
    from auv_mj.run.runner import run_scenario

    monkeypatch.setattr(RowStore, "BLOCK_ROWS", 8)
    partial = tmp_path / ".run.partial" / "timeseries.csv"
    seen = []

    def progress(fraction, t):
        if partial.exists():
            seen.append(len(partial.read_text().splitlines()) - 1)

    result = run_scenario(_smoke(1.0), tmp_path / "run", progress=progress)
    assert result.summary["samples"] == 51
    assert max(seen) >= 40 and seen == sorted(seen)  # rows there before the run ended
    assert set(np.diff([x for x in seen if x > 0])) <= {0, 8}  # a block at a time
    assert len((tmp_path / "run" / "timeseries.csv").read_text().splitlines()) == 52


def test_a_run_that_fails_leaves_every_row_it_sampled(tmp_path):
    from auv_mj.run.runner import RunError, run_scenario

    sc = _smoke(3.0, environment={"current": {"velocity": [0.0, 30.0, 0.0]}})
    with pytest.raises(RunError) as info:
        run_scenario(sc, tmp_path / "capsized")
    failed = info.value.failed_folder
    assert "capsized" in (failed / "error.txt").read_text()
    s = read_csv(failed / "timeseries.csv")  # fewer rows than a block: written at the failure
    assert 2 <= len(s["t_s"]) < 151 and s["t_s"][0] == 0.0
    np.testing.assert_allclose(np.diff(s["t_s"]), 0.02)
    assert sorted(p.name for p in failed.iterdir()) == [
        "error.txt", "scenario.resolved.toml", "timeseries.csv"]  # no spill file left


# --------------------------------------------------------------------------------------
# The stores
# --------------------------------------------------------------------------------------
def _rows(n: int, width: int, seed: int = 0) -> list[list[float]]:
    rng = np.random.default_rng(seed)
    a = rng.normal(size=(n, width)) * 10.0 ** rng.integers(-8, 8, size=(n, width))
    rows = a.tolist()
    for r in rows[::7]:
        r[1] = math.nan
    for r in rows[::11]:
        r[2] = -0.0
    for r in rows[::5]:
        r[3] = 1  # an int, as a flag may be
    return rows


@pytest.mark.parametrize("spill_rows", [0, 40, 10_000])
def test_the_row_store_holds_a_bounded_number_of_rows_and_gives_them_all_back(spill_rows):
    rows = _rows(1000, 5)
    store = RowStore(5, spill_rows=spill_rows, block_rows=16)
    for r in rows:
        store.append(r)
    expected = np.array(rows, dtype=float)
    assert len(store) == 1000
    assert store.peak_held <= (1000 if spill_rows > 1000 else spill_rows + 16)
    assert store.spilled == (spill_rows < 1000)
    for size in (1, 7, 16, 333, 5000):
        got = np.concatenate(list(store.chunks(size)))
        assert got.tobytes() == expected.tobytes()  # NaN, -0.0 and all
        assert max(len(c) for c in store.chunks(size)) <= size
    data = store.seal()
    assert data.tobytes() == expected.tobytes()
    if store.spilled:
        assert isinstance(data, np.memmap) and not data.flags.writeable
    with pytest.raises(ValueError):
        store.append(rows[0])
    again = pickle.loads(pickle.dumps(store))  # e.g. a batch worker's result
    assert again.array().tobytes() == expected.tobytes() and len(again) == 1000
    store.close()
    assert data.tobytes() == expected.tobytes()  # the map outlives the file


def test_the_series_store_writes_the_csv_the_runner_wrote(tmp_path):
    columns = ["t_s", "a", "b", "c", "d"]
    rows = _rows(300, 5, seed=1)
    store = SeriesStore(columns, csv=tmp_path / "streamed.csv", directory=tmp_path,
                        spill_rows=0, block_rows=64)
    for r in rows:
        store.append(r)
    assert [p.name for p in tmp_path.iterdir()] == ["streamed.csv"]  # the spill file has no name
    data = store.seal()
    write_csv(tmp_path / "whole.csv", columns, np.array(rows, dtype=float))
    assert (tmp_path / "streamed.csv").read_bytes() == (tmp_path / "whole.csv").read_bytes()
    back = read_csv(tmp_path / "streamed.csv")
    np.testing.assert_array_equal(back["a"], data[:, 1])


def test_a_failed_runs_csv_keeps_every_row_sampled(tmp_path):
    store = SeriesStore(["t_s", "x"], csv=tmp_path / "ts.csv", spill_rows=0)
    for k in range(10):  # fewer than a block: nothing written yet
        store.append([k * 0.1, float(k)])
    assert len((tmp_path / "ts.csv").read_text().splitlines()) == 1
    store.close()  # what the runner does when the run raises
    assert len((tmp_path / "ts.csv").read_text().splitlines()) == 11


# --------------------------------------------------------------------------------------
# The recording
# --------------------------------------------------------------------------------------
def _contents(path: Path) -> dict[str, list]:
    """What a recording holds, through its footer (``store()`` reads the index): per
    entity, its rows as (time in ns, or -1 for a static row; repr of the values) in
    order, without the row ids and the recording's start time (which differ from run
    to run)."""
    import pyarrow as pa
    from rerun.chunk import RrdReader

    rows: dict[str, list] = {}
    for chunk in RrdReader(path).store().stream():
        record = chunk.to_record_batch()
        batch = record.to_pydict()
        times = (record.column("sim_time").cast(pa.int64()).to_pylist()  # ns
                 if "sim_time" in batch else [-1] * chunk.num_rows)
        for i, key in enumerate(times):
            values = {c: v[i] for c, v in batch.items()
                      if c not in ("rerun.controls.RowId", "sim_time",
                                   "RecordingInfo:start_time")}
            rows.setdefault(chunk.entity_path, []).append((key, repr(sorted(values.items()))))
    return {e: sorted(r) for e, r in rows.items()}


def _saves(monkeypatch) -> list[tuple[str, bool]]:
    """Every file sink a recording stream opens: (file name, with a footer)."""
    import rerun as rr

    saves = []
    save = rr.RecordingStream.save

    def spy(self, path, *args, write_footer=True, **kwargs):
        saves.append((Path(path).name, write_footer))
        return save(self, path, *args, write_footer=write_footer, **kwargs)

    monkeypatch.setattr(rr.RecordingStream, "save", spy)
    return saves


def test_the_recording_streams_without_an_index_of_its_chunks_in_memory(tmp_path,
                                                                         monkeypatch):
    """rerun's file sink, when it writes a footer, keeps an entry per chunk (1.7 to
    3.6 kB measured; 136 chunks per block of a guided run) in memory until it closes:
    the recorder's stream has none, and the footer is added by a copy when the run ends
    (before: ``[("recording.rrd", True)]``, the index growing with the run)."""
    from auv_mj.recording import RerunRecorder
    from auv_mj.run.runner import run_scenario

    monkeypatch.setattr(RerunRecorder, "BLOCK", 16)
    saves = _saves(monkeypatch)
    result = run_scenario(_smoke(1.0, rerun=True), tmp_path / "run", progress=None)
    assert result.summary["samples"] == 51
    assert saves == [("recording.rrd", False), (".recording.rrd.indexing", True)]


def test_the_recorder_keeps_at_most_a_few_chunks_in_flight(tmp_path, monkeypatch):
    """The stream's queue to its writer is bounded: at most 32 chunks (about 2.5 MB of
    a block of 4096 samples) sent before the recorder waits for them to be written
    (before: every block at once, 136 chunks and some 10 MB for a guided run, for which
    the allocator grew by 11.4 MB over two simulated hours, against 3.4 MB)."""
    import rerun as rr

    from auv_mj.recording import RerunRecorder
    from auv_mj.run.runner import run_scenario

    monkeypatch.setattr(RerunRecorder, "BLOCK", 16)
    events = []
    send, flush = rr.RecordingStream.send_columns, rr.RecordingStream.flush

    def spy_send(self, *args, **kwargs):
        events.append("s")
        return send(self, *args, **kwargs)

    def spy_flush(self, *args, **kwargs):
        events.append("f")
        return flush(self, *args, **kwargs)

    monkeypatch.setattr(rr.RecordingStream, "send_columns", spy_send)
    monkeypatch.setattr(rr.RecordingStream, "flush", spy_flush)
    run_scenario(_smoke(1.0, rerun=True), tmp_path / "run", progress=None)
    in_flight = [len(run) for run in "".join(events).split("f")]
    assert events.count("s") > 3 * 32  # 51 samples: 3 blocks of 16, and the last 3
    assert max(in_flight) <= 32


def test_the_recording_loads_back_with_every_sample_as_before(tmp_path, monkeypatch, capfd):
    """The file has its footer (``store()`` needs it; the viewer's random access too)
    and every sample: each signal's scalars are the time series' column, to the bit;
    and it holds what the recorder wrote when the sink indexed as it went (the same
    entities, rows and values), with no file left beside it and no warning."""
    import rerun as rr

    from auv_mj.recording import RerunRecorder
    from auv_mj.run.runner import run_scenario

    monkeypatch.setattr(RerunRecorder, "BLOCK", 16)  # 101 samples: 7 blocks
    run = run_scenario(_smoke(2.0, rerun=True), tmp_path / "new", progress=None)
    err = capfd.readouterr().err
    assert "write_footer" not in err and "footer" not in err.lower(), err
    new = tmp_path / "new" / "recording.rrd"
    assert sorted(p.name for p in new.parent.iterdir()) == [
        "recording.rrd", "scenario.resolved.toml", "summary.json", "timeseries.csv"]
    assert rr.bindings.check_for_rrd_footer(str(new))
    got = _contents(new)
    series = read_csv(tmp_path / "new" / "timeseries.csv")
    for column, values in series.items():
        if column == "t_s":
            continue
        entity = next(e for e in got if e.startswith("/plots/") and e.endswith("/" + column))
        ns = np.array([t for t, _ in got[entity]])
        np.testing.assert_allclose(ns * 1e-9, series["t_s"], rtol=0, atol=1e-9)
        assert [v for _, v in got[entity]] == [repr([("Scalars:scalars", [x])])
                                              for x in values.tolist()], entity
    assert len(got["/world/auv/hull"]) == run.summary["samples"] + 1  # and the mesh
    assert {"/world", "/world/auv/thrust", "/world/current", "/world/trajectory",
            "/plots/screw/shaft_rpm"} <= set(got)

    monkeypatch.setattr(RerunRecorder, "INDEX_WHILE_STREAMING", True,  # the old sink
                        raising=False)
    run_scenario(_smoke(2.0, rerun=True), tmp_path / "old", progress=None)
    old = _contents(tmp_path / "old" / "recording.rrd")
    assert set(old) == set(got) and len(got) > 100
    for entity in old:
        assert got[entity] == old[entity], entity


def test_a_failed_runs_recording_has_its_footer_and_every_block_sent(tmp_path, monkeypatch):
    from rerun.chunk import RrdReader

    from auv_mj.recording import RerunRecorder
    from auv_mj.run.runner import RunError, run_scenario

    monkeypatch.setattr(RerunRecorder, "BLOCK", 8)

    def stop(fraction, t):
        if t > 1.0:
            raise RuntimeError("stopped")

    with pytest.raises(RunError) as info:
        run_scenario(_smoke(3.0, rerun=True), tmp_path / "stopped", progress=stop)
    failed = info.value.failed_folder
    assert sorted(p.name for p in failed.iterdir()) == [
        "error.txt", "recording.rrd", "scenario.resolved.toml", "timeseries.csv"]
    rows = len(read_csv(failed / "timeseries.csv")["t_s"])
    store = RrdReader(failed / "recording.rrd").store()  # the footer is there
    depth = sum(c.num_rows for c in store.stream() if c.entity_path == "/plots/pose/depth_m")
    assert rows > 16 and depth == rows - rows % 8  # the blocks sent before the failure


# A recorder fed synthetic samples of the smoke run, 16 to a block (about 120 chunks
# each), in a fresh interpreter: RSS after 40 blocks and after 400 (the stream flushed).
_FEED = """
import sys
import numpy as np
from auv_mj.base import paths
from auv_mj.recording import RerunRecorder
from auv_mj.run.loader import load_scenario
from auv_mj.run.loop import build_simulator, simulate

def rss():
    with open("/proc/self/status") as fh:
        return next(int(x.split()[1]) for x in fh if x.startswith("VmRSS:")) / 1024.0

sc = load_scenario(paths.scenarios_dir() / "smoke.toml", duration=0.2, rerun=False,
                   report=False)
res = simulate(sc)
s = res.series()
names = list(s)
rows = np.column_stack([s[c] for c in names])
sim = build_simulator(sc)
RerunRecorder.BLOCK = 16
rec = RerunRecorder("feed", sys.argv[1])
rec.start(res.groups)
marks = {}
for k in range(16 * 400):
    row = rows[k % len(rows)].copy()
    row[0] = 0.02 * k
    rec.capture(sim, row, names)
    if (k + 1) % (16 * 40) == 0 and (k + 1) // 16 in (40, 400):
        (rec.flush if hasattr(rec, "flush") else rec._rec.flush)()
        marks[(k + 1) // 16] = rss()
print("RSS", marks[40], marks[400], getattr(rec, "chunks_sent", -1))
rec.close()
"""


@pytest.mark.skipif(not Path("/proc/self/status").exists(), reason="needs /proc (Linux)")
@pytest.mark.slow  # process RSS, allocator noise of a few MB
def test_the_recorders_memory_does_not_grow_with_the_chunks_it_sends(tmp_path):
    """360 blocks of about 120 chunks after the first 40: with the sink's index in
    memory RSS rose by about 1 kB a chunk (some 40 MB here); without it, by noise."""
    r = subprocess.run([sys.executable, "-c", _FEED, str(tmp_path / "feed.rrd")],
                       check=False, capture_output=True, text=True, cwd=ROOT, timeout=900,
                       env=dict(os.environ, PYTHONPATH=str(ROOT)))
    line = [x for x in r.stdout.splitlines() if x.startswith("RSS")]
    assert r.returncode == 0 and line, r.stderr[-2000:]
    _, early, late, chunks = line[0].split()
    grown = float(late) - float(early)
    print(f"\nRSS {early} MB after 40 blocks, {late} MB after 400 (chunks sent: {chunks})")
    assert int(chunks) == -1 or int(chunks) > 40_000  # -1: a recorder that does not count
    assert grown < 8.0, f"RSS grew by {grown:.1f} MB over 360 blocks"


# --------------------------------------------------------------------------------------
# Metrics in chunks
# --------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def series():
    """A short guided run's series (every column the metrics read) and its log."""
    from auv_mj.run.loader import load_scenario
    from auv_mj.run.loop import simulate

    sc = load_scenario(paths.scenarios_dir() / "depth_step.toml", duration=1.5, rerun=False,
                       report=False)
    sim = simulate(sc)
    return sim.series(), sim.mission_log


# The metrics' definitions on whole arrays (as they were computed before the series
# was streamed): a window of one chunk must give exactly these.
def _reference(a, m):
    def col(c):
        return a[c][m]

    x, y = a["hull_x_m"], a["hull_y_m"]
    psi = math.radians(a["heading_deg"][0])
    off = -(x - x[0]) * math.sin(psi) + (y - y[0]) * math.cos(psi)
    p = np.stack([a["hull_x_m"], a["hull_y_m"], a["hull_z_m"]], axis=1)[m]
    motors = {s: float(max(np.abs(a[f"motor{i}_{s}"][m]).max() for i in (1, 2, 3)))
              for s in ("current_a", "voltage_v")}
    return {
        "max_closure_wrist_rad": np.max(col("closure_wrist_rad")),
        "max_closure_drive_rad": np.max(col("closure_drive_rad")),
        "max_thrust_error_deg": np.max(col("thrust_error_deg")),
        "rms_thrust_error_deg": np.sqrt(np.mean(col("thrust_error_deg") ** 2)),
        "max_tracking_error_rad": max(np.abs(a[f"theta{i}_error_rad"][m]).max()
                                      for i in (1, 2, 3)),
        "saturation_fraction": np.mean(col("saturated")),
        "final_depth_m": col("depth_m")[-1],
        "max_depth_m": np.max(col("depth_m")),
        "min_depth_m": np.min(col("depth_m")),
        "max_depth_change_m": np.max(np.abs(col("depth_m") - a["depth_m"][0])),
        "max_abs_roll_deg": np.max(np.abs(col("roll_deg"))),
        "max_abs_pitch_deg": np.max(np.abs(col("pitch_deg"))),
        "final_heading_deg": col("heading_deg")[-1],
        "heading_change_deg": (col("heading_deg")[-1] - a["heading_deg"][0] + 180.0) % 360.0
        - 180.0,
        "final_speed_m_s": col("speed_m_s")[-1],
        "mean_speed_m_s": np.mean(col("speed_m_s")),
        "max_lateral_offset_m": np.abs(off[m]).max(),
        "distance_m": np.linalg.norm(np.diff(p, axis=0), axis=1).sum() if len(p) > 1 else 0.0,
        "final_screw_speed_rad_s": col("screw_speed_rad_s")[-1],
        "max_axis_error_deg": np.max(np.abs(col("axis_error_deg"))),
        "rms_axis_error_deg": np.sqrt(np.mean(col("axis_error_deg") ** 2)),
        "max_desired_axis_error_deg": np.max(col("desired_axis_error_deg")),
        "max_condition_number": np.max(col("condition_number")),
        "max_achieved_condition_number": np.max(col("achieved_condition_number")),
        "rate_limited_fraction": np.mean(col("rate_limited")),
        "max_mission_lag_s": np.max(col("mission_lag_s")),
        "governed_fraction": np.mean(col("wrist_pace") < 1.0),
        "max_servo_current_a": motors["current_a"],
        "max_servo_voltage_v": motors["voltage_v"],
        "servo_saturation_fraction": np.mean(col("servo_saturated") > 0),
        "mean_roll_deg": np.mean(col("roll_deg")),
        "mean_duct_rate_rpm": np.mean(col("duct_rate_rpm")),
    }


def _chunks(s, size):
    n = len(s["t_s"])
    for i in range(0, n, size):
        yield {c: v[i:i + size] for c, v in s.items()}


@pytest.mark.parametrize("after_s", [0.0, 0.7])
def test_the_streamed_metrics_are_the_whole_arrays_metrics(series, after_s):
    s, _ = series
    ref = _reference(s, s["t_s"] >= after_s - 1e-12)
    assert set(ref) == set(METRICS)
    whole = compute_metrics(s, after_s)
    for k, v in ref.items():  # one chunk: bit for bit
        assert whole[k] == float(v) or (math.isnan(v) and math.isnan(whole[k])), k
    for size in (1, 13, 50):
        acc = SeriesMetrics({after_s})
        for chunk in _chunks(s, size):
            acc.update(chunk)
        got = compute_metrics(acc, after_s)
        for k, v in whole.items():  # many: maxima and last values exact, sums to rounding
            assert got[k] == pytest.approx(v, rel=1e-12, abs=1e-15, nan_ok=True), (k, size)


def test_a_window_after_the_end_has_no_metrics(series):
    s, _ = series
    acc = SeriesMetrics({100.0})
    acc.update(s)
    assert all(math.isnan(v) for v in acc.metrics(100.0).values())
    with pytest.raises(KeyError):
        acc.metrics(3.0)


@pytest.mark.parametrize("steps", [None, "depth", "heading"])
def test_the_guidance_metrics_in_chunks_are_the_whole_logs(series, steps, monkeypatch):
    s, log = series
    whole = guidance_metrics(log, s, 0.2, steps=steps)
    acc = SeriesMetrics({0.2})
    for chunk in _chunks(s, 9):
        acc.update(chunk)
    monkeypatch.setattr(RowStore, "CHUNK_ROWS", 5)  # the log read back 5 periods at a time
    small = guidance_metrics(log, acc, 0.2, steps=steps)
    assert set(small) == set(whole)
    for k, v in whole.items():
        assert small[k] == pytest.approx(v, rel=1e-12, abs=1e-15, nan_ok=True), k
    assert math.isfinite(whole["screw_energy_j"]) and whole["screw_energy_j"] > 0.0


def test_the_log_summary_in_chunks_is_the_whole_logs():
    log = G.MissionLog(RowStore(len(G.MissionLog.COLUMNS), spill_rows=8, block_rows=4))
    rng = np.random.default_rng(3)
    for k in range(100):
        ref = G.Reference(heading=rng.normal(), depth=5.0, speed=1.0,
                          cross_track=rng.normal() if k % 9 else math.nan, segment=k // 30,
                          survey=bool(k % 3), done=k > 90)
        m = G.Measurement(0.1 * k, 0, 0, 5.0 + rng.normal(0, 0.1), rng.normal(0, 0.01), 0,
                          rng.normal(), 0, 0, 0, rng.normal(1.0, 0.1))
        c = G.ControlCommand(rng.normal(0, 0.2), rng.normal(0, 0.2), 350.0, 0.0, k % 4 == 0,
                             k % 5 == 0, k % 6 == 0, False, 0.0, ref)
        log.record(m, c)
    assert log.store.spilled and log.store.peak_held <= 12
    whole = log.summary(2.0, chunk_rows=1000)
    assert whole["time_to_complete_s"] == pytest.approx(9.1)
    for size in (1, 7, 64):
        got = log.summary(2.0, chunk_rows=size)
        for k, v in whole.items():
            assert got[k] == pytest.approx(v, rel=1e-12, nan_ok=True), (k, size)
    a = log.arrays()  # the definitions on whole arrays
    k = a["t"] >= 2.0
    assert whole["max_tilt_deg"] == float(np.degrees(np.arccos(np.clip(
        np.cos(a["delta_d"][k]) * np.cos(a["delta_r"][k]), -1, 1))).max())
    assert whole["saturated_pct"] == 100.0 * float(a["saturated"][k].mean())
    assert whole["cross_track_rms_m"] == G.rms(np.abs(a["cross_track"][k]))
    assert len(log) == 100 and len(log.rows) == 100


def test_steps_in_chunks_are_step_metrics_of_the_whole():
    rng = np.random.default_rng(5)
    t = np.arange(0.0, 60.0, 0.05)
    ref = np.select([t < 10, t < 25, t < 40], [0.0, 3.0, -2.0], 1.0)
    y = np.zeros_like(t)
    for i in range(1, len(t)):  # a first-order response with overshoot-ish noise
        y[i] = y[i - 1] + 0.08 * (ref[i] - y[i - 1]) + rng.normal(0, 0.01)
    y[700] = math.nan
    whole = G.step_metrics(t, ref, y, min_step=0.5)
    assert whole["count"] == 3.0 and math.isfinite(whole["rise_max_s"])
    for size in (1, 3, 100, 5000):
        tr = StepTracker(min_step=0.5)
        for i in range(0, len(t), size):
            tr.update(t[i:i + size], ref[i:i + size], y[i:i + size])
        got = tr.result()
        for k, v in whole.items():
            assert got[k] == v or (math.isnan(v) and math.isnan(got[k])), (k, size)


def test_unwrap_in_chunks_is_numpys():
    rng = np.random.default_rng(7)
    p = np.cumsum(rng.normal(0, 1.5, 500)) % (2 * np.pi) - np.pi
    p[100] = np.pi
    whole = np.unwrap(p)
    for size in (1, 2, 17, 500):
        u = _Unwrap()
        got = np.concatenate([u(p[i:i + size]) for i in range(0, len(p), size)])
        assert got.tobytes() == whole.tobytes(), size


# --------------------------------------------------------------------------------------
# The report's points
# --------------------------------------------------------------------------------------
def test_the_report_is_drawn_from_a_bounded_number_of_points():
    from auv_mj.report import COLUMNS, Decimator

    n = 10_001
    t = np.linspace(0.0, 200.0, n)
    s = {c: np.sin(t * (1 + i) * 0.1) for i, c in enumerate(COLUMNS)}
    s["t_s"] = t
    s["closure_leg2_rad"] = np.full(n, 1e-9)
    s["closure_leg2_rad"][4321] = 0.02  # one spike: it must survive
    s["depth_d_m"][:50] = math.nan
    small = Decimator(n, max_points=n)
    for chunk in _chunks(s, 777):
        small.update(chunk)
    exact = small.series()
    for c in COLUMNS:
        np.testing.assert_array_equal(exact[c], s[c])
    d = Decimator(n, max_points=1000)
    for chunk in _chunks(s, 777):
        d.update(chunk)
    out = d.series()
    assert {len(v) for v in out.values()} == {len(out["t_s"])}
    assert len(out["t_s"]) <= 1000
    assert np.all(np.diff(out["t_s"]) >= 0) and out["t_s"][0] == 0.0 and out["t_s"][-1] == 200.0
    assert out["closure_leg2_rad"].max() == 0.02
    for c in ("roll_deg", "theta1_rad"):
        assert (out[c].min(), out[c].max()) == (s[c].min(), s[c].max())
    assert out["hull_x_m"][-1] == s["hull_x_m"][-1]
    # buckets of 21 samples: the first two are NaN only (two points each), the third not
    assert np.isnan(out["depth_d_m"][:4]).all() and np.isfinite(out["depth_d_m"][4:]).all()
