"""Guided missions in scenario files (issue 6): the ``[mission] type`` tables load,
write back and load again to the same scenario, and a short guided run stops with its
mission and leaves the guidance columns and metrics."""

from __future__ import annotations

import json
import math
import tomllib

import pytest

from auv_mj.cli import main
from auv_mj.run.loader import load_scenario, scenario_from_dict
from auv_mj.run.metrics import GUIDANCE_COLUMNS, GUIDANCE_METRICS
from auv_mj.run.runner import read_csv
from auv_mj.run.schema import MISSION_TYPES, ScenarioError
from auv_mj.run.tomlio import dumps_toml, resolved_dict

HEAD = """schema_version = 1
name = "guided"
description = "A guided mission."
duration_s = 2.0

[initial]
depth_m = 5.0
speed_m_s = 1.0
"""

MISSIONS = {
    "waypoints": """[mission]
type = "waypoints"
speed_m_s = 1.0
[[mission.waypoint]]
x_m = 1.5
y_m = 0.0
depth_m = 5.0
[[mission.waypoint]]
x_m = 20
y_m = 5
depth_m = 6
""",
    "lawnmower": """[mission]
type = "lawnmower"
width_m = 20
length_m = 30.0
spacing_m = 10.0
depth_m = 5.0
""",
    "depth_steps": """[mission]
type = "depth_steps"
depths_m = [5, 8.0]
period_s = 10.0
""",
    "heading_steps": """[mission]
type = "heading_steps"
headings_deg = [0.0, 45]
period_s = 10.0
""",
    "station_keeping": """[mission]
type = "station_keeping"
x_m = 10.0
y_m = 0.0
depth_m = 5.0
""",
}


def test_every_type_has_an_example():
    assert set(MISSIONS) == set(MISSION_TYPES)


@pytest.mark.parametrize("kind", MISSION_TYPES)
def test_a_guided_mission_round_trips(kind, tmp_path):
    path = tmp_path / "s.toml"
    path.write_text(HEAD + MISSIONS[kind] + "\n[guidance]\nrate_hz = 25.0\n")
    s = load_scenario(path)
    assert s.guided is not None and s.guided.type == kind and s.mission == ()
    assert s.guidance.rate_hz == 25.0 and s.guidance.stop_when_done is False
    back = tmp_path / "back.toml"
    back.write_text(dumps_toml(resolved_dict(s)))
    assert load_scenario(back).replace(path=path) == s


def test_defaults_are_filled_in(tmp_path):
    s = scenario_from_dict(tomllib.loads(HEAD + MISSIONS["lawnmower"]), tmp_path / "x.toml")
    o = s.guided.options
    assert o["turn_radius_m"] == 5.0 and o["origin_m"] == [0.0, 0.0]
    assert o["speed_m_s"] == 1.0 and o["heading_deg"] == 0.0
    assert s.guidance.rate_hz == 50.0
    s = scenario_from_dict(tomllib.loads(HEAD + MISSIONS["heading_steps"]), tmp_path / "x.toml")
    assert s.guided.options["depth_m"] == 5.0  # initial.depth_m


def test_a_missing_required_key(tmp_path):
    text = HEAD + MISSIONS["lawnmower"].replace("length_m = 30.0\n", "")
    with pytest.raises(ScenarioError, match=r"mission\.length_m: missing required key$"):
        scenario_from_dict(tomllib.loads(text), tmp_path / "x.toml")


def _run_to_one_waypoint(tmp_path, guidance: str = "", tail: str = ""):
    """The waypoint mission cut to its first waypoint (1.5 m ahead), run with
    ``stop_when_done`` through the CLI; ``guidance`` is appended to ``[guidance]``.
    Returns (run folder, summary)."""
    path = tmp_path / "s.toml"
    path.write_text(HEAD + MISSIONS["waypoints"].split("[[mission.waypoint]]\nx_m = 20")[0]
                    + "\n[guidance]\nstop_when_done = true\n" + guidance
                    + "\n[output]\nrerun = false\nreport = false\n" + tail)
    out = tmp_path / "run"
    assert main(["run", str(path), "--out", str(out)]) == 0
    return out, json.loads((out / "summary.json").read_text())


def test_a_guided_run_stops_with_its_mission(tmp_path, capsys):
    out, summary = _run_to_one_waypoint(
        tmp_path, tail="\n[[expect]]\nmetric = \"cross_track_max_m\"\nmax = 0.1\n")
    assert summary["mission_type"] == "waypoints"
    stop = summary["stopped_at_s"]
    assert stop is not None and 0.2 < stop < 1.0  # 1.5 m ahead, 1 m acceptance radius
    g = summary["guidance_metrics"]
    assert set(g) == set(GUIDANCE_METRICS)
    assert math.isclose(g["time_to_complete_s"], stop, abs_tol=0.05)
    assert g["screw_energy_j"] > 0 and g["servo_energy_j"] >= 0
    assert summary["passed"] and summary["expectations"][0]["metric"] == "cross_track_max_m"
    series = read_csv(out / "timeseries.csv")
    assert set(GUIDANCE_COLUMNS) <= set(series)
    assert math.isclose(series["t_s"][-1], stop, abs_tol=1e-9)
    assert series["mission_done"][-1] == 1.0


