"""Worlds as exporters write them: a Z-up room (Blender's) turned upright by `up = "z"`, and told
apart from one that lies on its side; a floor in one mesh with the walls or the ceiling; a start on
a slope. Each world is written here; each expectation is a number the world makes plain."""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest

import vrmlgen
from vrmlgen.errors import LooksWrong
from vrmlgen.sim.obstacles import ObstacleSet

from .support import run_cli
from .validators import require_tool

HALF = (5.0, 4.0)  # the room's half sizes along x and z (m); its walls are 3 m tall
HEIGHT = 3.0


def quad(*corners) -> list:
    return [tuple(map(float, c)) for c in corners]


def floor(y=0.0, half=HALF):
    a, b = half
    return [quad((-a, y, -b), (a, y, -b), (a, y, b), (-a, y, b))]


def ceiling(half=HALF):
    return floor(HEIGHT, half)


def walls(half=HALF):
    a, b, h = *half, HEIGHT
    return [quad((-a, 0, -b), (a, 0, -b), (a, h, -b), (-a, h, -b)), quad((-a, 0, b), (a, 0, b), (a, h, b), (-a, h, b)),
            quad((-a, 0, -b), (-a, 0, b), (-a, h, b), (-a, h, -b)), quad((a, 0, -b), (a, 0, b), (a, h, b), (a, h, -b))]


def face_set(name: str, quads: list, z_up: bool) -> str:
    """One IndexedFaceSet of the quads (given in Y-up coordinates), its points written Z-up when
    `z_up` (Blender's: a point (x, y, z) of the room at (x, -z, y))."""
    points = [p for q in quads for p in q]
    if z_up:
        points = [(x, -z, y) for x, y, z in points]
    index = " ".join(f"{4 * k} {4 * k + 1} {4 * k + 2} {4 * k + 3} -1" for k in range(len(quads)))
    text = ", ".join(" ".join(f"{c:g}" for c in p) for p in points)
    return f"DEF {name} Shape {{ geometry IndexedFaceSet {{ solid FALSE coord Coordinate {{ point [ {text} ] }} coordIndex [ {index} ] }} }}\n"


def block(z_up: bool) -> str:
    """A 2 x 2 x 1 m block (x, height, z) standing on the floor at (0, 1, -2)."""
    if z_up:
        return "DEF Block Transform { translation 0 2 1 children Shape { geometry Box { size 2 1 2 } } }\n"
    return "DEF Block Transform { translation 0 1 -2 children Shape { geometry Box { size 2 2 1 } } }\n"


def scenario(tmp_path, shapes: str, placement: str = "", agents=(((-3, 0, -3.2), (3, 0, -1)),), duration=20) -> object:
    (tmp_path / "room.wrl").write_text("#VRML V2.0 utf8\n" + shapes)
    walkers = "".join(f'[[agents]]\nname = "P{k}"\nstart = {list(s)}\ngoal = {list(g)}\nradius = 0.3\nmax_speed = 1.0\n'
                      for k, (s, g) in enumerate(agents))
    (tmp_path / "room.toml").write_text(f'[world]\nduration = {duration}\nenvironment = "room.wrl"\n'
                                        f"[world.environment_placement]\n{placement}\n{walkers}")
    return tmp_path / "room.toml"


def z_up_room(tmp_path, placement='up = "z"'):
    return scenario(tmp_path, face_set("Floor", floor(), True) + face_set("Walls", walls(), True) + block(True), placement)


def inside_the_room(result, radius=0.3) -> bool:
    x, z = result.positions[:, :, 0], result.positions[:, :, 2]
    return bool((np.abs(x) <= HALF[0] - radius + 1e-6).all() and (np.abs(z) <= HALF[1] - radius + 1e-6).all())


def test_a_z_up_room_is_turned_upright_and_walked(tmp_path):
    with warnings.catch_warnings():
        warnings.simplefilter("error", LooksWrong)
        loaded = vrmlgen.load_scenario(z_up_room(tmp_path))
    found = {o.name: o for o in loaded.obstacles}
    assert set(found) == {"Walls", "Block"}, "the floor, below the bodies, is no obstacle"
    assert found["Block"].center == pytest.approx((0, 1, -2)) and found["Block"].size == pytest.approx((2, 2, 1))
    walls_points = found["Walls"].loaded_mesh.vertices + found["Walls"].center
    assert walls_points.min(0) == pytest.approx((-5, 0, -4)) and walls_points.max(0) == pytest.approx((5, 3, 4))
    assert loaded.agents[0].start[1] == pytest.approx(0.3), "it stands on the floor, turned upright"
    result = vrmlgen.simulate(loaded)
    (walker,) = result.metrics
    assert walker.reached and walker.min_clearance["obstacles"]["Block"] >= 0 and inside_the_room(result)
    # the block lies across the straight way (z from -3.2 to -1 past x = -1..1): it walks round it
    passing = np.abs(result.positions[:, 0, 0]) <= 1.3
    assert (np.abs(result.positions[passing, 0, 2] + 2) >= 0.5 + 0.3 - 1e-3).all()


