"""VRML97 and X3D ClassicVRML read into scene nodes: nodes and fields, DEF/USE, comments, strings,
ROUTEs (skipped), Script interfaces, and PROTOs defined in the file expanded at each instance.

Values are read without a table of field types: after a field name come numbers, strings,
TRUE/FALSE (up to the next field name), a node (a name followed by `{`, DEF, USE or NULL), or a
bracketed list of either.
"""

from __future__ import annotations

import bisect
import copy
import re
from dataclasses import dataclass

from ..errors import ScenarioError
from .nodes import Bound, SceneNode, bind

# A run of numbers (what most of a world is) is one token, split in one call; identifiers never
# start with a digit, a sign or a dot.
NUMBERS = r'(?:[+\-.\d][^\s,{}\[\]"#]*(?:[\s,]+(?=[+\-.\d]))?)+'
TOKEN = re.compile(rf'#[^\n\r]*|"(?:[^"\\]|\\.)*"|[{{}}\[\]]|{NUMBERS}|[^\s,{{}}\[\]"#]+', re.S)
INTERFACE = {"field", "exposedField", "eventIn", "eventOut", "initializeOnly", "inputOutput", "inputOnly", "outputOnly"}
EVENTS = {"eventIn", "eventOut", "inputOnly", "outputOnly"}
HEADER_WORDS = {"PROFILE": 1, "COMPONENT": 1, "META": 2, "UNIT": 3, "EXPORT": 3, "IMPORT": 3}


@dataclass
class Proto:
    name: str
    defaults: dict[str, list]
    body: list[SceneNode]


def parse(text: str, source: str) -> list[SceneNode]:
    """The top-level nodes of a VRML97 / ClassicVRML file's text; a ScenarioError names the line."""
    if text.lstrip("\ufeff").startswith("#VRML V1.0"):
        raise ScenarioError("VRML 1.0 is not read (line 1): expected VRML97 (#VRML V2.0) or X3D; export the model again in one of those", file=source)
    tokens = [m for m in TOKEN.finditer(text) if not m.group().startswith("#")]
    return _Parser(text, tokens, source).statements(end=None)


