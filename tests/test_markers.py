"""The marker tool against known truth: synthetic photos rendered by tests/markers_synth.py with
known intrinsics and poses; the baked worlds parsed back (lxml) and projected by hand."""

from __future__ import annotations

import json
import math

import cv2
import numpy as np
import pytest
from lxml import etree

from vrmlgen.errors import MarkerError
from vrmlgen.markers import anchor as anchor_math
from vrmlgen.markers import dictionaries
from vrmlgen.markers.board import Board
from vrmlgen.markers.calibration import MIN_VIEWS, calibrate
from vrmlgen.markers.camera import Camera
from vrmlgen.markers.detection import detect
from vrmlgen.markers.finding import find_markers
from vrmlgen.markers.pose import object_points, solve_poses
from vrmlgen.markers.pipeline import bake_photo
from vrmlgen.world.model import Node, World

from . import markers_synth as S
from .baked_files import project, x3d_fields
from .validators import castle_messages, xsd_errors

K = S.camera_matrix()
CAMERA = Camera((1280, 720), K, np.zeros(5))
SIZE = 0.1

# (distance m, tilt deg, tilt axis deg, roll deg): far and near, tilted to 60 degrees, upside down
POSES = [(0.3, 0, 0, 0), (0.3, 60, 90, 15), (0.6, 45, 30, 180), (1.0, 20, 120, 90), (1.5, 60, 0, 200), (2.2, 0, 0, 0), (2.2, 40, 60, 180)]


def pose_errors(found, R, t):
    return np.linalg.norm(found.translation - t) * 1000, S.rotation_error_deg(found.rotation, R)


@pytest.mark.parametrize("pose", POSES, ids=[f"{d}m-tilt{a}-roll{r}" for d, a, _, r in POSES])
def test_pose_matches_the_rendered_truth(pose):
    d, tilt, axis, roll = pose
    R, t = S.pose(d, tilt, axis, roll, offset=(0.03 * d, -0.02 * d))
    (found,) = detect(S.render([S.marker(7, SIZE, R, t)], K), CAMERA, SIZE)
    assert found.marker_id == 7 and found.dictionary == "DICT_4X4_50"
    dt, dr = pose_errors(found, R, t)
    assert dt <= 5.0 and dr <= 1.0, f"{dt:.3f} mm, {dr:.3f} deg"
    truth, _ = cv2.projectPoints(object_points(SIZE), cv2.Rodrigues(R)[0], t, K, None)
    assert np.abs(found.corners - truth.reshape(4, 2)).max() < 0.1
    assert found.error < 0.1


def test_two_markers_grayscale_blur_and_noise():
    R1, t1 = S.pose(0.8, 30, 0, 0, offset=(-0.15, 0.0))
    R2, t2 = S.pose(1.1, 50, 90, 180, offset=(0.2, 0.05))
    image = S.render([S.marker(3, SIZE, R1, t1), S.marker(11, SIZE, R2, t2)], K, blur=0.8, noise=3.0, gray=True)
    assert image.ndim == 2
    found = {d.marker_id: d for d in detect(image, CAMERA, SIZE)}
    assert sorted(found) == [3, 11]
    for marker_id, R, t in ((3, R1, t1), (11, R2, t2)):
        dt, dr = pose_errors(found[marker_id], R, t)
        assert dt <= 5.0 and dr <= 1.0, (marker_id, dt, dr)


@pytest.mark.parametrize("family", dictionaries.COMMON)
def test_without_a_dictionary_each_common_family_is_found_and_named_never_another(family):
    """Markers of every common family, a few ids each, two to a photo at several poses, blurred and
    noisy: each is found under its own family with its id and pose, and no square is read twice."""
    d = cv2.aruco.getPredefinedDictionary(getattr(cv2.aruco, family))
    ids = np.linspace(0, d.bytesList.shape[0] - 1, 8).astype(int)
    for k, (a, b) in enumerate(zip(ids[::2], ids[1::2])):
        (R1, t1), (R2, t2) = S.pose(0.7, 20 + 8 * k, 30 * k, 90 * k, offset=(-0.15, 0)), S.pose(0.9, 35, 200, 45 * k, offset=(0.18, 0.04))
        image = S.render([S.marker(int(a), SIZE, R1, t1, dictionary=getattr(cv2.aruco, family)),
                          S.marker(int(b), SIZE, R2, t2, dictionary=getattr(cv2.aruco, family))], K, blur=0.6, noise=2.0, seed=k)
        found = detect(image, CAMERA, SIZE)
        assert sorted((f.dictionary, f.marker_id) for f in found) == [(family, int(a)), (family, int(b))]
        assert pose_errors(next(f for f in found if f.marker_id == a), R1, t1)[0] <= 5.0
        assert [f.marker_id for f in detect(image, CAMERA, SIZE, dictionary=family)] == sorted([int(a), int(b)])
        assert all(find_markers(image, other).markers == [] for other in dictionaries.COMMON if other != family)  # pinned: none


