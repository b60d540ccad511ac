"""Our generated models reproduce the AMBER lab reference XMLs in kinematics and inertia.

The reference files are read from ``$EXOSTAB_REFERENCE_DIR`` or ``../shared/reference/atalante``
next to the repository. Their STL meshes are not available, so mesh geoms and assets are
stripped before compiling; every body has an explicit ``<inertial>``, so the mass properties do
not depend on the meshes.
"""

from __future__ import annotations

import os
import xml.etree.ElementTree as ET
from pathlib import Path

import mujoco
import numpy as np
import pytest

from exostab.model.crosscheck import random_state
from exostab.model.description import load_description
from exostab.model.mjcf import build_mujoco_model

TOLERANCE = 1e-6
REFERENCE_DIR = Path(
    os.environ.get("EXOSTAB_REFERENCE_DIR", Path(__file__).resolve().parents[2] / "shared/reference/atalante")
)
CASES = [("atalante_loaded", "loadedExo.xml"), ("atalante_empty", "Amy_Li_emptyExo.xml")]
LOAD_CELL_SITES = {
    "left": ["opto1", "opto2", "opto3", "opto4"],
    "right": ["opto5", "opto6", "opto7", "opto8"],
}


def compile_reference(path: Path) -> mujoco.MjModel:
    root = ET.parse(path).getroot()
    for parent in root.iter():
        for child in list(parent):
            if child.tag == "mesh" or (child.tag == "geom" and child.get("type") == "mesh"):
                parent.remove(child)
    compiler = root.find("compiler")
    if compiler is not None:
        compiler.attrib.pop("meshdir", None)
    return mujoco.MjModel.from_xml_string(ET.tostring(root, encoding="unicode"))


def inertia_tensor(model: mujoco.MjModel, body: int) -> np.ndarray:
    rotation = np.zeros(9)
    mujoco.mju_quat2Mat(rotation, model.body_iquat[body])
    rotation = rotation.reshape(3, 3)
    return rotation @ np.diag(model.body_inertia[body]) @ rotation.T


def quat_distance(a: np.ndarray, b: np.ndarray) -> float:
    a, b = a / np.linalg.norm(a), b / np.linalg.norm(b)
    return float(min(np.abs(a - b).max(), np.abs(a + b).max()))


@pytest.fixture(scope="module", params=CASES, ids=[case[0] for case in CASES])
def pair(request):
    name, filename = request.param
    path = REFERENCE_DIR / filename
    if not path.is_file():
        pytest.skip(f"reference model {path} not present (set EXOSTAB_REFERENCE_DIR to check it)")
    description = load_description(name)
    return description, build_mujoco_model(description), compile_reference(path)


def test_bodies_match(pair):
    description, ours, reference = pair
    for body in description.bodies:
        i, j = ours.body(body.name).id, reference.body(body.name).id
        assert abs(ours.body_mass[i] - reference.body_mass[j]) < TOLERANCE, body.name
        assert np.abs(ours.body_ipos[i] - reference.body_ipos[j]).max() < TOLERANCE, body.name
        assert np.abs(inertia_tensor(ours, i) - inertia_tensor(reference, j)).max() < TOLERANCE, body.name
        if not body.floating:  # the root's position is the initial state, not a frame offset
            assert np.abs(ours.body_pos[i] - reference.body_pos[j]).max() < TOLERANCE, body.name
        assert quat_distance(ours.body_quat[i], reference.body_quat[j]) < TOLERANCE, body.name
    assert abs(ours.body_subtreemass[1] - reference.body_subtreemass[1]) < TOLERANCE


def test_joints_match(pair):
    description, ours, reference = pair
    reference_hinges = [
        reference.joint(i).name
        for i in range(reference.njnt)
        if reference.jnt_type[i] == mujoco.mjtJoint.mjJNT_HINGE
    ]
    assert list(description.joint_names) == reference_hinges
    for name in description.joint_names:
        i, j = ours.joint(name).id, reference.joint(name).id
        assert np.abs(ours.jnt_axis[i] - reference.jnt_axis[j]).max() < TOLERANCE, name
        assert np.abs(ours.jnt_pos[i] - reference.jnt_pos[j]).max() < TOLERANCE, name
        assert ours.body(ours.jnt_bodyid[i]).name == reference.body(reference.jnt_bodyid[j]).name
        if reference.jnt_limited[j]:
            assert np.abs(ours.jnt_range[i] - reference.jnt_range[j]).max() < TOLERANCE, name


@pytest.mark.parametrize("seed", range(5))
def test_world_poses_of_sensors_and_soles_match(pair, seed):
    """At random configurations: IMU and load-cell sites and the sole boxes are where the
    reference puts them (this also checks the whole kinematic chain)."""
    description, ours, reference = pair
    qpos, _ = random_state(ours, description, np.random.default_rng(seed))
    data_ours, data_reference = mujoco.MjData(ours), mujoco.MjData(reference)
    data_ours.qpos[:] = qpos
    data_reference.qpos[:] = qpos
    mujoco.mj_kinematics(ours, data_ours)
    mujoco.mj_kinematics(reference, data_reference)
    for imu in description.imus:
        assert np.abs(data_ours.site(imu.name).xpos - data_reference.site(imu.name).xpos).max() < TOLERANCE
        assert np.abs(data_ours.site(imu.name).xmat - data_reference.site(imu.name).xmat).max() < TOLERANCE
    for foot in description.feet:
        for cell, reference_site in zip(foot.load_cells, LOAD_CELL_SITES[foot.side], strict=True):
            difference = data_ours.site(cell.name).xpos - data_reference.site(reference_site).xpos
            assert np.abs(difference).max() < TOLERANCE, cell.name
        ours_box = data_ours.geom(f"{foot.side}_sole_box")
        reference_box = data_reference.geom(f"{foot.side}_sole")
        assert np.abs(ours_box.xpos - reference_box.xpos).max() < TOLERANCE
        assert np.abs(ours_box.xmat - reference_box.xmat).max() < TOLERANCE
        assert (
            np.abs(ours.geom(f"{foot.side}_sole_box").size - reference.geom(f"{foot.side}_sole").size).max()
            < TOLERANCE
        )
