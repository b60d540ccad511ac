"""benchmarks/comfort_robustness.py's gait configs: each relaxation changes one setting of the
shipped gait's config, to the paper-reproduction gait's value."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import pytest

from exostab.gait.settings import load_gait_config

ROOT = Path(__file__).resolve().parents[1]


BENCHMARK = "comfort_robustness"
"""benchmarks/comfort_robustness.py, imported by the ``benchmark`` fixture (conftest.py)."""


def _settings(text: str, tmp_path: Path, name: str) -> dict:
    path = tmp_path / f"{name}.toml"
    path.write_text(text)
    constraints, transcription = load_gait_config(path)
    return dataclasses.asdict(constraints) | dataclasses.asdict(transcription)


def test_the_comfort_config_is_the_shipped_one(benchmark):
    assert benchmark.config_text(set()) == (ROOT / "configs" / "default_gait.toml").read_text()


def test_each_relaxation_changes_its_setting_only(benchmark, tmp_path):
    comfort = _settings(benchmark.config_text(set()), tmp_path, "comfort")
    for limit, (setting, _comfort_value, paper_value) in benchmark.LIMITS.items():
        relaxed = _settings(benchmark.config_text({limit}), tmp_path, limit)
        changed = {key for key in comfort if comfort[key] != relaxed[key]}
        assert changed == {setting}, limit
        assert relaxed[setting] == pytest.approx(json.loads(paper_value)), limit


def test_all_relaxed_is_the_paper_gaits_problem(benchmark, tmp_path):
    """The fields the paper gait's file records are its values; the ones it does not record
    (limits added later) are off."""
    relaxed = _settings(benchmark.config_text(set(benchmark.LIMITS)), tmp_path, "relaxed")
    paper = json.loads((ROOT / "src" / "exostab" / "gait" / "data" / "atalante_paper.json").read_text())
    for key, value in paper["constraints"].items():
        assert relaxed[key] == pytest.approx(value), key
    for key, value in paper["provenance"]["transcription"].items():
        if key == "print_level":
            continue
        assert relaxed[key] == (value if isinstance(value, str) else pytest.approx(value)), key
    assert relaxed["swing_sole_clearance"] == 0.0
    assert relaxed["jerk_weight"] == 0.0
    assert relaxed["impact_angular_speed_max"] == 100.0


def test_the_study_has_twelve_gaits(benchmark):
    configs = benchmark.gait_configs()
    assert len(configs) == 12
    assert configs["comfort"] == set() and configs["relaxed"] == set(benchmark.LIMITS)
    assert all(
        len(configs[f"comfort-{k}"]) == 1 and k not in configs[f"relaxed+{k}"] for k in benchmark.LIMITS
    )