def test_autopilot_and_los_tables_round_trip_and_reach_the_guidance(tmp_path):
    path = tmp_path / "s.toml"
    path.write_text(HEAD + MISSIONS["lawnmower"] + "\n[guidance.autopilot]\nheading_kp = 2.5\n"
                    "max_rpm = 1200\n[guidance.los]\nlookahead = 4.0\nswitch_on_pass = false\n")
    s = load_scenario(path)
    assert s.guidance.autopilot["heading_kp"] == 2.5 and s.guidance.autopilot["max_rpm"] == 1200
    assert s.guidance.autopilot["pitch_kp"] == 3.0  # defaults filled in
    assert s.guidance.los == {"lookahead": 4.0, "acceptance_radius": 1.0,
                              "switch_on_pass": False, "integral_gain": 0.0,
                              "max_integral": 20.0, "arcs": False}
    back = tmp_path / "back.toml"
    back.write_text(dumps_toml(resolved_dict(s)))
    assert load_scenario(back).replace(path=path) == s
    from auv_mj.run.loop import build_guidance, build_simulator

    sim = build_simulator(s)
    try:
        g = build_guidance(sim, s).guidance
        assert g.gains.heading_kp == 2.5 and g.gains.max_rpm == 1200
        assert g.mission.los.params.lookahead == 4.0
        assert g.mission.los.params.default_speed == 1.0  # the mission's speed_m_s
    finally:
        sim.close()


@pytest.mark.parametrize("table, message", [
    ("[guidance.autopilot]\nheading_kp = -1.0\n",
     r"guidance\.autopilot\.heading_kp = -1: expected a number >= 0$"),
    ("[guidance.autopilot]\nmin_rpm = 900\nmax_rpm = 800\n",
     r"guidance\.autopilot\.max_rpm = 800\.0: expected > min_rpm$"),
    ("[guidance.autopilot]\nheading_gain = 1.0\n", r"guidance\.autopilot\.heading_gain"),
    ("[guidance.los]\ndefault_speed = 2.0\n", r"guidance\.los\.default_speed"),
    ("[guidance.los]\nswitch_on_pass = 1\n", r"guidance\.los\.switch_on_pass = 1: expected"),
    ("[guidance.los]\nlookahead = 0.0\n", r"guidance\.los\.lookahead = 0: expected a number > 0$"),
    ("[guidance]\nlos = 3\n", r"guidance\.los = 3: expected a table$"),
])
def test_bad_autopilot_and_los_entries_are_one_line_errors(tmp_path, table, message):
    text = HEAD + MISSIONS["lawnmower"] + "\n" + table
    with pytest.raises(ScenarioError, match=message):
        scenario_from_dict(tomllib.loads(text), tmp_path / "x.toml")


def test_the_acceptance_radius_from_the_file_decides_when_the_mission_ends(tmp_path):
    """The waypoint 1.5 m ahead: reached within 1.0 s with the default 1 m acceptance
    radius (the test above), after 1.0 s with 0.3 m (1.2 m to go at about 1 m/s)."""
    _, summary = _run_to_one_waypoint(tmp_path, "[guidance.los]\nacceptance_radius = 0.3\n")
    stop = summary["stopped_at_s"]
    assert stop is not None and 1.0 < stop < 1.6


@pytest.mark.slow
@pytest.mark.parametrize("name", ["survey_still", "survey_cross_current", "depth_step",
                                  "tight_turn"])
def test_bundled_guided_scenario_meets_its_expectations_over_the_full_run(name, tmp_path):
    """The regression check of issue 6: each bundled guided scenario, run for its whole
    duration (1-2 min each), meets the expectations written in its file (the default
    suite runs them for 0.3 s only). A survey must also complete."""
    from auv_mj.base import paths
    from auv_mj.run.runner import run_scenario

    s = load_scenario(paths.scenarios_dir() / f"{name}.toml", rerun=False, report=False)
    result = run_scenario(s, tmp_path / name)
    for e in result.summary["expectations"]:
        print(f"\n{name}: {e['metric']} = {e['value']} (min {e['min']}, max {e['max']})",
              end="")
    assert result.passed, result.failed_expectations
    g = result.summary["guidance_metrics"]
    if s.guided.type == "lawnmower":
        assert g["time_to_complete_s"] is not None
    else:  # step missions: every step reached and settled (measured, docs/guidance.md)
        rise, over = g["step_rise_max_s"], g["step_overshoot_max_pct"]
        print(f"\n{name}: worst step rise {rise:.2f} s, overshoot {over:.2f} %,"
              f" settling {g['step_settling_max_s']:.2f} s")
        # Measured (docs/guidance.md): depth_step 16.7 s and 1.4 %; tight_turn 6.2 s and
        # 0.0 % (5.0 s before issue 15: the stern's base lift now damps the yaw,
        # docs/fidelity.md 1). The tight turn's bound is its scenario's own expectation,
        # 6.9 s, derived there (the model's details move the rise by 0.1 s, a cone cut
        # to 35 deg by 1.2 s).
        assert rise < {"depth_step": 20.0, "tight_turn": 6.9}[name]
        assert over < 5.0 and g["step_settling_max_s"] is not None


