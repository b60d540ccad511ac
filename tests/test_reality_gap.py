"""Reality-gap profiles (exostab.sim.reality_gap) and the simulation-only MJCF options they
produce (exostab.model.sim_options): loading, sampling, the perturbed MuJoCo model, the sensor
model's noise statistics."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import mujoco
import numpy as np
import pytest

from exostab.errors import ConfigError, ModelError
from exostab.model.mjcf import actuated_addresses, build_mujoco_model, mjcf_string, qpos_with_flex
from exostab.model.sim_options import (
    ContactSettings,
    FlexJoint,
    SimulationOptions,
    Terrain,
    Tile,
    random_tiles,
)
from exostab.model.standing import standing_configuration
from exostab.sim.foot_sensors import FootForceReader
from exostab.sim.reality_gap import (
    BUILTIN_GAPS,
    CommandDelay,
    SensorGap,
    SensorModel,
    load_reality_gap,
    sample_gap,
)

EFFECTS = ("flexibility", "mass", "contact", "terrain", "sensors", "delay")

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def pose(description):
    return standing_configuration(description)


def _gains(description):
    return (
        np.array([joint.kp for joint in description.joints]),
        np.array([joint.kd for joint in description.joints]),
    )


def _stand(model, data, description, target, seconds, delay_ticks=0):
    """Joint PD about ``target`` (12,) for ``seconds``; returns the last commands."""
    kp, kd = _gains(description)
    qpos_adr, dof_adr = actuated_addresses(model, description)
    delay = CommandDelay(delay_ticks)
    for _ in range(int(round(seconds / model.opt.timestep))):
        torques = kp * (target - data.qpos[qpos_adr]) - kd * data.qvel[dof_adr]
        data.ctrl[:] = delay.push(torques)
        mujoco.mj_step(model, data)
    return data.ctrl.copy()


def _contact_geoms(model, data):
    return [(model.geom(c.geom1).name, model.geom(c.geom2).name) for c in data.contact[: data.ncon]]


# --------------------------------------------------------------------------- profiles


def test_builtin_profiles_load():
    assert BUILTIN_GAPS == ("ideal", "hardware", "hardware_legacy", "terrain", "imperfections")
    ideal, hardware, legacy, terrain, imperfections = (load_reality_gap(name) for name in BUILTIN_GAPS)
    assert [key for key in EFFECTS if getattr(terrain, key).enabled] == ["terrain"]
    assert {key for key in EFFECTS if getattr(imperfections, key).enabled} == {
        "terrain",
        "flexibility",
        "delay",
    }
    assert imperfections.delay.control_delay_ticks_range == (1, 1)
    assert not any(getattr(ideal, key).enabled for key in EFFECTS)
    assert all(getattr(hardware, key).enabled for key in EFFECTS)
    assert all(getattr(legacy, key).enabled for key in EFFECTS)
    assert (hardware.name, legacy.name) == ("hardware", "hardware_legacy")
    with pytest.raises(ConfigError, match="reality_gap"):
        load_reality_gap("no_such_profile")


def test_hardware_profile_uses_the_public_anchors():
    """The values the docstrings cite (Jiminy, AMBER lab, an Isaac Lab ATALANTE environment);
    the ones without an anchor are the previous engineering estimates."""
    hardware = load_reality_gap("hardware")
    flex = hardware.flexibility
    assert (flex.stiffness_hip_frontal, flex.damping_hip_frontal) == (1.0e5, 10.0)
    assert (flex.stiffness_ankle, flex.damping_ankle, flex.armature_ankle) == (1.5e4, 100.0, 0.01)
    assert hardware.mass.torso_mass_scale_range == (0.8, 1.2)
    assert hardware.mass.com_offset_max == (0.05, 0.05)
    assert hardware.contact.friction_range == (0.7, 1.4)
    assert hardware.contact.solref_timeconst_range == (0.02, 0.03)
    assert hardware.terrain.tilt_max_deg == 2.0
    assert (hardware.terrain.height_std, hardware.terrain.height_max) == (0.002, 0.005)
    assert (hardware.sensors.load_cell_noise, hardware.sensors.load_cell_bias_max) == (2.0, 4.0)
    assert hardware.sensors.imu_orientation_bias_max == 0.01
    assert hardware.delay.control_delay_ticks_range == (0, 1)
    # ``ideal`` keeps the hardware values, switched off.
    ideal = load_reality_gap("ideal")
    assert all(
        dataclasses.replace(getattr(ideal, key), enabled=True) == getattr(hardware, key) for key in EFFECTS
    )


def test_legacy_profile_reproduces_the_previous_hardware_profile():
    """Numbers drawn by the ``hardware`` profile of commit 5c372e5 (before the recalibration)
    for seed 7: the legacy profile must draw them again, bit for bit."""
    sampled = sample_gap(load_reality_gap("hardware_legacy"), 7)
    assert sampled.torso_mass_scale == 1.0270140951003475
    assert sampled.torso_com_offset == (-0.007761455113646314, -0.006218045334057449, 0.0)
    assert sampled.contact.solref_timeconst == 0.02277970282193581
    assert sampled.contact.friction == 0.8890306247935098
    assert [flex.stiffness for flex in sampled.flex_joints] == [
        20500.38186641867,
        16191.641402908728,
        15827.057070735584,
        18900.82875996237,
        14400.498854733678,
        16120.660336188786,
    ]
    assert sampled.flex_joints[0].damping == 300.0 and sampled.flex_joints[0].armature == 1.0
    assert len(sampled.terrain.tiles) == 110 and sampled.terrain.tiles[0].roll == 0.005193621145161972
    assert sampled.control_delay_ticks == 1
    legacy = sampled.gap
    assert (legacy.sensors.load_cell_noise, legacy.sensors.load_cell_bias_max) == (5.0, 10.0)
    assert legacy.sensors.imu_orientation_bias_max == 5e-3


def test_toml_overrides_the_hardware_profile(tmp_path):
    path = tmp_path / "noisy.toml"
    path.write_text("[sensors]\ngyro_noise = 0.01\n[contact]\nfriction_range = [0.5, 0.6]\n")
    gap = load_reality_gap(path)
    hardware = load_reality_gap("hardware")
    assert gap.name == "noisy"
    assert gap.sensors == dataclasses.replace(hardware.sensors, gyro_noise=0.01)
    assert gap.contact.friction_range == (0.5, 0.6)
    assert gap.flexibility == hardware.flexibility and gap.delay == hardware.delay


def test_toml_can_start_from_the_legacy_profile(tmp_path):
    path = tmp_path / "legacy_no_delay.toml"
    path.write_text('base = "hardware_legacy"\n[delay]\nenabled = false\n')
    gap = load_reality_gap(path)
    legacy = load_reality_gap("hardware_legacy")
    assert gap.flexibility == legacy.flexibility and gap.sensors == legacy.sensors
    assert not gap.delay.enabled and sample_gap(gap, 3).control_delay_ticks == 0


def test_toml_can_start_from_ideal(tmp_path):
    path = tmp_path / "tiles_only.toml"
    path.write_text('base = "ideal"\nname = "tiles"\n[terrain]\nenabled = true\nheight_max = 0.004\n')
    gap = load_reality_gap(path)
    assert gap.name == "tiles"
    assert [key for key in EFFECTS if getattr(gap, key).enabled] == ["terrain"]
    assert gap.terrain.height_max == 0.004


@pytest.mark.parametrize(
    ("text", "field"),
    [
        ("[sensors]\ngyro_nois = 0.1\n", "sensors.gyro_nois: unknown setting"),
        ("[sensor]\ngyro_noise = 0.1\n", "sensor: unknown table"),
        ("[delay]\ncontrol_delay_ticks = 1\n", "delay.control_delay_ticks: unknown setting"),
        ("[delay]\ncontrol_delay_ticks_range = [0.5, 2]\n", "delay.control_delay_ticks_range"),
        ("[delay]\ncontrol_delay_ticks_range = [true, 2]\n", "delay.control_delay_ticks_range"),
        ("[delay]\ncontrol_delay_ticks_range = [3, 1]\n", "delay.control_delay_ticks_range"),
        ("[delay]\ncontrol_delay_ticks_range = [-1, 1]\n", "delay.control_delay_ticks_range"),
        ("[delay]\ncontrol_delay_ticks_range = 2\n", "delay.control_delay_ticks_range"),
        ("[contact]\nfriction_range = [1.0, 0.5]\n", "contact.friction_range"),
        ("[flexibility]\nenabled = 1\n", "flexibility.enabled"),
        ("[sensors]\naccel_noise = -1.0\n", "sensors.accel_noise"),
        ('base = "real"\n', "base"),
    ],
)
def test_bad_toml_gives_one_line_error_naming_the_field(tmp_path, text, field):
    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises(ConfigError) as error:
        load_reality_gap(path)
    message = str(error.value)
    assert message.startswith(field) and "\n" not in message


# --------------------------------------------------------------------------- sampling


def test_sampling_is_deterministic_per_seed():
    hardware = load_reality_gap("hardware")
    first, again, other = sample_gap(hardware, 7), sample_gap(hardware, 7), sample_gap(hardware, 8)
    assert first == again
    assert first.summary() == again.summary()
    assert first.torso_mass_scale != other.torso_mass_scale
    assert first.flex_joints != other.flex_joints and first.terrain != other.terrain


def test_draws_span_the_hardware_ranges():
    """Over many seeds each draw stays inside its range and reaches near both ends of it."""
    samples = [sample_gap(load_reality_gap("hardware"), seed) for seed in range(200)]
    scales = np.array([s.torso_mass_scale for s in samples])
    offsets = np.array([s.torso_com_offset[:2] for s in samples])
    friction = np.array([s.contact.friction for s in samples])
    softness = np.array([s.contact.solref_timeconst for s in samples])
    assert 0.8 <= scales.min() < 0.82 and 1.18 < scales.max() <= 1.2
    assert np.abs(offsets).max() <= 0.05 and np.abs(offsets).max(axis=0).min() > 0.048
    assert 0.7 <= friction.min() < 0.72 and 1.38 < friction.max() <= 1.4
    assert softness.min() >= 0.02 and softness.max() <= 0.03
    hip = np.array([s.flex_joints[0].stiffness for s in samples])
    assert 0.9e5 <= hip.min() < 0.91e5 and 1.09e5 < hip.max() <= 1.1e5
    assert {s.flex_joints[0].damping for s in samples} == {10.0}
    tilts = np.array([[t.roll, t.pitch] for t in samples[0].terrain.tiles])
    assert np.deg2rad(1.5) < np.abs(tilts).max() <= np.deg2rad(2.0)
    ticks = np.array([s.control_delay_ticks for s in samples])
    assert set(ticks) == {0, 1} and 0.4 < ticks.mean() < 0.6


def test_delay_range_is_sampled_per_seed(tmp_path):
    """A range of ticks is drawn uniformly per seed (both ends included); (n, n) is always n."""
    path = tmp_path / "jiminy_delay.toml"
    path.write_text("[delay]\ncontrol_delay_ticks_range = [0, 3]\n")
    wide = load_reality_gap(path)
    assert wide.delay.control_delay_ticks_range == (0, 3)
    assert all(isinstance(v, int) for v in wide.delay.control_delay_ticks_range)
    ticks = np.array([sample_gap(wide, seed).control_delay_ticks for seed in range(400)])
    counts = np.bincount(ticks, minlength=4)
    assert len(counts) == 4 and counts.min() > 70  # 100 expected per value
    assert all(type(sample_gap(wide, seed).control_delay_ticks) is int for seed in range(3))
    path.write_text("[delay]\ncontrol_delay_ticks_range = [2, 2]\n")
    assert {sample_gap(load_reality_gap(path), seed).control_delay_ticks for seed in range(20)} == {2}


def _draws(sampled):
    """Each effect's draws in one realisation (the sensor noise has its own seeded generator)."""
    return {
        "flexibility": sampled.flex_joints,
        "mass": (sampled.torso_mass_scale, sampled.torso_com_offset),
        "contact": sampled.contact,
        "terrain": sampled.terrain,
        "delay": sampled.control_delay_ticks,
    }


