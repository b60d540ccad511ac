"""Visual-only geometry of the MuJoCo model: an exoskeleton and a user a person recognises.

Everything here is drawn, never simulated: every geom has ``contype = conaffinity = 0`` (no
contact), ``mass = 0`` (and every body has an explicit ``<inertial>``, which MuJoCo uses instead
of geoms), and sits in :data:`VISUAL_GROUP`. The geometry that is simulated (the soles, the link
capsules that detect falls, the terrain tiles) keeps its shape, placement and contact settings
and moves to :data:`COLLISION_GROUP`, hidden by default (``mujoco.viewer``: key ``3`` shows
it). ``tests/test_visuals.py`` checks that collision geometry, masses and inertias are the same
with and without this module's geometry, and that a walk is the same to the bit.

What is drawn:

- the exoskeleton: white shells along every link (body origin to child origins), dark actuator
  housings on the joint axes, a hip frame with a back unit on the pelvis, foot plates over the
  soles;
- the user (:func:`user_of`: the manikin of ``atalante_loaded``, or the patient a
  ``patient_description`` was made for; none for the empty exoskeleton or a custom model):
  trunk, head, arms and legs sized from de Leva's tables (:mod:`exostab.model.anthropometry`)
  for the user's mass and stature, placed as :func:`exostab.model.patient.manikin_parts_by_link`
  places the segments' masses (legs on the exo's joint axes at the ankle's lateral offset, the
  trunk upright over the mid-hip point, arms hanging from the shoulders); each limb is a capsule
  whose radius gives the segment's tabulated mass at the density of the body, :data:`DENSITY`;
- straps (blue) around the thighs, shanks and feet, and a hip belt;
- terrain tiles drawn as inset copies of the simulated ones (:func:`add_visual_tiles`): 1.5 mm
  smaller on each side and 0.5 mm higher, so no face is coplanar with the floor or a neighbour
  (no z-fighting), in two alternating shades.
"""

from __future__ import annotations

import math
import re
import xml.etree.ElementTree as ET

import mujoco
import numpy as np

from exostab.model.anthropometry import scaled_length, segment_properties, total_mass_fraction
from exostab.model.description import ExoDescription
from exostab.model.patient import (
    MID_SHOULDER_TO_MID_HIP_LENGTH,
    SHOULDER_HALF_WIDTH_FRACTION,
    Patient,
    _point_on_joint_axis_in_torso,
    _to_link,
)
from exostab.model.side import SIDES

VISUAL_GROUP = "0"
"""MuJoCo geom group of the visual geometry (shown by default)."""
COLLISION_GROUP = "3"
"""Geom group the simulated geometry moves to when the visuals are drawn (hidden by default)."""

DENSITY = 1000.0
"""[kg/m³] body density that turns a segment's tabulated mass and length into a capsule radius
(human tissue is 1000–1100 kg/m³; the lower end keeps the limbs inside the exo's shells)."""

SHELL_RGBA = "0.93 0.94 0.96 1"
FRAME_RGBA = "0.18 0.2 0.23 1"
STRAP_RGBA = "0.12 0.32 0.62 1"
SKIN_RGBA = "0.87 0.72 0.6 1"
SHIRT_RGBA = "0.55 0.6 0.52 1"
TROUSERS_RGBA = "0.28 0.3 0.36 1"
SHOE_RGBA = "0.15 0.15 0.17 1"
TILE_RGBAS = ("0.5 0.58 0.47 1", "0.42 0.5 0.4 1")

TILE_INSET = 0.0015
"""[m] a visual tile is this much smaller than the simulated one on each side."""
TILE_LIFT = 0.0005
"""[m] and its top this much higher (no face coplanar with the floor or a neighbour)."""

_LOADED_MODEL = "atalante_loaded"
_PATIENT_NAME = re.compile(r"^atalante_patient_(?P<mass>[0-9.]+)kg_(?P<height>[0-9.]+)m$")


def user_of(description: ExoDescription) -> Patient | None:
    """The user whose figure is drawn: the reference manikin (145 lb, 1.75 m) for
    ``atalante_loaded``, the patient of a ``patient_description`` (from its name), else None.
    A reality gap's realisation keeps the name with a suffix (``atalante_loaded-hardware-seed2``)."""
    base_name = description.name.split("-", 1)[0]
    if base_name == _LOADED_MODEL:
        return Patient()
    match = _PATIENT_NAME.match(base_name)
    if match:
        return Patient(mass=float(match["mass"]), height=float(match["height"]))
    return None


def _fmt(values: object) -> str:
    return " ".join(f"{float(v):.6g}" for v in np.ravel(values))


def _geom(parent: ET.Element, name: str, rgba: str, **attributes: str) -> ET.Element:
    return ET.SubElement(
        parent,
        "geom",
        name=f"visual_{name}",
        contype="0",
        conaffinity="0",
        group=VISUAL_GROUP,
        mass="0",
        rgba=rgba,
        **attributes,
    )


