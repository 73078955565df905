"""The paper's four markers, each tied to the example worlds it carries."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from ..errors import MarkerError
from .dictionaries import DEFAULT


@dataclass(frozen=True)
class Preset:
    name: str
    marker_id: int  # in DICT_4X4_50, and the 3x3 / 4x4 barcode number
    title: str
    glyph: str  # the letters inside the pattern (template) marker
    examples: tuple[str, ...]  # example scenario stems this marker shows
    dictionary: str = DEFAULT


PRESETS = {p.name: p for p in (
    Preset("spd", 1, "SPD: sphere-plane detection", "SPD", ("spd_demo",)),
    Preset("ssd", 2, "SSD: sphere-sphere detection", "SSD", ("ssd_demo",)),
    Preset("repulsive", 3, "Repulsive field (Fig. 10, 12)", "REP",
           ("paper_fig10", "paper_fig10_no_field", "repulsive_sweep_5", "repulsive_sweep_10", "repulsive_sweep_15")),
    Preset("ar-repulsive", 4, "AR repulsive field (road)", "AR", ("avoidance_road",)),
)}


def preset(name: str) -> Preset:
    try:
        return PRESETS[name.strip().lower()]
    except KeyError:
        raise MarkerError(f"preset: expected one of {', '.join(PRESETS)}, got {name!r}") from None


def preset_for(scenario_path) -> Preset | None:
    """The preset whose example world is this scenario file, if any."""
    stem = Path(scenario_path).stem
    return next((p for p in PRESETS.values() if stem in p.examples), None)
