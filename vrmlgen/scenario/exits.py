"""`[[exits]]`: the door lines and areas people leave the world by, and the goals of those sent there.

An agent, a group or a source gives `exit = "Name"` instead of a `goal`; its goal becomes the exit's
point: the middle of a door line, the centroid of an area (or the area's point nearest to it, for a
concave area whose centroid lies outside). One point per exit keeps one navigation field per exit
(fields are shared per goal point), and the middle of a door is where routes through it keep
farthest from its posts. `exit = ["A", "B"]` leaves the choice among them to the simulation
(`sim.choice`); the goal is the first one's point until then.
"""

from __future__ import annotations

import dataclasses
import difflib

import numpy as np

from ..errors import ScenarioError
from .groups import ground_shape
from .model import MIN_LENGTH, Exit, Scenario

FLOW = 1.3  # persons/s per metre of an exit's width: its default capacity (the specific flow through a door)


def shape(exit_: Exit, where: str):
    """The exit as a shapely geometry on the ground (x, z): a line or a polygon."""
    from shapely.geometry import LineString

    if (exit_.segment is None) == (exit_.area is None):
        raise ScenarioError(f"exit '{exit_.name}': expected either a segment or an area", field=f"{where}.segment")
    if exit_.area is not None:
        return ground_shape(exit_.area, f"{where}.area")
    line = LineString(exit_.segment)
    if line.length < MIN_LENGTH:
        raise ScenarioError(f"exit '{exit_.name}': expected two ends at least {MIN_LENGTH:g} m apart, got {[list(p) for p in exit_.segment]}", field=f"{where}.segment")
    return line


def point(geometry) -> tuple[float, float]:
    """Where people head for: the middle of a line, the centroid of an area (or its nearest point of the area)."""
    from shapely.ops import nearest_points

    middle = geometry.interpolate(0.5, normalized=True) if geometry.geom_type == "LineString" else geometry.centroid
    if not geometry.buffer(1e-9).contains(middle):
        middle = nearest_points(geometry, middle)[0]
    return float(middle.x), float(middle.y)


def capacity(exit_: Exit, geometry) -> float:
    """People out by the exit per second: its `capacity`, or FLOW per metre of its width (a line's
    length, an area's smallest enclosing rectangle's shorter side)."""
    if exit_.capacity is not None:
        return exit_.capacity
    if geometry.geom_type == "LineString":
        return FLOW * geometry.length
    corners = np.asarray(geometry.minimum_rotated_rectangle.exterior.coords)
    return FLOW * float(np.linalg.norm(np.diff(corners[:3], axis=0), axis=1).min())


def names(exit_) -> tuple[str, ...]:
    """The exits an agent's `exit` names: one, or the list it chooses among."""
    return (exit_,) if isinstance(exit_, str) else tuple(exit_)


def resolve(scenario: Scenario) -> Scenario:
    """The scenario with every agent, group and source that names an exit given the exit's point as its goal
    (at its own height); ScenarioError for an unknown exit, a goal besides one, or neither."""
    from ..sim.obstacles import ObstacleSet

    points: dict[str, tuple[float, float]] = {}
    for k, exit_ in enumerate(scenario.exits):
        if exit_.name in points:
            raise ScenarioError(f"expected a unique name, '{exit_.name}' is also an earlier exit", field=f"exits[{k}].name")
        points[exit_.name] = point(shape(exit_, f"exits[{k}]"))
    _apart(scenario)
    obstacles = ObstacleSet(scenario.obstacles if points else (), scenario.field.obstacle_repulsion)  # only exits are checked against them
    agents = tuple(_aimed(a, f"agents[{k}]", a.start[1], a.radius, points, obstacles) for k, a in enumerate(scenario.agents))
    groups = tuple(_aimed(g, f"groups[{k}]", g.y, g.radius.high, points, obstacles) for k, g in enumerate(scenario.groups))
    sources = tuple(_aimed(s, f"sources[{k}]", s.y, s.radius.high, points, obstacles) for k, s in enumerate(scenario.sources))
    return dataclasses.replace(scenario, agents=agents, groups=groups, sources=sources)


