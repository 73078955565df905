"""Markers through a video (or a folder of frames): per-frame poses with continuity, lost frames
held or interpolated, and the track smoothed for the anchor's interpolators."""

from __future__ import annotations

import os
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import MarkerError
from .anchor import Anchor
from .images import image_paths, read_image

VIDEO_ENDINGS = (".mp4", ".avi", ".mov", ".mkv", ".webm", ".m4v", ".mpg", ".mpeg")


@dataclass(frozen=True)
class Track:
    marker: tuple[str, int]  # (dictionary, id)
    times: np.ndarray  # (F,) seconds
    rotations: np.ndarray  # (F, 3, 3), after filling and smoothing
    translations: np.ndarray  # (F, 3)
    found: np.ndarray  # (F,) bool: the marker was seen in the frame
    scale: float = 1.0

    @property
    def duration(self) -> float:
        """Through the end of the last frame."""
        step = float(np.median(np.diff(self.times))) if len(self.times) > 1 else 1.0
        return float(self.times[-1] - self.times[0]) + step

    def anchor(self, k: int) -> Anchor:
        return Anchor(self.rotations[k], self.translations[k], self.scale)

    def lost(self) -> list[tuple[int, int, str]]:
        """Runs of frames without the marker: (first, last, "held" or "interpolated")."""
        runs, k, n = [], 0, len(self.found)
        while k < n:
            if self.found[k]:
                k += 1
                continue
            start = k
            while k < n and not self.found[k]:
                k += 1
            runs.append((start, k - 1, "interpolated" if start > 0 and k < n else "held"))
        return runs


def is_video(path) -> bool:
    return Path(path).suffix.lower() in VIDEO_ENDINGS


FOLDER_RATE = 30.0  # frames per second of a folder of frames, unless told


def frame_rate(source, fps: float | None = None) -> float:
    """Frames per second of a source: `fps` when given, else a video's own (a folder's: FOLDER_RATE)."""
    if fps:
        return fps
    if Path(source).is_dir():
        return FOLDER_RATE
    import cv2

    capture = cv2.VideoCapture(str(source))
    try:
        return _own_rate(capture)
    finally:
        capture.release()


def _own_rate(capture) -> float:
    """An open video's frame rate, or FOLDER_RATE where the container names none."""
    import cv2

    rate = capture.get(cv2.CAP_PROP_FPS)
    return rate if rate > 0 else FOLDER_RATE


def frames(source, fps: float | None = None):
    """(time, image) of every frame: a video file (times from the video, or at `fps` when given) or
    a folder of images (at `fps`, default FOLDER_RATE)."""
    import cv2

    source = Path(source)
    if source.is_dir():
        paths = image_paths([source])
        if not paths:
            raise MarkerError(f"{source}: no images in the folder")
        rate = frame_rate(source, fps)
        for k, path in enumerate(paths):
            yield k / rate, read_image(path)
        return
    if not source.is_file():
        raise MarkerError(f"{source}: no such video file or folder")
    capture = cv2.VideoCapture(str(source))
    rate = fps or _own_rate(capture)
    count, last = 0, -1.0
    try:
        while True:
            ok, image = capture.read()
            if not ok:
                break
            t = capture.get(cv2.CAP_PROP_POS_MSEC) / 1000.0
            t = t if t > last and not fps else count / rate  # some containers report no timestamps
            last = t
            count += 1
            yield t, image
    finally:
        capture.release()
    if count == 0:
        raise MarkerError(f"{source}: not a readable video (expected {', '.join(VIDEO_ENDINGS)} or a folder of frames)")


def webm_writer(path, fps: float, size):
    """An OpenCV writer of VP9 WebM (what browsers play). OpenCV's FFMPEG backend prints a warning
    on stderr for any codec tag in a WebM file (the format lists none, and VP9 is used anyway), so
    stderr is closed while it opens; a writer that cannot open is a MarkerError."""
    import cv2

    sys.stderr.flush()
    saved = os.dup(2)
    try:
        with open(os.devnull, "wb") as null:
            os.dup2(null.fileno(), 2)
            writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"VP90"), fps, tuple(size))
    finally:
        os.dup2(saved, 2)
        os.close(saved)
    if not writer.isOpened():
        raise MarkerError(f"{path}: cannot write a VP9 WebM video (this OpenCV has no FFMPEG VP9 encoder)")
    return writer


def track(detections: list, times, marker: tuple[str, int], scale: float, smooth: int = 5) -> Track:
    """The marker's track from per-frame detections ({(dictionary, id): Detection} per frame)."""
    found = np.array([marker in d for d in detections])
    if not found.any():
        raise MarkerError(f"marker {marker[0]} id {marker[1]} is not in any frame")
    R = np.array([d[marker].rotation if marker in d else np.eye(3) for d in detections])
    t = np.array([d[marker].translation if marker in d else np.zeros(3) for d in detections])
    R, t = _fill(R, t, found, np.asarray(times, float))
    if smooth > 1:
        R, t = _smooth(R, t, smooth)
    return Track(marker, np.asarray(times, float), R, t, found, scale)


def _fill(R, t, found, times):
    """Interpolate lost frames between seen ones (slerp, linear); hold at the ends."""
    from scipy.spatial.transform import Rotation, Slerp

    seen = np.flatnonzero(found)
    if len(seen) == 1:
        return np.repeat(R[seen], len(R), axis=0), np.repeat(t[seen], len(t), axis=0)
    at = np.clip(times, times[seen[0]], times[seen[-1]])
    rotations = Slerp(times[seen], Rotation.from_matrix(R[seen]))(at).as_matrix()
    translations = np.column_stack([np.interp(at, times[seen], t[seen, k]) for k in range(3)])
    return rotations, translations


def _smooth(R, t, window: int):
    """A centred moving average over `window` frames (rotations by their chordal mean)."""
    from scipy.spatial.transform import Rotation

    half = window // 2
    rotations, translations = [], []
    for k in range(len(R)):
        lo, hi = max(0, k - half), min(len(R), k + half + 1)
        rotations.append(Rotation.from_matrix(R[lo:hi]).mean().as_matrix())
        translations.append(t[lo:hi].mean(axis=0))
    return np.array(rotations), np.array(translations)
