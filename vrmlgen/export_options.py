"""What an export (`vrmlgen export`, and every scenario of a batch) makes of a result: the world's
options and the formats to write."""

from __future__ import annotations

from dataclasses import dataclass

from .world import build_world
from .writers import FORMATS, GZIPPED, files
from .writers.scene import shared_texts


@dataclass(frozen=True)
class ExportOptions:
    """What `vrmlgen export` makes of a result: the world's options and the formats to write."""

    formats: tuple[str, ...] = ("wrl", "x3d", "html")
    colors: str | None = None
    loop: bool = True
    sensors: bool | None = None  # None: drawn below CROWD_AGENTS agents
    paths: bool | None = None
    position_tolerance: float | None = None  # None: 1 mm, 1 cm from CROWD_AGENTS agents
    heading_tolerance: float = 0.5
    x3d_version: str = "4.0"
    x3dom_js: str | None = None
    x3dom_css: str | None = None
    self_contained: bool = False
    embed_environment: bool = False  # draw an environment's shapes in the files too, instead of Inlining its file
    trajectories: tuple[str, ...] = ()  # a batch's trajectory files beside each result: sqlite, pedpy-txt (`trajectories.write`)

    def world(self, scenario: Scenario, result: SimResult, floor=None):
        """The World of a result (`floor`: a walkable area drawn as the ground, see `build_world`)."""
        return build_world(scenario, result, colors=self.colors, loop=self.loop, sensors=self.sensors, paths=self.paths,
                           position_tolerance=self.position_tolerance, heading_tolerance=self.heading_tolerance, floor=floor)

    def render(self, world, stem: str) -> dict[str, str | bytes]:
        """`{file name: text}` of every format, and `{path: bytes}` of what the pages need beside
        them (a self-contained X_ITE page's runtime, under `x_ite/`)."""
        page = {k: v for k, v in (("js_url", self.x3dom_js), ("css_url", self.x3dom_css)) if v} | {"self_contained": self.self_contained}
        options = {"x3d": {"version": self.x3d_version}, "x3dv": {"version": self.x3d_version}, "html": page,
                   "xite": {"self_contained": self.self_contained}}  # a gzip format takes the options of the encoding it compresses
        with shared_texts():  # every format's numbers formatted once
            return {name: data for f in self.formats
                    for name, data in files(world, f, f"{stem}{FORMATS[f]}", embed_environment=self.embed_environment,
                                            **options.get(GZIPPED.get(f, f), {})).items()}
