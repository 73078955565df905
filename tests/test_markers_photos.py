"""The marker tool on real photos (OpenCV's ArUco tutorial photos, tests/data/markers/README.md),
with OpenCV's own `ArucoDetector` and file readers as the peer: the photo's family kept and a
pictogram ignored, a custom dictionary and OpenCV's camera files read, corners at the image's
edge, the scenario's marker family matched, and every written world reprojecting the marker."""

from __future__ import annotations

import json
import re
import shutil
from pathlib import Path

import cv2
import numpy as np
import pytest

from vrmlgen.markers.camera import Camera, load_camera
from vrmlgen.markers.detection import MOVED_PX, _trusted, survey
from vrmlgen.markers.pose import object_points, solve_poses

from . import markers_synth as S
from .baked_files import READERS, project
from .support import EXAMPLES, run_cli
from .test_markers_cli import assert_refused, files_in

DATA = Path(__file__).parent / "data" / "markers"
SINGLE = DATA / "singlemarkersoriginal.jpg"  # six DICT_6X6_250 markers, and a "fragile" pictogram that reads as DICT_4X4_50 id 17
BOARD = DATA / "gboriginal.jpg"  # a board of the 35 markers of tutorial_dict.yml
CHARUCO = DATA / "choriginal.jpg"  # a ChArUco board: DICT_6X6_250 ids 0-16, 20-30 px each
CAMERA = DATA / "tutorial_camera_charuco.yml"  # OpenCV's YAML, calibrated on these tutorial views
DICTIONARY = DATA / "tutorial_dict.yml"
SIZE = 0.04


def opencv_markers(image, dictionary) -> dict:
    """{id: corners (4, 2)} by OpenCV's ArucoDetector with its default parameters (the peer)."""
    corners, ids, _ = cv2.aruco.ArucoDetector(dictionary).detectMarkers(image)
    return {int(i): c.reshape(4, 2) for i, c in zip(np.ravel(ids) if ids is not None else [], corners)}


def predefined(name):
    return cv2.aruco.getPredefinedDictionary(getattr(cv2.aruco, name))


def opencv_dictionary(path):
    """The custom dictionary as OpenCV's own `Dictionary.readDictionary` reads it."""
    storage = cv2.FileStorage(str(path), cv2.FileStorage_READ)
    dictionary = cv2.aruco.Dictionary()
    assert dictionary.readDictionary(storage.root())
    return dictionary


def assert_matches_opencv(detections, peer, shape, tolerance):
    """The same ids as OpenCV's, every corner inside the image and within `tolerance` px of OpenCV's."""
    h, w = shape[:2]
    assert sorted(d.marker_id for d in detections) == sorted(peer)
    for d in detections:
        assert ((d.corners >= -0.5) & (d.corners <= (w - 0.5, h - 0.5))).all(), (d.name, d.corners)
        assert np.abs(d.corners - peer[d.marker_id]).max() < tolerance, (d.name, d.corners, peer[d.marker_id])


# ------------------------------------------------------------------------------------------------
# the family the photo's markers share; a pictogram is no marker


def test_without_a_dictionary_the_shared_family_is_kept_and_the_pictogram_ignored():
    image = cv2.imread(str(SINGLE))
    assert list(opencv_markers(image, predefined("DICT_4X4_50"))) == [17], "OpenCV reads the pictogram as a 4x4 code"
    seen = survey(image, load_camera(CAMERA), SIZE)
    assert {d.dictionary for d in seen.detections} == {"DICT_6X6_250"}
    assert_matches_opencv(seen.detections, opencv_markers(image, predefined("DICT_6X6_250")), image.shape, 1.5)
    (ignored,) = [n for n in seen.notes if n.startswith("ignored")]
    assert "DICT_4X4_50 id 17" in ignored and "DICT_6X6_250" in ignored and "--dictionary" in ignored
    named = survey(image, load_camera(CAMERA), SIZE, "4x4_50")
    assert [d.name for d in named.detections] == ["DICT_4X4_50 id 17"] and not any(n.startswith("ignored") for n in named.notes)