def _capsule_radius(mass: float, length: float) -> float:
    """[m] radius of a cylinder of ``length`` [m] holding ``mass`` [kg] at :data:`DENSITY`."""
    return math.sqrt(mass / (DENSITY * math.pi * max(length, 1e-3)))


def add_visual_geometry(elements: dict[str, ET.Element], description: ExoDescription) -> None:
    """Add the exoskeleton's and the user's visual geoms to the MJCF bodies ``elements`` (by
    body name, as :func:`exostab.model.mjcf.mjcf_string` builds them)."""
    _add_exo(elements, description)
    user = user_of(description)
    if user is not None:
        _add_user(elements, description, user)


def _add_exo(elements: dict[str, ET.Element], description: ExoDescription) -> None:
    children: dict[str, list[np.ndarray]] = {body.name: [] for body in description.bodies}
    for body in description.bodies:
        if body.parent in children:
            children[body.parent].append(np.asarray(body.pos, dtype=float))
    feet = {foot.body: foot for foot in description.feet}
    root = description.root.name
    for body in description.bodies:
        element = elements[body.name]
        if body.joint is not None:
            axis = np.asarray(body.joint.axis, dtype=float)
            axis = axis / np.linalg.norm(axis)
            _geom(
                element,
                f"{body.name}_actuator",
                FRAME_RGBA,
                type="cylinder",
                fromto=_fmt([*(-0.035 * axis), *(0.035 * axis)]),
                size="0.045",
            )
        if body.name in feet:
            continue  # the foot plate below stands for the foot link
        for k, position in enumerate(children[body.name]):
            if np.linalg.norm(position) < 0.05 or body.name == root:
                continue
            _geom(
                element,
                f"{body.name}_shell_{k}",
                SHELL_RGBA,
                type="capsule",
                fromto=_fmt([*(0.12 * position), *(0.88 * position)]),
                size="0.038",
            )
    # The hip frame: a bar across the pelvis behind the user, side housings, the back unit.
    pelvis = elements[root]
    hips = [np.asarray(b.pos, dtype=float) for b in description.bodies if b.parent == root]
    if hips:
        half_width = max(abs(p[1]) for p in hips) + 0.17
        _geom(
            pelvis,
            "hip_frame",
            FRAME_RGBA,
            type="box",
            pos="-0.17 0 0.02",
            size=_fmt([0.03, half_width, 0.05]),
        )
        _geom(pelvis, "back_unit", SHELL_RGBA, type="box", pos="-0.21 0 0.15", size="0.045 0.15 0.12")
        for sign in (1.0, -1.0):
            _geom(
                pelvis,
                f"hip_side_{'left' if sign > 0 else 'right'}",
                SHELL_RGBA,
                type="box",
                pos=_fmt([-0.07, sign * half_width, 0.0]),
                size="0.11 0.025 0.07",
            )
    for foot in description.feet:
        half = foot.sole_half_extent_in_foot
        centre = np.asarray(foot.sole_pos, dtype=float) + [0.0, 0.0, half[2] + 0.006]
        _geom(
            elements[foot.body],
            f"{foot.side}_foot_plate",
            SHELL_RGBA,
            type="box",
            pos=_fmt(centre),
            size=_fmt([half[0] + 0.004, half[1] + 0.008, 0.006]),
        )


