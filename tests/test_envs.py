"""The Gymnasium environment ``exostab/ExoWalk-v0``: Gymnasium's checker, determinism, a zero
action is ``exostab walk`` tick for tick, the action's torques, random-action smoke runs, the
vector env and the settings."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

gymnasium = pytest.importorskip("gymnasium")

import exostab.envs  # noqa: E402  (registers the env)
from exostab.control.controller import ControllerConfig  # noqa: E402
from exostab.envs import ENV_ID, EnvConfig, ExoWalkEnv, load_env_config  # noqa: E402
from exostab.envs.action import ActionMap  # noqa: E402
from exostab.envs.config import ActionConfig  # noqa: E402
from exostab.errors import ConfigError  # noqa: E402
from exostab.sim.push import Push  # noqa: E402
from exostab.sim.reality_gap import load_reality_gap, sample_gap  # noqa: E402
from exostab.sim.walker import WalkSettings, simulate_walk  # noqa: E402

FALLING_SEED = 2
"""A hardware-profile seed on which the compensated walk falls after 2 steps (3.0 s)."""


def _zeros(env) -> np.ndarray:
    return np.zeros(env.action_space.shape, dtype=env.action_space.dtype)


@pytest.mark.slow  # Gymnasium's checker steps several episodes (3 s); the other env tests are fast
def test_gymnasium_env_checker_passes():
    from gymnasium.utils.env_checker import check_env

    env = gymnasium.make(ENV_ID, profile="ideal", render_mode="rgb_array", width=64, height=48)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env.unwrapped, skip_render_check=False)
    # Unbounded measurements are the MuJoCo envs' convention too; any other warning fails.
    others = [str(w.message) for w in caught if "infinity" not in str(w.message)]
    assert not others, others
    env.reset(seed=0)
    frame = env.render()
    assert frame.shape == (48, 64, 3) and frame.dtype == np.uint8 and frame.std() > 0
    env.close()


@pytest.mark.parametrize("policy_rate", [pytest.param(1000.0, marks=pytest.mark.slow), 100.0])
def test_zero_action_is_the_walk(description, gait, policy_rate):
    """Same steps, same fall, and the pelvis (the whole qpos) identical to the bit at every env
    step, against ``simulate_walk``'s per-tick log on the walk's own seed (hardware profile: noise,
    bias, delay, flexibility, terrain)."""
    walk = simulate_walk(
        description,
        gait,
        ControllerConfig(),
        sample_gap(load_reality_gap("hardware"), FALLING_SEED),
        WalkSettings(steps=20, log=True),
    )
    assert walk.fell and walk.steps_walked == 2  # the case this test is about: a fall, after steps
    env = ExoWalkEnv(policy_rate=policy_rate, profile="hardware", max_steps=20)
    env.reset(seed=FALLING_SEED)
    ticks = env.config.ticks_per_step
    qpos = [env.data.qpos.copy()]
    while True:
        _, _, terminated, truncated, info = env.step(_zeros(env))
        qpos.append(env.data.qpos.copy())
        if terminated or truncated:
            break
    assert terminated and not truncated
    assert info["steps_walked"] == walk.steps_walked
    assert info["fall_reason"] == walk.fall_reason and not info["is_success"]
    assert info["time"] == walk.time
    logged = walk.log["qpos"]  # qpos at the start of every tick
    env_qpos = np.array(qpos[:-1])  # the last step may end early (the fall)
    np.testing.assert_array_equal(env_qpos, logged[::ticks][: len(env_qpos)])
    assert len(env_qpos) == -(-len(logged) // ticks)


def test_same_seed_same_episode_and_another_seed_another():
    """Hardware profile with a random push: same seed and actions → identical observations and
    rewards; the next seed samples another gap (other observations)."""
    runs = []
    for seed in (5, 5, 6):
        env = ExoWalkEnv(profile="hardware", pushes={"probability": 1.0, "start": [0.1, 0.3]})
        observation, info = env.reset(seed=seed)
        actions = np.random.default_rng(0).uniform(-0.3, 0.3, (40, env.action_space.shape[0]))
        trace = [observation]
        rewards = []
        for action in actions:
            observation, reward, terminated, truncated, _ = env.step(action.astype(np.float32))
            trace.append(observation)
            rewards.append(reward)
            if terminated or truncated:
                break
        runs.append((np.array(trace), np.array(rewards), env.settings.pushes))
    assert len(runs[0][2]) == 1
    np.testing.assert_array_equal(runs[0][0], runs[1][0])
    np.testing.assert_array_equal(runs[0][1], runs[1][1])
    assert runs[0][2] == runs[1][2]
    assert runs[0][2] != runs[2][2]
    assert not np.array_equal(runs[0][0][0], runs[2][0][0])


def test_reset_without_seed_continues_the_stream():
    env = ExoWalkEnv(profile="ideal")
    env.reset(seed=11)
    assert env.realisation.seed == 11
    env.reset()
    second = env.realisation.seed
    env.reset(seed=11)
    env.reset()
    assert env.realisation.seed == second != 11


def test_action_becomes_kp_times_the_target_shift():
    names = ("LeftFrontalHipJoint", "LeftSagittalKneeJoint", "LeftHenkeAnkleJoint")
    kp = np.array([41000.0, 24000.0, 2500.0])
    limit = np.array([350.0, 219.0, 82.0])
    controller = np.array([10.0, -20.0, 30.0])
    residual = ActionMap(ActionConfig(), names, kp, limit)
    assert residual.joint_names == ("LeftFrontalHipJoint", "LeftHenkeAnkleJoint")  # no knee
    residual.hold(np.array([0.001, -0.5]))
    np.testing.assert_allclose(residual.torques(controller), [10.0 + 41.0 * 0.02, -20.0, 30.0 - 25.0])
    residual.hold(np.array([1.0, -1.0]))
    np.testing.assert_array_equal(residual.torques(controller), [350.0, -20.0, 30.0 - 50.0])
    raw = ActionMap(ActionConfig(mode="torques", joints="all"), names, kp, limit)
    raw.hold(np.array([0.5, -2.0, 0.0]))  # clipped to [-1, 1]
    np.testing.assert_array_equal(raw.torques(controller), [175.0, -219.0, 0.0])


def test_residual_changes_the_walk_through_the_controller_torques():
    """A constant residual on the ankles moves the robot away from the zero-action walk, in the
    ideal profile (no delay: the first tick's ctrl is the controller's torque plus kp·Δq)."""
    env = ExoWalkEnv(profile="ideal", policy_rate=1000.0, action={"joints": "ankles"})
    env.reset(seed=0)
    before = env.controller.torques.copy()
    env.step(np.full(env.action_space.shape, 0.5, dtype=np.float32))
    expected = np.clip(
        before[env.action_map.joints] + 0.5 * env.action_map.per_unit,
        -env.action_map.torque_limit[env.action_map.joints],
        env.action_map.torque_limit[env.action_map.joints],
    )
    np.testing.assert_array_equal(env.data.ctrl[env.action_map.joints], expected)
    assert env.realisation.control_delay_ticks == 0


@pytest.mark.slow  # 1 s; the fast run keeps the zero-action, seeding and vector-env tests
def test_random_actions_smoke_with_resets():
    """Random actions on the hardware profile with pushes: observations in the space, finite
    rewards, reward terms and infos, and episodes that end are reset."""
    env = gymnasium.make(ENV_ID, profile="hardware", pushes={"probability": 0.5}, max_steps=2)
    observation, _ = env.reset(seed=3)
    env.action_space.seed(3)
    episodes = 0
    for _ in range(300):
        observation, reward, terminated, truncated, info = env.step(env.action_space.sample())
        assert env.observation_space.contains(observation)
        assert np.isfinite(reward)
        assert set(info["reward_terms"]) == {"progress", "tracking", "torque"}
        assert info["stance"] in ("left", "right")
        if terminated or truncated:
            assert terminated == bool(info["fall_reason"])
            episodes += 1
            observation, _ = env.reset()
    assert episodes >= 1
    with pytest.raises(gymnasium.error.ResetNeeded):
        fresh = ExoWalkEnv(profile="ideal")
        fresh.step(_zeros(fresh))


@pytest.mark.slow  # the reference controller is ~1 ms a tick; compiled = reference is tested fast elsewhere
def test_reference_controller_runs_the_same_walk():
    """compiled=False: the readable reference controller (bit-equal to the compiled one) gives the
    same observations over 30 env steps of the hardware profile."""
    runs = []
    for compiled in (True, False):
        env = ExoWalkEnv(profile="hardware", compiled=compiled)
        trace = [env.reset(seed=FALLING_SEED)[0]]
        trace += [env.step(_zeros(env))[0] for _ in range(30)]
        runs.append(np.array(trace))
    np.testing.assert_allclose(runs[0], runs[1], rtol=0, atol=1e-9)


def test_observation_layout_names_the_reading():
    env = ExoWalkEnv(profile="ideal")
    observation, _ = env.reset(seed=0)
    layout = env.observation_layout
    reading = env._loop.reading
    assert len(layout.names()) == observation.size == env.observation_space.shape[0]
    np.testing.assert_array_equal(observation[layout.joint_positions], reading.joint_positions)
    np.testing.assert_array_equal(observation[layout.imu("pelvis_imu")][:4], reading.imus["pelvis_imu"].quat)
    np.testing.assert_array_equal(
        observation[layout.load_cells("right")].reshape(4, 3), reading.load_cells["right"]
    )
    assert observation[layout.stance] == 0.0  # the shipped gait starts on the right leg
    # Offsets right: every IMU's quaternion slice is a unit quaternion (the gyro next to it is not).
    for name in env.observation_layout.sensors.imu_names:
        assert np.linalg.norm(observation[layout.imu(name)][:4]) == pytest.approx(1.0, abs=1e-3)


def test_make_vec_steps_n_robots_and_autoresets():
    envs = gymnasium.make_vec(ENV_ID, num_envs=3, profile="ideal", max_time=0.05)
    assert isinstance(envs, exostab.envs.ExoWalkVectorEnv)
    observations, infos = envs.reset(seed=7)
    assert observations.shape == (3, envs.single_observation_space.shape[0])
    assert list(infos["gap_seed"]) == [7, 8, 9]
    actions = np.zeros((3, envs.single_action_space.shape[0]), dtype=np.float32)
    for _ in range(5):  # 5 steps of 10 ms: the 50 ms limit truncates every robot at step 5
        observations, rewards, terminated, truncated, infos = envs.step(actions)
    assert truncated.all() and not terminated.any()
    observations, rewards, terminated, truncated, infos = envs.step(actions)  # next-step autoreset
    assert np.all(rewards == 0.0) and np.all(infos["time"] == 0.0)
    envs.close()


def test_settings_from_toml_and_bad_values_refused(tmp_path):
    path = tmp_path / "env.toml"
    path.write_text(
        'profile = "ideal"\npolicy_rate = 250\n[action]\nmode = "torques"\njoints = "all"\n'
        "[reward]\ntorque = 0.0\n[pushes]\nprobability = 1.0\nforce = [10.0, 20.0]\n"
    )
    config = load_env_config(path)
    assert config.ticks_per_step == 4 and config.action.mode == "torques" and config.reward.torque == 0.0
    assert config.pushes.force == (10.0, 20.0)
    env = gymnasium.make(ENV_ID, config=path)
    assert env.action_space.shape == (12,) and env.metadata["render_fps"] == 250
    for bad in ({"policy_rate": 50.0}, {"policy_rate": 300.0}, {"action": {"mode": "position"}}):
        with pytest.raises(ConfigError):
            EnvConfig().replace(**bad)
    with pytest.raises(ConfigError, match="unknown"):
        ExoWalkEnv(profile="ideal").reset(options={"push": ()})


def test_explicit_pushes_and_profile_in_reset_options():
    env = ExoWalkEnv(profile="ideal")
    push = Push(50.0, direction=1.0, start=0.5, duration=0.2)
    env.reset(seed=1, options={"pushes": [push], "profile": "terrain"})
    assert env.settings.pushes == (push,) and env.realisation.gap.name == "terrain"
    env.reset(seed=1)
    assert env.settings.pushes == () and env.realisation.gap.name == "ideal"


def test_reaching_max_steps_truncates_with_success():
    env = ExoWalkEnv(profile="ideal", max_steps=1)
    env.reset(seed=0)
    while True:
        _, _, terminated, truncated, info = env.step(_zeros(env))
        if terminated or truncated:
            break
    assert truncated and not terminated
    assert info["steps_walked"] == 1 and info["is_success"]