def test_detect_reports_the_ignored_code_and_every_pose(tmp_path):
    done = run_cli("marker", "detect", SINGLE, "--camera", CAMERA, "--size", SIZE)
    assert done.returncode == 0, done.stderr
    lines = done.stdout.splitlines()
    assert len(lines) == 6 and all(": DICT_6X6_250 id " in line for line in lines), done.stdout
    assert re.search(r"vrmlgen: warning: .*ignored DICT_4X4_50 id 17: .*--dictionary", done.stderr), done.stderr
    as_json = json.loads(run_cli("marker", "detect", SINGLE, "--camera", CAMERA, "--size", SIZE, "--json").stdout)
    (frame,) = as_json["frames"]
    assert len(frame["markers"]) == 6 and any("DICT_4X4_50 id 17" in n for n in frame["notes"])


VIEWS = [DATA / name for name in ("img_00.jpg", "choriginal.jpg", "img_02.jpg", "img_03.jpg")]  # the tutorial's ChArUco views


def board_reference(image, camera) -> dict:
    """{id: corners (4, 2)} of the board's markers where its pose puts them: the pose from the
    chessboard corners (OpenCV's CharucoDetector and solvePnP), which no marker corner enters."""
    board = cv2.aruco.CharucoBoard((5, 7), 0.04, 0.02, predefined("DICT_6X6_250"))
    corners, ids, _, _ = cv2.aruco.CharucoDetector(board).detectBoard(cv2.cvtColor(image, cv2.COLOR_BGR2GRAY))
    objects, points = board.matchImagePoints(corners, ids)
    _, rvec, tvec = cv2.solvePnP(objects, points, camera.matrix, camera.dist)
    return {int(i): cv2.projectPoints(np.asarray(square), rvec, tvec, camera.matrix, camera.dist)[0].reshape(4, 2)
            for i, square in zip(board.getIds().ravel(), board.getObjPoints())}


def median_error(found: dict, reference: dict) -> float:
    return float(np.median([np.linalg.norm(found[k] - reference[k], axis=1) for k in found]))


@pytest.mark.parametrize("view", VIEWS, ids=[v.stem for v in VIEWS])
def test_corners_on_the_charuco_board_are_where_its_pose_puts_them(view):
    """Corners against the board's own pose: nearer than OpenCV's default corners, under half a pixel."""
    image, camera = cv2.imread(str(view)), load_camera(CAMERA)
    reference = board_reference(image, camera)
    ours = {d.marker_id: d.corners for d in survey(image, camera, 0.02, "6x6_250").detections}
    theirs = opencv_markers(image, predefined("DICT_6X6_250"))
    assert sorted(ours) == sorted(theirs) == list(range(17))
    assert median_error(ours, reference) < 0.6 and median_error(ours, reference) < 0.75 * median_error(theirs, reference)


# ------------------------------------------------------------------------------------------------
# OpenCV's files: a custom dictionary, camera files in YAML and XML


@pytest.mark.parametrize("ending", [".yml", ".xml"])
def test_a_custom_dictionary_file_is_read_as_opencv_reads_it(tmp_path, ending):
    path = DICTIONARY
    if ending == ".xml":  # the same dictionary written by OpenCV's own writer
        path = tmp_path / "tutorial_dict.xml"
        storage = cv2.FileStorage(str(path), cv2.FileStorage_WRITE)
        opencv_dictionary(DICTIONARY).writeDictionary(storage)
        storage.release()
    image = cv2.imread(str(BOARD))
    seen = survey(image, load_camera(CAMERA), SIZE, str(path))
    peer = opencv_markers(image, opencv_dictionary(DICTIONARY))
    assert sorted(peer) == list(range(35))
    assert_matches_opencv(seen.detections, peer, image.shape, 2.0)
    assert {d.dictionary for d in seen.detections} == {str(path)}
    assert survey(image, load_camera(CAMERA), SIZE).detections == [], "none of the common families"
    done = run_cli("marker", "detect", BOARD, "--camera", CAMERA, "--size", SIZE, "--dictionary", path)
    assert done.returncode == 0 and len(done.stdout.splitlines()) == 35, done.stderr


