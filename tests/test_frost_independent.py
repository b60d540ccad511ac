"""FROST conventions checked on a path independent of frost.py's conversions.

A FROST file is written here from first principles: the shipped default gait's joints, the base
pose that keeps the right (stance) sole flat on the ground (Pinocchio forward kinematics on the
project's URDF), its angles as intrinsic X-Y-Z Euler angles (``scipy``'s ``'XYZ'``) and its
height in the lab's convention (sole-box centre on a floor whose top is at z = −5 mm). The file
is imported with :func:`load_frost_yaml` and the result is checked with Pinocchio and scipy
again; the exostab gait's rows are read as documented in the gait file (``R = Rz Ry Rx``,
scipy's ``'ZYX'`` with angles in the order yaw, pitch, roll). The export is checked the same
way, and ``exostab gait check`` must pass its convention items on the imported gait.
"""

from __future__ import annotations

from math import comb

import numpy as np
import pytest
import yaml
from scipy.spatial.transform import Rotation

from exostab.gait.check import check_gait
from exostab.gait.frost import frost_yaml_string, load_frost_yaml
from exostab.gait.gait_file import load_gait
from exostab.gait.library import shipped_gait_path
from exostab.model.backends import build_pinocchio

pin = pytest.importorskip("pinocchio")

LAB_FLOOR_TOP = -0.005
"""Top of the floor in the lab's scene [m] (reference loadedExo_box.xml: boxes of half height
0.05 m centred at z = −0.055 m)."""

STANCE = "right"
SAMPLES = 201
CONVENTION_ITEMS = (
    "base_position",
    "base_orientation",
    "stance_sole_height",
    "stance_sole_tilt",
    "initial_state_qpos",
    "initial_state_qvel",
)
"""The items of ``exostab gait check`` that a wrong angle, height or ffVel convention breaks."""


# --------------------------------------------------------------------------- independent tools


def bernstein(degree: int, tau: np.ndarray) -> np.ndarray:
    """(len(tau), degree + 1) matrix of the Bernstein polynomials C(M, k) τ^k (1 − τ)^(M − k)."""
    tau, k = np.atleast_1d(tau)[:, None], np.arange(degree + 1)
    binomials = np.array([comb(degree, int(i)) for i in k], dtype=float)
    return binomials * tau**k * (1 - tau) ** (degree - k)


def evaluate(coefficients: np.ndarray, tau: np.ndarray) -> np.ndarray:
    """(len(tau), rows) values of Bezier rows (rows, degree + 1)."""
    return bernstein(coefficients.shape[1] - 1, tau) @ coefficients.T


def fit(values: np.ndarray, tau: np.ndarray, degree: int) -> np.ndarray:
    """Least-squares Bezier rows (columns of ``values``) of ``degree``."""
    return np.linalg.lstsq(bernstein(degree, tau), values, rcond=None)[0].T


def rotation_of_exostab_rpy(rpy: np.ndarray) -> Rotation:
    """The gait file's base angles (roll, pitch, yaw) with R = Rz(yaw) Ry(pitch) Rx(roll)."""
    return Rotation.from_euler("ZYX", np.atleast_2d(rpy)[:, ::-1])


class Kinematics:
    """Pinocchio forward kinematics of the project's URDF."""

    def __init__(self, description) -> None:
        self.model, self.data = build_pinocchio(description)
        self.sole = {side: self.model.getFrameId(f"{side}_sole") for side in ("left", "right")}
        self.description = description

    def transform_sole_to_world(
        self, rotation: np.ndarray, position: np.ndarray, joints: np.ndarray, side: str
    ):
        quat_xyzw = Rotation.from_matrix(rotation).as_quat()
        q = np.concatenate([position, quat_xyzw, joints])
        pin.framesForwardKinematics(self.model, self.data, q)
        placement = self.data.oMf[self.sole[side]]
        transform = np.eye(4)
        transform[:3, :3], transform[:3, 3] = placement.rotation, placement.translation
        return transform

    def base_from_sole(
        self, transform_sole_to_world: np.ndarray, joints: np.ndarray, side: str
    ) -> np.ndarray:
        """4×4 base pose that puts the ``side`` sole at ``transform_sole_to_world``."""
        transform_sole_to_base = self.transform_sole_to_world(np.eye(3), np.zeros(3), joints, side)
        return transform_sole_to_world @ np.linalg.inv(transform_sole_to_base)

    def sole_centre_height_above_sole(self, side: str = STANCE) -> float:
        """Height [m] of the sole box's centre above its bottom face (the sole frame), for a
        flat foot: from the box's pose and half sizes in the description."""
        foot = self.description.foot(side)
        w, x, y, z = foot.sole_quat
        rotation_box_to_foot = Rotation.from_quat([x, y, z, w]).as_matrix()
        return float(np.abs(rotation_box_to_foot[2]) @ np.asarray(foot.sole_half_size))


