"""``auv-mj run`` behaviour: determinism, failed expectations, failed runs, run folders."""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import time
import tomllib
from pathlib import Path

import pytest

from auv_mj.base import paths
from auv_mj.cli import main
from auv_mj.run.telemetry import _Sampler

SMOKE = paths.scenarios_dir() / "smoke.toml"
FAST = ["--duration", "0.1", "--no-rerun", "--no-report"]


def _scenario(tmp_path: Path, extra: str = "", name: str = "tiny") -> Path:
    path = tmp_path / f"{name}.toml"
    path.write_text(
        f'schema_version = 1\nname = "{name}"\ndescription = "test"\nduration_s = 0.05\n'
        "clamped = true\n\n[[mission.command]]\nt = 0.0\nramp_s = 0.05\nscrew_rpm = 300.0\n"
        + extra
    )
    return path


def test_same_scenario_and_seed_give_identical_time_series(tmp_path):
    a, b = tmp_path / "a", tmp_path / "b"
    assert main(["run", str(SMOKE), "--out", str(a), "--seed", "3", *FAST]) == 0
    assert main(["run", str(SMOKE), "--out", str(b), "--seed", "3", *FAST]) == 0
    csv_a = (a / "timeseries.csv").read_bytes()
    assert csv_a == (b / "timeseries.csv").read_bytes()
    assert len(csv_a.splitlines()) == 1 + 6  # header + t = 0 .. 0.1 s at 50 Hz
    summary = json.loads((a / "summary.json").read_text())
    assert summary["seed"] == 3
    assert "seed = 3" in (a / "scenario.resolved.toml").read_text()
    assert not (a / "recording.rrd").exists() and not (a / "report.png").exists()


def test_a_failed_expectation_exits_1_and_the_summary_says_which(tmp_path, capsys):
    path = _scenario(tmp_path, '\n[[expect]]\nmetric = "max_closure_wrist_rad"\nmax = 1.0\n'
                               '\n[[expect]]\nmetric = "final_screw_speed_rad_s"\nmin = 1e6\n')
    out = tmp_path / "run"
    assert main(["run", str(path), "--out", str(out), "--no-rerun", "--no-report"]) == 1
    captured = capsys.readouterr()
    assert "FAILED 1 of 2 expectations" in captured.out
    assert "expectation failed: tiny: final_screw_speed_rad_s = " in captured.err
    assert "(expected min 1e+06)" in captured.err and "Traceback" not in captured.err
    summary = json.loads((out / "summary.json").read_text())  # a complete folder
    assert summary["passed"] is False and summary["status"] == "failed expectations"
    failed = [e["metric"] for e in summary["expectations"] if not e["passed"]]
    assert failed == ["final_screw_speed_rad_s"]


def test_a_run_that_raises_leaves_only_a_failed_folder(tmp_path, monkeypatch, capsys):
    # fails mid-run, in the telemetry both loops (Python and compiled) go through
    calls = {"n": 0}
    original = _Sampler.row

    def exploding_row(self, loop):
        calls["n"] += 1
        if calls["n"] > 1:
            raise RuntimeError("boom at row 2")
        return original(self, loop)

    monkeypatch.setattr(_Sampler, "row", exploding_row)
    out = tmp_path / "run"
    assert main(["run", str(_scenario(tmp_path)), "--out", str(out)]) == 1
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "the run failed: RuntimeError: boom at row 2" in err
    assert "Traceback" not in err
    failed = tmp_path / "run.failed"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run.failed", "tiny.toml"]
    text = (failed / "error.txt").read_text()
    assert text.startswith("RuntimeError: boom at row 2") and "Traceback" in text
    assert not (failed / "summary.json").exists()  # never looks complete
    assert (failed / "scenario.resolved.toml").exists()  # what was written before