def opencv_yaml_numbers(text: str, name: str) -> np.ndarray:
    """An opencv-matrix's data read from the YAML text by a regular expression (not by OpenCV)."""
    block = re.search(rf"{name}: !!opencv-matrix.*?data: \[(.*?)\]", text, re.S)[1]
    return np.array(block.replace(",", " ").split(), float)


def test_opencv_camera_files_are_read(tmp_path):
    camera = load_camera(CAMERA)
    text = CAMERA.read_text()
    assert np.array_equal(camera.matrix.ravel(), opencv_yaml_numbers(text, "camera_matrix"))
    assert np.array_equal(camera.dist, opencv_yaml_numbers(text, "distortion_coefficients"))
    assert camera.image_size == (640, 480) and camera.rms == pytest.approx(0.18234905535936044)
    xml = tmp_path / "camera.xml"  # the same camera written by OpenCV's FileStorage as XML
    storage = cv2.FileStorage(str(xml), cv2.FileStorage_WRITE)
    for name, value in (("image_width", 640), ("image_height", 480), ("camera_matrix", camera.matrix), ("distortion_coefficients", camera.dist.reshape(1, -1))):
        storage.write(name, value)
    storage.release()
    again = load_camera(xml)
    assert again.image_size == (640, 480) and np.array_equal(again.matrix, camera.matrix) and np.array_equal(again.dist, camera.dist)
    sizeless = tmp_path / "no_size.yml"  # as OpenCV's aruco samples ship them: no image size
    sizeless.write_text(re.sub(r"image_(width|height): \d+\n", "", text))
    assert load_camera(sizeless).image_size is None
    found = survey(SINGLE, load_camera(sizeless).for_image((640, 480), SINGLE), SIZE).detections
    assert [d.rvec.tolist() for d in found] == [d.rvec.tolist() for d in survey(SINGLE, camera, SIZE).detections]


CAMERA_FAULTS = {  # name: (how the tutorial camera file is changed, words the one line must hold)
    "matrix-2x3": (lambda t: t.replace("rows: 3\n   cols: 3", "rows: 2\n   cols: 3", 1).replace("e+02, 0., 0., 1. ]", "e+02 ]"),
                   ("camera_matrix", "a 3x3 array")),
    "matrix-short": (lambda t: t.replace("0., 0., 1. ]", "0., 0. ]", 1), ("camera_matrix", "3x3 = 9 numbers", "got 8")),
    "no-distortion": (lambda t: t.replace("distortion_coefficients", "distortion"), ("distortion_coefficients: missing",)),
    "width-alone": (lambda t: t.replace("image_height: 480\n", ""), ("image_height: missing",)),
    "not-yaml": (lambda t: t.replace("rows: 3", "rows: [3", 1), ("not a camera file", "OpenCV YAML", "line")),
    "no-fields": (lambda t: "%YAML:1.0\n", ("not a camera file", "found none")),
}


@pytest.mark.parametrize("fault", list(CAMERA_FAULTS))
def test_malformed_opencv_camera_files_are_refused_cleanly(tmp_path, fault):
    change, words = CAMERA_FAULTS[fault]
    bad = tmp_path / "camera.yml"
    bad.write_text(change(CAMERA.read_text()))
    assert_refused(run_cli("marker", "detect", SINGLE, "--camera", bad, "--size", SIZE), str(bad), *words)


DICTIONARY_FAULTS = {
    "no-count": (lambda t: t.replace("nmarkers: 35\n", ""), ("nmarkers: missing",)),
    "short-code": (lambda t: t.replace('marker_3: "0010', 'marker_3: "', 1), ("marker_3", "expected 36 characters 0 or 1")),
    "missing-code": (lambda t: t.replace("nmarkers: 35", "nmarkers: 36"), ("marker_35", "expected 36 characters")),
    "broken": (lambda t: t.replace('marker_0: "', 'marker_0: ["', 1), ("not an ArUco dictionary file", "line")),
}


