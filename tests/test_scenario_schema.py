"""Scenario schema: strict loading, exact one-line errors, the resolved round trip.

Nothing here runs a simulation. The malformed corpus lives in
``tests/data/bad_scenarios/``; each file's first line is ``# expect: <substring>``,
the distinctive part of the message it must produce.
"""

from __future__ import annotations

import errno
import math
import os
import threading
import time
import tomllib
from pathlib import Path

import pytest

from auv_mj.base import paths
from auv_mj.cli import main
from auv_mj.control.commands import MissionExecutor, Sine
from auv_mj.control.guidance import AutopilotGains, LOSParams
from auv_mj.physics.water import Current, HydroSwitches
from auv_mj.run.loader import Command, bundled_scenarios, load_scenario, scenario_from_dict
from auv_mj.run.metrics import METRICS
from auv_mj.run.options import DRIVE_GAINS, SERVO_OPTIONS, TRIM_OPTIONS
from auv_mj.run.schema import ScenarioError
from auv_mj.run.tomlio import dumps_toml, resolved_dict

BAD = Path(__file__).parent / "data" / "bad_scenarios"
BAD_FILES = sorted(BAD.glob("*.toml"))


def _expected(path: Path) -> str:
    first = path.read_text().splitlines()[0]
    assert first.startswith("# expect: "), f"{path.name} lacks its '# expect:' line"
    return first.removeprefix("# expect: ")


def test_the_corpus_is_large_enough():
    assert len(BAD_FILES) >= 20
    assert len(BAD_FILES) + len(HOSTILE) >= 60  # issue 16


@pytest.mark.parametrize("path", BAD_FILES, ids=[p.stem for p in BAD_FILES])
def test_malformed_scenario_exits_2_with_its_message(path, tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)  # a default run folder would land in ./runs
    out = tmp_path / "run"
    assert main(["run", str(path), "--out", str(out)]) == 2
    captured = capsys.readouterr()
    err = captured.err
    assert err.endswith("\n") and err.count("\n") == 1, err  # one line
    assert err.startswith(f"error: {path}: ")
    assert _expected(path) in err
    assert "Traceback" not in err and captured.out == ""
    assert list(tmp_path.iterdir()) == []  # no run folder, no partial or failed one


@pytest.mark.parametrize("path", BAD_FILES, ids=[p.stem for p in BAD_FILES])
def test_check_refuses_what_run_refuses(path, tmp_path, monkeypatch, capsys):
    """`check` runs every validation `run` does before it writes (issue 16: a water
    density of 1e-9 passed `check`, then failed `run` on the derived dry mass)."""
    monkeypatch.chdir(tmp_path)
    assert main(["check", str(path)]) == 2
    captured = capsys.readouterr()
    assert captured.err.count("\n") == 1 and _expected(path) in captured.err
    assert captured.out == "" and list(tmp_path.iterdir()) == []


# --------------------------------------------------------------------------------------
# Hostile inputs (issue 16): files that are not files, that never end, that nest without
# end, that cannot be read; run folders that cannot be made. Each case builds its input
# under tmp_path and gives (scenario, expected text, --out or None, the path named).
# --------------------------------------------------------------------------------------
_TINY = ('schema_version = 1\nname = "tiny"\ndescription = "test"\nduration_s = 0.05\n'
         "clamped = true\n")
HOSTILE = {}


def _hostile(fn):
    HOSTILE[fn.__name__] = fn
    return fn


def _write(tmp: Path, text: str | bytes, name: str = "s.toml") -> Path:
    path = tmp / name
    path.write_bytes(text if isinstance(text, bytes) else text.encode())
    return path


def _with_params(tmp: Path, params: Path) -> Path:
    return _write(tmp, _TINY + f'\n[vehicle]\nparams = "{params}"\n')


