"""`vrmlgen marker generate|calibrate|detect|bake`: AR markers and anchored worlds."""

from __future__ import annotations

import json
import sys
from pathlib import Path

from ..errors import MarkerError
from ..scenario.examples import locate
from .output import say, stage


def add_command(subparsers) -> None:
    marker = subparsers.add_parser("marker", help="AR markers: generate, calibrate a camera, detect, bake anchors into worlds")
    commands = marker.add_subparsers(required=True, metavar="COMMAND")

    generate = commands.add_parser("generate", help="printable markers (PNG + SVG), the calibration board, .patt files")
    kinds = generate.add_subparsers(required=True, metavar="KIND")
    aruco = _printable(kinds.add_parser("aruco", help="ArUco markers by id"), 0.05)
    aruco.add_argument("ids", type=int, nargs="+", metavar="ID", help="marker ids in the dictionary")
    aruco.add_argument("--dictionary", default="DICT_4X4_50", help="ArUco dictionary (default DICT_4X4_50)")
    aruco.add_argument("--margin", type=float, metavar="M", help="white margin (quiet zone) in metres (default two marker cells)")
    aruco.add_argument("--caption", help="text under the marker (default: dictionary, id and size)")
    aruco.set_defaults(run=_generate_aruco)
    preset = _printable(kinds.add_parser("preset", help="the paper's markers: spd, ssd, repulsive, ar-repulsive (or all)"), 0.05)
    preset.add_argument("names", nargs="+", metavar="NAME", help="preset names (`vrmlgen marker generate preset all` for every one)")
    preset.add_argument("--kind", default="aruco", help="aruco, pattern, barcode3x3, barcode4x4 or all (default aruco)")
    preset.set_defaults(run=_generate_preset)
    board = kinds.add_parser("board", help="the ChArUco calibration board and its layout file")
    board.add_argument("--out", type=Path, required=True, metavar="DIR", help="output folder")
    board.add_argument("--dpi", type=float, default=300, help="PNG resolution (default 300)")
    _board_options(board)
    board.set_defaults(run=_generate_board)
    pattern = _printable(kinds.add_parser("pattern", help="an ARToolKit / AR.js pattern marker and its .patt file"), 0.08)
    source = pattern.add_mutually_exclusive_group(required=True)
    source.add_argument("--text", help="letters to show inside the border")
    source.add_argument("--image", type=Path, help="an image to show inside the border")
    pattern.add_argument("--name", default="pattern", help="file stem (default pattern)")
    pattern.set_defaults(run=_generate_pattern)
    barcode = _printable(kinds.add_parser("barcode", help="ARToolKit / AR.js barcode markers (matrixCodeType 3x3 or 4x4)"), 0.08)
    barcode.add_argument("ids", type=int, nargs="+", metavar="ID", help="barcode values")
    barcode.add_argument("--matrix", choices=("3x3", "4x4"), default="3x3", help="barcode matrix (default 3x3)")
    barcode.set_defaults(run=_generate_barcode)

    calibrate = commands.add_parser("calibrate", help="calibrate a camera from photos of the ChArUco board")
    calibrate.add_argument("images", type=Path, nargs="+", metavar="IMAGE", help="photos of the board (or folders of them)")
    calibrate.add_argument("-o", "--output", type=Path, required=True, metavar="CAMERA_JSON", help="where to write the camera file")
    calibrate.add_argument("--board", type=Path, metavar="BOARD_JSON", help="the layout written by `generate board` (else the options below)")
    _board_options(calibrate)
    calibrate.set_defaults(run=_calibrate)

    detect = commands.add_parser("detect", help="markers, poses and anchors in a photo, a folder or a video")
    detect.add_argument("source", type=Path, metavar="IMAGE|VIDEO|FOLDER", help="a photo, a video, or a folder of frames")
    _camera_options(detect)
    detect.add_argument("--json", action="store_true", help="print JSON instead of lines")
    detect.add_argument("--scale", type=float, default=1.0, help="anchor scale: world metres per marker metre (default 1)")
    detect.set_defaults(run=_detect)

    bake = commands.add_parser("bake", help="a scenario's world, or any world file, anchored on the marker: .wrl, .x3d and an AR preview .html")
    bake.add_argument("scenario", type=locate, metavar="SCENARIO|WORLD",
                      help="the scenario whose world is anchored (a file or a bundled example's name), or a world file as it is "
                           "(.wrl, .x3d, .x3dv, gzipped too; .glb, .gltf, .obj, .stl, .ply)")
    seen = bake.add_mutually_exclusive_group(required=True)
    seen.add_argument("--photo", type=Path, metavar="IMAGE", help="a photo with the marker: a still AR scene")
    seen.add_argument("--video", type=Path, metavar="VIDEO|FOLDER", help="a video (or folder of frames) with the marker: the anchor follows it")
    _camera_options(bake)
    bake.add_argument("--marker", metavar="ID|PRESET", help="the marker to anchor on (default: the scenario's preset, or the only one seen); "
                                                           "an id is in --dictionary, else in the family of the scenario's preset")
    bake.add_argument("--scale", type=float, help="world metres per marker metre (default: the ground spans the marker)")
    bake.add_argument("--form", choices=("camera", "marker"), default="camera", help="camera-fixed (default) or marker-fixed")
    bake.add_argument("--result", type=Path, metavar="NPZ", help="a result saved by `vrmlgen simulate` instead of simulating")
    bake.add_argument("--smooth", type=int, default=5, metavar="FRAMES", help="video: moving-average window (default 5; 1 = off)")
    bake.add_argument("--out", type=Path, required=True, metavar="DIR", help="output folder")
    bake.set_defaults(run=_bake)


