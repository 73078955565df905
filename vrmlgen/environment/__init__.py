"""Existing worlds as environments: a VRML97, X3D, glTF, OBJ, STL or PLY scene read into obstacles.

`parts(path, placement)` reads the file (gzipped or not) and walks it into placed pieces;
`obstacles(parts, agents, names)` keeps those the agents can meet, each as its own obstacle.
"""

from __future__ import annotations

import gzip
from pathlib import Path

import numpy as np

from ..errors import ScenarioError
from . import classic, xml
from .obstacles import Part, mesh_part, obstacles as _obstacles, parts as _placed_parts
from .walk import placed

CLASSIC = (".wrl", ".x3dv")
XML = (".x3d",)
MESHES = (".glb", ".gltf", ".obj", ".stl", ".ply")
GZIPPED = {".wrz": ".wrl", ".x3dvz": ".x3dv", ".x3dz": ".x3d"}
ENDINGS = (*CLASSIC, *XML, *MESHES, *GZIPPED)
MAX_BYTES = 256 * 2**20


def parts(path, placement: np.ndarray | None = None) -> list[Part]:
    """The environment's pieces in scenario coordinates (`placement`, 4 x 4, applied last)."""
    path = Path(path)
    placement = np.eye(4) if placement is None else placement
    ending = encoding(path)
    if ending in MESHES:
        return _mesh_parts(path, placement)
    files: dict[Path, list] = {}  # each file read once, however many Inlines name it

    def read(file: Path) -> list:
        if file.resolve() not in files:
            files[file.resolve()] = scene_nodes(file)
        return files[file.resolve()]

    return _placed_parts(placed(read(path), path, read), placement)


def obstacles(pieces: list[Part], agents, names: set[str]) -> list:
    """The pieces the agents' bodies can meet, as obstacles named after their DEF names."""
    ys = [(a.start[1] - a.radius, max(a.start[1], a.goal[1]) + a.radius) for a in agents]
    return _obstacles(pieces, min(y[0] for y in ys), max(y[1] for y in ys), names)


def encoding(path: Path) -> str:
    """The file's ending as read: `.wrl`, `.x3d`, `.x3dv` or a mesh's (gzip endings mapped to theirs)."""
    suffixes = [s.lower() for s in path.suffixes[-2:]]
    ending = suffixes[-1] if suffixes else ""
    if ending == ".gz" and len(suffixes) == 2:
        ending = suffixes[0]
    ending = GZIPPED.get(ending, ending)
    if ending not in (*CLASSIC, *XML, *MESHES):
        raise ScenarioError(f"expected an environment ending in {', '.join(ENDINGS)} (or .gz), got {path.name!r}", file=str(path))
    return ending


def scene_nodes(path: Path) -> list:
    """A VRML/X3D file's top-level nodes."""
    data = _read(path)
    if encoding(path) in XML:
        return xml.parse(data, str(path))
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as error:
        raise ScenarioError(f"cannot read: not UTF-8 text (byte {error.start})", file=str(path)) from None
    return classic.parse(text, str(path))


def _read(path: Path) -> bytes:
    try:
        data = path.read_bytes()
    except OSError as error:
        raise ScenarioError(f"cannot read the environment: {error.strerror}", file=str(path)) from None
    if data[:2] == b"\x1f\x8b":
        try:
            data = gzip.decompress(data)
        except (OSError, EOFError) as error:
            raise ScenarioError(f"cannot read: damaged gzip ({error})", file=str(path)) from None
    if len(data) > MAX_BYTES:
        raise ScenarioError(f"cannot read: larger than {MAX_BYTES // 2**20} MiB", file=str(path))
    return data


def _mesh_parts(path: Path, placement: np.ndarray) -> list[Part]:
    """A glTF / OBJ / STL / PLY scene's meshes (trimesh), each under its node's transform, named after its node."""
    import trimesh

    try:
        scene = trimesh.load(path, force="scene")
    except Exception as error:  # trimesh raises many kinds for unreadable files
        raise ScenarioError(f"unreadable environment: {error}", file=str(path)) from None
    pieces = []
    for node in scene.graph.nodes_geometry:
        matrix, geometry = scene.graph[node]
        mesh = scene.geometry[geometry]
        if not hasattr(mesh, "faces"):
            continue
        world = placement @ matrix
        vertices = np.asarray(mesh.vertices, float) @ world[:3, :3].T + world[:3, 3]
        pieces.append(mesh_part(str(node), vertices, np.asarray(mesh.faces, np.int64)))
    return pieces
