"""From photos or video to results: detection over every frame of a source, and the baked files."""

from __future__ import annotations

import json
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import MarkerError
from .baking import bake, fit_scale
from .camera import Camera
from .detection import Detection, choose, detect, survey
from .images import image_paths, png_bytes, read_image
from .video import frame_rate, frames, is_video, track, webm_writer

BAKED = ("wrl", "x3d", "html")


def detect_source(source, camera, size: float, dictionary: str | None = None, fps: float | None = None):
    """[(label, time or None, camera for the frame, Survey or the MarkerError that skipped the photo)]
    for a photo, a folder of photos (one that cannot be used is skipped, the rest go on) or a video."""
    source = Path(source)
    if is_video(source):
        out, previous = [], {}
        for k, (t, image) in enumerate(frames(source, fps)):
            cam = camera.for_image(image.shape[1::-1], source)
            seen = survey(image, cam, size, dictionary, previous)
            previous = {d.key: d.rotation for d in seen.detections} or previous
            dictionary = dictionary or next((d.dictionary for d in seen.detections), None)  # the family seen first, from then on
            out.append((f"{source}#{k}", t, cam, seen))
        return out
    out = []
    for path in image_paths([source], "photo"):
        try:
            image = read_image(path)
            cam = camera.for_image(image.shape[1::-1], path)
            out.append((str(path), None, cam, survey(image, cam, size, dictionary)))
        except MarkerError as error:
            if not source.is_dir():
                raise
            out.append((str(path), None, None, error))
    return out


def _undistorted(image: np.ndarray, camera) -> np.ndarray:
    import cv2

    image = cv2.cvtColor(image, cv2.COLOR_GRAY2BGR) if image.ndim == 2 else image
    return cv2.undistort(image, camera.matrix, camera.dist)


def _worlds(world, stem: str, camera) -> dict:
    from ..writers import FORMATS, files as world_files

    w, h = camera.image_size
    return {name: data for fmt in BAKED
            for name, data in world_files(world, fmt, f"{stem}{FORMATS[fmt]}", **({"width": w, "height": h, "max_width": w, "self_contained": True} if fmt == "html" else {})).items()}


@dataclass(frozen=True)
class Sighting:
    """The marker to anchor on, found in a photo: before any world is built, so that a photo
    without it is refused at once."""

    photo: Path
    image: np.ndarray
    camera: Camera  # at the photo's size
    chosen: Detection


def sight(photo, camera, size: float, *, marker: int | None = None, dictionary: str | None = None, why: str = "") -> Sighting:
    """`dictionary` id `marker` (None: any, when only one is seen) in `photo`; `why` names where
    the wanted marker comes from."""
    image = read_image(photo)
    camera = camera.for_image(image.shape[1::-1], photo)
    return Sighting(Path(photo), image, camera, choose(survey(image, camera, size, dictionary).detections, photo, marker, dictionary, why))


def bake_sighting(world, sighting: Sighting, size: float, *, stem: str, scale: float | None = None, form: str = "camera"):
    """({file name: content}, report lines): the world anchored on the sighted marker."""
    photo, camera, chosen = sighting.photo, sighting.camera, sighting.chosen
    scale = fit_scale(world, size) if scale is None else _check_scale(scale)
    texture = f"{stem}.backdrop.png"
    files = _worlds(bake(world, chosen.anchor(scale), camera, texture, form=form), stem, camera)
    files[texture] = png_bytes(_undistorted(sighting.image, camera))
    files[f"{stem}.anchor.json"] = json.dumps({"source": str(photo), "form": form, "marker": chosen.to_json(camera, scale)}, indent=2) + "\n"
    report = [f"{photo}: marker {chosen.name} at {np.linalg.norm(chosen.translation):.3f} m, reprojection error {chosen.error:.3f} px, scale {scale:g}"]
    return files, report + [f"{photo}: warning: {w}" for w in chosen.warnings]


def bake_photo(world, photo, camera, size: float, *, stem: str, marker: int | None = None, dictionary: str | None = None,
               why: str = "", scale: float | None = None, form: str = "camera"):
    """({file name: content}, report lines): `sight`, then `bake_sighting`."""
    return bake_sighting(world, sight(photo, camera, size, marker=marker, dictionary=dictionary, why=why), size, stem=stem, scale=scale, form=form)


def bake_video(world, source, camera, size: float, *, stem: str, marker: int | None = None, dictionary: str | None = None,
               why: str = "", scale: float | None = None, form: str = "camera", fps: float | None = None, smooth: int = 5):
    """({file name: content}, report lines): the world anchored on the marker through a video (at
    its own frame rate unless `fps` is given; a folder of frames at FOLDER_RATE)."""
    times, per_frame, cam = [], [], None
    with tempfile.TemporaryDirectory() as tmp:
        movie = Path(tmp) / "backdrop.webm"
        writer = None
        previous = {}
        for t, image in frames(source, fps):
            cam = camera.for_image(image.shape[1::-1], source)
            found = detect(image, cam, size, dictionary, previous)
            previous = {d.key: d.rotation for d in found} or previous
            dictionary = dictionary or next((d.dictionary for d in found), None)  # the family seen first, from then on
            times.append(t)
            per_frame.append({d.key: d for d in found})
            if writer is None:
                writer = webm_writer(movie, frame_rate(source, fps), cam.image_size)
            writer.write(_undistorted(image, cam))
        writer.release()
        movie_bytes = movie.read_bytes()
    seen = {key: next(d[key] for d in per_frame if key in d) for key in sorted({key for d in per_frame for key in d})}
    chosen = choose(list(seen.values()), f"{source} (every frame)", marker, dictionary, why)
    scale = fit_scale(world, size) if scale is None else _check_scale(scale)
    path = track(per_frame, times, chosen.key, scale, smooth)
    texture = f"{stem}.backdrop.webm"
    files = _worlds(bake(world, path, cam, texture, form=form), stem, cam)
    files[texture] = movie_bytes
    lost = path.lost()
    files[f"{stem}.anchor.json"] = json.dumps({
        "source": str(source), "form": form, "marker": {"id": chosen.marker_id, "dictionary": chosen.dictionary}, "scale": scale,
        "times": np.round(path.times, 6).tolist(), "found": path.found.tolist(),
        "lost": [{"first": a, "last": b, "filled": how} for a, b, how in lost],
        "translations": np.round(path.translations, 6).tolist()}, indent=2) + "\n"
    report = [f"{source}: {len(times)} frames, marker {chosen.name} seen in {int(path.found.sum())}, scale {scale:g}"]
    report += [f"  lost in frames {a}-{b}: {how}" for a, b, how in lost]
    return files, report


def _check_scale(scale: float) -> float:
    if not scale > 0:
        raise MarkerError(f"--scale: expected world metres per marker metre (> 0), got {scale}")
    return float(scale)
