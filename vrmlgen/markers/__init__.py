"""The AR marker tool: printable markers, camera calibration, detection with poses, and marker
anchors baked into the exported worlds (`vrmlgen marker ...`). OpenCV loads on first use.

No submodule is named like a function it exports (`detection` holds `detect`), so that loading
one never replaces the function's name with the module's."""

from importlib import import_module

_LAZY = {
    "aruco_marker": "generate", "preset_marker": "generate", "pattern_marker": "generate", "barcode_marker": "generate",
    "charuco_board": "generate", "Board": "board", "load_board": "board", "calibrate": "calibration", "Camera": "camera",
    "load_camera": "camera", "detect": "detection", "survey": "detection", "Detection": "detection", "Anchor": "anchor", "bake": "baking", "fit_scale": "baking",
    "Track": "video", "bake_photo": "pipeline", "bake_video": "pipeline", "detect_source": "pipeline", "PRESETS": "presets",
}
__all__ = list(_LAZY)


def __getattr__(name):
    if name in _LAZY:
        return getattr(import_module(f"{__name__}.{_LAZY[name]}"), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__():
    return sorted(set(globals()) | set(_LAZY))
