"""Checks across fields: names, ranges that depend on each other, and the geometry of starts and goals."""

from __future__ import annotations

import math
import os

import numpy as np

from ..errors import ScenarioError
from .model import Agent, Scenario

MAX_STEPS = 100_000  # a step costs 0.14-0.2 ms however few the agents: a run at the limit takes 15-20 s alone, 10^6 steps minutes
MAX_SUBSTEPS = 100  # sub-steps per step: no body may move more than its radius in one
MAX_WORK = 1e9  # agents x steps x sub-steps: about an hour of stepping on one core
BYTES_PER_AGENT_FRAME = 160  # what a run holds per agent and recorded frame (trajectory, detections, analysis)
MEMORY_BUDGET_GIB = 4.0  # default budget; the environment variable VRMLGEN_MEMORY_BUDGET (GiB) sets another


def agent_where(agent: Agent, k: int) -> str:
    """The file's place of `agents[k]`: its `[[agents]]` entry, or the group or source it is a person of."""
    return f"groups[{agent.group}]" if agent.group is not None else f"sources[{agent.source}]" if agent.source is not None else f"agents[{k}]"


def _field(scenario: Scenario, k: int, key: str) -> str:
    """The file's field of the agent's `key`: a person's start is its group's or source's area."""
    agent = scenario.agents[k]
    crowd = agent.group is not None or agent.source is not None
    return f"{agent_where(agent, k)}.{'area' if crowd and key == 'start' else key}"


def check(scenario: Scenario) -> None:
    """Raise ScenarioError for the first inconsistency."""
    world = scenario.world
    if not scenario.agents:
        raise ScenarioError("expected at least one agent (in [[agents]], [[groups]] or [[sources]])", field="agents")
    _check_run_size(scenario)
    seen: dict[str, str] = {}
    for where, item in [(agent_where(a, k), a) for k, a in enumerate(scenario.agents)] + [
        (f"obstacles[{k}]", o) for k, o in enumerate(scenario.obstacles)
    ]:
        if item.name in seen:
            raise ScenarioError(f"expected a unique name, '{item.name}' is also {seen[item.name]}", field=f"{where}.name")
        seen[item.name] = where
    for k, agent in enumerate(scenario.agents):
        if (agent.motion or world.motion) == "ground" and agent.goal[1] != agent.start[1]:
            raise ScenarioError(f"a ground agent keeps its start height: expected the goal's y = {agent.start[1]:g} m, got {agent.goal[1]:g} (motion = \"free\" lets an agent fly)", field=_field(scenario, k, "goal"))
        if agent.sensor_radius < agent.radius:
            raise ScenarioError(f"expected a sensor radius of at least the radius {agent.radius:g} m, got {agent.sensor_radius:g}", field=_field(scenario, k, "sensor_radius"))
    if world.bounds is not None:
        _check_bounds(scenario)
    _check_geometry(scenario)


def _check_run_size(scenario: Scenario) -> None:
    """Refuse runs that cannot finish or would not fit: too many steps or sub-steps, too much work
    or memory."""
    world, agents = scenario.world, scenario.agents
    steps = world.duration / world.time_step
    if steps < 1 - 1e-9:
        raise ScenarioError(f"expected a duration of at least one time_step ({world.time_step:g} s), got {world.duration:g} s", field="world.duration")
    if steps > MAX_STEPS:
        raise ScenarioError(f"expected at most {MAX_STEPS} steps (duration / time_step), got {steps:.0f}: shorten the duration or lengthen the "
                            f"time_step", field="world.duration")
    speeds = [(a.max_speed, _field(scenario, k, "max_speed")) for k, a in enumerate(agents)]
    speeds += [(o.motion.speed, f"obstacles[{k}].motion.speed") for k, o in enumerate(scenario.obstacles) if o.motion is not None]
    fastest, where = max(speeds)
    smallest = min(a.radius for a in agents)
    substeps = math.ceil(fastest * world.time_step / smallest - 1e-9)
    if substeps > MAX_SUBSTEPS:
        raise ScenarioError(f"a step would need {substeps} sub-steps (speed {fastest:g} m/s x time_step {world.time_step:g} s / the smallest "
                            f"radius {smallest:g} m); at most {MAX_SUBSTEPS}: lower the speed or the time_step", field=where)
    work = len(agents) * math.ceil(steps) * max(substeps, 1)
    if work > MAX_WORK:
        raise ScenarioError(f"the run is {work:.3g} agent sub-steps (agents x steps x sub-steps); at most {MAX_WORK:.0e}", field="world.duration")
    budget = _memory_budget()
    need = len(agents) * (math.ceil(steps) + 1) * BYTES_PER_AGENT_FRAME / 2**30
    if need > budget:
        raise ScenarioError(f"the run would hold about {need:.3g} GiB ({len(agents)} agents x {math.ceil(steps) + 1} frames); the budget is "
                            f"{budget:g} GiB (VRMLGEN_MEMORY_BUDGET sets another): shorten it or use a longer time_step", field="world.duration")


def _memory_budget() -> float:
    text = os.environ.get("VRMLGEN_MEMORY_BUDGET")
    try:
        budget = MEMORY_BUDGET_GIB if text is None else float(text)
    except ValueError:
        budget = math.nan
    if not budget > 0:
        raise ScenarioError(f"expected a number of GiB above 0, got {text!r}", field="VRMLGEN_MEMORY_BUDGET")
    return budget


def _check_bounds(scenario: Scenario) -> None:
    xmin, xmax, zmin, zmax = scenario.world.bounds
    if not (xmin < xmax and zmin < zmax):
        raise ScenarioError(f"expected xmin < xmax and zmin < zmax, got {list(scenario.world.bounds)}", field="world.bounds")
    for k, agent in enumerate(scenario.agents):
        for key in ("start", "goal"):
            x, _, z = getattr(agent, key)
            if not (xmin <= x <= xmax and zmin <= z <= zmax):
                raise ScenarioError(f"expected a point inside world.bounds, got {list(getattr(agent, key))}", field=_field(scenario, k, key))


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
                raise ScenarioError(f"the agent {what} obstacle '{obstacles.names[m]}' (centre {gap:.3g} m from its surface, radius {radius[a]:g} m)", field=_field(scenario, a, key))
    i, j, _, dist2 = neighbors.for_size(len(agents)).pairs(starts, 2 * float(radius.max()))
    released = np.array([a.source is not None for a in agents])  # they enter once their spot is free
    overlap = np.flatnonzero((np.sqrt(dist2) < radius[i] + radius[j] - tol) & ~released[i] & ~released[j])
    if len(overlap):
        a, b = i[overlap[0]], j[overlap[0]]
        raise ScenarioError(f"the agent overlaps agent '{agents[a].name}' at the start ({np.sqrt(dist2[overlap[0]]):.3g} m apart, radii {radius[a]:g} + {radius[b]:g} m)", field=_field(scenario, b, "start"))
