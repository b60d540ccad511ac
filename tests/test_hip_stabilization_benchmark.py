"""benchmarks/hip_stabilization.py's inputs: variants, and the torso set instead of sampled."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import pytest

from exostab.sim.reality_gap import load_reality_gap, sample_gap

ROOT = Path(__file__).resolve().parents[1]
TERRAIN_PLUS_MASS = str(ROOT / "configs" / "reality_gap" / "terrain_plus_mass.toml")


BENCHMARK = "hip_stabilization"
"""benchmarks/hip_stabilization.py, imported by the ``benchmark`` fixture (conftest.py)."""


def test_variant_overrides_are_numbers_tuples_booleans_or_words(benchmark):
    name, ankle, hips, overrides = benchmark.parse_variant(
        "x=on/standing_calibration/calibration_lean=false,placement_max_offset=0.08:0,com_velocity=kinematic,trim_gain=0.5"
    )
    assert (name, ankle, hips) == ("x", "on", "standing_calibration")
    assert overrides == {
        "calibration_lean": False,
        "placement_max_offset": (0.08, 0.0),
        "com_velocity": "kinematic",
        "trim_gain": 0.5,
    }


def test_a_controller_file_variant_takes_its_components_and_gains_and_keys_on_top(benchmark, tmp_path):
    shipped = ROOT / "configs" / "controllers" / "hardware_lateral_step.toml"
    variant = f"best=@{shipped}/placement_gain=0.2,torso_family=a/b"
    name, ankle, hips, overrides = benchmark.parse_variant(variant)
    assert (name, ankle) == ("best", "on") and "foot_placement" in hips.split(",")
    assert overrides == {
        "placement_gain": 0.2,
        "placement_max_offset": (0.0, 0.08),
        "com_velocity": "kinematic",
        "torso_family": "a/b",
    }
    bad = tmp_path / "bad.toml"
    bad.write_text("placement_gian = 1\n")
    with pytest.raises(SystemExit, match="unknown field 'placement_gian'"):
        benchmark.parse_variant(f"x=@{bad}")


def test_torso_is_read_in_millimetres_and_bad_text_is_refused(benchmark):
    assert benchmark.parse_torso("1.1:-30:12.5") == pytest.approx((1.1, -0.03, 0.0125))
    for bad in ("1.1:-30", "heavy:0:0", "0:0:0"):
        with pytest.raises(SystemExit, match="--torso"):
            benchmark.parse_torso(bad)


def test_a_set_torso_replaces_the_draw_and_keeps_the_seeds_terrain(benchmark, monkeypatch):
    seen = []

    class Stop(Exception):
        pass

    def capture(description, gait, config, realisation, settings):
        seen.append(realisation)
        raise Stop

    monkeypatch.setattr(benchmark, "simulate_walk", capture)
    job = ("default", "reach=on/swing_reach", 400, TERRAIN_PLUS_MASS, 1)
    for torso in (None, (1.1, -0.03, 0.0)):
        with pytest.raises(Stop):
            benchmark.walk_job((*job, torso))
    sampled = sample_gap(load_reality_gap(TERRAIN_PLUS_MASS), 400)
    assert seen[0] == sampled
    assert (seen[1].torso_mass_scale, seen[1].torso_com_offset) == (1.1, (-0.03, 0.0, 0.0))
    assert seen[1].terrain == sampled.terrain and seen[1].contact == sampled.contact


def test_a_torso_on_a_profile_without_mass_gap_is_refused(benchmark):
    with pytest.raises(SystemExit, match="no mass gap"):
        benchmark.main(["--profile", "terrain", "--torso", "1.1:0:0", "--seeds", "0:1"])


def test_an_unknown_profile_is_refused_before_any_walk(benchmark):
    with pytest.raises(SystemExit, match="--profile: .*got 'hardware_flat'"):
        benchmark.main(["--profile", "hardware_flat", "--seeds", "0:1"])


def test_the_null_check_lowers_the_start_by_nanometres_and_nothing_else(benchmark, monkeypatch):
    seen = []

    class Stop(Exception):
        pass

    def capture(description, gait, config, realisation, settings):
        seen.append((realisation, settings))
        raise Stop

    monkeypatch.setattr(benchmark, "simulate_walk", capture)
    job = ("default", "ankle=on/off", 400, TERRAIN_PLUS_MASS, 1, None)
    for offset in (0.0, 1e-9):
        with pytest.raises(Stop):
            benchmark.walk_job((*job, offset))
    (plain_gap, plain), (moved_gap, moved) = seen
    assert moved_gap == plain_gap
    assert moved.initial_sink - plain.initial_sink == pytest.approx(1e-9, rel=1e-6)
    assert dataclasses.replace(moved, initial_sink=plain.initial_sink) == plain


@pytest.mark.parametrize("bad", ["0", "-1"])
def test_a_null_check_that_is_not_positive_is_refused(benchmark, bad):
    with pytest.raises(SystemExit, match="--null-check"):
        benchmark.main(["--profile", "ideal", "--seeds", "0:1", "--null-check", bad])


def test_walks_that_leave_the_tiles_are_counted_and_their_steps_before_give_the_hazard(
    benchmark, monkeypatch, capsys
):
    # Canned walks of 10 steps: seed 0 walks all on the tiles, 1 leaves them sideways at step 4
    # and finishes, 2 falls on them after 5 steps.
    canned = {0: (10, ""), 1: (10, "side@4"), 2: (5, "")}

    def walk(job):
        gait, variant, seed, *_ = job
        steps, off = canned[seed]
        return gait, variant.split("=")[0], seed, steps, "" if steps == 10 else "fell", 0.0, off

    monkeypatch.setattr(benchmark, "walk_job", walk)
    monkeypatch.setattr(benchmark.concurrent.futures, "ProcessPoolExecutor", _SerialPool)
    benchmark.main(
        ["--profile", "hardware", "--seeds", "0:3", "--steps", "10", "--variant", "a=on/off", "--json"]
    )
    row = json.loads(capsys.readouterr().out.strip().splitlines()[-1])["rows"][0]
    assert row["all_steps_on_tiles"] == 1 and row["left_tiles"] == {"1": "side@4"}
    # One fall on the tiles over 10 + 3 + 5 steps walked on them.
    assert row["falls_per_step_on_tiles"] == pytest.approx(1 / 18)


class _SerialPool:
    """ProcessPoolExecutor's map in this process (so that a monkeypatched job is the one run)."""

    def __init__(self, *args, **kwargs) -> None:
        pass

    def __enter__(self):
        return self

    def __exit__(self, *exc) -> None:
        return None

    def map(self, function, jobs):
        return map(function, jobs)


