"""SPD, SSD and the repulsive field against values computed by hand."""

import math

import numpy as np
import pytest

from vrmlgen.scenario.model import BoxObstacle, SphereObstacle
from vrmlgen.sim import analysis, detect, fields, kernels
from vrmlgen.sim.obstacles import ObstacleSet


def test_spd_eq3_signed_distance_to_a_plane():
    normal = np.array([0.0, 1.0, 0.0])
    offset = detect.plane_offset(normal, [0, 2, 0])  # eq. 2: D = -P0·n = -2
    assert offset == -2
    d, n = detect.spd_distance([[1, 5, 3], [0, 1.5, 0]], normal, offset)
    assert d.tolist() == [3.0, -0.5]  # eq. 3: n·C + D
    assert n[0].tolist() == [0, 1, 0]
    tilted = np.array([1.0, 1.0, 0.0]) / math.sqrt(2)
    d, _ = detect.spd_distance([[3, 1, 0]], tilted, detect.plane_offset(tilted, [0, 0, 0]))
    assert d[0] == pytest.approx(4 / math.sqrt(2))


def test_pairs_and_tables_are_one_call():
    points = np.array([[3.0, 0, 0], [0, 2, 0], [1, 1, 1]])
    centers, half, yaw = np.array([[0.0, 0, 0], [1, 0, 0]]), np.array([[1.0, 1, 1], [0.5, 0.5, 0.5]]), np.array([0.0, 0.3])
    table, _ = detect.box_distance(points[:, None], centers, half, yaw)  # every point against both boxes
    assert table.shape == (3, 2)
    for m in range(2):
        pairs, _ = detect.box_distance(points, centers[[m] * 3], half[[m] * 3], yaw[[m] * 3])
        assert pairs.tolist() == table[:, m].tolist()
    assert table[:2, 0].tolist() == [2.0, 1.0]  # by hand: the faces x = 1 and y = 1 of the first box


def test_spd_hit_when_distance_at_most_radius():
    assert detect.hit([0.6, 0.5999, 0.6001], 0.6).tolist() == [True, True, False]


def test_box_distance_face_edge_and_inside():
    center, half, yaw = [[0.0, 0.0, 0.0]], [[1.0, 1.0, 1.0]], [0.0]
    d, n = detect.box_distance([[3, 0, 0], [2, 2, 0], [0.5, 0, 0], [0, -0.2, 0]], center, half, yaw)
    assert d == pytest.approx([2.0, math.sqrt(2), -0.5, -0.8])
    assert n[0] == pytest.approx([1, 0, 0])
    assert n[1] == pytest.approx([1 / math.sqrt(2), 1 / math.sqrt(2), 0])
    assert n[2] == pytest.approx([1, 0, 0])


def test_box_yaw_turns_the_long_side():
    # a 4 x 2 x 2 box turned 90 degrees about +Y: +X goes to -Z, so its long side lies along z
    d, n = detect.box_distance([[0, 0, 3], [2, 0, 0]], [[0, 0, 0]], [[2, 1, 1]], [math.pi / 2])
    assert d == pytest.approx([1.0, 1.0])
    assert n[0] == pytest.approx([0, 0, 1])
    assert n[1] == pytest.approx([1, 0, 0])


def test_spd_demo_box_of_table_1():
    # the spd_demo box: centre (2, 0.25, 0), size 1 x 1 x 1.5; its near face is x = 1.5
    d, _ = detect.box_distance([[0.9, 0, 0]], [[2, 0.25, 0]], [[0.5, 0.5, 0.75]], [0.0])
    assert d[0] == pytest.approx(0.6)  # the 0.6 m sensor just touches: Table I, scene 2


def test_cylinder_distance_side_cap_and_rim():
    d, n = detect.cylinder_distance([[3, 0, 0], [0, 3, 0], [2, 2, 0], [0, 0, -0.25]], [[0, 0, 0]], [1.0], [1.0])
    assert d == pytest.approx([2.0, 2.0, math.sqrt(2), -0.75])
    assert n[1] == pytest.approx([0, 1, 0])
    assert n[3] == pytest.approx([0, 0, -1])


def test_sphere_distance_and_normal():
    d, n = detect.sphere_distance([[0, 0, 5]], [[0, 0, 1]], [1.5])
    assert d[0] == pytest.approx(2.5)
    assert n[0] == pytest.approx([0, 0, 1])


# Table V of the paper, recomputed with eq. 5; the paper prints 67, 2 and 4.4
TABLE_V = [((4.79, -0.5, 0.3), (-9.29, -0.5, 0.3), 14.08), ((-1, -0.5, 0.3), (-3, -0.5, 0.3), 2.0),
           ((-1.6, -0.5, -1.8), (-3, -0.5, 0.3), 2.524)]


@pytest.mark.parametrize("agent, obstacle, expected", TABLE_V)
def test_ssd_eq5_table_v(agent, obstacle, expected):
    assert detect.ssd_distance(agent, obstacle) == pytest.approx(expected, abs=5e-4)


