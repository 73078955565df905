"""The camera file: intrinsics from `vrmlgen marker calibrate`, checked field by field."""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import MarkerError


@dataclass(frozen=True)
class Camera:
    """Pinhole intrinsics in OpenCV's convention (pixel centres at integers) and lens distortion."""

    image_size: tuple[int, int]  # (w, h) pixels
    matrix: np.ndarray  # 3x3 [[fx, 0, cx], [0, fy, cy], [0, 0, 1]]
    dist: np.ndarray  # OpenCV distortion coefficients (k1, k2, p1, p2[, k3, ...])
    rms: float | None = None  # calibration RMS reprojection error, pixels

    fx = property(lambda self: float(self.matrix[0, 0]))
    fy = property(lambda self: float(self.matrix[1, 1]))
    cx = property(lambda self: float(self.matrix[0, 2]))
    cy = property(lambda self: float(self.matrix[1, 2]))

    @property
    def field_of_view(self) -> float:
        """X3D's fieldOfView (radians): it spans the smaller image dimension."""
        w, h = self.image_size
        return 2 * math.atan(h / (2 * self.fy)) if w >= h else 2 * math.atan(w / (2 * self.fx))

    def to_json(self) -> str:
        data = {"image_size": list(self.image_size), "camera_matrix": self.matrix.tolist(), "dist_coeffs": self.dist.tolist(), "rms": self.rms}
        return json.dumps(data, indent=2) + "\n"

    def for_image(self, size, source) -> Camera:
        """These intrinsics for an image of `size` (w, h): the same, or scaled when only the resolution differs."""
        w, h = size
        cw, ch = self.image_size
        if (w, h) == (cw, ch):
            return self
        if abs(w / cw - h / ch) > 1e-3:
            raise MarkerError(f"{source}: the image is {w}x{h}, the camera was calibrated at {cw}x{ch} (another aspect ratio)")
        s = w / cw
        m = self.matrix.copy()
        m[0, 0] *= s
        m[1, 1] *= s
        m[:2, 2] = (m[:2, 2] + 0.5) * s - 0.5
        return Camera((w, h), m, self.dist, self.rms)


def as_camera(camera) -> Camera:
    """A Camera, or the one in the camera file (`vrmlgen marker calibrate`'s JSON) at that path."""
    return camera if isinstance(camera, Camera) else load_camera(camera)


def load_camera(path) -> Camera:
    """Read and check a camera file; a MarkerError names the file and the field."""
    path = Path(path)
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except OSError as error:
        raise MarkerError(f"{path}: cannot read the camera file: {error.strerror}") from None
    except (UnicodeDecodeError, json.JSONDecodeError) as error:
        raise MarkerError(f"{path}: not a camera file (expected JSON from `vrmlgen marker calibrate`): {error}") from None
    if not isinstance(data, dict):
        raise MarkerError(f"{path}: expected a JSON object with image_size, camera_matrix and dist_coeffs")

    def field(name, shape=None):
        if name not in data:
            raise MarkerError(f"{path}: {name}: missing")
        try:
            value = np.asarray(data[name], float)
        except (TypeError, ValueError):
            value = None
        if value is None or value.dtype == object or (shape and value.shape != shape) or not np.isfinite(value).all():
            raise MarkerError(f"{path}: {name}: expected {'a ' + 'x'.join(map(str, shape)) + ' array of' if shape else ''} numbers, got {data[name]!r}")
        return value

    size = field("image_size", (2,))
    if (size < 1).any() or (size != np.round(size)).any():
        raise MarkerError(f"{path}: image_size: expected two positive whole numbers [w, h], got {data['image_size']!r}")
    matrix = field("camera_matrix", (3, 3))
    fx, fy = matrix[0, 0], matrix[1, 1]
    if fx <= 0 or fy <= 0 or matrix[0, 1] != 0 or (matrix[1, 0], matrix[2, 0], matrix[2, 1], matrix[2, 2]) != (0, 0, 0, 1):
        raise MarkerError(f"{path}: camera_matrix: expected [[fx, 0, cx], [0, fy, cy], [0, 0, 1]] with fx, fy > 0")
    dist = field("dist_coeffs").ravel()
    if dist.size not in (4, 5, 8, 12, 14):
        raise MarkerError(f"{path}: dist_coeffs: expected 4, 5, 8, 12 or 14 numbers, got {dist.size}")
    rms = data.get("rms")
    if rms is not None and not isinstance(rms, (int, float)):
        raise MarkerError(f"{path}: rms: expected a number or null, got {rms!r}")
    return Camera((int(size[0]), int(size[1])), matrix, dist, None if rms is None else float(rms))
