"""Printable markers: ArUco (any dictionary), the paper's presets, pattern and barcode markers for
ARToolKit / AR.js, and the ChArUco calibration board. Each returns `{file name: content}`."""

from __future__ import annotations

import numpy as np

from ..errors import MarkerError
from . import dictionaries, patt, sheet
from .board import Board
from .presets import preset

KINDS = ("aruco", "pattern", "barcode3x3", "barcode4x4")


def _check(size: float, dpi: float, quiet: float | None):
    if not size > 0:
        raise MarkerError(f"--size: expected the marker's side in metres (> 0), got {size}")
    if not 50 <= dpi <= 2400:
        raise MarkerError(f"--dpi: expected 50-2400, got {dpi}")
    if quiet is not None and quiet < 0:
        raise MarkerError(f"--quiet: expected a margin in metres (>= 0), got {quiet}")


def _files(stem: str, face: np.ndarray, size: float, quiet: float, caption: str, dpi: float) -> dict:
    return {f"{stem}{ending}": content for ending, content in sheet.render(face, size, quiet, caption, dpi).items()}


def aruco_marker(marker_id: int, dictionary: str = dictionaries.DEFAULT, size: float = 0.05, dpi: float = 300,
                 quiet: float | None = None, caption: str | None = None, stem: str | None = None) -> dict:
    """An ArUco marker `size` metres wide (the black square), a quiet zone (default two cells) and a caption."""
    import cv2

    _check(size, dpi, quiet)
    name = dictionaries.canonical(dictionary)
    dictionaries.check_id(name, marker_id)
    cells = dictionaries.dictionary(name).markerSize + 2
    face = cv2.aruco.generateImageMarker(dictionaries.dictionary(name), marker_id, cells)
    quiet = 2 * size / cells if quiet is None else quiet
    caption = f"{name} id {marker_id}, {size * 1000:g} mm" if caption is None else caption
    return _files(stem or f"aruco_{name[5:].lower()}_id{marker_id}", face, size, quiet, caption, dpi)


def preset_marker(name: str, kind: str = "aruco", size: float = 0.05, dpi: float = 300) -> dict:
    """One of the paper's markers (spd, ssd, repulsive, ar-repulsive) as an ArUco, pattern or barcode marker."""
    p = preset(name)
    worlds = ", ".join(f"{e}.toml" for e in p.examples[:2]) + (", ..." if len(p.examples) > 2 else "")
    if kind == "aruco":
        return aruco_marker(p.marker_id, p.dictionary, size, dpi, caption=f"{p.glyph} id {p.marker_id}: {worlds}", stem=p.name)
    if kind == "pattern":
        return pattern_marker(p.glyph, size=size, dpi=dpi, stem=f"{p.name}_pattern", caption=f"{p.glyph} pattern: {worlds}")
    if kind in ("barcode3x3", "barcode4x4"):
        cells = int(kind[-1])
        return barcode_marker(p.marker_id, cells, size, dpi, stem=f"{p.name}_{kind}", caption=f"{p.glyph} {cells}x{cells} barcode {p.marker_id}: {worlds}")
    raise MarkerError(f"--kind: expected one of {', '.join(KINDS)}, got {kind!r}")


def pattern_marker(text: str | None = None, interior: np.ndarray | None = None, size: float = 0.08, dpi: float = 300,
                   stem: str = "pattern", caption: str | None = None) -> dict:
    """An ARToolKit / AR.js template marker (text or an image inside a thick border) and its `.patt`."""
    _check(size, dpi, None)
    face = patt.template_face(patt.glyph(text) if interior is None else interior)
    files = _files(stem, face, size, size / 4, caption if caption is not None else f"pattern {text or stem}, {size * 1000:g} mm", dpi)
    files[f"{stem}.patt"] = patt.patt_text(face)
    return files


def barcode_marker(code: int, cells: int = 3, size: float = 0.08, dpi: float = 300, stem: str | None = None, caption: str | None = None) -> dict:
    """An ARToolKit / AR.js barcode marker (matrixCodeType 3x3 or 4x4)."""
    _check(size, dpi, None)
    face = patt.barcode_face(code, cells)
    return _files(stem or f"barcode_{cells}x{cells}_id{code}", face, size, size / 4,
                  caption if caption is not None else f"{cells}x{cells} barcode {code}, {size * 1000:g} mm", dpi)


def charuco_board(board: Board = Board(), dpi: float = 300) -> dict:
    """The calibration board at its printed size (PNG, SVG) and its layout file for `calibrate --board`."""
    from .images import png_bytes

    _check(board.square_size, dpi, None)
    ppm = dpi / 0.0254
    sx, sy = board.squares
    margin = board.square_size / 2
    size_px = (round(sx * board.square_size * ppm), round(sy * board.square_size * ppm))
    image = board.opencv().generateImage(size_px, marginSize=0, borderBits=1)
    pad = round(margin * ppm)
    page = np.pad(image, pad, constant_values=255)
    caption = f"ChArUco {sx}x{sy}, squares {board.square_size * 1000:g} mm, markers {board.marker_size * 1000:g} mm, {board.dictionary}"
    width, height = sx * board.square_size + 2 * margin, sy * board.square_size + 2 * margin
    svg = (f'<?xml version="1.0" encoding="UTF-8"?>\n<svg xmlns="http://www.w3.org/2000/svg" width="{width * 1000:.4f}mm" '
           f'height="{height * 1000:.4f}mm" viewBox="0 0 {width * 1000:.4f} {height * 1000:.4f}">\n<title>{caption}</title>\n'
           f'<image x="0" y="0" width="{width * 1000:.4f}" height="{height * 1000:.4f}" href="{board.name}.png"/>\n</svg>\n')
    return {f"{board.name}.png": png_bytes(page, dpi), f"{board.name}.svg": svg, f"{board.name}.json": board.to_json()}
