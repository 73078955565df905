"""Existing worlds as environments: VRML97, ClassicVRML, X3D XML and glTF scenes read into
obstacles by their real shapes, with transforms, DEF/USE, Switch, LOD, Collision, Inline and PROTOs;
bad files refused with the file, the line and the node."""

from __future__ import annotations

import math
import os

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import vrmlgen
from vrmlgen import environment
from vrmlgen.errors import NotRead
from vrmlgen.scenario.model import Agent, BoxObstacle, CylinderObstacle, MeshObstacle, Placement, SphereObstacle

from .support import run_cli
from .validators import castle_messages, xsd_errors

AGENT = Agent(name="A", start=(100, 0, 100), goal=(101, 0, 100), radius=0.5)  # a body from y = -0.5 to 0.5, clear of the scenes

TOWN_WRL = """#VRML V2.0 utf8
# a small test town
PROTO House [ field SFVec3f pos 0 0 0  field SFRotation turn 0 1 0 0 ] {
  Transform { translation IS pos  rotation IS turn
    children [ Shape { geometry Box { size 4 3 4 } } ] }
}
DEF Ground Transform { translation 0 -0.55 0 children Shape { geometry Box { size 60 0.1 60 } } }
DEF House1 House { pos 5 1 0  turn 0 1 0 0.5 }
DEF Tower Transform { translation -5 2 3 scale 1 2 1
  children [ DEF TowerShape Shape { appearance Appearance { material Material { diffuseColor 1 0 0 } } geometry Cylinder { radius 1 height 2 } } ] }
Transform { translation 0 0 8 rotation 1 0 0 0.3 children USE TowerShape }  # tilted: no longer an upright cylinder
DEF Roof Transform { translation 0 6 -6 children Shape { geometry Box { size 8 0.2 8 } } }
DEF Fence Shape { geometry IndexedFaceSet { solid FALSE coord Coordinate { point [ -8 -0.5 -3, -8 1 -3, 8 1 -3, 8 -0.5 -3 ] } coordIndex [ 0 1 2 3 -1 ] } }
Switch { whichChoice 1 choice [ DEF Hidden Shape { geometry Sphere {} } DEF Shown Transform { translation 10 0 10 children Shape { geometry Sphere { radius 0.7 } } } ] }
Collision { collide FALSE children Shape { geometry Box {} } }
LOD { range [ 20 ] level [ DEF Near Transform { translation -10 0 -10 children Shape { geometry Box { size 1 1 1 } } } DEF Far Shape { geometry Box {} } ] }
DEF Clock TimeSensor { loop TRUE }
ROUTE Clock.fraction_changed TO Tower.set_scale
"""

TOWN_X3D = """<?xml version="1.0" encoding="UTF-8"?>
<X3D profile="Immersive" version="4.0"><head><meta name="title" content="town"/></head><Scene>
  <ProtoDeclare name="House">
    <ProtoInterface><field accessType="initializeOnly" name="pos" type="SFVec3f" value="0 0 0"/>
                    <field accessType="initializeOnly" name="turn" type="SFRotation" value="0 1 0 0"/></ProtoInterface>
    <ProtoBody><Transform><IS><connect nodeField="translation" protoField="pos"/><connect nodeField="rotation" protoField="turn"/></IS>
      <Shape><Box size="4 3 4"/></Shape></Transform></ProtoBody>
  </ProtoDeclare>
  <Transform DEF="Ground" translation="0 -0.55 0"><Shape><Box size="60 0.1 60"/></Shape></Transform>
  <ProtoInstance name="House" DEF="House1"><fieldValue name="pos" value="5 1 0"/><fieldValue name="turn" value="0 1 0 0.5"/></ProtoInstance>
  <Transform DEF="Tower" translation="-5 2 3" scale="1 2 1">
    <Shape DEF="TowerShape"><Appearance><Material diffuseColor="1 0 0"/></Appearance><Cylinder radius="1" height="2"/></Shape>
  </Transform>
  <Transform translation="0 0 8" rotation="1 0 0 0.3"><Shape USE="TowerShape"/></Transform>
  <Transform DEF="Roof" translation="0 6 -6"><Shape><Box size="8 0.2 8"/></Shape></Transform>
  <Shape DEF="Fence"><IndexedFaceSet solid="false" coordIndex="0 1 2 3 -1"><Coordinate point="-8 -0.5 -3, -8 1 -3, 8 1 -3, 8 -0.5 -3"/></IndexedFaceSet></Shape>
  <Switch whichChoice="1"><Shape DEF="Hidden"><Sphere/></Shape>
    <Transform DEF="Shown" translation="10 0 10"><Shape><Sphere radius="0.7"/></Shape></Transform></Switch>
  <Collision enabled="false"><Shape><Box/></Shape></Collision>
  <LOD range="20"><Transform DEF="Near" translation="-10 0 -10"><Shape><Box size="1 1 1"/></Shape></Transform><Shape DEF="Far"><Box/></Shape></LOD>
  <TimeSensor DEF="Clock" loop="true"/>
  <ROUTE fromNode="Clock" fromField="fraction_changed" toNode="Tower" toField="set_scale"/>
</Scene></X3D>
"""


