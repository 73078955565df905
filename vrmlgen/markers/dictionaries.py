"""ArUco dictionaries by name (`DICT_4X4_50`, `4x4_50`, ...) or custom ones from OpenCV's YAML/XML
dictionary files (`nmarkers`, `markersize`, `marker_0` ...; `maxCorrectionBits` optional), as its
`Dictionary::readDictionary` reads them: validated, loaded lazily."""

from __future__ import annotations

from functools import cache
from pathlib import Path

from ..errors import MarkerError, shown
from .filestorage import ENDINGS, read_storage

DEFAULT = "DICT_4X4_50"  # what `generate` prints
# What `detect` tries when no dictionary is named: the families people print, those with more bits
# first (where two read the same square, the one with more bits is the far less likely to be wrong).
COMMON = ("DICT_7X7_1000", "DICT_APRILTAG_36H11", "DICT_6X6_250", "DICT_ARUCO_ORIGINAL", "DICT_5X5_100", DEFAULT)
NAMES = tuple(f"DICT_{n}X{n}_{k}" for n in (4, 5, 6, 7) for k in (50, 100, 250, 1000)) + (
    "DICT_ARUCO_ORIGINAL", "DICT_APRILTAG_16H5", "DICT_APRILTAG_25H9", "DICT_APRILTAG_36H10", "DICT_APRILTAG_36H11",
    "DICT_ARUCO_MIP_36H12")


def canonical(name: str) -> str:
    """The dictionary's canonical name (a custom one: its file's path); a MarkerError lists the known ones."""
    if is_file_name(name):
        return str(Path(name))
    key = str(name).strip().upper()
    key = key if key.startswith("DICT_") else f"DICT_{key}"
    if key not in NAMES:
        raise MarkerError(f"dictionary: expected one of {', '.join(NAMES)} or an OpenCV dictionary file (.yml, .yaml, .xml), got {name!r}")
    return key


def is_file_name(name) -> bool:
    return Path(str(name)).suffix.lower() in ENDINGS


@cache
def dictionary(name: str = DEFAULT):
    import cv2

    name = canonical(name)
    if is_file_name(name):
        return _load(Path(name))
    return cv2.aruco.getPredefinedDictionary(getattr(cv2.aruco, name))


def _load(path: Path):
    """A custom dictionary from its file; a MarkerError names the file and the field."""
    import cv2
    import numpy as np

    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as error:
        raise MarkerError(f"{path}: cannot read the dictionary file: {getattr(error, 'strerror', None) or 'not text'}") from None
    data = read_storage(path, text, "an ArUco dictionary file")
    count, size, corrections = (_whole(path, data, name, low) for name, low in (("nmarkers", 1), ("markersize", 2), ("maxCorrectionBits", 0)))
    codes = []
    for k in range(count):
        name = f"marker_{k}"
        bits = data.get(name)
        if not isinstance(bits, str) or len(bits) != size * size or set(bits) - {"0", "1"}:
            raise MarkerError(f"{path}: {name}: expected {size * size} characters 0 or 1 (markersize {size} squared), got {shown(bits)}")
        codes.append(cv2.aruco.Dictionary.getByteListFromBits(np.array([c == "1" for c in bits], np.uint8).reshape(size, size)))
    return cv2.aruco.Dictionary(np.concatenate(codes), size, corrections)


def _whole(path: Path, data: dict, name: str, low: int) -> int:
    """A whole-number field, at least `low` (maxCorrectionBits may be left out: 0)."""
    value = data.get(name, 0.0 if name == "maxCorrectionBits" else None)
    if not isinstance(value, float) or value != round(value) or value < low:
        raise MarkerError(f"{path}: {name}: " + ("missing" if value is None else f"expected a whole number >= {low}, got {shown(value)}"))
    return int(value)


def capacity(name: str) -> int:
    """How many marker ids the dictionary holds."""
    return int(dictionary(canonical(name)).bytesList.shape[0])


def check_id(name: str, marker_id: int) -> int:
    if not 0 <= marker_id < capacity(name):
        raise MarkerError(f"marker id: {canonical(name)} has ids 0-{capacity(name) - 1}, got {marker_id}")
    return marker_id
