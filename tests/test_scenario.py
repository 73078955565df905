"""Scenario files: the three formats, defaults, and a clear error for every kind of fault."""

import json
import math

import pytest
import yaml

import vrmlgen
from vrmlgen import ScenarioError
from vrmlgen.scenario.model import BoxObstacle, WallObstacle

from .support import EXAMPLES, run_cli

BASE = """
[world]
duration = 5

[[agents]]
name = "A1"
start = [5, 0, 0]
goal = [-5, 0, 0]

[[obstacles]]
type = "sphere"
name = "Rock"
center = [0, 0, 3]
radius = 1
"""

DATA = {"world": {"duration": 5}, "agents": [{"name": "A1", "start": [5, 0, 0], "goal": [-5, 0, 0]}],
        "obstacles": [{"type": "sphere", "name": "Rock", "center": [0, 0, 3], "radius": 1}]}


def test_toml_json_and_yaml_give_the_same_scenario(write):
    toml_scn = vrmlgen.load_scenario(write(BASE, "s.toml"))
    json_scn = vrmlgen.load_scenario(write(json.dumps(DATA), "s.json"))
    yaml_scn = vrmlgen.load_scenario(write(yaml.safe_dump(DATA), "s.yaml"))
    assert toml_scn == json_scn == yaml_scn
    assert toml_scn.name == "s"  # the file's stem


def test_defaults_and_units(write):
    scn = vrmlgen.load_scenario(write(BASE + '\n[[obstacles]]\ntype = "box"\nname = "B"\ncenter = [0, 0, -4]\nsize = [1, 1, 1]\nyaw = 90\n'))
    agent = scn.agents[0]
    assert (agent.radius, agent.sensor_radius, agent.max_speed, agent.shape) == (0.5, 2.0, 1.0, "sphere")
    assert scn.world.time_step == 0.05 and scn.field.obstacle_repulsion == 10
    assert scn.obstacles[1].yaw == pytest.approx(math.pi / 2)  # degrees in files, radians inside


def test_hex_colours(write):
    scn = vrmlgen.load_scenario(write(BASE.replace('goal = [-5, 0, 0]', 'goal = [-5, 0, 0]\ncolor = "#ff8000"')))
    assert scn.agents[0].color == pytest.approx((1.0, 128 / 255, 0.0))


def test_wall_is_a_box_over_its_base_line():
    wall = WallObstacle(name="W", start=(0, 0, 0), end=(0, 0, 4), height=2, thickness=0.2)
    box = wall.as_box()
    assert isinstance(box, BoxObstacle)
    assert box.center == pytest.approx((0, 1, 2)) and box.size == pytest.approx((4, 2, 0.2))
    assert box.yaw == pytest.approx(-math.pi / 2)  # +X turned onto +Z


def test_plane_normal_is_normalised(write):
    scn = vrmlgen.load_scenario(write(BASE + '\n[[obstacles]]\ntype = "plane"\nname = "P"\nnormal = [0, 0, 2]\npoint = [0, 0, -8]\n'))
    assert scn.obstacles[1].normal == (0, 0, 1)


FAULTS = [
    ("sensor_raduis = 2", "agents[0].sensor_raduis: unknown key 'sensor_raduis' (did you mean 'sensor_radius'?)"),
    ('radius = "big"', "agents[0].radius: expected a number, got str 'big'"),
    ("radius = -1", "agents[0].radius: expected a number at least 0.001 m, got -1.0"),
    ("max_speed = 0", "agents[0].max_speed: expected a number greater than 0 m/s, got 0.0"),
    ('shape = "sphre"', "agents[0].shape: expected one of 'sphere', 'cylinder', 'mesh', got 'sphre' (did you mean 'sphere'?)"),
    ("color = [1, 2, 0]", "agents[0].color: expected a colour '#rrggbb' or [r, g, b] with components in 0..1, got [1, 2, 0]"),
    ("start_time = true", "agents[0].start_time: expected a number, got bool True"),
    ("sensor_radius = 0.2", "agents[0].sensor_radius: expected a sensor radius of at least the radius 0.5 m, got 0.2"),
]


@pytest.mark.parametrize("line, message", FAULTS)
def test_field_faults_name_file_field_and_expectation(write, line, message):
    path = write(BASE.replace('goal = [-5, 0, 0]', f'goal = [-5, 0, 0]\n{line}'))
    with pytest.raises(ScenarioError) as caught:
        vrmlgen.load_scenario(path)
    assert str(caught.value) == f"{path}: {message}"


