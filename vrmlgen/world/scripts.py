"""The Script nodes: the clock starter and the live sphere sensors (one ECMAScript text each)."""

from __future__ import annotations

import numpy as np

from ..scenario.model import BoxObstacle, CylinderObstacle, MeshObstacle, PlaneObstacle, WallObstacle
from ..sim.obstacles import center_of
from ..templating import render
from .model import Node, Route, Script, ScriptField

KIND = {"sphere": 0, "box": 1, "cylinder": 2, "plane": 3, "agent": 4}


def clock_start() -> tuple[list, list[Route]]:
    """A ticker and a Script that restart CLOCK at load in viewers that phase it on the epoch."""
    script = Script("CLOCK_START", [ScriptField("inputOnly", "SFTime", "set_time"),
                                    ScriptField("outputOnly", "SFTime", "stopTime_changed"),
                                    ScriptField("outputOnly", "SFTime", "startTime_changed"),
                                    ScriptField("outputOnly", "SFBool", "tickEnabled_changed")], render("clock_start.js"))
    routes = [Route("TICK", "time", "CLOCK_START", "set_time"), Route("CLOCK_START", "stopTime_changed", "CLOCK", "set_stopTime"),
              Route("CLOCK_START", "startTime_changed", "CLOCK", "set_startTime"),
              Route("CLOCK_START", "tickEnabled_changed", "TICK", "set_enabled")]
    return [Node("TimeSensor", "TICK", loop=True), script], routes


def sensor_script(scenario, a: int, agent_defs, obstacle_defs, dynamic, detection_colors) -> tuple[Script, list[Route]]:
    """Agent a's live sensor: fed its own, the obstacles' and the other agents' positions through
    ROUTEs (the agents' only with `response.agents`); it shows `detection_colors` (SPD, SSD, agent)
    as the baked colours do."""
    agent, def_ = scenario.agents[a], agent_defs[a]
    rows, routes, moving = [], [Route(f"{def_}_POS", "value_changed", f"{def_}_SCRIPT", "set_position")], []
    for obstacle, odef in zip(scenario.obstacles, obstacle_defs):
        if obstacle.name in dynamic:
            moving.append(len(rows))
            routes.append(Route(f"{odef}_POS", "value_changed", f"{def_}_SCRIPT", f"set_object{len(rows)}"))
        rows.append(_row(obstacle))
    for b, other in enumerate(scenario.agents if scenario.response.agents else ()):  # the others, when their detection shows
        if b != a:
            moving.append(len(rows))
            routes.append(Route(f"{agent_defs[b]}_POS", "value_changed", f"{def_}_SCRIPT", f"set_object{len(rows)}"))
            rows.append([KIND["agent"], *other.start, other.radius, 0.0, 0.0, 0.0])
    spd_color, ssd_color, agent_color = detection_colors
    interface = [
        ScriptField("initializeOnly", "MFFloat", "data", np.array(rows, float).reshape(-1)),
        ScriptField("initializeOnly", "SFVec3f", "start", agent.start),
        ScriptField("initializeOnly", "SFFloat", "sensor", agent.sensor_radius),
        ScriptField("initializeOnly", "SFColor", "baseColor", agent.color),
        ScriptField("initializeOnly", "SFColor", "spdColor", spd_color),
        ScriptField("initializeOnly", "SFColor", "ssdColor", ssd_color),
        ScriptField("initializeOnly", "SFColor", "agentColor", agent_color),
        ScriptField("inputOnly", "SFVec3f", "set_position"),
        *[ScriptField("inputOnly", "SFVec3f", f"set_object{k}") for k in moving],
        ScriptField("outputOnly", "SFColor", "color_changed"),
    ]
    routes.append(Route(f"{def_}_SCRIPT", "color_changed", f"{def_}_MAT", "set_diffuseColor"))
    return Script(f"{def_}_SCRIPT", interface, render("sensor.js", agent=def_, moving=moving)), routes


def _row(obstacle) -> list[float]:
    """An obstacle as the script's 8 numbers: kind, centre, shape parameters."""
    if isinstance(obstacle, WallObstacle):
        obstacle = obstacle.as_box()
    center = list(center_of(obstacle))
    if isinstance(obstacle, BoxObstacle):
        return [KIND["box"], *center, *(np.asarray(obstacle.size) / 2), obstacle.yaw]
    if isinstance(obstacle, CylinderObstacle):
        return [KIND["cylinder"], *center, obstacle.radius, obstacle.height / 2, 0.0, 0.0]
    if isinstance(obstacle, PlaneObstacle):
        return [KIND["plane"], *center, *obstacle.normal, -float(np.dot(obstacle.point, obstacle.normal))]
    radius = obstacle.scale * obstacle.loaded_mesh.radius if isinstance(obstacle, MeshObstacle) else obstacle.radius
    return [KIND["sphere"], *center, radius, 0.0, 0.0, 0.0]
