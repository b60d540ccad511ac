"""Robustness campaigns: spec validation, determinism, crash rows, resume after a killed pool,
the Ray backend, the report and the CLI, all on one tiny campaign (2 variants × 4 seeds × 2
steps in the ideal profile with every parameter sampled). The tests that run the whole campaign
(or compare against a full run of it) are marked slow; the fast ones use one rollout."""

from __future__ import annotations

import json
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import pytest

from exostab.campaign import rollout as rollout_module
from exostab.campaign.report import summarize_results, wilson_interval, write_report
from exostab.campaign.rollout import run_rollout
from exostab.campaign.runner import run_campaign
from exostab.campaign.sampling import plan_rollout, realise_gap
from exostab.campaign.spec import load_campaign_spec
from exostab.campaign.store import CampaignBusyError, CampaignStore, part_paths, read_manifest, read_results
from exostab.cli.main import main as exostab_main
from exostab.errors import ConfigError

TINY = """
name = "tiny"
seed = 11
seeds = 4
horizon_steps = 2
profile = "ideal"

[[variants]]
name = "off"
components = "off"

[[variants]]
name = "ik+pelvis"
components = "pelvis_loop, swing_foot_ik"

[sample]
push_peak_force = [0.0, 80.0]
push_direction_deg = [0.0, 360.0]
push_start = [0.5, 1.5]
push_duration = [0.1, 0.2]
ground_height_std = [0.0, 0.002]
ground_tilt_max_deg = [0.0, 1.0]
torso_mass_scale = [0.95, 1.05]
torso_com_offset_x = [-0.01, 0.01]
torso_com_offset_y = [-0.01, 0.01]
flex_stiffness_scale = [0.8, 1.2]
sensor_noise_scale = [0.5, 1.5]
"""


def _compare(frame: pd.DataFrame, reference: pd.DataFrame) -> None:
    """Same rows, bit for bit, except the wall time."""
    pd.testing.assert_frame_equal(
        frame.drop(columns="wall_time").reset_index(drop=True),
        reference.drop(columns="wall_time").reset_index(drop=True),
        check_exact=True,
    )


