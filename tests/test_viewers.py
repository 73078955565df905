"""The generated worlds in real viewers: X_ITE 15.0.1 and X3DOM 1.8.3 in headless Chromium.

tests/viewers/probe.mjs does the browser side (see its header): it loads a world into X_ITE under
a fake clock and reads fields back through the SAI at chosen times, or loads a generated page
as it is and drives its player (window.vrmlgen, the #vrmlgen-slider). One probe run (one browser
launch) per file, shared by the tests of this module. The truth is the simulation itself:
positions are compared with the simulated trajectory interpolated at the exact world time that
the viewer reports, colours with the detection state the simulation recorded.

Needs node, /usr/bin/chromium and tests/viewers/node_modules (sh tests/viewers/install.sh);
without them the tests are skipped, except under CI (environment variable CI set), where .ci/run
installs them and their absence is a failure.
"""

from __future__ import annotations

import functools
import json
import math
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import vrmlgen
from vrmlgen.writers import export
from vrmlgen.world import palette
from vrmlgen.world.build import GLOBAL_NAMES, build_world
from vrmlgen.world.names import Namer

from .support import EXAMPLES, ROOT, run_cli

VIEWERS = ROOT / "tests" / "viewers"
PROBE = VIEWERS / "probe.mjs"
CHROMIUM = Path("/usr/bin/chromium")
PACKAGES = json.loads((VIEWERS / "package.json").read_text())["dependencies"]  # pinned versions

POSITION_TOLERANCE = 2e-3  # m: keyframes are reduced within 1 mm
CROWD_POSITION_TOLERANCE = 0.011  # m: a crowd's within 1 cm, its page's tracks quantised to 1 mm (off by 0.9 mm at most)
COLOUR_TOLERANCE = 2e-3  # colours are written with 4 decimals; ColorInterpolator works in HSV
HEADING_TOLERANCE = math.radians(1.0)  # heading keys are reduced within 0.5 degrees
STATE_MARGIN = 0.05  # s: colours are only compared where the detection state is constant this long
MIN_COVERAGE = 0.05  # fraction of the screenshot that is not background: the picture is not blank


def _missing() -> list[str]:
    missing = []
    if shutil.which("node") is None:
        missing.append("node")
    if not CHROMIUM.is_file():
        missing.append(str(CHROMIUM))
    stale = []
    for package, version in PACKAGES.items():
        meta = VIEWERS / "node_modules" / package / "package.json"
        if not meta.is_file() or json.loads(meta.read_text()).get("version") != version:
            stale.append(f"{package} {version}")
    if stale:
        missing.append(f"tests/viewers/node_modules with {', '.join(stale)} (sh tests/viewers/install.sh)")
    return missing


MISSING = _missing()


@pytest.fixture(autouse=True)
def _viewer_tools():
    if MISSING:
        reason = "viewer tests need " + ", ".join(MISSING)
        if os.environ.get("CI"):
            pytest.fail(f"{reason}: .ci/run installs them, so under CI they must be present")
        pytest.skip(reason)


# ------------------------------------------------------------------------------------------------
# the simulations and their truth


@functools.lru_cache(maxsize=None)
def simulated(example: str):
    scenario = vrmlgen.load_scenario(EXAMPLES / f"{example}.toml")
    return scenario, vrmlgen.simulate(scenario)


def agent_defs(scenario) -> list[str]:
    """The agents' Transform DEFs, named as build_world names them."""
    namer = Namer(GLOBAL_NAMES)
    return [namer.base(a.name) for a in scenario.agents]


def sim_position(result, a: int, t: float) -> np.ndarray:
    return np.array([np.interp(t, result.times, result.positions[:, a, k]) for k in range(3)])


def sim_heading(result, a: int, t: float) -> float:
    return float(np.interp(t, result.times, np.unwrap(result.headings[:, a])))


def expected_colour(scenario, result, a: int, t: float):
    """The colour the simulation gives agent a at time t, or None when its detection state changes
    within STATE_MARGIN of t (between two simulation frames the state is not defined)."""
    states = palette.detection_states(result)[:, a]
    lo = max(int(np.searchsorted(result.times, t - STATE_MARGIN, "right")) - 1, 0)
    hi = max(int(np.searchsorted(result.times, t + STATE_MARGIN, "right")) - 1, 0)
    window = states[lo:hi + 1]
    if (window != window[0]).any():
        return None
    return np.array([scenario.agents[a].color, *palette.detection_colors(scenario)][int(window[0])], float)


