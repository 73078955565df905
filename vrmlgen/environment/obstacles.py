"""Obstacles from an environment's geometry, each by its real shape: a Box, Sphere or Cylinder
whose accumulated transform keeps its shape (a turn about +Y, a scale the shape allows) stays that
primitive; everything else is a mesh of its triangles. Geometry wholly below the agents' bodies
(ground, roads, floors) or wholly above them (roofs, bridges) is no obstacle: a primitive as a whole,
a mesh triangle by triangle (a room's floor and ceiling in one mesh with its walls: the walls are the
obstacle)."""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from ..scenario.model import NUMBER_LIMIT, BoxObstacle, CylinderObstacle, Mesh, MeshObstacle, SphereObstacle
from ..errors import ScenarioError
from .geometry import triangles
from .nodes import in_file
from .walk import Placed

CLEARANCE = 1e-3  # m: geometry within this of the bodies' lowest bottom or highest top counts as below or above them
SHAPE_TOLERANCE = 1e-6  # relative: how far a transform may be from keeping a primitive's shape


@dataclass(frozen=True)
class Part:
    """A piece of the environment in its final place: the primitive obstacle it is, or its
    triangles in scenario coordinates; and its height range."""

    name: str
    low: float
    high: float
    primitive: tuple | None = None  # (obstacle class, its fields) when it stays a primitive
    vertices: np.ndarray | None = None
    faces: np.ndarray | None = None
    color: tuple[float, float, float] | None = None
    within: tuple[str, ...] = ()  # the names of the nodes it is part of (DEF names; a glTF node's name)


def parts(found: list[Placed], placement: np.ndarray) -> list[Part]:
    """Each placed geometry under the environment's placement (4 x 4)."""
    out = []
    for item in found:
        matrix = placement @ item.matrix
        try:
            primitive = _primitive(item.geometry, matrix)
            if primitive is not None and np.all(np.abs(np.hstack([np.ravel(v) for v in primitive[1].values()])) <= NUMBER_LIMIT):
                out.append(Part(item.name, *_heights(*primitive), primitive=primitive, color=item.color, within=item.within))
                continue
            local, faces = triangles(item.geometry)
        except ScenarioError as error:
            raise in_file(error, item.source) from None
        if len(faces):
            out.append(mesh_part(item.name, local @ matrix[:3, :3].T + matrix[:3, 3], faces, item.source, item.color, item.within))
    return out


def mesh_part(name: str, vertices: np.ndarray, faces: np.ndarray, source, color=None, within: tuple[str, ...] = ()) -> Part:
    """A mesh piece of the file `source`, its points in scenario coordinates (within NUMBER_LIMIT of the origin)."""
    if not np.all(np.abs(vertices) <= NUMBER_LIMIT):
        raise ScenarioError(f"{name}: expected its points within {NUMBER_LIMIT:g} m of the origin once placed", file=str(source))
    ys = vertices[np.unique(faces), 1]
    return Part(name, float(ys.min()), float(ys.max()), vertices=vertices, faces=faces, color=color, within=within)


def obstacles(pieces: list[Part], low: float, high: float, names: set[str], starts: np.ndarray) -> list:
    """The obstacle of each piece: what of it reaches between `low` and `high` (the agents' bodies),
    None when nothing does; named after its DEF name made unique against `names` (which it extends).
    A closed mesh round none of the agents' `starts (N, 3)` (a tower, a block) stays whole, a solid."""
    made = []
    for piece in pieces:
        below, above = _beyond(piece, low, high)
        kept = ~(below | above)
        if not kept.any():
            made.append(None)
            continue
        whole = as_obstacle(piece, _unique(piece.name, names))
        made.append(whole if kept.all() or _solid_round_none(whole, starts) else as_obstacle(replace(piece, faces=piece.faces[kept]), whole.name))
    return made


def _solid_round_none(obstacle: MeshObstacle, starts: np.ndarray) -> bool:
    """Whether the mesh is closed with none of the points `starts` inside it (a room modelled as a closed box has its people inside)."""
    from ..sim.meshes import surface_of

    surface = surface_of(obstacle.loaded_mesh)  # the engine's, prepared once
    return surface.solid and bool((surface.distance(starts - np.asarray(obstacle.center))[0] > 0).all())