def town_obstacles(path):
    """The obstacles of the world at `path`, read as it stands (up = "y": a tall egg alone needs no warning that it may lie on its side)."""
    return {o.name: o for o in environment.load(path, Placement(up="y"), [AGENT], set())[0].obstacles if o is not None}


@pytest.mark.parametrize("encoding", ["wrl", "x3dv", "x3d", "wrz", "x3d.gz"])
def test_a_town_in_every_encoding_gives_the_same_obstacles(tmp_path, encoding):
    import gzip

    text = (TOWN_X3D if encoding.startswith("x3d") and "v" not in encoding else TOWN_WRL)
    if encoding == "x3dv":
        text = text.replace("#VRML V2.0 utf8", "#X3D V4.0 utf8\nPROFILE Immersive\nMETA \"title\" \"town\"")
    data = text.encode()
    path = tmp_path / f"town.{encoding}"
    path.write_bytes(gzip.compress(data) if encoding in ("wrz", "x3d.gz") else data)
    found = town_obstacles(path)
    assert sorted(found) == ["Fence", "House1", "Near", "Shown", "Tower", "TowerShape"]  # ground, roof, hidden, non-colliding, far: none
    house = found["House1"]
    assert isinstance(house, BoxObstacle) and house.center == pytest.approx((5, 1, 0)) and house.size == pytest.approx((4, 3, 4))
    assert house.yaw == pytest.approx(0.5) and house.from_environment
    tower = found["Tower"]
    assert isinstance(tower, CylinderObstacle) and tower.center == pytest.approx((-5, 2, 3)) and (tower.radius, tower.height) == pytest.approx((1, 4))
    assert tower.color == (1, 0, 0) and found["Fence"].color == (0.6, 0.6, 0.6)  # its Material's diffuseColor, else the obstacles' grey
    tilted = found["TowerShape"]  # the USE under a turn about x: a mesh at its place
    assert isinstance(tilted, MeshObstacle) and math.sqrt(2) - 1e-9 <= tilted.loaded_mesh.radius < 1.2 * math.sqrt(2)  # bounds it
    assert tilted.center == pytest.approx((0, 0, 8), abs=1e-6)
    fence = found["Fence"]
    assert isinstance(fence, MeshObstacle) and len(fence.loaded_mesh.faces) == 2
    corners = fence.loaded_mesh.vertices + fence.center
    assert corners.min(0) == pytest.approx((-8, -0.5, -3)) and corners.max(0) == pytest.approx((8, 1, -3))
    assert isinstance(found["Shown"], SphereObstacle) and found["Shown"].radius == pytest.approx(0.7)
    assert isinstance(found["Near"], BoxObstacle) and found["Near"].center == pytest.approx((-10, 0, -10))


def test_transforms_compose_as_the_spec_says(tmp_path):
    """A box under center, rotation, scaleOrientation and scale, inside a turned parent: its corners
    where T·C·R·SR·S·-SR·-C puts them, worked out here by hand."""
    (tmp_path / "t.wrl").write_text("""#VRML V2.0 utf8
DEF Outer Transform { rotation 0 1 0 1.5707963267948966 translation 1 0 0
  children DEF Inner Transform { translation 0 0 2 center 1 0 0 rotation 0 0 1 1.5707963267948966
    scale 2 1 1 scaleOrientation 0 0 1 0 children Shape { geometry Box { size 1 1 1 } } } }
""")
    (piece,), _ = environment.parts(tmp_path / "t.wrl")
    # inner: p -> T + C + Rz(90)·S·(p - C) with S = diag(2, 1, 1), C = (1, 0, 0), T = (0, 0, 2)
    # the box corner (0.5, 0.5, 0.5): p - C = (-0.5, 0.5, 0.5), S· = (-1, 0.5, 0.5), Rz(90)· = (-0.5, -1, 0.5), + C + T = (0.5, -1, 2.5)
    # outer: Ry(90)·(x, y, z) = (z, y, -x), then + (1, 0, 0): (3.5, -1, -0.5)
    kind, fields = piece.primitive  # its long x turned onto y: still a box, standing
    assert kind is BoxObstacle and fields["size"] == pytest.approx((1, 2, 1)) and fields["center"] == pytest.approx((3, -2, -1))
    corners = box_corners(fields)
    assert np.linalg.norm(corners - (3.5, -1, -0.5), axis=1).min() < 1e-9 and (piece.low, piece.high) == pytest.approx((-3, -1))