@pytest.mark.parametrize("effect", ["flexibility", "mass", "contact", "terrain", "delay"])
def test_effects_use_independent_streams(effect):
    """Switching one effect off, or changing its range, must not change another effect's draws."""
    hardware = load_reality_gap("hardware")
    setting = getattr(hardware, effect)
    off = dataclasses.replace(hardware, **{effect: dataclasses.replace(setting, enabled=False)})
    ranges = {
        "flexibility": {"stiffness_scatter": 0.3},
        "mass": {"torso_mass_scale_range": (0.5, 0.6)},
        "contact": {"friction_range": (0.2, 2.0)},
        "terrain": {"tilt_max_deg": 5.0},
        "delay": {"control_delay_ticks_range": (0, 3)},
    }
    changed = dataclasses.replace(hardware, **{effect: dataclasses.replace(setting, **ranges[effect])})
    for seed in range(5):
        reference = _draws(sample_gap(hardware, seed))
        for variant in (off, changed):
            draws = _draws(sample_gap(variant, seed))
            assert {k: v for k, v in draws.items() if k != effect} == {
                k: v for k, v in reference.items() if k != effect
            }
        assert _draws(sample_gap(off, seed))[effect] in (
            (),
            (1.0, (0.0, 0.0, 0.0)),
            ContactSettings(),
            None,
            0,
        )
    # The changed range does change this effect's draws (the comparison above can fail).
    assert any(
        _draws(sample_gap(changed, seed))[effect] != _draws(sample_gap(hardware, seed))[effect]
        for seed in range(5)
    )


