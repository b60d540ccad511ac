"""Patient-tailored gaits (``exostab gait library``), gait provenance hashes, the COP centre
setting, and the tailored-gait benchmark's table."""

from __future__ import annotations

import dataclasses
import importlib.util
import json
import math
from pathlib import Path

import numpy as np
import pytest

from exostab.cli.main import main
from exostab.errors import ConfigError
from exostab.gait.collocation import GaitResult
from exostab.gait.gait_file import load_gait
from exostab.gait.provenance import gait_provenance, model_record
from exostab.gait.settings import (
    GaitConstraints,
    Transcription,
    config_hash,
    cop_centre_in_sole,
    load_gait_config,
)
from exostab.gait.tailoring import (
    INDEX_FORMAT,
    LibraryGrid,
    LibraryPoint,
    load_library_index,
    nearest,
    solve_library,
)
from exostab.model.patient import Patient, patient_description

ROOT = Path(__file__).resolve().parents[1]


def last_json(capsys):
    return json.loads(capsys.readouterr().out.strip().splitlines()[-1])


# ------------------------------------------------------------------ option validation


@pytest.mark.parametrize(
    ("arguments", "message"),
    [
        (["--users", "20:1.70"], "expected a user mass in [30, 150] kg, got 20"),
        (["--users", "60:3"], "expected a user height in [1.2, 2.2] m, got 3"),
        (["--users", "60"], "expected MASS:HEIGHT pairs"),
        (["--users", "60:1.7,60:1.7"], "expected distinct users"),
        (["--users", "nan:1.7"], "expected MASS:HEIGHT pairs"),
        (["--step-lengths", "0.1,abc"], "got 'abc'"),
        (["--step-lengths", "2"], "expected numbers in [-1, 1] m, got 2"),
        (["--durations", "0"], "expected numbers in (0, 10] s, got 0"),
        (["--durations", "1,1"], "expected distinct numbers"),
    ],
)
def test_library_options_are_checked_before_any_work(tmp_path, capsys, arguments, message):
    out = tmp_path / "library"
    with pytest.raises(SystemExit) as exit_info:
        main(["gait", "library", "--out", str(out), *arguments])
    assert exit_info.value.code == 2
    error = capsys.readouterr().err.strip().splitlines()[-1]
    assert message in error and error.startswith("exostab gait library: error: argument")
    assert not out.exists()


def test_library_output_that_is_a_file_is_one_line_error(tmp_path, capsys):
    target = tmp_path / "taken"
    target.write_text("x")
    assert main(["gait", "library", "--out", str(target)]) == 2
    assert "exists and is not a directory" in capsys.readouterr().err


def test_library_config_errors_name_the_field(tmp_path, capsys):
    config = tmp_path / "bad.toml"
    config.write_text('[constraints]\ncop_center = "toe"\n')
    assert main(["gait", "library", "--out", str(tmp_path / "lib"), "--config", str(config)]) == 2
    assert "constraints.cop_center: expected one of ankle, sole, got 'toe'" in capsys.readouterr().err


def test_grid_rejects_what_the_cli_rejects():
    with pytest.raises(ConfigError, match="distinct"):
        LibraryGrid(users=((60.0, 1.7),), step_lengths=(0.1, 0.1), step_durations=(1.0,))
    with pytest.raises(ConfigError, match="mass"):
        LibraryGrid(users=((10.0, 1.7),), step_lengths=(0.1,), step_durations=(1.0,))
    with pytest.raises(ConfigError, match="share the file"):
        LibraryGrid(users=((60.0, 1.7),), step_lengths=(0.1201, 0.1202), step_durations=(1.0,))
    with pytest.raises(ConfigError, match="at most"):
        LibraryGrid(
            users=tuple((30.0 + i / 10, 1.7) for i in range(101)),
            step_lengths=tuple(0.01 * i for i in range(1, 11)),
            step_durations=(1.0,),
        )


def test_nearest_neighbour_weighs_each_axis_by_its_scale():
    a = LibraryPoint(65.8, 1.75, 0.12, 1.0)
    heavier = LibraryPoint(75.8, 1.75, 0.12, 1.0)  # 10 kg: distance 1
    longer = LibraryPoint(65.8, 1.75, 0.16, 1.0)  # 4 cm: distance 2
    assert nearest(a, [longer, heavier]) == heavier
    assert nearest(a, []) is None


# ------------------------------------------------------------------ the library on a fake solver