def box_corners(box) -> np.ndarray:
    """The corners of a box obstacle: centre + R_y(yaw)·(±size/2), as the engine and the worlds place it."""
    c, s = math.cos(box["yaw"]), math.sin(box["yaw"])
    signs = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)])
    return box["center"] + (signs * np.array(box["size"]) / 2) @ np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]]).T


def test_non_uniform_scale_after_a_turn_makes_a_mesh_and_a_sphere_an_ellipsoid(tmp_path):
    (tmp_path / "s.wrl").write_text("""#VRML V2.0 utf8
DEF Sheared Transform { scale 3 1 1 children Transform { rotation 0 1 0 0.7 children Shape { geometry Box { size 1 1 1 } } } }
DEF Egg Transform { translation 5 0 0 scale 1 2 1 children Shape { geometry Sphere { radius 1 } } }
""")
    found = town_obstacles(tmp_path / "s.wrl")
    assert isinstance(found["Sheared"], MeshObstacle) and isinstance(found["Egg"], MeshObstacle)
    egg = found["Egg"].loaded_mesh.vertices + found["Egg"].center
    assert egg[:, 1].max() == pytest.approx(2) and egg[:, 0].max() == pytest.approx(6, abs=0.01)


def test_an_inline_is_followed_and_a_cycle_refused(tmp_path):
    (tmp_path / "parts").mkdir()
    (tmp_path / "parts" / "house.x3d").write_text('<X3D><Scene><Transform DEF="Shed"><Shape><Box size="2 2 2"/></Shape></Transform></Scene></X3D>')
    (tmp_path / "town.wrl").write_text('#VRML V2.0 utf8\nDEF Lot Transform { translation 4 0 0 children Inline { url [ "http://example.org/h.x3d" "parts/house.x3d" ] } }\n')
    (shed,), files = environment.parts(tmp_path / "town.wrl")
    assert shed.name == "Shed" and shed.primitive[1]["center"] == pytest.approx((4, 0, 0))
    assert files == [tmp_path / "town.wrl", (tmp_path / "parts" / "house.x3d").resolve()]
    (tmp_path / "parts" / "house.x3d").write_text('<X3D><Scene><Inline url=\'"../town.wrl"\'/></Scene></X3D>')
    with pytest.raises(vrmlgen.ScenarioError, match=r"includes itself \(through town.wrl -> house.x3d\)"):
        environment.parts(tmp_path / "town.wrl")


def test_a_missing_inline_is_left_out_with_a_warning_naming_where_it_was_looked_for(tmp_path):
    (tmp_path / "town.wrl").write_text('#VRML V2.0 utf8\nShape { geometry Box { } }\n\nDEF Gate Inline { url [ "gate.wrl" "http://example.org/g.wrl" ] }\n')
    with pytest.warns(NotRead) as caught:
        pieces, _ = environment.parts(tmp_path / "town.wrl")
    assert [p.primitive[0].__name__ for p in pieces] == ["BoxObstacle"]  # the rest of the world is read
    (warning,) = caught
    assert str(warning.message) == (f"{tmp_path / 'town.wrl'}: Inline 'Gate' (line 4): file not found: url 'gate.wrl' 'http://example.org/g.wrl' "
                                    f"(looked for {tmp_path / 'gate.wrl'})")


def test_an_inline_of_an_absolute_url_is_looked_for_beside_the_world(tmp_path):
    (tmp_path / "tower.wrl").write_text("#VRML V2.0 utf8\nDEF Tower Shape { geometry Sphere { } }\n")
    (tmp_path / "castle.wrl").write_text('#VRML V2.0 utf8\nInline { url "file:///usr/local/share/models/tower.wrl" }\n')
    (tower,), files = environment.parts(tmp_path / "castle.wrl")
    assert tower.name == "Tower" and files == [tmp_path / "castle.wrl", tmp_path / "tower.wrl"]


