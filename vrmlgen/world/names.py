"""DEF names: a user's name made a valid identifier in both VRML97 and X3D XML, and unique.

The scheme users route to: an agent's or obstacle's Transform is DEF'd with its name made an
identifier (`[A-Za-z_][A-Za-z0-9_]*`, other characters become `_`, a leading digit gets `_`, a
keyword of the grammars a trailing `_`);
its other nodes add a suffix (`A1_POS`, `A1_MAT`, ...). A name that would clash gets `_2`, `_3`...
(so does one of the crowd pages' own, `CROWD_<n>`).
"""

from __future__ import annotations

import re

# words of the VRML97 and ClassicVRML grammars (and X3D's access types): a DEF name that is one of
# them ends a parser's reading of the file
KEYWORDS = frozenset({
    "DEF", "USE", "ROUTE", "TO", "IS", "PROTO", "EXTERNPROTO", "NULL", "TRUE", "FALSE", "field", "eventIn", "eventOut",
    "exposedField", "initializeOnly", "inputOnly", "outputOnly", "inputOutput", "COMPONENT", "EXPORT", "IMPORT", "META",
    "PROFILE", "UNIT", "AS", "Script", "X3D", "head", "Scene",
})
SUFFIXES = ("BODY", "SHAPE", "MAT", "POS", "ROT", "COL", "SENSOR", "PATH", "SCRIPT", "FOLLOW", "VIS")
INSTANCES = re.compile(r"CROWD_[0-9]+(_MAT)?")  # the crowd pages' InstancedShapes and their Materials (`writers.instances`)


def identifier(name: str) -> str:
    """`name` as an identifier of both encodings that is no keyword: a keyword gets a trailing `_`."""
    ident = re.sub(r"[^A-Za-z0-9_]", "_", name)
    ident = ident if re.match(r"[A-Za-z_]", ident) else f"_{ident}"
    return f"{ident}_" if ident in KEYWORDS else ident


class Namer:
    """Hands out unique DEF names; an object's base name reserves its suffixed names too."""

    def __init__(self, reserved=()):
        self.used = set(reserved)

    def base(self, name: str) -> str:
        stem = identifier(name)
        candidate, k = stem, 1
        while candidate in self.used or INSTANCES.fullmatch(candidate) or any(f"{candidate}_{s}" in self.used for s in SUFFIXES):
            k += 1
            candidate = f"{stem}_{k}"
        self.used.add(candidate)
        self.used.update(f"{candidate}_{s}" for s in SUFFIXES)
        return candidate
