"""Torso-mass gait families (issue 11): the problem a member re-solves, the family on disk, the
member a calibrated walk picks, and the CLI."""

from __future__ import annotations

import dataclasses
import json
import math
from types import SimpleNamespace

import numpy as np
import pytest

from exostab.cli.main import main
from exostab.control.controller import ControllerConfig
from exostab.errors import ConfigError
from exostab.gait.gait_file import load_gait
from exostab.gait.library import gait_path
from exostab.gait.settings import (
    GaitConstraints,
    Transcription,
    constraints_from_dict,
    constraints_record,
    transcription_from_dict,
)
from exostab.gait.torso_family import (
    FAMILY_FILE,
    TORSO_BODY,
    gait_problem_settings,
    load_torso_family,
    solve_torso_family,
    torso_mass_scale_estimate,
    torso_scaled,
)
from exostab.sim.reality_gap import load_reality_gap, sample_gap
from exostab.sim.walker import WalkSettings, simulate_walk

CALIBRATED = "standing_calibration"


@pytest.fixture(scope="module")
def paper(description):
    return load_gait(gait_path("paper"), description.joint_names)


def test_the_estimate_puts_the_weight_difference_on_the_torso(description):
    total = sum(body.inertial.mass for body in description.bodies)
    torso = description.body(TORSO_BODY).inertial.mass
    assert torso_mass_scale_estimate(1.0, description) == 1.0
    # A torso 10 % heavier adds 0.1 · m_torso to the weight the soles carry.
    assert torso_mass_scale_estimate(1.0 + 0.1 * torso / total, description) == pytest.approx(1.1)


def test_a_scaled_body_keeps_its_shape_and_the_other_bodies(description):
    scaled = description.with_body_mass_scaled(TORSO_BODY, 1.2, (0.01, 0.0, 0.0), name="x", title="x")
    before, after = description.body(TORSO_BODY).inertial, scaled.body(TORSO_BODY).inertial
    assert after.mass == pytest.approx(1.2 * before.mass)
    np.testing.assert_allclose(after.inertia_diag, 1.2 * np.asarray(before.inertia_diag))
    np.testing.assert_allclose(np.subtract(after.com, before.com), (0.01, 0.0, 0.0), atol=1e-15)
    assert after.inertia_quat == before.inertia_quat
    others = [b.inertial for b in description.bodies if b.name != TORSO_BODY]
    assert others == [b.inertial for b in scaled.bodies if b.name != TORSO_BODY]


def test_the_reality_gap_scales_the_torso_the_same_way(description):
    realisation = sample_gap(load_reality_gap("hardware"), 7)
    expected = description.with_body_mass_scaled(
        TORSO_BODY, realisation.torso_mass_scale, realisation.torso_com_offset, name="x", title="x"
    )
    assert realisation.description(description).body(TORSO_BODY) == expected.body(TORSO_BODY)


def test_the_paper_gaits_problem_is_read_back_without_the_limits_it_predates(paper):
    constraints, transcription = gait_problem_settings(paper)
    # Solved before the comfort limits and the jerk cost existed: those are off.
    assert constraints.impact_angular_speed_max == math.inf
    assert constraints.swing_sole_clearance == 0.0
    assert transcription.jerk_weight == 0.0
    # ... and a constraints table written back is valid JSON that reads as the same limits.
    record = constraints_record(constraints)
    json.dumps(record, allow_nan=False)
    assert constraints_from_dict(record) == constraints
    assert constraints_from_dict(constraints_record(GaitConstraints())) == GaitConstraints()
    assert transcription_from_dict(dataclasses.asdict(Transcription())) == Transcription()


def test_the_shipped_default_gait_keeps_its_jerk_cost(description):
    default = load_gait(gait_path("default"), description.joint_names)
    assert gait_problem_settings(default)[1].jerk_weight == Transcription().jerk_weight


def test_a_gait_without_its_settings_is_refused(paper):
    bare = dataclasses.replace(paper, provenance={})
    with pytest.raises(ConfigError, match="provenance transcription"):
        gait_problem_settings(bare)