@pytest.fixture(scope="module")
def kinematics(description):
    return Kinematics(description)


@pytest.fixture(scope="module")
def default_gait(description):
    # The paper gait, not today's default: its pelvis rolls to 12.6° (the comfort default stays
    # within 5°), large enough that reading the angle rows in the wrong order is > 1° off.
    return load_gait(shipped_gait_path("paper"), description.joint_names)


@pytest.fixture(scope="module")
def default_exported(description, default_gait) -> str:
    """The shipped gait as FROST YAML text (one export, ~0.5 s: the base-angle refit)."""
    return frost_yaml_string(default_gait, description)


def flat_stance_sole(kinematics: Kinematics, gait) -> np.ndarray:
    """The stance sole's pose at τ = 0 of ``gait``'s initial state, put flat at z = 0."""
    x = gait.initial_x
    pose = kinematics.transform_sole_to_world(
        rotation_of_exostab_rpy(x[3:6]).as_matrix()[0], x[:3], x[6:], STANCE
    )
    yaw = np.arctan2(pose[1, 0], pose[0, 0])
    flat = np.eye(4)
    flat[:3, :3] = Rotation.from_euler("z", yaw).as_matrix()
    flat[:2, 3] = pose[:2, 3]
    return flat


def implied_base(kinematics: Kinematics, joint_coefficients, sole_pose, tau) -> list[np.ndarray]:
    """Base poses implied by the joints with the stance sole fixed at ``sole_pose``."""
    joints = evaluate(joint_coefficients, tau)
    return [kinematics.base_from_sole(sole_pose, q, STANCE) for q in joints]


def angular_velocity_in_base(rotations: list[np.ndarray], step: float) -> np.ndarray:
    """Central differences of a rotation sequence sampled every ``step`` [s] (middle sample)."""
    before, now, after = (Rotation.from_matrix(r) for r in rotations)
    return ((now.inv() * after).as_rotvec() - (now.inv() * before).as_rotvec()) / (2 * step)


def frost_document_from_first_principles(kinematics: Kinematics, gait) -> dict:
    """A FROST file of ``gait``'s joints and the base the flat stance sole implies, written in
    the lab's conventions without exostab's conversion code."""
    domain = gait.domains[0]
    duration, degree = domain.step_duration, domain.degree
    sole_pose = flat_stance_sole(kinematics, gait)
    tau = np.linspace(0.0, 1.0, SAMPLES)
    poses = implied_base(kinematics, domain.joint_coefficients, sole_pose, tau)
    # Heights: the stance sole's box centre is h above exostab's sole frame (at z = 0); the lab's
    # centre is h above the lab's floor.
    half_thickness = kinematics.sole_centre_height_above_sole()
    lab_minus_exostab = (LAB_FLOOR_TOP + half_thickness) - (0.0 + half_thickness)
    positions = np.array([pose[:3, 3] for pose in poses]) + [0.0, 0.0, lab_minus_exostab]
    angles = np.unwrap(Rotation.from_matrix([pose[:3, :3] for pose in poses]).as_euler("XYZ"), axis=0)
    coeff_b = np.vstack([fit(positions, tau, degree), fit(angles, tau, degree)])

    # Initial state: exact pose at τ = 0, velocities by central differences of the implied base.
    h = 1e-5
    around = implied_base(kinematics, domain.joint_coefficients, sole_pose, np.array([-h, 0.0, h]))
    rotation = around[1][:3, :3]
    x, y, z, w = Rotation.from_matrix(rotation).as_quat()
    linear_world = (around[2][:3, 3] - around[0][:3, 3]) / (2 * h * duration)
    angular_base = angular_velocity_in_base([pose[:3, :3] for pose in around], h * duration)
    joints = evaluate(domain.joint_coefficients, np.array([-h, 0.0, h]))
    return {
        "coeff_jt": domain.joint_coefficients.ravel(order="F").tolist(),
        "coeff_b": coeff_b.ravel(order="F").tolist(),
        "step_dur": float(duration),
        "ffPos": [*(around[1][:3, 3] + [0.0, 0.0, lab_minus_exostab]).tolist(), *map(float, (w, x, y, z))],
        "ffVel": [*linear_world.tolist(), *angular_base.tolist()],
        "startingPos": joints[1].tolist(),
        "startingVel": ((joints[2] - joints[0]) / (2 * h * duration)).tolist(),
    }


