"""Sub-pixel marker corners from the markers' four edges, every marker of a photo at once.

Along each side, intensity profiles across the edge locate it by their integrated darkness
between the black border and the white quiet zone (exact for anti-aliased and symmetrically
blurred edges, whatever their phase on the pixel grid); a side's profiles are shortened to stay
inside the image (beyond its border there is no edge to measure). The edge points are undistorted,
a line is fitted to each side and adjacent lines are intersected. The corners come out in
undistorted pixels (lens distortion removed), ready for a pinhole pose.
"""

from __future__ import annotations

import numpy as np

SPAN = (0.15, 0.85)  # the part of each side that is profiled (corners are left out)
MOST_PROFILES = 64  # per side
STEP, MOST_SAMPLES = 0.25, 49  # a profile's sampling step (pixels), coarser where that would take more samples
MIN_REACH, MAX_REACH = 2.0, 12.0  # pixels a profile reaches to either side of the edge (enough for a blur of 4 px)
MIN_POINTS = 4  # edge points a side needs


def refine_corners(gray: np.ndarray, quads, camera, cells) -> list[np.ndarray | None]:
    """Per marker, corners (4, 2) in undistorted pixels, or None when an edge cannot be measured.

    `quads`: the markers' corners (M, 4, 2) in the photo; `cells`: cells across each black square
    (bits + 2), which sets how far its profiles reach."""
    import cv2

    quads = np.asarray(quads, float).reshape(-1, 4, 2)
    if not len(quads):
        return []
    h, w = gray.shape
    sides = np.roll(quads, -1, axis=1) - quads
    lengths = np.linalg.norm(sides, axis=2)
    normals = np.stack([sides[..., 1], -sides[..., 0]], axis=-1) / lengths[..., None]  # out of the marker (corners run clockwise)
    shortest = lengths.min(axis=1)
    along = np.linspace(*SPAN, int(np.clip(0.7 * shortest.max(), 8, MOST_PROFILES)))  # the same for all: as the largest marker needs
    bases = quads[:, :, None, :] + along[:, None] * sides[:, :, None, :]  # (marker, side, profile, xy)
    reach = np.clip(0.6 * shortest / np.asarray(cells, float), MIN_REACH, MAX_REACH)  # within the border band and the quiet zone
    reaches = np.minimum(reach[:, None], _room(bases[:, :, [0, -1]], normals, (w - 1, h - 1)))  # (marker, side): a side's ends bound it
    samples = min(2 * int(np.ceil(reach.max() / STEP)) + 1, MOST_SAMPLES)
    unit = np.linspace(-1.0, 1.0, samples, dtype=np.float32)
    across = reaches[..., None].astype(np.float32) * normals.astype(np.float32)  # (marker, side, xy): a profile's half length
    x, y = (bases[..., k, None].astype(np.float32) + across[..., k, None, None] * unit for k in (0, 1))  # (marker, side, profile, sample)
    profiles = cv2.remap(gray.astype(np.float32), x.reshape(-1, samples), y.reshape(-1, samples), cv2.INTER_LINEAR,
                         borderMode=cv2.BORDER_REPLICATE)  # rows: x and y maps apart (a 2-channel map is several times slower)
    starts = np.repeat(-reaches.ravel(), len(along))  # each profile's first sample, then a step of 2 reach / (samples - 1)
    crossing = _edge_position(profiles, starts, -2 * starts / (samples - 1)).reshape(bases.shape[:-1])
    good = np.isfinite(crossing) & (reaches >= MIN_REACH)[..., None]
    measured = (good.sum(axis=2) >= MIN_POINTS).all(axis=1)
    edges = camera.undistort(bases + np.where(good, crossing, 0.0)[..., None] * normals[:, :, None, :]).reshape(bases.shape)
    use = good | ~measured[:, None, None]  # a marker without enough edge points is fitted anyway, and dropped
    normal, offset = _fit_lines(edges.reshape(-1, len(along), 2), use.reshape(-1, len(along)))
    normal, offset = normal.reshape(-1, 4, 2), offset.reshape(-1, 4)
    normal[~measured] = np.eye(2)[[0, 1, 0, 1]]  # dropped anyway: never a singular system
    previous = np.roll(np.arange(4), 1)  # each corner where the side before it meets its own
    corners = np.linalg.solve(np.stack([normal[:, previous], normal], axis=2), np.stack([offset[:, previous], offset], axis=2)[..., None])[..., 0]
    return [c if ok else None for c, ok in zip(corners, measured)]


def _room(ends: np.ndarray, normals: np.ndarray, top) -> np.ndarray:
    """Per side, how far profiles along it can reach along the normal, both ways, and stay within
    [0, top] (negative where one is outside): the least of that at its two ends (the distances to
    the borders change linearly along a straight side)."""
    top = np.asarray(top, float)
    room = np.full(ends.shape[:-1], np.inf)
    for direction in (normals, -normals):
        n = direction[..., None, :]  # (marker, side, 1, xy)
        with np.errstate(divide="ignore", invalid="ignore"):
            steps = np.where(n > 0, (top - ends) / n, np.where(n < 0, -ends / n, np.inf))
        room = np.minimum(room, steps.min(axis=-1))
    return room.min(axis=-1)


def _edge_position(profile: np.ndarray, start: np.ndarray, step: np.ndarray) -> np.ndarray:
    """Per row (sampled from `start` by `step` across the edge), the step edge's position: the start
    plus the integral of the profile's darkness (0 bright .. 1 dark), which is exact for
    area-sampled and symmetrically blurred edges."""
    end = max(profile.shape[1] // 5, 1)
    ordered = np.sort(np.stack([profile[:, :end], profile[:, -end:]]), axis=2)  # both ends in one sort of short rows
    dark, bright = (ordered[..., (end - 1) // 2] + ordered[..., end // 2]) / 2  # their medians
    contrast = bright - dark
    darkness = np.clip((bright[:, None] - profile) / np.where(contrast > 0, contrast, 1)[:, None], 0, 1)
    integral = step * (darkness.sum(axis=1) - (darkness[:, 0] + darkness[:, -1]) / 2)  # the trapezoid rule
    return np.where(contrast > 20, start + integral, np.nan)


def _fit_lines(points: np.ndarray, use: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per row of `points` (rows, N, 2), the total least squares line n·p = c through the points
    that `use` marks, refitted once without those beyond 3 robust sigmas (where enough remain)."""
    keep = use
    for _ in range(2):
        weight = keep[..., None].astype(float)
        centre = (points * weight).sum(axis=1) / weight.sum(axis=1)
        spread = (points - centre[:, None]) * weight
        xx, xy, yy = (np.einsum("rn,rn->r", spread[..., i], spread[..., j]) for i, j in ((0, 0), (0, 1), (1, 1)))
        along = 0.5 * np.arctan2(2 * xy, xx - yy)  # the direction of most spread (the 2x2 scatter's eigenvector)
        normal = np.column_stack([-np.sin(along), np.cos(along)])  # across the line
        residual = np.abs(np.einsum("rni,ri->rn", points - centre[:, None], normal))
        sigma = 1.4826 * _median(residual, keep) + 1e-6
        trimmed = keep & (residual <= 3 * sigma[:, None])
        few = trimmed.sum(axis=1) < MIN_POINTS
        trimmed[few] = keep[few]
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
