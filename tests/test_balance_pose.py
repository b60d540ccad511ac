"""Static one-leg balance pose (paper Fig. 8), checked with MuJoCo kinematics."""

from __future__ import annotations

import json

import mujoco
import numpy as np
import pytest

from exostab.cli.main import main
from exostab.experiments.balance_pose import BalanceSettings, build_balance_problem


def test_problem_builds_without_solving(description):
    problem = build_balance_problem(description)
    assert "static" in problem["blocks"] and problem["lbg"].size == problem["nlp"]["g"].shape[0]


def test_pose_is_balanced_on_the_right_foot(description, mujoco_model, balance_pose):
    pose = balance_pose
    assert pose.success
    weight = description.total_mass * description.gravity
    assert abs(pose.wrench[2] - weight) < 1e-6 * weight
    np.testing.assert_allclose(pose.cop_in_sole, pose.com_in_sole[:2], atol=1e-8)  # static: COP = COM
    settings = BalanceSettings()
    ankle = description.foot("right").position_ankle_in_sole
    assert abs(pose.cop_in_sole[0] - ankle[0]) <= settings.cop_length / 2 + 1e-8
    assert abs(pose.cop_in_sole[1] - ankle[1]) <= settings.cop_width / 2 + 1e-8
    # Independent check with MuJoCo's kinematics: right sole flat at the origin, left sole lifted.
    data = mujoco.MjData(mujoco_model)
    data.qpos[:] = pose.qpos
    mujoco.mj_kinematics(mujoco_model, data)
    right, left = data.site("right_sole"), data.site("left_sole")
    np.testing.assert_allclose(right.xpos, 0.0, atol=1e-7)
    assert right.xmat.reshape(3, 3)[2, 2] > 1 - 1e-10
    assert left.xpos[2] >= settings.swing_clearance - 1e-7
    assert left.xpos[1] - right.xpos[1] >= settings.swing_lateral_min - 1e-7
    limits = np.array([j.torque_limit for j in description.joints])
    assert np.all(np.abs(pose.torques) <= limits)


@pytest.mark.slow  # solves the pose again (the fixture's solve is shared with the rigs)
def test_cli_writes_pose_and_image(tmp_path, capsys):
    assert main(["experiment", "balance-pose", "--out", str(tmp_path), "--json"]) == 0
    payload = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    saved = json.loads((tmp_path / "balance_pose.json").read_text())
    assert len(saved["qpos_mujoco"]) == 19 and payload["metrics"]["status"] == "Solve_Succeeded"
    assert (tmp_path / "balance_pose.png").stat().st_size > 10_000
