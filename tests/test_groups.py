"""`[[groups]]`: a crowd in an area expands to agents, placed apart and clear of obstacles, with
drawn radii and speeds, deterministic names and places; and one line for every bad group."""

import math

import numpy as np
import pytest
import shapely
import tomli_w
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial import cKDTree
from shapely import affinity
from shapely.geometry import Point, Polygon, box

from vrmlgen import ScenarioError
from vrmlgen.cli import main
from vrmlgen.scenario import from_dict
from vrmlgen.scenario.load import load_scenario

from .support import EXAMPLES, run_cli

OBSTACLES = [  # each spans y = -1..2, so that its footprint is its cross-section at the bodies' height y = 0
    {"type": "box", "name": "Crate", "center": [-3, 0.5, 2], "size": [2, 3, 1], "yaw": 30},
    {"type": "cylinder", "name": "Pillar", "center": [3, 0.5, -2], "radius": 0.8, "height": 3},
    {"type": "sphere", "name": "Ball", "center": [0, 0, 0], "radius": 1.2},
    {"type": "wall", "name": "Diagonal", "start": [-5, -1, -5], "end": [-1, -1, -1], "height": 3, "thickness": 0.3},
]


def footprint(obstacle: dict):
    """An obstacle's cross-section at y = 0 on the ground (x, z), computed from the file's numbers."""
    if obstacle["type"] in ("sphere", "cylinder"):
        return Point(obstacle["center"][0], obstacle["center"][2]).buffer(obstacle["radius"], quad_segs=256)
    if obstacle["type"] == "wall":
        (x0, _, z0), (x1, _, z1) = obstacle["start"], obstacle["end"]
        along = np.array([x1 - x0, z1 - z0]) / math.dist((x0, z0), (x1, z1))
        side = np.array([-along[1], along[0]]) * obstacle["thickness"] / 2
        ends = np.array([[x0, z0], [x1, z1]])
        return Polygon([ends[0] - side, ends[1] - side, ends[1] + side, ends[0] + side])
    (cx, _, cz), (sx, _, sz) = obstacle["center"], obstacle["size"]
    return affinity.rotate(box(cx - sx / 2, cz - sz / 2, cx + sx / 2, cz + sz / 2), -obstacle["yaw"], origin=(cx, cz))  # yaw turns +x towards -z


def scenario(*groups, agents=(), obstacles=(), **world):
    return from_dict({"world": {"duration": 5, **world}, "agents": list(agents), "obstacles": list(obstacles), "groups": list(groups)})


def group(**fields):
    return {"name": "G01", "area": {"rectangle": [-6, 6, -6, 6]}, "count": 40, "goal": [20, 0, 0], **fields}


def positions(agents):
    return np.array([a.start for a in agents])[:, ::2], np.array([a.radius for a in agents])


def overlapping_pairs(agents) -> int:
    xz, radius = positions(agents)
    i, j = cKDTree(xz).query_pairs(2 * radius.max(), output_type="ndarray").T
    return int((np.linalg.norm(xz[i] - xz[j], axis=1) < radius[i] + radius[j]).sum())


def truncated_normal(mean, sd, low, high):
    """The mean and standard deviation of a normal distribution truncated to [low, high] (SciPy's)."""
    from scipy.stats import truncnorm

    a, b = (low - mean) / sd, (high - mean) / sd
    return truncnorm.mean(a, b, mean, sd), truncnorm.std(a, b, mean, sd)


def test_a_group_expands_to_named_agents_after_the_listed_ones_with_its_fields_as_defaults():
    listed = {"name": "Alone", "start": [9, 0, 9], "goal": [9, 0, -9]}
    loaded = scenario(group(count=12, sensor_radius=1.5, start_time=2, color="#ff0000", goal_radius=3), agents=[listed])
    people = loaded.agents[1:]
    assert loaded.agents[0].name == "Alone" and [a.name for a in people] == [f"G01-{k:04d}" for k in range(1, 13)]
    assert {(a.goal, a.sensor_radius, a.start_time, a.color, a.goal_radius, a.group) for a in people} == {((20, 0, 0), 1.5, 2.0, (1.0, 0.0, 0.0), 3.0, 0)}
    assert all(a.start[1] == 0 for a in people)


def test_same_file_and_seed_give_the_same_people_and_another_seed_others(tmp_path):
    path = tmp_path / "crowd.toml"
    path.write_text(tomli_w.dumps({"world": {"duration": 5}, "groups": [group(seed=7)]}))
    first, again = load_scenario(path), load_scenario(path)
    assert first.agents == again.agents
    other = scenario(group(seed=8))
    assert [a.name for a in other.agents] == [a.name for a in first.agents]
    assert not np.allclose(positions(other.agents)[0], positions(first.agents)[0])


