"""A square marker's pose from its corners: IPPE's two planar solutions, the better one (or in
video the one nearer the previous frame when both fit), refined by Levenberg-Marquardt.

Both errors are per point: the RMS distance between each corner and its projection, in pixels.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

AMBIGUITY_RATIO = 2.0  # the other solution is a contender when its error is within this factor ...
AMBIGUOUS_PX = 1.0  # ... or within this many pixels: corners on real photos are not better than that


@dataclass(frozen=True)
class Pose:
    rotation: np.ndarray  # R of X_cam = R·X_marker + t
    translation: np.ndarray  # t, metres
    error: float  # RMS reprojection error of the corners, pixels per point
    other_error: float  # the same for IPPE's other solution

    @property
    def ambiguous(self) -> bool:
        """Both solutions fit the corners about as well: the corners cannot tell them apart."""
        return _contender(self.error, self.other_error)


def _contender(error: float, other: float) -> bool:
    return other <= max(AMBIGUITY_RATIO * error, AMBIGUOUS_PX)


def object_points(size: float) -> np.ndarray:
    """The marker's corners in its own frame (IPPE_SQUARE's order)."""
    h = size / 2
    return np.array([[-h, h, 0], [h, h, 0], [h, -h, 0], [-h, -h, 0]], float)


def solve_pose(corners: np.ndarray, camera, size: float, previous: np.ndarray | None = None) -> Pose:
    """The pose from corners in undistorted pixels; `previous`: last frame's rotation, which decides
    between two solutions that fit about as well."""
    import cv2

    objects = object_points(size)
    _, rvecs, tvecs, per_coordinate = cv2.solvePnPGeneric(objects, corners, camera.matrix, None, flags=cv2.SOLVEPNP_IPPE_SQUARE)
    errors = list(np.sqrt(2) * np.ravel(per_coordinate))  # OpenCV's RMS over the 2N coordinates, made per point
    order = list(np.argsort(errors))
    best = order[0]
    if previous is not None and len(order) > 1 and _contender(errors[best], errors[order[1]]):
        best = min(order[:2], key=lambda k: _angle_between(cv2.Rodrigues(rvecs[k])[0], previous))
    rvec, tvec = cv2.solvePnPRefineLM(objects, corners, camera.matrix, None, rvecs[best].copy(), tvecs[best].copy())
    other = min((errors[k] for k in order if k != best), default=float("inf"))
    return Pose(cv2.Rodrigues(rvec)[0], tvec.ravel(), _error(objects, corners, camera, rvec, tvec), other)


def _error(objects, corners, camera, rvec, tvec) -> float:
    """RMS distance per point between the corners and their pinhole projection."""
    import cv2

    seen = objects @ cv2.Rodrigues(rvec)[0].T + np.ravel(tvec)
    projected = seen @ camera.matrix.T
    return float(np.sqrt(np.mean(np.sum((projected[:, :2] / projected[:, 2:] - corners) ** 2, axis=1))))


def _angle_between(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.arccos(np.clip((np.trace(a.T @ b) - 1) / 2, -1, 1)))
