"""FROST Bezier YAML import/export: layout, conversions, round trips, rejection of bad files."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest
import yaml

from exostab.errors import ConfigError
from exostab.gait.bezier import bezier, bezier_derivative
from exostab.gait.dynamics import qpos_from_coordinates, qvel_from_coordinates
from exostab.gait.frost import (
    EXOSTAB_RPY,
    FROST_XYZ,
    KEYS,
    LAB_FLOOR_TOP_Z,
    base_height_offset,
    exostab_base_to_frost,
    frost_angle_rate_matrix,
    frost_angles_from_rotation,
    frost_base_to_exostab,
    frost_document,
    frost_yaml_string,
    lab_sole_centre_height,
    load_frost_yaml,
    rotation_from_frost_angles,
    rpy_rates_from_body_rates,
    save_frost_yaml,
)
from exostab.gait.gait_file import load_gait, save_gait
from exostab.gait.library import default_gait_path
from exostab.model.description import quat_to_matrix
from exostab.model.rotations import (
    body_rate_matrix,
    quat_wxyz_from_rpy,
    rotation_angle,
    rotation_from_rpy,
    rpy_from_quat_wxyz,
)

# A mid-stance-like posture (model joint order): sagittal hips flexed, knees bent, ankles flat.
POSTURE = np.array([0.02, 0.0, -0.25, 0.45, -0.2, -0.02, -0.02, 0.0, -0.15, 0.3, -0.15, 0.02])


def synthetic_document(seed: int = 0, degree: int = 7) -> dict:
    """Random but plausible FROST content: joints and base near a walking posture."""
    rng = np.random.default_rng(seed)
    k = degree + 1
    joints = POSTURE[:, None] + rng.uniform(-0.08, 0.08, (12, k))
    base = np.array([0.0, 0.0, 0.9, 0.0, 0.0, 0.0])[:, None] + rng.uniform(-0.03, 0.03, (6, k))
    base[0] += np.linspace(-0.1, 0.1, k)  # the pelvis moves forward over the step
    quat = rng.normal(size=4) * np.array([1.0, 0.05, 0.05, 0.05]) + np.array([3.0, 0.0, 0.0, 0.0])
    quat /= np.linalg.norm(quat)
    return {
        "coeff_jt": joints.ravel(order="F").tolist(),
        "coeff_b": base.ravel(order="F").tolist(),
        "step_dur": float(rng.uniform(0.5, 1.2)),
        "ffPos": [*rng.uniform(-0.05, 0.05, 2).tolist(), 0.9, *quat.tolist()],
        "ffVel": rng.normal(scale=0.3, size=6).tolist(),
        "startingPos": joints[:, 0].tolist(),
        "startingVel": rng.normal(scale=0.5, size=12).tolist(),
    }


def write(path: Path, document: dict) -> Path:
    path.write_text(yaml.safe_dump(document))
    return path


def assert_same_gait(first, second, tolerance: float = 1e-12) -> None:
    for a, b in zip(first.domains, second.domains, strict=True):
        np.testing.assert_allclose(a.joint_coefficients, b.joint_coefficients, rtol=0, atol=tolerance)
        np.testing.assert_allclose(a.base_coefficients, b.base_coefficients, rtol=0, atol=tolerance)
        assert abs(a.step_duration - b.step_duration) <= tolerance
        assert (a.name, a.stance) == (b.name, b.stance)
    np.testing.assert_allclose(first.initial_x, second.initial_x, rtol=0, atol=tolerance)
    np.testing.assert_allclose(first.initial_xd, second.initial_xd, rtol=0, atol=tolerance)
    assert abs(first.step_length - second.step_length) <= tolerance
    assert abs(first.step_width - second.step_width) <= tolerance


def test_load_builds_a_symmetric_right_stance_gait(tmp_path, description):
    document = synthetic_document(1)
    path = write(tmp_path / "gait.yaml", document)
    gait = load_frost_yaml(path, description)
    assert gait.hybrid_form == "symmetric_one_domain"
    assert [(d.name, d.stance) for d in gait.domains] == [("right_stance", "right")]
    assert gait.domains[0].degree == 7
    assert gait.joint_names == description.joint_names
    assert (gait.model_name, gait.model_hash) == (description.name, description.content_hash())
    assert {key: gait.provenance[key] for key in ("imported_from", "format")} == {
        "imported_from": str(path),
        "format": "FROST Bezier YAML (AMBER lab)",
    }
    assert 0 < gait.provenance["base_angle_fit_residual"] < 1e-3
    assert gait.provenance["model_hash"] == gait.model_hash and gait.provenance["config_hash"] is None
    assert 0 < gait.provenance["base_angle_rate_fit_residual"] < 1e-2
    # The initial state in exostab coordinates maps back to the file's MuJoCo state, 5 mm
    # higher (exostab's floor is 5 mm above the lab's).
    np.testing.assert_allclose(
        qpos_from_coordinates(gait.initial_x)[:3],
        np.add(document["ffPos"][:3], [0.0, 0.0, 0.005]),
        atol=1e-15,
    )
    np.testing.assert_allclose(
        quat_to_matrix(qpos_from_coordinates(gait.initial_x)[3:7]),
        quat_to_matrix(document["ffPos"][3:]),
        atol=1e-12,
    )
    np.testing.assert_allclose(
        qvel_from_coordinates(gait.initial_x, gait.initial_xd)[:6], document["ffVel"], atol=1e-12
    )
    np.testing.assert_array_equal(gait.initial_x[6:], document["startingPos"])
    np.testing.assert_array_equal(gait.initial_xd[6:], document["startingVel"])
    assert 0.1 < gait.step_width < 0.4


def default_gait(description):
    return load_gait(default_gait_path(), description.joint_names)


def test_export_import_export_round_trip(tmp_path, description):
    """The shipped gait → FROST → exostab → FROST: every number of the file comes back (the
    export is the exact inverse of the import, see exostab_base_to_frost)."""
    gait = default_gait(description)
    first = save_frost_yaml(gait, tmp_path / "first.yaml", description)
    imported = load_frost_yaml(first, description)
    exported, again = yaml.safe_load(first.read_text()), frost_document(imported, description)
    for key in KEYS:
        np.testing.assert_allclose(again[key], exported[key], rtol=0, atol=1e-12, err_msg=key)
    # The import also gives back the original gait (base rows, initial state) ...
    np.testing.assert_allclose(
        imported.domains[0].base_coefficients, gait.domains[0].base_coefficients, rtol=0, atol=1e-12
    )
    np.testing.assert_allclose(imported.initial_x, gait.initial_x, rtol=0, atol=1e-12)
    np.testing.assert_allclose(imported.initial_xd, gait.initial_xd, rtol=0, atol=1e-12)
    # ... although the file's angle rows are not the gait's: the conventions differ by ~1.3°.
    frost_angles = np.reshape(exported["coeff_b"], (6, -1), order="F")[3:]
    assert np.max(np.abs(frost_angles - gait.domains[0].base_coefficients[3:])) > 0.01


# Two exports per seed (each refits the base angles, ~0.5 s): slow. The default run keeps the
# round trip of the shipped gait above.
@pytest.mark.slow
@pytest.mark.parametrize("seed", range(3))
def test_load_save_load_round_trip(tmp_path, description, seed):
    first = load_frost_yaml(write(tmp_path / "in.yaml", synthetic_document(seed)), description)
    saved = save_frost_yaml(first, tmp_path / "out" / "gait.yaml")
    second = load_frost_yaml(saved, description)
    assert_same_gait(first, second)
    # Text may differ in the last digit of the quaternion (rpy ↔ quaternion round-off). The saved
    # file is frost_yaml_string(first) (save_frost_yaml writes exactly that text).
    exported, again = yaml.safe_load(saved.read_text()), yaml.safe_load(frost_yaml_string(second))
    for key in KEYS:
        np.testing.assert_allclose(again[key], exported[key], rtol=0, atol=1e-12)
    assert sorted(p.name for p in saved.parent.iterdir()) == ["gait.yaml"]  # no leftover temp file


@pytest.mark.parametrize("degree", [2, pytest.param(5, marks=pytest.mark.slow)])
def test_other_bezier_degrees_are_accepted(tmp_path, description, degree):
    path = write(tmp_path / "g.yaml", synthetic_document(4, degree=degree))
    gait = load_frost_yaml(path, description)
    assert gait.domains[0].joint_coefficients.shape == (12, degree + 1)
    assert gait.domains[0].base_coefficients.shape == (6, degree + 1)
    exported = yaml.safe_load(frost_yaml_string(gait))
    np.testing.assert_allclose(
        exported["coeff_b"], yaml.safe_load(path.read_text())["coeff_b"], rtol=0, atol=1e-12
    )


def test_coefficients_are_read_in_fortran_order(tmp_path, description):
    rows, cols = np.meshgrid(np.arange(12), np.arange(8), indexing="ij")
    # Small angles (1e-4 rad per unit of 100·row + col) keep the posture plausible for the
    # step estimate while every entry stays distinct.
    known = 1e-4 * (100.0 * rows + cols)
    base_known = np.array([0.0, 0.0, 0.9, 0.0, 0.0, 0.0])[:, None] + 1e-3 * (
        10.0 * np.arange(6)[:, None] + np.arange(8)[None, :]
    )
    document = synthetic_document(0)
    document["coeff_jt"] = known.ravel(order="F").tolist()
    document["coeff_b"] = base_known.ravel(order="F").tolist()
    assert not np.allclose(np.reshape(document["coeff_jt"], (12, 8)), known)  # C order would differ
    gait = load_frost_yaml(write(tmp_path / "g.yaml", document), description)
    for i in range(12):
        for k in range(8):
            assert gait.domains[0].joint_coefficients[i, k] == pytest.approx(1e-4 * (100 * i + k), abs=1e-15)
    base = gait.domains[0].base_coefficients
    # x and y are copied; z is shifted by the floor offset; the angle rows are refitted in
    # exostab's convention, which moves these small (≤ 0.06 rad) angles by products of two of
    # them (≤ 0.003 rad).
    np.testing.assert_allclose(base[:2], base_known[:2], rtol=0, atol=1e-15)
    np.testing.assert_allclose(base[2], base_known[2] + 0.005, rtol=0, atol=1e-15)
    np.testing.assert_allclose(base[3:], base_known[3:], rtol=0, atol=0.003)
    # And the export writes the same flat order back (the angle rows through the inverse refit).
    exported = yaml.safe_load(frost_yaml_string(gait))
    np.testing.assert_array_equal(exported["coeff_jt"], document["coeff_jt"])
    np.testing.assert_allclose(exported["coeff_b"], document["coeff_b"], rtol=0, atol=1e-12)


def test_step_estimate_from_kinematics_at_tau_one(tmp_path, description):
    document = synthetic_document(0)
    end = np.zeros(12)
    # τ = 1 (last column): left thigh forward (negative sagittal hip = flexion), right behind.
    left_hip, right_hip = (
        description.joint_names.index("LeftSagittalHipJoint"),
        description.joint_names.index("RightSagittalHipJoint"),
    )
    end[left_hip], end[right_hip] = -0.25, 0.25
    joints = np.reshape(document["coeff_jt"], (12, 8), order="F")
    joints[:, -1] = end
    base = np.reshape(document["coeff_b"], (6, 8), order="F")
    base[:, -1] = [0.3, 0.1, 0.9, 0.0, 0.0, 0.0]  # the estimate must not depend on base translation
    document["coeff_jt"], document["coeff_b"] = (
        joints.ravel(order="F").tolist(),
        base.ravel(order="F").tolist(),
    )
    gait = load_frost_yaml(write(tmp_path / "g.yaml", document), description)

    # Independent check: sole separation at joint zero from the description's frame tree.
    def sole_in_root(side: str) -> np.ndarray:
        foot = description.foot(side)
        pose = description.transform_body_to_root_at_zero(foot.body)
        return pose[:3, :3] @ foot.position_sole_in_foot + pose[:3, 3]

    zero_width = (sole_in_root("left") - sole_in_root("right"))[1]
    assert gait.step_length > 0.2  # left foot ahead: both legs ~0.9 m long, 0.25 rad each
    assert gait.step_width == pytest.approx(zero_width, abs=0.02)


def test_quaternion_rpy_quaternion_round_trip():
    rng = np.random.default_rng(7)
    for quat in rng.normal(size=(200, 4)):
        quat /= np.linalg.norm(quat)
        back = quat_wxyz_from_rpy(rpy_from_quat_wxyz(quat))
        # q and −q are the same rotation.
        assert min(np.abs(back - quat).max(), np.abs(back + quat).max()) < 1e-10
    for rpy in np.column_stack([rng.uniform(-3, 3, 50), rng.uniform(-1.5, 1.5, 50), rng.uniform(-3, 3, 50)]):
        np.testing.assert_allclose(rpy_from_quat_wxyz(quat_wxyz_from_rpy(rpy)), rpy, rtol=0, atol=1e-10)


def test_rpy_matches_the_rotation_convention():
    roll, pitch, yaw = 0.3, -0.2, 1.1
    rx = np.array([[1, 0, 0], [0, np.cos(roll), -np.sin(roll)], [0, np.sin(roll), np.cos(roll)]])
    ry = np.array([[np.cos(pitch), 0, np.sin(pitch)], [0, 1, 0], [-np.sin(pitch), 0, np.cos(pitch)]])
    rz = np.array([[np.cos(yaw), -np.sin(yaw), 0], [np.sin(yaw), np.cos(yaw), 0], [0, 0, 1]])
    np.testing.assert_allclose(
        quat_to_matrix(quat_wxyz_from_rpy([roll, pitch, yaw])), rz @ ry @ rx, atol=1e-14
    )


def elementary_rotations(angles):
    roll, pitch, yaw = angles
    rx = np.array([[1, 0, 0], [0, np.cos(roll), -np.sin(roll)], [0, np.sin(roll), np.cos(roll)]])
    ry = np.array([[np.cos(pitch), 0, np.sin(pitch)], [0, 1, 0], [-np.sin(pitch), 0, np.cos(pitch)]])
    rz = np.array([[np.cos(yaw), -np.sin(yaw), 0], [np.sin(yaw), np.cos(yaw), 0], [0, 0, 1]])
    return rx, ry, rz


def test_frost_angles_are_intrinsic_xyz():
    rng = np.random.default_rng(11)
    for angles in np.column_stack(
        [rng.uniform(-3, 3, 50), rng.uniform(-1.5, 1.5, 50), rng.uniform(-3, 3, 50)]
    ):
        rx, ry, rz = elementary_rotations(angles)
        np.testing.assert_allclose(rotation_from_frost_angles(angles), rx @ ry @ rz, rtol=0, atol=1e-14)
        np.testing.assert_allclose(frost_angles_from_rotation(rx @ ry @ rz), angles, rtol=0, atol=1e-10)


@pytest.mark.parametrize("convention", [FROST_XYZ, EXOSTAB_RPY], ids=lambda c: c.name.split(",")[0])
def test_angle_rate_matrices_match_finite_differences(convention):
    """ω_base = E(angles) · d(angles)/dt, with ω_base from Rᵀ dR/dt by central differences."""
    rng = np.random.default_rng(5)
    step = 1e-6
    for _ in range(20):
        angles, rates = rng.uniform(-1.2, 1.2, 3), rng.normal(size=3)
        rotation = convention.rotation(angles)
        derivative = (
            convention.rotation(angles + step * rates) - convention.rotation(angles - step * rates)
        ) / (2 * step)
        skew = rotation.T @ derivative
        omega = np.array([skew[2, 1], skew[0, 2], skew[1, 0]])
        np.testing.assert_allclose(convention.rate_matrix(angles) @ rates, omega, rtol=0, atol=1e-8)
    assert FROST_XYZ.rate_matrix is frost_angle_rate_matrix and EXOSTAB_RPY.rate_matrix is body_rate_matrix


def rotations_and_rates(angle_rows, convention, tau):
    """Rotation matrices and base-frame angular velocities [rad per unit phase] of angle rows."""
    rotations = [convention.rotation(bezier(angle_rows, t)) for t in tau]
    omegas = [convention.rate_matrix(bezier(angle_rows, t)) @ bezier_derivative(angle_rows, t) for t in tau]
    return rotations, np.array(omegas)


@pytest.mark.parametrize("seed", range(3))
def test_refit_keeps_the_rotations_and_rates(description, seed):
    """The imported rows describe the file's rotations, to the reported residual, with the
    ends (values and angular velocity) exact; the old reading (X-Y-Z angles taken as Z-Y-X)
    is far off."""
    frost_base = np.reshape(synthetic_document(seed)["coeff_b"], (6, 8), order="F")
    # Smooth pelvis-like angle rows (roll ±0.25 rad, like the default gait's, pitch, yaw ±0.1
    # rad): the conventions then differ by ~1°.
    phase = (
        2 * np.pi * np.linspace(0.0, 1.0, 8) + np.random.default_rng(seed).uniform(0, 2 * np.pi, 3)[:, None]
    )
    frost_base[3:] = np.array([[0.25], [0.1], [0.1]]) * np.sin(phase) + np.array([[0.0], [0.03], [0.0]])
    fit = frost_base_to_exostab(frost_base, description)
    tau = np.linspace(0.0, 1.0, 301)
    frost_rotations, frost_omega = rotations_and_rates(frost_base[3:], FROST_XYZ, tau)
    rotations, omega = rotations_and_rates(fit.coefficients[3:], EXOSTAB_RPY, tau)
    error = [rotation_angle(a, b) for a, b in zip(frost_rotations, rotations, strict=True)]
    # The geodesic error is bounded by the per-angle residual (√3 for three axes).
    assert max(error) <= np.sqrt(3) * fit.angle_residual * 1.05
    assert fit.angle_residual < 2e-3 and fit.rate_residual < 0.05
    for end in (0, -1):
        assert error[end] < 1e-14
        np.testing.assert_allclose(omega[end], frost_omega[end], rtol=0, atol=1e-13)
    old_rotations = [rotation_from_rpy(bezier(frost_base[3:], t)) for t in tau]
    old = [rotation_angle(a, b) for a, b in zip(frost_rotations, old_rotations, strict=True)]
    assert max(old) > 10 * max(error)


@pytest.mark.slow  # a refit of the shipped gait's base (~0.5 s); the round trip above stays fast
def test_export_is_the_inverse_of_the_import(description):
    gait = default_gait(description)
    base = gait.domains[0].base_coefficients
    exported = exostab_base_to_frost(base, description)
    imported = frost_base_to_exostab(exported.coefficients, description)
    np.testing.assert_allclose(imported.coefficients, base, rtol=0, atol=1e-13)
    # Default gait (pelvis roll up to 0.3 rad): the refit error of a degree-7 row.
    assert 1e-5 < exported.angle_residual < 1e-3
    assert imported.angle_residual < 1e-3


@pytest.mark.slow  # a refit (~0.5 s) for an edge case
def test_angle_rows_across_the_pi_branch(description):
    """Yaw crossing ±π stays continuous, and the round trips still close."""
    base = np.zeros((6, 8))
    base[2] = 0.9
    base[3] = 0.1 * np.sin(np.arange(8))
    base[4] = 0.05
    base[5] = np.linspace(2.9, 3.4, 8)
    exported = exostab_base_to_frost(base, description)
    assert np.all(np.diff(exported.coefficients[5]) > 0)  # no 2π jump
    imported = frost_base_to_exostab(exported.coefficients, description)
    np.testing.assert_allclose(imported.coefficients, base, rtol=0, atol=1e-12)


def test_height_convention(description):
    """The lab's sole-box centre on the lab's floor ↔ exostab's sole bottom on z = 0."""
    foot = description.foot("right")
    half_thickness = foot.sole_half_extent_in_foot[2]
    assert half_thickness == pytest.approx(0.0049535, abs=1e-6)
    assert lab_sole_centre_height(description) == pytest.approx(LAB_FLOOR_TOP_Z + half_thickness, abs=1e-15)
    # Both centres sit one half thickness above their floor: the offset is the floors' shift.
    assert base_height_offset(description) == pytest.approx(-LAB_FLOOR_TOP_Z, abs=1e-15)
    base = np.reshape(synthetic_document(0)["coeff_b"], (6, 8), order="F")
    imported = frost_base_to_exostab(base, description).coefficients
    np.testing.assert_allclose(imported[2], base[2] + base_height_offset(description), rtol=0, atol=1e-15)


