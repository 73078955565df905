"""Markers in a photo: ids, sub-pixel corners and poses (IPPE, ambiguity resolved).

OpenCV 5: `ArucoDetector` over several dictionaries at once (ids come back as a flat array, empty
when nothing is found), corner refinement switched on explicitly (its default is none),
`solvePnPGeneric` with IPPE_SQUARE for both planar solutions, then Levenberg-Marquardt on the
chosen one.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache

import numpy as np

from ..errors import MarkerError
from . import dictionaries
from .anchor import Anchor
from .camera import as_camera
from .images import as_image
from .refine import refine_corners

AMBIGUITY_RATIO = 2.0  # the other IPPE solution is a contender when its error is within this factor


@dataclass(frozen=True)
class Detection:
    marker_id: int
    dictionary: str
    corners: np.ndarray  # (4, 2) pixels in the photo: top-left, top-right, bottom-right, bottom-left
    rotation: np.ndarray  # R of X_cam = R·X_marker + t
    translation: np.ndarray  # t, metres
    error: float  # RMS reprojection error of the corners, pixels
    other_error: float  # the same for IPPE's other solution (close to `error`: an ambiguous view)

    @property
    def rvec(self) -> np.ndarray:
        from scipy.spatial.transform import Rotation

        return Rotation.from_matrix(self.rotation).as_rotvec()

    def anchor(self, scale: float = 1.0) -> Anchor:
        return Anchor(self.rotation, self.translation, scale)

    def to_json(self, camera, scale: float = 1.0) -> dict:
        anchor = self.anchor(scale)
        return {
            "id": self.marker_id, "dictionary": self.dictionary, "corners": self.corners.round(3).tolist(),
            "rvec": self.rvec.round(6).tolist(), "tvec": self.translation.round(6).tolist(),
            "reprojection_error": round(self.error, 4), "other_solution_error": round(self.other_error, 4),
            "anchor": {
                "scale": scale,
                "camera_fixed": {"viewpoint": {"position": [0, 0, 0], "orientation": [0, 0, 1, 0], "fieldOfView": round(camera.field_of_view, 6)},
                                 "transform": {"rotation": _rounded(anchor.transform_rotation), "translation": _rounded(anchor.transform_translation), "scale": scale}},
                "marker_fixed": {"viewpoint": {"position": _rounded(anchor.viewpoint_position), "orientation": _rounded(anchor.viewpoint_orientation),
                                               "fieldOfView": round(camera.field_of_view, 6)}},
            },
        }


def _rounded(values) -> list:
    return [round(float(v), 6) for v in values]


@cache
def _detector(names: tuple[str, ...]):
    """One detector for the dictionaries: their candidate squares found once (OpenCV 4.12's multi-dictionary detection)."""
    import cv2

    params = cv2.aruco.DetectorParameters()
    params.cornerRefinementMethod = cv2.aruco.CORNER_REFINE_SUBPIX
    params.cornerRefinementWinSize = 5
    params.relativeCornerRefinmentWinSize = 0.3
    params.cornerRefinementMaxIterations = 100
    params.cornerRefinementMinAccuracy = 0.001
    detector = cv2.aruco.ArucoDetector(dictionaries.dictionary(names[0]), params)
    detector.setDictionaries([dictionaries.dictionary(name) for name in names])
    return detector


def find_markers(image: np.ndarray, dictionary: str | None = None) -> list[tuple[str, int, np.ndarray]]:
    """(dictionary, id, corners (4, 2)) of every marker found, sorted. Without a dictionary, those of
    `dictionaries.COMMON`, each square read by one family only: the first of them that reads it."""
    import cv2

    gray = image if image.ndim == 2 else cv2.cvtColor(image, cv2.COLOR_BGR2GRAY)
    names = (dictionaries.canonical(dictionary),) if dictionary else dictionaries.COMMON
    corners, ids, _, which = _detector(names).detectMarkersMultiDict(gray)
    candidates = sorted((int(k), int(i), np.asarray(c, float).reshape(4, 2))  # ids flat in OpenCV 5, empty when nothing is found
                        for k, i, c in zip(np.ravel(which), np.ravel(ids), corners))
    found = []
    for k, marker_id, c in candidates:
        if not any(_same_square(c, other) for *_, other in found):
            found.append((names[k], marker_id, c))
    return found


def _same_square(a: np.ndarray, b: np.ndarray) -> bool:
    """Two quads of one marker: centres closer than a quarter of the side."""
    side = np.linalg.norm(a - np.roll(a, 1, axis=0), axis=1).mean()
    return bool(np.linalg.norm(a.mean(0) - b.mean(0)) < 0.25 * side)


def object_points(size: float) -> np.ndarray:
    """The marker's corners in its own frame (IPPE_SQUARE's order)."""
    h = size / 2
    return np.array([[-h, h, 0], [h, h, 0], [h, -h, 0], [-h, -h, 0]], float)


def solve_pose(corners: np.ndarray, camera, size: float, previous: np.ndarray | None = None):
    """(R, t, error, other_error) from corners in undistorted pixels: the better IPPE solution, or in
    video the one nearer the previous rotation when both fit about as well; refined by
    Levenberg-Marquardt."""
    import cv2

    objects = object_points(size)
    _, rvecs, tvecs, errors = cv2.solvePnPGeneric(objects, corners, camera.matrix, None, flags=cv2.SOLVEPNP_IPPE_SQUARE)
    errors = np.asarray(errors, float).ravel()
    order = list(np.argsort(errors))
    best = order[0]
    if previous is not None and len(order) > 1 and errors[order[1]] <= AMBIGUITY_RATIO * max(errors[best], 0.05):
        best = min(order[:2], key=lambda k: _angle_between(cv2.Rodrigues(rvecs[k])[0], previous))
    rvec, tvec = cv2.solvePnPRefineLM(objects, corners, camera.matrix, None, rvecs[best].copy(), tvecs[best].copy())
    projected, _ = cv2.projectPoints(objects, rvec, tvec, camera.matrix, None)
    error = float(np.sqrt(np.mean(np.sum((projected.reshape(4, 2) - corners) ** 2, axis=1))))
    other = float(errors[[k for k in range(len(errors)) if k != best][0]]) if len(errors) > 1 else float("inf")
    return cv2.Rodrigues(rvec)[0], tvec.ravel(), error, other


def _angle_between(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.arccos(np.clip((np.trace(a.T @ b) - 1) / 2, -1, 1)))


def detect(image, camera, size: float, dictionary: str | None = None, previous: dict | None = None) -> list[Detection]:
    """Every marker of `dictionary` (default: of the common families) in the photo with its pose.
    `image`: an array (BGR or grey) or a path; `camera`: a Camera or a camera.json path; `previous`
    maps ids to last frame's R."""
    if not size > 0:
        raise MarkerError(f"--size: expected the marker's side in metres (> 0), got {size}")
    import cv2

    image, camera = as_image(image), as_camera(camera)

    gray = image if image.ndim == 2 else cv2.cvtColor(image, cv2.COLOR_BGR2GRAY)
    found = []
    for name, marker_id, corners in find_markers(gray, dictionary):
        ideal = refine_corners(gray, corners, camera, dictionaries.dictionary(name).markerSize + 2)
        if ideal is None:
            continue
        R, t, error, other = solve_pose(ideal, camera, size, (previous or {}).get(marker_id))
        found.append(Detection(marker_id, name, distort(ideal, camera), R, t, error, other))
    return found


def distort(ideal: np.ndarray, camera) -> np.ndarray:
    """Undistorted pixels back to the photo's (distorted) pixels."""
    import cv2

    rays = np.column_stack([(ideal - camera.matrix[:2, 2]) / np.diag(camera.matrix)[:2], np.ones(len(ideal))])
    return cv2.projectPoints(rays, np.zeros(3), np.zeros(3), camera.matrix, camera.dist)[0].reshape(-1, 2)


def choose(detections: list[Detection], marker_id: int | None, source, preferred: int | None = None) -> Detection:
    """The detection to anchor on: the asked id, else the preferred (preset) id, else the only one."""
    ids = [d.marker_id for d in detections]
    if not detections:
        raise MarkerError(f"{source}: no marker found")
    if marker_id is not None:
        if marker_id not in ids:
            raise MarkerError(f"{source}: marker {marker_id} not found (found {', '.join(map(str, ids))})")
        return detections[ids.index(marker_id)]
    if preferred in ids:
        return detections[ids.index(preferred)]
    if len(detections) > 1:
        raise MarkerError(f"{source}: several markers ({', '.join(map(str, ids))}): choose one with --marker")
    return detections[0]