@pytest.mark.parametrize("fault", list(DICTIONARY_FAULTS))
def test_malformed_dictionary_files_are_refused_cleanly(tmp_path, fault):
    change, words = DICTIONARY_FAULTS[fault]
    bad = tmp_path / "dict.yml"
    bad.write_text(change(DICTIONARY.read_text()))
    out = tmp_path / "out"
    for done in (run_cli("marker", "detect", BOARD, "--camera", CAMERA, "--size", SIZE, "--dictionary", bad),
                 run_cli("marker", "bake", EXAMPLES / "spd_demo.toml", "--photo", BOARD, "--camera", CAMERA, "--size", SIZE,
                         "--dictionary", bad, "--out", out)):
        assert_refused(done, str(bad), *words)
    assert files_in(out) == []
    assert_refused(run_cli("marker", "detect", BOARD, "--camera", CAMERA, "--size", SIZE, "--dictionary", tmp_path / "none.yml"),
                   "none.yml", "cannot read the dictionary file")


# ------------------------------------------------------------------------------------------------
# corners at the image's edge


@pytest.mark.parametrize("edge,gap", [("bottom", 3), ("bottom", 45), ("right", 6), ("top", 40), ("left", 10)])
def test_a_large_sharp_tag_at_the_edge_keeps_its_corners(edge, gap):
    """A 900 px AprilTag whose quiet zone the image's border cuts (the profiles must stay inside):
    corners on the truth, inside the image and by OpenCV's, and no warning."""
    w, h = 2000, 1500
    K = S.camera_matrix(fx=1800, fy=1800, cx=999.5, cy=749.5)
    z, half = 1800 * 0.1 / 900, 0.05
    shift = {"bottom": (0, (h - 1 - gap - K[1, 2]) / 1800 * z - half), "top": (0, (gap - K[1, 2]) / 1800 * z + half),
             "right": ((w - 1 - gap - K[0, 2]) / 1800 * z - half, 0), "left": ((gap - K[0, 2]) / 1800 * z + half, 0)}[edge]
    R, t = S.pose(z, offset=shift)
    image = S.render([S.marker(5, 0.1, R, t, dictionary=cv2.aruco.DICT_APRILTAG_36H11)], K, size=(w, h))
    seen = survey(image, Camera((w, h), K, np.zeros(5)), 0.1)
    truth = cv2.projectPoints(object_points(0.1), cv2.Rodrigues(R)[0], t, K, None)[0].reshape(4, 2)
    assert_matches_opencv(seen.detections, opencv_markers(image, predefined("DICT_APRILTAG_36H11")), image.shape, 3.0)
    (found,) = seen.detections
    assert np.abs(found.corners - truth).max() < 0.05 and seen.notes == []


@pytest.mark.parametrize("crop", [(354, 640), (480, 481)], ids=["bottom", "right"])
def test_real_markers_at_the_edge_of_a_cropped_photo(crop):
    """The tutorial photo cut 3-4 px past a marker's edge: every corner inside and by OpenCV's."""
    image = np.ascontiguousarray(cv2.imread(str(SINGLE))[: crop[0], : crop[1]])
    full = load_camera(CAMERA)
    cropped = Camera((crop[1], crop[0]), full.matrix, full.dist)  # cut from the top-left corner: the same pixel coordinates
    seen = survey(image, cropped, SIZE, "6x6_250")
    assert_matches_opencv(seen.detections, opencv_markers(image, predefined("DICT_6X6_250")), image.shape, 1.5)


def test_a_refinement_far_from_opencvs_corners_is_not_trusted():
    camera = Camera((640, 480), S.camera_matrix(fx=500, fy=500, cx=319.5, cy=239.5), np.zeros(5))
    seen = np.array([[100.0, 100], [200, 100], [200, 200], [100, 200]])
    near, photo, warning = _trusted(seen + 0.8, seen, camera, (480, 640))
    assert np.allclose(near, seen + 0.8) and np.allclose(photo, seen + 0.8) and warning is None
    far, photo, warning = _trusted(seen + [[0, 0], [0, 0], [0, MOVED_PX + 1], [0, 0]], seen, camera, (480, 640))
    assert np.allclose(far, seen) and np.allclose(photo, seen) and f"moved a corner {MOVED_PX + 1:.1f} px from OpenCV's" in warning
    outside, _, warning = _trusted(seen - [100.8, 0], seen - [100, 0], camera, (480, 640))
    assert np.allclose(outside, seen - [100, 0]) and "OpenCV's corners kept" in warning
    lost, photo, warning = _trusted(None, seen, camera, (480, 640))
    assert np.allclose(lost, seen) and np.allclose(photo, seen) and "could not be measured" in warning


