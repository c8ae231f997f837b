"""The fully resolved scenario as a dict and as TOML (the run folder's
``scenario.resolved.toml``), which loads back to an equal scenario.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import tomli_w

from auv_mj.control.commands import Sine, Value
from auv_mj.run.schema import Scenario


def _value_out(v: Value) -> Any:
    return dataclasses.asdict(v) if isinstance(v, Sine) else v


def _mission_out(s: Scenario) -> dict[str, Any]:
    g = s.guided
    if g is None:
        return {"command": [
            {"t": c.t, "ramp_s": c.ramp_s, **{k: _value_out(v) for k, v in c.channels().items()}}
            for c in s.mission
        ]}
    out: dict[str, Any] = {"type": g.type, **g.options}
    if g.type == "waypoints":
        out["waypoint"] = [{"x_m": x, "y_m": y, "depth_m": z} for x, y, z in g.waypoints]
    return out


def resolved_dict(s: Scenario) -> dict[str, Any]:
    """The scenario as a TOML-layout dict with every default written out."""
    env = s.environment
    return {
        "schema_version": s.schema_version,
        "name": s.name,
        "description": s.description,
        "duration_s": s.duration_s,
        "timestep_s": s.timestep_s,
        "seed": s.seed,
        "clamped": s.clamped,
        "vehicle": {"params": s.vehicle.params, "overrides": dict(s.vehicle.overrides)},
        "environment": {
            "hydrodynamics": env.hydrodynamics,
            "switches": dataclasses.asdict(env.switches),
            "current": {
                "velocity": list(env.current.velocity),
                "shear": list(env.current.shear),
                "amplitude": env.current.amplitude,
                "period": env.current.period,
            },
        },
        "initial": dataclasses.asdict(s.initial),
        **({"tow": dataclasses.asdict(s.tow)} if s.tow is not None else {}),
        "sensors": dict(s.sensors),
        "mission": _mission_out(s),
        **({"guidance": dataclasses.asdict(s.guidance)} if s.guided is not None else {}),
        "controller": {
            "rate_hz": s.controller.rate_hz,
            "kind": s.controller.kind,
            "spin_mode": s.controller.spin_mode,
            "max_condition": s.controller.max_condition,
            "trim": s.controller.trim,
            "gains": dict(s.controller.gains),
            "servo": dict(s.controller.servo),
            "trim_gains": dict(s.controller.trim_gains),
            "governor": dict(s.controller.governor),
        },
        "output": dataclasses.asdict(s.output),
        "expect": [
            {k: v for k, v in dataclasses.asdict(e).items() if v is not None}
            for e in s.expect
        ],
    }


def dumps_toml(data: dict[str, Any], header: str = "") -> str:
    """TOML text of a dict of TOML types (written by ``tomli_w``), after ``header`` as
    ``#`` comment lines."""
    lines = [f"# {line}" if line else "#" for line in header.splitlines()]
    return "".join(f"{line}\n" for line in lines) + tomli_w.dumps(data)
