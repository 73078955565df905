"""Imported trajectories as the scenario a world is built from: a sphere for each person, the
walkable area's walls (or an existing world placed as its environment), and the ground."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..scenario.model import Agent, Scenario, World
from . import DEFAULT_WALL_HEIGHT, geometry
from .rows import Imported

PERSON_COLOR = (0.2, 0.4, 1.0)
GROUND_MARGIN = 2.0  # m round everything on the drawn ground


def scenario_of(imported: Imported, wall_height: float = DEFAULT_WALL_HEIGHT, environment: Path | None = None) -> Scenario:
    """The scenario of `imported`: its people as agents `P<id>` (standing where they first appear,
    their goal where they last are), the walls of its walkable area, unless `environment` (a world
    file) is placed in its stead."""
    result = imported.result
    first, last = result.spans().T
    people = np.arange(len(result.agent_names))
    starts, goals = result.positions[first, people], result.positions[last, people]
    agents = tuple(Agent(name=name, start=tuple(map(float, s)), goal=tuple(map(float, g)), radius=float(r), sensor_radius=float(r),
                         color=PERSON_COLOR) for name, s, g, r in zip(result.agent_names, starts, goals, imported.radius))
    area = imported.geometry if environment is None else None
    obstacles = geometry.walls(area, wall_height) if area is not None else ()
    extent = np.abs(result.positions[..., [0, 2]]).reshape(-1, 2).max(axis=0) + float(imported.radius.max())
    if area is not None:
        x0, y0, x1, y1 = area.bounds
        extent = np.maximum(extent, [max(abs(x0), abs(x1)), max(abs(y0), abs(y1))])
    world = World(name=result.name, duration=float(result.times[-1]), time_step=float(result.times[1] - result.times[0]),
                  ground=tuple(map(float, 2 * (extent + GROUND_MARGIN))),
                  environment=None if environment is None else str(environment))
    scenario = Scenario(world=world, agents=agents, obstacles=obstacles)
    if environment is not None:
        scenario = _with_environment(scenario, Path(environment))
    return scenario


def floor_of(imported: Imported, environment: Path | None = None):
    """The floor a world draws for `imported`: its walkable area's triangles, or None (the ground)."""
    return geometry.floor(imported.geometry) if imported.geometry is not None and environment is None else None


def _with_environment(scenario: Scenario, path: Path) -> Scenario:
    """The scenario with the world file `path` loaded as its environment (its shapes drawn, never
    obstacles the people avoid: they walked already)."""
    import dataclasses

    from .. import environment

    loaded = environment.load(path, scenario.world.environment_placement, scenario.agents, set(), "free")
    return dataclasses.replace(scenario, loaded_environment=loaded[0], source=path)
