"""What a plain (non-editable) install carries: every package of the source tree and its data."""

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
