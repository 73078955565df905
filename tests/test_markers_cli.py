"""`vrmlgen marker ...` end to end: generated markers read back, bad input refused cleanly, video."""

from __future__ import annotations

import json
import struct

import cv2
import numpy as np
import pytest
from lxml import etree

from vrmlgen.markers.finding import find_markers
from vrmlgen.markers.pose import object_points
from vrmlgen.markers.presets import PRESETS

from . import markers_synth as S
from .baked_files import READERS, at_key, project
from .support import EXAMPLES, run_cli
from .validators import castle_messages, xsd_errors

K = S.camera_matrix()


@pytest.fixture(scope="module")
def setup(tmp_path_factory):
    root = tmp_path_factory.mktemp("markercli")
    camera = root / "camera.json"
    camera.write_text(json.dumps({"image_size": [1280, 720], "camera_matrix": K.tolist(), "dist_coeffs": [0.0] * 5, "rms": 0.05}))
    R, t = S.pose(0.7, 30, 20, 0, offset=(0.05, 0.02))
    photo = root / "photo.jpg"
    cv2.imwrite(str(photo), S.render([S.marker(1, 0.1, R, t), S.marker(9, 0.1, *S.pose(0.9, 10, 0, 0, offset=(-0.25, 0.0)))], K),
                [cv2.IMWRITE_JPEG_QUALITY, 97])
    return root, camera, photo, (R, t)


def files_in(folder):
    return sorted(p.name for p in folder.iterdir()) if folder.exists() else []


def assert_refused(done, *words):
    assert done.returncode == 2, done.stderr
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("vrmlgen: error: ") and "Traceback" not in done.stderr, done.stderr
    for word in words:
        assert word in lines[0], lines[0]


def test_detect_prints_poses_and_json(setup):
    root, camera, photo, (R, t) = setup
    done = run_cli("marker", "detect", photo, "--camera", camera, "--size", 0.1, "--json")
    assert done.returncode == 0, done.stderr
    (frame,) = json.loads(done.stdout)["frames"]
    markers = {m["id"]: m for m in frame["markers"]}
    assert sorted(markers) == [1, 9] and markers[1]["dictionary"] == "DICT_4X4_50"
    assert np.allclose(markers[1]["tvec"], t, atol=2e-3)
    assert S.rotation_error_deg(cv2.Rodrigues(np.array(markers[1]["rvec"]))[0], R) < 0.5
    assert markers[1]["anchor"]["camera_fixed"]["viewpoint"]["orientation"] == [0, 0, 1, 0]
    text = run_cli("marker", "detect", photo, "--camera", camera, "--size", 0.1)
    assert text.returncode == 0 and text.stdout.count("id ") == 2


def test_detect_names_the_family_it_found_and_the_ones_it_tried(setup, tmp_path):
    root, camera, _, _ = setup
    R, t = S.pose(0.7, 25, 40, 0)
    photo = tmp_path / "six.png"
    cv2.imwrite(str(photo), S.render([S.marker(117, 0.1, R, t, dictionary=cv2.aruco.DICT_6X6_250)], K))
    done = run_cli("marker", "detect", photo, "--camera", camera, "--size", 0.1)
    assert done.returncode == 0 and done.stdout.startswith(f"{photo}: DICT_6X6_250 id 117 t=({t[0]:.4f}, "), done.stdout
    pinned = run_cli("marker", "detect", photo, "--camera", camera, "--size", 0.1, "--dictionary", "4x4_50")
    assert_refused(pinned, "no marker of DICT_4X4_50 found")
    empty = tmp_path / "empty.png"
    cv2.imwrite(str(empty), S.background((1280, 720)))
    assert_refused(run_cli("marker", "detect", empty, "--camera", camera, "--size", 0.1),
                   "no marker of DICT_7X7_1000, DICT_APRILTAG_36H11, DICT_6X6_250, DICT_ARUCO_ORIGINAL, DICT_5X5_100, DICT_4X4_50")