@pytest.fixture(scope="module")
def frost_case(kinematics, default_gait, tmp_path_factory):
    document = frost_document_from_first_principles(kinematics, default_gait)
    path = tmp_path_factory.mktemp("frost") / "first_principles.yaml"
    path.write_text(yaml.safe_dump(document))
    return document, load_frost_yaml(path, kinematics.description)


def exostab_base_poses(gait, tau) -> list[np.ndarray]:
    """Base poses of the gait's own base rows, read as the gait file documents them."""
    rows = evaluate(gait.domains[0].base_coefficients, tau)
    rotations = rotation_of_exostab_rpy(rows[:, 3:6]).as_matrix()
    poses = []
    for row, rotation in zip(rows, rotations, strict=True):
        pose = np.eye(4)
        pose[:3, :3], pose[:3, 3] = rotation, row[:3]
        poses.append(pose)
    return poses


def angle_between(first: np.ndarray, second: np.ndarray) -> float:
    return float(np.linalg.norm(Rotation.from_matrix(first.T @ second).as_rotvec()))


# --------------------------------------------------------------------------- tests


def test_the_case_exercises_both_conventions(frost_case):
    """The file's angle rows read as Z-Y-X (the old import) would be more than 1° off, and its
    heights unshifted 5 mm low: the checks below can tell the conventions apart."""
    document, _ = frost_case
    angles = evaluate(np.reshape(document["coeff_b"], (6, -1), order="F")[3:], np.linspace(0, 1, 101))
    xyz, zyx = Rotation.from_euler("XYZ", angles), rotation_of_exostab_rpy(angles)
    assert np.degrees(np.max((xyz.inv() * zyx).magnitude())) > 1.0
    # ffPos's quaternion is the X-Y-Z reading of the rows at τ = 0 (the lab's files have this).
    w, x, y, z = document["ffPos"][3:]
    assert (Rotation.from_quat([x, y, z, w]).inv() * xyz[0]).magnitude() < 1e-3


def test_imported_stance_sole_stays_on_the_ground(frost_case, kinematics):
    _, gait = frost_case
    tau = np.linspace(0.0, 1.0, SAMPLES)
    joints = evaluate(gait.domains[0].joint_coefficients, tau)
    heights, tilts = [], []
    for pose, q in zip(exostab_base_poses(gait, tau), joints, strict=True):
        sole = kinematics.transform_sole_to_world(pose[:3, :3], pose[:3, 3], q, STANCE)
        heights.append(sole[2, 3])
        tilts.append(np.arccos(np.clip(sole[2, 2], -1.0, 1.0)))
    assert np.max(np.abs(heights)) < 0.5e-3
    assert np.degrees(np.max(tilts)) < 0.1
    # The initial state (ffPos) puts the sole exactly on the ground.
    x = gait.initial_x
    sole = kinematics.transform_sole_to_world(
        rotation_of_exostab_rpy(x[3:6]).as_matrix()[0], x[:3], x[6:], STANCE
    )
    assert abs(sole[2, 3]) < 1e-9 and sole[2, 2] > 1 - 1e-12


def test_imported_base_agrees_with_the_joints(frost_case, kinematics, default_gait):
    """The imported base rows against the base that stance-leg kinematics implies, with the sole
    flat at z = 0: within 1 mm and 0.1° over the step; their rates within 0.05 rad/s."""
    _, gait = frost_case
    domain = gait.domains[0]
    sole_pose = flat_stance_sole(kinematics, gait)
    tau = np.linspace(0.0, 1.0, SAMPLES)
    implied = implied_base(kinematics, domain.joint_coefficients, sole_pose, tau)
    imported = exostab_base_poses(gait, tau)
    position_error = [np.linalg.norm(a[:3, 3] - b[:3, 3]) for a, b in zip(imported, implied, strict=True)]
    angle_error = [angle_between(a[:3, :3], b[:3, :3]) for a, b in zip(imported, implied, strict=True)]
    assert max(position_error) < 1e-3
    assert np.degrees(max(angle_error)) < 0.1

    step = tau[1] * domain.step_duration
    imported_rates = [
        angular_velocity_in_base([pose[:3, :3] for pose in imported[i - 1 : i + 2]], step)
        for i in range(1, SAMPLES - 1)
    ]
    implied_rates = [
        angular_velocity_in_base([pose[:3, :3] for pose in implied[i - 1 : i + 2]], step)
        for i in range(1, SAMPLES - 1)
    ]
    assert np.max(np.abs(np.subtract(imported_rates, implied_rates))) < 0.05


