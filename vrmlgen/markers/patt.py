"""ARToolKit / AR.js markers: template (pattern) markers with their `.patt` files, and the 3x3 and
4x4 barcode (matrix code) markers.

Both have a black border of a quarter of the side (ARToolKit's pattern ratio 0.5). A `.patt` file
holds the interior sampled 16x16, in four orientations (each a further 90 degrees
counter-clockwise), each as B, G, R planes of 16 rows; a barcode reads its cells row by row, most
significant bit first, skipping the three locator corners (black top-left and bottom-left, white
bottom-right).
"""

from __future__ import annotations

import numpy as np

from ..errors import MarkerError

PATT_SIZE = 16
FACE_PX = 256  # template faces are drawn at this resolution
BARCODES = {3: 64, 4: 8192}  # cells per side -> how many codes (AR_MATRIX_CODE_3x3 / _4x4, no error correction)


def template_face(interior: np.ndarray) -> np.ndarray:
    """The whole marker face (border and interior) at FACE_PX, from an interior image (grey or BGR)."""
    import cv2

    inner = cv2.resize(interior, (FACE_PX // 2, FACE_PX // 2), interpolation=cv2.INTER_AREA)
    if inner.ndim == 3:
        inner = cv2.cvtColor(inner, cv2.COLOR_BGR2GRAY)
    face = np.zeros((FACE_PX, FACE_PX), np.uint8)
    face[FACE_PX // 4:3 * FACE_PX // 4, FACE_PX // 4:3 * FACE_PX // 4] = inner
    return face


def glyph(text: str) -> np.ndarray:
    """An interior showing `text` in black on white (asymmetric, so the orientation is known)."""
    import cv2

    if not text.strip():
        raise MarkerError("pattern text: expected some letters, got an empty text")
    side = FACE_PX // 2
    inner = np.full((side, side), 255, np.uint8)
    font, thick = cv2.FONT_HERSHEY_DUPLEX, 6
    (tw, th), _ = cv2.getTextSize(text, font, 1.0, thick)
    scale = 0.8 * side / max(tw, th)
    (tw, th), _ = cv2.getTextSize(text, font, scale, thick)
    cv2.putText(inner, text, ((side - tw) // 2, (side + th) // 2), font, scale, 0, thick, cv2.LINE_AA)
    return inner


def patt_text(face: np.ndarray) -> str:
    """The `.patt` file of a template face: its interior at 16x16, four orientations, B G R planes."""
    import cv2

    n = face.shape[0]
    inner = face[n // 4:n - n // 4, n // 4:n - n // 4]
    inner = cv2.cvtColor(inner, cv2.COLOR_GRAY2BGR) if inner.ndim == 2 else inner
    samples = cv2.resize(inner, (PATT_SIZE, PATT_SIZE), interpolation=cv2.INTER_AREA)
    blocks = []
    for turn in range(4):
        view = np.rot90(samples, turn)
        planes = [view[:, :, channel] for channel in (0, 1, 2)]  # OpenCV images are B, G, R already
        blocks.append("".join(" ".join(f"{v:3d}" for v in row) + "\n" for plane in planes for row in plane))
    return "\n".join(blocks)


def barcode_cells(code: int, cells: int) -> np.ndarray:
    """The cells (True = black) of barcode `code`, unrotated."""
    if cells not in BARCODES:
        raise MarkerError(f"barcode: expected 3x3 or 4x4, got {cells}x{cells}")
    if not 0 <= code < BARCODES[cells]:
        raise MarkerError(f"barcode {cells}x{cells}: ids are 0-{BARCODES[cells] - 1}, got {code}")
    grid = np.zeros((cells, cells), bool)
    grid[0, 0] = grid[cells - 1, 0] = True  # locators; bottom-right stays white
    free = [(r, c) for r in range(cells) for c in range(cells) if (r, c) not in ((0, 0), (cells - 1, 0), (cells - 1, cells - 1))]
    for k, (r, c) in enumerate(free):
        grid[r, c] = bool(code >> (len(free) - 1 - k) & 1)
    return grid


def barcode_face(code: int, cells: int) -> np.ndarray:
    """The whole barcode marker as a module grid of half cells, its black border a quarter of the side."""
    inner = np.where(np.kron(barcode_cells(code, cells), np.ones((2, 2), bool)), 0, 255).astype(np.uint8)
    return np.pad(inner, cells, constant_values=0)
