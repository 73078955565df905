"""The compiled loops (numba, cache=True) are compiled once and loaded from numba's cache by later
runs; the cache lies in the user's cache folder, never in the installed package."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import vrmlgen

# an export of two people who meet head on beside a post: the contact constraints, the headway, the
# agents' field, the post's field, box distances, the agent pairs' states and the keyframe reduction all run; then how
# each compiled loop of the package was had, from numba's own counters, and where its cache lies
RUN = """
import json, sys
from numba.core.registry import CPUDispatcher
from vrmlgen.cli import main
from vrmlgen.sim import kernels, pair_states, triangles, ways
from vrmlgen.world import rdp

main(["export", sys.argv[1], "--out", sys.argv[2], "--format", "x3d", "--quiet"])
loops = {name: f for module in (kernels, pair_states, triangles, ways, rdp) for name, f in vars(module).items() if isinstance(f, CPUDispatcher)}
print(json.dumps({name: [len(f.signatures), sum(f.stats.cache_hits.values()), sum(f.stats.cache_misses.values()), f._cache._cache_path]
                  for name, f in loops.items()}))
"""

SCENARIO = """
obstacles = [{ type = "box", name = "Post", center = [0, 0.5, 1.2], size = [0.4, 1, 0.4] }]

[world]
name = "head_on"
duration = 6
time_step = 0.1
ground = [12, 4]

[[agents]]
name = "A"
start = [-3, 0, 0]
goal = [3, 0, 0]
max_speed = 1.5

[[agents]]
name = "B"
start = [3, 0, 0.05]
goal = [-3, 0, 0.05]
max_speed = 1.5
"""


def loops_of_a_run(scenario, out, cache) -> dict:
    """{loop: [signatures compiled or loaded, cache hits, cache misses, cache folder]} of one `vrmlgen export` in a fresh process
    whose cache folder is `cache`."""
    env = dict(os.environ, XDG_CACHE_HOME=str(cache))
    env.pop("NUMBA_CACHE_DIR", None)
    done = subprocess.run([sys.executable, "-c", RUN, str(scenario), str(out)], capture_output=True, text=True, timeout=300, check=True, env=env)
    return json.loads(done.stdout.splitlines()[-1])


def test_a_later_run_loads_every_compiled_loop_from_the_cache(tmp_path):
    scenario = tmp_path / "head_on.toml"
    scenario.write_text(SCENARIO)
    cache = Path.home() / ".cache"  # the user's, shared with every run of the tests: a fresh folder would compile every loop
    loops_of_a_run(scenario, tmp_path / "first", cache)  # compiles whatever is not cached yet (the first run after install)
    later = loops_of_a_run(scenario, tmp_path / "later", cache)
    ran = {name for name, (signatures, _, _, _) in later.items() if signatures}
    assert {"speculative_contacts", "headway", "pair_field", "obstacle_field", "box_distance", "pair_changes", "ramer_douglas_peucker"} <= ran, ran
    package = Path(vrmlgen.__file__).parent
    for name in ran:
        signatures, hits, misses, folder = later[name]
        assert (hits, misses) == (signatures, 0), f"{name}: {hits} signatures loaded from the cache, {misses} compiled again"
        assert Path(folder).is_relative_to(cache / "vrmlgen" / "numba") and not Path(folder).is_relative_to(package), folder
        assert list(Path(folder).glob(f"*.{name}-*.nbi")), f"{name}: no index in {folder}"
    assert not list(package.rglob("*.nbi")), "a compiled loop cached inside the package"
