"""Expand `[[sources]]` into agents released over time: each person's release time (a rate from
`start_time` for a count or up to an end time, or a schedule), radius, speed and entry spot drawn,
named `<source>-0001`, `<source>-0002`, ... in the order of release.

A person's `start_time` is its release and its `start` its entry spot: a site of a hexagonal
lattice in the area at the spacing of two of the largest bodies, clear of obstacles, taken in a
seeded random order (the spots are used in turn, so that people released one after another enter
apart). The simulation lets each in once its spot is free (`sim.engine`).
"""

from __future__ import annotations

import math

import numpy as np

from ..errors import ScenarioError
from .groups import Blocked, draw, ground_shape, inside_bounds, sites_in
from .model import DRAWN, Agent, Scenario, Source

MAX_PEOPLE = 1_000_000  # released by one source at most
SHARED = tuple(name for name in Source.__dataclass_fields__ if name in Agent.__dataclass_fields__ and name not in ("name", "start_time", *DRAWN))


def expand(scenario: Scenario) -> tuple[Agent, ...]:
    """Every source's people, source by source in file order."""
    if not scenario.sources:
        return ()
    from ..sim.obstacles import ObstacleSet

    obstacles = ObstacleSet(scenario.obstacles, scenario.field.obstacle_repulsion)
    return tuple(a for k, source in enumerate(scenario.sources) for a in people(source, k, scenario, obstacles))


def people(source: Source, k: int, scenario: Scenario, obstacles) -> list[Agent]:
    """The people `sources[k]` releases, each at its entry spot clear of `obstacles`."""
    where, who = f"sources[{k}]", f"source '{source.name}'"
    rng = np.random.default_rng(source.seed)
    times = release_times(source, where, who, scenario.world.duration)
    area = ground_shape(source.area, f"{where}.area")
    inside_bounds(area, scenario.world.bounds, f"{where}.area", who)
    n = len(times)
    radius, speed = draw(source.radius, rng, n), draw(source.max_speed, rng, n)
    spots = entry_spots(area, float(radius.max()), source.y, Blocked(obstacles, (), source.y, scenario.field.contact_tolerance), rng, f"{where}.area", who)
    chosen = spots[np.arange(n) % len(spots)]
    digits = max(4, len(str(n)))
    defaults = {name: getattr(source, name) for name in SHARED}
    return [Agent(**defaults, name=f"{source.name}-{p + 1:0{digits}d}", start=(float(x), source.y, float(z)), start_time=float(t), radius=float(r),
                  max_speed=float(v), source=k) for p, ((x, z), t, r, v) in enumerate(zip(chosen, times, radius, speed))]


def release_times(source: Source, where: str, who: str, duration: float) -> np.ndarray:
    """When each person is released, in order: at `rate` from `start_time` (`count` of them, or
    those before `end_time`), or as the `schedule` says; all before the run ends."""
    given = [key for key in ("rate", "count", "end_time") if getattr(source, key) is not None]
    if source.schedule is not None:
        if given:
            raise ScenarioError(f"{who}: expected either a schedule or a rate, got both", field=f"{where}.{given[0]}")
        if not source.schedule:
            raise ScenarioError(f"{who}: expected at least one release [time, people] in the schedule", field=f"{where}.schedule")
        for i, (t, count) in enumerate(source.schedule):
            if t < 0 or count < 1:
                raise ScenarioError(f"{who}: expected a time of at least 0 s and at least 1 person, got [{t:g}, {count}]", field=f"{where}.schedule[{i}]")
        times = np.array([t for t, _ in source.schedule])
        counts = np.array([count for _, count in source.schedule])
        field = "schedule"
    else:
        if source.rate is None:
            raise ScenarioError(f"{who}: expected a rate (persons/s) or a schedule", field=f"{where}.rate")
        if (source.count is None) == (source.end_time is None):
            raise ScenarioError(f"{who}: expected either count or end_time with the rate", field=f"{where}.count")
        if source.end_time is not None and source.end_time <= source.start_time:
            raise ScenarioError(f"{who}: expected an end_time after the start_time {source.start_time:g} s, got {source.end_time:g}", field=f"{where}.end_time")
        field = "count" if source.count is not None else "end_time"
        n = source.count if source.count is not None else math.ceil((source.end_time - source.start_time) * source.rate - 1e-9)
        times, counts = None, np.array([n])
    if counts.sum() > MAX_PEOPLE:
        raise ScenarioError(f"{who}: expected at most {MAX_PEOPLE} people, got {int(counts.sum())}", field=f"{where}.{field}")
    if times is None:
        times = source.start_time + np.arange(counts[0]) / source.rate
    else:
        order = np.argsort(times, kind="stable")
        times = np.repeat(times[order], counts[order])
    if times[-1] >= duration:
        raise ScenarioError(f"{who}: expected every release before the run ends (world.duration {duration:g} s), got the last at {times[-1]:g} s",
                            field=f"{where}.{field}")
    return times


def entry_spots(area, reach: float, y: float, blocked: Blocked, rng, where: str, who: str) -> np.ndarray:
    """The spots (S, 2) where bodies of radius up to `reach` enter, in a seeded random order: the
    lattice sites of the area a body apart, clear of obstacles (or, where none falls inside, a
    point of the area a body's radius inside its boundary)."""
    sites = sites_in(area, 2 * (reach + blocked.tol), rng.uniform(0, 1, 2), reach)
    if not len(sites):
        inner = area.buffer(-reach)
        if inner.is_empty:
            raise ScenarioError(f"{who}: expected an area that holds a body of radius {reach:g} m, got a narrower one", field=where)
        point = inner.representative_point()
        sites = np.array([[point.x, point.y]])
    stopped, by = blocked(sites, reach)
    if stopped.all():
        names = blocked.obstacles.names
        raise ScenarioError(f"{who}: the area lies inside obstacle '{names[np.bincount(by[by >= 0]).argmax()]}': no body of radius {reach:g} m "
                            f"enters it clear of obstacles", field=where)
    free = sites[~stopped]
    return free[rng.permutation(len(free))]

