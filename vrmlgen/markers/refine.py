"""Sub-pixel marker corners from the marker's four edges.

Along each side, intensity profiles across the edge locate it by their integrated darkness
between the black border and the white quiet zone (exact for anti-aliased and symmetrically
blurred edges, whatever their phase on the pixel grid); only profiles wholly inside the image
count (beyond its border there is no edge to measure). The edge points are undistorted, a line is
fitted to each side and adjacent lines are intersected. The corners come out in undistorted
pixels (lens distortion removed), ready for a pinhole pose. The four sides are measured at once.
"""

from __future__ import annotations

import numpy as np

SPAN = (0.15, 0.85)  # the part of each side that is sampled (corners are left out)
STEP = 0.25  # profile sampling step, pixels
MIN_POINTS = 4  # edge points a side needs


def refine_corners(gray: np.ndarray, corners: np.ndarray, camera, cells: int) -> np.ndarray | None:
    """Corners (4, 2) in undistorted pixels, or None when an edge cannot be measured.

    `cells`: cells across the black square (bits + 2), which sets how far the profiles reach."""
    import cv2

    sides = np.roll(corners, -1, axis=0) - corners
    lengths = np.linalg.norm(sides, axis=1)
    reach = max(2.0, 0.6 * lengths.min() / cells)  # within the border band and the quiet zone
    count = int(np.clip(lengths.min() * 0.7, 8, 80))
    along = np.linspace(*SPAN, count)
    offsets = np.linspace(-reach, reach, 2 * int(np.ceil(reach / STEP)) + 1)
    h, w = gray.shape
    low = np.maximum(np.floor(corners.min(axis=0) - reach - 1), 0)  # the marker's part of the image
    high = np.minimum(np.ceil(corners.max(axis=0) + reach + 2), (w, h)).astype(int)
    patch = gray[int(low[1]):high[1], int(low[0]):high[0]].astype(np.float32)
    directions = sides / lengths[:, None]
    normals = np.column_stack([directions[:, 1], -directions[:, 0]])  # out of the marker (corners run clockwise on screen)
    bases = corners[:, None, :] + along[None, :, None] * sides[:, None, :]  # (side, profile, xy)
    ends = bases[:, :, None, :] + reach * np.array([-1.0, 1.0])[:, None] * normals[:, None, None, :]
    inside = ((ends >= 0) & (ends <= (w - 1, h - 1))).all(axis=(2, 3))  # a profile is a segment: its ends tell
    across = (offsets[:, None] * normals[:, None, None, :]).astype(np.float32)  # (side, 1, sample, xy)
    local = ((bases - low).astype(np.float32)[:, :, None, :] + across).reshape(-1, len(offsets), 2)
    profiles = cv2.remap(patch, local[..., 0], local[..., 1], cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
    crossing = _edge_position(profiles, offsets).reshape(4, count)
    good = inside & np.isfinite(crossing)
    if (good.sum(axis=1) < MIN_POINTS).any():
        return None
    edges = camera.undistort(bases + np.where(good, crossing, 0.0)[..., None] * normals[:, None, :]).reshape(4, count, 2)
    normal, offset = _fit_lines(edges, good)
    return np.array([np.linalg.solve(np.array([normal[k - 1], normal[k]]), (offset[k - 1], offset[k])) for k in range(4)])


def _edge_position(profile: np.ndarray, offsets: np.ndarray) -> np.ndarray:
    """Per row, the step edge's position: the start plus the integral of the profile's darkness
    (0 bright .. 1 dark), which is exact for area-sampled and symmetrically blurred edges."""
    end = max(len(offsets) // 5, 1)
    ones = np.ones(profile.shape[:1], bool)
    dark = _median(profile[:, :end], ones[:, None])
    bright = _median(profile[:, -end:], ones[:, None])
    contrast = bright - dark
    darkness = np.clip((bright[:, None] - profile) / np.where(contrast > 0, contrast, 1)[:, None], 0, 1)
    position = offsets[0] + np.trapezoid(darkness, offsets, axis=1)
    return np.where(contrast > 20, position, np.nan)


def _fit_lines(points: np.ndarray, use: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per row of `points` (rows, N, 2), the total least squares line n·p = c through the points
    that `use` marks, refitted once without those beyond 3 robust sigmas (where enough remain)."""
    keep = use
    for _ in range(2):
        weight = keep[..., None].astype(float)
        centre = (points * weight).sum(axis=1) / weight.sum(axis=1)
        spread = (points - centre[:, None]) * weight
        _, vectors = np.linalg.eigh(np.einsum("rni,rnj->rij", spread, spread))
        normal = vectors[:, :, 0]  # across the line: the direction of least spread
        residual = np.abs(np.einsum("rni,ri->rn", points - centre[:, None], normal))
        sigma = 1.4826 * _median(residual, keep) + 1e-6
        trimmed = keep & (residual <= 3 * sigma[:, None])
        trimmed[trimmed.sum(axis=1) < MIN_POINTS] = keep[trimmed.sum(axis=1) < MIN_POINTS]
        if (trimmed == keep).all():
            break
        keep = trimmed
    return normal, np.einsum("ri,ri->r", normal, centre)


def _median(values: np.ndarray, mask: np.ndarray) -> np.ndarray:
    """Per row, the median of the values the mask (broadcast to them) marks; one sort for all rows."""
    mask = np.broadcast_to(mask, values.shape)
    ordered = np.sort(np.where(mask, values, np.inf), axis=1)
    n = mask.sum(axis=1)
    rows = np.arange(len(values))
    return (ordered[rows, (n - 1) // 2] + ordered[rows, n // 2]) / 2
