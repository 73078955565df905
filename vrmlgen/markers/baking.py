"""Baking: a World wrapped in its marker anchor, seen from the photo's camera over the photo.

Camera-fixed form (default): the camera Viewpoint `VP_CAMERA` at the origin looking down -Z, the
scene (GROUND, SCENE, ENVIRONMENT and the world's own Viewpoints) inside the Transform `ANCHOR`, and the
undistorted photo on the quad `BACKDROP`. Marker-fixed form: the scene stays put, `VP_CAMERA`
takes the camera's pose and the backdrop rides in `CAMERA_RIG` with it. A video track animates
the anchor with a Position- and OrientationInterpolator driven by `ANCHOR_CLOCK`.
"""

from __future__ import annotations

import numpy as np

from ..world.model import Node, Route, Script, Value, World
from .anchor import Anchor, backdrop
from .camera import as_camera

MOVED = ("SCENE", "GROUND", "ENVIRONMENT")  # root Transforms that go inside the anchor
BACKDROP_DEPTH = 10.0  # the backdrop sits this many times farther than the farthest scene point


def bake(world: World, anchor, camera, texture: str, *, form: str = "camera") -> World:
    """The baked World. `anchor`: an Anchor (photo) or a Track (video, see video.py); `camera`: a
    Camera or a camera.json path; `texture`: the backdrop's file name (an image, or a video for a
    Track)."""
    camera = as_camera(camera)
    names = _Names(world.nodes)
    track = anchor if not isinstance(anchor, Anchor) else None
    first = anchor if track is None else track.anchor(0)
    distance = BACKDROP_DEPTH * (_reach(anchor) + first.scale * _extent(world))
    movie = track is not None
    quad = _backdrop(names("BACKDROP"), camera, distance, texture, movie)
    vp = names("VP_CAMERA")
    fov = camera.field_of_view
    routes = list(world.routes)
    extra: list = []
    if form == "camera":
        wrapped = [n for n in world.nodes if _moves(n)]
        anchor_def = names("ANCHOR")
        inserted = [Node("Viewpoint", vp, description="Camera", position=(0.0, 0.0, 0.0), orientation=(0.0, 0.0, 1.0, 0.0), fieldOfView=fov),
                    Node("Transform", anchor_def, translation=first.transform_translation, rotation=first.transform_rotation,
                         scale=(first.scale,) * 3, children=wrapped), quad]
        targets = {"translation": [anchor_def], "rotation": [anchor_def]}
        keys = (lambda a: a.transform_translation, lambda a: a.transform_rotation)
    elif form == "marker":
        wrapped = []
        rig = names("CAMERA_RIG")
        inserted = [Node("Viewpoint", vp, description="Camera", position=first.viewpoint_position, orientation=first.viewpoint_orientation, fieldOfView=fov),
                    Node("Transform", rig, translation=first.viewpoint_position, rotation=first.viewpoint_orientation,
                         scale=(1 / first.scale,) * 3, children=[quad])]
        targets = {"translation": [rig], "rotation": [rig], "position": [vp], "orientation": [vp]}
        keys = (lambda a: a.viewpoint_position, lambda a: a.viewpoint_orientation)
    else:
        from ..errors import MarkerError

        raise MarkerError(f"form: expected camera or marker, got {form!r}")
    if track is not None:
        extra, anchor_routes = _animation(track, names, keys, targets)
        routes += anchor_routes
    nodes, placed = [], False
    for node in world.nodes:
        if form == "camera" and _moves(node):
            if not placed:
                nodes += inserted
                placed = True
            continue
        if not placed and form == "marker" and node.type == "Viewpoint":
            nodes += inserted
            placed = True
        nodes.append(node)
    if not placed:
        nodes += inserted
    scripts = [n for n in nodes if isinstance(n, Script)]
    nodes = [n for n in nodes if not isinstance(n, Script)] + extra + scripts  # Script nodes stay last at the root
    meta = dict(world.meta) | {"anchor": f"{'video' if track else 'photo'} anchor, {form}-fixed, scale {first.scale:g}"}
    return World(world.title, nodes, routes, meta, world.stats, world.duration, world.stand_ins, world.agents, world.environment,
                 world.tolerance)