def has_ground(pieces: list[Part], low: float) -> bool:
    """Whether some piece, or some triangle of a mesh, lies wholly below `low` (the bodies' lowest bottom)."""
    return any(_beyond(piece, low, np.inf)[0].any() for piece in pieces)


def _beyond(piece: Part, low: float, high: float) -> tuple[np.ndarray, np.ndarray]:
    """Whether the piece (a primitive: one answer) or each of its triangles lies wholly below `low`
    or wholly above `high`, within CLEARANCE."""
    if piece.primitive is not None:
        return np.array([piece.high <= low + CLEARANCE]), np.array([piece.low >= high - CLEARANCE])
    ys = piece.vertices[piece.faces, 1]
    return ys.max(axis=1) <= low + CLEARANCE, ys.min(axis=1) >= high - CLEARANCE


def as_obstacle(piece: Part, name: str):
    """The piece as the obstacle it is (a primitive, else a mesh), in its colour."""
    color = {"color": piece.color} if piece.color else {}
    if piece.primitive is not None:
        kind, fields = piece.primitive
        return kind(name=name, **fields, **color, from_environment=True)
    return _mesh(name, piece, color)


def _heights(kind, fields) -> tuple[float, float]:
    y = fields["center"][1]
    half = fields["size"][1] / 2 if kind is BoxObstacle else fields["height"] / 2 if kind is CylinderObstacle else fields["radius"]
    return y - half, y + half


def _mesh(name: str, piece: Part, color: dict) -> MeshObstacle:
    """A mesh obstacle round the centre of the piece's bounding box (a bounding sphere a little
    larger than the least one, found at once)."""
    used = piece.vertices[np.unique(piece.faces)]
    center = (used.min(0) + used.max(0)) / 2
    radius = float(np.sqrt(((used - center) ** 2).sum(1).max()))
    mesh = Mesh(vertices=piece.vertices - center, faces=piece.faces, radius=radius)
    return MeshObstacle(name=name, file="", center=tuple(float(c) for c in center), loaded_mesh=mesh, from_environment=True, **color)


def _primitive(node, matrix: np.ndarray):
    """(obstacle class, its fields) when the transform keeps the node's shape, else None: a box
    with one axis turned onto ±Y (its others then lie flat: a yaw), an upright circular cylinder,
    a sphere under a uniform scale."""
    a, centre = matrix[:3, :3], tuple(float(c) for c in matrix[:3, 3])
    columns = np.linalg.norm(a, axis=0)
    if np.any(columns < 1e-12):
        return None
    turn = a / columns
    if not np.allclose(turn.T @ turn, np.eye(3), atol=SHAPE_TOLERANCE):  # a shear: no primitive keeps its shape
        return None
    up = int(np.argmax(np.abs(turn[1])))  # the local axis turned onto ±Y
    if abs(abs(turn[1, up]) - 1) > SHAPE_TOLERANCE:
        return None if node.type != "Sphere" else _sphere(node, centre, columns)
    if node.type == "Box":
        across = 0 if up else 1  # its x stays its x unless x is what stands up
        along = 3 - up - across
        size = node.size("size", [2, 2, 2]) * columns
        x = turn[:, across]  # the box's new x axis, flat: (cos yaw, 0, -sin yaw)
        return BoxObstacle, {"center": centre, "size": (float(size[across]), float(size[up]), float(size[along])),
                             "yaw": float(np.arctan2(-x[2], x[0]))}
    if node.type == "Cylinder" and up == 1 and abs(columns[0] - columns[2]) < SHAPE_TOLERANCE * columns.max() and node.flag("side", True):
        return CylinderObstacle, {"center": centre, "radius": float(node.size("radius", [1])[0] * columns[0]),
                                  "height": float(node.size("height", [2])[0] * columns[1])}
    return _sphere(node, centre, columns) if node.type == "Sphere" else None


def _sphere(node, centre, columns):
    if np.ptp(columns) > SHAPE_TOLERANCE * columns.max():
        return None
    return SphereObstacle, {"center": centre, "radius": float(node.size("radius", [1])[0] * columns[0])}


def _unique(name: str, names: set[str]) -> str:
    """The name, or with `_2`, `_3`, ... when another has it."""
    candidate, k = name, 1
    while candidate in names:
        k += 1
        candidate = f"{name}_{k}"
    names.add(candidate)
    return candidate
