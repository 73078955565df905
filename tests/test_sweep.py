"""`vrmlgen sweep`: `--set` parsing, paths into the raw data, the grid, its table and its errors."""

import csv
import io
import json

import numpy as np
import pytest

from vrmlgen import sweep
from vrmlgen.errors import ScenarioError

from .support import run_cli

# A walks along x past a sphere whose surface is 1.2 - 0.5 = 0.7 m from its line; with k = 0 the
# path is straight and the smallest gap is 0.7 - 0.5 (A's radius) = 0.2 m
SCENE = """[world]
duration = 14
[field]
obstacle_repulsion = 0
[[agents]]
name = "A"
start = [0, 0, 0]
goal = [10, 0, 0]
[[agents]]
name = "B"
start = [0, 0, -4]
goal = [2, 0, -4]
[[obstacles]]
type = "sphere"
name = "Rock"
center = [5, 0, 1.2]
radius = 0.5
[[obstacles]]
type = "box"
name = "Crate"
center = [5, 0, 6]
size = [1, 1, 1]
"""


@pytest.fixture
def scene(write):
    return write(SCENE, "scene.toml")


@pytest.mark.parametrize("text, values", [
    ("5,10,15", [5, 10, 15]),
    ("0.5, 1e3, -2", [0.5, 1000.0, -2]),
    ("true,false", [True, False]),
    ("baked,live", ["baked", "live"]),
    ('"a,b", c', ["a,b", "c"]),
    ("[1, 0, 0],[0, 0, 1]", [[1, 0, 0], [0, 0, 1]]),
    ("'#ff0000', #00ff00", ["#ff0000", "#00ff00"]),
])
def test_values_parse_like_toml(text, values):
    assert sweep.parse_setting(f"obstacles.*.repulsion={text}").values == tuple(values)


@pytest.mark.parametrize("text", ["obstacles.*.repulsion", "=5", "obstacles..repulsion=5", "*.0=5", "field.jitter="])
def test_malformed_settings_name_the_argument(text):
    with pytest.raises(ScenarioError, match=r"^--set .*: expected PATH=VALUE\[,VALUE\.\.\.\]"):
        sweep.parse_setting(text)


def test_assign_walks_tables_indices_names_and_stars():
    data = {"agents": [{"name": "A"}, {"name": "B"}], "obstacles": [{"name": "R", "repulsion": 1}, {"name": "S"}]}
    sweep.assign(data, "obstacles.*.repulsion", 5)
    sweep.assign(data, "agents.1.radius", 0.3)
    sweep.assign(data, "agents.A.color", [1, 0, 0])
    sweep.assign(data, "field.jitter", 0.1)  # a table the file leaves out is created
    assert data == {"agents": [{"name": "A", "color": [1, 0, 0]}, {"name": "B", "radius": 0.3}],
                    "obstacles": [{"name": "R", "repulsion": 5}, {"name": "S", "repulsion": 5}], "field": {"jitter": 0.1}}


@pytest.mark.parametrize("path, message", [
    ("agents.2.radius", "expected an index below 2: 'agents' has 2 items"),
    ("agents.C.radius", "no item named 'C' in 'agents' (names: A, B)"),
    ("world.duration.x", "cannot go into 'world.duration': it holds int 9, not a table or list"),
    ("obstacles.*.repulsion", "matches nothing: 'obstacles.*' selects no item"),
])
def test_assign_errors_name_the_path(path, message):
    data = {"world": {"duration": 9}, "agents": [{"name": "A"}, {"name": "B"}], "obstacles": []}
    with pytest.raises(ScenarioError) as error:
        sweep.assign(data, path, 1)
    assert (error.value.field, error.value.reason) == (path, message)


def test_the_grid_is_the_cartesian_product_named_after_its_values(scene):
    settings = [sweep.parse_setting("obstacles.*.repulsion=0,10,20"), sweep.parse_setting("agents.A.max_speed=1,2")]
    variants = sweep.variants(scene, settings)
    assert [v.name for v in variants] == [f"scene-repulsion={k},max_speed={s}" for k in (0, 10, 20) for s in (1, 2)]
    for variant, (k, speed) in zip(variants, [(k, s) for k in (0, 10, 20) for s in (1, 2)]):
        assert variant.scenario.name == variant.name
        assert [o.repulsion for o in variant.scenario.obstacles] == [k, k]
        assert [a.max_speed for a in variant.scenario.agents] == [speed, 1.0]
        assert dict(variant.assignments) == {"obstacles.*.repulsion": k, "agents.A.max_speed": speed}
    same_key = sweep.variants(scene, [sweep.parse_setting("agents.A.radius=0.4"), sweep.parse_setting("agents.B.radius=0.3")])
    assert same_key[0].name == "scene-agents.A.radius=0.4,agents.B.radius=0.3"


