"""The X3D XML encoding read into scene nodes (lxml): attributes as tokens, child elements by their
containerField, DEF/USE, and ProtoDeclare bodies expanded at each ProtoInstance."""

from __future__ import annotations

import copy

from ..errors import ScenarioError
from .classic import scalars
from .nodes import Bound, SceneNode, bind

# The containerField of the child nodes the walker reads, where X3D gives them a default other than `children`.
CONTAINERS = {**dict.fromkeys(("Box", "Sphere", "Cylinder", "Cone", "IndexedFaceSet", "IndexedTriangleSet", "TriangleSet",
                               "ElevationGrid", "Extrusion"), "geometry"),
              "Coordinate": "coord", "CoordinateDouble": "coord", "Appearance": "appearance", "Material": "material"}
SKIPPED = {"head", "ROUTE", "IS", "ProtoInterface", "field", "fieldValue", "ExternProtoDeclare", "IMPORT", "EXPORT"}


def parse(data: bytes, source: str) -> list[SceneNode]:
    """The nodes of an X3D file's Scene; a ScenarioError names the line of what is wrong."""
    from lxml import etree

    try:
        root = etree.fromstring(data, etree.XMLParser(resolve_entities=False, no_network=True, huge_tree=True))
    except etree.XMLSyntaxError as error:
        raise ScenarioError(f"not valid XML: {error}", file=source) from None
    scene = root if root.tag == "Scene" else root.find("Scene")
    if scene is None:
        raise ScenarioError("expected an X3D file with a <Scene>", file=source)
    return _Reader(source).children(scene).get("children", [])


class _Reader:
    def __init__(self, source: str):
        self.source = source
        self.defs: dict[str, SceneNode] = {}
        self.protos: dict[str, tuple[dict, object]] = {}
        self.external: set[str] = set()

    def fail(self, element, message: str):
        raise ScenarioError(f"{message} (line {element.sourceline})", file=self.source)

    def children(self, element) -> dict[str, list]:
        """{containerField: nodes} of an element's node children."""
        by_field: dict[str, list] = {}
        for child in element:
            if not isinstance(child.tag, str) or child.tag in SKIPPED:
                continue
            if child.tag == "ProtoDeclare":
                self.declare(child)
                continue
            if child.tag == "ExternProtoDeclare":
                self.external.add(child.get("name"))
                continue
            node = self.node(child)
            if node is not None:
                by_field.setdefault(child.get("containerField") or CONTAINERS.get(node.type, "children"), []).append(node)
        return by_field

    def node(self, element) -> SceneNode | None:
        use = element.get("USE")
        if use is not None:
            if use not in self.defs:
                self.fail(element, f"USE {use}: no node of that DEF name before it")
            return self.defs[use]
        if element.tag == "ProtoInstance":
            node = self.instance(element)
        else:
            node = SceneNode(element.tag, element.get("DEF"), line=element.sourceline)
            for key, value in element.attrib.items():
                if key not in ("DEF", "USE", "containerField", "class", "id", "style"):
                    node.fields[key] = [value.strip()] if key == "url" and '"' not in value else scalars(value)  # url='town.x3d' is common
            node.fields.update(self.children(element))
            connects = element.find("IS")
            for connect in connects.iter("connect") if connects is not None else ():
                if not connect.get("nodeField") or not connect.get("protoField"):
                    self.fail(connect, "expected a connect with a nodeField and a protoField")
                node.fields[connect.get("nodeField")] = [Bound(connect.get("protoField"))]
        if node.name:
            self.defs[node.name] = node
        return node

    def declare(self, element) -> None:
        name = element.get("name")
        if not name:
            self.fail(element, "expected a ProtoDeclare with a name")
        interface = element.find("ProtoInterface")
        defaults = {}
        for field in (interface.findall("field") if interface is not None else ()):
            if not field.get("name"):
                self.fail(field, f"ProtoDeclare {name}: expected a field with a name")
            defaults[field.get("name")] = scalars(field.get("value")) if field.get("value") is not None else self.children(field).get("children", [])
        body = element.find("ProtoBody")
        if body is None or not len(body):
            self.fail(element, f"ProtoDeclare {name}: expected a ProtoBody with a node")
        self.protos[name] = (defaults, body)

    def instance(self, element) -> SceneNode:
        name = element.get("name")
        if name not in self.protos:
            where = "an ExternProtoDeclare, which is not read" if name in self.external else "no ProtoDeclare of that name before it"
            self.fail(element, f"ProtoInstance {name}: {where}")
        defaults, body = self.protos[name]
        values = dict(defaults)
        for value in element.findall("fieldValue"):  # its own, not those of instances nested in its values
            field = value.get("name")
            if field not in defaults:
                self.fail(value, f"ProtoInstance {name}: no field {field!r} (it has {', '.join(defaults) or 'none'})")
            values[field] = scalars(value.get("value")) if value.get("value") is not None else self.children(value).get("children", [])
        outer, self.defs = self.defs, {}  # a body's DEF names are its own
        nodes = self.children(copy.deepcopy(body))
        self.defs = outer
        root = next(iter(n for group in nodes.values() for n in group), None)
        if root is None:
            self.fail(element, f"ProtoInstance {name}: its ProtoBody has no node")
        bind(root, values)
        root.name = element.get("DEF")
        return root