def test_angular_velocity_round_trip():
    rng = np.random.default_rng(3)
    for _ in range(100):
        rpy = np.array([rng.uniform(-3, 3), rng.uniform(-1.4, 1.4), rng.uniform(-3, 3)])
        omega = rng.normal(size=3)
        rates = rpy_rates_from_body_rates(rpy, omega)
        x, xd = (
            np.concatenate([np.zeros(3), rpy, np.zeros(12)]),
            np.concatenate([np.zeros(3), rates, np.zeros(12)]),
        )
        np.testing.assert_allclose(qvel_from_coordinates(x, xd)[3:6], omega, rtol=0, atol=1e-12)


def test_gimbal_lock_is_rejected():
    with pytest.raises(ConfigError, match="ffPos"):
        rpy_rates_from_body_rates(np.array([0.0, np.pi / 2, 0.0]), np.ones(3))


def test_imported_gait_survives_the_exostab_json_format(tmp_path, description):
    gait = load_frost_yaml(write(tmp_path / "g.yaml", synthetic_document(5)), description)
    path = save_gait(gait, tmp_path / "gait.json")
    again = load_gait(path, description.joint_names)
    assert_same_gait(gait, again, tolerance=0.0)
    assert again.hybrid_form == "symmetric_one_domain"
    assert again.provenance == gait.provenance
    assert (again.model_name, again.model_hash) == (gait.model_name, gait.model_hash)
    assert frost_yaml_string(again) == frost_yaml_string(gait)


