"""The gait commands and the shipped default gait."""

from __future__ import annotations

import json
from dataclasses import asdict
from pathlib import Path

import numpy as np
import pytest

from exostab.cli.main import main
from exostab.gait.check import check_gait
from exostab.gait.gait_file import load_gait, save_gait
from exostab.gait.library import default_gait_path, shipped_gait_path
from exostab.gait.settings import GaitConstraints, load_gait_config

ROOT = Path(__file__).resolve().parents[1]
DEFAULT_CONFIG = ROOT / "configs" / "default_gait.toml"


def last_json(capsys):
    return json.loads(capsys.readouterr().out.strip().splitlines()[-1])


def test_shipped_gait_passes_the_independent_check(capsys):
    assert main(["gait", "check", "default", "--json"]) == 0
    payload = last_json(capsys)
    assert payload["passed"] and len(payload["items"]) > 20


def test_shipped_gait_records_how_it_was_made(description):
    gait = load_gait(default_gait_path(), description.joint_names)
    constraints, transcription = load_gait_config(DEFAULT_CONFIG)
    assert gait.model_hash == description.content_hash()
    assert "configs/default_gait.toml" in gait.provenance["command"]
    recorded = gait.provenance["transcription"]
    assert {k: v for k, v in recorded.items() if k != "print_level"} == {
        k: v for k, v in asdict(transcription).items() if k != "print_level"
    }
    assert gait.solver["success"] and gait.solver["max_violation"] < 1e-6


def test_shipped_gait_meets_the_comfort_limits_with_margins(description):
    """Issue 14's comfort limits, measured by the independent check (not the optimiser): a soft
    flat strike, a pelvis within ±5°, the whole sole clearing the floor; and every inequality
    the optimum does not press keeps ≥ 5 % of margin."""
    report = check_gait(load_gait(default_gait_path(), description.joint_names), description)
    assert report.passed
    assert report.item("impact_vertical_speed").value >= -0.25
    assert report.item("impact_angular_speed").value <= 0.1
    assert report.item("pelvis_roll").value <= np.radians(5.0)
    assert report.item("swing_sole_clearance").passed
    assert report.thin_margins() == ()
    assert all(item.active is not None for item in report.items if item.scale > 0 and item.enforced >= 0)


def test_the_paper_gait_fails_the_comfort_limits(description):
    """The check can fail: the gait made before the comfort limits, held to today's defaults,
    lands too hard, rotates its foot and rolls its pelvis too far."""
    paper = load_gait(shipped_gait_path("paper"), description.joint_names)
    report = check_gait(paper, description, constraints=GaitConstraints())
    failing = {item.name for item in report.items if not item.passed}
    assert {"impact_vertical_speed", "impact_angular_speed", "pelvis_roll"} <= failing
    # Read with its own (recorded) limits it passes: limits it predates are not imposed on it.
    assert check_gait(paper, description).passed


@pytest.mark.slow  # the full IPOPT solve of the shipped gait
def test_shipped_gait_is_reproducible(description, tmp_path, capsys):
    """Re-running the recorded command gives the same gait. IPOPT is deterministic on one
    software stack; across stacks (CasADi/IPOPT/MUMPS/NumPy builds) the converged solutions
    differ within the NLP's tolerance: 1.9e-5 rad on one coefficient between the stack that made
    the shipped gait and CasADi 3.8.2 + NumPy 2.4.6 (2026-12-17). 1e-4 rad (0.006°) allows for
    that and still catches any change of the problem."""
    out = tmp_path / "gait.json"
    assert main(["gait", "optimize", "--config", str(DEFAULT_CONFIG), "--out", str(out), "--quiet"]) == 0
    fresh = load_gait(out, description.joint_names)
    shipped = load_gait(default_gait_path(), description.joint_names)
    np.testing.assert_allclose(
        fresh.domains[0].joint_coefficients, shipped.domains[0].joint_coefficients, atol=1e-4
    )


def test_broken_gait_fails_the_check(description, tmp_path, capsys):
    gait = load_gait(default_gait_path(), description.joint_names)
    coefficients = gait.domains[0].joint_coefficients.copy()
    coefficients[3, 3:5] += 0.4  # bend the stance knee mid-step: base and torques go off
    broken_domain = type(gait.domains[0])(**{**gait.domains[0].__dict__, "joint_coefficients": coefficients})
    broken = type(gait)(**{**gait.__dict__, "domains": (broken_domain,)})
    path = save_gait(broken, tmp_path / "broken.json")
    assert main(["gait", "check", str(path), "--json"]) == 1
    failing = {item["name"] for item in last_json(capsys)["items"] if not item["passed"]}
    assert failing


@pytest.mark.slow  # the FROST round trip is checked fast in test_frost.py; this is its CLI
def test_frost_export_import_round_trip(description, tmp_path, capsys):
    yaml_path = tmp_path / "gait.yaml"
    assert main(["gait", "export-frost", "default", "--out", str(yaml_path)]) == 0
    gait_path = tmp_path / "imported.json"
    assert main(["gait", "import-frost", str(yaml_path), "--out", str(gait_path), "--json"]) == 0
    payload = last_json(capsys)
    assert abs(payload["step_length"] - 0.12) < 1e-3 and abs(payload["step_width"] - 0.29) < 1e-3
    imported = load_gait(gait_path, description.joint_names)
    shipped = load_gait(default_gait_path(), description.joint_names)
    np.testing.assert_allclose(
        imported.domains[0].joint_coefficients, shipped.domains[0].joint_coefficients, atol=1e-12
    )


def test_bad_gait_file_is_a_one_line_error(tmp_path, capsys):
    path = tmp_path / "bad.json"
    document = json.loads(default_gait_path().read_text())
    document["domains"][0]["joints"].pop("LeftSagittalKneeJoint")
    path.write_text(json.dumps(document))
    assert main(["gait", "check", str(path)]) == 2
    error = capsys.readouterr().err.strip()
    assert "domains[0].joints.LeftSagittalKneeJoint: missing" in error and "\n" not in error


@pytest.mark.parametrize("content", ["[transcription]\nintervals = 1\n", "[constraints]\nfriction = 1\n"])
def test_optimize_rejects_a_bad_config_and_writes_nothing(tmp_path, capsys, content):
    config = tmp_path / "bad.toml"
    config.write_text(content)
    out = tmp_path / "gait.json"
    assert main(["gait", "optimize", "--config", str(config), "--out", str(out)]) == 2
    assert not out.exists()
