"""Where an environment goes (`[world.environment_placement]`): scaled, its up axis turned onto +Y,
turned by the yaw about +Y, then moved by the translation."""

from __future__ import annotations

import numpy as np

from .walk import rotation_matrix

AXES = {"x": (1.0, 0.0, 0.0), "y": (0.0, 1.0, 0.0), "z": (0.0, 0.0, 1.0)}


def turn(place) -> np.ndarray:
    """The placement's rotation (3 x 3): the smallest turn that brings the world's `up` axis onto +Y
    (+Z: -90 degrees about +X, Blender's convention; -Y: half a turn about +X), then the yaw."""
    return rotation_matrix((0.0, 1.0, 0.0, place.yaw)) @ _upright(place.up or "y")


def matrix(place) -> np.ndarray:
    """The 4 x 4 matrix of a placement: scale, then `turn`, then the translation."""
    out = np.eye(4)
    out[:3, :3] = turn(place) * place.scale
    out[:3, 3] = place.translation
    return out


def axis_angle(place) -> tuple[float, float, float, float]:
    """`turn` as a VRML rotation (x, y, z, angle in radians)."""
    from scipy.spatial.transform import Rotation

    vector = Rotation.from_matrix(turn(place)).as_rotvec()
    angle = float(np.linalg.norm(vector))
    x, y, z = vector / angle if angle > 1e-12 else (0.0, 1.0, 0.0)
    return float(x), float(y), float(z), angle


def _upright(up: str) -> np.ndarray:
    sign, axis = (-1.0 if up.startswith("-") else 1.0), np.array(AXES[up.lstrip("-")])
    across = np.cross(sign * axis, AXES["y"])
    if not across.any():  # +Y: no turn; -Y: half a turn about +X
        return np.eye(3) if sign > 0 else np.diag([1.0, -1.0, -1.0])
    return rotation_matrix((*across, np.pi / 2))