def detection_name(scenario, a: int, colour) -> str:
    spd, ssd, agent = palette.detection_colors(scenario)
    for name, c in (("its own colour", scenario.agents[a].color), ("SPD colour", spd), ("SSD colour", ssd), ("agent colour", agent)):
        if np.allclose(colour, c, atol=COLOUR_TOLERANCE):
            return name
    return "an unexpected colour"


# ------------------------------------------------------------------------------------------------
# probe runs (cached: one browser launch per file)


class ProbeError(Exception):
    pass


def run_probe(*args) -> dict:
    try:
        proc = subprocess.run(["node", str(PROBE), *map(str, args)], capture_output=True, text=True, timeout=300, cwd=VIEWERS)
    except subprocess.TimeoutExpired as error:
        raise ProbeError(f"probe timed out: {error}") from None
    if proc.returncode != 0:
        raise ProbeError(f"probe exit {proc.returncode}\nstderr: {proc.stderr[-3000:]}\nstdout: {proc.stdout[-3000:]}")
    return json.loads(proc.stdout)


@pytest.fixture(scope="session")
def outdir(tmp_path_factory):
    return tmp_path_factory.mktemp("viewers")


_runs: dict = {}


def probed(key, make):
    """One probe run per key for the whole session."""
    if key not in _runs:
        try:
            _runs[key] = make()
        except ProbeError as error:
            _runs[key] = error
    if isinstance(_runs[key], ProbeError):
        pytest.fail(str(_runs[key]))
    return _runs[key]


def export_world(outdir, example: str, colors: str, ending: str) -> Path:
    scenario, result = simulated(example)
    path = outdir / f"{example}-{colors}{ending}"
    if not path.exists():
        export(build_world(scenario, result, colors=colors), path)
    return path


# World times (s after CLOCK's start) read from the worlds in X_ITE. fig10: A1 detects Rock1 (SSD)
# 8.55-11.15 s, A1 and D1 each other 14.2-15.15 s, A1 Block1 (SPD) 28.05-31.9 s; 75 s is 15 s
# into the second loop.
# A grid every 2 s adds position/heading checks all along the run.
FIG10_TIMES = sorted([0.5, 7.3, 9.5, 10.1, 14.8, 21.1, 30.0, 40.0, 75.0] + [round(0.37 + 2 * k, 2) for k in range(30)])


def demo_times(example: str) -> list[float]:
    """Just before and just after the simulated detection start, and some context."""
    _, result = simulated(example)
    start = next(e.time for e in result.events if e.kind == "detect_start")
    return [0.5, start - 0.3, start - STATE_MARGIN - 0.02, start + STATE_MARGIN + 0.02, start + 0.3, float(result.times[-1]) - 0.5]


XITE_WORLDS = [("paper_fig10", "baked", ".wrl"), ("paper_fig10", "baked", ".x3d"), ("paper_fig10", "live", ".wrl"),
               ("paper_fig10", "live", ".x3d"), ("spd_demo", "live", ".x3d"), ("ssd_demo", "live", ".wrl")]
XITE_IDS = [f"{e}-{c}{x}" for e, c, x in XITE_WORLDS]


def xite_world(outdir, example: str, colors: str, ending: str) -> dict:
    def make():
        scenario, _ = simulated(example)
        path = export_world(outdir, example, colors, ending)
        defs = agent_defs(scenario)
        fields = [f"{d}.translation" for d in defs] + [f"{d}_MAT.diffuseColor" for d in defs] + [f"{d}_BODY.rotation" for d in defs]
        times = FIG10_TIMES if example == "paper_fig10" else demo_times(example)
        return run_probe("xite", path, "--origin", "start", "--at", ",".join(map(str, times)), "--field", ",".join(fields),
                         "--screenshot", path.with_suffix(path.suffix + ".png"))
    return probed(("xite", example, colors, ending), make)