def test_ideal_profile_changes_nothing(description):
    sampled = sample_gap(load_reality_gap("ideal"), 5)
    assert sampled.description(description).content_hash() == description.content_hash()
    assert sampled.simulation_options() == SimulationOptions()
    assert mjcf_string(description, options=sampled.simulation_options()) == mjcf_string(description)
    assert sampled.control_delay_ticks == 0


def test_mass_gap_scales_the_torso_only(description):
    sampled = sample_gap(load_reality_gap("hardware"), 2)
    perturbed = sampled.description(description)
    before, after = description.body("torso").inertial, perturbed.body("torso").inertial
    assert after.mass == pytest.approx(before.mass * sampled.torso_mass_scale)
    np.testing.assert_allclose(after.inertia_diag, np.array(before.inertia_diag) * sampled.torso_mass_scale)
    np.testing.assert_allclose(np.subtract(after.com, before.com), sampled.torso_com_offset, atol=1e-15)
    assert all(a == b for a, b in zip(description.bodies[1:], perturbed.bodies[1:], strict=True))


# --------------------------------------------------------------------------- MJCF options


def test_flex_joints_are_validated(description):
    with pytest.raises(ModelError, match="NoSuchJoint"):
        mjcf_string(
            description, options=SimulationOptions(flex_joints=(FlexJoint("NoSuchJoint", (1, 0, 0), 1e4, 1),))
        )
    twice = (FlexJoint("LeftFrontalHipJoint", (1, 0, 0), 1e4, 1),) * 2
    with pytest.raises(ModelError, match="twice"):
        mjcf_string(description, options=SimulationOptions(flex_joints=twice))