def test_a_missing_inline_warns_on_one_line_and_strict_refuses_the_world(tmp_path):
    (tmp_path / "w.wrl").write_text('#VRML V2.0 utf8\nShape { geometry Box { } }\nInline { url "/nowhere/gate.wrl" }\n')
    (tmp_path / "s.toml").write_text('[world]\nduration = 1\nenvironment = "w.wrl"\n[[agents]]\nname = "A"\nstart = [5, 0, 0]\ngoal = [6, 0, 0]\n')
    fact = f"{tmp_path / 'w.wrl'}: Inline (line 3): file not found: url '/nowhere/gate.wrl' (looked for /nowhere/gate.wrl, {tmp_path / 'gate.wrl'})"
    read = run_cli("check", tmp_path / "s.toml", "--quiet")
    assert read.returncode == 0 and read.stderr == f"vrmlgen: warning: {fact}; read without it (--strict refuses it)\n"
    strict = run_cli("check", tmp_path / "s.toml", "--strict")
    assert strict.returncode == 2 and strict.stderr == f"vrmlgen: error: {fact}\n" and strict.stdout == ""


def test_a_gltf_scene_gives_its_meshes_by_node_name(tmp_path):
    import trimesh

    scene = trimesh.Scene()
    scene.add_geometry(trimesh.creation.box(extents=(2, 2, 2)), node_name="Kiosk", transform=trimesh.transformations.translation_matrix((3, 0.5, 0)))
    scene.add_geometry(trimesh.creation.box(extents=(10, 0.1, 10)), node_name="Pavement", transform=trimesh.transformations.translation_matrix((0, -0.6, 0)))
    scene.export(tmp_path / "square.glb")
    found = town_obstacles(tmp_path / "square.glb")
    assert sorted(found) == ["Kiosk"]
    kiosk = found["Kiosk"].loaded_mesh.vertices + found["Kiosk"].center
    assert kiosk.min(0) == pytest.approx((2, -0.5, -1)) and kiosk.max(0) == pytest.approx((4, 1.5, 1))


def test_a_gltf_environment_is_drawn_in_its_base_colours(tmp_path):
    import trimesh
    from lxml import etree
    from PIL import Image
    from trimesh.visual.material import PBRMaterial

    def box(extents, at):
        mesh = trimesh.creation.box(extents=extents)
        mesh.apply_translation(at)
        return mesh

    red, floor, blue, plain = box((2, 1, 2), (4, 0.5, 0)), box((20, 0.1, 20), (0, -0.05, 0)), box((1, 1, 1), (-4, 0.5, 0)), box((1, 1, 1), (0, 0.5, -6))
    red.visual = trimesh.visual.TextureVisuals(material=PBRMaterial(baseColorFactor=[255, 0, 0, 255]))
    # a texture of columns of greens 200 and 100 (mean 150), under a factor that halves green
    stripes = Image.fromarray(np.tile(np.array([[[0, 200, 0], [0, 100, 0]]], np.uint8), (8, 4, 1)))
    uv = np.random.default_rng(0).uniform(0, 1, (len(floor.vertices), 2))
    floor.visual = trimesh.visual.TextureVisuals(uv=uv, material=PBRMaterial(baseColorTexture=stripes, baseColorFactor=[255, 128, 255, 255]))
    blue.visual.face_colors = [0, 0, 255, 255]
    scene = trimesh.Scene()
    for name, mesh in (("Red", red), ("Floor", floor), ("Blue", blue), ("Plain", plain)):
        scene.add_geometry(mesh, node_name=name)
    scene.export(tmp_path / "room.glb")
    (tmp_path / "s.toml").write_text('[world]\nduration = 1\nenvironment = "room.glb"\n[[agents]]\nname = "A"\nstart = [0, 0.5, 3]\ngoal = [0, 0.5, 2]\nradius = 0.3\n')
    done = run_cli("export", tmp_path / "s.toml", "--out", tmp_path / "out", "--format", "x3d", "--quiet")
    assert done.returncode == 0, done.stderr
    materials = {m.get("DEF"): [float(v) for v in m.get("diffuseColor").split()] for m in etree.parse(str(tmp_path / "out" / "s.x3d")).iter("Material") if m.get("DEF")}
    assert materials["Red_MAT"] == [1, 0, 0] and materials["Blue_MAT"] == [0, 0, 1]
    assert materials["Floor_MAT"] == pytest.approx([0, 128 / 255 * 150 / 255, 0], abs=1e-4)  # the factor times the texture's mean
    assert materials["Plain_MAT"] == [0.6, 0.6, 0.6]  # no colour of its own: the obstacles' default