class StubSolve:
    """Records each solve; 'solves' by returning the warm start (a real member is a slow test)."""

    def __init__(self, fail=()):
        self.calls = []
        self.fail = fail

    def __call__(self, description, constraints, transcription, warm_start, provenance):
        scale = provenance["torso_family"]["torso_mass_scale"]
        self.calls.append((scale, description, warm_start, provenance))
        return SimpleNamespace(
            success=scale not in self.fail,
            status="Solve_Succeeded" if scale not in self.fail else "Infeasible_Problem_Detected",
            iterations=3,
            solve_time=0.1,
            gait=warm_start,
        )


def test_a_family_is_solved_outward_from_the_base_and_survives_a_failed_member(description, paper, tmp_path):
    solve = StubSolve(fail=(1.15,))
    family = solve_torso_family(
        description, paper, "paper", tmp_path, (1.2, 1.0, 1.1, 1.15, 1.05), solve=solve
    )
    assert [call[0] for call in solve.calls] == [1.05, 1.1, 1.15, 1.2]
    torso = description.body(TORSO_BODY).inertial.mass
    for scale, scaled, _, provenance in solve.calls:
        assert scaled.body(TORSO_BODY).inertial.mass == pytest.approx(scale * torso)
        assert provenance["model"]["content_hash"] == scaled.content_hash()
    # Warm starts: the nearest member already solved (1.15 failed, so 1.2 starts from 1.1).
    assert solve.calls[3][3]["warm_start"] == "torso factor 1.1"
    assert [m.torso_mass_scale for m in family.members] == [1.0, 1.05, 1.1, 1.15, 1.2]
    assert [m.usable for m in family.members] == [True, True, True, False, True]
    loaded = load_torso_family(tmp_path)
    assert loaded == family
    assert loaded.is_base(paper)
    assert loaded.nearest(0.8).torso_mass_scale == 1.0  # no lighter member: the base
    assert loaded.nearest(1.16).torso_mass_scale == 1.2  # the failed 1.15 is skipped
    assert loaded.nearest(1.125).torso_mass_scale == 1.1  # a tie goes to the lighter
    # Covered: within the members' factors ± half their closest spacing (0.025 here).
    assert loaded.covers(0.98) and loaded.covers(1.22) and not loaded.covers(1.23)
    assert not loaded.covers(0.97)
    member = loaded.nearest(1.05)
    assert loaded.gait(member, description.joint_names).nodes["x"].shape == paper.nodes["x"].shape


def test_a_family_refuses_bad_factors_and_another_model(description, paper, tmp_path):
    for scales, match in (((1.1, 1.2), "1 among"), ((1.0, 1.1, 1.1), "distinct"), ((1.0, 3.0), "in \\[0.5")):
        with pytest.raises(ConfigError, match=match):
            solve_torso_family(description, paper, "paper", tmp_path / "a", scales, solve=StubSolve())
    other = description.with_body_mass_scaled(TORSO_BODY, 1.1, name="other", title="other")
    with pytest.raises(ConfigError, match="made for model"):
        solve_torso_family(other, paper, "paper", tmp_path / "b", solve=StubSolve())
    assert not (tmp_path / "a").exists() and not (tmp_path / "b").exists()


@pytest.fixture
def family_dir(description, paper, tmp_path):
    solve_torso_family(description, paper, "paper", tmp_path, (1.0, 1.2), solve=StubSolve())
    return tmp_path


