"""Patient-parametric model: de Leva table sanity, mass bookkeeping, valid inertias, MuJoCo."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from exostab.errors import ConfigError
from exostab.model.anthropometry import SEXES, segment_properties, total_mass_fraction
from exostab.model.description import Inertial, load_description, quat_to_matrix
from exostab.model.patient import (
    Patient,
    combine_inertials,
    manikin_mass_by_link,
    manikin_parts_by_link,
    patient_description,
)

DEFAULT_PATIENT_MASS = 65.8  # [kg], the 145 lb manikin


@pytest.fixture(scope="module")
def empty():
    return load_description("atalante_empty")


@pytest.fixture(scope="module")
def loaded():
    return load_description("atalante_loaded")


@pytest.fixture(scope="module")
def default_description(empty):
    return patient_description(Patient(), empty)


@pytest.mark.parametrize("sex", SEXES)
def test_mass_fractions_sum_to_one(sex):
    assert total_mass_fraction(sex) == pytest.approx(1.0, abs=2e-4)


def test_segment_properties_scale_with_stature_and_mass():
    reference = segment_properties("thigh", 73.0, 1.741, "male")
    taller = segment_properties("thigh", 146.0, 2 * 1.741, "male")
    assert reference.length == pytest.approx(0.4222)
    assert reference.mass == pytest.approx(0.1416 * 73.0)
    assert taller.length == pytest.approx(2 * reference.length)
    # I = m (r L)^2: double mass and double length give 8 times the inertia.
    assert np.allclose(
        taller.inertia_about_com_principal, 8 * np.asarray(reference.inertia_about_com_principal)
    )


@pytest.mark.parametrize("patient", [Patient(), Patient(90.0, 1.9, "male"), Patient(55.0, 1.6, "female")])
def test_total_mass_is_exo_plus_patient(empty, patient):
    description = patient_description(patient, empty)
    assert description.total_mass == pytest.approx(empty.total_mass + patient.mass, abs=1e-9)
    assert sum(manikin_mass_by_link(patient, empty).values()) == pytest.approx(patient.mass, abs=1e-9)


def test_every_inertia_is_physical(default_description):
    for body in default_description.bodies:
        tensor = body.inertial.inertia_matrix
        assert np.allclose(tensor, tensor.T, atol=1e-12), body.name
        moments = np.linalg.eigvalsh(tensor)
        assert moments.min() > 0, body.name
        for first, second, third in itertools.permutations(body.inertial.inertia_diag):
            assert first + second >= third - 1e-12, body.name
        rotation = quat_to_matrix(body.inertial.inertia_quat)
        assert np.linalg.det(rotation) == pytest.approx(1.0)


def _inertia_about_link_origin(inertial: Inertial) -> np.ndarray:
    offset = np.asarray(inertial.com)  # COM relative to the link origin, in the link frame [m]
    return inertial.inertia_matrix + inertial.mass * (offset @ offset * np.eye(3) - np.outer(offset, offset))


def test_combined_link_is_rigid_union_of_parts(empty, default_description):
    parts_by_link = manikin_parts_by_link(Patient(), empty)
    for link, parts in parts_by_link.items():
        all_parts = (empty.body(link).inertial, *parts)
        combined = default_description.body(link).inertial
        masses = np.array([part.mass for part in all_parts])
        positions_com_in_link = np.array([part.com for part in all_parts])
        assert combined.mass == pytest.approx(masses.sum(), abs=1e-12)
        assert np.allclose(combined.com, masses @ positions_com_in_link / masses.sum(), atol=1e-12), link
        # Inertia about the link origin must be the plain sum of the parts' (parallel axis theorem).
        inertia_sum_about_origin = sum(_inertia_about_link_origin(part) for part in all_parts)
        assert np.allclose(_inertia_about_link_origin(combined), inertia_sum_about_origin, atol=1e-10), link


def test_combine_inertials_keeps_a_single_part():
    single = segment_properties("shank", 70.0, 1.8)
    part = Inertial(single.mass, (0.1, -0.2, 0.3), single.inertia_about_com_principal, (0.9, 0.1, -0.3, 0.2))
    combined = combine_inertials([part])
    assert combined.mass == part.mass
    assert np.allclose(combined.com, part.com)
    assert np.allclose(combined.inertia_matrix, part.inertia_matrix, atol=1e-12)


def test_default_patient_against_loaded_reference(empty, loaded, default_description):
    reference_manikin_mass = loaded.total_mass - empty.total_mass
    assert reference_manikin_mass == pytest.approx(51.2, abs=0.05)
    added_mass = default_description.total_mass - empty.total_mass
    assert added_mass == pytest.approx(DEFAULT_PATIENT_MASS, abs=1e-9)
    assert default_description.total_mass - loaded.total_mass == pytest.approx(
        DEFAULT_PATIENT_MASS - reference_manikin_mass, abs=1e-9
    )
    # Both lump the upper body into the pelvis: the combined pelvis COMs should be close.
    position_com_ours = np.asarray(default_description.body("torso").inertial.com)
    position_com_reference = np.asarray(loaded.body("torso").inertial.com)
    assert np.linalg.norm(position_com_ours - position_com_reference) < 0.03
    # The legs get a share of the mass, the hip-actuator links none.
    by_link = manikin_mass_by_link(Patient(), empty)
    assert (
        by_link["torso"]
        > by_link["LeftSagittalHipLink"]
        > by_link["LeftSagittalKneeLink"]
        > by_link["LeftHenkeAnkleLink"]
        > 0
    )
    assert "LeftFrontalHipLink" not in by_link
    assert by_link["LeftSagittalHipLink"] == pytest.approx(by_link["RightSagittalHipLink"])


def test_description_name(default_description):
    assert default_description.name == "atalante_patient_65.8kg_1.75m"
    assert "patient" in default_description.title


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"mass": -3}, "patient.mass"),
        ({"height": 0.5}, "patient.height"),
        ({"sex": "x"}, "patient.sex"),
        ({"mass": float("nan")}, "patient.mass"),
        ({"mass": True}, "patient.mass"),
    ],
)
def test_bad_patient_raises_config_error(kwargs, field):
    with pytest.raises(ConfigError, match=field) as info:
        Patient(**kwargs)
    assert "\n" not in str(info.value)
    assert "expected" in str(info.value)


def test_bad_mass_message():
    with pytest.raises(ConfigError) as info:
        Patient(mass=-3)
    assert str(info.value) == "patient.mass: expected 30-150 kg, got -3"


def test_patient_description_compiles_in_mujoco(default_description):
    from exostab.model.mjcf import build_mujoco_model

    model = build_mujoco_model(default_description)
    assert model.body_subtreemass[1] == pytest.approx(default_description.total_mass, rel=1e-9)
