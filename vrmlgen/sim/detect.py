"""Collision detection: the paper's SPD (eqs. 1-3) and SSD (eqs. 4-5), vectorised.

Every `*_distance` function takes sphere centres `points (..., 3)` and objects broadcast against
them (their `centers (..., 3)` and sizes), and returns the distance from each centre to its object's
surface `d (...)` (negative inside) with the unit normal `n (..., 3)` at the nearest surface point,
pointing away from the object: the direction of the repulsive field (eq. 6, "180 degrees" from the
object). Pairs (P points against P objects) and tables (`points[:, None]` against K objects: N x K)
are the same call. A sphere of radius r hits an object when `d <= r`.
"""

from __future__ import annotations

from enum import IntEnum

import numpy as np

from . import kernels

_EPS = 1e-12


class Contact(IntEnum):
    """The three SSD states of Tables I and II."""

    APART = 0  # d > r1 + r2
    TOUCHING = 1  # d = r1 + r2 within the tolerance
    PENETRATING = 2  # d < r1 + r2


def plane_offset(normal, point) -> np.ndarray:
    """Eq. 2: `D = -P0·n` for a unit normal n and a point P0 on the plane."""
    return -np.einsum("...i,...i->...", np.asarray(point, float), np.asarray(normal, float))


def spd_distance(points, normals, offsets):
    """Eq. 3: signed distance `d = n·C + D` of each centre to its plane."""
    normals = np.asarray(normals, float)
    d = np.einsum("...i,...i->...", np.asarray(points, float), normals) + np.asarray(offsets, float)
    return d, np.broadcast_to(normals, (*d.shape, 3))


def plane_distance(points, centers, normals):
    """SPD against the planes through `centers` (their P0)."""
    return spd_distance(points, normals, plane_offset(normals, centers))


def ssd_distance(c1, c2) -> np.ndarray:
    """Eqs. 4-5: `D = C2 - C1`, `d = sqrt(D.x² + D.y² + D.z²)`, broadcasting over leading axes."""
    delta = np.asarray(c2, float) - np.asarray(c1, float)
    return np.sqrt(np.einsum("...i,...i->...", delta, delta))


def ssd_state(d, r1, r2, tol: float = 1e-3):
    """Classify SSD distances: APART, TOUCHING (`|d - (r1+r2)| <= tol`) or PENETRATING."""
    gap = np.asarray(d, float) - (np.asarray(r1, float) + np.asarray(r2, float))
    return np.where(gap > tol, Contact.APART, np.where(gap >= -tol, Contact.TOUCHING, Contact.PENETRATING))


def hit(d, r, tol: float = 0.0):
    """SPD/SSD hit test: the sphere of radius r touches or penetrates (`d <= r`)."""
    return np.asarray(d) <= np.asarray(r) + tol


def sphere_distance(points, centers, radii):
    """Distance from each centre to each sphere's surface (SSD with `d - r1`)."""
    v = np.asarray(points, float) - np.asarray(centers, float)
    dist = np.sqrt(np.einsum("...i,...i->...", v, v))
    n = v / np.maximum(dist, _EPS)[..., None]
    n[dist < _EPS] = (1.0, 0.0, 0.0)
    return dist - np.asarray(radii, float), n


def box_distance(points, centers, half_sizes, yaws):
    """SPD against boxes rotated by `yaw` about +Y: distance to the nearest point, face by face
    (the six planes of eq. 3 in the box's frame: outside, the distance to the nearest point of its
    faces; inside, to the nearest face). Compiled per pair (`kernels.box_distance`)."""
    points, centers, half_sizes = (np.asarray(a, float) for a in (points, centers, half_sizes))
    yaws = np.asarray(yaws, float)
    if points.ndim == 2 and points.shape == centers.shape == half_sizes.shape and yaws.shape == points.shape[:1]:  # pairs, as the engine asks
        d, n = np.empty(len(points)), np.empty(points.shape)
        kernels.box_distance(*map(np.ascontiguousarray, (points, centers, half_sizes, yaws)), d, n)
        return d, n
    shape = np.broadcast_shapes(points.shape[:-1], centers.shape[:-1], half_sizes.shape[:-1], yaws.shape)
    flat = [np.ascontiguousarray(np.broadcast_to(a, (*shape, 3)).reshape(-1, 3)) for a in (points, centers, half_sizes)]
    d, n = np.empty(len(flat[0])), np.empty((len(flat[0]), 3))
    kernels.box_distance(*flat, np.ascontiguousarray(np.broadcast_to(yaws, shape).reshape(-1)), d, n)
    return d.reshape(shape), n.reshape(*shape, 3)


def cylinder_distance(points, centers, radii, half_heights):
    """Distance to vertical capped cylinders: the box formula in (radial, vertical) coordinates."""
    v = np.asarray(points, float) - np.asarray(centers, float)
    rho = np.hypot(v[..., 0], v[..., 2])
    radial = np.where(rho[..., None] > _EPS, np.stack([v[..., 0], np.zeros_like(rho), v[..., 2]], -1) / np.maximum(rho, _EPS)[..., None], (1.0, 0.0, 0.0))
    q = np.stack([rho - np.asarray(radii, float), np.abs(v[..., 1]) - np.asarray(half_heights, float)], axis=-1)
    d, n2 = _rounded_sdf(q, np.stack([np.ones_like(rho), np.sign(v[..., 1])], -1))
    n = n2[..., :1] * radial
    n[..., 1] += n2[..., 1]
    return d, n


def _rounded_sdf(q, signs):
    """Signed distance and normal of an axis-aligned box from `q = |p| - half` per axis."""
    outside = np.maximum(q, 0.0)
    out_len = np.sqrt(np.einsum("...i,...i->...", outside, outside))
    inside = np.minimum(q.max(axis=-1), 0.0)
    signs = np.where(signs == 0, 1.0, signs)
    face = np.eye(q.shape[-1])[q.argmax(axis=-1)] * signs
    n = np.where(out_len[..., None] > _EPS, outside * signs / np.maximum(out_len, _EPS)[..., None], face)
    return out_len + inside, n
