"""Marker tool accuracy and speed on synthetic photos with known truth, and its detection speed
beside OpenCV's own `ArucoDetector` (the peer) in the same run.

Pose: a 0.1 m marker at 0.3-2.2 m, tilted 0-60 degrees about varied axes, rolled (upside down
included), clean and with blur + noise, 1280x720; calibration: 18 ChArUco views. Prints the
figures against the targets (median translation <= 1 mm, worst <= 5 mm; median rotation <= 0.1
deg, worst <= 1 deg; fx, fy, cx, cy within 0.5 px) and the time per frame, with the dictionary
named and, side by side in the same frames, without one (the common families tried).
Real photos: the marker corners on the four ChArUco views of tests/data/markers against where the
board's pose, from its chessboard corners, puts them, beside OpenCV's default corners.
Speed: 80 AprilTag 36h11 tags in a 10-megapixel photo and the real tutorial photos of
tests/data/markers, vrmlgen's whole detection (corners refined, poses) against OpenCV's
detection with its default parameters on the same dictionaries, the two alternating run by run;
medians and their ratio (target: within 3x). Run: python benchmarks/bench_markers.py
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

import cv2
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from tests import markers_synth as S  # noqa: E402
from vrmlgen.markers.board import Board  # noqa: E402
from vrmlgen.markers.calibration import calibrate  # noqa: E402
from vrmlgen.markers.camera import Camera  # noqa: E402
from vrmlgen.markers import dictionaries  # noqa: E402
from vrmlgen.markers.camera import load_camera  # noqa: E402
from vrmlgen.markers.detection import detect  # noqa: E402

SIZE = 0.1
PHOTOS = Path(__file__).resolve().parents[1] / "tests" / "data" / "markers"
RUNS = 21  # OpenCV's multi-threaded detection varies run to run on a shared machine: medians of many


def poses():
    rng = np.random.default_rng(7)
    for d in (0.3, 0.5, 0.8, 1.2, 1.7, 2.2):
        for tilt in (0, 20, 40, 60):
            for _ in range(2):
                yield d, tilt, rng.uniform(0, 360), rng.choice([0, 180]) + rng.uniform(-30, 30), rng.uniform(-0.04, 0.04, 2) * d


def pose_accuracy(K, camera, noisy: bool):
    trans, rot, times, auto_times, missed = [], [], [], [], 0
    for k, (d, tilt, axis, roll, offset) in enumerate(poses()):
        R, t = S.pose(d, tilt, axis, roll, offset=offset)
        image = S.render([S.marker(k % 50, SIZE, R, t)], K, blur=0.7 if noisy else 0.0, noise=2.5 if noisy else 0.0, seed=k)
        start = time.perf_counter()
        found = detect(image, camera, SIZE, "DICT_4X4_50")
        times.append(time.perf_counter() - start)
        start = time.perf_counter()
        assert [d.marker_id for d in detect(image, camera, SIZE)] == [d.marker_id for d in found]
        auto_times.append(time.perf_counter() - start)
        if not found:
            missed += 1
            continue
        trans.append(np.linalg.norm(found[0].translation - t) * 1000)
        rot.append(S.rotation_error_deg(found[0].rotation, R))
    return np.array(trans), np.array(rot), np.array(times), np.array(auto_times), missed


def calibration_accuracy():
    board = Board()
    grid, width = S.charuco_grid(board)
    truth = S.camera_matrix(fx=1105.0, fy=1098.0, cx=631.0, cy=372.0)
    places = ((-0.1, -0.06), (0.1, -0.06), (-0.1, 0.06), (0.1, 0.06), (0, 0), (0, -0.07), (0, 0.07), (-0.12, 0), (0.12, 0))
    with tempfile.TemporaryDirectory() as tmp:
        paths = []
        for k, (axis, offset) in enumerate((a, o) for o in places for a in (30, 210)):
            R, t = S.pose(0.42, 40, axis, 15 * (k % 3 - 1) + 180 * (k % 2), offset=offset)
            paths.append(Path(tmp) / f"v{k}.png")
            cv2.imwrite(str(paths[-1]), S.render([(grid, width, R, t)], truth, seed=k))
        start = time.perf_counter()
        c = calibrate(paths, board).camera
        elapsed = time.perf_counter() - start
    return np.array([c.fx - 1105.0, c.fy - 1098.0, c.cx - 631.0, c.cy - 372.0]), c.rms, elapsed, len(paths)


def big_photo():
    """(photo, camera): 80 AprilTag 36h11 tags of 5 cm at 1 m, 8 rows of 10, in 3872x2592 (10 MP), blurred and noisy."""
    w, h = 3872, 2592
    K = S.camera_matrix(fx=3000, fy=3000, cx=w / 2 - 0.5, cy=h / 2 - 0.5)
    rng = np.random.default_rng(0)
    tags = []
    for k in range(80):
        row, col = divmod(k, 10)
        R, t = S.pose(1.0, rng.uniform(0, 30), rng.uniform(0, 360), rng.uniform(0, 360), offset=((col - 4.5) * 0.105, (row - 3.5) * 0.105))
        tags.append(S.marker(k, 0.05, R, t, dictionary=cv2.aruco.DICT_APRILTAG_36H11))
    return S.render(tags, K, size=(w, h), blur=0.8, noise=2.0), Camera((w, h), K, np.zeros(5))


def opencv_detector(names):
    """OpenCV's detector with its default parameters over the dictionaries."""
    found = [dictionaries.dictionary(name) for name in names]
    detector = cv2.aruco.ArucoDetector(found[0], cv2.aruco.DetectorParameters())
    detector.setDictionaries(found)
    return detector


