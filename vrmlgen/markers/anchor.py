"""The anchor: a marker pose from OpenCV as VRML/X3D numbers.

OpenCV gives `X_cam = R·X_marker + t` (camera x right, y down, z forward; marker x right, y up,
z out of its face). VRML/X3D cameras look down -Z with +Y up: `C = diag(1, -1, -1)`. `M` turns
the scene's +Y onto the marker normal (+90 degrees about X). `scale` is world metres per marker
metre: the scene is drawn `scale` times its size on the marker.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

C = np.diag([1.0, -1.0, -1.0])
M = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])


def axis_angle(matrix) -> tuple[float, float, float, float]:
    """A rotation matrix as VRML's SFRotation (unit axis, angle in radians); identity is `0 0 1 0`."""
    from scipy.spatial.transform import Rotation

    vector = Rotation.from_matrix(np.asarray(matrix, float)).as_rotvec()
    angle = float(np.linalg.norm(vector))
    if angle < 1e-12:
        return (0.0, 0.0, 1.0, 0.0)
    return (*(float(v) for v in vector / angle), angle)


def rotation_matrix(sf_rotation) -> np.ndarray:
    """SFRotation (x, y, z, angle) back to a matrix."""
    from scipy.spatial.transform import Rotation

    axis = np.asarray(sf_rotation[:3], float)
    return Rotation.from_rotvec(axis / np.linalg.norm(axis) * sf_rotation[3]).as_matrix()


@dataclass(frozen=True)
class Anchor:
    """One marker pose (R, t in metres, OpenCV camera axes) and the scene's scale on it."""

    rotation: np.ndarray
    translation: np.ndarray
    scale: float = 1.0

    # camera-fixed form: the Viewpoint at the origin, the scene in this Transform
    @property
    def transform_rotation(self):
        return axis_angle(C @ self.rotation @ M)

    @property
    def transform_translation(self) -> tuple:
        return tuple(C @ self.translation)

    # marker-fixed form: the scene stays, the Viewpoint moves
    @property
    def viewpoint_orientation(self):
        return axis_angle(M.T @ self.rotation.T @ C)

    @property
    def viewpoint_position(self) -> tuple:
        return tuple(-M.T @ self.rotation.T @ self.translation / self.scale)


def backdrop(camera, distance: float) -> tuple[tuple, tuple]:
    """Centre (VRML camera axes) and (width, height) of the quad that shows the undistorted photo at
    `distance` so that every pixel lies on its own ray: principal point and fx != fy included."""
    (w, h), fx, fy, cx, cy = camera.image_size, camera.fx, camera.fy, camera.cx, camera.cy
    d = distance
    centre = (((w - 1) / 2 - cx) / fx * d, (cy - (h - 1) / 2) / fy * d, -d)
    return centre, (w / fx * d, h / fy * d)
