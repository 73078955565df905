"""`build_world`: a scenario and its simulation as one encoding-neutral World.

Python decides everything here (geometry, keyframes, colours, names, routes); the writers only
format it.
"""

from __future__ import annotations

import hashlib
import math
from pathlib import Path

import numpy as np

from .. import __version__
from ..scenario.model import (Agent, BoxObstacle, CylinderObstacle, MeshObstacle, PlaneObstacle, Scenario,
                              SphereObstacle, WallObstacle)
from ..sim.obstacles import bound_of, center_of
from ..sim.result import SimResult
from . import animate, framing, palette, scripts
from .model import CROWD_AGENTS, EnvironmentView, Node, Route, Shared, World
from .names import Namer

GLOBAL_NAMES = ("CLOCK", "CLOCK_START", "TICK", "VP_OVERVIEW", "VP_TOP", "VP_FOLLOW", "GROUND", "WORLD_INFO", "NAV", "SCENE", "SUN", "SKY_LIGHT",
                "ENVIRONMENT")
# a sun from above one side and a weaker light of the sky from the other, with soft ambient light:
# every face gets some light whichever way it turns (no headlight, so faces seen edge-on are not black)
SUN = {"direction": (-0.35, -1.0, -0.5), "intensity": 0.8, "ambientIntensity": 0.25, "color": (1.0, 0.97, 0.9)}
SKY_LIGHT = {"direction": (0.45, -0.35, 0.6), "intensity": 0.35, "ambientIntensity": 0.0, "color": (0.85, 0.9, 1.0)}
# a sky from blue overhead to pale at the horizon, and beyond the ground's edge a haze that greys
# downwards (its horizon colour just above the horizon: at exactly 90 degrees X_ITE leaves gaps)
BACKGROUND = {"skyColor": [(0.33, 0.53, 0.82), (0.78, 0.86, 0.95)], "skyAngle": [math.pi / 2],
              "groundColor": [(0.6, 0.66, 0.72), (0.78, 0.86, 0.95)], "groundAngle": [1.5]}
CREASE_ANGLE = 0.5  # rad (29 degrees)
FLOOR_COLOR = (0.82, 0.8, 0.76)  # a walkable area drawn as the ground
POSITION_TOLERANCE, CROWD_POSITION_TOLERANCE = 1e-3, 1e-2  # m: keyframe tolerance of small worlds and of crowds
CROWD_BODY = {"subdivisions": 1, "sections": 12}  # a crowd's spheres: icospheres of 80 faces; cylinders: 12-sided prisms
LARGE_CROWD_AGENTS, LARGE_CROWD_BODY = 2000, {"subdivisions": 0, "sections": 8}  # from 2000 agents: icosahedra, 8-sided prisms
PATH_LIFT = 0.02  # m: trajectories drawn at least this far above the ground's top face
INLINE_FORMATS = {".wrl": ("wrl", "x3dv"), ".x3dv": ("x3dv",), ".x3d": ("x3d",)}  # the encodings that Inline an environment's file


