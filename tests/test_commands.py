"""Every shell command of the README and the docs, run as a new user runs it: from a folder outside
the clone, against a plain (non-editable) install of the package.

A ```sh block runs line by line in a fresh folder per page, in the page's order (later commands use
what earlier ones wrote), then the page's ```python blocks run there too. A block that cannot run
here says why in an HTML comment just above it: `<!-- not run by the tests: REASON -->`. `pip
install` lines are what the fixture does.
"""

from __future__ import annotations

import json
import os
import re
import shlex
import shutil
import subprocess
import sys

import cv2
import pytest

from . import markers_synth as S
from .support import ROOT

PAGES = ["README.md", *sorted(p.relative_to(ROOT).as_posix() for p in (ROOT / "docs").glob("*.md"))]
BLOCK = re.compile(r"(?:<!-- not run by the tests: (?P<why>[^>]+?) -->\n)?```(?P<kind>sh|python)\n(?P<body>.*?)```", re.S)
DONE_HERE = ("pip install .", "pip install .[plot]", "sh tests/setup.sh", "python -m pytest")  # by the fixture, or this run


def commands(page: str) -> list[list[str]]:
    """The page's commands to run, as argument lists (`&&` and lines split, comments cut), its
    Python blocks after them as `python -c BLOCK`."""
    found = []
    for block in BLOCK.finditer((ROOT / page).read_text(encoding="utf-8")):
        if block["why"]:
            continue
        if block["kind"] == "python":
            found.append(["python", "-c", block["body"]])
            continue
        for line in block["body"].splitlines():
            words = shlex.split(line, comments=True)
            while words:
                command, words = (words[:words.index("&&")], words[words.index("&&") + 1:]) if "&&" in words else (words, [])
                if " ".join(command) in DONE_HERE:
                    continue
                assert command[0] == "vrmlgen", f"{page}: a command the test does not know how to run: {command}"
                found.append(command)
    return sorted(found, key=lambda command: command[0] == "python")  # stable: the shell's first, each in page order


@pytest.fixture(scope="module")
def installed(tmp_path_factory):
    """An environment whose `vrmlgen` is a plain install of a copy of the tree (not the checkout)."""
    tree, site = tmp_path_factory.mktemp("tree"), tmp_path_factory.mktemp("site")
    shutil.copytree(ROOT, tree, dirs_exist_ok=True, ignore=shutil.ignore_patterns(".git", "node_modules", "__pycache__", "*.egg-info", "build"))
    subprocess.run([sys.executable, "-m", "pip", "install", "-q", "--no-deps", "--no-build-isolation", "--no-index", "--target", site, tree],
                   check=True, capture_output=True)
    shutil.rmtree(tree)
    env = dict(os.environ, PYTHONPATH=str(site), PATH=f"{site / 'bin'}{os.pathsep}{os.environ['PATH']}", PYTHONDONTWRITEBYTECODE="1")
    where = subprocess.run(["vrmlgen", "examples"], cwd=site, env=env, capture_output=True, text=True, check=True)
    found = subprocess.run([sys.executable, "-c", "import vrmlgen.scenario.examples as e; print(e.FOLDER)"], cwd=site.parent, env=env,
                           capture_output=True, text=True, check=True).stdout.strip()
    assert found.startswith(str(site)) and "paper_fig10" in where.stdout, "the commands must run the installed copy"
    return env


def marker_photos(folder) -> None:
    """What markers.md's reader brings: `shots/` (photos of the printed board) and `photo.jpg` (the
    SPD marker, 0.1 m, seen by the same camera)."""
    from vrmlgen.markers.board import Board

    K = S.camera_matrix(fx=1105.0, fy=1098.0, cx=631.0, cy=372.0)
    grid, width = S.charuco_grid(Board())
    (folder / "shots").mkdir()
    places = ((-0.1, -0.06), (0.1, -0.06), (-0.1, 0.06), (0.1, 0.06), (0, 0), (0, -0.07), (0, 0.07), (-0.12, 0), (0.12, 0))
    for k, (axis, offset) in enumerate((a, o) for o in places for a in (30, 210)):
        R, t = S.pose(0.42, 40, axis, 15 * (k % 3 - 1) + 180 * (k % 2), offset=offset)
        cv2.imwrite(str(folder / "shots" / f"view{k:02d}.png"), S.render([(grid, width, R, t)], K, seed=k))
    cv2.imwrite(str(folder / "photo.jpg"), S.render([S.marker(1, 0.1, *S.pose(0.7, 30, 20, 0))], K), [cv2.IMWRITE_JPEG_QUALITY, 95])


@pytest.mark.parametrize("page", [p for p in PAGES if commands(p)])
def test_every_command_of_the_page_runs_outside_the_clone(page, installed, tmp_path):
    if page == "docs/markers.md":
        marker_photos(tmp_path)
    for command in commands(page):
        command = [sys.executable, *command[1:]] if command[0] == "python" else command
        done = subprocess.run(command, cwd=tmp_path, env=installed, capture_output=True, text=True)
        assert done.returncode == 0 and "Traceback" not in done.stderr, f"{page}: {shlex.join(command)}\n{done.stdout[-2000:]}\n{done.stderr[-2000:]}"
    if page == "docs/markers.md":
        seen = json.loads(subprocess.run(shlex.split("vrmlgen marker detect photo.jpg --camera camera.json --size 0.1 --json"),
                                         cwd=tmp_path, env=installed, capture_output=True, text=True).stdout)
        assert [m["id"] for m in seen["frames"][0]["markers"]] == [1], "the calibrated camera finds the SPD marker"


def test_docs_install_the_project_never_a_namesake_from_a_registry():
    for page in PAGES:
        for block in BLOCK.finditer((ROOT / page).read_text(encoding="utf-8")):
            for line in block["body"].splitlines():
                if line.startswith("pip install"):  # never a package of that name from a registry
                    assert re.fullmatch(r"pip install ('\.\[\w+\]'|\.|pyrvo|x3d|jupedsim)( .*)?", line.split("#")[0].strip()), f"{page}: {line}"
    for source in (ROOT / "vrmlgen").rglob("*.py"):  # nor do the messages and help texts
        assert not re.search(r"pip install '?vrmlgen", source.read_text(encoding="utf-8")), source