class FakeSolver:
    """Stands in for a built problem + GaitSolver: returns the shipped gait with the targets and
    provenance it was asked for; fails on the step lengths in ``fail``."""

    calls: list[dict] = []

    def __init__(self, gait, description, fail=()):
        self.gait, self.description, self.fail = gait, description, fail
        self.build_time = 1.5

    def solve(self, step_length, step_duration, warm, provenance):
        FakeSolver.calls.append({"step_length": step_length, "warm": warm})
        success = step_length not in self.fail
        gait = dataclasses.replace(
            self.gait,
            model_name=self.description.name,
            model_hash=self.description.content_hash(),
            step_length=step_length,
            provenance=provenance,
        )
        return GaitResult(
            status="Solve_Succeeded" if success else "Maximum_Iterations_Exceeded",
            success=success,
            iterations=7,
            cost=100.0 * step_length,
            max_violation=1e-9,
            violations={},
            build_time=0.0,
            solve_time=0.25,
            gait=gait,
        )


def test_library_writes_gaits_and_an_index_with_provenance_hashes(tmp_path, gait):
    FakeSolver.calls = []
    seeds = []

    def factory(description, constraints, transcription, warm_start):
        seeds.append((description.name, constraints.step_length, warm_start))
        return FakeSolver(gait, description, fail=(0.14,))

    grid = LibraryGrid(users=((50.0, 1.6), (90.0, 1.9)), step_lengths=(0.10, 0.14), step_durations=(1.0,))
    progress = []
    result = solve_library(
        grid,
        tmp_path,
        GaitConstraints(),
        Transcription(),
        gait,
        seed_label="shipped",
        solver_factory=factory,
        check=False,
        progress=lambda done, total, entry: progress.append((done, total, entry.status)),
    )
    # One problem per user; the first from the seed gait, the second from the first user's gait.
    assert [s[0] for s in seeds] == ["atalante_patient_50kg_1.6m", "atalante_patient_90kg_1.9m"]
    assert seeds[0][2] is gait and seeds[1][2] is not gait and seeds[1][2].step_length == 0.10
    # Within a user the second point is warm-started from the first; a failed solve is a row.
    assert FakeSolver.calls[0]["warm"] is None and FakeSolver.calls[1]["warm"] is not None
    assert [p[0] for p in progress] == [1, 2, 3, 4] and progress[1][2] == "Maximum_Iterations_Exceeded"
    assert result.solved == 2
    index = load_library_index(tmp_path)
    assert index["format"] == INDEX_FORMAT and index["seed_gait"] == "shipped"
    rows = index["entries"]
    assert [(r["user_mass"], r["step_length"], r["success"]) for r in rows] == [
        (50.0, 0.10, True),
        (50.0, 0.14, False),
        (90.0, 0.10, True),
        (90.0, 0.14, False),
    ]
    assert rows[1]["file"] is None and not (tmp_path / LibraryPoint(50.0, 1.6, 0.14, 1.0).file_name).exists()
    assert rows[0]["build_time"] == 1.5 and rows[1]["build_time"] == 0.0
    assert "warm start from 50 kg / 1.6 m, L 0.1 m" in rows[1]["warm_start"]
    # Each written gait's provenance carries the same hashes as its index row.
    for row in (rows[0], rows[2]):
        patient = patient_description(Patient(mass=row["user_mass"], height=row["user_height"]))
        written = load_gait(tmp_path / row["file"], patient.joint_names)
        assert written.provenance["model_hash"] == row["model_hash"] == patient.content_hash()
        assert written.provenance["config_hash"] == row["config_hash"]
        targets = dataclasses.replace(GaitConstraints(), step_length=row["step_length"])
        assert row["config_hash"] == config_hash(targets, Transcription())
        assert written.provenance["model"]["user_mass"] == row["user_mass"]
    assert rows[0]["config_hash"] != rows[1]["config_hash"]  # the targets are part of the config


def test_library_survives_a_problem_that_cannot_be_built(tmp_path, gait):
    def factory(description, constraints, transcription, warm_start):
        raise RuntimeError("casadi exploded")

    grid = LibraryGrid(users=((65.8, 1.75),), step_lengths=(0.12,), step_durations=(1.0, 1.1))
    result = solve_library(grid, tmp_path, solver_factory=factory, check=False)
    assert result.solved == 0
    assert [entry.status for entry in result.entries] == ["error: casadi exploded"] * 2
    row = load_library_index(tmp_path)["entries"][0]
    assert row["cost"] is None and row["file"] is None  # NaN is not JSON


