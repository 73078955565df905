"""An area given by a node of the environment (`area = { node = "Platform" }`): the node's geometry
seen from above, once the environment is placed, is the area of a group, a source, an exit or a
stage; a node that is not there, or has no geometry, stops the command in one line."""

import pytest
import tomli_w
from shapely.geometry import Polygon, box

from vrmlgen.cli import main
from vrmlgen.scenario import from_dict
from vrmlgen.sim import simulate

# Every top lies at y = 0: the floor and the mats lie below the bodies, so none of them is an obstacle.
HALL = """#VRML V2.0 utf8
DEF Floor Transform { translation 0 -0.1 0 children Shape { geometry Box { size 40 0.2 40 } } }
DEF Platform Transform { translation 5 -0.005 2 children [ Shape { geometry Box { size 4 0.01 2 } } ] }
DEF Pair Group { children [
  Transform { translation 0 -0.005 -8 children Shape { geometry Box { size 2 0.01 2 } } }
  Transform { translation 4 -0.005 -8 children Shape { geometry Box { size 2 0.01 2 } } } ] }
DEF Mat Transform { translation 5 -0.005 0 children Shape { geometry Box { size 1 0.01 1 } } }
DEF Cam Viewpoint { position 0 10 30 }
"""
WALKER = {"radius": 0.23, "max_speed": 1.0, "sensor_radius": 1.0}


def scenario(tmp_path, **parts) -> dict:
    (tmp_path / "hall.wrl").write_text(HALL)
    return {"world": {"duration": 6.0, "environment": "hall.wrl"} | parts.pop("world", {})} | parts


def loaded(tmp_path, **parts):
    return from_dict(scenario(tmp_path, **parts), source=tmp_path / "s.toml")


def test_a_group_in_a_node_stands_inside_its_footprint_once_the_environment_is_placed(tmp_path):
    # yaw 90 turns (x, z) into (z, -x): the platform's centre (5, 2) goes to (2, -5), then 1 m along x;
    # its 4 m x 2 m turn to 2 m along x and 4 m along z: x in [2, 4], z in [-7, -3]
    world = {"environment_placement": {"yaw": 90, "translation": [1, 0, 0]}}
    group = {"name": "G", "area": {"node": "Platform"}, "count": 12, "goal": [0, 0, 0]} | WALKER
    scene = loaded(tmp_path, world=world, groups=[group])
    assert Polygon(scene.groups[0].area.polygon).symmetric_difference(box(2, -7, 4, -3)).area < 1e-9
    assert len(scene.agents) == 12
    for agent in scene.agents:
        x, y, z = agent.start
        assert 2 + 0.23 - 1e-9 <= x <= 4 - 0.23 + 1e-9 and -7 + 0.23 - 1e-9 <= z <= -3 - 0.23 + 1e-9
        assert y == pytest.approx(0.23)  # on the platform's top


def test_a_group_node_covers_all_its_shapes_and_a_source_and_a_stage_take_a_node_too(tmp_path):
    # the two 2 m squares centred on x = 0 and x = 4 at z = -8: their hull is x in [-1, 5], z in [-9, -7]
    parts = {"sources": [{"name": "S", "area": {"node": "Pair"}, "schedule": [[0, 3]], "goal": [0, 0, 5]} | WALKER],
             "stages": [{"name": "Wait", "area": {"node": "Platform"}, "wait": 1.0}],
             "agents": [{"name": "A", "start": [-5, 0, 0], "goal": [-5, 0, 5], "journey": ["Wait"]} | WALKER]}
    scene = loaded(tmp_path, **parts)
    assert Polygon(scene.sources[0].area.polygon).symmetric_difference(box(-1, -9, 5, -7)).area < 1e-9
    assert Polygon(scene.stages[0].area.polygon).symmetric_difference(box(3, 1, 7, 3)).area < 1e-9
    assert all(-1 < a.start[0] < 5 and -9 < a.start[2] < -7 for a in scene.agents if a.source == 0)


def test_who_reaches_an_exit_given_by_a_node_leaves_by_it(tmp_path):
    # the mat spans x 4.5..5.5: a body of radius 0.23 reaches it at x >= 4.27, at 0.05 m a step x = 4.30
    scene = loaded(tmp_path, exits=[{"name": "Out", "area": {"node": "Mat"}}], agents=[{"name": "A", "start": [0, 0, 0], "exit": "Out"} | WALKER])
    m = simulate(scene).metrics[0]
    assert (m.status, m.exit, m.arrival_time) == ("left", "Out", pytest.approx(4.3))


@pytest.mark.parametrize("kind, entry, field, message", [
    ("groups", {"name": "G", "area": {"node": "Cam"}, "count": 2, "goal": [0, 0, 0]}, "groups[0].area.node",
     "group 'G': expected the name of a node with geometry in hall.wrl, got 'Cam'; its named ones: Floor, Mat, Pair, Platform"),
    ("exits", {"name": "Out", "area": {"node": "Stairs"}}, "exits[0].area.node",
     "exit 'Out': expected the name of a node with geometry in hall.wrl, got 'Stairs'"),
])
def test_a_node_that_is_not_there_or_has_no_geometry_stops_the_command_in_one_line(tmp_path, capsys, kind, entry, field, message):
    data = scenario(tmp_path, **{kind: [entry]}, agents=[{"name": "A", "start": [-5, 0, 0], "goal": [-5, 0, 5]} | WALKER])
    path = tmp_path / "s.toml"
    path.write_text(tomli_w.dumps(data))
    assert main(["export", str(path), "--out", str(tmp_path / "out"), "--format", "x3d"]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"vrmlgen: error: {path}: {field}: {message}") and err.count("\n") == 1, err
    assert not (tmp_path / "out").exists()
