"""Worlds that look right (issue 11): lights that leave no face black, an overview that frames the
whole run for any window shape without buildings hiding the agents, meshes on the ground, paths
clear of it. Checked by projection with scipy's rotations and by screenshots of Castle
(view3dscene) and X_ITE, read with OpenCV."""

import json
import math
import os
import shutil
import subprocess

import cv2
import numpy as np
import pytest
from lxml import etree
from scipy.spatial.transform import Rotation

import vrmlgen
from vrmlgen.scenario import from_dict
from vrmlgen.world import framing
from vrmlgen.writers import export

from .support import EXAMPLES, ROOT
from .validators import require_tool

PROBE = ROOT / "tests" / "viewers" / "probe.mjs"
# four agents in unmistakable colours in lanes 4 m apart (never within each other's sensor), from
# one end of the street to the other; buildings in front of them as seen from +Z
AGENT_COLOURS = {"Red": (0.9, 0.1, 0.1), "Green": (0.1, 0.75, 0.1), "Blue": (0.1, 0.2, 0.95), "Cyan": (0.0, 0.75, 0.75)}
LANES = {"Red": (-18, -8), "Green": (18, -4), "Blue": (-18, 4), "Cyan": (18, 8)}
SHAPES = {"4:3": (640, 480), "16:9": (800, 450), "1:1": (480, 480), "9:16": (360, 640)}


@pytest.fixture(scope="module")
def crossing(tmp_path_factory):
    agents = [{"name": n, "start": [x, 0.8, z], "goal": [-x, 0.8, z], "radius": 0.8, "sensor_radius": 1.0, "max_speed": 2.0,
               "color": list(AGENT_COLOURS[n])} for n, (x, z) in LANES.items()]
    buildings = [{"type": "box", "name": f"House{k}", "center": [x, 3.0, 11.5], "size": [5.0, 6.0, 3.0], "color": [0.6, 0.6, 0.6]}
                 for k, x in enumerate((-18, -6, 6, 18))]
    data = {"world": {"name": "crossing", "duration": 30.0, "time_step": 0.1, "ground": [50.0, 30.0]}, "agents": agents,
            "obstacles": buildings}
    folder = tmp_path_factory.mktemp("looks")
    path = folder / "crossing.json"
    path.write_text(json.dumps(data))
    scenario = vrmlgen.load_scenario(path)
    result = vrmlgen.simulate(scenario)
    world = vrmlgen.build_world(scenario, result, sensors=False, paths=False)
    return scenario, result, world, {ext: export(world, folder / f"crossing.{ext}") for ext in ("wrl", "x3d")}


def viewpoint(world, name):
    node = _find(world.nodes, name)
    return np.asarray(node.fields["position"].data, float), np.asarray(node.fields["orientation"].data, float), node.fields["fieldOfView"].data


def projected(points, position, orientation, fov, width, height):
    """Window coordinates in [-1, 1] of `points` seen from the viewpoint, with X3D's rule: the
    field of view is the smaller of the two angles."""
    view = Rotation.from_rotvec(orientation[:3] / np.linalg.norm(orientation[:3]) * orientation[3]).inv().apply(points - position)
    depth = -view[:, 2]
    assert (depth > 0).all()
    t = math.tan(fov / 2)
    tx, ty = (t * width / height, t) if width >= height else (t, t * height / width)
    return np.column_stack([view[:, 0] / depth / tx, view[:, 1] / depth / ty])


def test_fit_of_a_unit_cube_by_hand():
    position, distance = framing.fit((-0.5, -0.5, -0.5), (0.5, 0.5, 0.5), (0, 0, 1), (0, 1, 0))
    expected = 1.05 * (0.5 + 0.5 / math.tan(math.pi / 8))  # the nearest corner, 0.5 closer, 0.5 off the axis
    assert distance == pytest.approx(expected) and position == pytest.approx((0, 0, expected))


