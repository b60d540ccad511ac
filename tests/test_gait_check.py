"""The independent gait checker: invariants on a static gait, broken gaits fail, the impact map,
the accuracy of the reconstructed floating base, the report and the plots."""

from __future__ import annotations

import dataclasses

import mujoco
import numpy as np
import pytest

from exostab.errors import ConfigError
from exostab.gait.check import (
    check_gait,
    format_report,
    mass_matrix,
    plastic_impact,
    plot_gait_check,
    site_jacobian,
)
from exostab.gait.dynamics import qpos_from_coordinates
from exostab.gait.gait_file import Gait, GaitDomain
from exostab.model.standing import standing_configuration

DEGREE = 7


@pytest.fixture(scope="module")
def pose(description):
    return standing_configuration(description)


def static_domain(pose, name: str = "right_stance", stance: str = "right") -> GaitDomain:
    joints = pose.qpos[7:]
    base = np.concatenate([pose.qpos[:3], np.zeros(3)])  # the standing pose is upright: rpy = 0
    return GaitDomain(
        name=name,
        stance=stance,
        step_duration=1.0,
        joint_coefficients=np.tile(joints[:, None], (1, DEGREE + 1)),
        base_coefficients=np.tile(base[:, None], (1, DEGREE + 1)),
    )


def make_gait(description, pose, domains, form="symmetric_one_domain", **changes) -> Gait:
    centres = pose.position_sole_centres_in_world
    gait = Gait(
        model_name=description.name,
        model_hash=description.content_hash(),
        joint_names=description.joint_names,
        hybrid_form=form,
        domains=tuple(domains),
        initial_x=np.concatenate([pose.qpos[:3], np.zeros(3), pose.qpos[7:]]),
        initial_xd=np.zeros(18),
        step_length=0.0,
        step_width=float(centres[0, 1] - centres[1, 1]),
    )
    return dataclasses.replace(gait, **changes)


@pytest.fixture(scope="module")
def static_gait(description, pose):
    return make_gait(description, pose, [static_domain(pose)])


@pytest.fixture(scope="module")
def static_report(description, static_gait):
    return check_gait(static_gait, description)


def test_static_gait_carries_the_weight_on_the_stance_foot(description, static_report):
    samples = static_report.domains[0]
    weight = description.total_mass * description.gravity
    wrench = samples.wrench_in_sole
    assert len(samples.tau) == 200 and samples.tau[0] == 0.0 and samples.tau[-1] == 1.0
    np.testing.assert_allclose(wrench[:, 2], weight, rtol=1e-6)
    assert np.abs(wrench[:, :2]).max() < 1e-6 * weight  # nothing moves: no horizontal force
    assert np.abs(wrench[:, 5]).max() < 1e-6 * weight  # ... and no yaw moment
    assert np.all(np.isfinite(samples.torques))
    print(f"static gait: Fz = {wrench[0, 2]:.6f} N, m g = {weight:.6f} N")


def test_static_cop_is_the_com_ground_projection(description, mujoco_model, static_report):
    samples = static_report.domains[0]
    data = mujoco.MjData(mujoco_model)
    data.qpos[:] = samples.qpos[0]
    mujoco.mj_kinematics(mujoco_model, data)
    mujoco.mj_comPos(mujoco_model, data)
    site = mujoco_model.site("right_sole").id
    rotation_sole_to_world = data.site_xmat[site].reshape(3, 3)
    position_com_in_sole = rotation_sole_to_world.T @ (data.subtree_com[1] - data.site_xpos[site])
    error = np.abs(samples.cop_in_sole - position_com_in_sole[:2]).max()
    assert error < 1e-9
    print(f"static gait: |COP − COM projection| = {error:.2e} m")


