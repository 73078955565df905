"""What `vrmlgen export` (and every scenario of a batch) makes of a result: the world's options
and the formats to write."""

from __future__ import annotations

from dataclasses import dataclass

from .errors import ExportError
from .world import build_world
from .writers import FORMATS, render


@dataclass(frozen=True)
class ExportOptions:
    """What `vrmlgen export` makes of a result: the world's options and the formats to write."""

    formats: tuple[str, ...] = ("wrl", "x3d", "html")
    colors: str | None = None
    loop: bool = True
    sensors: bool = True
    paths: bool = True
    position_tolerance: float = 1e-3
    heading_tolerance: float = 0.5
    x3d_version: str = "4.0"
    x3dom_js: str | None = None
    x3dom_css: str | None = None
    self_contained: bool = False

    @classmethod
    def from_args(cls, args) -> ExportOptions:
        """The options of parsed export flags; ExportError for a bad format or tolerance."""
        formats = tuple(dict.fromkeys(f.strip() for f in args.format.split(",") if f.strip()))
        if not formats or any(f not in FORMATS for f in formats):
            raise ExportError(f"--format: expected some of {', '.join(FORMATS)}, got {args.format!r}")
        if args.tolerance < 0 or args.heading_tolerance < 0:
            raise ExportError("--tolerance and --heading-tolerance: expected numbers of at least 0")
        return cls(formats=formats, colors=args.colors, loop=args.loop, sensors=args.sensors, paths=args.paths,
                   position_tolerance=args.tolerance, heading_tolerance=args.heading_tolerance, x3d_version=args.x3d_version,
                   x3dom_js=args.x3dom_js, x3dom_css=args.x3dom_css, self_contained=args.self_contained)

    def world(self, scenario: Scenario, result: SimResult):
        return build_world(scenario, result, colors=self.colors, loop=self.loop, sensors=self.sensors, paths=self.paths,
                           position_tolerance=self.position_tolerance, heading_tolerance=self.heading_tolerance)

    def render(self, world, stem: str) -> dict[str, str]:
        """`{file name: text}` of every format."""
        page = {k: v for k, v in (("js_url", self.x3dom_js), ("css_url", self.x3dom_css)) if v} | {"self_contained": self.self_contained}
        options = {"x3d": {"version": self.x3d_version}, "x3dv": {"version": self.x3d_version}, "html": page}
        return {f"{stem}{FORMATS[f]}": render(world, f"{stem}{FORMATS[f]}", **options.get(f, {})) for f in self.formats}
