"""Result files: CSV, NPZ and metrics JSON, deterministic and read back by independent parsers."""

import csv
import json
import zipfile

import numpy as np
import pytest

import vrmlgen
from vrmlgen import SimResult

from .support import EXAMPLES, run_cli

KEYS = ["name", "radius", "start", "goal", "final", "V", "V_norm", "unit", "path_length", "arrival_time", "reached", "min_clearance", "status", "final_distance", "exit"]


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


def test_csv_rows_match_the_trajectories(outputs):
    out = outputs[0]
    with open(out / "paper_fig10.csv", newline="") as handle:
        rows = list(csv.DictReader(handle))
    result = SimResult.load_npz(out / "paper_fig10.npz")
    t_count, n = result.positions.shape[:2]
    assert len(rows) == t_count * n
    assert list(rows[0]) == ["t", "name", "x", "y", "z"]
    last = rows[-1]
    assert last["name"] == "D1" and float(last["t"]) == pytest.approx(result.times[-1])
    assert [float(last[k]) for k in "xyz"] == pytest.approx(result.positions[-1, -1], abs=1e-6)
    a1 = np.array([[float(r[k]) for k in "xyz"] for r in rows if r["name"] == "A1"])
    assert np.abs(a1 - result.positions[:, 0]).max() <= 5e-7


def test_npz_round_trip_and_independent_read(outputs):
    out = outputs[0]
    result = vrmlgen.simulate(vrmlgen.load_scenario(EXAMPLES / "paper_fig10.toml"))
    loaded = SimResult.load_npz(out / "paper_fig10.npz")
    assert np.array_equal(loaded.positions, result.positions) and np.array_equal(loaded.headings, result.headings)
    assert loaded.events == result.events and loaded.metrics == result.metrics
    assert loaded.dynamic_names == ("Patrol1",) and loaded.obstacle_positions.shape == (len(result.times), 1, 3)
    with np.load(out / "paper_fig10.npz") as raw:  # plain numpy reads it
        assert raw["positions"].shape == (1201, 4, 3)
    with zipfile.ZipFile(out / "paper_fig10.npz") as archive:
        assert {info.date_time for info in archive.infolist()} == {(1980, 1, 1, 0, 0, 0)}


def test_outputs_are_byte_identical_across_runs(tmp_path, outputs):
    again = tmp_path / "again"
    assert run_cli("simulate", EXAMPLES / "paper_fig10.toml", "--out", again).returncode == 0
    for path in outputs[0].iterdir():
        assert (again / path.name).read_bytes() == path.read_bytes()
    assert not [p for p in again.iterdir() if p.name.startswith(".")]  # no temporary file left


def test_dynamic_obstacle_track_follows_its_waypoints(outputs):
    result = SimResult.load_npz(outputs[0] / "paper_fig10.npz")
    track = result.obstacle_positions[:, 0]
    # Patrol1: from (-7, 0, 4) to (9, 0, 4) and back at 0.8 m/s: at t = 10 s x = 1, at t = 30 s x = 9 - 8 = 1
    times = result.times
    assert track[np.isclose(times, 10.0)][0] == pytest.approx([1, 0, 4])
    assert track[np.isclose(times, 20.0)][0] == pytest.approx([9, 0, 4])
    assert track[np.isclose(times, 30.0)][0] == pytest.approx([1, 0, 4])