def build_world(scenario: Scenario, result: SimResult, *, colors: str | None = None, loop: bool = True,
                sensors: bool | None = None, paths: bool | None = None, position_tolerance: float | None = None,
                heading_tolerance: float = 0.5, follow: str | None = None, floor=None) -> World:
    """The World of a simulated scenario (or of imported trajectories: `vrmlgen.trajectories`).

    colors: "baked" (step ColorInterpolators, every viewer) or "live" (a sphere-sensor Script per
    agent, viewers that run scripts); default the scenario's `response.mode`.
    position_tolerance (m) and heading_tolerance (degrees) bound the keyframe reduction (0 keeps
    every frame; default POSITION_TOLERANCE); sensors and paths draw the sensor spheres and the
    trajectories (default: below CROWD_AGENTS agents). `floor`: (vertices (V, 3), faces (F, 3)) of
    a walkable area drawn as the ground instead of the ground box. An agent with frames
    (`result.frames`) is in the world only within them: its Transform's scale is
    `animate.HIDDEN_SCALE` before and after.

    A crowd (CROWD_AGENTS or more) is drawn for software-rendered pages: keyframes within
    CROWD_POSITION_TOLERANCE, low-polygon bodies (lower still from LARGE_CROWD_AGENTS), and spheres that do not turn (only the followed
    one keeps its heading, for the follow view).
    """
    colors = colors or scenario.response.mode
    crowd = len(scenario.agents) >= CROWD_AGENTS
    low_poly = (LARGE_CROWD_BODY if len(scenario.agents) >= LARGE_CROWD_AGENTS else CROWD_BODY) if crowd else None
    sensors, paths = not crowd if sensors is None else sensors, not crowd if paths is None else paths
    if position_tolerance is None:
        position_tolerance = CROWD_POSITION_TOLERANCE if crowd else POSITION_TOLERANCE
    namer = Namer(GLOBAL_NAMES)
    agent_defs = [namer.base(a.name) for a in scenario.agents]
    obstacle_defs = [namer.base(o.name) for o in scenario.obstacles]
    shared = Shared(namer)  # bodies and sensors of the same shape drawn from one geometry
    times, duration = result.times, float(result.times[-1])
    routes: list[Route] = []
    stats = {"position_keys": [0, 0], "heading_keys": [0, 0], "color_keys": [0, 0]}

    def animate_field(interpolator: str, def_: str, keys: animate.Keys, target: str | None, target_field: str, stat: str, into=routes):
        """The interpolator `def_` driven by CLOCK and routed to `target` (if any)."""
        stats.setdefault(stat, [0, 0])[0] += len(times)
        stats[stat][1] += len(keys.key)
        into.append(Route("CLOCK", "fraction_changed", def_, "set_fraction"))
        if target:
            into.append(Route(def_, "value_changed", target, target_field))
        return Node(interpolator, def_, key=keys.key, keyValue=keys.value)

    nodes = _environment(scenario, result, floor)
    scene: list = []
    stand_in_nodes, stand_in_routes = [], []  # baked colours where live scripts cannot run
    dynamic = {name: k for k, name in enumerate(result.dynamic_names)}
    tracks = animate.position_keys(times, result.obstacle_positions, position_tolerance)
    for obstacle, def_ in zip(scenario.obstacles, obstacle_defs):
        if obstacle.from_environment:  # drawn by the environment
            continue
        scene.append(_obstacle_node(obstacle, def_))
        if obstacle.name in dynamic:
            keys = tracks[dynamic[obstacle.name]]
            scene.append(animate_field("PositionInterpolator", f"{def_}_POS", keys, def_, "set_translation", "position_keys"))

    detection = palette.detection_colors(scenario)  # SPD, SSD, agent
    colours = np.array([[a.color for a in scenario.agents]] + [[c] * len(scenario.agents) for c in detection])
    states = palette.detection_states(result, scenario.response.agents)  # indices into colours
    frames = result.spans()
    all_pos_keys = animate.position_keys(times, result.positions, position_tolerance, frames)
    followed = [a.name for a in scenario.agents].index(follow) if follow else 0
    turning = {a for a, agent in enumerate(scenario.agents) if not (crowd and agent.shape == "sphere")}  # a sphere's turning is not seen
    headed = sorted(turning | {followed})  # the agents whose headings are keyed: the turning ones and the followed one
    all_rot_keys = dict(zip(headed, animate.heading_keys(times, result.headings[:, headed], math.radians(heading_tolerance), frames[headed])))
    for a, (agent, def_) in enumerate(zip(scenario.agents, agent_defs)):
        pos_keys, rot = all_pos_keys[a], all_rot_keys.get(a)
        turns = a in turning
        changes = bool(np.any(states[:, a] != states[0, a]))
        own = changes or colors == "live" or not crowd  # a Material of its own: for interpolators, scripts, or a user's routes
        body = _body(agent, def_, scenario.world.ground_level, shared, low_poly, colours[states[0, a], a], own)
        first, last = map(int, frames[a])
        always = first == 0 and last == len(times) - 1
        scene.append(_agent_node(agent, def_, body, turns, sensors, shared, None if always or first == 0 else (animate.HIDDEN_SCALE,) * 3))
        scene.append(animate_field("PositionInterpolator", f"{def_}_POS", pos_keys, def_, "set_translation", "position_keys"))
        if not always:  # in the world only within its frames: shrunk out of sight before and after
            vis = animate.visibility_keys(times, first, last)
            scene.append(animate_field("PositionInterpolator", f"{def_}_VIS", vis, def_, "set_scale", "visibility_keys"))
        if turns or a == followed:
            rot = animate.Keys(rot.key, np.column_stack([np.zeros_like(rot.value), np.ones_like(rot.value), np.zeros_like(rot.value), rot.value]))
            scene.append(animate_field("OrientationInterpolator", f"{def_}_ROT", rot, f"{def_}_BODY" if turns else None, "set_rotation", "heading_keys"))
        if changes:  # a colour that never changes is the Material's own
            col = animate.step_keys(times, states[:, a], colours[:, a])
            if colors == "baked":
                scene.append(animate_field("ColorInterpolator", f"{def_}_COL", col, f"{def_}_MAT", "set_diffuseColor", "color_keys"))
            else:
                stand_in_nodes.append(animate_field("ColorInterpolator", f"{def_}_COL", col, f"{def_}_MAT", "set_diffuseColor", "color_keys", stand_in_routes))
        if paths:
            lifted = pos_keys.value.copy()
            lifted[:, 1] = np.maximum(lifted[:, 1], scenario.world.ground_level + PATH_LIFT)
            scene.append(_path_node(def_, lifted, agent.color))

    live = []  # Script nodes stay at the root, where `World.without_scripts` finds them
    if colors == "live":
        for a in range(len(agent_defs)):
            script, script_routes = scripts.sensor_script(scenario, a, agent_defs, obstacle_defs, dynamic, detection)
            live.append(script)
            routes += script_routes

    first, agent = agent_defs[followed], scenario.agents[followed]
    position, orientation = framing.follow(agent.radius)
    scene.append(Node("Transform", f"{first}_FOLLOW", translation=agent.start, rotation=(0.0, 1.0, 0.0, float(result.headings[0, followed])), children=[
        Node("Viewpoint", "VP_FOLLOW", description=f"Following {agent.name}", position=position, orientation=orientation,
             fieldOfView=framing.FIELD_OF_VIEW)]))
    routes.append(Route(f"{first}_POS", "value_changed", f"{first}_FOLLOW", "set_translation"))
    routes.append(Route(f"{first}_ROT", "value_changed", f"{first}_FOLLOW", "set_rotation"))

    view = None
    if scenario.loaded_environment is not None:
        defs = dict(zip((o.name for o in scenario.obstacles), obstacle_defs))
        inline, view = environment_view(scenario.loaded_environment, scenario.world.environment_placement,
                                        lambda name: defs.get(name) or namer.base(name))
        nodes.append(inline)
    nodes.append(Node("Transform", "SCENE", children=scene))
    nodes.append(Node("TimeSensor", "CLOCK", cycleInterval=duration, loop=loop))
    clock_start, clock_routes = scripts.clock_start()
    nodes += clock_start + live
    routes += clock_routes
    meta = {"title": scenario.name, "generator": f"vrmlgen {__version__}", "description": f"{len(scenario.agents)} agents, {len(scenario.obstacles)} obstacles, {duration:g} s"}
    return World(title=scenario.name, nodes=nodes, routes=routes, meta=meta, stats=stats, duration=duration,
                 stand_ins=(stand_in_nodes, stand_in_routes), agents=len(scenario.agents), environment=view,
                 tolerance=position_tolerance)


