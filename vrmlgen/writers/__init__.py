"""Writers by format (`wrl`, `x3d`, `x3dv`, their gzip-compressed `wrz`, `x3dz`, `x3dvz`, and the
pages `html`, `xite`); `export(world, path)` picks one by the file's ending, and an unknown ending
lists the known ones."""

from __future__ import annotations

import gzip
from pathlib import Path

from ..atomic import write_files
from ..errors import ExportError
from . import html, vrml, x3d

FORMATS = {"wrl": ".wrl", "x3d": ".x3d", "x3dv": ".x3dv", "wrz": ".wrz", "x3dz": ".x3dz", "x3dvz": ".x3dvz", "html": ".html",
           "xite": ".xite.html"}
WRITERS = {"wrl": vrml.document, "x3d": x3d.document, "x3dv": vrml.classic, "html": html.x3dom_page, "xite": html.xite_page}
GZIPPED = {"wrz": "wrl", "x3dz": "x3d", "x3dvz": "x3dv"}  # a format and the encoding it compresses


def format_of(path) -> str:
    """The format a file's ending names (the longest ending that matches: `.xite.html` before `.html`)."""
    name = Path(path).name.lower()
    for fmt, ending in sorted(FORMATS.items(), key=lambda item: -len(item[1])):
        if name.endswith(ending):
            return fmt
    raise ExportError(f"{path}: unknown file ending; known: {', '.join(FORMATS.values())}")


def render_as(world, fmt: str, path=None, *, inline_environment: bool = False, **options) -> str:
    """The text of `world` in format `fmt` (of a gzip format: the text it compresses; a page's
    relative links are taken from `path`). An environment is embedded, unless `inline_environment`
    and the encoding Inlines its file (which the caller then writes beside it: `files` does)."""
    encoding = GZIPPED.get(fmt, fmt)
    if not (inline_environment and world.inlines_environment(encoding)):
        world = world.with_environment_embedded()
    return WRITERS[encoding](world, None if path is None else Path(path), **options)


def render(world, path, **options) -> str:
    """The text of `world` in the encoding that `path`'s ending names."""
    return render_as(world, format_of(path), path, **options)


def files(world, fmt: str, name: str, *, embed_environment: bool = False, **options) -> dict[str, str | bytes]:
    """`{name: text}` of `world` in format `fmt` (bytes for a gzip format: the same input, the same
    bytes), and `{path beside it: bytes}` of the files it needs there: a self-contained X_ITE
    page's runtime, an Inlined environment's files (unless `embed_environment`)."""
    beside = Path(name).parent
    inline = not embed_environment and world.inlines_environment(GZIPPED.get(fmt, fmt))
    document = render_as(world, fmt, name, inline_environment=inline, **options)
    if fmt in GZIPPED:
        document = gzip.compress(document.encode("utf-8"), compresslevel=6, mtime=0)
    needed = html.companions(fmt, **options) | (world.environment.files if inline else {})
    return {name: document} | {(beside / relative).as_posix(): data for relative, data in needed.items()}


def export(world, path, **options) -> Path:
    """Write `world` to `path` (atomically) in the encoding its ending names, with the files a
    page needs beside it."""
    write_files(files(world, format_of(path), str(path), **options))
    return Path(path)