def _mutated(change: str) -> tuple[dict, str]:
    """A synthetic document broken in one way, and the key the error must name."""
    document = synthetic_document(2)
    key, kind = change.split(":")
    if kind == "missing":
        del document[key]
    elif kind == "short":
        document[key] = document[key][:-1]
    elif kind == "text":
        document[key][3] = "abc"
    elif kind == "bool":
        document[key][0] = True
    elif kind == "nan":
        document[key][1] = float("nan")
    elif kind == "scalar":
        document[key] = 1.0
    elif kind == "negative":
        document[key] = -0.5
    elif kind == "zero_quat":
        document[key][3:] = [0.0, 0.0, 0.0, 0.0]
    return document, key


@pytest.mark.parametrize(
    "change",
    [f"{key}:missing" for key in KEYS]
    + [f"{key}:short" for key in ("coeff_jt", "coeff_b", "ffPos", "ffVel", "startingPos", "startingVel")]
    + ["coeff_jt:text", "coeff_b:bool", "startingVel:nan", "ffVel:text", "ffPos:scalar"]
    + ["step_dur:negative", "ffPos:zero_quat"],
)
def test_bad_file_names_the_key(tmp_path, description, change):
    document, key = _mutated(change)
    with pytest.raises(ConfigError) as raised:
        load_frost_yaml(write(tmp_path / "bad.yaml", document), description)
    message = str(raised.value)
    assert message.startswith(key), message
    assert "\n" not in message


