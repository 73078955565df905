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


def test_readme_python_tour_runs(tmp_path, monkeypatch):
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    code = text.split("```python\n", 1)[1].split("```", 1)[0]
    monkeypatch.chdir(tmp_path)  # the tour names a bundled example, from any folder
    exec(compile(code, "README.md", "exec"), {"print": lambda *a: None})
    assert (tmp_path / "fig10.x3d").stat().st_size > 0 and (tmp_path / "fig10.npz").exists()


def test_world_shows_itself_in_a_notebook():
    from lxml import html

    import vrmlgen

    scenario = vrmlgen.load_scenario(ROOT / "examples" / "ssd_demo.toml")
    frame = html.fragment_fromstring(vrmlgen.build_world(scenario, vrmlgen.simulate(scenario))._repr_html_())
    page = html.fromstring(frame.get("srcdoc"))
    assert frame.tag == "iframe" and page.xpath("//x3d//transform[@def='Blue']")