def test_toml_json_and_yaml_give_the_same_people(tmp_path):
    import json

    import yaml

    data = {"world": {"duration": 5}, "groups": [group(area={"polygon": [[0, 0], [8, 0], [4, 6]]}, count=20, max_speed={"mean": 1.2, "sd": 0.1})]}
    files = {"toml": tomli_w.dumps, "json": json.dumps, "yaml": yaml.safe_dump}
    for ending, dump in files.items():
        (tmp_path / f"crowd.{ending}").write_text(dump(data))
    first, *others = (load_scenario(tmp_path / f"crowd.{ending}").agents for ending in files)
    assert len(first) == 20 and all(agents == first for agents in others)


@pytest.mark.parametrize("area", [{"rectangle": [-6, 6, -6, 6]}, {"center": [0, 0], "radius": 6.5},
                                  {"polygon": [[-6, -6], [6, -6], [6, 6], [0, 1], [-6, 6]]}])
def test_bodies_lie_in_the_area_apart_and_clear_of_every_obstacle(area):
    people = scenario(group(area=area, count=60, seed=3), obstacles=OBSTACLES).agents
    xz, radius = positions(people)
    assert len(people) == 60 and overlapping_pairs(people) == 0
    shapes = [footprint(o) for o in OBSTACLES]
    gaps = np.array([[shape.distance(Point(p)) for shape in shapes] for p in xz])
    assert (gaps >= radius[:, None]).all(), gaps.min()
    region = Point(0, 0).buffer(6.5, quad_segs=256) if "center" in area else Polygon(area["polygon"]) if "polygon" in area else box(-6, -6, 6, 6)
    inside = shapely.contains_xy(region, xz[:, 0], xz[:, 1]) & (shapely.distance(region.exterior, shapely.points(xz)) >= radius)
    assert inside.all()


def test_groups_keep_clear_of_the_listed_agents_in_areas_side_by_side():
    listed = [{"name": f"L{k}", "start": [k - 3.0, 0, 0], "goal": [k - 3.0, 0, 9], "radius": 0.4} for k in range(7)]
    loaded = scenario(group(count=50), group(name="G02", count=50, seed=1, area={"rectangle": [-6, 6, 6, 12]}), agents=listed)
    assert len(loaded.agents) == 107 and overlapping_pairs(loaded.agents) == 0
    assert [a.group for a in loaded.agents] == [None] * 7 + [0] * 50 + [1] * 50