@pytest.mark.parametrize("text, words", [
    ('#VRML V2.0 utf8\nEXTERNPROTO Lamp [ ] "lamps.wrl#Lamp"\nTransform { children Lamp { } }\n',
     ("PROTO Lamp is an EXTERNPROTO (defined in lamps.wrl#Lamp)", "line 3")),
    ('#VRML V2.0 utf8\nTransform { children USE Nowhere }\n', ("USE Nowhere: no node of that DEF name before it", "line 2")),
    ('#VRML V1.0 ascii\nSeparator {\n  Cube { }\n}\n', ("VRML 1.0 is not read (line 1)",)),
    ('#VRML V2.0 utf8\nTransform {\n  children [ Shape { geometry Box { size 1 1 1 } }\n', ("expected ']' before the end of the file",)),
    ('#VRML V2.0 utf8\nPROTO P [ field SFFloat r 1 ] { Sphere { radius IS r } }\nShape { geometry P { radus 2 } }\n',
     ("PROTO P: no field 'radus' (it has r)", "line 3")),
    ('<X3D><Scene><ProtoInstance name="Tree"/></Scene></X3D>', ("ProtoInstance Tree: no ProtoDeclare of that name before it", "line 1")),
    ('<X3D><Scene><Shape><Box size="1 x 1"/></Shape></Scene></X3D>', ("Box.size", "expected numbers")),
    ('#VRML V2.0 utf8\nShape { geometry Extrusion { crossSection [ 1 1 1 ] } }\n', ("Extrusion.crossSection: expected finite numbers in groups of 2", "line 2")),
    ('#VRML V2.0 utf8\nShape { geometry Extrusion { orientation [ 0 1 0 ] } }\n', ("Extrusion.orientation: expected finite numbers in groups of 4",)),
    ('#VRML V2.0 utf8\nShape { geometry Extrusion { spine [ ] } }\n', ("Extrusion.spine: expected at least one spine point",)),
    ('#VRML V2.0 utf8\nShape { geometry IndexedFaceSet { coord Coordinate { point [ 0 0 0, 1 1 ] } coordIndex [ 0 1 2 ] } }\n',
     ("Coordinate.point: expected finite numbers in groups of 3", "line 2")),
])
def test_bad_environments_name_the_file_the_line_and_the_node(tmp_path, text, words):
    path = tmp_path / ("bad.x3d" if text.startswith("<") else "bad.wrl")
    path.write_text(text)
    with pytest.raises(vrmlgen.ScenarioError) as error:
        environment.parts(path)
    assert str(error.value).startswith(str(path))
    for word in words:
        assert word in str(error.value)


SCENARIO = """[world]
duration = 30
time_step = 0.05
environment = "town.wrl"
[world.environment_placement]
translation = [0, 0, 2]
yaw = 90
scale = 1
[[agents]]
name = "Walker"
start = [-2, 0, -12]
goal = [-2, 0, 12]
radius = 0.4
sensor_radius = 1.5
max_speed = 1.5
"""


def test_agents_walk_through_the_environment_placed_and_never_into_it(tmp_path):
    (tmp_path / "town.wrl").write_text(TOWN_WRL)
    (tmp_path / "walk.toml").write_text(SCENARIO)
    scenario = vrmlgen.load_scenario(tmp_path / "walk.toml")
    house = next(o for o in scenario.obstacles if o.name == "House1")  # (5, 1, 0) turned 90 degrees about y, then moved by (0, 0, 2)
    assert house.center == pytest.approx((0, 1, -3)) and house.yaw == pytest.approx(0.5 + math.pi / 2)
    result = vrmlgen.simulate(scenario)
    (walker,) = result.metrics
    assert walker.reached and min(walker.min_clearance["obstacles"].values()) >= 0 and "Fence" in walker.min_clearance["obstacles"]
    beside = np.abs(result.positions[:, 0, 2] - 2) < 7.5  # along the fence, now at x = -3 from z = -6 to 10
    assert result.positions[beside, 0, 0].max() < -3.4, "the house leaves no way east of the fence: it walks round its west side"
    bad = SCENARIO.replace("start = [-2, 0, -12]", "start = [0, 0, -3]")
    (tmp_path / "bad.toml").write_text(bad)
    done = run_cli("check", tmp_path / "bad.toml")
    assert done.returncode == 2 and "agents[0].start: the agent overlaps obstacle 'House1'" in done.stderr


def test_a_scenario_in_an_environment_exports_valid_worlds_and_names_a_missing_file(tmp_path):
    (tmp_path / "town.wrl").write_text(TOWN_WRL)
    (tmp_path / "walk.toml").write_text(SCENARIO)
    # embedded: Castle would read the Inlined town.wrl too, and it takes VRML97's LOD `level` for an error
    done = run_cli("export", tmp_path / "walk.toml", "--out", tmp_path / "out", "--format", "wrl,x3d", "--embed-environment")
    assert done.returncode == 0, done.stderr
    assert xsd_errors(tmp_path / "out" / "walk.x3d") == [] and castle_messages(tmp_path / "out" / "walk.wrl") == (0, "")
    inlined = run_cli("export", tmp_path / "walk.toml", "--out", tmp_path / "inlined", "--format", "wrl")
    assert "Inline" in (tmp_path / "inlined" / "walk.wrl").read_text() and inlined.returncode == 0
    (tmp_path / "town.wrl").unlink()
    missing = run_cli("check", tmp_path / "walk.toml")
    assert missing.returncode == 2 and missing.stderr == (f"vrmlgen: error: {tmp_path / 'walk.toml'}: world.environment: "
                                                          f"environment file not found: {tmp_path / 'town.wrl'}\n")