def side_by_side(label, image, camera, size, dictionary):
    """vrmlgen's detection and OpenCV's on the same image, alternating, RUNS times each."""
    names = (dictionaries.canonical(dictionary),) if dictionary else dictionaries.COMMON
    peer = opencv_detector(names)
    gray = cv2.cvtColor(image, cv2.COLOR_BGR2GRAY)
    ours, theirs, count = [], [], 0
    for _ in range(RUNS):
        start = time.perf_counter()
        count = len(detect(gray, camera, size, dictionary))
        ours.append(time.perf_counter() - start)
        start = time.perf_counter()
        peer_count = len(peer.detectMarkersMultiDict(gray)[0])
        theirs.append(time.perf_counter() - start)
    a, b = np.median(ours) * 1000, np.median(theirs) * 1000
    print(f"  {label:44s} {'named' if dictionary else 'common families':15s} markers {count:3d} (OpenCV {peer_count:3d})  "
          f"vrmlgen {a:7.1f} ms, OpenCV {b:7.1f} ms: {a / b:.2f}x")


def real_accuracy():
    """Marker corners on the tutorial's four ChArUco views against where the board's pose (from its
    chessboard corners) puts them: vrmlgen's and OpenCV's default ones, median distances."""
    from tests.test_markers_photos import VIEWS, board_reference, median_error, opencv_markers

    camera = load_camera(PHOTOS / "tutorial_camera_charuco.yml")
    print("marker corners on the 4 real ChArUco views against the board's pose (medians, px; OpenCV: ArucoDetector defaults)")
    for view in VIEWS:
        image = cv2.imread(str(view))
        reference = board_reference(image, camera)
        ours = {d.marker_id: d.corners for d in detect(image, camera, 0.02, "DICT_6X6_250")}
        theirs = opencv_markers(image, dictionaries.dictionary("DICT_6X6_250"))
        print(f"  {view.name:16s} {len(ours)} markers: vrmlgen {median_error(ours, reference):.3f}, OpenCV {median_error(theirs, reference):.3f}")


def speed():
    print(f"detection speed beside OpenCV's ArucoDetector (default parameters, the same dictionaries; medians of {RUNS} alternating runs)")
    image, camera = big_photo()
    for dictionary in ("DICT_APRILTAG_36H11", None):
        side_by_side("80 AprilTag 36h11 tags, 3872x2592", image, camera, 0.05, dictionary)
    camera = load_camera(PHOTOS / "tutorial_camera_charuco.yml")
    for name, dictionary in (("singlemarkersoriginal.jpg", "DICT_6X6_250"), ("choriginal.jpg", "DICT_6X6_250"),
                             ("gboriginal.jpg", str(PHOTOS / "tutorial_dict.yml"))):
        for named in (dictionary, None):
            side_by_side(f"{name}, 640x480", cv2.imread(str(PHOTOS / name)), camera, 0.04, named)


def main():
    argparse.ArgumentParser(description=__doc__.split("\n\n")[0]).parse_args()  # --help, and no stray arguments
    K = S.camera_matrix()
    camera = Camera((1280, 720), K, np.zeros(5))
    print("pose of a 0.1 m marker at 0.3-2.2 m, tilt 0-60 deg, 1280x720 (targets: median <= 1 mm / 0.1 deg, worst <= 5 mm / 1 deg)")
    for label, noisy in (("clean", False), ("blur 0.7 px + noise 2.5", True)):
        trans, rot, times, auto_times, missed = pose_accuracy(K, camera, noisy)
        print(f"  {label:24s} n={len(trans):3d} missed={missed}  translation median {np.median(trans):.3f} mm, worst {trans.max():.3f} mm;"
              f"  rotation median {np.median(rot):.4f} deg, worst {rot.max():.3f} deg;  ms per frame (median): "
              f"{np.median(times) * 1000:.1f} with the dictionary, {np.median(auto_times) * 1000:.1f} trying the common ones")
    errors, rms, elapsed, views = calibration_accuracy()
    print(f"calibration from {views} ChArUco views (target: within 0.5 px): fx {errors[0]:+.3f}, fy {errors[1]:+.3f}, "
          f"cx {errors[2]:+.3f}, cy {errors[3]:+.3f} px; RMS {rms:.4f} px; {elapsed:.2f} s")
    real_accuracy()
    speed()


if __name__ == "__main__":
    main()
