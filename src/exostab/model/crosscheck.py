"""Cross-check of the three dynamics engines built from one description.

MuJoCo (from the MJCF), Pinocchio and adam/CasADi (both from the URDF) are evaluated at seeded
random states; every quantity is compared after mapping the free-flyer conventions
(:mod:`exostab.model.floating_base`). Use it after editing a model TOML: a discrepancy means
the generators disagree, not that the model is wrong.

Errors are relative: max |a − b| divided by max |b| (mass matrix, bias forces) or by 1 m
(positions) and 1 (rotation matrices).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import mujoco
import numpy as np

from exostab.errors import ExostabError
from exostab.model import floating_base as fb
from exostab.model.backends import build_adam, build_pinocchio
from exostab.model.description import ExoDescription
from exostab.model.mjcf import build_mujoco_model


@dataclass(frozen=True)
class CrossCheckReport:
    """Worst relative error per (quantity, engine pair) over all states; wall time in [s]."""

    seeds: int
    errors: dict[str, float] = field(default_factory=dict)
    wall_time: float = 0.0

    @property
    def worst(self) -> float:
        """Largest error of all quantities."""
        return max(self.errors.values())


def random_state(
    model: mujoco.MjModel, description: ExoDescription, rng: np.random.Generator
) -> tuple[np.ndarray, np.ndarray]:
    """A random MuJoCo (qpos, qvel): base in a 2 m cube with a uniform random orientation,
    joints uniform in their ranges, velocities standard normal (m/s, rad/s)."""
    qpos = np.zeros(model.nq)
    qpos[:3] = rng.uniform(-1.0, 1.0, 3)
    quat = rng.normal(size=4)
    qpos[3:7] = quat / np.linalg.norm(quat)
    qpos[7:] = [rng.uniform(*joint.range) for joint in description.joints]
    return qpos, rng.normal(size=model.nv)


def frame_names(description: ExoDescription) -> list[str]:
    """The frames compared: every IMU, each sole frame, every load cell."""
    names = [imu.name for imu in description.imus]
    for foot in description.feet:
        names.append(foot.sole_frame_name)
        names += [cell.name for cell in foot.load_cells]
    return names


def _relative(a: np.ndarray, b: np.ndarray, scale: float | None = None) -> float:
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    scale = float(np.abs(b).max()) if scale is None else scale
    return float(np.abs(a - b).max() / max(scale, 1e-300))


def crosscheck_backends(description: ExoDescription, seeds: int = 20) -> CrossCheckReport:
    """Compare MuJoCo, Pinocchio and adam at ``seeds`` random states (seeds 0 … seeds−1)."""
    try:
        import pinocchio as pin
    except ImportError as error:
        raise ExostabError("crosscheck needs Pinocchio: pip install 'exostab[test]'") from error
    start = time.perf_counter()
    model = build_mujoco_model(description)
    data = mujoco.MjData(model)
    pin_model, pin_data = build_pinocchio(description)
    kindyn = build_adam(description)
    mass_fun, bias_fun, com_fun = kindyn.mass_matrix_fun(), kindyn.bias_force_fun(), kindyn.CoM_position_fun()
    frames = {
        name: (pin_model.getFrameId(name), kindyn.forward_kinematics_fun(name))
        for name in frame_names(description)
    }
    errors: dict[str, float] = {
        "total mass pinocchio/mujoco": _relative(pin.computeTotalMass(pin_model), model.body_subtreemass[1]),
        "total mass adam/mujoco": _relative(float(kindyn.get_total_mass()), model.body_subtreemass[1]),
    }

    def record(key: str, value: float) -> None:
        errors[key] = max(errors.get(key, 0.0), value)

    for seed in range(seeds):
        qpos, qvel = random_state(model, description, np.random.default_rng(seed))
        data.qpos[:], data.qvel[:] = qpos, qvel
        mujoco.mj_forward(model, data)
        mass_mujoco = np.zeros((model.nv, model.nv))
        mujoco.mj_fullM(model, data, mass_mujoco)
        velocity_map = fb.velocity_map(qpos)
        q, v = fb.qpos_mujoco_to_pinocchio(qpos), fb.qvel_mujoco_to_pinocchio(qpos, qvel)
        transform = fb.base_transform(qpos)

        mass_pin = pin.crba(pin_model, pin_data, q)
        mass_pin = np.triu(mass_pin) + np.triu(mass_pin, 1).T
        bias_pin = pin.nonLinearEffects(pin_model, pin_data, q, v)
        record(
            "mass matrix mujoco/pinocchio", _relative(velocity_map.T @ mass_mujoco @ velocity_map, mass_pin)
        )
        record("mass matrix adam/pinocchio", _relative(np.array(mass_fun(transform, qpos[7:])), mass_pin))
        bias_mujoco = fb.bias_mujoco_to_pinocchio(qpos, qvel, mass_mujoco, data.qfrc_bias.copy())
        record("bias forces mujoco/pinocchio", _relative(bias_mujoco, bias_pin))
        bias_adam = np.array(bias_fun(transform, qpos[7:], v[:6], v[6:])).ravel()
        record("bias forces adam/pinocchio", _relative(bias_adam, bias_pin))
        com_mujoco = data.subtree_com[1]
        record("COM pinocchio/mujoco", _relative(pin.centerOfMass(pin_model, pin_data, q), com_mujoco, 1.0))
        record("COM adam/mujoco", _relative(np.array(com_fun(transform, qpos[7:])).ravel(), com_mujoco, 1.0))

        pin.framesForwardKinematics(pin_model, pin_data, q)
        for name, (frame_id, pose_fun) in frames.items():
            site = data.site(name)
            rotation = site.xmat.reshape(3, 3)
            pose_adam = np.array(pose_fun(transform, qpos[7:]))
            record(
                "frame positions pinocchio/mujoco",
                _relative(pin_data.oMf[frame_id].translation, site.xpos, 1.0),
            )
            record(
                "frame rotations pinocchio/mujoco", _relative(pin_data.oMf[frame_id].rotation, rotation, 1.0)
            )
            record("frame positions adam/mujoco", _relative(pose_adam[:3, 3], site.xpos, 1.0))
            record("frame rotations adam/mujoco", _relative(pose_adam[:3, :3], rotation, 1.0))
    return CrossCheckReport(seeds=seeds, errors=errors, wall_time=time.perf_counter() - start)
