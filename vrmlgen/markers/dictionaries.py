"""ArUco dictionaries by name (`DICT_4X4_50`, `4x4_50`, ...): validated, loaded lazily."""

from __future__ import annotations

from functools import cache

from ..errors import MarkerError

DEFAULT = "DICT_4X4_50"  # what `generate` prints
# What `detect` tries when no dictionary is named: the families people print, those with more bits
# first (where two read the same square, the one with more bits is the far less likely to be wrong).
COMMON = ("DICT_7X7_1000", "DICT_APRILTAG_36H11", "DICT_6X6_250", "DICT_ARUCO_ORIGINAL", "DICT_5X5_100", DEFAULT)
NAMES = tuple(f"DICT_{n}X{n}_{k}" for n in (4, 5, 6, 7) for k in (50, 100, 250, 1000)) + (
    "DICT_ARUCO_ORIGINAL", "DICT_APRILTAG_16H5", "DICT_APRILTAG_25H9", "DICT_APRILTAG_36H10", "DICT_APRILTAG_36H11",
    "DICT_ARUCO_MIP_36H12")


def canonical(name: str) -> str:
    """The dictionary's canonical name; a MarkerError lists the known ones."""
    key = str(name).strip().upper()
    key = key if key.startswith("DICT_") else f"DICT_{key}"
    if key not in NAMES:
        raise MarkerError(f"dictionary: expected one of {', '.join(NAMES)}, got {name!r}")
    return key


@cache
def dictionary(name: str = DEFAULT):
    import cv2

    return cv2.aruco.getPredefinedDictionary(getattr(cv2.aruco, canonical(name)))


def capacity(name: str) -> int:
    """How many marker ids the dictionary holds."""
    return int(dictionary(canonical(name)).bytesList.shape[0])


def check_id(name: str, marker_id: int) -> int:
    if not 0 <= marker_id < capacity(name):
        raise MarkerError(f"marker id: {canonical(name)} has ids 0-{capacity(name) - 1}, got {marker_id}")
    return marker_id
