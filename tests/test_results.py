"""Result files: CSV, NPZ and metrics JSON, deterministic and read back by independent parsers."""

import csv
import json
import zipfile

import numpy as np
import pytest

import vrmlgen
from vrmlgen import SimResult

from .support import EXAMPLES, run_cli

KEYS = ["name", "radius", "start", "goal", "final", "V", "V_norm", "unit", "path_length", "arrival_time", "reached", "min_clearance", "status", "final_distance"]


@pytest.fixture(scope="module")
def outputs(tmp_path_factory):
    out = tmp_path_factory.mktemp("out")
    result = run_cli("simulate", EXAMPLES / "paper_fig10.toml", "--out", out)
    assert result.returncode == 0, result.stderr
    return out, result.stdout


def test_simulate_writes_three_files_and_a_table(outputs):
    out, stdout = outputs
    assert sorted(p.name for p in out.iterdir()) == ["paper_fig10.csv", "paper_fig10.metrics.json", "paper_fig10.npz"]
    lines = stdout.splitlines()
    assert lines[0].split() == ["agent", "reached", "arrival", "s", "|V|", "m", "path", "m", "clearance", "m", "status"]
    assert [line.split()[-1] for line in lines[1:]] == ["arrived"] * 4
    assert [line.split()[:2] for line in lines[1:]] == [["A1", "yes"], ["B1", "yes"], ["C1", "yes"], ["D1", "yes"]]


def test_metrics_json(outputs):
    data = json.loads((outputs[0] / "paper_fig10.metrics.json").read_text())
    agents = data["agents"]
    assert [a["name"] for a in agents] == ["A1", "B1", "C1", "D1"]
    for a in agents:
        assert list(a) == KEYS
        v = np.subtract(a["final"], a["start"])
        assert a["V"] == pytest.approx(v.tolist(), abs=1e-6)
        assert a["V_norm"] == pytest.approx(np.linalg.norm(v), abs=1e-6)
        assert np.linalg.norm(a["unit"]) == pytest.approx(1.0, abs=1e-5)
        assert set(a["min_clearance"]) == {"obstacles", "agents"}


def test_clearances_list_the_obstacles_that_came_within_the_sensor(outputs):
    # every obstacle's distance at every frame, one obstacle at a time against the saved trajectories
    scenario = vrmlgen.load_scenario(EXAMPLES / "paper_fig10.toml")
    result = SimResult.load_npz(outputs[0] / "paper_fig10.npz")
    obstacles = vrmlgen.sim.obstacles.ObstacleSet(scenario.obstacles, 10.0)
    moving = iter(range(len(result.dynamic_names)))
    gaps = np.empty((len(scenario.agents), len(scenario.obstacles)))
    for m, obstacle in enumerate(scenario.obstacles):
        shift = result.obstacle_positions[:, next(moving)] - obstacles.start[m] if obstacle.motion else 0.0
        for k, agent in enumerate(scenario.agents):
            gaps[k, m] = obstacles.surface_of(m, result.positions[:, k] - shift).min() - agent.radius
    names = [o.name for o in scenario.obstacles]
    for k, (agent, metrics) in enumerate(zip(scenario.agents, result.metrics)):
        sensed = {names[m]: gaps[k, m] for m in np.flatnonzero(gaps[k] + agent.radius <= agent.sensor_radius)}
        expected = sensed or {names[gaps[k].argmin()]: gaps[k].min()}  # none sensed: the nearest
        assert metrics.min_clearance["obstacles"] == pytest.approx(expected, abs=1e-6)
    assert [set(m.min_clearance["obstacles"]) for m in result.metrics] == [{"Rock1", "Block1"}, {"Pillar1"}, {"Patrol1"}, {"Patrol1"}]
