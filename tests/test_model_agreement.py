"""MuJoCo, Pinocchio and adam (CasADi) built from the generated MJCF/URDF agree.

20 seeded random states; every quantity to 1e-9 relative (see
:mod:`exostab.model.crosscheck` for what is compared and how the free-flyer convention
differences are mapped).
"""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from exostab.model import floating_base as fb
from exostab.model.crosscheck import crosscheck_backends, random_state

pytest.importorskip("pinocchio", reason="Pinocchio is in the 'test' extra")

TOLERANCE = 1e-9

EXPECTED_QUANTITIES = {
    "mass matrix",
    "bias forces",
    "COM",
    "total mass",
    "frame positions",
    "frame rotations",
}


@pytest.fixture(scope="module")
def report(description):
    return crosscheck_backends(description, seeds=20)


def test_every_quantity_and_pair_is_compared(report):
    quantities = {key.rsplit(" ", 1)[0] for key in report.errors}
    assert quantities == EXPECTED_QUANTITIES
    assert len(report.errors) == 2 * len(EXPECTED_QUANTITIES)


def test_engines_agree_to_1e_9(report):
    failing = {key: value for key, value in report.errors.items() if not value < TOLERANCE}
    assert not failing


def test_velocity_convention_is_not_trivial(description, mujoco_model):
    """Guard against a vacuous agreement: at a rotated base, skipping the velocity map must
    make the mass matrices disagree."""
    qpos, _ = random_state(mujoco_model, description, np.random.default_rng(0))
    data = mujoco.MjData(mujoco_model)
    data.qpos[:] = qpos
    mujoco.mj_forward(mujoco_model, data)
    mass_mujoco = np.zeros((mujoco_model.nv, mujoco_model.nv))
    mujoco.mj_fullM(mujoco_model, data, mass_mujoco)
    velocity_map = fb.velocity_map(qpos)
    difference = np.abs(velocity_map.T @ mass_mujoco @ velocity_map - mass_mujoco).max()
    assert difference / np.abs(mass_mujoco).max() > 1e-3