@pytest.mark.parametrize(
    ("edit", "match"),
    [
        (lambda d: d.update(format="other"), "format"),
        (lambda d: d.update(format_version=9), "format_version"),
        (lambda d: d["members"][1].update(torso_mass_scale=1.0), "distinct"),
        (lambda d: d["members"][1].update(file="../x.json"), "file"),
        (lambda d: d["members"][1].update(file="gone.json"), "does not exist"),
        (lambda d: d["members"][0].update(status="Solve_Succeeded"), "base gait"),
        (lambda d: d["members"][1].pop("status"), "status: missing"),
        (lambda d: d.pop("members"), "members: missing"),
    ],
)
def test_a_bad_family_index_is_one_clear_error(family_dir, edit, match):
    document = json.loads((family_dir / FAMILY_FILE).read_text())
    edit(document)
    (family_dir / FAMILY_FILE).write_text(json.dumps(document))
    with pytest.raises(ConfigError, match=match):
        load_torso_family(family_dir)


def test_a_member_changed_after_solving_is_refused(family_dir, description):
    family = load_torso_family(family_dir)
    member = family.nearest(1.2)
    path = family_dir / member.file
    path.write_text(path.read_text().replace('"step_length"', ' "step_length"', 1))
    with pytest.raises(ConfigError, match="sha256"):
        family.gait(member, description.joint_names)
    with pytest.raises(ConfigError, match="expected a directory with family.json"):
        load_torso_family(family_dir / "missing")


def _heavy(seed: int):
    realisation = sample_gap(load_reality_gap("hardware"), seed)
    return dataclasses.replace(realisation, torso_mass_scale=1.2, torso_com_offset=(0.0, 0.0, 0.0))


def test_a_calibrated_walk_walks_the_member_of_the_weight_it_measured(description, paper, family_dir):
    config = ControllerConfig.from_components("on", CALIBRATED)
    family = load_torso_family(family_dir)
    with_family = simulate_walk(
        description, paper, config, _heavy(3), WalkSettings(steps=2, torso_family=family)
    )
    assert with_family.torso_family["member"] == 1.2 and with_family.torso_family["covered"]
    assert with_family.torso_family["torso_mass_scale_estimate"] == pytest.approx(1.2, abs=0.03)
    assert with_family.summary()["torso_family"] == with_family.torso_family
    # The stub's member is the base gait itself, so the walk is the same to the bit.
    plain = simulate_walk(description, paper, config, _heavy(3), WalkSettings(steps=2))
    assert plain.torso_family is None
    assert (with_family.steps_walked, with_family.time) == (plain.steps_walked, plain.time)
    assert with_family.pelvis_roll_rms == plain.pelvis_roll_rms


def test_a_family_walk_needs_the_calibration_and_the_family_gait(description, paper, gait, family_dir):
    family = load_torso_family(family_dir)
    settings = WalkSettings(steps=1, torso_family=family)
    with pytest.raises(ConfigError, match="standing calibration"):
        simulate_walk(description, paper, ControllerConfig(), _heavy(0), settings)
    with pytest.raises(ConfigError, match="another gait"):
        simulate_walk(
            description, gait, ControllerConfig.from_components("on", CALIBRATED), _heavy(0), settings
        )


def test_the_cli_refuses_a_family_without_the_base_and_a_missing_family(capsys, tmp_path):
    code = main(["gait", "torso-family", "--scales", "1.1,1.2", "--out", str(tmp_path / "out")])
    assert code == 2
    error = capsys.readouterr().err.strip().splitlines()
    assert len(error) == 1 and "1 among" in error[0]
    assert not (tmp_path / "out").exists()
    code = main(["walk", "--hips", CALIBRATED, "--torso-family", str(tmp_path / "none"), "--steps", "1"])
    assert code == 2
    assert "family.json" in capsys.readouterr().err


@pytest.mark.slow
def test_the_paper_gaits_problem_re_solved_gives_the_paper_gait_back(description, paper):
    from exostab.gait.collocation import optimize_gait

    constraints, transcription = gait_problem_settings(paper)
    result = optimize_gait(description, constraints, transcription, paper, {})
    assert result.success
    assert result.cost == pytest.approx(paper.solver["cost"], rel=1e-6)
    for ours, theirs in zip(result.gait.domains, paper.domains, strict=True):
        np.testing.assert_allclose(ours.joint_coefficients, theirs.joint_coefficients, atol=1e-4)


