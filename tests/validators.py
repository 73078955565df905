"""Independent checkers for exported worlds: the Web3D X3D XML Schema (lxml) and Castle's tovrmlx3d."""

import os
import shutil
import subprocess
from functools import cache
from pathlib import Path

import pytest
from lxml import etree

SCHEMAS = Path(__file__).parent / "data" / "x3d-schemas"


@cache
def x3d_schema(version: str) -> etree.XMLSchema:
    parser = etree.XMLParser(no_network=True, load_dtd=False)
    return etree.XMLSchema(etree.parse(str(SCHEMAS / f"x3d-{version}.xsd"), parser))


def xsd_errors(path) -> list[str]:
    """Schema violations of an .x3d file, validated against the schema its X3D@version names."""
    doc = etree.parse(str(path), etree.XMLParser(no_network=True, load_dtd=False, resolve_entities=False))
    version = doc.getroot().get("version")
    schema = x3d_schema("3.3" if version.startswith("3.") else version)
    schema.validate(doc)
    return [f"{e.line}: {e.message}" for e in schema.error_log]


def require_tool(name: str) -> str:
    """The tool's path; a skip outside CI, a failure in CI (which installs it)."""
    path = shutil.which(name)
    if path is None:
        if os.environ.get("CI"):
            pytest.fail(f"{name} is not installed (.ci/run installs it)")
        pytest.skip(f"{name} is not installed")
    return path


def castle_messages(path) -> tuple[int, str]:
    """Parse with Castle's tovrmlx3d: (exit code, stderr). It exits 0 on most errors, so stderr counts."""
    tool = require_tool("tovrmlx3d")
    done = subprocess.run([tool, str(path)], capture_output=True, text=True, timeout=120)
    return done.returncode, done.stderr