def test_hidden_share_by_hand():
    box = np.array([[[-1.0, -1.0, 4.0], [1.0, 1.0, 6.0]]])
    points = np.array([[0.0, 0.0, 10.0], [5.0, 0.0, 10.0], [0.0, 0.0, 3.0]])  # behind the box, beside it, before it
    assert framing.hidden_share((0.0, 0.0, 0.0), points, box) == pytest.approx(1 / 3)


@pytest.mark.parametrize("example", ["paper_fig10", "avoidance_road", "city_blocks", "u_trap"])
@pytest.mark.parametrize("shape", SHAPES)
def test_overview_and_top_frame_the_whole_run(example, shape):
    scenario = vrmlgen.load_scenario(EXAMPLES / f"{example}.toml")
    result = vrmlgen.simulate(scenario)
    world = vrmlgen.build_world(scenario, result)
    points = result.positions.reshape(-1, 3)
    for name in ("VP_OVERVIEW", "VP_TOP"):
        xy = projected(points, *viewpoint(world, name), *SHAPES[shape])
        assert np.abs(xy).max() <= 1.0, f"{name} loses agents at {shape}: {np.abs(xy).max():.3f}"


def test_a_long_wall_counts_in_the_run_box_by_its_corners_not_its_bounding_sphere():
    from vrmlgen.world.build import _scene_box

    # a wall 20 m long, 2 m tall, 0.2 m thick along x (its bounding sphere: radius 10.05, which
    # would reach 10 m above and across it); one body of radius 0.5 walking from z = 5 to z = 6
    scenario = from_dict({"world": {"duration": 1}, "obstacles": [{"type": "wall", "name": "W", "start": [-10, 0, 0], "end": [10, 0, 0], "height": 2, "thickness": 0.2}],
                          "agents": [{"name": "A", "start": [0, 0, 5], "goal": [0, 0, 6]}]})
    low, high = _scene_box(scenario, vrmlgen.simulate(scenario))
    assert low == pytest.approx((-10, -0.5, -0.1)) and high[:2] == pytest.approx((10, 2)) and 5.5 < high[2] < 6.5


def test_the_overview_looks_over_the_buildings(crossing):
    scenario, result, world, _ = crossing
    position, orientation, _ = viewpoint(world, "VP_OVERVIEW")
    from vrmlgen.world.build import _occluders

    assert framing.hidden_share(position, result.positions.reshape(-1, 3), _occluders(scenario)) <= framing.HIDDEN_SHARE
    low_from_front = (0.0, 5.0, 45.0)  # what the old overview was like: low, from +Z
    assert framing.hidden_share(low_from_front, result.positions.reshape(-1, 3), _occluders(scenario)) > 0.05


def test_the_follow_view_stays_behind_its_agent(crossing):
    _, result, world, _ = crossing
    position, orientation, _ = viewpoint(world, "VP_FOLLOW")
    look = Rotation.from_rotvec(orientation[:3] / np.linalg.norm(orientation[:3]) * orientation[3]).apply((0.0, 0.0, -1.0))
    assert position[0] < 0 and look[0] > 0.8 and look[1] < 0  # behind (-X of a body facing +X), looking forward and down
    routes = {(r.from_node, r.to_node, r.to_field) for r in world.routes}
    assert ("Red_ROT", "Red_FOLLOW", "set_rotation") in routes and ("Red_POS", "Red_FOLLOW", "set_translation") in routes


def test_meshes_stand_on_the_ground_and_paths_lie_above_it():
    scenario = vrmlgen.load_scenario(EXAMPLES / "avoidance_road.toml")
    result = vrmlgen.simulate(scenario)
    world = vrmlgen.build_world(scenario, result)
    car = scenario.agents[0]
    body = _find(world.nodes, "Car1_BODY").fields["children"][0]
    s, foot = body.fields["scale"].data[0], body.fields["translation"].data[1]
    lowest = car.start[1] + foot + s * car.loaded_mesh.vertices[:, 1].min()
    assert lowest == pytest.approx(scenario.world.ground_level, abs=1e-9)
    geometry = _find(world.nodes, "Car1_SHAPE").fields["geometry"]
    assert "normal" not in geometry.fields and geometry.fields["creaseAngle"].data == pytest.approx(0.5)
    path = _find(world.nodes, "Car1_PATH").fields["geometry"].fields["coord"].fields["point"].data
    assert path[:, 1].min() >= scenario.world.ground_level + 0.02 - 1e-12


