"""A square marker's pose from its corners: IPPE's two planar solutions, the better one (or in
video the one nearer the previous frame when both fit), refined to the least reprojection error
(Gauss-Newton, every marker of a photo at once).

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


def solve_poses(corners, camera, size: float, previous=None) -> list[Pose]:
    """The poses of markers from their corners (M, 4, 2) in undistorted pixels: IPPE per marker, the
    refinement of all at once. `previous`: per marker, last frame's rotation or None, which decides
    between two solutions that fit about as well."""
    import cv2
    from scipy.spatial.transform import Rotation

    objects = object_points(size)
    corners = np.asarray(corners, float).reshape(-1, 4, 2)
    starts, others = [], []
    for seen, before in zip(corners, previous or [None] * len(corners)):
        _, rvecs, tvecs, per_coordinate = cv2.solvePnPGeneric(objects, seen, camera.matrix, None, flags=cv2.SOLVEPNP_IPPE_SQUARE)
        errors = (np.sqrt(2) * np.ravel(per_coordinate)).tolist()  # OpenCV's RMS over the 2N coordinates, made per point
        order = sorted(range(len(errors)), key=errors.__getitem__)
        best = order[0]
        if before is not None and len(order) > 1 and _contender(errors[best], errors[order[1]]):
            best = min(order[:2], key=lambda k: _angle_between(cv2.Rodrigues(rvecs[k])[0], before))
        starts.append(np.concatenate([rvecs[best].ravel(), tvecs[best].ravel()]))
        others.append(min((errors[k] for k in order if k != best), default=float("inf")))
    if not starts:
        return []
    starts = np.array(starts)
    rotations, translations, errors = _refine(objects, corners, camera.matrix, Rotation.from_rotvec(starts[:, :3]).as_matrix(), starts[:, 3:])
    return [Pose(*pose) for pose in zip(rotations, translations, errors, others)]


ITERATIONS, CONVERGED = 20, 1e-7  # Gauss-Newton steps at most; a step this small (radians, metres) ends them: each is
# about a thousandth of the one before, so the next would move a corner by some 1e-7 px


def _refine(objects, corners, K, R, t):
    """(R, t, RMS error per point) minimising the corners' reprojection error, all markers at once:
    Gauss-Newton on a rotation increment exp([w]x)·R and a translation increment (the minimum that
    OpenCV's solvePnPRefineLM reaches, without a call per marker)."""
    from scipy.spatial.transform import Rotation

    for _ in range(ITERATIONS):
        residual, J = _reprojection(objects, corners, K, R, t)
        H = J.transpose(0, 2, 1) @ J
        H += 1e-12 * np.trace(H, axis1=1, axis2=2)[:, None, None] * np.eye(6)  # never singular
        step = -np.linalg.solve(H, J.transpose(0, 2, 1) @ residual[..., None])[..., 0]
        R, t = Rotation.from_rotvec(step[:, :3]).as_matrix() @ R, t + step[:, 3:]
        if np.abs(step).max() < CONVERGED:
            break
    residual, _ = _reprojection(objects, corners, K, R, t)
    return R, t, np.sqrt(np.mean(np.sum(residual.reshape(-1, 4, 2) ** 2, axis=2), axis=1))


def _reprojection(objects, corners, K, R, t):
    """Per marker, the corners' pinhole projections minus the corners (M, 8), and their Jacobian
    (M, 8, 6) with respect to the rotation increment and the translation."""
    rotated = objects @ R.transpose(0, 2, 1)  # (M, 4, 3): R·X
    projected = (rotated + t[:, None]) @ K.T
    depth = projected[..., 2:]
    uv = projected[..., :2] / depth
    d_uv = (K[:2] - uv[..., None] * K[2]) / depth[..., None]  # (M, 4, 2, 3): d(u, v) / d(camera point)
    x, y, z = rotated[..., 0], rotated[..., 1], rotated[..., 2]
    zero = np.zeros_like(x)
    d_turn = np.stack([np.stack([zero, z, -y], -1), np.stack([-z, zero, x], -1), np.stack([y, -x, zero], -1)], -2)  # -[R·X]x
    J = np.concatenate([d_uv @ d_turn, d_uv], axis=-1).reshape(len(R), 8, 6)
    return (uv - corners).reshape(len(R), 8), J


def _angle_between(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.arccos(np.clip((np.trace(a.T @ b) - 1) / 2, -1, 1)))
