"""MJCF generation from an :class:`~exostab.model.description.ExoDescription`.

The generated model has, besides the description's bodies and joints:

- a floor plane (the only thing the soles collide with; link visuals do not collide);
- one torque actuator per joint (``motor``, ctrlrange = ± torque limit in [N·m]);
- per joint an encoder: ``<joint>_pos`` [rad] and ``<joint>_vel`` [rad/s];
- per IMU: ``<imu>_quat`` (w, x, y, z, site to world), ``<imu>_gyro`` [rad/s] and
  ``<imu>_accel`` [m/s²], both in the IMU frame;
- per foot the sole box ``<side>_sole_box`` on the foot (Henke ankle) link itself, as in the
  reference model, and a ``<side>_sole`` site at the sole frame on that link; the ground
  reaction on the sole is summed from the sole's contacts at that site
  (:class:`exostab.sim.foot_sensors.FootForceReader`), and :mod:`exostab.model.load_cells`
  derives the four corner load cells from it;
- sites for the load cells, and a ``stand`` keyframe (joints at zero, soles on the floor).

Contact is the reference model's: the same sole box on the same body (so MuJoCo derives the
same contact regularisation from the same ``body_invweight0``), and the parameters of its
``<pair>`` elements (:data:`CONTACT_SOLIMP`, :data:`CONTACT_FRICTION_SPIN_ROLL` and the
time constant on every sole and ground geom, :data:`CONTACT_MARGIN` on the soles), so that
MuJoCo's geom-pair mixing returns exactly them for any ground geom (floor, tiles, a rig's
platform). What still differs from the reference,
and why, is listed once, in :data:`REFERENCE_DEPARTURES`; ``tests/test_reference_contact.py``
checks that nothing else does, by comparing contacts, forces and accelerations.

Visual geometry is the project's own: capsules between joint origins, a box for the pelvis.

Simulation-only additions (series flex joints, terrain tiles, contact settings, link
collisions, timestep) come from an optional :class:`~exostab.model.sim_options.SimulationOptions`;
without it (or with the defaults) the output is the rigid model on a flat floor.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import dataclass

import mujoco
import numpy as np

from exostab.errors import ModelError
from exostab.model.description import ExoDescription
from exostab.model.rotations import quat_wxyz_from_rpy
from exostab.model.sim_options import (
    TILE_THICKNESS,
    ContactSettings,
    FlexJoint,
    SimulationOptions,
)
from exostab.model.visuals import COLLISION_GROUP, add_visual_geometry, add_visual_tiles

SOLE_FRICTION = 1.0
"""Sliding friction coefficient of the sole on the floor (the reference model's value)."""
SOLE_SOLREF = "0.02 1"
"""Contact time constant [s] and damping ratio [-]: the reference ``<pair>``'s (MuJoCo default)."""
CONTACT_SOLIMP = "0.9 0.95 0.001 0.5 2"
"""Contact impedance. The reference's sole ``<pair>`` sets no solimp, so MuJoCo uses its default,
this one; the sole geom's own ``solimp`` (midpoint 0.4) is ignored there. Every sole and ground
geom carries it, so the mixed value of any sole/ground pair is exactly it."""
CONTACT_MARGIN = 1e-4
"""Contact margin in [m]: the reference ``<pair margin>``. MuJoCo adds the two geoms' margins,
so only the sole geoms carry it (the ground geoms have none)."""
CONTACT_FRICTION_SPIN_ROLL = "0.005 0.0001"
"""Torsional and rolling friction [m] of the reference ``<pair>`` (unused with condim 3)."""
TIMESTEP = 0.001
"""Physics timestep in [s] (the reference model's value)."""


@dataclass(frozen=True)
class ReferenceDeparture:
    """One physics-relevant ``MjModel`` field whose value differs from the AMBER lab reference
    model (``loadedExo.xml``), and why. ``field`` is the attribute path on ``MjModel``."""

    field: str
    ours: str
    reference: str
    reason: str


REFERENCE_DEPARTURES: tuple[ReferenceDeparture, ...] = (
    ReferenceDeparture(
        "opt.integrator",
        "implicitfast",
        "Euler",
        "the series flex joints of the reality gap are stiff spring-dampers (up to 1e5 N·m/rad); "
        "implicitfast integrates their damping implicitly and stays stable at the 1 ms step",
    ),
    ReferenceDeparture(
        "opt.cone",
        "elliptic",
        "pyramidal",
        "the gait optimiser and gait check use the paper's cone Fx² + Fy² ≤ μ² Fz²; the elliptic "
        "cone is that cone, the pyramidal one is a 4-sided inner approximation",
    ),
    ReferenceDeparture(
        "opt.impratio",
        "10",
        "1",
        "with the elliptic cone, a larger frictional-to-normal impedance ratio limits the soft "
        "creep of a loaded sole (MuJoCo's documented use of impratio); not from the reference",
    ),
    ReferenceDeparture(
        "opt.iterations",
        "100",
        "5",
        "the constraint solve runs to its tolerance (1e-8); 5 Newton iterations stop short of it "
        "in double support (8 contacts), so forces would depend on the iteration budget",
    ),
    ReferenceDeparture(
        "opt.ls_iterations",
        "50",
        "20",
        "line-search budget to match the larger iteration budget",
    ),
    ReferenceDeparture(
        "actuator_*",
        "motor (torque = ctrl, gear 1)",
        "general, gain 35, bias −35 q − 0.65 q̇ (position servo)",
        "the paper's controller computes joint torques itself (joint PD and ankle laws), so the "
        "actuators are ideal torque sources clipped to the limits of limits.yaml",
    ),
)
"""Everything physics-relevant that differs from the reference, in one place. The contact test
harmonises exactly these fields and then compares contacts, forces and ``qacc``."""

_LINK_RGBA = "0.55 0.6 0.68 1"
_SOLE_RGBA = "0.8 0.25 0.2 1"
_TILE_RGBA = "0.45 0.55 0.42 1"

# Collision bits. Soles (contype 1) touch the ground (conaffinity bit 1). With
# ``collision_links`` the links get contype 2 and the ground conaffinity 1|2: links touch the
# ground but not each other nor the soles (their conaffinity stays 0).
_LINK_CONTYPE = "2"
_GROUND_CONAFFINITY_WITH_LINKS = "3"


def _fmt(values: object) -> str:
    return " ".join(f"{float(v):.12g}" for v in np.ravel(values))


def _add_link_visuals(
    element: ET.Element, child_positions: list[np.ndarray], contype: str = "0", group: str = "1"
) -> None:
    """Capsules from the body origin to each child origin: a readable stick-figure exo, and the
    links' collision geometry when ``contype`` is set."""
    ET.SubElement(
        element,
        "geom",
        type="sphere",
        size="0.035",
        rgba=_LINK_RGBA,
        contype=contype,
        conaffinity="0",
        group=group,
        mass="0",
    )
    for position in child_positions:
        if np.linalg.norm(position) < 0.02:
            continue
        ET.SubElement(
            element,
            "geom",
            type="capsule",
            fromto=_fmt([0, 0, 0, *position]),
            size="0.025",
            rgba=_LINK_RGBA,
            contype=contype,
            conaffinity="0",
            group=group,
            mass="0",
        )


def _solref(contact: ContactSettings) -> str:
    return f"{contact.solref_timeconst:.12g} {contact.solref_damping:.12g}"


def _friction(contact: ContactSettings) -> str:
    return f"{contact.friction:.12g} {CONTACT_FRICTION_SPIN_ROLL}"


def _contact_attributes(contact: ContactSettings) -> dict[str, str]:
    """The contact parameters every sole and ground geom carries (see the module docstring).
    The margin is the sole's alone: MuJoCo adds the two geoms' margins."""
    return {
        "condim": "3",
        "friction": _friction(contact),
        "solref": _solref(contact),
        "solimp": CONTACT_SOLIMP,
    }


def _flex_joints_by_joint(
    description: ExoDescription, flex_joints: tuple[FlexJoint, ...]
) -> dict[str, list[FlexJoint]]:
    known = set(description.joint_names)
    by_joint: dict[str, list[FlexJoint]] = {}
    names: set[str] = set()
    for flex in flex_joints:
        if flex.joint not in known:
            raise ModelError(
                f"flex joint {flex.name!r}: model {description.name!r} has no joint {flex.joint!r}"
            )
        if flex.name in names:
            raise ModelError(f"flex joint {flex.name!r} is defined twice (give each a distinct label)")
        names.add(flex.name)
        by_joint.setdefault(flex.joint, []).append(flex)
    return by_joint


def mjcf_string(description: ExoDescription, *, options: SimulationOptions | None = None) -> str:
    """The MJCF document of ``description`` as a string (loadable by MuJoCo as is).

    options: simulation-only additions (see :mod:`exostab.model.sim_options`); ``None`` and
    ``SimulationOptions()`` give the same document.
    """
    if options is None:
        options = SimulationOptions()
    contact = options.contact
    ground_conaffinity = _GROUND_CONAFFINITY_WITH_LINKS if options.collision_links else "1"
    link_contype = _LINK_CONTYPE if options.collision_links else "0"
    # With the visual model the simulated geometry is hidden (group 3), otherwise it is the drawing.
    link_group = COLLISION_GROUP if options.visuals else "1"
    hidden = {"group": COLLISION_GROUP} if options.visuals else {}
    flex_by_joint = _flex_joints_by_joint(description, options.flex_joints)

    root = ET.Element("mujoco", model=description.name)
    ET.SubElement(root, "compiler", angle="radian", autolimits="true")
    ET.SubElement(
        root,
        "option",
        timestep=str(options.timestep),
        gravity=_fmt([0, 0, -description.gravity]),
        integrator="implicitfast",
        cone="elliptic",
        impratio="10",
    )
    visual = ET.SubElement(root, "visual")
    ET.SubElement(visual, "headlight", ambient="0.4 0.4 0.4", diffuse="0.6 0.6 0.6")
    ET.SubElement(visual, "global", offwidth="1280", offheight="720")
    asset = ET.SubElement(root, "asset")
    ET.SubElement(
        asset,
        "texture",
        name="grid",
        type="2d",
        builtin="checker",
        width="512",
        height="512",
        rgb1="0.85 0.85 0.85",
        rgb2="0.7 0.7 0.7",
    )
    ET.SubElement(
        asset,
        "texture",
        name="sky",
        type="skybox",
        builtin="gradient",
        width="512",
        height="512",
        rgb1="0.6 0.75 0.9",
        rgb2="0.95 0.95 0.95",
    )
    ET.SubElement(
        asset, "material", name="floor", texture="grid", texrepeat="8 8", texuniform="true", reflectance="0.1"
    )

    world = ET.SubElement(root, "worldbody")
    ET.SubElement(world, "light", pos="0 -2 4", dir="0 0.4 -1", directional="true")
    ET.SubElement(
        world,
        "geom",
        name="floor",
        type="plane",
        size="0 0 0.05",
        material="floor",
        contype="0",
        conaffinity=ground_conaffinity,
        **_contact_attributes(contact),
    )
    if options.terrain is not None:
        for i, tile in enumerate(options.terrain.tiles):
            quat = quat_wxyz_from_rpy((tile.roll, tile.pitch, 0.0))
            rotation = np.zeros(9)
            mujoco.mju_quat2Mat(rotation, quat)
            # The box centre sits half a thickness below the top-face centre, along the tilted z.
            centre = (
                np.array([tile.x, tile.y, tile.height]) - rotation.reshape(3, 3)[:, 2] * TILE_THICKNESS / 2
            )
            ET.SubElement(
                world,
                "geom",
                name=f"tile_{i}",
                type="box",
                pos=_fmt(centre),
                quat=_fmt(quat),
                size=_fmt([tile.size_x / 2, tile.size_y / 2, TILE_THICKNESS / 2]),
                rgba=_TILE_RGBA,
                contype="0",
                conaffinity=ground_conaffinity,
                **_contact_attributes(contact),
                **hidden,
            )
        if options.visuals:
            add_visual_tiles(world, options.terrain.tiles, TILE_THICKNESS)

    children: dict[str, list[np.ndarray]] = {body.name: [] for body in description.bodies}
    for body in description.bodies:
        if body.parent in children:
            children[body.parent].append(np.asarray(body.pos))
    for foot in description.feet:
        children[foot.body].append(foot.position_sole_in_foot)
    # A foot link's stick reaches down to the sole frame, i.e. into the ground when standing:
    # it never collides; the sole box is that body's contact geometry.
    foot_bodies = {foot.body for foot in description.feet}

    elements: dict[str, ET.Element] = {"world": world}
    for body in description.bodies:
        attributes = {"name": body.name, "pos": _fmt(body.pos)}
        if body.quat != (1.0, 0.0, 0.0, 0.0):
            attributes["quat"] = _fmt(body.quat)
        if body.floating:
            attributes["pos"] = _fmt([body.pos[0], body.pos[1], description.standing_height()])
        element = ET.SubElement(elements[body.parent], "body", attributes)
        elements[body.name] = element
        inertial = body.inertial
        ET.SubElement(
            element,
            "inertial",
            pos=_fmt(inertial.com),
            mass=f"{inertial.mass:.12g}",
            diaginertia=_fmt(inertial.inertia_diag),
            quat=_fmt(inertial.inertia_quat),
        )
        if body.floating:
            ET.SubElement(element, "freejoint", name="root")
            ET.SubElement(
                element,
                "geom",
                type="box",
                size="0.08 0.2 0.06",
                pos="-0.06 0 0.05",
                rgba=_LINK_RGBA,
                contype=link_contype,
                conaffinity="0",
                group=link_group,
                mass="0",
            )
            ET.SubElement(
                element,
                "geom",
                type="capsule",
                fromto="-0.1 0 0.05 -0.1 0 0.55",
                size="0.12",
                rgba="0.85 0.7 0.6 0.6",
                contype=link_contype,
                conaffinity="0",
                group=link_group,
                mass="0",
            )
        elif body.joint is not None:
            joint = body.joint
            # Listed first, so nearer the parent: the flex deflects the actuated joint's base.
            for flex in flex_by_joint.get(joint.name, ()):
                ET.SubElement(
                    element,
                    "joint",
                    name=flex.name,
                    type="hinge",
                    axis=_fmt(np.asarray(flex.axis) / np.linalg.norm(flex.axis)),
                    stiffness=f"{flex.stiffness:.12g}",
                    damping=f"{flex.damping:.12g}",
                    armature=f"{flex.armature:.12g}",
                )
            ET.SubElement(
                element,
                "joint",
                name=joint.name,
                type="hinge",
                axis=_fmt(joint.axis),
                range=_fmt(joint.range),
            )
        _add_link_visuals(
            element, children[body.name], "0" if body.name in foot_bodies else link_contype, link_group
        )

    for imu in description.imus:
        ET.SubElement(
            elements[imu.body],
            "site",
            name=imu.name,
            pos=_fmt(imu.pos),
            quat=_fmt(imu.quat),
            size="0.012",
            group="3",
            rgba="0.1 0.7 0.2 1",
        )
    for foot in description.feet:
        foot_element = elements[foot.body]
        for cell in foot.load_cells:
            ET.SubElement(
                foot_element,
                "site",
                name=cell.name,
                pos=_fmt(cell.pos),
                size="0.008",
                group="2",
                rgba="0.9 0.8 0.1 1",
            )
        # On the foot link itself, as in the reference: a separate massless sole body would
        # get its own (15x larger) invweight0 and hence a contact about 2x softer.
        ET.SubElement(
            foot_element,
            "site",
            name=foot.sole_frame_name,
            pos=_fmt(foot.position_sole_in_foot),
            size="0.01",
            group="2",
        )
        ET.SubElement(
            foot_element,
            "geom",
            name=f"{foot.side}_sole_box",
            type="box",
            pos=_fmt(foot.sole_pos),
            quat=_fmt(foot.sole_quat),
            size=_fmt(foot.sole_half_size),
            rgba=_SOLE_RGBA,
            contype="1",
            conaffinity="0",
            mass="0",
            margin=f"{CONTACT_MARGIN:.12g}",
            **_contact_attributes(contact),
            **hidden,
        )
    if options.visuals:
        add_visual_geometry(elements, description)

    actuators = ET.SubElement(root, "actuator")
    for joint in description.joints:
        ET.SubElement(
            actuators,
            "motor",
            name=joint.name,
            joint=joint.name,
            gear="1",
            ctrlrange=_fmt([-joint.torque_limit, joint.torque_limit]),
        )

    sensors = ET.SubElement(root, "sensor")
    for joint in description.joints:
        ET.SubElement(sensors, "jointpos", name=f"{joint.name}_pos", joint=joint.name)
        ET.SubElement(sensors, "jointvel", name=f"{joint.name}_vel", joint=joint.name)
    for imu in description.imus:
        ET.SubElement(sensors, "framequat", name=f"{imu.name}_quat", objtype="site", objname=imu.name)
        ET.SubElement(sensors, "gyro", name=f"{imu.name}_gyro", site=imu.name)
        ET.SubElement(sensors, "accelerometer", name=f"{imu.name}_accel", site=imu.name)

    keyframes = ET.SubElement(root, "keyframe")
    qpos = [0.0, 0.0, description.standing_height(), 1.0, 0.0, 0.0, 0.0] + [0.0] * (
        len(description.joints) + len(options.flex_joints)
    )
    ET.SubElement(keyframes, "key", name="stand", qpos=_fmt(qpos))

    ET.indent(root)
    return ET.tostring(root, encoding="unicode") + "\n"


def build_mujoco_model(
    description: ExoDescription, *, options: SimulationOptions | None = None
) -> mujoco.MjModel:
    """Compile ``description`` (with the simulation-only ``options``, if any) into a MuJoCo model."""
    return mujoco.MjModel.from_xml_string(mjcf_string(description, options=options))


def actuated_addresses(model: mujoco.MjModel, description: ExoDescription) -> tuple[np.ndarray, np.ndarray]:
    """(qpos addresses, dof addresses) of the actuated joints, in the description's order.

    Equal to ``7 + arange(12)`` and ``6 + arange(12)`` for the rigid model; flex joints shift
    them (they are interleaved in the tree), so simulation code should always use these.
    """
    qpos = np.array([model.joint(name).qposadr[0] for name in description.joint_names], dtype=int)
    dof = np.array([model.joint(name).dofadr[0] for name in description.joint_names], dtype=int)
    return qpos, dof


def qpos_with_flex(model: mujoco.MjModel, description: ExoDescription, qpos_rigid: np.ndarray) -> np.ndarray:
    """Embed a rigid-model configuration ``qpos_rigid`` (base 7 + 12 joints, e.g. a
    :func:`~exostab.model.standing.standing_configuration` pose) into ``model``'s qpos, with
    every flex joint at its rest angle 0 [rad]."""
    qpos_rigid = np.asarray(qpos_rigid, dtype=float)
    qpos = np.zeros(model.nq)
    qpos[:7] = qpos_rigid[:7]
    qpos[actuated_addresses(model, description)[0]] = qpos_rigid[7:]
    return qpos
