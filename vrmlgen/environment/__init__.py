"""Existing worlds as environments: a VRML97, X3D, glTF, OBJ, STL or PLY scene read into obstacles.

`load(path, placement, agents, names)` reads the file (gzipped or not), walks it into placed
pieces, stands the agents on its ground and makes the pieces they can meet obstacles; the Environment it returns keeps every
piece (to draw them) and the files it read (to copy them beside a world that Inlines it).
"""

from __future__ import annotations

import gzip
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import LooksWrong, ScenarioError
from .. import writers
from . import classic, placement, xml
from .ground import footprint, on_ground
from .obstacles import Part, as_obstacle, has_ground, mesh_part, obstacles as _obstacles, parts as _placed_parts
from .sideways import lies_on_its_side
from .walk import placed

CLASSIC = (".wrl", ".x3dv")
XML = (".x3d",)
MESHES = (".glb", ".gltf", ".obj", ".stl", ".ply")
GZIPPED = {f".{packed}": f".{plain}" for packed, plain in writers.GZIPPED.items()}  # .wrz -> .wrl, ...
ENDINGS = (*CLASSIC, *XML, *MESHES, *GZIPPED)
MAX_BYTES = 256 * 2**20


@dataclass(frozen=True, eq=False)
class Environment:
    """An environment as loaded for a scenario."""

    path: Path
    encoding: str  # ".wrl", ".x3dv", ".x3d" or a mesh file's ending
    pieces: tuple[Part, ...]  # every shape, placed
    obstacles: tuple  # the obstacle each piece is, or None (below or above the agents)
    files: tuple[Path, ...]  # the file and those it reads (Inlines, textures)
    has_ground: bool  # a piece (or a mesh's triangle) lies wholly below the agents: the world needs no ground of its own

    def extent(self) -> float:
        """The largest horizontal side of all its pieces' bounding box (m)."""
        boxes = [footprint(p) for p in self.pieces]
        if not boxes:
            return 1.0
        low, high = np.min([b[0] for b in boxes], axis=0), np.max([b[1] for b in boxes], axis=0)
        return float(max(high - low))

    def drawn(self) -> list:
        """Every piece whole as an obstacle object to draw (those that are no obstacle too), under its obstacle's name."""
        return [as_obstacle(p, p.name if o is None else o.name) for p, o in zip(self.pieces, self.obstacles)]


def world_file(path) -> Environment:
    """A whole world file read as an environment (none of it an obstacle): to wrap it, as `marker bake WORLD` does."""
    path = Path(path)
    pieces, files = parts(path)
    return Environment(path, encoding(path), tuple(pieces), (None,) * len(pieces), tuple(files), False)


def load(path, place, agents, names: set[str], motion: str = "ground") -> tuple[Environment, tuple]:
    """The environment at `path` under the placement `place` (`placement.matrix`), its obstacles
    named uniquely against `names`; and the agents, the ground-bound ones (`motion`: the world's
    default) standing on its ground."""
    path = Path(path)
    pieces, files = parts(path, placement.matrix(place))
    if place.up is None:
        _warn_if_on_its_side(pieces, place, path)
    agents = on_ground(agents, pieces, motion)
    ys = [(a.start[1] - a.radius, max(a.start[1], a.goal[1]) + a.radius) for a in agents]
    low, high = min(y[0] for y in ys), max(y[1] for y in ys)
    made = _obstacles(pieces, low, high, names, np.array([a.start for a in agents], float).reshape(-1, 3))
    return Environment(path, encoding(path), tuple(pieces), tuple(made), tuple(files), has_ground(pieces, low)), agents


def _warn_if_on_its_side(pieces, place, path: Path) -> None:
    """A `LooksWrong` warning when the world looks like it lies on its side, naming the axis of its own nearest the way most of it faces."""
    side = lies_on_its_side(pieces)
    if side is None:
        return
    way, height, depth = side
    own = placement.turn(place).T @ way
    axis = "x" if abs(own[0]) > abs(own[2]) else "z"
    warnings.warn(LooksWrong(f"looks like it lies on its side: most of its surface faces ±{axis.upper()}, and it is {height:.3g} m tall "
                             f"but {depth:.3g} m deep that way; if +{axis.upper()} is its up axis, set up = \"{axis}\" in "
                             f"[world.environment_placement] (up = \"y\" keeps it as it is)", file=str(path)))


def parts(path, placement: np.ndarray | None = None) -> tuple[list[Part], list[Path]]:
    """The environment's pieces in scenario coordinates (`placement`, 4 x 4, applied last), and the
    files read for them."""
    path = Path(path)
    placement = np.eye(4) if placement is None else placement
    if encoding(path) in MESHES:
        return _mesh_parts(path, placement), [path]
    files: dict[Path, list] = {}  # each file read once, however many Inlines name it

    def read(file: Path) -> list:
        if file.resolve() not in files:
            files[file.resolve()] = scene_nodes(file)
        return files[file.resolve()]

    with np.errstate(over="ignore", invalid="ignore"):  # a file's huge numbers overflow to inf, which the pieces refuse
        found, assets = placed(read(path), path, read)
        pieces = _placed_parts(found, placement)
    return pieces, [path.resolve(), *(f for f in files if f != path.resolve()), *assets]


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
        pieces.append(mesh_part(str(node), vertices, np.asarray(mesh.faces, np.int64), path, color=base_color(mesh.visual), within=(str(node),)))
    return pieces


def base_color(visual) -> tuple[float, float, float] | None:
    """A trimesh mesh's colour as one RGB (0-1): its material's base colour (glTF's
    `baseColorFactor`, an OBJ's diffuse colour) times its texture's mean colour, or its faces' mean
    colour; None where it has none of these (it is drawn in the default grey)."""
    material = getattr(visual, "material", None)
    if material is not None:
        factor = material.baseColorFactor if hasattr(material, "baseColorFactor") else getattr(material, "diffuse", None)
        image = getattr(material, "baseColorTexture", None) or getattr(material, "image", None)
        if factor is None and image is None:
            return None
        rgb = np.ones(3) if factor is None else np.asarray(factor, float)[:3] / 255
        if image is not None:
            rgb = rgb * np.asarray(image.convert("RGB"), float).reshape(-1, 3).mean(axis=0) / 255
    elif getattr(visual, "kind", None) in ("face", "vertex"):
        rgb = np.asarray(visual.face_colors, float)[:, :3].mean(axis=0) / 255
    else:
        return None
    return tuple(round(float(c), 4) for c in rgb)