def test_a_lawnmowers_turn_points_reach_its_path(tmp_path):
    """`[mission] turn_points` sets the chords per quarter circle of the path the
    guidance follows (survey_still: 3 lines, joined by 2 semicircles, the 5 m radius
    being half the spacing: no straight piece between their quarters), and the
    resolved scenario keeps it."""
    from auv_mj.base import paths
    from auv_mj.control.guidance.missions import TURN_POINTS
    from auv_mj.run.loop import build_guidance, build_simulator

    data = tomllib.loads((paths.scenarios_dir() / "survey_still.toml").read_text())
    counts = {}
    for n in (TURN_POINTS, 8):
        data["mission"]["turn_points"] = n
        sc = scenario_from_dict(data, tmp_path / "s.toml")
        assert sc.guided.options["turn_points"] == n
        again = scenario_from_dict(tomllib.loads(dumps_toml(resolved_dict(sc))),
                                   tmp_path / "s.toml")
        assert again.guided.options["turn_points"] == n
        sim = build_simulator(sc)
        try:
            counts[n] = len(build_guidance(sim, sc).guidance.mission.waypoints)
        finally:
            sim.close()
    # the start, 3 line ends, and n chord ends per quarter circle, 4 quarters
    assert counts == {n: 4 + 4 * n for n in (TURN_POINTS, 8)}


def test_the_arcs_option_reaches_the_line_of_sight(tmp_path):
    """`[guidance.los] arcs = true` gives the mission's line of sight its arcs (and a
    resolved scenario keeps it); a value that is not a boolean is one line."""
    from auv_mj.base import paths
    from auv_mj.run.loop import build_guidance, build_simulator

    data = tomllib.loads((paths.scenarios_dir() / "survey_still.toml").read_text())
    for arcs in (False, True):
        data["guidance"]["los"] = {"arcs": arcs}
        sc = scenario_from_dict(data, tmp_path / "s.toml")
        again = scenario_from_dict(tomllib.loads(dumps_toml(resolved_dict(sc))),
                                   tmp_path / "s.toml")
        assert again.guidance.los["arcs"] is arcs
        sim = build_simulator(sc)
        try:
            assert build_guidance(sim, sc).guidance.mission.los.params.arcs is arcs
        finally:
            sim.close()
    data["guidance"]["los"] = {"arcs": 1}
    with pytest.raises(ScenarioError, match=r"guidance\.los\.arcs = 1: expected true or"
                                            r" false"):
        scenario_from_dict(data, tmp_path / "s.toml")


def test_the_crab_settings_reach_a_path_mission(tmp_path):
    """`[guidance.crab]` sets how a path mission turns its course into a heading
    (WaypointMission's crab arguments; the defaults are the class's own) and a
    resolved scenario keeps it; the other missions have none."""
    from auv_mj.base import paths
    from auv_mj.control.guidance.missions import WaypointMission
    from auv_mj.run.loop import build_guidance, build_simulator

    data = tomllib.loads((paths.scenarios_dir() / "survey_still.toml").read_text())
    default = WaypointMission([(0.0, 0.0, 5.0), (10.0, 0.0, 5.0)])
    for table, want in (({}, ("current", default.crab_time_constant,
                              default.min_crab_speed, default.max_crab)),
                        ({"mode": "course", "time_constant_s": 0.3, "max_deg": 30.0},
                         ("course", 0.3, default.min_crab_speed, math.radians(30.0)))):
        data["guidance"]["crab"] = table
        sc = scenario_from_dict(data, tmp_path / "s.toml")
        again = scenario_from_dict(tomllib.loads(dumps_toml(resolved_dict(sc))),
                                   tmp_path / "s.toml")
        assert again.guidance.crab == sc.guidance.crab
        sim = build_simulator(sc)
        try:
            m = build_guidance(sim, sc).guidance.mission
            assert (m.crab_mode, m.crab_time_constant, m.min_crab_speed,
                    m.max_crab) == want
        finally:
            sim.close()
    steps = scenario_from_dict(tomllib.loads(
        (paths.scenarios_dir() / "depth_step.toml").read_text()), tmp_path / "d.toml")
    assert steps.guidance.crab == {}