def test_imported_initial_velocity_is_the_files(frost_case):
    """ffVel (world linear, base-frame angular) ↔ the gait's rpy rates, through scipy."""
    document, gait = frost_case
    x, xd, h = gait.initial_x, gait.initial_xd, 1e-6
    rotations = [rotation_of_exostab_rpy(x[3:6] + s * h * xd[3:6]).as_matrix()[0] for s in (-1, 0, 1)]
    np.testing.assert_allclose(
        angular_velocity_in_base(rotations, h), document["ffVel"][3:], rtol=0, atol=1e-7
    )
    np.testing.assert_allclose(xd[:3], document["ffVel"][:3], rtol=0, atol=1e-15)


def test_exported_file_is_in_the_lab_conventions(kinematics, default_gait, default_exported):
    """The shipped gait exported: its rows read as X-Y-Z angles and lab heights put the stance
    sole-box centre on the lab's floor and reproduce the gait's base."""
    document = yaml.safe_load(default_exported)
    coeff_b = np.reshape(document["coeff_b"], (6, -1), order="F")
    coeff_jt = np.reshape(document["coeff_jt"], (12, -1), order="F")
    tau = np.linspace(0.0, 1.0, SAMPLES)
    rows, joints = evaluate(coeff_b, tau), evaluate(coeff_jt, tau)
    rotations = Rotation.from_euler("XYZ", rows[:, 3:]).as_matrix()
    lab_centre = LAB_FLOOR_TOP + kinematics.sole_centre_height_above_sole()
    centre_heights = []
    for row, rotation, q in zip(rows, rotations, joints, strict=True):
        sole = kinematics.transform_sole_to_world(rotation, row[:3], q, STANCE)
        centre = sole[:3, 3] + sole[:3, :3] @ [0.0, 0.0, kinematics.sole_centre_height_above_sole()]
        centre_heights.append(centre[2])
    assert np.max(np.abs(np.subtract(centre_heights, lab_centre))) < 0.5e-3
    # ffPos: exact pose at τ = 0.
    w, x, y, z = document["ffPos"][3:]
    sole = kinematics.transform_sole_to_world(
        Rotation.from_quat([x, y, z, w]).as_matrix(), np.array(document["ffPos"][:3]), coeff_jt[:, 0], STANCE
    )
    assert abs(sole[2, 3] + kinematics.sole_centre_height_above_sole() - lab_centre) < 1e-9
    # Orientation: the X-Y-Z reading of the file against the gait's own (Z-Y-X) rows.
    own = exostab_base_poses(default_gait, tau)
    error = [angle_between(rotation, pose[:3, :3]) for rotation, pose in zip(rotations, own, strict=True)]
    assert np.degrees(max(error)) < 0.1


@pytest.mark.parametrize("case", ["first_principles", "default_exported"])
def test_gait_check_passes_the_convention_items(frost_case, description, default_exported, tmp_path, case):
    if case == "first_principles":
        gait = frost_case[1]
    else:
        path = tmp_path / "default.yaml"
        path.write_text(default_exported)
        gait = load_frost_yaml(path, description)
    report = check_gait(gait, description)
    failed = [item.name for item in report.items if item.name in CONVENTION_ITEMS and not item.passed]
    assert not failed
    assert {item.name for item in report.items} >= set(CONVENTION_ITEMS)


def test_gait_check_fails_the_old_reading(frost_case, description):
    """The same file read the old way (angles copied as Z-Y-X, no height shift) is caught by the
    convention items: the check above can fail."""
    import dataclasses

    document, gait = frost_case
    coeff_b = np.reshape(document["coeff_b"], (6, -1), order="F")
    old_domain = dataclasses.replace(gait.domains[0], base_coefficients=coeff_b)
    old_x = gait.initial_x.copy()
    old_x[2] = document["ffPos"][2]
    old = check_gait(dataclasses.replace(gait, domains=(old_domain,), initial_x=old_x), description)
    new = check_gait(gait, description)
    assert not old.item("stance_sole_height").passed  # 5 mm into the floor
    # 1.3° on this gait, just above the check's 0.02 rad, ~75 times the new reading's error.
    assert old.item("base_orientation").value > 10 * new.item("base_orientation").value
