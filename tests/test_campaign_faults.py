"""Campaigns under faults: a worker SIGKILLed mid-run, SIGTERM and resume, a scheduler
and workers started as separate processes (loopback only), SIGTERM on ``auv-mj sweep``.

Each test drives ``auv-mj`` in a subprocess (so that it can be signalled) on the smoke
scenario: short runs of 0.2 s and a few long ones of 3-4 s simulated, so that a kill or
a signal lands while a run is certainly in progress (the test waits for the run's
in-flight file, which its worker writes before the run starts). Every process a test
starts it stops by its pid.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import psutil
import pyarrow.parquet as pq
import pytest

from auv_mj.cli import main

AUV = [sys.executable, "-m", "auv_mj"]
HEAD = ('schema_version = 1\nname = "f"\ndescription = "fault test"\n'
        'metrics = ["max_thrust_error_deg"]\n\n[scenario]\nbase = "smoke"\n')


def _file(tmp_path: Path, variables: str) -> Path:
    path = tmp_path / "c.toml"
    path.write_text(HEAD + "\n[variables]\n" + variables)
    return path


def _wait(predicate, timeout: float, what: str) -> None:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if predicate():
            return
        time.sleep(0.05)
    raise AssertionError(f"timed out after {timeout:g} s waiting for {what}")


def _marker(out: Path, run_id: str) -> dict | None:
    try:
        return json.loads((out / ".inflight" / f"{run_id}.json").read_text())
    except (OSError, ValueError):
        return None


def _rows(out: Path) -> list[dict]:
    return sorted(pq.read_table(out / "results").to_pylist(), key=lambda r: r["index"])


def _stop(procs) -> None:
    for p in procs:
        if p.poll() is None:
            p.terminate()
    for p in procs:
        try:
            p.wait(timeout=20)
        except subprocess.TimeoutExpired:
            p.kill()
            p.wait()


def test_a_worker_killed_mid_run_has_its_run_retried_and_nothing_is_lost(tmp_path):
    # runs: 0000 3 s, 0001 3 s, 0002 0.2 s, 0003 0.2 s (simulated)
    path = _file(tmp_path, "duration_s = [3.0, 0.2]\n\"controller.trim\" = [false, true]\n")
    out = tmp_path / "out"
    proc = subprocess.Popen([*AUV, "campaign", str(path), "--out", str(out), "--workers", "2"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        _wait(lambda: _marker(out, "0000") is not None, 120, "run 0000 to start")
        info = _marker(out, "0000")
        assert info["attempt"] == 1
        time.sleep(0.3)
        assert not (out / "results" / "run-0000.parquet").exists()  # in progress
        os.kill(info["pid"], signal.SIGKILL)
        _, stderr = proc.communicate(timeout=240)
    finally:
        _stop([proc])
    assert proc.returncode == 0, stderr
    assert "warning: run 0000: its worker died (attempt 1 of 3); running it again" in stderr
    rows = _rows(out)
    assert [r["run_id"] for r in rows] == ["0000", "0001", "0002", "0003"]  # once each
    assert len(list((out / "results").glob("*.parquet"))) == 4
    killed = rows[0]
    assert killed["attempts"] == 2 and killed["status"] == "passed"
    assert killed["worker"].rsplit(":", 1)[1] != str(info["pid"])  # another process
    assert [r["attempts"] for r in rows[1:]] == [1, 1, 1]
    summary = json.loads((out / killed["folder"] / "summary.json").read_text())
    assert summary["duration_s"] == 3.0 and summary["samples"] == 151  # whole
    assert killed["max_thrust_error_deg"] == summary["metrics"]["max_thrust_error_deg"]
    assert list((out / ".inflight").iterdir()) == []


def test_sigterm_stops_the_campaign_and_its_workers_and_a_rerun_resumes(tmp_path, capsys):
    # runs: 0000 0.2 s, 0001 20 s, 0002 0.2 s, 0003 20 s (simulated; 0001 must still be
    # under way when the signal comes, seconds of wall time with the compiled loop)
    path = _file(tmp_path, "\"controller.trim\" = [false, true]\nduration_s = [0.2, 20.0]\n")
    out = tmp_path / "out"
    proc = subprocess.Popen([*AUV, "campaign", str(path), "--out", str(out), "--workers", "2"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        _wait(lambda: (out / "results" / "run-0000.parquet").exists()
              and _marker(out, "0001") is not None, 120, "run 0000's row and run 0001")
        children = psutil.Process(proc.pid).children(recursive=True)
        workers = [c for c in children if "spawn" in " ".join(c.cmdline())]
        assert len(workers) == 2, [c.cmdline() for c in children]
        proc.send_signal(signal.SIGTERM)
        _, stderr = proc.communicate(timeout=60)
    finally:
        _stop([proc])
    assert proc.returncode == 128 + signal.SIGTERM, stderr
    assert "interrupted (SIGTERM)" in stderr and "run the same command again" in stderr
    _, alive = psutil.wait_procs(children, timeout=10)
    assert alive == []  # no worker outlives the campaign
    before = {r["run_id"] for r in _rows(out)}
    assert "0000" in before and "0001" not in before  # 0001 was cut off: no row
    assert list((out / ".inflight").iterdir()) == []
    assert not [p for p in (out / "runs").iterdir() if p.name.endswith((".partial", ".failed"))]
    stamps = {p.name: p.stat().st_mtime_ns for p in (out / "results").iterdir()}

    assert main(["campaign", str(path), "--out", str(out), "--workers", "2"]) == 0
    captured = capsys.readouterr()
    k = len(before)
    assert f"resuming {out}: {k} of 4 runs finished, {4 - k} to run" in captured.err
    assert f"{4 - k} run now, {k} before" in captured.out
    rows = _rows(out)
    assert [r["run_id"] for r in rows] == ["0000", "0001", "0002", "0003"]
    assert all(r["attempts"] == 1 and r["status"] != "error" for r in rows)
    for name, stamp in stamps.items():  # the finished rows were not rewritten
        assert (out / "results" / name).stat().st_mtime_ns == stamp


def _dask_cli() -> str:
    exe = Path(sys.executable).with_name("dask")
    assert exe.is_file(), "the dask command (dask[distributed]) is not installed"
    return str(exe)


def test_a_campaign_submitted_to_a_separately_started_scheduler_and_workers(tmp_path, capsys):
    path = _file(tmp_path, "\"controller.trim\" = [false, true]\n"
                           "\"controller.servo.amplifier_gain\" = [0.2, 0.5, 0.805]\n")
    path.write_text(path.read_text().replace('base = "smoke"\n',
                                             'base = "smoke"\nduration_s = 0.2\n'))
    sched_file = tmp_path / "scheduler.json"
    procs = [subprocess.Popen([_dask_cli(), "scheduler", "--host", "127.0.0.1", "--port", "0",
                               "--no-dashboard", "--scheduler-file", str(sched_file)],
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)]
    try:
        _wait(sched_file.exists, 60, "the scheduler file")
        address = json.loads(sched_file.read_text())["address"]
        assert address.startswith("tcp://127.0.0.1:")
        for i in range(2):
            procs.append(subprocess.Popen(
                [_dask_cli(), "worker", address, "--nthreads", "1", "--nworkers", "1",
                 "--host", "127.0.0.1", "--no-dashboard", "--name", f"w{i}"],
                stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))
        from distributed import Client
        with Client(address, timeout="30s") as client:
            client.wait_for_workers(2, timeout=90)
        out = tmp_path / "out"
        assert main(["campaign", str(path), "--out", str(out), "--scheduler", address]) == 0
        captured = capsys.readouterr()
        assert f"submitting to {address} (2 workers)" in captured.err
        worker_pids = {str(c.pid) for p in procs[1:]
                       for c in psutil.Process(p.pid).children(recursive=True)}
    finally:
        _stop(procs[::-1])
    rows = _rows(out)
    assert [r["run_id"] for r in rows] == [f"{i:04d}" for i in range(6)]
    ran_in = {r["worker"].rsplit(":", 1)[1] for r in rows}
    assert ran_in <= worker_pids and len(ran_in) == 2  # both separate workers ran runs
    assert all(r["status"] == "passed" for r in rows)


@pytest.mark.parametrize("sig, group", [(signal.SIGTERM, False), (signal.SIGINT, True)],
                         ids=["SIGTERM to the command", "Ctrl-C: SIGINT to its process group"])
def test_a_signal_on_sweep_jobs_2_leaves_no_worker_process(tmp_path, sig, group):
    out = tmp_path / "sweep"
    proc = subprocess.Popen([*AUV, "sweep", "smoke", "--set", "controller.trim=false,true",
                             "--duration", "30", "--jobs", "2", "--out", str(out)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True)
    try:
        _wait(lambda: _marker(out, "0000") is not None and _marker(out, "0001") is not None,
              120, "both runs to start")
        children = psutil.Process(proc.pid).children(recursive=True)
        assert len([c for c in children if "spawn" in " ".join(c.cmdline())]) == 2
        if group:  # what a terminal does: the workers get it too
            os.killpg(proc.pid, sig)
        else:
            proc.send_signal(sig)
        _, stderr = proc.communicate(timeout=60)
    finally:
        _stop([proc])
    assert proc.returncode == 128 + sig and "interrupted" in stderr, stderr
    _, alive = psutil.wait_procs(children, timeout=10)
    assert alive == []
    names = [p.name for p in out.iterdir()]
    assert not [n for n in names if n.startswith("trim-") or n.endswith(".partial")], names


def test_sigterm_on_a_serial_sweep_leaves_no_failed_run(tmp_path):
    out = tmp_path / "sweep"
    # 60 s simulated: the first run must still be running 0.5 s after it starts (the
    # compiled loop runs smoke at 10-20x real time: a 4 s run could finish first); the
    # signal ends it long before, so the length costs nothing
    proc = subprocess.Popen([*AUV, "sweep", "smoke", "--set", "controller.trim=false,true",
                             "--duration", "60", "--out", str(out)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        _wait(lambda: _marker(out, "0000") is not None, 60, "the first run to start")
        time.sleep(0.5)
        proc.send_signal(signal.SIGTERM)
        _, stderr = proc.communicate(timeout=60)
    finally:
        _stop([proc])
    assert proc.returncode == 128 + signal.SIGTERM and "interrupted" in stderr
    assert sorted(p.name for p in out.iterdir()) == [".inflight", "campaign.json", "results"]
    assert list((out / ".inflight").iterdir()) == [] and not (out / "sweep.csv").exists()
