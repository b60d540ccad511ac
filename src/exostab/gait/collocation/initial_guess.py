"""The initial guess of the gait NLP: a kinematic walking pattern with static-contact inverse
dynamics, or the nodes of a previous gait (warm start)."""

from __future__ import annotations

import casadi as cs
import numpy as np
from scipy.optimize import least_squares

from exostab.gait.bezier import fit_bezier
from exostab.gait.collocation.geometry import pose_residual, stance_position_in_world
from exostab.gait.collocation.problem import NJ, NX, GaitProblem
from exostab.gait.contact import impact_map
from exostab.gait.gait_file import Gait
from exostab.model.description import quat_to_matrix
from exostab.model.standing import standing_configuration


def kinematic_guess(problem: GaitProblem, domain_index: int) -> np.ndarray:
    """(18, P) configurations tracking a simple walking pattern, by least squares on the
    kinematics: stance sole fixed, swing sole on an arc, pelvis upright, COM following a
    linear-inverted-pendulum profile between the feet."""
    description, constraints, dynamics = problem.description, problem.constraints, problem.dynamics
    domain = problem.system.domains[domain_index]
    stance_position = stance_position_in_world(domain_index, domain.stance, constraints)
    start_swing = stance_position_in_world(domain_index - 1, domain.swing, constraints)
    end_swing = stance_position_in_world(domain_index + 1, domain.swing, constraints)
    foot = description.foot(domain.stance)
    ankle = foot.position_ankle_in_sole
    yaw = problem.foot_yaw
    rotation_stance = quat_to_matrix([np.cos(yaw[domain.stance] / 2), 0, 0, np.sin(yaw[domain.stance] / 2)])
    ankle_world = stance_position + rotation_stance @ ankle
    omega = np.sqrt(description.gravity / 0.8)
    half = omega * constraints.step_duration / 2

    x_sym = cs.SX.sym("x", NX)
    target_sym = cs.SX.sym("target", 3 + 2 + 1)  # swing position, COM xy, pelvis height
    residual = cs.vertcat(
        pose_residual(dynamics, domain.stance, x_sym, stance_position, yaw[domain.stance]),
        pose_residual(dynamics, domain.swing, x_sym, np.zeros(3), yaw[domain.swing])
        + cs.vertcat(-target_sym[:3], 0, 0, 0),
        x_sym[3:6],
        dynamics.com(x_sym)[:2] - target_sym[3:5],
        0.1 * (x_sym[2] - target_sym[5]),
    )
    residual_fun = cs.Function("guess", [x_sym, target_sym], [residual, cs.jacobian(residual, x_sym)])
    standing = standing_configuration(description).qpos
    x = np.concatenate([standing[:3], np.zeros(3), standing[7:]])
    x[0] = stance_position[0]
    configurations = []
    for tau in problem.tau:
        swing = start_swing + (end_swing - start_swing) * (1 - np.cos(np.pi * tau)) / 2
        swing[2] = 1.2 * constraints.clearance_min * np.sin(np.pi * tau)
        com_x = ankle_world[0] + constraints.step_length / 2 * np.sinh(
            omega * constraints.step_duration * (tau - 0.5)
        ) / np.sinh(half)
        lateral = -ankle_world[1] / np.cosh(half)
        com_y = ankle_world[1] + lateral * np.cosh(omega * constraints.step_duration * (tau - 0.5))
        target = np.concatenate([swing, [com_x, com_y], [standing[2] - 0.03]])

        def fun(z, target=target):
            return np.array(residual_fun(z, target)[0]).ravel()

        def jac(z, target=target):
            return np.array(residual_fun(z, target)[1])

        lower, upper = problem.lbx[:NX].copy(), problem.ubx[:NX].copy()
        x = least_squares(fun, np.clip(x, lower + 1e-6, upper - 1e-6), jac=jac, bounds=(lower, upper)).x
        configurations.append(x.copy())
    return np.array(configurations).T