def _find(nodes, name):
    for node in nodes:
        if getattr(node, "DEF", None) == name:
            return node
        for value in getattr(node, "fields", {}).values():
            children = value if isinstance(value, list) else [value] if hasattr(value, "fields") else []
            found = _find(children, name)
            if found is not None:
                return found
    return None


# ---- screenshots ------------------------------------------------------------------------------

def castle_shot(world_file, t, size, png):
    require_tool("view3dscene")
    if shutil.which("xvfb-run") is None:
        pytest.fail("xvfb-run is not installed (tests/setup.sh installs it)") if os.environ.get("CI") else pytest.skip("no xvfb-run")
    config = png.parent / f"{png.stem}-config"
    config.mkdir()
    subprocess.run(["xvfb-run", "-a", "-s", "-screen 0 1280x1024x24", "view3dscene", str(world_file), "--geometry", f"{size[0]}x{size[1]}",
                    "--screenshot", str(t), str(png)], env={**os.environ, "XDG_CONFIG_HOME": str(config)}, capture_output=True,
                   timeout=180, check=True)
    return cv2.imread(str(png))[:, :, ::-1] / 255.0


def xite_shot(world_file, t, size, png):
    if shutil.which("node") is None or not (PROBE.parent / "node_modules").is_dir():
        pytest.fail("the browser probe is not installed") if os.environ.get("CI") else pytest.skip("no browser probe")
    done = subprocess.run(["node", str(PROBE), "xite", str(world_file), "--origin", "start", "--at", str(t), "--size", f"{size[0]}x{size[1]}",
                           "--screenshot", str(png)], capture_output=True, text=True, timeout=300, cwd=PROBE.parent)
    assert done.returncode == 0, done.stderr[-2000:]
    assert json.loads(done.stdout)["loaded"]
    return cv2.imread(str(png))[:, :, ::-1] / 255.0


def agent_pixels(image, colour) -> int:
    """Pixels of an agent's hue: its direction in RGB within a few degrees, and lit."""
    c = np.asarray(colour) / np.linalg.norm(colour)
    norm = np.linalg.norm(image, axis=2)
    cosine = (image @ c) / np.maximum(norm, 1e-9)
    return int(((cosine > 0.995) & (norm > 0.2)).sum())


@pytest.mark.parametrize("viewer", ["castle", "xite"])
@pytest.mark.parametrize("shape", ["4:3", "16:9"])
def test_screenshots_show_every_agent_and_no_black_face(crossing, tmp_path, viewer, shape):
    scenario, result, world, files = crossing
    shot = castle_shot if viewer == "castle" else xite_shot
    for t in (0.0, float(result.times[-1]) - 0.05):
        image = shot(files["wrl" if viewer == "castle" else "x3d"], t, SHAPES[shape], tmp_path / f"{viewer}-{t:g}.png")
        black = (image.max(axis=2) < 0.06).mean()
        assert black < 0.001, f"{viewer} at {shape}, t = {t}: {black:.2%} of the picture is black"
        for name, colour in AGENT_COLOURS.items():
            assert agent_pixels(image, colour) >= 12, f"{viewer} at {shape}, t = {t}: agent {name} not seen"


def test_cielab_by_hand():
    from vrmlgen.world import palette

    assert palette.lab((1.0, 1.0, 1.0)) == pytest.approx((100.0, 0.0, 0.0), abs=0.05)
    assert palette.lab((1.0, 0.0, 0.0)) == pytest.approx((53.24, 80.09, 67.20), abs=0.05)  # sRGB red, the textbook value


