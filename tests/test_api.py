"""The public API as a user calls it: the lazy names listed and stable, the marker functions taking
paths or arrays (and staying functions), the version."""

from __future__ import annotations

import importlib.metadata

import cv2
import numpy as np
import pytest

import vrmlgen
from vrmlgen import markers
from vrmlgen.writers import render

from . import markers_synth as S
from .support import EXAMPLES, run_cli


def test_dir_lists_the_lazy_names():
    assert {"load_scenario", "simulate", "build_world", "export", "SimResult", "Simulation"} <= set(dir(vrmlgen))
    assert {"detect", "calibrate", "bake", "load_camera", "Camera", "Detection"} <= set(dir(markers))


def test_version():
    done = run_cli("--version")
    assert done.returncode == 0 and done.stdout == f"vrmlgen {importlib.metadata.version('vrmlgen')}\n"


def test_marker_functions_take_paths_or_arrays_and_stay_functions(tmp_path):
    K = S.camera_matrix()
    camera = markers.Camera((1280, 720), K, np.zeros(5))
    camera_file = tmp_path / "camera.json"
    camera_file.write_text(camera.to_json())
    R, t = S.pose(0.6, 20, 0, 0)
    image = S.render([S.marker(1, 0.1, R, t)], K)
    photo = tmp_path / "photo.png"
    cv2.imwrite(str(photo), image)

    by_path, by_array = markers.detect(photo, camera_file, 0.1), markers.detect(image, camera, 0.1)  # the second call too
    assert [d.marker_id for d in by_path] == [d.marker_id for d in by_array] == [1]
    assert np.abs(by_path[0].translation - t).max() < 5e-3 and np.allclose(by_path[0].translation, by_array[0].translation)

    scenario = vrmlgen.load_scenario(EXAMPLES / "spd_demo.toml")
    world = vrmlgen.build_world(scenario, vrmlgen.simulate(scenario))
    anchor = by_path[0].anchor(scale=0.01)
    baked = [markers.bake(world, anchor, camera_file, "photo.png"), markers.bake(world, anchor, camera, "photo.png")]
    assert render(baked[0], "w.x3d") == render(baked[1], "w.x3d") != render(world, "w.x3d")

    for _ in range(2):  # both views read (an array, a path) and rejected: no board in them
        with pytest.raises(vrmlgen.MarkerError, match=r"at least \d+ views with the board, got 0 of 2"):
            markers.calibrate([image, photo])
    assert all(callable(f) for f in (markers.detect, markers.calibrate, markers.bake))
    with pytest.raises(vrmlgen.MarkerError, match=r"expected an image array of shape \(H, W\)"):
        markers.detect(np.zeros(5), camera, 0.1)


def test_reprs_are_short_and_say_what_it_is():
    scenario = vrmlgen.load_scenario(EXAMPLES / "paper_fig10.toml")
    result = vrmlgen.simulate(scenario)
    world = vrmlgen.build_world(scenario, result)
    assert repr(scenario) == "Scenario('paper_fig10': 4 agents, 5 obstacles, 60 s)"
    assert repr(result) == f"SimResult('paper_fig10': 4 agents, 1201 frames over 60 s, {len(result.events)} events)"  # 60 s / 0.05 s + 1
    assert repr(world).startswith("World('paper_fig10': 4 agents, 60 s, ") and repr(world).endswith(f" nodes, {len(world.routes)} routes)")
    assert repr(world.nodes[0]) == "Node(WorldInfo WORLD_INFO: title, info)"


def test_every_argument_says_what_it_is_for_and_its_default():
    import argparse

    from vrmlgen.cli import _parser

    missing = []

    def walk(parser, name):
        for action in parser._actions:
            if isinstance(action, argparse._SubParsersAction):
                for command, sub in action.choices.items():
                    walk(sub, f"{name} {command}")
            elif not isinstance(action, (argparse._HelpAction, argparse._VersionAction)):
                flag = action.nargs == 0  # a switch: its default is its absence
                if not action.help or (action.default not in (None, argparse.SUPPRESS) and not flag and "default" not in action.help):
                    missing.append(f"{name} {'/'.join(action.option_strings) or action.dest}")

    walk(_parser(), "vrmlgen")
    assert not missing
    assert "matplotlib" in run_cli("plot", "--help").stdout
    assert "(default wrl,x3d,html)" in " ".join(run_cli("export", "--help").stdout.split())


def test_a_subcommand_mistake_shows_that_subcommand_usage():
    done = run_cli("marker", "generate", "aruco", "--out", "x")
    assert done.returncode == 2 and done.stderr.startswith("usage: vrmlgen marker generate aruco ")
    assert done.stderr.rstrip().endswith("vrmlgen marker generate aruco: error: the following arguments are required: ID")
