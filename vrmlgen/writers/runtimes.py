"""The viewer runtimes packaged with vrmlgen (`vrmlgen/runtimes/`): X3DOM inlined into a page,
X_ITE written beside it (it imports its components as modules relative to its own script)."""

from __future__ import annotations

from pathlib import Path

FOLDER = Path(__file__).resolve().parent.parent / "runtimes"
X3DOM_JS, X3DOM_CSS = FOLDER / "x3dom" / "x3dom.js", FOLDER / "x3dom" / "x3dom.css"
X_ITE = FOLDER / "x_ite"
X_ITE_BESIDE = "x_ite"  # the folder beside a self-contained X_ITE page
X_ITE_SCRIPT = f"{X_ITE_BESIDE}/x_ite.min.js"


def x_ite_files() -> dict[str, bytes]:
    """`{path relative to the page: bytes}` of the X_ITE runtime a self-contained page loads."""
    return {f"{X_ITE_BESIDE}/{p.relative_to(X_ITE).as_posix()}": p.read_bytes() for p in sorted(X_ITE.rglob("*")) if p.is_file()}