@pytest.fixture(scope="module")
def spec_path(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("spec") / "tiny.toml"
    path.write_text(TINY)
    return path


@pytest.fixture(scope="module")
def spec(spec_path):
    return load_campaign_spec(spec_path)


@pytest.fixture(scope="module")
def reference(spec, tmp_path_factory):
    """An uninterrupted serial run of the tiny campaign: (results dir, rows). Only slow tests
    use it (8 rollouts)."""
    out = tmp_path_factory.mktemp("reference") / "run"
    summary = run_campaign(spec, out, workers=1)
    assert summary.complete and summary.ran == spec.rollouts == 8 and summary.errors == 0
    return out, read_results(out)


@pytest.fixture(scope="module")
def partial_run(spec, tmp_path_factory) -> Path:
    """A results directory that holds rollout 0 only (one part)."""
    out = tmp_path_factory.mktemp("partial") / "run"
    with CampaignStore(out, spec) as store:
        store.write_part([run_rollout(spec, 0)])
    return out


# --------------------------------------------------------------------------- spec and sampling


def test_spec_parses_variants_ranges_and_hash(spec, spec_path, tmp_path):
    assert [v.components for v in spec.variants] == ["off", "swing_foot_ik,pelvis_loop"]
    assert spec.rollouts == 8 and len(spec.sample) == 11 and len(spec.content_hash) == 64
    # The hash covers content, not location; any change of a value changes it.
    moved = tmp_path / "elsewhere.toml"
    moved.write_text(TINY)
    assert load_campaign_spec(moved).content_hash == spec.content_hash
    moved.write_text(TINY.replace("seeds = 4", "seeds = 5"))
    assert load_campaign_spec(moved).content_hash != spec.content_hash


def test_variants_of_one_seed_share_their_disturbances(spec):
    plans = [plan_rollout(spec, index) for index in range(spec.rollouts)]
    assert [(p.seed_index, p.variant.name) for p in plans[:4]] == [
        (0, "off"),
        (0, "ik+pelvis"),
        (1, "off"),
        (1, "ik+pelvis"),
    ]
    assert plans[0].parameters == plans[1].parameters and plans[0].gap_seed == plans[1].gap_seed
    assert plans[0].parameters != plans[2].parameters
    for plan in plans:
        for sampled in spec.sample:
            assert sampled.low <= plan.parameters[sampled.name] <= sampled.high
    plan = plans[2]
    push = plan.pushes[0]
    assert push.peak_force == plan.parameters["push_peak_force"]
    assert push.direction == pytest.approx(math.radians(plan.parameters["push_direction_deg"]))
    realised = realise_gap(spec.gap, plan)
    assert realised.torso_mass_scale == plan.parameters["torso_mass_scale"]
    assert realised.torso_com_offset[:2] == (
        plan.parameters["torso_com_offset_x"],
        plan.parameters["torso_com_offset_y"],
    )
    assert realised.terrain is not None and realised.gap.sensors.enabled and realised.flex_joints


def test_a_parameter_added_to_the_spec_leaves_the_others_draws_unchanged(spec_path, spec, tmp_path):
    fewer = tmp_path / "fewer.toml"
    fewer.write_text(TINY.replace("ground_tilt_max_deg = [0.0, 1.0]\n", ""))
    other = load_campaign_spec(fewer)
    a, b = plan_rollout(spec, 5).parameters, plan_rollout(other, 5).parameters
    assert {k: v for k, v in a.items() if k != "ground_tilt_max_deg"} == b


@pytest.mark.parametrize(
    ("change", "field"),
    [
        (('components = "off"', 'components = "of"'), "variants[0].components"),
        (("seeds = 4", "seeds = 0"), "seeds"),
        (("horizon_steps = 2", 'horizon_steps = "2"'), "horizon_steps"),
        (("push_duration = [0.1, 0.2]", "push_duration = [0.0, 0.2]"), "sample.push_duration"),
        (("torso_mass_scale = [0.95, 1.05]", "torso_mass_scale = [1.05, 0.95]"), "sample.torso_mass_scale"),
        (("sensor_noise_scale", "sensor_noise"), "sample.sensor_noise"),
        (('profile = "ideal"', 'profile = "nowhere.toml"'), "profile"),
        (('name = "ik+pelvis"', 'name = "off"'), "variants[1].name"),
        (("seed = 11", "seed = 11\nhorizon = 3"), "horizon"),
        (('components = "off"', 'components = "off"\nhips = "knees"'), "variants[0].hips"),
    ],
)
def test_a_bad_spec_gives_a_one_line_error_naming_the_field_and_writes_nothing(
    tmp_path, capsys, change, field
):
    path = tmp_path / "bad.toml"
    path.write_text(TINY.replace(*change))
    with pytest.raises(ConfigError) as error:
        load_campaign_spec(path)
    message = str(error.value)
    assert message.startswith(f"{field}: ") and "\n" not in message
    out = tmp_path / "out"
    assert exostab_main(["campaign", "run", str(path), "--out", str(out)]) == 2
    stderr = capsys.readouterr().err.strip()
    assert stderr == f"exostab: error: {message}"
    assert not out.exists()


def test_a_variant_can_switch_the_hips_on_without_changing_other_specs_hashes(tmp_path, spec):
    path = tmp_path / "hips.toml"
    path.write_text(
        TINY.replace(
            'components = "pelvis_loop, swing_foot_ik"', 'components = "on"\nhips = "hip_pitch, hip_roll"'
        )
    )
    with_hips = load_campaign_spec(path)
    assert with_hips.variants[1].hips == "on" and with_hips.variants[0].hips == "off"
    assert "hips" not in spec.canonical()["variants"][0]  # off: not hashed, old hashes unchanged
    assert with_hips.canonical()["variants"][1]["hips"] == "on"


def test_a_variant_can_take_a_controller_file(tmp_path, spec):
    (tmp_path / "c.toml").write_text('# a comment\nhips = "swing_reach"\nhip_roll_gain = 0.3\n')
    path = tmp_path / "spec.toml"
    path.write_text(TINY.replace('components = "pelvis_loop, swing_foot_ik"', 'controller = "c.toml"'))
    loaded = load_campaign_spec(path)
    variant = loaded.variants[1]
    # Without components in the variant, the file's (none: on) and its hips.
    assert (variant.components, variant.hips) == ("on", "swing_reach")
    assert variant.config().hip_roll_gain == 0.3 and variant.config().swing_reach
    assert variant.controller == str((tmp_path / "c.toml").resolve())
    assert loaded.canonical()["variants"][1]["controller"] == {"hip_roll_gain": 0.3}
    assert "controller" not in spec.canonical()["variants"][1]
    # The variant's own hips win; the file is hashed by its gains, not its text.
    path.write_text(
        TINY.replace('components = "pelvis_loop, swing_foot_ik"', 'controller = "c.toml"\nhips = "off"')
    )
    assert load_campaign_spec(path).variants[1].hips == "off"
    (tmp_path / "c.toml").write_text('hips = "swing_reach"\nhip_roll_gain = 0.3  # reworded\n')
    path.write_text(TINY.replace('components = "pelvis_loop, swing_foot_ik"', 'controller = "c.toml"'))
    assert load_campaign_spec(path).content_hash == loaded.content_hash
    (tmp_path / "c.toml").write_text("placement_gian = 1\n")
    with pytest.raises(
        ConfigError, match=r"^variants\[1\]\.controller: .*c\.toml: unknown field 'placement_gian'"
    ):
        load_campaign_spec(path)


def test_invalid_toml_is_one_line(tmp_path):
    path = tmp_path / "broken.toml"
    path.write_text("name = \n")
    with pytest.raises(ConfigError, match="not valid TOML") as error:
        load_campaign_spec(path)
    assert "\n" not in str(error.value)


# --------------------------------------------------------------------------- rollouts


@pytest.mark.slow
def test_the_same_index_gives_bit_identical_rows(spec, reference):
    _, rows = reference
    for index in (1, 6):
        again = run_rollout(spec, index)
        recorded = rows[rows["index"] == index].iloc[0].to_dict()
        for key, value in again.items():
            if key == "wall_time":
                continue
            if isinstance(value, float) and math.isnan(value):
                assert math.isnan(recorded[key]), key
            else:
                assert value == recorded[key], key


@pytest.mark.slow
def test_rows_hold_parameters_outcome_and_metrics(spec, reference):
    _, rows = reference
    assert list(rows["index"]) == list(range(8))
    assert (rows["status"] == "ok").all() and (rows["spec_hash"] == spec.content_hash).all()
    assert rows["steps_walked"].between(0, 2).all()
    assert (rows["reached_horizon"] == ((rows["steps_walked"] >= 2) & ~rows["fell"])).all()
    assert rows.loc[rows["fell"], "time_to_fall"].notna().all()
    assert rows.loc[~rows["fell"], "time_to_fall"].isna().all()
    assert (rows["max_cop_excursion"] > 0.1).all() and (rows["max_cop_excursion"] < 1.5).all()
    assert (rows["cop_excursion_p95"] <= rows["max_cop_excursion"] + 0.005).all()
    assert (rows["cop_edge_time"] >= 0).all() and (rows["cop_edge_time"] <= rows["sim_time"]).all()
    assert (rows["wall_time"] > 0).all() and rows["push_impulse"].ge(0).all()
    # The uncompensated variant tips over at the first step here; the compensated one walks.
    assert rows.loc[rows["variant"] == "ik+pelvis", "reached_horizon"].all()


@pytest.mark.slow
def test_a_crashing_rollout_is_recorded_and_the_campaign_goes_on(spec, reference, tmp_path, monkeypatch):
    real = rollout_module.simulate_walk
    failing_seed = plan_rollout(spec, 2).gap_seed

    def flaky(*args, **kwargs):
        if args[3].seed == failing_seed:
            raise RuntimeError("injected failure\nsecond line")
        return real(*args, **kwargs)

    monkeypatch.setattr(rollout_module, "simulate_walk", flaky)
    out = tmp_path / "run"
    summary = run_campaign(spec, out, workers=1)
    assert summary.complete and summary.errors == 2
    rows = read_results(out)
    failed = rows[rows["status"] == "error"]
    assert list(failed["index"]) == [2, 3]
    assert (failed["error"] == "RuntimeError: injected failure").all()
    assert (failed["torso_mass_scale"] == reference[1].loc[[2, 3], "torso_mass_scale"].to_numpy()).all()
    _compare(rows[rows["status"] == "ok"], reference[1][~reference[1]["index"].isin([2, 3])])
    # A rerun keeps the error rows; --retry-errors replaces them.
    monkeypatch.setattr(rollout_module, "simulate_walk", real)
    assert run_campaign(spec, out, workers=1).ran == 0
    assert run_campaign(spec, out, workers=1, retry_errors=True).ran == 2
    _compare(read_results(out), reference[1])


@pytest.mark.slow
def test_a_worker_that_dies_becomes_an_error_row_and_the_run_goes_on(spec, reference, tmp_path, monkeypatch):
    import multiprocessing

    if multiprocessing.get_start_method() != "fork":
        pytest.skip("the injected crash reaches the pool's workers only when they are forked")
    real = rollout_module.simulate_walk
    dying_seed = plan_rollout(spec, 5).gap_seed  # rollouts 4 and 5 (both variants of a seed)

    def crash(*args, **kwargs):
        if args[3].seed == dying_seed:
            os._exit(3)  # as a segfault or the OOM killer would: no exception, no row
        return real(*args, **kwargs)

    monkeypatch.setattr(rollout_module, "simulate_walk", crash)
    summary = run_campaign(spec, tmp_path / "run", workers=2)
    assert summary.complete and summary.errors == 2
    rows = read_results(tmp_path / "run").sort_values("index")
    failed = rows[rows["status"] == "error"]
    assert list(failed["index"]) == [4, 5]
    assert failed["error"].str.startswith("WorkerDied").all()
    _compare(rows[rows["status"] == "ok"], reference[1][~reference[1]["index"].isin([4, 5])])


@pytest.mark.slow
def test_threads_backend_gives_the_same_rows(spec, reference, tmp_path):
    summary = run_campaign(spec, tmp_path / "run", workers=2, backend="threads")
    assert summary.complete and summary.errors == 0 and summary.backend == "threads"
    _compare(read_results(tmp_path / "run").sort_values("index"), reference[1])


def test_a_one_rollout_campaign_runs_and_a_rerun_runs_nothing(tmp_path, capsys):
    """The runner through the CLI on one rollout (one seed of the "off" variant), in the fast run;
    the slow tests run the whole tiny campaign (bit-identical rows, crashes, resume, Ray)."""
    one = TINY.replace("seeds = 4", "seeds = 1").replace(
        '\n[[variants]]\nname = "ik+pelvis"\ncomponents = "pelvis_loop, swing_foot_ik"\n', ""
    )
    path = tmp_path / "one.toml"
    path.write_text(one)
    spec = load_campaign_spec(path)
    assert spec.rollouts == 1 and [v.name for v in spec.variants] == ["off"]
    out = tmp_path / "run"
    command = ["campaign", "run", str(path), "--out", str(out), "--workers", "1", "--json"]
    assert exostab_main(command) == 0
    payload = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert payload["already_done"] == 0 and payload["ran"] == 1 and payload["errors"] == 0
    assert payload["complete"]
    rows = read_results(out)
    assert list(rows["index"]) == [0] and rows.loc[0, "status"] == "ok"
    assert rows.loc[0, "spec_hash"] == spec.content_hash and rows.loc[0, "variant"] == "off"
    assert rows.loc[0, "sim_time"] > 0
    # A second run finds the row and runs nothing.
    assert exostab_main(command) == 0
    payload = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert (payload["already_done"], payload["ran"], payload["complete"]) == (1, 0, True)
    _compare(read_results(out), rows)


# --------------------------------------------------------------------------- store and resume


@pytest.mark.slow
def test_resume_after_killing_the_pool_gives_the_uninterrupted_rows(spec_path, reference, tmp_path):
    out = tmp_path / "run"
    command = [sys.executable, "-m", "exostab.cli.main", "campaign", "run", str(spec_path), "--out", str(out)]
    command += ["--workers", "2", "--flush-rows", "1"]
    process = subprocess.Popen(
        command, start_new_session=True, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE
    )
    deadline = time.monotonic() + 60
    while not part_paths(out) and process.poll() is None and time.monotonic() < deadline:
        time.sleep(0.02)
    os.killpg(process.pid, signal.SIGKILL)  # the CLI and its pool workers
    process.wait()
    stderr = process.stderr.read().decode()
    process.stderr.close()
    partial = read_results(out)
    assert 1 <= len(partial) < 8, stderr
    # A temporary left by a write killed before its rename is ignored and cleaned up.
    (out / "parts" / ".part-000099.parquet.abc.part").write_bytes(b"half a file")
    completed = subprocess.run(command + ["--json"], capture_output=True, text=True, check=True)
    payload = json.loads(completed.stdout.strip().splitlines()[-1])
    assert payload["already_done"] == len(partial) and payload["ran"] == 8 - len(partial)
    assert payload["complete"] and not list((out / "parts").glob(".*"))
    _compare(read_results(out), reference[1])
    # Nothing duplicated on disk either: every index in exactly one part.
    indices = pd.concat([pd.read_parquet(path, columns=["index"]) for path in part_paths(out)])["index"]
    assert sorted(indices) == list(range(8))


def test_another_spec_into_the_same_directory_is_refused(partial_run, tmp_path, capsys):
    out = partial_run
    other = tmp_path / "other.toml"
    other.write_text(TINY.replace("seed = 11", "seed = 12"))
    before = sorted(p.name for p in (out / "parts").iterdir())
    assert exostab_main(["campaign", "run", str(other), "--out", str(out)]) == 2
    message = capsys.readouterr().err.strip()
    assert message.startswith("exostab: error: --out ") and "spec hash" in message and "\n" not in message
    assert sorted(p.name for p in (out / "parts").iterdir()) == before


def test_a_second_concurrent_run_is_refused(spec, tmp_path):
    with CampaignStore(tmp_path / "run", spec), pytest.raises(CampaignBusyError):
        CampaignStore(tmp_path / "run", spec).open()


# --------------------------------------------------------------------------- Ray


@pytest.mark.slow
def test_ray_backend_gives_the_same_rows(spec, reference, tmp_path):
    pytest.importorskip("ray")
    out = tmp_path / "run"
    summary = run_campaign(spec, out, workers=2, backend="ray", flush_rows=3)
    assert summary.complete and summary.backend == "ray" and summary.errors == 0
    _compare(read_results(out), reference[1])


@pytest.mark.slow
def test_ray_cluster_ships_the_package_and_survives_a_killed_node(spec, reference, tmp_path):
    """A local multi-node Ray cluster (head without CPUs + two 1-CPU worker nodes): the workers
    import the exostab that the runtime_env shipped, and killing a node mid-run loses no row."""
    ray = pytest.importorskip("ray")
    import threading

    from ray.cluster_utils import Cluster

    from exostab.campaign.runner import package_runtime_env

    cluster = Cluster(initialize_head=True, head_node_args={"num_cpus": 0})
    nodes = [cluster.add_node(num_cpus=1) for _ in range(2)]
    cluster.wait_for_nodes()
    try:
        # Where the workers import exostab from: the shipped copy, not the driver's.
        ray.init(address=cluster.address, runtime_env=package_runtime_env())
        where = ray.get(ray.remote(lambda: __import__("exostab").__file__).remote())
        ray.shutdown()
        import exostab

        assert Path(where).resolve() != Path(exostab.__file__).resolve()
        assert "runtime_resources" in where

        first_row = threading.Event()
        result: dict = {}

        def run() -> None:
            result["summary"] = run_campaign(
                spec,
                tmp_path / "run",
                workers=2,
                backend="ray",
                address=cluster.address,
                flush_rows=1,
                progress=lambda done, total: done and first_row.set(),
            )

        thread = threading.Thread(target=run)
        thread.start()
        assert first_row.wait(timeout=300)
        cluster.remove_node(nodes[0])  # its running rollout's worker dies with it
        thread.join(timeout=600)
        assert not thread.is_alive()
    finally:
        ray.shutdown()
        cluster.shutdown()
    summary = result["summary"]
    assert summary.complete and summary.errors == 0
    _compare(read_results(tmp_path / "run").sort_values("index"), reference[1])


# --------------------------------------------------------------------------- report


def test_wilson_interval():
    assert wilson_interval(0, 10) == pytest.approx((0.0, 0.2775), abs=1e-4)
    assert wilson_interval(5, 10) == pytest.approx((0.2366, 0.7634), abs=1e-4)
    assert wilson_interval(20, 20)[1] == 1.0 and wilson_interval(0, 0) == (0.0, 1.0)


@pytest.mark.slow
def test_report_summarises_per_variant_and_writes_plots(reference, tmp_path, capsys):
    out, rows = reference
    report = summarize_results(rows, read_manifest(out))
    off, on = report.variants
    assert report.complete and off.rollouts == on.rollouts == 4
    assert on.success_rate == 1.0 and on.success_low > 0.45
    assert off.falls + off.successes == 4 and sum(off.fall_kinds.values()) == off.falls
    assert report.paired[0].pairs == 4 and report.paired[0].only_variant + report.paired[0].both == 4
    assert exostab_main(["campaign", "report", str(out), "--out", str(tmp_path / "report"), "--json"]) == 0
    stdout = capsys.readouterr().out.strip().splitlines()
    payload = json.loads(stdout[-1])
    assert payload["variants"][1]["success_rate"] == 1.0
    assert "| ik+pelvis | 4 | 0 | 100% (" in "\n".join(stdout)
    for name in ("survival.png", "success_vs_parameters.png", "variant_vs_variant.png", "summary.md"):
        assert (tmp_path / "report" / name).stat().st_size > 0
    assert json.loads((tmp_path / "report" / "summary.json").read_text())["rows"] == 8


def test_report_of_a_partial_campaign_says_so(partial_run):
    report, _ = write_report(partial_run)
    assert not report.complete and report.rows == 1 and report.variants[1].rollouts == 0


def test_register_adds_campaign_commands_to_a_parser():
    import argparse

    from exostab.cli.campaign import register

    parser = argparse.ArgumentParser(prog="exostab")
    register(parser.add_subparsers(dest="command", required=True))
    args = parser.parse_args(
        ["campaign", "run", "spec.toml", "--out", "dir", "--workers", "2", "--backend", "ray"]
    )
    assert (args.spec, args.out, args.workers, args.backend, args.address) == (
        "spec.toml",
        "dir",
        2,
        "ray",
        None,
    )
    assert parser.parse_args(["campaign", "report", "dir", "--json"]).json
    with pytest.raises(SystemExit):
        parser.parse_args(["campaign", "run", "spec.toml", "--out", "dir", "--workers", "0"])


def test_cop_monitor_counts_single_support_only(description):
    import numpy as np

    from exostab.campaign.rollout import CopMonitor

    class Reader:
        """Ground-on-sole wrenches (Fx, Fy, Fz, τx, τy, τz) per foot, set by the test."""

        wrenches = np.zeros((2, 6))

        def sole_wrenches(self, data, out=None):
            return self.wrenches

    reader = Reader()
    monitor, model, data = CopMonitor(description, reader=reader), None, None
    half_length = description.feet[0].sole_half_extent_in_foot[0]
    # Fz = 800 N of ground reaction with a COP 0.07 m ahead of the sole centre: τ_y = -0.07 · 800.
    reader.wrenches[0, 2] = 800.0
    reader.wrenches[0, 4] = -0.07 * 800.0
    monitor(model, data)
    assert monitor.max_x == pytest.approx(0.07) and monitor.max_y == 0.0
    assert monitor.max_ratio == pytest.approx(0.07 / half_length)
    assert monitor.ratio_p95 == pytest.approx(math.ceil(0.07 / half_length / 0.005) * 0.005)
    # Double support (both feet loaded) is ignored; a COP at the edge counts one tick of 1 ms.
    reader.wrenches[1, 2] = 400.0
    reader.wrenches[0, 4] = -0.2 * 800.0
    monitor(model, data)
    assert monitor.max_ratio == pytest.approx(0.07 / half_length) and monitor.edge_time == 0.0
    reader.wrenches[1, 2] = 0.0
    monitor(model, data)
    assert monitor.max_ratio == pytest.approx(0.2 / half_length) and monitor.edge_time == pytest.approx(0.001)