def _printable(parser, size: float):
    parser.add_argument("--out", type=Path, required=True, metavar="DIR", help="output folder")
    parser.add_argument("--size", type=float, default=size, metavar="M", help=f"printed side of the marker in metres (default {size})")
    parser.add_argument("--dpi", type=float, default=300, help="PNG resolution (default 300)")
    return parser


def _board_options(parser):
    parser.add_argument("--squares", default="7x5", help="squares across x down (default 7x5)")
    parser.add_argument("--square-size", type=float, default=0.03, metavar="M", help="printed side of a square in metres (default 0.03)")
    parser.add_argument("--marker-size", type=float, default=0.022, metavar="M", help="printed side of a marker in metres (default 0.022)")
    parser.add_argument("--board-dictionary", default="DICT_5X5_100", metavar="DICT", help="the board's ArUco dictionary (default DICT_5X5_100)")


def _camera_options(parser):
    parser.add_argument("--camera", type=Path, required=True, metavar="CAMERA_FILE",
                        help="the camera file of `vrmlgen marker calibrate`, or OpenCV's YAML/XML (camera_matrix, distortion_coefficients)")
    parser.add_argument("--size", type=float, required=True, metavar="METRES", help="the marker's printed side (black square)")
    parser.add_argument("--dictionary", help="the marker's ArUco dictionary, or an OpenCV dictionary file (.yml, .xml) "
                                             "(default: try the common ones, 7X7_1000, APRILTAG_36H11, 6X6_250, ARUCO_ORIGINAL, 5X5_100, "
                                             "4X4_50, and keep the family the photo's markers share)")
    parser.add_argument("--fps", type=float, default=None, help="frame rate: a video's own by default, a folder of frames' 30; given, it overrides either")


def _board(args):
    from ..markers.board import Board, load_board

    if getattr(args, "board", None):
        return load_board(args.board)
    try:
        sx, sy = (int(v) for v in args.squares.lower().split("x"))
    except ValueError:
        raise MarkerError(f"--squares: expected COLSxROWS such as 7x5, got {args.squares!r}") from None
    return Board((sx, sy), args.square_size, args.marker_size, args.board_dictionary)


def _warn(text: str) -> None:
    """A warning: on stderr, even with `--quiet`."""
    print(f"vrmlgen: warning: {text}", file=sys.stderr)


def _write(args, files: dict) -> int:
    from ..atomic import write_files

    write_files({args.out / name: content for name, content in files.items()})
    for name in files:
        say(args, str(args.out / name))
    return 0


def _generate_aruco(args) -> int:
    from ..markers.generate import aruco_marker

    files = {}
    for marker_id in args.ids:
        files |= aruco_marker(marker_id, args.dictionary, args.size, args.dpi, args.margin, args.caption)
    return _write(args, files)


def _generate_preset(args) -> int:
    from ..markers.generate import KINDS, preset_marker
    from ..markers.presets import PRESETS

    names = list(PRESETS) if args.names == ["all"] else args.names
    kinds = KINDS if args.kind == "all" else [args.kind]
    files = {}
    for name in names:
        for kind in kinds:
            files |= preset_marker(name, kind, args.size, args.dpi)
    return _write(args, files)


def _generate_board(args) -> int:
    from ..markers.generate import charuco_board

    return _write(args, charuco_board(_board(args), args.dpi))


def _generate_pattern(args) -> int:
    from ..atomic import safe_stem
    from ..markers.generate import pattern_marker
    from ..markers.images import read_image

    interior = read_image(args.image) if args.image else None
    return _write(args, pattern_marker(args.text, interior, args.size, args.dpi, stem=safe_stem(args.name)))


def _generate_barcode(args) -> int:
    from ..markers.generate import barcode_marker

    files = {}
    for code in args.ids:
        files |= barcode_marker(code, int(args.matrix[0]), args.size, args.dpi)
    return _write(args, files)


def _calibrate(args) -> int:
    from ..atomic import write_files
    from ..markers.calibration import calibrate
    from ..markers.images import image_paths

    result = calibrate(image_paths(args.images), _board(args))
    write_files({args.output: result.camera.to_json()})
    say(args, result.report())
    say(args, str(args.output))
    return 0


