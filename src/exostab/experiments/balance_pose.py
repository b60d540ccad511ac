"""Static one-leg balance pose (paper Sec. III-B, Fig. 8).

A CasADi/IPOPT problem finds the configuration with the right sole flat on the ground at the
origin, the left sole above the ground, and the COM projected inside the right foot's COP
area, minimising the squared joint torques needed to hold it (static contact inverse dynamics,
``B u + J_cᵀ λ = g(x)``). Built by :func:`build_balance_problem`, solved by
:func:`solve_balance_pose`; the result carries the pose, torques, wrench, margins and solver
statistics.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import casadi as cs
import numpy as np

from exostab.gait.dynamics import FloatingBaseDynamics, build_floating_base_dynamics, qpos_from_coordinates
from exostab.model.description import ExoDescription
from exostab.model.standing import standing_configuration

STANCE, SWING = "right", "left"


@dataclass(frozen=True)
class BalanceSettings:
    """swing_clearance [m]: minimum height of the left sole origin; cop_length, cop_width [m]:
    the COP rectangle centred under the right ankle (the COM must project inside it);
    swing_lateral_min [m]: left sole at least this far left of the right one (the legs must not
    cross: collisions are not modelled); torso kept within ``pelvis_tilt_max`` [rad] of upright."""

    swing_clearance: float = 0.05
    swing_lateral_min: float = 0.2
    cop_length: float = 0.096
    cop_width: float = 0.036
    pelvis_tilt_max: float = 0.35


@dataclass(frozen=True)
class BalancePose:
    """x: coordinates [p, rpy, q] (18,); qpos: MuJoCo configuration; torques [N·m] (12,);
    wrench: stance-sole wrench (6,) [N, N·m] in the sole frame; cop_in_sole (2,) [m];
    com_in_sole (3,) [m]; swing_height [m]; status, iterations, solve_time [s]."""

    x: np.ndarray
    qpos: np.ndarray
    torques: np.ndarray
    wrench: np.ndarray
    cop_in_sole: np.ndarray
    com_in_sole: np.ndarray
    swing_height: float
    status: str
    success: bool
    iterations: int
    solve_time: float


def build_balance_problem(
    description: ExoDescription,
    settings: BalanceSettings | None = None,
    dynamics: FloatingBaseDynamics | None = None,
) -> dict:
    """The NLP (CasADi dict with bounds and initial guess), unsolved."""
    settings = settings or BalanceSettings()
    dynamics = dynamics or build_floating_base_dynamics(description)
    x = cs.MX.sym("x", 18)
    u = cs.MX.sym("u", 12)
    lam = cs.MX.sym("lam", 6)
    zero = cs.DM.zeros(18)
    gravity = dynamics.bias(x, zero)
    jacobian = dynamics.contact_jacobian[STANCE](x)
    sole_position = dynamics.sole_position[STANCE](x)
    sole_rotation = dynamics.sole_rotation[STANCE](x)
    com_in_sole = sole_rotation.T @ (dynamics.com(x) - sole_position)
    ankle = description.foot(STANCE).position_ankle_in_sole
    swing_height = dynamics.sole_position[SWING](x)[2]
    constraints = [
        ("static", gravity - dynamics.actuation @ u - jacobian.T @ lam, 0.0, 0.0),
        ("stance_position", sole_position, 0.0, 0.0),
        ("stance_flat", cs.vertcat(sole_rotation[2, 0], sole_rotation[2, 1], sole_rotation[1, 0]), 0.0, 0.0),
        ("com_over_cop_x", com_in_sole[0] - ankle[0], -settings.cop_length / 2, settings.cop_length / 2),
        ("com_over_cop_y", com_in_sole[1] - ankle[1], -settings.cop_width / 2, settings.cop_width / 2),
        ("swing_height", swing_height, settings.swing_clearance, np.inf),
        (
            "swing_lateral",
            dynamics.sole_position[SWING](x)[1] - sole_position[1],
            settings.swing_lateral_min,
            np.inf,
        ),
    ]
    torque_scale = np.array([j.torque_limit for j in description.joints])
    lower_x = np.concatenate(
        [
            [-1, -1, 0.5],
            [-settings.pelvis_tilt_max] * 2 + [-0.5],
            [j.range[0] + 0.01 for j in description.joints],
        ]
    )
    upper_x = np.concatenate(
        [[1, 1, 1.2], [settings.pelvis_tilt_max] * 2 + [0.5], [j.range[1] - 0.01 for j in description.joints]]
    )
    standing = standing_configuration(description).qpos
    guess_x = np.concatenate([standing[:3], np.zeros(3), standing[7:]])
    weight = description.total_mass * description.gravity
    return {
        "nlp": {
            "x": cs.vertcat(x, u, lam),
            "f": cs.sumsqr(u / torque_scale),
            "g": cs.vertcat(*[c[1] for c in constraints]),
        },
        "lbx": np.concatenate([lower_x, -torque_scale, [-np.inf] * 6]),
        "ubx": np.concatenate([upper_x, torque_scale, [np.inf] * 6]),
        "lbg": np.concatenate([np.broadcast_to(c[2], c[1].shape[0]) for c in constraints]),
        "ubg": np.concatenate([np.broadcast_to(c[3], c[1].shape[0]) for c in constraints]),
        "x0": np.concatenate([guess_x, np.zeros(12), [0, 0, weight, 0, 0, 0]]),
        "blocks": [c[0] for c in constraints],
        "functions": cs.Function("outputs", [x, lam], [com_in_sole, swing_height]),
    }


def solve_balance_pose(description: ExoDescription, settings: BalanceSettings | None = None) -> BalancePose:
    """Solve the balance-pose NLP with IPOPT (silent)."""
    problem = build_balance_problem(description, settings)
    solver = cs.nlpsol(
        "balance",
        "ipopt",
        problem["nlp"],
        {"ipopt.print_level": 0, "ipopt.sb": "yes", "print_time": False, "ipopt.tol": 1e-8},
    )
    start = time.perf_counter()
    solution = solver(
        x0=problem["x0"], lbx=problem["lbx"], ubx=problem["ubx"], lbg=problem["lbg"], ubg=problem["ubg"]
    )
    elapsed = time.perf_counter() - start
    z = np.array(solution["x"]).ravel()
    x, torques, wrench = z[:18], z[18:30], z[30:36]
    com, height = problem["functions"](x, wrench)
    stats = solver.stats()
    return BalancePose(
        x=x,
        qpos=qpos_from_coordinates(x),
        torques=torques,
        wrench=wrench,
        cop_in_sole=np.array([-wrench[4], wrench[3]]) / wrench[2],
        com_in_sole=np.array(com).ravel(),
        swing_height=float(height),
        status=str(stats["return_status"]),
        success=bool(stats["success"]),
        iterations=int(stats["iter_count"]),
        solve_time=elapsed,
    )


def write_balance_pose_outputs(description: ExoDescription, pose: BalancePose, out_dir) -> dict[str, str]:
    """Save the pose (JSON: MuJoCo qpos, coordinates, torques, wrench) and a rendered PNG
    (offscreen MuJoCo, ``MUJOCO_GL=egl``); returns the paths."""
    import json
    from pathlib import Path

    import mujoco

    from exostab.atomic_io import write_text_atomic
    from exostab.model.mjcf import build_mujoco_model

    out_dir = Path(out_dir)
    document = {
        "description": "static one-leg balance pose: right sole flat at the origin, COM over its COP area",
        "model": description.name,
        "model_hash": description.content_hash(),
        "qpos_mujoco": pose.qpos.tolist(),
        "x": pose.x.tolist(),
        "joint_names": list(description.joint_names),
        "torques_Nm": pose.torques.tolist(),
        "stance_wrench_in_sole": pose.wrench.tolist(),
        "cop_in_sole_m": pose.cop_in_sole.tolist(),
        "swing_height_m": pose.swing_height,
        "solver": {"status": pose.status, "iterations": pose.iterations, "solve_time_s": pose.solve_time},
    }
    paths = {
        "pose": str(write_text_atomic(out_dir / "balance_pose.json", json.dumps(document, indent=1) + "\n"))
    }
    model = build_mujoco_model(description)
    data = mujoco.MjData(model)
    data.qpos[:] = pose.qpos
    mujoco.mj_forward(model, data)
    camera = mujoco.MjvCamera()
    camera.type = mujoco.mjtCamera.mjCAMERA_FREE
    camera.lookat[:] = [0.0, 0.0, 0.6]
    camera.distance, camera.azimuth, camera.elevation = 2.6, 150.0, -10.0
    renderer = mujoco.Renderer(model, 544, 720)
    renderer.update_scene(data, camera)
    image = renderer.render()
    renderer.close()
    from exostab.figures import pyplot

    png = out_dir / "balance_pose.png"
    pyplot().imsave(png, image)
    paths["image"] = str(png)
    return paths