def test_ssd_states_of_table_2():
    states = detect.ssd_state([1.7, 1.2 + 0.5, 1.0, 1.7004], 1.2, 0.5, tol=1e-3)
    assert states.tolist() == [detect.Contact.TOUCHING, detect.Contact.TOUCHING, detect.Contact.PENETRATING, detect.Contact.TOUCHING]
    assert detect.ssd_state(2.0, 1.2, 0.5).item() == detect.Contact.APART


def test_eq6_repulsion_magnitude():
    k, reach = 10.0, 2.0
    assert [kernels.repulsion(d, reach, k) for d in (0.5, 2.0, 2.5, 0.0, math.inf)] == [7.5, 0.0, 0.0, 10.0, 0.0]


def test_repulsion_points_away_and_sidesteps_round_the_nearer_side():
    # an agent heading +x with a sphere 1 m ahead and a little to its left (-z is left of +x)
    direction = np.array([[1.0, 0.0, 0.0]])
    d, normal = detect.sphere_distance([[0, 0, 0]], [[1.0, 0, -0.5]], [0.2])
    side = fields.choose_sides(np.zeros(1), d, normal, np.array([2.0]), direction)
    assert side.tolist() == [1.0]  # pass it on the right: it lies to the left
    force = fields.obstacle_field(np.array([0]), d, normal, np.array([2.0]), np.array([10.0]), direction, tangential=1.0, side=side)[0]
    assert force[0] < 0  # pushed back, away from the sphere ...
    assert force[2] > 0  # ... and to the right, away from the sphere's side
    assert force[1] == 0


def test_agents_head_on_both_sidestep_to_their_right():
    pos = np.array([[0.0, 0, 0], [1.5, 0, 0]])
    direction = np.array([[1.0, 0, 0], [-1.0, 0, 0]])
    delta = pos[1:] - pos[:1]
    f = fields.pair_field(delta, np.linalg.norm(delta, axis=1), np.array([0.3, 0.3]), np.array([2.0, 2.0]),
                          np.array([1.0, 1.0]), direction, np.array([0]), np.array([1]), tangential=1.0)
    # the right of +x is +z, the right of -x is -z (right = forward × up)
    assert f[0, 2] > 0 and f[1, 2] < 0
    assert f[0, 0] < 0 and f[1, 0] > 0
    assert f[0] == pytest.approx(-f[1])


def test_the_side_is_kept_while_the_obstacle_is_in_range():
    direction = np.array([[1.0, 0.0, 0.0]])
    d, normal = detect.sphere_distance([[0, 0, 0]], [[1.0, 0, 0.5]], [0.2])  # to the right: pass left
    side = fields.choose_sides(np.zeros(1), d, normal, np.array([2.0]), direction)
    assert side.tolist() == [-1.0]
    d2, normal2 = detect.sphere_distance([[0, 0, 0]], [[1.0, 0, -0.5]], [0.2])  # now to the left
    assert fields.choose_sides(side, d2, normal2, np.array([2.0]), direction).tolist() == [-1.0]
    assert fields.choose_sides(side, d2 + 5, normal2, np.array([2.0]), direction).tolist() == [0.0]  # out of range


def test_the_walls_push_presses_no_agent_into_a_body_beside_it():
    # 0 and 1 side by side 0.45 m apart (a gap of 0.05 m, within half a radius), 2 far off; the
    # walls push 0 ahead (+x) and towards 1 (+z), 1 towards 0 (-z) and back, 2 towards 0 (-z)
    pos = np.array([[0.0, 0, 0], [0.0, 0, 0.45], [0.0, 0, 3.0]])
    radius = np.full(3, 0.2)
    push = np.array([[1.0, 0, 1.0], [-0.5, 0, -0.5], [0.0, 0, -1.0]])
    i, j = np.array([0, 0, 1]), np.array([1, 2, 2])
    delta = pos[j] - pos[i]
    out = fields.apart(push, delta, np.linalg.norm(delta, axis=1), radius, i, j)
    assert out.tolist() == [[1.0, 0, 0.0], [-0.5, 0, 0.0], [0.0, 0, -1.0]]  # the parts towards the neighbour gone; 2 is no neighbour


def test_an_agent_with_a_wall_at_its_side_waits_for_a_body_beside_it_ahead():
    # 1 stands 0.05 m ahead of 0 and 0.41 m to its side: outside 0.8 of the two radii (0.32 m), within
    # 1.05 of them (0.42 m); 1 is nearer its goal, so 0 is the one that would wait
    way = np.array([[1.0, 0, 0], [1.0, 0, 0]])
    velocity = way * 1.0
    delta = np.array([[0.05, 0, 0.41]])
    dist2 = np.einsum("ij,ij->i", delta, delta)
    args = (way, velocity, delta, dist2, np.full(2, 0.2), np.array([0]), np.array([1]), 0.5, np.array([10.0, 5.0]))
    assert fields.headway(*args).tolist() == [math.inf, math.inf]  # staggered: it walks on
    # pinned, it waits: 0.41 m across is clear of the two radii (0.4 m), so the gap is the 0.05 m ahead, closed at 0.05 / 0.5 = 0.1 m/s
    assert fields.headway(*args, pinned=np.array([True, False])) == pytest.approx([0.1, math.inf])


