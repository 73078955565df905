"""The encoding-neutral World: nodes with typed fields, DEF names, ROUTEs and scripts.

Every writer (VRML97, X3D XML, HTML pages) renders this one model, so the encodings carry the same
nodes, DEF names and ROUTEs and differ only in syntax.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

from .types import FIELD_TYPES

CROWD_AGENTS = 200  # from this many agents a world is a crowd: no sensor spheres or paths unless asked, lighter bodies


@dataclass(frozen=True)
class Value:
    """A field value with its X3D type (`SFVec3f`, `MFFloat`, ...); numbers stay numpy arrays.

    `relative`: its precision is relative, as an SF value's always is: written with significant
    digits of its largest number, not only the type's decimals (an anchor's keys, whose error is
    seen through the camera as an angle)."""

    type: str
    data: object
    relative: bool = False


class Node:
    """A node: its type, optional DEF name and fields in order (values, a node or a list of nodes).

    Plain values are typed from `FIELD_TYPES`; fields given as None are left out."""

    __slots__ = ("type", "DEF", "fields")

    def __repr__(self) -> str:
        named = f" {self.DEF}" if self.DEF else ""
        return f"Node({self.type}{named}: {', '.join(self.fields) or 'no fields'})"

    def __init__(self, node_type: str, DEF: str | None = None, /, **fields):
        self.type, self.DEF, self.fields = node_type, DEF, {}
        for name, value in fields.items():
            if value is None:
                continue
            if isinstance(value, (Node, Use, Script, Value)) or (isinstance(value, list) and value and all(isinstance(v, (Node, Use, Script)) for v in value)):
                self.fields[name] = value
            else:
                self.fields[name] = Value(FIELD_TYPES[self.type, name], value)


@dataclass(frozen=True, eq=False)
class Use:
    """Another instance of a DEF'd node (`USE NAME`): the node itself is written once, before."""

    node: Node


class Shared:
    """Nodes shared through DEF/USE: the first `get` of a key makes the node with a fresh DEF name,
    later ones return a Use of it."""

    def __init__(self, namer):
        self.namer, self.nodes = namer, {}

    def get(self, key, name: str, make) -> Node | Use:
        if key in self.nodes:
            return Use(self.nodes[key])
        self.nodes[key] = node = make(self.namer.base(name))
        return node


@dataclass(frozen=True)
class ScriptField:
    """A Script interface declaration; `access` uses X3D's words (inputOnly, outputOnly, initializeOnly)."""

    access: str
    type: str
    name: str
    value: object = None


@dataclass(eq=False)
class Script:
    """A Script node with ECMAScript `source` (one text for every encoding)."""

    DEF: str
    interface: list[ScriptField]
    source: str
    type: str = "Script"


@dataclass(frozen=True)
class Route:
    from_node: str
    from_field: str
    to_node: str
    to_field: str


@dataclass(frozen=True, eq=False)
class EnvironmentView:
    """An environment in a world: its own file through an Inline (the node in `World.nodes`, the
    file and those it reads copied beside the world) in the encodings that read it, else
    `embedded`, the shapes as vrmlgen read them, in its place."""

    inline_formats: tuple[str, ...]  # the encodings whose viewers read the file (wrl, x3dv, x3d)
    files: dict  # {path beside the world: bytes}
    embedded: Node  # the ENVIRONMENT node with the shapes, in scenario coordinates
    extent: float  # its largest horizontal side (m)


@dataclass(eq=False)
class World:
    """A whole scene: root nodes (Script nodes among them, never deeper), routes and metadata."""

    title: str
    nodes: list
    routes: list[Route]
    meta: dict[str, str]
    stats: dict = field(default_factory=dict)  # keyframe counts before and after reduction
    duration: float = 0.0
    stand_ins: tuple = ((), ())  # (nodes, routes) that do the Scripts' work where scripts do not run
    agents: int = 0  # how many agents the world shows
    environment: EnvironmentView | None = None
    tolerance: float = 0.0  # m: how far its positions may be off the simulation's (the keyframes')

    def __repr__(self) -> str:
        return f"World({self.title!r}: {self.agents} agents, {self.duration:g} s, {sum(1 for _ in descendants(self.nodes))} nodes, {len(self.routes)} routes)"

    @property
    def crowd(self) -> bool:
        """Whether the world shows a crowd (CROWD_AGENTS or more): software-rendered, the triangles
        of its bodies cost most of a page's frames."""
        return self.agents >= CROWD_AGENTS

    def without_scripts(self) -> World:
        """The world for viewers without scripting: no Script nodes or routes touching them, and
        their stand-ins (e.g. baked colours for live sensors) in their place."""
        scripts = {n.DEF for n in self.nodes if isinstance(n, Script)}
        nodes, routes = self.stand_ins
        return World(self.title, [n for n in self.nodes if not isinstance(n, Script)] + list(nodes),
                     [r for r in self.routes if r.from_node not in scripts and r.to_node not in scripts] + list(routes),
                     self.meta, self.stats, self.duration, agents=self.agents, environment=self.environment, tolerance=self.tolerance)

    def with_environment_embedded(self) -> World:
        """The world with its environment's shapes in place of the Inline of its file (for pages,
        which cannot read local files, and encodings that cannot read the file)."""
        if self.environment is None:
            return self
        by = self.environment.embedded
        return dataclasses.replace(self, nodes=mapped(self.nodes, lambda n: by if isinstance(n, Node) and n.DEF == by.DEF else n), environment=None)

    def inlines_environment(self, fmt: str) -> bool:
        """Whether the world in encoding `fmt` shows its environment through an Inline of the file."""
        return self.environment is not None and fmt in self.environment.inline_formats

    def _repr_html_(self) -> str:
        from ..writers import html

        return html.notebook_frame(self)


def mapped(nodes: list, change) -> list:
    """`nodes` and the children below them, each passed through `change` (which returns a node,
    or None to leave it out); a node whose children change is copied."""
    out = []
    for node in nodes:
        node = change(node)
        if node is None:
            continue
        if isinstance(node, Node) and isinstance(node.fields.get("children"), list):
            copy = Node(node.type, node.DEF)
            copy.fields = {**node.fields, "children": mapped(node.fields["children"], change)}
            node = copy
        out.append(node)
    return out


def descendants(nodes):
    """Every Node, Use and Script of `nodes` and below them, depth first."""
    for node in nodes:
        yield node
        if isinstance(node, Node):
            yield from descendants(v for value in node.fields.values() for v in (value if isinstance(value, list) else [value])
                                   if isinstance(v, (Node, Use, Script)))
