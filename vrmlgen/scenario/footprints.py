"""Areas given by a node of `world.environment` (`area = { node = "Platform" }`): the convex hull
of the geometry below that node seen from above, once the environment is placed, becomes the
area's polygon, so that groups, sources, exits and stages take it as they take a drawn one."""

from __future__ import annotations

import dataclasses
import warnings
from pathlib import Path

import numpy as np

from ..errors import ScenarioError
from .model import Area, Scenario

KINDS = ("groups", "sources", "exits", "stages")  # the entries that have an `area`
LISTED = 8  # the node names a fault lists at most


def resolve(scenario: Scenario, base: Path) -> Scenario:
    """The scenario with every area given by a node (alone) made that node's footprint."""
    named = [(kind, k, entry) for kind in KINDS for k, entry in enumerate(getattr(scenario, kind))
             if entry.area is not None and entry.area.node is not None and _alone(entry.area)]
    if not named:
        return scenario
    pieces = None
    entries = {kind: list(getattr(scenario, kind)) for kind in KINDS}
    for kind, k, entry in named:
        where, who = f"{kind}[{k}].area.node", f"{kind[:-1]} '{entry.name}'"
        if pieces is None:
            pieces = _pieces(scenario.world, base, who, where)
        entries[kind][k] = dataclasses.replace(entry, area=Area(polygon=footprint(pieces, entry.area.node, scenario.world.environment, who, where)))
    return dataclasses.replace(scenario, **{kind: tuple(entries[kind]) for kind in KINDS})


def _alone(area: Area) -> bool:
    """Whether the node is the area's only shape (else `ground_shape` names the fault)."""
    return all(getattr(area, f.name) is None for f in dataclasses.fields(Area) if f.name != "node")


def _pieces(world, base: Path, who: str, where: str):
    """The environment's pieces as placed (its warnings left to the load that follows)."""
    from .. import environment
    from ..environment import placement

    if not world.environment:
        raise ScenarioError(f"{who}: an area given by a node needs world.environment (the world the node is in)", field=where)
    path = base / world.environment
    if not path.is_file():
        raise ScenarioError(f"environment file not found: {path}", field="world.environment")
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            return environment.parts(path, placement.matrix(world.environment_placement))[0]
    except ScenarioError as error:
        raise ScenarioError(error.reason, file=error.file or str(path), field=error.field) from None


def footprint(pieces, name: str, environment: str, who: str, where: str) -> tuple[tuple[float, float], ...]:
    """The corners of the convex hull on the ground of the pieces below the node `name`."""
    import shapely

    from ..environment.ground import outline

    mine = [p for p in pieces if name in p.within]
    if not mine:
        names = sorted({n for p in pieces for n in p.within})
        known = f"; its named ones: {', '.join(names[:LISTED])}{', ...' if len(names) > LISTED else ''}" if names else "; it names none"
        raise ScenarioError(f"{who}: expected the name of a node with geometry in {environment}, got {name!r}{known}", field=where)
    hull = shapely.MultiPoint(np.vstack([outline(p) for p in mine])).convex_hull
    if hull.geom_type != "Polygon" or hull.area <= 1e-9:
        raise ScenarioError(f"{who}: node {name!r} covers no area on the ground (seen from above it is a line or a point)", field=where)
    return tuple((float(x), float(z)) for x, z in hull.exterior.coords[:-1])
