"""A geometry node's triangles in its own coordinates (VRML/X3D defaults), for the shapes that are
not kept as primitives."""

from __future__ import annotations

import numpy as np

from ..errors import ScenarioError
from .nodes import SceneNode
from .walk import rotation_matrix

ROUND_SECTIONS = 24  # the facets round a cylinder or cone made a mesh


def triangles(node: SceneNode) -> tuple[np.ndarray, np.ndarray]:
    """(vertices (V, 3), faces (F, 3)) of the geometry node."""
    import trimesh

    kind = node.type
    if kind == "Box":
        mesh = trimesh.creation.box(extents=node.size("size", [2, 2, 2]))
        return np.asarray(mesh.vertices), np.asarray(mesh.faces)
    if kind == "Sphere":
        mesh = trimesh.creation.icosphere(subdivisions=2, radius=float(node.size("radius", [1])[0]))
        return np.asarray(mesh.vertices), np.asarray(mesh.faces)
    if kind in ("Cylinder", "Cone"):
        height = float(node.size("height", [2])[0])
        if kind == "Cylinder":
            mesh = trimesh.creation.cylinder(radius=float(node.size("radius", [1])[0]), height=height, sections=ROUND_SECTIONS)
        else:  # trimesh's cone stands on z = 0 with its apex at z = height
            mesh = trimesh.creation.cone(radius=float(node.size("bottomRadius", [1])[0]), height=height, sections=ROUND_SECTIONS)
            mesh.apply_translation((0, 0, -height / 2))
        vertices = np.asarray(mesh.vertices)[:, [0, 2, 1]] * (1, 1, -1)  # trimesh's +z axis to VRML's +y
        return vertices, np.asarray(mesh.faces)[:, ::-1]
    if kind == "IndexedFaceSet":
        return _points(node), _fans(node.ints("coordIndex"), node)
    if kind == "IndexedTriangleSet":
        return _points(node), _index_triangles(node.ints("index"), node)
    if kind == "TriangleSet":
        points = _points(node)
        return points, np.arange(len(points) // 3 * 3).reshape(-1, 3)
    if kind == "ElevationGrid":
        return _elevation_grid(node)
    if kind == "Extrusion":
        return _extrusion(node)
    raise ScenarioError(f"no triangles for a {kind}", field=node.label())


def _points(node: SceneNode) -> np.ndarray:
    coord = node.node("coord")
    return coord.rows("point", 3) if coord is not None else np.zeros((0, 3))


def _fans(index: np.ndarray, node: SceneNode) -> np.ndarray:
    """Polygons separated by -1, each split into a fan of triangles round its first vertex."""
    separator = index < 0
    polygon = np.cumsum(separator) - separator  # each entry's polygon number
    first = np.flatnonzero(np.r_[True, separator[:-1]] & ~separator)  # where each polygon starts
    start = np.full(polygon[-1] + 1 if len(index) else 0, -1)
    start[polygon[first]] = first
    at = np.arange(len(index))
    corner = ~separator & (at - start[polygon] >= 2) if len(index) else separator  # the third vertex on of a polygon
    faces = np.column_stack([index[start[polygon[corner]]], index[at[corner] - 1], index[corner]])
    return _checked(faces, node)


def _index_triangles(index: np.ndarray, node: SceneNode) -> np.ndarray:
    return _checked(index[: len(index) // 3 * 3].reshape(-1, 3), node)


def _checked(faces: np.ndarray, node: SceneNode) -> np.ndarray:
    count = len(_points(node))
    if faces.size and (faces.min() < 0 or faces.max() >= count):
        raise ScenarioError(f"expected indices below the {count} points, got {int(faces.max())}", field=f"{node.label()}.index")
    return faces


def _elevation_grid(node: SceneNode) -> tuple[np.ndarray, np.ndarray]:
    nx, nz = (int(node.vector(n, [0])[0]) for n in ("xDimension", "zDimension"))
    heights = node.floats("height", [])
    if nx < 2 or nz < 2 or len(heights) != nx * nz:
        raise ScenarioError(f"expected xDimension x zDimension ({nx} x {nz}) heights, got {len(heights)}", field=node.label())
    dx, dz = (float(node.size(n, [1])[0]) for n in ("xSpacing", "zSpacing"))
    x, z = np.meshgrid(np.arange(nx) * dx, np.arange(nz) * dz)
    vertices = np.column_stack([x.ravel(), heights, z.ravel()])
    k = (np.arange(nz - 1)[:, None] * nx + np.arange(nx - 1)).ravel()
    faces = np.concatenate([np.column_stack([k, k + nx, k + 1]), np.column_stack([k + 1, k + nx, k + nx + 1])])
    return vertices, faces


def _extrusion(node: SceneNode) -> tuple[np.ndarray, np.ndarray]:
    """The cross-section swept along the spine (the spine-aligned frames of the VRML spec), scaled and
    turned per spine point, with its caps."""
    section = node.rows("crossSection", 2, [1, 1, 1, -1, -1, -1, -1, 1, 1, 1])
    spine = node.rows("spine", 3, [0, 0, 0, 0, 1, 0])
    scales = node.rows("scale", 2, [1, 1])
    turns = node.rows("orientation", 4, [0, 0, 1, 0])
    if not (len(spine) and len(scales) and len(turns)):
        node.fail("spine", "expected at least one spine point, scale and orientation")
    n = len(spine)
    frames = _spine_frames(spine)
    rings = []
    for k in range(n):
        sx, sz = scales[min(k, len(scales) - 1)]
        local = np.column_stack([section[:, 0] * sx, np.zeros(len(section)), section[:, 1] * sz])
        turned = local @ rotation_matrix(turns[min(k, len(turns) - 1)]).T
        rings.append(spine[k] + turned @ frames[k].T)
    vertices = np.concatenate(rings)
    m = len(section)
    j = np.arange(m - 1)
    faces = [np.column_stack([k * m + j, (k + 1) * m + j, k * m + j + 1]) for k in range(n - 1)]
    faces += [np.column_stack([k * m + j + 1, (k + 1) * m + j, (k + 1) * m + j + 1]) for k in range(n - 1)]
    fan = np.arange(1, m - 1)
    for cap, ring in (("beginCap", 0), ("endCap", n - 1)):
        if node.flag(cap, True) and m >= 3:
            faces.append(np.column_stack([np.full(m - 2, ring * m), ring * m + fan, ring * m + fan + 1]))
    return vertices, np.concatenate(faces).astype(np.int64) if faces else np.zeros((0, 3), np.int64)


def _spine_frames(spine: np.ndarray) -> list[np.ndarray]:
    """Each spine point's (X, Y, Z) axes as matrix columns (the VRML spec's spine-aligned cross-section
    plane): Y along the spine, Z across its bend, kept from flipping; a straight spine's frame turns
    +Y onto it."""
    n = len(spine)
    ahead, behind = spine[np.minimum(np.arange(n) + 1, n - 1)], spine[np.maximum(np.arange(n) - 1, 0)]
    ys = ahead - behind
    zs = [np.cross(ahead[k] - spine[k], behind[k] - spine[k]) if 0 < k < n - 1 else np.zeros(3) for k in range(n)]
    defined = [k for k in range(n) if np.linalg.norm(zs[k]) > 1e-12]
    if not defined:  # straight: +Y turned onto the spine's direction
        y = (spine[-1] - spine[0]) / (np.linalg.norm(spine[-1] - spine[0]) or 1.0)
        axis = np.cross([0.0, 1, 0], y)
        angle = np.arctan2(np.linalg.norm(axis), y[1])
        turn = rotation_matrix([*axis, angle]) if np.linalg.norm(axis) > 1e-12 else (np.eye(3) if y[1] >= 0 else np.diag([1.0, -1, -1]))
        return [turn] * n
    frames, last = [], zs[defined[0]]
    for k in range(n):
        z = zs[k] if np.linalg.norm(zs[k]) > 1e-12 else last
        z = z / np.linalg.norm(z)
        z = -z if np.dot(z, last) < 0 else z
        y = ys[k] / (np.linalg.norm(ys[k]) or 1.0)
        frames.append(np.column_stack([np.cross(y, z), y, z]))
        last = z
    return frames
