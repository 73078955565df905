"""The camera: intrinsics from `vrmlgen marker calibrate` or OpenCV's own files, checked field by field."""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import MarkerError, shown
from .filestorage import is_storage, read_storage


@dataclass(frozen=True)
class Camera:
    """Pinhole intrinsics in OpenCV's convention (pixel centres at integers) and lens distortion."""

    image_size: tuple[int, int] | None  # (w, h) pixels; None: the size of the photo it is used with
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

    def undistort(self, points) -> np.ndarray:
        """Photo (distorted) pixels (N, 2) to undistorted pixels."""
        import cv2

        return cv2.undistortPoints(np.asarray(points, float).reshape(-1, 1, 2), self.matrix, self.dist, P=self.matrix).reshape(-1, 2)

    def distort(self, ideal) -> np.ndarray:
        """Undistorted pixels (N, 2) back to the photo's (distorted) pixels."""
        import cv2

        rays = np.column_stack([(np.asarray(ideal, float) - self.matrix[:2, 2]) / np.diag(self.matrix)[:2], np.ones(len(ideal))])
        return cv2.projectPoints(rays, np.zeros(3), np.zeros(3), self.matrix, self.dist)[0].reshape(-1, 2)

    def for_image(self, size, source) -> Camera:
        """These intrinsics for an image of `size` (w, h): the same, or scaled when only the resolution differs."""
        w, h = size
        if self.image_size is None:
            return Camera((w, h), self.matrix, self.dist, self.rms)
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
    """A Camera, or the one in the camera file at that path."""
    return camera if isinstance(camera, Camera) else load_camera(camera)


# the fields in each kind of file: (image size, camera matrix, distortion, RMS error)
JSON_FIELDS = ("image_size", "camera_matrix", "dist_coeffs", "rms")
OPENCV_FIELDS = (("image_width", "image_height"), "camera_matrix", "distortion_coefficients", "avg_reprojection_error")


def load_camera(path) -> Camera:
    """Read and check a camera file: the JSON of `vrmlgen marker calibrate`, or OpenCV's YAML or
    XML FileStorage (camera_matrix, distortion_coefficients, image_width and image_height, the
    last two optional: without them the intrinsics are the photo's own size). A MarkerError names
    the file and the field."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as error:
        raise MarkerError(f"{path}: cannot read the camera file: {error.strerror}") from None
    except UnicodeDecodeError:
        raise MarkerError(f"{path}: not a camera file (expected the JSON of `vrmlgen marker calibrate` or OpenCV's YAML/XML): not text") from None
    if is_storage(path, text):
        return _opencv_camera(path, read_storage(path, text, "a camera file"))
    try:
        data = json.loads(text)
    except json.JSONDecodeError as error:
        raise MarkerError(f"{path}: not a camera file (expected the JSON of `vrmlgen marker calibrate` or OpenCV's YAML/XML): {error}") from None
    if not isinstance(data, dict):
        raise MarkerError(f"{path}: expected a JSON object with image_size, camera_matrix and dist_coeffs")
    size, matrix, dist, rms = JSON_FIELDS
    image_size = _array(path, data, size, (2,))
    if (image_size < 1).any() or (image_size != np.round(image_size)).any():
        raise MarkerError(f"{path}: {size}: expected two positive whole numbers [w, h], got {shown(data[size])}")
    return _camera(path, data, (int(image_size[0]), int(image_size[1])), JSON_FIELDS)


def _opencv_camera(path: Path, data: dict) -> Camera:
    (width, height), *_ = OPENCV_FIELDS
    given = [name for name in (width, height) if name in data]
    if len(given) == 1:
        raise MarkerError(f"{path}: {({width, height} - set(given)).pop()}: missing (given {given[0]}; give both or neither)")
    size = None
    if given:
        w, h = data[width], data[height]
        if not all(isinstance(v, float) and v >= 1 and v == round(v) for v in (w, h)):
            raise MarkerError(f"{path}: {width}, {height}: expected positive whole numbers, got {shown(w)} and {shown(h)}")
        size = (int(w), int(h))
    return _camera(path, data, size, OPENCV_FIELDS)


def _camera(path: Path, data: dict, size, names) -> Camera:
    """The Camera from the checked matrix, distortion and RMS fields of `data`."""
    _, matrix_name, dist_name, rms_name = names
    matrix = _array(path, data, matrix_name, (3, 3))
    fx, fy = matrix[0, 0], matrix[1, 1]
    if fx <= 0 or fy <= 0 or matrix[0, 1] != 0 or (matrix[1, 0], matrix[2, 0], matrix[2, 1], matrix[2, 2]) != (0, 0, 0, 1):
        raise MarkerError(f"{path}: {matrix_name}: expected [[fx, 0, cx], [0, fy, cy], [0, 0, 1]] with fx, fy > 0")
    dist = _array(path, data, dist_name).ravel()
    if dist.size not in (4, 5, 8, 12, 14):
        raise MarkerError(f"{path}: {dist_name}: expected 4, 5, 8, 12 or 14 numbers, got {dist.size}")
    rms = data.get(rms_name)
    if rms is not None and (isinstance(rms, bool) or not isinstance(rms, (int, float))):
        raise MarkerError(f"{path}: {rms_name}: expected a number or null, got {shown(rms)}")
    return Camera(size, matrix, dist, None if rms is None else float(rms))


def _array(path: Path, data: dict, name: str, shape=None) -> np.ndarray:
    if name not in data:
        raise MarkerError(f"{path}: {name}: missing")
    try:
        value = np.asarray(data[name], float)
    except (TypeError, ValueError):
        value = None
    if value is None or (shape and value.shape != shape) or not np.isfinite(value).all():
        raise MarkerError(f"{path}: {name}: expected {'a ' + 'x'.join(map(str, shape)) + ' array of ' if shape else ''}numbers, got {shown(data[name])}")
    return value
