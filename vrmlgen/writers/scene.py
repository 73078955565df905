"""The World as a template-ready tree for one encoding: every value already text."""

from __future__ import annotations

from contextlib import contextmanager
from contextvars import ContextVar

import numpy as np

from ..world.model import Node, Script, Use, descendants
from . import text

TEXT_TYPES = ("SFBool", "SFString", "MFString")  # the field types whose values are no numbers
VRML_ACCESS = {"initializeOnly": "field", "inputOnly": "eventIn", "outputOnly": "eventOut", "inputOutput": "exposedField"}


_SHARED = ContextVar("shared_texts", default=None)  # the memo of `shared_texts`, while one is open


@contextmanager
def shared_texts():
    """Within it, every `prepare` formats a large value once: the encodings of one export share its numbers."""
    token = _SHARED.set({})
    try:
        yield
    finally:
        _SHARED.reset(token)


def prepare(nodes, encoding: str) -> list[dict]:
    """Nodes as dicts: type, DEF, `attrs` [(field, text)], `children` [(field, [dicts])], `script`;
    a Use as its node's type and `USE` name.

    encoding: "vrml" (VRML97), "x3dv" (X3D ClassicVRML: VRML syntax, X3D words) or "x3d" (XML)."""
    memo = _SHARED.get()
    memo = {} if memo is None else memo
    _format_numbers(nodes, memo)
    return [_item(n, encoding, memo) for n in nodes]


def _format_numbers(nodes, memo) -> None:
    """Every numeric value of `nodes` (and below) that `memo` lacks formatted into it, together
    (`text.numbers_texts`): one numpy pass per layout, not one per value."""
    missing = {}
    for node in descendants(nodes):
        if isinstance(node, Node):
            values = ((v.type, v.data, v.relative) for v in node.fields.values() if not isinstance(v, (Node, Use, list)))
        elif isinstance(node, Script):
            values = ((f.type, f.value, False) for f in node.interface if f.value is not None)
        else:
            continue
        for type_, data, relative in values:
            if type_ not in TEXT_TYPES:
                key, array = _numeric(type_, data, relative)
                if key not in memo:
                    missing[key] = (type_, array, relative)
    memo.update(zip(missing, text.numbers_texts(list(missing.values()))))


def _item(node, encoding, memo) -> dict:
    if isinstance(node, Use):
        return {"type": node.node.type, "USE": node.node.DEF}
    if isinstance(node, Script):
        body = ("javascript:" if encoding == "vrml" else "ecmascript:") + "\n" + node.source
        fields = [{"access": VRML_ACCESS[f.access] if encoding == "vrml" else f.access, "type": f.type, "name": f.name,
                   "value": None if f.value is None else _text(f.type, f.value, encoding, memo)} for f in node.interface]
        source = text.cdata(body) if encoding == "x3d" else text.vrml_string(body)
        return {"type": "Script", "DEF": node.DEF, "attrs": [], "children": [], "script": {"fields": fields, "source": source}}
    attrs, children = [], []
    for name, value in node.fields.items():
        if isinstance(value, (Node, Use)):
            children.append((name, [_item(value, encoding, memo)]))
        elif isinstance(value, list):
            children.append((name, [_item(v, encoding, memo) for v in value]))
        else:
            attrs.append((name, _text(value.type, value.data, encoding, memo, value.relative)))
    return {"type": node.type, "DEF": node.DEF, "attrs": attrs, "children": children, "script": None}


def _text(type_, data, encoding, memo, relative=False) -> str:
    """A value as text: a numeric one from `memo`, where each distinct value is formatted once
    (agents share colours, sizes and, in unreduced worlds, key lists; the encodings of one export,
    every value: `shared_texts`)."""
    encoding = "x3d" if encoding == "x3d" else "vrml"  # ClassicVRML values are VRML97's
    if type_ in TEXT_TYPES:
        return text.value_text(type_, data, encoding, relative)
    return text.bracketed(type_, memo[_numeric(type_, data, relative)[0]], encoding)


def _numeric(type_, data, relative) -> tuple:
    """A numeric value's key in the memo, and its numbers as an array."""
    array = np.asarray(data, float)
    return (type_, relative, array.shape, array.tobytes()), array