class _Parser:
    def __init__(self, text, tokens, source):
        self.text, self.tokens, self.source, self.at = text, tokens, source, 0
        self.newlines = [m.start() for m in re.finditer("\n", text)]
        self.defs: dict[str, SceneNode] = {}
        self.protos: dict[str, Proto] = {}
        self.external: dict[str, str] = {}

    def line(self, k: int | None = None) -> int:
        k = min(self.at if k is None else k, len(self.tokens) - 1)
        return bisect.bisect(self.newlines, self.tokens[k].start()) + 1 if self.tokens else 1

    def fail(self, message: str):
        raise ScenarioError(f"{message} (line {self.line()})", file=self.source)

    def peek(self, ahead: int = 0) -> str | None:
        k = self.at + ahead
        return self.tokens[k].group() if k < len(self.tokens) else None

    def take(self) -> str:
        token = self.peek()
        if token is None:
            self.fail("unexpected end of file")
        self.at += 1
        return token

    def expect(self, token: str) -> None:
        if self.take() != token:
            self.at -= 1
            self.fail(f"expected '{token}', got '{self.peek()}'")

    def statements(self, end: str | None) -> list[SceneNode]:
        nodes = []
        while self.peek() != end:
            if self.peek() is None:
                self.fail(f"expected '{end}' before the end of the file")
            node = self.statement()
            if node is not None:
                nodes.append(node)
        return nodes

    def statement(self) -> SceneNode | None:
        token = self.peek()
        if token in HEADER_WORDS:
            self.at += 1 + HEADER_WORDS[token]
            return None
        if token == "ROUTE":
            self.at += 4
            return None
        if token == "PROTO":
            self.proto()
            return None
        if token == "EXTERNPROTO":
            self.externproto()
            return None
        return self.node_value()

    def node_value(self) -> SceneNode | None:
        token = self.take()
        if token == "NULL":
            return None
        if token == "USE":
            name = self.take()
            if name not in self.defs:
                self.at -= 1
                self.fail(f"USE {name}: no node of that DEF name before it")
            return self.defs[name]
        name = None
        if token == "DEF":
            name, token = self.take(), self.take()
        node = self.node_body(token, name)
        if name:
            self.defs[name] = node
        return node

    def node_body(self, type_name: str, name: str | None) -> SceneNode:
        if self.peek() != "{":
            self.fail(f"expected a node, got '{type_name}'")
        self.at += 1
        if type_name in self.external:
            self.fail(f"PROTO {type_name} is an EXTERNPROTO (defined in {self.external[type_name]}), which is not read: "
                      "define it in this file or replace its instances")
        node = SceneNode(type_name, name, line=self.line(self.at - 2))
        while self.peek() != "}":
            token = self.take()
            if token in ("ROUTE", "PROTO", "EXTERNPROTO"):
                self.at -= 1
                self.statement()
            elif token in INTERFACE:  # a Script's or a PROTO body's own field
                self.take()
                field = self.take()
                if token not in EVENTS:
                    node.fields[field] = self.value()
            else:
                node.fields[token] = self.value()
        self.at += 1
        if type_name in self.protos:
            return self.expand(self.protos[type_name], node)
        return node

    def value(self) -> list:
        token = self.peek()
        if token == "IS":
            self.at += 1
            return [Bound(self.take())]
        if token == "[":
            self.at += 1
            items = []
            while self.peek() != "]":
                if self.peek() is None:
                    self.fail("expected ']' before the end of the file")
                items += self.single()
            self.at += 1
            return items
        return self.single(run=True)

    def single(self, run: bool = False) -> list:
        """One node, or scalar tokens: inside brackets one at a time, after a field name all up to the next name."""
        token = self.peek()
        if token in ("DEF", "USE", "NULL") or self.peek(1) == "{":
            node = self.node_value()
            return [] if node is None else [node]
        if token in ("ROUTE", "PROTO", "EXTERNPROTO"):
            self.statement()
            return []
        values = []
        while True:
            token = self.peek()
            if token is None:
                break
            if token[0] in "+-.0123456789":
                values += token.replace(",", " ").split()
            elif token[0] == '"':
                values.append(_unquote(token))
            elif token in ("TRUE", "FALSE"):
                values.append(token)
            else:
                break
            self.at += 1
            if not run:
                break
        if not values and not run:
            self.fail(f"unexpected '{token}'")
        return values

    def proto(self) -> None:
        self.expect("PROTO")
        name = self.take()
        self.expect("[")
        defaults = {}
        while self.peek() != "]":
            kind = self.take()
            if kind not in INTERFACE:
                self.at -= 1
                self.fail(f"PROTO {name}: expected a field declaration, got '{kind}'")
            self.take()
            field = self.take()
            defaults[field] = [] if kind in EVENTS else self.value()
        self.at += 1
        self.expect("{")
        outer = self.defs
        self.defs = {}  # a PROTO body's DEF names are its own
        body = self.statements(end="}")
        self.defs = outer
        self.at += 1
        if not body:
            self.fail(f"PROTO {name}: its body has no node")
        self.protos[name] = Proto(name, defaults, body)

    def externproto(self) -> None:
        self.expect("EXTERNPROTO")
        name = self.take()
        self.expect("[")
        while self.take() != "]":
            pass
        urls = self.value()
        self.external[name] = " ".join(map(str, urls)) or "another file"

    def expand(self, proto: Proto, instance: SceneNode) -> SceneNode:
        """The PROTO's first body node, copied, with every IS field set from the instance (or its default)."""
        unknown = set(instance.fields) - set(proto.defaults)
        if unknown:
            self.fail(f"PROTO {proto.name}: no field {sorted(unknown)[0]!r} (it has {', '.join(proto.defaults) or 'none'})")
        values = {**proto.defaults, **instance.fields}
        root = copy.deepcopy(proto.body[0])
        bind(root, values)
        root.name = instance.name
        return root


def scalars(text: str) -> list[str]:
    """The values of a text of numbers, strings and words (an X3D attribute): runs split, strings unquoted."""
    values = []
    for match in TOKEN.finditer(text):
        token = match.group()
        if token[0] in "+-.0123456789":
            values += token.replace(",", " ").split()
        else:
            values.append(_unquote(token) if token[0] == '"' else token)
    return values


def _unquote(token: str) -> str:
    return re.sub(r"\\(.)", r"\1", token[1:-1])
