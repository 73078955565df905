"""A printable sheet: a square marker face at its physical size, a white quiet zone and a caption,
as PNG (with its print resolution) and SVG (millimetres)."""

from __future__ import annotations

import base64
import html

import numpy as np

from .images import png_bytes

MM = 1000.0


def render(face: np.ndarray, size: float, quiet: float, caption: str, dpi: float) -> dict[str, bytes | str]:
    """{".png": bytes, ".svg": text} of `face` (a square grid, one pixel per module: 0 black, 255
    white) printed `size` metres wide inside a `quiet`-metre white margin, the caption below."""
    font = max(0.06 * size, 0.0025)
    band = 2 * font if caption else 0.0
    width, height = size + 2 * quiet, size + 2 * quiet + band
    return {".png": _png(face, size, quiet, width, height, font, caption, dpi), ".svg": _svg(face, size, quiet, width, height, font, caption)}


def _png(face, size, quiet, width, height, font, caption, dpi) -> bytes:
    import cv2

    ppm = dpi / 0.0254
    page = np.full((round(height * ppm), round(width * ppm)), 255, np.uint8)
    side, at = round(size * ppm), round(quiet * ppm)
    page[at:at + side, at:at + side] = cv2.resize(face, (side, side), interpolation=cv2.INTER_NEAREST if face.shape[0] <= 64 else cv2.INTER_AREA)
    if caption:
        text_px = font * ppm
        (tw, th), _ = cv2.getTextSize(caption, cv2.FONT_HERSHEY_SIMPLEX, 1.0, 1)
        scale = min(text_px / th, 0.95 * page.shape[1] / tw)
        (tw, th), _ = cv2.getTextSize(caption, cv2.FONT_HERSHEY_SIMPLEX, scale, max(1, round(scale)))
        baseline = round((2 * quiet + size + 1.5 * font) * ppm)
        cv2.putText(page, caption, ((page.shape[1] - tw) // 2, baseline), cv2.FONT_HERSHEY_SIMPLEX, scale, 0, max(1, round(scale)), cv2.LINE_AA)
    return png_bytes(page, dpi)


def _svg(face, size, quiet, width, height, font, caption) -> str:
    cell = size / face.shape[0] * MM
    x0 = quiet * MM
    if face.shape[0] <= 64 and set(np.unique(face)) <= {0, 255}:
        rows, cols = np.nonzero(face == 0)
        body = '<path fill="#000" shape-rendering="crispEdges" d="' + "".join(
            f"M{x0 + c * cell:.4f} {x0 + r * cell:.4f}h{cell:.4f}v{cell:.4f}h-{cell:.4f}z" for r, c in zip(rows, cols)) + '"/>'
    else:
        data = base64.b64encode(png_bytes(face)).decode("ascii")
        body = f'<image x="{x0:.4f}" y="{x0:.4f}" width="{size * MM:.4f}" height="{size * MM:.4f}" href="data:image/png;base64,{data}"/>'
    text = ""
    if caption:
        text = (f'<text x="{width * MM / 2:.4f}" y="{(2 * quiet + size + 1.5 * font) * MM:.4f}" font-family="sans-serif" '
                f'font-size="{font * MM:.4f}" text-anchor="middle">{html.escape(caption)}</text>')
    return (f'<?xml version="1.0" encoding="UTF-8"?>\n<svg xmlns="http://www.w3.org/2000/svg" width="{width * MM:.4f}mm" '
            f'height="{height * MM:.4f}mm" viewBox="0 0 {width * MM:.4f} {height * MM:.4f}">\n'
            f'<rect width="100%" height="100%" fill="#fff"/>\n{body}\n{text}\n</svg>\n')