def test_the_bundled_town_names_each_instance_and_everyone_gets_across():
    scenario = vrmlgen.load_scenario(vrmlgen.example("town"))
    names = sorted(o.name for o in scenario.obstacles)
    assert names == sorted(["Fence", "Fountain", *(f"House{k}" for k in range(1, 33)), *(f"Pillar{k}" for k in range(1, 5)),
                            *(f"Tree{k}" for k in range(1, 5))])  # the USEd tree by its instance's name; no ground, streets or roof
    assert all(o.from_environment for o in scenario.obstacles)
    result = vrmlgen.simulate(scenario)
    assert all(m.reached for m in result.metrics)
    assert min(min(m.min_clearance["obstacles"].values()) for m in result.metrics) >= 0


def test_worlds_inline_the_environment_file_where_their_encoding_reads_it_and_embed_it_elsewhere(tmp_path):
    from lxml import etree, html

    town = vrmlgen.example("town")
    done = run_cli("export", town, "--out", tmp_path / "out", "--format", "wrl,x3d,x3dz,html")
    assert done.returncode == 0, done.stderr
    out = tmp_path / "out"
    (folder,) = [p for p in out.iterdir() if p.is_dir()]
    assert folder.name.startswith("environment-") and (folder / "town.x3d").read_bytes() == (town.parent / "environments" / "town.x3d").read_bytes()
    x3d = etree.parse(str(out / "town.x3d"))
    (inline,) = x3d.iterfind(".//Transform[@DEF='ENVIRONMENT']/Inline")
    assert inline.get("url") == f'"{folder.name}/town.x3d"' and x3d.find(".//Transform[@DEF='House1']") is None
    assert x3d.find(".//Transform[@DEF='GROUND']") is None, "the town's own ground stands in for vrmlgen's"
    assert xsd_errors(out / "town.x3d") == [] and castle_messages(out / "town.x3d") == (0, "")
    wrl = (out / "town.wrl").read_text()  # VRML97 cannot read the X3D file: the shapes are embedded
    assert "Inline" not in wrl and "DEF House1 Transform" in wrl and "DEF Streets" in wrl and castle_messages(out / "town.wrl") == (0, "")
    page = html.parse(str(out / "town.html"))
    assert not page.xpath("//inline") and page.xpath("//transform[@def='ENVIRONMENT']//transform[@def='Tree1']")
    embedded = run_cli("export", town, "--out", tmp_path / "embedded", "--format", "x3d", "--embed-environment")
    assert embedded.returncode == 0 and sorted(p.name for p in (tmp_path / "embedded").iterdir()) == ["town.x3d"]
    assert etree.parse(str(tmp_path / "embedded" / "town.x3d")).find(".//Inline") is None


def test_an_inlined_environment_is_copied_with_the_files_it_reads(tmp_path):
    from lxml import etree

    (tmp_path / "world" / "parts").mkdir(parents=True)
    (tmp_path / "world" / "parts" / "shed.x3d").write_text('<X3D><Scene><Transform DEF="Shed" translation="4 0 0"><Shape>'
                                                        '<Appearance><ImageTexture url=\'"../tex/wood.png"\'/></Appearance><Box/></Shape></Transform></Scene></X3D>')
    (tmp_path / "world" / "tex").mkdir()
    (tmp_path / "world" / "tex" / "wood.png").write_bytes(b"\x89PNG not really")
    (tmp_path / "world" / "yard.x3d").write_text('<X3D><Scene><Inline url=\'"parts/shed.x3d"\'/></Scene></X3D>')
    (tmp_path / "yard.toml").write_text(SCENARIO.replace('"town.wrl"', '"world/yard.x3d"'))
    done = run_cli("export", tmp_path / "yard.toml", "--out", tmp_path / "out", "--format", "x3d")
    assert done.returncode == 0, done.stderr
    (folder,) = [p for p in (tmp_path / "out").iterdir() if p.is_dir()]
    copied = sorted(p.relative_to(folder).as_posix() for p in folder.rglob("*") if p.is_file())
    assert copied == ["parts/shed.x3d", "tex/wood.png", "yard.x3d"]
    placement = etree.parse(str(tmp_path / "out" / "yard.x3d")).find(".//Transform[@DEF='ENVIRONMENT']")
    assert placement.get("translation") == "0 0 2" and placement.get("rotation") == "0 1 0 1.5708"  # as the scenario places it