def file_world(path) -> World:
    """A World that shows an existing world file as it is (an Inline of it, or its shapes where the
    encoding cannot read it): what `vrmlgen marker bake WORLD` anchors."""
    from ..environment import world_file
    from ..scenario.model import Placement

    environment, namer = world_file(path), Namer(GLOBAL_NAMES)
    inline, view = environment_view(environment, Placement(), namer.base)
    title = Path(path).name.split(".")[0]
    nodes = [Node("WorldInfo", "WORLD_INFO", title=title, info=[f"generator: vrmlgen {__version__}", f"{Path(path).name}, anchored"]), inline,
             Node("TimeSensor", "CLOCK", cycleInterval=1.0, loop=True)]  # the pages' player keeps time by it
    return World(title=title, nodes=nodes, routes=[], meta={"title": title, "generator": f"vrmlgen {__version__}"}, duration=1.0, environment=view)


def environment_view(environment, place, def_of) -> tuple[Node, EnvironmentView]:
    """The ENVIRONMENT node that Inlines the environment's file under its placement `place`
    (translation, up axis and yaw, scale), and the view with that file (and those it reads) to copy beside the
    world, under a folder named by their contents, and the shapes to embed instead (`def_of(name)`:
    their DEF names). A file outside the environment's folder cannot keep its place beside the
    world: then no encoding Inlines it."""
    from ..environment import placement

    root = environment.path.resolve().parent
    try:
        relative = [f.resolve().relative_to(root).as_posix() for f in environment.files]
    except ValueError:
        relative = None
    data = [f.read_bytes() for f in environment.files]
    digest = hashlib.sha256(b"".join(hashlib.sha256(d).digest() for d in data)).hexdigest()[:12]
    folder = f"environment-{digest}"
    formats = INLINE_FORMATS.get(environment.encoding, ()) if relative is not None else ()
    inline = Node("Transform", "ENVIRONMENT", translation=place.translation, rotation=placement.axis_angle(place), scale=(place.scale,) * 3,
                  children=[Node("Inline", url=[f"{folder}/{relative[0]}"] if relative else [])])
    embedded = Node("Transform", "ENVIRONMENT", children=[_obstacle_node(o, def_of(o.name)) for o in environment.drawn()])
    files = {f"{folder}/{name}": d for name, d in zip(relative, data)} if formats else {}
    return inline, EnvironmentView(formats, files, embedded, environment.extent())