def _moves(node) -> bool:
    return isinstance(node, Node) and (node.type == "Viewpoint" or node.DEF in MOVED)


def _backdrop(def_: str, camera, distance: float, texture: str, movie: bool) -> Node:
    """The photo as a unit square scaled to the quad (the default texture mapping of a square
    spans the whole image), unlit: no Material."""
    centre, (width, height) = backdrop(camera, distance)
    image = (Node("MovieTexture", url=[texture], loop=True, repeatS=False, repeatT=False) if movie
             else Node("ImageTexture", url=[texture], repeatS=False, repeatT=False))
    square = Node("IndexedFaceSet", coordIndex=np.array([[0, 1, 2, 3, -1]]), solid=False,
                  coord=Node("Coordinate", point=np.array([[-0.5, -0.5, 0.0], [0.5, -0.5, 0.0], [0.5, 0.5, 0.0], [-0.5, 0.5, 0.0]])))
    return Node("Transform", def_, translation=centre, scale=(width, height, 1.0), children=[
        Node("Shape", appearance=Node("Appearance", texture=image), geometry=square)])


def _animation(track, names, keys, targets):
    """ANCHOR_CLOCK, ANCHOR_POS and ANCHOR_ROT keyed per frame, and their routes; the keys keep
    significant digits as the anchor's own fields do (its error is seen as an angle)."""
    clock, pos, rot = names("ANCHOR_CLOCK"), names("ANCHOR_POS"), names("ANCHOR_ROT")
    anchors = [track.anchor(k) for k in range(len(track.times))]
    fractions = (track.times - track.times[0]) / track.duration
    position, orientation = keys
    nodes = [Node("TimeSensor", clock, cycleInterval=track.duration, loop=True),
             Node("PositionInterpolator", pos, key=fractions, keyValue=Value("MFVec3f", np.array([position(a) for a in anchors]), relative=True)),
             Node("OrientationInterpolator", rot, key=fractions, keyValue=Value("MFRotation", _continuous([orientation(a) for a in anchors]), relative=True))]
    routes = [Route(clock, "fraction_changed", pos, "set_fraction"), Route(clock, "fraction_changed", rot, "set_fraction")]
    for field, defs in targets.items():
        source = pos if field in ("translation", "position") else rot
        routes += [Route(source, "value_changed", d, f"set_{field}") for d in defs]
    return nodes, routes


def _continuous(rotations) -> np.ndarray:
    """Axis-angle keys whose consecutive axes do not flip (the same rotations, interpolated the short way)."""
    out = np.array(rotations, float)
    for k in range(1, len(out)):
        if out[k, :3] @ out[k - 1, :3] < 0:
            out[k, :3] *= -1
            out[k, 3] = 2 * np.pi - out[k, 3]
    return out


def _reach(anchor) -> float:
    """The farthest the marker is from the camera (metres)."""
    if isinstance(anchor, Anchor):
        return float(np.linalg.norm(anchor.translation))
    return float(np.linalg.norm(anchor.translations, axis=1).max())


def _extent(world: World) -> float:
    """The ground's largest side (scene metres); without a ground, the environment's; else 1."""
    ground = next((n for n in world.nodes if isinstance(n, Node) and n.DEF == "GROUND"), None)
    if ground is None:
        return world.environment.extent if world.environment is not None else 1.0
    box = ground.fields["children"][0].fields["geometry"]
    return float(max(box.fields["size"].data[0], box.fields["size"].data[2]))


def fit_scale(world: World, marker_size: float) -> float:
    """The default scale: the ground's largest side spans the marker."""
    return marker_size / _extent(world)


class _Names:
    """New DEF names that do not clash with the world's (a `_2`, `_3`, ... suffix when they would)."""

    def __init__(self, nodes):
        self.used = set()
        stack = list(nodes)
        while stack:
            node = stack.pop()
            if node.DEF:
                self.used.add(node.DEF)
            for value in getattr(node, "fields", {}).values():
                stack += value if isinstance(value, list) else [value] if isinstance(value, Node) else []

    def __call__(self, name: str) -> str:
        candidate, k = name, 2
        while candidate in self.used:
            candidate, k = f"{name}_{k}", k + 1
        self.used.add(candidate)
        return candidate

