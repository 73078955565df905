"""The simulator in ordinary worlds: on the ground, through gaps and doors, round concave walls, to
shared goals, with arrival as a state and the speed limit kept. Each scene is built here as plain
scenario data, and each expectation is a number the scene makes plain (heights, widths, speeds)."""

from __future__ import annotations

import math
import os

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from vrmlgen import ScenarioError, simulate
from vrmlgen.scenario.load import from_dict

from .support import run_cli


def wall(name, start, end, height=2.0, thickness=0.2, y=0.0):
    return {"type": "wall", "name": name, "start": [start[0], y, start[1]], "end": [end[0], y, end[1]], "height": height, "thickness": thickness}


def agent(name, start, goal, **keys):
    return {"name": name, "start": list(start), "goal": list(goal), **keys}


def run(agents, obstacles=(), duration=40.0, **field):
    return simulate(from_dict({"world": {"duration": duration}, "field": field, "agents": list(agents), "obstacles": list(obstacles)}))


def wall_contacts(result):
    return [e for e in result.events if e.kind == "contact_start" and e.other not in result.agent_names]


# --- 1. ground-bound by default ------------------------------------------------------------------


def test_agents_keep_their_height_past_a_raised_sphere_and_each_other():
    result = run([agent("A", (-5, 0, 0.2), (5, 0, 0.2)), agent("Child", (5, 0.3, 0), (-5, 0.3, 0), radius=0.3),
                  agent("Adult", (0.2, 0.8, -6), (0.2, 0.8, 6), radius=0.8)],
                 [{"type": "sphere", "name": "Ball", "center": [0, 0.5, 0], "radius": 1.0}])
    assert np.ptp(result.positions[:, :, 1], axis=0).max() == 0.0
    assert [m.status for m in result.metrics] == ["arrived"] * 3


def test_a_kerb_below_the_feet_and_a_deck_above_the_head_do_not_block():
    # body from y = -0.5 to 0.5: the kerb's top is at -0.55, the deck's underside at 0.55
    kerb = {"type": "box", "name": "Kerb", "center": [0, -0.65, 0], "size": [1, 0.2, 10], "repulsive": False}
    deck = {"type": "box", "name": "Deck", "center": [3, 0.75, 0], "size": [1, 0.4, 10], "repulsive": False}
    result = run([agent("A", (-5, 0, 0), (6, 0, 0))], [kerb, deck])
    assert np.abs(result.positions[:, 0, 2]).max() == 0.0  # straight on, nothing in the way
    assert result.metrics[0].reached and not wall_contacts(result)


def test_a_free_agent_flies_and_a_ground_agent_must_keep_its_height():
    result = run([agent("Bird", (0, 0, 0), (4, 3, 0), motion="free")])
    assert result.metrics[0].reached and result.positions[-1, 0, 1] == pytest.approx(3, abs=0.05)
    with pytest.raises(ScenarioError, match=r"agents\[0\]\.goal.*start height"):
        run([agent("Walker", (0, 0, 0), (4, 3, 0))])


# --- 2. any gap the body fits through is passed ----------------------------------------------------


def gap_scene(kind: str, width: float, r: float):
    """Obstacles leaving a gap of `width` across the x axis at z = 0, an agent 5 m before it and its goal 5 m behind."""
    h = width / 2
    if kind == "door":  # a door in a wall: the agent walks from -z to +z
        obstacles = [wall("L", (-10, 0), (-h, 0)), wall("R", (h, 0), (10, 0))]
    elif kind == "pillars":  # two boxes with the gap between their faces
        obstacles = [{"type": "box", "name": "L", "center": [-h - 1, 1, 0], "size": [2, 2, 2]},
                     {"type": "box", "name": "R", "center": [h + 1, 1, 0], "size": [2, 2, 2]}]
    else:  # a corridor 8 m long along z (the walls' inner faces `width` apart)
        t = 0.2
        obstacles = [wall("L", (-h - t / 2, -4), (-h - t / 2, 4), thickness=t), wall("R", (h + t / 2, -4), (h + t / 2, 4), thickness=t)]
    return [agent("A", (0.03, 0, -6), (0.03, 0, 6), radius=r)], obstacles