def _add_user(elements: dict[str, ET.Element], description: ExoDescription, user: Patient) -> None:
    stature, sex = user.height, user.sex
    mass = user.mass / total_mass_fraction(sex)

    def props(segment: str):
        return segment_properties(segment, mass, stature, sex)

    hips_in_torso = []
    for side in SIDES:
        prefix = side.prefix
        thigh, shank, ankle, foot_link = (
            f"{prefix}SagittalHipLink",
            f"{prefix}SagittalKneeLink",
            f"{prefix}SagittalAnkleLink",
            f"{prefix}HenkeAnkleLink",
        )
        if not all(name in elements for name in (thigh, shank, ankle, foot_link)):
            return  # not the ATALANTE layout: no figure
        lateral = float(description.transform_body_to_root_at_zero(ankle)[1, 3])
        hip = _point_on_joint_axis_in_torso(description, thigh, lateral)
        knee = _point_on_joint_axis_in_torso(description, shank, lateral)
        ankle_point = _point_on_joint_axis_in_torso(description, ankle, lateral)
        hips_in_torso.append(hip)
        for link, segment, start, end, strap_at in (
            (thigh, "thigh", hip, knee, 0.55),
            (shank, "shank", knee, ankle_point, 0.6),
        ):
            properties = props(segment)
            radius = _capsule_radius(properties.mass, float(np.linalg.norm(end - start)))
            p0, p1 = _to_link(description, link, start), _to_link(description, link, end)
            _geom(
                elements[link],
                f"{side}_{segment}",
                TROUSERS_RGBA,
                type="capsule",
                fromto=_fmt([*p0, *p1]),
                size=_fmt([radius]),
            )
            strap = p0 + strap_at * (p1 - p0)
            direction = (p1 - p0) / np.linalg.norm(p1 - p0)
            _geom(
                elements[link],
                f"{side}_{segment}_strap",
                STRAP_RGBA,
                type="cylinder",
                fromto=_fmt([*(strap - 0.025 * direction), *(strap + 0.025 * direction)]),
                size=_fmt([radius + 0.008]),
            )
        foot = next(f for f in description.feet if f.body == foot_link)
        half = foot.sole_half_extent_in_foot
        sole_top = float(foot.sole_pos[2] + half[2] + 0.012)
        foot_length = props("foot").length
        heel_x = float(foot.sole_pos[0] - half[0])
        _geom(
            elements[foot_link],
            f"{side}_foot",
            SHOE_RGBA,
            type="box",
            pos=_fmt([heel_x + foot_length / 2 + 0.01, foot.sole_pos[1], sole_top + 0.035]),
            size=_fmt([foot_length / 2, 0.045, 0.035]),
        )
        _geom(
            elements[foot_link],
            f"{side}_foot_strap",
            STRAP_RGBA,
            type="box",
            pos=_fmt([heel_x + 0.6 * foot_length, foot.sole_pos[1], sole_top + 0.04]),
            size=_fmt([0.025, 0.05, 0.037]),
        )
    # The upper body, rigid with the pelvis: trunk and head upright over the mid-hip point.
    pelvis = elements[description.root.name]
    mid_hip = np.mean(hips_in_torso, axis=0)
    trunk, head = props("trunk"), props("head_neck")
    trunk_radius = _capsule_radius(trunk.mass, trunk.length)
    top = mid_hip + np.array([0.0, 0.0, trunk.length])
    # An ellipsoid of the trunk's volume, 1.6 times as wide as deep.
    depth = trunk_radius / math.sqrt(1.6)
    _geom(
        pelvis,
        "user_trunk",
        SHIRT_RGBA,
        type="ellipsoid",
        pos=_fmt(mid_hip + np.array([0.0, 0.0, trunk.length / 2])),
        size=_fmt([depth, 1.6 * depth, trunk.length / 2]),
    )
    _geom(
        pelvis,
        "user_hip_belt",
        STRAP_RGBA,
        type="ellipsoid",
        pos=_fmt(mid_hip + np.array([0.0, 0.0, 0.08])),
        size=_fmt([depth + 0.012, 1.6 * depth + 0.012, 0.035]),
    )
    head_radius = (3.0 * head.mass / (4.0 * math.pi * DENSITY)) ** (1.0 / 3.0)
    neck_length = max(head.length - 2.0 * head_radius, 0.0)
    _geom(
        pelvis,
        "user_neck",
        SKIN_RGBA,
        type="capsule",
        fromto=_fmt([*(top - [0.0, 0.0, 0.04]), *(top + [0.0, 0.0, neck_length])]),
        size=_fmt([0.45 * head_radius]),
    )
    _geom(
        pelvis,
        "user_head",
        SKIN_RGBA,
        type="sphere",
        pos=_fmt(top + np.array([0.0, 0.0, neck_length + head_radius])),
        size=_fmt([head_radius]),
    )
    shoulder_height = scaled_length(MID_SHOULDER_TO_MID_HIP_LENGTH[sex], stature, sex)
    for sign, side in ((1.0, "left"), (-1.0, "right")):
        joint = mid_hip + np.array([0.0, sign * SHOULDER_HALF_WIDTH_FRACTION * stature, shoulder_height])
        for segment, rgba in (("upper_arm", SHIRT_RGBA), ("forearm", SKIN_RGBA), ("hand", SKIN_RGBA)):
            properties = props(segment)
            end = joint - np.array([0.0, 0.0, properties.length])
            radius = _capsule_radius(properties.mass, properties.length)
            if segment == "hand":
                _geom(
                    pelvis,
                    f"{side}_hand",
                    rgba,
                    type="ellipsoid",
                    pos=_fmt((joint + end) / 2),
                    size=_fmt([radius, 0.6 * radius, properties.length / 2]),
                )
            else:
                _geom(
                    pelvis,
                    f"{side}_{segment}",
                    rgba,
                    type="capsule",
                    fromto=_fmt([*joint, *end]),
                    size=_fmt([radius]),
                )
            joint = end


def add_visual_tiles(world: ET.Element, tiles, thickness: float) -> None:
    """Inset, lifted visual copies of the terrain ``tiles`` (module docstring) in ``world``;
    thickness [m]: the simulated tiles'."""
    from exostab.model.rotations import quat_wxyz_from_rpy

    for i, tile in enumerate(tiles):
        quat = quat_wxyz_from_rpy((tile.roll, tile.pitch, 0.0))
        rotation = np.zeros(9)
        mujoco.mju_quat2Mat(rotation, quat)
        normal = rotation.reshape(3, 3)[:, 2]
        centre = np.array([tile.x, tile.y, tile.height]) + normal * (TILE_LIFT - thickness / 2)
        _geom(
            world,
            f"tile_{i}",
            TILE_RGBAS[i % 2],
            type="box",
            pos=_fmt(centre),
            quat=_fmt(quat),
            size=_fmt([tile.size_x / 2 - TILE_INSET, tile.size_y / 2 - TILE_INSET, thickness / 2]),
        )