def test_static_gait_fails_on_clearance_only_where_it_should(static_report):
    report = static_report
    assert not report.passed
    assert not report.item("swing_clearance").passed  # the swing foot never lifts
    assert not report.item("impact_vertical_speed").passed
    assert not report.item("impact_impulse").passed  # nothing lands, no impulse
    for name in (
        "base_position",
        "base_orientation",
        "initial_state_qpos",
        "initial_state_qvel",
        "stance_sole_height",
        "stance_sole_tilt",
        "impact_height",
        "impact_tilt",
        "friction",
        "normal_force",
        "yaw_moment",
        "joint_range",
        "joint_velocity",
        "pelvis_roll",
        "step_length",
        "step_width",
        "swing_penetration",
    ):
        assert report.item(name).passed, report.item(name)
    assert report.item("base_position").value < 1e-12
    periodicity = report.item("periodicity_qpos")
    # Bounded by the mirror asymmetry of the sole centres (33 µm in each foot, 66 µm apart).
    assert periodicity.passed and periodicity.value < 6.6e-5
    assert report.item("periodicity_qvel").value < 1e-9
    np.testing.assert_allclose(report.step_shift, 0.0, atol=1e-9)
    print(
        f"static gait: periodicity |Δqpos| = {periodicity.value:.2e}, "
        f"|Δqvel| = {report.item('periodicity_qvel').value:.2e}"
    )


def test_a_broken_stance_knee_breaks_the_contact_residual(description, pose, static_gait):
    domain = static_gait.domains[0]
    coefficients = domain.joint_coefficients.copy()
    coefficients[description.joint_names.index("RightSagittalKneeJoint")] += 0.5
    broken = dataclasses.replace(
        static_gait, domains=(dataclasses.replace(domain, joint_coefficients=coefficients),)
    )
    report = check_gait(broken, description, samples=30)
    assert not report.item("base_position").passed
    assert report.item("base_position").value > 0.05
    assert not report.item("initial_state_qpos").passed  # initial_x no longer on the outputs
    assert not report.passed


def test_constraints_come_from_the_gait_file(description, static_gait):
    lenient = dataclasses.replace(static_gait, constraints={"clearance_min": 0.0})
    assert check_gait(lenient, description, samples=5).item("swing_clearance").passed
    with pytest.raises(ConfigError, match="unknown setting"):
        check_gait(dataclasses.replace(static_gait, constraints={"bogus": 1.0}), description, samples=5)


def test_two_domain_static_gait_checks_both_domains(description, pose):
    gait = make_gait(
        description,
        pose,
        [static_domain(pose), static_domain(pose, "left_stance", "left")],
        form="two_domain",
    )
    report = check_gait(gait, description, samples=20)
    assert [samples.stance for samples in report.domains] == ["right", "left"]
    assert report.item("reset_qpos", "right_stance").value < 1e-9
    assert report.item("periodicity_qpos", "left_stance").value < 1e-9
    # Left stance: the same weight, now on the left sole.
    np.testing.assert_allclose(
        report.domains[1].wrench_in_sole[:, 2], description.total_mass * description.gravity, rtol=1e-6
    )


def moving_gait(description, pose, seed: int = 0, duration: float = 0.6) -> Gait:
    rng = np.random.default_rng(seed)
    domain = static_domain(pose)
    coefficients = domain.joint_coefficients + rng.normal(scale=0.1, size=domain.joint_coefficients.shape)
    coefficients[:, 0] = pose.qpos[7:]  # keep initial_x on the outputs
    domain = dataclasses.replace(domain, joint_coefficients=coefficients, step_duration=duration)
    return make_gait(description, pose, [domain])