def initial_guess(problem: GaitProblem, warm_start: Gait | None) -> dict[str, np.ndarray]:
    """Initial values of every variable block: from ``warm_start``'s nodes when given, else
    from the kinematic guess with velocities by finite differences and torques/wrenches by
    static-contact inverse dynamics."""
    guess: dict[str, np.ndarray] = {}
    dynamics = problem.dynamics
    duration = problem.constraints.step_duration
    tau = problem.tau
    degree = problem.transcription.bezier_degree
    for d, domain in enumerate(problem.system.domains):
        prefix = domain.name
        warm = None
        if warm_start is not None:
            warm = warm_nodes(warm_start, d, tau, problem.torque_scale, problem.force_scale)
        if warm is not None:
            guess.update({f"{prefix}/{name}": value for name, value in warm.items()})
            if warm_start.domains[d].degree == degree:
                guess[f"{prefix}/ALPHA"] = warm_start.domains[d].joint_coefficients
            else:
                guess[f"{prefix}/ALPHA"] = fit_rows(tau, warm["X"][6:, :], degree)
            continue
        X = kinematic_guess(problem, d)
        XD = np.gradient(X, tau * duration, axis=1, edge_order=2)
        XDD = np.gradient(XD, tau * duration, axis=1, edge_order=2)
        U = np.zeros((NJ, tau.size))
        LAM = np.zeros((6, tau.size))
        for k in range(tau.size):
            mass = np.array(dynamics.mass_matrix(X[:, k]))
            bias = np.array(dynamics.bias(X[:, k], XD[:, k])).ravel()
            jacobian = np.array(dynamics.contact_jacobian[domain.stance](X[:, k]))
            solution = np.linalg.lstsq(
                np.hstack([dynamics.actuation, jacobian.T]), mass @ XDD[:, k] + bias, rcond=None
            )[0]
            U[:, k], LAM[:, k] = solution[:NJ], solution[NJ:]
        impact = impact_map(dynamics, X[:, -1], XD[:, -1], domain.swing)
        guess[f"{prefix}/X"] = X
        guess[f"{prefix}/XD"] = XD
        guess[f"{prefix}/XDD"] = XDD
        guess[f"{prefix}/U"] = U / problem.torque_scale[:, None]
        guess[f"{prefix}/LAMBDA"] = LAM / problem.force_scale
        guess[f"{prefix}/ALPHA"] = fit_rows(tau, X[6:, :], degree)
        guess[f"{prefix}/XD_PLUS"] = impact.xd_post[:, None]
        guess[f"{prefix}/IMPULSE"] = impact.impulse[:, None] / problem.force_scale
    return guess


WARM_START_NODES = ("tau", "domain", "x", "xd", "xdd", "torque", "wrench", "impact_impulse", "xd_post_impact")


def warm_nodes(
    gait: Gait, domain_index: int, tau: np.ndarray, torque_scale: np.ndarray, force_scale: float
) -> dict[str, np.ndarray] | None:
    """Variable blocks of domain ``domain_index`` from a previous gait's nodes, resampled at
    ``tau`` (scaled like the decision variables); None if the gait lacks some node array."""
    if any(name not in gait.nodes for name in WARM_START_NODES):
        return None
    selected = gait.nodes["domain"] == domain_index
    if not np.any(selected):
        return None
    old_tau = gait.nodes["tau"][selected]

    def resample(name: str) -> np.ndarray:
        old = np.atleast_2d(gait.nodes[name][selected])
        return np.array([np.interp(tau, old_tau, old[:, i]) for i in range(old.shape[1])])

    return {
        "X": resample("x"),
        "XD": resample("xd"),
        "XDD": resample("xdd"),
        "U": resample("torque") / torque_scale[:, None],
        "LAMBDA": resample("wrench") / force_scale,
        "XD_PLUS": gait.nodes["xd_post_impact"][domain_index][:, None],
        "IMPULSE": gait.nodes["impact_impulse"][domain_index][:, None] / force_scale,
    }


def fit_rows(tau: np.ndarray, values: np.ndarray, degree: int) -> np.ndarray:
    """Least-squares Bezier coefficients (k, M+1) of the rows ``values`` (k, P) at ``tau`` (P,)."""
    return fit_bezier(tau, values.T, degree)[0]