def test_wrong_length_message(tmp_path, description):
    document = synthetic_document(0)
    document["coeff_jt"] = document["coeff_jt"][:95]
    with pytest.raises(ConfigError, match=r"coeff_jt: expected 12·k numbers .*got 95"):
        load_frost_yaml(write(tmp_path / "bad.yaml", document), description)
    document = synthetic_document(0)
    document["coeff_b"] = document["coeff_b"][:42]  # a valid 6·7, but not coeff_jt's degree
    with pytest.raises(ConfigError, match=r"coeff_b: expected 6·8 = 48 numbers .*got 42"):
        load_frost_yaml(write(tmp_path / "bad.yaml", document), description)


@pytest.mark.parametrize("text", ["- 1\n- 2\n", "coeff_jt: [1, 2\n", ""])
def test_not_a_mapping_or_not_yaml(tmp_path, description, text):
    path = tmp_path / "bad.yaml"
    path.write_text(text)
    with pytest.raises(ConfigError, match="bad.yaml"):
        load_frost_yaml(path, description)


def test_python_object_tag_is_rejected(tmp_path, description):
    marker = tmp_path / "executed"
    document = synthetic_document(0)
    text = yaml.safe_dump(document) + f"payload: !!python/object/apply:os.system ['touch {marker}']\n"
    path = tmp_path / "evil.yaml"
    path.write_text(text)
    with pytest.raises(ConfigError, match="evil.yaml.*constructor") as raised:
        load_frost_yaml(path, description)
    assert "\n" not in str(raised.value)
    assert not marker.exists()


