"""Guided missions in scenario files (issue 6): the ``[mission] type`` tables load,
write back and load again to the same scenario, and a short guided run stops with its
mission and leaves the guidance columns and metrics."""

from __future__ import annotations

import json
import math
import tomllib

import pytest

from auv_mj.cli import main
from auv_mj.runner import GUIDANCE_COLUMNS, GUIDANCE_METRICS, read_csv
from auv_mj.scenario import (
    MISSION_TYPES,
    ScenarioError,
    dumps_toml,
    load_scenario,
    resolved_dict,
    scenario_from_dict,
)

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


def test_a_guided_run_stops_with_its_mission(tmp_path, capsys):
    path = tmp_path / "s.toml"
    path.write_text(HEAD + MISSIONS["waypoints"].split("[[mission.waypoint]]\nx_m = 20")[0]
                    + "\n[guidance]\nstop_when_done = true\n\n[output]\nrerun = false\n"
                    "report = false\n\n[[expect]]\nmetric = \"cross_track_max_m\"\nmax = 0.1\n")
    out = tmp_path / "run"
    assert main(["run", str(path), "--out", str(out)]) == 0
    summary = json.loads((out / "summary.json").read_text())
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