def test_a_torso_family_variant_keeps_its_path_and_a_missing_family_is_refused(benchmark, tmp_path):
    variant = "fam=on/standing_calibration/torso_family=../results/family_paper"
    name, _, hips, overrides = benchmark.parse_variant(variant)
    assert (name, hips, overrides) == (
        "fam",
        "standing_calibration",
        {"torso_family": "../results/family_paper"},
    )
    with pytest.raises(SystemExit, match="torso family"):
        benchmark.check_variant(f"fam=on/standing_calibration/torso_family={tmp_path / 'none'}")


def test_torso_bins_split_a_run_by_the_drawn_torso_mass(tmp_path, capsys):
    import importlib
    import sys

    sys.path.insert(0, str(ROOT / "benchmarks"))
    try:
        torso_bins = importlib.import_module("torso_bins")
    finally:
        sys.path.remove(str(ROOT / "benchmarks"))
    profile = load_reality_gap("hardware")
    seeds = list(range(20))
    heavy = {seed for seed in seeds if sample_gap(profile, seed).torso_mass_scale >= 1.0}
    assert 0 < len(heavy) < len(seeds)
    steps = {str(seed): (5 if seed in heavy else 10) for seed in seeds}
    run = {
        "profile": "hardware",
        "torso": None,
        "steps": 10,
        "rows": [{"gait": "paper", "variant": "v", "steps": steps}],
    }
    path = tmp_path / "run.log"
    path.write_text("progress\n" + json.dumps(run) + "\n")
    assert (
        torso_bins.main([str(path), "--bins", "0.8,1.0,1.2", "--plot", str(tmp_path / "f.png"), "--json"])
        == 0
    )
    table = json.loads(capsys.readouterr().out.splitlines()[-1])["bins"]
    assert [(row["seeds"], row["share"]) for row in table] == [
        (len(seeds) - len(heavy), 1.0),
        (len(heavy), 0.0),
    ]
    assert (tmp_path / "f.png").stat().st_size > 0
    run["torso"] = "1.2:0:0"
    path.write_text(json.dumps(run))
    with pytest.raises(SystemExit, match="--torso"):
        torso_bins.main([str(path)])
