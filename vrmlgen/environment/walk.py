"""The walk over a scene: every Shape's geometry with its accumulated transform and its name.

Transform (translation, rotation, scale, center, scaleOrientation), Group, StaticGroup, Anchor,
Billboard and unknown grouping nodes pass their children on; Switch its chosen child; LOD its
first level; Collision with collide (VRML97) or enabled (X3D) FALSE nothing; Inline the nodes of
the file it names (relative to the file it is in, read once, a cycle refused; a missing file left
out with a `NotRead` warning).
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import NotRead, ScenarioError
from .nodes import SceneNode, in_file

GEOMETRY = {"Box", "Sphere", "Cylinder", "Cone", "IndexedFaceSet", "IndexedTriangleSet", "TriangleSet", "ElevationGrid", "Extrusion"}


@dataclass(frozen=True)
class Placed:
    geometry: SceneNode
    matrix: np.ndarray  # (4, 4): the geometry's own coordinates to the environment's
    name: str  # see `placed`
    source: str  # the file it is in
    color: tuple[float, float, float] | None = None  # its Material's diffuseColor
    within: tuple[str, ...] = ()  # the DEF names of the nodes above it, its Shape's and its geometry's


def placed(nodes: list[SceneNode], source: Path, read) -> tuple[list[Placed], list[Path]]:
    """Every geometry below `nodes` (of the file `source`), and the local files its textures and
    sounds name; `read(path)` gives an Inline'd file's nodes.

    A geometry is named after the innermost DEF'd node above it that is used once (an instance's
    own name: `Tree1` round a USE of `Tree`), else the innermost DEF'd one, else its Shape's or
    geometry's DEF name, else its geometry's type."""
    found: list[Placed] = []
    walk = _Walk(read, found)
    walk.file(nodes, np.eye(4), (None, None, ()), Path(source), ())
    return found, list(dict.fromkeys(walk.assets))


class _Walk:
    def __init__(self, read, found):
        self.read, self.found, self.uses, self.counted, self.assets = read, found, {}, set(), []

    def file(self, nodes, matrix, names, source: Path, files) -> None:
        """A file's top-level nodes (its uses counted and its assets found the first time)."""
        if source.resolve() not in self.counted:
            self.counted.add(source.resolve())
            _count_uses(nodes, self.uses, set(), self.assets, source)
        self.nodes(nodes, matrix, names, source, (*files, source.resolve()))

    def nodes(self, nodes, matrix, names, source, files) -> None:
        for node in nodes:
            try:
                self.visit(node, matrix, names, source, files)
            except ScenarioError as error:
                raise in_file(error, source) from None

    def visit(self, node, matrix, names, source, files) -> None:
        own, nearest, within = names
        if node.name:
            own, nearest, within = (node.name if self.uses[id(node)] == 1 else own), node.name, (*within, node.name)
        _visit(self, node, matrix, (own, nearest, within), source, files)


def _count_uses(nodes, uses: dict, seen: set, assets: list, source: Path) -> None:
    """How often each node is a child (a DEF'd node once, and once more for every USE), and the
    local files the nodes' urls name (textures, sounds; not Inlines, links or scripts)."""
    for node in nodes:
        uses[id(node)] = uses.get(id(node), 0) + 1
        if id(node) not in seen:
            seen.add(id(node))
            if node.type not in ("Inline", "Anchor", "Script") and "url" in node.fields:
                assets += [p for p in (_local(u, source) for u in node.strings("url")) if p is not None and p.is_file()][:1]
            for value in node.fields.values():
                _count_uses([v for v in value if isinstance(v, SceneNode)], uses, seen, assets, source)


def _visit(walk, node, matrix, names, source, files) -> None:
    kind = node.type
    if kind == "Shape":
        geometry = node.node("geometry")
        if geometry is not None and geometry.type in GEOMETRY:
            name = names[0] or names[1] or geometry.name or geometry.type
            within = (*names[2], geometry.name) if geometry.name else names[2]
            walk.found.append(Placed(geometry, matrix, name, str(source), _diffuse(node), within))
    elif kind == "Transform":
        walk.nodes(node.nodes("children"), matrix @ transform_matrix(node), names, source, files)
    elif kind == "Switch":
        choice = node.nodes("choice", "children")
        k = int(node.vector("whichChoice", [-1])[0])
        if 0 <= k < len(choice):
            walk.nodes([choice[k]], matrix, names, source, files)
    elif kind == "LOD":
        walk.nodes(node.nodes("level", "children")[:1], matrix, names, source, files)
    elif kind == "Collision":
        if node.flag("collide", True) and node.flag("enabled", True):
            walk.nodes(node.nodes("children"), matrix, names, source, files)
    elif kind == "Inline":
        path = _inline_file(node, source)
        if path is None:
            return
        if path.resolve() in files:
            raise ScenarioError(f"Inline {path.name}: includes itself (through {' -> '.join(f.name for f in files)})", file=str(source))
        walk.file(walk.read(path), matrix, names, path, files)
    else:
        walk.nodes(node.nodes("children"), matrix, names, source, files)


def _diffuse(shape: SceneNode) -> tuple[float, float, float] | None:
    appearance = shape.node("appearance")
    material = appearance.node("material") if appearance is not None else None
    color = material.floats("diffuseColor", [0.8, 0.8, 0.8]) if material is not None else None
    return tuple(float(c) for c in np.clip(color, 0, 1)) if color is not None and len(color) == 3 else None


def _local(url: str, source: Path) -> Path | None:
    """The file a relative (or file:) url names beside `source`; None for another scheme."""
    if "://" in url and not url.startswith("file:"):
        return None
    return (source.parent / url.removeprefix("file://").split("#")[0]).resolve()


def _inline_file(node: SceneNode, source: Path) -> Path | None:
    """The first local file of the Inline's urls (an absolute one also looked for by its name beside
    `source`); None, with a `NotRead` warning saying where it was looked for, when there is none."""
    urls = node.strings("url")
    tried = []
    for url in urls:
        path = _local(url, source)
        if path is not None:
            tried += [path, (source.parent / path.name).resolve()] if Path(url.removeprefix("file://")).is_absolute() else [path]
    for path in dict.fromkeys(tried):
        if path.is_file():
            return path
    where, named = f" (line {node.line})" if node.line else "", " ".join(map(repr, urls)) or "none"
    why = f"file not found: url {named} (looked for {', '.join(map(str, dict.fromkeys(tried)))})" if tried else f"not read: url {named} (only local files are)"
    warnings.warn(NotRead(f"{node.label()}{where}: {why}", file=str(source)))
    return None


def transform_matrix(node: SceneNode) -> np.ndarray:
    """VRML's T·C·R·SR·S·-SR·-C as a 4 x 4 matrix."""
    t = node.vector("translation", [0, 0, 0])
    c = node.vector("center", [0, 0, 0])
    r = rotation_matrix(node.vector("rotation", [0, 0, 1, 0]))
    s = node.vector("scale", [1, 1, 1])
    sr = rotation_matrix(node.vector("scaleOrientation", [0, 0, 1, 0]))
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
