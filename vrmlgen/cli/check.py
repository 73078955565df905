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
    for name in unreachable:
        print(f"{args.scenario}: warning: no way leads agent '{name}' to its goal (enclosed, or behind a gap narrower than its body)", file=sys.stderr)
    return 0
