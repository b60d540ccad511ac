"""Reality-gap profiles (exostab.sim.reality_gap) and the simulation-only MJCF options they
produce (exostab.model.sim_options): loading, sampling, the perturbed MuJoCo model, the sensor
model's noise statistics."""

from __future__ import annotations

import dataclasses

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
    assert BUILTIN_GAPS == ("ideal", "hardware")
    ideal, hardware = load_reality_gap("ideal"), load_reality_gap("hardware")
    assert not any(getattr(ideal, key).enabled for key in EFFECTS)
    assert all(getattr(hardware, key).enabled for key in EFFECTS)
    assert hardware.delay.control_delay_ticks == 1
    with pytest.raises(ConfigError, match="reality_gap"):
        load_reality_gap("no_such_profile")


def test_toml_overrides_the_hardware_profile(tmp_path):
    path = tmp_path / "noisy.toml"
    path.write_text("[sensors]\ngyro_noise = 0.01\n[contact]\nfriction_range = [0.5, 0.6]\n")
    gap = load_reality_gap(path)
    hardware = load_reality_gap("hardware")
    assert gap.name == "noisy"
    assert gap.sensors == dataclasses.replace(hardware.sensors, gyro_noise=0.01)
    assert gap.contact.friction_range == (0.5, 0.6)
    assert gap.flexibility == hardware.flexibility and gap.delay == hardware.delay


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
        ("[delay]\ncontrol_delay_ticks = 1.5\n", "delay.control_delay_ticks"),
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
    assert 0.95 <= first.torso_mass_scale <= 1.05
    assert max(abs(v) for v in first.torso_com_offset) <= 0.01
    assert 0.02 <= first.contact.solref_timeconst <= 0.03 and 0.8 <= first.contact.friction <= 1.0
    assert first.control_delay_ticks == 1


def test_effects_use_independent_streams():
    """Switching one effect off must not change another effect's draws."""
    hardware = load_reality_gap("hardware")
    no_flex = dataclasses.replace(
        hardware, flexibility=dataclasses.replace(hardware.flexibility, enabled=False)
    )
    assert sample_gap(no_flex, 3).terrain == sample_gap(hardware, 3).terrain
    assert sample_gap(no_flex, 3).flex_joints == ()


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