def test_default_run_folder_and_several_scenarios(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    tiny = _scenario(tmp_path)
    assert main(["run", str(tiny), "--no-rerun", "--no-report"]) == 0
    (folder,) = (tmp_path / "runs").iterdir()
    assert folder.name.startswith("tiny-") and (folder / "summary.json").is_file()
    other = _scenario(tmp_path, name="other")
    out = tmp_path / "many"
    assert main(["run", str(tiny), str(other), str(tiny), "--out", str(out),
                 "--no-rerun", "--no-report"]) == 0
    assert sorted(p.name for p in out.iterdir()) == ["other", "tiny", "tiny-2"]
    capsys.readouterr()


def test_bad_input_anywhere_runs_nothing(tmp_path, capsys):
    good = _scenario(tmp_path)
    bad = tmp_path / "bad.toml"
    bad.write_text("schema_version = 1\n")
    out = tmp_path / "many"
    assert main(["run", str(good), str(bad), "--out", str(out)]) == 2
    assert "bad.toml: name: missing required key" in capsys.readouterr().err
    assert not out.exists()


def test_out_must_be_new_or_empty(tmp_path, capsys):
    out = tmp_path / "run"
    out.mkdir()
    (out / "keep.txt").write_text("mine")
    assert main(["run", str(_scenario(tmp_path)), "--out", str(out)]) == 2
    assert "already exists and is not an empty folder" in capsys.readouterr().err
    assert [p.name for p in out.iterdir()] == ["keep.txt"]
    empty = tmp_path / "empty"
    empty.mkdir()
    assert main(["run", str(_scenario(tmp_path)), "--out", str(empty), *FAST[2:]]) == 0


def test_quiet_when_stderr_is_not_a_terminal(tmp_path, capsys):
    assert main(["run", str(_scenario(tmp_path)), "--out", str(tmp_path / "r"), *FAST[2:]]) == 0
    captured = capsys.readouterr()
    assert captured.err == ""  # no progress bar, no warnings
    assert captured.out.count("\n") == 1


@pytest.mark.parametrize("make", ["missing", "folder_without_rrd", "not_rrd"])
def test_view_rejects_what_is_not_a_recording(tmp_path, capsys, make):
    target = tmp_path / "x"
    if make == "folder_without_rrd":
        target.mkdir()
    elif make == "not_rrd":
        target = tmp_path / "x.csv"
        target.write_text("t_s\n")
    assert main(["view", str(target)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith(f"error: {target}: ")


def test_python_dash_m_lists_the_bundled_scenarios():
    run = subprocess.run([sys.executable, "-m", "auv_mj", "list"], capture_output=True,
                         text=True, timeout=120)
    assert run.returncode == 0, run.stderr
    listed = {line.split()[0] for line in run.stdout.splitlines()[:-2] if line.strip()}
    assert listed == {p.stem for p in paths.scenarios_dir().glob("*.toml")}


def test_rerun_and_matplotlib_are_imported_only_when_used():
    code = (
        "import sys, auv_mj.cli, auv_mj.run.runner, auv_mj.run.loader, auv_mj.recording,"
        " auv_mj.report; print(sorted(m for m in ('rerun', 'matplotlib') if m in sys.modules))"
    )
    run = subprocess.run([sys.executable, "-W", "error", "-c", code], capture_output=True,
                         text=True, timeout=120)
    assert run.returncode == 0, run.stderr
    assert run.stdout.strip() == "[]"


def test_an_unstable_simulation_fails_the_run(tmp_path, capsys):
    # The stiff loop closures cannot be integrated at a 50 ms step: the wrist's loops
    # come apart within a few steps (auv_mj.run.health stops the run there, before
    # MuJoCo flags the state as unstable and silently resets it).
    path = _scenario(tmp_path, "\n[[mission.command]]\nt = 0.01\ndelta_r_deg = 20.0\n")
    text = path.read_text().replace("duration_s = 0.05", "duration_s = 1.0\ntimestep_s = 0.05")
    path.write_text(text + "\n[controller]\nrate_hz = 20.0\n[controller.gains]\n"
                           "wrist_bandwidth_hz = 1.0\n")
    out = tmp_path / "run"
    code = main(["run", str(path), "--out", str(out), "--no-rerun", "--no-report"])
    err = capsys.readouterr().err
    assert code == 1 and not out.exists(), err
    assert "the run failed" in err
    error = (tmp_path / "run.failed" / "error.txt").read_text()
    assert error.startswith(("UnphysicalState: the wrist loop closure opened",
                             "DivergenceError: MuJoCo found the simulation unstable"))


# --------------------------------------------------------------------------------------
# Races and signals (issue 16): a run folder is complete and consistent, or marked failed
# --------------------------------------------------------------------------------------
# A run in a subprocess that holds in its first physics step until the file `go` exists.
_HELD = """
import sys, time
from pathlib import Path
from auv_mj.run.telemetry import _Sampler

go, original = Path(sys.argv[1]), _Sampler.row

def row(self, loop):  # held at its first row (either loop logs through here)
    (go.parent / "held").touch()  # the run is under way: signals land here
    while not go.exists():
        time.sleep(0.01)
    return original(self, loop)

_Sampler.row = row
from auv_mj.cli import main
sys.exit(main(sys.argv[2:]))
"""


def _held_run(tmp_path: Path, out: Path, go: Path) -> subprocess.Popen:
    """Start ``auv-mj run tiny --out OUT`` held at its first logged row; return once it
    is held there (its partial folder exists, its simulator is built)."""
    driver = tmp_path / "held.py"
    driver.write_text(_HELD)
    proc = subprocess.Popen(
        [sys.executable, str(driver), str(go), "run", str(_scenario(tmp_path)), "--out",
         str(out), "--no-rerun", "--no-report"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )
    partial, held = out.with_name(f".{out.name}.partial"), tmp_path / "held"
    deadline = time.monotonic() + 120
    while not (partial.exists() and held.exists()):
        if proc.poll() is not None or time.monotonic() > deadline:
            proc.kill()
            raise AssertionError(f"the held run did not start: {proc.communicate()}")
        time.sleep(0.02)
    return proc


def _leftovers(tmp_path: Path) -> list[str]:
    return sorted(p.name for p in tmp_path.iterdir()
                  if p.name not in ("tiny.toml", "held.py", "go", "held"))


def test_a_second_run_into_a_folder_in_use_is_refused(tmp_path, capsys):
    """Two runs with one --out: the second is refused with one line and exit 2 and
    touches nothing; the first completes a consistent folder (its own duration in both
    the resolved scenario and the summary)."""
    out, go = tmp_path / "run", tmp_path / "go"
    first = _held_run(tmp_path, out, go)
    try:
        (tmp_path / "x").mkdir()
        other = _scenario(tmp_path / "x")
        code = main(["run", str(other), "--out", str(out), "--duration", "0.02",
                     "--no-rerun", "--no-report"])
        err = capsys.readouterr().err
    finally:
        go.touch()
        _, stderr = first.communicate(timeout=300)
    assert code == 2, err
    assert err.count("\n") == 1 and f"error: {out}: in use by another run" in err
    assert first.returncode == 0, stderr
    summary = json.loads((out / "summary.json").read_text())
    resolved = tomllib.loads((out / "scenario.resolved.toml").read_text())
    assert summary["duration_s"] == resolved["duration_s"] == 0.05
    assert sorted(p.name for p in out.iterdir()) == sorted(summary["files"])
    assert _leftovers(tmp_path) == ["run", "x"]  # no lock, no partial, no failed folder


@pytest.mark.parametrize(("sig", "code", "what"), [
    (signal.SIGTERM, 143, "terminated (SIGTERM)"),
    (signal.SIGINT, 130, "interrupted (SIGINT)"),
])
def test_a_signal_marks_the_run_failed_and_a_rerun_clears_the_mark(tmp_path, capsys, sig,
                                                                   code, what):
    """SIGTERM is handled as SIGINT is: one line on stderr naming the failure marker,
    ``run.failed/error.txt``, the shell's exit code; nothing hidden left behind. A later
    successful run into the same --out removes the stale marker."""
    out, go = tmp_path / "run", tmp_path / "go"
    proc = _held_run(tmp_path, out, go)
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=120)
    failed = tmp_path / "run.failed"
    assert proc.returncode == code, err
    assert err == f"error: {what}; the run is marked failed in {failed}\n"
    reason = (failed / "error.txt").read_text().splitlines()[0]
    assert reason == ("Terminated: SIGTERM (signal 15)" if sig == signal.SIGTERM
                      else "KeyboardInterrupt: interrupted (SIGINT)")
    assert _leftovers(tmp_path) == ["run.failed"]
    assert main(["run", str(_scenario(tmp_path)), "--out", str(out), *FAST[2:]]) == 0
    assert (out / "summary.json").is_file()
    assert _leftovers(tmp_path) == ["run"]  # the stale run.failed is gone
    capsys.readouterr()


def test_a_default_run_folder_taken_meanwhile_gets_the_next_name(tmp_path, monkeypatch,
                                                                 capsys):
    """Without --out, a run whose default folder another run holds takes the next
    suffix instead of failing or sharing it."""
    from auv_mj.run import runner

    name = tmp_path / "runs" / "tiny-20000101-000000"
    name.parent.mkdir()
    real = runner.default_run_folder

    def at_a_fixed_time(n, runs_dir="runs", *, skip=frozenset()):
        return name if name not in skip else real(n, runs_dir, skip=skip)

    monkeypatch.setattr(runner, "default_run_folder", at_a_fixed_time)
    held = runner._FolderLock(name)  # another run holds this name
    assert held.acquire()
    try:
        assert main(["run", str(_scenario(tmp_path)), "--runs-dir", str(tmp_path / "runs"),
                     *FAST[2:]]) == 0
    finally:
        held.release()
    (folder,) = (tmp_path / "runs").iterdir()
    assert folder.name.startswith("tiny-") and folder != name
    capsys.readouterr()


# --------------------------------------------------------------------------------------
# The viewer on a machine without a display (issue 16)
# --------------------------------------------------------------------------------------
def _rrd(tmp_path: Path) -> Path:
    rrd = tmp_path / "recording.rrd"
    rrd.write_bytes(b"RRF2")
    return rrd


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="X11/Wayland only")
def test_view_without_a_display_says_so_and_offers_what_works(tmp_path, monkeypatch, capsys):
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    spawned = []
    monkeypatch.setattr(subprocess, "Popen", lambda *a, **k: spawned.append(a))
    assert main(["view", str(tmp_path)]) == 2  # no recording: bad input, as before
    _rrd(tmp_path)
    capsys.readouterr()
    assert main(["view", str(tmp_path)]) == 1
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("error: no display here")
    assert f"auv-mj view --web {tmp_path}" in err and "rerun recording.rrd" in err
    assert spawned == []  # nothing started that would fail out of sight


def test_view_web_serves_on_loopback(tmp_path, monkeypatch, capsys):
    rrd = _rrd(tmp_path)
    calls = []
    monkeypatch.setattr(subprocess, "call", lambda argv: calls.append(argv) or 0)
    assert main(["view", "--web", str(rrd)]) == 0
    (argv,) = calls
    assert argv[1:] == ["--serve-web", "--bind", "127.0.0.1", "--web-viewer-port", "0",
                        str(rrd)]
    assert "127.0.0.1" in capsys.readouterr().err


def test_view_reports_a_viewer_that_cannot_start(tmp_path, monkeypatch, capsys):
    monkeypatch.setenv("DISPLAY", ":99")
    fake = tmp_path / "rerun"
    fake.write_text("#!/bin/sh\necho 'Error: failed to open the display :99' >&2\nexit 1\n")
    fake.chmod(0o755)
    from auv_mj import cli

    monkeypatch.setattr(cli.shutil, "which", lambda *a, **k: str(fake))
    assert main(["view", str(_rrd(tmp_path)), "--wait", "30"]) == 1
    err = capsys.readouterr().err
    assert err.count("\n") == 1
    assert "the rerun viewer did not open: Error: failed to open the display :99" in err