def _fifo(tmp: Path, name: str) -> Path:
    path = tmp / name
    os.mkfifo(path)
    # Should a reader block on it (the old code did), open and close the writing end
    # later so that the test fails instead of hanging.
    def unblock():
        for _ in range(100):
            time.sleep(0.2)
            try:
                os.close(os.open(path, os.O_WRONLY | os.O_NONBLOCK))
            except OSError:
                pass
    threading.Thread(target=unblock, daemon=True).start()
    return path


def _loop(tmp: Path, name: str) -> Path:
    (tmp / f"{name}.b").symlink_to(tmp / name)
    (tmp / name).symlink_to(tmp / f"{name}.b")
    return tmp / name


def _unreadable(tmp: Path, monkeypatch, path: Path) -> Path:
    path.chmod(0)
    if os.geteuid() == 0:  # root reads through a mode: refuse the open as a kernel would
        real = os.open

        def deny(p, *args, **kwargs):
            if os.fspath(p) == os.fspath(path):
                raise PermissionError(errno.EACCES, "Permission denied", os.fspath(p))
            return real(p, *args, **kwargs)

        monkeypatch.setattr(os, "open", deny)
    return path


@_hostile
def deep_inline_table(tmp, mp):
    return _write(tmp, "x = " + "{a = " * 5000 + "1" + "}" * 5000 + "\n"), "nested too deeply"


@_hostile
def deep_array(tmp, mp):
    return _write(tmp, "x = " + "[" * 5000 + "]" * 5000 + "\n"), "nested too deeply"


@_hostile
def nested_beyond_the_limit(tmp, mp):
    return (_write(tmp, _TINY + "x = " + "{a = " * 40 + "1" + "}" * 40 + "\n"),
            "nested more than 32 levels deep")


@_hostile
def deep_overrides(tmp, mp):
    return (_write(tmp, _TINY + "[vehicle.overrides]\nhull = " + "{a = " * 40 + "1"
                   + "}" * 40 + "\n"), "nested more than 32 levels deep")


@_hostile
def fifo(tmp, mp):
    return _fifo(tmp, "s.toml"), "expected a scenario file, not a special file"


@_hostile
def dev_null(tmp, mp):
    (tmp / "s.toml").symlink_to(os.devnull)
    return tmp / "s.toml", "expected a scenario file, not a special file"


@_hostile
def symlink_loop(tmp, mp):
    return _loop(tmp, "s.toml"), "cannot open it: a symbolic link loop"


@_hostile
def dangling_symlink(tmp, mp):
    (tmp / "s.toml").symlink_to(tmp / "gone.toml")
    return tmp / "s.toml", "file not found"


@_hostile
def fifty_megabytes(tmp, mp):
    path = _write(tmp, _TINY)
    with path.open("r+b") as fh:
        fh.truncate(50 * 2**20)  # sparse: instant to make, 50 MB to read
    return path, "52428800 bytes: expected a scenario file of at most 4194304 bytes"


@_hostile
def unreadable(tmp, mp):
    return _unreadable(tmp, mp, _write(tmp, _TINY)), "permission denied"


@_hostile
def a_folder(tmp, mp):
    (tmp / "s.toml").mkdir()
    return tmp / "s.toml", "expected a scenario file, not a folder"


@_hostile
def invalid_utf8(tmp, mp):
    return _write(tmp, b'name = "\xff\xfe"\n'), "not valid TOML"


@_hostile
def nul_bytes(tmp, mp):
    return _write(tmp, _TINY.encode() + b"\x00\x00\n"), "not valid TOML"


@_hostile
def binary_garbage(tmp, mp):
    return _write(tmp, bytes(range(256)) * 64), "not valid TOML"


@_hostile
def empty_file(tmp, mp):
    return _write(tmp, ""), "schema_version: missing required key"


@_hostile
def name_too_long_for_a_file(tmp, mp):
    return tmp / ("s" * 300 + ".toml"), "cannot open it: file name too long"


@_hostile
def params_fifo(tmp, mp):
    return (_with_params(tmp, _fifo(tmp, "p.toml")),
            "vehicle.params: {tmp}/p.toml: expected a parameter file, not a special file")


