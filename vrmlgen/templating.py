"""The Jinja environment over `templates/`: beside the package in a checkout, inside it once installed."""

from __future__ import annotations

from functools import cache
from pathlib import Path

_HERE = Path(__file__).resolve().parent
FOLDER = next(p for p in (_HERE / "templates", _HERE.parent / "templates") if p.is_dir())


@cache
def environment():
    import jinja2

    return jinja2.Environment(loader=jinja2.FileSystemLoader(str(FOLDER)), autoescape=False, keep_trailing_newline=True,
                              trim_blocks=True, lstrip_blocks=True, undefined=jinja2.StrictUndefined)


def render(name: str, **context) -> str:
    return environment().get_template(name).render(**context)