PAGE_TIMES = [0.5, 9.5, 14.8, 30.0, 45.0]
SLIDER_TIMES = [21.1, 10.1]
CLICK_FRACTIONS = [0.25, 0.75]
PAGES = [("paper_fig10", "baked", ".html"), ("paper_fig10", "baked", ".xite.html"), ("paper_fig10", "live", ".xite.html")]


def page(outdir, example: str, colors: str, ending: str) -> dict:
    def make():
        scenario, _ = simulated(example)
        path = export_world(outdir, example, colors, ending)
        defs = agent_defs(scenario)
        fields = [f"{d}.translation" for d in defs] + [f"{d}_MAT.diffuseColor" for d in defs]
        return run_probe("page", path, "--at", ",".join(map(str, PAGE_TIMES)), "--slider", ",".join(map(str, SLIDER_TIMES)),
                         "--click", ",".join(map(str, CLICK_FRACTIONS)), "--field", ",".join(fields),
                         "--screenshot", path.with_suffix(path.suffix + ".png"), "--timeout", "30")
    return probed(("page", example, colors, ending), make)


# ------------------------------------------------------------------------------------------------
# checks shared by the tests


def assert_loaded(run: dict, viewer: str):
    assert run.get("loaded"), (f"{Path(run['file']).name} did not load in {viewer}: {run.get('loadError')}\n"
                               f"console errors: {json.dumps(run['console']['errors'], indent=1)}")
    assert run["viewer"] == viewer


def assert_clean_console(run: dict):
    console = run["console"]
    assert not console["errors"] and not console["warnings"], (
        f"{Path(run['file']).name}: console errors {json.dumps(console['errors'], indent=1)}, "
        f"warnings {json.dumps(console['warnings'], indent=1)}")
    assert not run["requests"]["aborted"], f"requests outside 127.0.0.1 that were not viewer libraries: {run['requests']['aborted']}"


def assert_not_blank(run: dict):
    pixels = run.get("pixels")
    assert pixels, "no screenshot"
    assert pixels["nonBackground"] >= MIN_COVERAGE, f"screenshot {run.get('screenshot')} is (nearly) blank: {pixels}"


def world_time(sample: dict, duration: float) -> float:
    """The world time that the interpolators were fed: CLOCK's fraction, checked against its
    start time and the frame time (looping)."""
    clock = sample["clock"]
    t = clock["fraction_changed"] * duration
    since = (clock["time"] - clock["startTime"]) % duration
    assert min(abs(since - t), duration - abs(since - t)) < 1e-3, f"CLOCK fraction {t} s vs {since} s since its startTime"
    return t


def check_positions(scenario, result, defs, samples, time_of) -> int:
    errors, checked = [], 0
    for sample in samples:
        t = time_of(sample)
        for a, d in enumerate(defs):
            got = np.array(sample["fields"][f"{d}.translation"])
            want = sim_position(result, a, t)
            checked += 1
            if np.linalg.norm(got - want) > POSITION_TOLERANCE:
                errors.append(f"t={t:.4f}s {d}.translation {got.round(4).tolist()} != simulated {want.round(4).tolist()} "
                              f"({np.linalg.norm(got - want) * 1000:.1f} mm)")
    assert not errors, "\n".join(errors)
    return checked


def check_colours(scenario, result, defs, samples, time_of) -> list:
    """Compare every agent's Material colour with the simulated state; returns the states seen."""
    errors, seen = [], []
    for sample in samples:
        t = time_of(sample)
        for a, d in enumerate(defs):
            got = np.array(sample["fields"][f"{d}_MAT.diffuseColor"])
            want = expected_colour(scenario, result, a, t)
            if want is None:
                continue
            seen.append((d, t, detection_name(scenario, a, want)))
            if not np.allclose(got, want, atol=COLOUR_TOLERANCE):
                errors.append(f"t={t:.4f}s {d}_MAT.diffuseColor {got.round(4).tolist()} ({detection_name(scenario, a, got)}) "
                              f"!= simulated {want.tolist()} ({detection_name(scenario, a, want)})")
    assert not errors, "\n".join(errors)
    return seen


# ------------------------------------------------------------------------------------------------
# X_ITE with the .wrl / .x3d files


