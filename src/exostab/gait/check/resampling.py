"""Dense resampling of one domain: joints from the Bezier rows, the floating base from the stance
sole, base rates by finite differences, torques and wrench by MuJoCo inverse dynamics
(steps 2–5 of :mod:`exostab.gait.check`)."""

from __future__ import annotations

import mujoco
import numpy as np

from exostab.gait.bezier import bezier, bezier_derivative
from exostab.gait.check.machine import Machine, mass_matrix, site_jacobian
from exostab.gait.check.report import JOINTS, NV, OTHER_SIDE, DomainSamples
from exostab.gait.gait_file import GaitDomain
from exostab.model.description import quat_to_matrix
from exostab.model.rotations import rpy_from_rotation


def sample_domain(
    machine: Machine,
    domain: GaitDomain,
    transform_stance_to_world: np.ndarray,
    samples: int,
    step_fraction: float,
) -> DomainSamples:
    model, data = machine.model, machine.data
    stance, swing = domain.stance, OTHER_SIDE[domain.stance]
    duration = domain.step_duration
    coefficients = domain.joint_coefficients
    tau = np.linspace(0.0, 1.0, samples)
    h = step_fraction * duration
    stance_site = machine.site[stance]

    arrays = {
        name: np.zeros((samples, width))
        for name, width in (
            ("qpos", model.nq),
            ("qvel", NV),
            ("qacc", NV),
            ("rpy", 3),
            ("q", JOINTS),
            ("qd", JOINTS),
            ("qdd", JOINTS),
            ("u", JOINTS),
            ("wrench", 6),
            ("cop", 2),
        )
    }
    swing_height = np.zeros(samples)
    swing_lowest = np.zeros(samples)
    selection = np.zeros((NV, JOINTS))
    selection[6:] = np.eye(JOINTS)
    for i, phase in enumerate(tau):
        joints = bezier(coefficients, phase)
        joint_velocities = bezier_derivative(coefficients, phase, 1) / duration
        joint_accelerations = bezier_derivative(coefficients, phase, 2) / duration**2
        qpos = machine.base_from_stance(joints, stance, transform_stance_to_world)
        # The Bezier polynomials extend smoothly past [0, 1], so the central stencil works at the ends.
        deltas = {
            offset: machine.differentiate(
                qpos,
                machine.base_from_stance(
                    bezier(coefficients, phase + offset * step_fraction), stance, transform_stance_to_world
                ),
            )[:6]
            for offset in (-2, -1, 1, 2)
        }
        # Fourth-order central stencils on δ(s) = qpos(t + s) ⊖ qpos(t), a smooth function with
        # δ(0) = 0, δ'(0) = qvel and δ''(0) = qacc (also for the rotation part).
        base_velocity = (8 * (deltas[1] - deltas[-1]) - (deltas[2] - deltas[-2])) / (12 * h)
        base_acceleration = (16 * (deltas[1] + deltas[-1]) - (deltas[2] + deltas[-2])) / (12 * h**2)
        qvel = np.concatenate([base_velocity, joint_velocities])
        qacc = np.concatenate([base_acceleration, joint_accelerations])

        data.qpos[:] = qpos
        data.qvel[:] = qvel
        mujoco.mj_forward(model, data)
        mass = mass_matrix(model, data)
        jacobian = site_jacobian(model, data, stance_site)
        system = np.hstack([selection, jacobian.T])
        solution = np.linalg.solve(system, mass @ qacc + data.qfrc_bias - data.qfrc_passive)
        rotation_sole_to_world = data.site_xmat[stance_site].reshape(3, 3)
        force = rotation_sole_to_world.T @ solution[JOINTS : JOINTS + 3]
        moment = rotation_sole_to_world.T @ solution[JOINTS + 3 :]
        with np.errstate(divide="ignore", invalid="ignore"):
            cop = np.array([-moment[1], moment[0]]) / force[2]

        arrays["qpos"][i] = qpos
        arrays["qvel"][i] = qvel
        arrays["qacc"][i] = qacc
        arrays["rpy"][i] = rpy_from_rotation(quat_to_matrix(qpos[3:7]))
        arrays["q"][i] = joints
        arrays["qd"][i] = joint_velocities
        arrays["qdd"][i] = joint_accelerations
        arrays["u"][i] = solution[:JOINTS]
        arrays["wrench"][i] = np.concatenate([force, moment])
        arrays["cop"][i] = cop
        swing_height[i] = data.site_xpos[machine.site[swing]][2]
        swing_lowest[i] = machine.lowest_box_point(swing)

    return DomainSamples(
        name=domain.name,
        stance=stance,
        step_duration=duration,
        tau=tau,
        qpos=arrays["qpos"],
        qvel=arrays["qvel"],
        qacc=arrays["qacc"],
        base_rpy=arrays["rpy"],
        joint_positions=arrays["q"],
        joint_velocities=arrays["qd"],
        joint_accelerations=arrays["qdd"],
        torques=arrays["u"],
        wrench_in_sole=arrays["wrench"],
        cop_in_sole=arrays["cop"],
        swing_height=swing_height,
        swing_lowest=swing_lowest,
    )