def test_two_bound_for_one_goal_whose_ways_meet_go_one_after_the_other():
    # at a door's mouth: 0 at z = -0.2 heads (0.6, 0, 0.8) to the middle, 1 at z = +0.2 heads (0.6, 0, -0.8);
    # each walks towards the other (0.6·0.6 - 0.8·0.8 = -0.28 < 0); 0 is nearer its goal, so 1 is the one that would wait
    way = np.array([[0.6, 0, 0.8], [0.6, 0, -0.8]])
    delta = np.array([[0.0, 0, 0.4]])  # p_1 - p_0: the two touch
    args = (way, way * 1.0, delta, np.einsum("ij,ij->i", delta, delta), np.full(2, 0.2), np.array([0]), np.array([1]), 0.5, np.array([10.0, 11.0]))
    # bound for two goals (a counterflow), neither waits: they pass each other
    assert fields.headway(*args, goal=np.array([0, 1])).tolist() == [math.inf, math.inf]
    # bound for one: 0 lies 0.32 m along 1's way and 0.24 m across it, inside 0.8 of the two radii
    # (0.32 m), and the gap along the way is 0.32 - sqrt(0.4² - 0.24²) = 0: 1 stands until 0 has gone
    assert fields.headway(*args, goal=np.array([0, 0])) == pytest.approx([math.inf, 0.0], abs=1e-12)


def test_the_nearest_obstacle_of_agents_that_sensed_none():
    # walker: along z = 1, nearest to N (centre z = 3, radius 1) at x = 0, frame 50, between the sampled frames
    # middle: along z = 0, N and S at one distance all the way: the first of them; still: 2.5 m before the box's face x = 39
    obstacles = ObstacleSet([SphereObstacle(name="N", center=(0, 0, 3), radius=1), SphereObstacle(name="S", center=(0, 0, -3), radius=1),
                             BoxObstacle(name="B", center=(40, 0, 0), size=(2, 2, 2))], 1.0)
    x = np.linspace(-10, 10, 101)
    walker, middle = (np.stack([x, np.zeros_like(x), np.full_like(x, z)], axis=-1) for z in (1.0, 0.0))
    still = np.tile((36.5, 0.0, 0.0), (len(x), 1))
    which, gap = analysis.nearest_obstacle(obstacles, np.stack([walker, middle, still], axis=1), np.empty((len(x), 0, 3)), np.array([0.25, 0.25, 0.5]))
    assert which == [0, 0, 2]
    assert gap == pytest.approx([2 - 1 - 0.25, 3 - 1 - 0.25, 2.5 - 0.5], abs=1e-12)


def test_agent_events_of_a_crowd_with_some_present_for_a_while():
    # A walks along z = 0 from x = -4, 0.2 m a frame; B stands at (1, 0, 0.8), present from frame 25; C at (-2, 0, 0.5),
    # present up to frame 5; 67 more far apart (a crowd beyond the all-pairs limit). Detect: distance <= 1.25 m (sensor
    # 1 + radius 0.25): A and B over x in [0.04, 1.96], frames 21-29; A and C over x in [-3.15, -0.85], frames 5-15
    t_count, n = 41, 70
    times = np.round(np.arange(t_count) * 0.1, 9)
    positions = np.zeros((t_count, n, 3))
    positions[:, 0, 0] = -4 + 0.2 * np.arange(t_count)
    positions[:, 1] = (1, 0, 0.8)
    positions[:, 2] = (-2, 0, 0.5)
    positions[:, 3:, 0], positions[:, 3:, 2] = 10.0 * (np.arange(n - 3) % 10), 10.0 + 10.0 * (np.arange(n - 3) // 10)
    present = np.ones((t_count, n), bool)
    present[:25, 1] = present[6:, 2] = False
    found = analysis.Detections(times, positions, np.empty((t_count, 0, 3)), ObstacleSet([], 1.0), np.full(n, 0.25), np.full(n, 1.0), 1e-3, present)
    names = ["A", "B", "C", *(f"P{k}" for k in range(n - 3))]
    events = [(e.time, e.agent, e.other, e.kind) for e in found.log.events(times, names, [], [])]
    assert events == [(0.5, "A", "C", "detect_start"), (0.5, "C", "A", "detect_start"), (0.6, "A", "C", "detect_end"), (0.6, "C", "A", "detect_end"),
                      (2.5, "A", "B", "detect_start"), (2.5, "B", "A", "detect_start"), (3.0, "A", "B", "detect_end"), (3.0, "B", "A", "detect_end")]
    assert found.ssd[:, 0].nonzero()[0].tolist() == [5, 25, 26, 27, 28, 29]
    assert found.agent_gap[:3] == pytest.approx([0.3, 0.3, np.hypot(1.0, 0.5) - 0.5])