@pytest.mark.parametrize("world", XITE_WORLDS, ids=XITE_IDS)
def test_xite_loads_the_world_without_console_messages(outdir, world):
    run = xite_world(outdir, *world)
    assert_loaded(run, f"X_ITE {PACKAGES['x_ite']}")
    assert_clean_console(run)
    assert_not_blank(run)
    assert not any(s["errors"] for s in run["samples"]), [s["errors"] for s in run["samples"]]


@pytest.mark.parametrize("world", XITE_WORLDS, ids=XITE_IDS)
def test_xite_clock_starts_when_the_world_opens(outdir, world):
    """CLOCK_START restarts CLOCK at load (X_ITE phases a startTime-0 TimeSensor on the epoch; the
    fake clock's odd anchor would show that as a 7.8+ s offset)."""
    run = xite_world(outdir, *world)
    assert_loaded(run, f"X_ITE {PACKAGES['x_ite']}")
    scenario, result = simulated(world[0])
    duration = float(result.times[-1])
    clock = run["samples"][0]["clock"]
    assert clock["startTime"] > 0, f"CLOCK was not restarted at load (CLOCK_START): {clock}"
    assert clock["cycleInterval"] == pytest.approx(duration) and clock["loop"] and clock["isActive"]
    assert 0 < clock["stopTime"] <= clock["startTime"], clock
    assert -0.05 <= clock["startTime"] - run["loadTime"] <= 0.25, f"CLOCK started {clock['startTime'] - run['loadTime']:.3f} s after the load"
    for sample in run["samples"]:
        t = world_time(sample, duration)
        assert abs(t - sample["t"] % duration) < 0.05, f"world time {t} s at {sample['t']} s after CLOCK's start"


@pytest.mark.parametrize("world", XITE_WORLDS, ids=XITE_IDS)
def test_xite_agents_are_where_the_simulation_puts_them(outdir, world):
    run = xite_world(outdir, *world)
    assert_loaded(run, f"X_ITE {PACKAGES['x_ite']}")
    scenario, result = simulated(world[0])
    duration = float(result.times[-1])
    checked = check_positions(scenario, result, agent_defs(scenario), run["samples"], lambda s: world_time(s, duration))
    assert checked == len(run["samples"]) * len(scenario.agents)


@pytest.mark.parametrize("ending", [".wrz", ".x3dz", ".x3dvz"])
def test_xite_plays_the_gzip_formats(outdir, ending):
    scenario, result = simulated("paper_fig10")
    path = export_world(outdir, "paper_fig10", "baked", ending)
    run = run_probe("xite", path, "--origin", "start", "--at", "0.5,9.5,30", "--field", ",".join(f"{d}.translation" for d in agent_defs(scenario)))
    assert_loaded(run, f"X_ITE {PACKAGES['x_ite']}")
    assert_clean_console(run)
    duration = float(result.times[-1])
    assert check_positions(scenario, result, agent_defs(scenario), run["samples"], lambda s: world_time(s, duration)) == 3 * len(scenario.agents)


@pytest.mark.parametrize("world", XITE_WORLDS, ids=XITE_IDS)
def test_xite_agent_colours_follow_the_detections(outdir, world):
    """Baked: the step ColorInterpolators; live: the agents' sensor Scripts run by X_ITE."""
    run = xite_world(outdir, *world)
    assert_loaded(run, f"X_ITE {PACKAGES['x_ite']}")
    scenario, result = simulated(world[0])
    duration = float(result.times[-1])
    seen = check_colours(scenario, result, agent_defs(scenario), run["samples"], lambda s: world_time(s, duration))
    kinds = {name for _, _, name in seen}
    assert "its own colour" in kinds
    if world[0] == "paper_fig10":  # the chosen times cover every kind of detection (A1 and D1 see each other 14.25-15.3 s)
        assert {"SPD colour", "SSD colour", "agent colour"} <= kinds, seen
    assert len(seen) >= 0.9 * len(run["samples"]) * len(scenario.agents), f"too few unambiguous colour checks: {seen}"