SOUP = st.sampled_from(["{", "}", "[", "]", "DEF", "USE", "PROTO", "EXTERNPROTO", "IS", "ROUTE", "TO", "NULL", "TRUE", "FALSE", "Transform",
                        "Shape", "Box", "Sphere", "Cylinder", "Cone", "IndexedFaceSet", "Coordinate", "Inline", "Switch", "LOD",
                        "children", "geometry", "coord", "point", "coordIndex", "size", "translation", "rotation", "scale", "url",
                        "whichChoice", "field", "SFFloat", "r", "1", "-1", "0.5", "1e308", "nan", "-0x1F", '"a"', '"', "#", "\n", "A", "B"])


@settings(max_examples=int(os.environ.get("VRMLGEN_FUZZ_EXAMPLES", 200)), deadline=None, derandomize=True)
@given(st.data())
def test_any_text_is_read_or_refused_with_a_scenario_error(tmp_path_factory, data):
    """Mutations of the test town (tokens dropped, repeated or replaced) and token soup: each file is
    either read into obstacles or refused with a ScenarioError naming it, never another exception."""
    tokens = TOWN_WRL.split(" ")
    for _ in range(data.draw(st.integers(0, 6))):
        k = data.draw(st.integers(0, len(tokens) - 1))
        how = data.draw(st.sampled_from(["drop", "repeat", "replace"]))
        tokens[k:k + 1] = [] if how == "drop" else [tokens[k]] * 2 if how == "repeat" else [data.draw(SOUP)]
    texts = {"town.wrl": " ".join(tokens), "soup.wrl": "#VRML V2.0 utf8\n" + " ".join(data.draw(st.lists(SOUP, max_size=40))),
             "town.x3d": TOWN_X3D.replace(*data.draw(st.sampled_from([('"4 3 4"', '"4 3"'), ('"0.7"', '"x"'), ("</Transform>", ""),
                                                                          ('USE="TowerShape"', 'USE="Nope"'), ('whichChoice="1"', 'whichChoice="9"'),
                                                                          ('"0 1 2 3 -1"', '"0 1 9 -1"'), ("<Scene>", "")])))}
    folder = tmp_path_factory.mktemp("soup")
    for name, text in texts.items():
        (folder / name).write_text(text)
        try:
            environment.load(folder / name, Placement(), [AGENT], set())
        except vrmlgen.ScenarioError as error:
            assert str(error).startswith(str(folder / name)), str(error)


def test_elevation_grids_and_extrusions_become_meshes_of_their_shape(tmp_path):
    (tmp_path / "g.wrl").write_text("""#VRML V2.0 utf8
DEF Mound Transform { translation 10 0 0 children Shape { geometry ElevationGrid { xDimension 3 zDimension 2 xSpacing 2 zSpacing 4
  height [ 0 1.5 0, 0 2 0 ] } } }
DEF Plinth Shape { geometry Extrusion { spine [ 0 -0.5 0, 0 1 0 ] scale [ 1 1, 0.5 0.5 ] } }
DEF Arch Shape { geometry Extrusion { crossSection [ 1 1, 1 -1, -1 -1, -1 1, 1 1 ] spine [ 0 0 0, 2 0 2, 4 0 0 ] } }
""")
    found = town_obstacles(tmp_path / "g.wrl")
    mound = found["Mound"].loaded_mesh.vertices + found["Mound"].center
    assert len(found["Mound"].loaded_mesh.faces) == 4 and mound.min(0) == pytest.approx((10, 0, 0)) and mound.max(0) == pytest.approx((14, 2, 4))
    plinth = found["Plinth"].loaded_mesh.vertices + found["Plinth"].center  # the default square, 2 x 2 at the bottom, 1 x 1 at the top
    assert plinth.min(0) == pytest.approx((-1, -0.5, -1)) and plinth.max(0) == pytest.approx((1, 1, 1))
    (piece,) = [p for p in environment.load(tmp_path / "g.wrl", Placement(), [AGENT], set())[0].pieces if p.name == "Plinth"]
    assert len(piece.faces) == 2 * 4 + 2 * 3  # four sides of two triangles, two capped squares
    assert len(found["Plinth"].loaded_mesh.faces) == 2 * 4, "open (its caps' fans hold triangles of no area): its caps, below and above the body, are no obstacle"
    arch = found["Arch"].loaded_mesh.vertices + found["Arch"].center  # a square section along a bent spine in the y = 0 plane
    assert arch[:, 1].min() == pytest.approx(-1) and arch[:, 1].max() == pytest.approx(1) and arch[:, 0].max() == pytest.approx(4 + 1 / math.sqrt(2))


