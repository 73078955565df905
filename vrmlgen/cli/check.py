"""`vrmlgen check`: validate a scenario file without simulating."""

from __future__ import annotations

import sys
from ..scenario.examples import locate
from .output import say, stage


def add_command(commands) -> None:
    check = commands.add_parser("check", help="validate a scenario file without simulating")
    check.add_argument("scenario", type=locate, help="a scenario file (.toml, .json, .yaml) or a bundled example's name")
    check.set_defaults(run=run)


def run(args) -> int:
    from ..scenario import load_scenario
    from ..sim.navigation import unreachable_agents

    with stage(args, "load"):
        scenario = load_scenario(args.scenario)
    stages = f", {len(scenario.stages)} stage{'s' if len(scenario.stages) != 1 else ''}" if scenario.stages else ""
    say(args, f"{args.scenario}: ok: '{scenario.name}', {len(scenario.agents)} agents, {len(scenario.obstacles)} obstacles{stages}")
    for line in stage_lines(scenario):
        say(args, f"{args.scenario}: {line}")
    with stage(args, "ways to the goals"):
        unreachable = unreachable_agents(scenario)
    for who in _by_group(scenario, unreachable):
        print(f"{args.scenario}: warning: no way leads {who} to {'its' if who.startswith('agent') else 'their'} goal "
              "(enclosed, or behind a gap narrower than the body)", file=sys.stderr)
    close = crowded_goals(scenario)
    for a, b, d in close[:MAX_CLOSE]:
        print(f"{args.scenario}: warning: the goals of agents '{a}' and '{b}' are {d:.3g} m apart, too close for both "
              "bodies to stand on them (within their goal regions): one of them will not arrive", file=sys.stderr)
    if len(close) > MAX_CLOSE:
        print(f"{args.scenario}: warning: and {len(close) - MAX_CLOSE} more pairs of goals as close", file=sys.stderr)
    return 0


MAX_CLOSE = 5  # pairs of too close goals named; the rest counted


def crowded_goals(scenario) -> list[tuple[str, str, float]]:
    """(name, name, distance) of the agents whose goal points differ but lie too close for both
    bodies to stand within their goal regions (a shared point is a gathering, and an exit is left)."""
    import numpy as np
    from scipy.spatial import cKDTree

    agents = [a for a in scenario.agents if a.exit is None and a.goal is not None]
    if len(agents) < 2:
        return []
    goals = np.array([a.goal for a in agents], float)
    radius = np.array([a.radius for a in agents], float)
    slack = np.array([a.goal_radius or scenario.field.arrival_tolerance for a in agents], float)
    pairs = cKDTree(goals).query_pairs(2 * float(radius.max()), output_type="ndarray")
    d = np.linalg.norm(goals[pairs[:, 0]] - goals[pairs[:, 1]], axis=1)
    i, j = pairs.T
    close = (d > 0) & (d + slack[i] + slack[j] < radius[i] + radius[j])
    return sorted((agents[p].name, agents[q].name, float(e)) for p, q, e in zip(i[close], j[close], d[close]))


def _by_group(scenario, names) -> list[str]:
    """The agents named, a group's or a source's people in one phrase ("7 of group 'North' ('North-0001', ...)")."""
    agents = {a.name: a for a in scenario.agents}
    lone, crowds = [], {}
    for name in names:
        agent = agents[name]
        if agent.group is not None:
            crowds.setdefault(f"group '{scenario.groups[agent.group].name}'", []).append(name)
        elif agent.source is not None:
            crowds.setdefault(f"source '{scenario.sources[agent.source].name}'", []).append(name)
        else:
            lone.append(f"agent '{name}'")
    return lone + [f"{len(people)} of {crowd} ('{people[0]}'{', ...' if len(people) > 1 else ''})" for crowd, people in crowds.items()]


def stage_lines(scenario) -> list[str]:
    """A line per stage of the journeys: what it is, its rule, and whose journeys go through it."""
    from ..scenario.stages import DISTANCE, SPOT_RADII, kind, spots
    from ..sim.obstacles import ObstacleSet

    obstacles = ObstacleSet(scenario.obstacles, scenario.field.obstacle_repulsion)
    lines = []
    for stage in scenario.stages:
        users = [a for a in scenario.agents if stage.name in a.journey]
        what = kind(stage)
        if what == "waypoint":
            text = f"a waypoint at ({stage.point[0]:g}, {stage.point[1]:g}), passed within {DISTANCE if stage.distance is None else stage.distance:g} m"
        elif what == "area":
            text = "an area, passed on stepping into it"
        else:
            count = len(spots(stage, max(a.radius for a in users), users[0].start[1], obstacles, scenario.field.contact_tolerance)) if users else 0
            rule = (f"until {stage.until:g} s" if stage.until is not None else f"for {stage.wait:g} s each" if stage.wait is not None else
                    f"{stage.batch or 1} every {stage.every:g} s from {stage.every if stage.first is None else stage.first:g} s")
            text = f"a waiting area of {count} spots ({SPOT_RADII} radii apart), released {rule}"
        who = ", ".join(_by_group(scenario, [a.name for a in users])) or "nobody"
        lines.append(f"stage '{stage.name}': {text}; on the journeys of {who}")
    return lines