@_hostile
def params_symlink_loop(tmp, mp):
    return (_with_params(tmp, _loop(tmp, "p.toml")),
            "vehicle.params: {tmp}/p.toml: cannot open it: a symbolic link loop")


@_hostile
def params_folder(tmp, mp):
    (tmp / "p.toml").mkdir()
    return (_with_params(tmp, tmp / "p.toml"),
            "vehicle.params: {tmp}/p.toml: expected a parameter file, not a folder")


@_hostile
def params_unreadable(tmp, mp):
    params = _unreadable(tmp, mp, _write(tmp, "schema_version = 1\n", "p.toml"))
    return _with_params(tmp, params), "vehicle.params: {tmp}/p.toml: permission denied"


@_hostile
def params_name_too_long(tmp, mp):
    return (_with_params(tmp, tmp / ("p" * 300 + ".toml")),
            "vehicle.params: {tmp}/ppp")


@_hostile
def out_below_a_file(tmp, mp):
    (tmp / "f").write_text("")
    return _write(tmp, _TINY), "is a file, not a folder", tmp / "f" / "run"


@_hostile
def out_is_a_file(tmp, mp):
    (tmp / "f").write_text("")
    return _write(tmp, _TINY), "already exists and is not an empty folder", tmp / "f"


@_hostile
def out_in_an_unwritable_folder(tmp, mp):
    (tmp / "ro").mkdir()
    (tmp / "ro").chmod(0o555)
    if os.geteuid() == 0:  # root writes through a mode: stand in for a read-only mount
        real = os.access
        mp.setattr(os, "access", lambda p, mode, **kw: False if os.fspath(p) == os.fspath(
            tmp / "ro") else real(p, mode, **kw))
    return _write(tmp, _TINY), "is not writable", tmp / "ro" / "run"


@_hostile
def out_name_too_long(tmp, mp):
    return _write(tmp, _TINY), "a name of 300 characters: expected at most", tmp / ("r" * 300)


@pytest.mark.parametrize("case", sorted(HOSTILE))
def test_hostile_input_exits_2_with_one_line(case, tmp_path, monkeypatch, capsys):
    """One line naming the file and what was expected, exit 2, quickly, without
    blocking, and nothing written: for `run`, and for `check` where it reads a file."""
    tmp = tmp_path / "in"
    tmp.mkdir()
    monkeypatch.chdir(tmp_path)
    scenario, expected, *rest = HOSTILE[case](tmp, monkeypatch)
    out = rest[0] if rest else tmp_path / "run"
    expected = expected.format(tmp=tmp)
    before = sorted(tmp_path.rglob("*"))
    commands = [["run", str(scenario), "--out", str(out), "--no-rerun", "--no-report"]]
    if not rest:
        commands.append(["check", str(scenario)])
    for argv in commands:
        start = time.monotonic()
        code = main(argv)
        elapsed = time.monotonic() - start
        captured = capsys.readouterr()
        err = captured.err
        assert code == 2, (argv[0], err)
        assert err.count("\n") == 1 and err.startswith("error: "), err  # one line
        assert expected in err, err
        named = out if rest else scenario
        assert f"error: {named}: " in err or f"error: {scenario}: " in err, err
        assert "Traceback" not in err and captured.out == ""
        assert elapsed < 10.0, f"{argv[0]} took {elapsed:.1f} s"
        assert sorted(tmp_path.rglob("*")) == before  # nothing left behind


def test_a_missing_scenario_file(tmp_path, capsys):
    missing = tmp_path / "nope.toml"
    assert main(["check", str(missing)]) == 2
    assert capsys.readouterr().err == f"error: {missing}: file not found\n"


def test_check_reports_every_bad_file_and_runs_nothing(capsys):
    files = [str(BAD / "unknown_top_key.toml"), str(paths.scenarios_dir() / "smoke.toml"),
             str(BAD / "bad_schema_version.toml")]
    assert main(["check", *files]) == 2
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 2 and "duraton_s" in err[0] and "schema_version = 2" in err[1]


