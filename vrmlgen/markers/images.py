"""Reading photos safely (not an image, truncated files) and writing PNGs (with their print resolution)."""

from __future__ import annotations

import struct
import zlib
from pathlib import Path

import numpy as np

from ..errors import MarkerError

IMAGE_ENDINGS = (".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff", ".webp")
PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


def as_image(image) -> np.ndarray:
    """An image given as an array (BGR or grey, as OpenCV reads them) or as the path of a file."""
    if isinstance(image, np.ndarray):
        if image.ndim not in (2, 3) or image.size == 0:
            raise MarkerError(f"expected an image array of shape (H, W) or (H, W, channels), got shape {image.shape}")
        return image
    return read_image(image)


def read_image(path) -> np.ndarray:
    """The image as a BGR (or grey) array; a MarkerError when it is missing, not an image or truncated."""
    import cv2

    path = Path(path)
    try:
        data = path.read_bytes()
    except OSError as error:
        raise MarkerError(f"{path}: cannot read: {error.strerror}") from None
    problem = _truncation(data)
    if problem:
        raise MarkerError(f"{path}: truncated image ({problem})")
    image = cv2.imdecode(np.frombuffer(data, np.uint8), cv2.IMREAD_UNCHANGED)
    if image is None or image.size == 0:
        raise MarkerError(f"{path}: not an image (expected PNG, JPEG, BMP, TIFF or WebP)")
    if image.dtype != np.uint8:
        image = cv2.convertScaleAbs(image, alpha=255.0 / max(float(image.max()), 1.0))
    if image.ndim == 3 and image.shape[2] == 4:
        image = cv2.cvtColor(image, cv2.COLOR_BGRA2BGR)
    return image


def _truncation(data: bytes) -> str | None:
    """Why a PNG or JPEG file is incomplete (OpenCV decodes a cut JPEG with only a warning), or None."""
    if data.startswith(PNG_SIGNATURE):
        return _png_truncation(data)
    if data.startswith(b"\xff\xd8"):
        return _jpeg_truncation(data)
    return None


def _png_truncation(data: bytes) -> str | None:
    at = len(PNG_SIGNATURE)
    while at + 8 <= len(data):
        length, kind = struct.unpack(">I4s", data[at:at + 8])
        end = at + 12 + length
        if end > len(data):
            return f"the {kind.decode('latin-1')} chunk at byte {at} is cut off"
        if zlib.crc32(data[at + 4:end - 4]) != struct.unpack(">I", data[end - 4:end])[0]:
            return f"the {kind.decode('latin-1')} chunk at byte {at} is damaged"
        if kind == b"IEND":
            return None
        at = end
    return "no IEND chunk"


def _jpeg_truncation(data: bytes) -> str | None:
    at = 2
    while at + 2 <= len(data):
        if data[at] != 0xFF:
            return f"no segment marker at byte {at}"
        kind = data[at + 1]
        if kind == 0xD9:
            return None
        if kind == 0xFF or 0xD0 <= kind <= 0xD7 or kind == 0x01:
            at += 1 if kind == 0xFF else 2
            continue
        if at + 4 > len(data):
            break
        at += 2 + struct.unpack(">H", data[at + 2:at + 4])[0]
        if kind == 0xDA:  # entropy-coded scan: runs to the next marker that is not stuffing or a restart
            while True:
                at = data.find(b"\xff", at)
                if at < 0 or at + 1 >= len(data):
                    return "the image data stops before its end marker"
                if data[at + 1] == 0 or 0xD0 <= data[at + 1] <= 0xD7:
                    at += 2
                    continue
                break
    return "the file stops before its end marker"


def image_paths(paths, what: str = "image") -> list[Path]:
    """Files as given, folders expanded to their images (sorted by name)."""
    found = []
    for path in map(Path, paths):
        if path.is_dir():
            found += sorted(p for p in path.iterdir() if p.suffix.lower() in IMAGE_ENDINGS and p.is_file())
        elif path.exists():
            found.append(path)
        else:
            raise MarkerError(f"{path}: no such {what} file or folder")
    return found


def png_bytes(image: np.ndarray, dpi: float | None = None) -> bytes:
    """PNG bytes, with a pHYs chunk when `dpi` is given so that the page prints at its size."""
    import cv2

    ok, encoded = cv2.imencode(".png", image, [cv2.IMWRITE_PNG_COMPRESSION, 9])
    data = encoded.tobytes()
    if dpi is None:
        return data
    per_metre = round(dpi / 0.0254)
    body = b"pHYs" + struct.pack(">IIB", per_metre, per_metre, 1)
    chunk = struct.pack(">I", 9) + body + struct.pack(">I", zlib.crc32(body))
    ihdr_end = len(PNG_SIGNATURE) + 8 + 13 + 4
    return data[:ihdr_end] + chunk + data[ihdr_end:]
