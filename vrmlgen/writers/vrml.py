"""The VRML syntax: VRML97 (ISO/IEC 14772-1) and X3D's ClassicVRML encoding (ISO/IEC 19776-2)."""

from __future__ import annotations

from ..templating import render
from .scene import prepare


def document(world, path=None) -> str:
    """VRML97: `#VRML V2.0 utf8`."""
    return _render(world, "vrml", "#VRML V2.0 utf8")


def classic(world, path=None, version: str = "4.0") -> str:
    """X3D ClassicVRML (`.x3dv`): the same nodes and routes with X3D's header and Script words."""
    from .x3d import check_version

    check_version(version)
    return _render(world, "x3dv", f"#X3D V{version} utf8\nPROFILE Immersive")


def _render(world, encoding: str, header: str) -> str:
    return render("world.wrl", header=header, title_comment=" ".join(world.title.split()), generator=world.meta["generator"],
                  nodes=prepare(world.nodes, encoding), routes=world.routes)