@pytest.mark.slow
def test_a_real_member_converges_and_passes_the_gait_check_on_its_model(description, paper, tmp_path):
    from exostab.gait.check import check_gait

    code = main(
        ["gait", "torso-family", "--gait", "paper", "--scales", "1,1.1", "--out", str(tmp_path), "--json"]
    )
    assert code == 0
    family = load_torso_family(tmp_path)
    member = family.nearest(1.1)
    assert member.torso_mass_scale == 1.1 and member.status == "Solve_Succeeded"
    heavy = family.gait(member, description.joint_names)
    assert heavy.provenance["torso_family"]["torso_mass_scale"] == 1.1
    scaled = torso_scaled(description, 1.1)
    assert heavy.model_hash == scaled.content_hash()
    assert check_gait(heavy, scaled).passed


FAMILY_SPEC = """
name = "family"
seeds = 1
horizon_steps = 1
profile = "hardware"
gait = "paper"

[[variants]]
name = "calibrated"
components = "on"
hips = "standing_calibration"
{family}

[sample]
torso_mass_scale = 1.2
"""


def test_a_campaign_variant_walks_a_torso_family(family_dir, tmp_path):
    from exostab.campaign.rollout import row_columns, run_rollout
    from exostab.campaign.spec import load_campaign_spec

    plain = tmp_path / "plain.toml"
    plain.write_text(FAMILY_SPEC.format(family=""))
    with_family = family_dir / "spec.toml"  # the family's folder, relative to the spec
    with_family.write_text(FAMILY_SPEC.format(family='torso_family = "."'))
    spec = load_campaign_spec(with_family)
    assert spec.variants[0].torso_family == str(family_dir.resolve())
    assert spec.content_hash != load_campaign_spec(plain).content_hash
    row = run_rollout(spec, 0)
    assert row["status"] == "ok", row
    # The row says what the walk chose; a spec without a family keeps its columns.
    assert row["torso_mass_scale_estimate"] > 1.15 and row["torso_family_member"] == 1.2
    assert row["torso_family_covered"] is True
    assert set(row) == set(row_columns(spec)) | {"wall_time"}
    assert "torso_family_member" not in row_columns(load_campaign_spec(plain))
    bad = tmp_path / "bad.toml"
    bad.write_text(FAMILY_SPEC.format(family='torso_family = "nowhere"'))
    with pytest.raises(ConfigError, match=r"variants\[0\]\.torso_family: torso family"):
        load_campaign_spec(bad)


def test_compare_walks_the_family_in_its_hips_variant_only(description, paper, family_dir, capsys, tmp_path):
    from exostab.experiments.walking import compare_walks

    family = load_torso_family(family_dir)
    variants = {"ankle": "on", "calibrated": ("on", CALIBRATED)}
    result = compare_walks(
        description, paper, load_reality_gap("ideal"), 1, 1, 1, variants=variants, torso_family=family
    )
    assert result.walks["ankle"][0].torso_family is None
    assert result.walks["calibrated"][0].torso_family["member"] == 1.0  # the ideal robot reads × 1
    code = main(["compare", "--torso-family", str(family_dir), "--seeds", "1", "--out", str(tmp_path / "c")])
    assert code == 2
    assert "expected --hips" in capsys.readouterr().err
    assert not (tmp_path / "c").exists()


def test_a_user_heavier_than_the_family_covers_walks_the_gait_itself(description, paper, family_dir):
    # A torso × 1.5 reads beyond the × 1.2 member: the walk keeps the base gait.
    realisation = dataclasses.replace(_heavy(3), torso_mass_scale=1.5)
    config = ControllerConfig.from_components("on", CALIBRATED)
    family = load_torso_family(family_dir)
    result = simulate_walk(
        description, paper, config, realisation, WalkSettings(steps=1, torso_family=family)
    )
    assert result.torso_family["torso_mass_scale_estimate"] > 1.3
    assert result.torso_family["member"] == 1.0 and not result.torso_family["covered"]