def _scene_box(scenario: Scenario, result: SimResult) -> tuple[np.ndarray, np.ndarray]:
    """The bounding box of the whole run: every agent over every frame and every bounded
    obstacle (a static one by its axis-aligned box, a moving one along its track); planes and the
    drawn ground do not count."""
    radius = np.array([a.radius for a in scenario.agents])
    points = [result.positions.min(axis=0), result.positions.max(axis=0)]  # each agent's extremes over the run
    radii = [radius, radius]
    dynamic = {name: k for k, name in enumerate(result.dynamic_names)}
    for o in scenario.obstacles:
        if o.name in dynamic and math.isfinite(bound_of(o)):
            points.append(result.obstacle_positions[:, dynamic[o.name]])
            radii.append(np.full(len(points[-1]), bound_of(o)))
    boxes = _occluders(scenario)
    points.append(boxes.reshape(-1, 3))
    radii.append(np.zeros(len(points[-1])))
    return framing.bounding_box(np.concatenate(points), np.concatenate(radii))


def _occluders(scenario: Scenario) -> np.ndarray:
    """(M, 2, 3) axis-aligned boxes round the static bounded obstacles: what can hide an agent
    (a box or a wall by its turned corners, the others by their bounding sphere)."""
    boxes = []
    for o in scenario.obstacles:
        o = o.as_box() if isinstance(o, WallObstacle) else o
        if o.motion is not None or not math.isfinite(bound_of(o)):
            continue
        center = center_of(o)
        if isinstance(o, BoxObstacle):
            c, s = abs(math.cos(o.yaw)), abs(math.sin(o.yaw))
            half = np.array([c * o.size[0] + s * o.size[2], o.size[1], s * o.size[0] + c * o.size[2]]) / 2
        else:
            half = np.full(3, bound_of(o))
        boxes.append((center - half, center + half))
    return np.array(boxes, float).reshape(-1, 2, 3)


def _environment(scenario: Scenario, result: SimResult, floor=None) -> list:
    world = scenario.world
    low, high = _scene_box(scenario, result)
    over_position, over_orientation = framing.overview(low, high, result.positions, _occluders(scenario))
    top_position, top_orientation = framing.top(low, high)
    grounded = scenario.loaded_environment is not None and scenario.loaded_environment.has_ground
    return [
        Node("WorldInfo", "WORLD_INFO", title=scenario.name, info=[f"generator: vrmlgen {__version__}", "simulated with SPD/SSD detection and repulsive fields"]),
        Node("NavigationInfo", "NAV", type=["EXAMINE", "ANY"], speed=max(1.0, float(np.linalg.norm(high - low)) / 20), headlight=False),
        Node("Background", **BACKGROUND),
        Node("DirectionalLight", "SUN", **_light(SUN)),
        Node("DirectionalLight", "SKY_LIGHT", **_light(SKY_LIGHT)),
        Node("Viewpoint", "VP_OVERVIEW", description="Overview", position=over_position, orientation=over_orientation, fieldOfView=framing.FIELD_OF_VIEW),
        Node("Viewpoint", "VP_TOP", description="Top", position=top_position, orientation=top_orientation, fieldOfView=framing.FIELD_OF_VIEW),
    ] + ([] if grounded else [_ground(world, floor)])  # an environment's own ground stands in for it


