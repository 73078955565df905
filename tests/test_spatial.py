"""The spatial index behind the engine against brute force over random scenes (hypothesis).

1. `ObstacleSet.within` finds exactly the (point, obstacle) pairs that measuring every pair finds:
   spheres, turned boxes, cylinders, long walls, planes, moving obstacles away from their start.
2. `NearObstacles` (a Verlet list) gives at every step of a random walk the pairs found afresh.
3. Navigation's measured-again-only-when-needed ways decide as measuring every step would.
4. The analysis' events and sensor states are those of every (frame, agent, obstacle) measured.
"""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from vrmlgen.scenario.load import from_dict
from vrmlgen.sim import simulate
from vrmlgen.sim.navigation import _clearances
from vrmlgen.sim.neighbors import NearObstacles
from vrmlgen.sim.obstacles import ObstacleSet

from .support import EXAMPLES

PROPERTY = settings(max_examples=25, deadline=None, derandomize=True)
AGENT = [50.0, 0.0, 50.0]  # the scenes' one agent, clear of every obstacle


def num(lo, hi):
    return st.floats(lo, hi).map(lambda v: round(v, 3))


def vec(lo=-10.0, hi=10.0, y=(0.0, 2.0)):
    return st.tuples(num(lo, hi), num(*y), num(lo, hi)).map(list)


@st.composite
def obstacle(draw, k: int) -> dict:
    kind = draw(st.sampled_from(["sphere", "box", "cylinder", "wall", "plane"]))
    base = {"name": f"O{k}", "type": kind}
    if kind == "sphere":
        base |= {"center": draw(vec()), "radius": draw(num(0.1, 3))}
    elif kind == "box":
        base |= {"center": draw(vec()), "size": draw(st.tuples(num(0.1, 6), num(0.1, 4), num(0.1, 6)).map(list)), "yaw": draw(num(-180, 180))}
    elif kind == "cylinder":
        base |= {"center": draw(vec()), "radius": draw(num(0.1, 2)), "height": draw(num(0.2, 4))}
    elif kind == "wall":  # up to 60 m long: its bounding sphere would cover the whole scene
        base |= {"start": draw(vec(-30, 30, (0, 0))), "end": draw(vec(-30, 30, (0, 0))), "thickness": draw(num(0.1, 0.5))}
        if base["start"] == base["end"]:
            base["end"][0] += 1.0
    else:
        normal = draw(st.tuples(num(-1, 1), num(-1, 1), num(-1, 1)).filter(lambda n: sum(v * v for v in n) > 0.1))
        unit = np.array(normal) / np.linalg.norm(normal)
        unit = unit if np.subtract(AGENT, draw(vec())) @ unit >= 0 else -unit
        point = np.array(draw(vec()))
        point -= unit * max(0.0, 5.0 - (np.subtract(AGENT, point) @ unit))  # the lone agent on the free side, 5 m off
        base |= {"normal": unit.round(6).tolist(), "point": point.round(3).tolist()}
    if kind != "plane" and draw(st.booleans()):
        base["motion"] = {"waypoints": [draw(vec())], "speed": draw(num(0.5, 3))}
    return base


@st.composite
def obstacle_sets(draw) -> ObstacleSet:
    count = draw(st.integers(1, 12))
    data = {"world": {"duration": 1}, "agents": [{"name": "A", "start": AGENT, "goal": [AGENT[0] + 1, 0, AGENT[2]]}],
            "obstacles": [draw(obstacle(k)) for k in range(count)]}
    return ObstacleSet(from_dict(data).obstacles, 10.0)


def brute_force(obstacles, points, centers, reach):
    """Every (point, obstacle) pair measured: those with d <= reach, sorted by (point, obstacle)."""
    rows, which = np.divmod(np.arange(len(points) * len(obstacles)), len(obstacles))
    d, n = obstacles.pair_surface(points[rows], which, centers)
    keep = d <= reach[rows]
    return rows[keep], which[keep], d[keep], n[keep]


def assert_same_pairs(found, expected):
    assert found[0].tolist() == expected[0].tolist() and found[1].tolist() == expected[1].tolist()
    assert np.array_equal(found[2], expected[2]) and np.array_equal(found[3], expected[3])


@PROPERTY
@given(obstacle_sets(), st.integers(0, 2**31), st.integers(0, 300))
def test_within_finds_every_pair_within_reach(obstacles, seed, count):
    rng = np.random.default_rng(seed)
    points = rng.uniform(-15, 15, (count, 3)) * (1, 0.2, 1)
    reach = rng.uniform(0, 4, count)
    centers = obstacles.centers(rng.uniform(0, 10))  # moving ones away from where they started
    assert_same_pairs(obstacles.within(points, centers, reach), brute_force(obstacles, points, centers, reach))


