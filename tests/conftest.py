from pathlib import Path

import pytest


@pytest.fixture
def write(tmp_path):
    """Write a scenario file into the test's folder and return its path."""

    def _write(text: str, name: str = "scenario.toml") -> Path:
        path = tmp_path / name
        path.write_text(text, encoding="utf-8")
        return path

    return _write