def _ground(world, floor) -> Node:
    """The ground box (its top at `world.ground_level`), or the `floor` (a walkable area) in its place."""
    if floor is None:
        w, d = world.ground
        return Node("Transform", "GROUND", translation=(0.0, world.ground_level - 0.005, 0.0), children=[
            Node("Shape", appearance=_appearance(None, world.ground_color), geometry=Node("Box", size=(w, 0.01, d)))])
    vertices, faces = floor
    return Node("Transform", "GROUND", translation=(0.0, world.ground_level, 0.0), children=[
        Node("Shape", appearance=_appearance(None, FLOOR_COLOR), geometry=Node(
            "IndexedFaceSet", coordIndex=_face_index(faces), solid=False, creaseAngle=CREASE_ANGLE, coord=Node("Coordinate", point=vertices)))])


def _light(light: dict) -> dict:
    direction = np.asarray(light["direction"], float)
    return {**light, "direction": tuple(direction / np.linalg.norm(direction))}


def _appearance(def_, color, transparency=None, emissive=None) -> Node:
    """A Material lit fully by the ambient light (VRML97's default takes a fifth of it)."""
    return Node("Appearance", material=Node("Material", def_, diffuseColor=color, ambientIntensity=1.0, emissiveColor=emissive,
                                            transparency=transparency))


def _foot(agent: Agent, ground_level: float) -> float:
    """The height of an agent's foot at its start: its body's bottom, or the ground where the body
    reaches into it."""
    return max(agent.start[1] - agent.radius, ground_level)


def _body(agent: Agent, def_: str, ground_level: float, shared: Shared, low_poly: dict | None, color, own: bool) -> Node:
    """The agent's Shape in `color` (a mesh's in a Transform that puts its lowest point on the
    foot). Agents of the same shape and size share its geometry; unless the Shape is its `own`,
    agents of the same colour too share the whole Shape. `low_poly`: a crowd's spheres and
    cylinders as meshes of that many subdivisions and sections (None: the primitives)."""
    if agent.shape == "mesh":
        mesh = agent.loaded_mesh
        key, name, make = ("mesh", id(mesh)), "BODY_MESH", lambda d: _mesh_geometry(d, mesh)
    elif agent.shape == "cylinder":
        height = agent.height or agent.radius * math.sqrt(2)
        radius = math.sqrt(agent.radius**2 - (height / 2) ** 2)
        key, name, make = ("cylinder", radius, height), "BODY_CYLINDER", lambda d: (
            _low_poly(d, _primitives().cylinder(radius, height, sections=low_poly["sections"])) if low_poly
            else Node("Cylinder", d, radius=radius, height=height))
    else:
        key, name, make = ("sphere", agent.radius), "BODY_SPHERE", lambda d: (
            _low_poly(d, _primitives().icosphere(low_poly["subdivisions"], agent.radius)) if low_poly
            else Node("Sphere", d, radius=agent.radius))
    if own:
        shape = Node("Shape", f"{def_}_SHAPE", appearance=_appearance(f"{def_}_MAT", color), geometry=shared.get(key, name, make))
    else:
        shape = shared.get((key, tuple(color)), "BODY", lambda d: Node("Shape", d, appearance=_appearance(None, color), geometry=shared.get(key, name, make)))
    if agent.shape != "mesh":
        return shape
    s = agent.radius / mesh.radius
    foot = _foot(agent, ground_level) - agent.start[1] - s * float(mesh.vertices[:, 1].min())  # its lowest point on its foot
    return Node("Transform", translation=(0.0, foot, 0.0), scale=(s, s, s), children=[shape])