def test_a_detection_colour_like_a_colour_of_the_scene_is_replaced(tmp_path):
    from vrmlgen.world import palette

    data = {"agents": [{"name": "A", "start": [-3, 0.5, 0], "goal": [3, 0.5, 0], "color": [0.8, 0.5, 1.0]},  # the default SSD purple
                       {"name": "B", "start": [3, 0.5, 0.3], "goal": [-3, 0.5, 0.3]}], "world": {"duration": 8.0}}
    scenario = vrmlgen.scenario.from_dict(data)
    spd, ssd, agent = palette.detection_colors(scenario)
    assert spd == (1.0, 1.0, 0.0) and ssd == palette.OKABE_ITO[0]  # orange: the first Okabe-Ito colour apart from all of them
    # the agent colour's default is that orange too: taken, so another Okabe-Ito colour apart from all the others
    assert agent in palette.OKABE_ITO[1:]
    assert palette.delta_e(agent, [(0.8, 0.5, 1.0), (0.2, 0.4, 1.0), spd, ssd]).min() >= palette.MIN_DELTA_E
    world = vrmlgen.build_world(scenario, vrmlgen.simulate(scenario))
    values = _find(world.nodes, "A_COL").fields["keyValue"].data
    assert any(tuple(v) == pytest.approx(agent) for v in values)  # A met B: shown in the agent colour, not its own purple


def test_hidden_share_matches_every_box_tested():
    rng = np.random.default_rng(4)
    low = np.column_stack([rng.uniform(-30, 30, 300), np.zeros(300), rng.uniform(-30, 30, 300)])
    boxes = np.stack([low, low + rng.uniform(0.5, 6, (300, 3))], axis=1)
    points = np.column_stack([rng.uniform(-35, 35, 400), rng.uniform(0, 2, 400), rng.uniform(-35, 35, 400)])
    for camera in ((0.0, 40.0, 60.0), (50.0, 70.0, 0.0), (0.0, 120.0, 0.0)):
        hidden = []
        for p in points:  # the plain slab test of one segment against every box
            d = p - np.asarray(camera)
            with np.errstate(divide="ignore", invalid="ignore"):
                t1, t2 = (boxes[:, 0] - camera) / d, (boxes[:, 1] - camera) / d
            enter = np.nan_to_num(np.minimum(t1, t2), nan=-np.inf).max(axis=1)
            leave = np.nan_to_num(np.maximum(t1, t2), nan=np.inf).min(axis=1)
            hidden.append(((leave >= np.maximum(enter, 0)) & (enter < 1 - 1e-9)).any())
        assert framing.hidden_share(camera, points, boxes) == pytest.approx(np.mean(hidden))
        assert 0 < np.mean(hidden) < 1


def page_shot(page_file, png):
    if shutil.which("node") is None or not (PROBE.parent / "node_modules").is_dir():
        pytest.fail("the browser probe is not installed") if os.environ.get("CI") else pytest.skip("no browser probe")
    done = subprocess.run(["node", str(PROBE), "page", str(page_file), "--window", "670x500", "--screenshot", str(png)],
                          capture_output=True, text=True, timeout=300, cwd=PROBE.parent)
    assert done.returncode == 0 and json.loads(done.stdout)["loaded"], done.stderr[-2000:]
    return cv2.imread(str(png))[:, :, ::-1] / 255.0


