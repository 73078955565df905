"""Sub-pixel marker corners from the marker's four edges.

Along each side, intensity profiles across the edge locate it by their integrated darkness
between the black border and the white quiet zone (exact for anti-aliased and symmetrically
blurred edges, whatever their phase on the pixel grid); the edge points are undistorted, a line is fitted to each side and adjacent lines are intersected.
The corners come out in undistorted pixels (lens distortion removed), ready for a pinhole pose.
"""

from __future__ import annotations

import numpy as np

SPAN = (0.15, 0.85)  # the part of each side that is sampled (corners are left out)
STEP = 0.25  # profile sampling step, pixels


def refine_corners(gray: np.ndarray, corners: np.ndarray, camera, cells: int) -> np.ndarray | None:
    """Corners (4, 2) in undistorted pixels, or None when an edge cannot be measured.

    `cells`: cells across the black square (bits + 2), which sets how far the profiles reach."""
    import cv2

    image = gray.astype(np.float32)
    sides = np.roll(corners, -1, axis=0) - corners
    lengths = np.linalg.norm(sides, axis=1)
    reach = max(2.0, 0.6 * lengths.min() / cells)  # within the border band and the quiet zone
    count = int(np.clip(lengths.min() * 0.7, 8, 80))
    along = np.linspace(*SPAN, count)
    offsets = np.linspace(-reach, reach, 2 * int(np.ceil(reach / STEP)) + 1)
    lines = []
    for k in range(4):
        direction = sides[k] / lengths[k]
        normal = np.array([direction[1], -direction[0]])  # points out of the marker (corners run clockwise on screen)
        base = corners[k] + along[:, None] * sides[k]
        points = base[:, None, :] + offsets[None, :, None] * normal
        profile = cv2.remap(image, points[..., 0].astype(np.float32), points[..., 1].astype(np.float32), cv2.INTER_LINEAR)
        crossing = _edge_position(profile, offsets)
        good = np.isfinite(crossing)
        if good.sum() < 4:
            return None
        found = base[good] + crossing[good, None] * normal
        lines.append(_fit_line(_undistort(found, camera)))
    return np.array([_intersect(lines[k - 1], lines[k]) for k in range(4)])


def _edge_position(profile: np.ndarray, offsets: np.ndarray) -> np.ndarray:
    """Per row, the step edge's position: the start plus the integral of the profile's darkness
    (0 bright .. 1 dark), which is exact for area-sampled and symmetrically blurred edges."""
    end = max(len(offsets) // 5, 1)
    dark = np.median(profile[:, :end], axis=1)
    bright = np.median(profile[:, -end:], axis=1)
    contrast = bright - dark
    darkness = np.clip((bright[:, None] - profile) / np.where(contrast > 0, contrast, 1)[:, None], 0, 1)
    position = offsets[0] + np.trapezoid(darkness, offsets, axis=1)
    return np.where(contrast > 20, position, np.nan)


def _undistort(points: np.ndarray, camera) -> np.ndarray:
    import cv2

    return cv2.undistortPoints(points.reshape(-1, 1, 2), camera.matrix, camera.dist, P=camera.matrix).reshape(-1, 2)


def _fit_line(points: np.ndarray) -> tuple[np.ndarray, float]:
    """Total least squares line n·p = c, refitted once without the points beyond 3 robust sigmas."""
    for _ in range(2):
        centre = points.mean(axis=0)
        _, _, vt = np.linalg.svd(points - centre)
        normal = vt[1]
        residual = (points - centre) @ normal
        spread = 1.4826 * np.median(np.abs(residual)) + 1e-6
        keep = np.abs(residual) <= 3 * spread
        if keep.all() or keep.sum() < 4:
            break
        points = points[keep]
    return normal, float(normal @ centre)


def _intersect(a, b) -> np.ndarray:
    return np.linalg.solve(np.array([a[0], b[0]]), np.array([a[1], b[1]]))
