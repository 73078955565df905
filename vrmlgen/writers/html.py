"""HTML pages: the scene embedded with X3DOM (with a player), and an X_ITE variant that runs scripts."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

from ..errors import ExportError
from ..templating import render
from . import instances, runtimes, text, tracks, x3d
from .scene import prepare

X3DOM_JS = "https://www.x3dom.org/download/1.8.3/x3dom.js"
X3DOM_CSS = "https://www.x3dom.org/download/1.8.3/x3dom.css"
X_ITE_JS = "https://cdn.jsdelivr.net/npm/x_ite@15.0.1/dist/x_ite.min.js"
FROM_DISK = ("This page was opened from the disk, where browsers do not let X_ITE load its components from x_ite/ beside it. "
             "Serve the folder (python -m http.server) and open it from there, or open the X3DOM page (.html), which works from the disk.")


def x3dom_page(world, path=None, *, js_url: str | None = None, css_url: str | None = None, self_contained: bool = False,
               width: int = 960, height: int = 600, max_width: int | None = None) -> str:
    """A page with the scene inline for X3DOM (which runs no Script: those nodes are left out).

    The canvas has the aspect ratio `width` x `height` and fills the window's width, or at most
    `max_width` pixels. X3DOM comes from `js_url` and `css_url` (default: x3dom.org);
    `self_contained` inlines them instead (local files; default: the copies packaged with
    vrmlgen), so that the page works offline."""
    plain, driven, motion = _played(world.without_scripts())
    js_inline = css_inline = None
    if self_contained:
        js_inline = text.script_text(_read(js_url or runtimes.X3DOM_JS))
        css_inline = _read(css_url or runtimes.X3DOM_CSS).replace("</style", "<\\/style")
    js_url, css_url = js_url or X3DOM_JS, css_url or X3DOM_CSS
    return render("page_x3dom.html", title=text.html_text(world.title), generator=text.html_text(world.meta["generator"]),
                  js_url=text.html_text(js_url), css_url=text.html_text(css_url), js_inline=js_inline, css_inline=css_inline,
                  missing=_missing("X3DOM", js_url), nodes=prepare(plain.nodes, "x3d"),
                  routes=plain.routes, width=width, height=height, crowd=world.crowd,
                  max_width=max_width, options=_options(world), interpolators=json.dumps(driven), tracks=_script_value(motion))


def xite_page(world, path=None, *, js_url: str | None = None, self_contained: bool = False, width: int = 960, height: int = 600,
              max_width: int | None = None) -> str:
    """A page that loads the X3D document (a JavaScript string in the page) into X_ITE, scripts and
    all, with the same player. X_ITE comes from `js_url` (default: jsDelivr); `self_contained`
    takes it from the folder `x_ite/` beside the page, where `companions` puts the packaged copy
    (served from any local web server, the page works offline)."""
    js_url = runtimes.X_ITE_SCRIPT if self_contained else js_url or X_ITE_JS
    played, driven, motion = _played(world)
    placed = None  # a crowd's bodies as InstancedShapes
    if motion is not None:
        nodes, placed = instances.instance(played.nodes, played.routes, motion)
        played = dataclasses.replace(played, nodes=nodes)
    document = x3d.document(played, components=[instances.COMPONENT] if placed else ())
    return render("page_xite.html", title=text.html_text(world.title), generator=text.html_text(world.meta["generator"]),
                  js_url=text.html_text(js_url), document=text.script_text(json.dumps(document)), missing=_missing("X_ITE", js_url),
                  beside=json.dumps(self_contained), from_disk=text.script_text(json.dumps(FROM_DISK)),
                  width=width, height=height, max_width=max_width, interpolators=json.dumps(driven), tracks=_script_value(motion),
                  instances=_script_value(placed), options=_options(world))


def notebook_frame(world) -> str:
    """An iframe showing the world with X3DOM, for a notebook cell."""
    page = x3dom_page(world, width=640, height=400, self_contained=True)
    return f'<iframe srcdoc="{text.html_text(page)}" width="680" height="520" style="border:0"></iframe>'


def _options(world) -> str:
    """The player's options; `crowd`: the X_ITE page draws without multisampling."""
    loop = next(n.fields["loop"].data for n in world.nodes if getattr(n, "DEF", None) == "CLOCK")
    return json.dumps({"duration": world.duration, "loop": bool(loop), "crowd": world.crowd})


def _played(world) -> tuple:
    """The world as a page plays it, the interpolators its player drives as nodes, and a crowd's
    tracks (`tracks.split`: the interpolators that each set one field, as one binary; None for a
    smaller world). The player drives what the run's CLOCK drove (not, say, an anchor's own
    clock), without the routes from CLOCK (a thousand routes from one field cost X_ITE seconds)."""
    driven = {r for r in world.routes if (r.from_node, r.from_field, r.to_field) == ("CLOCK", "fraction_changed", "set_fraction")}
    played = dataclasses.replace(world, routes=[r for r in world.routes if r not in driven])
    names = sorted({r.to_node for r in driven})
    if not world.crowd:
        return played, names, None
    nodes, routes, names, motion = tracks.split(played, names)
    return dataclasses.replace(played, nodes=nodes, routes=routes), names, motion


def companions(fmt: str, **options) -> dict[str, bytes]:
    """The files a page of format `fmt` needs beside it: `{path relative to the page: bytes}`."""
    return runtimes.x_ite_files() if fmt == "xite" and options.get("self_contained") else {}


def _script_value(value) -> str:
    """A value as JavaScript in the page's script (`null` for None)."""
    return text.script_text(json.dumps(value, separators=(",", ":")))


def _missing(viewer: str, url: str) -> str:
    """The page's message (a JavaScript string) for a viewer that did not load."""
    return text.script_text(json.dumps(f"The {viewer} viewer could not be loaded from {url}, so the scene cannot be shown. Offline? "
                                       "`vrmlgen export --self-contained` writes a page that carries its viewer."))


def _read(path) -> str:
    try:
        return Path(path).read_text(encoding="utf-8")
    except OSError as error:
        raise ExportError(f"{path}: cannot inline for a self-contained page: {error.strerror}") from None
