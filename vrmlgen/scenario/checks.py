"""Checks across fields: names, ranges that depend on each other, and the geometry of starts and goals."""

from __future__ import annotations

import numpy as np

from ..errors import ScenarioError
from .model import Scenario

MAX_STEPS = 1_000_000


def check(scenario: Scenario) -> None:
    """Raise ScenarioError for the first inconsistency."""
    world = scenario.world
    if not scenario.agents:
        raise ScenarioError("expected at least one agent", field="agents")
    steps = world.duration / world.time_step
    if steps > MAX_STEPS:
        raise ScenarioError(f"expected at most {MAX_STEPS} steps, got duration/time_step = {steps:.0f}", field="world.time_step")
    seen: dict[str, str] = {}
    for where, item in [(f"agents[{k}]", a) for k, a in enumerate(scenario.agents)] + [
        (f"obstacles[{k}]", o) for k, o in enumerate(scenario.obstacles)
    ]:
        if item.name in seen:
            raise ScenarioError(f"expected a unique name, '{item.name}' is also {seen[item.name]}", field=f"{where}.name")
        seen[item.name] = where
    for k, agent in enumerate(scenario.agents):
        if (agent.motion or world.motion) == "ground" and agent.goal[1] != agent.start[1]:
            raise ScenarioError(f"a ground agent keeps its start height: expected the goal's y = {agent.start[1]:g} m, got {agent.goal[1]:g} (motion = \"free\" lets an agent fly)", field=f"agents[{k}].goal")
        if agent.sensor_radius < agent.radius:
            raise ScenarioError(f"expected a sensor radius of at least the radius {agent.radius:g} m, got {agent.sensor_radius:g}", field=f"agents[{k}].sensor_radius")
    for k, obstacle in enumerate(scenario.obstacles):
        if obstacle.motion is not None and not obstacle.motion.waypoints:
            raise ScenarioError("expected at least one waypoint", field=f"obstacles[{k}].motion.waypoints")
    if world.bounds is not None:
        _check_bounds(scenario)
    _check_geometry(scenario)


def _check_bounds(scenario: Scenario) -> None:
    xmin, xmax, zmin, zmax = scenario.world.bounds
    if not (xmin < xmax and zmin < zmax):
        raise ScenarioError(f"expected xmin < xmax and zmin < zmax, got {list(scenario.world.bounds)}", field="world.bounds")
    for k, agent in enumerate(scenario.agents):
        for key in ("start", "goal"):
            x, _, z = getattr(agent, key)
            if not (xmin <= x <= xmax and zmin <= z <= zmax):
                raise ScenarioError(f"expected a point inside world.bounds, got {list(getattr(agent, key))}", field=f"agents[{k}].{key}")


def _check_geometry(scenario: Scenario) -> None:
    from ..sim import neighbors
    from ..sim.obstacles import ObstacleSet

    agents = scenario.agents
    tol = scenario.field.contact_tolerance  # as in the run: within it, bodies touch
    radius = np.array([a.radius for a in agents])
    starts = np.array([a.start for a in agents], float)
    goals = np.array([a.goal for a in agents], float)
    obstacles = ObstacleSet(scenario.obstacles, scenario.field.obstacle_repulsion)
    if len(obstacles):
        for key, points, centers in (("start", starts, obstacles.centers(0.0)), ("goal", goals, obstacles.start)):
            rows, which, d, _ = obstacles.within(points, centers, radius - tol)
            for a, m, gap in zip(rows, which, d):
                if gap >= radius[a] - tol or (key == "goal" and obstacles.dynamic[m]):
                    continue
                what = "overlaps" if key == "start" else "lies inside"
                raise ScenarioError(f"the agent {what} obstacle '{obstacles.names[m]}' (centre {gap:.3g} m from its surface, radius {radius[a]:g} m)", field=f"agents[{a}].{key}")
    i, j, _, dist2 = neighbors.for_size(len(agents)).pairs(starts, 2 * float(radius.max()))
    overlap = np.flatnonzero(np.sqrt(dist2) < radius[i] + radius[j] - tol)
    if len(overlap):
        a, b = i[overlap[0]], j[overlap[0]]
        raise ScenarioError(f"the agent overlaps agent '{agents[a].name}' at the start ({np.sqrt(dist2[overlap[0]]):.3g} m apart, radii {radius[a]:g} + {radius[b]:g} m)", field=f"agents[{b}].start")
