"""The numbers of a baked world read back from each written file by a parser of its own (lxml for
.x3d and the .html page, a regular expression for .wrl), and scene points projected through them
onto the photo by hand: the anchor (or the camera rig), the camera Viewpoint, the backdrop quad."""

from __future__ import annotations

import re

import cv2
import numpy as np
from lxml import etree, html

NAMES = ("ANCHOR", "VP_CAMERA", "BACKDROP", "CAMERA_RIG", "ANCHOR_POS", "ANCHOR_ROT")


def _numbers(text: str) -> np.ndarray:
    return np.array(text.replace(",", " ").split(), float)


def x3d_fields(path) -> dict:
    """{DEF: {field: numbers}} of the anchoring nodes in an .x3d file."""
    return {e.get("DEF"): {k.lower(): v for k, v in e.attrib.items() if k != "DEF"}
            for e in etree.parse(str(path)).iter() if e.get("DEF") in NAMES}


def html_fields(path) -> dict:
    """The same from the X3D scene inside the AR page (HTML parsing lowercases the attributes)."""
    return {e.get("def"): {k: v for k, v in e.attrib.items() if k != "def"}
            for e in html.parse(str(path)).iter() if isinstance(e.tag, str) and e.get("def") in NAMES}


_WRL_NODE = re.compile(r"DEF (\w+) \w+ \{\n((?:[ \t]*[A-Za-z]+ [^\n{]*\n)*)")  # its one-line fields, up to the first {
_WRL_NUMBERS = re.compile(r"\s*([A-Za-z]+) \[? *([-+0-9.eE ,]+?) *\]?")  # an SF value, or an MF value on one line


def wrl_fields(path) -> dict:
    """The same from a VRML97 file: a node's numeric fields are among the lines after `DEF NAME Type {`."""
    text = open(path, encoding="utf-8").read()
    out = {}
    for name, body in _WRL_NODE.findall(text):
        if name in NAMES:
            out[name] = {m[1].lower(): m[2] for m in map(_WRL_NUMBERS.fullmatch, body.splitlines()) if m}
    return out


READERS = {".x3d": x3d_fields, ".html": html_fields, ".wrl": wrl_fields}
KEYED = {"camera": {"ANCHOR": ("translation", "rotation")},  # the nodes and fields ANCHOR_POS and ANCHOR_ROT drive
         "marker": {"CAMERA_RIG": ("translation", "rotation"), "VP_CAMERA": ("position", "orientation")}}


def at_key(fields: dict, k: int) -> tuple[dict, float]:
    """The anchoring fields as the video anchor's interpolators set them at their k-th key, and that key."""
    pos, rot = (_numbers(fields[name]["keyvalue"]).reshape(-1, width)[k] for name, width in (("ANCHOR_POS", 3), ("ANCHOR_ROT", 4)))
    keys = {_numbers(fields[name]["key"])[k] for name in ("ANCHOR_POS", "ANCHOR_ROT")}
    assert len(keys) == 1, "one clock, the same keys"
    out = {name: dict(node) for name, node in fields.items()}
    for name, (position, orientation) in KEYED["camera" if "ANCHOR" in fields else "marker"].items():
        out[name][position], out[name][orientation] = (" ".join(map(repr, v.tolist())) for v in (pos, rot))
    return out, keys.pop()


def _rotation(sf: np.ndarray) -> np.ndarray:
    return cv2.Rodrigues(sf[:3] / np.linalg.norm(sf[:3]) * sf[3])[0]


def project(fields: dict, points_scene: np.ndarray, photo_size) -> tuple[np.ndarray, float]:
    """Photo pixels (of the undistorted backdrop) of scene points, and the camera's fieldOfView,
    from the file's numbers only: Transform ANCHOR or Viewpoint VP_CAMERA (either form), then the
    ray onto BACKDROP."""
    f = {name: {k: _numbers(v) for k, v in node.items() if k in ("translation", "rotation", "scale", "position", "orientation", "fieldofview")}
         for name, node in fields.items()}
    vp = f["VP_CAMERA"]
    if "ANCHOR" in f:  # camera-fixed
        a = f["ANCHOR"]
        world = (_rotation(a["rotation"]) @ (a["scale"][0] * points_scene.T)).T + a["translation"]
        rig_R, rig_t, rig_s = np.eye(3), np.zeros(3), 1.0
    else:  # marker-fixed: the backdrop rides in CAMERA_RIG
        world = points_scene
        rig = f["CAMERA_RIG"]
        rig_R, rig_t, rig_s = _rotation(rig["rotation"]), rig["translation"], rig["scale"][0]
    vp_R, vp_t = _rotation(vp["orientation"]), vp["position"]
    view = (vp_R.T @ (world - vp_t).T).T
    assert np.allclose(rig_R, vp_R, atol=1e-4) and np.allclose(rig_t, vp_t, atol=1e-3), "the backdrop rides with the camera"
    centre, size = f["BACKDROP"]["translation"] * rig_s, f["BACKDROP"]["scale"][:2] * rig_s
    hit = view * (centre[2] / view[:, 2:3])
    w, h = photo_size
    u = (hit[:, 0] - (centre[0] - size[0] / 2)) / size[0] * w - 0.5
    v = (1 - (hit[:, 1] - (centre[1] - size[1] / 2)) / size[1]) * h - 0.5
    return np.column_stack([u, v]), float(vp["fieldofview"][0])