def test_lens_distortion_is_removed_before_the_pose():
    dist = np.array([-0.15, 0.06, 0.001, -0.001, 0.0])
    R, t = S.pose(0.5, 35, 45, 30, offset=(0.2, 0.1))  # far from the centre, where distortion is strong
    (found,) = detect(S.render([S.marker(5, SIZE, R, t)], K, dist=dist), Camera((1280, 720), K, dist), SIZE)
    dt, dr = pose_errors(found, R, t)
    assert dt < 1.0 and dr < 0.2, (dt, dr)
    truth, _ = cv2.projectPoints(object_points(SIZE), cv2.Rodrigues(R)[0], t, K, dist)
    assert np.abs(found.corners - truth.reshape(4, 2)).max() < 0.1, "corners are reported in the photo's own pixels"


def test_ambiguous_view_follows_the_previous_frame():
    """IPPE's two solutions of a small, far, nearly frontal marker fit about equally: the one nearer
    the previous frame's rotation is taken, whichever that is."""
    R, t = S.pose(2.2, 4, 30, 0)
    truth, _ = cv2.projectPoints(object_points(SIZE), cv2.Rodrigues(R)[0], t, K, None)
    corners = truth.reshape(4, 2) + np.random.default_rng(3).normal(0, 0.05, (4, 2))
    _, rvecs, _, errors = cv2.solvePnPGeneric(object_points(SIZE), corners, K, None, flags=cv2.SOLVEPNP_IPPE_SQUARE)
    assert len(rvecs) == 2 and max(errors.ravel()) < 2 * max(min(errors.ravel()), 0.05), "the view must be ambiguous"
    solutions = [cv2.Rodrigues(r)[0] for r in rvecs]
    for pose, previous, other in zip(solve_poses([corners, corners], CAMERA, SIZE, solutions), solutions, solutions[::-1]):  # one batch
        assert S.rotation_error_deg(pose.rotation, previous) < S.rotation_error_deg(pose.rotation, other) / 3, "refined near the previous one"
    assert S.rotation_error_deg(solutions[0], solutions[1]) > 2, "the two solutions differ"


# ------------------------------------------------------------------------------------------------
# the anchor and the baked world, projected by hand from the .x3d numbers (tests/baked_files.py)


def tiny_world(ground=None):
    scene = Node("Transform", "SCENE", children=[Node("Shape", geometry=Node("Sphere", radius=0.01))])
    nodes = [Node("NavigationInfo", type=["EXAMINE"]), Node("Viewpoint", "VP_OVERVIEW", position=(0.0, 1.0, 3.0)),
             Node("TimeSensor", "CLOCK", cycleInterval=1.0, loop=True), scene]
    if ground:
        nodes.insert(2, Node("Transform", "GROUND", children=[Node("Shape", geometry=Node("Box", size=(ground, 0.01, ground)))]))
    return World("tiny", nodes, [], {"generator": "test"}, duration=1.0)


CASES = {  # name: (camera matrix, distortion, image size)
    "off-centre-fx-fy-distortion": (S.camera_matrix(fx=905, fy=925, cx=671.7, cy=338.2), np.array([-0.12, 0.04, 0.001, -0.002, 0.0]), (1280, 720)),
    "portrait": (S.camera_matrix(fx=1010, fy=1002, cx=352.0, cy=641.5), np.zeros(5), (720, 1280)),
}


@pytest.fixture(scope="module")
def baked(tmp_path_factory):
    """Each case photographed and baked in both forms (scale 0.05)."""
    out = {}
    root = tmp_path_factory.mktemp("baked")
    for name, (Km, dist, size) in CASES.items():
        R, t = S.pose(0.5, 40, 70, 160, offset=(0.04, -0.03))
        photo = root / f"{name}.png"
        cv2.imwrite(str(photo), S.render([S.marker(2, SIZE, R, t)], Km, size=size, dist=dist))
        camera = Camera(size, Km, dist)
        for form in ("camera", "marker"):
            files, _ = bake_photo(tiny_world(ground=2.0), photo, camera, SIZE, stem=f"{name}-{form}", scale=0.05, form=form)
            for file_name, content in files.items():
                (root / file_name).write_bytes(content if isinstance(content, bytes) else content.encode())
            out[name, form] = (root / f"{name}-{form}", R, t, camera)
    return out


@pytest.mark.parametrize("form", ["camera", "marker"])
@pytest.mark.parametrize("case", list(CASES))
def test_baked_projection_matches_opencv(baked, case, form):
    stem, R, t, camera = baked[case, form]
    rng = np.random.default_rng(1)
    scene = np.vstack([[0, 0, 0], rng.uniform([-1, 0, -1], [1, 0.6, 1], (20, 3))])  # scene metres, around the ground
    marker_points = (anchor_math.M @ (0.05 * scene.T)).T
    want, _ = cv2.projectPoints(marker_points, cv2.Rodrigues(R)[0], t, camera.matrix, None)
    got, fov = project(x3d_fields(stem.with_suffix(".x3d")), scene, camera.image_size)
    assert np.abs(got - want.reshape(-1, 2)).max() < 0.5
    w, h = camera.image_size
    assert fov == pytest.approx(2 * math.atan(h / (2 * camera.fy)) if w >= h else 2 * math.atan(w / (2 * camera.fx)), abs=1e-5)