@pytest.mark.parametrize("k", [2, 10, 20])
@pytest.mark.parametrize("kind", ["door", "pillars", "corridor"])
def test_gaps_of_two_radii_and_10_cm_are_passed(kind, k):
    agents, obstacles = gap_scene(kind, 2 * 0.5 + 0.1, 0.5)
    result = run(agents, obstacles, obstacle_repulsion=k)
    assert result.metrics[0].status == "arrived"
    # a door is passed without touching its posts; walls the way runs alongside (a corridor, the
    # faces of two pillars 2 m deep) steer an agent without centring it, so it may brush them
    assert not wall_contacts(result) if kind == "door" else result.metrics[0].min_clearance["obstacles"]["L"] >= 0.0


@settings(max_examples=int(os.environ.get('VRMLGEN_GAP_EXAMPLES', 12)), deadline=None, derandomize=True)
@given(r=st.floats(0.2, 0.6), extra=st.floats(0.1, 1.0), k=st.floats(0.5, 20), yaw=st.floats(-math.pi, math.pi), offset=st.floats(-2, 2))
def test_every_gap_at_least_two_radii_and_10_cm_wide_is_passed(r, extra, k, yaw, offset):
    """A door of width 2r + extra in a wall turned by `yaw`, the agent starting off its axis."""
    h = r + extra / 2
    c, s = math.cos(yaw), math.sin(yaw)
    along = lambda u, v: (round(u * c - v * s, 4), round(u * s + v * c, 4))  # noqa: E731
    obstacles = [wall("L", along(-12, 0), along(-h, 0)), wall("R", along(h, 0), along(12, 0))]
    result = run([agent("A", (*along(offset, -6)[:1], 0, along(offset, -6)[1]), (*along(0, 6)[:1], 0, along(0, 6)[1]), radius=r)],
                 obstacles, duration=60, obstacle_repulsion=k)
    assert result.metrics[0].status == "arrived" and not wall_contacts(result)


def test_larger_repulsion_still_means_larger_clearance_past_a_pillar():
    clearance = []
    for k in (2, 10, 20):
        result = run([agent("A", (-8, 0, 0.3), (8, 0, 0.3))], [{"type": "cylinder", "name": "P", "center": [0, 0, 0], "radius": 1, "height": 2}],
                     obstacle_repulsion=k)
        clearance.append(result.metrics[0].min_clearance["obstacles"]["P"])
    assert clearance[0] < clearance[1] < clearance[2]


# --- 3. round concave obstacles -------------------------------------------------------------------

U_TRAP = [wall("Back", (-3, 2), (3, 2)), wall("Left", (-3, 2), (-3, -2)), wall("Right", (3, 2), (3, -2))]
ROOM = [wall("N", (-4, 4), (4, 4)), wall("W", (-4, 4), (-4, -4)), wall("E", (4, 4), (4, -4)),
        wall("S1", (-4, -4), (-0.7, -4)), wall("S2", (0.7, -4), (4, -4))]  # the door faces away from the goal


@pytest.mark.parametrize("walls, start, goal", [(U_TRAP, (0, 0, -0.5), (0, 0, 6)), (ROOM, (0, 0, 0), (0, 0, 8))], ids=["u_trap", "doorway"])
def test_the_way_round_a_concave_obstacle_is_found(walls, start, goal):
    routed = run([agent("A", start, goal)], walls, duration=60)
    assert routed.metrics[0].status == "arrived" and not wall_contacts(routed)
    trapped = run([agent("A", start, goal)], walls, duration=60, navigation=False)
    assert trapped.metrics[0].status == "stopped"


def test_the_way_out_of_a_u_round_its_outer_side_is_on_the_grid():
    """Starting deep inside a U whose bottom faces the goal, the way leads out of the opening and round
    an arm's outer face, 0.1 m beyond the walls' extent: the navigation grid reaches past them."""
    u = [wall("B", (-2.5, 3), (2.5, 3)), wall("L", (-2.5, 3), (-2.5, -3)), wall("R", (2.5, 3), (2.5, -3))]
    result = run([agent("A", (0, 0, 1), (0, 0, 8))], u, duration=60)
    assert result.metrics[0].status == "arrived" and not wall_contacts(result)