@pytest.mark.parametrize("example", ["spd_demo", "ssd_demo"])
def test_live_demo_sphere_changes_colour_when_the_simulation_says(outdir, example):
    """The paper's Tables I/II: the Script turns the sphere yellow (SPD) / purple (SSD) between
    just before and just after the simulated detection start, not earlier or later."""
    ending = ".x3d" if example == "spd_demo" else ".wrl"
    run = xite_world(outdir, example, "live", ending)
    assert_loaded(run, f"X_ITE {PACKAGES['x_ite']}")
    scenario, result = simulated(example)
    duration = float(result.times[-1])
    event = next(e for e in result.events if e.kind == "detect_start")
    detected = scenario.response.spd_color if event.method == "SPD" else scenario.response.ssd_color
    (d,) = agent_defs(scenario)
    for sample in run["samples"]:
        t = world_time(sample, duration)
        got = sample["fields"][f"{d}_MAT.diffuseColor"]
        want = detected if t >= event.time else scenario.agents[0].color
        assert got == pytest.approx(want, abs=COLOUR_TOLERANCE), (
            f"t={t:.3f}s (detection starts at {event.time} s): {d} is {got}, want {want}")
    times = [world_time(s, duration) for s in run["samples"]]
    assert any(event.time - 0.1 < t < event.time for t in times) and any(event.time < t < event.time + 0.1 for t in times), times


@pytest.mark.parametrize("world", [w for w in XITE_WORLDS if w[1] == "baked"], ids=[i for w, i in zip(XITE_WORLDS, XITE_IDS) if w[1] == "baked"])
def test_xite_agents_face_their_simulated_heading(outdir, world):
    run = xite_world(outdir, *world)
    assert_loaded(run, f"X_ITE {PACKAGES['x_ite']}")
    scenario, result = simulated(world[0])
    duration = float(result.times[-1])
    errors = []
    for sample in run["samples"]:
        t = world_time(sample, duration)
        for a, d in enumerate(agent_defs(scenario)):
            x, y, z, angle = sample["fields"][f"{d}_BODY.rotation"]
            if abs(angle) > 1e-6:
                assert abs(abs(y) - 1) < 1e-5 and abs(x) < 1e-5 and abs(z) < 1e-5, f"{d}_BODY.rotation {x, y, z, angle} is not about Y"
            got = angle * (1 if y >= 0 else -1)
            diff = (got - sim_heading(result, a, t) + math.pi) % (2 * math.pi) - math.pi
            if abs(diff) > HEADING_TOLERANCE:
                errors.append(f"t={t:.3f}s {d} heading {got:.4f} != simulated {sim_heading(result, a, t):.4f} ({math.degrees(diff):.2f} deg)")
    assert not errors, "\n".join(errors)


# ------------------------------------------------------------------------------------------------
# the HTML pages with their player

PAGE_IDS = ["x3dom-baked", "xite-baked", "xite-live"]
VIEWER_OF = {".html": f"X3DOM {PACKAGES['x3dom']}", ".xite.html": f"X_ITE {PACKAGES['x_ite']}"}


@pytest.mark.parametrize("world", PAGES, ids=PAGE_IDS)
def test_page_loads_renders_and_plays(outdir, world):
    run = page(outdir, *world)
    assert_loaded(run, VIEWER_OF[world[2]])
    assert_clean_console(run)
    assert_not_blank(run)
    library = "x3dom.js" if world[2] == ".html" else "x_ite.min.js"
    assert any(u.endswith(library) for u in run["requests"]["mapped"]), "the page's own viewer URL was not requested"
    _, result = simulated(world[0])
    autoplay = run["autoplay"]
    assert autoplay["duration"] == pytest.approx(float(result.times[-1]))
    assert autoplay["after"] > autoplay["before"], f"the player does not play at load: {autoplay}"


@pytest.mark.parametrize("world", PAGES, ids=PAGE_IDS)
def test_page_player_shows_the_simulated_state(outdir, world):
    """window.vrmlgen.show(t): every agent at its simulated position and colour at t."""
    run = page(outdir, *world)
    assert_loaded(run, VIEWER_OF[world[2]])
    scenario, result = simulated(world[0])
    defs = agent_defs(scenario)
    samples = run["samples"]
    for s in samples:
        assert s["playerTime"] == pytest.approx(s["t"]) and not s["errors"], s
    moved = [np.linalg.norm(np.subtract(samples[0]["fields"][f"{d}.translation"], samples[-1]["fields"][f"{d}.translation"])) for d in defs]
    assert min(moved) > 0.5, f"agents hardly move between {samples[0]['t']} s and {samples[-1]['t']} s: {moved}"
    check_positions(scenario, result, defs, samples, lambda s: s["playerTime"])
    seen = check_colours(scenario, result, defs, samples, lambda s: s["playerTime"])
    assert {"SPD colour", "SSD colour"} <= {name for _, _, name in seen}, seen


