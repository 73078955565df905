"""What a plain (non-editable) install carries: every package of the source tree and its data."""

import fnmatch
import tomllib

from .support import ROOT


def test_every_package_of_the_tree_is_installed():
    config = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]
    listed = set(config["packages"])
    found = {".".join(p.parent.relative_to(ROOT).parts) for p in (ROOT / "vrmlgen").rglob("__init__.py")}
    assert found <= listed, f"packages missing from pyproject.toml: {sorted(found - listed)}"
    for package in listed - found:  # a data package: its folder and files are declared
        folder = ROOT / config["package-dir"][package]
        assert folder.is_dir() and config["package-data"][package]


def test_the_viewer_runtimes_are_package_data():
    patterns = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]["package-data"]["vrmlgen"]
    files = [p.relative_to(ROOT / "vrmlgen").as_posix() for p in (ROOT / "vrmlgen" / "runtimes").rglob("*") if p.is_file()]
    assert files and all(any(fnmatch.fnmatchcase(f, pattern) and f.count("/") == pattern.count("/") for pattern in patterns) for f in files)