def test_hardware_model_stands_and_flexes_the_right_way(description, pose):
    """nv = 18 + flex joints; 1 s of PD standing (1 ms delay, on the flat start zone of the
    tiles) stays up; each flex coaxial with its joint carries the joint's torque statically,
    so its angle is ≈ −τ/k (the motor pushes the flex frame back), small but non-zero."""
    sampled = sample_gap(load_reality_gap("hardware"), 0)
    perturbed = sampled.description(description)
    model = build_mujoco_model(perturbed, options=sampled.simulation_options())
    assert model.nv == 18 + len(sampled.flex_joints) == 24
    data = mujoco.MjData(model)
    data.qpos[:] = qpos_with_flex(model, perturbed, pose.qpos)
    start = data.qpos[2]
    torques = _stand(model, data, perturbed, pose.qpos[7:], 1.0, sampled.control_delay_ticks)
    up = data.xmat[model.body("torso").id].reshape(3, 3)[:, 2]
    assert data.qpos[2] > start - 0.02 and up[2] > np.cos(np.deg2rad(3.0))
    assert not any("tile" in a or "tile" in b for a, b in _contact_geoms(model, data))
    names = list(description.joint_names)
    for flex in sampled.flex_joints:
        angle = data.qpos[model.joint(flex.name).qposadr[0]]
        assert 1e-5 < abs(angle) < np.deg2rad(2.0), flex.name
        if flex.label in ("", "y"):  # coaxial with the actuated joint
            expected = -torques[names.index(flex.joint)] / flex.stiffness
            assert angle == pytest.approx(expected, rel=0.1, abs=2e-5), flex.name
    # Static double support leans on the ankles: dorsiflexion, i.e. negative sagittal flex.
    assert data.qpos[model.joint("LeftSagittalAnkleJoint_flex_y").qposadr[0]] < 0


