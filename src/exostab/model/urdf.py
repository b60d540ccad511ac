"""URDF generation from an :class:`~exostab.model.description.ExoDescription`.

The URDF is what Pinocchio and adam (CasADi) load, so it carries the same kinematics and mass
properties as the MJCF. Its root link is the pelvis (``torso``) without a joint to the world:
add the free-flyer when loading (``pin.JointModelFreeFlyer()``; adam adds it by itself).
Frames without mass are fixed child links: every IMU, every load cell and each sole frame
(``left_sole``, ``right_sole``), with the names used in the MJCF.

Inertia tensors are written in the link frame (inertial origin rotation = identity), which avoids
a lossy quaternion → roll-pitch-yaw → quaternion round trip on the principal axes.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET

import numpy as np

from exostab.model.description import ExoDescription, quat_to_matrix


def matrix_to_rpy(rotation: np.ndarray) -> np.ndarray:
    """URDF roll-pitch-yaw (R = Rz(yaw) Ry(pitch) Rx(roll)) of a rotation matrix, in [rad]."""
    pitch = np.arcsin(-np.clip(rotation[2, 0], -1.0, 1.0))
    if abs(rotation[2, 0]) < 1.0 - 1e-12:
        roll = np.arctan2(rotation[2, 1], rotation[2, 2])
        yaw = np.arctan2(rotation[1, 0], rotation[0, 0])
    else:  # gimbal lock: put everything in yaw
        roll = 0.0
        yaw = np.arctan2(-rotation[0, 1], rotation[1, 1])
    return np.array([roll, pitch, yaw])


def _fmt(values: object) -> str:
    return " ".join(repr(float(v)) for v in np.ravel(values))


def _origin(parent: ET.Element, position: object, quat_wxyz: object = (1.0, 0.0, 0.0, 0.0)) -> None:
    ET.SubElement(parent, "origin", xyz=_fmt(position), rpy=_fmt(matrix_to_rpy(quat_to_matrix(quat_wxyz))))


def _fixed_frame(
    robot: ET.Element, name: str, parent: str, position: object, quat_wxyz: object = (1.0, 0.0, 0.0, 0.0)
) -> None:
    ET.SubElement(robot, "link", name=name)
    joint = ET.SubElement(robot, "joint", name=f"{name}_fixed", type="fixed")
    _origin(joint, position, quat_wxyz)
    ET.SubElement(joint, "parent", link=parent)
    ET.SubElement(joint, "child", link=name)


def urdf_string(description: ExoDescription) -> str:
    """The URDF document of ``description`` as a string."""
    robot = ET.Element("robot", name=description.name)
    for body in description.bodies:
        link = ET.SubElement(robot, "link", name=body.name)
        inertial = ET.SubElement(link, "inertial")
        ET.SubElement(inertial, "origin", xyz=_fmt(body.inertial.com), rpy="0 0 0")
        ET.SubElement(inertial, "mass", value=repr(body.inertial.mass))
        tensor = body.inertial.inertia_matrix
        ET.SubElement(
            inertial,
            "inertia",
            ixx=repr(float(tensor[0, 0])),
            ixy=repr(float(tensor[0, 1])),
            ixz=repr(float(tensor[0, 2])),
            iyy=repr(float(tensor[1, 1])),
            iyz=repr(float(tensor[1, 2])),
            izz=repr(float(tensor[2, 2])),
        )
        if body.floating:
            continue
        if body.joint is None:
            joint = ET.SubElement(robot, "joint", name=f"{body.name}_fixed", type="fixed")
        else:
            joint = ET.SubElement(robot, "joint", name=body.joint.name, type="revolute")
            ET.SubElement(joint, "axis", xyz=_fmt(body.joint.axis))
            ET.SubElement(
                joint,
                "limit",
                lower=repr(body.joint.range[0]),
                upper=repr(body.joint.range[1]),
                effort=repr(body.joint.torque_limit),
                velocity=repr(body.joint.velocity_limit),
            )
        _origin(joint, body.pos, body.quat)
        ET.SubElement(joint, "parent", link=body.parent)
        ET.SubElement(joint, "child", link=body.name)
    for imu in description.imus:
        _fixed_frame(robot, imu.name, imu.body, imu.pos, imu.quat)
    for foot in description.feet:
        _fixed_frame(robot, foot.sole_frame_name, foot.body, foot.position_sole_in_foot)
        for cell in foot.load_cells:
            _fixed_frame(robot, cell.name, foot.body, cell.pos)
    ET.indent(robot)
    return '<?xml version="1.0"?>\n' + ET.tostring(robot, encoding="unicode") + "\n"
