"""Crowds at density, measured as the field measures them: from the CSV `vrmlgen simulate` writes,
specific flow through a door in persons/(m·s), arrivals, travel times, overlaps and walls.

The scenes are drawn here, apart from the benchmark's (benchmarks/crowd_scenes.py): other seeds,
rooms and corridors, so that what the benchmark tuned is checked on scenes it never saw.
"""

from __future__ import annotations

import csv
import functools
import math
import tempfile
from pathlib import Path

import numpy as np
import pytest
import tomli_w
from hypothesis import given, settings
from hypothesis import strategies as st

from vrmlgen import simulate
from vrmlgen.scenario.load import from_dict

from .support import run_cli

EXPERIMENTS = (1.3, 2.0)  # the band the issue asks for, round the experiments' 1.6-1.9 persons/(m·s)


def walls_round(*boxes):
    """Walls 0.2 m thick round the union of axis-aligned rectangles (x0, x1, z0, z1) that meet edge
    to edge: each rectangle's sides, less where another rectangle continues it (the openings)."""
    walls = []
    for b, (x0, x1, z0, z1) in enumerate(boxes):
        for side, (a, c, fixed, axis, out) in enumerate([(z0, z1, x0, "x", -1), (z0, z1, x1, "x", 1), (x0, x1, z0, "z", -1), (x0, x1, z1, "z", 1)]):
            cuts = [(o[2], o[3]) if axis == "x" else (o[0], o[1]) for o in boxes if o is not boxes[b]
                    and (o[0 if out == 1 else 1] if axis == "x" else o[2 if out == 1 else 3]) == fixed]
            pieces = [(a, c)]
            for lo, hi in cuts:
                pieces = [q for p0, p1 in pieces for q in ((p0, min(p1, lo)), (max(p0, hi), p1)) if q[1] - q[0] > 1e-9]
            for p0, p1 in pieces:
                line = fixed + out * 0.1
                start, end = ((line, p0), (line, p1)) if axis == "x" else ((p0, line), (p1, line))
                walls.append({"type": "wall", "name": f"W{len(walls):02d}", "start": [start[0], 0, start[1]], "end": [end[0], 0, end[1]], "thickness": 0.2})
    return walls


def scatter(rng, n, x, z, spacing):
    points = []
    while len(points) < n:
        p = (rng.uniform(*x), rng.uniform(*z))
        if all(math.dist(p, q) >= spacing for q in points):
            points.append(p)
    return points


def people(points, goal, radius=0.2, speed=None, name="P"):
    rng = np.random.default_rng(7)
    return [{"name": f"{name}{k:03d}", "start": [x, 0, z], "goal": list(goal), "radius": radius, "sensor_radius": 1.0,
             "max_speed": float(speed if speed is not None else np.clip(rng.normal(1.34, 0.26), 0.8, 1.8))} for k, (x, z) in enumerate(points)]