@pytest.mark.parametrize("text, message", [
    (BASE.replace('goal = [-5, 0, 0]\n', ''), "agents[0].goal: expected a goal or an exit"),
    (BASE.replace('goal = [-5, 0, 0]', 'goal = [0, 0, 3.2]'), "agents[0].goal: the agent lies inside obstacle 'Rock' (centre -0.8 m from its surface, radius 0.5 m)"),
    (BASE.replace('start = [5, 0, 0]', 'start = [0, 0, 1.7]'), "agents[0].start: the agent overlaps obstacle 'Rock' (centre 0.3 m from its surface, radius 0.5 m)"),
    (BASE + '[[agents]]\nname = "A2"\nstart = [5.8, 0, 0]\ngoal = [0, 0, -5]\n', "agents[1].start: the agent overlaps agent 'A1' at the start (0.8 m apart, radii 0.5 + 0.5 m)"),
    (BASE + '[[agents]]\nname = "Rock"\nstart = [0, 0, -5]\ngoal = [0, 0, -9]\n', "obstacles[0].name: expected a unique name, 'Rock' is also agents[1]"),
    (BASE.replace('type = "sphere"', 'type = "shpere"'), "obstacles[0].type: expected a type among sphere, box, cylinder, wall, plane, mesh, got 'shpere' (did you mean 'sphere'?)"),
    (BASE.replace('duration = 5', 'duration = 5\nbounds = [4, -4, -4, 4]'), "world.bounds: expected xmin < xmax and zmin < zmax, got [4.0, -4.0, -4.0, 4.0]"),
    (BASE.replace('duration = 5', 'duration = 1e6'), "world.duration: expected at most 100000 steps (duration / time_step), got 20000000: shorten the duration or lengthen the time_step"),
    ("[world]\nduration = 5\n", "agents: expected at least one agent (in [[agents]], [[groups]] or [[sources]])"),
    ("agents = []\n", "agents: expected at least one agent (in [[agents]], [[groups]] or [[sources]])"),
    (BASE + '[[obstacles]]\ntype = "sphere"\nname = "R2"\ncenter = [0, 0, -3]\nradius = 1\nmotion = { waypoints = [], speed = 1 }\n', "obstacles[1].motion.waypoints: expected at least one waypoint"),
])
def test_cross_field_faults(write, text, message):
    path = write(text)
    with pytest.raises(ScenarioError) as caught:
        vrmlgen.load_scenario(path)
    assert str(caught.value) == f"{path}: {message}"


def test_syntax_errors_and_unknown_formats(write, tmp_path):
    with pytest.raises(ScenarioError, match=r"s\.toml: not valid TOML: "):
        vrmlgen.load_scenario(write("[world\n", "s.toml"))
    with pytest.raises(ScenarioError, match=r"s\.json: not valid JSON: "):
        vrmlgen.load_scenario(write("{", "s.json"))
    with pytest.raises(ScenarioError, match=r"s\.yaml: expected a YAML table at the top level"):
        vrmlgen.load_scenario(write("- 1\n", "s.yaml"))
    with pytest.raises(ScenarioError, match=r"s\.txt: expected a scenario file ending in \.toml, \.json, \.yaml, \.yml"):
        vrmlgen.load_scenario(write("", "s.txt"))
    with pytest.raises(ScenarioError, match=r"missing\.toml: cannot read: No such file or directory"):
        vrmlgen.load_scenario(tmp_path / "missing.toml")


def test_meshes_load_and_unreadable_meshes_fail(write, tmp_path):
    car = (EXAMPLES / "meshes" / "car.obj").read_text()
    (tmp_path / "car.obj").write_text(car)
    mesh_agent = BASE.replace('goal = [-5, 0, 0]', 'goal = [-5, 0, 0]\nshape = "mesh"\nmesh = "car.obj"\nradius = 1.2')
    scn = vrmlgen.load_scenario(write(mesh_agent))
    mesh = scn.agents[0].loaded_mesh
    assert mesh.faces.shape == (24, 3)
    # the car is a 4 x 1 x 1.8 body with a cabin; its bounding sphere is centred on the origin
    assert abs(mesh.vertices).max(axis=0)[0] <= mesh.radius + 1e-9
    (tmp_path / "bad.obj").write_text("this is not a mesh\n")
    with pytest.raises(ScenarioError, match=r"agents\[0\]\.mesh: mesh .*bad\.obj has no triangles"):
        vrmlgen.load_scenario(write(mesh_agent.replace("car.obj", "bad.obj")))
    with pytest.raises(ScenarioError, match=r"agents\[0\]\.mesh: mesh file not found: .*nothere\.obj"):
        vrmlgen.load_scenario(write(mesh_agent.replace("car.obj", "nothere.obj")))


def test_cli_check_ok_and_fault(write, tmp_path):
    ok = run_cli("check", EXAMPLES / "paper_fig10.toml")
    assert ok.returncode == 0 and "ok: 'paper_fig10', 4 agents, 5 obstacles" in ok.stdout
    bad = write(BASE.replace("radius = 1\n", "radius = -1\n"))
    out = tmp_path / "out"
    result = run_cli("simulate", bad, "--out", out)
    assert result.returncode == 2
    assert result.stderr == f"vrmlgen: error: {bad}: obstacles[0].radius: expected a number at least 0.001 m, got -1.0\n"
    assert "Traceback" not in result.stderr and not out.exists()


@pytest.mark.parametrize("example", sorted(p.name for p in EXAMPLES.glob("*.toml")))
def test_every_example_is_valid(example):
    vrmlgen.load_scenario(EXAMPLES / example)