def test_bake_writes_the_anchored_world(setup, tmp_path):
    root, camera, photo, (R, t) = setup
    out = tmp_path / "out"
    done = run_cli("marker", "bake", EXAMPLES / "spd_demo.toml", "--photo", photo, "--camera", camera, "--size", 0.1, "--out", out)
    assert done.returncode == 0, done.stderr
    assert "marker DICT_4X4_50 id 1 at" in done.stdout, "spd_demo.toml anchors on the SPD preset's marker when several are seen"
    stem = "spd_demo"  # the scenario's name
    assert files_in(out) == sorted(f"{stem}{e}" for e in (".anchor.json", ".backdrop.png", ".html", ".wrl", ".x3d"))
    assert xsd_errors(out / f"{stem}.x3d") == [] and castle_messages(out / f"{stem}.wrl") == (0, "")
    doc = etree.parse(str(out / f"{stem}.x3d"))
    assert doc.find(".//Transform[@DEF='ANCHOR']/Transform[@DEF='SCENE']") is not None


def test_bake_wraps_any_world_file_as_it_is(setup, tmp_path):
    root, camera, photo, (R, t) = setup
    town = EXAMPLES / "environments" / "town.x3d"
    done = run_cli("marker", "bake", town, "--photo", photo, "--camera", camera, "--size", 0.1, "--marker", 1, "--out", tmp_path / "ar")
    assert done.returncode == 0, done.stderr
    out = tmp_path / "ar"
    (folder,) = [p.name for p in out.iterdir() if p.is_dir()]
    assert files_in(out) == sorted([folder, *(f"town{e}" for e in (".anchor.json", ".backdrop.png", ".html", ".wrl", ".x3d"))])
    assert (out / folder / "town.x3d").read_bytes() == town.read_bytes()
    doc = etree.parse(str(out / "town.x3d"))
    assert doc.find(".//Transform[@DEF='ANCHOR']/Transform[@DEF='ENVIRONMENT']/Inline").get("url") == f'"{folder}/town.x3d"'
    assert "scale 0.00111111" in done.stdout, "the town's 90 m ground spans the 0.1 m marker"
    assert xsd_errors(out / "town.x3d") == [] and castle_messages(out / "town.x3d") == (0, "") and castle_messages(out / "town.wrl") == (0, "")
    assert "DEF House1 Transform" in (out / "town.wrl").read_text() and "<inline" not in (out / "town.html").read_text().lower()
    again = run_cli("marker", "bake", town, "--photo", photo, "--camera", camera, "--size", 0.1, "--result", root / "x.npz", "--out", tmp_path / "no")
    assert_refused(again, "--result: a world file (town.x3d) is not simulated")


def test_generated_markers_read_back(tmp_path):
    done = run_cli("marker", "generate", "preset", "all", "--kind", "all", "--out", tmp_path)
    assert done.returncode == 0, done.stderr
    for name, p in PRESETS.items():
        image = cv2.imread(str(tmp_path / f"{name}.png"))
        assert [(d, i) for d, i, _ in find_markers(image).markers] == [(p.dictionary, p.marker_id)]
        svg = etree.parse(str(tmp_path / f"{name}.svg")).getroot()
        assert svg.get("width") == f"{50 + 2 * 2 * 50 / 6 :.4f}mm"  # 50 mm marker, quiet zone of two of its six cells
        assert any(e in (svg.findtext("{*}text") or "") for e in p.examples)
        for kind in ("pattern", "barcode3x3", "barcode4x4"):
            assert (tmp_path / f"{name}_{kind}.png").exists() and (tmp_path / f"{name}_{kind}.svg").exists()
        assert (tmp_path / f"{name}_pattern.patt").exists()
    png = (tmp_path / "spd.png").read_bytes()
    at = png.index(b"pHYs")
    assert struct.unpack(">IIB", png[at + 4:at + 13]) == (11811, 11811, 1)  # 300 dpi in pixels per metre
    assert cv2.imread(str(tmp_path / "spd.png")).shape[1] == round((50 + 2 * 2 * 50 / 6) / 25.4 * 300)