def simulated_csv(tmp_path, data):
    """Run `vrmlgen simulate` on the scenario and read its CSV: times (T,), names, positions (T, N, 3)."""
    path = tmp_path / "crowd.toml"
    path.write_text(tomli_w.dumps(data))
    done = run_cli("simulate", path, "--out", tmp_path / "out", "--quiet")
    assert done.returncode == 0, done.stderr
    with open(tmp_path / "out" / "crowd.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    names = list(dict.fromkeys(r["name"] for r in rows))
    times = np.array(sorted({float(r["t"]) for r in rows}))
    xyz = np.array([[float(r["x"]), float(r["y"]), float(r["z"])] for r in rows]).reshape(len(times), len(names), 3)
    return times, names, xyz


def smallest_gap(xyz, radius):
    """The least surface gap between two bodies over the run (negative: overlap); `radius` one for
    all or one each."""
    radius = np.broadcast_to(np.asarray(radius, float), xyz.shape[1:2])
    d = np.linalg.norm(xyz[:, :, None, [0, 2]] - xyz[:, None, :, [0, 2]], axis=-1) - (radius[:, None] + radius[None, :])
    n = xyz.shape[1]
    d[:, np.arange(n), np.arange(n)] = np.inf
    return float(d.min())


def door_scene(width, seed, repulsion=None):
    """100 people in a 7 m x 9 m room (x -7..0, z -4.5..4.5) leave by a door `width` wide in its
    east wall into a hall (x 0.2..16, z -8..8); their goal lies 14 m past the door; `repulsion`
    is (agent_repulsion, obstacle_repulsion) or the defaults."""
    room, door, hall = (-7.0, 0.0, -4.5, 4.5), (0.0, 0.2, -width / 2, width / 2), (0.2, 16.0, -8.0, 8.0)
    starts = scatter(np.random.default_rng(seed), 100, (-6.7, -0.4), (-4.2, 4.2), 0.45)
    field = {} if repulsion is None else {"agent_repulsion": repulsion[0], "obstacle_repulsion": repulsion[1]}
    return {"world": {"duration": 100.0, "time_step": 0.05}, "field": field,
            "agents": people(starts, (14.0, 0.0, 0.0)), "obstacles": walls_round(room, door, hall)}


def door_flow(times, xyz, width, line=0.1):
    crossed = np.array([times[np.argmax(track > line)] if (track > line).any() else np.nan for track in xyz[:, :, 0].T])
    t = np.sort(crossed[~np.isnan(crossed)])
    lo, hi = len(t) // 10, len(t) - len(t) // 10 - 1
    return t, (hi - lo) / (t[hi] - t[lo]) / width


@functools.cache
def door_run(width, seed, repulsion=None):
    """The door scene simulated by `vrmlgen simulate`, read from its CSV (each run once per test process)."""
    with tempfile.TemporaryDirectory() as folder:
        times, _, xyz = simulated_csv(Path(folder), door_scene(width, seed, repulsion))
    return times, xyz


# width, seed, (agent, obstacle) repulsion: the defaults; a door just two bodies wide, both repulsions
# at their strongest (two side by side in it held each other there); posts that barely repel
DOORS = [(1.0, 11, None), (2.0, 12, None), (0.8, 13, (15.0, 15.0)), (1.2, 14, (10.0, 1.0))]


@pytest.mark.parametrize("width, seed, repulsion", DOORS)
def test_a_hundred_people_leave_by_a_door_at_the_experiments_flow(width, seed, repulsion):
    times, xyz = door_run(width, seed, repulsion)
    crossed, flow = door_flow(times, xyz, width)
    assert len(crossed) == 100  # everyone out
    assert EXPERIMENTS[0] <= flow <= EXPERIMENTS[1]
    assert np.diff(crossed).max() < 2.0  # the door never empty for 2 s while people wait: no jam, no arch that holds
    assert smallest_gap(xyz, 0.2) > -1e-6  # no overlap
    # nobody inside the room's walls: x within the room or through the door, |z| within the room
    inside_room = xyz[..., 0] < 0.0
    assert (np.abs(xyz[..., 2][inside_room]) <= 4.5 - 0.2 + 1e-6).all() and (xyz[..., 0] >= -7.0 + 0.2 - 1e-6).all()
    in_door = (xyz[..., 0] > -0.2) & (xyz[..., 0] < 0.4)  # level with the door posts (x 0..0.2), give or take a radius
    x, z = xyz[..., 0][in_door], np.abs(xyz[..., 2][in_door])
    post = np.hypot(np.clip(x, 0.0, 0.2) - x, np.maximum(width / 2 - z, 0.0))  # to the nearer post (x 0..0.2, |z| >= width / 2)
    assert post.min() >= 0.2 - 1e-6  # no body into a post


def test_a_wider_door_lets_more_people_through():
    flows = {width: door_flow(*door_run(width, seed, repulsion), width)[1] for width, seed, repulsion in DOORS[:2]}  # the runs above
    assert flows[2.0] * 2.0 >= flows[1.0] * 1.0  # persons per second


def test_everyone_goes_round_a_corner():
    # RiMEA test 6 mirrored: 20 people in the first 6 m of a 2 m corridor (x 0..12, z 0..2) that turns right (+z)
    starts = scatter(np.random.default_rng(5), 20, (0.3, 5.7), (0.3, 1.7), 0.45)
    data = {"world": {"duration": 60.0}, "agents": people(starts, (11.0, 0.0, 11.0)),
            "obstacles": walls_round((0.0, 10.0, 0.0, 2.0), (10.0, 12.0, 0.0, 2.0), (10.0, 12.0, 2.0, 12.0))}
    result = simulate(from_dict(data))
    assert all(m.reached for m in result.metrics)
    assert max(m.arrival_time for m in result.metrics) < 40.0


@pytest.mark.parametrize("radii", [(0.3, 0.3), (0.25, 0.4), (0.2, 0.6)])
def test_two_people_meeting_head_on_pass_in_a_corridor_two_tenths_wider_than_both(radii):
    width = 2 * sum(radii) + 0.2
    data = {"world": {"duration": 40.0}, "obstacles": walls_round((-1.0, 13.0, 0.0, width)),
            "agents": [{"name": "East", "start": [0.0, 0, width / 2], "goal": [12.0, 0, width / 2], "radius": radii[0], "sensor_radius": 1.0, "max_speed": 1.3},
                       {"name": "West", "start": [12.0, 0, width / 2], "goal": [0.0, 0, width / 2], "radius": radii[1], "sensor_radius": 1.0, "max_speed": 1.1}]}
    result = simulate(from_dict(data))
    assert all(m.reached for m in result.metrics), [m.status for m in result.metrics]
    assert max(m.arrival_time for m in result.metrics) < 20.0


def test_people_of_mixed_sizes_and_a_wheelchair_get_through_a_corridor():
    # ten people (radius 0.2-0.45 m and a 0.6 m wheelchair at 0.8 m/s), five from each end of a
    # 2.4 m x 20 m corridor between two halls, each bound for its own point in the far hall
    radii = [0.2, 0.3, 0.45, 0.25, 0.6, 0.22, 0.35, 0.28, 0.4, 0.2]
    width = 2.4
    agents = []
    for k, r in enumerate(radii):
        east = k < 5
        x = 1.0 + 1.5 * (k % 5) if east else 19.0 - 1.5 * (k % 5)
        goal = (27.0 if east else -7.0, 0, -2.8 + 2.0 * (k % 5))
        agents.append({"name": f"M{k}", "start": [x, 0, 0.6 + 0.3 * (k % 5)], "goal": list(goal), "radius": r, "sensor_radius": 1.0,
                       "max_speed": 0.8 if r == 0.6 else 1.2 + 0.05 * k})
    halls = (-12.0, 0.0, -4.0, 4.0 + width), (20.0, 32.0, -4.0, 4.0 + width)
    data = {"world": {"duration": 90.0}, "agents": agents, "obstacles": walls_round(halls[0], (0.0, 20.0, 0.0, width), halls[1])}
    result = simulate(from_dict(data))
    assert all(m.reached for m in result.metrics), [m.status for m in result.metrics]
    assert smallest_gap(result.positions, radii) > -1e-6


def counterflow(share):
    """40 people walk east along a 3 m x 24 m corridor; a counterflow of a `share` of everyone walks west."""
    rng = np.random.default_rng(31)
    west = int(round(40 * share / (1 - share)))
    east_starts = scatter(rng, 40, (0.3, 7.7), (0.3, 2.7), 0.45)
    west_starts = scatter(rng, west, (16.3, 23.7), (0.3, 2.7), 0.45) if west else []
    agents = people(east_starts, (30.0, 0.0, 1.5), name="E") + people(west_starts, (-6.0, 0.0, 1.5), name="W")
    return {"world": {"duration": 120.0}, "agents": agents, "obstacles": walls_round((-8.0, 32.0, 0.0, 3.0))}


def lane_order(positions, east, lane=0.4, reach=3.0):
    """Rex and Löwen's lane order: over the people in the corridor (x 0..24) with others in their
    lane (within `lane` across, `reach` along), the mean of ((same - opposite) / all)² of their
    directions (`east`, per person), every 10th frame with both directions in the corridor."""
    values = []
    for p in positions[::10]:
        inside = np.flatnonzero((p[:, 0] > 0) & (p[:, 0] < 24))
        if len(set(east[inside])) < 2:
            continue
        x, z, g = p[inside, 0], p[inside, 2], east[inside]
        near = (np.abs(z[:, None] - z[None, :]) < lane) & (np.abs(x[:, None] - x[None, :]) < reach)
        np.fill_diagonal(near, False)
        same, total = (near & (g[:, None] == g[None, :])).sum(1), near.sum(1)
        values += list(((2 * same - total)[total > 0] / total[total > 0]) ** 2)
    return float(np.mean(values))


def test_counterflow_everyone_arrives_lanes_form_and_travel_time_grows_with_the_share():
    travel = {}
    for share in (0.0, 0.3, 0.5):
        result = simulate(from_dict(counterflow(share)))
        assert all(m.reached for m in result.metrics)
        travel[share] = np.mean([m.arrival_time for m in result.metrics if m.name.startswith("E")])
        assert smallest_gap(result.positions, 0.2) > -1e-6
        if share:
            east = np.array([m.name.startswith("E") for m in result.metrics])
            mixed = lane_order(result.positions, np.random.default_rng(0).permutation(east))  # the same places, no lanes
            assert lane_order(result.positions, east) > max(0.75, mixed + 0.3)
    assert travel[0.0] < travel[0.3] < travel[0.5]


STILL, LONGEST, NEAR = 0.05, 10.0, 0.3  # m, s, m


def frozen_agents(result, scenario) -> list[str]:
    """Agents that stood still (moved less than 5 cm) for more than 10 s before they arrived, with
    their way open: nobody within 0.3 m of their body moved either (a queue behind someone who
    moves is no freeze). Agents waiting for their start time are left out."""
    times, p = result.times, result.positions[..., [0, 2]]
    window = int(round(LONGEST / (times[1] - times[0])))
    if len(times) <= window:
        return []
    radius = np.array([a.radius for a in scenario.agents])
    start = np.array([a.start_time for a in scenario.agents])
    arrival = np.array([np.inf if m.arrival_time is None else m.arrival_time for m in result.metrics])
    moved = np.linalg.norm(p[window:] - p[:-window], axis=-1)  # (T - window, N)
    stuck = []
    for k in range(p.shape[1]):
        for f in np.flatnonzero((moved[:, k] < STILL) & (times[:-window] >= start[k]) & (times[:-window] + LONGEST < arrival[k])):
            near = np.linalg.norm(p[f] - p[f, k], axis=1) - radius - radius[k] < NEAR
            near[k] = False
            if not (moved[f, near] >= STILL).any():
                stuck.append(result.agent_names[k])
                break
    return stuck


@pytest.mark.parametrize("name", ["corridor", "doorway", "evacuation", "u_trap", "city_blocks", "town", "paper_fig10", "avoidance_road"])
def test_no_example_has_an_agent_frozen_with_its_way_open(name):
    import vrmlgen

    scenario = vrmlgen.load_scenario(vrmlgen.example(name))
    result = simulate(scenario)
    assert frozen_agents(result, scenario) == []
    assert all(m.reached for m in result.metrics), [(m.name, m.status) for m in result.metrics if not m.reached]


def test_the_freeze_finder_finds_an_agent_held_against_a_wall():
    # the pure field's local minimum: navigation off, a wall straight across the way
    data = {"world": {"duration": 30.0}, "field": {"navigation": False, "tangential": 0.0},
            "agents": [{"name": "Stuck", "start": [0, 0, 0], "goal": [8, 0, 0], "radius": 0.3}],
            "obstacles": [{"type": "wall", "name": "Across", "start": [3, 0, -6], "end": [3, 0, 6]}]}
    scenario = from_dict(data)
    assert frozen_agents(simulate(scenario), scenario) == ["Stuck"]


@settings(max_examples=6, deadline=None, derandomize=True)
@given(n=st.integers(8, 30), seed=st.integers(0, 10**6), walls=st.booleans())
def test_no_random_crowd_has_an_agent_frozen_with_its_way_open(n, seed, walls):
    # n people with starts and goals of their own scattered over a 12 m x 12 m square (goals at
    # least two bodies apart, so that every goal can be stood on), among four pillars or none
    rng = np.random.default_rng(seed)
    starts, goals = scatter(rng, n, (-6, 6), (-6, 6), 0.7), scatter(rng, n, (-6, 6), (-6, 6), 1.0)
    pillars = [{"type": "box", "name": f"B{k}", "center": [x, 1, z], "size": [1.2, 2, 1.2]} for k, (x, z) in enumerate([(-3, -3), (3, -3), (-3, 3), (3, 3)])]
    if walls:
        keep = [k for k in range(n) if all(max(abs(p[0] - c[0]), abs(p[1] - c[1])) > 1.3 for p in (starts[k], goals[k]) for c in ((-3, -3), (3, -3), (-3, 3), (3, 3)))]
        starts, goals = [starts[k] for k in keep], [goals[k] for k in keep]
    agents = [{"name": f"R{k:02d}", "start": [s[0], 0, s[1]], "goal": [g[0], 0, g[1]], "radius": 0.3, "sensor_radius": 1.0, "max_speed": 1.3}
              for k, (s, g) in enumerate(zip(starts, goals))]
    scenario = from_dict({"world": {"duration": 60.0}, "agents": agents, "obstacles": pillars if walls else []})
    result = simulate(scenario)
    assert frozen_agents(result, scenario) == []
    assert all(m.reached for m in result.metrics), [(m.name, m.status) for m in result.metrics if not m.reached]
