"""`vrmlgen check`: validate a scenario file without simulating."""

from __future__ import annotations

import sys
from pathlib import Path


def add_command(commands) -> None:
    check = commands.add_parser("check", help="validate a scenario file without simulating")
    check.add_argument("scenario", type=Path, help="a scenario file (.toml, .json, .yaml)")
    check.set_defaults(run=run)


def run(args) -> int:
    from ..scenario import load_scenario
    from ..sim.navigation import unreachable_agents

    scenario = load_scenario(args.scenario)
    print(f"{args.scenario}: ok: '{scenario.name}', {len(scenario.agents)} agents, {len(scenario.obstacles)} obstacles")
    for name in unreachable_agents(scenario):
        print(f"{args.scenario}: warning: no way leads agent '{name}' to its goal (enclosed, or behind a gap narrower than its body)", file=sys.stderr)
    return 0
