"""VRML97 (ISO/IEC 14772-1, `#VRML V2.0 utf8`)."""

from __future__ import annotations

from ..templating import render
from .scene import prepare


def document(world, path=None) -> str:
    comment = " ".join(world.title.split())
    return render("world.wrl", title_comment=comment, generator=world.meta["generator"],
                  nodes=prepare(world.nodes, "vrml"), routes=world.routes)
