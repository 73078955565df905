"""Whether an environment looks like it lies on its side (read with the wrong up axis): most of its
surface faces one horizontal way (more than ONE_WAY times as much as faces any other way), and it is
taller than it is deep that way. A Z-up world (Blender's exports) read as Y-up has its ground and
floors standing upright, so both hold; a town, a castle on its hills or a room with its floor and
ceiling, the right way up, hold neither, nor does a square tower. A corridor narrower than it is
tall can look alike: `up = "y"` says it stands as it is."""

from __future__ import annotations

import numpy as np

from ..scenario.model import BoxObstacle, CylinderObstacle
from .ground import footprint
from .obstacles import Part

ONE_WAY = 1.2  # the area facing the way most does is this many times the next way's, at least


def lies_on_its_side(pieces: list[Part]) -> tuple[np.ndarray, float, float] | None:
    """(the horizontal direction most of the surface faces, the height, the depth along it) when
    the pieces look like a world on its side, else None."""
    if not pieces:
        return None
    facing = sum(_facing(p) for p in pieces)
    values, vectors = np.linalg.eigh(facing)
    way = vectors[:, -1]  # the direction most area faces
    if abs(way[1]) > np.sqrt(0.5) or values[-1] <= ONE_WAY * values[-2]:
        return None
    way = np.array([way[0], 0.0, way[2]]) / np.hypot(way[0], way[2])
    spans = np.array([_span(p, way) for p in pieces])
    height = max(p.high for p in pieces) - min(p.low for p in pieces)
    depth = spans[:, 1].max() - spans[:, 0].min()
    return (way, height, depth) if height > depth else None


def _facing(piece: Part) -> np.ndarray:
    """The piece's area tensor (3 x 3): the sum over its surface of `n nᵀ dA`."""
    if piece.primitive is None:
        a, b, c = (piece.vertices[piece.faces[:, k]] for k in range(3))
        cross = np.cross(b - a, c - a)
        length = np.linalg.norm(cross, axis=1)
        keep = length > 0
        return np.einsum("fi,fj->ij", cross[keep], cross[keep] / length[keep, None]) / 2
    kind, fields = piece.primitive
    if kind is BoxObstacle:
        x, z = _box_axes(fields["yaw"])
        sx, sy, sz = fields["size"]
        return 2 * (sy * sz * np.outer(x, x) + sx * sz * np.diag([0.0, 1.0, 0.0]) + sx * sy * np.outer(z, z))
    r = fields["radius"]
    if kind is CylinderObstacle:
        return np.pi * r * np.diag([fields["height"], 2 * r, fields["height"]])
    return 4 * np.pi * r * r / 3 * np.eye(3)


def _span(piece: Part, way: np.ndarray) -> tuple[float, float]:
    """The extent along the horizontal direction `way` of the piece's footprint (its x-z bounds)."""
    low, high = footprint(piece)
    along = np.array([[x, z] for x in (low[0], high[0]) for z in (low[1], high[1])]) @ way[[0, 2]]
    return float(along.min()), float(along.max())


def _box_axes(yaw: float) -> tuple[np.ndarray, np.ndarray]:
    """A box's own x and z axes once turned by `yaw` about +Y."""
    c, s = np.cos(yaw), np.sin(yaw)
    return np.array([c, 0.0, -s]), np.array([s, 0.0, c])
