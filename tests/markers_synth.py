"""Synthetic photos of markers with known intrinsics and poses, rendered here (not by vrmlgen).

A marker face (the printed square with its white quiet zone) is mapped onto the image by the
homography K·[r1 r2 t] of its pose, rendered `SUPERSAMPLE` times larger and averaged down (so
edges are anti-aliased as a real sensor would), optionally seen through lens distortion, blurred,
noised and made grey. OpenCV convention: pixel centres at integer coordinates.
"""

from __future__ import annotations

import math

import cv2
import numpy as np

SUPERSAMPLE = 3
FRONTAL = np.diag([1.0, -1.0, -1.0])  # marker facing the camera, upright


def camera_matrix(fx=910.0, fy=912.0, cx=645.3, cy=357.8) -> np.ndarray:
    return np.array([[fx, 0, cx], [0, fy, cy], [0, 0, 1]], float)


def pose(distance, tilt_deg=0.0, tilt_axis_deg=0.0, roll_deg=0.0, offset=(0.0, 0.0)):
    """(R, t): the marker `distance` m ahead (plus an x/y offset), tilted about an in-plane axis at
    `tilt_axis_deg` from the marker's x axis, and rolled about its normal."""
    a = math.radians(tilt_axis_deg)
    axis = np.array([math.cos(a), math.sin(a), 0.0])
    tilt, _ = cv2.Rodrigues(axis * math.radians(tilt_deg))
    roll, _ = cv2.Rodrigues(np.array([0.0, 0.0, math.radians(roll_deg)]))
    return FRONTAL @ tilt @ roll, np.array([offset[0], offset[1], distance], float)


def aruco_grid(marker_id, dictionary=cv2.aruco.DICT_4X4_50, quiet_cells=1):
    """(grid, cells): the printed marker, one pixel per cell, with its white quiet zone."""
    d = cv2.aruco.getPredefinedDictionary(dictionary)
    n = d.markerSize + 2
    grid = cv2.aruco.generateImageMarker(d, marker_id, n)
    return cv2.copyMakeBorder(grid, quiet_cells, quiet_cells, quiet_cells, quiet_cells, cv2.BORDER_CONSTANT, value=255), n


def place(canvas, grid, face_width_m, R, t, K):
    """Draw `grid` (a face `face_width_m` metres wide, square cells, centred on the marker origin)
    at pose (R, t).

    The face is enlarged to the resolution at which the warp only magnifies it (bilinear
    minification would alias straight edges and bias them)."""
    plane_to_image = K @ np.column_stack([R[:, 0], R[:, 1], t])
    rows, cols = grid.shape[:2]
    half_w, half_h = face_width_m / 2, face_width_m * rows / cols / 2
    scale = min(_min_stretch(plane_to_image, x, y) for x in (-half_w, half_w) for y in (-half_h, half_h))
    cell_px = max(1, int(scale * face_width_m / cols))
    face = np.repeat(np.repeat(grid, cell_px, axis=0), cell_px, axis=1)
    s = face_width_m / face.shape[1]
    to_plane = np.array([[s, 0, -half_w + s / 2], [0, -s, half_h - s / 2], [0, 0, 1]])  # face pixel centre -> plane (x, y)
    face3 = face if face.ndim == 3 else cv2.cvtColor(face, cv2.COLOR_GRAY2BGR)
    cv2.warpPerspective(face3, plane_to_image @ to_plane, (canvas.shape[1], canvas.shape[0]), dst=canvas,
                        flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_TRANSPARENT)


def _min_stretch(H, x, y) -> float:
    """The smallest singular value of the homography's Jacobian at plane point (x, y): image pixels per metre."""
    p = H @ (x, y, 1.0)
    J = (H[:2, :2] * p[2] - np.outer(p[:2], H[2, :2])) / p[2] ** 2
    return float(np.linalg.svd(J, compute_uv=False)[-1])


def background(size, seed=0):
    """A calm, textured background (a gradient and soft blobs), not a plain colour."""
    w, h = size
    rng = np.random.default_rng(seed)
    y, x = np.mgrid[0:h, 0:w]
    base = 150 + 40 * (x / w) - 25 * (y / h)
    blobs = cv2.GaussianBlur(rng.normal(0, 30, (h // 8 + 1, w // 8 + 1)), (0, 0), 2)
    base = base + cv2.resize(blobs, (w, h), interpolation=cv2.INTER_CUBIC)
    img = np.clip(base, 0, 255).astype(np.uint8)
    return cv2.merge([img, (img * 0.95).astype(np.uint8), (img * 0.9).astype(np.uint8)])


def render(markers, K, size=(1280, 720), dist=None, blur=0.0, noise=0.0, gray=False, seed=0):
    """A photo of `markers` [(grid, face_side_m, R, t), ...] through camera K (and `dist`)."""
    w, h = size
    k = SUPERSAMPLE
    Kh = K.copy()
    Kh[:2, :2] *= k
    Kh[:2, 2] = Kh[:2, 2] * k + (k - 1) / 2
    canvas = cv2.resize(background(size, seed), (w * k, h * k), interpolation=cv2.INTER_LINEAR)
    for grid, side, R, t in markers:
        place(canvas, grid, side, R, t, Kh)
    image = cv2.resize(canvas, (w, h), interpolation=cv2.INTER_AREA)
    if dist is not None:
        image = distort(image, K, dist)
    if blur:
        image = cv2.GaussianBlur(image, (0, 0), blur)
    if noise:
        rng = np.random.default_rng(seed + 1)
        image = np.clip(image + rng.normal(0, noise, image.shape), 0, 255).astype(np.uint8)
    return cv2.cvtColor(image, cv2.COLOR_BGR2GRAY) if gray else image


def distort(ideal, K, dist):
    """The ideal (pinhole) image as seen through lens distortion `dist`."""
    h, w = ideal.shape[:2]
    grid = np.stack(np.meshgrid(np.arange(w, dtype=np.float64), np.arange(h, dtype=np.float64)), -1).reshape(-1, 1, 2)
    ideal_px = cv2.undistortPoints(grid, K, dist, P=K).reshape(h, w, 2).astype(np.float32)
    return cv2.remap(ideal, ideal_px[..., 0], ideal_px[..., 1], cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)


def marker(marker_id, side, R, t, **grid_options):
    """One entry for `render`: an ArUco marker of black-square side `side` metres."""
    grid, n = aruco_grid(marker_id, **grid_options)
    return grid, side * grid.shape[0] / n, R, t


def rotation_error_deg(R1, R2) -> float:
    return math.degrees(math.acos(np.clip((np.trace(R1.T @ R2) - 1) / 2, -1, 1)))


def charuco_grid(board, square_px=30):
    """(grid, width in metres) of a ChArUco board (a vrmlgen Board), with a white margin of half a square."""
    sx, sy = board.squares
    image = board.opencv().generateImage((sx * square_px, sy * square_px), marginSize=0, borderBits=1)
    pad = square_px // 2
    return np.pad(image, pad, constant_values=255), board.square_size * (sx + 1)
