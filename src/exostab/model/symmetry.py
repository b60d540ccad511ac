"""The left/right relabeling map used to build symmetric gaits from one step.

Mirroring the whole system in the sagittal (x-z) plane swaps the legs. Joints about x or z
(frontal hip, transverse hip) and the Henke ankle (axis (0.788, 0, 0.616), the same in both
feet: its mirror image is the opposite axis) change sign; sagittal joints (axis y) keep theirs.
The base position y, and the roll and yaw of the base, change sign.

In MuJoCo coordinates (quaternion w, x, y, z):
``p → (x, −y, z)``, ``quat → (w, −x, y, −z)``, world linear velocity ``→ (vx, −vy, vz)``,
body angular velocity ``→ (−ωx, ωy, −ωz)``.
"""

from __future__ import annotations

import numpy as np

from exostab.errors import ModelError
from exostab.model.description import ExoDescription

SIGN_FLIPPED_JOINTS = ("FrontalHip", "TransverseHip", "HenkeAnkle")
"""Joint kinds (name without the Left/Right prefix and Joint suffix) that change sign."""


def joint_relabeling(description: ExoDescription) -> tuple[np.ndarray, np.ndarray]:
    """(permutation, signs) such that ``q_mirrored = signs * q[permutation]`` (12 joints)."""
    names = list(description.joint_names)
    permutation = np.empty(len(names), dtype=int)
    signs = np.ones(len(names))
    for index, name in enumerate(names):
        if name.startswith("Left"):
            other = "Right" + name[len("Left") :]
        elif name.startswith("Right"):
            other = "Left" + name[len("Right") :]
        else:
            raise ModelError(f"joint {name!r}: expected a Left/Right prefix for relabeling")
        if other not in names:
            raise ModelError(f"joint {name!r}: no mirror joint {other!r}")
        permutation[index] = names.index(other)
        kind = name.removeprefix("Left").removeprefix("Right").removesuffix("Joint")
        signs[index] = -1.0 if kind in SIGN_FLIPPED_JOINTS else 1.0
    return permutation, signs


BASE_MIRROR_SIGNS = np.array([1.0, -1.0, 1.0, -1.0, 1.0, -1.0])
"""Mirror in the sagittal (x–z) plane of the floating base: y, roll and yaw change sign. The
same signs serve the coordinates (x, y, z, roll, pitch, yaw) and the velocities (v, ω)."""

QUATERNION_MIRROR_SIGNS = np.array([1.0, -1.0, 1.0, -1.0])
"""The same mirror on a (w, x, y, z) orientation quaternion."""


def coordinate_mirror(description: ExoDescription) -> np.ndarray:
    """(6 + n, 6 + n) matrix M with ``M @ [p, rpy, q]`` the mirror image (legs swapped), also
    for the rates ``[ṗ, d(rpy)/dt, q̇]``; M @ M = I."""
    permutation, signs = joint_relabeling(description)
    n = len(permutation)
    mirror = np.zeros((6 + n, 6 + n))
    mirror[np.arange(6), np.arange(6)] = BASE_MIRROR_SIGNS
    mirror[6 + np.arange(n), 6 + permutation] = signs
    return mirror


def mirror_qpos(qpos: np.ndarray, description: ExoDescription) -> np.ndarray:
    """Mirror image of a MuJoCo configuration (legs swapped)."""
    permutation, signs = joint_relabeling(description)
    mirrored = np.array(qpos, dtype=float)
    mirrored[1] = -qpos[1]
    mirrored[3:7] = qpos[3:7] * QUATERNION_MIRROR_SIGNS
    mirrored[7:] = signs * np.asarray(qpos[7:])[permutation]
    return mirrored


def mirror_qvel(qvel: np.ndarray, description: ExoDescription) -> np.ndarray:
    """Mirror image of a MuJoCo velocity (legs swapped)."""
    permutation, signs = joint_relabeling(description)
    mirrored = np.array(qvel, dtype=float)
    mirrored[:6] = qvel[:6] * BASE_MIRROR_SIGNS
    mirrored[6:] = signs * np.asarray(qvel[6:])[permutation]
    return mirrored
