"""The AR preview page in X3DOM 1.8.3 (headless Chromium, tests/viewers/ar_probe.mjs): the scene's
origin is drawn on the marker centre, both read from the rendered pixels.

Skipped without node, /usr/bin/chromium and tests/viewers/node_modules (sh tests/viewers/install.sh),
except under CI, where their absence is a failure."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
from pathlib import Path

import cv2
import numpy as np
import pytest

from vrmlgen.atomic import write_files
from vrmlgen.markers.camera import Camera
from vrmlgen.markers.finding import find_markers
from vrmlgen.markers.pipeline import bake_photo
from vrmlgen.world.model import Node, World

from . import markers_synth as S
from .support import ROOT

VIEWERS = ROOT / "tests" / "viewers"
NEEDS = [shutil.which("node"), Path("/usr/bin/chromium").is_file(), (VIEWERS / "node_modules" / "x3dom" / "package.json").is_file(),
         (VIEWERS / "node_modules" / "playwright-core" / "package.json").is_file()]


@pytest.fixture(autouse=True)
def _browser():
    if not all(NEEDS):
        if os.environ.get("CI"):
            pytest.fail("the AR preview test needs node, /usr/bin/chromium and tests/viewers/node_modules")
        pytest.skip("needs node, /usr/bin/chromium and tests/viewers/node_modules (sh tests/viewers/install.sh)")


def origin_world() -> World:
    """A scene that is only a small magenta sphere at its origin."""
    dot = Node("Shape", appearance=Node("Appearance", material=Node("Material", diffuseColor=(0.0, 0.0, 0.0), emissiveColor=(1.0, 0.0, 1.0))),
               geometry=Node("Sphere", radius=0.005))
    return World("origin", [Node("NavigationInfo", type=["EXAMINE"]), Node("TimeSensor", "CLOCK", cycleInterval=1.0, loop=True),
                            Node("Transform", "SCENE", children=[dot])], [], {"generator": "test"}, duration=1.0)


def diagonal_centre(corners: np.ndarray) -> np.ndarray:
    """Where the marker's diagonals cross: its centre's image under any perspective."""
    p, r = corners[0], corners[2] - corners[0]
    q, s = corners[1], corners[3] - corners[1]
    return p + _cross(q - p, s) / _cross(r, s) * r


def _cross(a, b) -> float:
    return float(a[0] * b[1] - a[1] * b[0])


@pytest.mark.parametrize("form", ["camera", "marker"])
def test_scene_origin_is_drawn_on_the_marker_centre(tmp_path, form):
    K = S.camera_matrix(fx=905, fy=915, cx=652.4, cy=351.2)
    dist = np.array([-0.1, 0.03, 0.0, 0.0, 0.0])
    R, t = S.pose(0.55, 30, 60, 20, offset=(0.17, 0.08))  # off the image centre, where a wrong field of view shows
    photo = tmp_path / "photo.png"
    cv2.imwrite(str(photo), S.render([S.marker(2, 0.1, R, t)], K, dist=dist))
    files, _ = bake_photo(origin_world(), photo, Camera((1280, 720), K, dist), 0.1, stem="ar", scale=1.0, form=form)
    write_files({tmp_path / name: content for name, content in files.items()})
    done = subprocess.run(["node", str(VIEWERS / "ar_probe.mjs"), str(tmp_path / "ar.html"), str(tmp_path / "shot"), "--hide", "SCENE"],
                          capture_output=True, text=True, timeout=180, cwd=VIEWERS)
    run = json.loads(done.stdout or "{}")
    assert done.returncode == 0, f"{done.stderr[-2000:]}\n{done.stdout[-2000:]}"
    assert run["errors"] == [] and run["warnings"] == [] and run["aborted"] == [], run
    assert run["canvas"]["width"] == 1280 and abs(run["canvas"]["height"] - 720) <= 1
    scene, backdrop = cv2.imread(run["scene"]), cv2.imread(run["backdrop"])
    magenta = (scene[:, :, 2] > 200) & (scene[:, :, 0] > 200) & (scene[:, :, 1] < 90)
    assert 50 < magenta.sum() < 2000, f"the origin sphere covers {magenta.sum()} pixels"
    ys, xs = np.nonzero(magenta)
    origin = np.array([xs.mean(), ys.mean()])
    found = find_markers(backdrop).markers
    assert [(d, i) for d, i, _ in found] == [("DICT_4X4_50", 2)], "the backdrop shows the photo's marker"
    centre = diagonal_centre(found[0][2])
    assert np.linalg.norm(origin - centre) < 2.0, f"origin drawn at {origin.round(2)}, marker centre at {centre.round(2)}"
