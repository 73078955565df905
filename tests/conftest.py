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


# The files that take longest (minutes each, measured), started first: xdist hands out a file at a
# time in collection order (`--no-loadscope-reorder`: not by their number of tests), and a long
# file started last would leave the other worker idle
LONGEST_FIRST = ("test_viewers.py", "test_commands.py", "test_batch.py", "test_crowds.py", "test_properties.py", "test_export.py")


def pytest_collection_modifyitems(items):
    rank = {name: k for k, name in enumerate(LONGEST_FIRST)}
    items.sort(key=lambda item: rank.get(item.path.name, len(LONGEST_FIRST)))  # stable: each file's tests keep their order
