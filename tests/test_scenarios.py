"""Walking scenarios (held-out gaits, imperfections): definitions and a tiny run."""

from __future__ import annotations

import pytest

from exostab.experiments.scenarios import (
    HELD_OUT_GAITS,
    Scenario,
    format_scenario_table,
    held_out_scenarios,
    imperfection_scenarios,
    run_scenarios,
)
from exostab.sim.reality_gap import load_reality_gap


def test_scenario_sets_are_well_formed(tmp_path):
    scenarios = held_out_scenarios(tmp_path)
    names = [s.name for s in scenarios]
    assert len(names) == len(set(names))
    # The tuned (paper) gait, the comfort default and every held-out gait in both profiles,
    # plus the two cross-user pairs per profile.
    assert len(scenarios) == 2 * (2 + len(HELD_OUT_GAITS) + 2)
    assert {s.gait for s in scenarios if s.name.startswith("paper (tuned on) /")} == {"paper"}
    assert {s.gait for s in scenarios if s.name.startswith("comfort default /")} == {"default"}
    imperfections = imperfection_scenarios()
    names = {getattr(s.profile, "name", s.profile) for s in imperfections}
    assert names == {"ideal", "terrain", "delay_1tick", "flexibility", "imperfections"}
    for scenario in imperfections:
        if isinstance(scenario.profile, str):
            load_reality_gap(scenario.profile)  # a built-in name: works from an installed package
    assert any(s.time_switching for s in imperfections)
    assert any(s.plant == "patient" for s in imperfections)


@pytest.mark.slow  # four 2-step walks
def test_a_tiny_run_walks_both_variants_and_reports_a_missing_gait(tmp_path):
    scenarios = [
        Scenario("ideal"),
        Scenario("time switching", time_switching=True),
        Scenario("missing", gait=str(tmp_path / "nope.json")),
    ]
    results = run_scenarios(scenarios, seeds=1, steps=2, workers=1)
    ideal, switching, missing = results
    assert ideal.steps_off == (2,) and ideal.steps_on == (2,) and ideal.on_at_least_off == 1
    assert switching.steps_off == (2,) and not switching.error
    assert "build_gaits.py" in missing.error
    table = format_scenario_table(results, 2)
    assert "not run" in table and "ideal" in table
    assert ideal.summary()["median_on"] == 2.0
