"""The docs stay true to the code."""

import subprocess
import sys

from vrmlgen.scenario import reference

from .support import ROOT


def test_scenario_reference_is_generated_from_the_model():
    text = (ROOT / "docs" / "scenario.md").read_text(encoding="utf-8")
    block = text.split(reference.BEGIN, 1)[1].split(reference.END, 1)[0]
    assert block.strip() == reference.render().strip()


def test_help_does_not_load_numpy():
    code = "import sys, vrmlgen.cli; print(sorted(m for m in ('numpy', 'scipy', 'trimesh', 'jinja2') if m in sys.modules))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]"