def test_ground_bound_agents_stand_on_the_environments_ground(tmp_path):
    """A world modelled with its ground's top at y = 0 (a raised terrace whose top is at 1 m, a deck of
    one IndexedFaceSet at 2 m):
    each ground agent's centre goes to the surface under its start plus its radius; a free agent,
    and one where the world has no ground, keep their heights; the ground is then no obstacle."""
    (tmp_path / "yard.wrl").write_text("""#VRML V2.0 utf8
DEF Lawn Transform { translation 0 -0.05 0 children Shape { geometry Box { size 40 0.1 40 } } }
DEF Terrace Transform { translation 10 0.5 10 rotation 0 1 0 0.3 children Shape { geometry Box { size 6 1 6 } } }
DEF Deck Shape { geometry IndexedFaceSet { coord Coordinate { point [ -20 2 30, 20 2 30, 20 2 50, -20 2 50 ] } coordIndex [ 0 1 2 3 -1 ] } }
""")
    scenario = SCENARIO.replace('"town.wrl"', '"yard.wrl"').replace("translation = [0, 0, 2]\nyaw = 90", "translation = [0, 0, 0]\nyaw = 0")
    walkers = [("OnLawn", (-5, 0, -5), (5, 0, -5), ""), ("OnTerrace", (10, 1, 10), (11, 1, 10), ""), ("Flyer", (-5, 2, 5), (5, 2, 5), 'motion = "free"'),
               ("Outside", (60, 0.3, 0), (61, 0.3, 0), ""), ("OnDeck", (0, 2.1, 40), (2, 2.1, 40), "")]
    scenario = scenario.split("[[agents]]")[0] + "".join(
        f'[[agents]]\nname = "{n}"\nstart = {list(s)}\ngoal = {list(g)}\nradius = 0.3\n{extra}\n' for n, s, g, extra in walkers)
    (tmp_path / "yard.toml").write_text(scenario)
    loaded = vrmlgen.load_scenario(tmp_path / "yard.toml")
    heights = {a.name: (a.start[1], a.goal[1]) for a in loaded.agents}
    assert heights == {"OnLawn": (0.3, 0.3), "OnTerrace": (1.3, 1.3), "Flyer": (2, 2), "Outside": (0.3, 0.3), "OnDeck": pytest.approx((2.3, 2.3))}
    assert "Lawn" not in {o.name for o in loaded.obstacles} and "Terrace" in {o.name for o in loaded.obstacles}
    result = vrmlgen.simulate(loaded)
    assert result.positions[:, 0, 1] == pytest.approx(0.3) and result.metrics[0].reached


def test_the_ground_under_a_mesh_with_walls_seen_edge_on_is_found_without_a_floating_point_error():
    import trimesh

    from vrmlgen.environment.ground import surface
    from vrmlgen.environment.obstacles import mesh_part

    block = trimesh.creation.box((2, 1, 2)).apply_translation((0, 0.5, 0))  # its sides are seen edge-on from above
    piece = mesh_part("Block", np.asarray(block.vertices), np.asarray(block.faces), "block.wrl")
    with np.errstate(all="raise"):  # any 0/0 (or NaN compared) would raise
        assert surface(piece, 0.3, -0.4) == pytest.approx(1.0) and surface(piece, 1.5, 0) is None


def test_a_proto_instance_in_another_ones_field_keeps_its_own_field_values(tmp_path):
    (tmp_path / "nested.x3d").write_text("""<X3D><Scene>
  <ProtoDeclare name="Post"><ProtoInterface><field name="at" type="SFVec3f" value="0 0 0"/></ProtoInterface>
    <ProtoBody><Transform><IS><connect nodeField="translation" protoField="at"/></IS><Shape><Cylinder radius="0.2" height="2"/></Shape></Transform></ProtoBody>
  </ProtoDeclare>
  <ProtoDeclare name="Yard"><ProtoInterface><field name="things" type="MFNode"/></ProtoInterface>
    <ProtoBody><Group><IS><connect nodeField="children" protoField="things"/></IS></Group></ProtoBody>
  </ProtoDeclare>
  <ProtoInstance name="Yard"><fieldValue name="things">
    <ProtoInstance name="Post" DEF="Post1"><fieldValue name="at" value="3 0 4"/></ProtoInstance>
  </fieldValue></ProtoInstance>
</Scene></X3D>""")
    assert town_obstacles(tmp_path / "nested.x3d")["Post1"].center == pytest.approx((3, 0, 4))
