"""Mesh obstacles by their surface: exact distances to their triangles, whatever the mesh's extent.

A mesh's triangles go into a bounding-volume hierarchy once (`sim/triangles.py`, compiled); each
query then finds the nearest point of the surface. The distance is signed (negative inside) when
the mesh is closed (watertight, consistently wound), unsigned otherwise. The tree lives in the
mesh's own frame (vertices centred on their bounding sphere). A mesh obstacle at `center`, scaled
by `scale` and turned by `yaw` about +Y (as the exported world draws it: `world = center +
R(yaw)·scale·local`) is queried at `local = R(-yaw)(p - center) / scale`.
"""

from __future__ import annotations

import weakref
from dataclasses import dataclass

import numpy as np

from . import triangles


@dataclass(frozen=True, eq=False)
class Surface:
    """A mesh's triangles `corners (F, 3, 3)` in the hierarchy's leaf order, its nodes' boxes and
    children, each triangle's pseudonormals by feature (`triangles.FACE`, `EDGE + k`, `CORNER + k`)
    and whether the mesh is closed."""

    corners: np.ndarray
    node_lo: np.ndarray
    node_hi: np.ndarray
    first: np.ndarray
    count: np.ndarray
    feature_normal: np.ndarray
    solid: bool

    def distance(self, local):
        """Distance `d (N,)` and unit outward normal `n (N, 3)` at points `local (N, 3)` of the mesh's frame."""
        local = np.ascontiguousarray(local, float).reshape(-1, 3)
        if not len(self.corners):  # lines and points only: nothing to meet
            return np.full(len(local), np.inf), np.tile((1.0, 0.0, 0.0), (len(local), 1))
        return triangles.nearest(local, self.corners, self.node_lo, self.node_hi, self.first, self.count, self.feature_normal, self.solid)


def prepare(mesh) -> Surface:
    """The surface of a `scenario.model.Mesh`: its triangles of non-zero area in a hierarchy, with
    angle-weighted pseudonormals at their corners and edges, outward from each of its bodies when
    the mesh is closed."""
    import trimesh

    tm = trimesh.Trimesh(mesh.vertices, mesh.faces)  # duplicate vertices merged: a closed mesh is seen as one
    solid = bool(tm.is_watertight and tm.is_winding_consistent)
    if solid:
        tm.fix_normals(multibody=True)  # each closed body wound outward (exports mix both senses): the pseudonormals must point out
    face_normal = tm.face_normals  # zero for a triangle of no area
    corner_normal = _summed(tm.faces, np.nan_to_num(tm.face_angles)[:, :, None] * face_normal[:, None, :], len(tm.vertices))
    edge_normal = _summed(tm.faces_unique_edges, np.repeat(face_normal[:, None, :], 3, axis=1), len(tm.edges_unique))
    feature_normal = np.concatenate([face_normal[:, None], edge_normal[tm.faces_unique_edges], corner_normal[tm.faces]], axis=1)
    kept = np.flatnonzero(tm.area_faces > 1e-12 * float(tm.scale) ** 2)
    corners = tm.triangles[kept]
    order, node_lo, node_hi, first, count = (triangles.build(corners.min(axis=1), corners.max(axis=1), corners.mean(axis=1)) if len(kept)
                                             else (np.empty(0, int), np.empty((0, 3)), np.empty((0, 3)), np.empty(0, int), np.empty(0, int)))
    return Surface(np.ascontiguousarray(corners[order]), node_lo, node_hi, first, count,
                   np.ascontiguousarray(feature_normal[kept][order]), solid)


def _summed(index, vectors, size: int) -> np.ndarray:
    """`out (size, 3)`: the sum of the `vectors (..., 3)` at each `index (...)`."""
    return np.stack([np.bincount(index.ravel(), vectors[..., k].ravel(), size) for k in range(3)], axis=1)


_prepared: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def surface_of(mesh) -> Surface:
    """The mesh's surface, prepared on first use and shared by every obstacle that uses the mesh."""
    surface = _prepared.get(mesh)
    if surface is None:
        surface = _prepared[mesh] = prepare(mesh)
    return surface


def mesh_distance(points, center, surface: Surface, scale: float, yaw: float):
    """Distance `d (P,)` (negative inside) and unit outward normal `n (P, 3)` from points `(P, 3)` to
    one mesh placed at `center` (one, or one per point), scaled by `scale` and turned by `yaw`
    about +Y."""
    cos, sin = np.cos(yaw), np.sin(yaw)
    v = (np.asarray(points, float).reshape(-1, 3) - np.asarray(center, float)) / scale
    d, n = surface.distance(np.stack([cos * v[:, 0] - sin * v[:, 2], v[:, 1], sin * v[:, 0] + cos * v[:, 2]], axis=-1))
    return scale * d, np.stack([cos * n[:, 0] + sin * n[:, 2], n[:, 1], -sin * n[:, 0] + cos * n[:, 2]], axis=-1)
