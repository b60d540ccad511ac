"""Controller files (``--controller FILE``): the shipped stacks load, every gain reaches the
controller, and the command line's components replace the file's. Bad files: the controller
corpus of tests/test_bad_inputs.py."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import pytest

from exostab.control.controller import ControllerConfig
from exostab.control.controller_file import GAIN_FIELDS, load_controller_file, parse_controller_file
from exostab.errors import ConfigError

SHIPPED = sorted((Path(__file__).parents[1] / "configs" / "controllers").glob("*.toml"))
STACK = {path.stem: path for path in SHIPPED}


def test_controllers_are_shipped():
    assert sorted(STACK) == ["hardware_lateral_step", "hardware_lateral_wait", "ideal_pushes"]


@pytest.mark.parametrize("path", SHIPPED, ids=lambda p: p.stem)
def test_a_shipped_controller_loads(path):
    config = load_controller_file(path).config()
    assert isinstance(config, ControllerConfig)


def test_the_lateral_step_stack_is_what_docs_control_md_measured():
    config = load_controller_file(STACK["hardware_lateral_step"]).config()
    chosen = {
        "standing_calibration",
        "calibration_shift",
        "swing_reach",
        "phase_lock",
        "swing_level",
        "swing_flat",
        "forward_lean",
        "foot_placement",
    }
    for name in ("hip_roll", "hip_pitch", "posture_trim", "feedforward", "heading", "calibration_lean"):
        assert not getattr(config, name), name
    assert all(getattr(config, name) for name in chosen)
    assert (config.placement_gain, config.placement_max_offset, config.com_velocity) == (
        0.1,
        (0.0, 0.08),
        "kinematic",
    )
    assert config.swing_foot_ik and config.pelvis_loop and config.cop_filter


def test_the_push_stack_is_the_lateral_step_with_a_banded_sagittal_step_the_timing_and_the_wait():
    # docs/control.md "A banded long-and-short step" and "The lateral wait": Pw = the hardware
    # stack + the along step (gain 2 beyond 3 cm, 20 cm clip) + the lateral timing (10 /m) + the
    # lateral wait (-4 /m beyond 2 cm; the band is the timing's too).
    step = load_controller_file(STACK["hardware_lateral_step"]).config()
    pushes = load_controller_file(STACK["ideal_pushes"]).config()
    assert (step.phase_lock_lateral_gain, step.placement_along_gain) == (0.0, None)
    expected = dataclasses.replace(
        step,
        placement_max_offset=(0.2, 0.08),
        placement_along_gain=2.0,
        placement_along_deadband=0.03,
        phase_lock_lateral_gain=10.0,
        phase_lock_lateral_inward_gain=-4.0,
        phase_lock_lateral_deadband=0.02,
    )
    assert pushes == expected


def test_the_wait_stack_is_the_lateral_step_with_the_lateral_wait():
    # docs/control.md "The lateral wait": the hardware stack + the clock slowed by 4 /m of the
    # law's error towards the stance foot beyond 2 cm (k_in = -4, d_y = 0.02).
    step = load_controller_file(STACK["hardware_lateral_step"]).config()
    wait = load_controller_file(STACK["hardware_lateral_wait"]).config()
    assert step.phase_lock_lateral_inward_gain == 0.0
    expected = dataclasses.replace(
        step, phase_lock_lateral_inward_gain=-4.0, phase_lock_lateral_deadband=0.02
    )
    assert wait == expected


def test_every_gain_kind_reaches_the_config():
    document = {
        "placement_gain": 0.3,
        "ik_max_iterations": 7,
        "phase_lock_rate": [1, 1.5],
        "start_stance": "left",
        "com_velocity_time_constant": 0,
    }
    config = parse_controller_file(document, "t.toml").config()
    assert config.placement_gain == 0.3 and config.ik_max_iterations == 7
    assert config.phase_lock_rate == (1.0, 1.5) and config.start_stance == "left"
    assert config.com_velocity_time_constant == 0.0
    # Without components in the file: the paper's controller (ankle on, hips off).
    assert config.cop_filter and not config.foot_placement


def test_the_command_line_replaces_the_files_components():
    loaded = parse_controller_file({"ankle": "off", "hips": "foot_placement", "placement_gain": 0.2}, "t")
    assert not loaded.config().cop_filter and loaded.config().foot_placement
    config = loaded.config(ankle="on", hips="off")
    assert config.cop_filter and not config.foot_placement and config.placement_gain == 0.2


def test_the_settable_fields_are_the_gains_not_the_switches():
    assert "placement_gain" in GAIN_FIELDS and "com_velocity" in GAIN_FIELDS
    for switch in ("foot_placement", "cop_filter", "impact", "faults", "calibration_lean"):
        assert switch not in GAIN_FIELDS


@pytest.mark.parametrize(
    ("document", "message"),
    [
        ({"placement_gian": 0.1}, "t.toml: unknown field 'placement_gian'; expected ankle, hips or one of"),
        ({"foot_placement": True}, 't.toml: foot_placement: a component; choose it in hips = "..."'),
        ({"cop_filter": False}, 't.toml: cop_filter: a component; choose it in ankle = "..."'),
        ({"placement_gain": "small"}, "t.toml: placement_gain: expected a finite number >= 0, got 'small'"),
        ({"placement_gain": True}, "t.toml: placement_gain: expected a finite number >= 0, got True"),
        ({"placement_max_offset": [0.1]}, "t.toml: placement_max_offset: expected two finite numbers >= 0"),
        ({"com_velocity": "gps"}, "t.toml: com_velocity: expected 'difference' or 'kinematic', got 'gps'"),
        ({"hips": "jetpack"}, "t.toml: hips: unknown component 'jetpack'"),
        ({"hips": "forward_lean"}, "t.toml: hips: forward_lean needs standing_calibration"),
        ({"ankle": 1}, "t.toml: ankle: expected a string"),
        ({"ik_max_iterations": 0}, "t.toml: ik_max_iterations: expected a positive integer, got 0"),
        ({"phase_lock_gain": -1.0}, "t.toml: phase_lock_gain: expected a finite number >= 0, got -1.0"),
        (
            {"phase_lock_lateral_inward_gain": "wait"},
            "t.toml: phase_lock_lateral_inward_gain: expected a finite number,",
        ),
    ],
)
def test_a_bad_field_is_named_with_what_was_expected(document, message):
    with pytest.raises(ConfigError) as error:
        parse_controller_file(document, "t.toml")
    assert str(error.value).startswith(message), str(error.value)
    assert "\n" not in str(error.value)


def test_the_inward_gain_takes_either_sign():
    # > 0: a sooner narrow step; < 0: the lateral wait (the phase lock's docstring).
    for value in (-4.0, 10.0):
        parsed = parse_controller_file({"phase_lock_lateral_inward_gain": value}, "t.toml")
        assert parsed.overrides == {"phase_lock_lateral_inward_gain": value}


def test_walk_and_compare_take_a_controller_file(tmp_path, capsys):
    import json

    from exostab.cli.main import main

    path = tmp_path / "reach.toml"
    path.write_text('hips = "swing_reach"\nhip_roll_gain = 0.2\n')
    assert main(["walk", "--profile", "ideal", "--steps", "1", "--controller", str(path), "--json"]) == 0
    payload = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert "swing_reach" in payload["components"] and payload["controller"] == str(path)
    # The command line's --hips replaces the file's.
    argv = ["walk", "--profile", "ideal", "--steps", "1", "--controller", str(path), "--hips", "off"]
    argv.append("--json")
    assert main(argv) == 0
    assert "swing_reach" not in json.loads(capsys.readouterr().out.strip().splitlines()[-1])["components"]
    out = tmp_path / "compare"
    argv = ["compare", "--profile", "ideal", "--seeds", "1", "--steps", "1", "--workers", "1"]
    assert main([*argv, "--controller", str(path), "--out", str(out), "--json"]) == 0
    payload = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert [v["name"] for v in payload["variants"]][-1] == "with compensation + hips"
    assert payload["variants"][-1]["components"] == "on + hips swing_reach"
