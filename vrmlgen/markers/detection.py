"""Markers in a photo: ids, sub-pixel corners, poses, and what to warn of (a corner the refinement
moved far from OpenCV's detection, an ambiguous pose, codes of another family ignored)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..errors import MarkerError
from . import dictionaries
from .anchor import Anchor
from .camera import as_camera
from .finding import find_markers
from .images import as_image
from .pose import Pose, solve_poses
from .refine import refine_corners

MOVED_PX = 3.0  # a refined corner farther than this from OpenCV's: the refinement is not trusted


@dataclass(frozen=True)
class Detection:
    marker_id: int
    dictionary: str
    corners: np.ndarray  # (4, 2) pixels in the photo: top-left, top-right, bottom-right, bottom-left
    rotation: np.ndarray  # R of X_cam = R·X_marker + t
    translation: np.ndarray  # t, metres
    error: float  # RMS reprojection error of the corners, pixels per point
    other_error: float  # the same for IPPE's other solution (close to `error`: an ambiguous view)
    warnings: tuple[str, ...] = ()

    @property
    def key(self) -> tuple[str, int]:
        """A marker is its family and its id."""
        return self.dictionary, self.marker_id

    @property
    def name(self) -> str:
        return f"{self.dictionary} id {self.marker_id}"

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
            "warnings": list(self.warnings),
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


@dataclass(frozen=True)
class Survey:
    """A photo's detections and the lines to tell about them (warnings, ignored codes)."""

    detections: list[Detection]
    ignored: str | None = None  # the line naming codes of another family, left out
    notes: list[str] = field(init=False)

    def __post_init__(self):
        lines = [f"{d.name}: {w}" for d in self.detections for w in d.warnings] + ([self.ignored] if self.ignored else [])
        object.__setattr__(self, "notes", lines)


def survey(image, camera, size: float, dictionary: str | None = None, previous: dict | None = None) -> Survey:
    """Every marker of `dictionary` (default: of the family the photo's markers share, among the
    common ones) with its pose. `image`: an array (BGR or grey) or a path; `camera`: a Camera or a
    camera.json path; `previous` maps (dictionary, id) to last frame's R."""
    if not size > 0:
        raise MarkerError(f"--size: expected the marker's side in metres (> 0), got {size}")
    import cv2

    image, camera = as_image(image), as_camera(camera)
    gray = image if image.ndim == 2 else cv2.cvtColor(image, cv2.COLOR_BGR2GRAY)
    found = find_markers(gray, dictionary)
    refined = refine_corners(gray, [seen for *_, seen in found.markers], camera, [_cells(name) for name, *_ in found.markers])
    measured = [ideal for ideal in refined if ideal is not None]
    photos = iter(camera.distort(np.concatenate(measured)).reshape(-1, 4, 2) if measured else [])  # one call for all
    trusted = [_trusted(ideal, seen, camera, gray.shape, None if ideal is None else next(photos)) for (*_, seen), ideal in zip(found.markers, refined)]
    poses = solve_poses([ideal for ideal, *_ in trusted], camera, size, [(previous or {}).get((name, marker_id)) for name, marker_id, _ in found.markers])
    detections = []
    for (name, marker_id, _), (ideal, photo, warning), pose in zip(found.markers, trusted, poses):
        warnings = tuple(w for w in (warning, _ambiguity(pose, ideal)) if w)
        detections.append(Detection(marker_id, name, photo, pose.rotation, pose.translation, pose.error, pose.other_error, warnings))
    return Survey(detections, found.note())


def detect(image, camera, size: float, dictionary: str | None = None, previous: dict | None = None) -> list[Detection]:
    """The detections of `survey`."""
    return survey(image, camera, size, dictionary, previous).detections


def _cells(name: str) -> int:
    """Cells across the family's black square: its bits and the border."""
    return dictionaries.dictionary(name).markerSize + 2


def _trusted(ideal: np.ndarray | None, seen: np.ndarray, camera, shape, photo=None) -> tuple[np.ndarray, np.ndarray, str | None]:
    """(undistorted corners, the same in the photo's pixels, warning): the edge-refined corners, or
    OpenCV's where the refinement failed or moved a corner far from them or out of the image (and
    then the warning that says so). `photo`: `ideal` distorted, when already known."""
    if ideal is None:
        return camera.undistort(seen), seen, "its edges could not be measured: OpenCV's corners kept"
    photo = camera.distort(ideal) if photo is None else photo
    moved = float(np.linalg.norm(photo - seen, axis=1).max())
    h, w = shape
    if moved > MOVED_PX or not ((photo >= -0.5) & (photo <= (w - 0.5, h - 0.5))).all():
        return camera.undistort(seen), seen, f"the edge refinement moved a corner {moved:.1f} px from OpenCV's: OpenCV's corners kept"
    return ideal, photo, None


def _ambiguity(pose: Pose, ideal: np.ndarray) -> str | None:
    if not pose.ambiguous:
        return None
    side = float(np.linalg.norm(ideal - np.roll(ideal, 1, axis=0), axis=1).mean())
    return (f"ambiguous pose: the other solution fits within {pose.other_error:.2f} px (this one {pose.error:.2f} px) "
            f"on a marker {side:.0f} px wide; a larger, nearer or more tilted marker decides it")


def choose(detections: list[Detection], source, marker_id: int | None = None, dictionary: str | None = None, why: str = "") -> Detection:
    """The detection to anchor on: `dictionary` id `marker_id` (None: any family, any id), else the
    only one; `why` tells where the wanted marker comes from (the scenario's preset)."""
    found = ", ".join(d.name for d in detections)
    want = f"{dictionary + ' ' if dictionary else ''}id {marker_id}" if marker_id is not None else dictionary
    matches = [d for d in detections if marker_id in (None, d.marker_id) and dictionary in (None, d.dictionary)]
    if not matches:
        searched = f"no marker{f' of {dictionary}' if dictionary else ''} found"
        if marker_id is None:
            raise MarkerError(f"{source}: {searched}" + (f" (found {found})" if found else ""))
        raise MarkerError(f"{source}: marker {want}{why} not found ({f'found {found}' if found else searched})")
    if len(matches) > 1:
        names = ", ".join(d.name for d in matches)
        hint = "choose the family with --dictionary" if marker_id is not None else "choose one with --marker"
        raise MarkerError(f"{source}: several markers ({names}): {hint}")
    return matches[0]