@PROPERTY
@given(obstacle_sets(), st.integers(0, 2**31))
def test_the_verlet_list_gives_the_pairs_found_afresh(obstacles, seed):
    rng = np.random.default_rng(seed)
    points = rng.uniform(-15, 15, (80, 3)) * (1, 0.2, 1)
    reach = rng.uniform(0.3, 2.5, len(points))
    near = NearObstacles(obstacles, reach, skin=1.0)
    for step in range(40):
        points = points + rng.normal(0, 0.15, points.shape) * (1, 0.1, 1)  # some steps outrun the skin in a few moves
        centers = obstacles.centers(0.1 * step)
        assert_same_pairs(near.pairs(points, centers), brute_force(obstacles, points, centers, reach))


@PROPERTY
@given(obstacle_sets(), st.integers(0, 2**31))
def test_ways_measured_again_only_when_needed_decide_as_measuring_every_step(obstacles, seed):
    scenario_free = ~obstacles.dynamic
    rng = np.random.default_rng(seed)
    n = 30
    starts = rng.uniform(-12, 12, (n, 3)) * (1, 0, 1)
    goals = rng.uniform(-12, 12, (n, 3)) * (1, 0, 1)
    radius, sensor = rng.uniform(0.2, 0.6, n), rng.uniform(1.0, 3.0, n)

    from vrmlgen.sim.navigation import Navigation

    def surface(points, limit):
        return obstacles.clearance(points, scenario_free, limit)

    ahead = sensor + radius
    for window in (ahead, None):  # the way ahead of an agent near a wall; a routed agent's whole way
        navigation = Navigation(surface, None, starts, goals, radius, sensor, np.ones(n, bool))
        positions = starts.copy()
        for _ in range(30):
            positions = positions + rng.normal(0, 0.12, positions.shape) * (1, 0, 1)
            blocked, _ = navigation._way(np.arange(n), positions, window)
            ends = goals.copy()
            if window is not None:  # the first `ahead` metres
                way = goals - positions
                ends = positions + way * np.minimum(1.0, window / np.maximum(np.linalg.norm(way, axis=1), 1e-12))[:, None]
            nearest, _, _ = _clearances(surface, positions, ends, radius, 10.0)
            assert blocked.tolist() == (nearest < radius).tolist()


def test_events_and_states_are_those_of_every_pair_measured():
    from vrmlgen import load_scenario

    scenario = load_scenario(EXAMPLES / "avoidance_road.toml")  # moving obstacles and boxes
    result = simulate(scenario)
    obstacles = ObstacleSet(scenario.obstacles, 10.0)
    radius = np.array([a.radius for a in scenario.agents])
    sensor = np.array([a.sensor_radius for a in scenario.agents])
    tol = scenario.field.contact_tolerance
    moving = iter(range(len(result.dynamic_names)))
    d = np.empty((len(result.times), len(radius), len(obstacles)))
    for m, o in enumerate(scenario.obstacles):
        shift = result.obstacle_positions[:, next(moving)] - obstacles.start[m] if o.motion else np.zeros((len(result.times), 3))
        for a in range(len(radius)):
            d[:, a, m] = obstacles.surface_of(m, result.positions[:, a] - shift)
    expected = set()
    for state, on in (("detect", d <= sensor[None, :, None]), ("contact", d <= radius[None, :, None] + tol)):
        before = np.concatenate([np.zeros_like(on[:1]), on[:-1]])
        for suffix, change in (("start", on & ~before), ("end", ~on & before)):
            for f, a, m in zip(*np.nonzero(change)):
                expected.add((float(result.times[f]), scenario.agents[a].name, scenario.obstacles[m].name, f"{state}_{suffix}"))
    names = {o.name for o in scenario.obstacles}
    found = {(e.time, e.agent, e.other, e.kind) for e in result.events if e.other in names and e.kind != "pushed"}
    assert found == expected and len(found) > 4
    spd = np.array([o.METHOD == "SPD" for o in scenario.obstacles])
    sensed = d <= sensor[None, :, None]
    assert np.array_equal(result.spd_detect, (sensed & spd).any(axis=2))
    assert ((sensed & ~spd).any(axis=2) <= result.ssd_detect).all()  # SSD also counts the agents sensed
