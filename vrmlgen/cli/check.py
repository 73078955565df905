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
    say(args, f"{args.scenario}: ok: '{scenario.name}', {len(scenario.agents)} agents, {len(scenario.obstacles)} obstacles")
    with stage(args, "ways to the goals"):
        unreachable = unreachable_agents(scenario)
    for who in _by_group(scenario, unreachable):
        print(f"{args.scenario}: warning: no way leads {who} to {'its' if who.startswith('agent') else 'their'} goal "
              "(enclosed, or behind a gap narrower than the body)", file=sys.stderr)
    return 0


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