def test_an_enclosed_goal_is_reported(tmp_path):
    box = [wall("N", (-2, 2), (2, 2)), wall("S", (-2, -2), (2, -2)), wall("W", (-2, -2), (-2, 2)), wall("E", (2, -2), (2, 2))]
    result = run([agent("Out", (0, 0, -6), (0, 0, 0)), agent("Free", (-6, 0, -6), (-6, 0, 6))], box, duration=20)
    assert [(m.status, m.reached) for m in result.metrics] == [("no way", False), ("arrived", True)]
    path = tmp_path / "enclosed.toml"
    walls = "".join(f'[[obstacles]]\ntype = "wall"\nname = "{w["name"]}"\nstart = {w["start"]}\nend = {w["end"]}\n' for w in box)
    path.write_text('[[agents]]\nname = "Out"\nstart = [0, 0, -6]\ngoal = [0, 0, 0]\n' + walls)
    checked = run_cli("check", path)
    assert checked.returncode == 0 and "warning: no way leads agent 'Out' to its goal" in checked.stderr
    quiet = run_cli("check", path, "--quiet")
    assert quiet.returncode == 0 and quiet.stdout == "" and quiet.stderr == checked.stderr


# --- 4. shared goals, 5. arrival as a state --------------------------------------------------------


def ring(n, radius=15.0, **keys):
    return [agent(f"A{k}", (radius * math.cos(2 * math.pi * k / n), 0, radius * math.sin(2 * math.pi * k / n)), (0, 0, 0), **keys) for k in range(n)]


@pytest.mark.parametrize("n, within", [(12, 2.4), (20, 3.0)])
def test_people_sent_to_one_point_gather_round_it_and_all_arrive(n, within):
    result = run(ring(n), duration=60)
    assert [m.status for m in result.metrics] == ["arrived"] * n
    # n bodies of 1 m packed round the goal: a disc of area n·π·0.5² / 0.8 (a loose hexagonal packing)
    assert max(m.final_distance for m in result.metrics) < within
    assert within < math.sqrt(n * 0.25 / 0.8) + 0.5 + 0.1


def test_everyone_who_enters_the_goal_region_has_arrived():
    result = run(ring(12, goal_radius=3.0), duration=60)
    assert all(m.status == "arrived" and m.final_distance <= 3.0 for m in result.metrics)


def test_an_agent_pushed_off_its_goal_walks_back():
    # arrives at t = 4; a sweeper crosses its goal at t = 8-12 and leaves
    sweeper = {"type": "box", "name": "Sweeper", "center": [0, 0.5, -10], "size": [6, 1, 1],
               "motion": {"waypoints": [[0, 0.5, 10], [0, 0.5, 30]], "speed": 2.0, "mode": "once", "start_time": 3.0}}
    result = run([agent("A", (-4, 0, 0), (0, 0, 0))], [sweeper], duration=45)
    m = result.metrics[0]
    assert m.reached and m.status == "arrived" and m.arrival_time > 8.0
    assert max(np.linalg.norm(result.positions[:, 0] - (0, 0, 0), axis=1)) > 0.5  # it was pushed away
    assert any(e.kind == "pushed" and e.other == "Sweeper" for e in result.events)


# --- 6. the speed limit holds ---------------------------------------------------------------------


def steps_over_limit(result, speeds):
    dt = np.diff(result.times)[:, None]
    return np.linalg.norm(np.diff(result.positions, axis=0), axis=2) > np.asarray(speeds)[None] * dt * (1 + 1e-9)


def test_no_agent_outruns_its_max_speed_in_a_crowd():
    agents = [agent(f"A{k}", (3 * math.cos(a), 0, 3 * math.sin(a)), (-3 * math.cos(a), 0, -3 * math.sin(a)), max_speed=1.0 + 0.1 * k)
              for k, a in enumerate(np.linspace(0, 2 * math.pi, 8, endpoint=False))]
    result = run(agents, duration=30)
    assert not steps_over_limit(result, [1.0 + 0.1 * k for k in range(8)]).any()
    assert all(m.reached for m in result.metrics)


# --- 8. starts and ranges -------------------------------------------------------------------------


def test_start_overlap_is_judged_with_the_contact_tolerance():
    tol = 1e-3
    run([agent("A", (0, 0, 0), (0, 0, 5)), agent("B", (1 - tol / 2, 0, 0), (1, 0, 5))], duration=1)  # touching: accepted
    with pytest.raises(ScenarioError, match=r"agents\[1\]\.start.*overlaps agent 'A'"):
        run([agent("A", (0, 0, 0), (0, 0, 5)), agent("B", (1 - 2 * tol, 0, 0), (1, 0, 5))], duration=1)


def test_sensor_below_the_radius_is_refused_as_documented():
    with pytest.raises(ScenarioError, match=r"sensor_radius.*at least the radius"):
        run([agent("A", (0, 0, 0), (0, 0, 5), radius=0.5, sensor_radius=0.4)], duration=1)