def test_library_records_the_independent_checks_verdict(tmp_path, gait, monkeypatch):
    import exostab.gait.tailoring as tailoring
    from exostab.cli.gait import format_library_table

    checked = []

    def fake_check(gait, description):
        checked.append(description.name)
        return False, ("swing_penetration[right_stance]: -0.0093 vs -0.001 m",)

    monkeypatch.setattr(tailoring, "_check", fake_check)
    grid = LibraryGrid(users=((50.0, 1.6),), step_lengths=(0.12,), step_durations=(1.0,))
    solve_library(grid, tmp_path, solver_factory=lambda d, c, t, w: FakeSolver(gait, d))
    assert checked == ["atalante_patient_50kg_1.6m"]  # on the gait's own model
    rows = load_library_index(tmp_path)["entries"]
    assert rows[0]["check_passed"] is False and rows[0]["file"]  # written all the same
    table = format_library_table(rows)
    assert "FAIL" in table and "check fails: swing_penetration[right_stance]" in table


@pytest.mark.slow  # two real IPOPT solves on the patient model (derivatives derived once, ~25 s)
def test_library_command_solves_a_user_and_re_solves_warm(tmp_path, capsys):
    out = tmp_path / "library"
    config = tmp_path / "coarse.toml"
    config.write_text("[transcription]\nintervals = 4\nmax_iterations = 300\n")
    arguments = ["gait", "library", "--out", str(out), "--config", str(config), "--users", "65.8:1.75"]
    assert main([*arguments, "--step-lengths", "0.12,0.13", "--warm-start", "none", "--json"]) == 0
    payload = last_json(capsys)
    assert payload["solved"] == 2
    first, second = payload["entries"]
    assert second["warm_start"].startswith("warm start from") and second["iterations"] < first["iterations"]
    description = patient_description(Patient())
    written = load_gait(out / first["file"], description.joint_names)
    assert written.model_hash == description.content_hash() == written.provenance["model_hash"]


# ------------------------------------------------------------------ provenance and hashes


def test_config_hash_ignores_verbosity_and_the_neutral_cop_centre_but_not_the_problem():
    base = config_hash(GaitConstraints(), Transcription())
    assert config_hash(GaitConstraints(), Transcription(print_level=0)) == base
    assert config_hash(GaitConstraints(cop_center="ankle"), Transcription()) == base
    assert config_hash(GaitConstraints(cop_center="sole"), Transcription()) != base
    assert config_hash(GaitConstraints(step_length=0.13), Transcription()) != base
    assert config_hash(GaitConstraints(), Transcription(intervals=10)) != base
    constraints, transcription = load_gait_config(ROOT / "configs" / "default_gait.toml")
    assert config_hash(constraints, transcription) == base


def test_provenance_records_the_model_and_both_hashes():
    description = patient_description(Patient(mass=50.0, height=1.6))
    model = model_record(description, "patient", user_mass=50.0, user_height=1.6)
    provenance = gait_provenance(
        model, GaitConstraints(), Transcription(), "exostab gait optimize", warm_start=None
    )
    assert provenance["model"] == {
        "source": "patient",
        "user_mass": 50.0,
        "user_height": 1.6,
        "name": "atalante_patient_50kg_1.6m",
        "content_hash": description.content_hash(),
    }
    assert provenance["model_hash"] == description.content_hash()
    assert provenance["config_hash"] == config_hash(GaitConstraints(), Transcription())
    assert provenance["constraints"]["impact_vertical_speed"] == list(GaitConstraints().impact_vertical_speed)
    json.dumps(provenance)  # JSON-ready


def test_gait_optimize_passes_the_patient_and_the_hashes_to_the_gait(tmp_path, monkeypatch):
    import exostab.gait.collocation as collocation
    from exostab.errors import ExostabError

    recorded = []

    def fake_optimize(description, constraints, transcription, warm_start, provenance, derivatives):
        recorded.append((description, constraints, transcription, provenance))
        raise ExostabError("not solved in a fast test")

    monkeypatch.setattr(collocation, "optimize_gait", fake_optimize)
    arguments = ["gait", "optimize", "--model", "patient", "--user-mass", "90", "--user-height", "1.9"]
    assert main([*arguments, "--out", str(tmp_path / "g.json"), "--quiet"]) == 2
    description, constraints, transcription, provenance = recorded[0]
    assert provenance["model"]["source"] == "patient" and provenance["model"]["user_mass"] == 90.0
    assert provenance["model_hash"] == description.content_hash() == provenance["model"]["content_hash"]
    assert description.name == "atalante_patient_90kg_1.9m"
    assert provenance["config_hash"] == config_hash(constraints, transcription)
    assert main(["gait", "optimize", "--out", str(tmp_path / "g.json"), "--quiet"]) == 2
    assert recorded[1][3]["model"] == {
        "source": "atalante_loaded",
        "name": "atalante_loaded",
        "content_hash": recorded[1][0].content_hash(),
    }