def _agent_node(agent: Agent, def_: str, body: Node, turns: bool, sensors: bool, shared: Shared, scale=None) -> Node:
    """The agent's Transform: its body (in a Transform that turns it, if it turns) and sensor; `scale`
    for an agent not yet in the world at the start."""
    children = [Node("Transform", f"{def_}_BODY", children=[body]) if turns else body]
    if sensors:  # one Shape for every sensor of the same size and colour
        children.append(shared.get(("sensor", agent.sensor_radius, tuple(agent.color)), "SENSOR", lambda d: Node(
            "Shape", d, appearance=_appearance(None, agent.color, transparency=0.85), geometry=Node("Sphere", radius=agent.sensor_radius))))
    return Node("Transform", def_, translation=agent.start, scale=scale, children=children)


def _obstacle_node(obstacle, def_: str) -> Node:
    appearance = _appearance(f"{def_}_MAT", obstacle.color)
    if isinstance(obstacle, WallObstacle):
        obstacle = obstacle.as_box()
    rotation = None
    if isinstance(obstacle, SphereObstacle):
        shape = Node("Shape", f"{def_}_SHAPE", appearance=appearance, geometry=Node("Sphere", radius=obstacle.radius))
    elif isinstance(obstacle, BoxObstacle):
        rotation = (0.0, 1.0, 0.0, obstacle.yaw)
        shape = Node("Shape", f"{def_}_SHAPE", appearance=appearance, geometry=Node("Box", size=obstacle.size))
    elif isinstance(obstacle, CylinderObstacle):
        shape = Node("Shape", f"{def_}_SHAPE", appearance=appearance, geometry=Node("Cylinder", radius=obstacle.radius, height=obstacle.height))
    elif isinstance(obstacle, PlaneObstacle):
        rotation = _rotation_from_y(obstacle.normal)
        shape = Node("Shape", f"{def_}_SHAPE", appearance=appearance, geometry=Node("Box", size=(obstacle.size, 0.01, obstacle.size)))
    else:
        assert isinstance(obstacle, MeshObstacle)
        rotation = (0.0, 1.0, 0.0, obstacle.yaw)
        shape = Node("Transform", scale=(obstacle.scale,) * 3, children=[
            Node("Shape", f"{def_}_SHAPE", appearance=appearance, geometry=_mesh_geometry(None, obstacle.loaded_mesh))])
    return Node("Transform", def_, translation=tuple(center_of(obstacle)), rotation=rotation, children=[shape])


def _mesh_geometry(def_: str | None, mesh) -> Node:
    """The mesh's triangles; the viewer computes the normals, smooth across edges flatter than
    CREASE_ANGLE and sharp at the others, so flat faces stay flat."""
    return Node("IndexedFaceSet", def_, coordIndex=_face_index(mesh.faces), solid=False, creaseAngle=CREASE_ANGLE,
                coord=Node("Coordinate", point=mesh.vertices))


def _low_poly(def_: str, mesh) -> Node:
    """A crowd's closed body (a trimesh): smooth but for its rims (a cylinder's caps)."""
    return Node("IndexedFaceSet", def_, coordIndex=_face_index(mesh.faces), creaseAngle=1.0, coord=Node("Coordinate", point=mesh.vertices))


def _face_index(faces) -> np.ndarray:
    return np.column_stack([faces, np.full(len(faces), -1)])


def _primitives():
    """trimesh's primitives, imported when a crowd needs them."""
    import trimesh.creation

    return trimesh.creation


def _path_node(def_: str, points, color) -> Node:
    return Node("Shape", f"{def_}_PATH", appearance=_appearance(None, (0.0, 0.0, 0.0), emissive=color), geometry=Node(
        "IndexedLineSet", coordIndex=np.append(np.arange(len(points)), -1)[None, :], coord=Node("Coordinate", point=points)))


def _rotation_from_y(normal) -> tuple:
    """The rotation that turns +Y onto `normal` (axis-angle)."""
    n = np.asarray(normal, float)
    axis = np.cross((0.0, 1.0, 0.0), n)
    length = np.linalg.norm(axis)
    if length < 1e-12:
        return (1.0, 0.0, 0.0, 0.0 if n[1] > 0 else math.pi)
    return (*(axis / length), math.atan2(length, n[1]))
