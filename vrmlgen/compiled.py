"""numba's `njit` for the package's compiled loops, whose cache (`cache=True`) is
kept in the user's cache folder, `$XDG_CACHE_HOME/vrmlgen/numba` (else `~/.cache/vrmlgen/numba`),
unless NUMBA_CACHE_DIR names one: numba's default, beside the installed package, would outlive an
uninstall as a stray `vrmlgen` folder that shadows the package installed next."""

from __future__ import annotations

import contextlib
import os
from pathlib import Path

import numba
from numba.core import config


def cache_folder() -> Path:
    """Where the compiled loops are cached."""
    if config.CACHE_DIR:
        return Path(config.CACHE_DIR)
    return Path(os.environ.get("XDG_CACHE_HOME") or Path("~/.cache").expanduser()) / "vrmlgen" / "numba"


@contextlib.contextmanager
def _caching_here():
    """numba's cache folder set to `cache_folder()` while a loop is decorated (numba picks it then)."""
    before = config.CACHE_DIR
    config.CACHE_DIR = str(cache_folder())
    try:
        yield
    finally:
        config.CACHE_DIR = before


def njit(**options):
    """`numba.njit(**options)`, cached in `cache_folder()`."""
    def decorate(function):
        with _caching_here():
            return numba.njit(**options)(function)
    return decorate
