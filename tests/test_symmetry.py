"""The left/right relabeling map is an involution and mirrors the kinematics."""

from __future__ import annotations

import mujoco
import numpy as np

from exostab.model.symmetry import joint_relabeling, mirror_qpos, mirror_qvel

MIRROR = np.diag([1.0, -1.0, 1.0])


def random_qpos(model, description, rng):
    qpos = np.zeros(model.nq)
    qpos[:3] = rng.uniform(-1, 1, 3)
    qpos[3:7] = rng.normal(size=4)
    qpos[3:7] /= np.linalg.norm(qpos[3:7])
    # Within the intersection of mirrored ranges so the mirror image is also valid.
    qpos[7:] = rng.uniform(-0.15, 0.15, 12)
    return qpos


def test_relabeling_signs(description):
    permutation, signs = joint_relabeling(description)
    assert list(permutation) == list(range(6, 12)) + list(range(6))
    assert list(signs[:6]) == [-1, -1, 1, 1, 1, -1]


def test_mirroring_is_an_involution(description, mujoco_model):
    rng = np.random.default_rng(0)
    qpos = random_qpos(mujoco_model, description, rng)
    qvel = rng.normal(size=mujoco_model.nv)
    np.testing.assert_allclose(mirror_qpos(mirror_qpos(qpos, description), description), qpos)
    np.testing.assert_allclose(mirror_qvel(mirror_qvel(qvel, description), description), qvel)


def test_mirrored_configuration_mirrors_the_leg_frames(description, mujoco_model):
    """Body frames of the legs are mirror-symmetric in the reference; the sole centre (33 µm)
    and the IMU sites are not, so they are not checked here."""
    rng = np.random.default_rng(1)
    data, mirrored = mujoco.MjData(mujoco_model), mujoco.MjData(mujoco_model)
    for _ in range(10):
        qpos = random_qpos(mujoco_model, description, rng)
        data.qpos[:] = qpos
        mirrored.qpos[:] = mirror_qpos(qpos, description)
        mujoco.mj_kinematics(mujoco_model, data)
        mujoco.mj_kinematics(mujoco_model, mirrored)
        for body in description.bodies[1:]:
            other = (
                body.name.replace("Left", "Right")
                if "Left" in body.name
                else body.name.replace("Right", "Left")
            )
            i, j = mujoco_model.body(body.name).id, mujoco_model.body(other).id
            np.testing.assert_allclose(MIRROR @ data.xpos[i], mirrored.xpos[j], atol=1e-9)
            # Mirrored rotation: M R M, up to the sign flip of the mirrored frame's y axis.
            rotation = data.xmat[i].reshape(3, 3)
            np.testing.assert_allclose(MIRROR @ rotation @ MIRROR, mirrored.xmat[j].reshape(3, 3), atol=1e-9)


def test_the_coordinate_mirror_is_an_involution_and_matches_mirror_qvel(description):
    """One mirror map: applied twice it is the identity, and on the joints and base rates it
    is what :func:`mirror_qvel` does to a MuJoCo velocity (same sign convention)."""
    from exostab.model.symmetry import coordinate_mirror, mirror_qvel

    mirror = coordinate_mirror(description)
    np.testing.assert_array_equal(mirror @ mirror, np.eye(mirror.shape[0]))
    rates = np.random.default_rng(0).standard_normal(mirror.shape[0])
    np.testing.assert_array_equal(mirror @ rates, mirror_qvel(rates, description))