def _frame_kick_chatter(description, pose, flexibility, delay_ticks, kick=1.0):
    """Tick-to-tick change RMS [N·m] of the left frontal hip torque 0.4–0.5 s after kicking the
    frame between that hip's flex and actuated joints (flex dof +kick, actuated dof −kick
    [rad/s]: the leg stays, the frame spins), standing on the joint PD at 1 kHz with a command
    delay of ``delay_ticks``. ≈ 0.1 N·m when the frame mode decays, hundreds when it chatters."""
    flexibility = dataclasses.replace(flexibility, enabled=True, stiffness_scatter=0.0)
    sampled = sample_gap(dataclasses.replace(load_reality_gap("ideal"), flexibility=flexibility), 0)
    model = build_mujoco_model(description, options=sampled.simulation_options())
    data = mujoco.MjData(model)
    data.qpos[:] = qpos_with_flex(model, description, pose.qpos)
    kp, kd = _gains(description)
    qpos_adr, dof_adr = actuated_addresses(model, description)
    hip = list(description.joint_names).index("LeftFrontalHipJoint")
    flex_dof = model.joint("LeftFrontalHipJoint_flex").dofadr[0]
    delay = CommandDelay(delay_ticks)
    torques = []
    for tick in range(1000):
        if tick == 500:
            data.qvel[flex_dof] += kick
            data.qvel[dof_adr[hip]] -= kick
        data.ctrl[:] = delay.push(kp * (pose.qpos[7:] - data.qpos[qpos_adr]) - kd * data.qvel[dof_adr])
        mujoco.mj_step(model, data)
        torques.append(data.ctrl[hip])
    return float(np.sqrt(np.mean(np.diff(torques[900:]) ** 2)))


@pytest.mark.parametrize("delay_ticks", [0, 1])
def test_hip_flex_armature_keeps_the_joint_pd_from_chattering(description, pose, delay_ticks):
    """The hardware hip flex at the top of its stiffness scatter, with the profile's delays
    (0–1 tick): a kick of the flex frame decays. With 0.8 kg·m² instead of the profile's armature
    the same kick chatters at 1 tick (measured threshold ≈ 0.85–0.9 kg·m²)."""
    flex = load_reality_gap("hardware").flexibility
    stiffest = dataclasses.replace(
        flex, stiffness_hip_frontal=flex.stiffness_hip_frontal * (1 + flex.stiffness_scatter)
    )
    assert _frame_kick_chatter(description, pose, stiffest, delay_ticks) < 1.0
    assert _frame_kick_chatter(description, pose, stiffest, delay_ticks, kick=3.0) < 1.0
    if delay_ticks == 1:
        light = dataclasses.replace(stiffest, armature_hip_frontal=0.8)
        assert _frame_kick_chatter(description, pose, light, delay_ticks) > 100.0


def test_two_ticks_of_delay_make_the_rigid_joint_pd_chatter(description, mujoco_model, pose):
    """Why the hardware delay range stops at 1 tick (Jiminy draws 0–3 ms): standing on the joint
    PD at 1 kHz, the rigid model is quiet with a 1-tick command delay and chatters with 2."""

    def chatter(delay_ticks):
        data = mujoco.MjData(mujoco_model)
        data.qpos[:] = pose.qpos
        kp, kd = _gains(description)
        qpos_adr, dof_adr = actuated_addresses(mujoco_model, description)
        delay, torques = CommandDelay(delay_ticks), []
        for _ in range(1000):
            data.ctrl[:] = delay.push(kp * (pose.qpos[7:] - data.qpos[qpos_adr]) - kd * data.qvel[dof_adr])
            mujoco.mj_step(mujoco_model, data)
            torques.append(data.ctrl.copy())
        return float(np.sqrt(np.mean(np.diff(np.array(torques[800:]), axis=0) ** 2, axis=0)).max())

    assert chatter(1) < 1.0
    assert chatter(2) > 100.0


def test_encoders_measure_the_actuated_joint_only(description, pose):
    options = SimulationOptions(
        flex_joints=(FlexJoint("LeftSagittalKneeJoint", (0, 1, 0), 1e4, 10, armature=0.1),)
    )
    model = build_mujoco_model(description, options=options)
    data = mujoco.MjData(model)
    data.qpos[:] = qpos_with_flex(model, description, pose.qpos)
    data.qpos[model.joint("LeftSagittalKneeJoint_flex").qposadr[0]] = 0.01
    mujoco.mj_forward(model, data)
    knee = model.sensor("LeftSagittalKneeJoint_pos").adr[0]
    assert data.sensordata[knee] == pose.qpos[7 + description.joint_names.index("LeftSagittalKneeJoint")]