def test_missing_file(tmp_path, description):
    with pytest.raises(ConfigError, match="no such file"):
        load_frost_yaml(tmp_path / "nope.yaml", description)


def test_failed_save_writes_nothing(tmp_path, description):
    gait = load_frost_yaml(write(tmp_path / "g.yaml", synthetic_document(0)), description)
    left_first = dataclasses.replace(
        gait, domains=(dataclasses.replace(gait.domains[0], name="left_stance", stance="left"),)
    )
    target = tmp_path / "out" / "gait.yaml"
    with pytest.raises(ConfigError, match=r"domains\[0\]\.stance"):
        save_frost_yaml(left_first, target)
    assert not target.parent.exists()

    # An existing file is left untouched by a failed save.
    good = save_frost_yaml(gait, target)
    before = good.read_text()
    broken = dataclasses.replace(gait, initial_xd=np.full(18, np.nan))
    with pytest.raises(ConfigError, match="ffVel"):
        save_frost_yaml(broken, target)
    assert good.read_text() == before
    assert sorted(p.name for p in target.parent.iterdir()) == ["gait.yaml"]


def test_two_domain_gait_is_not_exported_silently_truncated(description):
    import dataclasses

    from exostab.gait.frost import frost_yaml_string
    from exostab.gait.gait_file import load_gait
    from exostab.gait.library import default_gait_path

    gait = load_gait(default_gait_path(), description.joint_names)
    with pytest.raises(ConfigError, match="hybrid.form"):
        frost_yaml_string(dataclasses.replace(gait, hybrid_form="two_domain"))