def test_sweep_runs_the_grid_and_tables_every_agent(scene, tmp_path):
    out = tmp_path / "out"
    result = run_cli("sweep", scene, "--set", "obstacles.Rock.repulsion=0,10", "--out", out, "--format", "x3d")
    assert result.returncode == 0, result.stderr
    with open(out / "sweep.csv", newline="") as handle:
        rows = list(csv.DictReader(handle))
    assert [(r["variant"], r["obstacles.Rock.repulsion"], r["agent"]) for r in rows] == [
        ("scene-repulsion=0", "0", "A"), ("scene-repulsion=0", "0", "B"), ("scene-repulsion=10", "10", "A"), ("scene-repulsion=10", "10", "B")]
    gaps = {r["variant"]: float(r["min_clearance_obstacles"]) for r in rows if r["agent"] == "A"}
    assert gaps["scene-repulsion=0"] == pytest.approx(0.2, abs=1e-6)  # by hand, see SCENE
    assert gaps["scene-repulsion=10"] > 1.0  # the field keeps A away
    for row in rows:  # the table agrees with each variant's saved result, read with numpy alone
        stem = row["variant"].replace("=", "_")
        with np.load(out / f"{stem}.npz") as data:
            positions = data["positions"][:, ["A", "B"].index(row["agent"])]
            metrics = {m["name"]: m for m in json.loads(data["meta"].item())["metrics"]}
        assert float(row["path_length"]) == pytest.approx(np.linalg.norm(np.diff(positions, axis=0), axis=1).sum(), abs=1e-5)
        assert row["reached"] == str(metrics[row["agent"]]["reached"])
    markdown = (out / "sweep.md").read_text().splitlines()
    assert markdown[0].startswith("| variant | `obstacles.Rock.repulsion` | agent | reached |") and "\\|V\\| m" in markdown[0]
    assert markdown[2].split(" | ")[:4] == ["| scene-repulsion=0", "0", "A", "yes"]
    assert (out / "sweep.md").read_text() in result.stdout

    more = run_cli("sweep", scene, "--set", "obstacles.Rock.repulsion=0,10,20", "--out", out, "--format", "x3d")
    assert more.stdout.splitlines()[4] == "3 scenarios: 1 ok, 2 skipped, 0 failed"  # only the new value runs


@pytest.mark.parametrize("setting, message", [
    ("obstacles.*.repulsoin=5", "scene.toml: obstacles[0].repulsoin: unknown key 'repulsoin' (did you mean 'repulsion'?) (in variant scene-repulsoin=5)"),
    ("obstacles.*.repulsion=5,-1", "scene.toml: obstacles[0].repulsion: expected a number at least 0 m/s, got -1.0 (in variant scene-repulsion=-1)"),
    ("agents.9.radius=1", "scene.toml: --set agents.9.radius: expected an index below 2: 'agents' has 2 items"),
    ("agents.A.radius=big", "scene.toml: agents[0].radius: expected a number, got str 'big' (in variant scene-radius=big)"),
])
def test_bad_settings_exit_2_with_one_line_and_no_output(scene, tmp_path, setting, message):
    out = tmp_path / "out"
    result = run_cli("sweep", scene, "--set", setting, "--out", out)
    assert result.returncode == 2 and result.stdout == ""
    assert result.stderr.startswith("vrmlgen: error: ") and result.stderr.rstrip().endswith(message) and result.stderr.count("\n") == 1
    assert not out.exists()


def test_without_field_turns_every_repulsion_off(scene):
    data = sweep.without_field({"agents": [], "obstacles": [{"name": "R"}, {"name": "S", "repulsive": True}]}, scene)
    assert data == {"agents": [], "obstacles": [{"name": "R", "repulsive": False}, {"name": "S", "repulsive": False}],
                    "field": {"agents_repel": False}}
    assert sweep.without_field({"agents": []}, scene) == {"agents": [], "field": {"agents_repel": False}}


def test_table_formats(scene):
    settings = [sweep.Setting("field.jitter", (0.5,))]
    entries = [{"name": "v", "status": "ok", "set": {"field.jitter": 0.5},
                "metrics": [{"agent": "A", "reached": False, "arrival_time": None, "V_norm": 1.23456, "path_length": 2.0,
                             "min_clearance_obstacles": None, "min_clearance_agents": 0.5}]},
               {"name": "w", "status": "failed", "set": {"field.jitter": 0.5}, "error": "boom"}]
    rows = sweep.table(entries, settings)
    assert list(csv.reader(io.StringIO(sweep.to_csv(rows, settings)))) == [
        ["variant", "field.jitter", "agent", "reached", "arrival_time", "V_norm", "path_length", "min_clearance_obstacles", "min_clearance_agents"],
        ["v", "0.5", "A", "False", "", "1.23456", "2.0", "", "0.5"]]
    assert sweep.to_markdown(rows, settings, entries[1:]).splitlines()[2:] == ["| v | 0.5 | A | no | - | 1.235 | 2.000 | - | 0.500 |", "", "Failed: w: boom"]