def test_random_tiles_cover_the_strip_after_a_flat_start():
    terrain = random_tiles(np.random.default_rng(4), height_max=0.005, height_std=0.002, tilt_max_deg=1.0)
    assert terrain == random_tiles(np.random.default_rng(4), height_max=0.005, height_std=0.002)
    tiles = terrain.tiles
    lows = np.array([t.x - t.size_x / 2 for t in tiles])
    highs = np.array([t.x + t.size_x / 2 for t in tiles])
    assert lows.min() == pytest.approx(0.3) and highs.max() >= 5.7
    assert min(t.y - t.size_y / 2 for t in tiles) <= -0.6 and max(t.y + t.size_y / 2 for t in tiles) >= 0.6
    heights = np.array([t.height for t in tiles])
    assert heights.min() >= 0 and heights.max() <= 0.005 and heights.std() > 0.001
    tilts = np.abs([[t.roll, t.pitch] for t in tiles])
    assert tilts.max() <= np.deg2rad(1.0) and tilts.max() > np.deg2rad(0.5)


def test_a_profile_sets_the_tiled_strips_width_and_the_default_keeps_the_draw(tmp_path):
    hardware = sample_gap(load_reality_gap("hardware"), 7).terrain.tiles
    same = tmp_path / "same.toml"
    same.write_text('base = "hardware"\n[terrain]\nwidth = 1.2\n')
    assert sample_gap(load_reality_gap(str(same)), 7).terrain.tiles == hardware
    wide = tmp_path / "wide.toml"
    wide.write_text('base = "hardware"\n[terrain]\nwidth = 3.0\n')
    tiles = sample_gap(load_reality_gap(str(wide)), 7).terrain.tiles
    assert len(tiles) == len(hardware) // 5 * 12  # 12 columns of 0.25 m instead of 5
    assert min(t.y - t.size_y / 2 for t in tiles) == pytest.approx(-1.5)
    assert max(t.y + t.size_y / 2 for t in tiles) == pytest.approx(1.5)


def test_a_profile_shifts_the_tile_grid_sideways_and_a_negative_shift_is_allowed(tmp_path):
    long_floor = sample_gap(load_reality_gap(str(ROOT / "configs/reality_gap/hardware_long_floor.toml")), 3)
    shifted = sample_gap(
        load_reality_gap(str(ROOT / "configs/reality_gap/hardware_long_floor_offset.toml")), 3
    )
    for a, b in zip(long_floor.terrain.tiles, shifted.terrain.tiles, strict=True):
        assert (b.x, b.height, b.roll, b.pitch) == (a.x, a.height, a.roll, a.pitch)
        assert b.y == pytest.approx(a.y + 0.125)
    negative = tmp_path / "negative.toml"
    negative.write_text('base = "hardware"\n[terrain]\noffset_y = -0.125\n')
    assert load_reality_gap(str(negative)).terrain.offset_y == -0.125


def test_the_wide_floor_tiles_13_by_6_metres_and_its_offset_twin_moves_the_same_tiles():
    wide = sample_gap(load_reality_gap(str(ROOT / "configs/reality_gap/hardware_wide_floor.toml")), 5)
    tiles = wide.terrain.tiles
    assert min(t.y - t.size_y / 2 for t in tiles) == pytest.approx(-3.0)
    assert max(t.y + t.size_y / 2 for t in tiles) == pytest.approx(3.0)
    # A 100-step walk of the paper gait (≈ 0.12 m a step from x ≈ 0) ends on tiles.
    assert max(t.x + t.size_x / 2 for t in tiles) >= 12.7
    offset = ROOT / "configs/reality_gap/hardware_wide_floor_offset.toml"
    shifted = sample_gap(load_reality_gap(str(offset)), 5)
    for a, b in zip(tiles, shifted.terrain.tiles, strict=True):
        assert (b.x, b.height, b.roll, b.pitch) == (a.x, a.height, a.roll, a.pitch)
        assert b.y == pytest.approx(a.y + 0.125)
    # Only the floor differs from "hardware": the same torso draw for the same seed.
    assert wide.torso_mass_scale == sample_gap(load_reality_gap("hardware"), 5).torso_mass_scale


