"""Writers by file ending: `export(world, path)` picks one; an unknown ending lists the known ones."""

from __future__ import annotations

from pathlib import Path

from ..atomic import write_files
from ..errors import ExportError
from . import html, vrml, x3d

WRITERS = {".xite.html": html.xite_page, ".html": html.x3dom_page, ".x3d": x3d.document, ".x3dv": vrml.classic, ".wrl": vrml.document}
FORMATS = {"wrl": ".wrl", "x3d": ".x3d", "x3dv": ".x3dv", "html": ".html", "xite": ".xite.html"}


def writer_for(path) -> tuple[str, object]:
    name = Path(path).name.lower()
    for ending, writer in WRITERS.items():
        if name.endswith(ending):
            return ending, writer
    raise ExportError(f"{path}: unknown file ending; known: {', '.join(WRITERS)}")


def render(world, path, **options) -> str:
    """The text of `world` in the encoding that `path`'s ending names."""
    _, writer = writer_for(path)
    return writer(world, Path(path), **options)


def export(world, path, **options) -> Path:
    """Write `world` to `path` (atomically) in the encoding its ending names."""
    write_files({path: render(world, path, **options)})
    return Path(path)