def test_reconstructed_base_keeps_the_stance_sole_still(description, mujoco_model, pose):
    """Velocity and acceleration of the stance sole implied by the finite-differenced base,
    against MuJoCo's exact Jacobian and its time derivative (mj_jacDot)."""
    report = check_gait(moving_gait(description, pose), description, samples=40)
    samples = report.domains[0]
    data = mujoco.MjData(mujoco_model)
    site = mujoco_model.site("right_sole").id
    body = mujoco_model.site_bodyid[site]
    worst_velocity = worst_acceleration = 0.0
    for qpos, qvel, qacc in zip(samples.qpos, samples.qvel, samples.qacc, strict=True):
        data.qpos[:], data.qvel[:] = qpos, qvel
        mujoco.mj_forward(mujoco_model, data)
        jacobian = site_jacobian(mujoco_model, data, site)
        derivative = np.zeros((6, mujoco_model.nv))
        mujoco.mj_jacDot(mujoco_model, data, derivative[:3], derivative[3:], data.site_xpos[site], body)
        worst_velocity = max(worst_velocity, np.abs(jacobian @ qvel).max())
        worst_acceleration = max(worst_acceleration, np.abs(jacobian @ qacc + derivative @ qvel).max())
    assert np.abs(samples.qacc[:, :6]).max() > 1.0  # the gait does move the base
    assert worst_velocity < 1e-9
    assert worst_acceleration < 1e-6


def test_ground_force_obeys_newtons_law(description, mujoco_model, pose):
    """Σ F = m (a_com − g), with a_com from finite differences of MuJoCo's whole-body COM."""
    report = check_gait(moving_gait(description, pose, seed=1, duration=1.0), description, samples=401)
    samples = report.domains[0]
    data = mujoco.MjData(mujoco_model)
    site = mujoco_model.site("right_sole").id
    com, force_in_world = [], []
    for qpos, wrench in zip(samples.qpos, samples.wrench_in_sole, strict=True):
        data.qpos[:] = qpos
        mujoco.mj_kinematics(mujoco_model, data)
        mujoco.mj_comPos(mujoco_model, data)
        com.append(data.subtree_com[1].copy())
        force_in_world.append(data.site_xmat[site].reshape(3, 3) @ wrench[:3])
    dt = samples.tau[1] * samples.step_duration
    acceleration = np.gradient(np.gradient(np.array(com), dt, axis=0), dt, axis=0)
    gravity = np.array([0.0, 0.0, -description.gravity])
    expected = description.total_mass * (acceleration - gravity)
    error = np.abs(np.array(force_in_world) - expected)[3:-3]
    assert np.abs(acceleration).max() > 0.5
    assert error.max() < 1e-3 * description.total_mass * description.gravity


@pytest.mark.parametrize("seed", range(4))
def test_plastic_impact_stops_the_sole_and_dissipates(description, mujoco_model, seed):
    rng = np.random.default_rng(seed)
    x = np.concatenate([rng.uniform(-0.5, 0.5, 3), rng.uniform(-0.3, 0.3, 3), rng.uniform(-0.15, 0.15, 12)])
    qpos = qpos_from_coordinates(x)
    qvel = rng.normal(size=mujoco_model.nv)
    data = mujoco.MjData(mujoco_model)
    site = mujoco_model.site("left_sole").id
    impact = plastic_impact(mujoco_model, data, qpos, qvel, site)
    data.qpos[:] = qpos
    mujoco.mj_fwdPosition(mujoco_model, data)
    jacobian = site_jacobian(mujoco_model, data, site)
    mass = mass_matrix(mujoco_model, data)
    assert np.abs(jacobian @ impact.qvel).max() < 1e-10
    assert impact.qvel @ mass @ impact.qvel <= qvel @ mass @ qvel + 1e-12
    np.testing.assert_allclose(mass @ (impact.qvel - qvel), jacobian.T @ impact.impulse_in_world, atol=1e-9)


def test_report_table(static_report):
    text = format_report(static_report)
    assert "swing_clearance" in text and "FAIL" in text and "periodicity_qpos" in text


@pytest.mark.slow  # five multi-panel figures: ~4 s of matplotlib
def test_report_plots(static_report, tmp_path):
    paths = plot_gait_check(static_report, tmp_path / "plots")
    assert len(paths) == 5
    for path in paths:
        assert path.is_file() and path.suffix == ".png"
        assert path.stat().st_size > 5000, path