def test_check_accepts_every_bundled_scenario(capsys):
    files = [str(p) for p in bundled_scenarios()]
    assert main(["check", *files]) == 0
    assert capsys.readouterr().out.count(": ok (") == len(files)


def test_list_shows_each_bundled_scenario_with_its_description(capsys):
    assert main(["list"]) == 0
    out = capsys.readouterr().out
    for p in bundled_scenarios():
        sc = load_scenario(p)
        assert sc.name == p.stem  # file and scenario share the name
        assert any(line.startswith(p.stem) and sc.description in line for line in out.splitlines())


@pytest.mark.parametrize("path", bundled_scenarios(), ids=lambda p: p.stem)
def test_resolved_scenario_round_trips(path):
    sc = load_scenario(path)
    text = dumps_toml(resolved_dict(sc), header="resolved")
    again = scenario_from_dict(tomllib.loads(text), path)
    assert again == sc
    assert again.params == sc.params


def test_defaults_are_filled_in(params):
    sc = load_scenario(paths.scenarios_dir() / "paper_mission_bench.toml")
    assert sc.timestep_s == params.simulation.timestep
    assert sc.controller.rate_hz == 1.0 / sc.timestep_s
    assert sc.controller.gains == {k: g.default for k, g in DRIVE_GAINS.items()}
    ctl = load_scenario(paths.scenarios_dir() / "smoke.toml").controller
    assert (ctl.kind, ctl.spin_mode, ctl.trim, ctl.max_condition) == ("servo", "axis", False, 8.0)
    assert set(ctl.servo) == set(SERVO_OPTIONS) and set(ctl.trim_gains) == set(TRIM_OPTIONS)
    assert ctl.servo["amplifier_gain"] == params.servo.amplifier_gain  # the vehicle's K_a
    assert ctl.servo["friction_compensation"] == 0.8 and ctl.servo["load_feedforward"] is True
    assert sc.initial.depth_m == params.simulation.home_depth
    assert sc.environment.switches == HydroSwitches()
    # the bench runs in the paper's 1 m/s current (issue 4); the rest of it defaults
    assert sc.environment.current == Current(velocity=(-1.0, 0.0, 0.0))
    assert sc.output.log_rate_hz == 50.0 and sc.output.rerun and sc.output.report
    assert set(resolved_dict(sc)) >= {"vehicle", "environment", "initial", "mission",
                                      "controller", "output", "expect"}


def _minimal(**extra) -> dict:
    return {"schema_version": 1, "name": "t", "description": "d", "duration_s": 1.0, **extra}


def test_vehicle_shorthand_overrides_and_timestep(tmp_path, params):
    data = _minimal(
        timestep_s=0.0005,
        vehicle={"params": "auv", "overrides": {"hull": {"buoyancy_ratio": 1.01},
                                               "wrist.alpha2_deg": 85.0}},
    )
    sc = scenario_from_dict(data, tmp_path / "s.toml")
    assert sc.params.hull.buoyancy_ratio == 1.01
    assert math.isclose(math.degrees(sc.params.wrist.alpha2), 85.0)
    assert sc.params.simulation.timestep == sc.timestep_s == 0.0005
    assert sc.vehicle.overrides == {"hull.buoyancy_ratio": 1.01, "wrist.alpha2_deg": 85.0}
    shorthand = scenario_from_dict(_minimal(vehicle="auv"), tmp_path / "s.toml")
    assert shorthand.vehicle.params == "auv" and shorthand.params == params


def test_relative_params_path_is_resolved_against_the_scenario(tmp_path):
    (tmp_path / "v").mkdir()
    (tmp_path / "v" / "p.toml").write_text(paths.default_params_file().read_text())
    sc = scenario_from_dict(_minimal(vehicle="v/p.toml"), tmp_path / "s.toml")
    assert Path(sc.vehicle.params) == (tmp_path / "v" / "p.toml").resolve()


