"""Plots: the drawn data against the results, obstacles to scale, files that parse, the CLI."""

import io
from pathlib import Path

import numpy as np
import pytest
from lxml import etree
from matplotlib.image import imread
from matplotlib.patches import Circle, Polygon

from vrmlgen import plots
from vrmlgen.scenario import from_dict
from vrmlgen.sim import detect, simulate

from .support import EXAMPLES, run_cli

SVG = "{http://www.w3.org/2000/svg}"
SCENE = """[world]
duration = 14
[[agents]]
name = "A"
start = [0, 0, 0]
goal = [10, 0, 0]
[[obstacles]]
type = "sphere"
name = "Rock"
center = [5, 0, 1.2]
radius = 0.5
"""


@pytest.fixture(scope="module")
def ssd():
    return plots.load_runs(EXAMPLES / "ssd_demo.toml")[0]


def lines(ax, label):
    return [line for line in ax.lines if line.get_label() == label]


def test_paths_are_the_trajectories_over_the_obstacles_to_scale(ssd):
    ax = plots.paths_figure(ssd).axes[0]
    (path,) = lines(ax, "Blue")
    assert np.array_equal(path.get_xdata(), ssd.result.positions[:, 0, 0]) and np.array_equal(path.get_ydata(), ssd.result.positions[:, 0, 2])
    (rock,) = [p for p in ax.patches if isinstance(p, Circle)]
    assert rock.center == (2.0, 0.0) and rock.radius == 0.5  # the Green sphere, centre (x, z) and radius in metres
    assert ax.get_aspect() == 1.0 and (ax.get_xlabel(), ax.get_ylabel()) == ("x (m)", "z (m)")


def test_a_turned_box_is_drawn_where_detection_puts_it():
    scenario = from_dict({"world": {"duration": 1}, "agents": [{"name": "A", "start": [-5, 0, 0], "goal": [-4, 0, 0]}],
                          "obstacles": [{"type": "box", "name": "B", "center": [1, 0, 1], "size": [4, 1, 2], "yaw": 30},
                                        {"type": "plane", "name": "P", "normal": [-1, 0, 0], "point": [6, 0, 0], "size": 4}]})
    ax = plots.paths_figure(plots.Run("r", scenario, simulate(scenario))).axes[0]
    (box,) = [p for p in ax.patches if isinstance(p, Polygon)]
    corners = np.array(box.get_xy())[:4]
    points = np.column_stack([corners[:, 0], np.zeros(4), corners[:, 1]])
    d, _ = detect.box_distance(points, [[1, 0, 1]], [[2, 0.5, 1]], [np.radians(30)])
    assert d == pytest.approx([0, 0, 0, 0], abs=1e-12)  # every drawn corner lies on the box SPD measures
    assert sorted(np.round(np.linalg.norm(np.diff(corners, axis=0, append=corners[:1]), axis=1), 9)) == [2, 2, 4, 4]
    (plane,) = [line for line in ax.lines if line.get_linewidth() == 3]
    assert list(plane.get_xdata()) == [6, 6] and sorted(plane.get_ydata()) == [-2, 2]  # the trace x = 6, 4 m long


def test_coordinates_against_time(ssd):
    axes = plots.coordinates_figure(ssd).axes
    assert [ax.get_ylabel() for ax in axes] == ["x (m)", "y (m)", "z (m)"] and axes[-1].get_xlabel() == "time t (s)"
    for k, ax in enumerate(axes):
        (line,) = lines(ax, "Blue")
        assert np.array_equal(line.get_xdata(), ssd.result.times) and np.array_equal(line.get_ydata(), ssd.result.positions[:, 0, k])


def test_clearance_against_time_with_the_sensor_range(ssd):
    ax = plots.clearance_figure(ssd).axes[0]
    (line,) = lines(ax, "Blue")
    # centre (-2.45, 0, 0) to the Green sphere's surface (centre (2, 0, 0), radius 0.5) at t = 0
    assert line.get_ydata()[0] == pytest.approx(4.45 - 0.5)
    expected = np.linalg.norm(ssd.result.positions[:, 0] - [2, 0, 0], axis=1) - 0.5
    assert np.allclose(line.get_ydata(), expected)
    assert list(lines(ax, "sensor range D = 1.2 m")[0].get_ydata()) == [1.2, 1.2]
    assert list(lines(ax, "contact r = 0.3 m")[0].get_ydata()) == [0.3, 0.3]


def test_overlay_draws_every_run_per_agent(write):
    path = write(SCENE)
    runs = plots.load_runs(path) + [plots.without_field_run(path)]
    (ax,) = [a for a in plots.overlay_figure(runs).axes if a.get_visible()]
    with_field, without = (lines(ax, label)[0] for label in ("scenario", "scenario without field"))
    assert np.allclose(without.get_ydata(), 0)  # straight past the rock without the field
    assert with_field.get_ydata().min() < -0.1  # pushed away from the rock (at +z) with it