@pytest.mark.parametrize("later, message", [
    ({"groups": [group(name="G02", area={"center": [5, 5], "radius": 2})]},
     "groups[1].area: group 'G02': its area overlaps the area of group 'G01' (each crowd stands in an area of its own)"),
    ({"sources": [{"name": "In", "area": {"rectangle": [5, 8, -1, 1]}, "rate": 1, "count": 3, "goal": [20, 0, 0]}]},
     "sources[0].area: source 'In': its area overlaps the area of group 'G01' (each crowd stands in an area of its own)"),
])
def test_crowds_whose_areas_overlap_are_refused_naming_the_later_one(tmp_path, capsys, later, message):
    data = {"world": {"duration": 5}, "groups": [group(), *later.get("groups", ())], "sources": later.get("sources", [])}
    path = tmp_path / "overlap.toml"
    path.write_text(tomli_w.dumps(data))
    assert main(["simulate", str(path), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert err == f"vrmlgen: error: {path}: {message}\n" and not (tmp_path / "out").exists()


def test_drawn_speeds_follow_the_default_weidmann_distribution_and_radii_the_default_range():
    n = 4000
    people = scenario(group(area={"rectangle": [-40, 40, -40, 40]}, count=n)).agents
    speed, radius = np.array([a.max_speed for a in people]), np.array([a.radius for a in people])
    mean, sd = truncated_normal(1.34, 0.26, 0.5, 2.0)
    assert abs(speed.mean() - mean) < 4 * sd / math.sqrt(n)
    assert abs(speed.std() - sd) < 4 * sd / math.sqrt(2 * n)
    assert speed.min() >= 0.5 and speed.max() <= 2.0 and speed.min() < 0.7 and speed.max() > 1.9
    assert radius.min() >= 0.2 and radius.max() <= 0.25 and abs(radius.mean() - 0.225) < 4 * (0.05 / math.sqrt(12)) / math.sqrt(n)


def test_a_fixed_value_a_range_and_a_truncated_normal():
    people = scenario(group(count=2000, area={"rectangle": [-30, 30, -30, 30]}, radius=0.3, max_speed={"mean": 1.0, "sd": 0.2, "max": 1.1})).agents
    speed = np.array([a.max_speed for a in people])
    assert {a.radius for a in people} == {0.3}
    assert speed.max() <= 1.1 and speed.min() >= 1.0 - 3 * 0.2  # min defaults to mean - 3 sd
    mean, sd = truncated_normal(1.0, 0.2, 0.4, 1.1)
    assert abs(speed.mean() - mean) < 4 * sd / math.sqrt(len(speed)) and abs(speed.std() - sd) < 4 * sd / math.sqrt(2 * len(speed))
    ranged = np.array([a.max_speed for a in scenario(group(max_speed=[0.8, 1.2])).agents])
    assert ranged.min() >= 0.8 and ranged.max() <= 1.2


@pytest.mark.parametrize("area, size", [({"rectangle": [-5, 5, -4, 4]}, 80.0), ({"center": [1, 2], "radius": 4}, math.pi * 16)])
def test_a_density_gives_density_times_area_people(area, size):
    people = scenario(group(area=area, count=None, density=1.5)).agents
    assert abs(len(people) - 1.5 * size) <= 1.5 and overlapping_pairs(people) == 0


def test_a_packed_group_and_ten_thousand_people():
    packed = scenario(group(area={"rectangle": [0, 20, 0, 20]}, count=None, density=4.0, radius=0.25)).agents  # hexagonal packing: 4.58 at most
    assert len(packed) == 1600 and overlapping_pairs(packed) == 0
    crowd = scenario(group(area={"rectangle": [-30, 30, -30, 30]}, count=10_000), obstacles=OBSTACLES, duration=0.05).agents
    assert len(crowd) == 10_000 and overlapping_pairs(crowd) == 0
    assert crowd[0].name == "G01-00001" and crowd[-1].name == "G01-10000" and len({a.name for a in crowd}) == 10_000



@settings(max_examples=12, deadline=None, derandomize=True)
@given(seed=st.integers(0, 10**6), count=st.integers(1, 150), low=st.floats(0.1, 0.4), wider=st.floats(0, 0.3),
       crates=st.lists(st.tuples(st.floats(-5, 5), st.floats(-5, 5), st.floats(0.3, 3), st.floats(0.3, 3), st.floats(0, 180)), max_size=5))
def test_any_group_is_placed_apart_and_clear_of_any_boxes_or_refused_as_too_full(seed, count, low, wider, crates):
    boxes = [{"type": "box", "name": f"B{k}", "center": [x, 0.5, z], "size": [sx, 3, sz], "yaw": yaw} for k, (x, z, sx, sz, yaw) in enumerate(crates)]
    try:
        people = scenario(group(count=count, seed=seed, radius=[low, low + wider], sensor_radius=1), obstacles=boxes).agents
    except ScenarioError as error:
        assert error.field == "groups[0].count" and error.reason.startswith("group 'G01': only "), error
        return
    xz, radius = positions(people)
    assert len(people) == count and overlapping_pairs(people) == 0
    assert all(footprint(b).distance(Point(p)) >= r for b in boxes for p, r in zip(xz, radius))
    assert ((np.abs(xz) + radius[:, None]) <= 6 + 1e-9).all()


BAD = [
    (group(count=1000), "groups[0].count: group 'G01': only "),
    (group(count=None, density=5.0), "groups[0].density: group 'G01': expected a density of at most 4.58 persons/m² (bodies of radius up to 0.25 m packed hexagonally), got 5"),
    (group(count=None), "groups[0].count: group 'G01': expected either count or density"),
    (group(density=1.0), "groups[0].count: group 'G01': expected either count or density"),
    (group(area={"rectangle": [-6, 16, -6, 6]}), "groups[0].area: group 'G01': expected an area inside world.bounds [-10.0, 10.0, -10.0, 10.0]"),
    (group(area={"center": [6, 6], "radius": 1}), "groups[0].area: group 'G01': the area lies inside obstacle 'Block': no body of radius"),
    (group(area={"polygon": [[0, 0], [4, 4], [4, 0], [0, 4]]}), "groups[0].area.polygon: expected a polygon whose sides do not cross (Self-intersection"),
    (group(area={"rectangle": [0, 4, 0, 4], "center": [1, 1]}), "groups[0].area: expected one of rectangle, center (with radius), polygon or node, got rectangle, center"),
    (group(area={"center": [1, 1]}), "groups[0].area.radius: a circle needs both center and radius"),
    (group(count="ten"), "groups[0].count: expected a whole number, got str 'ten'"),
    (group(radius="wide"), "groups[0].radius: expected a number, a range [low, high] or a table {mean, sd, min, max}, got str 'wide'"),
    (group(radius=[0.3, 0.2]), "groups[0].radius: expected low <= high, got 0.3 > 0.2"),
    (group(max_speed={"mean": 1.3}), "groups[0].max_speed.sd: a normal distribution needs `sd`"),
    (group(max_speed={"mean": 1.3, "sd": 0.5}), "groups[0].max_speed.min: expected a number greater than 0 m/s, got mean - 3 sd = -0.2 (the default of `min`): give `min`"),
    (group(max_speed={"mean": 1.3, "sd": 0.1, "median": 1}), "groups[0].max_speed.median: unknown key 'median'; a normal distribution has mean, sd, min, max"),
    (group(goal=[20, 1, 0]), "groups[0].goal: a ground agent keeps its start height: expected the goal's y = 0 m, got 1"),
    (group(sensor_radius=0.1), "groups[0].sensor_radius: expected a sensor radius of at least the radius"),
    (group(name="Alone"), "groups[0].name: expected a unique name, 'Alone-0001' is also agents[0]"),
    (group(radii=0.3), "groups[0].radii: unknown key 'radii' (did you mean 'radius'?)"),
]


@pytest.mark.parametrize("bad, message", BAD, ids=[m.split(":")[0] + "-" + str(k) for k, (_, m) in enumerate(BAD)])
def test_a_bad_group_is_one_line_naming_group_and_field_exit_2_and_nothing_written(tmp_path, capsys, bad, message):
    data = {"world": {"duration": 5, "bounds": [-10, 10, -10, 10]},
            "agents": [{"name": "Alone-0001", "start": [8, 0, -8], "goal": [8, 0, 8]}],
            "obstacles": [{"type": "box", "name": "Block", "center": [6, 1, 6], "size": [3, 2, 3]}],
            "groups": [{k: v for k, v in bad.items() if v is not None}]}
    path = tmp_path / "bad.toml"
    path.write_text(tomli_w.dumps(data))
    assert main(["simulate", str(path), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"vrmlgen: error: {path}: {message}") and err.count("\n") == 1, err
    assert not (tmp_path / "out").exists()


def test_the_command_refuses_an_overfull_group_without_a_traceback(tmp_path):
    path = tmp_path / "full.json"
    path.write_text('{"groups": [{"name": "Room", "area": {"rectangle": [0, 3, 0, 3]}, "count": 100, "goal": [9, 0, 0]}]}')
    done = run_cli("export", path, "--out", tmp_path / "out", "--format", "x3d")
    assert done.returncode == 2 and not (tmp_path / "out").exists()
    assert done.stderr.startswith(f"vrmlgen: error: {path}: groups[0].count: group 'Room': only ") and done.stderr.count("\n") == 1
    assert " of the 100 people fit in the area (bodies of radius up to 0.2" in done.stderr


def test_the_evacuation_example_is_a_group_of_fifty_in_the_room():
    loaded = load_scenario(EXAMPLES / "evacuation.toml")
    xz, radius = positions(loaded.agents)
    assert len(loaded.agents) == 50 and [a.group for a in loaded.agents] == [0] * 25 + [1] * 25 and overlapping_pairs(loaded.agents) == 0
    assert (np.abs(xz) + radius[:, None] <= 4.9).all()  # inside the walls' inner faces


def test_a_group_in_an_environment_keeps_clear_of_its_shapes_and_stands_on_its_ground():
    from vrmlgen.sim.obstacles import ObstacleSet

    data = {"world": {"duration": 5, "environment": "environments/town.x3d"},
            "groups": [group(area={"rectangle": [-30, 30, -30, 30]}, count=400, goal=[38, 0, 1])]}
    loaded = from_dict(data, source=EXAMPLES / "town.toml")
    houses = [o for o in loaded.obstacles if o.from_environment]
    assert len(loaded.agents) == 400 and len(houses) > 30 and overlapping_pairs(loaded.agents) == 0
    starts, radius = np.array([a.start for a in loaded.agents]), np.array([a.radius for a in loaded.agents])
    shapes = ObstacleSet(houses, 1.0)
    rows, _, d, _ = shapes.within(starts, shapes.start, radius)
    assert (d >= radius[rows]).all()
    assert all(a.goal[1] == a.start[1] for a in loaded.agents)


def test_a_group_of_mesh_bodies_reads_its_mesh_once():
    data = {"world": {"duration": 5}, "groups": [group(count=6, shape="mesh", mesh="meshes/car.obj", radius=1.2, sensor_radius=3, area={"rectangle": [-10, 10, -10, 10]})]}
    people = from_dict(data, source=EXAMPLES / "any.toml").agents
    assert len(people) == 6 and len({id(a.loaded_mesh) for a in people}) == 1 and people[0].loaded_mesh.faces.shape == (24, 3)


ENCLOSURE = [{"type": "wall", "name": f"W{k}", "start": list(a), "end": list(b), "thickness": 0.2}  # a closed square round (20, 0)
             for k, (a, b) in enumerate((((18, 0, -2), (22, 0, -2)), ((22, 0, -2), (22, 0, 2)), ((22, 0, 2), (18, 0, 2)), ((18, 0, 2), (18, 0, -2))))]


def test_check_warns_of_a_lone_agent_that_no_way_leads_to_its_goal(tmp_path):
    data = {"world": {"duration": 5}, "agents": [{"name": "Lone", "start": [-8, 0, 8], "goal": [20, 0, 0]}], "obstacles": ENCLOSURE}
    path = tmp_path / "enclosed.toml"
    path.write_text(tomli_w.dumps(data))
    checked = run_cli("check", path)
    warnings = [line for line in checked.stderr.splitlines() if "warning" in line]
    assert checked.returncode == 0
    assert warnings == [f"{path}: warning: no way leads agent 'Lone' to its goal (enclosed, or behind a gap narrower than the body)"]


def test_the_half_fenced_group_has_eight_people_inside_the_enclosure():
    # placed as the refusal below places them (the walls kept clear of), without navigation's check
    people = from_dict({"world": {"duration": 5}, "field": {"navigation": False}, "obstacles": ENCLOSURE,
                        "groups": [group(count=12, area={"rectangle": [16, 20, -1.5, 1.5]}, goal=[0, 0, 0])]}).agents
    assert sum(a.start[0] > 18 for a in people) == 8


@pytest.mark.parametrize("crowd, message", [
    ({"groups": [group(count=12)]}, "groups[0].goal: no way leads 12 of group 'G01' ('G01-0001', ...) from their starts to their goal"),
    # half the area lies in the enclosure: those fenced in (8, as `fenced_in` counts them) cannot reach the goal outside it
    ({"groups": [group(count=12, area={"rectangle": [16, 20, -1.5, 1.5]}, goal=[0, 0, 0])]},
     "groups[0].goal: no way leads 8 of group 'G01' ('G01-0001', ...) from their starts to their goal"),
    ({"sources": [{"name": "In", "area": {"rectangle": [-8, -6, -1, 1]}, "rate": 1, "count": 3, "exit": "Pen"}],
      "exits": [{"name": "Pen", "area": {"rectangle": [19, 21, -1, 1]}}]},
     "sources[0].exit: no way leads 3 of source 'In' ('In-0001', ...) from their starts to exit 'Pen'"),
])
def test_a_crowd_that_no_way_leads_to_its_goal_or_exit_is_refused(tmp_path, crowd, message):
    path = tmp_path / "enclosed.toml"
    path.write_text(tomli_w.dumps({"world": {"duration": 5}, "obstacles": ENCLOSURE, **crowd}))
    for command in (("check", path), ("simulate", path, "--out", tmp_path / "out")):
        done = run_cli(*command)
        assert done.returncode == 2 and done.stderr.startswith(f"vrmlgen: error: {path}: {message} (enclosed") and done.stderr.count("\n") == 1, done.stderr
    assert not (tmp_path / "out").exists()


def test_check_warns_of_goals_too_close_for_both_bodies(tmp_path):
    # 0.4 m apart for two bodies of 0.3 m (0.6 m), goal regions 0.05 m: one cannot stand at its goal;
    # 0.8 m apart, or the same point (a gathering), are fine
    agents = [{"name": n, "start": [x, 0, -5], "goal": [g, 0, 5], "radius": 0.3} for n, x, g in
              (("A", -3, 0.0), ("B", -1, 0.4), ("C", 1, 1.2), ("D", 3, 1.2))]
    path = tmp_path / "close.toml"
    path.write_text(tomli_w.dumps({"world": {"duration": 5}, "agents": agents}))
    checked = run_cli("check", path)
    assert checked.returncode == 0
    assert [line for line in checked.stderr.splitlines() if "warning" in line] == [
        f"{path}: warning: the goals of agents 'A' and 'B' are 0.4 m apart, too close for both bodies to stand on them "
        "(within their goal regions): one of them will not arrive"]
