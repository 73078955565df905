"""X3D XML encoding (ISO/IEC 19776-1), version 4.0 by default or 3.3, profile Immersive."""

from __future__ import annotations

from ..errors import ExportError
from ..templating import render
from . import text
from .scene import prepare

VERSIONS = ("4.0", "3.3")


def check_version(version: str) -> None:
    if version not in VERSIONS:
        raise ExportError(f"X3D version: expected one of {', '.join(VERSIONS)}, got {version!r}")


def document(world, path=None, version: str = "4.0", components=()) -> str:
    """The X3D document; `components`: (name, level) of components beyond the profile's."""
    check_version(version)
    meta = [(name, text.xml_attribute(content)) for name, content in world.meta.items()]
    return render("world.x3d", version=version, meta=meta, components=components, nodes=prepare(world.nodes, "x3d"), routes=world.routes)
