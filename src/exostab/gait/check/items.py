"""The check items of one domain and the helpers that make an item from a value and a limit
(margin > 0: satisfied), see the Checks list of :mod:`exostab.gait.check`."""

from __future__ import annotations

import math
from collections.abc import Sequence

import mujoco
import numpy as np

from exostab.gait.bezier import bezier
from exostab.gait.check.machine import Machine, site_jacobian
from exostab.gait.check.report import OTHER_SIDE, CheckItem, CheckTolerances, DomainSamples
from exostab.gait.gait_file import Gait, GaitDomain
from exostab.gait.settings import GaitConstraints, cop_centre_in_sole
from exostab.model.description import quat_to_matrix
from exostab.model.rotations import rotation_angle, rotation_from_rpy, rpy_from_rotation


def upper_item(
    name: str,
    value: float,
    limit: float,
    unit: str,
    domain: str = "",
    detail: str = "",
    *,
    scale: float = math.nan,
    enforced: float = math.nan,
) -> CheckItem:
    margin = limit - value
    return _item(name, value, limit, margin, margin >= 0, unit, domain, detail, scale, enforced)


def lower_item(
    name: str,
    value: float,
    limit: float,
    unit: str,
    domain: str = "",
    detail: str = "",
    strict: bool = False,
    *,
    scale: float = math.nan,
    enforced: float = math.nan,
) -> CheckItem:
    margin = value - limit
    passed = margin > 0 if strict else margin >= 0
    return _item(name, value, limit, margin, passed, unit, domain, detail, scale, enforced)


def range_item(
    name: str,
    value: float,
    bounds: tuple[float, float],
    unit: str,
    domain: str = "",
    detail: str = "",
    *,
    backoff: float = math.nan,
) -> CheckItem:
    """A two-sided limit; scale is half the span (the optimiser's back-off tightens each end
    by ``backoff`` × that)."""
    low, high = bounds
    margin = min(value - low, high - value)
    limit = low if value - low < high - value else high
    detail = detail or f"range [{low:.4g}, {high:.4g}]"
    half = (high - low) / 2
    return _item(name, value, limit, margin, margin >= 0, unit, domain, detail, half, backoff * half)


def _item(
    name: str,
    value: float,
    limit: float,
    margin: float,
    passed: bool,
    unit: str,
    domain: str,
    detail: str,
    scale: float,
    enforced: float,
) -> CheckItem:
    return CheckItem(
        name, float(value), float(limit), float(margin), bool(passed), unit, domain, detail,
        scale=float(scale), enforced=float(enforced),
    )  # fmt: skip


def worst(values: np.ndarray, tau: np.ndarray, names: Sequence[str] | None = None) -> tuple[float, str]:
    """Max of ``values`` (N,) or (N, k), treating NaN as infinitely bad, and where it is."""
    values = np.where(np.isnan(values), np.inf, values)
    index = np.unravel_index(int(np.argmax(values)), values.shape)
    where = f"τ={tau[index[0]]:.3f}"
    if names is not None and len(index) > 1:
        where = f"{names[index[1]]} at {where}"
    return float(values[index]), where


def state_difference(qpos_a: np.ndarray, qpos_b: np.ndarray) -> tuple[float, str]:
    """Max |Δ| over base position [m], base orientation (geodesic) [rad] and joints [rad]."""
    parts = {
        "base position": float(np.max(np.abs(qpos_a[:3] - qpos_b[:3]))),
        "base orientation": rotation_angle(quat_to_matrix(qpos_a[3:7]), quat_to_matrix(qpos_b[3:7])),
        "joints": float(np.max(np.abs(qpos_a[7:] - qpos_b[7:]))),
    }
    worst = max(parts, key=parts.get)
    return parts[worst], ", ".join(
        f"{key} {value:.2e}" for key, value in parts.items()
    ) + f" (worst: {worst})"


def velocity_difference(qvel_a: np.ndarray, qvel_b: np.ndarray, names: Sequence[str]) -> tuple[float, str]:
    labels = ["vx", "vy", "vz", "wx", "wy", "wz", *names]
    difference = np.abs(qvel_a - qvel_b)
    index = int(np.argmax(difference))
    return float(difference[index]), f"worst: {labels[index]}"


def sole_velocity(machine: Machine, qpos: np.ndarray, qvel: np.ndarray, side: str) -> np.ndarray:
    """Linear [m/s] and angular [rad/s] velocity (6,) of the ``side`` sole, world frame."""
    machine.data.qpos[:] = qpos
    mujoco.mj_fwdPosition(machine.model, machine.data)
    return site_jacobian(machine.model, machine.data, machine.site[side]) @ qvel


