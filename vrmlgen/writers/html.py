"""HTML pages: the scene embedded with X3DOM (with a player), and an X_ITE variant that runs scripts."""

from __future__ import annotations

import json
from pathlib import Path

from ..errors import ExportError
from ..templating import render
from . import runtimes, text, x3d
from .scene import prepare

X3DOM_JS = "https://www.x3dom.org/download/1.8.3/x3dom.js"
X3DOM_CSS = "https://www.x3dom.org/download/1.8.3/x3dom.css"
X_ITE_JS = "https://cdn.jsdelivr.net/npm/x_ite@15.0.1/dist/x_ite.min.js"
X3DOM_COARSE = {"Sphere": ("subdivision", "10 8"), "Cylinder": ("subdivision", "12")}  # X3DOM's own fields (24 24, 32)


def x3dom_page(world, path=None, *, js_url: str | None = None, css_url: str | None = None, self_contained: bool = False,
               width: int = 960, height: int = 600, max_width: int | None = None) -> str:
    """A page with the scene inline for X3DOM (which runs no Script: those nodes are left out).

    The canvas has the aspect ratio `width` x `height` and fills the window's width, or at most
    `max_width` pixels. X3DOM comes from `js_url` and `css_url` (default: x3dom.org);
    `self_contained` inlines them instead (local files; default: the copies packaged with
    vrmlgen), so that the page works offline."""
    plain = world.without_scripts()
    js_inline = css_inline = None
    if self_contained:
        js_inline = text.script_text(_read(js_url or runtimes.X3DOM_JS))
        css_inline = _read(css_url or runtimes.X3DOM_CSS).replace("</style", "<\\/style")
    js_url, css_url = js_url or X3DOM_JS, css_url or X3DOM_CSS
    nodes = prepare(plain.nodes, "x3d")
    return render("page_x3dom.html", title=text.html_text(world.title), generator=text.html_text(world.meta["generator"]),
                  js_url=text.html_text(js_url), css_url=text.html_text(css_url), js_inline=js_inline, css_inline=css_inline,
                  missing=_missing("X3DOM", js_url), nodes=_coarse(nodes) if world.crowd else nodes,
                  routes=plain.routes, width=width, height=height,
                  max_width=max_width, options=_options(world), interpolators=json.dumps(_driven(plain)))


def xite_page(world, path=None, *, js_url: str | None = None, self_contained: bool = False, width: int = 960, height: int = 600,
              max_width: int | None = None) -> str:
    """A page that loads the X3D document (a JavaScript string in the page) into X_ITE, scripts and
    all, with the same player. X_ITE comes from `js_url` (default: jsDelivr); `self_contained`
    takes it from the folder `x_ite/` beside the page, where `companions` puts the packaged copy
    (served from any local web server, the page works offline)."""
    js_url = runtimes.X_ITE_SCRIPT if self_contained else js_url or X_ITE_JS
    return render("page_xite.html", title=text.html_text(world.title), generator=text.html_text(world.meta["generator"]),
                  js_url=text.html_text(js_url), document=text.script_text(json.dumps(x3d.document(world))), missing=_missing("X_ITE", js_url),
                  width=width, height=height, max_width=max_width, interpolators=json.dumps(_driven(world)), options=_options(world))


def notebook_frame(world) -> str:
    """An iframe showing the world with X3DOM, for a notebook cell."""
    page = x3dom_page(world, width=640, height=400, self_contained=True)
    return f'<iframe srcdoc="{text.html_text(page)}" width="680" height="520" style="border:0"></iframe>'


def _options(world) -> str:
    """The player's options; `coarse`: X_ITE draws its primitives with fewer triangles."""
    loop = next(n.fields["loop"].data for n in world.nodes if getattr(n, "DEF", None) == "CLOCK")
    return json.dumps({"duration": world.duration, "loop": bool(loop), "coarse": world.crowd})


def _coarse(items: list[dict]) -> list[dict]:
    """Prepared nodes with X3DOM's subdivision fields set lower on spheres and cylinders (1000
    spheres of 24 x 24 take 45 s to load with software GL, of 10 x 8 16 s)."""
    for item in items:
        if item["type"] in X3DOM_COARSE:
            item["attrs"].append(X3DOM_COARSE[item["type"]])
        for _, children in item["children"]:
            _coarse(children)
    return items


def _driven(world) -> list[str]:
    """The interpolators the run's CLOCK drives: the player drives them instead (not, say, an
    anchor's own clock)."""
    return sorted({r.to_node for r in world.routes if (r.from_node, r.from_field, r.to_field) == ("CLOCK", "fraction_changed", "set_fraction")})


def companions(fmt: str, **options) -> dict[str, bytes]:
    """The files a page of format `fmt` needs beside it: `{path relative to the page: bytes}`."""
    return runtimes.x_ite_files() if fmt == "xite" and options.get("self_contained") else {}


def _missing(viewer: str, url: str) -> str:
    """The page's message (a JavaScript string) for a viewer that did not load."""
    return text.script_text(json.dumps(f"The {viewer} viewer could not be loaded from {url}, so the scene cannot be shown. Offline? "
                                       "`vrmlgen export --self-contained` writes a page that carries its viewer."))


def _read(path) -> str:
    try:
        return Path(path).read_text(encoding="utf-8")
    except OSError as error:
        raise ExportError(f"{path}: cannot inline for a self-contained page: {error.strerror}") from None