@pytest.mark.parametrize("case", list(CASES))
def test_backdrop_is_the_undistorted_photo(baked, case):
    stem, R, t, camera = baked[case, "camera"]
    backdrop = cv2.imread(str(stem) + ".backdrop.png")
    assert backdrop.shape[1::-1] == camera.image_size
    pinhole = Camera(camera.image_size, camera.matrix, np.zeros(5))
    (found,) = detect(backdrop, pinhole, SIZE)
    truth, _ = cv2.projectPoints(object_points(SIZE), cv2.Rodrigues(R)[0], t, camera.matrix, None)
    assert np.abs(found.corners - truth.reshape(4, 2)).max() < 0.5


@pytest.mark.parametrize("form", ["camera", "marker"])
def test_baked_files_pass_the_schema_and_castle(baked, form):
    stem, *_ = baked["off-centre-fx-fy-distortion", form]
    assert xsd_errors(stem.with_suffix(".x3d")) == []
    for ending in (".x3d", ".wrl"):
        assert castle_messages(stem.with_suffix(ending)) == (0, "")


def test_camera_fixed_world_keeps_its_parts(baked):
    stem, *_ = baked["off-centre-fx-fy-distortion", "camera"]
    doc = etree.parse(str(stem.with_suffix(".x3d")))
    scene = doc.find("Scene")
    first_vp = next(scene.iter("Viewpoint"))
    assert first_vp.get("DEF") == "VP_CAMERA" and first_vp.get("orientation") == "0 0 1 0" and first_vp.get("position") == "0 0 0"
    anchor = scene.find("Transform[@DEF='ANCHOR']")
    assert [c.get("DEF") for c in anchor] == ["VP_OVERVIEW", "GROUND", "SCENE"]
    texture = scene.find("Transform[@DEF='BACKDROP']/Shape/Appearance/ImageTexture")
    assert texture.get("url") == f'"{stem.name}.backdrop.png"' and scene.find("Transform[@DEF='BACKDROP']/Shape/Appearance/Material") is None
    assert scene.find("TimeSensor[@DEF='CLOCK']") is not None


def test_default_scale_fits_the_ground_on_the_marker(tmp_path):
    R, t = S.pose(0.6, 20, 0, 0)
    photo = tmp_path / "p.png"
    cv2.imwrite(str(photo), S.render([S.marker(1, SIZE, R, t)], K))
    files, report = bake_photo(tiny_world(ground=20.0), photo, CAMERA, SIZE, stem="s")
    anchor = json.loads(files["s.anchor.json"])["marker"]["anchor"]
    assert anchor["scale"] == pytest.approx(SIZE / 20.0)
    assert "scale 0.005" in report[0]


def test_calibration_recovers_the_intrinsics(tmp_path):
    board = Board()
    grid, width = S.charuco_grid(board)
    truth = S.camera_matrix(fx=1105.0, fy=1098.0, cx=631.0, cy=372.0)
    places = ((-0.1, -0.06), (0.1, -0.06), (-0.1, 0.06), (0.1, 0.06), (0, 0), (0, -0.07), (0, 0.07), (-0.12, 0), (0.12, 0))
    views = [(axis, 15 * (k % 3 - 1) + 180 * (k % 2), offset) for k, (axis, offset) in enumerate((a, o) for o in places for a in (30, 210))]
    paths = []
    for k, (axis, roll, offset) in enumerate(views):  # the board all over the image, tilted 40 degrees each way
        R, t = S.pose(0.42, 40, axis, roll, offset=offset)
        paths.append(tmp_path / f"view{k}.png")
        cv2.imwrite(str(paths[-1]), S.render([(grid, width, R, t)], truth, seed=k))
    blank = tmp_path / "blank.png"
    cv2.imwrite(str(blank), S.background((1280, 720)))
    result = calibrate([*paths, blank], board)
    c = result.camera
    assert abs(c.fx - 1105) < 0.5 and abs(c.fy - 1098) < 0.5 and abs(c.cx - 631) < 0.5 and abs(c.cy - 372) < 0.5, result.report()
    assert c.rms < 0.1 and len(result.views) == len(views) and [p for p, _ in result.rejected] == [blank]
    assert all(err < 0.2 for _, _, err in result.views)
    with pytest.raises(MarkerError, match=f"at least {MIN_VIEWS} views"):
        calibrate([*paths[:MIN_VIEWS - 1], blank], board)
