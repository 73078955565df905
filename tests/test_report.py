"""`vrmlgen reproduce`: the report's numbers against hand-computed values and independent runs."""

import re

import pytest
from matplotlib.image import imread

import vrmlgen
from vrmlgen import plots, report, sweep
from vrmlgen.scenario.load import read_data

from .support import EXAMPLES, run_cli


@pytest.fixture(scope="module")
def written(tmp_path_factory):
    out = tmp_path_factory.mktemp("report")
    result = run_cli("reproduce", "--out", out)
    assert result.returncode == 0, result.stderr
    assert result.stderr == ""  # no progress bar in a pipe
    return out, (out / "report.md").read_text(encoding="utf-8")


def tables(text):
    """Every Markdown table as rows of cells (header and rule left out), split on unescaped pipes."""
    found, rows = [], None
    for line in text.splitlines() + [""]:
        if line.startswith("|"):
            rows = (rows or []) + [[c.strip() for c in re.split(r"(?<!\\)\|", line.strip())[1:-1]]]
        elif rows:
            found.append(rows[2:])
            rows = None
    return found


def table_after(text, heading):
    return tables(text.split(heading, 1)[1])[0]


def test_table_v_recomputed_with_eq_5(written):
    rows = table_after(written[1], "## Table V")
    # sqrt(14.08²), sqrt(2²), sqrt(1.4² + 2.1²) = 2.5239 against the printed 67, 2, 4.4
    assert [(r[3], r[4], r[5]) for r in rows] == [("14.08", "67", "**differs**"), ("2", "2", "matches"), ("2.524", "4.4", "**differs**")]


def test_vector_lengths_and_unit_vectors_of_a1_to_d1(written):
    text = written[1]
    norms, units = tables(text.split("## The vector V", 1)[1])[:2]
    # by hand: sqrt(59.77² + 11.71²), sqrt(67.88² + 4.08²), sqrt(4.05² + 26.29²), sqrt(6.92² + 26.43²)
    assert [(r[0], r[4], r[5], r[6]) for r in norms] == [("A1", "60.9063", "60.9063", "matches"), ("B1", "68.0025", "68", "matches"),
                                                         ("C1", "26.6001", "26.6", "matches"), ("D1", "27.3209", "27.155", "**differs**")]
    simulated = {m.name: m for m in vrmlgen.simulate(vrmlgen.load_scenario(EXAMPLES / "paper_fig10.toml")).metrics}
    for row in norms:  # the simulated agents stop within the 0.05 m arrival tolerance of the paper's end positions
        assert float(row[7]) == pytest.approx(simulated[row[0]].V_norm, abs=5e-5) and abs(float(row[7]) - float(row[4])) < 0.05
    assert units[0][1:4] == ["(-0.98134, 0.00000, 0.19226)", "(0.98134, 0, 0.19226)", "**sign dropped**, matches, matches"]
    assert units[3][1] == "(-0.25329, 0.00000, -0.96739)" and units[3][3] == "**differs**, matches, **differs**"
    assert [r[4] for r in units] == ["-0.78908", "0.93820", "1.14060", "-1.22068"]  # e.g. A1: -0.98134 + 0.19226
    assert [r[6] for r in units] == ["**differs**", "**differs**", "last digit", "**differs**"]
    assert {r[7] for r in units} == {"1.00000"}
    assert "components add to 1 is false for A1, B1, C1, D1" in text


def test_the_repulsive_sweep_agrees_with_the_example_files(written):
    text = written[1]
    rows, verdicts = tables(text.split("## Fig. 12", 1)[1])[:2]
    for k in (5, 10, 15):  # the sweep's variants of paper_fig10 against the bundled repulsive_sweep_k files
        a1 = next(m for m in vrmlgen.simulate(vrmlgen.load_scenario(EXAMPLES / f"repulsive_sweep_{k}.toml")).metrics if m.name == "A1")
        (row,) = [r for r in rows if r[:2] == ["A1", str(k)]]
        assert (float(row[2]), float(row[3])) == (min(a1.min_clearance["obstacles"].values()), a1.path_length)
    gaps = [float(r[2]) for r in rows if r[0] == "A1"]
    assert gaps == sorted(gaps) and verdicts[0] == ["A1", "yes", "yes", "holds"]


def test_with_and_without_the_field(written):
    rows = table_after(written[1], "## Fig. 13")
    a1 = rows[0]
    assert a1[0] == "A1" and float(a1[3]) > 0.3 and float(a1[6]) < 1e-3 and a1[8] == "yes"
    assert float(a1[5]) < float(a1[2])  # the straight path is the shorter one


def test_detection_demos_at_the_times_they_occur(written):
    spd, ssd = tables(written[1].split("## Tables I and II", 1)[1])
    # SPD: from x = -2 at 0.6 m/s the 0.6 m sensor reaches the face x = 1.5 at x = 0.9, t = 2.9 / 0.6
    assert spd[1][2].startswith(f"{2.9 / 0.6:.4f} ") and spd[1][4] == "#ffff00 (spd_color)"
    # SSD: from x = -2.45 at 0.8 m/s, |C2 - C1| = 1.2 + 0.5 at x = 0.3, t = 2.75 / 0.8
    assert ssd[1][2].startswith(f"{2.75 / 0.8:.4f} ") and ssd[1][4] == "#9933cc (ssd_color)"
    assert [r[4] for r in spd] == ["#3366ff (own)", "#ffff00 (spd_color)", "#ffff00 (spd_color)"]
    assert {r[5] for r in spd + ssd} == {"yes"}


def test_the_demo_times_follow_the_scenario(tmp_path):
    path = EXAMPLES / "spd_demo.toml"
    scenario = sweep.build(sweep.changed(read_data(path), path, [("agents.0.max_speed", 0.3)]), path)
    scenes = report.demo_scenes(plots.Run("slow", scenario, vrmlgen.simulate(scenario)))
    assert scenes["crossing"] == pytest.approx(2.9 / 0.3, abs=1e-6)


def test_every_figure_of_the_report_is_there(written):
    out, text = written
    names = re.findall(r"!\[[^\]]+\]\(([^)]+)\)", text)
    assert len(names) == 6 and sorted(names) == sorted(p.name for p in out.glob("*.png"))
    for name in names:
        assert imread(out / name).shape[0] > 300


@pytest.mark.parametrize("computed, printed, verdict", [
    (68.0025, "68", "matches"), (60.90627, "60.9063", "matches"), (-0.98134, "0.98134", "**sign dropped**"),
    (1.140597, "1.14059", "last digit"), (27.3209, "27.155", "**differs**"), (14.08, "67", "**differs**"), (-0.0, "0", "matches")])
def test_compare_at_the_printed_precision(computed, printed, verdict):
    assert report.compare(computed, printed) == verdict


def test_reproduce_needs_the_papers_scenarios(tmp_path):
    result = run_cli("reproduce", "--out", tmp_path / "out", "--examples", tmp_path)
    assert result.returncode == 2 and "expected the paper's scenarios paper_fig10.toml" in result.stderr
    assert not (tmp_path / "out").exists()