@pytest.mark.parametrize("world", PAGES, ids=PAGE_IDS)
def test_page_slider_scrubs(outdir, world):
    """Moving #vrmlgen-slider (an input event; real mouse clicks on its track) shows that time."""
    run = page(outdir, *world)
    assert_loaded(run, VIEWER_OF[world[2]])
    scenario, result = simulated(world[0])
    duration = float(result.times[-1])
    defs = agent_defs(scenario)
    for s in run["sliderSamples"]:
        assert s["playerTime"] == pytest.approx(s["t"]) and s["slider"] == pytest.approx(s["t"]), s
        assert s["label"].startswith(f"{s['t']:.2f} "), s["label"]
    for s in run["clickSamples"]:
        assert abs(s["playerTime"] - s["fraction"] * duration) < 0.05 * duration, s
    samples = run["sliderSamples"] + run["clickSamples"]
    check_positions(scenario, result, defs, samples, lambda s: s["playerTime"])
    check_colours(scenario, result, defs, samples, lambda s: s["playerTime"])


@pytest.mark.parametrize("ending", [".html", ".xite.html"])
def test_page_fills_small_windows_and_follows_a_resize(outdir, ending):
    """In an 800 x 600 window the canvas spans its width and every control is on screen; made a
    400 x 700 phone window, the canvas shrinks with it and the controls wrap under it."""
    path = export_world(outdir, "paper_fig10", "baked", ending)
    run = probed(("layout", ending), lambda: run_probe("page", path, "--window", "800x600", "--resize", "400x700", "--timeout", "30"))
    assert_loaded(run, VIEWER_OF[ending])
    for layout in (run["layout"], run["layoutResized"]):
        width, height = layout["window"]["width"], layout["window"]["height"]
        world = layout["world"]
        assert layout["scrollWidth"] <= width and world["x"] >= 0 and world["x"] + world["width"] <= width
        assert world["width"] >= 0.95 * width, f"the canvas does not fill the window: {world} in {layout['window']}"
        assert world["width"] / world["height"] == pytest.approx(960 / 600, rel=0.02)
        for name, box in layout["controls"].items():
            assert box["x"] >= 0 and box["x"] + box["width"] <= width and box["y"] + box["height"] <= height, f"{name} off screen: {box}"
            assert box["y"] >= world["y"] + world["height"] - 4, f"{name} over the canvas: {box}"