def ground_colour(image) -> np.ndarray:
    """The commonest colour of the image's middle (the ground the overview looks down on, lit by
    the sun from above; the background's gradient lies round it)."""
    h, w, _ = image.shape
    middle = image[h // 3 : 2 * h // 3, w // 3 : 2 * w // 3]
    colours, counts = np.unique((middle.reshape(-1, 3) * 255).round().astype(int) // 4, axis=0, return_counts=True)
    return colours[np.argmax(counts)] * 4 / 255.0


def test_the_three_viewers_agree_on_brightness(tmp_path):
    scenario = vrmlgen.load_scenario(EXAMPLES / "paper_fig10.toml")
    world = vrmlgen.build_world(scenario, vrmlgen.simulate(scenario))
    files = {ext: export(world, tmp_path / f"w.{ext}") for ext in ("wrl", "x3d", "html")}
    grounds = {"castle": ground_colour(castle_shot(files["wrl"], 1.0, (640, 400), tmp_path / "c.png")),
               "xite": ground_colour(xite_shot(files["x3d"], 1.0, (640, 400), tmp_path / "x.png")),
               "x3dom": ground_colour(page_shot(files["html"], tmp_path / "d.png"))}
    lit = np.asarray(scenario.world.ground_color)
    for viewer, colour in grounds.items():  # the ground's own hue, lit: neither washed out nor dark
        assert np.dot(colour, lit) / np.linalg.norm(colour) / np.linalg.norm(lit) > 0.995, (viewer, colour)
    brightness = {viewer: float(colour.sum()) for viewer, colour in grounds.items()}
    assert max(brightness.values()) / min(brightness.values()) < 1.3, grounds


def test_crowds_share_light_bodies_and_draw_no_sensors_or_paths(tmp_path):
    def world(n):
        agents = [{"name": f"A{k}", "start": [k * 1.5 - 200, 0.5, -5], "goal": [k * 1.5 - 200, 0.5, 5], "radius": 0.5,
                   "sensor_radius": 0.6} for k in range(n)]
        agents[1]["start"][0], agents[1]["goal"][0] = -199.0, -196.0  # 1 m from A0 (sensors of 0.6 m overlap), then away
        scenario = from_dict({"world": {"duration": 2.0, "ground": [400.0, 20.0]}, "agents": agents})
        return etree.parse(str(export(vrmlgen.build_world(scenario, vrmlgen.simulate(scenario)), tmp_path / f"w{n}.x3d")))

    few, crowd = world(3), world(250)
    # few: real spheres from one DEF'd Sphere (A0's and A1's own Shapes, A2's shared one); one sensor
    # Shape for the three; a path each
    assert [s.get("DEF") or s.get("USE") for s in few.xpath("//Shape/Sphere[not(@radius='0.6')]")] == ["BODY_SPHERE"] * 3
    assert len(few.xpath("//Shape[@DEF='SENSOR']/Sphere[@radius='0.6']")) == 1 and len(few.xpath("//Transform/Shape[@USE='SENSOR']")) == 2
    assert few.xpath("//Shape[@DEF='A0_PATH']")
    # a crowd: one icosphere of 80 faces on the body's radius, no sensors, no paths
    sphere = crowd.xpath("//IndexedFaceSet[@DEF='BODY_SPHERE']")
    assert len(sphere) == 1 and len(crowd.xpath("//IndexedFaceSet[@USE='BODY_SPHERE']")) == 2 and not crowd.xpath("//Sphere")
    points = np.array(sphere[0].find("Coordinate").get("point").replace(",", " ").split(), float).reshape(-1, 3)
    assert len(sphere[0].get("coordIndex").split()) == 80 * 4 and np.linalg.norm(points, axis=1) == pytest.approx(0.5, abs=1e-4)
    assert not crowd.xpath("//*[contains(@DEF, '_PATH') or contains(@DEF, 'SENSOR')]")
    # the two that see each other change colour: Shapes of their own; the 248 others share one
    assert {m.get("DEF") for m in crowd.xpath("//Material[@DEF]")} == {"A0_MAT", "A1_MAT"}
    assert len(crowd.xpath("//Transform/Shape[@USE='BODY']")) == 247 and len(crowd.xpath("//ColorInterpolator")) == 2
    # spheres do not turn; only the followed one keeps its heading, for the follow view
    assert [r.get("DEF") for r in crowd.xpath("//OrientationInterpolator")] == ["A0_ROT"]
    assert {(r.get("fromNode"), r.get("toNode")) for r in crowd.xpath("//ROUTE[@fromNode='A0_ROT']")} == {("A0_ROT", "A0_FOLLOW")}