def test_the_exported_world_turns_the_inlined_room_upright(tmp_path):
    import subprocess

    from lxml import etree

    path = z_up_room(tmp_path)
    done = run_cli("export", path, "--out", tmp_path / "out", "--format", "wrl")
    assert done.returncode == 0 and "warning" not in done.stderr, done.stderr
    as_xml = subprocess.run([require_tool("tovrmlx3d"), "--encoding=xml", str(tmp_path / "out" / "room.wrl")], capture_output=True, check=True)
    (transform,) = etree.fromstring(as_xml.stdout).iterfind(".//Transform[@DEF='ENVIRONMENT']")
    assert transform.find("Inline") is not None
    x, y, z, angle = map(float, transform.get("rotation").split())
    assert (x, y, z) == pytest.approx((-1, 0, 0)) and angle == pytest.approx(np.pi / 2, abs=1e-4)  # +Z up onto +Y, -Y towards the viewer


def test_a_z_up_room_read_as_it_is_is_said_to_lie_on_its_side(tmp_path):
    path = z_up_room(tmp_path, placement="")
    with pytest.warns(LooksWrong, match=r"room\.wrl: looks like it lies on its side: most of its surface faces ±Z, and it is 8 m tall but 3 m deep"):
        vrmlgen.load_scenario(path)
    done = run_cli("check", path)
    (line,) = [line for line in done.stderr.splitlines() if "warning" in line]
    assert line.startswith(f"vrmlgen: warning: {tmp_path / 'room.wrl'}: looks like it lies on its side") and 'set up = "z"' in line
    upright = scenario(tmp_path, face_set("Floor", floor(), False) + face_set("Walls", walls(), False) + block(False))
    with warnings.catch_warnings():
        warnings.simplefilter("error", LooksWrong)  # the same room modelled Y-up: no warning
        vrmlgen.load_scenario(upright)
        vrmlgen.load_scenario(z_up_room(tmp_path, placement='up = "y"'))  # nor when told it stands as it is


# --- a floor in one mesh with the walls or the ceiling ---------------------------------------------

CROSSING = [((-4, 0, -3), (4, 0, 3)), ((4, 0, -3), (-4, 0, 3)), ((-4, 0, 3), (4, 0, -3)), ((4, 0, 3), (-4, 0, -3))]  # 10 m each


def closed(quads) -> bool:
    """trimesh's word on whether the quads close a volume."""
    import trimesh

    return trimesh.Trimesh(np.array([p for q in quads for p in q]), [(4 * k, 4 * k + a, 4 * k + a + 1) for k in range(len(quads)) for a in (1, 2)]).is_watertight


def test_a_closed_mesh_round_nobody_stays_a_solid(tmp_path):
    """A tower 2 x 3 x 2 m standing on the floor, closed: its bottom, below every body, stays, and it
    has an inside (negative distances); the same box round someone's start is a room."""
    import trimesh

    tower = trimesh.creation.box(bounds=[(-1, 0, -1), (1, 3, 1)])
    points = ", ".join(" ".join(f"{c:g}" for c in p) for p in tower.vertices)
    shape = (f"DEF Tower Shape {{ geometry IndexedFaceSet {{ coord Coordinate {{ point [ {points} ] }} "
             f"coordIndex [ {' '.join(f'{a} {b} {c} -1' for a, b, c in tower.faces)} ] }} }}\n")
    beside = vrmlgen.load_scenario(scenario(tmp_path, shape, agents=[((3, 0, 0), (3, 0, 3))]))
    assert len(beside.obstacles[0].loaded_mesh.faces) == 12
    inside = ObstacleSet(beside.obstacles, 1.0).surface_of(0, [(0, 1.5, 0), (0, 0.2, 0.5)])
    assert inside == pytest.approx([-1.0, -0.2])  # 1 m from its sides, 0.2 m above its bottom
    within = vrmlgen.load_scenario(scenario(tmp_path, shape, agents=[((0, 0, -0.3), (0, 0, 0.3))]))
    assert len(within.obstacles[0].loaded_mesh.faces) == 8, "with someone inside, a closed box is a room: its walls"


def wall_distances(result, quads) -> np.ndarray:
    """libigl's exact distances from every agent's centre at every frame to the quads' triangles."""
    import igl

    vertices = np.array([p for q in quads for p in q])
    faces = np.array([(4 * k, 4 * k + a, 4 * k + a + 1) for k in range(len(quads)) for a in (1, 2)], np.int64)
    points = result.positions.reshape(-1, 3)
    return np.sqrt(igl.point_mesh_squared_distance(points, vertices, faces)[0])