# ------------------------------------------------------------------------------------------------
# the other solution's error, ambiguous poses


def test_the_other_solutions_error_is_per_point_like_the_chosen_ones():
    K = S.camera_matrix()
    R, t = S.pose(0.6, 35, 20, 10)
    (d,) = survey(S.render([S.marker(3, 0.1, R, t)], K), Camera((1280, 720), K, np.zeros(5)), 0.1).detections
    _, rvecs, tvecs, opencv_errors = cv2.solvePnPGeneric(object_points(0.1), d.corners, K, None, flags=cv2.SOLVEPNP_IPPE_SQUARE)
    per_point = sorted(float(np.sqrt(np.mean(np.sum((cv2.projectPoints(object_points(0.1), r, v, K, None)[0].reshape(4, 2) - d.corners) ** 2, axis=1))))
                       for r, v in zip(rvecs, tvecs))
    assert d.other_error == pytest.approx(per_point[1], rel=1e-3)
    assert d.other_error == pytest.approx(np.sqrt(2) * sorted(np.ravel(opencv_errors))[1], rel=1e-3), "OpenCV's is per coordinate"


def test_poses_refined_together_are_opencvs_least_squares_poses():
    """The board's 35 small markers refined in one batch land where OpenCV's solvePnPRefineLM
    takes each one from IPPE's better solution (the peer), with as low an error."""
    camera = load_camera(CAMERA)
    corners = [camera.undistort(c) for c in opencv_markers(cv2.imread(str(BOARD)), opencv_dictionary(DICTIONARY)).values()]
    assert len(corners) == 35
    objects = object_points(SIZE)
    for pose, seen in zip(solve_poses(corners, camera, SIZE), corners):
        _, rvecs, tvecs, errors = cv2.solvePnPGeneric(objects, seen, camera.matrix, None, flags=cv2.SOLVEPNP_IPPE_SQUARE)
        best = int(np.argmin(np.ravel(errors)))
        rvec, tvec = cv2.solvePnPRefineLM(objects, seen, camera.matrix, None, rvecs[best].copy(), tvecs[best].copy())
        projected = cv2.projectPoints(objects, rvec, tvec, camera.matrix, None)[0].reshape(4, 2)
        assert S.rotation_error_deg(pose.rotation, cv2.Rodrigues(rvec)[0]) < 1e-3
        assert np.abs(pose.translation - tvec.ravel()).max() < 1e-5
        assert pose.error <= np.sqrt(np.mean(np.sum((projected - seen) ** 2, axis=1))) + 1e-6


def test_small_markers_warn_of_an_ambiguous_pose():
    seen = survey(CHARUCO, load_camera(CAMERA), 0.02)
    assert len(seen.detections) == 17
    ambiguous = [d for d in seen.detections if any(w.startswith("ambiguous pose") for w in d.warnings)]
    assert len(ambiguous) >= 15, [d.warnings for d in seen.detections]
    assert all(d.other_error <= max(2 * d.error, 1.0) for d in ambiguous)
    K = S.camera_matrix()
    R, t = S.pose(0.5, 40, 20, 10)
    (big,) = survey(S.render([S.marker(3, 0.1, R, t)], K), Camera((1280, 720), K, np.zeros(5)), 0.1).detections
    assert big.warnings == () and big.other_error > 5


# ------------------------------------------------------------------------------------------------
# the command line: a folder that goes on, -v, bake matching family and id


