"""`simulate`: step a scenario to its end, then derive detection states, events and metrics."""

from __future__ import annotations

import numpy as np

from ..scenario.model import Scenario
from . import analysis
from .engine import Simulation
from .result import SimResult


def simulate(scenario: Scenario, search=None, progress=None) -> SimResult:
    """Precompute every agent's trajectory with the repulsive field, and what its sensor detected;
    `progress(done, total)`, if given, hears of every step."""
    sim = Simulation(scenario, search)
    steps = max(1, int(round(scenario.world.duration / scenario.world.time_step)))
    positions = np.empty((steps + 1, sim.n, 3))
    headings = np.empty((steps + 1, sim.n))
    arrived = np.empty((steps + 1, sim.n), bool)
    positions[0], headings[0], arrived[0] = sim.positions, sim.headings, sim.at_goal
    for k in range(1, steps + 1):
        sim.step()
        positions[k], headings[k], arrived[k] = sim.positions, sim.headings, sim.at_goal
        if progress is not None:
            progress(k, steps)
    times = np.round(np.arange(steps + 1) * scenario.world.time_step, 9)
    # who left is in the world up to the frame of its step out (its position held there after it), who
    # was released from the frame of its step in (one still waiting at the end: the last frame)
    timed = sim.exits.any or sim.enter_step.any() or sim.waiting.any()
    frames = np.column_stack([np.where(sim.waiting, steps, sim.enter_step), np.where(sim.gone, sim.exit_step, steps)]) if timed else None
    present = None if frames is None else SimResult.present_in(frames, len(times))
    if frames is not None:  # who left counts as within its goal region from its exit frame on
        arrived |= np.arange(len(times))[:, None] >= np.where(sim.gone, sim.exit_step, len(times))

    obstacles = sim.obstacles
    track = obstacles.track(times)  # the moving obstacles' centres (T, M_dynamic, 3)
    names = tuple(a.name for a in scenario.agents)
    found = analysis.Detections(times, positions, track, obstacles, sim.radius, sim.sensor, scenario.field.contact_tolerance, present)
    found.log.add(*analysis.pushed(times, positions, sim.max_speed, obstacles, track), "pushed")
    no_way = np.zeros(sim.n, bool) if sim.navigation is None else sim.navigation.unreachable
    metrics = analysis.agent_metrics(times, positions, positions[0], sim.goals, sim.radius, sim.sensor, arrived, names, obstacles.names,
                                     found.obstacle_gaps, found.agent_gap, no_way, _exits_taken(sim), sim.waiting, _stage_now(sim))
    return SimResult(
        name=scenario.name, times=times, positions=positions, headings=headings, agent_names=names,
        obstacle_names=tuple(obstacles.names),
        dynamic_names=tuple(name for name, dyn in zip(obstacles.names, obstacles.dynamic) if dyn),
        obstacle_positions=track, spd_detect=found.spd, ssd_detect=found.ssd,
        events=found.log.events(times, names, obstacles.names, obstacles.methods),  # the last made: no collection walks them meanwhile
        metrics=metrics, frames=frames, stages=() if sim.journeys is None else tuple(sim.journeys.summary()),
    )


def _exits_taken(sim) -> list[str | None] | None:
    """The exit each agent left by (None: it did not leave), or None without exits."""
    if not sim.exits.any:
        return None
    return [sim.exits.names[sim.exits.of[a]] if sim.gone[a] else None for a in range(sim.n)]


def _stage_now(sim) -> list[str | None] | None:
    """The stage each agent is at when the run ends (None: its journey is done, or it had none), or None without journeys."""
    if sim.journeys is None:
        return None
    stage = sim.journeys.current()
    return [None if s < 0 or sim.gone[a] else sim.journeys.names[s] for a, s in enumerate(stage)]