def domain_items(
    machine: Machine,
    gait: Gait,
    domain: GaitDomain,
    samples: DomainSamples,
    constraints: GaitConstraints,
    tolerances: CheckTolerances,
    backoff: float = math.nan,
) -> list[CheckItem]:
    """The items of one domain; backoff: the optimiser's constraint back-off (NaN: unknown),
    which gives each inequality's enforced margin."""
    description = machine.description

    def upper(name: str, value: float, limit: float, unit: str, detail: str = "") -> CheckItem:
        # An upper limit the optimiser tightened by the back-off.
        return upper_item(
            name, value, limit, unit, domain.name, detail, scale=limit, enforced=backoff * limit
        )

    names = description.joint_names
    tau, name = samples.tau, domain.name
    stance, swing = domain.stance, OTHER_SIDE[domain.stance]
    items: list[CheckItem] = []

    # Contact constraint: the optimiser's base rows against the base the stance foot implies.
    base_rows = np.array([bezier(domain.base_coefficients, phase) for phase in tau])
    position_error = np.linalg.norm(base_rows[:, :3] - samples.qpos[:, :3], axis=1)
    orientation_error = np.array(
        [
            rotation_angle(rotation_from_rpy(rpy), quat_to_matrix(qpos[3:7]))
            for rpy, qpos in zip(base_rows[:, 3:], samples.qpos, strict=True)
        ]
    )
    value, where = worst(position_error, tau)
    items.append(upper_item("base_position", value, tolerances.base_position, "m", name, where))
    value, where = worst(orientation_error, tau)
    items.append(upper_item("base_orientation", value, tolerances.base_orientation, "rad", name, where))

    machine.kinematics(samples.qpos[0])
    transform_stance_to_world = machine.transform_site_to_world(stance)
    rpy_stance = rpy_from_rotation(transform_stance_to_world[:3, :3])
    items.append(
        upper_item(
            "stance_sole_height",
            abs(transform_stance_to_world[2, 3]),
            tolerances.ground_height,
            "m",
            name,
            f"z={transform_stance_to_world[2, 3]:.3e} at τ=0",
        )
    )
    items.append(
        upper_item(
            "stance_sole_tilt",
            float(np.max(np.abs(rpy_stance[:2]))),
            tolerances.sole_tilt,
            "rad",
            name,
            f"roll={rpy_stance[0]:.2e}, pitch={rpy_stance[1]:.2e}",
        )
    )

    torque_limits = np.array([joint.torque_limit for joint in description.joints])
    value, where = worst(np.abs(samples.torques) / torque_limits, tau, names)
    items.append(upper("torque", value, 1.0, "-", f"|u|/limit, {where}"))

    force, moment = samples.wrench_in_sole[:, :3], samples.wrench_in_sole[:, 3:]
    normal = force[:, 2]
    loaded = normal > 0
    centre = cop_centre_in_sole(constraints, description.foot(stance))
    offset = np.abs(samples.cop_in_sole - centre)
    offset[~loaded] = np.inf
    value, where = worst(offset[:, 0], tau)
    where_centre = f"centre ({constraints.cop_center})"
    items.append(upper("cop_x", value, constraints.cop_length / 2, "m", f"|COP_x − {where_centre}|, {where}"))
    value, where = worst(offset[:, 1], tau)
    items.append(upper("cop_y", value, constraints.cop_width / 2, "m", f"|COP_y − {where_centre}|, {where}"))
    with np.errstate(divide="ignore", invalid="ignore"):
        friction = np.where(loaded, np.hypot(force[:, 0], force[:, 1]) / normal, np.inf)
        yaw = np.where(loaded, np.abs(moment[:, 2]) / normal, np.inf)
    value, where = worst(friction, tau)
    items.append(upper("friction", value, constraints.friction_coefficient, "-", f"|F_t|/F_z, {where}"))
    value, where = worst(-normal, tau)
    minimum = constraints.min_normal_force
    items.append(
        lower_item(
            "normal_force",
            -value,
            minimum,
            "N",
            name,
            f"min F_z, {where}",
            scale=minimum,
            enforced=minimum * backoff / (1 - backoff),
        )  # fmt: skip
    )
    value, where = worst(yaw, tau)
    items.append(upper("yaw_moment", value, constraints.yaw_moment_ratio, "m", f"|M_z|/F_z, {where}"))

    value, where = worst(samples.swing_height, tau)
    items.append(
        range_item(
            "swing_clearance",
            value,
            (constraints.clearance_min, constraints.clearance_max),
            "m",
            name,
            f"max swing sole height, {where}",
            backoff=backoff,
        )
    )
    low, high = tolerances.penetration_window
    window = (tau > low) & (tau < high)
    if np.any(window):
        value, where = worst(-samples.swing_lowest[window], tau[window])
        items.append(
            lower_item(
                "swing_penetration",
                -value,
                -tolerances.penetration,
                "m",
                name,
                f"lowest point of the swing sole box for τ in ({low}, {high}), {where}",
            )
        )
    if constraints.swing_sole_clearance > 0:
        interior = (tau > 0) & (tau < 1)
        floor = constraints.swing_sole_clearance * 4 * tau * (1 - tau)
        value, where = worst(floor[interior] - samples.swing_lowest[interior], tau[interior])
        items.append(
            lower_item(
                "swing_sole_clearance",
                -value,
                -tolerances.penetration,
                "m",
                name,
                f"lowest swing-sole point − {constraints.swing_sole_clearance:g} m × 4τ(1−τ), {where}",
                scale=constraints.swing_sole_clearance,
                enforced=tolerances.penetration,
            )
        )

    # Swing sole at impact (τ = 1) and at liftoff (τ = 0).
    machine.kinematics(samples.qpos[-1])
    transform_swing_to_world = machine.transform_site_to_world(swing)
    transform_stance_end = machine.transform_site_to_world(stance)
    rpy_swing = rpy_from_rotation(transform_swing_to_world[:3, :3])
    items.append(
        upper_item(
            "impact_height",
            abs(transform_swing_to_world[2, 3]),
            tolerances.ground_height,
            "m",
            name,
            f"z={transform_swing_to_world[2, 3]:.3e} at τ=1",
        )
    )
    items.append(
        upper_item(
            "impact_tilt",
            float(np.max(np.abs(rpy_swing[:2]))),
            tolerances.sole_tilt,
            "rad",
            name,
            f"roll={rpy_swing[0]:.2e}, pitch={rpy_swing[1]:.2e}",
        )
    )
    for event, index, vertical, horizontal_max in (
        ("impact", -1, constraints.impact_vertical_speed, constraints.impact_horizontal_speed_max),
        ("liftoff", 0, constraints.liftoff_vertical_speed, constraints.liftoff_horizontal_speed_max),
    ):
        velocity = sole_velocity(machine, samples.qpos[index], samples.qvel[index], swing)
        items.append(
            range_item(f"{event}_vertical_speed", velocity[2], vertical, "m/s", name, backoff=backoff)
        )
        items.append(
            upper(f"{event}_horizontal_speed", float(np.hypot(*velocity[:2])), horizontal_max, "m/s")
        )
        if event == "impact":
            items.append(
                upper(
                    "impact_angular_speed",
                    float(np.linalg.norm(velocity[3:])),
                    constraints.impact_angular_speed_max,
                    "rad/s",
                    "swing foot angular speed just before impact",
                )
            )

    step = transform_swing_to_world[:3, 3] - transform_stance_end[:3, 3]
    width = step[1] if swing == "left" else -step[1]
    items.append(
        upper_item(
            "step_length",
            abs(step[0] - gait.step_length),
            tolerances.step_geometry,
            "m",
            name,
            f"|Δx − target|: Δx={step[0]:.4f}, target {gait.step_length:.4f}",
        )
    )
    items.append(
        upper_item(
            "step_width",
            abs(width - gait.step_width),
            tolerances.step_geometry,
            "m",
            name,
            f"|Δy − target|: y_left − y_right={width:.4f}, target {gait.step_width:.4f}",
        )
    )

    ranges = np.array([joint.range for joint in description.joints])
    distance = np.minimum(samples.joint_positions - ranges[:, 0], ranges[:, 1] - samples.joint_positions)
    value, where = worst(-distance, tau, names)
    # Scale: half the range of the joint nearest its limit; the optimiser keeps joint_range_margin.
    nearest = int(np.argmin(np.min(distance, axis=0)))
    items.append(
        lower_item(
            "joint_range",
            -value,
            0.0,
            "rad",
            name,
            f"min distance to a limit, {where}",
            scale=float(np.diff(ranges[nearest])[0] / 2),
            enforced=constraints.joint_range_margin,
        )  # fmt: skip
    )
    velocity_limits = np.array([joint.velocity_limit for joint in description.joints])
    value, where = worst(np.abs(samples.joint_velocities) / velocity_limits, tau, names)
    items.append(upper("joint_velocity", value, 1.0, "-", f"|q̇|/limit, {where}"))
    for index, (label, limit) in enumerate(
        (
            ("pelvis_roll", constraints.pelvis_roll_max),
            ("pelvis_pitch", constraints.pelvis_pitch_max),
            ("pelvis_yaw", constraints.pelvis_yaw_max),
        )
    ):
        value, where = worst(np.abs(samples.base_rpy[:, index]), tau)
        items.append(upper(label, value, limit, "rad", where))
    return items