@pytest.mark.parametrize("ending", [".html", ".xite.html"])
def test_self_contained_pages_need_no_network(outdir, tmp_path, ending):
    """`--self-contained` alone: X3DOM inlined, X_ITE written beside the page; the page loads and
    plays without a single request beyond its own folder."""
    out = tmp_path / "offline"
    done = subprocess.run([sys.executable, "-m", "vrmlgen", "export", str(EXAMPLES / "paper_fig10.toml"), "--out", str(out),
                           "--format", "html" if ending == ".html" else "xite", "--colors", "live", "--self-contained"],
                          capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    run = run_probe("page", out / f"paper_fig10{ending}", "--at", "9.5", "--timeout", "30")
    assert_loaded(run, VIEWER_OF[ending])
    assert_clean_console(run)
    assert run["requests"]["mapped"] == [] and run["requests"]["aborted"] == [], run["requests"]
    assert run["autoplay"]["after"] > run["autoplay"]["before"]


@pytest.mark.parametrize("ending", [".html", ".xite.html"])
def test_a_crowd_page_plays_what_the_simulation_says(tmp_path, ending):
    """250 agents (a crowd: low-polygon shared bodies, multisampling off, motion from the page's
    tracks): 100 pairs meet head-on and see each other, 50 walk alone; positions and colours at
    two times and at a slider time. The X3DOM page moves each body's Transform; the X_ITE page
    draws the bodies (all but the followed P0) in InstancedShapes, one per colour: the body is
    found there, in the InstancedShape of its simulated colour."""
    pairs = [({"name": f"P{k}", "start": [3.0 * k - 150, 0.3, -4], "goal": [3.0 * k - 150, 0.3, 4]},
              {"name": f"Q{k}", "start": [3.0 * k - 150, 0.3, 4], "goal": [3.0 * k - 150, 0.3, -4]}) for k in range(100)]
    alone = [{"name": f"L{k}", "start": [6.0 * k - 150, 0.3, 30], "goal": [6.0 * k - 147, 0.3, 30]} for k in range(50)]
    agents = [dict(a, radius=0.3, sensor_radius=1.0) for pair in pairs for a in pair] + [dict(a, radius=0.3, sensor_radius=1.0) for a in alone]
    scenario = vrmlgen.scenario.from_dict({"world": {"name": "crowd", "duration": 8.0, "ground": [320.0, 80.0]}, "agents": agents})
    result = vrmlgen.simulate(scenario)
    world = build_world(scenario, result)
    assert world.crowd
    path = export(world, tmp_path / f"crowd{ending}")
    watched = ["P0", "Q0", "P57", "L3", "Q57"]  # two of a pair, another pair's, one alone
    groups = re.findall(r"<InstancedShape DEF='(CROWD_\d+)'", path.read_text())
    assert bool(groups) == (ending == ".xite.html")
    fields = ["P0.translation", "P0_MAT.diffuseColor"] + (
        [f for g in groups for f in (f"{g}.translations", f"{g}_MAT.diffuseColor")] if groups
        else [f"{d}.translation" for d in watched[1:]] + [f"{d}_MAT.diffuseColor" for d in ("Q0", "Q57")])
    run = run_probe("page", path, "--at", "1,4.2", "--slider", "2.7183", "--field", ",".join(fields), "--timeout", "60")
    assert_loaded(run, VIEWER_OF[ending])
    assert_clean_console(run)
    assert_not_blank(run)
    index = [a.name for a in scenario.agents]
    slider = run["sliderSamples"][0]
    assert slider["playerTime"] == 2.7183 and slider["label"].startswith("2.72 "), slider  # the slider's time exactly

    def drawn(sample, d) -> list:
        """(position, colour) of whatever the page draws where it should draw d."""
        if d == "P0" or not groups:
            colour = sample["fields"].get(f"{d}_MAT.diffuseColor")
            return [(np.array(sample["fields"][f"{d}.translation"]), None if colour is None else np.array(colour))]
        return [(np.array(p), np.array(sample["fields"][f"{g}_MAT.diffuseColor"])) for g in groups for p in sample["fields"][f"{g}.translations"]]

    for sample in run["samples"] + run["sliderSamples"]:
        t = sample["playerTime"]
        if groups:  # every instanced body drawn once
            assert sum(len(sample["fields"][f"{g}.translations"]) for g in groups) == len(agents) - 1
        for d in watched:
            want, colour = sim_position(result, index.index(d), t), expected_colour(scenario, result, index.index(d), t)
            near = [(p, c) for p, c in drawn(sample, d) if np.linalg.norm(p - want) < CROWD_POSITION_TOLERANCE]
            assert len(near) == 1, (d, t, want, near)
            if colour is not None and near[0][1] is not None:
                assert np.allclose(near[0][1], colour, atol=COLOUR_TOLERANCE), (d, t, near[0][1], colour)
    states = {detection_name(scenario, index.index("P0"), expected_colour(scenario, result, index.index("P0"), s["playerTime"])) for s in run["samples"]}
    assert states == {"its own colour", "agent colour"}, states  # alone at 1 s, seeing Q0 at 4.2 s


def test_self_contained_pages_opened_from_the_disk(tmp_path):
    """file://: the X3DOM page plays; the X_ITE page, whose components browsers refuse to load
    from the disk, says so and what to do instead."""
    scenario, result = simulated("paper_fig10")
    world = build_world(scenario, result)
    x3dom = run_probe("page", export(world, tmp_path / "w.html", self_contained=True), "--disk", "--field", "A1.translation", "--at", "9.5")
    assert_loaded(x3dom, VIEWER_OF[".html"])
    assert_clean_console(x3dom)
    check_positions(scenario, result, ["A1"], x3dom["samples"], lambda s: s["playerTime"])
    xite = run_probe("page", export(world, tmp_path / "w.xite.html", self_contained=True), "--disk", "--timeout", "15")
    assert not xite["loaded"] and "opened from the disk" in xite.get("errorNote", "") and "python -m http.server" in xite["errorNote"], xite


@pytest.mark.parametrize("ending", [".html", ".xite.html"])
def test_a_page_whose_viewer_does_not_load_says_so(tmp_path, ending):
    scenario, result = simulated("ssd_demo")
    world = build_world(scenario, result)
    path = export(world, tmp_path / f"w{ending}", js_url="https://viewer.invalid/nowhere.js")
    run = run_probe("page", path, "--timeout", "15")
    assert not run["loaded"] and "could not be loaded from https://viewer.invalid/nowhere.js" in run.get("errorNote", ""), run


def street_grey_share(png) -> float:
    """The share of a screenshot's pixels of the town's streets (dark neutral grey): they are no
    obstacle, so only the environment itself draws them."""
    import cv2

    image = cv2.imread(str(png))[:, :, ::-1].astype(int)
    r, g, b = image[..., 0], image[..., 1], image[..., 2]
    return float(((abs(r - g) < 8) & (abs(g - b) < 10) & (r > 50) & (r < 110)).mean())


def test_the_town_environment_is_shown_by_x_ite_through_its_inline_and_embedded_in_both_pages(tmp_path):
    assert run_cli("export", EXAMPLES / "town.toml", "--out", tmp_path, "--format", "x3d,html,xite").returncode == 0
    xite = run_probe("xite", tmp_path / "town.x3d", "--at", "30", "--size", "640x400", "--screenshot", tmp_path / "xite.png")
    assert_loaded(xite, f"X_ITE {PACKAGES['x_ite']}")
    assert_clean_console(xite)
    for page, shot in (("town.html", "x3dom.png"), ("town.xite.html", "xite_page.png")):
        assert_clean_console(run_probe("page", tmp_path / page, "--at", "30", "--screenshot", tmp_path / shot))
        assert street_grey_share(tmp_path / shot) > 0.01, shot
    assert street_grey_share(tmp_path / "xite.png") > 0.01


@pytest.mark.parametrize("ending", [".html", ".xite.html"])
def test_a_page_of_imported_trajectories_hides_each_person_outside_its_frames(tmp_path, ending):
    """A JuPedSim-schema file (tests/test_trajectories.py): person 5 is in frames 10-20 (1-2 s),
    7 from frame 5 (0.5 s); the page shows each where the file puts it, and only then."""
    from vrmlgen.trajectories import read_trajectories
    from vrmlgen.trajectories.scene import floor_of, scenario_of

    from .test_trajectories import known_paths, write_jupedsim

    imported = read_trajectories(write_jupedsim(tmp_path / "walk.sqlite"))
    world = build_world(scenario_of(imported), imported.result, sensors=False, floor=floor_of(imported))
    path = export(world, tmp_path / f"walk{ending}")
    run = run_probe("page", path, "--at", "0.25,1.5,2.5", "--field", "P5.scale,P5.translation,P7.scale,P1.scale", "--timeout", "60")
    assert_loaded(run, VIEWER_OF[ending])
    assert_clean_console(run)  # a zero scale would make X3DOM warn of a singular matrix every frame
    assert_not_blank(run)
    shown = {s["playerTime"]: {d: round(s["fields"][f"{d}.scale"][0], 6) for d in ("P1", "P5", "P7")} for s in run["samples"]}
    assert shown == {0.25: {"P1": 1, "P5": 1e-4, "P7": 1e-4}, 1.5: {"P1": 1, "P5": 1, "P7": 1}, 2.5: {"P1": 1, "P5": 1e-4, "P7": 1}}, shown
    x, y = known_paths()[5][15]
    assert np.allclose(run["samples"][1]["fields"]["P5.translation"], (x, 0.2, -y), atol=1e-3)
