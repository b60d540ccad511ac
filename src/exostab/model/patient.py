"""Patient-parametric model: the empty exoskeleton plus a manikin built from anthropometric tables.

The reference "loaded" model lumps one particular 145 lb manikin into the exoskeleton links. Here
the user is instead described by mass, height and sex (:class:`Patient`); the segments of
de Leva (1996) Table 4 (see :mod:`exostab.model.anthropometry`) are placed in the exoskeleton
at joint zero and lumped rigidly, as the fasteners at abdomen, thigh, shin and ankle do, into:

- ``torso`` (pelvis): head+neck, trunk and both arms;
- ``{Left,Right}SagittalHipLink`` (thigh): the thigh;
- ``{Left,Right}SagittalKneeLink`` (shank): the shank;
- ``{Left,Right}HenkeAnkleLink`` (foot): the foot.

Table 4's mass fractions are rescaled to sum to exactly 1 (the female ones sum to 0.9999), so the
manikin's mass is the patient's. Each link's combined mass, COM and inertia tensor about the
combined COM follow from the parallel axis theorem; the tensor is then eigen-decomposed into
``inertia_diag`` + ``inertia_quat``.

Placement (everything at joint zero, pelvis frame: x forward, y left, z up):

- Human hip joint centres lie on the exo sagittal-hip axis, at the lateral (y) position of the
  exo ankle, so that the human leg is straight at zero pose (the exo shank bends inward so the
  exo ankle lies under the human ankle). The human knee lies on the exo knee axis and the human
  ankle on the exo ankle axis at that same y.
- The exo is fitted to its user, so segment COMs are placed with the exo segment lengths: the
  thigh COM at de Leva's fraction of the hip-to-knee distance, the shank COM at its fraction of
  the knee-to-ankle distance. The stature-scaled de Leva lengths give the radii of gyration.
- The foot's heel is at the rear edge of the exo sole and its length is the sole length; its COM
  is at de Leva's fraction of that length from the heel, on the sole's centre line, and
  :data:`FOOT_COM_HEIGHT_FRACTION` × stature above the sole's top face. Its longitudinal axis
  is the foot link's x axis.
- The trunk (C7 to mid-hip) stands upright on the mid-point of the two human hip centres, with
  the head+neck (vertex to C7) on top of it. The arms hang straight down at the sides from
  shoulder joint centres :data:`SHOULDER_HALF_WIDTH_FRACTION` × stature either side of the
  trunk axis, at de Leva's mid-shoulder height above the mid-hip point (stature-scaled).
- Local inertia axes of a segment: longitudinal = segment axis; sagittal = about the pelvis /
  link y axis (made orthogonal to the segment axis); transverse = the remaining axis (x for the
  upright segments, z for the foot).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from exostab.errors import ConfigError, ModelError
from exostab.model.anthropometry import (
    MID_SHOULDER_TO_MID_HIP_LENGTH,
    SEXES,
    SegmentProperties,
    scaled_length,
    segment_properties,
    total_mass_fraction,
)
from exostab.model.description import ExoDescription, Inertial, load_description
from exostab.model.side import SIDES

MASS_RANGE = (30.0, 150.0)
"""Accepted patient mass in [kg]."""
HEIGHT_RANGE = (1.2, 2.2)
"""Accepted patient height in [m] (ATALANTE itself is sold for about 1.50-1.90 m)."""

SHOULDER_HALF_WIDTH_FRACTION = 0.1
"""Lateral distance of each shoulder joint centre from the trunk axis / stature [-]. An
assumption: 0.35 m between the joint centres for a 1.75 m adult, a few cm inside the typical
biacromial breadth of about 0.4 m."""

FOOT_COM_HEIGHT_FRACTION = 0.0195
"""Height of the foot COM above the plantar surface / stature [-]. An assumption: half the
lateral-malleolus height of 0.039 × stature (Drillis-Contini segment-length ratios)."""


_Y_AXIS = np.array([0.0, 1.0, 0.0])
_Z_AXIS = np.array([0.0, 0.0, 1.0])


def _check_range(field: str, value: object, bounds: tuple[float, float], unit: str) -> None:
    low, high = bounds
    if (
        isinstance(value, bool)
        or not isinstance(value, int | float)
        or not math.isfinite(value)
        or not low <= value <= high
    ):
        raise ConfigError(f"{field}: expected {low:g}-{high:g} {unit}, got {value!r}")


@dataclass(frozen=True)
class Patient:
    """The exoskeleton user: mass in [kg], height (stature) in [m], sex ('male' or 'female').

    The default is the reference experiments' manikin: 145 lb = 65.8 kg, 1.75 m, male.
    """

    mass: float = 65.8
    height: float = 1.75
    sex: str = "male"

    def __post_init__(self) -> None:
        _check_range("patient.mass", self.mass, MASS_RANGE, "kg")
        _check_range("patient.height", self.height, HEIGHT_RANGE, "m")
        if not isinstance(self.sex, str) or self.sex not in SEXES:
            raise ConfigError(f"patient.sex: expected 'male' or 'female', got {self.sex!r}")


# --------------------------------------------------------------------------- mass-property algebra


def _rotation_to_quat(rotation: np.ndarray) -> tuple[float, float, float, float]:
    """(w, x, y, z) quaternion of a proper rotation matrix (Shepperd's method, w >= 0)."""
    r = rotation
    trace = float(np.trace(r))
    if trace > 0:
        s = 2.0 * math.sqrt(trace + 1.0)
        quat = (0.25 * s, (r[2, 1] - r[1, 2]) / s, (r[0, 2] - r[2, 0]) / s, (r[1, 0] - r[0, 1]) / s)
    elif r[0, 0] > r[1, 1] and r[0, 0] > r[2, 2]:
        s = 2.0 * math.sqrt(1.0 + r[0, 0] - r[1, 1] - r[2, 2])
        quat = ((r[2, 1] - r[1, 2]) / s, 0.25 * s, (r[0, 1] + r[1, 0]) / s, (r[0, 2] + r[2, 0]) / s)
    elif r[1, 1] > r[2, 2]:
        s = 2.0 * math.sqrt(1.0 + r[1, 1] - r[0, 0] - r[2, 2])
        quat = ((r[0, 2] - r[2, 0]) / s, (r[0, 1] + r[1, 0]) / s, 0.25 * s, (r[1, 2] + r[2, 1]) / s)
    else:
        s = 2.0 * math.sqrt(1.0 + r[2, 2] - r[0, 0] - r[1, 1])
        quat = ((r[1, 0] - r[0, 1]) / s, (r[0, 2] + r[2, 0]) / s, (r[1, 2] + r[2, 1]) / s, 0.25 * s)
    array = np.asarray(quat, dtype=float)
    array /= np.linalg.norm(array)
    if array[0] < 0:
        array = -array
    return (float(array[0]), float(array[1]), float(array[2]), float(array[3]))


def inertial_from_tensor(mass: float, position_com: np.ndarray, inertia_about_com: np.ndarray) -> Inertial:
    """An :class:`Inertial` from mass [kg], COM [m] and the 3×3 tensor about the COM [kg·m²],
    all in the same body frame; the tensor is eigen-decomposed into principal moments and axes."""
    symmetric = 0.5 * (inertia_about_com + inertia_about_com.T)
    moments, axes = np.linalg.eigh(symmetric)
    # eigh may return a reflection; a quaternion can only encode a proper rotation.
    if np.linalg.det(axes) < 0:
        axes[:, 0] = -axes[:, 0]
    moments = np.clip(moments, 0.0, None)
    return Inertial(
        mass=float(mass),
        com=(float(position_com[0]), float(position_com[1]), float(position_com[2])),
        inertia_diag=(float(moments[0]), float(moments[1]), float(moments[2])),
        inertia_quat=_rotation_to_quat(axes),
    )


def combine_inertials(parts: Sequence[Inertial]) -> Inertial:
    """The rigid union of ``parts`` (all expressed in the same body frame).

    Combined mass in [kg] is the sum, the COM in [m] the mass-weighted mean, and the tensor about
    the combined COM in [kg·m²] the sum of each part's tensor moved there (parallel axis theorem).
    """
    if not parts:
        raise ModelError("combine_inertials: expected at least one part")
    mass = sum(part.mass for part in parts)
    position_com = sum(part.mass * np.asarray(part.com, dtype=float) for part in parts) / mass
    inertia_about_com = np.zeros((3, 3))
    for part in parts:
        offset = np.asarray(part.com, dtype=float) - position_com
        inertia_about_com += part.inertia_matrix + part.mass * (
            float(offset @ offset) * np.eye(3) - np.outer(offset, offset)
        )
    return inertial_from_tensor(mass, position_com, inertia_about_com)


def _segment_inertial(
    properties: SegmentProperties,
    position_com_in_link: np.ndarray,
    axis_longitudinal_in_link: np.ndarray,
    axis_sagittal_hint_in_link: np.ndarray,
) -> Inertial:
    """A segment's mass properties in a link frame, from its principal moments and its axes."""
    axis_longitudinal = axis_longitudinal_in_link / np.linalg.norm(axis_longitudinal_in_link)
    # The segment axis need not be exactly perpendicular to the flexion axis; keep the frame orthonormal.
    axis_sagittal = (
        axis_sagittal_hint_in_link - (axis_sagittal_hint_in_link @ axis_longitudinal) * axis_longitudinal
    )
    axis_sagittal /= np.linalg.norm(axis_sagittal)
    axis_transverse = np.cross(axis_sagittal, axis_longitudinal)
    moment_sagittal, moment_transverse, moment_longitudinal = properties.inertia_about_com_principal
    inertia_in_link = (
        moment_sagittal * np.outer(axis_sagittal, axis_sagittal)
        + moment_transverse * np.outer(axis_transverse, axis_transverse)
        + moment_longitudinal * np.outer(axis_longitudinal, axis_longitudinal)
    )
    return inertial_from_tensor(properties.mass, position_com_in_link, inertia_in_link)


# --------------------------------------------------------------------------- placement


def _point_on_joint_axis_in_torso(
    base: ExoDescription, body_name: str, lateral_in_torso: float
) -> np.ndarray:
    """The point of ``body_name``'s joint axis whose pelvis-frame y is ``lateral_in_torso`` [m],
    in the pelvis frame at joint zero."""
    transform_body_to_torso = base.transform_body_to_root_at_zero(body_name)
    joint = base.body(body_name).joint
    if joint is None:
        raise ModelError(f"model {base.name!r}: body {body_name!r} has no joint")
    axis_in_torso = transform_body_to_torso[:3, :3] @ np.asarray(joint.axis)
    if abs(axis_in_torso[1]) < 0.9:
        raise ModelError(
            f"model {base.name!r}: joint of {body_name!r} is not medio-lateral at zero pose; "
            "cannot place the human joint on it"
        )
    position_origin_in_torso = transform_body_to_torso[:3, 3]
    distance_along_axis = (lateral_in_torso - position_origin_in_torso[1]) / axis_in_torso[1]
    return position_origin_in_torso + distance_along_axis * axis_in_torso


def _to_link(base: ExoDescription, link: str, position_in_torso: np.ndarray) -> np.ndarray:
    transform_link_to_torso = base.transform_body_to_root_at_zero(link)
    rotation = transform_link_to_torso[:3, :3]
    return rotation.T @ (position_in_torso - transform_link_to_torso[:3, 3])


def _direction_to_link(base: ExoDescription, link: str, direction_in_torso: np.ndarray) -> np.ndarray:
    return base.transform_body_to_root_at_zero(link)[:3, :3].T @ direction_in_torso


def _limb_segment_in_link(
    base: ExoDescription,
    link: str,
    properties: SegmentProperties,
    position_proximal_in_torso: np.ndarray,
    position_distal_in_torso: np.ndarray,
) -> Inertial:
    """A leg segment running from a proximal to a distal joint point, COM at its fraction of the
    exo distance between them, expressed in ``link``'s frame."""
    position_com_in_torso = position_proximal_in_torso + properties.com_fraction * (
        position_distal_in_torso - position_proximal_in_torso
    )
    return _segment_inertial(
        properties,
        _to_link(base, link, position_com_in_torso),
        _direction_to_link(base, link, position_distal_in_torso - position_proximal_in_torso),
        _direction_to_link(base, link, _Y_AXIS),
    )


def _foot_segment(base: ExoDescription, link: str, properties: SegmentProperties, stature: float) -> Inertial:
    feet = [foot for foot in base.feet if foot.body == link]
    if not feet:
        raise ModelError(f"model {base.name!r}: no foot on body {link!r}")
    foot = feet[0]
    position_sole_centre_in_foot = np.asarray(foot.sole_pos, dtype=float)
    half_extent_in_foot = foot.sole_half_extent_in_foot
    sole_length = 2.0 * half_extent_in_foot[0]
    heel_x = position_sole_centre_in_foot[0] - half_extent_in_foot[0]
    sole_top_z = position_sole_centre_in_foot[2] + half_extent_in_foot[2]
    position_com_in_foot = np.array(
        [
            heel_x + properties.com_fraction * sole_length,
            position_sole_centre_in_foot[1],
            sole_top_z + FOOT_COM_HEIGHT_FRACTION * stature,
        ]
    )
    return _segment_inertial(properties, position_com_in_foot, np.array([1.0, 0.0, 0.0]), _Y_AXIS)


def _upright_segment(properties: SegmentProperties, position_com_in_torso: np.ndarray) -> Inertial:
    return _segment_inertial(properties, position_com_in_torso, _Z_AXIS, _Y_AXIS)


def manikin_parts_by_link(
    patient: Patient, base: ExoDescription | None = None
) -> dict[str, tuple[Inertial, ...]]:
    """The manikin's segments, each as an :class:`Inertial` in the frame of the link it is lumped
    into (mass [kg], COM [m], principal inertia [kg·m²]); see the module docstring for placement.

    ``base`` defaults to the ``atalante_empty`` description.
    """
    base = load_description("atalante_empty") if base is None else base
    stature, sex = patient.height, patient.sex
    # Table 4's rounded fractions sum to 0.9999 for women; rescale so the parts add up to the patient.
    mass = patient.mass / total_mass_fraction(sex)

    def props(segment: str) -> SegmentProperties:
        return segment_properties(segment, mass, stature, sex)

    parts: dict[str, tuple[Inertial, ...]] = {}
    positions_hip_in_torso = []
    for side in (s.prefix for s in SIDES):
        thigh, shank, ankle, foot = (
            f"{side}SagittalHipLink",
            f"{side}SagittalKneeLink",
            f"{side}SagittalAnkleLink",
            f"{side}HenkeAnkleLink",
        )
        leg_lateral_in_torso = float(base.transform_body_to_root_at_zero(ankle)[1, 3])
        position_hip_in_torso = _point_on_joint_axis_in_torso(base, thigh, leg_lateral_in_torso)
        position_knee_in_torso = _point_on_joint_axis_in_torso(base, shank, leg_lateral_in_torso)
        position_ankle_in_torso = _point_on_joint_axis_in_torso(base, ankle, leg_lateral_in_torso)
        positions_hip_in_torso.append(position_hip_in_torso)
        parts[thigh] = (
            _limb_segment_in_link(base, thigh, props("thigh"), position_hip_in_torso, position_knee_in_torso),
        )
        parts[shank] = (
            _limb_segment_in_link(
                base, shank, props("shank"), position_knee_in_torso, position_ankle_in_torso
            ),
        )
        parts[foot] = (_foot_segment(base, foot, props("foot"), stature),)

    position_mid_hip_in_torso = np.mean(positions_hip_in_torso, axis=0)
    trunk, head_neck = props("trunk"), props("head_neck")
    # de Leva's COM fractions run from the upper endpoint (C7, vertex) downwards.
    position_trunk_com_in_torso = (
        position_mid_hip_in_torso + (1.0 - trunk.com_fraction) * trunk.length * _Z_AXIS
    )
    position_head_com_in_torso = (
        position_mid_hip_in_torso
        + (trunk.length + (1.0 - head_neck.com_fraction) * head_neck.length) * _Z_AXIS
    )
    torso_parts = [
        _upright_segment(trunk, position_trunk_com_in_torso),
        _upright_segment(head_neck, position_head_com_in_torso),
    ]
    shoulder_height = scaled_length(MID_SHOULDER_TO_MID_HIP_LENGTH[sex], stature, sex)
    for lateral_sign in (1.0, -1.0):
        position_joint_in_torso = (
            position_mid_hip_in_torso
            + shoulder_height * _Z_AXIS
            + lateral_sign * SHOULDER_HALF_WIDTH_FRACTION * stature * _Y_AXIS
        )
        for segment in ("upper_arm", "forearm", "hand"):
            properties = props(segment)
            torso_parts.append(
                _upright_segment(
                    properties,
                    position_joint_in_torso - properties.com_fraction * properties.length * _Z_AXIS,
                )
            )
            position_joint_in_torso = position_joint_in_torso - properties.length * _Z_AXIS
    parts[base.root.name] = tuple(torso_parts)
    return parts


def manikin_mass_by_link(patient: Patient, base: ExoDescription | None = None) -> dict[str, float]:
    """Manikin mass in [kg] added to each link (links that get nothing are absent)."""
    return {
        link: float(sum(part.mass for part in parts))
        for link, parts in manikin_parts_by_link(patient, base).items()
    }


def patient_description(patient: Patient, base: ExoDescription | None = None) -> ExoDescription:
    """``base`` (default: ``atalante_empty``) with ``patient``'s segments lumped into its links.

    Kinematics, joints, IMUs and feet are unchanged; the mass properties of the pelvis, thighs,
    shanks and feet become the rigid union of the exo link and the human segments (SI units,
    see the module docstring for the placement). The result is named
    ``atalante_patient_<mass>kg_<height>m``.
    """
    base = load_description("atalante_empty") if base is None else base
    inertials = {
        link: combine_inertials((base.body(link).inertial, *parts))
        for link, parts in manikin_parts_by_link(patient, base).items()
    }
    return base.replace_inertials(
        inertials,
        name=f"atalante_patient_{patient.mass:g}kg_{patient.height:g}m",
        title=(
            f"ATALANTE + parametric {patient.sex} patient, {patient.mass:g} kg, {patient.height:g} m "
            f"(de Leva 1996 segments lumped into pelvis, thighs, shanks and feet of {base.name})"
        ),
    )
