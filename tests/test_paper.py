"""The paper's scenarios and findings, reproduced by the simulator."""

import numpy as np
import pytest

import vrmlgen
from vrmlgen.sim.analysis import displacement

from .support import EXAMPLES

# The paper's start and end positions of A1-D1 and |V| recomputed with eq. 5 (the paper prints
# 60.9063, 68, 26.6 and 27.155: D1's is wrong, sqrt(6.92² + 26.43²) = 27.32)
PAPER_V = {"A1": ((25, 0, -12), (-34.77, 0, -0.29), 60.906), "B1": ((-33, 0, 2), (34.88, 0, -2.08), 68.00),
           "C1": ((-4, 0, -12), (0.05, 0, 14.29), 26.60), "D1": ((7, 0, 12), (0.08, 0, -14.43), 27.32)}


def run(name):
    return vrmlgen.simulate(vrmlgen.load_scenario(EXAMPLES / f"{name}.toml"))


@pytest.fixture(scope="module")
def fig10():
    return run("paper_fig10")


@pytest.mark.parametrize("name", PAPER_V)
def test_displacement_from_the_papers_positions(name):
    start, end, expected = PAPER_V[name]
    v, norm = displacement(start, end)
    assert norm == pytest.approx(expected, abs=5e-3)
    unit = v / norm
    assert np.linalg.norm(unit) == pytest.approx(1.0)
    # the paper claims the unit vector's components add to 1; they do not
    assert abs(unit.sum() - 1.0) > 0.05


def test_a1_unit_vector_components():
    v, norm = displacement(*PAPER_V["A1"][:2])
    assert v.tolist() == pytest.approx([-59.77, 0, 11.71])
    assert (v / norm).tolist() == pytest.approx([-0.98134, 0, 0.19226], abs=1e-5)


def test_fig10_all_agents_reach_their_goals_without_contact(fig10):
    scenario = vrmlgen.load_scenario(EXAMPLES / "paper_fig10.toml")
    assert [m.name for m in fig10.metrics] == ["A1", "B1", "C1", "D1"]
    for m in fig10.metrics:
        start, end, paper_norm = PAPER_V[m.name]
        assert m.reached and m.arrival_time < scenario.world.duration
        assert m.start == list(map(float, start)) and m.goal == list(map(float, end))
        # the agent stops within the arrival tolerance of the paper's end position
        assert m.V_norm == pytest.approx(paper_norm, abs=scenario.field.arrival_tolerance + 5e-3)
        assert m.path_length >= m.V_norm
        assert min(m.min_clearance["obstacles"].values()) > 0.5 and m.min_clearance["agents"] > 0.5
    assert not [e for e in fig10.events if e.kind.startswith("contact")]


def test_fig10_agents_detect_the_obstacles_they_pass(fig10):
    detected = {(e.agent, e.other) for e in fig10.events if e.kind == "detect_start"}
    assert {("A1", "Rock1"), ("A1", "Block1"), ("C1", "Patrol1")} <= detected
    kinds = {e.other: e.method for e in fig10.events}
    assert kinds["Block1"] == "SPD" and kinds["Rock1"] == "SSD"


def test_fig10_detections_match_the_distances(fig10):
    """At every detect_start the sensor (2 m) reaches the object and one frame before it did not."""
    obstacles = vrmlgen.load_scenario(EXAMPLES / "paper_fig10.toml").obstacles
    rock = next(o for o in obstacles if o.name == "Rock1")
    a1 = fig10.positions[:, 0]
    gap = np.linalg.norm(a1 - rock.center, axis=1) - rock.radius  # SSD: |C2 - C1| - r1
    (start,) = [e for e in fig10.events if (e.agent, e.other, e.kind) == ("A1", "Rock1", "detect_start")]
    frame = int(round(start.time / (fig10.times[1] - fig10.times[0])))
    assert gap[frame] <= 2.0 < gap[frame - 1]
    assert (fig10.ssd_detect[gap <= 2.0, 0]).all()


def test_fig12_larger_repulsion_keeps_farther_away_on_a_longer_path():
    results = {k: run(f"repulsive_sweep_{k}") for k in (5, 10, 15)}
    for name in ("A1",):
        a = {k: next(m for m in r.metrics if m.name == name) for k, r in results.items()}
        clearance = [min(a[k].min_clearance["obstacles"].values()) for k in (5, 10, 15)]
        length = [a[k].path_length for k in (5, 10, 15)]
        assert clearance[0] < clearance[1] < clearance[2]
        assert length[0] < length[1] < length[2]
    assert all(m.reached for r in results.values() for m in r.metrics)


def test_fig13_without_field_a1_goes_straight_with_field_it_bends(fig10):
    def deviation(result):
        start, end = (np.array(p, float) for p in PAPER_V["A1"][:2])
        u = (end - start) / np.linalg.norm(end - start)
        rel = result.positions[:, 0] - start
        return np.linalg.norm(rel - np.outer(rel @ u, u), axis=1).max()

    no_field = run("paper_fig10_no_field")
    assert deviation(no_field) < 1e-3
    assert deviation(fig10) > 0.3
    assert next(m for m in no_field.metrics if m.name == "A1").reached


def test_table1_spd_demo_detects_at_the_sensor_range():
    result = run("spd_demo")
    # constant 0.6 m/s from x = -2: the 0.6 m sensor reaches the face x = 1.5 when x = 0.9, at t = 2.9/0.6
    (event,) = result.events
    assert (event.kind, event.other, event.method) == ("detect_start", "Box", "SPD")
    assert event.time == pytest.approx(np.ceil(2.9 / 0.6 / 0.02) * 0.02)
    assert result.spd_detect[:, 0].tolist() == (result.times >= event.time).tolist()
    assert not result.ssd_detect.any()


def test_table2_ssd_demo_detects_at_r1_plus_r2():
    result = run("ssd_demo")
    # from x = -2.45 at 0.8 m/s, SSD detects when |C2 - C1| = 0.5 + 1.2, i.e. x = 0.3, at t = 2.75/0.8
    (event,) = result.events
    assert (event.kind, event.other, event.method) == ("detect_start", "Green", "SSD")
    assert event.time == pytest.approx(np.ceil(2.75 / 0.8 / 0.02) * 0.02)
    assert result.metrics[0].reached and result.ssd_detect[-1, 0]


def test_table3_road_vehicles_pass_buildings_van_and_pedestrian():
    result = run("avoidance_road")
    assert all(m.reached for m in result.metrics)
    assert not [e for e in result.events if e.kind.startswith("contact")]
    assert {e.other for e in result.events} >= {"Van", "Pedestrian"}
    # vehicles face where they go: Car1 drives +x (heading 0), Car2 drives -x (heading ±pi)
    assert abs(result.headings[20, 0]) < 0.2 and abs(abs(result.headings[20, 1]) - np.pi) < 0.2
