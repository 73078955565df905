"""Ways of one's own (vrmlgen.sim.ways): the A* search against an independent Dijkstra, the pulled
way's sight lines, and people with goals of their own walking round buildings without a field."""

import math

import numpy as np
import pytest
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import dijkstra

from vrmlgen.scenario import from_dict
from vrmlgen.sim import Simulation, navigation, ways


def search(cost, start, goal, greed):
    size = cost.size
    return ways.cheapest(cost, start, goal, np.zeros(size), np.zeros(size, np.int64), np.zeros(size, np.int64), 1, greed)


def way_cost(cost, way):
    """The cost of a way as the search counts it: each step's length times the mean of its two cells."""
    cols = cost.shape[1]
    r, c = way // cols, way % cols
    length = np.hypot(np.diff(r), np.diff(c))
    flat = cost.ravel()
    return float((length * (flat[way[1:]] + flat[way[:-1]]) / 2).sum())


def graph(cost):
    """The 8-connected grid graph the search walks (no diagonal past a blocked cell), for scipy's Dijkstra."""
    rows, cols = cost.shape
    ok = np.isfinite(cost)
    i, j, w = [], [], []
    for r in range(rows):
        for c in range(cols):
            for dr, dc in ((0, 1), (1, 0), (1, 1), (1, -1)):
                nr, nc = r + dr, c + dc
                if not (0 <= nr < rows and 0 <= nc < cols and ok[r, c] and ok[nr, nc]):
                    continue
                if dr and dc and not (ok[r, nc] and ok[nr, c]):
                    continue
                i.append(r * cols + c)
                j.append(nr * cols + nc)
                w.append(math.hypot(dr, dc) * (cost[r, c] + cost[nr, nc]) / 2)
    return coo_matrix((w, (i, j)), shape=(rows * cols,) * 2).tocsr()


@pytest.mark.parametrize("seed", range(4))
def test_the_search_finds_the_cheapest_way_and_the_greedy_one_within_its_weight(seed):
    rng = np.random.default_rng(seed)
    cost = rng.uniform(1.0, 3.0, (30, 40))
    cost[rng.random(cost.shape) < 0.25] = np.inf
    free = np.flatnonzero(np.isfinite(cost.ravel()))
    start, goal = rng.choice(free, 2, replace=False)
    best = dijkstra(graph(cost), directed=False, indices=start)[goal]
    exact, greedy = search(cost, start, goal, 1.0), search(cost, start, goal, ways.GREED)
    if not np.isfinite(best):
        assert len(exact) == len(greedy) == 0
        return
    assert (exact[0], exact[-1]) == (start, goal) and (greedy[0], greedy[-1]) == (start, goal)
    assert way_cost(cost, exact) == pytest.approx(best, rel=1e-9)
    assert best - 1e-9 <= way_cost(cost, greedy) <= ways.GREED * best + 1e-9


def test_no_way_into_a_walled_cell_nor_past_a_blocked_corner():
    cost = np.ones((5, 5))
    cost[1:4, 1:4] = np.inf
    cost[2, 2] = 1.0  # walled in
    assert len(search(cost, 0, 12, 1.0)) == 0
    diagonal = np.ones((2, 2))
    diagonal[0, 1] = diagonal[1, 0] = np.inf  # the only way from corner to corner is between two blocked cells
    assert len(search(diagonal, 0, 3, 1.0)) == 0


def test_a_way_round_a_corner_pulls_taut_to_the_corner_and_the_goal():
    # an L-shaped corridor, three cells wide: along row 1 to column 18, then down column 18
    clearance = np.zeros((20, 20))
    clearance[0:3, 0:20] = 1.0
    clearance[0:20, 17:20] = 1.0
    cost = np.where(clearance > 0, 1.0, np.inf)
    way = search(cost, 1 * 20 + 0, 19 * 20 + 18, 1.0)
    kept = way[ways.pulled(way, clearance, 1.0, 0.0)]
    assert kept[-1] == way[-1] and len(kept) == 2  # one corner, then the goal
    corner = divmod(int(kept[0]), 20)
    assert 0 <= corner[0] <= 2 and 17 <= corner[1] <= 19
    points = [(1, 0), corner, (19, 18)]
    for (r0, c0), (r1, c1) in zip(points, points[1:]):
        assert ways.in_sight(clearance, r0, c0, r1, c1, 1.0, 0.0)
    assert not ways.in_sight(clearance, 1, 0, 19, 18, 1.0, 0.0)


def city(goals_of_their_own: bool, n=12, sizes=(0.3, 0.3)):
    """Four buildings 6 m square with 6 m streets; n people from the west street to spots of the
    east one (each its own, or all one)."""
    rng = np.random.default_rng(3)
    z = np.linspace(-8.0, 8.0, n)
    starts = np.column_stack([np.full(n, -10.5), np.zeros(n), z])
    goals = np.column_stack([np.full(n, 10.5), np.zeros(n), z[::-1] if goals_of_their_own else np.zeros(n)])
    agents = [{"name": f"p{k}", "start": s.tolist(), "goal": g.tolist(), "radius": float(r), "sensor_radius": 1.0, "max_speed": 1.3,
               **({} if goals_of_their_own else {"goal_radius": 2.5})}
              for k, (s, g, r) in enumerate(zip(starts, goals, rng.uniform(*sizes, n)))]
    buildings = [{"name": f"b{k}", "type": "box", "center": [x, 2.0, zc], "size": [6.0, 4.0, 6.0]}
                 for k, (x, zc) in enumerate([(-6, -6), (-6, 6), (6, -6), (6, 6)])]
    # a wall along x = 0 with a gap only in the middle street: only those near it walk straight
    walls = [{"name": "w0", "type": "box", "center": [0.0, 1.0, -8.0], "size": [0.4, 2.0, 14.0]},
             {"name": "w1", "type": "box", "center": [0.0, 1.0, 8.0], "size": [0.4, 2.0, 14.0]}]
    return from_dict({"world": {"name": "city", "duration": 60.0, "time_step": 0.1, "ground": [40.0, 40.0]},
                      "agents": agents, "obstacles": buildings + walls})


def inside_a_wall(sim) -> float:
    """The deepest any body reaches into a static obstacle (0 if none)."""
    d = sim.obstacles.clearance(sim.positions, np.ones(len(sim.obstacles), bool), 10.0)
    return float(np.maximum(sim.radius - d, 0.0).max())


def test_people_with_goals_of_their_own_walk_round_the_buildings_on_ways_not_fields():
    sim = Simulation(city(goals_of_their_own=True))
    nav = sim.navigation
    assert nav.routed.sum() >= 8 and nav._on_way[nav.routed].all() and not nav._fields.fields  # a way each, no march
    deepest = 0.0
    while sim.t < 60.0 and not sim.arrived.all():
        sim.step()
        deepest = max(deepest, inside_a_wall(sim))
    assert sim.arrived.all()
    assert deepest == 0.0
    # straight through the gap at z = 0 and on: about 21 m at 1.3 m/s for the nearest, 29 m for the farthest
    assert sim.t < 29.0 / 1.3 * 1.5


def test_a_crowd_of_drawn_sizes_to_one_goal_shares_a_field_per_size_class():
    sim = Simulation(city(goals_of_their_own=False, n=navigation.FIELD_SHARE + 4, sizes=(0.2, 0.25)))
    nav = sim.navigation
    assert nav.routed.sum() >= navigation.FIELD_SHARE and not nav._on_way.any()
    classes = len(np.unique(np.ceil(sim.radius / navigation.SIZE_CLASS - 1e-9)))
    assert len(nav._fields.fields) == classes <= 3