def read_patt(text):
    numbers = np.array(text.split(), int)
    assert numbers.size == 4 * 3 * 16 * 16 and numbers.min() >= 0 and numbers.max() <= 255
    return numbers.reshape(4, 3, 16, 16)


def test_patt_file_holds_four_orientations_of_the_interior(tmp_path):
    run_cli("marker", "generate", "pattern", "--text", "SPD", "--name", "p", "--size", 0.08, "--out", tmp_path)
    patt = read_patt((tmp_path / "p.patt").read_text())
    blocks = (tmp_path / "p.patt").read_text().split("\n\n")
    assert len(blocks) == 4 and all(len(b.strip().splitlines()) == 48 for b in blocks)
    for k in range(4):
        assert (patt[k] == np.rot90(patt[0], k, axes=(1, 2))).all(), "each orientation a further quarter turn counter-clockwise"
    assert (patt[0, 0] == patt[0, 1]).all() and (patt[0, 1] == patt[0, 2]).all(), "B, G and R of a black and white marker agree"
    # independently: the printed interior (inside the quarter-width border), averaged over 16x16 blocks
    sheet = cv2.imread(str(tmp_path / "p.png"), cv2.IMREAD_GRAYSCALE)
    dots = 300 / 0.0254
    quiet, side = round(0.02 * dots), round(0.08 * dots)
    inner = sheet[quiet + side // 4:quiet + side - side // 4, quiet + side // 4:quiet + side - side // 4].astype(float)
    blocks16 = cv2.resize(inner, (16, 16), interpolation=cv2.INTER_AREA)
    assert np.abs(blocks16 - patt[0, 0]).mean() < 12 and patt[0, 0].min() < 60 and patt[0, 0].max() > 200


def artoolkit_matrix_code(cells: np.ndarray):
    """ARToolKit's get_matrix_code (no error correction) on a binary grid (True = black): (code, dir)."""
    n = len(cells)
    corner = [cells[0, 0], cells[n - 1, 0], cells[n - 1, n - 1], cells[0, n - 1]]
    d = next(i for i in range(4) if corner[i] and corner[(i + 1) % 4] and not corner[(i + 2) % 4])
    grid = np.rot90(cells, -d)  # undo the rotation, then read rows, skipping the three locators
    skip = {(0, 0), (n - 1, 0), (n - 1, n - 1)}
    code = 0
    for r in range(n):
        for c in range(n):
            if (r, c) not in skip:
                code = code << 1 | int(grid[r, c])
    return code, d


@pytest.mark.parametrize("matrix,code", [("3x3", 5), ("3x3", 63), ("4x4", 4097)])
def test_barcode_markers_decode_as_artoolkit_does(tmp_path, matrix, code):
    run_cli("marker", "generate", "barcode", code, "--matrix", matrix, "--out", tmp_path)
    n = int(matrix[0])
    sheet = cv2.imread(str(tmp_path / f"barcode_{matrix}_id{code}.png"), cv2.IMREAD_GRAYSCALE)
    dots = 300 / 0.0254
    quiet, side = round(0.02 * dots), round(0.08 * dots)
    marker = sheet[quiet:quiet + side, quiet:quiet + side]
    assert marker[: side // 8].mean() < 10, "black border"
    centres = (np.arange(n) + 0.5) / n * side / 2 + side / 4
    cells = marker[np.ix_(centres.astype(int), centres.astype(int))] < 128
    for turn in range(4):
        assert artoolkit_matrix_code(np.rot90(cells, turn))[0] == code


@pytest.mark.parametrize("case", ["not-an-image", "truncated", "no-marker", "absent-id", "no-camera", "bad-camera", "few-views"])
def test_bad_input_is_refused_cleanly(setup, tmp_path, case):
    root, camera, photo, _ = setup
    out = tmp_path / "out"
    bake = ["marker", "bake", EXAMPLES / "ssd_demo.toml", "--camera", camera, "--size", 0.1, "--out", out]
    if case == "not-an-image":
        bad = tmp_path / "notes.png"
        bad.write_text("hello")
        done, words = run_cli(*bake, "--photo", bad), (str(bad), "not an image")
    elif case == "truncated":
        bad = tmp_path / "cut.jpg"
        bad.write_bytes(photo.read_bytes()[: photo.stat().st_size // 2])
        done, words = run_cli(*bake, "--photo", bad), (str(bad), "truncated")
    elif case == "no-marker":
        empty = tmp_path / "empty.png"
        cv2.imwrite(str(empty), S.background((1280, 720)))
        done, words = run_cli(*bake, "--photo", empty), (str(empty), "marker DICT_4X4_50 id 2 (the scenario's preset ssd", "no marker of DICT_4X4_50 found")
    elif case == "absent-id":
        done, words = run_cli(*bake, "--photo", photo, "--marker", 4), ("marker DICT_4X4_50 id 4 (the family of the scenario's preset ssd", "found DICT_4X4_50 id 1, DICT_4X4_50 id 9")
    elif case == "no-camera":
        bake[bake.index(camera)] = tmp_path / "missing.json"
        done, words = run_cli(*bake, "--photo", photo), ("missing.json", "cannot read the camera file")
    elif case == "bad-camera":
        wrong = tmp_path / "wrong.json"
        wrong.write_text(json.dumps({"image_size": [1280, 720], "camera_matrix": [[1, 0], [0, 1]], "dist_coeffs": [0, 0, 0, 0, 0]}))
        bake[bake.index(camera)] = wrong
        done, words = run_cli(*bake, "--photo", photo), ("wrong.json", "camera_matrix", "3x3")
    else:
        out = tmp_path / "cam" / "camera.json"
        done, words = run_cli("marker", "calibrate", photo, photo, "-o", out), ("at least 4 views", "got 0 of 2")
        assert not out.exists()
    assert_refused(done, *words)
    assert files_in(out) == [], "no partial output"


def test_video_anchor_is_keyed_per_frame_and_fills_lost_frames(setup, tmp_path):
    root, camera, _, _ = setup
    video = tmp_path / "clip.avi"
    writer = cv2.VideoWriter(str(video), cv2.VideoWriter_fourcc(*"MJPG"), 10, (1280, 720))
    truth = []
    for k in range(10):
        R, t = S.pose(0.6 + 0.02 * k, 20 + 2 * k, 30, 5 * k, offset=(0.01 * k, 0.0))
        truth.append(t)
        markers = [] if k in (4, 5) else [S.marker(2, 0.1, R, t)]
        writer.write(S.render(markers, K, seed=k))
    writer.release()
    out = tmp_path / "out"
    done = run_cli("marker", "bake", EXAMPLES / "ssd_demo.toml", "--video", video, "--camera", camera, "--size", 0.1,
                   "--smooth", 1, "--scale", 0.01, "--out", out)
    assert done.returncode == 0 and done.stderr == "", done.stderr  # not even OpenCV's warning on the WebM codec tag
    assert "lost in frames 4-5: interpolated" in done.stdout
    report = json.loads((out / "ssd_demo.anchor.json").read_text())
    assert report["times"] == pytest.approx([k / 10 for k in range(10)], abs=1e-6), "frame times from the video"
    assert report["lost"] == [{"first": 4, "last": 5, "filled": "interpolated"}]
    got = np.array(report["translations"])
    assert np.abs(got[[0, 1, 2, 3, 6, 7, 8, 9]] - np.array(truth)[[0, 1, 2, 3, 6, 7, 8, 9]]).max() < 3e-3
    assert np.abs(got[4:6] - np.array(truth)[4:6]).max() < 5e-3, "linear motion, linearly interpolated"
    doc = etree.parse(str(out / "ssd_demo.x3d"))
    pos = doc.find(".//PositionInterpolator[@DEF='ANCHOR_POS']")
    assert len(pos.get("key").split()) == 10 and float(doc.find(".//TimeSensor[@DEF='ANCHOR_CLOCK']").get("cycleInterval")) == pytest.approx(1.0)
    routes = {(r.get("fromNode"), r.get("toNode"), r.get("toField")) for r in doc.iter("ROUTE")}
    assert {("ANCHOR_POS", "ANCHOR", "set_translation"), ("ANCHOR_ROT", "ANCHOR", "set_rotation")} <= routes
    assert doc.find(".//MovieTexture").get("url") == '"ssd_demo.backdrop.webm"' and (out / "ssd_demo.backdrop.webm").stat().st_size > 0
    backdrop = cv2.VideoCapture(str(out / "ssd_demo.backdrop.webm"))  # the clip's 10 fps: as long as the anchor's clock
    assert backdrop.get(cv2.CAP_PROP_FPS) == pytest.approx(10) and backdrop.get(cv2.CAP_PROP_FRAME_COUNT) == 10
    assert xsd_errors(out / "ssd_demo.x3d") == [] and castle_messages(out / "ssd_demo.wrl") == (0, "")


@pytest.mark.parametrize("form", ["camera", "marker"])
def test_every_written_file_of_a_video_reprojects_the_marker_at_each_key(tmp_path, form):
    """A 10-megapixel camera's focal length (3000 px) and a 2 cm marker 18 cm away, its poses half
    way between tenths of a millimetre: the camera-fixed anchor's keys rounded to 4 decimals moved its
    corners by 0.9 px. Projected through each file's own numbers (.wrl, .x3d, .html, each read
    by its own parser) at the interpolators' keys, the corners land within 0.5 px of the truth."""
    K3 = S.camera_matrix(fx=3000.0, fy=3000.0, cx=640.0, cy=360.0)
    camera = tmp_path / "camera.json"
    camera.write_text(json.dumps({"image_size": [1280, 720], "camera_matrix": K3.tolist(), "dist_coeffs": [0.0] * 5, "rms": 0.05}))
    frames, truth, side = tmp_path / "frames", [], 0.02
    frames.mkdir()
    for k in range(4):
        R, t = S.pose(0.18045 + 0.0101 * k, 15 + 5 * k, 40, 10 * k, offset=(0.00345 - 0.0021 * k, 0.00145 - 0.0011 * k))
        truth.append((R, t))
        cv2.imwrite(str(frames / f"{k:02d}.png"), S.render([S.marker(3, side, R, t)], K3, seed=k))
    out, scale = tmp_path / "out", 0.000625
    done = run_cli("marker", "bake", EXAMPLES / "spd_demo.toml", "--video", frames, "--camera", camera, "--size", side,
                   "--marker", 3, "--smooth", 1, "--scale", scale, "--form", form, "--out", out)
    assert done.returncode == 0, done.stderr
    M = np.array([[1.0, 0, 0], [0, 0, -1], [0, 1, 0]])  # the scene's +Y onto the marker normal
    corners = object_points(side)
    for ending, read in READERS.items():
        fields = read(out / f"spd_demo{ending}")
        for k, (R, t) in enumerate(truth):
            keyed, key = at_key(fields, k)
            assert key == pytest.approx(k / 4, abs=1e-6), "a key per frame, at its time"
            got, _ = project(keyed, (M.T @ corners.T).T / scale, (1280, 720))
            want = cv2.projectPoints(corners, cv2.Rodrigues(R)[0], t, K3, None)[0].reshape(4, 2)
            assert np.abs(got - want).max() < 0.5, (ending, k, got - want)
