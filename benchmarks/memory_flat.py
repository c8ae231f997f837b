"""A long mission's memory stays flat (issue 16 item 7): RSS at start, during and at the end.

Runs a bundled scenario (default: the guided ``depth_step``, which flies on at 10 m then
5 m after its steps) through :func:`auv_mj.run.runner.run_scenario`, the path of
``auv-mj run`` (time series, guidance log, rerun recording and report all on), and
prints the process's resident memory (``VmRSS`` of ``/proc/self/status``) before the
run, every ``--every`` simulated seconds while it runs, and after it, with the peak
(``VmHWM``) and the rows written. Each line while it runs has the rows the time series
has streamed to ``timeseries.csv`` by then and the sizes of the two files (they grow,
the process does not), and the recorder's part: the MB of arrays it holds
(:meth:`auv_mj.recording.RerunRecorder.held_bytes`) and the chunks it has sent (one
per entity and block of 4096 samples). Before each figure the recorder's stream is
flushed, so that no block is in flight: the figure is the settled one (a block in
flight is some 10 MB of chunks, which otherwise shows as noise of that size).

The libraries a run loads once (rerun, matplotlib) are imported before the start
figure, so that what follows is the run's own memory; the rows in memory rise for the
first blocks (the time series' 1024 rows, the recorder's 4096 samples, the guidance
log's 16384 periods: about 11 MB in all, full after 330 s at 50 Hz) and then stay.

Usage: ``python benchmarks/memory_flat.py [--scenario NAME|PATH] [--duration S]
[--every S] [--out DIR] [--no-rerun] [--no-report] [--index-while-streaming]``;
``--duration 1800`` is the 30-minute mission (two to five minutes of wall time).
``--no-rerun`` and ``--no-report`` leave those outputs out (the recorder's share is
the difference); ``--index-while-streaming`` runs the recorder as it was before (rerun's
file sink holding the footer's index of every chunk in memory while the run goes).
Linux only (``/proc``).
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from pathlib import Path

from auv_mj.run.loader import load_scenario, resolve_scenario_path
from auv_mj.run.runner import run_scenario


def status_mb(key: str) -> float:
    """A memory figure of this process from /proc/self/status (MB)."""
    with open("/proc/self/status", encoding="ascii") as fh:
        for line in fh:
            if line.startswith(key + ":"):
                return int(line.split()[1]) / 1024.0
    raise KeyError(key)


def csv_rows(path: Path) -> int:
    """Data rows in a CSV (its lines less the header), read in bounded pieces."""
    n = 0
    with path.open("rb") as fh:
        while block := fh.read(1 << 20):
            n += block.count(b"\n")
    return max(0, n - 1)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", default="depth_step")
    parser.add_argument("--duration", type=float, default=120.0,
                        help="simulated seconds (1800: the 30-minute mission)")
    parser.add_argument("--every", type=float, default=None,
                        help="simulated seconds between reports (default duration / 12)")
    parser.add_argument("--out", default=None, help="the run folder (default: a temporary one)")
    parser.add_argument("--no-rerun", action="store_true", help="without the rerun recording")
    parser.add_argument("--no-report", action="store_true", help="without the report")
    parser.add_argument("--index-while-streaming", action="store_true",
                        help="the recorder as it was: rerun's file sink keeps the footer's"
                             " index of every chunk in memory while the run goes")
    args = parser.parse_args()
    # loaded once per process, not the run's memory
    import matplotlib.backends.backend_agg
    import matplotlib.figure  # noqa: F401
    import rerun  # noqa: F401

    every = args.every or args.duration / 12.0
    scenario = load_scenario(resolve_scenario_path(args.scenario), duration=args.duration,
                             rerun=False if args.no_rerun else None,
                             report=False if args.no_report else None)
    from auv_mj.recording import RerunRecorder

    RerunRecorder.INDEX_WHILE_STREAMING = args.index_while_streaming

    recorders: list[RerunRecorder] = []  # the run's recorder, to print its part
    init = RerunRecorder.__init__

    def keep(self, *a, **k):
        init(self, *a, **k)
        recorders.append(self)

    RerunRecorder.__init__ = keep
    tmp = None
    if args.out is None:
        tmp = tempfile.TemporaryDirectory()
        folder = Path(tmp.name) / scenario.name
    else:
        folder = Path(args.out)
    partial = folder.with_name(f".{folder.name}.partial")
    partial_csv = partial / "timeseries.csv"
    rate = scenario.output.log_rate_hz
    print(f"{scenario.name}: {scenario.duration_s:g} s simulated, logged at {rate:g} Hz"
          f" ({scenario.n_steps} physics steps), rerun {scenario.output.rerun},"
          f" report {scenario.output.report}, into {folder}")
    start_rss = status_mb("VmRSS")
    print(f"{'sim t (s)':>10} {'wall (s)':>9} {'RSS (MB)':>9} {'CSV rows':>10} {'CSV (MB)':>9}"
          f" {'rrd (MB)':>9} {'rec (MB)':>9} {'chunks':>7}")
    print(f"{'start':>10} {0.0:9.1f} {start_rss:9.1f} {0:10d} {0.0:9.2f}", flush=True)
    t0 = time.perf_counter()
    samples: list[tuple[float, float]] = []
    next_report = [every]

    def progress(fraction: float, t: float) -> None:
        if t + 1e-9 < next_report[0] and fraction < 1.0:
            return
        next_report[0] += every
        for r in recorders:
            r.flush()  # what was sent written: the figure without a block in flight
        rss = status_mb("VmRSS")
        samples.append((t, rss))
        rows = csv_rows(partial_csv) if partial_csv.exists() else 0
        size = partial_csv.stat().st_size / 1e6 if partial_csv.exists() else 0.0
        rrd = partial / "recording.rrd"
        rrd_mb = rrd.stat().st_size / 1e6 if rrd.exists() else 0.0
        rec = recorders[-1] if recorders else None
        held = f"{rec.held_bytes() / 1e6:9.2f} {rec.chunks_sent:7d}" if rec else ""
        print(f"{t:10.1f} {time.perf_counter() - t0:9.1f} {rss:9.1f} {rows:10d} {size:9.2f}"
              f" {rrd_mb:9.2f} {held}", flush=True)

    result = run_scenario(scenario, folder, progress=progress)
    wall = time.perf_counter() - t0
    end_rss, peak = status_mb("VmRSS"), status_mb("VmHWM")
    summary = result.summary
    rows = csv_rows(result.folder / "timeseries.csv")
    sizes = {p.name: p.stat().st_size / 1e6 for p in sorted(result.folder.iterdir())}
    print(f"{'end':>10} {wall:9.1f} {end_rss:9.1f} {rows:10d}"
          f" {sizes['timeseries.csv']:9.2f}")
    print(f"RSS: {start_rss:.1f} MB at the start, {end_rss:.1f} MB at the end, peak (VmHWM)"
          f" {peak:.1f} MB")
    if len(samples) >= 2:
        (t1, first), (t2, last) = samples[0], samples[-1]
        top = max(r for _, r in samples)
        print(f"RSS during the loop: {first:.1f} MB at t = {t1:.0f} s, {last:.1f} MB at"
              f" t = {t2:.0f} s ({last - first:+.1f} MB over {t2 - t1:.0f} s), at most"
              f" {top:.1f} MB")
    print(f"rows written: {rows} (summary: {summary['samples']} samples;"
          f" {scenario.duration_s * rate + 1:.0f} expected at {rate:g} Hz),"
          f" status {summary['status']}, {summary['real_time_factor']:.2f}x real time")
    print("files: " + ", ".join(f"{k} {v:.1f} MB" for k, v in sizes.items()))
    print(json.dumps({"scenario": scenario.name, "duration_s": scenario.duration_s,
                      "rss_start_mb": round(start_rss, 1), "rss_end_mb": round(end_rss, 1),
                      "rss_peak_mb": round(peak, 1), "rows": rows,
                      "loop_rss_mb": [[round(t, 1), round(r, 1)] for t, r in samples]}))
    if tmp is not None:
        tmp.cleanup()
    return 0 if rows == summary["samples"] else 1


if __name__ == "__main__":
    sys.exit(main())
