"""The World as a template-ready tree for one encoding: every value already text."""

from __future__ import annotations

from contextlib import contextmanager
from contextvars import ContextVar

import numpy as np

from ..world.model import Node, Script, Use
from . import text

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
    return [_item(n, encoding, memo) for n in nodes]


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
    """A large numeric value's numbers formatted once per distinct value (unreduced worlds share one
    key list across agents; the encodings of one export, every value: `shared_texts`)."""
    encoding = "x3d" if encoding == "x3d" else "vrml"  # ClassicVRML values are VRML97's
    if isinstance(data, np.ndarray) and data.size > 16 and type_ not in ("SFString", "MFString"):
        key = (type_, relative, data.shape, data.tobytes())
        if key not in memo:
            memo[key] = text.numbers_text(type_, data, relative)
        return text.bracketed(type_, memo[key], encoding)
    return text.value_text(type_, data, encoding, relative)
