"""Escaping user text for each context it lands in, and field values as text per encoding."""

from __future__ import annotations

import html
import math
import re

import numpy as np

from . import numbers

_CONTROL = re.compile(r"[\x00-\x08\x0b\x0c\x0e-\x1f\x7f]")

# decimals per field type: 0.1 mm positions, 6-digit keys and times, 5-digit angles
DECIMALS = {"SFVec3f": 4, "MFVec3f": 4, "SFVec2f": 4, "SFColor": 4, "MFColor": 4, "SFRotation": 5, "MFRotation": 5,
            "SFFloat": 6, "MFFloat": 6, "SFTime": 6, "SFInt32": 0, "MFInt32": 0}
# a value of relative precision (every SF value, and an MF value marked so: a marker anchor's keys)
# keeps this many significant digits of its largest number, however small (an anchor's scale of
# 0.000625, its translations of centimetres): fixed decimals would round it by whole percents
SIGNIFICANT = 6
MOST_DECIMALS = 12  # smaller than 1e-12 is 0 (float noise, below what a 32-bit viewer holds anyway)


def vrml_string(text: str) -> str:
    """A VRML97 SFString literal: quotes and backslashes escaped."""
    return '"' + _CONTROL.sub(" ", text).replace("\\", "\\\\").replace('"', '\\"') + '"'


def xml_attribute(text: str) -> str:
    """Text for a single-quoted XML attribute (newlines kept as character references)."""
    return html.escape(_CONTROL.sub(" ", text), quote=True).replace("\n", "&#10;").replace("\r", "&#13;")


def cdata(text: str) -> str:
    """A CDATA section that survives `]]>` inside the text."""
    return "<![CDATA[" + text.replace("]]>", "]]]]><![CDATA[>") + "]]>"


def html_text(text: str) -> str:
    return html.escape(_CONTROL.sub(" ", text), quote=True)


def script_text(text: str) -> str:
    """Text inside an HTML <script>: no `</script` can end it early."""
    return re.sub(r"</(script)", r"<\\/\1", text, flags=re.IGNORECASE)


def value_text(type_: str, data, encoding: str, relative: bool = False) -> str:
    """A field value in `encoding` ("vrml" or "x3d"); MF values are bracketed in VRML. `relative`:
    an MF value keeps SIGNIFICANT digits as an SF value does."""
    if type_ == "SFBool":
        return ("TRUE" if data else "FALSE") if encoding == "vrml" else ("true" if data else "false")
    if type_ in ("SFString", "MFString"):
        items = [data] if type_ == "SFString" else list(data)
        if encoding == "vrml":
            text = " ".join(vrml_string(s) for s in items)
            return text if type_ == "SFString" else f"[ {text} ]"
        if type_ == "SFString":
            return xml_attribute(data)
        return xml_attribute(" ".join('"' + s.replace("\\", "\\\\").replace('"', '\\"') + '"' for s in items))
    return bracketed(type_, numbers_text(type_, data, relative), encoding)


def numbers_text(type_: str, data, relative: bool = False) -> str:
    """A numeric field value's numbers, as every encoding writes them (`relative`: see `value_text`)."""
    return numbers_texts([(type_, data, relative)])[0]


def numbers_texts(values) -> list[str]:
    """`numbers_text` of each (type, data, relative) of `values`, those of one layout (decimals,
    row width and separator) formatted together."""
    texts, layouts = [""] * len(values), {}
    for k, (type_, data, relative) in enumerate(values):
        data = np.asarray(data, float)
        decimals = _decimals(type_, data, relative or type_.startswith("SF"))
        if type_ == "MFRotation" and len(data) and (data[:, :3] == data[0, :3]).all():
            axis = numbers.join(data[0, :3], decimals, " ", " ")  # turns about one axis: format only the angles
            texts[k] = f"{axis} " + numbers.join(data[:, 3], decimals, " ", f", {axis} ")
        else:
            row_sep = ", " if type_ in ("MFVec3f", "MFColor", "MFRotation") else " "
            layouts.setdefault((decimals, numbers.row_width(data), row_sep), []).append((k, data))
    for (decimals, _, row_sep), members in layouts.items():
        for (k, _), formatted in zip(members, numbers.join_all([data for _, data in members], decimals, " ", row_sep)):
            texts[k] = formatted
    return texts


def bracketed(type_: str, text: str, encoding: str) -> str:
    """A numeric value's text as `encoding` writes it: an MF value bracketed in VRML."""
    return f"[ {text} ]" if encoding == "vrml" and type_.startswith("MF") else text


def _decimals(type_: str, data: np.ndarray, relative: bool) -> int:
    """The type's decimals; for a value of relative precision, more where its numbers are small
    (SIGNIFICANT digits of the largest)."""
    decimals = DECIMALS[type_]
    top = float(np.abs(data).max()) if relative and decimals and data.size else 0.0
    if top > 0:
        decimals = min(MOST_DECIMALS, max(decimals, SIGNIFICANT - 1 - math.floor(math.log10(top))))
    return decimals