def test_command_line_overrides_are_validated(tmp_path):
    path = tmp_path / "s.toml"
    sc = scenario_from_dict(_minimal(), path, duration=0.25, seed=7, rerun=False)
    assert (sc.duration_s, sc.seed, sc.output.rerun) == (0.25, 7, False)
    with pytest.raises(ScenarioError, match=r"^--duration -1: expected a number > 0"):
        scenario_from_dict(_minimal(), path, duration=-1)
    with pytest.raises(ScenarioError, match=r"^--seed -2: expected an integer >= 0"):
        scenario_from_dict(_minimal(), path, seed=-2)


def test_cli_rejects_bad_option_values(capsys):
    assert main(["run", "smoke", "--duration", "-1"]) == 2
    assert "--duration: expected a number > 0" in capsys.readouterr().err


def test_every_metric_is_documented():
    assert all(m.doc for m in METRICS.values())
    assert len(METRICS) >= 15


# --------------------------------------------------------------------------------------
# Mission semantics
# --------------------------------------------------------------------------------------
def test_hold_last_value_and_ramps():
    ex = MissionExecutor((
        Command(t=0.0, screw_rpm=100.0),
        Command(t=1.0, ramp_s=2.0, screw_rpm=300.0, delta_r_deg=10.0),
        Command(t=4.0, delta_d_deg=-5.0),
    ))
    assert ex.value("screw_rpm", 0.5) == 100.0
    assert ex.value("delta_r_deg", 0.5) == 0.0  # before any row sets it
    assert math.isclose(ex.value("screw_rpm", 2.0), 200.0)  # raised cosine: halfway at mid-ramp
    assert math.isclose(ex.value("delta_r_deg", 2.0), 5.0)
    assert ex.value("screw_rpm", 3.0) == 300.0
    assert ex.value("screw_rpm", 10.0) == 300.0 and ex.value("delta_r_deg", 10.0) == 10.0
    assert ex.value("delta_d_deg", 3.9) == 0.0 and ex.value("delta_d_deg", 4.0) == -5.0


def test_sine_values_and_duct_spin_integration():
    sine = Sine(amplitude=20.0, frequency_hz=0.25, phase_deg=90.0, offset=1.0)
    ex = MissionExecutor((Command(t=0.0, delta_r_deg=sine, duct_spin_rpm=60.0),))
    assert math.isclose(ex.value("delta_r_deg", 0.0), 21.0)
    assert math.isclose(ex.value("delta_r_deg", 2.0), -19.0)
    for k in range(1, 1001):
        spin = ex.advance_spin(k * 1e-3)
    assert math.isclose(spin, 2 * math.pi, rel_tol=1e-12)  # 60 rpm for 1 s


def test_the_schema_reference_names_every_switch_gain_and_metric():
    import dataclasses

    text = (paths.scenarios_dir() / "README.md").read_text()
    names = [f.name for f in dataclasses.fields(HydroSwitches)]
    names += list(DRIVE_GAINS) + list(SERVO_OPTIONS) + list(TRIM_OPTIONS)
    names += list(METRICS) + ["kind", "spin_mode", "max_condition", "trim"]
    names += [p.name for p in bundled_scenarios()]
    names += [f.name for f in dataclasses.fields(AutopilotGains)]
    names += [f.name for f in dataclasses.fields(LOSParams) if f.name != "default_speed"]
    missing = [n for n in names if f"`{n}" not in text and f"{n} =" not in text]
    assert missing == []


def test_the_complete_example_in_the_schema_reference_loads(tmp_path):
    text = (paths.scenarios_dir() / "README.md").read_text()
    block = text.split("```toml\n", 1)[1].split("```", 1)[0]
    path = tmp_path / "example.toml"
    path.write_text(block)
    sc = load_scenario(path)
    assert sc.name == "turn_demo" and len(sc.mission) == 2 and len(sc.expect) == 1
    # (the top-level fidelity key travels as a vehicle override: docs/fidelity-fast.md)
    assert sc.vehicle.overrides == {"hull.buoyancy_ratio": 1.01, "wrist.alpha2_deg": 85.0,
                                    "simulation.fidelity": "full"}
    assert isinstance(sc.mission[1].delta_d_deg, Sine)
