"""Mesh obstacles by their surface: a signed-distance field baked once on a grid, read trilinearly.

The field lives in the mesh's own frame (vertices centred on their minimum bounding sphere). A mesh
obstacle at `center`, scaled by `scale` and turned by `yaw` about +Y (as the exported world draws
it: `world = center + R(yaw)·scale·local`) is queried at `local = R(-yaw)(p - center) / scale`.
"""

from __future__ import annotations

import weakref
from dataclasses import dataclass

import numpy as np
from scipy import ndimage

NODES = 100_000  # grid nodes per mesh, the finest cells they allow: the bake costs 1-4 µs a node
MARGIN = 3  # cells of free space around the mesh's bounding box
_EPS = 1e-12


@dataclass(frozen=True, eq=False)
class MeshField:
    """Distance and unit outward normal `values (4, I, J, K)` on the nodes `origin + step·(i, j, k)`,
    negative inside a closed mesh, unsigned (never negative) for an open one; and the nodes'
    nearest surface points `closest (I, J, K, 3)`."""

    origin: np.ndarray
    step: float
    values: np.ndarray
    closest: np.ndarray
    radius: float  # of the mesh's bounding sphere about the local origin: the broad-phase bound

    def distance(self, local):
        """Distance `d (N,)` and unit normal `n (N, 3)` at points `local (N, 3)` of the mesh's frame:
        trilinear inside the grid; outside it, straight to the surface point nearest to the grid node
        nearest to the point (an upper bound, close once the point is a few cells away)."""
        top = self.origin + self.step * (np.array(self.closest.shape[:3]) - 1)
        u = (np.clip(local, self.origin, top) - self.origin) / self.step
        v = np.stack([ndimage.map_coordinates(c, u.T, order=1, mode="nearest") for c in self.values], axis=-1)
        d, n = v[:, 0], v[:, 1:]
        outside = np.any((local < self.origin) | (local > top), axis=1)
        if outside.any():
            n[outside] = local[outside] - self.closest[tuple(np.rint(u[outside]).astype(int).T)]
            d[outside] = np.linalg.norm(n[outside], axis=1)
        length = np.linalg.norm(n, axis=1)
        n /= np.maximum(length, _EPS)[:, None]
        n[length < _EPS] = (1.0, 0.0, 0.0)
        return d, n


def bake(mesh, nodes: int = NODES) -> MeshField:
    """The field of a `scenario.model.Mesh`: exact distances at the nodes (libigl), signed when
    the mesh is closed (watertight, consistently wound), and their exact gradients as normals."""
    import igl
    import trimesh

    tm = trimesh.Trimesh(mesh.vertices, mesh.faces)
    solid = tm.is_watertight and tm.is_winding_consistent
    if solid and tm.volume < 0:
        tm.invert()  # inward-facing triangles: the pseudonormal sign needs them outward
    lo, hi = tm.bounds
    # odd node counts put a node at the box's centre, where symmetric meshes have their ridges;
    # the first step is far too fine: coarsened until the grid has at most `nodes`
    step = float((hi - lo).max()) / nodes
    while (shape := 2 * (np.ceil((hi - lo) / (2 * step)).astype(int) + MARGIN) + 1).prod() > nodes:
        step *= (shape.prod() / nodes) ** (1 / 3)
    origin = (lo + hi) / 2 - step * (shape - 1) / 2
    points = origin + step * np.stack(np.meshgrid(*map(np.arange, shape), indexing="ij"), axis=-1).reshape(-1, 3)
    sign = igl.SIGNED_DISTANCE_TYPE_PSEUDONORMAL if solid else igl.SIGNED_DISTANCE_TYPE_UNSIGNED
    d, face, closest = igl.signed_distance(points, np.asarray(tm.vertices, float), np.asarray(tm.faces, np.int64), sign_type=sign)[:3]
    away = points - closest
    length = np.linalg.norm(away, axis=1)
    outward = np.where(d < 0, -1.0, 1.0) / np.maximum(length, _EPS)
    normal = np.where((length > _EPS)[:, None], away * outward[:, None], tm.face_normals[face])  # a node on the surface: its face's
    values = np.ascontiguousarray(np.concatenate([d[:, None], normal], axis=1).T.reshape(4, *shape))
    return MeshField(origin=origin, step=step, values=values, closest=closest.reshape(*shape, 3), radius=float(mesh.radius))


_baked: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def field_of(mesh) -> MeshField:
    """The mesh's field, baked on first use and shared by every obstacle that uses the mesh."""
    field = _baked.get(mesh)
    if field is None:
        field = _baked[mesh] = bake(mesh)
    return field


def mesh_distance(points, center, field: MeshField, scale: float, yaw: float):
    """Distance `d (P,)` (negative inside) and unit outward normal `n (P, 3)` from points `(P, 3)` to
    one baked mesh placed at `center` (one, or one per point), scaled by `scale` and turned by `yaw`
    about +Y."""
    cos, sin = np.cos(yaw), np.sin(yaw)
    v = (np.asarray(points, float).reshape(-1, 3) - np.asarray(center, float)) / scale
    d, n = field.distance(np.stack([cos * v[:, 0] - sin * v[:, 2], v[:, 1], sin * v[:, 0] + cos * v[:, 2]], axis=-1))
    return scale * d, np.stack([cos * n[:, 0] + sin * n[:, 2], n[:, 1], -sin * n[:, 0] + cos * n[:, 2]], axis=-1)