def test_files_parse_and_are_the_same_every_time(ssd):
    files = plots.figures([ssd], ("png", "svg"))
    assert sorted(files) == [f"ssd_demo-{kind}.{fmt}" for kind in ("clearance", "coordinates", "paths") for fmt in ("png", "svg")]
    pixels = imread(io.BytesIO(files["ssd_demo-paths.png"]))
    assert pixels.shape[0] > 500 and pixels.shape[1] > 800 and pixels.std() > 0.05
    svg = etree.fromstring(files["ssd_demo-clearance.svg"])
    assert svg.tag == f"{SVG}svg"
    texts = {"".join(t.itertext()).strip() for t in svg.iter(f"{SVG}text")}
    assert {"time t (s)", "d, centre to surface (m)", "Blue", "sensor range D = 1.2 m"} <= texts
    assert plots.figures([ssd], ("png", "svg")) == files


def test_cli_plots_a_scenario_with_and_without_field(write, tmp_path):
    path = write(SCENE)
    result = run_cli("plot", path, "--out", tmp_path / "out", "--without-field", "--format", "svg")
    assert result.returncode == 0, result.stderr
    expected = sorted([f"{stem}-{kind}.svg" for stem in ("scenario", "scenario_without_field") for kind in ("clearance", "coordinates", "paths")]
                      + ["overlay-clearance.svg", "overlay-paths.svg"])
    assert sorted(p.name for p in (tmp_path / "out").iterdir()) == expected
    assert sorted(Path(line).name for line in result.stdout.split()) == expected


def test_cli_plots_a_sweep_folder(write, tmp_path):
    path = write(SCENE)
    assert run_cli("sweep", path, "--set", "obstacles.*.repulsion=5,15", "--out", tmp_path / "sweep", "--format", "x3d").returncode == 0
    result = run_cli("plot", tmp_path / "sweep", "--out", tmp_path / "plots", "--format", "png")
    assert result.returncode == 0, result.stderr
    for name in ("overlay-paths.png", "overlay-clearance.png", "scenario-repulsion_5-paths.png", "scenario-repulsion_15-clearance.png"):
        assert imread(tmp_path / "plots" / name).shape[2] == 4


def test_a_batch_folder_plots_from_any_folder(write, tmp_path):
    """The manifest names its inputs relative to itself: a batch run with relative paths in one
    folder is plotted from another (and after both were moved together)."""
    work, elsewhere = tmp_path / "work", tmp_path / "elsewhere"
    (work / "scenes").mkdir(parents=True), elsewhere.mkdir()
    write(SCENE).rename(work / "scenes" / "a.toml")
    assert run_cli("batch", "scenes", "--out", "out", "--format", "x3d", cwd=work).returncode == 0
    result = run_cli("plot", work / "out", "--out", "plots", "--format", "png", cwd=elsewhere)
    assert result.returncode == 0, result.stderr
    work.rename(tmp_path / "moved")
    again = run_cli("plot", tmp_path / "moved" / "out", "--out", "plots2", "--format", "png", cwd=elsewhere)
    assert again.returncode == 0, again.stderr
    assert sorted(p.name for p in (elsewhere / "plots").iterdir()) == sorted(p.name for p in (elsewhere / "plots2").iterdir())


def test_cli_plot_errors(write, tmp_path):
    path = write(SCENE)
    saved = tmp_path / "saved"
    assert run_cli("simulate", path, "--out", saved).returncode == 0
    for args, message in (([saved / "scenario.npz"], "scenario.npz: a saved result needs --scenario SCENARIO for its obstacles"),
                          ([path, "--format", "jpg"], "--format: expected some of png, svg, got 'jpg'"),
                          ([tmp_path], f"{tmp_path}: no manifest.json: expected a folder written by `vrmlgen batch` or `vrmlgen sweep`")):
        result = run_cli("plot", *args, "--out", tmp_path / "out")
        assert result.returncode == 2 and result.stderr.strip().endswith(message)
    assert not (tmp_path / "out").exists()
    ok = run_cli("plot", saved / "scenario.npz", "--scenario", path, "--out", tmp_path / "out", "--format", "png")
    assert ok.returncode == 0 and (tmp_path / "out" / "scenario-paths.png").stat().st_size > 10_000


def test_a_mesh_is_drawn_by_its_shadow_with_its_hole_open(tmp_path):
    import trimesh

    from vrmlgen.plots.figures import _footprint

    ring = trimesh.creation.torus(major_radius=2, minor_radius=0.5)  # the hole's axis is +Z: turn it to +Y
    ring.apply_transform(trimesh.transformations.rotation_matrix(np.pi / 2, [1, 0, 0]))
    ring.export(tmp_path / "ring.obj")
    scenario = from_dict({"agents": [{"name": "A", "start": [-6, 0, 0], "goal": [-6, 0, 5]}],
                          "obstacles": [{"type": "mesh", "name": "Ring", "file": "ring.obj", "center": [1, 0, 2], "scale": 2}]},
                         source=tmp_path / "s.toml")
    shadow = _footprint(scenario.obstacles[0], 1.0, 2.0).get_path()
    assert shadow.contains_point((1 + 4, 2)) and shadow.contains_point((1, 2 - 4))  # on the ring (radius 2 x scale 2)
    assert not shadow.contains_point((1, 2)) and not shadow.contains_point((1 + 5.5, 2))  # the hole, and beyond the rim