def test_soles_rest_on_a_tile(description, pose):
    # Taller than the ≈ 4 mm the soles sink into MuJoCo's soft contact when standing.
    height = 0.02
    tile = Tile(x=-0.1, y=0.0, size_x=1.0, size_y=1.0, height=height, roll=0.0, pitch=0.0)
    options = SimulationOptions(terrain=Terrain(tiles=(tile,)), contact=ContactSettings(friction=0.9))
    model = build_mujoco_model(description, options=options)
    assert model.geom("tile_0").conaffinity == 1 and model.geom("tile_0").contype == 0
    data = mujoco.MjData(model)
    data.qpos[:] = pose.qpos
    data.qpos[2] += height + 1e-4  # a drop of a few mm would sink the soft contact to the floor
    _stand(model, data, description, pose.qpos[7:], 0.3)
    contacts = _contact_geoms(model, data)
    for side in ("left", "right"):
        assert (f"{side}_sole_box", "tile_0") in contacts or ("tile_0", f"{side}_sole_box") in contacts
    assert not any("floor" in pair for pair in contacts)
    assert model.geom("floor").friction[0] == pytest.approx(0.9)


def test_collision_links_detect_a_body_on_the_ground(description, pose):
    model = build_mujoco_model(description, options=SimulationOptions(collision_links=True))
    data = mujoco.MjData(model)
    data.qpos[:] = pose.qpos
    mujoco.mj_forward(model, data)
    standing = _contact_geoms(model, data)
    assert standing and all(any(name.endswith("_sole_box") for name in pair) for pair in standing)
    # Lying on its side, pelvis at 0.15 m: the pelvis geoms dig into the floor.
    lying = np.zeros(model.nq)
    lying[2], lying[3:7] = 0.15, (np.cos(np.pi / 4), np.sin(np.pi / 4), 0.0, 0.0)
    data.qpos[:] = lying
    mujoco.mj_forward(model, data)
    pairs = _contact_geoms(model, data)
    floor, torso = model.geom("floor").id, model.body("torso").id
    assert any(
        floor in (c.geom1, c.geom2) and model.geom_bodyid[c.geom1 + c.geom2 - floor] == torso
        for c in data.contact[: data.ncon]
    ), pairs
    assert all("floor" in pair for pair in pairs), "links must not collide with each other"
    # Without the option the same pose has no contact at all but the soles'.
    rigid = build_mujoco_model(description)
    rigid_data = mujoco.MjData(rigid)
    rigid_data.qpos[:] = lying
    mujoco.mj_forward(rigid, rigid_data)
    assert all(any(name.endswith("_sole_box") for name in pair) for pair in _contact_geoms(rigid, rigid_data))


# --------------------------------------------------------------------------- sensors


@pytest.fixture(scope="module")
def standing_data(description, mujoco_model, pose):
    data = mujoco.MjData(mujoco_model)
    data.qpos[:] = pose.qpos
    _stand(mujoco_model, data, description, pose.qpos[7:], 0.2)
    # mj_step leaves sensordata at the pre-step state; make it match qpos/qvel.
    mujoco.mj_forward(mujoco_model, data)
    return data


def test_sensor_model_without_errors_is_exact(description, mujoco_model, standing_data):
    model, data = mujoco_model, standing_data
    reader = FootForceReader(model, description)
    reader.capture(data)  # after mj_forward: contacts and forces of the same state
    reading = sample_gap(load_reality_gap("ideal"), 0).sensor_model().read(model, data, description, reader)
    assert reading.time == data.time
    np.testing.assert_array_equal(reading.joint_positions, data.qpos[7:])
    np.testing.assert_array_equal(reading.joint_velocities, data.qvel[6:])
    for imu in description.imus:
        for kind, value in (("quat", reading.imus[imu.name].quat), ("gyro", reading.imus[imu.name].gyro)):
            np.testing.assert_array_equal(value, data.sensor(f"{imu.name}_{kind}").data)
        np.testing.assert_array_equal(reading.imus[imu.name].accel, data.sensor(f"{imu.name}_accel").data)
    for side in reader.sides:
        np.testing.assert_allclose(
            reading.load_cells[side], reader.corner_forces(data, side), rtol=0, atol=1e-9
        )
        assert reading.load_cells[side].shape == (4, 3)


def _rotation_vector_between(q_true, q_measured):
    """r with q_measured = q_true ⊗ exp(r) (small angles), in [rad]."""
    conjugate = q_true * np.array([1, -1, -1, -1])
    w1, v1 = conjugate[0], conjugate[1:]
    w2, v2 = q_measured[..., 0], q_measured[..., 1:]
    vector = w1 * v2 + w2[..., None] * v1 + np.cross(v1, v2)
    return 2 * vector * np.sign(w1 * w2 - v2 @ v1)[..., None]