def test_a_floor_in_one_mesh_with_the_walls_is_walked_on_and_the_walls_kept_out_of(tmp_path):
    (tmp_path / "apart").mkdir(), (tmp_path / "one").mkdir()
    apart = vrmlgen.load_scenario(scenario(tmp_path / "apart", face_set("Floor", floor(), False) + face_set("Walls", walls(), False), agents=CROSSING))
    one = vrmlgen.load_scenario(scenario(tmp_path / "one", face_set("Room", floor() + walls(), False), agents=CROSSING))
    assert [a.start[1] for a in one.agents] == [0.3] * 4 and [o.name for o in one.obstacles] == ["Room"]
    assert len(one.obstacles[0].loaded_mesh.faces) == 8, "the walls' triangles: the floor's two, below every body, are ground"
    times = {}
    for name, loaded in (("apart", apart), ("one", one)):
        result = vrmlgen.simulate(loaded)
        times[name] = [m.arrival_time for m in result.metrics]
        assert wall_distances(result, walls()).min() >= 0.3 - 1e-6 and inside_the_room(result)
        # nearest to the walls at the start, 1 m from two of them; the floor, ground, is never touched
        assert [min(m.min_clearance["obstacles"].values()) for m in result.metrics] == pytest.approx([0.7] * 4)
        assert not [e for e in result.events if e.kind == "contact_start" and e.other not in result.agent_names]
    # 10 m at 1 m/s, the last metre slowed down (about ln(1 / 0.05) = 3 s for it), and the four of them
    # giving way to each other in the middle
    assert times["one"] == times["apart"] and all(12.0 <= t <= 13.0 for t in times["one"])


def test_a_floor_in_one_mesh_with_the_ceiling_carries_the_agents(tmp_path):
    loaded = vrmlgen.load_scenario(scenario(tmp_path, face_set("Room", floor() + ceiling(), False), agents=CROSSING))  # checked as `check` does
    assert [a.start[1] for a in loaded.agents] == [0.3] * 4 and loaded.obstacles == ()  # the floor under them, the ceiling above
    assert loaded.loaded_environment.has_ground
    boxed = vrmlgen.load_scenario(scenario(tmp_path, face_set("Room", floor() + walls() + ceiling(), False), agents=CROSSING))
    assert closed(floor() + walls() + ceiling()), "a closed box with its people inside: a room, not a solid"
    assert [a.start[1] for a in boxed.agents] == [0.3] * 4 and len(boxed.obstacles[0].loaded_mesh.faces) == 8
    result = vrmlgen.simulate(boxed)
    assert all(m.reached for m in result.metrics) and wall_distances(result, walls()).min() >= 0.3 - 1e-6


# --- a start on a slope ------------------------------------------------------------------------------


def hill(tmp_path, degrees: float):
    """A plane rising along +x at `degrees` (an ElevationGrid 10 m square), an agent on it at x = 5
    walking 7 m along its contour."""
    rise = 10 * math.tan(math.radians(degrees))
    (tmp_path / "hill.wrl").write_text(f"#VRML V2.0 utf8\nDEF Hill Shape {{ geometry ElevationGrid {{ xDimension 2 zDimension 2 "
                                       f"xSpacing 10 zSpacing 10 height [ 0 {rise} 0 {rise} ] }} }}\n")
    y = rise / 2  # written on the surface
    (tmp_path / "hill.toml").write_text(f'[world]\nduration = 14\nenvironment = "hill.wrl"\n[[agents]]\nname = "A"\n'
                                        f"start = [5, {y}, 1]\ngoal = [5, {y}, 8]\nradius = 0.3\nmax_speed = 1.0\n")
    return tmp_path / "hill.toml"


@pytest.mark.parametrize("degrees", [10, 34])
def test_a_start_on_a_slope_up_to_the_climbable_limit_rests_on_it(tmp_path, degrees):
    loaded = vrmlgen.load_scenario(hill(tmp_path, degrees))
    slope = math.radians(degrees)
    (agent,) = loaded.agents
    assert agent.start[1] == pytest.approx(5 * math.tan(slope) + 0.3 / math.cos(slope), abs=1e-6)  # 1 / cos radii above it
    result = vrmlgen.simulate(loaded)
    x, y = result.positions[:, 0, 0], result.positions[:, 0, 1]
    assert result.metrics[0].reached and ((y - x * math.tan(slope)) * math.cos(slope)).min() >= 0.3 - 1e-6  # never in the slope


def test_a_start_on_a_slope_steeper_than_the_limit_is_refused(tmp_path):
    with pytest.raises(vrmlgen.ScenarioError, match=r"agents\[0\]\.start: the agent overlaps obstacle 'Hill'"):
        vrmlgen.load_scenario(hill(tmp_path, 40))
