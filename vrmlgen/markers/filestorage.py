"""OpenCV's FileStorage files (YAML `%YAML:1.0` or XML `<opencv_storage>`), as written by its
calibration tools and tutorials: the top-level fields as plain values, read with OpenCV's own
parser, every fault one MarkerError naming the file (and the field)."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np

from ..errors import MarkerError

ENDINGS = {".yml": "YAML", ".yaml": "YAML", ".xml": "XML"}
_WHERE = re.compile(r"\((\d+)\): (.+?)'?$")  # OpenCV's parse errors end in "(LINE): what"


def is_storage(path: Path, text: str) -> bool:
    """A FileStorage file: by its first characters, or by its ending when it is not JSON."""
    start = text.lstrip()
    return start.startswith(("%YAML", "<?xml", "<opencv_storage")) or (path.suffix.lower() in ENDINGS and not start.startswith("{"))


def read_storage(path: Path, text: str, what: str) -> dict:
    """{name: value} of the top-level fields: numbers as float, text as str, sequences as lists,
    `opencv-matrix` nodes as 2-D float arrays. `what` names the file's kind in messages."""
    import cv2

    kind = ENDINGS.get(path.suffix.lower(), "XML" if text.lstrip().startswith("<") else "YAML")
    flags = cv2.FileStorage_READ | cv2.FileStorage_MEMORY | (cv2.FileStorage_FORMAT_XML if kind == "XML" else cv2.FileStorage_FORMAT_YAML)
    try:
        storage = cv2.FileStorage(text, flags)
        root = storage.root()
        fields = {name: root.getNode(name) for name in root.keys()} if root.isMap() else None
    except (cv2.error, SystemError) as error:
        raise MarkerError(f"{path}: not {what} (OpenCV {kind} FileStorage): {_reason(error)}") from None
    if not fields:
        raise MarkerError(f"{path}: not {what} (expected OpenCV {kind} FileStorage fields, found none)")
    return {name: _value(path, name, node) for name, node in fields.items()}


def _reason(error: Exception) -> str:
    """OpenCV's message in a few words: `line N: what` for a parse error."""
    text = str(error.__cause__ or error).strip().splitlines()[-1]
    where = _WHERE.search(text)
    return f"line {where[1]}: {where[2]}" if where else text.split("error: ")[-1]


def _value(path: Path, name: str, node):
    if node.isInt() or node.isReal():
        return node.real()
    if node.isString():
        return node.string()
    if node.isSeq():
        return [_value(path, f"{name}[{k}]", node.at(k)) for k in range(node.size())]
    if node.isMap():
        return _matrix(path, name, node)
    return None


def _matrix(path: Path, name: str, node) -> np.ndarray:
    """An `opencv-matrix` (rows, cols, dt, data) as a float array, checked."""
    parts = {key: node.getNode(key) for key in ("rows", "cols", "data")}
    if any(part.isNone() for part in parts.values()) or not (parts["rows"].isInt() and parts["cols"].isInt() and parts["data"].isSeq()):
        raise MarkerError(f"{path}: {name}: expected an opencv-matrix with whole rows and cols and a data sequence")
    rows, cols, data = int(parts["rows"].real()), int(parts["cols"].real()), parts["data"]
    values = [data.at(k) for k in range(data.size())]
    if not all(v.isInt() or v.isReal() for v in values) or len(values) != rows * cols:
        raise MarkerError(f"{path}: {name}: expected {rows}x{cols} = {rows * cols} numbers in its data, got {len(values)} items")
    return np.array([v.real() for v in values], float).reshape(rows, cols)
