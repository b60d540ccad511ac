"""Closed-loop walking in MuJoCo: a short walk in the ideal profile, the CLI, determinism."""

from __future__ import annotations

import json
import math
from dataclasses import replace
from pathlib import Path

import mujoco
import numpy as np
import pytest

from exostab.cli.main import main
from exostab.control.controller import ControllerConfig
from exostab.sim.ground_contact import GroundContactCheck
from exostab.sim.reality_gap import load_reality_gap, sample_gap
from exostab.sim.walker import FallRule, WalkSettings, simulate_walk, walk_rig


@pytest.fixture(scope="module")
def ideal_walk(description, gait):
    return simulate_walk(
        description,
        gait,
        ControllerConfig(),
        sample_gap(load_reality_gap("ideal"), 0),
        WalkSettings(steps=4, log=True),
    )


def test_compensated_walk_takes_its_steps_in_the_ideal_profile(ideal_walk):
    assert not ideal_walk.fell, ideal_walk.fall_reason
    assert ideal_walk.steps_walked == 4
    assert [record.stance for record in ideal_walk.steps] == ["right", "left", "right", "left"]
    assert all(0.8 <= record.duration <= 1.3 for record in ideal_walk.steps)
    assert ideal_walk.pelvis_pitch_rms < np.radians(2.0) and ideal_walk.pelvis_roll_rms < np.radians(2.0)


def test_log_holds_every_tick_and_impacts_once_per_step(ideal_walk):
    log = ideal_walk.log
    ticks = log["time"].size
    assert ticks == pytest.approx(ideal_walk.time / 0.001, abs=2)
    for key in ("torques", "joint_positions", "load_cells_left", "pelvis_imu_quat", "desired_pelvis_rpy"):
        assert log[key].shape[0] == ticks
    assert int(log["impact"].sum()) == ideal_walk.steps_walked
    assert np.all(np.isfinite(log["torques"]))


def test_uncompensated_walk_is_deterministic(description, gait):
    """Two walks with the same seed in the hardware profile (every effect on: flexibility,
    mass, contact, terrain, sensors, delay) agree over three steps. The slow campaign tests
    compare whole rollouts bit for bit."""
    runs = [
        simulate_walk(
            description,
            gait,
            ControllerConfig.from_components("off"),
            sample_gap(load_reality_gap("hardware"), 3),
            WalkSettings(steps=3),
        )
        for _ in range(2)
    ]
    assert runs[0].summary() | {"wall_time": 0} == runs[1].summary() | {"wall_time": 0}


def test_walk_cli_json(capsys):
    """The command and its JSON; one step is enough (the walking itself is checked above)."""
    assert main(["walk", "--profile", "ideal", "--steps", "1", "--json"]) == 0
    payload = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert payload["steps_walked"] == 1 and not payload["fell"]
    assert len(payload["per_step"]) == 1


def test_walk_cli_rejects_an_unknown_component(capsys):
    assert main(["walk", "--ankle", "ankle_magic", "--steps", "1"]) == 2
    assert "ankle: unknown component" in capsys.readouterr().err


def test_shipped_single_effect_profiles_load():
    from pathlib import Path

    files = sorted((Path(__file__).resolve().parents[1] / "configs" / "reality_gap").glob("only_*.toml"))
    assert len(files) == 6
    for path in files:
        gap = load_reality_gap(path)
        effect = path.stem.removeprefix("only_")
        enabled = [
            name
            for name in ("flexibility", "mass", "contact", "terrain", "sensors", "delay")
            if getattr(gap, name).enabled
        ]
        assert enabled == [effect]


@pytest.mark.parametrize(
    ("name", "scale"),
    [("hardware_flat", 0.0), ("hardware_terrain_quarter", 0.25), ("hardware_terrain_half", 0.5)],
)
def test_shipped_terrain_map_profiles_scale_only_the_terrain(name, scale):
    from pathlib import Path

    from exostab.sim.reality_gap import HARDWARE

    gap = load_reality_gap(Path(__file__).resolve().parents[1] / "configs" / "reality_gap" / f"{name}.toml")
    for effect in ("flexibility", "mass", "contact", "sensors", "delay"):
        assert getattr(gap, effect) == getattr(HARDWARE, effect)
    assert gap.terrain.enabled == (scale > 0)
    if scale > 0:
        assert gap.terrain.tilt_max_deg == pytest.approx(scale * HARDWARE.terrain.tilt_max_deg)
        assert gap.terrain.height_std == pytest.approx(scale * HARDWARE.terrain.height_std)
        assert gap.terrain.height_max == pytest.approx(scale * HARDWARE.terrain.height_max)


def test_shipped_calibration_probe_profiles_drop_only_the_bias_and_the_mass_error():
    from pathlib import Path

    from exostab.sim.reality_gap import HARDWARE

    folder = Path(__file__).resolve().parents[1] / "configs" / "reality_gap"
    for name, mass in (("hardware_no_imu_bias", True), ("hardware_calibrated", False)):
        gap = load_reality_gap(folder / f"{name}.toml")
        assert gap.sensors.imu_orientation_bias_max == 0.0
        assert gap.sensors.gyro_bias_max == HARDWARE.sensors.gyro_bias_max
        assert gap.mass.enabled == mass
        assert gap.terrain == HARDWARE.terrain and gap.flexibility == HARDWARE.flexibility


