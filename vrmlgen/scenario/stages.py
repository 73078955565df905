"""`[[stages]]` and journeys: the waypoints and waiting areas people go through on their way to a
goal or an exit.

A stage is a waypoint (`point`, passed within `distance`) or an area (`area`) where people stand at
spots of their own until a rule releases them: at a time (`until`), a while after they stepped in
(`wait`), or in batches (`every` seconds, `batch` people at a time, from `first`). An area with no
rule is passed on reaching it. An agent, a group or a source lists the stages it goes through in
`journey`, in order; after the last it heads for its `goal` or `exit` as without one.

The spots of an area are the sites of a hexagonal lattice `SPOT_RADII` of the largest body's radii
apart (someone walking to a spot farther in passes between those standing), every body wholly
inside the area and clear of obstacles.
"""

from __future__ import annotations

import difflib

import numpy as np

from ..errors import ScenarioError
from .groups import Blocked, ground_shape, overlapped, sites_in
from .model import Scenario, Stage

DISTANCE = 0.5  # m: how near a waypoint one passes, by default
SPOT_RADII = 4  # the spots of a waiting area lie this many of the largest body's radii apart
RULES = ("until", "wait", "every")


def kind(stage: Stage) -> str:
    """"waypoint", "waiting" (an area with a rule) or "area" (an area passed on reaching it)."""
    if stage.point is not None:
        return "waypoint"
    return "waiting" if any(getattr(stage, rule) is not None for rule in RULES) else "area"


def resolve(scenario: Scenario) -> Scenario:
    """ScenarioError for the first fault of a stage (its shape, its rule, its name, an overlap with
    another stage's area or an exit) or of a journey (a stage that does not exist); the scenario as it was."""
    import shapely

    index: dict[str, int] = {}
    areas = []
    for k, stage in enumerate(scenario.stages):
        where, who = f"stages[{k}]", f"stage '{stage.name}'"
        if stage.name in index:
            raise ScenarioError(f"expected a unique name, '{stage.name}' is also an earlier stage", field=f"{where}.name")
        index[stage.name] = k
        if (stage.point is None) == (stage.area is None):
            raise ScenarioError(f"{who}: expected either a point (a waypoint) or an area (a waiting area)", field=f"{where}.point")
        rules = [rule for rule in RULES if getattr(stage, rule) is not None]
        if stage.point is not None:
            for key in (*RULES, "batch", "first"):
                if getattr(stage, key) is not None:
                    raise ScenarioError(f"{who}: a waypoint is passed, not waited at: `{key}` needs an area", field=f"{where}.{key}")
            continue
        if stage.distance is not None:
            raise ScenarioError(f"{who}: `distance` is a waypoint's: an area is reached by stepping into it", field=f"{where}.distance")
        if len(rules) > 1:
            raise ScenarioError(f"{who}: expected one release rule of {', '.join(RULES)}, got {' and '.join(rules)}", field=f"{where}.{rules[1]}")
        for key in ("batch", "first"):
            if getattr(stage, key) is not None and stage.every is None:
                raise ScenarioError(f"{who}: `{key}` belongs to batches: give `every` too", field=f"{where}.{key}")
        area = ground_shape(stage.area, f"{where}.area")
        if (j := overlapped(area, areas)) is not None:
            raise ScenarioError(f"{who}: its area overlaps the area of stage '{scenario.stages[j].name}'", field=f"{where}.area")
        areas.append((k, area))
    from .exits import shape

    for e, exit_ in enumerate(scenario.exits):
        geometry = shape(exit_, f"exits[{e}]")
        for k, area in areas:
            if shapely.intersects(area, geometry) and not shapely.touches(area, geometry):
                raise ScenarioError(f"stage '{scenario.stages[k].name}': its area overlaps exit '{exit_.name}' (who stood there would leave)",
                                    field=f"stages[{k}].area")
    for kind_, entries in (("agents", scenario.agents), ("groups", scenario.groups), ("sources", scenario.sources)):
        for k, who in enumerate(entries):
            for name in who.journey:
                if name not in index:
                    hint = difflib.get_close_matches(name, list(index), n=1)
                    known = f" (did you mean '{hint[0]}'?)" if hint else f"; stages: {', '.join(index)}" if index else "; the scenario has no [[stages]]"
                    raise ScenarioError(f"no stage named '{name}'{known}", field=f"{kind_}[{k}].journey")
    return scenario


def check_places(scenario: Scenario, obstacles) -> None:
    """ScenarioError for a waypoint that no body of its people can pass clear of the static
    obstacles, or a waiting area that holds no spot for them."""
    from .checks import agent_where

    for k, stage in enumerate(scenario.stages):
        users = [a for a in scenario.agents if stage.name in a.journey]
        if not users:
            continue
        radius = max(a.radius for a in users)
        y = users[0].start[1]
        where, who = f"stages[{k}]", f"stage '{stage.name}'"
        if stage.point is not None:
            if len(obstacles):
                x, z = stage.point
                distance = DISTANCE if stage.distance is None else stage.distance
                _, which, d, _ = obstacles.within(np.array([(x, y, z)]), obstacles.start, radius, ~obstacles.dynamic)
                if (d < radius - distance).any():
                    m = int(which[np.argmin(d)])
                    raise ScenarioError(f"{who}: the waypoint lies inside obstacle '{obstacles.names[m]}': no body of radius {radius:g} m comes "
                                        f"within {distance:g} m of ({x:g}, {z:g})", field=f"{where}.point")
            continue
        if kind(stage) == "waiting" and not len(spots(stage, radius, y, obstacles, scenario.field.contact_tolerance)):
            raise ScenarioError(f"{who}: the area holds no spot for a body of radius {radius:g} m clear of obstacles "
                                f"(of {agent_where(users[0], scenario.agents.index(users[0]))})", field=f"{where}.area")


def spots(stage: Stage, radius: float, y: float, obstacles, tol: float) -> np.ndarray:
    """The spots (S, 2) of a waiting area for bodies of radius up to `radius`: the lattice sites
    `SPOT_RADII` radii apart, every body inside the area and clear of obstacles, in rows (-z to +z)."""
    area = ground_shape(stage.area, "area")
    sites = sites_in(area, max(SPOT_RADII * radius, 2 * (radius + tol)), np.array([0.5, 0.5]), radius + tol)
    if not len(sites):
        return sites
    blocked, _ = Blocked(obstacles, (), y, tol)(sites, radius)
    return sites[~blocked]


def check_ways(scenario: Scenario) -> None:
    """ScenarioError for a stage its people cannot use (a waypoint inside an obstacle, a waiting area
    with no spot, or one that no way leads to from where they come), or a crowd that no way leads
    to its goal or exit (`sim.journeys.no_way`)."""
    from ..sim.journeys import no_way
    from ..sim.obstacles import ObstacleSet

    obstacles = ObstacleSet(scenario.obstacles, scenario.field.obstacle_repulsion)
    check_places(scenario, obstacles)
    fault = no_way(scenario, obstacles)
    if fault is not None:
        raise fault