def test_sensor_noise_and_bias_statistics(description, mujoco_model, standing_data):
    model, data = mujoco_model, standing_data
    settings = SensorGap(enabled=True)
    reader = FootForceReader(model, description)
    reader.capture(data)  # after mj_forward: contacts and forces of the same state
    sensors = SensorModel(settings, seed=11, model=model, description=description, foot_reader=reader)
    biases = {key: {k: v.copy() for k, v in d.items()} for key, d in sensors.biases.items()}
    exact = SensorModel(SensorGap(), seed=0).read(model, data, description, reader)
    count = 3000
    readings = [sensors.read(model, data, description, reader) for _ in range(count)]

    def check(samples, truth, std, bias=None):
        errors = np.asarray(samples) - truth
        assert errors.std(axis=0).mean() == pytest.approx(std, rel=0.1)
        mean = errors.mean(axis=0)
        expected = np.zeros_like(mean) if bias is None else bias
        assert np.abs(mean - expected).max() < 5 * std / np.sqrt(count)
        # Biases are constant: both halves of the record agree.
        half = count // 2
        assert np.abs(errors[:half].mean(0) - errors[half:].mean(0)).max() < 7 * std / np.sqrt(half)

    step = settings.encoder_quantization
    positions = np.array([r.joint_positions for r in readings])
    np.testing.assert_allclose(positions / step, np.rint(positions / step), atol=1e-6)
    # Quantisation adds step²/12 to the variance.
    check(positions, exact.joint_positions, np.hypot(settings.encoder_noise, step / np.sqrt(12)))
    check([r.joint_velocities for r in readings], exact.joint_velocities, settings.encoder_velocity_noise)
    for imu in description.imus:
        name = imu.name
        check(
            [r.imus[name].gyro for r in readings],
            exact.imus[name].gyro,
            settings.gyro_noise,
            biases["gyro"][name],
        )
        check([r.imus[name].accel for r in readings], exact.imus[name].accel, settings.accel_noise)
        quats = np.array([r.imus[name].quat for r in readings])
        np.testing.assert_allclose(np.linalg.norm(quats, axis=1), 1.0, atol=1e-12)
        rotation = _rotation_vector_between(exact.imus[name].quat, quats)
        check(rotation, 0.0, settings.imu_orientation_noise, biases["imu_orientation"][name])
        assert np.abs(biases["gyro"][name]).max() <= settings.gyro_bias_max
        assert np.abs(biases["imu_orientation"][name]).max() <= settings.imu_orientation_bias_max
    for side in reader.sides:
        cells = np.array([r.load_cells[side] for r in readings])
        check(cells, exact.load_cells[side], settings.load_cell_noise, biases["load_cells"][side])
        assert 0 < np.abs(biases["load_cells"][side]).max() <= settings.load_cell_bias_max
    assert all(np.array_equal(sensors.biases["gyro"][k], v) for k, v in biases["gyro"].items())


def test_sensor_noise_is_deterministic_per_seed(description, mujoco_model, standing_data):
    model, data = mujoco_model, standing_data
    reader = FootForceReader(model, description)
    reader.capture(data)  # after mj_forward: contacts and forces of the same state
    sampled = sample_gap(load_reality_gap("hardware"), 3)

    def sequence(sensors):
        readings = [sensors.read(model, data, description, reader) for _ in range(5)]
        return np.concatenate(
            [
                np.concatenate([r.joint_positions, r.imus["pelvis_imu"].quat, r.load_cells["left"].ravel()])
                for r in readings
            ]
        )

    first, again = sequence(sampled.sensor_model()), sequence(sampled.sensor_model())
    np.testing.assert_array_equal(first, again)
    assert not np.array_equal(first, sequence(sample_gap(load_reality_gap("hardware"), 4).sensor_model()))


def test_command_delay():
    delay = CommandDelay(1)
    assert delay.push(np.array([1.0]))[0] == 1.0  # start-up: the first command is held
    assert delay.push(np.array([2.0]))[0] == 1.0
    assert delay.push(np.array([3.0]))[0] == 2.0
    assert CommandDelay(0).push(np.array([5.0]))[0] == 5.0


def test_cli_help_names_every_builtin_profile():
    from exostab.cli.main import PROFILE_CHOICES

    assert all(name in PROFILE_CHOICES for name in BUILTIN_GAPS)
