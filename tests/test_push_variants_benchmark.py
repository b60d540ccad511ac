"""benchmarks/push_variants.py's inputs: the push plan's force bound and count are checked
before any walk starts."""

from __future__ import annotations

import json

import pytest

BENCHMARK = "push_variants"
"""benchmarks/push_variants.py, imported by the ``benchmark`` fixture (conftest.py)."""


@pytest.mark.parametrize(
    ("argv", "field"), [(["--max-peak", "0"], "--max-peak"), (["--pushes", "0"], "--pushes")]
)
def test_bad_push_plan_is_refused_with_the_field_named(benchmark, argv, field, capsys):
    with pytest.raises(SystemExit):
        benchmark.main(argv)
    assert field in capsys.readouterr().err


def _run(path, variants, push_seed=7, fell=False, direction="left", gap_seed=None, gait=None):
    rows = [
        {"direction": direction, "variant": name, "trials": [{"impulse": 10.0, "start": 3.0, "fell": fell}]}
        for name in variants
    ]
    header = {"profile": "ideal", "pushes": 1, "push_seed": push_seed, "max_peak": 400.0, "steps": 10}
    if gap_seed is not None:  # runs before 2026-12-24 have none (they walked gap seed 0)
        header["gap_seed"] = gap_seed
    if gait is not None:  # runs before 2026-12-25 have none (they walked the paper gait)
        header["gait"] = gait
    path.write_text("progress\n" + json.dumps(header | {"rows": rows}) + "\n")
    return str(path)


def test_runs_of_the_same_pushes_are_merged(benchmark, tmp_path):
    import argparse

    first = _run(tmp_path / "a.json", ["ankle"])
    second = _run(tmp_path / "b.json", ["hold"], fell=True, gap_seed=0)
    header, directions, names, trials = benchmark.load_runs([first, second], argparse.ArgumentParser())
    assert header["push_seed"] == 7 and header["gap_seed"] == 0
    assert directions == ["left"] and names == ["ankle", "hold"]
    assert [(t.variant, t.fell) for t in trials] == [("ankle", False), ("hold", True)]


@pytest.mark.parametrize(
    ("second_variants", "push_seed", "direction", "gap_seed", "message"),
    [
        (["hold"], 8, "left", 0, "another push plan"),
        (["hold"], 7, "right", 0, "another push plan"),
        (["hold"], 7, "left", 3, "another push plan"),
        (["ankle"], 7, "left", 0, "in an earlier run"),
    ],
)
def test_runs_that_cannot_be_merged_are_refused(
    benchmark, tmp_path, capsys, second_variants, push_seed, direction, gap_seed, message
):
    first = _run(tmp_path / "a.json", ["ankle"])
    second = _run(tmp_path / "b.json", second_variants, push_seed, direction=direction, gap_seed=gap_seed)
    with pytest.raises(SystemExit):
        benchmark.main(["--from-json", first, "--from-json", second])
    error = capsys.readouterr().err
    assert "--from-json" in error and message in error


def test_an_unknown_gait_is_refused_before_any_walk(benchmark, tmp_path, capsys):
    with pytest.raises(SystemExit):
        benchmark.main(["--gait", str(tmp_path / "missing.json"), "--variant", "a=on/off"])
    assert "--gait" in capsys.readouterr().err


def test_a_run_of_another_gait_is_not_merged(benchmark, tmp_path, capsys):
    import argparse

    first = _run(tmp_path / "a.json", ["ankle"])  # no gait key: the paper gait
    same = _run(tmp_path / "b.json", ["Pw"], gait="paper")
    header, _, names, _ = benchmark.load_runs([first, same], argparse.ArgumentParser())
    assert header["gait"] == "paper" and names == ["ankle", "Pw"]
    other = _run(tmp_path / "c.json", ["Pw"], gait="default")
    with pytest.raises(SystemExit):
        benchmark.main(["--from-json", first, "--from-json", other])
    assert "another push plan" in capsys.readouterr().err


def test_the_plan_s_gait_reaches_every_walk(benchmark, monkeypatch):
    """The job's gait is the one the trial walks (the plumbing from --gait to the walker)."""
    import types

    import exostab.sim.walker as walker
    from exostab.experiments.lateral_push import plan_pushes
    from exostab.gait.gait_file import load_gait
    from exostab.gait.library import shipped_gait_path
    from exostab.model.description import load_description

    walked = []

    def fake_walk(description, gait, config, realisation, settings, **_):
        walked.append(gait)
        return types.SimpleNamespace(fell=False, steps_walked=settings.steps, fall_reason="")

    monkeypatch.setattr(walker, "simulate_walk", fake_walk)
    push = plan_pushes("left", 1, 100.0, 7)[0]
    for name in ("paper", "default"):
        trial = benchmark._walk(("left", push, "a=on/off", "ideal", 0, 3, name))
        assert not trial.fell
    names = load_description("atalante_loaded").joint_names
    for gait, name in zip(walked, ("paper", "default"), strict=True):
        expected = load_gait(shipped_gait_path(name), names)
        assert gait.provenance == expected.provenance
    assert walked[0].provenance != walked[1].provenance
