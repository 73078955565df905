"""ChArUco calibration: board corners in every view, `calibrateCamera`, per-view errors.

OpenCV 5: `CharucoDetector.detectBoard` (its corners may come back as (N, 2)), then
`board.matchImagePoints` and `calibrateCamera` (the old `calibrateCameraCharuco` is gone).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import MarkerError
from .board import Board
from .camera import Camera
from .images import as_image

MIN_VIEWS = 4
MIN_CORNERS = 8  # board corners a view needs to count


@dataclass
class Calibration:
    camera: Camera
    views: list[tuple[Path, int, float]] = field(default_factory=list)  # (file, corners, RMS error px)
    rejected: list[tuple[Path, str]] = field(default_factory=list)  # (file, why)

    def report(self) -> str:
        lines = [f"{path}: {count} corners, error {error:.3f} px" for path, count, error in self.views]
        lines += [f"{path}: rejected: {why}" for path, why in self.rejected]
        c = self.camera
        lines.append(f"RMS reprojection error {c.rms:.4f} px over {len(self.views)} views; "
                     f"fx {c.fx:.2f} fy {c.fy:.2f} cx {c.cx:.2f} cy {c.cy:.2f} px, {c.image_size[0]}x{c.image_size[1]}")
        return "\n".join(lines)


def board_corners(image: np.ndarray, board: Board):
    """(object points (N, 3), image points (N, 2)) of the board corners seen, or None."""
    import cv2

    gray = image if image.ndim == 2 else cv2.cvtColor(image, cv2.COLOR_BGR2GRAY)
    cv_board = board.opencv()
    detector = cv2.aruco.CharucoDetector(cv_board)
    corners, ids, _, _ = detector.detectBoard(gray)
    if corners is None or ids is None or len(np.asarray(ids).ravel()) < MIN_CORNERS:
        return None
    corners = np.asarray(corners, np.float32).reshape(-1, 1, 2)  # OpenCV 5 may give (N, 2)
    criteria = (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_COUNT, 100, 1e-4)
    corners = cv2.cornerSubPix(gray, corners, (_window(corners),) * 2, (-1, -1), criteria)
    objects, points = cv_board.matchImagePoints(corners, np.asarray(ids).reshape(-1, 1))
    return objects.reshape(-1, 3), points.reshape(-1, 2)


def _window(corners: np.ndarray) -> int:
    """Half-size of the sub-pixel window: within the white margin around the board's markers (a tenth
    of the corner spacing), 2-10 pixels."""
    points = corners.reshape(-1, 2)
    gaps = np.linalg.norm(points[:, None] - points[None], axis=2) + np.eye(len(points)) * 1e9
    return int(np.clip(gaps.min() / 10, 2, 10))


def calibrate(images, board: Board = Board()) -> Calibration:
    """Calibrate from photos of the board (paths, or arrays named `image K` in the report); views
    without the board are rejected and reported."""
    import cv2

    objects, points, used, rejected, size = [], [], [], [], None
    for k, item in enumerate(images):
        path = Path(f"image {k}") if isinstance(item, np.ndarray) else Path(item)
        image = as_image(item)
        h, w = image.shape[:2]
        if size is not None and (w, h) != size:
            rejected.append((path, f"{w}x{h}, the other views are {size[0]}x{size[1]}"))
            continue
        found = board_corners(image, board)
        if found is None:
            rejected.append((path, f"the board ({board.squares[0]}x{board.squares[1]}, {board.dictionary}) was not found"))
            continue
        size = (w, h)
        objects.append(found[0].astype(np.float32))
        points.append(found[1].astype(np.float32))
        used.append(path)
    if len(used) < MIN_VIEWS:
        why = "; ".join(f"{p.name}: {r}" for p, r in rejected) or "none rejected"
        raise MarkerError(f"calibration needs at least {MIN_VIEWS} views with the board, got {len(used)} of {len(used) + len(rejected)} ({why})")
    criteria = (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_COUNT, 200, 1e-12)
    rms, matrix, dist, rvecs, tvecs = cv2.calibrateCamera(objects, points, size, None, None, criteria=criteria)
    views = []
    for path, obj, pts, r, t in zip(used, objects, points, rvecs, tvecs):
        projected, _ = cv2.projectPoints(obj, r, t, matrix, dist)
        views.append((path, len(pts), float(np.sqrt(np.mean(np.sum((projected.reshape(-1, 2) - pts) ** 2, axis=1))))))
    return Calibration(Camera(size, matrix, dist.ravel(), float(rms)), views, rejected)
