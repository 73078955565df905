"""A crowd's bodies in the X_ITE page as X_ITE's InstancedShape: the bodies of one geometry and
colour in one node and one draw call, placed by the page's player from its tracks (`tracks.py`).

A body is instanced when its Transform holds just its Shape and the tracks move it (not the
followed one, whose keys also move the follow view, nor a body that turns or leaves the world).
Each geometry has one InstancedShape (`CROWD_<n>`, its Material `CROWD_<n>_MAT`) per colour its
bodies take; each frame, the player gives each the positions of the bodies of its colour.
"""

from __future__ import annotations

from ..world.model import Node, Use

COMPONENT = ("X_ITE", 1)  # the X_ITE component that has InstancedShape


def instance(nodes: list, routes: list, motion: dict) -> tuple[list, dict | None]:
    """The nodes with the instanced bodies' Transforms replaced by InstancedShapes (at the end of
    SCENE), and what the page's player needs to place them (None if no body is instanced). A body
    that a route reaches (a live colour's Script) stays as it is."""
    moved = {t[0] for t in motion["linear"] if t[1] == "translation"}
    other = {t[0] for t in motion["linear"] if t[1] != "translation"} | {r.to_node for r in routes}
    coloured = {t[0] for t in motion["step"]}
    scene = next(n for n in nodes if isinstance(n, Node) and n.DEF == "SCENE")
    bodies: dict[int, list] = {}  # id(geometry) -> [(agent DEF, Material, geometry node)]
    kept = []
    for child in scene.fields["children"]:
        shape = _body(child, moved - other)
        if shape is None or shape.fields["appearance"].fields["material"].DEF in other:
            kept.append(child)
            continue
        geometry = shape.fields["geometry"]
        geometry = geometry.node if isinstance(geometry, Use) else geometry
        bodies.setdefault(id(geometry), []).append((child.DEF, shape.fields["appearance"].fields["material"], geometry))
    if not bodies:
        return nodes, None
    palette = [tuple(c) for c in motion["palette"]]
    groups, shapes, start, materials = [], [], [], {}
    for k, members in enumerate(bodies.values()):
        colours = sorted({_colour(m) for _, m, _ in members} | (set(palette) if any(m.DEF in coloured for _, m, _ in members) else set()))
        for c, colour in enumerate(colours):
            material = members[0][1]
            name = f"CROWD_{len(groups)}"
            shapes.append(Node("InstancedShape", name, appearance=Node("Appearance", material=Node(
                "Material", f"{name}_MAT", **{field: value.data for field, value in material.fields.items()} | {"diffuseColor": colour})),
                geometry=Use(members[0][2])))
            groups.append([name, k, list(colour)])
        first = len(groups) - len(colours)
        start.append([first + colours.index(_colour(m)) for _, m, _ in members])
        materials |= {m.DEF: d for d, m, _ in members if m.DEF in coloured}
    copy = Node("Transform", "SCENE")
    copy.fields = {**scene.fields, "children": kept + shapes}
    seen: set = set()
    return [_in_order(copy if n is scene else n, seen) for n in nodes], {
        "bodies": [[d for d, _, _ in members] for members in bodies.values()], "groups": groups, "start": start,
        "materials": materials}


def _body(node, moved: set) -> Node | None:
    """The Shape of an agent's Transform that holds nothing else and that only the tracks move."""
    if not (isinstance(node, Node) and node.type == "Transform" and node.DEF in moved and set(node.fields) == {"translation", "children"}):
        return None
    children = node.fields["children"]
    shape = children[0].node if len(children) == 1 and isinstance(children[0], Use) else (children[0] if len(children) == 1 else None)
    return shape if isinstance(shape, Node) and shape.type == "Shape" else None


def _colour(material: Node) -> tuple:
    return tuple(round(float(v), 6) for v in material.fields["diffuseColor"].data)


def _in_order(node, seen: set):
    """`node` with each shared node written in full where it first comes and USE'd after (the
    bodies taken out may have held the first of a geometry or Shape that others USE)."""
    if isinstance(node, Use):
        return node if id(node.node) in seen else _in_order(node.node, seen)
    if not isinstance(node, Node):
        return node
    if node.DEF and id(node) in seen:
        return Use(node)
    seen.add(id(node))
    fields, changed = {}, False
    for name, value in node.fields.items():
        new = [_in_order(v, seen) for v in value] if isinstance(value, list) else _in_order(value, seen)
        changed |= any(a is not b for a, b in zip(value, new)) if isinstance(value, list) else new is not value
        fields[name] = new
    if not changed:
        return node
    copy = Node(node.type, node.DEF)
    copy.fields = fields
    return copy
