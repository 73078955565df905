"""Marker squares in a photo: OpenCV's detection over one family or the common ones at once, each
square read once, and (no family named) the family the photo's markers share.

OpenCV 5: `ArucoDetector` over several dictionaries at once (ids come back as a flat array, empty
when nothing is found), its sub-pixel corner refinement switched on explicitly (its default is
none): the edge refinement (refine.py) starts from those corners.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cache

import numpy as np

from . import dictionaries


@dataclass(frozen=True)
class Found:
    markers: list[tuple[str, int, np.ndarray]]  # (dictionary, id, corners (4, 2) in the photo's pixels), sorted
    ignored: list[tuple[str, int]] = field(default_factory=list)  # lone codes of other families than the photo's

    def note(self) -> str | None:
        """The line that names the ignored codes, or None."""
        if not self.ignored:
            return None
        kept = sorted({name for name, *_ in self.markers})
        codes = ", ".join(f"{name} id {marker_id}" for name, marker_id in self.ignored)
        return (f"ignored {codes}: not the family of the photo's other markers ({', '.join(kept)}); "
                f"name it with --dictionary to use it")


@cache
def _detector(names: tuple[str, ...]):
    """One detector for the dictionaries: their candidate squares found once."""
    import cv2

    params = cv2.aruco.DetectorParameters()
    params.cornerRefinementMethod = cv2.aruco.CORNER_REFINE_SUBPIX
    params.cornerRefinementWinSize = 5
    params.relativeCornerRefinmentWinSize = 0.3
    params.cornerRefinementMaxIterations = 100
    params.cornerRefinementMinAccuracy = 0.001
    detector = cv2.aruco.ArucoDetector(dictionaries.dictionary(names[0]), params)
    detector.setDictionaries([dictionaries.dictionary(name) for name in names])
    return detector


def find_markers(image: np.ndarray, dictionary: str | None = None) -> Found:
    """Every marker of `dictionary` in the photo (BGR or grey). Without one, those of `dictionaries.COMMON`,
    each square read by one family only (the first of them that reads it), then only the family
    that most of the markers share (ties: the one with more bits); the others' codes are `ignored`."""
    import cv2

    gray = image if image.ndim == 2 else cv2.cvtColor(image, cv2.COLOR_BGR2GRAY)
    names = (dictionaries.canonical(dictionary),) if dictionary else dictionaries.COMMON
    corners, ids, _, which = _detector(names).detectMarkersMultiDict(gray)
    which, ids = np.ravel(which).astype(int), np.ravel(ids).astype(int)  # flat in OpenCV 5, empty when nothing is found
    quads = np.asarray(corners, float).reshape(-1, 4, 2)
    order = np.lexsort((ids, which))
    keep = _first_of_each_square(quads[order])
    markers = [(names[which[k]], int(ids[k]), quads[k]) for k in order[keep]]
    if dictionary or not markers:
        return Found(markers)
    counts = {name: sum(m[0] == name for m in markers) for name in names}
    shared = max(names, key=lambda name: (counts[name], -names.index(name)))
    return Found([m for m in markers if m[0] == shared], [(name, marker_id) for name, marker_id, _ in markers if name != shared])


def _first_of_each_square(quads: np.ndarray) -> np.ndarray:
    """Indices of the quads not read before them as the same square (centres closer than a
    quarter of the earlier quad's side)."""
    centres = quads.mean(axis=1)
    sides = np.linalg.norm(quads - np.roll(quads, 1, axis=1), axis=2).mean(axis=1)
    close = np.linalg.norm(centres[:, None] - centres[None], axis=2) < 0.25 * sides[None, :]
    keep: list[int] = []
    for k in range(len(quads)):
        if not close[k, keep].any():
            keep.append(k)
    return np.array(keep, int)