def _detect(args) -> int:
    from ..markers.camera import load_camera
    from ..markers.dictionaries import COMMON, canonical
    from ..markers.pipeline import detect_source

    with stage(args, "read the camera"):
        camera = load_camera(args.camera)
    with stage(args, "detect"):
        results = detect_source(args.source, camera, args.size, args.dictionary, args.fps)
    if not any(not isinstance(seen, MarkerError) and seen.detections for *_, seen in results):
        raise MarkerError(f"{args.source}: no marker of {canonical(args.dictionary) if args.dictionary else ', '.join(COMMON) + ' (the common dictionaries)'} found"
                          + "".join(f"; {label}: skipped: {seen}" for label, _, _, seen in results if isinstance(seen, MarkerError)))
    if args.json:
        print(json.dumps({"camera": str(args.camera), "size": args.size, "frames": [_frame_json(args, *r) for r in results]}, indent=2))
        return 0
    for label, t, cam, seen in results:
        when = "" if t is None else f" t={t:.3f}s"
        if isinstance(seen, MarkerError):
            _warn(f"{label}: skipped: {seen}")
            continue
        if not seen.detections:
            say(args, f"{label}{when}: no marker")
        for d in seen.detections:
            x, y, z = d.translation
            say(args, f"{label}{when}: {d.name} t=({x:.4f}, {y:.4f}, {z:.4f}) m, "
                  f"rvec=({', '.join(f'{v:.4f}' for v in d.rvec)}), error {d.error:.3f} px (other solution {d.other_error:.3f} px)")
        for note in seen.notes:
            _warn(f"{label}{when}: {note}")
    return 0


def _frame_json(args, label, t, cam, seen) -> dict:
    if isinstance(seen, MarkerError):
        return {"source": label, "time": t, "skipped": str(seen)}
    return {"source": label, "time": t, "markers": [d.to_json(cam, args.scale) for d in seen.detections], "notes": seen.notes}


def _bake(args) -> int:
    from ..atomic import safe_stem
    from ..scenario import load_scenario
    from ..scenario.load import PARSERS
    from ..sim import SimResult, simulate
    from ..world import build_world
    from ..world.build import file_world
    from ..markers.camera import load_camera
    from ..markers.pipeline import bake_sighting, bake_video, sight
    from ..markers.presets import PRESETS, preset_for

    with stage(args, "read the camera"):
        camera = load_camera(args.camera)
    target = _target(args, PRESETS, preset_for(args.scenario))
    simulated = args.scenario.suffix.lower() in PARSERS
    if args.result and not simulated:
        raise MarkerError(f"--result: a world file ({args.scenario.name}) is not simulated; leave --result out")
    if args.photo:  # the marker first: a photo without it is refused before any simulation
        with stage(args, "find the marker"):
            sighting = sight(args.photo, camera, args.size, **target)
    if simulated:
        with stage(args, "load"):
            scenario = load_scenario(args.scenario)
        with stage(args, "simulate"):
            result = SimResult.load_npz(args.result, scenario) if args.result else simulate(scenario)
        with stage(args, "build world"):
            world = build_world(scenario, result)
    else:  # an existing world, wrapped as it is
        with stage(args, "load"):
            world = file_world(args.scenario)
    options = dict(stem=safe_stem(world.title), scale=args.scale, form=args.form)
    with stage(args, "bake"):
        if args.photo:
            files, report = bake_sighting(world, sighting, args.size, **options)
        else:
            files, report = bake_video(world, args.video, camera, args.size, fps=args.fps, smooth=args.smooth, **options, **target)
    say(args, "\n".join(report))
    return _write(args, files)


def _target(args, presets, scenario_preset) -> dict:
    """The marker to anchor on: {marker: id or None, dictionary: family or None, why}. A preset
    (named, or the scenario's own when no marker or another family is named) is its family and id;
    an id alone is in `--dictionary`, else in the family of the scenario's preset, else in any."""
    from ..markers.dictionaries import canonical

    dictionary = canonical(args.dictionary) if args.dictionary else None
    name = (args.marker or "").strip().lower()
    if name in presets:
        p = presets[name]
        return {"marker": p.marker_id, "dictionary": dictionary or p.dictionary, "why": f" (preset {p.name})"}
    p = scenario_preset
    if args.marker is not None:
        try:
            marker = int(args.marker)
        except ValueError:
            raise MarkerError(f"--marker: expected a marker id or one of {', '.join(presets)}, got {args.marker!r}") from None
        if dictionary is None and p is not None:  # in the family of the scenario's marker
            return {"marker": marker, "dictionary": p.dictionary, "why": f" (the family of the scenario's preset {p.name}; --dictionary names another)"}
        return {"marker": marker, "dictionary": dictionary, "why": ""}
    if p is not None and dictionary in (None, p.dictionary):
        return {"marker": p.marker_id, "dictionary": p.dictionary, "why": f" (the scenario's preset {p.name}; --marker names another)"}
    return {"marker": None, "dictionary": dictionary, "why": ""}