def test_detect_on_a_folder_goes_on_past_a_photo_of_another_size(tmp_path):
    folder = tmp_path / "shots"
    folder.mkdir()
    shutil.copy(SINGLE, folder / "a.jpg")
    cv2.imwrite(str(folder / "b.jpg"), cv2.rotate(cv2.imread(str(SINGLE)), cv2.ROTATE_90_CLOCKWISE))
    shutil.copy(BOARD, folder / "c.jpg")
    done = run_cli("marker", "detect", folder, "--camera", CAMERA, "--size", SIZE, "--dictionary", "6x6_250")
    assert done.returncode == 0, done.stderr
    assert sum(line.startswith(f"{folder / 'a.jpg'}: DICT_6X6_250 id") for line in done.stdout.splitlines()) == 6
    assert f"{folder / 'c.jpg'}: no marker" in done.stdout, "the photo after the skipped one is read"
    assert re.search(rf"warning: {re.escape(str(folder / 'b.jpg'))}: skipped: .*480x640.*640x480", done.stderr), done.stderr
    frames = json.loads(run_cli("marker", "detect", folder, "--camera", CAMERA, "--size", SIZE, "--dictionary", "6x6_250", "--json").stdout)["frames"]
    assert [("skipped" in f, len(f.get("markers", []))) for f in frames] == [(False, 6), (True, 0), (False, 0)]


def test_detect_verbose_prints_its_stages():
    done = run_cli("marker", "detect", SINGLE, "--camera", CAMERA, "--size", SIZE, "-v")
    assert done.returncode == 0
    assert re.search(r"^vrmlgen: read the camera: \d+\.\d\d s$", done.stderr, re.M) and re.search(r"^vrmlgen: detect: \d+\.\d\d s$", done.stderr, re.M), done.stderr


def test_bake_refuses_a_photo_without_the_scenarios_marker_family(tmp_path):
    """spd_demo's marker is DICT_4X4_50 id 1; the ChArUco photo has DICT_6X6_250 id 1, which is another marker."""
    out = tmp_path / "out"
    bake = ["marker", "bake", EXAMPLES / "spd_demo.toml", "--photo", CHARUCO, "--camera", CAMERA, "--size", 0.02, "--out", out]
    assert_refused(run_cli(*bake), str(CHARUCO), "marker DICT_4X4_50 id 1", "preset spd", "no marker of DICT_4X4_50 found")
    assert files_in(out) == []
    assert_refused(run_cli(*bake, "--marker", "spd"), "marker DICT_4X4_50 id 1 (preset spd) not found")
    assert_refused(run_cli(*bake, "--marker", 1), "marker DICT_4X4_50 id 1 (the family of the scenario's preset spd; --dictionary names another)")
    done = run_cli(*bake, "--marker", 1, "--dictionary", "6x6_250")
    assert done.returncode == 0, done.stderr
    assert "marker DICT_6X6_250 id 1 at" in done.stdout
    assert json.loads((out / "spd_demo.anchor.json").read_text())["marker"]["dictionary"] == "DICT_6X6_250"


# ------------------------------------------------------------------------------------------------
# the anchor in every written file


@pytest.mark.parametrize("scale", [0.000625, 0.00025])
@pytest.mark.parametrize("form", ["camera", "marker"])
def test_every_written_file_reprojects_the_marker(tmp_path, scale, form):
    """Baked with a small scale (0.000625 was written 0.0006 in four decimals), the marker's corners
    projected through each file's own numbers (.wrl, .x3d, .html, each read by its own parser) land
    where the pose puts them, and on the photo's corners."""
    out = tmp_path / "out"
    done = run_cli("marker", "bake", EXAMPLES / "spd_demo.toml", "--photo", SINGLE, "--camera", CAMERA, "--size", SIZE,
                   "--marker", 40, "--dictionary", "6x6_250", "--scale", scale, "--form", form, "--out", out)
    assert done.returncode == 0, done.stderr
    marker = json.loads((out / "spd_demo.anchor.json").read_text())["marker"]
    camera = load_camera(CAMERA)
    M = np.array([[1.0, 0, 0], [0, 0, -1], [0, 1, 0]])  # the scene's +Y onto the marker normal
    corners_scene = (M.T @ object_points(SIZE).T).T / scale
    want = cv2.projectPoints(object_points(SIZE), np.array(marker["rvec"]), np.array(marker["tvec"]), camera.matrix, None)[0].reshape(4, 2)
    seen = camera.undistort(np.array(marker["corners"]))  # the backdrop is the undistorted photo
    for ending, read in READERS.items():
        got, _ = project(read(out / f"spd_demo{ending}"), corners_scene, camera.image_size)
        assert np.abs(got - want).max() < 0.05, (ending, got - want)
        assert np.abs(got - seen).max() < 0.5, (ending, got - seen)