# ------------------------------------------------------------------ COP centre


def test_cop_centre_is_the_ankle_or_the_sole_box_centre(description):
    foot = description.foot("right")
    np.testing.assert_array_equal(
        cop_centre_in_sole(GaitConstraints(), foot), foot.position_ankle_in_sole[:2]
    )
    np.testing.assert_array_equal(cop_centre_in_sole(GaitConstraints(cop_center="sole"), foot), [0.0, 0.0])
    with pytest.raises(ConfigError, match="cop_center"):
        GaitConstraints(cop_center="toe")


def test_frost_like_rectangle_is_80_percent_of_the_sole_centred_on_it(description):
    constraints, _ = load_gait_config(ROOT / "configs" / "gaits" / "frost_like.toml")
    foot = description.foot("right")
    half = foot.sole_half_extent_in_foot[:2]
    centre = cop_centre_in_sole(constraints, foot)
    low = centre - np.array([constraints.cop_length, constraints.cop_width]) / 2
    high = centre + np.array([constraints.cop_length, constraints.cop_width]) / 2
    np.testing.assert_allclose(low, -0.8 * half, atol=1e-5)
    np.testing.assert_allclose(high, 0.8 * half, atol=1e-5)


def test_the_transcriptions_cop_rows_use_the_centre(description):
    """The collocation's COP rows (the four sides, multiplied through by F_z) hold for a COP at
    the sole centre with cop_center 'sole', and not with the ankle-centred default rectangle
    (the sole centre is 60 mm ahead of the ankle, the rectangle reaches 48 mm)."""
    import casadi as cs

    from exostab.gait.collocation.transcription import POINT_LAYOUT, point_function
    from exostab.gait.dynamics import build_floating_base_dynamics
    from exostab.gait.hybrid import symmetric_one_domain

    dynamics = build_floating_base_dynamics(description)
    domain = symmetric_one_domain().domains[0]
    scale = description.total_mass * description.gravity
    wrench = np.array([0.0, 0.0, 1.0, 0.0, 0.0, 0.0])  # F_z = m g, no moment: COP at the sole origin
    zeros = np.zeros(18)
    rows = {}
    for centre in ("ankle", "sole"):
        function = point_function(dynamics, domain, GaitConstraints(cop_center=centre), scale, np.ones(12))
        outputs = np.array(function(zeros, zeros, zeros, np.zeros(12), wrench)).ravel()
        rows[centre] = outputs[POINT_LAYOUT["cop"]]
    assert np.all(rows["sole"] < 0)
    assert np.any(rows["ankle"] > 0)
    del cs


# ------------------------------------------------------------------ the benchmark's table


def _benchmark():
    spec = importlib.util.spec_from_file_location("tailored_gaits", ROOT / "benchmarks" / "tailored_gaits.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_benchmark_summary_pairs_seeds_and_counts_reaching_the_target():
    benchmark = _benchmark()

    def row(variant, seed, steps):
        return {
            "variant": variant,
            "seed": seed,
            "steps_walked": steps,
            "pelvis_roll_rms": math.radians(1.0),
            "pelvis_pitch_rms": math.radians(2.0),
            "torque_rms": 10.0,
            "torque_peak_ratio": 0.5,
            "torque_p99_ratio": 0.4,
            "torque_squared_per_step": 1000.0,
        }

    rows = [row("default", s, n) for s, n in enumerate((20, 5, 7))]
    rows += [row("tailored", s, n) for s, n in enumerate((20, 3, 20))]
    summary = benchmark.summarize(rows, target_steps=20)
    assert summary["variants"]["default"]["steps_median"] == 7.0
    assert summary["variants"]["tailored"]["reached"] == pytest.approx(2 / 3)
    assert summary["tailored_at_least_default"] == 2 and summary["tailored_more"] == 1
    table = benchmark.format_table("title", summary, 20)
    assert "seeds with tailored steps >= default: 2/3 (more: 1)" in table
    assert "1.00°" in table and "2.00°" in table
