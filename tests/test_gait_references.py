"""The controller's references come from the gait's joints (stance-leg FK with the sole flat),
and its COP filter window is set from the gait's own nominal COP.

The FK references are checked against MuJoCo's kinematics of the same joints, an independent
path; the COP window rule against synthetic envelopes.
"""

from __future__ import annotations

import dataclasses

import mujoco
import numpy as np
import pytest

from exostab.control.ankle_kinematics import AnkleGeometry, AnkleKinematics, SwingFootIK
from exostab.control.controller import (
    COP_ALPHA_DEFAULT,
    COP_WINDOW_MARGIN,
    AnkleCompensationController,
    ControllerConfig,
    cop_alpha_for_gait,
)
from exostab.control.trajectory import GaitTrajectory
from exostab.errors import ConfigError
from exostab.gait.check import check_gait, nominal_cop_envelope
from exostab.gait.cop_envelope import CopEnvelope
from exostab.model.mjcf import build_mujoco_model
from exostab.model.rotations import rpy_from_rotation


@pytest.mark.parametrize("stance", ["right", "left"])
def test_references_match_mujoco_kinematics(description, gait, stance):
    """Pelvis roll/pitch and the swing foot's tilt with the stance sole flat, from MuJoCo."""
    trajectory = GaitTrajectory(gait, description)
    model = build_mujoco_model(description)
    data = mujoco.MjData(model)
    swing = "left" if stance == "right" else "right"
    for tau in np.linspace(0.0, 1.0, 9):
        setpoint = trajectory.setpoint(stance, tau)
        data.qpos[:] = 0.0
        data.qpos[3] = 1.0
        data.qpos[7:] = setpoint.joint_positions
        mujoco.mj_kinematics(model, data)
        rotation_stance = data.site_xmat[model.site(f"{stance}_sole").id].reshape(3, 3)
        rotation_swing = data.site_xmat[model.site(f"{swing}_sole").id].reshape(3, 3)
        rotation_pelvis = data.xmat[1].reshape(3, 3)
        # Rotate the whole robot so the stance sole is flat (identity), heading included.
        expected_pelvis = rpy_from_rotation(rotation_stance.T @ rotation_pelvis)[:2]
        expected_up = (rotation_stance.T @ rotation_swing)[2, :2]
        assert np.abs(setpoint.pelvis_rpy[:2] - expected_pelvis).max() < 1e-4, tau
        assert np.abs(setpoint.swing_up_in_swing_foot - expected_up).max() < 1e-4, tau


def test_a_consistent_gait_gives_its_base_columns(description, gait):
    trajectory = GaitTrajectory(gait, description)
    for reference in trajectory.references.values():
        assert reference.fit_residual < 1e-5
        assert reference.max_base_difference < np.radians(0.05)


def test_references_follow_the_joints_not_the_base_columns(description, gait):
    """A gait whose base roll column is off by 1° (as an Euler-convention slip would make it)
    gets the same pelvis reference: the joints are what the robot executes."""
    domain = gait.domains[0]
    base = domain.base_coefficients.copy()
    base[3] += np.radians(1.0)
    shifted = dataclasses.replace(gait, domains=(dataclasses.replace(domain, base_coefficients=base),))
    original, moved = GaitTrajectory(gait, description), GaitTrajectory(shifted, description)
    for tau in (0.1, 0.5, 0.9):
        a, b = original.setpoint("right", tau), moved.setpoint("right", tau)
        assert np.abs(a.pelvis_rpy[:2] - b.pelvis_rpy[:2]).max() < 1e-9
    assert moved.references["right"].max_base_difference > np.radians(0.9)


def test_swing_ik_reaches_a_tilted_target(description):
    kinematics = AnkleKinematics(AnkleGeometry.from_description(description, "left"))
    ik = SwingFootIK(kinematics)
    rng = np.random.default_rng(3)
    for _ in range(10):
        angles = rng.uniform(-0.15, 0.15, 3)
        rotation_shank = rpy_rotation(*angles)
        target = tuple(rng.uniform(-0.1, 0.1, 2))
        result = ik.solve(rotation_shank, target)
        assert result.converged
        foot = kinematics.rotation_foot(rotation_shank, result.q_sagittal, result.q_henke)
        assert np.abs(foot[2, :2] - np.asarray(target)).max() < 1e-9


def rpy_rotation(roll, pitch, yaw):
    from exostab.model.rotations import rotation_from_rpy

    return rotation_from_rpy((roll, pitch, yaw))


def _envelope(fraction_x: float, fraction_y: float) -> CopEnvelope:
    return CopEnvelope(x_range=(-0.01, 0.01), y_range=(-0.01, 0.01), fraction=(fraction_x, fraction_y))


def test_cop_alpha_contains_the_gait_cop_with_the_margin():
    assert cop_alpha_for_gait(None, None) == COP_ALPHA_DEFAULT
    assert cop_alpha_for_gait(None, _envelope(0.5, 0.3)) == COP_ALPHA_DEFAULT
    assert cop_alpha_for_gait(None, _envelope(0.9, 0.3)) == pytest.approx(0.9 + COP_WINDOW_MARGIN)
    assert cop_alpha_for_gait(0.97, _envelope(0.9, 0.3)) == 0.97
    with pytest.raises(ConfigError, match="would clip this gait's own COP"):
        cop_alpha_for_gait(0.8, _envelope(0.9, 0.3))
    with pytest.raises(ConfigError, match="no window alpha <= 1"):
        cop_alpha_for_gait(None, _envelope(0.3, 0.97))
    with pytest.raises(ConfigError, match="cop_alpha"):
        cop_alpha_for_gait(1.5, None)


def test_controller_refuses_an_incompatible_gait_at_load_time(description, gait):
    with pytest.raises(ConfigError):
        AnkleCompensationController(gait, description, ControllerConfig(cop_alpha=0.3), _envelope(0.5, 0.3))
    # Without the COP filter the window is irrelevant.
    AnkleCompensationController(
        gait, description, ControllerConfig(cop_filter=False, cop_alpha=0.3), _envelope(0.5, 0.3)
    )


def test_nominal_cop_envelope_is_the_checks(description, gait):
    envelope = nominal_cop_envelope(gait, description, samples=200)
    report = check_gait(gait, description)
    item = report.item("cop_envelope")
    assert item.passed and abs(item.value - envelope.max_fraction) < 1e-9
    assert 0.0 < envelope.fraction[0] < 1.0 and 0.0 < envelope.fraction[1] < 1.0
    # The envelope lies inside the paper's COP rectangle around the ankle, as the gait demands.
    ankle_x = description.foot("right").position_ankle_in_sole[0]
    half_length = report.constraints.cop_length / 2
    assert (
        ankle_x - half_length - 1e-6
        <= envelope.x_range[0]
        <= envelope.x_range[1]
        <= ankle_x + half_length + 1e-6
    )
