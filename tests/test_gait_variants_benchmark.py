"""benchmarks/gait_variants.py's inputs, and the settings helper it checks them with."""

from __future__ import annotations

import math

import pytest

from exostab.errors import ConfigError
from exostab.gait.gait_file import load_gait
from exostab.gait.library import gait_path
from exostab.gait.settings import constraints_changed
from exostab.gait.torso_family import gait_problem_settings

BENCHMARK = "gait_variants"
"""benchmarks/gait_variants.py, imported by the ``benchmark`` fixture (conftest.py)."""


@pytest.fixture(scope="module")
def paper_constraints(description):
    return gait_problem_settings(load_gait(gait_path("paper"), [j.name for j in description.joints]))[0]


def test_a_variant_is_a_name_and_toml_items(benchmark):
    assert benchmark.parse_variant('sole:cop_center="sole"; step_duration=0.9') == (
        "sole",
        {"cop_center": "sole", "step_duration": 0.9},
    )
    bad = (
        "nothing",
        "x:",
        ":step_duration=1",
        "x:step_duration=",
        "x:cop_center=sole",
        "../x:step_duration=1",
    )
    for text in bad:
        with pytest.raises(SystemExit, match="--variant"):
            benchmark.parse_variant(text)


def test_a_change_keeps_the_rest_of_the_gaits_own_problem(paper_constraints):
    changed = constraints_changed(paper_constraints, {"step_duration": 0.9}, "--variant d")
    assert changed.step_duration == 0.9
    # The paper gait was solved without the later limits; a change leaves them off.
    assert math.isinf(changed.impact_angular_speed_max) and changed.swing_sole_clearance == 0.0
    assert changed.pelvis_roll_max == paper_constraints.pelvis_roll_max


@pytest.mark.parametrize(
    ("table", "message"),
    [
        ({"step_duration": 0}, "--variant d.step_duration"),
        ({"cop_center": "toe"}, "cop_center"),
        ({"clearance_min": 0.2}, "--variant d.clearance_min"),
        ({"step_lenght": 0.1}, "step_lenght"),
    ],
)
def test_a_bad_change_is_one_line_naming_the_field(paper_constraints, table, message):
    with pytest.raises(ConfigError, match=message) as error:
        constraints_changed(paper_constraints, table, "--variant d")
    assert "\n" not in str(error.value)


def test_a_bad_variant_writes_nothing_and_does_not_solve(benchmark, tmp_path):
    out = tmp_path / "out"
    with pytest.raises(SystemExit, match="step_duration"):
        benchmark.main(["--out", str(out), "--variant", "d:step_duration=-1"])
    with pytest.raises(SystemExit, match="given twice"):
        benchmark.main(
            ["--out", str(out), "--variant", "d:step_duration=1", "--variant", "d:step_duration=0.9"]
        )
    assert not out.exists()
