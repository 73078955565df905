"""The walk over a scene: every Shape's geometry with its accumulated transform and its name.

Transform (translation, rotation, scale, center, scaleOrientation), Group, StaticGroup, Anchor,
Billboard and unknown grouping nodes pass their children on; Switch its chosen child; LOD its
first level; Collision with collide (VRML97) or enabled (X3D) FALSE nothing; Inline the nodes of
the file it names (relative to the file it is in, read once, a cycle refused).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import ScenarioError
from .nodes import SceneNode, in_file

GEOMETRY = {"Box", "Sphere", "Cylinder", "Cone", "IndexedFaceSet", "IndexedTriangleSet", "TriangleSet", "ElevationGrid", "Extrusion"}


@dataclass(frozen=True)
class Placed:
    geometry: SceneNode
    matrix: np.ndarray  # (4, 4): the geometry's own coordinates to the environment's
    name: str  # the innermost DEF'd group's name above it, else its Shape's or geometry's DEF name, else the geometry's type
    source: str  # the file it is in
    color: tuple[float, float, float] | None = None  # its Material's diffuseColor


def placed(nodes: list[SceneNode], source: Path, read) -> list[Placed]:
    """Every geometry below `nodes` (of the file `source`); `read(path)` gives an Inline'd file's nodes."""
    found: list[Placed] = []
    _walk(nodes, np.eye(4), None, Path(source), read, (Path(source).resolve(),), found)
    return found


def _walk(nodes, matrix, name, source, read, files, found) -> None:
    for node in nodes:
        try:
            _visit(node, matrix, name, source, read, files, found)
        except ScenarioError as error:
            raise in_file(error, source) from None


def _visit(node, matrix, name, source, read, files, found) -> None:
    here = node.name or name
    kind = node.type
    if kind == "Shape":
        geometry = node.node("geometry")
        if geometry is not None and geometry.type in GEOMETRY:
            found.append(Placed(geometry, matrix, name or node.name or geometry.name or geometry.type, str(source), _diffuse(node)))
    elif kind == "Transform":
        _walk(node.nodes("children"), matrix @ transform_matrix(node), here, source, read, files, found)
    elif kind == "Switch":
        choice = node.nodes("choice", "children")
        k = int(node.floats("whichChoice", [-1])[0])
        if 0 <= k < len(choice):
            _walk([choice[k]], matrix, here, source, read, files, found)
    elif kind == "LOD":
        _walk(node.nodes("level", "children")[:1], matrix, here, source, read, files, found)
    elif kind == "Collision":
        if node.flag("collide", True) and node.flag("enabled", True):
            _walk(node.nodes("children"), matrix, here, source, read, files, found)
    elif kind == "Inline":
        path = _inline_file(node, source)
        if path.resolve() in files:
            raise ScenarioError(f"Inline {path.name}: includes itself (through {' -> '.join(f.name for f in files)})", file=str(source))
        _walk(read(path), matrix, here, path, read, (*files, path.resolve()), found)
    else:
        _walk(node.nodes("children"), matrix, here, source, read, files, found)


def _diffuse(shape: SceneNode) -> tuple[float, float, float] | None:
    appearance = shape.node("appearance")
    material = appearance.node("material") if appearance is not None else None
    color = material.floats("diffuseColor", [0.8, 0.8, 0.8]) if material is not None else None
    return tuple(float(c) for c in np.clip(color, 0, 1)) if color is not None and len(color) == 3 else None


def _inline_file(node: SceneNode, source: Path) -> Path:
    urls = node.strings("url")
    local = [u for u in urls if "://" not in u or u.startswith("file:")]
    for url in local:
        path = (source.parent / url.removeprefix("file://").split("#")[0]).resolve()
        if path.is_file():
            return path
    raise ScenarioError(f"Inline {node.name or ''}: expected a local file beside it, got url {' '.join(map(repr, urls)) or 'none'}".replace("  ", " "),
                        file=str(source))


def transform_matrix(node: SceneNode) -> np.ndarray:
    """VRML's T·C·R·SR·S·-SR·-C as a 4 x 4 matrix."""
    t = node.floats("translation", [0, 0, 0])
    c = node.floats("center", [0, 0, 0])
    r = rotation_matrix(node.floats("rotation", [0, 0, 1, 0]))
    s = node.floats("scale", [1, 1, 1])
    sr = rotation_matrix(node.floats("scaleOrientation", [0, 0, 1, 0]))
    m = np.eye(4)
    m[:3, :3] = r @ sr @ np.diag(s) @ sr.T
    m[:3, 3] = t + c - m[:3, :3] @ c
    return m


def rotation_matrix(axis_angle) -> np.ndarray:
    x, y, z, angle = (list(axis_angle) + [0, 0, 1, 0][len(axis_angle):])[:4]
    axis = np.array([x, y, z], float)
    length = np.linalg.norm(axis)
    if length == 0 or angle == 0:
        return np.eye(3)
    x, y, z = axis / length
    k = np.array([[0, -z, y], [z, 0, -x], [-y, x, 0]])
    return np.eye(3) + np.sin(angle) * k + (1 - np.cos(angle)) * k @ k