def _apart(scenario: Scenario) -> None:
    """ScenarioError for a group's or a source's area that overlaps an exit its people leave by (they would leave as they appear)."""
    import shapely

    if not scenario.exits:
        return
    shapes = [(e.name, shape(e, f"exits[{k}]")) for k, e in enumerate(scenario.exits)]
    for kind, entries in (("group", scenario.groups), ("source", scenario.sources)):
        for k, crowd in enumerate(entries):
            where = f"{kind}s[{k}].area"
            area = ground_shape(crowd.area, where)
            mine = () if crowd.exit is None else names(crowd.exit)
            for name, geometry in shapes:
                if name in mine and shapely.intersects(area, geometry) and not shapely.touches(area, geometry):
                    raise ScenarioError(f"{kind} '{crowd.name}': its area overlaps exit '{name}' (its people would leave as they appear)", field=where)


def _aimed(who, where: str, y: float, radius: float, points: dict, obstacles):
    """`who` (an agent, a group or a source) with the goal of its (first) exit, every exit it names checked."""
    if who.exit is None:
        if getattr(who, "exit_shares", None) is not None:
            raise ScenarioError("expected exit_shares with a list of exits to share the people out among, got no exit", field=f"{where}.exit_shares")
        if who.goal is None:
            raise ScenarioError("expected a goal or an exit", field=f"{where}.goal")
        return who
    chosen = names(who.exit)
    if not chosen:
        raise ScenarioError("expected an exit's name or a list of one or more", field=f"{where}.exit")
    for k, name in enumerate(chosen):
        if name not in points:
            hint = difflib.get_close_matches(name, list(points), n=1)
            known = f" (did you mean '{hint[0]}'?)" if hint else f"; exits: {', '.join(points)}" if points else "; the scenario has no [[exits]]"
            raise ScenarioError(f"no exit named '{name}'{known}", field=f"{where}.exit")
        if name in chosen[:k]:
            raise ScenarioError(f"expected each exit once, got '{name}' twice", field=f"{where}.exit")
    shares = getattr(who, "exit_shares", None)
    if shares is not None and len(shares) != len(chosen):
        raise ScenarioError(f"expected a share for each of the {len(chosen)} exits of `exit`, got {len(shares)}", field=f"{where}.exit_shares")
    if shares is not None and who.exit_choice != "quickest":
        raise ScenarioError(f"expected either exit_shares or exit_choice = '{who.exit_choice}': shared out, people do not choose", field=f"{where}.exit_choice")
    for key in ("goal", "goal_radius"):
        if getattr(who, key) is not None:
            raise ScenarioError(f"expected either a {key} or an exit (one leaves by an exit, it has no goal region), got both", field=f"{where}.{key}")
    for name in chosen:
        x, z = points[name]
        if len(obstacles):
            _, which, d, _ = obstacles.within(np.array([(x, y, z)]), obstacles.start, radius, ~obstacles.dynamic)
            if (d < radius).any():
                m = int(which[np.argmin(d)])
                raise ScenarioError(f"exit '{name}' lies inside obstacle '{obstacles.names[m]}': its point ({x:g}, {z:g}) is {float(d.min()):.3g} m "
                                    f"from its surface, less than the radius {radius:g} m", field=f"{where}.exit")
    x, z = points[chosen[0]]
    return dataclasses.replace(who, goal=(x, y, z))


def shared_out(scenario: Scenario, people) -> tuple:
    """`people` (agents) with each person of a group or a source that gives `exit_shares` sent to one
    of its exits: in turn by their numbers, each to the exit furthest behind its share so far (of
    shares 3 and 1: A, A, B, A, A, A, B, A, ...), its goal that exit's point."""
    crowds = [("group", scenario.groups), ("source", scenario.sources)]
    if not any(c.exit_shares is not None for _, entries in crowds for c in entries):
        return people
    points = {e.name: point(shape(e, f"exits[{k}]")) for k, e in enumerate(scenario.exits)}
    given = {(kind, k): names(c.exit) for kind, entries in crowds for k, c in enumerate(entries) if c.exit_shares is not None}
    share = {(kind, k): np.array(c.exit_shares, float) / sum(c.exit_shares) for kind, entries in crowds for k, c in enumerate(entries)
             if c.exit_shares is not None}
    sent = {key: np.zeros(len(value)) for key, value in share.items()}
    out = []
    for agent in people:
        key = ("group", agent.group) if agent.group is not None else ("source", agent.source) if agent.source is not None else None
        if key not in given:
            out.append(agent)
            continue
        count = sent[key]
        e = int(np.argmax((count.sum() + 1) * share[key] - count))
        count[e] += 1
        x, z = points[given[key][e]]
        out.append(dataclasses.replace(agent, exit=given[key][e], goal=(x, agent.start[1], z)))
    return tuple(out)