def test_shipped_imu_bias_profile_has_only_the_imu_orientation_bias():
    from pathlib import Path

    gap = load_reality_gap(Path(__file__).resolve().parents[1] / "configs" / "reality_gap" / "imu_bias.toml")
    assert [
        name for name in ("flexibility", "mass", "contact", "terrain", "delay") if getattr(gap, name).enabled
    ] == []
    sensors = gap.sensors
    assert sensors.enabled and sensors.imu_orientation_bias_max == 1e-2
    others = (
        "encoder_noise",
        "encoder_velocity_noise",
        "encoder_quantization",
        "imu_orientation_noise",
        "gyro_noise",
        "gyro_bias_max",
        "accel_noise",
        "load_cell_noise",
        "load_cell_bias_max",
    )
    assert all(getattr(sensors, name) == 0.0 for name in others)


def test_fall_rule_names_each_way_of_falling(description, gait):
    """Each of the rule's tests, on a state made to fail it (and only the earlier ones to pass),
    with the contact pairs fetched by the rule or handed over from the capture of the state."""

    def judged(settings, change):
        rig = walk_rig(description, gait, sample_gap(load_reality_gap("ideal"), 0), settings)
        change(rig.data)
        mujoco.mj_forward(rig.model, rig.data)
        rig.foot_reader.capture(rig.data)
        rule = FallRule(rig.model, description, settings)
        fetched = rule.reason(rig.data)
        assert rule.reason(rig.data, rig.foot_reader.contact_pairs) == fetched
        return fetched, GroundContactCheck(rig.model, description).touching_body(rig.model, rig.data)

    upright = WalkSettings()
    assert judged(upright, lambda data: None) == ("", None)

    def diverge(data):
        data.qpos[9] = math.nan

    assert judged(upright, diverge)[0] == "simulation diverged (non-finite state)"

    def lift_down(data):
        data.qpos[2] -= 0.4  # the legs sink into the floor

    assert judged(upright, lift_down)[0] == "pelvis below 0.60 m"
    # Without the height and tilt tests, the same state is a non-sole body on the ground, the one
    # the contact check names.
    reason, body = judged(WalkSettings(fall_height=-math.inf, fall_tilt=math.pi), lift_down)
    assert body is not None and reason == f"{body} touched the ground"

    def pitch_forward(data):
        data.qpos[3:7] = (math.cos(0.35), 0.0, math.sin(0.35), 0.0)  # 40 deg about y

    reason, _ = judged(WalkSettings(fall_height=-math.inf), pitch_forward)
    assert reason.startswith("pelvis tilted over 35 deg, sagittal plane (roll +0, pitch +40 deg)")


def test_shipped_terrain_probe_profiles_change_only_what_they_say():
    folder = Path(__file__).resolve().parents[1] / "configs" / "reality_gap"
    terrain, hardware = load_reality_gap("terrain"), load_reality_gap("hardware")
    for name, base, changed in (
        ("terrain_tiles_0.1", terrain, {"tile_size": 0.1}),
        ("terrain_tiles_1.0", terrain, {"tile_size": 1.0}),
        ("hardware_tilts_only", hardware, {"height_std": 0.0, "height_max": 0.0}),
        ("hardware_heights_only", hardware, {"tilt_max_deg": 0.0}),
    ):
        gap = load_reality_gap(folder / f"{name}.toml")
        assert gap.terrain == replace(base.terrain, **changed), name
        for effect in ("flexibility", "mass", "contact", "sensors", "delay"):
            assert getattr(gap, effect) == getattr(base, effect), (name, effect)
    flat = load_reality_gap(folder / "hardware_flat_calibrated.toml")
    assert not flat.terrain.enabled and not flat.mass.enabled
    assert flat.sensors == replace(hardware.sensors, imu_orientation_bias_max=0.0)
    no_mass = load_reality_gap(folder / "hardware_flat_no_mass.toml")
    assert not no_mass.terrain.enabled and not no_mass.mass.enabled and no_mass.sensors == hardware.sensors
    no_bias = load_reality_gap(folder / "hardware_flat_no_imu_bias.toml")
    assert not no_bias.terrain.enabled and no_bias.mass == hardware.mass
    assert no_bias.sensors == flat.sensors
    for effect in ("flexibility", "contact", "delay"):
        assert getattr(flat, effect) == getattr(hardware, effect), effect
    effects = ("flexibility", "mass", "contact", "sensors", "delay")
    for added in effects:
        gap = load_reality_gap(folder / f"terrain_plus_{added}.toml")
        assert gap.terrain == terrain.terrain and getattr(gap, added) == getattr(hardware, added), added
        for effect in effects:
            if effect != added:
                assert getattr(gap, effect) == getattr(terrain, effect), (added, effect)
