"""The bundled example scenarios: listed, found by name and copied out.

They travel in the package (`vrmlgen/examples/` once installed, `examples/` in a checkout), with the
meshes and environments they load, so that `vrmlgen export paper_fig10 --out out` works from any folder.
"""

from __future__ import annotations

import re
from pathlib import Path

from ..errors import ScenarioError

ENDINGS = (".toml", ".json", ".yaml", ".yml")  # those `load.PARSERS` reads; here without loading numpy

_HERE = Path(__file__).resolve().parent.parent
FOLDER = next(p for p in (_HERE / "examples", _HERE.parent / "examples") if p.is_dir())


def names() -> list[str]:
    """The bundled examples' names (their file stems), sorted."""
    return sorted(p.stem for p in FOLDER.iterdir() if p.suffix in ENDINGS)


def locate(text) -> Path:
    """What a command line names: an existing file or folder of that name, else for a bare name a
    scenario file of that stem here (`NAME.toml`, ...), else the bundled example of that name."""
    path = Path(text)
    if path.exists() or path.parent != Path("."):
        return path
    here = [path.with_name(f"{path.name}{e}") for e in ENDINGS] if not path.suffix else []
    return next((p for p in here if p.is_file()), None) or find(str(text))


def find(name: str) -> Path:
    """The bundled example `name` (with or without its ending); a ScenarioError if there is none."""
    path = Path(name)
    candidates = [FOLDER / path.name] if path.suffix in ENDINGS else [FOLDER / f"{path.name}{e}" for e in ENDINGS]
    found = next((p for p in candidates if p.is_file()), None)
    if found is None:
        import difflib

        close = difflib.get_close_matches(path.stem, names(), n=1)
        hint = f"did you mean '{close[0]}'?" if close else "`vrmlgen examples` lists them"
        raise ScenarioError(f"no such file, nor a bundled example ({hint})", file=name)
    return found


def summary(name: str, width: int = 90) -> str:
    """The first sentence of an example's header comment, cut to `width` characters at a word."""
    comment = []
    for line in find(name).read_text(encoding="utf-8").splitlines():
        if not line.startswith("#"):
            break
        comment.append(line.lstrip("# ").strip())
    sentence = re.split(r"(?<!Fig)(?<!eqs)(?<!eq)\. (?=[A-Z])", " ".join(comment), maxsplit=1)[0].rstrip(".")
    return sentence if len(sentence) <= width else sentence[: width - 1].rsplit(" ", 1)[0] + "…"


def files() -> dict[str, bytes]:
    """Every bundled file (scenarios, their meshes and environments) by its path inside the examples folder."""
    return {p.relative_to(FOLDER).as_posix(): p.read_bytes() for p in sorted(FOLDER.rglob("*"))
            if p.is_file() and not p.name.startswith((".", "__"))}
