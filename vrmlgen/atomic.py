"""Atomic writes: a file appears whole under its final name or not at all."""

from __future__ import annotations

import os
import re
import tempfile
from pathlib import Path


_UMASK = os.umask(0)
os.umask(_UMASK)
_FILE_MODE = 0o666 & ~_UMASK


def write_files(files: dict) -> None:
    """Write `{path: bytes, str or writer}`: every file goes to a temporary name first, then all are
    renamed; on any error none is renamed and no temporary file is left. A writer is a function
    called with the temporary file (open for binary writing) that writes the content itself, so
    that large content streams to disk instead of being held whole."""
    staged = []
    try:
        for path, data in files.items():
            path = Path(path)
            path.parent.mkdir(parents=True, exist_ok=True)
            fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
            staged.append((tmp, path))
            os.chmod(tmp, _FILE_MODE)
            with os.fdopen(fd, "wb") as out:
                if callable(data):
                    data(out)
                else:
                    out.write(data.encode("utf-8") if isinstance(data, str) else data)
        for tmp, path in staged:
            os.replace(tmp, path)
    finally:
        for tmp, _ in staged:
            if os.path.exists(tmp):
                os.unlink(tmp)


def write_bytes(path, data) -> None:
    write_files({path: data})


def safe_stem(name: str) -> str:
    """A file stem from a user's name that stays inside its folder: no separators, no leading dot."""
    stem = re.sub(r"[^A-Za-z0-9._-]+", "_", name).lstrip(".")
    return stem or "scenario"
